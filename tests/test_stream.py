"""Runs past memory (vpasm.sim.stream): .npy files a chunk at a time, and Dask arrays. Every way
gives the in-memory run's bits; memory stays bounded by the chunk; nothing half-written is left."""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

import vpasm
from vpasm.asm.errors import InputError
from vpasm.cli import main
from vpasm.scene.layouts import LectureLighting
from vpasm.sim import policies
from vpasm.sim.stream import NpyFile, npy_array

ROOT = Path(__file__).resolve().parent.parent
LECTURE = (ROOT / "programs" / "lecture_lighting.vp").read_text()
CONSTANTS = LectureLighting().constants()
POLICIES = policies.names()  # every registered policy, the machine's included


def _inputs(n: int, seed: int = 0) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(seed)
    pos = rng.normal(size=(n, 3)).astype(np.float32)
    pos[::97] = [0.0, -0.0, 2.0**-130]  # zeros and a denormal among them
    nrm = pos / np.maximum(np.linalg.norm(pos, axis=1, keepdims=True), 1e-30)
    return {"OPOS": pos, "NRML": nrm.astype(np.float32)}


@pytest.fixture(scope="module")
def files(tmp_path_factory: pytest.TempPathFactory) -> tuple[dict[str, np.ndarray], dict]:
    folder = tmp_path_factory.mktemp("inputs")
    data = _inputs(20_011)  # a prime: no chunk size divides it
    paths = {}
    for k, a in data.items():
        np.save(folder / f"{k}.npy", a)
        paths[k] = folder / f"{k}.npy"
    return data, paths


@pytest.mark.parametrize("numerics", POLICIES)
def test_run_to_gives_the_in_memory_bits(files: tuple, tmp_path: Path, numerics: str) -> None:
    data, paths = files
    want = vpasm.run(LECTURE, data, CONSTANTS, ["HPOS", "COL0"], numerics)
    got = vpasm.run_to(tmp_path / "out", LECTURE, {**paths, "COL0": (1.0, 0.5, 0.25)},
                       CONSTANTS, ["HPOS", "COL0"], numerics, chunk=3000)
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == ["COL0.npy", "HPOS.npy"]
    for name, path in got.items():
        a = np.load(path)
        assert a.dtype == want[name].dtype and a.tobytes() == want[name].tobytes()


def test_run_to_takes_arrays_too(files: tuple, tmp_path: Path) -> None:
    data, _ = files
    want = vpasm.run(LECTURE, data, CONSTANTS, ["COL0"], "spec", jit="never")
    got = vpasm.run_to(tmp_path / "o", LECTURE, data, CONSTANTS, "COL0", "spec", chunk=4096,
                       jit="never")
    assert np.load(got["COL0"]).tobytes() == want["COL0"].tobytes()


def test_outputs_appear_only_when_the_run_is_done(files: tuple, tmp_path: Path) -> None:
    _, paths = files
    target = tmp_path / "new"
    seen = []

    def progress(done: int, total: int) -> None:
        seen.append((done, total, sorted(p.name for p in target.iterdir()
                                         if not p.name.startswith("."))))

    vpasm.run_to(target, LECTURE, paths, CONSTANTS, ["HPOS"], chunk=5000, progress=progress)
    assert [s[:2] for s in seen] == [(5000, 20011), (10000, 20011), (15000, 20011),
                                     (20000, 20011), (20011, 20011)]
    assert all(names == [] for _, _, names in seen)  # nothing at the final path before the end
    assert sorted(p.name for p in target.iterdir()) == ["HPOS.npy"]


def test_an_interrupted_run_leaves_nothing(files: tuple, tmp_path: Path) -> None:
    _, paths = files
    target = tmp_path / "made_by_the_run"

    def stop(done: int, total: int) -> None:
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        vpasm.run_to(target, LECTURE, paths, CONSTANTS, chunk=5000, progress=stop)
    assert not target.exists()  # the folder it made is gone again, temporaries and all
    kept = tmp_path / "kept"
    kept.mkdir()
    (kept / "mine.txt").write_text("the user's")
    with pytest.raises(KeyboardInterrupt):
        vpasm.run_to(kept, LECTURE, paths, CONSTANTS, chunk=5000, progress=stop)
    assert sorted(p.name for p in kept.iterdir()) == ["mine.txt"]


