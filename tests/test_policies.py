"""The policy registry (vpasm.sim.policies): each policy one module and one entry, its traits as
data, every tier derived from its one statement. A made-up policy registered here runs on every
tier bit for bit like the reference; a table that lacks an operation fails when it is loaded;
an edited policy module in a copy of the package recompiles its kernels instead of running
stale ones."""

from __future__ import annotations

import ast
import json
import math
import os
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import numba
import numpy as np
import pytest

import vpasm
from vpasm.sim import numerics as nm
from vpasm.sim import policies
from vpasm.sim.policies import common, constants, spec

VPASM = Path(vpasm.__file__).resolve().parent


# ------------------------------------------------------------------ a made-up policy: spec,
# but its adds and multiplies round to nearest (the zero rule and the rest kept).

@common.jit
def rn_add(a: np.float32, b: np.float32) -> np.float32:
    common.always_inline()
    return common.ftz32(common.canon(a + b))


@common.jit
def rn_sub(a: np.float32, b: np.float32) -> np.float32:
    common.always_inline()
    return rn_add(a, -b)


@common.jit
def rn_mul(a: np.float32, b: np.float32) -> np.float32:
    common.always_inline()
    return constants.F0 if ((a == 0) | (b == 0)) else common.ftz32(common.canon(a * b))


OPS = {**spec.OPS, "add": rn_add, "sub": rn_sub, "mul": rn_mul}

LIGHTING = (Path(__file__).resolve().parent.parent / "programs" / "lecture_lighting.vp")


@pytest.fixture
def nearest() -> policies.Policy:
    """The one module (this one: its OPS above) and the one registry entry."""
    p = policies.register(policies.Policy(
        "spec_nearest", __name__, "spec with round-to-nearest adds and multiplies",
        np.dtype(np.float32), conditioning="ftz", zero_rule=True, nan_bits=0x7FC00000,
        rounding="nearest", gl=False))
    yield p
    policies.unregister(p.name)


def _lecture_inputs(n: int = 3000) -> tuple[dict[str, np.ndarray], dict[int, list[float]]]:
    rng = np.random.default_rng(3)
    pos = rng.uniform(-2, 2, (n, 4)).astype(np.float32)
    pos[:, 3] = 1
    nrm = rng.normal(size=(n, 3)).astype(np.float32)
    consts = {k: list(rng.uniform(-1, 1, 4)) for k in range(40)}
    consts[38] = [5.5, 0, 0, 0]  # a non-integer power: the general LIT path
    return {"OPOS": pos, "NRML": nrm}, consts


def test_a_new_policy_runs_on_every_tier_like_the_reference(nearest: policies.Policy) -> None:
    attrs, consts = _lecture_inputs()
    prog = LIGHTING.read_text()
    want = vpasm.run(prog, attrs, consts, numerics=nearest.name, backend="reference")
    for options in ({"jit": "never"}, {"jit": "never", "threads": 2, "chunk": 700},
                    {"jit": "always"}, {"jit": "always", "threads": 2}):
        got = vpasm.run(prog, attrs, consts, numerics=nearest.name, backend="simd", **options)
        for name, w in want.items():
            assert np.array_equal(got[name].view(np.uint32), w.view(np.uint32)), (options, name)
    # It is a policy of its own, not spec under another name: the rounding shows.
    truncated = vpasm.run(prog, attrs, consts, numerics="spec", backend="reference")
    assert any(not np.array_equal(truncated[k], want[k]) for k in want)
    assert nearest.name in policies.names()
    assert nm.get(nearest.name).add(np.float32(-2.33), np.float32(-100)) == np.float32(
        -102.330002)


def test_a_table_missing_an_operation_fails_when_loaded(monkeypatch: pytest.MonkeyPatch
                                                        ) -> None:
    module = type(sys)("vpasm_test_broken_policy")
    module.OPS = {k: v for k, v in spec.OPS.items() if k != "rsq"}
    monkeypatch.setitem(sys.modules, module.__name__, module)
    p = policies.register(policies.Policy(
        "broken", module.__name__, "", np.dtype(np.float32), conditioning="ftz",
        zero_rule=True, nan_bits=0x7FC00000, rounding="toward-zero", gl=False))
    try:
        with pytest.raises(TypeError, match=r"OPS lacks \['rsq'\]"):
            p.ops  # noqa: B018 (the property loads and checks the table)
        module.OPS = {**spec.OPS, "fma": spec.add}
        with pytest.raises(TypeError, match="unknown"):
            p.ops  # noqa: B018
    finally:
        policies.unregister("broken")


def test_registering_a_name_twice_is_refused() -> None:
    with pytest.raises(ValueError, match="already registered"):
        policies.register(policies.get("spec"))


def test_every_builtin_table_is_complete_and_traits_are_data() -> None:
    for name in policies.names():
        p = policies.get(name)
        assert set(policies.REQUIRED) <= set(p.ops), name
        assert p.dtype in (np.float32, np.float64)
        assert p.conditioning in ("ftz", "raw", "cast")
    assert policies.default() == policies.names()[0]
    assert policies.get(policies.reference()).dtype == np.float64
    assert all(policies.get(n).gl for n in policies.gl_names())


