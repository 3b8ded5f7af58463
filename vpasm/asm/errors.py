"""Diagnostics: one error hierarchy and the GNU-style rendering with source line and caret."""

from __future__ import annotations

import re
import unicodedata
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

# Lines end exactly where the parser counts them (§2.14.1.7: newline or return).
_LINE_BREAK = re.compile(r"\r\n|\r|\n")
#: How many columns of the source line a diagnostic echoes: a longer line is cut to a window
#: of this width around the caret, with '…' where text was left out.
ECHO_WIDTH = 100


def escape_char(ch: str) -> str:
    """One character as the echo shows it: printable text as it is, a tab as one space (columns
    count it as one), a byte that was not UTF-8 (PEP 383's U+DC80..U+DCFF) as ``\\xNN``, and
    every other control or unprintable character (ESC, BEL, U+202E ...) escaped as ``repr`` does,
    so that the echo never moves a terminal's cursor or changes its colours."""
    if ch.isprintable():
        return ch
    if ch == "\t":
        return " "
    code = ord(ch)
    if 0xDC80 <= code <= 0xDCFF:
        return f"\\x{code - 0xDC00:02x}"
    return repr(ch)[1:-1]


def escape_text(text: str) -> str:
    """``text`` with every character passed through `escape_char`."""
    return text if text.isprintable() else "".join(escape_char(ch) for ch in text)


def _width(text: str) -> int:
    """Terminal columns ``text`` takes: wide (East Asian) characters two, combining marks none."""
    if text.isascii():
        return len(text)
    return sum(0 if unicodedata.combining(ch) else
               2 if unicodedata.east_asian_width(ch) in "WF" else 1 for ch in text)


def echo(line: str, column: int) -> tuple[str, str]:
    """The source line and the caret line under it for a diagnostic at 1-based ``column``: at
    most `ECHO_WIDTH` characters of the line around the caret, every character escaped."""
    index = max(0, min(column - 1, len(line)))
    start, end = 0, len(line)
    if end > ECHO_WIDTH:
        start = max(0, index - ECHO_WIDTH // 2)
        end = min(len(line), start + ECHO_WIDTH)
        start = max(0, end - ECHO_WIDTH)
    lead = "…" if start > 0 else ""
    tail = "…" if end < len(line) else ""
    before = lead + escape_text(line[start:index])
    text = before + escape_text(line[index:end]) + tail
    return text, " " * _width(before) + "^"


def _source_lines(source: str, wanted: Iterable[int]) -> dict[int, str]:
    """The text of each wanted 1-based line of ``source``, in one pass that stops at the last
    wanted line (a file with many diagnostics is split once, not once per diagnostic)."""
    want = sorted({n for n in wanted if n >= 1})
    found: dict[int, str] = {}
    if not want:
        return found
    line, start, i = 1, 0, 0
    for m in _LINE_BREAK.finditer(source):
        while i < len(want) and want[i] == line:
            found[line] = source[start:m.start()]
            i += 1
        if i == len(want):
            return found
        line, start = line + 1, m.end()
    if i < len(want) and want[i] == line:
        found[line] = source[start:]
    return found


@dataclass(frozen=True)
class Diagnostic:
    """One load-time problem.

    ``code`` is a stable identifier (``two-param-registers``); ``offset`` is the byte offset the
    spec's PROGRAM_ERROR_POSITION_NV would report: where the offending token starts, or the
    program's length for a rule that can only be judged after the whole program was scanned.
    ``line`` and ``column`` (1-based) point at the token the message is about; the column counts
    characters (a byte that is not UTF-8 counts as one).
    """

    code: str
    message: str
    line: int
    column: int
    offset: int
    severity: str = "error"

    def head(self, filename: str = "<program>") -> str:
        """The first line: ``file:line:col: error: message [code]``."""
        return (f"{escape_text(filename)}:{self.line}:{self.column}: {self.severity}: "
                f"{self.message} [{self.code}]")

    def render(self, source: str = "", filename: str = "<program>") -> str:
        """``file:line:col: error: message [code]`` followed by the source line and a caret."""
        return render_all([self], source, filename)

    def as_dict(self) -> dict[str, object]:
        return {"code": self.code, "message": self.message, "line": self.line,
                "column": self.column, "offset": self.offset, "severity": self.severity}


def render_all(diagnostics: Sequence[Diagnostic], source: str = "",
               filename: str = "<program>") -> str:
    """Every diagnostic rendered as `Diagnostic.render` does, the source read once."""
    lines = _source_lines(source, (d.line for d in diagnostics)) if source else {}
    out = []
    for d in diagnostics:
        head = d.head(filename)
        if d.line not in lines:
            out.append(head)
            continue
        text, caret = echo(lines[d.line], d.column)
        out.append(f"{head}\n    {text}\n    {caret}")
    return "\n".join(out)


def sort_key(d: Diagnostic) -> tuple[int, int, int]:
    """First error first: by offset, then line and column."""
    return (d.offset, d.line, d.column)


class VPError(Exception):
    """Base of every error vpasm raises on purpose."""


class ProgramError(VPError):
    """A program failed to load; ``diagnostics`` holds every problem found, first error first."""

    def __init__(self, diagnostics: list[Diagnostic], source: str = "",
                 filename: str = "<program>") -> None:
        self.diagnostics = sorted(diagnostics, key=sort_key)
        self.source = source
        self.filename = filename
        super().__init__(self.render())

    @property
    def position(self) -> int:
        """PROGRAM_ERROR_POSITION_NV: the byte offset of the first error."""
        return self.diagnostics[0].offset

    def render(self) -> str:
        return render_all(self.diagnostics, self.source, self.filename)


class InputError(VPError):
    """Bad run-time input (attributes, constants, files, an argument of the wrong type): one
    clear line for the user."""
