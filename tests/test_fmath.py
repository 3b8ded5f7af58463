"""vpasm.sim.fmath: special values, exact cases, ufunc == njit bits, accuracy, and no library
transcendental in its source."""

from __future__ import annotations

import ast
import math
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path

import numba
import numpy as np
import pytest

from vpasm.sim import fmath

SOURCE = Path(fmath.__file__)
INF, NAN = math.inf, math.nan


def bits64(a: np.ndarray | float) -> np.ndarray:
    return np.asarray(a, dtype=np.float64).view(np.int64)


def bits32(a: np.ndarray | float) -> np.ndarray:
    return np.asarray(a, dtype=np.float32).view(np.int32)


def ordered(a: np.ndarray) -> np.ndarray:
    """Floats mapped to integers in the same order, one step per representable value (so the
    difference of two is their distance in ulps; -0 and +0 coincide)."""
    b = a.view(np.int64 if a.dtype == np.float64 else np.int32).astype(np.int64)
    top = np.int64(0x7FFFFFFFFFFFFFFF if a.dtype == np.float64 else 0x7FFFFFFF)
    return np.where(b < 0, -(b & top), b)


def same_bits(a: np.ndarray, b: np.ndarray) -> bool:
    return a.dtype == b.dtype and bool(np.array_equal(a.view(f"i{a.itemsize}"),
                                                      b.view(f"i{b.itemsize}")))


def exp2_64(x: np.ndarray | float) -> np.ndarray:
    return fmath.ufunc("exp2_64")(np.asarray(x, dtype=np.float64))


def log2_64(x: np.ndarray | float) -> np.ndarray:
    return fmath.ufunc("log2_64")(np.asarray(x, dtype=np.float64))


def exp2_32(x: np.ndarray | float) -> np.ndarray:
    return fmath.ufunc("exp2_32")(np.asarray(x, dtype=np.float32))


def log2_32(x: np.ndarray | float) -> np.ndarray:
    return fmath.ufunc("log2_32")(np.asarray(x, dtype=np.float32))


# ---------------------------------------------------------------------------------------------
# Special values and exact cases
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize(("x", "expected"), [
    (0.0, 1.0), (-0.0, 1.0), (INF, INF), (-INF, 0.0), (1024.0, INF), (1e300, INF),
    (1023.0, 2.0**1023), (-1074.0, 5e-324), (-1074.5, 5e-324), (-1075.0, 0.0),
    (-1075.5, 0.0), (-1080.0, 0.0), (-1e300, 0.0), (1e-300, 1.0), (-1e-300, 1.0),
    (5e-324, 1.0), (-5e-324, 1.0), (1.0, 2.0), (-1.0, 0.5), (0.5, math.sqrt(2.0)),
])
def test_exp2_64_special_and_exact(x: float, expected: float) -> None:
    y = exp2_64(x)
    assert bits64(y) == bits64(expected), (x, float(y))
    assert bits64(fmath.exp2_64(x)) == bits64(expected)


def test_exp2_64_nan() -> None:
    nans = np.array([NAN, -NAN], dtype=np.float64)
    payload = np.array([0x7FF8000000000123], dtype=np.int64).view(np.float64)  # quiet
    for x in (*nans, payload[0]):
        assert math.isnan(exp2_64(x)) and math.isnan(fmath.exp2_64(x))
    assert bits64(exp2_64(payload)) == bits64(payload)  # a NaN comes back as itself


def test_exp2_64_of_integers_is_exact() -> None:
    k = np.arange(-1074, 1024)
    assert same_bits(exp2_64(k.astype(np.float64)), np.ldexp(1.0, k))


@pytest.mark.parametrize(("x", "expected"), [
    (1.0, 0.0), (2.0, 1.0), (0.5, -1.0), (0.0, -INF), (-0.0, -INF), (INF, INF),
    (5e-324, -1074.0), (2.0**-1022, -1022.0), (np.finfo(np.float64).max, 1024.0),
])
def test_log2_64_special_and_exact(x: float, expected: float) -> None:
    y = log2_64(x)
    assert bits64(y) == bits64(expected), (x, float(y))
    assert bits64(fmath.log2_64(x)) == bits64(expected)


def test_log2_64_of_one_is_plus_zero() -> None:
    assert bits64(log2_64(1.0)) == 0 and bits64(fmath.log2_64(1.0)) == 0


@pytest.mark.parametrize("x", [-1.0, -5e-324, -INF, -1e300, NAN, -NAN])
def test_log2_64_nan(x: float) -> None:
    assert math.isnan(log2_64(x)) and math.isnan(fmath.log2_64(x))


