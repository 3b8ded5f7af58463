"""``vpasm render``, ``vpasm validate-lighting`` and ``vpasm layouts``: scene files from the
command line (`add_commands` registers them on vpasm's sub-command parser; ``python -m
vpasm.cli.scene ...`` runs them on their own). A scene file that cannot be read exits 2, like
a program file; a mistake in it 1."""

from __future__ import annotations

import argparse
import re
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from rich.console import Console
from rich.table import Table

from .._io import json_text
from ..asm.errors import InputError
from ..sim import policies
from .common import UsageError, print_table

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


def load_scene_arg(path: str, load: Callable[[str], Any] | None = None) -> Any:
    """The scene at ``path`` (or ``load(path)``, which reads it); a file that cannot be read
    is a `UsageError` (exit 2)."""
    from ..scene.files import SceneError, load_scene

    try:
        return (load or load_scene)(path)
    except SceneError as exc:
        # load_scene's own "cannot read" (the file itself, not one it names) comes from OSError.
        if isinstance(exc.__context__, OSError) and str(exc).startswith(f"{path}: cannot read"):
            raise UsageError(str(exc)) from None
        raise


def shown_program(given: str, scene: Any) -> str:
    """How a message names a scene's program: as the scene file writes it, except that a
    shipped program (a built-in scene's, whose path is inside the installed package) is named
    by its name, ``lecture_lighting.vp (built-in)``."""
    from .._io import shipped
    from .common import builtin_scene

    name = scene.program_name
    if name.startswith("builtin:"):
        return name
    try:
        path = (Path(builtin_scene(given) or given).parent / name).resolve()
        if path.is_relative_to(shipped("programs").resolve()):
            return f"{path.name} (built-in)"
    except (OSError, ValueError):
        pass
    return name


def _scene_help(what: str) -> str:
    """The help of a SCENE argument: what it takes, and the built-in scenes' names."""
    from .common import builtin_scenes

    return f"{what}, or a built-in scene: {', '.join(builtin_scenes())} (vpasm list)"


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
    scene = load_scene_arg(args.scene)
    if args.size:
        scene = scene.resized(args.size)
    w, h = scene.render.size
    vertices = sum(o.mesh.vertex_count for o in scene.objects)
    if args.compare == "mesa":
        from ..verify.lighting import compare_with_mesa

        comparison = compare_with_mesa(scene, args.backend, args.numerics,
                                       shading=args.shading)
        write_png(args.output, comparison.image())
        print(f"wrote {args.output}: program | GL fixed function (Mesa) | difference x16 "
              f"({3 * w}x{h}, {vertices} vertices through {scene.program_name} on "
              f"{args.backend}, numerics {args.numerics})")
        print(comparison.summary())
        return 0
    if args.compare:
        other = "gl" if args.backend != "gl" else "simd"
        comparison = compare_backends(scene, args.backend, other, numerics=args.numerics,
                                      shading=args.shading)
        write_png(args.output, _labelled(comparison, scene, args.numerics))
        print(f"wrote {args.output}: {args.backend} | {other} | difference x16 "
                  f"({3 * w}x{h}, {vertices} vertices, numerics {args.numerics})")
        print(comparison.summary())
        return 0
    result = render_scene(scene, backend=args.backend, numerics=args.numerics,
                          shading=args.shading, samples=args.samples)
    write_png(args.output, result.image)
    print(f"wrote {args.output} ({w}x{h}, {len(scene.objects)} object"
              f"{'s' if len(scene.objects) != 1 else ''}, {vertices} vertices through "
              f"{shown_program(args.scene, scene)} on {args.backend}, numerics "
              f"{args.numerics})")
    note = _colourless(scene)
    if note:
        print(note)
    return 0


