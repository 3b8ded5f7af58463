"""Tracing one vertex through a program (for teaching), and numerical health checks.

`trace` runs the reference executor on a single vertex and records, for every instruction, its
operands after swizzle and negation, its full result, the write mask, and the registers it
changed. What it returns, a `Trace`, is that list of steps and also the machine behind it, for
a stepper (the teaching page's, a notebook's): the register file at every step (the v[] and
c[] the program reads, then each temporary, A0.x and output once written), the components each
step reads and writes, each step's ancestors, and every value's bits.

`check_finite` counts the vertices whose outputs hold Inf or NaN and traces the first such
vertex back to the first instruction that produced a non-finite value.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from ..asm.analysis import live_masks, needed_slots, usage
from ..asm.ir import DstReg, Program, RegFile, SrcReg
from ..asm.isa import NUM_OUTPUTS, NUM_PARAMS, OUTPUT_NAMES
from ..asm.printer import format_instruction
from ..asm.semantics import Executed, Machine
from . import numerics as nm
from . import policies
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


Value = Vector | int


@dataclass(frozen=True)
class Access:
    """A register one step reads or writes, as vpasm writes it (``c[35]``, ``A0.x``; a
    relative read resolved to the c[] it reached), and which of its components."""

    register: str
    components: str


class Trace(list[TraceStep]):
    """The steps of one traced vertex (a list of `TraceStep`, as ever) and the machine they
    ran on, for stepping: ``state(k)`` is the register file after ``k`` instructions (0:
    before the first), rebuilt from the registers at the start and each step's ``changed``,
    the very numbers ``vpasm trace --json`` prints."""

    def __init__(self, steps: Iterable[TraceStep] = (), *, program: Program | None = None,
                 numerics: str | None = None, initial: Mapping[str, Value] | None = None,
                 reads: Iterable[tuple[Access, ...]] = (), writes: Iterable[Access] = ()
                 ) -> None:
        super().__init__(steps)
        self.program = program
        self.numerics = numerics or policies.default()
        #: Every register's value before the first instruction: the v[] and c[] read (shown
        #: from step 0) and those the program writes (shown once written).
        self.initial: dict[str, Value] = dict(initial or {})
        self.reads: list[tuple[Access, ...]] = list(reads)
        self.writes: list[Access] = list(writes)

    @property
    def bits_width(self) -> int:
        """32 or 64: the policy's float width, the width of the bit patterns shown."""
        return int(nm.get(self.numerics).dtype.itemsize * 8)

    def state(self, k: int) -> dict[str, Value]:
        """The register file after ``k`` steps: the inputs read, then every register written
        in the first ``k`` steps, each at its latest value."""
        if not 0 <= k <= len(self):
            raise IndexError(f"step {k}: this trace has steps 0 to {len(self)}")
        values = dict(self.initial)
        shown = {r: v for r, v in values.items() if r.startswith(("v[", "c["))}
        for s, w in zip(self[:k], self.writes, strict=False):
            if w.register in s.changed:
                values[w.register] = s.changed[w.register][1]
            shown[w.register] = values[w.register]
        return {r: shown[r] for r in sorted(shown, key=_register_order)}

    def states(self) -> list[dict[str, Value]]:
        return [self.state(k) for k in range(len(self) + 1)]

    def bits(self, value: Value) -> str:
        """A register's bits as the page and the widget show them (`bit_patterns`)."""
        return bit_patterns(value, self.bits_width)

    def first_nonfinite(self) -> int | None:
        """The first step (1-based) that writes Inf or NaN into a component, or None."""
        for k, (s, w) in enumerate(zip(self, self.writes, strict=False), start=1):
            if isinstance(s.result, int) or w.register == "A0.x":
                continue
            if not all(np.isfinite(s.result["xyzw".index(c)]) for c in w.components):
                return k
        return None

    def ancestors(self, k: int) -> list[str]:
        """For step ``k`` (1-based), each instruction's components that its result depends on
        ('' for none; the step itself gets its write mask)."""
        assert self.program is not None, "a trace made without its program"
        return ancestors(self.program, self[k - 1].index)

    def as_json(self) -> dict[str, Any]:
        """Everything a stepper shows, as JSON-ready data: the steps as ``vpasm trace
        --json`` prints them, and per step the accesses, ancestors and the register file
        with each value's bits."""
        steps = []
        for k, (s, r, w) in enumerate(zip(self, self.reads, self.writes, strict=False),
                                      start=1):
            steps.append({**s.as_dict(), "reads": [a.__dict__ for a in r],
                          "writes": w.__dict__, "ancestors": self.ancestors(k)})
        states = [[{"register": name, "value": _plain(v), "bits": self.bits(v)}
                   for name, v in st.items()] for st in self.states()]
        return {"numerics": self.numerics, "bits_width": self.bits_width, "steps": steps,
                "states": states, "first_nonfinite": self.first_nonfinite()}

    def _repr_html_(self) -> str:
        from .._display import trace_html

        return trace_html(self)

    def _repr_mimebundle_(self, include: Any = None, exclude: Any = None) -> dict[str, Any]:
        from .._display import trace_bundle

        return trace_bundle(self)

    def widget(self) -> Any:
        """The trace as a stepper widget (anywidget): forward, back, and the register file
        at each step; ``.step`` is the step shown."""
        from .._display import stepper_widget

        return stepper_widget(self)


