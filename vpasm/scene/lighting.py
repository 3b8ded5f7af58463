"""Lights, materials and cameras in the terms people use; how they become the program
parameters c[] of a given lighting program (a small registry of documented *layouts*); and the
OpenGL fixed-function lighting equation in float64, independent of any program, with the error
a conforming float32 implementation may make, to validate a lighting program against.

Three groups of names:

* the scene's terms: `Light` (OpenGL light: eye-space position, ambient/diffuse/specular,
  attenuation, spotlight), `Material`, `LightModel`, `LectureTerms` (the lecture applet's
  k_a, k_d, k_s, I_a, I_l, n_s and its switches), `Camera`, and the older `LectureLighting`
  (the main job's scene, kept as it was);
* the layouts: `LAYOUTS` maps a name to a `Layout`, which says which registers a program of that
  kind reads and builds them (`Layout.constants`). ``lecture`` is programs/lecture_lighting.vp's
  layout, ``gl_light`` the built-in one-light fixed-function program `GL_LIGHT_PROGRAM`,
  ``mvp`` only the tracked matrix, ``none`` nothing;
* the validation: `fixed_function` (the equation and its per-vertex tolerance) and
  `validate_lighting` (runs a scene's program and compares o[COL0] and, with two-sided
  lighting, o[BFC0]); `LightingReport.summary()` is the text `vpasm validate-lighting` prints.

Conventions: everything here is in eye space (the camera at the origin looking down -z), as
OpenGL keeps light positions (glLight transforms them by the modelview matrix current then).
Colours are RGBA; per the OpenGL lighting equation the alpha of a lit colour is the material's
diffuse alpha.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Final

import numpy as np
from numpy.typing import NDArray

from ..asm.errors import InputError
from .transforms import look_at, ortho, perspective, track_matrix, transformed

if TYPE_CHECKING:
    from .files import Scene

Vec3 = tuple[float, float, float]
Vec4 = tuple[float, float, float, float]
F64 = NDArray[np.float64]

__all__ = [
    "BUILTIN_PROGRAMS",
    "GL_LIGHT_PROGRAM",
    "LAYOUTS",
    "Camera",
    "Layout",
    "LayoutContext",
    "LayoutError",
    "LectureLighting",
    "LectureTerms",
    "Light",
    "LightModel",
    "LightingReport",
    "Material",
    "VertexLighting",
    "fixed_function",
    "lecture_validation_summary",
    "validate_lighting",
]


def _unit(v: object) -> np.ndarray:
    a = np.asarray(v, dtype=np.float64)
    norm = np.linalg.norm(a)
    if not np.isfinite(norm) or norm == 0:
        raise ValueError(f"direction {a.tolist()} has no length")
    return a / norm


# --------------------------------------------------------------------------------------------
# camera
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Camera:
    """gluLookAt + gluPerspective, or glOrtho when ``ortho`` is (left, right, bottom, top);
    ``near``/``far`` serve both projections."""

    eye: tuple[float, float, float] = (0.0, 0.0, 3.0)
    center: tuple[float, float, float] = (0.0, 0.0, 0.0)
    up: tuple[float, float, float] = (0.0, 1.0, 0.0)
    fovy: float = 45.0
    aspect: float = 1.0
    near: float = 1.0
    far: float = 10.0
    ortho: tuple[float, float, float, float] | None = None

    def modelview(self) -> np.ndarray:
        """The viewing matrix (the modelview with an identity modelling transform)."""
        return look_at(self.eye, self.center, self.up)

    def projection(self) -> np.ndarray:
        if self.ortho is not None:
            return ortho(*self.ortho, self.near, self.far)
        return perspective(self.fovy, self.aspect, self.near, self.far)


# --------------------------------------------------------------------------------------------
# lights and materials in OpenGL's terms
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Light:
    """One OpenGL light, already in eye space. ``position`` is homogeneous: ``w = 0`` is an
    infinite (directional) light shining from direction ``xyz`` (towards the light), otherwise a
    point light at ``xyz / w``. ``attenuation`` is (constant, linear, quadratic), the lecture's
    a, b, c of 1 / (a + b d + c d^2); it applies to point lights only. ``spot_cutoff`` 180 means
    no spotlight; otherwise 0..90 degrees, with ``spot_exponent`` 0..128 and the eye-space
    ``spot_direction``. Defaults are GL_LIGHT0's."""

    position: Vec4 = (0.0, 0.0, 1.0, 0.0)
    ambient: Vec4 = (0.0, 0.0, 0.0, 1.0)
    diffuse: Vec4 = (1.0, 1.0, 1.0, 1.0)
    specular: Vec4 = (1.0, 1.0, 1.0, 1.0)
    attenuation: Vec3 = (1.0, 0.0, 0.0)
    spot_direction: Vec3 = (0.0, 0.0, -1.0)
    spot_cutoff: float = 180.0
    spot_exponent: float = 0.0

    @property
    def infinite(self) -> bool:
        return self.position[3] == 0.0

    @property
    def spot(self) -> bool:
        return self.spot_cutoff != 180.0


@dataclass(frozen=True)
class Material:
    """glMaterial's front (and back) material; defaults are OpenGL's. ``shininess`` 0..128."""

    ambient: Vec4 = (0.2, 0.2, 0.2, 1.0)
    diffuse: Vec4 = (0.8, 0.8, 0.8, 1.0)
    specular: Vec4 = (0.0, 0.0, 0.0, 1.0)
    emission: Vec4 = (0.0, 0.0, 0.0, 1.0)
    shininess: float = 0.0


