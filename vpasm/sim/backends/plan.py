"""A compiled program as data: the plan the SIMD executor's compiler (`simd`) makes, which the
NumPy tier (`simd`) runs step by step and the compiled tier (`fused`) lowers to a kernel. Its own
module so that both tiers import it and neither imports the other for it."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from enum import Enum
from typing import Any

import numpy as np

from .. import numerics as nm
from ..policies import OUTPUTS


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


class Step(Enum):
    """The kinds of plan step. Most are one operation of the numerics policy (`method`, the
    `vpasm.sim.numerics.Numerics` method that computes it, and the name of the operation in a
    policy's ``OPS`` table); GATHER is the machine's own. MAD and the dot products are steps of
    their own only under a policy that states them as primitives (the NV2A adds a dot
    product's terms in one step); elsewhere they are composed of MUL and ADD steps."""

    NEG = "neg"
    ADD = "add"
    SUB = "sub"
    MUL = "mul"
    MIN = "min"
    MAX = "max"
    SLT = "slt"
    SGE = "sge"
    ABS = "abs"
    RCP = "rcp"
    RSQ = "rsq"
    RCC = "rcc"
    EXP = "exp"
    LOG = "log"
    LIT = "lit"
    ARL = "arl"
    MAD = "mad"
    DP3 = "dp3"
    DP4 = "dp4"
    DPH = "dph"
    GATHER = "gather"  # c[A0.x + offset]: backends.gather (§2.14.1.9)

    @property
    def method(self) -> str:
        return self.value

    @property
    def outputs(self) -> int:
        """How many values the step produces (EXP and LOG three, LIT destination.y and .z)."""
        return OUTPUTS.get(self.value, 1)

    @property
    def rounds(self) -> bool:
        """An add or multiply: spec's kernels may run it on the CPU's round-toward-zero mode
        (`vpasm.sim.backends.scalar.hardware_mode`)."""
        return self in (Step.ADD, Step.SUB, Step.MUL)


@dataclass
class Op:
    """One plan step: ``fn(*args)`` -> the buffers ``outs`` (several for EXP, LOG, LIT)."""

    step: Step
    fn: Callable[..., Any]
    args: tuple[Value | Any, ...]
    outs: tuple[int, ...]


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
    condition_loads: bool = False  # the policy conditions what is loaded (spec: flush)
    hardware: bool = False  # kernels may run add/mul on the CPU's round-toward-zero mode
    # The fused tier's form of the plan: a fused.Lowered, False when there is none (or a
    # kernel failed), None before lowering (see _tier).
    fused: Any = None
