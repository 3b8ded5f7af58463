"""IR -> text in any dialect: ``vpasm fmt --to vp|d3d|nv2a-vsh``.

Each printer writes what reads back as the same IR (``parse(format_as(p, d)) == p``; nv2a-vsh
has no header, so a !!VP1.0 program reads back as the !!VP1.1 program with its instructions).
What a dialect cannot say is an `InputError` naming it, never a silent change: an ABS in
Direct3D, o[TEX5] on the Xbox, a state program in nv2a-vsh. Macros are printed expanded (the
IR keeps the instructions, not the macro). Comments are kept, each in its dialect's spelling.
"""

from __future__ import annotations

from collections.abc import Sequence

from ..errors import InputError
from ..ir import Comment, DstReg, Instruction, Program, RegFile, SrcReg
from ..isa import COMPONENTS, OUTPUT_NAMES, Version
from ..printer import format_instruction, format_program
from .common import OUTPUT_D3D, VS10, VS11, XVS, XVSS

TARGETS = ("vp", "d3d", "nv2a-vsh")
_D3D_OPS = {"EXP": "expp", "LOG": "logp"}


def format_as(program: Program, to: str, comments: bool = True) -> tuple[str, list[str]]:
    """(``program``'s text in dialect family ``to``, notes on what that text leaves to the
    application, e.g. the constants a VP1.x text cannot set)."""
    if to not in TARGETS:
        raise InputError(f"unknown target {to!r}; fmt writes " + ", ".join(TARGETS))
    if to == "d3d":
        return _d3d(program, comments), []
    text, notes = _vp(program, comments) if to == "vp" else _vsh(program, comments)
    notes += [f"#pragma {words} (line {at}) has no {to} form: it is left out"
              for at, words in pragmas(program)]
    return text, notes


def _defines_notes(program: Program, what: str) -> list[str]:
    return [f"{what} text cannot set constants: the application must set c[{i}] = "
            f"({', '.join(repr(v) for v in values)})" for i, values in program.defines]


def _vp(program: Program, comments: bool) -> tuple[str, list[str]]:
    if program.dialect == "vp":
        return format_program(program, comments), _defines_notes(program, "VP1.x")
    items: list[tuple[str, float]] = [(program.version.value, 0)]
    items += [(format_instruction(i), i.span.line) for i in program.instructions]
    items.append(("END", 1 << 30))
    head = [f"# c[{i}] = ({', '.join(repr(v) for v in values)})  (set by the application)"
            for i, values in program.defines]
    lines = _place(items, program.comments if comments else (), "#")
    text = "\n".join(lines[:1] + head + lines[1:]) + "\n"
    return text, _defines_notes(program, "VP1.x")


def _place(items: Sequence[tuple[str, float]], comments: Sequence[Comment], prefix: str
           ) -> list[str]:
    """Statements with the comments between them: a comment on a statement's line after it,
    the others on lines of their own before the statement that followed them."""
    before: list[list[str]] = [[] for _ in items]
    after: list[str] = []
    trailing: dict[int, str] = {}
    j = 0
    for c in comments:
        text = prefix + c.text[1:] if c.text.startswith("#") else prefix + " " + c.text
        while j < len(items) and items[j][1] < c.line:
            j += 1
        if j == len(items):
            after.append(text)
        elif items[j][1] == c.line:
            k = j
            while k + 1 < len(items) and items[k + 1][1] == c.line:
                k += 1
            trailing[k] = text
        else:
            before[j].append(text)
    lines: list[str] = []
    for n, (text, _) in enumerate(items):
        lines += before[n]
        lines.append(text + (f"  {trailing[n]}" if n in trailing else ""))
    return lines + after


def _letters(src: SrcReg, scalar: bool) -> str:
    swz = src.swizzle
    if scalar or len(set(swz)) == 1:
        return "." + COMPONENTS[swz[0]]
    if swz == (0, 1, 2, 3):
        return ""
    return "." + "".join(COMPONENTS[i] for i in swz)


def _mask(dst: DstReg) -> str:
    return "" if dst.mask == "xyzw" else "." + dst.mask


def _where(ins: Instruction) -> str:
    return f"'{format_instruction(ins)}' (line {ins.span.line})" if ins.span.line else \
        f"'{format_instruction(ins)}'"


# ------------------------------------------------------------------------------ Direct3D

def d3d_header(program: Program) -> str:
    if program.version is Version.VP11:
        return XVS
    if program.version is Version.VSP10:
        return XVSS
    uses_a0 = any(i.opcode == "ARL" for i in program.instructions)
    return VS10 if program.dialect == VS10 and not uses_a0 else VS11


