"""The project's main job (``make run``): check every program in programs/; run the lecture's
lighting program over the lecture's sphere and write out/lecture_lighting.npz; render the
SphereShading picture to out/sphere_shading.png; print the lighting validation of the lecture
program against the OpenGL lighting equation; and a short speed/accuracy trade-off of the
lecture scene (`vpasm tradeoff lecture`, one thread).

The scene (documented in vpasm.scene.layouts): the SphereShading sphere (tetrahedron subdivided
6 times, 49152 vertices), a camera at (0, 0, 3) looking at the origin with a 45 degree
perspective, one infinite light towards (1, 1, 1) in eye space, and the lecture applet's
material k_a = 0.5, k_d = 0.7, k_s = 0.7, I_a = 0.5, I_l = 2, n_s = 5.
"""

from __future__ import annotations

import io
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import TypeVar

import numpy as np

from .. import check, parse, run
from .._io import SOURCE_TREE, shipped, write_atomic
from ..asm.errors import VPError
from ..scene.layouts import LectureLighting
from ..scene.meshes import tetra_sphere
from ..sim import policies
from ..sim.numerics import NAMES

_T = TypeVar("_T")

# Output next to the project in a checkout (make run); in the working folder when installed.
ROOT = SOURCE_TREE if SOURCE_TREE is not None else Path.cwd()


def check_programs() -> int:
    bad = 0
    paths = sorted(shipped("programs").glob("*.vp"))
    for path in paths:
        source = path.read_text()
        diagnostics = check(source, path.name)
        for d in diagnostics:
            print(d.render(source, path.name))
        bad += bool(diagnostics)
    print(f"checked {len(paths)} programs in programs/: {len(paths) - bad} valid")
    return bad


def lecture_lighting(out_dir: Path, depth: int = 6) -> dict[str, np.ndarray]:
    program = parse(shipped("programs", "lecture_lighting.vp").read_text(),
                    "lecture_lighting.vp")
    sphere = tetra_sphere(depth)
    scene = LectureLighting()
    constants = scene.constants()
    attrs = {"OPOS": sphere.positions, "NRML": sphere.normals}
    results: dict[str, np.ndarray] = {}
    n = sphere.positions.shape[0]
    print(f"  {n} vertices; a process's first run pays the one-off costs (imports, compiled "
          "code loaded,\n  the plan built), the later runs are the steady state (median of "
          f"{STEADY_RUNS}):")
    for numerics in NAMES:
        first, steady, results[numerics] = timed_runs(
            lambda policy=numerics: run(program, attrs, constants, numerics=policy))
        print(f"  {numerics:5s}: first run {first:.1f} ms (one-off {max(first - steady, 0):.1f}"
              f" ms), then {steady:.1f} ms a run")
    spec, exact = results[policies.default()], results[policies.reference()]
    expected = scene.expected_color(sphere.normals)
    for numerics in NAMES:
        if numerics == policies.reference():
            continue
        errs = []
        for name in ("HPOS", "COL0"):
            err = np.abs(results[numerics][name].astype(np.float64) - exact[name]).max()
            errs.append(f"o[{name}] {err:.3g}")
        print(f"  max |{numerics} - {policies.reference()}|: {', '.join(errs)}")
    col_err = np.abs(exact["COL0"][:, :3] - expected).max()
    print(f"  COL0 (exact) vs the Blinn-Phong equation in float64: max error {col_err:.3g}")
    col = np.clip(spec["COL0"][:, :3], 0, 1)
    print(f"  lit colour (clamped to [0, 1]): min {col.min():.3f}, mean {col.mean():.3f}, "
          f"max {col.max():.3f}")
    out_dir.mkdir(parents=True, exist_ok=True)
    buf = io.BytesIO()
    np.savez(buf, HPOS=spec["HPOS"], COL0=spec["COL0"], positions=sphere.positions,
             normals=sphere.normals, constants=constants.astype(np.float32))
    target = out_dir / "lecture_lighting.npz"
    write_atomic(target, buf.getvalue())
    print(f"wrote {shown(target)}")
    return spec


STEADY_RUNS = 5


def timed_runs(fn: Callable[[], _T]) -> tuple[float, float, _T]:
    """(first call's ms, median ms of the next STEADY_RUNS calls, the first call's result): the
    first one includes what a process pays once (imports, compiled code loaded, plans built),
    the median is the steady state a program run frame after frame sees."""
    t = time.perf_counter()
    result = fn()
    first = (time.perf_counter() - t) * 1e3
    times = []
    for _ in range(STEADY_RUNS):
        t = time.perf_counter()
        fn()
        times.append((time.perf_counter() - t) * 1e3)
    return first, float(np.median(times)), result


def shown(path: Path) -> str:
    """How the main job names a file it wrote: relative to the project (or the working
    folder when installed), so that every line names its file the same way."""
    return str(path.relative_to(ROOT)) if path.is_relative_to(ROOT) else str(path)


def main() -> int:
    from ..scene.render import render_sphere_shading
    from ..verify.lighting import lecture_validation_summary

    status = check_programs()
    print("lecture lighting program over the SphereShading sphere:")
    lecture_lighting(ROOT / "out")
    picture = ROOT / "out" / "sphere_shading.png"
    try:
        print(render_sphere_shading(picture, shown=shown(picture)))
    except VPError as exc:  # no OpenGL here: say so, do the rest
        print(f"could not render {shown(picture)}: {exc}")
        status = 1
    summary = lecture_validation_summary()  # its first line says what it validates
    print(summary)
    status |= tradeoff_summary()
    return 1 if status or "FAIL" in summary else 0


def tradeoff_summary() -> int:
    """`vpasm tradeoff lecture` in short: one thread, 2^17 vertices timed, 3 runs a row."""
    from rich.console import Console
    from rich.table import Table

    from ..scene.files import load_scene
    from ..verify import tradeoff as tr

    report = tr.measure(tr.scene_workload(load_scene("lecture")), vertices=1 << 17, runs=3,
                        threads=1)
    print("speed against accuracy on the lecture scene, one thread (the whole report, with "
          "errors per output,\nextreme inputs and a plot: vpasm tradeoff lecture):")
    table = Table()
    for h in ("combination", "vertices/s", "max ulp", "envelope used"):
        table.add_column(h, justify="left" if h == "combination" else "right")
    for r, cells in zip(report.rows, tr.table_rows(report), strict=True):
        table.add_row(r.combination.label, cells[1], str(r.max_ulp),
                      f"{r.envelope:.3g}" if r.inside else "outside")
    Console(width=100).print(table)
    for d in report.defects:
        print(f"DEFECT: {d}")
    return 1 if report.defects or not all(r.inside for r in report.rows) else 0


if __name__ == "__main__":
    sys.exit(main())
