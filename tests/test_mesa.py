"""Mesa's fixed-function lighting as the second witness (vpasm/verify/mesa.py, issue 25): the
witness is independent of what it judges, agrees with the shipped scenes, catches broken
lighting programs at the vertices concerned, shows each known Mesa departure from the GL
specification with vpasm on the spec's side, and the fixed GL_NORMALIZE switch."""

from __future__ import annotations

import ast
import os
import tomllib
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import vpasm
from vpasm.scene.files import SCENES, load_scene, scene_from_dict
from vpasm.scene.layouts import GL_LIGHT_PROGRAM, LAYOUTS, LayoutContext
from vpasm.scene.terms import Light, LightModel, Material
from vpasm.sim.numerics import NAMES
from vpasm.verify.lighting import (
    DEPARTURES,
    fixed_function,
    validate_lighting,
    validate_lighting_both,
)

ROOT = Path(__file__).resolve().parent.parent
SPEC = ROOT / "spec" / "mesa"
SHIPPED = sorted(p.stem for p in SCENES.glob("*.toml"))


@pytest.fixture(autouse=True)
def _require_mesa() -> None:
    """Without a compatibility-profile GL these skip on a user's machine and fail in CI."""
    from vpasm.verify.mesa import mesa_available

    ok, why = mesa_available()
    if not ok:
        if os.environ.get("CI") == "true":
            pytest.fail(f"CI=true but Mesa's fixed-function lighting cannot run: {why}")
        pytest.skip(why)


def gl_light_colors(positions: Any, normals: Any, light: Light, material: Material,
                    model: LightModel | None = None, numerics: str = "spec") -> np.ndarray:
    """builtin:gl_light's o[COL0] at eye-space vertices (identity modelview)."""
    model = model or LightModel()
    ctx = LayoutContext(np.identity(4), np.identity(4), (light,), material, model)
    c = LAYOUTS["gl_light"].constants(ctx)
    pos = np.c_[np.asarray(positions, float), np.ones(len(positions))]
    out = vpasm.run(GL_LIGHT_PROGRAM, {"OPOS": pos, "NRML": np.asarray(normals, float)}, c,
                    ["COL0"], numerics)
    return np.asarray(out["COL0"], dtype=np.float64)


def mesa_colors(positions: Any, normals: Any, light: Light, material: Material,
                model: LightModel | None = None) -> np.ndarray:
    from vpasm.verify.mesa import gl_lighting

    return gl_lighting(np.asarray(positions, float), np.asarray(normals, float), [light],
                       material, model or LightModel(), np.identity(4))["front"]


# --------------------------------------------------------------------------------------------
# the witness
# --------------------------------------------------------------------------------------------


def test_the_witness_imports_nothing_it_judges() -> None:
    """mesa.py reads the scene's terms and errors only: not the numerics policies, not the
    simulator, not vpasm's lighting equation or its tolerance, not the layouts' program."""
    tree = ast.parse((ROOT / "vpasm" / "verify" / "mesa.py").read_text())
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom):
            names.add(("." * node.level) + (node.module or ""))
        elif isinstance(node, ast.Import):
            names.update(a.name for a in node.names)
    ours = {n for n in names if n.startswith(".") or n.startswith("vpasm")}
    assert ours == {"..asm.errors", "..scene.terms"}, ours
    # ... and what those import stays clear of the simulator too.
    for module in ("scene/terms.py", "scene/transforms.py", "asm/errors.py"):
        text = (ROOT / "vpasm" / module).read_text()
        assert "sim" not in {n.split(".")[1] for n in _relative(text) if n.count(".") > 1}


def _relative(text: str) -> set[str]:
    return {("." * n.level) + (n.module or "") for n in ast.walk(ast.parse(text))
            if isinstance(n, ast.ImportFrom) and n.level}


def test_a_hand_computed_vertex() -> None:
    """One point light, attenuation 1 / (1 + 0.5 d), shininess 4, at a vertex worked by hand:
    d = 2, n.VP = 0.8, h = unit(VP + (0, 0, 1)) = VP here, so n.h = 0.8."""
    light = Light(position=(0.0, 0.0, 1.0, 1.0), attenuation=(1.0, 0.5, 0.0))
    material = Material(specular=(0.5, 0.5, 0.5, 1.0), shininess=4.0)
    got = mesa_colors([[0.0, 0.0, -1.0]], [[0.6, 0.0, 0.8]], light, material)[0]
    by_hand = 0.2 * 0.2 + 0.5 * (0.8 * 0.8 + 0.5 * 0.8 ** 4)
    np.testing.assert_allclose(got, [by_hand, by_hand, by_hand, 1.0], atol=1e-6)


