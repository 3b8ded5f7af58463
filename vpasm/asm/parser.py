"""Program text -> IR, with lark's LALR parser; syntax problems become Diagnostics.

The parser reports what the grammar can see (tokens, suffix letters, names, header-dependent
syntax such as VP1.1's '+' sign); rules over the whole instruction or program live in
validate.py. `load` does both and is what the API calls.

Checking is linear in the text's length and its cost is bounded for any text: a program may
have at most 128 instructions, so a text with many more statements is parsed only up to the
first instruction past the limit (the rest is counted, not parsed); positions come from
`text.Positions`; numbers longer than any register number are not converted to int.
"""

from __future__ import annotations

import re
from functools import lru_cache
from importlib import resources

from lark import Lark, Token, Tree
from lark.exceptions import UnexpectedCharacters, UnexpectedInput, UnexpectedToken

from .errors import Diagnostic, InputError, sort_key
from .ir import Comment, DstReg, Instruction, Program, RegFile, Span, SrcReg
from .isa import (
    ATTRIB_NAMES,
    COMPONENTS,
    MAX_INSTRUCTIONS,
    NUM_ATTRIBS,
    NUM_PARAMS,
    NUM_TEMPS,
    OPCODES,
    OPTIONS,
    OUTPUT_INDEX,
    REL_OFFSET_MAX,
    REL_OFFSET_MIN,
    OpClass,
    Version,
)
from .text import BAD_SURROGATE, Positions, source_text
from .validate import validate

_CLASS_MARKERS = {"@ARL@": OpClass.ARL, "@VECTOR@": OpClass.VECTOR, "@SCALAR@": OpClass.SCALAR,
                  "@BIN@": OpClass.BIN, "@TRI@": OpClass.TRI}


@lru_cache(maxsize=2)
def _lark(cached: bool = True) -> Lark:
    """The parser. ``cached=False``: built from the grammar here, never from the tables file
    (a Lark loaded from it has no ``grammar``, which tools such as hypothesis' ``from_lark``
    read)."""
    text = resources.files(__package__).joinpath("grammar.lark").read_text()
    for marker, cls in _CLASS_MARKERS.items():
        names = [o.name for o in OPCODES.values() if o.cls is cls]
        text = text.replace(marker, " | ".join(f'"{n}"' for n in names))
    # The LALR tables from a file, so that a new process loads them (~15 ms) instead of building
    # them (~200 ms); lark checks the grammar's hash on the file's first line and rebuilds (and
    # rewrites it) when they differ or the file is unreadable.
    return Lark(text, parser="lalr", lexer="contextual", maybe_placeholders=False,
                cache=_grammar_cache() if cached else False)


def _grammar_cache() -> str | bool:
    """The file of the tables: in vpasm's cache folder (``VPASM_CACHE_DIR``, else
    ``$XDG_CACHE_HOME/vpasm`` or ``~/.cache/vpasm``; ``VPASM_CACHE_DIR=`` with no value: none),
    not lark's default in the shared temp folder, since lark unpickles it. False (no cache)
    where the folder cannot be made or written."""
    from .._io import cache_folder

    folder = cache_folder("grammar")
    return str(folder / "vp.lark-tables") if folder is not None else False


