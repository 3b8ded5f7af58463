"""Benchmarks (pytest-benchmark): the lecture's lighting program over the SphereShading sphere,
per backend and numerics policy, at N = 1e4, 1e6 and 4e6 vertices; plus the extra memory a
4e6-vertex run needs beyond its inputs and outputs. Run with ``make bench``; never part of the
unit test run (no timed assertions there)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from functools import cache
from pathlib import Path

import numpy as np
import pytest

import vpasm
from vpasm.backends import fused, get_executor, simd
from vpasm.lighting import LectureLighting
from vpasm.meshes import tetra_sphere
from vpasm.runtime import prepare

LECTURE = (Path(__file__).resolve().parents[2] / "programs" / "lecture_lighting.vp").read_text()


@cache
def sphere_inputs(n: int) -> tuple[np.ndarray, np.ndarray]:
    """n vertices of the depth-9 sphere (3.1M vertices), repeated as needed."""
    s = tetra_sphere(9)
    return np.resize(s.positions, (n, 3)), np.resize(s.normals, (n, 3))


def inputs(n: int, numerics: str, power: float | None = None, **options: object):  # type: ignore[no-untyped-def]
    pos, nrm = sphere_inputs(n)
    constants = LectureLighting().constants()
    if power is not None:
        constants[38, 0] = power
    return prepare(vpasm.parse(LECTURE), {"OPOS": pos, "NRML": nrm}, constants, None,
                   numerics, options=options)


#: (backend, numerics, threads, the simd executor's tier). "fused" is the compiled kernel
#: (jit="always"; only fast lowers), "numpy" the NumPy plan (jit="never").
CASES = [
    ("simd", "fast", 1, "fused"), ("simd", "fast", 2, "fused"),
    ("simd", "fast", 1, "numpy"), ("simd", "fast", 2, "numpy"),
    ("simd", "spec", 1, "numpy"), ("simd", "spec", 2, "numpy"), ("simd", "exact", 2, "numpy"),
    ("gl", "fast", 1, ""), ("gl", "spec", 1, ""), ("reference", "fast", 1, ""),
    ("reference", "spec", 1, ""),
]
JIT = {"fused": "always", "numpy": "never"}


def case_id(backend: str, numerics: str, threads: int, tier: str) -> str:
    return "-".join(x for x in (backend, tier, numerics, f"t{threads}") if x)


@pytest.mark.parametrize("n", [10_000, 1_000_000, 4_000_000], ids=["1e4", "1e6", "4e6"])
@pytest.mark.parametrize(("backend", "numerics", "threads", "tier"), CASES,
                         ids=[case_id(*c) for c in CASES])
def test_lighting(benchmark, backend: str, numerics: str, threads: int, tier: str,  # type: ignore[no-untyped-def]
                  n: int) -> None:
    if backend == "reference" and n > 1_000_000:
        pytest.skip("the reference executor is for reading, not for 4e6 vertices")
    options: dict[str, object] = {"threads": threads}
    if tier:
        options["jit"] = JIT[tier]
    run = inputs(n, numerics, **options)
    if tier == "fused":
        assert fused.lower(simd.compiled(run), run) is not None, "the plan did not lower"
    execute = get_executor(backend)
    execute(run)  # warm up: compile the plan / the kernel / the shader, fault the pages in
    rounds = 5 if n >= 1_000_000 else 10
    result = benchmark.pedantic(execute, args=(run,), rounds=rounds, iterations=1)
    assert result[1].shape == (n, 4)
    benchmark.extra_info["vertices_per_second"] = n / benchmark.stats.stats.median


@pytest.mark.parametrize(("tier", "threads"), [("fused", 1), ("fused", 2), ("numpy", 1),
                                               ("numpy", 2)],
                         ids=["fused-t1", "fused-t2", "numpy-t1", "numpy-t2"])
def test_lighting_power_32(benchmark, tier: str, threads: int) -> None:  # type: ignore[no-untyped-def]
    """The lecture program with specular power 32 at 1e6 vertices, fast: LIT's power then
    takes NumPy's float32 exp2/log2, so the fused tier runs the plan in segments (kernels
    around that NumPy step)."""
    n = 1_000_000
    run = inputs(n, "fast", power=32.0, threads=threads, jit=JIT[tier])
    plan = simd.compiled(run)
    if tier == "fused":
        assert fused.lower(plan, run) is None and fused.lower_segments(plan) is not None
    execute = get_executor("simd")
    execute(run)
    result = benchmark.pedantic(execute, args=(run,), rounds=5, iterations=1)
    assert result[1].shape == (n, 4)
    benchmark.extra_info["vertices_per_second"] = n / benchmark.stats.stats.median


_RSS = """
import sys
import numpy as np
import vpasm
from vpasm.backends import fused, get_executor, simd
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
options = {{"threads": 2, "jit": {jit!r}}}
run = prepare(vpasm.parse(open({program!r}).read()), {{"OPOS": pos, "NRML": nrm}},
              LectureLighting().constants(), None, {numerics!r}, options=options)
