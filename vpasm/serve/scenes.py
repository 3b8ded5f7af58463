"""The page's scene menu: every shipped scene file (examples/scenes/*.toml: the lecture scene,
the lighting applet, SphereShading, the spotlight) drawn with its own objects, lights and
controls, and the editor's program in place of the file's.

A request names the scene and may change what the scene file says: the [lecture] terms and
switches (the applet's ``attenuation`` among them), the sphere depth of a scene whose mesh is
the tetrahedron sphere, the light's position (a scene with a positional light: the applet's
light "at the crosshair"), or a click on the picture, which moves that light to the clicked
point at its own depth. Everything is checked by the scene-file rules (`scene_from_dict`), so
a mistake reads as it would in a file. The lecture scene's two-panel view stays
`vpasm.serve.core.render`'s; this module draws any scene as one picture.

A scene the page cannot draw with the program given (a program the scene's layout of c[]
cannot feed, one that writes no o[HPOS] ...) is answered with ``cannot``: the sentence the
page shows in place of the picture.
"""

from __future__ import annotations

import math
import shutil
import tomllib
from functools import cache
from pathlib import Path
from typing import Any, Final

import numpy as np

from .._io import write_atomic
from ..asm.errors import VPError
from ..scene.files import SCENES, Scene, scene_from_dict
from ..scene.layouts import BUILTIN_PROGRAMS
from ..scene.render import render_scene
from ..sim import policies
from ..sim.numerics import NAMES
from .core import (
    MAX_DEPTH,
    MAX_SIDE,
    MIN_SIDE,
    SHADINGS,
    RequestError,
    Workspace,
    _kind,
    json_object,
    only_keys,
    png_data_url,
    source_of,
)

#: The shipped scenes the menu offers, in the menu's order (file stem -> title).
MENU: Final = {"lecture": "the lecture scene", "lighting_applet": "the lighting applet",
               "sphere_shading": "SphereShading.c", "spotlight": "the spotlight"}
PAGE: Final = "page"
KEYS: Final = ("scene", "source", "numerics", "shading", "depth", "size", "terms",
               "light_position", "click")


@cache
def _table(scene_id: str) -> dict[str, Any]:
    return tomllib.loads((SCENES / f"{scene_id}.toml").read_text(encoding="utf-8"))


def scene_id(doc: dict[str, Any]) -> str:
    value = doc.get("scene", "lecture")
    if value not in MENU:
        raise RequestError(f"scene: expected one of {', '.join(MENU)}, got {_kind(value)}")
    return str(value)


def program_text(table: dict[str, Any]) -> tuple[str, str]:
    """The scene file's program: (its name, its text), a built-in's text included."""
    spec = table["program"]
    if spec.startswith("builtin:"):
        return spec, BUILTIN_PROGRAMS[spec.removeprefix("builtin:")]
    return Path(spec).name, (SCENES / spec).read_text(encoding="utf-8")


def _light_kind(table: dict[str, Any]) -> str:
    light = table.get("light", {})
    if "spot_cutoff" in light:
        return "spot"
    return "point" if "position" in light and light["position"][3] != 0 else "directional"


def listing() -> dict[str, Any]:
    """The menu: each scene's name, program (the editor loads it), controls and objects."""
    out = []
    for sid, title in MENU.items():
        t = _table(sid)
        name, text = program_text(t)
        out.append({
            "id": sid, "title": title, "name": t.get("name", sid), "program_name": name,
            "program": text, "terms": dict(t.get("lecture", {})), "light": _light_kind(t),
            "light_position": t.get("light", {}).get("position"),
            "depth": t.get("mesh", {}).get("depth") if t.get("mesh", {}).get("kind") ==
            "tetra_sphere" else None,
            "size": t.get("render", {}).get("size", [512, 512]),
            "objects": [o.get("name", f"object {k}") for k, o in
                        enumerate(t.get("objects", [{}]))],
            "shadings": sorted({o.get("shading", "smooth") for o in t.get("objects", [{}])}),
        })
    return {"scenes": out, "default": "lecture"}


def _vector(value: Any, what: str, n: int) -> list[float]:
    if not isinstance(value, list) or len(value) != n or any(
            isinstance(x, bool) or not isinstance(x, int | float) or not math.isfinite(x)
            for x in value):
        raise RequestError(f"{what}: expected a list of {n} finite numbers, got {_kind(value)}")
    return [float(x) for x in value]