@dataclass(frozen=True)
class LightModel:
    """glLightModel: the global ambient light, local or infinite viewer, two-sided lighting
    (which also turns on VERTEX_PROGRAM_TWO_SIDE_NV: o[BFC0] colours back faces), and whether
    normals are renormalised after the transform (GL_NORMALIZE)."""

    ambient: Vec4 = (0.2, 0.2, 0.2, 1.0)
    local_viewer: bool = False
    two_sided: bool = False
    normalize: bool = True


@dataclass(frozen=True)
class LectureTerms:
    """The lecture applet's terms: I = k_a I_a + k_d I_l (N.L) + k_s I_l (N.H)^n_s (Blinn's
    half vector H where the applet's ray tracer used Phong's V.R), with its three switches and
    its optional 1/d^2 light attenuation. Defaults are the applet's."""

    k_a: float = 0.5
    k_d: float = 0.7
    k_s: float = 0.7
    I_a: float = 0.5
    I_l: float = 2.0
    n_s: float = 5.0
    ambient: bool = True
    diffuse: bool = True
    specular: bool = True
    attenuation: bool = False

    def apply(self, light: Light) -> tuple[Light, Material, LightModel]:
        """The OpenGL light, material and light model these terms stand for: a white light of
        intensity I_l (diffuse and specular), the ambient I_a as the global ambient light,
        a grey material k_a, k_d, k_s, shininess n_s; attenuation 1/d^2 is (0, 0, 1)."""

        def grey(v: float, on: bool) -> Vec4:
            g = float(v) if on else 0.0
            return (g, g, g, 1.0)

        lit = Light(position=light.position, ambient=(0.0, 0.0, 0.0, 1.0),
                    diffuse=grey(self.I_l, True), specular=grey(self.I_l, True),
                    attenuation=(0.0, 0.0, 1.0) if self.attenuation else light.attenuation,
                    spot_direction=light.spot_direction, spot_cutoff=light.spot_cutoff,
                    spot_exponent=light.spot_exponent)
        material = Material(ambient=grey(self.k_a, self.ambient),
                            diffuse=grey(self.k_d, self.diffuse),
                            specular=grey(self.k_s, self.specular),
                            emission=(0.0, 0.0, 0.0, 1.0), shininess=float(self.n_s))
        return lit, material, LightModel(ambient=grey(self.I_a, True))


@dataclass(frozen=True)
class LectureLighting:
    """One infinite white light and a monochrome material, as the lecture's lighting applet
    describes them: k_a, k_d, k_s, the ambient intensity I_a, the light intensity I_l and the
    shininess n_s; the light direction is given in eye space (towards the light)."""

    k_a: float = 0.5
    k_d: float = 0.7
    k_s: float = 0.7
    I_a: float = 0.5
    I_l: float = 1.0
    n_s: float = 5.0
    light_dir: tuple[float, float, float] = (1.0, 1.0, 1.0)  # eye space, towards the light
    camera: Camera = field(default_factory=Camera)

    def half_angle(self) -> np.ndarray:
        """Blinn's half-angle vector for an infinite viewer looking down -z (view dir +z)."""
        return _unit(_unit(self.light_dir) + np.array([0.0, 0.0, 1.0]))

    def constants(self, modelview: np.ndarray | None = None) -> np.ndarray:
        """The (96, 4) program parameters of the lecture program for this scene."""
        mv = self.camera.modelview() if modelview is None else np.asarray(modelview, float)
        c = track_matrix(None, 0, self.camera.projection() @ mv)  # §2.14.5: C = P M
        c = track_matrix(c, 4, mv, "inverse_transpose")
        c = np.asarray(c, dtype=np.float64)
        c[7] = 0.0  # the program reads rows 0-2 of the inverse transpose only
        c[32, :3] = _unit(self.light_dir)
        c[33, :3] = self.half_angle()
        c[35, :2] = (self.k_d * self.I_l, self.k_a * self.I_a)
        c[36, :3] = self.k_s * self.I_l
        c[38, 0] = self.n_s
        return c

    def expected_color(self, normals: np.ndarray, modelview: np.ndarray | None = None
                       ) -> np.ndarray:
        """The Blinn-Phong equation the program claims to compute, in float64, per vertex:
        k_a I_a + k_d I_l max(n.l, 0) + (n.l > 0) k_s I_l max(n.h, 0)^n_s, with n the
        eye-space normal (inverse transpose of the modelview, not renormalised, as the
        program does). Returns (n, 3)."""
        mv = self.camera.modelview() if modelview is None else np.asarray(modelview, float)
        it = np.linalg.inv(mv).T[:3, :3]
        n = np.asarray(normals, dtype=np.float64)[:, :3] @ it.T
        nl = n @ _unit(self.light_dir)
        nh = n @ self.half_angle()
        diffuse = np.maximum(nl, 0.0)
        with np.errstate(all="ignore"):
            spec = np.where(nl > 0, np.power(np.maximum(nh, 0.0), self.n_s), 0.0)
        value = self.k_a * self.I_a + self.k_d * self.I_l * diffuse + self.k_s * self.I_l * spec
        return np.repeat(value[:, None], 3, axis=1)

    def scene_terms(self) -> tuple[Light, Material, LightModel]:
        """The same scene in OpenGL's terms (for `fixed_function`)."""
        terms = LectureTerms(self.k_a, self.k_d, self.k_s, self.I_a, self.I_l, self.n_s)
        return terms.apply(Light(position=(*self.light_dir, 0.0)))


