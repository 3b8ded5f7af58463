#!/usr/bin/env python3
"""Regenerate the conformance vectors of this folder: ``python spec/conformance/make_vectors.py``.

Every expected value is computed here by an oracle written from the rules of NV_vertex_program
(§2.14.1.10 instruction semantics, §2.14.1.11 floating point) and NV_vertex_program1_1, plus the
decisions that ``spec/ISA.md`` records where the extension is silent. The oracle uses only the
standard library and never imports vpasm. (It is a second statement of every instruction,
beside `vpasm.asm.semantics`, on purpose: vectors derived from the code they test would test
nothing.) How it computes:

* every sum and product is formed exactly with ``fractions.Fraction`` and then rounded by
  `round_binary` (toward zero for ``spec``, to nearest-even with gradual underflow for ``fast``);
* RSQ, EXP, LOG and LIT results are computed with ``decimal`` at 90 significant digits and then
  rounded to the nearest float32 by `nearest`, which refuses (raises) when the true value lies
  too close to a rounding midpoint for the answer to be certain;
* the ``exact`` policy is Python's own IEEE double arithmetic (correctly rounded +, *, /, sqrt)
  with the spec's semantic rules on top (``0 * x = +0``, canonical +NaN, total order).

Where a policy's answer is not defined to the bit (``fast``'s library exp2/log2/pow of an
irrational result, the sign of ``np.minimum(-0, +0)``, ``exact``'s float64 exp2/log2/pow), the
component is written as ``null``: the vector does not pin it.

Value tokens: ``"0x3f800000"`` is a float32 bit pattern (for ``exact`` it stands for the same
value widened to float64), ``"0x3ff0000000000000"`` a float64 bit pattern (``exact`` only),
``"nan"`` any NaN (``fast`` only), ``null`` not pinned.
"""

from __future__ import annotations

import json
import math
import struct
from collections.abc import Callable, Iterable
from decimal import Context, Decimal
from fractions import Fraction
from pathlib import Path
from typing import Any

HERE = Path(__file__).resolve().parent
POLICIES = ("spec", "fast", "exact")

# ---------------------------------------------------------------------------------------------
# Bits


def f32(bits: int) -> float:
    """The float32 with these bits, as a Python float (exact; a quiet NaN keeps sign and
    payload)."""
    return float(struct.unpack("<f", struct.pack("<I", bits))[0])


def bits32(x: float) -> int:
    return int(struct.unpack("<I", struct.pack("<f", x))[0])


def bits64(x: float) -> int:
    return int(struct.unpack("<Q", struct.pack("<d", x))[0])


def from64(bits: int) -> float:
    return float(struct.unpack("<d", struct.pack("<Q", bits))[0])


def signbit(x: float) -> bool:
    return bits64(x) >> 63 == 1


def flip(x: float) -> float:
    """Negation as the machine does it: the sign bit flips (zeros and NaNs included)."""
    return from64(bits64(x) ^ (1 << 63))


def is_f32(x: float) -> bool:
    try:
        b = bits32(x)
    except OverflowError:
        return False
    return bits64(f32(b)) == bits64(x)


def f32v(x: float) -> float:
    """The float32 nearest to a Python float literal."""
    return f32(bits32(x))


INF = math.inf
HUGE = f32v(1e30)
FLT_MAX = f32(0x7F7FFFFF)
FLT_MIN = 2.0**-126
CANON = f32(0x7FC00000)  # the +NaN that spec and exact produce
ANY_NAN = float("nan")  # fast: some NaN, bits not pinned
NEG_NAN = f32(0xFFC00000)
NAN_PAYLOAD = f32(0x7FC00123)  # a quiet NaN with a payload
DENORM = f32(0x00000001)  # 2^-149
NEG_DENORM = f32(0x80000001)
BIG_DENORM = f32(0x007FFFFF)
NEG_BIG_DENORM = f32(0x807FFFFF)
LIT_MAX = 128.0 - 1.0 / 256.0  # §2.14.1.10.17: 128 - epsilon, epsilon = 1/256
RCC_HI, RCC_LO = 2.0**64, 2.0**-64  # NV_vertex_program1_1 §2.14.1.10.19
EXACT_FRAC_MAX = 1.0 - 2.0**-53  # exact: EXP's fraction kept below 1


def ftz(x: float) -> float:
    """§2.14.1.11: a denormal is treated as a zero of the same sign."""
    if x != 0 and abs(x) < FLT_MIN:
        return -0.0 if signbit(x) else 0.0
    return x


# ---------------------------------------------------------------------------------------------
# Exact rounding

TWO = Fraction(2)


def round_binary(q: Fraction, mode: str, p: int = 24, emin: int = -126, emax: int = 127) -> float:
    """Round a nonzero rational to a binary format with a p-bit significand: ``"rz"`` toward
    zero (overflow gives the largest finite value), ``"rn"`` to nearest, ties to even (overflow
    gives Inf). Results below 2^emin are gradual-underflow values; callers flush them."""
    if q == 0:
        raise ValueError("round_binary needs a nonzero value")
    neg = q < 0
    m = -q if neg else q
    e = m.numerator.bit_length() - m.denominator.bit_length()
    if TWO**e > m:
        e -= 1
    quantum = TWO ** (max(e, emin) - p + 1)
    n = m / quantum
    k = n.numerator // n.denominator
    rest = n - k
    if mode == "rn" and (rest > Fraction(1, 2) or (rest == Fraction(1, 2) and k % 2 == 1)):
        k += 1
    elif mode not in ("rn", "rz"):
        raise ValueError(mode)
    v = k * quantum
    top = (TWO**p - 1) * TWO ** (emax - p + 1)
    r = (INF if mode == "rn" else float(top)) if v > top else float(v)
    return -r if neg else r


def rn32(q: Fraction) -> float:
    return 0.0 if q == 0 else round_binary(q, "rn")


def rz32(q: Fraction) -> float:
    return 0.0 if q == 0 else round_binary(q, "rz")


# Transcendentals at 90 digits: far more than any float32 or float64 rounding needs.
CTX = Context(prec=90)
LN2 = CTX.ln(Decimal(2))
EPS = Fraction(1, 10**60)


def nearest(d: Decimal, p: int = 24, emin: int = -126, emax: int = 127) -> float:
    """The float nearest to the real number that ``d`` approximates. Raises if the real value
    could lie on the other side of a rounding midpoint (then the inputs must be changed)."""
    q = Fraction(d)
    if q == 0:
        return 0.0
    lo = round_binary(q * (1 - EPS), "rn", p, emin, emax)
    hi = round_binary(q * (1 + EPS), "rn", p, emin, emax)
    if bits64(lo) != bits64(hi):
        raise ArithmeticError(f"{d} is too close to a rounding midpoint")
    return lo


def on_grid(d: Decimal, p: int = 24, emin: int = -126, emax: int = 127) -> float | None:
    """The value if the real number ``d`` approximates is exactly representable (any sane
    library then returns it), else None."""
    v = nearest(d, p, emin, emax)
    if math.isinf(v) or v == 0:
        return None
    return v if abs(Fraction(d) - Fraction(v)) <= EPS * abs(Fraction(v)) else None


def d_exp2(y: float) -> Decimal:
    return CTX.exp(CTX.multiply(Decimal(y), LN2))


def d_log2(x: float) -> Decimal:
    return CTX.divide(CTX.ln(Decimal(x)), LN2)


def d_pow(y: float, w: float) -> Decimal:
    return CTX.exp(CTX.multiply(Decimal(w), CTX.ln(Decimal(y))))


def d_rsqrt(a: float) -> Decimal:
    return CTX.divide(Decimal(1), CTX.sqrt(Decimal(a)))


def d_sqrt(a: float) -> Decimal:
    return CTX.sqrt(Decimal(a))


def exponent(a: float) -> int:
    """floor(log2 a) of a positive finite value, exactly."""
    q = Fraction(a)
    e = q.numerator.bit_length() - q.denominator.bit_length()
    return e - 1 if TWO**e > q else e


def is_pow2(a: float) -> bool:
    return a > 0 and Fraction(a) == TWO ** exponent(a)


def order_key(x: float) -> tuple[int, float, int]:
    """§2.14.1.11 order for SLT/SGE: -NaN < -Inf < ... < -0 < +0 < ... < +Inf < +NaN; NaNs of
    one sign are equal to each other (a decision, see ISA.md)."""
    if math.isnan(x):
        return (-1, 0.0, 0) if signbit(x) else (1, 0.0, 0)
    return (0, x, 0 if signbit(x) else 1)


def ffloor(t: float) -> float:
    """IEEE floor of a finite value, keeping the sign of zero (floor(-0) = -0)."""
    f = math.floor(t)
    return -0.0 if f == 0 and signbit(t) else float(f)


def rcc_clamp(u: float) -> float:
    if math.isnan(u):
        return u
    mag = min(max(abs(u), RCC_LO), RCC_HI)
    return -mag if signbit(u) else mag


def lit_clamp(x: float, y: float, w: float) -> tuple[float, float, float]:
    """The clamps of the LIT RTL with IEEE comparisons (a NaN passes them); y comes back as |y|
    (LOG takes the absolute value, so -0 acts as +0)."""
    if w < -LIT_MAX:
        w = -LIT_MAX
    elif w > LIT_MAX:
        w = LIT_MAX
    if x < 0:
        x = 0.0
    if y < 0:
        y = 0.0
    return x, abs(y), w


# ---------------------------------------------------------------------------------------------
# The three policies


class Spec:
    """float32 per §2.14.1.11: round toward zero, denormals flushed, 0*x = +0, +NaN."""

    name = "spec"

    def cond(self, x: float) -> float:
        return ftz(x)

    def neg(self, x: float) -> float:
        return flip(x)

    def add(self, a: float, b: float) -> float:
        a, b = ftz(a), ftz(b)
        if math.isnan(a) or math.isnan(b):
            return CANON
        if math.isinf(a) or math.isinf(b):
            if math.isinf(a) and math.isinf(b) and signbit(a) != signbit(b):
                return CANON
            return a if math.isinf(a) else b
        s = Fraction(a) + Fraction(b)
        if s == 0:  # round toward zero: an exact zero sum is -0 only for -0 + -0
            return -0.0 if signbit(a) and signbit(b) else 0.0
        return ftz(round_binary(s, "rz"))

    def sub(self, a: float, b: float) -> float:
        return self.add(a, self.neg(b))

    def mul(self, a: float, b: float) -> float:
        a, b = ftz(a), ftz(b)
        if a == 0 or b == 0:  # (+-)0 times anything, Inf and NaN included, is +0
            return 0.0
        if math.isnan(a) or math.isnan(b):
            return CANON
        if math.isinf(a) or math.isinf(b):
            return -INF if signbit(a) != signbit(b) else INF
        return ftz(round_binary(Fraction(a) * Fraction(b), "rz"))

    def mad(self, a: float, b: float, c: float) -> float:
        return self.add(self.mul(a, b), c)  # not fused: the product is rounded first

    def dot(self, t: Iterable[float], u: Iterable[float], bare: float | None = None) -> float:
        terms = [self.mul(x, y) for x, y in zip(t, u, strict=True)]
        if bare is not None:
            terms.append(bare)
        acc = terms[0]
        for v in terms[1:]:
            acc = self.add(acc, v)
        return acc

    def min(self, a: float, b: float) -> float | None:
        a, b = ftz(a), ftz(b)
        if math.isnan(a) or math.isnan(b):
            return CANON
        return a if a < b else b

    def max(self, a: float, b: float) -> float | None:
        a, b = ftz(a), ftz(b)
        if math.isnan(a) or math.isnan(b):
            return CANON
        return a if a >= b else b

    def _in(self, t: float) -> float:
        """An operand as an operation sees it: spec flushes denormals (fast, exact keep them)."""
        return ftz(t)

    def slt(self, a: float, b: float) -> float:
        return 1.0 if order_key(self._in(a)) < order_key(self._in(b)) else 0.0

    def sge(self, a: float, b: float) -> float:
        return 1.0 if order_key(self._in(a)) >= order_key(self._in(b)) else 0.0

    def abs(self, t: float) -> float:
        t = ftz(t)
        if math.isnan(t):
            return CANON
        return t if t >= 0 else flip(t)  # ABS(-0) = -0 per the RTL

    def rcp(self, t: float) -> float:
        t = ftz(t)
        if math.isnan(t):
            return CANON
        if t == 1.0:
            return 1.0
        if t == 0:
            return -INF if signbit(t) else INF
        if math.isinf(t):
            return -0.0 if signbit(t) else 0.0
        return ftz(rn32(1 / Fraction(t)))

    def rsq(self, t: float) -> float:
        a = abs(ftz(t))
        if math.isnan(a):
            return CANON
        if a == 0:
            return INF
        if math.isinf(a):
            return 0.0
        return ftz(nearest(d_rsqrt(a)))

    def rcc(self, t: float) -> float:
        return rcc_clamp(self.rcp(t))

    def floor(self, t: float) -> float:
        return ffloor(self._in(t))

    def arl(self, t: float) -> int | None:
        """A0.x, or None when it is so large (or NaN) that every relative read is out of range."""
        t = self._in(t)
        if math.isnan(t) or math.isinf(t):
            return None
        return math.floor(t)

    def exp(self, t: float) -> tuple[float, float, float, float]:
        t = ftz(t)
        if math.isnan(t):
            return CANON, CANON, CANON, 1.0
        if t == -INF:
            return 0.0, 0.0, 0.0, 1.0
        if t == INF:
            return INF, 0.0, INF, 1.0
        fl = ffloor(t)
        if fl < -126:  # 2^floor(t) would be a denormal: flushed, so it underflows
            return 0.0, 0.0, 0.0, 1.0
        if fl > 127:
            return INF, 0.0, INF, 1.0
        qx = 2.0 ** int(fl)
        qy = self.sub(t, fl)
        appx = nearest(d_exp2(qy))
        qz = rn32(Fraction(qx) * Fraction(appx))
        return qx, qy, qz, 1.0

    def log(self, t: float) -> tuple[float, float, float, float]:
        a = abs(ftz(t))
        if math.isnan(a):
            return CANON, CANON, CANON, 1.0
        if a == 0:
            return -INF, 1.0, -INF, 1.0
        if math.isinf(a):
            return INF, 1.0, INF, 1.0
        e = exponent(a)
        return float(e), float(Fraction(a) / TWO**e), nearest(d_log2(a)), 1.0

    def lit(self, t: tuple[float, ...]) -> tuple[float, float, float, float]:
        x, y, w = lit_clamp(ftz(t[0]), ftz(t[1]), ftz(t[3]))
        ly = CANON if math.isnan(x) else x
        if not x > 0:
            return 1.0, ly, 0.0, 1.0
        if w == 0 or y == 1:  # 0 * anything = 0, so EXP(0) = 1
            return 1.0, ly, 1.0, 1.0
        if math.isnan(y) or math.isnan(w):
            return 1.0, ly, CANON, 1.0
        if y == 0:
            return 1.0, ly, 0.0 if w > 0 else INF, 1.0
        if math.isinf(y):
            return 1.0, ly, INF if w > 0 else 0.0, 1.0
        return 1.0, ly, ftz(nearest(d_pow(y, w))), 1.0

    def dst(self, t: tuple[float, ...], u: tuple[float, ...]) -> tuple[float, ...]:
        return 1.0, self.mul(t[1], u[1]), t[2], u[3]


