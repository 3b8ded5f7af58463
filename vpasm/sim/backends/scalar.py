"""The numerics policies one value at a time: the compiled tier's twin of `vpasm.sim.numerics`.

The fused tier (`vpasm.sim.backends.fused`) lowers a plan to one loop over the vertices; each plan
step becomes a call of the function here named ``<policy>_<step>`` (``spec_add``,
``fast_exp``, ``exact_lit``, ...), compiled by numba and inlined into the loop by LLVM. Each
function does, for one vertex, exactly what the NumPy policy of the same name does for an array
-- the same IEEE operations in the same order -- so the tiers agree to the bit; the tests hold
them to it over generated programs, extreme inputs and every conformance vector.

Everything here runs in the CPU's default mode (round to nearest, no flush): ``spec``'s
round-toward-zero adds and multiplies are emulated exactly as `numerics` does it (a float64
product truncated to 24 bits; a float32 sum corrected by its TwoSum residual), so the bits do
not depend on a rounding mode, on x86 or ARM alike. The transcendentals are vpasm's own
(`vpasm.sim.fmath`), never a library's.

Invariants the kernels keep (and `fused` relies on): under ``spec`` every value is free of
denormals (attributes are conditioned as they are loaded, every result is flushed), so the
operations here do not flush their operands again; under ``spec`` and ``exact`` every NaN an
operation makes is the canonical +NaN.
"""

from __future__ import annotations

import math
import platform
from functools import cache
from typing import Any

import numba
import numpy as np
from numba.core import cgutils, types
from numba.extending import intrinsic, overload

from .. import fmath
from ..numerics import ARL_MAX, ARL_MIN, LIT_POWER_MAX, RCC_MAX, RCC_MIN

jit = numba.njit(cache=True, nogil=True, error_model="numpy", fastmath=False)
# Every function here is marked for LLVM's always-inliner (the kernels' loops vectorise only
# where no call is left in them).
_inline = fmath.always_inline


@jit
def f32_bits(x: np.float32) -> np.int32:
    _inline()
    return fmath.f32_bits(x)


@jit
def f32_from_bits(i: int) -> np.float32:
    _inline()
    return fmath.f32_from_bits(np.int32(i))


@jit
def f64_bits(x: np.float64) -> np.int64:
    _inline()
    return fmath.f64_bits(x)


@jit
def f64_from_bits(i: int) -> np.float64:
    _inline()
    return fmath.f64_from_bits(np.int64(i))

F0, F1 = np.float32(0.0), np.float32(1.0)
D0, D1 = np.float64(0.0), np.float64(1.0)
NAN32 = np.uint32(0x7FC00000).view(np.float32)  # the canonical +NaN
NAN64 = np.float64(np.nan)
FLT_MAX = np.float32(np.finfo(np.float32).max)
FLT_MIN = np.float32(math.ldexp(1.0, -126))
RCC_LO, RCC_HI = np.float32(RCC_MIN), np.float32(RCC_MAX)
INT_POWER_MAX = 16
_TRUNC29 = np.int64(-(1 << 29))  # clears float64's low 29 fraction bits (0xFFFFFFFFE0000000)
_ABS64 = np.int64(0x7FFFFFFFFFFFFFFF)
_F64_FLT_MIN_BITS = np.int64(897 << 52)  # 2^-126
_F64_2P128_BITS = np.int64(1151 << 52)  # 2^128
_F64_INF_BITS = np.int64(2047 << 52)
_EXACT_FRAC_MAX = np.float64(np.nextafter(1.0, 0.0))
_SIGN32 = np.int32(-0x80000000)
F_INF = np.float32(np.inf)
_FLT_MAX_BITS = np.int32(0x7F7FFFFF)
_NAN32_BITS = np.int32(0x7FC00000)


# --------------------------------------------------------------------------- shared pieces

def like(x, v):  # (no annotations: numba matches an overload by its signature)
    """``v`` as a value of ``x``'s float type (float32 or float64): lets one definition serve
    spec's float32 and exact's float64 (compiled code only)."""
    raise NotImplementedError("vpasm.sim.backends.scalar.like is for compiled code")


@overload(like, inline="always")
def _like(x, v):
    if isinstance(x, types.Float) and x.bitwidth == 32:
        return lambda x, v: np.float32(v)
    return lambda x, v: np.float64(v)


@jit
def canon(x: Any) -> Any:
    """x, or the canonical +NaN of its type (0x7FC00000, 0x7FF8000000000000) if x is NaN."""
    _inline()
    return x if x == x else like(x, np.nan)



