"""Pictures of a scene: the chosen executor is the vertex stage, OpenGL (moderngl on a headless
context, Mesa llvmpipe here) rasterizes what it produced.

The GL side is a pass-through: clip position from o[HPOS]; colour from o[COL0], or from o[BFC0]
on back faces when the scene lights both sides (VERTEX_PROGRAM_TWO_SIDE_NV, selected with
gl_FrontFacing, i.e. by the sign of the window-space area, counter-clockwise front); both
clamped to [0, 1] before interpolation as §2.14.1.5 says; ``smooth`` (Gouraud) interpolation,
``flat`` (the provoking vertex's colour over the whole triangle, ``flat`` qualifiers with the
scene's first/last provoking-vertex convention, like glShadeModel(GL_FLAT)), or ``wire`` (each
triangle's three edges as lines, as SphereShading.c's GL_LINE_LOOP); depth test on.

Public: `rasterize` (draw arrays you give), `render_scene`, `draw_outputs` (a scene's
drawing of outputs you computed), `compare_backends`, `render_colors` (colours of another
vertex stage), `compare_images`, `write_png`,
`side_by_side`, `label`, `error_image` (false colour of a lighting validation) and
`render_sphere_shading` (the main job's SphereShading picture).
"""

from __future__ import annotations

import io
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Final

import numpy as np
from numpy.typing import NDArray

from ..asm.errors import InputError, VPError

if TYPE_CHECKING:
    from .files import Scene
    from .files import VertexErrors as LightingReport  # what verify.lighting's report holds

__all__ = [
    "Comparison",
    "DrawItem",
    "RenderResult",
    "compare_backends",
    "compare_images",
    "draw_outputs",
    "error_image",
    "label",
    "rasterize",
    "render_colors",
    "render_scene",
    "render_sphere_shading",
    "side_by_side",
    "write_png",
]

Image = NDArray[np.uint8]

_VERTEX_SHADER: Final = """\
#version 330
in vec4 in_pos;
in vec4 in_front;
in vec4 in_back;
{q} out vec4 v_front;
{q} out vec4 v_back;
void main() {{
    gl_Position = in_pos;                     // o[HPOS]
    v_front = clamp(in_front, 0.0, 1.0);      // §2.14.1.5: colours clamped to [0, 1]
    v_back = clamp(in_back, 0.0, 1.0);
}}
"""

_FRAGMENT_SHADER: Final = """\
#version 330
{q} in vec4 v_front;
{q} in vec4 v_back;
uniform int two_sided;
out vec4 color;
void main() {{
    color = (two_sided != 0 && !gl_FrontFacing) ? v_back : v_front;
}}
"""


@dataclass(frozen=True, eq=False)
class DrawItem:
    """What one draw call needs: (n, 4) clip positions and front (and back) colours, the
    (T, 3) triangle corner indices, and ``smooth``, ``flat`` or ``wire``."""

    hpos: np.ndarray
    front: np.ndarray
    indices: np.ndarray
    shading: str = "smooth"
    back: np.ndarray | None = None


def _gl() -> Any:
    """The GL backend's headless context, current on this thread under its lock (a context
    manager): one context per process, so that the vertex stage on ``gl`` and the rasterizer
    never fight over which context is current."""
    from ..sim.backends.gl import gl_context

    return gl_context()


_PROGRAMS: dict[tuple[int, str], Any] = {}
_PARKING: dict[int, Any] = {}


def _park(ctx: Any) -> None:
    """Bind a small framebuffer that lives as long as the context before releasing ours:
    moderngl re-binds the framebuffer bound before when it creates one, and binding a deleted
    one is GL_INVALID_OPERATION."""
    if id(ctx) not in _PARKING:
        _PARKING[id(ctx)] = ctx.simple_framebuffer((1, 1))
    _PARKING[id(ctx)].use()


def _program(ctx: Any, qualifier: str) -> Any:
    key = (id(ctx), qualifier)
    if key not in _PROGRAMS:
        _PROGRAMS[key] = ctx.program(vertex_shader=_VERTEX_SHADER.format(q=qualifier),
                                     fragment_shader=_FRAGMENT_SHADER.format(q=qualifier))
    return _PROGRAMS[key]


def _edges(indices: np.ndarray) -> np.ndarray:
    """Each triangle's closed outline (a-b, b-c, c-a) as line-segment indices."""
    tri = np.asarray(indices, dtype=np.int32).reshape(-1, 3)
    return tri[:, [0, 1, 1, 2, 2, 0]].reshape(-1)


