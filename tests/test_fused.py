"""The SIMD executor's fused tier (vpasm.sim.backends.fused): the same bits as the reference and
the NumPy plan under every policy, every plan lowered whole, its threads, its tiering
(jit="auto"), its caller-given output buffers and its disk cache."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, note, settings
from hypothesis import strategies as st
from strategies import programs, programs_around
from test_conformance import RUN, attribute, floats, policies_of, source
from test_executors import assert_same_bits, random_inputs

import vpasm
from vpasm.asm.errors import InputError
from vpasm.asm.isa import Version
from vpasm.scene.layouts import LectureLighting
from vpasm.scene.meshes import tetra_sphere
from vpasm.sim import policies
from vpasm.sim.backends import fused, simd
from vpasm.sim.runtime import prepare

ROOT = Path(__file__).resolve().parent.parent
PROGRAMS = ROOT / "programs"
LECTURE = (PROGRAMS / "lecture_lighting.vp").read_text()
POLICIES = policies.names()  # every registered policy, the machine's included


def lowered(program: vpasm.Program | str, attrs: dict, consts: object,
            outputs: object = None, policy: str = "fast") -> fused.Lowered | None:
    inputs = prepare(program, attrs, consts, outputs, policy)
    return fused.lower(simd.compiled(inputs), inputs)


def sphere(n: int) -> dict[str, np.ndarray]:
    s = tetra_sphere(7)
    return {"OPOS": np.resize(s.positions, (n, 3)), "NRML": np.resize(s.normals, (n, 3))}


@settings(max_examples=40, deadline=None)
@given(programs(versions=(Version.VP10, Version.VP11)), st.integers(0, 2**32 - 1),
       st.booleans(), st.booleans(), st.sampled_from(POLICIES))
def test_fused_agrees_with_reference_to_the_bit(program: vpasm.Program, seed: int,
                                                extremes: bool, two_threads: bool,
                                                policy: str) -> None:
    """Whole-plan kernels under every policy, over one or many threads: the reference's bits
    (and every plan with something to run lowers)."""
    note(vpasm.format(program))
    rng = np.random.default_rng(seed)
    attrs, consts = random_inputs(rng, 37, extremes)
    inputs = prepare(program, attrs, consts, None, policy)
    plan = simd.compiled(inputs)
    assert (fused.lower(plan, inputs) is None) == (not plan.ops and not plan.loads)
    ref = vpasm.run(program, attrs, consts, numerics=policy, backend="reference")
    got = vpasm.run(program, attrs, consts, numerics=policy, backend="simd", jit="always",
                    threads=2 if two_threads else 1)
    assert_same_bits(ref, got)
    if policy == "spec":  # the kernel's software rounding, as where MXCSR is out of reach
        assert_same_bits(ref, vpasm.run(program, attrs, consts, numerics=policy, jit="always",
                                        hardware_rounding=False))


@settings(max_examples=30, deadline=None)
@given(programs_around(), st.integers(0, 2**32 - 1), st.booleans(), st.sampled_from(POLICIES))
def test_exp_log_and_lit_in_kernels_agree_with_reference_to_the_bit(
        program: vpasm.Program, seed: int, extremes: bool, policy: str) -> None:
    """Programs with a live EXP, LOG or LIT (any power, per vertex too) between other steps:
    vpasm's own exp2/log2 give the kernel, the NumPy plan and the reference the same bits."""
    note(vpasm.format(program))
    rng = np.random.default_rng(seed)
    attrs, consts = random_inputs(rng, 37, extremes)
    ref = vpasm.run(program, attrs, consts, numerics=policy, backend="reference")
    for jit in ("always", "never"):
        for hardware in (True, False) if policy == "spec" else (True,):
            assert_same_bits(ref, vpasm.run(program, attrs, consts, numerics=policy, jit=jit,
                                            threads=2, hardware_rounding=hardware))


def test_lecture_program_on_two_threads_matches_both_other_tiers() -> None:
    attrs, consts = sphere(100_003), LectureLighting().constants()
    assert lowered(LECTURE, attrs, consts) is not None
    runs = {jit: vpasm.run(LECTURE, attrs, consts, numerics="fast", threads=2, jit=jit)
            for jit in ("always", "never")}
    assert_same_bits(runs["always"], runs["never"])
    small = {k: v[:1000] for k, v in attrs.items()}
    ref = vpasm.run(LECTURE, small, consts, numerics="fast", backend="reference")
    assert_same_bits(ref, {k: v[:1000] for k, v in runs["always"].items()})


VERTEX_PROGRAMS = [p for p in sorted(PROGRAMS.glob("*.vp"))
                   if not p.read_text().startswith("!!VSP")]  # (state programs run once)


