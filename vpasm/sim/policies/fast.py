"""``fast``: plain IEEE float32, the fastest policy.

Round to nearest, denormals kept, ``0 * Inf = NaN``, NaN results as the CPU makes them (a run's
outputs then get the canonical NaN, so they do not depend on how the vertices were chunked).
MIN and MAX are IEEE 754-2019's minimum and maximum: a NaN operand gives NaN, and -0 is below
+0 (so ``MAX(a, -a)`` is ``ABS(a)``, which NV2A microcode relies on: it has no ABS). SLT/SGE are
IEEE comparisons (NaN compares false, -0 equals +0). EXP.z, LOG.z and LIT's power are vpasm's
own float32 functions (`vpasm.sim.fmath`: correctly rounded exp2/log2, pow within 0.51 ulp);
the special values of EXP and LOG are still the spec's. MAD and the dot products round each
product and each sum (no fused multiply-add).
"""

from __future__ import annotations

import numpy as np

from .. import fmath
from .common import (
    always_inline,
    arl,
    f32_bits,
    f32_from_bits,
    identity,
    jit,
    lit_base,
    lit_clamp,
    lit_of,
    lit_y,
    log_parts,
    negate,
    rcc_clamp,
)
from .constants import F0, F_INF


@jit
def add(a: np.float32, b: np.float32) -> np.float32:
    always_inline()
    return a + b


@jit
def sub(a: np.float32, b: np.float32) -> np.float32:
    always_inline()
    return a - b


@jit
def mul(a: np.float32, b: np.float32) -> np.float32:
    always_inline()
    return a * b


@jit
def minimum(a: np.float32, b: np.float32) -> np.float32:
    """IEEE 754-2019 minimum: NaN propagates; of two equal zeros, -0."""
    always_inline()
    r = a if ((a < b) | (a != a)) else b
    return f32_from_bits(f32_bits(a) | f32_bits(b)) if a == b else r


@jit
def maximum(a: np.float32, b: np.float32) -> np.float32:
    """IEEE 754-2019 maximum: NaN propagates; of two equal zeros, +0."""
    always_inline()
    r = a if ((a > b) | (a != a)) else b
    return f32_from_bits(f32_bits(a) & f32_bits(b)) if a == b else r


@jit
def slt(a: np.float32, b: np.float32) -> np.float32:
    always_inline()
    return np.float32(1.0) if a < b else F0


@jit
def sge(a: np.float32, b: np.float32) -> np.float32:
    always_inline()
    return np.float32(1.0) if a >= b else F0


@jit
def absolute(a: np.float32) -> np.float32:
    always_inline()
    return abs(a)


@jit
def rcp(a: np.float32) -> np.float32:
    always_inline()
    return np.float32(1.0) / a


@jit
def rsq(a: np.float32) -> np.float32:
    always_inline()
    return np.float32(1.0) / np.sqrt(abs(a))


@jit
def rcc(a: np.float32) -> np.float32:
    always_inline()
    return rcc_clamp(np.float32(1.0) / a)


@jit
def exp(t: np.float32) -> tuple[np.float32, np.float32, np.float32]:
    """q.x = 2^floor(t) from its bits (gradual underflow: zero only below -149), q.y = t -
    floor(t), q.z = q.x * exp2(q.y); the spec's special values where q.x is 0 or +Inf; NaN
    passes through."""
    always_inline()
    fl = np.floor(t)
    if fl != fl:
        return t, t, t
    if fl > 127:
        return F_INF, F0, F_INF
    if fl < -149:
        return F0, F0, F0
    k = np.int32(fl)
    qx = f32_from_bits((k + np.int32(127)) << np.int32(23)) if k >= -126 else \
        f32_from_bits(np.int32(1) << (k + np.int32(149)))
    qy = t - fl
    return qx, qy, qx * fmath.exp2_32(qy)


@jit
def log(t: np.float32) -> tuple[np.float32, np.float32, np.float32]:
    """LOG in float32 with the spec's special values; denormals give exponents below -126."""
    always_inline()
    a = abs(t)
    return log_parts(a, fmath.log2_32(a))


@jit
def lit_general(y: np.float32, w: np.float32) -> np.float32:
    """LIT's power of a clamped base and a power that is no small integer: vpasm's own float32
    pow (2^(w log2 y), short series in float64)."""
    always_inline()
    return fmath.pow_32(y, lit_clamp(w))


#: The clamps, then x > 0 ? |y|^w : 0, with y^0 = 1 for every y.
lit = lit_of(lit_y, lit_base, lit_general, identity)

OPS = {
    "condition": identity, "neg": negate, "add": add, "sub": sub, "mul": mul,
    "min": minimum, "max": maximum, "slt": slt, "sge": sge, "abs": absolute,
    "rcp": rcp, "rsq": rsq, "rcc": rcc, "exp": exp, "log": log, "lit": lit, "arl": arl,
    "lit_y": lit_y, "lit_base": lit_base, "lit_general": lit_general, "lit_round": identity,
}
