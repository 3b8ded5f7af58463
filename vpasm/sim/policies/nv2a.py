"""The NV2A's own arithmetic, one float32 value at a time: the model behind the ``nv2a`` policy.

Every function here is a numba scalar function (float32 in, float32 out) that reproduces what
the Xbox's vertex engine computes, as measured on the machine
(``../shared/reference/nv2a-hardware/expectations.json`` and the rounding probes of
abaire/nxdk_low_level_nv2a_tests, now in ``spec/conformance/nv2a_*.json``). They are written
for the compiled tier: selects, not branches, integer bit arithmetic, no library call, each
marked for LLVM's always-inliner, so a loop over vertices that calls them vectorises; the
NumPy tiers are derived from the same functions with ``numba.vectorize``.

What the machine does (each rule is pinned by a record; spec/ISA.md, "`spec` (the text) against
`nv2a` (the machine)", cites them):

* **Loading and moving** keep the raw bits: a signalling NaN, a denormal, -0 are held and moved
  as they are (`condition`, `mov`); negation flips the sign bit (`neg`).
* **Arithmetic reads a denormal as a zero of its sign** (DAZ) and flushes a result below
  2^-126 to a zero of its sign; an overflowing finite result truncates to +-FLT_MAX; every NaN
  it makes is 0x7FFFFFFF.
* **MUL**: any zero operand (after DAZ) gives +0, whatever the other one is (Inf, NaN);
  otherwise the exact product truncated toward zero.
* **The adder** (ADD, MAD's addition, the DP3/DPH/DP4 accumulator): every addend is aligned to
  the largest one and cut (toward zero, no guard or sticky bit) to a multiple of 2^-28 of that
  addend's leading bit, a 29-bit window; the cut addends are summed exactly in one step and the
  sum is truncated to float32. An exact zero sum is +0 (-0 + -0 = +0). MAD is not fused: its
  product is truncated to float32 first; DP products are truncated one by one.
* **MIN, MAX, SLT, SGE** order raw bits as sign-magnitude integers (-NaN < -Inf < ... < -0 <
  +0 < denormals < ... < +Inf < +NaN, NaNs by payload) and MIN/MAX return an operand's bits.
* **The ILU**: RCP and RCC truncated (RCC's result clamped to [2^-64, 2^64] in magnitude);
  RSQ's result has one bit less (see `rsq`); EXP and LOG with their special values; LIT with
  its clamps. The machine's EXP/LOG/LIT powers are ~12-bit approximations with no public
  bit-exact model; here they are vpasm's own exp2/log2 (`fmath`), truncated, which stays within
  nv2a_vsh_cpu's tolerances on every record (spec/DEVIATIONS.md names each miss).

Performance: the adder works on int32 significands (each below 2^29 after alignment, the sum of
four below 2^31) and converts once to float64 (exact) for the final truncation, no branch in its
body. numba types every int32 operation as int64, so the integer work is written with the
``_*32`` intrinsics below, which emit i32 instructions: in a kernel's vector body these are 8
lanes per AVX2 register (vpsrlvd, vpcmpgtd), not 4 (vpsrlvq, vpcmpgtq and packs). MUL's product
is float64 (exact), its range checks on the float64's high word in int32 lanes. Measured
(issue 22, AMD EPYC Zen 3, one thread, side by side with the int64 version): the lecture program
without its LIT 63 -> 29 ns per vertex (spec: 11), with it 102 -> 66 (LIT's exp2/log2 are
``fmath``'s, scalar). A LIT whose power is a constant integer (2 to 127 in magnitude) is
multiplied out in a kernel where the product decides the truncated power (`lit_wide`; the pow
runs only for a block that needs it): the lecture program 17-21 -> 28 M vertices/s on one
thread (AMD EPYC), same bits. Tried and dropped, slower in the kernels though fewer
instructions in an isolated loop: the alignment as a float32 multiply by 2^(155 - top) and a
truncating conversion; a product without MUL's NaN and signed-zero selects for the adder's use.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
from numba.core import types
from numba.extending import intrinsic

from .. import fmath
from .common import always_inline as _inline
from .common import jit
from .constants import F64_FRAC, F64_INF_BITS, LIT_WIDE_ULPS, LOW29

# --------------------------------------------------------------------------- bits

_SIGN = np.int32(-0x80000000)
_ABS = np.int32(0x7FFFFFFF)
_EXP_MASK = np.int32(0x7F800000)
_FRAC = np.int32(0x007FFFFF)
_HIDDEN = np.int32(0x00800000)
_PINF = np.int32(0x7F800000)
_NINF = np.int32(-0x00800000)  # 0xFF800000
_NAN = np.int32(0x7FFFFFFF)  # the NaN every NV2A operation makes
_FLT_MAX = np.int32(0x7F7FFFFF)
_ONE = np.int32(0x3F800000)
_TRUNC29 = np.int64(-(1 << 29))  # clears float64's low 29 fraction bits: a 24-bit significand
_TRUNC30 = np.int64(-(1 << 30))  # ... and one more: a 23-bit significand (RSQ)
_HI_FLT_MIN = np.int32(897 << 20)  # the high words of 2^-126, 2^128 and Inf as float64
_HI_2P128 = np.int32(1151 << 20)
_HI_INF = np.int32(2047 << 20)
#: The adder's window: bits kept below the largest addend's leading bit (2^-28 of it).
WINDOW_BITS = 28
_ALIGN_LIMIT = np.int32(31)  # shifting a 29-bit aligned significand by 31 leaves nothing
#: RCC's result magnitude range (measured: RCC(0) = 2^64, RCC(Inf) = 2^-64).
RCC_LO = math.ldexp(1.0, -64)
RCC_HI = math.ldexp(1.0, 64)
_TWO128 = math.ldexp(1.0, 128)  # the first power of two past FLT_MAX
#: LIT's power is clamped to [-128, the float32 below 128]: LIT(2, 128) and LIT(2, +Inf) are
#: finite on the machine (0x7F7FF88A) while LIT(4, 64) = 2^128 is +Inf, so the upper clamp lies
#: just below 128; LIT(0.5, -Inf) is +Inf, so the lower one is -128 itself.
LIT_POWER_MAX = float(np.nextafter(np.float32(128.0), np.float32(0.0)))
LIT_POWER_MIN = -128.0
#: ARL's address register range (a value past it reads out of range, as Inf and NaN do).
ARL_MIN, ARL_MAX = -256, 256


# --------------------------------------------------------------------------- int32 arithmetic
# numba types every operation on int32 values as int64 (it widens to the machine integer), so
# the adder written with Python operators ran in 64-bit lanes: 4 per AVX2 register instead of
# 8, and vpcmpgtq / vpsrlvq / vpmovsxdq throughout the vector body. These intrinsics emit the
# i32 instruction itself. Like LLVM's, a shift by 32 or more is undefined: callers cap it.

def _i32_op(name: str, emit: Callable[[Any, Any, Any], Any]) -> Any:
    def typer(typingctx: Any, a: Any, b: Any) -> Any:
        if not (isinstance(a, types.Integer) and isinstance(b, types.Integer)):
            return None

        def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
            x, y = (context.cast(builder, v, t, types.int32)
                    for v, t in zip(args, signature.args, strict=True))
            return emit(builder, x, y)

        return types.int32(a, b), codegen

    typer.__name__ = name
    return intrinsic(typer)


_add32 = _i32_op("_add32", lambda b, x, y: b.add(x, y))
_sub32 = _i32_op("_sub32", lambda b, x, y: b.sub(x, y))
_and32 = _i32_op("_and32", lambda b, x, y: b.and_(x, y))
_or32 = _i32_op("_or32", lambda b, x, y: b.or_(x, y))
_shl32 = _i32_op("_shl32", lambda b, x, y: b.shl(x, y))
_lshr32 = _i32_op("_lshr32", lambda b, x, y: b.lshr(x, y))
_ashr32 = _i32_op("_ashr32", lambda b, x, y: b.ashr(x, y))


@jit
def _bits(x: np.float32) -> np.int32:
    _inline()
    return fmath.f32_bits(x)


@jit
def _float(b: np.int32) -> np.float32:
    _inline()
    return fmath.f32_from_bits(np.int32(b))


@jit
def _daz_bits(b: np.int32) -> np.int32:
    """A denormal's bits as a zero of its sign; other bits as they are."""
    _inline()
    tiny = (b & _EXP_MASK) == 0
    return (b & _SIGN) if tiny else b


