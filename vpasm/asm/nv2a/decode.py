"""NV2A microcode -> IR: each slot's operations as VP1.x instructions, in an order that computes
what the slot does, and the whole checked by the validator. Whatever has no VP1.x form is one
diagnostic naming the slot (and, for a text file, its line and column).

A slot's MAC and ILU operations read their operands before either writes; each may write a
temporary and an o[]/c[] register at once. VP1.x has one destination per instruction, so a slot
becomes up to four instructions, ordered so that none reads what an earlier one of them wrote.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from dataclasses import dataclass

from ..errors import Diagnostic, InputError, ProgramError
from ..ir import DstReg, Instruction, Program, RegFile, Span, SrcReg
from ..isa import OPCODES, REL_OFFSET_MAX, REL_OFFSET_MIN, Version
from ..validate import validate
from .formats import Listing, listing
from .layout import (
    CONSTANT_BASE,
    DEFAULT_ATTRIBUTES,
    FIELDS,
    HW_OUTPUT_NAMES,
    HW_TO_OUTPUT,
    ILU_NAMES,
    ILU_PORT,
    MAC_NAMES,
    MAC_PORTS,
    MAX_SLOTS,
    MUX_C,
    MUX_R,
    MUX_V,
    NUM_HW_TEMPS,
    R12,
    RESERVED,
    attribute_map,
    mask_text,
)
from .slots import conflict, reads, writes

Words = Sequence[int]


class _Refused(Exception):
    """One slot that has no VP1.x form (becomes a diagnostic)."""

    def __init__(self, code: str, message: str) -> None:
        super().__init__(message)
        self.code = code


def _f(words: Words, name: str) -> int:
    return FIELDS[name].get(words)


@dataclass
class _Context:
    inputs: dict[int, int]  # hardware input register -> VP1.x attribute register
    attributes: str


def _source(words: Words, port: str, scalar: bool, ctx: _Context) -> SrcReg:
    mux = _f(words, f"{port}_MUX")
    swizzle = tuple(_f(words, f"{port}_SWZ_{c}") for c in "XYZW")
    if scalar:  # a scalar operation reads the x of its swizzled operand
        swizzle = (swizzle[0],) * 4
    negate = bool(_f(words, f"{port}_NEG"))
    if mux == MUX_R:
        index = (_f(words, "C_R_HIGH") << 2 | _f(words, "C_R_LOW")) if port == "C" else \
            _f(words, f"{port}_R")
        if index == R12:
            raise _Refused("nv2a-register", f"operand {port} reads R12, the NV2A's read alias "
                           "of o[HPOS]: VP1.x cannot read outputs")
        if index >= NUM_HW_TEMPS:
            raise _Refused("nv2a-register", f"operand {port} reads R{index}; the temporaries "
                           f"are R0 to R{NUM_HW_TEMPS - 1}")
        return SrcReg(RegFile.TEMP, index, swizzle, negate)  # type: ignore[arg-type]
    if mux == MUX_V:
        hw = _f(words, "V")
        if hw not in ctx.inputs:
            raise _Refused("nv2a-register", f"operand {port} reads input register v{hw}, "
                           f"which has no VP1.x name in the {ctx.attributes} attribute map"
                           + ("; decode with the index map" if ctx.attributes == "nxdk"
                              else ""))
        return SrcReg(RegFile.ATTRIB, ctx.inputs[hw], swizzle, negate)  # type: ignore[arg-type]
    if mux == MUX_C:
        hw = _f(words, "CONST")
        k = hw - CONSTANT_BASE
        if _f(words, "A0X"):
            if not REL_OFFSET_MIN <= k <= REL_OFFSET_MAX:
                raise _Refused("nv2a-constant", f"operand {port} reads c[A0.x{k:+d}] "
                               f"(constant {hw} relative); VP1.x offsets run from "
                               f"{REL_OFFSET_MIN} to +{REL_OFFSET_MAX}")
            return SrcReg(RegFile.PARAM, k, swizzle, negate, True)  # type: ignore[arg-type]
        if k < 0:
            raise _Refused("nv2a-constant", f"operand {port} reads NV2A constant {hw}; VP1.x's "
                           f"c[0]..c[95] are constants {CONSTANT_BASE} to {CONSTANT_BASE + 95}")
        return SrcReg(RegFile.PARAM, k, swizzle, negate)  # type: ignore[arg-type]
    raise _Refused("nv2a-register", f"operand {port} selects no register (its mux is 0)")


def _output(words: Words) -> DstReg:
    mask = mask_text(_f(words, "OUT_O_MASK"))
    address = _f(words, "OUT_ADDRESS")
    if _f(words, "OUT_ORB"):
        if address not in HW_TO_OUTPUT:
            raise _Refused("nv2a-register", f"output register o{address} has no VP1.x name "
                           "(the NV2A's are " + ", ".join(
                               f"o{k} = {n}" for k, n in HW_OUTPUT_NAMES.items()) + ")")
        return DstReg(RegFile.OUTPUT, HW_TO_OUTPUT[address], mask)
    k = address - CONSTANT_BASE
    if not 0 <= k <= 95:
        raise _Refused("nv2a-constant", f"writes NV2A constant {address}; VP1.x's c[0]..c[95] "
                       f"are constants {CONSTANT_BASE} to {CONSTANT_BASE + 95}")
    return DstReg(RegFile.PARAM, k, mask)


def _operations(words: Words, ctx: _Context) -> list[tuple[str, Instruction]]:
    """The slot's instructions with their unit, MAC first, an o[]/c[] write before a
    temporary one."""
    mac_op, ilu_op = _f(words, "MAC"), _f(words, "ILU")
    if mac_op and mac_op not in MAC_NAMES:
        raise _Refused("nv2a-opcode", f"MAC opcode {mac_op} does not exist (0 to 13)")
    to_ilu = bool(_f(words, "OUT_MUX"))
    o_mask = _f(words, "OUT_O_MASK")
    if o_mask and not (ilu_op if to_ilu else mac_op):
        unit = "ILU" if to_ilu else "MAC"
        raise _Refused("nv2a-output", f"the o[]/c[] write comes from the {unit}, which has no "
                       "operation in this slot")
    out: list[tuple[str, Instruction]] = []
    if mac_op:
        name = MAC_NAMES[mac_op]
        scalar = OPCODES[name].scalar_source
        srcs = tuple(_source(words, p, scalar, ctx) for p in MAC_PORTS[name])
        mask = _f(words, "OUT_MAC_MASK")
        if name == "ARL":
            if mask or (o_mask and not to_ilu):
                raise _Refused("nv2a-output", "ARL writes only A0.x, but this slot also has "
                               "it write a register")
            out.append(("mac", Instruction(name, DstReg(RegFile.ADDRESS, 0, "x"), srcs)))
        else:
            if o_mask and not to_ilu:
                out.append(("mac", Instruction(name, _output(words), srcs)))
            if mask:
                index = _f(words, "OUT_R")
                if index >= NUM_HW_TEMPS:
                    raise _Refused("nv2a-register", f"the MAC writes R{index}; the "
                                   f"temporaries are R0 to R{NUM_HW_TEMPS - 1}")
                out.append(("mac", Instruction(name, DstReg(RegFile.TEMP, index,
                                                            mask_text(mask)), srcs)))
    if ilu_op:
        name = ILU_NAMES[ilu_op]
        src = _source(words, ILU_PORT, OPCODES[name].scalar_source, ctx)
        mask = _f(words, "OUT_ILU_MASK")
        if o_mask and to_ilu:
            out.append(("ilu", Instruction(name, _output(words), (src,))))
        if mask:
            # Paired with a MAC operation, the ILU writes its temporary result to R1.
            index = 1 if mac_op else _f(words, "OUT_R")
            if index >= NUM_HW_TEMPS:
                raise _Refused("nv2a-register", f"the ILU writes R{index}; the temporaries are "
                               f"R0 to R{NUM_HW_TEMPS - 1}")
            out.append(("ilu", Instruction(name, DstReg(RegFile.TEMP, index, mask_text(mask)),
                                           (src,))))
    return out


def _in_order(ops: list[tuple[str, Instruction]]) -> list[Instruction]:
    """The slot's instructions in an order that reads only values from before the slot."""
    mac = [i for u, i in ops if u == "mac"]
    ilu = [i for u, i in ops if u == "ilu"]
    for a in mac:
        for b in ilu:
            both = writes(a) & writes(b)
            if both:
                f, n, c = sorted(both, key=lambda t: (t[0].value, t[1], t[2]))[0]
                reg = "A0" if f is RegFile.ADDRESS else f"{f.value}{n}"
                raise _Refused("nv2a-order", f"the MAC and ILU operations both write "
                               f"{reg}.{'xyzw'[c]}")
    for order in itertools.permutations([i for _, i in ops]):
        if all(not conflict(writes(order[i]), reads(order[j]))
               for i in range(len(order)) for j in range(i + 1, len(order))):
            return list(order)
    raise _Refused("nv2a-order", "the MAC and ILU operations each read what the other writes; "
                   "no sequence of VP1.x instructions computes the same")


