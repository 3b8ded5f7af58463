"""The NV_vertex_program issues list's EXP and LOG refinement macros, run as the programs in
programs/: its accuracy claims (EXP: max abs error < 3.77e-7 over [0, 1); LOG: < 1.79e-7 over
[1, 2)) measured on 2^20 evenly spaced float32 inputs under each policy.

Measured (this suite): EXP 3.58e-7 (spec), 3.88e-7 (fast), 3.6e-9 (exact); LOG 2.60e-7 (spec),
2.05e-7 (fast), 1.19e-7 (exact). Both claims hold in float64 (exact), and EXP's under spec too;
float32 evaluation with round to nearest (fast) exceeds the EXP claim slightly and both float32
policies exceed the LOG claim, as the issues list itself warns ("actual vertex program
precision may be slightly less accurate than this"). The bounds below pin today's values."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import vpasm

PROGRAMS = Path(__file__).resolve().parent.parent / "programs"
N = 1 << 20
CE0 = (9.61597636e-03, -1.32823968e-03, 1.47491097e-04, -1.08635004e-05)
CE1 = (1.00000000e00, -6.93147182e-01, 2.40226462e-01, -5.55036440e-02)
CL0 = (2.41873696e-01, -1.37531206e-01, 5.20646796e-02, -9.31049418e-03)
CL1 = (1.44268966e00, -7.21165776e-01, 4.78684813e-01, -3.47305417e-01)


def max_error(name: str, xs: np.ndarray, constants: dict, truth, numerics: str) -> float:  # type: ignore[no-untyped-def]
    source = (PROGRAMS / name).read_text()
    out = vpasm.run(source, {"TEX0": xs[:, None]}, constants, outputs=["TEX0"],
                    numerics=numerics)["TEX0"]
    assert np.all(out[:, 0] == out[:, 3])  # the macro writes its result to every component
    return float(np.abs(out[:, 0].astype(np.float64) - truth(xs.astype(np.float64))).max())


@pytest.mark.parametrize(("numerics", "bound"), [("exact", 3.77e-7), ("spec", 3.77e-7),
                                                 ("fast", 4.0e-7)])
def test_exp_macro(numerics: str, bound: float) -> None:
    xs = (np.arange(N) / N).astype(np.float32)  # [0, 1)
    err = max_error("exp_macro.vp", xs, {10: CE0, 11: CE1}, np.exp2, numerics)
    assert err < bound
    # and it is a refinement: far better than EXP's own 2^-11 approximation
    assert err < 2.0**-11 / 1000


@pytest.mark.parametrize(("numerics", "bound"), [("exact", 1.79e-7), ("spec", 2.7e-7),
                                                 ("fast", 2.2e-7)])
def test_log_macro(numerics: str, bound: float) -> None:
    xs = (1.0 + np.arange(N) / N).astype(np.float32)  # [1, 2)
    err = max_error("log_macro.vp", xs, {10: CL0, 11: CL1, 12: (1.0, 0, 0, 0)}, np.log2,
                    numerics)
    assert err < bound
    assert err < 2.0**-11 / 1000
