"""Tests of the ``gl`` backend (the translation, vpasm/sim/backends/glsl.py, and its GL runtime,
gl.py): the opcode table, the GLSL it writes, and running it on Mesa llvmpipe through transform
feedback, special values included.

GL tests carry ``@pytest.mark.gl``: without an OpenGL context they skip with the reason, except
under CI=true, where a missing context is a failure. The expected values come from the spec's
RTL (§2.14.1.10) and from small float64 NumPy implementations written here, independent of the
project's other executors.
"""

from __future__ import annotations

import dataclasses
import re
from pathlib import Path

import numpy as np
import pytest

import vpasm
from vpasm.asm.analysis import usage as usage_of
from vpasm.asm.errors import InputError, VPError
from vpasm.asm.isa import OPCODES, OUTPUT_INDEX, OpClass
from vpasm.sim.backends import RunInputs, gl, glsl

PROGRAMS = Path(__file__).resolve().parent.parent / "programs"
HPOS, COL0, FOGC = OUTPUT_INDEX["HPOS"], OUTPUT_INDEX["COL0"], OUTPUT_INDEX["FOGC"]
BFC1, TEX0, TEX1, TEX2, TEX3 = (OUTPUT_INDEX[n] for n in ("BFC1", "TEX0", "TEX1", "TEX2",
                                                          "TEX3"))
OPOS, WGHT, NRML, VTEX0, VTEX1, VTEX2 = 0, 1, 2, 8, 9, 10
INF, NAN = np.inf, np.nan
F32 = np.float32


# Tests marked `gl` get tests/conftest.py's fixture: skipped without a GL context, except
# under CI=true, where that is a failure.


def _renderer_is_llvmpipe() -> bool:
    ok, why = gl.gl_available()
    return ok and "llvmpipe" in why


# --------------------------------------------------------------------------------------------
# helpers
# --------------------------------------------------------------------------------------------

def program(body: str, version: str = "!!VP1.1") -> vpasm.Program:
    """A vertex program around ``body`` that also passes v[OPOS] to o[HPOS]."""
    return vpasm.parse(f"{version}\n{body}\nMOV o[HPOS], v[OPOS];\nEND\n", "test.vp")


def run(prog: vpasm.Program | str, attributes: dict[int, object], *,
        constants: dict[int, object] | np.ndarray | None = None,
        outputs: tuple[int, ...] = (TEX0,), numerics: str = "fast",
        **options: object) -> dict[int, np.ndarray]:
    if isinstance(prog, str):
        prog = program(prog)
    attrs = {k: np.asarray(v, dtype=F32).reshape(-1, 4) for k, v in attributes.items()}
    attrs.setdefault(OPOS, np.array([[0, 0, 0, 1]], dtype=F32))
    n = max(a.shape[0] for a in attrs.values())
    if isinstance(constants, np.ndarray):
        c = constants.astype(F32)
    else:
        c = np.zeros((96, 4), dtype=F32)
        for k, v in (constants or {}).items():
            c[k] = v
    return gl.execute(RunInputs(prog, n, attrs, c, outputs, numerics, dict(options)))


def one(body: str, rows: object, **options: object) -> np.ndarray:
    """Run ``body`` (reading v[TEX0] through R8) over ``rows`` and return o[TEX0]."""
    options.setdefault("zero_times_anything", True)
    options.setdefault("ordered_compare", True)
    return run(f"MOV R8, v[TEX0];\n{body}", {VTEX0: rows}, **options)[TEX0]  # type: ignore[arg-type]


def column(values: list[float]) -> np.ndarray:
    return np.array([[v, 0.0, 0.0, 0.0] for v in values], dtype=F32)


def bits(a: np.ndarray | float) -> np.ndarray:
    return np.asarray(a, dtype=F32).view(np.uint32)


def load(name: str) -> vpasm.Program:
    return vpasm.parse((PROGRAMS / name).read_text(), name)


# --------------------------------------------------------------------------------------------
# the opcode table and the translation (no GL needed)
# --------------------------------------------------------------------------------------------

def test_emitter_table_covers_every_opcode() -> None:
    assert set(glsl.EMITTERS) == set(OPCODES)


def test_translation_refuses_an_uncovered_opcode(monkeypatch: pytest.MonkeyPatch) -> None:
    table = dict(glsl.EMITTERS)
    del table["ABS"]
    monkeypatch.setattr(glsl, "EMITTERS", table)
    with pytest.raises(VPError, match="ABS"):
        glsl.translate(program("MOV o[TEX0], v[TEX0];"))


def _one_instruction(op: str) -> str:
    cls = OPCODES[op].cls
    if cls is OpClass.ARL:
        return "ARL A0.x, v[TEX0].x;\nMOV o[TEX0], c[A0.x+1];"
    if cls is OpClass.SCALAR:
        return f"{op} o[TEX0], v[TEX0].y;"
    if cls is OpClass.VECTOR:
        return f"{op} o[TEX0], -v[TEX0].wzyx;"
    if cls is OpClass.BIN:
        return f"{op} o[TEX0].xzw, v[TEX0], c[3].yxzw;"
    return f"{op} o[TEX0].y, v[TEX0], c[3], -c[3].x;"


@pytest.mark.parametrize("op", sorted(OPCODES))
def test_every_opcode_translates(op: str) -> None:
    src = glsl.translate(program(_one_instruction(op))).source
    assert "// vp:2" in src


@pytest.mark.gl
@pytest.mark.parametrize("op", sorted(OPCODES))
def test_every_opcode_compiles_and_runs(op: str) -> None:
    rows = np.random.default_rng(1).uniform(0.5, 2.0, (8, 4))
    out = run(_one_instruction(op), {VTEX0: rows},
              constants=np.random.default_rng(2).uniform(0.5, 2.0, (96, 4)))[TEX0]
    assert out.shape == (8, 4) and out.dtype == F32
    assert np.all(np.isfinite(out))


def test_markers_name_the_vp_line_of_every_instruction() -> None:
    prog = load("lecture_lighting.vp")
    g = glsl.translate(prog)
    lines = g.source.splitlines()
    assert lines[0] == "#version 330 core"
    marked = {i + 1: int(m.group(1)) for i, text in enumerate(lines)
              if (m := re.search(r"// vp:(\d+)$", text))}
    assert marked == g.line_map
    assert sorted(marked.values()) == [ins.span.line for ins in prog.instructions]
    # The line map points at the .vp instruction whose text was translated.
    vp_lines = prog.source.splitlines()
    for gl_line, vp_line in g.line_map.items():
        opcode = vp_lines[vp_line - 1].split()[0]
        assert lines[gl_line - 1].strip().endswith(f"// vp:{vp_line}")
        assert opcode in OPCODES


