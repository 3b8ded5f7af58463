"""vpasm's exp2/log2 in vector lanes give the bits of the scalar code.

The compiled kernels run EXP and LIT's power in loops that LLVM is told to vectorise
(`fmath.vectorize_loop`, `vpasm.sim.backends.fused`). Here the same functions run in such a
loop and, as the reference, one call at a time from Python (one scalar call of the compiled
function: no loop to vectorise), over random bit patterns and every edge value, and must
agree bit for bit. ``python tests/test_fmath_lanes.py N`` runs the same check over N random
inputs per function (the tests use 2^17).
"""

from __future__ import annotations

import math
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from vpasm.sim import fmath

numba = pytest.importorskip("numba") if __name__ != "__main__" else __import__("numba")

_N = 1 << 17
_UNARY = ("exp2_64", "log2_64", "exp2_32", "log2_32")
_BINARY = ("pow_64", "pow_64_zero_rule", "pow_32")


def _f64(bits: int) -> float:
    return float(np.array([bits], dtype=np.uint64).view(np.float64)[0])


def _edges64() -> np.ndarray:
    """Every edge value of exp2/log2/pow's float64 argument, with its neighbours."""
    base = [0.0, 1.0, 2.0, 0.5, 128.0, 127.0, 129.0, 32.0, 5.0, 1024.0, 1023.0, 1075.0,
            1074.0, 1080.0, 1079.0, 2.0 ** -60, 2.0 ** -1022, 5e-324, 2.0 ** -1022 - 5e-324,
            np.finfo(np.float64).max, float(np.finfo(np.float32).max),
            float(np.finfo(np.float32).tiny), float(np.float32(2.0 ** -149)), 1 / 3, 0.1,
            np.log(2.0), 1.0 / 64, 1.0 / 32, np.inf]
    base += [2.0 ** e for e in range(-1074, 1024)]
    vals = np.array(base, dtype=np.float64)
    bits = vals.view(np.int64)
    near = np.concatenate([bits + d for d in range(-3, 4)])
    near = near[(near >= 0) & (near <= 0x7FF0000000000000)].view(np.float64)
    nans = np.array([0x7FF8000000000000, 0x7FF0000000000001, 0x7FF4000000000000,
                     0x7FFFFFFFFFFFFFFF, 0x7FF8000000000123], dtype=np.int64).view(np.float64)
    pos = np.concatenate([near, nans, np.arange(-1100, 1101, 0.25)])
    return np.concatenate([pos, -pos])


def _random64(rng: np.random.Generator, n: int) -> np.ndarray:
    """Random bit patterns (every class), random values in exp2's range, near 1 and float32
    patterns widened."""
    q = n // 4
    with np.errstate(invalid="ignore"):  # float32 NaN patterns widened
        f32 = rng.integers(0, 1 << 32, size=q, dtype=np.uint64).astype(np.uint32)
        widened = f32.view(np.float32).astype(np.float64)
    bits = rng.integers(0, 1 << 63, size=q, dtype=np.int64) * rng.choice([1, -1], size=q)
    return np.concatenate([
        bits.view(np.float64),
        rng.uniform(-1100.0, 1100.0, size=q),
        1.0 + rng.uniform(-2.0 ** -6, 2.0 ** -6, size=q),
        widened,
    ])


def _lane_loop(name: str, arity: int) -> Callable[..., None]:
    """``out[i] = fmath.<name>(args[i])`` in a loop LLVM is told to vectorise."""
    f = getattr(fmath, name)
    if arity == 1:
        @numba.njit(nogil=True, error_model="numpy")
        def loop1(x: Any, out: Any) -> None:
            for i in range(x.size):
                out[i] = f(x[i])
                fmath.vectorize_loop()

        return loop1

    @numba.njit(nogil=True, error_model="numpy")  # as the kernels (jitcache)
    def loop2(y: Any, w: Any, out: Any) -> None:
        for i in range(y.size):
            out[i] = f(y[i], w[i])
            fmath.vectorize_loop()

    return loop2


def _dtype(name: str) -> type:
    return np.float32 if name.endswith("_32") else np.float64


def _check(name: str, args: list[np.ndarray]) -> int:
    """Lanes against one scalar call per element; the number of inputs compared."""
    dt = _dtype(name)
    with np.errstate(all="ignore"):  # float64 inputs outside float32's range
        args = [a.astype(dt) for a in args]
    out = np.empty(args[0].size, dt)
    with np.errstate(all="ignore"):
        _lane_loop(name, len(args))(*args, out)
    f = getattr(fmath, name)
    want = np.array([f(*a) for a in zip(*(a.tolist() for a in args), strict=True)], dt)
    differ = out.view(f"u{dt().itemsize}") != want.view(f"u{dt().itemsize}")
    if len(args) == 2:
        # pow of two NaNs: w * log2(y) multiplies two NaNs, and which payload an IEEE multiply
        # passes on is its operand order, which LLVM may swap (fmul commutes) -- in vector and
        # scalar code differently. Any NaN then; every policy makes pow's NaNs canonical.
        both = np.isnan(args[0]) & np.isnan(args[1]) & np.isnan(out) & np.isnan(want)
        differ &= ~both
    bad = np.flatnonzero(differ)
    assert bad.size == 0, (name, [a[bad[:5]] for a in args], out[bad[:5]], want[bad[:5]])
    return out.size


