"""The dialect front ends (vpasm.asm.dialects): vs.1.0, vs.1.1, xvs.1.1, xvss.1.1 and the
nv2a-vsh text read into the one IR. Each shipped program in programs/dialects is checked, run,
traced and encoded from the command line; the Direct3D lecture program computes the same bits
as the VP1.x one; the macros expand as Microsoft's vs_1_1 reference describes them (the matrix
macros instruction by instruction, frc/exp/log by what they compute and to the precision asked);
each Direct3D and nv2a-vsh rule has its code at its place; the C preprocessor runs."""

from __future__ import annotations

import json
import os
import pty
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from nv2a_vsh.assemble import assemble

import vpasm
from vpasm.asm import nv2a
from vpasm.asm.errors import ProgramError
from vpasm.asm.isa import Version
from vpasm.cli.main import main

ROOT = Path(__file__).resolve().parent.parent
DIALECT_DIR = ROOT / "programs" / "dialects"
D3D_PROGRAMS = sorted(p for p in DIALECT_DIR.iterdir() if p.is_file())
VSH_PROGRAMS = sorted((DIALECT_DIR / "nv2a").glob("*.vsh"))
KINDS = {"lecture_lighting.vsh": ("vs.1.1", Version.VP10),
         "transform_fog.vsh": ("vs.1.0", Version.VP10),
         "xbox_skin.xvs": ("xvs.1.1", Version.VP11),
         "normalize_light.xvss": ("xvss.1.1", Version.VSP10)}


def errors(source: str, dialect: str | None = None) -> list[tuple[str, int, int]]:
    return [(d.code, d.line, d.column) for d in vpasm.check(source, "<t>", dialect)
            if d.severity == "error"]


def codes(source: str, dialect: str | None = None) -> set[str]:
    return {d.code for d in vpasm.check(source, "<t>", dialect)}


# ---------------------------------------------------------------------------- the programs

def test_every_shipped_program_is_named_by_its_header() -> None:
    assert {p.name for p in D3D_PROGRAMS} == set(KINDS)
    for path in D3D_PROGRAMS:
        program = vpasm.parse(path.read_text(), path.name)
        assert (program.dialect, program.version) == KINDS[path.name]
    for path in VSH_PROGRAMS:
        program = vpasm.parse(path.read_text(), path.name)
        assert (program.dialect, program.version) == ("nv2a-vsh", Version.VP11)
    assert len(VSH_PROGRAMS) >= 3


@pytest.mark.parametrize("path", [*D3D_PROGRAMS, *VSH_PROGRAMS], ids=lambda p: p.name)
def test_commands_take_each_dialect(path: Path, capsys: pytest.CaptureFixture[str],
                                    tmp_path: Path) -> None:
    assert main(["check", str(path)]) == 0
    capsys.readouterr()
    assert main(["info", "--json", str(path)]) == 0
    info = json.loads(capsys.readouterr().out)
    program = vpasm.parse(path.read_text(), path.name)
    assert info["dialect"] == program.dialect
    if program.is_state_program:  # the API runs these (the CLI's run takes vertex programs)
        table = vpasm.run_state_program(program, {32: (3, 0, 4, 0)})
        assert np.allclose(table[32], (0.6, 0, 0.8, 0), atol=1e-6)
        return
    out = tmp_path / "out.npz"
    assert main(["run", str(path), "--vertices", "4", "--out", str(out)]) == 0
    assert np.load(out)["HPOS"].shape == (4, 4)
    assert main(["trace", str(path), "--attr", "v0=1,2,3,1"]) == 0
    trace = capsys.readouterr().out
    assert "DP4" in trace or "MOV" in trace
    if "TEX4" not in str(info["outputs_written"]):
        inl = tmp_path / "p.inl"
        assert main(["encode", str(path), "-o", str(inl)]) == 0
        assert inl.read_text().count("0x") % 4 == 0


