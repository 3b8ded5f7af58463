"""What every instruction computes: the one definition, and the machine that runs it.

Each opcode is one small function transcribed from the register-transfer description of
§2.14.1.10 (and NV_vertex_program1_1), written against an `Arithmetic`: the policy object that
says what ``add``, ``mul``, ``rcp`` ... of two values are. The same functions run under every
consumer's own arithmetic, so nothing else in vpasm says what an instruction does:

* the reference executor runs them under a numerics policy (`vpasm.sim.numerics`) on arrays;
* the SIMD compiler (`vpasm.sim.backends.simd`) under a symbolic arithmetic that records plan
  steps;
* the error model (`vpasm.verify.tolerance`) under a bounding arithmetic on (value, bound) pairs;
* liveness (`vpasm.asm.analysis`) under a dependency arithmetic whose values are the source
  components they were computed from.

`Machine` is the register state of §2.14.1.1-2.14.1.5 around them: initial values, swizzle and
negation, write masks, A0; what a register read *is* (an array column, a plan value, a bound) is
left to a `Reads` of the consumer's own. Two implementations stay apart on purpose, to check
this one: the GLSL translation (`vpasm.sim.backends.glsl`) and the conformance vectors
(`spec/conformance/make_vectors.py`).

Adding an instruction: a row in `vpasm.asm.isa.OPCODES` and a function here in `SEMANTICS`;
see spec/ISA.md, "Adding an instruction".
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, Protocol

from .ir import Instruction, Program, RegFile, SrcReg
from .isa import NUM_OUTPUTS, NUM_TEMPS, OPCODES


@dataclass
class Vec:
    """A 4-component value: x, y, z, w (whatever one component is in the arithmetic used)."""

    x: Any
    y: Any
    z: Any
    w: Any

    def __getitem__(self, i: int) -> Any:
        return (self.x, self.y, self.z, self.w)[i]

    def __iter__(self) -> Any:
        return iter((self.x, self.y, self.z, self.w))


class Arithmetic:
    """The operations the instructions are written in. A consumer subclasses this and gives the
    primitives; ``sub``, ``mad`` and ``dot`` are built from them here, so their evaluation order
    is the same under every arithmetic (a subclass may compute them faster, never otherwise)."""

    def const(self, x: float) -> Any:
        """The value of the constant ``x`` (0.0 and 1.0: initial registers, DST/EXP/LIT's 1)."""
        raise NotImplementedError

    def neg(self, x: Any) -> Any:
        raise NotImplementedError

    def add(self, a: Any, b: Any, **kw: Any) -> Any:
        raise NotImplementedError

    def mul(self, a: Any, b: Any, **kw: Any) -> Any:
        raise NotImplementedError

    # Keyword arguments (a NumPy policy's ``out=``) pass through to the final ``add``.
    def sub(self, a: Any, b: Any, **kw: Any) -> Any:
        """SUB (NV_vertex_program1_1): ``a + (-b)``, one rounding."""
        return self.add(a, self.neg(b), **kw)

    def mad(self, a: Any, b: Any, c: Any, **kw: Any) -> Any:
        """MAD (§2.14.1.10.5) as ``add(mul(a, b), c)``: the product is rounded, then the sum."""
        return self.add(self.mul(a, b), c, **kw)

    def dot(self, terms: Sequence[Any]) -> Any:
        """DP3/DP4/DPH: ``((t0 + t1) + t2) + t3`` left to right, each term a rounded product of a
        pair ``(a, b)`` or a bare value (DPH's ``u.w``), each sum rounded."""
        acc: Any = None
        for term in terms:
            v = self.mul(*term) if isinstance(term, tuple) else term
            acc = v if acc is None else self.add(acc, v)
        if acc is None:
            raise ValueError("dot() needs at least one term")
        return acc


# --------------------------------------------------------------------------- the instructions
# Each takes the arithmetic and the already swizzled and negated sources (t, u, v as in the
# spec) and returns the full 4-component result (the machine applies the write mask); ARL
# returns the new A0.x.

def op_arl(n: Any, t: Vec) -> Any:
    return n.arl(t.x)  # §2.14.1.10.1: A0.x = floor(t.x); ARL and EXP share one floor


def op_mov(n: Any, t: Vec) -> Vec:
    return Vec(t.x, t.y, t.z, t.w)


def op_mul(n: Any, t: Vec, u: Vec) -> Vec:
    return Vec(*(n.mul(t[i], u[i]) for i in range(4)))


def op_add(n: Any, t: Vec, u: Vec) -> Vec:
    return Vec(*(n.add(t[i], u[i]) for i in range(4)))


def op_sub(n: Any, t: Vec, u: Vec) -> Vec:
    return Vec(*(n.sub(t[i], u[i]) for i in range(4)))


def op_mad(n: Any, t: Vec, u: Vec, v: Vec) -> Vec:
    return Vec(*(n.mad(t[i], u[i], v[i]) for i in range(4)))


def _splat(s: Any) -> Vec:
    return Vec(s, s, s, s)


def op_rcp(n: Any, t: Vec) -> Vec:
    return _splat(n.rcp(t.x))  # §2.14.1.10.6: RCP(1.0) = 1.0 exactly (the arithmetic's rule)


def op_rcc(n: Any, t: Vec) -> Vec:
    return _splat(n.rcc(t.x))


def op_rsq(n: Any, t: Vec) -> Vec:
    return _splat(n.rsq(t.x))


def op_dp3(n: Any, t: Vec, u: Vec) -> Vec:
    return _splat(n.dot([(t.x, u.x), (t.y, u.y), (t.z, u.z)]))


def op_dp4(n: Any, t: Vec, u: Vec) -> Vec:
    return _splat(n.dot([(t.x, u.x), (t.y, u.y), (t.z, u.z), (t.w, u.w)]))


def op_dph(n: Any, t: Vec, u: Vec) -> Vec:
    return _splat(n.dot([(t.x, u.x), (t.y, u.y), (t.z, u.z), u.w]))


def op_dst(n: Any, t: Vec, u: Vec) -> Vec:
    return Vec(n.const(1.0), n.mul(t.y, u.y), t.z, u.w)


def op_min(n: Any, t: Vec, u: Vec) -> Vec:
    return Vec(*(n.min(t[i], u[i]) for i in range(4)))


def op_max(n: Any, t: Vec, u: Vec) -> Vec:
    return Vec(*(n.max(t[i], u[i]) for i in range(4)))


def op_slt(n: Any, t: Vec, u: Vec) -> Vec:
    return Vec(*(n.slt(t[i], u[i]) for i in range(4)))


def op_sge(n: Any, t: Vec, u: Vec) -> Vec:
    return Vec(*(n.sge(t[i], u[i]) for i in range(4)))


def op_abs(n: Any, t: Vec) -> Vec:
    return Vec(*(n.abs(t[i]) for i in range(4)))


def op_exp(n: Any, t: Vec) -> Vec:
    qx, qy, qz = n.exp(t.x)
    return Vec(qx, qy, qz, n.const(1.0))


def op_log(n: Any, t: Vec) -> Vec:
    qx, qy, qz = n.log(t.x)
    return Vec(qx, qy, qz, n.const(1.0))


def op_lit(n: Any, t: Vec) -> Vec:
    ly, lz = n.lit(t.x, t.y, t.w)
    return Vec(n.const(1.0), ly, lz, n.const(1.0))


#: Opcode -> its definition.
SEMANTICS: dict[str, Callable[..., Any]] = {
    "ARL": op_arl, "MOV": op_mov, "MUL": op_mul, "ADD": op_add, "MAD": op_mad, "RCP": op_rcp,
    "RSQ": op_rsq, "DP3": op_dp3, "DP4": op_dp4, "DST": op_dst, "MIN": op_min, "MAX": op_max,
    "SLT": op_slt, "SGE": op_sge, "EXP": op_exp, "LOG": op_log, "LIT": op_lit, "DPH": op_dph,
    "RCC": op_rcc, "SUB": op_sub, "ABS": op_abs,
}
assert set(SEMANTICS) == set(OPCODES), "every opcode needs a definition"


# --------------------------------------------------------------------------- the machine

class Reads(Protocol):
    """What reading a program's inputs means to one consumer."""

    def attribute(self, index: int, comp: int) -> Any:
        """Component ``comp`` of v[index] (§2.14.1.1: one not given reads 0, or 1 for w)."""

    def parameter(self, index: int, comp: int) -> Any:
        """Component ``comp`` of c[index]."""

    def relative(self, a0: Any, offset: int, comp: int) -> Any:
        """Component ``comp`` of c[A0.x + offset] (§2.14.1.9: outside 0..95 reads 0)."""

    def write_parameter(self, index: int, comp: int, value: Any) -> None:
        """A vertex state program's write of c[index] (§2.14.4)."""


@dataclass
class Executed:
    """What one instruction did: its operands after swizzle and negation, and its full result
    before masking (a `Vec`, or the new A0.x for ARL)."""

    index: int
    instruction: Instruction
    operands: list[Vec]
    result: Any


class Machine:
    """Registers (§2.14.1.2-2.14.1.5) of one program run under ``arith``, one instruction at a
    time. Temporaries start at (0,0,0,0), outputs at (0,0,0,1) and A0 at 0."""

    def __init__(self, program: Program, arith: Any, reads: Reads) -> None:
        self.program, self.arith, self.reads = program, arith, reads
        zero, one = arith.const(0.0), arith.const(1.0)
        self.temps: list[list[Any]] = [[zero] * 4 for _ in range(NUM_TEMPS)]
        self.outputs: list[list[Any]] = [[zero, zero, zero, one] for _ in range(NUM_OUTPUTS)]
        self.a0: Any = arith.arl(zero)  # floor(0) = 0, as this arithmetic writes A0

    def component(self, src: SrcReg, comp: int) -> Any:
        if src.file is RegFile.TEMP:
            return self.temps[src.index][comp]
        if src.file is RegFile.ATTRIB:
            return self.reads.attribute(src.index, comp)
        if src.relative:
            return self.reads.relative(self.a0, src.index, comp)
        return self.reads.parameter(src.index, comp)

    def read(self, src: SrcReg) -> Vec:
        """A source operand: swizzled, then negated (§2.14.1.9)."""
        comps = [self.component(src, c) for c in src.swizzle]
        if src.negate:
            comps = [self.arith.neg(c) for c in comps]
        return Vec(*comps)

    def step(self, index: int, ins: Instruction) -> Executed:
        operands = [self.read(s) for s in ins.srcs]
        result = SEMANTICS[ins.opcode](self.arith, *operands)
        dst = ins.dst
        if dst.file is RegFile.ADDRESS:
            self.a0 = result
        elif dst.file is RegFile.PARAM:  # a vertex state program writing c[] (§2.14.4)
            for c in dst.mask_indices:
                self.reads.write_parameter(dst.index, c, result[c])
        else:
            reg = self.temps[dst.index] if dst.file is RegFile.TEMP else self.outputs[dst.index]
            for c in dst.mask_indices:
                reg[c] = result[c]
        return Executed(index, ins, operands, result)

    def run(self, each: Callable[[Executed], None] | None = None) -> Machine:
        for k, ins in enumerate(self.program.instructions):
            done = self.step(k, ins)
            if each is not None:
                each(done)
        return self
