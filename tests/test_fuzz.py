"""Fuzzing the assembler: any bytes, grammar-shaped text and mutated valid programs go through
`check`, `parse` and `format`, and four properties must hold (issue 11):

* ``check`` never raises, and nothing raises but the project's own errors;
* a clean ``check`` means ``parse`` succeeds and format/parse round-trips (the canonical text
  parses to the same program and is a fixed point), and an unclean one means ``parse`` raises
  ``ProgramError`` with the same diagnostics;
* every diagnostic's line, column and offset lie inside the source, and the offset is the byte
  offset of its line and column (or the program's length, for the whole-program rules);
* the rendering of every diagnostic has no raw control character.

The inputs: any bytes; bytes after a header; text drawn from the grammar itself
(hypothesis' ``from_lark``); valid programs with tokens deleted, repeated or replaced; and
program-shaped texts with a noise level, from registers and suffixes near their legal values
(about half are valid) to wrong ones and random edits.

Each target draws the suite's usual number of examples (the hypothesis profile in
conftest.py); ``make fuzz`` sets VPASM_FUZZ_EXAMPLES to the total (a million), shared out among
the targets, and prints hypothesis' count of the inputs each ran.
"""

from __future__ import annotations

import os
import random
import re
from collections.abc import Callable

from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st
from hypothesis.extra.lark import from_lark
from strategies import programs

import vpasm
from vpasm.asm.isa import ATTRIB_NAMES, OPCODES, OUTPUT_NAMES
from vpasm.asm.parser import _lark
from vpasm.asm.text import BAD_SURROGATE, source_text, to_bytes

_EXAMPLES = os.environ.get("VPASM_FUZZ_EXAMPLES")


def fuzz(share: float) -> Callable[[Callable[..., None]], Callable[..., None]]:
    """The settings of a fuzz target. In the suite: the profile's count of examples. Under
    `make fuzz`: ``share`` of VPASM_FUZZ_EXAMPLES (the shares sum to 1; the fast byte targets
    take most, the grammar-drawn ones, ten times slower per input, less), no deadline, and no
    example database (a million inputs would fill it; a failure is printed with its input)."""
    if _EXAMPLES:
        return settings(max_examples=max(1, round(int(_EXAMPLES) * share)), deadline=None,
                        database=None, suppress_health_check=list(HealthCheck))
    return settings(suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])


_LINE_BREAK = re.compile(r"\r\n|\r|\n")
_WHOLE_PROGRAM = {"no-hpos-write", "no-param-write"}
_CONTROL = re.compile(r"[\x00-\x09\x0b-\x1f\x7f-\x9f]")


def _lines(text: str) -> list[str]:
    return _LINE_BREAK.split(text)


def assert_properties(source: str | bytes) -> None:
    """The four properties for one input."""
    text = source_text(source)
    diagnostics = vpasm.check(source)  # must not raise
    bad = BAD_SURROGATE.search(text)
    if bad:
        # A str that no encoding can write: that one diagnostic, at the surrogate.
        (d,) = diagnostics
        assert d.code == "bad-character" and "surrogate" in d.message
        assert d.offset == len(to_bytes(text[:bad.start()]))
        assert d.line == len(_lines(text[:bad.start()]))
        try:
            vpasm.parse(source)
        except vpasm.ProgramError as exc:
            assert exc.diagnostics == diagnostics
        else:
            raise AssertionError("parse accepted a lone surrogate")
        return
    data = to_bytes(text)
    if isinstance(source, bytes):
        assert data == source  # the decoding loses nothing
    lines = _lines(text)
    # starts[k]: the character index where line k + 1 begins.
    starts = [0] + [m.end() for m in _LINE_BREAK.finditer(text)]
    for d in diagnostics:
        assert 1 <= d.line <= len(lines), d
        assert 1 <= d.column <= len(lines[d.line - 1]) + 1, d
        assert 0 <= d.offset <= len(data), d
        if d.code in _WHOLE_PROGRAM:
            assert d.offset == len(data), d
        else:
            at = starts[d.line - 1] + d.column - 1
            assert d.offset == len(to_bytes(text[:at])), d
    rendered = "\n".join(d.render(text) for d in diagnostics)
    assert not _CONTROL.search(rendered), rendered
    event("clean" if not diagnostics else diagnostics[0].code)
    if diagnostics:
        try:
            vpasm.parse(source)
        except vpasm.ProgramError as exc:
            assert exc.diagnostics == diagnostics
            assert exc.position == diagnostics[0].offset
        else:
            raise AssertionError("check found problems but parse succeeded")
        return
    program = vpasm.parse(source)
    canonical = vpasm.format(program)
    again = vpasm.parse(canonical)
    assert again == program
    assert vpasm.format(again) == canonical
    assert vpasm.format(source) == canonical


