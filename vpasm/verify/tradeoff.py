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
* the scene's own currency, for a scene (`scene_metrics`): pixels that differ from the
  ``exact`` picture and the largest colour-level difference there, the largest (and 99.9th
  percentile) vertex position difference in pixels after the viewport transform, window depth
  differences in 24-bit depth-buffer units, and per output what the picture consumes of it (an
  output nothing draws is not scored); the same against the policy that models the machine
  (``numerics.MACHINE``, or one named) where there is one;
* the spec's envelope: `tolerance.output_bounds` gives, per vertex, the error any conforming
  implementation may show (§2.14.1.11); the row reports the largest fraction of it used, and
  whether it leaves it;
* what the requested outputs need of the program (liveness), and the speedup that buys;
* the same combinations on extreme inputs: non-finite outputs, the first instruction that made
  one (`check_finite`), where the combinations disagree on finiteness, and what each row's
  outputs would do to a picture (a vertex lost or off screen, a colour undefined or
  saturated). An exception is a defect of vpasm, reported as such, not as a row; a
  combination that refuses the inputs (gl cannot run float64) is said, not measured.

`choose` names the fastest row that meets requirements in those units (``pixels=0``,
``levels<=1``, ``subpixel<=1/16``, ``depth-ulp<=1``) and by how much every other row misses.
"""

from __future__ import annotations

import dataclasses
import enum
import math
import os
import platform
import re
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
from ..sim import numerics, policies
from ..sim.backends import simd
from ..sim.runtime import output_index, prepare, run
from ..sim.tracing import check_finite
from . import scene_metrics as sm
from .crosscheck import compare, random_inputs, ulp_distance
from .tolerance import output_bounds

POLICIES = numerics.NAMES
EXACT = policies.reference()  # the ground truth every row is measured against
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
    scene: sm.SceneScore | None = None  # against exact, in the scene's units (a scene only)
    machine: sm.SceneScore | None = None  # against the machine's policy, where there is one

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
    effects: dict[str, int] = field(default_factory=dict)  # scene_metrics.EFFECTS -> vertices
    unlike_exact: dict[str, int] = field(default_factory=dict)  # ... where exact's differ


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
    picture: sm.PictureInfo | None = None  # how the scene is drawn (None: not a scene)
    machine_policy: str | None = None  # the policy the machine columns compare with
    runs: int = 0  # timed runs per row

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
            "extreme_vertices", "disagreements", "unavailable", "defects", "picture",
            "machine_policy", "runs")})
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
    scene: Any = None  # the scene the batches come from (its objects, in order), if any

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
                    _names(outputs) if outputs else tuple(scene.outputs), scene)


def _names(outputs: Sequence[str]) -> tuple[str, ...]:
    """Output names as the user may write them (``COL0``, ``o[COL0]``, ``col0``), canonical."""
    return tuple(OUTPUT_NAMES[output_index(o)] for o in outputs)


def program_workload(program: Program, name: str, attributes: Mapping[int | str, Any] | None,
                     constants: Any, outputs: Sequence[str] | None, n: int,
                     seed: int = 0) -> Workload:
    """A program over given inputs, or over random ones (the cross-check's draw) where no
    attribute is given."""
    if attributes:
        inputs = prepare(program, attributes, constants, outputs, EXACT, None)
        n = inputs.n
        batch = (dict(attributes), inputs.constants, n)
    else:
        attrs, consts = random_inputs(program, n, seed, extremes=False)
        if constants is not None:
            consts = prepare(program, {k: v[:1] for k, v in attrs.items()}, constants, outputs,
                             EXACT, 1).constants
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
        out += [Combination("gl", "gl", p) for p in policies.gl_names()]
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
        with np.errstate(over="ignore"):  # exact's values past float32's range: ±Inf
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
    known = prepare(program, attrs0, consts0, None, EXACT, None).attributes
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


class _Default(enum.Enum):
    MACHINE = "numerics.MACHINE"


def measure(w: Workload, vertices: int = 1 << 18, runs: int = 5, threads: int | None = None,
            combos: Sequence[Combination] | None = None,
            progress: Callable[[str, int], None] | None = None,
            machine_policy: str | _Default | None = _Default.MACHINE) -> Report:
    """Run every combination on ``w`` (see the module's docstring). ``progress(what, total)``
    is called before each of the ``total`` pieces of work. ``machine_policy``: the policy the
    machine columns compare with (default `vpasm.sim.numerics.MACHINE`; None: no machine
    columns)."""
    if vertices < 1:
        raise InputError(f"--vertices must be at least 1, not {vertices}")
    if w.sample < 1:
        raise InputError(f"{w.name}: no vertices to measure on")
    against = numerics.MACHINE if machine_policy is _Default.MACHINE else machine_policy
    if against is not None and against not in POLICIES:
        raise InputError(f"machine policy {against!r}: not a numerics policy; choose one of "
                         + ", ".join(POLICIES))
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
        except InputError as exc:
            # The reference ran these inputs already: a combination that refuses them cannot
            # run them at all (gl and float64), which is a fact to say, not a bug.
            unavailable[what] = str(exc)
            return None
        except Exception as exc:  # every other exception here is a bug of vpasm's: report it
            defects.append(f"{what}: {type(exc).__name__}: {exc}")
            return None

    # Outputs missing from the program are one clear error before anything is measured.
    written = usage(w.program).outputs  # name -> components, in register order
    missing = [o for o in w.outputs if o not in written]
    if missing:
        raise InputError(f"{w.name}: the program never writes "
                         + ", ".join(f"o[{o}]" for o in missing) + "; it writes "
                         + ", ".join(f"o[{o}]" for o in sorted(written)))
    prepare(w.program, w.batches[0][0], w.batches[0][1], list(w.outputs), EXACT,
            w.batches[0][2])
    # The accuracy runs compute what the picture reads as well as what was asked for; the
    # timed runs only what was asked for.
    drawn = sm.consumed(w.scene, list(written)) if w.scene is not None else ()
    scored = tuple(o for o in written if o in w.outputs or o in drawn)
    exact_c = Combination("reference", "reference", EXACT)
    exact = [_run(w, exact_c, a, c, n, scored) for a, c, n in w.batches]
    pictures = sm.Pictures(w.scene) if w.scene is not None else None
    refs: dict[str, tuple[list[dict[str, np.ndarray]], np.ndarray | None]] = {}
    if w.scene is not None:
        names = [EXACT] + ([against] if against is not None else [])
        for name in dict.fromkeys(names):
            base = exact if name == EXACT else [
                _run(w, Combination("reference", "reference", name), a, c, n, scored)
                for a, c, n in w.batches]
            refs[name] = (base, pictures.draw(base) if pictures is not None else None)
    allowed = []
    for a, c, n in w.batches:
        bounds, _ = output_bounds(prepare(w.program, a, c, list(w.outputs), policies.default(),
                                          n))
        allowed.append({OUTPUT_NAMES[o]: b for o, b in bounds.items()})
    timed_attrs = _tile(w.batches[0], vertices)
    consts = w.batches[0][1]

    def scene_score(results: list[dict[str, np.ndarray]], name: str | None
                    ) -> sm.SceneScore | None:
        if name is None or name not in refs:
            return None
        base, picture = refs[name]
        return sm.score(w.scene, scored, results, base, name, pictures, picture)

    rows: list[Row] = []
    for c in combos:
        note(c.label)

        def one(c: Combination = c) -> Row:
            simd.forget()
            first, med = _timed(lambda: _run(w, c, timed_attrs, consts, vertices), runs)
            results = [_run(w, c, a, k, n, scored) for a, k, n in w.batches]
            return Row(c, vertices / med if med > 0 else math.inf, max(0.0, first - med),
                       _errors(w, results, exact, allowed), scene_score(results, EXACT),
                       scene_score(results, against))

        row = guarded(c.label, one)
        if row is not None:
            rows.append(row)
    note("what the outputs require")
    requirement = guarded("requirement", lambda: _requirement(w, timed_attrs, consts,
                                                              vertices, runs))
    ex_attrs, ex_consts, ex_n = extreme_batch(w)
    two_sided = bool(w.scene is not None and w.scene.light_model.two_sided)
    exact_effects = guarded("extreme inputs, exact", lambda: sm.extreme_effects(
        run(w.program, ex_attrs, ex_consts, list(w.outputs), EXACT, "reference", ex_n),
        two_sided))
    extremes: list[ExtremeRow] = []
    finiteness: dict[str, list[np.ndarray]] = {o: [] for o in w.outputs}
    for c in combos:
        if c.label in unavailable:
            continue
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
            effects = sm.extreme_effects(report.outputs, two_sided)
            unlike = {k: int((v != exact_effects[k]).sum()) for k, v in effects.items()
                      if exact_effects is not None and k in exact_effects}
            return ExtremeRow(c, dict(report.counts), first,
                              {k: int(v.sum()) for k, v in effects.items()}, unlike)

        row_x = guarded(f"extreme inputs, {c.label}", extreme)
        if row_x is not None:
            extremes.append(row_x)
    disagreements = {}
    for o, masks in finiteness.items():
        if masks:
            stack = np.stack(masks)
            disagreements[o] = int((stack.any(axis=0) & ~stack.all(axis=0)).sum())
    return Report(w.name, w.outputs, vertices, w.sample, {**machine(), "gl": gl_info}, rows,
                  requirement, extremes, ex_n, disagreements, unavailable, defects,
                  pictures.info if pictures is not None else None,
                  against if w.scene is not None else None, runs)


def _requirement(w: Workload, attrs: Mapping[int | str, Any], consts: np.ndarray, n: int,
                 runs: int) -> Requirement:
    program = w.program
    wanted = [OUTPUT_INDEX[o] for o in w.outputs]
    live = live_masks(program, wanted)
    total = sum(len(i.dst.mask) for i in program.instructions)
    c = Combination("simd", "compiled", policies.default(), 1)
    all_names = tuple(usage(program).outputs)

    def steps(outputs: Sequence[str]) -> int:
        inputs = prepare(program, attrs, consts, list(outputs), policies.default(), n)
        return len(simd.compiled(inputs).ops)

    speedup = 1.0  # the same outputs: nothing to gain, and nothing to measure
    if set(all_names) != set(w.outputs):
        _, t_req = _timed(lambda: _run(w, c, attrs, consts, n), runs)
        _, t_all = _timed(lambda: _run(w, c, attrs, consts, n, all_names), runs)
        speedup = t_all / t_req if t_req > 0 else 1.0
    return Requirement(sum(1 for m in live if m), len(program.instructions),
                       sum(len(m) for m in live), total, steps(w.outputs), steps(all_names),
                       speedup, all_names)


# ----------------------------------------------------------------------------- requirements

@dataclass(frozen=True)
class SceneRequirement:
    """One requirement on a row in the scene's units: ``metric op limit`` (`parse_requirements`),
    against ``exact`` or, with ``machine``, against the machine's policy."""

    metric: str  # a key of scene_metrics.METRICS
    op: str  # "<=", "<" or "="
    limit: float
    machine: bool = False
    text: str = ""

    def met(self, value: float) -> bool:
        if self.op == "=":
            return value == self.limit
        return value < self.limit if self.op == "<" else value <= self.limit


_REQUIREMENT = re.compile(r"\s*(machine-)?([a-z-]+?)\s*(<=|<|==|=)\s*([^\s,]+)\s*$")


def parse_requirements(texts: str | Sequence[str]) -> tuple[SceneRequirement, ...]:
    """``pixels=0,levels<=1`` (and repeated texts) as requirements. A metric is one of
    `scene_metrics.METRICS`, ``machine-`` before it compares with the machine's policy instead
    of exact; a limit is a number or a fraction (``1/16``)."""
    items = [t for text in ([texts] if isinstance(texts, str) else texts)
             for t in text.split(",")]
    out = []
    for item in items:
        if not item.strip():
            continue
        m = _REQUIREMENT.match(item)
        if m is None or m.group(2) not in sm.METRICS:
            raise InputError(f"--require {item.strip()!r}: write METRIC<=LIMIT or METRIC=LIMIT "
                             "with METRIC one of " + ", ".join(sm.METRICS)
                             + " (machine-METRIC: against the machine's policy)")
        value = m.group(4)
        try:
            num, _, den = value.partition("/")
            limit = float(num) / float(den) if den else float(num)
        except (ValueError, ZeroDivisionError):
            raise InputError(f"--require {item.strip()!r}: {value!r} is not a number or a "
                             "fraction such as 1/16") from None
        if not math.isfinite(limit) or limit < 0:
            raise InputError(f"--require {item.strip()!r}: the limit must be a finite number "
                             "of at least 0")
        op = "=" if m.group(3) == "==" else m.group(3)
        out.append(SceneRequirement(m.group(2), op, limit, bool(m.group(1)),
                                    f"{m.group(1) or ''}{m.group(2)}{op}{value}"))
    if not out:
        raise InputError("--require: no requirement given")
    return tuple(out)


@dataclass
class Miss:
    """A requirement a row does not meet, and its value there."""

    requirement: str  # as written, machine-subpixel<=1/16
    metric: str  # machine-subpixel
    value: float  # inf: not measured for this row, or a vertex lost

    def __str__(self) -> str:
        return f"{self.metric} {_fmt_metric(self.value)} (wants {self.requirement})"


@dataclass
class Verdict:
    label: str
    throughput: float
    meets: bool
    misses: list[Miss]


@dataclass
class Choice:
    """The fastest row meeting every requirement (None: no row does), and every row's verdict,
    fastest first."""

    program: str
    requirements: tuple[SceneRequirement, ...]
    chosen: str | None
    throughput: float | None
    verdicts: list[Verdict]

    def summary(self) -> str:
        """One line: the row chosen and why, or that none qualifies and the nearest."""
        wanted = ", ".join(r.text for r in self.requirements)
        if self.chosen is None:
            near = min(self.verdicts, key=lambda v: (len(v.misses), -v.throughput))
            return (f"no row meets {wanted} on {self.program}; the nearest, {near.label}, "
                    "has " + ", ".join(str(m) for m in near.misses))
        return (f"{self.chosen} ({_fmt_rate(self.throughput or 0.0)} vertices/s) is the "
                f"fastest row meeting {wanted} on {self.program}")

    def details(self) -> list[str]:
        """One line per other row: how it misses, or that it meets and is slower."""
        out = []
        for v in self.verdicts:
            if v.label == self.chosen:
                continue
            why = ("meets them, slower" if v.meets
                   else "misses: " + ", ".join(str(m) for m in v.misses))
            out.append(f"{v.label} ({_fmt_rate(v.throughput)}/s): {why}")
        return out

    def as_dict(self) -> dict[str, Any]:
        return {"program": self.program, "requirements": [r.text for r in self.requirements],
                "chosen": self.chosen, "throughput": self.throughput,
                "verdicts": [dataclasses.asdict(v) for v in self.verdicts]}


def choose(report: Report, requirements: str | Sequence[str] | Sequence[SceneRequirement]
           ) -> Choice:
    """The fastest row of ``report`` meeting every requirement (`parse_requirements` for text).
    An `InputError` where a requirement cannot be judged at all (not a scene, no picture
    drawn here, no machine policy)."""
    if isinstance(requirements, str) or any(isinstance(r, str) for r in requirements):
        reqs = parse_requirements(requirements)  # type: ignore[arg-type]
    else:
        reqs = tuple(requirements)  # type: ignore[arg-type]
    if report.picture is None:
        raise InputError(f"--require: {report.program} is a program, not a scene; the scene "
                         "metrics need a scene's render settings")
    if not report.rows:
        raise InputError(f"--require: no row of {report.program} was measured")
    for r in reqs:
        if r.machine and report.machine_policy is None:
            raise InputError(f"--require {r.text}: no policy models the machine here "
                             "(numerics.MACHINE is None; name one with --machine)")
        if r.metric in ("pixels", "levels") and report.picture.unavailable is not None:
            raise InputError(f"--require {r.text}: no picture could be drawn here "
                             f"({report.picture.unavailable})")
        score = _score(report.rows[0], r)
        if score is None or score.metric(r.metric) is None:
            raise InputError(f"--require {r.text}: the outputs measured give no {r.metric} "
                             f"({sm.METRICS[r.metric]}); measure o[HPOS] too")
    verdicts = []
    for row in sorted(report.rows, key=lambda x: -x.throughput):
        misses = []
        for r in reqs:
            score = _score(row, r)
            value = score.metric(r.metric) if score is not None else None
            if value is None or not r.met(value):
                misses.append(Miss(r.text, ("machine-" if r.machine else "") + r.metric,
                                   math.inf if value is None else float(value)))
        verdicts.append(Verdict(row.combination.label, row.throughput, not misses, misses))
    chosen = next((v for v in verdicts if v.meets), None)
    return Choice(report.program, reqs, chosen.label if chosen else None,
                  chosen.throughput if chosen else None, verdicts)


def _score(row: Row, r: SceneRequirement) -> sm.SceneScore | None:
    return row.machine if r.machine else row.scene


def _fmt_metric(x: float | None) -> str:
    if x is None:
        return "-"
    if not math.isfinite(x):
        return "lost" if x > 0 else "-"
    if x == int(x) and abs(x) < 1e9:
        return str(int(x))
    return f"{x:.3g}"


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

#: The scene table's columns (`scene_rows`): the picture, then the vertices.
SCENE_HEADERS = ["combination", "pixels", "levels", "px max", "px p99.9", "depth",
                 "colour"]


def scene_rows(report: Report, machine: bool = False) -> list[list[str]]:
    """One list of cells per row in the scene's units, against exact (or the machine's policy):
    pixels changed and the largest level change in the picture, the largest and 99.9th
    percentile vertex position error in pixels, the largest depth error in 24-bit depth units,
    the largest vertex colour error in 8-bit levels."""
    out = []
    for r in report.rows:
        s = r.machine if machine else r.scene
        if s is None:
            continue
        out.append([r.combination.label, _fmt_metric(s.pixels), _fmt_metric(s.levels),
                    _fmt_metric(s.subpixel), _fmt_metric(s.subpixel_p999),
                    _fmt_metric(s.depth_ulp), _fmt_metric(s.colour_levels)])
    return out


def scene_title(report: Report, machine: bool = False) -> str:
    """What the scene table measures, and on what."""
    p = report.picture
    if p is None:
        return ""
    against = f"the {report.machine_policy} policy (the machine)" if machine else "exact"
    drawn = (f"one {p.size[0]}x{p.size[1]} picture" if p.unavailable is None
             else "no picture (" + p.unavailable + ")")
    return (f"{report.program} in its own units, against {against}: {drawn}, "
            f"{report.sample} vertices scored")


def consumed_lines(report: Report) -> list[str]:
    """What the picture consumes of each output (the first row's view: it is the scene's)."""
    first = next((r.scene for r in report.rows if r.scene is not None), None)
    if first is None:
        return []
    out = []
    for u in first.outputs:
        what = u.consumed or "nothing draws it: not scored"
        out.append(f"o[{u.name}]" + (f" ({u.aspect})" if u.aspect != "unused" else "")
                   + f": {what}")
    return out


def extreme_lines(report: Report) -> list[str]:
    """What the extreme inputs' outputs would do to a picture: one line per group of rows
    that agree, then one per group that differs from exact's the same way."""
    groups: dict[tuple[tuple[str, int], ...], list[str]] = {}
    unlike: dict[tuple[tuple[str, int], ...], list[str]] = {}
    for e in report.extremes:
        groups.setdefault(tuple((k, v) for k, v in e.effects.items() if v), []).append(
            e.combination.label)
        key = tuple((k, v) for k, v in e.unlike_exact.items() if v)
        if key:
            unlike.setdefault(key, []).append(e.combination.label)
    out = [(", ".join(f"{k} {v}" for k, v in key) or "nothing visible") + ": "
           + ", ".join(labels) for key, labels in groups.items()]
    out += ["unlike exact (" + ", ".join(f"{k} at {v}" for k, v in key) + " vertices): "
            + ", ".join(labels) for key, labels in unlike.items()]
    return out


def markdown(report: Report) -> str:
    """The report as Markdown: the main table, the scene's units, what the outputs require,
    extreme inputs."""
    lines = [f"# Trade-off: {report.program}", "",
             f"Outputs {', '.join(report.outputs)}; throughput over {report.vertices} vertices "
             f"(median), errors against `exact` over {report.sample} vertices. Machine: "
             f"{report.machine['cpu']}, {report.machine['usable_cores']} usable cores.", "",
             "| " + " | ".join(HEADERS) + " |", "|" + "---|" * len(HEADERS)]
    lines += ["| " + " | ".join(row) + " |" for row in table_rows(report)]
    for machine in (False, True):
        if report.picture is None or (machine and report.machine_policy is None):
            continue
        lines += ["", scene_title(report, machine) + ":", "",
                  "| " + " | ".join(SCENE_HEADERS) + " |", "|" + "---|" * len(SCENE_HEADERS)]
        lines += ["| " + " | ".join(row) + " |" for row in scene_rows(report, machine)]
    if report.picture is not None:
        lines += ["", "What the picture consumes of each output:", ""]
        lines += [f"- {line}" for line in consumed_lines(report)]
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
              "| combination | non-finite vertices | first non-finite | in the picture |",
              "|---|---|---|---|"]
    for e in report.extremes:
        counts = ", ".join(f"{k} {v}" for k, v in e.nonfinite.items())
        seen = ", ".join(f"{k} {v}" for k, v in e.effects.items() if v) or "-"
        lines.append(f"| {e.combination.label} | {counts} | {e.first or '-'} | {seen} |")
    if report.disagreements:
        lines += ["", "Vertices where the combinations disagree on finiteness: "
                  + ", ".join(f"{k} {v}" for k, v in report.disagreements.items()) + "."]
    if any(e.effects for e in report.extremes):
        lines += ["", "What each effect does to a picture: " + "; ".join(
            f"*{k}*: {v}" for k, v in sm.EFFECTS.items()) + "."]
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


#: What the plot's first panel may show: the scene metrics (``machine-`` for the machine's
#: policy) and, for any workload, the largest float32 ulp error.
PLOT_METRICS = (*sm.METRICS, *(f"machine-{m}" for m in sm.METRICS), "ulp")


def default_metric(report: Report) -> str:
    """pixels where a picture was drawn, else the position error for a scene, else ulps."""
    if report.picture is None:
        return "ulp"
    return "pixels" if report.picture.unavailable is None else "subpixel"


def _metric_values(report: Report, metric: str) -> tuple[list[float], str]:
    if metric not in PLOT_METRICS:
        raise InputError(f"plot metric {metric!r}: choose one of " + ", ".join(PLOT_METRICS))
    if metric == "ulp":
        return [float(r.max_ulp) for r in report.rows], "largest error against exact, float32 ulp"
    machine = metric.startswith("machine-")
    name = metric.removeprefix("machine-")
    if report.picture is None:
        raise InputError(f"plot metric {metric!r}: {report.program} is not a scene")
    if machine and report.machine_policy is None:
        raise InputError(f"plot metric {metric!r}: no policy models the machine here")
    values = []
    for r in report.rows:
        s = r.machine if machine else r.scene
        v = s.metric(name) if s is not None else None
        if v is None:
            why = report.picture.unavailable or "o[HPOS] not measured"
            raise InputError(f"plot metric {metric!r}: not measured ({why})")
        values.append(float(v))
    against = f"the {report.machine_policy} policy's" if machine else "exact's"
    return values, f"{sm.METRICS[name]}, against {against}"


def _place_labels(fig: Any, ax: Any, points: Sequence[tuple[float, float]],
                  labels: Sequence[str], colours: Sequence[str]) -> None:
    """Label each point (in its marker's colour) where the text overlaps no other label and no
    marker and stays inside the axes: beside the point first, then further out, nearest first,
    with a leader line that crosses no other label. Deterministic (no iteration to a
    tolerance); a point no candidate fits gets the least crowded one."""
    renderer = fig.canvas.get_renderer()
    to_px = ax.transData.transform
    area = ax.get_window_extent(renderer)
    scale = fig.dpi / 72.0  # pixels per point
    pad = 4.5 * scale  # a marker's half size
    centres = [tuple(to_px(p)) for p in points]
    # Offsets in points: beside, above, below the point; then a spiral of places further out.
    near = [(7.0, -3.0), (-7.0, -3.0), (0.0, 7.0), (0.0, -15.0)]
    far = sorted({(dx * sx, dy) for dx in (0.0, 9.0, 24.0, 40.0, 60.0, 90.0, 130.0, 180.0, 240.0)
                  for dy in (*(7.0 + 11.0 * k for k in range(1, 16)),
                             *(-15.0 - 11.0 * k for k in range(1, 16)), -3.0)
                  for sx in (1, -1)} - set(near), key=lambda d: (math.hypot(*d), d))
    candidates = near + far

    sizes = []
    for label in labels:  # one measurement per label: a candidate's box is that box moved
        text = ax.annotate(label, (0, 0), xycoords="figure pixels", fontsize=7)
        box = text.get_window_extent(renderer)
        text.remove()
        sizes.append((box.width * 1.04, box.height * 1.08))
    offsets = np.array(candidates)  # (C, 2) points
    marker_boxes = np.array([(px - pad, py - pad, px + pad, py + pad)  # (N, 4): x0 y0 x1 y1
                             for px, py in centres])
    placed = np.zeros((0, 4))
    ts = np.linspace(0.1, 1.0, 16)

    def overlaps(boxes: np.ndarray, others: np.ndarray) -> np.ndarray:
        """(C,) how many of ``others`` each of ``boxes`` overlaps."""
        if not len(others):
            return np.zeros(len(boxes), dtype=int)
        b, o = boxes[:, None, :], others[None, :, :]
        return ((b[..., 0] < o[..., 2]) & (o[..., 0] < b[..., 2]) & (b[..., 1] < o[..., 3])
                & (o[..., 1] < b[..., 3])).sum(axis=1)

    order = sorted(range(len(points)), key=lambda i: (points[i][1], points[i][0]))
    for i in order:
        w, h = sizes[i]
        cx, cy = centres[i]
        x0 = cx + offsets[:, 0] * scale - np.where(offsets[:, 0] == 0, w / 2,
                                                   np.where(offsets[:, 0] < 0, w, 0.0))
        y0 = cy + offsets[:, 1] * scale
        boxes = np.stack([x0, y0, x0 + w, y0 + h], axis=1)
        inside = ((boxes[:, 0] >= area.x0) & (boxes[:, 2] <= area.x1) & (boxes[:, 1] >= area.y0)
                  & (boxes[:, 3] <= area.y1))
        hits = overlaps(boxes, placed) + overlaps(boxes, marker_boxes)
        # A leader from the point to the label's near edge must cross no other label.
        ex = np.clip(cx, boxes[:, 0], boxes[:, 2])
        ey = np.where(boxes[:, 1] > cy, boxes[:, 1], boxes[:, 3])
        px = cx + (ex - cx)[:, None] * ts  # (C, T)
        py = cy + (ey - cy)[:, None] * ts
        if len(placed):
            crossed = ((px[..., None] >= placed[:, 0]) & (px[..., None] <= placed[:, 2])
                       & (py[..., None] >= placed[:, 1]) & (py[..., None] <= placed[:, 3]))
            hits = hits + np.where(np.arange(len(boxes)) < len(near), 0,
                                   crossed.any(axis=(1, 2)))
        score = np.where(inside, hits, np.iinfo(np.int64).max)
        k = int(np.argmin(score))  # the first candidate with the fewest hits: 0 where one fits
        dx, dy = candidates[k]
        leader = ({"arrowstyle": "-", "color": colours[i], "lw": 0.6, "shrinkA": 1,
                   "shrinkB": 4} if k >= len(near) else None)
        ax.annotate(labels[i], points[i], xytext=(dx, dy), textcoords="offset points",
                    fontsize=7, ha="center" if dx == 0 else ("right" if dx < 0 else "left"),
                    va="bottom", color=colours[i], arrowprops=leader)
        placed = np.vstack([placed, boxes[k]])


def figure(report: Report, metric: str | None = None) -> Any:
    """The trade-off as a matplotlib figure: throughput (log x) against ``metric``
    (`PLOT_METRICS`, default `default_metric`) in the first panel, with 0 on the axis (a
    symmetric-log axis, linear near 0) and the Pareto front; the spec's envelope used in the
    second, with its limit. Every row a marker (shape: tier, colour: policy) with its label.
    A value the picture loses (a vertex at a non-finite place) is drawn at the top, hollow."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from matplotlib.ticker import FuncFormatter

    metric = metric or default_metric(report)
    values, ylabel = _metric_values(report, metric)
    fig = Figure(figsize=(12, 6.2), dpi=110, layout="constrained")
    FigureCanvasAgg(fig)  # a renderer to measure the labels with, before saving
    ax, env = fig.subplots(1, 2, width_ratios=[3, 2])
    markers = {"reference": "s", "numpy": "^", "compiled": "o", "gl": "D"}
    palette = ["tab:blue", "tab:orange", "tab:green", "tab:purple", "tab:brown", "tab:pink"]
    colors = {p: palette[k % len(palette)] for k, p in enumerate(POLICIES)}
    finite = [v for v in values if math.isfinite(v)]
    top = max(finite, default=1.0)
    positive = [v for v in finite if v > 0]
    integral = metric.removeprefix("machine-") in ("pixels", "levels") or metric == "ulp"
    linthresh = 1.0 if integral or not positive else 10.0 ** math.floor(
        math.log10(min(positive)))
    lost_at = max(top, linthresh) * 4
    ys = [v if math.isfinite(v) else lost_at for v in values]
    envs = [r.envelope if math.isfinite(r.envelope) else -1.0 for r in report.rows]
    env_top = max([1.0, *envs]) * 1.25
    envs = [e if e >= 0 else env_top / 1.1 for e in envs]
    for panel, yv in ((ax, ys), (env, envs)):
        for y, r, v in zip(yv, report.rows, values, strict=True):
            c = r.combination
            lost = (panel is ax and not math.isfinite(v)) or (panel is env and not r.inside)
            panel.plot(r.throughput, y, markers.get(c.tier, "o"), markersize=7, alpha=0.85,
                       color=colors.get(c.numerics, "grey"),
                       markerfacecolor="none" if lost or c.threads > 1 else None,
                       markeredgecolor="red" if not r.inside else colors.get(c.numerics, "grey"))
    pts = [(r.throughput, y) for r, y in zip(report.rows, ys, strict=True)]
    front = pareto_front(pts)
    if len(front) > 1:
        ax.plot([pts[i][0] for i in front], [pts[i][1] for i in front], "-", color="grey",
                alpha=0.5, zorder=0, label="Pareto front (faster and closer)")
    for panel in (ax, env):
        panel.set_xscale("log")
        panel.set_xlabel("throughput (vertices/s, median of the timed runs)")
        panel.grid(True, which="both", alpha=0.3)
        xs = [r.throughput for r in report.rows] or [1.0]
        panel.set_xlim(min(xs) / 1.8, max(xs) * 2.6)
    ax.set_yscale("symlog", linthresh=linthresh, linscale=0.6)
    # A little below 0, so that a marker at 0 shows whole; 0 itself is a tick and a line.
    ax.set_ylim(-0.3 * linthresh, (lost_at if any(not math.isfinite(v) for v in values) else
                                    max(top, linthresh)) * 12)
    ax.yaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
    ax.axhline(0, color="black", lw=0.8, zorder=0)
    ax.set_ylabel(ylabel + ("; hollow at the top: lost" if lost_at in ys else ""))
    env.set_ylim(-0.08 * env_top, env_top)
    env.axhline(0, color="black", lw=0.8, zorder=0)
    env.axhline(1.0, color="red", lw=0.8, ls="--", label="the spec's limit")
    env.set_ylabel("share of the spec's error envelope used (1: the limit)")
    scored = f"{report.sample} vertices scored"
    if report.picture is not None and report.picture.unavailable is None:
        scored += f", one {report.picture.size[0]}x{report.picture.size[1]} picture"
    runs = (f"median of {report.runs} run{'s' if report.runs > 1 else ''}, " if report.runs
            else "")
    fig.suptitle(f"{report.program}: speed over {report.vertices} vertices timed ({runs}"
                 f"{report.machine['usable_cores']} usable cores); accuracy over {scored}",
                 fontsize=10)
    ax.set_title(f"{metric} against throughput", fontsize=9)
    env.set_title("the spec's envelope (§2.14.1.11) against throughput", fontsize=9)
    for tier, m in markers.items():
        if any(r.combination.tier == tier for r in report.rows):
            ax.plot([], [], m, color="grey", label=tier)
    for policy, col in colors.items():
        if any(r.combination.numerics == policy for r in report.rows):
            ax.plot([], [], "o", color=col, label=policy)
    if any(r.combination.threads > 1 for r in report.rows):
        ax.plot([], [], "o", color="grey", markerfacecolor="none", label="several threads")
    handles, names = ax.get_legend_handles_labels()
    h2, n2 = env.get_legend_handles_labels()
    fig.legend(handles + h2, names + n2, loc="outside lower center", ncol=6, fontsize=8,
               frameon=False)
    fig.canvas.draw()  # the layout fixed: label boxes are measured in their final place
    labels = [r.combination.label for r in report.rows]
    tints = [colors.get(r.combination.numerics, "grey") for r in report.rows]
    _place_labels(fig, ax, pts, labels, tints)
    _place_labels(fig, env, [(r.throughput, y) for r, y in zip(report.rows, envs, strict=True)],
                  labels, tints)
    fig.set_layout_engine("none")  # keep the measured places
    return fig


def plot(report: Report, path: str | Path, metric: str | None = None) -> Path:
    """`figure` written to ``path`` as a PNG (atomically)."""
    import io

    from .._io import write_atomic

    fig = figure(report, metric)
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    write_atomic(path, buf.getvalue())
    return Path(path)


def to_json(report: Report) -> str:
    """The report as strict JSON (NaN and infinities as "NaN", "Infinity": `_io.json_text`)."""
    from .._io import json_text

    return json_text(report.as_dict())
