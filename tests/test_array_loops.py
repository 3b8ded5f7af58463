"""The NumPy plan's and the reference's loops (`vpasm.sim.policies.arrays`): a loop that
decides something once for every element gives the bits the per-element loop gives."""

from __future__ import annotations

import numpy as np
import pytest

from vpasm.sim import policies
from vpasm.sim.policies.arrays import LIT_PARTS, of

EDGES = [0.0, -0.0, 1.0, -1.0, 0.5, 2.0, 1e-38, 1e-45, -1e-45, 3.4e38, -3.4e38, np.inf, -np.inf,
         np.nan, 0.999999, 1.000001, 100.0, -100.0]
POWERS = [*range(-17, 18), 0.5, -0.5, 16.5, 32.0, -32.0, 127.9, 128.0, 129.0, -128.0, -129.0,
          1e30, -1e30, np.inf, -np.inf, np.nan, 1e-40, -0.0]


@pytest.mark.parametrize("name", policies.names())
def test_lit_with_one_power_is_the_per_element_lit(name: str) -> None:
    """LIT with a constant power (what a program's c[] gives) runs a loop that decides the
    power once (an integer power's loop then vectorises); its bits are those of the policy's
    own LIT element by element, for every power kind: integers to the multiplied-out limit
    and past it, fractions, the clamp's edges, Inf, NaN."""
    arrays = of(policies.get(name))
    dt = arrays.dtype
    rng = np.random.default_rng(5)
    x = np.concatenate([rng.normal(size=2000) * 4, EDGES, EDGES]).astype(dt)
    y = np.concatenate([rng.normal(size=2000) * 3, EDGES, EDGES[::-1]]).astype(dt)
    hoisted = all(arrays.policy.has(p) for p in LIT_PARTS)
    bits = np.uint64 if dt.itemsize == 8 else np.uint32
    for w in POWERS:
        one = dt.type(w)
        got = arrays.lit(x, y, one)
        want = arrays.lit(x, y, np.full(x.shape, one))  # w per element: the general loop
        for g, e in zip(got, want, strict=True):
            assert np.array_equal(g.view(bits), e.view(bits)), (name, w, hoisted)
