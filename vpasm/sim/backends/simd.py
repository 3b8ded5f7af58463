"""The fast executor: the program compiled once into a plan over structure-of-arrays storage.

Compilation runs the instructions' own definitions (`vpasm.asm.semantics`) symbolically: every
register component holds a *value*, a compile-time constant (a c[] component, an initial
register value, 1.0 written by EXP/LIT/DST) or a per-vertex buffer, and every operation on
values records a plan step (a `plan.Step`). A swizzle is only a choice of which values to read
and a write mask a choice of which to replace, so neither costs anything at run time; MOV costs
nothing either. Identical operations are computed once; operations whose operands are all
constants are folded at compile time; only the steps that the requested outputs depend on are
kept (`prune`). The plan then runs over cache-sized chunks of vertices
into preallocated buffers (``out=``), on several threads (NumPy releases the GIL inside its
loops). Every arithmetic step goes through the same numerics policy as the reference executor,
in the same order, so the two agree to the bit.

A hot plan (or every plan, with ``jit="always"``), under any policy, instead runs on the
compiled tier (`vpasm.sim.backends.fused`): the same plan lowered to one compiled loop over the
vertices, with the same bits and three to six times the speed, since the values stay in
registers, LLVM vectorises the loop and each thread runs its share of the vertices without the
GIL.
"""

from __future__ import annotations

import functools
import os
import threading
import warnings
from collections import OrderedDict
from collections.abc import Callable, Sequence
from functools import partial
from typing import Any

import numpy as np

from ...asm.analysis import DEPENDENCIES
from ...asm.errors import InputError
from ...asm.ir import Program
from ...asm.semantics import Arithmetic, Machine
from .. import numerics as nm
from .. import policies
from ..policies.arrays import dot_op, dot_operands
from . import RunInputs, canonical_nans, default_component, exact_cast, gather, parallel
from .plan import Buf, Const, Op, Plan, Step, Value

# Vertices per chunk (measured on the lecture program, 2-core x86-64): one thread is fastest
# with chunks whose ~12 live buffers stay in L2/L3; several threads need longer NumPy calls,
# or CPython's GIL hand-offs between short calls cost more than the second core gives.
DEFAULT_CHUNK = {1: 65536, 2: 131072}


