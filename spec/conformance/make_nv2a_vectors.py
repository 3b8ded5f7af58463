#!/usr/bin/env python3
"""Regenerate the NV2A hardware vectors of this folder from the machine's measured results:
``python spec/conformance/make_nv2a_vectors.py [path/to/expectations.json]``.

Two files come out, in the format of the other vectors here (see ``make_vectors.py``) with
``"kind": "hardware"`` (they pin only the ``nv2a`` policy, the machine's bits, so the runner of
the spec's vectors leaves them to ``tests/test_nv2a_hardware.py``):

* ``nv2a_machine.json``: the 1,309 records of abaire/nv2a_vsh_cpu's
  ``test/exceptional_values/expectations.json`` (read from the path given, by default the
  copy in ``shared/reference/nv2a-hardware/`` beside the checkout), one vector per (op, case),
  the records' bits in ``expect``. How a record maps to a program follows that repository's
  ``test/exceptional_values/test_exceptional_values.cpp``: operands a, b, c in c[0], c[1],
  c[2] (hardware constants 96..98), the attribute programs with A, B, C in v[1], v[2], v[3],
  the fog chain on P in c[0] or v[0], ARL reading marker constants. Each pinned component
  says how it is judged: ``bits`` (bit for bit), ``approximate`` (nv2a_vsh_cpu's
  kApproximateOutputs: a finite normal result of the machine's sign within a relative
  tolerance, anything else bit for bit) or ``unverified`` (nv2a_vsh_cpu's
  kUnverifiedApproximations, judged here like ``approximate`` with the tolerance named).
* ``nv2a_rounding.json``: the hardware-checked probes of abaire/nxdk_low_level_nv2a_tests'
  ``src/vsh_tests/test_vsh_rounding_{add,mul,mad,dot,dst}.cpp``, transcribed below (label,
  operand bits, the expected bits its log checks), each with the file and revision it is
  from.

Measured values are facts: nothing here computes an expected value. Only the standard library.
"""

from __future__ import annotations

import json
import re
import sys
from pathlib import Path
from typing import Any

HERE = Path(__file__).resolve().parent
RECORDS = Path("shared") / "reference" / "nv2a-hardware" / "expectations.json"
FORMAT = ("tokens: '0x' + 8 hex digits = float32 bits, null = not pinned; kind 'hardware': "
          "only the nv2a policy is pinned (the machine's bits); check per component: bits, "
          "approximate or unverified (a finite normal result of the machine's sign within the "
          "relative tolerance, anything else bit for bit); see make_nv2a_vectors.py")
VSH_CPU = {"repo": "abaire/nv2a_vsh_cpu", "file": "test/exceptional_values/expectations.json",
           "revision": "5749648c6d01efe5ffcd7cdd6d1ee8f1bd13a22d",
           "mapping": "test/exceptional_values/test_exceptional_values.cpp at "
                      "d0005c7469a5029165526a55849f98d5ef67b776",
           "hardware_log": "abaire/nxdk_low_level_nv2a_tests at "
                           "c5e9319ae660e59b5e6144e1ef4adf593241db07"}
TESTS_REPO = "abaire/nxdk_low_level_nv2a_tests"
COMPONENTS = "xyzw"
#: nv2a_vsh_cpu's kApproximateOutputs: (op, component) -> relative tolerance.
APPROXIMATE = {("EXPP", "z"): 1.0 / 4096.0, ("LIT", "z"): 1.0 / 256.0}
#: nv2a_vsh_cpu's kUnverifiedApproximations: (op, case, component). It leaves them out; they
#: are judged here within the tolerance of UNVERIFIED_TOLERANCE.
UNVERIFIED = {("LOGP", "1.5", "z"), ("LOGP", "FLT_MAX", "z"),
              ("LIT", "N.L 1, N.H 2, power +inf", "z"), ("LIT", "N.L 1, N.H 2, power 128", "z"),
              ("const rsq(d2)", "(1, 2, 3, 1)", "x"), ("const d2 * rsq(d2)", "(1, 2, 3, 1)", "x"),
              ("attr rsq(d2)", "(1, 2, 3, 1)", "x"), ("attr d2 * rsq(d2)", "(1, 2, 3, 1)", "x")}
