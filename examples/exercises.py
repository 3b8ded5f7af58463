"""The lecture's class exercises, done as vertex programs and run with vpasm:

1. the reflection vector r = 2 (l . n) n - l for l = (-1, 1), n = (0, 1): r = (1, 1);
2. r = a - 2 (a . n^) n^ for a = (4, -2), n = (0, 3), normalizing n first: r = (4, 2);
3. the normal of a triangle p0, p1, p2 by the two-instruction cross product
   (p1 - p0) x (p2 - p0) (the right-hand rule makes it point out of a counter-clockwise
   triangle), normalized by the three-instruction DP3 / RSQ / MUL sequence, and checked as a
   dot product: n . (p - p0) = 0 for every point p of the plane; then over every triangle of a
   subdivided sphere against NumPy, and through programs/cross_product.vp and normalize.vp.

The 2-D vectors are the x and y of 3-D ones (z = 0). Every result is printed and asserted.

Run: ``python examples/exercises.py [OUT_DIR]`` (default out/, or $VPASM_OUT_DIR); writes
OUT_DIR/exercises.png, a drawing of the two reflections (l or a red, n blue, r green).
"""

from __future__ import annotations

import os
import sys
from pathlib import Path
from typing import Any

import numpy as np

import vpasm
from vpasm.scene.meshes import tetra_sphere, triangle_normals
from vpasm.scene.render import write_png

ROOT = Path(__file__).resolve().parent.parent

#: r = 2 (l . n) n - l, n of unit length. v[TEX0] = l, v[TEX1] = n; o[TEX2] = r.
REFLECT_ABOUT_NORMAL = """!!VP1.0 # r = 2 (l . n) n - l
MOV o[HPOS], v[OPOS];
MOV R0, v[TEX0];                  # l (one attribute register per instruction)
MOV R1, v[TEX1];                  # n
DP3 R2.x, R0, R1;                 # l . n
ADD R2.x, R2.x, R2.x;             # 2 (l . n)
MAD o[TEX2].xyz, R2.x, R1, -R0;   # 2 (l . n) n - l
END
"""

#: r = a - 2 (a . n^) n^, normalizing n first. v[TEX0] = a, v[TEX1] = n; o[TEX2] = r.
REFLECT_RAY = """!!VP1.0 # r = a - 2 (a . n^) n^
MOV o[HPOS], v[OPOS];
MOV R0, v[TEX0];                  # a
MOV R1, v[TEX1];                  # n
DP3 R1.w, R1, R1;                 # |n|^2     ) the three-instruction
RSQ R1.w, R1.w;                   # 1 / |n|   ) normalization
MUL R1.xyz, R1, R1.w;             # n^        )
DP3 R2.x, R0, R1;                 # a . n^
ADD R2.x, R2.x, R2.x;             # 2 (a . n^)
MAD o[TEX2].xyz, -R2.x, R1, R0;   # a - 2 (a . n^) n^
END
"""

#: The unit normal of triangle v[TEX0..2] in o[TEX3].xyz and n . (p1 - p0), n . (p2 - p0) in
#: o[TEX4].xy (both 0: the plane equation n . (p - p0) = 0).
TRIANGLE_NORMAL = """!!VP1.0 # n = normalize((p1 - p0) x (p2 - p0))
MOV o[HPOS], v[OPOS];
MOV R3, v[TEX0];                  # p0
ADD R0, v[TEX1], -R3;             # e1 = p1 - p0
ADD R1, v[TEX2], -R3;             # e2 = p2 - p0
MUL R2, R0.zxyw, R1.yzxw;         # ) the two-instruction
MAD R2, R0.yzxw, R1.zxyw, -R2;    # ) cross product e1 x e2
DP3 R2.w, R2, R2;                 # ) the three-instruction
RSQ R2.w, R2.w;                   # ) normalization
MUL R2.xyz, R2, R2.w;             # )
MOV o[TEX3], R2;
DP3 o[TEX4].x, R2, R0;            # n . (p1 - p0) = 0
DP3 o[TEX4].y, R2, R1;            # n . (p2 - p0) = 0
END
"""


def output_dir(argv: list[str]) -> Path:
    """OUT_DIR from the command line, else $VPASM_OUT_DIR, else out/ (created)."""
    out = Path(argv[1] if len(argv) > 1 else os.environ.get("VPASM_OUT_DIR", ROOT / "out"))
    out.mkdir(parents=True, exist_ok=True)
    return out


def xyz(v: tuple[float, ...]) -> np.ndarray:
    return np.array([[*v, *(0.0,) * (3 - len(v))]])


def exercise_reflections() -> tuple[np.ndarray, np.ndarray]:
    r1 = vpasm.run(REFLECT_ABOUT_NORMAL, {"TEX0": xyz((-1, 1)), "TEX1": xyz((0, 1))},
                   outputs=["TEX2"])["TEX2"][0, :2]
    print(f"1. r = 2 (l.n) n - l, l = (-1, 1), n = (0, 1): r = ({r1[0]:g}, {r1[1]:g})")
    assert np.array_equal(r1, [1.0, 1.0]), r1
    r2 = vpasm.run(REFLECT_RAY, {"TEX0": xyz((4, -2)), "TEX1": xyz((0, 3))},
                   outputs=["TEX2"])["TEX2"][0, :2]
    print(f"2. r = a - 2 (a.n^) n^, a = (4, -2), n = (0, 3): r = ({r2[0]:.7g}, {r2[1]:.7g})"
          "  (RSQ is good to 2^-22)")
    assert np.allclose(r2, [4.0, 2.0], rtol=0, atol=1e-5), r2
    return r1, r2


