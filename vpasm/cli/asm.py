"""The assembler's commands: check, fmt, info."""

from __future__ import annotations

import argparse
import difflib
import json
import sys
from collections.abc import Sequence

from rich.console import Console
from rich.table import Table
from rich.text import Text

from .. import check, parse
from .._io import write_atomic
from ..asm import analysis, dialects, slicing
from ..asm.errors import InputError, ProgramError, escape_text, render_all
from ..asm.ir import Program
from ..asm.isa import OUTPUT_INDEX
from ..asm.printer import format_instruction, format_program
from ..asm.text import to_bytes
from .common import (
    EXIT_FAIL,
    EXIT_OK,
    EXIT_USAGE,
    STDIN,
    UsageError,
    display_name,
    read_source,
)

# ------------------------------------------------------------------------------ commands

def cmd_check(args: argparse.Namespace, out: Console) -> int:
    """Check every file; one that cannot be read is reported (one line on stderr, an entry
    with its "error" under --json) and the others are still checked."""
    reports: list[dict[str, object]] = []
    status = EXIT_OK
    if args.files.count(STDIN) > 1:
        raise UsageError("- (standard input) can be given only once")
    for path in args.files:
        name = display_name(path)
        try:
            source = read_source(path)
        except UsageError as exc:
            status = EXIT_USAGE
            reports.append({"file": name, "valid": False, "error_position": -1,
                            "error": str(exc), "diagnostics": []})
            print(f"vpasm: error: {exc}", file=sys.stderr)
            continue
        diagnostics = check(source, name, getattr(args, "dialect", None))
        errors = [d for d in diagnostics if d.severity == "error"]
        if errors:
            status = max(status, EXIT_FAIL)
        reports.append({"file": name, "valid": not errors,
                        "error_position": errors[0].offset if errors else -1,
                        "diagnostics": [d.as_dict() for d in diagnostics]})
        if not args.json:
            if diagnostics:
                print(render_all(diagnostics, source, name))
            if not errors and not args.quiet:
                print(f"{escape_text(name)}: ok")
    if args.json:
        print(json.dumps(reports, indent=2))
    return status


def _load(path: str, dialect: str | None = None) -> tuple[str, Program | None]:
    """(the text, the program or None after printing its diagnostics to stderr; a warning,
    which only the other dialects have, is printed and the program loads)."""
    source = read_source(path)
    try:
        program = parse(source, display_name(path), dialect)
    except ProgramError as exc:
        print(exc.render(), file=sys.stderr)
        return source, None
    warnings = [d for d in check(source, display_name(path), dialect)
                if d.severity != "error"] if program.dialect != "vp" else []
    if warnings:
        print(render_all(warnings, source, display_name(path)), file=sys.stderr)
    return source, program


def cmd_fmt(args: argparse.Namespace, out: Console) -> int:
    if args.in_place and args.file == STDIN:
        raise UsageError("fmt -i rewrites a file; standard input (-) has none to rewrite")
    source, program = _load(args.file, getattr(args, "dialect", None))
    if program is None:
        return EXIT_FAIL
    text = _formatted(program, args)
    if args.check:
        if text == source:
            return EXIT_OK
        name = display_name(args.file)
        sys.stderr.writelines(difflib.unified_diff(
            source.splitlines(keepends=True), text.splitlines(keepends=True),
            name, f"{name} (canonical)"))
        return EXIT_FAIL
    if args.in_place:
        if text != source:
            write_atomic(args.file, to_bytes(text))
        return EXIT_OK
    # The program's own bytes (a comment that is not UTF-8 stays as it was).
    sys.stdout.flush()
    sys.stdout.buffer.write(to_bytes(text))
    sys.stdout.buffer.flush()
    return EXIT_OK