class Fast(Spec):
    """Plain IEEE float32: round to nearest even, gradual underflow, IEEE 0*Inf, NaN unpinned,
    IEEE comparisons, np.minimum/np.maximum semantics. Library transcendentals are pinned only
    where the true result is exactly representable."""

    name = "fast"

    def cond(self, x: float) -> float:
        return x

    def _in(self, t: float) -> float:
        return t

    def add(self, a: float, b: float) -> float:
        if math.isnan(a) or math.isnan(b):
            return ANY_NAN
        if math.isinf(a) or math.isinf(b):
            if math.isinf(a) and math.isinf(b) and signbit(a) != signbit(b):
                return ANY_NAN
            return a if math.isinf(a) else b
        s = Fraction(a) + Fraction(b)
        if s == 0:
            return -0.0 if signbit(a) and signbit(b) else 0.0
        return round_binary(s, "rn")

    def mul(self, a: float, b: float) -> float:
        if math.isnan(a) or math.isnan(b):
            return ANY_NAN
        neg = signbit(a) != signbit(b)
        if math.isinf(a) or math.isinf(b):
            if a == 0 or b == 0:
                return ANY_NAN
            return -INF if neg else INF
        if a == 0 or b == 0:
            return -0.0 if neg else 0.0
        return round_binary(Fraction(a) * Fraction(b), "rn")

    def min(self, a: float, b: float) -> float | None:
        if math.isnan(a) or math.isnan(b):
            return ANY_NAN
        if a == 0 and b == 0 and signbit(a) != signbit(b):
            return None  # np.minimum leaves the sign of this zero unspecified
        return a if a < b else b

    def max(self, a: float, b: float) -> float | None:
        if math.isnan(a) or math.isnan(b):
            return ANY_NAN
        if a == 0 and b == 0 and signbit(a) != signbit(b):
            return None
        return a if a > b else b

    def slt(self, a: float, b: float) -> float:
        return 1.0 if a < b else 0.0

    def sge(self, a: float, b: float) -> float:
        return 1.0 if a >= b else 0.0

    def abs(self, t: float) -> float:
        return ANY_NAN if math.isnan(t) else abs(t)  # np.abs clears the sign of -0

    def rcp(self, t: float) -> float:
        if math.isnan(t):
            return ANY_NAN
        if t == 0:
            return -INF if signbit(t) else INF
        if math.isinf(t):
            return -0.0 if signbit(t) else 0.0
        return round_binary(1 / Fraction(t), "rn")

    def rsq(self, t: float) -> float:
        a = abs(t)
        if math.isnan(a):
            return ANY_NAN
        if a == 0:
            return INF
        if math.isinf(a):
            return 0.0
        root = nearest(d_sqrt(a), emin=-126)  # IEEE sqrt, correctly rounded
        return round_binary(1 / Fraction(root), "rn")

    def exp(self, t: float) -> tuple[Any, ...]:
        if math.isnan(t):
            return ANY_NAN, ANY_NAN, ANY_NAN, 1.0
        if t == -INF:
            return 0.0, 0.0, 0.0, 1.0
        if t == INF:
            return INF, 0.0, INF, 1.0
        fl = ffloor(t)
        if fl < -149:  # 2^floor(t) underflows to 0 even with gradual underflow
            if fl > -152:
                raise ValueError("keep fast EXP inputs away from the 2^-150 rounding tie")
            return 0.0, 0.0, 0.0, 1.0
        if fl > 127:
            return INF, 0.0, INF, 1.0
        qx = float(TWO ** int(fl))
        qy = self.add(t, flip(fl))
        if qy == 0:
            qz: float | None = qx
        elif qy == 1.0:  # t - floor(t) rounded up to 1 (a tiny negative t)
            qz = round_binary(Fraction(qx) * 2, "rn")
        else:
            qz = None  # the library's float32 exp2 of a fraction: not pinned
        return qx, qy, qz, 1.0

    def log(self, t: float) -> tuple[Any, ...]:
        a = abs(t)
        if math.isnan(a):
            return ANY_NAN, ANY_NAN, ANY_NAN, 1.0
        if a == 0:
            return -INF, 1.0, -INF, 1.0
        if math.isinf(a):
            return INF, 1.0, INF, 1.0
        e = exponent(a)  # denormals kept: exponents down to -149
        qz = float(e) if is_pow2(a) else None
        return float(e), float(Fraction(a) / TWO**e), qz, 1.0

    def lit(self, t: tuple[float, ...]) -> tuple[Any, ...]:
        """Only what every float32 evaluation of the power gives, C99 ``powf(y, w)`` and the
        spec's formula ``exp2(w * log2(y))`` alike (the latter without the 0*x rule)."""
        x, y, w = lit_clamp(t[0], t[1], t[3])
        ly = ANY_NAN if math.isnan(x) else x
        if not x > 0:
            return 1.0, ly, 0.0, 1.0
        if w == 0:  # y^0 = 1 for every y (§2.14.1.10.17), NaN included
            return 1.0, ly, 1.0, 1.0
        if math.isnan(w):  # powf(1, NaN) = 1, but exp2(NaN * log2(1)) = NaN: not pinned
            return 1.0, ly, (None if y == 1 else ANY_NAN), 1.0
        if math.isnan(y):
            return 1.0, ly, ANY_NAN, 1.0
        if y == 1:
            return 1.0, ly, 1.0, 1.0
        if y == 0:
            return 1.0, ly, 0.0 if w > 0 else INF, 1.0
        if math.isinf(y):
            return 1.0, ly, INF if w > 0 else 0.0, 1.0
        if Fraction(d_pow(y, w)) > TWO**130:
            return 1.0, ly, INF, 1.0
        if is_pow2(y):  # log2(y) is an exact integer e; pinned when w * e is one too
            q = Fraction(w) * exponent(y)
            if q.denominator == 1 and -126 <= q <= 127:
                return 1.0, ly, float(TWO**q), 1.0
        return 1.0, ly, None, 1.0


class Exact(Spec):
    """float64, round to nearest, denormals kept, with the spec's semantic rules."""

    name = "exact"

    def cond(self, x: float) -> float:
        return x

    def _in(self, t: float) -> float:
        return t

    @staticmethod
    def _nan(r: float) -> float:
        return CANON if math.isnan(r) else r

    def add(self, a: float, b: float) -> float:
        return self._nan(a + b)

    def mul(self, a: float, b: float) -> float:
        if a == 0 or b == 0:
            return 0.0
        return self._nan(a * b)

    def min(self, a: float, b: float) -> float | None:
        if math.isnan(a) or math.isnan(b):
            return CANON
        return a if a < b else b

    def max(self, a: float, b: float) -> float | None:
        if math.isnan(a) or math.isnan(b):
            return CANON
        return a if a >= b else b

    def abs(self, t: float) -> float:
        if math.isnan(t):
            return CANON
        return t if t >= 0 else flip(t)

    def rcp(self, t: float) -> float:
        if math.isnan(t):
            return CANON
        if t == 0:
            return -INF if signbit(t) else INF
        return 1.0 / t

    def rsq(self, t: float) -> float:
        a = abs(t)
        if math.isnan(a):
            return CANON
        if a == 0:
            return INF
        if math.isinf(a):
            return 0.0
        return 1.0 / math.sqrt(a)

    def exp(self, t: float) -> tuple[Any, ...]:
        if math.isnan(t):
            return CANON, CANON, CANON, 1.0
        if t == -INF:
            return 0.0, 0.0, 0.0, 1.0
        if t == INF:
            return INF, 0.0, INF, 1.0
        fl = ffloor(t)
        if fl > 1023:
            return INF, 0.0, INF, 1.0
        qx = math.ldexp(1.0, int(fl))
        if qx == 0:
            return 0.0, 0.0, 0.0, 1.0
        qy = min(t - fl, EXACT_FRAC_MAX)
        return qx, qy, (qx if qy == 0 else None), 1.0

    def log(self, t: float) -> tuple[Any, ...]:
        a = abs(t)
        if math.isnan(a):
            return CANON, CANON, CANON, 1.0
        if a == 0:
            return -INF, 1.0, -INF, 1.0
        if math.isinf(a):
            return INF, 1.0, INF, 1.0
        e = exponent(a)
        qz = float(e) if is_pow2(a) else None
        return float(e), float(Fraction(a) / TWO**e), qz, 1.0

    def lit(self, t: tuple[float, ...]) -> tuple[Any, ...]:
        x, y, w = lit_clamp(t[0], t[1], t[3])
        ly = CANON if math.isnan(x) else x
        if not x > 0:
            return 1.0, ly, 0.0, 1.0
        if w == 0 or y == 1:
            return 1.0, ly, 1.0, 1.0
        if math.isnan(y) or math.isnan(w):
            return 1.0, ly, CANON, 1.0
        if y == 0:
            return 1.0, ly, 0.0 if w > 0 else INF, 1.0
        if math.isinf(y):
            return 1.0, ly, INF if w > 0 else 0.0, 1.0
        return 1.0, ly, on_grid(d_pow(y, w), 53, -1022, 1023), 1.0


ORACLES: dict[str, Spec] = {"spec": Spec(), "fast": Fast(), "exact": Exact()}

# ---------------------------------------------------------------------------------------------
# Tokens


def token(policy: str, x: float | None) -> str | None:
    if x is None:
        return None
    if policy == "fast" and math.isnan(x):
        return "nan"
    if is_f32(x):
        return f"0x{bits32(x):08x}"
    if policy != "exact":
        raise ValueError(f"{policy}: {x!r} is not a float32 value")
    return f"0x{bits64(x):016x}"


def in_token(x: float) -> str:
    if not is_f32(x):
        raise ValueError(f"input {x!r} is not a float32 value")
    return f"0x{bits32(x):08x}"


# ---------------------------------------------------------------------------------------------
# Vector builders

Vec = tuple[float, ...]
Compute = Callable[[Spec, dict[int, Vec], dict[int, Vec]], dict[str, Iterable[float | None]]]
VECTORS: dict[str, list[dict[str, Any]]] = {}
ABOUT: dict[str, str] = {}


def fill(row: Iterable[float]) -> Vec:
    """VertexAttrib{k}NV: missing y, z are 0 and a missing w is 1 (§2.14.1.1)."""
    r = list(row)
    return tuple(r + [0.0, 0.0, 0.0, 1.0][len(r):])


class _Zero(dict):  # type: ignore[type-arg]
    def __missing__(self, key: int) -> Vec:
        return (0.0, 0.0, 0.0, 0.0)


class _Unset(dict):  # type: ignore[type-arg]
    def __missing__(self, key: int) -> Vec:
        return (0.0, 0.0, 0.0, 1.0)


def add_vector(topic: str, vid: str, program: str | list[str], *, opcodes: Iterable[str],
               cite: str, why: str, compute: Compute,
               attrs: dict[int, list[Vec] | Vec] | None = None,
               consts: dict[int, Vec] | None = None,
               policies: Iterable[str] = POLICIES, decision: bool = False) -> None:
    """One run vector. ``attrs`` maps an attribute to a list of rows (per-vertex data, one row
    per vertex) or to one tuple (a current value shared by every vertex)."""
    attrs = attrs or {}
    consts = consts or {}
    rows = [len(v) for v in attrs.values() if isinstance(v, list)]
    n = rows[0] if rows else 1
    assert all(r == n for r in rows), vid
    expect: dict[str, dict[str, list[list[str | None]]]] = {}
    for policy in policies:
        o = ORACLES[policy]
        c = _Zero({k: tuple(o.cond(x) for x in fill(v)) for k, v in consts.items()})
        for i in range(n):
            v = _Unset()
            for k, data in attrs.items():
                row = data[i] if isinstance(data, list) else data
                v[k] = tuple(o.cond(x) for x in fill(row))
            for out, values in compute(o, v, c).items():
                vals = list(values)
                assert len(vals) == 4, (vid, out)
                expect.setdefault(out, {}).setdefault(policy, []).append(
                    [token(policy, x) for x in vals])
    for per in expect.values():
        for policy, table in list(per.items()):
            if all(t is None for row in table for t in row):
                del per[policy]
    vector: dict[str, Any] = {
        "id": vid, "opcodes": sorted(set(opcodes)), "cite": cite, "why": why,
        "program": program.splitlines() if isinstance(program, str) else program,
    }
    if decision:
        vector["decision"] = True
    if attrs:
        vector["attributes"] = {
            str(k): ([[in_token(x) for x in r] for r in data] if isinstance(data, list)
                     else [in_token(x) for x in data])
            for k, data in attrs.items()}
    if consts:
        vector["constants"] = {str(k): [in_token(x) for x in fill(v)] for k, v in consts.items()}
    vector["expect"] = expect
    VECTORS.setdefault(topic, []).append(vector)


def header(ops: Iterable[str]) -> str:
    return "!!VP1.1" if set(ops) & {"DPH", "RCC", "SUB", "ABS"} else "!!VP1.0"


BEN_A: Vec = (1.5, -2.0, 0.25, 3.0)  # benign lanes and a benign second vertex
BEN_B: Vec = (2.0, 3.0, -4.0, 0.5)
BEN_C: Vec = (0.5, 1.0, -1.0, 2.0)


def lanes(x: float | Vec, ben: Vec) -> Vec:
    """A case value in lane x, benign values in y, z, w (or a full 4-vector as given)."""
    return tuple(x) if isinstance(x, tuple) else (x, *ben[1:])


def binary(topic: str, op: str, name: str, a: float | Vec, b: float | Vec, *, cite: str,
           why: str, fn: Callable[[Spec, Vec, Vec], Iterable[float | None]],
           variants: Iterable[str] = ("attr", "const", "mixed"), **kw: Any) -> None:
    a4, b4 = lanes(a, BEN_A), lanes(b, BEN_B)
    h = header([op])
    for var in variants:
        if var == "attr":  # per-vertex operands (two vertices: the case and a benign one)
            prog = [h, "MOV R0, v[0];", f"{op} o[HPOS], R0, v[1];", "END"]
            add_vector(topic, f"{topic}.{name}.attr", prog, opcodes=[op], cite=cite, why=why,
                       attrs={0: [a4, BEN_A], 1: [b4, BEN_B]},
                       compute=lambda o, v, c: {"HPOS": fn(o, v[0], v[1])}, **kw)
        elif var == "const":  # every operand a program parameter (folded when compiled)
            prog = [h, "MOV R0, c[0];", f"{op} o[HPOS], R0, c[1];", "END"]
            add_vector(topic, f"{topic}.{name}.const", prog, opcodes=[op], cite=cite, why=why,
                       consts={0: a4, 1: b4},
                       compute=lambda o, v, c: {"HPOS": fn(o, c[0], c[1])}, **kw)
        else:  # a per-vertex operand with a program parameter
            prog = [h, f"{op} o[HPOS], v[0], c[7];", "END"]
            add_vector(topic, f"{topic}.{name}.mixed", prog, opcodes=[op], cite=cite, why=why,
                       attrs={0: [a4, BEN_A]}, consts={7: b4},
                       compute=lambda o, v, c: {"HPOS": fn(o, v[0], c[7])}, **kw)


def componentwise(method: str) -> Callable[[Spec, Vec, Vec], Iterable[float | None]]:
    return lambda o, t, u: [getattr(o, method)(x, y) for x, y in zip(t, u, strict=True)]