def test_declares_only_what_the_program_uses() -> None:
    g = glsl.translate(load("lecture_lighting.vp"))
    assert "uniform vec4 c[39];" in g.source  # c[38] is the highest parameter read
    assert g.attributes == (OPOS, NRML)
    assert "layout(location = 2) in vec4 v_2;" in g.source
    assert "v_8" not in g.source
    assert re.findall(r"vec4 (R\d+) = vec4\(vp_zero\);", g.source) == ["R0", "R1", "R2", "R3"]
    assert g.varyings == ("o_HPOS", "o_COL0")
    rel = glsl.translate(program("ARL A0.x, v[TEX0].x;\nMOV o[TEX0], c[A0.x+1];"))
    assert "uniform vec4 c[96];" in rel.source and "int A0 = 0;" in rel.source
    assert "uniform" not in glsl.translate(program("MOV o[TEX0], v[TEX0];")).source


def test_dead_instructions_are_left_out() -> None:
    prog = program("MOV R5, v[TEX0];\nRCP R6.x, R5.y;\nMOV o[TEX0], v[TEX0];\n"
                   "MOV o[TEX1], R6;")
    g = glsl.translate(prog, (TEX0, HPOS))
    assert "vp_rcp" not in g.source and "R6" not in g.source
    assert set(g.line_map.values()) == {4, 6}
    assert g.varyings == ("o_TEX0", "o_HPOS")


def test_zero_times_anything_switch_changes_the_multiply() -> None:
    prog = program("MUL o[TEX0], v[TEX0], c[1];")
    masked = "& keep"
    assert masked in glsl.translate(prog, zero_times_anything=True).source
    assert masked not in glsl.translate(prog, zero_times_anything=False).source


def test_state_programs_are_refused() -> None:
    with pytest.raises(VPError, match="state program"):
        glsl.translate(load("state_normalize.vp"))


def test_absolute_parameter_beyond_max_constants_is_refused() -> None:
    with pytest.raises(VPError, match="c\\[40\\]"):
        glsl.translate(program("MOV o[TEX0], c[40];"), max_constants=32)


ALL_PROGRAMS = sorted(p.name for p in PROGRAMS.glob("*.vp"))


@pytest.mark.parametrize("name", ALL_PROGRAMS)
def test_every_program_translates(name: str) -> None:
    prog = load(name)
    if prog.is_state_program:
        with pytest.raises(VPError):
            glsl.translate(prog)
        return
    g = glsl.translate(prog)
    assert g.varyings and g.line_map


# --------------------------------------------------------------------------------------------
# GL: every program runs; some against float64 NumPy versions of their formulas
# --------------------------------------------------------------------------------------------

def _random_inputs(prog: vpasm.Program, n: int, seed: int) -> tuple[dict[int, np.ndarray],
                                                                   np.ndarray]:
    rng = np.random.default_rng(seed)
    usage = usage_of(prog)
    attrs = {a: rng.uniform(-2, 2, (n, 4)).astype(F32) for a in usage.attributes}
    attrs.setdefault(OPOS, rng.uniform(-2, 2, (n, 4)).astype(F32))
    return attrs, rng.uniform(-2, 2, (96, 4)).astype(F32)


@pytest.mark.gl
@pytest.mark.parametrize("name", [n for n in ALL_PROGRAMS if n != "state_normalize.vp"])
def test_every_program_runs_on_random_inputs(name: str) -> None:
    prog = load(name)
    attrs, consts = _random_inputs(prog, 257, seed=len(name))
    written = tuple(sorted({i.dst.index for i in prog.instructions
                            if i.dst.file is vpasm.RegFile.OUTPUT}))
    options: dict[str, object] = {"batch": 100}
    if prog.position_invariant:
        options["modelview_projection"] = np.eye(4)
    out = run(prog, attrs, constants=consts, outputs=(*written, BFC1), **options)
    for o in written:
        assert out[o].shape == (257, 4) and out[o].dtype == F32
        assert not np.all(out[o] == 0)
    # An output the program never writes keeps its initial value (0, 0, 0, 1).
    np.testing.assert_array_equal(out[BFC1], np.tile([0, 0, 0, 1], (257, 1)))


def _unit(rng: np.random.Generator, n: int) -> np.ndarray:
    v = rng.normal(size=(n, 3))
    return v / np.linalg.norm(v, axis=1, keepdims=True)


@pytest.mark.gl
@pytest.mark.parametrize("name", ["lecture_lighting.vp", "spec_lighting.vp"])
def test_lecture_lighting_matches_the_lighting_equation(name: str) -> None:
    rng = np.random.default_rng(7)
    n = 2000
    pos = np.c_[rng.uniform(-3, 3, (n, 3)), np.ones(n)]
    nrm = np.c_[_unit(rng, n), np.zeros(n)]
    c = np.zeros((96, 4))
    c[0:4] = rng.uniform(-1, 1, (4, 4))  # modelview-projection rows
    c[4:7, :3] = rng.uniform(-1, 1, (3, 3))  # inverse transpose rows
    light, half = _unit(rng, 1)[0], _unit(rng, 1)[0]
    c[32, :3], c[33, :3] = light, half
    c[35, :2] = (0.7, 0.1)
    c[36] = (0.9, 0.8, 0.6, 0.5)
    c[38, 0] = 12.0
    # Round the inputs to float32 first so that both sides start from the same numbers.
    pos, nrm, c = (x.astype(F32).astype(np.float64) for x in (pos, nrm, c))
    out = run(load(name), {OPOS: pos, NRML: nrm}, constants=c, outputs=(HPOS, COL0),
              zero_times_anything=True)

    hpos = pos @ c[0:4].T
    n_eye = nrm[:, :3] @ c[4:7, :3].T
    diffuse = n_eye @ c[32, :3]
    specular = n_eye @ c[33, :3]
    spec = np.where(diffuse > 0, np.maximum(specular, 0) ** c[38, 0], 0.0)
    colour = c[36, :3] * spec[:, None] + (np.maximum(diffuse, 0) * c[35, 0] + c[35, 1])[:, None]

    np.testing.assert_allclose(out[HPOS], hpos, rtol=1e-5, atol=1e-5)
    np.testing.assert_allclose(out[COL0][:, :3], colour, rtol=1e-5, atol=1e-5)
    np.testing.assert_array_equal(out[COL0][:, 3], 1.0)
    assert (diffuse > 0).any() and (diffuse <= 0).any()  # both LIT branches were exercised