@jit
def _daz(x: np.float32) -> np.float32:
    _inline()
    return _float(_daz_bits(_bits(x)))


@jit
def _is_nan_bits(b: np.int32) -> bool:
    _inline()
    return (b & _ABS) > _PINF


@jit
def _pow2(k: np.int64) -> np.float64:
    """2^k as a float64 (k in [-1022, 1023]), from its bits."""
    _inline()
    return fmath.f64_from_bits(np.int64((k + 1023) << 52))


@jit
def _truncated(v: np.float64) -> np.int32:
    """A float64 value truncated toward zero to a float32's bits: a 24-bit significand; below
    2^-126 a zero of its sign; a finite value past FLT_MAX +-FLT_MAX; +-Inf kept; a NaN some
    NaN (see `_finish`)."""
    _inline()
    u = fmath.f64_bits(v) & _TRUNC29
    rb = _bits(np.float32(fmath.f64_from_bits(u)))  # exact from 2^-126 to FLT_MAX
    # The range checks on the magnitude's high word (2^-126 is 0x38100000), in int32 lanes:
    # on the 64-bit magnitude they took 64-bit compares and packs.
    hi = _and32(u >> 32, _ABS)
    sign = _and32(rb, _SIGN)
    rb = sign if hi < _HI_FLT_MIN else rb
    return _or32(sign, _FLT_MAX) if ((hi >= _HI_2P128) & (hi < _HI_INF)) else rb


