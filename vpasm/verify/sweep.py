"""Lighting-validation sweeps: `validate_lighting` over many scenes, on this process, a pool
of local processes, or a Dask cluster, with one row per scene in the order the scenes were given.

A sweep's points are either every ``*.toml`` file of a folder (`folder_points`, in name order)
or a grid derived from one base scene (`grid_points`): the cartesian product of its axes
(`parse_axis`: ``n_s=1,5,32``, ``light=1,1,1;0,0,1``), each point the base file's TOML with the
axes' values put in and read by the scene reader (`scene_from_dict`), so a point is checked
exactly as a file would be. A point that cannot be read or validated becomes an ``error`` row
with its one message; the others still run (`sweep`).

Scenes are read here and shipped to the workers as `Scene` objects (they pickle), so a Dask
cluster's workers need vpasm but not this machine's files. The rows are plain values and the
same whatever runs them: every worker runs the same deterministic `validate_lighting`.
"""

from __future__ import annotations

import copy
import itertools
import math
import multiprocessing
import tomllib
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any, Final

from ..asm.errors import InputError, VPError
from ..scene.files import SCENES, Scene, load_scene, scene_from_dict
from ..sim.runtime import refuse_gl
from ..sim.stream import dask_cluster
from .lighting import WorstVertex, validate_lighting

__all__ = [
    "AXES",
    "GridAxis",
    "SweepPoint",
    "SweepRow",
    "folder_points",
    "grid_points",
    "parse_axis",
    "sweep",
]


# --------------------------------------------------------------------------------------------
# what is swept
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class SweepPoint:
    """One scene of a sweep: its row's name, the file it comes from, the grid values it was
    given (none for a folder's file), and the checked scene, or why there is none."""

    name: str
    source: str
    parameters: tuple[tuple[str, Any], ...] = ()
    scene: Scene | None = None
    error: str | None = None


@dataclass(frozen=True)
class GridAxis:
    """One ``--grid`` axis: its name and its values (floats, or tuples of floats)."""

    name: str
    values: tuple[Any, ...]


