"""Program text: which Python objects are a program's text, how bytes become text, and where a
character of it is (byte offset, line, column), in time linear in the text's length.

The spec's program is an array of ubytes (§2.14.1.7) and PROGRAM_ERROR_POSITION_NV counts bytes.
vpasm takes ``str`` or bytes-likes (``bytes``, ``bytearray``, ``memoryview``). Bytes are read as
UTF-8, a byte that is not part of UTF-8 becoming a PEP 383 escape (U+DC80..U+DCFF), so
``text.encode("utf-8", "surrogateescape")`` is always the bytes given: byte offsets are those of
the original bytes, and a formatted program keeps the bytes of its comments. A ``str`` is the
text whose UTF-8 encoding (with the same escapes) is the program; any other surrogate cannot be
encoded at all, and the parser reports it.
"""

from __future__ import annotations

import re

from .errors import InputError
from .ir import Span

#: Surrogates that no UTF-8 byte sequence stands for (all but PEP 383's escapes of 0x80..0xFF).
BAD_SURROGATE = re.compile("[\ud800-\udc7f\udd00-\udfff]")


def source_text(source: object) -> str:
    """The program text of ``source`` (``str`` or a bytes-like), an `InputError` for anything
    else."""
    if isinstance(source, str):
        return source
    if isinstance(source, (bytes, bytearray, memoryview)):
        data = source.tobytes() if isinstance(source, memoryview) else bytes(source)
        return data.decode("utf-8", "surrogateescape")
    raise InputError(f"a program is text: str, bytes, bytearray or memoryview, not "
                     f"{type(source).__name__}")


def to_bytes(text: str) -> bytes:
    """The program bytes of ``text`` (the inverse of `source_text` on bytes)."""
    return text.encode("utf-8", "surrogateescape")


class Positions:
    """Character index -> byte offset, line and column (1-based) of one text.

    The text is cut into blocks of `BLOCK` characters and the byte count, line count and the
    start of the current line are noted at each block's start, so a query reads at most one
    block: checking is linear in the text's length even when it is long, not ASCII, and has
    many diagnostics (re-encoding the prefix for every position would be quadratic). Lines end
    at "\\r\\n", "\\r" or "\\n" (§2.14.1.7).
    """

    BLOCK = 4096

    def __init__(self, text: str) -> None:
        self.text = text
        self.ascii = text.isascii()
        size = len(text)
        self._bytes = [0]
        self._lines = [0]
        self._starts = [0]
        nbytes = lines = start = 0
        for a in range(0, size, self.BLOCK):
            b = min(a + self.BLOCK, size)
            nbytes += (b - a) if self.ascii else len(to_bytes(text[a:b]))
            lines += self._breaks(a, b)
            last = max(text.rfind("\n", a, b), text.rfind("\r", a, b))
            if last >= 0:
                start = last + 1
            self._bytes.append(nbytes)
            self._lines.append(lines)
            self._starts.append(start)
        self.length = nbytes  # the program's length in bytes

    def _breaks(self, a: int, b: int) -> int:
        """Line breaks in [a, b): a "\\r\\n" counts once, at its "\\n"."""
        t = self.text
        return t.count("\n", a, b) + t.count("\r", a, b) - t.count("\r\n", a, min(b + 1,
                                                                                len(t)))

    def _clamp(self, pos: int) -> int:
        return max(0, min(pos, len(self.text)))

    def byte(self, pos: int) -> int:
        """The byte offset of character ``pos``."""
        pos = self._clamp(pos)
        k = pos // self.BLOCK
        a = k * self.BLOCK
        return self._bytes[k] + ((pos - a) if self.ascii else len(to_bytes(self.text[a:pos])))

    def line_start(self, pos: int) -> int:
        """The index of the first character of the line ``pos`` is on."""
        pos = self._clamp(pos)
        t = self.text
        if 0 < pos < len(t) and t[pos] == "\n" and t[pos - 1] == "\r":
            return self.line_start(pos - 1)  # inside a "\r\n": the line the "\r" ends
        k = pos // self.BLOCK
        a = k * self.BLOCK
        last = max(t.rfind("\n", a, pos), t.rfind("\r", a, pos))
        return last + 1 if last >= 0 else self._starts[k]

    def line(self, pos: int) -> int:
        """The 1-based line of character ``pos``."""
        pos = self._clamp(pos)
        k = pos // self.BLOCK
        a = k * self.BLOCK
        # Breaks ending before pos; a "\r" right before pos whose "\n" is at pos is not one yet.
        t = self.text
        n = self._lines[k] + t.count("\n", a, pos) + t.count("\r", a, pos) - t.count(
            "\r\n", a, min(pos + 1, len(t)))
        return n + 1

    def line_column(self, pos: int) -> tuple[int, int]:
        pos = self._clamp(pos)
        return self.line(pos), pos - self.line_start(pos) + 1

    def lines_of(self, positions: list[int]) -> list[int]:
        """The line of each of ``positions`` (ascending), in one pass over the text."""
        out = []
        line, prev = 1, 0
        for pos in positions:
            line += self._breaks(prev, pos)
            prev = pos
            out.append(line)
        return out

    def span(self, start: int, end: int) -> Span:
        """The `Span` of characters [start, end)."""
        line, column = self.line_column(start)
        return Span(self.byte(start), line, column, self.byte(end))
