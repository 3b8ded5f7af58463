"""The SIMD executor's fused tier: a plan lowered to one compiled loop over the vertices.

The NumPy plan (`simd`) makes one pass over memory per step: a program of 45 steps reads and
writes chunk buffers 45 times per vertex, and on several threads the GIL hand-offs between
those short NumPy calls eat the second core. Here the same plan, step for step, becomes the
body of one loop: each vertex's values live in CPU registers, the attributes are read once and
the outputs written once, and each thread runs its share of the vertices in one call that holds
no GIL (numba, ``nogil=True``). A whole-plan kernel needs no chunk buffers: nothing beyond
the inputs and the outputs.

The plan is the one the NumPy tier runs: the same liveness, CSE and constant folding, the same
operations in the same order, each a float32 IEEE operation (round to nearest, no flush) with
no contraction into fused multiply-adds and no reassociation (numba leaves fast-math off), so
the two tiers agree to the bit; tests hold them (and `reference`) to it. Only ``fast`` is
lowered. Steps without an exact scalar twin here -- EXP, LOG, and LIT with a per-vertex or
non-integer power, whose float32 exp2/log2 are NumPy's loops (libm on some machines, SVML on
others) -- stay NumPy calls: `lower` gives the whole-plan kernel where there is none, and
`lower_segments` otherwise cuts the plan into kernels around them, which run chunk by chunk
with the NumPy calls and exchange values with them through the chunk buffers.

The loop's source is plain Python in numba's nopython subset, generated from the plan with
every constant read from a table argument, so one compiled kernel serves every run of the same
program shape whatever the constants (frames of an animation, other lights). Kernels are kept
in memory and, through numba's own cache, on disk (``$VPASM_CACHE_DIR``, else
``$XDG_CACHE_HOME/vpasm`` or ``~/.cache/vpasm``; ``VPASM_CACHE_DIR=`` with no value turns the
disk cache off).
"""

from __future__ import annotations

import hashlib
import importlib.util
import os
import sys
import threading
import types
from collections import OrderedDict
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .. import numerics as nm
from ..isa import NUM_PARAMS
from . import RunInputs

# Attribute dtypes the kernel reads (others keep the NumPy plan, which converts anything).
_ATTRIBUTE_DTYPES = (np.dtype(np.float32), np.dtype(np.float64))
_LOWERABLE = frozenset({"neg", "ADD", "SUB", "MUL", "MIN", "MAX", "SLT", "SGE", "ABS", "RCP",
                        "RSQ", "RCC", "arl", "gather", "LIT"})


class KernelWarning(RuntimeWarning):
    """A fused kernel could not run (its plan then runs on NumPy, with the same bits)."""


def available() -> bool:
    """Whether numba can be imported (the fused tier's one dependency)."""
    return importlib.util.find_spec("numba") is not None


@dataclass(frozen=True)
class Lowered:
    """A plan as a kernel: its source, the float32 table it reads by index, and its arguments."""

    source: str
    table: np.ndarray  # float32: constants, folded values, 0, 1, the canonical NaN
    attributes: tuple[int, ...]  # attribute registers, in argument order
    columns: tuple[np.ndarray, ...]  # c[] component columns read relative to A0
    outputs: tuple[int, ...]  # output registers, in argument order

    @property
    def key(self) -> str:
        return hashlib.sha256(self.source.encode()).hexdigest()[:24]