class Compiler(Arithmetic):
    """Compiles a program into a `Plan` by running the instructions' own definitions
    (`vpasm.asm.semantics`) on plan values: this is their arithmetic (each operation a plan
    step, or a constant when its operands are) and their reads (v[] components are loads or
    constants, c[] components constants or gathers)."""

    def __init__(self, program: Program, inputs: RunInputs) -> None:
        self.program = program
        self.policy = policies.get(inputs.numerics)
        self.n = nm.get(self.policy.name)
        self.dt = self.n.dtype
        self.constants = inputs.constants
        self.attributes = inputs.attributes
        self.plan = Plan(self.n, condition_loads=self.policy.conditioning == "ftz")
        # A kernel may run the policy's add/multiply on the CPU's own rounding mode where the
        # policy has one, it is asked for, and the CPU passes the probe (fused).
        self.plan.hardware = bool(self.policy.hardware_mode
                                  and inputs.options.get("hardware_rounding", True))
        self.zero_rule = self.policy.zero_rule  # §2.14.1.11: 0 * x = +0
        self.next_id = 0
        self.memo: dict[tuple[Any, ...], tuple[Value, ...]] = {}
        self.columns: dict[int, np.ndarray] = {}  # c[] component columns for relative reads

    # -- values ---------------------------------------------------------------------------
    def const(self, x: Any) -> Const:
        return Const(np.asarray(x, dtype=self.dt)[()])

    def new_buf(self) -> Buf:
        self.next_id += 1
        return Buf(self.next_id)

    def emit(self, step: Step, fn: Callable[..., Any], args: tuple[Any, ...]
             ) -> tuple[Value, ...]:
        """A step, folded when every operand is a constant and shared when already computed."""
        key = (step, *(a.key if isinstance(a, Const | Buf) else
                       ("x", id(a) if isinstance(a, np.ndarray) else repr(a)) for a in args))
        if key in self.memo:
            return self.memo[key]
        if step is Step.MUL and self.zero_rule and any(
                isinstance(a, Const) and a.value == 0 for a in args):
            result0: tuple[Value, ...] = (self.const(0.0),)  # §2.14.1.11: 0 * anything = +0
            self.memo[key] = result0
            return result0
        if all(not isinstance(a, Buf) for a in args):
            raw = fn(*(a.value if isinstance(a, Const) else a for a in args))
            vals = tuple(raw) if step.outputs > 1 else (raw,)
            result: tuple[Value, ...] = tuple(Const(np.asarray(v)[()]) for v in vals)
        else:
            bufs = tuple(self.new_buf() for _ in range(step.outputs))
            if step is Step.ARL:
                self.plan.int_bufs.update(b.id for b in bufs)
            self.plan.ops.append(Op(step, fn, args, tuple(b.id for b in bufs)))
            result = bufs
        self.memo[key] = result
        return result

    def _op(self, step: Step, *args: Any) -> Any:
        """The policy's ``step`` as a plan step."""
        fn = getattr(self.n, step.method)
        out = self.emit(step, fn, args)
        return out if step.outputs > 1 else out[0]

    # -- the arithmetic (`vpasm.asm.semantics.Arithmetic`) ------------------------------------
    def mad(self, a: Value, b: Value, c: Value) -> Value:
        """The policy's own MAD step where it states one, else MUL then ADD."""
        if self.policy.has("mad"):
            return self._op(Step.MAD, a, b, c)
        return super().mad(a, b, c)

    def dot(self, terms: Sequence[Any]) -> Value:
        """The policy's own dot-product step where it states one, else MULs and ADDs."""
        op = dot_op(terms)
        if op is not None and self.policy.has(op):
            return self._op(Step(op), *dot_operands(terms))
        return super().dot(terms)

    def neg(self, x: Value) -> Value:
        return self._op(Step.NEG, x)

    def add(self, a: Value, b: Value) -> Value:
        return self._op(Step.ADD, a, b)

    def sub(self, a: Value, b: Value) -> Value:
        return self._op(Step.SUB, a, b)

    def mul(self, a: Value, b: Value) -> Value:
        return self._op(Step.MUL, a, b)

    def min(self, a: Value, b: Value) -> Value:
        return self._op(Step.MIN, a, b)

    def max(self, a: Value, b: Value) -> Value:
        return self._op(Step.MAX, a, b)

    def slt(self, a: Value, b: Value) -> Value:
        return self._op(Step.SLT, a, b)

    def sge(self, a: Value, b: Value) -> Value:
        return self._op(Step.SGE, a, b)

    def abs(self, x: Value) -> Value:
        return self._op(Step.ABS, x)

    def rcp(self, x: Value) -> Value:
        return self._op(Step.RCP, x)

    def rsq(self, x: Value) -> Value:
        return self._op(Step.RSQ, x)

    def rcc(self, x: Value) -> Value:
        return self._op(Step.RCC, x)

    def exp(self, x: Value) -> tuple[Value, ...]:
        return self._op(Step.EXP, x)  # type: ignore[no-any-return]

    def log(self, x: Value) -> tuple[Value, ...]:
        return self._op(Step.LOG, x)  # type: ignore[no-any-return]

    def lit(self, x: Value, y: Value, w: Value) -> tuple[Value, ...]:
        return self._op(Step.LIT, x, y, w)  # type: ignore[no-any-return]

    def arl(self, x: Value) -> Value:
        return self._op(Step.ARL, x)

    # -- the reads (`vpasm.asm.semantics.Reads`) -------------------------------------------
    def attribute(self, index: int, comp: int) -> Value:
        data = self.attributes[index]
        if comp >= data.shape[1]:  # not given: VertexAttrib{k}NV's 0 or 1 (§2.14.1.1)
            return self.const(default_component(comp))
        if data.shape[0] == 1:  # one current value for every vertex: a constant
            return self.const(self.n.condition(exact_cast(data[:1, comp], self.dt)[0]))
        key = ("attr", index, comp)
        if key not in self.memo:
            buf = self.new_buf()
            self.plan.loads.append((buf.id, index, comp))
            self.memo[key] = (buf,)
        return self.memo[key][0]

    def parameter(self, index: int, comp: int) -> Value:
        return self.const(self.constants[index, comp])

    def relative(self, a0: Value, offset: int, comp: int) -> Value:
        if comp not in self.columns:
            self.columns[comp] = np.ascontiguousarray(self.constants[:, comp])
        return self.emit(Step.GATHER, gather, (a0, offset, self.columns[comp]))[0]

    def write_parameter(self, index: int, comp: int, value: Any) -> None:
        raise InputError("vertex state programs run on the reference executor")

    # -- the program ------------------------------------------------------------------------
    def compile(self, outputs: tuple[int, ...]) -> Plan:
        machine = Machine(self.program, self, self).run()
        plan = self.plan
        for o in outputs:
            plan.results[o] = list(machine.outputs[o])
        prune(plan, self.const(0.0))
        return plan


