"""The OpenGL fixed-function lighting equation in float64, independent of any program, with the
error a conforming float32 implementation may make, and the validation of a scene's lighting
program against it.

* `fixed_function`: the equation at every vertex and its per-vertex tolerance, carried through
  the equation from the spec's precision clauses (`vpasm.verify.tolerance`'s EPS32, RCP_REL,
  APPX);
* `validate_lighting`: runs a scene's program and compares o[COL0] and, with two-sided
  lighting, o[BFC0], with a witness: the equation (``against="equation"``) or OpenGL's own
  fixed-function lighting on Mesa (``against="mesa"``, `vpasm.verify.mesa`), where Mesa's
  known departures from the GL spec (`DEPARTURES`, spec/MESA.md) are named at their vertices
  and not failed; `validate_lighting_both` judges one run by both. `LightingReport.summary()`
  is the text `vpasm validate-lighting` prints; `lecture_validation_summary` is the main
  job's; `compare_with_mesa` the three panels of `vpasm render --compare mesa`.

The scene's terms (`Light`, `Material`, `LightModel`) are `vpasm.scene.terms`'; everything is in
eye space, as there.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Final

import numpy as np
from numpy.typing import NDArray

from ..asm.errors import InputError
from ..scene.files import SCENES, Scene, load_scene
from ..scene.render import Comparison
from ..scene.terms import Light, LightModel, Material, unit
from ..sim import policies
from .tolerance import APPX, EPS32, RCP_REL

F64 = NDArray[np.float64]

__all__ = [
    "AGAINST",
    "DEPARTURES",
    "EPS_VEC",
    "WITNESSES",
    "BothReports",
    "Departure",
    "LightingReport",
    "VertexLighting",
    "VertexNote",
    "WorstVertex",
    "compare_with_mesa",
    "fixed_function",
    "lecture_validation_summary",
    "mesa_colors",
    "validate_lighting",
    "validate_lighting_both",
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
# validating a scene's program against a witness: the equation, or Mesa's fixed function
# --------------------------------------------------------------------------------------------

#: What a program's colours are judged against: vpasm's float64 reading of the GL lighting
#: equation (`fixed_function`), or OpenGL's own fixed-function pipeline on Mesa
#: (`vpasm.verify.mesa`); ``both`` judges against each and reports them side by side.
WITNESSES: Final = ("equation", "mesa")
AGAINST: Final = (*WITNESSES, "both")

#: How many vertices a report names per kind of note, and of the failing ones.
EXAMPLES: Final = 8

#: A difference between Mesa and a program past ordinary float32 noise (on ordinary vertices
#: they agree within 3e-6 on the shipped scenes, 2.8e-5 over random set-ups): where it shows,
#: the departures are looked for even within tolerance.
_NOTEWORTHY: Final = 1e-4

#: ln(FLT_MAX): a power whose logarithm is past it is infinite in float32.
_LOG_FLT_MAX: Final = math.log(float(np.finfo(np.float32).max))

#: Where two float64 readings of a threshold (n.VP = 0, the cone's edge) count as on it: a few
#: float32 roundings of values of order 1.
_ON_THRESHOLD: Final = 1e-5


@dataclass(frozen=True)
class Departure:
    """A kind of vertex at which Mesa and a correct program may differ (spec/MESA.md):
    ``departure`` True for Mesa departing from the GL specification, False for a vertex where
    GL allows either answer (a switch within rounding of its threshold, a degenerate vertex)."""

    key: str
    trigger: str
    mesa: str
    spec: str
    departure: bool


DEPARTURES: Final[dict[str, Departure]] = {d.key: d for d in (
    Departure("shininess_zero", "shininess 0 with attenuation or a spotlight",
              "specular x (n.VP)^(n.VP): its generated vertex program leaves n.VP in LIT's "
              "exponent", "specular x max(n.h, 0)^0 = specular x 1", True),
    Departure("spot_cutoff", "a vertex exactly on a spotlight's cutoff",
              "dark: its cone test is strict (cos > cos(cutoff))",
              "lit: inside the cone where -VP.s >= cos(cutoff)", True),
    Departure("overflow", "a highlight past float32's range (n.h > 1 from an unnormalized "
              "normal, a high shininess) times a spotlight's or attenuation's 0",
              "NaN: its power overflows to infinity and 0 x infinity is NaN",
              "the real product: 0 where the spot factor is 0", True),
    Departure("threshold", "n.VP or the cone test within rounding of its threshold",
              "the other side of the switch", "either side is right at float32 precision",
              False),
    Departure("degenerate", "a vertex at a point light, or at a local viewer's eye",
              "some colour", "undefined: VP or the eye vector has no direction", False),
)}


@dataclass(frozen=True)
class VertexNote:
    """A vertex where the witness (Mesa) differs from the program beyond tolerance for a
    reason `DEPARTURES` names, while the program agrees with the float64 equation: not a
    failure. ``witness`` is Mesa's colour, ``expected`` the equation's."""

    kind: str
    object_index: int
    object_name: str
    output: str
    vertex: int
    program: tuple[float, ...]
    witness: tuple[float, ...]
    expected: tuple[float, ...]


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


def _vec(v: Sequence[float]) -> str:
    return "(" + ", ".join(f"{x:.6g}" for x in v) + ")"


@dataclass(frozen=True)
class LightingReport:
    """`validate_lighting`'s findings. ``errors``/``tolerances`` hold, per object and output,
    the per-vertex max over RGBA of |clamp(program) - clamp(expected)| and its tolerance (at a
    vertex a note excuses, the tolerance is raised to its error). ``against`` names the
    witness (``equation`` or ``mesa``), ``witness`` says what it is; ``failing_vertices`` the
    first `EXAMPLES` failing (object, output, vertex); ``notes`` the first `EXAMPLES`
    vertices of each kind in ``note_counts`` (Mesa departures, either-side vertices)."""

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
    against: str = "equation"
    witness: str = "the OpenGL lighting equation in float64"
    failing_vertices: tuple[tuple[int, str, int], ...] = ()
    notes: tuple[VertexNote, ...] = ()
    note_counts: tuple[tuple[str, int], ...] = ()

    @property
    def passed(self) -> bool:
        return self.failing == 0

    def _where(self, object_index: int, name: str) -> str:
        return f" of object {object_index + 1} ({name})" if self.objects > 1 else ""

    def summary(self) -> str:
        w = self.worst
        mesa = self.against == "mesa"
        verdict = ("PASS: every vertex within its tolerance" if self.passed else
                   f"FAIL: {self.failing} of {self.vertices} vertex colours beyond tolerance")
        what = "Mesa" if mesa else "expected"
        lines = [
            f"lighting validation of {self.program.rsplit('/', 1)[-1]} ({self.scene}), "
            f"backend {self.backend}, numerics {self.numerics}: {self.vertices} vertices",
            f"  against {self.witness}",
            f"  max error {self.max_error:.3g}, mean error {self.mean_error:.3g} "
            f"(colours clamped to [0, 1]; tolerance per vertex up to {self.max_tolerance:.3g})",
            f"  {'worst' if not self.passed else 'largest error at'} vertex {w.vertex}"
            + self._where(w.object_index, w.object_name)
            + f" (o[{w.output}])" + (" outside the notes below" if self.note_counts else "")
            + f": error {w.error:.3g}, tolerance {w.tolerance:.3g}",
            f"    object position {_vec(w.position)}, normal {_vec(w.normal)}",
            f"    eye position {_vec(w.eye_position)}, eye normal {_vec(w.eye_normal)}",
            f"    n.VP {_vec(w.n_dot_vp)}, n.h {_vec(w.n_dot_h)}",
            f"    program {_vec(w.program)}, {what} {_vec(w.expected)}",
        ]
        if self.failing_vertices:
            shown = ", ".join(f"{v}" + (f" (object {o + 1})" if self.objects > 1 else "")
                              + f" o[{out}]" for o, out, v in self.failing_vertices)
            more = self.failing - len(self.failing_vertices)
            lines.append(f"  failing vertices: {shown}" + (f" and {more} more" if more > 0
                                                             else ""))
        for kind, count in self.note_counts:
            d = DEPARTURES[kind]
            head = ("Mesa departs from the GL spec" if d.departure else
                    "either side is right")
            lines.append(f"  {head} at {count} vertex colour{'s' if count != 1 else ''}, "
                         f"not failures ({kind}: {d.trigger}): Mesa gives {d.mesa}; GL says "
                         f"{d.spec}; the program is on the spec's side (the float64 equation)")
            for note in (n for n in self.notes if n.kind == kind):
                lines.append(f"    vertex {note.vertex}"
                             + self._where(note.object_index, note.object_name)
                             + f" (o[{note.output}]): program {_vec(note.program)}, Mesa "
                             f"{_vec(note.witness)}, equation {_vec(note.expected)}")
        lines.append(
            "  tolerance: twice a conforming float32 program's (the program's error and "
            "Mesa's), each as below, and Mesa's float32 result rounded once" if mesa else
            "  tolerance: float32 rounding toward zero along the equation (2^-23 per "
            "operation), RSQ/RCP to 2^-22, LIT's power as EXP/LOG to 2^-11")
        if mesa:
            lines.append("    the program's: float32 rounding toward zero along the equation "
                         "(2^-23 per operation), RSQ/RCP to 2^-22, LIT's power to 2^-11")
        lines.append(f"  {verdict}")
        return "\n".join(lines)

    def as_dict(self) -> dict[str, Any]:
        """The report as plain values (``vpasm validate-lighting --json``)."""
        w = self.worst
        return {
            "scene": self.scene, "program": self.program, "backend": self.backend,
            "numerics": self.numerics, "against": self.against, "witness": self.witness,
            "vertices": self.vertices, "passed": self.passed, "failing": self.failing,
            "max_error": self.max_error, "mean_error": self.mean_error,
            "max_tolerance": self.max_tolerance,
            "worst": {k: getattr(w, k) for k in w.__dataclass_fields__},
            "failing_vertices": [{"object": o, "output": out, "vertex": v}
                                 for o, out, v in self.failing_vertices],
            "notes": {kind: count for kind, count in self.note_counts},
            "noted_vertices": [{k: getattr(n, k) for k in n.__dataclass_fields__}
                               for n in self.notes],
        }


@dataclass(frozen=True)
class BothReports:
    """`validate_lighting_both`: the same program output judged by both witnesses."""

    equation: LightingReport
    mesa: LightingReport

    @property
    def passed(self) -> bool:
        return self.equation.passed and self.mesa.passed

    def summary(self) -> str:
        e, m = self.equation, self.mesa
        rows = [("", "equation (float64)", "Mesa fixed function"),
                ("max error", f"{e.max_error:.3g}", f"{m.max_error:.3g}"),
                ("mean error", f"{e.mean_error:.3g}", f"{m.mean_error:.3g}"),
                ("max tolerance", f"{e.max_tolerance:.3g}", f"{m.max_tolerance:.3g}"),
                ("failing", str(e.failing), str(m.failing)),
                ("not failures (notes)", str(sum(c for _, c in e.note_counts)),
                 str(sum(c for _, c in m.note_counts))),
                ("result", "PASS" if e.passed else "FAIL", "PASS" if m.passed else "FAIL")]
        width = max(len(r[0]) for r in rows)
        col = max(len(r[1]) for r in rows)
        table = "\n".join(f"  {a.ljust(width)}  {b.ljust(col)}  {c}" for a, b, c in rows)
        verdict = ("PASS: every vertex within its tolerance against both witnesses"
                   if self.passed else "FAIL: beyond tolerance against "
                   + " and ".join(n for n, r in (("the equation", e), ("Mesa", m))
                                  if not r.passed))
        return "\n\n".join([table, e.summary(), m.summary(), verdict])

    def as_dict(self) -> dict[str, Any]:
        return {"passed": self.passed, "equation": self.equation.as_dict(),
                "mesa": self.mesa.as_dict()}


class _Tally:
    """One witness's findings, gathered object by object and output by output."""

    def __init__(self, against: str, witness: str) -> None:
        self.against, self.witness = against, witness
        self.errors: list[tuple[str, np.ndarray]] = []
        self.tolerances: list[tuple[str, np.ndarray]] = []
        self.failing = 0
        self.max_tol = 0.0
        self.best: tuple[float, float] | None = None
        self.worst: WorstVertex | None = None
        self.failing_vertices: list[tuple[int, str, int]] = []
        self.notes: list[VertexNote] = []
        self.counts: dict[str, int] = {}