# ------------------------------------------------------------------------ inputs

_COMMENT_TEXT = st.text(st.characters(codec="utf-8", exclude_characters="\n\r"), max_size=12)
_SPACE = st.one_of(
    st.sampled_from([" ", "\n", "\t", "\r\n", "\r", "  \n ", " # c\n"]),
    _COMMENT_TEXT.map(lambda t: f"#{t}\n"),
)
_NAMES = [*ATTRIB_NAMES, *OUTPUT_NAMES, "NV_position_invariant"]
_LETTERS = st.one_of(st.sampled_from(["x", "y", "z", "w", "xyzw", "wzyx", "xy", "xyz", "xx",
                                      "zy", "yzkw"]),
                     st.from_regex(r"[a-z0-9_]{1,5}", fullmatch=True))
#: Strings of the grammar, most terminals drawn near their legal values so that many inputs
#: get past the parser to the validator (and some are valid programs).
grammar_text = from_lark(_lark(cached=False), explicit={
    "_SPACE": _SPACE,
    "INT": st.one_of(st.integers(0, 99).map(str), st.sampled_from(["0", "00", "64", "65",
                                                                   "95", "96", "9" * 12])),
    "TEMP": st.one_of(st.integers(0, 13).map(lambda i: f"R{i}"), st.sampled_from(["R01",
                                                                                  "R" + "9" * 11])),
    "NAME": st.one_of(st.sampled_from(_NAMES), st.from_regex(r"[A-Za-z_][A-Za-z0-9_]{0,6}",
                                                              fullmatch=True)),
    "LETTERS": _LETTERS,
})

_JUNK = st.sampled_from(["", " ", ";", ",", ".", "#", "\n", "\r", "-", "+", "[", "]", "A0",
                         "R0", "c[", "v[0]", "o[HPOS]", "END", "OPTION", "é", "\x1b", "\x00",
                         "\u0660", "\ud800", "\udce9", "!!VP1.0", *OPCODES])


@st.composite
def mutated_programs(draw: st.DrawFn) -> str:
    """A valid program's canonical text with a few tokens deleted, repeated or replaced by
    junk (non-ASCII, control characters and lone surrogates among it)."""
    text = vpasm.format(draw(programs(max_instructions=12)))
    tokens = re.findall(r"[A-Za-z0-9_!.]+|\s+|#[^\n]*|.", text)
    for _ in range(draw(st.integers(0, 4))):
        if not tokens:
            break
        i = draw(st.integers(0, len(tokens) - 1))
        op = draw(st.integers(0, 3))
        if op == 0:
            del tokens[i]
        elif op == 1:
            tokens.insert(i, tokens[i])
        else:
            tokens[i] = draw(_JUNK)
    return "".join(tokens)


_SEPARATORS = ["", " ", " ", " ", "\n", "\t", "\r\n", "\r", " # note\n", "#\u00e9\x1b\n"]
_EDITS = ["", ";", "#", "\n", "é", "\x00", "\udce9", "9" * 20, "END", "R0", ","]


