"""The assembler: the NV_vertex_program language as data (the opcode table `isa`, the IR `ir`),
text to IR (`parser`, with every load-time rule in `validate`), IR to text (`printer`) and
static facts (`analysis`). Pure Python: nothing here needs NumPy.

`parse`, `check` and `format` are the assembler's API (re-exported by ``vpasm``).
"""

from __future__ import annotations

from .errors import Diagnostic, ProgramError
from .ir import Program
from .parser import parse_raw
from .printer import format_program
from .validate import validate

__all__ = ["check", "format", "parse"]


def check(source: str | bytes, filename: str = "<program>") -> list[Diagnostic]:
    """Every diagnostic for ``source``, first error first; empty when the program is valid."""
    program, diagnostics = parse_raw(source, filename)
    if program is not None:
        diagnostics = diagnostics + validate(program)
    return sorted(diagnostics, key=lambda d: (d.offset, d.line, d.column))


def parse(source: str | bytes, filename: str = "<program>") -> Program:
    """Parse and validate; raise ``ProgramError`` (carrying ``.diagnostics``) if invalid."""
    program, diagnostics = parse_raw(source, filename)
    if program is not None:
        diagnostics = diagnostics + validate(program)
    if diagnostics or program is None:
        text = source.decode("latin-1") if isinstance(source, bytes) else source
        raise ProgramError(diagnostics, text, filename)
    return program


def format(program: Program | str, comments: bool = True) -> str:  # noqa: A001 - public name
    """Canonical text of a program (a ``Program`` or source text)."""
    if isinstance(program, str):
        program = parse(program)
    return format_program(program, comments)
