"""``vpasm tradeoff``: what each backend x policy x tier costs and how wrong it is, for one
program and its inputs (`vpasm.verify.tradeoff`)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from rich.console import Console
from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn
from rich.table import Table

from .._io import write_atomic
from ..asm.errors import InputError
from .common import EXIT_FAIL, EXIT_OK, print_table, read_program
from .run import constants_said, parse_attributes, parse_constants, refuse_state_program

#: Random vertices the errors of a program are measured on, without --attr or --sample.
DEFAULT_SAMPLE = 4096


def _workload(args: argparse.Namespace) -> Any:
    from ..scene.files import SCENES
    from ..verify import tradeoff as tr
    from ..verify.crosscheck import random_inputs
    from .scene import load_scene_arg

    outputs = [o.strip() for part in args.outputs or [] for o in part.split(",") if o.strip()]
    target = args.target
    builtin = not Path(target).exists() and (SCENES / f"{target}.toml").is_file()
    if target.endswith(".toml") or builtin:
        if args.attr or args.const or args.constants or args.sample is not None:
            raise InputError("--attr/--const/--constants/--sample go with a program; a scene "
                             "has its own inputs")
        return tr.scene_workload(load_scene_arg(target), outputs or None)
    program = read_program(target)
    refuse_state_program(program, "tradeoff")
    if args.attr and args.sample is not None:
        raise InputError("--sample draws random vertices; with --attr the errors are measured "
                         "over the vertices given")
    sample = DEFAULT_SAMPLE if args.sample is None else args.sample
    # Constants the user does not give stay random (the draw the run without --const makes,
    # seed 0), with --attr too; only --constants fixes every row.
    drawn = random_inputs(program, sample, 0, extremes=False)[1]
    constants = parse_constants(args.constants, args.const, base=drawn)
    args.constants_said = constants_said(args.constants, args.const,
                                         "random (normal, scale 2, seed 0)")
    return tr.program_workload(program, target, parse_attributes(args.attr), constants,
                               outputs or None, sample)


def cmd_tradeoff(args: argparse.Namespace, out: Console) -> int:
    from ..verify import tradeoff as tr

    if args.vertices is not None and args.vertices < 1:
        raise InputError(f"--vertices {args.vertices}: measure at least 1 vertex")
    if args.runs < 1:
        raise InputError(f"--runs {args.runs}: time at least 1 run")
    for path, suffix in ((args.plot, ".png"), (args.json, ".json"), (args.markdown, ".md")):
        if path and Path(path).is_dir():
            raise InputError(f"{path} is a folder")
        if path and suffix == ".png" and Path(path).suffix.lower() != ".png":
            raise InputError(f"--plot {path!r}: the plot is a PNG; name it *.png")
    work = _workload(args)
    columns = [TextColumn("{task.description}"), BarColumn(), TextColumn("{task.completed}/"
               "{task.total}"), TimeElapsedColumn()]
    err = Console(stderr=True)
    with Progress(*columns, console=err, transient=True, disable=args.quiet) as progress:
        task = progress.add_task("measuring", total=None)
        done = [0]

        def note(what: str, total: int) -> None:
            progress.update(task, description=what, completed=done[0], total=total)
            if not err.is_terminal and not args.quiet:
                # Piped (a log, CI): no bar is drawn, so a line per step says it is alive.
                print(f"measuring {done[0] + 1}/{total}: {what}", file=sys.stderr, flush=True)
            done[0] += 1

        report = tr.measure(work, vertices=args.vertices or (1 << 18), runs=args.runs,
                            threads=args.threads, progress=note)
    table = Table(title=f"{report.program}: outputs {', '.join(report.outputs)}; "
                  f"{report.vertices} vertices timed, errors against exact over "
                  f"{report.sample}")
    for h in tr.HEADERS:
        table.add_column(h, justify="left" if h in ("combination", "worst output") else "right")
    for row, r in zip(tr.table_rows(report), report.rows, strict=True):
        table.add_row(*row, style=None if r.inside else "red")
    print_table(out, table)
    if getattr(args, "constants_said", None):
        out.print(args.constants_said, markup=False)
    q = report.requirement
    if q is not None:
        out.print(f"requested outputs need {q.instructions}/{q.instructions_total} instructions,"
                  f" {q.components}/{q.components_total} components, {q.steps} plan steps "
                  f"(all outputs: {q.steps_all}); speedup over all outputs {q.speedup:.2f}x")
    counts = {e.combination.label: e.nonfinite for e in report.extremes}
    kinds = sorted({tuple(sorted(v.items())) for v in counts.values()})
    out.print(f"extreme inputs ({report.extreme_vertices} vertices): " + "; ".join(
        ", ".join(f"{k} {n}" for k, n in kind) + " non-finite: " + ", ".join(
            label for label, v in counts.items() if tuple(sorted(v.items())) == kind)
        for kind in kinds))
    if report.disagreements:
        out.print("combinations disagree on finiteness at: " + ", ".join(
            f"{k} {v} vertices" for k, v in report.disagreements.items()))
    for name, why in report.unavailable.items():
        out.print(f"not measured: {name} ({why})")
    if args.json:
        write_atomic(args.json, tr.to_json(report).encode())
    if args.markdown:
        write_atomic(args.markdown, tr.markdown(report).encode())
    if args.plot:
        tr.plot(report, args.plot)
    for d in report.defects:
        out.print(f"[red]DEFECT[/red] {d}")
    return EXIT_FAIL if report.defects else EXIT_OK


def add_commands(sub: argparse._SubParsersAction) -> None:
    """Register ``tradeoff``."""
    t = sub.add_parser("tradeoff", help="speed against accuracy for every backend, policy "
                       "and tier, on one program or scene")
    t.add_argument("target", metavar="SCENE_OR_PROGRAM",
                   help="a scene (.toml, or a built-in name such as 'lecture'), or a "
                   "program (.vp, or a built-in name such as 'lecture_lighting'); vpasm list "
                   "names them all")
    t.add_argument("--vertices", type=int, metavar="N",
                   help="vertices per timed run (the inputs tiled; default 262144)")
    t.add_argument("--sample", type=int, metavar="N",
                   help=f"random vertices to measure errors on, for a program without --attr "
                   f"(default {DEFAULT_SAMPLE})")
    t.add_argument("--runs", type=int, default=5, metavar="K", help="timed runs per row")
    t.add_argument("--threads", type=int, metavar="T",
                   help="the multi-threaded rows' threads (default: every usable CPU)")
    t.add_argument("--outputs", action="append", metavar="NAMES")
    t.add_argument("--attr", action="append", metavar="NAME=VALUE")
    t.add_argument("--const", action="append", metavar="c[N]=x,y,z,w")
    t.add_argument("--constants", metavar="FILE.npy")
    t.add_argument("--json", metavar="FILE", help="every number, and the machine")
    t.add_argument("--markdown", metavar="FILE")
    t.add_argument("--plot", metavar="FILE.png", help="the Pareto plot")
    t.add_argument("-q", "--quiet", action="store_true", help="no progress bar")
    t.set_defaults(func=cmd_tradeoff)