@jit
def ftz32(x: np.float32) -> np.float32:
    """numerics._ftz32: a denormal becomes a zero of its sign."""
    _inline()
    b = f32_bits(x)
    mag = b & np.int32(0x7FFFFFFF)
    return f32_from_bits(b & np.int32(-0x80000000)) if ((mag != 0) & (mag < 0x800000)) else x


@jit
def gather(column: np.ndarray, a0: np.int32, offset: np.int32) -> Any:
    """simd._gather: relative reads outside 0..95 read 0 (§2.14.1.9)."""
    _inline()
    addr = a0 + offset
    inside = (addr >= 0) & (addr < column.shape[0])
    v = column[addr if inside else 0]
    return v if inside else like(v, 0.0)



@jit
def arl(f: float) -> np.int32:
    """numerics._arl_from_floor: floor(t) clamped to [-256, 256], NaN -> 256."""
    _inline()
    if f != f:
        return np.int32(ARL_MAX)
    if f < ARL_MIN:
        return np.int32(ARL_MIN)
    if f > ARL_MAX:
        return np.int32(ARL_MAX)
    return np.int32(f)


def order(x):
    """numerics._order_key: -NaN < -Inf < ... < -0 < +0 < ... < +Inf < +NaN as integers
    (compiled code only)."""
    raise NotImplementedError("vpasm.sim.backends.scalar.order is for compiled code")


@overload(order)  # (LLVM inlines it; numba-IR inlining of its selects warns)
def _order(x):
    if isinstance(x, types.Float) and x.bitwidth == 32:
        def key32(x):
            i = f32_bits(x)
            mag = i & np.int32(0x7FFFFFFF)
            mag = mag if mag < np.int32(0x7F800001) else np.int32(0x7F800001)
            return mag ^ (i >> np.int32(31))
        return key32

    def key64(x):
        i = f64_bits(x)
        mag = i & _ABS64
        mag = mag if mag < np.int64(0x7FF0000000000001) else np.int64(0x7FF0000000000001)
        return mag ^ (i >> np.int64(63))
    return key64


@jit
def _rz_finish(s: np.float64) -> np.int32:
    """numerics._rz_finish of an exact float64 value, as float32 bits: truncated to a 24-bit
    significand; +-FLT_MAX on overflow, a zero of its sign below the normal range, +NaN for
    NaN. (Selects, not branches: the kernels' loops vectorise.)"""
    _inline()
    u = f64_bits(s) & _TRUNC29
    mag = u & _ABS64
    rb = f32_bits(np.float32(f64_from_bits(u)))
    sign = rb & _SIGN32
    rb = sign if mag < _F64_FLT_MIN_BITS else rb
    rb = (sign | _FLT_MAX_BITS) if ((mag >= _F64_2P128_BITS) & (mag < _F64_INF_BITS)) else rb
    return _NAN32_BITS if s != s else rb


@jit
def int_power(y: Any, k: int) -> Any:
    """numerics._int_power in y's type: binary exponentiation (numerics.int_power_steps)."""
    _inline()
    e = abs(k)
    if e == 0:
        return like(y, 1.0)
    result = like(y, 0.0)
    have = False
    base = y
    while e:
        if e & 1:
            result = result * base if have else base
            have = True
        e >>= 1
        if e:
            base = base * base
    return like(y, 1.0) / result if k < 0 else result


@jit
def recip(r: Any) -> Any:
    _inline()
    return like(r, 1.0) / r



@jit
def _small_integer(w: float) -> bool:
    _inline()
    return (abs(w) <= INT_POWER_MAX) & (w == math.floor(w))


@jit
def log_parts(a: Any, qz: Any) -> Any:
    """numerics._log_parts for one |t| (float32 or float64): (Exponent, Mantissa in [1, 2),
    qz), with LOG's special values."""
    _inline()
    if a != a:
        return a, a, qz
    if a == 0:
        return like(a, -np.inf), like(a, 1.0), like(a, -np.inf)
    if a == np.inf:
        return like(a, np.inf), like(a, 1.0), like(a, np.inf)
    m, e = math.frexp(np.float64(a))
    return like(a, e - 1), like(a, m * 2.0), qz


@jit
def rtl_min(a: Any, b: Any) -> Any:
    """MIN per the RTL (``a < b ? a : b``); any NaN operand gives +NaN (spec, exact)."""
    _inline()
    return like(a, np.nan) if ((a != a) | (b != b)) else (a if a < b else b)


