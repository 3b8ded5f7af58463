"""IR -> NV2A microcode: each slot's four words, and `encode`, which refuses (one diagnostic per
instruction, naming it) what has no microcode form.

Fields a slot does not use are filled as nv2a-vsh fills them (and, but for OUT_ORB, as
vp20compiler does): identity swizzles and the input mux on every unused port, OUT_R = 7,
OUT_ADDRESS = 0xFF, OUT_ORB = 1 (o[]); vp20compiler leaves OUT_ORB at 0 when nothing is written
to o[] or c[], which the hardware ignores (spec/ISA.md, "Microcode").
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from ..errors import Diagnostic, InputError, ProgramError
from ..ir import Instruction, Program, RegFile, Span, SrcReg
from ..isa import OUTPUT_NAMES, Version
from ..printer import format_instruction
from ..text import to_bytes
from ..validate import validate
from .layout import (
    CONSTANT_BASE,
    DEFAULT_ATTRIBUTES,
    FIELDS,
    ILU_OPS,
    ILU_PORT,
    MAC_OPS,
    MAC_PORTS,
    MUX_C,
    MUX_R,
    MUX_V,
    OUTPUT_TO_HW,
    attribute_map,
    mask_bits,
)
from .slots import Slot, lower, slot_problem, units

Words = tuple[int, int, int, int]


@dataclass(frozen=True)
class Microcode:
    """An encoded program: its slots (as lowered IR) and their words, final flag included."""

    version: Version
    attributes: str
    slots: tuple[Slot, ...]
    words: tuple[Words, ...]
    source: str = ""  # the file it came from, for the header comment

    @property
    def instruction_count(self) -> int:
        return sum(len(s.instructions) for s in self.slots)


def _put(words: list[int], name: str, value: int) -> None:
    FIELDS[name].put(words, value)


def _put_source(words: list[int], port: str, src: SrcReg, amap: dict[int, int]) -> None:
    if src.file is RegFile.TEMP:
        _put(words, f"{port}_MUX", MUX_R)
        if port == "C":  # C's register number is split over words 2 and 3
            _put(words, "C_R_HIGH", src.index >> 2)
            _put(words, "C_R_LOW", src.index & 3)
        else:
            _put(words, f"{port}_R", src.index)
    elif src.file is RegFile.ATTRIB:
        _put(words, f"{port}_MUX", MUX_V)
        _put(words, "V", amap[src.index])
    elif src.file is RegFile.PARAM:
        _put(words, f"{port}_MUX", MUX_C)
        _put(words, "CONST", CONSTANT_BASE + src.index)
        if src.relative:
            _put(words, "A0X", 1)
    else:  # the validator allows no other source
        raise ValueError(f"a source in {src.file.name} has no microcode form")
    _put(words, f"{port}_NEG", int(src.negate))
    for comp, sel in zip("XYZW", src.swizzle, strict=True):
        _put(words, f"{port}_SWZ_{comp}", sel)


def _put_destination(words: list[int], ins: Instruction, unit: str,
                     paired: bool) -> None:
    dst = ins.dst
    if dst.file is RegFile.ADDRESS:
        return  # ARL: the MAC opcode alone says A0.x is written
    if dst.file is RegFile.TEMP:
        # A paired ILU operation writes R1 whatever OUT_R says; nv2a-vsh still puts 1 there
        # (the MAC's temporary, if any, is written after and takes the field).
        _put(words, "OUT_R", 1 if (unit == "ilu" and paired) else dst.index)
        _put(words, "OUT_MAC_MASK" if unit == "mac" else "OUT_ILU_MASK", mask_bits(dst.mask))
        return
    _put(words, "OUT_O_MASK", mask_bits(dst.mask))
    _put(words, "OUT_MUX", 0 if unit == "mac" else 1)
    if dst.file is RegFile.OUTPUT:
        _put(words, "OUT_ORB", 1)
        _put(words, "OUT_ADDRESS", OUTPUT_TO_HW[dst.index])
    else:  # a vertex state program's c[] write
        _put(words, "OUT_ORB", 0)
        _put(words, "OUT_ADDRESS", CONSTANT_BASE + dst.index)


def encode_slot(slot: Slot, attributes: str = DEFAULT_ATTRIBUTES, final: bool = False
                ) -> Words:
    """The four words of one slot (a ValueError if the slot breaks a pairing rule)."""
    problem = slot_problem(slot)
    if problem is not None:
        raise InputError(f"not one NV2A slot: {problem}")
    amap = attribute_map(attributes)
    words = [0, 0, 0, 0]
    for port in "ABC":
        _put(words, f"{port}_MUX", MUX_V)
        for comp, sel in zip("XYZW", range(4), strict=True):
            _put(words, f"{port}_SWZ_{comp}", sel)
    _put(words, "OUT_R", 7)
    _put(words, "OUT_ADDRESS", 0xFF)
    _put(words, "OUT_ORB", 1)
    if slot.ilu is not None:
        _put(words, "ILU", ILU_OPS[slot.ilu.opcode])
        _put_source(words, ILU_PORT, slot.ilu.srcs[0], amap)
        _put_destination(words, slot.ilu, "ilu", slot.paired)
    if slot.mac is not None:
        _put(words, "MAC", MAC_OPS[slot.mac.opcode])
        for port, src in zip(MAC_PORTS[slot.mac.opcode], slot.mac.srcs, strict=True):
            _put_source(words, port, src, amap)
        _put_destination(words, slot.mac, "mac", slot.paired)
    if final:
        _put(words, "FINAL", 1)
    return (words[0], words[1], words[2], words[3])


def encode_slots(slots: Sequence[Slot], attributes: str = DEFAULT_ATTRIBUTES
                 ) -> tuple[Words, ...]:
    """Every slot's words, the last one with the final flag."""
    return tuple(encode_slot(s, attributes, final=k == len(slots) - 1)
                 for k, s in enumerate(slots))