def prune(plan: Plan, zero: Const) -> None:
    """Keep only the steps and loads that the results need. (The definitions compute every
    component of every instruction; what the requested outputs depend on, as `analysis` finds
    it, is what stays.) A kept step's operands that its used outputs do not depend on become
    ``zero``: LIT's t.y and t.w where only destination.y is used."""
    need = {v.id for vals in plan.results.values() for v in vals if isinstance(v, Buf)}
    kept: list[Op] = []
    for op in reversed(plan.ops):
        used = [k for k, b in enumerate(op.outs) if b in need]
        if not used:
            continue
        deps = _operand_dependencies(op.step, len(op.args))
        if deps is not None:
            wanted = set().union(*(deps[k] for k in used))
            op.args = tuple(a if k in wanted or not isinstance(a, Buf) else zero
                            for k, a in enumerate(op.args))
        need.update(a.id for a in op.args if isinstance(a, Buf))
        kept.append(op)
    plan.ops = kept[::-1]
    plan.loads = [load for load in plan.loads if load[0] in need]
    plan.int_bufs &= need


@functools.cache
def _operand_dependencies(step: Step, nargs: int) -> tuple[frozenset[int], ...] | None:
    """For each output of a policy step, the operands it depends on (from the dependency
    arithmetic); None for the machine's own steps, which need all of theirs."""
    fn = getattr(DEPENDENCIES, step.method, None)
    if fn is None:
        return None
    out = fn(*(frozenset({k}) for k in range(nargs)))
    return tuple(out) if step.outputs > 1 else (out,)


def allocate(plan: Plan) -> None:
    """Map buffers to storage slots, reusing a slot once its last reader has run."""
    last: dict[int, int] = {}
    for k, op in enumerate(plan.ops):
        for arg in op.args:
            if isinstance(arg, Buf):
                last[arg.id] = k
    end = len(plan.ops)
    for values in plan.results.values():
        for v in values:
            if isinstance(v, Buf):
                last[v.id] = end
    free: list[int] = []
    slot_of: dict[int, int] = {}

    def take(buf: int) -> None:
        if free:
            slot_of[buf] = free.pop()
        else:
            slot_of[buf] = plan.nslots
            plan.nslots += 1

    for buf, _, _ in plan.loads:
        take(buf)
    for k, op in enumerate(plan.ops):
        for buf in op.outs:
            take(buf)
        for arg in set(a.id for a in op.args if isinstance(a, Buf)):
            if last.get(arg) == k and arg not in plan.int_bufs:
                free.append(slot_of[arg])
        for buf in op.outs:
            if buf not in last and buf not in plan.int_bufs:
                free.append(slot_of[buf])  # computed for a sibling output only
    plan.slots = slot_of


class _Linked:
    """A plan bound to one thread's buffers for chunks of ``m`` vertices: every step becomes a
    call with its operands and output buffers already resolved (a functools.partial: the
    policy's array operations write into ``out=``), so running a chunk costs one Python call
    per step and holds the GIL as little as possible."""

    def __init__(self, plan: Plan, m: int, store: list[np.ndarray]) -> None:
        bufs = [b[:m] for b in store]
        ints: dict[int, np.ndarray] = {b: np.empty(m, dtype=np.int32) for b in plan.int_bufs}

        def ref(arg: Any) -> Any:
            if isinstance(arg, Const):
                return arg.value
            if isinstance(arg, Buf):
                return ints[arg.id] if arg.id in ints else bufs[plan.slots[arg.id]]
            return arg

        def dest(buf: int) -> np.ndarray:
            return ints[buf] if buf in ints else bufs[plan.slots[buf]]

        self.loads = [(bufs[plan.slots[b]], attr, comp) for b, attr, comp in plan.loads]
        self.steps: list[Callable[[], Any]] = []
        for op in plan.ops:
            args = tuple(ref(a) for a in op.args)
            outs = tuple(dest(b) for b in op.outs)
            if op.step is Step.GATHER:
                self.steps.append(partial(_into, outs[0], op.fn, args))
            else:  # the policy's compiled loop, bound to this chunk's arrays
                self.steps.append(plan.numerics.bound(op.step.method, args, outs,
                                                      plan.hardware))
        self.stores = [(o, c, ref(v)) for o, vals in plan.results.items()
                       for c, v in enumerate(vals) if isinstance(v, Buf)]

    def run(self, plan: Plan, inputs: RunInputs, start: int, stop: int,
            results: dict[int, np.ndarray]) -> None:
        for dst, attr, comp in self.loads:
            load(dst, inputs.attributes[attr][start:stop, comp])
            if plan.condition_loads:
                plan.numerics.apply("condition", dst, out=dst)
        for step in self.steps:
            step()
        for o, c, src in self.stores:
            results[o][start:stop, c] = src
        if plan.numerics.policy.canonical_outputs:
            # While the chunk is still in cache: see backends.canonical_nans.
            canonical_nans({o: results[o][start:stop] for o in plan.results})


