"""The Direct3D front end: vs.1.0, vs.1.1 (DirectX 8; DirectX 9's vs_1_1), and the Xbox's
xvs.1.1 and xvss.1.1, lowered to vpasm's IR (`vpasm.asm.ir`).

The text is read in three steps: the C preprocessor where the file has directives
(`preprocess`), the lark grammar ``d3d.lark`` (one statement a line), and this module, which
checks each statement against the version named in the header and lowers it: registers to
their VP1.x files (``v3`` is v[3], ``c[a0.x + 4]`` is c[A0.x+4], ``oD0`` is o[COL0]),
``mov a0.x, s`` to ARL, ``expp``/``logp`` to EXP/LOG, ``sub`` to SUB (xvs.1.1) or ADD with the
second source negated (vs.1.x, whose VP1.0 has no SUB), the macros to the instructions each
expands to (`macros`), ``def`` to `Program.defines`. The program is then checked by the same
validator as a VP1.x program (`validate`), so every VP1.x rule holds with its own code; the
rules that are Direct3D's own have codes starting ``d3d-`` (``xvs-`` for the Xbox's).

Versions map onto program kinds: vs.1.0 and vs.1.1 are !!VP1.0 programs, xvs.1.1 a !!VP1.1
program (it has DPH and RCC), xvss.1.1 a vertex state program (!!VSP1.0).
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from functools import lru_cache
from importlib import resources

from lark import Lark, Token, Tree
from lark.exceptions import UnexpectedCharacters, UnexpectedInput, UnexpectedToken

from ..ir import NOWHERE, Comment, DstReg, Instruction, Program, RegFile, Span, SrcReg
from ..isa import COMPONENTS, NUM_ATTRIBS, NUM_PARAMS, NUM_TEMPS, OUTPUT_INDEX, Version
from ..text import Positions
from . import macros
from .common import D3D_OUTPUTS, VS10, VS11, XVS, XVSS, Sink, too_many_statements
from .preprocess import needs_preprocessor, preprocess


@lru_cache(maxsize=1)
def _lark() -> Lark:
    text = resources.files(__package__).joinpath("d3d.lark").read_text()
    return Lark(text, parser="lalr", lexer="contextual", maybe_placeholders=False,
                propagate_positions=True)


#: Header spellings -> dialect.
HEADERS = {"vs.1.0": VS10, "vs_1_0": VS10, "vs.1.1": VS11, "vs_1_1": VS11, "xvs.1.1": XVS,
           "xvss.1.1": XVSS}
VERSIONS = {VS10: Version.VP10, VS11: Version.VP10, XVS: Version.VP11, XVSS: Version.VSP10}
#: Direct3D mnemonics that are one VP1.x instruction.
DIRECT = {"mov": "MOV", "add": "ADD", "mul": "MUL", "mad": "MAD", "dp3": "DP3", "dp4": "DP4",
          "dst": "DST", "lit": "LIT", "min": "MIN", "max": "MAX", "slt": "SLT", "sge": "SGE",
          "rcp": "RCP", "rsq": "RSQ", "expp": "EXP", "logp": "LOG", "sub": "SUB"}
#: The Xbox's additions (NV_vertex_program1_1's DPH and RCC, which the NV2A has).
XBOX = {"dph": "DPH", "rcc": "RCC"}
#: Instructions taking one scalar (replicate-swizzled) source.
SCALAR = {"rcp", "rsq", "expp", "logp", "exp", "log", "rcc"}
_SOURCES = {"mov": 1, "add": 2, "mul": 2, "mad": 3, "dp3": 2, "dp4": 2, "dst": 2, "lit": 1,
            "min": 2, "max": 2, "slt": 2, "sge": 2, "rcp": 1, "rsq": 1, "expp": 1, "logp": 1,
            "sub": 2, "dph": 2, "rcc": 1, **{m: 2 for m in macros.MATRIX}, "exp": 1,
            "log": 1, "frc": 1}
_REG = re.compile(r"(r|v|c|ot|od|ob)([0-9]+)")
_LETTERS = {"x": "x", "y": "y", "z": "z", "w": "w", "r": "x", "g": "y", "b": "z", "a": "w"}
_COMMENT = re.compile(r";[^\r\n]*|//[^\r\n]*")
_LINE = re.compile(r"[^\r\n]+")


@dataclass(frozen=True)
class Operand:
    """One operand as written: a register (file, index, relative, swizzle letters, sign) or a
    number (def's values)."""

    span: Span
    text: str
    file: RegFile | None = None
    index: int = -1
    relative: bool = False
    letters: str | None = None
    letters_span: Span = NOWHERE
    negate: bool = False
    number: float | None = None


@dataclass(frozen=True)
class Statement:
    op: str
    operands: tuple[Operand, ...]
    span: Span
    op_span: Span


def detect(text: str) -> str | None:
    """The Direct3D dialect a text's header names (its first word after blank lines, comments
    and preprocessor lines), or None."""
    for m in _LINE.finditer(text):  # lazily: the header is near the top
        body = _COMMENT.sub("", m.group()).strip()
        if not body or body.startswith(("#", "/*", "*")):
            continue
        word = body.split()[0].lower()
        return HEADERS.get(word)
    return None


def load(text: str, filename: str, pos: Positions, forced: str | None = None,
         comments: bool = True) -> tuple[Program | None, list]:
    """(the program or None, every diagnostic the front end found). The validator runs
    after this, on the program."""
    sink = Sink(pos)
    if too_many_statements(text, sink):
        return None, sink.diagnostics
    grammar_text = text
    if needs_preprocessor(text):
        grammar_text, line_map, errors = preprocess(text, filename)
        for diag in errors:  # these name the lines of the text as given
            sink.add(diag.code, diag.message, sink.span_at(diag.line, 1, 1))
        if errors:
            return None, sink.diagnostics
        sink.line_map = line_map
    grammar_text, pragmas = _take_pragmas(grammar_text)
    try:
        tree = _lark().parse(grammar_text)
    except UnexpectedInput as exc:
        _syntax(sink, exc, grammar_text)
        return None, sink.diagnostics
    header = tree.children[0]
    assert isinstance(header, Tree)
    htok = header.children[0]
    assert isinstance(htok, Token)
    dialect = HEADERS[str(htok).lower()]
    if forced is not None and forced != dialect:
        sink.add("dialect-mismatch", f"--dialect {forced} was asked for, but the header says "
                 f"{htok}", sink.token_span(htok))
        return None, sink.diagnostics
    builder = _Builder(sink, dialect)
    for line, text_ in pragmas:
        builder.pragma(line, text_)
    statements = [builder.statement(t) for t in tree.children[1:] if isinstance(t, Tree)]
    program = builder.program([s for s in statements if s is not None], text, filename,
                              comments)
    return program, sink.diagnostics


_PRAGMA_LINE = re.compile(r"^[ \t]*#[ \t]*pragma\b([^\r\n]*)", re.MULTILINE)


def _take_pragmas(text: str) -> tuple[str, list[tuple[int, str]]]:
    """The text with its #pragma lines blanked (the grammar has none), and each one's line and
    words."""
    if "pragma" not in text:
        return text, []
    matches = list(_PRAGMA_LINE.finditer(text))
    lines = Positions(text).lines_of([m.start() for m in matches])
    found = [(line, m.group(1).strip()) for m, line in zip(matches, lines, strict=True)]
    return _PRAGMA_LINE.sub(lambda m: " " * len(m.group()), text), found


_WORDS = {"NAME": "a name", "NUMBER": "a number", "HEADER": "the header (vs.1.1, xvs.1.1 ...)",
          "COMMA": "','", "SIGN": "'-'", "DOT": "'.'", "LBRACK": "'['", "RBRACK": "']'",
          "_NL": "the end of the line", "$END": "the end of the program"}


def _syntax(sink: Sink, exc: UnexpectedInput, text: str) -> None:
    line, column = exc.line, exc.column
    if isinstance(exc, UnexpectedToken) and exc.token.type == "$END":
        sink.add("syntax", "the program ends too early", sink.span_at(line, column))
        return
    if isinstance(exc, UnexpectedCharacters):
        ch = text[exc.pos_in_stream] if exc.pos_in_stream < len(text) else ""
        sink.add("syntax", f"unexpected character {ch!r}", sink.span_at(line, column))
        return
    assert isinstance(exc, UnexpectedToken)
    expected = sorted({_WORDS.get(e, e) for e in exc.expected})
    got = "the end of the line" if exc.token.type == "_NL" else repr(str(exc.token)[:24])
    if "HEADER" in exc.expected:
        sink.add("missing-header", "a Direct3D shader starts with its version: vs.1.0, "
                 "vs.1.1, xvs.1.1 or xvss.1.1", sink.span_at(line, column))
        return
    sink.add("syntax", f"unexpected {got}; expected " + " or ".join(expected),
             sink.span_at(line, column, len(str(exc.token)) or 1))


class _Builder:
    def __init__(self, sink: Sink, dialect: str) -> None:
        self.sink = sink
        self.dialect = dialect
        self.version = VERSIONS[dialect]
        self.xbox = dialect in (XVS, XVSS)
        self.defines: dict[int, tuple[float, float, float, float]] = {}
        self.seen_instruction = False

    def error(self, code: str, message: str, span: Span) -> None:
        self.sink.add(code, message, span)

    def pragma(self, line: int, words: str) -> None:
        span = self.sink.span_at(line, 1, 1)
        if not self.xbox:
            self.sink.warn("d3d-pragma", f"#pragma {words} is an Xbox (xvs.1.1) directive; "
                           f"a {self.dialect} shader ignores it", span)
        elif words.split()[:1] != ["screenspace"]:
            self.sink.warn("xvs-pragma", f"unknown #pragma {words!r}: the Xbox assembler knows "
                           "#pragma screenspace", span)
        # '#pragma screenspace' says the program writes screen-space oPos itself; vpasm never
        # appends the XDK's viewport transform, so either way the program runs as written.

    # ---------------------------------------------------------------------------- operands

    def operand(self, node: Tree) -> Operand:
        toks = [t for t in node.scan_values(lambda v: isinstance(v, Token))]
        span = self.sink.token_span(toks[0], toks[-1])
        text = " ".join(str(t) for t in toks)
        children = list(node.children)
        negate = False
        if isinstance(children[0], Token) and children[0].type == "SIGN":
            negate = str(children.pop(0)) == "-"
        first = children[0]
        if isinstance(first, Token):  # a number
            value = float(str(first).rstrip("fF"))
            return Operand(span, text, number=-value if negate else value)
        reg = first
        assert isinstance(reg, Tree)
        letters, lspan = None, NOWHERE
        if len(children) > 1:
            suffix = children[1]
            assert isinstance(suffix, Tree)
            name = suffix.children[1]
            assert isinstance(name, Token)
            lspan = self.sink.token_span(name)
            letters = self.letters(str(name), lspan)
        file, index, relative = self.register(reg, span)
        return Operand(span, text, file, index, relative, letters, lspan, negate)

    def letters(self, text: str, span: Span) -> str | None:
        out = []
        for k, ch in enumerate(text.lower()):
            if ch not in _LETTERS:
                at = Span(span.offset + k, span.line, span.column + k, span.offset + k + 1)
                self.error("bad-component", f"{ch!r} is not a component: components are "
                           "x, y, z, w (or r, g, b, a)", at)
                return None
            out.append(_LETTERS[ch])
        if len(out) > 4:
            self.error("bad-swizzle", f"'.{text[:12]}' names {len(out)} components; at most "
                       "four", span)
            return None
        return "".join(out)

    def register(self, node: Tree, span: Span) -> tuple[RegFile | None, int, bool]:
        name_tok = node.children[0]
        assert isinstance(name_tok, Token)
        name = str(name_tok).lower()
        if node.data == "negreg":
            sign, number = node.children[1], node.children[2]
            if name != "c" or not str(number).isdigit():
                self.error("d3d-register", f"{name_tok}{sign}{number} is not a register",
                           span)
                return None, -1, False
            value = int(str(number)) * (-1 if str(sign) == "-" else 1)
            return self.constant(value, span)
        if node.data == "bracket":
            if name != "c":
                self.error("d3d-register", f"only constants are addressed with brackets: "
                           f"c[...], not {name_tok}[...]", span)
                return None, -1, False
            return self.index(node.children[2], span)
        if name == "a0":
            if self.dialect == VS10:
                self.error("d3d-version-register", "vs.1.0 has no address register: a0 is "
                           "a vs.1.1 feature", span)
            return RegFile.ADDRESS, 0, False
        if name in D3D_OUTPUTS:
            out = D3D_OUTPUTS[name]
            if out.startswith("BFC") and not self.xbox:
                self.error("d3d-version-register", f"{name_tok} (back-face colour) is an Xbox "
                           f"register (xvs.1.1); a {self.dialect} shader has oD0 and oD1", span)
            if self.xbox and out.startswith("TEX") and int(out[3:]) > 3:
                self.error("xvs-texture-output", f"{name_tok}: the Xbox has four texture "
                           "coordinate outputs, oT0 to oT3", span)
            return RegFile.OUTPUT, OUTPUT_INDEX[out], False
        m = _REG.fullmatch(name)
        if m is None or (m.group(1) not in ("r", "v", "c") or len(m.group(2)) > 4):
            self.error("d3d-register", f"{str(name_tok)[:24]!r} is not a {self.dialect} "
                       "register; registers are r0-r11, v0-v15, c0-c95, a0, oPos, oD0, oD1, "
                       "oFog, oPts, oT0-oT7" + (", oB0, oB1" if self.xbox else ""), span)
            return None, -1, False
        kind, number = m.group(1), int(m.group(2))
        if kind == "r":
            if number == 12 and self.xbox:
                self.error("xvs-r12", "r12 reads back oPos on the Xbox; VP1.x outputs are "
                           "write-only, so vpasm cannot run it (copy the position to a "
                           "temporary first)", span)
                return None, -1, False
            if number >= NUM_TEMPS:
                self.error("d3d-register-range", f"r{number} does not exist; temporaries are "
                           f"r0 to r{NUM_TEMPS - 1}", span)
                return None, -1, False
            return RegFile.TEMP, number, False
        if kind == "v":
            if number >= NUM_ATTRIBS:
                self.error("d3d-register-range", f"v{number} does not exist; inputs are v0 to "
                           f"v{NUM_ATTRIBS - 1}", span)
                return None, -1, False
            return RegFile.ATTRIB, number, False
        return self.constant(number, span)

    def constant(self, number: int, span: Span) -> tuple[RegFile | None, int, bool]:
        if number < 0:
            if self.xbox and number >= -96:
                self.error("xvs-negative-constant", f"c{number} is NV2A constant "
                           f"{96 + number}, below c0: vpasm's programs read c0 to c95 "
                           "(NV2A constants 96 to 191), as VP1.x programs do", span)
            else:
                self.error("d3d-register-range", f"c{number} does not exist; constants are c0 "
                           f"to c{NUM_PARAMS - 1}", span)
            return None, -1, False
        if number >= NUM_PARAMS:
            self.error("d3d-register-range", f"c{number} does not exist; constants are c0 to "
                       f"c{NUM_PARAMS - 1}", span)
            return None, -1, False
        return RegFile.PARAM, number, False

    def index(self, node: object, span: Span) -> tuple[RegFile | None, int, bool]:
        """c[n], c[a0.x + n], c[n + a0.x], c[a0.x - n]."""
        assert isinstance(node, Tree)
        sign = 1
        total, address = 0, False
        for child in node.children:
            if isinstance(child, Token):  # a SIGN
                sign = -1 if str(child) == "-" else 1
                continue
            part = child.children[0]
            assert isinstance(part, Token)
            if part.type == "NUMBER":
                if not str(part).isdigit():
                    self.error("d3d-register", f"a constant's index is a whole number, not "
                               f"{part}", span)
                    return None, -1, False
                total += sign * int(str(part))
            else:
                suffix = child.children[1] if len(child.children) > 1 else None
                comp = str(suffix.children[1]) if isinstance(suffix, Tree) else ""
                if str(part).lower() != "a0" or address or sign < 0:
                    self.error("d3d-register", "a constant is addressed as c[n] or "
                               "c[a0.x + n]", span)
                    return None, -1, False
                if comp.lower() != "x":
                    self.error("bad-address-component", "the address register has one "
                               "component: write 'a0.x'", span)
                if self.dialect == VS10:
                    self.error("d3d-version-register", "vs.1.0 has no address register: "
                               "c[a0.x + n] is a vs.1.1 feature", span)
                address = True
            sign = 1
        if address:
            return RegFile.PARAM, total, True
        return self.constant(total, span)

    # --------------------------------------------------------------------------- statements

    def statement(self, node: Tree) -> Statement | None:
        name = node.children[0]
        assert isinstance(name, Token)
        operands = tuple(self.operand(t) for t in node.children[1:] if isinstance(t, Tree))
        last = list(node.scan_values(lambda v: isinstance(v, Token)))[-1]
        span = self.sink.token_span(name, last)
        op = str(name).lower()
        op_span = self.sink.token_span(name)
        if op == "def":
            self.define(operands, span)
            return None
        if op.startswith("dcl"):
            what = op[4:] if op.startswith("dcl_") else ""
            regs = ", ".join(o.text for o in operands) or "nothing"
            self.sink.warn("d3d-dcl", f"{name} declares {regs}"
                           + (f" as the vertex's {what}" if what else "")
                           + "; dcl_* is DirectX 9 (a DirectX 8 shader takes its inputs from "
                           "the vertex declaration): vpasm reads v registers by number and "
                           "ignores it", span)
            return None
        if op == "nop":
            return None
        if op in XBOX and not self.xbox:
            self.error("d3d-version-instruction", f"{op} is an Xbox instruction (xvs.1.1); "
                       f"a {self.dialect} shader does not have it", op_span)
            return None
        if op in XBOX and self.dialect == XVSS:
            self.error("xvss-instruction", f"{op} in a state shader: vpasm runs xvss.1.1 "
                       "as a !!VSP1.0 state program, which has no " + op.upper(), op_span)
            return None
        if op not in _SOURCES:
            self.error("d3d-unknown-instruction", f"unknown instruction {str(name)[:24]!r}",
                       op_span)
            return None
        want = _SOURCES[op] + 1
        if len(operands) != want:
            self.error("d3d-operand-count", f"{op} takes {want} operands (a destination and "
                       f"{want - 1} source{'s' if want > 2 else ''}); this has "
                       f"{len(operands)}", span)
            return None
        if any(o.number is not None for o in operands):
            bad = next(o for o in operands if o.number is not None)
            self.error("d3d-operand", f"{op}'s operands are registers, not numbers (def sets a "
                       "constant's value)", bad.span)
            return None
        self.seen_instruction = True
        return Statement(op, operands, span, op_span)

    def define(self, operands: tuple[Operand, ...], span: Span) -> None:
        if self.seen_instruction:
            self.error("d3d-def-order", "def comes before the first instruction", span)
        if (len(operands) != 5 or operands[0].file is not RegFile.PARAM or operands[0].relative
                or any(o.number is None for o in operands[1:])):
            self.error("d3d-def", "def sets one constant: def cN, x, y, z, w (four numbers)",
                       span)
            return
        reg = operands[0]
        if reg.index < 0:
            return
        if reg.index in self.defines:
            self.error("d3d-def-twice", f"c{reg.index} is defined twice", reg.span)
        values = tuple(float(o.number) for o in operands[1:])  # type: ignore[arg-type]
        self.defines[reg.index] = values  # type: ignore[assignment]

    # ------------------------------------------------------------------------------ lowering

    def dst(self, o: Operand) -> DstReg:
        mask = "xyzw"
        if o.negate:
            self.error("d3d-destination", "a destination cannot be negated", o.span)
        if o.relative:
            self.error("relative-write", "relative addressing is only allowed for reading "
                       "constants", o.span)
        if o.letters is not None:
            if (len(set(o.letters)) != len(o.letters)
                    or list(o.letters) != sorted(o.letters, key=COMPONENTS.index)):
                self.error("bad-write-mask", f"write mask '.{o.letters}' must name each "
                           "component at most once, in xyzw order", o.letters_span)
            else:
                mask = o.letters
        return DstReg(o.file or RegFile.TEMP, o.index, mask, o.span)

    def src(self, o: Operand, scalar: bool, op: str) -> SrcReg:
        letters = o.letters
        if scalar:
            if letters is None:
                self.sink.warn("d3d-scalar-no-swizzle", f"{op} reads one component and none is "
                               f"named: .x is read (write it, e.g. '{o.text}.x')", o.span)
                letters = "x"
            elif len(set(letters)) != 1:
                self.error("scalar-swizzle", f"{op} takes a scalar operand: write one "
                           f"component, not '.{letters}'", o.letters_span)
                letters = letters[0]
            swz = (COMPONENTS.index(letters[0]),) * 4
        elif letters is None:
            swz = (0, 1, 2, 3)
        else:
            # Fewer than four letters: the last one repeats (.xy is .xyyy).
            full = (letters + letters[-1] * 4)[:4]
            swz = tuple(COMPONENTS.index(ch) for ch in full)  # type: ignore[assignment]
        return SrcReg(o.file or RegFile.TEMP, o.index, swz, o.negate, o.relative, o.span)

    def lower(self, s: Statement, scratch: macros.Scratch) -> list[Instruction]:
        op = s.op
        dst_op, *src_ops = s.operands
        if op == "mov" and dst_op.file is RegFile.ADDRESS:
            if dst_op.letters not in (None, "x"):  # vs_1_1's a0 has only .x
                self.error("arl-destination", "the address register has one component: "
                           "write 'a0.x'", dst_op.span)
            src = self.src(src_ops[0], False, op)
            # mov a0.x, s loads the component that lands in x: s's first swizzle letter.
            src = SrcReg(src.file, src.index, (src.swizzle[0],) * 4, src.negate, src.relative,
                         src.span)
            return [Instruction("ARL", DstReg(RegFile.ADDRESS, 0, "x", dst_op.span), (src,),
                                s.span)]
        if dst_op.file is RegFile.ADDRESS:
            self.error("address-write", f"only mov can write a0.x; {op} cannot", dst_op.span)
            return []
        dst = self.dst(dst_op)
        if op in macros.MACROS:
            return macros.expand(self, s, dst, scratch)
        srcs = tuple(self.src(o, op in SCALAR, op) for o in src_ops)
        if op == "sub" and self.version is not Version.VP11:
            a, b = srcs
            return [Instruction("ADD", dst, (a, SrcReg(b.file, b.index, b.swizzle,
                                                        not b.negate, b.relative, b.span)),
                                s.span)]
        name = DIRECT.get(op) or XBOX[op]
        return [Instruction(name, dst, srcs, s.span)]

    def program(self, statements: list[Statement], text: str, filename: str,
                comments: bool = True) -> Program:
        scratch = macros.Scratch.of(statements, self.defines)
        body: list[Instruction] = []
        for s in statements:
            body += self.lower(s, scratch)
        defines = dict(self.defines)
        for index, values in scratch.constants.items():
            defines[index] = values
        found = list(_COMMENT.finditer(text)) if comments else []  # for the printer only
        lines = self.sink.pos.lines_of([m.start() for m in found])
        kept = tuple(Comment("#" + m.group().lstrip(";/").rstrip(), line)
                     for m, line in zip(found, lines, strict=True))
        end = self.sink.pos.span(len(text), len(text))
        return Program(self.version, tuple(body), (), text, filename, kept, end,
                       defines=tuple(sorted(defines.items())), dialect=self.dialect)