@jit
def rtl_max(a: Any, b: Any) -> Any:
    _inline()
    return like(a, np.nan) if ((a != a) | (b != b)) else (a if a >= b else b)


@jit
def rtl_slt(a: Any, b: Any) -> Any:
    """SLT in the §2.14.1.11 total order (spec, exact)."""
    _inline()
    return like(a, 1.0) if order(a) < order(b) else like(a, 0.0)


@jit
def rtl_sge(a: Any, b: Any) -> Any:
    _inline()
    return like(a, 1.0) if order(a) >= order(b) else like(a, 0.0)


@jit
def rtl_abs(a: Any) -> Any:
    """ABS per the RTL ``t >= 0 ? t : -t`` (so ABS(-0) = -0); NaN gives +NaN."""
    _inline()
    return canon(a if a >= 0 else -a)


@jit
def rcc_clamp(u: Any) -> Any:
    """numerics._rcc_clamp: the magnitude into [2^-64, 2^64], the sign kept (a NaN passes both
    comparisons)."""
    _inline()
    m = abs(u)
    lo, hi = like(u, RCC_LO), like(u, RCC_HI)
    m = lo if m < lo else (hi if m > hi else m)
    return like(u, math.copysign(m, u))


@jit
def lit_clamp(w: Any) -> Any:
    """LIT's power clamped to +-(128 - 1/256) (a NaN passes)."""
    _inline()
    c = like(w, LIT_POWER_MAX)
    return -c if w < -c else (c if w > c else w)


@jit
def lit_y(x: Any) -> Any:
    """LIT's destination.y: t.x with negative values (not -0) replaced by +0."""
    _inline()
    return like(x, 0.0) if x < 0 else x


@jit
def lit_base(y: Any) -> Any:
    """numerics.lit_clamp's base: y < 0 (not -0) -> +0, then |y|."""
    _inline()
    return abs(like(y, 0.0) if y < 0 else y)


# --------------------------------------------------------------------------- the CPU's mode
# x86-64's MXCSR through LLVM's own intrinsics (only compiled where a kernel uses them, which
# `hardware_mode` allows on x86-64 alone). The kernels switch it between loops, never inside
# one: a loop is all in one mode.

def _mxcsr_call(builder: Any, name: str, slot: Any) -> None:
    from llvmlite import ir

    i8p = ir.PointerType(ir.IntType(8))
    fn = builder.module.declare_intrinsic(name, fnty=ir.FunctionType(ir.VoidType(), [i8p]))
    builder.call(fn, [builder.bitcast(slot, i8p)])


@intrinsic
def get_mxcsr(typingctx: Any) -> Any:
    """The calling thread's MXCSR (x86-64)."""
    def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
        from llvmlite import ir

        # The slot in the function's entry block: an alloca where the call stands (inside the
        # kernel's block loop) would take new stack at every block.
        slot = cgutils.alloca_once(builder, ir.IntType(32))
        _mxcsr_call(builder, "llvm.x86.sse.stmxcsr", slot)
        return builder.load(slot)

    return types.uint32(), codegen


@intrinsic
def set_mxcsr(typingctx: Any, value: Any) -> Any:
    """Set the calling thread's MXCSR (x86-64)."""
    if not isinstance(value, types.Integer):
        return None

    def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
        from llvmlite import ir

        i32 = ir.IntType(32)
        v = args[0]
        v = builder.trunc(v, i32) if v.type.width > 32 else v
        slot = cgutils.alloca_once(builder, i32)
        builder.store(v, slot)
        _mxcsr_call(builder, "llvm.x86.sse.ldmxcsr", slot)
        return context.get_dummy_value()

    return types.none(value), codegen


_RC_MASK, _RC_TOWARD_ZERO, _FTZ, _DAZ = 0x6000, 0x6000, 0x8000, 0x0040


@jit
def toward_zero(mxcsr: np.uint32) -> np.uint32:
    """``mxcsr`` with round toward zero, flush to zero and denormals are zero (fpenv's mode)."""
    _inline()
    return np.uint32((mxcsr & np.uint32(~_RC_MASK & 0xFFFF)) | np.uint32(
        _RC_TOWARD_ZERO | _FTZ | _DAZ))


@jit
def _probe(a: np.ndarray, b: np.ndarray, out: np.ndarray) -> None:
    default = get_mxcsr()
    set_mxcsr(toward_zero(default))
    for i in range(a.shape[0]):
        out[i] = spec_hw_add(a[i], b[i])
        out[i + a.shape[0]] = spec_hw_mul(a[i], b[i])
    set_mxcsr(default)
    for i in range(a.shape[0]):
        out[i + 2 * a.shape[0]] = a[i] + b[i]


