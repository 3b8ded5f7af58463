"""Interleaved timings of the compiled tier against the memory bound (issue 22), run by
``make bench`` after the pytest-benchmark suite.

Every configuration runs once per round, round after round, so a noisy shared machine slows
them alike; the medians and their ratios are what to read (and, where other work on the
machine stretches the medians, the best rounds'). Printed:

* the lecture program at specular power 5 under every policy, on one and on all threads, into
  reused ``out=`` buffers, as a fraction of a NumPy copy of the same bytes (the attributes the
  kernel reads plus the outputs it writes, per vertex), the copy timed in the same rounds on
  the same thread count;
* the same at power 32 (LIT's power through vpasm's exp2/log2 instead of multiplied out), as a
  ratio to power 5;
* compiled nv2a against compiled spec (issue 23's target: at least half of spec's rate);
* the cost per instruction per vertex, one thread: a body of generated programs of 5 to 128
  instructions (a mix like real vertex programs'), each timed in the same rounds; the cost is
  the slope of time per vertex against the instruction count (what one more instruction
  costs; the intercept is the loads and stores), and, per length, time / instructions.
"""

from __future__ import annotations

import argparse
import random
import statistics
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

import vpasm
from vpasm.scene.layouts import LectureLighting
from vpasm.scene.meshes import tetra_sphere
from vpasm.sim import policies
from vpasm.sim.backends import RunInputs, get_executor, parallel, simd
from vpasm.sim.runtime import prepare

LECTURE = (Path(__file__).resolve().parents[2] / "programs" / "lecture_lighting.vp").read_text()
LENGTHS = (5, 8, 16, 32, 64, 128)
#: The generated programs' mix of opcodes (weights), like the shipped programs': transforms
#: and lighting are mostly DP4/DP3/MAD/MUL.
MIX = {"DP4": 6, "DP3": 5, "MAD": 6, "MUL": 4, "ADD": 3, "MIN": 1, "MAX": 2, "SLT": 1,
       "SGE": 1, "RSQ": 1, "RCP": 1, "MOV": 1, "DST": 1, "LIT": 1}
_ARITY = {"DP4": 2, "DP3": 2, "MAD": 3, "MUL": 2, "ADD": 2, "MIN": 2, "MAX": 2, "SLT": 2,
          "SGE": 2, "RSQ": 1, "RCP": 1, "MOV": 1, "DST": 2, "LIT": 1}
_SCALAR = {"RSQ", "RCP"}


#: Opcodes whose second operand is a program parameter (a transform's row, a scale), as in
#: real programs; the others combine the two results before them.
_WITH_PARAMETER = {"DP4", "DP3", "MUL"}


def program(length: int, seed: int = 22) -> str:
    """A program of ``length`` instructions whose every result reaches an output (each one
    reads the one before it), so the plan's dead-code elimination keeps all of them. With
    parameters of magnitude 1/4..1/2 (`parameters`) its values stay in range: no chain of
    products runs into the denormals, which would time the CPU's microcode, not vpasm."""
    rng = random.Random(seed * 1000 + length)
    ops, weights = list(MIX), list(MIX.values())
    lines = ["!!VP1.0", "MOV R0, v[OPOS];", "MOV R1, v[NRML];"]
    for i in range(2, length - 1):
        op = rng.choices(ops, weights)[0]
        prev = [f"R{(i - 1) % 8}", f"R{(i - 2) % 8}"]
        param = f"c[{rng.randrange(8)}]"
        if op in _SCALAR:
            args = [prev[0] + ".w"]
        elif op == "MAD":
            args = [prev[0], param, prev[1]]
        elif op in _WITH_PARAMETER:
            args = [prev[0], param]
        else:
            args = prev[: _ARITY[op]]
        lines.append(f"{op} R{i % 8}, {', '.join(args)};")
    last = f"R{(length - 2) % 8}"
    lines += [f"MOV o[HPOS], {last};", "END"]
    return "\n".join(lines)


def parameters(rng: np.random.Generator) -> np.ndarray:
    """The generated programs' c[]: magnitudes 1/4..1/2, either sign."""
    signs = rng.choice(np.array([-1.0, 1.0]), (96, 4))
    return (signs * rng.uniform(0.25, 0.5, (96, 4))).astype(np.float32)


def instructions(src: str) -> int:
    return sum(1 for ln in src.splitlines() if ln.strip().endswith(";"))


