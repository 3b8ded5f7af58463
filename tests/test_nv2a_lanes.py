"""The nv2a policy's adder and MUL in their vector-lane form against the formulation they
replaced (issue 22), bit for bit.

`vpasm.sim.policies.nv2a` was rewritten for the compiled tier's vector lanes (int32 lanes
instead of numba's int64 ones, no DAZ pass, one select for every Inf and NaN case); the bits
must not move, since they model measured NV2A hardware. The old functions are kept here, as
they were (commit eeb76a6), and every operation that reaches the adder or MUL (ADD, SUB, MUL,
MAD, DP3, DPH, DP4, DST.y) runs on both over the same operands: uniform random bit patterns,
the edge values (+-0, +-Inf, quiet and signalling NaNs of either sign, the smallest and largest
denormal, FLT_MIN, FLT_MAX, 1), operands whose exponents are 0..40 apart, cancelling pairs and
products at the flush and overflow boundaries, each operand drawn from these sets on its own.

``VPASM_LANES_N`` sets the operands per set (default 2^18) and ``VPASM_LANES_SEED`` the seed
(default 0); the branch was checked with 2^22 operands per set under seeds 0..3.
"""

from __future__ import annotations

import itertools
import math
import os
from collections.abc import Callable
from typing import Any

import numba
import numpy as np
import pytest

from vpasm.sim import fmath
from vpasm.sim.policies import nv2a as na

N = int(os.environ.get("VPASM_LANES_N", str(1 << 18)))
SEED = int(os.environ.get("VPASM_LANES_SEED", "0"))
jit = numba.njit(cache=False, nogil=True, error_model="numpy")

# --------------------------------------------------------------------------- the old model
# Verbatim (names prefixed) from vpasm/sim/policies/nv2a.py at eeb76a6.

_SIGN = np.int32(-0x80000000)
_ABS = np.int32(0x7FFFFFFF)
_EXP_MASK = np.int32(0x7F800000)
_FRAC = np.int32(0x007FFFFF)
_HIDDEN = np.int32(0x00800000)
_PINF = np.int32(0x7F800000)
_NINF = np.int32(-0x00800000)
_NAN = np.int32(0x7FFFFFFF)
_FLT_MAX = np.int32(0x7F7FFFFF)
_ABS64 = np.int64(0x7FFFFFFFFFFFFFFF)
_TRUNC29 = np.int64(-(1 << 29))
_F64_FLT_MIN = np.int64(897 << 52)
_F64_2P128 = np.int64(1151 << 52)
_F64_INF = np.int64(2047 << 52)
_SHIFTER = 6755399441055744.0
_SHIFTER_BITS = np.int64(0x4338000000000000)
_ALIGN_LIMIT = np.int32(31)


@jit
def _old_daz_bits(b: Any) -> Any:
    tiny = (b & _EXP_MASK) == 0
    return (b & _SIGN) if tiny else b


@jit
def _old_pow2(k: Any) -> Any:
    return fmath.f64_from_bits(np.int64((k + 1023) << 52))


@jit
def _old_finish(v: Any) -> Any:
    u = fmath.f64_bits(v) & _TRUNC29
    mag = u & _ABS64
    rb = fmath.f32_bits(np.float32(fmath.f64_from_bits(u)))
    sign = rb & _SIGN
    rb = sign if mag < _F64_FLT_MIN else rb
    rb = (sign | _FLT_MAX) if ((mag >= _F64_2P128) & (mag < _F64_INF)) else rb
    return _NAN if v != v else rb


@jit
def _old_mul_bits(a: Any, b: Any) -> Any:
    zero = ((fmath.f32_bits(a) & _EXP_MASK) == 0) | ((fmath.f32_bits(b) & _EXP_MASK) == 0)
    p = np.float64(a) * np.float64(b)
    r = _old_finish(p)
    return np.int32(0) if zero else r


@jit
def _old_mul(a: Any, b: Any) -> Any:
    return fmath.f32_from_bits(np.int32(_old_mul_bits(a, b)))


@jit
def _old_exact_f64(s: Any) -> Any:
    return fmath.f64_from_bits(np.int64(s) + _SHIFTER_BITS) - _SHIFTER


@jit
def _old_special(r: Any, special: Any, pinf: Any, ninf: Any, nan: Any) -> Any:
    sr = _PINF if pinf > 0 else _NINF
    sr = _NAN if (nan + pinf * ninf) > 0 else sr
    return sr if special else r


