"""vpasm against the NV2A itself: the hardware records, run as programs, judged bit by bit.

The vectors are ``spec/conformance/nv2a_machine.json`` (the 1,309 records of nv2a_vsh_cpu's
exceptional-value expectations, measured on an Xbox) and ``spec/conformance/nv2a_rounding.json``
(the rounding probes of nxdk_low_level_nv2a_tests), written by
``spec/conformance/make_nv2a_vectors.py``. Each vector is a small VP1.x program with its inputs
and the machine's bits for the components it pins; each pinned component is a record, judged
``bits`` (bit for bit), or for the machine's approximations (EXP's and LIT's power, nv2a_vsh_cpu's
unverified LOG, RSQ and LIT-overflow records) within a relative tolerance where both results
are finite normal numbers of one sign.

Two ways to evaluate a vector: `run_vector` runs the program through `vpasm.run` under a
numerics policy (what a user gets), `model_vector` interprets it directly on the scalar
functions of `vpasm.sim.policies.nv2a` (the NV2A model), without a policy. `report` gathers the
outcome of every record for one evaluation; `compare` and `shares_table` put several side by
side.
"""

from __future__ import annotations

import json
from collections import Counter
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numba
import numpy as np

from ..asm import parse
from ..asm.errors import InputError
from ..asm.ir import Instruction, Program, RegFile, SrcReg
from ..asm.isa import HPOS, OUTPUT_NAMES
from ..sim.api import run
from ..sim.numerics import NAMES
from ..sim.policies import nv2a as na

VECTOR_FILES = ("nv2a_machine.json", "nv2a_rounding.json")
COMPONENTS = "xyzw"
OUTCOMES = ("bit-exact", "tolerance", "miss")
#: The name a report gives the direct evaluation on the model.
MODEL = "nv2a model"


def default_folder() -> Path:
    """spec/conformance of the checkout vpasm runs from (the vectors are not packaged)."""
    return Path(__file__).resolve().parents[2] / "spec" / "conformance"


@dataclass(frozen=True)
class Vector:
    """One hardware vector: a program, its inputs as float32 bits, the machine's bits for the
    components it pins, and how each pinned component is judged."""

    id: str
    group: str
    op: str
    case: str
    program: str
    attributes: Mapping[int, np.ndarray]  # register -> (1, 4) float32
    constants: Mapping[int, np.ndarray]  # index -> (4,) float32
    expect: tuple[int | None, ...]  # o[HPOS] bits per component, None = not pinned
    check: Mapping[str, str]
    tolerance: Mapping[str, float]
    source: Mapping[str, str]

    @property
    def op_class(self) -> str:
        """The class a record is reported under: its instruction, MOV, the attribute/constant
        paths, the fog chain, or a rounding probe's instruction."""
        if self.group == "mov":
            return "MOV"
        if self.group == "paths":
            return "paths " + _path_kind(self.op.split(" ", 1)[1])
        if self.group == "fog_chain":
            return "fog chain"
        if self.group == "rounding":
            return "rounding " + self.op
        return self.op


def _path_kind(expr: str) -> str:
    """The instruction of a path record's expression ("DP4(A, B)", "B * A + C", ...)."""
    if "(" in expr:
        return expr.split("(")[0]
    return "MAD" if "+ C" in expr else ("MUL" if "*" in expr else "ADD")


def _bits_array(tokens: Sequence[str]) -> np.ndarray:
    return np.array([int(t, 16) for t in tokens], dtype=np.uint32).view(np.float32)


def _vector(raw: Mapping[str, Any], where: str) -> Vector:
    try:
        rec = raw["record"]
        attrs = {int(k): np.stack([_bits_array(r) for r in rows])
                 for k, rows in raw.get("attributes", {}).items()}
        consts = {int(k): _bits_array(v) for k, v in raw.get("constants", {}).items()}
        row = raw["expect"]["HPOS"]["nv2a"][0]
        return Vector(id=raw["id"], group=rec["group"], op=rec["op"], case=rec["case"],
                      program="\n".join(raw["program"]) + "\n", attributes=attrs,
                      constants=consts,
                      expect=tuple(None if t is None else int(t, 16) for t in row),
                      check=dict(raw["check"]), tolerance=dict(raw.get("tolerance", {})),
                      source=dict(raw["source"]))
    except (KeyError, TypeError, ValueError, IndexError) as exc:
        raise InputError(f"{where}: not a hardware vector ({exc!r})") from None


