"""Issue 27, items 1 and 16: the commands that draw, run in a real (pseudo-)terminal of 80
columns, the way a user sees them; piped output hides what only a terminal draws."""

from __future__ import annotations

import io
import json
import re
from contextlib import redirect_stderr
from pathlib import Path

import numpy as np
import pytest
from terminal import assert_drawn_cleanly, vpasm_in_terminal

ROOT = Path(__file__).resolve().parent.parent
LECTURE = ROOT / "programs" / "lecture_lighting.vp"
SCENE = ROOT / "examples" / "scenes" / "lecture.toml"


def _streamed_inputs(tmp_path: Path, n: int = 20_000) -> list[str]:
    rng = np.random.default_rng(27)
    pos, nrm = tmp_path / "pos.npy", tmp_path / "nrm.npy"
    np.save(pos, rng.normal(size=(n, 4)))
    np.save(nrm, rng.normal(size=(n, 3)))
    return ["--attr", f"OPOS={pos}", "--attr", f"NRML={nrm}", "--const", "c[38]=5"]


def test_hardening2_item01_run_out_progress_in_a_terminal(tmp_path: Path) -> None:
    # The progress line formatted the total before the run knew it (None): a TypeError in any
    # terminal, invisible when piped. Small chunks make it draw many times.
    folder = tmp_path / "out"
    result = vpasm_in_terminal("run", str(LECTURE), *_streamed_inputs(tmp_path), "--out",
                               str(folder), "--chunk", "1000")
    assert_drawn_cleanly(result)
    assert np.load(folder / "COL0.npy").shape == (20_000, 4)
    assert "20000 vertices in" in result.text


def test_hardening2_item01_run_out_dask_progress_in_a_terminal(tmp_path: Path) -> None:
    folder = tmp_path / "out"
    result = vpasm_in_terminal("run", str(LECTURE), *_streamed_inputs(tmp_path), "--out",
                               str(folder), "--chunk", "5000", "--dask", "local")
    assert_drawn_cleanly(result)
    assert np.load(folder / "HPOS.npy").shape == (20_000, 4)


def test_hardening2_item16_rates_keep_their_figures() -> None:
    from vpasm.cli.common import rate_text

    # A slow run is not "0.0 M vertices/s"; each rate keeps three figures in its own unit.
    assert rate_text(36_400.0) == "36.4 k vertices/s"
    assert rate_text(12.0) == "12 vertices/s"
    assert rate_text(4_180_000.0) == "4.18 M vertices/s"
    assert rate_text(999_990.0) == "1 M vertices/s"
    assert rate_text(2.5e9) == "2.5 G vertices/s"


def test_hardening2_item16_a_piped_run_says_it_is_alive() -> None:
    from vpasm.cli.run import _PipedProgress

    note = _PipedProgress("running x.vp", every=0.0)
    err = io.StringIO()
    with redirect_stderr(err):
        note(1_000, 10_000)
        note(10_000, 10_000)  # the end: the summary line says it, not the progress
    lines = err.getvalue().splitlines()
    assert len(lines) == 1 and lines[0].startswith("running x.vp: 1,000/10,000 vertices (10 %)")


def test_hardening2_item16_run_table_keeps_every_number_in_80_columns(tmp_path: Path) -> None:
    prog = tmp_path / "wide.vp"
    prog.write_text("!!VP1.0\nMOV o[HPOS], v[0];\nMOV o[COL0], v[3];\nMOV o[TEX0], v[8];\nEND\n")
    values = "-1.23456e-20,3.40282e+38,-7.65432e-31,1.11111e+22"
    result = vpasm_in_terminal("run", str(prog), "--attr", f"OPOS={values}", "--attr",
                               f"COL0={values}", "--attr", f"TEX0={values}")
    assert_drawn_cleanly(result)
    expected = [f"{float(np.float32(x)):.6g}" for x in values.split(",")]
    # Three outputs x (min, max, vertex 0): every number whole, exponent included.
    for number in expected:
        assert result.text.count(number) == 9, (number, result.text)
    assert "…" not in result.text