# --------------------------------------------------------------------------------------------
# the built-in one-light fixed-function program
# --------------------------------------------------------------------------------------------

GL_LIGHT_PROGRAM: Final = """\
!!VP1.0 # One OpenGL light as fixed-function lighting computes it (vpasm layout "gl_light").
#
# Expects:
#   v[OPOS]    object-space position (x, y, z, 1);  v[NRML] object-space normal
#   c[0..3]    tracked MODELVIEW_PROJECTION_NV, IDENTITY_NV
#   c[4..7]    tracked MODELVIEW, IDENTITY_NV (eye-space position)
#   c[8..11]   tracked MODELVIEW, INVERSE_TRANSPOSE_NV (eye-space normal)
#   c[12]      eye-space light position (x, y, z, w); w = 0: direction towards the light
#   c[13]      attenuation (constant, linear, quadratic, 0); (1, 0, 0, 0) when w = 0
#   c[14]      unit eye-space spot direction, .w = cos(cutoff); (0, 0, 0, -2): no spotlight
#   c[15]      .x spot exponent (0 for no spotlight), .y shininess
#   c[16]      scene colour: emission + material ambient * global ambient, .w diffuse alpha
#   c[17]      ambient product (material ambient * light ambient), .w = 0
#   c[18]      diffuse product, .w = 0
#   c[19]      specular product, .w = 0
#   c[20]      viewer: (0, 0, 1, 0) for an infinite viewer, (0, 0, 0, 1) for a local one
# Writes o[HPOS], o[COL0] (the front side) and o[BFC0] (the back side: normal reversed).
DP4 o[HPOS].x, c[0], v[OPOS];
DP4 o[HPOS].y, c[1], v[OPOS];
DP4 o[HPOS].z, c[2], v[OPOS];
DP4 o[HPOS].w, c[3], v[OPOS];
DP4 R0.x, c[4], v[OPOS];           # P: eye-space position
DP4 R0.y, c[5], v[OPOS];
DP4 R0.z, c[6], v[OPOS];
DP3 R1.x, c[8], v[NRML];           # n: eye-space normal ...
DP3 R1.y, c[9], v[NRML];
DP3 R1.z, c[10], v[NRML];
DP3 R1.w, R1, R1;                  # ... renormalized (GL_NORMALIZE)
RSQ R1.w, R1.w;
MUL R1.xyz, R1, R1.w;
MAD R2.xyz, -R0, c[12].w, c[12];   # VP: from the vertex to the light (or its direction)
DP3 R2.w, R2, R2;                  # d^2
RSQ R3.w, R2.w;                    # 1 / d
MUL R2.xyz, R2, R3.w;              # unit VP
DST R4.xyz, R2.w, R3.w;            # (1, d, d^2)
DP3 R4.w, R4, c[13];               # constant + linear d + quadratic d^2
RCP R4.w, R4.w;                    # attenuation
DP3 R5.y, -R2, c[14];              # cosine between the spot direction and -VP
SGE R5.x, R5.y, c[14].w;           # 1 inside the cone, 0 outside
MOV R5.w, c[15].x;                 # spot exponent
LIT R5.z, R5;                      # inside ? max(cos, 0)^exponent : 0
MUL R4.w, R4.w, R5.z;              # attenuation * spotlight
MAD R6.xyz, -R0, c[20].w, c[20];   # towards the viewer: -P (local) or (0, 0, 1) (infinite)
DP3 R6.w, R6, R6;
RSQ R6.w, R6.w;
MAD R6.xyz, R6, R6.w, R2;          # unit viewer vector + unit VP ...
DP3 R6.w, R6, R6;
RSQ R6.w, R6.w;
MUL R6.xyz, R6, R6.w;              # ... normalized: the half-angle vector h
MOV R7.w, c[15].y;                 # shininess
DP3 R7.x, R1, R2;                  # n . VP
DP3 R7.y, R1, R6;                  # n . h
LIT R8.yz, R7;                     # (max(n.VP, 0), n.VP > 0 ? max(n.h, 0)^s : 0)
MUL R9, R8.y, c[18];               # diffuse
MAD R9, R8.z, c[19], R9;           # + specular
ADD R9, R9, c[17];                 # + ambient
MAD o[COL0], R9, R4.w, c[16];      # * attenuation * spotlight + scene colour
DP3 R7.x, -R1, R2;                 # the back side: the same with -n
DP3 R7.y, -R1, R6;
LIT R8.yz, R7;
MUL R9, R8.y, c[18];
MAD R9, R8.z, c[19], R9;
ADD R9, R9, c[17];
MAD o[BFC0], R9, R4.w, c[16];
END
"""

#: Programs a scene can name as ``program = "builtin:NAME"``.
BUILTIN_PROGRAMS: Final[dict[str, str]] = {"gl_light": GL_LIGHT_PROGRAM}


# --------------------------------------------------------------------------------------------
# layouts: scene terms -> c[]
# --------------------------------------------------------------------------------------------


class LayoutError(InputError):
    """A scene asks for something a layout cannot express; ``key`` names the scene key
    (``[light].position``) so the scene loader can say where."""

    def __init__(self, key: str, message: str) -> None:
        self.key = key
        self.detail = message
        super().__init__(f"{key}: {message}")


@dataclass(frozen=True)
class LayoutContext:
    """What a layout builds c[] from: the object's modelview (view times model) and the
    projection (4x4, column vectors), the eye-space lights, the material and the light model."""

    modelview: np.ndarray
    projection: np.ndarray
    lights: tuple[Light, ...]
    material: Material
    light_model: LightModel