@jit
def _finish(v: np.float64) -> np.int32:
    """`_truncated`, with a NaN as 0x7FFFFFFF."""
    _inline()
    return _NAN if v != v else _truncated(v)


# --------------------------------------------------------------------------- data movement

@jit
def condition(x: np.float32) -> np.float32:
    """What loading an attribute or a program parameter does: nothing; the register holds the
    raw bits (a signalling NaN keeps its payload, a denormal its value)."""
    _inline()
    return x


@jit
def mov(x: np.float32) -> np.float32:
    """MOV (and DST's z and w, LIT's pass-through): the raw bits."""
    _inline()
    return x


@jit
def neg(x: np.float32) -> np.float32:
    """A negated source: the sign bit flips, NaNs and zeros included (MOV -c of 0x7FFFFFFF is
    0xFFFFFFFF)."""
    _inline()
    return _float(_bits(x) ^ _SIGN)


@jit
def abs(x: np.float32) -> np.float32:  # noqa: A001 -- the instruction's name
    """ABS (NV_vertex_program1_1), which the NV2A has as MAX(x, -x): in the machine's raw-bit
    order +m is above -m for every m, so the result is x with its sign bit cleared."""
    _inline()
    return _float(_bits(x) & _ABS)


# --------------------------------------------------------------------------- MUL

@jit
def _mul_bits(a: np.float32, b: np.float32) -> np.int32:
    _inline()
    # A zero or a denormal operand (an exponent field of 0: a zero after DAZ) gives +0 by the
    # zero rule, so the product needs no DAZ of its own: for every other operand DAZ is the
    # identity.
    zero = (_and32(_bits(a), _EXP_MASK) == 0) | (_and32(_bits(b), _EXP_MASK) == 0)
    r = _truncated(np.float64(a) * np.float64(b))  # the product is exact: 48 bits
    # A NaN operand's product is a quiet NaN (IEEE 754 6.2), whose quiet bit survives the cut:
    # tested on the float32, a compare in 8 lanes where the float64's takes two and a pack.
    r = _NAN if _float(r) != _float(r) else r
    return np.int32(0) if zero else r


@jit
def mul(a: np.float32, b: np.float32) -> np.float32:
    """MUL: +0 when either operand is a zero or a denormal (even times Inf or NaN); otherwise
    the exact product truncated (overflow to +-FLT_MAX, a product below 2^-126 to a zero of its
    sign, NaN to 0x7FFFFFFF)."""
    _inline()
    return _float(_mul_bits(a, b))


@jit
def dst_y(a: np.float32, b: np.float32) -> np.float32:
    """DST's y (a.y * b.y): the MUL rule (DST(.., 0, ..)(.., +Inf, ..).y = +0)."""
    _inline()
    return _float(_mul_bits(a, b))


# --------------------------------------------------------------------------- the adder

@jit
def _exponent(b: np.int32) -> np.int32:
    """The biased exponent field of float32 bits (255: Inf or NaN; 0: a zero or a denormal)."""
    _inline()
    return _and32(_lshr32(b, 23), 0xFF)


