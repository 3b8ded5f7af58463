"""What the teaching page computes, without the web server: each endpoint's work as a function
of a decoded JSON request, answered with a JSON-ready dict.

Everything runs on vpasm itself: `vpasm.check` and `vpasm.format` for the editor, the lecture
scene (examples/scenes/lecture.toml: its camera, light and [lecture] terms, the SphereShading
sphere `vpasm.scene.meshes.tetra_sphere` at the chosen depth) read by the scene-file rules of
`vpasm.scene.files`, pictures by `vpasm.scene.render`, the trace by `vpasm.trace`, and the
contributing instructions by `vpasm.asm.analysis.live_masks`. A request is checked like the
command line checks its input: the program by the assembler, the terms and the light as the
scene file's ``[lecture]`` and ``[light].direction`` (the same messages), and the page's own
keys here; limits on sizes and vertex counts come first. Every mistake is a `VPError`, which
the app turns into a JSON error.

Nothing is written anywhere but the `Workspace`, a temporary folder: a scene file names its
program by path, so the editor's text is written there for the scene reader to read.

A long computation (`render`, `pick`) passes checkpoints (`Work.check`): between its stages and
between the chunks of `CHUNK` vertices it runs the program over, so that the server can stop it
when its client has gone or its time is up; and it draws through `Work.gl`, which the server
points at the one thread its GL context lives on. The default `Work` checks nothing and draws
on the caller's thread.
"""

from __future__ import annotations

import base64
import dataclasses
import io
import math
import re
import shutil
import tempfile
import time
import tomllib
import weakref
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from functools import cache
from pathlib import Path
from typing import Any, Final, TypeVar

import numpy as np

from .. import format as format_program
from .. import parse, trace
from .._io import shipped, write_atomic
from ..asm.analysis import live_masks, usage
from ..asm.errors import Diagnostic, InputError, VPError
from ..asm.ir import Program
from ..asm.isa import ATTRIB_CANONICAL, OUTPUT_INDEX
from ..asm.parser import load
from ..asm.printer import format_instruction, format_src
from ..scene.files import SCENES, Scene, SceneObject, scene_from_dict
from ..scene.meshes import Mesh
from ..scene.render import DrawItem, error_image, rasterize
from ..scene.terms import LectureTerms
from ..sim import policies

#: The largest request body the server reads (bytes), and the longest program text (characters):
#: a program has at most 128 instructions, which fit in a few kilobytes even with comments.
MAX_BODY: Final = 256 * 1024
MAX_SOURCE: Final = 64 * 1024
#: The most vertices one request may run, and so the deepest sphere (12 * 4^depth vertices).
MAX_VERTICES: Final = 200_000
MAX_DEPTH: Final = max(d for d in range(10) if 12 * 4**d <= MAX_VERTICES)
DEFAULT_DEPTH: Final = 5  # the lecture scene's own sphere (12 288 vertices)
MIN_SIDE, MAX_SIDE, DEFAULT_SIDE = 64, 1024, 512
SHADINGS: Final = ("smooth", "flat", "wire")
NUMERICS: Final = policies.names()  # the command line's choices: every registered policy
VIEWS: Final = ("color", "difference")
#: The name scene-rule messages start with (``page: [lecture].n_s: expected ...``).
PAGE: Final = "page"
#: The I_l of the second panel, where the lecture's k_d I_l no longer saturates on its own.
HIGHLIGHT_I_L: Final = 1.0
#: Vertices per run of the program between two checkpoints (a depth-7 sphere is 12 chunks).
CHUNK: Final = 16384
T = TypeVar("T")


class RequestError(InputError):
    """A request the page's own rules refuse (a key, a type, a limit)."""


class TooLarge(RequestError):
    """A request over one of the size limits (HTTP 413)."""


class TimeLimit(VPError):
    """A computation that ran past the server's time limit and was stopped (HTTP 503)."""


class Abandoned(Exception):
    """The client went away: the computation was stopped (nobody is told)."""


class Work:
    """The checkpoints of one long computation (see the module's docstring): this one checks
    nothing and runs GL calls on the caller's thread."""

    def check(self) -> None:
        """Raise `Abandoned` or `TimeLimit` when the computation is to stop."""

    def gl(self, fn: Callable[..., T], *args: Any) -> T:
        """``fn(*args)``, GL drawing (any thread: `vpasm.sim.backends.gl.gl_context`), once the
    work is still wanted."""
        self.check()
        return fn(*args)


