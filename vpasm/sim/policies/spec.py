"""``spec``: float32 exactly as NV_vertex_program §2.14.1.11 demands; bit-reproducible.

Adds and multiplies round toward zero, done honestly in the CPU's default mode: a float32
product is exact in float64 and is truncated onto the float32 grid by clearing its low 29
fraction bits; a float32 sum is exact in float64 unless the operands' exponents lie more than
29 apart, and that case is corrected below. Overflow truncates to +-FLT_MAX, never to Inf.
RCP, RSQ, EXP, LOG and LIT (the spec's listed exceptions to round toward zero) are computed
in float64 (vpasm's own exp2/log2, `vpasm.sim.fmath`) and rounded to the nearest float32.
Denormal operands and results are flushed to a zero of the same sign. ``0 * x`` is ``+0`` for
every x (Inf and NaN included). Every NaN an operation makes is +NaN (0x7FC00000). SLT/SGE
compare in the total order -NaN < -Inf < ... < -0 < +0 < ... < +Inf < +NaN.

Decisions where the extension is silent: MAD is ``add(mul(a, b), c)`` with the product rounded
first (no fused multiply-add); DP3/DP4/DPH add left to right, every product and every sum
rounded, DPH's last term the bare ``u.w``; MIN/MAX/ABS follow the RTL literally with IEEE
comparisons (``MIN(-0, +0) = +0``, ``MAX(-0, +0) = -0``, ``ABS(-0) = -0``) and any NaN operand
gives +NaN; LIT follows the RTL (a NaN power is not clamped, a NaN x makes destination.z 0),
its power ``exp2(w * log2|y|)`` with the ``0 * anything = 0`` rule (``0^0 = 1``, ``1^NaN = 1``),
an integer w up to 16 in magnitude multiplied out; EXP's APPX is the float32 nearest to
``2^y``; LOG's ``q.z`` the float32 nearest to ``log2|t|``.

Under this policy every value is free of denormals (``condition`` flushes what is loaded and
every result is flushed), so the operations do not flush their operands again.
"""

from __future__ import annotations

import math

import numpy as np

from .. import fmath
from .common import (
    always_inline,
    arl,
    canon,
    f32_bits,
    f32_from_bits,
    f64_bits,
    ftz32,
    jit,
    lit_base,
    lit_clamp,
    lit_of,
    lit_y,
    log_parts,
    negate,
    rcc_clamp,
    rtl_abs,
    rtl_max,
    rtl_min,
    rtl_sge,
    rtl_slt,
    rz_finish,
)
from .constants import (
    F0,
    F64_2P128_BITS,
    F64_FLT_MIN_BITS,
    F64_INF_BITS,
    F_INF,
    LIT_WIDE_ULPS,
    LOW29,
    NAN32,
)


@jit
def add(a: np.float32, b: np.float32) -> np.float32:
    """The float32 sum rounded toward zero (operands free of denormals).

    The float64 sum d of two float32 values is exact unless their exponents lie more than 29
    apart; then the smaller one is less than 2^-29 of the larger, the exact sum lies within one
    float32 ulp of the larger, and d truncates to the right float32 -- except where d rounded
    to the larger operand itself while the smaller one, of the other sign, pulled the exact
    sum below it: then the answer is one step toward zero from it."""
    always_inline()
    fa, fb = np.float64(a), np.float64(b)
    d = fa + fb
    rb = rz_finish(d)
    opposite = (f32_bits(a) ^ f32_bits(b)) < 0
    absorbed = ((d == fa) & (b != 0) & (abs(a) != F_INF)) | (
        (d == fb) & (a != 0) & (abs(b) != F_INF))
    return f32_from_bits(np.int32(rb - np.int32(1)) if (opposite & absorbed) else rb)


@jit
def sub(a: np.float32, b: np.float32) -> np.float32:
    always_inline()
    return add(a, -b)


@jit
def mul(a: np.float32, b: np.float32) -> np.float32:
    """The exact float64 product truncated onto float32; 0 * x = +0 for every x."""
    always_inline()
    rb = rz_finish(np.float64(a) * np.float64(b))
    return F0 if ((a == 0) | (b == 0)) else f32_from_bits(rb)  # §2.14.1.11, also Inf and NaN


