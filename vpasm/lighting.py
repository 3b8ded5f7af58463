"""Lights, materials and cameras in the terms people use, turned into the program parameters a
given program expects; and the fixed-function lighting equation in float64, independent of any
program, to validate a lighting program against.

The layout here is the lecture program's (programs/lecture_lighting.vp, which is also the
NV_vertex_program issues list's example): c[0..3] the tracked modelview-projection matrix,
c[4..6] the inverse transpose of the modelview matrix, c[32] the eye-space light direction,
c[33] the eye-space half-angle vector, c[35].x the diffuse product, c[35].y the ambient product,
c[36] the specular colour, c[38].x the shininess.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .transforms import look_at, perspective, track_matrix


def _unit(v: object) -> np.ndarray:
    a = np.asarray(v, dtype=np.float64)
    norm = np.linalg.norm(a)
    if not np.isfinite(norm) or norm == 0:
        raise ValueError(f"direction {a.tolist()} has no length")
    return a / norm


@dataclass(frozen=True)
class Camera:
    """gluLookAt + gluPerspective."""

    eye: tuple[float, float, float] = (0.0, 0.0, 3.0)
    center: tuple[float, float, float] = (0.0, 0.0, 0.0)
    up: tuple[float, float, float] = (0.0, 1.0, 0.0)
    fovy: float = 45.0
    aspect: float = 1.0
    near: float = 1.0
    far: float = 10.0

    def modelview(self) -> np.ndarray:
        return look_at(self.eye, self.center, self.up)

    def projection(self) -> np.ndarray:
        return perspective(self.fovy, self.aspect, self.near, self.far)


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
