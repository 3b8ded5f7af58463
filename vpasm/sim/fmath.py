"""vpasm's own float math: exp2/log2 as fixed sequences of IEEE operations.

NumPy's ``exp2``/``log2`` (and libm's) differ between CPUs -- SVML on AVX-512, other code
elsewhere -- so a simulator that promises the same bits everywhere cannot use them. Every
function here is a fixed sequence of correctly rounded IEEE float64 operations (``+ - *``,
comparisons used as selects, integer and bit operations; no library transcendental, no FMA, no
fast-math), so its result is the same on every machine, compiled or vectorised alike.

Public names (all compiled by numba, with ``cache=True``):

``exp2_64(x: float64) -> float64``
    2^x, within 0.52 ulp of the exact value where that is a normal float64 (measured: see
    ``tests/bench/accuracy.py``, ``make accuracy``). Exact for every integer x in [-1074,
    1023]; ``exp2(+-0) = 1``, ``exp2(+inf) = +inf``, ``exp2(-inf) = +0``, NaN gives NaN (the
    same NaN), x >= 1024 gives +inf, x <= -1075 gives +0. Subnormal results are rounded twice
    (within 1 ulp of the subnormal grid).
``log2_64(x: float64) -> float64``
    log2(x), within 0.51 ulp for every positive finite x (subnormals included). Exact for
    every power of two (``log2(1) = +0``); ``log2(+-0) = -inf``, ``log2(x < 0) = NaN``,
    ``log2(+inf) = +inf``, NaN gives NaN (the same NaN).
``pow_64(y: float64, w: float64) -> float64``
    ``exp2_64(w * log2_64(y))``, the product plain IEEE: what NV_vertex_program gives for
    LIT's power. Special values follow from the two functions: ``0^w`` is +0 for w > 0 and
    +inf for w < 0, ``inf^w`` is +inf for w > 0 and +0 for w < 0, ``y^w`` is NaN for y < 0;
    ``0^0``, ``inf^0``, ``1^+-inf``, ``1^NaN`` and ``NaN^w`` are NaN. Of two NaN arguments,
    which one's payload the result carries is the multiply's operand order, LLVM's choice,
    which can differ between scalar and vector code (the policies make pow's NaNs canonical).
``pow_64_zero_rule(y: float64, w: float64) -> float64``
    The same with the spec's rule ``0 * anything = +0`` for the product (Inf and NaN
    included): ``y^0 = 1`` and ``1^w = 1`` for every y and w (``0^0``, ``inf^0``, ``NaN^0``,
    ``(-2)^0``, ``1^NaN``, ``1^inf``), otherwise as `pow_64`.
    Neither is correctly rounded: the error grows with ``|w log2 y|``, measured up to about
    ``1.6 * max(1, |w log2 y|)`` ulps over LIT's range (y <= FLT_MAX, |w| <= 128).
``pow_32(y: float32, w: float32) -> float32``
    ``y^w`` for the ``fast`` policy's LIT: ``2^(w log2 y)`` in float64 with series just long
    enough for a float32 answer and no table (every step vectorises), rounded once to float32;
    within about 0.6 ulp of the exact power where ``|w log2 y| <= 150`` (measured in
    ``tests/bench/accuracy.py``). The special values of `pow_64` (``-0`` counts as ``+0``).
``exp2_32(x: float32) -> float32``, ``log2_32(x: float32) -> float32``
    ``float32(exp2_64(float64(x)))`` and ``float32(log2_64(float64(x)))``: within 0.5 ulp
    (plus about 2^-28 ulp) of the exact value, as float32.
``f64_bits(x: float64) -> int64``, ``f64_from_bits(i: int64) -> float64``,
``f32_bits(x: float32) -> int32``, ``f32_from_bits(i: int32) -> float32``
    Bit casts (numba intrinsics), for compiled code only.
``always_inline()``
    Called first in a compiled function, marks it for LLVM's always-inliner (a loop that
    keeps a call does not vectorise); `vpasm.sim.backends.scalar` uses it too.
``vectorize_loop()``
    Called as the last statement of a loop body, tells LLVM to vectorise that loop
    (``llvm.loop.vectorize.enable``, 8 lanes wide). Its cost model
    declines a loop holding ``log2_64`` or a pow unasked ("vectorization is not beneficial":
    on CPUs whose gathers LLVM does not count as fast, Zen 3's, each table read becomes one
    scalar load per lane), though the lanes run it 2-3x as fast (Zen 3:
    ``pow_64_zero_rule`` 35 -> 11 ns per element, ``log2_64`` 12 -> 6; ``exp2_64`` vectorises
    unasked). A loop LLVM cannot vectorise (a call, an early exit) gets a "loop not
    vectorized" warning on stderr when compiled.
``ufunc(name) -> numpy.ufunc``
    The NumPy ufunc (``numba.vectorize``) of one of the six functions above, compiled from the
    same Python source with the same signature; also reachable as ``<name>_ufunc``.

The numba objects are made on first access (PEP 562 module ``__getattr__``): importing this
module does not import numba. ``exp2_64`` and the others are njit dispatchers with one explicit
signature each (an argument of another type is converted to it: ``exp2_64`` of a float32
computes in float64), compiled when first reached -- or loaded from numba's disk cache -- and
usable from nopython code: ``fmath.exp2_64(x)`` inside an ``@njit`` function. They are marked
for LLVM's always-inliner, so a loop that calls them keeps no call and can vectorise. A caller
cached on disk by numba holds a copy of their code: it must be recompiled when this file
changes (numba does not track that).

Floating-point flags: the ufuncs raise only the flags a result calls for (inexact, underflow
to a subnormal or zero, overflow of a float32 result or of ``pow``'s product, IEEE
``pow_64``'s invalid ``0 * inf``), so NumPy warns about as for its own functions (log2 of 0
or of a negative number raises none, exp2 of a large x no overflow). LLVM keeps no promise
about flags, only about values, so a caller that must never see a warning still uses
``np.errstate``.
"""

