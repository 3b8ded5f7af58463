"""Tests for vpasm.scene.meshes: the subdivided-tetrahedron sphere and the small indexed meshes."""

from __future__ import annotations

import dataclasses
from collections import Counter

import numpy as np
import pytest

from vpasm.scene import meshes
from vpasm.scene.meshes import Mesh


def weld(mesh: Mesh) -> np.ndarray:
    """Indices into the distinct positions (a soup shares bit-identical corner positions)."""
    _, inverse = np.unique(mesh.positions, axis=0, return_inverse=True)
    return inverse.reshape(-1)[mesh.indices]


def assert_closed_and_consistent(tris: np.ndarray) -> None:
    """Every directed edge occurs once and its reverse once: a closed, consistently wound
    surface."""
    directed = Counter()
    for a, b in np.concatenate([tris[:, [0, 1]], tris[:, [1, 2]], tris[:, [2, 0]]]).tolist():
        directed[(a, b)] += 1
    assert max(directed.values()) == 1, "an edge is used twice in the same direction"
    for a, b in directed:
        assert (b, a) in directed, f"edge {a}->{b} has no partner"


def centroids(mesh: Mesh) -> np.ndarray:
    return mesh.positions.astype(np.float64)[mesh.indices].mean(axis=1)


def assert_unit(v: np.ndarray, tol: float = 1e-6) -> None:
    np.testing.assert_allclose(np.linalg.norm(v.astype(np.float64), axis=1), 1.0, atol=tol)


# --------------------------------------------------------------------------------------------
# tetra_sphere
# --------------------------------------------------------------------------------------------


class TestTetraSphere:
    @pytest.mark.parametrize("depth", range(8))
    def test_counts(self, depth: int) -> None:
        m = meshes.tetra_sphere(depth)
        assert m.triangles is None
        assert m.triangle_count == 4 * 4**depth
        assert m.vertex_count == 3 * 4 * 4**depth
        assert m.positions.dtype == np.float32
        assert m.normals.dtype == np.float32

    def test_named_sizes(self) -> None:
        assert meshes.tetra_sphere(6).vertex_count == 49152
        assert meshes.tetra_sphere(7).vertex_count == 196608
        assert meshes.tetra_sphere().vertex_count == 49152

    @pytest.mark.parametrize("depth", [0, 1, 4, 7])
    def test_unit_positions_and_normals(self, depth: int) -> None:
        m = meshes.tetra_sphere(depth)
        assert_unit(m.positions)
        assert_unit(m.normals)
        np.testing.assert_array_equal(m.normals, m.positions)

    @pytest.mark.parametrize("depth", [0, 1, 2, 5, 7])
    def test_outward_winding(self, depth: int) -> None:
        m = meshes.tetra_sphere(depth)
        dots = np.einsum("ij,ij->i", meshes.triangle_normals(m).astype(np.float64), centroids(m))
        assert (dots > 0.0).all()
        # on a fine sphere the face normal is almost the radial direction
        if depth >= 5:
            assert dots.min() > 0.99

    def test_depth_zero_is_regular_tetrahedron(self) -> None:
        m = meshes.tetra_sphere(0)
        verts = np.unique(m.positions, axis=0).astype(np.float64)
        assert len(verts) == 4
        gram = verts @ verts.T
        off = gram[~np.eye(4, dtype=bool)]
        np.testing.assert_allclose(off, -1.0 / 3.0, atol=1e-6)

    @pytest.mark.parametrize("depth", [0, 1, 2, 3, 4])
    def test_closed_surface_with_shared_midpoints(self, depth: int) -> None:
        m = meshes.tetra_sphere(depth)
        tris = weld(m)
        # Euler: V - E + F = 2 with E = 3F/2
        assert len(np.unique(tris)) == 2 * 4**depth + 2
        assert_closed_and_consistent(tris)

    def test_children_follow_their_parent(self) -> None:
        coarse = meshes.tetra_sphere(2).positions.reshape(-1, 3, 3)
        fine = meshes.tetra_sphere(3).positions.reshape(-1, 4, 3, 3)
        # each parent corner is a corner of one of its four children, in place
        np.testing.assert_array_equal(fine[:, 0, 0], coarse[:, 0])
        np.testing.assert_array_equal(fine[:, 1, 1], coarse[:, 1])
        np.testing.assert_array_equal(fine[:, 2, 2], coarse[:, 2])

    def test_area_approaches_sphere(self) -> None:
        m = meshes.tetra_sphere(6)
        c = m.positions.astype(np.float64).reshape(-1, 3, 3)
        area = 0.5 * np.linalg.norm(np.cross(c[:, 1] - c[:, 0], c[:, 2] - c[:, 0]), axis=1).sum()
        assert area == pytest.approx(4.0 * np.pi, rel=2e-3)
        assert area < 4.0 * np.pi  # inscribed polyhedron

    @pytest.mark.parametrize("depth", [-1, 10])
    def test_depth_range(self, depth: int) -> None:
        with pytest.raises(ValueError, match="depth"):
            meshes.tetra_sphere(depth)

    @pytest.mark.parametrize("depth", [1.5, True, "3"])
    def test_depth_type(self, depth: object) -> None:
        with pytest.raises(TypeError, match="depth"):
            meshes.tetra_sphere(depth)  # type: ignore[arg-type]


