"""The pieces the policies' scalar arithmetic shares, and the constants every tier reads.

Each policy module (`spec`, `fast`, `exact`, ...) states its operations as numba functions of
one value at a time, built from these. Everything here is compiled for LLVM's always-inliner
(a kernel's loop vectorises only where no call is left in it) and runs in the CPU's default
mode (round to nearest, no flush): a policy that rounds otherwise emulates it exactly, so its
bits do not depend on a rounding mode, on x86 or ARM alike.

The constants (LIT's clamp, the integer-power limit, ARL's range, RCC's bounds, the canonical
NaN) are defined once, in `constants`.
"""

from __future__ import annotations

import math
from typing import Any

import numba
import numpy as np
from numba.core import types
from numba.extending import overload

from .. import fmath
from .constants import (
    ABS64,
    ARL_MAX,
    ARL_MIN,
    F64_2P128_BITS,
    F64_FLT_MIN_BITS,
    F64_FRAC,
    F64_INF_BITS,
    FLT_MAX_BITS,
    INT_POWER_BITS,
    INT_POWER_MAX,
    LIT_POWER_MAX,
    NAN32_BITS,
    RCC_MAX,
    RCC_MIN,
    SIGN32,
    TRUNC29,
)

# Not cached by numba itself: its disk cache checks only the file a function is defined in, so a
# change in this module would leave a cached policy function of another module stale. What is
# cached is what calls them: the array loops and the kernels, in files whose names carry the
# hash of every source they can inline (`vpasm.sim.jitcache`).
jit = numba.njit(cache=False, nogil=True, error_model="numpy", fastmath=False)
always_inline = fmath.always_inline

# ------------------------------------------------------------------------------- bit casts

@jit
def f32_bits(x: np.float32) -> np.int32:
    always_inline()
    return fmath.f32_bits(x)


@jit
def f32_from_bits(i: int) -> np.float32:
    always_inline()
    return fmath.f32_from_bits(np.int32(i))


@jit
def f64_bits(x: np.float64) -> np.int64:
    always_inline()
    return fmath.f64_bits(x)


@jit
def f64_from_bits(i: int) -> np.float64:
    always_inline()
    return fmath.f64_from_bits(np.int64(i))


def like(x, v):  # (no annotations: numba matches an overload by its signature)
    """``v`` as a value of ``x``'s float type (float32 or float64): lets one definition serve
    float32 and float64 policies (compiled code only)."""
    raise NotImplementedError("vpasm.sim.policies.common.like is for compiled code")


@overload(like, inline="always")
def _like(x, v):
    if isinstance(x, types.Float) and x.bitwidth == 32:
        return lambda x, v: np.float32(v)
    return lambda x, v: np.float64(v)


def order(x):
    """-NaN < -Inf < ... < -0 < +0 < ... < +Inf < +NaN as integers, every NaN of one sign equal
    (§2.14.1.11's order for SLT/SGE; compiled code only)."""
    raise NotImplementedError("vpasm.sim.policies.common.order is for compiled code")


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
        mag = i & ABS64
        mag = mag if mag < np.int64(0x7FF0000000000001) else np.int64(0x7FF0000000000001)
        return mag ^ (i >> np.int64(63))
    return key64


def exact_as(x, like_value):  # (no annotations: numba matches an overload by its signature)
    """``x`` (float32 or float64) as ``like_value``'s float type with every NaN's sign and
    payload kept, a signalling NaN's too (the CPU's conversion sets its quiet bit): the fused
    kernels' attribute loads, as `vpasm.sim.backends.exact_cast` is the other tiers'. A
    float64 NaN whose payload does not fit float32 keeps its top bits and is made quiet.
    Other values convert as a cast does (round to nearest). Compiled code only."""
    raise NotImplementedError("vpasm.sim.policies.common.exact_as is for compiled code")


@overload(exact_as)  # (LLVM inlines it; numba-IR inlining of its selects warns)
def _exact_as(x, like_value):
    to32 = isinstance(like_value, types.Float) and like_value.bitwidth == 32
    from32 = isinstance(x, types.Float) and x.bitwidth == 32
    if to32 == from32:
        return lambda x, like_value: x
    if from32:
        def widen(x, like_value):
            u = np.uint64(np.uint32(f32_bits(x)))
            nan = ((u >> np.uint64(31)) << np.uint64(63)) | np.uint64(0x7FF0000000000000) | (
                (u & np.uint64(0x7FFFFF)) << np.uint64(29))
            return f64_from_bits(np.int64(nan)) if x != x else np.float64(x)
        return widen

    def narrow(x, like_value):
        u = np.uint64(f64_bits(x))
        low = u & np.uint64((1 << 29) - 1)
        payload = ((u >> np.uint64(29)) & np.uint64(0x7FFFFF)) | (
            np.uint64(0x400000) if low != np.uint64(0) else np.uint64(0))
        nan = ((u >> np.uint64(63)) << np.uint64(31)) | np.uint64(0x7F800000) | payload
        return f32_from_bits(np.int32(np.uint32(nan))) if x != x else np.float32(x)
    return narrow


