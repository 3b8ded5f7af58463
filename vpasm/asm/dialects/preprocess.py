"""C-preprocessor lines in Direct3D shader files (``#define``, ``#include``, ``#if``), run
through pcpp (a C99 preprocessor in pure Python) rather than a preprocessor of vpasm's own.

The text is preprocessed only when it has a directive (``#pragma`` aside, which the front end
reads itself), so a file without one keeps every column exactly. pcpp's ``#line`` markers give
each output line the source line it came from; a line from an included file is placed on the
``#include`` line that brought it in. Columns on a line where a macro was substituted are those
of the substituted text.
"""

from __future__ import annotations

import io
import re
from pathlib import Path

from ..errors import Diagnostic

#: A directive other than #pragma at the start of a line: then the text needs the preprocessor.
_DIRECTIVE = re.compile(r"^[ \t]*#[ \t]*(?!pragma\b)[A-Za-z]", re.MULTILINE)
_LINE_MARK = re.compile(r'^#line (\d+) "(.*)"$')
_PRAGMA = re.compile(r"^[ \t]*#[ \t]*pragma\b[^\r\n]*", re.MULTILINE)


def needs_preprocessor(text: str) -> bool:
    return _DIRECTIVE.search(text) is not None


class _Preprocessor:
    """pcpp with its errors turned into diagnostics instead of printed."""

    def __init__(self, filename: str) -> None:
        import pcpp

        outer = self

        class P(pcpp.Preprocessor):  # type: ignore[misc]
            def on_error(self, file: str, line: int, msg: str) -> None:
                outer.errors.append((line, msg))
                self.return_code += 1

            def on_include_not_found(self, is_malformed: bool, is_system_include: bool,
                                     curdir: str, includepath: str) -> None:
                outer.errors.append((self.lastdirective.lineno if self.lastdirective else 1,
                                     f"#include {includepath}: no such file"))
                raise pcpp.OutputDirective(pcpp.Action.IgnoreAndRemove)

            def on_unknown_macro_in_defined_expr(self, tok: object) -> bool:
                return False  # defined(X) of an unknown X is false, as in C

        self.errors: list[tuple[int, str]] = []
        self.pp = P()
        self.pp.line_directive = "#line"
        self.pp.compress = 0
        folder = Path(filename).parent if filename and not filename.startswith("<") else None
        if folder is not None:
            self.pp.add_path(str(folder))


def preprocess(text: str, filename: str) -> tuple[str, list[int], list[Diagnostic]]:
    """(the preprocessed text, the source line of each of its lines, the preprocessor's errors
    as diagnostics). ``#pragma`` lines pass through unchanged."""
    runner = _Preprocessor(filename)
    name = filename or "<program>"
    # pcpp would reject or rewrite unknown pragmas; keep them out of its way and put them back.
    pragmas: dict[int, str] = {}

    def hide(m: re.Match[str]) -> str:
        line = text.count("\n", 0, m.start()) + 1
        pragmas[line] = m.group()
        return ""

    body = _PRAGMA.sub(hide, text)
    runner.pp.parse(body, name)
    out = io.StringIO()
    runner.pp.write(out)
    lines_out: list[str] = []
    where: list[int] = []
    line, in_main, last_main = 1, True, 1
    main_file: str | None = None  # pcpp names it as it likes (relative to the cwd): its first
    for raw in out.getvalue().splitlines():
        m = _LINE_MARK.match(raw)
        if m:
            main_file = m.group(2) if main_file is None else main_file
            in_main = m.group(2) == main_file
            line = int(m.group(1))
            continue
        lines_out.append(raw)
        where.append(line if in_main else last_main)
        if in_main:
            last_main = line
            line += 1
    for at, pragma in pragmas.items():  # a pragma line is kept where it was
        lines_out.append(pragma)
        where.append(at)
    order = sorted(range(len(lines_out)), key=lambda k: where[k])
    diagnostics = [Diagnostic("preprocessor", msg, ln, 1, 0) for ln, msg in runner.errors]
    return "\n".join(lines_out[k] for k in order) + "\n", [where[k] for k in order], diagnostics
