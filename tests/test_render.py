"""Tests of pictures (vpasm/scene/render.py): the vertex stage on simd against the vertex stage on
the ``gl`` backend (nearly identical images), and structural facts that hold whatever the
pixels: flat shading gives each triangle its provoking vertex's colour, a sphere's silhouette
covers the fraction of the frame the camera predicts, back faces take o[BFC0] with two-sided
lighting, colours are clamped, the depth test keeps the nearest surface; and ``vpasm render``.

Every test here needs an OpenGL context (``gl`` marker: skipped without one, failed under
CI=true)."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from PIL import Image

from vpasm.scene.files import SCENES, Scene, load_scene, scene_from_dict
from vpasm.scene.render import DrawItem, compare_backends, rasterize, render_scene

pytestmark = pytest.mark.gl

ROOT = Path(__file__).resolve().parent.parent
LECTURE = str(ROOT / "programs" / "lecture_lighting.vp")

#: Pass-through: clip position from the tracked MVP, colours from v[COL0] and v[COL1].
PASS_THROUGH = """!!VP1.0
DP4 o[HPOS].x, c[0], v[OPOS];
DP4 o[HPOS].y, c[1], v[OPOS];
DP4 o[HPOS].z, c[2], v[OPOS];
DP4 o[HPOS].w, c[3], v[OPOS];
MOV o[COL0], v[COL0];
MOV o[BFC0], v[COL1];
END
"""


def pass_through_scene(tmp_path: Path, **extra: Any) -> Scene:
    (tmp_path / "pass.vp").write_text(PASS_THROUGH)
    data: dict[str, Any] = {"program": "pass.vp", "layout": "mvp",
                            "attributes": {"COL0": [1.0, 0.0, 0.0, 1.0],
                                           "COL1": [0.0, 1.0, 0.0, 1.0]},
                            "outputs": ["HPOS", "COL0", "BFC0"]}
    data.update(extra)
    return scene_from_dict(data, "pass.toml", tmp_path)


def coverage(image: np.ndarray, background: tuple[int, ...]) -> float:
    return float(np.mean(np.any(image != np.array(background, np.uint8), axis=2)))


# --------------------------------------------------------------------------------------------
# simd vs gl
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize("name", ["lecture", "sphere_shading", "spotlight"])
def test_simd_and_gl_vertex_stages_draw_nearly_the_same_picture(name: str) -> None:
    """Under ``spec`` the two executors differ in the last bits of o[HPOS] and o[COL0]
    (round toward zero vs llvmpipe's round to nearest): at most 2 levels of 255 anywhere and
    fewer than 0.1% of the pixels differing at all (measured: 1 level, < 0.01%). Under
    ``fast`` HPOS is bit-identical and only LIT's power (llvmpipe's exp2/log2) may differ."""
    scene = load_scene(SCENES / f"{name}.toml").resized((256, 192))
    spec = compare_backends(scene, "simd", "gl", numerics="spec")
    assert spec.max_difference <= 2, spec.summary()
    assert spec.differing_pixels < 1e-3 * spec.difference.size, spec.summary()
    fast = compare_backends(scene, "simd", "gl", numerics="fast")
    assert fast.max_difference <= 1, fast.summary()
    # The comparison can fail: a scene with another light direction is far from identical.
    other = dataclasses.replace(scene, lights=(dataclasses.replace(
        scene.lights[0], position=(-1.0, 0.3, 0.2, 0.0)),))
    a = render_scene(other).image.astype(int)
    assert np.abs(a - spec.first.astype(int)).max() > 50
    assert spec.image().shape == (192, 3 * 256, 3)


# --------------------------------------------------------------------------------------------
# flat shading: one colour per triangle, its provoking vertex's
# --------------------------------------------------------------------------------------------


def _window(hpos: np.ndarray, size: tuple[int, int]) -> np.ndarray:
    ndc = hpos[:, :2] / hpos[:, 3:4]
    return np.c_[(ndc[:, 0] + 1) * size[0] / 2, (ndc[:, 1] + 1) * size[1] / 2]


def _interior_pixels(tri: np.ndarray, size: tuple[int, int], margin: float) -> np.ndarray:
    """(row, column) of pixels whose centre lies inside the window-space triangle ``tri``
    and at least ``margin`` pixels from each of its edges (rows counted from the top)."""
    w, h = size
    ys, xs = np.mgrid[0:h, 0:w]
    px, py = xs + 0.5, (h - ys) - 0.5  # GL window y grows upwards
    inside = np.ones((h, w), bool)
    e1, e2 = tri[1] - tri[0], tri[2] - tri[0]
    area = e1[0] * e2[1] - e1[1] * e2[0]
    for k in range(3):
        a, b = tri[k], tri[(k + 1) % 3]
        edge = b - a
        dist = (edge[0] * (py - a[1]) - edge[1] * (px - a[0])) / np.hypot(*edge)
        inside &= np.sign(area) * dist > margin
    return np.argwhere(inside)


@pytest.mark.parametrize("provoking", ["last", "first"])
def test_flat_shading_gives_each_triangle_its_provoking_vertex_colour(provoking: str) -> None:
    size = (200, 160)
    rng = np.random.default_rng(7)
    # A coarse grid facing the camera: 32 triangles, none overlapping, random corner colours.
    from vpasm.scene.meshes import grid

    mesh = grid(4, 4, size=2.0)
    hpos = np.c_[mesh.positions[:, :2] * 0.9, np.zeros(mesh.vertex_count),
                 np.ones(mesh.vertex_count)].astype(np.float32)
    hpos[:, 1] *= 0.8
    colors = np.c_[rng.uniform(0, 1, (mesh.vertex_count, 3)), np.ones(mesh.vertex_count)]
    flat = rasterize([DrawItem(hpos, colors, mesh.indices, "flat")], size,
                     provoking_vertex=provoking)
    smooth = rasterize([DrawItem(hpos, colors, mesh.indices, "smooth")], size)
    corner = 2 if provoking == "last" else 0
    win = _window(hpos, size)
    checked = 0
    for t in mesh.indices:
        pix = _interior_pixels(win[t], size, margin=1.0)
        assert len(pix) > 30
        want = np.round(colors[t[corner], :3] * 255)
        got = flat[pix[:, 0], pix[:, 1]].astype(int)
        assert np.abs(got - want).max() <= 1, (t, want, np.unique(got, axis=0)[:4])
        # Smooth shading over the same triangle is not uniform (the test can fail).
        assert len(np.unique(smooth[pix[:, 0], pix[:, 1]], axis=0)) > 5
        checked += len(pix)
    assert checked > 0.5 * size[0] * size[1] * 0.9 * 0.8


def test_flat_shading_of_a_scene_with_the_first_vertex_convention_is_constant_shading() -> None:
    """SphereShading.c's constant mode gives all three corners the first corner's normal:
    flat shading with the first-vertex convention draws exactly that."""
    scene = load_scene(SCENES / "sphere_shading.toml").resized((300, 120))
    scene = dataclasses.replace(scene, objects=scene.objects[:1],
                                render=dataclasses.replace(scene.render, samples=0))
    flat = render_scene(scene).image
    obj = scene.objects[0]
    first = obj.mesh.normals[obj.mesh.indices[:, 0]]
    from vpasm.scene.meshes import Mesh

    constant = Mesh(obj.mesh.positions, np.repeat(first, 3, axis=0), None, "constant")
    smooth = dataclasses.replace(scene, objects=(dataclasses.replace(obj, mesh=constant,
                                                                     shading="smooth"),))
    same = render_scene(smooth).image
    assert np.abs(flat.astype(int) - same.astype(int)).max() <= 1


# --------------------------------------------------------------------------------------------
# silhouettes: the fraction of the frame a sphere covers
# --------------------------------------------------------------------------------------------


def _inscribed_radius(scene: Scene) -> float:
    """The radius of the largest sphere inside the tessellated unit sphere (its nearest face
    plane): the silhouette lies between that sphere's and the unit sphere's."""
    mesh = scene.objects[0].mesh
    c = mesh.positions.astype(np.float64)[mesh.indices]
    n = np.cross(c[:, 1] - c[:, 0], c[:, 2] - c[:, 0])
    return float(np.min(np.abs(np.einsum("ij,ij->i", n, c[:, 0])) / np.linalg.norm(n, axis=1)))


@pytest.mark.parametrize("distance", [3.2, 6.0])
def test_perspective_silhouette_covers_the_predicted_fraction(distance: float) -> None:
    size, fovy = (240, 180), 40.0
    scene = scene_from_dict({"program": LECTURE, "layout": "lecture",
                             "mesh": {"kind": "tetra_sphere", "depth": 5},
                             "camera": {"eye": [0.0, 0.0, distance], "fovy": fovy},
                             "render": {"size": list(size), "background": [0.0, 0.0, 1.0]},
                             "material": {"ambient": 1.0}, "light_model": {"ambient": 0.3}},
                            "sphere.toml", ROOT)
    got = coverage(render_scene(scene).image, (0, 0, 255))
    aspect = size[0] / size[1]

    def fraction(radius: float) -> float:
        # A sphere of this radius seen from `distance` subtends asin(r / d); in NDC its
        # outline is a circle of radius tan(asin(r / d)) / tan(fovy / 2) (vertically).
        r_ndc = math.tan(math.asin(radius / distance)) / math.tan(math.radians(fovy) / 2)
        return math.pi * r_ndc ** 2 / (4 * aspect)

    lo, hi = fraction(_inscribed_radius(scene)), fraction(1.0)
    assert math.tan(math.asin(1 / distance)) < math.tan(math.radians(fovy) / 2)  # in frame
    outline = 2 * math.pi * math.sqrt(hi * size[0] * size[1] / math.pi)  # pixels on the edge
    slack = outline / (size[0] * size[1])
    assert lo - slack <= got <= hi + slack, (lo, got, hi)
    assert hi - lo < 0.01  # the bound is tight: a wrong camera would not pass


def test_orthographic_silhouette_covers_the_predicted_fraction() -> None:
    size = (300, 150)
    scene = scene_from_dict({"program": LECTURE, "layout": "lecture",
                             "mesh": {"kind": "tetra_sphere", "depth": 5},
                             "camera": {"eye": [0.0, 0.0, 5.0], "projection": "ortho",
                                        "bottom": -1.5, "top": 1.5, "near": 1.0, "far": 9.0},
                             "material": {"ambient": 1.0},
                             "render": {"size": list(size)}}, "sphere.toml", ROOT)
    img = render_scene(scene).image
    got = coverage(img, (0, 0, 0))
    frame = (3.0 * size[0] / size[1]) * 3.0  # the view volume's width x height
    lo = math.pi * _inscribed_radius(scene) ** 2 / frame
    hi = math.pi / frame
    slack = 2 * math.pi * (size[1] / 3.0) / (size[0] * size[1])
    assert lo - slack <= got <= hi + slack, (lo, got, hi)
    # And it is round: as tall as wide, centred.
    rows, cols = np.nonzero(np.any(img > 0, axis=2))
    assert abs((rows.max() - rows.min()) - (cols.max() - cols.min())) <= 2
    assert abs((cols.max() + cols.min()) / 2 - size[0] / 2) <= 1.5


# --------------------------------------------------------------------------------------------
# two sides, clamping, depth, wire frames
# --------------------------------------------------------------------------------------------


def test_back_faces_take_bfc0_with_two_sided_lighting(tmp_path: Path) -> None:
    size = (64, 64)
    facing_away = [{"rotate": [180.0, 0.0, 1.0, 0.0], "mesh": {"kind": "grid", "nx": 2,
                                                               "ny": 2, "size": 1.0}}]
    two = pass_through_scene(tmp_path, objects=facing_away, light_model={"two_sided": True},
                             render={"size": list(size)})
    one = pass_through_scene(tmp_path, objects=facing_away, render={"size": list(size)})
    img_two, img_one = render_scene(two).image, render_scene(one).image
    centre = (slice(24, 40), slice(24, 40))
    assert (img_two[centre] == [0, 255, 0]).all()  # o[BFC0]
    assert (img_one[centre] == [255, 0, 0]).all()  # one-sided: o[COL0] on both sides
    front = pass_through_scene(tmp_path, objects=[{"mesh": facing_away[0]["mesh"]}],
                               light_model={"two_sided": True}, render={"size": list(size)})
    assert (render_scene(front).image[centre] == [255, 0, 0]).all()
    # Lines have no back: a wire frame of the back-facing grid is o[COL0].
    wire = render_scene(two, shading="wire").image
    drawn = np.any(wire > 0, axis=2)
    assert drawn.any() and (wire[drawn][:, 1] == 0).all()


def test_colours_are_clamped_to_0_1(tmp_path: Path) -> None:
    s = pass_through_scene(tmp_path, attributes={"COL0": [2.0, -1.0, 0.5, 1.0],
                                                 "COL1": [0.0, 0.0, 0.0, 1.0]},
                           mesh={"kind": "grid", "nx": 1, "ny": 1, "size": 1.0},
                           render={"size": [32, 32]})
    pixel = render_scene(s).image[16, 16].tolist()
    assert pixel[0] == 255 and pixel[1] == 0 and abs(pixel[2] - 128) <= 1


def test_depth_test_keeps_the_nearest_surface() -> None:
    size = (64, 64)
    near = np.array([[-1, -1, -0.5, 1], [1, -1, -0.5, 1], [0, 1, -0.5, 1]], np.float32)
    far = near.copy()
    far[:, 2] = 0.5
    red = np.tile([1.0, 0.0, 0.0, 1.0], (3, 1))
    blue = np.tile([0.0, 0.0, 1.0, 1.0], (3, 1))
    tri = np.array([[0, 1, 2]])
    for order in ([(near, red), (far, blue)], [(far, blue), (near, red)]):
        img = rasterize([DrawItem(h, c, tri) for h, c in order], size)
        assert img[40, 32].tolist() == [255, 0, 0]


def test_wire_frame_draws_outlines_only() -> None:
    scene = load_scene(SCENES / "lecture.toml").resized((200, 200))
    filled = render_scene(scene).image
    wire = render_scene(scene, shading="wire").image
    bg = tuple(round(x * 255) for x in scene.render.background[:3])
    c_fill, c_wire = coverage(filled, bg), coverage(wire, bg)
    assert 0.1 * c_fill < c_wire < 0.9 * c_fill
    on = np.any(wire != np.array(bg, np.uint8), axis=2)
    inside = np.any(filled != np.array(bg, np.uint8), axis=2)
    near = inside.copy()  # the disc grown by one pixel: a line may reach half a pixel out
    for axis in (0, 1):
        for step in (-1, 1):
            near |= np.roll(inside, step, axis=axis)
    assert (on <= near).all()  # every line lies on the sphere's disc
    assert (on & ~inside).mean() < 0.01


def test_multisampling_smooths_edges_only() -> None:
    scene = load_scene(SCENES / "lecture.toml").resized((128, 128))
    plain = render_scene(scene, samples=0).image.astype(int)
    ms = render_scene(scene, samples=4).image.astype(int)
    differ = np.any(plain != ms, axis=2)
    assert 0 < differ.mean() < 0.1


# --------------------------------------------------------------------------------------------
# vpasm render
# --------------------------------------------------------------------------------------------


def test_cli_render_writes_the_picture_atomically(tmp_path: Path,
                                                  capsys: pytest.CaptureFixture[str]) -> None:
    from vpasm.cli.main import main

    out = tmp_path / "sphere.png"
    assert main(["render", str(SCENES / "lecture.toml"), "-o", str(out), "--size", "96x64",
                 "--shading", "flat"]) == 0
    assert "wrote" in capsys.readouterr().out
    with Image.open(out) as im:
        assert im.size == (96, 64) and im.mode == "RGB"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["sphere.png"]  # no temporary left

    cmp = tmp_path / "cmp.png"
    assert main(["render", str(SCENES / "lecture.toml"), "-o", str(cmp), "--size", "80x60",
                 "--compare"]) == 0
    text = capsys.readouterr().out
    assert "simd vs gl: max pixel difference" in text
    with Image.open(cmp) as im:
        assert im.size == (240, 60)
    # Wrong output names are refused before anything is drawn.
    assert main(["render", str(SCENES / "lecture.toml"), "-o", str(tmp_path / "x.jpg")]) == 1
    assert main(["render", str(SCENES / "lecture.toml"), "-o",
                 str(tmp_path / "nope" / "x.png")]) == 1
    err = capsys.readouterr().err
    assert "name it *.png" in err and "no such folder" in err
    with pytest.raises(SystemExit):
        main(["render", str(SCENES / "lecture.toml"), "-o", str(out), "--size", "96by64"])


def test_position_invariant_programs_are_placed_by_the_fixed_function_transform(
        tmp_path: Path) -> None:
    """NV_vertex_program1_1's NV_position_invariant: o[HPOS] = P M v[OPOS], on every
    backend; the picture has the lecture program's silhouette."""
    (tmp_path / "inv.vp").write_text("!!VP1.1\nOPTION NV_position_invariant;\n"
                                     "MOV o[COL0], v[NRML];\nEND\n")
    common = {"mesh": {"kind": "tetra_sphere", "depth": 3}, "render": {"size": [96, 96]},
              "camera": {"eye": [0.0, 1.0, 4.0]}}
    inv = scene_from_dict({"program": "inv.vp", "layout": "none",
                           "attributes": {"OPOS": "position", "NRML": "normal"},
                           "outputs": ["HPOS", "COL0"], **common}, "inv.toml", tmp_path)
    lit = scene_from_dict({"program": LECTURE, "layout": "lecture", **common}, "lit.toml",
                          tmp_path)
    simd, gl = render_scene(inv).image, render_scene(inv, backend="gl").image
    assert np.abs(simd.astype(int) - gl.astype(int)).max() <= 1
    silhouette = np.any(render_scene(lit).image > 0, axis=2)
    assert (np.any(simd > 0, axis=2) == silhouette).mean() > 0.995