def test_existing_outputs_are_replaced_only_when_asked(files: tuple, tmp_path: Path) -> None:
    _, paths = files
    (tmp_path / "HPOS.npy").write_text("precious")
    with pytest.raises(InputError, match=r"would overwrite .*HPOS\.npy"):
        vpasm.run_to(tmp_path, LECTURE, paths, CONSTANTS, ["HPOS"])
    assert (tmp_path / "HPOS.npy").read_text() == "precious"
    vpasm.run_to(tmp_path, LECTURE, paths, CONSTANTS, ["HPOS"], overwrite=True)
    assert np.load(tmp_path / "HPOS.npy").shape == (20011, 4)


def test_bad_streaming_inputs_are_one_error(files: tuple, tmp_path: Path) -> None:
    data, paths = files
    np.save(tmp_path / "short.npy", data["NRML"][:10])
    np.save(tmp_path / "fortran.npy", np.asfortranarray(data["NRML"]))
    (tmp_path / "text.npy").write_text("1,2,3\n")
    cases = [
        ({"OPOS": paths["OPOS"], "NRML": tmp_path / "short.npy"}, {}, "disagree"),
        ({"OPOS": tmp_path / "fortran.npy"}, {}, "Fortran order"),
        ({"OPOS": tmp_path / "text.npy"}, {}, "not a .npy file"),
        ({"OPOS": tmp_path / "missing.npy"}, {}, "cannot read"),
        ({"OPOS": paths["OPOS"]}, {"chunk": 0}, "chunk must be a positive"),
        ({"OPOS": paths["OPOS"]}, {"n": 5}, "n=5"),
    ]
    for attrs, extra, message in cases:
        with pytest.raises(InputError, match=message):
            vpasm.run_to(tmp_path / "o", LECTURE, attrs, CONSTANTS, **extra)
        assert not (tmp_path / "o").exists()


def test_npy_file_rows_are_the_array(files: tuple) -> None:
    data, paths = files
    f = NpyFile.open(paths["NRML"])
    assert f.shape == (20011, 3) and f.dtype == np.float32
    with f.rows(12345, 17000) as a:
        assert np.array_equal(a, data["NRML"][12345:17000])


MEASURE = textwrap.dedent("""
    import json, resource, sys
    import numpy as np
    import vpasm
    from vpasm.scene.layouts import LectureLighting
    folder, n = sys.argv[1], int(sys.argv[2])
    for name, width in (("OPOS", 3), ("NRML", 3)):  # written a slice at a time
        a = np.lib.format.open_memmap(f"{folder}/{name}{n}.npy", "w+", np.float32, (n, width))
        for s in range(0, n, 1 << 18):
            a[s:s + (1 << 18)] = 0.5
            a.flush()
        del a
    vpasm.run_to(f"{folder}/out{n}", open(sys.argv[3]).read(),
                 {k: f"{folder}/{k}{n}.npy" for k in ("OPOS", "NRML")},
                 LectureLighting().constants(), chunk=1 << 17)
    print(json.dumps(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024))
""")


def test_peak_memory_does_not_grow_with_the_vertex_count(tmp_path: Path) -> None:
    """A run over 4x the vertices (and ~340 MB more data) peaks at about the same RSS: the
    process holds a chunk of the files at a time, not the files."""
    peaks = {}
    for n in (1_000_000, 4_000_000):
        out = subprocess.run([sys.executable, "-c", MEASURE, str(tmp_path), str(n),
                              str(ROOT / "programs" / "lecture_lighting.vp")],
                             capture_output=True, text=True, check=True, timeout=300)
        peaks[n] = json.loads(out.stdout.strip().splitlines()[-1])
        assert np.load(tmp_path / f"out{n}" / "COL0.npy", mmap_mode="r").shape == (n, 4)
    data = 3_000_000 * (12 + 12 + 16 + 16)  # bytes more of inputs and outputs
    assert peaks[4_000_000] - peaks[1_000_000] < data / 8, peaks


# --------------------------------------------------------------------------------------- Dask

@pytest.fixture(scope="module")
def client() -> object:
    """Two worker processes on this machine (Dask is installed by make test: no skip)."""
    import distributed

    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=":0") as cluster, \
            distributed.Client(cluster) as c:
        yield c


