"""Issue 27, items 3, 8 and 12: paths with a name longer than the file system takes, a streamed
run of one vertex or none, and one rule for what ``run --out`` may replace."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

import vpasm
from vpasm.asm.errors import InputError
from vpasm.cli.main import main

ROOT = Path(__file__).resolve().parent.parent
LECTURE = str(ROOT / "programs" / "lecture_lighting.vp")
SCENE = str(ROOT / "examples" / "scenes" / "lecture.toml")
LONG = "a" * 300  # one name of 300 bytes: past NAME_MAX (255) on every common file system
PASS = "!!VP1.0\nMOV o[HPOS], v[0];\nEND\n"


@pytest.mark.parametrize("argv", [
    ["validate-lighting", f"{LONG}.toml"],
    ["validate-lighting", SCENE, "--error-image", f"{LONG}.png"],
    ["render", SCENE, "-o", f"{LONG}.png"],
    ["render", f"{LONG}.toml", "-o", "x.png"],
    ["tradeoff", LECTURE, "--json", f"{LONG}.json", "--vertices", "8", "--runs", "1"],
    ["tradeoff", f"{LONG}.toml"],
    ["run", LECTURE, "--out", LONG],
    ["run", LECTURE, "--out", f"{LONG}/inside"],
    ["run", LECTURE, "--out", f"{LONG}.npz"],
    ["run", LECTURE, "--constants", f"{LONG}.npy"],
    ["run", LECTURE, "--attr", f"OPOS={LONG}.npy"],
    ["run", LECTURE, "--out", "folder", "--attr", f"OPOS={LONG}.npy"],
    ["trace", LECTURE, "--constants", f"{LONG}.npy"],
    ["run", f"{LONG}.vp"],
], ids=lambda argv: "-".join(a[:12] for a in argv if not a.startswith("/")))
def test_hardening2_item03_a_name_past_255_bytes_is_one_line(
        argv: list[str], tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
        capsys: pytest.CaptureFixture[str]) -> None:
    monkeypatch.chdir(tmp_path)
    status = main(argv)
    err = capsys.readouterr().err
    assert status in (1, 2), err
    assert "Traceback" not in err and err.startswith("vpasm: error: "), err
    assert re.search(r"too long|30[0-5] bytes long", err), err
    assert len(err.strip().splitlines()) == 1, err
    assert sorted(p.name for p in tmp_path.iterdir()) == [], "nothing may be written"


def test_hardening2_item03_run_to_refuses_a_name_past_255_bytes(tmp_path: Path) -> None:
    with pytest.raises(InputError, match=r"300 bytes long; the file system takes at most"):
        vpasm.run_to(tmp_path / LONG, PASS, {"OPOS": np.ones((3, 4))})
    with pytest.raises(InputError, match="too long"):
        vpasm.run_to(tmp_path / "out", PASS, {"OPOS": str(tmp_path / f"{LONG}.npy")})
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("kind", ["array", "npy"])
def test_hardening2_item08_run_to_one_vertex_is_one_row(tmp_path: Path, kind: str) -> None:
    pos = np.array([[1.5, -2.0, 3.25, 1.0]])
    if kind == "npy":
        np.save(tmp_path / "one.npy", pos)
        attrs: dict[str, object] = {"OPOS": str(tmp_path / "one.npy")}
    else:
        attrs = {"OPOS": pos}
    paths = vpasm.run_to(tmp_path / "out", PASS, attrs)
    got = np.load(paths["HPOS"])
    assert got.shape == (1, 4) == vpasm.run(PASS, {"OPOS": pos})["HPOS"].shape
    assert np.array_equal(got, pos.astype(np.float32))


def test_hardening2_item08_run_to_current_values_is_one_vertex(tmp_path: Path) -> None:
    # As vpasm.run: only current values (a 1-D vector, in memory or a 1-D .npy) is one vertex.
    np.save(tmp_path / "vec.npy", np.array([4.0, 3.0, 2.0, 1.0]))
    for i, value in enumerate([(1.0, 2.0, 3.0, 4.0), str(tmp_path / "vec.npy")]):
        got = np.load(vpasm.run_to(tmp_path / f"out{i}", PASS, {"OPOS": value})["HPOS"])
        want = vpasm.run(PASS, {"OPOS": np.load(value) if i else value})["HPOS"]
        assert got.shape == want.shape == (1, 4) and np.array_equal(got, want)


@pytest.mark.parametrize("kind", ["array", "npy", "n=0"])
def test_hardening2_item08_run_to_no_vertices_is_empty(tmp_path: Path, kind: str) -> None:
    empty = np.zeros((0, 4))
    if kind == "npy":
        np.save(tmp_path / "zero.npy", empty)
        paths = vpasm.run_to(tmp_path / "out", PASS, {"OPOS": str(tmp_path / "zero.npy")})
    elif kind == "array":
        paths = vpasm.run_to(tmp_path / "out", PASS, {"OPOS": empty})
    else:
        paths = vpasm.run_to(tmp_path / "out", PASS, n=0)
    got = np.load(paths["HPOS"])
    assert got.shape == (0, 4) == vpasm.run(PASS, {"OPOS": empty})["HPOS"].shape
    assert got.dtype == np.float32


def test_hardening2_item08_cli_run_into_a_folder_of_one_vertex(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    np.save(tmp_path / "one.npy", np.array([[1.0, 2.0, 3.0, 1.0]]))
    prog = tmp_path / "p.vp"
    prog.write_text(PASS)
    assert main(["run", str(prog), "--attr", f"OPOS={tmp_path / 'one.npy'}", "--out",
                 str(tmp_path / "out")]) == 0
    assert np.load(tmp_path / "out" / "HPOS.npy").shape == (1, 4)
    assert "1 vertices in" in capsys.readouterr().out


def test_hardening2_item12_run_out_one_rule_for_archive_and_folder(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    prog = tmp_path / "p.vp"
    prog.write_text(PASS)
    base = ["run", str(prog), "--attr", "OPOS=1,2,3,1"]
    for target in (tmp_path / "out.npz", tmp_path / "folder"):
        assert main([*base, "--out", str(target)]) == 0
        made = target if target.suffix else target / "HPOS.npy"
        before = made.read_bytes()
        capsys.readouterr()
        # A second run into the same place: refused, saying how to allow it, in CLI words.
        assert main([*base, "--attr", "NRML=0,0,1", "--out", str(target)]) == 1
        err = capsys.readouterr().err
        assert "would replace" in err and "add --overwrite" in err, err
        assert "overwrite=True" not in err, err
        assert made.read_bytes() == before
        # --overwrite replaces it, for either kind.
        new = [*base[:-1], "OPOS=5,6,7,1", "--out", str(target), "--overwrite"]
        assert main(new) == 0, capsys.readouterr().err
        data = np.load(made)
        hpos = data["HPOS"] if target.suffix else data
        assert np.array_equal(hpos, [[5, 6, 7, 1]])
    assert main([*base, "--overwrite"]) == 1
    assert "--overwrite can only go with --out" in capsys.readouterr().err