@dataclass(frozen=True)
class Layout:
    """How one kind of lighting program reads its parameters. ``registers`` documents each
    register (or range) it sets; ``provides`` is the set of c[] indices it writes; ``attributes``
    the default mesh data per attribute register; ``outputs`` what a picture needs from it."""

    name: str
    summary: str
    registers: tuple[tuple[str, str], ...]
    provides: frozenset[int]
    attributes: Mapping[str, str]
    outputs: tuple[str, ...]
    tracks: tuple[tuple[int, str, str], ...]  # (address, matrix, transform), TrackMatrixNV
    fill: Callable[[LayoutContext, np.ndarray], None]
    lit: bool = True  # whether it describes lighting at all (validate-lighting needs it)

    def constants(self, ctx: LayoutContext) -> np.ndarray:
        """The (96, 4) float64 program parameters: the tracked matrices (row i of the
        transformed matrix at c[address + i], §2.14.5), then the layout's own registers."""
        c = np.zeros((96, 4), dtype=np.float64)
        for address, matrix, transform in self.tracks:
            c[address:address + 4] = tracked(ctx, matrix, transform)
        self.fill(ctx, c)
        return c

    def describe(self) -> str:
        width = max(len(r) for r, _ in self.registers) if self.registers else 0
        rows = "\n".join(f"  {r.ljust(width)}  {what}" for r, what in self.registers)
        return f"{self.name}: {self.summary}\n{rows}"


def tracked(ctx: LayoutContext, matrix: str, transform: str) -> np.ndarray:
    """The 4x4 float64 value TrackMatrixNV(matrix, transform) loads, rows first."""
    m = {"modelview": ctx.modelview, "projection": ctx.projection,
         "modelview_projection": ctx.projection @ ctx.modelview,
         "identity": np.identity(4)}[matrix]
    try:
        return transformed(m, transform)
    except ValueError as exc:
        raise LayoutError("[camera]", f"cannot track {matrix} ({transform}): {exc}") from None


def _rgb(v: Sequence[float]) -> np.ndarray:
    return np.asarray(v[:3], dtype=np.float64)


def _one_light(ctx: LayoutContext, layout: str) -> Light:
    if len(ctx.lights) != 1:
        raise LayoutError("[light]", f"layout {layout!r} takes exactly one light, the scene has "
                          f"{len(ctx.lights)}")
    return ctx.lights[0]


def _grey(value: np.ndarray, key: str, what: str, register: str) -> float:
    if np.ptp(value) > 1e-12 * max(1.0, float(np.abs(value).max())):
        raise LayoutError(key, f"layout 'lecture' takes a grey {what} (the program multiplies "
                          f"by the scalar {register}), got RGB {np.round(value, 6).tolist()}")
    return float(value[0])


def _fill_lecture(ctx: LayoutContext, c: np.ndarray) -> None:
    light = _one_light(ctx, "lecture")
    if not light.infinite:
        raise LayoutError("[light].position", "layout 'lecture' needs an infinite light (w = 0):"
                          " the program reads one constant light direction c[32]")
    if light.spot:
        raise LayoutError("[light].spot_cutoff", "layout 'lecture' has no spotlight")
    if ctx.light_model.local_viewer:
        raise LayoutError("[light_model].local_viewer", "layout 'lecture' needs an infinite "
                          "viewer: the half-angle vector c[33] is one constant")
    m, lm = ctx.material, ctx.light_model
    l_dir = _unit(light.position[:3])
    diffuse = _grey(_rgb(m.diffuse) * _rgb(light.diffuse), "[material].diffuse",
                    "diffuse product", "c[35].x")
    ambient = _grey(_rgb(m.emission) + _rgb(m.ambient) * (_rgb(lm.ambient) + _rgb(light.ambient)),
                    "[material].ambient", "ambient term (emission + ambient products)", "c[35].y")
    c[32, :3] = l_dir
    c[33, :3] = _unit(l_dir + np.array([0.0, 0.0, 1.0]))
    c[35, :2] = (diffuse, ambient)
    c[36, :3] = _rgb(m.specular) * _rgb(light.specular)
    c[38, 0] = m.shininess


def _fill_gl_light(ctx: LayoutContext, c: np.ndarray) -> None:
    light = _one_light(ctx, "gl_light")
    m, lm = ctx.material, ctx.light_model
    pos = np.asarray(light.position, dtype=np.float64)
    if light.infinite:
        c[12] = (*_unit(pos[:3]), 0.0)
        c[13] = (1.0, 0.0, 0.0, 0.0)  # OpenGL: no attenuation for an infinite light
    else:
        c[12] = (*(pos[:3] / pos[3]), 1.0)
        c[13, :3] = light.attenuation
    if light.spot:
        c[14] = (*_unit(light.spot_direction), math.cos(math.radians(light.spot_cutoff)))
        c[15, 0] = light.spot_exponent
    else:
        c[14] = (0.0, 0.0, 0.0, -2.0)  # always inside; max(0, 0)^0 = 1 (§2.14.1.10.17)
    c[15, 1] = m.shininess
    c[16, :3] = _rgb(m.emission) + _rgb(m.ambient) * _rgb(lm.ambient)
    c[16, 3] = m.diffuse[3]
    c[17, :3] = _rgb(m.ambient) * _rgb(light.ambient)
    c[18, :3] = _rgb(m.diffuse) * _rgb(light.diffuse)
    c[19, :3] = _rgb(m.specular) * _rgb(light.specular)
    c[20] = (0.0, 0.0, 0.0, 1.0) if lm.local_viewer else (0.0, 0.0, 1.0, 0.0)


