"""The speed/accuracy trade, measured: every backend x policy x tier on one program and its inputs.

For a program and its inputs (a scene, given inputs, or random ones as the cross-check draws
them) `measure` runs every available combination of executor and numerics policy:

* throughput: the median of ``runs`` timed runs over ``vertices`` vertices (the inputs tiled to
  that many), and the one-off cost: the first run's extra time in this process (plan compile,
  kernel compile or load from numba's disk cache, GL context), with every in-memory cache
  dropped first;
* error against ``exact`` on the inputs themselves, per output: the largest absolute difference,
  the largest and the 99.9th-percentile float32 ulp distance to the exact result rounded to
  float32, the vertices whose result is not that rounding, and the worst vertex with its inputs;
* the spec's envelope: `tolerance.output_bounds` gives, per vertex, the error any conforming
  implementation may show (§2.14.1.11); the row reports the largest fraction of it used, and
  whether it leaves it;
* what the requested outputs need of the program (liveness), and the speedup that buys;
* the same combinations on extreme inputs: non-finite outputs, the first instruction that made
  one (`check_finite`), and where the combinations disagree on finiteness. An exception is a
  defect of vpasm, reported as such, not as a row.
"""

from __future__ import annotations

import dataclasses
import math
import os
import platform
import statistics
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..asm.analysis import live_masks, usage
from ..asm.errors import InputError
from ..asm.ir import Program, RegFile
from ..asm.isa import OUTPUT_INDEX, OUTPUT_NAMES
from ..sim.backends import simd
from ..sim.runtime import output_index, prepare, run
from ..sim.tracing import check_finite
from .crosscheck import compare, random_inputs, ulp_distance
from .tolerance import output_bounds

POLICIES = ("spec", "fast", "exact")
F32_SPECIALS = (0.0, -0.0, 2.0**-130, -(2.0**-130), 2.0**-149, 3.4028235e38, -3.4028235e38,
                math.inf, -math.inf, math.nan, 1.0, -1.0)


@dataclass(frozen=True)
class Combination:
    """One way to run a program: backend, tier, policy, threads."""

    backend: str  # reference, simd, gl
    tier: str  # reference, numpy (simd's NumPy plan), compiled (simd's fused kernel), gl
    numerics: str
    threads: int = 1

    @property
    def label(self) -> str:
        return f"{self.tier} {self.numerics}" + (f" x{self.threads}" if self.threads > 1 else "")

    def options(self) -> dict[str, object]:
        if self.backend != "simd":
            return {}
        return {"jit": "always" if self.tier == "compiled" else "never",
                "threads": self.threads}


@dataclass
class OutputError:
    """One output's error against ``exact``."""

    name: str
    max_abs: float
    max_ulp: int
    p999_ulp: float
    differing: int  # vertices whose float32 result is not the exact one rounded to float32
    nonfinite_mismatch: int  # components where one side is finite or NaN/Inf and the other not
    envelope: float  # the largest fraction of the spec's allowed error used (inf: outside)
    worst_vertex: int | None
    worst_inputs: dict[str, list[float]] = field(default_factory=dict)


@dataclass
class Row:
    combination: Combination
    throughput: float  # vertices per second, median of the timed runs
    one_off: float  # seconds: the first run's time minus a steady run's
    errors: list[OutputError]

    @property
    def max_ulp(self) -> int:
        return max((e.max_ulp for e in self.errors), default=0)

    @property
    def envelope(self) -> float:
        return max((e.envelope for e in self.errors), default=0.0)

    @property
    def inside(self) -> bool:
        """Whether every output stays inside the spec's envelope (a non-finite result where the
        exact one is finite, or the reverse, leaves it unless the bound is unbounded there)."""
        return self.envelope <= 1.0


@dataclass
class ExtremeRow:
    combination: Combination
    nonfinite: dict[str, int]  # output -> vertices with a non-finite component
    first: str | None  # where the first non-finite value appeared (check_finite)