INLINE: Final = Work()


# --------------------------------------------------------------------------------------------
# the workspace
# --------------------------------------------------------------------------------------------


class Workspace:
    """The server's temporary folder, the one place it writes."""

    def __init__(self, root: str | Path | None = None) -> None:
        self._owned = root is None
        self.root = Path(tempfile.mkdtemp(prefix="vpasm-serve-") if root is None else root)
        # Removed at exit even when nobody calls close() (an app that never shut down).
        self._finalizer = weakref.finalize(self, shutil.rmtree, self.root, True) \
            if self._owned else None

    def program_folder(self) -> Path:
        """A new folder of its own for one request's program file (requests may overlap)."""
        return Path(tempfile.mkdtemp(prefix="request-", dir=self.root))

    def close(self) -> None:
        if self._finalizer is not None:
            self._finalizer()


# --------------------------------------------------------------------------------------------
# checking a request
# --------------------------------------------------------------------------------------------


def json_object(doc: Any, what: str = "the request") -> dict[str, Any]:
    if not isinstance(doc, dict):
        raise RequestError(f"{what} must be a JSON object, not {_kind(doc)}")
    return doc


def _kind(value: Any) -> str:
    if value is None:
        return "null"
    if isinstance(value, bool):
        return f"a boolean ({str(value).lower()})"
    if isinstance(value, str):
        return f"a string ({value[:24]!r})"
    if isinstance(value, int | float):
        return f"the number {value!r}"
    return {dict: "an object", list: "a list"}.get(type(value), type(value).__name__)


def only_keys(doc: dict[str, Any], allowed: tuple[str, ...], what: str) -> None:
    unknown = sorted(set(doc) - set(allowed))
    if unknown:
        raise RequestError(f"{what}: unknown key {unknown[0]!r}; the keys are "
                           + ", ".join(allowed))


def source_of(doc: dict[str, Any], key: str = "source") -> str:
    """The program text under ``key``: a string of at most `MAX_SOURCE` characters."""
    if key not in doc:
        raise RequestError(f"{key}: missing (the program text)")
    text = doc[key]
    if not isinstance(text, str):
        raise RequestError(f"{key}: expected the program text as a string, got {_kind(text)}")
    if len(text) > MAX_SOURCE:
        raise TooLarge(f"{key}: {len(text)} characters; the page takes programs of at most "
                       f"{MAX_SOURCE}")
    return text


def _whole(doc: dict[str, Any], key: str, lo: int, hi: int, default: int) -> int:
    value = doc.get(key, default)
    if isinstance(value, bool) or not isinstance(value, int):
        raise RequestError(f"{key}: expected a whole number {lo} to {hi}, got {_kind(value)}")
    if not lo <= value <= hi:
        raise RequestError(f"{key}: expected a whole number {lo} to {hi}, got {value}")
    return value


def _choice(doc: dict[str, Any], key: str, choices: tuple[str, ...]) -> str:
    value = doc.get(key, choices[0])
    if value not in choices:
        raise RequestError(f"{key}: expected one of {', '.join(choices)}, got {_kind(value)}")
    return str(value)


def _number(value: Any, what: str, lo: float, hi: float) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise RequestError(f"{what}: expected a number, got {_kind(value)}")
    try:
        number = float(value)
    except OverflowError:  # an integer past float64's range
        number = math.inf
    if not (math.isfinite(number) and lo <= number <= hi):
        raise RequestError(f"{what}: expected a number {lo:g} to {hi:g}, got "
                           f"{value!r:.40}")
    return number


@dataclass(frozen=True)
class SceneRequest:
    """What the scene view asks for: the program and how to draw the lecture scene with it.
    ``terms`` and ``light`` are passed to the scene reader as ``[lecture]`` and
    ``[light].direction``, which checks them."""

    source: str
    depth: int = DEFAULT_DEPTH
    shading: str = "smooth"
    numerics: str = policies.default()
    view: str = "color"
    size: int = DEFAULT_SIDE
    terms: Mapping[str, Any] = dataclasses.field(default_factory=dict)
    light: Any = None
    highlight: bool = True

    KEYS = ("source", "depth", "shading", "numerics", "view", "size", "terms", "light",
            "highlight")

    @classmethod
    def from_json(cls, doc: Any) -> SceneRequest:
        doc = json_object(doc)
        only_keys(doc, cls.KEYS, "the request")
        terms = json_object(doc.get("terms", {}), "terms")
        highlight = doc.get("highlight", True)
        if not isinstance(highlight, bool):
            raise RequestError(f"highlight: expected true or false, got {_kind(highlight)}")
        return cls(source=source_of(doc),
                   depth=_whole(doc, "depth", 0, MAX_DEPTH, DEFAULT_DEPTH),
                   shading=_choice(doc, "shading", SHADINGS),
                   numerics=_choice(doc, "numerics", NUMERICS),
                   view=_choice(doc, "view", VIEWS),
                   size=_whole(doc, "size", MIN_SIDE, MAX_SIDE, DEFAULT_SIDE),
                   terms=dict(terms), light=doc.get("light"), highlight=highlight)

    def as_json(self) -> dict[str, Any]:
        return {k: getattr(self, k) for k in self.KEYS}


