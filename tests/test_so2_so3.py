import numpy as np
import pytest
from hypothesis import given, strategies as st
from hypothesis.extra import numpy as hnp
from scipy.spatial.transform import Rotation

from rotflow import so2, so3
from conftest import angle, rotations3


def test_wrap_angle_hand_values():
    np.testing.assert_array_equal(so2.wrap_angle([np.pi, -np.pi, 0.0]), [np.pi, np.pi, 0.0])
    assert so2.wrap_angle(3 * np.pi) == pytest.approx(np.pi)
    assert so2.wrap_angle(-0.5) == -0.5


@given(st.floats(-50, 50))
def test_wrap_angle_range_and_equivalence(a):
    w = float(so2.wrap_angle(a))
    assert -np.pi < w <= np.pi
    assert np.cos(w) == pytest.approx(np.cos(a), abs=1e-12)
    assert np.sin(w) == pytest.approx(np.sin(a), abs=1e-12)


@given(angle)
def test_so2_round_trip(a):
    assert float(so2.angle_from_matrix(so2.matrix_from_angle(a))) == pytest.approx(a, abs=1e-14)


def test_so2_half_turn_is_plus_pi():
    # -pi and +pi are the same rotation; the convention (-pi, pi] picks +pi, also for -0.0 entries.
    m = np.array([[-1.0, 0.0], [-0.0, -1.0]])
    assert float(so2.angle_from_matrix(m)) == np.pi
    assert float(so2.angle_from_matrix(so2.matrix_from_angle(-np.pi))) == np.pi


def test_rodrigues_hand_value():
    r = so3.matrix_from_axis_angle([1.0, 0.0, 0.0], np.pi / 2)
    np.testing.assert_allclose(r @ [0.0, 1.0, 0.0], [0.0, 0.0, 1.0], atol=1e-15)


@given(rotations3(n=8))
def test_log_exp_round_trip_matches_scipy(r):
    axis, ang = so3.axis_angle_from_matrix(r)
    assert np.all((ang >= 0) & (ang <= np.pi))
    np.testing.assert_allclose(np.linalg.norm(axis, axis=-1), 1.0, atol=1e-14)
    np.testing.assert_allclose(so3.matrix_from_axis_angle(axis, ang), r, atol=1e-12)
    ref = Rotation.from_matrix(r).magnitude()
    np.testing.assert_allclose(ang, ref, atol=1e-10)


@pytest.mark.parametrize("delta", [0.0, 1e-8, -1e-8])
@pytest.mark.parametrize("axis", [[0, 0, 1], [1, 1, 1], [0.3, -0.9, 0.2], [-1, 0, 0]])
def test_log_near_pi(axis, delta):
    z = np.asarray(axis, float) / np.linalg.norm(axis)
    phi = np.pi - abs(delta)
    r = so3.matrix_from_axis_angle(z if delta >= 0 else -z, phi)
    ax, ang = so3.axis_angle_from_matrix(r)
    assert float(ang) == pytest.approx(phi, abs=1e-14)
    np.testing.assert_allclose(so3.matrix_from_axis_angle(ax, ang), r, atol=1e-14)
    if delta == 0.0:
        # Rodrigues at pi leaves a skew part of rounding size: the canonical sign is used.
        np.testing.assert_allclose(ax, z * so3.canonical_sign(z), atol=1e-14)
    else:
        np.testing.assert_allclose(ax, z if delta > 0 else -z, atol=1e-7)


@pytest.mark.parametrize("axis", [[0, 0, 1], [1, 1, 1], [0.3, -0.9, 0.2], [-1, 0, 0], [0, 1, -1], [0, -1, 1]])
def test_log_at_exactly_pi_is_deterministic(axis):
    z = np.asarray(axis, float) / np.linalg.norm(axis)
    r = 2 * np.outer(z, z) - np.eye(3)  # exactly symmetric: no skew part to choose the sign
    ax, ang = so3.axis_angle_from_matrix(r)
    assert float(ang) == pytest.approx(np.pi, abs=1e-15)
    first = ax[np.argmax(np.abs(ax) > 1e-9)]
    assert first > 0
    np.testing.assert_allclose(np.abs(ax @ z), 1.0, atol=1e-14)
    # the same half turn, rounded differently (as E1 E0^T of different frames), gives the same axis
    e0 = Rotation.random(50, rng=np.random.default_rng(0)).as_matrix()
    rel = (r @ e0) @ np.swapaxes(e0, -1, -2)
    axes, _ = so3.axis_angle_from_matrix(rel)
    np.testing.assert_allclose(axes, np.broadcast_to(ax, axes.shape), atol=1e-12)
    ax2, _ = so3.axis_angle_from_matrix(r.copy())
    np.testing.assert_array_equal(ax, ax2)


@pytest.mark.parametrize("phi", [0.0, 1e-8, 1e-12])
def test_log_near_zero(phi):
    z = np.array([0.0, 0.6, 0.8])
    ax, ang = so3.axis_angle_from_matrix(so3.matrix_from_axis_angle(z, phi))
    assert float(ang) == pytest.approx(phi, abs=1e-15)
    if phi == 0.0:
        np.testing.assert_array_equal(ax, [0.0, 0.0, 1.0])
    else:
        np.testing.assert_allclose(ax, z, atol=1e-7)


@given(hnp.arrays(np.float64, (5, 3, 3), elements=st.floats(-2, 2)))
def test_nearest_rotation_is_rotation_and_idempotent(m):
    r = so3.nearest_rotation(m + 3 * np.eye(3))
    np.testing.assert_allclose(r @ np.swapaxes(r, -1, -2), np.broadcast_to(np.eye(3), r.shape), atol=1e-12)
    np.testing.assert_allclose(np.linalg.det(r), 1.0, atol=1e-12)
    np.testing.assert_allclose(so3.nearest_rotation(r), r, atol=1e-12)


@given(rotations3(), rotations3())
def test_geodesic_angle_symmetric(a, b):
    assert float(so3.geodesic_angle(a, b)) == pytest.approx(float(so3.geodesic_angle(b, a)), abs=1e-10)
