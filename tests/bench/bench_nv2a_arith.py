"""Benchmarks (pytest-benchmark) of the NV2A model's scalar functions in compiled loops, beside
spec's (`vpasm.sim.backends.scalar`): MUL, ADD, MAD and DP4 over 2^20 vertices, one loop each,
as the fused tier will inline them. The target (issue 23) is the nv2a policy at half of spec's
rate or better on a whole program; these show where the model's cost is. Run with
``pytest --benchmark-enable --benchmark-only tests/bench/bench_nv2a_arith.py``; never part of
the unit test run."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numba
import numpy as np
import pytest

from vpasm.sim.backends import scalar as sc
from vpasm.sim.policies import nv2a as na

N = 1 << 20
jit = numba.njit(cache=False, nogil=True, error_model="numpy")


@jit
def _spec_mad(a: np.float32, b: np.float32, c: np.float32) -> np.float32:
    return sc.spec_add(sc.spec_mul(a, b), c)


@jit
def _spec_dp4(a0: Any, a1: Any, a2: Any, a3: Any, b0: Any, b1: Any, b2: Any, b3: Any) -> Any:
    s = sc.spec_add(sc.spec_mul(a0, b0), sc.spec_mul(a1, b1))
    return sc.spec_add(sc.spec_add(s, sc.spec_mul(a2, b2)), sc.spec_mul(a3, b3))


def _loop2(fn: Any) -> Callable[..., None]:
    @jit
    def loop(x: np.ndarray, out: np.ndarray) -> None:
        for i in range(out.shape[0]):
            out[i] = fn(x[0, i], x[1, i])
    return loop


def _loop3(fn: Any) -> Callable[..., None]:
    @jit
    def loop(x: np.ndarray, out: np.ndarray) -> None:
        for i in range(out.shape[0]):
            out[i] = fn(x[0, i], x[1, i], x[2, i])
    return loop


def _loop8(fn: Any) -> Callable[..., None]:
    @jit
    def loop(x: np.ndarray, out: np.ndarray) -> None:
        for i in range(out.shape[0]):
            out[i] = fn(x[0, i], x[1, i], x[2, i], x[3, i], x[4, i], x[5, i], x[6, i], x[7, i])
    return loop


CASES = {
    ("mul", "nv2a"): _loop2(na.mul), ("mul", "spec"): _loop2(sc.spec_mul),
    ("add", "nv2a"): _loop2(na.add), ("add", "spec"): _loop2(sc.spec_add),
    ("mad", "nv2a"): _loop3(na.mad), ("mad", "spec"): _loop3(_spec_mad),
    ("dp4", "nv2a"): _loop8(na.dp4), ("dp4", "spec"): _loop8(_spec_dp4),
}


@pytest.mark.parametrize(("op", "arith"), sorted(CASES), ids=lambda k: str(k))
def test_compiled_loop(benchmark: Any, op: str, arith: str) -> None:
    x = np.random.default_rng(23).standard_normal((8, N)).astype(np.float32)
    out = np.empty(N, dtype=np.float32)
    loop = CASES[(op, arith)]
    loop(x, out)  # compile outside the timing
    benchmark(loop, x, out)
    assert np.isfinite(out).all()
