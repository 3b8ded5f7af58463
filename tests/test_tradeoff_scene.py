"""vpasm tradeoff in a scene's own units (vpasm.verify.scene_metrics): pixels and colour levels
against the exact picture, vertex positions in pixels, depth in 24-bit units, what each output
is consumed as, --require, the machine columns, the plot, and the command at 80 columns.

The scenes here are built so that the expected numbers follow from float32's grid by hand:
round to nearest (fast) and toward zero (spec, §2.14.1.11) part by one ulp at a chosen place.
"""

from __future__ import annotations

import fcntl
import json
import os
import pty
import re
import select
import struct
import subprocess
import sys
import termios
from pathlib import Path

import numpy as np
import pytest
from matplotlib.text import Text

from vpasm.cli import main
from vpasm.scene.files import load_scene
from vpasm.sim import numerics
from vpasm.verify import scene_metrics as sm
from vpasm.verify import tradeoff as tr

pytestmark = pytest.mark.gl  # the pictures are drawn by llvmpipe

SIZE = 8
# One small flat triangle around the centre of pixel column 2, row 5 from the bottom (window
# (2.5, 5.5)), and around no other pixel centre: NDC = window / 4 - 1 at 8x8.
PIXEL_COLUMN, PIXEL_ROW_FROM_BOTTOM = 2, 5
ONE_PIXEL_OBJ = "\n".join(
    f"v {x / (SIZE / 2) - 1:.6f} {y / (SIZE / 2) - 1:.6f} 0"
    for x, y in ((2.2, 5.2), (2.9, 5.2), (2.5, 5.9))) + "\nf 1 2 3\n"

# 32768 = 2^15 has a float32 ulp of 2^-8. Adding 0.75 ulp and taking 32768 away leaves 2^-8
# under round to nearest and 0 under round toward zero; exact (float64) keeps 0.75 * 2^-8.
# On a base of level 100 (100/255): fast 100 + 255/256 -> level 101, exact 100 + 0.747 -> 101,
# spec 100 -> level 100. One level, at the one pixel the triangle covers.
ONE_LEVEL_VP = """!!VP1.0
MOV o[HPOS], v[OPOS];
ADD R0.x, c[0].x, c[0].y;
ADD R0.x, R0.x, -c[0].x;
ADD o[COL0].xyz, R0.x, c[0].z;
MOV o[COL0].w, c[0].w;
END
"""
ONE_LEVEL_C0 = [32768.0, 0.75 * 2.0**-8, 100.0 / 255.0, 1.0]


def _scene(tmp_path: Path, program: str, obj: str, constants: dict[str, list[float]],
           size: int, name: str = "s") -> Path:
    (tmp_path / f"{name}.vp").write_text(program)
    (tmp_path / f"{name}.obj").write_text(obj)
    consts = "\n".join(f'"{k}" = {v!r}' for k, v in constants.items())
    path = tmp_path / f"{name}.toml"
    path.write_text(f"""name = "{name}"
program = "{name}.vp"
layout = "none"
outputs = ["HPOS", "COL0"]

[mesh]
kind = "file"
path = "{name}.obj"

[constants]
{consts}

[render]
size = [{size}, {size}]
background = [0.0, 0.0, 0.0]
shading = "flat"
""")
    return path


COMBOS = [tr.Combination("reference", "reference", p) for p in tr.POLICIES]


def _measure(path: Path, **kw: object) -> tr.Report:
    return tr.measure(tr.scene_workload(load_scene(path)), vertices=64, runs=1, threads=1,
                      combos=kw.pop("combos", COMBOS), **kw)  # type: ignore[arg-type]


def _row(report: tr.Report, label: str) -> tr.Row:
    return next(r for r in report.rows if r.combination.label == label)


@pytest.fixture
def one_level(tmp_path: Path) -> Path:
    return _scene(tmp_path, ONE_LEVEL_VP, ONE_PIXEL_OBJ, {"c[0]": ONE_LEVEL_C0}, SIZE)