def exercise_triangle_normal() -> None:
    p = [(1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0)]
    out = vpasm.run(TRIANGLE_NORMAL, {"TEX0": xyz(p[0]), "TEX1": xyz(p[1]), "TEX2": xyz(p[2])},
                    outputs=["TEX3", "TEX4"])
    n, plane = out["TEX3"][0, :3], out["TEX4"][0, :2]
    print(f"3. normal of the triangle {p}: n = ({', '.join(f'{x:.7g}' for x in n)}), "
          f"n . (p1 - p0) = {plane[0]:.2g}, n . (p2 - p0) = {plane[1]:.2g}")
    assert np.allclose(n, np.full(3, 1.0 / np.sqrt(3.0)), atol=1e-6), n
    assert np.allclose(plane, 0.0, atol=1e-6), plane

    # Every triangle of the lecture's sphere at once: one "vertex" per triangle.
    sphere = tetra_sphere(3)
    corners = sphere.positions[sphere.indices]  # (T, 3 corners, 3)
    attrs: dict[int | str, Any] = {"TEX0": corners[:, 0], "TEX1": corners[:, 1],
                                   "TEX2": corners[:, 2]}
    got = vpasm.run(TRIANGLE_NORMAL, attrs, outputs=["TEX3", "TEX4"])
    expected = triangle_normals(sphere)
    err = float(np.abs(got["TEX3"][:, :3] - expected).max())
    flat = float(np.abs(got["TEX4"][:, :2]).max())
    centroids = corners.astype(np.float64).mean(axis=1)
    outward = bool((np.einsum("ij,ij->i", got["TEX3"][:, :3], centroids) > 0).all())
    print(f"   {len(expected)} triangles of tetra_sphere(3): max |n - numpy| = {err:.2g}, "
          f"max |n . (p - p0)| = {flat:.2g}, all pointing outwards: {outward}")
    assert err < 1e-6 and flat < 1e-6 and outward

    # The same with the project's programs: cross_product.vp, then normalize.vp.
    e1 = (corners[:, 1] - corners[:, 0]).astype(np.float32)
    e2 = (corners[:, 2] - corners[:, 0]).astype(np.float32)
    programs = ROOT / "programs"
    cross = vpasm.run((programs / "cross_product.vp").read_text(), {"TEX0": e1, "TEX1": e2},
                      outputs=["TEX2"])["TEX2"]
    unit = vpasm.run((programs / "normalize.vp").read_text(), {"TEX0": cross[:, :3]},
                     outputs=["TEX0"])["TEX0"][:, :3]
    err2 = float(np.abs(unit - expected).max())
    print(f"   through programs/cross_product.vp and normalize.vp: max |n - numpy| = {err2:.2g}")
    assert err2 < 1e-6


def _font(size: int) -> Any:
    from PIL import ImageFont

    try:
        return ImageFont.load_default(size=size)
    except TypeError:  # Pillow < 10.1: one small bitmap font
        return ImageFont.load_default()


def draw(r1: np.ndarray, r2: np.ndarray, size: int = 320) -> np.ndarray:
    """Two panels, one per reflection: the incoming vector (red), the normal (blue) and the
    reflection (green) drawn from the origin, on a grid of unit squares; a legend at the top
    left says which is which and a caption at the bottom which exercise it is."""
    from PIL import Image, ImageDraw

    scenes = [((-1.0, 1.0), (0.0, 1.0), tuple(r1.tolist()), 2.5, "l", "1: l = (-1, 1), n = (0, 1)"),
              ((4.0, -2.0), (0.0, 3.0), tuple(r2.tolist()), 5.5, "a", "2: a = (4, -2), n = (0, 3)")]
    font = _font(13)
    panels = []
    for incoming, normal, reflected, extent, name, caption in scenes:
        im = Image.new("RGB", (size, size), (255, 255, 255))
        d = ImageDraw.Draw(im)

        def px(v: tuple[float, ...], extent: float = extent) -> tuple[float, float]:
            return (size / 2 + v[0] * size / (2 * extent), size / 2 - v[1] * size / (2 * extent))

        for k in range(-int(extent), int(extent) + 1):
            d.line([px((k, -extent)), px((k, extent))], fill=(225, 225, 225))
            d.line([px((-extent, k)), px((extent, k))], fill=(225, 225, 225))
        d.line([px((0, -extent)), px((0, extent))], fill=(150, 150, 150))
        d.line([px((-extent, 0)), px((extent, 0))], fill=(150, 150, 150))
        for v, colour in ((incoming, (220, 0, 0)), (normal, (0, 0, 230)),
                          (reflected, (0, 170, 0))):
            d.line([px((0, 0)), px(v)], fill=colour, width=4)
            x, y = px(v)
            d.ellipse([x - 6, y - 6, x + 6, y + 6], fill=colour)
        legend = ((f"{name} (incoming)", (220, 0, 0)), ("n (normal)", (0, 0, 230)),
                  (f"r = ({reflected[0]:g}, {reflected[1]:g}) (reflection)", (0, 170, 0)))
        d.rectangle([4, 4, 190, 8 + 16 * len(legend)], fill=(255, 255, 255),
                    outline=(200, 200, 200))
        for k, (text, colour) in enumerate(legend):
            top = 8 + 16 * k
            d.rectangle([10, top + 3, 20, top + 11], fill=colour)
            d.text((26, top), text, fill=(0, 0, 0), font=font)
        d.text((8, size - 20), caption, fill=(0, 0, 0), font=font)
        panels.append(np.asarray(im))
    return np.concatenate(panels, axis=1)


def main(argv: list[str]) -> int:
    r1, r2 = exercise_reflections()
    exercise_triangle_normal()
    target = output_dir(argv) / "exercises.png"
    write_png(target, draw(r1, r2))
    print(f"wrote {target}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