UNVERIFIED_TOLERANCE = {"LOGP": 1.0 / 4096.0, "LIT": 1.0 / 256.0}
DEFAULT_TOLERANCE = 1.0 / 4096.0
MARKER = 0x42C80000  # ARL's marker constant k holds MARKER + (k << 16) in every component
MARKERS = 8

# Instructions of the simple records: the VP1.x opcode, its sources, whether VP1.1.
SIMPLE = {"MUL": ("MUL", 2), "ADD": ("ADD", 2), "MAD": ("MAD", 3), "DP3": ("DP3", 2),
          "DPH": ("DPH", 2), "DP4": ("DP4", 2), "MIN": ("MIN", 2), "MAX": ("MAX", 2),
          "SLT": ("SLT", 2), "SGE": ("SGE", 2), "DST": ("DST", 2), "RCP": ("RCP", 1),
          "RCC": ("RCC", 1), "RSQ": ("RSQ", 1), "EXPP": ("EXP", 1), "LOGP": ("LOG", 1),
          "LIT": ("LIT", 1)}
SCALAR_SOURCE = {"RCP", "RCC", "RSQ", "EXP", "LOG"}
VP11 = {"DPH", "RCC"}
PATHS = {"A * B": ("MUL", "ab"), "B * A": ("MUL", "ba"), "A * B + C": ("MAD", "abc"),
         "B * A + C": ("MAD", "bac"), "A + B": ("ADD", "ab"), "DP3(A, B)": ("DP3", "ab"),
         "DP4(A, B)": ("DP4", "ab"), "DPH(A, B)": ("DPH", "ab"), "DPH(B, A)": ("DPH", "ba"),
         "MIN(A, B)": ("MIN", "ab"), "MAX(A, B)": ("MAX", "ab")}
FOG = {"rcp(P.w)": 0, "P * rcp(P.w)": 1, "d2": 2, "rsq(d2)": 3, "d2 * rsq(d2)": 4}


def tok(bits: int) -> str:
    return f"0x{bits & 0xFFFFFFFF:08x}"


def vec(value: Any) -> list[str]:
    """A record's operand as four tokens (a scalar operand fills all four components)."""
    values = value if isinstance(value, list) else [value] * 4
    return [tok(int(v, 16)) for v in values]


def slug(text: str) -> str:
    return re.sub(r"[^0-9A-Za-z.+-]+", "_", text).strip("_")


def header(opcodes: set[str]) -> str:
    return "!!VP1.1" if opcodes & VP11 else "!!VP1.0"


def program_of(group: str, op: str) -> tuple[list[str], str, set[str]]:
    """The program of a record's op, the register file its operands go to ('c' or 'v'), and
    its opcodes."""
    if group in ("mac", "ilu") and op in SIMPLE:
        name, n = SIMPLE[op]
        if name in SCALAR_SOURCE:
            body = [f"{name} o[HPOS], c[0].x;"]
        elif n == 1:
            body = [f"{name} o[HPOS], c[0];"]
        else:  # one c[] register per instruction (§2.14.1.7): the operands go through R0..R2
            body = [f"MOV R{i}, c[{i}];" for i in range(n)]
            body.append(f"{name} o[HPOS], " + ", ".join(f"R{i}" for i in range(n)) + ";")
        return body, "c", {name} | ({"MOV"} if n > 1 and name not in SCALAR_SOURCE else set())
    if op == "ARL":
        return ["ARL A0.x, v[0].x;", "MOV o[HPOS], c[A0.x];"], "v", {"ARL", "MOV"}
    if group == "mov":
        m = re.fullmatch(r"MOV (-?)(c|r0|v1)(?:\.([xyzw]{4}))?", op)
        if not m:
            raise ValueError(f"unknown MOV record {op!r}")
        sign, src, swz = m.groups()
        suffix = f".{swz}" if swz else ""
        if src == "c":
            return [f"MOV o[HPOS], {sign}c[0]{suffix};"], "c", {"MOV"}
        if src == "v1":
            return [f"MOV o[HPOS], {sign}v[1]{suffix};"], "v1", {"MOV"}
        return ["MOV R0, c[0];", f"MOV o[HPOS], {sign}R0{suffix};"], "c", {"MOV"}
    where, _, rest = op.partition(" ")
    if group == "paths":
        name, order = PATHS[rest]
        bank = "c" if where == "const" else "v"
        regs = {"a": 0, "b": 1, "c": 2}
        src = [f"c[{regs[k]}]" if bank == "c" else f"v[{regs[k] + 1}]" for k in order]
        body = [f"MOV R{i}, {s};" for i, s in enumerate(src)]
        body.append(f"{name} o[HPOS], " + ", ".join(f"R{i}" for i in range(len(src))) + ";")
        return body, bank, {name, "MOV"}
    if group == "fog_chain":
        p = "c[0]" if where == "const" else "v[0]"
        body = [f"RCP R0.x, {p}.w;", f"MUL R1, {p}, R0.x;", "DP3 R2.x, R1, R1;",
                "RSQ R3.x, R2.x;", "MUL R4.x, R2.x, R3.x;", f"MOV o[HPOS], R{FOG[rest]};"]
        return body, p[0] + "0", {"RCP", "MUL", "DP3", "RSQ", "MOV"}
    raise ValueError(f"no program for record {group} {op!r}")


