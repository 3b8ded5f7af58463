"""Built-in meshes that feed vertex programs: positions and normals as float32 vertex arrays.

The centre piece is :func:`tetra_sphere`, the sphere of the lecture's SphereShading demo: a
regular tetrahedron whose faces are split recursively, the new vertices pushed out onto the unit
sphere.  :func:`uv_sphere`, :func:`grid` and :func:`torus` are small indexed meshes for tests and
examples; :func:`flat` turns any mesh into per-face vertices with face normals (flat shading);
:func:`read_mesh_file` reads an OBJ, PLY, STL or OFF file (through trimesh).

Conventions: triangles are wound counter-clockwise seen from the front (outside), so the
right-hand-rule normal ``(p1 - p0) x (p2 - p0)`` points outwards, as OpenGL's default front face
(``GL_CCW``) expects.  A mesh with ``triangles is None`` is a triangle soup: vertices ``3k``,
``3k+1``, ``3k+2`` form triangle ``k`` (what ``glBegin(GL_TRIANGLES)`` draws).
"""

from __future__ import annotations

import io
import logging
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Final

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "MAX_TETRA_DEPTH",
    "MESH_FORMATS",
    "Mesh",
    "MeshFileError",
    "flat",
    "grid",
    "read_mesh_file",
    "tetra_sphere",
    "torus",
    "triangle_normals",
    "uv_sphere",
]

#: Deepest subdivision :func:`tetra_sphere` accepts (depth 9 is 3 145 728 vertices).
MAX_TETRA_DEPTH: Final = 9


def _frozen_array(value: ArrayLike, dtype: type, name: str) -> NDArray:
    with np.errstate(over="ignore"):  # a float64 beyond float32 becomes Inf, refused below
        arr = np.array(value, dtype=dtype, copy=True, order="C")
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise ValueError(f"Mesh.{name} must have shape (N, 3), got {arr.shape}")
    if arr.dtype.kind == "f" and not np.isfinite(arr).all():
        # A NaN or infinite coordinate is never a surface; it would reach the program as data.
        row = int(np.argwhere(~np.isfinite(arr))[0][0])
        values = ", ".join(f"{x:g}" for x in arr[row])
        raise ValueError(f"Mesh.{name}: vertex {row} is ({values}); every value must be finite")
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True, eq=False)
class Mesh:
    """A triangle mesh: per-vertex ``positions`` and ``normals``, optional ``triangles``.

    ``positions`` and ``normals`` are read-only ``(N, 3)`` float32 arrays (object space);
    ``triangles`` is a read-only ``(T, 3)`` int32 index array, or ``None`` for a triangle soup
    whose consecutive vertex triples are the triangles.  Compare meshes by their arrays, not with
    ``==`` (equality is identity).
    """

    positions: NDArray[np.float32]
    normals: NDArray[np.float32]
    triangles: NDArray[np.int32] | None
    name: str

    def __post_init__(self) -> None:
        pos = _frozen_array(self.positions, np.float32, "positions")
        nrm = _frozen_array(self.normals, np.float32, "normals")
        if nrm.shape != pos.shape:
            raise ValueError(f"Mesh.normals shape {nrm.shape} does not match positions {pos.shape}")
        object.__setattr__(self, "positions", pos)
        object.__setattr__(self, "normals", nrm)
        if self.triangles is None:
            if len(pos) % 3 != 0:
                raise ValueError(f"a triangle soup needs a multiple of 3 vertices, got {len(pos)}")
            return
        raw = np.asarray(self.triangles)
        if raw.size and not np.issubdtype(raw.dtype, np.integer):
            raise ValueError(f"Mesh.triangles must hold integers, got dtype {raw.dtype}")
        tri = _frozen_array(raw.reshape(-1, 3) if raw.size == 0 else raw, np.int32, "triangles")
        if tri.size and (int(tri.min()) < 0 or int(tri.max()) >= len(pos)):
            raise ValueError(
                f"Mesh.triangles index out of range 0..{len(pos) - 1}: "
                f"min {int(tri.min())}, max {int(tri.max())}"
            )
        object.__setattr__(self, "triangles", tri)

    @property
    def vertex_count(self) -> int:
        """Number of vertices (rows of ``positions``)."""
        return int(self.positions.shape[0])

    @property
    def triangle_count(self) -> int:
        """Number of triangles, indexed or soup."""
        if self.triangles is None:
            return self.vertex_count // 3
        return int(self.triangles.shape[0])

    @property
    def indices(self) -> NDArray[np.int32]:
        """The ``(T, 3)`` corner indices: ``triangles``, or ``0, 1, 2, ...`` for a soup."""
        if self.triangles is not None:
            return self.triangles
        return np.arange(self.vertex_count, dtype=np.int32).reshape(-1, 3)