# --------------------------------------------------------------------------------------------
# flat / triangle_normals
# --------------------------------------------------------------------------------------------


class TestFlat:
    @pytest.mark.parametrize(
        "mesh",
        [
            meshes.tetra_sphere(2),
            meshes.uv_sphere(6, 9),
            meshes.torus(2.0, 0.5, 12, 7),
            meshes.grid(3, 2, 1.0),
        ],
        ids=lambda m: m.name,
    )
    def test_flat_normals_shared_per_triangle(self, mesh: Mesh) -> None:
        f = meshes.flat(mesh)
        assert f.triangles is None
        assert f.vertex_count == 3 * mesh.triangle_count
        n = f.normals.reshape(-1, 3, 3)
        np.testing.assert_array_equal(n[:, 0], n[:, 1])
        np.testing.assert_array_equal(n[:, 0], n[:, 2])
        assert_unit(f.normals)
        np.testing.assert_array_equal(f.positions.reshape(-1, 3, 3), mesh.positions[mesh.indices])
        np.testing.assert_array_equal(n[:, 0], meshes.triangle_normals(mesh))
        assert mesh.name in f.name

    def test_triangle_normal_by_hand(self) -> None:
        m = Mesh(
            np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 0], [0, 0, 2], [3, 0, 0]]),
            np.zeros((6, 3)),
            None,
            "two",
        )
        np.testing.assert_allclose(meshes.triangle_normals(m), [[0, 0, 1], [0, 1, 0]])

    def test_degenerate_triangle_gets_zero_normal(self) -> None:
        m = Mesh(np.array([[0, 0, 0], [1, 1, 1], [2, 2, 2]]), np.zeros((3, 3)), None, "line")
        np.testing.assert_array_equal(meshes.triangle_normals(m), [[0.0, 0.0, 0.0]])


# --------------------------------------------------------------------------------------------
# indexed meshes
# --------------------------------------------------------------------------------------------


class TestUVSphere:
    @pytest.mark.parametrize(("stacks", "slices"), [(2, 3), (4, 8), (16, 32)])
    def test_counts_and_topology(self, stacks: int, slices: int) -> None:
        m = meshes.uv_sphere(stacks, slices)
        assert m.vertex_count == 2 + (stacks - 1) * slices
        assert m.triangle_count == 2 * slices * (stacks - 1)
        assert m.triangles is not None and m.triangles.dtype == np.int32
        assert_closed_and_consistent(m.triangles)

    def test_geometry(self) -> None:
        m = meshes.uv_sphere(10, 14, radius=2.5)
        np.testing.assert_allclose(np.linalg.norm(m.positions, axis=1), 2.5, rtol=1e-6)
        assert_unit(m.normals)
        np.testing.assert_allclose(m.normals * 2.5, m.positions, atol=1e-6)
        dots = np.einsum("ij,ij->i", meshes.triangle_normals(m), centroids(m))
        assert (dots > 0).all()

    def test_rejects(self) -> None:
        with pytest.raises(ValueError, match="stacks"):
            meshes.uv_sphere(1, 8)
        with pytest.raises(ValueError, match="slices"):
            meshes.uv_sphere(4, 2)
        with pytest.raises(ValueError, match="radius"):
            meshes.uv_sphere(4, 8, radius=0.0)


