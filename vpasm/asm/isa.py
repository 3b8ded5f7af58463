"""The NV_vertex_program instruction set: the one opcode table and the register files.

The parser, validator, printer, analysis and every backend read these tables; nothing else in
the project lists opcodes or register names. What each opcode computes is its function in
`vpasm.asm.semantics.SEMANTICS`.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import Enum


class OpClass(Enum):
    """Grammar classes of §2.14.1.7: they fix the operand shape of an instruction."""

    ARL = "ARL"  # ARL A0.x, scalar
    VECTOR = "VECTOR"  # op dst, vector
    SCALAR = "SCALAR"  # op dst, scalar
    BIN = "BIN"  # op dst, vector, vector
    TRI = "TRI"  # op dst, vector, vector, vector


class Version(Enum):
    """Program kinds, named by their header token."""

    VP10 = "!!VP1.0"
    VP11 = "!!VP1.1"
    VSP10 = "!!VSP1.0"

    @property
    def is_state_program(self) -> bool:
        return self is Version.VSP10


@dataclass(frozen=True)
class OpInfo:
    """One row of the opcode table (Table X.4 of both extensions)."""

    name: str
    cls: OpClass
    vp11: bool  # introduced by NV_vertex_program1_1
    output: str  # "v" vector, "ssss" replicated scalar, "a" address register
    summary: str

    @property
    def nsrc(self) -> int:
        return {OpClass.ARL: 1, OpClass.VECTOR: 1, OpClass.SCALAR: 1, OpClass.BIN: 2,
                OpClass.TRI: 3}[self.cls]

    @property
    def scalar_source(self) -> bool:
        return self.cls in (OpClass.ARL, OpClass.SCALAR)


def _op(name: str, cls: OpClass, output: str, summary: str, *, vp11: bool = False) -> OpInfo:
    return OpInfo(name, cls, vp11, output, summary)


V, S, B, T = OpClass.VECTOR, OpClass.SCALAR, OpClass.BIN, OpClass.TRI

#: The opcode table, in the order of §2.14.1.10 then NV_vertex_program1_1.
OPCODES: dict[str, OpInfo] = {
    o.name: o
    for o in (
        _op("ARL", OpClass.ARL, "a", "address register load"),
        _op("MOV", V, "v", "move"),
        _op("MUL", B, "v", "multiply"),
        _op("ADD", B, "v", "add"),
        _op("MAD", T, "v", "multiply and add"),
        _op("RCP", S, "ssss", "reciprocal"),
        _op("RSQ", S, "ssss", "reciprocal square root"),
        _op("DP3", B, "ssss", "3-component dot product"),
        _op("DP4", B, "ssss", "4-component dot product"),
        _op("DST", B, "v", "distance vector"),
        _op("MIN", B, "v", "minimum"),
        _op("MAX", B, "v", "maximum"),
        _op("SLT", B, "v", "set on less than"),
        _op("SGE", B, "v", "set on greater or equal"),
        _op("EXP", S, "v", "exponential base 2"),
        _op("LOG", S, "v", "logarithm base 2"),
        _op("LIT", V, "v", "light coefficients"),
        _op("DPH", B, "ssss", "homogeneous dot product", vp11=True),
        _op("RCC", S, "ssss", "reciprocal clamped", vp11=True),
        _op("SUB", B, "v", "subtract", vp11=True),
        _op("ABS", V, "v", "absolute value", vp11=True),
    )
}

COMPONENTS = "xyzw"

#: Vertex attribute mnemonics (Table X.3) and their register numbers.
ATTRIB_NAMES: dict[str, int] = {
    "OPOS": 0, "WGHT": 1, "NRML": 2, "COL0": 3, "COL1": 4, "FOGC": 5,
    **{f"TEX{i}": 8 + i for i in range(8)},
}
#: The canonical name of each attribute register: its mnemonic where it has one.
ATTRIB_CANONICAL: dict[int, str] = {n: name for name, n in ATTRIB_NAMES.items()}

#: Vertex result registers (Table X.1), in table order; the index is the IR's output index.
OUTPUT_NAMES: tuple[str, ...] = (
    "HPOS", "COL0", "COL1", "BFC0", "BFC1", "FOGC", "PSIZ",
    *(f"TEX{i}" for i in range(8)),
)
OUTPUT_INDEX: dict[str, int] = {name: i for i, name in enumerate(OUTPUT_NAMES)}
HPOS = OUTPUT_INDEX["HPOS"]

NUM_ATTRIBS = 16
NUM_PARAMS = 96
NUM_TEMPS = 12
NUM_OUTPUTS = len(OUTPUT_NAMES)
REL_OFFSET_MIN = -64  # §2.14.1.7 <progParamNegOffset>: 0..64
REL_OFFSET_MAX = 63  # §2.14.1.7 <progParamPosOffset>: 0..63
MAX_INSTRUCTIONS = 128
MAX_INSTRUCTIONS_POSITION_INVARIANT = 124  # NV_vertex_program1_1 §2.14.B
OPTIONS = ("NV_position_invariant",)
