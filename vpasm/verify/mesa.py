"""Mesa's fixed-function lighting as a second, independent witness: what OpenGL itself (the
compatibility profile's glLight*, glMaterial*, glLightModel*) computes at each vertex.

The lit colours come back through feedback mode (glRenderMode(GL_FEEDBACK), GL_3D_COLOR):
no rasterisation in between, one record per vertex. Every vertex is drawn as the first corner
of a small triangle (the other two corners a step along eye-space x and y), so that
glFrontFace decides which side of it GL lights: counter-clockwise for the front colour
(o[COL0]), clockwise with two-sided lighting for the back colour (o[BFC0]). An orthographic
projection around the object keeps every triangle whole (lighting happens in eye space, before
the projection, so it cannot change a colour), and vertex colour clamping is turned off
(glClampColor) so the colours are the unclamped sums.

The context is PyOpenGL's on EGL, surfaceless (a 1x1 pbuffer), OpenGL API, compatibility
profile, made once per process; whatever context the thread had current before (the GL
backend's moderngl one) is current again afterwards.

This module is a witness: it reads the scene's terms and nothing of vpasm's own lighting
equation or numerics policies (a test checks its imports).

Public: `gl_lighting`, `mesa_available`, `MesaUnavailable`.
"""

from __future__ import annotations

import ctypes
import os
import re
import sys
import threading
from collections.abc import Sequence
from typing import Any, Final

import numpy as np

from ..asm.errors import VPError
from ..scene.terms import Light, LightModel, Material

__all__ = ["MesaUnavailable", "gl_lighting", "mesa_available"]

_PLATFORM_SURFACELESS_MESA: Final = 0x31DD  # EGL_MESA_platform_surfaceless
_PLATFORM_DEVICE_EXT: Final = 0x313F  # EGL_EXT_platform_device
_CLAMP_VERTEX_COLOR: Final = 0x891A  # GL 3.0 (ARB_color_buffer_float)
_POLYGON_TOKEN: Final = 0x0703
_RECORD: Final = 2 + 3 * 7  # token, vertex count, three (x, y, z, r, g, b, a)
_CHUNK: Final = 32768  # triangles per feedback buffer

_LOCK = threading.RLock()
_STATE: dict[str, Any] = {}


class MesaUnavailable(VPError):
    """No OpenGL compatibility profile to run fixed-function lighting on: one sentence why."""


def _modules() -> tuple[Any, Any, Any]:
    """PyOpenGL's EGL, GL and raw GL 1.0 modules, on the EGL platform."""
    if "OpenGL" not in sys.modules:
        # PyOpenGL picks its window-system binding once, at its first import.
        os.environ.setdefault("PYOPENGL_PLATFORM", "egl")
    try:
        import OpenGL
        from OpenGL import EGL, GL
        from OpenGL.raw.GL.VERSION import GL_1_0
    except ImportError as exc:
        raise MesaUnavailable("Mesa's fixed-function lighting needs PyOpenGL (pip install "
                              f"'vpasm[mesa]'), which cannot be imported here: {exc}") from None
    except Exception as exc:  # PyOpenGL raises plain errors when no libEGL/libOpenGL loads
        raise MesaUnavailable(f"PyOpenGL cannot load OpenGL through EGL here ({exc}); on "
                              "Debian: apt-get install libegl1 libopengl0 libgl1-mesa-dri"
                              ) from None
    platform = type(OpenGL.platform.PLATFORM).__name__
    # PyOpenGL 3.1 binds one window system per process (EGLPlatform); 4.x asks GLX and EGL
    # at run time (LinuxPlatform, with an EGL library).
    if "EGL" not in platform and getattr(OpenGL.platform.PLATFORM, "EGL", None) is None:
        raise MesaUnavailable(f"PyOpenGL was loaded for {platform}, not EGL, before vpasm "
                              "asked for it: set PYOPENGL_PLATFORM=egl")
    return EGL, GL, GL_1_0


def _display(EGL: Any) -> Any:
    """An initialised EGL display without a window system: Mesa's surfaceless platform, else
    the first EGL device."""
    tried = []
    for platform in (_PLATFORM_SURFACELESS_MESA, _PLATFORM_DEVICE_EXT):
        try:
            native = EGL.EGL_DEFAULT_DISPLAY
            if platform == _PLATFORM_DEVICE_EXT:
                from OpenGL.EGL.EXT.device_base import eglQueryDevicesEXT
                devices = (EGL.EGLDeviceEXT * 4)()
                count = EGL.EGLint()
                if not eglQueryDevicesEXT(4, devices, ctypes.pointer(count)) or not count.value:
                    tried.append("no EGL device")
                    continue
                native = devices[0]
            dpy = EGL.eglGetPlatformDisplay(platform, native, None)
            if dpy and EGL.eglInitialize(dpy, None, None):
                return dpy
            tried.append("no display")
        except Exception as exc:  # an EGLError, or the platform is unknown to this libEGL
            tried.append(_one_line(exc))
    raise MesaUnavailable("no headless OpenGL here for Mesa's fixed-function lighting: EGL "
                          "found no surfaceless or device display (" + "; ".join(tried)
                          + "); on Debian: apt-get install libegl1 libgl1-mesa-dri")


