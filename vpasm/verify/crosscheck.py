"""Cross-check: the same program and inputs on the SIMD executor and on GL (Mesa llvmpipe,
an implementation nobody here wrote), compared output by output within the bounds that
vpasm.verify.tolerance derives from the spec's precision clauses."""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..asm.errors import InputError
from ..asm.ir import DstReg, Instruction, Program, RegFile, SrcReg
from ..asm.isa import OUTPUT_INDEX, OUTPUT_NAMES
from ..asm.printer import format_instruction
from ..sim import policies as registry
from ..sim.backends import RunInputs, get_executor
from ..sim.runtime import ProgramLike, as_program, check_memory, prepare, vertex_count
from .tolerance import output_bounds

SPECIALS = np.array([0.0, -0.0, 1.0, -1.0, 2.0**-130, -(2.0**-130), 3.4028235e38, -3.4028235e38,
                     np.inf, -np.inf, np.nan, 128.0, -128.0, 200.0, 2.0**-126], dtype=np.float32)


def random_inputs(program: Program, n: int, seed: int, extremes: bool
                  ) -> tuple[dict[int, np.ndarray], np.ndarray]:
    """Finite random attributes and constants (normal, scale 2), or with ``extremes`` one in
    eight values replaced by ±0, denormals, ±FLT_MAX, ±Inf, NaN and LIT powers beyond 128."""
    rng = np.random.default_rng(seed)
    used = sorted({s.index for i in program.instructions for s in i.srcs
                   if s.file is RegFile.ATTRIB})
    attrs = {k: rng.normal(scale=2.0, size=(n, 4)).astype(np.float32) for k in used}
    consts = rng.normal(scale=2.0, size=(96, 4)).astype(np.float32)
    if extremes:
        for a in (*attrs.values(), consts):
            mask = rng.random(a.shape) < 0.125
            a[mask] = rng.choice(SPECIALS, size=int(mask.sum()))
    return attrs, consts


