"""Tests of the numerics policies (vpasm.sim.numerics) against §2.14.1.10/§2.14.1.11, an independent
exact oracle (fractions.Fraction) and the NV2A hardware facts the design notes record."""

from __future__ import annotations

import math
from fractions import Fraction
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from vpasm.sim import numerics as nm
from vpasm.sim.numerics import CANONICAL_NAN_BITS, EXACT, FAST, FLT_MAX, FLT_MIN, SPEC

# spec and exact silence NumPy's floating point warnings themselves; fast leaves that to the
# caller (numerics.quiet), so any warning here is a defect.
pytestmark = pytest.mark.filterwarnings("error")

f32 = np.float32
INF = float("inf")
ALL = [SPEC, FAST, EXACT]
STRICT = [SPEC, EXACT]  # the policies that keep the spec's semantic rules


def bits(x: Any) -> Any:
    """Bit pattern(s) of float32 or float64 value(s), as unsigned integers."""
    a = np.asarray(x)
    if a.dtype.kind != "f":
        return a
    return a.view(np.uint32 if a.dtype == np.float32 else np.uint64)


def from_bits(b: int) -> np.float32:
    return np.uint32(b).view(np.float32)


def canon_bits(p: nm.Numerics) -> int:
    return CANONICAL_NAN_BITS if p.dtype == np.float32 else 0x7FF8000000000000


def assert_bits(got: Any, want: Any) -> None:
    got, want = np.asarray(got), np.asarray(want, dtype=np.asarray(got).dtype)
    assert got.dtype == want.dtype
    assert np.array_equal(bits(got), bits(want)), f"{got!r} (bits {bits(got)}) != {want!r}"


def is_canon_nan(p: nm.Numerics, x: Any) -> bool:
    return bool(np.all(bits(x) == canon_bits(p)))


NEG_NAN = from_bits(0xFFC00000)
NAN_PAYLOAD = from_bits(0x7F800001)  # a signalling-looking positive NaN
DENORM = from_bits(0x00000001)
BIG_DENORM = from_bits(0x007FFFFF)

# ---------------------------------------------------------------------------------------------
# The exact oracle for the spec's round-toward-zero add and multiply


def ftz(x: np.float32) -> np.float32:
    if x != 0 and abs(x) < FLT_MIN:
        return f32(math.copysign(0.0, float(x)))
    return x


def rz(q: Fraction) -> np.float32:
    """The float32 nearest to q toward zero, with the spec's flush and overflow rules."""
    neg, m = q < 0, abs(q)
    e = m.numerator.bit_length() - m.denominator.bit_length()
    if Fraction(2) ** e > m:
        e -= 1
    assert Fraction(2) ** e <= m < Fraction(2) ** (e + 1)
    if e < -126:
        value = 0.0
    elif e > 127:
        value = float(FLT_MAX)
    else:
        n = math.floor(m * Fraction(2) ** (23 - e))
        value = float(Fraction(n) * Fraction(2) ** (e - 23))
    return f32(-value if neg else value)


def oracle_add(a: np.float32, b: np.float32) -> np.float32:
    a, b = ftz(a), ftz(b)
    if np.isnan(a) or np.isnan(b):
        return from_bits(CANONICAL_NAN_BITS)
    if np.isinf(a) or np.isinf(b):
        if np.isinf(a) and np.isinf(b) and np.signbit(a) != np.signbit(b):
            return from_bits(CANONICAL_NAN_BITS)
        return a if np.isinf(a) else b
    q = Fraction(float(a)) + Fraction(float(b))
    if q == 0:
        return f32(-0.0) if (np.signbit(a) and np.signbit(b)) else f32(0.0)
    return rz(q)


def oracle_mul(a: np.float32, b: np.float32) -> np.float32:
    a, b = ftz(a), ftz(b)
    if a == 0 or b == 0:
        return f32(0.0)
    if np.isnan(a) or np.isnan(b):
        return from_bits(CANONICAL_NAN_BITS)
    if np.isinf(a) or np.isinf(b):
        return f32(-INF) if np.signbit(a) != np.signbit(b) else f32(INF)
    return rz(Fraction(float(a)) * Fraction(float(b)))


def test_oracle_itself() -> None:
    # The oracle must be right before it judges anything.
    assert rz(Fraction(1) - Fraction(1, 2**60)) == np.nextafter(f32(1), f32(0))
    assert rz(Fraction(-3, 2)) == f32(-1.5)
    assert rz(Fraction(2) ** 130) == FLT_MAX
    assert bits(rz(-(Fraction(2) ** -130))) == 0x80000000


EXTREMES = [0.0, -0.0, 1.0, -1.0, float(FLT_MIN), -float(FLT_MIN), float(DENORM),
            -float(DENORM), float(BIG_DENORM), float(FLT_MAX), -float(FLT_MAX), INF, -INF,
            float("nan"), 1.5, -2.33, 100.0, 2.0**-60, 1e30, -1e-30]
f32_any = st.one_of(
    st.floats(width=32, allow_nan=True, allow_infinity=True, allow_subnormal=True),
    st.sampled_from(EXTREMES),
    st.integers(0, 2**32 - 1).map(lambda b: float(from_bits(b))),  # any pattern, -NaN too
).map(f32)


