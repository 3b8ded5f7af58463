"""Program text -> IR, with lark's LALR parser; syntax problems become Diagnostics.

The parser reports what the grammar can see (tokens, suffix letters, names, header-dependent
syntax such as VP1.1's '+' sign); rules over the whole instruction or program live in
validate.py.
"""

from __future__ import annotations

import re
from bisect import bisect_right
from functools import lru_cache
from importlib import resources

from lark import Lark, Token, Tree
from lark.exceptions import UnexpectedCharacters, UnexpectedInput, UnexpectedToken

from .errors import Diagnostic
from .ir import Comment, DstReg, Instruction, Program, RegFile, Span, SrcReg
from .isa import ATTRIB_NAMES, COMPONENTS, OPCODES, OPTIONS, OUTPUT_INDEX, OpClass, Version

_CLASS_MARKERS = {"@ARL@": OpClass.ARL, "@VECTOR@": OpClass.VECTOR, "@SCALAR@": OpClass.SCALAR,
                  "@BIN@": OpClass.BIN, "@TRI@": OpClass.TRI}


@lru_cache(maxsize=1)
def _lark() -> Lark:
    text = resources.files(__package__).joinpath("grammar.lark").read_text()
    for marker, cls in _CLASS_MARKERS.items():
        names = [o.name for o in OPCODES.values() if o.cls is cls]
        text = text.replace(marker, " | ".join(f'"{n}"' for n in names))
    return Lark(text, parser="lalr", lexer="contextual", maybe_placeholders=False)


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


class _Positions:
    """Character offset -> byte offset, line and column, for any source text."""

    def __init__(self, source: str) -> None:
        self.source = source
        self.ascii = source.isascii()
        self.line_starts = [0] + [m.end() for m in re.finditer(r"\r\n|\r|\n", source)]

    def byte(self, pos: int) -> int:
        return pos if self.ascii else len(self.source[:pos].encode("utf-8"))

    def span(self, start: int, end: int) -> Span:
        line = bisect_right(self.line_starts, start)
        column = start - self.line_starts[line - 1] + 1
        return Span(self.byte(start), line, column, self.byte(end))

    def token(self, tok: Token, last: Token | None = None) -> Span:
        assert tok.start_pos is not None
        end = (last or tok).end_pos
        return self.span(tok.start_pos, end if end is not None else tok.start_pos)


def parse_raw(source: str | bytes, filename: str = "<program>"
              ) -> tuple[Program | None, list[Diagnostic]]:
    """Parse without judging the whole-program rules: (program or None, diagnostics)."""
    if isinstance(source, bytes):
        # The spec's program is an array of ubytes; latin-1 keeps one character per byte.
        source = source.decode("latin-1")
    pos = _Positions(source)
    if not source.startswith(tuple(v.value for v in Version)):
        # The header token is the program's magic number (NV_vertex_program issues list): it
        # must be the very first bytes, as Mesa also requires; not even whitespace or a
        # comment may precede it.
        start = len(source) - len(source.lstrip(" \t\r\n"))
        rest = source[start:]
        if rest.startswith(tuple(v.value for v in Version)) or (
                rest.startswith("#") and any(v.value in rest for v in Version)):
            span = pos.span(0, 0)
            return None, [Diagnostic("missing-header", "the header must be the very first "
                                     "characters of a program; move it above what comes "
                                     "before it", span.line, span.column, span.offset)]
    try:
        tree = _lark().parse(source)
    except UnexpectedInput as exc:
        return None, [_syntax_diagnostic(exc, source, pos)]
    builder = _Builder(pos)
    program = builder.program(tree, source, filename)
    return program, builder.diagnostics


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
    while begin > 0 and (source[begin - 1].isalnum() or source[begin - 1] == "_"):
        begin -= 1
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
    return repr(text) if text.isprintable() else f"character {ord(text):#04x}"


