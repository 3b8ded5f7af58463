"""Scene files: a TOML description of what a vertex program is run over and how its parameters
are set, read into a checked `Scene`.

A scene names the program (a path relative to the scene file, or ``builtin:gl_light``), the
layout its c[] follow (`vpasm.scene.layouts.LAYOUTS`), the mesh and which mesh data feeds which v[]
register, the camera (look-at with a perspective or orthographic projection; the layout tracks
the matrices into c[] with TrackMatrixNV semantics), the lights and the material in OpenGL's
terms or the lecture's k_a, k_d, k_s, I_a, I_l, n_s, optional extra tracked matrices and
constants, the outputs it consumes (only those are computed) and how to draw it. Several
``[[objects]]`` may place copies of the mesh with their own modelling transform and shading,
as the SphereShading demo's glTranslatef calls do; each gets its own tracked matrices.

Every mistake is one `SceneError` naming the file and the key
(``scene.toml: [light].direction: expected 3 numbers, got 2``); unknown keys are mistakes too.
See `SCENE_KEYS` for the keys, examples/scenes/*.toml for examples.
"""

from __future__ import annotations

import dataclasses
import difflib
import math
import tomllib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Final, NoReturn, Protocol

import numpy as np

from .._io import shipped
from ..asm.analysis import usage
from ..asm.errors import InputError
from ..asm.ir import Program
from ..asm.isa import ATTRIB_CANONICAL, OUTPUT_INDEX
from ..sim.runtime import attribute_index
from . import meshes as _meshes
from .layouts import BUILTIN_PROGRAMS, LAYOUTS, Layout, LayoutContext, LayoutError, tracked
from .meshes import Mesh
from .terms import Camera, LectureTerms, Light, LightModel, Material, Vec4
from .transforms import look_at, ortho, perspective, rotate, scale, translate

#: The example scenes (examples/scenes/*.toml; shipped in the package too).
SCENES: Final = shipped("examples", "scenes")

__all__ = [
    "SCENES",
    "SCENE_KEYS",
    "RenderSettings",
    "Scene",
    "SceneCamera",
    "SceneError",
    "SceneObject",
    "VertexErrors",
    "load_scene",
    "loads_scene",
    "scene_from_dict",
]

SHADINGS: Final = ("smooth", "flat", "wire")
MESH_DATA: Final = ("position", "normal", "color")
MATRICES: Final = ("modelview", "projection", "modelview_projection", "identity")
TRANSFORMS: Final = ("identity", "inverse", "transpose", "inverse_transpose")

#: Every key a scene file may hold, per table (for messages and the documentation).
SCENE_KEYS: Final[dict[str, tuple[str, ...]]] = {
    "": ("name", "program", "layout", "outputs", "mesh", "attributes", "camera", "light",
         "lights", "material", "lecture", "light_model", "render", "objects", "track",
         "constants"),
    "mesh": ("kind", "depth", "stacks", "slices", "radius", "nx", "ny", "size", "R", "r", "nu",
             "nv", "path", "normals"),
    "camera": ("eye", "center", "up", "projection", "fovy", "aspect", "near", "far", "left",
               "right", "bottom", "top"),
    "light": ("position", "direction", "space", "ambient", "diffuse", "specular",
              "attenuation", "spot_direction", "spot_cutoff", "spot_exponent"),
    "material": ("ambient", "diffuse", "specular", "emission", "shininess"),
    "lecture": ("k_a", "k_d", "k_s", "I_a", "I_l", "n_s", "ambient", "diffuse", "specular",
                "attenuation"),
    "light_model": ("ambient", "local_viewer", "two_sided", "normalize"),
    "render": ("size", "background", "shading", "provoking_vertex", "cull", "samples"),
    "objects": ("name", "mesh", "translate", "rotate", "scale", "shading"),
    "track": ("address", "matrix", "transform"),
}

_MESH_PARAMS: Final[dict[str, dict[str, tuple[str, float | int]]]] = {
    # kind -> parameter -> (type, default)
    "tetra_sphere": {"depth": ("int", 4)},
    "uv_sphere": {"stacks": ("int", 16), "slices": ("int", 32), "radius": ("float", 1.0)},
    "grid": {"nx": ("int", 8), "ny": ("int", 8), "size": ("float", 2.0)},
    "torus": {"R": ("float", 1.0), "r": ("float", 0.25), "nu": ("int", 32), "nv": ("int", 16)},
    "file": {},
}


class SceneError(InputError):
    """A mistake in a scene file; ``key`` is the key it is about (``[light].direction``)."""

    def __init__(self, message: str, key: str = "") -> None:
        self.key = key
        super().__init__(message)


# --------------------------------------------------------------------------------------------
# the scene
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class SceneObject:
    """One placed copy of a mesh: its modelling matrix (object to world) and shading."""

    name: str
    mesh: Mesh
    model: np.ndarray
    shading: str
    colors: np.ndarray | None = None  # per-vertex RGBA from a mesh file, if it has them