def _eye(modelview: np.ndarray, position: np.ndarray, normal: np.ndarray,
         normalize: bool) -> tuple[np.ndarray, np.ndarray]:
    eye_p = modelview[:3, :3] @ position.astype(float) + modelview[:3, 3]
    eye_n = np.linalg.inv(modelview).T[:3, :3] @ normal.astype(float)
    if normalize and np.linalg.norm(eye_n) > 0:
        eye_n = eye_n / np.linalg.norm(eye_n)
    return eye_p, eye_n


def _clamped_ratio(a: np.ndarray, b: np.ndarray, tol: np.ndarray
                   ) -> tuple[np.ndarray, np.ndarray]:
    """Per channel |clamp(a) - clamp(b)| (NaN: infinite) and its ratio to ``tol``."""
    with np.errstate(invalid="ignore"):
        diff = np.abs(np.clip(a, 0, 1) - np.clip(b, 0, 1))
    diff = np.where(np.isnan(diff), np.inf, diff)
    return diff, diff / np.maximum(tol, 1e-300)


def _explain(scene: Scene, obj_index: int, out: str, idx: np.ndarray, ref: VertexLighting,
             witness: np.ndarray, tol: np.ndarray) -> list[str]:
    """For each vertex ``idx`` where Mesa differs from a program that agrees with the
    equation: the `DEPARTURES` key that explains it, or "" (then it is a failure)."""
    obj = scene.objects[obj_index]
    mv = scene.view @ obj.model
    pos = np.asarray(obj.mesh.positions, dtype=np.float64)[idx, :3]
    nrm = np.asarray(obj.mesh.normals, dtype=np.float64)[idx, :3]
    back = out == "BFC0"
    m, lm = scene.material, scene.light_model
    eye_p = pos @ mv[:3, :3].T + mv[:3, 3]
    kinds = [""] * len(idx)

    bar = tol.max(axis=1)

    def matches(predicted: np.ndarray) -> np.ndarray:
        # Mesa's colour is the departure's: within rounding of it (or float32 noise, where a
        # switch's tolerance admits either side) and nearer to it than to the spec's, which
        # the departure must move.
        shift = _clamped_ratio(predicted, expected, tol)[0].max(axis=1)
        off = _clamped_ratio(witness, predicted, tol)[0].max(axis=1)
        return np.asarray((off <= np.maximum(bar, _NOTEWORTHY)) & (2 * off < shift))

    none = LightModel(ambient=(0.0, 0.0, 0.0, 0.0), local_viewer=lm.local_viewer,
                      two_sided=lm.two_sided, normalize=lm.normalize)
    dark = Material(ambient=(0.0,) * 4, diffuse=(0.0,) * 4, specular=m.specular,
                    emission=(0.0,) * 4, shininess=m.shininess)
    expected = ref.color[idx]
    found: dict[str, np.ndarray] = {key: np.zeros(len(idx), bool) for key in DEPARTURES}
    scale = 1.0 + float(np.abs(eye_p).max(initial=0.0))
    if lm.local_viewer:
        found["degenerate"] |= np.linalg.norm(eye_p, axis=1) <= 1e-6 * scale
    for k, light in enumerate(scene.lights):
        lp = np.asarray(light.position, dtype=np.float64)
        if light.infinite:
            vp = np.tile(unit(lp[:3]), (len(idx), 1))
        else:
            raw = lp[:3] / lp[3] - eye_p
            d = np.linalg.norm(raw, axis=1)
            found["degenerate"] |= d <= 1e-6 * (scale + float(np.abs(lp[:3] / lp[3]).max()))
            vp = raw / np.where(d > 0, d, 1.0)[:, None]
        x = ref.n_dot_vp[idx, k]
        found["threshold"] |= np.abs(x) <= _ON_THRESHOLD
        y = np.maximum(ref.n_dot_h[idx, k], 0.0)
        with np.errstate(divide="ignore"):
            huge = (x > 0) & (m.shininess * np.log(np.where(y > 0, y, 1.0)) > _LOG_FLT_MAX)
        found["overflow"] |= huge & ~np.isfinite(witness[:, :3]).all(axis=1)
        attenuated = not light.infinite and tuple(light.attenuation) != (1.0, 0.0, 0.0)
        if m.shininess == 0 and (light.spot or attenuated):
            # Mesa: the highlight scaled by (n.VP)^(n.VP) where GL has max(n.h, 0)^0 = 1.
            highlight = fixed_function(pos, nrm, [light], dark, none, modelview=mv,
                                       back=back).color
            with np.errstate(all="ignore"):
                power = np.where(x > 0, np.power(np.maximum(x, 0.0), x), 1.0)
            predicted = expected.copy()
            predicted[:, :3] += highlight[:, :3] * (power[:, None] - 1.0)
            found["shininess_zero"] |= matches(predicted)
        if light.spot:
            cos = -(vp @ unit(light.spot_direction))
            gap = np.abs(cos - math.cos(math.radians(light.spot_cutoff)))
            alone = fixed_function(pos, nrm, [light], m, none, modelview=mv, back=back).color
            unlit = expected.copy()
            unlit[:, :3] -= alone[:, :3]
            on_edge = gap <= 4 * EPS32
            found["spot_cutoff"] |= on_edge & matches(unlit)
            found["threshold"] |= gap <= _ON_THRESHOLD
    for key in ("degenerate", "overflow", "shininess_zero", "spot_cutoff", "threshold"):
        for i in np.flatnonzero(found[key]):
            kinds[i] = kinds[i] or key
    return kinds