def test_back_colours_are_two_sided_lightings() -> None:
    """The back side is lit with the normal reversed: here the light is behind the surface."""
    from vpasm.verify.mesa import gl_lighting

    light = Light(position=(0.0, 0.0, -1.0, 0.0))
    out = gl_lighting(np.array([[0.0, 0.0, -2.0]]), np.array([[0.0, 0.0, 1.0]]), [light],
                      Material(), LightModel(two_sided=True), np.identity(4),
                      sides=("front", "back"))
    np.testing.assert_allclose(out["front"][0], [0.04, 0.04, 0.04, 1.0], atol=1e-6)
    np.testing.assert_allclose(out["back"][0], [0.84, 0.84, 0.84, 1.0], atol=1e-6)


@pytest.mark.gl
def test_the_gl_backend_keeps_its_context() -> None:
    """Mesa's context is current only while it lights: the GL backend's moderngl context is
    current again afterwards and gives the same bits."""
    scene = load_scene(SCENES / "lecture.toml")
    obj = scene.objects[0]
    before = scene.run(obj, backend="gl")["COL0"]
    assert validate_lighting(scene, against="mesa").passed
    after = scene.run(obj, backend="gl")["COL0"]
    np.testing.assert_array_equal(before, after)


@pytest.mark.parametrize("name", SHIPPED)
def test_the_shipped_scenes_pass_against_mesa(name: str) -> None:
    report = validate_lighting(load_scene(SCENES / f"{name}.toml"), against="mesa")
    assert report.passed and report.against == "mesa", report.summary()
    assert report.max_error < 1e-4 and not report.note_counts, report.summary()
    assert "Mesa" in report.witness and "Compatibility Profile" in report.witness


@pytest.mark.parametrize("numerics", NAMES)
def test_spotlight_against_both_witnesses_under_every_policy(numerics: str) -> None:
    both = validate_lighting_both(load_scene(SCENES / "spotlight.toml"), numerics=numerics)
    assert both.passed, both.summary()
    assert {o for o, _ in both.mesa.errors} == {"COL0", "BFC0"}
    text = both.summary()
    assert "equation (float64)" in text and "Mesa fixed function" in text


def test_the_lecture_layouts_directional_light_and_infinite_viewer() -> None:
    """The lecture's own program in its own layout is judged by GL state too."""
    scene = load_scene(SCENES / "lecture.toml")
    assert scene.layout.name == "lecture" and scene.lights[0].infinite
    report = validate_lighting(scene, against="mesa")
    assert report.passed and report.max_error < 1e-5, report.summary()


# --------------------------------------------------------------------------------------------
# broken programs fail with their vertices named
# --------------------------------------------------------------------------------------------

BROKEN: dict[str, list[tuple[str, str]]] = {
    # 1 / sqrt(k_c + k_l d + k_q d^2) instead of 1 / (...)
    "wrong_attenuation": [("RCP R4.w, R4.w;", "RSQ R4.w, R4.w;")],
    # v + VP used as the half vector without normalizing it
    "unnormalized_half_vector": [("MUL R6.xyz, R6, R6.w;", "")],
    # outside the cone lit, inside dark
    "inverted_cone": [("SGE R5.x, R5.y, c[14].w;", "SLT R5.x, R5.y, c[14].w;")],
    # the back side lit with the front's normal
    "back_lit_as_front": [("DP3 R7.x, -R1, R2;", "DP3 R7.x, R1, R2;"),
                          ("DP3 R7.y, -R1, R6;", "DP3 R7.y, R1, R6;")],
}