@dataclass(frozen=True)
class SceneCamera:
    """gluLookAt plus gluPerspective or glOrtho. ``aspect`` None: the picture's width/height;
    for ``ortho`` without ``left``/``right`` the width follows the aspect too."""

    eye: tuple[float, float, float] = (0.0, 0.0, 3.0)
    center: tuple[float, float, float] = (0.0, 0.0, 0.0)
    up: tuple[float, float, float] = (0.0, 1.0, 0.0)
    projection: str = "perspective"
    fovy: float = 45.0
    aspect: float | None = None
    near: float = 0.5
    far: float = 20.0
    left: float | None = None
    right: float | None = None
    bottom: float = -1.0
    top: float = 1.0

    def view(self) -> np.ndarray:
        return look_at(self.eye, self.center, self.up)

    def bounds(self, size: tuple[int, int]) -> tuple[float, float, float, float]:
        """(left, right, bottom, top) of an orthographic camera for a picture of ``size``."""
        aspect = self.aspect if self.aspect is not None else size[0] / size[1]
        if self.left is not None and self.right is not None:
            return self.left, self.right, self.bottom, self.top
        half_width = (self.top - self.bottom) / 2.0 * aspect
        return -half_width, half_width, self.bottom, self.top

    def projection_matrix(self, size: tuple[int, int]) -> np.ndarray:
        aspect = self.aspect if self.aspect is not None else size[0] / size[1]
        if self.projection == "ortho":
            return ortho(*self.bounds(size), self.near, self.far)
        return perspective(self.fovy, aspect, self.near, self.far)

    def as_camera(self, size: tuple[int, int]) -> Camera:
        aspect = self.aspect if self.aspect is not None else size[0] / size[1]
        return Camera(self.eye, self.center, self.up, self.fovy, aspect, self.near, self.far,
                      self.bounds(size) if self.projection == "ortho" else None)


@dataclass(frozen=True)
class RenderSettings:
    """How a picture of the scene is drawn (`vpasm.scene.render`)."""

    size: tuple[int, int] = (512, 512)
    background: Vec4 = (0.0, 0.0, 0.0, 1.0)
    shading: str = "smooth"
    provoking_vertex: str = "last"
    cull: str = "none"
    samples: int = 0


@dataclass(frozen=True, eq=False)
class Scene:
    """A checked scene. ``attributes`` maps a v[] index to mesh data (``position``,
    ``normal``, ``color``) or a constant current value; ``tracks`` are the scene's own
    (address, matrix, transform) beyond the layout's; ``extra_constants`` its [constants]."""

    name: str
    program: Program
    program_name: str
    layout: Layout
    attributes: Mapping[int, str | tuple[float, ...]]
    objects: tuple[SceneObject, ...]
    camera: SceneCamera
    lights: tuple[Light, ...]
    material: Material
    light_model: LightModel
    outputs: tuple[str, ...]
    render: RenderSettings
    tracks: tuple[tuple[int, str, str], ...] = ()
    extra_constants: Mapping[int, tuple[float, ...]] = dataclasses.field(default_factory=dict)
    source: str = "<scene>"  # the file name as given, for messages

    @property
    def view(self) -> np.ndarray:
        """The viewing matrix (world to eye)."""
        return self.camera.view()

    @property
    def projection(self) -> np.ndarray:
        return self.camera.projection_matrix(self.render.size)

    def resized(self, size: tuple[int, int]) -> Scene:
        """The scene drawn at another size (the aspect follows unless the camera fixes it)."""
        return dataclasses.replace(self, render=dataclasses.replace(self.render, size=size))

    def context(self, obj: SceneObject) -> LayoutContext:
        return LayoutContext(self.view @ obj.model, self.projection, self.lights,
                             self.material, self.light_model)

    def constants(self, obj: SceneObject) -> np.ndarray:
        """The (96, 4) float64 program parameters for drawing ``obj``: the layout's, then the
        scene's own tracked matrices, then its [constants]."""
        ctx = self.context(obj)
        try:
            c = self.layout.constants(ctx)
            for address, matrix, transform in self.tracks:
                c[address:address + 4] = tracked(ctx, matrix, transform)
        except LayoutError as exc:
            raise SceneError(f"{self.source}: {exc}", exc.key) from None
        for index, value in self.extra_constants.items():
            c[index, :len(value)] = value
        return c

    def vertex_attributes(self, obj: SceneObject) -> dict[int | str, Any]:
        """The v[] arrays for ``obj`` keyed by register number: mesh data or (1, k) current
        values."""
        out: dict[int | str, Any] = {}
        for index, source in self.attributes.items():
            if isinstance(source, tuple):
                out[index] = np.asarray(source, dtype=np.float64)
            elif source == "position":
                out[index] = obj.mesh.positions
            elif source == "normal":
                out[index] = obj.mesh.normals
            else:
                if obj.colors is None:
                    raise SceneError(f"{self.source}: [attributes]: object {obj.name!r} has no "
                                     "vertex colours for 'color'", "[attributes]")
                out[index] = obj.colors
        return out

    def run(self, obj: SceneObject, backend: str = "simd", numerics: str = "spec",
            outputs: Sequence[str] | None = None) -> dict[str, np.ndarray]:
        """Run the program over ``obj``'s vertices; only ``outputs`` (default: the scene's)
        are computed."""
        from ..sim.backends import full_attribute
        from ..sim.numerics import get as numerics_policy
        from ..sim.runtime import fill_attribute, run

        wanted = list(outputs if outputs is not None else self.outputs)
        attributes = self.vertex_attributes(obj)
        invariant = "NV_position_invariant" in self.program.options
        asked = [o for o in wanted if not (invariant and o == "HPOS")]
        result = run(self.program, attributes, self.constants(obj), asked, numerics, backend,
                     obj.mesh.vertex_count)
        if invariant and "HPOS" in wanted:
            # NV_vertex_program1_1: o[HPOS] is the fixed-function transform P M v[OPOS],
            # computed here for every backend (in float64, rounded once).
            policy = numerics_policy(numerics)
            pos = full_attribute(fill_attribute(attributes.get(0, [0.0, 0.0, 0.0, 1.0]),
                                                "v[OPOS]"), policy).astype(np.float64)
            mvp = self.projection @ self.view @ obj.model
            hpos = np.broadcast_to(pos, (obj.mesh.vertex_count, 4)) @ mvp.T
            result = {"HPOS": hpos.astype(policy.dtype), **result}
        return result


