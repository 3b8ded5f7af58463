"""vpasm: assemble, check, run and cross-check NV_vertex_program vertex programs.

Public API: ``parse``, ``check``, ``format`` (assembler); ``run``, ``run_to``,
``run_state_program``, ``trace``, ``check_finite`` (simulator); ``track_matrix``, ``look_at``,
``perspective``, ``ortho``; ``Program`` and the other IR types; ``Diagnostic``,
``ProgramError``, ``VPError``.
"""

from __future__ import annotations

from .asm import check, format, parse  # noqa: A004 - vpasm.format is the public name
from .asm.errors import Diagnostic, InputError, ProgramError, VPError
from .asm.ir import DstReg, Instruction, Program, RegFile, Span, SrcReg
from .asm.isa import OPCODES, Version
from .scene.transforms import look_at, ortho, perspective, track_matrix
from .sim.api import run, run_to
from .sim.runtime import run_state_program
from .sim.tracing import check_finite, trace

__all__ = [
    "OPCODES", "Diagnostic", "DstReg", "InputError", "Instruction", "Program", "ProgramError",
    "RegFile", "Span", "SrcReg", "VPError", "Version", "check", "check_finite", "format",
    "look_at", "ortho", "parse", "perspective", "run", "run_state_program", "run_to", "trace",
    "track_matrix",
]
