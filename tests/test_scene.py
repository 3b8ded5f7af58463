"""Tests of scene files (vpasm/scene/files.py) and the c[] layouts (vpasm/scene/layouts.py):
what a scene turns into (tracked matrices with TrackMatrixNV semantics, layout registers,
attributes, outputs), mesh files read through trimesh, and one clear message naming the key for
every mistake."""

from __future__ import annotations

import copy
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import vpasm
from vpasm.asm.errors import VPError
from vpasm.scene.files import SCENES, SceneError, load_scene, loads_scene, scene_from_dict
from vpasm.scene.layouts import LAYOUTS, LectureLighting
from vpasm.scene.terms import Camera

ROOT = Path(__file__).resolve().parent.parent
FIXTURES = Path(__file__).resolve().parent / "fixtures"

BASE: dict[str, Any] = {
    "program": str(ROOT / "programs" / "lecture_lighting.vp"),
    "layout": "lecture",
    "mesh": {"kind": "tetra_sphere", "depth": 1},
    "camera": {"eye": [0.0, 0.0, 3.0], "fovy": 45.0, "near": 1.0, "far": 10.0},
    "light": {"direction": [1.0, 1.0, 1.0]},
    "lecture": {"k_a": 0.5, "k_d": 0.7, "k_s": 0.7, "I_a": 0.5, "I_l": 2.0, "n_s": 5.0},
}


def scene(changes: dict[str, Any] | None = None, drop: tuple[str, ...] = ()) -> Any:
    data = copy.deepcopy(BASE)
    for key in drop:
        section, _, sub = key.partition(".")
        if sub:
            del data[section][sub]
        else:
            del data[section]
    for key, value in (changes or {}).items():
        section, _, sub = key.partition(".")
        if sub:
            data.setdefault(section, {})[sub] = value
        else:
            data[section] = value
    return scene_from_dict(data, "scene.toml", ROOT)


def error_of(changes: dict[str, Any] | None = None, drop: tuple[str, ...] = ()) -> str:
    with pytest.raises(SceneError) as info:
        scene(changes, drop)
    assert isinstance(info.value, VPError)
    text = str(info.value)
    assert "\n" not in text, "one line"
    assert text.startswith("scene.toml: ")
    return text


# --------------------------------------------------------------------------------------------
# what a scene becomes
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize("path", sorted(SCENES.glob("*.toml")), ids=lambda p: p.stem)
def test_every_example_scene_loads(path: Path) -> None:
    s = load_scene(path)
    assert s.objects and all(o.mesh.vertex_count > 0 for o in s.objects)
    assert "HPOS" in s.outputs
    for obj in s.objects:
        c = s.constants(obj)
        assert c.shape == (96, 4) and np.isfinite(c).all()


def test_lecture_layout_matches_the_main_jobs_constants() -> None:
    """The scene spelled in the lecture's terms gives the c[] LectureLighting gives."""
    s = scene()
    got = s.constants(s.objects[0])
    want = LectureLighting(camera=Camera()).constants()
    rows = [*range(7), 32, 33, 35, 36, 38]
    np.testing.assert_allclose(got[rows], want[rows], rtol=1e-6, atol=1e-7)
    # c[7] is the bottom row of the tracked inverse transpose: (0, 0, 0, 1) for a rigid view.
    np.testing.assert_allclose(got[7], np.linalg.inv(Camera().modelview()).T[3], atol=1e-12)