from __future__ import annotations

import math
import sys
from decimal import Decimal, localcontext
from typing import Any

import numpy as np

# The implementations below reach the compiled helpers (bit casts, and each other) as
# attributes of this module: numba resolves ``_jit.name`` at compile time through the module's
# __getattr__, which builds the numba objects on first use.
_jit = sys.modules[__name__]

# --------------------------------------------------------------------------------------------
# Constants, derived here from exact arithmetic (Decimal with +, -, *, /, sqrt only).
# --------------------------------------------------------------------------------------------

_PREC = 45  # decimal digits: far beyond the 2^-106 a double-double constant needs


def _ln2() -> Decimal:
    """ln 2 = 2 atanh(1/3) = 2 * sum 3^-(2k+1) / (2k+1)."""
    return _log_decimal(Decimal(2))


def _log_decimal(c: Decimal) -> Decimal:
    """ln c for c in about [0.5, 2], by the atanh series 2 * sum s^(2k+1)/(2k+1), s =
    (c-1)/(c+1); exact arithmetic to _PREC digits."""
    with localcontext() as ctx:
        ctx.prec = _PREC + 5
        s = (c - 1) / (c + 1)
        s2 = s * s
        term, total, k = s, Decimal(0), 0
        eps = Decimal(1).scaleb(-(_PREC + 3))
        while abs(term) > eps:
            total += term / (2 * k + 1)
            term *= s2
            k += 1
        return 2 * total


def _split_dd(d: Decimal) -> tuple[float, float]:
    """d as a double-double hi + lo (float(Decimal) rounds correctly)."""
    hi = float(d)
    with localcontext() as ctx:
        ctx.prec = _PREC + 5
        lo = float(d - Decimal(hi))
    return hi, lo


def _veltkamp(a: float) -> tuple[float, float]:
    """a = hi + lo with hi and lo of at most 26 significant bits each (Dekker/Veltkamp)."""
    c = _SPLITTER * a
    hi = c - (c - a)
    return hi, a - hi


_SPLITTER = 134217729.0  # 2^27 + 1
_SHIFTER = 6755399441055744.0  # 1.5 * 2^52: x + _SHIFTER rounds x to an integer (|x| < 2^51)
_SHIFTER_BITS = 0x4338000000000000
_INF = math.inf
_NAN = math.nan
_TINY_EXP2 = math.ldexp(1.0, -60)  # below this |x|, 2^x rounds to 1
# exp2_64's range tests on the bits of |x|: 2^-60, 1024 and 1080 (the float64 layout is
# monotonic in the magnitude for non-negative bit patterns).
_TINY_EXP2_BITS = 0x3C30000000000000
_EXP2_HI_BITS = 0x4090000000000000
_EXP2_LO_BITS = 0x4090E00000000000

