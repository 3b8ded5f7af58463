"""What every command module of the CLI shares: exit statuses, usage errors, reading a program
file. Its own module so that the command modules import it and not the entry point."""

from __future__ import annotations

from pathlib import Path

from ..asm.errors import VPError

EXIT_OK, EXIT_FAIL, EXIT_USAGE = 0, 1, 2


class UsageError(VPError):
    """A problem with the command line itself (exit status 2)."""


def read_source(path: str) -> str:
    """A program file's text (a `UsageError` naming the file where it cannot be read)."""
    try:
        data = Path(path).read_bytes()
    except OSError as exc:
        raise UsageError(f"{path}: cannot read: {exc.strerror or exc}") from None
    # Programs are ASCII (§2.14.1.7), but comments may hold anything: read UTF-8 where the file
    # is UTF-8 (columns then count characters), else latin-1 (one character per byte).
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError:
        return data.decode("latin-1")