def test_fast_and_spec_differ_by_one_level_at_the_known_pixel(one_level: Path) -> None:
    report = _measure(one_level, machine_policy=None)
    spec, fast, exact = (_row(report, f"reference {p}").scene for p in ("spec", "fast", "exact"))
    assert spec is not None and fast is not None and exact is not None
    assert (spec.pixels, spec.levels, spec.colour_levels) == (1, 1, 1)
    assert (fast.pixels, fast.levels, fast.colour_levels) == (0, 0, 0)
    assert (exact.pixels, exact.levels) == (0, 0)
    colour = next(u for u in spec.outputs if u.name == "COL0")
    assert colour.changed == 3 and colour.scored == 3  # every vertex of the triangle
    # The pixel itself: draw both pictures and look at it.
    scene = load_scene(one_level)
    pictures = sm.Pictures(scene)
    drawn = {p: pictures.draw([scene.run(scene.objects[0], "reference", p)])
             for p in ("spec", "fast")}
    row = SIZE - 1 - PIXEL_ROW_FROM_BOTTOM  # pictures are top row first
    differ = np.argwhere((drawn["spec"] != drawn["fast"]).any(axis=2))
    assert differ.tolist() == [[row, PIXEL_COLUMN]]
    assert drawn["spec"][row, PIXEL_COLUMN].tolist() == [100, 100, 100]
    assert drawn["fast"][row, PIXEL_COLUMN].tolist() == [101, 101, 101]
    # Nothing moved: the position and depth errors are 0 for every row.
    assert (spec.subpixel, spec.depth_ulp, fast.subpixel) == (0.0, 0.0, 0.0)


# Positions 0.3125, 0.4375, 0.28125 ... in [0.25, 0.5) have a float32 ulp u = 2^-25; adding
# 0.75 u to each: round to nearest lands 0.25 u past the exact value, round toward zero lands
# 0.75 u short of it for positive coordinates and 0.25 u past for negative ones. At 60 pixels
# a unit of NDC is 30 pixels: the largest errors are 0.75 u * 30 (spec) and 0.25 u * 30 (fast)
# pixels, far below a pixel and below llvmpipe's 1/256 sub-pixel step.
NUDGE_VP = """!!VP1.0
ADD o[HPOS].xy, v[OPOS], c[0];
MOV o[HPOS].zw, v[OPOS];
MOV o[COL0], c[1];
END
"""
NUDGE_OBJ = "v 0.3125 0.3125 0\nv -0.4375 0.28125 0\nv 0.46875 -0.34375 0\nf 1 2 3\n"
U = 2.0**-25


def test_an_error_below_a_pixel_leaves_the_picture_identical(tmp_path: Path) -> None:
    path = _scene(tmp_path, NUDGE_VP, NUDGE_OBJ,
                  {"c[0]": [0.75 * U, 0.75 * U, 0.0, 0.0], "c[1]": [0.5, 0.25, 0.75, 1.0]}, 60)
    report = _measure(path, machine_policy=None)
    spec, fast = _row(report, "reference spec").scene, _row(report, "reference fast").scene
    assert spec is not None and fast is not None
    assert spec.subpixel == pytest.approx(0.75 * U * 30, rel=1e-9)
    assert fast.subpixel == pytest.approx(0.25 * U * 30, rel=1e-9)
    assert spec.depth_ulp == 0.0
    assert (spec.pixels, spec.levels, fast.pixels, fast.levels) == (0, 0, 0, 0)
    position = next(u for u in spec.outputs if u.aspect == "position")
    assert position.scored == 3 and position.changed == 0  # no vertex changes sub-pixel step
    # The picture is not trivially empty: the triangle covers pixels in its colour.
    scene = load_scene(path)
    picture = sm.Pictures(scene).draw([scene.run(scene.objects[0], "reference", "exact")])
    assert picture is not None
    assert (picture == [128, 64, 191]).all(axis=2).sum() > 100


def test_outputs_nothing_draws_are_not_scored_and_hpos_depth_is(tmp_path: Path) -> None:
    program = ONE_LEVEL_VP.replace("END", "MOV o[TEX0], c[0];\nEND")
    path = _scene(tmp_path, program, ONE_PIXEL_OBJ, {"c[0]": ONE_LEVEL_C0}, SIZE)
    report = tr.measure(tr.scene_workload(load_scene(path), ["HPOS", "COL0", "TEX0"]),
                        vertices=16, runs=1, threads=1, combos=COMBOS[:1], machine_policy=None)
    uses = {(u.name, u.aspect): u for u in report.rows[0].scene.outputs}  # type: ignore[union-attr]
    assert set(uses) == {("HPOS", "position"), ("HPOS", "depth"), ("COL0", "colour"),
                         ("TEX0", "unused")}
    assert uses[("TEX0", "unused")].consumed is None and uses[("TEX0", "unused")].max is None
    assert "1/256" in (uses[("HPOS", "position")].consumed or "")  # llvmpipe: 8 sub-pixel bits
    assert uses[("COL0", "colour")].quantum == 1.0 and uses[("COL0", "colour")].unit == "level"
    lines = tr.consumed_lines(report)
    assert any(line.startswith("o[TEX0]: nothing draws it") for line in lines)


