"""What the dialect front ends share: a diagnostic sink that knows the text's positions, the
register names of the NV2A's outputs, and the exp/log refinement constants."""

from __future__ import annotations

import re
from dataclasses import dataclass, field

from ..errors import Diagnostic
from ..ir import Span
from ..text import Positions

#: Dialect names, as --dialect takes them and `Program.dialect` holds them.
VP, VS10, VS11, XVS, XVSS, NV2A_VSH = "vp", "vs.1.0", "vs.1.1", "xvs.1.1", "xvss.1.1", "nv2a-vsh"
DIALECTS = (VP, VS10, VS11, XVS, XVSS, NV2A_VSH)
D3D_DIALECTS = (VS10, VS11, XVS, XVSS)

#: Direct3D's (and nv2a-vsh's) output register names -> VP1.x output names. oB0/oB1 are the
#: Xbox's back-face colours; nv2a-vsh also takes its long names.
D3D_OUTPUTS = {"opos": "HPOS", "od0": "COL0", "od1": "COL1", "ofog": "FOGC", "opts": "PSIZ",
               "ob0": "BFC0", "ob1": "BFC1", **{f"ot{i}": f"TEX{i}" for i in range(8)}}
OUTPUT_D3D = {"HPOS": "oPos", "COL0": "oD0", "COL1": "oD1", "FOGC": "oFog", "PSIZ": "oPts",
              "BFC0": "oB0", "BFC1": "oB1", **{f"TEX{i}": f"oT{i}" for i in range(8)}}

#: The refinement polynomials of NV_vertex_program's EXP and LOG macros (the same constants as
#: programs/exp_macro.vp and programs/log_macro.vp): Direct3D's full-precision exp and log.
EXP_CONSTANTS = ((9.61597636e-03, -1.32823968e-03, 1.47491097e-04, -1.08635004e-05),
                 (1.00000000e+00, -6.93147182e-01, 2.40226462e-01, -5.55036440e-02))
LOG_CONSTANTS = ((2.41873696e-01, -1.37531206e-01, 5.20646796e-02, -9.31049418e-03),
                 (1.44268966e+00, -7.21165776e-01, 4.78684813e-01, -3.47305417e-01),
                 (1.0, 0.0, 0.0, 0.0))


_BREAK = re.compile(r"\r\n|\r|\n")
#: Statements a text may have and still be read: no program of 128 instructions, 96 defs and
#: 16 declarations has more, and a text with more is refused before it is parsed (its cost
#: stays bounded however long it is).
MAX_STATEMENTS = 512
_STATEMENT_LINE = re.compile(r"^[ \t]*+(?![;#\r\n]|//)\S", re.MULTILINE)


def too_many_statements(text: str, sink: Sink) -> bool:
    """Whether ``text`` has more statement lines than `MAX_STATEMENTS` (then a diagnostic at
    the first line past the limit says so)."""
    count, first = 0, -1
    for m in _STATEMENT_LINE.finditer(text):
        count += 1
        if count == MAX_STATEMENTS + 1:
            first = m.start()
    if count <= MAX_STATEMENTS:
        return False
    sink.add("too-many-instructions", f"this text has {count} statements; a program may have "
             f"at most 128 instructions (and {MAX_STATEMENTS} statements with its defs and "
             "declarations), so it is not read further", sink.pos.span(first, first + 1))
    return True


@dataclass
class Sink:
    """Diagnostics for one text, positioned by `text.Positions` of the text as given (a
    preprocessed text maps its lines back with ``line_map``)."""

    pos: Positions
    line_map: list[int] | None = None
    diagnostics: list[Diagnostic] = field(default_factory=list)
    _line_starts: list[int] | None = None

    def span_at(self, line: int, column: int, length: int = 1) -> Span:
        """The span of ``length`` characters at (line, column) of the text the grammar read."""
        if self.line_map is not None:
            line = self.line_map[min(max(line, 1), len(self.line_map)) - 1]
        start = self._start_of(line) + column - 1
        start = min(start, self._end_of(line))
        return self.pos.span(start, start + max(length, 1))

    def _starts(self) -> list[int]:
        if self._line_starts is None:
            self._line_starts = [0] + [m.end() for m in _BREAK.finditer(self.pos.text)]
        return self._line_starts

    def _start_of(self, line: int) -> int:
        starts = self._starts()
        return starts[min(max(line, 1), len(starts)) - 1]

    def _end_of(self, line: int) -> int:
        starts = self._starts()
        if line < len(starts):
            return max(starts[line] - 1, starts[line - 1])
        return len(self.pos.text)

    def token_span(self, tok: object, last: object | None = None) -> Span:
        end = last if last is not None else tok
        if self.line_map is None:  # the grammar read the text itself: its indices are ours
            return self.pos.span(tok.start_pos, end.end_pos)  # type: ignore[attr-defined]
        line, column = tok.line, tok.column  # type: ignore[attr-defined]
        if end.line == line:  # type: ignore[attr-defined]
            length = end.end_column - column  # type: ignore[attr-defined]
        else:
            length = len(str(tok))
        return self.span_at(line, column, length)

    def add(self, code: str, message: str, span: Span, severity: str = "error") -> None:
        self.diagnostics.append(Diagnostic(code, message, span.line, span.column, span.offset,
                                           severity))

    def warn(self, code: str, message: str, span: Span) -> None:
        self.add(code, message, span, "warning")
