"""The lecture's lighting applet: its spheres under one point light, with its parameters
k_a = 0.5, k_d = 0.7, k_s = 0.7, I_a = 0.5, I_l = 2.0, n_s = 5, in four panels: ambient only,
ambient + diffuse, ambient + diffuse + specular, and all three with the 1/d^2 light
attenuation. Each panel is the built-in one-light program (builtin:gl_light) run by vpasm and
checked against the OpenGL lighting equation before it is drawn.

Run: ``python examples/lighting_applet.py [OUT_DIR]`` (default out/, or $VPASM_OUT_DIR); writes
OUT_DIR/lighting_applet.png (2 x 2 panels). The scene is examples/scenes/lighting_applet.toml.
"""

from __future__ import annotations

import copy
import os
import sys
import tomllib
from pathlib import Path

from vpasm.scene.files import SCENES, scene_from_dict
from vpasm.scene.render import grid, label, render_scene, write_png
from vpasm.verify.lighting import validate_lighting

ROOT = Path(__file__).resolve().parent.parent

#: (title, [lecture] switches) of each panel, left to right, top to bottom.
PANELS: list[tuple[str, dict[str, bool]]] = [
    ("ambient", {"ambient": True, "diffuse": False, "specular": False, "attenuation": False}),
    ("+ diffuse", {"ambient": True, "diffuse": True, "specular": False, "attenuation": False}),
    ("+ specular", {"ambient": True, "diffuse": True, "specular": True, "attenuation": False}),
    ("+ attenuation 1/d^2", {"ambient": True, "diffuse": True, "specular": True,
                             "attenuation": True}),
]


def output_dir(argv: list[str]) -> Path:
    """OUT_DIR from the command line, else $VPASM_OUT_DIR, else out/ (created)."""
    out = Path(argv[1] if len(argv) > 1 else os.environ.get("VPASM_OUT_DIR", ROOT / "out"))
    out.mkdir(parents=True, exist_ok=True)
    return out


def main(argv: list[str]) -> int:
    path = SCENES / "lighting_applet.toml"
    base = tomllib.loads(path.read_text())
    images = []
    for title, switches in PANELS:
        data = copy.deepcopy(base)
        data["lecture"].update(switches)
        scene = scene_from_dict(data, f"{path.name} ({title})", SCENES)
        report = validate_lighting(scene)
        print(f"{title:22s} lighting validation: max error {report.max_error:.2g} "
              f"(tolerance up to {report.max_tolerance:.2g}): "
              f"{'pass' if report.passed else 'FAIL'}")
        assert report.passed, report.summary()
        images.append(label(render_scene(scene).image, title))
    picture = grid([images[:2], images[2:]], gap=4, fill=40)
    target = output_dir(argv) / "lighting_applet.png"
    write_png(target, picture)
    print(f"wrote {target} ({picture.shape[1]}x{picture.shape[0]})")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