def scene_data(doc: dict[str, Any]) -> tuple[str, dict[str, Any]]:
    """The scene file's table with the request's changes (not yet checked by the scene
    rules): (scene id, table)."""
    sid = scene_id(doc)
    data = {k: (dict(v) if isinstance(v, dict) else v) for k, v in _table(sid).items()}
    terms = json_object(doc.get("terms", {}), "terms")
    if terms:
        if "lecture" not in data:
            raise RequestError(f"terms: the scene {sid} has no [lecture] terms to change")
        data["lecture"] = {**data["lecture"], **terms}
    if "depth" in doc:
        depth = doc["depth"]
        if data.get("mesh", {}).get("kind") != "tetra_sphere":
            raise RequestError(f"depth: the scene {sid} draws no tetrahedron sphere")
        if isinstance(depth, bool) or not isinstance(depth, int) or not 0 <= depth <= MAX_DEPTH:
            raise RequestError(f"depth: expected a whole number 0 to {MAX_DEPTH}, got "
                               f"{_kind(depth)}")
        data["mesh"] = {**data["mesh"], "depth": depth}
    if "size" in doc:
        size = doc["size"]
        if isinstance(size, bool) or not isinstance(size, int) or not MIN_SIDE <= size <= \
                MAX_SIDE:
            raise RequestError(f"size: expected a whole number {MIN_SIDE} to {MAX_SIDE}, got "
                               f"{_kind(size)}")
        w, h = data.get("render", {}).get("size", [512, 512])
        data["render"] = {**data.get("render", {}),
                          "size": [size, max(MIN_SIDE, round(size * h / w))]}
    if "light_position" in doc:
        if _light_kind(data) == "directional":
            raise RequestError(f"light_position: the scene {sid}'s light is directional")
        xyz = _vector(doc["light_position"], "light_position", 3)
        data["light"] = {**data["light"], "position": [*xyz, 1.0]}
    return sid, data


def build(ws: Workspace, doc: dict[str, Any], source: str) -> Scene:
    """The scene with the request's changes and ``source`` as its program, checked by the
    scene-file rules (messages start with ``page``)."""
    _, data = scene_data(doc)
    folder = ws.program_folder()
    try:
        write_atomic(folder / "program.vp", source.encode("utf-8", "surrogateescape"))
        data["program"] = "program.vp"
        return scene_from_dict(data, PAGE, folder)
    finally:
        shutil.rmtree(folder, ignore_errors=True)


def to_pixel(scene: Scene, point: np.ndarray) -> list[float] | None:
    """Where a world-space point lands on the picture (top row 0), or None behind the eye."""
    clip = scene.projection @ scene.view @ np.append(np.asarray(point, np.float64), 1.0)
    if clip[3] <= 0:
        return None
    w, h = scene.render.size
    return [float((clip[0] / clip[3] + 1) / 2 * w), float((1 - clip[1] / clip[3]) / 2 * h)]


def moved_light(scene: Scene, at: list[float], x: float, y: float) -> list[float]:
    """The light moved to the clicked pixel (``x``, ``y``), keeping its distance along the
    view direction: the point of the eye's ray through the pixel at the light's eye-space
    depth."""
    w, h = scene.render.size
    ndc = np.array([2 * x / w - 1, 1 - 2 * y / h])
    view, proj = scene.view, scene.projection
    depth = (view @ np.append(np.asarray(at, np.float64), 1.0))[2]  # eye z (negative)
    inverse = np.linalg.inv(proj)
    # Two points of the ray in eye space (the near and far planes), then the one at `depth`.
    near = inverse @ np.array([*ndc, -1.0, 1.0])
    far = inverse @ np.array([*ndc, 1.0, 1.0])
    near, far = near[:3] / near[3], far[:3] / far[3]
    t = (depth - near[2]) / (far[2] - near[2]) if far[2] != near[2] else 0.0
    eye = near + t * (far - near)
    world = np.linalg.inv(view) @ np.append(eye, 1.0)
    return [float(c) for c in world[:3] / world[3]]


