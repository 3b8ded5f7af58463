"""``vpasm render``, ``vpasm validate-lighting`` and ``vpasm layouts``: scene files from the
command line (`add_commands` registers them on vpasm's sub-command parser; ``python -m
vpasm.cli.scene ...`` runs them on their own). A scene file that cannot be read exits 2, like
a program file; a mistake in it 1."""

from __future__ import annotations

import argparse
import re
from typing import Any

from rich.console import Console

from ..asm.errors import InputError
from .common import UsageError
from .run import json_text

_SIZE = re.compile(r"^\s*(\d+)\s*[xX]\s*(\d+)\s*$")


def parse_size(text: str) -> tuple[int, int]:
    """``WxH`` -> (W, H), each 1..MAX_PICTURE_SIDE pixels, as [render].size (an argparse
    ``type``)."""
    from ..scene.files import MAX_PICTURE_SIDE

    m = _SIZE.match(text)
    if not m or not all(1 <= int(g) <= MAX_PICTURE_SIDE for g in m.groups()):
        raise argparse.ArgumentTypeError(f"{text!r}: write the size as WIDTHxHEIGHT, e.g. "
                                         f"640x480 (1 to {MAX_PICTURE_SIDE} pixels each)")
    return int(m.group(1)), int(m.group(2))


def parse_samples(text: str) -> int:
    """``--samples``: 0 (no multisampling) or a power of two up to 16, the values a scene's
    ``[render].samples`` takes (an argparse ``type``; what the GL offers is checked when
    drawing)."""
    try:
        n = int(text)
    except ValueError:
        n = -1
    if not 0 <= n <= 16 or n & (n - 1):
        raise argparse.ArgumentTypeError(f"{text!r}: samples per pixel are 0 (none) or a "
                                         "power of two up to 16 (1, 2, 4, 8, 16)")
    return n


def _load_scene(path: str) -> Any:
    """The scene at ``path``; a file that cannot be read is a `UsageError` (exit 2)."""
    from ..scene.files import SceneError, load_scene

    try:
        return load_scene(path)
    except SceneError as exc:
        # load_scene's own "cannot read" (the file itself, not one it names) comes from OSError.
        if isinstance(exc.__context__, OSError) and str(exc).startswith(f"{path}: cannot read"):
            raise UsageError(str(exc)) from None
        raise


def _check_png(path: str, what: str) -> None:
    from pathlib import Path

    p = Path(path)
    if p.suffix.lower() != ".png":
        raise InputError(f"{what} {path!r}: the picture is a PNG; name it *.png")
    if not p.resolve().parent.is_dir():
        raise InputError(f"{what} {path!r}: no such folder {str(p.parent)!r}")
    if p.is_dir():
        raise InputError(f"{what} {path!r} is a folder")


def cmd_render(args: argparse.Namespace, out: Console) -> int:
    from ..scene.render import compare_backends, render_scene, write_png

    _check_png(args.output, "-o")
    scene = _load_scene(args.scene)
    if args.size:
        scene = scene.resized(args.size)
    w, h = scene.render.size
    vertices = sum(o.mesh.vertex_count for o in scene.objects)
    if args.compare:
        other = "gl" if args.backend != "gl" else "simd"
        comparison = compare_backends(scene, args.backend, other, numerics=args.numerics,
                                      shading=args.shading)
        write_png(args.output, comparison.image())
        print(f"wrote {args.output}: {args.backend} | {other} | difference x16 "
                  f"({3 * w}x{h}, {vertices} vertices, numerics {args.numerics})")
        print(comparison.summary())
        return 0
    result = render_scene(scene, backend=args.backend, numerics=args.numerics,
                          shading=args.shading, samples=args.samples)
    write_png(args.output, result.image)
    print(f"wrote {args.output} ({w}x{h}, {len(scene.objects)} object"
              f"{'s' if len(scene.objects) != 1 else ''}, {vertices} vertices through "
              f"{scene.program_name} on {args.backend}, numerics {args.numerics})")
    return 0


def cmd_validate_lighting(args: argparse.Namespace, out: Console) -> int:
    from ..scene.render import error_image, write_png
    from ..verify.lighting import validate_lighting

    if args.error_image:
        _check_png(args.error_image, "--error-image")
    scene = _load_scene(args.scene)
    report = validate_lighting(scene, args.backend, args.numerics)
    if args.error_image:
        write_png(args.error_image, error_image(scene, report))
    if args.json:
        w = report.worst
        doc: dict[str, Any] = {
            "scene": report.scene, "program": report.program, "backend": report.backend,
            "numerics": report.numerics, "vertices": report.vertices, "passed": report.passed,
            "failing": report.failing, "max_error": report.max_error,
            "mean_error": report.mean_error, "max_tolerance": report.max_tolerance,
            "worst": {k: getattr(w, k) for k in w.__dataclass_fields__},
        }
        print(json_text(doc))
    else:
        print(report.summary())
        if args.error_image:
            print(f"wrote {args.error_image} (error / tolerance: blue 0 .. yellow 1, red "
                  "beyond, magenta beyond 10)")
    return 0 if report.passed else 1


def cmd_layouts(args: argparse.Namespace, out: Console) -> int:
    from ..scene.layouts import LAYOUTS

    names = args.names or list(LAYOUTS)
    for name in names:
        if name not in LAYOUTS:
            raise InputError(f"no layout {name!r}; layouts: {', '.join(LAYOUTS)}")
    print("\n\n".join(LAYOUTS[n].describe() for n in names))
    return 0


def add_commands(sub: argparse._SubParsersAction) -> None:
    """Register ``render``, ``validate-lighting`` and ``layouts``."""
    r = sub.add_parser("render", help="draw a scene file: the program is the vertex stage, "
                       "OpenGL rasterizes")
    r.add_argument("scene", metavar="SCENE.toml")
    r.add_argument("-o", "--output", required=True, metavar="OUT.png",
                   help="the picture (written atomically)")
    r.add_argument("--shading", choices=("smooth", "flat", "wire"),
                   help="override every object's shading")
    r.add_argument("--size", type=parse_size, metavar="WxH", help="picture size in pixels")
    r.add_argument("--backend", choices=("simd", "reference", "gl"), default="simd",
                   help="the executor that runs the vertex program (default simd)")
    r.add_argument("--numerics", choices=("spec", "fast", "exact"), default="spec")
    r.add_argument("--samples", type=parse_samples, metavar="N",
                   help="multisampling: 0 (none) or 1, 2, 4, 8, 16 samples per pixel "
                   "(default: the scene's [render].samples)")
    r.add_argument("--compare", action="store_true",
                   help="also render with the gl backend; OUT.png gets both pictures and "
                   "their difference, and the max pixel difference is printed")
    r.set_defaults(func=cmd_render)
    v = sub.add_parser("validate-lighting", help="compare a scene program's colours with the "
                       "OpenGL lighting equation in float64 (exit 1 beyond tolerance)")
    v.add_argument("scene", metavar="SCENE.toml")
    v.add_argument("--backend", choices=("simd", "reference", "gl"), default="simd")
    v.add_argument("--numerics", choices=("spec", "fast", "exact"), default="spec")
    v.add_argument("--error-image", metavar="PATH.png",
                   help="write the per-vertex error over tolerance in false colour")
    v.add_argument("--json", action="store_true")
    v.set_defaults(func=cmd_validate_lighting)
    la = sub.add_parser("layouts", help="the c[] layouts a scene can name")
    la.add_argument("names", nargs="*", metavar="NAME")
    la.set_defaults(func=cmd_layouts)


__all__ = ["add_commands", "parse_samples", "parse_size"]
