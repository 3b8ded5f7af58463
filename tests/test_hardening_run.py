"""Issue 11, the run API (`vpasm.run`): every bad input is one `InputError` naming it, never a
Python error or a silent guess; the input rules of spec/ISA.md §11 hold."""

from __future__ import annotations

import warnings
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import vpasm
from vpasm import InputError
from vpasm.sim import runtime

PROGRAM = "!!VP1.0\nMOV o[HPOS], v[OPOS];\nMUL o[COL0], c[0], v[COL0];\nEND\n"


def test_run_none_program_is_input_error() -> None:
    with pytest.raises(InputError, match=r"program: expected program text .* not NoneType"):
        vpasm.run(None)  # type: ignore[arg-type]
    with pytest.raises(InputError, match="not int"):
        vpasm.run(123)  # type: ignore[arg-type]
    # The other text forms are text: they parse like bytes.
    assert vpasm.run(bytearray(PROGRAM.encode()))["HPOS"].shape == (1, 4)


@pytest.mark.parametrize("numerics", ["bogus", 3, "SPEC", b"spec"])
def test_run_bogus_numerics_is_input_error(numerics: Any) -> None:
    with pytest.raises(InputError, match=r"unknown numerics policy .*spec, fast, exact"):
        vpasm.run(PROGRAM, numerics=numerics)


def test_run_numerics_none_is_the_default_policy() -> None:
    """numerics=None (every API's default) is the registry's default policy, spec."""
    from vpasm.sim import policies

    a = vpasm.run(PROGRAM, numerics=None)
    b = vpasm.run(PROGRAM, numerics=policies.default())
    assert policies.default() == "spec"
    assert all(np.array_equal(a[k].view(np.uint32), b[k].view(np.uint32)) for k in a)


@pytest.mark.parametrize(("backend", "numerics"), [
    *[(b, p) for b in ("simd", "reference") for p in ("spec", "fast", "exact")],
    *[pytest.param("gl", p, marks=pytest.mark.gl) for p in ("spec", "fast")],  # not exact
])
def test_run_zero_vertices_gives_empty_outputs(backend: str, numerics: str) -> None:
    """Issue 11: `run(..., {"OPOS": np.zeros((0, 4))})` raised IndexError; n = 0 is empty
    outputs (spec/ISA.md §11), from per-vertex data or from n=0."""
    lecture = vpasm.parse(open(_lecture()).read())
    dtype = np.float64 if numerics == "exact" else np.float32
    for kwargs in ({"attributes": {"OPOS": np.zeros((0, 4)), "NRML": np.zeros((0, 3))}},
                   {"n": 0}):
        out = vpasm.run(lecture, numerics=numerics, backend=backend, **kwargs)
        assert set(out) == {"HPOS", "COL0"}
        assert all(a.shape == (0, 4) and a.dtype == dtype for a in out.values())


def _lecture() -> str:
    from pathlib import Path

    return str(Path(__file__).resolve().parent.parent / "programs" / "lecture_lighting.vp")


@pytest.mark.parametrize(("kwargs", "message"), [
    ({"n": "3"}, r"vertex count n='3': expected a whole number, not str"),
    ({"n": True}, r"not a bool"),
    ({"n": -1}, r"vertex count -1 is negative"),
    ({"n": None, "attributes": {"²": [1, 2, 3, 4]}}, r"unknown vertex attribute '²'"),
    ({"attributes": {"٠": [1, 2, 3, 4]}}, r"unknown vertex attribute '٠'"),
    ({"attributes": {"v[٣]": [1.0]}}, r"unknown vertex attribute"),
    ({"constants": "abc"}, r"constants: expected numbers, not a str \('abc'\)"),
    ({"constants": {"c[²]": 1.0}}, r"constant 'c\[²\]': program parameters are c\[0\] to"),
    ({"constants": {0: "abc"}}, r"c\[0\]: expected numbers, not a str"),
    ({"constants": {0: None}}, r"c\[0\]: expected numbers"),
    ({"constants": {1.5: 1.0}}, r"constant 1.5: name a program parameter"),
    ({"attributes": {"OPOS": [[1, 2], [1, 2, 3]]}}, r"v\[0\]: not an array of numbers"),
    ({"constants": {0: [[1], [2, 3]]}}, r"c\[0\]: not an array of numbers"),
    ({"attributes": [1, 2, 3]}, r"attributes: expected a mapping"),
    ({"outputs": 3.5}, r"outputs: expected output names"),
    ({"backend": None}, r"unknown backend None"),
])
def test_run_bad_types_are_input_errors(kwargs: dict[str, Any], message: str) -> None:
    """Issue 11: n="3", attribute key "²", constants "abc" and ragged lists raised ValueError
    or TypeError; the Unicode digit "٠" was register 0."""
    with pytest.raises(InputError, match=message):
        vpasm.run(PROGRAM, **kwargs)