@jit
def _old_shift(d: Any) -> Any:
    return _ALIGN_LIMIT if d > _ALIGN_LIMIT else d


@jit
def _counts(b: Any) -> Any:
    return np.int32(b == _PINF), np.int32(b == _NINF), np.int32((b & _ABS) > _PINF)


@jit
def _old_sum4(a: Any, b: Any, c: Any, d: Any) -> Any:
    ba = _old_daz_bits(fmath.f32_bits(a))
    bb = _old_daz_bits(fmath.f32_bits(b))
    bc = _old_daz_bits(fmath.f32_bits(c))
    bd = _old_daz_bits(fmath.f32_bits(d))
    pa, na_, qa = _counts(ba)
    pb, nb, qb = _counts(bb)
    pc, nc, qc = _counts(bc)
    pd, nd, qd = _counts(bd)
    pinf = pa + pb + pc + pd
    ninf = na_ + nb + nc + nd
    nan = qa + qb + qc + qd
    ea = (ba >> 23) & np.int32(0xFF)
    eb = (bb >> 23) & np.int32(0xFF)
    ec = (bc >> 23) & np.int32(0xFF)
    ed = (bd >> 23) & np.int32(0xFF)
    ea = np.int32(0) if ea == 255 else ea
    eb = np.int32(0) if eb == 255 else eb
    ec = np.int32(0) if ec == 255 else ec
    ed = np.int32(0) if ed == 255 else ed
    top = ea if ea > eb else eb
    top2 = ec if ec > ed else ed
    top = top if top > top2 else top2
    ma = ((ba & _FRAC) | _HIDDEN) << np.int32(5)
    ma = ma if ea != 0 else np.int32(0)
    mb = ((bb & _FRAC) | _HIDDEN) << np.int32(5)
    mb = mb if eb != 0 else np.int32(0)
    mc = ((bc & _FRAC) | _HIDDEN) << np.int32(5)
    mc = mc if ec != 0 else np.int32(0)
    md = ((bd & _FRAC) | _HIDDEN) << np.int32(5)
    md = md if ed != 0 else np.int32(0)
    ma = ma >> _old_shift(top - ea)
    mb = mb >> _old_shift(top - eb)
    mc = mc >> _old_shift(top - ec)
    md = md >> _old_shift(top - ed)
    s = ((-ma if ba < 0 else ma) + (-mb if bb < 0 else mb)
         + (-mc if bc < 0 else mc) + (-md if bd < 0 else md))
    r = _old_finish(_old_exact_f64(s) * _old_pow2(np.int64(top) - 155))
    return fmath.f32_from_bits(np.int32(_old_special(r, (pinf + ninf + nan) > 0, pinf, ninf,
                                                     nan)))


@jit
def _old_sum2(a: Any, b: Any) -> Any:
    ba = _old_daz_bits(fmath.f32_bits(a))
    bb = _old_daz_bits(fmath.f32_bits(b))
    ea = (ba >> 23) & np.int32(0xFF)
    eb = (bb >> 23) & np.int32(0xFF)
    special = (ea == 255) | (eb == 255)
    ea = np.int32(0) if ea == 255 else ea
    eb = np.int32(0) if eb == 255 else eb
    top = ea if ea > eb else eb
    ma = ((ba & _FRAC) | _HIDDEN) << np.int32(5)
    ma = ma if ea != 0 else np.int32(0)
    mb = ((bb & _FRAC) | _HIDDEN) << np.int32(5)
    mb = mb if eb != 0 else np.int32(0)
    ma = ma >> _old_shift(top - ea)
    mb = mb >> _old_shift(top - eb)
    s = (-ma if ba < 0 else ma) + (-mb if bb < 0 else mb)
    r = _old_finish(_old_exact_f64(s) * _old_pow2(np.int64(top) - 155))
    pa, na_, qa = _counts(ba)
    pb, nb, qb = _counts(bb)
    return fmath.f32_from_bits(np.int32(_old_special(r, special, pa + pb, na_ + nb, qa + qb)))


@jit
def _old_add(a: Any, b: Any) -> Any:
    return _old_sum2(a, b)


@jit
def _old_sub(a: Any, b: Any) -> Any:
    return _old_sum2(a, fmath.f32_from_bits(np.int32(fmath.f32_bits(b) ^ _SIGN)))