execute = get_executor("simd")
execute(prepare(run.program, {{"OPOS": pos[:1000], "NRML": nrm[:1000]}},
                LectureLighting().constants(), None, {numerics!r},
                options=options))  # imports, caches, compiles
with open("/proc/self/clear_refs", "w") as f:
    f.write("5")  # reset the peak (VmHWM) to the current RSS
base = status("VmRSS:")
out = execute(run)
peak = status("VmHWM:")
plan = simd.compiled(run)
fused_tier = {jit!r} == "always" and fused.lower(plan, run) is not None
buffers = 0 if fused_tier else 2 * simd.DEFAULT_CHUNK[2] * plan.nslots * 4
print(base, peak, sum(a.nbytes for a in out.values()), pos.nbytes + nrm.nbytes, buffers)
"""


@pytest.mark.parametrize(("numerics", "jit"), [("fast", "always"), ("fast", "never"),
                                               ("spec", "never")],
                         ids=["fast-fused", "fast-numpy", "spec-numpy"])
def test_peak_memory(benchmark, numerics: str, jit: str) -> None:  # type: ignore[no-untyped-def]
    """Peak RSS of a fresh process before and after a run of 1e6 and of 4e6 vertices: beyond
    the outputs, the growth is the chunk buffers (none on the fused tier) and the temporaries
    of one step, so it does not grow with the vertex count, and is never a copy of the
    inputs."""
    program = str(Path(__file__).resolve().parents[2] / "programs" / "lecture_lighting.vp")

    def measure(n: int) -> tuple[int, ...]:
        code = _RSS.format(n=n, numerics=numerics, program=program, jit=jit)
        res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                             check=True)
        return tuple(int(x) for x in res.stdout.split())

    small = measure(1_000_000)
    base, peak, out, inp, buffers = benchmark.pedantic(measure, args=(4_000_000,), rounds=1,
                                                       iterations=1)
    extra, extra_small = peak - base - out, small[1] - small[0] - small[2]
    benchmark.extra_info.update({"rss_before_mib": base / 2**20, "peak_mib": peak / 2**20,
                                 "inputs_mib": inp / 2**20, "outputs_mib": out / 2**20,
                                 "chunk_buffers_mib": buffers / 2**20,
                                 "extra_mib": extra / 2**20, "extra_1e6_mib": extra_small / 2**20})
    print(json.dumps(benchmark.extra_info))
    # One per-vertex float32 scratch column would add 11 MiB between 1e6 and 4e6 vertices;
    # a copy of the inputs, 69 MiB.
    assert extra - extra_small < 4 * 2**20, "extra memory grows with the vertex count"
    assert extra < inp / 2, "a run must not copy its inputs"


_COMPILE = """
import time
t0 = time.perf_counter()
import numba
t1 = time.perf_counter()
import numpy as np
import vpasm
from vpasm.backends import simd
from vpasm.lighting import LectureLighting
from vpasm.runtime import prepare
pos = np.ones((1000, 3), np.float32)
run = prepare(vpasm.parse(open({program!r}).read()), {{"OPOS": pos, "NRML": pos}},
              LectureLighting().constants(), None, "fast", options={{"jit": "always"}})
t2 = time.perf_counter()
simd.execute(run)
t3 = time.perf_counter()
print(t1 - t0, t3 - t2)
"""


def test_kernel_compile_seconds(benchmark, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    """What the fused tier's first run costs in a fresh process: numba's import, then the
    lecture kernel compiled (empty disk cache) or loaded (from the disk cache)."""
    program = str(Path(__file__).resolve().parents[2] / "programs" / "lecture_lighting.vp")
    env = {**os.environ, "VPASM_CACHE_DIR": str(tmp_path)}

    def first_run() -> tuple[float, float]:
        res = subprocess.run([sys.executable, "-c", _COMPILE.format(program=program)],
                             capture_output=True, text=True, check=True, env=env)
        a, b = res.stdout.split()
        return float(a), float(b)

    numba_import, cold = benchmark.pedantic(first_run, rounds=1, iterations=1)
    warm = [first_run()[1] for _ in range(3)]
    benchmark.extra_info.update({"numba_import_s": numba_import, "cold_compile_s": cold,
                                 "disk_cache_load_s": float(np.median(warm))})
    print(json.dumps(benchmark.extra_info))
    assert np.median(warm) < cold, "the disk cache saved nothing"