def _fill_nothing(ctx: LayoutContext, c: np.ndarray) -> None:
    return None


_POS_NRML: Final = {"OPOS": "position", "NRML": "normal"}

LAYOUTS: Final[dict[str, Layout]] = {
    "lecture": Layout(
        name="lecture",
        summary="programs/lecture_lighting.vp and spec_lighting.vp: one infinite light, an "
                "infinite viewer, grey ambient and diffuse products",
        registers=(
            ("c[0..3]", "MODELVIEW_PROJECTION_NV, IDENTITY_NV (tracked)"),
            ("c[4..7]", "MODELVIEW, INVERSE_TRANSPOSE_NV (tracked; rows 0-2 are read)"),
            ("c[32].xyz", "unit eye-space direction towards the light"),
            ("c[33].xyz", "unit half-angle vector normalize(L + (0, 0, 1))"),
            ("c[35].x", "diffuse product Md * Ld (grey)"),
            ("c[35].y", "emission + Ma * (global ambient + La) (grey)"),
            ("c[36].xyz", "specular product Ms * Ls"),
            ("c[38].x", "shininess"),
        ),
        provides=frozenset([*range(8), 32, 33, 35, 36, 38]),
        attributes=_POS_NRML,
        outputs=("HPOS", "COL0"),
        tracks=((0, "modelview_projection", "identity"), (4, "modelview", "inverse_transpose")),
        fill=_fill_lecture,
    ),
    "gl_light": Layout(
        name="gl_light",
        summary="the built-in program builtin:gl_light: one OpenGL light of any kind "
                "(attenuation, spotlight), local or infinite viewer, RGB products, two sides",
        registers=(
            ("c[0..3]", "MODELVIEW_PROJECTION_NV, IDENTITY_NV (tracked)"),
            ("c[4..7]", "MODELVIEW, IDENTITY_NV (tracked)"),
            ("c[8..11]", "MODELVIEW, INVERSE_TRANSPOSE_NV (tracked)"),
            ("c[12]", "eye-space light position (x, y, z, 1) or unit direction (x, y, z, 0)"),
            ("c[13].xyz", "attenuation (constant, linear, quadratic); (1, 0, 0) if infinite"),
            ("c[14]", "unit spot direction, .w = cos(cutoff); (0, 0, 0, -2) without a spot"),
            ("c[15].xy", "spot exponent, shininess"),
            ("c[16]", "emission + Ma * global ambient; .w = diffuse alpha"),
            ("c[17..19].xyz", "ambient, diffuse and specular products"),
            ("c[20]", "(0, 0, 1, 0) infinite viewer, (0, 0, 0, 1) local viewer"),
        ),
        provides=frozenset(range(21)),
        attributes=_POS_NRML,
        outputs=("HPOS", "COL0"),
        tracks=((0, "modelview_projection", "identity"), (4, "modelview", "identity"),
                (8, "modelview", "inverse_transpose")),
        fill=_fill_gl_light,
    ),
    "mvp": Layout(
        name="mvp",
        summary="only the tracked modelview-projection matrix (position transforms, colour "
                "pass-through programs); no lighting",
        registers=(("c[0..3]", "MODELVIEW_PROJECTION_NV, IDENTITY_NV (tracked)"),),
        provides=frozenset(range(4)),
        attributes={"OPOS": "position"},
        outputs=("HPOS", "COL0"),
        tracks=((0, "modelview_projection", "identity"),),
        fill=_fill_nothing,
        lit=False,
    ),
    "none": Layout(
        name="none",
        summary="nothing: the scene gives every register with [[track]] and [constants]",
        registers=(),
        provides=frozenset(),
        attributes={"OPOS": "position"},
        outputs=("HPOS", "COL0"),
        tracks=(),
        fill=_fill_nothing,
        lit=False,
    ),
}


# --------------------------------------------------------------------------------------------
# the fixed-function lighting equation in float64, with a float32 error bound
# --------------------------------------------------------------------------------------------

#: One float32 operation rounded toward zero (§2.14.1.11): relative error below 2^-23.
U32: Final = 2.0 ** -23
#: RCP and RSQ are accurate to 2^-22 (§2.14.1.11).
RCP_RSQ: Final = 2.0 ** -22
#: The z outputs of EXP and LOG are accurate to 2^-11; LIT's power may err as EXP(w * LOG(y)).
EXP_LOG: Final = 2.0 ** -11
#: Error radius of a transformed, normalised vector, relative to the magnitudes involved: the
#: float32 rounding of its inputs (matrix entries and vector, 2u), a 3-4 term dot product per
#: component (4u), the squared length and the scaling (2u), and one or two RSQs (2 x 2^-22).
EPS_VEC: Final = 8 * U32 + 2 * RCP_RSQ


