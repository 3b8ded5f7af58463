"""Issue 27, item 9: ``tradeoff PROGRAM --const`` keeps every other constant random (the draw
made without --const) and says so; ``--sample`` is refused where it would be ignored. The same
rule for ``crosscheck --const``."""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import pytest

import vpasm
from vpasm.cli.main import build_parser, main
from vpasm.cli.tradeoff import _workload
from vpasm.verify import tradeoff as tr

ROOT = Path(__file__).resolve().parent.parent
LECTURE = str(ROOT / "programs" / "lecture_lighting.vp")


def _args(*argv: str) -> argparse.Namespace:
    return build_parser().parse_args(["tradeoff", *argv])


def test_hardening2_item09_tradeoff_const_keeps_the_other_constants_random() -> None:
    program = vpasm.parse(Path(LECTURE).read_text())
    # The draw without --const: what every row not given must keep.
    plain = tr.program_workload(program, LECTURE, {}, None, None, 4096).batches[0][1]
    assert np.count_nonzero(plain[:37]) > 100  # random, not zeros
    work = _workload(_args(LECTURE, "--const", "c[38]=32"))
    consts = work.batches[0][1]
    assert np.array_equal(consts[38], [32, 0, 0, 0])
    others = np.arange(96) != 38
    assert np.array_equal(consts[others], plain[others])


def test_hardening2_item09_tradeoff_attr_without_constants_keeps_them_random() -> None:
    work = _workload(_args(LECTURE, "--attr", "OPOS=1,2,3,1", "--attr", "NRML=0,0,1",
                           "--const", "c[38]=4"))
    consts = work.batches[0][1]
    assert np.count_nonzero(consts[:8]) == 32 and np.array_equal(consts[38], [4, 0, 0, 0])


def test_hardening2_item09_tradeoff_constants_file_fixes_every_row(tmp_path: Path) -> None:
    table = np.full((96, 4), 0.5)
    np.save(tmp_path / "c.npy", table)
    work = _workload(_args(LECTURE, "--constants", str(tmp_path / "c.npy"), "--const",
                           "c[38]=2"))
    want = table.copy()
    want[38] = (2, 0, 0, 0)
    assert np.array_equal(work.batches[0][1], want)


@pytest.mark.parametrize("argv, message", [
    ([LECTURE, "--attr", "OPOS=1,2,3,1", "--sample", "10"], "--sample draws random vertices"),
    ([str(ROOT / "examples" / "scenes" / "lecture.toml"), "--sample", "10"],
     "go with a program"),
])
def test_hardening2_item09_sample_is_refused_where_it_would_be_ignored(
        argv: list[str], message: str, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["tradeoff", *argv]) == 1
    assert message in capsys.readouterr().err


def test_hardening2_item09_tradeoff_says_where_its_constants_come_from(
        capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["tradeoff", LECTURE, "--const", "c[38]=32", "--vertices", "64", "--runs",
                 "1", "--sample", "64", "-q"]) == 0
    out = capsys.readouterr().out
    assert "constants: c[38] from --const, the other 95 random" in out, out


def test_hardening2_item09_crosscheck_const_keeps_the_other_constants_random(
        monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]) -> None:
    import vpasm.verify.crosscheck as cc

    seen: dict[str, np.ndarray] = {}
    real = cc.crosscheck

    def spy(program, attributes, constants, **kw):  # type: ignore[no-untyped-def]
        seen["constants"] = constants
        kw["n"] = 4
        return real(program, attributes, constants, **kw)

    monkeypatch.setattr(cc, "crosscheck", spy)
    main(["crosscheck", LECTURE, "--const", "c[38]=3", "--vertices", "16", "--seed", "5"])
    program = vpasm.parse(Path(LECTURE).read_text())
    drawn = cc.random_inputs(program, 16, 5, False)[1]
    got = seen["constants"]
    assert np.array_equal(got[38], [3, 0, 0, 0])
    assert np.array_equal(np.delete(got, 38, 0), np.delete(drawn, 38, 0))
    assert "the other 95 random (seed 5)" in capsys.readouterr().out