@jit
def _old_mad(a: Any, b: Any, c: Any) -> Any:
    return _old_sum2(_old_mul(a, b), c)


@jit
def _old_dp3(a0: Any, a1: Any, a2: Any, b0: Any, b1: Any, b2: Any) -> Any:
    return _old_sum4(_old_mul(a0, b0), _old_mul(a1, b1), _old_mul(a2, b2), np.float32(0.0))


@jit
def _old_dph(a0: Any, a1: Any, a2: Any, b0: Any, b1: Any, b2: Any, b3: Any) -> Any:
    return _old_sum4(_old_mul(a0, b0), _old_mul(a1, b1), _old_mul(a2, b2), b3)


@jit
def _old_dp4(a0: Any, a1: Any, a2: Any, a3: Any, b0: Any, b1: Any, b2: Any, b3: Any) -> Any:
    return _old_sum4(_old_mul(a0, b0), _old_mul(a1, b1), _old_mul(a2, b2), _old_mul(a3, b3))


@jit
def _old_daz(x: Any) -> Any:
    return fmath.f32_from_bits(np.int32(_old_daz_bits(fmath.f32_bits(x))))


_RCC_LO, _RCC_HI = 2.0 ** -64, 2.0 ** 64
_TRUNC30 = np.int64(-(1 << 30))


@jit
def _old_rcp(x: Any) -> Any:
    return fmath.f32_from_bits(np.int32(_old_finish(1.0 / np.float64(_old_daz(x)))))


@jit
def _old_rcc(x: Any) -> Any:
    v = 1.0 / np.float64(_old_daz(x))
    m = math.fabs(v)
    m = _RCC_LO if m < _RCC_LO else (_RCC_HI if m > _RCC_HI else m)
    return fmath.f32_from_bits(np.int32(_old_finish(math.copysign(m, v))))


@jit
def _old_rsq(x: Any) -> Any:
    v = 1.0 / math.sqrt(math.fabs(np.float64(_old_daz(x))))
    u = fmath.f64_bits(v) & _TRUNC30
    r = _old_finish(fmath.f64_from_bits(u))
    return fmath.f32_from_bits(np.int32(_NAN if v != v else r))


# --------------------------------------------------------------------------- loops

def _loop(fn: Any, k: int) -> Callable[[np.ndarray, np.ndarray], None]:
    """A compiled loop ``out[i] = fn(x[0, i], ..., x[k - 1, i])`` over float32 rows."""
    args = ", ".join(f"x[{j}, i]" for j in range(k))
    src = f"def loop(x, out):\n    for i in range(out.shape[0]):\n        out[i] = fn({args})\n"
    scope: dict[str, Any] = {"fn": fn}
    exec(src, scope)  # (a loop of fixed arity around a compiled function)
    return jit(scope["loop"])  # type: ignore[no-any-return]


#: op -> (arity, new function, old function)
OPS: dict[str, tuple[int, Any, Any]] = {
    "add": (2, na.add, _old_add), "sub": (2, na.sub, _old_sub), "mul": (2, na.mul, _old_mul),
    "dst_y": (2, na.dst_y, _old_mul), "mad": (3, na.mad, _old_mad),
    "dp3": (6, na.dp3, _old_dp3), "dph": (7, na.dph, _old_dph), "dp4": (8, na.dp4, _old_dp4),
    # the ILU's truncation (`_finish`, also EXP's, LOG's and LIT's)
    "rcp": (1, na.rcp, _old_rcp), "rcc": (1, na.rcc, _old_rcc), "rsq": (1, na.rsq, _old_rsq),
}
_LOOPS: dict[str, tuple[Any, Any]] = {}


def loops(op: str) -> tuple[Any, Any]:
    """The compiled (new, old) loops of ``op``, made once."""
    if op not in _LOOPS:
        k, new, old = OPS[op]
        _LOOPS[op] = (_loop(new, k), _loop(old, k))
    return _LOOPS[op]


# --------------------------------------------------------------------------- operands

