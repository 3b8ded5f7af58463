"""Issue 27 item 6: a constant keeps its bits exactly, a signalling NaN's payload included, on
every policy and executor tier, with no NumPy cast warning (the table used to go through a
float64 cast that set the quiet bit: 0x7F800001 -> 0x7FC00001)."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import vpasm
from vpasm.sim import numerics as nm
from vpasm.sim.numerics import NAMES
from vpasm.sim.runtime import exact_cast, prepare

# A signalling NaN, a negative signalling NaN with a wider payload, a quiet NaN with a payload,
# and 1.0 (the control).
BITS32 = [0x7F800001, 0xFF800123, 0x7FC00005, 0x3F800000]
VALUES32 = np.array(BITS32, dtype=np.uint32).view(np.float32)


def widened(bits32: int) -> int:
    """float32 bits -> the float64 bits of the same value, NaN payload moved bit for bit
    (written out here from the IEEE 754 layouts, not with the code under test)."""
    sign, exponent, mantissa = bits32 >> 31, (bits32 >> 23) & 0xFF, bits32 & 0x7FFFFF
    if exponent == 0xFF:
        return sign << 63 | 0x7FF << 52 | mantissa << 29
    assert bits32 == 0x3F800000
    return 0x3FF0000000000000


def expected_bits(dtype: np.dtype) -> list[int]:
    return BITS32 if dtype == np.float32 else [widened(b) for b in BITS32]


def bits(a: np.ndarray) -> list[int]:
    return [int(x) for x in a.view(np.uint32 if a.dtype == np.float32 else np.uint64)]


@pytest.mark.parametrize("numerics", NAMES)
@pytest.mark.parametrize("given", ["dict", "float32 table", "float64 table"])
def test_hardening2_item06_constant_table_keeps_nan_bits(numerics: str, given: str) -> None:
    if given == "dict":
        constants: object = {7: VALUES32}
    else:
        # a float64 table holding the widened bits narrows back to them exactly
        dtype = np.float32 if given == "float32 table" else np.float64
        table = np.zeros((96, 4), dtype)
        table[7] = VALUES32 if dtype == np.float32 else np.array(
            [widened(b) for b in BITS32], dtype=np.uint64).view(np.float64)
        constants = table
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        inputs = prepare("!!VP1.0\nMOV o[HPOS], c[7];\nEND", None, constants, None, numerics)
    dtype = nm.get(numerics).dtype
    assert inputs.constants.dtype == dtype
    assert bits(inputs.constants[7]) == expected_bits(dtype)


def test_hardening2_item06_float64_nan_payload_narrows() -> None:
    """A float64 NaN whose payload fits float32 narrows exactly (signalling stays signalling);
    one with payload bits below float32's keeps its top 23 bits and is made quiet."""
    fits = np.array([0x7FF0000020000000, 0xFFF0002460000000], dtype=np.uint64).view(np.float64)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert bits(exact_cast(fits, np.float32)) == [0x7F800001, 0xFF800123]
        loose = np.array([0x7FF0000000000001], dtype=np.uint64).view(np.float64)
        assert bits(exact_cast(loose, np.float32)) == [0x7FC00000]
        big_endian = VALUES32.astype(">f4")
        assert bits(exact_cast(big_endian, np.float64)) == [widened(b) for b in BITS32]


TIERS = [("reference", {}), ("simd", {"jit": "never"}), ("simd", {"jit": "always"})]


def moves(values: np.ndarray, numerics: str, backend: str, options: dict
          ) -> dict[str, np.ndarray]:
    """``values`` moved to o[HPOS] from c[0], to o[COL0] from a per-vertex attribute and to
    o[COL1] from a current value, over 600 vertices, with any NumPy warning an error."""
    src = "!!VP1.0\nMOV o[HPOS], c[0];\nMOV o[COL0], v[3];\nMOV o[COL1], v[4];\nEND"
    n = 600
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        return vpasm.run(src, {3: np.tile(values, (n, 1)), 4: values}, {0: values},
                         ["HPOS", "COL0", "COL1"], numerics, backend, n, **options)


@pytest.mark.parametrize("numerics", NAMES)
@pytest.mark.parametrize(("backend", "options"), TIERS, ids=["reference", "plan", "compiled"])
def test_hardening2_item06_constant_runs_like_attribute(numerics: str, backend: str,
                                                         options: dict) -> None:
    """MOV of the constant gives the same bits as MOV of the same values given as a per-vertex
    attribute or a current value, whatever each policy does with NaNs in its outputs; under
    spec (which moves data untouched) they are the given bits themselves."""
    out = moves(VALUES32, numerics, backend, options)
    hpos = bits(out["HPOS"][-1])
    assert hpos == bits(out["COL0"][-1]) == bits(out["COL1"][-1])
    assert bits(out["HPOS"][0]) == hpos
    if numerics == "spec":
        assert hpos == BITS32


# float64 NaNs: a signalling one whose payload fits float32, a negative one that does not (its
# narrowing keeps the top bits, made quiet), a quiet one, and 1.0.
BITS64 = [0x7FF0000020000000, 0xFFF0000000000123, 0x7FF8000000000000 | (5 << 29),
          0x3FF0000000000000]
VALUES64 = np.array(BITS64, dtype=np.uint64).view(np.float64)


@pytest.mark.parametrize("numerics", NAMES)
@pytest.mark.parametrize(("backend", "options"), TIERS, ids=["reference", "plan", "compiled"])
@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_hardening2_item06_attributes_keep_nan_bits_on_every_tier(
        numerics: str, backend: str, options: dict, dtype: type) -> None:
    """Attributes are not converted before a run (that scan read them twice): each tier
    converts what it loads, the fused kernels in their own loop. Per-vertex data and a current
    value of either dtype give the bits the constant table gives (`exact_cast`) on every tier."""
    values = VALUES32 if dtype == np.float32 else VALUES64
    out = moves(values, numerics, backend, options)
    ref = moves(values, numerics, "reference", {})
    hpos = bits(out["HPOS"][-1])
    assert hpos == bits(out["COL0"][-1]) == bits(out["COL1"][-1]) == bits(ref["COL0"][0])
    assert bits(out["COL0"][0]) == hpos
    if numerics == "spec":  # spec moves data untouched: the given bits, narrowed exactly
        dt = nm.get("spec").dtype
        assert hpos == bits(exact_cast(values, dt))