def load(folder: Path | str | None = None, files: Iterable[str] = VECTOR_FILES
         ) -> list[Vector]:
    """The hardware vectors of ``files`` in ``folder`` (default: this checkout's
    spec/conformance)."""
    base = Path(folder) if folder is not None else default_folder()
    out = []
    for name in files:
        path = base / name
        try:
            doc = json.loads(path.read_text(encoding="utf-8"))
        except OSError as exc:
            raise InputError(f"{path}: cannot read the hardware vectors ({exc.strerror}); "
                             "they are in a vpasm checkout's spec/conformance/") from None
        except json.JSONDecodeError as exc:
            raise InputError(f"{path}:{exc.lineno}: not JSON ({exc.msg})") from None
        vectors = doc.get("vectors") if isinstance(doc, dict) else None
        if not isinstance(vectors, list):
            raise InputError(f"{path}: no list of vectors (a 'vectors' key)")
        out.extend(_vector(v, f"{path} vector {i}") for i, v in enumerate(vectors))
    return out


# ----------------------------------------------------------------------------- judging

def _finite_normal(bits: int) -> bool:
    e = bits & 0x7F800000
    return e != 0 and e != 0x7F800000


def _value(bits: int) -> float:
    return float(np.uint32(bits).view(np.float32))


def judge(got: int, want: int, check: str, tolerance: float | None) -> str:
    """``bit-exact`` when the bits agree; ``tolerance`` when the component is an approximation and
    both are finite normal numbers of one sign within the relative tolerance (nv2a_vsh_cpu's
    rule); otherwise ``miss``."""
    if got == want:
        return "bit-exact"
    if check != "bits" and tolerance is not None and _finite_normal(got) \
            and _finite_normal(want) and not (got ^ want) & 0x80000000:
        g, w = _value(got), _value(want)
        if abs((g - w) / w) <= tolerance:
            return "tolerance"
    return "miss"


# ----------------------------------------------------------------------------- evaluation

def _f32_bits(values: Any) -> list[int]:
    """float32 bits of an output row (a float64 row, the ``exact`` policy's, is rounded to
    float32 first: the machine's results are float32)."""
    row = np.asarray(values)
    with np.errstate(over="ignore"):  # a float64 past FLT_MAX is the float32 +-Inf
        return [int(b) for b in row.astype(np.float32).view(np.uint32)]


def run_vector(vector: Vector, numerics: str, **options: Any) -> list[int]:
    """o[HPOS]'s bits after running the vector's program through `vpasm.run`."""
    with np.errstate(all="ignore"):
        out = run(vector.program, attributes=dict(vector.attributes),
                  constants=dict(vector.constants), outputs=["HPOS"], numerics=numerics,
                  **options)
    return _f32_bits(out["HPOS"][0])


# Calls of the model's functions through float32 arrays: numba hands a float32 result back to
# Python as a float64, which would quiet a signalling NaN (MOV keeps 0x7FA5A5A5).
@numba.njit(nogil=True)
def _a1(fn: Any, x: np.ndarray, out: np.ndarray) -> None:
    out[0] = fn(x[0])


@numba.njit(nogil=True)
def _a2(fn: Any, x: np.ndarray, out: np.ndarray) -> None:
    out[0] = fn(x[0], x[1])


@numba.njit(nogil=True)
def _a3(fn: Any, x: np.ndarray, out: np.ndarray) -> None:
    out[0] = fn(x[0], x[1], x[2])


@numba.njit(nogil=True)
def _a6(fn: Any, x: np.ndarray, out: np.ndarray) -> None:
    out[0] = fn(x[0], x[1], x[2], x[3], x[4], x[5])


@numba.njit(nogil=True)
def _a7(fn: Any, x: np.ndarray, out: np.ndarray) -> None:
    out[0] = fn(x[0], x[1], x[2], x[3], x[4], x[5], x[6])


@numba.njit(nogil=True)
def _a8(fn: Any, x: np.ndarray, out: np.ndarray) -> None:
    out[0] = fn(x[0], x[1], x[2], x[3], x[4], x[5], x[6], x[7])


@numba.njit(nogil=True)
def _t1(fn: Any, x: np.ndarray, out: np.ndarray) -> None:
    out[0], out[1], out[2], out[3] = fn(x[0])


@numba.njit(nogil=True)
def _t3(fn: Any, x: np.ndarray, out: np.ndarray) -> None:
    out[0], out[1], out[2], out[3] = fn(x[0], x[1], x[2])


_APPLY = {1: _a1, 2: _a2, 3: _a3, 6: _a6, 7: _a7, 8: _a8}
_APPLY4 = {1: _t1, 3: _t3}