def _labelled(comparison: Any, scene: Any, numerics: str) -> Any:
    """The comparison picture with each panel named at its top left: the two backends (and
    the policy), then the difference; the text dark on a light background, light on a dark
    one, so that it reads on any scene."""
    from ..scene.render import label, side_by_side

    light = sum(scene.render.background[:3]) / 3 > 0.5
    ink = (0, 0, 0) if light else (255, 255, 255)
    diff = comparison.image()[:, 2 * comparison.first.shape[1]:]
    first, second = comparison.backends
    return side_by_side([label(comparison.first, f"{first} ({numerics})", ink),
                         label(comparison.second, f"{second} ({numerics})", ink),
                         label(diff, "difference x16", (255, 255, 255))])


def _colourless(scene: Any) -> str | None:
    """What to say when a picture shows no colour of the program's: it writes no o[COL0], so
    every vertex is drawn black (the teaching page says the same)."""
    from ..asm.analysis import usage

    if "COL0" in usage(scene.program).outputs:
        return None
    bg = ", ".join(f"{x:g}" for x in scene.render.background[:3])
    return (f"note: {scene.program_name.rsplit('/', 1)[-1]} writes no o[COL0], so every "
            f"vertex is drawn black (0, 0, 0) on the background ({bg}): write o[COL0] to see "
            "a colour, or set [render].background to see the shape")


def parse_jobs(text: str) -> int:
    """``--jobs``: a whole number of processes, 1 or more (an argparse ``type``)."""
    try:
        n = int(text)
    except ValueError:
        n = 0
    if n < 1:
        raise argparse.ArgumentTypeError(f"{text!r}: the number of processes is a whole "
                                         "number, 1 or more")
    return n


def parse_grid(text: str) -> Any:
    """``--grid AXIS=VALUES`` -> a `vpasm.verify.sweep.GridAxis` (an argparse ``type``)."""
    from ..verify.sweep import parse_axis

    try:
        return parse_axis(text)
    except InputError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def _fmt(x: float | None) -> str:
    return "-" if x is None else f"{x:.3g}"


def _sweep_table(rows: list[Any], title: str, folder: bool) -> Table:
    table = Table(title=title, title_justify="left")
    table.add_column("#", justify="right")
    table.add_column("scene" if folder else "grid point")
    if folder:
        table.add_column("program")
    for name in ("vertices", "max error", "mean error", "max tolerance"):
        table.add_column(name, justify="right")
    table.add_column("worst: error / tolerance", justify="right")
    table.add_column("failing", justify="right")
    table.add_column("result")
    style = {"pass": "[green]PASS[/]", "fail": "[red]FAIL[/]", "error": "[red]ERROR[/]"}
    for i, r in enumerate(rows, 1):
        worst = "-" if r.worst is None else f"{r.worst.error:.3g} / {r.worst.tolerance:.3g}"
        cells = [str(i), r.name]
        if folder:
            cells.append("-" if r.program is None else r.program.rsplit("/", 1)[-1])
        cells += ["-" if r.vertices is None else str(r.vertices), _fmt(r.max_error),
                  _fmt(r.mean_error), _fmt(r.max_tolerance), worst,
                  "-" if r.failing is None else str(r.failing), style[r.status]]
        table.add_row(*cells)
    return table


