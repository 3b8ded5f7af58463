"""NV2A microcode on nv2a_vsh_cpu, the C emulator nv2a-debug builds (vpasm.verify.nv2a): the
shipped programs agree with ``spec`` within the envelope, each documented departure of the
emulator is real (it changes a value the spec decides otherwise) and is the one the comparison
names, and a wrong encoding is caught. The emulator must be built: a missing one fails here."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from test_nv2a import shipped

import vpasm
from vpasm.asm import nv2a
from vpasm.asm.ir import Program
from vpasm.asm.nv2a.layout import FIELDS
from vpasm.verify import nv2a as verify_nv2a
from vpasm.verify.nv2a import Departure, check_emulator, emulate

INF, NAN = float("inf"), float("nan")


def test_the_emulator_is_built() -> None:
    """nv2a-debug is a test dependency and its install compiles nv2a_vsh_cpu (CI has a C
    compiler): without it this fails, it never skips."""
    from nv2a_debug.lib._nv2a_vsh_cpu import lib

    assert hasattr(lib, "nv2a_vsh_emu_apply") and hasattr(lib, "nv2a_vsh_parse_step")


@pytest.mark.parametrize(("name", "program"), shipped(), ids=[n for n, _ in shipped()])
@pytest.mark.parametrize("extremes", [False, True])
def test_shipped_programs_on_the_emulator(name: str, program: Program, extremes: bool) -> None:
    for pair in (False, True):
        report = check_emulator(program, n=48, seed=7, extremes=extremes, pair=pair, name=name)
        assert report.ok, report.beyond[:4]
        assert report.components == 48 * 4 * len(report_registers(program)) or \
            program.is_state_program
        if not extremes:
            # Finite inputs: most components are compared, not excused.
            assert report.equal + report.within >= 0.75 * report.components


def report_registers(program: Program) -> set[int]:
    return {i.dst.index for i in program.instructions if i.dst.file.name == "OUTPUT"} | {0}


def one(src: str, v8: list[float], constants: np.ndarray | None = None
        ) -> tuple[np.ndarray, np.ndarray, dict[str, int]]:
    """o[TEX0] of a one-vertex run under spec and on the emulator, and the departures the
    comparison found (with nothing beyond them)."""
    p = vpasm.parse(src)
    consts = np.zeros((96, 4), np.float32) if constants is None else constants
    attrs = {8: np.array([v8], np.float32)}
    ours = vpasm.run(p, attrs, consts, numerics="spec")["TEX0"][0]
    theirs = emulate(nv2a.encode(p, attributes="index"), attrs, consts, 1)[7][0]
    report = check_emulator(p, attrs, consts)
    assert report.ok, report.beyond
    return ours, theirs, report.departures


def prog(*lines: str, version: str = "!!VP1.0") -> str:
    return "\n".join([version, *lines, "MOV o[HPOS], v[0];", "END", ""])


def test_departure_arl() -> None:
    """ARL writes no A0 (its step parser gives A0 the write mask 0): c[A0.x+1] reads c[1]
    where the spec, A0 being 2, reads c[3] (§2.14.1.10.1)."""
    c = np.zeros((96, 4), np.float32)
    c[1], c[3] = 1.0, 3.0
    ours, theirs, found = one(prog("ARL A0.x, v[8].x;", "MOV o[TEX0], c[A0.x+1];"),
                              [2.0, 0, 0, 1], c)
    assert ours.tolist() == [3.0] * 4 and theirs.tolist() == [1.0] * 4
    assert found == {"ARL": 4}


def test_departure_log_exponent() -> None:
    """LOG.x of 0.25 is -2 (§2.14.1.10.16); its unsigned exponent makes it 2^32 - 2, which
    rounds to 2^32 in float32."""
    ours, theirs, found = one(prog("LOG o[TEX0], v[8].x;"), [0.25, 0, 0, 1])
    assert ours[0] == -2.0 and theirs[0] == 2.0**32
    assert ours[1:].tolist() == theirs[1:].tolist()
    assert found == {"LOG_EXPONENT": 1}


def test_departure_log_nan() -> None:
    """LOG of NaN is NaN (§2.14.1.11); the emulator takes x and y from NaN's bits."""
    ours, theirs, found = one(prog("LOG o[TEX0], v[8].x;"), [NAN, 0, 0, 1])
    assert np.isnan(ours[:3]).all() and np.isfinite(theirs[:2]).all()
    assert found == {"LOG_NAN": 2}