def _number(text: str, spec: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise InputError(f"{spec!r}: {text.strip()!r} is not a number") from None
    if not math.isfinite(v):
        raise InputError(f"{spec!r}: {text.strip()!r} is not a finite number")
    return v


def _scalars(values: str, spec: str) -> tuple[float, ...]:
    # A one-number axis: commas and semicolons both separate its values.
    return tuple(_number(t, spec) for t in values.replace(";", ",").split(","))


def _vectors(values: str, spec: str) -> tuple[tuple[float, ...], ...]:
    out = []
    for part in values.split(";"):
        v = tuple(_number(t, spec) for t in part.split(","))
        if len(v) != 3:
            raise InputError(f"{spec!r}: a light direction is 3 numbers x,y,z (directions "
                             f"separated by ';'), got {len(v)} in {part.strip()!r}")
        out.append(v)
    return tuple(out)


def _set_n_s(data: dict[str, Any], value: float) -> None:
    # The specular exponent is [lecture].n_s in a lecture-terms scene, else OpenGL's
    # [material].shininess (a scene without [material] gets one: OpenGL's default material
    # with this shininess).
    if "lecture" in data:
        data["lecture"]["n_s"] = value
    else:
        data.setdefault("material", {})["shininess"] = value


def _set_light(data: dict[str, Any], value: tuple[float, ...]) -> None:
    # An infinite light towards ``value``: [light].direction replaces a position, the rest of
    # the table (its space, colours, spotlight) stays.
    light = data.setdefault("light", {})
    light.pop("position", None)
    light["direction"] = list(value)


@dataclass(frozen=True)
class _Axis:
    parse: Callable[[str, str], tuple[Any, ...]]
    apply: Callable[[dict[str, Any], Any], None]
    doc: str


#: The grid's axes: how each reads its values and puts one into a scene's TOML.
AXES: Final[dict[str, _Axis]] = {
    "n_s": _Axis(_scalars, _set_n_s, "the specular exponent ([lecture].n_s, else "
                 "[material].shininess), values separated by ','"),
    "light": _Axis(_vectors, _set_light, "the direction towards an infinite light "
                   "([light].direction, in [light].space), x,y,z directions separated by ';'"),
}


def parse_axis(spec: str) -> GridAxis:
    """``AXIS=VALUES`` (``n_s=1,5,32``, ``light=1,1,1;0,0,1``) -> a `GridAxis`; a mistake is
    one `InputError` naming the spec."""
    name, sep, values = spec.partition("=")
    name = name.strip()
    example = "write AXIS=VALUES, e.g. n_s=1,5,32 or 'light=1,1,1;0,0,1'"
    if not sep or not name:
        raise InputError(f"{spec!r}: {example}")
    if name not in AXES:
        raise InputError(f"{spec!r}: no grid axis {name!r}; axes: {', '.join(AXES)}")
    if not values.strip():
        raise InputError(f"{spec!r}: no values; {example}")
    return GridAxis(name, AXES[name].parse(values, spec))


def _label(value: Any) -> str:
    if isinstance(value, tuple):
        return ",".join(f"{x:g}" for x in value)
    return f"{value:g}"


def _message(exc: VPError) -> str:
    return str(exc).strip() or type(exc).__name__


def _scene_file(path: str | Path) -> Path:
    """The file `load_scene` reads for ``path`` (a bare example name such as ``lecture`` is
    the shipped example scene, as there)."""
    p = Path(path)
    if not p.exists() and p.parent == Path("."):
        builtin = SCENES / (p.name if p.suffix == ".toml" else f"{p.name}.toml")
        if builtin.is_file():
            return builtin
    return p


def folder_points(folder: str | Path) -> list[SweepPoint]:
    """Every ``*.toml`` file directly in ``folder``, in name order, read as a scene; one that
    cannot be read is a point with its error. A folder without any is an `InputError`."""
    root = Path(folder)
    files = sorted(p for p in root.glob("*.toml") if not p.is_dir())
    if not files:
        raise InputError(f"{folder}: no scene files (*.toml) in this folder")
    points = []
    for f in files:
        try:
            points.append(SweepPoint(f.name, str(f), scene=load_scene(f)))
        except VPError as exc:
            points.append(SweepPoint(f.name, str(f), error=_message(exc)))
    return points


def grid_points(base: str | Path, axes: Sequence[GridAxis]) -> list[SweepPoint]:
    """The scenes of a grid over the scene file ``base``: one per combination of the axes'
    values (the first axis varying slowest), each the base file's TOML with those values put in
    and read by the scene reader (messages name it ``base[n_s=5 light=1,1,1]``). ``base``
    itself must be a good scene (else its `SceneError`); an axis given twice, or ``light`` on
    a scene with several [[lights]], is an `InputError`."""
    names = [a.name for a in axes]
    if not axes:
        raise InputError("a grid needs at least one axis")
    for name in names:
        if names.count(name) > 1:
            raise InputError(f"--grid: axis {name!r} is given twice; give its values once "
                             "(n_s=1,5,32)")
    load_scene(base)  # the base on its own: its mistakes are the base's, said once
    path = _scene_file(base)
    data = tomllib.loads(path.read_bytes().decode("utf-8").removeprefix("\ufeff"))
    if "light" in names and "lights" in data:
        raise InputError(f"{base}: --grid light sets the one [light]'s direction; this scene "
                         "has several [[lights]]")
    points = []
    for values in itertools.product(*(a.values for a in axes)):
        label = " ".join(f"{n}={_label(v)}" for n, v in zip(names, values, strict=True))
        point = copy.deepcopy(data)
        for n, v in zip(names, values, strict=True):
            AXES[n].apply(point, v)
        params = tuple(zip(names, values, strict=True))
        try:
            scene = scene_from_dict(point, f"{base}[{label}]", path.parent)
            points.append(SweepPoint(label, str(base), params, scene=scene))
        except VPError as exc:
            points.append(SweepPoint(label, str(base), params, error=_message(exc)))
    return points


# --------------------------------------------------------------------------------------------
# running it
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class SweepRow:
    """One point's result: ``status`` is ``pass``, ``fail`` (beyond tolerance) or ``error``
    (the scene could not be read or validated: ``error`` says why, the numbers are None)."""

    name: str
    source: str
    parameters: tuple[tuple[str, Any], ...]
    status: str
    error: str | None = None
    scene: str | None = None
    program: str | None = None
    vertices: int | None = None
    failing: int | None = None
    max_error: float | None = None
    mean_error: float | None = None
    max_tolerance: float | None = None
    worst: WorstVertex | None = None

    def as_dict(self) -> dict[str, Any]:
        """The row as JSON-ready values (``parameters`` a dict, ``worst`` a dict or None)."""
        doc = {f.name: getattr(self, f.name) for f in fields(self)}
        doc["parameters"] = {k: list(v) if isinstance(v, tuple) else v
                             for k, v in self.parameters}
        doc["worst"] = (None if self.worst is None else
                        {f.name: getattr(self.worst, f.name) for f in fields(self.worst)})
        return doc


def _validate(point: SweepPoint, backend: str, numerics: str) -> SweepRow:
    """One point's row (run in a worker: module level, so it pickles by name)."""
    head = {"name": point.name, "source": point.source, "parameters": point.parameters}
    if point.scene is None:
        return SweepRow(**head, status="error", error=point.error)
    try:
        r = validate_lighting(point.scene, backend, numerics)
    except VPError as exc:
        return SweepRow(**head, status="error", error=_message(exc))
    return SweepRow(**head, status="pass" if r.passed else "fail", scene=r.scene,
                    program=r.program, vertices=r.vertices, failing=r.failing,
                    max_error=r.max_error, mean_error=r.mean_error,
                    max_tolerance=r.max_tolerance, worst=r.worst)


def _one_blas_thread() -> Any:
    """One BLAS thread in this process (a local worker's initializer; the serial sweep's
    context). The equation's small (n, 3) x (3, 3) products gain nothing from BLAS threads,
    whose busy waiting takes the cores from the work: on 2 cores they made validate_lighting
    2-3x slower, and the parallelism of a sweep is its processes. Dask's workers get the same
    through OPENBLAS_NUM_THREADS=1 and the like, its default."""
    from threadpoolctl import threadpool_limits

    return threadpool_limits(1, user_api="blas")


def _local(points: Sequence[SweepPoint], backend: str, numerics: str, jobs: int
           ) -> list[SweepRow]:
    # forkserver: workers forked from a clean server process that has imported vpasm once,
    # not from this one, whose threads (the simd pool, numba) a plain fork would copy
    # mid-flight. Where there is no forkserver (Windows), spawn.
    method = "forkserver" if "forkserver" in multiprocessing.get_all_start_methods() else "spawn"
    ctx = multiprocessing.get_context(method)
    if method == "forkserver":
        ctx.set_forkserver_preload([__name__])
    pool = ProcessPoolExecutor(max_workers=jobs, mp_context=ctx, initializer=_one_blas_thread)
    try:
        return list(pool.map(_validate, points, itertools.repeat(backend),
                             itertools.repeat(numerics)))
    except BrokenProcessPool:
        raise InputError("a sweep worker process died (out of memory?); try fewer --jobs"
                         ) from None
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


def _dask(points: Sequence[SweepPoint], backend: str, numerics: str, address: str,
          jobs: int | None, timeout: float) -> list[SweepRow]:
    with dask_cluster(address, jobs, timeout) as client:
        futures = client.map(_validate, list(points), backend=backend, numerics=numerics,
                             pure=False)
        return list(client.gather(futures))


def sweep(points: Iterable[SweepPoint], backend: str = "simd", numerics: str | None = None, *,
          jobs: int | None = None, dask: str | None = None, timeout: float = 10.0
          ) -> list[SweepRow]:
    """`validate_lighting` on every point, one `SweepRow` each, in the points' order.

    ``jobs`` (default 1) local processes share the points; with ``dask`` (``"local"``: a
    LocalCluster of ``jobs`` worker processes, default one per core; else a scheduler address,
    reached within ``timeout`` seconds) Dask's workers do. The rows do not depend on either."""
    todo = list(points)
    if jobs is not None and jobs < 1:
        raise InputError(f"jobs: {jobs}: a sweep needs 1 or more processes")
    if backend == "gl":
        refuse_gl(numerics)  # vpasm.run's rule, said once for the sweep, not in every row
    runnable = [p for p in todo if p.scene is not None]
    if dask is not None and runnable:
        done = iter(_dask(runnable, backend, numerics, dask, jobs, timeout))
    elif (jobs or 1) > 1 and len(runnable) > 1:
        done = iter(_local(runnable, backend, numerics, min(jobs or 1, len(runnable))))
    else:
        with _one_blas_thread():  # as a worker would run (the limit is lifted after)
            done = iter([_validate(p, backend, numerics) for p in runnable])
    # The points that could not be read keep their places between the validated ones.
    return [next(done) if p.scene is not None else _validate(p, backend, numerics)
            for p in todo]