# What each terminal is called in a message.
_TERMINAL_WORDS = {
    "HEADER": "!!VP1.0, !!VP1.1 or !!VSP1.0", "END": "END", "OPTION": "OPTION",
    "TEMP": "a register", "ADDR": "a register", "VREG": "a register", "OREG": "a register",
    "CREG": "a register", "INT": "a number", "NAME": "a name",
    "LETTERS": "a component (x, y, z or w)", "SIGN": "'-'", "DOT": "'.'", "COMMA": "','",
    "SEMI": "';'", "LBRACK": "'['", "RBRACK": "']'", "$END": "the end of the program",
    "<END-OF-FILE>": "the end of the program",
}
_OPCODE_TERMINALS = {"ARLOP", "VECTOROP", "SCALAROP", "BINOP", "TRIOP"}
_WORD = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")
_COMMENT = re.compile(r"#[^\n\r]*")
_HEADERS = tuple(v.value for v in Version)
_NOT_COMPONENT = re.compile(f"[^{COMPONENTS}]")
#: A number with more significant digits than this is out of range for every register file
#: (and is not converted: Python refuses int() of more than 4300 digits).
_MAX_DIGITS = 9
#: Instructions parsed at most: one past the larger limit, enough to judge every limit.
_KEEP = MAX_INSTRUCTIONS + 1
# One statement up to its ';', comments skipped; possessive (Python 3.11), so that a long run
# of text costs one pass and no backtracking state.
_STATEMENT = re.compile(r"(?:[^;#]++|#[^\n\r]*+)*+;")
# At a statement's start the lexer reads "OPTION" as the keyword whatever follows ("OPTIONX;"
# is OPTION and the name X), so this must not ask for a word boundary.
_OPTION_AHEAD = re.compile(r"(?:[ \t\r\n]++|#[^\n\r]*+)*+OPTION")
# The option statements of a !!VP1.1 program, the plain repeats of its one option among them.
_SIMPLE_OPTION = r"OPTION[ \t]++NV_position_invariant[ \t]*+;"
_OPTION_REGION = re.compile(rf"(?:[ \t\r\n]++|#[^\n\r]*+|{_SIMPLE_OPTION})*+")
_OPTION_OR_COMMENT = re.compile(rf"#[^\n\r]*+|{_SIMPLE_OPTION}")


def clip(text: str, limit: int = 24) -> str:
    """``text`` cut to ``limit`` characters with '…' (a message never quotes a whole 5 MB
    word)."""
    return text if len(text) <= limit else text[:limit] + "…"


def load(source: object, filename: str = "<program>", *, comments: bool = True,
         dialect: str | None = None) -> tuple[Program | None, list[Diagnostic], str]:
    """Parse and validate: (the program, or None if it could not be parsed; every diagnostic,
    first error first; the program text). ``comments=False`` skips collecting the comments
    (only the printer needs them). A ``source`` that is not text is an `InputError`.

    ``dialect`` (`vpasm.asm.dialects.DIALECTS`) says which text this is; by default its header
    says: ``!!VP1.x``/``!!VSP1.0``, a Direct3D version line (``vs.1.1``, ``xvs.1.1`` ...) or
    the nv2a-vsh marker. Every dialect lowers to the same IR and meets the same validator."""
    from . import dialects

    text = source_text(source)
    if dialect is not None:
        dialect = dialects.check_name(dialect)
    if not isinstance(filename, str):
        raise InputError(f"filename must be a str, not {type(filename).__name__}")
    bad = BAD_SURROGATE.search(text)
    if bad:
        # Not encodable: the text has no byte offsets past this point. The prefix before it
        # encodes, so the position of the surrogate itself is well defined.
        pos = Positions(text[:bad.start()])
        line, column = pos.line_column(bad.start())
        return None, [Diagnostic("bad-character", f"U+{ord(bad.group()):04X} is a lone "
                                 "surrogate, not a character: a program must be encodable as "
                                 "UTF-8", line, column, pos.length)], text
    pos = Positions(text)
    chosen = dialect or (None if text.startswith(_HEADERS) else dialects.detect(text))
    if chosen is not None and chosen != "vp":
        program, diagnostics = dialects.load(text, filename, chosen, pos, comments)
        if program is not None:
            diagnostics = diagnostics + validate(program)
        return program, sorted(diagnostics, key=sort_key), text
    program, diagnostics, total = _parse(text, pos, filename, comments)
    if program is not None:
        diagnostics = diagnostics + validate(program, instruction_count=total)
    return program, sorted(diagnostics, key=sort_key), text