def _d3d(program: Program, comments: bool) -> str:
    header = d3d_header(program)
    if program.position_invariant:
        raise InputError("OPTION NV_position_invariant has no Direct3D form: a vs.1.1 shader "
                         "writes oPos itself")
    xbox = header in (XVS, XVSS)

    def reg(file: RegFile, index: int, relative: bool, ins: Instruction) -> str:
        if file is RegFile.TEMP:
            return f"r{index}"
        if file is RegFile.ATTRIB:
            return f"v{index}"
        if file is RegFile.ADDRESS:
            return "a0.x"
        if file is RegFile.PARAM:
            if relative:
                return "c[a0.x]" if index == 0 else \
                    f"c[a0.x {'+' if index > 0 else '-'} {abs(index)}]"
            return f"c{index}"
        name = OUTPUT_NAMES[index]
        if name.startswith("BFC") and not xbox:
            raise InputError(f"o[{name}] has no {header} register (oB0/oB1 are the Xbox's, in "
                             f"xvs.1.1, a !!VP1.1 program) in {_where(ins)}")
        if xbox and name.startswith("TEX") and int(name[3:]) > 3:
            raise InputError(f"o[{name}] has no xvs.1.1 register (the Xbox has oT0 to oT3) "
                             f"in {_where(ins)}")
        return OUTPUT_D3D[name]

    def line(ins: Instruction) -> str:
        if ins.opcode == "ABS":
            raise InputError(f"ABS has no Direct3D vs.1.x form (max d, a, -a computes it) in "
                             f"{_where(ins)}")
        scalar = ins.info.scalar_source
        srcs = [("-" if s.negate else "") + reg(s.file, s.index, s.relative, ins)
                + _letters(s, scalar) for s in ins.srcs]
        if ins.opcode == "ARL":
            return f"mov a0.x, {srcs[0]}"
        dst = reg(ins.dst.file, ins.dst.index, False, ins) + _mask(ins.dst)
        op = _D3D_OPS.get(ins.opcode, ins.opcode.lower())
        return f"{op} {', '.join([dst, *srcs])}"

    at = _header_line(program)
    items: list[tuple[str, float]] = [(header, at)]
    # The defs go right after the header (the IR keeps their values, not their lines).
    items += [(f"def c{i}, {', '.join(repr(float(v)) for v in values)}", at + 0.5)
              for i, values in program.defines]
    items += [(line(i), i.span.line) for i in program.instructions]
    # The IR has no pragmas; a Direct3D source's own are put back where they were.
    for at, words in pragmas(program):
        k = next((n for n, (_, ln) in enumerate(items) if n and ln > at), len(items))
        items.insert(k, (f"#pragma {words}", at))
    return "\n".join(_place(items, program.comments if comments else (), ";")) + "\n"


def pragmas(program: Program) -> list[tuple[int, str]]:
    """The ``#pragma`` lines of a Direct3D program's source: (line, words)."""
    if program.dialect not in (VS10, VS11, XVS, XVSS) or "pragma" not in program.source:
        return []
    from .d3d import _take_pragmas

    return _take_pragmas(program.source)[1]


def _header_line(program: Program) -> int:
    if program.dialect == "vp":
        return 1
    for n, text in enumerate(program.source.splitlines(), 1):
        body = text.strip()
        if body and not body.startswith((";", "//", "#", "/*")):
            return n
    return 1


# ----------------------------------------------------------------------------- nv2a-vsh

_VSH_OUT = {"HPOS": "oPos", "COL0": "oD0", "COL1": "oD1", "FOGC": "oFog", "PSIZ": "oPts",
            "BFC0": "oB0", "BFC1": "oB1", "TEX0": "oT0", "TEX1": "oT1", "TEX2": "oT2",
            "TEX3": "oT3"}


def _vsh(program: Program, comments: bool) -> tuple[str, list[str]]:
    from ..nv2a.layout import ATTRIBUTE_MAPS, CONSTANT_BASE

    if program.is_state_program:
        raise InputError("nv2a-vsh text has no vertex state programs (!!VSP1.0)")
    if program.position_invariant:
        raise InputError("OPTION NV_position_invariant has no nv2a-vsh form: the NV2A "
                         "computes oPos only from the program")
    inputs = ATTRIBUTE_MAPS["nxdk"]

    def reg(file: RegFile, index: int, relative: bool, ins: Instruction) -> str:
        if file is RegFile.TEMP:
            return f"r{index}"
        if file is RegFile.ADDRESS:
            return "a0"
        if file is RegFile.ATTRIB:
            if index not in inputs:
                raise InputError(f"v[{index}] has no NV2A input in the nxdk map in "
                                 f"{_where(ins)}")
            return f"v{inputs[index]}"
        if file is RegFile.PARAM:
            hw = CONSTANT_BASE + index
            return f"c[A0+{hw}]" if relative else f"c{hw}"
        name = OUTPUT_NAMES[index]
        if name not in _VSH_OUT:
            raise InputError(f"o[{name}] has no NV2A output register (it has oT0 to oT3) in "
                             f"{_where(ins)}")
        return _VSH_OUT[name]

    def text(ins: Instruction) -> str:
        if ins.opcode in ("SUB", "ABS"):
            raise InputError(f"{ins.opcode} has no nv2a-vsh form (the NV2A has no such "
                             f"opcode) in {_where(ins)}")
        scalar = ins.info.scalar_source
        srcs = [("-" if s.negate else "") + reg(s.file, s.index, s.relative, ins)
                + _letters(s, scalar) for s in ins.srcs]
        dst = reg(ins.dst.file, ins.dst.index, False, ins) + (
            "" if ins.opcode == "ARL" else _mask(ins.dst))
        op = {"EXP": "expp", "LOG": "logp"}.get(ins.opcode, ins.opcode.lower())
        return f"{op} {', '.join([dst, *srcs])}"

    body = program.instructions
    items: list[tuple[str, float]] = [("// nv2a-vsh", 0)]
    items += [(f"// c{CONSTANT_BASE + i} = ({', '.join(repr(v) for v in values)})  (set by "
               "the application)", 0) for i, values in program.defines]
    firsts = set(program.pairs)
    k = 0
    while k < len(body):
        if k in firsts and k + 1 < len(body):
            items.append((f"{text(body[k])} + {text(body[k + 1])}", body[k + 1].span.line))
            k += 2
        else:
            items.append((text(body[k]), body[k].span.line))
            k += 1
    cs = [c for c in program.comments if c.line > 1] if program.dialect == "nv2a-vsh" else \
        list(program.comments)
    out = "\n".join(_place(items, cs if comments else (), "//")) + "\n"
    return out, _defines_notes(program, "nv2a-vsh")
