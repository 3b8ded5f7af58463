"""The SIMD executor's fused tier: a plan lowered to one compiled loop over the vertices.

The NumPy plan (`simd`) makes one pass over memory per step: a program of 45 steps reads and
writes chunk buffers 45 times per vertex, and on several threads the GIL hand-offs between
those short NumPy calls eat the second core. Here the same plan, step for step, becomes the
body of one loop: each vertex's values live in CPU registers, the attributes are read once and
the outputs written once, and each thread runs its share of the vertices in one call that holds
no GIL (numba, ``nogil=True``). A whole-plan kernel needs no chunk buffers: nothing beyond
the inputs and the outputs.

The plan is the one the NumPy tier runs: the same liveness, CSE and constant folding, the same
operations in the same order. Each step becomes a call of the policy's own scalar function for
it (the ``OPS`` table of its module, `vpasm.sim.policies`) -- the very function the NumPy tier
and the reference executor run over arrays -- in the CPU's default mode, with no contraction
into fused multiply-adds and no reassociation (numba leaves fast-math off), and with vpasm's
own exp2/log2 (`vpasm.sim.fmath`); so the tiers agree to the bit under every policy, and tests
hold them (and `reference`) to it.
``spec``'s round-toward-zero is emulated exactly there (no rounding mode is switched), so a
``spec`` kernel gives the same bits on any CPU.

The loop's source is plain Python in numba's nopython subset, generated from the plan with
every constant read from a table argument, so one compiled kernel serves every run of the same
program shape whatever the constants (frames of an animation, other lights). Kernels are kept
in memory and, through numba's own cache, on disk, under a name that carries the hash of every
source they can inline (`vpasm.sim.jitcache`: a changed policy or an upgrade recompiles).
"""

from __future__ import annotations

import hashlib
import importlib.util
import threading
from collections import OrderedDict
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .. import jitcache, policies
from .. import numerics as nm
from ..policies import common
from ..policies.arrays import LIT_PARTS
from . import RunInputs, parallel, scalar
from .plan import Buf, Const, Op, Plan, Step

# Attribute dtypes the kernel reads (others keep the NumPy plan, which converts anything).
_ATTRIBUTE_DTYPES = (np.dtype(np.float32), np.dtype(np.float64))


class KernelWarning(RuntimeWarning):
    """A fused kernel could not run (its plan then runs on NumPy, with the same bits)."""


def available() -> bool:
    """Whether numba can be imported (the fused tier's one dependency)."""
    return importlib.util.find_spec("numba") is not None


@dataclass(frozen=True)
class Lowered:
    """A plan as a kernel: its source, the table of constants it reads by index (policy
    dtype), and its arguments."""

    source: str
    table: np.ndarray  # constants, folded values, 0, 1, the canonical NaN
    attributes: tuple[int, ...]  # attribute registers, in argument order
    columns: tuple[np.ndarray, ...]  # c[] component columns read relative to A0
    outputs: tuple[int, ...]  # output registers, in argument order

    @property
    def key(self) -> str:
        return hashlib.sha256(self.source.encode()).hexdigest()[:24]


@dataclass
class _Item:
    """A piece of a kernel's body: its lines, the locals it reads and writes, and the mode it
    must run in ("rz": the CPU's round-toward-zero + FTZ + DAZ mode; None: either)."""

    mode: str | None
    reads: tuple[str, ...]
    writes: tuple[str, ...]
    lines: list[str] = field(default_factory=list)
    #: How LLVM takes a loop holding the item (`_kind`): "vector" (vectorised unasked),
    #: "apart" (the same, but faster in a loop of its own), "tables" (reads vpasm's exp2/log2
    #: tables: vectorised when told, `text`) or "scalar" (cannot be vectorised). Items of the
    #: last three kinds get loops of their own (`_loops`).
    kind: str = "vector"
    #: A local counted in the block (`_Source.count`): the item's loop runs only where it is
    #: not 0, and may write again locals an earlier loop defined (a fix-up of some lanes).
    guard: str | None = None


