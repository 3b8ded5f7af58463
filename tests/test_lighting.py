"""Tests of the lighting validation (vpasm/verify/lighting.py): the fixed-function equation against
hand-computed values, its tolerance (derived, not a blanket epsilon), the lecture program and
the built-in gl_light program passing, deliberately broken programs failing with their worst
vertex named, and ``vpasm validate-lighting``."""

from __future__ import annotations

import copy
import json
import math
import tomllib
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from vpasm.scene.files import SCENES, load_scene, scene_from_dict
from vpasm.scene.layouts import LectureLighting
from vpasm.scene.meshes import tetra_sphere
from vpasm.scene.terms import Camera, Light, LightModel, Material
from vpasm.verify.lighting import fixed_function, lecture_validation_summary, validate_lighting

FIXTURES = Path(__file__).resolve().parent / "fixtures"
BROKEN = sorted(FIXTURES.glob("broken_*.toml"))
RGB = (0.0, 0.0, 0.0, 1.0)


def one(light: Light, material: Material, model: LightModel | None = None,
        p: tuple[float, float, float] = (0.0, 0.0, 0.0),
        n: tuple[float, float, float] = (0.0, 0.0, 1.0), back: bool = False) -> np.ndarray:
    return fixed_function(np.array([p]), np.array([n]), [light], material,
                          model or LightModel(), back=back).color[0]


# --------------------------------------------------------------------------------------------
# the equation
# --------------------------------------------------------------------------------------------


def test_every_term_of_the_equation_by_hand() -> None:
    m = Material(ambient=(0.1, 0.2, 0.3, 1.0), diffuse=(0.4, 0.5, 0.6, 0.7),
                 specular=(0.5, 0.5, 0.5, 1.0), emission=(0.01, 0.02, 0.03, 1.0),
                 shininess=10.0)
    lm = LightModel(ambient=(0.2, 0.2, 0.2, 1.0))
    light = Light(position=(0.0, 0.0, 1.0, 0.0), ambient=(0.5, 0.5, 0.5, 1.0),
                  diffuse=(1.0, 1.0, 1.0, 1.0), specular=(1.0, 1.0, 1.0, 1.0))
    # Light, normal and (infinite) viewer all along +z: n.l = n.h = 1.
    want = (np.array(m.emission) + np.array(m.ambient) * 0.2 + np.array(m.ambient) * 0.5
            + np.array(m.diffuse) + np.array(m.specular))
    got = one(light, m, lm)
    np.testing.assert_allclose(got[:3], want[:3], rtol=1e-15)
    assert got[3] == 0.7  # alpha: the diffuse material's
    # Light at 60 degrees: n.l = cos 60, h halfway between l and +z: n.h = cos 30.
    tilted = Light(position=(math.sin(math.radians(60)), 0.0, 0.5, 0.0))
    got = one(tilted, m, lm)
    want = (np.array(m.emission) + np.array(m.ambient) * 0.2 + 0.5 * np.array(m.diffuse)
            + math.cos(math.radians(30)) ** 10 * np.array(m.specular))
    np.testing.assert_allclose(got[:3], want[:3], rtol=1e-12)
    # The side turned away from the light has ambient terms only, no highlight.
    got = one(tilted, m, lm, back=True)
    np.testing.assert_allclose(got[:3], (np.array(m.emission) + np.array(m.ambient) * 0.2)[:3])