def test_log2_64_of_powers_of_two_is_exact() -> None:
    k = np.arange(-1074, 1024)
    assert same_bits(log2_64(np.ldexp(1.0, k)), k.astype(np.float64))


def test_float32_special_and_exact() -> None:
    k = np.arange(-149, 128)
    assert same_bits(exp2_32(k.astype(np.float32)), np.ldexp(np.float32(1.0), k))
    assert same_bits(log2_32(np.ldexp(np.float32(1.0), k)), k.astype(np.float32))
    x = np.array([0.0, -0.0, INF, -INF, 128.0, -150.0, -149.5, NAN], dtype=np.float32)
    want = np.array([1.0, 1.0, INF, 0.0, INF, 0.0, 2.0**-149, NAN], dtype=np.float32)
    with np.errstate(over="ignore", under="ignore"):  # 2^128 and 2^-150 as float32
        got = exp2_32(x)
    assert same_bits(got[:-1], want[:-1]) and np.isnan(got[-1])
    x = np.array([1.0, 0.0, -0.0, INF, -1.0, -INF, NAN], dtype=np.float32)
    got = log2_32(x)
    assert same_bits(got[:4], np.array([0.0, -INF, -INF, INF], dtype=np.float32))
    assert np.isnan(got[4:]).all()
    assert got.dtype == np.float32 and exp2_32(x).dtype == np.float32


def test_float32_helpers_are_float64_rounded_once() -> None:
    rng = np.random.default_rng(3)
    x = np.concatenate([rng.uniform(-150, 128, 20000), rng.uniform(-2, 2, 20000)])
    x32 = x.astype(np.float32)
    with np.errstate(over="ignore", under="ignore"):
        assert same_bits(exp2_32(x32), exp2_64(x32.astype(np.float64)).astype(np.float32))
    p32 = np.abs(x32)
    assert same_bits(log2_32(p32), log2_64(p32.astype(np.float64)).astype(np.float32))


# ---------------------------------------------------------------------------------------------
# pow
# ---------------------------------------------------------------------------------------------


def pow_64(y: object, w: object, zero_rule: bool = False) -> np.ndarray:
    u = fmath.ufunc("pow_64_zero_rule" if zero_rule else "pow_64")
    with np.errstate(invalid="ignore"):
        return u(np.asarray(y, dtype=np.float64), np.asarray(w, dtype=np.float64))


@pytest.mark.parametrize(("y", "w", "ieee", "zero_rule"), [
    (0.0, 0.0, NAN, 1.0), (INF, 0.0, NAN, 1.0), (NAN, 0.0, NAN, 1.0), (-2.0, 0.0, NAN, 1.0),
    (1.0, NAN, NAN, 1.0), (1.0, INF, NAN, 1.0), (1.0, -INF, NAN, 1.0), (1.0, 3.5, 1.0, 1.0),
    (0.0, 2.0, 0.0, 0.0), (0.0, -2.0, INF, INF), (INF, 2.0, INF, INF), (INF, -2.0, 0.0, 0.0),
    (-2.0, 2.0, NAN, NAN), (NAN, 2.0, NAN, NAN), (2.0, NAN, NAN, NAN), (4.0, 0.5, 2.0, 2.0),
    (2.0, 10.0, 1024.0, 1024.0), (0.25, -0.5, 2.0, 2.0),
])
def test_pow_special_values(y: float, w: float, ieee: float, zero_rule: float) -> None:
    for got, want in ((pow_64(y, w), ieee), (pow_64(y, w, zero_rule=True), zero_rule)):
        assert (math.isnan(want) and math.isnan(got)) or bits64(got) == bits64(want), (y, w)
    with np.errstate(invalid="ignore"):
        scalar = (fmath.pow_64(y, w), fmath.pow_64_zero_rule(y, w))
    assert (math.isnan(ieee) and math.isnan(scalar[0])) or scalar[0] == ieee
    assert (math.isnan(zero_rule) and math.isnan(scalar[1])) or scalar[1] == zero_rule


def test_pow_is_exp2_of_the_product() -> None:
    rng = np.random.default_rng(5)
    y = np.exp2(rng.uniform(-149, 128, 20000))
    w = rng.uniform(-128, 128, 20000)
    with np.errstate(all="ignore"):
        want = exp2_64(w * log2_64(y))
        assert same_bits(pow_64(y, w), want)
        assert same_bits(pow_64(y, w, zero_rule=True), want)
        rel = np.abs(pow_64(y, w) / np.power(y, w) - 1)
    p = np.abs(w * np.log2(y))
    ok = np.isfinite(want) & (want > 1e-300)
    # The measured bound is about 1.6 * max(1, |w log2 y|) ulps (tests/bench/accuracy.py).
    assert np.all(rel[ok] <= 2.0**-52 * (4 + 2 * p[ok]))