class VertexErrors(Protocol):
    """Per object and output (in the scene's order), each vertex's error and its tolerance: what
    `vpasm.verify.lighting.LightingReport` holds and `vpasm.scene.render.error_image` draws."""

    @property
    def errors(self) -> Sequence[tuple[str, np.ndarray]]: ...

    @property
    def tolerances(self) -> Sequence[tuple[str, np.ndarray]]: ...


# --------------------------------------------------------------------------------------------
# reading TOML tables with one clear message per mistake
# --------------------------------------------------------------------------------------------


def _is_number(v: object) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _describe(v: object) -> str:
    if isinstance(v, bool):
        return f"a boolean ({str(v).lower()})"
    if isinstance(v, str):
        return f"a string ({v!r})"
    if isinstance(v, dict):
        return "a table"
    if isinstance(v, list):
        return f"a list of {len(v)}"
    return f"{type(v).__name__} {v!r}"


class _Table:
    """One TOML table being read: every accessor checks its value's type and range and names
    the key in its message; `finish` rejects the keys nobody asked for."""

    def __init__(self, file: str, data: object, where: str, known: Sequence[str]) -> None:
        self.file = file
        self.where = where
        self.known = tuple(known)
        if not isinstance(data, dict):
            raise SceneError(f"{file}: {where or 'scene'}: expected a table, got "
                             f"{_describe(data)}", where)
        self.data: dict[str, Any] = data
        self.used: set[str] = set()

    def key(self, k: str) -> str:
        return f"{self.where}.{k}" if self.where else k

    def fail(self, k: str | None, message: str) -> NoReturn:
        key = self.key(k) if k else self.where
        raise SceneError(f"{self.file}: {key}: {message}", key)

    def has(self, k: str) -> bool:
        return k in self.data

    def raw(self, k: str) -> Any:
        self.used.add(k)
        return self.data.get(k)

    def number(self, k: str, default: float, *, lo: float | None = None,
               hi: float | None = None, above: float | None = None) -> float:
        if k not in self.data:
            return default
        v = self.raw(k)
        if not _is_number(v):
            self.fail(k, f"expected a number, got {_describe(v)}")
        v = float(v)
        if not math.isfinite(v):
            self.fail(k, f"expected a finite number, got {v}")
        if (lo is not None and v < lo) or (hi is not None and v > hi):
            span = (f"{lo:g} to {hi:g}" if lo is not None and hi is not None else
                    f">= {lo:g}" if lo is not None else f"<= {hi:g}")
            self.fail(k, f"expected a number {span}, got {v:g}")
        if above is not None and v <= above:
            self.fail(k, f"expected a number > {above:g}, got {v:g}")
        return v

    def integer(self, k: str, default: int, lo: int, hi: int) -> int:
        if k not in self.data:
            return default
        v = self.raw(k)
        if isinstance(v, bool) or not isinstance(v, int):
            self.fail(k, f"expected an integer, got {_describe(v)}")
        if not lo <= v <= hi:
            self.fail(k, f"expected an integer from {lo} to {hi}, got {v}")
        return int(v)

    def boolean(self, k: str, default: bool) -> bool:
        if k not in self.data:
            return default
        v = self.raw(k)
        if not isinstance(v, bool):
            self.fail(k, f"expected true or false, got {_describe(v)}")
        return v

    def choice(self, k: str, default: str, choices: Sequence[str]) -> str:
        if k not in self.data:
            return default
        v = self.raw(k)
        if not isinstance(v, str):
            self.fail(k, f"expected one of {', '.join(choices)}, got {_describe(v)}")
        if v not in choices:
            self.fail(k, f"unknown value {v!r}; expected one of {', '.join(choices)}")
        return v

    def string(self, k: str) -> str | None:
        if k not in self.data:
            return None
        v = self.raw(k)
        if not isinstance(v, str) or not v.strip():
            self.fail(k, f"expected a non-empty string, got {_describe(v)}")
        return v

    def numbers(self, k: str, count: int | Sequence[int]) -> tuple[float, ...] | None:
        """A list of ``count`` finite numbers (one of several counts, if a sequence)."""
        if k not in self.data:
            return None
        counts = (count,) if isinstance(count, int) else tuple(count)
        contiguous = len(counts) > 2 and counts == tuple(range(counts[0], counts[-1] + 1))
        want = (f"{counts[0]} to {counts[-1]}" if contiguous else
                " or ".join(str(c) for c in counts))
        v = self.raw(k)
        if _is_number(v) and 1 in counts:
            v = [v]
        if not isinstance(v, list):
            self.fail(k, f"expected {want} numbers, got {_describe(v)}")
        if len(v) not in counts:
            self.fail(k, f"expected {want} numbers, got {len(v)}")
        for i, x in enumerate(v):
            if not _is_number(x) or not math.isfinite(float(x)):
                self.fail(k, f"expected {want} numbers; element {i + 1} is {_describe(x)}")
        return tuple(float(x) for x in v)

    def vec3(self, k: str, default: tuple[float, float, float], nonzero: bool = False
             ) -> tuple[float, float, float]:
        v = self.numbers(k, 3)
        if v is None:
            return default
        if nonzero and not any(v):
            self.fail(k, "expected a direction, got the zero vector")
        return (v[0], v[1], v[2])

    def color(self, k: str, default: Vec4) -> Vec4:
        """A colour: one number (grey), RGB (alpha 1) or RGBA."""
        if k not in self.data:
            return default
        v = self.data[k]
        if _is_number(v):
            g = self.number(k, 0.0)
            return (g, g, g, 1.0)
        c = self.numbers(k, (3, 4))
        assert c is not None
        return (c[0], c[1], c[2], c[3] if len(c) == 4 else 1.0)

    def table(self, k: str, known: Sequence[str], where: str | None = None) -> _Table | None:
        if k not in self.data:
            return None
        v = self.raw(k)
        if not isinstance(v, dict):
            self.fail(k, f"expected a table, got {_describe(v)}")
        return _Table(self.file, v, where or f"[{self.key(k)}]", known)

    def tables(self, k: str, known: Sequence[str]) -> list[_Table]:
        if k not in self.data:
            return []
        v = self.raw(k)
        if isinstance(v, dict):
            v = [v]
        if not isinstance(v, list) or not all(isinstance(t, dict) for t in v):
            self.fail(k, f"expected [[{k}]] tables, got {_describe(v)}")
        return [_Table(self.file, t, f"[[{self.key(k)}]][{i + 1}]", known)
                for i, t in enumerate(v)]

    def finish(self) -> None:
        for k in self.data:
            if k not in self.used:
                close = difflib.get_close_matches(k, self.known, n=1)
                hint = f" (did you mean {close[0]!r}?)" if close else ""
                self.fail(k, f"unknown key{hint}; expected one of {', '.join(self.known)}")


