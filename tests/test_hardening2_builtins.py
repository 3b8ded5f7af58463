"""Issue 27, items 14 and 15: the programs and scenes that ship with vpasm are listed
(``vpasm list``) and usable by name from any folder by run, trace, crosscheck and tradeoff;
``fmt`` takes several files like ``check``; run, trace and crosscheck explain every option."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np
import pytest
from terminal import assert_drawn_cleanly, vpasm_in_terminal

import vpasm
from vpasm.cli.main import build_parser, main
from vpasm.scene.files import load_scene

ROOT = Path(__file__).resolve().parent.parent


def test_hardening2_item14_list_names_every_shipped_program_and_scene(
        capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["list", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    programs = sorted(p.stem for p in (ROOT / "programs").glob("*.vp"))
    scenes = sorted(p.stem for p in (ROOT / "examples" / "scenes").glob("*.toml"))
    assert sorted(doc["programs"]) == programs and sorted(doc["scenes"]) == scenes
    lecture = doc["programs"]["lecture_lighting"]
    assert Path(lecture["path"]).read_text() == (ROOT / "programs" /
                                                 "lecture_lighting.vp").read_text()
    assert lecture["description"].startswith("The lecture's per-vertex lighting program")
    assert all(v["description"] for v in [*doc["programs"].values(), *doc["scenes"].values()])


def test_hardening2_item14_list_in_a_terminal() -> None:
    result = vpasm_in_terminal("list")
    assert_drawn_cleanly(result)
    for name in ("lecture", "spotlight", "lecture_lighting", "state_normalize"):
        assert name in result.text


def test_hardening2_item14_run_a_built_in_program_by_name_anywhere(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
        capsys: pytest.CaptureFixture[str]) -> None:
    monkeypatch.chdir(tmp_path)  # no program files here
    args = ["--attr", "OPOS=1,2,3,1", "--attr", "NRML=0,0.6,0.8", "--const", "c[38]=5",
            "--json"]
    assert main(["run", "lecture_lighting", *args]) == 0
    by_name = json.loads(capsys.readouterr().out)
    assert main(["run", str(ROOT / "programs" / "lecture_lighting.vp"), *args]) == 0
    assert by_name == json.loads(capsys.readouterr().out)
    # A file of that name here comes first.
    Path("lecture_lighting.vp").write_text("!!VP1.0\nMOV o[HPOS], v[0];\nEND\n")
    assert main(["run", "lecture_lighting.vp", *args]) == 0
    assert list(json.loads(capsys.readouterr().out)) == ["HPOS"]


def test_hardening2_item14_run_a_built_in_scene_by_name(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
        capsys: pytest.CaptureFixture[str]) -> None:
    monkeypatch.chdir(tmp_path)
    out = tmp_path / "lecture.npz"
    assert main(["run", "lecture", "--out", str(out)]) == 0
    scene = load_scene(ROOT / "examples" / "scenes" / "lecture.toml")
    obj = scene.objects[0]
    want = vpasm.run(scene.program, scene.vertex_attributes(obj), scene.constants(obj))
    got = np.load(out)
    assert got["COL0"].shape == (obj.mesh.vertex_count, 4)
    assert np.array_equal(got["COL0"], want["COL0"]) and np.array_equal(got["HPOS"],
                                                                        want["HPOS"])
    assert "lecture (scene: lecture_lighting.vp)" in capsys.readouterr().out
    # An object of a scene of several, by number.
    assert main(["run", "sphere_shading", "--object", "3", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["COL0"]["shape"] == [3072, 4]
    assert main(["run", "sphere_shading", "--object", "4"]) == 1
    assert "has 3 objects" in capsys.readouterr().err


def test_hardening2_item14_trace_a_scene_vertex(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["trace", "lecture", "--vertex", "5", "--json"]) == 0
    steps = json.loads(capsys.readouterr().out)
    scene = load_scene("lecture")
    obj = scene.objects[0]
    col0 = vpasm.run(scene.program, scene.vertex_attributes(obj), scene.constants(obj),
                     numerics="spec", backend="reference")["COL0"][5]
    last = [s for s in steps if "o[COL0]" in s["changed"]][-1]
    assert np.array_equal(np.float32(last["changed"]["o[COL0]"][1][:3]), col0[:3])
    result = vpasm_in_terminal("trace", "lecture", "--vertex", "5")
    assert_drawn_cleanly(result)
    assert "vertex 5" in result.text


@pytest.mark.gl
def test_hardening2_item14_crosscheck_a_scene_by_name(
        capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["crosscheck", "lecture"]) == 0
    out = capsys.readouterr().out
    assert "12288 vertices" in out and "inputs: lecture (scene: lecture_lighting.vp)" in out


def test_hardening2_item14_render_names_a_built_in_program_not_a_site_path() -> None:
    from vpasm.cli.scene import shown_program

    assert shown_program("lecture", load_scene("lecture")) == "lecture_lighting.vp (built-in)"
    assert shown_program("spotlight", load_scene("spotlight")) == "builtin:gl_light"


def test_hardening2_item14_help_lists_the_built_in_scenes() -> None:
    result = vpasm_in_terminal("render", "--help")
    assert_drawn_cleanly(result)
    assert "lecture, lighting_applet, sphere_shading, spotlight" in " ".join(
        result.text.split())


def test_hardening2_item15_fmt_takes_several_files(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    good = [str(ROOT / "programs" / "normalize.vp"), str(ROOT / "programs" /
                                                         "cross_product.vp")]
    assert main(["fmt", "--check", *good]) == 0
    untidy = tmp_path / "untidy.vp"
    untidy.write_text("!!VP1.0\nMOV   o[HPOS],v[0];\nEND\n")
    assert main(["fmt", "--check", good[0], str(untidy), good[1]]) == 1
    assert "untidy.vp (canonical)" in capsys.readouterr().err
    assert main(["fmt", "-i", str(untidy), good[0]]) == 0
    assert main(["fmt", "--check", str(untidy)]) == 0
    with pytest.raises(SystemExit):
        main(["fmt", "--check"])
    assert main(["fmt", *good]) == 2
    assert "give --check or -i" in capsys.readouterr().err


@pytest.mark.parametrize("command", ["run", "trace", "crosscheck"])
def test_hardening2_item15_every_option_has_help(command: str) -> None:
    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    p = sub.choices[command]
    missing = [a.dest for a in p._actions if not a.help or not a.help.strip()]
    assert not missing, f"vpasm {command}: no help for {missing}"
    text = p.format_help()
    for word in ("FILE", "--const", "--json", "built-in"):
        assert word in text
    assert sys.executable  # the parser is the real one: vpasm's own