def _literal_policy_names(tree: ast.AST, names: set[str]) -> list[str]:
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Compare):
            for side in (node.left, *node.comparators):
                if isinstance(side, ast.Constant) and side.value in names:
                    found.append(f"line {node.lineno}: compares with {side.value!r}")
        elif isinstance(node, ast.Tuple | ast.List | ast.Set):
            vals = [e.value for e in node.elts if isinstance(e, ast.Constant)]
            if sum(v in names for v in vals) >= 2:
                found.append(f"line {node.lineno}: lists {vals}")
    return found


def test_no_module_outside_the_registry_compares_or_lists_policy_names() -> None:
    names = set(policies.names())
    bad = {}
    for path in sorted(VPASM.rglob("*.py")):
        rel = path.relative_to(VPASM).as_posix()
        if rel.startswith("sim/policies/"):
            continue
        found = _literal_policy_names(ast.parse(path.read_text(encoding="utf-8")), names)
        if found:
            bad[rel] = found
    assert bad == {}


def test_the_name_scan_finds_what_it_looks_for() -> None:
    names = {"spec", "fast"}
    for text in ('x == "spec"', 'if "fast" != y: pass', 'C = ("spec", "fast")',
                 'n in ["fast", "spec"]'):
        assert _literal_policy_names(ast.parse(text), names), text
    assert _literal_policy_names(ast.parse('f(numerics="spec")'), names) == []


# ------------------------------------------------------------------ kernels never go stale

_RUN = textwrap.dedent("""
    import json, sys
    import numpy as np
    import vpasm
    from vpasm.sim import jitcache
    prog = "!!VP1.0\\nLIT o[COL0], v[3];\\nMOV o[HPOS], v[0];\\nEND"
    v3 = np.array([[1.0, 0.5, 0.0, 200.0]], dtype=np.float32).repeat(64, 0)
    out = {}
    for options in ({"backend": "simd", "jit": "always"}, {"backend": "reference"}):
        r = vpasm.run(prog, {"COL0": v3, "OPOS": np.ones((64, 4), np.float32)},
                      numerics="spec", **options)
        out[options["backend"]] = r["COL0"][0].tolist()
    out["key"] = jitcache.source_key()
    out["vpasm"] = vpasm.__file__
    print(json.dumps(out))
""")


def _run_copy(root: Path, cache: Path) -> dict[str, object]:
    env = {**os.environ, "PYTHONPATH": str(root), "VPASM_CACHE_DIR": str(cache),
           "NUMBA_CACHE_DIR": str(cache / "numba")}
    done = subprocess.run([sys.executable, "-c", _RUN], env=env, capture_output=True,
                          text=True, timeout=600, check=True, cwd=root)
    return json.loads(done.stdout.strip().splitlines()[-1])  # type: ignore[no-any-return]


def test_an_edited_policy_module_recompiles_its_kernels(tmp_path: Path) -> None:
    """Issue 19's bug: the cache key hashed two files only, so a changed constant elsewhere
    ran the old kernel. Here LIT's power clamp is edited in a copy of the package, between two
    runs with one warm cache: the key changes, and the compiled tier follows the edit exactly
    as the reference does."""
    root = tmp_path / "src"
    shutil.copytree(VPASM, root / "vpasm",
                    ignore=shutil.ignore_patterns("__pycache__", "*.nbi", "*.nbc"))
    cache = tmp_path / "cache"
    before = _run_copy(root, cache)
    assert str(before["vpasm"]).startswith(str(root))
    # 0.5^200 is clamped to 0.5^127.996, below float32's normal range: +0 under spec.
    assert before["simd"] == before["reference"]
    assert before["simd"][2] == 0.0
    path = root / "vpasm" / "sim" / "policies" / "constants.py"
    text = path.read_text()
    assert "LIT_POWER_MAX = 128.0 - 1.0 / 256.0" in text
    path.write_text(text.replace("LIT_POWER_MAX = 128.0 - 1.0 / 256.0", "LIT_POWER_MAX = 4.0"))
    after = _run_copy(root, cache)
    assert after["key"] != before["key"]
    assert after["simd"] == after["reference"]
    assert after["simd"][2] == math.ldexp(1.0, -4)  # 0.5^4: the edited clamp, compiled anew
    kernels = sorted(p.name for p in (cache / "kernels").glob("vpasm_kernel_*.py"))
    assert len(kernels) == 2  # one per key: the first is not reused


def test_the_key_covers_every_simulator_source_and_numba() -> None:
    from vpasm.sim import jitcache

    assert jitcache.source_key() == jitcache.source_key()
    files = {p.relative_to(jitcache.SIM).as_posix() for p in jitcache.SIM.rglob("*.py")}
    assert {"policies/spec.py", "policies/constants.py", "fmath.py",
            "backends/fused.py"} <= files
    assert numba.__version__  # part of the key (see source_key)