def test_d3d_lecture_program_computes_the_vp_programs_bits() -> None:
    """The vs.1.1 translation of the lecture program against the !!VP1.0 original: bit for
    bit under spec and fast over random inputs (the m4x4 reads its operands the other way
    round, which a product does not notice)."""
    d3d = vpasm.parse((DIALECT_DIR / "lecture_lighting.vsh").read_text())
    vp = vpasm.parse((ROOT / "programs" / "lecture_lighting.vp").read_text())
    rng = np.random.default_rng(5)
    attrs = {0: rng.normal(size=(257, 4)), 2: rng.normal(size=(257, 4))}
    consts = rng.normal(size=(96, 4))
    consts[38, 0] = 7.0
    for numerics in ("spec", "fast"):
        a = vpasm.run(d3d, attrs, consts, ["HPOS", "COL0"], numerics)
        b = vpasm.run(vp, attrs, consts, ["HPOS", "COL0"], numerics)
        for k in a:
            assert np.array_equal(a[k].view(np.uint32), b[k].view(np.uint32)), k


def test_def_sets_constants_over_the_applications() -> None:
    src = "vs.1.1\ndef c7, 1.5, -2, 3e2, .25\nmov oPos, c7\n"
    program = vpasm.parse(src)
    assert program.defines == ((7, (1.5, -2.0, 300.0, 0.25)),)
    got = vpasm.run(program, {0: [0, 0, 0, 1]}, {7: (9, 9, 9, 9)}, ["HPOS"])
    assert got["HPOS"].tolist() == [[1.5, -2.0, 300.0, 0.25]]


# ------------------------------------------------------------------------------- macros

#: Microsoft's vs_1_1 reference expands m4x4 r0.xyzw, r1, c0 as four dp4s of r1 with c0..c3
#: into r0.x..r0.w; the other matrix macros are the same with 3 rows (m4x3), dp3s (m3x4),
#: 3 dp3s (m3x3) and 2 dp3s (m3x2). Written here as VP1.x text, independently of the
#: expansion code.
MATRIX_EXPANSIONS = {
    "m4x4 r0, r1, c0": "DP4 R0.x, R1, c[0]; DP4 R0.y, R1, c[1]; DP4 R0.z, R1, c[2];"
                       " DP4 R0.w, R1, c[3];",
    "m4x3 r0.xyz, r1, c4": "DP4 R0.x, R1, c[4]; DP4 R0.y, R1, c[5]; DP4 R0.z, R1, c[6];",
    "m3x4 r0, -r1.zyxw, c8": "DP3 R0.x, -R1.zyxw, c[8]; DP3 R0.y, -R1.zyxw, c[9];"
                             " DP3 R0.z, -R1.zyxw, c[10]; DP3 R0.w, -R1.zyxw, c[11];",
    "m3x3 r0.xyz, v2, c[a0.x + 3]": "DP3 R0.x, v[2], c[A0.x+3]; DP3 R0.y, v[2], c[A0.x+4];"
                                   " DP3 R0.z, v[2], c[A0.x+5];",
    "m3x2 r0.xy, r1, c93": "DP3 R0.x, R1, c[93]; DP3 R0.y, R1, c[94];",
}


@pytest.mark.parametrize("macro", list(MATRIX_EXPANSIONS))
def test_matrix_macros_expand_as_documented(macro: str) -> None:
    src = f"vs.1.1\nmov a0.x, v0.x\nmov r1, v1\n{macro}\nmov oPos, r0\n"
    want = vpasm.parse("!!VP1.0\nARL A0.x, v[0].x;\nMOV R1, v[1];\n"
                       f"{MATRIX_EXPANSIONS[macro]}\nMOV o[HPOS], R0;\nEND\n")
    assert vpasm.parse(src).instructions == want.instructions


def _macro_outputs(body: str, values: np.ndarray, numerics: str = "spec") -> np.ndarray:
    src = f"vs.1.1\nmov oPos, v0\n{body}\n"
    return vpasm.run(vpasm.parse(src), {0: [0, 0, 0, 1], 1: values}, None, ["TEX0"],
                     numerics)["TEX0"]


def test_frc_is_the_fraction_of_each_component() -> None:
    """frc dest = src - floor(src), for .y and .xy (vs_1_1 allows only those masks)."""
    x = np.float32(np.linspace(-40, 40, 4001) * 1.37)
    values = np.stack([x, -x * 0.5, x, x], 1).astype(np.float32)
    got = _macro_outputs("frc r0.xy, v1\nmov oT0, r0", values)
    want = values[:, :2] - np.floor(values[:, :2])
    assert np.max(np.abs(got[:, :2] - want)) <= 2.0 ** -18  # within an ulp of 40
    assert np.all((got[:, :2] >= 0) & (got[:, :2] < 1))
    y = _macro_outputs("mov r0, c0\nfrc r0.y, v1.yxzw\nmov oT0, r0", values)
    assert np.array_equal(y[:, 1], got[:, 0]) and np.all(y[:, 0] == 0)