@jit
def exact_as_into(a: np.ndarray, out: np.ndarray) -> None:
    """`exact_as` over the elements of ``a`` into ``out`` (of the other float type): what
    `vpasm.sim.backends.exact_cast` patches a cast's NaNs with."""
    for i in range(a.shape[0]):
        out[i] = exact_as(a[i], out[i])  # (``out[i]`` for its type only)


# ------------------------------------------------------------------------------- shared pieces

@jit
def identity(x: Any) -> Any:
    always_inline()
    return x


@jit
def negate(x: Any) -> Any:
    """Source negation: flips the sign bit (of zeros and NaNs too)."""
    always_inline()
    return -x


@jit
def canon(x: Any) -> Any:
    """x, or the canonical +NaN of its type (0x7FC00000, 0x7FF8000000000000) if x is NaN."""
    always_inline()
    return x if x == x else like(x, np.nan)


@jit
def ftz32(x: np.float32) -> np.float32:
    """A denormal becomes a zero of its sign (§2.14.1.11 has no denormals)."""
    always_inline()
    b = f32_bits(x)
    mag = b & np.int32(0x7FFFFFFF)
    return f32_from_bits(b & SIGN32) if ((mag != 0) & (mag < 0x800000)) else x


@jit
def rz_finish(s: np.float64) -> np.int32:
    """An exact float64 value as float32 bits truncated toward zero to a 24-bit significand:
    +-FLT_MAX on overflow (truncation never reaches Inf), a zero of its sign below the normal
    range, +NaN for NaN. (Selects, not branches: the kernels' loops vectorise.)"""
    always_inline()
    u = f64_bits(s) & TRUNC29
    mag = u & ABS64
    rb = f32_bits(np.float32(f64_from_bits(u)))
    sign = rb & SIGN32
    rb = sign if mag < F64_FLT_MIN_BITS else rb
    rb = (sign | FLT_MAX_BITS) if ((mag >= F64_2P128_BITS) & (mag < F64_INF_BITS)) else rb
    return NAN32_BITS if s != s else rb


@jit
def arl(t: Any) -> np.int32:
    """ARL (§2.14.1.10.1): floor(t) clamped to [-256, 256], NaN -> 256. With relative offsets in
    -64..63 and parameters 0..95, any A0.x outside -64..160 addresses out of range whatever the
    offset, so the clamp changes no in-range read. ARL and EXP share this floor (§2.14.1.11)."""
    always_inline()
    f = np.floor(t)
    if f != f:
        return np.int32(ARL_MAX)
    if f < ARL_MIN:
        return np.int32(ARL_MIN)
    if f > ARL_MAX:
        return np.int32(ARL_MAX)
    return np.int32(f)


@jit
def int_power(y: Any, k: int) -> Any:
    """y^k for an integer |k| <= INT_POWER_MAX by binary exponentiation in y's type
    (`int_power_steps`'s sequence of rounded multiplies and, for k < 0, a division). Written
    as a fixed number of rounds whose multiplies are kept or not by selects, so that a loop
    over vertices with k the same for all of them vectorises (a loop of variable length
    inside kept LLVM from it: 5x slower on float32); a product a round computes and does not
    keep changes no bit of the result."""
    always_inline()
    e = abs(k)
    result = like(y, 1.0)
    have = False
    base = y
    for _ in range(INT_POWER_BITS):
        bit = (e & 1) != 0
        result = (result * base if have else base) if bit else result
        have = have | bit
        e >>= 1
        base = base * base if e else base
    return like(y, 1.0) / result if k < 0 else result


@jit
def recip(r: Any) -> Any:
    always_inline()
    return like(r, 1.0) / r


@jit
def small_integer(w: Any) -> bool:
    always_inline()
    return (abs(w) <= INT_POWER_MAX) & (w == math.floor(w))


_F64_ONE_BITS = 1023 << 52  # 1.0's exponent bits: a fraction made a number in [1, 2)


@jit
def log_parts(a: Any, qz: Any) -> Any:
    """LOG's (Exponent, Mantissa in [1, 2), qz) of |t| = ``a`` (float32 or float64), with
    §2.14.1.10.16's special values: LOG(0) = (-Inf, 1, -Inf), LOG(Inf) = (+Inf, 1, +Inf); a
    NaN gives (a, a, qz).

    The split is made on the bits of float64(a) (``math.frexp``'s, as the exponent minus one
    and the fraction doubled; a float64 denormal, exact's, first scaled by 2^64, exactly),
    every special value a select on the bits (float tests of a against 0 and Inf LLVM may
    make an llvm.is.fpclass call of, `vpasm.sim.fmath`): a loop of LOG vectorises (libm's
    frexp, a call, kept it scalar)."""
    always_inline()
    d = np.float64(a)
    b = f64_bits(d) & ABS64
    field = b >> 52
    sub = field == 0  # +0 and float64 denormals: scaled by 2^64 first (exact)
    # 1.0 in place of an Inf or a NaN (the answer is a special one then): no lane computes on
    # them, and the scaling overflows in none.
    scaled = (d if sub else 1.0) * 18446744073709551616.0
    bs = f64_bits(scaled if sub else (1.0 if field == 2047 else d))
    e = (bs >> 52) - (1023 + 64 if sub else 1023)
    m = f64_from_bits((bs & F64_FRAC) | _F64_ONE_BITS)
    inf = like(a, np.inf)
    zero, top, nan = b == 0, b == F64_INF_BITS, b > F64_INF_BITS
    x = -inf if zero else (inf if top else like(a, e))
    z = -inf if zero else (inf if top else qz)
    y = like(a, 1.0) if (zero | top) else like(a, m)
    return (a if nan else x), (a if nan else y), (qz if nan else z)