def ulp_distance(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """How many float32 steps lie between finite a and b (0 for equal values and for ±0;
    pairs with a non-finite member count 0 here: `compare` judges those)."""
    def key(x: np.ndarray) -> np.ndarray:
        with np.errstate(over="ignore"):  # past float32's range: ±Inf, no distance
            i = np.asarray(x, dtype=np.float32).view(np.int32).astype(np.int64)
        return np.where(i < 0, -(i & 0x7FFFFFFF), i)
    d = np.abs(key(a) - key(b))
    return np.where(np.isfinite(a) & np.isfinite(b), d, 0)  # only finite pairs have a distance


#: What an "unbounded" vertex of a report means, for the reader of its summary: a vertex where
#: the tolerance model gives no finite bound, so the sides may differ there by any amount
#: without being wrong, and "within tolerance" says nothing about it.
UNBOUNDED = ("vertices where the spec allows any difference, so they are not judged: a "
             "decision (SLT/SGE, a floor, LIT's n.l > 0 test, a relative address) lies "
             "within rounding of its threshold and may go either way, a value near "
             "FLT_MAX may round to Inf on one side only, or an Inf or NaN operand leaves "
             "the result's error without a bound")


@dataclass
class OutputReport:
    name: str
    max_abs: float
    max_ulp: int
    beyond: int
    tolerance: float  # the largest finite bound over the vertices
    unbounded: int  # vertices where the bound is infinite (a decision may go either way)


@dataclass
class SideReport:
    numerics: str
    outputs: list[OutputReport]
    worst_vertex: int | None
    worst_output: str | None
    ratio: float  # worst |difference| / bound (above 1: beyond tolerance)
    parting: str | None = None  # first instruction where the two sides part, at worst vertex
    inputs: dict[str, list[float]] = field(default_factory=dict)  # at the worst vertex

    @property
    def ok(self) -> bool:
        return all(o.beyond == 0 for o in self.outputs)


@dataclass
class CrossReport:
    program: str
    n: int
    sides: list[SideReport]
    #: The worst vertex's inputs: of the first side beyond tolerance, else of the first side.
    inputs: dict[str, list[float]] = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        return all(s.ok for s in self.sides)

    def as_dict(self) -> dict[str, Any]:
        return {"program": self.program, "vertices": self.n, "ok": self.ok,
                "worst_vertex_inputs": self.inputs,
                "sides": [{"numerics": s.numerics, "ok": s.ok, "worst_vertex": s.worst_vertex,
                           "worst_output": s.worst_output, "ratio": s.ratio,
                           "parting": s.parting, "worst_vertex_inputs": s.inputs,
                           "outputs": [o.__dict__ for o in s.outputs]} for s in self.sides]}


def compare(a: np.ndarray, b: np.ndarray, bound: np.ndarray
            ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(|a - b| with agreeing non-finite pairs as 0, ulp distance, beyond-bound mask)."""
    a64, b64 = a.astype(np.float64), b.astype(np.float64)
    same = (np.isnan(a64) & np.isnan(b64)) | (a64 == b64)
    with np.errstate(all="ignore"):
        diff = np.where(same, 0.0, np.abs(a64 - b64))
    diff = np.where(np.isnan(diff), np.inf, diff)
    beyond = diff > bound
    return diff, ulp_distance(a, b), beyond


def crosscheck(program: ProgramLike, attributes: Mapping[int | str, Any] | None = None,
               constants: Any = None, n: int = 4096, seed: int = 0, extremes: bool = False,
               outputs: Iterable[int | str] | None = None,
               policies: tuple[str, ...] | None = None, name: str = "<program>",
               locate: bool = True
               ) -> CrossReport:
    """simd vs gl under each policy, per output register, on given or random inputs.

    Without ``attributes``, ``n`` vertices of random attributes (and random constants unless
    ``constants`` is given); with attributes, their vertex count, or ``n`` when every one is a
    single value. ``policies`` are those the GL backend runs (the registry's ``gl_names``: spec
    and fast, float32), by default all of them."""
    prog = as_program(program)
    n = vertex_count(n)
    runnable = registry.gl_names()
    policies = runnable if policies is None else tuple(policies)
    for policy in policies:
        if policy not in runnable:
            raise InputError(f"crosscheck policy {policy!r}: gl runs {' or '.join(runnable)}")
    if attributes is None:
        count: int | None = None  # the random arrays' n
        check_memory(memory_needed(prog, n, policies, outputs, random=True),
                     f"a crosscheck of {n} vertices")
        attributes, random_constants = random_inputs(prog, n, seed, extremes)
        if constants is None:
            constants = random_constants
    else:
        count = None if _per_vertex(attributes) else n
    sides = []
    worst_inputs: dict[str, list[float]] = {}
    n_run = count if count is not None else 0
    for policy in policies:
        inputs = prepare(prog, attributes, constants, outputs, policy, count)
        n_run = inputs.n
        if policy == policies[0]:
            check_memory(memory_needed(prog, inputs.n, policies, inputs.outputs),
                         f"a crosscheck of {inputs.n} vertices")
        ours = get_executor("simd")(inputs)
        theirs = get_executor("gl")(inputs)
        bounds, _ = output_bounds(inputs)
        reports, worst = [], (0.0, None, None)
        for o in inputs.outputs:
            diff, ulp, beyond = compare(ours[o], theirs[o], bounds[o])
            tol = bounds[o][np.isfinite(bounds[o])]
            with np.errstate(all="ignore"):
                ratio = np.where(diff == 0, 0.0, diff / bounds[o])
            ratio = np.where(np.isnan(ratio), 0.0, ratio)
            if ratio.size and ratio.max() > worst[0]:
                v = int(np.argmax(ratio.max(axis=1)))
                worst = (float(ratio.max()), v, OUTPUT_NAMES[o])
            reports.append(OutputReport(
                # inf where the sides disagree on a non-finite value (NaN against 0, say)
                OUTPUT_NAMES[o], float(diff.max()) if diff.size else 0.0,
                int(ulp.max()) if ulp.size else 0, int(beyond.any(axis=1).sum()),
                float(tol.max()) if tol.size else 0.0,
                int((~np.isfinite(bounds[o])).any(axis=1).sum())))
        side = SideReport(policy, reports, worst[1], worst[2], worst[0])
        if worst[1] is not None:
            side.inputs = {f"v[{k}]": np.asarray(a[worst[1] if a.shape[0] > 1 else 0],
                                                 dtype=np.float64).tolist()
                           for k, a in inputs.attributes.items()}
            if not side.ok or not worst_inputs:
                worst_inputs = side.inputs
        if worst[1] is not None and locate and not side.ok:
            side.parting = first_parting(inputs, worst[1])
        sides.append(side)
    if not policies:
        n_run = prepare(prog, attributes, constants, outputs, n=count).n
    return CrossReport(name, n_run, sides, worst_inputs)


def _per_vertex(attributes: Any) -> bool:
    """Whether any attribute is (n, k) per-vertex data (else all are single values, which a
    crosscheck of n vertices repeats); a malformed one counts, for prepare to report."""
    if not isinstance(attributes, Mapping):
        return True
    try:
        return any(np.ndim(v) == 2 for v in attributes.values())
    except (TypeError, ValueError):
        return True


def memory_needed(program: Program, n: int, policies: tuple[str, ...],
                  outputs: Iterable[int | str] | None = None, random: bool = False) -> int:
    """Bytes a crosscheck of ``n`` vertices allocates, roughly and on the high side: random
    attributes (float32, drawn in float64), and for one policy at a time both sides' outputs,
    the tolerance model (a value and an error bound in float64 for every register component
    it computes, and their temporaries) and the comparison's float64 temporaries. Measured
    with tracemalloc on the shipped programs, the real peak is 0.75-0.85 of this."""
    if not policies:
        return 0
    used = {s.index for i in program.instructions for s in i.srcs
            if s.file is RegFile.ATTRIB}
    temps = {i.dst.index for i in program.instructions if i.dst.file is RegFile.TEMP}
    if outputs is None:
        count = len({i.dst.index for i in program.instructions if i.dst.file is RegFile.OUTPUT})
    else:
        count = len(list(outputs))
    row = 4 * n  # components of one (n, 4) array
    needed = (row * 4 * len(used) + row * 8) if random else 0
    needed += row * 4 * 2 * count  # simd and gl outputs (float32)
    needed += row * 32 * (len(temps) + len(used) + count + 2)  # the bounds machine
    needed += row * 8 * 10 * count  # compare(): float64 copies, differences, ratios, masks
    return needed


def first_parting(inputs: RunInputs, vertex: int) -> str | None:
    """Re-run growing prefixes of the program for one vertex on both sides and name the first
    instruction whose result differs beyond its own bound."""
    prog = inputs.program
    one = RunInputs(prog, 1, {k: a[vertex: vertex + 1] if a.shape[0] > 1 else a
                              for k, a in inputs.attributes.items()},
                    inputs.constants, inputs.outputs, inputs.numerics, dict(inputs.options))
    capture = OUTPUT_INDEX["TEX7"]
    for k, ins in enumerate(prog.instructions):
        if ins.opcode == "ARL" or ins.dst.file is RegFile.PARAM:
            continue
        body = list(prog.instructions[: k + 1])
        if ins.dst.file is RegFile.TEMP:
            body.append(Instruction("MOV", DstReg(RegFile.OUTPUT, capture),
                                    (SrcReg(RegFile.TEMP, ins.dst.index),)))
            target = capture
        else:
            target = ins.dst.index
        prefix = Program(prog.version, tuple(body), prog.options, prog.source, prog.filename)
        sub = RunInputs(prefix, 1, one.attributes, one.constants, (target,), one.numerics,
                        one.options)
        ours = get_executor("simd")(sub)[target]
        theirs = get_executor("gl")(sub)[target]
        bounds, _ = output_bounds(sub)
        mask = list(ins.dst.mask_indices)
        _, _, beyond = compare(ours[:, mask], theirs[:, mask], bounds[target][:, mask])
        if beyond.any():
            ours_t = ", ".join(f"{x:.9g}" for x in ours[0, mask])
            theirs_t = ", ".join(f"{x:.9g}" for x in theirs[0, mask])
            where = f"line {ins.span.line}: " if ins.span.line > 0 else ""
            return (f"{where}{format_instruction(ins)} gives ({ours_t}) on simd, ({theirs_t}) "
                    "on gl")
    return ("no instruction's own result parts beyond its bound; the outputs differ where "
            "the program leaves them at their initial values, or only in combination")