def test_exp_and_log_are_full_precision() -> None:
    """The reference asks exp and log for 21 bits: exp's relative error and log's error over
    max(1, |log2 x|) stay under 2^-21 (spec numerics, float32, over a wide range)."""
    x = np.linspace(-30, 30, 30001)
    got = _macro_outputs("exp r0, v1.x\nmov oT0, r0", np.stack([x] * 4, 1))
    t = np.exp2(x.astype(np.float32).astype(np.float64))
    assert np.all(got == got[:, :1])  # every component holds 2^x
    assert np.max(np.abs(got[:, 0] - t) / t) < 2.0 ** -21
    y = np.exp2(np.linspace(-40, 40, 30001))
    got = _macro_outputs("log r0, v1.w\nmov oT0, r0", np.stack([y] * 4, 1))
    t = np.log2(y.astype(np.float32).astype(np.float64))
    assert np.max(np.abs(got[:, 2] - t) / np.maximum(1, np.abs(t))) < 2.0 ** -21


def test_exp_and_log_take_free_registers_and_share_their_constants() -> None:
    program = vpasm.parse("vs.1.1\nmov oPos, v0\nexp r0, v1.x\nexp r1.xy, v1.y\n"
                          "log oT0, v1.z\nmov oT1, r0\nmov oT2, r1\n")
    used = {d[0] for d in program.defines}
    assert used == {91, 92, 93, 94, 95}  # exp's two, log's three, from the top
    temps = {i.dst.index for i in program.instructions if i.dst.file.name == "TEMP"}
    assert 11 in temps and not temps - {0, 1, 11}


def test_info_expand_shows_each_statement_and_its_instructions(
        capsys: pytest.CaptureFixture[str]) -> None:
    path = DIALECT_DIR / "lecture_lighting.vsh"
    assert main(["info", "--json", "--expand", str(path)]) == 0
    expansion = json.loads(capsys.readouterr().out)["expansion"]
    k = expansion.index("line 10: m4x4 oPos, v0, c0")
    assert expansion[k + 1:k + 5] == [f"    DP4 o[HPOS].{c}, v[OPOS], c[{n}];"
                                      for n, c in enumerate("xyzw")]
    assert expansion[k + 5] == "line 11: m3x3 r0.xyz, v2, c4"


def test_info_expand_draws_in_80_columns() -> None:
    """The table under a pseudo-terminal 80 columns wide: no line wider, the rows there."""
    master, slave = pty.openpty()
    env = {**os.environ, "COLUMNS": "80", "LINES": "50", "PYTHONPATH": str(ROOT),
           "TERM": "xterm"}
    proc = subprocess.Popen([sys.executable, "-m", "vpasm.cli", "info", "--expand",
                             str(DIALECT_DIR / "xbox_skin.xvs")], stdin=slave, stdout=slave,
                            stderr=slave, env=env, cwd=ROOT)
    os.close(slave)
    chunks = []
    while True:
        try:
            data = os.read(master, 65536)
        except OSError:
            break
        if not data:
            break
        chunks.append(data)
    assert proc.wait(timeout=60) == 0
    os.close(master)
    import re

    text = re.sub(r"\x1b\[[0-9;?]*[A-Za-z]", "", b"".join(chunks).decode())
    lines = text.splitlines()
    assert max(len(line) for line in lines) <= 80
    assert "xvs.1.1" in text and "DPH R0.x, v[OPOS], c[A0.x+10];" in text


# ------------------------------------------------------------------------- D3D's rules