class _Source:
    """Builds a kernel's text: a prologue of table reads, then the loop body."""

    def __init__(self) -> None:
        self.table: list[np.float32] = []
        self.index: dict[bytes, int] = {}
        self.body: list[str] = []
        self.columns: list[np.ndarray] = []  # c[] columns read relative to A0: g0, g1, ...
        self.zero, self.one = self.const(0.0), self.const(1.0)
        self.nan = self.const(nm.CANONICAL_NAN)

    def const(self, value: Any) -> str:
        """A local name for a float32 constant (its bits, NaN payloads and zero signs kept)."""
        v = np.float32(value)
        key = v.tobytes()
        if key not in self.index:
            self.index[key] = len(self.table)
            self.table.append(v)
        return f"k{self.index[key]}"

    def column(self, column: np.ndarray) -> str:
        if not any(column is c for c in self.columns):
            self.columns.append(column)
        return f"g{next(j for j, c in enumerate(self.columns) if c is column)}"

    def line(self, text: str) -> None:
        self.body.append(text)

    def val(self, v: Any) -> str:
        """The kernel's name for a plan operand: a table local or a buffer's local."""
        from .simd import Buf, Const

        if isinstance(v, Const):
            return self.const(v.value)
        if isinstance(v, Buf):
            return f"b{v.id}"
        raise AssertionError(f"unexpected plan operand {v!r}")

    def text(self, data_args: list[str]) -> str:
        args = ["start", "stop", "k", *(f"g{j}" for j in range(len(self.columns))), *data_args]
        return "\n".join([f"def kernel({', '.join(args)}):",
                          *(f"    k{j} = k[{j}]" for j in range(len(self.table))),
                          "    for i in range(start, stop):",
                          *(f"        {line}" for line in self.body or ["pass"]), ""])

    def lowered(self, data_args: list[str], attributes: tuple[int, ...] = (),
                outputs: tuple[int, ...] = ()) -> Lowered:
        return Lowered(self.text(data_args), np.array(self.table, dtype=np.float32),
                       attributes, tuple(self.columns), outputs)


def accepts(fused: Lowered | Segmented, inputs: RunInputs) -> bool:
    """Whether the kernels can read this run's attributes: native float32 or float64 (others,
    float16 or big-endian say, run on the NumPy plan, which converts anything)."""
    kernels = [fused] if isinstance(fused, Lowered) else [s.lowered for s in fused.segments]
    return all(inputs.attributes[a].dtype in _ATTRIBUTE_DTYPES
               for k in kernels for a in k.attributes)


def _plain(plan: Any) -> bool:
    """Whether ``plan`` is one the fused tier may run at all (fast, software arithmetic)."""
    return plan.numerics.name == "fast" and not plan.hardware and not plan.condition_loads


def lower(plan: Any, inputs: RunInputs) -> Lowered | None:
    """The whole-plan kernel for ``plan`` (a `simd.Plan`): attributes in, outputs out, every
    step inside. None where some step has no exact scalar twin here (see the module
    docstring) or where there is nothing to run. (Whether a run's attributes suit it is
    `accepts`: a plan serves every attribute dtype.)"""
    if not _plain(plan) or any(op.name not in _LOWERABLE for op in plan.ops):
        return None
    if not (plan.ops or plan.loads):
        return None  # (a plan of constants only costs NumPy nothing)
    from .simd import Const

    attrs = tuple(sorted({attr for _, attr, _ in plan.loads}))
    src = _Source()
    for buf, attr, comp in plan.loads:
        src.line(f"b{buf} = np.float32(a{attrs.index(attr)}[i, {comp}])")
    for op in plan.ops:
        if not _step(src, op):
            return None
    outputs = tuple(plan.results)
    for j, o in enumerate(outputs):
        for c, v in enumerate(plan.results[o]):
            if isinstance(v, Const):
                x = np.float32(v.value)
                src.line(f"o{j}[i, {c}] = {src.nan if np.isnan(x) else src.const(x)}")
            else:
                # backends.canonical_nans: every NaN output is the canonical +NaN.
                src.line(f"o{j}[i, {c}] = b{v.id} if b{v.id} == b{v.id} else {src.nan}")
    return src.lowered([*(f"a{j}" for j in range(len(attrs))),
                        *(f"o{j}" for j in range(len(outputs)))], attrs, outputs)


@dataclass(frozen=True)
class Segment:
    """Plan steps ``ops[first:last]`` as one kernel over a chunk, ``kernel(start, stop, k,
    g..., a..., i..., o..., r...)`` for vertices ``start:stop``: it reads attributes ``a``
    straight from their arrays and the chunk buffers ``ins`` (``i``, made by NumPy steps), and
    writes the chunk buffers ``outs`` (``o``, read by later steps) and the output components
    ``stores`` (into the result arrays ``r``, ``lowered.outputs``)."""

    first: int
    last: int
    lowered: Lowered
    ins: tuple[int, ...]
    outs: tuple[int, ...]
    stores: tuple[tuple[int, int], ...]  # (output register, component)


