"""``vpasm run``, ``vpasm trace`` and ``vpasm crosscheck``: run a program from the command line.

Inputs follow the API's rules (spec/ISA.md §11); a file named on the command line that cannot
be read exits 2 like any other usage mistake, a wrong value in it 1. ``--json`` is strict JSON
(`json_text`: NaN and infinities as strings)."""

from __future__ import annotations

import argparse
import contextlib
import io
import os
import re
import sys
import time
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from rich.console import Console
from rich.progress import (
    BarColumn,
    Progress,
    ProgressColumn,
    TextColumn,
    TimeRemainingColumn,
)
from rich.table import Table
from rich.text import Text

from .._io import json_text
from ..asm.errors import InputError
from ..asm.isa import OUTPUT_NAMES
from ..sim.runtime import (
    attribute_index,
    check_memory,
    constants_array,
    memory_needed,
    numbers,
    prepare,
    run,
)
from ..sim.tracing import check_finite, trace
from .common import UsageError, print_table, rate_text, read_program

#: Seconds to wait for a --dask scheduler before saying it cannot be reached.
DASK_CONNECT_TIMEOUT = 10

_CONST = re.compile(r"^\s*(?:c\[\s*(\d+)\s*\]|(\d+))\s*=\s*(.+)$")


def _numbers(text: str, what: str) -> list[float]:
    try:
        values = [float(x) for x in text.split(",")]
    except ValueError:
        raise InputError(f"{what}: {text!r} is not a comma-separated list of numbers") from None
    if not 1 <= len(values) <= 4:
        raise InputError(f"{what}: expected 1 to 4 numbers, got {len(values)}")
    numbers(values, what)  # the API's rules: a finite value beyond float32 is refused
    return values


_NPY_MAGIC, _ZIP_MAGIC = b"\x93NUMPY", b"PK\x03\x04"


def load_array(path: str, what: str) -> np.ndarray:
    """A .npy file of numbers. A file that cannot be read is a `UsageError` (exit 2, like a
    missing program); a file that is not a plain .npy array of numbers an `InputError`."""
    p = Path(path)
    try:
        with p.open("rb") as f:
            head = f.read(len(_NPY_MAGIC))
    except OSError as exc:
        if p.is_dir():
            raise UsageError(f"{what}: {path!r} is a folder, not a .npy file") from None
        if isinstance(exc, FileNotFoundError):
            raise UsageError(f"{what}: no such file {path!r}") from None
        raise UsageError(f"{what}: cannot read {path!r}: {exc.strerror or exc}") from None
    if head.startswith(_ZIP_MAGIC):
        raise InputError(f"{what}: {path!r} is an .npz archive; give one .npy array")
    if head != _NPY_MAGIC:
        # np.load would try it as a pickle and talk about allow_pickle: say what it is not.
        raise InputError(f"{what}: {path!r} is not a .npy file (it does not start with NumPy's "
                         "header); save the array with numpy.save, e.g. np.save('x.npy', "
                         "np.loadtxt('x.csv', delimiter=','))")
    try:
        data = np.load(p, allow_pickle=False)
    except ValueError as exc:
        if "pickle" in str(exc):  # an object array: .npy stores those as pickles
            raise InputError(f"{what}: {path!r} holds Python objects, not numbers") from None
        raise InputError(f"{what}: cannot read {path!r} as a .npy array ({exc})") from None
    except OSError as exc:
        raise InputError(f"{what}: cannot read {path!r} as a .npy array ({exc})") from None
    if data.dtype.kind not in "fiu":
        raise InputError(f"{what}: {path!r} holds {data.dtype} values, not numbers")
    return data


def parse_attributes(items: list[str] | None, mapped: bool = False) -> dict[int, Any]:
    """``--attr NAME=FILE.npy`` or ``NAME=x,y,z,w``: {register: array}. With ``mapped`` (a
    run into a folder) a .npy file stays a file, read a chunk of rows at a time."""
    from ..sim.stream import NpyFile

    out: dict[int, Any] = {}
    for item in items or []:
        name, sep, value = item.partition("=")
        if not sep:
            raise InputError(f"--attr {item!r}: write NAME=FILE.npy or NAME=x,y,z,w")
        index = attribute_index(name)
        if index in out:
            raise InputError(f"--attr {name}: given twice")
        if value.endswith(".npy") or Path(value).exists():
            if not mapped:
                out[index] = load_array(value, f"--attr {name}")
            elif Path(value).is_file():
                out[index] = NpyFile.open(value, f"--attr {name}")
            else:
                raise UsageError(f"--attr {name}: no such file {value!r}")
        else:
            out[index] = np.array(_numbers(value, f"--attr {name}"))
    return out


