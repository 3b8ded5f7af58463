"""The SIMD executor's fused tier (vpasm.backends.fused): the same bits as the reference and
the NumPy plan under ``fast``, what it lowers and what it leaves to NumPy, its threads, its
tiering (jit="auto") and its disk cache."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from itertools import pairwise
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, note, settings
from hypothesis import strategies as st
from strategies import programs, programs_around
from test_conformance import RUN, attribute, floats, policies_of, source
from test_executors import assert_same_bits, random_inputs

import vpasm
from vpasm.backends import fused, simd
from vpasm.errors import InputError
from vpasm.isa import Version
from vpasm.lighting import LectureLighting
from vpasm.meshes import tetra_sphere
from vpasm.runtime import prepare

ROOT = Path(__file__).resolve().parent.parent
PROGRAMS = ROOT / "programs"
LECTURE = (PROGRAMS / "lecture_lighting.vp").read_text()
#: What the fused tier leaves to the NumPy plan (see vpasm.backends.fused).
NOT_LOWERED = ("EXP", "LOG", "LIT")


def lowered(program: vpasm.Program | str, attrs: dict, consts: object,
            outputs: object = None) -> fused.Lowered | None:
    inputs = prepare(program, attrs, consts, outputs, "fast")
    return fused.lower(simd.compiled(inputs), inputs)


def sphere(n: int) -> dict[str, np.ndarray]:
    s = tetra_sphere(7)
    return {"OPOS": np.resize(s.positions, (n, 3)), "NRML": np.resize(s.normals, (n, 3))}


@settings(max_examples=40, deadline=None)
@given(programs(versions=(Version.VP10, Version.VP11)), st.integers(0, 2**32 - 1),
       st.booleans(), st.sampled_from([None, 8]))
def test_fused_agrees_with_reference_to_the_bit(program: vpasm.Program, seed: int,
                                                extremes: bool, chunk: int | None) -> None:
    """Whole-plan kernels, and segmented plans (kernels between NumPy's EXP/LOG/LIT steps) over
    one chunk or many chunks on two threads: the reference's bits."""
    note(vpasm.format(program))
    rng = np.random.default_rng(seed)
    attrs, consts = random_inputs(rng, 37, extremes)
    ref = vpasm.run(program, attrs, consts, numerics="fast", backend="reference")
    options = {"chunk": chunk, "threads": 2} if chunk else {}
    got = vpasm.run(program, attrs, consts, numerics="fast", backend="simd", jit="always",
                    **options)
    assert_same_bits(ref, got)


@settings(max_examples=30, deadline=None)
@given(programs_around(), st.integers(0, 2**32 - 1), st.booleans(), st.sampled_from([None, 8]))
def test_segmented_plans_agree_with_reference_to_the_bit(program: vpasm.Program, seed: int,
                                                         extremes: bool,
                                                         chunk: int | None) -> None:
    """Programs with a live EXP, LOG or LIT in the middle: kernels before and after a NumPy
    step, chunk offsets and buffers between them."""
    note(vpasm.format(program))
    rng = np.random.default_rng(seed)
    attrs, consts = random_inputs(rng, 37, extremes)
    inputs = prepare(program, attrs, consts, None, "fast")
    plan = simd.compiled(inputs)
    assert fused.lower(plan, inputs) is not None or fused.lower_segments(plan) is not None
    ref = vpasm.run(program, attrs, consts, numerics="fast", backend="reference")
    options = {"chunk": chunk, "threads": 2} if chunk else {}
    got = vpasm.run(program, attrs, consts, numerics="fast", backend="simd", jit="always",
                    **options)
    assert_same_bits(ref, got)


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


@pytest.mark.parametrize("path", VERTEX_PROGRAMS, ids=lambda p: p.stem)
def test_every_program_runs_fused(path: Path) -> None:
    """Each program of programs/ lowers whole, or in segments around the steps NumPy keeps."""
    program = vpasm.parse(path.read_text())
    rng = np.random.default_rng(3)
    attrs, consts = random_inputs(rng, 64, True)
    consts[38] = (5.0, 0.0, 0.0, 0.0)  # an integer specular power, as lighting programs use
    inputs = prepare(program, attrs, consts, None, "fast")
    plan = simd.compiled(inputs)
    whole = fused.lower(plan, inputs)
    if whole is None:
        assert {op.name for op in plan.ops} & set(NOT_LOWERED), f"{path.name} did not lower"
        if fused.lower_segments(plan) is None:  # then no two neighbouring steps would fuse
            names = [op.name for op in plan.ops]
            assert all({a, b} & set(NOT_LOWERED) for a, b in pairwise(names)), names
    ref = vpasm.run(program, attrs, consts, numerics="fast", backend="reference")
    assert_same_bits(ref, vpasm.run(program, attrs, consts, numerics="fast", jit="always",
                                    chunk=16, threads=2))


def test_conformance_vectors_that_do_not_lower_all_need_numpy() -> None:
    """Every fast conformance vector runs fused, whole or in segments (test_conformance's
    simd_fused), unless its program is little more than what the kernels leave to NumPy."""
    count = 0
    for v in RUN:
        if "fast" not in policies_of(v):
            continue
        attrs = {int(k): attribute(x) for k, x in v.get("attributes", {}).items()}
        consts = {int(k): floats(x) for k, x in v.get("constants", {}).items()}
        inputs = prepare(source(v), attrs, consts, list(v["expect"]), "fast")
        plan = simd.compiled(inputs)
        if not plan.ops and not plan.loads:
            continue  # folded to constants: nothing to run
        if fused.lower(plan, inputs) is not None or fused.lower_segments(plan) is not None:
            count += 1
            continue
        ops = {op.name for op in plan.ops}
        assert ops & set(NOT_LOWERED), f"{v['id']}: not lowered, steps {sorted(ops)}"
    assert count > 300, f"only {count} vectors lowered"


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


def test_plans_with_exp_log_or_a_per_vertex_power_keep_numpy_steps() -> None:
    attrs = {"OPOS": np.ones((8, 4), np.float32), 3: np.full((8, 4), 2.5, np.float32)}
    assert lowered("!!VP1.0\nEXP o[HPOS], v[3].x;\nEND\n", attrs, None) is None
    assert lowered("!!VP1.0\nLIT o[HPOS], v[3];\nEND\n", attrs, None) is None
    # Around such a step, the runs of two or more steps are kernels.
    around = ("!!VP1.0\nMUL R0, v[3], c[0];\nADD R0, R0, v[3];\nLOG R1, R0.x;\n"
              "MUL R1, R1, R0;\nADD o[HPOS], R1, v[3];\nEND\n")
    inputs = prepare(around, attrs, {0: (3, 4, 5, 6)}, None, "fast")
    plan = simd.compiled(inputs)
    segmented = fused.lower_segments(plan)
    assert segmented is not None and fused.lower(plan, inputs) is None
    names = [op.name for op in plan.ops]
    assert [(s.first, s.last) for s in segmented.segments] == [
        (0, names.index("LOG")), (names.index("LOG") + 1, len(names))]
    many = {"OPOS": np.ones((1000, 4), np.float32),
            3: np.random.default_rng(0).normal(size=(1000, 4)).astype(np.float32)}
    ref = vpasm.run(around, many, {0: (3, 4, 5, 6)}, numerics="fast", backend="reference")
    assert_same_bits(ref, vpasm.run(around, many, {0: (3, 4, 5, 6)}, numerics="fast",
                                    jit="always", chunk=64, threads=2))
    # A constant integer power is multiplied out; a constant non-integer one needs exp2/log2
    # unless the base is constant too.
    lit = "!!VP1.0\nMOV R0, v[3];\nMOV R0.w, c[1].x;\nLIT o[HPOS], R0;\nEND\n"
    assert lowered(lit, attrs, {1: (12.0, 0, 0, 0)}) is not None
    assert lowered(lit, attrs, {1: (12.5, 0, 0, 0)}) is None
    const_base = "!!VP1.0\nMOV R0, c[1];\nMOV R0.x, v[3].x;\nLIT o[HPOS], R0;\nEND\n"
    kernel = lowered(const_base, attrs, {1: (1.0, 0.5, 0, 12.5)})
    assert kernel is not None
    ref = vpasm.run(const_base, attrs, {1: (1.0, 0.5, 0, 12.5)}, numerics="fast",
                    backend="reference")
    got = vpasm.run(const_base, attrs, {1: (1.0, 0.5, 0, 12.5)}, numerics="fast",
                    jit="always")
    assert_same_bits(ref, got)


def test_spec_and_exact_keep_the_numpy_plan() -> None:
    attrs, consts = sphere(64), LectureLighting().constants()
    for policy in ("spec", "exact"):
        inputs = prepare(LECTURE, attrs, consts, None, policy)
        assert fused.lower(simd.compiled(inputs), inputs) is None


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
from vpasm.backends import fused, simd
from vpasm.runtime import prepare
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
