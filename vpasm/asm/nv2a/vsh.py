"""Encoded slots as text for the `nv2a-vsh` assembler (the Direct3D-style syntax of
abaire/nv2a_vsh_asm: ``dp4 oPos.x, v0, c[96]``, a paired slot as ``mac + ilu``): registers
by their hardware numbers, so that nv2a-vsh, which maps nothing, assembles the same words."""

from __future__ import annotations

from ..errors import InputError
from ..ir import DstReg, Instruction, RegFile, SrcReg
from ..isa import OUTPUT_NAMES
from .encode import Microcode
from .layout import CONSTANT_BASE, OUTPUT_TO_HW, attribute_map

#: nv2a-vsh's names of the NV2A's output registers.
VSH_OUTPUTS = {"HPOS": "oPos", "COL0": "oD0", "COL1": "oD1", "FOGC": "oFog", "PSIZ": "oPts",
               "BFC0": "oB0", "BFC1": "oB1", "TEX0": "oT0", "TEX1": "oT1", "TEX2": "oT2",
               "TEX3": "oT3"}
VSH_OPCODES = {"EXP": "expp", "LOG": "logp"}


def _src(src: SrcReg, inputs: dict[int, int]) -> str:
    sign = "-" if src.negate else ""
    if src.file is RegFile.TEMP:
        reg = f"r{src.index}"
    elif src.file is RegFile.ATTRIB:
        reg = f"v{inputs[src.index]}"
    elif src.relative:
        reg = f"c[A0+{CONSTANT_BASE + src.index}]"
    else:
        reg = f"c[{CONSTANT_BASE + src.index}]"
    swz = src.swizzle
    if len(set(swz)) == 1:
        suffix = "." + "xyzw"[swz[0]]
    elif swz == (0, 1, 2, 3):
        suffix = ""
    else:
        suffix = "." + "".join("xyzw"[s] for s in swz)
    return sign + reg + suffix


def _dst(dst: DstReg) -> str:
    mask = "" if dst.mask == "xyzw" else "." + dst.mask
    if dst.file is RegFile.TEMP:
        return f"r{dst.index}{mask}"
    if dst.file is RegFile.ADDRESS:
        return "a0.x"
    if dst.file is RegFile.OUTPUT:
        assert dst.index in OUTPUT_TO_HW
        return VSH_OUTPUTS[OUTPUT_NAMES[dst.index]] + mask
    return f"c[{CONSTANT_BASE + dst.index}]{mask}"


def instruction_text(ins: Instruction, attributes: str) -> str:
    inputs = attribute_map(attributes)
    op = VSH_OPCODES.get(ins.opcode, ins.opcode.lower())
    return f"{op} " + ", ".join([_dst(ins.dst), *(_src(s, inputs) for s in ins.srcs)])


def to_vsh(mc: Microcode) -> str:
    """nv2a-vsh source for ``mc``'s slots, one line each."""
    if not isinstance(mc, Microcode):
        raise InputError(f"to_vsh takes a Microcode (vpasm.asm.nv2a.encode), not "
                         f"{type(mc).__name__}")
    return "".join(" + ".join(instruction_text(i, mc.attributes) for i in s.instructions) + "\n"
                   for s in mc.slots)