D3D_RULES = [
    ("vs.1.1\nmov oPos, v0\nfoo r0, r1\n", "d3d-unknown-instruction", 3, 1),
    ("vs.1.1\nmov oPos, v0, v1\n", "d3d-operand-count", 2, 1),
    ("vs.1.1\nmov oPos, v16\n", "d3d-register-range", 2, 11),
    ("vs.1.1\nmov r12, v0\nmov oPos, v0\n", "d3d-register-range", 2, 5),
    ("vs.1.1\nmov oPos, c96\n", "d3d-register-range", 2, 11),
    ("vs.1.1\nmov oPos, q3\n", "d3d-register", 2, 11),
    ("vs.1.1\nmov oPos, v0\nmov oB0, v1\n", "d3d-version-register", 3, 5),
    ("vs.1.0\nmov a0.x, v0.x\nmov oPos, c[a0.x + 1]\n", "d3d-version-register", 2, 5),
    ("vs.1.1\nmov oPos, v0\ndph r0, v0, c0\n", "d3d-version-instruction", 3, 1),
    ("vs.1.1\nmov oPos, v0\nmul r0, c0, c1\n", "two-param-registers", 3, 13),
    ("vs.1.1\nmad oPos, v0, v1, c0\n", "two-attribute-registers", 2, 15),
    ("vs.1.1\nm4x4 r0.xyz, v0, c0\nmov oPos, r0\n", "d3d-macro-mask", 2, 6),
    ("vs.1.1\nm4x3 r0, v0, c0\nmov oPos, r0\n", "d3d-macro-mask", 2, 6),
    ("vs.1.1\nm4x4 r0, v0, -c0\nmov oPos, r0\n", "d3d-macro-matrix-modifier", 2, 14),
    ("vs.1.1\nm3x3 r0.xyz, v0, c4.x\nmov oPos, r0\n", "d3d-macro-matrix-modifier", 2, 18),
    ("vs.1.1\nmov r1, v0\nm4x4 r1, r1, c0\nmov oPos, r1\n", "d3d-macro-overlap", 3, 6),
    ("vs.1.1\nm4x4 r0, v0, c94\nmov oPos, r0\n", "d3d-macro-matrix-range", 2, 14),
    ("vs.1.1\nfrc r0.x, v0\nmov oPos, r0\n", "d3d-frc-mask", 2, 5),
    ("vs.1.1\nmov oPos, v0\ndef c0, 1, 2, 3, 4\n", "d3d-def-order", 3, 1),
    ("vs.1.1\ndef c0, 1, 2, 3\nmov oPos, v0\n", "d3d-def", 2, 1),
    ("vs.1.1\ndef c0, 1, 2, 3, 4\ndef c0, 1, 2, 3, 4\nmov oPos, c0\n", "d3d-def-twice", 3, 5),
    ("vs.1.1\nmov oPos, v0\nrcp r0, v1.xy\n", "scalar-swizzle", 3, 12),
    ("vs.1.1\nmov oPos, v0\nmov r0.yx, v1\n", "bad-write-mask", 3, 8),
    ("vs.1.1\nmov oPos, v0\nadd a0.x, v0, v0\n", "address-write", 3, 5),
    ("vs.1.1\nmov oPos, v0\nmov r0, 1.0\n", "d3d-operand", 3, 9),
    ("vs.1.1\nmov r0, v0\n", "no-hpos-write", 3, 1),
    ("xvs.1.1\nmov oPos, c-38\n", "xvs-negative-constant", 2, 11),
    ("xvs.1.1\nmov oPos, v0\nmov oT5, v0\n", "xvs-texture-output", 3, 5),
    ("xvs.1.1\nmov oPos, r12\n", "xvs-r12", 2, 11),
    ("xvss.1.1\nmov r0, c0\ndph c1, r0, r0\n", "xvss-instruction", 3, 1),
    ("xvss.1.1\nmov oPos, c0\nmov c1, r0\n", "vsp-output-write", 2, 5),
    ("xvs.1.1\nmov oPos, c[a0.x + 70]\nmov a0.x, v0.x\n", "offset-out-of-range", 2, 11),
    ("vs.1.1\nmov oPos, v0 v1\n", "syntax", 2, 14),
    ("; only a comment\nmov oPos, v0\n", "missing-header", 2, 1),
]


@pytest.mark.parametrize(("source", "code", "line", "column"), D3D_RULES,
                         ids=[r[1] + f"-{n}" for n, r in enumerate(D3D_RULES)])
def test_d3d_rule(source: str, code: str, line: int, column: int) -> None:
    found = errors(source, "vs.1.1" if code == "missing-header" else None)
    assert (code, line, column) in found, found


def test_a_rule_breaks_only_with_its_cause() -> None:
    """The counterpart of each macro rule is accepted: the same statements made right."""
    for ok in ("vs.1.1\nm4x4 r0, v0, c92\nmov oPos, r0\n",
               "vs.1.1\nm4x3 r0.xyz, v0, c0\nmov oPos, r0\n",
               "vs.1.1\nfrc r0.y, v0\nmov oPos, r0\n",
               "xvs.1.1\nmov oPos, v0\nmov oB1, v0\nmov oT3, v0\ndph r0, v0, c0\n",
               "vs.1.1\ndef c0, 1, 2, 3, 4\ndef c1, 1, 2, 3, 4\nmov oPos, c0\n"):
        assert errors(ok) == [], ok