def test_hardening2_item16_sweep_table_keeps_every_number_in_80_columns() -> None:
    args = ["validate-lighting", str(SCENE), "--grid", "n_s=1,5"]
    result = vpasm_in_terminal(*args)
    assert_drawn_cleanly(result)
    doc = json.loads(vpasm_in_terminal(*args, "--json", columns=200).text)
    shown = set(re.findall(r"[-+0-9.e]+", result.text))
    for row in doc["rows"]:
        for key in ("max_error", "mean_error", "max_tolerance"):
            assert f"{row[key]:.3g}" in shown, (key, result.text)
    assert "…" not in result.text


def test_hardening2_item16_trace_fits_80_columns() -> None:
    trace = vpasm_in_terminal("trace", str(LECTURE), "--attr", "OPOS=1e30,2,3,1", "--const",
                              "c[0]=1e20,-3e-30,1,1", "--const", "c[38]=5")
    assert_drawn_cleanly(trace)
    assert "1e+30" in trace.text and "-3e-30" in trace.text and "…" not in trace.text


# Every command that draws (rich tables, progress bars), as a user types it, in an 80-column
# terminal: exit status, no traceback, and (fits) nothing drawn past the edge. Commands that
# print plain lines (a report, microcode) are left to the terminal's own wrapping.
DRAWING = [
    (["check", str(LECTURE)], 0, True),
    (["info", str(LECTURE)], 0, True),
    (["layouts"], 0, False),
    (["list"], 0, True),
    (["run", "lecture"], 0, True),
    (["run", "lecture_lighting", "--attr", "OPOS=1,2,3,1", "--check-finite"], 0, True),
    (["trace", "lecture", "--vertex", "3", "--slice", "o[COL0].x"], 0, True),
    (["tradeoff", "lecture_lighting", "--vertices", "512", "--runs", "1", "--sample", "64"],
     0, True),
    (["validate-lighting", "lecture"], 0, False),
    (["validate-lighting", str(ROOT / "examples" / "scenes")], 0, True),
    (["validate-lighting", str(SCENE), "--grid", "n_s=1,32", "--grid", "light=1,1,1;0,0,-1"],
     0, True),
]


@pytest.mark.parametrize(("argv", "status", "fits"), DRAWING,
                         ids=[" ".join(a[:2]).replace(str(ROOT) + "/", "") for a, _, _ in DRAWING])
def test_hardening2_item16_every_drawing_command_in_80_columns(
        argv: list[str], status: int, fits: bool) -> None:
    assert_drawn_cleanly(vpasm_in_terminal(*argv), status, fits=fits)


@pytest.mark.gl
@pytest.mark.parametrize("argv", [
    ["crosscheck", "lecture_lighting", "--vertices", "256"],
    ["crosscheck", "lecture"],
])
def test_hardening2_item16_crosscheck_in_80_columns(argv: list[str]) -> None:
    result = vpasm_in_terminal(*argv)
    assert_drawn_cleanly(result, fits=False)  # its tables fit; its input lines wrap
    assert "…" not in result.text


@pytest.mark.gl
def test_hardening2_item16_render_in_80_columns(tmp_path: Path) -> None:
    result = vpasm_in_terminal("render", "lecture", "-o", str(tmp_path / "l.png"), "--size",
                               "64x64")
    assert_drawn_cleanly(result, fits=False)
    assert (tmp_path / "l.png").is_file()


def test_hardening2_item16_a_piped_tradeoff_says_it_is_alive(
        capsys: pytest.CaptureFixture[str]) -> None:
    from vpasm.cli.main import main

    assert main(["tradeoff", "lecture_lighting", "--vertices", "128", "--runs", "1",
                 "--sample", "32"]) == 0
    lines = [x for x in capsys.readouterr().err.splitlines() if x.startswith("measuring ")]
    total = int(lines[0].split("/")[1].split(":")[0])
    assert len(lines) == total > 10 and lines[0].startswith("measuring 1/")
    assert main(["tradeoff", "lecture_lighting", "--vertices", "128", "--runs", "1",
                 "--sample", "32", "-q"]) == 0
    assert "measuring" not in capsys.readouterr().err
