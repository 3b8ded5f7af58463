"""Scene files: a TOML description of what a vertex program is run over and how its parameters
are set, read into a checked `Scene`.

A scene names the program (a path relative to the scene file, or ``builtin:gl_light``), the
layout its c[] follow (`vpasm.scene.layouts.LAYOUTS`), the mesh and which mesh data feeds which
v[] register, the camera (look-at with a perspective or orthographic projection; the layout
tracks the matrices into c[] with TrackMatrixNV semantics), the lights and the material in
OpenGL's terms or the lecture's k_a, k_d, k_s, I_a, I_l, n_s, optional extra tracked matrices
and constants, the outputs it consumes (only those are computed) and how to draw it. Several
``[[objects]]`` may place copies of the mesh with their own modelling transform and shading,
as the SphereShading demo's glTranslatef calls do; each gets its own tracked matrices.

Reading is in two passes. First one reader per table, each against its declared keys
(`TABLES`: name, converter, doc, default; `vpasm.scene.tables`), knowing nothing of the other
tables; then the rules between tables (the lecture's terms against [light] and [material],
outputs and registers against the program, objects against [mesh]) in a pass of their own.

Every mistake is one `SceneError` naming the file and the key
(``scene.toml: [light].direction: expected 3 numbers, got 2``); unknown keys are mistakes too.
See `TABLES` (or `SCENE_KEYS`, derived from it) for the keys, examples/scenes/*.toml for
examples.
"""

from __future__ import annotations

import dataclasses
import tomllib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Final, Protocol

import numpy as np

from .._io import shipped
from ..asm import parse
from ..asm.analysis import usage
from ..asm.errors import InputError
from ..asm.ir import Program
from ..asm.isa import ATTRIB_CANONICAL, OUTPUT_INDEX
from ..sim.runtime import attribute_index
from . import meshes as _meshes
from .layouts import BUILTIN_PROGRAMS, LAYOUTS, Layout, LayoutContext, LayoutError, tracked
from .meshes import Mesh
from .tables import (
    BOOLEAN,
    COLOR,
    STRING,
    Convert,
    Key,
    SceneError,
    Spec,
    Table,
    choice,
    describe,
    integer,
    is_number,
    number,
    numbers,
    table,
    tables,
    vec3,
)
from .terms import Camera, LectureTerms, Light, LightModel, Material, Vec4
from .transforms import TRANSFORMS, look_at, ortho, perspective, rotate, scale, translate

#: The example scenes (examples/scenes/*.toml; shipped in the package too).
SCENES: Final = shipped("examples", "scenes")