class _Source:
    """Builds a kernel's text: a prologue of table reads, then the loops over each block."""

    def __init__(self, policy: policies.Policy, hardware: bool = False) -> None:
        self.policy = policy
        self.dtype = policy.dtype
        self.hardware = hardware  # the policy's add/sub/mul on the CPU's round-toward-zero mode
        self.table: list[Any] = []
        self.index: dict[bytes, int] = {}
        self.items: list[_Item] = []
        self.loads: list[str] = []  # raw attribute reads, AoS -> scratch columns
        self.stores: list[tuple[str, str]] = []  # (output element, scratch column or value)
        self.ints: set[str] = set()  # locals that hold A0 (int32)
        self.counts: list[str] = []  # per-block counters (`count`), 0 at each block's start
        self.columns: list[np.ndarray] = []  # c[] columns read relative to A0: g0, g1, ...
        self.zero, self.one = self.const(0.0), self.const(1.0)
        self.nan = self.const(nm.CANONICAL_NAN)

    def const(self, value: Any) -> str:
        """A local name for a constant of the policy dtype (its bits, NaN payloads and zero
        signs kept)."""
        v = np.asarray(value).astype(self.dtype)[()]
        key = v.tobytes()
        if key not in self.index:
            self.index[key] = len(self.table)
            self.table.append(v)
        return f"k{self.index[key]}"

    def column(self, column: np.ndarray) -> str:
        if not any(column is c for c in self.columns):
            self.columns.append(column)
        return f"g{next(j for j, c in enumerate(self.columns) if c is column)}"

    def begin(self, reads: tuple[str, ...], writes: tuple[str, ...],
              mode: str | None = None, kind: str = "vector", guard: str | None = None) -> None:
        self.items.append(_Item(mode, reads, writes, kind=kind, guard=guard))

    def count(self, name: str) -> str:
        """A counter local, set to 0 before each block's loops (a sum over the block's lanes,
        which LLVM vectorises as a reduction)."""
        self.counts.append(name)
        return name

    def line(self, text: str) -> None:
        self.items[-1].lines.append(text)

    def val(self, v: Any) -> str:
        """The kernel's name for a plan operand: a table local or a buffer's local."""
        if isinstance(v, Const):
            return self.const(v.value)
        if isinstance(v, Buf):
            return f"b{v.id}"
        raise AssertionError(f"unexpected plan operand {v!r}")

    def fn(self, op: str) -> str:
        """The kernel's name for the policy's scalar function ``op`` (its ``OPS`` table; on the
        hardware mode its ``HARDWARE_OPS`` where the operation has one), bound by the
        prologue `text` writes."""
        if self.hardware and op in self.policy.arithmetic.HARDWARE_OPS:
            return f"_hw_{op}"
        if op not in self.policy.ops:
            raise AssertionError(f"policy {self.policy.name} has no operation {op!r}")
        return f"_{op}"

    def load(self, name: str, expr: str) -> None:
        """Local ``name`` = ``expr`` (an attribute element at vertex ``i``), read through a
        scratch column that the block's first loop fills."""
        self.loads.append(expr)
        self.begin((), (name,))
        self.line(f"{name} = s[{(len(self.loads) - 1) * BLOCK} + j]")

    def store(self, target: str, value: str, reads: tuple[str, ...]) -> None:
        """Output element ``target`` (at vertex ``i``) gets ``value``: a per-vertex value (one
        that ``reads`` locals) goes through a scratch column, a constant is written
        directly."""
        if not reads:
            self.stores.append((target, value))
            return
        col = f"o_{len(self.stores)}"
        self.begin(reads, (col,))
        self.line(f"{col} = {value}")
        self.stores.append((target, col))

    def _loops(self) -> list[list[_Item]]:
        """The items in runs of one mode and one kind (`_kind`): each run becomes a loop over
        the block. LLVM's loop vectoriser takes a loop whole or not at all, so a step it
        cannot vectorise in a loop of its own leaves the loops around it vectorised; and the
        steps reading vpasm's tables, in loops of their own marked for vectorisation, leave
        the width of the loops around them to the cost model (measured: merged into nv2a's
        body and marked, the lecture kernel ran 2.6x slower; apart, 1.07x faster)."""
        loops: list[list[_Item]] = []
        mode: str | None = None
        kind = "vector"
        guarded = False
        for item in self.items:
            if loops and not guarded and item.guard is None and item.kind == kind and (
                    item.mode is None or item.mode == mode or mode is None):
                loops[-1].append(item)
                mode = mode or item.mode
            else:
                loops.append([item])
                mode, kind = item.mode, item.kind
            guarded = item.guard is not None  # a guarded loop holds its own item only
        return loops

    def text(self, data_args: list[str]) -> str:
        """The kernel: vertices in blocks of BLOCK. Per block, the attributes are read into
        scratch columns, the body runs over the block reading and writing only contiguous
        scratch columns (so LLVM vectorises it: every access is unit-stride into one array at
        constant offsets), and the outputs are written from them. Under spec on the hardware
        mode, the body is cut into loops of one rounding mode each, the CPU switched between
        them; a step that cannot run in vector lanes gets a loop of its own (`_loops`); values
        that cross from one loop to another go through scratch columns too.

        What LLVM makes of the loops (numba's ``inspect_asm``/``inspect_llvm`` on `kernel`,
        with LLVM's ``-pass-remarks=loop-vectorize``; AVX2, Zen 3, numba 0.6x), issue 22:

        * the body loops vectorise, 8 float32 or 4 float64 lanes, under every policy: every
          policy function is a straight line of selects (no branch, no call once inlined),
          every access unit-stride at a constant offset into ``s``; fast's IEEE ops become
          packed ops one for one, spec's truncation (`common.rz_finish`) packed float64 and
          int64 bit operations, nv2a's adder packed int32 shifts and blends (the widest:
          about 220 instructions per 8 lanes for a DP4 with its four products, which is
          why nv2a stays behind);
        * a loop holding EXP or a LIT whose power is not multiplied out (nv2a's LIT always)
          vectorises because it is told to (`fmath.vectorize_loop` as its last statement):
          unasked, the cost model declines it ("vectorization is not beneficial": on a CPU
          whose gathers LLVM does not count as fast, Zen 3's, each read of vpasm's exp2/log2
          tables becomes an extract, a scalar load and an insert per lane). The reads do cost that,
          but the rest of exp2/log2 runs 4 lanes wide: on Zen 3 a loop of pow_64_zero_rule
          went 35 -> 11 ns per element, log2_64 12 -> 6; in the kernels (one thread, old and
          new side by side) the lecture program at power 32 went 48 -> 30 ns per vertex under
          spec, 43 -> 31 under exact, 95 -> 90 under nv2a, EXP 1.7x faster. Same bits: the
          lanes do the scalar code's IEEE operations, and read the same table entries;
        * a LIT whose power is a constant integer multiplied out where that decides the
          policy's answer (`_lit_wide`: spec above 16, nv2a from 2) vectorises unasked in a
          loop of its own ("apart": merged into nv2a's body loop it made that loop slower),
          its product's per-block count of undecided lanes an integer reduction; the
          policy's pow runs, in a loop told to vectorise, only for a block that needs it;
        * LOG vectorises as EXP does, told to: it splits |t| on the bits (`common.log_parts`,
          nv2a's own; libm's ``math.frexp``, a call, had kept its loop scalar: "Control flow
          cannot be substituted for a select"), and its log2 reads vpasm's tables;
        * the attribute loop and the output loop stay scalar ("cannot identify array
          bounds": AoS rows with a stride known only at run time); they move the bytes a
          copy moves, and ``fast`` runs at the copy's rate with them."""
        loops = self._loops()
        defined_in: dict[str, int] = {}
        crossing: list[str] = []  # locals read in a later loop than the one defining them
        for n, items in enumerate(loops):
            for item in items:
                for r in item.reads:
                    if defined_in.get(r, n) != n and r not in crossing:
                        crossing.append(r)
                for w in item.writes:
                    defined_in.setdefault(w, n)
        outs = [t for _, t in self.stores if t.startswith("o_")]
        floats = [c for c in [*crossing, *outs] if c not in self.ints]
        ints = [c for c in crossing if c in self.ints]
        col = {c: len(self.loads) + j for j, c in enumerate(floats)}
        icol = {c: j for j, c in enumerate(ints)}

        def ref(c: str) -> str:
            return f"si[{icol[c] * BLOCK} + j]" if c in icol else f"s[{col[c] * BLOCK} + j]"

        args = ["start", "stop", "k", *(f"g{j}" for j in range(len(self.columns))), *data_args]
        dtype = "np.float64" if self.dtype == np.float64 else "np.float32"
        mod = self.policy.arithmetic.__name__
        lines = ['"""A vpasm kernel, generated from a plan (vpasm.sim.backends.fused)."""',
                 f"# sources {jitcache.source_key()}", "import numpy as np", "",
                 "from vpasm.sim import fmath",
                 "from vpasm.sim.backends import scalar as S",
                 "from vpasm.sim.policies import common", f"import {mod} as P", "",
                 *(f"_{op} = P.OPS[{op!r}]" for op in self.policy.ops),
                 *(f"_hw_{op} = P.HARDWARE_OPS[{op!r}]" for op in (
                     self.policy.arithmetic.HARDWARE_OPS if self.hardware else ())),
                 "", "", f"def kernel({', '.join(args)}):",
                 *(f"    k{j} = k[{j}]" for j in range(len(self.table))),
                 f"    s = np.empty({max(1, len(self.loads) + len(floats)) * BLOCK}, {dtype})"]
        if ints:
            lines.append(f"    si = np.empty({len(ints) * BLOCK}, np.int32)")
        if any(item.mode == "rz" for item in self.items):
            lines.append("    default = S.get_mxcsr()")
        lines += [f"    for first in range(start, stop, {BLOCK}):",
                  f"        m = min({BLOCK}, stop - first)",
                  *(f"        {c} = 0" for c in self.counts)]
        if self.loads:
            lines += ["        for j in range(m):", "            i = first + j",
                      *(f"            s[{c * BLOCK} + j] = {e}" for c, e in enumerate(self.loads))]
        for n, items in enumerate(loops):
            rz = any(item.mode == "rz" for item in items)
            if rz:
                lines.append("        S.set_mxcsr(S.toward_zero(default))")
            reads = [c for c in crossing if defined_in[c] < n and any(
                c in item.reads for item in items)]
            guard = items[0].guard
            # A guarded loop's writes all go back: they overwrite an earlier loop's values.
            writes = [c for item in items for c in item.writes
                      if (c in crossing and (defined_in[c] == n or guard)) or c in outs]
            pad = "    " if guard else ""
            lines += [*([f"        if {guard} != 0:"] if guard else []),
                      f"        {pad}for j in range(m):",
                      *(f"            {pad}{c} = {ref(c)}" for c in reads),
                      *(f"            {pad}{ln}" for item in items for ln in item.lines),
                      *(f"            {pad}{ref(c)} = {c}" for c in writes),
                      *([f"            {pad}fmath.vectorize_loop()"]
                        if items[0].kind == "tables" else [])]
            if rz:
                lines.append("        S.set_mxcsr(default)")
        if self.stores:
            lines += ["        for j in range(m):", "            i = first + j",
                      *(f"            {t} = {ref(v) if v in col else v}"
                        for t, v in self.stores)]
        return "\n".join([*lines, ""])

    def lowered(self, data_args: list[str], attributes: tuple[int, ...] = (),
                outputs: tuple[int, ...] = ()) -> Lowered:
        return Lowered(self.text(data_args), np.array(self.table, dtype=self.dtype),
                       attributes, tuple(self.columns), outputs)


