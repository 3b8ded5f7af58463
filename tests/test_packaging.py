"""What ships with the package: the programs and example scenes (`vpasm._io.shipped`), found in
a source checkout and, copied by setup.py's build step, in an installed wheel (CI installs one
in a fresh venv and renders a built-in scene from it); scenes by their bare names."""

from __future__ import annotations

from pathlib import Path

import pytest

from vpasm import _io
from vpasm.scene.files import SCENES, SceneError, load_scene

ROOT = Path(__file__).resolve().parent.parent


def test_a_checkout_uses_its_own_files() -> None:
    assert _io.SOURCE_TREE == ROOT
    assert _io.shipped("programs") == ROOT / "programs"
    assert SCENES == ROOT / "examples" / "scenes"


def test_scenes_load_by_their_bare_names(tmp_path: Path,
                                         monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)  # no scene files here
    by_name = load_scene("lecture")
    by_file = load_scene("lecture.toml")
    by_path = load_scene(SCENES / "lecture.toml")
    assert by_name.program == by_file.program == by_path.program
    with pytest.raises(SceneError, match="no_such_scene: cannot read"):
        load_scene("no_such_scene")


def test_a_file_of_that_name_wins_over_the_built_in_scene(tmp_path: Path,
                                                          monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    Path("lecture.toml").write_text('program = "nothing.vp"\n')
    with pytest.raises(SceneError, match=r"nothing\.vp"):
        load_scene("lecture.toml")


def test_setup_ships_every_program_and_scene_the_package_names() -> None:
    import ast

    tree = ast.parse((ROOT / "setup.py").read_text())
    shipped = next(ast.literal_eval(n.value) for n in ast.walk(tree)
                   if isinstance(n, ast.Assign) and getattr(n.targets[0], "id", "") == "SHIPPED")
    assert shipped == {"programs": "*.vp", "examples/scenes": "*.toml"}
    for scene in SCENES.glob("*.toml"):
        text = scene.read_text()
        for line in text.splitlines():
            if line.startswith("program") and "../../programs/" in line:
                name = line.split("../../programs/")[1].split('"')[0]
                assert (ROOT / "programs" / name).is_file(), (scene.name, name)