# ---------------------------------------------------------------------------------------------
# The njit functions and the ufuncs: the same bits
# ---------------------------------------------------------------------------------------------


def extreme_inputs(dtype: type[np.floating]) -> np.ndarray:
    rng = np.random.default_rng(11)
    if dtype is np.float64:
        special = [0.0, -0.0, INF, -INF, NAN, 5e-324, -5e-324, 2.0**-1022, 1.0, -1.0,
                   np.finfo(np.float64).max, 1023.999999, 1024.0, -1074.5, -1075.0, -1080.0,
                   2.0**-60, -(2.0**-61), 0.5, math.sqrt(2.0), math.sqrt(0.5)]
        rand = [rng.uniform(-1100, 1100, 1500), rng.uniform(-1, 1, 500),
                rng.integers(0, 1 << 63, 2000, dtype=np.int64).view(np.float64)]
    else:
        special = [0.0, -0.0, INF, -INF, NAN, 1e-45, -1e-45, 2.0**-126, 1.0, -1.0,
                   float(np.finfo(np.float32).max), 127.99999, 128.0, -149.5, -150.0]
        rand = [rng.uniform(-160, 140, 1500), rng.uniform(-1, 1, 500),
                rng.integers(0, 1 << 31, 2000, dtype=np.int64).astype(np.int32).view(np.float32)]
    x = np.concatenate([np.array(special, dtype=dtype), *(r.astype(dtype) for r in rand)])
    return np.concatenate([x, np.abs(x)])


def scalar_loop(f: Callable[..., float]) -> Callable[[np.ndarray], np.ndarray]:
    @numba.njit(cache=False)
    def loop(x: np.ndarray) -> np.ndarray:
        out = np.empty_like(x)
        for i in range(x.size):
            out[i] = f(x[i])
        return out

    return loop


@pytest.mark.parametrize("name", ["exp2_64", "log2_64", "exp2_32", "log2_32"])
def test_ufunc_and_njit_agree(name: str) -> None:
    x = extreme_inputs(np.float32 if name.endswith("32") else np.float64)
    f = getattr(fmath, name)
    with np.errstate(all="ignore"):
        from_ufunc = fmath.ufunc(name)(x)
        assert same_bits(from_ufunc, scalar_loop(f)(x))  # inlined into a (vectorised) loop
        called = np.array([f(v) for v in x[:600]], dtype=x.dtype)  # called from Python
    assert same_bits(from_ufunc[:600], called)
    assert getattr(fmath, f"{name}_ufunc") is fmath.ufunc(name)


def test_public_names() -> None:
    from numba.core.dispatcher import Dispatcher

    for name in ("exp2_64", "log2_64", "pow_64", "pow_64_zero_rule", "pow_32", "exp2_32",
                 "log2_32"):
        f = getattr(fmath, name)
        assert isinstance(f, Dispatcher) and len(f.signatures) == 1, name
        assert isinstance(fmath.ufunc(name), np.ufunc)
        assert name in dir(fmath) and f"{name}_ufunc" in dir(fmath)
    assert fmath.ufunc("pow_64").nin == 2 and fmath.ufunc("exp2_32").types == ["f->f"]
    with pytest.raises(AttributeError):
        _ = fmath.exp10_64
    with pytest.raises(KeyError):
        fmath.ufunc("exp")


