"""What every command module of the CLI shares: exit statuses, usage errors, reading a program
file. Its own module so that the command modules import it and not the entry point."""

from __future__ import annotations

import re
import sys
from pathlib import Path
from typing import Any

from ..asm.errors import VPError, escape_text
from ..asm.text import source_text

EXIT_OK, EXIT_FAIL, EXIT_USAGE = 0, 1, 2
#: The FILE argument that means standard input, and the name diagnostics give it.
STDIN, STDIN_NAME = "-", "<stdin>"


class UsageError(VPError):
    """A problem with the command line itself (exit status 2)."""


def display_name(path: str) -> str:
    """The name a program file goes by in messages: ``<stdin>`` for ``-``."""
    return STDIN_NAME if path == STDIN else path


def read_source(path: str) -> str:
    """A program file's text, ``-`` for standard input (a `UsageError` naming the file where it
    cannot be read). The bytes become text by the assembler's one rule (vpasm.asm.text: UTF-8,
    a byte that is not UTF-8 kept as a PEP 383 escape), so offsets are the file's bytes and
    ``fmt -i`` writes a comment's bytes back unchanged."""
    name = escape_text(display_name(path))
    try:
        data = sys.stdin.buffer.read() if path == STDIN else Path(path).read_bytes()
    except IsADirectoryError:
        raise UsageError(f"{name}: cannot read: it is a folder") from None
    except OSError as exc:
        raise UsageError(f"{name}: cannot read: {exc.strerror or exc}") from None
    except ValueError as exc:  # a NUL in the name
        raise UsageError(f"{name}: cannot read: {exc}") from None
    return source_text(data)


def read_program(path: str) -> Any:
    """The validated program in file ``path`` (``-``: standard input, as `read_source`), or
    the shipped program of that name (`builtin_program`) where no such file is here."""
    from .. import parse

    return parse(read_source(builtin_program(path) or path), path)


def builtin_programs() -> dict[str, Path]:
    """The programs that ship with vpasm, by name (``lecture_lighting``): programs/ of the
    checkout, or the installed package's copy."""
    from .._io import shipped

    return {p.stem: p for p in sorted(shipped("programs").glob("*.vp"))}


def builtin_scenes() -> dict[str, Path]:
    """The example scenes that ship with vpasm, by name (``lecture``)."""
    from ..scene.files import SCENES

    return {p.stem: p for p in sorted(SCENES.glob("*.toml"))}


def _builtin(name: str, table: dict[str, Path], suffix: str) -> str | None:
    """The shipped file ``name`` stands for (``NAME`` or ``NAME`` + suffix, no folder), where
    no file of that name is here; else None."""
    if name == STDIN or Path(name).parent != Path(".") or Path(name).exists():
        return None
    found = table.get(name.removesuffix(suffix))
    return str(found) if found is not None else None


def builtin_program(name: str) -> str | None:
    """The path of the shipped program ``name`` stands for (``lecture_lighting`` or
    ``lecture_lighting.vp``) where no file of that name is here; else None."""
    return _builtin(name, builtin_programs(), ".vp")


def builtin_scene(name: str) -> str | None:
    """The path of the shipped scene ``name`` stands for (``lecture``, ``lecture.toml``) where
    no file of that name is here; else None."""
    return _builtin(name, builtin_scenes(), ".toml")


def description(path: Path) -> str:
    """What a shipped program or scene is, in its own words: the first sentence of the
    comment it starts with."""
    words: list[str] = []
    for line in path.read_text(encoding="utf-8", errors="replace").splitlines():
        text = line.strip()
        if text.startswith("!!"):
            text = text.partition("#")[2] if "#" in text else ""
        elif text.startswith(("#", "//")):
            text = text.lstrip("#/")
        elif words or text:
            break
        text = text.strip()
        if not text:
            if words:
                break
            continue
        words.append(text)
        if text.endswith((".", ":")):
            break
    first = re.split(r"(?<=[.)])\s+(?=[A-Z])", " ".join(words), maxsplit=1)[0]
    return first.rstrip(":")


def rate_text(per_second: float) -> str:
    """A rate of vertices as a person reads it, three significant figures in the unit that
    fits (never "0.0 M vertices/s" for a slow run)."""
    for scale, unit in ((1e9, "G "), (1e6, "M "), (1e3, "k ")):
        if per_second >= scale * 0.9995:  # 999.96 k is 1 M, not "1e+03 k"
            return f"{per_second / scale:.3g} {unit}vertices/s"
    return f"{per_second:.3g} vertices/s"


def print_table(out: Any, table: Any) -> None:
    """Print a rich ``Table`` on ``out`` (a rich Console) without ever cutting a cell: cells
    wrap at spaces, and where even that cannot fit the console (an 80-column terminal and a
    table of many numbers), the rows are printed one after another as ``header: value``
    lines instead. rich's own answer, an ellipsis in place of a number's last digits (its
    exponent), is never wanted."""
    from rich.measure import Measurement

    for column in table.columns:
        column.overflow = "fold"  # the last resort inside a cell: never an ellipsis
    wide = out.options.update_width(1 << 16)  # measured unclamped by the console width
    if Measurement.get(out, wide, table).minimum <= out.width:
        out.print(table)
        return
    if table.title:
        out.print(table.title)
    from rich.table import Table

    rows = list(zip(*(list(c.cells) for c in table.columns), strict=True))
    for i, cells in enumerate(rows):
        record = Table.grid(padding=(0, 2))
        record.add_column(justify="right", style="bold", no_wrap=True)
        record.add_column(overflow="fold")
        for column, cell in zip(table.columns, cells, strict=True):
            record.add_row(column.header, cell)
        if i:
            out.print()
        out.print(record)
