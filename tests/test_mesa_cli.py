"""``vpasm validate-lighting --against mesa|equation|both`` and ``vpasm render --compare
mesa`` from the command line (issue 25), and the one sentence a machine without a
compatibility-profile GL gets."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from vpasm.cli import main
from vpasm.scene.files import SCENES
from vpasm.scene.layouts import GL_LIGHT_PROGRAM

ROOT = Path(__file__).resolve().parent.parent
SPOTLIGHT = str(SCENES / "spotlight.toml")


@pytest.fixture(autouse=True)
def _require_mesa() -> None:
    from vpasm.verify.mesa import mesa_available

    ok, why = mesa_available()
    if not ok:
        if os.environ.get("CI") == "true":
            pytest.fail(f"CI=true but Mesa's fixed-function lighting cannot run: {why}")
        pytest.skip(why)


def run(argv: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    code = main(argv)
    out, err = capsys.readouterr()
    return code, out, err


@pytest.mark.parametrize("name", sorted(p.name for p in SCENES.glob("*.toml")))
def test_shipped_scenes_pass_against_mesa(name: str, capsys: pytest.CaptureFixture[str]
                                          ) -> None:
    code, out, _ = run(["validate-lighting", str(SCENES / name), "--against", "mesa"], capsys)
    assert code == 0, out
    assert "against OpenGL's fixed-function lighting on " in out
    assert out.rstrip().endswith("PASS: every vertex within its tolerance")


def test_the_default_witness_is_the_equation(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(["validate-lighting", SPOTLIGHT], capsys)
    assert code == 0 and "against the OpenGL lighting equation in float64" in out


def test_both_side_by_side_and_as_json(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(["validate-lighting", SPOTLIGHT, "--against", "both"], capsys)
    assert code == 0
    head = out.splitlines()[0]
    assert "equation (float64)" in head and "Mesa fixed function" in head
    assert out.count("lighting validation of builtin:gl_light") == 2
    code, out, _ = run(["validate-lighting", SPOTLIGHT, "--against", "both", "--json"], capsys)
    doc = json.loads(out)
    assert code == 0 and doc["passed"] is True
    assert doc["equation"]["against"] == "equation" and doc["mesa"]["against"] == "mesa"
    assert doc["mesa"]["vertices"] == doc["equation"]["vertices"] == 3554


def test_a_departure_is_named_and_exits_0(capsys: pytest.CaptureFixture[str]) -> None:
    scene = str(ROOT / "spec" / "mesa" / "shininess_zero.toml")
    code, out, _ = run(["validate-lighting", scene, "--against", "mesa", "--json"], capsys)
    doc = json.loads(out)
    assert code == 0 and doc["passed"] and doc["notes"]["shininess_zero"] > 0
    assert {n["kind"] for n in doc["noted_vertices"]} == {"shininess_zero"}


def test_a_broken_program_exits_1_with_vertices_named(tmp_path: Path,
                                                      capsys: pytest.CaptureFixture[str]
                                                      ) -> None:
    (tmp_path / "broken.vp").write_text(
        GL_LIGHT_PROGRAM.replace("SGE R5.x, R5.y, c[14].w;", "SLT R5.x, R5.y, c[14].w;"))
    text = (SCENES / "spotlight.toml").read_text().replace('program = "builtin:gl_light"',
                                                           'program = "broken.vp"')
    assert tomllib.loads(text)["program"] == "broken.vp"
    (tmp_path / "s.toml").write_text(text)
    code, out, _ = run(["validate-lighting", str(tmp_path / "s.toml"), "--against", "mesa"],
                       capsys)
    assert code == 1
    line = next(x for x in out.splitlines() if x.startswith("  failing vertices: "))
    assert "o[COL0]" in line and "more" in line
    assert "FAIL: " in out
    # --against both fails too, saying against which.
    code, out, _ = run(["validate-lighting", str(tmp_path / "s.toml"), "--against", "both"],
                       capsys)
    assert code == 1 and "FAIL: beyond tolerance against the equation and Mesa" in out


def test_an_error_image_against_mesa(tmp_path: Path, capsys: pytest.CaptureFixture[str]
                                    ) -> None:
    """A departure's vertices are drawn at their tolerance (yellow), not beyond it (red)."""
    out_png = tmp_path / "err.png"
    code, out, _ = run(["validate-lighting", str(ROOT / "spec" / "mesa" / "shininess_zero.toml"),
                        "--against", "mesa", "--error-image", str(out_png)], capsys)
    assert code == 0 and f"wrote {out_png}" in out
    image = np.asarray(Image.open(out_png).convert("RGB")).astype(int)
    red = (image[..., 0] > 200) & (image[..., 1] < 50) & (image[..., 2] < 50)
    yellow = (image[..., 0] > 200) & (image[..., 1] > 180) & (image[..., 2] < 50)
    assert yellow.any() and not red.any()