def test_positions_and_depth_in_window_units() -> None:
    """window() and position_uses() against hand-computed values: a vertex at NDC (0.5, -0.5,
    0) and w = 2 lands at pixel (75, 25) of 100x100 and depth 0.5."""
    hpos = np.array([[1.0, -1.0, 0.0, 2.0]])
    xy, z = sm.window(hpos, (100, 100))
    assert xy.tolist() == [[75.0, 25.0]] and z.tolist() == [0.5]
    moved = np.array([[1.0 + 2 * 0.01, -1.0, 2.0 * (1.0 / sm.DEPTH_UNITS) * 2, 2.0]])
    uses = sm.position_uses(moved, hpos, (100, 100), 8)
    pos, depth = uses
    assert pos.max == pytest.approx(0.5)  # 0.01 NDC at 50 pixels per unit
    assert depth.max == pytest.approx(1.0)  # z/w moved by 2 / (2^24 - 1); window z by half
    lost = sm.position_uses(np.array([[np.nan, 0, 0, 1.0]]), hpos, (100, 100), 8)
    assert lost[0].max == np.inf and lost[0].changed == 1


def test_extreme_effects_classify_each_vertex() -> None:
    hpos = np.array([[0.1, 0.1, 0.1, 1.0], [np.nan, 0, 0, 1], [0.1, 0.1, 0.1, 0.0],
                     [2.0, 0.0, 0.0, 1.0], [0.0, 0.0, 0.0, 1.0]])
    col = np.array([[0.5, 0.5, 0.5, 9.0], [0.5] * 4, [np.nan, 0, 0, 1], [1.5, 0, 0, 1],
                    [-0.1, 0.2, 0.2, 1]])
    effects = sm.extreme_effects({"HPOS": hpos, "COL0": col, "BFC0": col * np.nan}, False)
    assert effects["position lost"].tolist() == [False, True, False, False, False]
    assert effects["off screen"].tolist() == [False, False, True, True, False]
    assert effects["colour undefined"].tolist() == [False, False, True, False, False]
    # alpha 9 is not drawn; BFC0 (all NaN) is not drawn with one-sided lighting
    assert effects["colour saturates"].tolist() == [False, False, False, True, True]


def test_require_names_the_fastest_row_meeting_every_requirement(one_level: Path) -> None:
    report = _measure(one_level, machine_policy=None)
    choice = tr.choose(report, "pixels=0,levels<=1")
    assert isinstance(choice, tr.Choice)
    # The rows whose measured picture meets both (read off their scores, not the chooser):
    # not spec's (one level at one pixel), nor any other policy that rounds as spec does.
    meeting = [r for r in report.rows if r.scene is not None and r.scene.pixels == 0
               and (r.scene.levels or 0) <= 1]
    assert {r.combination.numerics for r in meeting} >= {"fast", "exact"}
    assert "spec" not in {r.combination.numerics for r in meeting}
    assert choice.chosen == max(meeting, key=lambda r: r.throughput).combination.label
    spec = next(v for v in choice.verdicts if v.label == "reference spec")
    assert not spec.meets and [(m.metric, m.value) for m in spec.misses] == [("pixels", 1.0)]
    assert [v.throughput for v in choice.verdicts] == sorted(
        (v.throughput for v in choice.verdicts), reverse=True)
    assert tr.choose(report, ["levels<=1", "subpixel<=1/16", "depth-ulp<=1"]).chosen == (
        max(report.rows, key=lambda r: r.throughput).combination.label)
    none = tr.choose(report, "levels<1,pixels<0")
    assert none.chosen is None and none.summary().startswith("no row meets")


@pytest.mark.parametrize("text, message", [
    ("pixel=0", "METRIC one of pixels, levels, subpixel, depth-ulp"),
    ("subpixel<=1/0", "not a number or a fraction"),
    ("levels<=-1", "at least 0"),
    ("depth-ulp>=1", "METRIC<=LIMIT"),
    (",", "no requirement given"),
])
def test_bad_requirements_are_one_clear_error(text: str, message: str) -> None:
    with pytest.raises(tr.InputError, match=re.escape(message)):
        tr.parse_requirements(text)