def scalar(topic: str, op: str, name: str, t: float, *, cite: str, why: str,
           fn: Callable[[Spec, float], Iterable[float | None]], benign: float = 2.0,
           variants: Iterable[str] = ("attr", "const"), **kw: Any) -> None:
    h = header([op])
    for var in variants:
        if var == "attr":
            prog = [h, f"{op} o[HPOS], v[0].x;", "END"]
            add_vector(topic, f"{topic}.{name}.attr", prog, opcodes=[op], cite=cite, why=why,
                       attrs={0: [(t, 0.5, -3.0, 7.0), (benign, t, t, t)]},
                       compute=lambda o, v, c: {"HPOS": fn(o, v[0][0])}, **kw)
        else:
            prog = [h, f"{op} o[HPOS], c[3].z;", "END"]
            add_vector(topic, f"{topic}.{name}.const", prog, opcodes=[op], cite=cite, why=why,
                       consts={3: (9.0, -9.0, t, 0.5)},
                       compute=lambda o, v, c: {"HPOS": fn(o, c[3][2])}, **kw)


def unary(topic: str, op: str, name: str, t: Vec, *, cite: str, why: str,
          fn: Callable[[Spec, Vec], Iterable[float | None]], benign: Vec = BEN_A,
          variants: Iterable[str] = ("attr", "const"), **kw: Any) -> None:
    h = header([op])
    for var in variants:
        if var == "attr":
            prog = [h, f"{op} o[HPOS], v[0];", "END"]
            add_vector(topic, f"{topic}.{name}.attr", prog, opcodes=[op], cite=cite, why=why,
                       attrs={0: [t, benign]},
                       compute=lambda o, v, c: {"HPOS": fn(o, v[0])}, **kw)
        else:
            prog = [h, f"{op} o[HPOS], c[0];", "END"]
            add_vector(topic, f"{topic}.{name}.const", prog, opcodes=[op], cite=cite, why=why,
                       consts={0: t}, compute=lambda o, v, c: {"HPOS": fn(o, c[0])}, **kw)


def splat(x: float | None) -> list[float | None]:
    return [x, x, x, x]


# ---------------------------------------------------------------------------------------------
# Topics

A = "§2.14.1.11"


def rz_square_case() -> float:
    """The first float32 from 1.1f up whose square rounds differently toward zero and to
    nearest."""
    return next(f32(b) for b in range(0x3F8CCCCD, 0x3F8CCD00)
                if rz32(Fraction(f32(b)) ** 2) != rn32(Fraction(f32(b)) ** 2))


def arith() -> None:
    t = "arith"
    ABOUT[t] = ("ADD, SUB, MUL, MAD: round toward zero, the 0*x rule, flushing, overflow, NaN "
                "(§2.14.1.10.3-5, NV_vertex_program1_1 §2.14.1.10.20, §2.14.1.11)")
    x25 = 3 * 2.0**-25  # 1 + 3*2^-25 lies 3/4 of an ulp above 1
    add = componentwise("add")
    cases_add = [
        ("simple", 1.0, 2.0, "1 + 2 = 3 under every policy"),
        ("rz_up", 1.0, x25, "1 + 3*2^-25: toward zero gives 1.0, to nearest 1 + 2^-23"),
        ("rz_down", -1.0, -x25, "-1 - 3*2^-25: toward zero gives -1.0, to nearest -(1 + 2^-23)"),
        ("cancel", 1.0, -1.0, "x + (-x) is +0 when rounding toward zero or to nearest"),
        ("neg_zeros", -0.0, -0.0, "-0 + -0 = -0"),
        ("mixed_zeros", -0.0, 0.0, "-0 + +0 = +0 (IEEE zero-sum sign; '0.0 + x = x' of "
         "§2.14.1.11 read as equality of values)"),
        ("overflow", FLT_MAX, FLT_MAX, "FLT_MAX + FLT_MAX: toward zero stays FLT_MAX, to "
         "nearest overflows to +Inf, float64 holds 2*FLT_MAX"),
        ("overflow_neg", -FLT_MAX, -FLT_MAX, "-FLT_MAX - FLT_MAX: toward zero gives -FLT_MAX"),
        ("inf_minus_inf", INF, -INF, "+Inf + -Inf is NaN: +NaN under spec and exact"),
        ("inf_plus_one", INF, 1.0, "+Inf + 1 = +Inf"),
        ("zero_plus_neg_inf", 0.0, -INF, "0 + x = x for x = -Inf"),
        ("nan", NAN_PAYLOAD, 1.0, "a NaN operand gives the canonical +NaN (spec, exact)"),
        ("neg_nan", NEG_NAN, 1.0, "-NaN + 1 gives +NaN, not -NaN (spec, exact)"),
        ("denormals", DENORM, DENORM, "2^-149 + 2^-149: spec flushes both operands to 0"),
        ("denormal_operand", FLT_MIN, NEG_DENORM, "2^-126 - 2^-149: spec flushes the "
         "denormal and keeps 2^-126; the exact difference is a denormal"),
        ("denormal_result", 1.5 * FLT_MIN, -FLT_MIN, "1.5*2^-126 - 2^-126 = 2^-127 is a "
         "denormal result: spec flushes it to +0"),
        ("denormal_result_neg", FLT_MIN, -1.5 * FLT_MIN, "2^-126 - 1.5*2^-126 = -2^-127: "
         "spec flushes to -0"),
        ("to_denormal_boundary", 2.0**-125, -(FLT_MIN * (1 + 2.0**-23)), "2^-125 - (2^-126 + "
         "2^-149) = 2^-126 - 2^-149, just below the normal range: spec flushes it to +0"),
    ]
    for name, a, b, why in cases_add:
        binary(t, "ADD", f"add_{name}", a, b, cite=f"§2.14.1.10.4, {A}", why=why, fn=add,
               decision=name == "mixed_zeros")
    sub = componentwise("sub")
    cases_sub = [
        ("simple", 3.0, 1.0, "3 - 1 = 2"),
        ("self", 5.5, 5.5, "x - x = +0"),
        ("neg_zero_minus_zero", -0.0, 0.0, "-0 - +0 = -0 + -0 = -0"),
        ("zero_minus_zero", 0.0, 0.0, "+0 - +0 = +0"),
        ("rz", 1.0, -x25, "1 - (-3*2^-25): toward zero 1.0, to nearest 1 + 2^-23"),
        ("rz_tie", 1.0, 2.0**-25, "1 - 2^-25 is halfway between 1 - 2^-24 and 1: toward zero "
         "gives 1 - 2^-24, to nearest (ties to even) gives 1"),
        ("inf_minus_inf", INF, INF, "+Inf - +Inf is NaN"),
        ("overflow", FLT_MAX, -FLT_MAX, "FLT_MAX - (-FLT_MAX): spec truncates to FLT_MAX"),
    ]
    for name, a, b, why in cases_sub:
        binary(t, "SUB", f"sub_{name}", a, b, cite="NV_vertex_program1_1 §2.14.1.10.20, " + A,
               why=why, fn=sub)
    mul = componentwise("mul")
    # A product that rounding toward zero and to nearest round differently.
    a11 = rz_square_case()
    cases_mul = [
        ("simple", 2.0, 3.0, "2 * 3 = 6"),
        ("zero_inf", 0.0, INF, "0 * +Inf = +0 under spec and exact (§2.14.1.11); IEEE gives "
         "NaN"),
        ("negzero_inf", -0.0, INF, "-0 * +Inf = +0 (positive zero, §2.14.1.11)"),
        ("inf_zero", -INF, 0.0, "-Inf * 0 = +0 (the rule holds in either operand order)"),
        ("zero_nan", 0.0, NAN_PAYLOAD, "0 * NaN = +0 under spec and exact"),
        ("zero_negnan", 0.0, NEG_NAN, "0 * -NaN = +0 under spec and exact"),
        ("negzero_five", -0.0, 5.0, "-0 * 5 = +0 under spec and exact, -0 under IEEE"),
        ("one_neg_inf", 1.0, -INF, "1 * x = x for x = -Inf"),
        ("one_nan", 1.0, NEG_NAN, "1 * -NaN: a NaN result is +NaN (spec, exact)"),
        ("nan_two", NAN_PAYLOAD, 2.0, "NaN * 2 = +NaN (spec, exact)"),
        ("inf_neg_two", INF, -2.0, "+Inf * -2 = -Inf"),
        ("rz", a11, a11, f"{a11!r} squared: toward zero and to nearest differ by one ulp"),
        ("rz_neg", flip(a11), a11, f"-{a11!r} * {a11!r}: toward zero shrinks the magnitude"),
        ("overflow", FLT_MAX, 2.0, "FLT_MAX * 2: spec truncates to FLT_MAX, IEEE gives +Inf"),
        ("underflow", 2.0**-70, 2.0**-70, "2^-70 * 2^-70 = 2^-140 is a denormal result: spec "
         "flushes it to +0"),
        ("underflow_neg", -(2.0**-70), 2.0**-70, "-2^-140: spec flushes to -0"),
        ("denormal_operand", DENORM, 2.0**100, "2^-149 * 2^100: spec reads the denormal as 0, "
         "so the product is +0"),
        ("neg_denormal_operand", NEG_DENORM, 2.0**100, "-2^-149 * 2^100: the flushed operand is "
         "-0, and 0 * x = +0"),
    ]
    for name, a, b, why in cases_mul:
        binary(t, "MUL", f"mul_{name}", a, b, cite=f"§2.14.1.10.3, {A}", why=why, fn=mul)
    e12 = 1.0 + 2.0**-12
    cases_mad: list[tuple[str, Vec, Vec, Vec, str]] = [
        ("simple", (2.0, 1.5, -1.0, 0.5), (3.0, 2.0, 4.0, 8.0), (4.0, 0.0, 1.0, -4.0),
         "2*3+4 = 10 and friends"),
        ("not_fused", (e12,) * 4, (e12,) * 4, (-1.0,) * 4, "(1+2^-12)^2 - 1: the product is "
         "rounded to float32 before the add, so the 2^-24 term is lost (a fused multiply-add "
         "would keep it; exact keeps it because float64 holds the product)"),
        ("zero_inf", (0.0, -0.0, 1.0, 2.0), (INF, -INF, 1.0, 1.0), (1.0, 2.0, 3.0, 4.0),
         "0 * Inf + c = c under spec and exact"),
        ("zero_nan", (0.0, NEG_NAN, 1.0, 2.0), (NAN_PAYLOAD, 0.0, 1.0, 1.0),
         (5.0, 6.0, 0.0, 0.0), "0 * NaN + c = c under spec and exact"),
        ("signed_zero", (-0.0,) * 4, (5.0,) * 4, (-0.0,) * 4, "-0 * 5 + -0: spec and exact "
         "give +0 + -0 = +0, IEEE gives -0 + -0 = -0"),
        ("rz_add", (1.0,) * 4, (1.0,) * 4, (x25,) * 4, "1*1 + 3*2^-25: the sum is rounded "
         "toward zero"),
        ("overflowed_product", (FLT_MAX,) * 4, (2.0,) * 4, (-FLT_MAX,) * 4,
         "FLT_MAX*2 - FLT_MAX: spec truncates the product to FLT_MAX so the result is +0; IEEE "
         "gives +Inf; float64 gives FLT_MAX"),
    ]
    mad = lambda o, a, b, c: [o.mad(*abc) for abc in zip(a, b, c, strict=True)]  # noqa: E731
    for name, a4, b4, c4, why in cases_mad:
        for var, prog, kw in (
            ("attr", ["!!VP1.0", "MOV R0, v[0];", "MOV R1, v[1];",
                      "MAD o[HPOS], R0, R1, v[2];", "END"],
             {"attrs": {0: [a4, BEN_A], 1: [b4, BEN_B], 2: [c4, BEN_C]},
              "compute": lambda o, v, c: {"HPOS": mad(o, v[0], v[1], v[2])}}),
            ("const", ["!!VP1.0", "MOV R0, c[0];", "MOV R1, c[1];",
                       "MAD o[HPOS], R0, R1, c[2];", "END"],
             {"consts": {0: a4, 1: b4, 2: c4},
              "compute": lambda o, v, c: {"HPOS": mad(o, c[0], c[1], c[2])}}),
            ("mixed", ["!!VP1.0", "MOV R0, v[0];", "MAD o[HPOS], R0, c[4], v[1];", "END"],
             {"attrs": {0: [a4, BEN_A], 1: [c4, BEN_C]}, "consts": {4: b4},
              "compute": lambda o, v, c: {"HPOS": mad(o, v[0], c[4], v[1])}}),
        ):
            add_vector(t, f"{t}.mad_{name}.{var}", prog, opcodes=["MAD"],
                       cite=f"§2.14.1.10.5, {A}", why=why, decision=name == "signed_zero", **kw)


