"""The load-time rules of §2.14.1.7, §2.14.4 and NV_vertex_program1_1 over a parsed program.

`validate` returns every problem it finds (it never stops at the first), each with the position
the spec's PROGRAM_ERROR_POSITION_NV would give. A register whose index is -1 was already
reported by the parser (an unknown name, a number too long to be one): no rule here reports it
again.
"""

from __future__ import annotations

from .errors import Diagnostic
from .ir import Instruction, Program, RegFile, Span, SrcReg
from .isa import (
    HPOS,
    MAX_INSTRUCTIONS,
    MAX_INSTRUCTIONS_POSITION_INVARIANT,
    NUM_ATTRIBS,
    NUM_PARAMS,
    NUM_TEMPS,
    REL_OFFSET_MAX,
    REL_OFFSET_MIN,
    OpClass,
    Version,
)
from .text import to_bytes


def _diag(code: str, message: str, span: Span, offset: int | None = None) -> Diagnostic:
    return Diagnostic(code, message, span.line, span.column,
                      span.offset if offset is None else offset)


def validate(program: Program, *, instruction_count: int | None = None) -> list[Diagnostic]:
    """Every load-time rule the spec states, in program order.

    ``instruction_count`` is for a text far over the instruction limit, of which the parser
    built only the first instructions (one past the limit): it is how many the whole text has.
    The rules over the whole program are then not judged (the text past the limit was not
    read)."""
    out: list[Diagnostic] = []
    vsp = program.is_state_program
    for ins in program.instructions:
        out.extend(_check_instruction(program, ins))
    limit = (MAX_INSTRUCTIONS_POSITION_INVARIANT if program.position_invariant
             else MAX_INSTRUCTIONS)
    count = len(program.instructions) if instruction_count is None else instruction_count
    if count > limit:
        # Known as soon as the first instruction past the limit is read: point at it.
        at = (program.instructions[limit].span if len(program.instructions) > limit
              else program.end_span)
        what = "a position-invariant program" if program.position_invariant else "a program"
        out.append(_diag("too-many-instructions",
                         f"{what} may have at most {limit} instructions; this one has "
                         f"{count}", at))
    if instruction_count is not None:
        return out
    # The remaining rules are known only after the whole program was scanned: §2.14.1.7 puts
    # the error position at the program's length.
    length = len(to_bytes(program.source))
    if vsp:
        if not any(i.dst.file is RegFile.PARAM for i in program.instructions):
            out.append(_diag("no-param-write", "a vertex state program must write at least "
                             "one program parameter register c[]", program.end_span, length))
    elif not program.position_invariant and not any(
            i.dst.file is RegFile.OUTPUT and i.dst.index == HPOS for i in program.instructions):
        out.append(_diag("no-hpos-write", "a vertex program must write at least one component "
                         "of o[HPOS]", program.end_span, length))
    return out


def _check_instruction(program: Program, ins: Instruction) -> list[Diagnostic]:
    out: list[Diagnostic] = []
    info = ins.info
    vsp = program.is_state_program
    if info.vp11 and program.version is not Version.VP11:
        out.append(_diag("vp11-opcode", f"{ins.opcode} is a !!VP1.1 instruction; this is a "
                         f"{program.version.value} program", ins.span))
    dst = ins.dst
    # Destination.
    if info.cls is OpClass.ARL:
        if dst.file is not RegFile.ADDRESS or dst.mask != "x":
            out.append(_diag("arl-destination", "ARL writes the address register: its "
                             f"destination must be A0.x, not {_dst_text(ins)}", dst.span))
    elif dst.file is RegFile.ADDRESS:
        out.append(_diag("address-write", f"only ARL can write A0.x; {ins.opcode} cannot",
                         dst.span))
    elif dst.file is RegFile.ATTRIB:
        out.append(_diag("attribute-write", "vertex attribute registers v[] are read-only",
                         dst.span))
    elif dst.file is RegFile.OUTPUT and vsp:
        out.append(_diag("vsp-output-write", "a vertex state program cannot write output "
                         "registers o[]", dst.span))
    elif dst.file is RegFile.OUTPUT and dst.index == HPOS and program.position_invariant:
        out.append(_diag("hpos-position-invariant", "a position-invariant program must not "
                         "write o[HPOS]: GL computes it", dst.span))
    elif dst.file is RegFile.PARAM and not vsp:
        out.append(_diag("param-write", "a vertex program cannot write c[]; only a vertex "
                         "state program (!!VSP1.0) can", dst.span))
    out.extend(_check_range(dst.file, dst.index, False, dst.span))
    # Sources.
    params: list[SrcReg] = []
    attribs: list[SrcReg] = []
    for src in ins.srcs:
        if src.file is RegFile.OUTPUT:
            out.append(_diag("output-read", "output registers o[] are write-only", src.span))
        elif src.file is RegFile.ADDRESS:
            out.append(_diag("address-read", "A0.x can only be used inside c[A0.x+n]",
                             src.span))
        elif src.file is RegFile.ATTRIB and vsp and src.index not in (0, -1):
            out.append(_diag("vsp-attribute", "a vertex state program can read only v[0]",
                             src.span))
        out.extend(_check_range(src.file, src.index, src.relative, src.span))
        if src.file is RegFile.PARAM and (src.relative or src.index >= 0):
            if params and all(p.key != src.key for p in params):
                out.append(_diag("two-param-registers", "an instruction may read only one "
                                 f"program parameter register; this one reads "
                                 f"{params[0].register_text()} and {src.register_text()}",
                                 src.span))
            params.append(src)
        if src.file is RegFile.ATTRIB and src.index >= 0:
            if attribs and all(a.index != src.index for a in attribs):
                out.append(_diag("two-attribute-registers", "an instruction may read only one "
                                 f"vertex attribute register; this one reads "
                                 f"{attribs[0].register_text()} and {src.register_text()}",
                                 src.span))
            attribs.append(src)
    return out


def _check_range(file: RegFile, index: int, relative: bool, span: Span) -> list[Diagnostic]:
    if file is RegFile.TEMP and index >= NUM_TEMPS:
        return [_diag("temp-out-of-range", f"R{index} does not exist; temporaries are R0 to "
                      f"R{NUM_TEMPS - 1}", span)]
    if file is RegFile.ATTRIB and index >= NUM_ATTRIBS:
        return [_diag("attribute-out-of-range", f"v[{index}] does not exist; vertex attributes "
                      f"are v[0] to v[{NUM_ATTRIBS - 1}]", span)]
    if file is RegFile.PARAM and not relative and index >= NUM_PARAMS:
        return [_diag("param-out-of-range", f"c[{index}] does not exist; program parameters "
                      f"are c[0] to c[{NUM_PARAMS - 1}]", span)]
    if file is RegFile.PARAM and relative and not REL_OFFSET_MIN <= index <= REL_OFFSET_MAX:
        return [_diag("offset-out-of-range", f"relative offset {index:+d} is out of range; "
                      f"offsets run from {REL_OFFSET_MIN} to +{REL_OFFSET_MAX}", span)]
    return []


def _dst_text(ins: Instruction) -> str:
    dst = ins.dst
    text = dst.register_text()
    return text if dst.mask == "xyzw" else f"{text}.{dst.mask}"