@st.composite
def far_pairs(draw: Any) -> tuple[np.float32, np.float32]:
    """Opposite signs, magnitudes apart by more than 2^30: the TwoSum residual matters."""
    mant_a = draw(st.integers(0, 2**23 - 1))
    mant_b = draw(st.integers(0, 2**23 - 1))
    ea = draw(st.integers(-95, 127))
    gap = draw(st.integers(31, 31 + 60))
    eb = max(ea - gap, -126)
    a = f32((1 + mant_a / 2**23) * 2.0**ea)
    b = f32((1 + mant_b / 2**23) * 2.0**eb)
    if draw(st.booleans()):
        a = -a
    else:
        b = -b
    return (a, b) if draw(st.booleans()) else (b, a)


pairs = st.one_of(st.tuples(f32_any, f32_any), far_pairs())


@settings(max_examples=600, deadline=None)
@given(pairs)
def test_spec_add_rounds_toward_zero(ab: tuple[np.float32, np.float32]) -> None:
    a, b = ab
    want = oracle_add(a, b)
    assert_bits(SPEC.add(a, b), want)
    assert_bits(SPEC.add(np.array([a]), np.array([b])), [want])
    assert_bits(SPEC.sub(a, -b), want)


@settings(max_examples=600, deadline=None)
@given(pairs)
def test_spec_mul_rounds_toward_zero(ab: tuple[np.float32, np.float32]) -> None:
    a, b = ab
    want = oracle_mul(a, b)
    assert_bits(SPEC.mul(a, b), want)
    assert_bits(SPEC.mul(np.array([a, a]), b), [want, want])


@settings(max_examples=60, deadline=None)
@given(st.lists(pairs, min_size=1, max_size=40))
def test_spec_add_mul_vectorised(ps: list[tuple[np.float32, np.float32]]) -> None:
    a = np.array([p[0] for p in ps], dtype=np.float32)
    b = np.array([p[1] for p in ps], dtype=np.float32)
    assert_bits(SPEC.add(a, b), [oracle_add(x, y) for x, y in ps])
    assert_bits(SPEC.mul(a, b), [oracle_mul(x, y) for x, y in ps])


def test_spec_add_mul_random_bulk() -> None:
    rng = np.random.default_rng(20240611)
    n = 3000
    a = rng.integers(0, 2**32, n, dtype=np.uint64).astype(np.uint32).view(np.float32)
    b = rng.integers(0, 2**32, n, dtype=np.uint64).astype(np.uint32).view(np.float32)
    # and operands of similar size, where cancellation and the exact-sum cases live
    c = rng.normal(0, 1000, n).astype(np.float32)
    d = (-c * rng.uniform(0.5, 2, n)).astype(np.float32)
    for x, y in ((a, b), (c, d), (c, a)):
        assert_bits(SPEC.add(x, y), [oracle_add(p, q) for p, q in zip(x, y, strict=True)])
        assert_bits(SPEC.mul(x, y), [oracle_mul(p, q) for p, q in zip(x, y, strict=True)])


@pytest.mark.parametrize(("a", "b", "want"), [
    (1.0, -(2.0**-60), float(np.nextafter(f32(1), f32(0)))),  # TwoSum residual steps down
    (-1.0, 2.0**-60, -float(np.nextafter(f32(1), f32(0)))),
    (1.0, 2.0**-60, 1.0),
    (1.0, -(2.0**-40), float(np.nextafter(f32(1), f32(0)))),  # exact in float64, off grid
    (float(FLT_MAX), float(FLT_MAX), float(FLT_MAX)),  # overflow truncates, never Inf
    (-float(FLT_MAX), -float(FLT_MAX), -float(FLT_MAX)),
    (INF, float(FLT_MAX), INF),
    (-INF, 1.0, -INF),
    (1.5 * float(FLT_MIN), -float(FLT_MIN), 0.0),  # denormal result flushed
    (-1.5 * float(FLT_MIN), float(FLT_MIN), -0.0),  # ... keeping its sign
    (1.0, float(DENORM), 1.0),  # a denormal operand is a zero
    (-0.0, -float(DENORM), -0.0),
    (-0.0, 0.0, 0.0),
    (-0.0, -0.0, -0.0),
    (2.0, -2.0, 0.0),
    # TwoSum's intermediate s - a overflows here although s does not
    (float(from_bits(0xF3C00000)), float(FLT_MAX), float(from_bits(0x7F7FFFFD))),
    (float(from_bits(0x7F7FFFFF)), float(from_bits(0xF3C00000)), float(from_bits(0x7F7FFFFD))),
    (float(from_bits(0xFE7FFFFE)), float(FLT_MAX), float(from_bits(0x7F3FFFFF))),
    (float(from_bits(0x7E7FFFFE)), -float(FLT_MAX), -float(from_bits(0x7F3FFFFF))),
])
def test_spec_add_cases(a: float, b: float, want: float) -> None:
    assert_bits(SPEC.add(f32(a), f32(b)), f32(want))


def test_spec_add_near_overflow() -> None:
    """Every pair of values near FLT_MAX, both signs, against the oracle."""
    top = np.uint32(0x7F7FFFFF)
    near = [top - k for k in range(12)]
    near += [np.uint32(((e + 127) << 23) | m) for e in (102, 103, 104, 126, 127)
             for m in (0, 1, 0x400000, 0x7FFFFF)]
    v = np.array(near, np.uint32).view(np.float32)
    v = np.concatenate([v, -v])
    a, b = (g.ravel() for g in np.meshgrid(v, v))
    assert_bits(SPEC.add(a, b), [oracle_add(x, y) for x, y in zip(a, b, strict=True)])