with localcontext() as _ctx:
    _ctx.prec = _PREC + 5
    _LN2_DEC = _ln2()
    _INV_LN2_DEC = 1 / _LN2_DEC
_LN2_HI, _LN2_LO = _split_dd(_LN2_DEC)
_LN2_HI_H, _LN2_HI_L = _veltkamp(_LN2_HI)
_INV_LN2_HI, _INV_LN2_LO = _split_dd(_INV_LN2_DEC)
_INV_LN2_HI_H, _INV_LN2_HI_L = _veltkamp(_INV_LN2_HI)

# exp2: 2^x = 2^e * 2^(j/32) * e^r with x = k/32 + f, k = 32e + j, |f| <= 1/64, r = f ln 2.
_EXP2_TABLE_BITS = 5
_EXP2_N = 1 << _EXP2_TABLE_BITS


def _exp2_table() -> tuple[np.ndarray, np.ndarray]:
    """2^(j/32), j = 0..31, as hi + lo: 2^(1/32) by five exact-to-_PREC square roots."""
    with localcontext() as ctx:
        ctx.prec = _PREC + 10
        root = Decimal(2)
        for _ in range(_EXP2_TABLE_BITS):
            root = root.sqrt()
        values, v = [], Decimal(1)
        for _ in range(_EXP2_N):
            values.append(_split_dd(v))
            v *= root
    hi, lo = zip(*values, strict=True)
    return np.array(hi, dtype=np.float64), np.array(lo, dtype=np.float64)


_EXP2_T_HI, _EXP2_T_LO = _exp2_table()
# e^r - 1 - r = r^2 (C2 + C3 r + ... + C7 r^5): Taylor coefficients 1/k!. With |r| <= ln2/64,
# the first term left out (r^8/8!) is below 2^-66 relative to the result.
_C2, _C3, _C4, _C5, _C6, _C7 = (1.0 / math.factorial(k) for k in range(2, 8))

# log2: x = 2^e * m, m in [o, 2o) with o near sqrt(1/2); the 7 leading bits of m's offset
# pattern pick c ~ 1/m (20 significant bits), r = m c - 1 (|r| < 2^-8), and
# log2 x = e - log2 c + log2(1 + r).
_LOG_TABLE_BITS = 7
_LOG_N = 1 << _LOG_TABLE_BITS
_LOG_SHIFT = 52 - _LOG_TABLE_BITS
# Offset chosen so that 1.0 sits in the middle of the interval _LOG_J1: there c = 1 exactly and
# log2 x = log2(1 + r) with r = m - 1 exact, so the result keeps its relative accuracy near 1.
_LOG_J1 = 75
_LOG_OFF = 0x3FF0000000000000 - ((2 * _LOG_J1 + 1) << (_LOG_SHIFT - 1))
_C_BITS = 20  # significant bits of c: m1 * c exact for m1 = m with its low 20 bits cleared
_M1_MASK = -(1 << _C_BITS)  # as int64: clears the low 20 fraction bits


def _f64(bits: int) -> float:
    return float(np.int64(bits).view(np.float64))