@pytest.mark.parametrize("kind", sorted(BROKEN))
def test_broken_lighting_programs_fail_with_the_vertices_named(kind: str,
                                                               tmp_path: Path) -> None:
    text = GL_LIGHT_PROGRAM
    for old, new in BROKEN[kind]:
        # Each change at the last place the line is (the half vector's normalizing MUL is
        # the last "MUL R6.xyz"; the others are unique).
        cut = text.rfind(old)
        assert cut >= 0, old
        text = text[:cut] + new + text[cut + len(old):]
    (tmp_path / "broken.vp").write_text(text)
    data = tomllib.loads((SCENES / "spotlight.toml").read_text())
    data["program"] = "broken.vp"
    scene = scene_from_dict(data, "spotlight.toml", tmp_path)
    report = validate_lighting(scene, against="mesa")
    assert not report.passed and report.failing > 0, report.summary()
    assert report.failing_vertices and not report.note_counts
    summary = report.summary()
    assert "FAIL" in summary and "failing vertices: " in summary
    # Each vertex named is one where the program and Mesa really differ beyond tolerance.
    for obj_index, out, vertex in report.failing_vertices:
        obj = scene.objects[obj_index]
        prog = scene.run(obj, outputs=[out])[out][vertex].astype(np.float64)
        assert f"{vertex}" in summary
        mesa = mesa_scene_color(scene, obj_index, out, vertex)
        eq = fixed_function(obj.mesh.positions[vertex:vertex + 1],
                            obj.mesh.normals[vertex:vertex + 1], scene.lights, scene.material,
                            scene.light_model, modelview=scene.view @ obj.model,
                            back=out == "BFC0")
        diff = np.abs(np.clip(prog, 0, 1) - np.clip(mesa, 0, 1))
        assert (diff > 2 * eq.tolerance[0] + 2.0 ** -23).any()
    # The equation agrees: the program is wrong, not the witness.
    assert not validate_lighting(scene).passed
    if kind == "back_lit_as_front":
        assert {out for _, out, _ in report.failing_vertices} == {"BFC0"}


def mesa_scene_color(scene: Any, obj_index: int, out: str, vertex: int) -> np.ndarray:
    from vpasm.verify.mesa import gl_lighting

    obj = scene.objects[obj_index]
    side = "back" if out == "BFC0" else "front"
    return gl_lighting(obj.mesh.positions[vertex:vertex + 1],
                       obj.mesh.normals[vertex:vertex + 1], scene.lights, scene.material,
                       scene.light_model, scene.view @ obj.model, sides=(side,))[side][0]


# --------------------------------------------------------------------------------------------
# [light_model].normalize = false
# --------------------------------------------------------------------------------------------


def test_normalize_false_matches_mesa_within_1e_4() -> None:
    scene = load_scene(SPEC / "normalize_off.toml")
    assert not scene.light_model.normalize
    report = validate_lighting(scene, against="mesa")
    assert report.passed and report.max_error < 1e-4, report.summary()
    # GL_NORMALIZE matters here: on, Mesa's colours move far from these.
    obj = scene.objects[0]
    from vpasm.verify.mesa import gl_lighting

    on = gl_lighting(obj.mesh.positions, obj.mesh.normals, scene.lights, scene.material,
                     LightModel(ambient=scene.light_model.ambient), scene.view @ obj.model)
    off = gl_lighting(obj.mesh.positions, obj.mesh.normals, scene.lights, scene.material,
                      scene.light_model, scene.view @ obj.model)
    assert np.abs(np.clip(on["front"], 0, 1) - np.clip(off["front"], 0, 1)).max() > 0.3


def test_a_program_that_always_renormalizes_fails_the_normalize_false_scene(
        tmp_path: Path) -> None:
    """What builtin:gl_light did before issue 25: renormalize whatever the scene says."""
    always = GL_LIGHT_PROGRAM.replace("MAD R1.w, R1.w, c[21].x, c[21].y;", "")
    assert always != GL_LIGHT_PROGRAM
    (tmp_path / "always.vp").write_text(always)
    data = tomllib.loads((SPEC / "normalize_off.toml").read_text())
    data["program"] = "always.vp"
    report = validate_lighting(scene_from_dict(data, "normalize_off.toml", tmp_path),
                               against="mesa")
    assert not report.passed and report.max_error > 0.3, report.summary()
    assert report.failing_vertices


def test_the_normalize_switch_reaches_c21() -> None:
    base = tomllib.loads((SPEC / "normalize_off.toml").read_text())
    off = scene_from_dict(base, "n.toml", SPEC)
    base["light_model"]["normalize"] = True
    on = scene_from_dict(base, "n.toml", SPEC)
    assert off.constants(off.objects[0])[21].tolist() == [0.0, 1.0, 0.0, 0.0]
    assert on.constants(on.objects[0])[21].tolist() == [1.0, 0.0, 0.0, 0.0]
    a = off.run(off.objects[0], outputs=["COL0"])["COL0"]
    b = on.run(on.objects[0], outputs=["COL0"])["COL0"]
    assert np.abs(a - b).max() > 0.3


# --------------------------------------------------------------------------------------------
# Mesa's departures from the GL specification
# --------------------------------------------------------------------------------------------


