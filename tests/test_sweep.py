"""Tests of lighting-validation sweeps (vpasm/verify/sweep.py, ``vpasm validate-lighting FOLDER``
and ``--grid``): a folder's scenes in name order with a broken one as a failed row, grid points
that are the base file with the values put in (read as a file would be), rows that are the same
on one process, two local processes and a 2-worker Dask LocalCluster, and bad input as one
line."""

from __future__ import annotations

import json
import re
import tomllib
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from vpasm.asm.errors import InputError
from vpasm.cli.main import main
from vpasm.scene.files import SCENES, load_scene, loads_scene
from vpasm.verify.lighting import validate_lighting
from vpasm.verify.sweep import SweepRow, folder_points, grid_points, parse_axis, sweep

ROOT = Path(__file__).resolve().parent.parent
FIXTURES = Path(__file__).resolve().parent / "fixtures"
LECTURE = SCENES / "lecture.toml"


def _copy(src: Path, dst: Path, depth: int | None = None) -> Path:
    """``src`` written at ``dst`` with its program path made absolute (and the mesh's depth
    changed, to keep a test small)."""
    text = src.read_text()

    def absolute(m: re.Match[str]) -> str:
        name = m.group(1)
        if name.startswith("builtin:"):
            return m.group(0)
        return f'program = "{(src.parent / name).resolve()}"'

    text = re.sub(r'^program = "([^"]+)"', absolute, text, flags=re.M)
    if depth is not None:
        text, count = re.subn(r"^depth = \d+", f"depth = {depth}", text, flags=re.M)
        assert count == 1
    dst.write_text(text)
    return dst


def _unlit(path: Path) -> Path:
    """A good scene whose layout describes no lighting (it reads, then cannot be validated)."""
    path.write_text(f'program = "{ROOT / "programs" / "transform_divide.vp"}"\n'
                    'layout = "none"\noutputs = ["HPOS"]\n'
                    '[[track]]\naddress = 20\nmatrix = "modelview_projection"\n')
    return path


def _json(argv: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, dict]:
    status = main([*argv, "--json"])
    captured = capsys.readouterr()
    assert "Traceback" not in captured.err
    return status, json.loads(captured.out)


# --------------------------------------------------------------------------------------------
# folders
# --------------------------------------------------------------------------------------------


@pytest.fixture
def folder(tmp_path: Path) -> Path:
    """Two good scenes, one beyond tolerance, one not TOML, one naming a missing program, one
    unlit; a subfolder and a non-TOML file that a sweep leaves alone."""
    d = tmp_path / "scenes"
    d.mkdir()
    _copy(LECTURE, d / "b_lecture.toml", depth=3)
    _copy(SCENES / "spotlight.toml", d / "e_spotlight.toml")
    _copy(FIXTURES / "broken_swapped_products.toml", d / "a_broken.toml")
    (d / "c_not_toml.toml").write_text("x = [\n")
    (d / "d_no_program.toml").write_text('program = "nowhere.vp"\nlayout = "lecture"\n')
    _unlit(d / "f_unlit.toml")
    (d / "sub.toml").mkdir()
    (d / "notes.txt").write_text("not a scene")
    return d


def test_folder_rows_in_name_order_broken_scenes_as_rows(folder: Path,
                                                         capsys: pytest.CaptureFixture[str]
                                                         ) -> None:
    status, doc = _json(["validate-lighting", str(folder)], capsys)
    assert status == 1
    rows = doc["rows"]
    assert [r["name"] for r in rows] == ["a_broken.toml", "b_lecture.toml", "c_not_toml.toml",
                                         "d_no_program.toml", "e_spotlight.toml",
                                         "f_unlit.toml"]
    assert [r["status"] for r in rows] == ["fail", "pass", "error", "error", "pass", "error"]
    assert (doc["scenes"], doc["passed"], doc["failed"], doc["errors"]) == (6, 2, 1, 3)
    assert "c_not_toml.toml: not valid TOML" in rows[2]["error"]
    assert "program: cannot read 'nowhere.vp'" in rows[3]["error"]
    assert "describes no lighting" in rows[5]["error"]
    for r in rows:
        assert (r["error"] is None) == (r["status"] != "error")
    # Each validated row is what validating its file on its own reports.
    for r in (rows[0], rows[1], rows[4]):
        alone = validate_lighting(load_scene(folder / r["name"]))
        assert r["vertices"] == alone.vertices and r["failing"] == alone.failing
        assert r["max_error"] == alone.max_error and r["mean_error"] == alone.mean_error
        assert r["worst"]["vertex"] == alone.worst.vertex
    assert rows[0]["failing"] > 0 and rows[0]["worst"]["error"] > rows[0]["worst"]["tolerance"]