def _judge(t: _Tally, scene: Scene, index: int, out: str, prog: np.ndarray,
           ref: VertexLighting, witness: np.ndarray | None) -> None:
    """Compare one object's output with one witness and add it to ``t``."""
    obj = scene.objects[index]
    mesh = obj.mesh
    if witness is None:
        expected, tolerance = ref.color, ref.tolerance
    else:
        # Mesa is a float32 implementation too: its error and the program's both count.
        expected, tolerance = witness, 2.0 * ref.tolerance + EPS32
    diff, ratio_all = _clamped_ratio(prog, expected, tolerance)
    err = diff.max(axis=1)
    ratio = ratio_all.max(axis=1)
    tol = tolerance[np.arange(len(err)), ratio_all.argmax(axis=1)] if len(err) else err
    beyond = ratio > 1.0
    excused = np.zeros(len(err), dtype=bool)
    # Mesa's vertices that differ past float32 noise, beyond tolerance or not (a cone edge's
    # tolerance admits either side): the departures are named wherever they show.
    noted = beyond | (err > _NOTEWORTHY) if witness is not None else np.zeros_like(beyond)
    if noted.any():
        assert witness is not None
        idx = np.flatnonzero(noted)
        on_spec = _clamped_ratio(prog[idx], ref.color[idx], ref.tolerance[idx])[1].max(
            axis=1) <= 1.0
        kinds = _explain(scene, index, out, idx[on_spec], ref, witness[idx[on_spec]],
                         tolerance[idx[on_spec]])
        for i, kind in zip(idx[on_spec], kinds, strict=True):
            if not kind:
                continue
            excused[i] = True
            if beyond[i]:
                # Excused: drawn at the tolerance, not beyond it; Mesa's NaN (infinitely far)
                # counts as the most two clamped colours can differ, 1.
                beyond[i] = False
                err[i] = min(err[i], 1.0)
                tol[i] = err[i]
                ratio[i] = 1.0
            t.counts[kind] = t.counts.get(kind, 0) + 1
            if sum(n.kind == kind for n in t.notes) < EXAMPLES:
                t.notes.append(VertexNote(kind, index, obj.name, out, int(i),
                                          tuple(prog[i].tolist()), tuple(witness[i].tolist()),
                                          tuple(ref.color[i].tolist())))
    t.failing += int(np.count_nonzero(beyond))
    for i in np.flatnonzero(beyond)[:max(0, EXAMPLES - len(t.failing_vertices))]:
        t.failing_vertices.append((index, out, int(i)))
    t.max_tol = max(t.max_tol, float(np.max(tol, initial=0.0)))
    t.errors.append((out, err))
    t.tolerances.append((out, tol))
    if not len(err):
        return
    # The worst vertex: the one most beyond its tolerance if any fails, else the one with
    # the largest error.
    plain = np.where(excused, -1.0, err) if not excused.all() else err
    i = int(np.argmax(np.where(beyond, ratio, 0.0))) if beyond.any() else int(np.argmax(plain))
    key = (float(beyond[i]), float(ratio[i] if beyond[i] else err[i]))
    if t.best is None or key > t.best:
        t.best = key
        modelview = scene.view @ obj.model
        eye_p, eye_n = _eye(modelview, mesh.positions[i], mesh.normals[i],
                            scene.light_model.normalize)
        t.worst = WorstVertex(
            index, obj.name, i, out, tuple(mesh.positions[i].tolist()),
            tuple(mesh.normals[i].tolist()), tuple(eye_p.tolist()), tuple(eye_n.tolist()),
            tuple(ref.n_dot_vp[i].tolist()), tuple(ref.n_dot_h[i].tolist()),
            tuple(prog[i].tolist()), tuple(expected[i].tolist()), float(err[i]), float(tol[i]))


