"""The assembler: grammar productions, every load-time rule, golden diagnostics, round trip."""

from __future__ import annotations

import json
import random
from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st
from strategies import programs

import vpasm
from vpasm.asm.ir import RegFile
from vpasm.asm.isa import OPCODES, Version
from vpasm.asm.validate import validate
from vpasm.cli.main import main as cli_main

HERE = Path(__file__).parent
ERRORS = sorted((HERE / "errors").glob("*.vp"))
VALID = sorted((HERE / "valid").glob("*.vp"))
PROGRAMS = sorted((HERE.parent / "programs").glob("*.vp"))
HPOS = "MOV o[HPOS], v[OPOS];"


def read(path: Path) -> str:
    return path.read_bytes().decode("utf-8")


def codes(source: str) -> list[str]:
    return [d.code for d in vpasm.check(source)]


# ------------------------------------------------------------------------- golden files

@pytest.mark.parametrize("path", ERRORS, ids=lambda p: p.stem)
def test_golden_diagnostics(path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """The CLI prints exactly the expected text, and code/line/column/offset match."""
    expected_text = path.with_suffix(".expected").read_text()
    expected = json.loads(path.with_suffix(".json").read_text())
    source = read(path)
    got = [{"code": d.code, "line": d.line, "column": d.column, "offset": d.offset}
           for d in vpasm.check(source, path.name)]
    assert got == expected
    import os
    cwd = os.getcwd()
    os.chdir(path.parent)
    try:
        assert cli_main(["check", path.name]) == 1
    finally:
        os.chdir(cwd)
    assert capsys.readouterr().out == expected_text


@pytest.mark.parametrize("path", ERRORS, ids=lambda p: p.stem)
def test_offsets_are_byte_positions(path: Path) -> None:
    """The offset is the byte position of line:column, or the length for whole-program rules."""
    source = read(path)
    data = source.encode("utf-8")
    lines = source.splitlines(keepends=True)
    for d in vpasm.check(source):
        if d.code in ("no-hpos-write", "no-param-write"):
            assert d.offset == len(data)
            continue
        prefix = "".join(lines[: d.line - 1]) + lines[d.line - 1][: d.column - 1] \
            if d.line <= len(lines) else source
        assert d.offset == len(prefix.encode("utf-8")), d


@pytest.mark.parametrize("path", VALID + PROGRAMS, ids=lambda p: p.stem)
def test_valid_programs(path: Path) -> None:
    assert vpasm.check(read(path)) == []


def test_parse_raises_program_error_with_all_diagnostics() -> None:
    with pytest.raises(vpasm.ProgramError) as info:
        vpasm.parse(read(HERE / "errors" / "many_errors.vp"), "many.vp")
    err = info.value
    assert [d.code for d in err.diagnostics] == [
        "temp-out-of-range", "param-out-of-range", "two-param-registers",
        "missing-scalar-suffix", "bad-write-mask", "bad-swizzle", "no-hpos-write"]
    assert err.position == err.diagnostics[0].offset == 53
    assert "many.vp:2:5: error:" in str(err)


# ------------------------------------------------------------------------- rules, one by one

def vp(*lines: str, header: str = "!!VP1.0") -> str:
    return "\n".join([header, *lines, "END"]) + "\n"


@pytest.mark.parametrize(("body", "code"), [
    (["ADD R0, c[0], c[1];"], "two-param-registers"),
    (["ADD R0, c[A0.x+1], c[1];"], "two-param-registers"),
    (["ADD R0, c[A0.x+1], c[A0.x+2];"], "two-param-registers"),
    (["ADD R0, c[A0.x], c[0];"], "two-param-registers"),
    (["ADD R0, v[0], v[1];"], "two-attribute-registers"),
    (["MAD R0, v[NRML], R1, v[3];"], "two-attribute-registers"),
    (["MOV R0.yx, R1;"], "bad-write-mask"),
    (["MOV R0.xx, R1;"], "bad-write-mask"),
    (["MOV R0.wzyx, R1;"], "bad-write-mask"),
    (["MOV R0, R1.xy;"], "bad-swizzle"),
    (["MOV R0, R1.xyz;"], "bad-swizzle"),
    (["MOV R0, R1.xyzwx;"], "bad-swizzle"),
    (["MOV R0, R1.q;"], "bad-component"),
    (["MOV R0, R1.X;"], "bad-component"),
    (["RCP R0, R1;"], "missing-scalar-suffix"),
    (["EXP R0, R1.xy;"], "scalar-swizzle"),
    (["ARL A0.x, v[0];"], "missing-scalar-suffix"),
    (["MOV R0, c[96];"], "param-out-of-range"),
    (["MOV R0, c[A0.x+64];"], "offset-out-of-range"),
    (["MOV R0, c[A0.x-65];"], "offset-out-of-range"),
    (["MOV R12, R0;"], "temp-out-of-range"),
    (["MOV R0, R99;"], "temp-out-of-range"),
    (["MOV R0, R01;"], "unknown-register"),
    (["MOV R0, v[16];"], "attribute-out-of-range"),
    (["MOV R0, v[opos];"], "unknown-attribute"),
    (["MOV o[TEX8], R0;"], "unknown-output"),
    (["MOV o[0], R0;"], "unknown-output"),
    (["MOV v[0], R0;"], "attribute-write"),
    (["MOV A0.x, R0.x;"], "address-write"),
    (["MOV A0, R0;"], "address-write"),
    (["ARL R0.x, R1.x;"], "arl-destination"),
    (["ARL A0, R1.x;"], "arl-destination"),
    (["ARL A0.y, R1.x;"], "arl-destination"),
    (["MOV R0, A0.x;"], "address-read"),
    (["MOV R0, o[COL0];"], "output-read"),
    (["MOV c[0], R0;"], "param-write"),
    (["MOV R0, c[A0.y];"], "bad-address-component"),
    (["SUB R0, R1, R2;"], "vp11-opcode"),
    (["DPH R0, R1, R2;"], "vp11-opcode"),
    (["RCC R0, R1.x;"], "vp11-opcode"),
    (["ABS R0, R1;"], "vp11-opcode"),
    (["MOV R0, +R1;"], "plus-sign"),
])
def test_rule(body: list[str], code: str) -> None:
    assert code in codes(vp(HPOS, *body))


@pytest.mark.parametrize(("source", "code"), [
    (vp("MOV o[COL0], v[3];"), "no-hpos-write"),
    (vp(*[HPOS] * 129), "too-many-instructions"),
    (vp("OPTION NV_position_invariant;", *["MOV o[COL0], R0;"] * 125, header="!!VP1.1"),
     "too-many-instructions"),
    (vp("OPTION NV_position_invariant;", HPOS, header="!!VP1.1"), "hpos-position-invariant"),
    (vp("OPTION NV_position_invariant;", "MOV o[COL0], c[A0.x+1];", header="!!VP1.1"),
     "relative-offset-position-invariant"),
    (vp("OPTION NV_other;", HPOS, header="!!VP1.1"), "unknown-option"),
    (vp("OPTION NV_position_invariant;", "MOV o[COL0], R0;"), "option-not-allowed"),
    (vp(HPOS, "OPTION NV_position_invariant;", header="!!VP1.1"), "misplaced-option"),
    (vp("MOV R0, v[0];", header="!!VSP1.0"), "no-param-write"),
    (vp("MOV c[0], v[1];", header="!!VSP1.0"), "vsp-attribute"),
    (vp("MOV c[0], v[OPOS];", "MOV o[HPOS], R0;", header="!!VSP1.0"), "vsp-output-write"),
    (vp("MOV c[A0.x], v[0];", header="!!VSP1.0"), "relative-write"),
    ("!!VP1.0 " + HPOS, "missing-end"),
    ("!!VP1.0 " + HPOS + " END x", "text-after-end"),
    ("!!VP1.0 " + HPOS + " END;", "text-after-end"),
    ("!!VP1.0 mov o[HPOS], v[0]; END", "lowercase-opcode"),
    ("!!VP1.0 " + HPOS + " end", "lowercase-end"),
    ("!!VP1.0 FOO o[HPOS], v[0]; END", "unknown-opcode"),
    ("!!VP1.0 MOVX o[HPOS], v[0]; END", "unknown-opcode"),
    (" !!VP1.0 " + HPOS + " END", "missing-header"),
    ("# comment\n!!VP1.0 " + HPOS + " END", "missing-header"),
    ("!!vp1.0 " + HPOS + " END", "missing-header"),
    ("!!VP1.0 END", "empty-program"),
    ("\n!!VP1.0 " + HPOS + " END", "missing-header"),
    ("", "missing-header"),
    ("!!VP1.0 MOV o[HPOS], v[0] END", "syntax-error"),
])
def test_program_rule(source: str, code: str) -> None:
    assert code in codes(source)


def test_128_instructions_is_legal_and_124_position_invariant() -> None:
    assert codes(vp(*[HPOS] * 128)) == []
    assert codes(vp("OPTION NV_position_invariant;", *["MOV o[COL0], R0;"] * 124,
                    header="!!VP1.1")) == []


def test_repeated_option_and_spaced_suffix_letters_are_legal() -> None:
    p = vpasm.parse(vp("OPTION NV_position_invariant;", "OPTION NV_position_invariant;",
                       "MOV o[COL0].x y, v[0].w z y x;", header="!!VP1.1"))
    assert p.options == ("NV_position_invariant",)
    assert p.instructions[0].dst.mask == "xy" and p.instructions[0].srcs[0].swizzle == (
        3, 2, 1, 0)


def test_same_register_twice_is_legal() -> None:
    assert codes(vp(HPOS, "MAD R0, c[7], c[7].x, -c[7];", "MUL R1, v[NRML], v[2];",
                    "ADD R2, c[A0.x+3], c[A0.x+3];")) == []


def test_syntax_error_messages_name_what_was_expected() -> None:
    (d,) = vpasm.check("!!VP1.0\nMOV o[HPOS], v[0]\nEND\n")
    assert d.message.startswith("expected ';'") and (d.line, d.column) == (3, 1)
    (d,) = vpasm.check("!!VP1.0\nMOV o[HPOS], v[0];\n")
    assert d.message == "expected END at the end of the program"
    (d,) = vpasm.check("!!VP1.0 ADD R0, R1 R2; END")
    assert d.message.startswith("expected ','")


# ------------------------------------------------------------------------- productions

def test_every_production_parses() -> None:
    src = """!!VP1.1 # header comment
    OPTION NV_position_invariant;
    ARL A0.x, -v[WGHT].y;
    MOV R0, c[A0.x];
    LIT R1.xyzw, -R0.xyzw;
    ABS R2.yw, +R1.wzyx;
    RCP R3.x, c[5].w;  RSQ R3.y, R3.x;  EXP R4, R3.y;  LOG R5, -R4.z;  RCC R6, R5.z;
    MUL R7, R1, R2; ADD R7.x, R7, v[0]; DP3 R8, R7, c[9]; DP4 R8, R7, R7;
    DST R9, R7, R8; MIN R9.z, R9, R9; MAX R10, R9, -R9; SLT R11, R9, R10;
    SGE R11.xyw, R10, R9; DPH o[TEX0], R11, c[1]; SUB o[TEX7].w, R11, c[2];
    MAD o[COL0], v[COL0], c[3], R1; MOV o[COL1], v[4]; MOV o[BFC0], v[15];
    MOV o[BFC1], v[TEX7]; MOV o[FOGC].x, v[FOGC]; MOV o[PSIZ].x, v[TEX0];
    END"""
    p = vpasm.parse(src)
    assert p.version is Version.VP11 and p.position_invariant
    assert {i.opcode for i in p.instructions} == set(OPCODES)
    arl = p.instructions[0]
    assert arl.srcs[0].negate and arl.srcs[0].swizzle == (1, 1, 1, 1)
    assert arl.srcs[0].index == 1 and arl.srcs[0].file is RegFile.ATTRIB
    assert p.instructions[1].srcs[0].relative and p.instructions[1].srcs[0].index == 0
    abs_ = p.instructions[3]
    assert abs_.dst.mask == "yw" and abs_.srcs[0].swizzle == (3, 2, 1, 0)
    assert not abs_.srcs[0].negate  # '+' does not negate


def test_state_program_and_relative_offsets() -> None:
    p = vpasm.parse("!!VSP1.0 ARL A0.x, v[0].x; MOV R0, c[A0.x-64]; ADD c[3].xz, R0, "
                    "c[A0.x+63]; END")
    assert p.is_state_program
    assert p.instructions[1].srcs[0].index == -64 and p.instructions[2].srcs[1].index == 63
    assert p.instructions[2].dst.file is RegFile.PARAM and p.instructions[2].dst.mask == "xz"


def test_no_whitespace_and_comments_everywhere() -> None:
    p = vpasm.parse("!!VP1.0DP4 o[HPOS].x,v[OPOS],c[0];MOV o[COL0],- v[COL0];END")
    assert len(p.instructions) == 2 and p.instructions[1].srcs[0].negate
    q = vpasm.parse("!!VP1.0#c\nMOV#c\no[HPOS]#c\n,#c\nv#c\n[#c\n0#c\n]#c\n;#c\nEND#c")
    assert q.instructions[0].srcs[0].index == 0


def test_bytes_input_and_crlf() -> None:
    p = vpasm.parse(b"!!VP1.0\r\nMOV o[HPOS], v[0];\r\nEND\r\n")
    assert len(p.instructions) == 1


def test_spans_point_at_tokens() -> None:
    src = "!!VP1.0\n  MAD o[HPOS], -c[A0.x+2].y, v[0], R1;\nEND"
    ins = vpasm.parse(src).instructions[0]
    assert (ins.span.line, ins.span.column) == (2, 3)
    s0 = ins.srcs[0]
    assert src.encode()[s0.span.offset:s0.span.end] == b"-c[A0.x+2]"


# ------------------------------------------------------------------------- printer

@pytest.mark.parametrize("path", PROGRAMS + VALID, ids=lambda p: p.stem)
def test_round_trip_files(path: Path) -> None:
    p = vpasm.parse(read(path))
    text = vpasm.format(p)
    assert vpasm.parse(text) == p
    assert vpasm.format(vpasm.parse(text)) == text  # canonical form is a fixed point


def test_programs_are_canonical() -> None:
    """programs/ is kept in canonical form except for column alignment of comments."""
    p = vpasm.parse(read(HERE.parent / "programs" / "lecture_lighting.vp"))
    text = vpasm.format(p)
    assert "DP4 o[HPOS].x, c[0], v[OPOS];  # Transform position." in text
    assert text.startswith("!!VP1.0  # The lecture's per-vertex lighting program")


def test_canonical_spelling() -> None:
    p = vpasm.parse("!!VP1.0 MOV o[HPOS], -v[0].xyzw; MOV R0.xyzw, c[A0.x+0].yyyy; "
                    "RCP R1, v[2].z; DP3 R2, c[ A0.x - 3 ], v[8].wzyx; END")
    assert vpasm.format(p, comments=False).splitlines()[1:5] == [
        "MOV o[HPOS], -v[OPOS];", "MOV R0, c[A0.x].y;", "RCP R1, v[NRML].z;",
        "DP3 R2, c[A0.x-3], v[TEX0].wzyx;"]


@given(programs())
def test_round_trip_generated(program: vpasm.Program) -> None:
    assert validate(program) == [], "the generator must make valid programs"
    text = vpasm.format(program)
    assert vpasm.parse(text) == program


# ------------------------------------------------------------------------- robustness

_ALPHABET = "!VPS10.ENDMOVADRCPLITv[]c()o,;+-xyzw# \n\tA0HPOS123456789"


@given(st.binary(max_size=200))
def test_random_bytes_only_raise_program_error(data: bytes) -> None:
    try:
        vpasm.parse(data)
    except vpasm.ProgramError as exc:
        assert exc.diagnostics
    vpasm.check(data)


@given(st.text(alphabet=_ALPHABET, max_size=120))
def test_random_text_only_raises_program_error(text: str) -> None:
    try:
        vpasm.parse("!!VP1.0 " + text)
    except vpasm.ProgramError as exc:
        assert exc.diagnostics


@given(st.randoms(use_true_random=False), st.integers(1, 6))
def test_mutated_programs_only_raise_program_error(rnd: random.Random, edits: int) -> None:
    source = list(read(rnd.choice(PROGRAMS)))
    for _ in range(edits):
        i = rnd.randrange(len(source))
        op = rnd.randrange(3)
        if op == 0:
            del source[i]
        elif op == 1:
            source.insert(i, rnd.choice(_ALPHABET))
        else:
            source[i] = rnd.choice(_ALPHABET)
    text = "".join(source)
    try:
        program = vpasm.parse(text)
    except vpasm.ProgramError as exc:
        assert exc.diagnostics and all(d.offset >= 0 for d in exc.diagnostics)
    else:
        assert vpasm.parse(vpasm.format(program)) == program
