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
