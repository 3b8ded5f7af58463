"""No policy's bits depend on the CPU's SIMD dispatch: NumPy's, or the code LLVM emits for numba.

NumPy picks its SIMD loops per CPU at run time (on AVX-512 machines, for example, float32 and
float64 exp2/log2/power come from SVML-based loops that round differently from the loops used
elsewhere), and numba compiles vpasm's fused kernels and its own float math for the CPU it runs
on. vpasm promises that neither choice shows in any output bit, under any policy (``spec``,
``fast``, ``exact``), on any executor (``reference``; ``simd`` on the NumPy plan, ``jit="never"``,
and on the fused tier, ``jit="always"``).

This test proves it on the machine it runs on. It runs a fixed set of EXP/LOG/LIT/RCP/RSQ
programs (LIT with per-vertex powers and with constant integer and non-integer ones, the
lecture's lighting program with the non-integer specular power 32.5) over fixed inputs (normal,
log-uniform magnitudes up to 1e38, and the extreme values: +-0, denormals, +-FLT_MAX, +-Inf, NaN,
127.99, 128, -126.5, 200, powers of two, ...) in three fresh processes, each hashing every output
of every (program, policy, executor) case:

* ``native``: the machine as it is;
* ``numpy-no-avx512``: ``NPY_DISABLE_CPU_FEATURES`` turning off every AVX-512 target NumPy
  dispatches to and this CPU has (the process must report them off, so the comparison cannot
  pass because the variable was ignored); trivial on a CPU without AVX-512, which the test says;
* ``numba-generic``: ``NUMBA_CPU_NAME=generic``, so LLVM compiles every kernel for the baseline
  target (no AVX), in its own numba and vpasm caches.

Every case's hash must be the same in all three. The inputs are made once, here, and read by
every run, so only the dispatch differs between them.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from vpasm.scene.layouts import LectureLighting

ROOT = Path(__file__).resolve().parent.parent
PROGRAMS = ROOT / "programs"
N = 3000  # vertices per case
SEED = 20240611
F32 = np.finfo(np.float32)
# What the caller's environment must not bring into a run: CPU choices of its own.
SCRUBBED = ("NPY_DISABLE_CPU_FEATURES", "NPY_ENABLE_CPU_FEATURES", "NUMBA_CPU_NAME",
            "NUMBA_CPU_FEATURES", "NUMBA_DISABLE_JIT", "NUMBA_CACHE_DIR", "VPASM_CACHE_DIR")

# Run in each child process: `python -c RUNNER job.json result.json outputs.npz`. It imports the
# vpasm of the repository root (its working directory), runs every case of the job and writes
# {"hashes": {case: sha256}, ...} and every output array.
RUNNER = r"""
import hashlib, json, sys, warnings
import numpy as np
try:
    from numpy._core import _multiarray_umath as mu
except ImportError:
    from numpy.core import _multiarray_umath as mu
import numba
import vpasm
from vpasm.sim.backends import simd
from vpasm.sim.backends.fused import KernelWarning


def tier():
    # Best effort, for the report only: the tier the last simd run's plan took.
    try:
        fused = next(reversed(simd._PLANS.values())).fused
        return type(fused).__name__ if fused else "numpy"
    except Exception as e:
        return f"unknown ({type(e).__name__})"


warnings.simplefilter("error", KernelWarning)  # a fused kernel that falls back: a failure
job = json.load(open(sys.argv[1]))
data = np.load(job["data"])
executors = {"reference": ("reference", {}), "simd-numpy": ("simd", {"jit": "never"}),
             "simd-fused": ("simd", {"jit": "always"})}
hashes, arrays, tiers = {}, {}, {}
for case in job["cases"]:
    attrs = {int(k) if k.isdigit() else k: data[v] for k, v in case["attributes"].items()}
    consts = data[case["constants"]]
    for policy in ("spec", "fast", "exact"):
        for ex, (backend, options) in executors.items():
            key = f"{case['name']}/{policy}/{ex}"
            out = vpasm.run(case["source"], attributes=attrs, constants=consts,
                            numerics=policy, backend=backend, **options)
            if ex == "simd-fused":
                tiers[key] = tier()
            h = hashlib.sha256()
            for name in sorted(out):
                a = np.ascontiguousarray(out[name])
                h.update(f"{name}:{a.dtype.str}:{a.shape};".encode())
                h.update(a.tobytes())
                arrays[f"{key}/{name}"] = a
            hashes[key] = h.hexdigest()