def test_spec_add_nan_is_canonical() -> None:
    for a, b in ((INF, -INF), (float(NEG_NAN), 1.0), (1.0, float(NAN_PAYLOAD))):
        assert is_canon_nan(SPEC, SPEC.add(f32(a), f32(b)))


@pytest.mark.parametrize(("a", "b", "want"), [
    (float(FLT_MAX), 2.0, float(FLT_MAX)),
    (-float(FLT_MAX), 2.0, -float(FLT_MAX)),
    (float(FLT_MIN), 0.5, 0.0),
    (-float(FLT_MIN), 0.5, -0.0),
    (INF, -2.0, -INF),
    (0.1, 3.0, float(np.nextafter(f32(0.3), f32(0)))),  # 0.30000000447 truncated down
])
def test_spec_mul_cases(a: float, b: float, want: float) -> None:
    assert_bits(SPEC.mul(f32(a), f32(b)), f32(want))


# ---------------------------------------------------------------------------------------------
# The Xbox (NV2A) facts


def test_hw_add_rounds_toward_zero() -> None:
    got = SPEC.add(f32(-2.33), f32(-100))
    assert_bits(got, f32(-102.329994))
    assert bits(got) != bits(f32(-2.33) + f32(-100))  # round to nearest gives -102.330002
    assert_bits(FAST.add(f32(-2.33), f32(-100)), f32(-102.330002))


@pytest.mark.parametrize("policy", STRICT)
def test_hw_zero_times_anything(policy: nm.Numerics) -> None:
    for z in (0.0, -0.0):
        for x in (INF, -INF, float("nan"), float(NEG_NAN), -5.0, float(FLT_MAX)):
            for a, b in ((z, x), (x, z)):
                r = policy.mul(policy.condition(a), policy.condition(b))
                assert_bits(r, np.zeros((), policy.dtype))
                r = policy.mad(policy.condition(a), policy.condition(b), policy.condition(0.0))
                assert_bits(r, np.zeros((), policy.dtype))
                r = policy.dot([(policy.condition(a), policy.condition(b))] * 4)
                assert_bits(r, np.zeros((), policy.dtype))


def test_fast_zero_times_inf_is_ieee() -> None:
    with nm.quiet():
        assert np.isnan(FAST.mul(f32(0), f32(INF)))


def test_hw_rsq_25() -> None:
    assert_bits(SPEC.rsq(f32(25)), f32(0.2))


def test_hw_rcp_smallest_normal() -> None:
    r = SPEC.rcp(FLT_MIN)
    assert_bits(r, f32(2.0**126))
    assert float(r) == pytest.approx(8.507059e37, rel=1e-7)


def test_hw_rcp_flt_max_is_zero() -> None:
    assert_bits(SPEC.rcp(FLT_MAX), f32(0.0))
    assert_bits(SPEC.rcp(-FLT_MAX), f32(-0.0))
    assert FAST.rcp(FLT_MAX) != 0  # IEEE keeps the denormal


def test_hw_rcp_negative_denormal() -> None:
    assert_bits(SPEC.rcp(-DENORM), f32(-INF))
    assert_bits(SPEC.rcp(-BIG_DENORM), f32(-INF))
    assert_bits(SPEC.rcp(BIG_DENORM), f32(INF))


# ---------------------------------------------------------------------------------------------
# Special values of RCP, RSQ, RCC, EXP, LOG, LIT


def c(policy: nm.Numerics, x: float) -> Any:
    return policy.condition(x)


@pytest.mark.parametrize("policy", ALL)
def test_rcp_specials(policy: nm.Numerics) -> None:
    z = np.zeros((), policy.dtype)
    for x, want in ((1.0, 1.0), (-1.0, -1.0), (0.0, INF), (-0.0, -INF), (INF, 0.0),
                    (-INF, -0.0), (2.0, 0.5), (4.0, 0.25)):
        assert_bits(policy.rcp(c(policy, x)), z + want if want != 0 else np.copysign(z, want))
    # §2.14.1.10.6: RCP(1.0) is exactly 1.0, also on arrays
    assert_bits(policy.rcp(np.ones(7, policy.dtype)), np.ones(7, policy.dtype))


@pytest.mark.parametrize("policy", STRICT)
def test_rcp_rsq_nan(policy: nm.Numerics) -> None:
    for x in (float("nan"), float(NEG_NAN), float(NAN_PAYLOAD)):
        assert is_canon_nan(policy, policy.rcp(c(policy, x)))
        assert is_canon_nan(policy, policy.rsq(c(policy, x)))
        assert is_canon_nan(policy, policy.rcc(c(policy, x)))


@pytest.mark.parametrize("policy", ALL)
def test_rsq_specials(policy: nm.Numerics) -> None:
    for x, want in ((0.0, INF), (-0.0, INF), (INF, 0.0), (-INF, 0.0), (1.0, 1.0), (4.0, 0.5),
                    (-4.0, 0.5), (0.25, 2.0)):
        assert_bits(policy.rsq(c(policy, x)), np.asarray(want, policy.dtype))


