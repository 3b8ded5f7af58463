"""Benchmarks (pytest-benchmark): the lecture's lighting program over the SphereShading sphere,
per backend and numerics policy, at N = 1e4, 1e6 and 4e6 vertices; plus the extra memory a
4e6-vertex run needs beyond its inputs and outputs. Run with ``make bench``; never part of the
unit test run (no timed assertions there)."""

from __future__ import annotations

import json
import subprocess
import sys
from functools import cache
from pathlib import Path

import numpy as np
import pytest

import vpasm
from vpasm.backends import get_executor
from vpasm.lighting import LectureLighting
from vpasm.meshes import tetra_sphere
from vpasm.runtime import prepare

LECTURE = (Path(__file__).resolve().parents[2] / "programs" / "lecture_lighting.vp").read_text()


@cache
def sphere_inputs(n: int) -> tuple[np.ndarray, np.ndarray]:
    """n vertices of the depth-9 sphere (3.1M vertices), repeated as needed."""
    s = tetra_sphere(9)
    return np.resize(s.positions, (n, 3)), np.resize(s.normals, (n, 3))


def inputs(n: int, numerics: str, **options: object):  # type: ignore[no-untyped-def]
    pos, nrm = sphere_inputs(n)
    return prepare(vpasm.parse(LECTURE), {"OPOS": pos, "NRML": nrm},
                   LectureLighting().constants(), None, numerics, options=options)


CASES = [
    ("simd", "fast", 1), ("simd", "fast", 2), ("simd", "spec", 1), ("simd", "spec", 2),
    ("simd", "exact", 2), ("gl", "fast", 1), ("gl", "spec", 1), ("reference", "fast", 1),
    ("reference", "spec", 1),
]


@pytest.mark.parametrize("n", [10_000, 1_000_000, 4_000_000], ids=["1e4", "1e6", "4e6"])
@pytest.mark.parametrize(("backend", "numerics", "threads"), CASES,
                         ids=[f"{b}-{m}-t{t}" for b, m, t in CASES])
def test_lighting(benchmark, backend: str, numerics: str, threads: int, n: int) -> None:  # type: ignore[no-untyped-def]
    if backend == "reference" and n > 1_000_000:
        pytest.skip("the reference executor is for reading, not for 4e6 vertices")
    run = inputs(n, numerics, threads=threads)
    execute = get_executor(backend)
    execute(run)  # warm up: compile the plan / the shader, fault the pages in
    rounds = 3 if n >= 1_000_000 else 10
    result = benchmark.pedantic(execute, args=(run,), rounds=rounds, iterations=1)
    assert result[1].shape == (n, 4)
    benchmark.extra_info["vertices_per_second"] = n / benchmark.stats.stats.median


_RSS = """
import sys
import numpy as np
import vpasm
from vpasm.backends import get_executor
from vpasm.lighting import LectureLighting
from vpasm.runtime import prepare

def status(key):
    for line in open("/proc/self/status"):
        if line.startswith(key):
            return int(line.split()[1]) * 1024

rng = np.random.default_rng(0)
pos = rng.standard_normal(({n}, 3), dtype=np.float32)
pos /= np.linalg.norm(pos, axis=1, keepdims=True)
nrm = pos.copy()
run = prepare(vpasm.parse(open({program!r}).read()), {{"OPOS": pos, "NRML": nrm}},
              LectureLighting().constants(), None, {numerics!r}, options={{"threads": 2}})
execute = get_executor("simd")
execute(prepare(run.program, {{"OPOS": pos[:1000], "NRML": nrm[:1000]}},
                LectureLighting().constants(), None, {numerics!r}))  # imports, caches
with open("/proc/self/clear_refs", "w") as f:
    f.write("5")  # reset the peak (VmHWM) to the current RSS
base = status("VmRSS:")
out = execute(run)
peak = status("VmHWM:")
print(base, peak, sum(a.nbytes for a in out.values()), pos.nbytes + nrm.nbytes)
"""


@pytest.mark.parametrize("numerics", ["fast", "spec"])
def test_peak_memory_4e6(benchmark, numerics: str) -> None:  # type: ignore[no-untyped-def]
    """Peak RSS of a fresh process before and after a 4e6-vertex run: the growth is the
    outputs plus the chunk buffers, not a copy of the inputs."""
    n = 4_000_000
    program = str(Path(__file__).resolve().parents[2] / "programs" / "lecture_lighting.vp")
    code = _RSS.format(n=n, numerics=numerics, program=program)

    def measure() -> tuple[int, ...]:
        res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                             check=True)
        return tuple(int(x) for x in res.stdout.split())

    base, peak, out, inp = benchmark.pedantic(measure, rounds=1, iterations=1)
    extra = peak - base - out
    benchmark.extra_info.update({"rss_before_mib": base / 2**20, "peak_mib": peak / 2**20,
                                 "inputs_mib": inp / 2**20, "outputs_mib": out / 2**20,
                                 "extra_mib": extra / 2**20})
    print(json.dumps(benchmark.extra_info))
    assert extra < inp / 4, "a run must not copy its inputs"
