"""The reference executor: the instructions' definitions (`vpasm.asm.semantics`) run as written.

The machine of `vpasm.asm.semantics` under the run's numerics policy, with every register
component a per-vertex array (or a scalar, for a constant): every instruction and every
component is computed, in program order, with no liveness tricks. This executor is written to be
read, and the fast executor is checked against it bit for bit.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from ...asm.ir import Program
from ...asm.semantics import Executed, Machine
from .. import numerics as nm
from .. import policies
from . import RunInputs, canonical_nans, full_attribute, gather


class ArrayReads:
    """Reads of the run's data: v[] and c[] components as arrays over the ``n`` vertices, of the
    policy dtype (attributes conditioned by the policy)."""

    def __init__(self, n: int, attributes: dict[int, np.ndarray], constants: np.ndarray,
                 policy: nm.Numerics) -> None:
        self.n, self.policy, self.attributes = n, policy, attributes
        self.constants = np.array(constants, dtype=policy.dtype)  # a state program may write it
        self._full: dict[int, np.ndarray] = {}

    def attribute(self, index: int, comp: int) -> np.ndarray:
        if index not in self._full:  # (n, 4) or (1, 4), missing components filled (§2.14.1.1)
            self._full[index] = full_attribute(self.attributes[index], self.policy)
        return np.ascontiguousarray(np.broadcast_to(self._full[index][:, comp], (self.n,)))

    def parameter(self, index: int, comp: int) -> np.ndarray:
        return np.full(self.n, self.constants[index, comp])

    def relative(self, a0: Any, offset: int, comp: int) -> np.ndarray:
        return np.broadcast_to(gather(a0, offset, self.constants[:, comp]), (self.n,)).copy()

    def write_parameter(self, index: int, comp: int, value: Any) -> None:
        self.constants[index, comp] = np.asarray(value).reshape(-1)[0]


def machine(program: Program, n: int, attributes: dict[int, np.ndarray], constants: np.ndarray,
            policy: nm.Numerics) -> Machine:
    """The machine that runs ``program`` over ``n`` vertices under ``policy``."""
    return Machine(program, policy, ArrayReads(n, attributes, constants, policy))


def output_array(values: list[Any], n: int, dtype: np.dtype[Any]) -> np.ndarray:
    """An output register's four components as one (n, 4) array."""
    out = np.empty((n, 4), dtype=dtype)
    for c, v in enumerate(values):
        out[:, c] = v
    return out


def execute(inputs: RunInputs, trace: Callable[[Executed], None] | None = None
            ) -> dict[int, np.ndarray]:
    """Run ``inputs.program`` over every vertex; see vpasm.sim.backends.RunInputs."""
    policy = nm.get(inputs.numerics)
    m = machine(inputs.program, inputs.n, inputs.attributes, inputs.constants, policy)
    with nm.quiet():
        m.run(trace)
    results = {o: output_array(m.outputs[o], inputs.n, policy.dtype) for o in inputs.outputs}
    return canonical_nans(results) if policy.policy.canonical_outputs else results


def execute_state_program(program: Program, constants: np.ndarray, v0: np.ndarray,
                          numerics: str | None = None) -> np.ndarray:
    """§2.14.4: run a vertex state program once with v[0] = ``v0``; the new 96 constants (under
    ``numerics``, by default the default policy)."""
    policy = nm.get(numerics or policies.default())
    m = machine(program, 1, {0: np.asarray(v0, dtype=np.float64).reshape(1, -1)}, constants,
                policy)
    with nm.quiet():
        m.run()
    return m.reads.constants  # type: ignore[attr-defined, no-any-return]