def parse_constants(table: str | None, items: list[str] | None,
                    base: np.ndarray | None = None) -> np.ndarray:
    """The (96, 4) program parameters: ``--constants FILE.npy`` (all 96 rows, the API's
    rule), then each ``--const c[N]=x,y,z,w`` over it. Without ``--constants`` the table
    starts as ``base`` (the random draw of a command that measures over random inputs), else
    zeros as in the API (§2.14.1.2). NaN and ±Inf are taken, like the API takes them
    (spec/ISA.md §11)."""
    consts = np.zeros((96, 4)) if base is None else np.array(base, dtype=np.float64)
    if table:
        consts = constants_array(load_array(table, "--constants"), f"--constants {table}")
    for item in items or []:
        m = _CONST.match(item)
        if not m:
            raise InputError(f"--const {item!r}: write 'c[N]=x,y,z,w'")
        index = int(m.group(1) or m.group(2))
        if index > 95:
            raise InputError(f"--const {item!r}: program parameters are c[0] to c[95]")
        values = _numbers(m.group(3), f"--const c[{index}]")
        # The whole row, as the API's {index: values} gives it: the components not written
        # are 0, not what the table held there.
        consts[index] = 0.0
        consts[index, : len(values)] = values
    return consts


def constants_said(table: str | None, items: list[str] | None, rest: str) -> str:
    """The line a command that draws random constants prints to say where its constants came
    from: all from ``--constants``, or the ``--const`` rows and ``rest`` for the others."""
    if table:
        given = f" then {len(items)} --const row{'s' if len(items) != 1 else ''}" if items else ""
        return f"constants: {table}{given}"
    rows = sorted({int(m.group(1) or m.group(2)) for m in map(_CONST.match, items or []) if m})
    if not rows:
        return f"constants: {rest} (--constants FILE.npy or --const c[N]=... fixes them)"
    named = ", ".join(f"c[{r}]" for r in rows)
    return (f"constants: {named} from --const, the other {96 - len(rows)} {rest} "
            "(--constants FILE.npy fixes them all)")


def _column_stats(a: np.ndarray) -> tuple[list[Any], list[Any]]:
    """Per-component min and max ignoring NaN: NaN where a component is NaN at every vertex,
    None (JSON null) where there are no vertices. No All-NaN warning: it is an answer."""
    if not a.shape[0]:
        return [None] * a.shape[1], [None] * a.shape[1]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        return np.nanmin(a, 0).tolist(), np.nanmax(a, 0).tolist()


