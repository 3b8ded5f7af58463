"""NV2A microcode (vpasm.asm.nv2a): the field layout against both peers, golden words that
nv2a-vsh assembled, encode/decode round trips over every shipped and 500 generated programs
(with nv2a-vsh's words and both peers' disassembly of every slot, and the paired code run
against the original bit for bit), decoding of bad and random words, and the commands."""

from __future__ import annotations

import ctypes
import itertools
import re
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from nv2a_debug.py_nv2a_vsh_emu import Nv2aVshStep
from nv2a_vsh.assemble import assemble
from nv2a_vsh.nv2a_vsh_asm import vsh_instruction
from strategies import floats32, programs

import vpasm
from vpasm.asm import nv2a
from vpasm.asm.ir import DstReg, Instruction, Program, RegFile, SrcReg
from vpasm.asm.isa import OUTPUT_INDEX, OUTPUT_NAMES, Version
from vpasm.asm.nv2a.layout import (
    CONSTANT_BASE,
    FIELDS,
    HW_OUTPUT_NAMES,
    OUTPUT_TO_HW,
    attribute_map,
)
from vpasm.cli.main import main
from vpasm.verify.crosscheck import random_inputs
from vpasm.verify.nv2a import check_emulator

ROOT = Path(__file__).resolve().parent.parent
PROGRAMS = sorted((ROOT / "programs").glob("*.vp"))
GOLDEN = ROOT / "tests" / "fixtures" / "nv2a"


def load(path: Path) -> Program:
    return vpasm.parse(path.read_text(), path.name)


def encodable(p: Program) -> Program:
    """A generated program the NV2A can run: o[TEX4]..o[TEX7] moved to o[TEX0]..o[TEX3] (the
    NV2A has four texture units); the index attribute map takes every v[]."""
    tex3 = OUTPUT_INDEX["TEX3"]
    body = tuple(replace(i, dst=replace(i.dst, index=i.dst.index - 4))
                 if i.dst.file is RegFile.OUTPUT and i.dst.index > tex3 else i
                 for i in p.instructions)
    return replace(p, instructions=body)


GENERATED = programs().filter(lambda p: not p.position_invariant).map(encodable)


def words(mc: nv2a.Microcode) -> list[tuple[int, ...]]:
    return [tuple(w) for w in mc.words]


def vsh_words(mc: nv2a.Microcode) -> list[tuple[int, ...]]:
    """What nv2a-vsh assembles from vpasm's translation of the slots."""
    out, errors = assemble(nv2a.to_vsh(mc))
    assert not errors, errors
    return [tuple(w) for w in out]


def same_bits(a: dict[str, np.ndarray], b: dict[str, np.ndarray]) -> bool:
    return a.keys() == b.keys() and all(
        np.array_equal(a[k].view(np.uint32), b[k].view(np.uint32)) for k in a)


# ------------------------------------------------------------------------- the layout

def _ctypes_fields(struct: type[ctypes.Structure]) -> dict[str, tuple[int, int]]:
    """name -> (bit offset, width) of a ctypes bit-field structure (size = width << 16 |
    offset)."""
    return {name: (getattr(struct, name).size & 0xFFFF, getattr(struct, name).size >> 16)
            for name, _, _ in struct._fields_}  # type: ignore[misc]


def test_field_layout_is_nv2a_vsh_s() -> None:
    """Every field where nv2a-vsh's ctypes structures put it (words 1, 2 and 3)."""
    theirs = {}
    for word, struct in ((1, vsh_instruction._B), (2, vsh_instruction._C),
                         (3, vsh_instruction._D)):
        for name, (shift, width) in _ctypes_fields(struct).items():
            theirs[{"INPUT": "V", "A_TEMP_REG": "A_R", "B_TEMP_REG": "B_R",
                    "C_TEMP_REG_HIGH": "C_R_HIGH", "C_TEMP_REG_LOW": "C_R_LOW",
                    "OUT_TEMP_REG": "OUT_R"}.get(name, name)] = (word, shift, width)
    ours = {f.name: (f.word, f.shift, f.width) for f in FIELDS.values()}
    assert ours == theirs
    # Together the fields and the reserved bits cover the 128 bits once.
    used = [0, 0, 0, 0]
    for f in FIELDS.values():
        assert not used[f.word] & f.mask
        used[f.word] |= f.mask
    assert used == [0, 0x0FFFFFFF, 0xFFFFFFFF, 0xFFFFFFFF]