def problems(program: Program, attributes: str = DEFAULT_ATTRIBUTES) -> list[Diagnostic]:
    """What in ``program`` has no NV2A microcode form, one diagnostic each."""
    amap = attribute_map(attributes)
    out: list[Diagnostic] = []
    if program.position_invariant:
        line = program.option_lines[0] if program.option_lines else 1
        out.append(Diagnostic(
            "nv2a-position-invariant", "OPTION NV_position_invariant has no NV2A form: the "
            "NV2A computes o[HPOS] only from the program (write it with the transform, e.g. "
            "four DP4s)", line, 1, _line_offset(program.source, line)))
    for ins in program.instructions:
        where = f"in '{format_instruction(ins)}'"
        dst = ins.dst
        if dst.file is RegFile.OUTPUT and dst.index not in OUTPUT_TO_HW:
            out.append(_diag("nv2a-output", f"o[{OUTPUT_NAMES[dst.index]}] has no NV2A "
                             f"output register (it has four texture coordinate sets, "
                             f"o[TEX0] to o[TEX3]) {where}", dst.span))
        for src in ins.srcs:
            if src.file is RegFile.ATTRIB and src.index not in amap:
                out.append(_diag("nv2a-attribute", f"{src.register_text()} has no NV2A input "
                                 f"register in the {attributes} attribute map {where}"
                                 + ("; the index map keeps every register number"
                                    if attributes == "nxdk" else ""), src.span))
    return out


def _diag(code: str, message: str, span: Span) -> Diagnostic:
    return Diagnostic(code, message, span.line, span.column, span.offset)


def _line_offset(source: str, line: int) -> int:
    """The byte offset where 1-based ``line`` of ``source`` starts (0 without a source)."""
    data = to_bytes(source)
    offset = 0
    for _ in range(line - 1):
        nl = data.find(b"\n", offset)
        if nl < 0:
            return 0
        offset = nl + 1
    return offset


def plain_slots(program: Program) -> tuple[Slot, ...]:
    """One slot per (lowered) instruction, MOV on the MAC, as vp20compiler lays them out."""
    return tuple(Slot(mac=i) if "mac" in units(i.opcode) else Slot(ilu=i)
                 for i in lower(program).instructions)


def written_slots(program: Program) -> tuple[Slot, ...]:
    """`plain_slots`, except that the pairs the text wrote in one slot (nv2a-vsh's ``mac +
    ilu``, `Program.pairs`; the front end checked that each can share one) stay one slot."""
    body = lower(program).instructions
    firsts = set(program.pairs)
    out: list[Slot] = []
    k = 0
    while k < len(body):
        if k in firsts and k + 1 < len(body):
            from .pairing import _assignments

            out.append(_assignments(body[k], body[k + 1])[0])
            k += 2
            continue
        ins = body[k]
        out.append(Slot(mac=ins) if "mac" in units(ins.opcode) else Slot(ilu=ins))
        k += 1
    return tuple(out)


def encode(program: Program, *, pair: bool = False, attributes: str = DEFAULT_ATTRIBUTES
           ) -> Microcode:
    """``program`` as NV2A microcode: one slot per instruction (after `lower`), or with
    ``pair`` MAC and ILU operations co-issued where the hardware's rules allow
    (`vpasm.asm.nv2a.pairing`). A ``ProgramError`` lists everything without a microcode form.
    """
    if not isinstance(program, Program):
        raise InputError(f"encode takes a Program, not {type(program).__name__}")
    found = validate(program) or problems(program, attributes)  # a Program built by hand too
    if found:
        raise ProgramError(found, program.source, program.filename)
    if pair:
        from .pairing import pair_slots

        slots = pair_slots(lower(program))
    elif program.pairs:
        slots = written_slots(program)
    else:
        slots = plain_slots(program)
    return Microcode(program.version, attributes, slots, encode_slots(slots, attributes),
                     program.filename)