def _syntax_diagnostic(exc: UnexpectedInput, source: str, pos: _Positions) -> Diagnostic:
    if isinstance(exc, UnexpectedToken):
        tok = exc.token
        start = tok.start_pos if tok.type != "$END" and tok.start_pos is not None else len(source)
        expected = set(exc.expected)
    else:
        assert isinstance(exc, UnexpectedCharacters)
        start = exc.pos_in_stream
        expected = set(exc.allowed or ())
    span = pos.span(start, start)
    found = _found(source, start)

    def diag(code: str, message: str) -> Diagnostic:
        return Diagnostic(code, message, span.line, span.column, span.offset)

    if "HEADER" in expected:
        first = source[start:].split(None, 1)[0][:12] if source[start:].strip() else ""
        found = repr(first) if first else found
        return diag("missing-header",
                    f"a program must begin with !!VP1.0, !!VP1.1 or !!VSP1.0, found {found}")
    if start < len(source) and not source[start].isascii():
        return diag("bad-character", f"programs are ASCII; found {source[start]!r} "
                    f"(U+{ord(source[start]):04X}) outside a comment")
    if expected <= {"$END", "<END-OF-FILE>"}:
        return diag("text-after-end", f"nothing but comments may follow END, found {found}")
    if start >= len(source) and "END" in expected:
        return diag("missing-end", "expected END at the end of the program")
    glued = _glued_word(source, start)
    if glued and glued[:3] in OPCODES and expected & {"TEMP", "SIGN"}:
        at = pos.span(source.rindex(glued, 0, start + len(glued)), start)
        return Diagnostic("unknown-opcode", f"unknown opcode {glued!r}", at.line, at.column,
                          at.offset)
    expected = _refine_expected(source, start, expected)
    word = _WORD.match(source, start)
    if word and expected & _OPCODE_TERMINALS:
        text = word.group(0)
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

    def __init__(self, pos: _Positions) -> None:
        self.pos = pos
        self.diagnostics: list[Diagnostic] = []
        self.version = Version.VP10
        self.options: list[str] = []

    def error(self, code: str, message: str, span: Span) -> None:
        self.diagnostics.append(Diagnostic(code, message, span.line, span.column, span.offset))

    def program(self, tree: Tree, source: str, filename: str) -> Program:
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
        comments = tuple(
            Comment(m.group(0), self.pos.span(m.start(), m.end()).line)
            for m in _COMMENT.finditer(source))
        return Program(self.version, tuple(instructions), tuple(self.options), source,
                       filename, comments, self.pos.token(end))

    def option(self, node: Tree) -> None:
        keyword, name = node.children[0], node.children[1]
        assert isinstance(keyword, Token) and isinstance(name, Token)
        if self.version is not Version.VP11:
            self.error("option-not-allowed",
                       f"OPTION is a !!VP1.1 feature; this is a {self.version.value} program",
                       self.pos.token(keyword))
        elif str(name) not in OPTIONS:
            self.error("unknown-option",
                       f"unknown option {str(name)!r}; the only option is {OPTIONS[0]}",
                       self.pos.token(name))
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
        return Instruction(info.name, dst, srcs, self.pos.token(opcode, last))

    def suffix(self, node: Tree | None) -> tuple[str, Span] | None:
        if node is None:
            return None
        # §2.14.1.7: each component is a token of its own, so ".w z y x" is ".wzyx".
        parts = [t for t in node.children[1:] if isinstance(t, Token)]
        text = "".join(str(t) for t in parts)
        span = self.pos.token(parts[0], parts[-1])
        bad = sorted({ch for ch in text if ch not in COMPONENTS})
        if bad:
            self.error("bad-component",
                       f"{bad[0]!r} is not a component: components are x, y, z and w", span)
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
                           f"write mask '.{letters}' must name each component at most once, "
                           "in xyzw order", sspan)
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
                           f"{self.version.value} program", self.pos.token(start))
        reg = children[0]
        assert isinstance(reg, Tree)
        file, index, relative, span = self.reg(reg)
        if isinstance(start, Token) and start.type == "SIGN":
            span = Span(self.pos.token(start).offset, self.pos.token(start).line,
                        self.pos.token(start).column, span.end)
        suffix_node = children[1] if len(children) > 1 else None
        suffix = self.suffix(suffix_node)  # type: ignore[arg-type]
        swizzle = (0, 1, 2, 3)
        if scalar:
            if suffix_node is None:
                self.error("missing-scalar-suffix",
                           f"{opcode} takes a scalar operand: select one component, e.g. "
                           f"'{reg_text(reg)}.x'", span)
            elif suffix is not None:
                letters, sspan = suffix
                if len(letters) != 1:
                    self.error("scalar-swizzle", f"{opcode} takes a scalar operand: write one "
                               f"component, not '.{letters}'", sspan)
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
                self.error("bad-swizzle", f"a swizzle names 1 or 4 components; '.{letters}' "
                           f"names {len(letters)}", sspan)
        return SrcReg(file, index, swizzle, negate, relative, span)

    def reg(self, node: Tree) -> tuple[RegFile, int, bool, Span]:
        toks = [t for t in node.children if isinstance(t, Token)]
        first, last = toks[0], toks[-1]
        span = self.pos.token(first, last)
        if node.data == "relreg":
            comp = toks[4]
            if str(comp) != "x":
                self.error("bad-address-component",
                           f"the address register has one component: write 'A0.x', "
                           f"not 'A0.{comp}'", self.pos.token(comp))
            offset = 0
            if len(toks) == 8:
                sign, number = toks[5], toks[6]
                offset = int(str(number)) * (-1 if str(sign) == "-" else 1)
                if self.version is Version.VP11 and "NV_position_invariant" in self.options:
                    self.error("relative-offset-position-invariant",
                               "a position-invariant program may only address c[A0.x], "
                               "without an offset", self.pos.token(sign, number))
            return RegFile.PARAM, offset, True, span
        kind = first.type
        if kind == "TEMP":
            text = str(first)
            if text != f"R{int(text[1:])}":
                self.error("unknown-register", f"{text!r} is not a register; temporaries are "
                           "R0 to R11", span)
                return RegFile.TEMP, -1, False, span
            return RegFile.TEMP, int(text[1:]), False, span
        if kind == "ADDR":
            return RegFile.ADDRESS, 0, False, span
        inner = toks[2]
        if kind == "CREG":
            return RegFile.PARAM, int(str(inner)), False, span
        if kind == "VREG":
            if inner.type == "INT":
                return RegFile.ATTRIB, int(str(inner)), False, span
            if str(inner) in ATTRIB_NAMES:
                return RegFile.ATTRIB, ATTRIB_NAMES[str(inner)], False, span
            self.error("unknown-attribute", f"unknown vertex attribute v[{inner}]; use 0-15 "
                       "or " + ", ".join(ATTRIB_NAMES), self.pos.token(inner))
            return RegFile.ATTRIB, -1, False, span
        if str(inner) in OUTPUT_INDEX:
            return RegFile.OUTPUT, OUTPUT_INDEX[str(inner)], False, span
        self.error("unknown-output", f"unknown output register o[{inner}]; outputs are "
                   + ", ".join(OUTPUT_INDEX), self.pos.token(inner))
        return RegFile.OUTPUT, -1, False, span


def reg_text(node: Tree) -> str:
    return "".join(str(t) for t in node.children if isinstance(t, Token))
