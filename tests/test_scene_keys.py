"""Scene files read against declared keys (vpasm/scene/files.py's tables, vpasm/scene/tables.py):
the keys a message lists are the declared ones, an unknown key is named before anything that
follows from it, defaults are the dataclasses' (the lecture's I_l = 2.0 among them), and the
rules between tables run after every table has been read."""

from __future__ import annotations

import copy
import dataclasses
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from vpasm.asm.errors import InputError
from vpasm.scene.files import SCENE_KEYS, TABLES, SceneError, scene_from_dict
from vpasm.scene.layouts import LAYOUTS, LectureLighting
from vpasm.scene.terms import LectureTerms
from vpasm.verify.lighting import fixed_function

ROOT = Path(__file__).resolve().parent.parent
BASE: dict[str, Any] = {
    "program": str(ROOT / "programs" / "lecture_lighting.vp"),
    "layout": "lecture",
    "mesh": {"kind": "tetra_sphere", "depth": 1},
    "light": {"direction": [1.0, 1.0, 1.0]},
    "lecture": {},
}

# A table of each kind inside a scene that is otherwise right, and where messages place it.
PLACES: dict[str, tuple[str, Any]] = {
    "": ("", None),
    "mesh": ("[mesh].", "mesh"),
    "camera": ("[camera].", "camera"),
    "light": ("[light].", "light"),
    "material": ("[material].", "material"),
    "lecture": ("[lecture].", "lecture"),
    "light_model": ("[light_model].", "light_model"),
    "render": ("[render].", "render"),
    "objects": ("[[objects]][1].", "objects"),
    "track": ("[[track]][1].", "track"),
}


def error(data: dict[str, Any]) -> str:
    with pytest.raises(SceneError) as info:
        scene_from_dict(data, "scene.toml", ROOT)
    return str(info.value)


@pytest.mark.parametrize("table", sorted(TABLES), ids=lambda t: t or "top")
def test_an_unknown_key_lists_the_declared_keys(table: str) -> None:
    data = copy.deepcopy(BASE)
    prefix, where = PLACES[table]
    if where is None:
        data["bogus_key"] = 1
    elif where in ("objects", "track"):
        data[where] = [{"bogus_key": 1}]
    else:
        data[where] = {"bogus_key": 1}
    text = error(data)
    assert text.startswith(f"scene.toml: {prefix}bogus_key: unknown key")
    assert text.endswith("expected one of " + ", ".join(TABLES[table].names))
    assert SCENE_KEYS[table] == TABLES[table].names


def test_every_key_is_declared_once_with_what_it_is() -> None:
    for spec in TABLES.values():
        assert len(set(spec.names)) == len(spec.names)
        assert all(key.doc.strip() for key in spec.keys)


def test_a_misspelt_key_is_named_before_what_it_leaves_missing() -> None:
    """Unknown keys are refused when the table is opened: 'adress' is the mistake, not a
    missing 'address'."""
    text = error({**copy.deepcopy(BASE), "track": [{"adress": 40, "matrix": "modelview"}]})
    assert "[[track]][1].adress: unknown key (did you mean 'address'?)" in text
    text = error({**copy.deepcopy(BASE), "track": [{"address": 40}]})
    assert "[[track]][1].matrix: missing: the matrix tracked, one of modelview" in text


def test_lecture_defaults_are_the_applets() -> None:
    """The lecture's lighting applet starts at k_a 0.5, k_d 0.7, k_s 0.7, I_a 0.5, I_l 2.0,
    n_s 5 (its table); an empty [lecture] and LectureLighting() both take them."""
    applet = (0.5, 0.7, 0.7, 0.5, 2.0, 5.0)
    for terms in (LectureTerms(), LectureLighting()):
        assert (terms.k_a, terms.k_d, terms.k_s, terms.I_a, terms.I_l, terms.n_s) == applet
    s = scene_from_dict(copy.deepcopy(BASE), "scene.toml", ROOT)
    assert s.lights[0].diffuse[:3] == (2.0, 2.0, 2.0) and s.material.shininess == 5.0
    c = s.constants(s.objects[0])
    assert c[35, 0] == pytest.approx(0.7 * 2.0) and c[35, 1] == pytest.approx(0.5 * 0.5)
    assert c[36, :3].tolist() == pytest.approx([0.7 * 2.0] * 3)


def test_lecture_lightings_constants_are_the_lecture_layouts() -> None:
    """One definition of the lecture's c[]: LectureLighting's switches reach it."""
    dark = LectureLighting(specular=False, ambient=False)
    c = dark.constants()
    assert c[36, :3].tolist() == [0.0, 0.0, 0.0] and c[35, 1] == 0.0
    assert c[35, 0] == pytest.approx(0.7 * 2.0)
    normals = np.array([[0.0, 0.0, 1.0], [1.0, 1.0, 1.0], [-1.0, 0.0, 0.0]])
    light, material, model = dark.scene_terms()
    want = fixed_function(np.zeros((3, 3)), normals, [light], material,
                          dataclasses.replace(model, normalize=False),
                          modelview=dark.camera.modelview()).color[:, :3]
    np.testing.assert_allclose(dark.expected_color(normals), want, rtol=1e-12, atol=1e-12)
    assert LAYOUTS["lecture"].provides >= {32, 33, 35, 36, 38}
    with pytest.raises(InputError, match="attenuation"):
        LectureLighting(attenuation=True)


def test_a_constant_register_is_an_ascii_number() -> None:
    """str.isdigit() takes other scripts' digits: "c[٠]" (Arabic-Indic zero) is no register."""
    text = error({**copy.deepcopy(BASE), "constants": {"c[\u0660]": [1.0]}})
    assert "[constants].c[\u0660]: expected a register c[0] to c[95]" in text


def test_cross_table_rules_see_every_table_read() -> None:
    """[lecture] owns the light's colours: said on the light's key whichever table comes
    first in the file."""
    data = {**copy.deepcopy(BASE), "light": {"direction": [1.0, 1.0, 1.0], "specular": 1.0}}
    reordered = {k: data[k] for k in ("lecture", "light", "program", "layout", "mesh")}
    for d in (data, reordered):
        assert "[light].specular: set by [lecture]" in error(d)