def dot() -> None:
    t = "dot"
    ABOUT[t] = ("DP3, DP4, DPH and DST: which components are read, evaluation order, 0*Inf, "
                "rounding (§2.14.1.10.8-10, NV_vertex_program1_1 §2.14.1.10.18, §2.14.1.11)")
    dp3 = lambda o, a, b: splat(o.dot(a[:3], b[:3]))  # noqa: E731
    dp4 = lambda o, a, b: splat(o.dot(a, b))  # noqa: E731
    dph = lambda o, a, b: splat(o.dot(a[:3], b[:3], b[3]))  # noqa: E731
    big = 2.0**24
    cases: list[tuple[str, str, Vec, Vec, str, Callable[..., Any]]] = [
        ("DP3", "simple", (1.0, 2.0, 3.0, NAN_PAYLOAD), (4.0, 5.0, 6.0, NEG_NAN),
         "(1,2,3).(4,5,6) = 32; the w components (NaN here) are not read", dp3),
        ("DP3", "zero_inf", (0.0, 1.0, 2.0, 0.0), (INF, 3.0, 4.0, 0.0),
         "0*Inf + 3 + 8 = 11 under spec and exact", dp3),
        ("DP3", "zero_nan", (1.0, 0.0, 2.0, 0.0), (3.0, NEG_NAN, 4.0, 0.0),
         "3 + 0*(-NaN) + 8 = 11 under spec and exact", dp3),
        ("DP3", "neg_zero_products", (-0.0, -0.0, -0.0, 1.0), (1.0, 1.0, 1.0, 1.0),
         "three -0 products: spec and exact read them as +0 (0*x = +0), IEEE sums -0", dp3),
        ("DP3", "rz", (1.0, 3 * 2.0**-25, 0.0, 0.0), (1.0, 1.0, 1.0, 1.0),
         "1 + 3*2^-25 + 0, rounded toward zero: 1.0", dp3),
        ("DP3", "nan", (1.0, 2.0, 3.0, 0.0), (NAN_PAYLOAD, 1.0, 1.0, 0.0),
         "a NaN product (1*NaN) gives +NaN", dp3),
        ("DP3", "denormal", (DENORM, 1.0, 0.0, 0.0), (2.0**120, 2.0**-30, 0.0, 0.0),
         "2^-149 * 2^120 + 2^-30: spec reads the denormal as 0", dp3),
        ("DP4", "simple", (1.0, 2.0, 3.0, 4.0), (5.0, 6.0, 7.0, 8.0), "(1,2,3,4).(5,6,7,8) = 70",
         dp4),
        ("DP4", "zero_inf_w", (1.0, 2.0, 3.0, 0.0), (1.0, 1.0, 1.0, -INF),
         "1 + 2 + 3 + 0*(-Inf) = 6 under spec and exact", dp4),
        ("DP4", "zero_nan_w", (1.0, 2.0, 3.0, NAN_PAYLOAD), (1.0, 1.0, 1.0, 0.0),
         "1 + 2 + 3 + NaN*0 = 6 under spec and exact", dp4),
        ("DP4", "left_to_right", (big, 1.0, 1.0, -big), (1.0, 1.0, 1.0, 1.0),
         "((2^24 + 1) + 1) - 2^24 evaluated left to right in float32 is 0 (each +1 is lost); "
         "pairwise or reversed orders would give 1 or 2; float64 gives 2", dp4),
        ("DP4", "overflow_then_cancel", (FLT_MAX, FLT_MAX, -FLT_MAX, 0.0), (1.0, 1.0, 1.0, 1.0),
         "FLT_MAX + FLT_MAX - FLT_MAX: spec truncates the first sum to FLT_MAX so the result "
         "is +0; IEEE overflows to +Inf; float64 gives FLT_MAX", dp4),
        ("DPH", "simple", (1.0, 2.0, 3.0, NAN_PAYLOAD), (4.0, 5.0, 6.0, 7.0),
         "4 + 10 + 18 + 7 = 39; the first source's w (NaN here) is not read", dph),
        ("DPH", "bare_w", (1.0, 0.0, 0.0, 0.0), (1.0, 0.0, 0.0, 5.0),
         "DPH adds u.w itself (t.w is taken as 1): 1 + 5 = 6, not 1", dph),
        ("DPH", "zero_inf", (0.0, 2.0, 3.0, 9.0), (INF, 1.0, 1.0, 1.0),
         "0*Inf + 2 + 3 + 1 = 6 under spec and exact", dph),
        ("DPH", "zero_nan", (2.0, NEG_NAN, 3.0, 9.0), (1.0, 0.0, 1.0, 1.0),
         "2 + (-NaN)*0 + 3 + 1 = 6 under spec and exact", dph),
        ("DPH", "inf_w", (1.0, 1.0, 1.0, 0.0), (1.0, 1.0, 1.0, INF), "3 + Inf = +Inf", dph),
        ("DPH", "rz", (1.0, 0.0, 0.0, 0.0), (1.0, 0.0, 0.0, 3 * 2.0**-25),
         "1 + 0 + 0 + 3*2^-25 rounded toward zero: 1.0", dph),
    ]
    for op, name, a4, b4, why, fn in cases:
        cite = {"DP3": "§2.14.1.10.8", "DP4": "§2.14.1.10.9",
                "DPH": "NV_vertex_program1_1 §2.14.1.10.18"}[op]
        binary(t, op, f"{op.lower()}_{name}", a4, b4, cite=f"{cite}, {A}", why=why, fn=fn)
    dst = lambda o, a, b: o.dst(a, b)  # noqa: E731
    a11 = rz_square_case()
    cases_dst = [
        ("distance", (NAN_PAYLOAD, 4.0, 4.0, NAN_PAYLOAD), (NAN_PAYLOAD, 0.5, NAN_PAYLOAD, 0.5),
         "d = 2: (NA, d*d, d*d, NA) and (NA, 1/d, NA, 1/d) give (1, d, d*d, 1/d) = "
         "(1, 2, 4, 0.5); the NA components (NaN here) are not read"),
        ("zero_distance", (0.0, 0.0, 0.0, 0.0), (INF, INF, INF, INF),
         "d = 0: d*d = 0 and RSQ(0) = +Inf, so d = 0*Inf must be 0 (the reason for the rule, "
         "§2.14.1.11): (1, 0, 0, +Inf)"),
        ("zero_nan", (1.0, NAN_PAYLOAD, 2.0, 1.0), (1.0, 0.0, 1.0, 3.0),
         "NaN * 0 in DST's y is +0 under spec and exact: (1, 0, 2, 3)"),
        ("rz", (9.0, a11, 7.0, 9.0), (9.0, a11, 9.0, -3.0), "DST's y is a product rounded "
         "toward zero"),
        ("neg_zero", (1.0, -0.0, -0.0, 1.0), (1.0, 3.0, 1.0, -0.0),
         "-0 * 3: spec and exact give +0; z and w pass through unchanged (-0, -0)"),
    ]
    for name, a4, b4, why in cases_dst:
        binary(t, "DST", f"dst_{name}", a4, b4, cite=f"§2.14.1.10.10, {A}", why=why, fn=dst)
    # The distance idiom of §2.14.1.11 through DP3, RSQ and MUL.
    def idiom(o: Spec, v: dict[int, Vec], c: dict[int, Vec]) -> dict[str, Iterable[Any]]:
        d2 = o.dot(v[0][:3], v[0][:3])
        return {"HPOS": splat(o.mul(d2, o.rsq(d2)))}

    for name, vin in (("three_four_five", (3.0, 4.0, 0.0, 0.0)), ("zero", (0.0, 0.0, 0.0, 0.0))):
        add_vector(
            t, f"{t}.distance_idiom_{name}",
            ["!!VP1.0", "DP3 R0, v[0], v[0];", "RSQ R1, R0.x;", "MUL o[HPOS], R0, R1;", "END"],
            opcodes=["DP3", "RSQ", "MUL"], cite=A,
            why="length = (d*d) * RSQ(d*d); for the zero vector 0 * Inf must give 0",
            attrs={0: [vin, BEN_A]}, compute=idiom)


def minmax() -> None:
    t = "minmax"
    ABOUT[t] = ("MIN, MAX, ABS: signed zeros, NaN, denormals (§2.14.1.10.11-12, "
                "NV_vertex_program1_1 §2.14.1.10.21; decisions in ISA.md)")
    mn, mx = componentwise("min"), componentwise("max")
    cases = [
        ("MIN", "simple", 1.0, 2.0, "MIN(1, 2) = 1", False),
        ("MIN", "neg_inf", -INF, 5.0, "MIN(-Inf, 5) = -Inf", False),
        ("MIN", "equal", 3.0, 3.0, "MIN(3, 3) = 3", False),
        ("MIN", "negzero_poszero", -0.0, 0.0, "MIN(-0, +0): (t < u) is false, so u = +0", True),
        ("MIN", "poszero_negzero", 0.0, -0.0, "MIN(+0, -0): (t < u) is false, so u = -0", True),
        ("MIN", "nan_first", NAN_PAYLOAD, 1.0, "MIN(NaN, 1) = +NaN (spec, exact)", False),
        ("MIN", "nan_second", 1.0, NAN_PAYLOAD, "MIN(1, NaN) = +NaN (spec, exact)", False),
        ("MIN", "neg_nan", NEG_NAN, 1.0, "MIN(-NaN, 1) = +NaN (spec, exact)", False),
        ("MIN", "neg_denormal", NEG_DENORM, 0.0, "MIN(-2^-149, +0): spec flushes to "
         "MIN(-0, +0) = +0; with denormals kept the result is -2^-149", True),
        ("MAX", "simple", 1.0, 2.0, "MAX(1, 2) = 2", False),
        ("MAX", "inf", INF, FLT_MAX, "MAX(+Inf, FLT_MAX) = +Inf", False),
        ("MAX", "negzero_poszero", -0.0, 0.0, "MAX(-0, +0): (t >= u) is true, so t = -0", True),
        ("MAX", "poszero_negzero", 0.0, -0.0, "MAX(+0, -0): (t >= u) is true, so t = +0", True),
        ("MAX", "nan_first", NAN_PAYLOAD, 1.0, "MAX(NaN, 1) = +NaN (spec, exact)", False),
        ("MAX", "nan_second", 1.0, NEG_NAN, "MAX(1, -NaN) = +NaN (spec, exact)", False),
        ("MAX", "denormal", DENORM, 0.0, "MAX(2^-149, +0): spec reads +0 and +0", True),
        ("MAX", "abs_idiom", -3.0, 3.0, "MAX(x, -x) is the VP1.0 absolute value idiom", False),
    ]
    for op, name, a, b, why, dec in cases:
        binary(t, op, f"{op.lower()}_{name}", a, b,
               cite=("§2.14.1.10.11" if op == "MIN" else "§2.14.1.10.12") + f", {A}", why=why,
               fn=mn if op == "MIN" else mx, decision=dec)
    ab = lambda o, x: [o.abs(c) for c in x]  # noqa: E731
    cases_abs: list[tuple[str, Vec, str, bool]] = [
        ("simple", (-3.0, 3.0, -INF, INF), "ABS(-3, 3, -Inf, +Inf) = (3, 3, +Inf, +Inf)", False),
        ("zeros", (-0.0, 0.0, -1.5, 0.25), "ABS(-0) = -0 by the RTL (-0 >= 0 holds); np.abs "
         "gives +0 under fast", True),
        ("nan", (NAN_PAYLOAD, NEG_NAN, 1.0, -1.0), "ABS(NaN) and ABS(-NaN) give +NaN (spec, "
         "exact)", False),
        ("denormal", (NEG_DENORM, DENORM, NEG_BIG_DENORM, -2.0), "ABS of denormals: spec "
         "flushes first, so ABS(-2^-149) = -0", True),
    ]
    for name, v4, why, dec in cases_abs:
        unary(t, "ABS", f"abs_{name}", v4, cite="NV_vertex_program1_1 §2.14.1.10.21", why=why,
              fn=ab, decision=dec)
    add_vector(t, f"{t}.abs_negated_operand", ["!!VP1.1", "ABS o[HPOS], -v[0];", "END"],
               opcodes=["ABS"], cite="§2.14.1.9, NV_vertex_program1_1 §2.14.1.10.21",
               why="the source negation applies before ABS (the ABS RTL omits it; §2.14.1.9 "
               "negates every source): ABS(-(+0)) = ABS(-0) = -0, ABS(-(-0)) = +0",
               attrs={0: [(0.0, -0.0, 5.0, -5.0), BEN_A]}, decision=True,
               compute=lambda o, v, c: {"HPOS": [o.abs(o.neg(x)) for x in v[0]]})


def compare() -> None:
    t = "compare"
    ABOUT[t] = ("SLT and SGE in the total order of §2.14.1.11: -NaN < -Inf < -0 < +0 < +Inf < "
                "+NaN (§2.14.1.10.13-14)")
    slt, sge = componentwise("slt"), componentwise("sge")
    cases = [
        ("lt", 1.0, 2.0, "1 < 2"),
        ("gt", 2.0, 1.0, "2 > 1"),
        ("eq", 2.0, 2.0, "2 = 2"),
        ("negzero_poszero", -0.0, 0.0, "-0 < +0 under spec and exact; IEEE says equal"),
        ("poszero_negzero", 0.0, -0.0, "+0 > -0"),
        ("negzeros", -0.0, -0.0, "-0 = -0"),
        ("negnan_neginf", NEG_NAN, -INF, "-NaN < -Inf under spec and exact; IEEE: unordered"),
        ("inf_nan", INF, NAN_PAYLOAD, "+Inf < +NaN under spec and exact"),
        ("nan_inf", NAN_PAYLOAD, INF, "+NaN > +Inf"),
        ("neginf_negnan", -INF, NEG_NAN, "-Inf > -NaN"),
        ("nan_nan", NAN_PAYLOAD, CANON, "two +NaNs (different payloads) are equal in the "
         "order (a decision)"),
        ("negnan_nan", NEG_NAN, NAN_PAYLOAD, "-NaN < +NaN"),
        ("nan_one", NAN_PAYLOAD, 1.0, "+NaN > 1"),
        ("one_nan", 1.0, NAN_PAYLOAD, "1 < +NaN"),
        ("neginf_inf", -INF, INF, "-Inf < +Inf"),
        ("denormal_zero", DENORM, 0.0, "2^-149 vs +0: spec reads both as +0"),
        ("zero_denormal", 0.0, DENORM, "+0 vs 2^-149: spec equal, IEEE less"),
        ("negdenormal_zero", NEG_DENORM, 0.0, "-2^-149 vs +0: spec reads -0 < +0; IEEE less"),
        ("negdenormal_negzero", NEG_DENORM, -0.0, "-2^-149 vs -0: spec equal; IEEE less"),
    ]
    for name, a, b, why in cases:
        dec = "nan_nan" in name
        binary(t, "SLT", f"slt_{name}", a, b, cite=f"§2.14.1.10.13, {A}", why=why, fn=slt,
               decision=dec)
        binary(t, "SGE", f"sge_{name}", a, b, cite=f"§2.14.1.10.14, {A}", why=why, fn=sge,
               decision=dec)


def reciprocal() -> None:
    t = "reciprocal"
    ABOUT[t] = ("RCP, RSQ, RCC and their special values (§2.14.1.10.6-7, NV_vertex_program1_1 "
                "§2.14.1.10.19)")
    rcp = lambda o, x: splat(o.rcp(x))  # noqa: E731
    rsq = lambda o, x: splat(o.rsq(x))  # noqa: E731
    rcc = lambda o, x: splat(o.rcc(x))  # noqa: E731
    cases_rcp = [
        ("one", 1.0, "RCP(1) must be exactly 1"),
        ("minus_one", -1.0, "RCP(-1) = -1"),
        ("two", 2.0, "RCP(2) = 0.5"),
        ("three", 3.0, "RCP(3): the float32 nearest to 1/3 (spec, fast); float64 1/3 (exact)"),
        ("tenth", f32(0x3DCCCCCD), "RCP(0.1f)"),
        ("pos_zero", 0.0, "RCP(+0) = +Inf"),
        ("neg_zero", -0.0, "RCP(-0) = -Inf"),
        ("pos_inf", INF, "RCP(+Inf) = +0"),
        ("neg_inf", -INF, "RCP(-Inf) = -0"),
        ("nan", NAN_PAYLOAD, "RCP(NaN) = +NaN (spec, exact)"),
        ("neg_nan", NEG_NAN, "RCP(-NaN) = +NaN (spec, exact)"),
        ("denormal", DENORM, "RCP(2^-149): spec reads +0 and gives +Inf; IEEE overflows to "
         "+Inf too; float64 gives 2^149"),
        ("neg_half_denormal", f32(0x80400000), "RCP(-2^-127): spec reads -0 and gives -Inf; "
         "IEEE gives -2^127"),
        ("pow2_127", 2.0**127, "RCP(2^127) = 2^-127 is a denormal result: spec flushes it"),
    ]
    for name, x, why in cases_rcp:
        scalar(t, "RCP", f"rcp_{name}", x, cite="§2.14.1.10.6", why=why, fn=rcp)
    cases_rsq = [
        ("one", 1.0, "RSQ(1) = 1"),
        ("four", 4.0, "RSQ(4) = 0.5"),
        ("minus_four", -4.0, "RSQ works on |x|: RSQ(-4) = 0.5"),
        ("quarter", 0.25, "RSQ(0.25) = 2"),
        ("sixteen", 16.0, "RSQ(16) = 0.25"),
        ("two", 2.0, "RSQ(2): spec the float32 nearest to 1/sqrt(2); fast the IEEE float32 "
         "1/sqrt(2) with two roundings; exact float64 1/sqrt(2)"),
        ("three", 3.0, "RSQ(3)"),
        ("pos_zero", 0.0, "RSQ(0) = +Inf"),
        ("neg_zero", -0.0, "RSQ(-0) = 1/sqrt(|-0|) = +Inf"),
        ("pos_inf", INF, "RSQ(+Inf) = 0"),
        ("neg_inf", -INF, "RSQ(-Inf) = 0"),
        ("nan", NAN_PAYLOAD, "RSQ(NaN) = +NaN (spec, exact)"),
        ("denormal", f32(0x00000002), "RSQ(2^-148): spec reads 0 and gives +Inf; IEEE gives "
         "2^74"),
    ]
    for name, x, why in cases_rsq:
        scalar(t, "RSQ", f"rsq_{name}", x, cite="§2.14.1.10.7", why=why, fn=rsq, benign=4.0)
    c1 = "NV_vertex_program1_1 §2.14.1.10.19"
    cases_rcc = [
        ("one", 1.0, "RCC(1) = 1 exactly"),
        ("four", 4.0, "RCC(4) = 0.25, inside the clamp range"),
        ("three", 3.0, "RCC(3) = nearest 1/3, inside the clamp range"),
        ("pos_zero", 0.0, "RCC(+0): +Inf clamped to 2^64 (0x5F800000)"),
        ("neg_zero", -0.0, "RCC(-0): -Inf clamped to -2^64 (0xDF800000)"),
        ("pos_inf", INF, "RCC(+Inf): +0 is Positive, clamped up to 2^-64 (0x1F800000)"),
        ("neg_inf", -INF, "RCC(-Inf): -0 is not Positive, clamped to -2^-64 (0x9F800000)"),
        ("big", 2.0**70, "RCC(2^70): 2^-70 clamped up to 2^-64"),
        ("small", 2.0**-70, "RCC(2^-70): 2^70 clamped down to 2^64"),
        ("neg_small", -(2.0**-70), "RCC(-2^-70): -2^70 clamped to -2^64"),
        ("neg_big", -(2.0**70), "RCC(-2^70): -2^-70 clamped to -2^-64"),
        ("edge_low", 2.0**-64, "RCC(2^-64) = 2^64, exactly the upper bound"),
        ("edge_high", 2.0**64, "RCC(2^64) = 2^-64, exactly the lower bound"),
        ("nan", NAN_PAYLOAD, "RCC(NaN) = +NaN (spec, exact)"),
        ("denormal", DENORM, "RCC(2^-149): spec reads +0 -> +Inf -> 2^64; IEEE -> +Inf -> 2^64; "
         "float64 2^149 -> 2^64"),
        ("neg_denormal", NEG_DENORM, "RCC(-2^-149) = -2^64 under every policy"),
    ]
    for name, x, why in cases_rcc:
        scalar(t, "RCC", f"rcc_{name}", x, cite=c1, why=why, fn=rcc, benign=4.0)