def test_diagnostics_render_file_line_column_and_caret(tmp_path: Path,
                                                       capsys: pytest.CaptureFixture[str]
                                                       ) -> None:
    bad = tmp_path / "bad.vsh"
    bad.write_text("; header comment\nvs.1.1\nmov oPos, v0\nmul r0, c0, c1  ; two\n")
    assert main(["check", str(bad)]) == 1
    out = capsys.readouterr().out
    assert out.splitlines()[:3] == [
        f"{bad}:4:13: error: an instruction may read only one program parameter register; "
        "this one reads c[0] and c[1] [two-param-registers]",
        "    mul r0, c0, c1  ; two",
        "                ^"]


def test_dcl_and_scalar_default_are_warnings(capsys: pytest.CaptureFixture[str],
                                             tmp_path: Path) -> None:
    path = tmp_path / "w.vsh"
    path.write_text("vs.1.1\ndcl_normal v2\nmov oPos, v0\nrsq r0, v2\nmov oD0, r0\n")
    diags = vpasm.check(path.read_text())
    assert [(d.code, d.severity, d.line) for d in diags] == [
        ("d3d-dcl", "warning", 2), ("d3d-scalar-no-swizzle", "warning", 4)]
    assert "v2 as the vertex's normal" in diags[0].message
    program = vpasm.parse(path.read_text())
    assert program.instructions[1].srcs[0].swizzle == (0, 0, 0, 0)  # .x, as the message says
    assert main(["check", str(path)]) == 0
    out = capsys.readouterr().out
    assert "warning:" in out and out.rstrip().endswith(": ok")


def test_pragma_screenspace_and_others() -> None:
    assert codes("xvs.1.1\n#pragma screenspace\nmov oPos, v0\n") == set()
    assert codes("xvs.1.1\n#pragma fast\nmov oPos, v0\n") == {"xvs-pragma"}
    assert codes("vs.1.1\n#pragma screenspace\nmov oPos, v0\n") == {"d3d-pragma"}


def test_comments_both_ways_and_case() -> None:
    a = vpasm.parse("// c\nVS.1.1 ; the header\n/* block\n comment */ MOV oPos, V0 // x\n"
                    "Mov oD0.RGB, -v1.bgra\n")
    b = vpasm.parse("vs_1_1\nmov oPos, v0\nmov oD0.xyz, -v1.zyxw\n")
    assert a == b


def test_partial_swizzles_repeat_the_last_letter() -> None:
    p = vpasm.parse("vs.1.1\nmov oPos, v0.xy\nmov oD0, v0.wzx\n")
    assert [i.srcs[0].swizzle for i in p.instructions] == [(0, 1, 1, 1), (3, 2, 0, 0)]


def test_sub_and_mov_to_a0_lower() -> None:
    vs = vpasm.parse("vs.1.1\nmov a0.x, r1.zxyw\nsub oPos, v0, -c[a0.x]\n")
    assert [i.opcode for i in vs.instructions] == ["ARL", "ADD"]
    assert vs.instructions[0].srcs[0].swizzle == (2, 2, 2, 2)
    assert vs.instructions[1].srcs[1].negate is False  # -(-c)
    xvs = vpasm.parse("xvs.1.1\nsub oPos, v0, c0\n")
    assert xvs.instructions[0].opcode == "SUB"


# ---------------------------------------------------------------------- the preprocessor

def test_preprocessor_defines_conditionals_and_includes(tmp_path: Path) -> None:
    (tmp_path / "regs.h").write_text("#define MVP c0\n#define LIGHT c8\n")
    src = ("vs.1.1\n#include \"regs.h\"\n#define FOG 0\n// comment\n"
           "m4x4 oPos, v0, MVP\n#if FOG\nmov oFog, v0.z\n#else\ndp3 oD0, v2, LIGHT\n#endif\n")
    path = tmp_path / "p.vsh"
    path.write_text(src)
    program = vpasm.parse(src, str(path))
    want = vpasm.parse("vs.1.1\nm4x4 oPos, v0, c0\ndp3 oD0, v2, c8\n")
    assert program.instructions == want.instructions
    assert [i.span.line for i in program.instructions] == [5, 5, 5, 5, 9]


