"""How scene terms become the program parameters c[] of a given lighting program: a small
registry of documented *layouts*, the built-in one-light program they can name, and the main
job's lecture scene.

* `LAYOUTS` maps a name to a `Layout`, which says which registers a program of that kind reads
  and builds them (`Layout.constants`) from a `LayoutContext`. ``lecture`` is
  programs/lecture_lighting.vp's layout, ``gl_light`` the built-in one-light fixed-function
  program `GL_LIGHT_PROGRAM`, ``mvp`` only the tracked matrix, ``none`` nothing.
* `BUILTIN_PROGRAMS`: what a scene may name as ``program = "builtin:NAME"``.
* `LectureLighting`: the lecture applet's terms with a light direction and a camera, the scene
  the main job runs; its c[] are the ``lecture`` layout's (one definition of that layout).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Final

import numpy as np

from ..asm.errors import InputError
from .terms import Camera, LectureTerms, Light, LightModel, Material, Vec3, unit
from .transforms import transformed

__all__ = [
    "BUILTIN_PROGRAMS",
    "GL_LIGHT_PROGRAM",
    "LAYOUTS",
    "Layout",
    "LayoutContext",
    "LayoutError",
    "LectureLighting",
    "half_angle",
    "tracked",
]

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
#   c[21]      normals: (1, 0, 0, 0) renormalized (GL_NORMALIZE on), (0, 1, 0, 0) used as
#              transformed (GL_NORMALIZE off)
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
DP3 R1.w, R1, R1;                  # ... renormalized if GL_NORMALIZE is on:
RSQ R1.w, R1.w;
MAD R1.w, R1.w, c[21].x, c[21].y;  # 1 / |n| (on) or 1 (off)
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
    # Whether its program renormalizes normals as [light_model].normalize says (GL_NORMALIZE);
    # False: it lights the transformed normal as it is, whatever the scene says.
    follows_normalize: bool = True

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


def half_angle(direction: object) -> np.ndarray:
    """Blinn's unit half-angle vector between the direction towards an infinite light and an
    infinite viewer's (0, 0, 1): the lecture program's one constant c[33].

    A light straight behind the surface as the viewer sees it (direction (0, 0, -k), L = -V)
    has no half vector: L + V is zero. The lecture layout then gives h = (0, 0, 0), which
    says what the highlight is there: n.h = 0 for every normal, so the specular term
    max(n.h, 0)^n_s is 0 (with n_s = 0 it is 1 where n.L > 0, as it is for every h, since
    LIT takes 0^0 as 1). The OpenGL equation `vpasm validate-lighting` checks against takes
    the same zero h (verify.lighting), and no normal both faces that light and the viewer,
    so the choice only decides a highlight nobody can see head-on."""
    towards = unit(direction) + np.array([0.0, 0.0, 1.0])
    largest = float(np.abs(towards).max())
    if largest == 0.0:  # L = -V exactly: h undefined (see above)
        return np.zeros(3)
    # Scaled before its length is taken: a light a hair off -V leaves a sum so small that
    # its squared length would underflow to 0 in float64.
    return unit(towards / largest)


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
    if m.diffuse[3] != 1.0:
        raise LayoutError("[material].diffuse", "layout 'lecture' leaves o[COL0].w at 1 (its "
                          "programs write o[COL0].xyz), where OpenGL's lit alpha is the diffuse "
                          f"alpha, here {m.diffuse[3]:g}")
    diffuse = _grey(_rgb(m.diffuse) * _rgb(light.diffuse), "[material].diffuse",
                    "diffuse product", "c[35].x")
    ambient = _grey(_rgb(m.emission) + _rgb(m.ambient) * (_rgb(lm.ambient) + _rgb(light.ambient)),
                    "[material].ambient", "ambient term (emission + ambient products)", "c[35].y")
    c[32, :3] = unit(light.position[:3])
    c[33, :3] = half_angle(light.position[:3])
    c[35, :2] = (diffuse, ambient)
    c[36, :3] = _rgb(m.specular) * _rgb(light.specular)
    c[38, 0] = m.shininess


def _fill_gl_light(ctx: LayoutContext, c: np.ndarray) -> None:
    light = _one_light(ctx, "gl_light")
    m, lm = ctx.material, ctx.light_model
    pos = np.asarray(light.position, dtype=np.float64)
    if light.infinite:
        c[12] = (*unit(pos[:3]), 0.0)
        c[13] = (1.0, 0.0, 0.0, 0.0)  # OpenGL: no attenuation for an infinite light
    else:
        c[12] = (*(pos[:3] / pos[3]), 1.0)
        c[13, :3] = light.attenuation
    if light.spot:
        c[14] = (*unit(light.spot_direction), math.cos(math.radians(light.spot_cutoff)))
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
    c[21] = (1.0, 0.0, 0.0, 0.0) if lm.normalize else (0.0, 1.0, 0.0, 0.0)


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
            ("c[33].xyz", "unit half-angle vector normalize(L + (0, 0, 1)); (0, 0, 0) for "
                          "L = (0, 0, -1), where it is undefined: no highlight"),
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
        follows_normalize=False,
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
            ("c[21].xy", "(1, 0) normals renormalized (GL_NORMALIZE), (0, 1) as transformed"),
        ),
        provides=frozenset(range(22)),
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
# the main job's scene in the lecture's terms
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class LectureLighting(LectureTerms):
    """The lecture's terms (`LectureTerms`, the applet's defaults) for one infinite white light
    whose direction is given in eye space (towards the light), seen by ``camera``. Its c[] are
    the ``lecture`` layout's; `expected_color` is the equation the lecture program claims to
    compute."""

    light_dir: Vec3 = (1.0, 1.0, 1.0)  # eye space, towards the light
    camera: Camera = field(default_factory=Camera)

    def __post_init__(self) -> None:
        if self.attenuation:
            raise InputError("LectureLighting: attenuation (1/d^2) needs a point light; its "
                             "light is infinite (light_dir)")

    def half_angle(self) -> np.ndarray:
        """Blinn's half-angle vector for an infinite viewer looking down -z (view dir +z)."""
        return half_angle(self.light_dir)

    def scene_terms(self) -> tuple[Light, Material, LightModel]:
        """The same scene in OpenGL's terms (for the fixed-function equation)."""
        return self.apply(Light(position=(*self.light_dir, 0.0)))

    def constants(self, modelview: np.ndarray | None = None) -> np.ndarray:
        """The (96, 4) program parameters of the lecture program for this scene (the
        ``lecture`` layout's, with the camera's view as the modelview unless given)."""
        mv = self.camera.modelview() if modelview is None else np.asarray(modelview, float)
        light, material, model = self.scene_terms()
        ctx = LayoutContext(mv, self.camera.projection(), (light,), material, model)
        return LAYOUTS["lecture"].constants(ctx)

    def expected_color(self, normals: np.ndarray, modelview: np.ndarray | None = None
                       ) -> np.ndarray:
        """The Blinn-Phong equation the program claims to compute, in float64, per vertex:
        k_a I_a + k_d I_l max(n.l, 0) + (n.l > 0) k_s I_l max(n.h, 0)^n_s (each term only
        where its switch is on), with n the eye-space normal (inverse transpose of the
        modelview, not renormalised, as the program does). Returns (n, 3)."""
        mv = self.camera.modelview() if modelview is None else np.asarray(modelview, float)
        it = np.linalg.inv(mv).T[:3, :3]
        n = np.asarray(normals, dtype=np.float64)[:, :3] @ it.T
        nl = n @ unit(self.light_dir)
        nh = n @ self.half_angle()
        diffuse = np.maximum(nl, 0.0)
        with np.errstate(all="ignore"):
            spec = np.where(nl > 0, np.power(np.maximum(nh, 0.0), self.n_s), 0.0)
        value = (self.k_a * self.I_a * self.ambient
                 + self.k_d * self.I_l * self.diffuse * diffuse
                 + self.k_s * self.I_l * self.specular * spec)
        return np.repeat(value[:, None], 3, axis=1)