def _report(t: _Tally, scene: Scene, backend: str, numerics: str) -> LightingReport:
    every = np.concatenate([e for _, e in t.errors]) if t.errors else np.zeros(0)
    if t.worst is None:
        raise InputError(f"{scene.source}: the scene has no vertices to validate")
    return LightingReport(
        scene=scene.name, program=scene.program_name, backend=backend, numerics=numerics,
        vertices=int(every.size), objects=len(scene.objects),
        max_error=float(every.max(initial=0.0)),
        mean_error=float(every.mean()) if every.size else 0.0, max_tolerance=t.max_tol,
        failing=t.failing, worst=t.worst, errors=tuple(t.errors),
        tolerances=tuple(t.tolerances), against=t.against, witness=t.witness,
        failing_vertices=tuple(t.failing_vertices), notes=tuple(t.notes),
        note_counts=tuple((k, t.counts[k]) for k in DEPARTURES if k in t.counts))


def _validate(scene: Scene, backend: str, numerics: str | None, witnesses: Sequence[str]
              ) -> list[LightingReport]:
    numerics = numerics or policies.default()
    for w in witnesses:
        if w not in WITNESSES:
            raise InputError(f"no witness {w!r} to validate against; expected one of "
                             + ", ".join(AGAINST))
    if not scene.layout.lit:
        raise InputError(f"{scene.source}: layout {scene.layout.name!r} describes no lighting: "
                         "nothing to validate")
    outputs = ["COL0"] + (["BFC0"] if scene.light_model.two_sided else [])
    tallies = []
    for w in witnesses:
        if w == "mesa":
            from .mesa import MesaUnavailable, mesa_available

            ok, why = mesa_available()
            if not ok:
                raise MesaUnavailable(why)
            tallies.append(_Tally(w, f"OpenGL's fixed-function lighting on {why} (feedback "
                                     "mode, per vertex)"))
        else:
            tallies.append(_Tally(w, "the OpenGL lighting equation in float64"))
    for index, obj in enumerate(scene.objects):
        result = scene.run(obj, backend=backend, numerics=numerics, outputs=outputs)
        modelview = scene.view @ obj.model
        gl: dict[str, np.ndarray] = {}
        if "mesa" in witnesses:
            from .mesa import gl_lighting

            gl = gl_lighting(obj.mesh.positions, obj.mesh.normals, scene.lights,
                             scene.material, scene.light_model, modelview,
                             sides=["back" if o == "BFC0" else "front" for o in outputs])
        for out in outputs:
            ref = fixed_function(obj.mesh.positions, obj.mesh.normals, scene.lights,
                                 scene.material, scene.light_model, modelview=modelview,
                                 back=out == "BFC0")
            prog = np.asarray(result[out], dtype=np.float64)
            for t in tallies:
                side = "back" if out == "BFC0" else "front"
                _judge(t, scene, index, out, prog, ref, gl[side] if t.against == "mesa"
                       else None)
    return [_report(t, scene, backend, numerics) for t in tallies]


