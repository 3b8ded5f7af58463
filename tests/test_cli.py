"""The command line: exit statuses, JSON, fmt --check / -i, info."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from vpasm.cli.main import main

ROOT = Path(__file__).resolve().parent.parent
LECTURE = ROOT / "programs" / "lecture_lighting.vp"
BAD = ROOT / "tests" / "errors" / "two_param_registers.vp"


def test_check_exit_statuses(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["check", str(LECTURE)]) == 0
    assert main(["check", str(LECTURE), str(BAD)]) == 1
    assert main(["check", "/nonexistent/prog.vp"]) == 2
    assert "cannot read" in capsys.readouterr().err
    with pytest.raises(SystemExit) as info:
        main(["check"])
    assert info.value.code == 2


def test_check_json(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["check", "--json", str(LECTURE), str(BAD)]) == 1
    reports = json.loads(capsys.readouterr().out)
    assert reports[0]["valid"] and reports[0]["error_position"] == -1
    (d,) = reports[1]["diagnostics"]
    assert d["code"] == "two-param-registers" and (d["line"], d["column"]) == (3, 15)
    assert reports[1]["error_position"] == d["offset"] == 44


def test_fmt_check_and_in_place(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    messy = tmp_path / "messy.vp"
    messy.write_text("!!VP1.0 # hi\nMOV   o[HPOS],v[0].xyzw ; # pos\nEND\n")
    assert main(["fmt", "--check", str(messy)]) == 1
    assert "canonical" in capsys.readouterr().err
    assert messy.read_text().startswith("!!VP1.0 # hi\nMOV   o[HPOS]")  # untouched
    assert main(["fmt", str(messy)]) == 0
    assert capsys.readouterr().out == "!!VP1.0  # hi\nMOV o[HPOS], v[OPOS];  # pos\nEND\n"
    assert main(["fmt", "-i", str(messy)]) == 0
    assert main(["fmt", "--check", str(messy)]) == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["messy.vp"]  # no temp file left


def test_fmt_invalid_program_changes_nothing(tmp_path: Path) -> None:
    bad = tmp_path / "bad.vp"
    shutil.copy(BAD, bad)
    before = bad.read_bytes()
    assert main(["fmt", "-i", str(bad)]) == 1
    assert bad.read_bytes() == before


def test_info(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["info", "--json", str(LECTURE)]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["version"] == "!!VP1.0" and info["instructions"] == 13
    assert info["attributes_read"] == ["v[0]", "v[2]"]
    assert info["constants_read"] == [f"c[{i}]" for i in (0, 1, 2, 3, 4, 5, 6, 32, 33, 35, 36,
                                                         38)]
    assert info["outputs_written"] == {"HPOS": "xyzw", "COL0": "xyz"}
    assert info["dead_instructions"] == []
    assert main(["info", "--json", "--outputs", "HPOS", str(LECTURE)]) == 0
    info = json.loads(capsys.readouterr().out)
    assert len(info["dead_instructions"]) == 9  # only the four DP4s feed o[HPOS]
    assert main(["info", str(LECTURE)]) == 0
    assert "outputs written" in capsys.readouterr().out


def test_console_script_runs() -> None:
    exe = Path(sys.executable).parent / "vpasm"
    out = subprocess.run([str(exe), "check", str(LECTURE)], capture_output=True, text=True,
                         check=False)
    assert out.returncode == 0 and "ok" in out.stdout