def cmd_fmt_files(args: argparse.Namespace, out: Console) -> int:
    """``fmt`` over every FILE given, as ``check`` takes many: with --check or -i each file on
    its own (exit 1 if any is not canonical or not valid); printing takes one program."""
    files = list(args.file)
    if len(files) > 1 and not (args.check or args.in_place):
        raise UsageError("fmt prints one program; give --check or -i to format several files")
    status = EXIT_OK
    for name in files:
        status = max(status, cmd_fmt(argparse.Namespace(**{**vars(args), "file": name}), out))
    return status


def cmd_info(args: argparse.Namespace, out: Console) -> int:
    wanted = _output_indices(args.outputs) if args.outputs else None
    _, program = _load(args.file, getattr(args, "dialect", None))
    if program is None:
        return EXIT_FAIL
    u = analysis.usage(program)
    masks = analysis.live_masks(program, wanted)
    dead = [n for n, m in enumerate(masks) if not m]
    partial = [(n, ins.dst.mask, m) for n, (ins, m) in enumerate(
        zip(program.instructions, masks, strict=True)) if m and m != ins.dst.mask]
    counts: dict[str, int] = {}
    for ins in program.instructions:
        counts[ins.opcode] = counts.get(ins.opcode, 0) + 1
    info = {
        "file": display_name(args.file),
        "dialect": dialects.dialect_name(program),
        "version": program.version.value,
        "options": list(program.options),
        "instructions": len(program.instructions),
        "opcodes": counts,
        "temporaries_read": [f"R{i}" for i in u.temps_read],
        "temporaries_written": [f"R{i}" for i in u.temps_written],
        "attributes_read": [f"v[{i}]" for i in u.attributes],
        "constants_read": [f"c[{i}]" for i in u.params],
        "relative_addressing": u.relative,
        "constants_written": [f"c[{i}]" for i in u.params_written],
        "outputs_written": {k: v for k, v in u.outputs.items()},
        "dead_instructions": [_ins_ref(program, n) for n in dead],
        "dead_components": [f"{_ins_ref(program, n)}: .{mask} written, only .{live} used"
                            for n, mask, live in partial],
        "reads_before_write": [f"{_ins_ref(program, n)}: R{r}.{c} read before written (0.0)"
                               for n, r, c in analysis.reads_before_write(program)],
    }
    if program.defines:
        info["constants_defined"] = [f"c[{i}] = ({', '.join(f'{v:g}' for v in values)})"
                                     for i, values in program.defines]
    if getattr(args, "expand", False):  # each statement as written and what it lowered to
        info["expansion"] = _expansion(program)
    if args.slice:  # ancestry: what the named output components depend on
        try:
            info["slice"] = slicing.describe(program, args.slice)
        except InputError as exc:
            raise UsageError(str(exc)) from None
    if args.json:
        print(json.dumps(info, indent=2))
        return EXIT_OK
    # A Text, not a str: a file name is not rich markup.
    table = Table(title=Text(escape_text(display_name(args.file))), show_header=False, box=None)
    table.add_column("what", style="bold")
    table.add_column("value")
    for key, value in info.items():
        if key == "file":
            continue
        if isinstance(value, dict):
            value = ", ".join(f"{k}: {v}" for k, v in value.items()) or "-"
        elif isinstance(value, list):
            value = "\n".join(value) if key.startswith(
                ("dead", "reads", "slice", "expansion", "constants_defined")) else (
                ", ".join(value) or "-")
            value = value or "-"
        table.add_row(key.replace("_", " "), Text(str(value)))  # text, not rich markup
    out.print(table)
    return EXIT_OK


def _formatted(program: Program, args: argparse.Namespace) -> str:
    """The text fmt prints: canonical in the program's own dialect, or in --to's."""
    to = getattr(args, "to", None)
    if to is None:
        to = dialects.own_target(program)
        if to == "vp":
            return format_program(program, comments=not args.strip_comments)
    try:
        text, notes = dialects.format_as(program, to, comments=not args.strip_comments)
    except InputError as exc:
        raise UsageError(f"{display_name(args.file)}: cannot write it as {to}: {exc}") from None
    for note in notes:
        print(f"vpasm: warning: {note}", file=sys.stderr)
    return text