@pytest.mark.parametrize("policy", POLICIES)
@pytest.mark.parametrize("path", VERTEX_PROGRAMS, ids=lambda p: p.stem)
def test_every_program_runs_fused(path: Path, policy: str) -> None:
    """Each program of programs/ lowers whole under every policy, with the reference's bits."""
    program = vpasm.parse(path.read_text())
    rng = np.random.default_rng(3)
    attrs, consts = random_inputs(rng, 64, True)
    consts[38] = (5.0, 0.0, 0.0, 0.0)  # an integer specular power, as lighting programs use
    inputs = prepare(program, attrs, consts, None, policy)
    assert fused.lower(simd.compiled(inputs), inputs) is not None, f"{path.name} did not lower"
    ref = vpasm.run(program, attrs, consts, numerics=policy, backend="reference")
    assert_same_bits(ref, vpasm.run(program, attrs, consts, numerics=policy, jit="always",
                                    threads=2))


def test_every_conformance_vector_lowers() -> None:
    """Every conformance vector's plan with anything to run lowers whole, under each of its
    policies (test_conformance's simd_fused runs them)."""
    count = 0
    for v in RUN:
        for policy in policies_of(v):
            attrs = {int(k): attribute(x) for k, x in v.get("attributes", {}).items()}
            consts = {int(k): floats(x) for k, x in v.get("constants", {}).items()}
            inputs = prepare(source(v), attrs, consts, list(v["expect"]), policy)
            plan = simd.compiled(inputs)
            if not plan.ops and not plan.loads:
                continue  # folded to constants: nothing to run
            assert fused.lower(plan, inputs) is not None, f"{v['id']} under {policy}"
            count += 1
    assert count > 900, f"only {count} vector runs lowered"


def test_products_are_rounded_before_the_add() -> None:
    """No contraction into a fused multiply-add: (1 + 2^-12)^2 rounds to 1 + 2^-11 (a tie, to
    even) before -1 is added, giving 2^-11; an FMA would give 2^-11 + 2^-24."""
    x = np.float32(1 + 2.0**-12)
    attrs = {"OPOS": np.full((20_000, 4), x, dtype=np.float32)}
    program = "!!VP1.0\nMAD o[HPOS], v[OPOS], v[OPOS], c[0];\nEND\n"
    consts = {0: (-1.0, -1.0, -1.0, -1.0)}
    assert lowered(program, attrs, consts) is not None
    out = vpasm.run(program, attrs, consts, numerics="fast", jit="always")["HPOS"]
    assert (out == np.float32(2.0**-11)).all()


@pytest.mark.parametrize("policy", POLICIES)
def test_exp_log_and_every_lit_power_lower(policy: str) -> None:
    """EXP, LOG and LIT with a per-vertex, a constant integer, a constant non-integer or a
    folded power are kernel code under every policy, with the reference's bits."""
    rng = np.random.default_rng(7)
    attrs = {"OPOS": np.ones((1000, 4), np.float32),
             3: (rng.normal(size=(1000, 4)) * 40).astype(np.float32)}
    programs_ = [
        ("!!VP1.0\nEXP o[HPOS], v[3].x;\nEND\n", {}),
        ("!!VP1.0\nLOG o[HPOS], v[3].y;\nEND\n", {}),
        ("!!VP1.0\nLIT o[HPOS], v[3];\nEND\n", {}),
        ("!!VP1.0\nMOV R0, v[3];\nMOV R0.w, c[1].x;\nLIT o[HPOS], R0;\nEND\n",
         {1: (12.0, 0, 0, 0)}),
        ("!!VP1.0\nMOV R0, v[3];\nMOV R0.w, c[1].x;\nLIT o[HPOS], R0;\nEND\n",
         {1: (-3.0, 0, 0, 0)}),
        ("!!VP1.0\nMOV R0, v[3];\nMOV R0.w, c[1].x;\nLIT o[HPOS], R0;\nEND\n",
         {1: (12.5, 0, 0, 0)}),
        ("!!VP1.0\nMOV R0, c[1];\nMOV R0.x, v[3].x;\nLIT o[HPOS], R0;\nEND\n",
         {1: (1.0, 0.5, 0, 12.5)}),
    ]
    for program, consts in programs_:
        assert lowered(program, attrs, consts, policy=policy) is not None, program
        ref = vpasm.run(program, attrs, consts, numerics=policy, backend="reference")
        assert_same_bits(ref, vpasm.run(program, attrs, consts, numerics=policy,
                                        jit="always"))


def test_any_attribute_layout_and_dtype_gives_the_same_bits(tmp_path: Path) -> None:
    """One plan serves every run: float64, strided, reversed, read-only and memory-mapped
    arrays run on the kernel; float16 and big-endian ones (which it does not read) on the
    NumPy plan. (A kernel failure would be a KernelWarning, an error in tests.)"""
    attrs, consts = sphere(5000), LectureLighting().constants()
    base = vpasm.run(LECTURE, attrs, consts, numerics="fast", jit="always")
    wide = {k: np.asarray(v, dtype=np.float64) * (1 + 1e-9) for k, v in attrs.items()}
    padded = {k: np.pad(v, ((0, 0), (0, 3)))[:, :3] for k, v in wide.items()}  # strided views
    assert not padded["OPOS"].flags.c_contiguous
    reversed_ = {k: v[::-1] for k, v in attrs.items()}
    np.save(tmp_path / "pos.npy", attrs["OPOS"])
    readonly = {"OPOS": np.load(tmp_path / "pos.npy", mmap_mode="r"),
                "NRML": attrs["NRML"].copy()}
    readonly["NRML"].setflags(write=False)
    odd = [{k: v.astype(dtype) for k, v in attrs.items()} for dtype in (np.float16, ">f4")]
    for data in (wide, padded, reversed_, readonly, *odd):
        assert_same_bits(vpasm.run(LECTURE, data, consts, numerics="fast", jit="never"),
                         vpasm.run(LECTURE, data, consts, numerics="fast", jit="always"))
    assert_same_bits(base, vpasm.run(LECTURE, attrs, consts, numerics="fast", jit="never"))


