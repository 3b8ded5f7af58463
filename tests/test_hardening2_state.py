"""Issue 27, item 13: vertex state programs from the command line: ``vpasm run STATE.vp``
runs it once and prints the c[] it writes, ``vpasm trace STATE.vp`` traces that run, and
``tradeoff`` / ``crosscheck`` say what to do instead of naming a Python function."""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

import numpy as np
import pytest
from terminal import assert_drawn_cleanly, vpasm_in_terminal

from vpasm.cli.main import main

ROOT = Path(__file__).resolve().parent.parent
STATE = str(ROOT / "programs" / "state_normalize.vp")


def test_hardening2_item13_run_state_program_prints_what_it_writes(
        capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["run", STATE, "--const", "c[32]=3,0,4,9", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert list(doc["written"]) == ["c[32]"]
    assert doc["written"]["c[32]"]["before"] == [3, 0, 4, 9]
    x, y, z, w = doc["written"]["c[32]"]["after"]
    # normalize((3, 0, 4)) = (0.6, 0, 0.8) to float32's RSQ precision; w kept.
    assert math.isclose(x, 0.6, rel_tol=1e-6) and y == 0 and math.isclose(z, 0.8, rel_tol=1e-6)
    assert w == 9
    assert len(doc["constants"]) == 96 and doc["constants"][32][3] == 9


def test_hardening2_item13_run_state_program_in_a_terminal(tmp_path: Path) -> None:
    out = tmp_path / "after.npy"
    result = vpasm_in_terminal("run", STATE, "--const", "c[32]=3,0,4,9", "--out", str(out))
    assert_drawn_cleanly(result)
    row = next(line for line in result.lines if "c[32]" in line)
    numbers = [float(x) for x in re.findall(r"-?\d+(?:\.\d+)?(?:e[-+]\d+)?", row)[1:]]
    assert numbers[:4] == [3, 0, 4, 9] and math.isclose(numbers[4], 0.6, rel_tol=1e-6), row
    table = np.load(out)
    assert table.shape == (96, 4) and np.isclose(table[32, 0], 0.6, rtol=1e-6)
    again = vpasm_in_terminal("run", STATE, "--const", "c[32]=1,0,0", "--out", str(out))
    assert again.returncode == 1 and "--overwrite" in again.text  # one --out rule


def test_hardening2_item13_trace_state_program(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["trace", STATE, "--const", "c[32]=3,0,4,9", "--json"]) == 0
    steps = json.loads(capsys.readouterr().out)
    assert [s["line"] for s in steps] == [6, 7, 8, 9]
    assert steps[1]["result"][3] == 25.0  # DP3 of (3, 0, 4) with itself
    before, after = steps[-1]["changed"]["c[32]"]
    assert before == [3, 0, 4, 9] and after[3] == 9 and math.isclose(after[0], 0.6,
                                                                     rel_tol=1e-6)
    result = vpasm_in_terminal("trace", STATE, "--const", "c[32]=3,0,4,9")
    assert_drawn_cleanly(result)
    # (The title holds the program's path: in a deeply placed checkout rich wraps it.)
    assert "a state program" in " ".join(result.text.split())


@pytest.mark.parametrize("argv, message", [
    (["tradeoff", STATE], "vpasm run STATE.vp"),
    (["crosscheck", STATE], "vpasm run STATE.vp"),
    (["run", STATE, "--vertices", "3"], "runs once over c[]"),
    (["run", STATE, "--attr", "NRML=1,2,3"], "reads only v[0]"),
    (["run", STATE, "--out", "x.npz"], "name it *.npy"),
    (["trace", STATE, "--slice", "o[HPOS].x"], "--slice follows outputs"),
])
def test_hardening2_item13_state_program_mistakes_are_one_line(
        argv: list[str], message: str, capsys: pytest.CaptureFixture[str],
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 1
    err = capsys.readouterr().err
    assert message in err and "run_state_program()" not in err and len(err.splitlines()) == 1