@jit
def _aligned(b: np.int32, e: np.int32, top: np.int32) -> np.int32:
    """One addend's signed significand in units of 2^-28 of the largest addend's leading bit
    (exponent ``top``), cut toward zero: the hidden bit at 2^28 (29 bits), shifted right by the
    exponent distance, which is capped at 31 (nothing of 29 bits is left; a shift past 31 bits
    is undefined). An exponent field of 0 reads as a zero (DAZ), whatever the fraction; the sign
    is applied after the cut, so a negative addend is cut toward zero too."""
    _inline()
    m = _shl32(_or32(_and32(b, _FRAC), _HIDDEN), 5)
    m = m if e != 0 else np.int32(0)
    d = _sub32(top, e)
    m = _lshr32(m, d if d < _ALIGN_LIMIT else _ALIGN_LIMIT)
    return _sub32(0, m) if b < 0 else m


@jit
def _scaled(s: np.int32, top: np.int32) -> np.int32:
    """The adder's exact sum ``s`` (|s| < 2^31) in units of 2^(top - 155), truncated toward zero
    to float32 bits: below 2^-126 a zero of its sign, 0 as +0, past FLT_MAX +-FLT_MAX.

    ``s`` goes to float64 (exact; AVX2 converts int32 lanes in a vector), is cut there to a
    24-bit significand and comes back to float32, exactly: the float32 of the truncated |s|,
    whose exponent field is then moved by top - 155 in the integer lanes (no 2^k multiply, no
    64-bit compares)."""
    _inline()
    u = fmath.f64_bits(np.float64(s)) & _TRUNC29
    fb = _bits(np.float32(fmath.f64_from_bits(u)))
    k = _sub32(top, 155)
    e = _add32(_exponent(fb), k)  # the result's biased exponent (fb = 0: e = k, see below)
    sign = _and32(fb, _SIGN)
    r = _add32(fb, _shl32(k, 23))  # (wraps past the sign only where e is out of range)
    r = sign if ((e < 1) | (s == 0)) else r
    return _or32(sign, _FLT_MAX) if e > 254 else r


@jit
def _special(b: np.int32, e: np.int32) -> np.float32:
    """An addend as it counts where some addend is Inf or NaN: itself if it is one, else +0.
    Summed in IEEE float32 these give what the machine gives (any NaN, or +Inf with -Inf, is a
    NaN; else the infinity); a finite addend, which could overflow the float sum, is left out."""
    _inline()
    return _float(b if e == 255 else np.int32(0))


@jit
def _result(r: np.int32, top: np.int32, specials: np.float32) -> np.float32:
    """The adder's result: ``r`` unless an addend is Inf or NaN (``top`` 255), then the sum of
    the `_special` addends, a NaN as 0x7FFFFFFF."""
    _inline()
    sr = _NAN if specials != specials else _bits(specials)
    return _float(sr if top == 255 else r)


@jit
def _sum4(a: np.float32, b: np.float32, c: np.float32, d: np.float32) -> np.float32:
    """The NV2A adder on up to four addends (pass +0 for an unused one): every addend aligned to
    the largest and cut to its 29-bit window, summed exactly (four addends below 2^29: int32),
    the sum truncated. All in 8 x int32 lanes on AVX2 except the sum's conversion.

    Inf and NaN addends need no work of their own: their exponent field, 255, makes ``top``
    255, and the finite path's result (nonsense, but defined) is replaced by `_result`."""
    _inline()
    ba, bb, bc, bd = _bits(a), _bits(b), _bits(c), _bits(d)
    ea, eb, ec, ed = _exponent(ba), _exponent(bb), _exponent(bc), _exponent(bd)
    top = ea if ea > eb else eb
    top2 = ec if ec > ed else ed
    top = top if top > top2 else top2
    s = _add32(_add32(_aligned(ba, ea, top), _aligned(bb, eb, top)),
               _add32(_aligned(bc, ec, top), _aligned(bd, ed, top)))
    specials = (_special(ba, ea) + _special(bb, eb)) + (_special(bc, ec) + _special(bd, ed))
    return _result(_scaled(s, top), top, specials)


@jit
def _sum2(a: np.float32, b: np.float32) -> np.float32:
    """`_sum4` of two addends, written out for ADD and MAD (half the work)."""
    _inline()
    ba, bb = _bits(a), _bits(b)
    ea, eb = _exponent(ba), _exponent(bb)
    top = ea if ea > eb else eb
    s = _add32(_aligned(ba, ea, top), _aligned(bb, eb, top))
    return _result(_scaled(s, top), top, _special(ba, ea) + _special(bb, eb))


@jit
def add(a: np.float32, b: np.float32) -> np.float32:
    """ADD: the adder on a and b (1 + -(2^-24 + 2^-29) = 0x3F7FFFFF; -0 + -0 = +0)."""
    _inline()
    return _sum2(a, b)


