"""The constants of the policies' arithmetic, defined once: every tier and every module that
needs one imports it from here (NumPy only: importing this costs no compiler)."""

from __future__ import annotations

import math

import numpy as np

FLT_MAX = np.float32(np.finfo(np.float32).max)
FLT_MIN = np.float32(math.ldexp(1.0, -126))  # the smallest normal float32
CANONICAL_NAN_BITS = 0x7FC00000  # §2.14.1.11's +NaN
CANONICAL_NAN = np.uint32(CANONICAL_NAN_BITS).view(np.float32)
RCC_MAX = np.uint32(0x5F800000).view(np.float32)  # 2^64, NV_vertex_program1_1 §2.14.1.10.19
RCC_MIN = np.uint32(0x1F800000).view(np.float32)  # 2^-64
LIT_POWER_MAX = 128.0 - 1.0 / 256.0  # §2.14.1.10.17: the power is clamped to +-(128 - epsilon)
INT_POWER_MAX = 16  # LIT powers that are integers up to this size are multiplied out
INT_POWER_BITS = INT_POWER_MAX.bit_length()  # binary exponentiation's rounds for them
ARL_MIN, ARL_MAX = -256, 256

F0, F1 = np.float32(0.0), np.float32(1.0)
D0, D1 = np.float64(0.0), np.float64(1.0)
F_INF = np.float32(np.inf)
NAN32 = CANONICAL_NAN
NAN64 = np.float64(np.nan)
SIGN32 = np.int32(-0x80000000)
FLT_MAX_BITS = np.int32(0x7F7FFFFF)
NAN32_BITS = np.int32(CANONICAL_NAN_BITS)
TRUNC29 = np.int64(-(1 << 29))  # clears float64's low 29 fraction bits (0xFFFFFFFFE0000000)
ABS64 = np.int64(0x7FFFFFFFFFFFFFFF)
F64_FLT_MIN_BITS = np.int64(897 << 52)  # 2^-126 as float64 bits
F64_2P128_BITS = np.int64(1151 << 52)  # 2^128
F64_INF_BITS = np.int64(2047 << 52)
F64_FRAC = np.int64((1 << 52) - 1)  # float64's fraction bits
LOW29 = np.int64((1 << 29) - 1)  # the fraction bits a float32 does not keep
#: How far, in float64 ulps of its binade (at least 2^-41 of it), a float64 product of a LIT
#: power must lie from the step where the policy's float32 answer changes to decide it
#: (`vpasm.sim.policies.spec.lit_decided`, nv2a's `_lit_decided`).
LIT_WIDE_ULPS = 1 << 12
EXACT_FRAC_MAX = np.float64(np.nextafter(1.0, 0.0))


def is_small_integer(k: float) -> bool:
    """Whether a LIT power is multiplied out (an integer up to INT_POWER_MAX; NaN is not)."""
    return abs(k) <= INT_POWER_MAX and k == int(k)


def int_power_steps(k: int) -> tuple[list[tuple[int, int]], int]:
    """The multiplies of y^|k| by binary exponentiation, as data: value 0 is y, step j (from 1)
    is ``value[a] * value[b]`` for the j-th pair, and the second item is the index of the
    result (-1 for k = 0: the result is 1). At most eight steps for |k| <= INT_POWER_MAX. A
    kernel that writes a constant power out inline follows these steps, and `int_power` is the
    same sequence, so they agree to the bit."""
    steps: list[tuple[int, int]] = []
    result, base, e = -1, 0, abs(k)
    while e:
        if e & 1:
            if result < 0:
                result = base
            else:
                steps.append((result, base))
                result = len(steps)
        e >>= 1
        if e:
            steps.append((base, base))
            base = len(steps)
    return steps, result
