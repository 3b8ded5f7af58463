"""Issue 27 item 10: `make run` printed a process's one-off start-up as the spec policy's speed
("spec: 49152 vertices in 1069 ms, fast: 3.6 ms"). The main job now prints each policy's first
run and one-off apart from its steady state; and a new process no longer builds the grammar's
LALR tables (lark keeps them in a file of vpasm's cache folder). The numbers:
tests/bench/one_off.py."""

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


PARSE = "import sys, vpasm; vpasm.parse(open(sys.argv[1]).read()); print('parsed')"


def _parse_in_new_process(env: dict[str, str]) -> None:
    program = str(Path(__file__).resolve().parent.parent / "programs" / "lecture_lighting.vp")
    out = subprocess.run([sys.executable, "-c", PARSE, program], env=env, capture_output=True,
                         text=True, timeout=300)
    assert out.returncode == 0 and out.stdout.strip() == "parsed", out.stderr[-2000:]
    assert not out.stderr  # not a word, a corrupt or unwritable cache included


def test_hardening2_item10_grammar_tables_cached_between_processes(tmp_path: Path) -> None:
    """The first process writes the tables into vpasm's cache folder (not the shared temp
    folder: lark unpickles the file), the next one reads them (the file is not rewritten)."""
    env = {**os.environ, "VPASM_CACHE_DIR": str(tmp_path / "cache"),
           "TMPDIR": str(tmp_path / "tmp")}
    (tmp_path / "tmp").mkdir()
    _parse_in_new_process(env)
    cached = list((tmp_path / "cache" / "grammar").iterdir())
    assert len(cached) == 1 and cached[0].stat().st_size > 1000
    assert not list((tmp_path / "tmp").iterdir())
    stamp = cached[0].stat().st_mtime_ns
    _parse_in_new_process(env)
    assert cached[0].stat().st_mtime_ns == stamp


def test_hardening2_item10_grammar_cache_off_or_unusable(tmp_path: Path) -> None:
    """VPASM_CACHE_DIR= (empty) means no cache file; a cache folder that cannot be made, or a
    corrupt cache file, still parses (lark rebuilds the tables)."""
    env = {**os.environ, "VPASM_CACHE_DIR": "", "XDG_CACHE_HOME": str(tmp_path / "xdg")}
    _parse_in_new_process(env)
    assert not (tmp_path / "xdg").exists()
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    _parse_in_new_process({**os.environ, "VPASM_CACHE_DIR": str(blocker)})
    corrupt = tmp_path / "corrupt"
    (corrupt / "grammar").mkdir(parents=True)
    (corrupt / "grammar" / "vp.lark-tables").write_bytes(b"garbage\n\x80\x04junk")
    _parse_in_new_process({**os.environ, "VPASM_CACHE_DIR": str(corrupt)})
