"""Numerics policies: how each arithmetic step of a vertex program is evaluated and rounded.

Every executor (the readable reference one and the fast SIMD one) does its arithmetic only
through one of the policy objects below, so two executors given the same policy produce the
same bits. Three policies trade speed against faithfulness to §2.14.1.11:

``spec`` (float32)
    What the extension demands, deterministic to the bit. Adds and multiplies round toward
    zero, done honestly: a float32 product is exact in float64 and is truncated onto the
    float32 grid by clearing its low 29 fraction bits; a sum is the round-to-nearest float32
    sum stepped one ulp toward zero wherever its exact TwoSum residual shows it was rounded
    away from zero. Overflow truncates to +-FLT_MAX, never to Inf. RCP, RSQ, EXP, LOG and LIT
    (the spec's listed exceptions) are computed in float64 (vpasm's own exp2/log2,
    `vpasm.sim.fmath`) and rounded to the nearest float32. Denormal operands and results are
    flushed to a zero of the same sign.
    ``0 * x`` is ``+0`` for every x (Inf and NaN included, either zero sign). Every NaN that
    an operation produces is the canonical ``+NaN`` (0x7FC00000).
    SLT/SGE compare in the total order -NaN < -Inf < ... < -0 < +0 < ... < +Inf < +NaN.
``fast`` (float32)
    Plain IEEE NumPy: round to nearest, denormals kept, ``0 * Inf = NaN``, NaNs as NumPy
    produces them, MIN/MAX through ``np.minimum``/``np.maximum`` (so NaN and the sign of
    zero are not handled as the RTL says), IEEE comparisons in SLT/SGE. EXP.z, LOG.z and LIT's
    power are vpasm's own float32 functions (`vpasm.sim.fmath`: correctly rounded exp2/log2, pow
    within 0.51 ulp). The special values of EXP and LOG are still enforced. For speed the
    cheap operations (add, sub, mul, mad, dot, min, max, slt, sge, abs, neg, floor) do not
    silence NumPy's floating point warnings: run a program under :func:`quiet`. ``add``,
    ``sub``, ``mul`` and ``mad`` write into ``out=``.
``exact`` (float64)
    The ground truth: round to nearest in float64, vpasm's own float64 transcendentals
    (within 0.52 ulp, `vpasm.sim.fmath`), denormals kept, but the spec's semantic rules kept too
    (``0 * x = +0``, canonical ``+NaN``, the SLT/SGE total order, the LIT clamp, the special
    values of RCP, RSQ, EXP, LOG and LIT).

Calling convention: every operation is elementwise and broadcasts. Operands are arrays (one
value per vertex) or 0-d values (a constant register component). Results have the policy's
``dtype``; when every operand is 0-d the result is a NumPy scalar. ``condition`` brings
outside values (attributes, program parameters) into a policy's domain; ``spec`` operations
still flush a denormal operand themselves, so they are right on any float32 input.

Decisions taken where the extension is silent (see also each method's docstring):

* MAD is ``add(mul(a, b), c)`` with the product rounded before the add (no fused multiply-add);
  DP3/DP4/DPH evaluate ``((a0*b0 + a1*b1) + a2*b2) + a3*b3`` left to right, every product and
  every sum rounded; DPH's last term is the bare ``u.w``.
* MIN/MAX/ABS follow the RTL literally with IEEE comparisons (so ``MIN(-0, +0) = +0``,
  ``MIN(+0, -0) = -0``, ``MAX(-0, +0) = -0`` and ``ABS(-0) = -0``); under ``spec`` and
  ``exact`` any NaN operand gives ``+NaN``, as every NaN result must be +NaN (§2.14.1.11).
* LIT follows the RTL with IEEE comparisons: a NaN power is not clamped, a NaN ``x`` is not
  clamped and makes ``destination.z`` 0 (``NaN > 0`` is false); every NaN output is ``+NaN``.
  ``EXP(w * LOG(y))`` is evaluated as ``exp2(w * log2|y|)`` with the ``0 * anything = 0``
  rule in the product under spec and exact (``0^0 = 1``, ``NaN^0 = 1``, ``1^NaN = 1``); an
  integer w up to 16 in magnitude is multiplied out instead (`int_power_steps`), in every
  policy.
* EXP's APPX is the float32 nearest to ``2^y`` (computed as vpasm's float64 ``exp2_64``), so
  ``q.z = q.x * APPX(q.y)``; LOG's ``q.z`` is the float32 nearest to ``log2_64|t|``. No
  policy calls a NumPy or libm transcendental: their bits depend on the CPU (SVML on AVX-512).
* ARL clamps to [-256, 256] and maps NaN to 256: with relative offsets in -64..63 and
  parameters 0..95, any A0.x outside -64..160 addresses out of range whatever the offset, so
  the clamp changes no in-range read.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any, TypeAlias

import numpy as np
import numpy.typing as npt

from ..asm.semantics import Arithmetic

Array: TypeAlias = npt.NDArray[Any]
Operand: TypeAlias = npt.ArrayLike
#: A dot product term: a pair (a, b) meaning a*b, or a bare value (DPH's u.w).
Term: TypeAlias = "tuple[Operand, Operand] | Operand"

FLT_MAX = np.float32(np.finfo(np.float32).max)
FLT_MIN = np.float32(np.ldexp(1.0, -126))  # smallest normal float32
CANONICAL_NAN_BITS = 0x7FC00000
CANONICAL_NAN = np.uint32(CANONICAL_NAN_BITS).view(np.float32)
RCC_MAX = np.uint32(0x5F800000).view(np.float32)  # 2^64, NV_vertex_program1_1 §2.14.1.10.19
RCC_MIN = np.uint32(0x1F800000).view(np.float32)  # 2^-64
LIT_POWER_MAX = 128.0 - 1.0 / 256.0  # §2.14.1.10.17: the power is clamped to +-(128 - epsilon)
ARL_MIN, ARL_MAX = -256, 256

NAMES = ("spec", "fast", "exact")
MACHINE: str | None = None  # the policy that models the hardware (issue 23)
#: One line per policy, for documentation and for the GL cross-check report.
DESCRIPTIONS: dict[str, str] = {
    "spec": "float32 as §2.14.1.11 demands: round toward zero, denormals flushed, 0*x=+0, "
            "canonical +NaN, SLT/SGE total order; bit-reproducible",
    "fast": "plain IEEE float32 NumPy: round to nearest, denormals kept, IEEE 0*Inf=NaN; fastest",
    "exact": "float64 with exact transcendentals, round to nearest, denormals kept, spec's "
             "semantic rules (0*x=+0, +NaN, total order, LIT clamp); the ground truth",
}

_F32 = np.dtype(np.float32)
_F64 = np.dtype(np.float64)
_ABS64 = np.uint64(0x7FFFFFFFFFFFFFFF)
# Clearing the low 29 of float64's 52 fraction bits leaves float32's 23: an exact truncation
# toward zero onto the float32 grid (for values in float32's normal exponent range).
_TRUNC29 = np.uint64(0xFFFFFFFFE0000000)
_F64_FLT_MIN_BITS = np.uint64(897 << 52)  # 2^-126 as float64 bits
_F64_2P128_BITS = np.uint64(1151 << 52)  # 2^128
_F64_INF_BITS = np.uint64(2047 << 52)
_EXACT_FRAC_MAX = np.nextafter(1.0, 0.0)


def _fm(name: str) -> Callable[..., Any]:
    """vpasm's own float math (`vpasm.sim.fmath`), as a NumPy ufunc: imported on first use, since
    it brings numba in."""
    from . import fmath

    return fmath.ufunc(name)


def quiet() -> np.errstate:
    """A context manager silencing NumPy floating point warnings (overflow, 0/0, ...): the
    machine raises no exceptions (§2.14.1.11), so neither should a simulated program."""
    return np.errstate(all="ignore")


# ---------------------------------------------------------------------------------------------
# Shared helpers


def _prep(dtype: np.dtype[Any], *xs: Operand) -> tuple[bool, list[Array]]:
    """Contiguous arrays of ``dtype`` (at least 1-D), and whether every operand was 0-d.

    Contiguity matters: NumPy may pick different loops (even different libm code) for strided
    or scalar operands, and both executors must get the same bits."""
    scalar = all(np.ndim(x) == 0 for x in xs)
    return scalar, [np.ascontiguousarray(x, dtype=dtype) for x in xs]


def _ret(r: Array, scalar: bool) -> Any:
    return r.reshape(-1)[0] if scalar else r


def _store(r: Any, out: Array | None) -> Any:
    if out is None:
        return r
    out[...] = r
    return out


def _widen(x: Array, shape: tuple[int, ...]) -> Array:
    """A fresh writable copy of ``x`` broadcast to ``shape``."""
    return np.array(np.broadcast_to(x, shape))


def _canon_nan(r: Array, where: Array | None = None) -> Array:
    """Replace (in place) every NaN of ``r`` by +NaN, or only where ``where`` says so."""
    mask = np.isnan(r) if where is None else where
    if mask.any():  # NaNs are rare: skip NumPy's masked copy, which branches per element
        np.copyto(r, CANONICAL_NAN.astype(r.dtype), where=mask)
    return r


def _denormal_mask(bits: Array) -> Array:
    """Where float32 bit patterns are denormals: the magnitude minus one (a zero wraps round to
    0xFFFFFFFF) is below 0x7FFFFF."""
    mag = bits & 0x7FFFFFFF
    np.subtract(mag, 1, out=mag)
    return mag < 0x7FFFFF


def _ftz32(x: Array) -> Array:
    """Flush float32 denormals to zero, keeping the sign (§2.14.1.11 has no denormals).
    Returns ``x`` itself when it holds no denormal."""
    denormal = _denormal_mask(x.view(np.uint32))
    if not np.count_nonzero(denormal):
        return x
    r = x.copy()
    rb = r.view(np.uint32)
    np.bitwise_and(rb, 0x80000000, out=rb, where=denormal)
    return r


def _ftz32_inplace(r: Array) -> Array:
    rb = r.view(np.uint32)
    denormal = _denormal_mask(rb)
    if np.count_nonzero(denormal):
        np.bitwise_and(rb, 0x80000000, out=rb, where=denormal)
    return r


def _rz_finish(s: Array, u: Array) -> Array:
    """float32 from ``u``: the float64 bits of ``s`` already truncated toward zero to a 24-bit
    significand. Overflow gives +-FLT_MAX (truncation never reaches Inf), a result below the
    normal range a zero of its sign, a NaN ``s`` the canonical +NaN."""
    r = u.view(np.float64).astype(np.float32)
    mag = u & _ABS64
    tiny = mag < _F64_FLT_MIN_BITS
    if np.count_nonzero(tiny):
        rb = r.view(np.uint32)
        np.bitwise_and(rb, 0x80000000, out=rb, where=tiny)
    big = mag >= _F64_2P128_BITS  # also Inf and NaN
    if np.count_nonzero(big):
        np.copyto(r, np.copysign(FLT_MAX, r), where=big & (mag < _F64_INF_BITS))
        np.copyto(r, CANONICAL_NAN, where=big & np.isnan(s))
    return r


def _rz_mul(a: Array, b: Array) -> Array:
    """float32 a*b rounded toward zero; 0 * anything = +0 (§2.14.1.11), denormals as zero.

    The float64 product of two float32 values is exact (24 + 24 bits fit in 53); clearing its
    low 29 fraction bits truncates it onto the float32 grid."""
    p = a.astype(np.float64) * b.astype(np.float64)
    r = _rz_finish(p, np.bitwise_and(p.view(np.uint64), _TRUNC29))
    # §2.14.1.11: a zero factor (either sign) makes the product +0, even against Inf or NaN;
    # a denormal factor counts as a zero.
    zero = (np.abs(a) < FLT_MIN) | (np.abs(b) < FLT_MIN)
    np.copyto(r, np.float32(0.0), where=zero)
    return r


def _rz_add(a: Array, b: Array) -> Array:
    """float32 a+b rounded toward zero, denormal operands and results flushed.

    The round-to-nearest float32 sum s and its exact residual e (Knuth's TwoSum: s + e is the
    exact sum, exactly) say which way s was rounded. Where e points back toward zero, s was
    rounded away from zero and the exact sum lies strictly between s and its neighbour toward
    zero, which is then the truncated result: stepping the bit pattern down by one moves one
    ulp toward zero for either sign.

    TwoSum fails where s or one of its intermediates overflows (or an operand is Inf or NaN):
    e is then not finite. Only operands of magnitude near 2^127 can get there, so such sums
    are exact in float64 and those few elements are truncated from the float64 sum instead."""
    a = _ftz32(a)
    b = _ftz32(b)
    s = a + b
    bv = s - a
    e = s - bv
    np.subtract(a, e, out=e)
    np.subtract(b, bv, out=bv)
    e += bv  # e = (a - (s - bv)) + (b - bv)
    away = np.copysign(e, s) != e  # e nonzero with the opposite sign of s
    failed = ~np.isfinite(e)
    if np.count_nonzero(failed):
        away &= ~failed
        p = (np.broadcast_to(a, s.shape)[failed].astype(np.float64)
             + np.broadcast_to(b, s.shape)[failed].astype(np.float64))
        s[failed] = _rz_finish(p, np.bitwise_and(p.view(np.uint64), _TRUNC29))
    if np.count_nonzero(away):
        si = s.view(np.int32)
        np.subtract(si, 1, out=si, where=away)
    return _ftz32_inplace(s)


def _rn32(r64: Array) -> Array:
    """Round float64 to the nearest float32, then flush a denormal result and make NaN +NaN
    (the spec's RCP, RSQ, EXP, LOG, LIT)."""
    r = r64.astype(np.float32)
    _ftz32_inplace(r)
    return _canon_nan(r)


def _order_key(x: Array) -> Array:
    """Integers ordered as -NaN < -Inf < ... < -0 < +0 < ... < +Inf < +NaN (§2.14.1.11), all NaNs
    of one sign equal. Negative values map to ~magnitude, positive ones to their magnitude."""
    if x.dtype == _F32:
        i = x.view(np.int32)
        mag = i & np.int32(0x7FFFFFFF)
        np.minimum(mag, np.int32(0x7F800001), out=mag)
        return mag ^ (i >> 31)
    i = x.view(np.int64)
    mag = i & np.int64(0x7FFFFFFFFFFFFFFF)
    np.minimum(mag, np.int64(0x7FF0000000000001), out=mag)
    return mag ^ (i >> 63)


def _arl_from_floor(f: Array) -> Array:
    """A0.x from floor(t): clamped to [-256, 256], NaN -> 256 (an out-of-range address anyway)."""
    c = np.clip(f, ARL_MIN, ARL_MAX)
    np.copyto(c, ARL_MAX, where=np.isnan(c))
    return c.astype(np.int32)


def _rcc_clamp(u: Array) -> Array:
    """NV_vertex_program1_1 §2.14.1.10.19: keep the sign (of zeros too), clamp the magnitude into
    [2^-64, 2^64]. NaN stays NaN."""
    mag = np.clip(np.abs(u), RCC_MIN, RCC_MAX)
    return np.copysign(mag, u)


def _zero_where(x: Array, cond: Array) -> Array:
    """A copy of ``x`` with +0 where ``cond``, by masking the bits: NumPy's ``where`` branches
    per element and is several times slower on unpredictable masks."""
    ints = np.int64 if x.dtype == np.float64 else np.int32
    keep = np.subtract(cond, 1, dtype=ints)  # all ones where not cond, 0 where cond
    return np.bitwise_and(x.view(ints), keep).view(x.dtype)


def lit_clamp(x: Array, y: Array, w: Array) -> tuple[Array, Array, Array]:
    """The clamps of the LIT RTL, with IEEE comparisons (NaN passes them unchanged). ``y`` comes
    back as |y| since LOG works on the absolute value (so -0 means +0)."""
    c = np.asarray(LIT_POWER_MAX, dtype=w.dtype)
    if w.size == 1:
        w = np.where(w < -c, -c, np.where(w > c, c, w))
    else:
        w = np.clip(w, -c, c)  # NaN passes np.clip, as it passes the RTL's comparisons
    x = _zero_where(x, x < 0)
    y = np.abs(_zero_where(y, y < 0))
    return x, y, w


INT_POWER_MAX = 16  # LIT powers that are integers up to this size are multiplied out


def is_small_integer(k: float) -> bool:
    return abs(k) <= INT_POWER_MAX and k == int(k)  # (a NaN fails the first test)


def int_power_steps(k: int) -> tuple[list[tuple[int, int]], int]:
    """The multiplies of y^|k| by binary exponentiation, as data: value 0 is y, step j (from 1)
    is ``value[a] * value[b]`` for the j-th pair, and the second item is the index of the
    result (-1 for k = 0: the result is 1). At most eight steps for |k| <= INT_POWER_MAX. Every
    executor that multiplies a LIT power out follows these steps, so they agree to the bit."""
    steps: list[tuple[int, int]] = []
    result, base, e = -1, 0, abs(k)
    while e:
        if e & 1:
            if result < 0:
                result = base
            else:
                steps.append((result, base))
                result = len(steps)
        e >>= 1
        if e:
            steps.append((base, base))
            base = len(steps)
    return steps, result


def _int_power(y: Array, k: int) -> Array:
    """y^k for an integer |k| <= INT_POWER_MAX by binary exponentiation in y's dtype
    (`int_power_steps`): at most eight rounded multiplies (and a division for k < 0), so a few
    ulps, and an order of magnitude cheaper than pow/exp2/log2. A fixed sequence for each k:
    deterministic."""
    steps, result = int_power_steps(k)
    if result < 0:
        return np.ones_like(y)
    values = [y]
    for a, b in steps:
        values.append(values[a] * values[b])
    r = values[result]
    return np.divide(y.dtype.type(1.0), r) if k < 0 else np.array(r)


def _powers(y: Array, w: Array, general: Callable[[Array, Array], Array]) -> Array:
    """LIT's power y^w element by element: multiplied out (`_int_power`) where w is an integer
    of magnitude up to INT_POWER_MAX -- the shininess of nearly every lighting program --, else
    ``general``. Which method an element gets depends on its own w only, so any chunking of
    the vertices gives the same bits."""
    if w.size == 1:
        k = float(w.reshape(-1)[0])
        if is_small_integer(k):
            return _int_power(y, int(k))
        return general(y, w)
    w = np.broadcast_to(w, y.shape)
    integral = (w == np.round(w)) & (np.abs(w) <= INT_POWER_MAX)
    out = np.asarray(general(y, w), dtype=y.dtype) if not integral.all() else np.empty_like(y)
    for k in np.unique(w[integral]):
        sel = w == k
        out[sel] = _int_power(y[sel], int(k))
    return out


def _lit_power(lx: Array, y: Array, w: Array,
               power: Callable[[Array, Array], Array], compact: bool = True) -> Array:
    """LIT's destination.z: ``power(y, w)`` (which applies the y and w clamps) where the
    clamped x is positive, 0 elsewhere. With ``compact`` the power is evaluated only at those
    vertices (on gathered copies): worth it where the power is dear (spec's float64 pow), as
    a lit surface faces the light at only about half of its vertices. Every element gets
    exactly the value a full-width evaluation would give it."""
    shape = np.broadcast_shapes(lx.shape, y.shape, w.shape)
    lit = np.broadcast_to(lx > 0, shape)
    dtype = np.result_type(y.dtype, w.dtype)
    if not compact:
        full = power(np.ascontiguousarray(np.broadcast_to(y, shape)),
                     np.ascontiguousarray(np.broadcast_to(w, shape)) if w.size > 1 else w)
        return _zero_where(np.asarray(full, dtype=dtype), ~lit)
    lz = np.zeros(shape, dtype=dtype)
    if lit.all():
        lz[...] = power(np.ascontiguousarray(np.broadcast_to(y, shape)),
                        np.ascontiguousarray(np.broadcast_to(w, shape)))
        return lz
    idx = np.flatnonzero(lit)
    if idx.size:
        yy = np.broadcast_to(y, shape).reshape(-1)[idx]
        ww = w.reshape(-1)[:1] if w.size == 1 else np.broadcast_to(w, shape).reshape(-1)[idx]
        lz.reshape(-1)[idx] = power(yy, np.broadcast_to(ww, yy.shape).copy() if ww.size == 1
                                    and yy.size > 1 else ww)
    return lz


def _pow2_f32(fl: Array) -> Array:
    """2^fl for integral float32 ``fl``, from the bits: a normal power down to 2^-126, a
    denormal one down to 2^-149, 0 below, +Inf above 2^127, NaN for NaN (fast's EXP.x)."""
    k = np.clip(np.nan_to_num(fl, nan=0.0), -150, 128).astype(np.int32)
    normal = ((np.maximum(k, -126) + 127) << 23).astype(np.int32)
    denormal = np.left_shift(np.int32(1), np.clip(k + 149, 0, 22), dtype=np.int32)
    bits = np.where(k >= -126, normal, np.where(k >= -149, denormal, 0))
    qx = bits.view(np.float32)
    qx = np.where(k > 127, np.float32(np.inf), qx)
    return np.where(np.isnan(fl), fl, qx).astype(np.float32)


def _fast_pow(y: Array, w: Array) -> Array:
    """fast's LIT power of a non-integer exponent: vpasm's own float32 pow (`fmath.pow_32`:
    2^(w log2 y) by short series in float64, rounded once to float32)."""
    return np.asarray(_fm("pow_32")(y.astype(np.float32), np.asarray(w, dtype=np.float32)),
                      dtype=np.float32)


def _log_parts(a: Array, qz: Array) -> tuple[Array, Array, Array]:
    """LOG's (Exponent, Mantissa, qz) of |t| = ``a`` with the §2.14.1.10.16 special values."""
    m, e = np.frexp(a)
    qx = (e - 1).astype(a.dtype)
    qy = m * 2
    nan = np.isnan(a)
    if nan.any():
        np.copyto(qx, a, where=nan)
    zero = a == 0
    inf = np.isinf(a)
    if zero.any() or inf.any():
        np.copyto(qx, -np.inf, where=zero)
        np.copyto(qx, np.inf, where=inf)
        np.copyto(qy, 1.0, where=zero | inf)
        np.copyto(qz, -np.inf, where=zero)
        np.copyto(qz, np.inf, where=inf)
    return qx, qy, qz


def _exp_specials(t: Array, qx: Array, qy: Array, qz: Array, under: Array, over: Array,
                  canon: bool) -> None:
    """§2.14.1.10.15: -Inf or underflow gives (0, 0, 0); +Inf or overflow (+Inf, 0, +Inf)."""
    if under.any():
        for q in (qx, qy, qz):
            np.copyto(q, 0.0, where=under)
    if over.any():
        np.copyto(qx, np.inf, where=over)
        np.copyto(qy, 0.0, where=over)
        np.copyto(qz, np.inf, where=over)
    if canon:
        nan = np.isnan(t)
        if nan.any():
            for q in (qx, qy, qz):
                _canon_nan(q, nan)


# ---------------------------------------------------------------------------------------------
# The policies


class Numerics(Arithmetic):
    """A numerics policy: the arithmetic of every vertex program instruction, on arrays.

    Subclasses implement the primitives; ``sub``, ``mad`` and ``dot`` are built from ``add``,
    ``neg`` and ``mul`` by `Arithmetic`, so their evaluation order is the same in every policy
    (a policy may compute them in one pass, with the same bits)."""

    name: str = ""
    dtype: np.dtype[Any] = _F32
    description: str = ""

    def __repr__(self) -> str:
        return f"<Numerics {self.name}>"

    # -- entry ------------------------------------------------------------------------------
    def const(self, x: float) -> Any:
        """A constant of the policy dtype."""
        return self.dtype.type(x)

    def condition(self, x: Operand) -> Any:
        """Bring an outside value (attribute, program parameter) into the machine."""
        raise NotImplementedError

    # -- arithmetic ---------------------------------------------------------------------------
    def neg(self, x: Operand) -> Any:
        """Source negation: flips the sign bit (of zeros and NaNs too)."""
        return np.negative(np.asarray(x, dtype=self.dtype))[()]

    def add(self, a: Operand, b: Operand, out: Array | None = None) -> Any:
        """ADD (§2.14.1.10.4)."""
        raise NotImplementedError

    def mul(self, a: Operand, b: Operand, out: Array | None = None) -> Any:
        """MUL (§2.14.1.10.3); also DST's ``t.y * u.y``."""
        raise NotImplementedError

    # -- selection and comparison ------------------------------------------------------------
    def min(self, a: Operand, b: Operand) -> Any:
        """MIN (§2.14.1.10.11): ``a < b ? a : b``."""
        raise NotImplementedError

    def max(self, a: Operand, b: Operand) -> Any:
        """MAX (§2.14.1.10.12): ``a >= b ? a : b``."""
        raise NotImplementedError

    def slt(self, a: Operand, b: Operand) -> Any:
        """SLT (§2.14.1.10.13): 1.0 where a < b, else 0.0."""
        raise NotImplementedError

    def sge(self, a: Operand, b: Operand) -> Any:
        """SGE (§2.14.1.10.14): 1.0 where a >= b, else 0.0."""
        raise NotImplementedError

    def abs(self, x: Operand) -> Any:
        """ABS (NV_vertex_program1_1 §2.14.1.10.21)."""
        raise NotImplementedError

    # -- scalar functions ---------------------------------------------------------------------
    def rcp(self, x: Operand) -> Any:
        """RCP (§2.14.1.10.6): 1/x, RCP(1) = 1 exactly, RCP(+-0) = +-Inf, RCP(+-Inf) = +-0."""
        raise NotImplementedError

    def rcc(self, x: Operand) -> Any:
        """RCC (NV_vertex_program1_1 §2.14.1.10.19): RCP, then the magnitude clamped into
        [2^-64, 2^64] (0x1F800000 .. 0x5F800000) keeping the sign, of zeros too."""
        scalar, (t,) = _prep(self.dtype, x)
        with quiet():
            r = _rcc_clamp(np.asarray(self.rcp(t)))
        return _ret(self._nan_out(r), scalar)

    def rsq(self, x: Operand) -> Any:
        """RSQ (§2.14.1.10.7): 1/sqrt(|x|), RSQ(0) = +Inf, RSQ(+-Inf) = 0."""
        raise NotImplementedError

    def floor(self, x: Operand) -> Any:
        """The floor shared by ARL and EXP (§2.14.1.11: they must agree), in the policy dtype."""
        scalar, (t,) = _prep(self.dtype, x)
        return _ret(np.floor(self._in(t)), scalar)

    def arl(self, x: Operand) -> Any:
        """ARL (§2.14.1.10.1): int32 floor(x), clamped to [-256, 256], NaN -> 256."""
        scalar, (t,) = _prep(self.dtype, x)
        with quiet():
            return _ret(_arl_from_floor(np.floor(self._in(t))), scalar)

    def exp(self, x: Operand) -> tuple[Any, Any, Any]:
        """EXP (§2.14.1.10.15): (2^floor(t), t - floor(t), 2^floor(t) * APPX(fraction)). The
        caller writes destination.w = 1."""
        raise NotImplementedError

    def log(self, x: Operand) -> tuple[Any, Any, Any]:
        """LOG (§2.14.1.10.16) of |t|: (Exponent, Mantissa in [1, 2), log2|t|); LOG(0) =
        (-Inf, 1, -Inf), LOG(+-Inf) = (+Inf, 1, +Inf). The caller writes destination.w = 1."""
        raise NotImplementedError

    def lit(self, x: Operand, y: Operand, w: Operand) -> tuple[Any, Any]:
        """LIT (§2.14.1.10.17): (destination.y, destination.z) from t.x, t.y, t.w. The caller
        writes destination.x = destination.w = 1."""
        raise NotImplementedError

    # -- hooks --------------------------------------------------------------------------------
    def _in(self, t: Array) -> Array:
        """What an operand becomes on entering an operation (spec: denormals flushed)."""
        return t

    def _nan_out(self, r: Array) -> Array:
        """What a NaN result becomes (spec, exact: +NaN)."""
        return _canon_nan(r)


class _Spec(Numerics):
    name = "spec"
    dtype = _F32
    description = DESCRIPTIONS["spec"]

    def _in(self, t: Array) -> Array:
        return _ftz32(t)

    def condition(self, x: Operand) -> Any:
        """Cast to float32 (round to nearest) and flush denormals keeping the sign (§2.14.1.11).
        NaNs keep their sign and payload: only operations canonicalise."""
        r = np.asarray(x, dtype=np.float32)
        shape = r.shape
        return _ftz32(r.reshape(-1)).reshape(shape)[()]

    def add(self, a: Operand, b: Operand, out: Array | None = None) -> Any:
        """ADD rounded toward zero (§2.14.1.11), float32, denormals flushed, NaN -> +NaN.
        Overflow truncates to +-FLT_MAX; Inf operands give Inf (Inf - Inf = +NaN)."""
        scalar, (x, y) = _prep(_F32, a, b)
        with quiet():
            r = _rz_add(x, y)
        return _store(_ret(r, scalar), out)

    def sub(self, a: Operand, b: Operand, out: Array | None = None) -> Any:
        return self.add(a, np.negative(np.asarray(b, dtype=np.float32)), out=out)

    def mul(self, a: Operand, b: Operand, out: Array | None = None) -> Any:
        """MUL rounded toward zero; ``0 * x = +0`` for every x (§2.14.1.11)."""
        scalar, (x, y) = _prep(_F32, a, b)
        with quiet():
            r = _rz_mul(x, y)
        return _store(_ret(r, scalar), out)

    def mad(self, a: Operand, b: Operand, c: Operand, out: Array | None = None) -> Any:
        scalar, (x, y, z) = _prep(_F32, a, b, c)
        with quiet():
            r = _rz_add(_rz_mul(x, y), z)
        return _store(_ret(r, scalar), out)

    def dot(self, terms: Sequence[Term]) -> Any:
        flat = [v for term in terms for v in (term if isinstance(term, tuple) else (term,))]
        scalar, arrs = _prep(_F32, *flat)
        it = iter(arrs)
        acc: Array | None = None
        with quiet():
            for term in terms:
                v = _rz_mul(next(it), next(it)) if isinstance(term, tuple) else _ftz32(next(it))
                acc = v if acc is None else _rz_add(acc, v)
        if acc is None:
            raise ValueError("dot() needs at least one term")
        return _ret(acc, scalar)

    def min(self, a: Operand, b: Operand) -> Any:
        """MIN per the RTL (``a < b ? a : b``, IEEE compare); any NaN operand gives +NaN."""
        scalar, (x, y) = _prep(_F32, a, b)
        x, y = _ftz32(x), _ftz32(y)
        r = np.where(x < y, x, y)
        return _ret(_canon_nan(r, np.isnan(x) | np.isnan(y)), scalar)

    def max(self, a: Operand, b: Operand) -> Any:
        """MAX per the RTL (``a >= b ? a : b``, IEEE compare); any NaN operand gives +NaN."""
        scalar, (x, y) = _prep(_F32, a, b)
        x, y = _ftz32(x), _ftz32(y)
        r = np.where(x >= y, x, y)
        return _ret(_canon_nan(r, np.isnan(x) | np.isnan(y)), scalar)

    def slt(self, a: Operand, b: Operand) -> Any:
        """SLT in the §2.14.1.11 total order (-0 < +0, -NaN < -Inf, +Inf < +NaN)."""
        scalar, (x, y) = _prep(_F32, a, b)
        r = (_order_key(_ftz32(x)) < _order_key(_ftz32(y))).astype(np.float32)
        return _ret(r, scalar)

    def sge(self, a: Operand, b: Operand) -> Any:
        """SGE in the §2.14.1.11 total order."""
        scalar, (x, y) = _prep(_F32, a, b)
        r = (_order_key(_ftz32(x)) >= _order_key(_ftz32(y))).astype(np.float32)
        return _ret(r, scalar)

    def abs(self, x: Operand) -> Any:
        """ABS per the RTL ``t >= 0 ? t : -t``: so ABS(-0) = -0; NaN gives +NaN."""
        scalar, (t,) = _prep(_F32, x)
        t = _ftz32(t)
        r = np.where(t >= 0, t, np.negative(t))
        return _ret(_canon_nan(r), scalar)

    def rcp(self, x: Operand) -> Any:
        """RCP: float64 1/x rounded to nearest float32 (RCP is an exception to round-toward-
        zero), denormal results flushed: RCP(FLT_MAX) = +0, RCP(-denormal) = -Inf."""
        scalar, (t,) = _prep(_F32, x)
        with quiet():
            # §2.14.1.10.6: RCP(1.0) must be exactly 1.0; IEEE division gives that by itself.
            r = _rn32(1.0 / _ftz32(t).astype(np.float64))
        return _ret(r, scalar)

    def rsq(self, x: Operand) -> Any:
        """RSQ: float64 1/sqrt(|x|) rounded to nearest float32."""
        scalar, (t,) = _prep(_F32, x)
        with quiet():
            r = _rn32(1.0 / np.sqrt(np.abs(_ftz32(t).astype(np.float64))))
        return _ret(r, scalar)

    def exp(self, x: Operand) -> tuple[Any, Any, Any]:
        """EXP: q.x = 2^floor(t) built from its bits, q.y = t - floor(t) rounded toward zero (so
        it stays below 1 even for tiny negative t), q.z = q.x * APPX(q.y) with APPX the nearest
        float32 of 2^q.y (the product only scales by a power of two: exact). floor(t) < -126
        (2^floor(t) would be a denormal, flushed) is underflow, floor(t) > 127 overflow."""
        scalar, (t,) = _prep(_F32, x)
        with quiet():
            t = _ftz32(t)
            fl = np.floor(t)
            ok = (fl >= -126) & (fl <= 127)
            k = np.where(ok, fl, np.float32(0)).astype(np.int32)
            qx = ((k + 127) << 23).view(np.float32)
            qy = _rz_add(t, np.negative(fl))
            appx = _fm("exp2_64")(qy.astype(np.float64)).astype(np.float32)
            qz = qx * appx
            _exp_specials(t, qx, qy, qz, fl < -126, fl > 127, canon=True)
        return _ret(qx, scalar), _ret(qy, scalar), _ret(qz, scalar)

    def log(self, x: Operand) -> tuple[Any, Any, Any]:
        """LOG of |t| (denormals flushed, so Exponent is in -126..127); q.z is the nearest float32
        of float64 log2|t|."""
        scalar, (t,) = _prep(_F32, x)
        with quiet():
            a = np.abs(_ftz32(t))
            qz = _fm("log2_64")(a.astype(np.float64)).astype(np.float32)
            qx, qy, qz = _log_parts(a, qz)
            nan = np.isnan(a)
            for q in (qx, qy, qz):
                _canon_nan(q, nan)
        return _ret(qx, scalar), _ret(qy, scalar), _ret(qz, scalar)

    def lit(self, x: Operand, y: Operand, w: Operand) -> tuple[Any, Any]:
        """LIT: clamps of the RTL, then destination.z = x > 0 ? |y|^w : 0 computed in
        float64 (multiplied out, or vpasm's exp2(w * log2 y)) and rounded to nearest float32
        (overflow +Inf, a denormal flushed to +0); NaNs become +NaN; a NaN x gives
        destination.z = 0 (``NaN > 0`` is false)."""
        scalar, (tx, ty, tw) = _prep(_F32, x, y, w)
        with quiet():
            tx = _ftz32(tx)

            def power(yy: Array, ww: Array) -> Array:
                _, yy, ww = lit_clamp(tx[:0], _ftz32(yy), _ftz32(ww))
                return _rn32(_powers(yy.astype(np.float64), ww.astype(np.float64),
                                     _fm("pow_64_zero_rule")))

            lx = _zero_where(tx, tx < 0)
            # Gathering the lit vertices pays for itself only when the power is a real pow.
            multiplied_out = tw.size == 1 and is_small_integer(float(tw.reshape(-1)[0]))
            lz = _lit_power(lx, ty, tw, power, compact=not multiplied_out)
            ly = _canon_nan(_widen(lx, lz.shape))
        return _ret(ly, scalar), _ret(lz, scalar)


class _Fast(Numerics):
    name = "fast"
    dtype = _F32
    description = DESCRIPTIONS["fast"]

    def _nan_out(self, r: Array) -> Array:
        return r

    def condition(self, x: Operand) -> Any:
        """Cast to float32 (round to nearest); may return ``x`` itself."""
        return np.asarray(x, dtype=np.float32)[()]

    def neg(self, x: Operand) -> Any:
        return np.negative(x)

    def add(self, a: Operand, b: Operand, out: Array | None = None) -> Any:
        return np.add(a, b, out=out)

    def sub(self, a: Operand, b: Operand, out: Array | None = None) -> Any:
        # IEEE defines a - b as a + (-b): the same bits, zero signs included.
        return np.subtract(a, b, out=out)

    def mul(self, a: Operand, b: Operand, out: Array | None = None) -> Any:
        return np.multiply(a, b, out=out)

    def mad(self, a: Operand, b: Operand, c: Operand, out: Array | None = None) -> Any:
        """``a*b`` rounded, then ``+ c`` rounded. ``out`` may be one of the operands."""
        if out is None or np.may_share_memory(out, c):
            return np.add(np.multiply(a, b), c, out=out)
        np.multiply(a, b, out=out)
        return np.add(out, c, out=out)

    def dot(self, terms: Sequence[Term]) -> Any:
        acc: Any = None
        own = False  # whether acc is a temporary of ours that may be overwritten
        for term in terms:
            v = np.multiply(*term) if isinstance(term, tuple) else term
            if acc is None:
                acc, own = v, isinstance(term, tuple)
            elif own and isinstance(acc, np.ndarray) and acc.ndim and np.shape(v) in (
                    acc.shape, ()):
                np.add(acc, v, out=acc)
            else:
                acc, own = np.add(acc, v), True
        if acc is None:
            raise ValueError("dot() needs at least one term")
        return acc

    def min(self, a: Operand, b: Operand) -> Any:
        """np.minimum: NaN propagates as NumPy likes, the sign of a zero result is unspecified."""
        return np.minimum(a, b)

    def max(self, a: Operand, b: Operand) -> Any:
        """np.maximum: see ``min``."""
        return np.maximum(a, b)

    def slt(self, a: Operand, b: Operand) -> Any:
        """IEEE ``<``: NaN compares false, -0 equals +0."""
        return np.less(a, b).astype(np.float32)

    def sge(self, a: Operand, b: Operand) -> Any:
        """IEEE ``>=``."""
        return np.greater_equal(a, b).astype(np.float32)

    def abs(self, x: Operand) -> Any:
        return np.abs(x)

    def rcp(self, x: Operand) -> Any:
        with quiet():
            return np.divide(np.float32(1.0), x, dtype=np.float32)

    def rsq(self, x: Operand) -> Any:
        with quiet():
            return np.divide(np.float32(1.0), np.sqrt(np.abs(x), dtype=np.float32))

    def floor(self, x: Operand) -> Any:
        return np.floor(x, dtype=np.float32)

    def exp(self, x: Operand) -> tuple[Any, Any, Any]:
        """EXP in float32: q.x = 2^floor(t) built from its bits (gradual underflow, so
        underflow to zero starts below -149), q.y = t - floor(t), q.z = q.x * exp2(q.y) with
        vpasm's own exp2 (`vpasm.sim.fmath`); the spec's special values where q.x is 0
        (underflow, -Inf) or +Inf (overflow, +Inf). NaN passes through."""
        scalar, (t,) = _prep(_F32, x)
        with quiet():
            fl = np.floor(t)
            qx = _pow2_f32(fl)
            qy = t - fl
            qz = qx * _fm("exp2_32")(qy)
            _exp_specials(t, qx, qy, qz, qx == 0, np.isposinf(qx), canon=False)
        return _ret(qx, scalar), _ret(qy, scalar), _ret(qz, scalar)

    def log(self, x: Operand) -> tuple[Any, Any, Any]:
        """LOG in float32 (frexp, np.log2), with the §2.14.1.10.16 special values; denormal
        inputs give exponents below -126."""
        scalar, (t,) = _prep(_F32, x)
        with quiet():
            a = np.abs(t)
            qx, qy, qz = _log_parts(a, _fm("log2_32")(a))
        return _ret(qx, scalar), _ret(qy, scalar), _ret(qz, scalar)

    def lit(self, x: Operand, y: Operand, w: Operand) -> tuple[Any, Any]:
        """LIT in float32: clamps, then x > 0 ? |y|^w : 0, with y^0 = 1."""
        scalar, (tx, ty, tw) = _prep(_F32, x, y, w)
        with quiet():
            lx = _zero_where(tx, tx < 0)

            def power(yy: Array, ww: Array) -> Array:
                # Integer powers multiplied out; others by the spec's own formula,
                # EXP(w * LOG(y)), as vpasm's float32 pow (`vpasm.sim.fmath.pow_32`). w = 0 gives
                # 1 for every base, as §2.14.1.10.17 notes.
                _, yy, ww = lit_clamp(lx[:0], yy, ww)
                return _powers(yy, ww, _fast_pow)

            # float32 exp2/log2 cost little more than the gathering would: no compaction.
            lz = _lit_power(lx, ty, tw, power, compact=False)
        return _ret(_widen(lx, lz.shape), scalar), _ret(lz, scalar)


class _Exact(Numerics):
    name = "exact"
    dtype = _F64
    description = DESCRIPTIONS["exact"]

    def condition(self, x: Operand) -> Any:
        """Cast to float64 (exact from float32); denormals kept."""
        return np.array(x, dtype=np.float64)[()]

    def add(self, a: Operand, b: Operand, out: Array | None = None) -> Any:
        scalar, (x, y) = _prep(_F64, a, b)
        with quiet():
            r = _canon_nan(x + y)
        return _store(_ret(r, scalar), out)

    def mul(self, a: Operand, b: Operand, out: Array | None = None) -> Any:
        """``0 * x = +0`` for every x (§2.14.1.11); NaN -> +NaN."""
        scalar, (x, y) = _prep(_F64, a, b)
        with quiet():
            r = _canon_nan(x * y)
            np.copyto(r, 0.0, where=(x == 0) | (y == 0))
        return _store(_ret(r, scalar), out)

    def min(self, a: Operand, b: Operand) -> Any:
        scalar, (x, y) = _prep(_F64, a, b)
        r = np.where(x < y, x, y)
        return _ret(_canon_nan(r, np.isnan(x) | np.isnan(y)), scalar)

    def max(self, a: Operand, b: Operand) -> Any:
        scalar, (x, y) = _prep(_F64, a, b)
        r = np.where(x >= y, x, y)
        return _ret(_canon_nan(r, np.isnan(x) | np.isnan(y)), scalar)

    def slt(self, a: Operand, b: Operand) -> Any:
        scalar, (x, y) = _prep(_F64, a, b)
        return _ret((_order_key(x) < _order_key(y)).astype(np.float64), scalar)

    def sge(self, a: Operand, b: Operand) -> Any:
        scalar, (x, y) = _prep(_F64, a, b)
        return _ret((_order_key(x) >= _order_key(y)).astype(np.float64), scalar)

    def abs(self, x: Operand) -> Any:
        """ABS per the RTL: ABS(-0) = -0; NaN gives +NaN."""
        scalar, (t,) = _prep(_F64, x)
        return _ret(_canon_nan(np.where(t >= 0, t, np.negative(t))), scalar)

    def rcp(self, x: Operand) -> Any:
        scalar, (t,) = _prep(_F64, x)
        with quiet():
            r = _canon_nan(1.0 / t)  # §2.14.1.10.6: RCP(1.0) = 1.0, exact in IEEE division
        return _ret(r, scalar)

    def rsq(self, x: Operand) -> Any:
        scalar, (t,) = _prep(_F64, x)
        with quiet():
            r = _canon_nan(1.0 / np.sqrt(np.abs(t)))
        return _ret(r, scalar)

    def exp(self, x: Operand) -> tuple[Any, Any, Any]:
        """EXP in float64: q.x = ldexp(1, floor(t)) (float64's own overflow and gradual
        underflow decide the special values), q.y = t - floor(t) kept below 1, q.z = q.x *
        exp2(q.y)."""
        scalar, (t,) = _prep(_F64, x)
        with quiet():
            fl = np.floor(t)
            k = np.nan_to_num(np.clip(fl, -1100, 1100), nan=0.0).astype(np.int32)
            qx = np.ldexp(1.0, k)
            # t - floor(t) can round up to 1.0 for tiny negative t: keep it in [0, 1).
            qy = np.minimum(t - fl, _EXACT_FRAC_MAX)
            qz = qx * _fm("exp2_64")(qy)
            _exp_specials(t, qx, qy, qz, qx == 0, np.isposinf(qx), canon=True)
        return _ret(qx, scalar), _ret(qy, scalar), _ret(qz, scalar)

    def log(self, x: Operand) -> tuple[Any, Any, Any]:
        """LOG in float64 (frexp, vpasm's own log2); denormals give exponents below -1022."""
        scalar, (t,) = _prep(_F64, x)
        with quiet():
            a = np.abs(t)
            qx, qy, qz = _log_parts(a, _fm("log2_64")(a))
            nan = np.isnan(a)
            for q in (qx, qy, qz):
                _canon_nan(q, nan)
        return _ret(qx, scalar), _ret(qy, scalar), _ret(qz, scalar)

    def lit(self, x: Operand, y: Operand, w: Operand) -> tuple[Any, Any]:
        """LIT in float64: the spec's clamps, x > 0 ? |y|^w : 0 (multiplied out for small
        integer powers, else vpasm's own exp2(w * log2 y) with 0 * x = +0), NaN -> +NaN."""
        scalar, (tx, ty, tw) = _prep(_F64, x, y, w)
        with quiet():
            lx = _zero_where(tx, tx < 0)

            def power(yy: Array, ww: Array) -> Array:
                _, yy, ww = lit_clamp(lx[:0], yy, ww)
                return _powers(yy, ww, _fm("pow_64_zero_rule"))

            lz = _canon_nan(_lit_power(lx, ty, tw, power, compact=False))
            ly = _canon_nan(_widen(lx, lz.shape))
        return _ret(ly, scalar), _ret(lz, scalar)


SPEC: Numerics = _Spec()
FAST: Numerics = _Fast()
EXACT: Numerics = _Exact()
POLICIES: dict[str, Numerics] = {"spec": SPEC, "fast": FAST, "exact": EXACT}


def get(name: str) -> Numerics:
    """The policy called ``name`` (``spec``, ``fast`` or ``exact``)."""
    try:
        return POLICIES[name]
    except KeyError:
        raise ValueError(
            f"unknown numerics policy {name!r}: choose one of {', '.join(NAMES)}") from None
