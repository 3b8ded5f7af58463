"""Print a Markdown summary of a pytest-benchmark JSON file written by bench_lighting.py
(``make bench`` writes out/bench.json and runs this after it):

    python tests/bench/summary.py out/bench.json

Every timed case (median, million vertices per second), then the ratios worth reading:
fused-fast on 2 threads against the GL shader, LIT at power 32 against power 5, the spec and
exact kernels, the thread scaling; then the memory and first-run (compile) figures. Cases not
in the file (a ``-k`` subset) are left out. Not a test module (pytest collects test_*.py)."""

from __future__ import annotations

import json
import sys
from collections.abc import Iterable
from typing import Any

SIZES = {10_000: "1e4", 1_000_000: "1e6", 4_000_000: "4e6"}


def _table(header: Iterable[str], rows: list[list[str]]) -> str:
    header = list(header)
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines)


def _mvs(b: dict[str, Any]) -> float | None:
    v = b["extra_info"].get("vertices_per_second")
    return None if v is None else v / 1e6


def _fmt(x: float | None, spec: str = ".1f") -> str:
    return "–" if x is None else format(x, spec)


def summary(data: dict[str, Any]) -> str:
    benches: list[dict[str, Any]] = data["benchmarks"]
    by_test: dict[str, list[dict[str, Any]]] = {}
    for b in benches:
        by_test.setdefault(b["name"].split("[")[0], []).append(b)
    out: list[str] = []

    timed = [b for b in benches if "vertices_per_second" in b["extra_info"]]
    if timed:
        out += ["## Cases", "", _table(["case", "median ms", "M vertices/s"], [
            [b["name"], f"{b['stats']['median'] * 1e3:.2f}", _fmt(_mvs(b))] for b in timed]), ""]

    lighting = {(p["backend"], p["tier"], p["numerics"], p["threads"], p["variant"], p["n"]): b
                for b in by_test.get("test_lighting", []) for p in [b["params"]]}

    def lit(backend: str, tier: str, numerics: str, threads: int, variant: str,
            n: int) -> float | None:
        b = lighting.get((backend, tier, numerics, threads, variant, n))
        return None if b is None else _mvs(b)

    rows = []
    for n, label in SIZES.items():
        fused, gl = lit("simd", "fused", "fast", 2, "", n), lit("gl", "", "fast", 1, "", n)
        numpy = lit("simd", "numpy", "fast", 2, "", n)
        if fused is not None and (gl is not None or numpy is not None):
            rows.append([label, _fmt(fused), _fmt(gl), _fmt(fused / gl if gl else None, ".2f"),
                         _fmt(numpy), _fmt(fused / numpy if numpy else None, ".2f")])
    if rows:
        out += ["## fused fast (2 threads) against the GL shader and the NumPy tier", "",
                _table(["N", "fused-fast-t2 M/s", "gl-fast M/s", "fused / gl", "numpy-fast-t2 M/s",
                        "fused / numpy"], rows), ""]

    rows = []
    for numerics in ("fast", "spec", "exact"):
        for n, label in SIZES.items():
            cells = [lit("simd", "fused", numerics, t, v, n)
                     for t, v in ((1, ""), (2, ""), (2, "out"), (1, "sw"), (2, "sw"))]
            cells.append(lit("simd", "numpy", numerics, 2, "", n))
            if any(c is not None for c in cells):
                rows.append([numerics, label, *(_fmt(c) for c in cells)])
    if rows:
        out += ["## fused kernels per policy (M vertices/s)", "",
                _table(["policy", "N", "t1", "t2", "t2 out=", "software RZ t1", "software RZ t2",
                        "numpy t2"], rows), ""]

    power = {(p["tier"], p["numerics"], p["power"], p["threads"]): b
             for b in by_test.get("test_lighting_power_32", []) for p in [b["params"]]}
    rows = []
    for (tier, numerics, pw, threads), b32 in sorted(power.items()):
        b5 = power.get((tier, numerics, 5.0, threads))
        if pw != 32.0 or b5 is None:
            continue
        rows.append([f"{tier}-{numerics}-t{threads}", _fmt(_mvs(b5)), _fmt(_mvs(b32)),
                     f"{b32['stats']['median'] / b5['stats']['median']:.2f}"])
    if rows:
        out += ["## LIT power 32 (exp2/log2) against power 5 (multiplied out), 1e6 vertices", "",
                _table(["case", "p5 M/s", "p32 M/s", "time p32 / p5"], rows), ""]

    scaling = {(b["params"]["numerics"], b["params"]["threads"]): b
               for b in by_test.get("test_thread_scaling", [])}
    rows = []
    for (numerics, threads), b in sorted(scaling.items()):
        one = scaling.get((numerics, 1))
        rows.append([f"fused-{numerics}", str(threads), _fmt(_mvs(b)),
                     _fmt(one["stats"]["median"] / b["stats"]["median"] if one else None, ".2f")])
    if rows:
        out += ["## thread scaling (fused, 1e6 vertices, out= buffers)", "",
                _table(["case", "threads", "M/s", "speed-up over 1 thread"], rows), ""]

    rows = []
    for b in by_test.get("test_peak_memory", []):
        e = b["extra_info"]
        rows.append([b["param"], *(f"{e[k]:.1f}" for k in ("inputs_mib", "outputs_mib",
                                                           "chunk_buffers_mib")),
                     f"{e['extra_1e6_mib']:.2f}", f"{e['extra_mib']:.2f}", f"{e['peak_mib']:.0f}"])
    if rows:
        out += ["## peak memory, 4e6 vertices, 2 threads (MiB)", "",
                _table(["case", "inputs", "outputs", "chunk buffers", "extra at 1e6",
                        "extra at 4e6", "peak RSS"], rows), ""]

    rows = [[b["param"], f"{e['numba_import_s']:.2f}", f"{e['cold_compile_s']:.2f}",
             f"{e['disk_cache_load_s']:.2f}"]
            for b in by_test.get("test_kernel_compile_seconds", []) for e in [b["extra_info"]]]
    if rows:
        out += ["## first fused run in a fresh process (seconds)", "",
                _table(["policy", "numba import", "cold compile", "disk-cache load"], rows), ""]
    return "\n".join(out)


def main(argv: list[str]) -> int:
    path = argv[1] if len(argv) > 1 else "out/bench.json"
    with open(path, encoding="utf-8") as f:
        print(summary(json.load(f)))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
