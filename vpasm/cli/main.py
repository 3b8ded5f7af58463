"""The ``vpasm`` command line: the entry point, which registers every command module's
sub-commands and turns vpasm's errors into one line and an exit status."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from rich.console import Console

from ..asm.errors import ProgramError, VPError
from . import asm, run, scene
from .common import EXIT_FAIL, EXIT_OK, EXIT_USAGE, UsageError


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="vpasm", description="Assemble, check and run "
                                "NV_vertex_program vertex programs.")
    sub = p.add_subparsers(dest="command", required=True)
    for module in (asm, run, scene):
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
    except BrokenPipeError:
        return EXIT_OK


if __name__ == "__main__":
    sys.exit(main())
