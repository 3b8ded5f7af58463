"""The nv2a-vsh front end: the text of abaire's nv2a-vsh assembler (Xbox homebrew, hardware
test suites), lowered to vpasm's IR.

nv2a-vsh names the hardware's registers by number: ``c96`` is NV2A constant 96, which is
VP1.x's c[0] (vpasm puts c[k] at 96 + k, `nv2a.layout.CONSTANT_BASE`), and ``v9``/``iTex0`` is
input 9, which the nxdk attribute map gives to v[TEX0]; so ``vpasm encode`` (nxdk map, the
default) puts every register back where the text put it and gives the words nv2a-vsh gives.
What VP1.x cannot name has its own diagnostic: constants 0 to 95, the inputs the nxdk map has
no attribute for (v6, v7, v8, v13, v14, v15), reading r12 (the hardware's copy of oPos).

A pair ``mac + ilu`` becomes two instructions in the order written, which compute what the slot
computes (both read before either writes) when the second does not read what the first writes:
anything else is refused. `Program.pairs` keeps the pairing, which the encoder then keeps.
Uniforms (``#name vector N``, ``#name matrix4 N``) name constants; ``%matmul4x4 d s #m`` is
four DP4s and ``%norm3 d s t`` the DP3, RSQ, MUL that normalise s.xyz, as nv2a-vsh expands them.
Programs are !!VP1.1 (the NV2A has DPH and RCC).
"""

from __future__ import annotations

import re
from dataclasses import replace
from functools import lru_cache
from importlib import resources

from lark import Lark, Token, Tree
from lark.exceptions import UnexpectedCharacters, UnexpectedInput, UnexpectedToken

from ..ir import IDENTITY, Comment, DstReg, Instruction, Program, RegFile, Span, SrcReg
from ..isa import COMPONENTS, NUM_TEMPS, OUTPUT_INDEX, Version
from ..nv2a.layout import ATTRIBUTE_MAPS, CONSTANT_BASE, ILU_OPS, MAC_OPS, NUM_HW_CONSTANTS
from ..nv2a.pairing import _assignments
from ..nv2a.slots import Slot, conflict, reads, slot_problem, writes
from ..text import Positions
from .common import D3D_OUTPUTS, NV2A_VSH, Sink, too_many_statements


@lru_cache(maxsize=1)
def _lark() -> Lark:
    text = resources.files(__package__).joinpath("nv2a_vsh.lark").read_text()
    return Lark(text, parser="lalr", lexer="contextual", maybe_placeholders=False)


MARKER = re.compile(r"^[ \t]*(?://|;)[ \t]*nv2a-vsh\b", re.IGNORECASE)
OPCODES = {"add": "ADD", "arl": "ARL", "dp3": "DP3", "dp4": "DP4", "dph": "DPH", "dst": "DST",
           "expp": "EXP", "lit": "LIT", "logp": "LOG", "mad": "MAD", "max": "MAX",
           "min": "MIN", "mov": "MOV", "mul": "MUL", "rcc": "RCC", "rcp": "RCP", "rsq": "RSQ",
           "sge": "SGE", "slt": "SLT"}
INPUT_NAMES = {"ipos": 0, "iweight": 1, "inormal": 2, "idiffuse": 3, "ispecular": 4, "ifog": 5,
               "ipts": 6, "ibackdiffuse": 7, "ibackspecular": 8, "itex0": 9, "itex1": 10,
               "itex2": 11, "itex3": 12}
OUTPUT_NAMES = {**D3D_OUTPUTS, "obackdiffuse": "BFC0", "obackspecular": "BFC1",
                "odiffuse": "COL0", "ospecular": "COL1",
                **{f"otex{i}": f"TEX{i}" for i in range(4)}}