# --------------------------------------------------------------------------------------------
# argument checks
# --------------------------------------------------------------------------------------------


def _count(name: str, value: int, lo: int, hi: int | None = None) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise TypeError(f"{name} must be an integer, got {value!r}")
    v = int(value)
    if v < lo or (hi is not None and v > hi):
        span = f">= {lo}" if hi is None else f"in {lo}..{hi}"
        raise ValueError(f"{name} must be {span}, got {v}")
    return v


def _positive(name: str, value: float) -> float:
    v = float(value)
    if not math.isfinite(v) or v <= 0.0:
        raise ValueError(f"{name} must be a finite number > 0, got {value!r}")
    return v


def _unit_rows(v: NDArray[np.float64]) -> NDArray[np.float64]:
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


# --------------------------------------------------------------------------------------------
# normals
# --------------------------------------------------------------------------------------------


def triangle_normals(mesh: Mesh) -> NDArray[np.float32]:
    """Unit face normals, one per triangle, ``(T, 3)`` float32.

    ``normalize((p1 - p0) x (p2 - p0))`` computed in float64 (right-hand rule: outward for the
    counter-clockwise winding used here).  A degenerate (zero-area) triangle gets ``(0, 0, 0)``.
    """
    corners = mesh.positions.astype(np.float64)[mesh.indices]
    n = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])
    length = np.linalg.norm(n, axis=1, keepdims=True)
    safe = np.where(length > 0.0, length, 1.0)
    return (n / safe).astype(np.float32)


def flat(mesh: Mesh) -> Mesh:
    """The mesh un-indexed into per-face vertices, each carrying its triangle's face normal.

    The result is a triangle soup (``triangles is None``) with ``3 * T`` vertices; the three
    vertices of a triangle share one normal, which gives faceted (constant) shading even with a
    per-vertex lighting program.
    """
    corners = mesh.positions[mesh.indices].reshape(-1, 3)
    normals = np.repeat(triangle_normals(mesh), 3, axis=0)
    return Mesh(corners, normals, None, f"flat({mesh.name})")


# --------------------------------------------------------------------------------------------
# the lecture's sphere: recursive subdivision of a tetrahedron
# --------------------------------------------------------------------------------------------

# A regular tetrahedron inscribed in the unit sphere: one vertex on +z, the other three on the
# plane z = -1/3.  Each face below is listed counter-clockwise seen from outside.
_S2: Final = math.sqrt(2.0)
_S6: Final = math.sqrt(6.0)
_TETRA_VERTICES: Final = np.array(
    [
        [0.0, 0.0, 1.0],
        [0.0, 2.0 * _S2 / 3.0, -1.0 / 3.0],
        [-_S6 / 3.0, -_S2 / 3.0, -1.0 / 3.0],
        [_S6 / 3.0, -_S2 / 3.0, -1.0 / 3.0],
    ],
    dtype=np.float64,
)
_TETRA_FACES: Final = np.array([[0, 1, 2], [0, 2, 3], [0, 3, 1], [1, 3, 2]], dtype=np.intp)