@pytest.mark.gl
def test_small_programs_match_numpy() -> None:
    rng = np.random.default_rng(11)
    n = 500
    a, b, w = (rng.uniform(-2, 2, (n, 4)).astype(F32).astype(np.float64) for _ in range(3))
    d = rng.uniform(-2, 2, (n, 4)).astype(F32).astype(np.float64)
    tol = {"rtol": 1e-5, "atol": 1e-5}

    out = run(load("cross_product.vp"), {VTEX0: a, VTEX1: b}, outputs=(TEX2,))[TEX2]
    np.testing.assert_allclose(out[:, :3], np.cross(a[:, :3], b[:, :3]), **tol)
    # w: a.w * b.w - a.w * b.w, exactly 0
    np.testing.assert_array_equal(out[:, 3], 0.0)

    out = run(load("determinant.vp"), {VTEX0: a, VTEX1: b, VTEX2: d}, outputs=(TEX3,))[TEX3]
    det = np.linalg.det(np.stack([a[:, :3], b[:, :3], d[:, :3]], axis=1))
    np.testing.assert_allclose(out, np.repeat(det[:, None], 4, axis=1), **tol)

    out = run(load("normalize.vp"), {VTEX0: a})[TEX0]
    length = np.linalg.norm(a[:, :3], axis=1)
    np.testing.assert_allclose(out[:, :3], a[:, :3] / length[:, None], **tol)
    np.testing.assert_allclose(out[:, 3], 1 / length, **tol)

    out = run(load("vector_weighting.vp"), {VTEX0: a, VTEX1: b, WGHT: w})[TEX0]
    np.testing.assert_allclose(out, w[:, :1] * a + (1 - w[:, :1]) * b, **tol)

    out = run(load("absolute_value.vp"), {VTEX0: a})[TEX0]
    np.testing.assert_array_equal(out, np.abs(a))

    m = rng.uniform(-1, 1, (96, 4)).astype(F32).astype(np.float64)
    res = run(load("transform_divide.vp"), {OPOS: a}, constants=m, outputs=(HPOS, TEX0))
    clip = a @ m[20:24].T
    np.testing.assert_allclose(res[HPOS], clip, **tol)
    keep = np.abs(clip[:, 3]) > 0.05
    np.testing.assert_allclose(res[TEX0][keep], (clip / clip[:, 3:])[keep], rtol=1e-4,
                               atol=1e-5)


@pytest.mark.gl
def test_exp_and_log_macros_reach_their_stated_accuracy() -> None:
    x = np.linspace(0, 1, 1001, endpoint=False).astype(F32)
    c = np.zeros((96, 4))
    c[10] = (9.61597636e-03, -1.32823968e-03, 1.47491097e-04, -1.08635004e-05)
    c[11] = (1.00000000e+00, -6.93147182e-01, 2.40226462e-01, -5.55036440e-02)
    out = run(load("exp_macro.vp"), {VTEX0: column(list(x))}, constants=c)[TEX0]
    np.testing.assert_allclose(out[:, 0], np.exp2(x.astype(np.float64)), rtol=2e-6)

    y = np.linspace(1, 2, 1001, endpoint=False).astype(F32)
    c[10] = (2.41873696e-01, -1.37531206e-01, 5.20646796e-02, -9.31049418e-03)
    c[11] = (1.44268966e+00, -7.21165776e-01, 4.78684813e-01, -3.47305417e-01)
    c[12, 0] = 1.0
    out = run(load("log_macro.vp"), {VTEX0: column(list(y))}, constants=c)[TEX0]
    np.testing.assert_allclose(out[:, 0], np.log2(y.astype(np.float64)), atol=2e-6)


def _rcc(x: np.ndarray) -> np.ndarray:
    with np.errstate(divide="ignore"):
        u = np.where(x == 1.0, 1.0, 1.0 / x)
    mag = np.clip(np.abs(u), 2.0**-64, 2.0**64)
    return np.where(np.signbit(u), -mag, mag)