np.savez(sys.argv[3], **arrays)
inputs = hashlib.sha256(b"".join(data[k].tobytes() for k in sorted(data.files))).hexdigest()
json.dump({"hashes": hashes, "tiers": tiers, "inputs": inputs, "vpasm": vpasm.__file__,
           "cpu_features": {k: bool(v) for k, v in mu.__cpu_features__.items()},
           "numba_cpu_name": numba.config.CPU_NAME,
           "numba_cpu_features": numba.config.CPU_FEATURES}, open(sys.argv[2], "w"))
"""

EXP_LOG = """!!VP1.0
EXP R0, v[3].x;
LOG R1, v[3].y;
EXP R2, v[4].z;
LOG R3, v[4].w;
MOV o[HPOS], R0;
MOV o[TEX0], R1;
MOV o[TEX1], R2;
MOV o[TEX2], R3;
END
"""

# LIT with the power per vertex: anything (v[3]), realistic lighting (v[5]: x > 0, y in
# [0, 1], w non-integer in [-130, 130]), integral powers (v[6]).
LIT_VERTEX = """!!VP1.0
LIT o[HPOS], v[3];
LIT o[COL0], v[5];
LIT o[TEX0], v[6];
END
"""

# LIT with the power a constant: non-integer 32.5 and -7.25, integers 5 and 16 (multiplied
# out), and constant base and power together (folded at compile time).
LIT_CONST = """!!VP1.0
MOV R0, v[5];
MOV R0.w, c[10].x;
LIT o[HPOS], R0;
MOV R1, v[5];
MOV R1.w, c[10].y;
LIT o[COL0], R1;
MOV R2, v[3];
MOV R2.w, c[10].z;
LIT o[TEX0], R2;
MOV R3, v[3];
MOV R3.w, c[10].w;
LIT o[TEX1], R3;
LIT o[TEX2], c[11];
LIT o[TEX3], c[12];
END
"""

RCP_RSQ = """!!VP1.0
RCP R0.x, v[3].x;
RSQ R0.y, v[3].y;
RCP R0.z, v[4].z;
RSQ R0.w, v[4].w;
MOV o[HPOS], R0;
END
"""

MIXED = """!!VP1.0
EXP R0, v[3].x;
LOG R1, v[3].y;
LIT R2, v[3];
RCP R3.x, v[3].z;
RSQ R3.y, v[3].w;
MUL R4, R0, R1;
ADD o[HPOS], R4, R2;
MOV o[TEX0], R3;
END
"""

# From the headers of programs/exp_macro.vp and programs/log_macro.vp.
EXP_MACRO_CONSTANTS = {10: (9.61597636e-03, -1.32823968e-03, 1.47491097e-04, -1.08635004e-05),
                       11: (1.00000000e+00, -6.93147182e-01, 2.40226462e-01, -5.55036440e-02)}
LOG_MACRO_CONSTANTS = {10: (2.41873696e-01, -1.37531206e-01, 5.20646796e-02, -9.31049418e-03),
                       11: (1.44268966e+00, -7.21165776e-01, 4.78684813e-01, -3.47305417e-01),
                       12: (1.0, 0.0, 0.0, 0.0)}


def _bits32(*patterns: int) -> list[float]:
    return [float(v) for v in np.array(patterns, dtype=np.uint32).view(np.float32)]


EXTREMES = np.array([
    0.0, -0.0, 1e-45, -1e-45, 1e-40, -1e-40, 5.9e-39, float(F32.tiny), -float(F32.tiny),
    float(F32.max), -float(F32.max), np.inf, -np.inf, np.nan, *_bits32(0xFFC00001, 0x7F800001),
    127.99, 127.99609375, 128.0, -128.0, -126.5, -126.0, -127.0, -149.0, -149.5, -150.0, 127.0,
    200.0, -200.0, 1.0, -1.0, 0.5, 2.0, 95.5, 1e30, -1e30, 1e38, 3.0e38, 0.999999, 1.000001,
], dtype=np.float32)


def _mixed(rng: np.random.Generator, n: int, k: int = 4) -> np.ndarray:
    """(n, k) float32: normal, log-uniform magnitudes (1e-45 to 1e38, either sign), EXP/LIT's
    interesting range [-150, 150] (integers, halves and anything), near 1, powers of two, and
    the extremes."""
    shape = (n, k)
    sign = np.where(rng.random(shape) < 0.5, -1.0, 1.0)
    choices = [
        rng.normal(scale=3.0, size=shape),
        sign * 10.0 ** rng.uniform(-45.0, 38.0, size=shape),
        rng.uniform(-150.0, 150.0, size=shape),
        rng.integers(-150, 151, size=shape) + rng.choice([0.0, 0.5, 0.25, 0.99], size=shape),
        1.0 + rng.normal(scale=1e-3, size=shape),
        sign * np.ldexp(1.0, rng.integers(-149, 128, size=shape)),
        rng.choice(EXTREMES.astype(np.float64), size=shape),
    ]
    pick = rng.choice(len(choices), size=shape, p=[0.15, 0.2, 0.15, 0.1, 0.1, 0.1, 0.2])
    with np.errstate(over="ignore"):
        return np.choose(pick, choices).astype(np.float32)


def _lighting(rng: np.random.Generator, n: int) -> np.ndarray:
    """LIT operands as lighting makes them: x = N.L, y = N.H in [0, 1], w a non-integer power."""
    out = np.empty((n, 4), dtype=np.float32)
    out[:, 0] = rng.uniform(-0.2, 1.0, size=n)
    out[:, 1] = rng.uniform(0.0, 1.0, size=n) ** 0.25
    out[:, 2] = rng.normal(size=n)
    out[:, 3] = rng.uniform(-130.0, 130.0, size=n)
    return out


def _unit(rng: np.random.Generator, n: int) -> np.ndarray:
    v = rng.normal(size=(n, 3))
    return v / np.linalg.norm(v, axis=1, keepdims=True)


def _job(tmp_path: Path) -> Path:
    """The inputs (one .npz, read by every run) and the cases; returns the job's path."""
    rng = np.random.default_rng(SEED)
    data: dict[str, np.ndarray] = {f"mixed{i}": _mixed(rng, N) for i in (3, 4)}
    data["lighting"] = _lighting(rng, N)
    ints = _mixed(rng, N)
    ints[:, 3] = rng.integers(-20, 21, size=N)
    data["int_power"] = ints
    data["c_mixed"] = _mixed(rng, 96)
    lit = data["c_mixed"].copy()
    lit[10] = (32.5, 5.0, -7.25, 16.0)
    lit[11] = (1.0, 0.8, 0.0, 20.3)
    lit[12] = (2.0, 0.37, 0.0, -3.7)
    data["c_lit"] = lit
    for name, table in (("c_exp_macro", EXP_MACRO_CONSTANTS), ("c_log_macro", LOG_MACRO_CONSTANTS)):
        c = np.zeros((96, 4), dtype=np.float32)
        for i, v in table.items():
            c[i] = v
        data[name] = c
    data["tex_exp"] = np.concatenate([rng.uniform(0.0, 1.0, size=(N - 600, 4)),
                                      _mixed(rng, 600)]).astype(np.float32)
    data["tex_log"] = np.concatenate([rng.uniform(1.0, 2.0, size=(N - 600, 4)),
                                      _mixed(rng, 600)]).astype(np.float32)
    lecture = LectureLighting().constants()
    lecture[38, 0] = 32.5  # a non-integer specular power: a real pow, not multiplies
    data["c_lecture"] = lecture.astype(np.float32)
    pos = np.ones((N, 4))
    pos[:, :3] = _unit(rng, N) * rng.uniform(0.5, 2.0, size=(N, 1))
    data["sphere_pos"] = pos.astype(np.float32)
    data["sphere_nrm"] = _unit(rng, N).astype(np.float32)
    nrm = data["sphere_nrm"].copy()
    wild = rng.random(nrm.shape) < 0.15
    nrm[wild] = rng.choice(EXTREMES, size=int(wild.sum()))
    data["wild_nrm"] = nrm
    np.savez(tmp_path / "inputs.npz", **data)

    def case(name: str, source: str, constants: str, **attributes: str) -> dict[str, Any]:
        attributes = {k.removeprefix("v"): v for k, v in attributes.items()}
        return {"name": name, "source": source, "constants": constants, "attributes": attributes}

    lecture_src = (PROGRAMS / "lecture_lighting.vp").read_text()
    cases = [
        case("exp_log", EXP_LOG, "c_mixed", v3="mixed3", v4="mixed4"),
        case("lit_vertex_power", LIT_VERTEX, "c_mixed", v3="mixed3", v5="lighting",
             v6="int_power"),
        case("lit_const_power", LIT_CONST, "c_lit", v3="mixed3", v5="lighting"),
        case("rcp_rsq", RCP_RSQ, "c_mixed", v3="mixed3", v4="mixed4"),
        case("mixed", MIXED, "c_mixed", v3="mixed4"),
        case("exp_macro", (PROGRAMS / "exp_macro.vp").read_text(), "c_exp_macro",
             OPOS="mixed3", TEX0="tex_exp"),
        case("log_macro", (PROGRAMS / "log_macro.vp").read_text(), "c_log_macro",
             OPOS="mixed3", TEX0="tex_log"),
        case("lecture_sphere", lecture_src, "c_lecture", OPOS="sphere_pos", NRML="sphere_nrm"),
        case("lecture_extremes", lecture_src, "c_lecture", OPOS="mixed4", NRML="wild_nrm"),
    ]
    path = tmp_path / "job.json"
    path.write_text(json.dumps({"data": str(tmp_path / "inputs.npz"), "cases": cases}))
    return path