def accepts(fused: Lowered, inputs: RunInputs) -> bool:
    """Whether the kernel can read this run's attributes: native float32 or float64 (others,
    float16 or big-endian say, run on the NumPy plan, which converts anything)."""
    return all(inputs.attributes[a].dtype in _ATTRIBUTE_DTYPES for a in fused.attributes)


# Under spec on the CPU's round-toward-zero mode, the steps that run in it are those that round
# (Step.rounds: their hardware twins round as §2.14.1.11 asks); these must not (they round to
# nearest).
_RN_STEPS = frozenset({Step.RCP, Step.RSQ, Step.RCC, Step.EXP, Step.LOG, Step.LIT})


# An attribute element as the scratch column holds it, conditioned in the block's first loop,
# which runs in the default mode (under DAZ, LLVM's own rewriting of the denormal test into a
# float compare would see a denormal as zero).
#: Vertices per block of a kernel: its scratch columns (one per attribute component read and
#: per output component computed, a few KiB each) stay in L1.
BLOCK = 256


def lower(plan: Plan, inputs: RunInputs) -> Lowered | None:
    """The kernel for ``plan`` (any policy): attributes in, outputs out, every
    step inside. None where there is nothing to run (a plan of constants only costs NumPy
    nothing). (Whether a run's attributes suit it is `accepts`: a plan serves every attribute
    dtype.)"""
    if not (plan.ops or plan.loads) or any(op.step not in LOWERING for op in plan.ops):
        return None
    attrs = tuple(sorted({attr for _, attr, _ in plan.loads}))
    # spec's adds and multiplies on MXCSR where scalar.hardware_mode() allows (x86-64, probed);
    # elsewhere the kernel emulates the rounding, with the same bits.
    policy = plan.numerics.policy
    src = _Source(policy, hardware=plan.hardware and scalar.hardware_mode())
    raw = f"_condition(common.exact_as({{}}, {src.zero}))"  # NaN bits kept (exact_cast)
    for buf, attr, comp in plan.loads:
        src.load(f"b{buf}", raw.format(f"a{attrs.index(attr)}[i, {comp}]"))
    src.ints = {f"b{b}" for b in plan.int_bufs}
    for op in plan.ops:
        mode = None
        if src.hardware:
            mode = "rz" if op.step.rounds else ("rn" if op.step in _RN_STEPS else None)
        src.begin(tuple(f"b{a.id}" for a in op.args if isinstance(a, Buf)),
                  tuple(f"b{b}" for b in op.outs), mode, _kind(src, op))
        LOWERING[op.step](src, op)
    outputs = tuple(plan.results)
    canonical = policy.canonical_outputs  # backends.canonical_nans (others: already are)
    for j, o in enumerate(outputs):
        for c, v in enumerate(plan.results[o]):
            target = f"o{j}[i, {c}]"
            if isinstance(v, Const):
                x = np.asarray(v.value)
                src.store(target, src.nan if canonical and np.isnan(x) else src.const(x), ())
            elif canonical:
                src.store(target, f"b{v.id} if b{v.id} == b{v.id} else {src.nan}", (f"b{v.id}",))
            else:
                src.store(target, f"b{v.id}", (f"b{v.id}",))
    return src.lowered([*(f"a{j}" for j in range(len(attrs))),
                        *(f"o{j}" for j in range(len(outputs)))], attrs, outputs)