def test_point_light_attenuation_spotlight_and_local_viewer() -> None:
    m = Material(ambient=(0.0,) * 3 + (1.0,), diffuse=(1.0, 1.0, 1.0, 1.0),
                 specular=(0.0, 0.0, 0.0, 1.0))
    lm = LightModel(ambient=RGB)
    point = Light(position=(0.0, 0.0, 2.0, 1.0), attenuation=(1.0, 0.5, 0.25))
    # d = 2: attenuation 1 / (1 + 0.5 * 2 + 0.25 * 4) = 1/3; n.VP = 1.
    assert one(point, m, lm)[0] == pytest.approx(1.0 / 3.0)
    # Homogeneous position (0, 0, 4, 2) is the same point.
    same = Light(position=(0.0, 0.0, 4.0, 2.0), attenuation=(1.0, 0.5, 0.25))
    assert one(same, m, lm)[0] == pytest.approx(1.0 / 3.0)
    # A spotlight pointing down -z from there: on its axis cos = 1; 30 degrees off with
    # cutoff 45 and exponent 2: cos^2 30; 50 degrees off: outside the cone.
    spot = Light(position=(0.0, 0.0, 2.0, 1.0), spot_direction=(0.0, 0.0, -1.0),
                 spot_cutoff=45.0, spot_exponent=2.0)
    assert one(spot, m, lm)[0] == pytest.approx(1.0)
    x30 = 2.0 * math.tan(math.radians(30))
    cos_inc = math.cos(math.radians(30))  # n.VP at that point (VP tilted 30 degrees)
    assert one(spot, m, lm, p=(x30, 0.0, 0.0))[0] == pytest.approx(cos_inc ** 3)
    x50 = 2.0 * math.tan(math.radians(50))
    assert one(spot, m, lm, p=(x50, 0.0, 0.0))[0] == 0.0
    # Local viewer: h depends on the eye position; specular only.
    shiny = Material(ambient=(0.0,) * 3 + (1.0,), diffuse=RGB, specular=(1.0, 1.0, 1.0, 1.0),
                     shininess=1.0)
    light = Light(position=(1.0, 0.0, 0.0, 0.0))
    p = (0.0, 0.0, -1.0)  # the eye is at +z from the vertex: v = (0, 0, 1)
    n = (1.0, 0.0, 1.0)
    local = one(light, shiny, LightModel(ambient=RGB, local_viewer=True), p=p, n=n)[0]
    infinite = one(light, shiny, LightModel(ambient=RGB), p=p, n=n)[0]
    assert local == pytest.approx(infinite) == pytest.approx(1.0)
    p2 = (1.0, 0.0, -1.0)  # seen from (0, 0, 0) along (-1, 0, 1)/sqrt 2
    v = np.array([-1.0, 0.0, 1.0]) / math.sqrt(2)
    h = (np.array([1.0, 0.0, 0.0]) + v) / np.linalg.norm(np.array([1.0, 0.0, 0.0]) + v)
    want = float(h @ (np.array(n) / math.sqrt(2)))
    assert one(light, shiny, LightModel(ambient=RGB, local_viewer=True), p=p2, n=n)[0] \
        == pytest.approx(want)


def test_agrees_with_the_main_jobs_equation() -> None:
    scene = LectureLighting(camera=Camera(eye=(1.0, 2.0, 3.0)))
    sphere = tetra_sphere(3)
    light, material, model = scene.scene_terms()
    got = fixed_function(sphere.positions, sphere.normals, [light], material,
                         dataclass_replace(model, normalize=False),
                         modelview=scene.camera.modelview()).color[:, :3]
    np.testing.assert_allclose(got, scene.expected_color(sphere.normals), rtol=1e-12,
                               atol=1e-12)


def dataclass_replace(obj: Any, **changes: Any) -> Any:
    import dataclasses

    return dataclasses.replace(obj, **changes)


def test_the_tolerance_follows_the_precision_clauses() -> None:
    """No blanket epsilon: where the highlight is off and no RSQ/LIT enters, the tolerance is a
    few float32 roundings; where LIT's power enters it grows by EXP/LOG's 2^-11 times
    (1 + s ln 2); a power with more than 8 fraction bits costs more."""
    sphere = tetra_sphere(3)
    light = Light(position=(0.0, 0.0, 1.0, 0.0))
    m = Material(ambient=(0.2,) * 3 + (1.0,), diffuse=(0.7,) * 3 + (1.0,),
                 specular=(0.5,) * 3 + (1.0,), shininess=5.0)
    r = fixed_function(sphere.positions, sphere.normals, [light], m, LightModel())
    dark = r.n_dot_vp[:, 0] < -0.1
    lit = r.n_dot_h[:, 0] > 0.99
    assert r.tolerance[dark, :3].max() < 1e-6
    spec = 0.5 * r.n_dot_h[lit, 0] ** 5
    np.testing.assert_array_less(r.tolerance[lit, 0], 1.1 * spec * 2 ** -11 *
                                 (1 + 5 * math.log(2)) + 1e-5)
    assert (r.tolerance[lit, 0] > spec * 2 ** -11 * (1 + 5 * math.log(2))).all()
    odd = fixed_function(sphere.positions, sphere.normals, [light],
                         dataclass_replace(m, shininess=5.0 + 1.0 / 1024), LightModel())
    mid = (r.n_dot_h[:, 0] > 0.3) & (r.n_dot_h[:, 0] < 0.9)
    assert (odd.tolerance[mid, 0] > r.tolerance[mid, 0]).all()


# --------------------------------------------------------------------------------------------
# programs against the equation
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize("numerics", ["spec", "fast", "exact"])
def test_the_lecture_program_passes(numerics: str) -> None:
    report = validate_lighting(load_scene(SCENES / "lecture.toml"), "simd", numerics)
    assert report.passed, report.summary()
    assert report.max_error < 1e-5 and report.vertices == 12288
    assert "PASS" in report.summary()


@pytest.mark.gl
def test_the_lecture_program_passes_on_gl() -> None:
    report = validate_lighting(load_scene(SCENES / "lecture.toml"), "gl", "spec")
    assert report.passed and report.max_error < 1e-5, report.summary()


@pytest.mark.parametrize("name", ["spotlight", "lighting_applet", "sphere_shading"])
def test_the_other_example_scenes_pass(name: str) -> None:
    report = validate_lighting(load_scene(SCENES / f"{name}.toml"))
    assert report.passed and report.max_error < 1e-5, report.summary()