def _lit_power_error(base: F64, err: F64, s: float) -> F64:
    """Absolute error bound of max(base, 0)^s when base is known to +-err, evaluated as LIT
    may (§2.14.1.10.17, §2.14.1.11): the spread of the power over [base - err, base + err];
    EXP(s * LOG(y)) with both approximations good to 2^-11, i.e. a relative error of
    2^-11 (1 + s ln 2); and the power held with only 8 fraction bits and clamped below 128."""
    held = 0.0 if float(s * 256.0).is_integer() else 2.0 ** -8
    if s > 128.0 - 1.0 / 256.0:
        held = max(held, s - (128.0 - 1.0 / 256.0))
    hi = np.maximum(base + err, 0.0)
    lo = np.maximum(base - err, 0.0)
    y = np.maximum(base, 0.0)
    with np.errstate(all="ignore"):
        spread = np.power(hi, s) - np.power(lo, s)
        z = np.power(y, s)
        log_y = np.where(y > 0, np.abs(np.log(np.where(y > 0, y, 1.0))), 0.0)
        approx = z * (EXP_LOG * (1.0 + math.log(2.0) * abs(s)) + held * log_y)
    return np.nan_to_num(spread + approx, nan=np.inf)


def _dot_err(a: F64, ea: F64, b: F64, eb: F64) -> F64:
    """Error bound of a float32 dot product of a (+-ea) and b (+-eb), rowwise."""
    return (np.abs(a) * eb + np.abs(b) * ea + 3 * U32 * np.abs(a * b)).sum(axis=1)


@dataclass(frozen=True)
class VertexLighting:
    """`fixed_function`'s result: per vertex the RGBA colour (unclamped), its tolerance, and
    per light the diffuse and specular dot products n.VP and n.h (for reports)."""

    color: F64
    tolerance: F64
    n_dot_vp: F64
    n_dot_h: F64


def fixed_function(positions: np.ndarray, normals: np.ndarray, lights: Sequence[Light],
                   material: Material, model: LightModel, *, modelview: np.ndarray | None = None,
                   back: bool = False) -> VertexLighting:
    """The OpenGL lighting equation (§2.13.1 of OpenGL 1.x) in float64 at every vertex:

        c = e + a_m * a_global + sum_i att_i * spot_i * (a_m * a_i
              + max(n.VP_i, 0) d_m * d_i + f_i max(n.h_i, 0)^s s_m * s_i)

    with VP_i the unit vector from the vertex to light i (or its direction), h_i the unit
    half vector of VP_i and the unit vector to the eye (local viewer) or (0, 0, 1) (infinite
    viewer), att_i = 1 / (k_c + k_l d + k_q d^2) for point lights (1 otherwise),
    spot_i = max(-VP_i . s_i, 0)^e inside the cutoff cone, 0 outside, 1 without a spotlight,
    and f_i = 1 where n.VP_i > 0 (as LIT and OpenGL implementations switch the highlight off
    on the side turned away from the light). Alpha is the diffuse material alpha.

    ``positions`` and ``normals`` are object space, (n, 3); ``modelview`` (default identity)
    takes them to eye space, normals by its inverse transpose, renormalised when
    ``model.normalize``. ``back``: light the back side (normal reversed).

    The tolerance bounds what a float32 program (round toward zero, RSQ/RCP to 2^-22, LIT's
    power as EXP/LOG to 2^-11) may differ by, propagated through the equation at each vertex:
    see `EPS_VEC` and `_lit_power_error`; where a switch (n.VP > 0, the spot cone) is within
    the error of its threshold both sides are allowed.
    """
    p = np.asarray(positions, dtype=np.float64)[:, :3]
    nrm = np.asarray(normals, dtype=np.float64)[:, :3]
    mv = np.identity(4) if modelview is None else np.asarray(modelview, dtype=np.float64)
    it = np.linalg.inv(mv).T[:3, :3]
    count = len(p)
    eye_p = p @ mv[:3, :3].T + mv[:3, 3]
    e_p = EPS_VEC * (np.abs(p) @ np.abs(mv[:3, :3]).T + np.abs(mv[:3, 3]))
    n = nrm @ it.T
    e_n = EPS_VEC * (np.abs(nrm) @ np.abs(it).T)
    if model.normalize:
        length = np.linalg.norm(n, axis=1, keepdims=True)
        safe = np.where(length > 0, length, 1.0)
        n = n / safe
        e_n = e_n / safe + EPS_VEC * np.abs(n)
    if back:
        n = -n
    m = material
    scene = np.asarray(m.emission, float) + np.asarray(m.ambient, float) * np.asarray(
        model.ambient, float)
    scene[3] = m.diffuse[3]
    color = np.tile(scene, (count, 1))
    tol = np.tile(2 * U32 * np.abs(scene), (count, 1))
    tol[:, 3] = U32 * abs(m.diffuse[3])
    nvp = np.zeros((count, len(lights)))
    nh = np.zeros((count, len(lights)))
    if model.local_viewer:
        dist_eye = np.linalg.norm(eye_p, axis=1, keepdims=True)
        v = -eye_p / np.where(dist_eye > 0, dist_eye, 1.0)
        e_v = e_p / np.where(dist_eye > 0, dist_eye, np.inf) + EPS_VEC * np.abs(v)
    else:
        v = np.tile([0.0, 0.0, 1.0], (count, 1))
        e_v = np.zeros((count, 3))
    s = float(m.shininess)
    for k, light in enumerate(lights):
        pos = np.asarray(light.position, dtype=np.float64)
        if light.infinite:
            vp = np.tile(_unit(pos[:3]), (count, 1))
            e_vp = EPS_VEC * np.abs(vp)
            att = np.ones(count)
            e_att = np.zeros(count)
        else:
            raw = pos[:3] / pos[3] - eye_p
            d = np.linalg.norm(raw, axis=1)
            safe_d = np.where(d > 0, d, np.inf)
            e_raw = EPS_VEC * np.abs(pos[:3] / pos[3]) + e_p
            vp = raw / np.where(d > 0, d, 1.0)[:, None]
            e_vp = e_raw / safe_d[:, None] + EPS_VEC * np.abs(vp)
            kc, kl, kq = light.attenuation
            q = kc + kl * d + kq * d * d
            dd = np.linalg.norm(e_raw, axis=1)
            with np.errstate(divide="ignore"):
                att = 1.0 / q
                e_att = att * ((kl * dd + 2 * kq * d * dd + 3 * U32 * q) / q + RCP_RSQ)
        if light.spot:
            sd = _unit(light.spot_direction)
            cos = -(vp @ sd)
            e_sd = np.tile(EPS_VEC * np.abs(sd), (count, 1))
            e_cos = _dot_err(vp, e_vp, np.tile(sd, (count, 1)), e_sd)
            cut = math.cos(math.radians(light.spot_cutoff))
            inside = cos >= cut
            with np.errstate(all="ignore"):
                spot = np.where(inside, np.power(np.maximum(cos, 0.0), light.spot_exponent), 0.0)
            e_spot = np.where(inside, _lit_power_error(cos, e_cos, light.spot_exponent), 0.0)
            edge = np.abs(cos - cut) <= e_cos  # the cone's edge within the error: either side
            with np.errstate(all="ignore"):
                e_spot = np.where(edge, np.power(np.maximum(cos + e_cos, 0.0),
                                                 light.spot_exponent), e_spot)
        else:
            spot = np.ones(count)
            e_spot = np.zeros(count)
        h_raw = vp + v
        h_len = np.linalg.norm(h_raw, axis=1, keepdims=True)
        h = h_raw / np.where(h_len > 0, h_len, 1.0)
        e_h = (e_vp + e_v) / np.where(h_len > 0, h_len, np.inf) + EPS_VEC * np.abs(h)
        x = np.einsum("ij,ij->i", n, vp)
        y = np.einsum("ij,ij->i", n, h)
        e_x = _dot_err(n, e_n, vp, e_vp)
        e_y = _dot_err(n, e_n, h, e_h)
        nvp[:, k], nh[:, k] = x, y
        lit = x > 0
        with np.errstate(all="ignore"):
            z = np.where(lit, np.power(np.maximum(y, 0.0), s), 0.0)
        e_z = np.where(lit, _lit_power_error(y, e_y, s), 0.0)
        switch = np.abs(x) <= e_x  # n.VP too close to 0 to tell whether the highlight is on
        with np.errstate(all="ignore"):
            e_z = np.where(switch, np.maximum(e_z, np.power(np.maximum(y + e_y, 0.0), s)), e_z)
        a_prod = np.asarray(m.ambient, float) * np.asarray(light.ambient, float)
        d_prod = np.asarray(m.diffuse, float) * np.asarray(light.diffuse, float)
        s_prod = np.asarray(m.specular, float) * np.asarray(light.specular, float)
        a_prod[3] = d_prod[3] = s_prod[3] = 0.0
        xd = np.maximum(x, 0.0)
        e_xd = np.maximum(x + e_x, 0.0) - np.maximum(x - e_x, 0.0)  # through the clamp at 0
        term = a_prod + xd[:, None] * d_prod + z[:, None] * s_prod
        e_term = (np.abs(d_prod) * e_xd[:, None] + np.abs(s_prod) * e_z[:, None]
                  + 3 * U32 * (np.abs(a_prod) + xd[:, None] * np.abs(d_prod)
                               + z[:, None] * np.abs(s_prod)))
        factor = att * spot
        e_factor = att * e_spot + spot * e_att + U32 * factor
        color += factor[:, None] * term
        tol += factor[:, None] * e_term + e_factor[:, None] * (np.abs(term) + e_term)
        tol += 2 * U32 * np.abs(factor[:, None] * term)
    return VertexLighting(color, np.nan_to_num(tol, nan=np.inf), nvp, nh)