def _kind(src: _Source, op: Op) -> str:
    """How LLVM takes a loop holding step ``op`` (`_Item.kind`, `_Source.text`): "scalar" for
    a LIT whose power varies per vertex under a `common.lit_of` policy (below), "apart" for a
    LIT multiplied out by `_lit_wide`, "tables" for EXP, LOG and any other LIT whose power is
    not multiplied out (`_lit`: vpasm's exp2/log2, `vpasm.sim.fmath`; fast's pow has no table
    but gains from lanes all the same), else "vector"."""
    inline = _lit_inline(src, op) if op.step is Step.LIT else None
    if op.step is Step.LIT and inline is None and all(src.policy.has(p) for p in LIT_PARTS):
        # A power that varies per vertex under a policy whose LIT picks per element between
        # the multiplied-out integer power and vpasm's pow (`common.lit_of`): LLVM cannot
        # always make selects of that (exact's failed), and a loop it was told to vectorise
        # and could not prints a warning on the user's terminal. Left to the cost model.
        return "scalar"
    if inline == "wide":
        # Measured (nv2a, the lecture program, one thread): in a loop of its own 27 M
        # vertices/s; merged into the body loop before it, which LLVM then vectorised worse,
        # 14 (its pow in a "tables" loop: 21).
        return "apart"
    if op.step in (Step.EXP, Step.LOG) or (
            op.step is Step.LIT and inline not in ("folded", "power")):
        return "tables"
    return "vector"