def test_output_names_are_the_peers() -> None:
    """o[] by name onto the NV2A's output registers, as both peers name them."""
    from nv2a_debug.py_nv2a_vsh_emu import OUTPUT_NAMES as DEBUG_NAMES

    short = {"HPOS": "oPos", "COL0": "oD0", "COL1": "oD1", "FOGC": "oFog", "PSIZ": "oPts",
             "BFC0": "oB0", "BFC1": "oB1", **{f"TEX{k}": f"oT{k}" for k in range(4)}}
    assert {hw: short[name] for hw, name in HW_OUTPUT_NAMES.items()} == DEBUG_NAMES
    assert {OUTPUT_NAMES[o] for o in OUTPUT_TO_HW} == set(short)


def test_attribute_maps() -> None:
    """nxdk: vp20compiler's hardware input names (OPOS..FOGC, PSIZ, BFC0, BFC1, TEX0..TEX3 in
    slots 0..12) matched by name; index: the register number."""
    nxdk = attribute_map("nxdk")
    assert nxdk == {0: 0, 1: 1, 2: 2, 3: 3, 4: 4, 5: 5, 8: 9, 9: 10, 10: 11, 11: 12}
    assert attribute_map("index") == {n: n for n in range(16)}
    with pytest.raises(vpasm.InputError, match="nxdk or index"):
        attribute_map("d3d")


# ------------------------------------------------------------------------- golden words

def _golden_words(name: str) -> list[tuple[int, ...]]:
    text = (GOLDEN / f"{name}.inl").read_text()
    return [tuple(int(x, 16) for x in line.rstrip(",").split(", "))
            for line in text.splitlines() if line.startswith("0x")]


GOLDEN_NAMES = sorted(p.name.removesuffix(".inl") for p in GOLDEN.glob("*.inl"))


def test_golden_covers_the_programs() -> None:
    assert {n.removesuffix(".paired") for n in GOLDEN_NAMES} == {
        p.stem for p in PROGRAMS} - {"vp11_features"}
    assert "lecture_lighting.paired" in GOLDEN_NAMES


@pytest.mark.parametrize("name", GOLDEN_NAMES)
def test_golden_words(name: str) -> None:
    """The words are nv2a-vsh's (it assembles the .vsh text to them today too); vpasm's
    encoder gives the same, its nv2a-vsh translation is the .vsh text, and its decoder reads
    nv2a-vsh's C output back to the program."""
    program = load(ROOT / "programs" / f"{name.removesuffix('.paired')}.vp")
    golden = _golden_words(name)
    vsh = (GOLDEN / f"{name}.vsh").read_text()
    theirs, errors = assemble(vsh)
    assert not errors and [tuple(w) for w in theirs] == golden
    mc = nv2a.encode(program, pair=name.endswith(".paired"))
    assert words(mc) == golden
    assert nv2a.to_vsh(mc) == vsh
    back = nv2a.decode(nv2a.read((GOLDEN / f"{name}.inl").read_bytes(), "c"))
    if name.endswith(".paired"):
        assert len(back.instructions) == len(program.instructions)
        assert run_same(program, back, 0)
    else:
        assert back == nv2a.lower(program)


