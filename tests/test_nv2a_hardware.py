"""The NV2A model (`vpasm.sim.policies.nv2a`) against the machine: every hardware record and
rounding probe of spec/conformance/nv2a_*.json, and the adder rule against an exact-rational
oracle written here.

Every record judged ``bits`` must come out bit for bit; the machine's approximations (EXP's
and LIT's power, and nv2a_vsh_cpu's unverified LOG/LIT records) bit for bit too, except the
ones listed in NOT_BIT_EXACT, which must stay within their tolerance (spec/DEVIATIONS.md, "The
nv2a model", says why each is listed). The list is strict: a record that becomes bit-exact
fails here until it is taken off.

The oracle: the adder as vsh_rounding_common.h describes it, with ``fractions.Fraction``: each
addend (each product truncated first) cut toward zero to a multiple of 2^-28 of the largest
addend's leading bit, the cut addends summed exactly, the sum truncated to float32. It imports
nothing of the model.
"""

from __future__ import annotations

import math
import struct
from fractions import Fraction
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from vpasm import InputError
from vpasm.sim import policies
from vpasm.sim.numerics import NAMES
from vpasm.sim.policies import nv2a as na
from vpasm.verify import hardware as hw

VECTORS = hw.load()
COMPONENTS = "xyzw"

# The model's EXP and LIT powers are vpasm's exp2/log2, truncated; the machine's are ~12-bit
# approximations nobody has published a bit-exact model of. These records are within
# tolerance, not bit-exact (id, component).
_EXP_Z = ["-1.5", "-2_-23", "-2_-22", "-2_-20", "-1_-_2_-23", "-2_-_2_-22", "-1.5_2_-23",
          "-0.5_-_2_-24", "0xB4000001", "-17_2_-27", "-31_2_-27", "-0.25_-_2_-25",
          "1_+_4_64_-_2_-23", "1_+_32_64_-_2_-23", "1_+_32_64", "1_+_61_64"]
_LIT_Z = ["N.L_1_N.H_2_power_+inf", "N.L_1_N.H_0.5_power_0.5", "N.L_1_N.H_2_power_0.5",
          "N.L_1_N.H_3_power_2", "N.L_1_N.H_1.5_power_2", "N.L_1_N.H_0.75_power_10",
          "N.L_1_N.H_2_power_127.5", "N.L_1_N.H_2_power_128", "N.L_1_N.H_FLT_MAX_power_1",
          *(f"N.L_1_N.H_sqrt_2_power_{p}" for p in (
              "127", "127.9961", "127.9998", "128", "129", "200", "+inf", "-127.9961", "-128",
              "-200", "-inf"))]
NOT_BIT_EXACT: dict[tuple[str, str], str] = {
    **{(f"nv2a_machine.ilu.EXPP.{c}", "z"): "EXP's 2^t approximation" for c in _EXP_Z},
    **{(f"nv2a_machine.ilu.LIT.{c}", "z"): "LIT's power approximation" for c in _LIT_Z},
    ("nv2a_machine.ilu.LOGP.1.5", "z"): "LOG's log2 approximation (unverified record)",
    ("nv2a_machine.ilu.LOGP.FLT_MAX", "z"): "LOG's log2 approximation (unverified record)",
}


def _f32(bits: int) -> float:
    return float(np.uint32(bits).view(np.float32))


def _within(got: int, want: int, tolerance: float) -> bool:
    """nv2a_vsh_cpu's rule: both finite normal numbers of one sign, relative error within."""
    def normal(b: int) -> bool:
        return 0 < (b >> 23) & 0xFF < 255
    if not (normal(got) and normal(want)) or (got ^ want) >> 31:
        return False
    return abs(_f32(got) - _f32(want)) <= tolerance * abs(_f32(want))


@pytest.mark.parametrize("vector", VECTORS, ids=[v.id for v in VECTORS])
def test_record_on_model(vector: hw.Vector) -> None:
    got = hw.model_vector(vector)
    problems = []
    for i, want in enumerate(vector.expect):
        if want is None:
            continue
        comp = COMPONENTS[i]
        line = f"{comp}: model 0x{got[i]:08X}, machine 0x{want:08X}"
        if (vector.id, comp) in NOT_BIT_EXACT:
            if got[i] == want:
                problems.append(f"{line} is bit-exact now: take it off NOT_BIT_EXACT")
            elif not _within(got[i], want, vector.tolerance[comp]):
                problems.append(f"{line} beyond the tolerance {vector.tolerance[comp]}")
        elif got[i] != want:
            problems.append(line)
    assert not problems, f"{vector.op} [{vector.case}]:\n  " + "\n  ".join(problems)