def test_folder_table(folder: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["validate-lighting", str(folder)]) == 1
    out = capsys.readouterr().out
    lines = out.splitlines()
    for name, verdict in (("a_broken.toml", "FAIL"), ("b_lecture.toml", "PASS"),
                          ("c_not_toml.toml", "ERROR")):
        assert any(name in line and verdict in line for line in lines), name
    assert "#4: " in out and "nowhere.vp" in out  # the error row's message, under the table
    assert "2 passed, 1 beyond tolerance, 3 could not be validated, of 6" in out


def test_folder_of_good_scenes_passes(tmp_path: Path, capsys: pytest.CaptureFixture[str]
                                      ) -> None:
    _copy(LECTURE, tmp_path / "one.toml", depth=3)
    _copy(SCENES / "sphere_shading.toml", tmp_path / "two.toml")
    assert main(["validate-lighting", str(tmp_path)]) == 0
    assert "2 passed, 0 beyond tolerance, 0 could not be validated, of 2" in (
        capsys.readouterr().out)


# --------------------------------------------------------------------------------------------
# grids
# --------------------------------------------------------------------------------------------


def test_parse_axis() -> None:
    assert parse_axis("n_s=1,5,32").values == (1.0, 5.0, 32.0)
    assert parse_axis(" n_s = 1;2 ").values == (1.0, 2.0)
    a = parse_axis("light=1,1,1; 0,0,1")
    assert (a.name, a.values) == ("light", ((1.0, 1.0, 1.0), (0.0, 0.0, 1.0)))


def test_grid_points_are_the_file_with_the_values_put_in(tmp_path: Path) -> None:
    base = _copy(LECTURE, tmp_path / "lecture.toml", depth=3)
    points = grid_points(base, [parse_axis("n_s=1,32"), parse_axis("light=0,0,1;1,2,2")])
    assert [p.name for p in points] == ["n_s=1 light=0,0,1", "n_s=1 light=1,2,2",
                                        "n_s=32 light=0,0,1", "n_s=32 light=1,2,2"]
    text = base.read_text()
    for p in points:
        assert p.scene is not None and p.error is None
        n_s, light = dict(p.parameters)["n_s"], dict(p.parameters)["light"]
        assert p.scene.material.shininess == n_s
        assert p.scene.lights[0].position == (*light, 0.0)
        # The same scene written by hand into the file validates the same.
        edited = text.replace("n_s = 5.0", f"n_s = {n_s}").replace(
            "direction = [1.0, 1.0, 1.0]", f"direction = {list(light)}")
        assert edited.count(f"n_s = {n_s}") == 1
        by_hand = validate_lighting(loads_scene(edited, "hand.toml", tmp_path))
        row = sweep([p])[0]
        assert (row.max_error, row.mean_error, row.failing, row.vertices) == (
            by_hand.max_error, by_hand.mean_error, by_hand.failing, by_hand.vertices)
    # The points differ: the axes reach the program.
    assert len({sweep([p])[0].max_tolerance for p in points}) == 4


def test_grid_on_opengl_terms_and_a_point_light() -> None:
    """n_s is [material].shininess where the scene has no [lecture]; a light direction replaces
    a point light's position and keeps the rest of [light] (here its world space)."""
    (p,) = grid_points(SCENES / "spotlight.toml", [parse_axis("n_s=7"),
                                                     parse_axis("light=0,1,0")])
    assert p.scene is not None
    assert p.scene.material.shininess == 7.0
    light = p.scene.lights[0]
    assert light.infinite and light.spot_cutoff == 35.0
    world_up = p.scene.view[:3, :3] @ np.array([0.0, 1.0, 0.0])  # space = "world"
    assert np.allclose(light.position[:3], world_up)
    assert "lecture" not in tomllib.loads((SCENES / "spotlight.toml").read_text())


