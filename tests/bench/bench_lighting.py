"""Benchmarks (pytest-benchmark): the lecture's lighting program over the SphereShading sphere,
per backend, simd tier and numerics policy, at N = 1e4, 1e6 and 4e6 vertices; LIT at specular
power 32 against power 5; the fused tier's scaling with the thread count; the extra memory a
4e6-vertex run needs beyond its inputs and outputs; and what the first fused run costs in a
fresh process. Run with ``make bench`` (which then prints tests/bench/summary.py's table of
out/bench.json); never part of the unit test run (no timed assertions there)."""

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
from vpasm.scene.layouts import LectureLighting
from vpasm.scene.meshes import tetra_sphere
from vpasm.sim.backends import RunInputs, fused, get_executor, simd
from vpasm.sim.runtime import prepare

PROGRAM = Path(__file__).resolve().parents[2] / "programs" / "lecture_lighting.vp"
LECTURE = PROGRAM.read_text()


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


def give_out_buffers(run: RunInputs) -> None:
    """Frame after frame: the run writes into these output arrays (``out=``), allocated once
    here, outside the timed function, so only the warm-up run pays their page faults."""
    dtype = np.float64 if run.numerics == "exact" else np.float32
    run.options["out"] = {o: np.empty((run.n, 4), dtype) for o in run.outputs}


def assert_lowers(run: RunInputs) -> None:
    assert fused.lower(simd.compiled(run), run) is not None, "the plan did not lower"


#: (backend, numerics, threads, the simd executor's tier, variant). "fused" is the compiled
#: kernel (jit="always"; every policy lowers), "numpy" the NumPy plan (jit="never"). Variants:
#: "sw", spec's round-toward-zero emulated in software (hardware_rounding=False, same bits);
#: "out", the outputs written into caller-given buffers (a renderer's frame after frame).
CASES = [
    *(("simd", p, t, tier, "") for tier in ("fused", "numpy") for p in ("fast", "spec", "exact")
      for t in (1, 2)),
    ("simd", "spec", 1, "fused", "sw"), ("simd", "spec", 2, "fused", "sw"),
    ("simd", "fast", 2, "fused", "out"), ("simd", "spec", 2, "fused", "out"),
    ("simd", "exact", 2, "fused", "out"),
    ("gl", "fast", 1, "", ""), ("gl", "spec", 1, "", ""),
    ("reference", "fast", 1, "", ""), ("reference", "spec", 1, "", ""),
]
JIT = {"fused": "always", "numpy": "never"}


def case_id(backend: str, numerics: str, threads: int, tier: str, variant: str) -> str:
    """e.g. simd-fused-spec-t2, simd-fused-spec-sw-t1, simd-fused-fast-t2-out, gl-fast-t1."""
    sw = "sw" if variant == "sw" else ""
    out = "out" if variant == "out" else ""
    return "-".join(x for x in (backend, tier, numerics, sw, f"t{threads}", out) if x)


@pytest.mark.parametrize("n", [10_000, 1_000_000, 4_000_000], ids=["1e4", "1e6", "4e6"])
@pytest.mark.parametrize(("backend", "numerics", "threads", "tier", "variant"), CASES,
                         ids=[case_id(*c) for c in CASES])
def test_lighting(benchmark, backend: str, numerics: str, threads: int, tier: str,  # type: ignore[no-untyped-def]
                  variant: str, n: int) -> None:
    if backend == "reference" and n > 1_000_000:
        pytest.skip("the reference executor is for reading, not for 4e6 vertices")
    options: dict[str, object] = {"threads": threads}
    if tier:
        options["jit"] = JIT[tier]
    if variant == "sw":
        options["hardware_rounding"] = False
    run = inputs(n, numerics, **options)
    if variant == "out":
        give_out_buffers(run)
    if tier == "fused":
        assert_lowers(run)
    execute = get_executor(backend)
    execute(run)  # warm up: compile the plan / the kernel / the shader, fault the pages in
    # Medians of many rounds: this project's VMs are shared and noisy. The slow executors
    # (reference, NumPy exact) keep fewer.
    slow = backend == "reference" or (tier == "numpy" and numerics == "exact")
    rounds = (3 if slow else 11) if n >= 1_000_000 else 21
    result = benchmark.pedantic(execute, args=(run,), rounds=rounds, iterations=1)
    assert result[1].shape == (n, 4)
    if variant == "out":
        assert result[1] is run.options["out"][1], "the run did not write into out="  # type: ignore[index]
    benchmark.extra_info["vertices_per_second"] = n / benchmark.stats.stats.median


#: (tier, numerics, specular power, threads), power 32 beside power 5 so that one run measures
#: what the power costs.
POWER_CASES = [(tier, p, power, t) for tier in ("fused", "numpy") for p in ("fast", "spec")
               for power in (5.0, 32.0) for t in (1, 2)]


@pytest.mark.parametrize(("tier", "numerics", "power", "threads"), POWER_CASES,
                         ids=[f"{tier}-{p}-p{power:g}-t{t}" for tier, p, power, t in POWER_CASES])
