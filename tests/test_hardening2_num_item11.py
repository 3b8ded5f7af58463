"""Issue 27 item 11: exp2_64 raised the overflow flag for x > DBL_MAX / 32 on CPUs without
AVX-512 (LLVM moved ``x * 32`` out of the range select); reproduced on any machine with
NUMBA_CPU_NAME=generic or haswell, which numba reads when it starts: hence a fresh process."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

# Values around DBL_MAX / 32 (where 32 x overflows) and the range limits, mixed with ordinary
# ones so that both vector and scalar loops see them, under errstate(all="raise").
CODE = """
import numpy as np
from vpasm.sim import fmath
big = [8.458485471851284e+307, 5.7e306, 1.7976931348623157e308, -1.7976931348623157e308,
       1023.999, 1024.0, -1079.9, -1080.0, 3.0, -0.5, 0.0, -0.0, 2.0**-61]
x = np.array(big * 9)
with np.errstate(all="raise"):
    y = fmath.ufunc("exp2_64")(np.where(x < -1022, -1022.0, x))
    s = [fmath.exp2_64(v) for v in big if v >= -1022]
assert np.isinf(y[0]) and y[4] > 1.7e308 and y[8] == 8.0 and y[11] == 1.0, y
assert s[0] == np.inf and s[3] > 1.7e308 and s[4] == np.inf and s[5] == 8.0, s
print("clean")
"""


@pytest.mark.parametrize("cpu", ["generic", "haswell", "host"])
def test_hardening2_item11_exp2_64_no_overflow_flag(cpu: str) -> None:
    env = dict(os.environ)
    env.pop("NUMBA_CPU_NAME", None)
    if cpu != "host":
        env["NUMBA_CPU_NAME"] = cpu
    out = subprocess.run([sys.executable, "-c", CODE], capture_output=True, text=True,
                         env=env, timeout=600)
    assert out.returncode == 0 and out.stdout.strip() == "clean", out.stderr[-2000:]