@dataclass(frozen=True)
class Segmented:
    """A plan that does not lower whole: its fusable runs, and what the NumPy side still does
    (the attribute loads its own steps or outputs need; the output components it stores)."""

    segments: tuple[Segment, ...]
    loads: frozenset[int]  # attribute buffers still loaded into chunk buffers
    stored: frozenset[tuple[int, int]]  # output components the kernels write


def lower_segments(plan: Any) -> Segmented | None:
    """The maximal runs of two or more lowerable steps of a plan that does not lower whole,
    each a `Segment`; the steps between (EXP, LOG, LIT with a per-vertex or non-integer power)
    stay NumPy calls on the chunk buffers. None when there is no such run."""
    from .simd import Buf

    if not _plain(plan):
        return None
    ok = [op.name in _LOWERABLE and _step(_Source(), op) for op in plan.ops]
    runs, k = [], 0
    while k < len(ok):
        first = k
        while k < len(ok) and ok[k]:
            k += 1
        if k - first >= 2:
            runs.append((first, k))
        k = max(k, first + 1)
    if not runs:
        return None
    loaded = {buf: (attr, comp) for buf, attr, comp in plan.loads}
    in_segment = {j for first, last in runs for j in range(first, last)}
    numpy_reads = {a.id for j, op in enumerate(plan.ops) if j not in in_segment
                   for a in op.args if isinstance(a, Buf)}
    result_bufs = {(o, c): v.id for o, vals in plan.results.items()
                   for c, v in enumerate(vals) if isinstance(v, Buf)}
    later_reads: dict[int, int] = {}  # buffer -> index of its last reader
    for j, op in enumerate(plan.ops):
        for a in op.args:
            if isinstance(a, Buf):
                later_reads[a.id] = j
    segments = []
    for first, last in runs:
        ops = plan.ops[first:last]
        made = [b for op in ops for b in op.outs]
        read = list(dict.fromkeys(a.id for op in ops for a in op.args if isinstance(a, Buf)))
        attrs = tuple(sorted({loaded[b][0] for b in read if b in loaded}))
        ins = tuple(b for b in read if b not in made and b not in loaded)
        outs = tuple(b for b in made if later_reads.get(b, -1) >= last)
        stores = tuple(oc for oc, b in result_bufs.items() if b in made)
        outputs = tuple(dict.fromkeys(o for o, _ in stores))
        src = _Source()
        src.line("j = i - start")
        for b in read:
            if b in loaded:
                attr, comp = loaded[b]
                src.line(f"b{b} = np.float32(a{attrs.index(attr)}[i, {comp}])")
            elif b in ins:
                src.line(f"b{b} = i{ins.index(b)}[j]")
        for op in ops:
            _step(src, op)
        for n, b in enumerate(outs):
            src.line(f"o{n}[j] = b{b}")
        for o, c in stores:
            src.line(f"r{outputs.index(o)}[i, {c}] = b{result_bufs[(o, c)]}")
        lowered = src.lowered([*(f"a{n}" for n in range(len(attrs))),
                               *(f"i{n}" for n in range(len(ins))),
                               *(f"o{n}" for n in range(len(outs))),
                               *(f"r{n}" for n in range(len(outputs)))], attrs, outputs)
        segments.append(Segment(first, last, lowered, ins, outs, stores))
    keep = frozenset(b for b in loaded if b in numpy_reads or b in result_bufs.values())
    stored = frozenset(oc for seg in segments for oc in seg.stores)
    return Segmented(tuple(segments), keep, stored)