# --------------------------------------------------------------------------------------------
# the pieces of a scene
# --------------------------------------------------------------------------------------------


def _read_mesh(t: _Table, base: Path) -> tuple[Mesh, np.ndarray | None]:
    kind = t.choice("kind", "tetra_sphere", tuple(_MESH_PARAMS))
    params = _MESH_PARAMS[kind]
    for k in t.data:
        if k in SCENE_KEYS["mesh"] and k not in params and k not in ("kind", "normals", "path"):
            t.fail(k, f"not a parameter of mesh kind {kind!r}"
                   + (f" (its parameters: {', '.join(params)})" if params else ""))
    if kind != "file" and t.has("path"):
        t.fail("path", f"only for kind = \"file\", not {kind!r}")
    normals = t.choice("normals", "smooth", ("smooth", "face"))
    colors: np.ndarray | None = None
    if kind == "file":
        path = t.string("path")
        if path is None:
            t.fail(None, "kind = \"file\" needs path = \"mesh.obj\" (OBJ, PLY, STL, OFF)")
        mesh, colors = _load_mesh_file(base / path, t, path)
    else:
        args: dict[str, float | int] = {}
        for name, (typ, default) in params.items():
            if typ == "int":
                hi = _meshes.MAX_TETRA_DEPTH if kind == "tetra_sphere" else 4096
                lo = 0 if kind == "tetra_sphere" else 1
                args[name] = t.integer(name, int(default), lo, hi)
            else:
                args[name] = t.number(name, float(default), above=0.0)
        try:
            mesh = getattr(_meshes, kind)(**args)
        except (TypeError, ValueError) as exc:
            t.fail(None, str(exc))
    t.finish()
    if normals == "face":
        if colors is not None:
            colors = colors[mesh.indices.reshape(-1)]
        mesh = _meshes.flat(mesh)
    return mesh, colors