def _validate_sweep(args: argparse.Namespace, out: Console) -> int:
    """A folder of scenes or a grid over one: one row per scene, one table (or --json)."""
    from ..verify.sweep import folder_points, grid_points, sweep

    folder = Path(args.scene).is_dir()
    if args.error_image:
        raise UsageError("--error-image draws one scene; not with a folder or --grid")
    if folder and args.grid:
        raise UsageError(f"--grid derives its scenes from one scene file; {args.scene} is a "
                         "folder")
    names = [a.name for a in args.grid or ()]
    for name in names:
        if names.count(name) > 1:
            raise UsageError(f"--grid: axis {name!r} is given twice; give its values once "
                             "(n_s=1,5,32)")
    if args.jobs is not None and args.dask not in (None, "local"):
        raise UsageError(f"--jobs sizes a local pool or --dask local; the cluster at "
                         f"{args.dask} has its own workers")
    if folder:
        points = folder_points(args.scene)
        what = f"{len(points)} scene{'s' if len(points) != 1 else ''} in {args.scene}"
    else:
        points = load_scene_arg(args.scene, lambda path: grid_points(path, args.grid))
        what = (f"a grid of {len(points)} point{'s' if len(points) != 1 else ''} over "
                f"{args.scene} ({' x '.join(a.name for a in args.grid)})")
    start = time.perf_counter()
    rows = sweep(points, args.backend, args.numerics, jobs=args.jobs, dask=args.dask)
    seconds = time.perf_counter() - start
    counts = {s: sum(r.status == s for r in rows) for s in ("pass", "fail", "error")}
    if args.json:
        doc: dict[str, Any] = {
            "sweep": "folder" if folder else "grid", "source": args.scene,
            "backend": args.backend, "numerics": args.numerics,
            "axes": {} if folder else {a.name: list(a.values) for a in args.grid},
            "scenes": len(rows), "passed": counts["pass"], "failed": counts["fail"],
            "errors": counts["error"], "rows": [r.as_dict() for r in rows],
        }
        print(json_text(doc))
    else:
        title = (f"lighting validation of {what}, backend {args.backend}, numerics "
                 f"{args.numerics}")
        print_table(out, _sweep_table(rows, title, folder))
        for i, r in enumerate(rows, 1):
            if r.error is not None:
                # The message names the file (or the grid point) itself.
                out.print(f"#{i}: " + r.error.replace("\n", "\n    "), markup=False)
        local = f", {args.jobs} workers" if args.jobs else ""
        runner = (f"Dask LocalCluster{local}" if args.dask == "local" else
                  f"Dask at {args.dask}" if args.dask else
                  f"{args.jobs} processes" if (args.jobs or 1) > 1 else "1 process")
        out.print(f"{counts['pass']} passed, {counts['fail']} beyond tolerance, "
                  f"{counts['error']} could not be validated, of {len(rows)}; {runner}, "
                  f"{seconds:.2f} s", markup=False)
    return 0 if counts["pass"] == len(rows) else 1