def tetra_sphere(depth: int = 6) -> Mesh:
    """The SphereShading sphere: a tetrahedron subdivided ``depth`` times onto the unit sphere.

    Every level replaces each triangle ``(a, b, c)`` by four: the corner triangles
    ``(a, ab, ca)``, ``(ab, b, bc)``, ``(ca, bc, c)`` and the middle one ``(ab, bc, ca)``, where
    ``ab`` is the midpoint of edge ``a-b`` scaled back to length 1.  All four keep the parent's
    counter-clockwise (outward) winding.  The levels are done breadth-first on whole arrays, but
    the children of triangle ``t`` always land at ``4t .. 4t+3``, so the output order is the same
    depth-first order a recursive routine would emit.

    Like the demo's ``glBegin(GL_TRIANGLES)`` loop, vertices are not shared: the result is a
    triangle soup of ``4 * 4**depth`` triangles and ``3 * 4 * 4**depth`` vertices (depth 6:
    49 152, depth 7: 196 608).  Smooth normals equal the positions (the surface is the unit
    sphere); use :func:`flat` for the demo's constant-shading mode.  ``0 <= depth <= 9``.
    """
    depth = _count("depth", depth, 0, MAX_TETRA_DEPTH)
    tris = _TETRA_VERTICES[_TETRA_FACES]  # (T, 3 corners, 3 coords)
    for _ in range(depth):
        a, b, c = tris[:, 0], tris[:, 1], tris[:, 2]
        ab = _unit_rows(a + b)
        bc = _unit_rows(b + c)
        ca = _unit_rows(c + a)
        children = np.stack(
            [
                np.stack([a, ab, ca], axis=1),
                np.stack([ab, b, bc], axis=1),
                np.stack([ca, bc, c], axis=1),
                np.stack([ab, bc, ca], axis=1),
            ],
            axis=1,
        )  # (T, 4 children, 3 corners, 3 coords)
        tris = children.reshape(-1, 3, 3)
    positions = tris.reshape(-1, 3)
    return Mesh(positions, positions, None, f"tetra_sphere({depth})")


# --------------------------------------------------------------------------------------------
# indexed parametric meshes
# --------------------------------------------------------------------------------------------


def _quad_grid(rows: int, cols: int, wrap_rows: bool, wrap_cols: bool) -> NDArray[np.int32]:
    """Two triangles per cell of a ``rows x cols`` vertex lattice (row-major vertex ids).

    Cell ``(i, j)`` with corners ``p = (i, j)``, ``q = (i + 1, j)``, ``r = (i + 1, j + 1)``,
    ``s = (i, j + 1)`` becomes ``(p, q, r)`` and ``(p, r, s)``: counter-clockwise when
    ``d/d(row) x d/d(col)`` points to the front.  A wrapped direction joins its last line of
    vertices back to the first one.
    """
    nrows = rows if wrap_rows else rows - 1
    ncols = cols if wrap_cols else cols - 1
    i, j = np.meshgrid(np.arange(nrows), np.arange(ncols), indexing="ij")
    i1 = (i + 1) % rows
    j1 = (j + 1) % cols
    p = i * cols + j
    q = i1 * cols + j
    r = i1 * cols + j1
    s = i * cols + j1
    return np.stack([p, q, r, p, r, s], axis=-1).reshape(-1, 3).astype(np.int32)


def uv_sphere(stacks: int, slices: int, radius: float = 1.0) -> Mesh:
    """A latitude/longitude sphere of ``radius`` about the origin, poles on the z axis.

    ``stacks >= 2`` bands from pole to pole, ``slices >= 3`` segments around.  Each pole is a
    single vertex: ``2 + (stacks - 1) * slices`` vertices and ``2 * slices * (stacks - 1)``
    triangles, wound outwards; normals are the unit radial directions.
    """
    stacks = _count("stacks", stacks, 2)
    slices = _count("slices", slices, 3)
    radius = _positive("radius", radius)
    theta = np.pi * np.arange(1, stacks) / stacks  # polar angle from +z, poles excluded
    phi = 2.0 * np.pi * np.arange(slices) / slices
    st, ct = np.sin(theta)[:, None], np.cos(theta)[:, None]
    ring = np.stack(
        [st * np.cos(phi), st * np.sin(phi), np.broadcast_to(ct, (stacks - 1, slices))], axis=-1
    ).reshape(-1, 3)
    unit = np.concatenate([[[0.0, 0.0, 1.0]], ring, [[0.0, 0.0, -1.0]]])
    north, south = 0, len(unit) - 1
    j = np.arange(slices)
    j1 = (j + 1) % slices
    # (theta, phi) is right-handed with the outward radius: step theta first, then phi.
    top = np.stack([np.full(slices, north), 1 + j, 1 + j1], axis=1)
    middle = 1 + _quad_grid(stacks - 1, slices, wrap_rows=False, wrap_cols=True)
    last = 1 + (stacks - 2) * slices
    bottom = np.stack([last + j, np.full(slices, south), last + j1], axis=1)
    triangles = np.concatenate([top, middle, bottom]).astype(np.int32)
    return Mesh(radius * unit, unit, triangles, f"uv_sphere({stacks}, {slices})")