@pytest.mark.parametrize("policy", ALL)
def test_rcc(policy: nm.Numerics) -> None:
    hi, lo = float(2.0**64), float(2.0**-64)
    cases = [(0.0, hi), (-0.0, -hi), (INF, lo), (-INF, -lo), (1.0, 1.0), (-1.0, -1.0),
             (2.0**70, lo), (-(2.0**70), -lo), (2.0**-70, hi), (-(2.0**-70), -hi), (4.0, 0.25)]
    for x, want in cases:
        assert_bits(policy.rcc(c(policy, x)), np.asarray(want, policy.dtype))
    # the clamp constants are the bit patterns of NV_vertex_program1_1
    assert bits(SPEC.rcc(f32(0))) == 0x5F800000
    assert bits(SPEC.rcc(f32(-0.0))) == 0xDF800000
    assert bits(SPEC.rcc(f32(INF))) == 0x1F800000
    assert bits(SPEC.rcc(f32(-INF))) == 0x9F800000
    assert_bits(SPEC.rcc(f32(3)), f32(1) / f32(3))


def exp3(policy: nm.Numerics, x: float) -> list[float]:
    return [float(q) for q in policy.exp(c(policy, x))]


@pytest.mark.parametrize("policy", ALL)
def test_exp_specials(policy: nm.Numerics) -> None:
    assert exp3(policy, -INF) == [0.0, 0.0, 0.0]
    assert exp3(policy, INF) == [INF, 0.0, INF]
    assert exp3(policy, 3.0) == [8.0, 0.0, 8.0]
    assert exp3(policy, -3.0) == [0.125, 0.0, 0.125]
    qx, qy, qz = exp3(policy, 2.5)
    assert (qx, qy) == (4.0, 0.5)
    assert abs(qz - 4 * math.sqrt(2)) < 4 / 2**11  # §2.14.1.10.15 accuracy of APPX
    for q in policy.exp(c(policy, 0.0)):
        assert not np.signbit(q)
    assert np.all(np.isnan(policy.exp(c(policy, float("nan")))))


@pytest.mark.parametrize("policy", STRICT)
def test_exp_nan_canonical(policy: nm.Numerics) -> None:
    for x in (float("nan"), float(NEG_NAN)):
        assert all(is_canon_nan(policy, q) for q in policy.exp(c(policy, x)))


def test_exp_overflow_underflow_spec() -> None:
    assert exp3(SPEC, 128.0) == [INF, 0.0, INF]
    assert exp3(SPEC, 1e30) == [INF, 0.0, INF]
    assert exp3(SPEC, -127.0) == [0.0, 0.0, 0.0]  # 2^-127 would be a denormal
    assert exp3(SPEC, -126.5) == [0.0, 0.0, 0.0]
    assert exp3(SPEC, -126.0) == [float(FLT_MIN), 0.0, float(FLT_MIN)]
    qx, qy, qz = exp3(SPEC, 127.5)
    assert qx == 2.0**127
    assert qy == 0.5
    assert math.isfinite(qz)


def test_exp_overflow_underflow_fast_exact() -> None:
    assert exp3(FAST, 128.0) == [INF, 0.0, INF]
    assert exp3(FAST, -127.0) == [2.0**-127, 0.0, 2.0**-127]  # IEEE keeps the denormal
    assert exp3(FAST, -150.0) == [0.0, 0.0, 0.0]
    assert exp3(EXACT, 128.0) == [2.0**128, 0.0, 2.0**128]  # float64 does not overflow there
    assert exp3(EXACT, 1024.0) == [INF, 0.0, INF]
    assert exp3(EXACT, -1100.0) == [0.0, 0.0, 0.0]


@pytest.mark.parametrize("policy", STRICT)
def test_exp_fraction_stays_below_one(policy: nm.Numerics) -> None:
    for x in (-1e-30, -(2.0**-25), -1e-8):
        qx, qy, qz = exp3(policy, x)
        assert qx == 0.5
        assert 0.0 <= qy < 1.0
        assert qz < 1.0
    qx, qy, qz = exp3(SPEC, -(2.0**-30))
    assert qy == float(np.nextafter(f32(1), f32(0)))  # the subtraction rounds toward zero


@settings(max_examples=300, deadline=None)
@given(st.floats(-126, 127.5, width=32))
def test_spec_exp_accuracy(t: float) -> None:
    qx, qy, qz = SPEC.exp(f32(t))
    t = float(ftz(f32(t)))  # a denormal t is a zero
    assert qx == 2.0 ** math.floor(t)
    assert 0 <= qy < 1
    assert float(qy) == pytest.approx(t - math.floor(t), abs=2**-23)
    assert abs(float(qz) / float(qx) - 2 ** float(qy)) < 2**-11
    assert float(qz) == float(qx) * float(f32(2 ** float(qy)))  # q.x * APPX(q.y), exactly


def log3(policy: nm.Numerics, x: float) -> list[float]:
    return [float(q) for q in policy.log(c(policy, x))]


@pytest.mark.parametrize("policy", ALL)
def test_log_specials(policy: nm.Numerics) -> None:
    assert log3(policy, 0.0) == [-INF, 1.0, -INF]
    assert log3(policy, -0.0) == [-INF, 1.0, -INF]
    assert log3(policy, INF) == [INF, 1.0, INF]
    assert log3(policy, -INF) == [INF, 1.0, INF]
    assert log3(policy, 1.0) == [0.0, 1.0, 0.0]
    assert log3(policy, -8.0) == [3.0, 1.0, 3.0]
    qx, qy, qz = log3(policy, 10.0)
    assert (qx, qy) == (3.0, 1.25)
    assert abs(qz - math.log2(10)) < 2**-11
    assert log3(policy, 0.75) == [-1.0, 1.5, pytest.approx(math.log2(0.75), abs=1e-6)]
    assert np.all(np.isnan(policy.log(c(policy, float("nan")))))


