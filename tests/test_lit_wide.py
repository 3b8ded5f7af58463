"""A constant integer LIT power multiplied out where the product decides the policy's answer
(`vpasm.sim.backends.fused._lit_wide`, spec's `lit_decided`, nv2a's `_lit_decided`), issue 22.

A fused kernel computes |y|^k (k a constant integer, above 16 under spec, any from 2 to 127 in
magnitude under nv2a) by a few float64 multiplies and keeps that answer for the lanes where a
float64 within 2^-41 of the product rounds (spec) or truncates (nv2a) to the same float32; a
block holding any other lane runs the policy's own LIT, vpasm's pow. Held here:

* the margin: over LIT's range, the product and vpasm's pow lie far closer together than 2^-41
  (the argument in spec's `lit_decided` is about these two errors);
* the bits: kernels against the NumPy plan (which runs the policy's LIT) on random, special and
  adversarial bases -- the last ones, from `tests/fixtures/lit_wide_crossings.json`, are bases
  whose product and pow round or truncate to different float32 values, so a kernel that trusted
  its product there (a margin too small, a fix-up loop that did not run) would fail. Regenerate
  them with ``python tests/test_lit_wide.py`` (a seeded search; the test checks each one is a
  crossing).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest

from vpasm.sim.policies.constants import int_power_steps

FIXTURE = Path(__file__).parent / "fixtures" / "lit_wide_crossings.json"
MARGIN = 2.0 ** -41  # the distance lit_decided asks of the product (2^12 float64 ulps)
SPEC_POWERS = (17, 20, 24, 31, 32, 33, 50, 64, 100, 127, -17, -20, -32, -64, -127)
NV2A_POWERS = (2, 3, 5, 8, 16, 32, 127, -2, -5, -32, -127)


def _product(base: np.ndarray, k: int) -> np.ndarray:
    """The kernel's product: `int_power_steps`' multiplies in float64, a division for k < 0."""
    steps, result = int_power_steps(k)
    values = [base]
    for a, b in steps:
        values.append(values[a] * values[b])
    g = values[result]
    return 1.0 / g if k < 0 else g


def _pow(base: np.ndarray, k: int) -> np.ndarray:
    """vpasm's pow as both policies' LIT computes it for a power k that no clamp changes."""
    from vpasm.sim import fmath

    return fmath.ufunc("pow_64_zero_rule")(base, np.float64(k))


def _spec_answer(p: np.ndarray) -> np.ndarray:
    """spec's rounding of a power (`round_nearest`): nearest float32, a denormal +0."""
    r = p.astype(np.float32)
    return np.where(np.abs(r) < np.float32(2.0 ** -126), np.float32(0), r)


def _nv2a_answer(p: np.ndarray) -> np.ndarray:
    """nv2a's truncation of a power (`lit`): toward zero, +0 below 2^-126, +Inf from 2^128."""
    bits = p.view(np.int64) & np.int64(-(1 << 29))
    with np.errstate(over="ignore"):
        r = bits.view(np.float64).astype(np.float32)
    r = np.where(p < 2.0 ** -126, np.float32(0), r)
    return np.where(p >= 2.0 ** 128, np.float32(np.inf), r)


ANSWER = {"spec": _spec_answer, "nv2a": _nv2a_answer}