def cmd_run(args: argparse.Namespace, out: Console) -> int:
    from .._io import write_atomic

    if args.chunk is not None and args.chunk < 1:
        raise InputError(f"--chunk {args.chunk}: a chunk is at least 1 vertex")
    target = _scene_target(args)
    program = target.program if target else read_program(args.file)
    if program.is_state_program:
        return _run_state(args, out, program)
    if args.out and _is_folder(args.out):
        return _run_to_folder(args, out, program, target)
    if args.chunk is not None:
        raise InputError("--chunk can only go with --out FOLDER (a run into .npy files)")
    if args.overwrite and not args.out:
        raise InputError("--overwrite can only go with --out (an .npz archive or a folder)")
    if args.out:
        archive = Path(args.out)
        if archive.suffix != ".npz":
            raise InputError(f"--out {args.out!r}: the output is an .npz archive or a folder "
                             "(a name without a suffix)")
        if archive.is_dir():
            raise InputError(f"--out {args.out!r} is a folder")
        if not archive.resolve().parent.is_dir():
            raise InputError(f"--out {args.out!r}: no such folder")
        _refuse_replacing(args, [Path(args.out)])
    attributes = target.attributes if target else parse_attributes(args.attr)
    constants = target.constants if target else parse_constants(args.constants, args.const)
    outputs, options = _run_options(args)
    # The run checks its own memory; the archive is built in memory and then written (two
    # more copies of the outputs): refuse before running what could not be written.
    inputs = prepare(program, attributes, constants, outputs, args.numerics, args.vertices)
    needed = memory_needed(inputs, args.backend)
    if args.out:
        needed += 2 * memory_needed(inputs, "simd")
    check_memory(needed, f"{inputs.n} vertices on {args.backend}"
                 + (f" written to {args.out}" if args.out else ""))
    if args.check_finite:
        report = check_finite(program, attributes, constants, outputs, args.numerics,
                              args.backend, args.vertices, **options)
        results = report.outputs
    elif args.dask:
        with _dask_client(args.dask) as client:
            from ..sim.api import run as run_lazily

            lazy = run_lazily(program, {k: _as_dask(v) for k, v in attributes.items()},
                              constants, outputs, args.numerics, args.backend, args.vertices,
                              **options)
            results = dict(zip(lazy, client.compute(list(lazy.values()), sync=True),
                               strict=True))
        report = None
    else:
        results = run(program, attributes, constants, outputs, args.numerics, args.backend,
                      args.vertices, **options)
        report = None
    if args.out:
        buf = io.BytesIO()
        np.savez(buf, **results)
        write_atomic(args.out, buf.getvalue())
    if args.json:
        doc: dict[str, Any] = {}
        for name, a in results.items():
            lo, hi = _column_stats(a)
            doc[name] = {"shape": list(a.shape), "min": lo, "max": hi}
        if report is not None:
            doc["non_finite"] = report.counts
        print(json_text(doc))
    else:
        n = next(iter(results.values())).shape[0] if results else 0
        table = Table(title=f"{target.label if target else args.file}: {n} vertices, "
                            f"numerics {args.numerics}, backend {args.backend}")
        for col in ("output", "min (x y z w)", "max (x y z w)", "vertex 0"):
            table.add_column(col)
        def fmt(v: Any) -> str:
            return " ".join("-" if x is None else f"{x:.6g}" for x in v)

        for name, a in results.items():
            lo, hi = _column_stats(a)
            table.add_row(name, fmt(lo), fmt(hi), fmt(a[0]) if n else "-")
        print_table(out, table)
        if args.out:
            out.print(f"wrote {args.out}")
        if report is not None:
            out.print(report.summary())
    return 1 if report is not None and not report.ok else 0


#: The ``vpasm run`` options that shape a run over vertices; a state program runs once.
_VERTEX_ONLY = (("outputs", "--outputs"), ("vertices", "--vertices"), ("threads", "--threads"),
                ("jit", "--jit"), ("check_finite", "--check-finite"), ("dask", "--dask"),
                ("chunk", "--chunk"))


def _state_v0(items: list[str] | None) -> Any:
    """v[0] of a state program's run from ``--attr v[0]=x,y,z,w`` (the one attribute it can
    read, §2.14.4); (0, 0, 0, 1) when not given."""
    attributes = parse_attributes(items)
    for index, value in attributes.items():
        if index != 0:
            raise InputError(f"--attr v[{index}]: a vertex state program reads only v[0]")
        if np.ndim(value) != 1:
            raise InputError("--attr v[0]: a state program runs once; give one vector "
                             "x,y,z,w, not per-vertex data")
    return attributes.get(0, (0.0, 0.0, 0.0, 1.0))