@cache
def _lecture_scene_table() -> dict[str, Any]:
    return tomllib.loads((SCENES / "lecture.toml").read_text(encoding="utf-8"))


def lecture_defaults() -> dict[str, Any]:
    """The lecture scene's [lecture] terms and light direction: what the page starts from."""
    table = _lecture_scene_table()
    return {"terms": dict(table["lecture"]), "light": list(table["light"]["direction"]),
            "depth": DEFAULT_DEPTH, "size": DEFAULT_SIDE}


def build_scene(ws: Workspace, req: SceneRequest) -> Scene:
    """The lecture scene with the request's program (diagnostics name it ``program.vp``),
    sphere depth, terms and light, read and checked by the scene-file rules."""
    data = dict(_lecture_scene_table())
    data["mesh"] = {"kind": "tetra_sphere", "depth": req.depth}
    data["lecture"] = {**data["lecture"], **req.terms}
    if req.light is not None:
        data["light"] = {**data["light"], "direction": req.light}
    data["render"] = {**data.get("render", {}), "size": [req.size, req.size]}
    if _SURROGATE.search(req.source):
        # A lone surrogate cannot be written as UTF-8: the assembler names it (bad-character)
        # as `check` does, before there is any file.
        parse(req.source, "program.vp")
    folder = ws.program_folder()
    try:
        write_atomic(folder / "program.vp", req.source.encode("utf-8", "surrogateescape"))
        data["program"] = "program.vp"
        return scene_from_dict(data, PAGE, folder)
    finally:
        shutil.rmtree(folder, ignore_errors=True)


def with_intensity(scene: Scene, I_l: float) -> Scene:
    """``scene`` (read with [lecture] terms) with the light's intensity I_l changed: the light
    and material [lecture] stands for (`LectureTerms.apply`), the program, mesh and camera
    kept. I_l is taken as the scene file's rule takes it (a number >= 0)."""
    if not (math.isfinite(I_l) and I_l >= 0):
        raise InputError(f"I_l = {I_l!r}: the light's intensity is a number >= 0")
    m, light = scene.material, scene.lights[0]
    terms = LectureTerms(k_a=m.ambient[0], k_d=m.diffuse[0], k_s=m.specular[0],
                         I_a=scene.light_model.ambient[0], I_l=I_l, n_s=m.shininess)
    lit, material, model = terms.apply(light)
    return dataclasses.replace(scene, lights=(lit,), material=material,
                               light_model=dataclasses.replace(scene.light_model,
                                                               ambient=model.ambient))


# --------------------------------------------------------------------------------------------
# the editor: programs, check, fmt
# --------------------------------------------------------------------------------------------


def programs() -> dict[str, Any]:
    """The shipped programs/ for the editor's menu, the lecture's first."""
    files = sorted(shipped("programs").glob("*.vp"), key=lambda p: (p.name !=
                                                                   "lecture_lighting.vp", p.name))
    return {"default": "lecture_lighting.vp",
            "programs": [{"name": p.name, "text": p.read_text(encoding="utf-8")} for p in files]}


_LINES = re.compile(r"\r\n|\r|\n")  # where the assembler counts lines (§2.14.1.7)
_TOKEN = re.compile(r"[^\s,;]+")
_SURROGATE = re.compile("[\ud800-\udfff]")


