"""The program IR: frozen dataclasses built by the parser and read by everything downstream.

Source positions ride along on every node but take no part in equality, so a program parsed from
its own canonical text compares equal to the original (``parse(format(p)) == p``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum

from .isa import ATTRIB_CANONICAL, COMPONENTS, OPCODES, OUTPUT_NAMES, OpInfo, Version


@dataclass(frozen=True)
class Span:
    """Where a node came from: byte offset (what PROGRAM_ERROR_POSITION_NV counts) and 1-based
    line and column of its first character, plus the byte offset just past its end."""

    offset: int
    line: int
    column: int
    end: int

    @staticmethod
    def none() -> Span:
        return Span(-1, 0, 0, -1)


NOWHERE = Span.none()


class RegFile(Enum):
    """Register files of §2.14.1.1-2.14.1.5, spelled as in the assembly."""

    ATTRIB = "v"
    PARAM = "c"
    TEMP = "R"
    OUTPUT = "o"
    ADDRESS = "A0"


Swizzle = tuple[int, int, int, int]
IDENTITY: Swizzle = (0, 1, 2, 3)


@dataclass(frozen=True)
class SrcReg:
    """A source operand: register, optional relative address, swizzle and negation.

    For ``c[A0.x + k]`` ``relative`` is true and ``index`` is the offset ``k``. A scalar operand
    (``R0.y``) has its one component replicated in all four swizzle slots.
    """

    file: RegFile
    index: int
    swizzle: Swizzle = IDENTITY
    negate: bool = False
    relative: bool = False
    span: Span = field(default=NOWHERE, compare=False, repr=False)

    def register_text(self) -> str:
        """The register as written, without swizzle or sign (``c[A0.x+3]``, ``v[NRML]``)."""
        return register_text(self.file, self.index, self.relative)

    @property
    def key(self) -> tuple[RegFile, int, bool]:
        """Identity of the register read, for the one-unique-register rules of §2.14.1.7."""
        return (self.file, self.index, self.relative)


@dataclass(frozen=True)
class DstReg:
    """A destination: register and write mask (a subset of xyzw, kept in xyzw order)."""

    file: RegFile
    index: int
    mask: str = "xyzw"
    span: Span = field(default=NOWHERE, compare=False, repr=False)

    def register_text(self) -> str:
        return register_text(self.file, self.index, False)

    @property
    def mask_indices(self) -> tuple[int, ...]:
        return tuple(COMPONENTS.index(c) for c in self.mask)


@dataclass(frozen=True)
class Instruction:
    """One instruction: opcode, destination, sources (1 to 3)."""

    opcode: str
    dst: DstReg
    srcs: tuple[SrcReg, ...]
    span: Span = field(default=NOWHERE, compare=False, repr=False)

    @property
    def info(self) -> OpInfo:
        return OPCODES[self.opcode]


@dataclass(frozen=True)
class Comment:
    """A ``#`` comment kept so that the printer can put it back; not part of program identity."""

    text: str
    line: int


@dataclass(frozen=True)
class Program:
    """A parsed program: kind, options and instructions. ``source`` (the text as
    `text.source_text` reads it) and ``filename`` are carried for diagnostics and the printer
    only."""

    version: Version
    instructions: tuple[Instruction, ...]
    options: tuple[str, ...] = ()
    source: str = field(default="", compare=False, repr=False)
    filename: str = field(default="<program>", compare=False, repr=False)
    comments: tuple[Comment, ...] = field(default=(), compare=False, repr=False)
    end_span: Span = field(default=NOWHERE, compare=False, repr=False)
    #: The line of each OPTION statement (repeats included), for the printer's comments.
    option_lines: tuple[int, ...] = field(default=(), compare=False, repr=False)
    #: Program parameters the text itself sets (Direct3D's ``def c3, ...`` and the constants a
    #: macro such as ``exp`` needs), as (index, (x, y, z, w)) in index order: written into c[]
    #: before the program runs. Part of what the program computes, so part of its identity.
    defines: tuple[tuple[int, tuple[float, float, float, float]], ...] = ()
    #: The text the program was read from: "vp" (!!VP1.x), "vs.1.0", "vs.1.1", "xvs.1.1",
    #: "xvss.1.1" or "nv2a-vsh" (vpasm.asm.dialects). Not part of its identity.
    dialect: str = field(default="vp", compare=False, repr=False)
    #: Where the text co-issues two instructions in one NV2A slot (nv2a-vsh's ``mac + ilu``):
    #: the index of the first of each pair. The encoder keeps these slots as written.
    pairs: tuple[int, ...] = field(default=(), compare=False, repr=False)

    @property
    def position_invariant(self) -> bool:
        return "NV_position_invariant" in self.options

    @property
    def is_state_program(self) -> bool:
        return self.version.is_state_program

    def _repr_html_(self) -> str:
        """Jupyter: the listing with its diagnostics (`vpasm._display.program_html`)."""
        from .._display import program_html

        return program_html(self)


def register_text(file: RegFile, index: int, relative: bool) -> str:
    """Canonical spelling of a register."""
    if file is RegFile.TEMP:
        return f"R{index}"
    if file is RegFile.ADDRESS:
        return "A0"
    if file is RegFile.ATTRIB:
        return f"v[{ATTRIB_CANONICAL.get(index, index)}]"
    if file is RegFile.OUTPUT:
        name = OUTPUT_NAMES[index] if 0 <= index < len(OUTPUT_NAMES) else str(index)
        return f"o[{name}]"
    if relative:
        if index == 0:
            return "c[A0.x]"
        return f"c[A0.x{'+' if index > 0 else '-'}{abs(index)}]"
    return f"c[{index}]"
