"""The conformance vectors of spec/conformance/*.json, run against every executor and policy.

Each run vector gives a program, bit-exact inputs and the expected outputs per numerics policy
(spec/conformance/make_vectors.py computes them with an oracle that does not use vpasm). Every
vector runs on the ``reference`` and the ``simd`` backend (and two more SIMD configurations,
see BACKENDS) under each policy it gives, one test id per (vector, backend, policy), and every
pinned component must match to the bit: float32
bits under ``spec`` and ``fast``, float64 bits under ``exact``. A NaN is pinned too (the
canonical +NaN 0x7FC00000 under spec and exact) except where the vector says ``"nan"`` (any NaN,
allowed only under fast). Vertex state programs run through ``vpasm.run_state_program``, which
has only the reference executor; load vectors check the diagnostic code of a program.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import vpasm
from vpasm.asm.isa import OPCODES
from vpasm.sim import policies

VECTOR_DIR = Path(__file__).resolve().parent.parent / "spec" / "conformance"
FILES = sorted(VECTOR_DIR.glob("*.json"))
#: Executor configurations: the two backends; the SIMD one again with one vertex per chunk on
#: two threads (its chunking and threading paths); and, for spec only, the SIMD one with its
#: software rounding instead of the CPU's round-toward-zero mode; and the SIMD one on its
#: fused tier (the compiled kernel, every policy; for spec also with the kernel's software
#: rounding). Same bits required of all.
BACKENDS = ("reference", "simd", "simd_chunked", "simd_software", "simd_fused",
            "simd_fused_software")
RUN_OPTIONS: dict[str, dict[str, Any]] = {
    "reference": {"backend": "reference"},
    "simd": {"backend": "simd"},
    "simd_chunked": {"backend": "simd", "chunk": 1, "threads": 2},
    "simd_software": {"backend": "simd", "hardware_rounding": False},
    "simd_fused": {"backend": "simd", "jit": "always"},
    "simd_fused_software": {"backend": "simd", "jit": "always", "hardware_rounding": False},
}
ONLY_POLICY = {"simd_software": "spec", "simd_fused_software": "spec"}
POLICIES = policies.names()  # every registered policy, the machine's included

#: (vector id, backend, policy) -> why it fails: a vpasm bug, never a reason to change a vector.
#: (Empty: the bugs these vectors found are fixed; strict xfails would flag a fixed one.)
XFAIL: dict[tuple[str, str, str], str] = {}
#: Load vectors (vector id -> why) that vpasm gets wrong.
XFAIL_LOAD: dict[str, str] = {}


def _load() -> list[dict[str, Any]]:
    vectors = []
    for path in FILES:
        doc = json.loads(path.read_text(encoding="utf-8"))
        for v in doc["vectors"]:
            v["_file"] = path.name
            vectors.append(v)
    return vectors


VECTORS = _load()
RUN = [v for v in VECTORS if v.get("kind", "run") == "run"]
STATE = [v for v in VECTORS if v.get("kind") == "state"]
LOAD = [v for v in VECTORS if v.get("kind") == "load"]


def source(vector: dict[str, Any]) -> str:
    program = vector["program"]
    return program if isinstance(program, str) else "\n".join(program) + "\n"


def policies_of(vector: dict[str, Any]) -> list[str]:
    given = {p for per in vector["expect"].values() for p in per}
    return [p for p in POLICIES if p in given]


def floats(tokens: list[str]) -> np.ndarray:
    """float32 values from their bit patterns."""
    return np.array([int(t, 16) for t in tokens], dtype=np.uint32).view(np.float32)


def attribute(value: list[Any]) -> np.ndarray:
    """A list of rows is per-vertex data (n, k); a flat list is a current value (k,)."""
    if value and isinstance(value[0], list):
        return np.stack([floats(row) for row in value])
    return floats(value)


def _params(vectors: list[dict[str, Any]], backends: tuple[str, ...]) -> list[Any]:
    out = []
    for v in vectors:
        for backend in backends:
            for policy in policies_of(v):
                if ONLY_POLICY.get(backend, policy) != policy:
                    continue
                key = (v["id"], backend, policy)
                marks = ([pytest.mark.xfail(strict=True, reason=XFAIL[key])]
                         if key in XFAIL else [])
                out.append(pytest.param(v, backend, policy, id="-".join(key), marks=marks))
    return out


def _describe(x: Any) -> str:
    a = np.asarray(x)
    bits = a.view(np.uint32 if a.dtype == np.float32 else np.uint64)
    width = 8 if a.dtype == np.float32 else 16
    return f"{a!r} (0x{int(bits):0{width}x})"


def mismatch(got: Any, tok: str | None, policy: str) -> str | None:
    """Why ``got`` does not match the token, or None when it does."""
    if tok is None:
        return None
    g = np.asarray(got)
    if tok == "nan":
        return None if np.isnan(g) else f"expected a NaN, got {_describe(g)}"
    if policy == "exact":
        if len(tok) == 10:
            want = floats([tok])[0].astype(np.float64)
        else:
            want = np.uint64(int(tok, 16)).view(np.float64)
        ok = g.view(np.uint64) == want.view(np.uint64)
    else:
        want = floats([tok])[0]
        ok = g.view(np.uint32) == want.view(np.uint32)
    return None if ok else f"expected {_describe(want)}, got {_describe(g)}"


def compare(vector: dict[str, Any], policy: str, results: dict[str, np.ndarray]) -> None:
    dtype = np.float64 if policy == "exact" else np.float32
    problems = []
    for out, per in vector["expect"].items():
        if policy not in per:
            continue
        table = per[policy]
        got = np.asarray(results[out])
        assert got.dtype == dtype, f"{out}: dtype {got.dtype}, expected {np.dtype(dtype)}"
        assert got.shape == (len(table), 4), f"{out}: shape {got.shape}"
        for i, row in enumerate(table):
            for c, tok in enumerate(row):
                why = mismatch(got[i, c], tok, policy)
                if why:
                    problems.append(f"{out}[{i}].{'xyzw'[c]}: {why}")
    assert not problems, f"{vector['id']} ({vector['why']}):\n  " + "\n  ".join(problems)


@pytest.mark.parametrize(("vector", "backend", "policy"), _params(RUN, BACKENDS))
def test_run_vector(vector: dict[str, Any], backend: str, policy: str) -> None:
    attrs = {int(k): attribute(v) for k, v in vector.get("attributes", {}).items()}
    consts = {int(k): floats(v) for k, v in vector.get("constants", {}).items()}
    results = vpasm.run(source(vector), attributes=attrs, constants=consts,
                        outputs=list(vector["expect"]), numerics=policy, **RUN_OPTIONS[backend])
    compare(vector, policy, results)


@pytest.mark.parametrize(("vector", "backend", "policy"), _params(STATE, ("reference",)))
def test_state_vector(vector: dict[str, Any], backend: str, policy: str) -> None:
    consts = {int(k): floats(v) for k, v in vector.get("constants", {}).items()}
    table = vpasm.run_state_program(source(vector), constants=consts,
                                    v0=floats(vector["v0"]), numerics=policy)
    results = {reg: table[int(reg[2:-1])][None, :] for reg in vector["expect"]}
    compare(vector, policy, results)


def _load_params() -> list[Any]:
    return [pytest.param(v, id=v["id"], marks=[pytest.mark.xfail(strict=True,
                                                                 reason=XFAIL_LOAD[v["id"]])]
                         if v["id"] in XFAIL_LOAD else []) for v in LOAD]


@pytest.mark.parametrize("vector", _load_params())
def test_load_vector(vector: dict[str, Any]) -> None:
    text = source(vector)
    diagnostics = vpasm.check(text)
    codes = [d.code for d in diagnostics]
    if vector["diagnostic"] is None:
        assert codes == [], f"{vector['why']}: unexpected {codes}"
        return
    assert codes == [vector["diagnostic"]], f"{vector['why']}: got {codes}"
    if "offset" in vector:
        assert diagnostics[0].offset == vector["offset"]
    with pytest.raises(vpasm.ProgramError):
        vpasm.parse(text)


def test_vectors_exist() -> None:
    assert len(FILES) >= 10
    assert len(RUN) > 300 and STATE and LOAD
    ids = [v["id"] for v in VECTORS]
    assert len(ids) == len(set(ids)), "vector ids must be unique"


def test_tokens_are_well_formed() -> None:
    """Every expectation pins a value as the format says: 8 or 16 hex digits (16 only under
    exact), "nan" only under fast, null sparingly; each policy pins something."""
    for v in RUN + STATE:
        assert v["expect"], v["id"]
        for out, per in v["expect"].items():
            assert set(per) <= set(POLICIES), (v["id"], out)
            for policy, table in per.items():
                flat = [t for row in table for t in row]
                assert len(flat) == 4 * len(table), (v["id"], out, policy)
                assert any(t is not None for t in flat), (v["id"], out, policy)
                for t in flat:
                    if t is None:
                        continue
                    if t == "nan":
                        assert policy == "fast", (v["id"], "a NaN is pinned under " + policy)
                        continue
                    assert t.startswith("0x") and len(t) in (10, 18), (v["id"], t)
                    assert len(t) == 10 or policy == "exact", (v["id"], t)
                    int(t, 16)


def test_every_opcode_is_covered() -> None:
    """Every opcode of the table is the subject of some vector and appears in a program."""
    declared = {op for v in RUN + STATE for op in v["opcodes"]}
    used = {ins.opcode for v in RUN + STATE for ins in vpasm.parse(source(v)).instructions}
    assert set(OPCODES) <= declared, sorted(set(OPCODES) - declared)
    assert set(OPCODES) <= used, sorted(set(OPCODES) - used)


def test_every_policy_and_backend_is_exercised() -> None:
    params = _params(RUN, BACKENDS)
    seen = {(p.values[1], p.values[2]) for p in params}
    pinned = {p for v in RUN for per in v["expect"].values() for p in per}
    assert seen == {(b, p) for b in BACKENDS for p in POLICIES
                    if p in pinned and ONLY_POLICY.get(b, p) == p}
    # The machine's policy is pinned by the hardware vectors instead (measured bits, which
    # tests/test_nv2a_hardware.py runs on every tier); every other policy by the run vectors.
    machine = policies.machine()
    hardware = [v for v in VECTORS if v.get("kind") == "hardware"]
    assert set(POLICIES) <= pinned | {machine}
    assert machine is None or (hardware and all(
        machine in per for v in hardware for per in v["expect"].values()))
    assert set(XFAIL_LOAD) <= {v["id"] for v in LOAD}
    assert {k[0] for k in XFAIL} <= {v["id"] for v in RUN + STATE}