def explog() -> None:
    t = "exp_log"
    ABOUT[t] = ("EXP and LOG: the (x, y, z, w) parts, special values, underflow and overflow, "
                "the floor shared with ARL (§2.14.1.10.15-16, §2.14.1.11)")
    ex = lambda o, x: o.exp(x)  # noqa: E731
    lg = lambda o, x: o.log(x)  # noqa: E731
    c15 = "§2.14.1.10.15"
    cases_exp = [
        ("zero", 0.0, "EXP(0) = (1, 0, 1, 1)"),
        ("neg_zero", -0.0, "EXP(-0): floor(-0) = -0, -0 - (-0) = +0: (1, +0, 1, 1)"),
        ("three", 3.0, "EXP(3) = (8, 0, 8, 1)"),
        ("minus_one", -1.0, "EXP(-1) = (0.5, 0, 0.5, 1)"),
        ("minus_half", -0.5, "EXP(-0.5): floor -1, so (0.5, 0.5, 0.5*APPX(0.5), 1)"),
        ("two_and_half", 2.5, "EXP(2.5) = (4, 0.5, 4*APPX(0.5), 1)"),
        ("almost_three", f32(0x403FFFFF), "EXP(2.9999998): floor 2, fraction just below 1"),
        ("tiny_negative", -(2.0**-30), "EXP(-2^-30): floor -1, fraction 1 - 2^-30 rounds toward "
         "zero to 1 - 2^-24 under spec (kept below 1) but to nearest 1.0 under fast"),
        ("pow2_127", 127.0, "EXP(127) = (2^127, 0, 2^127, 1), the largest"),
        ("127_and_half", 127.5, "EXP(127.5): 2^127 * APPX(0.5) is still finite"),
        ("overflow", 128.0, "EXP(128): 2^128 overflows float32: (+Inf, 0, +Inf, 1); float64 "
         "holds 2^128"),
        ("overflow_1000", 1000.0, "EXP(1000): float32 overflow; float64 holds 2^1000"),
        ("overflow_huge", HUGE, "EXP(1e30) overflows everywhere: (+Inf, 0, +Inf, 1)"),
        ("flt_max", FLT_MAX, "EXP(FLT_MAX) overflows"),
        ("pow2_minus126", -126.0, "EXP(-126) = (2^-126, 0, 2^-126, 1), the smallest normal"),
        ("underflow_127", -127.0, "EXP(-127): 2^-127 is a denormal; spec flushes it, so the "
         "result underflows to (0, 0, 0, 1); fast and exact keep 2^-127"),
        ("underflow_126_half", -126.5, "EXP(-126.5): floor -127 underflows under spec"),
        ("denormal_149", -149.0, "EXP(-149): spec underflow; fast 2^-149, the smallest denormal"),
        ("underflow_160", -160.0, "EXP(-160): float32 underflows (0, 0, 0, 1); float64 keeps "
         "2^-160"),
        ("underflow_huge", -HUGE, "EXP(-1e30) underflows everywhere"),
        ("neg_inf", -INF, "EXP(-Inf) = (0, 0, 0, 1)"),
        ("pos_inf", INF, "EXP(+Inf) = (+Inf, 0, +Inf, 1)"),
        ("nan", NAN_PAYLOAD, "EXP(NaN) = (+NaN, +NaN, +NaN, 1) (spec, exact)"),
        ("denormal", DENORM, "EXP(2^-149): spec reads 0: (1, 0, 1, 1)"),
        ("neg_denormal", NEG_DENORM, "EXP(-2^-149): spec reads -0: (1, +0, 1, 1); fast and "
         "exact see a negative value with floor -1"),
    ]
    for name, x, why in cases_exp:
        scalar(t, "EXP", f"exp_{name}", x, cite=f"{c15}, {A}", why=why, fn=ex)
    c16 = "§2.14.1.10.16"
    cases_log = [
        ("one", 1.0, "LOG(1) = (0, 1, 0, 1)"),
        ("eight", 8.0, "LOG(8) = (3, 1, 3, 1)"),
        ("minus_eight", -8.0, "LOG works on |x|: LOG(-8) = (3, 1, 3, 1)"),
        ("half", 0.5, "LOG(0.5) = (-1, 1, -1, 1)"),
        ("three_quarters", 0.75, "LOG(0.75) = (-1, 1.5, log2(0.75), 1)"),
        ("six", 6.0, "LOG(6) = (2, 1.5, log2(6), 1)"),
        ("minus_three", -3.0, "LOG(-3) = (1, 1.5, log2(3), 1)"),
        ("flt_min", FLT_MIN, "LOG(2^-126) = (-126, 1, -126, 1)"),
        ("flt_max", FLT_MAX, "LOG(FLT_MAX) = (127, 2 - 2^-23, 128 to float32 precision, 1)"),
        ("pos_zero", 0.0, "LOG(0) = (-Inf, 1, -Inf, 1)"),
        ("neg_zero", -0.0, "LOG(-0) = (-Inf, 1, -Inf, 1)"),
        ("pos_inf", INF, "LOG(+Inf) = (+Inf, 1, +Inf, 1)"),
        ("neg_inf", -INF, "LOG(-Inf) = (+Inf, 1, +Inf, 1)"),
        ("nan", NAN_PAYLOAD, "LOG(NaN) = (+NaN, +NaN, +NaN, 1) (spec, exact)"),
        ("neg_nan", NEG_NAN, "LOG(-NaN) = (+NaN, +NaN, +NaN, 1) (spec, exact)"),
        ("denormal", DENORM, "LOG(2^-149): spec reads 0: (-Inf, 1, -Inf, 1); fast and exact "
         "give (-149, 1, -149, 1)"),
        ("neg_big_denormal", NEG_BIG_DENORM, "LOG(-(2^-126 - 2^-149)): spec reads -0"),
    ]
    for name, x, why in cases_log:
        scalar(t, "LOG", f"log_{name}", x, cite=f"{c16}, {A}", why=why, fn=lg)


def lit() -> None:
    t = "lit"
    ABOUT[t] = ("LIT: clamps, 0^0, the power limit +-(128 - 1/256), x <= 0 (§2.14.1.10.17, "
                "§2.14.1.11)")
    fn = lambda o, x: o.lit(x)  # noqa: E731
    c = "§2.14.1.10.17"
    cases: list[tuple[str, Vec, str, bool]] = [
        ("simple", (1.0, 0.5, 7.0, 2.0), "LIT(1, 0.5, -, 2) = (1, 1, 0.25, 1); z is not read",
         False),
        ("root", (0.5, 0.25, 7.0, 0.5), "LIT(0.5, 0.25, -, 0.5) = (1, 0.5, 0.5, 1)", False),
        ("zero_pow_zero", (1.0, 0.0, 7.0, 0.0), "0^0 = 1: 0 * LOG(0) = 0 * -Inf = 0, so EXP(0) "
         "= 1 (§2.14.1.11)", False),
        ("zero_base", (1.0, 0.0, 7.0, 2.0), "0^2 = EXP(2 * -Inf) = 0", False),
        ("zero_base_negative_power", (1.0, 0.0, 7.0, -2.0), "0^-2 = EXP(-2 * -Inf) = +Inf",
         False),
        ("x_negative", (-1.0, 0.5, 7.0, 2.0), "x < 0 is clamped to 0, and then z = 0", False),
        ("x_zero", (0.0, 0.5, 7.0, 2.0), "x = 0: z = 0 since (x > 0) is false", False),
        ("x_negative_zero", (-0.0, 0.5, 7.0, 2.0), "x = -0 is not < 0, so y = -0 and z = 0",
         True),
        ("y_negative", (1.0, -0.5, 7.0, 2.0), "y < 0 is clamped to 0: 0^2 = 0", False),
        ("y_negative_pow_zero", (1.0, -0.5, 7.0, 0.0), "y clamped to 0, w = 0: 0^0 = 1", False),
        ("power_above_128", (1.0, 2.0, 7.0, 200.0), "w = 200 is clamped to 128 - 1/256: z = "
         "2^127.99609375 (finite; unclamped it would overflow)", False),
        ("power_128", (1.0, 2.0, 7.0, 128.0), "w = 128 is clamped to 128 - 1/256", False),
        ("power_limit", (1.0, 2.0, 7.0, LIT_MAX), "w = 128 - 1/256 is kept", False),
        ("power_below_minus_128", (1.0, 0.5, 7.0, -200.0), "w = -200 is clamped to "
         "-(128 - 1/256): z = 0.5^-127.99609375 = 2^127.99609375", False),
        ("power_below_minus_128_small", (1.0, 2.0, 7.0, -200.0), "2^-127.99609375 is a "
         "denormal: spec flushes it to +0", False),
        ("overflow", (1.0, 4.0, 7.0, 100.0), "4^100 = 2^200 overflows float32 to +Inf; float64 "
         "holds it", False),
        ("one_pow_nan", (1.0, 1.0, 7.0, NAN_PAYLOAD), "1^NaN = EXP(NaN * LOG(1)) = EXP(NaN * 0) "
         "= EXP(0) = 1", False),
        ("nan_pow_zero", (1.0, NAN_PAYLOAD, 7.0, 0.0), "NaN^0 = EXP(0 * LOG(NaN)) = 1", False),
        ("nan_base", (1.0, NAN_PAYLOAD, 7.0, 2.0), "NaN^2 = +NaN (spec, exact)", False),
        ("inf_base", (1.0, INF, 7.0, 2.0), "Inf^2 = +Inf", False),
        ("inf_base_negative_power", (1.0, INF, 7.0, -2.0), "Inf^-2 = 0", False),
        ("inf_pow_zero", (1.0, INF, 7.0, 0.0), "Inf^0 = 1", False),
        ("x_nan", (NAN_PAYLOAD, 0.5, 7.0, 2.0), "a NaN x is not clamped (NaN < 0 is false): "
         "y = +NaN, and z = 0 since (NaN > 0) is false", True),
        ("x_denormal", (DENORM, 0.5, 7.0, 2.0), "x = 2^-149: spec reads 0, so y = 0 and z = 0",
         False),
        ("specular_8_bits", (1.0, 2.0, 7.0, 1.0 / 256.0), "w = 1/256 (the power has 8 fraction "
         "bits): 2^(1/256)", False),
        ("lighting", (f32v(0.8), f32v(0.9), 7.0, 16.0), "a typical diffuse 0.8, specular "
         "0.9^16", False),
    ]
    for name, v4, why, dec in cases:
        unary(t, "LIT", f"lit_{name}", v4, cite=f"{c}, {A}", why=why, fn=fn,
              benign=(0.5, 0.5, 7.0, 2.0), decision=dec)