def test_vectors_cover_every_record() -> None:
    """All 1,309 hardware records and 40 probe results are pinned, each listed miss exists and
    is an approximation."""
    pinned = [(v.id, COMPONENTS[i]) for v in VECTORS for i, t in enumerate(v.expect)
              if t is not None]
    machine = [p for p in pinned if p[0].startswith("nv2a_machine.")]
    assert len(machine) == 1309 and len(pinned) - len(machine) == 40
    by_key = {(v.id, c): v for v in VECTORS for c in v.check}
    for key in NOT_BIT_EXACT:
        assert key in by_key, key
        assert by_key[key].check[key[1]] != "bits", key


def test_model_report() -> None:
    """The harness's report on the model: every record exact or (for NOT_BIT_EXACT) within
    tolerance, shares as counted."""
    rep = hw.report(None, VECTORS)
    assert not rep.misses(), [m.describe() for m in rep.misses()]
    assert {(r.vector, r.component) for r in rep.approximations()} == set(NOT_BIT_EXACT)
    assert rep.share() == pytest.approx(1 - len(NOT_BIT_EXACT) / len(rep.results))
    assert "nv2a model" in hw.shares_table([rep])


def test_harness_runs_every_policy() -> None:
    """Each policy runs the rounding probes through vpasm.run and is judged: the spec's
    round-toward-zero misses the probe the 29-bit window decides (1 - (2^-24 + 2^-29))."""
    probes = [v for v in VECTORS if v.group == "rounding"]
    for name in NAMES:
        rep = hw.report(name, probes)
        assert len(rep.results) == 40
        outcome = {r.label: r.outcome for r in rep.results}
        assert set(outcome.values()) <= set(hw.OUTCOMES)
    spec = hw.report(NAMES[0], probes)
    by_label = {r.label: r for r in spec.results}
    window = by_label["ADD [1 - (2^-24 + 2^-29)].x"]
    assert window.outcome == "miss" and window.got == 0x3F7FFFFE


def test_load_errors(tmp_path: Path) -> None:
    """A missing file, a file that is not JSON and a vector that is not one are InputErrors
    that name the file."""
    with pytest.raises(InputError, match="cannot read"):
        hw.load(tmp_path)
    bad = tmp_path / "nv2a_machine.json"
    bad.write_text("{")
    with pytest.raises(InputError, match=r"nv2a_machine\.json:1: not JSON"):
        hw.load(tmp_path, files=[bad.name])
    bad.write_text("[]")
    with pytest.raises(InputError, match="no list of vectors"):
        hw.load(tmp_path, files=[bad.name])
    bad.write_text('{"vectors": [{"id": 1}]}')
    with pytest.raises(InputError, match=r"nv2a_machine\.json vector 0: not a hardware vector"):
        hw.load(tmp_path, files=[bad.name])


# ----------------------------------------------------------------------------- named facts
# The rules the issue names, on the scalar functions directly (each also a record above).

def _bits(x: object) -> int:
    return int(np.float32(x).view(np.uint32))


def _v(bits: int) -> np.float32:
    return np.uint32(bits).view(np.float32)


@pytest.mark.parametrize(("fn", "args", "want"), [
    (na.add, (0x3F800000, 0xB3840000), 0x3F7FFFFF),  # 1 - (2^-24 + 2^-29)
    (na.add, (0x80000000, 0x80000000), 0x00000000),  # -0 + -0 = +0
    (na.add, (0x7F800000, 0xFF800000), 0x7FFFFFFF),
    (na.min, (0x80000000, 0x00000000), 0x80000000),  # MIN(-0, +0) = -0
    (na.min, (0x7FFFFFFF, 0x3FC00000), 0x3FC00000),
    (na.max, (0x3FC00000, 0x7FA5A5A5), 0x7FA5A5A5),  # a signalling NaN's bits pass
    (na.mov, (0x7FA5A5A5,), 0x7FA5A5A5),
    (na.mov, (0x00400000,), 0x00400000),
    (na.neg, (0x7FFFFFFF,), 0xFFFFFFFF),
    (na.sge, (0x00000000, 0x00400000), 0x00000000),  # SGE(+0, denormal) = 0
    (na.rcc, (0x42200000,), 0x3CCCCCCC),  # RCC(40)
    (na.rsq, (0x41600000,), 0x3E88D676),  # RSQ(14)
    (na.mad, (0x7F7FFFFF, 0x40000000, 0xFF7FFFFF), 0x00000000),  # not fused
    (na.dp4, (0x4F800000, 0xCF800000, 0x2F800000, 0, 0x3F800000, 0x3F800000, 0x3F800000, 0),
     0x00000000),  # 2^32 - 2^32 + 2^-32 = 0
    (na.mul, (0x80000000, 0x7FC00000), 0x00000000),  # 0 * NaN = +0
    (na.abs, (0xFFC00000,), 0x7FC00000),
    (na.sub, (0x3F800000, 0x33840000), 0x3F7FFFFF),  # 1 - (2^-24 + 2^-29), as ADD
    (na.sub, (0x80000000, 0x00000000), 0x00000000),  # -0 - +0 = +0
])
def test_named_rule(fn: object, args: tuple[int, ...], want: int) -> None:
    assert _bits(hw.call(fn, *map(_v, args))) == want


