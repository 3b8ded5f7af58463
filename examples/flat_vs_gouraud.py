"""Flat versus Gouraud shading: the lecture's tetrahedron-subdivision sphere at two
tessellation depths, each drawn with flat shading (one colour per triangle, its provoking
vertex's, as glShadeModel(GL_FLAT)) and with smooth (Gouraud) shading, lit per vertex by
programs/lecture_lighting.vp. At depth 2 the flat sphere is visibly faceted and even the
Gouraud one shows its polygonal silhouette; at depth 4 the Gouraud sphere looks round.

Run: ``python examples/flat_vs_gouraud.py [OUT_DIR]`` (default out/, or $VPASM_OUT_DIR);
writes OUT_DIR/flat_vs_gouraud.png (rows: depth 2, depth 4; columns: flat, smooth).
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

from vpasm.scene.files import SCENES, scene_from_dict
from vpasm.scene.render import grid, label, render_scene, write_png

ROOT = Path(__file__).resolve().parent.parent
DEPTHS = (2, 4)
PANEL = 320


def output_dir(argv: list[str]) -> Path:
    """OUT_DIR from the command line, else $VPASM_OUT_DIR, else out/ (created)."""
    out = Path(argv[1] if len(argv) > 1 else os.environ.get("VPASM_OUT_DIR", ROOT / "out"))
    out.mkdir(parents=True, exist_ok=True)
    return out


def sphere_scene(depth: int, shading: str) -> dict[str, object]:
    """One lit sphere: a white light, a grey material, a perspective camera."""
    return {
        "name": f"depth {depth}, {shading}",
        "program": "../../programs/lecture_lighting.vp",
        "layout": "lecture",
        "mesh": {"kind": "tetra_sphere", "depth": depth},
        "camera": {"eye": [0.0, 0.0, 3.2], "fovy": 45.0, "near": 1.0, "far": 10.0},
        "light": {"direction": [1.0, 2.0, 3.0]},
        "material": {"ambient": 1.0, "diffuse": 0.7, "specular": 0.5, "shininess": 30.0},
        "light_model": {"ambient": 0.2},
        "render": {"size": [PANEL, PANEL], "background": [0.12, 0.12, 0.14],
                   "shading": shading, "samples": 4},
    }


def main(argv: list[str]) -> int:
    rows = []
    for depth in DEPTHS:
        panels = []
        for shading in ("flat", "smooth"):
            scene = scene_from_dict(sphere_scene(depth, shading), "flat_vs_gouraud", SCENES)
            triangles = scene.objects[0].mesh.triangle_count
            image = render_scene(scene).image
            panels.append(label(image, f"depth {depth} ({triangles} triangles), {shading}"))
        rows.append(panels)
    picture = grid(rows, gap=4, fill=40)
    target = output_dir(argv) / "flat_vs_gouraud.png"
    write_png(target, picture)
    print(f"wrote {target} ({picture.shape[1]}x{picture.shape[0]})")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