def _cut(text: str) -> tuple[int, int] | None:
    """Where to stop parsing a text with more than `_KEEP` instructions: (the index just past
    the `_KEEP`-th instruction's ';', how many instruction statements the whole text has).
    None when the text has no more than that. Every ';' outside a comment is a statement's end
    (no token contains ';' or '#'), and a statement that begins with OPTION is no instruction."""
    if text.count(";") <= _KEEP:
        return None
    header = next((h for h in _HEADERS if text.startswith(h)), None)
    if header is None:
        return None  # lark stops at the first token
    start, n = len(header), 0
    while n < _KEEP:
        m = _STATEMENT.match(text, start)  # match, not search: a failure costs one pass
        if m is None:
            return None
        if not _OPTION_AHEAD.match(text, start):
            n += 1
        start = m.end()
    rest = text[start:]
    return start, n + (_COMMENT.sub("", rest) if "#" in rest else rest).count(";")


def _blank_repeated_options(text: str) -> str:
    """``text`` with the plain repeats of ``OPTION NV_position_invariant;`` at the start of a
    !!VP1.1 program (after the first) turned into spaces. The VP1.1 grammar allows any number
    of them and each means nothing new, so lark need not read them: a text of a million is then
    as quick to check as one. Positions do not move (a repeat has no line break in it)."""
    if not text.startswith(Version.VP11.value) or text.count("OPTION") < 8:
        return text
    start = len(Version.VP11.value)
    region = _OPTION_REGION.match(text, start)
    assert region is not None  # the pattern matches the empty string
    parts, last, seen = [], start, False
    for m in _OPTION_OR_COMMENT.finditer(text, start, region.end()):
        if m.group().startswith("#"):
            continue
        if seen:
            parts += [text[last:m.start()], " " * (m.end() - m.start())]
            last = m.end()
        seen = True
    return text[:start] + "".join(parts) + text[last:] if parts else text


def _parse(text: str, pos: Positions, filename: str, comments: bool
           ) -> tuple[Program | None, list[Diagnostic], int | None]:
    """(program or None, the parser's diagnostics, the whole text's instruction count when
    only its first instructions were parsed)."""
    if not text.startswith(_HEADERS):
        # The header token is the program's magic number (NV_vertex_program issues list): it
        # must be the very first bytes, as Mesa also requires; not even whitespace or a
        # comment may precede it.
        start = len(text) - len(text.lstrip(" \t\r\n"))
        if text.startswith(_HEADERS, start) or (
                text.startswith("#", start) and any(h in text for h in _HEADERS)):
            return None, [Diagnostic("missing-header", "the header must be the very first "
                                     "characters of a program; move it above what comes "
                                     "before it", 1, 1, 0)], None
    cut = _cut(text)
    # Past the limit, the statements that follow are counted, not parsed: END stands in for
    # them, so that lark sees a whole program.
    head = text if cut is None else text[:cut[0]] + "END"
    head = _blank_repeated_options(head)
    try:
        tree = _lark().parse(head)
    except UnexpectedInput as exc:
        return None, [_syntax_diagnostic(exc, text, pos)], None
    builder = _Builder(pos)
    program = builder.program(tree, text, filename,
                              (len(head) if cut is None else cut[0]) if comments else 0)
    return program, builder.diagnostics, None if cut is None else cut[1]


# ---------------------------------------------------------------------------- syntax errors

def _describe_expected(expected: set[str]) -> str:
    words: list[str] = []
    if expected & _OPCODE_TERMINALS:
        words.append("an instruction")
    for name in sorted(expected - _OPCODE_TERMINALS, key=lambda n: (n == "$END", n)):
        word = _TERMINAL_WORDS.get(name, name)
        if word not in words:
            words.append(word)
    if "'-'" in words and "a register" in words:
        words.remove("'-'")
    if len(words) == 1:
        return words[0]
    return ", ".join(words[:-1]) + " or " + words[-1]


