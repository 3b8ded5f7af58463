"""The project's main job (``make run``): check and pretty-print every program in programs/."""

from __future__ import annotations

import sys
from pathlib import Path

from . import check, parse
from .printer import format_program

ROOT = Path(__file__).resolve().parent.parent


def main() -> int:
    status = 0
    for path in sorted((ROOT / "programs").glob("*.vp")):
        source = path.read_text()
        diagnostics = check(source, path.name)
        if diagnostics:
            status = 1
            for d in diagnostics:
                print(d.render(source, path.name))
            continue
        print(f"==> {path.name}")
        print(format_program(parse(source, path.name)))
    return status


if __name__ == "__main__":
    sys.exit(main())