def arl() -> None:
    t = "arl_relative"
    ABOUT[t] = ("ARL's floor, relative addressing c[A0.x + n] in and out of 0..95, offsets "
                "-64..+63, and the floor shared with EXP (§2.14.1.9, §2.14.1.10.1, §2.14.1.11)")
    full = {i: (float(i), i + 0.25, -float(i), 1.0) for i in range(96)}

    def table_for(*values: float, offset: int = 10, extra: Iterable[int] = ()) -> dict[int, Vec]:
        """The registers a vector needs: both ends of c[] and every register within one of an
        address that some policy computes, so reading a wrong neighbour shows."""
        keep = {0, 1, 94, 95, *extra}
        for x in values:
            for o in ORACLES.values():
                a0 = o.arl(o.cond(x))
                if a0 is not None and abs(a0) < 1000:
                    keep |= {a0 + offset - 1, a0 + offset, a0 + offset + 1}
        return {i: full[i] for i in sorted(keep) if 0 <= i < 96}


    def rel(o: Spec, a0: int | None, offset: int, c: dict[int, Vec]) -> Vec:
        if a0 is None:
            return (0.0, 0.0, 0.0, 0.0)
        addr = a0 + offset
        return c[addr] if 0 <= addr < 96 else (0.0, 0.0, 0.0, 0.0)

    c1, c9 = "§2.14.1.10.1, §2.14.1.9", "§2.14.1.9"
    floors = [
        ("minus_half", -0.5, "floor(-0.5) = -1"),
        ("minus_one", -1.0, "floor(-1) = -1"),
        ("almost_three", f32(0x403FFFEF), "floor(2.999999) = 2 (truncation toward -Inf, no "
         "rounding)"),
        ("three", 3.0, "floor(3) = 3"),
        ("neg_zero", -0.0, "floor(-0) = 0"),
        ("half", 0.5, "floor(0.5) = 0"),
        ("minus_two_and_half", -2.5, "floor(-2.5) = -3"),
        ("neg_denormal", NEG_DENORM, "spec reads -2^-149 as -0: A0 = 0; with denormals kept "
         "floor gives -1"),
        ("minus_ten", -10.0, "A0 = -10: c[A0.x+10] = c[0], the first register"),
        ("eighty_five", 85.0, "A0 = 85: c[A0.x+10] = c[95], the last register"),
        ("eighty_six", 86.0, "A0 = 86: c[96] is out of range and reads (0, 0, 0, 0)"),
        ("minus_eleven", -11.0, "A0 = -11: c[-1] is out of range and reads (0, 0, 0, 0)"),
        ("huge", HUGE, "A0 from 1e30: out of range, (0, 0, 0, 0)"),
        ("minus_huge", -HUGE, "A0 from -1e30: out of range"),
        ("flt_max", FLT_MAX, "A0 from FLT_MAX: out of range"),
        ("pos_inf", INF, "A0 from +Inf: out of range"),
        ("neg_inf", -INF, "A0 from -Inf: out of range"),
        ("nan", NAN_PAYLOAD, "A0 from NaN: out of range (a decision: the spec gives no floor of "
         "NaN)"),
    ]
    for name, x, why in floors:
        dec = name == "nan"
        add_vector(t, f"{t}.arl_{name}.attr",
                   ["!!VP1.0", "ARL A0.x, v[0].x;", "MOV o[HPOS], c[A0.x+10];", "END"],
                   opcodes=["ARL", "MOV"], cite=c1, why=why, decision=dec,
                   attrs={0: [(x, 0.0, 0.0, 1.0), (3.0, 0.0, 0.0, 1.0)]},
                   consts=table_for(x, 3.0),
                   compute=lambda o, v, c: {"HPOS": rel(o, o.arl(v[0][0]), 10, c)})
        add_vector(t, f"{t}.arl_{name}.const",
                   ["!!VP1.0", "ARL A0.x, c[95].y;", "MOV o[HPOS], c[A0.x+10];", "END"],
                   opcodes=["ARL", "MOV"], cite=c1, why=why, decision=dec,
                   consts={**table_for(x), 95: (95.0, x, -95.0, 1.0)},
                   compute=lambda o, v, c: {"HPOS": rel(o, o.arl(c[95][1]), 10, c)})
    offsets = [
        (63, 32.0, "c[A0.x+63] with A0 = 32 reads c[95]"),
        (63, 33.0, "c[A0.x+63] with A0 = 33 reads c[96]: (0, 0, 0, 0)"),
        (63, -63.0, "c[A0.x+63] with A0 = -63 reads c[0]"),
        (63, -HUGE, "c[A0.x+63] with A0 from -1e30 is out of range"),
        (63, NAN_PAYLOAD, "c[A0.x+63] with A0 from NaN is out of range"),
        (-64, 64.0, "c[A0.x-64] with A0 = 64 reads c[0]"),
        (-64, 63.0, "c[A0.x-64] with A0 = 63 reads c[-1]: (0, 0, 0, 0)"),
        (-64, 159.0, "c[A0.x-64] with A0 = 159 reads c[95]"),
        (-64, 160.0, "c[A0.x-64] with A0 = 160 reads c[96]: (0, 0, 0, 0)"),
        (-64, HUGE, "c[A0.x-64] with A0 from 1e30 is out of range"),
        (-64, NAN_PAYLOAD, "c[A0.x-64] with A0 from NaN is out of range"),
        (0, 95.0, "c[A0.x] with A0 = 95 reads c[95]"),
    ]
    for k, (off, x, why) in enumerate(offsets):
        ref = "c[A0.x]" if off == 0 else f"c[A0.x{off:+d}]"
        add_vector(t, f"{t}.offset_{k:02d}", ["!!VP1.0", "ARL A0.x, v[0].w;",
                                             f"MOV o[HPOS], {ref};", "END"],
                   opcodes=["ARL", "MOV"], cite=c9, why=why,
                   decision=math.isnan(x),
                   attrs={0: [(0.0, 0.0, 0.0, x), (0.0, 0.0, 0.0, 40.0)]},
                   consts=table_for(x, 40.0, offset=off),
                   compute=lambda o, v, c, off=off: {"HPOS": rel(o, o.arl(v[0][3]), off, c)})
    # Per-vertex A0: every vertex its own address.
    xs = [0.0, f32v(5.7), f32v(-3.2), 95.0, 200.0, -0.5]
    add_vector(t, f"{t}.per_vertex", ["!!VP1.0", "ARL A0.x, -v[0].x;",
                                      "ADD o[HPOS], c[A0.x+5], v[0];", "END"],
               opcodes=["ARL", "ADD"], cite=c9, why="each vertex addresses its own register "
               "(ARL of a negated operand, then an instruction reading c[A0.x+5] and v[0])",
               attrs={0: [(-x, 0.0, 0.0, 0.0) for x in xs]}, consts=table_for(*xs, offset=5),
               compute=lambda o, v, c: {"HPOS": [o.add(p, q) for p, q in zip(
                   rel(o, o.arl(o.neg(v[0][0])), 5, c), v[0], strict=True)]})
    add_vector(t, f"{t}.initial_a0", ["!!VP1.0", "MOV o[HPOS], c[A0.x+5];", "END"],
               opcodes=["MOV"], cite="§2.14.1.3", why="A0 starts at 0 in every invocation",
               consts=table_for(0.0, offset=5), compute=lambda o, v, c: {"HPOS": c[5]})
    # ARL and EXP share one floor (§2.14.1.11).
    for name, x in (("minus_half", -0.5), ("minus_one", -1.0), ("almost_three", f32(0x403FFFEF)),
                    ("tiny_negative", -(2.0**-30)), ("neg_denormal", NEG_DENORM),
                    ("minus_two_and_half", -2.5)):
        add_vector(t, f"{t}.shared_floor_{name}",
                   ["!!VP1.0", "ARL A0.x, v[0].x;", "EXP R0, v[0].x;",
                    "MOV o[HPOS], c[A0.x+10];", "MOV o[COL0], R0;", "END"],
                   opcodes=["ARL", "EXP", "MOV"], cite=f"{A}, §2.14.1.10.1, §2.14.1.10.15",
                   why="EXP's floor(t) must equal the integer ARL stores: 2^A0 = EXP.x",
                   attrs={0: [(x, 0.0, 0.0, 1.0), (2.0, 0.0, 0.0, 1.0)]},
                   consts=table_for(x, 2.0),
                   compute=lambda o, v, c: {"HPOS": rel(o, o.arl(v[0][0]), 10, c),
                                            "COL0": o.exp(v[0][0])})


def registers() -> None:
    t = "registers"
    ABOUT[t] = ("Initial register values, VertexAttrib{1,2,3} filling, mnemonics "
                "(§2.14.1.1-2.14.1.5, §2.14.1.7)")
    add_vector(t, f"{t}.output_initial", ["!!VP1.0", "MOV o[HPOS].x, v[0].y;", "END"],
               opcodes=["MOV"], cite="§2.14.1.5", why="result registers start at (0, 0, 0, 1): "
               "unwritten HPOS components and unwritten COL0, PSIZ, TEX7",
               attrs={0: [(5.0, 6.0, 7.0, 8.0), (1.0, 2.0, 3.0, 4.0)]},
               compute=lambda o, v, c: {"HPOS": (v[0][1], 0.0, 0.0, 1.0),
                                        "COL0": (0.0, 0.0, 0.0, 1.0),
                                        "PSIZ": (0.0, 0.0, 0.0, 1.0),
                                        "TEX7": (0.0, 0.0, 0.0, 1.0)})
    add_vector(t, f"{t}.temp_initial", ["!!VP1.0", "MOV o[HPOS], R7;", "END"], opcodes=["MOV"],
               cite="§2.14.1.4", why="temporaries start at (0, 0, 0, 0)",
               compute=lambda o, v, c: {"HPOS": (0.0, 0.0, 0.0, 0.0)})
    add_vector(t, f"{t}.temp_partial", ["!!VP1.0", "MOV R1.y, v[0].x;", "MOV o[HPOS], R1;",
                                        "END"], opcodes=["MOV"], cite="§2.14.1.4",
               why="a masked write leaves the other temporary components at 0",
               attrs={0: [(5.0, 6.0, 7.0, 8.0), (-1.0, 2.0, 3.0, 4.0)]},
               compute=lambda o, v, c: {"HPOS": (0.0, v[0][0], 0.0, 0.0)})
    add_vector(t, f"{t}.param_initial", ["!!VP1.0", "MOV o[HPOS], c[95];", "END"],
               opcodes=["MOV"], cite="§2.14.1.2", why="program parameters start at (0, 0, 0, 0)",
               compute=lambda o, v, c: {"HPOS": (0.0, 0.0, 0.0, 0.0)})
    prog = ["!!VP1.0", "MOV o[HPOS], v[1];", "MOV o[COL0], v[2];", "MOV o[COL1], v[3];",
            "MOV o[TEX0], v[4];", "END"]
    given = {1: (1.5,), 2: (1.5, -2.5), 3: (1.5, -2.5, 3.5), 4: (1.5, -2.5, 3.5, -4.5)}
    outs = {"HPOS": 1, "COL0": 2, "COL1": 3, "TEX0": 4}
    add_vector(t, f"{t}.vertex_attrib_current", prog, opcodes=["MOV"], cite="§2.14.1.1",
               why="VertexAttrib{1,2,3,4}NV: a current value with k components gets y, z = 0 "
               "and w = 1 for the ones not given",
               attrs=dict(given.items()),
               compute=lambda o, v, c: {k: v[a] for k, a in outs.items()})
    add_vector(t, f"{t}.vertex_attrib_arrays", prog, opcodes=["MOV"], cite="§2.14.1.1",
               why="per-vertex arrays with 1, 2, 3 and 4 components are filled the same way",
               attrs={k: [g, tuple(-x for x in g)] for k, g in given.items()},
               compute=lambda o, v, c: {k: v[a] for k, a in outs.items()})
    add_vector(t, f"{t}.unset_attribute", ["!!VP1.0", "MOV o[HPOS], v[6];", "END"],
               opcodes=["MOV"], cite="§2.14.1.1, §2.14.6",
               why="an attribute nobody set holds its initial current value (0, 0, 0, 1) "
               "(vpasm's convention for every attribute; see ISA.md)", decision=True,
               compute=lambda o, v, c: {"HPOS": (0.0, 0.0, 0.0, 1.0)})
    mnem = ["!!VP1.0", "MOV o[HPOS], v[OPOS];", "MOV o[COL0], v[NRML];", "MOV o[TEX3], v[TEX7];",
            "MOV o[FOGC], v[FOGC];", "MOV o[BFC1], v[WGHT];", "END"]
    add_vector(t, f"{t}.mnemonics", mnem, opcodes=["MOV"], cite="§2.14.1.7 Table X.3, "
               "Table X.1", why="attribute mnemonics name registers 0, 2, 15, 5 and 1",
               attrs={0: [(1.0, 2.0, 3.0, 4.0)], 2: [(0.0, 0.0, 1.0, 1.0)],
                      15: [(0.5, 0.25, 0.0, 1.0)], 5: [(7.0, 0.0, 0.0, 1.0)],
                      1: [(0.75, 0.0, 0.0, 1.0)]},
               compute=lambda o, v, c: {"HPOS": v[0], "COL0": v[2], "TEX3": v[15],
                                        "FOGC": v[5], "BFC1": v[1]})
    rows = ((2.0, 0.0, 0.0, 1.0), (0.0, 0.5, 0.0, -1.0), (0.0, 0.0, 4.0, 0.25),
            (0.0, 0.0, 0.0, 1.0))
    add_vector(t, f"{t}.tracked_matrix_rows",
               ["!!VP1.0", *(f"DP4 o[HPOS].{ch}, c[{8 + i}], v[OPOS];"
                             for i, ch in enumerate("xyzw")), "END"],
               opcodes=["DP4"], cite="§2.14.5",
               why="a tracked matrix sits row-wise in c[8..11], so four DP4s give M * v",
               attrs={0: [(1.0, 2.0, 3.0, 1.0), (-4.0, 8.0, 0.5, 1.0)]},
               consts={8 + i: r for i, r in enumerate(rows)},
               compute=lambda o, v, c: {"HPOS": [o.dot(c[8 + i], v[0]) for i in range(4)]})
    add_vector(t, f"{t}.mov_denormal_input", ["!!VP1.0", "MOV o[HPOS], v[0];", "END"],
               opcodes=["MOV"], cite=A, why="denormal inputs are treated as zeros of the same "
               "sign under spec; fast and exact keep them",
               attrs={0: [(DENORM, NEG_DENORM, BIG_DENORM, 1.0), BEN_A]},
               compute=lambda o, v, c: {"HPOS": v[0]})
    add_vector(t, f"{t}.mov_nan_passthrough", ["!!VP1.0", "MOV o[HPOS], v[0];", "END"],
               opcodes=["MOV"], cite=f"§2.14.1.10.2, {A}",
               why="MOV computes nothing: a NaN keeps its sign and payload (a decision)",
               decision=True, attrs={0: [(NEG_NAN, NAN_PAYLOAD, INF, -INF), BEN_A]},
               compute=lambda o, v, c: {"HPOS": v[0]})
    add_vector(t, f"{t}.mov_nan_passthrough_const", ["!!VP1.0", "MOV o[HPOS], -c[0];", "END"],
               opcodes=["MOV"], cite=f"§2.14.1.10.2, §2.14.1.9, {A}",
               why="a negated NaN parameter moved to an output keeps its (flipped) sign and "
               "payload (a decision); the whole program is folded when compiled",
               decision=True, consts={0: (NEG_NAN, NAN_PAYLOAD, INF, 1.0)},
               compute=lambda o, v, c: {"HPOS": [o.neg(x) for x in c[0]]})
    add_vector(t, f"{t}.many_vertices", ["!!VP1.0", "MAD o[HPOS], v[0], c[0], c[0].w;", "END"],
               opcodes=["MAD"], cite="§2.14.1", why="vertices are independent",
               attrs={0: [(float(i), -float(i), i / 4.0, 1.0) for i in range(7)]},
               consts={0: (2.0, 3.0, 4.0, 0.5)},
               compute=lambda o, v, c: {"HPOS": [o.mad(a, b, c[0][3])
                                                 for a, b in zip(v[0], c[0], strict=True)]})


