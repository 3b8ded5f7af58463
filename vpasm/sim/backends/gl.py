"""The ``gl`` backend's runtime: the process's one headless OpenGL context (moderngl on Mesa
llvmpipe, surfaceless EGL), which the rasterizer (`vpasm.scene.render`) shares, and the run of a
translated program (`vpasm.sim.backends.glsl`) with transform feedback.

A GL context is current on one thread at a time. Every use of it goes through `gl_context`,
which takes the process's GL lock and makes the context current on the calling thread for the
duration (and releases it after), so the backend and the renderer work from any thread: a
server's worker threads, a Jupyter kernel's, a thread pool's.
"""

from __future__ import annotations

import contextlib
import re
import threading
from collections import OrderedDict
from collections.abc import Iterator
from typing import Any

import numpy as np

from ...asm.errors import InputError, VPError
from .. import numerics as nm
from . import RunInputs, canonical_nans, full_attribute
from .glsl import GLSLProgram, translate

#: Vertices per draw: bounds the GL buffers (and the Python-side copies) whatever the mesh size.
DEFAULT_BATCH = 256 * 1024

_LOCK = threading.RLock()  # a GL context is not thread-safe; one caller at a time
_STATE: dict[str, Any] = {}


class _Depth(threading.local):
    depth = 0


_CURRENT = _Depth()  # how deep this thread is in gl_context blocks
_PROGRAMS: OrderedDict[str, Any] = OrderedDict()
_PROGRAM_CACHE_SIZE = 32
_GLSL_LINE = re.compile(r"\b\d+:(\d+)\(\d+\):\s*(error|warning)?:?\s*(.*)")


@contextlib.contextmanager
def gl_context() -> Iterator[Any]:
    """The process's one headless GL context, current on the calling thread while the block
    runs, under the lock every user of it holds (the rasterizer shares it with this backend:
    one context, so no two fight over which is current). Reentrant."""
    with _LOCK:
        ctx = _context()
        if _CURRENT.depth:  # already current on this thread (moderngl's own enter does not nest)
            _CURRENT.depth += 1
            try:
                yield ctx
            finally:
                _CURRENT.depth -= 1
            return
        with ctx:  # eglMakeCurrent on this thread; the previous binding is restored after
            _CURRENT.depth = 1
            try:
                yield ctx
            finally:
                _CURRENT.depth = 0


def _context() -> Any:
    """The one cached standalone context (surfaceless EGL) and its 1x1 framebuffer."""
    import moderngl

    if "ctx" not in _STATE:
        if "failure" in _STATE:
            raise VPError(_STATE["failure"])
        try:
            ctx = moderngl.create_standalone_context(backend="egl", require=330)
        except Exception as exc:  # moderngl raises plain Exceptions from the EGL loader
            _STATE["failure"] = f"no headless OpenGL 3.3 context (EGL): {exc}"
            raise VPError(_STATE["failure"]) from exc
        # Without a complete framebuffer bound, Mesa refuses every draw with
        # GL_INVALID_FRAMEBUFFER_OPERATION and transform feedback silently returns zeros.
        _STATE["fbo"] = ctx.simple_framebuffer((1, 1))
        _STATE["ctx"] = ctx
    return _STATE["ctx"]


def gl_available() -> tuple[bool, str]:
    """Whether the GL backend can run here, and a one-line reason (the renderer, or why not)."""
    try:
        with gl_context() as ctx:
            return True, f"{ctx.info['GL_RENDERER']} / {ctx.info['GL_VERSION']}"
    except ImportError as exc:
        return False, f"moderngl is not installed: {exc}"
    except VPError as exc:
        return False, str(exc)


def compile_glsl(glsl: GLSLProgram) -> Any:
    """Compile and link ``glsl`` (cached by source); a GLSL compile error becomes a VPError
    naming the .vp line whose translation the compiler rejected."""
    import moderngl

    with gl_context() as ctx:
        cached = _PROGRAMS.get(glsl.source)
        if cached is not None:
            _PROGRAMS.move_to_end(glsl.source)
            return cached
        try:
            prog = ctx.program(vertex_shader=glsl.source, varyings=list(glsl.varyings))
        except moderngl.Error as exc:
            raise VPError(_compile_message(glsl, str(exc))) from exc
        _PROGRAMS[glsl.source] = prog
        while len(_PROGRAMS) > _PROGRAM_CACHE_SIZE:
            _PROGRAMS.popitem(last=False)[1].release()
        return prog


def _compile_message(glsl: GLSLProgram, log: str) -> str:
    for match in _GLSL_LINE.finditer(log):
        gl_line, message = int(match.group(1)), match.group(3).strip()
        if gl_line in glsl.line_map:
            return (f"{glsl.filename}:{glsl.line_map[gl_line]}: error: the GL shader compiler "
                    f"rejected this instruction's GLSL (line {gl_line}): {message}")
        return (f"{glsl.filename}: error: the GL shader compiler rejected the translation at "
                f"GLSL line {gl_line} (a helper, not an instruction): {message}")
    detail = " ".join(log.split())
    return f"{glsl.filename}: error: the GL shader compiler rejected the translation: {detail}"


def _check_error(ctx: Any, what: str) -> None:
    error = ctx.error
    if error != "GL_NO_ERROR":
        raise VPError(f"OpenGL error {error} during {what}")


