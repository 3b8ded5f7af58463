"""Hypothesis strategies: valid programs built as IR (any version, every opcode, every operand
form), and extreme float32 values, shared by the assembler and the executor tests."""

from __future__ import annotations

import numpy as np
from hypothesis import strategies as st

from vpasm.asm.ir import DstReg, Instruction, Program, RegFile, SrcReg
from vpasm.asm.isa import (
    HPOS,
    NUM_OUTPUTS,
    NUM_PARAMS,
    NUM_TEMPS,
    OPCODES,
    OUTPUT_NAMES,
    REL_OFFSET_MAX,
    REL_OFFSET_MIN,
    OpClass,
    Version,
)

OUTPUT_TEX0 = OUTPUT_NAMES.index("TEX0")
MASKS = [m for m in ("x", "y", "xy", "z", "xz", "yz", "xyz", "w", "xw", "yw", "xyw", "zw",
                     "xzw", "yzw", "xyzw")]


@st.composite
def instructions(draw: st.DrawFn, version: Version, position_invariant: bool,
                 max_temp: int = NUM_TEMPS - 1, exclude: frozenset[str] = frozenset()
                 ) -> Instruction:
    names = [o.name for o in OPCODES.values() if (version is Version.VP11 or not o.vp11)
             and o.name not in exclude]
    info = OPCODES[draw(st.sampled_from(names))]
    vsp = version is Version.VSP10
    if info.cls is OpClass.ARL:
        dst = DstReg(RegFile.ADDRESS, 0, "x")
    else:
        kinds = ["temp", "out" if not vsp else "param"]
        kind = draw(st.sampled_from(kinds))
        mask = draw(st.sampled_from(MASKS))
        if kind == "temp":
            dst = DstReg(RegFile.TEMP, draw(st.integers(0, max_temp)), mask)
        elif kind == "param":
            dst = DstReg(RegFile.PARAM, draw(st.integers(0, NUM_PARAMS - 1)), mask)
        else:
            lo = 1 if position_invariant else 0
            dst = DstReg(RegFile.OUTPUT, draw(st.integers(lo, NUM_OUTPUTS - 1)), mask)
    # One program parameter register and one attribute per instruction (§2.14.1.7).
    if draw(st.booleans()):
        off = 0 if position_invariant else draw(st.integers(REL_OFFSET_MIN, REL_OFFSET_MAX))
        param = (off, True)
    else:
        param = (draw(st.integers(0, NUM_PARAMS - 1)), False)
    attrib = 0 if vsp else draw(st.integers(0, 15))
    srcs = []
    for _ in range(info.nsrc):
        file = draw(st.sampled_from([RegFile.TEMP, RegFile.ATTRIB, RegFile.PARAM]))
        if info.scalar_source:
            c = draw(st.integers(0, 3))
            swz = (c, c, c, c)
        else:
            swz = tuple(draw(st.lists(st.integers(0, 3), min_size=4, max_size=4)))
        neg = draw(st.booleans())
        if file is RegFile.TEMP:
            srcs.append(SrcReg(RegFile.TEMP, draw(st.integers(0, max_temp)), swz, neg))
        elif file is RegFile.ATTRIB:
            srcs.append(SrcReg(RegFile.ATTRIB, attrib, swz, neg))
        else:
            srcs.append(SrcReg(RegFile.PARAM, param[0], swz, neg, param[1]))
    return Instruction(info.name, dst, tuple(srcs))


@st.composite
def programs(draw: st.DrawFn, versions: tuple[Version, ...] = tuple(Version),
             max_instructions: int = 24, max_temp: int = NUM_TEMPS - 1,
             exclude: frozenset[str] = frozenset()) -> Program:
    """A valid program: every rule of validate.py holds by construction. ``exclude`` names
    opcodes not to draw."""
    version = draw(st.sampled_from(versions))
    pi = version is Version.VP11 and draw(st.booleans())
    body = draw(st.lists(instructions(version, pi, max_temp, exclude), min_size=1,
                         max_size=max_instructions))
    if version is Version.VSP10:
        if not any(i.dst.file is RegFile.PARAM for i in body):
            body.append(Instruction("MOV", DstReg(RegFile.PARAM, draw(
                st.integers(0, NUM_PARAMS - 1)), "xyzw"), (SrcReg(RegFile.TEMP, 0),)))
    elif not pi and not any(i.dst.file is RegFile.OUTPUT and i.dst.index == HPOS for i in body):
        body.append(Instruction("MOV", DstReg(RegFile.OUTPUT, HPOS, "xyzw"),
                                (SrcReg(RegFile.ATTRIB, 0),)))
    options = ("NV_position_invariant",) if pi else ()
    return Program(version, tuple(body), options)


@st.composite
def programs_around(draw: st.DrawFn, opcodes: tuple[str, ...] = ("EXP", "LOG", "LIT"),
                    max_instructions: int = 16) -> Program:
    """A VP1.0 program with an instruction of ``opcodes`` in the middle whose result reaches
    an output: random code, then the instruction (on a temporary or an attribute), more random
    code, and a last MAD into o[TEX0] that reads the instruction's destination (so liveness
    cannot drop it)."""
    before = draw(programs(versions=(Version.VP10,), max_instructions=max_instructions))
    after = draw(programs(versions=(Version.VP10,), max_instructions=max_instructions))
    op = draw(st.sampled_from(opcodes))
    dst = draw(st.integers(0, NUM_TEMPS - 1))
    if draw(st.booleans()):
        src = SrcReg(RegFile.TEMP, draw(st.integers(0, NUM_TEMPS - 1)),
                     tuple(draw(st.lists(st.integers(0, 3), min_size=4, max_size=4))))
    else:
        src = SrcReg(RegFile.ATTRIB, draw(st.integers(0, 15)))
    if OPCODES[op].scalar_source:
        c = draw(st.integers(0, 3))
        src = SrcReg(src.file, src.index, (c, c, c, c), src.negate)
    middle = Instruction(op, DstReg(RegFile.TEMP, dst, "xyzw"), (src,))
    last = Instruction("MAD", DstReg(RegFile.OUTPUT, OUTPUT_TEX0, "xyzw"), (
        SrcReg(RegFile.TEMP, dst), SrcReg(RegFile.TEMP, draw(st.integers(0, NUM_TEMPS - 1))),
        SrcReg(RegFile.PARAM, draw(st.integers(0, NUM_PARAMS - 1)))))
    return Program(Version.VP10, (*before.instructions, middle, *after.instructions, last))


_F32 = np.finfo(np.float32)
SPECIAL_FLOATS = [0.0, -0.0, 1.0, -1.0, 0.5, 2.0, float(_F32.max), -float(_F32.max),
                  float(_F32.tiny), -float(_F32.tiny), 1e-45, -1e-45, 1e-40, float("inf"),
                  float("-inf"), float("nan"), 128.0, -128.0, 127.99, 200.0, 1e30, -1e30, 95.5]


def floats32(extremes: bool = True) -> st.SearchStrategy[float]:
    finite = st.floats(width=32, allow_nan=False, allow_infinity=False, min_value=-1e6,
                       max_value=1e6)
    if not extremes:
        return finite
    return st.one_of(finite, st.sampled_from(SPECIAL_FLOATS),
                     st.floats(width=32, allow_nan=True, allow_infinity=True))
