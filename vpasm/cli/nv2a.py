"""``vpasm encode`` and ``vpasm decode``: NV2A microcode out and in (`vpasm.asm.nv2a`)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from rich.console import Console

from .._io import write_atomic
from ..asm import nv2a
from ..asm.printer import format_program
from .common import EXIT_OK, UsageError, read_program

VERSIONS = ("VP1.0", "VP1.1", "VSP1.0")


def _emit(data: bytes, output: str | None, binary: bool) -> None:
    if output:
        write_atomic(output, data)
    elif binary and sys.stdout.isatty():
        raise UsageError("binary microcode is not for a terminal: name a file with -o")
    else:
        sys.stdout.flush()
        sys.stdout.buffer.write(data)
        sys.stdout.buffer.flush()


def cmd_encode(args: argparse.Namespace, out: Console) -> int:
    program = read_program(args.file)
    fmt = nv2a.format_for(args.output or "", args.format)
    mc = nv2a.encode(program, pair=args.pair, attributes=args.attributes)
    mc = nv2a.Microcode(mc.version, mc.attributes, mc.slots, mc.words, Path(args.file).name)
    _emit(nv2a.write(mc, fmt), args.output, fmt == "bin")
    if args.output:
        pairs = sum(s.paired for s in mc.slots)
        print(f"{args.file}: {mc.instruction_count} instructions in {len(mc.words)} slots"
              f"{f' ({pairs} paired)' if args.pair else ''} -> {args.output} ({fmt})")
    return EXIT_OK


def cmd_decode(args: argparse.Namespace, out: Console) -> int:
    try:
        data = Path(args.file).read_bytes()
    except OSError as exc:
        raise UsageError(f"{args.file}: cannot read: {exc.strerror or exc}") from None
    fmt = nv2a.format_for(args.file, args.format)
    listing = nv2a.read(data, fmt, args.file)
    program = nv2a.decode(listing, version=args.version, attributes=args.attributes)
    _emit(format_program(program).encode("utf-8"), args.output, False)
    return EXIT_OK


def add_commands(sub: argparse._SubParsersAction) -> None:
    """Register encode and decode."""
    maps = tuple(nv2a.ATTRIBUTE_MAPS)
    e = sub.add_parser("encode", help="assemble a program into NV2A microcode (an nxdk .inl)")
    e.add_argument("file", metavar="PROG.vp")
    e.add_argument("-o", "--output", metavar="FILE",
                   help="write here (default: standard output); .bin and .hex pick the format")
    e.add_argument("--format", choices=nv2a.FORMATS,
                   help="c (the C include, default), hex (four words a line) or bin "
                        "(little-endian words)")
    e.add_argument("--pair", action="store_true",
                   help="co-issue MAC and ILU operations in one slot where the hardware allows")
    e.add_argument("--attributes", choices=maps, default=nv2a.DEFAULT_ATTRIBUTES,
                   help="v[] to NV2A inputs: nxdk (vp20compiler's slots, default) or index "
                        "(v[n] is input n)")
    e.set_defaults(func=cmd_encode)
    d = sub.add_parser("decode", help="NV2A microcode back to !!VP1.x text")
    d.add_argument("file", metavar="FILE")
    d.add_argument("-o", "--output", metavar="FILE", help="write here (default: standard output)")
    d.add_argument("--format", choices=nv2a.FORMATS,
                   help="c, hex or bin (default: by extension, .bin and .hex, else c)")
    d.add_argument("--version", choices=VERSIONS,
                   help="the program kind (default: the file's vpasm header, else the least "
                        "kind that holds the instructions)")
    d.add_argument("--attributes", choices=maps,
                   help="NV2A inputs to v[] (default: the file's vpasm header, else nxdk)")
    d.set_defaults(func=cmd_decode)