@jit
def rtl_min(a: Any, b: Any) -> Any:
    """MIN per the RTL (``a < b ? a : b``); any NaN operand gives +NaN (spec, exact)."""
    always_inline()
    return like(a, np.nan) if ((a != a) | (b != b)) else (a if a < b else b)


@jit
def rtl_max(a: Any, b: Any) -> Any:
    """MAX per the RTL (``a >= b ? a : b``); any NaN operand gives +NaN."""
    always_inline()
    return like(a, np.nan) if ((a != a) | (b != b)) else (a if a >= b else b)


@jit
def rtl_slt(a: Any, b: Any) -> Any:
    """SLT in the §2.14.1.11 total order (-0 < +0, -NaN < -Inf, +Inf < +NaN)."""
    always_inline()
    return like(a, 1.0) if order(a) < order(b) else like(a, 0.0)


@jit
def rtl_sge(a: Any, b: Any) -> Any:
    always_inline()
    return like(a, 1.0) if order(a) >= order(b) else like(a, 0.0)


@jit
def rtl_abs(a: Any) -> Any:
    """ABS per the RTL ``t >= 0 ? t : -t`` (so ABS(-0) = -0); NaN gives +NaN."""
    always_inline()
    return canon(a if a >= 0 else -a)


@jit
def rcc_clamp(u: Any) -> Any:
    """NV_vertex_program1_1 §2.14.1.10.19: the magnitude into [2^-64, 2^64], the sign kept (of
    zeros too; a NaN passes both comparisons)."""
    always_inline()
    m = abs(u)
    lo, hi = like(u, RCC_MIN), like(u, RCC_MAX)
    m = lo if m < lo else (hi if m > hi else m)
    return like(u, math.copysign(m, u))


@jit
def lit_clamp(w: Any) -> Any:
    """LIT's power clamped to +-(128 - 1/256) (a NaN passes)."""
    always_inline()
    c = like(w, LIT_POWER_MAX)
    return -c if w < -c else (c if w > c else w)


@jit
def lit_y(x: Any) -> Any:
    """LIT's destination.y: t.x with negative values (not -0) replaced by +0."""
    always_inline()
    return like(x, 0.0) if x < 0 else x


@jit
def lit_base(y: Any) -> Any:
    """LIT's base: y < 0 (not -0) -> +0, then |y| (LOG works on the absolute value)."""
    always_inline()
    return abs(like(y, 0.0) if y < 0 else y)


@jit
def lit_int_power(x: Any, y: Any, k: int, lit_y: Any, lit_base: Any, lit_round: Any) -> Any:
    """LIT's (destination.y, destination.z) for a power that is the integer ``k`` after the
    clamp (|k| <= INT_POWER_MAX), from a policy's parts (`lit_of`): ``lit_y(x)``, and where it
    is positive ``lit_round`` of `int_power` of ``lit_base(y)``, else 0. `lit_of`'s LIT takes
    this branch for such a power; an array loop whose power is one constant calls it alone
    (`vpasm.sim.policies.arrays`), so that its loop vectorises."""
    always_inline()
    ly = lit_y(x)
    zero = like(ly, 0.0)
    return ly, (lit_round(int_power(lit_base(y), k)) if ly > zero else zero)


def lit_of(lit_y: Any, lit_base: Any, lit_general: Any, lit_round: Any) -> Any:
    """LIT (§2.14.1.10.17) from a policy's four parts, the structure every policy whose power
    is the spec's shares: destination.y = ``lit_y(x)``, and where it is positive
    destination.z = the power of ``lit_base(y)``: an integer power of magnitude up to
    INT_POWER_MAX (after the clamp) multiplied out by `int_power` and rounded by
    ``lit_round`` (`lit_int_power`), any other by ``lit_general`` (which clamps it itself);
    0 elsewhere. The same parts let a kernel write a constant power out inline
    (`vpasm.sim.backends.fused`)."""

    @jit
    def lit(x: Any, y: Any, w: Any) -> Any:
        always_inline()
        wc = lit_clamp(w)
        if small_integer(wc):
            return lit_int_power(x, y, int(wc), lit_y, lit_base, lit_round)
        ly = lit_y(x)
        zero = like(ly, 0.0)
        return ly, (lit_general(lit_base(y), w) if ly > zero else zero)

    return lit
