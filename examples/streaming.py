"""Out of core: the lecture's lighting program over 10^8 vertices, from .npy files to .npy files.

    python examples/streaming.py OUT_FOLDER [VERTICES] [--dask]

Writes the inputs (positions and normals of a point cloud, 2.4 GB at 10^8 vertices) a slice at
a time, then runs the program with `vpasm.run_to`, which maps a chunk of rows of each file at a
time: the process never holds more than a chunk, whatever the vertex count. With ``--dask``
the chunks run on a local dask.distributed cluster instead (the same files, the same bits).
The outputs are OUT_FOLDER/out/HPOS.npy and COL0.npy; read them back with
``np.load(path, mmap_mode="r")``.
"""

from __future__ import annotations

import resource
import sys
import time
from pathlib import Path

import numpy as np

import vpasm
from vpasm.scene.layouts import LectureLighting


def write_inputs(folder: Path, n: int) -> dict[str, Path]:
    """A point cloud on the unit sphere (its own normals), written 2^20 rows at a time."""
    rng = np.random.default_rng(7)
    paths = {name: folder / f"{name}.npy" for name in ("OPOS", "NRML")}
    files = {name: np.lib.format.open_memmap(p, "w+", np.float32, (n, 3))
             for name, p in paths.items()}
    for start in range(0, n, 1 << 20):
        m = min(1 << 20, n - start)
        p = rng.normal(size=(m, 3))
        p /= np.linalg.norm(p, axis=1, keepdims=True)
        files["OPOS"][start:start + m] = p
        files["NRML"][start:start + m] = p
    for f in files.values():
        f.flush()
    return paths


def main() -> int:
    args = [a for a in sys.argv[1:] if not a.startswith("--")]
    folder = Path(args[0] if args else "out/streaming")
    n = int(float(args[1])) if len(args) > 1 else 100_000_000
    folder.mkdir(parents=True, exist_ok=True)
    program = (Path(__file__).resolve().parent.parent / "programs" / "lecture_lighting.vp")
    paths = write_inputs(folder, n)
    client = None
    if "--dask" in sys.argv:
        from distributed import Client, LocalCluster

        client = Client(LocalCluster(n_workers=2, threads_per_worker=1, dashboard_address=":0"))
    t0 = time.perf_counter()
    out = vpasm.run_to(folder / "out", program.read_text(), paths, LectureLighting().constants(),
                       ["HPOS", "COL0"], overwrite=True, client=client)
    seconds = time.perf_counter() - t0
    col0 = np.load(out["COL0"], mmap_mode="r")
    lit = col0[: min(n, 1 << 20), :3]
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(f"{n} vertices in {seconds:.1f} s ({n / seconds / 1e6:.1f} M vertices/s), "
          f"peak RSS {peak:.0f} MiB")
    print(f"wrote {out['HPOS']} and {out['COL0']}: {col0.shape}, colours (before GL clamps "
          f"them) in [{float(lit.min()):.3f}, {float(lit.max()):.3f}]")
    return 0


if __name__ == "__main__":
    sys.exit(main())