__all__ = [
    "MAX_PICTURE_SIDE",
    "SCENES",
    "SCENE_KEYS",
    "TABLES",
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

    def run(self, obj: SceneObject, backend: str = "simd", numerics: str | None = None,
            outputs: Sequence[str] | None = None) -> dict[str, np.ndarray]:
        """Run the program over ``obj``'s vertices; only ``outputs`` (default: the scene's)
        are computed."""
        from ..sim import policies
        from ..sim.backends import full_attribute
        from ..sim.numerics import get as numerics_policy
        from ..sim.runtime import fill_attribute, run

        numerics = numerics or policies.default()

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
# the tables and their keys: each key declared once
# --------------------------------------------------------------------------------------------

#: The largest side of a picture in pixels: [render].size, ``vpasm render --size`` and what
#: `vpasm.scene.render.rasterize` draws (an 8192 x 8192 RGBA picture is 256 MiB).
MAX_PICTURE_SIDE: Final = 8192

_POSITIVE: Final = number(above=0.0)
_SUBDIVISIONS: Final = integer(1, 4096)


def _size(t: Table, k: str, v: Any) -> tuple[int, int]:
    w, h = numbers(2)(t, k, v)
    if not all(s.is_integer() and 1 <= s <= MAX_PICTURE_SIDE for s in (w, h)):
        t.fail(k, f"expected [width, height] in pixels, 1 to {MAX_PICTURE_SIDE}, got "
               f"{[w, h]}")
    return int(w), int(h)


def _samples(t: Table, k: str, v: Any) -> int:
    n: int = integer(0, 16)(t, k, v)
    if n & (n - 1):
        t.fail(k, f"expected 0 (none) or a power of two, got {n}")
    return n


def _position(t: Table, k: str, v: Any) -> tuple[float, ...]:
    p: tuple[float, ...] = numbers(4)(t, k, v)
    if p[3] == 0.0 and not any(p[:3]):
        t.fail(k, "an infinite light (w = 0) needs a direction, got (0, 0, 0, 0)")
    return p


def _attenuation(t: Table, k: str, v: Any) -> tuple[float, ...]:
    att: tuple[float, ...] = numbers(3)(t, k, v)
    if min(att) < 0 or not any(att):
        t.fail(k, f"expected (constant, linear, quadratic) >= 0, not all zero, got {list(att)}")
    return att


def _cutoff(t: Table, k: str, v: Any) -> float:
    cutoff: float = number(0.0, 180.0)(t, k, v)
    if 90.0 < cutoff < 180.0:
        t.fail(k, f"expected 0 to 90, or 180 for no spotlight, got {cutoff:g}")
    return cutoff


def _rotation(t: Table, k: str, v: Any) -> tuple[float, ...]:
    rot: tuple[float, ...] = numbers(4)(t, k, v)
    if not any(rot[1:]):
        t.fail(k, "expected [angle, x, y, z] with a non-zero axis")
    return rot


def _scale(t: Table, k: str, v: Any) -> tuple[float, ...]:
    factors: tuple[float, ...] = (number()(t, k, v),) * 3 if is_number(v) else numbers(3)(t, k, v)
    if not all(factors):
        t.fail(k, "a zero scale factor makes the modelview singular (no inverse transpose to "
               "track)")
    return factors


def _gl_name(names: Sequence[str]) -> Convert:
    """One of ``names``, spelled as is or as the GL enum (``MODELVIEW``, ``GL_INVERSE_NV``)."""

    def convert(t: Table, k: str, v: Any) -> str:
        canon = v.strip().lower().removeprefix("gl_").removesuffix("_nv") if isinstance(
            v, str) else None
        if canon not in names:
            t.fail(k, f"expected one of {', '.join(names)}, got {describe(v)}")
        return canon

    return convert


def _address(t: Table, k: str, v: Any) -> int:
    address: int = integer(0, 92)(t, k, v)
    if address % 4:
        t.fail(k, f"{address} is not a multiple of 4 (TrackMatrixNV: INVALID_VALUE)")
    return address


def _layout(t: Table, k: str, v: Any) -> Layout:
    if not isinstance(v, str) or v not in LAYOUTS:
        t.fail(k, f"unknown layout {v!r}; expected one of " + ", ".join(LAYOUTS))
    return LAYOUTS[v]


def _outputs(t: Table, k: str, v: Any) -> tuple[str, ...]:
    if not isinstance(v, list) or not v or not all(isinstance(o, str) for o in v):
        t.fail(k, f"expected a list of output names like [\"HPOS\", \"COL0\"], got {describe(v)}")
    names = []
    for o in v:
        name = o.strip().removeprefix("o[").removesuffix("]").upper()
        if name not in OUTPUT_INDEX:
            t.fail(k, f"unknown output {o!r}; outputs are {', '.join(OUTPUT_INDEX)}")
        names.append(name)
    return tuple(dict.fromkeys(names))


#: Each mesh kind and its parameters with the scene file's defaults.
MESH_KINDS: Final[dict[str, tuple[Key, ...]]] = {
    "tetra_sphere": (
        Key("depth", integer(0, _meshes.MAX_TETRA_DEPTH), "times the tetrahedron is subdivided "
            "(4^depth * 12 vertices)", 4),),
    "uv_sphere": (
        Key("stacks", _SUBDIVISIONS, "bands from pole to pole", 16),
        Key("slices", _SUBDIVISIONS, "segments around the axis", 32),
        Key("radius", _POSITIVE, "radius", 1.0)),
    "grid": (
        Key("nx", _SUBDIVISIONS, "cells along x", 8),
        Key("ny", _SUBDIVISIONS, "cells along y", 8),
        Key("size", _POSITIVE, "side of the square patch of z = 0", 2.0)),
    "torus": (
        Key("R", _POSITIVE, "radius of the ring", 1.0),
        Key("r", _POSITIVE, "radius of the tube (below R)", 0.25),
        Key("nu", _SUBDIVISIONS, "segments around the ring", 32),
        Key("nv", _SUBDIVISIONS, "segments around the tube", 16)),
    "file": (),
}
_MESH_PARAMETERS: Final = tuple(k for keys in MESH_KINDS.values() for k in keys)

MESH: Final = Spec((
    Key("kind", choice(*MESH_KINDS), "what the mesh is", "tetra_sphere"),
    *_MESH_PARAMETERS,
    Key("path", STRING, "the OBJ, PLY, STL or OFF file of kind = \"file\", relative to the "
        "scene file"),
    Key("normals", choice("smooth", "face"), "vertex normals as made or read, or each "
        "triangle's own (vertices not shared)", "smooth"),
))

CAMERA: Final = Spec((
    Key("eye", vec3(), "where the eye is (gluLookAt)"),
    Key("center", vec3(), "the point looked at"),
    Key("up", vec3(nonzero=True), "the up direction"),
    Key("projection", choice("perspective", "ortho"), "gluPerspective or glOrtho"),
    Key("fovy", number(above=0.0, hi=179.9), "vertical field of view in degrees (perspective)"),
    Key("aspect", _POSITIVE, "width over height (default: the picture's)"),
    Key("near", number(), "near plane distance (ortho default -10)"),
    Key("far", number(), "far plane distance (ortho default 10)"),
    Key("left", number(), "left clipping plane (ortho; with right)"),
    Key("right", number(), "right clipping plane (ortho; with left)"),
    Key("bottom", number(), "bottom clipping plane (ortho)"),
    Key("top", number(), "top clipping plane (ortho)"),
))
_ORTHO_DEPTH: Final = {"near": -10.0, "far": 10.0}  # an ortho camera's default depth range

LIGHT: Final = Spec((
    Key("position", _position, "homogeneous position (x, y, z, w); w = 0: infinite"),
    Key("direction", vec3(nonzero=True), "direction towards an infinite light (x, y, z)"),
    Key("space", choice("eye", "world"), "eye space as given, or world space (transformed "
        "by the view, as glLight after gluLookAt)"),
    Key("ambient", COLOR, "the light's ambient colour"),
    Key("diffuse", COLOR, "the light's diffuse colour"),
    Key("specular", COLOR, "the light's specular colour"),
    Key("attenuation", _attenuation, "(constant, linear, quadratic): 1 / (a + b d + c d^2)"),
    Key("spot_direction", vec3(nonzero=True), "the spotlight's axis"),
    Key("spot_cutoff", _cutoff, "the spotlight's half angle in degrees, 0 to 90; 180: none"),
    Key("spot_exponent", number(0.0, 128.0), "the spotlight's falloff, 0 to 128"),
))

MATERIAL: Final = Spec((
    Key("ambient", COLOR, "ambient reflectance"),
    Key("diffuse", COLOR, "diffuse reflectance (its alpha is the lit colour's)"),
    Key("specular", COLOR, "specular reflectance"),
    Key("emission", COLOR, "emitted colour"),
    Key("shininess", number(0.0, 128.0), "specular exponent, 0 to 128"),
))

LECTURE: Final = Spec((
    Key("k_a", number(lo=0.0), "the material's ambient coefficient"),
    Key("k_d", number(lo=0.0), "the material's diffuse coefficient"),
    Key("k_s", number(lo=0.0), "the material's specular coefficient"),
    Key("I_a", number(lo=0.0), "the ambient light's intensity"),
    Key("I_l", number(lo=0.0), "the light's intensity"),
    Key("n_s", number(0.0, 128.0), "the specular exponent, 0 to 128"),
    Key("ambient", BOOLEAN, "the applet's 'enable ambient'"),
    Key("diffuse", BOOLEAN, "the applet's 'enable diffuse'"),
    Key("specular", BOOLEAN, "the applet's 'enable specular'"),
    Key("attenuation", BOOLEAN, "1/d^2 light attenuation (a point light)"),
))

LIGHT_MODEL: Final = Spec((
    Key("ambient", COLOR, "the global ambient light"),
    Key("local_viewer", BOOLEAN, "specular highlights seen from the eye, not from +z"),
    Key("two_sided", BOOLEAN, "back faces lit with the normal reversed (o[BFC0])"),
    Key("normalize", BOOLEAN, "normals renormalised after the transform (GL_NORMALIZE)"),
))

RENDER: Final = Spec((
    Key("size", _size, "[width, height] in pixels"),
    Key("background", COLOR, "the clear colour"),
    Key("shading", choice(*SHADINGS), "every object's default shading"),
    Key("provoking_vertex", choice("last", "first"), "whose colour a flat triangle takes"),
    Key("cull", choice("none", "back", "front"), "which faces are not drawn"),
    Key("samples", _samples, "multisampling: 0 (none) or a power of two up to 16"),
))

OBJECT: Final = Spec((
    Key("name", STRING, "what messages call it (default: object N)"),
    Key("mesh", table(MESH), "its own mesh (default: the scene's [mesh])"),
    Key("translate", numbers(3), "glTranslatef(x, y, z)"),
    Key("rotate", _rotation, "glRotatef(angle, x, y, z), after the translation"),
    Key("scale", _scale, "glScalef: one factor or (x, y, z), after the rotation"),
    Key("shading", choice(*SHADINGS), "smooth, flat or wire (default: [render].shading)"),
))

TRACK: Final = Spec((
    Key("address", _address, "the first of its four registers c[address]",
        missing="the first register c[address], a multiple of 4"),
    Key("matrix", _gl_name(MATRICES), "the matrix tracked",
        missing=f"the matrix tracked, one of {', '.join(MATRICES)}"),
    Key("transform", _gl_name(TRANSFORMS), "how it is transformed", "identity"),
))

TOP: Final = Spec((
    Key("name", STRING, "the scene's title (default: the file name)"),
    Key("program", STRING, "the vertex program", missing="the vertex program's path, relative "
        f"to the scene file, or builtin:{'|'.join(BUILTIN_PROGRAMS)}"),
    Key("layout", _layout, "how the program reads c[]",
        missing=f"how the program reads c[]; one of {', '.join(LAYOUTS)}"),
    Key("outputs", _outputs, "the outputs the scene consumes (only those are computed)"),
    Key("mesh", table(MESH), "the mesh"),
    Key("attributes", table(None), "v[] name = mesh data (position, normal, color) or 1 to 4 "
        "numbers"),
    Key("camera", table(CAMERA), "the viewpoint"),
    Key("light", table(LIGHT), "the light"),
    Key("lights", tables(LIGHT), "several lights"),
    Key("material", table(MATERIAL), "the material in OpenGL's terms"),
    Key("lecture", table(LECTURE), "the light and material in the lecture applet's terms"),
    Key("light_model", table(LIGHT_MODEL), "glLightModel"),
    Key("render", table(RENDER), "how the picture is drawn"),
    Key("objects", tables(OBJECT), "placed copies of the mesh"),
    Key("track", tables(TRACK), "more tracked matrices (TrackMatrixNV)"),
    Key("constants", table(None), "\"c[N]\" = 1 to 4 numbers"),
))

#: Every table of a scene file and its keys ("" is the top level; "objects", "track" and
#: "lights" are arrays of tables).
TABLES: Final[dict[str, Spec]] = {
    "": TOP, "mesh": MESH, "camera": CAMERA, "light": LIGHT, "material": MATERIAL,
    "lecture": LECTURE, "light_model": LIGHT_MODEL, "render": RENDER, "objects": OBJECT,
    "track": TRACK,
}

#: Every key a scene file may hold, per table (for messages and the documentation).
SCENE_KEYS: Final[dict[str, tuple[str, ...]]] = {n: spec.names for n, spec in TABLES.items()}


# --------------------------------------------------------------------------------------------
# pass 1: one reader per table, each on its own
# --------------------------------------------------------------------------------------------


def _read_program(top: Table, spec: str, base: Path) -> tuple[Program, str]:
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
    program = parse(text, spec)
    if program.is_state_program:
        # NV_vertex_program: ExecuteProgramNV runs a state program once, on c[] alone; it
        # has no vertex to read or o[] to write, so it cannot be what draws a scene.
        top.fail("program", f"{spec} is a vertex state program (!!VSP1.0), which runs once to "
                 "update c[] (ExecuteProgramNV), not per vertex: a state program cannot be a "
                 "scene's program; give a !!VP1.0 or !!VP1.1 program")
    return program, spec


def _read_camera(t: Table) -> SceneCamera:
    given = t.read(CAMERA.keys)
    ortho = given.get("projection") == "ortho"
    if ortho:
        given = {**_ORTHO_DEPTH, **given}
    cam = SceneCamera(**given)
    if not ortho:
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
    try:
        cam.view()
    except ValueError as exc:
        t.fail("up" if " up " in str(exc) else "center", str(exc))
    try:
        cam.projection_matrix((1, 1))
    except ValueError as exc:
        t.fail("projection", str(exc))
    return cam


def _read_light(t: Table) -> tuple[Light, str]:
    """The light as given and the space it is given in (``eye`` or ``world``)."""
    if t.has("position") and t.has("direction"):
        t.fail("direction", "give position (x, y, z, w) or direction (x, y, z), not both")
    given = t.read(LIGHT.keys)
    space = given.pop("space", "eye")
    if "direction" in given:
        given["position"] = (*given.pop("direction"), 0.0)
    return Light(**given), space


def _read_mesh(t: Table, base: Path) -> tuple[Mesh, np.ndarray | None]:
    """The mesh and its per-vertex RGBA colours (a mesh file's, if it has them)."""
    kind = t.get(MESH["kind"])
    params = MESH_KINDS[kind]
    own = [k.name for k in params]
    for key in _MESH_PARAMETERS:
        if t.has(key.name) and key.name not in own:
            t.fail(key.name, f"not a parameter of mesh kind {kind!r}"
                   + (f" (its parameters: {', '.join(own)})" if own else ""))
    if kind != "file" and t.has("path"):
        t.fail("path", f"only for kind = \"file\", not {kind!r}")
    normals = t.get(MESH["normals"])
    colors: np.ndarray | None = None
    if kind == "file":
        if not t.has("path"):
            t.fail(None, "kind = \"file\" needs path = \"mesh.obj\" (OBJ, PLY, STL, OFF)")
        mesh, colors = _read_mesh_file(t, base, t.get(MESH["path"]))
    else:
        try:
            mesh = getattr(_meshes, kind)(**t.read(params))
        except (TypeError, ValueError) as exc:
            t.fail(None, str(exc))
    if normals == "face":
        if colors is not None:
            colors = colors[mesh.indices.reshape(-1)]
        mesh = _meshes.flat(mesh)
    return mesh, colors


def _read_mesh_file(t: Table, base: Path, given: str) -> tuple[Mesh, np.ndarray | None]:
    path = base / given
    if not path.exists():
        t.fail("path", f"no such file {given!r} (looked for {path})")
    try:
        return _meshes.read_mesh_file(path, repr(given))
    except _meshes.MeshFileError as exc:
        t.fail("path", str(exc))


@dataclass(frozen=True)
class _Placement:
    """One [[objects]] entry as read: what it leaves out comes from other tables."""

    name: str | None
    mesh: tuple[Mesh, np.ndarray | None] | None
    model: np.ndarray
    shading: str | None


def _read_object(t: Table, base: Path) -> _Placement:
    given = t.read(OBJECT.keys)
    mesh = _read_mesh(given["mesh"], base) if "mesh" in given else None
    model = np.identity(4)
    if "translate" in given:
        model = model @ translate(given["translate"])
    if "rotate" in given:
        model = model @ rotate(given["rotate"][0], given["rotate"][1:])
    if "scale" in given:
        model = model @ scale(given["scale"])
    return _Placement(given.get("name"), mesh, model, given.get("shading"))


_CONSTANT_VALUE: Final = numbers(1, 2, 3, 4)


def _read_attributes(t: Table) -> dict[int, str | tuple[float, ...]]:
    out: dict[int, str | tuple[float, ...]] = {}
    for name, source in t.data.items():
        try:
            index = attribute_index(name)
        except InputError as exc:
            t.fail(name, str(exc))
        if isinstance(source, str):
            if source not in MESH_DATA:
                t.fail(name, f"unknown mesh data {source!r}; expected one of "
                       f"{', '.join(MESH_DATA)} or 1 to 4 numbers (a constant value)")
            out[index] = source
        else:
            out[index] = _CONSTANT_VALUE(t, name, source)
    return out


def _read_constants(t: Table) -> list[tuple[str, int, tuple[float, ...]]]:
    """(key, register, value) per entry of [constants]."""
    out = []
    for k, v in t.data.items():
        text = k.strip()
        inner = (text[2:-1] if text.startswith("c[") and text.endswith("]") else text).strip()
        # ASCII digits only: str.isdigit() also takes other scripts' digits ("c[٠]").
        if not (inner.isascii() and inner.isdigit()) or not 0 <= int(inner) <= 95:
            t.fail(k, "expected a register c[0] to c[95] (write \"c[40]\" = [x, y, z, w])")
        out.append((k, int(inner), _CONSTANT_VALUE(t, k, v)))
    return out


def _read_track(t: Table) -> tuple[int, str, str]:
    given = t.read(TRACK.keys)
    return given["address"], given["matrix"], given["transform"]


@dataclass(frozen=True)
class _Read:
    """Pass 1's result: every table read on its own, and the tables (for pass 2's messages)."""

    top: Table
    given: dict[str, Any]  # the top level's checked values and sub-tables
    program: Program
    program_name: str
    layout: Layout
    render: RenderSettings
    camera: SceneCamera
    lecture: LectureTerms | None
    light_tables: tuple[Table, ...]
    lights: tuple[tuple[Light, str], ...]
    material: Material
    light_model: LightModel
    mesh: tuple[Mesh, np.ndarray | None] | None
    objects: tuple[_Placement, ...]
    attributes: dict[int, str | tuple[float, ...]]
    tracks: tuple[tuple[int, str, str], ...]
    constants: tuple[tuple[str, int, tuple[float, ...]], ...]


def _read_tables(top: Table, base: Path) -> _Read:
    # The program first: a scene is about it, and what else is wrong may follow from it.
    program, program_name = _read_program(top, top.get(TOP["program"]), base)
    given = top.read(TOP.keys)
    render = RenderSettings(**given["render"].read(RENDER.keys)) if "render" in given \
        else RenderSettings()
    camera = _read_camera(given.get("camera") or Table(top.file, {}, "[camera]", CAMERA))
    lecture = LectureTerms(**given["lecture"].read(LECTURE.keys)) if "lecture" in given \
        else None
    light_tables = (*([given["light"]] if "light" in given else ()), *given.get("lights", ()))
    material = Material(**given["material"].read(MATERIAL.keys)) if "material" in given \
        else Material()
    light_model = LightModel(**given["light_model"].read(LIGHT_MODEL.keys)) \
        if "light_model" in given else LightModel()
    return _Read(
        top=top, given=given, program=program, program_name=program_name,
        layout=given["layout"], render=render, camera=camera, lecture=lecture,
        light_tables=light_tables, lights=tuple(_read_light(t) for t in light_tables),
        material=material, light_model=light_model,
        mesh=_read_mesh(given["mesh"], base) if "mesh" in given else None,
        objects=tuple(_read_object(t, base) for t in given.get("objects", ())),
        attributes=_read_attributes(given["attributes"]) if "attributes" in given else {},
        tracks=tuple(_read_track(t) for t in given.get("track", ())),
        constants=tuple(_read_constants(given["constants"])) if "constants" in given else ())


# --------------------------------------------------------------------------------------------
# pass 2: the rules between tables
# --------------------------------------------------------------------------------------------


def _lighting(r: _Read) -> tuple[tuple[Light, ...], Material, LightModel]:
    """The eye-space lights, the material and the light model, with [lecture]'s terms in
    OpenGL's where it is given (it then owns the light's colours and the material)."""
    if "light" in r.given and "lights" in r.given:
        r.top.fail("lights", "give either one [light] or several [[lights]], not both")
    view = r.camera.view()
    lights = [Light()]  # none given: OpenGL's GL_LIGHT0, white, infinite, towards +z
    if r.lights:
        lights = [dataclasses.replace(  # glLight after gluLookAt: transformed by the view
            light, position=tuple((view @ np.asarray(light.position)).tolist()),
            spot_direction=tuple((view[:3, :3] @ np.asarray(light.spot_direction)).tolist()))
            if space == "world" else light for light, space in r.lights]
    if r.lecture is None:
        return tuple(lights), r.material, r.light_model
    lecture_t: Table = r.given["lecture"]
    if "material" in r.given:
        r.top.fail("material", "[lecture] sets the material (k_a, k_d, k_s, n_s); give one of "
                   "[lecture] and [material]")
    for t in r.light_tables:
        for k in ("ambient", "diffuse", "specular"):
            if t.has(k):
                t.fail(k, "set by [lecture] (I_l is the light's intensity); remove one of them")
    model_t = r.given.get("light_model")
    if model_t is not None and model_t.has("ambient"):
        model_t.fail("ambient", "set by [lecture] (I_a); remove one of them")
    if len(lights) != 1:
        r.top.fail("lights", "[lecture] describes one light; give one [light]")
    if r.lecture.attenuation and lights[0].infinite:
        lecture_t.fail("attenuation", "attenuation = true (1/d^2) needs a point light: give "
                       "[light].position with w = 1")
    if r.lecture.attenuation and r.light_tables and r.light_tables[0].has("attenuation"):
        r.light_tables[0].fail("attenuation", "set by [lecture].attenuation; remove one")
    light, material, model = r.lecture.apply(lights[0])
    return (light,), material, dataclasses.replace(r.light_model, ambient=model.ambient)


def _objects(r: _Read) -> tuple[SceneObject, ...]:
    """Each [[objects]] entry with the scene's [mesh] and [render].shading where it has none
    of its own; no [[objects]]: the mesh once, unmoved."""
    shared = r.mesh
    if r.mesh is not None and r.objects and all(p.mesh is not None for p in r.objects):
        r.given["mesh"].fail(None, "every [[objects]] has its own mesh; this table is not used")
    if shared is None and (not r.objects or any(p.mesh is None for p in r.objects)):
        shared = _read_mesh(Table(r.top.file, {}, "[mesh]", MESH), Path("."))
    if not r.objects:
        assert shared is not None
        mesh, colors = shared
        return (SceneObject(mesh.name, mesh, np.identity(4), r.render.shading, colors),)
    objects = []
    for i, p in enumerate(r.objects):
        mesh_and_colors = p.mesh or shared
        assert mesh_and_colors is not None
        mesh, colors = mesh_and_colors
        objects.append(SceneObject(p.name or f"object {i + 1}", mesh, p.model,
                                   p.shading or r.render.shading, colors))
    return tuple(objects)


def _outputs_of(r: _Read, light_model: LightModel) -> tuple[str, ...]:
    """The outputs the scene consumes: [outputs], else the layout's that the program writes
    (and o[BFC0] with two-sided lighting); every one must be written, o[HPOS] among them."""
    written = set(usage(r.program).outputs)
    if r.program.position_invariant:
        written.add("HPOS")  # the fixed-function transform places the vertex
    if "outputs" in r.given:
        outputs = list(r.given["outputs"])
    else:
        outputs = [o for o in r.layout.outputs if o in written or o == "HPOS"]
        if light_model.two_sided:
            outputs.append("BFC0")
    if light_model.two_sided and "BFC0" not in written:
        r.given["light_model"].fail("two_sided", f"{r.program_name} never writes o[BFC0], the "
                                    "colour two-sided lighting gives back faces")
    for o in outputs:
        if o not in written:
            r.top.fail("outputs", f"the program never writes o[{o}]"
                       + (" (two-sided lighting colours back faces with o[BFC0])"
                          if o == "BFC0" else ""))
    if "HPOS" not in outputs:
        r.top.fail("outputs", "a picture needs o[HPOS] (the clip-space position)")
    if light_model.two_sided and "BFC0" not in outputs:
        r.top.fail("outputs", "[light_model].two_sided colours back faces with o[BFC0]: add it")
    return tuple(outputs)


def _registers(r: _Read) -> tuple[dict[int, str | tuple[float, ...]],
                                  dict[int, tuple[float, ...]]]:
    """The v[] sources (the layout's, then [attributes]) and [constants] by register, checked
    against the tracked matrices and against what the program reads."""
    attributes = {attribute_index(n): s for n, s in r.layout.attributes.items()}
    attributes.update(r.attributes)
    tracked_regs = {a + i for a, _, _ in (*r.layout.tracks, *r.tracks) for i in range(4)}
    for key, index, _ in r.constants:
        if index in tracked_regs:
            r.given["constants"].fail(key, f"c[{index}] is tracking a matrix: TrackMatrixNV "
                                      "forbids changing it (INVALID_OPERATION)")
    constants = {index: value for _, index, value in r.constants}
    u = usage(r.program)
    if not u.relative:
        given = r.layout.provides | tracked_regs | set(constants)
        missing = [i for i in u.params if i not in given]
        if missing:
            r.top.fail("program", f"{r.program_name} reads "
                       + ", ".join(f"c[{i}]" for i in missing)
                       + f", which layout {r.layout.name!r} does not set; give "
                       + ("it" if len(missing) == 1 else "them")
                       + " under [constants] or [[track]]")
    for index in u.attributes:
        if index not in attributes:
            name = ATTRIB_CANONICAL.get(index, str(index))
            r.top.fail("attributes", f"{r.program_name} reads v[{name}], which nothing feeds; "
                       f"add {name} = \"position\" | \"normal\" | \"color\" | [x, y, z, w]")
    return attributes, constants


def _normalize_rule(r: _Read, light_model: LightModel, objects: Sequence[SceneObject]
                    ) -> None:
    """[light_model].normalize = true where the layout's program never renormalizes is a
    request it cannot follow once a modelview scales normals: said here, not left to a
    validation to find."""
    model_t = r.given.get("light_model")
    if (r.layout.follows_normalize or not light_model.normalize or model_t is None
            or not model_t.has("normalize")):
        return
    view = r.camera.view()
    for obj in objects:
        normal_matrix = np.linalg.inv(view @ obj.model).T[:3, :3]
        if not np.allclose(normal_matrix.T @ normal_matrix, np.identity(3), atol=1e-9):
            model_t.fail("normalize", f"layout {r.layout.name!r} lights the transformed normal "
                         f"as it is (its programs never renormalize), and the modelview of "
                         f"{obj.name!r} scales normals: give normalize = false (what the "
                         "program computes) or a program and layout that renormalize "
                         "(builtin:gl_light)")


def scene_from_dict(data: Mapping[str, Any], name: str = "<scene>",
                    base: str | Path = ".") -> Scene:
    """Check a scene given as a dict (what tomllib reads); relative paths are taken from
    ``base``; ``name`` is the file name messages start with."""
    top = Table(name, dict(data), "", TOP)
    r = _read_tables(top, Path(base))
    lights, material, light_model = _lighting(r)
    objects = _objects(r)
    outputs = _outputs_of(r, light_model)
    attributes, constants = _registers(r)
    _normalize_rule(r, light_model, objects)
    scene = Scene(name=r.given.get("name") or Path(name).stem, program=r.program,
                  program_name=r.program_name, layout=r.layout, attributes=attributes,
                  objects=objects, camera=r.camera, lights=lights, material=material,
                  light_model=light_model, outputs=outputs, render=r.render, tracks=r.tracks,
                  extra_constants=constants, source=name)
    reads_color = any(attributes.get(i) == "color" for i in usage(r.program).attributes)
    for obj in objects:  # what the layout cannot express is a mistake in the file, said now
        scene.constants(obj)
        if reads_color and obj.colors is None:
            top.fail("attributes", f"'color' feeds a register, but the mesh of {obj.name!r} "
                     "has no vertex colours")
    return scene


def loads_scene(text: str, name: str = "<scene>", base: str | Path = ".") -> Scene:
    """Read a scene from TOML text (a leading UTF-8 byte order mark, which editors on Windows
    write and tomllib refuses, is skipped)."""
    try:
        data = tomllib.loads(text.removeprefix("\ufeff"))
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