def test_lecture_golden_by_hand() -> None:
    """A few of the lecture's words taken apart field by field, from the hardware's layout."""
    w = _golden_words("lecture_lighting")
    f = {name: field.get(w[0]) for name, field in FIELDS.items()}  # DP4 o[HPOS].x, c[0], v[OPOS]
    assert (f["MAC"], f["ILU"], f["CONST"], f["V"], f["A_MUX"], f["B_MUX"]) == (7, 0, 96, 0, 3, 2)
    assert (f["OUT_O_MASK"], f["OUT_ORB"], f["OUT_ADDRESS"], f["OUT_MUX"]) == (8, 1, 0, 0)
    f = {name: field.get(w[10]) for name, field in FIELDS.items()}  # LIT R2, R1
    assert (f["MAC"], f["ILU"], f["C_MUX"], f["C_R_LOW"], f["OUT_R"], f["OUT_ILU_MASK"]) == (
        0, 7, 1, 1, 2, 15)
    f = {name: field.get(w[12]) for name, field in FIELDS.items()}  # MAD o[COL0].xyz, ...
    assert (f["OUT_ADDRESS"], f["OUT_O_MASK"], f["CONST"], f["FINAL"]) == (3, 14, 96 + 36, 1)
    paired = _golden_words("lecture_lighting.paired")
    f = {name: field.get(paired[9]) for name, field in FIELDS.items()}  # DP4 + LIT
    assert (f["MAC"], f["ILU"], f["OUT_ILU_MASK"], f["OUT_O_MASK"]) == (7, 7, 15, 8)


# ------------------------------------------------------------------------- shipped programs

def _vp11_variant() -> Program:
    """vp11_features.vp without its position-invariant option (which has no NV2A form),
    writing o[HPOS] instead, so that ABS, DPH, RCC and SUB go through the encoder too."""
    p = load(ROOT / "programs" / "vp11_features.vp")
    hpos = Instruction("MOV", DstReg(RegFile.OUTPUT, 0), (SrcReg(RegFile.ATTRIB, 0),))
    return replace(p, options=(), option_lines=(), instructions=(*p.instructions, hpos))


def shipped() -> list[tuple[str, Program]]:
    out = [(p.name, load(p)) for p in PROGRAMS if p.stem != "vp11_features"]
    return [*out, ("vp11_features.vp (not position-invariant)", _vp11_variant())]


def test_position_invariant_is_refused() -> None:
    """The NV2A has no position-invariant mode: one diagnostic, at the OPTION line."""
    with pytest.raises(vpasm.ProgramError) as info:
        nv2a.encode(load(ROOT / "programs" / "vp11_features.vp"))
    (d,) = info.value.diagnostics
    assert d.code == "nv2a-position-invariant" and d.line == 3 and d.column == 1
    assert "OPTION NV_position_invariant;" in info.value.render()


@pytest.mark.parametrize(("name", "program"), shipped(), ids=[n for n, _ in shipped()])
@pytest.mark.parametrize("fmt", nv2a.FORMATS)
def test_shipped_round_trip(name: str, program: Program, fmt: str) -> None:
    for pair in (False, True):
        mc = nv2a.encode(program, pair=pair)
        assert vsh_words(mc) == words(mc)
        back = nv2a.decode(nv2a.read(nv2a.write(mc, fmt), fmt),
                           version=program.version if fmt == "bin" else None)
        assert back.version is program.version
        if not pair:
            assert back == nv2a.lower(program)
        else:  # the paired code computes the same bits under spec
            assert run_same(program, back, 5)
        assert nv2a.decode(nv2a.read(nv2a.write(mc, fmt), fmt),
                           version=program.version) == back


def test_slot_counts() -> None:
    """--pair never adds a slot and shrinks the lecture program's (13 -> 12: its LIT, its
    result moved to R1, shares a slot with a DP4 of the transform)."""
    counts = {}
    for name, program in shipped():
        counts[name] = (len(nv2a.encode(program).words),
                        len(nv2a.encode(program, pair=True).words))
    assert counts["lecture_lighting.vp"] == (13, 12)
    assert all(paired <= plain for plain, paired in counts.values())
    assert sum(plain - paired for plain, paired in counts.values()) >= 8


# ------------------------------------------------------------------------- the peers' views

