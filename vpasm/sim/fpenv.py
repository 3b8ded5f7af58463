"""The CPU's own floating-point environment, for the SIMD executor's fast ``spec`` path.

§2.14.1.11 asks for round-toward-zero with denormals flushed. x86-64 SSE/AVX can do exactly that
in hardware: the MXCSR register's rounding control (RC = toward zero), flush-to-zero (FTZ) and
denormals-are-zero (DAZ) bits. With them set, NumPy's float32 add and multiply loops produce the
spec's rounding directly instead of emulating it in float64. The state is per thread and is
restored on exit, so nothing outside the block sees it.

This is an optimisation with a self-test: it is used only where glibc's fegetenv/fesetenv reach
MXCSR and a probe computes the known answers (the NV2A's -2.33 + -100 = -102.329994, a
denormal flushed); elsewhere the executor uses the portable software emulation in numerics.py.
The differential tests hold the two to the same bits.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import platform
from collections.abc import Iterator
from contextlib import contextmanager
from functools import lru_cache

import numpy as np

_RC_TOWARD_ZERO = 0x6000
_FTZ = 0x8000
_DAZ = 0x0040


class _FEnv(ctypes.Structure):
    """glibc's x86-64 fenv_t: the x87 environment (28 bytes), then MXCSR."""

    _fields_ = [("x87", ctypes.c_ubyte * 28), ("mxcsr", ctypes.c_uint32)]


@lru_cache(maxsize=1)
def _libm() -> ctypes.CDLL | None:
    if platform.machine().lower() not in ("x86_64", "amd64") or platform.system() != "Linux":
        return None
    name = ctypes.util.find_library("m") or "libm.so.6"
    try:
        lib = ctypes.CDLL(name)
        lib.fegetenv.argtypes = lib.fesetenv.argtypes = [ctypes.POINTER(_FEnv)]
    except (OSError, AttributeError):
        return None
    return lib


@contextmanager
def toward_zero_ftz() -> Iterator[None]:
    """Round toward zero, flush denormal results and operands to zero, in this thread."""
    lib = _libm()
    if lib is None:
        raise RuntimeError("the hardware rounding mode is not available here")
    old = _FEnv()
    lib.fegetenv(ctypes.byref(old))
    new = _FEnv.from_buffer_copy(old)
    new.mxcsr = (old.mxcsr & ~0x6000) | _RC_TOWARD_ZERO | _FTZ | _DAZ
    lib.fesetenv(ctypes.byref(new))
    try:
        yield
    finally:
        lib.fesetenv(ctypes.byref(old))


@lru_cache(maxsize=1)
def available() -> bool:
    """Whether `toward_zero_ftz` works here and gives the spec's answers (probed once)."""
    if _libm() is None:
        return False
    a = np.full(32, -2.33, dtype=np.float32)
    b = np.full(32, -100.0, dtype=np.float32)
    tiny = np.full(32, np.ldexp(1.0, -100), dtype=np.float32)
    try:
        with toward_zero_ftz(), np.errstate(all="ignore"):
            s = a + b
            p = tiny * tiny
            big = np.full(32, 3e38, dtype=np.float32) * np.float32(10.0)
    except (RuntimeError, OSError):
        return False
    after = np.float32(-2.33) + np.float32(-100.0)  # back to round to nearest
    return bool((s.view(np.uint32) == 0xC2CCA8F5).all() and (p == 0).all()
                and (big == np.finfo(np.float32).max).all()
                and after.view(np.uint32) == 0xC2CCA8F6)


class Switch:
    """Flip this thread between the spec's mode (round toward zero, FTZ, DAZ) and the mode it
    had when the switch was made; ``close`` (or leaving the ``with`` block) restores the
    latter. Cheaper than re-entering `toward_zero_ftz` around every operation."""

    def __init__(self) -> None:
        lib = _libm()
        if lib is None:
            raise RuntimeError("the hardware rounding mode is not available here")
        self._lib = lib
        self._default = _FEnv()
        lib.fegetenv(ctypes.byref(self._default))
        self._spec = _FEnv.from_buffer_copy(self._default)
        self._spec.mxcsr = ((self._default.mxcsr & ~0x6000) | _RC_TOWARD_ZERO | _FTZ | _DAZ)
        self.in_spec = False

    def spec(self) -> None:
        if not self.in_spec:
            self._lib.fesetenv(ctypes.byref(self._spec))
            self.in_spec = True

    def default(self) -> None:
        if self.in_spec:
            self._lib.fesetenv(ctypes.byref(self._default))
            self.in_spec = False

    close = default

    def __enter__(self) -> Switch:
        return self

    def __exit__(self, *exc: object) -> None:
        self.default()