def _step(src: _Source, op: Any) -> bool:
    """Append the scalar twin of plan step ``op`` (numerics._Fast's definition); False if it
    has none."""
    out = [f"b{b}" for b in op.outs]
    name, zero, one = op.name, src.zero, src.one
    if name == "gather":  # simd._gather: reads outside 0..95 give 0 (§2.14.1.9)
        a0, offset, column = op.args
        addr = f"{src.val(a0)} + {int(offset)}"
        src.line(f"{out[0]} = {src.column(column)}[{addr}] if 0 <= {addr} < {NUM_PARAMS} "
                 f"else {zero}")
        return True
    if name == "LIT":
        return _lit(src, op, out)
    x = [src.val(a) for a in op.args]
    binary = {"ADD": "{0} + {1}", "SUB": "{0} - {1}", "MUL": "{0} * {1}",
              # np.minimum/np.maximum: a NaN operand gives NaN; between equal values (-0 and
              # +0) the second operand.
              "MIN": "{0} if ({0} < {1} or {0} != {0}) else {1}",
              "MAX": "{0} if ({0} > {1} or {0} != {0}) else {1}",
              "SLT": "{2} if {0} < {1} else {3}", "SGE": "{2} if {0} >= {1} else {3}"}
    if name in binary:
        src.line(f"{out[0]} = " + binary[name].format(x[0], x[1], one, zero))
    elif name == "neg":
        src.line(f"{out[0]} = -{x[0]}")
    elif name == "ABS":
        src.line(f"{out[0]} = abs({x[0]})")
    elif name == "RCP":
        src.line(f"{out[0]} = {one} / {x[0]}")
    elif name == "RSQ":
        src.line(f"{out[0]} = {one} / np.sqrt(abs({x[0]}))")
    elif name == "RCC":  # RCP, then numerics._rcc_clamp (NaN passes both comparisons)
        lo, hi = src.const(nm.RCC_MIN), src.const(nm.RCC_MAX)
        u, m = f"{out[0]}_u", f"{out[0]}_m"
        src.line(f"{u} = {one} / {x[0]}")
        src.line(f"{m} = abs({u})")
        src.line(f"{m} = {lo} if {m} < {lo} else ({hi} if {m} > {hi} else {m})")
        src.line(f"{out[0]} = np.float32(math.copysign({m}, {u}))")
    elif name == "arl":  # numerics._arl_from_floor: clamped to [-256, 256], NaN -> 256
        f = f"{out[0]}_f"
        src.line(f"{f} = np.floor({x[0]})")
        src.line(f"{out[0]} = {nm.ARL_MAX} if {f} != {f} else ({nm.ARL_MIN} if {f} < "
                 f"{nm.ARL_MIN} else ({nm.ARL_MAX} if {f} > {nm.ARL_MAX} else int({f})))")
    else:
        return False
    return True


def _lit(src: _Source, op: Any, out: list[str]) -> bool:
    """numerics._Fast.lit where the power is a compile-time constant: multiplied out for an
    integer power (numerics.int_power_steps), or, with a constant base too, folded."""
    from .simd import Const

    x, y, w = op.args
    zero, one, val = src.zero, src.one, src.val
    if not isinstance(w, Const):
        return False
    ly, lz = out
    # Destination.y: t.x with negative values (not -0) replaced by +0 (numerics._zero_where).
    src.line(f"{ly} = {zero} if {val(x)} < {zero} else {val(x)}")
    if isinstance(y, Const):
        # The power depends on the constants only: LIT at x = 1 gives it.
        power = nm.FAST.lit(np.float32(1.0), y.value, w.value)[1]
        src.line(f"{lz} = {src.const(power)} if {ly} > {zero} else {zero}")
        return True
    _, _, wc = nm._lit_clamp(np.zeros(0, np.float32), np.zeros(0, np.float32),
                             np.asarray(w.value, dtype=np.float32).reshape(1))
    k = float(wc[0])
    if not nm._is_small_integer(k):
        return False  # exp2(w * log2(y)): NumPy's float32 loops, not libm's
    # numerics._lit_clamp: y < 0 (not -0) -> +0, then |y|.
    base = f"{lz}_p0"
    src.line(f"{base} = abs({zero} if {val(y)} < {zero} else {val(y)})")
    steps, result = nm.int_power_steps(int(k))
    names = [base]
    for j, (a, b) in enumerate(steps, start=1):
        names.append(f"{lz}_p{j}")
        src.line(f"{names[j]} = {names[a]} * {names[b]}")
    if result < 0:
        power_text = one  # y^0 = 1 for every y, NaN included (§2.14.1.10.17)
    elif k < 0:
        power_text = f"{one} / {names[result]}"
    else:
        power_text = names[result]
    src.line(f"{lz} = {power_text} if {ly} > {zero} else {zero}")
    return True