def _collapse_all(swz: tuple[int, ...]) -> str:
    """nv2a-vsh's disassembler prints a swizzle with every run of one component collapsed
    (xxyz as xyz, which reads back as xyzz): spec/DEVIATIONS.md, nv2a-vsh."""
    text = "".join(k for k, _ in itertools.groupby("xyzw"[s] for s in swz))
    return "" if text == "xyzw" else "." + text


def _collapse_tail(swz: tuple[int, ...]) -> str:
    letters = "".join("xyzw"[s] for s in swz)
    if letters == "xyzw":
        return ""
    while len(letters) > 1 and letters[-1] == letters[-2]:
        letters = letters[:-1]
    return "." + letters


_VSH_OUT = {"HPOS": "oPos", "COL0": "oD0", "COL1": "oD1", "FOGC": "oFog", "PSIZ": "oPts",
            "BFC0": "oB0", "BFC1": "oB1", **{f"TEX{k}": f"oT{k}" for k in range(4)}}


def expected_disassembly(slot: nv2a.Slot, amap: dict[int, int], style: str) -> str:
    """A slot as nv2a-vsh's VshInstruction.disassemble ("vsh") or nv2a-debug's step parser
    ("debug") prints it, from vpasm's IR: register numbers, names and order their way."""
    def src(s: SrcReg) -> str:
        if s.file is RegFile.TEMP:
            reg = f"R{s.index}"
        elif s.file is RegFile.ATTRIB:
            reg = f"v{amap[s.index]}"
        else:
            reg = f"c[{'A0+' if s.relative else ''}{CONSTANT_BASE + s.index}]"
        swz = _collapse_all(s.swizzle) if style == "vsh" else _collapse_tail(s.swizzle)
        return ("-" if s.negate else "") + reg + swz

    def dst(d: DstReg) -> str:
        mask = "" if d.mask == "xyzw" else "." + d.mask
        if style == "vsh" and d.file in (RegFile.TEMP, RegFile.OUTPUT, RegFile.PARAM):
            mask = "." + d.mask
        if d.file is RegFile.ADDRESS:
            return "A0"
        if d.file is RegFile.TEMP:
            return f"R{d.index}{mask}"
        if d.file is RegFile.OUTPUT:
            return _VSH_OUT[OUTPUT_NAMES[d.index]] + mask
        return f"c[{CONSTANT_BASE + d.index}]{mask}"

    return " + ".join(f"{i.opcode} {dst(i.dst)}, " + ", ".join(src(s) for s in i.srcs)
                      for i in slot.instructions)


def check_peer_views(mc: nv2a.Microcode) -> None:
    """Both peers read every slot as the instructions vpasm put there."""
    amap = attribute_map(mc.attributes)
    for slot, w in zip(mc.slots, mc.words, strict=True):
        vsh = vsh_instruction.VshInstruction(empty_final=True)
        vsh.set_values(list(w))
        assert vsh.disassemble() == expected_disassembly(slot, amap, "vsh"), slot
        assert Nv2aVshStep(list(w)).source() == expected_disassembly(slot, amap, "debug"), slot


@pytest.mark.parametrize(("name", "program"), shipped(), ids=[n for n, _ in shipped()])
def test_shipped_peer_views(name: str, program: Program) -> None:
    for pair in (False, True):
        check_peer_views(nv2a.encode(program, pair=pair))


# ------------------------------------------------------------------------- generated programs

def run_same(program: Program, other: Program, seed: int) -> bool:
    """Bit for bit the same results under spec on random extreme inputs."""
    if program.is_state_program:
        rng = np.random.default_rng(seed)
        consts = rng.normal(scale=2, size=(96, 4)).astype(np.float32)
        v0 = [float(x) for x in rng.normal(size=4).astype(np.float32)]
        a = vpasm.run_state_program(program, consts, v0, numerics="spec")
        b = vpasm.run_state_program(other, consts, v0, numerics="spec")
        return bool(np.array_equal(a.view(np.uint32), b.view(np.uint32)))
    attrs, consts = random_inputs(program, 16, seed, extremes=True)
    outs = sorted({i.dst.index for i in program.instructions
                   if i.dst.file is RegFile.OUTPUT})
    return same_bits(vpasm.run(program, attrs, consts, outputs=outs, numerics="spec",
                               backend="reference"),
                     vpasm.run(other, attrs, consts, outputs=outs, numerics="spec",
                               backend="reference"))