def _plain(v: Value) -> Any:
    return v if isinstance(v, int) else list(v)


def bit_patterns(value: Value, width: int = 32) -> str:
    """A register's value as bits: the four components' IEEE patterns in hex (8 digits each
    for float32, 16 for float64), comma-separated; A0.x, an integer, as itself."""
    if isinstance(value, int):
        return str(value)
    if width == 64:
        return ",".join(f"{int(np.float64(x).view(np.uint64)):016x}" for x in value)
    return ",".join(f"{int(np.float32(x).view(np.uint32)):08x}" for x in value)


def _register_order(name: str) -> tuple[int, int, str]:
    """v[], c[], R, A0.x, o[]: in register order within each file."""
    from ..asm.isa import ATTRIB_NAMES, OUTPUT_INDEX

    inner = name[2:-1] if "[" in name else name
    if name.startswith("v["):
        return 0, ATTRIB_NAMES.get(inner, int(inner) if inner.isdigit() else 99), ""
    if name.startswith("c["):
        return 1, int(inner) if inner.isdigit() else 999, inner
    if name.startswith("R"):
        return 2, int(name[1:]), ""
    if name == "A0.x":
        return 3, 0, ""
    return 4, OUTPUT_INDEX.get(inner, 99), inner


def ancestors(program: Program, index: int) -> list[str]:
    """For instruction ``index``, the components of each instruction's result that its result
    (its write mask) depends on: liveness towards that one write, found as `slicing` finds an
    output's, by making the write an output's that nothing earlier writes."""
    head = program.instructions[:index + 1]
    taken = {i.dst.index for i in head[:-1] if i.dst.file is RegFile.OUTPUT}
    free = next((o for o in range(NUM_OUTPUTS) if o not in taken), None)
    if free is None:
        return [""] * len(program.instructions)
    last = head[-1]
    mask = "x" if last.dst.file is RegFile.ADDRESS else last.dst.mask
    retarget = replace(last, dst=DstReg(RegFile.OUTPUT, free, mask))
    masks = live_masks(replace(program, instructions=(*head[:-1], retarget)), [free])
    return masks + [""] * (len(program.instructions) - len(masks))


def trace(program: ProgramLike, attributes: Mapping[int | str, Any] | None = None,
          constants: Any = None, numerics: str | None = None) -> Trace:
    """Run one vertex (each attribute a single vector) and record every instruction: a
    `Trace`, a list of `TraceStep` that also knows the register file at every step."""
    inputs = prepare(program, attributes, constants, None, numerics, n=1)
    return _trace_inputs(inputs.program, inputs.attributes, inputs.constants, inputs.numerics)


