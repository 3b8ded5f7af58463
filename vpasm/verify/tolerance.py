"""How far two correct implementations of a program may disagree, vertex by vertex.

A forward error analysis over the program, in float64: every register component carries a value
(the spec's semantics, exact arithmetic) and a bound on how far any implementation that follows
§2.14.1.10-2.14.1.11 may stray from it, built from the spec's own precision clauses:

* each rounded add or multiply: one float32 ulp of the result (round toward zero is within one
  ulp of the exact value, round to nearest within half of one) plus 2^-126 for a result that a
  side may flush where the other keeps a denormal; a dot product or MAD may be evaluated in another
  order or fused on the GL side, so its sums get an ulp of the sum of the terms' magnitudes;
* RCP and RSQ: a relative 2^-22 (§2.14.1.10.6-7), plus the propagated input error;
* EXP and LOG: 2^-11 on the approximate z component (§2.14.1.10.15-16), exact x and y;
* LIT: the EXP/LOG combination for its power (§2.14.1.11), i.e. a relative
  (1 + ln 2 |w|) 2^-11, plus the propagated errors of y and w;
* comparisons (SLT, SGE), floors (ARL, EXP, LOG's exponent) and LIT's x > 0 test may go either
  way when their operands are within their bounds of the decision point: the bound then covers
  both outcomes (1 for SLT/SGE, infinite where a relative address or an exponent may change);
* inputs: exact, except denormals, which either side may flush (2^-126).

The bound is on each side's distance from the exact value, so two sides may differ by twice
the bound: that is the tolerance. Where the true value is near FLT_MAX one side may round to Inf
and the other not: the bound is infinite there (an "unbounded" vertex, reported as such).
Non-finite results are compared as such (both NaN, or the same infinity).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..asm.errors import InputError
from ..asm.semantics import Arithmetic, Machine
from ..sim import numerics as nm
from ..sim.backends import RunInputs, full_attribute, gather

EPS32 = 2.0**-23  # an ulp of float32 relative to the value (upper bound for normal numbers)
TINY = 2.0**-126  # smallest normal float32: a flushed denormal differs by less than this
FLT_MAX = float(np.finfo(np.float32).max)
APPX = 2.0**-11  # §2.14.1.10.15-16: EXP/LOG approximations
RCP_REL = 2.0**-22  # §2.14.1.10.6-7: RCP/RSQ relative precision
INF = np.inf


@dataclass
class Bounded:
    """A per-vertex value and the bound on its error."""

    v: np.ndarray
    e: np.ndarray


def _rho(v: np.ndarray) -> np.ndarray:
    """One rounding of a float32 result near ``v`` (either side's rounding, either mode)."""
    with np.errstate(all="ignore"):
        return np.abs(v) * EPS32 + TINY


def _finish(v: np.ndarray, e: np.ndarray) -> Bounded:
    with np.errstate(all="ignore"):
        e = np.where(np.abs(v) + e >= FLT_MAX, INF, e)  # may overflow on one side only
        e = np.where(np.isnan(e), INF, e)
    return Bounded(v, e)


def _mul(a: Bounded, b: Bounded, signed: bool = False) -> Bounded:
    with np.errstate(all="ignore"):
        v = a.v * b.v
        e = np.abs(a.v) * b.e + np.abs(b.v) * a.e + a.e * b.e + _rho(v)
        zero_a, zero_b = (a.v == 0) & (a.e == 0), (b.v == 0) & (b.e == 0)
        exact_zero = zero_a | zero_b
        # §2.14.1.11: 0 * x = +0 ... (``signed``: a policy that keeps IEEE's sign there)
        zero = np.where(np.signbit(a.v) != np.signbit(b.v), -0.0, 0.0) if signed else 0.0
        v = np.where(exact_zero, zero, v)
        # ... but a side that multiplies as IEEE does (fast, GL) gives NaN for 0 * Inf: where
        # the other factor is or may be non-finite, the product is unbounded.
        tame_a = np.isfinite(a.v) & np.isfinite(a.e)
        tame_b = np.isfinite(b.v) & np.isfinite(b.e)
        tame = np.where(zero_a, tame_b, True) & np.where(zero_b, tame_a, True)
        e = np.where(exact_zero, np.where(tame, 0.0, INF), e)
    return _finish(v, e)


def _add(a: Bounded, b: Bounded, magnitude: np.ndarray | None = None) -> Bounded:
    with np.errstate(all="ignore"):
        v = a.v + b.v
        mag = np.abs(v) if magnitude is None else magnitude
        e = a.e + b.e + mag * EPS32 + TINY
    return _finish(v, e)


def _rcp(t: Bounded, clamped: bool) -> Bounded:
    with np.errstate(all="ignore"):
        v = 1.0 / t.v
        e = t.e / (t.v * t.v) + np.abs(v) * RCP_REL + _rho(v)
        e = np.where(_uncertain(t.v, t.e) & (t.e > 0), INF, e)
        e = np.where(t.e == 0, np.abs(v) * RCP_REL + _rho(v), e)
        if clamped:
            v = np.copysign(np.clip(np.abs(v), 2.0**-64, 2.0**64), v)
    return _finish(v, np.where(np.isfinite(v), e, np.where(t.e > 0, INF, 0.0)))


def _uncertain(decision: np.ndarray, width: np.ndarray) -> np.ndarray:
    """Where a comparison against ``decision`` (distance from the threshold) may flip."""
    with np.errstate(all="ignore"):
        return ~(np.abs(decision) > width)


def _order_key(v: np.ndarray) -> np.ndarray:
    """float64 values as int64 keys in the §2.14.1.11 total order: -NaN < -Inf < ... < -0 <
    +0 < ... < +Inf < +NaN (every NaN of one sign alike: NaN results carry no payload)."""
    i = np.asarray(v, dtype=np.float64).view(np.int64)
    mag = i & np.int64(0x7FFFFFFFFFFFFFFF)
    mag = np.minimum(mag, np.int64(0x7FF0000000000001))  # NaNs of one sign: one key
    return np.where(i < 0, -mag - 1, mag)


@dataclass(frozen=True)
class ZeroRules:
    """How a policy orders and signs zeros and NaNs where the model's value must follow it
    exactly (an exact value feeds a later SLT/SGE, and an RCP of a zero is an infinity of the
    zero's sign). Read off the policy itself (`of`), so that no policy is named here; the
    defaults are the spec's: the §2.14.1.11 total order, ``0 * x = +0``, and MIN/MAX/ABS as the
    RTL writes them (``a < b ? a : b``, ``a >= b ? a : b``, ``t >= 0 ? t : -t``)."""

    total_order: bool = True  # SLT/SGE: -NaN < -Inf < ... < -0 < +0 < ... < +Inf < +NaN
    signed_products: bool = False  # an exact zero product has IEEE's sign, not +0
    abs_negative_zero: bool = True  # the sign bit of ABS(-0)
    min_zeros: tuple[bool, bool] = (True, False)  # sign bits of MIN(+0, -0), MIN(-0, +0)
    max_zeros: tuple[bool, bool] = (False, True)  # sign bits of MAX(+0, -0), MAX(-0, +0)
    #: MIN/MAX of a NaN operand are NaN (§2.14.1.11); the NV2A orders NaNs' raw bits with the
    #: numbers and returns an operand instead, which the model does not follow: there it
    #: claims nothing (an unbounded error).
    nan_min_max: bool = True

    @classmethod
    def of(cls, policy: Any) -> ZeroRules:
        def sign(x: Any) -> bool:
            return bool(np.signbit(x))

        pairs = ((0.0, -0.0), (-0.0, 0.0))
        nan = float("nan")
        nans = [policy.min(nan, 1.0), policy.min(1.0, nan), policy.max(nan, 1.0),
                policy.max(1.0, nan)]
        return cls(bool(policy.slt(-0.0, 0.0)), sign(policy.mul(0.0, -1.0)),
                   sign(policy.abs(-0.0)),
                   (sign(policy.min(*pairs[0])), sign(policy.min(*pairs[1]))),
                   (sign(policy.max(*pairs[0])), sign(policy.max(*pairs[1]))),
                   all(bool(np.isnan(x)) for x in nans))


def _order_key(v: np.ndarray) -> np.ndarray:
    """float64 values as int64 keys in the §2.14.1.11 total order: -NaN < -Inf < ... < -0 <
    +0 < ... < +Inf < +NaN (every NaN of one sign alike: NaN results carry no payload)."""
    i = np.asarray(v, dtype=np.float64).view(np.int64)
    mag = i & np.int64(0x7FFFFFFFFFFFFFFF)
    mag = np.minimum(mag, np.int64(0x7FF0000000000001))  # NaNs of one sign: one key
    return np.where(i < 0, -mag - 1, mag)


def _zeros(v: np.ndarray, a: np.ndarray, b: np.ndarray, signs: tuple[bool, bool]
           ) -> np.ndarray:
    """``v`` where a and b are zeros of opposite signs replaced by the zero of ``signs``
    ((+0, -0) first, then (-0, +0))."""
    mixed = (a == 0) & (b == 0) & (np.signbit(a) != np.signbit(b))
    first = np.where(signs[0], -0.0, 0.0)
    second = np.where(signs[1], -0.0, 0.0)
    return np.where(mixed, np.where(np.signbit(b), first, second), v)


def _plus_nan(v: np.ndarray, *operands: np.ndarray) -> np.ndarray:
    """``v`` with +NaN wherever an operand is NaN (§2.14.1.11: NaN results are +NaN)."""
    nan = np.zeros(np.shape(v), dtype=bool)
    for x in operands:
        nan |= np.isnan(x)
    return np.where(nan, np.nan, v)


class Bounds(Arithmetic):
    """The instructions' arithmetic on `Bounded` values over ``n`` vertices: each operation's
    exact result and the bound on its error (the rules in this module's docstring).

    ``rules``: where the model's value follows the checked policy's zeros and order (see
    `ZeroRules`). The model's value must be the one that policy's sides compute: with IEEE's
    order under spec, SLT(-0, +0) was 0 in the model and 1 on both sides, and the bound was
    built around the wrong value (issue 27 item 20)."""

    def __init__(self, n: int, rules: ZeroRules | None = None) -> None:
        self.n = n
        self.rules = rules or ZeroRules()

    def _less(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        if self.rules.total_order:
            return _order_key(a) < _order_key(b)
        with np.errstate(all="ignore"):
            return a < b

    def const(self, x: float) -> Bounded:
        return Bounded(np.full(self.n, x), np.zeros(self.n))

    def neg(self, x: Bounded) -> Bounded:
        return Bounded(-x.v, x.e)

    def add(self, a: Bounded, b: Bounded) -> Bounded:
        return _add(a, b)

    def mul(self, a: Bounded, b: Bounded) -> Bounded:
        return _mul(a, b, self.rules.signed_products)

    def dot(self, terms: Sequence[Any]) -> Bounded:
        """Any order of summation (GL may reassociate or fuse), so each sum's rounding is an ulp
        of the sum of the terms' magnitudes."""
        values = [_mul(*t, self.rules.signed_products) if isinstance(t, tuple) else t
                  for t in terms]
        mag = sum(np.abs(t.v) + t.e for t in values)
        acc = values[0]
        for t in values[1:]:
            acc = _add(acc, t, magnitude=mag)
        return acc

    # MIN, MAX and ABS as the RTL writes them (``a < b ? a : b``, ``a >= b ? a : b``,
    # ``t >= 0 ? t : -t``), NaN results +NaN: the sign of a zero they pass on is the one the
    # spec's sides compute (np.minimum / np.maximum / np.abs choose other signs: ABS(-0) is
    # -0 here, MAX(+0, -0) is +0), and it decides a later SLT/SGE in the total order.
    def _select(self, v: np.ndarray, a: Bounded, b: Bounded) -> Bounded:
        e = np.maximum(a.e, b.e)
        if not self.rules.nan_min_max:
            e = np.where(np.isnan(a.v) | np.isnan(b.v), np.inf, e)
        return Bounded(_plus_nan(v, a.v, b.v), e)

    def min(self, a: Bounded, b: Bounded) -> Bounded:
        with np.errstate(all="ignore"):
            v = _zeros(np.where(a.v < b.v, a.v, b.v), a.v, b.v, self.rules.min_zeros)
        return self._select(v, a, b)

    def max(self, a: Bounded, b: Bounded) -> Bounded:
        with np.errstate(all="ignore"):
            v = _zeros(np.where(a.v >= b.v, a.v, b.v), a.v, b.v, self.rules.max_zeros)
        return self._select(v, a, b)

    @staticmethod
    def _compare(v: np.ndarray, a: Bounded, b: Bounded) -> Bounded:
        with np.errstate(all="ignore"):
            flip = _uncertain(a.v - b.v, a.e + b.e) & ~((a.e == 0) & (b.e == 0))
        return Bounded(v.astype(np.float64), np.where(flip, 1.0, 0.0))

    def slt(self, a: Bounded, b: Bounded) -> Bounded:
        return self._compare(self._less(a.v, b.v), a, b)

    def sge(self, a: Bounded, b: Bounded) -> Bounded:
        if self.rules.total_order:
            return self._compare(~self._less(a.v, b.v), a, b)
        with np.errstate(all="ignore"):
            return self._compare(a.v >= b.v, a, b)

    def abs(self, x: Bounded) -> Bounded:
        with np.errstate(all="ignore"):
            v = np.where(x.v >= 0, x.v, -x.v)
        v = np.where((x.v == 0) & np.signbit(x.v), -0.0 if self.rules.abs_negative_zero
                     else 0.0, v)
        return Bounded(_plus_nan(v, x.v), x.e)

    @staticmethod
    def arl(t: Bounded) -> Bounded:
        """A0 as a float64 value; its "error" is Inf where the two sides' floors may differ
        (t within its bound of an integer), else 0."""
        with np.errstate(all="ignore"):
            f = np.floor(t.v)
            near = np.minimum(t.v - f, f + 1 - t.v)
            a0 = np.clip(np.where(np.isfinite(t.v), f, 1e9), -1e9, 1e9)
            unsure = _uncertain(near, t.e) & (t.e > 0)
        return Bounded(a0, np.where(unsure, INF, 0.0))

    @staticmethod
    def rcp(t: Bounded) -> Bounded:
        return _rcp(t, clamped=False)

    @staticmethod
    def rcc(t: Bounded) -> Bounded:
        return _rcp(t, clamped=True)

    @staticmethod
    def rsq(t: Bounded) -> Bounded:
        with np.errstate(all="ignore"):
            a = np.abs(t.v)
            v = 1.0 / np.sqrt(a)
            e = 0.5 * np.abs(v) * t.e / a + np.abs(v) * RCP_REL + _rho(v)
            e = np.where((t.e > 0) & _uncertain(a, t.e), INF, e)
        return _finish(v, np.where(np.isfinite(v), e, np.where(t.e > 0, INF, 0.0)))

    @staticmethod
    def exp(t: Bounded) -> list[Bounded]:
        with np.errstate(all="ignore"):
            f = np.floor(t.v)
            near = np.minimum(t.v - f, f + 1 - t.v)
            jump = _uncertain(near, t.e) & (t.e > 0)
            qx = np.exp2(f)
            qy = t.v - f
            qz = np.exp2(t.v)
            ex = np.where(jump, INF, 0.0)
            ey = np.where(jump, INF, t.e + _rho(qy))
            ez = qz * np.log(2) * t.e + APPX * qx + _rho(qz)
            out = [_finish(qx, ex), _finish(qy, ey), _finish(qz, ez)]
            # EXP's underflow special value (0, 0, 0, 1): below 2^-149 on every side; between
            # 2^-149 and 2^-127 a side that keeps denormals (fast) gives 2^floor(t) and the
            # fraction where a flushing side (spec, GL) gives 0.
            under = f < -149
            maybe = (f < -126) & ~under
            for b, edge in zip(out, (TINY, 1.0, TINY), strict=True):
                b.v = np.where(under | maybe, 0.0, b.v)
                b.e = np.where(under & (t.e == 0), 0.0, np.where(under, INF, b.e))
                b.e = np.where(maybe, np.maximum(b.e, edge), b.e)
            # EXP's overflow special value (+Inf, 0, +Inf): a float32 side overflows from
            # floor(t) = 128 on and gives y = 0 where a float64 side (exact) keeps the fraction,
            # so y is either; EXP(+-Inf) has y = 0 on every side.
            y = out[1]
            y.e = np.where(f >= 128, np.maximum(y.e, np.abs(y.v)), y.e)
            infinite = np.isinf(t.v) & (t.e == 0)
            y.v = np.where(infinite, 0.0, y.v)
            y.e = np.where(infinite, 0.0, y.e)
        return out

    @staticmethod
    def log(t: Bounded) -> list[Bounded]:
        with np.errstate(all="ignore"):
            a = np.abs(t.v)
            m, ex = np.frexp(a)
            qx = (ex - 1).astype(np.float64)
            qy = m * 2.0
            qz = np.log2(a)
            near = np.abs(a - np.exp2(np.round(np.log2(a))))
            jump = (t.e > 0) & (_uncertain(near, t.e) | _uncertain(a, t.e))
            ey = t.e * np.exp2(-qx) + _rho(qy)
            ez = t.e / (a * np.log(2)) + APPX + _rho(qz)
            # §2.14.1.10.16's special values: LOG(+-0) = (-Inf, 1, -Inf), LOG(+-Inf) = (+Inf,
            # 1, +Inf), NaN in, NaN out (frexp gives -1, 0 or NaN's there).
            special = (a == 0) | np.isinf(a)
            qx = np.where(special, qz, np.where(np.isnan(a), np.nan, qx))
            qy = np.where(special, 1.0, np.where(np.isnan(a), np.nan, qy))
            ey = np.where(special & (t.e == 0), 0.0, ey)
        return [_finish(qx, np.where(jump, INF, 0.0)), _finish(qy, np.where(jump, INF, ey)),
                _finish(qz, np.where(jump, INF, ez))]

    @staticmethod
    def lit(x: Bounded, y: Bounded, w: Bounded) -> list[Bounded]:
        c = 128.0 - 1.0 / 256.0
        with np.errstate(all="ignore"):
            lx = np.where(x.v < 0, 0.0, x.v)
            yy = np.where(y.v < 0, 0.0, y.v)
            ww = np.clip(w.v, -c, c)
            z = np.where(ww == 0, 1.0, np.power(yy, ww))
            ez = (np.abs(ww * z / yy) * y.e + np.abs(z * np.log(yy)) * w.e
                  + np.abs(z) * (1 + np.log(2) * np.abs(ww)) * APPX + _rho(z))
            ez = np.where(ww == 0, w.e * np.abs(np.log(yy)), ez)
            near0 = (y.e > 0) & _uncertain(yy, y.e)
            # y may be 0 on one side: 0^w is 0 (w > 0), 1 (w = 0) or +Inf (w < 0).
            ez = np.where(near0, np.where(ww < 0, INF, np.power(yy + y.e, ww) + APPX), ez)
            ez = np.where(np.isnan(ez), INF, ez)
            lit_sure = (lx > 0) & ~(_uncertain(x.v, x.e) & (x.e > 0))
            dark = ~(lx > 0) & ~(_uncertain(x.v, x.e) & (x.e > 0))
            vz = np.where(lx > 0, z, 0.0)
            ez = np.where(lit_sure, ez, np.where(dark, 0.0, np.abs(z) + ez))
        return [Bounded(lx, x.e), _finish(vz, ez)]


class _F64:
    """full_attribute's policy argument for an unconditioned float64 copy."""

    dtype = np.dtype(np.float64)

    @staticmethod
    def condition(x: np.ndarray) -> np.ndarray:
        return np.asarray(x, dtype=np.float64)


class BoundReads:
    """The error model's reads: inputs are exact, but for denormals, which either side may
    flush; a relative read is unbounded where A0 may differ between the sides."""

    def __init__(self, inputs: RunInputs) -> None:
        self.inputs, self.n = inputs, inputs.n
        self.consts = np.asarray(inputs.constants, dtype=np.float64)

    @staticmethod
    def _input(x: np.ndarray) -> Bounded:
        x = np.asarray(x, dtype=np.float64)
        e = np.where((x != 0) & (np.abs(x) < TINY), TINY, 0.0)  # either side may flush
        return Bounded(x, e)

    def attribute(self, index: int, comp: int) -> Bounded:
        data = full_attribute(self.inputs.attributes[index], _F64)
        return self._input(np.broadcast_to(data[:, comp], (self.n,)))

    def parameter(self, index: int, comp: int) -> Bounded:
        return self._input(np.full(self.n, self.consts[index, comp]))

    def relative(self, a0: Bounded, offset: int, comp: int) -> Bounded:
        b = self._input(gather(a0.v, offset, self.consts[:, comp]))
        return Bounded(b.v, np.where(a0.e > 0, INF, b.e))

    def write_parameter(self, index: int, comp: int, value: Any) -> None:
        raise InputError("the error model covers vertex programs, not state programs")


def output_bounds(inputs: RunInputs) -> tuple[dict[int, np.ndarray], Machine]:
    """{output index: (n, 4) tolerance} for the requested outputs, and the machine that
    computed them (its registers hold `Bounded` values). The model bounds how far *each* side
    may be from the exact value; two sides may then differ by twice that."""
    rules = ZeroRules.of(nm.get(inputs.numerics))
    machine = Machine(inputs.program, Bounds(inputs.n, rules), BoundReads(inputs)).run()
    out = {o: 2.0 * np.stack([machine.outputs[o][c].e for c in range(4)], axis=1)
           for o in inputs.outputs}
    return out, machine