@settings(max_examples=500)
@given(GENERATED, st.sampled_from(nv2a.FORMATS), st.integers(0, 2**20), st.booleans())
def test_generated_programs(program: Program, fmt: str, seed: int, extremes: bool) -> None:
    """500 generated programs a run: each encodes, decodes back equal (through a file of the
    drawn format), gives nv2a-vsh's words and both peers' disassembly; paired, gives
    nv2a-vsh's words and computes the same bits; and runs on nv2a_vsh_cpu within the
    envelope but where a documented departure decides (vpasm.verify.nv2a)."""
    mc = nv2a.encode(program, attributes="index")
    data = nv2a.write(mc, fmt)
    version = program.version if fmt == "bin" else None
    assert nv2a.decode(nv2a.read(data, fmt), version=version,
                       attributes="index") == nv2a.lower(program)
    assert vsh_words(mc) == words(mc)
    check_peer_views(mc)
    paired = nv2a.encode(program, pair=True, attributes="index")
    assert len(paired.words) <= len(mc.words)
    assert vsh_words(paired) == words(paired)
    check_peer_views(paired)
    back = nv2a.decode(nv2a.read(nv2a.write(paired)))
    assert sorted(i.opcode for i in back.instructions) == sorted(
        i.opcode for i in nv2a.lower(program).instructions)
    assert run_same(program, back, seed)
    report = check_emulator(program, n=8, seed=seed, extremes=extremes, pair=seed % 2 == 1)
    assert report.ok, report.beyond[:4]


@given(programs(), st.integers(0, 2**20))
def test_lowering_is_exact(program: Program, seed: int) -> None:
    """SUB as ADD of the negation and ABS as MAX(a, -a) give the same bits under spec."""
    assert run_same(program, nv2a.lower(program), seed)


@given(st.lists(floats32(), min_size=4, max_size=4))
def test_abs_as_max_on_extremes(values: list[float]) -> None:
    p = vpasm.parse("!!VP1.1\nABS o[TEX0], v[TEX0];\nMOV o[HPOS], v[OPOS];\nEND\n")
    attrs = {8: np.array([values], dtype=np.float32)}
    assert same_bits(vpasm.run(p, attrs, numerics="spec"),
                     vpasm.run(nv2a.lower(p), attrs, numerics="spec"))


# ------------------------------------------------------------------------- the mapping

def test_constant_mapping() -> None:
    """c[k] is hardware constant 96 + k, so every relative offset VP1.x has fits the unsigned
    CONST field: c[A0.x-64] is 32, c[A0.x+63] is 159; both peers read them back so."""
    p = vpasm.parse("!!VP1.0\nARL A0.x, v[0].x;\nMOV o[TEX0], c[A0.x-64];\n"
                    "MOV o[TEX1], c[A0.x+63];\nMOV o[HPOS], c[95];\nEND\n")
    mc = nv2a.encode(p)
    consts = [FIELDS["CONST"].get(w) for w in mc.words[1:]]
    assert consts == [32, 159, 191]
    assert [FIELDS["A0X"].get(w) for w in mc.words] == [0, 1, 1, 0]
    assert Nv2aVshStep(list(mc.words[1])).source() == "MOV oT0, c[A0+32]"
    assert nv2a.decode(mc.words) == p