def test_a_sweep_is_judged_against_the_equation(capsys: pytest.CaptureFixture[str]) -> None:
    code, _, err = run(["validate-lighting", str(SCENES), "--against", "mesa"], capsys)
    assert code == 2
    assert err.strip() == ("vpasm: error: --against mesa judges one scene file; a sweep (a "
                           "folder or --grid) is judged against the equation")


def test_render_compare_mesa_writes_three_labelled_panels(tmp_path: Path,
                                                           capsys: pytest.CaptureFixture[str]
                                                           ) -> None:
    out_png = tmp_path / "cmp.png"
    code, out, _ = run(["render", SPOTLIGHT, "-o", str(out_png), "--compare", "mesa",
                        "--size", "160x120"], capsys)
    assert code == 0
    assert out.startswith(f"wrote {out_png}: program | GL fixed function (Mesa) | difference")
    assert "vs Mesa fixed function: max pixel difference" in out
    image = np.asarray(Image.open(out_png).convert("RGB"))
    assert image.shape == (120, 480, 3)
    program, fixed, diff = image[:, :160], image[:, 160:320], image[:, 320:]
    # The pictures agree below their labels; the difference panel is dark there.
    below = slice(30, 120)
    assert np.abs(program[below].astype(int) - fixed[below].astype(int)).max() <= 2
    assert diff[below].max() <= 2 * 16
    assert program[below].max() > 100  # something lit is drawn
    # Each panel carries a label: white text in its top-left corner.
    for panel in (program, fixed, diff):
        assert (panel[:26, :150] > 200).all(axis=2).any()


def test_render_compare_alone_still_compares_backends(tmp_path: Path,
                                                      capsys: pytest.CaptureFixture[str]
                                                      ) -> None:
    code, out, _ = run(["render", SPOTLIGHT, "-o", str(tmp_path / "b.png"), "--compare",
                        "--size", "64x48"], capsys)
    assert code == 0 and "simd | gl | difference x16" in out


def test_render_compare_mesa_of_an_unlit_layout(tmp_path: Path,
                                                capsys: pytest.CaptureFixture[str]) -> None:
    (tmp_path / "p.vp").write_text("!!VP1.0\nDP4 o[HPOS].x, c[0], v[OPOS];\n"
                                   "DP4 o[HPOS].y, c[1], v[OPOS];\nDP4 o[HPOS].z, c[2], v[OPOS];"
                                   "\nDP4 o[HPOS].w, c[3], v[OPOS];\nMOV o[COL0], v[OPOS];\n"
                                   "END\n")
    (tmp_path / "s.toml").write_text('program = "p.vp"\nlayout = "mvp"\n')
    code, _, err = run(["render", str(tmp_path / "s.toml"), "-o", str(tmp_path / "o.png"),
                        "--compare", "mesa"], capsys)
    assert code == 1 and "describes no lighting" in err and "Traceback" not in err


def _cli(env: dict[str, str], *args: str, prelude: str = "") -> subprocess.CompletedProcess[str]:
    code = (prelude + "import sys; from vpasm.cli import main; sys.exit(main(sys.argv[1:]))")
    return subprocess.run([sys.executable, "-c", code, *args], capture_output=True, text=True,
                          env={**os.environ, "PYTHONPATH": str(ROOT), **env}, timeout=300,
                          cwd=ROOT)


def test_no_headless_gl_is_one_sentence() -> None:
    """An EGL that finds no driver (here: glvnd pointed at no vendor file)."""
    done = _cli({"__EGL_VENDOR_LIBRARY_FILENAMES": "/nonexistent/vendor.json"},
                "validate-lighting", "lecture", "--against", "mesa")
    assert done.returncode == 1, done.stderr
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in done.stderr
    assert lines[0].startswith("vpasm: error: no headless OpenGL here for Mesa's fixed-function "
                               "lighting")


def test_no_pyopengl_is_one_sentence() -> None:
    done = _cli({}, "validate-lighting", "lecture", "--against", "mesa",
                prelude="import sys; sys.modules['OpenGL'] = None; ")
    assert done.returncode == 1
    assert done.stderr.strip() == (
        "vpasm: error: Mesa's fixed-function lighting needs PyOpenGL (pip install "
        "'vpasm[mesa]'), which cannot be imported here: import of OpenGL halted; None in "
        "sys.modules")