@pytest.mark.parametrize("n", [2.5, 2.0, np.float64(3.0)])
def test_run_fractional_n_is_refused(n: float) -> None:
    """Issue 11: n=2.5 ran 2 vertices. A vertex count is a whole number, not a float."""
    with pytest.raises(InputError, match="expected a whole number, not float"):
        vpasm.run(PROGRAM, n=n)  # type: ignore[arg-type]
    assert vpasm.run(PROGRAM, n=np.int64(3))["HPOS"].shape == (3, 4)


def test_run_outputs_as_one_name() -> None:
    """Issue 11: outputs="HPOS" was read letter by letter ('H'). One name is one output."""
    assert list(vpasm.run(PROGRAM, outputs="HPOS")) == ["HPOS"]
    assert list(vpasm.run(PROGRAM, outputs="o[COL0]")) == ["COL0"]
    assert list(vpasm.run(PROGRAM, outputs=0)) == ["HPOS"]
    assert list(vpasm.run(PROGRAM, outputs=("COL0", "HPOS"))) == ["COL0", "HPOS"]
    with pytest.raises(InputError, match="unknown output register 'HPOS,COL0'"):
        vpasm.run(PROGRAM, outputs="HPOS,COL0")


@pytest.mark.parametrize(("value", "message"), [
    (["1", "2", "3", "4"], "expected numbers, got strings"),
    (np.array(["1.5"]), "expected numbers, got strings"),
    ([True, False], "expected numbers, got bools"),
    (np.ones(4, dtype=bool), "expected numbers, got bools"),
    ([1.0, None, 2.0], "expected numbers, got None among them"),
    (np.array([1.0, None], dtype=object), "expected numbers, got None among them"),
    ([1.0, "x"], "expected numbers, got strings"),
    (np.array([1, 2], dtype="datetime64[s]"), "expected numbers, got dates"),
])
def test_run_non_numeric_attributes_are_refused(value: Any, message: str) -> None:
    """Issue 11: numeric strings, bools and objects holding None (which became NaN) were
    accepted as attributes."""
    with pytest.raises(InputError, match=rf"attribute v\[0\]: {message}"):
        vpasm.run(PROGRAM, {"OPOS": value})
    with pytest.raises(InputError, match=rf"c\[0\]: {message}"):
        vpasm.run(PROGRAM, constants={0: value})