def test_nxdk_attribute_map_matches_vp20compiler() -> None:
    """v[TEX0] reads input 9 under the nxdk map, input 8 under the index map; v[6] has no
    nxdk slot."""
    p = vpasm.parse("!!VP1.0\nMOV o[TEX0], v[TEX0];\nMOV o[HPOS], v[OPOS];\nEND\n")
    assert FIELDS["V"].get(nv2a.encode(p).words[0]) == 9
    assert FIELDS["V"].get(nv2a.encode(p, attributes="index").words[0]) == 8
    q = vpasm.parse("!!VP1.0\nMOV o[TEX0], v[6];\nMOV o[HPOS], v[OPOS];\nEND\n", "six.vp")
    with pytest.raises(vpasm.ProgramError) as info:
        nv2a.encode(q)
    (d,) = info.value.diagnostics
    assert d.code == "nv2a-attribute" and (d.line, d.column) == (2, 14)
    assert "in 'MOV o[TEX0], v[6];'" in d.message and "index map" in d.message
    assert nv2a.decode(nv2a.read(nv2a.write(nv2a.encode(q, attributes="index")))) == q


def test_texture_outputs_beyond_four_are_refused() -> None:
    p = vpasm.parse("!!VP1.0\nMOV o[HPOS], v[OPOS];\nMOV o[TEX5], v[OPOS];\n"
                    "MOV o[TEX7].x, v[NRML];\nEND\n", "tex.vp")
    with pytest.raises(vpasm.ProgramError) as info:
        nv2a.encode(p)
    assert [(d.code, d.line) for d in info.value.diagnostics] == [("nv2a-output", 3),
                                                                   ("nv2a-output", 4)]
    assert "o[TEX5] has no NV2A output register" in info.value.diagnostics[0].message


def test_hand_built_programs_are_validated() -> None:
    """encode takes IR built without the parser too: it is validated first."""
    bad = Program(Version.VP10, (Instruction("MOV", DstReg(RegFile.OUTPUT, 0), (
        SrcReg(RegFile.PARAM, 200),)),))
    with pytest.raises(vpasm.ProgramError, match="param-out-of-range"):
        nv2a.encode(bad)
    mad = vpasm.parse("!!VP1.0\nMAD R0, v[0], c[0], R1;\nRCP R1.x, R2.x;\n"
                      "MOV o[HPOS], v[0];\nEND\n").instructions
    with pytest.raises(vpasm.InputError, match="port C"):
        nv2a.encode_slot(nv2a.Slot(mac=mad[0], ilu=mad[1]))
    with pytest.raises(vpasm.InputError, match="does not run on the ILU"):
        nv2a.encode_slot(nv2a.Slot(ilu=mad[0]))


def test_header_carries_kind_and_map() -> None:
    p = vpasm.parse("!!VP1.1\nMOV o[HPOS], v[OPOS];\nMOV o[TEX0], v[6];\nEND\n")
    text = nv2a.write(nv2a.encode(p, attributes="index")).decode()
    assert "// vpasm: !!VP1.1 attributes=index" in text
    assert nv2a.decode(nv2a.read(text)) == p  # without the header: VP1.0 and the nxdk map
    bare = "\n".join(line.split("//")[0] for line in text.splitlines())
    assert nv2a.decode(nv2a.read(bare), attributes="index").version is Version.VP10
    with pytest.raises(vpasm.ProgramError, match=r"v6, which has no VP1\.x name"):
        nv2a.decode(nv2a.read(bare))


# ------------------------------------------------------------------------- decoding bad words

LECTURE = _golden_words("lecture_lighting")  # slot 1: DP4 o[HPOS].x; slot 11: LIT R2, R1


def _decode_error(slots: list[list[int]] | str, fmt: str = "c") -> vpasm.ProgramError:
    with pytest.raises(vpasm.ProgramError) as info:
        if isinstance(slots, str):
            nv2a.decode(nv2a.read(slots, fmt, "bad.inl"))
        else:
            nv2a.decode(slots)
    assert len(info.value.diagnostics) >= 1
    return info.value


def _with(slot: tuple[int, ...], **fields: int) -> list[int]:
    w = list(slot)
    for name, value in fields.items():
        FIELDS[name].put(w, value)
    return w


