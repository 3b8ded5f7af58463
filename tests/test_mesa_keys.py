"""Every key a lit layout accepts is audited against OpenGL itself (issue 25): set to another
value, it either changes what the program computes exactly where it changes what Mesa's
fixed-function lighting computes (and the program still matches Mesa), or leaves both alone
(OpenGL ignores it there too), or the scene is refused with the key named. One case per key
and layout; a key added to [light], [material], [light_model] or [lecture] without one here
fails `test_every_lighting_key_has_a_case`."""

from __future__ import annotations

import copy
import os
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from vpasm.scene.files import LECTURE, LIGHT, LIGHT_MODEL, MATERIAL, SceneError, scene_from_dict
from vpasm.verify.lighting import mesa_colors, validate_lighting

ROOT = Path(__file__).resolve().parent.parent
LECTURE_VP = str(ROOT / "programs" / "lecture_lighting.vp")
CAMERA = {"eye": [1.0, 2.0, 3.0]}  # a view that rotates: [light].space = "world" shows
SPHERE = {"kind": "uv_sphere", "stacks": 8, "slices": 16}

# OpenGL's terms: a spotlight with attenuation for gl_light (on a sphere scaled unevenly, so
# that GL_NORMALIZE matters), an infinite grey light for the lecture's layout.
GL_TERMS: dict[str, Any] = {
    "program": "builtin:gl_light", "layout": "gl_light", "camera": CAMERA, "mesh": SPHERE,
    "light": {"position": [0.8, 1.5, 2.0, 1.0], "attenuation": [1.0, 0.2, 0.05],
              "spot_direction": [-0.3, -0.6, -1.0], "spot_cutoff": 50.0,
              "spot_exponent": 2.0, "specular": [0.9, 0.8, 0.7]},
    "material": {"specular": [0.5, 0.5, 0.5], "shininess": 10.0},
    "objects": [{"scale": [1.5, 1.0, 0.7]}],
}
LECTURE_TERMS_GL: dict[str, Any] = {
    "program": "builtin:gl_light", "layout": "gl_light", "camera": CAMERA, "mesh": SPHERE,
    "light": {"position": [0.8, 1.5, 2.0, 1.0]}, "lecture": {},
}
LECTURE_GL: dict[str, Any] = {
    "program": LECTURE_VP, "layout": "lecture", "camera": CAMERA, "mesh": SPHERE,
    "light": {"position": [1.0, 1.0, 1.0, 0.0]},
    "material": {"specular": [0.5, 0.5, 0.5], "shininess": 10.0},
}
LECTURE_LECTURE: dict[str, Any] = {
    "program": LECTURE_VP, "layout": "lecture", "camera": CAMERA, "mesh": SPHERE,
    "light": {"position": [1.0, 1.0, 1.0, 0.0]}, "lecture": {},
}

CHANGES, IGNORED, REFUSED = "changes", "ignored", "refused"