def _f32(a: np.ndarray, n: int, what: str) -> bytes:
    arr = np.ascontiguousarray(a, dtype=np.float32)
    if arr.shape != (n, 4):
        raise InputError(f"{what}: expected ({n}, 4) values, got {arr.shape}")
    return arr.tobytes()


def rasterize(items: Sequence[DrawItem], size: tuple[int, int], *,
              background: Sequence[float] = (0.0, 0.0, 0.0, 1.0), provoking_vertex: str = "last",
              cull: str = "none", two_sided: bool = False, samples: int = 0) -> Image:
    """Draw ``items`` into a ``size`` = (width, height) picture; returns (height, width, 3)
    uint8 RGB, top row first. ``two_sided``: o[BFC0] (``back``) on back-facing triangles."""
    import moderngl

    width, height = (int(size[0]), int(size[1]))
    if not (1 <= width <= 8192 and 1 <= height <= 8192):
        raise InputError(f"picture size {width}x{height}: each side must be 1 to 8192 pixels")
    if (isinstance(samples, bool) or not isinstance(samples, int | np.integer) or samples < 0
            or samples & (samples - 1)):
        # GL takes 0 or a power of two (moderngl: "the number of samples is invalid").
        raise InputError(f"samples={samples!r}: multisampling takes 0 (none) or a power of "
                         "two (1, 2, 4, ...) samples per pixel")
    samples = int(samples)
    with _gl() as ctx:
        if samples > ctx.max_samples:
            raise InputError(f"{samples} samples per pixel asked for; this GL offers at most "
                             f"{ctx.max_samples}")
        owned: list[Any] = []
        ctx.error  # noqa: B018 - reading glGetError clears a stale error of an earlier caller
        try:
            color_rb = ctx.renderbuffer((width, height), 4, samples=samples)
            depth_rb = ctx.depth_renderbuffer((width, height), samples=samples)
            fbo = ctx.framebuffer([color_rb], depth_rb)
            owned += [fbo, color_rb, depth_rb]
            fbo.use()
            bg = tuple(float(x) for x in background) + (1.0,) * (4 - len(background))
            fbo.clear(*bg[:4], depth=1.0)
            ctx.enable(moderngl.DEPTH_TEST)
            ctx.depth_func = "<"
            ctx.front_face = "ccw"
            if cull != "none":
                ctx.enable(moderngl.CULL_FACE)
                ctx.cull_face = cull
            ctx.provoking_vertex = (moderngl.FIRST_VERTEX_CONVENTION if provoking_vertex ==
                                    "first" else moderngl.LAST_VERTEX_CONVENTION)
            for item in items:
                n = int(np.shape(item.hpos)[0])
                if n == 0:
                    continue
                prog = _program(ctx, "flat" if item.shading == "flat" else "smooth")
                # Lines have no facing: they always take the front colours (§2.14.1.5).
                prog["two_sided"].value = int(two_sided and item.shading != "wire")
                back = item.back if item.back is not None else item.front
                buffers = {"in_pos": ctx.buffer(_f32(item.hpos, n, "o[HPOS]")),
                           "in_front": ctx.buffer(_f32(item.front, n, "o[COL0]")),
                           "in_back": ctx.buffer(_f32(back, n, "o[BFC0]"))}
                owned += buffers.values()
                idx = np.asarray(item.indices, dtype=np.int64).reshape(-1, 3)
                if idx.size and (idx.min() < 0 or idx.max() >= n):
                    raise InputError(f"triangle indices must lie in 0..{n - 1}")
                order = _edges(idx) if item.shading == "wire" else idx.reshape(-1)
                ibo = ctx.buffer(np.ascontiguousarray(order, dtype=np.int32).tobytes())
                owned.append(ibo)
                content = [(buf, "4f", name) for name, buf in buffers.items() if name in prog]
                vao = ctx.vertex_array(prog, content, index_buffer=ibo, index_element_size=4)
                owned.append(vao)
                vao.render(moderngl.LINES if item.shading == "wire" else moderngl.TRIANGLES)
            target = fbo
            if samples:
                plain_rb = ctx.renderbuffer((width, height), 4)
                target = ctx.framebuffer([plain_rb])
                owned += [target, plain_rb]
                ctx.copy_framebuffer(target, fbo)
            data = target.read(components=3, alignment=1)
            error = ctx.error
            if error != "GL_NO_ERROR":
                raise VPError(f"OpenGL reported {error} while drawing")
        finally:
            _park(ctx)
            ctx.disable(moderngl.DEPTH_TEST | moderngl.CULL_FACE)
            ctx.provoking_vertex = moderngl.LAST_VERTEX_CONVENTION
            for obj in reversed(owned):
                obj.release()
    image = np.frombuffer(data, dtype=np.uint8).reshape(height, width, 3)
    return np.ascontiguousarray(image[::-1])