def _one_line(exc: BaseException) -> str:
    """PyOpenGL's multi-line GLError/EGLError as ``call: ERROR``; other errors' first line."""
    text = str(exc)
    err = re.search(r"err = (\w+)", text)
    op = re.search(r"baseOperation = (\w+)", text)
    if err and op:
        return f"{op.group(1)}: {err.group(1)}"
    return text.splitlines()[0].strip() if text.strip() else type(exc).__name__


def _make_context() -> dict[str, Any]:
    EGL, GL, raw = _modules()
    dpy = _display(EGL)
    if not EGL.eglBindAPI(EGL.EGL_OPENGL_API):
        raise MesaUnavailable("this EGL offers no desktop OpenGL API (only OpenGL ES?)")
    want = (EGL.EGLint * 5)(EGL.EGL_SURFACE_TYPE, EGL.EGL_PBUFFER_BIT,
                            EGL.EGL_RENDERABLE_TYPE, EGL.EGL_OPENGL_BIT, EGL.EGL_NONE)
    config = EGL.EGLConfig()
    found = EGL.EGLint()
    if not EGL.eglChooseConfig(dpy, want, ctypes.pointer(config), 1, ctypes.pointer(found)) \
            or not found.value:
        raise MesaUnavailable("this EGL has no configuration for a desktop OpenGL pbuffer")
    surface = EGL.eglCreatePbufferSurface(
        dpy, config, (EGL.EGLint * 5)(EGL.EGL_WIDTH, 1, EGL.EGL_HEIGHT, 1, EGL.EGL_NONE))
    profile = (EGL.EGLint * 3)(EGL.EGL_CONTEXT_OPENGL_PROFILE_MASK,
                               EGL.EGL_CONTEXT_OPENGL_COMPATIBILITY_PROFILE_BIT, EGL.EGL_NONE)
    try:
        ctx = EGL.eglCreateContext(dpy, config, EGL.EGL_NO_CONTEXT, profile)
    except Exception:
        ctx = None
    if not ctx:
        raise MesaUnavailable("this OpenGL has no compatibility profile, so no fixed-function "
                              "lighting (glLight) to compare with")
    state = {"EGL": EGL, "GL": GL, "raw": raw, "dpy": dpy, "surface": surface, "ctx": ctx}
    with _current(state):
        version = GL.glGetString(GL.GL_VERSION).decode("ascii", "replace")
        renderer = GL.glGetString(GL.GL_RENDERER).decode("ascii", "replace")
        if "Compatibility" not in version and not version.startswith(("1.", "2.", "3.0")):
            raise MesaUnavailable(f"the OpenGL here ({version}) is not a compatibility "
                                  "profile, so it has no fixed-function lighting")
        state["max_lights"] = int(GL.glGetIntegerv(GL.GL_MAX_LIGHTS))
    state["version"] = version
    state["renderer"] = renderer
    return state


class _current:
    """Our context current on this thread for the block; the thread's previous EGL context,
    surfaces and client API current again afterwards."""

    def __init__(self, state: dict[str, Any]) -> None:
        self.s = state

    def __enter__(self) -> None:
        EGL = self.s["EGL"]
        self.api = EGL.eglQueryAPI()
        self.prev = (EGL.eglGetCurrentDisplay(), EGL.eglGetCurrentSurface(EGL.EGL_DRAW),
                     EGL.eglGetCurrentSurface(EGL.EGL_READ), EGL.eglGetCurrentContext())
        EGL.eglBindAPI(EGL.EGL_OPENGL_API)
        if not EGL.eglMakeCurrent(self.s["dpy"], self.s["surface"], self.s["surface"],
                                  self.s["ctx"]):
            raise MesaUnavailable("cannot make the compatibility-profile context current")

    def __exit__(self, *exc: object) -> None:
        EGL = self.s["EGL"]
        dpy, draw, read, ctx = self.prev
        if ctx:
            EGL.eglMakeCurrent(dpy, draw, read, ctx)
        else:
            EGL.eglMakeCurrent(self.s["dpy"], EGL.EGL_NO_SURFACE, EGL.EGL_NO_SURFACE,
                               EGL.EGL_NO_CONTEXT)
        EGL.eglBindAPI(self.api)


