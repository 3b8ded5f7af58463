"""A policy on arrays: its scalar arithmetic (the module's ``OPS``) run over every element.

The reference executor and the SIMD executor's NumPy plan compute with whole arrays (one value
per vertex) or 0-d values (a constant register component). `Numerics` gives them every
operation of a policy in that form, derived from the policy's one statement: for each
operation a loop over the elements that calls the policy's scalar function, generated as
Python source and compiled by numba (kept on disk, `vpasm.sim.jitcache`). So every tier runs
the same code for each value, and none restates the arithmetic.

Calling convention: every operation is elementwise and broadcasts. Results have the policy's
``dtype`` (ARL: int32); when every operand is 0-d the result is 0-d (a NumPy scalar). Every
operation takes ``out=`` (a contiguous array, or a tuple of them for EXP, LOG and LIT) to write
into; ``out`` may be one of the operands. Operands are first conditioned as the policy
conditions outside values (spec flushes denormals), so an operation is right on any input.
"""

from __future__ import annotations

import hashlib
import threading
from collections.abc import Callable, Sequence
from functools import partial
from typing import Any

import numpy as np

from ...asm.semantics import Arithmetic
from .. import jitcache
from . import ARITY, OUTPUTS, Policy


def quiet() -> np.errstate:
    """NumPy's floating point warnings silenced (overflow, 0/0, ...): the machine raises no
    exceptions (§2.14.1.11), and neither should a simulated program."""
    return np.errstate(all="ignore")


def _loop_source(policy: Policy, op: str, scalars: tuple[bool, ...],
                 hardware: bool = False) -> str:
    """The loop of one operation, ``o0[i], ... = OP(C(a0[i]), ...)``, with the operands marked
    in ``scalars`` (0-d values: a constant register component) read once before it. Every
    array is contiguous, so LLVM sees unit strides and vectorises the loop. With ``hardware``
    the loop is the policy's ``HARDWARE_OPS`` one, run on the CPU's round-toward-zero mode
    (MXCSR, set around the loop and restored after it, as the fused kernels do)."""
    k, m = ARITY[op], OUTPUTS.get(op, 1)
    cond = "" if op == "condition" else "_C"
    args = [f"a{j}" for j in range(k)]
    outs = [f"o{j}" for j in range(m)]
    pre = [f"    s{j} = {cond}(a{j}[0])" for j in range(k) if scalars[j]]
    reads = ", ".join(f"s{j}" if scalars[j] else f"{cond}(a{j}[i])" for j in range(k))
    table = "HARDWARE_OPS" if hardware else "OPS"
    head = [f'"""A vpasm array loop of the {policy.name} policy (vpasm.sim.policies.arrays)."""',
            f"# sources {jitcache.source_key()}", f"import {policy.arithmetic.__name__} as P",
            *(["from vpasm.sim.backends import scalar as S"] if hardware else []),
            "from vpasm.sim.policies import common as K", "",
            "_C = P.OPS['condition']", f"_F = P.{table}[{op!r}]"]
    loop = (f"    for i in range(o0.shape[0]):\n"
            f"        {', '.join(f'{o}[i]' for o in outs)} = _F({reads})")
    if op == "lit" and scalars == (False, False, True) and all(
            policy.has(part) for part in LIT_PARTS):
        # One power for every vertex (a constant w): decided once, before the loop, so that an
        # integer power's loop vectorises (the policy's lit decides it per element, and its
        # other branch, exp2/log2's table reads, keeps LLVM from vectorising the loop at all).
        # The integer branch is `common.lit_of`'s own, from the policy's parts.
        return "\n".join([
            *head, "_LY = P.OPS['lit_y']", "_LB = P.OPS['lit_base']",
            "_LR = P.OPS['lit_round']", "", "",
            f"def loop({', '.join(args + outs)}):", *pre,
            "    wc = K.lit_clamp(s2)",
            "    if not K.small_integer(wc):", "    " + loop.replace("\n", "\n    "),
            "        return", "    k = int(wc)",
            "    for i in range(o0.shape[0]):",
            "        o0[i], o1[i] = K.lit_int_power(_C(a0[i]), _C(a1[i]), k, _LY, _LB, _LR)",
            ""])
    return "\n".join([
        *head, "", "", f"def loop({', '.join(args + outs)}):", *pre,
        *(["    default = S.get_mxcsr()", "    S.set_mxcsr(S.toward_zero(default))"]
          if hardware else []),
        loop, *(["    S.set_mxcsr(default)"] if hardware else []), ""])


#: The parts of LIT a policy whose power is the spec's states (`common.lit_of`): with them an
#: array loop (and a kernel, `vpasm.sim.backends.fused`) can decide a constant power once.
LIT_PARTS = ("lit_y", "lit_base", "lit_general", "lit_round")