@pytest.mark.parametrize("numerics", POLICIES)
def test_dask_arrays_in_give_the_in_memory_bits(client: object, files: tuple,
                                                numerics: str) -> None:
    import dask.array as da

    data, paths = files
    want = vpasm.run(LECTURE, data, CONSTANTS, ["HPOS", "COL0"], numerics)
    lazy = vpasm.run(LECTURE, {"OPOS": da.from_array(data["OPOS"], chunks=(4000, 3)),
                               "NRML": npy_array(paths["NRML"], chunk=7000)},
                     CONSTANTS, ["HPOS", "COL0"], numerics)
    assert all(type(v).__module__.startswith("dask") for v in lazy.values())
    got = dict(zip(lazy, client.compute(list(lazy.values()), sync=True), strict=True))
    for name in want:
        assert got[name].dtype == want[name].dtype
        assert got[name].tobytes() == want[name].tobytes()


def test_run_to_on_a_cluster_gives_the_same_files(client: object, files: tuple,
                                                  tmp_path: Path) -> None:
    data, paths = files
    want = vpasm.run(LECTURE, data, CONSTANTS, numerics="fast")
    got = vpasm.run_to(tmp_path / "o", LECTURE, paths, CONSTANTS, numerics="fast",
                       chunk=2500, client=client)
    for name, path in got.items():
        assert np.load(path).tobytes() == want[name].tobytes()


def test_dask_inputs_are_checked_before_anything_runs() -> None:
    import dask.array as da

    good = da.zeros((100, 3), chunks=(10, 3), dtype=np.float32)
    with pytest.raises(InputError, match="disagree"):
        vpasm.run(LECTURE, {"OPOS": good, "NRML": da.zeros((99, 3), chunks=(10, 3))})
    with pytest.raises(InputError, match="shape"):
        vpasm.run(LECTURE, {"OPOS": da.zeros((100, 3, 2), chunks=10)})
    with pytest.raises(InputError, match="TEX9"):
        vpasm.run(LECTURE, {"OPOS": good}, outputs=["TEX9"])


# ---------------------------------------------------------------------------------------- CLI

def test_cli_run_into_a_folder(files: tuple, tmp_path: Path,
                               capsys: pytest.CaptureFixture[str]) -> None:
    data, paths = files
    prog = ROOT / "programs" / "lecture_lighting.vp"
    args = ["run", str(prog), "--attr", f"OPOS={paths['OPOS']}", "--attr",
            f"NRML={paths['NRML']}", "--const", "c[0]=1,0,0,0", "--numerics", "fast"]
    assert main([*args, "--out", str(tmp_path / "out"), "--chunk", "4096"]) == 0
    text = capsys.readouterr().out
    assert "HPOS.npy (20011, 4)" in text and "vertices/s" in text
    want = vpasm.run(prog.read_text(), data, {0: (1, 0, 0, 0)}, numerics="fast")
    assert np.load(tmp_path / "out" / "COL0.npy").tobytes() == want["COL0"].tobytes()
    assert main([*args, "--out", str(tmp_path / "out")]) == 1  # would overwrite
    assert "--overwrite" in capsys.readouterr().err
    assert main([*args, "--out", str(tmp_path / "out"), "--overwrite"]) == 0


@pytest.mark.parametrize("extra, message", [
    (["--out", "x.txt"], "an .npz archive or a folder"),
    (["--out", "o", "--chunk", "0"], "--chunk 0"),
    (["--chunk", "10"], "go with --out FOLDER"),
    (["--out", "o", "--check-finite"], "runs in memory"),
    (["--out", "o", "--dask", "tcp://127.0.0.1:1"], "cannot reach the scheduler"),
])
def test_cli_streaming_mistakes_are_one_line(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                             capsys: pytest.CaptureFixture[str],
                                             extra: list[str], message: str) -> None:
    from vpasm.cli import run as cli_run

    monkeypatch.setattr(cli_run, "DASK_CONNECT_TIMEOUT", 1)
    monkeypatch.chdir(tmp_path)
    np.save("p.npy", np.ones((10, 3), np.float32))
    code = main(["run", str(ROOT / "programs" / "lecture_lighting.vp"), "--attr",
                 "OPOS=p.npy", *extra])
    err = capsys.readouterr().err.strip()
    assert code != 0 and len(err.splitlines()) == 1 and message in err, err
    assert not (tmp_path / "o").exists()