def diagnostic_json(d: Diagnostic, source: str | Sequence[str]) -> dict[str, Any]:
    """A diagnostic with ``length``: how many characters from its column the page underlines
    (the token there, up to a space, comma or semicolon; 0 past the end of the line).
    ``source``: the program text, or its lines already split (`diagnostics_json`)."""
    lines = _LINES.split(source) if isinstance(source, str) else source
    line = lines[d.line - 1] if 1 <= d.line <= len(lines) else ""
    m = _TOKEN.match(line, max(d.column - 1, 0))
    return {**d.as_dict(), "length": len(m.group()) if m else 0}


def diagnostics_json(found: Sequence[Diagnostic], source: str) -> list[dict[str, Any]]:
    """`diagnostic_json` of each, the source split into lines once for all of them."""
    lines = _LINES.split(source) if found else []
    return [diagnostic_json(d, lines) for d in found]


def feeds(program: Program) -> dict[str, list[str]]:
    """For each output the program writes, each instruction's live mask towards it: which
    components of its destination that output depends on ('' for none)."""
    return {name: live_masks(program, [OUTPUT_INDEX[name]]) for name in usage(program).outputs}


def check(doc: Any) -> dict[str, Any]:
    """``vpasm check`` of the editor's text; when it is valid, also its instructions (line,
    canonical text) and which of them feed each output."""
    doc = json_object(doc)
    only_keys(doc, ("source",), "the request")
    source = source_of(doc)
    # One parse for both (`vpasm.check` and `vpasm.parse` are each this load).
    program, found, _ = load(source, "program.vp", comments=False)
    out: dict[str, Any] = {"ok": not any(d.severity == "error" for d in found),
                           "diagnostics": diagnostics_json(found, source)}
    if out["ok"] and program is not None:
        out["instructions"] = [{"line": ins.span.line, "text": format_instruction(ins)}
                               for ins in program.instructions]
        out["feeds"] = feeds(program)
        out["state_program"] = program.is_state_program
    return out


def fmt(doc: Any) -> dict[str, Any]:
    """``vpasm fmt``: the canonical text (comments kept)."""
    doc = json_object(doc)
    only_keys(doc, ("source",), "the request")
    return {"text": format_program(parse(source_of(doc), "program.vp"))}


# --------------------------------------------------------------------------------------------
# the scene view
# --------------------------------------------------------------------------------------------


def chunks(obj: SceneObject) -> list[SceneObject]:
    """``obj`` cut into objects of at most `CHUNK` vertices (the same placement; no
    triangles): a vertex program runs each vertex on its own, so running the pieces gives the
    values running the whole gives."""
    mesh, n = obj.mesh, obj.mesh.vertex_count
    if n <= CHUNK:
        return [obj]
    none = np.zeros((0, 3), np.int32)
    return [dataclasses.replace(
        obj, mesh=Mesh(mesh.positions[a:a + CHUNK], mesh.normals[a:a + CHUNK], none, mesh.name),
        colors=None if obj.colors is None else obj.colors[a:a + CHUNK])
        for a in range(0, n, CHUNK)]


def run_object(scene: Scene, obj: SceneObject, numerics: str,
               outputs: Sequence[str] | None = None, work: Work = INLINE
               ) -> dict[str, np.ndarray]:
    """`Scene.run` over ``obj``, a chunk at a time with a checkpoint before each."""
    parts = []
    for part in chunks(obj):
        work.check()
        parts.append(scene.run(part, numerics=numerics, outputs=outputs))
    if len(parts) == 1:
        return parts[0]
    return {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}


def draw(scene: Scene, outputs: Sequence[Mapping[str, np.ndarray]],
         shading: str | None = None) -> np.ndarray:
    """The picture `vpasm.scene.render.render_scene` draws from the outputs of each object:
    o[COL0] (black where the program writes none), o[BFC0] on back faces for a two-sided
    light model."""
    two_sided = scene.light_model.two_sided
    items = []
    for obj, result in zip(scene.objects, outputs, strict=True):
        n = obj.mesh.vertex_count
        front = result.get("COL0", np.tile(np.array([0, 0, 0, 1], np.float32), (n, 1)))
        items.append(DrawItem(result["HPOS"], front, obj.mesh.indices, shading or obj.shading,
                              result.get("BFC0") if two_sided else None))
    r = scene.render
    return rasterize(items, r.size, background=r.background, provoking_vertex=r.provoking_vertex,
                     cull=r.cull, two_sided=two_sided, samples=r.samples)


