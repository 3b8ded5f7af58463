"""A new process's one-off cost (issue 27 item 10): ``import vpasm`` and then a first ``spec``
run of the lecture program over 1000 vertices, each in a fresh interpreter, timed and with its
peak RSS; the median of ``--rounds`` processes (a shared machine's noise hits them alike). Also
which heavy modules the run brought in (numba, scipy and llvmlite are most of the memory)."""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys

CHILD = r"""
import json, resource, sys, time
t0 = time.perf_counter()
import vpasm
t1 = time.perf_counter()
import numpy as np
from vpasm.scene.layouts import LectureLighting
from vpasm._io import shipped
src = shipped("programs", "lecture_lighting.vp").read_text()
rng = np.random.default_rng(0)
attrs = {"OPOS": rng.normal(size=(1000, 4)).astype(np.float32),
         "NRML": rng.normal(size=(1000, 3)).astype(np.float32)}
t2 = time.perf_counter()
vpasm.run(src, attrs, LectureLighting().constants(), numerics="spec")
t3 = time.perf_counter()
print(json.dumps({"import_ms": (t1 - t0) * 1e3, "first_run_ms": (t3 - t2) * 1e3,
                  "total_ms": (t1 - t0 + t3 - t2) * 1e3,
                  "rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
                  "heavy": [m for m in ("numba", "llvmlite", "scipy") if m in sys.modules]}))
"""


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--rounds", type=int, default=7)
    args = parser.parse_args(argv)
    rows = [json.loads(subprocess.run([sys.executable, "-c", CHILD], check=True,
                                      capture_output=True, text=True).stdout)
            for _ in range(args.rounds)]
    for key in ("import_ms", "first_run_ms", "total_ms", "rss_mb"):
        print(f"{key:13s} median {statistics.median(r[key] for r in rows):8.1f}  "
              f"(min {min(r[key] for r in rows):.1f}, max {max(r[key] for r in rows):.1f})")
    print("heavy modules loaded:", ", ".join(rows[0]["heavy"]) or "none")
    return 0


if __name__ == "__main__":
    sys.exit(main())
