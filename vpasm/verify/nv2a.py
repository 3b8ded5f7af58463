"""NV2A microcode on an emulator nobody here wrote: nv2a_vsh_cpu, the C emulator of the NV2A
vertex engine that the ``nv2a-debug`` package builds and wraps, run as published, against
``vpasm run --numerics spec``, and, at each departure, against the machine itself (``--numerics
nv2a``, the NV2A as measured on an Xbox): which side the hardware takes.

The emulator computes in the host's IEEE float32 (round to nearest, denormals kept), so it and
the spec agree within the spec's error envelope (`tolerance.output_bounds`, the same model the
GL cross-check uses), not bit for bit. Where it departs from the spec's semantics, a component
it decides is classified instead of compared: the `Departure` classes, each traced to the
emulator's code and the spec clause it breaks (spec/DEVIATIONS.md, "nv2a_vsh_cpu"). They are
found by running the spec's error model under an arithmetic that also marks, vertex by vertex,
every value a departure may have changed (`Marks`), so the classification is per component and
per vertex, never per program.

Where the envelope is infinite (a value near FLT_MAX, a comparison or floor that may go either
way), a component counts as unbounded, except that a non-finite exact result must come out the
same (both NaN, or the same infinity).
"""

from __future__ import annotations

import enum
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..asm.errors import InputError
from ..asm.ir import Program, RegFile
from ..asm.isa import HPOS, OUTPUT_NAMES
from ..asm.nv2a import Microcode, encode, lower
from ..asm.nv2a.layout import CONSTANT_BASE, NUM_HW_CONSTANTS, OUTPUT_TO_HW, attribute_map
from ..asm.semantics import Arithmetic, Machine
from ..sim import policies
from ..sim.backends import RunInputs
from ..sim.runtime import run, run_state_program
from .crosscheck import compare, random_inputs
from .tolerance import INF, Bounded, BoundReads, Bounds

#: The emulator is judged against the spec's reading (the default policy), which its departures
#: are measured from.
SPEC = policies.default()
#: The policy that models the machine itself (nv2a), which says which side of a departure the
#: hardware takes; None where none is registered.
MACHINE = policies.machine()

# ----------------------------------------------------------------------------- the emulator


def _emulator() -> tuple[Any, Any]:
    """nv2a-debug's bindings of nv2a_vsh_cpu (an InputError saying how to get them)."""
    try:
        from nv2a_debug.py_nv2a_vsh_emu import Nv2aVshEmuState, Nv2aVshStep
    except ImportError as exc:
        raise InputError("running microcode needs the nv2a-debug package, whose install "
                         f"builds the nv2a_vsh_cpu emulator with a C compiler ({exc})") from None
    return Nv2aVshEmuState, Nv2aVshStep


def _context(constants: np.ndarray) -> list[list[Any]]:
    """All 192 hardware constants: VP1.x's c[k] at CONSTANT_BASE + k, the rest 0."""
    table = np.zeros((NUM_HW_CONSTANTS, 4), dtype=np.float32)
    table[CONSTANT_BASE:CONSTANT_BASE + 96] = constants
    return [[f"c{k}", *map(float, table[k])] for k in range(NUM_HW_CONSTANTS)]


def _program(mc: Microcode) -> list[Any]:
    _, step = _emulator()
    return [step(list(words)) for words in mc.words]