# ---------------------------------------------------------------------------------------------
# Compiling and running


_KERNELS: OrderedDict[str, Callable[..., None]] = OrderedDict()
_LOCK = threading.Lock()


def cache_dir() -> Path | None:
    """Where compiled kernels are kept between processes, or None (disk cache off)."""
    env = os.environ.get("VPASM_CACHE_DIR")
    if env is not None:
        if not env:
            return None
        base = Path(env)
    else:
        xdg = os.environ.get("XDG_CACHE_HOME")
        base = (Path(xdg) if xdg else Path.home() / ".cache") / "vpasm"
    folder = base / "kernels"
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError:
        return None
    return folder if os.access(folder, os.W_OK) else None


_PREAMBLE = '"""A vpasm kernel, generated from a compiled plan (vpasm.backends.fused)."""\n' \
            "import math\n\nimport numpy as np\n\n\n"


def _module(lowered: Lowered) -> tuple[Callable[..., None], bool]:
    """The kernel's Python function, and whether it lives in a file of the cache folder (which
    lets numba keep its machine code beside it); without one, from the source in memory."""
    text = _PREAMBLE + lowered.source
    name = f"vpasm_kernel_{lowered.key}"
    folder = cache_dir()
    if folder is not None:
        path = folder / f"{name}.py"
        try:
            if not path.exists() or path.read_text(encoding="utf-8") != text:
                # Written once (the name is the source's hash) and atomically: numba's disk
                # cache goes stale when its source file changes under it.
                tmp = path.with_name(f".{name}.{os.getpid()}.{threading.get_ident()}.tmp")
                tmp.write_text(text, encoding="utf-8")
                os.replace(tmp, path)
            # The code run is always our own text; the file is there for numba's cache,
            # which finds a function's module in sys.modules (else it calls the module
            # "<dynamic>" and cannot load what it saved) and its source file on disk.
            module = types.ModuleType(name)
            module.__file__ = str(path)
            exec(compile(text, str(path), "exec"), module.__dict__)
            sys.modules.setdefault(name, module)
            return sys.modules[name].kernel, True
        except OSError:
            pass  # a cache folder we cannot use: compile in memory instead
    namespace: dict[str, Any] = {}
    exec(compile(text, f"<{name}>", "exec"), namespace)  # our own generated source (lower)
    return namespace["kernel"], False


def kernel(lowered: Lowered) -> Callable[..., None]:
    """The compiled kernel for ``lowered`` (compiled once per process, kept; numba compiles
    each new combination of attribute dtypes and layouts on first use)."""
    with _LOCK:
        fn = _KERNELS.get(lowered.key)
        if fn is not None:
            _KERNELS.move_to_end(lowered.key)
            return fn
        import numba  # imported here: it costs a fraction of a second, only when used

        # error_model="numpy": 1/0 is Inf as in NumPy, not ZeroDivisionError. fastmath stays
        # off: no FMA contraction, no reassociation, NaN and signed zeros kept.
        py, in_file = _module(lowered)
        fn = numba.njit(nogil=True, error_model="numpy", fastmath=False, cache=in_file)(py)
        _KERNELS[lowered.key] = fn
        while len(_KERNELS) > 64:
            _KERNELS.popitem(last=False)
        return fn


def execute(lowered: Lowered, inputs: RunInputs, results: dict[int, np.ndarray],
            threads: int) -> None:
    """Run the kernel over all ``inputs.n`` vertices into ``results`` (one (n, 4) float32
    array per output, every column written), ``threads`` contiguous shares in parallel."""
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
    with ThreadPoolExecutor(threads) as pool:
        list(pool.map(lambda t: fn(bounds[t], bounds[t + 1], *args), range(threads)))