def _pow_args(rng: np.random.Generator, n: int) -> list[np.ndarray]:
    """Bases (edges, random patterns, random positives) and powers (LIT's range, its clamp
    +-128 and next to it, integers, zero, specials)."""
    edges = _edges64()
    y = np.concatenate([np.repeat(edges, 3), _random64(rng, n),
                        rng.uniform(0.0, 4.0, size=n)])
    w_special = np.array([0.0, -0.0, 1.0, -1.0, 32.0, 5.0, 16.0, 17.0, 128.0, -128.0,
                          np.nextafter(128.0, 0.0), np.nextafter(-128.0, 0.0), 0.5, np.inf,
                          -np.inf, np.nan, 1e-300, 1e300])
    w = np.concatenate([rng.choice(w_special, size=y.size // 2),
                        rng.uniform(-128.0, 128.0, size=y.size - y.size // 2)])
    return [y, rng.permutation(w)]


@pytest.mark.parametrize("name", _UNARY)
def test_lanes_give_the_scalar_bits(name: str) -> None:
    rng = np.random.default_rng(22)
    _check(name, [np.concatenate([_edges64(), _random64(rng, _N)])])


@pytest.mark.parametrize("name", _BINARY)
def test_lanes_give_the_scalar_bits_of_the_power(name: str) -> None:
    _check(name, _pow_args(np.random.default_rng(23), _N // 2))


def test_a_marked_loop_is_vectorised() -> None:
    """log2_64's loop is one LLVM's cost model declines unasked (its table reads): marked, it
    has a vector body (8 lanes: `fmath.vectorize_loop`)."""
    loop = _lane_loop("log2_64", 1)
    loop(np.ones(8), np.empty(8))
    assert "vector.body" in loop.inspect_llvm(loop.signatures[0])


# LOG is not here: every policy's LOG calls libm's frexp, and its loop stays scalar (fused).
_TABLE_PROGRAMS = {
    "EXP": "!!VP1.0\nEXP R0, v[OPOS].x;\nMUL o[HPOS], R0, v[NRML];\nEND",
    "LOG": "!!VP1.0\nLOG R0, v[OPOS].x;\nMUL o[HPOS], R0, v[NRML];\nEND",
    # LIT's power a constant no small integer (vpasm's pow), its base per vertex
    "LIT": "!!VP1.0\nMOV R1, v[OPOS];\nMOV R1.w, c[0].x;\nLIT R0, R1;\n"
           "MUL o[HPOS], R0, v[NRML];\nEND",
}


def _attributes(rng: np.random.Generator, n: int) -> dict[str, np.ndarray]:
    with np.errstate(all="ignore"):  # float64 edges and patterns: some become +-Inf, +-0
        a = np.concatenate([_edges64(), _random64(rng, n)]).astype(np.float32)
    a = rng.permutation(np.resize(a, 4 * (a.size // 4))).reshape(-1, 4)
    return {"OPOS": a, "NRML": rng.permutation(a)}


@pytest.mark.parametrize(("program", "power"),
                         [("EXP", 32.0), ("LOG", 0.0), ("LIT", 32.0), ("LIT", -20.5),
                          ("LIT", 128.0)])
def test_kernels_with_table_steps_vectorise_and_keep_the_bits(
        program: str, power: float, capfd: pytest.CaptureFixture[str],
        monkeypatch: pytest.MonkeyPatch) -> None:
    """A kernel holding EXP or LIT's pow, compiled afresh under every policy: LLVM
    vectorises it (a vector body, and no "loop not vectorized" warning on stderr: the
    vectoriser was told to) and its outputs have the NumPy tier's bits."""
    import vpasm
    from vpasm.sim import policies
    from vpasm.sim.backends import fused, simd
    from vpasm.sim.runtime import prepare

    monkeypatch.setenv("VPASM_CACHE_DIR", "")  # compile now: LLVM speaks only then
    simd.forget()
    attrs = _attributes(np.random.default_rng(24), 1 << 12)
    constants = np.zeros((96, 4), np.float32)
    constants[0, 0] = power
    capfd.readouterr()
    for policy in policies.names():
        ran = {}
        for jit in ("always", "never"):
            run = prepare(vpasm.parse(_TABLE_PROGRAMS[program]), attrs, constants, None,
                          policy, options={"threads": 1, "jit": jit})
            with np.errstate(all="ignore"):
                ran[jit] = simd.execute(run)
        for o in ran["never"]:
            assert ran["always"][o].tobytes() == ran["never"][o].tobytes(), (policy, o)
        lowered = simd.compiled(run).fused
        assert lowered and "fmath.vectorize_loop()" in lowered.source, policy
        fn = fused.kernel(lowered)
        assert "vector.body" in fn.inspect_llvm(fn.signatures[0]), policy
    assert "not vectorized" not in capfd.readouterr().err


def test_a_lit_whose_power_varies_per_vertex_compiles_without_llvm_warnings(
        capfd: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch) -> None:
    """LIT with its power from a register (a different power per vertex): in the benchmark's
    64-instruction program, under exact, LLVM could not vectorise the policy's whole LIT when
    told to, and said so on stderr (six lines); such a loop is left to the cost model. Same
    bits as the NumPy tier, and nothing on stderr."""
    import importlib.util

    import vpasm
    from vpasm.sim.backends import simd
    from vpasm.sim.runtime import prepare

    path = Path(__file__).parent / "bench" / "interleaved.py"
    spec = importlib.util.spec_from_file_location("interleaved_bench", path)
    assert spec and spec.loader
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    src = bench.program(64)
    assert "LIT R1, R0;" in src
    monkeypatch.setenv("VPASM_CACHE_DIR", "")  # compile now: LLVM speaks only then
    simd.forget()
    rng = np.random.default_rng(1)
    a = rng.normal(size=(3000, 3)).astype(np.float32)
    params = bench.parameters(rng)
    capfd.readouterr()
    ran = {}
    for jit in ("always", "never"):
        run = prepare(vpasm.parse(src), {"OPOS": a, "NRML": a}, params, None,
                      "exact", options={"threads": 1, "jit": jit})
        with np.errstate(all="ignore"):
            ran[jit] = simd.execute(run)
    assert ran["always"][0].tobytes() == ran["never"][0].tobytes()
    assert simd.compiled(run).fused
    assert "not vectorized" not in capfd.readouterr().err


def _log_oracle(policy: str, t: np.ndarray) -> list[np.ndarray]:
    """LOG as the policies computed it with libm's frexp (before its split went to the bits):
    (exponent, mantissa, log2 |t|), the special values of §2.14.1.10.16, and the policy's NaN
    (spec and exact: +NaN everywhere; fast: |t| twice and its log2)."""
    from vpasm.sim import fmath

    a = np.abs(t)
    if policy == "spec":
        qz = fmath.ufunc("log2_64")(a.astype(np.float64)).astype(np.float32)
    else:
        qz = fmath.ufunc("log2_32" if policy == "fast" else "log2_64")(a)
    out = [np.empty_like(a) for _ in range(3)]
    for i, v in enumerate(a):
        if v != v:
            row = (v, v, qz[i]) if policy == "fast" else (np.nan,) * 3
        elif v == 0 or v == np.inf:
            row = (-np.inf, 1.0, -np.inf) if v == 0 else (np.inf, 1.0, np.inf)
        else:
            m, e = math.frexp(float(v))
            row = (e - 1, 2.0 * m, qz[i])
        for o, r in zip(out, row, strict=True):
            o[i] = r
    return out


@pytest.mark.parametrize("policy", ["spec", "fast", "exact"])
def test_log_splits_on_the_bits_as_frexp_did(policy: str) -> None:
    """`common.log_parts` splits |t| on its bits (so that a loop of LOG vectorises): the
    policy's LOG gives what it gave with libm's frexp, on every special value, float32 and
    float64 denormals and random bit patterns."""
    import numba

    from vpasm.sim import policies

    log = policies.get(policy).ops["log"]
    dtype = policies.get(policy).dtype

    @numba.njit(error_model="numpy")
    def run(t: np.ndarray, o1: np.ndarray, o2: np.ndarray, o3: np.ndarray) -> None:
        for i in range(t.shape[0]):
            o1[i], o2[i], o3[i] = log(t[i])

    rng = np.random.default_rng(7)
    with np.errstate(all="ignore"):
        if dtype == np.float64:
            t = np.concatenate([_edges64(), _random64(rng, 1 << 14)])
        else:
            bits = rng.integers(-(1 << 31), 1 << 31, 1 << 14, dtype=np.int64).astype(np.int32)
            t = np.concatenate([_edges64().astype(np.float32), bits.view(np.float32)])
    out = [np.empty_like(t) for _ in range(3)]
    with np.errstate(all="ignore"):
        run(t, *out)
        want = _log_oracle(policy, t)
    for k in range(3):
        same = out[k].view(np.uint8).reshape(t.size, -1) == want[k].view(np.uint8).reshape(
            t.size, -1)
        bad = np.nonzero(~same.all(axis=1))[0]
        assert bad.size == 0, (policy, k, t[bad[:5]], out[k][bad[:5]], want[k][bad[:5]])


if __name__ == "__main__":
    n = int(sys.argv[1]) if len(sys.argv) > 1 else _N
    total = 0
    for seed, nm in enumerate(_UNARY):
        rng = np.random.default_rng(seed)
        total += _check(nm, [np.concatenate([_edges64(), _random64(rng, n)])])
    for seed, nm in enumerate(_BINARY, start=10):
        total += _check(nm, _pow_args(np.random.default_rng(seed), n // 2))
    print(f"identical: {total} inputs")
