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
