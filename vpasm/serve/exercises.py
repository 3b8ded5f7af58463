"""The lecture's class exercises (lecture 6: reflection vectors, the cross product, normalizing)
as vertex programs a student writes: each states its question, gives fixed inputs in v[], runs
the student's program with `vpasm.run` and compares the answer register with the answer
computed here in float64 (NumPy), within a tolerance the spec's precision allows (RSQ is good
to 2^-22, so normalizing costs a few float32 ulps).

Where the lecture asks for a short sequence (the two-instruction cross product, the
three-instruction normalize) the check also counts the instructions that compute the answer:
those `vpasm.asm.analysis.live_masks` finds live towards the answer register, MOVs not counted
(a program may read one v[] register per instruction, so copying inputs to temporaries is free).

The lecture's other questions are `ChoiceExercise`s: pictures rendered by vpasm (the sphere drawn
flat and smooth; one scene under a directional, a point and a spot light) and, per picture, the
student's pick among named answers, checked against the answer key kept here.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from functools import cache
from typing import Any, Final

import numpy as np

from .. import parse, run
from ..asm.analysis import live_masks, usage
from ..asm.isa import OUTPUT_INDEX
from ..sim import policies
from .core import NUMERICS, RequestError, json_object, only_keys, source_of

#: |answer - float64| allowed per component: relative to the answer's size, at least absolute.
TOLERANCE: Final = 1e-5


@dataclass(frozen=True)
class Exercise:
    """One exercise: ``inputs`` are v[] registers by name, the answer is ``components`` of
    o[``answer``], and ``expected`` computes it in float64 from the inputs."""

    id: str
    title: str
    question: str
    inputs: Mapping[str, tuple[float, ...]]
    answer: str
    components: str
    expected: Callable[[Mapping[str, np.ndarray]], np.ndarray]
    starter: str
    solution: str
    budget: int | None = None  # most non-MOV instructions that may compute the answer

    def as_json(self) -> dict[str, Any]:
        return {"id": self.id, "title": self.title, "question": self.question,
                "inputs": {f"v[{k}]": list(v) for k, v in self.inputs.items()},
                "answer": f"o[{self.answer}].{self.components}", "budget": self.budget,
                "starter": self.starter, "solution": self.solution}


def _vec(d: Mapping[str, np.ndarray], name: str) -> np.ndarray:
    return np.asarray(d[name], dtype=np.float64)[:3]


def _reflect_about(d: Mapping[str, np.ndarray]) -> np.ndarray:
    to_light, n = _vec(d, "TEX0"), _vec(d, "TEX1")
    return 2.0 * np.dot(to_light, n) * n - to_light


def _reflect_ray(d: Mapping[str, np.ndarray]) -> np.ndarray:
    a, n = _vec(d, "TEX0"), _vec(d, "TEX1")
    u = n / np.linalg.norm(n)
    return a - 2.0 * np.dot(a, u) * u


def _cross(d: Mapping[str, np.ndarray]) -> np.ndarray:
    return np.cross(_vec(d, "TEX0"), _vec(d, "TEX1"))


def _normalize(d: Mapping[str, np.ndarray]) -> np.ndarray:
    v = _vec(d, "TEX0")
    return v / np.linalg.norm(v)


def _triangle_normal(d: Mapping[str, np.ndarray]) -> np.ndarray:
    p0, p1, p2 = _vec(d, "TEX0"), _vec(d, "TEX1"), _vec(d, "TEX2")
    n = np.cross(p1 - p0, p2 - p0)
    return n / np.linalg.norm(n)


def _starter(comment: str, answer: str) -> str:
    return (f"!!VP1.0  # {comment}\nMOV o[HPOS], v[OPOS];\n# ... your instructions: the answer "
            f"goes to {answer}\nEND\n")


EXERCISES: Final[dict[str, Exercise]] = {e.id: e for e in (
    Exercise(
        "reflect", "The reflection vector r = 2 (l · n) n − l",
        "Draw and calculate the reflection vector r of l = (−1, 1) about the unit normal "
        "n = (0, 1) with r = 2 (l · n) n − l. l is in v[TEX0], n in v[TEX1] (z = 0); write r "
        "to o[TEX2].xy.",
        {"TEX0": (-1.0, 1.0, 0.0), "TEX1": (0.0, 1.0, 0.0)}, "TEX2", "xy", _reflect_about,
        _starter("r = 2 (l . n) n - l", "o[TEX2].xy"),
        "!!VP1.0  # r = 2 (l . n) n - l\n"
        "MOV o[HPOS], v[OPOS];\n"
        "MOV R0, v[TEX0];  # l\n"
        "MOV R1, v[TEX1];  # n\n"
        "DP3 R2.x, R0, R1;  # l . n\n"
        "ADD R2.x, R2.x, R2.x;  # 2 (l . n)\n"
        "MAD o[TEX2].xy, R2.x, R1, -R0;  # 2 (l . n) n - l\n"
        "END\n"),
    Exercise(
        "reflect-ray", "A ray reflected: r = a − 2 (a · n̂) n̂",
        "Let a = (4, −2) and n = (0, 3). What is r = a − 2 (a · n̂) n̂? n is not of unit "
        "length: normalize it first. a is in v[TEX0], n in v[TEX1] (z = 0); write r to "
        "o[TEX2].xy.",
        {"TEX0": (4.0, -2.0, 0.0), "TEX1": (0.0, 3.0, 0.0)}, "TEX2", "xy", _reflect_ray,
        _starter("r = a - 2 (a . n^) n^", "o[TEX2].xy"),
        "!!VP1.0  # r = a - 2 (a . n^) n^\n"
        "MOV o[HPOS], v[OPOS];\n"
        "MOV R0, v[TEX0];  # a\n"
        "MOV R1, v[TEX1];  # n\n"
        "DP3 R1.w, R1, R1;  # |n|^2\n"
        "RSQ R1.w, R1.w;  # 1 / |n|\n"
        "MUL R1.xyz, R1, R1.w;  # n^\n"
        "DP3 R2.x, R0, R1;  # a . n^\n"
        "ADD R2.x, R2.x, R2.x;  # 2 (a . n^)\n"
        "MAD o[TEX2].xy, -R2.x, R1, R0;  # a - 2 (a . n^) n^\n"
        "END\n"),
    Exercise(
        "cross", "The cross product in two instructions",
        "Compute u × v for u = (2, −1, 3) in v[TEX0] and v = (1, 4, −2) in v[TEX1], in two "
        "instructions (a MUL and a MAD with swizzles and a negation, as the lecture's | i j k | "
        "determinant); write it to o[TEX2].xyz. MOVs into temporaries are free (an instruction "
        "may read only one v[] register).",
        {"TEX0": (2.0, -1.0, 3.0), "TEX1": (1.0, 4.0, -2.0)}, "TEX2", "xyz", _cross,
        _starter("u x v in two instructions", "o[TEX2].xyz"),
        "!!VP1.0  # u x v\n"
        "MOV o[HPOS], v[OPOS];\n"
        "MOV R0, v[TEX0];  # u\n"
        "MOV R1, v[TEX1];  # v\n"
        "MUL R2, R0.zxyw, R1.yzxw;\n"
        "MAD o[TEX2].xyz, R0.yzxw, R1.zxyw, -R2;\n"
        "END\n", budget=2),
    Exercise(
        "normalize", "Normalize in three instructions",
        "Normalize v = (3, 4, 12) from v[TEX0] in three instructions (DP3, RSQ, MUL) and write "
        "the unit vector to o[TEX1].xyz.",
        {"TEX0": (3.0, 4.0, 12.0)}, "TEX1", "xyz", _normalize,
        _starter("v / |v| in three instructions", "o[TEX1].xyz"),
        "!!VP1.0  # v / |v|\n"
        "MOV o[HPOS], v[OPOS];\n"
        "MOV R0, v[TEX0];\n"
        "DP3 R0.w, R0, R0;  # |v|^2\n"
        "RSQ R0.w, R0.w;  # 1 / |v|\n"
        "MUL o[TEX1].xyz, R0, R0.w;\n"
        "END\n", budget=3),
    Exercise(
        "triangle-normal", "A triangle's unit normal",
        "The unit normal of the triangle p0 = (1, 0, 0), p1 = (0, 1, 0), p2 = (0, 0, 1) (in "
        "v[TEX0], v[TEX1], v[TEX2]), pointing out of its counter-clockwise side: "
        "normalize((p1 − p0) × (p2 − p0)). Write it to o[TEX3].xyz.",
        {"TEX0": (1.0, 0.0, 0.0), "TEX1": (0.0, 1.0, 0.0), "TEX2": (0.0, 0.0, 1.0)}, "TEX3",
        "xyz", _triangle_normal, _starter("normalize((p1 - p0) x (p2 - p0))", "o[TEX3].xyz"),
        "!!VP1.0  # normalize((p1 - p0) x (p2 - p0))\n"
        "MOV o[HPOS], v[OPOS];\n"
        "MOV R3, v[TEX0];  # p0\n"
        "ADD R0, v[TEX1], -R3;  # e1\n"
        "ADD R1, v[TEX2], -R3;  # e2\n"
        "MUL R2, R0.zxyw, R1.yzxw;\n"
        "MAD R2, R0.yzxw, R1.zxyw, -R2;  # e1 x e2\n"
        "DP3 R2.w, R2, R2;\n"
        "RSQ R2.w, R2.w;\n"
        "MUL o[TEX3].xyz, R2, R2.w;\n"
        "END\n", budget=7),
)}


@dataclass(frozen=True)
class ChoiceExercise:
    """A question about pictures: each picture (its label -> how it is drawn) gets one of
    ``options``; ``key`` is the right one per picture, ``why`` what tells them apart."""

    id: str
    title: str
    question: str
    options: tuple[str, ...]
    key: Mapping[str, str]
    why: str

    def as_json(self) -> dict[str, Any]:
        # The pictures themselves come from `choice_pictures` (drawn on first asking).
        return {"id": self.id, "kind": "choice", "title": self.title,
                "question": self.question, "options": list(self.options),
                "labels": list(self.key)}


def _scene_table(name: str) -> dict[str, Any]:
    import tomllib

    from ..scene.files import SCENES

    return tomllib.loads((SCENES / f"{name}.toml").read_text(encoding="utf-8"))


def _draw(data: dict[str, Any], shading: str | None = None) -> str:
    from ..scene.files import SCENES, scene_from_dict
    from ..scene.render import render_scene
    from .core import png_data_url

    scene = scene_from_dict(data, "exercise", SCENES)
    return png_data_url(render_scene(scene, shading=shading).image)


@cache
def pictures(exercise_id: str) -> tuple[tuple[str, str], ...]:
    """The pictures of a choice exercise as (label, PNG data URL), rendered once."""
    e = CHOICES[exercise_id]
    out = []
    for label, drawn in e.key.items():
        if exercise_id == "guess-shading":
            data = _scene_table("lecture")
            data["mesh"] = {"kind": "tetra_sphere", "depth": 3}
            # I_l = 1: at the lecture's 2 the lit half saturates to white and hides the facets.
            data["lecture"] = {**data["lecture"], "I_l": 1.0}
            data["render"] = {**data["render"], "size": [256, 256]}
            out.append((label, _draw(data, drawn.lower())))
        else:
            data = _scene_table("spotlight")
            light = dict(data["light"])
            if drawn != "spot":
                for k in ("spot_direction", "spot_cutoff", "spot_exponent"):
                    light.pop(k)
            if drawn == "directional":  # the light's direction, w = 0: no attenuation
                light.pop("attenuation")
                light["position"] = [*light["position"][:3], 0.0]
            data["light"] = light
            data["render"] = {**data["render"], "size": [256, 192]}
            out.append((label, _draw(data)))
    return tuple(out)


CHOICES: Final[dict[str, ChoiceExercise]] = {e.id: e for e in (
    ChoiceExercise(
        "guess-shading", "Guess FLAT / SMOOTH?",
        "The lecture's sphere drawn twice by the same program: which picture is constant "
        "(FLAT) shading, one colour per triangle, and which is interpolative (SMOOTH, "
        "Gouraud) shading, the vertex colours interpolated across each triangle?",
        ("FLAT", "SMOOTH"), {"A": "SMOOTH", "B": "FLAT"},
        "FLAT shows every triangle as one facet of one colour (GL takes it from one vertex); "
        "SMOOTH blends the three vertex colours, so the facets vanish except at the "
        "silhouette and the highlight is a soft blob spread over the triangles around it."),
    ChoiceExercise(
        "light-kinds", "Which light source?",
        "One torus over a floor, lit by a directional light (w = 0: parallel rays, no "
        "distance), a point light (w = 1: rays from one point, attenuated with distance) and "
        "a spotlight (a point light limited to a cone). Which picture is which?",
        ("directional", "point", "spot"), {"A": "spot", "B": "directional", "C": "point"},
        "A directional light lights the whole floor evenly (N·L is the same everywhere on a "
        "plane); a point light brightens the floor under it and fades with distance; a "
        "spotlight lights only the disc inside its cone, dark outside."),
)}


def listing() -> dict[str, Any]:
    return {"exercises": [*(e.as_json() for e in EXERCISES.values()),
                          *(e.as_json() for e in CHOICES.values())]}


def choice_pictures(exercise_id: str) -> dict[str, Any]:
    """A choice exercise's pictures: label and PNG data URL each."""
    if exercise_id not in CHOICES:
        raise RequestError(f"no choice exercise {exercise_id!r}; they are " + ", ".join(CHOICES))
    return {"id": exercise_id, "pictures": [{"label": label, "image": image}
                                            for label, image in pictures(exercise_id)]}