def _load_mesh_file(path: Path, t: _Table, given: str) -> tuple[Mesh, np.ndarray | None]:
    """An OBJ/PLY/STL/OFF file through trimesh: its vertices, triangles, vertex normals (from
    the file, else area-weighted face normals) and vertex colours if it has them."""
    if not path.is_file():
        t.fail("path", f"no such file {given!r} (looked for {path})")
    try:
        import trimesh
    except ImportError:  # pragma: no cover - trimesh is a dependency
        t.fail("path", "reading mesh files needs the trimesh package (pip install trimesh)")
    try:
        loaded = trimesh.load(str(path), force="mesh", process=False)
    except Exception as exc:  # trimesh raises many kinds of errors for a bad file
        t.fail("path", f"cannot read {given!r} as a mesh: {exc}")
    faces = np.asarray(getattr(loaded, "faces", np.zeros((0, 3))))
    if faces.size == 0:
        t.fail("path", f"{given!r} holds no triangles")
    positions = np.asarray(loaded.vertices, dtype=np.float32)  # type: ignore[attr-defined]
    normals = np.asarray(loaded.vertex_normals, dtype=np.float32)  # type: ignore[attr-defined]
    colors = None
    visual = getattr(loaded, "visual", None)
    if visual is not None and getattr(visual, "kind", None) == "vertex":
        colors = np.asarray(visual.vertex_colors, dtype=np.float64)[:, :4] / 255.0
    try:
        return Mesh(positions, normals, faces.astype(np.int32), path.name), colors
    except ValueError as exc:
        t.fail("path", f"{given!r}: {exc}")


def _read_camera(t: _Table | None) -> SceneCamera:
    if t is None:
        return SceneCamera()
    kind = t.choice("projection", "perspective", ("perspective", "ortho"))
    cam = SceneCamera(
        eye=t.vec3("eye", SceneCamera.eye), center=t.vec3("center", SceneCamera.center),
        up=t.vec3("up", SceneCamera.up, nonzero=True), projection=kind,
        fovy=t.number("fovy", 45.0, above=0.0, hi=179.9),
        aspect=t.number("aspect", 1.0, above=0.0) if t.has("aspect") else None,
        near=t.number("near", 0.5 if kind == "perspective" else -10.0),
        far=t.number("far", 20.0 if kind == "perspective" else 10.0),
        left=t.number("left", 0.0) if t.has("left") else None,
        right=t.number("right", 0.0) if t.has("right") else None,
        bottom=t.number("bottom", -1.0), top=t.number("top", 1.0))
    if kind == "perspective":
        for k in ("left", "right", "bottom", "top"):
            if t.has(k):
                t.fail(k, "only for projection = \"ortho\" (a perspective camera takes fovy)")
        if cam.near <= 0:
            t.fail("near", f"a perspective camera needs near > 0, got {cam.near:g}")
        if cam.far <= 0:
            t.fail("far", f"a perspective camera needs far > 0, got {cam.far:g}")
    else:
        if t.has("fovy"):
            t.fail("fovy", "only for projection = \"perspective\"")
        if t.has("left") != t.has("right"):
            t.fail("left" if t.has("left") else "right", "give both left and right, or neither "
                   "(the width then follows the picture's aspect)")
        if cam.left is not None and cam.left == cam.right:
            t.fail("right", "left and right must differ")
        if cam.bottom == cam.top:
            t.fail("top", "bottom and top must differ")
    if cam.near == cam.far:
        t.fail("far", "near and far must differ")
    t.finish()
    try:
        cam.view()
    except ValueError as exc:
        t.fail("up" if " up " in str(exc) else "center", str(exc))
    try:
        cam.projection_matrix((1, 1))
    except ValueError as exc:
        t.fail("projection", str(exc))
    return cam


def _read_light(t: _Table, view: np.ndarray, lecture: bool) -> Light:
    if t.has("position") and t.has("direction"):
        t.fail("direction", "give position (x, y, z, w) or direction (x, y, z), not both")
    space = t.choice("space", "eye", ("eye", "world"))
    position: tuple[float, ...]
    if t.has("direction"):
        position = (*t.vec3("direction", (0.0, 0.0, 1.0), nonzero=True), 0.0)
    else:
        p = t.numbers("position", 4)
        position = p if p is not None else Light.position
        if position[3] == 0.0 and not any(position[:3]):
            t.fail("position", "an infinite light (w = 0) needs a direction, got (0, 0, 0, 0)")
    spot_dir = t.vec3("spot_direction", Light.spot_direction, nonzero=True)
    if space == "world":  # glLight after gluLookAt: transformed by the viewing matrix
        position = tuple((view @ np.asarray(position)).tolist())
        spot_dir = tuple((view[:3, :3] @ np.asarray(spot_dir)).tolist())  # type: ignore[assignment]
    if lecture:
        for k in ("ambient", "diffuse", "specular"):
            if t.has(k):
                t.fail(k, "set by [lecture] (I_l is the light's intensity); remove one of them")
    att = t.numbers("attenuation", 3)
    if att is not None:
        if min(att) < 0 or not any(att):
            t.fail("attenuation", "expected (constant, linear, quadratic) >= 0, not all zero, "
                   f"got {list(att)}")
    cutoff = t.number("spot_cutoff", 180.0, lo=0.0, hi=180.0)
    if 90.0 < cutoff < 180.0:
        t.fail("spot_cutoff", f"expected 0 to 90, or 180 for no spotlight, got {cutoff:g}")
    light = Light(
        position=(position[0], position[1], position[2], position[3]),
        ambient=t.color("ambient", Light.ambient), diffuse=t.color("diffuse", Light.diffuse),
        specular=t.color("specular", Light.specular),
        attenuation=(att[0], att[1], att[2]) if att else Light.attenuation,
        spot_direction=spot_dir, spot_cutoff=cutoff,
        spot_exponent=t.number("spot_exponent", 0.0, lo=0.0, hi=128.0))
    t.finish()
    return light