def grid(nx: int, ny: int, size: float = 2.0) -> Mesh:
    """A square ``size x size`` patch of the plane ``z = 0`` centred on the origin, facing +z.

    ``nx >= 1`` and ``ny >= 1`` cells along x and y: ``(nx + 1) * (ny + 1)`` vertices,
    ``2 * nx * ny`` triangles counter-clockwise seen from +z, every normal ``(0, 0, 1)``.
    """
    nx = _count("nx", nx, 1)
    ny = _count("ny", ny, 1)
    size = _positive("size", size)
    xs = np.linspace(-size / 2.0, size / 2.0, nx + 1)
    ys = np.linspace(-size / 2.0, size / 2.0, ny + 1)
    # Rows run along x and columns along y: d/dx x d/dy = +z, the front side.
    gx, gy = np.meshgrid(xs, ys, indexing="ij")
    positions = np.stack([gx, gy, np.zeros_like(gx)], axis=-1).reshape(-1, 3)
    normals = np.broadcast_to([0.0, 0.0, 1.0], positions.shape)
    triangles = _quad_grid(nx + 1, ny + 1, wrap_rows=False, wrap_cols=False)
    return Mesh(positions, normals, triangles, f"grid({nx}, {ny})")


def torus(R: float = 1.0, r: float = 0.25, nu: int = 32, nv: int = 16) -> Mesh:
    """A ring torus about the z axis: tube radius ``r`` around a circle of radius ``R``.

    ``0 < r < R``; ``nu >= 3`` segments around the z axis, ``nv >= 3`` around the tube.  The
    vertex for angles ``(u, v)`` is ``((R + r cos v) cos u, (R + r cos v) sin u, r sin v)`` and its
    normal ``(cos v cos u, cos v sin u, sin v)``.  Both directions wrap: ``nu * nv`` vertices,
    ``2 * nu * nv`` triangles, wound outwards.
    """
    R = _positive("R", R)
    r = _positive("r", r)
    if r >= R:
        raise ValueError(f"torus needs 0 < r < R (a ring torus), got R={R}, r={r}")
    nu = _count("nu", nu, 3)
    nv = _count("nv", nv, 3)
    u = 2.0 * np.pi * np.arange(nu) / nu
    v = 2.0 * np.pi * np.arange(nv) / nv
    cu, su = np.cos(u)[:, None], np.sin(u)[:, None]
    cv, sv = np.cos(v)[None, :], np.sin(v)[None, :]
    normals = np.stack([cv * cu, cv * su, np.broadcast_to(sv, (nu, nv))], axis=-1).reshape(-1, 3)
    centres = np.stack([R * cu, R * su, np.zeros_like(cu)], axis=-1)
    positions = np.broadcast_to(centres, (nu, nv, 3)).reshape(-1, 3) + r * normals
    # d/du x d/dv points outwards; rows are u, columns v, both wrap.
    triangles = _quad_grid(nu, nv, wrap_rows=True, wrap_cols=True)
    return Mesh(positions, normals, triangles, f"torus({R:g}, {r:g}, {nu}, {nv})")


# --------------------------------------------------------------------------------------------
# mesh files
# --------------------------------------------------------------------------------------------

#: The formats :func:`read_mesh_file` reads (by file suffix); OBJ and OFF are text formats.
MESH_FORMATS: Final = ("obj", "ply", "stl", "off")
_TEXT_FORMATS: Final = ("obj", "off")
_FLT_MAX: Final = float(np.finfo(np.float32).max)


class MeshFileError(ValueError):
    """A mesh file that cannot be read; the message names the file and says why."""