def test_preprocessor_errors_name_their_line(tmp_path: Path) -> None:
    src = "vs.1.1\nmov oPos, v0\n#include \"missing.h\"\n"
    assert ("preprocessor", 3, 1) in errors(src)
    # A rule after a preprocessed line still points at the right line (the column is the
    # one in the substituted text, "mul r0, c0, c1": documented in preprocess.py).
    src = "vs.1.1\n#define A c0\n#define B c1\n\nmov oPos, v0\nmul r0, A, B\n"
    assert ("two-param-registers", 6, 13) in errors(src)


def test_dialect_option_insists_on_the_header() -> None:
    assert [c for c, *_ in errors("vs.1.1\nmov oPos, v0\n", "xvs.1.1")] == ["dialect-mismatch"]
    with pytest.raises(vpasm.InputError):
        vpasm.check("vs.1.1\nmov oPos, v0\n", dialect="vs.2.0")


# --------------------------------------------------------------------------- nv2a-vsh

VSH_RULES = [
    ("// nv2a-vsh\nmov oPos, c5\n", "nv2a-vsh-constant", 2, 11),
    ("// nv2a-vsh\nmov oPos, v7\n", "nv2a-vsh-input", 2, 11),
    ("// nv2a-vsh\nmov oPos, r12\n", "nv2a-vsh-r12", 2, 11),
    ("// nv2a-vsh\nmov r0, v0\nmov oPos, #nope\n", "nv2a-vsh-uniform", 3, 11),
    ("// nv2a-vsh\n#m vector 96\nmov oPos, #m[1]\n", "nv2a-vsh-uniform", 3, 11),
    ("// nv2a-vsh\nmov oPos, v0\nmov r0, v0 + rcp r2.x, v0.x\n", "nv2a-vsh-pair", 3, 1),
    ("// nv2a-vsh\nmov oPos, v0\nmul r0, v0, c96 + rcp r1.x, v1.x\n", "nv2a-vsh-pair", 3, 1),
    ("// nv2a-vsh\nmov oPos, v0\nmov r0, r1 + rcp r1.x, r0.x\n", "nv2a-vsh-pair", 3, 1),
    ("// nv2a-vsh\nmov oPos, v0\nfoo r0, v0\n", "nv2a-vsh-instruction", 3, 1),
    ("// nv2a-vsh\nmov oPos, v0\nmul r0, v0\n", "nv2a-vsh-operands", 3, 1),
    ("// nv2a-vsh\n#m matrix4 96\n%matmul4x4 oPos.xy iPos #m\n", "nv2a-vsh-macro", 3, 12),
    ("// nv2a-vsh\nmov oPos, v0\n%cross r0 r1 r2\n", "nv2a-vsh-macro", 3, 1),
    ("// nv2a-vsh\nmov oPos, v0\nmul r0, c96, c97\n", "two-param-registers", 3, 14),
    ("// nv2a-vsh\nmov oPos, v0\nmov r0, c[A0+20]\n", "offset-out-of-range", 3, 9),
]


@pytest.mark.parametrize(("source", "code", "line", "column"), VSH_RULES,
                         ids=[r[1] + f"-{n}" for n, r in enumerate(VSH_RULES)])
def test_nv2a_vsh_rule(source: str, code: str, line: int, column: int) -> None:
    found = errors(source)
    assert (code, line, column) in found, found


def test_nv2a_vsh_without_its_marker_needs_the_option() -> None:
    text = "mov oPos, v0\n"
    with pytest.raises(ProgramError) as info:
        vpasm.parse(text)
    assert info.value.diagnostics[0].code == "missing-header"
    assert vpasm.parse(text, dialect="nv2a-vsh").dialect == "nv2a-vsh"


@pytest.mark.parametrize("path", VSH_PROGRAMS, ids=lambda p: p.name)
def test_nv2a_vsh_programs_encode_to_the_peers_words(path: Path) -> None:
    """`vpasm encode` (nxdk map, the default) against nv2a-vsh's assembler on the same file:
    the same words, pairs, macros and relative addressing included."""
    text = path.read_text()
    peer, problems = assemble(text)
    assert not problems
    mc = nv2a.encode(vpasm.parse(text, path.name))
    assert [tuple(w) for w in mc.words] == [tuple(w) for w in peer]
    program = vpasm.parse(text)
    assert len(mc.words) == len(program.instructions) - len(program.pairs)