def _state() -> dict[str, Any]:
    with _LOCK:
        if "failure" in _STATE:
            raise MesaUnavailable(_STATE["failure"])
        if "ctx" not in _STATE:
            try:
                _STATE.update(_make_context())
            except MesaUnavailable as exc:
                _STATE["failure"] = str(exc)
                raise
            except Exception as exc:  # an EGLError or GLError from a driver that refuses
                _STATE["failure"] = ("no compatibility-profile OpenGL for Mesa's fixed-function "
                                     f"lighting: {_one_line(exc)}")
                raise MesaUnavailable(_STATE["failure"]) from None
        return _STATE


def mesa_available() -> tuple[bool, str]:
    """Whether the fixed-function witness runs here, and its renderer and version (or the one
    sentence saying why not)."""
    try:
        s = _state()
    except MesaUnavailable as exc:
        return False, str(exc)
    return True, f"{s['renderer']} / {s['version']}"


def _set_lighting(GL: Any, lights: Sequence[Light], material: Material, model: LightModel,
                  max_lights: int) -> None:
    """glLight*, glMaterial*, glLightModel* for the scene, with an identity modelview: the
    scene's lights are in eye space already."""
    if len(lights) > max_lights:
        raise VPError(f"the scene has {len(lights)} lights; this OpenGL has {max_lights}")
    GL.glMatrixMode(GL.GL_MODELVIEW)
    GL.glLoadIdentity()
    GL.glEnable(GL.GL_LIGHTING)
    for k in range(max_lights):
        GL.glDisable(GL.GL_LIGHT0 + k)
    for k, light in enumerate(lights):
        name = GL.GL_LIGHT0 + k
        GL.glEnable(name)
        GL.glLightfv(name, GL.GL_POSITION, [float(x) for x in light.position])
        GL.glLightfv(name, GL.GL_AMBIENT, [float(x) for x in light.ambient])
        GL.glLightfv(name, GL.GL_DIFFUSE, [float(x) for x in light.diffuse])
        GL.glLightfv(name, GL.GL_SPECULAR, [float(x) for x in light.specular])
        kc, kl, kq = (float(x) for x in light.attenuation)
        GL.glLightf(name, GL.GL_CONSTANT_ATTENUATION, kc)
        GL.glLightf(name, GL.GL_LINEAR_ATTENUATION, kl)
        GL.glLightf(name, GL.GL_QUADRATIC_ATTENUATION, kq)
        GL.glLightfv(name, GL.GL_SPOT_DIRECTION, [float(x) for x in light.spot_direction])
        GL.glLightf(name, GL.GL_SPOT_CUTOFF, float(light.spot_cutoff))
        GL.glLightf(name, GL.GL_SPOT_EXPONENT, float(light.spot_exponent))
    for pname, value in ((GL.GL_AMBIENT, material.ambient), (GL.GL_DIFFUSE, material.diffuse),
                         (GL.GL_SPECULAR, material.specular),
                         (GL.GL_EMISSION, material.emission)):
        GL.glMaterialfv(GL.GL_FRONT_AND_BACK, pname, [float(x) for x in value])
    GL.glMaterialf(GL.GL_FRONT_AND_BACK, GL.GL_SHININESS, float(material.shininess))
    GL.glLightModelfv(GL.GL_LIGHT_MODEL_AMBIENT, [float(x) for x in model.ambient])
    GL.glLightModeli(GL.GL_LIGHT_MODEL_LOCAL_VIEWER, int(bool(model.local_viewer)))
    GL.glLightModeli(GL.GL_LIGHT_MODEL_COLOR_CONTROL, GL.GL_SINGLE_COLOR)
    GL.glDisable(GL.GL_COLOR_MATERIAL)
    GL.glDisable(GL.GL_RESCALE_NORMAL)
    (GL.glEnable if model.normalize else GL.glDisable)(GL.GL_NORMALIZE)
    GL.glShadeModel(GL.GL_SMOOTH)
    GL.glPolygonMode(GL.GL_FRONT_AND_BACK, GL.GL_FILL)
    GL.glDisable(GL.GL_CULL_FACE)