def copy_fn(nbytes: int, threads: int) -> Callable[[], None]:
    """A NumPy copy of ``nbytes`` into a reused buffer, in ``threads`` contiguous shares."""
    src = np.ones(nbytes, np.uint8)
    dst = np.empty_like(src)
    bounds = [nbytes * t // threads for t in range(threads + 1)]

    def share(t: int) -> None:
        np.copyto(dst[bounds[t]:bounds[t + 1]], src[bounds[t]:bounds[t + 1]])

    return lambda: (share(0) if threads == 1 else parallel(share, threads), None)[1]


def moved_bytes(run: RunInputs) -> int:
    """Bytes per vertex a run reads (its attributes) and writes (its outputs)."""
    attrs = sum(a.nbytes for a in run.attributes.values()) // run.n  # type: ignore[union-attr]
    outs = sum(o.nbytes for o in run.options["out"].values()) // run.n  # type: ignore[union-attr]
    return int(attrs + outs)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--vertices", type=int, default=1_000_000)
    parser.add_argument("--rounds", type=int, default=15)
    parser.add_argument("--program-vertices", type=int, default=200_000)
    parser.add_argument("--policies", default=",".join(policies.names()))
    args = parser.parse_args(argv)
    n = args.vertices
    names = [p for p in args.policies.split(",") if p]
    s = tetra_sphere(9)
    pos, nrm = np.resize(s.positions, (n, 3)), np.resize(s.normals, (n, 3))
    execute = get_executor("simd")
    threads = sorted({1, max(2, simd.default_threads())})

    def ready(src: str, attrs: dict[str, np.ndarray], constants: np.ndarray, policy: str,
              t: int) -> RunInputs:
        run = prepare(vpasm.parse(src), attrs, constants, None, policy,
                      options={"threads": t, "jit": "always"})
        dtype = policies.get(policy).dtype
        run.options["out"] = {o: np.empty((run.n, 4), dtype) for o in run.outputs}
        execute(run)  # compile, fault the pages in
        return run

    jobs: dict[tuple, Callable[[], object]] = {}
    moved: dict[str, int] = {}
    for policy in names:
        for power in (5.0, 32.0):
            for t in threads:
                constants = LectureLighting().constants()
                constants[38, 0] = power
                run = ready(LECTURE, {"OPOS": pos, "NRML": nrm}, constants, policy, t)
                moved[policy] = moved_bytes(run)
                jobs[("lecture", policy, power, t)] = (lambda r=run: execute(r))
    for b in sorted(set(moved.values())):
        for t in threads:
            jobs[("copy", b, t)] = copy_fn(b * n, t)
    m = args.program_vertices
    rng = np.random.default_rng(22)
    pattrs = {"OPOS": rng.uniform(-1, 1, (m, 4)).astype(np.float32),
              "NRML": rng.uniform(-1, 1, (m, 4)).astype(np.float32)}
    pconst = parameters(rng)
    counts: dict[int, int] = {}
    for length in LENGTHS:
        src = program(length)
        counts[length] = instructions(src)
        for policy in names:
            run = ready(src, pattrs, pconst, policy, 1)
            jobs[("program", policy, length)] = (lambda r=run: execute(r))

    times: dict[tuple, list[float]] = {k: [] for k in jobs}
    for _ in range(args.rounds):
        for key, job in jobs.items():
            t0 = time.perf_counter()
            job()
            times[key].append(time.perf_counter() - t0)
    med = {k: statistics.median(v) for k, v in times.items()}
    best = {k: min(v) for k, v in times.items()}

    def rate(key: tuple, of: dict[tuple, float] = med) -> float:
        return n / of[key] / 1e6

    print(f"\n## the lecture program against a NumPy copy of the same bytes ({n:,} vertices, "
          f"out= buffers, medians of {args.rounds} interleaved rounds)\n")
    print("| policy | bytes/vertex | threads | M vertices/s | copy M vertices/s | "
          "fraction of copy | fraction, best rounds |")
    print("|---|---|---|---|---|---|---|")
    for policy in names:
        for t in threads:
            key, copy = ("lecture", policy, 5.0, t), ("copy", moved[policy], t)
            r, c = rate(key), rate(copy)
            fb = rate(key, best) / rate(copy, best)
            print(f"| {policy} | {moved[policy]} | {t} | {r:.0f} | {c:.0f} | {r / c:.2f} | "
                  f"{fb:.2f} |")
    print("\n## LIT at specular power 32 against power 5 (vpasm's exp2/log2 against the power "
          "multiplied out)\n")
    print("| policy | threads | power 5 M/s | power 32 M/s | power-32 rate / power-5 rate | "
          "the same, best rounds |")
    print("|---|---|---|---|---|---|")
    for policy in names:
        for t in threads:
            k5, k32 = ("lecture", policy, 5.0, t), ("lecture", policy, 32.0, t)
            p5, p32 = rate(k5), rate(k32)
            print(f"| {policy} | {t} | {p5:.0f} | {p32:.0f} | {p32 / p5:.2f} | "
                  f"{best[k5] / best[k32]:.2f} |")
    machine, spec = policies.machine(), policies.default()
    if machine in names and spec in names and machine != spec:
        print(f"\n## compiled {machine} against compiled {spec} (the lecture program)\n")
        print(f"| threads | {machine} M/s | {spec} M/s | {machine} / {spec} | "
              "the same, best rounds |")
        print("|---|---|---|---|---|")
        for t in threads:
            ka, kb = ("lecture", machine, 5.0, t), ("lecture", spec, 5.0, t)
            a, b = rate(ka), rate(kb)
            print(f"| {t} | {a:.0f} | {b:.0f} | {a / b:.2f} | {best[kb] / best[ka]:.2f} |")
    print(f"\n## cost per instruction per vertex, one thread ({m:,} vertices, generated "
          f"programs of {LENGTHS[0]}..{LENGTHS[-1]} instructions)\n")
    print("| policy | slope ns/instruction | slope, best rounds | " + " | ".join(
        f"{counts[k]} instr. ns/instr." for k in LENGTHS) + " |")
    print("|---|---|---|" + "---|" * len(LENGTHS))
    xs = np.array([counts[k] for k in LENGTHS], float)
    for policy in names:
        per_vertex = np.array([med[("program", policy, k)] / m * 1e9 for k in LENGTHS])
        slope = float(np.polyfit(xs, per_vertex, 1)[0])
        fastest = np.array([best[("program", policy, k)] / m * 1e9 for k in LENGTHS])
        slope_best = float(np.polyfit(xs, fastest, 1)[0])
        print(f"| {policy} | {slope:.2f} | {slope_best:.2f} | " + " | ".join(
            f"{v / x:.2f}" for v, x in zip(per_vertex, xs, strict=True)) + " |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
