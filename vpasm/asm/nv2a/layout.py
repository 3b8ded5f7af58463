"""The NV2A's vertex program slot: 128 bits as four little-endian 32-bit words, its fields, its
opcode numbers and how VP1.x registers map onto the hardware's.

Sources for the layout (our own reading, cross-checked by the tests against both peers): the
field table of nxdk's vp20compiler (`tools/vp20compiler/main.c`, "DWORD BitPos BitSize"), the
bit extraction of nv2a_vsh_cpu's step parser (`nv2a_vsh_disassembler.c`, vendored by the
`nv2a-debug` package) and the ctypes structures of the `nv2a-vsh` package. All three agree
on every field; spec/ISA.md, "Microcode", explains each.
"""

from __future__ import annotations

from dataclasses import dataclass

from ..errors import InputError
from ..isa import ATTRIB_NAMES, NUM_ATTRIBS, OUTPUT_INDEX, OUTPUT_NAMES

WORDS = 4  # 32-bit words per slot
MAX_SLOTS = 136  # the NV2A's program memory (xemu's and nv2a_vsh_cpu's limit)


@dataclass(frozen=True)
class Field:
    """``width`` bits at bit ``shift`` of word ``word`` (word 0 holds no field)."""

    name: str
    word: int
    shift: int
    width: int

    @property
    def mask(self) -> int:
        return ((1 << self.width) - 1) << self.shift

    def get(self, words: list[int] | tuple[int, ...]) -> int:
        return (words[self.word] >> self.shift) & ((1 << self.width) - 1)

    def put(self, words: list[int], value: int) -> None:
        if not 0 <= value < (1 << self.width):
            raise ValueError(f"{value} does not fit the {self.width}-bit field {self.name}")
        words[self.word] = (words[self.word] & ~self.mask) | (value << self.shift)


def _fields(*rows: tuple[str, int, int, int]) -> dict[str, Field]:
    return {r[0]: Field(*r) for r in rows}


#: Every field of a slot, most significant first within each word.
FIELDS: dict[str, Field] = _fields(
    ("ILU", 1, 25, 3), ("MAC", 1, 21, 4), ("CONST", 1, 13, 8), ("V", 1, 9, 4),
    ("A_NEG", 1, 8, 1), ("A_SWZ_X", 1, 6, 2), ("A_SWZ_Y", 1, 4, 2), ("A_SWZ_Z", 1, 2, 2),
    ("A_SWZ_W", 1, 0, 2),
    ("A_R", 2, 28, 4), ("A_MUX", 2, 26, 2), ("B_NEG", 2, 25, 1), ("B_SWZ_X", 2, 23, 2),
    ("B_SWZ_Y", 2, 21, 2), ("B_SWZ_Z", 2, 19, 2), ("B_SWZ_W", 2, 17, 2), ("B_R", 2, 13, 4),
    ("B_MUX", 2, 11, 2), ("C_NEG", 2, 10, 1), ("C_SWZ_X", 2, 8, 2), ("C_SWZ_Y", 2, 6, 2),
    ("C_SWZ_Z", 2, 4, 2), ("C_SWZ_W", 2, 2, 2), ("C_R_HIGH", 2, 0, 2),
    ("C_R_LOW", 3, 30, 2), ("C_MUX", 3, 28, 2), ("OUT_MAC_MASK", 3, 24, 4), ("OUT_R", 3, 20, 4),
    ("OUT_ILU_MASK", 3, 16, 4), ("OUT_O_MASK", 3, 12, 4), ("OUT_ORB", 3, 11, 1),
    ("OUT_ADDRESS", 3, 3, 8), ("OUT_MUX", 3, 2, 1), ("A0X", 3, 1, 1), ("FINAL", 3, 0, 1),
)

#: Bits no field uses: all of word 0 and the top nibble of word 1.
RESERVED = (0xFFFFFFFF, 0xF0000000, 0, 0)

#: Opcode numbers of the two units (the MAC's 4-bit field, the ILU's 3-bit field).
MAC_OPS: dict[str, int] = {"MOV": 1, "MUL": 2, "ADD": 3, "MAD": 4, "DP3": 5, "DPH": 6,
                           "DP4": 7, "DST": 8, "MIN": 9, "MAX": 10, "SLT": 11, "SGE": 12,
                           "ARL": 13}
