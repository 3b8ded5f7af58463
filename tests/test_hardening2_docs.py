"""Issue 27, items 17 and 18: what the README's examples show and what the outputs say: the
trace example traces a real vertex and says which, a program without o[COL0] is named as such,
crosscheck explains "unbounded", the --compare panels and the exercises picture are labelled."""

from __future__ import annotations

import json
import re
import shlex
from pathlib import Path

import numpy as np
import pytest
from terminal import assert_drawn_cleanly, vpasm_in_terminal

from vpasm.cli.main import main
from vpasm.scene.files import loads_scene

ROOT = Path(__file__).resolve().parent.parent
README = (ROOT / "README.md").read_text()


def _readme_command(name: str) -> list[str]:
    """The README's ``$V NAME ...`` line as arguments: optional parts ([...]) and the comment
    dropped, continuation lines joined."""
    m = re.search(rf"^\$V {name} (.*?)(?:#|$)", README, re.M)
    assert m is not None, f"no $V {name} line in the README"
    # An optional part is [--flag] or [--flag 'value'] (the value may hold brackets).
    line = re.sub(r"\[--[^\]' ]+(?:\s+'[^']*')?\]", "", m.group(1)).replace("\\", " ")
    return [name, *shlex.split(line)]


def test_hardening2_item17_readme_trace_example_traces_a_lit_vertex(
        capsys: pytest.CaptureFixture[str]) -> None:
    argv = _readme_command("trace")
    assert main([*argv, "--json"]) == 0
    steps = json.loads(capsys.readouterr().out)
    # Not the all-zero trace of a program whose matrices were never set: the position and
    # the colour it ends with are real.
    hpos = [s for s in steps if any(k == "o[HPOS]" for k in s["changed"])]
    col0 = [s for s in steps if any(k == "o[COL0]" for k in s["changed"])]
    assert hpos and col0
    assert any(x != 0 for x in hpos[-1]["changed"]["o[HPOS]"][1])
    assert min(col0[-1]["changed"]["o[COL0]"][1][:3]) > 0
    result = vpasm_in_terminal(*argv)
    assert_drawn_cleanly(result)
    assert "vertex 5" in result.text  # the trace says which vertex it traced


def test_hardening2_item17_trace_of_single_values_says_so(
        capsys: pytest.CaptureFixture[str]) -> None:
    result = vpasm_in_terminal("trace", "lecture_lighting", "--attr", "OPOS=1,2,3,1")
    assert_drawn_cleanly(result)
    assert "the one vertex --attr gives" in " ".join(result.text.split())


def _readme_none_scene(tmp_path: Path) -> object:
    block = re.findall(r"```toml\n(.*?)```", README, re.S)
    text = next(b for b in block if 'layout = "none"' in b)
    (tmp_path / "bunny.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nf 1 2 3\nf 2 4 3\n")
    text = text.replace('path = "bunny.obj"', f'path = "{tmp_path / "bunny.obj"}"')
    return loads_scene(text, "readme-none.toml", ROOT / "examples" / "scenes")


def test_hardening2_item17_a_program_without_col0_is_named(tmp_path: Path) -> None:
    from vpasm.cli.scene import _colourless

    note = _colourless(_readme_none_scene(tmp_path))
    assert note is not None and "writes no o[COL0]" in note and "(0.5, 0.5, 0.55)" in note
    from vpasm.scene.files import load_scene

    assert _colourless(load_scene("lecture")) is None


@pytest.mark.gl
def test_hardening2_item17_readme_none_example_renders_visibly(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from PIL import Image

    scene_file = tmp_path / "none.toml"
    block = next(b for b in re.findall(r"```toml\n(.*?)```", README, re.S)
                 if 'layout = "none"' in b)
    (tmp_path / "bunny.obj").write_text("v -1 -1 0\nv 1 -1 0\nv 0 1 0\nf 1 2 3\n")
    scene_file.write_text(block.replace("../../programs/", f"{ROOT}/programs/"))
    out = tmp_path / "none.png"
    assert main(["render", str(scene_file), "-o", str(out), "--size", "64x64"]) == 0
    assert "writes no o[COL0]" in capsys.readouterr().out
    img = np.asarray(Image.open(out))[..., :3]
    colours = {tuple(int(c) for c in px) for px in img.reshape(-1, 3)}
    assert (0, 0, 0) in colours and len(colours) > 1  # the black shape on a grey ground


@pytest.mark.gl
def test_hardening2_item18_crosscheck_says_what_unbounded_means(
        capsys: pytest.CaptureFixture[str]) -> None:
    argv = ["crosscheck", "lecture_lighting", "--extremes", "--vertices", "200"]
    assert main([*argv, "--json"]) in (0, 1)
    doc = json.loads(capsys.readouterr().out)
    unbounded = max(o["unbounded"] for s in doc["sides"] for o in s["outputs"])
    assert unbounded > 0  # extremes make some
    main(argv)
    out = " ".join(capsys.readouterr().out.split())
    assert f"unbounded (up to {unbounded} of 200 vertices): vertices where the spec allows " \
           "any difference, so they are not judged" in out
    assert "tolerance at every vertex judged" in out


@pytest.mark.gl
def test_hardening2_item18_compare_panels_are_labelled(tmp_path: Path) -> None:
    from PIL import Image

    out = tmp_path / "cmp.png"
    assert main(["render", "lecture", "-o", str(out), "--compare", "--size", "160x160"]) == 0
    img = np.asarray(Image.open(out))[..., :3].astype(int)
    assert img.shape == (160, 480, 3)
    for panel in range(3):
        # The label's white text in each panel's top-left corner, where the scene has only
        # its dark background (or the difference panel its black).
        corner = img[2:24, panel * 160 + 4: panel * 160 + 100]
        assert (corner.min(axis=2) > 200).sum() > 20, panel


def test_hardening2_item18_exercises_picture_has_a_legend(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import runpy

    from PIL import Image

    monkeypatch.setattr("sys.argv", ["exercises.py", str(tmp_path)])
    module = runpy.run_path(str(ROOT / "examples" / "exercises.py"), run_name="not_main")
    module["main"](["exercises.py", str(tmp_path)])
    img = np.asarray(Image.open(tmp_path / "exercises.png"))[..., :3]
    for panel in range(2):
        # Each panel's legend: a swatch of each of the three colours, top to bottom.
        swatches = [img[8 + 16 * k + 7, panel * 320 + 15].tolist() for k in range(3)]
        assert swatches == [[220, 0, 0], [0, 0, 230], [0, 170, 0]], (panel, swatches)
        caption = img[300:318, panel * 320 + 8: panel * 320 + 150]
        assert (caption.max(axis=2) < 60).sum() > 20  # the caption's dark text