def program_exercise(exercise_id: Any) -> Exercise:
    """The program exercise called ``exercise_id`` (a `RequestError` naming the others)."""
    if exercise_id not in EXERCISES:
        raise RequestError(f"no program exercise {exercise_id!r}; they are "
                           + ", ".join(EXERCISES))
    return EXERCISES[exercise_id]


def check_choice(e: ChoiceExercise, doc: Any) -> dict[str, Any]:
    """Mark the picks (``choice``: picture label -> option) against the key."""
    doc = json_object(doc)
    only_keys(doc, ("choice",), "the request")
    picks = json_object(doc.get("choice"), "choice")
    for label, value in picks.items():
        if label not in e.key:
            raise RequestError(f"choice: no picture {label!r}; the pictures are "
                               + ", ".join(e.key))
        if value not in e.options:
            raise RequestError(f"choice.{label}: expected one of {', '.join(e.options)}, got "
                               f"{value!r}")
    missing = [label for label in e.key if label not in picks]
    if missing:
        raise RequestError(f"choice: pick an answer for picture {', '.join(missing)}")
    marks = {label: picks[label] == right for label, right in e.key.items()}
    right = all(marks.values())
    wrong = [f"{label} is {e.key[label]}, not {picks[label]}" for label, ok in marks.items()
             if not ok]
    message = ("right: " if right else "; ".join(wrong) + ". ") + e.why
    return {"id": e.id, "correct": right, "marks": marks, "message": message}


