"""Issue 11, the run-side command line (run, trace, crosscheck, render, validate-lighting,
layouts): a table of bad arguments, each one line on stderr, a non-zero exit, no traceback and
no file left behind; and the items of the issue each with its test."""

from __future__ import annotations

import json
import re
import warnings
from pathlib import Path

import numpy as np
import pytest

import vpasm
from vpasm.cli.main import main
from vpasm.sim import runtime

ROOT = Path(__file__).resolve().parent.parent
LECTURE = ROOT / "programs" / "lecture_lighting.vp"
SCENE = ROOT / "examples" / "scenes" / "lecture.toml"
RCP = "!!VP1.0\nMOV o[HPOS], v[OPOS];\nRCP o[COL0], v[NRML].x;\nEND\n"


@pytest.fixture
def work(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """A working folder with the files the table names (relative paths)."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "rcp.vp").write_text(RCP)
    np.save(tmp_path / "pos.npy", np.ones((2, 4)))
    np.save(tmp_path / "c95.npy", np.zeros((95, 4)))
    np.save(tmp_path / "c10.npy", np.zeros((10, 4)))
    np.save(tmp_path / "c97.npy", np.zeros((97, 4)))
    np.savez(tmp_path / "arch.npz", a=np.zeros(3))
    (tmp_path / "text.npy").write_text("1,2,3,4\n5,6,7,8\n")
    (tmp_path / "dir.npy").mkdir()
    (tmp_path / "dir.npz").mkdir()
    (tmp_path / "dir.png").mkdir()
    (tmp_path / "bin.obj").write_bytes(b"v 0 0 0\x00\x01\x02")
    scene = SCENE.read_text().replace('"../../programs/', f'"{ROOT}/programs/')
    (tmp_path / "binmesh.toml").write_text(
        re.sub(r'kind = "tetra_sphere"\ndepth = \d+', 'kind = "file"\npath = "bin.obj"', scene))
    return tmp_path


# (argv, exit status, what the line says). A file named on the command line that cannot be
# read exits 2, like a missing program (and like argparse's usage errors); a wrong value 1.
BAD = [
    (["run", "missing.vp"], 2, "missing.vp: cannot read"),
    (["run", "rcp.vp", "--attr", "OPOS=text.npy"], 1, "'text.npy' is not a .npy file"),
    (["run", "rcp.vp", "--attr", "OPOS=missing.npy"], 2, "no such file 'missing.npy'"),
    (["run", "rcp.vp", "--attr", "OPOS=dir.npy"], 2, "'dir.npy' is a folder"),
    (["run", "rcp.vp", "--attr", "OPOS=arch.npz"], 1, "is an .npz archive"),
    (["run", "rcp.vp", "--attr", "BOGUS=1"], 1, "unknown vertex attribute 'BOGUS'"),
    (["run", "rcp.vp", "--attr", "²=1"], 1, "unknown vertex attribute '²'"),
    (["run", "rcp.vp", "--attr", "OPOS=1,2,3,4,5"], 1, "expected 1 to 4 numbers"),
    (["run", "rcp.vp", "--attr", "OPOS=x,y"], 1, "not a comma-separated list of numbers"),
    (["run", "rcp.vp", "--attr", "OPOS=1e39"], 1, "1e+39 is beyond float32's range"),
    (["run", "rcp.vp", "--const", "c[38]=1e40"], 1,
     "--const c[38]: component x: 1e+40 is beyond float32's range"),
    (["run", "rcp.vp", "--const", "c[96]=1"], 1, "program parameters are c[0] to c[95]"),
    (["run", "rcp.vp", "--const", "bogus"], 1, "write 'c[N]=x,y,z,w'"),
    (["run", "rcp.vp", "--constants", "c95.npy"], 1, "expected a (96, 4) array"),
    (["run", "rcp.vp", "--constants", "arch.npz"], 1, "is an .npz archive"),
    (["run", "rcp.vp", "--outputs", "HPOS,BOGUS"], 1, "unknown output register 'BOGUS'"),
    (["run", "rcp.vp", "--vertices", "-1"], 1, "vertex count -1 is negative"),
    (["run", "rcp.vp", "--vertices", "10000000000000"], 1, "TiB of memory, but"),
    (["run", "rcp.vp", "--threads", "0"], 1, "threads must be a whole number >= 1"),
    (["run", "rcp.vp", "--backend", "gl", "--numerics", "exact"], 1,
     "the gl backend computes in float32"),
    (["run", "rcp.vp", "--out", "x.txt"], 1, "the output is an .npz archive"),
    (["run", "rcp.vp", "--out", "dir.npz"], 1, "'dir.npz' is a folder"),
    (["run", "rcp.vp", "--out", "nodir/x.npz"], 1, "no such folder"),
    (["trace", "missing.vp"], 2, "missing.vp: cannot read"),
    (["trace", "rcp.vp", "--attr", "OPOS=pos.npy", "--vertex", "5"], 1,
     "--vertex 5: v[0] has 2 vertices"),
    (["trace", "rcp.vp", "--attr", "OPOS=text.npy"], 1, "is not a .npy file"),
    (["trace", "rcp.vp", "--const", "c[1]=0,1e40"], 1, "component y: 1e+40 is beyond"),
    (["crosscheck", "missing.vp"], 2, "missing.vp: cannot read"),
    (["crosscheck", "rcp.vp", "--vertices", "-1"], 1, "vertex count -1 is negative"),
    (["crosscheck", "rcp.vp", "--vertices", "1000000000000"], 1,
     "a crosscheck of 1000000000000 vertices would need about"),
    (["crosscheck", "rcp.vp", "--attr", "OPOS=1e39"], 1, "beyond float32's range"),
    (["crosscheck", "rcp.vp", "--constants", "c10.npy"], 1, "expected a (96, 4) array"),
    (["render", "missing.toml", "-o", "x.png"], 2, "missing.toml: cannot read"),
    (["render", str(SCENE), "-o", "x.jpg"], 1, "the picture is a PNG"),
    (["render", str(SCENE), "-o", "nodir/x.png"], 1, "no such folder"),
    (["render", str(SCENE), "-o", "dir.png"], 1, "'dir.png' is a folder"),
    (["render", str(SCENE), "-o", "x.png", "--backend", "gl", "--numerics", "exact"], 1,
     "the gl backend computes in float32"),
    (["render", "binmesh.toml", "-o", "x.png"], 1,
     "[mesh].path: 'bin.obj': binary data (a NUL byte at offset 7)"),
    (["validate-lighting", "missing.toml"], 2, "missing.toml: cannot read"),
    (["validate-lighting", str(SCENE), "--error-image", "e.jpg"], 1, "the picture is a PNG"),
    (["validate-lighting", str(SCENE), "--backend", "gl", "--numerics", "exact"], 1,
     "the gl backend computes in float32"),
    (["layouts", "nope"], 1, "no layout 'nope'"),
]

# Rejected by argparse itself (exit 2, through SystemExit), in the same one line.
ARGPARSE = [
    (["render", str(SCENE), "-o", "x.png", "--samples", "3"], "samples per pixel are 0"),
    (["render", str(SCENE), "-o", "x.png", "--samples", "-1"], "samples per pixel are 0"),
    (["render", str(SCENE), "-o", "x.png", "--size", "0x0"], "WIDTHxHEIGHT"),
    (["crosscheck", "rcp.vp", "--vertices", "1e9"], "invalid int value: '1e9'"),
    (["run", "rcp.vp", "--numerics", "bogus"], "invalid choice: 'bogus'"),
]


def _files(folder: Path) -> set[Path]:
    return set(folder.rglob("*"))


@pytest.mark.parametrize(("argv", "status", "message"), BAD,
                         ids=[" ".join(a[0:1] + a[2:]) for a, _, _ in BAD])
def test_cli_bad_args_run_table(work: Path, capsys: pytest.CaptureFixture[str],
                                argv: list[str], status: int, message: str) -> None:
    before = _files(work)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a NumPy RuntimeWarning would be a second line
        assert main(argv) == status
    captured = capsys.readouterr()
    lines = captured.err.splitlines()
    assert len(lines) == 1, captured.err
    assert lines[0].startswith("vpasm: error: ") and message in lines[0], lines[0]
    assert "Traceback" not in captured.err and captured.out == ""
    assert _files(work) == before


@pytest.mark.parametrize(("argv", "message"), ARGPARSE, ids=[" ".join(a) for a, _ in ARGPARSE])
def test_cli_bad_args_run_argparse(work: Path, capsys: pytest.CaptureFixture[str],
                                   argv: list[str], message: str) -> None:
    before = _files(work)
    with pytest.raises(SystemExit) as info:
        main(argv)
    assert info.value.code == 2
    err = capsys.readouterr().err
    lines = err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("vpasm: error: ") and message in lines[0], err
    assert _files(work) == before


def test_render_samples_are_checked_in_the_api_too() -> None:
    """Issue 11: samples 3 or -1 raised moderngl.Error; the API refuses them first."""
    from vpasm.scene.render import rasterize

    for bad in (3, -1, 2.0, True):
        with pytest.raises(vpasm.InputError, match="0 \\(none\\) or a power of two"):
            rasterize([], (4, 4), samples=bad)  # type: ignore[arg-type]


@pytest.mark.gl
def test_render_samples_valid_values_draw(tmp_path: Path) -> None:
    from vpasm.scene.render import rasterize

    for good in (0, 1, 2):
        assert rasterize([], (4, 4), samples=good).shape == (4, 4, 3)


def test_missing_scene_exits_2_like_a_missing_program(work: Path,
                                                      capsys: pytest.CaptureFixture[str]
                                                      ) -> None:
    """Issue 11: a missing scene exited 1 for render and 2 elsewhere."""
    assert main(["render", "nope.toml", "-o", "x.png"]) == 2
    assert main(["validate-lighting", "nope.toml"]) == 2
    assert main(["run", "nope.vp"]) == 2
    assert main(["run", "rcp.vp", "--attr", "OPOS=nope.npy"]) == 2
    # A program the scene names is a mistake in the scene, not on the command line.
    (work / "s.toml").write_text('program = "nowhere.vp"\nlayout = "mvp"\n')
    assert main(["render", "s.toml", "-o", "x.png"]) == 1
    assert "nowhere.vp" in capsys.readouterr().err.splitlines()[-1]


def test_constants_rule_is_the_same_in_cli_and_api(work: Path,
                                                   capsys: pytest.CaptureFixture[str]) -> None:
    """Issue 11: --constants took a (95, 4) or (10, 4) array silently but refused (97, 4)."""
    for rows in (95, 10, 97):
        assert main(["run", "rcp.vp", "--constants", f"c{rows}.npy"]) == 1
        line = capsys.readouterr().err.strip()
        with pytest.raises(vpasm.InputError) as info:
            vpasm.run(RCP, constants=np.zeros((rows, 4)))
        api = str(info.value)
        assert line == f"vpasm: error: --constants c{rows}.npy" + api[len("constants"):]


def test_attr_text_file_named_npy_says_what_it_is(work: Path,
                                                  capsys: pytest.CaptureFixture[str]) -> None:
    """Issue 11: a CSV named .npy was said to hold pickled data (use allow_pickle=)."""
    assert main(["run", "rcp.vp", "--attr", "OPOS=text.npy"]) == 1
    err = capsys.readouterr().err
    assert "pickle" not in err and "not a .npy file" in err and "np.save" in err
    np.save(work / "objects.npy", np.array([1, None], dtype=object), allow_pickle=True)
    assert main(["run", "rcp.vp", "--attr", "OPOS=objects.npy"]) == 1
    assert "'objects.npy' holds Python objects, not numbers" in capsys.readouterr().err


def test_nan_constants_are_taken_by_cli_and_api(work: Path,
                                                capsys: pytest.CaptureFixture[str]) -> None:
    """Issue 11: the CLI refused NaN constants, the API took them. One rule: taken (spec/ISA.md
    §11)."""
    prog = "!!VP1.0\nMOV o[HPOS], c[4];\nEND\n"
    (work / "c.vp").write_text(prog)
    assert main(["run", "c.vp", "--const", "c[4]=nan,inf,-inf,2", "--json",
                 "--numerics", "fast"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["HPOS"]["min"] == ["NaN", "Infinity", "-Infinity", 2.0]
    api = vpasm.run(prog, constants={4: (np.nan, np.inf, -np.inf, 2)}, numerics="fast")
    assert np.isnan(api["HPOS"][0, 0]) and api["HPOS"][0, 1:].tolist() == [np.inf, -np.inf, 2]


def test_run_json_is_strict_json(work: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """Issue 11: run --json printed bare NaN / Infinity and an All-NaN RuntimeWarning."""
    np.save(work / "nan.npy", np.array([[np.nan, 1, np.inf, 1], [np.nan, 2, 3, 1]]))
    np.save(work / "nrm.npy", np.array([[0.0, 0, 1], [2.0, 0, 1]]))
    np.save(work / "none.npy", np.zeros((0, 4)))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert main(["run", "rcp.vp", "--attr", "OPOS=nan.npy", "--attr", "NRML=nrm.npy",
                     "--json"]) == 0
    text = capsys.readouterr().out
    doc = json.loads(text, parse_constant=lambda c: pytest.fail(f"bare {c} in the JSON"))
    assert doc["HPOS"] == {"shape": [2, 4], "min": ["NaN", 1.0, 3.0, 1.0],
                           "max": ["NaN", 2.0, "Infinity", 1.0]}
    assert doc["COL0"]["min"] == [0.5] * 4 and doc["COL0"]["max"] == ["Infinity"] * 4
    # No vertices: the shape is there, the statistics are null.
    assert main(["run", "rcp.vp", "--attr", "OPOS=none.npy", "--attr", "NRML=none.npy",
                 "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["HPOS"] == {"shape": [0, 4], "min": [None] * 4, "max": [None] * 4}


def test_trace_json_is_strict_json(work: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """Issue 11: trace --json printed bare NaN / Infinity."""
    assert main(["trace", "rcp.vp", "--attr", "OPOS=nan,inf,-inf,1", "--attr", "NRML=0",
                 "--json"]) == 0
    steps = json.loads(capsys.readouterr().out,
                       parse_constant=lambda c: pytest.fail(f"bare {c} in the JSON"))
    assert steps[0]["result"] == ["NaN", "Infinity", "-Infinity", 1.0]
    assert steps[1]["result"] == ["Infinity"] * 4  # RCP(+0) = +Inf (§2.14.1.10.6)


def test_cli_run_memory_is_checked_with_the_archive(work: Path,
                                                    monkeypatch: pytest.MonkeyPatch,
                                                    capsys: pytest.CaptureFixture[str]) -> None:
    """Issue 11: --vertices 1000000000 ran to 15.7 GB and died. The CLI refuses first, and
    counts the .npz it builds in memory too (the outputs three times)."""
    monkeypatch.setattr(runtime, "available_memory", lambda: 200 << 20)
    argv = ["run", "rcp.vp", "--vertices", "5000000"]  # HPOS + COL0: 152.6 MiB
    assert main(argv) == 0
    capsys.readouterr()
    assert main([*argv, "--out", "x.npz"]) == 1
    assert re.fullmatch(r"vpasm: error: 5000000 vertices on simd written to x\.npz would need "
                        r"about 457\.8 MiB of memory, but 200\.0 MiB is available; run fewer "
                        r"vertices at a time\n", capsys.readouterr().err)
    assert not (work / "x.npz").exists()


@pytest.mark.gl
def test_crosscheck_vertices_with_constants(work: Path, capsys: pytest.CaptureFixture[str]
                                            ) -> None:
    """Issue 11: with --const, --vertices was ignored and 1 vertex ran. The attributes are
    random unless given; single-value attributes are repeated --vertices times."""
    assert main(["crosscheck", "rcp.vp", "--vertices", "2000", "--const", "c[10]=-0.3",
                 "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["vertices"] == 2000
    assert main(["crosscheck", "rcp.vp", "--vertices", "300", "--attr", "OPOS=1,2,3,1",
                 "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["vertices"] == 300
    assert main(["crosscheck", "rcp.vp", "--vertices", "300", "--attr", "OPOS=pos.npy",
                 "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["vertices"] == 2  # the file's count
    # --json is strict JSON here too, extremes (NaN, Inf inputs) included.
    assert main(["crosscheck", "rcp.vp", "--vertices", "300", "--extremes", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out,
                     parse_constant=lambda c: pytest.fail(f"bare {c} in the JSON"))
    assert doc["vertices"] == 300


@pytest.mark.gl
def test_crosscheck_worst_inputs_under_their_own_table(work: Path,
                                                       monkeypatch: pytest.MonkeyPatch,
                                                       capsys: pytest.CaptureFixture[str]
                                                       ) -> None:
    """Issue 11: the fast table's "worst vertex inputs" line was printed under the spec
    table. GL's HPOS is skewed at vertex 3 under fast and at vertex 7 under spec: each
    table is followed by its own vertex's inputs."""
    from vpasm.sim.backends import get_executor
    from vpasm.verify import crosscheck as cc

    real = get_executor("gl")

    def skewed(inputs):  # type: ignore[no-untyped-def]
        out = real(inputs)
        if 0 in out and inputs.n > 1:
            out[0][3 if inputs.numerics == "fast" else 7] += 1.0
        return out

    monkeypatch.setattr(cc, "get_executor", lambda name: skewed if name == "gl"
                        else get_executor(name))
    pos = np.arange(40, dtype=np.float64).reshape(10, 4)
    np.save(work / "ten.npy", pos)
    assert main(["crosscheck", "rcp.vp", "--attr", "OPOS=ten.npy"]) == 1
    out = capsys.readouterr().out
    # The tables come in the registry's order of the policies; each is followed by its own.
    tables = sorted((out.index(f"numerics {p}"), p) for p in ("fast", "spec"))
    ends = [start for start, _ in tables[1:]] + [len(out)]
    own = {"fast": ("v[0] = (12, 13, 14, 15)", "worst vertex 3"),  # vertex 3
           "spec": ("v[0] = (28, 29, 30, 31)", "worst vertex 7")}  # vertex 7
    for (start, policy), end in zip(tables, ends, strict=True):
        for text in own[policy]:
            assert start < out.index(text) < end, (policy, text)


@pytest.mark.gl
def test_make_run_prints_each_header_once_and_relative_paths(tmp_path: Path,
                                                             monkeypatch: pytest.MonkeyPatch,
                                                             capsys: pytest.CaptureFixture[str]
                                                             ) -> None:
    """Issue 11: make run printed "lighting validation of ..." twice and named one output
    relative, the other absolute."""
    from vpasm.cli import mainjob

    monkeypatch.setattr(mainjob, "ROOT", tmp_path)
    assert mainjob.main() == 0
    out = capsys.readouterr().out
    assert out.count("lighting validation of") == 1
    wrote = [line for line in out.splitlines() if line.startswith("wrote ")]
    assert [w.split()[1] for w in wrote] == [str(Path("out", "lecture_lighting.npz")),
                                              str(Path("out", "sphere_shading.png"))]
    assert (tmp_path / "out" / "sphere_shading.png").is_file()