@pytest.mark.parametrize(("t", "fraction"), [(INF, NAN), (200.5, 0.5)])
def test_departure_exp_fraction(t: float, fraction: float) -> None:
    """EXP(+Inf) and an overflowing EXP give (+Inf, 0, +Inf, 1) (§2.14.1.10.15); the emulator
    keeps t - floor(t): NaN for +Inf, the fraction otherwise."""
    ours, theirs, found = one(prog("EXP o[TEX0], v[8].x;"), [t, 0, 0, 1])
    assert ours.tolist() == [INF, 0.0, INF, 1.0]
    assert np.isnan(theirs[1]) if np.isnan(fraction) else theirs[1] == fraction
    assert found == {"EXP_FRACTION": 1}


@pytest.mark.parametrize(("y", "w", "spec_z"), [(-1.0, -2.0, INF), (0.0, 0.0, 1.0)])
def test_departure_lit_power(y: float, w: float, spec_z: float) -> None:
    """LIT's z for y <= 0 (clamped to 0) is 0^w: +Inf for w < 0, 1 for w = 0
    (§2.14.1.10.17); the emulator's D3D-style y > 0 test gives 0."""
    ours, theirs, found = one(prog("LIT o[TEX0], v[8];"), [1.0, y, 0, w])
    assert ours[2] == spec_z and theirs[2] == 0.0
    assert found == {"LIT_POWER": 1}


def test_departure_lit_nan() -> None:
    ours, theirs, found = one(prog("LIT o[TEX0], v[8];"), [NAN, 2.0, 0, 2.0])
    assert np.isnan(ours[1]) and theirs[1] == 0.0
    assert found == {"LIT_NAN": 2}


def test_departure_dot_clamp() -> None:
    """A dot product with an infinite term is infinite; the emulator clamps it to FLT_MAX."""
    ours, theirs, found = one(prog("DP3 o[TEX0], v[8], v[8];"), [INF, 1, 1, 1])
    assert (ours == INF).all() and (theirs == np.finfo(np.float32).max).all()
    assert found == {"DOT_CLAMP": 4}


@pytest.mark.parametrize(("op", "spec_x"), [("MIN", NAN), ("SLT", 1.0)])
def test_departure_nan_select(op: str, spec_x: float) -> None:
    """MIN(NaN, 1) is NaN and SLT(1, +NaN) is 1 in the spec's order (§2.14.1.11); the
    emulator's C comparisons drop the NaN."""
    a, b = ("v[8]", "v[8].y") if op == "MIN" else ("v[8].y", "v[8]")
    ours, theirs, found = one(prog(f"{op} o[TEX0], {a}, {b};"), [NAN, 1, 1, 1])
    assert (np.isnan(ours[0]) if np.isnan(spec_x) else ours[0] == spec_x)
    assert theirs[0] == (1.0 if op == "MIN" else 0.0)
    assert found == {"NAN_SELECT": 1}


def test_departure_zero_times() -> None:
    """0 * Inf is 0 (§2.14.1.11); the emulator multiplies in IEEE: NaN."""
    ours, theirs, found = one(prog("MUL o[TEX0], v[8], v[8].y;"), [INF, 0, 1, 1])
    assert ours[0] == 0.0 and np.isnan(theirs[0])
    assert found == {"ZERO_TIMES": 1}


@pytest.mark.parametrize(("t", "spec_r"), [(INF, 2.0**-64), (5.376e-20, 2.0**64)])
def test_departure_rcc_clamp(t: float, spec_r: float) -> None:
    """RCC clamps to [2^-64, 2^64] keeping the sign (NV_vertex_program1_1); the emulator's
    bounds are the decimals 5.42101e-20 (and -5.42101e-20 for a +0 result) and 1.884467e19."""
    ours, theirs, found = one(prog("RCC o[TEX0], v[8].x;", version="!!VP1.1"), [t, 0, 0, 1])
    assert (ours == np.float32(spec_r)).all() and (theirs != ours).all()
    assert found == {"RCC_CLAMP": 4}