# --------------------------------------------------------------------------------------------
# validating a scene's program against the equation
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class WorstVertex:
    """The vertex that exceeds its tolerance the most (or, when all pass, errs the most)."""

    object_index: int
    object_name: str
    vertex: int
    output: str
    position: tuple[float, ...]
    normal: tuple[float, ...]
    eye_position: tuple[float, ...]
    eye_normal: tuple[float, ...]
    n_dot_vp: tuple[float, ...]
    n_dot_h: tuple[float, ...]
    program: tuple[float, ...]
    expected: tuple[float, ...]
    error: float
    tolerance: float


@dataclass(frozen=True)
class LightingReport:
    """`validate_lighting`'s findings. ``errors``/``tolerances`` hold, per object and output,
    the per-vertex max over RGBA of |clamp(program) - clamp(expected)| and its tolerance."""

    scene: str
    program: str
    backend: str
    numerics: str
    vertices: int
    objects: int
    max_error: float
    mean_error: float
    max_tolerance: float
    failing: int
    worst: WorstVertex
    errors: tuple[tuple[str, np.ndarray], ...]
    tolerances: tuple[tuple[str, np.ndarray], ...]

    @property
    def passed(self) -> bool:
        return self.failing == 0

    def summary(self) -> str:
        w = self.worst

        def vec(v: Sequence[float]) -> str:
            return "(" + ", ".join(f"{x:.6g}" for x in v) + ")"

        verdict = ("PASS: every vertex within its tolerance" if self.passed else
                   f"FAIL: {self.failing} of {self.vertices} vertex colours beyond tolerance")
        lines = [
            f"lighting validation of {self.program.rsplit('/', 1)[-1]} ({self.scene}), "
            f"backend {self.backend}, numerics {self.numerics}: {self.vertices} vertices",
            f"  max error {self.max_error:.3g}, mean error {self.mean_error:.3g} "
            f"(colours clamped to [0, 1]; tolerance per vertex up to {self.max_tolerance:.3g})",
            f"  {'worst' if not self.passed else 'largest error at'} vertex {w.vertex}"
            + (f" of object {w.object_index + 1} ({w.object_name})" if self.objects > 1 else "")
            + f" (o[{w.output}]): error {w.error:.3g}, tolerance {w.tolerance:.3g}",
            f"    object position {vec(w.position)}, normal {vec(w.normal)}",
            f"    eye position {vec(w.eye_position)}, eye normal {vec(w.eye_normal)}",
            f"    n.VP {vec(w.n_dot_vp)}, n.h {vec(w.n_dot_h)}",
            f"    program {vec(w.program)}, expected {vec(w.expected)}",
            "  tolerance: float32 rounding toward zero along the equation (2^-23 per "
            "operation), RSQ/RCP to 2^-22, LIT's power as EXP/LOG to 2^-11",
            f"  {verdict}",
        ]
        return "\n".join(lines)


