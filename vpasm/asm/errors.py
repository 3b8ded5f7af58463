"""Diagnostics: one error hierarchy and the GNU-style rendering with source line and caret."""

from __future__ import annotations

import re
from dataclasses import dataclass


@dataclass(frozen=True)
class Diagnostic:
    """One load-time problem.

    ``code`` is a stable identifier (``two-param-registers``); ``offset`` is the byte offset the
    spec's PROGRAM_ERROR_POSITION_NV would report: where the offending token starts, or the
    program's length for a rule that can only be judged after the whole program was scanned.
    ``line`` and ``column`` (1-based) point at the token the message is about.
    """

    code: str
    message: str
    line: int
    column: int
    offset: int
    severity: str = "error"

    def render(self, source: str = "", filename: str = "<program>") -> str:
        """``file:line:col: error: message [code]`` followed by the source line and a caret."""
        head = (f"{filename}:{self.line}:{self.column}: {self.severity}: {self.message} "
                f"[{self.code}]")
        # Lines end exactly where the parser counts them (§2.14.1.7: newline or return).
        lines = re.split(r"\r\n|\r|\n", source) if source else []
        if not (1 <= self.line <= len(lines)):
            return head
        text = lines[self.line - 1].expandtabs(1)
        caret = " " * (self.column - 1) + "^"
        return f"{head}\n    {text}\n    {caret}"

    def as_dict(self) -> dict[str, object]:
        return {"code": self.code, "message": self.message, "line": self.line,
                "column": self.column, "offset": self.offset, "severity": self.severity}


class VPError(Exception):
    """Base of every error vpasm raises on purpose."""


class ProgramError(VPError):
    """A program failed to load; ``diagnostics`` holds every problem found, first error first."""

    def __init__(self, diagnostics: list[Diagnostic], source: str = "",
                 filename: str = "<program>") -> None:
        self.diagnostics = sorted(diagnostics, key=lambda d: (d.offset, d.line, d.column))
        self.source = source
        self.filename = filename
        super().__init__(self.render())

    @property
    def position(self) -> int:
        """PROGRAM_ERROR_POSITION_NV: the byte offset of the first error."""
        return self.diagnostics[0].offset

    def render(self) -> str:
        return "\n".join(d.render(self.source, self.filename) for d in self.diagnostics)


class InputError(VPError):
    """Bad run-time input (attributes, constants, files): one clear line for the user."""