def test_exp_and_arl_rules() -> None:
    tiny = hw.call4(na.exp, _v(0xB3800000))  # -2^-24
    assert [_bits(x) for x in tiny] == [0x3F800000] * 4
    nan = hw.call4(na.exp, _v(0xFFC00000))
    assert [_bits(x) for x in nan] == [0x7F800000, 0xFFC00000, 0x7FFFFFFF, 0x3F800000]
    assert _bits(hw.call4(na.exp, _v(0xB4400000))[1]) == 0x3F7FFFFC  # y on the 2^-23 grid
    assert _bits(hw.call4(na.exp, _v(0x33800000))[1]) == 0x33800000  # exact for t > 0
    assert na.arl(_v(0x80400000)) == 0 and na.arl(_v(0x3FC00000)) == 1
    assert na.arl(_v(0x7FC00000)) == na.ARL_MAX and na.arl(_v(0xFF800000)) == na.ARL_MIN


# ----------------------------------------------------------------------------- the oracle

def _value(bits: int) -> Fraction:
    """A finite float32 as a Fraction, a denormal read as zero (the machine's DAZ)."""
    sign = -1 if bits >> 31 else 1
    e = (bits >> 23) & 0xFF
    if e == 0:
        return Fraction(0)
    return sign * Fraction((bits & 0x7FFFFF) | 0x800000) * Fraction(2) ** (e - 150)


def _lead(q: Fraction) -> int:
    """The exponent of q's leading bit (q != 0)."""
    q = abs(q)
    e = q.numerator.bit_length() - q.denominator.bit_length()
    while Fraction(2) ** e > q:
        e -= 1
    while Fraction(2) ** (e + 1) <= q:
        e += 1
    return e


def _trunc(q: Fraction, unit: Fraction) -> Fraction:
    """q cut toward zero to a multiple of unit."""
    n = abs(q) // unit
    return (n if q >= 0 else -n) * unit


def _to_f32(q: Fraction) -> int:
    """q truncated toward zero to float32 bits: +0 for an exact 0, a zero of q's sign below
    2^-126, +-FLT_MAX past it."""
    if q == 0:
        return 0
    sign = 0x80000000 if q < 0 else 0
    e = _lead(q)
    if e < -126:
        return sign
    if e > 127:
        return sign | 0x7F7FFFFF
    m = int(_trunc(abs(q), Fraction(2) ** (e - 23)) / Fraction(2) ** (e - 23))
    return sign | ((e + 127) << 23) | (m & 0x7FFFFF)


def oracle_sum(addends: list[int]) -> int:
    values = [_value(b) for b in addends]
    nonzero = [v for v in values if v != 0]
    if not nonzero:
        return 0
    unit = Fraction(2) ** (max(_lead(v) for v in nonzero) - 28)
    return _to_f32(sum((_trunc(v, unit) for v in values), Fraction(0)))


def oracle_mul(a: int, b: int) -> int:
    p = _value(a) * _value(b)
    return 0 if p == 0 else _to_f32(p)


def _float_bits(exponent: int, significand: int, negative: bool) -> int:
    return (0x80000000 if negative else 0) | ((exponent + 127) << 23) | significand


