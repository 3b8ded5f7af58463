"""Tests for vpasm.scene.transforms: GL-convention matrices and TrackMatrixNV register layout."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from vpasm.scene import transforms as tf

HAND = np.array(
    [
        [1.0, 2.0, 3.0, 4.0],
        [5.0, 6.0, 7.0, 8.0],
        [9.0, 10.0, 11.0, 12.0],
        [13.0, 14.0, 15.0, 16.0],
    ]
)


def apply(m: np.ndarray, point: list[float] | np.ndarray) -> np.ndarray:
    """Clip coordinates of a 3D point (w = 1) under ``m``."""
    return m @ np.append(np.asarray(point, dtype=np.float64), 1.0)


def ndc(m: np.ndarray, point: list[float] | np.ndarray) -> np.ndarray:
    clip = apply(m, point)
    return clip[:3] / clip[3]


def invertible() -> np.ndarray:
    return tf.translate(1.0, -2.0, 3.0) @ tf.rotate(30.0, (1.0, 2.0, 3.0)) @ tf.scale(2, 0.5, 4)


# --------------------------------------------------------------------------------------------
# track_matrix
# --------------------------------------------------------------------------------------------


class TestTrackMatrix:
    def test_identity_rows_go_to_consecutive_registers(self) -> None:
        c = tf.track_matrix(None, 8, HAND)
        assert c.shape == (96, 4)
        assert c.dtype == np.float32
        assert c[8].tolist() == [1.0, 2.0, 3.0, 4.0]
        assert c[9].tolist() == [5.0, 6.0, 7.0, 8.0]
        assert c[10].tolist() == [9.0, 10.0, 11.0, 12.0]
        assert c[11].tolist() == [13.0, 14.0, 15.0, 16.0]
        others = np.delete(c, [8, 9, 10, 11], axis=0)
        assert not others.any()

    def test_transpose_puts_columns_in_registers(self) -> None:
        c = tf.track_matrix(None, 0, HAND, "transpose")
        assert c[0].tolist() == [1.0, 5.0, 9.0, 13.0]
        assert c[3].tolist() == [4.0, 8.0, 12.0, 16.0]

    def test_inverse_of_translation_by_hand(self) -> None:
        c = tf.track_matrix(None, 4, tf.translate(1.0, 2.0, 3.0), "inverse")
        expected = [
            [1.0, 0.0, 0.0, -1.0],
            [0.0, 1.0, 0.0, -2.0],
            [0.0, 0.0, 1.0, -3.0],
            [0.0, 0.0, 0.0, 1.0],
        ]
        np.testing.assert_array_equal(c[4:8], expected)

    def test_inverse_times_matrix_is_identity(self) -> None:
        m = invertible()
        inv = tf.track_matrix(None, 12, m, "inverse")[12:16].astype(np.float64)
        np.testing.assert_allclose(m @ inv, np.identity(4), atol=1e-6)
        np.testing.assert_allclose(inv @ m, np.identity(4), atol=1e-6)

    def test_inverse_transpose(self) -> None:
        m = invertible()
        it = tf.track_matrix(None, 0, m, "inverse_transpose")[0:4].astype(np.float64)
        np.testing.assert_allclose(it.T @ m, np.identity(4), atol=1e-6)
        np.testing.assert_allclose(it, np.linalg.inv(m).T, rtol=1e-6, atol=1e-7)

    def test_inverse_transpose_keeps_normals_perpendicular(self) -> None:
        # Squash x by 2: the plane x + y = 0 has normal (1, 1, 0); after the transform its
        # tangent (1, -1, 0) becomes (2, -1, 0) and the normal must follow as (1, 2, 0)/..
        m = tf.scale(2.0, 1.0, 1.0)
        it = tf.track_matrix(None, 0, m, "INVERSE_TRANSPOSE_NV")[0:4].astype(np.float64)
        n = it[:3, :3] @ np.array([1.0, 1.0, 0.0])
        t = m[:3, :3] @ np.array([1.0, -1.0, 0.0])
        assert n @ t == pytest.approx(0.0, abs=1e-12)
        np.testing.assert_allclose(n, [0.5, 1.0, 0.0])

    @pytest.mark.parametrize(
        ("name", "canonical"),
        [
            ("IDENTITY_NV", "identity"),
            ("GL_INVERSE_NV", "inverse"),
            ("transpose_nv", "transpose"),
            ("INVERSE_TRANSPOSE_NV", "inverse_transpose"),
            ("Inverse_Transpose", "inverse_transpose"),
        ],
    )
    def test_gl_names_accepted(self, name: str, canonical: str) -> None:
        m = invertible()
        np.testing.assert_array_equal(
            tf.track_matrix(None, 0, m, name), tf.track_matrix(None, 0, m, canonical)
        )

    def test_unknown_transform(self) -> None:
        with pytest.raises(ValueError, match="unknown transform"):
            tf.track_matrix(None, 0, HAND, "inverse_nv_please")

    @pytest.mark.parametrize("address", [1, 2, 3, 5, 10, 94])
    def test_address_not_multiple_of_four(self, address: int) -> None:
        with pytest.raises(ValueError, match="multiple of 4"):
            tf.track_matrix(None, address, HAND)

    @pytest.mark.parametrize("address", [-4, 96, 100])
    def test_address_out_of_range(self, address: int) -> None:
        with pytest.raises(ValueError, match="outside"):
            tf.track_matrix(None, address, HAND)

    def test_last_legal_address(self) -> None:
        c = tf.track_matrix(None, 92, HAND)
        assert c[95].tolist() == [13.0, 14.0, 15.0, 16.0]

    @pytest.mark.parametrize("address", [4.0, True, "4"])
    def test_address_type(self, address: object) -> None:
        with pytest.raises(TypeError):
            tf.track_matrix(None, address, HAND)  # type: ignore[arg-type]

    def test_numpy_integer_address(self) -> None:
        c = tf.track_matrix(None, np.int64(4), HAND)
        assert c[4].tolist() == [1.0, 2.0, 3.0, 4.0]

    def test_input_not_mutated_and_other_registers_kept(self) -> None:
        base = np.arange(96 * 4, dtype=np.float64).reshape(96, 4)
        before = base.copy()
        c = tf.track_matrix(base, 16, HAND)
        np.testing.assert_array_equal(base, before)
        assert c is not base
        keep = [i for i in range(96) if not 16 <= i < 20]
        np.testing.assert_array_equal(c[keep], before[keep].astype(np.float32))
        np.testing.assert_array_equal(c[16:20], HAND.astype(np.float32))

    def test_result_is_a_fresh_array_even_for_float32_input(self) -> None:
        base = np.zeros((96, 4), dtype=np.float32)
        c = tf.track_matrix(base, 0, HAND)
        assert not np.shares_memory(c, base)
        assert not base.any()

    def test_bad_constants_shape(self) -> None:
        with pytest.raises(ValueError, match=r"\(96, 4\)"):
            tf.track_matrix(np.zeros((95, 4)), 0, HAND)

    def test_bad_matrix_shape(self) -> None:
        with pytest.raises(ValueError, match="4x4"):
            tf.track_matrix(None, 0, np.zeros((3, 3)))

    @pytest.mark.parametrize("transform", ["inverse", "inverse_transpose"])
    def test_singular_matrix(self, transform: str) -> None:
        singular = tf.scale(1.0, 0.0, 1.0)
        with pytest.raises(ValueError, match="singular"):
            tf.track_matrix(None, 0, singular, transform)
        with pytest.raises(ValueError, match="singular"):
            tf.track_matrix(None, 0, HAND, transform)  # rank 2

    def test_singular_matrix_fine_without_inverse(self) -> None:
        c = tf.track_matrix(None, 0, HAND, "transpose")
        assert c[1].tolist() == [2.0, 6.0, 10.0, 14.0]

    def test_dp4_rows_compute_the_transform(self) -> None:
        # What "DP4 o[HPOS].x, c[0], v[OPOS]" .. ".w, c[3]" computes with rows tracked.
        p = tf.perspective(60.0, 4.0 / 3.0, 0.5, 50.0)
        mv = tf.look_at((1.0, 2.0, 5.0), (0.0, 0.0, 0.0), (0.0, 1.0, 0.0))
        c = tf.track_matrix(None, 0, tf.modelview_projection(p, mv)).astype(np.float64)
        v = np.array([0.3, -0.7, 0.2, 1.0])
        hpos = np.array([c[i] @ v for i in range(4)])
        np.testing.assert_allclose(hpos, p @ mv @ v, rtol=1e-6)

    @settings(max_examples=50, deadline=None)
    @given(
        st.lists(st.floats(-10, 10, allow_nan=False), min_size=16, max_size=16),
        st.sampled_from([0, 4, 48, 92]),
    )
    def test_random_inverse(self, values: list[float], address: int) -> None:
        m = np.array(values).reshape(4, 4) + 25.0 * np.identity(4)  # diagonally dominant
        c = tf.track_matrix(None, address, m, "inverse")
        inv = c[address : address + 4].astype(np.float64)
        np.testing.assert_allclose(m @ inv, np.identity(4), atol=1e-5)


# --------------------------------------------------------------------------------------------
# viewing / projection
# --------------------------------------------------------------------------------------------


class TestLookAt:
    EYE = np.array([3.0, 4.0, 5.0])
    CENTER = np.array([-1.0, 0.5, 2.0])
    UP = np.array([0.0, 1.0, 0.0])

    def test_eye_to_origin_center_on_negative_z(self) -> None:
        m = tf.look_at(self.EYE, self.CENTER, self.UP)
        np.testing.assert_allclose(apply(m, self.EYE), [0.0, 0.0, 0.0, 1.0], atol=1e-12)
        dist = np.linalg.norm(self.CENTER - self.EYE)
        np.testing.assert_allclose(apply(m, self.CENTER), [0.0, 0.0, -dist, 1.0], atol=1e-12)

    def test_up_maps_into_upper_yz_half_plane(self) -> None:
        m = tf.look_at(self.EYE, self.CENTER, self.UP)
        up_eye = m[:3, :3] @ self.UP
        assert up_eye[0] == pytest.approx(0.0, abs=1e-12)
        assert up_eye[1] > 0.0

    def test_rigid(self) -> None:
        m = tf.look_at(self.EYE, self.CENTER, self.UP)
        r = m[:3, :3]
        np.testing.assert_allclose(r @ r.T, np.identity(3), atol=1e-12)
        assert np.linalg.det(r) == pytest.approx(1.0)
        np.testing.assert_array_equal(m[3], [0.0, 0.0, 0.0, 1.0])

    def test_default_camera_is_identity(self) -> None:
        m = tf.look_at((0, 0, 0), (0, 0, -1), (0, 1, 0))
        np.testing.assert_allclose(m, np.identity(4), atol=1e-15)

    def test_degenerate(self) -> None:
        with pytest.raises(ValueError, match="coincide"):
            tf.look_at((1, 1, 1), (1, 1, 1), (0, 1, 0))
        with pytest.raises(ValueError, match="parallel"):
            tf.look_at((0, 0, 0), (0, 5, 0), (0, 1, 0))
        with pytest.raises(ValueError, match="3-vector"):
            tf.look_at((0, 0), (0, 0, -1), (0, 1, 0))


class TestProjections:
    def test_perspective_near_far(self) -> None:
        n, f = 0.5, 40.0
        p = tf.perspective(45.0, 1.5, n, f)
        assert ndc(p, [0.1, -0.2, -n])[2] == pytest.approx(-1.0)
        assert ndc(p, [3.0, 2.0, -f])[2] == pytest.approx(1.0)
        mid = ndc(p, [0.0, 0.0, -2.0])[2]
        assert -1.0 < mid < 1.0

    def test_perspective_field_of_view_and_aspect(self) -> None:
        n, fovy, aspect = 1.0, 60.0, 2.0
        p = tf.perspective(fovy, aspect, n, 10.0)
        top = n * np.tan(np.radians(fovy / 2))
        np.testing.assert_allclose(ndc(p, [aspect * top, top, -n]), [1.0, 1.0, -1.0])
        # w_clip is the eye distance -z
        assert apply(p, [0.0, 0.0, -7.0])[3] == pytest.approx(7.0)

    def test_perspective_matches_glu_formula(self) -> None:
        f = 1.0 / np.tan(np.radians(30.0))
        expected = np.array(
            [
                [f / 2.0, 0, 0, 0],
                [0, f, 0, 0],
                [0, 0, (10 + 1) / (1 - 10), 2 * 10 * 1 / (1 - 10)],
                [0, 0, -1, 0],
            ]
        )
        np.testing.assert_allclose(tf.perspective(60.0, 2.0, 1.0, 10.0), expected)

    def test_frustum_corners(self) -> None:
        l_, r, b, t, n, f = -1.0, 3.0, -0.5, 2.0, 1.0, 20.0
        m = tf.frustum(l_, r, b, t, n, f)
        np.testing.assert_allclose(ndc(m, [l_, b, -n]), [-1.0, -1.0, -1.0])
        np.testing.assert_allclose(ndc(m, [r, t, -n]), [1.0, 1.0, -1.0])
        np.testing.assert_allclose(ndc(m, [r * f / n, b * f / n, -f]), [1.0, -1.0, 1.0])

    def test_ortho_corners(self) -> None:
        m = tf.ortho(-2.0, 4.0, 1.0, 3.0, -1.0, 5.0)
        np.testing.assert_allclose(ndc(m, [-2.0, 1.0, 1.0]), [-1.0, -1.0, -1.0])
        np.testing.assert_allclose(ndc(m, [4.0, 3.0, -5.0]), [1.0, 1.0, 1.0])
        assert apply(m, [0.0, 0.0, 0.0])[3] == 1.0

    @pytest.mark.parametrize(
        "args",
        [
            (0.0, 1.0, 1.0, 10.0),
            (180.0, 1.0, 1.0, 10.0),
            (60.0, 0.0, 1.0, 10.0),
            (60.0, 1.0, 0.0, 10.0),
            (60.0, 1.0, 1.0, 1.0),
            (60.0, 1.0, -1.0, 10.0),
        ],
    )
    def test_perspective_rejects(self, args: tuple[float, float, float, float]) -> None:
        with pytest.raises(ValueError):
            tf.perspective(*args)

    def test_frustum_and_ortho_reject(self) -> None:
        with pytest.raises(ValueError, match="> 0"):
            tf.frustum(-1, 1, -1, 1, 0.0, 10)
        with pytest.raises(ValueError, match="differ"):
            tf.frustum(1, 1, -1, 1, 1, 10)
        with pytest.raises(ValueError, match="differ"):
            tf.ortho(-1, 1, -1, 1, 2, 2)
        with pytest.raises(ValueError, match="finite"):
            tf.ortho(-1, float("inf"), -1, 1, 0, 1)


# --------------------------------------------------------------------------------------------
# modelling transforms
# --------------------------------------------------------------------------------------------


class TestModelling:
    def test_translate_forms(self) -> None:
        m = tf.translate(1.0, 2.0, 3.0)
        np.testing.assert_array_equal(m, tf.translate((1.0, 2.0, 3.0)))
        np.testing.assert_array_equal(apply(m, [1.0, 1.0, 1.0]), [2.0, 3.0, 4.0, 1.0])
        with pytest.raises(ValueError):
            tf.translate(1.0, 2.0)

    def test_scale_forms(self) -> None:
        np.testing.assert_array_equal(tf.scale(2.0), np.diag([2.0, 2.0, 2.0, 1.0]))
        np.testing.assert_array_equal(tf.scale(1, 2, 3), np.diag([1.0, 2.0, 3.0, 1.0]))
        np.testing.assert_array_equal(tf.scale([1, 2, 3]), np.diag([1.0, 2.0, 3.0, 1.0]))

    def test_rotate_right_hand_rule(self) -> None:
        np.testing.assert_allclose(
            tf.rotate(90.0, (0, 0, 1)) @ [1, 0, 0, 1], [0, 1, 0, 1], atol=1e-15
        )
        np.testing.assert_allclose(
            tf.rotate(90.0, (1, 0, 0)) @ [0, 1, 0, 1], [0, 0, 1, 1], atol=1e-15
        )
        np.testing.assert_allclose(
            tf.rotate(90.0, (0, 1, 0)) @ [0, 0, 1, 1], [1, 0, 0, 1], atol=1e-15
        )

    def test_rotate_axis_normalised_and_orthonormal(self) -> None:
        a = tf.rotate(37.0, (1.0, 2.0, 2.0))
        np.testing.assert_allclose(a, tf.rotate(37.0, (3.0, 6.0, 6.0)))
        r = a[:3, :3]
        np.testing.assert_allclose(r @ r.T, np.identity(3), atol=1e-15)
        assert np.linalg.det(r) == pytest.approx(1.0)
        axis = np.array([1.0, 2.0, 2.0]) / 3.0
        np.testing.assert_allclose(r @ axis, axis, atol=1e-15)
        np.testing.assert_allclose(a @ tf.rotate(-37.0, (1, 2, 2)), np.identity(4), atol=1e-15)

    def test_rotate_zero_axis(self) -> None:
        with pytest.raises(ValueError, match="non-zero"):
            tf.rotate(10.0, (0.0, 0.0, 0.0))

    def test_modelview_projection_order(self) -> None:
        p = tf.perspective(60.0, 1.0, 1.0, 10.0)
        mv = tf.translate(0.0, 0.0, -5.0)
        c = tf.modelview_projection(p, mv)
        np.testing.assert_array_equal(c, p @ mv)
        assert not np.allclose(c, mv @ p)
        # the origin of object space ends up 5 units in front of the camera
        assert apply(c, [0.0, 0.0, 0.0])[3] == pytest.approx(5.0)