def _version(found: list[Instruction]) -> Version:
    if any(i.dst.file is RegFile.PARAM for i in found):
        return Version.VSP10
    if any(OPCODES[i.opcode].vp11 for i in found):
        return Version.VP11
    return Version.VP10


def _diag(code: str, message: str, span: Span) -> Diagnostic:
    return Diagnostic(code, message, span.line, span.column, span.offset)


def decode(microcode: Listing | Sequence[Sequence[int]], *, version: Version | str | None = None,
           attributes: str | None = None) -> Program:
    """The VP1.x program of ``microcode`` (a `Listing` read from a file, or slots of four
    words). ``version`` and ``attributes`` default to what the file's vpasm header says, else
    the least program kind that holds the instructions and the nxdk attribute map. A
    ``ProgramError`` carries one diagnostic per slot without a VP1.x form, or the validator's."""
    lst = microcode if isinstance(microcode, Listing) else listing(microcode)
    if isinstance(version, str):
        try:
            version = Version(version if version.startswith("!!") else "!!" + version)
        except ValueError:
            raise InputError(f"unknown program kind {version!r}; it is one of "
                             + ", ".join(v.value for v in Version)) from None
    elif version is not None and not isinstance(version, Version):
        raise InputError(f"version: a program kind ('!!VP1.1', 'VP1.0' or a vpasm.Version), "
                         f"not {type(version).__name__} {version!r:.40}")
    if attributes is not None and not isinstance(attributes, str):
        raise InputError(f"attributes: the name of an attribute map, not "
                         f"{type(attributes).__name__}")
    attributes = attributes or lst.attributes or DEFAULT_ATTRIBUTES
    ctx = _Context({hw: n for n, hw in attribute_map(attributes).items()}, attributes)
    diags: list[Diagnostic] = []

    def refuse(code: str, message: str, span: Span) -> None:
        diags.append(_diag(code, message, span))

    if not lst.words:
        refuse("nv2a-empty", "no slots: a program has at least one", lst.end)
    if len(lst.words) > MAX_SLOTS:
        refuse("nv2a-too-long", f"{len(lst.words)} slots: the NV2A holds {MAX_SLOTS}", lst.end)
        raise ProgramError(diags, lst.text, lst.filename)
    found: list[Instruction] = []
    final = None
    for k, (words, span) in enumerate(zip(lst.words, lst.spans, strict=True)):
        where = f"slot {k + 1}: "
        if final is not None:
            refuse("nv2a-after-final", f"{where}the program ended at slot {final + 1} (its "
                   "final flag); nothing may follow it", span)
            break
        bad = [(i, w & r) for i, (w, r) in enumerate(zip(words, RESERVED, strict=True)) if w & r]
        if bad:
            i, bits = bad[0]
            refuse("nv2a-reserved", f"{where}word {i} has bits set that no field uses "
                   f"(0x{bits:08x}); word 0 is always 0 and word 1 ends at bit 27", span)
            continue
        try:
            ops = _operations(words, ctx)
            found.extend(Instruction(i.opcode, i.dst, i.srcs, span) for i in _in_order(ops))
        except _Refused as exc:
            refuse(exc.code, where + str(exc), span)
        if FIELDS["FINAL"].get(words):
            final = k
    if lst.words and final is None and not diags:
        refuse("nv2a-no-final", f"no slot has the final flag (bit 0 of word 3); the last, "
               f"slot {len(lst.words)}, needs it", lst.spans[-1])
    if diags:
        raise ProgramError(diags, lst.text, lst.filename)
    kind = version or lst.version or _version(found)
    program = Program(kind, tuple(found), source=lst.text, filename=lst.filename,
                      end_span=lst.end)
    problems = validate(program)
    if problems:
        raise ProgramError(problems, lst.text, lst.filename)
    return program

