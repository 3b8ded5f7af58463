"""Two revisions of vpasm side by side: ``python tests/bench/compare_revisions.py REV_A REV_B``.

Each revision is checked out in a temporary git worktree; a child process per revision and
round runs the lecture program over 1e6 vertices under each policy and tier (median of 7 runs
after a warm-up, through the public API only, so any two layouts compare) and the rounds
alternate A, B, B, A, ... so that the machine's drift falls on both. Prints the medians over the
rounds, the median of the rounds' paired ratios and their spread: the before/after table for a
change that must not cost speed (``REV REV`` shows the machine's noise).
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]

CHILD = """
import json, statistics, sys, time
import numpy as np
import vpasm
src = open(sys.argv[1]).read()
rng = np.random.default_rng(1)
n = 1_000_000
pos = rng.normal(size=(n, 3)).astype(np.float32)
nrm = (pos / np.linalg.norm(pos, axis=1, keepdims=True)).astype(np.float32)
consts = np.zeros((96, 4))
consts[0:4] = np.eye(4)
consts[4:7, :3] = np.eye(3)
consts[32] = (0.577, 0.577, 0.577, 0)
consts[33] = (0.0, 0.0, 1.0, 0)
consts[35] = (0.7, 0.25, 0, 0)
consts[36] = (0.7, 0.7, 0.7, 1)
consts[38] = (5.0, 0, 0, 0)
configs = []
for pol in ("spec", "fast", "exact"):
    configs += [(f"compiled {pol} x1", pol, "simd", n, {"jit": "always", "threads": 1}),
                (f"compiled {pol} x2", pol, "simd", n, {"jit": "always", "threads": 2}),
                (f"numpy {pol} x1", pol, "simd", n, {"jit": "never", "threads": 1})]
configs += [("reference spec", "spec", "reference", 100_000, {})]
out = {}
for name, pol, backend, m, opts in configs:
    a = {"OPOS": pos[:m], "NRML": nrm[:m]}
    vpasm.run(src, a, consts, ["HPOS", "COL0"], pol, backend, m, **opts)
    ts = []
    for _ in range(7):
        t0 = time.perf_counter()
        vpasm.run(src, a, consts, ["HPOS", "COL0"], pol, backend, m, **opts)
        ts.append(time.perf_counter() - t0)
    out[name] = m / statistics.median(ts) / 1e6
print(json.dumps(out))
"""


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("before")
    ap.add_argument("after")
    ap.add_argument("--rounds", type=int, default=4)
    args = ap.parse_args()
    program = ROOT / "programs" / "lecture_lighting.vp"
    with tempfile.TemporaryDirectory() as tmp:
        trees = {}
        for label, rev in (("before", args.before), ("after", args.after)):
            path = Path(tmp) / label
            subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "-q", "--detach",
                            str(path), rev], check=True)
            trees[label] = path
        try:
            results: dict[str, list[dict[str, float]]] = {k: [] for k in trees}
            for r in range(args.rounds):
                order = list(trees.items()) if r % 2 == 0 else list(trees.items())[::-1]
                for label, path in order:
                    out = subprocess.run([sys.executable, "-c", CHILD, str(program)], cwd=path,
                                         capture_output=True, text=True, check=True)
                    results[label].append(json.loads(out.stdout.strip().splitlines()[-1]))
        finally:
            for path in trees.values():
                subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force",
                                str(path)], check=False)
    # A round runs both revisions back to back, so its ratio is a paired measurement; the
    # spread of those ratios over the rounds is the noise a verdict must exceed (run a
    # revision against itself to see this machine's).
    print(f"{'M vertices/s (median of ' + str(args.rounds) + ' rounds)':40} "
          f"{args.before[:10]:>10} {args.after[:10]:>10} {'ratio':>6} {'rounds lo-hi':>12}")
    for cfg in results["before"][0]:
        b = statistics.median(x[cfg] for x in results["before"])
        a = statistics.median(x[cfg] for x in results["after"])
        paired = [y[cfg] / x[cfg] for x, y in zip(results["before"], results["after"],
                                                  strict=True)]
        print(f"{cfg:40} {b:10.1f} {a:10.1f} {statistics.median(paired):6.2f} "
              f"{min(paired):6.2f}-{max(paired):<5.2f}")

if __name__ == "__main__":
    main()