def _run_state(args: argparse.Namespace, out: Console, program: Any) -> int:
    """``vpasm run STATE.vp``: run a vertex state program once (§2.14.4 ExecuteProgramNV) and
    print the program parameters it writes, before and after; ``--out FILE.npy`` writes the
    new (96, 4) table."""
    from .._io import write_atomic
    from ..asm.analysis import usage
    from ..sim.runtime import run_state_program

    given = [flag for name, flag in _VERTEX_ONLY if getattr(args, name, None)]
    if args.backend != "simd":
        given.append("--backend")
    if given:
        raise InputError(f"{', '.join(given)}: a vertex state program runs once over c[], "
                         "not over vertices")
    if args.out and Path(args.out).suffix != ".npy":
        raise InputError(f"--out {args.out!r}: a state program's result is the (96, 4) table "
                         "of program parameters; name it *.npy")
    if args.out:
        _refuse_replacing(args, [Path(args.out)])
    v0 = _state_v0(args.attr)
    before = parse_constants(args.constants, args.const)
    after = run_state_program(program, before, v0, args.numerics)
    written = sorted(usage(program).params_written)
    if args.out:
        buf = io.BytesIO()
        np.save(buf, np.asarray(after))
        write_atomic(args.out, buf.getvalue())
    if args.json:
        print(json_text({"state_program": True, "numerics": args.numerics,
                         "v0": np.asarray(v0, dtype=np.float64).tolist(),
                         "written": {f"c[{i}]": {"before": before[i], "after": after[i]}
                                     for i in written},
                         "constants": after}))
        return 0
    table = Table(title=f"{args.file}: state program, numerics {args.numerics}; the program "
                        "parameters it writes")

    def fmt(v: Any) -> str:
        return " ".join(f"{float(x):.9g}" for x in v)

    for col in ("register", "before (x y z w)", "after (x y z w)"):
        table.add_column(col)
    for i in written:
        table.add_row(f"c[{i}]", fmt(before[i]), fmt(after[i]))
    print_table(out, table)
    if args.out:
        out.print(f"wrote {args.out} (all 96 program parameters after the run)", markup=False)
    return 0


def refuse_state_program(program: Any, command: str) -> None:
    """tradeoff and crosscheck measure runs over many vertices: say what to do with a state
    program instead of the API's advice."""
    if program.is_state_program:
        raise InputError(f"{command} measures vertex programs over many vertices; a vertex "
                         "state program (!!VSP1.0) runs once: 'vpasm run STATE.vp --const "
                         "c[N]=...' prints the c[] it writes, 'vpasm trace STATE.vp' each step")


@dataclass(frozen=True)
class _SceneTarget:
    """A scene named where a program goes (``vpasm run lecture``): its program over one of
    its objects, with that object's mesh data and the constants the scene gives it."""

    program: Any
    attributes: dict[Any, Any]
    constants: np.ndarray
    label: str


def _scene_target(args: argparse.Namespace) -> _SceneTarget | None:
    """The scene ``args.file`` names (a .toml file, or a built-in scene's name where no such
    file or built-in program is), or None for a program file."""
    from .common import builtin_program, builtin_scene
    from .scene import load_scene_arg

    name = args.file
    if not (name.endswith(".toml") or (builtin_scene(name) and not builtin_program(name))):
        return None
    if args.attr or args.const or args.constants:
        raise InputError("--attr/--const/--constants go with a program; a scene gives its own "
                         "inputs (its mesh and its layout's constants)")
    scene = load_scene_arg(name)
    k = getattr(args, "object", None) or 1
    if not 1 <= k <= len(scene.objects):
        raise InputError(f"--object {k}: {name} has {len(scene.objects)} object"
                         f"{'s' if len(scene.objects) != 1 else ''} (1 to "
                         f"{len(scene.objects)})")
    obj = scene.objects[k - 1]
    which = (f", object {k} of {len(scene.objects)} ({obj.name})" if len(scene.objects) > 1
             else "")
    return _SceneTarget(scene.program, scene.vertex_attributes(obj), scene.constants(obj),
                        f"{name} (scene: {scene.program_name.rsplit('/', 1)[-1]}{which})")


def _run_options(args: argparse.Namespace) -> tuple[list[str] | None, dict[str, Any]]:
    """The outputs asked for (``--outputs``, comma lists, repeatable) and the executor options
    (``--threads``, ``--jit``) of a ``vpasm run``."""
    outputs = [o for part in args.outputs for o in part.split(",")] if args.outputs else None
    options: dict[str, Any] = {}
    if args.threads is not None:
        options["threads"] = args.threads
    if args.jit:
        options["jit"] = args.jit
    return outputs, options