@jit
def sub(a: np.float32, b: np.float32) -> np.float32:
    """SUB (NV_vertex_program1_1): the NV2A has it as ADD with b's sign bit flipped."""
    _inline()
    return _sum2(a, neg(b))


@jit
def mad(a: np.float32, b: np.float32, c: np.float32) -> np.float32:
    """MAD, not fused: the product truncated to float32 by the MUL rule, then the adder
    (FLT_MAX * 2 - FLT_MAX = 0: the product is FLT_MAX before the addition)."""
    _inline()
    return _sum2(mul(a, b), c)


@jit
def dp3(a0: np.float32, a1: np.float32, a2: np.float32,
        b0: np.float32, b1: np.float32, b2: np.float32) -> np.float32:
    """DP3: three products truncated one by one (the MUL rule), summed by the adder in one
    step."""
    _inline()
    return _sum4(mul(a0, b0), mul(a1, b1), mul(a2, b2), np.float32(0.0))


@jit
def dph(a0: np.float32, a1: np.float32, a2: np.float32,
        b0: np.float32, b1: np.float32, b2: np.float32, b3: np.float32) -> np.float32:
    """DPH: a.xyz . b.xyz + b.w, the three products and b.w summed in one step (a.w is not
    read: DPH((1, 1, 1, NaN), (1, 1, 1, 1)) = 4)."""
    _inline()
    return _sum4(mul(a0, b0), mul(a1, b1), mul(a2, b2), b3)


@jit
def dp4(a0: np.float32, a1: np.float32, a2: np.float32, a3: np.float32,
        b0: np.float32, b1: np.float32, b2: np.float32, b3: np.float32) -> np.float32:
    """DP4: four products truncated one by one, summed in one step (2^32 - 2^32 + 2^-32 = 0:
    the small addend falls outside the window)."""
    _inline()
    return _sum4(mul(a0, b0), mul(a1, b1), mul(a2, b2), mul(a3, b3))


# --------------------------------------------------------------------------- comparisons

@jit
def _key(b: np.int32) -> np.int32:
    """Raw bits as a sign-magnitude integer, in two's-complement order (-0 below +0)."""
    _inline()
    return b ^ ((b >> 31) & _ABS)


@jit
def min(a: np.float32, b: np.float32) -> np.float32:  # noqa: A001 -- the instruction's name
    """MIN: the operand lower in the raw-bit order, its bits as they are (MIN(0x7FFFFFFF, 1.5)
    = 1.5, MIN(1.5, 0xFFC00000) = 0xFFC00000, MIN(-0, +0) = -0, a denormal kept)."""
    _inline()
    return a if _key(_bits(a)) < _key(_bits(b)) else b


@jit
def max(a: np.float32, b: np.float32) -> np.float32:  # noqa: A001 -- the instruction's name
    """MAX: the operand higher in the raw-bit order (MAX(1.5, 0x7FA5A5A5) = 0x7FA5A5A5)."""
    _inline()
    return a if _key(_bits(a)) > _key(_bits(b)) else b


@jit
def slt(a: np.float32, b: np.float32) -> np.float32:
    """SLT in the raw-bit order: SLT(-0, +0) = 1, SLT(denormal, 2^-126) = 1."""
    _inline()
    return np.float32(1.0) if _key(_bits(a)) < _key(_bits(b)) else np.float32(0.0)


@jit
def sge(a: np.float32, b: np.float32) -> np.float32:
    """SGE in the raw-bit order: SGE(+0, denormal) = 0, SGE(NaN, NaN) = 1 (the same bits)."""
    _inline()
    return np.float32(1.0) if _key(_bits(a)) >= _key(_bits(b)) else np.float32(0.0)


# --------------------------------------------------------------------------- ARL, floor

@jit
def floor(x: np.float32) -> np.float32:
    """floor of x read with DAZ (a denormal is a zero); NaN gives 0x7FFFFFFF, Inf itself."""
    _inline()
    b = _daz_bits(_bits(x))
    f = np.float32(math.floor(np.float64(_float(b))))
    return _float(_NAN) if _is_nan_bits(b) else f