def cmd_validate_lighting(args: argparse.Namespace, out: Console) -> int:
    from ..scene.render import error_image, write_png
    from ..verify.lighting import validate_lighting, validate_lighting_both

    if args.grid or Path(args.scene).is_dir():
        if args.against != "equation":
            raise UsageError(f"--against {args.against} judges one scene file; a sweep (a "
                             "folder or --grid) is judged against the equation")
        return _validate_sweep(args, out)
    if args.jobs is not None or args.dask is not None:
        raise UsageError("--jobs and --dask share out a sweep: give a folder of scenes or "
                         "--grid")
    if args.error_image:
        _check_png(args.error_image, "--error-image")
    scene = load_scene_arg(args.scene)
    if args.against == "both":
        both = validate_lighting_both(scene, args.backend, args.numerics)
        report, result = both.mesa, both
    else:
        report = result = validate_lighting(scene, args.backend, args.numerics, args.against)
    if args.error_image:
        write_png(args.error_image, error_image(scene, report))
    if args.json:
        print(json_text(result.as_dict()))
    else:
        print(result.summary())
        if args.error_image:
            print(f"wrote {args.error_image} (error / tolerance: blue 0 .. yellow 1, red "
                  "beyond, magenta beyond 10)")
    return 0 if result.passed else 1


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
    r.add_argument("scene", metavar="SCENE.toml", help=_scene_help("a scene file"))
    r.add_argument("-o", "--output", required=True, metavar="OUT.png",
                   help="the picture (written atomically)")
    r.add_argument("--shading", choices=("smooth", "flat", "wire"),
                   help="override every object's shading")
    r.add_argument("--size", type=parse_size, metavar="WxH", help="picture size in pixels")
    r.add_argument("--backend", choices=("simd", "reference", "gl"), default="simd",
                   help="the executor that runs the vertex program (default simd)")
    r.add_argument("--numerics", choices=policies.names(), default=policies.default())
    r.add_argument("--samples", type=parse_samples, metavar="N",
                   help="multisampling: 0 (none) or 1, 2, 4, 8, 16 samples per pixel "
                   "(default: the scene's [render].samples)")
    r.add_argument("--compare", nargs="?", const="gl", choices=("gl", "mesa"),
                   help="--compare: also render with the gl backend (or simd with --backend "
                   "gl); --compare mesa: with OpenGL's own fixed-function lighting on Mesa "
                   "instead of the program. OUT.png gets both pictures and their difference "
                   "(labelled), and the max pixel difference is printed")
    r.set_defaults(func=cmd_render)
    v = sub.add_parser(
        "validate-lighting", help="compare a scene program's colours with the OpenGL lighting "
        "equation in float64 (exit 1 beyond tolerance); or sweep a folder of scenes or a grid",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        description="Compare a scene program's o[COL0] (and o[BFC0]) with the OpenGL lighting "
        "equation in float64,\neach vertex within its own float32 tolerance; exit 1 beyond "
        "it. --against mesa: with OpenGL's own\nfixed-function lighting on Mesa (within "
        "twice that tolerance; Mesa's departures from the GL spec\nare named at their "
        "vertices, not failed: spec/MESA.md); --against both: both, side by side.",
        epilog="""sweeps (one summary table, one row per scene, in order; exit 1 unless all pass):
  vpasm validate-lighting FOLDER            every *.toml in FOLDER, by name; a scene that
                                            cannot be read is an ERROR row, the rest still run
  vpasm validate-lighting SCENE.toml --grid n_s=1,5,32 --grid 'light=1,1,1;0,0,1'
                                            every combination of the axes' values (the first
                                            axis slowest), each put into SCENE.toml's TOML and
                                            read as a scene file would be
grid axes:
  n_s=V,V,...        the specular exponent: [lecture].n_s, else [material].shininess
  light=X,Y,Z;...    the direction towards an infinite light: [light].direction (replacing a
                     position), in [light].space
spreading the work (the rows are the same either way):
  --jobs N           N local processes
  --dask local       a dask.distributed LocalCluster (--jobs N workers; default one per core)
  --dask ADDRESS     the scheduler at ADDRESS (tcp://host:8786); its workers need vpasm
                     (pip install 'vpasm[dask]'), not this machine's files""")
    v.add_argument("scene", metavar="SCENE",
                   help=_scene_help("a scene file (SCENE.toml), or a folder of them to sweep"))
    v.add_argument("--backend", choices=("simd", "reference", "gl"), default="simd")
    v.add_argument("--numerics", choices=policies.names(), default=policies.default())
    v.add_argument("--against", choices=("equation", "mesa", "both"), default="equation",
                   help="the witness: vpasm's float64 lighting equation (default), OpenGL's "
                   "fixed-function pipeline on Mesa, or both (one scene file)")
    v.add_argument("--error-image", metavar="PATH.png",
                   help="write the per-vertex error over tolerance in false colour (one "
                   "scene)")
    v.add_argument("--grid", action="append", type=parse_grid, metavar="AXIS=VALUES",
                   help="sweep a grid over SCENE.toml: n_s=1,5,32 or 'light=1,1,1;0,0,1' "
                   "(repeat for more axes)")
    v.add_argument("--jobs", type=parse_jobs, metavar="N",
                   help="a sweep on N local processes (default 1), or N --dask local workers")
    v.add_argument("--dask", metavar="local|ADDRESS",
                   help="a sweep on a dask.distributed cluster: local, or a scheduler address")
    v.add_argument("--json", action="store_true")
    v.set_defaults(func=cmd_validate_lighting)
    la = sub.add_parser("layouts", help="the c[] layouts a scene can name")
    la.add_argument("names", nargs="*", metavar="NAME")
    la.set_defaults(func=cmd_layouts)


__all__ = ["add_commands", "parse_grid", "parse_jobs", "parse_samples", "parse_size"]