def _numpy_cpu() -> tuple[dict[str, bool], list[str], list[str]]:
    """NumPy's (features this CPU has, baseline targets, dispatched targets)."""
    try:
        from numpy._core import _multiarray_umath as mu
    except ImportError:  # NumPy 1.x
        from numpy.core import _multiarray_umath as mu  # type: ignore[no-redef]
    return (dict(mu.__cpu_features__), list(mu.__cpu_baseline__), list(mu.__cpu_dispatch__))


def _is_avx512(feature: str) -> bool:
    return feature.startswith("AVX512") or feature == "X86_V4"


class _Run:
    """One child process computing every case's hash under an environment."""

    def __init__(self, name: str, tmp_path: Path, job: Path, env: dict[str, str]) -> None:
        self.name = name
        self.result = tmp_path / f"{name}.json"
        self.outputs = tmp_path / f"{name}.npz"
        self.env = {k: v for k, v in os.environ.items() if k not in SCRUBBED} | env
        self.start = time.perf_counter()
        self.proc = subprocess.Popen(
            [sys.executable, "-c", RUNNER, str(job), str(self.result), str(self.outputs)],
            cwd=ROOT, env=self.env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        self.seconds = 0.0

    def wait(self) -> dict[str, Any]:
        try:
            stdout, stderr = self.proc.communicate(timeout=600)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            stdout, stderr = self.proc.communicate()
        self.seconds = time.perf_counter() - self.start
        assert self.proc.returncode == 0, (
            f"run {self.name!r} failed (exit {self.proc.returncode}):\n{stdout}\n{stderr}")
        result: dict[str, Any] = json.loads(self.result.read_text())
        assert Path(result["vpasm"]).resolve().is_relative_to(ROOT), (
            f"run {self.name!r} imported {result['vpasm']}, not the vpasm of {ROOT}")
        return result


def _describe(case: str, a: Path, b: Path, names: tuple[str, str]) -> str:
    """Where two runs' outputs of ``case`` differ: how many elements, and the first one."""
    with np.load(a) as xa, np.load(b) as xb:
        lines = []
        for key in sorted(k for k in xa.files if k.startswith(case + "/")):
            va, vb = xa[key], xb[key]
            ua = va.view(np.uint64 if va.dtype == np.float64 else np.uint32)
            ub = vb.view(np.uint64 if vb.dtype == np.float64 else np.uint32)
            bad = np.argwhere(ua != ub)
            if len(bad):
                i, j = bad[0]
                lines.append(f"    {key.rsplit('/', 1)[1]}: {len(bad)} elements differ, first "
                             f"vertex {i} comp {j}: {va[i, j]!r} ({names[0]}) vs {vb[i, j]!r} "
                             f"({names[1]})")
    return "\n".join([f"  {case}:", *lines])


def test_no_policy_depends_on_cpu_dispatch(tmp_path: Path) -> None:
    job = _job(tmp_path)
    features, baseline, dispatch = _numpy_cpu()
    disable = sorted(f for f in dispatch if _is_avx512(f) and features.get(f))
    in_baseline = sorted(f for f in baseline if _is_avx512(f))

    def caches(name: str) -> dict[str, str]:
        return {"NUMBA_CACHE_DIR": str(tmp_path / f"numba-{name}"),
                "VPASM_CACHE_DIR": str(tmp_path / f"vpasm-{name}")}

    env_native = caches("native")
    env_generic = {**caches("generic"), "NUMBA_CPU_NAME": "generic"}
    # The NumPy run loads the kernels the native run compiled (same CPU name, same code), so
    # only NumPy's dispatch differs between them.
    env_numpy = {**caches("native"), "NPY_DISABLE_CPU_FEATURES": " ".join(disable)}

    t0 = time.perf_counter()
    runs = [_Run("native", tmp_path, job, env_native), _Run("numba-generic", tmp_path, job,
                                                            env_generic)]
    native = runs[0].wait()
    runs.append(_Run("numpy-no-avx512", tmp_path, job, env_numpy))
    results = {"native": native, "numba-generic": runs[1].wait(),
               "numpy-no-avx512": runs[2].wait()}
    total = time.perf_counter() - t0
    by_name = {r.name: r for r in runs}
    print(f"\n[dispatch] {len(native['hashes'])} cases; runs: "
          + ", ".join(f"{r.name} {r.seconds:.1f}s" for r in runs) + f"; {total:.1f}s in all")

    # The runs saw the same inputs, and their environments took effect.
    assert len({r["inputs"] for r in results.values()}) == 1
    assert results["numba-generic"]["numba_cpu_name"] == "generic"
    assert results["numba-generic"]["numba_cpu_features"] == ""
    assert results["native"]["numba_cpu_name"] is None
    if disable:
        print(f"[dispatch] NumPy dispatch comparison: NPY_DISABLE_CPU_FEATURES={' '.join(disable)}")
        assert all(native["cpu_features"].get(f) for f in disable), native["cpu_features"]
        still_on = [f for f in disable if results["numpy-no-avx512"]["cpu_features"].get(f)]
        assert not still_on, (f"NPY_DISABLE_CPU_FEATURES was ignored: NumPy still reports "
                              f"{still_on} on")
    else:
        print("[dispatch] the NumPy-dispatch comparison was trivial on this CPU: it has no "
              "AVX-512 target NumPy dispatches to (the NUMBA_CPU_NAME=generic comparison still "
              "holds)")
    if in_baseline:
        print(f"[dispatch] NumPy was built with {in_baseline} in its baseline: those cannot be "
              "turned off, so their loops run in both NumPy runs")

    tiers = native["tiers"]
    print("[dispatch] jit='always' cases that ran fused (native): " + ", ".join(
        f"{p} {sum(k.split('/')[1] == p and t != 'numpy' for k, t in tiers.items())}/"
        f"{sum(k.split('/')[1] == p for k in tiers)}" for p in ("spec", "fast", "exact")))

    failures = []
    for other in ("numpy-no-avx512", "numba-generic"):
        differ = sorted(k for k, h in native["hashes"].items()
                        if results[other]["hashes"].get(k) != h)
        per_policy = {p: sum(k.split("/")[1] == p for k in differ)
                      for p in ("spec", "fast", "exact")}
        print(f"[dispatch] native vs {other}: {len(native['hashes']) - len(differ)} of "
              f"{len(native['hashes'])} cases identical; differing per policy: {per_policy}")
        if differ:
            detail = [_describe(k, by_name["native"].outputs, by_name[other].outputs,
                                ("native", other)) for k in differ]
            failures.append(f"native vs {other}: {len(differ)} cases differ:\n"
                            + "\n".join(detail))
    assert not failures, "output bits depend on the CPU dispatch:\n" + "\n".join(failures)
