"""4x4 matrix helpers with OpenGL conventions, plus TrackMatrixNV for the program parameters.

Conventions used by every function here:

* Vectors are column vectors and a matrix acts on the left: ``v_eye = M @ v_obj``.  A chain of
  GL calls ``glA(); glB();`` therefore builds ``A @ B`` and ``B`` is applied to a vertex first.
* Matrices are plain ``numpy`` ``float64`` arrays of shape ``(4, 4)`` indexed ``m[row, col]``.
  (OpenGL stores them column-major in memory; numpy's row/column indexing is what matters here,
  the memory order does not.)
* Eye space is right-handed, the camera looks down ``-z``; the projections map the view
  volume onto the clip-space cube ``[-1, 1]^3`` after the divide by ``w``, with the near plane
  going to ``z_ndc = -1`` and the far plane to ``z_ndc = +1``.

``track_matrix`` models NV_vertex_program §2.14.5: it stores a (possibly inverted and/or
transposed) matrix row by row into four consecutive program parameter registers ``c[a..a+3]``.
"""

from __future__ import annotations

import math
import numbers
from typing import Final

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..asm.errors import InputError

__all__ = [
    "NUM_PROGRAM_PARAMETERS",
    "TRANSFORMS",
    "TransformError",
    "frustum",
    "look_at",
    "modelview_projection",
    "ortho",
    "perspective",
    "rotate",
    "scale",
    "track_matrix",
    "transformed",
    "translate",
]

Matrix = NDArray[np.float64]

#: Number of program parameter registers ``c[0]`` .. ``c[95]`` (§2.14.1.3).
NUM_PROGRAM_PARAMETERS: Final = 96

#: Canonical names of the four TrackMatrixNV transforms.
TRANSFORMS: Final = ("identity", "inverse", "transpose", "inverse_transpose")


# --------------------------------------------------------------------------------------------
# small validation helpers
# --------------------------------------------------------------------------------------------


class TransformError(InputError, ValueError, TypeError):
    """A wrong argument to a matrix helper: the project's `InputError` (what the public API
    raises), and still the ValueError or TypeError these functions raised before, so that a
    caller catching those keeps working."""


def _array(value: ArrayLike, name: str) -> NDArray[np.float64]:
    """``value`` as a float64 array; anything that is not numbers (None, 'abc', objects) is a
    `TransformError` naming ``name``."""
    if isinstance(value, str | bytes):
        raise TransformError(f"{name} must be numbers, not the {type(value).__name__} "
                             f"{value!r:.40}")
    try:
        return np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError, OverflowError):
        raise TransformError(f"{name} must be numbers, got {value!r:.60}") from None