def validate_lighting(scene: Scene, backend: str = "simd", numerics: str = "spec"
                      ) -> LightingReport:
    """Run ``scene``'s program over every object's mesh and compare o[COL0] (and o[BFC0] with
    two-sided lighting) with `fixed_function` for the scene's lights and material.

    Both sides are clamped to [0, 1] first, as §2.14.1.5 clamps the selected colour and OpenGL
    clamps a lit colour; clamping never widens a difference, so the tolerance stands."""
    if not scene.layout.lit:
        raise InputError(f"{scene.source}: layout {scene.layout.name!r} describes no lighting: "
                         "nothing to validate")
    outputs = ["COL0"] + (["BFC0"] if scene.light_model.two_sided else [])
    errors: list[tuple[str, np.ndarray]] = []
    tolerances: list[tuple[str, np.ndarray]] = []
    best: tuple[float, float] | None = None
    worst: WorstVertex | None = None
    all_err: list[np.ndarray] = []
    failing = 0
    max_tol = 0.0
    for index, obj in enumerate(scene.objects):
        result = scene.run(obj, backend=backend, numerics=numerics, outputs=outputs)
        mesh = obj.mesh
        modelview = scene.view @ obj.model
        for out in outputs:
            ref = fixed_function(mesh.positions, mesh.normals, scene.lights, scene.material,
                                 scene.light_model, modelview=modelview, back=out == "BFC0")
            prog = np.asarray(result[out], dtype=np.float64)
            with np.errstate(invalid="ignore"):
                diff = np.abs(np.clip(prog, 0, 1) - np.clip(ref.color, 0, 1))
            diff = np.where(np.isnan(diff), np.inf, diff)
            err = diff.max(axis=1)
            ratio_all = diff / np.maximum(ref.tolerance, 1e-300)
            ratio = ratio_all.max(axis=1)
            tol = ref.tolerance[np.arange(len(err)), ratio_all.argmax(axis=1)]
            failing += int(np.count_nonzero(ratio > 1.0))
            max_tol = max(max_tol, float(ref.tolerance.max(initial=0.0)))
            errors.append((out, err))
            tolerances.append((out, tol))
            all_err.append(err)
            if not len(err):
                continue
            # The worst vertex: the one most beyond its tolerance if any fails, else the one
            # with the largest error.
            i = int(np.argmax(ratio)) if (ratio > 1).any() else int(np.argmax(err))
            key = (float(ratio[i] > 1), float(ratio[i] if ratio[i] > 1 else err[i]))
            if best is None or key > best:
                best = key
                eye_p = modelview[:3, :3] @ mesh.positions[i].astype(float) + modelview[:3, 3]
                eye_n = np.linalg.inv(modelview).T[:3, :3] @ mesh.normals[i].astype(float)
                if scene.light_model.normalize and np.linalg.norm(eye_n) > 0:
                    eye_n = eye_n / np.linalg.norm(eye_n)
                worst = WorstVertex(
                    index, obj.name, i, out, tuple(mesh.positions[i].tolist()),
                    tuple(mesh.normals[i].tolist()), tuple(eye_p.tolist()),
                    tuple(eye_n.tolist()), tuple(ref.n_dot_vp[i].tolist()),
                    tuple(ref.n_dot_h[i].tolist()), tuple(prog[i].tolist()),
                    tuple(ref.color[i].tolist()), float(err[i]), float(tol[i]))
    every = np.concatenate(all_err) if all_err else np.zeros(0)
    if worst is None:
        raise InputError(f"{scene.source}: the scene has no vertices to validate")
    return LightingReport(
        scene=scene.name, program=scene.program_name, backend=backend, numerics=numerics,
        vertices=int(every.size), objects=len(scene.objects),
        max_error=float(every.max(initial=0.0)),
        mean_error=float(every.mean()) if every.size else 0.0, max_tolerance=max_tol,
        failing=failing, worst=worst, errors=tuple(errors), tolerances=tuple(tolerances))


def lecture_validation_summary(backend: str = "simd", numerics: str = "spec") -> str:
    """The lighting-validation summary of programs/lecture_lighting.vp under the lecture
    scene (examples/scenes/lecture.toml), for the main job."""
    from .files import SCENES, load_scene

    return validate_lighting(load_scene(SCENES / "lecture.toml"), backend, numerics).summary()