def operands() -> None:
    t = "operands"
    ABOUT[t] = "Swizzles, negation, the '+' sign, write masks (§2.14.1.9, §2.14.A)"
    swz = [("yzzx", (2.0, 8.0, 9.0, 0.0)), ("wzyx", (1.0, 2.0, 3.0, 4.0)),
           ("xxxx", (1.0, 2.0, 3.0, 4.0)), ("w", (1.0, 2.0, 3.0, 4.0)),
           ("y", (1.0, 2.0, 3.0, 4.0)), ("xyzw", (1.0, 2.0, 3.0, 4.0)),
           ("", (1.0, 2.0, 3.0, 4.0)), ("wwxy", (-1.0, 0.5, 7.0, 9.0))]
    for s, v4 in swz:
        suffix = f".{s}" if s else ""
        full = (s * 4 if len(s) == 1 else s) or "xyzw"
        idx = ["xyzw".index(ch) for ch in full]
        add_vector(t, f"{t}.swizzle_{s or 'none'}",
                   ["!!VP1.0", f"MOV o[HPOS], v[0]{suffix};", "END"], opcodes=["MOV"],
                   cite="§2.14.1.9", why=f"source swizzle '{suffix or '(none)'}'",
                   attrs={0: [v4, BEN_A]},
                   compute=lambda o, v, c, idx=idx: {"HPOS": [v[0][i] for i in idx]})
        add_vector(t, f"{t}.swizzle_{s or 'none'}_param",
                   ["!!VP1.0", f"MOV o[HPOS], c[12]{suffix};", "END"], opcodes=["MOV"],
                   cite="§2.14.1.9", why=f"source swizzle '{suffix or '(none)'}' on c[]",
                   consts={12: v4},
                   compute=lambda o, v, c, idx=idx: {"HPOS": [c[12][i] for i in idx]})
    add_vector(t, f"{t}.negate", ["!!VP1.0", "MOV o[HPOS], -v[0];", "END"], opcodes=["MOV"],
               cite="§2.14.1.9", why="negation flips the sign of every component, zeros and "
               "infinities included", attrs={0: [(1.0, -2.0, 0.0, -0.0), (INF, -INF, 3.0, 4.0)]},
               compute=lambda o, v, c: {"HPOS": [o.neg(x) for x in v[0]]})
    add_vector(t, f"{t}.negate_swizzle", ["!!VP1.0", "ADD o[HPOS], -v[0].wzyx, c[1].x;", "END"],
               opcodes=["ADD"], cite="§2.14.1.9", why="swizzle first, then negation",
               attrs={0: [(1.0, 2.0, 3.0, 4.0), BEN_A]}, consts={1: (0.5, 9.0, 9.0, 9.0)},
               compute=lambda o, v, c: {"HPOS": [o.add(o.neg(v[0][i]), c[1][0])
                                                 for i in (3, 2, 1, 0)]})
    add_vector(t, f"{t}.negate_scalar", ["!!VP1.0", "RCP o[HPOS], -v[0].y;", "END"],
               opcodes=["RCP"], cite="§2.14.1.9, §2.14.1.10.6",
               why="a scalar operand is negated too: RCP(-(4)) = -0.25; RCP(-(+0)) = -Inf",
               attrs={0: [(9.0, 4.0, 9.0, 9.0), (9.0, 0.0, 9.0, 9.0)]},
               compute=lambda o, v, c: {"HPOS": splat(o.rcp(o.neg(v[0][1])))})
    add_vector(t, f"{t}.negate_param", ["!!VP1.0", "MUL o[HPOS], -c[3], v[0];", "END"],
               opcodes=["MUL"], cite="§2.14.1.9", why="negating a program parameter",
               attrs={0: [(1.0, 2.0, 3.0, 4.0), BEN_A]}, consts={3: (1.0, -1.0, 0.5, 0.0)},
               compute=lambda o, v, c: {"HPOS": [o.mul(o.neg(a), b) for a, b in zip(
                   c[3], v[0], strict=True)]})
    add_vector(t, f"{t}.plus_sign", ["!!VP1.1", "MOV o[HPOS], +v[0];", "END"], opcodes=["MOV"],
               cite="NV_vertex_program1_1 §2.14.A", why="'+' does not negate",
               attrs={0: [(1.0, -2.0, 0.0, -0.0), BEN_A]},
               compute=lambda o, v, c: {"HPOS": v[0]})
    add_vector(t, f"{t}.same_register_twice", ["!!VP1.0", "MUL o[HPOS], v[0], v[0].yzwx;",
                                               "END"], opcodes=["MUL"], cite="§2.14.1.7",
               why="one attribute register read twice with different swizzles",
               attrs={0: [(1.0, 2.0, 3.0, 4.0), BEN_A]},
               compute=lambda o, v, c: {"HPOS": [o.mul(v[0][i], v[0][(i + 1) % 4])
                                                 for i in range(4)]})
    for k in range(1, 16):
        mask = "".join(ch for i, ch in enumerate("xyzw") if k & (1 << i))
        sel = [ch in mask for ch in "xyzw"]
        add_vector(t, f"{t}.mask_output_{mask}", ["!!VP1.0", f"MOV o[HPOS].{mask}, v[0];", "END"],
                   opcodes=["MOV"], cite="§2.14.1.9, §2.14.1.5",
                   why=f"write mask .{mask} over the initial (0, 0, 0, 1)",
                   attrs={0: [(5.0, 6.0, 7.0, 8.0), (-1.0, -2.0, -3.0, -4.0)]},
                   compute=lambda o, v, c, sel=sel: {"HPOS": [
                       x if s else d for x, s, d in zip(v[0], sel, (0.0, 0.0, 0.0, 1.0),
                                                       strict=True)]})
    add_vector(t, f"{t}.mask_temp", ["!!VP1.0", "MOV R0, c[0];", "ADD R0.xz, v[0], R0;",
                                     "MOV o[HPOS], R0;", "END"], opcodes=["MOV", "ADD"],
               cite="§2.14.1.9", why="a masked write keeps the temporary's other components",
               attrs={0: [(1.0, 2.0, 3.0, 4.0), BEN_A]}, consts={0: (10.0, 20.0, 30.0, 40.0)},
               compute=lambda o, v, c: {"HPOS": (o.add(v[0][0], c[0][0]), c[0][1],
                                                 o.add(v[0][2], c[0][2]), c[0][3])})
    add_vector(t, f"{t}.mask_scalar_op", ["!!VP1.0", "MOV o[HPOS], v[0];",
                                          "RCP o[COL0].zw, v[0].x;", "END"],
               opcodes=["MOV", "RCP"], cite="§2.14.1.9, §2.14.1.10.6",
               why="a replicated scalar result through a mask",
               attrs={0: [(4.0, 1.0, 1.0, 1.0), (-0.5, 1.0, 1.0, 1.0)]},
               compute=lambda o, v, c: {"HPOS": v[0], "COL0": (0.0, 0.0, o.rcp(v[0][0]),
                                                               o.rcp(v[0][0]))})
    add_vector(t, f"{t}.mask_exp_w", ["!!VP1.0", "MOV o[HPOS], v[0];", "EXP o[TEX0].xw, v[0].x;",
                                      "LOG o[TEX1].yz, v[0].x;", "END"],
               opcodes=["MOV", "EXP", "LOG"], cite="§2.14.1.10.15-16",
               why="EXP and LOG through masks; their w is 1",
               attrs={0: [(8.0, 1.0, 1.0, 1.0), (0.5, 1.0, 1.0, 1.0)]},
               compute=lambda o, v, c: {
                   "HPOS": v[0],
                   "TEX0": [x if s else d for x, s, d in zip(o.exp(v[0][0]), (1, 0, 0, 1),
                                                             (0.0, 0.0, 0.0, 1.0), strict=True)],
                   "TEX1": [x if s else d for x, s, d in zip(o.log(v[0][0]), (0, 1, 1, 0),
                                                             (0.0, 0.0, 0.0, 1.0), strict=True)]})
    def masked(vals: Iterable[float | None], mask: str) -> list[float | None]:
        return [x if ch in mask else d
                for x, ch, d in zip(vals, "xyzw", (0.0, 0.0, 0.0, 1.0), strict=True)]

    add_vector(t, f"{t}.mask_lit", ["!!VP1.0", "MOV o[HPOS], v[0];", "LIT o[COL0].y, v[0];",
                                    "LIT o[COL1].z, v[0];", "LIT o[TEX0].xw, v[0];", "END"],
               opcodes=["MOV", "LIT"], cite="§2.14.1.9, §2.14.1.10.17",
               why="LIT through masks: y alone needs only x; z needs x, y, w",
               attrs={0: [(0.5, 0.25, 7.0, 0.5), (-1.0, 0.5, 7.0, 2.0)]},
               compute=lambda o, v, c: {"HPOS": v[0], "COL0": masked(o.lit(v[0]), "y"),
                                        "COL1": masked(o.lit(v[0]), "z"),
                                        "TEX0": masked(o.lit(v[0]), "xw")})
    add_vector(t, f"{t}.mask_dst", ["!!VP1.0", "MOV o[HPOS], v[0];", "DST o[COL0].yw, v[0], c[0];",
                                    "DST o[COL1].xz, v[0], c[0];", "END"],
               opcodes=["MOV", "DST"], cite="§2.14.1.9, §2.14.1.10.10",
               why="DST through masks", attrs={0: [(9.0, 4.0, 16.0, 9.0), BEN_A]},
               consts={0: (9.0, 0.5, 9.0, 0.25)},
               compute=lambda o, v, c: {"HPOS": v[0], "COL0": masked(o.dst(v[0], c[0]), "yw"),
                                        "COL1": masked(o.dst(v[0], c[0]), "xz")})
    add_vector(t, f"{t}.output_overwrite", ["!!VP1.0", "MOV o[HPOS], v[0];",
                                            "MUL o[HPOS].yz, v[0], c[0];", "END"],
               opcodes=["MOV", "MUL"], cite="§2.14.1.9",
               why="a later masked write replaces only its components",
               attrs={0: [(1.0, 2.0, 3.0, 4.0), BEN_A]}, consts={0: (5.0, 6.0, 7.0, 8.0)},
               compute=lambda o, v, c: {"HPOS": (v[0][0], o.mul(v[0][1], c[0][1]),
                                                 o.mul(v[0][2], c[0][2]), v[0][3])})
    # A NaN computed by one instruction and consumed by another: the consumer must see +NaN
    # (§2.14.1.11) whatever the machine's own default NaN is.
    nan_ops = [
        ("negate", "MOV o[HPOS], -R0;", lambda o, r: [o.neg(x) for x in r],
         "negating a computed NaN flips +NaN to -NaN (0xFFC00000)"),
        ("slt", "SLT o[HPOS], R0, c[0];", lambda o, r: [o.slt(x, 0.0) for x in r],
         "SLT(computed NaN, 0) = 0 under spec and exact: the NaN is +NaN, above every number"),
        ("sge_negated", "SGE o[HPOS], -R0, c[0];",
         lambda o, r: [o.sge(o.neg(x), 0.0) for x in r],
         "SGE(-(computed NaN), 0) = 0: -(+NaN) is -NaN, below every number"),
        ("dst", "DST o[HPOS], R0, R0;", lambda o, r: o.dst(r, r),
         "DST passes t.z and u.w through: a computed NaN arrives as +NaN"),
        ("mov", "MOV o[HPOS], R0.wzyx;", lambda o, r: [r[3], r[2], r[1], r[0]],
         "a computed NaN moved through a swizzle stays +NaN"),
    ]
    for name, line, fn, why in nan_ops:
        add_vector(t, f"{t}.computed_nan_{name}",
                   ["!!VP1.0", "ADD R0, v[0], -v[0];", line, "END"], opcodes=["ADD"],
                   cite=A, why=why,
                   attrs={0: [(INF, -INF, 1.0, INF), (1.0, 2.0, 3.0, 4.0)]},
                   compute=lambda o, v, c, fn=fn: {"HPOS": fn(o, [o.add(x, o.neg(x))
                                                                  for x in v[0]])})
        add_vector(t, f"{t}.computed_nan_{name}_const",
                   ["!!VP1.0", "ADD R0, c[1], -c[1];", line, "END"], opcodes=["ADD"],
                   cite=A, why=why + " (folded when compiled)",
                   consts={1: (INF, -INF, 1.0, INF)},
                   compute=lambda o, v, c, fn=fn: {"HPOS": fn(o, [o.add(x, o.neg(x))
                                                                  for x in c[1]])})
    add_vector(t, f"{t}.read_after_write", ["!!VP1.0", "MOV R0, v[0];", "ADD R0, R0, R0.yzwx;",
                                            "ADD o[HPOS], R0, R0;", "END"],
               opcodes=["MOV", "ADD"], cite="§2.14.1",
               why="no data hazards: each instruction sees the previous one's result",
               attrs={0: [(1.0, 2.0, 3.0, 4.0), BEN_A]},
               compute=lambda o, v, c: {"HPOS": (lambda r: [o.add(x, x) for x in r])(
                   [o.add(v[0][i], v[0][(i + 1) % 4]) for i in range(4)])})


def nv2a() -> None:
    t = "nv2a_hardware"
    ABOUT[t] = ("Values measured on real Xbox (NV2A) hardware; the spec policy reproduces "
                "them (§2.14.1.11)")
    binary(t, "ADD", "add_minus_2_33_minus_100", f32(0xC0151EB8), -100.0, cite=A,
           why="-2.33f + -100 = -102.329994 (0xC2CCA8F5) on the NV2A, rounded toward zero; "
           "rounding to nearest would give -102.330002 (0xC2CCA8F6)", fn=componentwise("add"))
    binary(t, "MUL", "mul_zero_inf", 0.0, INF, cite=A, why="0 * Inf = 0 on the NV2A",
           fn=componentwise("mul"))
    rcp = lambda o, x: splat(o.rcp(x))  # noqa: E731
    scalar(t, "RSQ", "rsq_25", 25.0, cite="§2.14.1.10.7", why="RSQ(25) = 0.2 (0x3E4CCCCD, the "
           "nearest float32) on the NV2A", fn=lambda o, x: splat(o.rsq(x)), benign=4.0)
    scalar(t, "RCP", "rcp_flt_min", FLT_MIN, cite="§2.14.1.10.6",
           why="RCP(2^-126) = 2^126 = 8.507059e37 on the NV2A", fn=rcp)
    scalar(t, "RCP", "rcp_flt_max", FLT_MAX, cite="§2.14.1.10.6, " + A,
           why="RCP(FLT_MAX) = 0 on the NV2A: the denormal result is flushed", fn=rcp)
    scalar(t, "RCP", "rcp_neg_denormal", NEG_DENORM, cite="§2.14.1.10.6, " + A,
           why="RCP(-2^-149) = -Inf on the NV2A: the input is read as -0", fn=rcp)
    scalar(t, "RCP", "rcp_neg_big_denormal", NEG_BIG_DENORM, cite="§2.14.1.10.6, " + A,
           why="RCP(-(2^-126 - 2^-149)) = -Inf under spec (IEEE gives about -8.5e37)", fn=rcp)


def state_programs() -> None:
    """Vertex state programs (§2.14.4): expected c[] registers after one execution."""
    t = "state_program"
    ABOUT[t] = "Vertex state programs run with ExecuteProgramNV (§2.14.4)"
    VECTORS.setdefault(t, [])

    def state(vid: str, program: list[str], *, v0: Vec, consts: dict[int, Vec],
              compute: Callable[[Spec, Vec, dict[int, Vec]], dict[int, Iterable[float]]],
              why: str, opcodes: Iterable[str]) -> None:
        expect: dict[str, dict[str, list[list[str | None]]]] = {}
        for policy in POLICIES:
            o = ORACLES[policy]
            c = _Zero({k: tuple(o.cond(x) for x in fill(v)) for k, v in consts.items()})
            vin = tuple(o.cond(x) for x in fill(v0))
            for reg, vals in compute(o, vin, c).items():
                expect.setdefault(f"c[{reg}]", {})[policy] = [[token(policy, x) for x in vals]]
        VECTORS[t].append({
            "id": vid, "kind": "state", "opcodes": sorted(set(opcodes)), "cite": "§2.14.4",
            "why": why, "program": program, "v0": [in_token(x) for x in v0],
            "constants": {str(k): [in_token(x) for x in fill(v)] for k, v in consts.items()},
            "expect": expect})

    def normalize(o: Spec, v0: Vec, c: dict[int, Vec]) -> dict[int, Iterable[float]]:
        d2 = o.dot(c[0][:3], c[0][:3])
        r = o.rsq(d2)
        return {0: c[0], 1: (o.mul(c[0][0], r), o.mul(c[0][1], r), o.mul(c[0][2], r), v0[0]),
                2: (0.0, 0.0, 0.0, 0.0), 3: c[3]}

    state(f"{t}.normalize", ["!!VSP1.0", "DP3 R0.x, c[0], c[0];", "RSQ R0.y, R0.x;",
                             "MUL c[1].xyz, c[0], R0.y;", "MOV c[1].w, v[0].x;", "END"],
          v0=(7.0,), consts={0: (3.0, 0.0, 4.0, 9.0), 3: (1.0, 2.0, 3.0, 4.0)},
          compute=normalize, opcodes=["DP3", "RSQ", "MUL", "MOV"],
          why="normalize c[0] into c[1] (rounding toward zero under spec), c[1].w from v[0]; "
          "c[0], c[2], c[3] unchanged")
    state(f"{t}.v0_fill", ["!!VSP1.0", "MOV c[5], v[0];", "END"], v0=(1.5, -2.5), consts={},
          compute=lambda o, v0, c: {5: v0}, opcodes=["MOV"],
          why="v[0] given two values reads (x, y, 0, 1)")
    state(f"{t}.mask", ["!!VSP1.0", "MOV c[3].yw, v[0];", "END"], v0=(5.0, 6.0, 7.0, 8.0),
          consts={3: (1.0, 2.0, 3.0, 4.0)}, compute=lambda o, v0, c: {3: (1.0, 6.0, 3.0, 8.0)},
          opcodes=["MOV"], why="a masked write to c[] keeps the other components")
    state(f"{t}.sequential", ["!!VSP1.0", "MOV c[2], v[0];", "ADD c[3], c[2], c[2];",
                              "ARL A0.x, c[2].x;", "MOV c[4], c[A0.x+1];", "END"],
          v0=(1.0, 2.0, 3.0, 4.0), consts={2: (9.0, 9.0, 9.0, 9.0), 3: (0.0, 0.0, 0.0, 0.0)},
          compute=lambda o, v0, c: {2: v0, 3: tuple(o.add(x, x) for x in v0), 4: v0},
          opcodes=["MOV", "ADD", "ARL"],
          why="later instructions read the c[] that earlier ones wrote, also through relative "
          "addressing: c[2] = v[0], c[3] = 2*c[2], A0 = c[2].x = 1, c[4] = c[A0.x+1] = c[2]")