class Numerics(Arithmetic):
    """A policy's arithmetic on arrays (see the module docstring). ``mad`` and ``dot`` are the
    policy's own where it states them, else composed from ``mul`` and ``add`` by `Arithmetic`."""

    def __init__(self, policy: Policy) -> None:
        self.policy = policy
        self.name = policy.name
        self.dtype: np.dtype[Any] = policy.dtype
        self.description = policy.description
        self._loops: dict[tuple[str, tuple[bool, ...], bool], Any] = {}
        self._lock = threading.Lock()

    def __repr__(self) -> str:
        return f"<Numerics {self.name}>"

    # -- the loops ----------------------------------------------------------------------------
    def _loop(self, op: str, scalars: tuple[bool, ...], hardware: bool = False) -> Any:
        """The compiled loop of ``op`` for operands that are arrays or (``scalars``) 0-d values,
        on the CPU's rounding mode with ``hardware`` (see `hardware`), generated and compiled
        once (numba's disk cache keeps it, `jitcache`)."""
        key = (op, scalars, hardware)
        fn = self._loops.get(key)
        if fn is None:
            with self._lock:
                fn = self._loops.get(key)
                if fn is None:
                    from numba import from_dtype, types

                    text = _loop_source(self.policy, op, scalars, hardware)
                    digest = hashlib.sha256(text.encode()).hexdigest()[:16]
                    mod, cached = jitcache.module(f"vpasm_arrays_{self.name}_{op}_{digest}", text)
                    t = from_dtype(self.dtype)
                    arg = types.Array(t, 1, "C", readonly=True)
                    res = types.Array(types.int32 if op == "arl" else t, 1, "C")
                    sig = types.void(*[arg] * ARITY[op], *[res] * OUTPUTS.get(op, 1))
                    fn = self._loops[key] = jitcache.njit(mod.loop, cached, sig)
        return fn

    def hardware(self, op: str) -> bool:
        """Whether ``op`` may run on the CPU's own rounding mode: the policy has a
        ``HARDWARE_OPS`` form of it (spec's add, sub and mul) and this CPU passes the probe
        (`vpasm.sim.backends.scalar.hardware_mode`). Same bits as the software form, several
        times faster (the fused kernels make the same choice)."""
        if not (self.policy.hardware_mode
                and op in getattr(self.policy.arithmetic, "HARDWARE_OPS", {})):
            return False
        from ..backends import scalar

        return scalar.hardware_mode()

    def bound(self, op: str, args: Sequence[Any], outs: Sequence[np.ndarray],
              hardware: bool = False) -> Callable[[], Any]:
        """``op`` over ``args`` into ``outs`` as a call with nothing left to decide: the
        compiled loop and its arrays, bound once (the NumPy plan runs a chunk as one such call
        per step), on the CPU's rounding mode if ``hardware`` and `hardware` allows it.
        Operands are contiguous arrays of the outputs' length or 0-d values; other shapes get
        the general `apply`."""
        n = len(outs[0])
        flat, scalars = [], []
        for a in args:
            a = np.asarray(a)
            if a.ndim == 0 and n != 1:
                flat.append(np.asarray(self.policy.dtype.type(a)).reshape(1))
                scalars.append(True)
            elif (a.ndim == 1 and len(a) == n and a.dtype == self.dtype
                  and a.flags.c_contiguous):
                flat.append(a)
                scalars.append(False)
            else:
                return partial(self.apply, op, *args, out=tuple(outs) if len(outs) > 1
                               else outs[0])
        if not all(o.flags.c_contiguous and o.ndim == 1 for o in outs):
            return partial(self.apply, op, *args, out=tuple(outs) if len(outs) > 1 else outs[0])
        mode = hardware and self.hardware(op)
        return partial(self._loop(op, tuple(scalars), mode), *flat, *outs)

    def apply(self, op: str, *xs: Any, out: Any = None) -> Any:
        """Operation ``op`` of the policy over the elements of ``xs`` (broadcast)."""
        arrs = [np.asarray(x, dtype=self.dtype) for x in xs]
        shape = np.broadcast_shapes(*(a.shape for a in arrs))
        size = int(np.prod(shape)) if shape else 1
        # A one-element operand is read once (a constant component); the others are contiguous
        # 1-D arrays of ``size`` elements (a view where they already are).
        scalars = tuple(a.size == 1 and size != 1 for a in arrs) if shape else (False,) * len(arrs)
        flat = [a.reshape(1) if one else np.ascontiguousarray(
                    np.broadcast_to(a, shape)).reshape(-1) if shape else a.reshape(1)
                for a, one in zip(arrs, scalars, strict=True)]
        nout = OUTPUTS.get(op, 1)
        dtype = np.int32 if op == "arl" else self.dtype
        given = (out,) if isinstance(out, np.ndarray) else (tuple(out) if out else ())
        outs: list[np.ndarray] = []
        for k in range(nout):
            g = given[k] if given else None
            if g is not None and g.dtype == dtype and g.flags.c_contiguous and g.size == size:
                outs.append(g.reshape(-1))  # a view: the loop writes straight into it
            else:
                outs.append(np.empty(size, dtype))
        self._loop(op, scalars)(*flat, *outs)
        results = []
        for k, o in enumerate(outs):
            if given:
                if not np.shares_memory(o, given[k]):
                    given[k][...] = o.reshape(given[k].shape)
                results.append(given[k])
            else:
                results.append(o.reshape(shape) if shape else o[0])
        return results[0] if nout == 1 else tuple(results)

    # -- entry ----------------------------------------------------------------------------------
    def const(self, x: float) -> Any:
        return self.dtype.type(x)

    def condition(self, x: Any) -> Any:
        """Bring an outside value (attribute, program parameter) into the machine."""
        return self.apply("condition", x)

    # -- the operations (each one loop of the policy's scalar function) --------------------------
    def neg(self, x: Any, out: Any = None) -> Any:
        return self.apply("neg", x, out=out)

    def add(self, a: Any, b: Any, out: Any = None) -> Any:
        return self.apply("add", a, b, out=out)

    def sub(self, a: Any, b: Any, out: Any = None) -> Any:
        return self.apply("sub", a, b, out=out)

    def mul(self, a: Any, b: Any, out: Any = None) -> Any:
        return self.apply("mul", a, b, out=out)

    def mad(self, a: Any, b: Any, c: Any, out: Any = None) -> Any:
        if self.policy.has("mad"):
            return self.apply("mad", a, b, c, out=out)
        r = super().mad(a, b, c)
        if out is not None:
            out[...] = r
            return out
        return r

    def dot(self, terms: Sequence[Any]) -> Any:
        op = dot_op(terms)
        if op is not None and self.policy.has(op):
            return self.apply(op, *dot_operands(terms))
        return super().dot(terms)

    def dp3(self, *operands: Any, out: Any = None) -> Any:
        """The policy's own DP3 (a0, a1, a2, b0, b1, b2), where it states one."""
        return self.apply("dp3", *operands, out=out)

    def dp4(self, *operands: Any, out: Any = None) -> Any:
        return self.apply("dp4", *operands, out=out)

    def dph(self, *operands: Any, out: Any = None) -> Any:
        return self.apply("dph", *operands, out=out)

    def min(self, a: Any, b: Any, out: Any = None) -> Any:
        return self.apply("min", a, b, out=out)

    def max(self, a: Any, b: Any, out: Any = None) -> Any:
        return self.apply("max", a, b, out=out)

    def slt(self, a: Any, b: Any, out: Any = None) -> Any:
        return self.apply("slt", a, b, out=out)

    def sge(self, a: Any, b: Any, out: Any = None) -> Any:
        return self.apply("sge", a, b, out=out)

    def abs(self, x: Any, out: Any = None) -> Any:
        return self.apply("abs", x, out=out)

    def rcp(self, x: Any, out: Any = None) -> Any:
        return self.apply("rcp", x, out=out)

    def rsq(self, x: Any, out: Any = None) -> Any:
        return self.apply("rsq", x, out=out)

    def rcc(self, x: Any, out: Any = None) -> Any:
        return self.apply("rcc", x, out=out)

    def arl(self, x: Any, out: Any = None) -> Any:
        return self.apply("arl", x, out=out)

    def exp(self, x: Any, out: Any = None) -> Any:
        return self.apply("exp", x, out=out)

    def log(self, x: Any, out: Any = None) -> Any:
        return self.apply("log", x, out=out)

    def lit(self, x: Any, y: Any, w: Any, out: Any = None) -> Any:
        return self.apply("lit", x, y, w, out=out)


def dot_op(terms: Sequence[Any]) -> str | None:
    """The dot-product primitive a list of terms is (pairs (a, b), DPH's last a bare value):
    ``dp3``, ``dp4``, ``dph``, or None."""
    pairs = [isinstance(t, tuple) for t in terms]
    if pairs == [True] * 3:
        return "dp3"
    if pairs == [True] * 4:
        return "dp4"
    if pairs == [True, True, True, False]:
        return "dph"
    return None


def dot_operands(terms: Sequence[Any]) -> list[Any]:
    """A dot product's operands in the primitive's order: the a's, then the b's (DPH: then the
    bare w)."""
    pairs = [t for t in terms if isinstance(t, tuple)]
    rest = [t for t in terms if not isinstance(t, tuple)]
    return [a for a, _ in pairs] + [b for _, b in pairs] + rest


_MADE: dict[str, Numerics] = {}
_MADE_LOCK = threading.Lock()


def of(policy: Policy) -> Numerics:
    """``policy`` on arrays, made once per policy (its loops compiled as they are first used)."""
    with _MADE_LOCK:
        n = _MADE.get(policy.name)
        if n is None or n.policy is not policy:  # (a test may register a name again)
            n = _MADE[policy.name] = Numerics(policy)
        return n