@cache
def hardware_mode() -> bool:
    """Whether this CPU's round-toward-zero mode is there and gives the spec's answers in a
    compiled loop: the NV2A's -2.33 + -100 = -102.329994, a denormal product flushed, an
    overflow truncated to FLT_MAX, and round to nearest again afterwards."""
    if platform.machine().lower() not in ("x86_64", "amd64"):
        return False
    a = np.array([-2.33, math.ldexp(1.0, -100), 3e38], dtype=np.float32)
    b = np.array([-100.0, math.ldexp(1.0, -40), 10.0], dtype=np.float32)
    out = np.zeros(9, dtype=np.float32)
    try:
        _probe(a, b, out)
    except Exception:  # no such intrinsic on this LLVM target: emulate
        return False
    bits = out.view(np.uint32)
    return bool(bits[0] == 0xC2CCA8F5 and out[4] == 0 and out[5] == FLT_MAX
                and bits[6] == 0xC2CCA8F6)


@jit
def spec_hw_add(a: np.float32, b: np.float32) -> np.float32:
    """ADD while the CPU rounds toward zero and flushes denormals (§2.14.1.11 in hardware);
    only the NaN is made canonical."""
    _inline()
    return canon(a + b)


@jit
def spec_hw_sub(a: np.float32, b: np.float32) -> np.float32:
    _inline()
    return canon(a - b)  # IEEE a - b is a + (-b), zero signs included


@jit
def spec_hw_mul(a: np.float32, b: np.float32) -> np.float32:
    """MUL in the hardware mode; 0 * x = +0 for every x (§2.14.1.11)."""
    _inline()
    return F0 if ((a == 0) | (b == 0)) else canon(a * b)


# --------------------------------------------------------------------------- fast

@jit
def fast_neg(a: np.float32) -> np.float32:
    _inline()
    return -a


@jit
def fast_add(a: np.float32, b: np.float32) -> np.float32:
    _inline()
    return a + b


@jit
def fast_sub(a: np.float32, b: np.float32) -> np.float32:
    _inline()
    return a - b


@jit
def fast_mul(a: np.float32, b: np.float32) -> np.float32:
    _inline()
    return a * b


@jit
def fast_min(a: np.float32, b: np.float32) -> np.float32:
    # np.minimum: a NaN operand gives NaN; between equal values (-0, +0) the second operand.
    _inline()
    return a if ((a < b) | (a != a)) else b


@jit
def fast_max(a: np.float32, b: np.float32) -> np.float32:
    _inline()
    return a if ((a > b) | (a != a)) else b


@jit
def fast_slt(a: np.float32, b: np.float32) -> np.float32:
    _inline()
    return F1 if a < b else F0


@jit
def fast_sge(a: np.float32, b: np.float32) -> np.float32:
    _inline()
    return F1 if a >= b else F0


@jit
def fast_abs(a: np.float32) -> np.float32:
    _inline()
    return abs(a)


@jit
def fast_rcp(a: np.float32) -> np.float32:
    _inline()
    return F1 / a


@jit
def fast_rsq(a: np.float32) -> np.float32:
    _inline()
    return F1 / np.sqrt(abs(a))


@jit
def fast_rcc(a: np.float32) -> np.float32:
    _inline()
    return rcc_clamp(F1 / a)


@jit
def fast_arl(a: np.float32) -> np.int32:
    _inline()
    return arl(np.floor(a))


@jit
def fast_exp(t: np.float32) -> tuple[np.float32, np.float32, np.float32]:
    """numerics._Fast.exp: 2^floor(t) from its bits (gradual underflow below -126)."""
    _inline()
    fl = np.floor(t)
    if fl != fl:
        return t, t, t
    if fl > 127:
        return F_INF, F0, F_INF
    if fl < -149:
        return F0, F0, F0
    k = np.int32(fl)
    qx = f32_from_bits((k + np.int32(127)) << np.int32(23)) if k >= -126 else \
        f32_from_bits(np.int32(1) << (k + np.int32(149)))
    qy = t - fl
    return qx, qy, qx * fmath.exp2_32(qy)


@jit
def fast_log(t: np.float32) -> tuple[np.float32, np.float32, np.float32]:
    _inline()
    a = abs(t)
    return log_parts(a, fmath.log2_32(a))