def _glued_word(source: str, start: int) -> str:
    """The identifier around ``start`` when the error is inside one (``MOVE`` read as MOV+E)."""
    if not (0 < start < len(source)) or not (source[start - 1].isalnum() and
                                            source[start].isalnum()):
        return ""
    begin = start
    # An opcode is three or four letters: a longer run before ``start`` is no glued opcode
    # (and walking back over a 5 MB word character by character would cost seconds).
    while begin > max(0, start - 8) and (source[begin - 1].isalnum() or
                                          source[begin - 1] == "_"):
        begin -= 1
    if begin > 0 and (source[begin - 1].isalnum() or source[begin - 1] == "_"):
        return ""
    m = _WORD.match(source, begin)
    return m.group(0) if m else ""


def _refine_expected(source: str, start: int, expected: set[str]) -> set[str]:
    """LALR merges the states after a source operand, so it expects ',' and ';' alike; the
    opcode and the commas already written say which one the instruction really needs."""
    if not {"COMMA", "SEMI"} <= expected:
        return expected
    text = _COMMENT.sub(lambda m: " " * len(m.group(0)), source[:start])
    begin = max(text.rfind(";"), 0)
    words = _WORD.findall(text[begin:])
    opcode = next((w for w in words if w in OPCODES), None)
    if opcode is None:
        return expected
    commas = text[begin:].count(",")
    keep = "SEMI" if commas >= OPCODES[opcode].nsrc else "COMMA"
    return expected - {"COMMA", "SEMI", "DOT"} | {keep}


def _found(source: str, start: int) -> str:
    if start >= len(source):
        return "the end of the program"
    word = _WORD.match(source, start)
    text = word.group(0) if word else source[start]
    if text.isprintable():
        return repr(clip(text))
    return _character(text)


def _character(ch: str) -> str:
    """An unprintable or non-ASCII character as a message names it."""
    code = ord(ch)
    if 0xDC80 <= code <= 0xDCFF:
        return f"byte {code - 0xDC00:#04x} (not UTF-8)"
    if ch.isprintable():
        return f"{ch!r} (U+{code:04X})"
    return f"character {code:#04x}"


def _syntax_diagnostic(exc: UnexpectedInput, source: str, pos: Positions) -> Diagnostic:
    if isinstance(exc, UnexpectedToken):
        tok = exc.token
        start = tok.start_pos if tok.type != "$END" and tok.start_pos is not None else len(source)
        expected = set(exc.expected)
    else:
        assert isinstance(exc, UnexpectedCharacters)
        start = exc.pos_in_stream
        expected = set(exc.allowed or ())
    start = min(start, len(source))
    line, column = pos.line_column(start)
    offset = pos.byte(start)
    found = _found(source, start)

    def diag(code: str, message: str) -> Diagnostic:
        return Diagnostic(code, message, line, column, offset)

    if "HEADER" in expected:
        first = re.compile(r"[ \t\r\n]*([^ \t\r\n]{1,12})").match(source, start)
        found = repr(first.group(1)) if first else found
        return diag("missing-header",
                    f"a program must begin with !!VP1.0, !!VP1.1 or !!VSP1.0, found {found}")
    if start < len(source) and not source[start].isascii():
        return diag("bad-character", f"programs are ASCII; found {_character(source[start])} "
                    "outside a comment")
    if expected <= {"$END", "<END-OF-FILE>"}:
        return diag("text-after-end", f"nothing but comments may follow END, found {found}")
    if start >= len(source) and "END" in expected:
        return diag("missing-end", "expected END at the end of the program")
    glued = _glued_word(source, start)
    if glued and glued[:3] in OPCODES and expected & {"TEMP", "SIGN"}:
        at = pos.span(source.rindex(glued, 0, start + len(glued)), start)
        return Diagnostic("unknown-opcode", f"unknown opcode {clip(glued)!r}", at.line,
                          at.column, at.offset)
    expected = _refine_expected(source, start, expected)
    word = _WORD.match(source, start)
    if word and expected & _OPCODE_TERMINALS:
        text = clip(word.group(0))
        if text.upper() in OPCODES:
            return diag("lowercase-opcode",
                        f"opcodes are upper case: write {text.upper()!r}, not {text!r}")
        if text == "OPTION":
            return diag("misplaced-option", "OPTION lines must come before the first "
                        "instruction")
        if text == "END":
            return diag("empty-program", "a program needs at least one instruction before END")
        if text.upper() == "END":
            return diag("lowercase-end", f"write 'END', not {text!r}")
        return diag("unknown-opcode", f"unknown opcode {text!r}; expected "
                    f"{_describe_expected(expected)}")
    hint = ""
    if word and "TEMP" in expected:
        text = word.group(0)
        if re.fullmatch(r"r[0-9]+|V|C|O|a0", text):
            hint = " (register names are case-sensitive)"
    return diag("syntax-error", f"expected {_describe_expected(expected)}, found {found}{hint}")