@st.composite
def spread(draw: st.DrawFn, n: int, base: tuple[int, int] = (-60, 60)) -> list[int]:
    """n float32 bit patterns whose exponents lie within 40 of the first's (0 to 40 apart)."""
    e0 = draw(st.integers(*base))
    out = []
    for _ in range(n):
        d = draw(st.integers(0, 40))
        out.append(_float_bits(e0 - d, draw(st.integers(0, 0x7FFFFF)), draw(st.booleans())))
    return draw(st.permutations(out))


@settings(max_examples=400, deadline=None)
@given(spread(2))
def test_add_against_oracle(ops: list[int]) -> None:
    got = _bits(hw.call(na.add, *map(_v, ops)))
    assert got == oracle_sum(ops), [hex(x) for x in ops]


@settings(max_examples=300, deadline=None)
@given(spread(2, (-30, 30)), spread(1, (-60, 60)))
def test_mad_against_oracle(ab: list[int], c: list[int]) -> None:
    got = _bits(hw.call(na.mad, _v(ab[0]), _v(ab[1]), _v(c[0])))
    assert got == oracle_sum([oracle_mul(ab[0], ab[1]), c[0]]), [hex(x) for x in ab + c]


@st.composite
def dot_operands(draw: st.DrawFn) -> tuple[list[int], list[int]]:
    """Four products whose exponents differ by 0 to 40: a with spread exponents, b near 1."""
    a = draw(spread(4, (-40, 40)))
    b = [_float_bits(draw(st.integers(-1, 0)), draw(st.integers(0, 0x7FFFFF)),
                     draw(st.booleans())) for _ in range(4)]
    return a, b


@settings(max_examples=300, deadline=None)
@given(dot_operands())
def test_dp4_against_oracle(ops: tuple[list[int], list[int]]) -> None:
    a, b = ops
    got = _bits(hw.call(na.dp4, *map(_v, a), *map(_v, b)))
    want = oracle_sum([oracle_mul(x, y) for x, y in zip(a, b, strict=True)])
    assert got == want, ([hex(x) for x in a], [hex(x) for x in b])


def test_oracle_knows_the_probes() -> None:
    """The oracle itself on the adder's named cases (so a broken oracle fails here, not just
    disagrees with the model)."""
    assert oracle_sum([0x3F800000, 0xB3840000]) == 0x3F7FFFFF
    assert oracle_sum([0x4F800000, 0xCF800000, 0x2F800000]) == 0
    assert oracle_sum([0x3F800000, 0x31800000, 0xBF800000]) == 0x31800000
    assert oracle_sum([0x80000000, 0x80000000]) == 0
    assert oracle_mul(0xBF800800, 0x3F800C00) == 0xBF801400
    x = struct.unpack("<I", struct.pack("<f", -102.329994))[0]
    assert oracle_sum([0xC0151EB8, 0xC2C80000]) == x and math.isfinite(_f32(x))


def test_summary_lists_every_policy_and_the_model() -> None:
    sample = ([v for v in VECTORS if v.op in ("ADD", "MIN")][:10]
              + [v for v in VECTORS if v.group == "rounding"][:10])
    text = hw.summary(vectors=sample)
    assert "hardware records:" in text and "rounding probes:" in text
    rows = [line.split("  ")[0] for line in text.splitlines()]
    for name in (*NAMES, hw.MODEL):
        assert rows.count(name) == 2, name


#: One vector of each op, for the compiled tier (a kernel per program costs a compile).
_ONE_PER_OP = list({v.op: v for v in VECTORS}.values())


@pytest.mark.parametrize(("backend", "options", "vectors"), [
    ("reference", {}, VECTORS),
    ("simd", {"jit": "never"}, VECTORS),
    ("simd", {"jit": "always"}, _ONE_PER_OP),
], ids=["reference", "numpy-plan", "compiled"])
def test_the_nv2a_policy_is_the_model_on_every_tier(backend: str, options: dict[str, object],
                                                    vectors: list[hw.Vector]) -> None:
    """Issue 23: ``vpasm.run(..., numerics="nv2a")`` computes the model's bits on every
    tier, every hardware record and rounding probe (so it is bit-exact wherever the model is,
    and the policy adds nothing of its own)."""
    name = policies.machine()
    assert name is not None
    differ = []
    for v in vectors:
        got, want = hw.run_vector(v, name, backend=backend, **options), hw.model_vector(v)
        for i, pinned in enumerate(v.expect):
            if pinned is not None and got[i] != want[i]:
                differ.append(f"{v.id}.{COMPONENTS[i]}: 0x{got[i]:08X} != 0x{want[i]:08X}")
    assert not differ, differ[:10]