def random_program(rnd: random.Random) -> str:
    """A program-shaped text drawn from ``rnd``: the grammar's statements with registers,
    suffixes, signs and separators. Each text has its own noise level: at 0 every choice is
    legal for its place, so the text is a valid program unless a rule over several operands
    bites (two c[] registers, no o[HPOS] write); higher levels mix in registers, suffixes,
    operand counts and edits that are wrong, and instruction counts around the limits."""
    noise = rnd.choice([0.0, 0.0, 0.02, 0.1, 0.3])

    def pick(good: list[str], bad: list[str]) -> str:
        return rnd.choice(bad) if rnd.random() < noise else rnd.choice(good)

    def sep() -> str:
        return pick(_SEPARATORS, [""])

    version = rnd.choice(["!!VP1.0", "!!VP1.1", "!!VSP1.0"])
    vsp = version == "!!VSP1.0"
    pi = version == "!!VP1.1" and rnd.random() < 0.3
    parts = [version]
    if pi:
        parts.append(f"{sep()}OPTION{sep() or ' '}NV_position_invariant{sep()};")
    if rnd.random() < noise:
        parts.append(f"{sep()}OPTION {rnd.choice(['NV_position_invariant', 'NV_other'])};")
    count = rnd.choice([1, 2, 3, 4, 6, 10]) if rnd.random() > 0.02 else rnd.choice(
        [124, 125, 128, 129, 200])
    names = [n for n, o in OPCODES.items() if version == "!!VP1.1" or not o.vp11]
    outputs = [n for n in OUTPUT_NAMES if n != "HPOS" or not pi]
    for _ in range(count):
        info = OPCODES[pick(names, list(OPCODES))]
        nsrc = info.nsrc if rnd.random() > noise / 4 else rnd.randrange(4)
        if info.name == "ARL":
            dst = pick(["A0.x"], ["A0", "R0.x", "A0.y"])
        else:
            dst = pick([f"R{rnd.randrange(12)}", f"c[{rnd.randrange(96)}]" if vsp else
                        f"o[{rnd.choice(outputs)}]"],
                       [f"R{rnd.randrange(14)}", "A0.x", "v[0]", f"c[{rnd.randrange(97)}]",
                        "o[HPOS]", "c[A0.x]"])
            if "." not in dst and rnd.random() < 0.5:
                dst += pick([".x", ".xy", ".xyz", ".w", ".yzw"], [".yx", ".xx", ".q"])
        param = pick([f"c[{rnd.randrange(96)}]", "c[A0.x]" if pi else
                      f"c[A0.x{rnd.choice('+-')}{rnd.randrange(64)}]"],
                     ["c[96]", "c[A0.x+64]", "c[A0.x-65]", "c[A0.y]", "c[1000]"])
        attrib = "v[0]" if vsp else pick([f"v[{rnd.randrange(16)}]",
                                          f"v[{rnd.choice(list(ATTRIB_NAMES))}]"],
                                         ["v[16]", "v[opos]", f"v[{rnd.randrange(16)}]"])
        srcs = []
        for _ in range(nsrc):
            reg = pick([f"R{rnd.randrange(12)}", param, attrib],
                       [f"R{rnd.randrange(14)}", "A0", "o[COL0]", "R01", "A0.x"])
            if info.scalar_source:
                suffix = pick([".x", ".y", ".z", ".w"], ["", ".xy", ".q", ".xyzw"])
            else:
                suffix = pick(["", "", ".x", ".w", ".xyzw", ".wzyx", ".x y z w", ".yyxx"],
                              [".xy", ".xyz", ".yzkw", ".xyzwx"])
            sign = pick(["", "", "-"] + (["+"] if version == "!!VP1.1" else []), ["+"])
            srcs.append(f"{sign}{sep()}{reg}{sep()}{suffix}")
        parts.append(f"{sep() or ' '}{info.name}{sep() or ' '}"
                     + f"{sep()},{sep()}".join([dst, *srcs]) + f"{sep()};")
    if not vsp and not pi and rnd.random() > noise:
        parts.append("\nMOV o[HPOS], v[OPOS];")
    parts.append(f"{sep() or ' '}END{sep()}")
    text = "".join(parts)
    for _ in range(rnd.choice([0, 1, 2, 3]) if rnd.random() < noise else 0):
        i = rnd.randrange(len(text) + 1)
        text = text[:i] + rnd.choice(_EDITS) + text[i + rnd.randrange(3):]
    return text


# ------------------------------------------------------------------------ targets

@fuzz(0.33)
@given(st.binary(max_size=400))
def test_fuzz_bytes(data: bytes) -> None:
    assert_properties(data)


@fuzz(0.40)
@given(st.binary(max_size=60).map(lambda b: b"!!VP1.0 " + b))
def test_fuzz_bytes_after_a_header(data: bytes) -> None:
    assert_properties(data)


@fuzz(0.03)
@given(grammar_text)
def test_fuzz_grammar_shaped_text(text: str) -> None:
    assert_properties(text)


@fuzz(0.04)
@given(mutated_programs())
def test_fuzz_mutated_programs(text: str) -> None:
    assert_properties(text)
    if re.search("[\ud800-\udfff]", text) is None:
        assert_properties(text.encode("utf-8"))  # the same program as bytes


@fuzz(0.20)
@given(st.integers(0, 2**64 - 1))
def test_fuzz_random_programs(seed: int) -> None:
    # One drawn seed, not st.randoms(): every call of a hypothesis Random is a draw of its
    # own, which made this target ten times slower. A failure names its seed.
    text = random_program(random.Random(seed))
    # Half of them as str, half as the same program's bytes.
    assert_properties(text if seed % 2 else text.encode("utf-8", "surrogateescape"))