# --------------------------------------------------------------------------------------------
# scenes
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class RenderResult:
    """A picture and, per object, the program outputs it was drawn from."""

    image: Image
    outputs: tuple[dict[str, np.ndarray], ...]

    def _repr_png_(self) -> bytes:
        """Jupyter: the picture."""
        from .._display import png_bytes

        return png_bytes(self.image)


def render_scene(scene: Scene, *, backend: str = "simd", numerics: str | None = None,
                 shading: str | None = None, size: tuple[int, int] | None = None,
                 samples: int | None = None) -> RenderResult:
    """Run ``scene``'s program over every object on ``backend`` and rasterize the outputs.
    ``shading`` overrides every object's; ``size`` the picture's (the aspect follows)."""
    if size is not None:
        scene = scene.resized(size)
    items = []
    outputs = []
    two_sided = scene.light_model.two_sided
    for obj in scene.objects:
        result = scene.run(obj, backend=backend, numerics=numerics)
        outputs.append(result)
        n = obj.mesh.vertex_count
        front = result.get("COL0", np.tile(np.array([0, 0, 0, 1], np.float32), (n, 1)))
        items.append(DrawItem(result["HPOS"], front, obj.mesh.indices, shading or obj.shading,
                              result.get("BFC0") if two_sided else None))
    r = scene.render
    image = rasterize(items, r.size, background=r.background,
                      provoking_vertex=r.provoking_vertex, cull=r.cull, two_sided=two_sided,
                      samples=r.samples if samples is None else samples)
    return RenderResult(image, tuple(outputs))


def draw_outputs(scene: Scene, outputs: Sequence[Mapping[str, np.ndarray]], *,
                 shading: str | None = None) -> Image:
    """Rasterize program outputs you computed (one {"HPOS": ..., "COL0": ...} per object of
    ``scene``, in its order) with the scene's own render settings, as `render_scene` draws its
    own runs: o[COL0] black where the program writes none, o[BFC0] on back faces when the
    scene lights both sides. For measuring a picture against another from the same scene."""
    if len(outputs) != len(scene.objects):
        raise InputError(f"{scene.source}: {len(outputs)} sets of outputs for "
                         f"{len(scene.objects)} objects")
    two_sided = scene.light_model.two_sided
    items = []
    for obj, result in zip(scene.objects, outputs, strict=True):
        if "HPOS" not in result:
            raise InputError(f"{scene.source}: object {obj.name!r}: no o[HPOS] to draw")
        n = obj.mesh.vertex_count
        front = result.get("COL0", np.tile(np.array([0, 0, 0, 1], np.float32), (n, 1)))
        items.append(DrawItem(result["HPOS"], front, obj.mesh.indices, shading or obj.shading,
                              result.get("BFC0") if two_sided else None))
    r = scene.render
    return rasterize(items, r.size, background=r.background,
                     provoking_vertex=r.provoking_vertex, cull=r.cull, two_sided=two_sided,
                     samples=r.samples)


@dataclass(frozen=True, eq=False)
class Comparison:
    """Two renderings of one scene and their difference (per pixel, max over RGB);
    ``labels``, when given, are written on the three panels of `image`."""

    first: Image
    second: Image
    difference: NDArray[np.int16]
    backends: tuple[str, str]
    labels: tuple[str, str, str] | None = None

    @property
    def max_difference(self) -> int:
        return int(self.difference.max(initial=0))

    @property
    def differing_pixels(self) -> int:
        return int(np.count_nonzero(self.difference))

    def image(self) -> Image:
        """first | second | the difference (x16, white = 16 levels or more), side by side."""
        diff = np.clip(self.difference.astype(np.int32) * 16, 0, 255).astype(np.uint8)
        panels = [self.first, self.second, np.repeat(diff[..., None], 3, axis=2)]
        if self.labels is not None:
            panels = [label(im, text) for im, text in zip(panels, self.labels, strict=True)]
        return side_by_side(panels)

    def summary(self) -> str:
        total = self.difference.size
        return (f"{self.backends[0]} vs {self.backends[1]}: max pixel difference "
                f"{self.max_difference}/255, {self.differing_pixels} of {total} pixels differ "
                f"({100.0 * self.differing_pixels / max(total, 1):.3f}%)")