def counted_instructions(program: Any, answer: str) -> int:
    """The instructions, MOVs aside, that compute some component of o[``answer``]."""
    masks = live_masks(program, [OUTPUT_INDEX[answer]])
    return sum(1 for ins, m in zip(program.instructions, masks, strict=True)
               if m and ins.opcode != "MOV")


def check_exercise(exercise_id: str, doc: Any) -> dict[str, Any]:
    """Run the student's program on the exercise's inputs and mark the answer (a choice
    exercise: mark the picks)."""
    if exercise_id in CHOICES:
        return check_choice(CHOICES[exercise_id], doc)
    if exercise_id not in EXERCISES:
        raise RequestError(f"no exercise {exercise_id!r}; the exercises are "
                           + ", ".join([*EXERCISES, *CHOICES]))
    e = EXERCISES[exercise_id]
    doc = json_object(doc)
    only_keys(doc, ("source", "numerics"), "the request")
    numerics = doc.get("numerics", policies.default())
    if numerics not in NUMERICS:
        raise RequestError(f"numerics: expected one of {', '.join(NUMERICS)}")
    program = parse(source_of(doc), "answer.vp")
    comps = ["xyzw".index(c) for c in e.components]
    expected = e.expected({k: np.asarray(v) for k, v in e.inputs.items()})[comps]
    out: dict[str, Any] = {"id": e.id, "expected": expected.tolist(), "numerics": numerics,
                           "answer": f"o[{e.answer}].{e.components}", "budget": e.budget}
    written = usage(program).outputs.get(e.answer, "")
    missing = [c for c in e.components if c not in written]
    if missing:
        return {**out, "correct": False, "got": None, "instructions": None,
                "message": f"the program never writes o[{e.answer}].{''.join(missing)}, where "
                           "the answer goes"}
    result = run(program, dict(e.inputs), outputs=[e.answer], numerics=numerics)[e.answer]
    got = result[0, comps].astype(np.float64)
    with np.errstate(invalid="ignore"):
        error = float(np.max(np.abs(got - expected))) if np.isfinite(got).all() else np.inf
    allowed = TOLERANCE * max(1.0, float(np.max(np.abs(expected))))
    count = counted_instructions(program, e.answer)
    right = error <= allowed
    if not right:
        message = (f"o[{e.answer}].{e.components} = ({', '.join(f'{g:.7g}' for g in got)}), "
                   f"not the answer: off by {error:.3g}")
    elif e.budget is not None and count > e.budget:
        right = False
        message = (f"the right answer, in {count} instructions (MOVs not counted); the lecture "
                   f"does it in {e.budget}")
    else:
        message = (f"right: ({', '.join(f'{g:.7g}' for g in got)}), within {allowed:.1g} of "
                   f"the float64 answer, in {count} instruction{'s' if count != 1 else ''} "
                   "(MOVs not counted)")
    return {**out, "correct": right, "got": [float(g) for g in got], "error": error,
            "tolerance": allowed, "instructions": count, "message": message}
