"""Issue 27 item 20: the tolerance model decided SLT/SGE in IEEE's order (-0 = +0, NaN never
less) where the spec's sides use §2.14.1.11's total order, so under spec it built the bound
around a value neither side computes. The model now takes the order, the sign of a zero
product and MIN/MAX/ABS's zeros from the checked policy itself (`ZeroRules.of`)."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from test_crosscheck import ITEM20

from vpasm.asm.isa import OUTPUT_INDEX
from vpasm.sim.backends import get_executor
from vpasm.sim.numerics import NAMES
from vpasm.sim.runtime import prepare
from vpasm.verify import crosscheck as cc
from vpasm.verify.tolerance import output_bounds

TEX0 = OUTPUT_INDEX["TEX0"]
ZEROS_NANS = [0.0, -0.0, np.inf, -np.inf, np.nan, -np.nan, 1.0, -2.5]


@pytest.mark.gl
def test_hardening2_item20_counterexample_within_bound() -> None:
    report = cc.crosscheck(ITEM20, n=64, seed=522, extremes=True, locate=False)
    assert report.ok, report.as_dict()


@pytest.mark.parametrize("numerics", NAMES)
@pytest.mark.parametrize("op", ["SLT", "SGE", "MIN", "MAX", "MUL", "ABS"])
def test_hardening2_item20_model_value_is_the_policy_value(numerics: str, op: str) -> None:
    """Where the model calls a result exact (bound 0), it is the policy's result bit for bit
    (a zero's sign included, NaN for NaN): on every pair of zeros, infinities and NaNs of
    either sign."""
    pairs = np.array(list(itertools.product(ZEROS_NANS, ZEROS_NANS)), dtype=np.float32)
    a = np.repeat(pairs[:, :1], 4, axis=1)
    b = np.repeat(pairs[:, 1:], 4, axis=1)
    args = "v[1]" if op == "ABS" else "v[1], R1"
    src = f"!!VP1.1\nMOV R1, v[2];\n{op} o[TEX0], {args};\nMOV o[HPOS], v[0];\nEND"
    inputs = prepare(src, {1: a, 2: b}, None, ["TEX0"], numerics, None)
    side = get_executor("reference")(inputs)[TEX0].astype(np.float64)
    _, machine = output_bounds(inputs)
    value = np.stack([machine.outputs[TEX0][c].v for c in range(4)], axis=1)
    exact = np.stack([machine.outputs[TEX0][c].e == 0 for c in range(4)], axis=1)
    same = (np.isnan(side) & np.isnan(value)) | (
        (side == value) & (np.signbit(side) == np.signbit(value)))
    wrong = exact & ~same
    assert exact[:, 0].sum() >= 8  # the check is not vacuous
    assert not wrong.any(), [(tuple(pairs[i]), side[i, 0], value[i, 0])
                             for i in np.flatnonzero(wrong[:, 0])][:5]


def test_hardening2_item20_log_special_values_in_model() -> None:
    """LOG(+-0), LOG(+-Inf), LOG(NaN): the model's x and y are the spec's special values
    (it had frexp's -1 and 0 for LOG(0).x, y)."""
    x = np.array([[0.0], [-0.0], [np.inf], [-np.inf], [np.nan]], dtype=np.float32)
    inputs = prepare("!!VP1.0\nLOG o[TEX0], v[1].x;\nMOV o[HPOS], v[0];\nEND", {1: x}, None,
                     ["TEX0"], "spec", None)
    _, machine = output_bounds(inputs)
    qx, qy = machine.outputs[TEX0][0].v, machine.outputs[TEX0][1].v
    assert qx[:4].tolist() == [-np.inf, -np.inf, np.inf, np.inf] and np.isnan(qx[4])
    assert qy[:4].tolist() == [1.0] * 4 and np.isnan(qy[4])


# -- survivors of `make mutate` (tests/mutate.py) over vpasm/verify/tolerance.py -------------

def _model(src: str, x: list[list[float]], numerics: str = "spec") -> tuple[np.ndarray, ...]:
    """(value, per-side bound) of o[TEX0] for one-instruction programs reading v[1]."""
    inputs = prepare(f"!!VP1.1\nMOV R1, v[2];\n{src}\nMOV o[HPOS], v[0];\nEND",
                     {1: np.array(x, dtype=np.float32),
                      2: np.array(x, dtype=np.float32)[:, ::-1].copy()}, None, ["TEX0"],
                     numerics, None)
    _, machine = output_bounds(inputs)
    reg = machine.outputs[TEX0]
    return (np.stack([reg[c].v for c in range(4)], axis=1),
            np.stack([reg[c].e for c in range(4)], axis=1))


def test_hardening2_mutate_add_bound_is_one_ulp() -> None:
    """ADD of exact operands: one float32 ulp of the result (2^-23 relative) plus 2^-126 on
    each side, as the module's docstring states. Mutant killed: mag * EPS32 -> mag / EPS32."""
    v, e = _model("ADD o[TEX0], v[1], R1;", [[1.5, 2.25, -3.0, 8.0]])
    s = np.array([1.5 + 8.0, 2.25 - 3.0, -3.0 + 2.25, 8.0 + 1.5])
    assert v[0].tolist() == s.tolist()
    np.testing.assert_allclose(e[0], np.abs(s) * 2.0**-23 + 2.0**-126, rtol=1e-12)


def test_hardening2_mutate_dot_value_and_bound() -> None:
    """DP3's model value is the exact dot product (each term once). Mutant killed: the sum
    starting again at the first term (values[0:])."""
    v, e = _model("DP3 o[TEX0], v[1], R1;", [[1.0, 2.0, 3.0, 4.0]])
    assert v[0, 0] == 1 * 4 + 2 * 3 + 3 * 2
    assert 0 < e[0, 0] < 1e-4


def test_hardening2_mutate_lit_power_bound() -> None:
    """LIT's power: at least the EXP/LOG combination's relative (1 + ln 2 |w|) 2^-11 of the
    power (§2.14.1.11). Mutant killed: (1 + ln2 |w|) -> (1 - ln2 |w|)."""
    v, e = _model("LIT o[TEX0], v[1];", [[1.0, 0.5, 0.0, 10.0]])
    z = 0.5**10
    assert v[0, 2] == pytest.approx(z, rel=1e-12)
    assert e[0, 2] >= z * (1 + np.log(2) * 10) * 2.0**-11


def test_hardening2_mutate_exp_underflow() -> None:
    """EXP below 2^-149 is (0, 0, 0) exactly on every side; between 2^-149 and 2^-127 a side
    may keep or flush, so the bound covers 0 and the real value; an ordinary t is untouched.
    Mutants killed: f < -149 -> f < +149, ~under -> -under, the underflow value 0 -> -1."""
    v, e = _model("EXP o[TEX0], v[1].x;", [[-200.0, 0, 0, 1], [-140.5, 0, 0, 1],
                                            [3.25, 0, 0, 1]])
    assert v[0, :3].tolist() == [0.0, 0.0, 0.0] and e[0, :3].tolist() == [0.0, 0.0, 0.0]
    assert v[1, :3].tolist() == [0.0, 0.0, 0.0]
    assert e[1, 0] >= 2.0**-141 and e[1, 1] >= 0.5
    assert v[2, :3].tolist() == [8.0, 0.25, pytest.approx(2**3.25)]


def test_hardening2_mutate_log_ordinary_values() -> None:
    """LOG of an ordinary positive number keeps frexp's exponent and mantissa (only 0 and Inf
    are special). Mutant killed: a == 0 -> a >= 0 in the special-value test."""
    v, _ = _model("LOG o[TEX0], v[1].x;", [[8.0, 0, 0, 1], [0.75, 0, 0, 1]])
    assert v[0, :3].tolist() == [3.0, 1.0, 3.0]
    assert v[1, :2].tolist() == [-1.0, 1.5]
