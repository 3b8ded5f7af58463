"""Issue 11, scene files: one picture-size limit for [render].size and ``--size``, TOML files with
a UTF-8 byte order mark, and a state program named as a scene's program."""

from __future__ import annotations

import argparse
import copy
from pathlib import Path
from typing import Any

import pytest

from vpasm.cli.scene import parse_size
from vpasm.scene.files import SCENES, SceneError, load_scene, loads_scene, scene_from_dict

ROOT = Path(__file__).resolve().parent.parent
BASE: dict[str, Any] = {
    "program": str(ROOT / "programs" / "lecture_lighting.vp"),
    "layout": "lecture",
    "mesh": {"kind": "tetra_sphere", "depth": 1},
    "light": {"direction": [1.0, 1.0, 1.0]},
    "lecture": {},
}


def with_size(size: list[int]) -> Any:
    return scene_from_dict({**copy.deepcopy(BASE), "render": {"size": size}}, "scene.toml", ROOT)


def test_render_size_and_cli_size_share_one_limit() -> None:
    """Issue 11: [render].size allowed 4096 while --size allowed 8192. Both take 8192 (what
    the renderer draws), neither 8193, and both messages say the same limit."""
    assert with_size([8192, 8192]).render.size == (8192, 8192)
    assert parse_size("8192x8192") == (8192, 8192)
    assert with_size([8192, 1]).resized(parse_size("4097x3")).render.size == (4097, 3)
    with pytest.raises(SceneError, match=r"\[render\]\.size: expected \[width, height\] in "
                       r"pixels, 1 to 8192, got \[8193\.0, 1\.0\]"):
        with_size([8193, 1])
    with pytest.raises(argparse.ArgumentTypeError, match=r"1 to 8192 pixels each"):
        parse_size("8193x1")


def test_render_size_cli_refuses_what_the_scene_refuses(capsys: pytest.CaptureFixture[str],
                                                        tmp_path: Path) -> None:
    from vpasm.cli.main import main

    with pytest.raises(SystemExit) as info:
        main(["render", str(SCENES / "lecture.toml"), "-o", str(tmp_path / "x.png"),
              "--size", "8193x8"])
    assert info.value.code == 2
    assert "1 to 8192 pixels each" in capsys.readouterr().err
    assert not (tmp_path / "x.png").exists()


def test_scene_file_with_a_utf8_bom_loads(tmp_path: Path) -> None:
    """Issue 11: a TOML file with a UTF-8 byte order mark failed with "Invalid statement"."""
    text = (SCENES / "lecture.toml").read_text(encoding="utf-8")
    (tmp_path / "programs").mkdir()
    (tmp_path / "programs" / "lecture_lighting.vp").write_bytes(
        (ROOT / "programs" / "lecture_lighting.vp").read_bytes())
    scenes = tmp_path / "examples" / "scenes"
    scenes.mkdir(parents=True)
    (scenes / "bom.toml").write_bytes(b"\xef\xbb\xbf" + text.encode("utf-8"))
    plain = load_scene(SCENES / "lecture.toml")
    bom = load_scene(scenes / "bom.toml")
    assert bom.name == plain.name and bom.render.size == plain.render.size
    assert bom.objects[0].mesh.vertex_count == plain.objects[0].mesh.vertex_count
    assert loads_scene("\ufeff" + text, "bom.toml", SCENES).layout.name == "lecture"
    # Only a leading mark: one anywhere else is still not TOML.
    with pytest.raises(SceneError, match=r"^bom\.toml: not valid TOML"):
        loads_scene(text + "\ufeff\n", "bom.toml", SCENES)


@pytest.mark.parametrize("program", ["programs/state_normalize.vp", "tests/valid/state_program.vp"])
def test_state_program_named_as_a_scenes_program(program: str) -> None:
    """Issue 11: a !!VSP1.0 program named in a scene said "never writes o[HPOS]"; a state
    program runs once on c[], it cannot be what a scene draws with."""
    with pytest.raises(SceneError) as info:
        scene_from_dict({**copy.deepcopy(BASE), "program": str(ROOT / program)}, "scene.toml",
                        ROOT)
    text = str(info.value)
    assert text.startswith("scene.toml: program: ")
    assert "vertex state program (!!VSP1.0)" in text
    assert "a state program cannot be a scene's program" in text
    assert "o[HPOS]" not in text and "\n" not in text