def test_log_range_per_policy() -> None:
    assert log3(SPEC, float(FLT_MIN)) == [-126.0, 1.0, -126.0]
    assert log3(SPEC, float(FLT_MAX))[:2] == [127.0, float(np.nextafter(f32(2), f32(0)))]
    assert log3(SPEC, float(-DENORM)) == [-INF, 1.0, -INF]  # flushed to -0
    assert log3(FAST, 2.0**-140) == [-140.0, 1.0, -140.0]
    assert log3(EXACT, 2.0**-1074) == [-1074.0, 1.0, -1074.0]


@pytest.mark.parametrize("policy", STRICT)
def test_log_nan_canonical(policy: nm.Numerics) -> None:
    for x in (float("nan"), float(NEG_NAN)):
        assert all(is_canon_nan(policy, q) for q in policy.log(c(policy, x)))


def lit2(policy: nm.Numerics, x: float, y: float, w: float) -> tuple[Any, Any]:
    return policy.lit(c(policy, x), c(policy, y), c(policy, w))


@pytest.mark.parametrize("policy", ALL)
def test_lit(policy: nm.Numerics) -> None:
    def lz(x: float, y: float, w: float) -> float:
        return float(lit2(policy, x, y, w)[1])

    assert [float(v) for v in lit2(policy, 0.5, 0.5, 2.0)] == [0.5, 0.25]
    assert lz(1.0, 0.0, 0.0) == 1.0  # 0 * anything = 0, so 0^0 = 1
    assert lz(1.0, 0.0, 2.0) == 0.0
    assert lz(1.0, 0.0, -2.0) == INF
    assert lz(1.0, -0.0, -3.0) == INF  # LOG works on |y|: never -Inf
    assert lz(1.0, -0.5, 2.0) == 0.0  # y < 0 is clamped to 0
    assert lz(1.0, -0.5, 0.0) == 1.0
    assert lz(0.0, 0.5, 2.0) == 0.0  # no specular without diffuse
    assert lz(-1.0, 0.5, 2.0) == 0.0
    assert float(lit2(policy, -1.0, 0.5, 2.0)[0]) == 0.0  # x < 0 is clamped to 0
    assert lz(1.0, 2.0, 0.0) == 1.0
    assert lz(1.0, INF, 0.0) == 1.0
    # §2.14.1.10.17: the power is clamped to +-(128 - 1/256)
    p = 128 - 1 / 256
    y = float(f32(0.9))
    assert lz(1.0, y, 200.0) == pytest.approx(y**p, rel=1e-6, abs=0)
    assert lz(1.0, y, -200.0) == pytest.approx(y**-p, rel=1e-6, abs=0)
    assert lz(1.0, y, INF) == pytest.approx(y**p, rel=1e-6, abs=0)
    assert lz(1.0, y, -INF) == pytest.approx(y**-p, rel=1e-6, abs=0)
    assert lz(1.0, y, 128.0) != pytest.approx(y**128, rel=1e-6, abs=0)
    assert lz(1.0, y, 10.0) == pytest.approx(y**10, rel=2**-20, abs=0)


@pytest.mark.parametrize("policy", STRICT)
def test_lit_nan(policy: nm.Numerics) -> None:
    nan = float("nan")
    ly, lz = lit2(policy, nan, 0.5, 2.0)
    assert is_canon_nan(policy, ly)
    assert float(lz) == 0.0
    ly, lz = lit2(policy, float(NEG_NAN), 0.5, 2.0)
    assert is_canon_nan(policy, ly)
    assert float(lit2(policy, 1.0, nan, 0.0)[1]) == 1.0  # 0 * LOG(NaN) = 0
    assert float(lit2(policy, 1.0, 1.0, nan)[1]) == 1.0  # NaN * LOG(1) = NaN * 0 = 0
    assert is_canon_nan(policy, lit2(policy, 1.0, 0.5, nan)[1])
    assert is_canon_nan(policy, lit2(policy, 1.0, float(NEG_NAN), 2.0)[1])


def test_lit_spec_rounding() -> None:
    y = f32(0.9)
    lz = SPEC.lit(f32(1), y, f32(200))[1]
    assert_bits(lz, f32(float(y) ** (128 - 1 / 256)))  # nearest float32
    assert_bits(SPEC.lit(f32(1), f32(0.5), f32(128))[1], f32(0))  # 2^-127.996: denormal
    assert FAST.lit(f32(1), f32(0.5), f32(128))[1] > 0  # ... which IEEE keeps
    assert_bits(SPEC.lit(f32(1), f32(2.0**-100), f32(2))[1], f32(0))  # 2^-200 underflows
    assert_bits(SPEC.lit(f32(1), f32(1e30), f32(100))[1], f32(INF))  # overflow is +Inf


# ---------------------------------------------------------------------------------------------
# Flushing