def emulate(mc: Microcode, attributes: Mapping[int, np.ndarray], constants: np.ndarray,
            n: int) -> dict[int, np.ndarray]:
    """Run vertex program microcode on nv2a_vsh_cpu for ``n`` vertices. ``attributes`` maps a
    VP1.x attribute register to (n, 4) or (1, 4) float32 values, ``constants`` are the 96
    program parameters; returns {IR output index: (n, 4) float32} for every output the NV2A
    has. Registers start as the spec says: temporaries 0, outputs (0, 0, 0, 1), A0 0."""
    state_type, _ = _emulator()
    steps = _program(mc)
    inputs = attribute_map(mc.attributes)
    state = state_type()
    temps = [[f"R{k}", 0.0, 0.0, 0.0, 0.0] for k in range(12)]
    outputs = [[f"o{k}", 0.0, 0.0, 0.0, 1.0] for k in range(13)]
    data = {inputs[k]: np.asarray(v, dtype=np.float32) for k, v in attributes.items()}
    got = np.empty((n, 13, 4), dtype=np.float32)
    state.set_state([], _context(np.asarray(constants, dtype=np.float32)), [], [], [])
    for v in range(n):
        regs = [[f"v{hw}", *map(float, a[v if a.shape[0] > 1 else 0])]
                for hw, a in data.items()]
        state.set_state(regs, [], temps, outputs, [0.0, 0.0, 0.0, 0.0])
        for step in steps:
            state.apply(step)
        got[v] = [r[1:] for r in state.to_dict(inputs_only=False)["output"]]
    return {o: got[:, hw].copy() for o, hw in OUTPUT_TO_HW.items()}


def emulate_state(mc: Microcode, constants: np.ndarray, v0: Sequence[float]) -> np.ndarray:
    """Run vertex state program microcode once with v[0] = ``v0``: the new (96, 4) c[]."""
    state_type, _ = _emulator()
    state = state_type()
    state.set_state([["v0", *map(float, v0)]], _context(np.asarray(constants, np.float32)),
                    [[f"R{k}", 0.0, 0.0, 0.0, 0.0] for k in range(12)],
                    [[f"o{k}", 0.0, 0.0, 0.0, 1.0] for k in range(13)], [0.0, 0.0, 0.0, 0.0])
    for step in _program(mc):
        state.apply(step)
    table = state.to_dict(inputs_only=False)["constant"]
    return np.array([r[1:] for r in table[CONSTANT_BASE:CONSTANT_BASE + 96]], dtype=np.float32)


# ----------------------------------------------------------------------------- departures

class Departure(enum.IntFlag):
    """Where nv2a_vsh_cpu computes something else than the spec (spec/DEVIATIONS.md)."""

    ARL = enum.auto()  # ARL never writes A0 (its step parser gives A0 a write mask of 0)
    LOG_EXPONENT = enum.auto()  # LOG.x of 0 < |x| < 1 wraps (an unsigned exponent)
    LOG_NAN = enum.auto()  # LOG of NaN: x and y from NaN's bits, not NaN
    EXP_FRACTION = enum.auto()  # EXP's y where the spec's special values give 0
    LIT_POWER = enum.auto()  # LIT's z uses D3D's y > 0 test (0 for y <= 0, any w)
    LIT_NAN = enum.auto()  # LIT with NaN operands: numbers where the spec gives NaN
    DOT_CLAMP = enum.auto()  # an infinite dot product comes out as +-FLT_MAX
    NAN_SELECT = enum.auto()  # MIN/MAX/SLT/SGE give a number for a NaN operand
    ZERO_TIMES = enum.auto()  # IEEE 0 * Inf = NaN where the spec gives 0
    RCC_CLAMP = enum.auto()  # RCC's clamp bounds are not exactly 2^-64 and 2^64


@dataclass
class Marked:
    """A value and bound of the error model, and per vertex the departures that may have
    changed it."""

    b: Bounded
    m: np.ndarray


def _any_nan(*xs: Bounded) -> np.ndarray:
    return np.logical_or.reduce([np.isnan(x.v) for x in xs])


def _maybe_zero(x: Bounded) -> np.ndarray:
    with np.errstate(invalid="ignore"):
        return ~(np.abs(x.v) > x.e)


def _zero_times(a: Bounded, b: Bounded) -> np.ndarray:
    """Where a product may be 0 * (Inf or NaN): 0 under the spec, NaN in IEEE."""
    return ((_maybe_zero(a) & ~np.isfinite(b.v)) | (_maybe_zero(b) & ~np.isfinite(a.v)))


