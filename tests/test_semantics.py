"""One definition per instruction (vpasm.asm.semantics), run by every consumer: an instruction
added as one opcode row and one function works on the reference, the NumPy plan, the compiled
tier, the error model and liveness, with nothing else changed."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import vpasm
from vpasm.asm import analysis, semantics
from vpasm.asm.isa import OPCODES, OpClass, OpInfo
from vpasm.sim.runtime import prepare
from vpasm.verify.tolerance import output_bounds

# MUL then SUB: the same two roundings as the new instruction below, in plain VP1.1.
TWO_STEPS = """!!VP1.1
MOV R1, v[1];
MOV R2, v[2];
MUL R0, v[0], R1;
SUB o[COL0], R0, R2;
MOV o[HPOS], v[0];
END"""
TEMPLATE = """!!VP1.1
MOV R1, v[1];
MOV R2, v[2];
MAD o[COL0], v[0], R1, R2;
MOV o[HPOS], v[0];
END"""


def op_mns(n: semantics.Arithmetic, t: semantics.Vec, u: semantics.Vec, v: semantics.Vec
           ) -> semantics.Vec:
    """A made-up instruction: t * u - v, componentwise (two roundings)."""
    return semantics.Vec(*(n.sub(n.mul(t[i], u[i]), v[i]) for i in range(4)))


@pytest.fixture
def mns(monkeypatch: pytest.MonkeyPatch) -> vpasm.Program:
    """The table row and the function (the two things spec/ISA.md says to add), and a program
    using the instruction (built from the IR: the parser's grammar is made once per process)."""
    monkeypatch.setitem(OPCODES, "MNS", OpInfo("MNS", OpClass.TRI, True, "v", "mul, neg, add"))
    monkeypatch.setitem(semantics.SEMANTICS, "MNS", op_mns)
    program = vpasm.parse(TEMPLATE)
    ins = list(program.instructions)
    ins[2] = dataclasses.replace(ins[2], opcode="MNS")
    return dataclasses.replace(program, instructions=tuple(ins))


def _inputs(n: int = 4096) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(7)
    return {str(k): rng.uniform(-4, 4, (n, 4)).astype(np.float32) for k in range(3)}


@pytest.mark.parametrize("numerics", ["spec", "fast", "exact"])
@pytest.mark.parametrize("backend, options", [("reference", {}), ("simd", {"jit": "never"}),
                                              ("simd", {"jit": "always"})])
def test_a_new_instruction_runs_on_every_executor(mns: vpasm.Program, numerics: str,
                                                  backend: str, options: dict) -> None:
    attrs = _inputs()
    got = vpasm.run(mns, attrs, outputs=["COL0"], numerics=numerics, backend=backend,
                    **options)["COL0"]
    want = vpasm.run(TWO_STEPS, attrs, outputs=["COL0"], numerics=numerics,
                     backend="reference")["COL0"]
    assert got.dtype == want.dtype
    assert got.tobytes() == want.tobytes()


def test_a_new_instruction_has_liveness_and_bounds(mns: vpasm.Program) -> None:
    ins = mns.instructions[2]
    assert analysis.needed_slots(ins, [1]) == [{1}, {1}, {1}]  # componentwise, found by running
    assert analysis.live_masks(mns, [vpasm.asm.isa.OUTPUT_INDEX["HPOS"]])[2] == ""
    assert analysis.live_masks(mns, [vpasm.asm.isa.OUTPUT_INDEX["COL0"]])[2] == "xyzw"
    bounds, _ = output_bounds(prepare(mns, _inputs(64), None, ["COL0"], "spec"))
    col0 = bounds[vpasm.asm.isa.OUTPUT_INDEX["COL0"]]
    assert np.isfinite(col0).all() and (col0 > 0).all()  # two roundings' worth, per vertex
    two, _ = output_bounds(prepare(TWO_STEPS, _inputs(64), None, ["COL0"], "spec"))
    assert np.array_equal(col0, two[vpasm.asm.isa.OUTPUT_INDEX["COL0"]])


def test_every_opcode_has_its_definition() -> None:
    assert set(semantics.SEMANTICS) == set(OPCODES)