EDGES = np.array([
    0x00000000, 0x80000000,  # +-0
    0x7F800000, 0xFF800000,  # +-Inf
    0x7FC00000, 0xFFC00000, 0x7FFFFFFF, 0xFFFFFFFF,  # quiet NaNs
    0x7F800001, 0xFFA5A5A5, 0x7FA5A5A5,  # signalling NaNs
    0x00000001, 0x807FFFFF, 0x007FFFFF, 0x80000001,  # smallest / largest denormals
    0x00800000, 0x80800000, 0x00800001,  # FLT_MIN and its neighbour
    0x7F7FFFFF, 0xFF7FFFFF, 0x7F7FFFFE,  # FLT_MAX
    0x3F800000, 0xBF800000, 0x3F7FFFFF, 0x3F800001,  # 1 and its neighbours
    0x1F800000, 0x5F800000, 0x20000000, 0x5F7FFFFF,  # products near 2^-126 and 2^128
    0x33800000, 0x4B800000, 0x0C000000,  # 2^-24, 2^24, 2^-103
], dtype=np.uint32).view(np.int32)


def _bits_of(sign: np.ndarray, exp: np.ndarray, frac: np.ndarray) -> np.ndarray:
    return ((sign.astype(np.int64) << 31) | (np.clip(exp, 0, 255).astype(np.int64) << 23)
            | frac.astype(np.int64)).astype(np.uint32).view(np.int32)


def operands(rng: np.random.Generator, n: int, k: int, kind: str) -> np.ndarray:
    """``k`` rows of ``n`` float32 operands of one ``kind`` of set (see the module docstring);
    for ``"mixed"`` every operand picks its set on its own."""
    return np.ascontiguousarray(_operand_bits(rng, n, k, kind)).view(np.float32)


def _operand_bits(rng: np.random.Generator, n: int, k: int, kind: str) -> np.ndarray:
    def frac(size: Any) -> np.ndarray:
        return rng.integers(0, 1 << 23, size=size, dtype=np.int64)

    def sign(size: Any) -> np.ndarray:
        return rng.integers(0, 2, size=size, dtype=np.int64)

    if kind == "random":
        x = rng.integers(-(1 << 31), 1 << 31, size=(k, n), dtype=np.int64).astype(np.int32)
    elif kind == "edges":
        x = EDGES[rng.integers(0, EDGES.size, size=(k, n))]
    elif kind == "near":  # exponents 0..40 apart around a common one
        e0 = rng.integers(1, 255, size=n)
        e = e0 + rng.integers(-40, 41, size=(k, n))
        x = _bits_of(sign((k, n)), e, frac((k, n)))
    elif kind == "cancel":  # each pair (even, odd row) nearly cancels
        e0 = rng.integers(1, 255, size=(k, n))
        x = _bits_of(sign((k, n)), e0, frac((k, n)))
        flips = rng.integers(0, 1 << rng.integers(0, 24), size=(k, n), dtype=np.int64)
        for j in range(1, k, 2):
            x[j] = (x[j - 1] ^ np.int32(-0x80000000)) ^ flips[j].astype(np.int32)
    elif kind == "products":  # operand exponents that put a product near 2^-126 or 2^128
        ea = rng.integers(1, 255, size=(k, n))
        target = np.where(rng.integers(0, 2, size=(k, n)) == 0, 1, 254)
        eb = target + 127 - ea + rng.integers(-2, 3, size=(k, n))
        x = _bits_of(sign((k, n)), ea, frac((k, n)))
        # the odd rows are the other factors of a DP's products (rows j, j + k / 2)
        half = k // 2
        if half:
            x[half:2 * half] = _bits_of(sign((half, n)), eb[:half], frac((half, n)))
        if k == 2:  # MUL, ADD
            x[1] = _bits_of(sign(n), eb[0], frac(n))
    elif kind == "dp_cancel":  # DP products that cancel: a1 * b1 = -(a0 * b0) or nearly
        x = _operand_bits(rng, n, k, "near")
        if k >= 6:
            half = k // 2
            x[1] = x[0] ^ np.int32(-0x80000000)
            x[half + 1] = x[half] ^ rng.integers(0, 4, size=n).astype(np.int32)
    elif kind == "mixed":
        sets = [_operand_bits(rng, n, k, s) for s in SETS[:-1]]
        pick = rng.integers(0, len(sets), size=(k, n))
        x = np.choose(pick, sets)
    else:
        raise ValueError(kind)
    return np.asarray(x, dtype=np.int32)


SETS = ("random", "edges", "near", "cancel", "products", "dp_cancel", "mixed")


def differences(op: str, x: np.ndarray) -> np.ndarray:
    """Indices where the new and the old ``op`` differ in any bit, for the operand rows ``x``."""
    new, old = loops(op)
    a = np.empty(x.shape[1], dtype=np.float32)
    b = np.empty(x.shape[1], dtype=np.float32)
    new(x, a)
    old(x, b)
    return np.flatnonzero(a.view(np.int32) != b.view(np.int32))


