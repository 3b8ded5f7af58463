"""The assembler: the NV_vertex_program language as data (the opcode table `isa`, the IR `ir`),
text to IR (`parser`, with every load-time rule in `validate`), IR to text (`printer`) and
static facts (`analysis`). Pure Python: nothing here needs NumPy.

`parse`, `check` and `format` are the assembler's API (re-exported by ``vpasm``). Each takes the
program as ``str`` or as bytes (``bytes``, ``bytearray`` or ``memoryview``, read as UTF-8 with
PEP 383 escapes for bytes that are not: see `text`); anything else is an ``InputError``, and
bad program text is a ``ProgramError`` (``parse``, ``format``) or diagnostics (``check``).
"""

from __future__ import annotations

from .errors import Diagnostic, InputError, ProgramError
from .ir import Program
from .parser import load
from .printer import format_program

__all__ = ["check", "format", "parse"]


def check(source: str | bytes | bytearray | memoryview, filename: str = "<program>",
          dialect: str | None = None) -> list[Diagnostic]:
    """Every diagnostic for ``source``, first error first; no error (``severity ==
    "error"``) when the program is valid. Warnings (a Direct3D ``dcl_*`` line, a scalar
    source without its component) come only from the other dialects (`dialects`)."""
    return load(source, filename, comments=False, dialect=dialect)[1]


def parse(source: str | bytes | bytearray | memoryview, filename: str = "<program>",
          dialect: str | None = None) -> Program:
    """Parse and validate; raise ``ProgramError`` (carrying ``.diagnostics``) if invalid.
    ``dialect``: as `check` (by default the text's header names it)."""
    program, diagnostics, text = load(source, filename, dialect=dialect)
    if program is None or any(d.severity == "error" for d in diagnostics):
        raise ProgramError(diagnostics, text, filename)
    return program


def format(program: Program | str | bytes | bytearray | memoryview,  # noqa: A001 - public name
           comments: bool = True, to: str | None = None) -> str:
    """Canonical text of a program (a ``Program`` or its source text, which is parsed first),
    in the dialect it was read from, or in ``to`` ("vp", "d3d" or "nv2a-vsh",
    `dialects.format_as`; what that dialect cannot say is an ``InputError``).

    A comment that held bytes that are not UTF-8 keeps them as PEP 383 escapes:
    ``text.encode("utf-8", "surrogateescape")`` gives them back."""
    if not isinstance(comments, bool):
        raise InputError(f"comments must be True or False, not {comments!r}")
    if not isinstance(program, (Program, str, bytes, bytearray, memoryview)):
        raise InputError(f"format takes a Program or program text (str or bytes), not "
                         f"{type(program).__name__}")
    if not isinstance(program, Program):
        program = parse(program)
    if to is None and program.dialect == "vp":
        return format_program(program, comments)
    from .dialects import format_as, own_target

    return format_as(program, to or own_target(program), comments)[0]