def trace_state_program(program: ProgramLike, constants: Any = None,
                        v0: Any = (0.0, 0.0, 0.0, 1.0), numerics: str | None = None
                        ) -> list[TraceStep]:
    """`trace` for a vertex state program (!!VSP1.0): its one run (§2.14.4, v[0] = ``v0``),
    instruction by instruction; the c[] it writes are in each step's ``changed``."""
    from .runtime import prepare_state

    prog, policy, v, table = prepare_state(program, constants, v0, numerics,
                                           "trace_state_program")
    return _trace_inputs(prog, {0: v}, table, policy.name)


def _same(a: Vector | int, b: Vector | int) -> bool:
    """Whether a register kept its value: bit for bit, so a NaN that stays is no change and
    -0 becoming +0 is one."""
    return np.array_equal(np.asarray(a, dtype=np.float64).view(np.int64),
                          np.asarray(b, dtype=np.float64).view(np.int64))


def _read_register(m: Machine, src: SrcReg) -> str | None:
    """The register ``src`` reads now (a relative c[] resolved by A0.x; None outside c[])."""
    if src.file is RegFile.PARAM and src.relative:
        at = int(np.asarray(m.a0).reshape(-1)[0]) + src.index
        return f"c[{at}]" if 0 <= at < NUM_PARAMS else None
    return src.register_text()


def _accesses(m: Machine, ins: Any) -> tuple[tuple[Access, ...], Access]:
    """What ``ins`` reads (by register, the components its write mask needs) and writes."""
    dst_comps = (0,) if ins.opcode == "ARL" else ins.dst.mask_indices
    seen: dict[str, set[int]] = {}
    for src, slots in zip(ins.srcs, needed_slots(ins, dst_comps), strict=True):
        name = _read_register(m, src)
        if src.relative:
            seen.setdefault("A0.x", set()).add(0)
        if name is not None:
            seen.setdefault(name, set()).update(src.swizzle[s] for s in slots)
    reads = tuple(Access(r, "".join("xyzw"[c] for c in sorted(cs))) for r, cs in seen.items())
    write = Access("A0.x", "x") if ins.opcode == "ARL" else \
        Access(ins.dst.register_text(), ins.dst.mask)
    return reads, write


def _initial(m: Machine, program: Program) -> dict[str, Value]:
    """The registers at the start: the v[] and c[] the program reads (statically), and every
    register it writes."""
    u = usage(program)
    out: dict[str, Value] = {}
    for a in u.attributes:
        out[SrcReg(RegFile.ATTRIB, a).register_text()] = _vec(
            m.reads.attribute(a, c) for c in range(4))
    for p in u.params:
        out[f"c[{p}]"] = _snapshot(m, RegFile.PARAM, p)
    for ins in program.instructions:
        d = ins.dst
        name = "A0.x" if ins.opcode == "ARL" else d.register_text()
        out.setdefault(name, _snapshot(m, d.file, d.index))
    return out


def _trace_inputs(program: Any, attributes: dict[int, np.ndarray], constants: np.ndarray,
                  numerics: str) -> Trace:
    policy = nm.get(numerics)
    rows = {k: v[:1] for k, v in attributes.items()}
    m = machine(program, 1, rows, constants, policy)
    steps: list[TraceStep] = []
    initial = _initial(m, program)
    accesses: list[tuple[tuple[Access, ...], Access]] = []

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
            reads, write = _accesses(m, ins)
            for a in reads:  # a relative read's c[] appears from step 0 like the others
                if a.register.startswith("c[") and a.register not in initial:
                    initial[a.register] = _snapshot(m, RegFile.PARAM, int(a.register[2:-1]))
            accesses.append((reads, write))
            record(m.step(k, ins), operands, before)
    return Trace(steps, program=program, numerics=numerics, initial=initial,
                 reads=[r for r, _ in accesses], writes=[w for _, w in accesses])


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