@dataclass
class Requirement:
    """What the requested outputs need of the program."""

    instructions: int
    instructions_total: int
    components: int
    components_total: int
    steps: int  # plan steps (the compiled program) for the requested outputs
    steps_all: int  # ... and for every output the program writes
    speedup: float  # throughput with the requested outputs over throughput with all
    all_outputs: tuple[str, ...]


@dataclass
class Report:
    program: str
    outputs: tuple[str, ...]
    vertices: int  # vertices of the timed runs
    sample: int  # vertices the errors are measured on
    machine: dict[str, Any]
    rows: list[Row]
    requirement: Requirement
    extremes: list[ExtremeRow]
    extreme_vertices: int
    disagreements: dict[str, int]  # output -> vertices where combinations disagree on finiteness
    unavailable: dict[str, str]  # backend -> why it did not run
    defects: list[str]  # exceptions: each one a bug in vpasm

    def as_dict(self) -> dict[str, Any]:
        def plain(x: Any) -> Any:
            if dataclasses.is_dataclass(x) and not isinstance(x, type):
                d = {k: plain(v) for k, v in dataclasses.asdict(x).items()}
                if isinstance(x, Combination):
                    d["label"] = x.label
                return d
            if isinstance(x, dict):
                return {k: plain(v) for k, v in x.items()}
            if isinstance(x, list | tuple):
                return [plain(v) for v in x]
            return x

        d = plain({k: getattr(self, k) for k in (
            "program", "outputs", "vertices", "sample", "machine", "requirement",
            "extreme_vertices", "disagreements", "unavailable", "defects")})
        d["rows"] = [{**plain(r), "label": r.combination.label, "max_ulp": r.max_ulp,
                      "envelope": r.envelope, "inside": r.inside} for r in self.rows]
        d["extremes"] = [{**plain(e), "label": e.combination.label} for e in self.extremes]
        return d


@dataclass(frozen=True)
class Workload:
    """A program and the inputs to run it on: one or more batches (a scene's objects), each
    ``(attributes, constants, n)``, and the outputs wanted."""

    program: Program
    name: str
    batches: tuple[tuple[Mapping[int | str, Any], np.ndarray, int], ...]
    outputs: tuple[str, ...]

    @property
    def sample(self) -> int:
        return sum(n for _, _, n in self.batches)


def scene_workload(scene: Any, outputs: Sequence[str] | None = None) -> Workload:
    """A scene's program over each of its objects (its own constants per object)."""
    if scene.program.position_invariant:
        raise InputError(f"{scene.source}: the program is position-invariant (its o[HPOS] is "
                         "the fixed-function transform's); measure it as a program instead")
    batches = tuple((scene.vertex_attributes(o), scene.constants(o), o.mesh.vertex_count)
                    for o in scene.objects)
    return Workload(scene.program, scene.name, batches,
                    _names(outputs) if outputs else tuple(scene.outputs))


def _names(outputs: Sequence[str]) -> tuple[str, ...]:
    """Output names as the user may write them (``COL0``, ``o[COL0]``, ``col0``), canonical."""
    return tuple(OUTPUT_NAMES[output_index(o)] for o in outputs)


def program_workload(program: Program, name: str, attributes: Mapping[int | str, Any] | None,
                     constants: Any, outputs: Sequence[str] | None, n: int,
                     seed: int = 0) -> Workload:
    """A program over given inputs, or over random ones (the cross-check's draw) where no
    attribute is given."""
    if attributes:
        inputs = prepare(program, attributes, constants, outputs, "exact", None)
        n = inputs.n
        batch = (dict(attributes), inputs.constants, n)
    else:
        attrs, consts = random_inputs(program, n, seed, extremes=False)
        if constants is not None:
            consts = prepare(program, {k: v[:1] for k, v in attrs.items()}, constants, outputs,
                             "exact", 1).constants
        batch = (attrs, consts, n)
    wanted = _names(outputs) if outputs else tuple(usage(program).outputs)
    return Workload(program, name, (batch,), wanted)