def _lit_inline(src: _Source, op: Op) -> str | None:
    """How `_lit` writes LIT out: "folded" (a constant power and base), "power" (a constant
    small integer power, multiplied out: the power of a policy that states the parts of
    `common.lit_of`), "wide" (any other constant integer power, 2 to 127 in magnitude, under a
    policy that states ``lit_wide``: multiplied out where that decides the policy's answer,
    `_lit_wide`), "general" (another constant power under a ``lit_of`` policy, vpasm's pow), or
    None (one call of the policy's ``lit``)."""
    _, y, w = op.args
    if not isinstance(w, Const):
        return None
    parts = all(src.policy.has(p) for p in LIT_PARTS)
    if parts and isinstance(y, Const):
        return "folded"
    k = float(common.lit_clamp(src.dtype.type(w.value)))
    if parts and nm.is_small_integer(k):
        return "power"
    # (Within every policy's clamp, so k is the power itself; not k = +-1, whose product, the
    # base itself, is a float32: on the step of nv2a's truncation, never deciding it.)
    if src.policy.has("lit_wide") and k == int(k) and 2 <= abs(k) <= 127:
        return "wide"
    return "general" if parts else None


def _call(src: _Source, op: Op) -> None:
    """Plan step ``op`` as a call of the policy's scalar function for it."""
    out = ", ".join(f"b{b}" for b in op.outs)
    src.line(f"{out} = {src.fn(op.step.method)}({', '.join(src.val(a) for a in op.args)})")