def loading() -> None:
    """Load-time rules: programs and the diagnostic vpasm must give (None = loads)."""
    t = "loading"
    ABOUT[t] = ("Load-time rules of §2.14.1.7, §2.14.4 and NV_vertex_program1_1 with vpasm's "
                "diagnostic codes (the vectors that differ from Mesa are marked)")
    out: list[dict[str, Any]] = []

    def load(name: str, program: str, code: str | None, why: str, cite: str,
             offset: str | None = None) -> None:
        v: dict[str, Any] = {"id": f"{t}.{name}", "kind": "load", "cite": cite, "why": why,
                             "program": program, "diagnostic": code}
        if offset == "end":
            v["offset"] = len(program.encode())
        out.append(v)

    mov = "MOV o[HPOS], v[OPOS];\n"
    load("instructions_128", "!!VP1.0\n" + mov * 128 + "END\n", None,
         "128 instructions are allowed (Mesa rejects this program: off by one)", "§2.14.1.7")
    load("instructions_129", "!!VP1.0\n" + mov * 129 + "END\n", "too-many-instructions",
         "129 instructions are too many", "§2.14.1.7")
    pi = "!!VP1.1\nOPTION NV_position_invariant;\n"
    col = "MOV o[COL0], v[COL0];\n"
    load("position_invariant_124", pi + col * 124 + "END\n", None,
         "a position-invariant program may have 124 instructions", "NV_vertex_program1_1 §2.14.B")
    load("position_invariant_125", pi + col * 125 + "END\n", "too-many-instructions",
         "125 is one too many for a position-invariant program", "NV_vertex_program1_1 §2.14.B")
    load("swizzle_two", "!!VP1.0\nMOV o[HPOS], v[0].xy;\nEND\n", "bad-swizzle",
         "a swizzle names 1 or 4 components (Mesa accepts 2)", "§2.14.1.7 <swizzleSuffix>")
    load("swizzle_three", "!!VP1.0\nMOV o[HPOS], v[0].xyz;\nEND\n", "bad-swizzle",
         "a swizzle names 1 or 4 components (Mesa accepts 3)", "§2.14.1.7 <swizzleSuffix>")
    load("mask_order", "!!VP1.0\nMOV o[HPOS].xzy, v[0];\nEND\n", "bad-write-mask",
         "mask letters must be in xyzw order (Mesa keeps .xz and drops the y)",
         "§2.14.1.7 <optionalMask>")
    load("mask_reversed", "!!VP1.0\nMOV o[HPOS].yx, v[0];\nEND\n", "bad-write-mask",
         "mask letters must be in xyzw order (Mesa keeps .y and drops the x)",
         "§2.14.1.7 <optionalMask>")
    load("relative_and_absolute", "!!VP1.0\nARL A0.x, v[0].x;\nADD o[HPOS], c[A0.x+1], c[1];\n"
         "END\n", "two-param-registers", "c[A0.x+1] and c[1] are two program parameter "
         "registers (Mesa compares only the index 1 and accepts)", "§2.14.1.7")
    load("relative_zero_and_c0", "!!VP1.0\nARL A0.x, v[0].x;\nADD o[HPOS], c[A0.x], c[0];\n"
         "END\n", "two-param-registers", "c[A0.x] and c[0] are different registers",
         "§2.14.1.7")
    load("same_param_twice", "!!VP1.0\nMAD o[HPOS], c[2], v[0], c[2].x;\nEND\n", None,
         "one program parameter register read twice is one register", "§2.14.1.7")
    load("same_relative_twice", "!!VP1.0\nARL A0.x, v[0].x;\nADD o[HPOS], c[A0.x+3], "
         "c[A0.x+3].w;\nEND\n", None, "the same relative register twice is one register",
         "§2.14.1.7")
    load("same_attribute_by_alias", "!!VP1.0\nADD o[HPOS], v[0], v[OPOS];\nEND\n", None,
         "v[0] and v[OPOS] are the same register", "§2.14.1.7")
    load("two_attributes", "!!VP1.0\nADD o[HPOS], v[0], v[1];\nEND\n",
         "two-attribute-registers", "two vertex attribute registers in one instruction",
         "§2.14.1.7")
    load("offset_plus_63", "!!VP1.0\nARL A0.x, v[0].x;\nMOV o[HPOS], c[A0.x+63];\nEND\n", None,
         "+63 is the largest offset", "§2.14.1.7 <progParamPosOffset>")
    load("offset_plus_64", "!!VP1.0\nARL A0.x, v[0].x;\nMOV o[HPOS], c[A0.x+64];\nEND\n",
         "offset-out-of-range", "+64 is out of range", "§2.14.1.7 <progParamPosOffset>")
    load("offset_minus_64", "!!VP1.0\nARL A0.x, v[0].x;\nMOV o[HPOS], c[A0.x-64];\nEND\n", None,
         "-64 is the most negative offset", "§2.14.1.7 <progParamNegOffset>")
    load("offset_minus_65", "!!VP1.0\nARL A0.x, v[0].x;\nMOV o[HPOS], c[A0.x-65];\nEND\n",
         "offset-out-of-range", "-65 is out of range", "§2.14.1.7 <progParamNegOffset>")
    load("header_after_space", " !!VP1.0\nMOV o[HPOS], v[0];\nEND\n", "missing-header",
         "the header must be the first bytes (the issues call it a magic number)",
         "§2.14.1.7, issues")
    load("header_after_comment", "# hello\n!!VP1.0\nMOV o[HPOS], v[0];\nEND\n", "missing-header",
         "not even a comment may precede the header", "§2.14.1.7, issues")
    load("no_hpos", "!!VP1.0\nMOV o[COL0], v[0];\nEND\n", "no-hpos-write",
         "a vertex program must write o[HPOS]; the error position is the program length",
         "§2.14.1.7", offset="end")
    load("hpos_one_component", "!!VP1.0\nMOV o[HPOS].w, v[0];\nEND\n", None,
         "one component of o[HPOS] is enough", "§2.14.1.7")
    load("position_invariant_no_hpos", pi + col + "END\n", None,
         "a position-invariant program does not write o[HPOS]", "NV_vertex_program1_1 §2.14.B")
    load("position_invariant_hpos", pi + mov + "END\n", "hpos-position-invariant",
         "a position-invariant program cannot write o[HPOS]", "NV_vertex_program1_1 §2.14.B")
    load("position_invariant_offset", pi + "ARL A0.x, v[0].x;\nMOV o[COL0], c[A0.x+1];\nEND\n",
         "relative-offset-position-invariant", "no relative offsets in a position-invariant "
         "program", "NV_vertex_program1_1 §2.14.B")
    load("position_invariant_a0", pi + "ARL A0.x, v[0].x;\nMOV o[COL0], c[A0.x];\nEND\n", None,
         "c[A0.x] without an offset is still allowed", "NV_vertex_program1_1 §2.14.B")
    load("vp11_opcode_in_vp10", "!!VP1.0\nSUB o[HPOS], v[0], c[0];\nEND\n", "vp11-opcode",
         "SUB needs !!VP1.1", "NV_vertex_program1_1 §2.14.A")
    load("plus_in_vp10", "!!VP1.0\nMOV o[HPOS], +v[0];\nEND\n", "plus-sign",
         "the '+' sign needs !!VP1.1", "NV_vertex_program1_1 §2.14.A")
    load("option_in_vp10", "!!VP1.0\nOPTION NV_position_invariant;\nMOV o[HPOS], v[0];\nEND\n",
         "option-not-allowed", "OPTION needs !!VP1.1", "NV_vertex_program1_1 §2.14.A")
    load("vsp_output", "!!VSP1.0\nMOV c[0], v[0];\nMOV o[HPOS], v[0];\nEND\n",
         "vsp-output-write",
         "a vertex state program cannot write o[]", "§2.14.4")
    load("vsp_attribute", "!!VSP1.0\nMOV c[0], v[1];\nEND\n", "vsp-attribute",
         "a vertex state program reads only v[0]", "§2.14.4")
    load("vsp_no_param", "!!VSP1.0\nMOV R0, v[0];\nEND\n", "no-param-write",
         "a vertex state program must write a c[] register; the position is the length",
         "§2.14.4", offset="end")
    load("vp_writes_param", "!!VP1.0\nMOV o[HPOS], v[0];\nMOV c[0], v[0];\nEND\n",
         "param-write", "only a vertex state program writes c[]", "§2.14.1.7 <dstReg>")
    load("arl_to_temp", "!!VP1.0\nARL R0.x, v[0].x;\nMOV o[HPOS], v[0];\nEND\n",
         "arl-destination", "ARL writes A0.x only", "§2.14.1.7 <ARL-instruction>")
    load("scalar_no_suffix", "!!VP1.0\nRCP o[HPOS], v[0];\nEND\n", "missing-scalar-suffix",
         "a scalar operand needs one component", "§2.14.1.7 <scalarSrcReg>")
    load("scalar_two_components", "!!VP1.0\nRCP o[HPOS], v[0].xy;\nEND\n", "scalar-swizzle",
         "a scalar operand names exactly one component", "§2.14.1.7 <scalarSuffix>")
    load("temp_12", "!!VP1.0\nMOV R12, v[0];\nMOV o[HPOS], v[0];\nEND\n", "temp-out-of-range",
         "temporaries are R0-R11", "§2.14.1.4")
    load("param_96", "!!VP1.0\nMOV o[HPOS], c[96];\nEND\n", "param-out-of-range",
         "program parameters are c[0]-c[95]", "§2.14.1.2")
    load("attribute_16", "!!VP1.0\nMOV o[HPOS], v[16];\nEND\n", "attribute-out-of-range",
         "attributes are v[0]-v[15]", "§2.14.1.1")
    load("write_attribute", "!!VP1.0\nMOV v[0], c[0];\nMOV o[HPOS], v[0];\nEND\n",
         "attribute-write", "attributes are read-only", "§2.14.1.1")
    load("read_output", "!!VP1.0\nMOV o[HPOS], v[0];\nMOV o[COL0], o[HPOS];\nEND\n",
         "output-read", "result registers are write-only", "§2.14.1.7 <srcReg>")
    load("lowercase_opcode", "!!VP1.0\nmov o[HPOS], v[0];\nEND\n", "lowercase-opcode",
         "tokens are case-sensitive", "§2.14.1.7")
    load("missing_end", "!!VP1.0\nMOV o[HPOS], v[0];\n", "missing-end",
         "a program ends with END", "§2.14.1.7")
    load("text_after_end", "!!VP1.0\nMOV o[HPOS], v[0];\nEND\nMOV o[HPOS], v[0];\n",
         "text-after-end", "nothing but whitespace and comments after END", "§2.14.1.7")
    load("comment_after_end", "!!VP1.0\nMOV o[HPOS], v[0];\nEND # done", None,
         "a comment may end the program without a newline", "§2.14.1.7")
    load("vsp_instructions_129", "!!VSP1.0\n" + "MOV c[0], v[0];\n" * 129 + "END\n",
         "too-many-instructions", "a vertex state program may have at most 128 instructions",
         "§2.14.4")
    load("vsp_relative_write", "!!VSP1.0\nARL A0.x, v[0].x;\nMOV c[A0.x], v[0];\nEND\n",
         "relative-write", "relative addressing is for reads only", "§2.14.1.3, §2.14.4")
    load("vsp_vp11_opcode", "!!VSP1.0\nSUB c[0], v[0], c[1];\nEND\n", "vp11-opcode",
         "the !!VSP1.0 grammar is the !!VP1.0 one: no SUB", "§2.14.4")
    load("carriage_returns", "!!VP1.0\r# a comment ends at a return\rMOV o[HPOS], v[0];\rEND\r",
         None, "returns separate lines and end comments", "§2.14.1.7")
    load("spaced_tokens", "!!VP1.0\nARL A0 . x, v [ 0 ] . x ;\nMOV o [ HPOS ] , - c [ A0 . x "
         "+ 1 ] ;\nEND\n", None, "whitespace may separate any two tokens", "§2.14.1.7")
    load("swizzle_spaced_dot", "!!VP1.0\nMOV o[HPOS], v[0] . wzyx;\nEND\n", None,
         "whitespace around the '.' of a swizzle is ignored", "§2.14.1.7, §2.14.1.9")
    load("swizzle_spaced_letters", "!!VP1.0\nMOV o[HPOS], v[0].w z y x;\nEND\n", None,
         "a swizzle is matched ignoring whitespace (§2.14.1.9), and each component is its own "
         "token in the BNF", "§2.14.1.7 <swizzleSuffix>, §2.14.1.9")
    load("mask_spaced_letters", "!!VP1.0\nMOV o[HPOS].x y, v[0];\nEND\n", None,
         "each mask component is its own token in the BNF, so whitespace may separate them",
         "§2.14.1.7 <optionalMask>")
    load("option_twice", pi + "OPTION NV_position_invariant;\n" + col + "END\n", None,
         "<optionSequence> may repeat an option; no rule forbids it",
         "NV_vertex_program1_1 §2.14.A <optionSequence>")
    VECTORS[t] = out


def main() -> None:
    for topic in (arith, dot, minmax, compare, reciprocal, explog, lit, arl, registers,
                  operands, nv2a, state_programs, loading):
        topic()
    for old in HERE.glob("*.json"):
        old.unlink()
    total = 0
    for name, vectors in VECTORS.items():
        ids = [v["id"] for v in vectors]
        assert len(ids) == len(set(ids)), name
        doc = {"topic": name, "about": ABOUT[name], "format": FORMAT, "vectors": vectors}
        (HERE / f"{name}.json").write_text(dumps(doc) + "\n", encoding="utf-8")
        total += len(vectors)
        print(f"{name}.json: {len(vectors)} vectors")
    print(f"total: {total}")


FORMAT = ("tokens: '0x' + 8 hex digits = float32 bits (under exact: that value widened to "
          "float64), 16 hex digits = float64 bits (exact only), 'nan' = any NaN (fast only), "
          "null = not pinned; attributes: a list of rows is per-vertex data, a flat list a "
          "current value; see make_vectors.py")


def dumps(obj: Any, indent: int = 0) -> str:
    """JSON with short lists kept on one line."""
    flat = json.dumps(obj, ensure_ascii=False)
    if len(flat) + indent * 2 <= 96 or not isinstance(obj, (dict, list)):
        return flat
    pad, inner = "  " * indent, "  " * (indent + 1)
    if isinstance(obj, dict):
        items = [f"{inner}{json.dumps(k, ensure_ascii=False)}: {dumps(v, indent + 1)}"
                 for k, v in obj.items()]
        return "{\n" + ",\n".join(items) + "\n" + pad + "}"
    items = [inner + dumps(v, indent + 1) for v in obj]
    return "[\n" + ",\n".join(items) + "\n" + pad + "]"


if __name__ == "__main__":
    main()