def test_condition_flush() -> None:
    x = np.array([DENORM, -DENORM, BIG_DENORM, -BIG_DENORM, FLT_MIN, 1.0, -0.0], np.float32)
    assert_bits(SPEC.condition(x), np.array([0, -0.0, 0, -0.0, FLT_MIN, 1, -0.0], np.float32))
    assert_bits(FAST.condition(x), x)
    assert_bits(EXACT.condition(x), x.astype(np.float64))
    assert SPEC.condition(x).dtype == np.float32
    assert EXACT.condition(x).dtype == np.float64
    assert_bits(SPEC.condition(-DENORM), f32(-0.0))
    assert_bits(SPEC.condition(1e-40), f32(0.0))  # float64 in: cast, then flush
    assert_bits(SPEC.condition(0.1), f32(0.1))
    nan = SPEC.condition(NEG_NAN)
    assert bits(nan) == 0xFFC00000  # entering the machine does not canonicalise


def test_spec_results_never_denormal() -> None:
    rng = np.random.default_rng(7)
    a = rng.integers(0, 2**32, 4000, dtype=np.uint64).astype(np.uint32).view(np.float32)
    b = rng.integers(0, 2**32, 4000, dtype=np.uint64).astype(np.uint32).view(np.float32)
    outs = [SPEC.add(a, b), SPEC.sub(a, b), SPEC.mul(a, b), SPEC.mad(a, b, a), SPEC.rcp(a),
            SPEC.rsq(a), SPEC.min(a, b), SPEC.max(a, b), SPEC.abs(a), *SPEC.exp(a),
            *SPEC.log(a), *SPEC.lit(a, b, a), SPEC.dot([(a, b), (b, a), a])]
    for r in outs:
        assert r.dtype == np.float32
        tiny = (np.abs(r) < FLT_MIN) & (r != 0)
        assert not tiny.any()
        nan = np.isnan(r)
        assert np.all(bits(r[nan]) == CANONICAL_NAN_BITS)


def test_fast_keeps_denormals() -> None:
    assert FAST.mul(FLT_MIN, f32(0.5)) == f32(2.0**-127)
    assert FAST.add(DENORM, DENORM) == from_bits(2)
    assert EXACT.mul(float(FLT_MIN), 0.5) == 2.0**-127


# ---------------------------------------------------------------------------------------------
# SLT / SGE / MIN / MAX / ABS / NEG


ORDERED = [NEG_NAN, -INF, -FLT_MAX, -1.0, -FLT_MIN, -0.0, 0.0, FLT_MIN, 1.0, FLT_MAX, INF,
           from_bits(CANONICAL_NAN_BITS)]


@pytest.mark.parametrize("policy", STRICT)
def test_slt_sge_total_order(policy: nm.Numerics) -> None:
    vals = [c(policy, float(v)) for v in ORDERED]
    for i, a in enumerate(vals):
        for j, b in enumerate(vals):
            assert float(policy.slt(a, b)) == (1.0 if i < j else 0.0), (ORDERED[i], ORDERED[j])
            assert float(policy.sge(a, b)) == (1.0 if i >= j else 0.0), (ORDERED[i], ORDERED[j])
    # vectorised, and every positive NaN is the same NaN
    a = np.array([float(v) for v in ORDERED], policy.dtype)
    assert np.array_equal(policy.slt(a[:, None], a[None, :]),
                          np.triu(np.ones((12, 12)), 1).astype(policy.dtype))
    # NaNs of one sign are all equal, whatever their payload (built from bits: converting
    # through a Python float would quieten them)
    if policy.dtype == np.float32:
        pos = np.array([0x7F800001, 0x7FC00000, 0x7FFFFFFF], np.uint32).view(np.float32)
        neg = np.array([0xFF800001, 0xFFC00000, 0xFFFFFFFF], np.uint32).view(np.float32)
    else:
        pos = np.array([0x7FF0000000000001, 0x7FF8000000000000, 0x7FFFFFFFFFFFFFFF],
                       np.uint64).view(np.float64)
        neg = pos.view(np.uint64) | np.uint64(1 << 63)
        neg = neg.view(np.float64)
    for group in (pos, neg):
        for p in group:
            for q in group:
                assert float(policy.slt(p, q)) == 0.0
                assert float(policy.sge(p, q)) == 1.0
    assert np.all(policy.slt(neg, -np.inf) == 1)
    assert np.all(policy.slt(np.inf, pos) == 1)
    assert np.all(policy.slt(neg, pos) == 1)
    assert np.all(policy.sge(neg, pos) == 0)


def test_slt_sge_fast_is_ieee() -> None:
    assert FAST.slt(f32(-0.0), f32(0.0)) == 0.0
    assert FAST.sge(f32(-0.0), f32(0.0)) == 1.0
    assert FAST.slt(NEG_NAN, f32(-INF)) == 0.0
    assert FAST.sge(f32(np.nan), f32(np.nan)) == 0.0
    assert FAST.slt(f32(1), f32(2)) == 1.0
    assert FAST.sge(f32(1), f32(2)) == 0.0


def test_spec_slt_flushes() -> None:
    assert SPEC.slt(f32(0.0), DENORM) == 0.0  # the denormal is +0
    assert SPEC.slt(-DENORM, f32(0.0)) == 1.0  # ... and a negative one -0
    assert FAST.slt(f32(0.0), DENORM) == 1.0