def call(fn: Any, *args: Any) -> np.float32:
    """``fn(*args)`` of a `vpasm.sim.policies.nv2a` function returning one float32, its bits
    intact (a float32 NaN's payload included)."""
    out = np.zeros(1, dtype=np.float32)
    _APPLY[len(args)](fn, np.array(args, dtype=np.float32), out)
    return out[0]


def call4(fn: Any, *args: Any) -> list[np.float32]:
    """The four results of `nv2a.exp`, `log` or `lit`, bits intact."""
    out = np.zeros(4, dtype=np.float32)
    _APPLY4[len(args)](fn, np.array(args, dtype=np.float32), out)
    return list(out)


class _Model:
    """The vector's program interpreted on `vpasm.sim.policies.nv2a`, one vertex."""

    def __init__(self, vector: Vector) -> None:
        f32 = np.float32
        self.v = [[f32(0.0), f32(0.0), f32(0.0), f32(1.0)] for _ in range(16)]
        for k, rows in vector.attributes.items():
            self.v[k] = [call(na.condition, x) for x in rows[0]]
        self.c = [[f32(0.0)] * 4 for _ in range(96)]
        for k, row in vector.constants.items():
            self.c[k] = [call(na.condition, x) for x in row]
        self.r = [[f32(0.0)] * 4 for _ in range(12)]
        self.o = [[f32(0.0), f32(0.0), f32(0.0), f32(1.0)] for _ in OUTPUT_NAMES]
        self.a0 = 0

    def read(self, s: SrcReg) -> list[np.float32]:
        if s.file is RegFile.ATTRIB:
            reg = self.v[s.index]
        elif s.file is RegFile.TEMP:
            reg = self.r[s.index]
        elif s.relative:
            k = self.a0 + s.index
            reg = self.c[k] if 0 <= k < 96 else [np.float32(0.0)] * 4  # out of range reads 0
        else:
            reg = self.c[s.index]
        vals = [reg[i] for i in s.swizzle]
        return [call(na.neg, x) for x in vals] if s.negate else vals

    def step(self, ins: Instruction) -> None:
        op = ins.opcode
        src = [self.read(s) for s in ins.srcs]
        res = _OPS[op](*src) if op in _OPS else None
        if op == "ARL":
            self.a0 = int(na.arl(src[0][0]))  # (an int32 comes back whole)
            return
        d = ins.dst
        reg = {RegFile.TEMP: self.r, RegFile.OUTPUT: self.o, RegFile.PARAM: self.c}[d.file]
        for comp in d.mask:
            i = COMPONENTS.index(comp)
            reg[d.index][i] = res[i]


def _scalar(fn: Any) -> Callable[[list[Any]], list[Any]]:
    return lambda a: [call(fn, a[0])] * 4


def _each(fn: Any) -> Callable[..., list[Any]]:
    return lambda *s: [call(fn, *(x[i] for x in s)) for i in range(4)]


_OPS: dict[str, Callable[..., list[Any]]] = {
    "MOV": _each(na.mov), "ADD": _each(na.add), "MUL": _each(na.mul), "MAD": _each(na.mad),
    "MIN": _each(na.min), "MAX": _each(na.max), "SLT": _each(na.slt), "SGE": _each(na.sge),
    "ABS": _each(na.abs), "SUB": _each(na.sub),
    "DP3": lambda a, b: [call(na.dp3, *a[:3], *b[:3])] * 4,
    "DPH": lambda a, b: [call(na.dph, *a[:3], *b[:4])] * 4,
    "DP4": lambda a, b: [call(na.dp4, *a, *b)] * 4,
    "DST": lambda a, b: [np.float32(1.0), call(na.dst_y, a[1], b[1]), call(na.mov, a[2]),
                         call(na.mov, b[3])],
    "RCP": _scalar(na.rcp), "RCC": _scalar(na.rcc), "RSQ": _scalar(na.rsq),
    "EXP": lambda a: call4(na.exp, a[0]), "LOG": lambda a: call4(na.log, a[0]),
    "LIT": lambda a: call4(na.lit, a[0], a[1], a[3]),
}


def model_vector(vector: Vector) -> list[int]:
    """o[HPOS]'s bits with the vector's program interpreted directly on the NV2A model
    (`vpasm.sim.policies.nv2a`), no numerics policy involved."""
    prog: Program = parse(vector.program)
    m = _Model(vector)
    with np.errstate(all="ignore"):
        for ins in prog.instructions:
            m.step(ins)
    return [int(np.float32(x).view(np.uint32)) for x in m.o[HPOS]]


# ----------------------------------------------------------------------------- reports