def load(dst: np.ndarray, src: np.ndarray) -> None:
    """One chunk of an attribute component into its buffer, converted to the policy's dtype
    with every NaN's bits kept (`exact_cast`: NumPy's conversion would set a signalling NaN's
    quiet bit). The NaN test reads the chunk just written, still in cache."""
    np.copyto(dst, src, casting="same_kind")
    if src.dtype != dst.dtype and np.isnan(dst).any():
        dst[...] = exact_cast(src, dst.dtype)


def _into(dst: np.ndarray, fn: Callable[..., Any], args: tuple[Any, ...]) -> None:
    np.copyto(dst, fn(*args), casting="unsafe")


_PLANS: OrderedDict[tuple[Any, ...], Plan] = OrderedDict()
_PLANS_LOCK = threading.Lock()


def _plan_key(inputs: RunInputs) -> tuple[Any, ...]:
    """What a plan depends on: the program (equal programs compare equal), the outputs, the
    policy, the constants, each attribute's width and, for a one-row attribute, its value."""
    attrs = tuple((k, a.shape[1], a.tobytes() if a.shape[0] == 1 else None)
                  for k, a in sorted(inputs.attributes.items()))
    return (inputs.program, inputs.outputs, inputs.numerics, inputs.constants.tobytes(), attrs,
            bool(inputs.options.get("hardware_rounding", True)))


def compiled(inputs: RunInputs) -> Plan:
    """The plan for ``inputs``, compiled once and kept (a few dozen, least recently used out):
    a program rendered frame after frame or run chunk-sized batch after batch compiles once."""
    key = _plan_key(inputs)
    with _PLANS_LOCK:
        plan = _PLANS.get(key)
        if plan is not None:
            _PLANS.move_to_end(key)
            return plan
    with nm.quiet():
        plan = Compiler(inputs.program, inputs).compile(inputs.outputs)
    allocate(plan)
    with _PLANS_LOCK:
        _PLANS[key] = plan
        while len(_PLANS) > 32:
            _PLANS.popitem(last=False)
    return plan


# The fused tier's kernel takes a fraction of a second to compile (less from numba's disk
# cache), the NumPy plan none: under jit="auto" a program moves to the kernel once it has run
# this many vertices (about half a second of NumPy work), so one-off and small runs never wait
# for a compiler and a program run frame after frame, or over a large mesh, soon runs fused.
HOT_VERTICES = 1 << 24
# Vertices run per program shape (program, outputs, policy, attribute widths), not per plan:
# a program whose constants change every frame makes a new plan every frame, but its kernel
# (constants are a table argument) is the same one.
_HOT: OrderedDict[tuple[Any, ...], int] = OrderedDict()
_JIT_CHOICES = {"auto": "auto", "always": "always", "never": "never", True: "always",
                False: "never"}


def _tier(plan: Plan, inputs: RunInputs) -> Any:
    """The fused tier's kernel for ``inputs`` (a `fused.Lowered`), or None to run the NumPy
    plan."""
    jit = inputs.options.get("jit", "auto")
    choice = _JIT_CHOICES.get(jit) if isinstance(jit, str | bool) else None  # type: ignore[call-overload]
    if choice is None:
        raise InputError(f"jit must be 'auto', 'always' or 'never' (or a bool), not {jit!r}")
    if choice == "never" or plan.fused is False:
        return None
    if choice == "auto" and plan.fused is None:
        shape = (inputs.program, inputs.outputs, inputs.numerics,
                 tuple((k, a.shape[1]) for k, a in sorted(inputs.attributes.items())))
        with _PLANS_LOCK:
            _HOT[shape] = _HOT.pop(shape, 0) + inputs.n
            while len(_HOT) > 256:
                _HOT.popitem(last=False)
            if _HOT[shape] < HOT_VERTICES:
                return None
    from . import fused

    if plan.fused is None:
        plan.fused = (fused.lower(plan, inputs) if fused.available() else None) or False
    return plan.fused if plan.fused and fused.accepts(plan.fused, inputs) else None