#: NV2A input -> VP1.x attribute, the nxdk map read backwards.
HW_TO_ATTRIB = {hw: v for v, hw in ATTRIBUTE_MAPS["nxdk"].items()}
_LETTERS = {"x": "x", "y": "y", "z": "z", "w": "w", "r": "x", "g": "y", "b": "z", "a": "w"}
_CREL = re.compile(r"[cC]\[\s*(?:[aA]0\s*\+\s*([0-9]+)|([0-9]+)\s*\+\s*[aA]0|([0-9]+))\s*\]")
_COMMENT = re.compile(r";[^\r\n]*|//[^\r\n]*")
_FIRST_LINE = re.compile(r"\s*([^\r\n]*)")


def detect(text: str) -> bool:
    """Whether the text's first non-blank line is the marker comment ``// nv2a-vsh``."""
    m = _FIRST_LINE.match(text)
    return m is not None and MARKER.match(m.group(1)) is not None


def load(text: str, filename: str, pos: Positions, comments: bool = True
         ) -> tuple[Program | None, list]:
    sink = Sink(pos)
    if too_many_statements(text, sink):
        return None, sink.diagnostics
    try:
        tree = _lark().parse(text)
    except UnexpectedInput as exc:
        _syntax(sink, exc, text)
        return None, sink.diagnostics
    b = _Builder(sink)
    for line in tree.children:
        if isinstance(line, Tree):
            b.line(line)
    found = list(_COMMENT.finditer(text)) if comments else []  # for the printer only
    lines = pos.lines_of([m.start() for m in found])
    kept = tuple(Comment("#" + m.group().lstrip(";/").rstrip(), line)
                     for m, line in zip(found, lines, strict=True)
                     if not (line == 1 and MARKER.match(m.group())))
    end = pos.span(len(text), len(text))
    program = Program(Version.VP11, tuple(b.body), (), text, filename, kept, end,
                      dialect=NV2A_VSH, pairs=tuple(b.pairs))
    return program, sink.diagnostics


def _syntax(sink: Sink, exc: UnexpectedInput, text: str) -> None:
    if isinstance(exc, UnexpectedCharacters):
        ch = text[exc.pos_in_stream] if exc.pos_in_stream < len(text) else ""
        sink.add("syntax", f"unexpected character {ch!r}", sink.span_at(exc.line, exc.column))
    elif isinstance(exc, UnexpectedToken) and exc.token.type == "$END":
        sink.add("syntax", "the program ends inside a statement",
                 sink.span_at(exc.line, exc.column))
    else:
        tok = getattr(exc, "token", "")
        got = "the end of the line" if getattr(tok, "type", "") == "_NL" else repr(str(tok)[:24])
        sink.add("syntax", f"unexpected {got}", sink.span_at(exc.line, exc.column))