def test_nv2a_vsh_pairs_run_as_the_slot_does() -> None:
    """A pair read as two instructions computes what the hardware's slot does: both operands
    read before either result is written; checked against the pair written the other way
    round and unpaired."""
    a = vpasm.parse("// nv2a-vsh\nmov oPos, v0\nmul r0, v0, c96 + rcp r1.x, v0.w\n"
                    "add oD0, r0, r1.x\n")
    b = vpasm.parse("// nv2a-vsh\nmov oPos, v0\nrcp r1.x, v0.w + mul r0, v0, c96\n"
                    "add oD0, r0, r1.x\n")
    c = vpasm.parse("// nv2a-vsh\nmov oPos, v0\nmul r0, v0, c96\nrcp r1.x, v0.w\n"
                    "add oD0, r0, r1.x\n")
    assert a.pairs == (1,) and c.pairs == ()
    attrs = {0: np.random.default_rng(1).normal(size=(64, 4))}
    consts = {0: (1.5, -2, 3, 0.25)}
    outs = [vpasm.run(p, attrs, consts, ["COL0"])["COL0"] for p in (a, b, c)]
    assert np.array_equal(outs[0], outs[2]) and np.array_equal(outs[1], outs[2])
    assert [tuple(w) for w in nv2a.encode(a).words] == [tuple(w) for w in assemble(
        a.source)[0]]


# ------------------------------------------------------------------------------ README

def test_readme_shows_each_dialect_traced(capsys: pytest.CaptureFixture[str]) -> None:
    """The README's three programs are the shipped files, and each trace is what the command
    written above it prints."""
    import re
    import shlex

    readme = (ROOT / "README.md").read_text()
    section = readme[readme.index("## Other dialects"):readme.index("## `vpasm serve`")]
    for name in ("d3d.vsh", "xbox.xvs", "nv2a.vsh"):
        assert f"```\n{(DIALECT_DIR / 'readme' / name).read_text()}```" in section
    runs = re.findall(r"```sh\n(\$V trace .*?)\n```\n\n```\n(.*?)\n```", section, re.S)
    assert len(runs) == 3
    for command, shown in runs:
        argv = shlex.split(command.replace("\\\n", " "))[1:]
        assert main(argv) == 0
        printed = "\n".join(line.rstrip() for line in capsys.readouterr().out.splitlines())
        assert printed.strip("\n") == shown.strip("\n")


def test_a_text_past_any_program_is_refused_unread() -> None:
    """No valid program has more than 512 statements (128 instructions, 96 defs, 16 dcls):
    a longer text gets one diagnostic at the first statement past that, without being
    parsed; comment and blank lines do not count."""
    body = "; a comment\n\n" * 1000 + "mov oPos, v0\n" * 600
    (d,) = vpasm.check("vs.1.1\n" + body)
    assert (d.code, d.line) == ("too-many-instructions", 1 + 2000 + 512)
    assert "601 statements" in d.message
    (d,) = vpasm.check("// nv2a-vsh\n" + "mov oPos, v0\n" * 513)
    assert (d.code, d.line) == ("too-many-instructions", 514)  # the marker is a comment
    # 129 instructions: the validator's count, at the 129th.
    (d,) = vpasm.check("vs.1.1\n" + "mov oPos, v0\n" * 129)
    assert (d.code, d.line) == ("too-many-instructions", 130)


def test_the_page_takes_each_dialect() -> None:
    """The teaching page's check and fmt (vpasm.serve.core) on Direct3D and nv2a-vsh text:
    valid, its instructions listed, fmt keeping the dialect; vpasm.format likewise."""
    from vpasm.serve import core

    for path in (DIALECT_DIR / "xbox_skin.xvs", VSH_PROGRAMS[0]):
        source = path.read_text()
        got = core.check({"source": source})
        assert got["ok"] and got["instructions"]
        text = core.fmt({"source": source})["text"]
        assert vpasm.parse(text) == vpasm.parse(source)
        assert vpasm.parse(text).dialect == vpasm.parse(source).dialect
        assert vpasm.format(source, to="vp").startswith("!!VP1.1")
    warned = core.check({"source": "vs.1.1\ndcl_position v0\nmov oPos, v0\n"})
    assert warned["ok"] and warned["diagnostics"][0]["severity"] == "warning"