def test_tracked_matrices_follow_trackmatrixnv_per_object() -> None:
    """Row i of P M goes to c[i], row i of (M^-1)^T to c[4 + i] (§2.14.5); every object has
    its own modelview (view times model), as glTranslatef before each draw."""
    s = scene({"camera": {"eye": [1.0, 2.0, 4.0], "up": [0.0, 1.0, 0.2], "fovy": 50.0},
               "objects": [{"translate": [1.0, 0.0, 0.0]},
                           {"rotate": [30.0, 0.0, 1.0, 0.0], "scale": [1.0, 2.0, 0.5]}]})
    view = vpasm.look_at((1.0, 2.0, 4.0), (0.0, 0.0, 0.0), (0.0, 1.0, 0.2))
    proj = vpasm.perspective(50.0, 1.0, 0.5, 20.0)
    from vpasm.scene.transforms import rotate, scale, translate

    models = [translate(1.0, 0.0, 0.0), rotate(30.0, (0.0, 1.0, 0.0)) @ scale(1.0, 2.0, 0.5)]
    for obj, model in zip(s.objects, models, strict=True):
        np.testing.assert_allclose(obj.model, model, atol=1e-12)
        c = s.constants(obj)
        mv = view @ model
        np.testing.assert_allclose(c[0:4], proj @ mv, atol=1e-12)
        np.testing.assert_allclose(c[4:8], np.linalg.inv(mv).T, atol=1e-12)
        # And the program's o[HPOS] is P M v for every vertex.
        out = s.run(obj, outputs=["HPOS"])["HPOS"]
        p = np.c_[obj.mesh.positions.astype(np.float64), np.ones(obj.mesh.vertex_count)]
        np.testing.assert_allclose(out, p @ (proj @ mv).T, rtol=1e-5, atol=1e-5)


def test_light_in_world_space_is_transformed_by_the_view() -> None:
    eye = {"eye": [3.0, 0.0, 0.0], "fovy": 45.0}
    world = scene({"camera": eye, "light": {"direction": [0.0, 0.0, 1.0], "space": "world"}})
    eye_space = scene({"camera": eye, "light": {"direction": [0.0, 0.0, 1.0]}})
    view = vpasm.look_at((3.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 1.0, 0.0))
    np.testing.assert_allclose(world.lights[0].position[:3], view[:3, :3] @ [0.0, 0.0, 1.0],
                               atol=1e-12)
    assert eye_space.lights[0].position == (0.0, 0.0, 1.0, 0.0)
    np.testing.assert_allclose(world.constants(world.objects[0])[32, :3], [-1.0, 0.0, 0.0],
                               atol=1e-12)


def test_lecture_terms_become_opengl_terms() -> None:
    s = scene({"lecture": {"k_a": 0.5, "k_d": 0.7, "k_s": 0.6, "I_a": 0.4, "I_l": 2.0,
                           "n_s": 7.0, "specular": False}})
    light, m = s.lights[0], s.material
    assert light.diffuse[:3] == light.specular[:3] == (2.0, 2.0, 2.0)
    assert m.ambient[:3] == (0.5,) * 3 and m.diffuse[:3] == (0.7,) * 3
    assert m.specular[:3] == (0.0,) * 3 and m.shininess == 7.0
    assert s.light_model.ambient[:3] == (0.4,) * 3
    c = s.constants(s.objects[0])
    assert c[35, 0] == pytest.approx(1.4) and c[35, 1] == pytest.approx(0.2)
    assert c[36, :3].tolist() == [0.0, 0.0, 0.0] and c[38, 0] == 7.0


def test_gl_light_layout_registers() -> None:
    s = load_scene(SCENES / "spotlight.toml")
    c = s.constants(s.objects[0])
    light = s.lights[0]
    np.testing.assert_allclose(c[12], light.position, atol=1e-12)
    np.testing.assert_allclose(c[13, :3], (0.6, 0.1, 0.05))
    np.testing.assert_allclose(np.linalg.norm(c[14, :3]), 1.0)
    assert c[14, 3] == pytest.approx(np.cos(np.radians(35.0)))
    assert c[15, :2].tolist() == [8.0, 24.0]
    assert c[16, 3] == 1.0 and c[20].tolist() == [0.0, 0.0, 0.0, 1.0]  # local viewer


