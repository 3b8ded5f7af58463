"""Slots: what one NV2A slot holds (a MAC operation, an ILU operation or both), the rules a
pair must follow, VP1.1's instructions the NV2A lacks rewritten to ones it has (`lower`), and
the register components each instruction reads and writes (for pairing and for putting a
decoded pair in order)."""

from __future__ import annotations

from dataclasses import dataclass, replace
from functools import lru_cache

from ..analysis import needed_slots
from ..errors import InputError
from ..ir import Instruction, Program, RegFile, SrcReg
from .layout import ILU_OPS, ILU_PORT, MAC_OPS, MAC_PORTS


@dataclass(frozen=True)
class Slot:
    """One slot: at most one MAC and one ILU operation. Both read their operands before
    either writes (the two units run side by side)."""

    mac: Instruction | None = None
    ilu: Instruction | None = None

    @property
    def instructions(self) -> tuple[Instruction, ...]:
        return tuple(i for i in (self.mac, self.ilu) if i is not None)

    @property
    def paired(self) -> bool:
        return self.mac is not None and self.ilu is not None


def units(opcode: str) -> tuple[str, ...]:
    """The units that can run ``opcode``, the one an unpaired slot uses first: MOV runs on
    either (vp20compiler puts it on the MAC), every other opcode on one."""
    return tuple(u for u, ops in (("mac", MAC_OPS), ("ilu", ILU_OPS)) if opcode in ops)


def lower(program: Program) -> Program:
    """``program`` with the VP1.1 instructions the NV2A has no opcode for rewritten exactly:
    ``SUB d, a, b`` is ``ADD d, a, -b`` (the spec defines SUB as that sum) and ``ABS d, a`` is
    ``MAX d, a, -a`` (``a >= -a ? a : -a`` is ``a >= 0 ? a : -a`` for every float32 a, -0 and
    NaN included, so the bits are the same)."""
    if not isinstance(program, Program):
        raise InputError(f"lower takes a Program, not {type(program).__name__}")
    out = []
    changed = False
    for ins in program.instructions:
        if ins.opcode == "SUB":
            a, b = ins.srcs
            ins = replace(ins, opcode="ADD", srcs=(a, replace(b, negate=not b.negate)))
            changed = True
        elif ins.opcode == "ABS":
            (a,) = ins.srcs
            ins = replace(ins, opcode="MAX", srcs=(a, replace(a, negate=not a.negate)))
            changed = True
        out.append(ins)
    return replace(program, instructions=tuple(out)) if changed else program


# ----------------------------------------------------------------------------- access sets
# A register component: (file, index, component). A relative read c[A0.x+k] may reach any c[]
# register: it reads ANY_PARAM (and A0). The ARL result is (ADDRESS, 0, 0).
Access = tuple[RegFile, int, int]
ANY_PARAM: Access = (RegFile.PARAM, -1, -1)
A0: Access = (RegFile.ADDRESS, 0, 0)


@lru_cache(maxsize=4096)
def reads(ins: Instruction) -> frozenset[Access]:
    """The temporary, parameter and address components ``ins`` reads for the components it
    writes (attributes are read-only and never conflict)."""
    out: set[Access] = set()
    for src, slots in zip(ins.srcs, needed_slots(ins, ins.dst.mask_indices), strict=True):
        if not slots:
            continue
        if src.file is RegFile.PARAM and src.relative:
            out.update((ANY_PARAM, A0))
        elif src.file in (RegFile.TEMP, RegFile.PARAM):
            out.update((src.file, src.index, src.swizzle[s]) for s in slots)
    return frozenset(out)


@lru_cache(maxsize=4096)
def writes(ins: Instruction) -> frozenset[Access]:
    dst = ins.dst
    if dst.file is RegFile.ADDRESS:
        return frozenset((A0,))
    return frozenset((dst.file, dst.index, c) for c in dst.mask_indices)


def conflict(written: frozenset[Access], read: frozenset[Access]) -> bool:
    """Whether a write of ``written`` changes what ``read`` reads."""
    if written & read:
        return True
    return ANY_PARAM in read and any(f is RegFile.PARAM for f, _, _ in written)


# ----------------------------------------------------------------------------- slot rules

def port_sources(slot: Slot) -> dict[str, SrcReg]:
    """Port letter -> the source it carries (the ILU's operand on C)."""
    out: dict[str, SrcReg] = {}
    if slot.mac is not None:
        out.update(zip(MAC_PORTS[slot.mac.opcode], slot.mac.srcs, strict=True))
    if slot.ilu is not None:
        out[ILU_PORT] = slot.ilu.srcs[0]
    return out


def slot_problem(slot: Slot) -> str | None:
    """Why ``slot`` cannot be one NV2A slot, or None. One slot has one constant address
    (CONST and A0X), one input register (V), three operand ports of which the ILU reads C, one
    o[]/c[] destination (OUT_ADDRESS) and one temporary address (OUT_R), except that an ILU
    operation paired with a MAC one writes its temporary result to R1."""
    mac, ilu = slot.mac, slot.ilu
    if mac is None and ilu is None:
        return "the slot is empty"
    if mac is not None and mac.opcode not in MAC_OPS:
        return f"{mac.opcode} does not run on the MAC"
    if ilu is not None and ilu.opcode not in ILU_OPS:
        return f"{ilu.opcode} does not run on the ILU"
    if mac is None or ilu is None:
        return None
    if ILU_PORT in MAC_PORTS[mac.opcode]:
        shared = mac.srcs[MAC_PORTS[mac.opcode].index(ILU_PORT)]
        if shared != ilu.srcs[0]:
            return (f"{mac.opcode} reads port C, which the ILU's operand needs, with another "
                    "operand")
    srcs = [*mac.srcs, *ilu.srcs]
    if len({s.key for s in srcs if s.file is RegFile.PARAM}) > 1:
        return "the two operations read two c[] registers (a slot has one constant address)"
    if len({s.index for s in srcs if s.file is RegFile.ATTRIB}) > 1:
        return "the two operations read two v[] registers (a slot has one input address)"
    outs = [i for i in (mac, ilu) if i.dst.file in (RegFile.OUTPUT, RegFile.PARAM)]
    if len(outs) > 1:
        return "both operations write o[] or c[] (a slot has one such destination)"
    if ilu.dst.file is RegFile.TEMP and ilu.dst.index != 1:
        return "a paired ILU operation writes temporaries only to R1"
    if writes(mac) & writes(ilu):
        return "both operations write the same register component"
    if mac.dst.file is ilu.dst.file is RegFile.TEMP and mac.dst.index == ilu.dst.index:
        # Other components of one register: the two write paths of one slot meeting in one
        # temporary is left alone (nv2a-vsh refuses it for two MOVs).
        return "both operations write R1"
    return None