@jit
def arl(x: np.float32) -> np.int32:
    """ARL: floor(x) (a denormal is a zero: ARL(-denormal) addresses c[0]) clamped to
    [-256, 256]; NaN gives 256. Every clamped value is out of reach of c[0..95] with any
    offset, which is what the machine does with Inf, NaN and +-FLT_MAX (the read gives 0)."""
    _inline()
    f = np.float64(floor(x))
    f = ARL_MAX if f != f else f
    f = ARL_MIN if f < ARL_MIN else (ARL_MAX if f > ARL_MAX else f)
    return np.int32(f)


# --------------------------------------------------------------------------- reciprocals

@jit
def rcp(x: np.float32) -> np.float32:
    """RCP: 1/x truncated (the float64 quotient is never within 2^-48 of a float32 boundary it
    does not sit on, so truncating it truncates the exact quotient); DAZ: RCP(denormal) is Inf
    of its sign; RCP(FLT_MAX) = +0 (the quotient is below 2^-126); NaN gives 0x7FFFFFFF."""
    _inline()
    v = 1.0 / np.float64(_daz(x))
    return _float(_finish(v))


@jit
def rcc(x: np.float32) -> np.float32:
    """RCC: RCP with the magnitude clamped to [2^-64, 2^64], the sign kept (RCC(+-0) =
    +-2^64, RCC(40) = 0x3CCCCCCC)."""
    _inline()
    v = 1.0 / np.float64(_daz(x))
    m = math.fabs(v)
    m = RCC_LO if m < RCC_LO else (RCC_HI if m > RCC_HI else m)
    return _float(_finish(math.copysign(m, v)))


@jit
def rsq(x: np.float32) -> np.float32:
    """RSQ: 1/sqrt(|x|) truncated to a 23-bit significand (the lowest fraction bit cleared):
    RSQ(14) is 0x3E88D676 on the machine, one unit below the truncated 0x3E88D677. A fit to
    the one non-power-of-two record; +0 and -0 (and denormals) give +Inf, Inf gives +0, NaN
    0x7FFFFFFF."""
    _inline()
    a = math.fabs(np.float64(_daz(x)))
    v = 1.0 / math.sqrt(a)
    u = fmath.f64_bits(v) & _TRUNC30
    r = _finish(fmath.f64_from_bits(u))
    return _float(_NAN if v != v else r)


# --------------------------------------------------------------------------- EXP, LOG, LIT

@jit
def _exp_scale(f: np.float64, k: np.float64) -> np.int32:
    """f * 2^k (f in [1, 2)) truncated to float32 bits, overflow to +Inf, below 2^-126 +0."""
    _inline()
    kc = -200.0 if k < -200.0 else (200.0 if k > 200.0 else k)
    kc = 0.0 if kc != kc else kc  # (a NaN input: its result is replaced by the caller)
    v = f * _pow2(np.int64(kc))
    r = _finish(v)
    return _PINF if v >= _TWO128 else r


@jit
def exp(t: np.float32) -> tuple[np.float32, np.float32, np.float32, np.float32]:
    """EXP: (2^floor(t), t - floor(t), ~2^t, 1), as the machine gives it.

    Measured: a denormal is a zero, (1, 0, 1, 1); for -2^-23 < t < 0 every component is 1; for
    other negative t the fraction lies on a 2^-23 grid (rounded down: EXP(-1.5 * 2^-23).y =
    1 - 2^-22), for positive t it is exact (EXP(2^-24).y = 2^-24); EXP(+Inf) = (+Inf, 0, +Inf,
    1), EXP(-Inf) = (0, 0, 0, 1), EXP(NaN) = (+Inf, the NaN's bits, 0x7FFFFFFF, 1). The
    machine's z is a ~12-bit approximation of 2^t; here z = 2^floor(t) * exp2(y) truncated
    (vpasm's own exp2), within nv2a_vsh_cpu's 2^-12 tolerance of every record. Not measured:
    negative integers t (taken as the spec says: y = 0)."""
    _inline()
    raw = _bits(t)
    b = _daz_bits(raw)
    td = np.float64(_float(b))
    fl = math.floor(td)
    # Negative t: the fraction on the 2^-23 grid, rounded toward -Inf (exact products).
    grid = math.floor(td * 8388608.0) * (1.0 / 8388608.0)
    y = (td if td >= 0.0 else grid) - fl
    y = 0.0 if y != y else y  # (+-Inf: taken care of below)
    x_bits = _exp_scale(1.0, fl)
    z_bits = _exp_scale(fmath.exp2_64(y), fl)
    y_bits = _finish(y)
    tiny_neg = (b < 0) & ((b & _ABS) != 0) & (td > -1.1920928955078125e-07)  # -2^-23 < t < 0
    zero = (b & _ABS) == 0
    x_bits = _ONE if (tiny_neg | zero) else x_bits
    z_bits = _ONE if (tiny_neg | zero) else z_bits
    y_bits = _ONE if tiny_neg else (np.int32(0) if zero else y_bits)
    x_bits = _PINF if b == _PINF else x_bits
    y_bits = np.int32(0) if ((b == _PINF) | (b == _NINF)) else y_bits
    z_bits = _PINF if b == _PINF else z_bits
    x_bits = np.int32(0) if b == _NINF else x_bits
    z_bits = np.int32(0) if b == _NINF else z_bits
    nan = _is_nan_bits(b)
    x_bits = _PINF if nan else x_bits
    y_bits = raw if nan else y_bits
    z_bits = _NAN if nan else z_bits
    return _float(x_bits), _float(y_bits), _float(z_bits), np.float32(1.0)