def forget() -> None:
    """Drop every plan and kernel this process keeps in memory (numba's disk cache stays), so
    that the next run pays what a new process pays: for measuring one-off costs."""
    from . import fused

    with _PLANS_LOCK:
        _PLANS.clear()
        _HOT.clear()
    fused.forget()


def default_threads() -> int:
    """The CPUs this process may run on (its affinity mask where the OS has one)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):  # not Linux
        return max(1, os.cpu_count() or 1)


def execute(inputs: RunInputs) -> dict[int, np.ndarray]:
    """Run ``inputs.program`` over every vertex; see vpasm.sim.backends.RunInputs. Options:
    ``threads`` (default: every CPU this process may use, `default_threads`), ``chunk``
    (vertices per chunk of the NumPy plan; default by thread count, DEFAULT_CHUNK),
    ``hardware_rounding`` (the compiled tier's spec adds and multiplies on the CPU's
    round-toward-zero mode where the probe allows; default on), ``jit`` (the fused tier,
    `vpasm.sim.backends.fused`: ``"auto"``, the default, once the program is hot
    (HOT_VERTICES); ``"always"`` or True; ``"never"`` or False) and ``out`` ({output index:
    (n, 4) array of the policy dtype} to write into instead of new arrays). Every tier gives
    the same bits."""
    plan = compiled(inputs)
    threads = int(inputs.options.get("threads") or default_threads())  # type: ignore[call-overload]
    results = _results(plan, inputs)
    tier = _tier(plan, inputs) if inputs.n else None
    if tier is not None:
        from . import fused

        try:
            fused.execute(tier, inputs, results, threads)  # writes every column
            return results
        except Exception as e:  # the NumPy plan gives the same bits: run it instead
            plan.fused = False
            warnings.warn(f"the fused kernel failed ({type(e).__name__}: {e}); this plan "
                          "runs on the NumPy tier from now on", fused.KernelWarning,
                          stacklevel=2)
    return _run_chunks(plan, inputs, threads, results)


def _results(plan: Plan, inputs: RunInputs) -> dict[int, np.ndarray]:
    """The output arrays: the caller's ``out`` ones where given, else new (and uninitialised:
    every tier writes every column)."""
    given: dict[int, np.ndarray] = inputs.options.get("out") or {}  # type: ignore[assignment]
    dtype = plan.numerics.dtype
    return {o: given[o] if o in given else np.empty((inputs.n, 4), dtype=dtype)
            for o in plan.results}


def _run_chunks(plan: Plan, inputs: RunInputs, threads: int,
                results: dict[int, np.ndarray]) -> dict[int, np.ndarray]:
    """The NumPy plan over cache-sized chunks on ``threads`` threads."""
    policy = plan.numerics
    n = inputs.n
    for o, vals in plan.results.items():
        for c, v in enumerate(vals):
            if isinstance(v, Const):
                results[o][:, c] = v.value
    if n == 0 or (not plan.ops and not plan.loads):
        return canonical_nans(results) if policy.policy.canonical_outputs else results
    default = DEFAULT_CHUNK[1 if threads <= 1 else 2]
    chunk = int(inputs.options.get("chunk", default))  # type: ignore[call-overload]
    chunk = max(1, min(chunk, n))
    starts = list(range(0, n, chunk))
    threads = max(1, min(threads, len(starts)))

    def worker(first: int) -> None:
        store = [np.empty(chunk, dtype=policy.dtype) for _ in range(plan.nslots)]
        linked: dict[int, _Linked] = {}
        with nm.quiet():
            for s in starts[first::threads]:
                m = min(chunk, n - s)
                if m not in linked:
                    linked[m] = _Linked(plan, m, store)
                linked[m].run(plan, inputs, s, s + m, results)

    if threads == 1:
        worker(0)
    else:
        parallel(worker, threads)
    return results
