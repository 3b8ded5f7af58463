"""vpasm: assemble, check, run and cross-check NV_vertex_program vertex programs.

Public API: ``parse``, ``check``, ``format`` (assembler); ``run``, ``run_state_program``,
``trace``, ``check_finite`` (simulator); ``track_matrix``, ``look_at``, ``perspective``,
``ortho``; ``Program`` and the other IR types; ``Diagnostic``, ``ProgramError``, ``VPError``.
"""

from __future__ import annotations

from .errors import Diagnostic, InputError, ProgramError, VPError
from .ir import DstReg, Instruction, Program, RegFile, Span, SrcReg
from .isa import OPCODES, Version
from .parser import parse_raw
from .printer import format_program
from .validate import validate

__all__ = [
    "OPCODES",
    "Diagnostic",
    "DstReg",
    "InputError",
    "Instruction",
    "Program",
    "ProgramError",
    "RegFile",
    "Span",
    "SrcReg",
    "VPError",
    "Version",
    "check",
    "format",
    "parse",
]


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


from .runtime import run, run_state_program  # noqa: E402 - after the assembler API
from .tracing import check_finite, trace  # noqa: E402
from .transforms import look_at, ortho, perspective, track_matrix  # noqa: E402

__all__ += ["check_finite", "look_at", "ortho", "perspective", "run", "run_state_program",
            "trace", "track_matrix"]