def test_every_departure_is_demonstrated() -> None:
    names = {"ARL", "LOG_EXPONENT", "LOG_NAN", "EXP_FRACTION", "LIT_POWER", "LIT_NAN",
             "DOT_CLAMP", "NAN_SELECT", "ZERO_TIMES", "RCC_CLAMP"}
    assert {d.name for d in Departure} == names


def test_a_wrong_encoding_is_caught(monkeypatch: pytest.MonkeyPatch) -> None:
    """The comparison is not vacuous: microcode reading the wrong constant register (one up,
    in the lecture program's first slot) is reported beyond the envelope."""
    real = verify_nv2a.encode

    def off_by_one(program: Program, **kw: object) -> nv2a.Microcode:
        mc = real(program, **kw)  # type: ignore[arg-type]
        w = list(mc.words[0])
        FIELDS["CONST"].put(w, FIELDS["CONST"].get(w) + 1)
        return replace(mc, words=(tuple(w), *mc.words[1:]))  # type: ignore[arg-type]

    monkeypatch.setattr(verify_nv2a, "encode", off_by_one)
    lecture = dict(shipped())["lecture_lighting.vp"]
    report = check_emulator(lecture, n=32, seed=1)
    assert not report.ok and {d.register for d in report.beyond} == {"o[HPOS]"}


@pytest.mark.parametrize(("src", "v8", "departure", "side"), [
    # ARL writes A0 on the machine: the spec's c[3], not the emulator's c[1].
    (prog("ARL A0.x, v[8].x;", "MOV o[TEX0], c[A0.x+1];"), [2.0, 0, 0, 1], "ARL", "spec"),
    # 0 * Inf is +0 on the machine (its MUL's zero rule), as the spec says.
    (prog("MUL o[TEX0], v[8], v[8].y;"), [INF, 0, 1, 1], "ZERO_TIMES", "spec"),
    # MIN orders raw bits: +NaN (0x7FC00000) is above 1.0, so MIN(NaN, 1) = 1 -- the
    # emulator's answer, not the spec's NaN.
    (prog("MIN o[TEX0], v[8], v[8].y;"), [NAN, 1, 1, 1], "NAN_SELECT", "emulator"),
    # SLT(1, +NaN) = 1 on the machine (1.0's bits are below +NaN's), the spec's answer.
    (prog("SLT o[TEX0], v[8].y, v[8];"), [NAN, 1, 1, 1], "NAN_SELECT", "spec"),
    # LOG(0.25).x = -2: the machine's exponent is signed.
    (prog("LOG o[TEX0], v[8].x;"), [0.25, 0, 0, 1], "LOG_EXPONENT", "spec"),
])
def test_which_side_the_machine_takes(src: str, v8: list[float], departure: str,
                                      side: str) -> None:
    """Issue 23 item 5: at each departure of the emulator from the spec, the nv2a policy (the
    machine as measured) says which of the two the hardware agrees with."""
    p = vpasm.parse(src)
    c = np.zeros((96, 4), np.float32)
    c[1], c[3] = 1.0, 3.0
    report = check_emulator(p, {8: np.array([v8], np.float32)}, c)
    assert report.ok, report.beyond
    assert set(report.machine_sides) == {departure}
    assert set(report.machine_sides[departure]) == {side}, report.machine_sides


@pytest.mark.parametrize(("name", "program"), shipped()[:6], ids=[n for n, _ in shipped()[:6]])
def test_machine_sides_count_what_the_departures_decided(name: str, program: Program) -> None:
    """With extreme inputs, every departure the comparison finds gets sides, and the sides
    count exactly the components that departure decided."""
    report = check_emulator(program, n=48, seed=11, extremes=True, name=name)
    assert set(report.machine_sides) == set(report.departures)
    for flag, count in report.departures.items():
        assert sum(report.machine_sides[flag].values()) == count, flag
