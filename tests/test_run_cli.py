"""vpasm run / trace on the command line, trace() and check_finite() from Python."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import vpasm
from vpasm import check_finite, trace
from vpasm.cli.main import main

ROOT = Path(__file__).resolve().parent.parent
LECTURE = ROOT / "programs" / "lecture_lighting.vp"


@pytest.fixture
def arrays(tmp_path: Path) -> dict[str, Path]:
    rng = np.random.default_rng(0)
    paths = {}
    for name, shape in {"pos": (50, 3), "nrm": (50, 3), "short": (49, 3), "wide": (50, 5),
                        "consts": (96, 4)}.items():
        paths[name] = tmp_path / f"{name}.npy"
        np.save(paths[name], rng.normal(size=shape))
    return paths


def test_run_writes_npz_atomically(arrays: dict[str, Path], tmp_path: Path) -> None:
    out = tmp_path / "out.npz"
    argv = ["run", str(LECTURE), "--attr", f"OPOS={arrays['pos']}", "--attr",
            f"NRML={arrays['nrm']}", "--constants", str(arrays["consts"]), "--const",
            "c[38]=5", "--out", str(out), "--numerics", "fast"]
    assert main(argv) == 0
    data = np.load(out)
    assert sorted(data.files) == ["COL0", "HPOS"] and data["HPOS"].shape == (50, 4)
    consts = np.load(arrays["consts"])
    consts[38] = (5, 0, 0, 0)
    direct = vpasm.run(LECTURE.read_text(), {"OPOS": np.load(arrays["pos"]),
                                             "NRML": np.load(arrays["nrm"])}, consts,
                       numerics="fast")
    assert np.array_equal(data["COL0"], direct["COL0"])
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".out.npz")]


@pytest.mark.parametrize("jit", ["always", "never"])
def test_run_jit_choice_gives_the_same_bits(arrays: dict[str, Path], tmp_path: Path,
                                            jit: str) -> None:
    out = tmp_path / f"{jit}.npz"
    argv = ["run", str(LECTURE), "--attr", f"OPOS={arrays['pos']}", "--attr",
            f"NRML={arrays['nrm']}", "--const", "c[38]=4", "--out", str(out), "--numerics",
            "fast", "--jit", jit]
    assert main(argv) == 0
    direct = vpasm.run(LECTURE.read_text(), {"OPOS": np.load(arrays["pos"]),
                                             "NRML": np.load(arrays["nrm"])},
                       {38: (4, 0, 0, 0)}, numerics="fast", backend="reference")
    for name in ("HPOS", "COL0"):
        assert np.array_equal(np.load(out)[name].view(np.uint32), direct[name].view(np.uint32))


@pytest.mark.parametrize(("extra", "message"), [
    (["--attr", "NRML=SHORT"], "different vertex counts"),
    (["--attr", "NRML=WIDE"], "k = 1..4"),
    (["--const", "c[4]=1e40,0,0,0"], "beyond float32's range"),  # NaN is taken (§11)
    (["--const", "c[96]=1"], "c[0] to c[95]"),
    (["--const", "c[4]=1,2,3,4,5"], "1 to 4 numbers"),
    (["--attr", "BOGUS=1,2"], "unknown vertex attribute"),
    (["--constants", "WIDE"], "(96, 4)"),
])
def test_run_bad_input_is_one_line_and_writes_nothing(
        arrays: dict[str, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str],
        extra: list[str], message: str) -> None:
    out = tmp_path / "never.npz"
    extra = [e.replace("SHORT", str(arrays["short"])).replace("WIDE", str(arrays["wide"]))
             for e in extra]
    argv = ["run", str(LECTURE), "--attr", f"OPOS={arrays['pos']}", *extra, "--out", str(out)]
    assert main(argv) == 1
    err = capsys.readouterr().err.strip()
    assert message in err and len(err.splitlines()) == 1 and "Traceback" not in err
    assert not out.exists()


def test_run_invalid_program(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bad = ROOT / "tests" / "errors" / "two_param_registers.vp"
    assert main(["run", str(bad)]) == 1
    assert "two-param-registers" in capsys.readouterr().err


def test_trace_table_and_json(capsys: pytest.CaptureFixture[str]) -> None:
    argv = ["trace", str(LECTURE), "--attr", "OPOS=1,2,3,1", "--attr", "NRML=0,0,1",
            "--const", "c[0]=1,0,0,0", "--const", "c[6]=0,0,1,0", "--const", "c[32]=0,0,1,0",
            "--const", "c[38]=5", "--const", "c[35]=0.5,0.25"]
    assert main([*argv, "--json"]) == 0
    steps = json.loads(capsys.readouterr().out)
    assert len(steps) == 13
    assert steps[0]["operands"] == [[1, 0, 0, 0], [1, 2, 3, 1]] and steps[0]["result"][0] == 1
    assert steps[0]["changed"] == {"o[HPOS]": [[0, 0, 0, 1], [1, 0, 0, 1]]}
    lit = steps[10]
    # n.l = 1, n.h = 0 (c[33] unset): LIT gives (1, n.l, 0^5 = 0, 1)
    assert lit["instruction"] == "LIT R2, R1;" and lit["result"] == [1, 1, 0, 1]
    assert main(argv) == 0
    assert "LIT R2, R1;" in capsys.readouterr().out


def test_trace_api_swizzle_and_negation() -> None:
    steps = trace("!!VP1.0 MOV R0, -v[0].wzyx; ARL A0.x, R0.x; MOV o[HPOS], c[A0.x+5]; END",
                  {0: (1.0, 2.0, 3.0, -4.5)}, {0: (7, 7, 7, 7)})
    assert steps[0].operands == ((4.5, -3.0, -2.0, -1.0),)
    assert steps[1].result == 4 and steps[1].changed == {"A0.x": (0, 4)}
    assert steps[2].operands == ((0.0, 0.0, 0.0, 0.0),)  # c[9] was never set
    assert steps[2].changed == {"o[HPOS]": ((0.0, 0.0, 0.0, 1.0), (0.0, 0.0, 0.0, 0.0))}


def test_check_finite_finds_first_bad_instruction() -> None:
    src = ("!!VP1.0 MOV o[HPOS], v[0]; RCP R0.x, v[1].x; MUL R1, R0.x, v[1]; "
           "MOV o[COL0], R1; END")
    w = np.array([[1.0], [2.0], [0.0], [4.0]])
    report = check_finite(src, {0: np.ones((4, 4)), 1: w})
    assert report.counts == {"HPOS": 0, "COL0": 1} and not report.ok
    assert report.first_vertex == 2
    assert report.first_step is not None and report.first_step.text == "RCP R0.x, v[WGHT].x;"
    assert report.first_step.result[0] == float("inf")
    assert "vertex 2" in report.summary()
    ok = check_finite(src, {0: np.ones((4, 4)), 1: w + 1})
    assert ok.ok and ok.first_step is None


def test_run_check_finite_cli(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    prog = tmp_path / "p.vp"
    prog.write_text("!!VP1.0 MOV o[HPOS], v[0]; RSQ o[COL0], v[0].x; END\n")
    np.save(tmp_path / "v.npy", np.array([[1.0, 0, 0], [0.0, 0, 0]]))
    assert main(["run", str(prog), "--attr", f"0={tmp_path / 'v.npy'}", "--check-finite"]) == 1
    out = capsys.readouterr().out
    assert "COL0: 1 of 2 vertices non-finite" in out and "RSQ" in out


def test_trace_a_register_that_keeps_its_nan_is_unchanged() -> None:
    """NaN != NaN must not make a register that kept its value look changed; a zero whose sign
    flips is a change (the bits differ)."""
    steps = vpasm.trace("!!VP1.0\nMOV R0, v[0];\nMOV R0, v[0];\nMOV R0.x, -R0.w;\n"
                        "MOV R0.x, R0.w;\nMOV o[HPOS], R0;\nEND",
                        {"OPOS": (np.nan, 1.0, 2.0, 0.0)})
    assert "R0" in steps[0].changed
    assert steps[1].changed == {}  # the same NaN again
    before, after = steps[3].changed["R0"]  # -0 becomes +0
    assert np.signbit(before[0]) and not np.signbit(after[0])


def test_trace_marks_the_lines_that_feed_an_output(capsys: pytest.CaptureFixture[str]) -> None:
    """Issue 13, item 5: trace marks the contributing lines (the slice `vpasm info --slice`
    gives), for the requested output components or, by default, every output written."""
    lecture = str(Path(__file__).resolve().parent.parent / "programs" / "lecture_lighting.vp")
    args = ["trace", lecture, "--attr", "OPOS=1,2,3,1", "--attr", "NRML=0,0,1", "--json"]
    assert main([*args, "--slice", "o[HPOS].x"]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert [r["contributes"] for r in rows] == ["x"] + [""] * 12
    assert main([*args, "--slice", "o[COL0].y"]) == 0
    rows = json.loads(capsys.readouterr().out)
    fed = [r["instruction"].split()[0] for r in rows if r["contributes"]]
    assert fed == ["DP3"] * 5 + ["MOV", "LIT", "MAD", "MAD"]  # the normal, N.L, N.H, s, LIT...
    assert main(args) == 0  # default: every output the program writes, so every line
    assert all(r["contributes"] for r in json.loads(capsys.readouterr().out))
    assert main([*args, "--slice", "o[TEX9]"]) == 1
    assert "no output component" in capsys.readouterr().err
