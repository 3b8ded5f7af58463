"""The ``vpasm`` command line: the entry point, which registers every command module's
sub-commands and turns vpasm's errors into one line and an exit status."""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence
from importlib import metadata
from typing import NoReturn

from rich.console import Console

from .._io import path_error
from ..asm.errors import ProgramError, VPError
from . import asm, builtins, nv2a, run, scene, serve, tradeoff
from .common import EXIT_FAIL, EXIT_OK, EXIT_USAGE, UsageError


def version() -> str:
    """The installed vpasm's version (the package metadata pyproject.toml's version becomes)."""
    try:
        return metadata.version("vpasm")
    except metadata.PackageNotFoundError:
        return "unknown (not installed)"


class _Parser(argparse.ArgumentParser):
    """argparse, with a usage mistake reported as the one line every other error gets (argparse
    prints the whole usage first), and the command's --help named for the rest."""

    def error(self, message: str) -> NoReturn:
        self.exit(EXIT_USAGE, f"vpasm: error: {message} (see '{self.prog} --help')\n")


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="vpasm", description="Assemble, check and run NV_vertex_program vertex "
                "programs.")
    p.add_argument("--version", action="version", version=f"vpasm {version()}")
    sub = p.add_subparsers(dest="command", required=True)
    for module in (asm, nv2a, run, scene, tradeoff, serve, builtins):
        module.add_commands(sub)
    return p


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    out = Console(highlight=False, width=None if sys.stdout.isatty() else 160)
    try:
        return int(args.func(args, out))
    except UsageError as exc:
        print(f"vpasm: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except ProgramError as exc:
        print(exc.render(), file=sys.stderr)
        return EXIT_FAIL
    except VPError as exc:
        print(f"vpasm: error: {exc}", file=sys.stderr)
        return EXIT_FAIL
    except KeyboardInterrupt:
        print("vpasm: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        # The reader went away (vpasm ... | head): stop quietly, and keep Python's flush at
        # exit from reporting the same broken pipe.
        try:
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        except (OSError, ValueError):
            pass
        return EXIT_OK
    except OSError as exc:
        if exc.filename is None:
            raise
        # A path the command line gave that the system refuses where a command only looked
        # at it (is it a folder? does it exist?): a name longer than the file system takes, a
        # folder without search permission. One place for every command, as one line.
        print(f"vpasm: error: {path_error(exc)}", file=sys.stderr)
        return EXIT_USAGE


if __name__ == "__main__":
    sys.exit(main())