def test_two_sided_lighting_validates_bfc0(tmp_path: Path) -> None:
    from vpasm.scene.layouts import GL_LIGHT_PROGRAM

    scene = load_scene(SCENES / "spotlight.toml")
    report = validate_lighting(scene)
    outs = [name for name, _ in report.errors]
    assert outs.count("BFC0") == len(scene.objects) == outs.count("COL0")
    # A program whose back colour forgets attenuation, spotlight and scene colour fails.
    broken = GL_LIGHT_PROGRAM.replace("MAD o[BFC0], R9, R4.w, c[16];", "MOV o[BFC0], R9;")
    assert broken != GL_LIGHT_PROGRAM
    (tmp_path / "broken.vp").write_text(broken)
    data = tomllib.loads((SCENES / "spotlight.toml").read_text())
    data["program"] = "broken.vp"
    bad = validate_lighting(scene_from_dict(data, "spotlight.toml", tmp_path))
    assert not bad.passed and bad.worst.output == "BFC0"


@pytest.mark.parametrize("path", BROKEN, ids=lambda p: p.stem)
def test_broken_programs_fail_naming_the_worst_vertex(path: Path) -> None:
    scene = load_scene(path)
    report = validate_lighting(scene)
    assert not report.passed
    w = report.worst
    assert w.error > 100 * w.tolerance and w.error > 0.05
    assert f"worst vertex {w.vertex} " in report.summary()
    assert "FAIL" in report.summary()
    # The vertex named is real: its inputs and colours are what the mesh and program give.
    obj = scene.objects[w.object_index]
    np.testing.assert_array_equal(obj.mesh.positions[w.vertex],
                                  np.array(w.position, np.float32))
    prog = scene.run(obj, outputs=["COL0"])["COL0"][w.vertex]
    np.testing.assert_allclose(prog, w.program)
    err = np.abs(np.clip(prog, 0, 1) - np.clip(w.expected, 0, 1)).max()
    assert err == pytest.approx(w.error)


def test_a_one_percent_error_in_a_product_is_caught() -> None:
    """Not a loose check: the diffuse product 1% off fails (the tolerance there is ~1e-6)."""
    data = tomllib.loads((SCENES / "sphere_shading.toml").read_text())
    ok = scene_from_dict(copy.deepcopy(data), "s.toml", SCENES)
    assert validate_lighting(ok).passed
    c35 = ok.constants(ok.objects[0])[35]
    data["material"]["diffuse"] = [0.5, 0.5, 0.5]
    data["constants"] = {"c[35]": [0.505, float(c35[1])]}
    off = validate_lighting(scene_from_dict(data, "s.toml", SCENES))
    assert not off.passed and 0.001 < off.max_error < 0.01


def test_lecture_validation_summary_for_the_main_job() -> None:
    text = lecture_validation_summary()
    assert "lecture_lighting.vp" in text and "PASS" in text and "max error" in text


# --------------------------------------------------------------------------------------------
# vpasm validate-lighting
# --------------------------------------------------------------------------------------------


def test_cli_exit_status_and_report(capsys: pytest.CaptureFixture[str]) -> None:
    from vpasm.cli.main import main

    assert main(["validate-lighting", str(SCENES / "lecture.toml")]) == 0
    assert "PASS" in capsys.readouterr().out
    assert main(["validate-lighting", str(BROKEN[0]), "--json"]) == 1
    doc = json.loads(capsys.readouterr().out)
    assert doc["passed"] is False and doc["worst"]["error"] > doc["worst"]["tolerance"]
    assert main(["validate-lighting", str(SCENES / "lecture.toml"), "--error-image",
                 "x.jpg"]) == 1
    assert "name it *.png" in capsys.readouterr().err


@pytest.mark.gl
def test_cli_error_image(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from PIL import Image

    from vpasm.cli.main import main

    out = tmp_path / "err.png"
    broken = FIXTURES / "broken_swapped_products.toml"
    assert main(["validate-lighting", str(broken), "--error-image", str(out)]) == 1
    assert "worst vertex" in capsys.readouterr().out
    with Image.open(out) as im:
        pixels = np.asarray(im.convert("RGB")).reshape(-1, 3).astype(int)
    red = (pixels[:, 0] > 200) & (pixels[:, 1] < 60)  # beyond tolerance: red or magenta
    blue = (pixels[:, 2] > 100) & (pixels[:, 0] < 60)  # within: blue
    assert red.mean() > 0.05 and blue.mean() > 0.05
    ok = tmp_path / "ok.png"
    assert main(["validate-lighting", str(SCENES / "lecture.toml"), "--error-image",
                 str(ok)]) == 0
    with Image.open(ok) as im:
        pixels = np.asarray(im.convert("RGB")).reshape(-1, 3).astype(int)
    assert not ((pixels[:, 0] > 200) & (pixels[:, 1] < 60)).any()