def check_of(op: str, case: str, component: str) -> tuple[str, float | None]:
    if (op, case, component) in UNVERIFIED:
        return "unverified", UNVERIFIED_TOLERANCE.get(op, DEFAULT_TOLERANCE)
    if (op, component) in APPROXIMATE:
        return "approximate", APPROXIMATE[(op, component)]
    return "bits", None


def expected_bits(op: str, hw: str) -> int:
    if op != "ARL":
        return int(hw, 16)
    m = re.fullmatch(r"c\[(\d+)\]", hw)
    return MARKER + (int(m.group(1)) << 16) if m else 0  # out of range reads 0


def machine_vectors(doc: dict[str, Any]) -> list[dict[str, Any]]:
    groups: dict[tuple[str, str, str], list[dict[str, Any]]] = {}
    for r in doc["records"]:
        groups.setdefault((r["group"], r["op"], r["case"]), []).append(r)
    out = []
    for (group, op, case), records in groups.items():
        body, bank, opcodes = program_of(group, op)
        inputs = records[0]["inputs"]
        row: list[str | None] = [None] * 4
        checks: dict[str, str] = {}
        tolerance: dict[str, float] = {}
        for r in records:
            if r["inputs"] != inputs:
                raise ValueError(f"{op} [{case}]: records disagree about the inputs")
            comp = r.get("component", "x")
            i = COMPONENTS.index(comp)
            row[i] = tok(expected_bits(op, r["hw"]))
            kind, tol = check_of(op, case, comp)
            checks[comp] = kind
            if tol is not None:
                tolerance[comp] = tol
        v: dict[str, Any] = {
            "id": f"nv2a_machine.{group}.{slug(op)}.{slug(case)}", "kind": "hardware",
            "opcodes": sorted(opcodes), "cite": f"{VSH_CPU['repo']} {VSH_CPU['file']}",
            "why": f"{op} [{case}] as measured on an Xbox", "source": VSH_CPU,
            "record": {"group": group, "op": op, "case": case},
            "program": [header(opcodes), *body, "END"]}
        ops = {k: vec(val) for k, val in inputs.items()}
        if op == "ARL":
            v["attributes"] = {"0": [ops["a"]]}
            v["constants"] = {str(k): [tok(MARKER + (k << 16))] * 4 for k in range(MARKERS)}
        elif bank == "c":
            v["constants"] = {str(i): ops[k] for i, k in enumerate("abc") if k in ops}
        elif bank == "v1":
            v["attributes"] = {"1": [ops["a"]]}
        elif bank == "v0":
            v["attributes"] = {"0": [ops["P"]]}
        elif bank == "c0":
            v["constants"] = {"0": ops["P"]}
        else:  # the attribute paths: A, B, C in v[1], v[2], v[3]
            v["attributes"] = {str(i + 1): [ops[k]] for i, k in enumerate("abc") if k in ops}
        v["expect"] = {"HPOS": {"nv2a": [row]}}
        v["check"] = checks
        if tolerance:
            v["tolerance"] = tolerance
        out.append(v)
    return out


# ----------------------------------------------------------------------------- the probes
# (label, a, b[, c], the expected bits the hardware log checks), from each file at REV.

