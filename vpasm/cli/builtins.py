"""``vpasm list``: the programs and example scenes that ship with vpasm, by the names every
command takes in place of a file (``vpasm run lecture_lighting``, ``vpasm render lecture``),
and the folders they are in, to copy and change."""

from __future__ import annotations

import argparse

from rich.console import Console
from rich.table import Table
from rich.text import Text

from .._io import json_text, shipped
from .common import builtin_programs, builtin_scenes, description, print_table


def cmd_list(args: argparse.Namespace, out: Console) -> int:
    scenes, programs = builtin_scenes(), builtin_programs()
    if args.json:
        print(json_text({
            "scenes": {k: {"path": str(p), "description": description(p)}
                       for k, p in scenes.items()},
            "programs": {k: {"path": str(p), "description": description(p)}
                         for k, p in programs.items()},
        }))
        return 0
    for title, table, example in (
            ("scenes", scenes, "vpasm render lecture -o lecture.png; vpasm run lecture"),
            ("programs", programs, "vpasm trace lecture_lighting --const c[38]=5")):
        if args.kind not in (None, title):
            continue
        folder = shipped("examples", "scenes") if title == "scenes" else shipped("programs")
        t = Table(title=f"built-in {title} (in {folder})", title_justify="left")
        t.add_column("name", no_wrap=True)
        t.add_column("what it is")
        for name, path in table.items():
            t.add_row(name, Text(description(path)))  # prose, not rich markup
        print_table(out, t)
        out.print(f"use a name where a file goes, e.g. {example}", markup=False)
        out.print()
    out.print("a file of the same name in the working folder comes first", markup=False)
    return 0


def add_commands(sub: argparse._SubParsersAction) -> None:
    """Register ``list``."""
    p = sub.add_parser("list", help="the built-in programs and scenes, usable by name")
    p.add_argument("kind", nargs="?", choices=("scenes", "programs"),
                   help="only the scenes or only the programs")
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=cmd_list)