def _log_table() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per interval j: c ~ 1 / (the interval's midpoint), and -log2 c as hi + lo."""
    cs, his, los = [], [], []
    for j in range(_LOG_N):
        lo_m = _f64(_LOG_OFF + (j << _LOG_SHIFT))
        hi_m = _f64(_LOG_OFF + ((j + 1) << _LOG_SHIFT))
        if j == _LOG_J1:
            c = 1.0
        else:
            frac, ex = math.frexp(2.0 / (lo_m + hi_m))
            c = math.ldexp(round(math.ldexp(frac, _C_BITS)), ex - _C_BITS)
        with localcontext() as ctx:
            ctx.prec = _PREC + 5
            t = -_log_decimal(Decimal(c)) / _LN2_DEC
        hi, lo = _split_dd(t)
        cs.append(c)
        his.append(hi)
        los.append(lo)
    return (np.array(cs, dtype=np.float64), np.array(his, dtype=np.float64),
            np.array(los, dtype=np.float64))


_LOG_C, _LOG_T_HI, _LOG_T_LO = _log_table()


def _log2_coefficient(k: int) -> float:
    with localcontext() as ctx:
        ctx.prec = _PREC + 5
        return float(Decimal(1 if k % 2 else -1) / (k * _LN2_DEC))


# log2(1 + r) - r / ln2 = r^2 (Q2 + Q3 r + ... + Q8 r^6): Taylor, (-1)^(k+1) / (k ln 2). With
# |r| < 2^-8 the first term left out is below 2^-64 relative to the result.
_Q2, _Q3, _Q4, _Q5, _Q6, _Q7, _Q8 = (_log2_coefficient(k) for k in range(2, 9))


# --------------------------------------------------------------------------------------------
# The implementations: scalar Python in numba's nopython subset. Not callable uncompiled (the
# bit casts are numba intrinsics); compiled below as njit functions and as ufuncs.
# --------------------------------------------------------------------------------------------


def _exp2_64(x: float) -> float:
    _jit.always_inline()
    # Outside (-1080, 1024), and for NaN, compute 2^0 and select the answer at the end: the
    # integer conversions below stay in range and no overflow flag is raised (an underflow to
    # a subnormal or +0 comes out of the final scaling by itself). |x| < 2^-60 also computes
    # 2^0, which is its correctly rounded result, and keeps subnormals out of the products.
    # NaN is removed first with a quiet compare: the ordered compares after it may be
    # signalling ones (vector code), which would raise the invalid flag on a NaN.
    xq = x if x == x else 0.0
    # The range test is made on the bits and applied with an integer mask (an arithmetic
    # shift of a difference, which LLVM cannot turn back into a select): a float select
    # ``xq if in range else 0.0`` let LLVM move the multiplication below into both of its
    # sides (its licence: flags are not part of a value), so ``xq * 32`` was computed for
    # every x, and overflowed for |x| > DBL_MAX / 32 on CPUs without AVX-512 (issue 27 item
    # 11: NUMBA_CPU_NAME=generic or haswell). NaN's bits are above both limits.
    xb = _jit.f64_bits(x)
    ab = xb & 0x7FFFFFFFFFFFFFFF
    limit = _EXP2_HI_BITS if xb >= 0 else _EXP2_LO_BITS
    keep = ((ab - limit) >> 63) & ~((ab - _TINY_EXP2_BITS) >> 63)
    xc = _jit.f64_from_bits(xb & keep)
    # k = round(32 x) by the 1.5 * 2^52 shifter (exact: |32 x| < 2^16); the integer is in the
    # low bits of t. f = x - k/32 is exact (32 x and k are on the same grid, |f| <= 1/64).
    t = xc * 32.0 + _SHIFTER
    k = _jit.f64_bits(t) - _SHIFTER_BITS
    f = (xc * 32.0 - (t - _SHIFTER)) * (1.0 / 32.0)
    # r = f ln2 as the double-double r_hi + r_lo: Dekker's exact product f * LN2_HI, and
    # f * LN2_LO. Error about 2^-106 relative.
    r_hi = f * _LN2_HI
    s = _SPLITTER * f
    f_h = s - (s - f)
    f_l = f - f_h
    r_lo = ((f_h * _LN2_HI_H - r_hi) + f_h * _LN2_HI_L + f_l * _LN2_HI_H) + f_l * _LN2_HI_L
    r_lo = r_lo + f * _LN2_LO
    # e^r - 1 = r_hi + q, q = r_lo + r_hi^2 P(r_hi) (the r_hi r_lo cross term is < 2^-66).
    p = _C6 + r_hi * _C7
    p = _C5 + r_hi * p
    p = _C4 + r_hi * p
    p = _C3 + r_hi * p
    p = _C2 + r_hi * p
    q = r_lo + (r_hi * r_hi) * p
    # 2^(j/32) e^r = T + T (r_hi + q) with T = T_hi + T_lo (T_lo q is < 2^-110): the terms
    # after T_hi are below 1.1% of the result, so their two roundings cost < 0.016 ulp and the
    # last add dominates.
    j = k & (_EXP2_N - 1)
    t_hi = _EXP2_T_HI[j]
    t_lo = _EXP2_T_LO[j]
    m = t_hi + (t_hi * r_hi + (t_lo + (t_lo * r_hi + t_hi * q)))
    # Scale by 2^e in two exact steps 2^e1 * 2^e2 (each a normal power of two built from its
    # bits) so that a result near the overflow or in the subnormal range is rounded once.
    e = k >> _EXP2_TABLE_BITS
    e1 = e >> 1
    e2 = e - e1
    y = (m * _jit.f64_from_bits((e1 + 1023) << 52)) * _jit.f64_from_bits((e2 + 1023) << 52)
    y = _INF if xq >= 1024.0 else y
    y = 0.0 if xq <= -1080.0 else y
    return y if x == x else x


def _log2_64(x: float) -> float:
    _jit.always_inline()
    # Everything but a positive finite x computes log2(1) and is replaced at the end. A
    # subnormal x = i 2^-1074 (i its bits, < 2^52) becomes the float i, exactly, and e is
    # lowered by 1074. A vectorised loop evaluates both sides of every select, and LLVM may
    # simplify a side on the assumption that it is used only where selected, so no float
    # operation here may see a value that could raise a flag in the lanes not selected: the
    # int-to-float conversion of any bits is at worst inexact. The tests are on the bits: no
    # float compare of a NaN, and no llvm.is.fpclass (which LLVM makes of float range tests
    # and cannot vectorise).
    xb = _jit.f64_bits(x)
    ab = xb & 0x7FFFFFFFFFFFFFFF
    ok = (xb > 0) & (xb < 0x7FF0000000000000)
    # Subnormal, or +0 (whose lanes compute the log of 1 * 2^-2097, replaced at the end): one
    # unsigned test. ``ok & (xb < 2^52)``, where LLVM knew x >= 0 (a caller's fabs), became
    # a usub.with.overflow call the vectoriser does not take.
    sub = (xb >> 52) == 0
    xs = float(xb) if sub else (x if ok else 1.0)
    bits = _jit.f64_bits(xs)
    # x = 2^e m with m in [o, 2o): subtracting o's bits puts e in the high bits and m's
    # position in its binade in the low ones.
    tmp = bits - _LOG_OFF
    e_raw = tmp >> 52
    e = e_raw - (1074 if sub else 0)
    j = (tmp >> _LOG_SHIFT) & (_LOG_N - 1)
    mb = bits - (e_raw << 52)
    m = _jit.f64_from_bits(mb)
    m1 = _jit.f64_from_bits(mb & _M1_MASK)
    m2 = m - m1  # exact, at most 20 significant bits
    # r = m c - 1 exactly as r_hi + r_lo: m1 c (33 + 20 bits) and m2 c (20 + 20) are exact
    # products, m1 c - 1 is exact (Sterbenz: m1 c is within 2^-7 of 1), and TwoSum adds them.
    c = _LOG_C[j]
    a = m1 * c - 1.0
    b = m2 * c
    r_hi = a + b
    bb = r_hi - a
    r_lo = (a - (r_hi - bb)) + (b - bb)
    # r / ln2 as p_hi + p_lo: Dekker's exact product r_hi * INV_LN2_HI, plus the small terms.
    p_hi = r_hi * _INV_LN2_HI
    s = _SPLITTER * r_hi
    r_h = s - (s - r_hi)
    r_l = r_hi - r_h
    p_lo = ((r_h * _INV_LN2_HI_H - p_hi) + r_h * _INV_LN2_HI_L + r_l * _INV_LN2_HI_H)
    p_lo = p_lo + r_l * _INV_LN2_HI_L
    p_lo = p_lo + (r_hi * _INV_LN2_LO + r_lo * _INV_LN2_HI)
    # The rest of log2(1 + r): below r/2^8 relative, so its roundings hardly count.
    q = _Q7 + r_hi * _Q8
    q = _Q6 + r_hi * q
    q = _Q5 + r_hi * q
    q = _Q4 + r_hi * q
    q = _Q3 + r_hi * q
    q = _Q2 + r_hi * q
    q = (r_hi * r_hi) * q
    # e as a float, by the shifter (exact; cheaper than int64 -> double in vector code
    # without AVX-512).
    ef = _jit.f64_from_bits(_SHIFTER_BITS + e) - _SHIFTER
    # e + T_hi + p_hi in double-double: Fast2Sum (|e| >= 1 > |T_hi|, or e = 0), then TwoSum;
    # all the low parts are added at the end, so the result is rounded essentially once.
    t_hi = _LOG_T_HI[j]
    s1 = ef + t_hi
    t1 = t_hi - (s1 - ef)
    s2 = s1 + p_hi
    bb = s2 - s1
    t2 = (s1 - (s2 - bb)) + (p_hi - bb)
    y = s2 + ((t1 + t2) + ((_LOG_T_LO[j] + p_lo) + q))
    y = -_INF if ab == 0 else y  # +-0
    y = _INF if xb == 0x7FF0000000000000 else y
    y = _NAN if (xb < 0) & (ab != 0) else y  # x < 0, -inf included
    return x if ab > 0x7FF0000000000000 else y  # NaN: itself


def _pow_64(y: float, w: float) -> float:
    _jit.always_inline()
    return _jit.exp2_64(w * _jit.log2_64(y))


def _pow_64_zero_rule(y: float, w: float) -> float:
    _jit.always_inline()
    lg = _jit.log2_64(y)
    # 0 * anything = +0, Inf and NaN included: both factors +0 then (+0 * +0 = +0, and no
    # invalid flag from a 0 * Inf that is not used).
    zero = (w == 0.0) | (lg == 0.0)
    return _jit.exp2_64((0.0 if zero else w) * (0.0 if zero else lg))


# pow_32's short series, for float32 answers: log2 m = s (A1 + A3 s^2 + ... + A11 s^10) with
# s = (m - 1) / (m + 1), A_k = 2 / (k ln 2) (atanh's series; |s| <= 3 - 2 sqrt 2 < 0.1716, so
# the first term left out is below 2^-35 of the result), and 2^f = sum (f ln 2)^n / n! to
# n = 8 for |f| <= 1/2 (the first term left out is below 2^-31).
def _pow32_coefficients() -> tuple[tuple[float, ...], tuple[float, ...]]:
    with localcontext() as ctx:
        ctx.prec = _PREC
        ln2 = _ln2()
        logs = tuple(float(2 / (k * ln2)) for k in (1, 3, 5, 7, 9, 11))
        exps, term = [], Decimal(1)
        for n in range(9):
            exps.append(float(term))
            term = term * ln2 / (n + 1)
    return logs, tuple(exps)


(_A1, _A3, _A5, _A7, _A9, _A11), (_E0, _E1, _E2, _E3, _E4, _E5, _E6, _E7, _E8) = \
    _pow32_coefficients()
_SQRT_HALF_BITS = 0x3FE6A09E667F3BCD  # sqrt(1/2), rounded down: m lands in [sqrt(1/2), sqrt 2)


def _pow_32(y: np.float32, w: np.float32) -> np.float32:
    _jit.always_inline()
    # y^w = 2^(w log2 y) for y >= 0, in float64 with series just long enough for a float32
    # answer (about 2^-28 relative before the last rounding for |w log2 y| <= 150), and no
    # table: every step is a vector operation. A float32 y is a normal float64, so its
    # exponent and mantissa come from the bits directly.
    yd = np.float64(y)
    yb = _jit.f64_bits(yd)
    zero = (yb << 1) == 0  # +-0
    ok = (yb > 0) & (yb < 0x7FF0000000000000)  # positive and finite
    tmp = (yb if ok else 0x3FF0000000000000) - _SQRT_HALF_BITS
    e = tmp >> 52
    m = _jit.f64_from_bits((yb if ok else 0x3FF0000000000000) - (e << 52))
    s = (m - 1.0) / (m + 1.0)
    z = s * s
    lg = s * (_A1 + z * (_A3 + z * (_A5 + z * (_A7 + z * (_A9 + z * _A11)))))
    lg = lg + np.float64(e)
    lg = -_INF if zero else lg
    lg = _INF if yb == 0x7FF0000000000000 else lg
    t = np.float64(w) * lg  # IEEE: w = 0 is multiplied out before it gets here
    # 2^t = 2^k 2^f, k = round(t) by the shifter, f = t - k exact; t outside (-160, 130)
    # computes the same as its end, which float32 rounds to 0 or +inf all the same.
    tc = t if (t > -160.0) & (t < 130.0) else (130.0 if t >= 130.0 else -160.0)
    tt = tc + _SHIFTER
    k = _jit.f64_bits(tt) - _SHIFTER_BITS
    f = tc - (tt - _SHIFTER)
    p = _E7 + f * _E8
    p = _E6 + f * p
    p = _E5 + f * p
    p = _E4 + f * p
    p = _E3 + f * p
    p = _E2 + f * p
    p = _E1 + f * p
    p = _E0 + f * p
    r = np.float32(p * _jit.f64_from_bits((k + 1023) << 52))
    nan = (t != t) | (yb > 0x7FF0000000000000) | ((yb < 0) & ~zero)  # NaN, y < 0
    return np.float32(_NAN) if nan else r


def _exp2_32(x: np.float32) -> np.float32:
    _jit.always_inline()
    return np.float32(_jit.exp2_64(np.float64(x)))


def _log2_32(x: np.float32) -> np.float32:
    _jit.always_inline()
    return np.float32(_jit.log2_64(np.float64(x)))


# --------------------------------------------------------------------------------------------
# The numba objects, built on first access.
# --------------------------------------------------------------------------------------------

_IMPLEMENTATIONS: dict[str, tuple[Any, str]] = {
    "exp2_64": (_exp2_64, "float64(float64)"),
    "log2_64": (_log2_64, "float64(float64)"),
    "pow_64": (_pow_64, "float64(float64, float64)"),
    "pow_64_zero_rule": (_pow_64_zero_rule, "float64(float64, float64)"),
    "pow_32": (_pow_32, "float32(float32, float32)"),
    "exp2_32": (_exp2_32, "float32(float32)"),
    "log2_32": (_log2_32, "float32(float32)"),
}
_BIT_CASTS = ("f64_bits", "f64_from_bits", "f32_bits", "f32_from_bits")
_INTRINSICS = (*_BIT_CASTS, "always_inline", "vectorize_loop")
_DUFUNCS: dict[str, Any] = {}
_UFUNCS: dict[str, np.ufunc] = {}


def _intrinsics() -> dict[str, Any]:
    """The four bit casts, as numba intrinsics (numba has no ``.view`` on scalars). The
    ``*_from_bits`` casts take a signed or unsigned integer of the float's width."""
    from numba.core import types
    from numba.extending import intrinsic

    def cast(name: str, src: Any, dst: Any) -> Any:
        def typer(typingctx: Any, x: Any) -> Any:
            ok = x == src if isinstance(src, types.Float) else (
                isinstance(x, types.Integer) and x.bitwidth == src.bitwidth)
            if not ok:
                return None  # numba reports the call as having no matching signature

            def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
                return builder.bitcast(args[0], context.get_value_type(dst))

            return dst(x), codegen

        typer.__name__ = name
        return intrinsic(typer)

    @intrinsic
    def always_inline(typingctx: Any) -> Any:
        # Marks the function that calls it for LLVM's always-inliner: the log2 body is past
        # LLVM's default inlining threshold, and a loop that keeps a call cannot vectorise.
        def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
            builder.function.attributes.add("alwaysinline")
            return context.get_dummy_value()

        return types.none(), codegen

    @intrinsic
    def vectorize_loop(typingctx: Any) -> Any:
        # Called as the last statement of a loop body, asks LLVM to vectorise that loop
        # whatever its cost model says (``llvm.loop.vectorize.enable`` on the back edge), 8
        # lanes wide. The back edge is the branch numba ends the current block
        # with, after this call: the block is told to tag it when it is set (`_BackEdge`).
        def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
            assert not builder.block.is_terminated
            builder.block.__class__ = _back_edge_block()
            return context.get_dummy_value()

        return types.none(), codegen

    return {
        "always_inline": always_inline,
        "vectorize_loop": vectorize_loop,
        "f64_bits": cast("f64_bits", types.float64, types.int64),
        "f64_from_bits": cast("f64_from_bits", types.int64, types.float64),
        "f32_bits": cast("f32_bits", types.float32, types.int32),
        "f32_from_bits": cast("f32_from_bits", types.int32, types.float32),
    }


_BACK_EDGE: list[type] = []


def _back_edge_block() -> type:
    """An llvmlite ``Block`` whose terminator, when set, gets the loop metadata
    ``llvm.loop.vectorize.enable`` (for `vectorize_loop`; made once, on first use)."""
    if not _BACK_EDGE:
        from llvmlite import ir

        class _BackEdge(ir.Block):
            @property
            def terminator(self) -> Any:
                return self.__dict__.get("_terminator")

            @terminator.setter
            def terminator(self, term: Any) -> None:
                self.__dict__["_terminator"] = term
                if term is not None:
                    module = self.parent.module
                    # 8 lanes: two AVX2 vectors of float64 per value, which gives the long
                    # dependent chains of exp2/log2 (Horner, double-double sums) a second one
                    # to overlap with. Measured on Zen 3, against the cost model's 4: a loop
                    # of pow_64_zero_rule 14.7 -> 10.7 ns per element, exp2_64 4.2 -> 4.1;
                    # spec's lecture kernel at power 32 0.82-0.90x the time, exact's 0.92;
                    # 16 lanes were slower (spills), and an interleave count, which does the
                    # same in a plain loop, LLVM ignored in the kernels. Same operations in
                    # each lane, same bits.
                    options = [module.add_metadata([ir.MetaDataString(module, key), value])
                               for key, value in (
                                   ("llvm.loop.vectorize.enable", ir.IntType(1)(1)),
                                   ("llvm.loop.vectorize.width", ir.IntType(32)(8)))]
                    # A loop's ID is a node whose first operand is itself: made with a
                    # stand-in operand unique in the module (add_metadata shares equal
                    # nodes), then pointed at itself.
                    stand_in = ir.MetaDataString(module, f"vpasm.loop.{len(module.metadata)}")
                    loop_id = module.add_metadata([stand_in, *options])
                    loop_id.operands = (loop_id, *options)
                    term.set_metadata("llvm.loop", loop_id)

        _BACK_EDGE.append(_BackEdge)
    return _BACK_EDGE[0]


def _lock() -> Any:
    """numba's own compiler lock (reentrant). Our objects are built under it, not under a lock
    of ours: a kernel compiling in another thread holds numba's lock when it resolves
    ``fmath.exp2_64``, and a second lock taken in the other order could deadlock."""
    from numba.core.compiler_lock import global_compiler_lock

    return global_compiler_lock


def _build(name: str) -> Any:
    """The numba object ``name``, made on first request (a function's callees are made as
    numba resolves them while compiling it)."""
    names = globals()
    with _lock():
        if name not in names:
            if name in _INTRINSICS:
                names.update(_intrinsics())
                # Let the typing context see them now, even in the middle of a compilation
                # (a kernel that is the first to reach them): numba loads new typing
                # registrations only when a compilation starts.
                from numba.core.registry import cpu_target

                cpu_target.typing_context.refresh()
            else:
                import numba

                _build("always_inline")  # the intrinsics before any function that uses them
                py, signature = _IMPLEMENTATIONS[name]
                # The one signature, compiled now (or loaded from numba's disk cache); other
                # argument types are converted to it. fastmath stays off: no FMA contraction,
                # no reassociation. error_model="numpy" as the policies' and the kernels' own:
                # pow_32's division (by m + 1 >= 1.7, never 0) then carries no ZeroDivisionError
                # branch, which inlined into a loop is an early exit the vectoriser refuses.
                names[name] = numba.njit(signature, cache=True, nogil=True, fastmath=False,
                                         error_model="numpy")(py)
        return names[name]


def ufunc(name: str) -> np.ufunc:
    """The NumPy ufunc of ``name`` (``exp2_64``, ``log2_64``, ``pow_64``, ``pow_64_zero_rule``,
    ``exp2_32``, ``log2_32``): ``numba.vectorize`` of the same Python source as the njit
    function, for its one signature; made on first request (the element function comes from
    numba's disk cache when it is there; the loop around it is rebuilt, ~50 ms)."""
    made = _UFUNCS.get(name)
    if made is not None:
        return made
    if name not in _IMPLEMENTATIONS:
        raise KeyError(f"no fmath function {name!r}")
    import numba

    py, signature = _IMPLEMENTATIONS[name]
    with _lock():
        if name not in _UFUNCS:
            _build("always_inline")
            dufunc = numba.vectorize([signature], cache=True, nopython=True,
                                     fastmath=False)(py)
            # numba wraps the ufunc in a DUFunc (which could compile more loops, and costs
            # ~0.5 us more per call): hand out the plain ufunc, and keep its owner (and so
            # the machine code) alive for good.
            _DUFUNCS[name] = dufunc
            _UFUNCS[name] = dufunc.ufunc
        return _UFUNCS[name]


def __getattr__(name: str) -> Any:
    if name in _IMPLEMENTATIONS or name in _INTRINSICS:
        return _build(name)
    if name.endswith("_ufunc") and name[: -len("_ufunc")] in _IMPLEMENTATIONS:
        return ufunc(name[: -len("_ufunc")])
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted({*globals(), *_IMPLEMENTATIONS, *_INTRINSICS,
                   *(f"{n}_ufunc" for n in _IMPLEMENTATIONS)})