def test_departure_shininess_zero_with_attenuation() -> None:
    """GL: the highlight is specular x max(n.h, 0)^0 = specular x 1 where n.VP > 0. Mesa:
    specular x (n.VP)^(n.VP). Worked by hand at d = 2, attenuation 1 / (1 + 0.5 d) = 0.5,
    n.VP = 0.8."""
    light = Light(position=(0.0, 0.0, 1.0, 1.0), attenuation=(1.0, 0.5, 0.0))
    material = Material(specular=(0.6, 0.6, 0.6, 1.0), shininess=0.0)
    pos, nrm = [[0.0, 0.0, -1.0]], [[0.6, 0.0, 0.8]]
    gl_says = 0.04 + 0.5 * (0.8 * 0.8 + 0.6 * 1.0)
    mesa_gives = 0.04 + 0.5 * (0.8 * 0.8 + 0.6 * 0.8 ** 0.8)
    np.testing.assert_allclose(mesa_colors(pos, nrm, light, material)[0, :3], mesa_gives,
                               atol=1e-5)
    for numerics in NAMES:  # vpasm is on the spec's side
        np.testing.assert_allclose(gl_light_colors(pos, nrm, light, material,
                                                   numerics=numerics)[0, :3], gl_says,
                                   atol=1e-4)
    # Without attenuation Mesa agrees with GL: the departure needs the attenuation path.
    plain = Light(position=(0.0, 0.0, 1.0, 1.0))
    np.testing.assert_allclose(mesa_colors(pos, nrm, plain, material)[0, :3],
                               0.04 + 0.8 * 0.8 + 0.6, atol=1e-5)


def test_departure_spot_cutoff_is_strict() -> None:
    """GL: inside the cone where -VP.s >= cos(cutoff). Mesa: only where it is greater. A
    vertex straight below a spotlight with a 0 degree cutoff: -VP.s = 1 = cos(0)."""
    light = Light(position=(0.0, 0.0, -2.0, 1.0), spot_direction=(0.0, 0.0, -1.0),
                  spot_cutoff=0.0)
    pos, nrm = [[0.0, 0.0, -3.0]], [[0.0, 0.0, 1.0]]
    np.testing.assert_allclose(mesa_colors(pos, nrm, light, Material())[0, :3], 0.04,
                               atol=1e-6)
    for numerics in NAMES:
        np.testing.assert_allclose(gl_light_colors(pos, nrm, light, Material(),
                                                   numerics=numerics)[0, :3], 0.84, atol=1e-6)


def test_departure_overflow_outside_the_cone() -> None:
    """GL: outside the cone the spot factor is 0 and so is the light's contribution, however
    large the highlight. Mesa: the highlight overflows float32 and 0 x infinity is NaN. Here
    an unnormalized normal (0, 0, 3) gives n.h of about 2.96, and 2.96^128 is about 1e60."""
    light = Light(position=(0.0, 0.0, 0.0, 1.0), spot_direction=(0.0, 0.0, -1.0),
                  spot_cutoff=3.0)
    material = Material(specular=(1.0, 1.0, 1.0, 1.0), shininess=128.0)
    model = LightModel(normalize=False)
    pos, nrm = [[1.0, 0.0, -3.0]], [[0.0, 0.0, 3.0]]
    assert np.isnan(mesa_colors(pos, nrm, light, material, model)[0, :3]).all()
    # The spec policy (0 x anything = 0, §2.14.1.11) keeps GL's answer: the scene colour.
    np.testing.assert_allclose(gl_light_colors(pos, nrm, light, material, model)[0, :3],
                               0.04, atol=1e-6)
    eq = fixed_function(np.array(pos), np.array(nrm), [light], material, model)
    np.testing.assert_allclose(eq.color[0, :3], 0.04, atol=1e-12)


@pytest.mark.parametrize("kind", [k for k, d in DEPARTURES.items() if d.departure])
def test_each_departure_scene_passes_with_the_departure_named(kind: str) -> None:
    scene = load_scene(SPEC / f"{kind}.toml")
    report = validate_lighting(scene, against="mesa")
    assert report.passed, report.summary()
    counts = dict(report.note_counts)
    assert counts.get(kind, 0) > 0, report.summary()
    summary = report.summary()
    assert f"Mesa departs from the GL spec at {counts[kind]} vertex" in summary
    assert DEPARTURES[kind].spec in summary
    for note in (n for n in report.notes if n.kind == kind):
        assert f"vertex {note.vertex}" in summary
        # Mesa's colour differs from the program's, and the program's is the equation's.
        apart = np.abs(np.subtract(note.witness, note.program))
        assert (np.isnan(apart) | (apart > 1e-3)).any()
        np.testing.assert_allclose(note.program, note.expected, atol=1e-4)
    # Against the equation alone the same program passes with nothing to note.
    plain = validate_lighting(scene)
    assert plain.passed and not plain.note_counts