class Marks(Arithmetic):
    """The error model's arithmetic (`tolerance.Bounds`) with departure marks alongside: a
    result carries its operands' marks and those its own operation adds, vertex by vertex."""

    def __init__(self, n: int) -> None:
        self.n, self.bounds = n, Bounds(n)

    def _m(self, *xs: Marked, extra: tuple[tuple[Departure, np.ndarray], ...] = ()
           ) -> np.ndarray:
        m = np.zeros(self.n, dtype=np.int64)
        for x in xs:
            m = m | x.m
        for flag, where in extra:
            m = m | np.where(where, int(flag), 0)
        return m

    def const(self, x: float) -> Marked:
        return Marked(self.bounds.const(x), np.zeros(self.n, dtype=np.int64))

    def neg(self, x: Marked) -> Marked:
        return Marked(self.bounds.neg(x.b), x.m)

    def add(self, a: Marked, b: Marked) -> Marked:
        return Marked(self.bounds.add(a.b, b.b), self._m(a, b))

    def mul(self, a: Marked, b: Marked) -> Marked:
        return Marked(self.bounds.mul(a.b, b.b),
                      self._m(a, b, extra=((Departure.ZERO_TIMES, _zero_times(a.b, b.b)),)))

    def dot(self, terms: Sequence[Any]) -> Marked:
        flat: list[Marked] = []
        zero = np.zeros(self.n, dtype=bool)
        for t in terms:
            if isinstance(t, tuple):
                flat.extend(t)
                zero |= _zero_times(t[0].b, t[1].b)
            else:
                flat.append(t)
        r = self.bounds.dot([(t[0].b, t[1].b) if isinstance(t, tuple) else t.b for t in terms])
        return Marked(r, self._m(*flat, extra=((Departure.ZERO_TIMES, zero),
                                               (Departure.DOT_CLAMP, np.isinf(r.v)))))

    def _select(self, r: Bounded, a: Marked, b: Marked) -> Marked:
        return Marked(r, self._m(a, b, extra=((Departure.NAN_SELECT, _any_nan(a.b, b.b)),)))

    def min(self, a: Marked, b: Marked) -> Marked:
        return self._select(self.bounds.min(a.b, b.b), a, b)

    def max(self, a: Marked, b: Marked) -> Marked:
        return self._select(self.bounds.max(a.b, b.b), a, b)

    def slt(self, a: Marked, b: Marked) -> Marked:
        return self._select(self.bounds.slt(a.b, b.b), a, b)

    def sge(self, a: Marked, b: Marked) -> Marked:
        return self._select(self.bounds.sge(a.b, b.b), a, b)

    def abs(self, x: Marked) -> Marked:  # never reached: ABS is lowered to MAX(x, -x)
        return Marked(self.bounds.abs(x.b), x.m)

    def arl(self, t: Marked) -> Marked:
        a0 = self.bounds.arl(t.b)
        # The emulator's A0 stays 0: a relative read is off wherever the spec's A0 is not 0.
        return Marked(a0, self._m(t, extra=((Departure.ARL, (a0.v != 0) | (a0.e > 0)),)))

    def rcp(self, t: Marked) -> Marked:
        return Marked(self.bounds.rcp(t.b), t.m)

    def rcc(self, t: Marked) -> Marked:
        with np.errstate(all="ignore"):
            r = np.abs(1.0 / t.b.v)
            slack = np.abs(r) * (t.b.e / np.abs(t.b.v)) + np.abs(r) * 2.0**-20
            lo, hi = r - slack, r + slack
            # Its clamps are 5.42101e-20 (below 2^-64, and negative for a +0 result: RCC of
            # +-Inf) and 1.884467e19 (above 2^64), where the spec's are 2^-64 and 2^64.
            near = (lo < 2.0**-64) | ((hi > 2.0**64) & (lo <= float(np.float32(1.884467e19))))
            near |= np.isnan(slack)
        return Marked(self.bounds.rcc(t.b), self._m(t, extra=((Departure.RCC_CLAMP, near),)))

    def rsq(self, t: Marked) -> Marked:
        return Marked(self.bounds.rsq(t.b), t.m)

    def exp(self, t: Marked) -> list[Marked]:
        qx, qy, qz = self.bounds.exp(t.b)
        with np.errstate(invalid="ignore"):
            # The spec's EXP(+-Inf), overflow and underflow give y = 0; the emulator keeps
            # t - floor(t) (NaN for +-Inf).
            special = ~((t.b.v - t.b.e >= -126) & (t.b.v + t.b.e < 128))
        return [Marked(qx, t.m),
                Marked(qy, self._m(t, extra=((Departure.EXP_FRACTION, special),))),
                Marked(qz, t.m)]

    def log(self, t: Marked) -> list[Marked]:
        qx, qy, qz = self.bounds.log(t.b)
        with np.errstate(invalid="ignore"):
            a = np.abs(t.b.v)
            small = (a - t.b.e < 1) & (a + t.b.e > 0)
        nan = np.isnan(t.b.v)
        return [Marked(qx, self._m(t, extra=((Departure.LOG_EXPONENT, small),
                                              (Departure.LOG_NAN, nan)))),
                Marked(qy, self._m(t, extra=((Departure.LOG_NAN, nan),))), Marked(qz, t.m)]

    def lit(self, x: Marked, y: Marked, w: Marked) -> list[Marked]:
        ly, lz = self.bounds.lit(x.b, y.b, w.b)
        with np.errstate(invalid="ignore"):
            lit = ~(x.b.v + x.b.e <= 0)  # x may be > 0
            dark_y = ~(y.b.v - y.b.e > 0)  # y may be <= 0
            low_w = ~(w.b.v - w.b.e > 0)  # w may be <= 0
        nan_x = np.isnan(x.b.v)
        nan_yw = lit & (np.isnan(y.b.v) | np.isnan(w.b.v))
        return [Marked(ly, self._m(x, extra=((Departure.LIT_NAN, nan_x),))),
                Marked(lz, self._m(x, y, w, extra=((Departure.LIT_POWER, lit & dark_y & low_w),
                                                    (Departure.LIT_NAN, nan_x | nan_yw))))]