REV_ADD = "94dd5145d863936d814e0d8c93b90a5ce2d0ccde"
REV = "0ac7b560b1f989d0d6fa49f9bb5c4de53c9d9634"
ADD = [("+0.75 ulp", 0x3F800000, 0x33C00000, 0x3F800000),
       ("-0.75 ulp", 0xBF800000, 0xB3C00000, 0xBF800000),
       ("1 - 2^-28", 0x3F800000, 0xB1800000, 0x3F7FFFFF),
       ("1 - (2^-24 + 2^-29)", 0x3F800000, 0xB3840000, 0x3F7FFFFF)]
MUL = [("+0.75 ulp", 0x3F800800, 0x3F800C00, 0x3F801400),
       ("-0.75 ulp", 0xBF800800, 0x3F800C00, 0xBF801400)]
DST = MUL  # DST.y on the same operands, the same expected bits (test_vsh_rounding_dst.cpp)
MAD = [("a * b - RN(a * b), +0.75 ulp", 0x3F800800, 0x3F800C00, 0xBF801401, 0xB4000000),
       ("a * 1 + b, +0.75 ulp", 0x3F800000, 0x3F800000, 0x33C00000, 0x3F800000),
       ("both inexact, -", 0xBF800800, 0x3F800C00, 0xB3800000, 0xBF801400),
       ("1 * 1 - 2^-28", 0x3F800000, 0x3F800000, 0xB1800000, 0x3F7FFFFF),
       ("1 * 1 - (2^-24 + 2^-29)", 0x3F800000, 0x3F800000, 0xB3840000, 0x3F7FFFFF)]
# (label, a[4], b[4], DP3, DPH, DP4)
DOT = [("(a, RN(a * b)) . (b, -1), +0.75 ulp", (0x3F800800, 0x3F801401, 0, 0),
        (0x3F800C00, 0xBF800000, 0, 0), 0xB4000000, 0xB4000000, 0xB4000000),
       ("(a, b, c) . (1, 1, -1), +0.75 ulp", (0x3F800000, 0x33C00000, 0x3F800001, 0),
        (0x3F800000, 0x3F800000, 0xBF800000, 0), 0xB3000000, 0xB3000000, 0xB3000000),
       ("(a, b) . (1, 1), +0.75 ulp", (0x3F800000, 0x33C00000, 0, 0),
        (0x3F800000, 0x3F800000, 0, 0), 0x3F800000, 0x3F800000, 0x3F800000),
       ("(a, b) . (1, 1), -0.75 ulp", (0xBF800000, 0xB3C00000, 0, 0),
        (0x3F800000, 0x3F800000, 0, 0), 0xBF800000, 0xBF800000, 0xBF800000),
       ("(a, b) . (1, 1) + w(-c), +0.75 ulp", (0x3F800000, 0x33C00000, 0, 0),
        (0x3F800000, 0x3F800000, 0, 0xBF800001), 0x3F800000, 0xB3000000, 0x3F800000),
       ("(a, RN(a * b), 0, NaN) . (b, -1, 0, NaN), Rugby", (0xBF80309E, 0x42203CC6, 0, 0x7FC00000),
        (0xC2200000, 0xBF800000, 0, 0x7FC00000), 0xB6800000, 0x7FFFFFFF, 0x7FFFFFFF),
       ("1 + small - 1, gap 2^28", (0x3F800000, 0x31800000, 0xBF800000, 0),
        (0x3F800000, 0x3F800000, 0x3F800000, 0), 0x31800000, 0x31800000, 0x31800000),
       ("big - big + small, gap 2^64", (0x4F800000, 0xCF800000, 0x2F800000, 0),
        (0x3F800000, 0x3F800000, 0x3F800000, 0), 0, 0, 0),
       ("(1, -(2^-24 + 2^-29)) . (1, 1)", (0x3F800000, 0xB3840000, 0, 0),
        (0x3F800000, 0x3F800000, 0, 0), 0x3F7FFFFF, 0x3F7FFFFF, 0x3F7FFFFF)]


def probe(op: str, label: str, file: str, rev: str, program: list[str],
          constants: dict[str, list[str]], row: list[str | None], opcodes: list[str]
          ) -> dict[str, Any]:
    checks = {COMPONENTS[i]: "bits" for i, t in enumerate(row) if t is not None}
    return {"id": f"nv2a_rounding.{op.lower()}.{slug(label)}", "kind": "hardware",
            "opcodes": opcodes, "cite": f"{TESTS_REPO} {file}",
            "why": f"{op} [{label}] as measured on an Xbox (the rounding probes)",
            "source": {"repo": TESTS_REPO, "file": file, "revision": rev,
                       "adder": f"src/vsh_tests/vsh_rounding_common.h at {REV_ADD}"},
            "record": {"group": "rounding", "op": op, "case": label},
            "program": program, "constants": constants,
            "expect": {"HPOS": {"nv2a": [row]}}, "check": checks}