def render_panel(scene: Scene, numerics: str, shading: str, work: Work = INLINE
                 ) -> tuple[np.ndarray, list[dict[str, np.ndarray]]]:
    """The scene's picture and each object's outputs: the vertex stage here, a chunk at a
    time, then the drawing."""
    outputs = [run_object(scene, obj, numerics, work=work) for obj in scene.objects]
    return work.gl(draw, scene, outputs, shading), outputs


def png_data_url(image: np.ndarray) -> str:
    """An (h, w, 3) uint8 picture as a PNG ``data:`` URL (fast zlib level: the page is live)."""
    from PIL import Image

    buf = io.BytesIO()
    Image.fromarray(np.ascontiguousarray(image, dtype=np.uint8)).save(buf, format="PNG",
                                                                     compress_level=1)
    return "data:image/png;base64," + base64.b64encode(buf.getvalue()).decode("ascii")


def clipping(scene: Scene, outputs: Mapping[str, np.ndarray]) -> dict[str, Any]:
    """Why a panel saturates: the applet's terms at their peaks, and how many vertices the
    program lit above 1 (§2.14.1.5 clamps o[COL0] to [0, 1] before the colours are
    interpolated, so everything above 1 shows as the same white)."""
    light, material = scene.lights[0], scene.material
    ambient = float(material.ambient[0] * scene.light_model.ambient[0])
    diffuse = float(material.diffuse[0] * light.diffuse[0])
    specular = float(material.specular[0] * light.specular[0])
    out: dict[str, Any] = {"I_l": float(light.diffuse[0]), "ambient": ambient,
                           "diffuse_peak": diffuse, "specular_peak": specular}
    # N.L from which ambient + diffuse alone reaches 1 (None: it never does).
    out["white_from"] = (1.0 - ambient) / diffuse if diffuse > 0 and ambient + diffuse > 1 \
        else None
    col = outputs.get("COL0")
    if col is None:
        out.update(vertices=0, above_one=0, max=None)
    else:
        rgb = np.asarray(col[:, :3], dtype=np.float64)
        with np.errstate(invalid="ignore"):
            above = int(np.count_nonzero((rgb > 1.0).any(axis=1)))
        finite = rgb[np.isfinite(rgb)]
        out.update(vertices=int(rgb.shape[0]), above_one=above,
                   max=float(finite.max()) if finite.size else None)
    out["text"] = _clip_text(out)
    return out


def _clip_text(c: Mapping[str, Any]) -> str:
    head = f"I_l = {c['I_l']:g}: "
    if c["max"] is None:
        return head + "the program writes no o[COL0]."
    share = c["above_one"] / max(c["vertices"], 1)
    counted = (f"{c['above_one']} of {c['vertices']} vertices ({share:.0%}) have o[COL0] "
               "above 1, which §2.14.1.5 clamps to 1 before the colours are interpolated")
    peak = c["ambient"] + c["diffuse_peak"]
    if c["white_from"] is not None:
        return (head + f"k_a·I_a + k_d·I_l = {c['ambient']:g} + {c['diffuse_peak']:g} = "
                f"{peak:g} > 1, so a vertex is white wherever N·L ≥ {c['white_from']:.2f} before "
                f"the specular term adds anything: the highlight drowns. {counted}.")
    return (head + f"k_a·I_a + k_d·I_l = {peak:g} ≤ 1: diffuse light alone never saturates, "
            f"so the specular highlight shows. {counted}.")


@dataclass(frozen=True)
class _Shares:
    """`vpasm.scene.render.error_image`'s input (`VertexErrors`): per vertex, the share of the
    spec's error envelope the policy's o[COL0] uses against exact's (tolerance 1)."""

    errors: tuple[tuple[str, np.ndarray], ...]
    tolerances: tuple[tuple[str, np.ndarray], ...]