class _MarkedReads:
    """The error model's reads (`tolerance.BoundReads`), unmarked; for a state program (one
    run, ``state``) its c[] writes, which later reads see (§2.14.4)."""

    def __init__(self, inputs: RunInputs, state: bool = False) -> None:
        self.bounds, self.n, self.state = BoundReads(inputs), inputs.n, state
        self.written: dict[tuple[int, int], Marked] = {}

    def _plain(self, b: Bounded) -> Marked:
        return Marked(b, np.zeros(self.n, dtype=np.int64))

    def attribute(self, index: int, comp: int) -> Marked:
        return self._plain(self.bounds.attribute(index, comp))

    def parameter(self, index: int, comp: int) -> Marked:
        if (index, comp) in self.written:
            return self.written[(index, comp)]
        return self._plain(self.bounds.parameter(index, comp))

    def relative(self, a0: Marked, offset: int, comp: int) -> Marked:
        if not self.state:
            return Marked(self.bounds.relative(a0.b, offset, comp), a0.m)
        k = int(a0.b.v[0]) + offset  # one run: one address (ARL clamps it to a finite number)
        base = self.parameter(k, comp) if 0 <= k < 96 else self._plain(
            Bounded(np.zeros(self.n), np.zeros(self.n)))
        return Marked(Bounded(base.b.v, np.where(a0.b.e > 0, INF, base.b.e)), base.m | a0.m)

    def write_parameter(self, index: int, comp: int, value: Marked) -> None:
        self.written[(index, comp)] = value


# ----------------------------------------------------------------------------- comparison

@dataclass
class Disagreement:
    vertex: int
    register: str
    component: str
    spec: float
    emulator: float
    bound: float