def _report(op: str, x: np.ndarray, bad: np.ndarray) -> str:
    i = int(bad[0])
    new, old = loops(op)
    col = np.ascontiguousarray(x[:, i:i + 1])
    a = np.empty(1, np.float32)
    b = np.empty(1, np.float32)
    new(col, a)
    old(col, b)
    ops = ", ".join(f"0x{v:08X}" for v in col[:, 0].view(np.uint32))
    return (f"{op}({ops}): new 0x{a.view(np.uint32)[0]:08X}, old 0x{b.view(np.uint32)[0]:08X}"
            f" ({bad.size} of {x.shape[1]} differ)")


# --------------------------------------------------------------------------- tests

@pytest.mark.parametrize("kind", SETS)
@pytest.mark.parametrize("op", sorted(OPS))
def test_same_bits_as_the_old_model(op: str, kind: str) -> None:
    k = OPS[op][0]
    rng = np.random.default_rng([22, k, SETS.index(kind), SEED])
    x = operands(rng, N, k, kind)
    bad = differences(op, x)
    assert bad.size == 0, _report(op, x, bad)


@jit
def _finish_loop(fn: Any, v: np.ndarray, out: np.ndarray) -> None:
    for i in range(v.shape[0]):
        out[i] = fn(v[i])


def test_finish_on_float64_patterns() -> None:
    """`_finish` (every ILU result goes through it) against the old one on float64 bit patterns:
    uniform ones, and ones around 2^-126, 2^128, FLT_MAX, the infinities and NaNs."""
    rng = np.random.default_rng([24, SEED])
    uniform = rng.integers(-(1 << 63), (1 << 63) - 1, size=N, dtype=np.int64)
    edges = np.array([0, 897, 896, 1150, 1151, 1152, 2046, 2047], dtype=np.int64)
    near = ((rng.integers(0, 2, size=N, dtype=np.int64) << 63)
            | (edges[rng.integers(0, edges.size, size=N)] << 52)
            | rng.integers(0, 1 << 52, size=N, dtype=np.int64))
    fmax = np.int64(0x47EFFFFFE0000000) + rng.integers(-(1 << 31), 1 << 31, size=N)
    for v in (uniform, near, fmax):
        x = v.view(np.float64)
        a = np.empty(N, np.int32)
        b = np.empty(N, np.int32)
        _finish_loop(na._finish, x, a)
        _finish_loop(_old_finish, x, b)
        bad = np.flatnonzero(a != b)
        assert bad.size == 0, (f"_finish(0x{v.view(np.uint64)[bad[0]]:016X}): new "
                               f"0x{a.view(np.uint32)[bad[0]]:08X}, old "
                               f"0x{b.view(np.uint32)[bad[0]]:08X}")


@pytest.mark.parametrize("op", ["add", "sub", "mul", "mad", "rcp", "rcc", "rsq"])
def test_every_pair_of_edge_values(op: str) -> None:
    """Exhaustive over the edge values (and, for MAD, every third operand of them)."""
    k = OPS[op][0]
    x = np.array(list(itertools.product(EDGES, repeat=k)), dtype=np.int32).T
    x = np.ascontiguousarray(x).view(np.float32)
    bad = differences(op, x)
    assert bad.size == 0, _report(op, x, bad)


def test_the_sets_reach_every_case() -> None:
    """The operand sets are not vacuous: among DP4's results there are NaNs, infinities,
    +-FLT_MAX, +0 from a cancellation, flushed zeros of both signs and ordinary values."""
    rng = np.random.default_rng([23, SEED])
    seen: set[int] = set()
    out = np.empty(N, np.float32)
    for kind in SETS:
        x = operands(rng, N, 8, kind)
        loops("dp4")[0](x, out)
        seen.update(int(v) for v in np.unique(out.view(np.uint32)[:4096]))
        seen.update(int(v) for v in np.unique(out.view(np.uint32)) if v in (
            0x00000000, 0x80000000, 0x7F800000, 0xFF800000, 0x7FFFFFFF, 0x7F7FFFFF,
            0xFF7FFFFF))
    assert {0x00000000, 0x80000000, 0x7F800000, 0xFF800000, 0x7FFFFFFF, 0x7F7FFFFF,
            0xFF7FFFFF} <= seen
    assert len(seen) > 1000