def test_fractions_and_ops_parse_to_limits() -> None:
    reqs = tr.parse_requirements(["pixels=0,levels<=1", "subpixel < 1/16", "machine-depth-ulp==2"])
    assert [(r.metric, r.op, r.limit, r.machine) for r in reqs] == [
        ("pixels", "=", 0.0, False), ("levels", "<=", 1.0, False),
        ("subpixel", "<", 0.0625, False), ("depth-ulp", "=", 2.0, True)]
    assert reqs[2].met(0.06) and not reqs[2].met(0.0625) and reqs[1].met(1.0)


def test_machine_columns_follow_numerics_machine(one_level: Path,
                                                 monkeypatch: pytest.MonkeyPatch) -> None:
    report = _measure(one_level)
    assert numerics.MACHINE is None or report.machine_policy == numerics.MACHINE
    monkeypatch.setattr(numerics, "MACHINE", None)
    absent = _measure(one_level)
    assert absent.machine_policy is None and all(r.machine is None for r in absent.rows)
    assert absent.as_dict()["rows"][0]["machine"] is None
    with pytest.raises(tr.InputError, match="no policy models the machine"):
        tr.choose(absent, "machine-pixels=0")
    # A policy named as the machine: each row against its picture; spec is 1 pixel off the
    # others, so no row is both the exact picture and spec's.
    monkeypatch.setattr(numerics, "MACHINE", "spec")
    named = _measure(one_level)
    assert named.machine_policy == "spec"
    m = {r.combination.numerics: r.machine for r in named.rows}
    assert m["spec"] is not None and m["spec"].pixels == 0
    assert m["fast"] is not None and (m["fast"].pixels, m["fast"].levels) == (1, 1)
    assert tr.choose(named, "pixels=0,machine-pixels=0").chosen is None
    assert "against the spec policy (the machine)" in tr.markdown(named)
    with pytest.raises(tr.InputError, match="not a numerics policy"):
        _measure(one_level, machine_policy="xbox")


def test_the_plot_is_honest_and_its_labels_do_not_overlap(one_level: Path) -> None:
    report = tr.measure(tr.scene_workload(load_scene(one_level)), vertices=256, runs=1,
                        threads=2, machine_policy=None)
    # The hardest case, independent of this machine's timings: every row within 16% of one
    # throughput, so that the markers sit on two short lines (0 and 1 pixel) and crowd.
    for k, row in enumerate(report.rows):
        row.throughput = 1e6 * (1 + 0.01 * k)
    fig = tr.figure(report)
    first, envelope = fig.axes[:2]
    assert "256 vertices timed" in fig._suptitle.get_text()
    assert f"{report.sample} vertices scored" in fig._suptitle.get_text()
    assert first.get_ylim()[0] < 0 < first.get_ylim()[1]  # 0 is on the axis, not below it
    assert "pixels" in first.get_ylabel() and "envelope" in envelope.get_ylabel()
    renderer = fig.canvas.get_renderer()
    for ax in (first, envelope):
        markers = [ln for ln in ax.lines if len(ln.get_xdata()) == 1]
        assert len(markers) == len(report.rows)
        texts = [t for t in ax.texts if t.get_text()]
        assert sorted(t.get_text() for t in texts) == sorted(
            r.combination.label for r in report.rows)
        # The text's own box (an annotation's extent includes its leader line).
        boxes = []
        for t in texts:
            t.update_positions(renderer)  # type: ignore[attr-defined]
            boxes.append(Text.get_window_extent(t, renderer))
        area = ax.get_window_extent(renderer)
        for k, a in enumerate(boxes):
            assert area.x0 <= a.x0 and a.x1 <= area.x1 and area.y0 <= a.y0 and a.y1 <= area.y1
            assert not any(a.overlaps(b) for b in boxes[k + 1:]), texts[k].get_text()
    with pytest.raises(tr.InputError, match="plot metric 'colour'"):
        tr.figure(report, "colour")