fast_lit_y, fast_lit_base = lit_y, lit_base


@jit
def fast_lit_general(y: np.float32, w: np.float32) -> np.float32:
    """LIT's power of a clamped base and a power that is no small integer: vpasm's own
    float32 pow (`fmath.pow_32`: 2^(w log2 y), short series in float64; a kernel with a
    constant non-integer power calls this directly, no loop, so its vertex loop vectorises)."""
    _inline()
    return fmath.pow_32(y, lit_clamp(w))


@jit
def fast_lit_power(y: np.float32, w: np.float32) -> np.float32:
    """LIT's power of a clamped base: multiplied out for small integers, else
    `fast_lit_general`."""
    _inline()
    wc = lit_clamp(w)
    return int_power(y, int(wc)) if _small_integer(wc) else fast_lit_general(y, w)


@jit
def fast_lit(x: np.float32, y: np.float32, w: np.float32) -> tuple[np.float32, np.float32]:
    _inline()
    ly = lit_y(x)
    return ly, (fast_lit_power(lit_base(y), w) if ly > F0 else F0)


# --------------------------------------------------------------------------- spec

@jit
def spec_condition(a: np.float32) -> np.float32:
    _inline()
    return ftz32(a)


spec_neg = fast_neg


@jit
def spec_add(a: np.float32, b: np.float32) -> np.float32:
    """numerics._rz_add: the float32 sum rounded toward zero (operands free of denormals).

    The float64 sum d of two float32 values is exact unless their exponents lie more than 29
    apart; then the smaller one is less than 2^-29 of the larger, the exact sum lies within one
    float32 ulp of the larger, and d truncates to the right float32 -- except where d rounded
    to the larger operand itself while the smaller one, of the other sign, pulled the exact
    sum below it: then the answer is one step toward zero from it. (The same bits as
    numerics' TwoSum form, in fewer vector instructions; this is the software kernels' hot
    operation.)"""
    _inline()
    fa, fb = np.float64(a), np.float64(b)
    d = fa + fb
    rb = _rz_finish(d)
    opposite = (f32_bits(a) ^ f32_bits(b)) < 0
    absorbed = ((d == fa) & (b != 0) & (abs(a) != F_INF)) | (
        (d == fb) & (a != 0) & (abs(b) != F_INF))
    return f32_from_bits(np.int32(rb - np.int32(1)) if (opposite & absorbed) else rb)


@jit
def spec_sub(a: np.float32, b: np.float32) -> np.float32:
    _inline()
    return spec_add(a, -b)


@jit
def spec_mul(a: np.float32, b: np.float32) -> np.float32:
    """numerics._rz_mul: the exact float64 product truncated onto float32; 0 * x = +0."""
    _inline()
    rb = _rz_finish(np.float64(a) * np.float64(b))
    return F0 if ((a == 0) | (b == 0)) else f32_from_bits(rb)  # §2.14.1.11, also Inf and NaN


spec_min, spec_max, spec_slt, spec_sge, spec_abs = rtl_min, rtl_max, rtl_slt, rtl_sge, rtl_abs
spec_canon = canon


@jit
def spec_round(r: np.float64) -> np.float32:
    """numerics._rn32: float64 to the nearest float32, flushed, NaN -> +NaN."""
    _inline()
    return canon(ftz32(np.float32(r)))


@jit
def spec_rcp(a: np.float32) -> np.float32:
    _inline()
    return spec_round(1.0 / np.float64(a))  # §2.14.1.10.6: RCP(1.0) = 1.0 exactly


@jit
def spec_rsq(a: np.float32) -> np.float32:
    _inline()
    return spec_round(1.0 / math.sqrt(abs(np.float64(a))))


@jit
def spec_rcc(a: np.float32) -> np.float32:
    _inline()
    return canon(rcc_clamp(spec_rcp(a)))


spec_arl = fast_arl


@jit
def spec_exp(t: np.float32) -> tuple[np.float32, np.float32, np.float32]:
    """numerics._Spec.exp: q.x from the bits of 2^floor(t), q.y = t - floor(t) toward zero,
    q.z = q.x * APPX(q.y), APPX the nearest float32 of vpasm's float64 exp2."""
    _inline()
    if t != t:
        return NAN32, NAN32, NAN32
    fl = np.floor(t)
    if fl < -126:
        return F0, F0, F0
    if fl > 127:
        return F_INF, F0, F_INF
    qx = f32_from_bits((np.int32(fl) + np.int32(127)) << np.int32(23))
    qy = spec_add(t, -fl)
    return qx, qy, qx * np.float32(fmath.exp2_64(np.float64(qy)))


