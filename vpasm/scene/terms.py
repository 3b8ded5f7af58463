"""A scene's lighting and viewing in the terms people use: an OpenGL `Light`, `Material` and
`LightModel`; the lecture applet's k_a, k_d, k_s, I_a, I_l, n_s (`LectureTerms`), which stand
for one of each; and a look-at `Camera`.

Conventions: everything is in eye space (the camera at the origin looking down -z), as OpenGL
keeps light positions (glLight transforms them by the modelview matrix current then). Colours
are RGBA; per the OpenGL lighting equation the alpha of a lit colour is the material's diffuse
alpha. Defaults are OpenGL's (GL_LIGHT0, glMaterial, glLightModel) and the applet's.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .transforms import look_at, ortho, perspective

Vec3 = tuple[float, float, float]
Vec4 = tuple[float, float, float, float]

__all__ = ["Camera", "LectureTerms", "Light", "LightModel", "Material", "Vec3", "Vec4", "unit"]


def unit(v: object) -> np.ndarray:
    """``v`` scaled to length 1 (float64); ValueError for a zero or non-finite vector."""
    a = np.asarray(v, dtype=np.float64)
    if not np.isfinite(a).all():
        raise ValueError(f"direction {a.tolist()} has no length")
    big = float(np.max(np.abs(a), initial=0.0))
    if big == 0:
        raise ValueError(f"direction {a.tolist()} has no length")
    if not 1e-150 < big < 1e150:
        # The squares would overflow (1e300) or underflow (1e-320) in float64: divide by the
        # largest component first (exact: the result lies in [1, sqrt(n)] in length). Inside
        # this range the sum of squares is exact enough, and the bits stay as they were.
        a = a / big
    return a / np.linalg.norm(a)


@dataclass(frozen=True)
class Camera:
    """gluLookAt + gluPerspective, or glOrtho when ``ortho`` is (left, right, bottom, top);
    ``near``/``far`` serve both projections."""

    eye: Vec3 = (0.0, 0.0, 3.0)
    center: Vec3 = (0.0, 0.0, 0.0)
    up: Vec3 = (0.0, 1.0, 0.0)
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
    its optional 1/d^2 light attenuation. The defaults are the applet's own settings (the
    lecture's table: k_a 0.5, k_d 0.7, k_s 0.7, I_a 0.5, I_l 2.0, n_s 5); this class is the one
    place they are written."""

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
