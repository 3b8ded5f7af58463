"""No policy's bits come from a library transcendental: every module a run's arithmetic passes
through is scanned for calls of NumPy's, math's (or anyone's) exp/log/pow family and for
``**``. Their bits depend on the CPU (NumPy dispatches SVML loops on AVX-512); vpasm's own
functions (`vpasm.sim.fmath`) are fixed sequences of IEEE operations instead."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

VPASM = Path(__file__).resolve().parent.parent / "vpasm"
#: Every module on a policy's path: the instructions' definitions and the whole simulator layer
#: (the policies, the float math, the executors, the front end of a run).
POLICY_PATH = ["asm/semantics.py", *sorted(p.relative_to(VPASM).as_posix()
                                           for p in (VPASM / "sim").rglob("*.py"))]
TRANSCENDENTAL = {"exp", "exp2", "expm1", "exp10", "log", "log2", "log10", "log1p", "power",
                  "float_power", "pow", "logaddexp", "logaddexp2", "sinh", "cosh", "tanh",
                  "sin", "cos", "tan", "arctan2", "cbrt", "fma"}
MODULES = {"math", "np", "numpy", "cmath", "scipy", "mpmath"}


def library_transcendentals(source: str) -> list[str]:
    found = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Attribute) and node.attr in TRANSCENDENTAL:
            base = node.value
            while isinstance(base, ast.Attribute):
                base = base.value
            if isinstance(base, ast.Name) and base.id in MODULES:
                found.append(f"line {node.lineno}: {ast.unparse(node)}")
        elif isinstance(node, ast.ImportFrom) and node.module in MODULES:
            found += [f"line {node.lineno}: from {node.module} import {a.name}"
                      for a in node.names if a.name in TRANSCENDENTAL]
        elif isinstance(node, ast.BinOp | ast.AugAssign) and isinstance(node.op, ast.Pow):
            found.append(f"line {node.lineno}: ** ({ast.unparse(node)})")
        elif isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and (
                node.func.id == "pow"):
            found.append(f"line {node.lineno}: pow()")
    return found


@pytest.mark.parametrize("module", POLICY_PATH)
def test_no_library_transcendental_on_a_policys_path(module: str) -> None:
    assert library_transcendentals((VPASM / module).read_text(encoding="utf-8")) == []


def test_the_scan_finds_what_it_looks_for() -> None:
    """The scan itself can fail: each form it must catch, caught."""
    for bad in ("np.exp2(x)", "numpy.log(x)", "math.pow(a, b)", "x ** 0.5", "x **= 2",
                "pow(a, b)", "from math import log2", "np.emath.log(x)"):
        assert library_transcendentals(bad), bad
    assert library_transcendentals("fmath.exp2_64(x)\nnp.sqrt(x)\nnp.floor(x)") == []