def test_grid_n_s_without_a_material_table(tmp_path: Path) -> None:
    """A scene with neither [lecture] nor [material] gets OpenGL's default material with the
    grid's shininess."""
    base = tmp_path / "plain.toml"
    base.write_text('program = "builtin:gl_light"\nlayout = "gl_light"\n'
                    '[mesh]\nkind = "tetra_sphere"\ndepth = 2\n')
    plain = load_scene(base)
    (p,) = grid_points(base, [parse_axis("n_s=64")])
    assert p.scene is not None and p.scene.material.shininess == 64.0
    assert p.scene.material.diffuse == plain.material.diffuse
    assert sweep([p])[0].status == "pass"


def test_grid_point_the_reader_refuses_is_an_error_row(tmp_path: Path,
                                                       capsys: pytest.CaptureFixture[str]
                                                       ) -> None:
    base = _copy(LECTURE, tmp_path / "lecture.toml", depth=3)
    status, doc = _json(["validate-lighting", str(base), "--grid", "n_s=200,5",
                         "--grid", "light=0,0,0;0,0,1"], capsys)
    assert status == 1
    assert [r["status"] for r in doc["rows"]] == ["error", "error", "error", "pass"]
    assert doc["rows"][0]["error"] == (f"{base}[n_s=200 light=0,0,0]: [lecture].n_s: "
                                       "expected a number 0 to 128, got 200")
    assert "[light].direction" in doc["rows"][2]["error"]
    assert doc["rows"][3]["parameters"] == {"n_s": 5.0, "light": [0.0, 0.0, 1.0]}
    assert doc["axes"] == {"n_s": [200.0, 5.0], "light": [[0.0, 0.0, 0.0], [0.0, 0.0, 1.0]]}


def test_grid_light_on_several_lights_is_refused(tmp_path: Path) -> None:
    # (No lit layout takes several lights yet; a scene that fills c[] itself may give them.)
    base = _unlit(tmp_path / "two.toml")
    base.write_text(base.read_text() + '[[lights]]\ndirection = [0.0, 0.0, 1.0]\n'
                    '[[lights]]\ndirection = [1.0, 0.0, 0.0]\n')
    load_scene(base)
    with pytest.raises(InputError, match=r"several \[\[lights\]\]"):
        grid_points(base, [parse_axis("light=1,1,1")])


# --------------------------------------------------------------------------------------------
# the same rows whatever runs them
# --------------------------------------------------------------------------------------------


def test_rows_do_not_depend_on_jobs_or_dask(tmp_path: Path,
                                            capsys: pytest.CaptureFixture[str]) -> None:
    base = _copy(LECTURE, tmp_path / "lecture.toml", depth=3)
    argv = ["validate-lighting", str(base), "--grid", "n_s=1,200,32",
            "--grid", "light=1,1,1;0,0,1;-1,0.5,2"]
    s1, one = _json(argv, capsys)
    s2, two = _json([*argv, "--jobs", "2"], capsys)
    s3, on_dask = _json([*argv, "--dask", "local", "--jobs", "2"], capsys)
    assert s1 == s2 == s3 == 1  # n_s=200 is out of range: three error rows
    assert len(one["rows"]) == 9
    assert [r["status"] for r in one["rows"]].count("error") == 3
    assert one["rows"][3]["status"] == "error" and one["rows"][8]["status"] == "pass"
    assert one == two == on_dask  # every number, in the same order