@jit
def log(t: np.float32) -> tuple[np.float32, np.float32, np.float32, np.float32]:
    """LOG of |t|: (exponent, mantissa in [1, 2), ~log2|t|, 1).

    Measured: zero and denormals (-Inf, 1, -Inf, 1); +-Inf (+Inf, 1, +Inf, 1); a NaN passes
    its bits to x, y and z. The machine's z is an approximation (LOG(1.5).z = 0x3F15C780, the
    exact value being 0x3F15C01A); here z = exponent + log2(mantissa) truncated (vpasm's own
    log2), exact where the mantissa is 1."""
    _inline()
    raw = _bits(t)
    b = _daz_bits(raw) & _ABS
    e = np.float64(((b >> 23) & 0xFF) - 127)
    m_bits = (b & _FRAC) | _ONE
    m = np.float64(_float(m_bits))
    z = _finish(e + fmath.log2_64(m))
    x_bits = _finish(e)
    y_bits = m_bits
    zero = b == 0
    inf = b == _PINF
    x_bits = _NINF if zero else (_PINF if inf else x_bits)
    y_bits = _ONE if (zero | inf) else y_bits
    z_bits = _NINF if zero else (_PINF if inf else z)
    nan = _is_nan_bits(b)
    x_bits = raw if nan else x_bits
    y_bits = raw if nan else y_bits
    z_bits = raw if nan else z_bits
    return _float(x_bits), _float(y_bits), _float(z_bits), np.float32(1.0)


@jit
def _lit_y_on(x: np.float32) -> tuple[np.float32, bool]:
    """LIT's destination.y from N.L (its raw bits positive, else +0), and whether .z is
    computed (N.L positive after DAZ)."""
    _inline()
    bx = _bits(x)
    return (x if bx > 0 else np.float32(0.0)), _daz_bits(bx) > 0


@jit
def _lit_base(y: np.float32) -> np.float64:
    """LIT's base from N.H: DAZ, a negative base is 0 (and -0 is 0); NaN kept."""
    _inline()
    base = np.float64(_float(_daz_bits(_bits(y))))
    return 0.0 if base < 0.0 else math.fabs(base)


@jit
def lit(x: np.float32, y: np.float32, w: np.float32
        ) -> tuple[np.float32, np.float32, np.float32, np.float32]:
    """LIT from N.L = x, N.H = y and the power w: (1, N.L or 0, N.H^w or 0, 1).

    Measured: the y output tests the raw bits (a positive denormal or a positive NaN N.L passes
    as it is; -0, negative values and negative NaNs give +0); z is computed only when N.L after
    DAZ is positive (a positive NaN counts, a denormal does not). The power: w = 0 (or a
    denormal) gives 1 for every base, NaN base or NaN power gives 0x7FFFFFFF, a negative base
    is 0 (0^w: 0 for w > 0, +Inf for w < 0), w is clamped to [LIT_POWER_MIN, LIT_POWER_MAX]
    (so 2^128 is finite, 0.5^-128 is +Inf and 0.5^Inf = 0), a result of 2^128 or more is
    +Inf, below 2^-126 +0. The machine's power is a ~12-bit approximation; here
    exp2(w * log2(N.H)) truncated, within nv2a_vsh_cpu's 1/256 of every record."""
    _inline()
    ly, on = _lit_y_on(x)
    by = _daz_bits(_bits(y))
    bw = _daz_bits(_bits(w))
    base = _lit_base(y)
    wd = np.float64(_float(bw))
    wc = LIT_POWER_MIN if wd < LIT_POWER_MIN else (LIT_POWER_MAX if wd > LIT_POWER_MAX else wd)
    e = wc * fmath.log2_64(base)  # base 0: -Inf; base Inf: +Inf (wc is never 0 here)
    p = fmath.exp2_64(e)
    pb = _finish(p)
    pb = _PINF if p >= _TWO128 else pb
    pb = np.int32(0) if e < -126.0 else pb
    pb = _NAN if (_is_nan_bits(by) | _is_nan_bits(bw)) else pb
    pb = _ONE if (bw & _ABS) == 0 else pb
    lz = _float(pb) if on else np.float32(0.0)
    return np.float32(1.0), ly, lz, np.float32(1.0)


