"""Microcode files: the C include nxdk projects ``#include`` into a ``uint32_t`` array (one
``0x..., 0x..., 0x..., 0x...,`` line per slot, as vp20compiler writes it), a hex listing (four
words a line) and raw little-endian binary; writing them, and reading them back into words with
the place each slot came from (a bad file is one diagnostic naming the line and column).

A file vpasm writes starts with a comment ``vpasm: !!VP1.0 attributes=nxdk``: reading it back
gives the program kind and the attribute map, which the words alone do not say.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass

from ..errors import Diagnostic, InputError, ProgramError, escape_text
from ..ir import Span
from ..isa import Version
from ..printer import format_instruction
from ..text import BAD_SURROGATE, Positions, source_text
from .encode import Microcode, Words
from .layout import ATTRIBUTE_MAPS, CONSTANT_BASE, MAX_SLOTS, WORDS

FORMATS = ("c", "hex", "bin")
_EXTENSIONS = {".bin": "bin", ".hex": "hex"}

_HEADER = re.compile(r"vpasm:\s*(!!VP1\.0|!!VP1\.1|!!VSP1\.0)\b(?:\s+attributes=(\w+))?")


def format_for(path: str, given: str | None = None) -> str:
    """The format to use for ``path``: ``given``, else .bin and .hex by their extension, else
    the C include."""
    if given is not None:
        if not isinstance(given, str) or given not in FORMATS:
            raise InputError(f"unknown microcode format {given!r}; choose "
                             + ", ".join(FORMATS))
        return given
    if not isinstance(path, str):
        raise InputError(f"a microcode file's name is a str, not {type(path).__name__}")
    lower = path.lower()
    return next((f for ext, f in _EXTENSIONS.items() if lower.endswith(ext)), "c")


# ----------------------------------------------------------------------------- writing

def _slot_comment(mc: Microcode, k: int) -> str:
    return " + ".join(format_instruction(i) for i in mc.slots[k].instructions)


def write(mc: Microcode, fmt: str = "c") -> bytes:
    """The file contents of ``mc`` in format ``fmt``."""
    if not isinstance(mc, Microcode):
        raise InputError(f"write() takes the Microcode that encode() returns, not "
                         f"{type(mc).__name__}")
    fmt = format_for("", fmt)
    if fmt == "bin":
        return b"".join(w.to_bytes(4, "little") for slot in mc.words for w in slot)
    mark = "//" if fmt == "c" else "#"
    name = escape_text(mc.source) if mc.source else "a program"
    head = [  # the vpasm header first: the reader takes the first one it finds
        f"{mark} vpasm: {mc.version.value} attributes={mc.attributes}",
        f"{mark} NV2A vertex program microcode of {name}: {len(mc.words)} slots of 4 words, "
        f"{mc.instruction_count} instructions (vpasm encode); c[k] is NV2A constant "
        f"{CONSTANT_BASE} + k",
    ]
    lines = []
    for k, slot in enumerate(mc.words):
        if fmt == "c":
            text = ", ".join(f"0x{w:08x}" for w in slot) + ","
        else:
            text = " ".join(f"{w:08x}" for w in slot)
        lines.append(f"{text}  {mark} {_slot_comment(mc, k)}")
    return ("\n".join(head + lines) + "\n").encode("utf-8")


# ----------------------------------------------------------------------------- reading

@dataclass(frozen=True)
class Listing:
    """Words read from a file: the slots, where each began, what its header said."""

    words: tuple[Words, ...]
    spans: tuple[Span, ...]
    end: Span
    version: Version | None = None
    attributes: str | None = None
    text: str = ""  # the file's text (empty for binary), for diagnostics
    filename: str = "<microcode>"


_C_TOKENS = re.compile(r"""
    (?P<space>\s+)
  | (?P<line>//[^\r\n]*)
  | (?P<block>/\*.*?\*/)
  | (?P<open>/\*)
  | (?P<number>(?:0[xX][0-9A-Fa-f]+|[0-9]+)[uUlL]*(?![\w.]))
  | (?P<comma>,)
""", re.S | re.X)

_HEX_TOKENS = re.compile(r"""
    (?P<space>[\s,]+)
  | (?P<line>\#[^\r\n]*)
  | (?P<number>(?:0[xX])?[0-9A-Fa-f]+(?![\w.]))
""", re.X)


class _Reader:
    def __init__(self, text: str, filename: str) -> None:
        self.text, self.filename = text, filename
        self.pos = Positions(text)
        self.version: Version | None = None
        self.attributes: str | None = None

    def fail(self, code: str, message: str, start: int, end: int | None = None) -> ProgramError:
        span = self.pos.span(start, start if end is None else end)
        return ProgramError([Diagnostic(code, message, span.line, span.column, span.offset)],
                            self.text, self.filename)

    def comment(self, text: str, start: int) -> None:
        m = _HEADER.search(text)
        if m and self.version is None:
            self.version = Version(m.group(1))
            if m.group(2) is not None:
                if m.group(2) not in ATTRIBUTE_MAPS:
                    raise self.fail("nv2a-header", f"unknown attribute map {m.group(2)!r} in "
                                    "the vpasm header; it is " + " or ".join(ATTRIBUTE_MAPS),
                                    start + m.start(2))
                self.attributes = m.group(2)

    def number(self, text: str, start: int, c_syntax: bool) -> int:
        digits = text.rstrip("uUlL")
        if c_syntax and len(digits) > 1 and digits[0] == "0" and digits[1] not in "xX":
            raise self.fail("nv2a-number", f"'{digits}' would be octal in C; write microcode "
                            "words in hex (0x...) or decimal without a leading 0", start)
        if c_syntax:
            value = int(digits, 16) if digits[:2].lower() == "0x" else int(digits)
        else:
            value = int(digits, 16)
        if value > 0xFFFFFFFF:
            shown = digits if len(digits) <= 24 else digits[:20] + "…"
            raise self.fail("nv2a-number", f"{shown} does not fit in a 32-bit word", start)
        return value

    def read(self, c_syntax: bool) -> tuple[list[int], list[tuple[int, int]]]:
        """The numbers of the text and the [start, end) of each."""
        pattern = _C_TOKENS if c_syntax else _HEX_TOKENS
        text = self.text
        values: list[int] = []
        places: list[tuple[int, int]] = []
        i = 0
        need_comma = False
        while i < len(text):
            m = pattern.match(text, i)
            if m is None:
                found = escape_text(text[i:i + 12].split("\n")[0])
                what = "a number, a comma or a comment" if c_syntax else "a hex word or a # comment"
                raise self.fail("nv2a-syntax", f"expected {what}, found '{found}'", i)
            kind = m.lastgroup
            if kind == "open":
                raise self.fail("nv2a-syntax", "this /* comment is never closed", i)
            if kind in ("line", "block"):
                self.comment(m.group(), i)
            elif kind == "comma":
                if not need_comma:
                    raise self.fail("nv2a-syntax", "a comma must follow a number", i)
                need_comma = False
            elif kind == "number":
                if need_comma:
                    raise self.fail("nv2a-syntax", "expected a comma between two words", i)
                if len(values) == MAX_SLOTS * WORDS:
                    raise self.fail("nv2a-too-long", f"more than {MAX_SLOTS} slots of "
                                    f"{WORDS} words: the NV2A holds {MAX_SLOTS}", i)
                values.append(self.number(m.group(), i, c_syntax))
                places.append((i, m.end()))
                need_comma = c_syntax
            i = m.end()
        return values, places


def read(data: bytes | bytearray | memoryview | str, fmt: str = "c",
         filename: str = "<microcode>") -> Listing:
    """The words of a microcode file's contents ``data`` in format ``fmt``."""
    fmt = format_for("", fmt)
    if not isinstance(filename, str):
        raise InputError(f"filename must be a str, not {type(filename).__name__}")
    if fmt == "bin":
        if not isinstance(data, bytes | bytearray | memoryview):
            raise InputError(f"binary microcode is bytes (bytes, bytearray or memoryview), not "
                             f"{type(data).__name__}")
        raw = bytes(data)
        if len(raw) % (4 * WORDS):
            raise ProgramError([Diagnostic(
                "nv2a-word-count", f"{len(raw)} bytes are not whole slots of {4 * WORDS} bytes",
                len(raw) // (4 * WORDS) + 1, 1, len(raw))], "", filename)
        if len(raw) > MAX_SLOTS * 4 * WORDS:
            raise ProgramError([Diagnostic(
                "nv2a-too-long", f"{len(raw) // (4 * WORDS)} slots: the NV2A holds {MAX_SLOTS}",
                MAX_SLOTS + 1, 1, MAX_SLOTS * 4 * WORDS)], "", filename)
        values = [int.from_bytes(raw[i:i + 4], "little") for i in range(0, len(raw), 4)]
        words = tuple(tuple(values[i:i + WORDS]) for i in range(0, len(values), WORDS))
        spans = tuple(Span(16 * k, k + 1, 1, 16 * k + 16) for k in range(len(words)))
        end = Span(len(raw), len(words) + 1, 1, len(raw))
        return Listing(words, spans, end, filename=filename)  # type: ignore[arg-type]
    text = source_text(data)
    bad = BAD_SURROGATE.search(text)
    if bad:  # the parser's rule: past a lone surrogate the text has no byte offsets
        pos = Positions(text[:bad.start()])
        line, column = pos.line_column(bad.start())
        raise ProgramError([Diagnostic(
            "bad-character", f"U+{ord(bad.group()):04X} is a lone surrogate, not a character: "
            "microcode text must be encodable as UTF-8", line, column, pos.length)], "",
            filename)
    reader = _Reader(text, filename)
    values, places = reader.read(c_syntax=fmt == "c")
    if len(values) % WORDS:
        first = len(values) - len(values) % WORDS  # where the unfinished slot starts
        raise reader.fail("nv2a-word-count", f"{len(values)} words are not whole slots of "
                          f"{WORDS}: the last slot has {len(values) % WORDS}",
                          places[first][0], places[-1][1])
    words = tuple(tuple(values[i:i + WORDS]) for i in range(0, len(values), WORDS))
    spans = tuple(reader.pos.span(places[i][0], places[i + WORDS - 1][1])
                  for i in range(0, len(values), WORDS))
    end = reader.pos.span(len(text), len(text))
    return Listing(words, spans, end, reader.version, reader.attributes,  # type: ignore[arg-type]
                   text, filename)


def listing(words: Sequence[Sequence[int]], filename: str = "<microcode>") -> Listing:
    """A `Listing` of words given in Python (slots of four ints), each slot's "line" its
    1-based number."""
    if isinstance(words, (str, bytes)) or not isinstance(words, Sequence):
        raise InputError("microcode is a sequence of slots of four 32-bit words")
    out = []
    for k, slot in enumerate(words):
        if (isinstance(slot, (str, bytes)) or not isinstance(slot, Sequence)
                or len(slot) != WORDS):
            raise InputError(f"slot {k + 1}: a slot is four 32-bit words")
        for w in slot:
            if isinstance(w, bool) or not isinstance(w, int) or not 0 <= w <= 0xFFFFFFFF:
                raise InputError(f"slot {k + 1}: {w!r} is not a 32-bit word")
        out.append(tuple(slot))
    if len(out) > MAX_SLOTS:
        raise InputError(f"{len(out)} slots: the NV2A holds {MAX_SLOTS}")
    spans = tuple(Span(16 * k, k + 1, 1, 16 * k + 16) for k in range(len(out)))
    return Listing(tuple(out), spans, Span(16 * len(out), len(out) + 1, 1, 16 * len(out)),
                   filename=filename)  # type: ignore[arg-type]
