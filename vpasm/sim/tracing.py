"""Tracing one vertex through a program (for teaching), and numerical health checks.

`trace` runs the reference executor on a single vertex and records, for every instruction, its
operands after swizzle and negation, its full result, the write mask, and the registers it
changed. `check_finite` counts the vertices whose outputs hold Inf or NaN and traces the first
such vertex back to the first instruction that produced a non-finite value.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..asm.analysis import live_masks
from ..asm.errors import InputError
from ..asm.ir import RegFile
from ..asm.isa import OUTPUT_NAMES
from ..asm.printer import format_instruction
from ..asm.semantics import Executed, Machine
from . import numerics as nm
from .backends.reference import machine
from .runtime import ProgramLike, prepare, run

Vector = tuple[float, float, float, float]


@dataclass(frozen=True)
class TraceStep:
    """One instruction of a traced vertex."""

    index: int
    line: int
    text: str
    operands: tuple[Vector, ...]
    result: Vector | int
    mask: str
    changed: dict[str, tuple[Vector | int, Vector | int]]  # register -> (before, after)

    def as_dict(self) -> dict[str, Any]:
        return {"index": self.index, "line": self.line, "instruction": self.text,
                "operands": [list(o) for o in self.operands],
                "result": self.result if isinstance(self.result, int) else list(self.result),
                "mask": self.mask,
                "changed": {k: [v if isinstance(v, int) else list(v) for v in pair]
                            for k, pair in self.changed.items()}}


def _vec(v: Any) -> Vector:
    return tuple(float(np.asarray(c).reshape(-1)[0]) for c in v)  # type: ignore[return-value]


def _snapshot(m: Machine, file: RegFile, index: int) -> Vector | int:
    if file is RegFile.ADDRESS:
        return int(np.asarray(m.a0).reshape(-1)[0])
    if file is RegFile.TEMP:
        return _vec(m.temps[index])
    if file is RegFile.OUTPUT:
        return _vec(m.outputs[index])
    return _vec(m.reads.constants[index])  # type: ignore[attr-defined]


def trace(program: ProgramLike, attributes: Mapping[int | str, Any] | None = None,
          constants: Any = None, numerics: str | None = None) -> list[TraceStep]:
    """Run one vertex (each attribute a single vector) and record every instruction."""
    inputs = prepare(program, attributes, constants, None, numerics, n=1)
    return _trace_inputs(inputs.program, inputs.attributes, inputs.constants, inputs.numerics)


def trace_state_program(program: ProgramLike, constants: Any = None,
                        v0: Any = (0.0, 0.0, 0.0, 1.0), numerics: str = "spec"
                        ) -> list[TraceStep]:
    """`trace` for a vertex state program (!!VSP1.0): its one run (§2.14.4, v[0] = ``v0``),
    instruction by instruction; the c[] it writes are in each step's ``changed``."""
    from .runtime import as_program, constants_array, fill_attribute, policy_of

    prog = as_program(program)
    if not prog.is_state_program:
        raise InputError("trace_state_program() traces vertex state programs (!!VSP1.0); "
                         f"this is a {prog.version.value} program: use trace()")
    policy = policy_of(numerics)
    v = fill_attribute(v0, "v[0]")
    if v.shape[0] != 1 or np.ndim(v0) != 1:
        raise InputError("v0 is one vector of 1 to 4 values")
    with np.errstate(over="ignore"):  # out-of-range values were refused: none overflows here
        table = policy.condition(constants_array(constants))
    return _trace_inputs(prog, {0: v}, np.ascontiguousarray(table), policy.name)


def _same(a: Vector | int, b: Vector | int) -> bool:
    """Whether a register kept its value: bit for bit, so a NaN that stays is no change and
    -0 becoming +0 is one."""
    return np.array_equal(np.asarray(a, dtype=np.float64).view(np.int64),
                          np.asarray(b, dtype=np.float64).view(np.int64))


def _trace_inputs(program: Any, attributes: dict[int, np.ndarray], constants: np.ndarray,
                  numerics: str) -> list[TraceStep]:
    policy = nm.get(numerics)
    rows = {k: v[:1] for k, v in attributes.items()}
    m = machine(program, 1, rows, constants, policy)
    steps: list[TraceStep] = []

    def record(step: Executed, operands: tuple[Vector, ...], before: Vector | int) -> None:
        ins = step.instruction
        name = "A0.x" if ins.opcode == "ARL" else ins.dst.register_text()
        after = _snapshot(m, ins.dst.file, ins.dst.index)
        changed = {name: (before, after)} if not _same(before, after) else {}
        result = int(np.asarray(step.result).reshape(-1)[0]) if ins.opcode == "ARL" \
            else _vec(step.result)
        steps.append(TraceStep(step.index, ins.span.line, format_instruction(ins), operands,
                               result, ins.dst.mask, changed))

    with nm.quiet():
        for k, ins in enumerate(program.instructions):
            before = _snapshot(m, ins.dst.file, ins.dst.index)
            # The operands as the instruction reads them, copied to floats before it runs: a
            # destination that is also a plain source (DP3 R3, R0, R3) must show the value
            # read, not the one written, however the machine stores its registers.
            operands = tuple(_vec(m.read(s)) for s in ins.srcs)
            record(m.step(k, ins), operands, before)
    return steps


@dataclass(frozen=True)
class FiniteReport:
    """How many vertices produced Inf/NaN per output, and where the first one went wrong."""

    n: int
    counts: dict[str, int]
    first_vertex: int | None = None
    first_step: TraceStep | None = None
    outputs: dict[str, np.ndarray] = field(default_factory=dict, repr=False)

    @property
    def ok(self) -> bool:
        return not any(self.counts.values())

    def summary(self) -> str:
        lines = [f"{name}: {count} of {self.n} vertices non-finite"
                 for name, count in self.counts.items()]
        if self.first_step is not None:
            s = self.first_step
            ops = "; ".join(", ".join(f"{x:.9g}" for x in o) for o in s.operands)
            lines.append(f"first at vertex {self.first_vertex}: line {s.line} `{s.text}` gave "
                         f"{s.result} from operands ({ops})")
        return "\n".join(lines)


def check_finite(program: ProgramLike, attributes: Mapping[int | str, Any] | None = None,
                 constants: Any = None, outputs: Iterable[int | str] | None = None,
                 numerics: str | None = None, backend: str = "simd", n: int | None = None,
                 **options: object) -> FiniteReport:
    """Run, count non-finite output vertices per output, and explain the first one."""
    inputs = prepare(program, attributes, constants, outputs, numerics, n, options)
    result = run(inputs.program, attributes, constants, [OUTPUT_NAMES[o] for o in
                                                         inputs.outputs],
                 numerics, backend, n, **options)
    bad = {name: ~np.isfinite(a).all(axis=1) for name, a in result.items()}
    counts = {name: int(m.sum()) for name, m in bad.items()}
    first = min((int(np.argmax(m)) for m in bad.values() if m.any()), default=None)
    step = None
    if first is not None:
        rows = {k: (v[first: first + 1] if v.shape[0] > 1 else v)
                for k, v in inputs.attributes.items()}
        masks = live_masks(inputs.program, inputs.outputs)
        for s in _trace_inputs(inputs.program, rows, inputs.constants, inputs.numerics):
            live = masks[s.index]
            if not live:
                continue
            values = [s.result] if isinstance(s.result, int) else [
                s.result["xyzw".index(c)] for c in live]
            if not np.isfinite(np.asarray(values, dtype=np.float64)).all():
                step = s
                break
    return FiniteReport(inputs.n, counts, first, step, result)