def gl_lighting(positions: np.ndarray, normals: np.ndarray, lights: Sequence[Light],
                material: Material, model: LightModel, modelview: np.ndarray,
                sides: Sequence[str] = ("front",)) -> dict[str, np.ndarray]:
    """The colour OpenGL's fixed-function lighting gives each vertex, as Mesa computes it:
    ``{"front": (n, 4), "back": (n, 4)}`` for the ``sides`` asked (float64 copies of Mesa's
    float32 results, unclamped). ``positions`` and ``normals`` are object space, (n, >= 3),
    sent as float32 (what a program reads too); ``modelview`` the 4x4 object-to-eye matrix
    (column vectors); the lights, material and light model as the scene gives them (lights in
    eye space). The back side is two-sided lighting's colour of back-facing polygons."""
    p = np.ascontiguousarray(np.asarray(positions, dtype=np.float64)[:, :3])
    nrm = np.asarray(normals, dtype=np.float64)[:, :3]
    mv = np.asarray(modelview, dtype=np.float64)
    count = len(p)
    for side in sides:
        if side not in ("front", "back"):
            raise VPError(f"no side {side!r}; sides are front and back")
    if count == 0:
        return {side: np.zeros((0, 4)) for side in sides}
    # Each vertex is the first corner of a triangle stepping along eye-space x, then y: its
    # window-space winding is counter-clockwise under the orthographic projection below.
    eye = p @ mv[:3, :3].T + mv[:3, 3]
    lo, hi = eye.min(axis=0), eye.max(axis=0)
    extent = float(max(np.max(hi - lo), np.max(np.abs(eye)), 1e-6))
    step = 1e-3 * extent
    try:
        back_to_object = np.linalg.inv(mv[:3, :3])
    except np.linalg.LinAlgError:
        raise VPError("the modelview is singular: no object-space step for the witness's "
                      "triangles") from None
    dx, dy = back_to_object[:, 0] * step, back_to_object[:, 1] * step
    corners = np.stack([p, p + dx, p + dy], axis=1).astype(np.float32)
    corner_normals = np.repeat(nrm[:, None, :], 3, axis=1).astype(np.float32)
    margin = 4 * step
    bounds = (lo[0] - margin, hi[0] + margin, lo[1] - margin, hi[1] + margin,
              -(hi[2] + margin), -(lo[2] - margin))
    with _LOCK:
        s = _state()
        GL, raw = s["GL"], s["raw"]
        out: dict[str, np.ndarray] = {}
        with _current(s):
            try:
                _set_lighting(GL, lights, material, model, s["max_lights"])
                GL.glClampColor(_CLAMP_VERTEX_COLOR, GL.GL_FALSE)
                GL.glViewport(0, 0, 4096, 4096)
                GL.glMatrixMode(GL.GL_PROJECTION)
                GL.glLoadIdentity()
                GL.glOrtho(*bounds)
                GL.glMatrixMode(GL.GL_MODELVIEW)
                GL.glLoadMatrixd(np.ascontiguousarray(mv.T).reshape(-1))
                GL.glEnableClientState(GL.GL_VERTEX_ARRAY)
                GL.glEnableClientState(GL.GL_NORMAL_ARRAY)
                for side in sides:
                    GL.glLightModeli(GL.GL_LIGHT_MODEL_TWO_SIDE, int(side == "back"))
                    GL.glFrontFace(GL.GL_CCW if side == "front" else GL.GL_CW)
                    out[side] = _feedback(GL, raw, corners, corner_normals)
            except VPError:
                raise
            except Exception as exc:  # a GLError: say which call, in one line
                raise VPError(f"Mesa's fixed-function lighting failed: {_one_line(exc)}"
                              ) from None
            finally:
                GL.glDisableClientState(GL.GL_VERTEX_ARRAY)
                GL.glDisableClientState(GL.GL_NORMAL_ARRAY)
    return out


def _feedback(GL: Any, raw: Any, corners: np.ndarray, normals: np.ndarray) -> np.ndarray:
    """Draw each triangle in feedback mode; the first corner's colour of each, (n, 4)."""
    n = len(corners)
    colors = np.empty((n, 4), dtype=np.float64)
    for start in range(0, n, _CHUNK):
        stop = min(start + _CHUNK, n)
        tri_pos = np.ascontiguousarray(corners[start:stop].reshape(-1, 3))
        tri_nrm = np.ascontiguousarray(normals[start:stop].reshape(-1, 3))
        size = (stop - start) * _RECORD
        buf = np.zeros(size + _RECORD, dtype=np.float32)  # room to tell an overflow apart
        raw.glFeedbackBuffer(len(buf), GL.GL_3D_COLOR, buf)
        raw.glRenderMode(GL.GL_FEEDBACK)
        GL.glVertexPointer(3, GL.GL_FLOAT, 0, tri_pos)
        GL.glNormalPointer(GL.GL_FLOAT, 0, tri_nrm)
        GL.glDrawArrays(GL.GL_TRIANGLES, 0, 3 * (stop - start))
        written = int(raw.glRenderMode(GL.GL_RENDER))
        records = buf[:written]
        if written != size or not (
                np.all(records[0::_RECORD] == _POLYGON_TOKEN)
                and np.all(records[1::_RECORD] == 3)):
            raise VPError(f"Mesa's feedback gave {written} values for {stop - start} "
                          f"triangles, not {size}: a triangle was clipped or dropped")
        colors[start:stop] = records.reshape(-1, _RECORD)[:, 5:9]
    return colors