def _bases(rng: np.random.Generator, k: int, n: int) -> np.ndarray:
    """float32 bases whose power k lies in float32's range, most where |k log2 y| is large
    (where pow's error is largest), as float64."""
    t = np.concatenate([rng.uniform(-126, -80, n // 3), rng.uniform(80, 128, n // 3),
                        rng.uniform(-126, 128, n - 2 * (n // 3))])
    return np.exp2(t / k).astype(np.float32).astype(np.float64)


@pytest.mark.parametrize("k", sorted(set(SPEC_POWERS) | set(NV2A_POWERS)))
def test_the_product_lies_far_inside_the_margin(k: int) -> None:
    """Over bases whose power is a float32 (the answers lit_decided has to decide), the
    product and pow differ by under a quarter of the margin: lit_decided's argument puts
    them within 2^-44, and the margin is 2^-41."""
    rng = np.random.default_rng(k + 1000)
    y = _bases(rng, k, 1 << 18)
    g, p = _product(y, k), _pow(y, k)
    rel = np.abs(g - p) / g
    assert np.max(rel) < MARGIN / 4, (k, np.log2(np.max(rel)))


def _kernel_and_plan(policy: str, k: int, x: np.ndarray, y: np.ndarray
                     ) -> tuple[np.ndarray, np.ndarray, str]:
    """LIT's output at power k for N.L = x and N.H = y on the fused kernel and on the NumPy
    plan, and the kernel's source."""
    import vpasm
    from vpasm.sim.backends import simd
    from vpasm.sim.runtime import prepare

    src = "!!VP1.0\nMOV R1, v[OPOS];\nMOV R1.w, c[0].x;\nLIT o[HPOS], R1;\nEND"
    attrs = {"OPOS": np.stack([x, y, x, x], axis=1).astype(np.float32)}
    constants = np.zeros((96, 4), np.float32)
    constants[0, 0] = k
    out = {}
    for jit in ("always", "never"):
        run = prepare(vpasm.parse(src), attrs, constants, None, policy,
                      options={"threads": 1, "jit": jit})
        with np.errstate(all="ignore"):
            out[jit] = simd.execute(run)[run.outputs[0]]
    lowered = simd.compiled(run).fused
    assert lowered is not None
    return out["always"], out["never"], lowered.source


def _specials() -> np.ndarray:
    v = [0.0, -0.0, 1.0, -1.0, 2.0, 0.5, 0.75, 0.625, 0.875, 0.8125, 1.5, 3.0, 1e-40, -1e-40,
         2.0 ** -126, 2.0 ** -10, np.finfo(np.float32).max, np.inf, -np.inf, np.nan, -np.nan]
    return np.array(v, np.float32)


@pytest.mark.parametrize("policy", ["spec", "nv2a"])
def test_kernels_keep_the_policys_lit_bits(policy: str) -> None:
    """Random, special and adversarial bases, every power of the policy's list: the kernel
    multiplies out (its source has the fix-up loop) and has the plan's bits, and the
    adversarial bases are crossings (their product gives another answer than pow)."""
    rng = np.random.default_rng(22)
    crossings = json.loads(FIXTURE.read_text())[policy]
    powers = SPEC_POWERS if policy == "spec" else NV2A_POWERS
    sp = _specials()
    for k in powers:
        hard = np.array([int(b, 16) for kk, b in crossings if kk == k], np.uint32).view(np.float32)
        if hard.size:
            h = hard.astype(np.float64)
            assert np.all(ANSWER[policy](_product(h, k)) != ANSWER[policy](_pow(h, k))), k
        # The crossings first: no special base (a NaN: a block its product cannot decide)
        # shares their block of 256 vertices, so theirs is fixed up for them alone.
        y = np.concatenate([hard, _bases(rng, k, 3000).astype(np.float32), np.repeat(sp, sp.size)])
        x = np.concatenate([np.ones(y.size - sp.size ** 2, np.float32), np.tile(sp, sp.size)])
        got, want, source = _kernel_and_plan(policy, k, x, y)
        assert "_n != 0:" in source, k  # the multiplied-out form, with its fix-up loop
        assert got.tobytes() == want.tobytes(), (policy, k)
    found = {kk for kk, _ in crossings}
    assert len(crossings) >= 8 and len(found & set(powers)) >= 3, (policy, len(crossings))


def _search(policy: str, powers: tuple[int, ...], samples: int) -> list[list]:
    """Bases whose product and pow give different answers: the fixture's crossings."""
    rng = np.random.default_rng(41)
    found: list[list] = []
    for k in powers:
        bits: set[int] = set()
        for _ in range(samples // (1 << 20)):
            y = _bases(rng, k, 1 << 20)
            with np.errstate(all="ignore"):
                differ = ANSWER[policy](_product(y, k)) != ANSWER[policy](_pow(y, k))
            bits |= {int(b) for b in y[differ].astype(np.float32).view(np.uint32)}
            if len(bits) >= 8:
                break
        found += [[k, f"{b:08x}"] for b in sorted(bits)[:8]]
    return found


if __name__ == "__main__":
    n = int(sys.argv[1]) if len(sys.argv) > 1 else 1 << 24
    data = {"note": f"python tests/test_lit_wide.py {n}: bases (float32 bits) whose product "
                    "and pow round (spec) or truncate (nv2a) apart",
            "spec": _search("spec", SPEC_POWERS, n), "nv2a": _search("nv2a", NV2A_POWERS, n)}
    FIXTURE.write_text(json.dumps(data, indent=0) + "\n")
    print({p: len(data[p]) for p in ("spec", "nv2a")})