def read_mesh_file(path: str | Path, name: str | None = None
                   ) -> tuple[Mesh, NDArray[np.float64] | None]:
    """The mesh in an OBJ, PLY, STL or OFF file, and its ``(N, 4)`` RGBA vertex colours in
    0..1 (``None`` when the file has none).

    Vertices and triangles as the file has them (``process=False``: nothing merged or
    reordered, polygons split into triangles); normals from the file, else trimesh's
    angle-weighted vertex normals. Every problem is one `MeshFileError` whose message starts
    with ``name`` (default: the path): no such file, a folder, an unknown suffix, binary bytes
    in a text format, a file trimesh cannot parse, no triangles, a NaN or infinite coordinate.
    """
    p = Path(path)
    label = name if name is not None else str(path)
    fmt = p.suffix.lower().lstrip(".")
    if p.is_dir():
        raise MeshFileError(f"{label} is a folder, not a mesh file")
    if fmt not in MESH_FORMATS:
        raise MeshFileError(f"{label}: unknown mesh format {p.suffix or '(no suffix)'!r}; "
                            "vpasm reads .obj, .ply, .stl and .off files")
    try:
        data = p.read_bytes()
    except FileNotFoundError:
        raise MeshFileError(f"{label}: no such file") from None
    except OSError as exc:
        raise MeshFileError(f"{label}: cannot read: {exc.strerror or exc}") from None
    if fmt in _TEXT_FORMATS:
        nul = data.find(b"\0")
        if nul >= 0:
            raise MeshFileError(f"{label}: binary data (a NUL byte at offset {nul}), but an "
                                f"{fmt.upper()} file is text")
        # OBJ and OFF keywords and numbers are ASCII; other bytes can only be in comments or
        # names, so latin-1 (one character per byte) reads any file that is not UTF-8.
        try:
            text = data.decode("utf-8")
        except UnicodeDecodeError:
            text = data.decode("latin-1")
        stream: io.IOBase = io.StringIO(text)
    else:
        stream = io.BytesIO(data)
    loaded = _trimesh_load(stream, fmt, p, label)
    faces = np.asarray(getattr(loaded, "faces", np.zeros((0, 3))))
    if faces.size == 0:
        raise MeshFileError(f"{label} holds no triangles")
    positions = np.asarray(loaded.vertices, dtype=np.float64)
    # Before the normals, which trimesh would compute from a NaN with NumPy's warnings.
    bad = ~(np.abs(positions) <= _FLT_MAX)
    if bad.any():
        row = int(np.argwhere(bad)[0][0])
        values = ", ".join(f"{x:g}" for x in positions[row])
        raise MeshFileError(f"{label}: vertex {row} is ({values}); coordinates must be finite "
                            "float32 numbers")
    try:
        with np.errstate(all="ignore"):
            normals = np.asarray(loaded.vertex_normals, dtype=np.float64)
    except Exception as exc:  # trimesh derives them from the faces: a bad face shows here
        raise MeshFileError(f"{label}: not a usable {fmt.upper()} mesh ({_why(exc)})") from None
    colors = None
    visual = getattr(loaded, "visual", None)
    if visual is not None and getattr(visual, "kind", None) == "vertex":
        colors = np.asarray(visual.vertex_colors, dtype=np.float64)[:, :4] / 255.0
    try:
        return Mesh(positions, normals, faces.astype(np.int64), p.name), colors
    except ValueError as exc:
        raise MeshFileError(f"{label}: {exc}") from None


def _trimesh_load(stream: io.IOBase, fmt: str, path: Path, label: str) -> object:
    import trimesh

    # trimesh reports through the logging module, and Python prints a library's warnings to
    # stderr when the application configured no logging: a handler of our own keeps them out
    # of vpasm's output (its errors still raise, and become the message below).
    logger = logging.getLogger("trimesh")
    if not logger.handlers:
        logger.addHandler(logging.NullHandler())
    try:
        return trimesh.load(stream, file_type=fmt, force="mesh", process=False,
                            resolver=trimesh.resolvers.FilePathResolver(str(path)))
    except Exception as exc:  # a parser fails in its own ways on a bad file: say which file
        raise MeshFileError(f"{label}: not a readable {fmt.upper()} mesh ({_why(exc)})"
                            ) from None


def _why(exc: BaseException) -> str:
    if isinstance(exc, KeyError):  # a PLY without x, y, z (or an OBJ face without vertices)
        return f"no {exc.args[0]!r} in the file, which a mesh needs"
    if isinstance(exc, IndexError):
        return "a face refers to a vertex the file does not have"
    return str(exc) or type(exc).__name__