def _read_objects(top: _Table, mesh_table: _Table | None, base: Path, shading: str
                  ) -> tuple[SceneObject, ...]:
    default_mesh: tuple[Mesh, np.ndarray | None] | None = None

    def shared_mesh() -> tuple[Mesh, np.ndarray | None]:
        nonlocal default_mesh
        if default_mesh is None:
            table = mesh_table or _Table(top.file, {}, "[mesh]", SCENE_KEYS["mesh"])
            default_mesh = _read_mesh(table, base)
        return default_mesh

    entries = top.tables("objects", SCENE_KEYS["objects"])
    if not entries:
        mesh, colors = shared_mesh()
        return (SceneObject(mesh.name, mesh, np.identity(4), shading, colors),)
    objects = []
    for i, t in enumerate(entries):
        inline = t.table("mesh", SCENE_KEYS["mesh"], f"{t.where}.mesh")
        mesh, colors = _read_mesh(inline, base) if inline is not None else shared_mesh()
        model = np.identity(4)
        tr = t.numbers("translate", 3)
        if tr is not None:
            model = model @ translate(tr)
        rot = t.numbers("rotate", 4)
        if rot is not None:
            if not any(rot[1:]):
                t.fail("rotate", "expected [angle, x, y, z] with a non-zero axis")
            model = model @ rotate(rot[0], rot[1:])
        if t.has("scale"):
            raw = t.data["scale"]
            sc = (t.number("scale", 1.0),) * 3 if _is_number(raw) else t.numbers("scale", 3)
            assert sc is not None
            if not all(sc):
                t.fail("scale", "a zero scale factor makes the modelview singular (no inverse "
                       "transpose to track)")
            model = model @ scale(sc)
        name = t.string("name") or f"object {i + 1}"
        objects.append(SceneObject(name, mesh, model, t.choice("shading", shading, SHADINGS),
                                   colors))
        t.finish()
    if mesh_table is not None and default_mesh is None:
        mesh_table.fail(None, "every [[objects]] has its own mesh; this table is not used")
    return tuple(objects)


def _attribute_sources(t: _Table | None, layout: Layout) -> dict[int, str | tuple[float, ...]]:
    out: dict[int, str | tuple[float, ...]] = {}
    items: dict[str, Any] = dict(layout.attributes)
    if t is not None:
        items.update(t.data)
        t.used.update(t.data)
    for name, source in items.items():
        try:
            index = attribute_index(name)
        except InputError as exc:
            raise SceneError(f"{t.file if t else ''}: [attributes].{name}: {exc}",
                             f"[attributes].{name}") from None
        if isinstance(source, str):
            if source not in MESH_DATA:
                assert t is not None
                t.fail(name, f"unknown mesh data {source!r}; expected one of "
                       f"{', '.join(MESH_DATA)} or 1 to 4 numbers (a constant value)")
            out[index] = source
        else:
            assert t is not None
            value = t.numbers(name, (1, 2, 3, 4))
            assert value is not None
            out[index] = value
    return out


# --------------------------------------------------------------------------------------------
# the scene file
# --------------------------------------------------------------------------------------------


def _read_program(top: _Table, base: Path) -> tuple[Program, str]:
    from ..asm import parse

    spec = top.string("program")
    if spec is None:
        top.fail("program", "missing: the vertex program's path, relative to the scene file, "
                 f"or builtin:{'|'.join(BUILTIN_PROGRAMS)}")
    if spec.startswith("builtin:"):
        name = spec.removeprefix("builtin:")
        if name not in BUILTIN_PROGRAMS:
            top.fail("program", f"no built-in program {name!r}; built-ins: "
                     + ", ".join(BUILTIN_PROGRAMS))
        return parse(BUILTIN_PROGRAMS[name], spec), spec
    path = base / spec
    try:
        data = path.read_bytes()
    except OSError as exc:
        top.fail("program", f"cannot read {spec!r} ({exc.strerror or exc}; looked for {path})")
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError:
        text = data.decode("latin-1")
    return parse(text, spec), spec


def _read_constants(t: _Table | None, tracked_regs: set[int]) -> dict[int, tuple[float, ...]]:
    out: dict[int, tuple[float, ...]] = {}
    if t is None:
        return out
    for k in list(t.data):
        text = k.strip()
        inner = text[2:-1] if text.startswith("c[") and text.endswith("]") else text
        if not inner.strip().isdigit() or not 0 <= int(inner) <= 95:
            t.fail(k, "expected a register c[0] to c[95] (write \"c[40]\" = [x, y, z, w])")
        index = int(inner)
        if index in tracked_regs:
            t.fail(k, f"c[{index}] is tracking a matrix: TrackMatrixNV forbids changing it "
                   "(INVALID_OPERATION)")
        value = t.numbers(k, (1, 2, 3, 4))
        assert value is not None
        out[index] = value
    return out