def test_api_rows_do_not_depend_on_jobs(folder: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import vpasm.verify.sweep as module

    pools: list[int] = []

    class Pool(ProcessPoolExecutor):  # the pool the sweep starts, counted
        def __init__(self, max_workers: int, **kwargs: Any) -> None:
            pools.append(max_workers)
            super().__init__(max_workers, **kwargs)

    monkeypatch.setattr(module, "ProcessPoolExecutor", Pool)
    points = folder_points(folder)
    serial = sweep(points)
    assert pools == []
    assert all(isinstance(r, SweepRow) for r in serial)
    assert [r.as_dict() for r in sweep(points, jobs=2)] == [r.as_dict() for r in serial]
    assert pools == [2]
    # More processes than scenes to validate (4 read; 2 could not be): one each.
    assert [r.as_dict() for r in sweep(points, jobs=16)] == [r.as_dict() for r in serial]
    assert pools == [2, 4]


# --------------------------------------------------------------------------------------------
# bad input: one line
# --------------------------------------------------------------------------------------------


BAD = [
    (["--grid", "n_s"], 2, "'n_s': write AXIS=VALUES"),
    (["--grid", "foo=1"], 2, "no grid axis 'foo'; axes: n_s, light"),
    (["--grid", "n_s="], 2, "'n_s=': no values"),
    (["--grid", "n_s=1,x"], 2, "'x' is not a number"),
    (["--grid", "n_s=inf"], 2, "'inf' is not a finite number"),
    (["--grid", "light=1,1,1;0,1"], 2, "a light direction is 3 numbers x,y,z"),
    (["--grid", "n_s=1", "--grid", "n_s=2"], 2, "axis 'n_s' is given twice"),
    (["--grid", "n_s=1", "--jobs", "0"], 2, "'0': the number of processes is a whole number"),
    (["--grid", "n_s=1", "--jobs", "1.5"], 2, "the number of processes is a whole number"),
    (["--jobs", "2"], 2, "--jobs and --dask share out a sweep"),
    (["--dask", "local"], 2, "--jobs and --dask share out a sweep"),
    (["--grid", "n_s=1", "--error-image", "e.png"], 2, "--error-image draws one scene"),
    (["--grid", "n_s=1", "--dask", "tcp://127.0.0.1:1", "--jobs", "2"], 2,
     "the cluster at tcp://127.0.0.1:1 has its own workers"),
    (["--grid", "n_s=1", "--dask", "nonsense"], 1, "'nonsense': not a scheduler address"),
    (["--grid", "n_s=1", "--backend", "gl", "--numerics", "exact"], 1,
     "the gl backend computes in float32"),
]


@pytest.mark.parametrize(("args", "status", "message"), BAD,
                         ids=[" ".join(a) for a, _, _ in BAD])
def test_bad_sweep_arguments_are_one_line(capsys: pytest.CaptureFixture[str],
                                          args: list[str], status: int, message: str) -> None:
    try:
        got = main(["validate-lighting", str(LECTURE), *args])
    except SystemExit as exc:  # argparse's own refusals
        got = exc.code
    captured = capsys.readouterr()
    assert got == status
    assert captured.out == ""
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("vpasm: error: "), captured.err
    assert message in lines[0]


def test_bad_folders_and_bases_are_one_line(tmp_path: Path,
                                            capsys: pytest.CaptureFixture[str]) -> None:
    empty = tmp_path / "empty"
    empty.mkdir()
    (empty / "readme.txt").write_text("no scenes here")
    cases = [
        (["validate-lighting", str(empty)], 1, "no scene files (*.toml) in this folder"),
        (["validate-lighting", str(empty), "--grid", "n_s=1"], 2,
         "--grid derives its scenes from one scene file"),
        (["validate-lighting", str(tmp_path / "missing.toml"), "--grid", "n_s=1"], 2,
         "missing.toml: cannot read"),
        (["validate-lighting", str(_unlit(tmp_path / "u.toml")), "--grid", "n_s=1"], 1,
         "describes no lighting"),  # read, then an error row; the line is its message
    ]
    bad_base = tmp_path / "bad.toml"
    bad_base.write_text('program = "nowhere.vp"\nlayout = "lecture"\n')
    cases.append((["validate-lighting", str(bad_base), "--grid", "n_s=1"], 1,
                  "program: cannot read 'nowhere.vp'"))
    for argv, status, message in cases:
        got = main(argv)
        captured = capsys.readouterr()
        assert got == status, argv
        assert "Traceback" not in captured.err
        assert message in captured.err + captured.out, argv


def test_unreachable_scheduler_is_one_error() -> None:
    (point,) = grid_points(LECTURE, [parse_axis("n_s=5")])
    with pytest.raises(InputError, match=r"tcp://127\.0\.0\.1:1: cannot reach the scheduler"):
        sweep([point], dask="tcp://127.0.0.1:1", timeout=1.0)
    with pytest.raises(InputError, match="jobs: 0"):
        sweep([point], jobs=0)


@pytest.mark.gl
def test_gl_rows_on_two_processes_match_one(capsys: pytest.CaptureFixture[str]) -> None:
    """The gl backend in worker processes (each its own GL context) gives this process's
    rows."""
    argv = ["validate-lighting", str(SCENES), "--backend", "gl"]
    s1, one = _json(argv, capsys)
    s2, two = _json([*argv, "--jobs", "2"], capsys)
    assert s1 == s2 == 0 and one["scenes"] == len(list(SCENES.glob("*.toml")))
    assert one == two