def test_only_the_scenes_outputs_are_computed() -> None:
    s = scene({"outputs": ["HPOS"]})
    assert s.outputs == ("HPOS",)
    assert set(s.run(s.objects[0])) == {"HPOS"}
    assert set(scene().run(scene().objects[0])) == {"HPOS", "COL0"}


def test_extra_tracks_and_constants() -> None:
    s = scene({"track": [{"address": 40, "matrix": "MODELVIEW", "transform": "INVERSE_NV"}],
               "constants": {"c[50]": [1.0, 2.0], "51": 3.0}})
    c = s.constants(s.objects[0])
    np.testing.assert_allclose(c[40:44], np.linalg.inv(s.view), atol=1e-12)
    assert c[50].tolist() == [1.0, 2.0, 0.0, 0.0] and c[51].tolist() == [3.0, 0.0, 0.0, 0.0]


def test_face_normals_and_attribute_constants() -> None:
    s = scene({"mesh": {"kind": "uv_sphere", "stacks": 4, "slices": 6, "normals": "face"},
               "attributes": {"NRML": [0.0, 0.0, 1.0]}})
    obj = s.objects[0]
    assert obj.mesh.triangles is None  # per-face vertices
    attrs = s.vertex_attributes(obj)
    assert attrs[2].tolist() == [0.0, 0.0, 1.0]


def test_builtin_program_and_layout_listing() -> None:
    s = load_scene(SCENES / "lighting_applet.toml")
    assert s.program_name == "builtin:gl_light" and len(s.objects) == 4
    text = LAYOUTS["lecture"].describe()
    assert "c[32].xyz" in text and "c[38].x" in text


# --------------------------------------------------------------------------------------------
# mesh files
# --------------------------------------------------------------------------------------------


def test_obj_and_ply_files_through_trimesh(tmp_path: Path) -> None:
    import trimesh

    ico = trimesh.creation.icosphere(subdivisions=2)
    colors = np.tile([[255, 0, 0, 255]], (len(ico.vertices), 1)).astype(np.uint8)
    colored = trimesh.Trimesh(ico.vertices, ico.faces, vertex_colors=colors, process=False)
    ico.export(tmp_path / "ico.obj")
    colored.export(tmp_path / "ico.ply")
    for name in ("ico.obj", "ico.ply"):
        s = scene_from_dict({**copy.deepcopy(BASE), "mesh": {"kind": "file", "path": name}},
                            "scene.toml", tmp_path)
        mesh = s.objects[0].mesh
        assert mesh.vertex_count >= len(ico.vertices) and mesh.triangle_count == len(ico.faces)
        n = mesh.normals.astype(np.float64)
        np.testing.assert_allclose(np.linalg.norm(n, axis=1), 1.0, atol=1e-5)
        assert (np.einsum("ij,ij->i", n, mesh.positions) > 0.9).all()  # outward
    # The PLY's colours can feed v[COL0] through a pass-through program.
    prog = tmp_path / "color.vp"
    prog.write_text("!!VP1.0\nDP4 o[HPOS].x, c[0], v[OPOS];\nDP4 o[HPOS].y, c[1], v[OPOS];\n"
                    "DP4 o[HPOS].z, c[2], v[OPOS];\nDP4 o[HPOS].w, c[3], v[OPOS];\n"
                    "MOV o[COL0], v[COL0];\nEND\n")
    s = scene_from_dict({"program": "color.vp", "layout": "mvp",
                         "mesh": {"kind": "file", "path": "ico.ply"},
                         "attributes": {"COL0": "color"}}, "scene.toml", tmp_path)
    col = s.run(s.objects[0])["COL0"]
    np.testing.assert_allclose(col, np.tile([1.0, 0.0, 0.0, 1.0], (len(col), 1)))
    # ... but the OBJ has none.
    with pytest.raises(SceneError, match="has no vertex colours"):
        scene_from_dict({"program": "color.vp", "layout": "mvp",
                         "mesh": {"kind": "file", "path": "ico.obj"},
                         "attributes": {"COL0": "color"}}, "scene.toml", tmp_path)
    (tmp_path / "bad.obj").write_text("this is not a mesh\n")
    with pytest.raises(SceneError, match=r"\[mesh\]\.path: "):
        scene_from_dict({**copy.deepcopy(BASE), "mesh": {"kind": "file", "path": "bad.obj"}},
                        "scene.toml", tmp_path)