@pytest.mark.parametrize(("slot", "change", "code", "message"), [
    (10, {"C_R_HIGH": 3, "C_R_LOW": 0}, "nv2a-register", "R12, the NV2A's read alias"),
    (10, {"C_R_HIGH": 3, "C_R_LOW": 1}, "nv2a-register", "reads R13; the temporaries"),
    (0, {"A_MUX": 0}, "nv2a-register", "operand A selects no register"),
    (0, {"MAC": 14}, "nv2a-opcode", "MAC opcode 14 does not exist"),
    (0, {"OUT_ADDRESS": 1}, "nv2a-register", "output register o1 has no VP1.x name"),
    (0, {"CONST": 20}, "nv2a-constant", "NV2A constant 20"),
    (0, {"CONST": 20, "A0X": 1}, "nv2a-constant", "c[A0.x-76]"),
    (0, {"OUT_MUX": 1}, "nv2a-output", "comes from the ILU, which has no operation"),
    (0, {"OUT_ORB": 0, "OUT_ADDRESS": 40}, "nv2a-constant", "writes NV2A constant 40"),
    (10, {"OUT_R": 13}, "nv2a-register", "the ILU writes R13"),
    (4, {"MAC": 13}, "nv2a-output", "ARL writes only A0.x"),
])
def test_bad_slot(slot: int, change: dict[str, int], code: str, message: str) -> None:
    slots = [list(w) for w in LECTURE]
    slots[slot] = _with(LECTURE[slot], **change)
    exc = _decode_error(slots)
    (d,) = exc.diagnostics
    assert d.code == code and message in d.message
    assert d.message.startswith(f"slot {slot + 1}: ")
    assert d.line == slot + 1  # given as words, a slot's "line" is its number


def test_framing_diagnostics() -> None:
    slots = [list(w) for w in LECTURE]
    assert _decode_error([*slots[:-1], _with(slots[-1], FINAL=0)]).diagnostics[0].code == \
        "nv2a-no-final"
    exc = _decode_error([_with(slots[0], FINAL=1), *slots[1:]])
    assert exc.diagnostics[0].code == "nv2a-after-final" and "slot 2" in exc.diagnostics[0].message
    exc = _decode_error([[1, *slots[0][1:]], *slots[1:]])
    assert exc.diagnostics[0].code == "nv2a-reserved"
    assert _decode_error([]).diagnostics[0].code == "nv2a-empty"
    # A swap in one slot: the MAC moves R1 to R0 while the ILU moves R0 to R1. Each reads
    # what the other writes; no sequence of VP1.x instructions does that without a spare.
    swap = vpasm.parse("!!VP1.0\nMOV R0, R1;\nMOV o[HPOS], v[OPOS];\nEND\n")
    w = nv2a.encode_slot(nv2a.Slot(mac=swap.instructions[0]), "nxdk")
    w = _with(w, ILU=1, C_MUX=1, C_R_HIGH=0, C_R_LOW=0, OUT_ILU_MASK=15)
    exc = _decode_error([w, list(nv2a.encode(swap).words[1])])
    (d,) = exc.diagnostics
    assert d.code == "nv2a-order" and "each read what the other writes" in d.message
    # The MAC and ILU both writing R1.x.
    w = _with(w, C_R_LOW=2, OUT_R=1)
    assert _decode_error([w, list(nv2a.encode(swap).words[1])]).diagnostics[0].message \
        .endswith("both write R1.x")