class _Builder:
    def __init__(self, sink: Sink) -> None:
        self.sink = sink
        self.uniforms: dict[str, tuple[str, int]] = {}
        self.body: list[Instruction] = []
        self.pairs: list[int] = []

    def error(self, code: str, message: str, span: Span) -> None:
        self.sink.add(code, message, span)

    def span(self, node: Tree | Token) -> Span:
        if isinstance(node, Token):
            return self.sink.token_span(node)
        toks = list(node.scan_values(lambda v: isinstance(v, Token)))
        return self.sink.token_span(toks[0], toks[-1])

    def line(self, node: Tree) -> None:
        if node.data == "uniform":
            name, kind, number = node.children
            if str(kind).lower() not in ("vector", "matrix4"):
                self.error("nv2a-vsh-uniform", f"a uniform is a vector or a matrix4, not "
                           f"{str(kind)[:24]!r}", self.span(kind))
                return
            if str(name) in self.uniforms:
                self.error("nv2a-vsh-uniform", f"{name} is declared twice", self.span(name))
            self.uniforms[str(name)] = (str(kind).lower(), int(str(number)))
            return
        if node.data == "macro":
            self.macro(node)
            return
        ops = [c for c in node.children if isinstance(c, Tree)]
        built = [self.op(t) for t in ops]
        if any(i is None for i in built):
            return
        ins = [i for i in built if i is not None]
        if len(ins) == 1:
            self.body.append(ins[0])
            return
        self.pair(ins, self.span(node))

    def pair(self, ins: list[Instruction], span: Span) -> None:
        if len(ins) != 2:
            self.error("nv2a-vsh-pair", "vpasm reads a pair of one MAC and one ILU operation "
                       "('mac + ilu'); a slot written with three operations (a MAC writing a "
                       "temporary and an output) has no VP1.x form", span)
            return
        first, second = ins
        # MOV runs on either unit: the assignment nv2a-vsh makes (`pairing._assignments`).
        tries = _assignments(first, second)
        problem = None if tries else next(
            (slot_problem(Slot(mac=m, ilu=i)) for m, i in ((first, second), (second, first))
             if m.opcode in MAC_OPS and i.opcode in ILU_OPS),
            "one operation must run on the MAC and the other on the ILU")
        # In the slot both read before either writes; as two instructions in the written
        # order, the second must not read what the first writes (the first reading what the
        # second writes is the same both ways).
        if problem is None and conflict(writes(first), reads(second)):
            problem = ("the second operation reads what the first writes (in a slot both read "
                       "first): write them the other way round or in two slots")
        if problem is not None:
            self.error("nv2a-vsh-pair", f"these two operations cannot share a slot: {problem}",
                       span)
            return
        self.pairs.append(len(self.body))
        self.body += [first, second]

    def op(self, node: Tree) -> Instruction | None:
        name = node.children[0]
        assert isinstance(name, Token)
        operands = [t for t in node.children[1:] if isinstance(t, Tree)]
        key = str(name).lower()
        if key not in OPCODES or str(name) not in (key, key.upper()):
            self.error("nv2a-vsh-instruction", f"unknown operation {str(name)[:24]!r}",
                       self.span(name))
            return None
        opcode = OPCODES[key]
        want = {"ADD": 2, "DP3": 2, "DP4": 2, "DPH": 2, "DST": 2, "MAX": 2, "MIN": 2,
                "MUL": 2, "SGE": 2, "SLT": 2, "MAD": 3}.get(opcode, 1) + 1
        if len(operands) != want:
            self.error("nv2a-vsh-operands", f"{key} takes {want} operands; this has "
                       f"{len(operands)}", self.span(node))
            return None
        dst = self.dst(operands[0], opcode)
        scalar = opcode in ("RCP", "RSQ", "EXP", "LOG", "RCC", "ARL")
        srcs = tuple(self.src(o, scalar, key) for o in operands[1:])
        if dst is None or any(s is None for s in srcs):
            return None
        return Instruction(opcode, dst, srcs, self.span(node))  # type: ignore[arg-type]

    # ------------------------------------------------------------------------- registers

    def operand(self, node: Tree) -> tuple[bool, Tree, Token | None]:
        children = list(node.children)
        negate = isinstance(children[0], Token) and children[0].type == "NEG"
        if negate:
            children.pop(0)
        reg = children[0]
        suffix = children[1] if len(children) > 1 else None
        assert isinstance(reg, Tree)
        return negate, reg, suffix  # type: ignore[return-value]

    def letters(self, tok: Token | None) -> str | None:
        if tok is None:
            return None
        text = str(tok)[1:]
        out = [_LETTERS.get(ch.lower()) for ch in text]
        if None in out or len(out) > 4:
            self.error("bad-component", f"'.{text[:12]}' is not a swizzle or mask of x, y, z, "
                       "w (or r, g, b, a)", self.span(tok))
            return ""
        return "".join(out)  # type: ignore[arg-type]

    def register(self, reg: Tree) -> tuple[RegFile, int, bool] | None:
        span = self.span(reg)
        tok = reg.children[0]
        assert isinstance(tok, Token)
        if reg.data == "uniform_ref":
            name = str(tok)
            if name not in self.uniforms:
                self.error("nv2a-vsh-uniform", f"{name} is not declared (#name vector N or "
                           "#name matrix4 N)", span)
                return None
            kind, base = self.uniforms[name]
            row = int(str(reg.children[2])) if len(reg.children) > 1 else 0
            if row >= (4 if kind == "matrix4" else 1):
                self.error("nv2a-vsh-uniform", f"{name} is a {kind}: it has no row {row}", span)
                return None
            return self.constant(base + row, span, False)
        text = str(tok)
        if tok.type == "CBRACKET":
            m = _CREL.fullmatch(text)
            if m is None:
                self.error("nv2a-vsh-register", f"{text[:24]!r}: a constant is c[N], c[A0+N] "
                           "or c[N+A0]", span)
                return None
            rel = m.group(1) or m.group(2)
            if rel is not None:
                return self.constant(int(rel), span, True)
            return self.constant(int(m.group(3)), span, False)
        low = text.lower()
        if low in OUTPUT_NAMES and (text[0] == "o"):
            return RegFile.OUTPUT, OUTPUT_INDEX[OUTPUT_NAMES[low]], False
        if low == "a0":
            return RegFile.ADDRESS, 0, False
        hw = INPUT_NAMES.get(low) if text[0] == "i" else None
        m = re.fullmatch(r"([rRvVcC])([0-9]{1,3})", text)
        if hw is None and m is not None and m.group(1) in "vV":
            hw = int(m.group(2))
        if hw is not None:
            if hw not in HW_TO_ATTRIB:
                self.error("nv2a-vsh-input", f"{text}: input {hw} has no VP1.x attribute in "
                           "the nxdk map (only inputs 0-5 and 9-12 have one)", span)
                return None
            return RegFile.ATTRIB, HW_TO_ATTRIB[hw], False
        if m is not None and m.group(1) in "rR":
            n = int(m.group(2))
            if n == 12:
                self.error("nv2a-vsh-r12", "r12 reads back oPos; VP1.x outputs are write-only, "
                           "so vpasm cannot run it", span)
                return None
            if n >= NUM_TEMPS:
                self.error("temp-out-of-range", f"{text} does not exist; temporaries are r0 to "
                           "r11", span)
                return None
            return RegFile.TEMP, n, False
        if m is not None and m.group(1) in "cC":
            return self.constant(int(m.group(2)), span, False)
        self.error("nv2a-vsh-register", f"{text[:24]!r} is not an nv2a-vsh register", span)
        return None

    def constant(self, hw: int, span: Span, relative: bool) -> tuple[RegFile, int, bool] | None:
        if hw >= NUM_HW_CONSTANTS:
            self.error("param-out-of-range", f"constant {hw} does not exist; the NV2A has "
                       f"{NUM_HW_CONSTANTS} (0 to {NUM_HW_CONSTANTS - 1})", span)
            return None
        if hw < CONSTANT_BASE and not relative:
            self.error("nv2a-vsh-constant", f"c{hw}: vpasm's programs read NV2A constants "
                       f"{CONSTANT_BASE} to {NUM_HW_CONSTANTS - 1} (VP1.x's c[0] to c[95]); "
                       f"{hw} is below them", span)
            return None
        return RegFile.PARAM, hw - CONSTANT_BASE, relative

    def dst(self, node: Tree, opcode: str) -> DstReg | None:
        negate, reg, suffix = self.operand(node)
        found = self.register(reg)
        mask = self.letters(suffix)
        if found is None or mask == "":
            return None
        file, index, relative = found
        span = self.span(node)
        if negate:
            self.error("nv2a-vsh-destination", "a destination cannot be negated", span)
        if relative:
            self.error("relative-write", "relative addressing is only allowed for reading c[]",
                       span)
        if mask is not None and (len(set(mask)) != len(mask)
                                 or list(mask) != sorted(mask, key=COMPONENTS.index)):
            self.error("bad-write-mask", f"write mask '.{mask}' must name each component at "
                       "most once, in xyzw order", span)
            mask = None
        if file is RegFile.ADDRESS:
            mask = "x"
        return DstReg(file, index, mask or "xyzw", span)

    def src(self, node: Tree, scalar: bool, op: str) -> SrcReg | None:
        negate, reg, suffix = self.operand(node)
        found = self.register(reg)
        letters = self.letters(suffix)
        if found is None or letters == "":
            return None
        file, index, relative = found
        span = self.span(node)
        if letters is None:
            if scalar:
                self.sink.warn("nv2a-vsh-scalar-no-swizzle", f"{op} reads one component and "
                               "none is named: .x is read (write it, e.g. '.x'; nv2a-vsh "
                               "encodes no swizzle, which the ILU reads as .x)", span)
                swz = (0, 0, 0, 0)
            else:
                swz = IDENTITY
        else:
            if scalar and len(set(letters)) != 1:
                self.error("scalar-swizzle", f"{op} takes a scalar operand: write one "
                           f"component, not '.{letters}'", span)
                return None
            full = (letters + letters[-1] * 4)[:4]  # .xy is .xyyy
            swz = tuple(COMPONENTS.index(c) for c in full)  # type: ignore[assignment]
        return SrcReg(file, index, swz, negate, relative, span)  # type: ignore[arg-type]

    # ---------------------------------------------------------------------------- macros

    def macro(self, node: Tree) -> None:
        name = node.children[0]
        assert isinstance(name, Token)
        ops = [t for t in node.children[1:] if isinstance(t, Tree)]
        span = self.span(node)
        key = str(name).lower()
        if key == "%matmul4x4":
            dst = self.dst(ops[0], "DP4")
            src = self.src(ops[1], False, "matmul4x4")
            negate, reg, suffix = self.operand(ops[2])
            if reg.data != "uniform_ref" or len(reg.children) > 1 or negate or suffix:
                self.error("nv2a-vsh-macro", "%matmul4x4's third operand is a matrix4 uniform "
                           "(#name)", self.span(ops[2]))
                return
            base = self.register(reg)
            if dst is None or src is None or base is None:
                return
            if self.uniforms[str(reg.children[0])][0] != "matrix4":
                self.error("nv2a-vsh-macro", "%matmul4x4 multiplies by a matrix4 uniform",
                           self.span(ops[2]))
                return
            if dst.mask != "xyzw":
                # nv2a-vsh ignores the mask and writes all four: say so rather than guess.
                self.error("nv2a-vsh-macro", "%matmul4x4 writes all four components: give its "
                           "destination no mask", dst.span)
                return
            for k, comp in enumerate(COMPONENTS):
                row = SrcReg(RegFile.PARAM, base[1] + k, IDENTITY, False, False, span)
                self.body.append(Instruction("DP4", replace(dst, mask=comp), (src, row), span))
            return
        if key == "%norm3":
            dst = self.dst(ops[0], "MUL")
            src = self.src(ops[1], False, "norm3")
            tmp = self.dst(ops[2], "DP3")
            if dst is None or src is None or tmp is None:
                return
            if tmp.file is not RegFile.TEMP or tmp.mask != "xyzw":
                self.error("nv2a-vsh-macro", "%norm3's third operand is a temporary (rN) it may "
                           "overwrite", tmp.span)
                return
            t_x = SrcReg(RegFile.TEMP, tmp.index, (0, 0, 0, 0))
            t_w = SrcReg(RegFile.TEMP, tmp.index, (3, 3, 3, 3))
            self.body += [Instruction("DP3", replace(tmp, mask="x"), (src, src), span),
                          Instruction("RSQ", replace(tmp, mask="w"), (t_x,), span),
                          Instruction("MUL", replace(dst, mask="xyz"), (src, t_w), span)]
            return
        self.error("nv2a-vsh-macro", f"unknown macro {str(name)[:24]!r}; nv2a-vsh has "
                   "%matmul4x4 and %norm3", self.span(name))