@pytest.mark.parametrize("policy", STRICT)
def test_min_max_nan_and_zero_signs(policy: nm.Numerics) -> None:
    def v(x: Any) -> Any:
        return c(policy, float(x))

    for x, y in ((np.nan, 1.0), (1.0, np.nan), (NEG_NAN, 1.0), (1.0, NEG_NAN),
                 (NEG_NAN, -INF), (INF, NAN_PAYLOAD)):
        assert is_canon_nan(policy, policy.min(v(x), v(y)))
        assert is_canon_nan(policy, policy.max(v(x), v(y)))
    zero, negz = np.zeros((), policy.dtype), np.copysign(np.zeros((), policy.dtype), -1)
    # the RTL literally: t < u ? t : u and t >= u ? t : u
    assert_bits(policy.min(v(-0.0), v(0.0)), zero)
    assert_bits(policy.min(v(0.0), v(-0.0)), negz)
    assert_bits(policy.max(v(-0.0), v(0.0)), negz)
    assert_bits(policy.max(v(0.0), v(-0.0)), zero)
    assert float(policy.min(v(1.0), v(2.0))) == 1.0
    assert float(policy.max(v(1.0), v(2.0))) == 2.0
    assert float(policy.min(v(-INF), v(2.0))) == -INF


def test_fast_min_max_values() -> None:
    a = np.array([1, 5, -INF, 3], np.float32)
    b = np.array([2, 4, 0, INF], np.float32)
    assert np.array_equal(FAST.min(a, b), [1, 4, -INF, 3])
    assert np.array_equal(FAST.max(a, b), [2, 5, 0, INF])


@pytest.mark.parametrize("policy", ALL)
def test_abs_neg(policy: nm.Numerics) -> None:
    for x in (-2.0, 2.0, -INF, INF):
        assert float(policy.abs(c(policy, x))) == abs(x)
    for x in (0.0, -0.0, 1.0, -INF, float("nan"), float(NEG_NAN)):
        v = c(policy, x)
        assert np.signbit(policy.neg(v)) != np.signbit(v)  # NaN and zero signs flip too
    if policy is not FAST:
        assert np.signbit(policy.abs(c(policy, -0.0)))  # RTL: (-0 >= 0) ? -0 : +0
        assert is_canon_nan(policy, policy.abs(c(policy, float(NEG_NAN))))


# ---------------------------------------------------------------------------------------------
# ARL and EXP share one floor (§2.14.1.11)

floor_values = st.one_of(
    st.floats(-300, 300, width=32),
    st.sampled_from([-0.0, 0.0, -1e-30, -(2.0**-30), -0.5, 0.5, -1.0, 1.0, -126.0, 127.999,
                     float(-DENORM), float(DENORM), -float(FLT_MIN)]),
)


@settings(max_examples=300, deadline=None)
@given(floor_values)
def test_arl_exp_floor_agree(x: float) -> None:
    for policy in ALL:
        t = c(policy, x)
        a = policy.arl(t)
        assert np.asarray(a).dtype == np.int32
        fl = float(np.floor(t))  # the one floor ARL and EXP share
        assert int(a) == max(-256, min(256, fl))
        qx = float(policy.exp(t)[0])
        if -126 <= fl <= 127:
            assert qx == 2.0 ** int(a)
        if policy is SPEC and np.signbit(t) and t == 0:
            assert int(a) == 0
            assert qx == 1.0


def test_arl_floor_denormal_per_policy() -> None:
    assert SPEC.arl(-DENORM) == 0
    assert float(SPEC.exp(-DENORM)[0]) == 1.0
    assert FAST.arl(-DENORM) == -1
    assert float(FAST.exp(-DENORM)[0]) == 0.5


@pytest.mark.parametrize("policy", ALL)
def test_arl_clamp(policy: nm.Numerics) -> None:
    x = np.array([np.nan, INF, -INF, 1e9, -1e9, 255.5, -256.5, -0.5, 3.99], policy.dtype)
    r = policy.arl(x)
    assert r.dtype == np.int32
    assert r.tolist() == [256, 256, -256, 256, -256, 255, -256, -1, 3]


# ---------------------------------------------------------------------------------------------
# Evaluation order, MAD, dot products, out=


def test_dot_left_to_right() -> None:
    terms = [(f32(1e8), f32(1)), (f32(1), f32(1)), (f32(-1e8), f32(1))]
    assert float(SPEC.dot(terms)) == 0.0  # (1e8 + 1) rounds back to 1e8
    assert float(FAST.dot(terms)) == 0.0
    assert float(EXACT.dot([(1e8, 1.0), (1.0, 1.0), (-1e8, 1.0)])) == 1.0


@pytest.mark.parametrize("policy", ALL)
def test_dot_matches_composition(policy: nm.Numerics) -> None:
    rng = np.random.default_rng(3)
    a, b = (rng.normal(0, 10, (4, 50)).astype(policy.dtype) for _ in range(2))
    w = policy.dot([(a[0], b[0]), (a[1], b[1]), (a[2], b[2]), b[3]])  # DPH
    m = [policy.mul(a[i], b[i]) for i in range(3)]
    assert_bits(w, policy.add(policy.add(policy.add(m[0], m[1]), m[2]), b[3]))
    assert_bits(policy.dot([(a[0], b[0])]), m[0])
    assert_bits(policy.dot([(a[0][7], b[0][7]), (a[1][7], b[1][7])]),
                policy.add(m[0][7], policy.mul(a[1][7], b[1][7])))
    before = (a.copy(), b.copy())
    policy.dot([b[3], (a[0], b[0])])  # a bare first term must not be overwritten
    policy.dot([(a[0], b[0]), (a[1], b[1])])
    assert_bits(a, before[0])
    assert_bits(b, before[1])