# --------------------------------------------------------------------------------------------
# one clear message per mistake
# --------------------------------------------------------------------------------------------

MISTAKES: list[tuple[dict[str, Any], tuple[str, ...], str]] = [
    ({"light": {"direction": [1.0, 2.0]}}, (),
     "scene.toml: [light].direction: expected 3 numbers, got 2"),
    ({"light": {"direction": "up"}}, (), "[light].direction: expected 3 numbers, got a string"),
    ({"light": {"direction": [1.0, True, 0.0]}}, (), "element 2 is a boolean"),
    ({"light": {"direction": [0.0, 0.0, 0.0]}}, (), "[light].direction: expected a direction"),
    ({"light": {"colour": [1.0, 1.0, 1.0]}}, (), "[light].colour: unknown key"),
    ({"lights": [{"direction": [1, 1, 1]}]}, (), "lights: give either one [light]"),
    ({"camera": {"eye": [0, 0, 3], "fovvy": 45}}, (),
     "[camera].fovvy: unknown key (did you mean 'fovy'?)"),
    ({"colour": 1}, (), "scene.toml: colour: unknown key"),
    ({}, ("layout",), "layout: missing"),
    ({"layout": "phong"}, (), "layout: unknown layout 'phong'; expected one of lecture"),
    ({}, ("program",), "program: missing"),
    ({"program": "nowhere.vp"}, (), "program: cannot read 'nowhere.vp'"),
    ({"program": "builtin:phong"}, (), "program: no built-in program 'phong'"),
    ({"mesh": {"kind": "cube"}}, (), "[mesh].kind: unknown value 'cube'"),
    ({"mesh": {"kind": "tetra_sphere", "depth": 10}}, (),
     "[mesh].depth: expected an integer from 0 to 9, got 10"),
    ({"mesh": {"kind": "tetra_sphere", "depth": 2.5}}, (), "[mesh].depth: expected an integer"),
    ({"mesh": {"kind": "tetra_sphere", "stacks": 4}}, (),
     "[mesh].stacks: not a parameter of mesh kind 'tetra_sphere'"),
    ({"mesh": {"kind": "torus", "R": 1.0, "r": 2.0}}, (), "[mesh]: torus needs 0 < r < R"),
    ({"mesh": {"kind": "file"}}, (), "[mesh]: kind = \"file\" needs path"),
    ({"mesh": {"kind": "file", "path": "missing.obj"}}, (),
     "[mesh].path: no such file 'missing.obj'"),
    ({"camera": {"projection": "ortho", "fovy": 30.0}}, (), "[camera].fovy: only for"),
    ({"camera": {"near": 0.0}}, (), "[camera].near: a perspective camera needs near > 0"),
    ({"camera": {"eye": [0, 0, 3], "up": [0, 0, 1]}}, (), "[camera].up: look_at: up is zero"),
    ({"camera": {"eye": [1, 2, 3], "center": [1, 2, 3]}}, (), "[camera].center: look_at: "),
    ({"camera": {"left": -2.0}}, (), "[camera].left: only for projection = \"ortho\""),
    ({"light": {"position": [1.0, 1.0, 1.0, 1.0]}}, (),
     "[light].position: layout 'lecture' needs an infinite light (w = 0)"),
    ({"light": {"direction": [1, 1, 1], "spot_cutoff": 120.0}}, (),
     "[light].spot_cutoff: expected 0 to 90, or 180 for no spotlight, got 120"),
    ({"light": {"direction": [1, 1, 1], "spot_cutoff": 30.0}}, (),
     "[light].spot_cutoff: layout 'lecture' has no spotlight"),
    ({"light": {"direction": [1, 1, 1], "diffuse": 1.0}}, (), "[light].diffuse: set by [lecture]"),
    ({"light": {"direction": [1, 1, 1], "attenuation": [1.0, -1.0, 0.0]}}, (),
     "[light].attenuation: expected (constant, linear, quadratic) >= 0"),
    ({"material": {"diffuse": 1.0}}, (), "material: [lecture] sets the material"),
    ({"material": {"diffuse": [1.0, 0.5, 0.5]}}, ("lecture",),
     "[material].diffuse: layout 'lecture' takes a grey diffuse product"),
    ({"material": {"shininess": 200.0}}, ("lecture",),
     "[material].shininess: expected a number 0 to 128, got 200"),
    ({"material": {"shininess": True}}, ("lecture",),
     "[material].shininess: expected a number, got a boolean (true)"),
    ({"light_model": {"local_viewer": True}}, (),
     "[light_model].local_viewer: layout 'lecture' needs an infinite viewer"),
    ({"light_model": {"local_viewer": "yes"}}, (),
     "[light_model].local_viewer: expected true or false, got a string ('yes')"),
    ({"light_model": {"two_sided": True}}, (), "never writes o[BFC0], the colour two-sided"),
    ({"light_model": {"ambient": 0.3}}, (), "[light_model].ambient: set by [lecture] (I_a)"),
    ({"lecture": {"attenuation": True}}, (),
     "[lecture].attenuation: attenuation = true (1/d^2) needs a point light"),
    ({"lecture": {"k_a": -1.0}}, (), "[lecture].k_a: expected a number >= 0, got -1"),
    ({"outputs": ["HPOS", "COL1"]}, (), "outputs: the program never writes o[COL1]"),
    ({"outputs": ["COL0"]}, (), "outputs: a picture needs o[HPOS]"),
    ({"outputs": ["HPOS", "COLOR"]}, (), "outputs: unknown output 'COLOR'"),
    ({"outputs": "HPOS"}, (), "outputs: expected a list of output names"),
    ({"render": {"size": [0, 10]}}, (), "[render].size: expected [width, height] in pixels"),
    ({"render": {"shading": "phong"}}, (), "[render].shading: unknown value 'phong'"),
    ({"render": {"samples": 3}}, (), "[render].samples: expected 0 (none) or a power of two"),
    ({"attributes": {"NRML": "normals"}}, (), "[attributes].NRML: unknown mesh data 'normals'"),
    ({"attributes": {"NORMAL": "normal"}}, (), "[attributes].NORMAL: unknown vertex attribute"),
    ({"attributes": {"NRML": [1, 2, 3, 4, 5]}}, (),
     "[attributes].NRML: expected 1 to 4 numbers, got 5"),
    ({"constants": {"c[4]": [1.0]}}, (), "[constants].c[4]: c[4] is tracking a matrix"),
    ({"constants": {"c[99]": [1.0]}}, (), "[constants].c[99]: expected a register c[0] to c[95]"),
    ({"track": [{"address": 42, "matrix": "modelview"}]}, (),
     "[[track]][1].address: 42 is not a multiple of 4"),
    ({"track": [{"address": 40, "matrix": "texture"}]}, (),
     "[[track]][1].matrix: expected one of modelview"),
    ({"objects": [{"scale": 0.0}]}, (), "[[objects]][1].scale: a zero scale factor"),
    ({"objects": [{"rotate": [30.0, 0.0, 0.0, 0.0]}]}, (), "[[objects]][1].rotate: expected"),
    ({"objects": [{"mesh": {"kind": "grid", "nx": 0}}]}, (),
     "[[objects]][1].mesh.nx: expected an integer from 1 to 4096, got 0"),
    ({"objects": [{"shading": "gouraud"}]}, (), "[[objects]][1].shading: unknown value"),
    ({"program": str(FIXTURES / "lecture_unnormalized_half.vp")}, (),
     "reads c[39], which layout 'lecture' does not set; give it under [constants]"),
]


