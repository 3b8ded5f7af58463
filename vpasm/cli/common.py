"""What every command module of the CLI shares: exit statuses, usage errors, reading a program
file. Its own module so that the command modules import it and not the entry point."""

from __future__ import annotations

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
    """The validated program in file ``path`` (``-``: standard input, as `read_source`)."""
    from .. import parse

    return parse(read_source(path), path)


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