def _vec3(value: ArrayLike, name: str) -> NDArray[np.float64]:
    arr = _array(value, name)
    if arr.shape != (3,):
        raise TransformError(f"{name} must be a 3-vector, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise TransformError(f"{name} must be finite, got {arr.tolist()}")
    return arr


def _finite(name: str, *values: float) -> tuple[float, ...]:
    """``values`` as finite floats (a number each: not None, a string or a bool)."""
    out = []
    for v in values:
        if isinstance(v, bool | np.bool_) or not isinstance(v, numbers.Real):
            raise TransformError(f"{name} must be numbers, got {v!r:.40} "
                                 f"({type(v).__name__})")
        f = float(v)
        if not math.isfinite(f):
            raise TransformError(f"{name} must be finite, got {v!r}")
        out.append(f)
    return tuple(out)


def _mat4(value: ArrayLike, name: str = "matrix") -> Matrix:
    arr = _array(value, name)
    if arr.shape != (4, 4):
        raise TransformError(f"{name} must be a 4x4 matrix, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise TransformError(f"{name} must contain only finite values")
    return arr


# --------------------------------------------------------------------------------------------
# viewing and projection (gluLookAt, gluPerspective, glFrustum, glOrtho)
# --------------------------------------------------------------------------------------------


def look_at(eye: ArrayLike, center: ArrayLike, up: ArrayLike) -> Matrix:
    """The gluLookAt viewing matrix.

    Maps ``eye`` to the origin and the direction towards ``center`` onto ``-z``; ``up``
    (projected to be orthogonal to the view direction) becomes ``+y``.  The result is a rigid
    motion (rotation then translation), so its inverse is cheap and its determinant is 1.

    Raises `TransformError` when ``eye == center`` or ``up`` is parallel to the view direction.
    """
    e = _vec3(eye, "eye")
    c = _vec3(center, "center")
    u = _vec3(up, "up")
    forward = c - e
    flen = float(np.linalg.norm(forward))
    if flen == 0.0:
        raise TransformError("look_at: eye and center coincide, the view direction is undefined")
    f = forward / flen
    side = np.cross(f, u)
    slen = float(np.linalg.norm(side))
    if slen <= 1e-12 * max(float(np.linalg.norm(u)), 1e-300):
        raise TransformError("look_at: up is zero or parallel to the view direction")
    s = side / slen
    true_up = np.cross(s, f)
    m = np.identity(4, dtype=np.float64)
    m[0, :3] = s
    m[1, :3] = true_up
    m[2, :3] = -f
    m[:3, 3] = -(m[:3, :3] @ e)
    return m


def frustum(
    left: float, right: float, bottom: float, top: float, near: float, far: float
) -> Matrix:
    """The glFrustum perspective projection.

    ``near`` and ``far`` are positive distances along ``-z``; the eye-space point
    ``(x, y, -near)`` with ``left <= x <= right``, ``bottom <= y <= top`` lands on the
    ``z_ndc = -1`` face, points at depth ``far`` on ``z_ndc = +1``.  Raises `TransformError` for the
    cases glFrustum rejects with INVALID_VALUE (non-positive near/far, empty ranges).
    """
    left, right, bottom, top, near, far = _finite("frustum bounds", left, right, bottom, top,
                                                  near, far)
    if near <= 0.0 or far <= 0.0:
        raise TransformError(f"frustum: near and far must be > 0, got near={near}, far={far}")
    if left == right or bottom == top or near == far:
        raise TransformError("frustum: left/right, bottom/top and near/far must differ")
    m = np.zeros((4, 4), dtype=np.float64)
    m[0, 0] = 2.0 * near / (right - left)
    m[0, 2] = (right + left) / (right - left)
    m[1, 1] = 2.0 * near / (top - bottom)
    m[1, 2] = (top + bottom) / (top - bottom)
    m[2, 2] = -(far + near) / (far - near)
    m[2, 3] = -2.0 * far * near / (far - near)
    m[3, 2] = -1.0
    return m


def perspective(fovy_degrees: float, aspect: float, near: float, far: float) -> Matrix:
    """The gluPerspective projection: a symmetric frustum.

    ``fovy_degrees`` is the full vertical field of view (0 < fovy < 180), ``aspect`` is
    width / height.  Same depth mapping as :func:`frustum` (near -> -1, far -> +1).
    """
    fovy_degrees, aspect, near, far = _finite("perspective arguments", fovy_degrees, aspect,
                                              near, far)
    if not 0.0 < fovy_degrees < 180.0:
        raise TransformError(f"perspective: fovy must be in (0, 180) degrees, got {fovy_degrees}")
    if aspect <= 0.0:
        raise TransformError(f"perspective: aspect must be > 0, got {aspect}")
    top = near * math.tan(math.radians(fovy_degrees) / 2.0)
    right = top * aspect
    return frustum(-right, right, -top, top, near, far)


def ortho(left: float, right: float, bottom: float, top: float, near: float, far: float) -> Matrix:
    """The glOrtho parallel projection.

    Maps ``x in [left, right]``, ``y in [bottom, top]`` and eye depth ``-z in [near, far]`` onto
    ``[-1, 1]`` (near -> ``z_ndc = -1``).  ``near``/``far`` may be negative, but each pair must
    differ.
    """
    left, right, bottom, top, near, far = _finite("ortho bounds", left, right, bottom, top,
                                                  near, far)
    if left == right or bottom == top or near == far:
        raise TransformError("ortho: left/right, bottom/top and near/far must differ")
    m = np.identity(4, dtype=np.float64)
    m[0, 0] = 2.0 / (right - left)
    m[1, 1] = 2.0 / (top - bottom)
    m[2, 2] = -2.0 / (far - near)
    m[0, 3] = -(right + left) / (right - left)
    m[1, 3] = -(top + bottom) / (top - bottom)
    m[2, 3] = -(far + near) / (far - near)
    return m


# --------------------------------------------------------------------------------------------
# modelling transforms (glTranslate, glScale, glRotate)
# --------------------------------------------------------------------------------------------


def _xyz(
    x: float | ArrayLike, y: float | None, z: float | None, name: str, uniform: bool
) -> NDArray[np.float64]:
    if y is None and z is None:
        arr = _array(x, name)
        if arr.ndim == 0 and uniform:
            arr = np.full(3, float(arr))
        return _vec3(arr, name)
    if y is None or z is None:
        raise TransformError(f"{name}: give either one 3-vector or all three of x, y, z")
    return _vec3([x, y, z], name)


def translate(x: float | ArrayLike, y: float | None = None, z: float | None = None) -> Matrix:
    """The glTranslate matrix; ``translate(x, y, z)`` or ``translate((x, y, z))``."""
    t = _xyz(x, y, z, "translate", uniform=False)
    m = np.identity(4, dtype=np.float64)
    m[:3, 3] = t
    return m


def scale(x: float | ArrayLike, y: float | None = None, z: float | None = None) -> Matrix:
    """The glScale matrix: ``scale(sx, sy, sz)``, ``scale((sx, sy, sz))`` or uniform ``scale(s)``.

    A zero factor makes the matrix singular (no inverse to track).
    """
    s = _xyz(x, y, z, "scale", uniform=True)
    return np.diag(np.append(s, 1.0))


def rotate(angle_degrees: float, axis: ArrayLike) -> Matrix:
    """The glRotate matrix: ``angle_degrees`` counter-clockwise about ``axis`` (right-hand rule).

    ``axis`` is normalised first; a zero axis raises `TransformError`.
    """
    (angle_degrees,) = _finite("rotate angle", angle_degrees)
    a = _vec3(axis, "axis")
    alen = float(np.linalg.norm(a))
    if alen == 0.0:
        raise TransformError("rotate: axis must be non-zero")
    x, y, z = a / alen
    theta = math.radians(angle_degrees)
    c, s = math.cos(theta), math.sin(theta)
    k = 1.0 - c
    m = np.identity(4, dtype=np.float64)
    m[:3, :3] = [
        [x * x * k + c, x * y * k - z * s, x * z * k + y * s],
        [y * x * k + z * s, y * y * k + c, y * z * k - x * s],
        [z * x * k - y * s, z * y * k + x * s, z * z * k + c],
    ]
    return m


def modelview_projection(projection: ArrayLike, modelview: ArrayLike) -> Matrix:
    """The MODELVIEW_PROJECTION_NV matrix ``C = P @ M`` (§2.14.5): modelview applied first."""
    return _mat4(projection, "projection") @ _mat4(modelview, "modelview")


# --------------------------------------------------------------------------------------------
# TrackMatrixNV
# --------------------------------------------------------------------------------------------

# Why programs read tracked matrices with DP4:
#
# The spec tracks the *rows* of the transformed matrix: row i goes to c[address + i].  With column
# vectors, component i of the product M @ v is the dot product of row i of M with v.  So the
# classic transform
#
#     DP4 o[HPOS].x, c[0], v[OPOS];
#     DP4 o[HPOS].y, c[1], v[OPOS];
#     DP4 o[HPOS].z, c[2], v[OPOS];
#     DP4 o[HPOS].w, c[3], v[OPOS];
#
# with MODELVIEW_PROJECTION_NV / IDENTITY_NV tracked at c[0] computes exactly o[HPOS] = (P M) v,
# one instruction per output component and no transposition anywhere.  (Tracking TRANSPOSE_NV
# instead puts the *columns* in c[a..a+3], which suits the MUL/MAD form
# ``x*col0 + y*col1 + z*col2 + w*col3``.)  Normals transform with the inverse transpose of the
# modelview, n' = (M^-1)^T n, so tracking MODELVIEW with INVERSE_TRANSPOSE_NV lets the same
# row-dot-product trick work with DP3 c[a+i], v[NRML].

_TRANSFORM_ALIASES: Final = {
    "identity": "identity",
    "inverse": "inverse",
    "transpose": "transpose",
    "inverse_transpose": "inverse_transpose",
}


def _transform_name(transform: str) -> str:
    if not isinstance(transform, str):
        raise TransformError(f"transform must be a string, got {type(transform).__name__}")
    key = transform.strip().lower()
    key = key.removeprefix("gl_").removesuffix("_nv")
    try:
        return _TRANSFORM_ALIASES[key]
    except KeyError:
        choices = ", ".join(f"{t!r}/{t.upper()}_NV" for t in TRANSFORMS)
        raise TransformError(f"unknown transform {transform!r}; expected one of "
                             f"{choices}") from None


def _checked_inverse(m: Matrix) -> Matrix:
    cond = float(np.linalg.cond(m))
    if not math.isfinite(cond) or cond > 1.0 / np.finfo(np.float64).eps:
        raise TransformError(
            f"track_matrix: the matrix is singular (condition number {cond:.3g}); "
            "INVERSE_NV / INVERSE_TRANSPOSE_NV need an invertible matrix"
        )
    return np.linalg.inv(m)


def transformed(matrix: ArrayLike, transform: str = "identity") -> Matrix:
    """``matrix`` after one of the TrackMatrixNV transforms, in float64 (no register layout)."""
    m = _mat4(matrix)
    kind = _transform_name(transform)
    if kind == "identity":
        return m.copy()
    if kind == "transpose":
        return m.T.copy()
    inv = _checked_inverse(m)
    return inv if kind == "inverse" else inv.T.copy()


def track_matrix(
    constants: ArrayLike | None, address: int, matrix: ArrayLike, transform: str = "identity"
) -> NDArray[np.float32]:
    """Return a copy of the program parameters with ``matrix`` tracked at ``c[address]``.

    Semantics of ``TrackMatrixNV(VERTEX_PROGRAM_NV, address, matrix, transform)`` (§2.14.5):
    the transformed matrix ``T`` is stored row-wise, ``T[i, :] -> c[address + i]`` for
    ``i = 0..3``.

    ``constants``: the ``(96, 4)`` program parameter file, or ``None`` for all zeros; it is never
    modified.  ``address``: a multiple of four with ``address + 3 <= 95`` (otherwise
    `TransformError`, the spec's INVALID_VALUE).  ``matrix``: the 4x4 matrix value itself (column
    vector convention, ``m[row, col]``).  ``transform``: ``"identity"``, ``"inverse"``,
    ``"transpose"`` or ``"inverse_transpose"``, or the GL enum names ``IDENTITY_NV`` ...
    ``INVERSE_TRANSPOSE_NV`` (case-insensitive, optional ``GL_`` prefix).  Requesting an inverse
    of a singular matrix raises `TransformError`.

    The arithmetic is done in float64 and rounded once to the float32 registers.
    """
    if isinstance(address, bool) or not isinstance(address, (int, np.integer)):
        raise TransformError(f"track_matrix: address must be an integer, got {address!r}")
    address = int(address)
    if address % 4 != 0:
        raise TransformError(f"track_matrix: address {address} is not a multiple of 4 "
                             "(INVALID_VALUE)")
    if address < 0 or address + 3 > NUM_PROGRAM_PARAMETERS - 1:
        raise TransformError(
            f"track_matrix: registers c[{address}]..c[{address + 3}] are outside "
            f"c[0]..c[{NUM_PROGRAM_PARAMETERS - 1}] (INVALID_VALUE)"
        )
    if constants is None:
        out = np.zeros((NUM_PROGRAM_PARAMETERS, 4), dtype=np.float32)
    else:
        src = _array(constants, "track_matrix: constants")
        if src.shape != (NUM_PROGRAM_PARAMETERS, 4):
            raise TransformError(
                f"track_matrix: constants must have shape ({NUM_PROGRAM_PARAMETERS}, 4), "
                f"got {src.shape}"
            )
        out = np.array(src, dtype=np.float32, copy=True)
    out[address : address + 4, :] = transformed(matrix, transform).astype(np.float32)
    return out