def _gather(src: _Source, op: Op) -> None:
    """c[A0.x + offset]: backends.gather's rule (reads outside 0..95 give 0, §2.14.1.9)."""
    a0, offset, column = op.args
    src.line(f"b{op.outs[0]} = S.gather({src.column(column)}, {src.val(a0)}, "
             f"np.int32({int(offset)}))")


def _lit(src: _Source, op: Op) -> None:
    """LIT where the power is a compile-time constant and the policy's power is the
    multiplied-out one (it states ``lit_y``, ``lit_base``, ``lit_general`` and ``lit_round``):
    the multiplies of an integer power written out (`int_power_steps`, the sequence of the
    policy's own ``int_power``), or, with a constant base too, folded. Otherwise one call of
    the policy's ``lit``."""
    x, y, w = op.args
    kind = _lit_inline(src, op)
    if kind is None:
        _call(src, op)
        return
    assert isinstance(w, Const)
    zero, one = src.zero, src.one
    ly, lz = (f"b{b}" for b in op.outs)
    if kind == "wide":
        _lit_wide(src, op, ly, lz, int(common.lit_clamp(src.dtype.type(w.value))))
        return
    src.line(f"{ly} = {src.fn('lit_y')}({src.val(x)})")
    if kind == "folded":  # the power depends on the constants only: LIT at x = 1 has it
        assert isinstance(y, Const)
        power = src.const(nm.get(src.policy.name).lit(src.dtype.type(1.0), y.value, w.value)[1])
        src.line(f"{lz} = {power} if {ly} > {zero} else {zero}")
        return
    k = float(common.lit_clamp(src.dtype.type(w.value)))
    base = f"{lz}_p0"
    src.line(f"{base} = {src.fn('lit_base')}({src.val(y)})")
    if kind == "general":
        # Computed for every vertex, then selected: a conditional call would keep LLVM from
        # vectorising the loop (its table reads cannot be predicated).
        src.line(f"{lz}_g = {src.fn('lit_general')}({base}, {src.val(w)})")
        src.line(f"{lz} = {lz}_g if {ly} > {zero} else {zero}")
        return
    r = _power_lines(src, lz, base, int(k))
    # k = 0: y^0 = 1 for every y, NaN included (§2.14.1.10.17)
    power_text = one if r is None else f"{src.fn('lit_round')}({r})"
    src.line(f"{lz} = {power_text} if {ly} > {zero} else {zero}")


def _power_lines(src: _Source, lz: str, base: str, k: int) -> str | None:
    """The lines of ``base``^k multiplied out (`int_power_steps`, the sequence of the policies'
    ``int_power``; a division for k < 0) into locals named after ``lz``; the name of the
    power, or None for k = 0."""
    steps, result = nm.int_power_steps(k)
    names = [base]
    for j, (a, b) in enumerate(steps, start=1):
        names.append(f"{lz}_p{j}")
        src.line(f"{names[j]} = {names[a]} * {names[b]}")
    if result < 0:
        return None
    return f"common.recip({names[result]})" if k < 0 else names[result]


