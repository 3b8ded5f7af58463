"""The fast executor: the program compiled once into a plan over structure-of-arrays storage.

Compilation walks the program symbolically. Every register component holds a *value*: a
compile-time constant (a c[] component, an initial register value, 1.0 written by EXP/LIT/DST)
or a per-vertex buffer. A swizzle is only a choice of which values to read and a write mask a
choice of which to replace, so neither costs anything at run time; MOV costs nothing either.
Only the instructions and components that the requested outputs depend on are compiled
(`analysis.live_masks`); identical operations are computed once; operations whose operands are
all constants are folded at compile time. The plan then runs over cache-sized chunks of vertices
into preallocated buffers (``out=``), on several threads (NumPy releases the GIL inside its
loops). Every arithmetic step goes through the same numerics policy as the reference executor,
in the same order, so the two agree to the bit.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .. import numerics as nm
from ..analysis import live_masks, needed_slots
from ..ir import Program, RegFile, SrcReg
from ..isa import NUM_PARAMS
from . import RunInputs, canonical_nans, default_component

DEFAULT_CHUNK = 16384  # vertices per chunk: ~30 live float32 buffers stay within L2/L3


@dataclass(frozen=True)
class Const:
    """A value known when the program is compiled (a 0-d array of the policy dtype)."""

    value: Any

    @property
    def key(self) -> tuple[str, bytes]:
        return ("c", np.asarray(self.value).tobytes())


@dataclass(frozen=True)
class Buf:
    """A per-vertex value: the output of plan step ``op`` (or an attribute component)."""

    id: int

    @property
    def key(self) -> tuple[str, int]:
        return ("b", self.id)


Value = Const | Buf


@dataclass
class Op:
    """One plan step: ``fn(*args)`` -> the buffers ``outs`` (several for EXP, LOG, LIT)."""

    fn: Callable[..., Any]
    args: tuple[Value | Any, ...]
    outs: tuple[int, ...]
    takes_out: bool = False  # fn accepts out= (only with one output)
    name: str = ""


@dataclass
class Plan:
    """A compiled program: attribute loads, steps, and where each output component comes from."""

    numerics: nm.Numerics
    loads: list[tuple[int, int, int]] = field(default_factory=list)  # (buf, attribute, comp)
    ops: list[Op] = field(default_factory=list)
    results: dict[int, list[Value]] = field(default_factory=dict)  # output -> 4 values
    slots: dict[int, int] = field(default_factory=dict)  # buffer id -> storage slot
    nslots: int = 0
    int_bufs: set[int] = field(default_factory=set)  # buffers holding A0 (int32)
    condition_loads: bool = False  # spec: flush denormal inputs as they are loaded


class Compiler:
    def __init__(self, program: Program, inputs: RunInputs) -> None:
        self.program = program
        self.n = nm.get(inputs.numerics)
        self.dt = self.n.dtype
        self.constants = inputs.constants
        self.attributes = inputs.attributes
        self.plan = Plan(self.n, condition_loads=self.n.name == "spec")
        self.next_id = 0
        self.memo: dict[tuple[Any, ...], tuple[Value, ...]] = {}
        zero, one = self.const(0.0), self.const(1.0)
        self.regs: dict[tuple[RegFile, int, int], Value] = {}
        self.defaults = {RegFile.TEMP: (zero,) * 4, RegFile.OUTPUT: (zero, zero, zero, one)}
        self.a0: Value = Const(np.int32(0))  # §2.14.1.3: A0 starts at 0
        self.columns: dict[int, np.ndarray] = {}  # c[] component columns for relative reads

    # -- values ---------------------------------------------------------------------------
    def const(self, x: Any) -> Const:
        return Const(np.asarray(x, dtype=self.dt)[()])

    def new_buf(self) -> Buf:
        self.next_id += 1
        return Buf(self.next_id)

    def emit(self, name: str, fn: Callable[..., Any], args: tuple[Any, ...], nout: int = 1,
             takes_out: bool = False) -> tuple[Value, ...]:
        """A step, folded when every operand is a constant and shared when already computed."""
        key = (name, *(a.key if isinstance(a, Const | Buf) else
                       ("x", id(a) if isinstance(a, np.ndarray) else repr(a)) for a in args))
        if key in self.memo:
            return self.memo[key]
        if all(not isinstance(a, Buf) for a in args):
            raw = fn(*(a.value if isinstance(a, Const) else a for a in args))
            vals = tuple(raw) if nout > 1 else (raw,)
            result: tuple[Value, ...] = tuple(Const(np.asarray(v)[()]) for v in vals)
        else:
            result = tuple(self.new_buf() for _ in range(nout))
            self.plan.ops.append(Op(fn, args, tuple(b.id for b in result),  # type: ignore[union-attr]
                                    takes_out and nout == 1, name))
        self.memo[key] = result
        return result

    def read(self, src: SrcReg, slot: int) -> Value:
        """Swizzle slot ``slot`` of a source operand, negation applied."""
        comp = src.swizzle[slot]
        if src.file is RegFile.PARAM and not src.relative:
            value: Value = self.const(self.constants[src.index, comp])
        elif src.file is RegFile.PARAM:
            value = self.relative(src.index, comp)
        elif src.file is RegFile.ATTRIB:
            value = self.attribute(src.index, comp)
        else:
            value = self.regs.get((src.file, src.index, comp),
                                  self.defaults[RegFile.TEMP][comp])
        if src.negate:
            (value,) = self.emit("neg", self.n.neg, (value,))
        return value

    def attribute(self, index: int, comp: int) -> Value:
        data = self.attributes[index]
        if comp >= data.shape[1]:  # not given: VertexAttrib{k}NV's 0 or 1 (§2.14.1.1)
            return self.const(default_component(comp))
        if data.shape[0] == 1:  # one current value for every vertex: a constant
            return self.const(self.n.condition(data[0, comp]))
        key = ("attr", index, comp)
        if key not in self.memo:
            buf = self.new_buf()
            self.plan.loads.append((buf.id, index, comp))
            self.memo[key] = (buf,)
        return self.memo[key][0]

    def relative(self, offset: int, comp: int) -> Value:
        table = self.constants
        if isinstance(self.a0, Const):
            addr = int(self.a0.value) + offset
            inside = 0 <= addr < NUM_PARAMS
            return self.const(table[addr, comp] if inside else 0.0)
        if comp not in self.columns:
            self.columns[comp] = np.ascontiguousarray(table[:, comp])
        return self.emit("gather", _gather, (self.a0, offset, self.columns[comp]))[0]

    # -- instructions ---------------------------------------------------------------------
    def compile(self, outputs: tuple[int, ...]) -> Plan:
        masks = live_masks(self.program, outputs)
        for ins, live in zip(self.program.instructions, masks, strict=True):
            if not live:
                continue
            comps = ["xyzw".index(c) for c in live]
            slots = needed_slots(ins, comps)
            ops = [{s: self.read(src, s) for s in sorted(need)}
                   for src, need in zip(ins.srcs, slots, strict=True)]
            if ins.opcode == "ARL":
                (self.a0,) = self.emit("arl", self.n.arl, (ops[0][0],))
                if isinstance(self.a0, Buf):
                    self.plan.int_bufs.add(self.a0.id)
                continue
            values = self.instruction(ins.opcode, ops, comps)
            for c in comps:
                self.regs[(ins.dst.file, ins.dst.index, c)] = values[c]
        plan = self.plan
        for o in outputs:
            plan.results[o] = [self.regs.get((RegFile.OUTPUT, o, c),
                                             self.defaults[RegFile.OUTPUT][c]) for c in range(4)]
        return plan

    def instruction(self, op: str, a: list[dict[int, Value]], comps: list[int]
                    ) -> dict[int, Value]:
        n, e = self.n, self.emit
        one = self.const(1.0)
        if op == "MOV":
            return {c: a[0][c] for c in comps}
        binary = {"MUL": (n.mul, True), "ADD": (n.add, True), "SUB": (n.sub, True),
                  "MIN": (n.min, False), "MAX": (n.max, False), "SLT": (n.slt, False),
                  "SGE": (n.sge, False)}
        if op in binary:
            fn, takes_out = binary[op]
            return {c: e(op, fn, (a[0][c], a[1][c]), takes_out=takes_out)[0] for c in comps}
        if op == "MAD":
            return {c: e("MAD", n.mad, (a[0][c], a[1][c], a[2][c]), takes_out=True)[0]
                    for c in comps}
        if op == "ABS":
            return {c: e("ABS", n.abs, (a[0][c],))[0] for c in comps}
        if op in ("DP3", "DP4", "DPH"):
            # The same left-to-right order as Numerics.dot: ((t0 + t1) + t2) + t3.
            count = 4 if op == "DP4" else 3
            acc = e("MUL", n.mul, (a[0][0], a[1][0]), takes_out=True)[0]
            for i in range(1, count):
                prod = e("MUL", n.mul, (a[0][i], a[1][i]), takes_out=True)[0]
                acc = e("ADD", n.add, (acc, prod), takes_out=True)[0]
            if op == "DPH":
                acc = e("ADD", n.add, (acc, a[1][3]), takes_out=True)[0]
            return dict.fromkeys(comps, acc)
        if op in ("RCP", "RSQ", "RCC"):
            fn = {"RCP": n.rcp, "RSQ": n.rsq, "RCC": n.rcc}[op]
            return dict.fromkeys(comps, e(op, fn, (a[0][0],))[0])
        if op in ("EXP", "LOG"):
            fn = n.exp if op == "EXP" else n.log
            q = e(op, fn, (a[0][0],), nout=3) if any(c < 3 for c in comps) else ()
            return {c: (q[c] if c < 3 else one) for c in comps}
        if op == "LIT":
            out: dict[int, Value] = {0: one, 3: one}
            if 1 in comps and 2 not in comps:  # destination.y needs only t.x
                out[1] = e("LIT", n.lit, (a[0][0], self.const(0.0), self.const(0.0)), 2)[0]
            elif 2 in comps:
                ly, lz = e("LIT", n.lit, (a[0][0], a[0][1], a[0][3]), 2)
                out[1], out[2] = ly, lz
            return {c: out[c] for c in comps}
        if op == "DST":
            out = {0: one}
            if 1 in comps:
                out[1] = e("MUL", n.mul, (a[0][1], a[1][1]), takes_out=True)[0]
            if 2 in comps:
                out[2] = a[0][2]
            if 3 in comps:
                out[3] = a[1][3]
            return {c: out[c] for c in comps}
        raise AssertionError(f"no SIMD lowering for {op}")


def _gather(a0: np.ndarray, offset: int, column: np.ndarray) -> np.ndarray:
    # §2.14.1.9: relative reads outside 0..95 read 0 (A0 is already clamped by ARL).
    addr = a0 + offset
    inside = (addr >= 0) & (addr < NUM_PARAMS)
    return np.where(inside, column[np.where(inside, addr, 0)], column.dtype.type(0))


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


def _run_chunk(plan: Plan, inputs: RunInputs, start: int, stop: int,
               store: list[np.ndarray], ints: dict[int, np.ndarray],
               results: dict[int, np.ndarray]) -> None:
    m = stop - start
    full = m == len(store[0]) if store else True
    bufs = store if full else [b[:m] for b in store]
    slots = plan.slots
    values: dict[int, Any] = {}

    def get(arg: Any) -> Any:
        if isinstance(arg, Const):
            return arg.value
        if isinstance(arg, Buf):
            return values[arg.id]
        return arg

    for buf, attr, comp in plan.loads:
        dest = bufs[slots[buf]]
        np.copyto(dest, inputs.attributes[attr][start:stop, comp], casting="same_kind")
        if plan.condition_loads:
            dest[...] = plan.numerics.condition(dest)
        values[buf] = dest
    for op in plan.ops:
        args = [get(a) for a in op.args]
        if op.takes_out:
            dest = bufs[slots[op.outs[0]]]
            op.fn(*args, out=dest)
            values[op.outs[0]] = dest
            continue
        raw = op.fn(*args)
        outs = raw if len(op.outs) > 1 else (raw,)
        for buf, val in zip(op.outs, outs, strict=True):
            if buf in plan.int_bufs:
                values[buf] = np.asarray(val)
                continue
            dest = bufs[slots[buf]]
            dest[...] = val
            values[buf] = dest
    for o, vals in plan.results.items():
        out = results[o]
        for c, v in enumerate(vals):
            if isinstance(v, Buf):
                out[start:stop, c] = values[v.id]


def execute(inputs: RunInputs) -> dict[int, np.ndarray]:
    """Run ``inputs.program`` over every vertex; see vpasm.backends.RunInputs. Options:
    ``chunk`` (vertices per chunk) and ``threads`` (default: one per CPU, at most 2 chunks
    each)."""
    policy = nm.get(inputs.numerics)
    with nm.quiet():
        plan = Compiler(inputs.program, inputs).compile(inputs.outputs)
    allocate(plan)
    n = inputs.n
    results: dict[int, np.ndarray] = {}
    for o, vals in plan.results.items():
        out = np.empty((n, 4), dtype=policy.dtype)
        for c, v in enumerate(vals):
            if isinstance(v, Const):
                out[:, c] = v.value
        results[o] = out
    if n == 0 or (not plan.ops and not plan.loads):
        return canonical_nans(results)
    chunk = int(inputs.options.get("chunk", DEFAULT_CHUNK))  # type: ignore[call-overload]
    chunk = max(1, min(chunk, n))
    starts = list(range(0, n, chunk))
    threads = int(inputs.options.get("threads", os.cpu_count() or 1))  # type: ignore[call-overload]
    threads = max(1, min(threads, len(starts)))

    def worker(first: int) -> None:
        store = [np.empty(chunk, dtype=policy.dtype) for _ in range(plan.nslots)]
        with nm.quiet():
            for s in starts[first::threads]:
                _run_chunk(plan, inputs, s, min(s + chunk, n), store, {}, results)

    if threads == 1:
        worker(0)
    else:
        with ThreadPoolExecutor(threads) as pool:
            list(pool.map(worker, range(threads)))
    return canonical_nans(results) if policy.name == "fast" else results