def test_spot_cutoff_scene_names_the_centre_vertex() -> None:
    scene = load_scene(SPEC / "spot_cutoff.toml")
    centre = int(np.flatnonzero(np.all(np.abs(scene.objects[0].mesh.positions) < 1e-9,
                                       axis=1))[0])
    report = validate_lighting(scene, against="mesa")
    assert [(n.kind, n.vertex) for n in report.notes] == [("spot_cutoff", centre)]


def test_a_departure_does_not_excuse_a_wrong_program(tmp_path: Path) -> None:
    """At the shininess-0 scene, a program with a wrong diffuse term still fails: a note
    needs the program on the spec's side."""
    text = GL_LIGHT_PROGRAM.replace("MUL R9, R8.y, c[18];", "MUL R9, R8.y, c[19];", 1)
    assert text != GL_LIGHT_PROGRAM
    (tmp_path / "wrong.vp").write_text(text)
    data = tomllib.loads((SPEC / "shininess_zero.toml").read_text())
    data["program"] = "wrong.vp"
    report = validate_lighting(scene_from_dict(data, "s.toml", tmp_path), against="mesa")
    assert not report.passed and report.failing_vertices, report.summary()


# --------------------------------------------------------------------------------------------
# random set-ups: builtin:gl_light against Mesa, departures named, nothing unexplained
# --------------------------------------------------------------------------------------------


def random_scene(seed: int) -> dict[str, Any]:
    """A one-light gl_light scene: directional, point or spot light, any attenuation mix,
    local or infinite viewer, one or two sides, GL_NORMALIZE on or off, a non-uniform scale
    and a rotation, perspective or orthographic, shininess 0 to 128."""
    rng = np.random.default_rng(seed)
    kind = int(rng.integers(3))
    light: dict[str, Any] = {"diffuse": rng.uniform(0, 1, 3).tolist(),
                             "specular": rng.uniform(0, 1, 3).tolist(),
                             "ambient": rng.uniform(0, 0.3, 3).tolist()}
    if kind == 0:
        light["direction"] = rng.normal(size=3).tolist()
    else:
        light["position"] = [*(rng.normal(size=3) * 2).tolist(), 1.0]
        light["attenuation"] = [float(rng.uniform(0.2, 1.5)),
                                float(rng.choice([0.0, rng.uniform(0, 0.5)])),
                                float(rng.choice([0.0, rng.uniform(0, 0.3)]))]
    if kind == 2:
        light.update(spot_direction=rng.normal(size=3).tolist(),
                     spot_cutoff=float(rng.uniform(5, 90)),
                     spot_exponent=float(rng.uniform(0, 30)))
    camera: dict[str, Any] = {"eye": (rng.normal(size=3) * 3 + [0, 0, 4]).tolist()}
    if rng.integers(2):
        camera["projection"] = "ortho"
    return {
        "program": "builtin:gl_light", "layout": "gl_light",
        "mesh": {"kind": "uv_sphere", "stacks": 10, "slices": 20}, "light": light,
        "material": {"diffuse": rng.uniform(0, 1, 3).tolist(),
                     "specular": rng.uniform(0, 1, 3).tolist(),
                     "ambient": rng.uniform(0, 1, 3).tolist(),
                     "shininess": float(rng.choice([0.0, rng.uniform(0, 128)]))},
        "light_model": {"local_viewer": bool(rng.integers(2)),
                        "two_sided": bool(rng.integers(2)),
                        "normalize": bool(rng.integers(2))},
        "camera": camera,
        "objects": [{"scale": rng.uniform(0.3, 2, 3).tolist(),
                     "rotate": [float(rng.uniform(0, 360)), *rng.normal(size=3).tolist()]}],
    }


@settings(max_examples=12, deadline=None)
@given(seed=st.integers(0, 2**32 - 1))
def test_random_setups_agree_with_mesa_but_for_named_departures(seed: int) -> None:
    """As the issue's 240 random set-ups, 12 a run (over 800 by hand while writing this, under
    spec, fast and exact, found the overflow departure and nothing unexplained)."""
    data = random_scene(seed)
    scene = scene_from_dict(data, f"random-{seed}.toml", ROOT)
    report = validate_lighting(scene, against="mesa")
    assert report.passed, f"{data}\n{report.summary()}"
    assert validate_lighting(scene).passed