def test_auto_moves_a_hot_program_to_the_kernel(monkeypatch: pytest.MonkeyPatch) -> None:
    """jit="auto": NumPy until the program has run HOT_VERTICES vertices, counted across runs
    whose constants differ (a new plan each: a light that moves every frame), then fused."""
    monkeypatch.setattr(simd, "HOT_VERTICES", 3000)
    attrs = sphere(1000)
    for frame in range(4):
        consts = LectureLighting().constants()
        consts[38, 0] = 2.0 + frame  # a plan of its own each frame
        inputs = prepare(LECTURE, attrs, consts, ["COL0"], "fast")
        out = simd.execute(inputs)
        plan = simd.compiled(inputs)
        ref = vpasm.run(LECTURE, attrs, consts, outputs=["COL0"], numerics="fast",
                        backend="reference")
        assert_same_bits(ref, {"COL0": out[1]})
        if frame < 2:
            assert plan.fused is None, f"frame {frame} went fused before the program was hot"
        else:
            assert isinstance(plan.fused, fused.Lowered), f"frame {frame} is still NumPy"


def test_a_bad_jit_option_is_a_clear_error() -> None:
    with pytest.raises(InputError, match="jit must be"):
        vpasm.run(LECTURE, sphere(4), LectureLighting().constants(), numerics="fast",
                  jit="sometimes")


def test_without_numba_the_numpy_plan_runs(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(fused, "available", lambda: False)
    attrs, consts = sphere(300), LectureLighting().constants()
    consts[38, 0] = 3.0
    inputs = prepare(LECTURE, attrs, consts, None, "fast", options={"jit": "always"})
    out = simd.execute(inputs)
    assert simd.compiled(inputs).fused is False
    ref = vpasm.run(LECTURE, attrs, consts, numerics="fast", backend="reference")
    assert_same_bits(ref, {"HPOS": out[0], "COL0": out[1]})


_CACHE_PROBE = """
import json, sys
import numpy as np
import vpasm
from vpasm.sim.backends import fused, simd
from vpasm.sim.runtime import prepare
src = open(sys.argv[1]).read()
attrs = {"OPOS": np.linspace(-1, 1, 3000, dtype=np.float32).reshape(1000, 3),
         "NRML": np.ones((1000, 3), np.float32)}
inputs = prepare(src, attrs, {0: (1, 2, 3, 4), 38: (5, 0, 0, 0)}, None, "fast",
                 options={"jit": "always"})
out = simd.execute(inputs)
fn = fused.kernel(simd.compiled(inputs).fused)
print(json.dumps({"hits": sum(fn.stats.cache_hits.values()),
                  "misses": sum(fn.stats.cache_misses.values()),
                  "sum": float(np.nansum(out[1], dtype=np.float64))}))
"""


def test_kernels_are_cached_on_disk_between_processes(tmp_path: Path) -> None:
    env = {**os.environ, "VPASM_CACHE_DIR": str(tmp_path)}
    runs = []
    for _ in range(2):
        done = subprocess.run([sys.executable, "-c", _CACHE_PROBE, str(PROGRAMS /
                               "lecture_lighting.vp")], env=env, capture_output=True,
                              text=True, check=True, cwd=ROOT)
        runs.append(json.loads(done.stdout))
    assert runs[0]["misses"] >= 1 and runs[0]["hits"] == 0
    assert runs[1]["hits"] >= 1 and runs[1]["misses"] == 0
    assert runs[0]["sum"] == runs[1]["sum"]
    assert list((tmp_path / "kernels").glob("vpasm_kernel_*.py"))


def test_an_unusable_cache_folder_compiles_in_memory(tmp_path: Path,
                                                     monkeypatch: pytest.MonkeyPatch) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    monkeypatch.setenv("VPASM_CACHE_DIR", str(blocker))
    assert fused.cache_dir() is None
    monkeypatch.setenv("VPASM_CACHE_DIR", "")
    assert fused.cache_dir() is None
    attrs, consts = sphere(200), LectureLighting().constants()
    consts[38, 0] = 9.0
    got = vpasm.run(LECTURE, attrs, consts, numerics="fast", jit="always")
    ref = vpasm.run(LECTURE, attrs, consts, numerics="fast", backend="reference")
    assert_same_bits(ref, got)
