"""Issue 27, item 2: a light straight behind the sphere (eye-space direction (0, 0, -1)) in the
lecture layout, through every door that reaches it: the layout, a scene file, the grid sweep,
the teaching page's scene and the command line. The lecture layout's meaning there: L + V is
zero, so the half vector is undefined; c[33] = (0, 0, 0), i.e. no highlight."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from terminal import assert_drawn_cleanly, vpasm_in_terminal

import vpasm
from vpasm.scene.files import load_scene
from vpasm.scene.layouts import LectureLighting, half_angle
from vpasm.scene.meshes import tetra_sphere
from vpasm.verify.lighting import validate_lighting

ROOT = Path(__file__).resolve().parent.parent
LECTURE = ROOT / "programs" / "lecture_lighting.vp"
SCENE = ROOT / "examples" / "scenes" / "lecture.toml"


def _behind_scene(tmp_path: Path, n_s: float = 5.0) -> Path:
    path = tmp_path / "behind.toml"
    path.write_text(f'name = "behind"\nprogram = "{LECTURE}"\nlayout = "lecture"\n'
                    '[mesh]\nkind = "tetra_sphere"\ndepth = 3\n'
                    f'[light]\ndirection = [0.0, 0.0, -2.0]\n[lecture]\nn_s = {n_s}\n')
    return path


def test_hardening2_item02_half_vector_of_a_light_behind_the_sphere_is_zero() -> None:
    assert np.array_equal(half_angle((0.0, 0.0, -1.0)), np.zeros(3))
    assert np.array_equal(half_angle((0.0, 0.0, -7.5)), np.zeros(3))
    # Off -V by any amount the half vector is a unit vector again, even where its raw sum is
    # too small to square in float64 (1e-170 squared underflows).
    for tiny in (1e-3, 1e-170, 1e-300):
        h = half_angle((tiny, 0.0, -1.0))
        assert np.isclose(np.linalg.norm(h), 1.0) and h[0] > 0.99, (tiny, h)


@pytest.mark.parametrize("n_s", [5.0, 0.0])
def test_hardening2_item02_light_behind_the_sphere_has_no_highlight(n_s: float) -> None:
    scene = LectureLighting(light_dir=(0.0, 0.0, -1.0), n_s=n_s)
    c = scene.constants()
    assert np.array_equal(c[33, :3], np.zeros(3))
    sphere = tetra_sphere(3)
    got = vpasm.run(LECTURE.read_text(), {"OPOS": sphere.positions, "NRML": sphere.normals},
                    c, numerics="exact")["COL0"][:, :3]
    # The equation written out here: ambient + diffuse max(n.l, 0) + specular, where the
    # specular term is max(n.0, 0)^n_s where n.l > 0: 0, or 1 when n_s = 0 (0^0 = 1).
    it = np.linalg.inv(scene.camera.modelview()).T[:3, :3]
    n = sphere.normals[:, :3] @ it.T
    nl = n @ np.array([0.0, 0.0, -1.0])
    spec = np.where(nl > 0, 1.0 if n_s == 0 else 0.0, 0.0)
    want = (scene.k_a * scene.I_a + scene.k_d * scene.I_l * np.maximum(nl, 0.0)
            + scene.k_s * scene.I_l * spec)
    assert np.allclose(got, want[:, None], rtol=1e-12, atol=1e-12)
    assert np.allclose(scene.expected_color(sphere.normals), want[:, None], atol=1e-12)


def test_hardening2_item02_scene_file_with_the_light_behind_validates(tmp_path: Path) -> None:
    for n_s in (5.0, 0.0):
        report = validate_lighting(load_scene(_behind_scene(tmp_path, n_s)), "simd", "spec")
        assert report.passed, report.summary()


def test_hardening2_item02_grid_sweep_reaches_the_light_behind() -> None:
    result = vpasm_in_terminal("validate-lighting", str(SCENE), "--grid",
                               "light=0,0,-1;1,1,1", "--json", columns=200)
    assert result.returncode == 0, result.text
    doc = json.loads(result.text)
    assert [r["status"] for r in doc["rows"]] == ["pass", "pass"]


def test_hardening2_item02_grid_sweep_light_zero_is_an_error_row() -> None:
    result = vpasm_in_terminal("validate-lighting", str(SCENE), "--grid",
                               "light=0,0,0;1,1,1")
    assert_drawn_cleanly(result, returncode=1)
    assert "ERROR" in result.text and "zero vector" in result.text


def test_hardening2_item02_teaching_page_scene_with_the_light_behind() -> None:
    from vpasm.serve import core

    ws = core.Workspace()
    try:
        req = core.SceneRequest.from_json({"source": LECTURE.read_text(),
                                           "light": [0, 0, -1]})
        scene = core.build_scene(ws, req)
    finally:
        ws.close()
    assert np.array_equal(scene.constants(scene.objects[0])[33, :3], np.zeros(3))


def test_hardening2_item02_validate_lighting_command_with_the_light_behind(
        tmp_path: Path) -> None:
    result = vpasm_in_terminal("validate-lighting", str(_behind_scene(tmp_path)))
    assert_drawn_cleanly(result, fits=False)  # the report is plain lines
    assert "PASS" in result.text