class TestTorus:
    def test_counts_and_topology(self) -> None:
        m = meshes.torus(2.0, 0.5, 24, 10)
        assert m.vertex_count == 240
        assert m.triangle_count == 480
        assert m.triangles is not None
        assert_closed_and_consistent(m.triangles)

    def test_geometry(self) -> None:
        big, small = 2.0, 0.5
        m = meshes.torus(big, small, 24, 10)
        p = m.positions.astype(np.float64)
        ring = big * p[:, :2] / np.linalg.norm(p[:, :2], axis=1, keepdims=True)
        centre = np.column_stack([ring, np.zeros(len(p))])
        np.testing.assert_allclose(np.linalg.norm(p - centre, axis=1), small, rtol=1e-6)
        assert_unit(m.normals)
        np.testing.assert_allclose((p - centre) / small, m.normals, atol=1e-6)

    def test_outward_winding(self) -> None:
        m = meshes.torus(1.0, 0.3, 20, 12)
        fn = meshes.triangle_normals(m).astype(np.float64)
        vn = m.normals.astype(np.float64)[m.indices].mean(axis=1)
        dots = np.einsum("ij,ij->i", fn, vn)
        assert dots.min() > 0.9

    def test_rejects(self) -> None:
        with pytest.raises(ValueError, match="r < R"):
            meshes.torus(1.0, 1.0, 8, 8)
        with pytest.raises(ValueError, match="nu"):
            meshes.torus(1.0, 0.2, 2, 8)
        with pytest.raises(ValueError, match="nv"):
            meshes.torus(1.0, 0.2, 8, 2)
        with pytest.raises(ValueError, match="R"):
            meshes.torus(-1.0, 0.2, 8, 8)


class TestGrid:
    def test_counts_and_geometry(self) -> None:
        m = meshes.grid(4, 3, 2.0)
        assert m.vertex_count == 5 * 4
        assert m.triangle_count == 2 * 4 * 3
        assert (m.positions[:, 2] == 0.0).all()
        np.testing.assert_array_equal(m.normals, np.tile([0.0, 0.0, 1.0], (20, 1)))
        np.testing.assert_allclose(m.positions[:, :2].min(axis=0), [-1.0, -1.0])
        np.testing.assert_allclose(m.positions[:, :2].max(axis=0), [1.0, 1.0])
        np.testing.assert_allclose(meshes.triangle_normals(m), np.tile([0, 0, 1], (24, 1)))

    def test_area(self) -> None:
        m = meshes.grid(5, 7, 3.0)
        c = m.positions.astype(np.float64)[m.indices]
        area = 0.5 * np.linalg.norm(np.cross(c[:, 1] - c[:, 0], c[:, 2] - c[:, 0]), axis=1).sum()
        assert area == pytest.approx(9.0)

    def test_rejects(self) -> None:
        with pytest.raises(ValueError, match="nx"):
            meshes.grid(0, 3)
        with pytest.raises(ValueError, match="size"):
            meshes.grid(2, 3, -1.0)


# --------------------------------------------------------------------------------------------
# the Mesh container
# --------------------------------------------------------------------------------------------


class TestMesh:
    def test_frozen_and_read_only(self) -> None:
        m = meshes.grid(1, 1)
        with pytest.raises(dataclasses.FrozenInstanceError):
            m.name = "other"  # type: ignore[misc]
        with pytest.raises(ValueError):
            m.positions[0, 0] = 5.0
        assert m.triangles is not None
        with pytest.raises(ValueError):
            m.triangles[0, 0] = 1

    def test_does_not_alias_inputs(self) -> None:
        pos = np.zeros((3, 3), dtype=np.float32)
        m = Mesh(pos, pos, None, "t")
        pos[0, 0] = 1.0
        assert m.positions[0, 0] == 0.0

    def test_validation(self) -> None:
        with pytest.raises(ValueError, match="does not match"):
            Mesh(np.zeros((3, 3)), np.zeros((6, 3)), None, "x")
        with pytest.raises(ValueError, match="multiple of 3"):
            Mesh(np.zeros((4, 3)), np.zeros((4, 3)), None, "x")
        with pytest.raises(ValueError, match="out of range"):
            Mesh(np.zeros((3, 3)), np.zeros((3, 3)), np.array([[0, 1, 3]]), "x")
        with pytest.raises(ValueError, match=r"\(N, 3\)"):
            Mesh(np.zeros((3, 2)), np.zeros((3, 2)), None, "x")
        with pytest.raises(ValueError, match="integers"):
            Mesh(np.zeros((3, 3)), np.zeros((3, 3)), np.array([[0.0, 1.0, 2.0]]), "x")