@jit
def round_nearest(r: np.float64) -> np.float32:
    """float64 to the nearest float32, a denormal flushed, NaN -> +NaN (RCP, RSQ, EXP, LOG and
    LIT round to nearest)."""
    always_inline()
    return canon(ftz32(np.float32(r)))


@jit
def rcp(a: np.float32) -> np.float32:
    """1/x in float64 rounded to the nearest float32: RCP(FLT_MAX) = +0 (a denormal, flushed),
    RCP(+-0) = +-Inf."""
    always_inline()
    return round_nearest(1.0 / np.float64(a))  # §2.14.1.10.6: RCP(1.0) = 1.0 exactly


@jit
def rsq(a: np.float32) -> np.float32:
    always_inline()
    return round_nearest(1.0 / math.sqrt(abs(np.float64(a))))


@jit
def rcc(a: np.float32) -> np.float32:
    always_inline()
    return canon(rcc_clamp(rcp(a)))


@jit
def exp(t: np.float32) -> tuple[np.float32, np.float32, np.float32]:
    """q.x from the bits of 2^floor(t), q.y = t - floor(t) toward zero (so below 1 even for a
    tiny negative t), q.z = q.x * APPX(q.y), APPX the nearest float32 of vpasm's float64 exp2
    (the product only scales by a power of two: exact). floor(t) < -126 is underflow (0, 0, 0),
    floor(t) > 127 overflow (+Inf, 0, +Inf) (§2.14.1.10.15)."""
    always_inline()
    if t != t:
        return NAN32, NAN32, NAN32
    fl = np.floor(t)
    if fl < -126:
        return F0, F0, F0
    if fl > 127:
        return F_INF, F0, F_INF
    qx = f32_from_bits((np.int32(fl) + np.int32(127)) << np.int32(23))
    qy = add(t, -fl)
    return qx, qy, qx * np.float32(fmath.exp2_64(np.float64(qy)))


@jit
def log(t: np.float32) -> tuple[np.float32, np.float32, np.float32]:
    """LOG of |t| (denormals flushed, so Exponent is in -126..127); q.z the nearest float32 of
    float64 log2|t|."""
    always_inline()
    a = abs(t)
    if a != a:
        return NAN32, NAN32, NAN32
    return log_parts(a, np.float32(fmath.log2_64(np.float64(a))))


@jit
def lit_y_canon(x: np.float32) -> np.float32:
    always_inline()
    return canon(lit_y(x))


@jit
def lit_base64(y: np.float32) -> np.float64:
    always_inline()
    return np.float64(lit_base(y))


@jit
def lit_general(y: np.float64, w: np.float32) -> np.float32:
    """LIT's power that is no small integer: vpasm's own float64 exp2(w * log2 y) with
    0 * x = +0, rounded to the nearest float32."""
    always_inline()
    return round_nearest(fmath.pow_64_zero_rule(y, np.float64(lit_clamp(w))))


#: Where a float64 guess g of a LIT power decides `lit_general`'s float32 answer (`lit_decided`,
#: within LIT_WIDE_ULPS of neither): the float64 just below FLT_MIN where np.float32 turns from a
#: denormal (flushed: +0) to FLT_MIN (2^-126 - 2^-150), and the half-way pattern of the low 29
#: fraction bits (a float32 midpoint).
_TO_FLT_MIN_BITS = (896 << 52) + (1 << 52) - (1 << 29)
_HALF29 = 1 << 28


