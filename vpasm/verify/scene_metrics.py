"""Accuracy in the currency of the scene that draws the outputs: pixels, colour levels, sub-pixel
positions and depth-buffer units, instead of float32 ulps.

A float32 ulp is relative: an o[HPOS] component that cancels to 1e-6 can be 4000 ulp off and no
pixel shows it. What a scene consumes of each output is fixed by how it is drawn
(`vpasm.scene.render`, the scene's own size, shading and background):

* o[HPOS]: the window position after the perspective divide and the viewport transform, in
  pixels at the render size (the rasterizer snaps it to ``2^-GL_SUBPIXEL_BITS`` of a pixel), and
  the window depth in units of a 24-bit depth buffer (``2^24 - 1`` steps over [0, 1]);
* o[COL0] (and o[BFC0] when the scene lights both sides): red, green and blue clamped to
  [0, 1] and stored as 8-bit levels; alpha is not drawn (no blending), so it is not scored;
* anything else (texture coordinates, fog, point size, secondary colours): nothing in the
  renderer reads it, so it is not scored here (the ulp columns still show it).

`score` compares one run's outputs with a reference run's (``exact``, or the policy that models
the machine) in those units, and the two pictures pixel by pixel; `extreme_effects` says what a
run's outputs on extreme inputs would do to a picture (a vertex lost or off screen, a colour
undefined or saturated).
"""

from __future__ import annotations

import hashlib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

LEVELS = 255  # an 8-bit colour channel: 0..255
DEPTH_UNITS = (1 << 24) - 1  # a 24-bit fixed-point depth buffer over the depth range [0, 1]
COLOURS = ("COL0", "BFC0")


def consumed(scene: Any, written: Sequence[str]) -> tuple[str, ...]:
    """The outputs the scene's picture reads, of those the program writes (register order)."""
    wanted = {"HPOS", "COL0"} | ({"BFC0"} if scene.light_model.two_sided else set())
    return tuple(o for o in written if o in wanted)


@dataclass
class OutputUse:
    """What the picture consumes of one output (one aspect of it: o[HPOS] is a position and a
    depth) and how far a run is from the reference in that unit. ``consumed`` is None for an
    output nothing draws; then nothing is scored."""

    name: str  # the output register, HPOS, COL0, ...
    aspect: str  # position, depth, colour, or unused
    consumed: str | None  # in words: what the picture reads of it
    unit: str | None  # pixel, depth unit, level
    quantum: float | None  # the step the picture keeps, in ``unit`` (None: not known here)
    max: float | None  # the largest difference, in ``unit`` (inf: a value the picture loses)
    p999: float | None  # its 99.9th percentile over the scored vertices (a vertex's own value)
    changed: int  # scored vertices whose kept value (after the step) differs from the reference's
    scored: int  # vertices scored


@dataclass
class SceneScore:
    """One run against a reference run, in the scene's units. Picture fields are None where no
    picture could be drawn (no GL); position fields where o[HPOS] is not among the outputs."""

    against: str  # the reference: "exact" or the machine's policy name
    pixels: int | None  # pixels whose colour differs from the reference picture's
    levels: int | None  # the largest difference of one colour channel there, 8-bit levels
    subpixel: float | None  # the largest vertex position difference, pixels (per axis)
    subpixel_p999: float | None
    depth_ulp: float | None  # the largest window depth difference, 24-bit depth units
    depth_p999: float | None
    colour_levels: int | None  # the largest vertex colour difference, 8-bit levels
    outputs: list[OutputUse]

    def metric(self, name: str) -> float | None:
        """A requirement's metric (`METRICS`) by name."""
        return {"pixels": self.pixels, "levels": self.levels, "subpixel": self.subpixel,
                "depth-ulp": self.depth_ulp}[name]


#: The metrics a requirement or the plot may name: what each measures.
METRICS: dict[str, str] = {
    "pixels": "pixels whose colour differs in the picture",
    "levels": "largest colour difference in the picture, 8-bit levels",
    "subpixel": "largest vertex position difference, pixels",
    "depth-ulp": "largest window depth difference, 24-bit depth-buffer units",
}


@dataclass
class PictureInfo:
    """How the scene is drawn, and whether pictures could be drawn here at all."""

    size: tuple[int, int]
    shading: tuple[str, ...]  # per object
    background: tuple[float, ...]
    two_sided: bool
    subpixel_bits: int | None  # the rasterizer's GL_SUBPIXEL_BITS (None: no GL)
    renderer: str | None
    unavailable: str | None  # why no picture was drawn (None: drawn)

    @property
    def pixels(self) -> int:
        return self.size[0] * self.size[1]


# ------------------------------------------------------------------------------- positions

def window(hpos: np.ndarray, size: tuple[int, int]) -> tuple[np.ndarray, np.ndarray]:
    """Window coordinates (x, y in pixels at ``size``; z in [0, 1] for the default depth range)
    of clip positions, in float64: the perspective divide, then glViewport(0, 0, w, h)."""
    h = np.asarray(hpos, dtype=np.float64)
    with np.errstate(all="ignore"):
        ndc = h[:, :3] / h[:, 3:4]
    xy = (ndc[:, :2] + 1.0) * 0.5 * np.array([size[0], size[1]], dtype=np.float64)
    z = (ndc[:, 2] + 1.0) * 0.5
    return xy, z