def _refuse_replacing(args: argparse.Namespace, paths: list[Path]) -> None:
    """The one rule of ``--out``, for an archive and a folder alike: what is already there is
    replaced only with ``--overwrite``."""
    taken = [str(p) for p in paths if p.exists() or p.is_symlink()]
    if taken and not args.overwrite:
        raise InputError(f"--out {args.out}: would replace {', '.join(taken)}; add "
                         "--overwrite to replace "
                         + ("it" if len(taken) == 1 else "them"))


def _is_folder(name: str) -> bool:
    """Whether ``--out NAME`` means a folder of .npy files: an existing folder, a name ending
    in a separator, or a name without a suffix."""
    p = Path(name)
    return name.endswith(("/", os.sep)) or (p.is_dir() and p.suffix != ".npz") or not p.suffix


def _dask_client(address: str) -> Any:
    from ..sim.stream import dask_cluster

    if address == "local":
        import logging

        # A LocalCluster this command starts and stops: its nanny's shutdown notes ("worker
        # process still alive after 4.0 seconds, killing") are about our own workers going
        # away, not news for the user, and they break the terminal's lines.
        logging.getLogger("distributed.nanny").setLevel(logging.ERROR)
    return dask_cluster(address, timeout=DASK_CONNECT_TIMEOUT)