def validate_lighting(scene: Scene, backend: str = "simd", numerics: str | None = None,
                      against: str = "equation") -> LightingReport:
    """Run ``scene``'s program over every object's mesh and compare o[COL0] (and o[BFC0] with
    two-sided lighting) with a witness: ``equation`` (`fixed_function` for the scene's lights
    and material, each vertex within its float32 tolerance) or ``mesa`` (OpenGL's
    fixed-function lighting on Mesa, `vpasm.verify.mesa`, within twice that tolerance; a
    vertex where Mesa departs from the GL spec and the program agrees with the equation is
    named in the report's notes, not failed: `DEPARTURES`, spec/MESA.md).

    Both sides are clamped to [0, 1] first, as §2.14.1.5 clamps the selected colour and OpenGL
    clamps a lit colour; clamping never widens a difference, so the tolerance stands.
    `vpasm.verify.mesa.MesaUnavailable` (one sentence) where no compatibility-profile GL runs."""
    if against == "both":
        raise InputError("against='both' gives two reports: use validate_lighting_both")
    return _validate(scene, backend, numerics, (against,))[0]


def validate_lighting_both(scene: Scene, backend: str = "simd", numerics: str | None = None
                           ) -> BothReports:
    """`validate_lighting` against the equation and against Mesa, on one run of the
    program."""
    equation, mesa = _validate(scene, backend, numerics, WITNESSES)
    return BothReports(equation, mesa)


