"""The trace the teaching page's vertex inspector shows (issue 14, item 3): every operand is the
value the instruction read, also when its destination is one of its plain sources
(``DP3 R3, R0, R3``), under every numerics policy.

The expected values are worked out by hand from the instructions' definitions (small whole
numbers, exact under every policy), not taken from vpasm."""

from __future__ import annotations

import math

import pytest
from conftest import PROGRAMS

import vpasm
from vpasm.sim import policies

POLICIES = policies.names()  # every registered policy, the machine's included

# v[TEX0] = (1, 2, 3, 4), v[TEX1] = (5, 6, 7, 8).
SELF_READS = """!!VP1.0
MOV R0, v[TEX0];
MOV R3, v[TEX1];
DP3 R3, R0, R3;
ADD R3.xy, R3, -R3.yxzw;
MAD R0, R0, R0, R0;
MOV R4, v[TEX2];
RCP R4.x, R4.x;
MOV o[HPOS], R0;
MOV o[TEX0], R3;
MOV o[TEX1], R4;
END
"""


@pytest.mark.parametrize("numerics", POLICIES)
def test_a_destination_that_is_also_a_source_shows_the_value_read(numerics: str) -> None:
    steps = vpasm.trace(SELF_READS, {"TEX0": (1, 2, 3, 4), "TEX1": (5, 6, 7, 8),
                                     "TEX2": (0, 1, 1, 1)}, numerics=numerics)
    dp3, add, mad, _, rcp = steps[2:7]
    # DP3 R3, R0, R3 reads R3 = (5, 6, 7, 8) and writes 1*5 + 2*6 + 3*7 = 38 everywhere.
    assert dp3.operands == ((1, 2, 3, 4), (5, 6, 7, 8))
    assert dp3.result == (38, 38, 38, 38)
    assert dp3.changed == {"R3": ((5, 6, 7, 8), (38, 38, 38, 38))}
    # ADD R3.xy, R3, -R3.yxzw: both operands are R3 as it was, the second swizzled and negated.
    assert add.operands == ((38, 38, 38, 38), (-38, -38, -38, -38))
    assert add.changed == {"R3": ((38, 38, 38, 38), (0, 0, 38, 38))}
    # MAD R0, R0, R0, R0 reads (1, 2, 3, 4) three times: x*x + x.
    assert mad.operands == ((1, 2, 3, 4),) * 3
    assert mad.result == (2, 6, 12, 20)
    # RCP R4.x, R4.x of 0 writes +Inf; the operand shown is the 0 it read (.x replicated).
    assert rcp.operands == ((0, 0, 0, 0),)
    assert math.isinf(rcp.result[0]) and rcp.result[0] > 0
    assert rcp.changed["R4"][1][0] == math.inf


@pytest.mark.parametrize("numerics", POLICIES)
def test_the_determinants_dot_product_reads_the_cross_product(numerics: str) -> None:
    """programs/determinant.vp's ``DP3 R3, R0, R3``: the second operand is the cross product the
    MAD before it wrote, (0,1,2) x (3,1,1) = (-1, 6, -3), and the result det = 2."""
    steps = vpasm.trace((PROGRAMS / "determinant.vp").read_text(),
                        {"OPOS": (0, 0, 0, 1), "TEX0": (1, 2, 3), "TEX1": (0, 1, 2),
                         "TEX2": (3, 1, 1)}, numerics=numerics)
    mad, dp3 = steps[5], steps[6]
    assert mad.text == "MAD R3, R1.yzxw, R2.zxyw, -R3;" and dp3.text == "DP3 R3, R0, R3;"
    assert mad.result[:3] == (-1, 6, -3)
    assert dp3.operands[1] == mad.result
    assert dp3.result == (2, 2, 2, 2)
    assert dp3.changed["R3"][0] == mad.result
