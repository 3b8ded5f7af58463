"""The stepper's one endpoint: a vertex traced through the editor's program, the machine at
every step (`vpasm.sim.tracing.Trace.as_json`: the register file with each value's bits,
what each step reads and writes, its ancestors, the first non-finite write).

The vertex is one of a scene's (the lecture scene as `vpasm.serve.core.build_scene` builds
it, any other shipped scene as `vpasm.serve.scenes.build` does: ``vertex`` of ``object``),
or an exercise's fixed inputs (``exercise``: the student's own program on them). The numbers
are `vpasm.trace`'s, so they are what ``vpasm trace --json`` prints for that vertex.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .. import parse, trace
from ..asm.isa import ATTRIB_CANONICAL
from ..sim import policies
from ..sim.numerics import NAMES
from . import core, exercises, scenes
from .core import RequestError, Workspace, _kind, json_object, source_of

#: What a request may hold beyond its scene's own keys.
OWN: tuple[str, ...] = ("scene", "vertex", "object", "exercise")


def _whole(doc: dict[str, Any], key: str, hi: int, default: int, what: str) -> int:
    value = doc.get(key, default)
    if isinstance(value, bool) or not isinstance(value, int):
        raise RequestError(f"{key}: expected a whole number, got {_kind(value)}")
    if not 0 <= value < hi:
        raise RequestError(f"{key}: {value} is not one of {what}'s (0 to {hi - 1})")
    return value


def _numerics(doc: dict[str, Any]) -> str:
    value = doc.get("numerics", policies.default())
    if value not in NAMES:
        raise RequestError(f"numerics: expected one of {', '.join(NAMES)}, got {_kind(value)}")
    return str(value)


def _exercise(doc: dict[str, Any]) -> dict[str, Any]:
    core.only_keys(doc, ("exercise", "source", "numerics"), "the request")
    e = exercises.program_exercise(doc["exercise"])
    numerics = _numerics(doc)
    program = parse(source_of(doc), "answer.vp")
    t = trace(program, dict(e.inputs), numerics=numerics)
    return {**t.as_json(), "exercise": e.id, "inputs": {f"v[{k}]": list(v) for k, v in
                                                        e.inputs.items()}}


def step(ws: Workspace, doc: Any) -> dict[str, Any]:
    """The trace of one vertex for the stepper (see the module's docstring)."""
    doc = json_object(doc)
    if "exercise" in doc:
        return _exercise(doc)
    sid = scenes.scene_id(doc)
    rest = {k: v for k, v in doc.items() if k not in OWN}
    if sid == "lecture":
        req = core.SceneRequest.from_json(rest)
        scene = core.build_scene(ws, req)
        numerics = req.numerics
    else:
        core.only_keys(rest, scenes.KEYS, "the request")
        numerics = _numerics(rest)
        keep = {k: v for k, v in rest.items() if k not in ("click", "shading", "numerics")}
        scene = scenes.build(ws, {**keep, "scene": sid}, source_of(rest))
    k = _whole(doc, "object", len(scene.objects), 0, f"the scene {sid}'s objects")
    obj = scene.objects[k]
    if "vertex" not in doc:
        raise RequestError("vertex: missing (which vertex to trace)")
    vertex = _whole(doc, "vertex", obj.mesh.vertex_count, 0, f"object {obj.name!r}'s vertices")
    attributes = {a: (np.asarray(v)[vertex] if np.ndim(v) == 2 else v)
                  for a, v in scene.vertex_attributes(obj).items()}
    t = trace(scene.program, attributes, scene.constants(obj), numerics)
    return {**t.as_json(), "scene": sid, "object": k, "vertex": vertex,
            "inputs": {f"v[{ATTRIB_CANONICAL.get(a, a)}]":
                       [float(x) for x in np.asarray(v, dtype=np.float64).reshape(-1)]
                       for a, v in sorted(attributes.items())}}


__all__ = ["step"]