def mesa_colors(scene: Scene) -> list[dict[str, np.ndarray]]:
    """OpenGL's fixed-function colours of every object's vertices on Mesa (``front``, and
    ``back`` with two-sided lighting), for the scene's lights, material and light model."""
    from .mesa import gl_lighting

    sides = ("front", "back") if scene.light_model.two_sided else ("front",)
    return [gl_lighting(obj.mesh.positions, obj.mesh.normals, scene.lights, scene.material,
                        scene.light_model, scene.view @ obj.model, sides=sides)
            for obj in scene.objects]


def compare_with_mesa(scene: Scene, backend: str = "simd", numerics: str | None = None, *,
                      shading: str | None = None, size: tuple[int, int] | None = None
                      ) -> Comparison:
    """The program's picture of ``scene``, OpenGL's fixed-function picture of it (Mesa's
    per-vertex lit colours, rasterized the same way) and their difference, labelled."""
    from ..scene.render import compare_images, render_colors, render_scene

    if not scene.layout.lit:
        raise InputError(f"{scene.source}: layout {scene.layout.name!r} describes no lighting: "
                         "OpenGL's fixed-function picture would light what the program does "
                         "not")
    if size is not None:
        scene = scene.resized(size)
    numerics = numerics or policies.default()
    program = render_scene(scene, backend=backend, numerics=numerics, shading=shading)
    fixed = render_colors(scene, mesa_colors(scene), shading=shading)
    name = scene.program_name.rsplit("/", 1)[-1]
    return compare_images(program.image, fixed, (f"{name} on {backend}", "Mesa fixed function"),
                          (f"program: {name} ({backend}, {numerics})",
                           "GL fixed function (Mesa)", "difference x16"))


def lecture_validation_summary(backend: str = "simd", numerics: str | None = None) -> str:
    """The lighting-validation summary of programs/lecture_lighting.vp under the lecture
    scene (examples/scenes/lecture.toml), for the main job."""
    return validate_lighting(load_scene(SCENES / "lecture.toml"), backend, numerics).summary()