@pytest.mark.parametrize(("changes", "drop", "message"), MISTAKES,
                         ids=[m[2][:48] for m in MISTAKES])
def test_every_mistake_is_one_message_naming_the_key(changes: dict[str, Any],
                                                     drop: tuple[str, ...], message: str) -> None:
    assert message in error_of(changes, drop)


def test_reading_a_program_the_layout_does_not_feed() -> None:
    text = error_of({"layout": "mvp"}, ("lecture", "light"))
    assert "reads c[4], c[5], c[6], c[32], c[33], c[35], c[36], c[38]" in text
    text = error_of({"layout": "mvp", "attributes": {"NRML": "normal"}, "constants": {}},
                    ("lecture", "light"))
    assert "which layout 'mvp' does not set" in text


def test_toml_syntax_and_unreadable_files(tmp_path: Path) -> None:
    with pytest.raises(SceneError, match=r"^bad\.toml: not valid TOML: .*line 2"):
        loads_scene("program = 'x.vp'\nlayout = \n", "bad.toml")
    with pytest.raises(SceneError, match="cannot read"):
        load_scene(tmp_path / "absent.toml")
    (tmp_path / "latin.toml").write_bytes(b"name = '\xe9'\n")
    with pytest.raises(SceneError, match="not UTF-8"):
        load_scene(tmp_path / "latin.toml")