# (table, key) -> value and, per layout, what OpenGL's answer and the program do with it.
CASES: dict[tuple[str, str], tuple[Any, dict[str, str]]] = {
    ("light", "position"): ([0.4, 1.0, 2.5, 1.0], {"gl_light": CHANGES, "lecture": REFUSED}),
    ("light", "direction"): ([0.3, 1.0, 1.0], {"gl_light": CHANGES, "lecture": CHANGES}),
    ("light", "space"): ("world", {"gl_light": CHANGES, "lecture": CHANGES}),
    ("light", "ambient"): ([0.2, 0.2, 0.2], {"gl_light": CHANGES, "lecture": CHANGES}),
    ("light", "diffuse"): ([0.6, 0.6, 0.6], {"gl_light": CHANGES, "lecture": CHANGES}),
    ("light", "specular"): ([0.4, 0.3, 0.2], {"gl_light": CHANGES, "lecture": CHANGES}),
    # Attenuation and the spotlight's shape: OpenGL ignores them without a point light or a
    # spotlight, and so do both layouts.
    ("light", "attenuation"): ([1.0, 0.6, 0.3], {"gl_light": CHANGES, "lecture": IGNORED}),
    ("light", "spot_direction"): ([0.2, -0.5, -1.0], {"gl_light": CHANGES, "lecture": IGNORED}),
    ("light", "spot_cutoff"): (12.0, {"gl_light": CHANGES, "lecture": REFUSED}),
    ("light", "spot_exponent"): (12.0, {"gl_light": CHANGES, "lecture": IGNORED}),
    ("material", "ambient"): ([0.4, 0.4, 0.4], {"gl_light": CHANGES, "lecture": CHANGES}),
    ("material", "diffuse"): ([0.5, 0.5, 0.5], {"gl_light": CHANGES, "lecture": CHANGES}),
    ("material", "specular"): ([0.2, 0.3, 0.4], {"gl_light": CHANGES, "lecture": CHANGES}),
    ("material", "emission"): ([0.1, 0.1, 0.1], {"gl_light": CHANGES, "lecture": CHANGES}),
    ("material", "shininess"): (40.0, {"gl_light": CHANGES, "lecture": CHANGES}),
    ("light_model", "ambient"): ([0.4, 0.4, 0.4], {"gl_light": CHANGES, "lecture": CHANGES}),
    ("light_model", "local_viewer"): (True, {"gl_light": CHANGES, "lecture": REFUSED}),
    ("light_model", "two_sided"): (True, {"gl_light": CHANGES, "lecture": REFUSED}),
    # The lecture scene is not scaled: renormalizing its unit normals changes nothing.
    ("light_model", "normalize"): (False, {"gl_light": CHANGES, "lecture": IGNORED}),
    ("lecture", "k_a"): (0.3, {"gl_light": CHANGES, "lecture": CHANGES}),
    ("lecture", "k_d"): (0.4, {"gl_light": CHANGES, "lecture": CHANGES}),
    ("lecture", "k_s"): (0.2, {"gl_light": CHANGES, "lecture": CHANGES}),
    ("lecture", "I_a"): (0.8, {"gl_light": CHANGES, "lecture": CHANGES}),
    ("lecture", "I_l"): (1.0, {"gl_light": CHANGES, "lecture": CHANGES}),
    ("lecture", "n_s"): (20.0, {"gl_light": CHANGES, "lecture": CHANGES}),
    ("lecture", "ambient"): (False, {"gl_light": CHANGES, "lecture": CHANGES}),
    ("lecture", "diffuse"): (False, {"gl_light": CHANGES, "lecture": CHANGES}),
    ("lecture", "specular"): (False, {"gl_light": CHANGES, "lecture": CHANGES}),
    # 1/d^2 needs a point light, which the lecture's layout cannot have.
    ("lecture", "attenuation"): (True, {"gl_light": CHANGES, "lecture": REFUSED}),
}
# Lecture-layout values are grey where its program multiplies by a scalar.
GREY_ONLY = {("light", "specular"), ("material", "specular")}


@pytest.fixture(autouse=True)
def _require_mesa() -> None:
    from vpasm.verify.mesa import mesa_available

    ok, why = mesa_available()
    if not ok:
        if os.environ.get("CI") == "true":
            pytest.fail(f"CI=true but Mesa's fixed-function lighting cannot run: {why}")
        pytest.skip(why)


def test_every_lighting_key_has_a_case() -> None:
    declared = {(t, k) for t, spec in (("light", LIGHT), ("material", MATERIAL),
                                       ("light_model", LIGHT_MODEL), ("lecture", LECTURE))
                for k in spec.names}
    assert declared == set(CASES)


def _base(table: str, layout: str) -> dict[str, Any]:
    if table == "lecture":
        return copy.deepcopy(LECTURE_TERMS_GL if layout == "gl_light" else LECTURE_LECTURE)
    return copy.deepcopy(GL_TERMS if layout == "gl_light" else LECTURE_GL)