def _expansion(program: Program) -> list[str]:
    """Each statement of the text with the VP1.x instructions it stands for (a macro's
    several, a Direct3D sub's ADD, a mov to a0.x's ARL), in program order."""
    data = to_bytes(program.source)
    out: list[str] = []
    last: tuple[int, int] | None = None
    for ins in program.instructions:
        key = (ins.span.offset, ins.span.line)
        if key != last:
            text = data[max(ins.span.offset, 0):max(ins.span.end, 0)].decode(
                "utf-8", "replace")
            out.append(f"line {ins.span.line}: {escape_text(' '.join(text.split()))}")
            last = key
        out.append(f"    {format_instruction(ins)}")
    return out


def _ins_ref(program: object, n: int) -> str:
    ins = program.instructions[n]  # type: ignore[attr-defined]
    return f"line {ins.span.line} ({ins.opcode})"


def _output_indices(names: Sequence[str]) -> list[int]:
    out = []
    for name in names:
        for part in name.split(","):
            key = part.strip().removeprefix("o[").removesuffix("]").upper()
            if key not in OUTPUT_INDEX:
                raise UsageError(f"unknown output {part!r}; outputs are "
                                 + ", ".join(OUTPUT_INDEX))
            out.append(OUTPUT_INDEX[key])
    return out



def add_commands(sub: argparse._SubParsersAction) -> None:
    """Register check, fmt and info."""
    c = sub.add_parser("check", help="check programs against every load-time rule")
    c.add_argument("files", nargs="+", metavar="FILE", help="a .vp file, or - for standard input")
    c.add_argument("--json", action="store_true", help="print the diagnostics as JSON")
    c.add_argument("-q", "--quiet", action="store_true", help="say nothing for valid files")
    _dialect_option(c)
    c.set_defaults(func=cmd_check)
    f = sub.add_parser("fmt", help="print a program in canonical form")
    f.add_argument("file", nargs="+", metavar="FILE",
                   help="a .vp file, or - for standard input (several with --check or -i)")
    g = f.add_mutually_exclusive_group()
    g.add_argument("--check", action="store_true",
                   help="change nothing; exit 1 (with a diff) if FILE is not canonical")
    g.add_argument("-i", "--in-place", action="store_true", help="rewrite FILE in place")
    f.add_argument("--strip-comments", action="store_true", help="drop comments")
    f.add_argument("--to", choices=dialects.TARGETS,
                   help="write the program in this dialect: vp (!!VP1.x), d3d (vs.1.1, "
                        "xvs.1.1 or xvss.1.1, by the program's kind) or nv2a-vsh")
    _dialect_option(f)
    f.set_defaults(func=cmd_fmt_files)
    i = sub.add_parser("info", help="registers, constants, outputs and dead code of a program")
    i.add_argument("file", metavar="FILE", help="a .vp file, or - for standard input")
    i.add_argument("--outputs", action="append", metavar="NAMES",
                   help="judge dead code for these outputs only (e.g. HPOS,COL0)")
    i.add_argument("--slice", action="append", metavar="OUTPUT",
                   help="list the instructions and components an output component depends on "
                        "(e.g. o[COL0].x; repeatable)")
    i.add_argument("--json", action="store_true")
    i.add_argument("--expand", action="store_true",
                   help="show each statement with the VP1.x instructions it lowers to "
                        "(macros, sub, mov a0.x)")
    _dialect_option(i)
    i.set_defaults(func=cmd_info)


def _dialect_option(p: argparse.ArgumentParser) -> None:
    p.add_argument("--dialect", choices=dialects.DIALECTS,
                   help="read the file as this dialect (default: its header says: !!VP1.x, "
                        "vs.1.0, vs.1.1, xvs.1.1, xvss.1.1, or a first line // nv2a-vsh)")