def _as_dask(value: Any) -> Any:
    """Per-vertex data as a Dask array of 8 row chunks (tasks for every worker); a current
    value as it is."""
    import dask.array as da

    a = np.asarray(value)
    return da.from_array(a, chunks=(max(1, -(-len(a) // 8)), -1)) if a.ndim == 2 else value


class _Rate(ProgressColumn):
    """Vertices per second so far."""

    def render(self, task: Any) -> Text:
        return Text(rate_text(task.speed) if task.speed else "")


class _Count(ProgressColumn):
    """Vertices done of the total (the rate beside it says "vertices"). The total is None
    until the run has checked its inputs and knows it: rich's format columns cannot format
    None, so this one says what it knows."""

    def render(self, task: Any) -> Text:
        done = f"{int(task.completed):,}"
        return Text(f"{done}/{int(task.total):,}" if task.total is not None else done)


class _PipedProgress:
    """Progress for a run whose standard error is not a terminal (a log, a pipe): a plain line
    every `every` seconds, so that a slow run still says it is alive without the terminal's
    redrawn bar."""

    def __init__(self, what: str, every: float = 10.0) -> None:
        self.what, self.every = what, every
        self.started = self.last = time.perf_counter()

    def __call__(self, done: int, total: int) -> None:
        now = time.perf_counter()
        if now - self.last < self.every or done >= total:
            return
        self.last = now
        rate = done / (now - self.started) if now > self.started else 0.0
        print(f"{self.what}: {done:,}/{total:,} vertices ({100 * done / max(total, 1):.0f} %), "
              f"{rate_text(rate)}", file=sys.stderr, flush=True)


def _run_to_folder(args: argparse.Namespace, out: Console, program: Any,
                   target: _SceneTarget | None = None) -> int:
    from ..sim.stream import NpyFile, run_to

    if args.check_finite:
        raise InputError("--check-finite runs in memory; it does not go with --out FOLDER")
    attributes = target.attributes if target else parse_attributes(args.attr, mapped=True)
    constants = target.constants if target else parse_constants(args.constants, args.const)
    outputs, options = _run_options(args)
    # The files the run will write, named before it starts (run_to refuses them too, in the
    # API's words): the outputs asked for, or every one the program writes.
    written = prepare(program, None, None, outputs, args.numerics, 1).outputs
    _refuse_replacing(args, [Path(args.out) / f"{OUTPUT_NAMES[o]}.npy" for o in written])
    columns = [TextColumn("{task.description}"), BarColumn(bar_width=20), _Count(),
               _Rate(), TimeRemainingColumn()]
    err = Console(stderr=True)
    started = time.perf_counter()
    with contextlib.ExitStack() as stack:
        client = stack.enter_context(_dask_client(args.dask)) if args.dask else None
        progress = stack.enter_context(Progress(*columns, console=err, transient=True,
                                                disable=not err.is_terminal))
        task = progress.add_task("running", total=None)
        piped = _PipedProgress(f"running {args.file}")

        def note(done: int, total: int) -> None:
            if err.is_terminal:
                progress.update(task, completed=done, total=total)
            else:
                piped(done, total)

        paths = run_to(args.out, program, attributes, constants, outputs, args.numerics,
                       args.backend, args.vertices, chunk=args.chunk, overwrite=args.overwrite,
                       client=client, progress=note, **options)
    seconds = time.perf_counter() - started
    shapes = {name: NpyFile.open(path).shape for name, path in paths.items()}
    n = next(iter(shapes.values()))[0] if shapes else 0
    if args.json:
        print(json_text({name: {"path": str(paths[name]), "shape": list(shape)}
                         for name, shape in shapes.items()}))
    else:
        for name, path in paths.items():
            out.print(f"wrote {path} {shapes[name]}")
        out.print(f"{n} vertices in {seconds:.2f} s ({rate_text(n / seconds)})")
    return 0


def cmd_trace(args: argparse.Namespace, out: Console) -> int:
    target = _scene_target(args)
    program = target.program if target else read_program(args.file)
    if program.is_state_program:
        from ..sim.tracing import trace_state_program

        if args.slice:
            raise InputError("--slice follows outputs; a state program writes program "
                             "parameters, and every line it runs feeds them")

        steps = trace_state_program(program, parse_constants(args.constants, args.const),
                                    _state_v0(args.attr), args.numerics)
        return _print_trace(args, out, program, steps, "its one run (a state program)")
    attributes = dict(target.attributes) if target else parse_attributes(args.attr)
    per_vertex = False
    for k, v in list(attributes.items()):
        if np.ndim(v) == 2:  # per-vertex data: pick the vertex asked for
            if not 0 <= args.vertex < len(v):
                raise InputError(f"--vertex {args.vertex}: v[{k}] has {len(v)} vertices")
            attributes[k] = np.asarray(v[args.vertex])
            per_vertex = True
    constants = target.constants if target else parse_constants(args.constants, args.const)
    steps = trace(program, attributes, constants, args.numerics)
    # Which vertex: its number where the data is per vertex, else the one the values give.
    which = f"vertex {args.vertex}" if per_vertex else "the one vertex --attr gives"
    if target:
        which = f"{target.label}, {which}"
    return _print_trace(args, out, program, steps, which)


def _print_trace(args: argparse.Namespace, out: Console, program: Any, steps: list[Any],
                 which: str) -> int:
    """The trace table (or --json) of ``steps``; ``which`` names the vertex traced."""
    feeds = _contributing(program, args.slice)
    if args.json:
        print(json_text([{**s.as_dict(), "contributes": m} for s, m in zip(steps, feeds,
                                                                           strict=True)]))
        return 0
    what = (", ".join(args.slice) if args.slice else
            "the c[] it writes" if program.is_state_program else "the outputs it writes")
    table = Table(title=f"{args.file}, {which} (numerics {args.numerics}; * = feeds {what})")
    for col in ("", "line", "instruction", "operands (after swizzle, negation)", "result",
                "mask", "changed"):
        table.add_column(col, overflow="fold")

    def vec(v: Any) -> str:
        return str(v) if isinstance(v, int) else "(" + ", ".join(f"{x:.6g}" for x in v) + ")"

    for s, m in zip(steps, feeds, strict=True):
        changed = "\n".join(f"{k}: {vec(a)} -> {vec(b)}" for k, (a, b) in s.changed.items())
        table.add_row(f"*.{m}" if m else "", str(s.line), s.text,
                      "\n".join(vec(o) for o in s.operands), vec(s.result), s.mask,
                      changed or "-")
    print_table(out, table)
    return 0


def _contributing(program: Any, targets: list[str] | None) -> list[str]:
    """Per instruction, the components of its result that feed ``targets`` (o[NAME].xyzw,
    repeatable; default every output the program writes): ancestry, as `vpasm info --slice`."""
    from ..asm.analysis import live_masks
    from ..asm.slicing import parse_target, slice_masks

    if program.is_state_program:  # its results are c[] writes: every instruction counts
        return live_masks(program)
    if not targets:
        return live_masks(program)
    wanted: dict[int, str] = {}
    for text in targets:
        index, comps = parse_target(text)
        wanted[index] = "".join(c for c in "xyzw" if c in wanted.get(index, "") + comps)
    return slice_masks(program, wanted)


_FILE_HELP = ("a .vp program (- for standard input), a built-in program's name "
              "(lecture_lighting; see vpasm list), or a scene (SCENE.toml, or a built-in "
              "scene's name such as lecture): its program over its mesh and constants")
_CONST_HELP = ("program parameter c[N] = x,y,z,w (1 to 4 numbers: the rest of the row is 0; "
               "repeatable; over --constants if given)")


def _inputs(p: argparse.ArgumentParser, json_help: str, const_rest: str,
            numerics: bool = True) -> None:
    """The arguments run, trace and crosscheck share: what to run and on what."""
    from ..sim.numerics import NAMES

    p.add_argument("file", metavar="FILE", help=_FILE_HELP)
    p.add_argument("--attr", action="append", metavar="NAME=VALUE",
                   help="v[NAME] (OPOS, NRML, 3, v[3]...) from FILE.npy ((n, k) per-vertex "
                   "data; (k,) one value) or x,y,z,w (one value for every vertex); repeatable")
    p.add_argument("--const", action="append", metavar="c[N]=x,y,z,w",
                   help=f"{_CONST_HELP}; {const_rest}")
    p.add_argument("--constants", metavar="FILE.npy",
                   help="all 96 program parameters, a (96, 4) array")
    p.add_argument("--object", type=int, metavar="K",
                   help="with a scene of several objects: which one (1 = the first, default)")
    if numerics:
        p.add_argument("--numerics", choices=NAMES, default=NAMES[0],
                       help=f"the arithmetic (default {NAMES[0]}): {', '.join(NAMES)}")
    p.add_argument("--json", action="store_true", help=json_help)


def add_commands(sub: argparse._SubParsersAction) -> None:
    def common(p: argparse.ArgumentParser) -> None:
        json_help = ("print JSON instead of the table: per output its shape, min and max"
                     if p.prog.endswith(" run") else
                     "print JSON instead of the table: one object per instruction (operands, "
                     "result, mask, changed registers, the components that feed the slice)")
        _inputs(p, json_help, "the others are 0 (§2.14.1.2)")

    r = sub.add_parser("run", help="run a program over every vertex")
    common(r)
    r.add_argument("--out", metavar="FILE.npz|FOLDER",
                   help="write the outputs (atomically): an .npz archive, or a folder "
                   "(a name without a suffix) of NAME.npy files written chunk by chunk, with "
                   ".npy attributes memory-mapped, in bounded memory")
    r.add_argument("--overwrite", action="store_true",
                   help="replace what --out names if it is already there (the archive, or "
                   "the folder's NAME.npy files); without it the run refuses")
    r.add_argument("--chunk", type=int, metavar="N",
                   help="vertices per chunk of a run into a folder (default: 64 MiB of data)")
    r.add_argument("--dask", metavar="ADDRESS|local",
                   help="run on a dask.distributed cluster: a scheduler's address, or 'local' "
                   "for a cluster of this machine's cores (pip install vpasm[dask])")
    r.add_argument("--outputs", action="append", metavar="NAMES",
                   help="compute only these outputs (e.g. HPOS,COL0)")
    r.add_argument("--backend", choices=("simd", "reference", "gl"), default="simd",
                   help="the executor (default simd; reference is the definition, gl runs the "
                   "GLSL translation on OpenGL)")
    r.add_argument("--vertices", type=int, metavar="N",
                   help="vertex count when every attribute is a single value")
    r.add_argument("--threads", type=int, metavar="T",
                   help="simd: threads to share the vertices (default: every usable CPU)")
    r.add_argument("--jit", choices=("auto", "always", "never"),
                   help="simd under fast: the compiled kernel tier (default auto: once a "
                        "program is hot; always pays numba's compile on the first run)")
    r.add_argument("--check-finite", action="store_true",
                   help="count Inf/NaN outputs and trace the first one (exit 1 if any)")
    r.set_defaults(func=cmd_run)
    t = sub.add_parser("trace", help="trace one vertex instruction by instruction")
    common(t)
    t.add_argument("--vertex", type=int, default=0, metavar="I",
                   help="which vertex of per-vertex data (.npy attributes or a scene's mesh) "
                   "to trace (default 0)")
    t.add_argument("--slice", action="append", metavar="o[NAME].xyzw",
                   help="mark the lines that feed this output component (repeatable; default: "
                   "every output the program writes)")
    t.set_defaults(func=cmd_trace)
    add_crosscheck(sub)


__all__ = ["add_commands"]


def cmd_crosscheck(args: argparse.Namespace, out: Console) -> int:
    from ..verify.crosscheck import UNBOUNDED, crosscheck

    target = _scene_target(args)
    program = target.program if target else read_program(args.file)
    refuse_state_program(program, "crosscheck")
    # Only what is given is fixed: without --attr the attributes are random (--vertices of
    # them) even when --const or --constants fix the parameters. A scene gives both.
    attributes = parse_attributes(args.attr) if args.attr else None
    # --const sets its rows over the random draw the check makes without it (the same seed),
    # never over zeros; --constants fixes the whole table.
    constants = None
    if args.const or args.constants:
        from ..verify.crosscheck import random_inputs

        drawn = random_inputs(program, args.vertices, args.seed, args.extremes)[1]
        constants = parse_constants(args.constants, args.const, base=drawn)
    if target:
        attributes, constants = target.attributes, target.constants
    report = crosscheck(program, attributes, constants, n=args.vertices, seed=args.seed,
                        extremes=args.extremes, name=args.file)
    if args.json:
        print(json_text(report.as_dict()))
        return 0 if report.ok else 1
    for side in report.sides:
        table = Table(title=f"{args.file}: simd vs gl, numerics {side.numerics}, "
                            f"{report.n} vertices")
        for col in ("output", "max |diff|", "max ulp", "beyond tolerance", "tolerance (max)",
                    "unbounded"):
            table.add_column(col, justify="right")
        for o in side.outputs:
            table.add_row(o.name, f"{o.max_abs:.3g}", str(o.max_ulp),
                          f"[red]{o.beyond}[/red]" if o.beyond else "0",
                          f"{o.tolerance:.3g}", str(o.unbounded))
        print_table(out, table)
        if side.worst_vertex is not None:
            out.print(f"worst vertex {side.worst_vertex} ({side.worst_output}, "
                      f"{side.ratio:.3g} of its tolerance)")
            if side.parting:
                out.print(f"  first instruction where the sides part: {side.parting}")
            if side.inputs:  # under its own table: each side has its own worst vertex
                out.print("  its inputs: " + "; ".join(
                    f"{k} = ({', '.join(f'{x:.9g}' for x in v)})"
                    for k, v in side.inputs.items()))
    unbounded = max((o.unbounded for side in report.sides for o in side.outputs), default=0)
    if unbounded:
        out.print(f"unbounded (up to {unbounded} of {report.n} vertices): {UNBOUNDED}",
                  markup=False)
    out.print(f"inputs: {target.label}" if target else constants_said(
        args.constants, args.const,
        f"random (seed {args.seed}{', extremes' if args.extremes else ''})"), markup=False)
    judged = " at every vertex judged" if unbounded else ""
    out.print(f"[green]within tolerance{judged}[/green]" if report.ok else
              f"[red]beyond tolerance{judged}[/red]")
    return 0 if report.ok else 1


def add_crosscheck(sub: argparse._SubParsersAction) -> None:
    c = sub.add_parser("crosscheck", help="compare the simd executor with GL (llvmpipe)",
                       description="Run the program on the simd executor and as GLSL on "
                       "OpenGL, under spec and fast, and compare each output vertex by vertex "
                       "with the tolerance the spec's precision rules allow.")
    _inputs(c, "print the report as JSON (per side and output: max difference, ulps, "
            "vertices beyond tolerance, unbounded vertices)",
            "the others stay random (the draw made without --const)", numerics=False)
    c.add_argument("--vertices", type=int, default=4096, metavar="N",
                   help="random vertices where --attr gives no per-vertex data (default 4096)")
    c.add_argument("--seed", type=int, default=0, metavar="S",
                   help="the random inputs' seed (default 0)")
    c.add_argument("--extremes", action="store_true",
                   help="random inputs include ±0, denormals, ±FLT_MAX, ±Inf, NaN")
    c.set_defaults(func=cmd_crosscheck)