@dataclass
class EmulatorReport:
    """Components compared: ``equal`` (same bits or both NaN), ``within`` the envelope,
    ``unbounded`` (an infinite envelope), decided by a departure (per class), and ``beyond``:
    the disagreements nothing explains (none, for a correct encoder)."""

    program: str
    slots: int
    n: int
    equal: int = 0
    within: int = 0
    unbounded: int = 0
    departures: dict[str, int] = field(default_factory=dict)
    beyond: list[Disagreement] = field(default_factory=list)
    #: Per departure class, which side the machine takes at the components it decides, as the
    #: ``nv2a`` policy (the NV2A as measured on an Xbox) computes them: ``spec`` (the machine's
    #: value is the spec's, or nearer it), ``emulator`` (the emulator's, or nearer), ``both``
    #: (the two agree there) or ``neither`` (each as far, but neither equal). Empty where no
    #: policy models the machine.
    machine_sides: dict[str, dict[str, int]] = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        return not self.beyond

    @property
    def components(self) -> int:
        return self.equal + self.within + self.unbounded + sum(self.departures.values()) + len(
            self.beyond)


def _sides(report: EmulatorReport, marks: np.ndarray, spec: np.ndarray, emu: np.ndarray,
           machine: np.ndarray) -> None:
    """For each departure class, which side the machine's value (``machine``) is on at the
    components the class decides: equal (NaN equal to NaN), else the nearer one."""
    m64, s64, e64 = (np.asarray(x, dtype=np.float64) for x in (machine, spec, emu))

    def distance(x: np.ndarray) -> np.ndarray:
        with np.errstate(invalid="ignore"):
            d = np.abs(x - m64)
        d = np.where((x == m64) | (np.isnan(x) & np.isnan(m64)), 0.0, d)
        return np.where(np.isnan(d), np.inf, d)  # a NaN on one side only: as far as it gets

    ds, de = distance(s64), distance(e64)
    for flag in Departure:
        hit = ((marks & int(flag)) != 0) & ((marks & (int(flag) - 1)) == 0)
        if not hit.any():
            continue
        sides = report.machine_sides.setdefault(flag.name, {})
        for side, where in (("both", (ds == 0) & (de == 0)), ("spec", ds < de),
                            ("emulator", de < ds), ("neither", (ds == de) & (ds > 0))):
            count = int((hit & where).sum())
            if count:
                sides[side] = sides.get(side, 0) + count


def _judge(report: EmulatorReport, register: str, spec: np.ndarray, emu: np.ndarray,
           model: list[Marked], machine: np.ndarray | None = None) -> None:
    bound = np.stack([m.b.e for m in model], axis=1) * 2.0  # each side within e of exact
    exact = np.stack([m.b.v for m in model], axis=1)
    marks = np.stack([m.m for m in model], axis=1)
    _, _, beyond = compare(spec, emu, bound)
    s64, e64 = spec.astype(np.float64), emu.astype(np.float64)
    same = (np.isnan(s64) & np.isnan(e64)) | (s64 == e64)
    unbounded = ~np.isfinite(bound)
    # Where the spec gives the non-finite exact result, the emulator must give it too, even
    # where the envelope is infinite.
    strict = unbounded & ((np.isnan(exact) & np.isnan(s64)) | (np.isinf(exact) & (
        exact == s64)))
    beyond = (beyond | (strict & ~same)) & (marks == 0)
    for flag in Departure:
        hit = (marks & int(flag)) != 0
        # A component several departures touch counts under the first.
        first = hit & ((marks & (int(flag) - 1)) == 0)
        if first.any():
            report.departures[flag.name] = report.departures.get(flag.name, 0) + int(first.sum())
    if machine is not None:
        _sides(report, marks, spec, emu, machine)
    clean = marks == 0
    report.equal += int((same & clean).sum())
    report.unbounded += int((unbounded & ~same & ~beyond & clean).sum())
    report.within += int((~same & ~unbounded & ~beyond & clean).sum())
    for v, c in zip(*np.nonzero(beyond), strict=True):
        report.beyond.append(Disagreement(int(v), register, "xyzw"[c], float(spec[v, c]),
                                          float(emu[v, c]), float(bound[v, c])))