def test_mad_is_not_fused() -> None:
    a, b, m1 = f32(1 + 2.0**-23), f32(1 - 2.0**-23), f32(-1)
    # exact product 1 - 2^-46: spec truncates it to 1 - 2^-24, fast rounds it to 1
    assert_bits(SPEC.mad(a, b, m1), f32(-(2.0**-24)))
    assert_bits(FAST.mad(a, b, m1), f32(0))
    assert float(EXACT.mad(float(a), float(b), -1.0)) == -(2.0**-46)


@pytest.mark.parametrize("policy", ALL)
def test_out_parameter(policy: nm.Numerics) -> None:
    rng = np.random.default_rng(5)
    a, b, cc = (rng.normal(0, 3, 64).astype(policy.dtype) for _ in range(3))
    for name, args in (("add", (a, b)), ("sub", (a, b)), ("mul", (a, b)), ("mad", (a, b, cc))):
        fn = getattr(policy, name)
        want = fn(*args)
        out = np.empty_like(a)
        assert fn(*args, out=out) is out
        assert_bits(out, want)
    # out aliasing the addend of MAD
    want = policy.mad(a, b, cc)
    c2 = cc.copy()
    policy.mad(a, b, c2, out=c2)
    assert_bits(c2, want)
    a2 = a.copy()
    policy.mad(a2, b, cc, out=a2)
    assert_bits(a2, want)


# ---------------------------------------------------------------------------------------------
# Both executors must see the same bits: scalar, array and strided operands agree

SAMPLE = np.array([0.0, -0.0, 1.0, -1.0, 0.3, -2.33, 100.0, 1e-30, -1e30, 2.5, -3.75, 127.9,
                   -126.2, 0.5, 7.0, float(FLT_MIN), float(FLT_MAX), -float(FLT_MAX), INF, -INF,
                   float("nan"), float(DENORM), -float(BIG_DENORM), 1e10, 65.0, 0.999],
                  dtype=np.float32)


@pytest.mark.parametrize("policy", ALL)
def test_scalar_array_strided_agree(policy: nm.Numerics) -> None:
    rng = np.random.default_rng(11)
    x = policy.condition(SAMPLE)
    y = policy.condition(rng.permutation(SAMPLE))
    z = policy.condition(rng.permutation(SAMPLE))
    aos = np.stack([x, y, z, x], axis=1)  # strided columns, as an AoS executor would see
    xs, ys, zs = aos[:, 0], aos[:, 1], aos[:, 2]
    ops: list[tuple[str, int]] = [
        ("add", 2), ("sub", 2), ("mul", 2), ("mad", 3), ("min", 2), ("max", 2), ("slt", 2),
        ("sge", 2), ("abs", 1), ("neg", 1), ("rcp", 1), ("rcc", 1), ("rsq", 1),
        ("arl", 1), ("exp", 1), ("log", 1), ("lit", 3)]
    for name, n in ops:
        fn = getattr(policy, name)
        with nm.quiet():
            check_layouts(fn, (x, y, z)[:n], (xs, ys, zs)[:n], name)


def as_tuple(r: Any) -> tuple[Any, ...]:
    return r if isinstance(r, tuple) else (r,)


def check_layouts(fn: Any, args: tuple[Any, ...], sargs: tuple[Any, ...], name: str) -> None:
    full = as_tuple(fn(*args))
    for f, s in zip(full, as_tuple(fn(*sargs)), strict=True):
        assert_bits(s, f)
    for i in range(len(args[0])):
        for f, o in zip(full, as_tuple(fn(*(a[i] for a in args))), strict=True):
            assert np.ndim(o) == 0, name
            assert bits(np.asarray(o)) == bits(np.asarray(f)[i]), (name, args[0][i])
    if len(args) >= 2:  # a constant (0-d) operand broadcast against per-vertex ones
        x = args[0]
        mixed = as_tuple(fn(x[3], *args[1:]))
        again = as_tuple(fn(np.full_like(x, x[3]), *args[1:]))
        for m, g in zip(mixed, again, strict=True):
            assert_bits(m, g)


@pytest.mark.parametrize("policy", ALL)
def test_result_dtypes(policy: nm.Numerics) -> None:
    x = policy.condition(np.array([1.0, 2.0]))
    for r in (policy.add(x, x), policy.mul(x, x), policy.rcp(x), policy.slt(x, x), *policy.exp(x),
              *policy.log(x), *policy.lit(x, x, x), policy.dot([(x, x), x])):
        assert r.dtype == policy.dtype
    assert isinstance(policy.add(x[0], x[1]), np.generic)


# ---------------------------------------------------------------------------------------------
# The registry


def test_get_and_descriptions() -> None:
    assert nm.get("spec") is SPEC
    assert nm.get("fast") is FAST
    assert nm.get("exact") is EXACT
    assert [p.name for p in ALL] == ["spec", "fast", "exact"]
    assert SPEC.dtype == np.float32
    assert FAST.dtype == np.float32
    assert EXACT.dtype == np.float64
    with pytest.raises(ValueError, match="spec, fast, exact"):
        nm.get("ieee")
    assert set(nm.DESCRIPTIONS) == set(nm.NAMES) >= {"spec", "fast", "exact"}
    assert all("\n" not in d and d for d in nm.DESCRIPTIONS.values())
    assert bits(nm.CANONICAL_NAN) == 0x7FC00000
    assert float(FLT_MIN) == 2.0**-126
    assert float(FLT_MAX) == (2 - 2.0**-23) * 2.0**127