def lane(x: int) -> list[str]:
    return [tok(x), tok(0), tok(0), tok(0)]


def rounding_vectors() -> list[dict[str, Any]]:
    out = []
    base = "src/vsh_tests/test_vsh_rounding_{}.cpp"
    for label, a, b, want in ADD:
        out.append(probe("ADD", label, base.format("add"), REV_ADD,
                         ["!!VP1.0", "MOV R0, c[0];", "ADD o[HPOS], R0, c[1];", "END"],
                         {"0": lane(a), "1": lane(b)}, [tok(want), None, None, None],
                         ["ADD", "MOV"]))
    for label, a, b, want in MUL:
        out.append(probe("MUL", label, base.format("mul"), REV,
                         ["!!VP1.0", "MOV R0, c[0];", "MUL o[HPOS], R0, c[1];", "END"],
                         {"0": lane(a), "1": lane(b)}, [tok(want), None, None, None],
                         ["MOV", "MUL"]))
    for label, a, b, want in DST:
        ya, yb = [tok(0), tok(a), tok(0), tok(0)], [tok(0), tok(b), tok(0), tok(0)]
        out.append(probe("DST", label, base.format("dst"), REV,
                         ["!!VP1.0", "MOV R0, c[0];", "DST o[HPOS], R0, c[1];", "END"],
                         {"0": ya, "1": yb}, [None, tok(want), None, None], ["DST", "MOV"]))
    for label, a, b, c, want in MAD:
        out.append(probe("MAD", label, base.format("mad"), REV,
                         ["!!VP1.0", "MOV R0, c[0];", "MOV R1, c[1];",
                          "MAD o[HPOS], R0, R1, c[2];", "END"],
                         {"0": lane(a), "1": lane(b), "2": lane(c)},
                         [tok(want), None, None, None], ["MAD", "MOV"]))
    for label, a, b, dp3, dph, dp4 in DOT:
        out.append(probe("DOT", label, base.format("dot"), REV,
                         ["!!VP1.1", "MOV R0, c[0];", "DP3 o[HPOS].x, R0, c[1];",
                          "DPH o[HPOS].y, R0, c[1];", "DP4 o[HPOS].z, R0, c[1];", "END"],
                         {"0": [tok(x) for x in a], "1": [tok(x) for x in b]},
                         [tok(dp3), tok(dph), tok(dp4), None], ["DP3", "DP4", "DPH", "MOV"]))
    return out


def dumps(vectors: list[dict[str, Any]], topic: str, about: str) -> str:
    # One vector a line: the file stays small and a regenerated one diffs by vector.
    head = json.dumps({"topic": topic, "about": about, "format": FORMAT}, ensure_ascii=False)
    lines = ",\n".join(json.dumps(v, ensure_ascii=False) for v in vectors)
    return head[:-1] + ', "vectors": [\n' + lines + "\n]}\n"


def main(argv: list[str]) -> None:
    # By default the copy in ../shared/reference beside the checkout (or beside a folder
    # above it, for a worktree).
    path = Path(argv[1]) if len(argv) > 1 else next(
        (p / RECORDS for p in HERE.parents if (p / RECORDS).is_file()), RECORDS)
    doc = json.loads(path.read_text(encoding="utf-8"))
    (HERE / "nv2a_machine.json").write_text(dumps(
        machine_vectors(doc), "nv2a_machine",
        "Results measured on real Xbox (NV2A) hardware, bit for bit: the 1,309 records of "
        "nv2a_vsh_cpu's exceptional-value expectations (signed zeros, infinities, NaNs, "
        "denormals, range edges, the ILU, ARL, the fog chain)"), encoding="utf-8")
    (HERE / "nv2a_rounding.json").write_text(dumps(
        rounding_vectors(), "nv2a_rounding",
        "The NV2A adder and multiplier rounding probes, measured on real Xbox hardware"),
        encoding="utf-8")


if __name__ == "__main__":
    main(sys.argv)