def test_run_complex_attributes_are_refused() -> None:
    """Issue 11: complex arrays lost their imaginary part with only a ComplexWarning."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(InputError, match=r"v\[0\]: expected real numbers, got complex"):
            vpasm.run(PROGRAM, {"OPOS": np.array([1 + 2j, 1, 0, 1])})
        with pytest.raises(InputError, match="constants: expected real numbers, got complex"):
            vpasm.run(PROGRAM, constants=np.zeros((96, 4), dtype=complex))


@pytest.mark.parametrize("rows", [1, 10, 95, 97])
def test_run_constants_table_must_have_96_rows(rows: int) -> None:
    """Issue 11: a (95, 4) or (10, 4) table was accepted silently, a (97, 4) one refused. The
    rule: a table has all 96 rows (a few parameters go in a mapping)."""
    with pytest.raises(InputError, match=rf"constants: expected a \(96, 4\) array, one row per "
                       rf"program parameter c\[0\]..c\[95\], got shape \({rows}, 4\)"):
        vpasm.run(PROGRAM, constants=np.ones((rows, 4)))
    table = np.zeros((96, 4))
    table[0] = (2, 3, 4, 5)
    col = vpasm.run(PROGRAM, {"COL0": [1.0, 1.0, 1.0, 1.0]}, constants=table)["COL0"]
    assert col.tolist() == [[2, 3, 4, 5]]


def test_run_gl_exact_is_refused() -> None:
    """Issue 11: gl + exact returned float32 values labelled exact."""
    with pytest.raises(InputError, match=r"the gl backend computes in float32.*'exact'"):
        vpasm.run(PROGRAM, backend="gl", numerics="exact")


def test_run_memory_estimate_refuses_before_allocating(monkeypatch: pytest.MonkeyPatch) -> None:
    """Issue 11: 1e9 vertices ran up to 15.7 GB and died. The run is refused first, with the
    memory it needs and the memory there is."""
    with pytest.raises(InputError, match=r"10000000000000 vertices on simd \(2 outputs, "
                       r"numerics spec\) would need about 2\d\d\.\d TiB of memory, but .* is "
                       r"available"):
        vpasm.run(PROGRAM, n=10**13)  # 320 TB: more than any machine has
    monkeypatch.setattr(runtime, "available_memory", lambda: 100 << 20)
    with pytest.raises(InputError, match=r"would need about 152\.6 MiB of memory, but "
                       r"100\.0 MiB is available"):
        vpasm.run(PROGRAM, n=5_000_000)  # HPOS and COL0, 16 bytes a vertex each
    # Outputs written into the caller's buffers need nothing more.
    buffers = {"HPOS": np.empty((5_000_000, 4), np.float32),
               "COL0": np.empty((5_000_000, 4), np.float32)}
    vpasm.run(PROGRAM, n=5_000_000, out=buffers)
    # The reference executor keeps every register as arrays: it is held to more.
    with pytest.raises(InputError, match="on reference"):
        vpasm.run(PROGRAM, n=2_000_000, backend="reference")
    vpasm.run(PROGRAM, n=2_000_000)


def test_run_nan_and_inf_inputs_are_taken() -> None:
    """spec/ISA.md §11: NaN and ±Inf are values the machine holds, in attributes and program
    parameters alike (the CLI takes them too: test_cli_bad_args_run)."""
    out = vpasm.run(PROGRAM, {"OPOS": [np.nan, np.inf, -np.inf, 1.0], "COL0": [1.0] * 4},
                    constants={0: (np.nan, np.inf, 1.0, 2.0)}, numerics="fast")
    assert np.isnan(out["HPOS"][0, 0]) and out["HPOS"][0, 1] == np.inf
    assert np.isnan(out["COL0"][0, 0]) and out["COL0"][0, 1] == np.inf


@pytest.mark.parametrize("value", [1e40, -3.5e38, 2.0**128 - 2.0**103])
def test_run_values_beyond_float32_are_refused(value: float) -> None:
    """Issue 11: attribute values past FLT_MAX became Inf without a word, and --const
    c[38]=1e40 printed NumPy's overflow warning. A finite value float32 cannot hold is refused,
    naming where it is; the largest that rounds to FLT_MAX is taken."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(InputError, match=rf"attribute v\[0\]: vertex 1 component z: "
                           rf"{value:g}".replace("+", r"\+") + " is beyond float32's range"):
            vpasm.run(PROGRAM, {"OPOS": np.array([[0, 0, 0, 1], [0, 0, value, 1.0]])})
        with pytest.raises(InputError, match=r"c\[38\]: component y: .* beyond float32's"):
            vpasm.run(PROGRAM, constants={38: (0.0, value)})
        table = np.zeros((96, 4))
        table[5, 3] = value
        with pytest.raises(InputError, match=r"constants: c\[5\]\.w = .* beyond float32's"):
            vpasm.run(PROGRAM, constants=table)
        below = np.nextafter(2.0**128 - 2.0**103, 0.0)  # rounds to FLT_MAX
        out = vpasm.run(PROGRAM, {"OPOS": [below]}, numerics="fast")["HPOS"]
        assert out[0, 0] == np.finfo(np.float32).max


_SCALARS = st.one_of(st.none(), st.booleans(), st.text(max_size=3), st.integers(),
                     st.floats(), st.complex_numbers(), st.binary(max_size=2))
_VALUES = st.recursive(_SCALARS, lambda inner: st.lists(inner, max_size=5), max_leaves=12)


@settings(max_examples=300, deadline=None)
@given(value=_VALUES, key=st.one_of(st.integers(-2, 20), st.text(max_size=6)))
def test_run_any_attribute_is_a_result_or_input_error(value: Any, key: Any) -> None:
    """Whatever is given as an attribute or a parameter, the answer is outputs or InputError."""
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for kwargs in ({"attributes": {key: value}}, {"constants": {key: value}},
                       {"constants": value}, {"n": value}, {"outputs": value}):
            try:
                vpasm.run(PROGRAM, **kwargs)
            except InputError:
                pass