ILU_OPS: dict[str, int] = {"MOV": 1, "RCP": 2, "RCC": 3, "RSQ": 4, "EXP": 5, "LOG": 6,
                           "LIT": 7}
MAC_NAMES = {v: k for k, v in MAC_OPS.items()}
ILU_NAMES = {v: k for k, v in ILU_OPS.items()}

#: Which of the three operand ports (A, B, C) carry a MAC operation's sources, in source order.
#: ADD reads A and C, so that its second source can be the ILU's operand in a paired slot; the
#: ILU reads only C.
MAC_PORTS: dict[str, str] = {"MOV": "A", "ARL": "A", "MAD": "ABC", "ADD": "AC",
                             **{op: "AB" for op in ("MUL", "DP3", "DPH", "DP4", "DST", "MIN",
                                                    "MAX", "SLT", "SGE")}}
ILU_PORT = "C"

#: The operand multiplexer's codes (0 selects nothing).
MUX_R, MUX_V, MUX_C = 1, 2, 3

#: Write masks: the hardware's bits are x = 8, y = 4, z = 2, w = 1.
MASK_BITS = {"x": 8, "y": 4, "z": 2, "w": 1}


def mask_bits(mask: str) -> int:
    return sum(MASK_BITS[c] for c in mask)


def mask_text(bits: int) -> str:
    return "".join(c for c in "xyzw" if bits & MASK_BITS[c])


#: Constants: a VP1.x program's c[k] is the NV2A's constant register CONSTANT_BASE + k. The
#: NV2A has 192; the Direct3D/xemu convention addresses the upper 96 as c0..c95 (and the lower
#: half as c-96..c-1), and nxdk's vp20compiler adds 96 to every index. With the base, every
#: relative offset VP1.x allows (-64..+63) fits the unsigned 8-bit CONST field.
CONSTANT_BASE = 96
NUM_HW_CONSTANTS = 192

#: Outputs: the IR's output index (Table X.1 order) -> the NV2A's output register, matched by
#: name as vp20compiler matches them. Hardware registers 1, 2, 13 and 14 have no VP1.x name;
#: o[TEX4]..o[TEX7] have no NV2A register (the NV2A has four texture units).
HW_OUTPUT_NAMES = {0: "HPOS", 3: "COL0", 4: "COL1", 5: "FOGC", 6: "PSIZ", 7: "BFC0",
                   8: "BFC1", 9: "TEX0", 10: "TEX1", 11: "TEX2", 12: "TEX3"}
OUTPUT_TO_HW: dict[int, int] = {OUTPUT_INDEX[name]: hw for hw, name in HW_OUTPUT_NAMES.items()}
HW_TO_OUTPUT: dict[int, int] = {hw: o for o, hw in OUTPUT_TO_HW.items()}
assert set(OUTPUT_TO_HW) <= set(range(len(OUTPUT_NAMES)))

#: The hardware reads o[HPOS] back as temporary R12; VP1.x outputs are write-only, so a slot
#: that reads R12 has no VP1.x form.
R12 = 12
NUM_HW_TEMPS = 12

#: Attribute maps: which NV2A input register a VP1.x attribute register v[n] is.
#: "nxdk" is vp20compiler's: attributes are matched by name to the slots nxdk (and the Xbox's
#: fixed function) use, so v[TEX0] is input 9; v[6], v[7] and v[TEX4]..v[TEX7] have no slot.
#: "index" keeps the register number: v[n] is input n, all sixteen encode.
_NXDK_HW_INPUTS = ("OPOS", "WGHT", "NRML", "COL0", "COL1", "FOGC", "PSIZ", "BFC0", "BFC1",
                   "TEX0", "TEX1", "TEX2", "TEX3")
ATTRIBUTE_MAPS: dict[str, dict[int, int]] = {
    "nxdk": {ATTRIB_NAMES[name]: hw for hw, name in enumerate(_NXDK_HW_INPUTS)
             if name in ATTRIB_NAMES},
    "index": {n: n for n in range(NUM_ATTRIBS)},
}
DEFAULT_ATTRIBUTES = "nxdk"


def attribute_map(name: str) -> dict[int, int]:
    """The attribute map called ``name`` (an InputError naming the choices otherwise)."""
    if not isinstance(name, str) or name not in ATTRIBUTE_MAPS:
        raise InputError(f"unknown attribute map {name!r}; choose "
                         + " or ".join(ATTRIBUTE_MAPS))
    return ATTRIBUTE_MAPS[name]