def test_pow_ufunc_and_njit_agree() -> None:
    y = extreme_inputs(np.float64)
    w = np.random.default_rng(2).permutation(y)

    @numba.njit(cache=False)
    def loop(y: np.ndarray, w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        a, b = np.empty_like(y), np.empty_like(y)
        for i in range(y.size):
            a[i] = fmath.pow_64(y[i], w[i])
            b[i] = fmath.pow_64_zero_rule(y[i], w[i])
        return a, b

    a, b = loop(y, w)
    with np.errstate(over="ignore", under="ignore"):
        assert same_bits(pow_64(y, w), a) and same_bits(pow_64(y, w, zero_rule=True), b)


def quiet_nans(x: np.ndarray) -> np.ndarray:
    """x with its signalling NaNs made quiet (any operation on those raises the invalid
    flag, a select included)."""
    return np.where(np.isnan(x), np.float64(NAN), x)


def test_no_spurious_floating_point_flags() -> None:
    """No flag is raised but a genuine one (exp2: underflow to a subnormal or 0), whatever a
    vectorised loop computes speculatively: the ufuncs then warn only as NumPy's do."""
    rng = np.random.default_rng(13)
    x = rng.integers(-(1 << 63), 1 << 63, 100_000, dtype=np.int64).view(np.float64)
    x = quiet_nans(np.concatenate([x, extreme_inputs(np.float64)]))
    with np.errstate(all="ignore"):
        x32 = x.astype(np.float32)
    with np.errstate(all="raise"):
        log2_64(x)
        log2_32(x32)
        exp2_64(np.clip(x, -1022, None))
        exp2_64(np.array([INF, -INF, NAN, 2000.0, -2000.0, 1e300, -1e300]))
        exp2_32(np.clip(x32, -126, 127))
        pow_64(np.abs(x), np.full(x.shape, 0.5))


def test_bit_casts() -> None:
    @numba.njit(cache=False)
    def roundtrip(x: np.ndarray, f: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        a = np.empty(x.size, np.int64)
        b = np.empty(f.size, np.int32)
        for i in range(x.size):
            a[i] = fmath.f64_bits(fmath.f64_from_bits(fmath.f64_bits(x[i])))
        for i in range(f.size):
            b[i] = fmath.f32_bits(fmath.f32_from_bits(fmath.f32_bits(f[i])))
        return a, b

    x = extreme_inputs(np.float64)
    f = extreme_inputs(np.float32)
    a, b = roundtrip(x, f)
    assert np.array_equal(a, bits64(x)) and np.array_equal(b, bits32(f))


def test_first_use_inside_a_compilation() -> None:
    """A kernel that is the first to reach the bit casts (built while numba is typing it)."""
    code = ("import numba, numpy as np\nfrom vpasm.sim import fmath\n"
            "@numba.njit\ndef k(x):\n"
            "    return fmath.f32_bits(np.float32(x)) + fmath.log2_64(x)\n"
            "print(k(2.0))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=120, check=True)
    assert out.stdout.strip() == str(float(0x40000000) + 1.0)


# ---------------------------------------------------------------------------------------------
# Accuracy
# ---------------------------------------------------------------------------------------------


def ulps_vs_numpy(y: np.ndarray, ref: np.ndarray) -> np.ndarray:
    return np.abs(ordered(y) - ordered(ref))


def test_accuracy_against_numpy() -> None:
    """Within 2 ulps of NumPy's float64 exp2/log2 (which are themselves within ~1 ulp, on any
    CPU); tests/bench/accuracy.py measures the real error (<= 0.52 ulp)."""
    rng = np.random.default_rng(2024)
    x = np.concatenate([rng.uniform(-1022, 1023, 100_000), rng.uniform(-1, 1, 50_000),
                        np.round(rng.uniform(-1000, 1000, 50_000)) + rng.uniform(-1e-7, 1e-7,
                                                                                 50_000)])
    assert ulps_vs_numpy(exp2_64(x), np.exp2(x)).max() <= 2
    p = np.concatenate([rng.integers(1, 0x7FF0000000000000, 100_000).view(np.float64),
                        1 + rng.uniform(-0.01, 0.01, 50_000), rng.uniform(0.5, 2, 50_000)])
    assert ulps_vs_numpy(log2_64(p), np.log2(p)).max() <= 2


@pytest.mark.skipif(np.finfo(np.longdouble).nmant < 63, reason="no 64-bit long double here")
def test_accuracy_against_long_double() -> None:
    """Where long double has a 64-bit mantissa (x86), a reference good to ~2^-10 ulp."""
    rng = np.random.default_rng(7)
    x = np.concatenate([rng.uniform(-1022, 1023, 100_000), rng.uniform(-1, 1, 50_000)])
    for y, ref in ((exp2_64(x), np.exp2(x.astype(np.longdouble))),
                   (log2_64(np.abs(x)), np.log2(np.abs(x).astype(np.longdouble)))):
        _, e = np.frexp(np.abs(ref))
        ulp = np.ldexp(np.longdouble(1), np.maximum(e - 53, -1074))
        err = np.abs(y.astype(np.longdouble) - ref) / ulp
        assert float(err.max()) <= 0.53


def test_log2_32_every_float32_in_one_binade_pair() -> None:
    """log2_32 on every float32 in [0.5, 2): within 0.5 ulp (+ the float64 rounding)."""
    x = np.arange(0x3F000000, 0x40000000, dtype=np.uint32).view(np.float32)
    y = log2_32(x)
    ref = np.log2(x.astype(np.float64))
    nz = ref != 0
    _, e = np.frexp(np.abs(ref[nz]))
    ulp = np.ldexp(1.0, np.maximum(e - 24, -149))
    assert float((np.abs(y[nz] - ref[nz]) / ulp).max()) <= 0.5 + 2.0**-20
    assert bits32(y[~nz]) == 0


def test_log2_table_reduction_bound() -> None:
    """The reduction the polynomial degree was chosen for: |m c - 1| < 2^-8 on every interval
    (with 1.0 in the one where c = 1)."""
    shift = fmath._LOG_SHIFT
    for j in range(fmath._LOG_N):
        lo = np.int64(fmath._LOG_OFF + (j << shift)).view(np.float64)
        hi = np.nextafter(np.int64(fmath._LOG_OFF + ((j + 1) << shift)).view(np.float64), 0)
        c = fmath._LOG_C[j]
        assert max(abs(lo * c - 1), abs(hi * c - 1)) < 2.0**-8, j
        assert (lo <= 1.0 <= hi) == (j == fmath._LOG_J1)
    assert fmath._LOG_C[fmath._LOG_J1] == 1.0 and fmath._LOG_T_HI[fmath._LOG_J1] == 0.0


# ---------------------------------------------------------------------------------------------
# The source
# ---------------------------------------------------------------------------------------------

def test_numba_is_imported_only_on_use() -> None:
    """No module-level numba import in fmath: importing it stays cheap."""
    tree = ast.parse(SOURCE.read_text(encoding="utf-8"))
    for node in tree.body:
        if isinstance(node, ast.Import | ast.ImportFrom):
            names = [a.name for a in node.names] if isinstance(node, ast.Import) else [
                node.module or ""]
            assert not any(n.split(".")[0] in ("numba", "llvmlite") for n in names)


# ---------------------------------------------------------------------------------------------
# pow_32: fast's LIT power
# ---------------------------------------------------------------------------------------------


def pow_32(y: object, w: object) -> np.ndarray:
    with np.errstate(all="ignore"):
        return fmath.ufunc("pow_32")(np.asarray(y, dtype=np.float32),
                                     np.asarray(w, dtype=np.float32))


def test_pow_32_special_values_are_pow_64s() -> None:
    """The same special values as pow_64 (the IEEE product), -0 counting as +0."""
    y = np.array([0.0, -0.0, INF, NAN, 1.0, 2.0, 0.5, -2.0, 1e-45, 3e38], dtype=np.float32)
    for w in (2.5, -2.5, 0.75, -127.99609375, 127.99609375, NAN, INF, -INF):
        want = pow_64(np.abs(y.astype(np.float64)) * np.sign(np.where(y == 0, 1.0, y)), w)
        got = pow_32(y, np.full(y.shape, w, dtype=np.float32))
        with np.errstate(over="ignore"):
            want32 = np.asarray(want, dtype=np.float32)
        nan = np.isnan(want32)  # (which NaN is no part of fast's promise: outputs are +NaN)
        assert np.array_equal(np.isnan(got), nan), w
        assert same_bits(got[~nan], want32[~nan]), w


def test_pow_32_is_float32_accurate_and_njit_agrees() -> None:
    rng = np.random.default_rng(11)
    y = np.concatenate([np.exp2(rng.uniform(-149, 128, 20000)), rng.uniform(0, 1, 20000)])
    y = np.minimum(y, 3.4e38).astype(np.float32)
    w = rng.uniform(-128, 128, y.size).astype(np.float32)
    got = pow_32(y, w)
    with np.errstate(all="ignore"):
        exact = np.power(y.astype(np.longdouble), w.astype(np.longdouble))
    normal = (exact > 2.0**-126) & (exact < 3.4e38)
    ulp = np.spacing(exact[normal].astype(np.float32)).astype(np.longdouble)
    err = np.abs(got[normal].astype(np.longdouble) - exact[normal]) / ulp
    # Measured: 0.5008 ulp (tests/bench/accuracy.py); long double has 64 bits on x86 and 53
    # elsewhere, where the reference itself is off by up to ~|w log2 y| float64 ulps.
    assert float(err.max()) < 0.75

    @numba.njit(cache=False)
    def loop(y: np.ndarray, w: np.ndarray) -> np.ndarray:
        out = np.empty_like(y)
        for i in range(y.size):
            out[i] = fmath.pow_32(y[i], w[i])
        return out

    with np.errstate(all="ignore"):
        assert same_bits(loop(y, w), got)