def _outputs(scene: Any) -> tuple[np.ndarray, np.ndarray]:
    """The program's o[COL0] and Mesa's front colours over every object, clamped."""
    program = np.concatenate([scene.run(o, outputs=["COL0"])["COL0"] for o in scene.objects])
    mesa = np.concatenate([c["front"] for c in mesa_colors(scene)])
    return np.clip(program.astype(np.float64), 0, 1), np.clip(mesa, 0, 1)


@pytest.mark.parametrize("layout", ["gl_light", "lecture"])
@pytest.mark.parametrize(("table", "key"), sorted(CASES), ids=lambda x: str(x))
def test_a_key_changes_what_gl_and_the_program_compute_or_is_refused(
        table: str, key: str, layout: str) -> None:
    value, expect = CASES[(table, key)]
    outcome = expect[layout]
    data = _base(table, layout)
    if layout == "lecture" and (table, key) in GREY_ONLY:
        value = [0.3, 0.3, 0.3]
    if (table, key) == ("light", "position"):
        data["light"].pop("direction", None)
    if (table, key) == ("light", "direction"):
        data["light"].pop("position")
    data.setdefault(table, {})[key] = value
    base = scene_from_dict(_base(table, layout), "base.toml", ROOT)
    if outcome == REFUSED:
        with pytest.raises(SceneError) as info:
            scene_from_dict(data, "k.toml", ROOT)
        assert str(info.value).startswith(f"k.toml: [{table}].{key}: "), str(info.value)
        return
    scene = scene_from_dict(data, "k.toml", ROOT)
    report = validate_lighting(scene, against="mesa")
    assert report.passed and report.max_error < 1e-4, report.summary()
    if key == "two_sided":
        assert "BFC0" in scene.outputs and {o for o, _ in report.errors} == {"COL0", "BFC0"}
        return
    program_before, mesa_before = _outputs(base)
    program_after, mesa_after = _outputs(scene)
    moved_program = float(np.abs(program_after - program_before).max())
    moved_mesa = float(np.abs(mesa_after - mesa_before).max())
    if outcome == CHANGES:
        assert moved_mesa > 1e-3 and moved_program > 1e-3, (moved_mesa, moved_program)
    else:
        assert moved_mesa < 1e-6 and moved_program < 1e-6, (moved_mesa, moved_program)


def test_the_lecture_layout_refuses_normalize_true_under_a_scale() -> None:
    """Its programs light the transformed normal as it is: asked to renormalize a scaled
    object's normals, the scene is refused; normalize = false there is what it computes, and
    matches Mesa."""
    data = copy.deepcopy(LECTURE_GL)
    data["objects"] = [{"scale": [1.5, 1.0, 0.7]}]
    data["light_model"] = {"normalize": True}
    with pytest.raises(SceneError, match=r"^k\.toml: \[light_model\]\.normalize: layout "
                       r"'lecture' lights the transformed normal as it is"):
        scene_from_dict(data, "k.toml", ROOT)
    data["light_model"] = {"normalize": False}
    report = validate_lighting(scene_from_dict(data, "k.toml", ROOT), against="mesa")
    assert report.passed and report.max_error < 1e-4, report.summary()


def test_the_lecture_layout_refuses_a_diffuse_alpha_it_never_writes() -> None:
    data = copy.deepcopy(LECTURE_GL)
    data["material"]["diffuse"] = [0.8, 0.8, 0.8, 0.5]
    with pytest.raises(SceneError, match=r"\[material\]\.diffuse: layout 'lecture' leaves "
                       r"o\[COL0\]\.w at 1"):
        scene_from_dict(data, "k.toml", ROOT)
    gl = copy.deepcopy(GL_TERMS)
    gl["material"]["diffuse"] = [0.8, 0.8, 0.8, 0.5]
    scene = scene_from_dict(gl, "k.toml", ROOT)
    program, mesa = _outputs(scene)
    np.testing.assert_allclose(program[:, 3], 0.5)
    np.testing.assert_allclose(mesa[:, 3], 0.5)