def combinations(threads: int, gl: bool) -> list[Combination]:
    """Every combination to measure: the reference, simd's NumPy plan and compiled tier (on 1
    and ``threads`` threads) under each policy, and GL under the policies it follows."""
    out = [Combination("reference", "reference", p) for p in POLICIES]
    for tier in ("numpy", "compiled"):
        for p in POLICIES:
            out += [Combination("simd", tier, p, t) for t in sorted({1, threads})]
    if gl:
        out += [Combination("gl", "gl", p) for p in ("spec", "fast")]
    return out


def machine() -> dict[str, Any]:
    """What the numbers were measured on."""
    import numba

    cpu = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {"cpu": cpu, "cores": os.cpu_count(), "usable_cores": simd.default_threads(),
            "python": platform.python_version(), "numpy": np.__version__,
            "numba": numba.__version__, "platform": platform.platform()}


def _tile(batch: tuple[Mapping[int | str, Any], np.ndarray, int], n: int
          ) -> dict[int | str, Any]:
    """The batch's per-vertex attributes repeated to ``n`` vertices (current values kept)."""
    attrs, _, m = batch
    out: dict[int | str, Any] = {}
    for k, v in attrs.items():
        a = np.asarray(v)
        if a.ndim == 2 and a.shape[0] == m and m > 1:
            reps = -(-n // m)
            out[k] = np.ascontiguousarray(np.tile(a, (reps, 1))[:n])
        else:
            out[k] = a
    return out


def _run(w: Workload, c: Combination, attrs: Mapping[int | str, Any], consts: np.ndarray,
         n: int, outputs: Sequence[str] | None = None) -> dict[str, np.ndarray]:
    return run(w.program, attrs, consts, list(outputs or w.outputs), c.numerics, c.backend, n,
               **c.options())


def _timed(fn: Callable[[], Any], runs: int) -> tuple[float, float]:
    """(first call's seconds, median seconds of ``runs`` more)."""
    t0 = time.perf_counter()
    fn()
    first = time.perf_counter() - t0
    times = []
    for _ in range(runs):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return first, statistics.median(times)


def _errors(w: Workload, results: list[dict[str, np.ndarray]],
            exact: list[dict[str, np.ndarray]], allowed: list[dict[str, np.ndarray]]
            ) -> list[OutputError]:
    out = []
    for name in w.outputs:
        got = np.concatenate([r[name] for r in results])
        ref = np.concatenate([r[name] for r in exact])
        tol = np.concatenate([a[name] for a in allowed])
        ref32 = ref.astype(np.float32)
        diff, _, _ = compare(got, ref, np.full(got.shape, np.inf))
        ulp = ulp_distance(got, ref32)
        finite_got, finite_ref = np.isfinite(got), np.isfinite(ref32)
        nan_got, nan_ref = np.isnan(got), np.isnan(ref32)
        mismatch = (finite_got != finite_ref) | (nan_got != nan_ref) | (
            ~finite_got & ~nan_got & ~finite_ref & ~nan_ref & (got != ref32))
        differs = (ulp > 0) | mismatch
        with np.errstate(all="ignore"):
            side = tol / 2.0  # the bound is on each side's distance from the exact value
            frac = np.where(diff == 0, 0.0, np.where(side == 0, np.inf, diff / side))
            frac = np.where(np.isinf(side), 0.0, frac)  # unbounded: a decision may go either way
        worst = int(np.argmax(ulp.max(axis=1))) if ulp.size and ulp.max() > 0 else None
        finite_diff = diff[np.isfinite(diff)]
        out.append(OutputError(
            name, float(finite_diff.max()) if finite_diff.size else 0.0,
            int(ulp.max()) if ulp.size else 0,
            float(np.percentile(ulp, 99.9)) if ulp.size else 0.0,
            int(differs.any(axis=1).sum()), int(mismatch.sum()),
            float(frac.max()) if frac.size else 0.0, worst,
            _inputs_at(w, worst) if worst is not None else {}))
    return out


def _inputs_at(w: Workload, vertex: int) -> dict[str, list[float]]:
    """The attribute values of sample vertex ``vertex`` (across the batches)."""
    for attrs, _, n in w.batches:
        if vertex < n:
            out = {}
            for k, v in attrs.items():
                a = np.asarray(v, dtype=np.float64)
                row = a.reshape(-1, a.shape[-1])[vertex if a.ndim == 2 and len(a) == n else 0]
                out[str(k)] = [float(x) for x in row]
            return out
        vertex -= n
    return {}


def extreme_batch(w: Workload) -> tuple[dict[int, np.ndarray], np.ndarray, int]:
    """Extreme inputs for ``w``'s program: every attribute it reads takes, one component at a
    time, each special float32 (±0, denormals, ±FLT_MAX, ±Inf, NaN, ±1) with the others at a
    typical value; normals of length 0, 1e-30 and 1e30; and for each c[] the program reads
    absolutely, the same specials (LIT powers at ±128 and just inside, RCP/RSQ of 0 and Inf,
    EXP/LOG at their edges come from these and the next constant rows)."""
    program = w.program
    used = sorted({s.index for i in program.instructions for s in i.srcs
                   if s.file is RegFile.ATTRIB})
    attrs0, consts0, _ = w.batches[0]
    # A typical value per attribute: the first vertex of the real inputs where there is one.
    known = prepare(program, attrs0, consts0, None, "exact", None).attributes
    typical = {k: np.array([[0.5, -0.25, 0.75, 1.0]]) for k in used}
    for k, a in known.items():
        row = np.asarray(a[:1], dtype=np.float64)
        typical[k] = np.concatenate([row, [[0.0, 0.0, 0.0, 1.0][row.shape[1]:]]], axis=1)
    rows: list[dict[int, np.ndarray]] = []
    for k in used:
        for comp in range(4):
            for s in F32_SPECIALS:
                v = {j: typical[j].copy() for j in used}
                v[k][0, comp] = s
                rows.append(v)
        if k == 2:  # NRML: normals of length 0 and far from 1
            for scale in (0.0, 1e-30, 1e30):
                v = {j: typical[j].copy() for j in used}
                v[k][0, :3] = np.array([0.48, 0.6, 0.64]) * scale
                rows.append(v)
    extra = [
        *(128.0 * s for s in (1, -1)), *(127.99 * s for s in (1, -1)),  # LIT powers
        128.0 - 2**-7, 126.0, 127.0, 128.0, -126.0, -127.0, -150.0, 150.0]  # EXP/LOG edges
    for value in extra:
        for k in used:
            v = {j: typical[j].copy() for j in used}
            v[k][0, :] = value
            rows.append(v)
    n = len(rows)
    attrs = {k: np.concatenate([r[k] for r in rows]).astype(np.float32) for k in used}
    return attrs, np.asarray(consts0), n


def measure(w: Workload, vertices: int = 1 << 18, runs: int = 5, threads: int | None = None,
            combos: Sequence[Combination] | None = None,
            progress: Callable[[str, int], None] | None = None) -> Report:
    """Run every combination on ``w`` (see the module's docstring). ``progress(what, total)``
    is called before each of the ``total`` pieces of work."""
    if vertices < 1:
        raise InputError(f"--vertices must be at least 1, not {vertices}")
    if w.sample < 1:
        raise InputError(f"{w.name}: no vertices to measure on")
    threads = threads or simd.default_threads()
    unavailable: dict[str, str] = {}
    gl_ok, gl_info = True, None
    try:
        from ..sim.backends.gl import gl_available

        ok, why = gl_available()
        if ok:
            gl_info = why  # the renderer and GL version (Mesa's, for llvmpipe)
        else:
            gl_ok, unavailable["gl"] = False, why
    except Exception as exc:  # a missing moderngl or EGL: the GL rows are left out, said once
        gl_ok, unavailable["gl"] = False, f"{type(exc).__name__}: {exc}"
    combos = list(combos) if combos is not None else combinations(threads, gl_ok)
    defects: list[str] = []
    total = 2 * len(combos) + 1

    def note(what: str) -> None:
        if progress is not None:
            progress(what, total)

    def guarded(what: str, fn: Callable[[], Any]) -> Any:
        try:
            return fn()
        except Exception as exc:  # every exception here is a bug of vpasm's: report it
            defects.append(f"{what}: {type(exc).__name__}: {exc}")
            return None

    # Outputs missing from the program are one clear error before anything is measured.
    written = usage(w.program).outputs  # name -> components, in register order
    missing = [o for o in w.outputs if o not in written]
    if missing:
        raise InputError(f"{w.name}: the program never writes "
                         + ", ".join(f"o[{o}]" for o in missing) + "; it writes "
                         + ", ".join(f"o[{o}]" for o in sorted(written)))
    prepare(w.program, w.batches[0][0], w.batches[0][1], list(w.outputs), "exact",
            w.batches[0][2])
    exact_c = Combination("reference", "reference", "exact")
    exact = [_run(w, exact_c, a, c, n) for a, c, n in w.batches]
    allowed = []
    for a, c, n in w.batches:
        bounds, _ = output_bounds(prepare(w.program, a, c, list(w.outputs), "spec", n))
        allowed.append({OUTPUT_NAMES[o]: b for o, b in bounds.items()})
    timed_attrs = _tile(w.batches[0], vertices)
    consts = w.batches[0][1]
    rows: list[Row] = []
    for c in combos:
        note(c.label)

        def one(c: Combination = c) -> Row:
            simd.forget()
            first, med = _timed(lambda: _run(w, c, timed_attrs, consts, vertices), runs)
            results = [_run(w, c, a, k, n) for a, k, n in w.batches]
            return Row(c, vertices / med if med > 0 else math.inf, max(0.0, first - med),
                       _errors(w, results, exact, allowed))

        row = guarded(c.label, one)
        if row is not None:
            rows.append(row)
    note("what the outputs require")
    requirement = guarded("requirement", lambda: _requirement(w, timed_attrs, consts,
                                                              vertices, runs))
    ex_attrs, ex_consts, ex_n = extreme_batch(w)
    extremes: list[ExtremeRow] = []
    finiteness: dict[str, list[np.ndarray]] = {o: [] for o in w.outputs}
    for c in combos:
        note(f"extreme inputs, {c.label}")

        def extreme(c: Combination = c) -> ExtremeRow:
            report = check_finite(w.program, ex_attrs, ex_consts, list(w.outputs), c.numerics,
                                  c.backend, ex_n, **c.options())
            for o in w.outputs:
                finiteness[o].append(np.isfinite(report.outputs[o]).all(axis=1))
            first = None
            if report.first_step is not None:
                s = report.first_step
                first = f"vertex {report.first_vertex}, line {s.line}: {s.text}"
            return ExtremeRow(c, dict(report.counts), first)

        row_x = guarded(f"extreme inputs, {c.label}", extreme)
        if row_x is not None:
            extremes.append(row_x)
    disagreements = {}
    for o, masks in finiteness.items():
        if masks:
            stack = np.stack(masks)
            disagreements[o] = int((stack.any(axis=0) & ~stack.all(axis=0)).sum())
    return Report(w.name, w.outputs, vertices, w.sample, {**machine(), "gl": gl_info}, rows,
                  requirement, extremes, ex_n, disagreements, unavailable, defects)


def _requirement(w: Workload, attrs: Mapping[int | str, Any], consts: np.ndarray, n: int,
                 runs: int) -> Requirement:
    program = w.program
    wanted = [OUTPUT_INDEX[o] for o in w.outputs]
    live = live_masks(program, wanted)
    total = sum(len(i.dst.mask) for i in program.instructions)
    c = Combination("simd", "compiled", "spec", 1)
    all_names = tuple(usage(program).outputs)

    def steps(outputs: Sequence[str]) -> int:
        inputs = prepare(program, attrs, consts, list(outputs), "spec", n)
        return len(simd.compiled(inputs).ops)

    speedup = 1.0  # the same outputs: nothing to gain, and nothing to measure
    if set(all_names) != set(w.outputs):
        _, t_req = _timed(lambda: _run(w, c, attrs, consts, n), runs)
        _, t_all = _timed(lambda: _run(w, c, attrs, consts, n, all_names), runs)
        speedup = t_all / t_req if t_req > 0 else 1.0
    return Requirement(sum(1 for m in live if m), len(program.instructions),
                       sum(len(m) for m in live), total, steps(w.outputs), steps(all_names),
                       speedup, all_names)


# ---------------------------------------------------------------------------------- output

def _fmt_rate(r: float) -> str:
    return f"{r / 1e6:.1f}M" if r >= 1e5 else f"{r / 1e3:.1f}k"


def _fmt_env(x: float) -> str:
    return "outside" if not math.isfinite(x) else f"{x:.3g}"


def table_rows(report: Report) -> list[list[str]]:
    """The main table, one list of cells per combination."""
    out = []
    for r in report.rows:
        worst = max(r.errors, key=lambda e: e.max_ulp, default=None)
        out.append([r.combination.label, _fmt_rate(r.throughput), f"{r.one_off * 1e3:.0f} ms",
                    str(r.max_ulp), f"{max((e.p999_ulp for e in r.errors), default=0):.3g}",
                    f"{max((e.max_abs for e in r.errors), default=0):.3g}",
                    str(max((e.differing for e in r.errors), default=0)),
                    _fmt_env(r.envelope) + ("" if r.inside else " (!)"),
                    worst.name if worst is not None and worst.max_ulp else "-"])
    return out


HEADERS = ["combination", "vertices/s", "one-off", "max ulp", "p99.9 ulp", "max abs",
           "vertices differing", "envelope used", "worst output"]


def markdown(report: Report) -> str:
    """The report as Markdown: the main table, what the outputs require, extreme inputs."""
    lines = [f"# Trade-off: {report.program}", "",
             f"Outputs {', '.join(report.outputs)}; throughput over {report.vertices} vertices "
             f"(median), errors against `exact` over {report.sample} vertices. Machine: "
             f"{report.machine['cpu']}, {report.machine['usable_cores']} usable cores.", "",
             "| " + " | ".join(HEADERS) + " |", "|" + "---|" * len(HEADERS)]
    lines += ["| " + " | ".join(row) + " |" for row in table_rows(report)]
    lines += ["", "Per output (errors against `exact`):", "",
              "| combination | output | max ulp | p99.9 ulp | max abs | vertices differing | "
              "envelope used | worst vertex: inputs |", "|---|---|---|---|---|---|---|---|"]
    for r in report.rows:
        for e in r.errors:
            where = "-" if e.worst_vertex is None else f"{e.worst_vertex}: " + "; ".join(
                f"v[{k}] = ({', '.join(f'{x:.9g}' for x in v)})"
                for k, v in e.worst_inputs.items())
            lines.append(f"| {r.combination.label} | {e.name} | {e.max_ulp} | "
                         f"{e.p999_ulp:.3g} | {e.max_abs:.3g} | {e.differing} | "
                         f"{_fmt_env(e.envelope)} | {where} |")
    q = report.requirement
    if q is not None:
        lines += ["", f"What the outputs require: {q.instructions} of {q.instructions_total} "
                  f"instructions, {q.components} of {q.components_total} components, "
                  f"{q.steps} plan steps (all outputs {', '.join(q.all_outputs)}: "
                  f"{q.steps_all}); measured speedup over computing every output "
                  f"{q.speedup:.2f}x."]
    lines += ["", f"Extreme inputs ({report.extreme_vertices} vertices):", "",
              "| combination | non-finite vertices | first non-finite |", "|---|---|---|"]
    for e in report.extremes:
        counts = ", ".join(f"{k} {v}" for k, v in e.nonfinite.items())
        lines.append(f"| {e.combination.label} | {counts} | {e.first or '-'} |")
    if report.disagreements:
        lines += ["", "Vertices where the combinations disagree on finiteness: "
                  + ", ".join(f"{k} {v}" for k, v in report.disagreements.items()) + "."]
    for name, why in report.unavailable.items():
        lines += ["", f"Not measured: {name} ({why})."]
    for d in report.defects:
        lines += ["", f"DEFECT: {d}"]
    return "\n".join(lines) + "\n"


def pareto_front(points: Sequence[tuple[float, float]]) -> list[int]:
    """Indices of the points no other point beats on both axes (higher x, lower y), by x."""
    front = []
    for i, (x, y) in enumerate(points):
        if not any((x2 >= x and y2 <= y) and (x2 > x or y2 < y) for x2, y2 in points):
            front.append(i)
    return sorted(front, key=lambda i: points[i][0])


def figure(report: Report) -> Any:
    """The Pareto plot as a matplotlib figure: throughput (log x) against max ulp (log y), one
    labelled point per row, the front drawn. A 0-ulp row is drawn at 0.5 ulp (a log axis has no
    0)."""
    from matplotlib.figure import Figure

    pts = [(r.throughput, max(r.max_ulp, 0.5)) for r in report.rows]
    fig = Figure(figsize=(9, 6), dpi=110)
    ax = fig.add_subplot()
    markers = {"reference": "s", "numpy": "^", "compiled": "o", "gl": "D"}
    colors = {"spec": "tab:blue", "fast": "tab:orange", "exact": "tab:green"}
    # Points of one error level sit on one line: alternate their labels above and below.
    offsets = [(5, 5), (5, -11), (5, 14), (5, -20)]
    seen: dict[float, int] = {}
    for (x, y), r in zip(pts, report.rows, strict=True):
        c = r.combination
        ax.plot(x, y, markers.get(c.tier, "o"), color=colors.get(c.numerics, "grey"),
                markeredgecolor="red" if not r.inside else "black", markersize=7)
        k = seen.get(round(math.log10(y), 1), 0)
        seen[round(math.log10(y), 1)] = k + 1
        ax.annotate(c.label, (x, y), fontsize=7, xytext=offsets[k % len(offsets)],
                    textcoords="offset points")
    for tier, m in markers.items():
        ax.plot([], [], m, color="grey", label=tier)
    for policy, col in colors.items():
        ax.plot([], [], "o", color=col, label=policy)
    front = pareto_front(pts)
    ax.plot([pts[i][0] for i in front], [pts[i][1] for i in front], "-", color="tab:green",
            alpha=0.6, label="Pareto front")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("throughput (vertices/s, median)")
    ax.set_ylabel("max error against exact (float32 ulp; 0 drawn at 0.5)")
    ax.set_title(f"{report.program}: speed against accuracy ({report.vertices} vertices)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    return fig


def plot(report: Report, path: str | Path) -> Path:
    """`figure` written to ``path`` as a PNG (atomically)."""
    import io

    from .._io import write_atomic

    buf = io.BytesIO()
    figure(report).savefig(buf, format="png")
    write_atomic(path, buf.getvalue())
    return Path(path)


def to_json(report: Report) -> str:
    """The report as strict JSON (NaN and infinities as "NaN", "Infinity": `_io.json_text`)."""
    from .._io import json_text

    return json_text(report.as_dict())