@pytest.mark.gl
def test_vp11_program_matches_numpy() -> None:
    rng = np.random.default_rng(5)
    n = 300
    pos = np.c_[rng.uniform(-3, 3, (n, 3)), np.ones(n)].astype(F32).astype(np.float64)
    nrm = np.c_[_unit(rng, n), np.zeros(n)].astype(F32).astype(np.float64)
    c = rng.uniform(-1, 1, (96, 4)).astype(F32).astype(np.float64)
    mvp = rng.uniform(-1, 1, (4, 4))
    out = run(load("vp11_features.vp"), {OPOS: pos, NRML: nrm}, constants=c,
              outputs=(HPOS, COL0, FOGC, TEX0), modelview_projection=mvp)
    r0 = nrm[:, :3] @ c[4:7, :3].T
    r1 = r0 @ c[32, :3]
    dist = pos[:, :3] @ c[8, :3] + c[8, 3]
    tol = {"rtol": 1e-5, "atol": 1e-5}
    np.testing.assert_allclose(out[HPOS], pos @ mvp.T, **tol)
    np.testing.assert_allclose(out[COL0][:, :3], np.repeat(np.abs(r1)[:, None], 3, 1), **tol)
    # RCC of a dot product near 0 magnifies the dot's rounding: compare the reciprocal side.
    fog = out[FOGC][:, 0].astype(np.float64)
    np.testing.assert_allclose(1 / fog, 1 / _rcc(dist), rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(fog[np.abs(dist) > 0.1], _rcc(dist)[np.abs(dist) > 0.1], rtol=1e-5)
    np.testing.assert_array_equal(out[FOGC][:, 1:], np.tile([0, 0, 1], (n, 1)))
    np.testing.assert_allclose(out[TEX0], np.c_[r0, np.zeros(n)] - c[32], **tol)


@pytest.mark.gl
def test_position_invariant_hpos_needs_the_matrix() -> None:
    with pytest.raises(InputError, match="modelview_projection"):
        run(load("vp11_features.vp"), {OPOS: [[1, 2, 3, 1]], NRML: [[0, 0, 1, 0]]},
            outputs=(HPOS,))


# --------------------------------------------------------------------------------------------
# GL: the instruction set's special values (§2.14.1.10, §2.14.1.11, NV_vertex_program1_1)
# --------------------------------------------------------------------------------------------

@pytest.mark.gl
def test_rcp_special_values() -> None:
    out = one("RCP o[TEX0], R8.x;", column([1.0, 0.0, -0.0, INF, -INF, 2.0, -4.0]))
    assert np.all(bits(out[0]) == bits(1.0))  # exactly 1.0, every component
    assert np.all(out[1] == INF) and np.all(out[2] == -INF)
    assert np.all(out[3] == 0) and not np.signbit(out[3]).any()
    assert np.all(out[4] == 0) and np.signbit(out[4]).all()
    np.testing.assert_array_equal(out[5:, 0], [0.5, -0.25])


@pytest.mark.gl
def test_rcp_and_rsq_precision() -> None:
    # §2.14.1.10.6/7: within 2^-22 (relative) of the IEEE result on [1, 2] and [1, 4].
    x = np.random.default_rng(3).uniform(1, 4, 5000).astype(F32)
    exact = x.astype(np.float64)
    rcp = one("RCP o[TEX0], R8.x;", column(list(x)))[:, 0]
    rsq = one("RSQ o[TEX0], R8.x;", column(list(x)))[:, 0]
    np.testing.assert_allclose(rcp, 1 / exact, rtol=2.0**-22)
    np.testing.assert_allclose(rsq, 1 / np.sqrt(exact), rtol=2.0**-22)


@pytest.mark.gl
def test_rsq_special_values() -> None:
    out = one("RSQ o[TEX0], R8.x;", column([0.0, -0.0, INF, -INF, 4.0, -4.0]))
    np.testing.assert_array_equal(out[:, 0], [INF, INF, 0.0, 0.0, 0.5, 0.5])
    assert not np.signbit(out[2:4]).any()


@pytest.mark.gl
def test_rcc_clamps() -> None:
    out = one("RCC o[TEX0], R8.x;",
              column([1.0, 0.0, -0.0, INF, -INF, 1e30, -1e30, 1e-30, -1e-30, 2.0]))
    expected = [0x3F800000, 0x5F800000, 0xDF800000, 0x1F800000, 0x9F800000, 0x1F800000,
                0x9F800000, 0x5F800000, 0xDF800000, 0x3F000000]
    np.testing.assert_array_equal(bits(out[:, 0]), np.array(expected, dtype=np.uint32))


@pytest.mark.gl
def test_exp_special_values() -> None:
    out = one("EXP o[TEX0], R8.x;", column([-INF, -200.0, INF, 200.0, 3.25, -1.5, 0.0]))
    np.testing.assert_array_equal(out[0], [0, 0, 0, 1])
    np.testing.assert_array_equal(out[1], [0, 0, 0, 1])  # underflow
    np.testing.assert_array_equal(out[2], [INF, 0, INF, 1])
    np.testing.assert_array_equal(out[3], [INF, 0, INF, 1])  # overflow
    np.testing.assert_array_equal(out[4, [0, 1, 3]], [8.0, 0.25, 1.0])
    np.testing.assert_allclose(out[4, 2], 2**3.25, rtol=2.0**-11)
    np.testing.assert_array_equal(out[5, [0, 1, 3]], [0.25, 0.5, 1.0])
    np.testing.assert_allclose(out[5, 2], 2**-1.5, rtol=2.0**-11)
    np.testing.assert_array_equal(out[6], [1, 0, 1, 1])
    # 2^floor(t) below the smallest normal float underflows (denormals flush, §2.14.1.11).
    edge = one("EXP o[TEX0], R8.x;", column([-126.0, -126.5, -130.0, 127.5, 128.0]))
    np.testing.assert_array_equal(edge[0, [0, 1, 3]], [2.0**-126, 0, 1])
    np.testing.assert_array_equal(edge[1:3], [[0, 0, 0, 1], [0, 0, 0, 1]])
    np.testing.assert_array_equal(edge[3, [0, 1, 3]], [2.0**127, 0.5, 1])
    np.testing.assert_array_equal(edge[4], [INF, 0, INF, 1])


@pytest.mark.gl
def test_exp_floor_matches_arl() -> None:
    # §2.14.1.11: EXP's floor and ARL's are the same operation.
    x = [-2.5, -1.0, -0.25, 0.0, 0.75, 3.999, 17.5]
    c = np.zeros((96, 4))
    c[:, 0] = np.arange(96)
    expo = one("EXP o[TEX0], R8.x;", column(x))
    addr = one("ARL A0.x, R8.x;\nMOV o[TEX0], c[A0.x+20];", column(x), constants=c)
    np.testing.assert_array_equal(np.log2(expo[:, 0]), addr[:, 0] - 20)


@pytest.mark.gl
def test_log_special_values() -> None:
    out = one("LOG o[TEX0], R8.x;", column([0.0, -0.0, INF, -INF, 8.0, -12.0, 0.75]))
    np.testing.assert_array_equal(out[0], [-INF, 1, -INF, 1])
    np.testing.assert_array_equal(out[1], [-INF, 1, -INF, 1])
    np.testing.assert_array_equal(out[2], [INF, 1, INF, 1])
    np.testing.assert_array_equal(out[3], [INF, 1, INF, 1])
    np.testing.assert_array_equal(out[4], [3, 1, 3, 1])
    np.testing.assert_array_equal(out[5, [0, 1, 3]], [3, 1.5, 1])
    np.testing.assert_allclose(out[5, 2], np.log2(12), atol=2.0**-11)
    np.testing.assert_array_equal(out[6, [0, 1, 3]], [-1, 1.5, 1])
    np.testing.assert_allclose(out[6, 2], np.log2(0.75), atol=2.0**-11)


@pytest.mark.gl
def test_lit_clamps_the_power_and_zero_to_the_zero_is_one() -> None:
    p = 128 - 1 / 256
    rows = [[1, 0.9, 0, 200], [1, 0.9, 0, -200], [1, 0, 0, 0], [0.5, 0.5, 7, 2],
            [-1, 0.5, 0, 2], [0.5, -1, 0, 2], [1, 0, 0, -2]]
    out = one("LIT o[TEX0], R8;", rows)
    np.testing.assert_allclose(out[0], [1, 1, 0.9**p, 1], rtol=1e-3)  # not 0.9^200
    np.testing.assert_allclose(out[1], [1, 1, 0.9**-p, 1], rtol=1e-3)  # not 0.9^-200
    np.testing.assert_array_equal(out[2], [1, 1, 1, 1])  # 0^0 = 1 (0 * log(0) = 0)
    np.testing.assert_allclose(out[3], [1, 0.5, 0.25, 1], rtol=1e-6)
    np.testing.assert_array_equal(out[4], [1, 0, 0, 1])  # x <= 0: no specular term
    np.testing.assert_array_equal(out[5], [1, 0.5, 0, 1])  # y clamped to 0: 0^2
    np.testing.assert_array_equal(out[6], [1, 1, INF, 1])  # 0^-2


@pytest.mark.gl
def test_zero_times_anything_when_emulated() -> None:
    rows = [[0.0, -0.0, INF, NAN]]
    mul = one("MUL o[TEX0], R8, R8.wzyx;", rows)
    np.testing.assert_array_equal(bits(mul), [[0, 0, 0, 0]])  # +0, even from -0 and NaN
    ieee = one("MUL o[TEX0], R8, R8.wzyx;", rows, zero_times_anything=False)
    assert np.isnan(ieee).all()

    vec = [[0.0, 1.0, 2.0, 3.0]]
    infs = {1: [INF, 1.0, 1.0, 1.0]}
    assert one("DP4 o[TEX0], R8, c[1];", vec, constants=infs)[0, 0] == 6.0
    assert one("DP3 o[TEX0], R8, c[1];", vec, constants=infs)[0, 0] == 3.0
    assert one("DPH o[TEX0], R8, c[1];", vec, constants=infs)[0, 0] == 4.0
    np.testing.assert_array_equal(one("MOV R9, c[2];\nMAD o[TEX0], R8, c[1], R9;", vec,
                                      constants=infs),
                                  [[0, 1, 2, 3]])
    dst = one("DST o[TEX0], R8.yxzw, c[1].yxzw;", vec, constants=infs)  # 0 * Inf in y
    np.testing.assert_array_equal(dst, [[1, 0, 2, 1]])
    assert np.isnan(one("DP4 o[TEX0], R8, c[1];", vec, constants=infs,
                        zero_times_anything=False)[0, 0])


@pytest.mark.gl
def test_fast_numerics_default_to_ieee_and_spec_to_emulation() -> None:
    prog = program("MOV R8, v[TEX0];\nMUL o[TEX0], R8, R8.wzyx;")
    rows = {VTEX0: [[0.0, 1.0, 1.0, INF]]}
    assert np.isnan(run(prog, rows, numerics="fast")[TEX0][0, 0])
    assert run(prog, rows, numerics="spec")[TEX0][0, 0] == 0.0
    exact = run(prog, rows, numerics="exact")[TEX0]
    assert exact.dtype == np.float64 and exact[0, 0] == 0.0


@pytest.mark.gl
def test_slt_sge_use_the_spec_order_on_request() -> None:
    rows = [[-0.0, 0.0, -NAN, -INF]]
    slt = one("SLT o[TEX0], R8, R8.yxwz;", rows)
    sge = one("SGE o[TEX0], R8, R8.yxwz;", rows)
    np.testing.assert_array_equal(slt, [[1, 0, 1, 0]])  # -0 < +0, -NaN < -Inf
    np.testing.assert_array_equal(sge, [[0, 1, 0, 1]])
    top = one("SLT o[TEX0], R8, R8.yxwz;", [[INF, NAN, 1.0, 2.0]])
    np.testing.assert_array_equal(top, [[1, 0, 1, 0]])  # +Inf < +NaN
    ieee = one("SLT o[TEX0], R8, R8.yxwz;", rows, ordered_compare=False)
    np.testing.assert_array_equal(ieee, [[0, 0, 0, 0]])


@pytest.mark.gl
@pytest.mark.parametrize("precise", [True, False])
def test_min_max_follow_the_rtl(precise: bool) -> None:
    # Without 'precise' Mesa turns a float select (t < u) ? t : u into fmin (measured), which
    # differs for signed zeros: the translation selects on the bits instead. A NaN operand
    # gives NaN either way round, as the simd executor's policies decide.
    rows = [[NAN, 1.0, -0.0, 0.0]]
    mn = one("MIN o[TEX0], R8, R8.yxwz;", rows, precise=precise)  # (t < u) ? t : u
    mx = one("MAX o[TEX0], R8, R8.yxwz;", rows, precise=precise)  # (t >= u) ? t : u
    np.testing.assert_array_equal(mn, [[NAN, NAN, 0.0, -0.0]])
    np.testing.assert_array_equal(np.signbit(mn[:, 2:]), [[False, True]])
    np.testing.assert_array_equal(mx, [[NAN, NAN, -0.0, 0.0]])
    np.testing.assert_array_equal(np.signbit(mx[:, 2:]), [[True, False]])


@pytest.mark.gl
def test_abs_and_sub() -> None:
    out = one("ABS o[TEX0], -R8;", [[0.0, 2.0, -3.0, -INF]])
    np.testing.assert_array_equal(out, [[0.0, 2.0, 3.0, INF]])
    assert np.signbit(out[0, 0])  # -(+0) is -0, and the RTL keeps (t >= 0) ? t : -t
    assert not np.signbit(one("ABS o[TEX0], -R8;", [[-0.0, 0, 0, 0]])[0, 0])
    np.testing.assert_array_equal(one("SUB o[TEX0], R8, -R8.wzyx;", [[1, 2, 3, 4]]),
                                  [[5, 5, 5, 5]])


@pytest.mark.gl
def test_relative_addressing_out_of_range_reads_zero() -> None:
    c = np.zeros((96, 4))
    c[:, 0], c[:, 1], c[:, 2], c[:, 3] = np.arange(96), 1.0, -1.0, 2.0
    sources = [1e30, -1e30, NAN, 95.5, INF, -INF, -2.0, 300.0]
    out = one("ARL A0.x, R8.x;\nMOV o[TEX0], c[A0.x+1];", column(sources), constants=c)
    np.testing.assert_array_equal(out, np.zeros((len(sources), 4)))
    inside = one("ARL A0.x, R8.x;\nMOV o[TEX0], c[A0.x+1];",
                 column([94.5, 0.0, -0.5, -1.0, 41.99]), constants=c)
    np.testing.assert_array_equal(inside[:, 0], [95, 1, 0, 0, 42])
    np.testing.assert_array_equal(inside[:, 1:], np.tile([1, -1, 2], (5, 1)))
    negative = one("ARL A0.x, R8.x;\nMOV o[TEX0], -c[A0.x-64].wzyx;", column([64.0, 63.0, 159.7]),
                   constants=c)
    np.testing.assert_array_equal(negative, [[-2, 1, -1, -0.0], [0, 0, 0, 0], [-2, 1, -1, -95]])


@pytest.mark.gl
def test_registers_start_as_the_spec_says() -> None:
    # R5 never written reads 0; A0 starts at 0; outputs start at (0, 0, 0, 1).
    c = np.zeros((96, 4))
    c[:, 0] = np.arange(96)
    out = run(program("MOV o[TEX0].xz, R5.wzyx;\nMOV o[TEX1], c[A0.x+3];"), {},
              constants=c, outputs=(TEX0, TEX1, TEX2))
    np.testing.assert_array_equal(out[TEX0], [[0, 0, 0, 1]])
    np.testing.assert_array_equal(out[TEX1], [[3, 0, 0, 0]])
    np.testing.assert_array_equal(out[TEX2], [[0, 0, 0, 1]])


@pytest.mark.gl
def test_write_masks_leave_other_components_untouched() -> None:
    out = run(program("MOV R0, v[TEX0];\nMOV R0.yw, -c[0].wzyx;\nRCP R0.z, c[0].y;\n"
                      "MOV o[TEX0], R0;\nDP4 o[TEX1].xw, R0, c[1];\nMOV o[TEX2].y, R0.x;"),
              {VTEX0: [[1, 2, 3, 4]]}, constants={0: [5, 8, 7, 6], 1: [1, 1, 1, 1]},
              outputs=(TEX0, TEX1, TEX2))
    np.testing.assert_array_equal(out[TEX0], [[1, -7, 0.125, -5]])
    np.testing.assert_array_equal(out[TEX1], [[-10.875, 0, 0, -10.875]])
    np.testing.assert_array_equal(out[TEX2], [[0, 1, 0, 1]])


@pytest.mark.gl
def test_swizzles_and_negation() -> None:
    out = one("MOV R0, -R8.wzyx;\nMUL o[TEX0], R0.yyxw, R8.zxwy;", [[1, 2, 3, 4]])
    # R0 = (-4, -3, -2, -1); R0.yyxw = (-3, -3, -4, -1); R8.zxwy = (3, 1, 4, 2)
    np.testing.assert_array_equal(out, [[-9, -3, -16, -2]])


@pytest.mark.gl
@pytest.mark.parametrize("precise", [True, False])
def test_dot_products_sum_left_to_right(precise: bool) -> None:
    # §2.14.1.10.9: ((x + y) + z) + w in float32, not Mesa's pairwise (x + y) + (z + w).
    rng = np.random.default_rng(0)
    a = rng.uniform(-2, 2, (4000, 4)).astype(F32)
    b = rng.uniform(-2, 2, (96, 4)).astype(F32)
    out = run("DP4 o[TEX0], v[TEX0], c[7];\nDPH o[TEX1], v[TEX0], c[7];\n"
              "DP3 o[TEX2], v[TEX0], c[7];", {VTEX0: a}, constants=b,
              outputs=(TEX0, TEX1, TEX2), precise=precise)
    p = a * b[7]
    np.testing.assert_array_equal(out[TEX0][:, 0], ((p[:, 0] + p[:, 1]) + p[:, 2]) + p[:, 3])
    np.testing.assert_array_equal(out[TEX1][:, 0], ((p[:, 0] + p[:, 1]) + p[:, 2]) + b[7, 3])
    np.testing.assert_array_equal(out[TEX2][:, 0], (p[:, 0] + p[:, 1]) + p[:, 2])


@pytest.mark.gl
@pytest.mark.parametrize("name", [n for n in ALL_PROGRAMS if n != "state_normalize.vp"])
def test_agrees_with_the_simd_executor_under_fast(name: str) -> None:
    # Under 'fast' both are IEEE float32 with round to nearest and the same operation order:
    # only the transcendental approximations (EXP/LOG z, LIT's power) may differ.
    from vpasm.sim.runtime import run as run_vp

    prog = load(name)
    attrs, consts = _random_inputs(prog, 3000, seed=3)
    opts = {"modelview_projection": np.eye(4)} if prog.position_invariant else {}
    simd = run_vp(prog, attrs, consts, numerics="fast", backend="simd")  # (GL's option only)
    ours = run_vp(prog, attrs, consts, numerics="fast", backend="gl", **opts)
    assert simd.keys() == ours.keys()
    approximate = any(i.opcode in ("EXP", "LOG", "LIT") for i in prog.instructions)
    for key in simd:
        if approximate:
            np.testing.assert_allclose(ours[key], simd[key], rtol=1e-3, atol=1e-5)
        else:
            np.testing.assert_array_equal(ours[key], simd[key])


# --------------------------------------------------------------------------------------------
# GL: execution machinery
# --------------------------------------------------------------------------------------------

@pytest.mark.gl
def test_batches_larger_than_the_batch_size() -> None:
    n = 1000
    rng = np.random.default_rng(9)
    a = rng.uniform(-1, 1, (n, 4)).astype(F32)
    prog = program("MOV R1, v[TEX0];\nMAD o[TEX0], R1, v[TEX1].x, c[0];")
    shared = [[2.0, 0.0, 0.0, 0.0]]  # a (1, 4) current value used by every vertex
    small = run(prog, {VTEX0: a, VTEX1: shared}, constants={0: [0.5] * 4}, batch=64)
    whole = run(prog, {VTEX0: a, VTEX1: shared}, constants={0: [0.5] * 4})
    np.testing.assert_array_equal(small[TEX0], whole[TEX0])
    np.testing.assert_array_equal(small[TEX0], a * F32(2) + F32(0.5))


@pytest.mark.gl
def test_a_million_vertices_in_default_batches() -> None:
    n = 1_000_003  # four default batches of 256K and a remainder
    rng = np.random.default_rng(4)
    a = rng.uniform(-4, 4, (n, 4)).astype(F32)
    b = rng.uniform(-4, 4, (n, 4)).astype(F32)
    w = rng.uniform(0, 1, (n, 4)).astype(F32)
    out = run(load("vector_weighting.vp"), {OPOS: a, VTEX0: a, VTEX1: b, WGHT: w},
              outputs=(TEX0, HPOS))
    np.testing.assert_array_equal(out[HPOS], a)
    expected = w[:, :1].astype(np.float64) * (a - b) + b  # w*(B-C) + C
    np.testing.assert_allclose(out[TEX0], expected, rtol=1e-5, atol=1e-5)


@pytest.mark.gl
def test_short_and_float64_attributes_are_filled_like_vertex_attrib() -> None:
    # §2.14.1.1: an attribute given with k < 4 components has y, z = 0 and w = 1.
    prog = program("MOV o[TEX0], v[TEX0];\nMOV o[TEX1], v[TEX1];\nMOV o[TEX2], v[TEX2];")
    inputs = RunInputs(prog, 3, {OPOS: np.array([[0.0, 0.0, 0.0, 1.0]]),
                                 VTEX0: np.array([[1.0], [2.0], [3.0]]),  # (n, 1) float64
                                 VTEX1: np.array([[5.0, 6.0]], dtype=F32),  # (1, 2) shared
                                 VTEX2: np.arange(9, dtype=np.float64).reshape(3, 3)},
                       np.zeros((96, 4)), (TEX0, TEX1, TEX2), "spec")
    out = gl.execute(inputs)
    np.testing.assert_array_equal(out[TEX0], [[1, 0, 0, 1], [2, 0, 0, 1], [3, 0, 0, 1]])
    np.testing.assert_array_equal(out[TEX1], np.tile([5, 6, 0, 1], (3, 1)))
    np.testing.assert_array_equal(out[TEX2], [[0, 1, 2, 1], [3, 4, 5, 1], [6, 7, 8, 1]])
    assert all(a.dtype == F32 for a in out.values())


@pytest.mark.gl
def test_spec_numerics_flush_denormal_attributes() -> None:
    prog = program("MOV o[TEX0], v[TEX0];")
    tiny = np.array([[1e-40, -1e-40, 1.0, 2.0]], dtype=F32)
    spec = run(prog, {VTEX0: tiny}, numerics="spec")[TEX0]
    np.testing.assert_array_equal(bits(spec), [[0, 0x80000000, 0x3F800000, 0x40000000]])


@pytest.mark.gl
def test_zero_vertices_and_no_outputs() -> None:
    prog = program("MOV o[TEX0], v[TEX0];")
    empty = gl.execute(RunInputs(prog, 0, {OPOS: np.zeros((0, 4), F32),
                                           VTEX0: np.zeros((0, 4), F32)},
                                 np.zeros((96, 4), F32), (TEX0,), "fast"))
    assert empty[TEX0].shape == (0, 4)
    assert run(prog, {VTEX0: [[1, 2, 3, 4]]}, outputs=()) == {}


@pytest.mark.gl
def test_missing_attribute_is_an_input_error() -> None:
    prog = program("MOV o[TEX0], v[TEX3];")
    with pytest.raises(InputError, match="v\\[11\\]"):
        gl.execute(RunInputs(prog, 1, {OPOS: np.zeros((1, 4), F32)}, np.zeros((96, 4), F32),
                             (TEX0,), "fast"))


@pytest.mark.gl
def test_framebuffer_trap_is_guarded(monkeypatch: pytest.MonkeyPatch) -> None:
    prog = program("MOV o[TEX0], v[TEX0];")
    ctx = gl._context()
    default = ctx.detect_framebuffer(0)  # the surfaceless default framebuffer: incomplete
    default.use()
    # execute binds its own framebuffer, so a stray binding does not turn results into zeros
    np.testing.assert_array_equal(run(prog, {VTEX0: [[1, 2, 3, 4]]})[TEX0], [[1, 2, 3, 4]])

    class Incomplete:
        def use(self) -> None:
            default.use()

    monkeypatch.setitem(gl._STATE, "fbo", Incomplete())
    with pytest.raises(VPError, match="GL_INVALID_FRAMEBUFFER_OPERATION"):
        run(prog, {VTEX0: [[1, 2, 3, 4]]})


@pytest.mark.gl
def test_compile_errors_name_the_vp_line() -> None:
    g = glsl.translate(load("normalize.vp"))
    lines = g.source.splitlines()
    gl_line = next(k for k, v in g.line_map.items() if v == 9)  # RSQ R0.w, R0.w;
    lines[gl_line - 1] = "    R0.w = undeclared_thing;  // vp:9"
    broken = dataclasses.replace(g, source="\n".join(lines) + "\n")
    with pytest.raises(VPError, match=r"normalize\.vp:9: error: .*undeclared_thing"):
        gl.compile_glsl(broken)


@pytest.mark.gl
def test_constants_shrunk_by_the_linker_still_upload() -> None:
    # Without 'precise', Mesa folds c[50] + -c[50] to 0 and shortens c[51] to c[4]: the
    # upload must fit what the linker kept.
    prog = program("ADD R0, c[50], -c[50];\nMOV o[TEX0], c[3];\nADD o[TEX1], R0, c[1];")
    g = glsl.translate(prog, (TEX0, TEX1, HPOS), zero_times_anything=False, precise=False)
    assert g.constants == 51 and gl.compile_glsl(g)["c"].array_length < 51
    out = run(prog, {}, constants={1: [5, 6, 7, 8], 3: [1, 2, 3, 4], 50: [9, INF, 9, 9]},
              outputs=(TEX0, TEX1, HPOS), precise=False)
    np.testing.assert_array_equal(out[TEX0], [[1, 2, 3, 4]])
    np.testing.assert_array_equal(out[TEX1], [[5, 6, 7, 8]])  # Inf - Inf folded away


@pytest.mark.gl
def test_precise_keeps_the_operations_as_written() -> None:
    # With 'precise' (the default where GL_ARB_gpu_shader5 exists) x + -x stays an addition,
    # so Inf + -Inf is NaN as IEEE says, and a*b + a*c is not refactored into a*(b+c).
    prog = program("ADD R0, c[50], -c[50];\nADD o[TEX0], R0, c[1];\n"
                   "MOV R3, c[0];\nMUL R1, R3, c[1];\nMUL R2, R3, c[2];\nADD o[TEX1], R1, R2;")
    if "precise " not in glsl.translate(prog).source:
        pytest.fail("translate() must declare registers precise by default")
    consts = {0: [1e30] * 4, 1: [1e10] * 4, 2: [-1e10] * 4, 50: [9, INF, 9, 9]}
    out = run(prog, {}, constants=consts, outputs=(TEX0, TEX1))
    np.testing.assert_array_equal(out[TEX0], [[1e10, NAN, 1e10, 1e10]])
    assert np.isnan(out[TEX1]).all()  # Inf + -Inf; factored it would be 1e30 * 0 = 0
    loose = run(prog, {}, constants=consts, outputs=(TEX0, TEX1), precise=False)
    if _renderer_is_llvmpipe():  # Mesa's inexact rewrites, measured
        np.testing.assert_array_equal(loose[TEX1], [[0, 0, 0, 0]])


# --------------------------------------------------------------------------------------------
# GL: what llvmpipe does where GLSL does not follow §2.14.1.11 (characterisation)
# --------------------------------------------------------------------------------------------

@pytest.fixture
def llvmpipe() -> None:
    """These tests measure Mesa llvmpipe itself; checked after the GL fixture, so that under
    CI a missing context still fails rather than skips."""
    if not _renderer_is_llvmpipe():
        pytest.skip(f"measures Mesa llvmpipe's float behaviour; renderer: {gl.gl_available()}")


llvmpipe_only = pytest.mark.usefixtures("llvmpipe")


@pytest.mark.gl
@llvmpipe_only
def test_llvmpipe_rounds_to_nearest_not_toward_zero() -> None:
    out = one("ADD o[TEX0], R8, c[0];", [[-2.33] * 4], constants={0: [-100.0] * 4})
    assert out[0, 0] == F32(-2.33) + F32(-100.0) == F32(-102.330002)  # RTZ: -102.329994


@pytest.mark.gl
@llvmpipe_only
def test_llvmpipe_does_not_contract_mad_into_fma() -> None:
    # a * a = 1 + 2^-11 + 2^-24 rounds (to even) to 1 + 2^-11; a fused multiply-add keeps the
    # 2^-24 and would return it instead of 0.
    # Measured with and without 'precise' (which forbids contraction), with and without the
    # 0 * x emulation: llvmpipe never fuses.
    a = 1 + 2.0**-12
    for zero in (True, False):
        for precise in (True, False):
            out = one("MAD o[TEX0], R8, R8, c[0];", [[a] * 4],
                      constants={0: [-(1 + 2.0**-11)] * 4}, zero_times_anything=zero,
                      precise=precise)
            np.testing.assert_array_equal(out, [[0, 0, 0, 0]])
            dp = one("DP3 o[TEX0], R8, R8.xwzy;", [[a, -1 - 2.0**-11, 0, 1]],
                     zero_times_anything=zero, precise=precise)
            assert dp[0, 0] == 0.0


@pytest.mark.gl
@llvmpipe_only
def test_llvmpipe_flushes_denormals_in_arithmetic_only() -> None:
    tiny = np.array([1e-40, -1e-40, 2.0**-127, 0.0], dtype=F32)
    moved = one("MOV o[TEX0], R8;", [tiny])
    np.testing.assert_array_equal(bits(moved), bits(tiny)[None])  # copies keep the bits
    times_one = one("MUL o[TEX0], R8, c[0];", [tiny], constants={0: [1.0] * 4},
                    zero_times_anything=False)
    np.testing.assert_array_equal(bits(times_one), [[0, 0x80000000, 0, 0]])  # flushed, signed
    made = one("MUL o[TEX0], R8, c[0];", [[2.0**-100] * 4], constants={0: [2.0**-30] * 4},
               zero_times_anything=False)
    np.testing.assert_array_equal(made, [[0, 0, 0, 0]])  # a denormal result flushed too


@pytest.mark.gl
@llvmpipe_only
def test_llvmpipe_nans_are_negative_and_outputs_canonicalised() -> None:
    # §2.14.1.11 asks for +NaN; an invalid operation on x86 yields the negative default NaN,
    # which execute() turns into +NaN on the way out unless told not to.
    raw = one("ADD o[TEX0], R8, -R8.yxwz;", [[INF, INF, 1.0, 2.0]], canonical_nans=False)
    assert bits(raw[0, 0]) == 0xFFC00000
    out = one("ADD o[TEX0], R8, -R8.yxwz;", [[INF, INF, 1.0, 2.0]])
    np.testing.assert_array_equal(bits(out[0]), [0x7FC00000, 0x7FC00000, 0xBF800000,
                                                 0x3F800000])


@pytest.mark.gl
def test_gl_runs_from_any_thread() -> None:
    """Issue 19: vpasm.run(backend="gl") from a thread other than the one that made the GL
    context failed ("cannot create program"). Every GL call now makes the context current on
    its own thread under the lock: runs from several threads, one after another and at once,
    give the same bits as on this one, and the renderer draws from a thread too."""
    import threading

    from vpasm.scene.render import DrawItem, rasterize

    prog = "!!VP1.0\nADD R0, v[0], v[0];\nMUL o[HPOS], R0, v[0];\nMOV o[COL0], R0;\nEND"
    data = np.random.default_rng(5).uniform(-4, 4, (500, 4)).astype(F32)
    here = vpasm.run(prog, {"OPOS": data}, backend="gl")
    got: dict[int, object] = {}

    def worker(k: int) -> None:
        try:
            if k == 3:
                hpos = np.array([[-1, -1, 0, 1], [1, -1, 0, 1], [0, 1, 0, 1]], F32)
                got[k] = rasterize([DrawItem(hpos, np.ones((3, 4), F32), np.arange(3)
                                             .reshape(1, 3))], (8, 8))
            else:
                got[k] = vpasm.run(prog, {"OPOS": data}, backend="gl")
        except Exception as e:  # the assertion below names it
            got[k] = e

    first = threading.Thread(target=worker, args=(0,))
    first.start()
    first.join()
    crowd = [threading.Thread(target=worker, args=(k,)) for k in (1, 2, 3)]
    for t in crowd:
        t.start()
    for t in crowd:
        t.join()
    for k in (0, 1, 2):
        assert isinstance(got[k], dict), got[k]
        for name, want in here.items():
            assert np.array_equal(got[k][name].view(np.uint32), want.view(np.uint32))
    image = got[3]
    assert isinstance(image, np.ndarray) and image.shape == (8, 8, 3), image
    assert image.max() == 255  # the white triangle was drawn
