"""The reference executor: the living definition of every instruction.

Each opcode is one small function transcribed from the register-transfer description of
§2.14.1.10 (and NV_vertex_program1_1), dispatched by name from the opcode table. A 4-vector is
a `Vec` of four per-vertex arrays, so ``t.x`` reads as in the spec. Every instruction and every
component is computed (no liveness tricks): this executor is written to be read, and the fast
executor is checked against it bit for bit.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from ...asm.ir import Instruction, Program, RegFile, SrcReg
from ...asm.isa import NUM_OUTPUTS, NUM_PARAMS, NUM_TEMPS, OPCODES
from .. import numerics as nm
from . import RunInputs, canonical_nans, full_attribute


@dataclass
class Vec:
    """A 4-component value per vertex: four arrays (or scalars) x, y, z, w."""

    x: Any
    y: Any
    z: Any
    w: Any

    def __getitem__(self, i: int) -> Any:
        return (self.x, self.y, self.z, self.w)[i]


# --------------------------------------------------------------------------- the instructions
# Each takes the numerics policy and the already swizzled and negated sources (t, u, v as in
# the spec) and returns the full 4-component result; the caller applies the write mask.

def op_mov(n: nm.Numerics, t: Vec) -> Vec:
    return Vec(t.x, t.y, t.z, t.w)


def op_mul(n: nm.Numerics, t: Vec, u: Vec) -> Vec:
    return Vec(n.mul(t.x, u.x), n.mul(t.y, u.y), n.mul(t.z, u.z), n.mul(t.w, u.w))


def op_add(n: nm.Numerics, t: Vec, u: Vec) -> Vec:
    return Vec(n.add(t.x, u.x), n.add(t.y, u.y), n.add(t.z, u.z), n.add(t.w, u.w))


def op_sub(n: nm.Numerics, t: Vec, u: Vec) -> Vec:
    return Vec(n.sub(t.x, u.x), n.sub(t.y, u.y), n.sub(t.z, u.z), n.sub(t.w, u.w))


def op_mad(n: nm.Numerics, t: Vec, u: Vec, v: Vec) -> Vec:
    return Vec(n.mad(t.x, u.x, v.x), n.mad(t.y, u.y, v.y), n.mad(t.z, u.z, v.z),
               n.mad(t.w, u.w, v.w))


def _splat(s: Any) -> Vec:
    return Vec(s, s, s, s)


def op_rcp(n: nm.Numerics, t: Vec) -> Vec:
    return _splat(n.rcp(t.x))  # §2.14.1.10.6: RCP(1.0) = 1.0 exactly (in numerics)


def op_rcc(n: nm.Numerics, t: Vec) -> Vec:
    return _splat(n.rcc(t.x))


def op_rsq(n: nm.Numerics, t: Vec) -> Vec:
    return _splat(n.rsq(t.x))


def op_dp3(n: nm.Numerics, t: Vec, u: Vec) -> Vec:
    return _splat(n.dot([(t.x, u.x), (t.y, u.y), (t.z, u.z)]))


def op_dp4(n: nm.Numerics, t: Vec, u: Vec) -> Vec:
    return _splat(n.dot([(t.x, u.x), (t.y, u.y), (t.z, u.z), (t.w, u.w)]))


def op_dph(n: nm.Numerics, t: Vec, u: Vec) -> Vec:
    return _splat(n.dot([(t.x, u.x), (t.y, u.y), (t.z, u.z), u.w]))


def op_dst(n: nm.Numerics, t: Vec, u: Vec) -> Vec:
    one = n.dtype.type(1.0)
    return Vec(one, n.mul(t.y, u.y), t.z, u.w)


def op_min(n: nm.Numerics, t: Vec, u: Vec) -> Vec:
    return Vec(*(n.min(t[i], u[i]) for i in range(4)))


def op_max(n: nm.Numerics, t: Vec, u: Vec) -> Vec:
    return Vec(*(n.max(t[i], u[i]) for i in range(4)))


def op_slt(n: nm.Numerics, t: Vec, u: Vec) -> Vec:
    return Vec(*(n.slt(t[i], u[i]) for i in range(4)))


def op_sge(n: nm.Numerics, t: Vec, u: Vec) -> Vec:
    return Vec(*(n.sge(t[i], u[i]) for i in range(4)))


def op_abs(n: nm.Numerics, t: Vec) -> Vec:
    return Vec(*(n.abs(t[i]) for i in range(4)))


def op_exp(n: nm.Numerics, t: Vec) -> Vec:
    qx, qy, qz = n.exp(t.x)
    return Vec(qx, qy, qz, n.dtype.type(1.0))


def op_log(n: nm.Numerics, t: Vec) -> Vec:
    qx, qy, qz = n.log(t.x)
    return Vec(qx, qy, qz, n.dtype.type(1.0))


def op_lit(n: nm.Numerics, t: Vec) -> Vec:
    one = n.dtype.type(1.0)
    ly, lz = n.lit(t.x, t.y, t.w)
    return Vec(one, ly, lz, one)


#: Opcode -> its definition. ARL is handled by the machine (it writes A0, not a vector).
SEMANTICS: dict[str, Callable[..., Vec]] = {
    "MOV": op_mov, "MUL": op_mul, "ADD": op_add, "MAD": op_mad, "RCP": op_rcp, "RSQ": op_rsq,
    "DP3": op_dp3, "DP4": op_dp4, "DST": op_dst, "MIN": op_min, "MAX": op_max, "SLT": op_slt,
    "SGE": op_sge, "EXP": op_exp, "LOG": op_log, "LIT": op_lit, "DPH": op_dph, "RCC": op_rcc,
    "SUB": op_sub, "ABS": op_abs,
}
assert set(SEMANTICS) | {"ARL"} == set(OPCODES), "every opcode needs a definition"


# --------------------------------------------------------------------------- the machine

@dataclass
class Step:
    """What one instruction did, for tracing: operands after swizzle and negation and the full
    result before masking (vpasm.sim.tracing works out which registers changed)."""

    index: int
    instruction: Instruction
    operands: list[Vec]
    result: Vec | Any


class Machine:
    """The register state of §2.14.1.1-2.14.1.5 for n vertices, and one instruction at a time."""

    def __init__(self, program: Program, n: int, attributes: dict[int, np.ndarray],
                 constants: np.ndarray, numerics: nm.Numerics) -> None:
        self.program, self.n, self.numerics = program, n, numerics
        dt = numerics.dtype
        self.attributes = attributes
        self.constants = np.array(constants, dtype=dt)  # a state program may write it
        self.temps = np.zeros((NUM_TEMPS, 4, n), dtype=dt)  # §2.14.1.4: start at (0,0,0,0)
        self.outputs = np.zeros((NUM_OUTPUTS, 4, n), dtype=dt)
        self.outputs[:, 3] = 1.0  # §2.14.1.5: outputs start at (0,0,0,1)
        self.a0 = np.zeros(n, dtype=np.int32)  # §2.14.1.3: A0 starts at 0

    def read(self, src: SrcReg) -> Vec:
        """The source register, swizzled, then negated (§2.14.1.9)."""
        n = self.numerics
        if src.file is RegFile.TEMP:
            reg = self.temps[src.index]
        elif src.file is RegFile.ATTRIB:
            a = full_attribute(self.attributes[src.index], n)  # (n, 4) or (1, 4)
            reg = np.ascontiguousarray(np.broadcast_to(a, (self.n, 4)).T)
        elif src.relative:
            # §2.14.1.9: relative reads outside 0..95 read (0,0,0,0).
            addr = self.a0.astype(np.int64) + src.index
            inside = (addr >= 0) & (addr < NUM_PARAMS)
            rows = self.constants[np.where(inside, addr, 0)]
            reg = np.where(inside[:, None], rows, 0).astype(n.dtype).T
        else:
            reg = np.broadcast_to(self.constants[src.index][:, None], (4, self.n))
        comps = [np.ascontiguousarray(reg[c]) for c in src.swizzle]
        if src.negate:
            comps = [n.neg(c) for c in comps]
        return Vec(*comps)

    def step(self, index: int, ins: Instruction) -> Step:
        operands = [self.read(s) for s in ins.srcs]
        dst = ins.dst
        if ins.opcode == "ARL":
            # §2.14.1.10.1: A0.x = floor(t.x); ARL and EXP share one floor (§2.14.1.11).
            self.a0 = np.asarray(np.broadcast_to(self.numerics.arl(operands[0].x), (self.n,)),
                                 dtype=np.int32)
            return Step(index, ins, operands, self.a0)
        result = SEMANTICS[ins.opcode](self.numerics, *operands)
        if dst.file is RegFile.TEMP:
            reg = self.temps[dst.index]
        elif dst.file is RegFile.OUTPUT:
            reg = self.outputs[dst.index]
        else:  # a vertex state program writing c[] (§2.14.4)
            reg = self.constants[dst.index]
        for c in dst.mask_indices:
            value = np.broadcast_to(result[c], reg[c].shape) if reg.ndim > 1 else result[c]
            if reg.ndim > 1:
                reg[c] = value
            else:
                reg[c] = np.asarray(value).reshape(-1)[0]
        return Step(index, ins, operands, result)

    def run(self, trace: Callable[[Step], None] | None = None) -> None:
        with nm.quiet():
            for k, ins in enumerate(self.program.instructions):
                step = self.step(k, ins)
                if trace is not None:
                    trace(step)


def execute(inputs: RunInputs, trace: Callable[[Step], None] | None = None
            ) -> dict[int, np.ndarray]:
    """Run ``inputs.program`` over every vertex; see vpasm.sim.backends.RunInputs."""
    numerics = nm.get(inputs.numerics)
    m = Machine(inputs.program, inputs.n, inputs.attributes, inputs.constants, numerics)
    m.run(trace)
    results = {o: np.ascontiguousarray(m.outputs[o].T) for o in inputs.outputs}
    return canonical_nans(results) if numerics.name == "fast" else results


def execute_state_program(program: Program, constants: np.ndarray, v0: np.ndarray,
                          numerics: str = "spec") -> np.ndarray:
    """§2.14.4: run a vertex state program once with v[0] = ``v0``; the new 96 constants."""
    n = nm.get(numerics)
    m = Machine(program, 1, {0: np.asarray(v0, dtype=np.float64).reshape(1, -1)}, constants, n)
    m.run()
    return m.constants