def test_a_bad_program_reports_its_diagnostics(tmp_path: Path) -> None:
    (tmp_path / "bad.vp").write_text("!!VP1.0\nADD R0, c[0], c[1];\nEND\n")
    with pytest.raises(vpasm.ProgramError) as info:
        scene_from_dict({"program": "bad.vp", "layout": "none"}, "s.toml", tmp_path)
    assert "bad.vp:2:" in str(info.value)


def test_fixture_scenes_load() -> None:
    for path in sorted(FIXTURES.glob("broken_*.toml")):
        s = load_scene(path)
        assert s.layout.name == "lecture"


def test_cli_reports_a_scene_mistake_in_one_line(tmp_path: Path,
                                                 capsys: pytest.CaptureFixture[str]) -> None:
    from vpasm.cli.main import main

    text = (SCENES / "lecture.toml").read_text().replace("direction = [1.0, 1.0, 1.0]",
                                                         "direction = [1.0, 1.0]")
    text = text.replace('"../../programs/', f'"{ROOT}/programs/')
    bad = tmp_path / "scene.toml"
    bad.write_text(text)
    assert main(["render", str(bad), "-o", str(tmp_path / "x.png")]) == 1
    err = capsys.readouterr().err
    assert err.strip() == (f"vpasm: error: {bad}: [light].direction: expected 3 numbers, "
                           "got 2")
    assert not (tmp_path / "x.png").exists()
    assert main(["validate-lighting", str(bad)]) == 1
    assert "[light].direction" in capsys.readouterr().err
    assert main(["layouts", "nope"]) == 1
    assert main(["layouts", "gl_light"]) == 0
    assert "c[20]" in capsys.readouterr().out


def test_commands_plug_into_the_vpasm_cli(capsys: pytest.CaptureFixture[str]) -> None:
    """The scene commands are sub-commands of vpasm's own command line."""
    from vpasm.cli import main as cli_main

    assert cli_main(["layouts", "lecture"]) == 0
    assert "c[33].xyz" in capsys.readouterr().out
    assert cli_main(["validate-lighting", str(SCENES / "lecture.toml")]) == 0
    assert "PASS" in capsys.readouterr().out
    assert cli_main(["validate-lighting", str(FIXTURES / "broken_no_normal_transform.toml")]) == 1