def _read_tracks(top: _Table) -> tuple[tuple[int, str, str], ...]:
    def canon(v: str) -> str:
        return v.strip().lower().removeprefix("gl_").removesuffix("_nv")

    out = []
    for t in top.tables("track", SCENE_KEYS["track"]):
        if not t.has("address"):
            t.fail("address", "missing: the first register c[address], a multiple of 4")
        address = t.integer("address", 0, 0, 92)
        if address % 4:
            t.fail("address", f"{address} is not a multiple of 4 (TrackMatrixNV: INVALID_VALUE)")
        matrix = t.raw("matrix")
        if not isinstance(matrix, str) or canon(matrix) not in MATRICES:
            t.fail("matrix", f"expected one of {', '.join(MATRICES)}, got {_describe(matrix)}")
        transform = t.raw("transform") if t.has("transform") else "identity"
        if not isinstance(transform, str) or canon(transform) not in TRANSFORMS:
            t.fail("transform", f"expected one of {', '.join(TRANSFORMS)}, got "
                   f"{_describe(transform)}")
        t.finish()
        out.append((address, canon(matrix), canon(transform)))
    return tuple(out)


def scene_from_dict(data: Mapping[str, Any], name: str = "<scene>",
                    base: str | Path = ".") -> Scene:
    """Check a scene given as a dict (what tomllib reads); relative paths are taken from
    ``base``; ``name`` is the file name messages start with."""
    base = Path(base)
    top = _Table(name, dict(data), "", SCENE_KEYS[""])
    title = top.string("name") or Path(name).stem
    program, program_name = _read_program(top, base)
    layout_name = top.raw("layout")
    if layout_name is None:
        top.fail("layout", f"missing: how the program reads c[]; one of {', '.join(LAYOUTS)}")
    if not isinstance(layout_name, str) or layout_name not in LAYOUTS:
        top.fail("layout", f"unknown layout {layout_name!r}; expected one of "
                 + ", ".join(LAYOUTS))
    layout = LAYOUTS[layout_name]

    render_t = top.table("render", SCENE_KEYS["render"])
    render = RenderSettings()
    if render_t is not None:
        size = render_t.numbers("size", 2)
        if size is not None:
            if not all(float(s).is_integer() and 1 <= s <= 4096 for s in size):
                render_t.fail("size", f"expected [width, height] in pixels, 1 to 4096, got "
                              f"{[float(s) for s in size]}")
            render = dataclasses.replace(render, size=(int(size[0]), int(size[1])))
        samples = render_t.integer("samples", 0, 0, 16)
        if samples & (samples - 1):
            render_t.fail("samples", f"expected 0 (none) or a power of two, got {samples}")
        render = dataclasses.replace(
            render, background=render_t.color("background", render.background),
            shading=render_t.choice("shading", render.shading, SHADINGS),
            provoking_vertex=render_t.choice("provoking_vertex", "last", ("last", "first")),
            cull=render_t.choice("cull", "none", ("none", "back", "front")), samples=samples)
        render_t.finish()

    camera = _read_camera(top.table("camera", SCENE_KEYS["camera"]))
    view = camera.view()

    lecture_t = top.table("lecture", SCENE_KEYS["lecture"])
    lecture = None
    if lecture_t is not None:
        lt = lecture_t
        lecture = LectureTerms(
            k_a=lt.number("k_a", 0.5, lo=0.0), k_d=lt.number("k_d", 0.7, lo=0.0),
            k_s=lt.number("k_s", 0.7, lo=0.0), I_a=lt.number("I_a", 0.5, lo=0.0),
            I_l=lt.number("I_l", 2.0, lo=0.0), n_s=lt.number("n_s", 5.0, lo=0.0, hi=128.0),
            ambient=lt.boolean("ambient", True), diffuse=lt.boolean("diffuse", True),
            specular=lt.boolean("specular", True), attenuation=lt.boolean("attenuation", False))
        lt.finish()
        if top.has("material"):
            top.fail("material", "[lecture] sets the material (k_a, k_d, k_s, n_s); give one "
                     "of [lecture] and [material]")

    if top.has("light") and top.has("lights"):
        top.fail("lights", "give either one [light] or several [[lights]], not both")
    light_tables: list[_Table] = top.tables("lights", SCENE_KEYS["light"])
    single = top.table("light", SCENE_KEYS["light"])
    if single is not None:
        light_tables = [single]
    lights = [_read_light(t, view, lecture is not None) for t in light_tables]
    if not lights:
        lights = [Light()]  # OpenGL's GL_LIGHT0: white, infinite, towards +z
    material_t = top.table("material", SCENE_KEYS["material"])
    material = Material()
    if material_t is not None:
        m = material_t
        material = Material(ambient=m.color("ambient", material.ambient),
                            diffuse=m.color("diffuse", material.diffuse),
                            specular=m.color("specular", material.specular),
                            emission=m.color("emission", material.emission),
                            shininess=m.number("shininess", 0.0, lo=0.0, hi=128.0))
        m.finish()
    model_t = top.table("light_model", SCENE_KEYS["light_model"])
    light_model = LightModel()
    if model_t is not None:
        if lecture is not None and model_t.has("ambient"):
            model_t.fail("ambient", "set by [lecture] (I_a); remove one of them")
        light_model = LightModel(ambient=model_t.color("ambient", light_model.ambient),
                                 local_viewer=model_t.boolean("local_viewer", False),
                                 two_sided=model_t.boolean("two_sided", False),
                                 normalize=model_t.boolean("normalize", True))
        model_t.finish()
    if lecture is not None:
        if len(lights) != 1:
            top.fail("lights", "[lecture] describes one light; give one [light]")
        if lecture.attenuation and lights[0].infinite:
            assert lecture_t is not None
            lecture_t.fail("attenuation", "attenuation = true (1/d^2) needs a point light: "
                           "give [light].position with w = 1")
        if lecture.attenuation and light_tables and light_tables[0].has("attenuation"):
            light_tables[0].fail("attenuation", "set by [lecture].attenuation; remove one")
        light, material, lm = lecture.apply(lights[0])
        lights = [light]
        light_model = dataclasses.replace(light_model, ambient=lm.ambient)

    mesh_t = top.table("mesh", SCENE_KEYS["mesh"])
    objects = _read_objects(top, mesh_t, base, render.shading)
    attributes = _attribute_sources(top.table("attributes", ()), layout)

    tracks = _read_tracks(top)
    tracked_regs = {a + i for a, _, _ in (*layout.tracks, *tracks) for i in range(4)}
    constants = _read_constants(top.table("constants", ()), tracked_regs)

    written = set(usage(program).outputs)
    if "NV_position_invariant" in program.options:
        written.add("HPOS")  # the fixed-function transform places the vertex
    if top.has("outputs"):
        raw = top.raw("outputs")
        if not isinstance(raw, list) or not all(isinstance(o, str) for o in raw) or not raw:
            top.fail("outputs", f"expected a list of output names like [\"HPOS\", \"COL0\"], "
                     f"got {_describe(raw)}")
        outputs = []
        for o in raw:
            key = o.strip().removeprefix("o[").removesuffix("]").upper()
            if key not in OUTPUT_INDEX:
                top.fail("outputs", f"unknown output {o!r}; outputs are {', '.join(OUTPUT_INDEX)}")
            outputs.append(key)
        outputs = list(dict.fromkeys(outputs))
    else:
        outputs = [o for o in layout.outputs if o in written or o == "HPOS"]
        if light_model.two_sided:
            outputs.append("BFC0")
    if light_model.two_sided and "BFC0" not in written:
        assert model_t is not None
        model_t.fail("two_sided", f"{program_name} never writes o[BFC0], the colour two-sided "
                     "lighting gives back faces")
    for o in outputs:
        if o not in written:
            top.fail("outputs", f"the program never writes o[{o}]"
                     + (" (two-sided lighting colours back faces with o[BFC0])"
                        if o == "BFC0" else ""))
    if "HPOS" not in outputs:
        top.fail("outputs", "a picture needs o[HPOS] (the clip-space position)")
    if light_model.two_sided and "BFC0" not in outputs:
        top.fail("outputs", "[light_model].two_sided colours back faces with o[BFC0]: add it")

    u = usage(program)
    if not u.relative:
        given = layout.provides | tracked_regs | set(constants)
        missing = [i for i in u.params if i not in given]
        if missing:
            top.fail("program", f"{program_name} reads "
                     + ", ".join(f"c[{i}]" for i in missing)
                     + f", which layout {layout.name!r} does not set; give "
                     + ("it" if len(missing) == 1 else "them")
                     + " under [constants] or [[track]]")
    for index in u.attributes:
        if index not in attributes:
            name = ATTRIB_CANONICAL.get(index, str(index))
            top.fail("attributes", f"{program_name} reads v[{name}], which nothing feeds; "
                     f"add {name} = \"position\" | \"normal\" | \"color\" | [x, y, z, w]")
    top.finish()
    scene = Scene(name=title, program=program, program_name=program_name, layout=layout,
                  attributes=attributes, objects=objects, camera=camera, lights=tuple(lights),
                  material=material, light_model=light_model, outputs=tuple(outputs),
                  render=render, tracks=tracks, extra_constants=constants, source=name)
    for obj in objects:  # what the layout cannot express is a mistake in the file, said now
        scene.constants(obj)
        if any(scene.attributes.get(i) == "color" for i in u.attributes) and obj.colors is None:
            top.fail("attributes", f"'color' feeds a register, but the mesh of {obj.name!r} "
                     "has no vertex colours")
    return scene


def loads_scene(text: str, name: str = "<scene>", base: str | Path = ".") -> Scene:
    """Read a scene from TOML text."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise SceneError(f"{name}: not valid TOML: {exc}") from None
    return scene_from_dict(data, name, base)


def load_scene(path: str | Path) -> Scene:
    """Read and check the scene file at ``path`` (messages name it as given). A bare name that
    is no file here but one of the example scenes (``lecture``, ``sphere_shading.toml``) is
    that scene."""
    p = Path(path)
    if not p.exists() and p.parent == Path("."):
        builtin = SCENES / (p.name if p.suffix == ".toml" else f"{p.name}.toml")
        if builtin.is_file():
            p = builtin
    try:
        text = p.read_bytes().decode("utf-8")
    except OSError as exc:
        raise SceneError(f"{path}: cannot read: {exc.strerror or exc}") from None
    except UnicodeDecodeError as exc:
        raise SceneError(f"{path}: not UTF-8 text (TOML is UTF-8): {exc}") from None
    return loads_scene(text, str(path), p.parent)
