"""The GL cross-check: every program agrees with llvmpipe within the tolerance derived from the
spec's precision clauses; the tolerance is not vacuous (a wrong result is caught)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from hypothesis import example, given, note, settings
from hypothesis import strategies as st
from strategies import programs

import vpasm
from vpasm.asm.isa import Version
from vpasm.cli.main import main
from vpasm.scene.layouts import LectureLighting
from vpasm.scene.meshes import tetra_sphere
from vpasm.sim.backends import get_executor
from vpasm.sim.runtime import prepare
from vpasm.verify import crosscheck as cc
from vpasm.verify.tolerance import output_bounds

pytestmark = pytest.mark.gl
PROGRAMS = sorted(p for p in (Path(__file__).resolve().parent.parent / "programs").glob("*.vp")
                  if not vpasm.parse(p.read_text()).is_state_program)
LECTURE = Path(__file__).resolve().parent.parent / "programs" / "lecture_lighting.vp"


@pytest.mark.parametrize("extremes", [False, True], ids=["finite", "extremes"])
@pytest.mark.parametrize("path", PROGRAMS, ids=lambda p: p.stem)
def test_programs_agree_with_gl(path: Path, extremes: bool) -> None:
    report = cc.crosscheck(path.read_text(), n=1500, seed=7, extremes=extremes, locate=False)
    assert report.ok, json.dumps(report.as_dict(), indent=1)


# Found by the dev profile (issue 27 item 20): SLT(-0, +0) is 1 on both spec sides, 0 in the
# model (IEEE's order), so the bound was built around the wrong value.
ITEM20 = """!!VP1.0
ARL A0.x, R0.x;
ARL A0.x, R0.x;
MOV R0.x, v[TEX0].x;
MUL R0.x, v[TEX1].x, v[TEX1].x;
MUL R0.x, v[TEX4].x, v[TEX4].x;
MUL R0.x, v[WGHT].x, R0.x;
MUL R0.x, v[7].x, R0.x;
SLT R0.x, R0.x, v[OPOS].x;
SGE R0.x, v[OPOS].x, v[OPOS].x;
SLT R2.xy, v[TEX2].xwxx, R0.xyxx;
MUL R0.x, R0.x, v[6].x;
DP3 o[HPOS].x, R2.yxxx, v[FOGC].xwwx;
END
"""


@settings(max_examples=40, deadline=None)
@given(programs(versions=(Version.VP10, Version.VP11)), st.integers(0, 1000), st.booleans())
@example(vpasm.parse(ITEM20), 522, True)
def test_generated_programs_agree_with_gl(program: vpasm.Program, seed: int,
                                          extremes: bool) -> None:
    if program.position_invariant:  # GL computes HPOS itself there: nothing of ours to compare
        program = vpasm.Program(Version.VP11, program.instructions)
        if not any(i.dst.index == 0 and i.dst.file.name == "OUTPUT"
                   for i in program.instructions):
            return
    note(vpasm.format(program))
    report = cc.crosscheck(program, n=64, seed=seed, extremes=extremes, locate=False)
    assert report.ok, json.dumps(report.as_dict(), indent=1)


def test_lecture_program_on_the_sphere_agrees_closely() -> None:
    sphere = tetra_sphere(6)  # 49152 vertices
    attrs = {"OPOS": sphere.positions, "NRML": sphere.normals}
    report = cc.crosscheck(LECTURE.read_text(), attrs, LectureLighting().constants())
    assert report.ok and report.n == 49152
    for side in report.sides:
        by_name = {o.name: o for o in side.outputs}
        assert set(by_name) == {"HPOS", "COL0"}
        # A realistic scene is far inside the worst-case bound: a few ulps.
        assert by_name["HPOS"].max_abs < 1e-5 and by_name["COL0"].max_abs < 1e-5
        assert by_name["HPOS"].unbounded == 0 and by_name["COL0"].unbounded == 0


def test_a_wrong_result_is_caught(monkeypatch: pytest.MonkeyPatch) -> None:
    """Perturb GL's HPOS by far less than a pixel: the check must still fail, and name the
    first instruction whose result parts."""
    real = get_executor("gl")

    def skewed(inputs):  # type: ignore[no-untyped-def]
        out = real(inputs)
        if 0 in out:  # o[HPOS] (the prefix runs that locate the parting capture o[TEX7])
            out[0] = out[0] * np.float32(1 + 1e-5)
        return out

    monkeypatch.setattr(cc, "get_executor", lambda name: skewed if name == "gl"
                        else get_executor(name))
    sphere = tetra_sphere(3)
    report = cc.crosscheck(LECTURE.read_text(), {"OPOS": sphere.positions,
                                                 "NRML": sphere.normals},
                           LectureLighting().constants())
    assert not report.ok
    side = report.sides[0]
    assert side.worst_output == "HPOS" and side.ratio > 1
    assert side.parting is not None and "DP4 o[HPOS].x, c[0], v[OPOS];" in side.parting


def test_tolerance_is_spec_derived() -> None:
    """RCP's bound is the relative 2^-22 of §2.14.1.10.6 plus an ulp per side; a DP4's grows
    with the magnitudes of its terms; SLT near its threshold may flip."""
    src = ("!!VP1.0 RCP o[TEX0], v[0].x; DP4 o[TEX1], v[0], c[0]; ADD R0, v[0], v[0]; "
           "SLT o[TEX2], R0.x, v[0].y; MOV o[HPOS], v[0]; END")
    attrs = {0: np.array([[3.0, 6.0, 0, 1], [3e6, 100.0, 0, 1]])}
    bounds, _ = output_bounds(prepare(src, attrs, {0: (1, 1, 1, 1)},
                                      outputs=["TEX0", "TEX1", "TEX2"]))
    rcp = bounds[7][0, 0]  # o[TEX0]
    third = 1 / 3
    assert third * 2**-22 * 2 < rcp < third * 2**-20
    assert bounds[8][1, 0] > 1000 * bounds[8][0, 0]  # o[TEX1]
    # o[TEX2]: 3 + 3 against 6 may flip (tolerance 2 x 1); 6e6 against 100 may not.
    assert bounds[9][0, 0] == 2.0 and bounds[9][1, 0] == 0.0


def test_crosscheck_cli(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["crosscheck", str(LECTURE), "--vertices", "500"]) == 0
    out = capsys.readouterr().out
    assert "within tolerance" in out and "max ulp" in out
    assert main(["crosscheck", str(LECTURE), "--vertices", "300", "--extremes", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["ok"] and {s["numerics"] for s in doc["sides"]} == {"fast", "spec"}
    assert main(["crosscheck", str(LECTURE), "--attr", "OPOS=1,2,3,1", "--attr", "NRML=0,0,1",
                 "--const", "c[38]=5", "--vertices", "4"]) == 0


ARL_TIMES_ZERO = """!!VP1.0
ARL A0.x, v[TEX1].x;
MOV R0, c[A0.x+1];
MUL o[TEX0], R0, v[WGHT].x;
MOV o[HPOS], v[OPOS];
END"""


def test_crosscheck_arl_near_an_integer_times_zero_is_unbounded() -> None:
    """A0 may be -1 (floor of a kept denormal) or 0 (llvmpipe flushes it), so R0 is c[0] = Inf
    on one side and c[1] = 1 on the other; 0 * Inf is NaN on a side that multiplies as IEEE
    does (fast, GL) and +0 under spec. The bound must stay unbounded through the MUL by an
    exact 0, not become 0, and a NaN against a number shows as an infinite difference."""
    attrs = {"TEX1": (-1e-40, 0, 0, 0), "WGHT": (0, 0, 0, 0)}
    consts = {0: (np.inf, 1, 1, 1), 1: (1, 1, 1, 1)}
    report = cc.crosscheck(ARL_TIMES_ZERO, attrs, consts, n=16)
    assert report.ok, report.as_dict()
    fast = next(s for s in report.sides if s.numerics == "fast")
    tex0 = next(o for o in fast.outputs if o.name == "TEX0")
    assert tex0.unbounded == 16 and tex0.beyond == 0
    assert tex0.max_abs == np.inf  # simd's NaN against GL's 0, not "0"


def test_exp_overflow_bound_covers_the_spec_zero_and_the_fraction() -> None:
    """EXP of t >= 128: float32 sides give (+Inf, 0, +Inf), exact keeps y = t - floor(t); the
    bound on y covers both. EXP(+-Inf) has y = 0 exactly on every side."""
    src = "!!VP1.0\nEXP o[COL0], v[0].x;\nMOV o[HPOS], v[0];\nEND"
    attrs = {"OPOS": np.array([[200.75, 0, 0, 1], [np.inf, 0, 0, 1], [-np.inf, 0, 0, 1],
                               [3.25, 0, 0, 1]], np.float32)}
    bounds, machine = output_bounds(prepare(src, attrs, None, ["COL0"], "spec"))
    y = machine.outputs[1][1]
    assert y.v[0] == 0.75 and bounds[1][0, 1] >= 2 * 0.75  # 0 or 0.75, either side
    assert y.v[1] == 0.0 and bounds[1][1, 1] == 0.0
    assert y.v[2] == 0.0 and bounds[1][2, 1] == 0.0
    assert y.v[3] == 0.25 and bounds[1][3, 1] < 1e-6  # an ordinary t is tight
    spec = vpasm.run(src, attrs, outputs=["COL0"], numerics="spec")["COL0"][:, 1]
    exact = vpasm.run(src, attrs, outputs=["COL0"], numerics="exact")["COL0"][:, 1]
    assert list(spec[:3]) == [0.0, 0.0, 0.0] and exact[0] == 0.75  # the two sides covered
    assert cc.crosscheck(src, attrs, n=4).ok