@jit
def _lit_decided(base: np.float64, g: np.float64) -> bool:
    """Whether the float64 product g = base^k (k a constant integer, 2 <= |k| <= 127) decides
    `lit`'s power, ``exp2_64(k log2_64(base))`` truncated to float32 (+Inf from 2^128, +0 below
    2^-126): where the float32 it truncates to is that of every float64 within 2^-41 of g.

    The truncation changes its answer at every float32 value (2^-126 and 2^128 among them:
    the low 29 fraction bits of a float64 at 0), so g must be more than 2^12 float64 ulps
    from one; the power, like spec's (`vpasm.sim.policies.spec.lit_decided`), is within
    2^-45 of base^k and g within 127 * 2^-53, together under 1/8 of the distance asked. A
    power of two (0, 1 and +Inf included) is exact both ways (log2_64 of it is exact, and
    exp2_64 of an integer), and +0 or +Inf decides itself; NaN does not decide."""
    _inline()
    b = fmath.f64_bits(g)
    h = b & LOW29
    far = (h >= LIT_WIDE_ULPS) & (h <= LOW29 - LIT_WIDE_ULPS)  # from every float32 value
    exact = (fmath.f64_bits(base) & F64_FRAC) == 0
    # (Not as ``b == 0 | ... | (b > 0) & (b < Inf) & ...``: LLVM made a usub.with.overflow of
    # that range test, which its vectoriser does not take.)
    return (b >= 0) & (b <= F64_INF_BITS) & (far | exact | (b == 0) | (b == F64_INF_BITS))


@jit
def lit_wide(x: np.float32, base: np.float64, g: np.float64
             ) -> tuple[np.float32, np.float32, bool]:
    """LIT's destination.y and .z for a constant integer power (2 <= |k| <= 127) from the
    float64 product g = base^k (`_lit_base`), and whether g decided .z (`_lit_decided`; where
    .z is not computed, it is decided whatever g). A fused kernel runs `lit` itself only for a
    block where some lane's g does not decide (`vpasm.sim.backends.fused`)."""
    _inline()
    ly, on = _lit_y_on(x)
    pb = _PINF if g >= _TWO128 else _finish(g)
    return ly, (_float(pb) if on else np.float32(0.0)), (_lit_decided(base, g) if on else True)


# --------------------------------------------------------------------------- the policy's table
# EXP, LOG and LIT above return all four components as the machine writes them; the
# instructions' definitions (`vpasm.asm.semantics`) write the constant ones (1) themselves.

@jit
def exp_xyz(t: np.float32) -> tuple[np.float32, np.float32, np.float32]:
    _inline()
    x, y, z, _ = exp(t)
    return x, y, z


@jit
def log_xyz(t: np.float32) -> tuple[np.float32, np.float32, np.float32]:
    _inline()
    x, y, z, _ = log(t)
    return x, y, z


@jit
def lit_yz(x: np.float32, y: np.float32, w: np.float32) -> tuple[np.float32, np.float32]:
    _inline()
    _, ly, lz, _ = lit(x, y, w)
    return ly, lz


OPS = {
    "condition": condition, "neg": neg, "add": add, "sub": sub, "mul": mul, "min": min,
    "max": max, "slt": slt, "sge": sge, "abs": abs, "rcp": rcp, "rsq": rsq, "rcc": rcc,
    "exp": exp_xyz, "log": log_xyz, "lit": lit_yz, "arl": arl,
    # The machine's adder sums a dot product's terms, and MAD's product and addend, in one step.
    "mad": mad, "dp3": dp3, "dp4": dp4, "dph": dph,
    # A constant integer LIT power multiplied out where that decides the power (`lit_wide`).
    "lit_wide_base": _lit_base, "lit_wide": lit_wide,
}