def difference(scene: Scene, numerics: str, got: Mapping[str, np.ndarray],
               work: Work = INLINE) -> tuple[np.ndarray, dict[str, Any]]:
    """The heat map of o[COL0] under ``numerics`` against ``exact``: each vertex's largest
    |difference| over the bound `vpasm.verify.tolerance.output_bounds` puts on one side's
    distance from the exact value (blue none, yellow the whole envelope, red beyond)."""
    from ..sim.runtime import prepare
    from ..verify.tolerance import output_bounds

    if "COL0" not in got:
        raise InputError("the difference view compares o[COL0], which this program never "
                         "writes")
    obj = scene.objects[0]
    exact = run_object(scene, obj, policies.reference(), ["COL0"], work)["COL0"]
    constants, sides = scene.constants(obj), []
    for part in chunks(obj):
        work.check()
        inputs = prepare(scene.program, scene.vertex_attributes(part), constants, ["COL0"],
                         policies.reference(), part.mesh.vertex_count)
        sides.append(output_bounds(inputs)[0][OUTPUT_INDEX["COL0"]])
    side = np.concatenate(sides) / 2.0
    with np.errstate(all="ignore"):
        diff = np.abs(got["COL0"].astype(np.float64) - exact)[:, :3]
        share = np.where(diff == 0, 0.0, diff / side[:, :3])
    share = np.where(np.isnan(share), np.inf, share).max(axis=1)
    n = share.shape[0]
    image = work.gl(error_image, scene, _Shares((("COL0", share),), (("COL0", np.ones(n)),)))
    finite = diff[np.isfinite(diff)]
    worst = int(np.argmax(share)) if n else None
    stats = {"numerics": numerics, "max_abs": float(finite.max()) if finite.size else 0.0,
             "max_share": float(share.max()) if n else 0.0, "worst_vertex": worst,
             "differing": int(np.count_nonzero(diff.max(axis=1) > 0)) if n else 0,
             "vertices": n}
    return image, stats


def render(ws: Workspace, doc: Any, work: Work = INLINE) -> dict[str, Any]:
    """The scene view: the program over the sphere, drawn as `render_scene` draws it (and at
    `HIGHLIGHT_I_L`), or the heat map against exact."""
    started = time.perf_counter()
    req = SceneRequest.from_json(doc)
    scene = build_scene(ws, req)
    image, (outputs,) = render_panel(scene, req.numerics, req.shading, work)
    out: dict[str, Any] = {"request": req.as_json(), "size": list(image.shape[1::-1]),
                           "vertices": scene.objects[0].mesh.vertex_count,
                           "outputs": list(scene.outputs)}
    if req.view == "difference":
        image, stats = difference(scene, req.numerics, outputs, work)
        out["panels"] = [{"title": f"|{req.numerics} − exact| over the spec's envelope",
                          "image": png_data_url(image)}]
        out["difference"] = stats
        out["compute_ms"] = 1000 * (time.perf_counter() - started)
        return out
    panels = [{"title": f"I_l = {scene.lights[0].diffuse[0]:g}",
               "image": png_data_url(image), "clip": clipping(scene, outputs)}]
    if req.highlight:
        work.check()
        second = with_intensity(scene, HIGHLIGHT_I_L)
        image2, (outputs2,) = render_panel(second, req.numerics, req.shading, work)
        work.check()
        panels.append({"title": f"I_l = {HIGHLIGHT_I_L:g}", "image": png_data_url(image2),
                       "clip": clipping(second, outputs2)})
    out["panels"] = panels
    out["compute_ms"] = 1000 * (time.perf_counter() - started)  # the server's share of a round trip
    return out


# --------------------------------------------------------------------------------------------
# the vertex inspector
# --------------------------------------------------------------------------------------------


def _floats(v: Any) -> Any:
    return v if isinstance(v, int) else [float(x) for x in v]


def nearest_vertex(hpos: np.ndarray, indices: np.ndarray, size: tuple[int, int], x: float,
                   y: float) -> int | None:
    """The vertex nearest pixel (x, y) (top row 0) on the surface drawn there: the triangle
    under the pixel nearest the eye (depth as the depth test compares it) says which way the
    visible surface faces, and of the corners of the triangles facing that way the one nearest
    the pixel is picked; off the surface, the vertex nearest on screen (nearest the eye among
    equals). Vertices behind the eye or not finite are never picked."""
    w = hpos[:, 3].astype(np.float64)
    with np.errstate(all="ignore"):
        ndc = hpos[:, :3].astype(np.float64) / w[:, None]
    ok = np.isfinite(ndc).all(axis=1) & (w > 0)
    if not ok.any():
        return None
    sx = (ndc[:, 0] + 1.0) / 2.0 * size[0]
    sy = (1.0 - ndc[:, 1]) / 2.0 * size[1]
    tri = np.asarray(indices, dtype=np.intp).reshape(-1, 3)
    tri = tri[ok[tri].all(axis=1)]
    if tri.size:
        ax, ay = sx[tri[:, 0]], sy[tri[:, 0]]
        e1x, e1y = sx[tri[:, 1]] - ax, sy[tri[:, 1]] - ay
        e2x, e2y = sx[tri[:, 2]] - ax, sy[tri[:, 2]] - ay
        px, py = x - ax, y - ay
        with np.errstate(all="ignore"):
            area = e1x * e2y - e1y * e2x
            u = (px * e2y - py * e2x) / area  # barycentric weights of corners 1 and 2
            v = (e1x * py - e1y * px) / area
        inside = (area != 0) & (u >= 0) & (v >= 0) & (u + v <= 1)
        if inside.any():
            z = ndc[tri, 2]
            depth = (1 - u - v) * z[:, 0] + u * z[:, 1] + v * z[:, 2]
            front = np.flatnonzero(inside)[np.argmin(depth[inside])]
            # The nearest corner may be a neighbour's: take the corners of every triangle
            # facing the way the one under the pixel faces (on the sphere, the visible half).
            corners = np.unique(tri[area * np.sign(area[front]) > 0])
            return int(corners[np.argmin(np.hypot(sx[corners] - x, sy[corners] - y))])
    index = np.flatnonzero(ok)
    d = np.hypot(sx[index] - x, sy[index] - y)
    near = index[d <= d.min() + 0.5]
    return int(near[np.argmin(ndc[near, 2])])