def _in_terminal(argv: list[str], columns: int = 80) -> tuple[int, str]:
    """Run the CLI under a pseudo-terminal ``columns`` wide; (exit status, what it showed)."""
    leader, follower = pty.openpty()
    fcntl.ioctl(follower, termios.TIOCSWINSZ, struct.pack("HHHH", 60, columns, 0, 0))
    env = {k: v for k, v in os.environ.items() if k not in ("COLUMNS", "LINES")}
    env["TERM"] = "xterm-256color"
    env["PYTHONPATH"] = str(Path(__file__).resolve().parent.parent)
    proc = subprocess.Popen([sys.executable, "-m", "vpasm.cli", *argv], stdin=follower,
                            stdout=follower, stderr=follower, env=env, close_fds=True)
    os.close(follower)
    chunks = []
    while True:
        ready, _, _ = select.select([leader], [], [], 1.0)
        if ready:
            try:
                data = os.read(leader, 65536)
            except OSError:  # the child closed the terminal
                break
            if not data:
                break
            chunks.append(data)
        elif proc.poll() is not None:
            break
    os.close(leader)
    status = proc.wait(timeout=600)
    text = b"".join(chunks).decode("utf-8", "replace")
    # Without the control sequences; a carriage return starts a line again (the progress bar
    # redraws itself in place).
    return status, re.sub(r"\x1b\[[0-9;?]*[A-Za-z]", "", text).replace("\r\n", "\n").replace(
        "\r", "\n")


def test_the_command_at_80_columns(one_level: Path, tmp_path: Path) -> None:
    out_json = tmp_path / "r.json"
    status, text = _in_terminal(["tradeoff", str(one_level), "--vertices", "512", "--runs", "1",
                                 "--threads", "1", "--require", "pixels=0",
                                 "--json", str(out_json), "--plot", str(tmp_path / "p.png")])
    assert status == 0, text
    lines = text.splitlines()
    assert max(len(line) for line in lines) <= 80
    assert "…" not in text  # nothing cut to an ellipsis
    for header in ("combination", "vertices/s", "pixels", "levels", "px max", "depth"):
        assert header in text
    assert "reference spec" in text and "compiled exact" in text  # labels kept on one line
    assert "is the fastest row meeting pixels=0" in text
    assert "what the extreme inputs' vertices do to a picture:" in text
    doc = json.loads(out_json.read_text())
    assert doc["choice"]["chosen"] and doc["picture"]["size"] == [SIZE, SIZE]
    spec = next(r for r in doc["rows"] if r["label"] == "reference spec")
    assert (spec["scene"]["pixels"], spec["scene"]["levels"]) == (1, 1)


def test_no_row_meeting_the_requirements_is_one_line_and_status_1(
        one_level: Path, capsys: pytest.CaptureFixture[str]) -> None:
    status = main(["tradeoff", str(one_level), "-q", "--vertices", "64", "--runs", "1",
                   "--threads", "1", "--machine", "spec", "--require", "pixels=0",
                   "--require", "machine-pixels=0"])
    err = capsys.readouterr().err.strip()
    assert status == 1 and len(err.splitlines()) == 1
    assert err.startswith("vpasm: no row meets pixels=0, machine-pixels=0")


@pytest.mark.parametrize("argv, message", [
    (["--require", "pixels<=x"], "not a number"),
    (["--plot-metric", "ulps"], "--plot-metric 'ulps'"),
    (["--machine", "xbox"], "--machine 'xbox'"),
])
def test_bad_scene_requests_fail_before_measuring(
        one_level: Path, capsys: pytest.CaptureFixture[str], argv: list[str],
        message: str) -> None:
    assert main(["tradeoff", str(one_level), "-q", *argv]) != 0
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and message in err and "Traceback" not in err


def test_require_on_a_program_says_it_needs_a_scene(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    prog = tmp_path / "p.vp"
    prog.write_text(ONE_LEVEL_VP)
    assert main(["tradeoff", str(prog), "-q", "--require", "pixels=0"]) != 0
    assert "is a program, not a scene" in capsys.readouterr().err


def test_without_gl_the_vertex_metrics_stand_and_pixels_are_refused(
        one_level: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    from vpasm.sim.backends import gl

    monkeypatch.setattr(gl, "gl_available", lambda: (False, "no EGL display"))
    report = _measure(one_level, machine_policy=None)
    assert report.picture is not None and report.picture.unavailable == "no EGL display"
    spec = _row(report, "reference spec").scene
    assert spec is not None and spec.pixels is None and spec.levels is None
    assert spec.colour_levels == 1 and spec.subpixel == 0.0  # no GL needed for these
    with pytest.raises(tr.InputError, match="no picture could be drawn here"):
        tr.choose(report, "pixels=0")
    assert tr.choose(report, "subpixel<=1/16").chosen is not None
    assert tr.default_metric(report) == "subpixel"
    assert "no picture (no EGL display)" in tr.scene_title(report)