def compare_backends(scene: Scene, backend: str = "simd", other: str = "gl", *,
                     numerics: str | None = None, shading: str | None = None,
                     size: tuple[int, int] | None = None) -> Comparison:
    """Render ``scene`` with the vertex stage on ``backend`` and on ``other``."""
    a = render_scene(scene, backend=backend, numerics=numerics, shading=shading, size=size)
    b = render_scene(scene, backend=other, numerics=numerics, shading=shading, size=size)
    diff = np.abs(a.image.astype(np.int16) - b.image.astype(np.int16)).max(axis=2)
    return Comparison(a.image, b.image, diff, (backend, other))


def render_colors(scene: Scene, colors: Sequence[Mapping[str, np.ndarray]], *,
                  shading: str | None = None, size: tuple[int, int] | None = None) -> Image:
    """The scene drawn with the colours given per object (``{"front": (n, 4)}``, and
    ``"back"`` with two-sided lighting) at the fixed-function transform's positions (P M v in
    float64, rounded once), not the program's: a picture of another vertex stage, such as
    OpenGL's own fixed-function lighting (`vpasm.verify.lighting.compare_with_mesa`)."""
    if size is not None:
        scene = scene.resized(size)
    if len(colors) != len(scene.objects):
        raise InputError(f"{len(colors)} colour sets for {len(scene.objects)} objects")
    two_sided = scene.light_model.two_sided
    items = []
    for obj, given in zip(scene.objects, colors, strict=True):
        n = obj.mesh.vertex_count
        pos = np.c_[np.asarray(obj.mesh.positions, dtype=np.float64)[:, :3], np.ones(n)]
        hpos = (pos @ (scene.projection @ scene.view @ obj.model).T).astype(np.float32)
        items.append(DrawItem(hpos, given["front"], obj.mesh.indices, shading or obj.shading,
                              given.get("back") if two_sided else None))
    r = scene.render
    return rasterize(items, r.size, background=r.background,
                     provoking_vertex=r.provoking_vertex, cull=r.cull, two_sided=two_sided,
                     samples=r.samples)


def compare_images(first: Image, second: Image, names: tuple[str, str],
                   labels: tuple[str, str, str] | None = None) -> Comparison:
    """Two pictures of one size and their difference (per pixel, max over RGB)."""
    if first.shape != second.shape:
        raise InputError(f"pictures of {first.shape[1]}x{first.shape[0]} and "
                         f"{second.shape[1]}x{second.shape[0]} cannot be compared")
    diff = np.abs(first.astype(np.int16) - second.astype(np.int16)).max(axis=2)
    return Comparison(first, second, diff, names, labels)


# --------------------------------------------------------------------------------------------
# images
# --------------------------------------------------------------------------------------------


def side_by_side(images: Sequence[Image], gap: int = 0, fill: int = 255) -> Image:
    """Images left to right (top-aligned, the shorter padded with ``fill``)."""
    height = max(im.shape[0] for im in images)
    parts = []
    for k, im in enumerate(images):
        pad = np.full((height - im.shape[0], im.shape[1], 3), fill, dtype=np.uint8)
        parts.append(np.concatenate([im, pad]) if pad.size else im)
        if gap and k < len(images) - 1:
            parts.append(np.full((height, gap, 3), fill, dtype=np.uint8))
    return np.concatenate(parts, axis=1)


def grid(rows: Sequence[Sequence[Image]], gap: int = 0, fill: int = 255) -> Image:
    """Rows of images (each row `side_by_side`), stacked top to bottom with ``gap`` between
    them; rows of unequal width are padded on the right with ``fill``."""
    lines = [side_by_side(row, gap=gap, fill=fill) for row in rows]
    width = max(line.shape[1] for line in lines)
    parts = []
    for k, line in enumerate(lines):
        pad = np.full((line.shape[0], width - line.shape[1], 3), fill, dtype=np.uint8)
        parts.append(np.concatenate([line, pad], axis=1) if pad.size else line)
        if gap and k < len(lines) - 1:
            parts.append(np.full((gap, width, 3), fill, dtype=np.uint8))
    return np.concatenate(parts)


