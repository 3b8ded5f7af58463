"""The OpenGL fixed-function lighting equation in float64, independent of any program, with the
error a conforming float32 implementation may make, and the validation of a scene's lighting
program against it.

* `fixed_function`: the equation at every vertex and its per-vertex tolerance, carried through
  the equation from the spec's precision clauses (`vpasm.verify.tolerance`'s EPS32, RCP_REL,
  APPX);
* `validate_lighting`: runs a scene's program and compares o[COL0] and, with two-sided
  lighting, o[BFC0]; `LightingReport.summary()` is the text `vpasm validate-lighting` prints;
  `lecture_validation_summary` is the main job's.

The scene's terms (`Light`, `Material`, `LightModel`) are `vpasm.scene.terms`'; everything is in
eye space, as there.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Final

import numpy as np
from numpy.typing import NDArray

from ..asm.errors import InputError
from ..scene.files import SCENES, Scene, load_scene
from ..scene.terms import Light, LightModel, Material, unit
from .tolerance import APPX, EPS32, RCP_REL

F64 = NDArray[np.float64]

__all__ = [
    "EPS_VEC",
    "LightingReport",
    "VertexLighting",
    "WorstVertex",
    "fixed_function",
    "lecture_validation_summary",
    "validate_lighting",
]


# --------------------------------------------------------------------------------------------
# the fixed-function lighting equation in float64, with a float32 error bound
# --------------------------------------------------------------------------------------------

#: Error radius of a transformed, normalised vector, relative to the magnitudes involved: the
#: float32 rounding of its inputs (matrix entries and vector, 2u), a 3-4 term dot product per
#: component (4u), the squared length and the scaling (2u), and one or two RSQs (2 x 2^-22).
EPS_VEC: Final = 8 * EPS32 + 2 * RCP_REL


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
        approx = z * (APPX * (1.0 + math.log(2.0) * abs(s)) + held * log_y)
    return np.nan_to_num(spread + approx, nan=np.inf)


def _dot_err(a: F64, ea: F64, b: F64, eb: F64) -> F64:
    """Error bound of a float32 dot product of a (+-ea) and b (+-eb), rowwise."""
    return (np.abs(a) * eb + np.abs(b) * ea + 3 * EPS32 * np.abs(a * b)).sum(axis=1)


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
    tol = np.tile(2 * EPS32 * np.abs(scene), (count, 1))
    tol[:, 3] = EPS32 * abs(m.diffuse[3])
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
            vp = np.tile(unit(pos[:3]), (count, 1))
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
                e_att = att * ((kl * dd + 2 * kq * d * dd + 3 * EPS32 * q) / q + RCP_REL)
        if light.spot:
            sd = unit(light.spot_direction)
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
                  + 3 * EPS32 * (np.abs(a_prod) + xd[:, None] * np.abs(d_prod)
                               + z[:, None] * np.abs(s_prod)))
        factor = att * spot
        e_factor = att * e_spot + spot * e_att + EPS32 * factor
        color += factor[:, None] * term
        tol += factor[:, None] * e_term + e_factor[:, None] * (np.abs(term) + e_term)
        tol += 2 * EPS32 * np.abs(factor[:, None] * term)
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
    return validate_lighting(load_scene(SCENES / "lecture.toml"), backend, numerics).summary()