def execute(inputs: RunInputs) -> dict[int, np.ndarray]:
    """Run ``inputs.program`` over ``inputs.n`` vertices on GL; see vpasm.sim.backends.RunInputs.

    Options (``inputs.options``): ``batch`` (vertices per draw, default 256K),
    ``zero_times_anything`` and ``ordered_compare`` (default: on unless numerics is ``fast``,
    whose definition is plain IEEE), ``precise`` (default: on where the context has
    GL_ARB_gpu_shader5), ``canonical_nans`` (default on: every NaN output becomes +NaN, as
    §2.14.1.11 asks), ``modelview_projection`` (4x4, row-major, applied as ``M @ v``: needed
    for HPOS of a NV_position_invariant program).
    """
    options = inputs.options
    from .. import policies

    policy = policies.get(inputs.numerics)
    ieee = not policy.zero_rule  # plain IEEE semantics (fast), else the spec's rules
    with gl_context() as ctx:
        has_precise = "GL_ARB_gpu_shader5" in ctx.extensions
    glsl = translate(inputs.program, inputs.outputs,
                     zero_times_anything=bool(options.get("zero_times_anything", not ieee)),
                     ordered_compare=bool(options.get("ordered_compare", not ieee)),
                     precise=bool(options.get("precise", has_precise)))
    batch = int(options.get("batch", DEFAULT_BATCH))  # type: ignore[call-overload]
    if batch < 1:
        raise InputError(f"batch must be at least 1, not {batch}")
    n = int(inputs.n)
    dtype = policy.dtype
    if not glsl.outputs:
        return {}
    results = {o: np.empty((n, 4), dtype=np.float32) for o in glsl.outputs}

    attributes: dict[int, np.ndarray] = {}
    for index in glsl.attributes:
        if index not in inputs.attributes:
            raise InputError(f"the program reads attribute v[{index}], which was not given")
        a = np.asarray(inputs.attributes[index])  # converted by full_attribute, NaN bits kept
        if a.ndim == 1:
            a = a[None, :]
        if a.ndim != 2 or not 1 <= a.shape[1] <= 4 or a.shape[0] not in (1, n):
            raise InputError(f"attribute v[{index}] must be (1, k) or ({n}, k) with k = 1..4, "
                             f"not {np.shape(inputs.attributes[index])}")
        attributes[index] = a
    mvp = None
    if glsl.uses_mvp:
        if "modelview_projection" not in options:
            raise InputError("o[HPOS] of a NV_position_invariant program needs the "
                             "'modelview_projection' option (a 4x4 matrix)")
        mvp = np.asarray(options["modelview_projection"], dtype=np.float32).reshape(4, 4)

    import moderngl

    policy = nm.get(policy.name)
    with gl_context() as ctx:
        prog = compile_glsl(glsl)
        _STATE["fbo"].use()
        ctx.error  # noqa: B018 - reading glGetError clears a stale error from earlier calls
        if "c" in prog:
            # The linker may shorten c[] to the highest element the shader really reads.
            kept = prog["c"].array_length
            constants = np.ascontiguousarray(inputs.constants[:kept], dtype=np.float32)
            prog["c"].write(constants.tobytes())
        if "vp_zero" in prog:
            prog["vp_zero"].value = 0.0
        if mvp is not None and "vp_mvp" in prog:
            prog["vp_mvp"].write(np.ascontiguousarray(mvp.T).tobytes())  # GLSL: column-major

        size = min(batch, max(n, 1))
        stride = 16 * len(glsl.varyings)
        buffers: list[Any] = []
        vao = None
        try:
            content = []
            per_vertex: dict[int, Any] = {}
            for index, a in attributes.items():
                name = f"v_{index}"
                if name not in prog:  # optimised away by the compiler
                    continue
                if a.shape[0] == 1 and n != 1:
                    # A current value shared by every vertex: one element with an instance
                    # divisor, read by all vertices of the single instance drawn.
                    buf = ctx.buffer(_attribute_batch(a, policy).tobytes())
                    content.append((buf, "4f/i", name))
                else:
                    buf = ctx.buffer(reserve=size * 16, dynamic=True)
                    per_vertex[index] = buf
                    content.append((buf, "4f", name))
                buffers.append(buf)
            out = ctx.buffer(reserve=size * stride, dynamic=True)
            buffers.append(out)
            vao = ctx.vertex_array(prog, content)
            _check_error(ctx, "setting up the vertex arrays")
            for start in range(0, n, size):
                m = min(size, n - start)
                for index, buf in per_vertex.items():
                    buf.write(_attribute_batch(attributes[index][start:start + m], policy)
                              .tobytes())
                vao.transform(out, mode=moderngl.POINTS, vertices=m)
                _check_error(ctx, f"transform feedback of vertices {start}..{start + m - 1}")
                data = np.frombuffer(out.read(size=m * stride), dtype=np.float32)
                data = data.reshape(m, len(glsl.varyings), 4)
                for k, o in enumerate(glsl.outputs):
                    results[o][start:start + m] = data[:, k]
        finally:
            if vao is not None:
                vao.release()
            for buf in buffers:
                buf.release()
    if options.get("canonical_nans", True):
        # §2.14.1.11: NaN results are +NaN; x86 produces a negative default NaN.
        canonical_nans(results)
    return {o: results[o].astype(dtype, copy=False) for o in inputs.outputs}


def _attribute_batch(values: np.ndarray, policy: Any) -> np.ndarray:
    """(rows, k) attribute data -> (rows, 4) float32 for GL: the missing components filled as
    VertexAttrib{k}NV fills them, the policy's conditioning applied (spec: flush denormals)."""
    return np.ascontiguousarray(full_attribute(values, policy), dtype=np.float32)
