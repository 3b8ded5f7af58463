"""The SphereShading.c picture of lecture 6: the tetrahedron-subdivision sphere drawn with
constant shading, as a wire frame and with interpolative (Gouraud) shading, side by side as the
demo's glTranslatef calls place them, lit per vertex by programs/lecture_lighting.vp.

Run: ``python examples/sphere_shading.py [OUT_DIR]`` (default out/, or $VPASM_OUT_DIR); writes
OUT_DIR/sphere_shading.png. The scene is examples/scenes/sphere_shading.toml.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

from vpasm.scene.render import render_sphere_shading

ROOT = Path(__file__).resolve().parent.parent


def output_dir(argv: list[str]) -> Path:
    """OUT_DIR from the command line, else $VPASM_OUT_DIR, else out/ (created)."""
    out = Path(argv[1] if len(argv) > 1 else os.environ.get("VPASM_OUT_DIR", ROOT / "out"))
    out.mkdir(parents=True, exist_ok=True)
    return out


def main(argv: list[str]) -> int:
    print(render_sphere_shading(output_dir(argv) / "sphere_shading.png"))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