def in_view(hpos: np.ndarray) -> np.ndarray:
    """Vertices inside the view volume (-w <= x, y, z <= w, w > 0): the ones drawn as they
    are rather than clipped."""
    h = np.asarray(hpos, dtype=np.float64)
    w = h[:, 3]
    with np.errstate(invalid="ignore"):
        return (w > 0) & (np.abs(h[:, :3]) <= w[:, None]).all(axis=1)


def _p999(values: np.ndarray) -> float:
    # "higher": an actual vertex's value, never an interpolation between inf and a number.
    return float(np.percentile(values, 99.9, method="higher")) if values.size else 0.0


def _max(values: np.ndarray) -> float:
    return float(values.max()) if values.size else 0.0


def position_uses(got: np.ndarray, ref: np.ndarray, size: tuple[int, int],
                  subpixel_bits: int | None) -> list[OutputUse]:
    """o[HPOS] as a window position (pixels, the larger of the two axes' differences) and a
    window depth (24-bit units), over the vertices the reference has in view. A vertex the run
    puts at a non-finite place, or behind the eye, is infinitely far off."""
    scored = in_view(ref)
    gxy, gz = window(got[scored], size)
    rxy, rz = window(ref[scored], size)
    finite = np.isfinite(gxy).all(axis=1) & np.isfinite(gz) & (
        np.asarray(got, dtype=np.float64)[scored, 3] > 0)
    with np.errstate(invalid="ignore"):
        dxy = np.where(finite, np.abs(gxy - rxy).max(axis=1), np.inf)
        dz = np.where(finite, np.abs(gz - rz) * DEPTH_UNITS, np.inf)
    n = int(scored.sum())
    step = None if subpixel_bits is None else 2.0 ** -subpixel_bits
    if step is None:
        moved = int((dxy > 0).sum())
        where = f"the window position at {size[0]}x{size[1]}"
    else:
        grid = float(1 << int(subpixel_bits))
        with np.errstate(invalid="ignore"):
            moved = int((~finite | (np.rint(gxy * grid) != np.rint(rxy * grid)).any(axis=1))
                        .sum())
        where = (f"the window position at {size[0]}x{size[1]}, to 1/{1 << subpixel_bits} "
                 "pixel (GL_SUBPIXEL_BITS)")
    with np.errstate(invalid="ignore"):
        depth_moved = int((~finite | (np.rint(gz * DEPTH_UNITS) != np.rint(rz * DEPTH_UNITS)))
                          .sum())
    return [OutputUse("HPOS", "position", where, "pixel", step, _max(dxy), _p999(dxy), moved, n),
            OutputUse("HPOS", "depth", "the window depth in a 24-bit depth buffer", "depth unit",
                      1.0, _max(dz), _p999(dz), depth_moved, n)]


# --------------------------------------------------------------------------------- colours

def levels(colour: np.ndarray) -> np.ndarray:
    """The 8-bit levels a framebuffer keeps of colours' red, green and blue: clamped to [0, 1],
    scaled to 255, rounded to nearest. A NaN channel (undefined after the clamp) is -1."""
    c = np.asarray(colour, dtype=np.float64)[:, :3]
    with np.errstate(invalid="ignore"):
        lv = np.rint(np.clip(c, 0.0, 1.0) * LEVELS)
    return np.where(np.isnan(c), -1, lv).astype(np.int32)


def colour_use(name: str, got: np.ndarray, ref: np.ndarray) -> OutputUse:
    """A colour output as 8-bit levels, over every vertex (an off-screen vertex still colours
    the visible part of its triangles). A NaN channel on one side only counts as 255 levels
    off: the picture may show anything there."""
    lg, lr = levels(got), levels(ref)
    nan = (lg < 0) != (lr < 0)
    diff = np.where(nan, LEVELS, np.abs(lg - lr))
    per_vertex = diff.max(axis=1) if diff.size else np.zeros(0, np.int32)
    return OutputUse(name, "colour", "red, green, blue clamped to [0, 1], as 8-bit levels "
                     "(alpha is not drawn)", "level", 1.0, _max(per_vertex),
                     _p999(per_vertex.astype(np.float64)), int((per_vertex > 0).sum()),
                     len(per_vertex))


def unused(name: str) -> OutputUse:
    return OutputUse(name, "unused", None, None, None, None, None, 0, 0)


# --------------------------------------------------------------------------------- pictures