def _lit_wide(src: _Source, op: Op, ly: str, lz: str, k: int) -> None:
    """A constant integer LIT power (`_lit_inline`'s "wide") under a policy whose own power
    is vpasm's pow, rounded (spec) or truncated (nv2a), and which can tell where a float64
    value close to the power decides that answer (its ``lit_wide``): |y|^k multiplied out in
    float64 (4 to 12 multiplies, `int_power_steps`; each lane within 2^-46 of the exact power)
    gives each vertex's answer in the loop of the instructions around it, and a block in which
    some lane's product does not decide (about 1 lane in 2^16 where the answer is a normal
    float32, and NaN bases) runs the policy's ``lit`` over all its vertices in a loop of its
    own, as every block did before. Same bits as ``lit`` (tests/test_lit_wide.py). Measured
    (issue 22, AMD EPYC, one thread, the lecture program, old and new side by side): spec at
    power 32 41 -> 68 M vertices/s (0.53 -> 0.87 of its rate at power 5); nv2a, whose LIT was
    vpasm's pow at every power, 17-21 -> 28 at power 5."""
    x, y, w = op.args
    base = f"{lz}_p0"
    src.line(f"{base} = {src.fn('lit_wide_base')}({src.val(y)})")
    g = f"{lz}_g"
    src.line(f"{g} = {_power_lines(src, lz, base, k)}")
    cand, decided, undecided = f"{lz}_c", f"{lz}_d", src.count(f"{lz}_n")
    src.line(f"{ly}, {cand}, {decided} = {src.fn('lit_wide')}({src.val(x)}, {base}, {g})")
    src.line(f"{undecided} += 0 if {decided} else 1")
    item = src.items[-1]
    item.writes = (ly, cand)
    operands = tuple(src.val(a) for a in (x, y) if isinstance(a, Buf))
    src.begin(operands, (cand,), item.mode, "tables", guard=undecided)
    src.line(f"{lz}_y, {cand} = {src.fn('lit')}({src.val(x)}, {src.val(y)}, {src.val(w)})")
    src.begin((cand,), (lz,))  # a copy: it joins the loop after it, in either mode
    src.line(f"{lz} = {cand}")


#: How each kind of plan step becomes kernel text; a plan with a step not here keeps the NumPy
#: tier (`lower` returns None).
LOWERING: dict[Step, Callable[[_Source, Op], None]] = {
    **{s: _call for s in Step if s not in (Step.GATHER, Step.LIT)},
    Step.GATHER: _gather, Step.LIT: _lit,
}


# ---------------------------------------------------------------------------------------------
# Compiling and running


_KERNELS: OrderedDict[str, Callable[..., None]] = OrderedDict()
_LOCK = threading.Lock()


def cache_dir() -> Path | None:
    """Where compiled kernels are kept between processes (`vpasm.sim.jitcache`)."""
    return jitcache.cache_dir()


def forget() -> None:
    """Drop the kernels compiled in this process (see simd.forget)."""
    with _LOCK:
        _KERNELS.clear()


def kernel(lowered: Lowered) -> Callable[..., None]:
    """The compiled kernel for ``lowered`` (compiled once per process, kept; numba compiles
    each new combination of attribute dtypes and layouts on first use)."""
    with _LOCK:
        fn = _KERNELS.get(lowered.key)
        if fn is not None:
            _KERNELS.move_to_end(lowered.key)
            return fn
        mod, in_file = jitcache.module(f"vpasm_kernel_{lowered.key}", lowered.source)
        fn = jitcache.njit(mod.kernel, in_file)
        _KERNELS[lowered.key] = fn
        while len(_KERNELS) > 64:
            _KERNELS.popitem(last=False)
        return fn


def execute(lowered: Lowered, inputs: RunInputs, results: dict[int, np.ndarray],
            threads: int) -> None:
    """Run the kernel over all ``inputs.n`` vertices into ``results`` (one (n, 4) array of
    the policy dtype per output, every column written), ``threads`` contiguous shares in
    parallel."""
    fn = kernel(lowered)
    args = (lowered.table, *lowered.columns, *(inputs.attributes[a] for a in lowered.attributes),
            *(results[o] for o in lowered.outputs))
    n = inputs.n
    # A share under ~16K vertices costs less than a thread hand-off.
    threads = max(1, min(threads, n // 16384))
    if threads == 1:
        fn(0, n, *args)
        return
    bounds = [n * t // threads for t in range(threads + 1)]
    parallel(lambda t: fn(bounds[t], bounds[t + 1], *args), threads)
