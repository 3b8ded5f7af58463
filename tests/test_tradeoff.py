"""vpasm tradeoff (vpasm.verify.tradeoff): rows computed from runs, what the outputs require,
the plot and JSON, extreme inputs, and one clear line for each bad request."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

import vpasm
from vpasm.cli import main
from vpasm.verify import tradeoff as tr

# 1 + 0.75 ulp: round to nearest gives 1 + 1 ulp (the exact result's float32 rounding),
# round toward zero (spec, §2.14.1.11) gives 1.0, one ulp below it.
ONE_ADD = """!!VP1.0
MOV R0, v[1];
ADD o[COL0], v[0], R0;
MOV o[HPOS], v[0];
END"""
ATTRS = {"0": np.array([[1.0, 2.0, 4.0, 1.0]] * 8, np.float32),
         "1": np.array([[3 * 2.0**-25, 3 * 2.0**-24, 3 * 2.0**-23, 0.0]] * 8, np.float32)}
SOME = [tr.Combination("reference", "reference", p) for p in tr.POLICIES] + [
    tr.Combination("simd", "numpy", "spec")]


def _report(source: str, attrs: dict, outputs: list[str] | None = None,
            combos: list[tr.Combination] = SOME, constants: object = None) -> tr.Report:
    w = tr.program_workload(vpasm.parse(source), "test", attrs, constants, outputs, 0)
    return tr.measure(w, vertices=64, runs=1, threads=1, combos=combos)


def _row(report: tr.Report, label: str) -> tr.Row:
    return next(r for r in report.rows if r.combination.label == label)


def test_rounding_toward_zero_shows_as_ulps_and_nearest_as_none() -> None:
    report = _report(ONE_ADD, ATTRS, ["COL0"])
    spec = _row(report, "reference spec").errors[0]
    fast = _row(report, "reference fast").errors[0]
    assert spec.name == "COL0" and spec.max_ulp == 1 and spec.differing == 8
    assert fast.max_ulp == 0 and fast.differing == 0 and fast.max_abs > 0  # float32 rounding
    assert _row(report, "numpy spec").errors[0].max_ulp == 1  # the same bits as the reference
    assert _row(report, "reference exact").errors[0].max_ulp == 0
    assert 0 < spec.envelope <= 1.0  # one ulp is inside the spec's allowance for an ADD
    assert spec.worst_vertex is not None and spec.worst_inputs["0"][:2] == [1.0, 2.0]


DEAD = """!!VP1.0
MOV o[HPOS], v[0];
MUL R1, v[0], c[0];
ADD R1, R1, c[1];
MOV o[COL1], R1;
END"""


def test_a_dead_output_is_not_executed_when_not_asked_for() -> None:
    attrs = {"0": np.ones((16, 4), np.float32)}
    consts = {0: (2.0, 2.0, 2.0, 2.0), 1: (1.0, 1.0, 1.0, 1.0)}
    both = _report(DEAD, attrs, ["HPOS", "COL1"], SOME[:1], consts).requirement
    one = _report(DEAD, attrs, ["HPOS"], SOME[:1], consts).requirement
    assert (both.instructions, one.instructions, one.instructions_total) == (4, 1, 4)
    assert one.components < both.components == both.components_total == 16
    assert one.steps < one.steps_all == both.steps
    assert one.all_outputs == ("HPOS", "COL1")


RCP = """!!VP1.0
RCP o[COL0], v[0].x;
MOV o[HPOS], v[0];
END"""


def test_extreme_inputs_give_the_hand_counted_non_finite_outputs() -> None:
    """The extreme batch sets each component of v[0] in turn to each special value, then all
    four components to each of 14 large values. RCP reads v[0].x: it is ±Inf for x = ±0 under
    every policy, for the three denormals under spec (flushed to ±0) and fast (1/x overflows
    float32) but not exact (float64 holds 2^130 and 2^149), and NaN for NaN. HPOS is v[0]
    itself: non-finite where a component is ±Inf or NaN, 3 values x 4 components."""
    report = _report(RCP, {"0": np.full((4, 4), 0.5, np.float32)}, ["COL0", "HPOS"])
    counts = {e.combination.label: e.nonfinite for e in report.extremes}
    assert counts["reference spec"] == {"COL0": 6, "HPOS": 12}
    assert counts["reference fast"] == {"COL0": 6, "HPOS": 12}
    assert counts["reference exact"] == {"COL0": 3, "HPOS": 12}
    assert counts["numpy spec"] == counts["reference spec"]
    assert report.disagreements["COL0"] == 3  # the denormals: finite only under exact
    first = next(e for e in report.extremes if e.combination.label == "reference spec").first
    assert first is not None and "RCP" in first
    assert not report.defects


def test_the_plot_has_one_marker_per_row_and_the_json_every_row(tmp_path: Path) -> None:
    report = _report(ONE_ADD, ATTRS, ["COL0"])
    fig = tr.figure(report)
    points = [ln for ln in fig.axes[0].lines
              if len(ln.get_xdata()) == 1 and ln.get_marker() not in ("None", "")]
    assert len(points) == len(report.rows) == len(SOME)
    png = tr.plot(report, tmp_path / "t.png")
    with Image.open(png) as im:
        assert im.format == "PNG" and im.size[0] > 100
    doc = json.loads(tr.to_json(report))
    assert [r["label"] for r in doc["rows"]] == [c.label for c in SOME]
    assert {"cpu", "cores", "numpy", "numba"} <= set(doc["machine"])
    assert doc["rows"][0]["errors"][0]["name"] == "COL0"


def test_pareto_front() -> None:
    pts = [(1.0, 10.0), (2.0, 5.0), (3.0, 5.0), (0.5, 1.0), (2.5, 20.0)]
    assert tr.pareto_front(pts) == [3, 2]


@pytest.mark.parametrize("argv, message", [
    (["--vertices", "0"], "--vertices 0"),
    (["--outputs", "TEX3"], "TEX3"),
])
def test_bad_requests_are_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                   argv: list[str], message: str) -> None:
    prog = tmp_path / "p.vp"
    prog.write_text(ONE_ADD)
    plot = tmp_path / "t.png"
    assert main(["tradeoff", str(prog), "-q", "--plot", str(plot), *argv]) != 0
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and message in err and "Traceback" not in err
    assert not plot.exists()


def test_gl_unavailable_is_said_once_and_the_rest_measured(
        tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
        ) -> None:
    from vpasm.sim.backends import gl

    monkeypatch.setattr(gl, "gl_available", lambda: (False, "no EGL display"))
    prog = tmp_path / "p.vp"
    prog.write_text(ONE_ADD)
    out_json = tmp_path / "t.json"
    assert main(["tradeoff", str(prog), "-q", "--vertices", "256", "--runs", "1",
                 "--sample", "64", "--threads", "1", "--json", str(out_json)]) == 0
    text = capsys.readouterr().out
    assert text.count("not measured: gl (no EGL display)") == 1
    doc = json.loads(out_json.read_text())
    tiers = {r["combination"]["tier"] for r in doc["rows"]}
    assert tiers == {"reference", "numpy", "compiled"}
    assert doc["unavailable"] == {"gl": "no EGL display"}


def test_make_run_prints_a_short_tradeoff(capsys: pytest.CaptureFixture[str]) -> None:
    from vpasm.cli import mainjob

    assert mainjob.tradeoff_summary() == 0
    out = capsys.readouterr().out
    assert "vpasm tradeoff lecture" in out and "envelope used" in out
    for label in ("reference spec", "numpy fast", "compiled exact"):
        assert label in out
    assert " x2" not in out  # one thread count
