"""Interleaved A/B timings of the compiled tier: the lecture program at specular power 5
(multiplied out) and 32 (vpasm's exp2/log2), fast and spec, one and two threads, 1e6 vertices
into reused ``out=`` buffers. Every configuration runs once per round, round after round, so a
noisy shared machine slows them alike; the medians' ratios are what to compare. Run by
``make bench`` after the pytest-benchmark suite."""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

import numpy as np

import vpasm
from vpasm.scene.layouts import LectureLighting
from vpasm.scene.meshes import tetra_sphere
from vpasm.sim.backends import get_executor, simd
from vpasm.sim.runtime import prepare

LECTURE = (Path(__file__).resolve().parents[2] / "programs" / "lecture_lighting.vp").read_text()


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--vertices", type=int, default=1_000_000)
    parser.add_argument("--rounds", type=int, default=25)
    args = parser.parse_args(argv)
    n = args.vertices
    s = tetra_sphere(9)
    pos, nrm = np.resize(s.positions, (n, 3)), np.resize(s.normals, (n, 3))
    execute = get_executor("simd")
    threads = sorted({1, max(2, simd.default_threads())})
    runs = {}
    for policy in ("fast", "spec"):
        for power in (5.0, 32.0):
            for t in threads:
                constants = LectureLighting().constants()
                constants[38, 0] = power
                run = prepare(vpasm.parse(LECTURE), {"OPOS": pos, "NRML": nrm}, constants,
                              None, policy, options={"threads": t, "jit": "always"})
                run.options["out"] = {o: np.empty((n, 4), np.float32) for o in run.outputs}
                execute(run)  # compile, fault the pages in
                runs[(policy, power, t)] = run
    times: dict[tuple[str, float, int], list[float]] = {k: [] for k in runs}
    for _ in range(args.rounds):
        for key, run in runs.items():
            t0 = time.perf_counter()
            execute(run)
            times[key].append(time.perf_counter() - t0)
    print(f"\n## interleaved: power 32 against power 5 ({n:,} vertices, out= buffers, "
          f"medians of {args.rounds} alternating rounds)\n")
    print("| policy | threads | power 5 M/s | power 32 M/s | power-32 rate / power-5 rate |")
    print("|---|---|---|---|---|")
    for policy in ("fast", "spec"):
        for t in threads:
            p5 = statistics.median(times[(policy, 5.0, t)])
            p32 = statistics.median(times[(policy, 32.0, t)])
            print(f"| {policy} | {t} | {n / p5 / 1e6:.0f} | {n / p32 / 1e6:.0f} | "
                  f"{p5 / p32:.2f} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