# ---------------------------------------------------------------------------- tree -> IR

class _Builder:
    """Walks lark's tree into IR nodes, noting token-level problems on the way."""

    def __init__(self, pos: Positions) -> None:
        self.pos = pos
        self.diagnostics: list[Diagnostic] = []
        self.version = Version.VP10
        self.options: list[str] = []
        self.option_lines: list[int] = []

    def error(self, code: str, message: str, span: Span) -> None:
        self.diagnostics.append(Diagnostic(code, message, span.line, span.column, span.offset))

    def token(self, tok: Token, last: Token | None = None) -> Span:
        assert tok.start_pos is not None
        end = (last or tok).end_pos
        return self.pos.span(tok.start_pos, end if end is not None else tok.start_pos)

    def program(self, tree: Tree, source: str, filename: str, comments_upto: int) -> Program:
        """The IR of ``tree``; the comments in ``source[:comments_upto]`` ride along."""
        children = tree.children
        header, end = children[0], children[-1]
        assert isinstance(header, Token) and isinstance(end, Token)
        self.version = Version(str(header))
        instructions = []
        for node in children[1:-1]:
            assert isinstance(node, Tree)
            if node.data == "option":
                self.option(node)
            else:
                instructions.append(self.instruction(node))
        found = list(_COMMENT.finditer(source, 0, comments_upto))
        lines = self.pos.lines_of([m.start() for m in found])
        comments = tuple(Comment(m.group(0), line) for m, line in zip(found, lines, strict=True))
        return Program(self.version, tuple(instructions), tuple(self.options), source,
                       filename, comments, self.token(end), tuple(self.option_lines))

    def option(self, node: Tree) -> None:
        keyword, name = node.children[0], node.children[1]
        assert isinstance(keyword, Token) and isinstance(name, Token)
        self.option_lines.append(self.token(keyword).line)
        if self.version is not Version.VP11:
            self.error("option-not-allowed",
                       f"OPTION is a !!VP1.1 feature; this is a {self.version.value} program",
                       self.token(keyword))
        elif str(name) not in OPTIONS:
            self.error("unknown-option",
                       f"unknown option {clip(str(name))!r}; the only option is {OPTIONS[0]}",
                       self.token(name))
        elif str(name) not in self.options:  # <optionSequence> may repeat an option
            self.options.append(str(name))

    def instruction(self, node: Tree) -> Instruction:
        opcode = node.children[0]
        assert isinstance(opcode, Token)
        info = OPCODES[str(opcode)]
        operands = [c for c in node.children if isinstance(c, Tree)]
        dst = self.dst(operands[0])
        srcs = tuple(self.src(t, info.scalar_source, str(opcode)) for t in operands[1:])
        last = node.children[-1]
        assert isinstance(last, Token)
        return Instruction(info.name, dst, srcs, self.token(opcode, last))

    def suffix(self, node: Tree | None) -> tuple[str, Span] | None:
        if node is None:
            return None
        # §2.14.1.7: each component is a token of its own, so ".w z y x" is ".wzyx".
        parts = [t for t in node.children[1:] if isinstance(t, Token)]
        text = "".join(str(t) for t in parts)
        span = self.token(parts[0], parts[-1])
        for tok in parts:
            bad = _NOT_COMPONENT.search(str(tok))
            if bad is not None:
                # The caret goes under the first letter that is not a component ('k' in .yzkw).
                assert tok.start_pos is not None
                at = tok.start_pos + bad.start()
                self.error("bad-component", f"{bad.group()!r} is not a component: "
                           "components are x, y, z and w", self.pos.span(at, at + 1))
                return None
        return text, span

    def dst(self, node: Tree) -> DstReg:
        reg = node.children[0]
        assert isinstance(reg, Tree)
        file, index, relative, span = self.reg(reg)
        if relative:
            self.error("relative-write", "relative addressing is only allowed for reading c[]",
                       span)
        mask = "xyzw"
        suffix = self.suffix(node.children[1] if len(node.children) > 1 else None)  # type: ignore[arg-type]
        if suffix is not None:
            letters, sspan = suffix
            if len(set(letters)) != len(letters) or list(letters) != sorted(
                    letters, key=COMPONENTS.index):
                self.error("bad-write-mask",
                           f"write mask '.{clip(letters)}' must name each component at most "
                           "once, in xyzw order", sspan)
            else:
                mask = letters
        return DstReg(file, index, mask, span)

    def src(self, node: Tree, scalar: bool, opcode: str) -> SrcReg:
        children = list(node.children)
        negate = False
        start = children[0]
        if isinstance(start, Token) and start.type == "SIGN":
            children.pop(0)
            negate = str(start) == "-"
            if str(start) == "+" and self.version is not Version.VP11:
                self.error("plus-sign", f"a '+' sign is a !!VP1.1 feature; this is a "
                           f"{self.version.value} program", self.token(start))
        reg = children[0]
        assert isinstance(reg, Tree)
        file, index, relative, span = self.reg(reg)
        if isinstance(start, Token) and start.type == "SIGN":
            sign = self.token(start)
            span = Span(sign.offset, sign.line, sign.column, span.end)
        suffix_node = children[1] if len(children) > 1 else None
        suffix = self.suffix(suffix_node)  # type: ignore[arg-type]
        swizzle = (0, 1, 2, 3)
        if scalar:
            if suffix_node is None:
                self.error("missing-scalar-suffix",
                           f"{opcode} takes a scalar operand: select one component, e.g. "
                           f"'{clip(reg_text(reg), 40)}.x'", span)
            elif suffix is not None:
                letters, sspan = suffix
                if len(letters) != 1:
                    self.error("scalar-swizzle", f"{opcode} takes a scalar operand: write one "
                               f"component, not '.{clip(letters)}'", sspan)
                else:
                    swizzle = (COMPONENTS.index(letters),) * 4
        elif suffix is not None:
            letters, sspan = suffix
            if len(letters) == 1:
                swizzle = (COMPONENTS.index(letters),) * 4
            elif len(letters) == 4:
                a, b, c, d = (COMPONENTS.index(ch) for ch in letters)
                swizzle = (a, b, c, d)
            else:
                self.error("bad-swizzle", f"a swizzle names 1 or 4 components; "
                           f"'.{clip(letters)}' names {len(letters)}", sspan)
        return SrcReg(file, index, swizzle, negate, relative, span)

    def number(self, tok: Token) -> int | None:
        """The value of an ASCII digit string (a TEMP's digits or an INT), or None when it has
        more significant digits than any register number (then the caller reports it)."""
        text = str(tok)
        assert text.isascii() and text.isdigit()  # the grammar's [0-9]: no Unicode digits
        digits = text.lstrip("0") or "0"
        return None if len(digits) > _MAX_DIGITS else int(digits)

    def too_long(self, code: str, what: str, rule: str, span: Span) -> None:
        self.error(code, f"{what} does not exist; {rule}", span)

    def reg(self, node: Tree) -> tuple[RegFile, int, bool, Span]:
        toks = [t for t in node.children if isinstance(t, Token)]
        first, last = toks[0], toks[-1]
        span = self.token(first, last)
        if node.data == "relreg":
            comp = toks[4]
            if str(comp) != "x":
                self.error("bad-address-component",
                           f"the address register has one component: write 'A0.x', "
                           f"not 'A0.{clip(str(comp))}'", self.token(comp))
            offset = 0
            if len(toks) == 8:
                sign, number = toks[5], toks[6]
                value = self.number(number)
                if value is None:
                    # Reported here; -1, a legal offset, keeps validate from reporting it again
                    # with a made-up number.
                    self.error("offset-out-of-range", f"relative offset {sign}"
                               f"{clip(str(number), 12)} ({len(str(number))} digits) is out of "
                               f"range; offsets run from {REL_OFFSET_MIN} to +{REL_OFFSET_MAX}",
                               span)
                    offset = -1
                else:
                    offset = value * (-1 if str(sign) == "-" else 1)
                if self.version is Version.VP11 and "NV_position_invariant" in self.options:
                    self.error("relative-offset-position-invariant",
                               "a position-invariant program may only address c[A0.x], "
                               "without an offset", self.token(toks[5], toks[6]))
            return RegFile.PARAM, offset, True, span
        kind = first.type
        if kind == "TEMP":
            text = str(first)
            digits = Token("INT", text[1:])
            value = self.number(digits)
            if text[1:] != "0" and text[1] == "0":
                self.error("unknown-register", f"{clip(text)!r} is not a register; "
                           "temporaries are R0 to R11", span)
                return RegFile.TEMP, -1, False, span
            if value is None:
                self.too_long("temp-out-of-range", f"{clip(text, 12)} ({len(text) - 1} digits)",
                              f"temporaries are R0 to R{NUM_TEMPS - 1}", span)
                return RegFile.TEMP, -1, False, span
            return RegFile.TEMP, value, False, span
        if kind == "ADDR":
            return RegFile.ADDRESS, 0, False, span
        inner = toks[2]
        if kind == "CREG":
            value = self.number(inner)
            if value is None:
                self.too_long("param-out-of-range", f"c[{clip(str(inner), 12)}] "
                              f"({len(str(inner))} digits)", "program parameters are c[0] to "
                              f"c[{NUM_PARAMS - 1}]", span)
                return RegFile.PARAM, -1, False, span
            return RegFile.PARAM, value, False, span
        if kind == "VREG":
            if inner.type == "INT":
                value = self.number(inner)
                if value is None:
                    self.too_long("attribute-out-of-range", f"v[{clip(str(inner), 12)}] "
                                  f"({len(str(inner))} digits)", "vertex attributes are v[0] "
                                  f"to v[{NUM_ATTRIBS - 1}]", span)
                    return RegFile.ATTRIB, -1, False, span
                return RegFile.ATTRIB, value, False, span
            if str(inner) in ATTRIB_NAMES:
                return RegFile.ATTRIB, ATTRIB_NAMES[str(inner)], False, span
            self.error("unknown-attribute", f"unknown vertex attribute v[{clip(str(inner))}]; "
                       "use 0-15 or " + ", ".join(ATTRIB_NAMES), self.token(inner))
            return RegFile.ATTRIB, -1, False, span
        if str(inner) in OUTPUT_INDEX:
            return RegFile.OUTPUT, OUTPUT_INDEX[str(inner)], False, span
        self.error("unknown-output", f"unknown output register o[{clip(str(inner))}]; outputs "
                   "are " + ", ".join(OUTPUT_INDEX), self.token(inner))
        return RegFile.OUTPUT, -1, False, span


def reg_text(node: Tree) -> str:
    return "".join(str(t) for t in node.children if isinstance(t, Token))