@jit
def spec_log(t: np.float32) -> tuple[np.float32, np.float32, np.float32]:
    _inline()
    a = abs(t)
    if a != a:
        return NAN32, NAN32, NAN32
    return log_parts(a, np.float32(fmath.log2_64(np.float64(a))))


@jit
def spec_lit_y(x: np.float32) -> np.float32:
    _inline()
    return canon(lit_y(x))


@jit
def spec_lit_base(y: np.float32) -> np.float64:
    _inline()
    return np.float64(lit_base(y))


@jit
def spec_lit_general(y: np.float64, w: np.float32) -> np.float32:
    """LIT's power that is no small integer: vpasm's own float64 exp2(w * log2 y) with
    0 * x = +0, rounded to the nearest float32."""
    _inline()
    return spec_round(fmath.pow_64_zero_rule(y, np.float64(lit_clamp(w))))


@jit
def spec_lit_power(y: np.float64, w: np.float32) -> np.float32:
    """LIT's power in float64: multiplied out for small integers (rounded to the nearest
    float32), else `spec_lit_general`."""
    _inline()
    wc = lit_clamp(w)
    return spec_round(int_power(y, int(wc))) if _small_integer(wc) else spec_lit_general(y, w)


@jit
def spec_lit(x: np.float32, y: np.float32, w: np.float32) -> tuple[np.float32, np.float32]:
    _inline()
    ly = spec_lit_y(x)
    return ly, (spec_lit_power(spec_lit_base(y), w) if ly > F0 else F0)


# --------------------------------------------------------------------------- exact

exact_neg = fast_neg


@jit
def exact_add(a: np.float64, b: np.float64) -> np.float64:
    _inline()
    return canon(a + b)


@jit
def exact_sub(a: np.float64, b: np.float64) -> np.float64:
    _inline()
    return canon(a + (-b))


@jit
def exact_mul(a: np.float64, b: np.float64) -> np.float64:
    _inline()
    return D0 if ((a == 0) | (b == 0)) else canon(a * b)  # §2.14.1.11: 0 * x = +0


exact_min, exact_max, exact_slt, exact_sge, exact_abs = rtl_min, rtl_max, rtl_slt, rtl_sge, \
    rtl_abs


@jit
def exact_rcp(a: np.float64) -> np.float64:
    _inline()
    return canon(1.0 / a)


@jit
def exact_rsq(a: np.float64) -> np.float64:
    _inline()
    return canon(1.0 / math.sqrt(abs(a)))


@jit
def exact_rcc(a: np.float64) -> np.float64:
    _inline()
    return canon(rcc_clamp(exact_rcp(a)))


exact_arl = fast_arl


@jit
def exact_exp(t: np.float64) -> tuple[np.float64, np.float64, np.float64]:
    """numerics._Exact.exp: float64's own range decides underflow (0) and overflow (+Inf)."""
    _inline()
    if t != t:
        return NAN64, NAN64, NAN64
    fl = np.floor(t)
    if fl > 1023:
        return np.inf, D0, np.inf
    if fl < -1074:
        return D0, D0, D0
    qx = fmath.exp2_64(fl)  # an integer power of two: exact, subnormal ones included
    d = t - fl
    qy = d if d < _EXACT_FRAC_MAX else _EXACT_FRAC_MAX
    return qx, qy, qx * fmath.exp2_64(qy)


@jit
def exact_log(t: np.float64) -> tuple[np.float64, np.float64, np.float64]:
    _inline()
    a = abs(t)
    if a != a:
        return NAN64, NAN64, NAN64
    return log_parts(a, fmath.log2_64(a))


exact_lit_y, exact_lit_base = spec_lit_y, lit_base


@jit
def exact_lit_general(y: np.float64, w: np.float64) -> np.float64:
    _inline()
    return canon(fmath.pow_64_zero_rule(y, lit_clamp(w)))


@jit
def exact_lit_power(y: np.float64, w: np.float64) -> np.float64:
    _inline()
    wc = lit_clamp(w)
    return canon(int_power(y, int(wc))) if _small_integer(wc) else exact_lit_general(y, w)


@jit
def exact_lit(x: np.float64, y: np.float64, w: np.float64) -> tuple[np.float64, np.float64]:
    _inline()
    ly = spec_lit_y(x)
    return ly, (exact_lit_power(lit_base(y), w) if ly > D0 else D0)