@dataclass(frozen=True)
class Result:
    """One record (a pinned component of a vector) and how an evaluation did on it."""

    vector: str
    op_class: str
    component: str
    check: str
    want: int
    got: int
    outcome: str
    label: str  # "OP [case].c"

    def describe(self) -> str:
        return (f"{self.label}: got 0x{self.got:08X}, machine 0x{self.want:08X} "
                f"({self.check}, {self.outcome})")


@dataclass
class HardwareReport:
    """Every record's outcome under one evaluation (a policy through vpasm.run, or the
    model)."""

    name: str
    results: list[Result] = field(default_factory=list)

    def counts(self, op_class: str | None = None) -> Counter[str]:
        return Counter(r.outcome for r in self.results
                       if op_class is None or r.op_class == op_class)

    def share(self, outcome: str = "bit-exact", op_class: str | None = None,
              within_tolerance: bool = False) -> float:
        """The share of records with ``outcome`` (``within_tolerance``: exact or within
        tolerance)."""
        c = self.counts(op_class)
        total = sum(c.values())
        hits = c["bit-exact"] + c["tolerance"] if within_tolerance else c[outcome]
        return hits / total if total else 0.0

    @property
    def classes(self) -> list[str]:
        return sorted({r.op_class for r in self.results})

    def misses(self) -> list[Result]:
        return [r for r in self.results if r.outcome == "miss"]

    def approximations(self) -> list[Result]:
        return [r for r in self.results if r.outcome == "tolerance"]


def evaluate(vectors: Sequence[Vector], name: str,
             outputs: Callable[[Vector], list[int]]) -> HardwareReport:
    rep = HardwareReport(name)
    for v in vectors:
        got = outputs(v)
        for i, want in enumerate(v.expect):
            if want is None:
                continue
            comp = COMPONENTS[i]
            check = v.check.get(comp, "bits")
            outcome = judge(got[i], want, check, v.tolerance.get(comp))
            rep.results.append(Result(v.id, v.op_class, comp, check, want, got[i], outcome,
                                      f"{v.op} [{v.case}].{comp}"))
    return rep


def report(numerics: str | None = None, vectors: Sequence[Vector] | None = None,
           **options: Any) -> HardwareReport:
    """Every hardware record under ``numerics`` through `vpasm.run` (``options`` go to it:
    backend, jit, ...), or, with ``numerics=None``, on the NV2A model directly."""
    vs = load() if vectors is None else vectors
    if numerics is None:
        return evaluate(vs, MODEL, model_vector)
    return evaluate(vs, numerics, lambda v: run_vector(v, numerics, **options))


def compare(names: Iterable[str | None], vectors: Sequence[Vector] | None = None,
            **options: Any) -> list[HardwareReport]:
    """A report per policy name (None: the model)."""
    vs = load() if vectors is None else vectors
    return [report(n, vs, **options) for n in names]


def shares_table(reports: Sequence[HardwareReport], by_class: bool = False) -> str:
    """A plain-text table: per evaluation, the share of records bit-exact and within
    tolerance (``by_class``: one row per op class, bit-exact shares)."""
    if not by_class:
        lines = [f"{'evaluation':<14} {'records':>7} {'bit-exact':>9} {'within tol':>10} "
                 f"{'misses':>6}"]
        for r in reports:
            c = r.counts()
            lines.append(f"{r.name:<14} {sum(c.values()):>7} {r.share():>9.1%} "
                         f"{r.share(within_tolerance=True):>10.1%} {c['miss']:>6}")
        return "\n".join(lines)
    classes = sorted({c for r in reports for c in r.classes})
    head = f"{'class':<18} {'n':>4} " + " ".join(f"{r.name[:11]:>11}" for r in reports)
    lines = [head]
    for cls in classes:
        n = sum(reports[0].counts(cls).values()) if reports else 0
        lines.append(f"{cls:<18} {n:>4} "
                     + " ".join(f"{r.share(op_class=cls):>11.1%}" for r in reports))
    return "\n".join(lines)


def summary(names: Iterable[str] | None = None, vectors: Sequence[Vector] | None = None,
            **options: Any) -> str:
    """The shares table of every numerics policy (``names``, default all of them) through
    `vpasm.run`, and of the NV2A model directly, on the records and on the rounding probes
    apart."""
    vs = load() if vectors is None else vectors
    chosen = list(NAMES if names is None else names)
    parts = []
    for title, subset in (("hardware records", [v for v in vs if v.group != "rounding"]),
                          ("rounding probes", [v for v in vs if v.group == "rounding"])):
        if subset:
            reports = [*compare(chosen, subset, **options), report(None, subset)]
            parts.append(f"{title}:\n{shares_table(reports)}")
    return "\n\n".join(parts)
