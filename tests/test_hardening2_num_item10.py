"""Issue 27 item 10: `make run` printed a process's one-off start-up as the spec policy's speed
("spec: 49152 vertices in 1069 ms, fast: 3.6 ms"). The main job now prints each policy's first
run and one-off apart from its steady state; and a new process no longer builds the grammar's
LALR tables (lark keeps them in its cache file). The numbers: tests/bench/one_off.py."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from vpasm.cli import mainjob
from vpasm.sim.numerics import NAMES

ROW = re.compile(r"^  (\w+) *: first run ([\d.]+) ms \(one-off ([\d.]+) ms\), then ([\d.]+) ms "
                 r"a run$", re.M)


def test_hardening2_item10_first_run_and_steady_state_apart(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    mainjob.lecture_lighting(tmp_path, depth=2)
    out = capsys.readouterr().out
    assert "one-off costs" in out and f"median of {mainjob.STEADY_RUNS}" in out
    rows = {m[1]: tuple(float(x) for x in m.groups()[1:]) for m in ROW.finditer(out)}
    assert sorted(rows) == sorted(NAMES)  # every policy, each on one line
    for first, one_off, steady in rows.values():
        assert steady > 0 and first > 0
        assert one_off == pytest.approx(max(first - steady, 0.0), abs=0.11)
    assert "vertices in" not in out  # the old single figure is gone
    assert (tmp_path / "lecture_lighting.npz").stat().st_size > 0


def test_hardening2_item10_timed_runs_separates_the_first_call() -> None:
    calls: list[int] = []

    def fn() -> int:
        calls.append(len(calls))
        return len(calls)

    first, steady, result = mainjob.timed_runs(fn)
    assert result == 1 and len(calls) == 1 + mainjob.STEADY_RUNS  # the first call's result
    assert first >= 0 and steady >= 0


PARSE = ("import vpasm; vpasm.parse(open(sys.argv[1]).read()); "
         "import tempfile; print(tempfile.gettempdir())")


def test_hardening2_item10_grammar_tables_cached_between_processes(tmp_path: Path) -> None:
    """The first process writes lark's cache file into the temp folder, the next one reads it
    (the file is not rewritten) and parses the same."""
    env = {**os.environ, "TMPDIR": str(tmp_path)}
    program = str(Path(__file__).resolve().parent.parent / "programs" / "lecture_lighting.vp")

    def parse_in_new_process() -> None:
        out = subprocess.run([sys.executable, "-c", "import sys; " + PARSE, program], env=env,
                             capture_output=True, text=True, timeout=300)
        assert out.returncode == 0, out.stderr[-2000:]
        assert out.stdout.strip() == str(tmp_path)

    parse_in_new_process()
    cached = sorted(tmp_path.glob(".lark_cache*"))
    assert len(cached) == 1 and cached[0].stat().st_size > 1000
    stamp = cached[0].stat().st_mtime_ns
    parse_in_new_process()
    assert cached[0].stat().st_mtime_ns == stamp
