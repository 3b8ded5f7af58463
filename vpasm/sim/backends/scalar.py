"""The machine's own pieces of a compiled kernel, apart from any policy's arithmetic.

The fused tier (`vpasm.sim.backends.fused`) calls each policy's scalar functions (its ``OPS``
table, `vpasm.sim.policies`); what a kernel needs besides them is here: the relative read of a
program parameter, and x86-64's MXCSR, on which ``spec``'s kernels may run their adds and
multiplies in the CPU's own round-toward-zero mode (`hardware_mode` probes that it gives the
spec's answers first; elsewhere the policy's software rounding gives the same bits).
"""

from __future__ import annotations

import math
import platform
from functools import cache
from typing import Any

import numpy as np
from numba.core import cgutils, types
from numba.extending import intrinsic

from ..policies import spec
from ..policies.common import always_inline, jit, like
from ..policies.constants import FLT_MAX


@jit
def gather(column: np.ndarray, a0: np.int32, offset: np.int32) -> Any:
    """backends.gather: relative reads outside 0..95 read 0 (§2.14.1.9)."""
    always_inline()
    addr = a0 + offset
    inside = (addr >= 0) & (addr < column.shape[0])
    v = column[addr if inside else 0]
    return v if inside else like(v, 0.0)



# --------------------------------------------------------------------------- the CPU's mode
# x86-64's MXCSR through LLVM's own intrinsics (only compiled where a kernel uses them, which
# `hardware_mode` allows on x86-64 alone). The kernels switch it between loops, never inside
# one: a loop is all in one mode.

def _mxcsr_call(builder: Any, name: str, slot: Any) -> None:
    from llvmlite import ir

    i8p = ir.PointerType(ir.IntType(8))
    fn = builder.module.declare_intrinsic(name, fnty=ir.FunctionType(ir.VoidType(), [i8p]))
    builder.call(fn, [builder.bitcast(slot, i8p)])


@intrinsic
def get_mxcsr(typingctx: Any) -> Any:
    """The calling thread's MXCSR (x86-64)."""
    def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
        from llvmlite import ir

        # The slot in the function's entry block: an alloca where the call stands (inside the
        # kernel's block loop) would take new stack at every block.
        slot = cgutils.alloca_once(builder, ir.IntType(32))
        _mxcsr_call(builder, "llvm.x86.sse.stmxcsr", slot)
        return builder.load(slot)

    return types.uint32(), codegen


@intrinsic
def set_mxcsr(typingctx: Any, value: Any) -> Any:
    """Set the calling thread's MXCSR (x86-64)."""
    if not isinstance(value, types.Integer):
        return None

    def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
        from llvmlite import ir

        i32 = ir.IntType(32)
        v = args[0]
        v = builder.trunc(v, i32) if v.type.width > 32 else v
        slot = cgutils.alloca_once(builder, i32)
        builder.store(v, slot)
        _mxcsr_call(builder, "llvm.x86.sse.ldmxcsr", slot)
        return context.get_dummy_value()

    return types.none(value), codegen


_RC_MASK, _RC_TOWARD_ZERO, _FTZ, _DAZ = 0x6000, 0x6000, 0x8000, 0x0040


@jit
def toward_zero(mxcsr: np.uint32) -> np.uint32:
    """``mxcsr`` with round toward zero, flush to zero and denormals are zero."""
    always_inline()
    return np.uint32((mxcsr & np.uint32(~_RC_MASK & 0xFFFF)) | np.uint32(
        _RC_TOWARD_ZERO | _FTZ | _DAZ))


@jit
def _probe(a: np.ndarray, b: np.ndarray, out: np.ndarray) -> None:
    default = get_mxcsr()
    set_mxcsr(toward_zero(default))
    for i in range(a.shape[0]):
        out[i] = spec.hw_add(a[i], b[i])
        out[i + a.shape[0]] = spec.hw_mul(a[i], b[i])
    set_mxcsr(default)
    for i in range(a.shape[0]):
        out[i + 2 * a.shape[0]] = a[i] + b[i]


@cache
def hardware_mode() -> bool:
    """Whether this CPU's round-toward-zero mode is there and gives the spec's answers in a
    compiled loop: the NV2A's -2.33 + -100 = -102.329994, a denormal product flushed, an
    overflow truncated to FLT_MAX, and round to nearest again afterwards."""
    if platform.machine().lower() not in ("x86_64", "amd64"):
        return False
    a = np.array([-2.33, math.ldexp(1.0, -100), 3e38], dtype=np.float32)
    b = np.array([-100.0, math.ldexp(1.0, -40), 10.0], dtype=np.float32)
    out = np.zeros(9, dtype=np.float32)
    try:
        _probe(a, b, out)
    except Exception:  # no such intrinsic on this LLVM target: emulate
        return False
    bits = out.view(np.uint32)
    return bool(bits[0] == 0xC2CCA8F5 and out[4] == 0 and out[5] == FLT_MAX
                and bits[6] == 0xC2CCA8F6)
