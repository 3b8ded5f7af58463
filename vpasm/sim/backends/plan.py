"""A compiled program as data: the plan the SIMD executor's compiler (`simd`) makes, which the
NumPy tier (`simd`) runs step by step and the compiled tier (`fused`) lowers to a kernel. Its own
module so that both tiers import it and neither imports the other for it."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .. import numerics as nm


@dataclass(frozen=True)
class Const:
    """A value known when the program is compiled (a 0-d array of the policy dtype)."""

    value: Any

    @property
    def key(self) -> tuple[str, bytes]:
        return ("c", np.asarray(self.value).tobytes())


@dataclass(frozen=True)
class Buf:
    """A per-vertex value: the output of plan step ``op`` (or an attribute component)."""

    id: int

    @property
    def key(self) -> tuple[str, int]:
        return ("b", self.id)


Value = Const | Buf


@dataclass
class Op:
    """One plan step: ``fn(*args)`` -> the buffers ``outs`` (several for EXP, LOG, LIT)."""

    fn: Callable[..., Any]
    args: tuple[Value | Any, ...]
    outs: tuple[int, ...]
    takes_out: bool = False  # fn accepts out= (only with one output)
    name: str = ""
    rz: bool = False  # runs in the CPU's round-toward-zero mode (hardware spec path)


@dataclass
class Plan:
    """A compiled program: attribute loads, steps, and where each output component comes from."""

    numerics: nm.Numerics
    loads: list[tuple[int, int, int]] = field(default_factory=list)  # (buf, attribute, comp)
    ops: list[Op] = field(default_factory=list)
    results: dict[int, list[Value]] = field(default_factory=dict)  # output -> 4 values
    slots: dict[int, int] = field(default_factory=dict)  # buffer id -> storage slot
    nslots: int = 0
    int_bufs: set[int] = field(default_factory=set)  # buffers holding A0 (int32)
    condition_loads: bool = False  # spec: flush denormal inputs as they are loaded
    hardware: bool = False  # spec's add/mul on the CPU's round-toward-zero mode (fpenv)
    # The fused tier's form of the plan: a fused.Lowered, False when there is none (or a
    # kernel failed), None before lowering (see _tier).
    fused: Any = None