@jit
def lit_decided(g: np.float64) -> bool:
    """Whether ``round_nearest(g)`` is `lit_general`'s answer for every float64 within 2^-41
    of g (g >= 0 or NaN): a fused kernel computes a constant integer LIT power above 16 as a
    float64 product g (`lit_wide`; `fused`, `common.int_power_steps`: 4 to 12 multiplies,
    within 128 * 2^-53 of |y|^k) and runs `lit` only for a block where this fails.

    Why it is safe: `lit_general` is ``round_nearest(pow_64_zero_rule(y, k))``, and
    pow_64_zero_rule is within about ``0.7 |t| + 0.52`` ulps of |y|^k, t = k log2 |y| (an
    error in t of about one ulp of t, from log2_64's 0.51 ulp and the product's rounding,
    scaled by ln 2, plus exp2_64's 0.52 ulp; `vpasm.sim.fmath`), under 2^-45 relative where
    the answer is not +0 or +Inf for certain (|t| <= 150). The two values are within 2^-44
    of each other, 1/8 of the 2^-41 asked here; and round_nearest (to the nearest float32,
    denormals flushed) changes its answer only at the midpoints between normal float32 values
    (the low 29 bits of a float64 at 2^28; FLT_MAX's midpoint with 2^128 decides +Inf) and at
    2^-126 - 2^-150 (FLT_MIN above, +0 below). So a g far from those, or at or above 2^128
    (+Inf, as a product that overflowed float64), is decided; NaN is not
    (tests/test_lit_decided.py holds it to the measured errors)."""
    always_inline()
    b = f64_bits(g)
    # Distances as two comparisons each: numba's abs() of an int64 kept a branch (an overflow
    # test) that LLVM could not vectorise.
    t = b - _TO_FLT_MIN_BITS
    h = (b & LOW29) - _HALF29
    return (b >= 0) & (b <= F64_INF_BITS) & ((t > LIT_WIDE_ULPS) | (t < -LIT_WIDE_ULPS)) & (
        (b < F64_FLT_MIN_BITS) | (b >= F64_2P128_BITS)
        | (h > LIT_WIDE_ULPS) | (h < -LIT_WIDE_ULPS))


@jit
def lit_wide(x: np.float32, base: np.float64, g: np.float64
             ) -> tuple[np.float32, np.float32, bool]:
    """LIT's (destination.y, destination.z) for a constant integer power k above 16 from the
    float64 product g = base^k, and whether g decided .z (`lit_decided`; where .z is 0 for
    x, it is decided whatever g)."""
    always_inline()
    ly = lit_y_canon(x)
    on = ly > F0
    return ly, (round_nearest(g) if on else F0), (lit_decided(g) if on else True)


#: The RTL's clamps, then destination.z = x > 0 ? |y|^w : 0 in float64, rounded to the nearest
#: float32 (overflow +Inf, a denormal +0); a NaN x gives destination.z = 0.
lit = lit_of(lit_y_canon, lit_base64, lit_general, round_nearest)

OPS = {
    "condition": ftz32, "neg": negate, "add": add, "sub": sub, "mul": mul,
    "min": rtl_min, "max": rtl_max, "slt": rtl_slt, "sge": rtl_sge, "abs": rtl_abs,
    "rcp": rcp, "rsq": rsq, "rcc": rcc, "exp": exp, "log": log, "lit": lit, "arl": arl,
    "lit_y": lit_y_canon, "lit_base": lit_base64, "lit_general": lit_general,
    "lit_round": round_nearest, "lit_wide_base": lit_base64, "lit_wide": lit_wide,
}


# ------------------------------------------------------------------------- the CPU's own mode
# While an x86-64 CPU rounds toward zero and flushes denormals (MXCSR, switched by a kernel
# between loops, `vpasm.sim.backends.scalar`), its own float32 add and multiply round as
# §2.14.1.11 asks; what remains is the NaN and the zero rule.

@jit
def hw_add(a: np.float32, b: np.float32) -> np.float32:
    always_inline()
    return canon(a + b)


@jit
def hw_sub(a: np.float32, b: np.float32) -> np.float32:
    always_inline()
    return canon(a - b)  # IEEE a - b is a + (-b), zero signs included


@jit
def hw_mul(a: np.float32, b: np.float32) -> np.float32:
    always_inline()
    return F0 if ((a == 0) | (b == 0)) else canon(a * b)


HARDWARE_OPS = {"add": hw_add, "sub": hw_sub, "mul": hw_mul}
