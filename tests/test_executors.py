"""The executors: bit-identical reference and simd (spec, fast, exact), initial register values,
attribute filling, relative addressing, liveness, state programs, the run() front end."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, note, settings
from hypothesis import strategies as st
from strategies import SPECIAL_FLOATS, floats32, programs

import vpasm
from vpasm.asm.errors import InputError
from vpasm.asm.isa import OUTPUT_NAMES, Version

PROGRAMS = Path(__file__).resolve().parent.parent / "programs"
LECTURE = (PROGRAMS / "lecture_lighting.vp").read_text()


def bits(a: np.ndarray) -> np.ndarray:
    return a.view(np.uint64 if a.dtype == np.float64 else np.uint32)


def assert_same_bits(a: dict[str, np.ndarray], b: dict[str, np.ndarray]) -> None:
    assert a.keys() == b.keys()
    for k in a:
        assert a[k].dtype == b[k].dtype, k
        if not np.array_equal(bits(a[k]), bits(b[k])):
            bad = np.argwhere(bits(a[k]) != bits(b[k]))[0]
            raise AssertionError(f"{k} differs at vertex {bad[0]} comp {bad[1]}: "
                                 f"{a[k][tuple(bad)]!r} vs {b[k][tuple(bad)]!r}")


def random_inputs(rng: np.random.Generator, n: int, extremes: bool) -> tuple[dict, np.ndarray]:
    attrs = {i: rng.normal(scale=3.0, size=(n, 4)).astype(np.float32) for i in range(16)}
    consts = rng.normal(scale=3.0, size=(96, 4)).astype(np.float32)
    if extremes:
        special = np.array(SPECIAL_FLOATS, dtype=np.float32)
        for a in (*attrs.values(), consts):
            mask = rng.random(a.shape) < 0.3
            a[mask] = rng.choice(special, size=int(mask.sum()))
    return attrs, consts


@settings(max_examples=40, deadline=None)
@given(programs(versions=(Version.VP10, Version.VP11)), st.integers(0, 2**32 - 1),
       st.booleans(), st.sampled_from(["spec", "fast", "exact"]))
def test_reference_and_simd_agree_to_the_bit(program: vpasm.Program, seed: int,
                                             extremes: bool, numerics: str) -> None:
    note(vpasm.format(program))
    rng = np.random.default_rng(seed)
    attrs, consts = random_inputs(rng, 37, extremes)
    ref = vpasm.run(program, attrs, consts, numerics=numerics, backend="reference")
    fast = vpasm.run(program, attrs, consts, numerics=numerics, backend="simd",
                     chunk=8, threads=2)
    assert_same_bits(ref, fast)


@settings(max_examples=25, deadline=None)
@given(programs(versions=(Version.VP10, Version.VP11)), st.integers(0, 2**32 - 1),
       st.data())
def test_requested_outputs_only_change_nothing(program: vpasm.Program, seed: int,
                                               data: st.DataObject) -> None:
    """Liveness: computing a subset of outputs gives the same bits for that subset."""
    rng = np.random.default_rng(seed)
    attrs, consts = random_inputs(rng, 9, True)
    everything = vpasm.run(program, attrs, consts, outputs=OUTPUT_NAMES, backend="reference")
    some = data.draw(st.lists(st.sampled_from(OUTPUT_NAMES), min_size=1, max_size=3,
                              unique=True))
    part = vpasm.run(program, attrs, consts, outputs=some, backend="simd")
    assert_same_bits({k: everything[k] for k in some}, part)


@pytest.mark.parametrize("backend", ["reference", "simd"])
@pytest.mark.parametrize("path", sorted(PROGRAMS.glob("*.vp")), ids=lambda p: p.stem)
def test_every_program_runs(path: Path, backend: str) -> None:
    program = vpasm.parse(path.read_text())
    rng = np.random.default_rng(1)
    attrs, consts = random_inputs(rng, 100, False)
    if program.is_state_program:
        new = vpasm.run_state_program(program, consts, (1.0, 2.0, 3.0, 4.0))
        assert new.shape == (96, 4) and not np.array_equal(new, consts)
        return
    out = vpasm.run(program, attrs, consts, backend=backend)
    assert out and all(v.shape == (100, 4) for v in out.values())


def test_initial_values_and_unwritten_outputs() -> None:
    src = "!!VP1.0 MOV o[HPOS].xy, R3; MOV o[COL0].w, v[TEX0]; END"
    for backend in ("reference", "simd"):
        out = vpasm.run(src, {"TEX0": np.full((3, 4), 7.0)}, outputs=["HPOS", "COL0", "TEX5"],
                        backend=backend)
        assert out["HPOS"].tolist() == [[0, 0, 0, 1]] * 3  # R = 0, o[] = (0,0,0,1)
        assert out["COL0"].tolist() == [[0, 0, 0, 7]] * 3
        assert out["TEX5"].tolist() == [[0, 0, 0, 1]] * 3


@pytest.mark.parametrize("backend", ["reference", "simd"])
def test_attribute_filling_and_current_values(backend: str) -> None:
    src = "!!VP1.0 MOV o[HPOS], v[OPOS]; MOV o[COL0], v[COL0]; MOV o[TEX0], v[TEX0]; END"
    out = vpasm.run(src, {"OPOS": [[1.0], [2.0]], "COL0": [5.0, 6.0, 7.0]}, backend=backend)
    assert out["HPOS"].tolist() == [[1, 0, 0, 1], [2, 0, 0, 1]]  # VertexAttrib1
    assert out["COL0"].tolist() == [[5, 6, 7, 1]] * 2  # a current value, VertexAttrib3
    assert out["TEX0"].tolist() == [[0, 0, 0, 1]] * 2  # never given


@pytest.mark.parametrize("backend", ["reference", "simd"])
@pytest.mark.parametrize(("source", "expected"), [
    (0.0, 10.0), (2.9, 12.0), (-0.5, 9.0), (85.0, 95.0), (86.0, 0.0), (-10.0, 0.0),
    (-11.0, 0.0), (1e30, 0.0), (-1e30, 0.0), (float("nan"), 0.0), (float("inf"), 0.0),
])
def test_relative_addressing(backend: str, source: float, expected: float) -> None:
    src = "!!VP1.0 ARL A0.x, v[WGHT].x; MOV o[HPOS], c[A0.x+10]; END"
    consts = {i: (float(i), 0, 0, 0) for i in range(96)}
    out = vpasm.run(src, {"WGHT": [[source], [source]]}, consts, backend=backend)
    assert out["HPOS"][:, 0].tolist() == [expected, expected]


def test_relative_addressing_per_vertex_in_simd() -> None:
    src = "!!VP1.0 ARL A0.x, v[WGHT].x; MOV o[HPOS], c[A0.x-64]; END"
    consts = {i: (float(i), 1, 2, 3) for i in range(96)}
    w = np.array([[64.0], [159.5], [160.0], [63.9], [100.0]])
    for backend in ("reference", "simd"):
        options = {"chunk": 2} if backend == "simd" else {}  # (the reference has none)
        out = vpasm.run(src, {"WGHT": w}, consts, backend=backend, **options)
        assert out["HPOS"][:, 0].tolist() == [0.0, 95.0, 0.0, 0.0, 36.0]


def test_state_program() -> None:
    prog = (PROGRAMS / "state_normalize.vp").read_text()
    consts = np.zeros((96, 4), dtype=np.float32)
    consts[32] = (3.0, 0.0, 4.0, 9.0)
    new = vpasm.run_state_program(prog, consts)
    assert np.allclose(new[32], (0.6, 0.0, 0.8, 9.0), rtol=1e-6)
    assert consts[32].tolist() == [3.0, 0.0, 4.0, 9.0]  # the caller's table is untouched
    with pytest.raises(InputError, match="vertex state program"):
        vpasm.run(prog)
    with pytest.raises(InputError, match=r"VSP1\.0"):
        vpasm.run_state_program(LECTURE)


@pytest.mark.parametrize(("kwargs", "message"), [
    ({"attributes": {"NRML": np.zeros((4, 5))}}, "k = 1..4"),
    ({"attributes": {"NRML": np.zeros((4, 3)), "OPOS": np.zeros((5, 4))}},
     "different vertex counts"),
    ({"attributes": {"FOO": np.zeros((4, 3))}}, "unknown vertex attribute"),
    ({"attributes": {17: np.zeros((4, 3))}}, "does not exist"),
    ({"constants": {96: (1, 2, 3, 4)}}, r"c\[0\] to c\[95\]"),
    ({"constants": np.zeros((97, 4))}, "96, 4"),
    ({"outputs": ["HPOS", "TEX9"]}, "unknown output"),
    ({"numerics": "sloppy"}, "unknown numerics"),
    ({"backend": "cuda"}, "unknown backend"),
])
def test_bad_inputs_are_clear_errors(kwargs: dict, message: str) -> None:
    with pytest.raises((InputError, ValueError), match=message):
        vpasm.run(LECTURE, **kwargs)


def test_lecture_program_extremes_do_not_crash() -> None:
    rng = np.random.default_rng(5)
    attrs, consts = random_inputs(rng, 2000, True)
    for numerics in ("spec", "fast", "exact"):
        a = vpasm.run(LECTURE, attrs, consts, numerics=numerics, backend="reference")
        b = vpasm.run(LECTURE, attrs, consts, numerics=numerics, backend="simd", chunk=333)
        assert_same_bits(a, b)


@given(floats32(), floats32())
def test_float_inputs_roundtrip_as_given(x: float, y: float) -> None:
    """MOV is exact under fast (outputs' NaNs become the canonical +NaN)."""
    src = "!!VP1.0 MOV o[HPOS], v[0]; END"
    data = np.array([[x, y, 0, 1]], dtype=np.float32)
    out = vpasm.run(src, {0: data}, numerics="fast", backend="simd")["HPOS"]
    expected = np.where(np.isnan(data), np.float32(np.nan), data)
    assert np.array_equal(bits(out), bits(expected))