def pick(ws: Workspace, doc: Any, work: Work = INLINE) -> dict[str, Any]:
    """The vertex nearest the clicked pixel, its inputs and its `trace`, with the live masks of
    each instruction towards each output (the contributing instructions)."""
    doc = json_object(doc)
    req = SceneRequest.from_json({k: v for k, v in doc.items() if k not in ("x", "y")})
    for k in ("x", "y"):
        if k not in doc:
            raise RequestError(f"{k}: missing (the clicked pixel)")
    x = _number(doc["x"], "x", 0.0, float(req.size))
    y = _number(doc["y"], "y", 0.0, float(req.size))
    scene = build_scene(ws, req)
    obj = scene.objects[0]
    hpos = run_object(scene, obj, req.numerics, ["HPOS"], work)["HPOS"]
    work.check()
    vertex = nearest_vertex(hpos, obj.mesh.indices, scene.render.size, x, y)
    if vertex is None:
        raise InputError("no vertex of the sphere is in front of the camera: the program's "
                         "o[HPOS] puts every vertex behind the eye or at NaN")
    attributes = {k: (np.asarray(v)[vertex] if np.ndim(v) == 2 else v)
                  for k, v in scene.vertex_attributes(obj).items()}
    steps = trace(scene.program, attributes, scene.constants(obj), req.numerics)
    h = hpos[vertex].astype(np.float64)
    at = [float((h[0] / h[3] + 1) / 2 * scene.render.size[0]),
          float((1 - h[1] / h[3]) / 2 * scene.render.size[1])]
    instructions = scene.program.instructions
    rows = []
    for s in steps:
        ins = instructions[s.index]
        scalar = ins.info.scalar_source
        name = "A0.x" if ins.opcode == "ARL" else ins.dst.register_text()
        pair = s.changed.get(name)  # (before, after); None: the write changed nothing
        rows.append({
            "index": s.index, "line": s.line, "text": s.text, "mask": s.mask,
            "reads": [{"source": format_src(src, scalar), "value": _floats(v)}
                      for src, v in zip(ins.srcs, s.operands, strict=True)],
            "result": _floats(s.result),
            "writes": {"register": name, "before": None if pair is None else _floats(pair[0]),
                       "after": None if pair is None else _floats(pair[1]),
                       "changed": pair is not None},
        })
    return {"request": req.as_json(), "vertex": vertex, "at": at, "numerics": req.numerics,
            "inputs": {f"v[{ATTRIB_CANONICAL.get(k, k)}]":
                       _floats(np.asarray(v, dtype=np.float64).reshape(-1))
                       for k, v in sorted(attributes.items())},
            "steps": rows, "feeds": feeds(scene.program)}


__all__ = ["CHUNK", "INLINE", "MAX_BODY", "MAX_DEPTH", "MAX_SOURCE", "MAX_VERTICES", "Abandoned",
           "RequestError", "SceneRequest", "TimeLimit", "TooLarge", "Work", "Workspace",
           "build_scene", "check", "chunks", "diagnostic_json", "diagnostics_json", "difference",
           "draw", "feeds", "fmt", "json_object", "lecture_defaults", "nearest_vertex",
           "only_keys", "pick", "programs", "render", "render_panel", "run_object", "source_of",
           "with_intensity"]