def test_lighting_power_32(benchmark, tier: str, numerics: str, power: float,  # type: ignore[no-untyped-def]
                           threads: int) -> None:
    """The lecture program at 1e6 vertices with specular power 32 and, beside it, its own
    power 5. An integer power up to vpasm.sim.numerics.INT_POWER_MAX (16) is multiplied out; 32 is
    not, so LIT's power takes vpasm's own exp2/log2 (vpasm.sim.fmath) -- inside the kernel on the
    fused tier, as NumPy steps on the NumPy tier."""
    n = 1_000_000
    run = inputs(n, numerics, power=power, threads=threads, jit=JIT[tier])
    if tier == "fused":
        assert_lowers(run)
    execute = get_executor("simd")
    execute(run)
    result = benchmark.pedantic(execute, args=(run,), rounds=11, iterations=1)
    assert result[1].shape == (n, 4)
    benchmark.extra_info.update({"power": power, "threads": threads,
                                 "vertices_per_second": n / benchmark.stats.stats.median})


#: 1 .. every CPU this process may use (at least 2).
THREADS = list(range(1, max(2, simd.default_threads()) + 1))
SCALING = [(p, t) for p in ("fast", "spec") for t in THREADS]


@pytest.mark.parametrize(("numerics", "threads"), SCALING,
                         ids=[f"fused-{p}-t{t}" for p, t in SCALING])
def test_thread_scaling(benchmark, numerics: str, threads: int) -> None:  # type: ignore[no-untyped-def]
    """The fused tier at 1e6 vertices on 1 .. default_threads() threads, writing into out=
    buffers (so the outputs' page faults, which do not scale, stay out of the timing)."""
    n = 1_000_000
    run = inputs(n, numerics, threads=threads, jit="always")
    give_out_buffers(run)
    assert_lowers(run)
    execute = get_executor("simd")
    execute(run)
    result = benchmark.pedantic(execute, args=(run,), rounds=11, iterations=1)
    assert result[1].shape == (n, 4)
    benchmark.extra_info.update({"threads": threads,
                                 "vertices_per_second": n / benchmark.stats.stats.median})


_RSS = """
import sys
import numpy as np
import vpasm
from vpasm.sim.backends import fused, get_executor, simd
from vpasm.scene.layouts import LectureLighting
from vpasm.sim.runtime import prepare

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
itemsize = np.dtype(plan.numerics.dtype).itemsize
buffers = 0 if fused_tier else 2 * simd.DEFAULT_CHUNK[2] * plan.nslots * itemsize
print(base, peak, sum(a.nbytes for a in out.values()), pos.nbytes + nrm.nbytes, buffers)
"""

MEMORY_CASES = [("fast", "always"), ("spec", "always"), ("exact", "always"), ("fast", "never"),
                ("spec", "never")]


@pytest.mark.parametrize(("numerics", "jit"), MEMORY_CASES,
                         ids=[f"{p}-{'fused' if j == 'always' else 'numpy'}"
                              for p, j in MEMORY_CASES])
def test_peak_memory(benchmark, numerics: str, jit: str) -> None:  # type: ignore[no-untyped-def]
    """Peak RSS of a fresh process before and after a run of 1e6 and of 4e6 vertices: beyond
    the outputs, the growth is the chunk buffers and the temporaries of one step on the NumPy
    tier, a small scratch per call (tens of KiB) on the fused tier, so it does not grow with
    the vertex count, and is never a copy of the inputs."""

    def measure(n: int) -> tuple[int, ...]:
        code = _RSS.format(n=n, numerics=numerics, program=str(PROGRAM), jit=jit)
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
from vpasm.sim.backends import simd
from vpasm.scene.layouts import LectureLighting
from vpasm.sim.runtime import prepare
pos = np.ones((1000, 3), np.float32)
run = prepare(vpasm.parse(open({program!r}).read()), {{"OPOS": pos, "NRML": pos}},
              LectureLighting().constants(), None, {numerics!r}, options={{"jit": "always"}})
t2 = time.perf_counter()
simd.execute(run)
t3 = time.perf_counter()
print(t1 - t0, t3 - t2)
"""


@pytest.mark.parametrize("numerics", ["fast", "spec"])
def test_kernel_compile_seconds(benchmark, tmp_path: Path, numerics: str) -> None:  # type: ignore[no-untyped-def]
    """What the fused tier's first run costs in a fresh process: numba's import, then the
    lecture kernel (fast, or spec on the CPU's round-toward-zero mode where it has one)
    compiled (empty disk cache) or loaded (from the disk cache)."""
    env = {**os.environ, "VPASM_CACHE_DIR": str(tmp_path)}
    code = _COMPILE.format(program=str(PROGRAM), numerics=numerics)

    def first_run() -> tuple[float, float]:
        res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                             check=True, env=env)
        a, b = res.stdout.split()
        return float(a), float(b)

    numba_import, cold = benchmark.pedantic(first_run, rounds=1, iterations=1)
    warm = [first_run()[1] for _ in range(3)]
    benchmark.extra_info.update({"numba_import_s": numba_import, "cold_compile_s": cold,
                                 "disk_cache_load_s": float(np.median(warm))})
    print(json.dumps(benchmark.extra_info))
    assert np.median(warm) < cold, "the disk cache saved nothing"
