"""``exact``: float64 with accurate transcendentals, the ground truth the others are measured by.

Round to nearest in float64, vpasm's own float64 exp2/log2/pow (within 0.52 ulp,
`vpasm.sim.fmath`), denormals kept; the spec's semantic rules kept too: ``0 * x = +0`` for
every x, every NaN result +NaN, SLT/SGE in the §2.14.1.11 total order, MIN/MAX/ABS per the RTL,
the LIT clamp and the special values of RCP, RSQ, EXP, LOG and LIT. Float64's own range decides
EXP's underflow and overflow.
"""

from __future__ import annotations

import math

import numpy as np

from .. import fmath
from .common import (
    always_inline,
    arl,
    canon,
    identity,
    jit,
    lit_base,
    lit_clamp,
    lit_of,
    lit_y,
    log_parts,
    negate,
    rcc_clamp,
    rtl_abs,
    rtl_max,
    rtl_min,
    rtl_sge,
    rtl_slt,
)
from .constants import D0, EXACT_FRAC_MAX, NAN64


@jit
def add(a: np.float64, b: np.float64) -> np.float64:
    always_inline()
    return canon(a + b)


@jit
def sub(a: np.float64, b: np.float64) -> np.float64:
    always_inline()
    return canon(a + (-b))


@jit
def mul(a: np.float64, b: np.float64) -> np.float64:
    always_inline()
    return D0 if ((a == 0) | (b == 0)) else canon(a * b)  # §2.14.1.11: 0 * x = +0


@jit
def rcp(a: np.float64) -> np.float64:
    always_inline()
    return canon(1.0 / a)  # §2.14.1.10.6: RCP(1.0) = 1.0, exact in IEEE division


@jit
def rsq(a: np.float64) -> np.float64:
    always_inline()
    return canon(1.0 / math.sqrt(abs(a)))


@jit
def rcc(a: np.float64) -> np.float64:
    always_inline()
    return canon(rcc_clamp(rcp(a)))


@jit
def exp(t: np.float64) -> tuple[np.float64, np.float64, np.float64]:
    """q.x = 2^floor(t) (float64's overflow and gradual underflow decide the special values),
    q.y = t - floor(t) kept below 1, q.z = q.x * exp2(q.y)."""
    always_inline()
    if t != t:
        return NAN64, NAN64, NAN64
    fl = np.floor(t)
    if fl > 1023:
        return np.inf, D0, np.inf
    if fl < -1074:
        return D0, D0, D0
    qx = fmath.exp2_64(fl)  # an integer power of two: exact, subnormal ones included
    d = t - fl
    qy = d if d < EXACT_FRAC_MAX else EXACT_FRAC_MAX
    return qx, qy, qx * fmath.exp2_64(qy)


@jit
def log(t: np.float64) -> tuple[np.float64, np.float64, np.float64]:
    always_inline()
    a = abs(t)
    if a != a:
        return NAN64, NAN64, NAN64
    return log_parts(a, fmath.log2_64(a))


@jit
def lit_y_canon(x: np.float64) -> np.float64:
    always_inline()
    return canon(lit_y(x))


@jit
def lit_general(y: np.float64, w: np.float64) -> np.float64:
    always_inline()
    return canon(fmath.pow_64_zero_rule(y, lit_clamp(w)))


lit = lit_of(lit_y_canon, lit_base, lit_general, canon)

OPS = {
    "condition": identity, "neg": negate, "add": add, "sub": sub, "mul": mul,
    "min": rtl_min, "max": rtl_max, "slt": rtl_slt, "sge": rtl_sge, "abs": rtl_abs,
    "rcp": rcp, "rsq": rsq, "rcc": rcc, "exp": exp, "log": log, "lit": lit, "arl": arl,
    "lit_y": lit_y_canon, "lit_base": lit_base, "lit_general": lit_general,
    "lit_round": canon,
}