def _full(values: Any) -> np.ndarray:
    """(rows, k) attribute values as (rows, 4) float32: y and z default to 0, w to 1."""
    a = np.asarray(values, dtype=np.float32)
    a = a.reshape(1, -1) if a.ndim == 1 else a
    if a.ndim != 2 or not 1 <= a.shape[1] <= 4:
        raise InputError(f"an attribute is (n, 1..4) values, not shape {a.shape}")
    out = np.tile(np.array([0, 0, 0, 1], dtype=np.float32), (a.shape[0], 1))
    out[:, :a.shape[1]] = a
    return out


def check_emulator(program: Program, attributes: Mapping[int, np.ndarray] | None = None,
                   constants: np.ndarray | None = None, n: int = 64, seed: int = 0,
                   extremes: bool = False, pair: bool = False, name: str = "<program>",
                   ) -> EmulatorReport:
    """Encode ``program`` (index attribute map, so every register encodes), run it on
    nv2a_vsh_cpu and under ``spec``, and judge every output component (every c[] component of
    a state program). Without ``attributes``, ``n`` vertices of random inputs
    (`crosscheck.random_inputs`, with ``extremes`` one value in eight special). Where a policy
    models the machine (``nv2a``), the components a departure decides are also run under it,
    and the report says which side the machine takes (``machine_sides``)."""
    mc = encode(program, pair=pair, attributes="index")
    if attributes is None:
        attributes, random_constants = random_inputs(program, n, seed, extremes)
        if constants is None:
            constants = random_constants
    consts = np.asarray(constants if constants is not None else np.zeros((96, 4)),
                        dtype=np.float32)
    attrs = {k: _full(v) for k, v in attributes.items()}
    for k in sorted({s.index for i in program.instructions for s in i.srcs
                     if s.file is RegFile.ATTRIB} - set(attrs)):
        attrs[k] = _full([[0.0, 0.0, 0.0, 1.0]])  # §2.14.1.1: what an unset attribute holds
    n = max((a.shape[0] for a in attrs.values()), default=1) if attributes else n
    report = EmulatorReport(name, len(mc.words), n)
    low = lower(program)
    if program.is_state_program:
        v0 = attrs[0][0] if 0 in attrs else np.array([0, 0, 0, 1], dtype=np.float32)
        ours = run_state_program(program, consts, v0.tolist(), numerics=SPEC)
        theirs = emulate_state(mc, consts, v0.tolist())
        reads = _MarkedReads(RunInputs(low, 1, {0: v0.reshape(1, 4)}, consts, (), SPEC),
                             state=True)
        Machine(low, Marks(1), reads).run()
        hw = (run_state_program(program, consts, v0.tolist(), numerics=MACHINE)
              if MACHINE is not None else None)
        for k in sorted({i.dst.index for i in program.instructions
                         if i.dst.file is RegFile.PARAM}):
            _judge(report, f"c[{k}]", ours[k:k + 1], theirs[k:k + 1],
                   [reads.parameter(k, c) for c in range(4)],
                   None if hw is None else hw[k:k + 1])
        return report
    written = sorted({i.dst.index for i in program.instructions
                      if i.dst.file is RegFile.OUTPUT} | {HPOS})
    ours = run(program, attrs, consts, outputs=written, numerics=SPEC,
               n=None if attrs else n)
    theirs = emulate(mc, attrs, consts, n)
    inputs = RunInputs(low, n, {k: a if a.shape[0] == n else np.broadcast_to(a, (n, 4))
                                for k, a in attrs.items()}, consts, tuple(written), SPEC)
    m = Machine(low, Marks(n), _MarkedReads(inputs)).run()
    hw = (run(program, attrs, consts, outputs=written, numerics=MACHINE,
              n=None if attrs else n) if MACHINE is not None else None)
    for o in written:
        _judge(report, f"o[{OUTPUT_NAMES[o]}]", ours[OUTPUT_NAMES[o]], theirs[o],
               list(m.outputs[o]), None if hw is None else hw[OUTPUT_NAMES[o]])
    return report