class Pictures:
    """Draws a scene's pictures from outputs computed elsewhere, once per distinct set of
    float32 bits (many rows compute the same bits: every tier of one policy)."""

    def __init__(self, scene: Any) -> None:
        self.scene = scene
        self._cache: dict[bytes, np.ndarray] = {}
        self.info = self._info()

    def _info(self) -> PictureInfo:
        r = self.scene.render
        shading = tuple(o.shading for o in self.scene.objects)
        bits = renderer = why = None
        try:
            from ..sim.backends import gl

            ok, why_not = gl.gl_available()
            if not ok:
                why = why_not
            else:
                with gl.gl_context() as ctx:
                    bits = int(ctx.info["GL_SUBPIXEL_BITS"])
                    renderer = str(ctx.info["GL_RENDERER"])
        except Exception as exc:  # no moderngl, no EGL: the vertex-level metrics still stand
            why = f"{type(exc).__name__}: {exc}"
        return PictureInfo(tuple(r.size), shading, tuple(r.background),
                           bool(self.scene.light_model.two_sided), bits, renderer, why)

    def draw(self, outputs: Sequence[Mapping[str, np.ndarray]]) -> np.ndarray | None:
        """The picture of per-object outputs (None where pictures cannot be drawn here)."""
        if self.info.unavailable is not None:
            return None
        from ..scene.render import draw_outputs

        names = consumed(self.scene, ["HPOS", *COLOURS])
        plain = [{k: np.ascontiguousarray(o[k], dtype=np.float32) for k in names if k in o}
                 for o in outputs]
        digest = hashlib.blake2b(digest_size=16)
        for o in plain:
            for k in sorted(o):
                digest.update(k.encode())
                digest.update(o[k].tobytes())
        key = digest.digest()
        if key not in self._cache:
            self._cache[key] = draw_outputs(self.scene, plain)
        return self._cache[key]


def picture_difference(a: np.ndarray, b: np.ndarray) -> tuple[int, int]:
    """(pixels whose colour differs, the largest difference of one channel in levels)."""
    d = np.abs(a.astype(np.int16) - b.astype(np.int16)).max(axis=2)
    return int(np.count_nonzero(d)), int(d.max(initial=0))


def score(scene: Any, names: Sequence[str], got: Sequence[Mapping[str, np.ndarray]],
          ref: Sequence[Mapping[str, np.ndarray]], against: str,
          pictures: Pictures | None = None, ref_picture: np.ndarray | None = None
          ) -> SceneScore:
    """``got`` (per object) against ``ref`` in the scene's units, for the outputs ``names``
    (each scored as the picture consumes it, or marked unused), and the two pictures where
    ``pictures`` can draw them."""
    info = pictures.info if pictures is not None else None
    bits = info.subpixel_bits if info is not None else None
    drawn = consumed(scene, list(names))
    uses: list[OutputUse] = []
    for name in names:
        g = np.concatenate([o[name] for o in got])
        r = np.concatenate([o[name] for o in ref])
        if name not in drawn:
            uses.append(unused(name))
        elif name == "HPOS":
            uses += position_uses(g, r, tuple(scene.render.size), bits)
        else:
            uses.append(colour_use(name, g, r))
    pixels = level = None
    if pictures is not None and ref_picture is not None:
        picture = pictures.draw(got)
        if picture is not None:
            pixels, level = picture_difference(picture, ref_picture)

    def pick(aspect: str, field: str) -> float | None:
        values = [getattr(u, field) for u in uses if u.aspect == aspect]
        return max(values) if values else None

    colour = pick("colour", "max")
    return SceneScore(against, pixels, level, pick("position", "max"),
                      pick("position", "p999"), pick("depth", "max"), pick("depth", "p999"),
                      None if colour is None else int(colour), uses)


# --------------------------------------------------------------------------------- extremes

#: What an extreme output does to a picture, by effect.
EFFECTS: dict[str, str] = {
    "position lost": "o[HPOS] has a NaN or infinite component: its triangles are undefined "
                     "(a rasterizer may drop them or draw them anywhere)",
    "off screen": "o[HPOS] is finite but outside the view volume (or behind the eye): clipped",
    "colour undefined": "a colour channel is NaN: undefined after the [0, 1] clamp",
    "colour saturates": "a colour channel is outside [0, 1]: drawn clamped to 0 or 255",
}


def extreme_effects(outputs: Mapping[str, np.ndarray], two_sided: bool
                    ) -> dict[str, np.ndarray]:
    """Per effect (`EFFECTS`), which vertices of a run show it (only the effects of outputs
    present: o[HPOS], o[COL0], o[BFC0] when both sides are lit)."""
    out: dict[str, np.ndarray] = {}
    if "HPOS" in outputs:
        h = np.asarray(outputs["HPOS"], dtype=np.float64)
        lost = ~np.isfinite(h).all(axis=1)
        out["position lost"] = lost
        out["off screen"] = ~lost & ~in_view(h)
    colours = [n for n in COLOURS if n in outputs and (n == "COL0" or two_sided)]
    if colours:
        c = np.concatenate([np.asarray(outputs[n], np.float64)[:, None, :3] for n in colours],
                           axis=1)
        nan = np.isnan(c)
        with np.errstate(invalid="ignore"):
            out["colour undefined"] = nan.any(axis=(1, 2))
            out["colour saturates"] = (~nan & ((c < 0) | (c > 1))).any(axis=(1, 2))
    return out