def _click(doc: dict[str, Any], size: tuple[int, int]) -> tuple[float, float]:
    x, y = _vector(doc["click"], "click", 2)
    if not (0 <= x <= size[0] and 0 <= y <= size[1]):
        raise RequestError(f"click: ({x:g}, {y:g}) is off the {size[0]}x{size[1]} picture")
    return x, y


def render(ws: Workspace, doc: Any) -> dict[str, Any]:
    """One shipped scene drawn with the editor's program: its picture, and where its
    positional light is (world and picture: the applet's crosshair). A ``click`` moves that
    light first; ``cannot`` says why a scene cannot be drawn with the program given."""
    doc = json_object(doc)
    only_keys(doc, KEYS, "the request")
    source = source_of(doc)
    numerics = doc.get("numerics", policies.default())
    if numerics not in NAMES:
        raise RequestError(f"numerics: expected one of {', '.join(NAMES)}, got "
                           f"{_kind(numerics)}")
    shading = doc.get("shading")
    if shading is not None and shading not in SHADINGS:
        raise RequestError(f"shading: expected one of {', '.join(SHADINGS)} (or none: each "
                           f"object's own), got {_kind(shading)}")
    sid, table = scene_data(doc)
    out: dict[str, Any] = {"scene": sid, "request": doc, "title": MENU[sid], "cannot": None,
                           "light_kind": _light_kind(table)}
    try:
        scene = build(ws, {k: v for k, v in doc.items() if k != "click"}, source)
        if "click" in doc:
            if out["light_kind"] == "directional":
                raise RequestError(f"click: the scene {sid}'s light is directional; a click "
                                   "moves a positional light")
            x, y = _click(doc, scene.render.size)
            position = table["light"]["position"]
            if "light_position" in doc:
                position = [*doc["light_position"], 1.0]
            moved = moved_light(scene, position[:3], x, y)
            doc = {**{k: v for k, v in doc.items() if k != "click"}, "light_position": moved}
            out["request"] = doc
            scene = build(ws, doc, source)
        result = render_scene(scene, numerics=numerics, shading=shading)
    except RequestError:
        raise
    except VPError as exc:
        out["cannot"] = (f"The page cannot show {MENU[sid]} with this program: {exc}")
        out["panels"] = []
        return out
    light = doc.get("light_position") or (table["light"]["position"][:3]
                                          if out["light_kind"] != "directional" else None)
    out["light_position"] = light
    out["crosshair"] = to_pixel(scene, np.asarray(light)) if light is not None else None
    out["size"] = list(scene.render.size)
    out["vertices"] = [o.mesh.vertex_count for o in scene.objects]
    out["objects"] = [o.name for o in scene.objects]
    out["panels"] = [{"title": scene.name, "image": png_data_url(result.image)}]
    return out


def pick(ws: Workspace, doc: Any) -> dict[str, Any]:
    """The vertex nearest the clicked pixel over every object of the scene: (object,
    vertex)."""
    from .core import nearest_vertex

    doc = json_object(doc)
    click = doc.get("click")
    rest = {k: v for k, v in doc.items() if k not in ("click", "shading")}
    only_keys(rest, KEYS, "the request")
    scene = build(ws, rest, source_of(doc))
    if click is None:
        raise RequestError("click: missing (the clicked pixel)")
    x, y = _click(doc, scene.render.size)
    numerics = doc.get("numerics", policies.default())
    best: tuple[float, int, int] | None = None
    for k, obj in enumerate(scene.objects):
        hpos = scene.run(obj, numerics=numerics, outputs=["HPOS"])["HPOS"]
        v = nearest_vertex(hpos, obj.mesh.indices, scene.render.size, x, y)
        if v is None:
            continue
        h = hpos[v].astype(np.float64)
        at = ((h[0] / h[3] + 1) / 2 * scene.render.size[0],
              (1 - h[1] / h[3]) / 2 * scene.render.size[1])
        d = math.hypot(at[0] - x, at[1] - y)
        if best is None or d < best[0]:
            best = (d, k, v)
    if best is None:
        raise RequestError("no vertex of the scene is in front of the camera")
    return {"object": best[1], "vertex": best[2]}


__all__ = ["MENU", "build", "listing", "moved_light", "pick", "render", "scene_data",
           "to_pixel"]