def label(image: Image, text: str, color: tuple[int, int, int] = (255, 255, 255),
          size: int = 16) -> Image:
    """The image with ``text`` written at its top left."""
    from PIL import Image as PILImage
    from PIL import ImageDraw, ImageFont

    im = PILImage.fromarray(image)
    draw = ImageDraw.Draw(im)
    try:
        font: Any = ImageFont.load_default(size=size)
    except TypeError:  # Pillow < 10.1
        font = ImageFont.load_default()
    draw.text((8, 6), text, fill=color, font=font)
    return np.asarray(im, dtype=np.uint8)


def write_png(path: str | Path, image: Image) -> Path:
    """Write ``image`` as a PNG at ``path`` atomically (a temporary file, then a rename)."""
    from PIL import Image as PILImage

    from .._io import write_atomic

    p = Path(path)
    if p.suffix.lower() != ".png":
        raise InputError(f"{path}: the picture is written as PNG; name it *.png")
    if not p.resolve().parent.is_dir():
        raise InputError(f"{path}: no such folder {str(p.parent)!r}")
    buf = io.BytesIO()
    PILImage.fromarray(np.ascontiguousarray(image, dtype=np.uint8)).save(buf, format="PNG")
    write_atomic(p, buf.getvalue())
    return p


def _false_color(ratio: np.ndarray) -> np.ndarray:
    """error / tolerance -> RGBA: blue (0) through green to yellow (1, the tolerance), red
    beyond it, magenta from 10x beyond."""
    stops = np.array([[0.1, 0.1, 0.6], [0.0, 0.6, 0.8], [0.1, 0.8, 0.2], [1.0, 0.9, 0.0]])
    r = np.clip(np.nan_to_num(ratio, nan=np.inf, posinf=1e9), 0.0, None)
    t = np.clip(r, 0.0, 1.0) * (len(stops) - 1)
    i = np.minimum(t.astype(int), len(stops) - 2)
    f = (t - i)[:, None]
    rgb = stops[i] * (1 - f) + stops[i + 1] * f
    rgb = np.where((r > 1.0)[:, None], [1.0, 0.0, 0.0], rgb)
    rgb = np.where((r > 10.0)[:, None], [1.0, 0.0, 1.0], rgb)
    return np.concatenate([rgb, np.ones((len(r), 1))], axis=1)


def error_image(scene: Scene, report: LightingReport, size: tuple[int, int] | None = None
                ) -> Image:
    """The scene's meshes coloured by each vertex's error over its tolerance (o[COL0]; the
    worse of COL0 and BFC0 with two-sided lighting): blue to yellow within tolerance, red
    beyond, magenta beyond ten times."""
    if size is not None:
        scene = scene.resized(size)
    outs = len(report.errors) // max(len(scene.objects), 1)
    items = []
    for k, obj in enumerate(scene.objects):
        result = scene.run(obj, outputs=["HPOS"])
        ratios = [err / np.maximum(tol, 1e-300) for (_, err), (_, tol) in
                  zip(report.errors[k * outs:(k + 1) * outs],
                      report.tolerances[k * outs:(k + 1) * outs], strict=True)]
        colors = _false_color(np.max(ratios, axis=0))
        items.append(DrawItem(result["HPOS"], colors, obj.mesh.indices, "smooth"))
    return rasterize(items, scene.render.size, background=(0.15, 0.15, 0.15, 1.0))


def render_sphere_shading(path: str | Path, size: tuple[int, int] | None = None,
                          backend: str = "simd", shown: str | None = None) -> str:
    """The SphereShading.c picture (constant | wire frame | interpolative, lit by the lecture
    program; examples/scenes/sphere_shading.toml) written to ``path`` as PNG; returns a line
    saying what was written, naming the file ``shown`` (default: ``path``)."""
    from .files import SCENES, load_scene

    scene = load_scene(SCENES / "sphere_shading.toml")
    result = render_scene(scene, backend=backend, size=size)
    write_png(path, result.image)
    h, w = result.image.shape[:2]
    vertices = sum(o.mesh.vertex_count for o in scene.objects)
    return (f"wrote {shown or path} ({w}x{h}: {len(scene.objects)} spheres, {vertices} "
            f"vertices through {Path(scene.program_name).name} on {backend})")