def test_text_diagnostics_point_at_the_place() -> None:
    exc = _decode_error("0x0, 0x1,\n0x2 0x3,\n")
    d = exc.diagnostics[0]
    assert (d.code, d.line, d.column) == ("nv2a-syntax", 2, 5)
    assert "bad.inl:2:5: error: expected a comma between two words" in exc.render()
    d = _decode_error("0x0, 0x1, 0x2,\n  0x3, 0x4, # no\n").diagnostics[0]
    assert (d.code, d.line, d.column) == ("nv2a-syntax", 2, 13)
    assert _decode_error("0x0, 010,").diagnostics[0].code == "nv2a-number"
    assert "does not fit in a 32-bit word" in _decode_error("0x123456789,").diagnostics[0].message
    d = _decode_error("0, 0, 0, 0,\n0, 0,\n").diagnostics[0]
    assert (d.code, d.line, d.column) == ("nv2a-word-count", 2, 1)
    assert _decode_error("/* open", "c").diagnostics[0].code == "nv2a-syntax"
    assert _decode_error("00000000 zz", "hex").diagnostics[0].code == "nv2a-syntax"
    with pytest.raises(vpasm.ProgramError, match="not whole slots of 16"):
        nv2a.read(b"\0" * 20, "bin")
    with pytest.raises(vpasm.InputError):
        nv2a.decode([[0, 0, 0]])


_SLOT = st.tuples(st.just(0), st.integers(0, 2**28 - 1), st.integers(0, 2**32 - 1),
                  st.integers(0, 2**32 - 1))


@given(st.lists(_SLOT, min_size=1, max_size=8), st.booleans())
def test_random_words_decode_or_say_why(slots: list[tuple[int, ...]], final: bool) -> None:
    """Random words (word 0 zero and no reserved bit, so the slots' fields are exercised):
    a program, or diagnostics that each say which slot, never a traceback."""
    if final:
        slots = [*slots[:-1], tuple(_with(slots[-1], FINAL=1))]
    try:
        program = nv2a.decode(slots)
    except vpasm.ProgramError as exc:
        assert exc.diagnostics and all("\n" not in d.message for d in exc.diagnostics)
        return
    assert vpasm.parse(vpasm.format(program)) == program


@given(st.binary(max_size=300), st.sampled_from(nv2a.FORMATS))
def test_random_files_decode_or_say_why(data: bytes, fmt: str) -> None:
    try:
        nv2a.decode(nv2a.read(data, fmt))
    except vpasm.ProgramError as exc:
        assert exc.diagnostics
        exc.render()


# ------------------------------------------------------------------------- the commands

def test_cli_encode_decode(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    lecture = str(ROOT / "programs" / "lecture_lighting.vp")
    inl = tmp_path / "lecture.inl"
    assert main(["encode", lecture, "-o", str(inl), "--pair"]) == 0
    assert "13 instructions in 12 slots (1 paired)" in capsys.readouterr().out
    assert [tuple(int(x, 16) for x in re.findall(r"0x([0-9a-f]{8})", line))
            for line in inl.read_text().splitlines() if line.startswith("0x")] == \
        _golden_words("lecture_lighting.paired")
    assert main(["decode", str(inl)]) == 0
    text = capsys.readouterr().out
    assert text.startswith("!!VP1.0\n") and "LIT R1, R1;" in text
    assert main(["encode", lecture, "-o", str(tmp_path / "l.bin")]) == 0
    capsys.readouterr()
    assert (tmp_path / "l.bin").stat().st_size == 13 * 16
    assert main(["decode", str(tmp_path / "l.bin"), "--version", "VP1.0"]) == 0
    assert vpasm.parse(capsys.readouterr().out) == load(ROOT / "programs/lecture_lighting.vp")
    assert main(["encode", lecture, "--format", "hex"]) == 0
    hex_text = capsys.readouterr().out
    assert "00000000 00ec001b 0c36106c 20708800" in hex_text


def test_cli_errors(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["encode", str(ROOT / "programs" / "vp11_features.vp")]) == 1
    err = capsys.readouterr().err
    assert "vp11_features.vp:3:1: error: OPTION NV_position_invariant has no NV2A form" in err
    bad = tmp_path / "bad.inl"
    bad.write_text("0x0, 0x0, 0x0, 0x0,\n0x0, 0x1\n")
    assert main(["decode", str(bad)]) == 1
    err = capsys.readouterr().err
    assert "bad.inl:2:1: error: 6 words are not whole slots of 4" in err
    assert "Traceback" not in err
    assert main(["decode", str(tmp_path / "missing.inl")]) == 2
    assert "cannot read" in capsys.readouterr().err
