"""``vpasm tradeoff``: what each backend x policy x tier costs and how wrong it is, for one
program and its inputs (`vpasm.verify.tradeoff`): in ulps and the spec's envelope, and for a
scene in its own pixels, colour levels and depth units; ``--require`` names the fastest row a
scene's requirements allow."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from rich.console import Console
from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn
from rich.table import Table

from .._io import json_text, write_atomic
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
    from ..sim import numerics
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
    # Every request is checked before minutes of measuring.
    requirements = tr.parse_requirements(args.require) if args.require else None
    if args.plot_metric is not None and args.plot_metric not in tr.PLOT_METRICS:
        raise InputError(f"--plot-metric {args.plot_metric!r}: choose one of "
                         + ", ".join(tr.PLOT_METRICS))
    machine = numerics.MACHINE if args.machine is None else (
        None if args.machine == "none" else args.machine)
    if machine is not None and machine not in numerics.NAMES:
        raise InputError(f"--machine {machine!r}: not a numerics policy; choose one of "
                         + ", ".join(numerics.NAMES) + " (or none)")
    work = _workload(args)
    if requirements is not None and work.scene is None:
        raise InputError(f"--require: {args.target} is a program, not a scene; the scene "
                         "metrics need a scene's render settings")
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
                            threads=args.threads, progress=note, machine_policy=machine)
    table = Table(title=f"{report.program}: outputs {', '.join(report.outputs)}; "
                  f"{report.vertices} vertices timed, errors against exact over "
                  f"{report.sample}")
    # A narrow terminal keeps every number whole: the two columns the JSON and Markdown also
    # hold make way (said under the table) rather than every cell being cut to an ellipsis.
    narrow = {"max abs", "vertices differing"} if out.width < 110 else set()
    keep = [k for k, h in enumerate(tr.HEADERS) if h not in narrow]
    for k in keep:
        h = tr.HEADERS[k]
        table.add_column(h, justify="left" if h in ("combination", "worst output") else "right",
                         no_wrap=h == "combination", overflow="fold")
    for row, r in zip(tr.table_rows(report), report.rows, strict=True):
        table.add_row(*(row[k] for k in keep), style=None if r.inside else "red")
    print_table(out, table)
    if getattr(args, "constants_said", None):
        out.print(args.constants_said, markup=False)
    if narrow:
        out.print("(max abs and vertices differing: --markdown, --json or a wider terminal)")
    for against_machine in (False, True):
        cells = tr.scene_rows(report, against_machine)
        if not cells or (against_machine and report.machine_policy is None):
            continue
        scene = Table(title=tr.scene_title(report, against_machine))
        for h in tr.SCENE_HEADERS:
            scene.add_column(h, justify="left" if h == "combination" else "right",
                             no_wrap=h == "combination", overflow="fold")
        for row in cells:
            scene.add_row(*row)
        print_table(out, scene)
        out.print("pixels: pixels changed; levels: the largest change of one channel there "
                  "(8-bit); px: vertex position error in pixels; depth: 24-bit depth-buffer "
                  "units; colour: vertex colour error in 8-bit levels")
    lines = tr.consumed_lines(report)
    if lines:
        out.print("the picture consumes: " + "; ".join(lines))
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
    effects = tr.extreme_lines(report)
    if effects:
        out.print("what the extreme inputs' vertices do to a picture:")
        for line in effects:
            out.print(f"  {line}")
    for name, why in report.unavailable.items():
        out.print(f"not measured: {name} ({why})")
    choice, refused = None, None
    try:  # a requirement nothing here can judge is said after the files are written
        choice = tr.choose(report, requirements) if requirements is not None else None
    except InputError as exc:
        refused = exc
    if args.json:
        doc = report.as_dict()
        if choice is not None:
            doc["choice"] = choice.as_dict()
        write_atomic(args.json, json_text(doc).encode())
    if args.markdown:
        write_atomic(args.markdown, tr.markdown(report).encode())
    if args.plot:
        tr.plot(report, args.plot, args.plot_metric)
    for d in report.defects:
        out.print(f"[red]DEFECT[/red] {d}")
    if refused is not None:
        raise refused
    status = EXIT_FAIL if report.defects else EXIT_OK
    if choice is not None:
        if choice.chosen is None:
            print(f"vpasm: {choice.summary()}", file=sys.stderr)
            return EXIT_FAIL
        out.print(choice.summary())
        for line in choice.details():
            out.print(f"  {line}")
    return status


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
    t.add_argument("--require", action="append", metavar="METRIC<=LIMIT",
                   help="a scene's requirement, such as pixels=0, levels<=1, subpixel<=1/16, "
                   "depth-ulp<=1 (comma-separated or repeated; machine-METRIC against the "
                   "machine's policy): name the fastest row meeting every one, exit 1 if none")
    t.add_argument("--machine", metavar="POLICY",
                   help="the policy the machine columns compare with (default: the one that "
                   "models the hardware, where there is one; 'none': no machine columns)")
    t.add_argument("--json", metavar="FILE", help="every number, and the machine")
    t.add_argument("--markdown", metavar="FILE")
    t.add_argument("--plot", metavar="FILE.png", help="throughput against a scene metric, "
                   "and against the spec's envelope used")
    t.add_argument("--plot-metric", metavar="METRIC",
                   help="the plot's accuracy axis: pixels (a scene's default), levels, "
                   "subpixel, depth-ulp, machine-..., or ulp (a program's default)")
    t.add_argument("-q", "--quiet", action="store_true", help="no progress bar")
    t.set_defaults(func=cmd_tradeoff)
