"""Streaming bench: the lecture program over 1e8 vertices from .npy files into .npy files
(`vpasm run --out FOLDER`), against the in-memory rate, with each run's peak RSS.

    python tests/bench/stream_bench.py [--vertices 100000000] [--folder out/stream] [--dask]

Each run is its own process (its peak RSS is its own). The inputs are written once, a slice at
a time, and kept for the next run of the bench (delete the folder to redo them).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
from rich.console import Console
from rich.table import Table

ROOT = Path(__file__).resolve().parents[2]
PROGRAM = ROOT / "programs" / "lecture_lighting.vp"

CHILD = """
import json, resource, sys, time
import numpy as np
import vpasm
from vpasm.scene.layouts import LectureLighting
mode, folder, n = sys.argv[1], sys.argv[2], int(sys.argv[3])
src = open(sys.argv[4]).read()
consts = LectureLighting().constants()
files = {k: f"{folder}/{k}.npy" for k in ("OPOS", "NRML")}
if mode == "memory":
    attrs = {k: np.load(p, mmap_mode="r")[:n].copy() for k, p in files.items()}
    vpasm.run(src, {k: a[:4096] for k, a in attrs.items()}, consts, jit="always")  # compile
    times = []
    for _ in range(3):  # the first pays its new outputs' page faults; the median is steady
        t0 = time.perf_counter()
        vpasm.run(src, attrs, consts, jit="always")
        times.append(time.perf_counter() - t0)
    seconds = sorted(times)[1]
else:
    client = None
    if mode == "dask":
        from distributed import Client, LocalCluster
        client = Client(LocalCluster(n_workers=2, threads_per_worker=1, dashboard_address=":0"))
    vpasm.run(src, {k: np.load(p, mmap_mode="r")[:4096] for k, p in files.items()}, consts,
              jit="always")  # compile here too: both rates are steady-state
    t0 = time.perf_counter()
    vpasm.run_to(f"{folder}/out", src, files, consts, overwrite=True, client=client)
    seconds = time.perf_counter() - t0
peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
if mode == "dask":  # the workers are processes of their own: the largest of their peaks
    peaks = client.run(lambda: resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024)
    peak = max(peak, *peaks.values())
print(json.dumps({"seconds": seconds, "peak_rss": peak}))
"""


def make_inputs(folder: Path, n: int) -> None:
    """Positions and unit normals of a fine sphere, tiled to n rows (written in slices)."""
    folder.mkdir(parents=True, exist_ok=True)
    for name in ("OPOS", "NRML"):
        path = folder / f"{name}.npy"
        if path.exists() and np.load(path, mmap_mode="r").shape == (n, 3):
            continue
        rng = np.random.default_rng(1)
        tile = rng.normal(size=(1 << 20, 3))
        tile /= np.linalg.norm(tile, axis=1, keepdims=True)
        tile = tile.astype(np.float32)
        a = np.lib.format.open_memmap(path, "w+", np.float32, (n, 3))
        for s in range(0, n, len(tile)):
            a[s:s + len(tile)] = tile[:n - s]
        a.flush()
        del a


def child(mode: str, folder: Path, n: int) -> dict[str, float]:
    out = subprocess.run([sys.executable, "-c", CHILD, mode, str(folder), str(n), str(PROGRAM)],
                         capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--vertices", type=float, default=1e8)
    ap.add_argument("--memory-vertices", type=float, default=1e7,
                    help="vertices of the in-memory run the rate is compared with")
    ap.add_argument("--folder", default=str(ROOT / "out" / "stream"))
    ap.add_argument("--dask", action="store_true", help="also stream on a 2-worker cluster")
    args = ap.parse_args()
    n, m = int(args.vertices), int(args.memory_vertices)
    folder = Path(args.folder)
    t0 = time.perf_counter()
    make_inputs(folder, n)
    print(f"inputs: {n} vertices in {folder} ({time.perf_counter() - t0:.1f} s)")
    rows = [("in memory (median of 3)", m, child("memory", folder, m))]
    rows.append(("streamed from .npy to .npy", n, child("stream", folder, n)))
    if args.dask:
        rows.append(("streamed, 2-worker LocalCluster", n, child("dask", folder, n)))
    table = Table(title=f"lecture program, spec, {PROGRAM.name}")
    for col in ("run", "vertices", "seconds", "M vertices/s", "peak RSS (MiB, largest process)",
                "data (MiB)"):
        table.add_column(col, justify="right" if col != "run" else "left")
    for name, count, r in rows:
        data = count * (12 + 12 + 16 + 16) / 2**20
        table.add_row(name, f"{count:.0e}", f"{r['seconds']:.1f}",
                      f"{count / r['seconds'] / 1e6:.1f}", f"{r['peak_rss'] / 2**20:.0f}",
                      f"{data:.0f}")
    Console().print(table)


if __name__ == "__main__":
    main()
