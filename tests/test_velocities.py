"""Closed-form velocities of the flows: d/dt of positions, checked against independent oracles.

The rotational flow of one oriented point is the screw motion T_t = exp(t xi) T0 (scipy's
RigidTransform exponential coordinates xi = (omega, v)), whose point velocity is omega x x_t + v; the
other flows are checked against a Richardson-extrapolated central difference of their positions.
"""

import numpy as np
import pytest
from hypothesis import given, strategies as st
from hypothesis.extra import numpy as hnp
from scipy.spatial.transform import RigidTransform, Rotation

from rotflow import RotationalFlow, StraightFlow, flow_between, so2
from rotflow.align import AlignedFlow
from rotflow.keyframes import KeyframeFlow
from rotflow.io import read_shape
from rotflow.io.series import velocity
from conftest import DATA, coord, points, rotations2, rotations3


def richardson(flow, t, h=1e-3):
    """d/dt of flow.positions at t, fourth order: (8 (x(t+h) - x(t-h)) - (x(t+2h) - x(t-2h))) / 12h."""
    x = flow.positions
    return (8 * (x(t + h) - x(t - h)) - (x(t + 2 * h) - x(t - 2 * h))) / (12 * h)


@given(points(1, 10, d=3), st.data(), st.floats(-0.5, 1.5))
def test_3d_velocity_is_the_screw_motions(p0, data, t):
    n = len(p0)
    p1 = data.draw(hnp.arrays(np.float64, (n, 3), elements=coord))
    e0, e1 = data.draw(rotations3(n)), data.draw(rotations3(n))
    f = RotationalFlow(p0, e0, p1, e1)
    keep = f.angles < np.pi - 1e-3  # away from pi, where the screw's direction is ambiguous
    t0 = RigidTransform.from_components(p0[keep], Rotation.from_matrix(e0[keep]))
    t1 = RigidTransform.from_components(p1[keep], Rotation.from_matrix(e1[keep]))
    xi = (t1 * t0.inv()).as_exp_coords()
    xt = (RigidTransform.from_exp_coords(t * xi) * t0).translation
    oracle = np.cross(xi[:, :3], xt) + xi[:, 3:]
    scale = 1 + np.abs(p0).max() + np.abs(p1).max()
    np.testing.assert_allclose(f.velocities(t)[keep], oracle, atol=1e-9 * scale)


@given(points(1, 10, d=2), st.data(), st.floats(-0.5, 1.5))
def test_2d_velocity_turns_about_the_centre(p0, data, t):
    n = len(p0)
    p1 = data.draw(hnp.arrays(np.float64, (n, 2), elements=coord))
    e0, e1 = data.draw(rotations2(n)), data.draw(rotations2(n))
    f = RotationalFlow(p0, e0, p1, e1)
    v = f.velocities(t)
    turning = np.abs(f.angles) > 1e-3
    # on the circle about c with angular speed theta: v = theta J (x_t - c)
    r = f.positions(t) - f.centers
    oracle = f.angles[:, None] * np.stack([-r[:, 1], r[:, 0]], axis=-1)
    scale = 1 + np.abs(p0).max() + np.abs(p1).max()
    np.testing.assert_allclose(v[turning], oracle[turning], atol=1e-8 * scale)
    np.testing.assert_allclose(v, richardson(f, t), atol=1e-6 * scale)


@pytest.mark.parametrize("angle", [0.0, 1e-12, 1e-6, 0.5, np.pi - 1e-9, np.pi])
@pytest.mark.parametrize("d", [2, 3])
def test_degenerate_angles(angle, d):
    p0 = np.array([[1.0, 0.5, -0.2][:d], [0.0, 0.0, 0.0][:d]])
    p1 = np.array([[-0.3, 2.0, 0.7][:d], [0.0, 0.0, 0.0][:d]])  # the second vertex does not move
    if d == 2:
        e1 = so2.matrix_from_angle(angle)
    else:
        e1 = Rotation.from_rotvec(angle * np.array([0.0, 0.6, 0.8])).as_matrix()
    f = RotationalFlow(p0, np.eye(d), p1, np.stack([e1, e1]))
    for t in (0.0, 0.25, 1.0):
        v = f.velocities(t)
        np.testing.assert_allclose(v, richardson(f, t), atol=1e-7)
        np.testing.assert_array_equal(v[1], np.zeros(d))  # coincident points stay
    if angle < 1e-6:  # no turn: the straight line's constant velocity
        np.testing.assert_allclose(f.velocities(0.3)[0], p1[0] - p0[0], atol=1e-11)


@given(points(1, 8, d=3), st.data())
def test_speed_is_constant_along_each_helix(p0, data):
    n = len(p0)
    p1 = data.draw(hnp.arrays(np.float64, (n, 3), elements=coord))
    f = RotationalFlow(p0, np.eye(3), p1, data.draw(rotations3(n)))
    speed = np.linalg.norm(f.velocities(np.linspace(-0.5, 1.5, 9)), axis=-1)
    np.testing.assert_allclose(speed, np.broadcast_to(speed[0], speed.shape), atol=1e-9 * (1 + speed.max()))


def test_straight_velocity_and_shapes():
    rng = np.random.default_rng(0)
    p0, p1 = rng.normal(size=(2, 3, 4, 3))  # a batch (3, 4) of points
    f = StraightFlow(p0, np.eye(3), p1, np.eye(3))
    assert f.velocities(0.5).shape == (3, 4, 3) and f.velocities([0.0, 1.0]).shape == (2, 3, 4, 3)
    np.testing.assert_array_equal(f.velocities(0.7), p1 - p0)
    g = RotationalFlow(p0, np.eye(3), p1, np.eye(3))
    assert g.velocities([0.1, 0.2, 0.3]).shape == (3, 3, 4, 3)


@pytest.mark.parametrize("align", ["none", "translate", "rigid", "similarity"])
@pytest.mark.parametrize("d", [2, 3])
def test_aligned_flow_velocity(align, d):
    rng = np.random.default_rng(1)
    p0 = rng.normal(size=(20, d))
    p1 = 1.7 * p0 @ (so2.matrix_from_angle(2.0) if d == 2 else Rotation.from_rotvec([0.3, -1.1, 0.4]).as_matrix()).T + 3.0
    p1 += 0.1 * rng.normal(size=p1.shape)
    e1 = so2.matrix_from_angle(rng.uniform(-3, 3, 20)) if d == 2 else Rotation.random(20, rng=rng).as_matrix()
    for cls in (RotationalFlow, StraightFlow):
        f = AlignedFlow(p0, np.eye(d), p1, e1, align=align, flow=cls)
        for t in (0.0, 0.4, 1.0):
            np.testing.assert_allclose(f.velocities(t), richardson(f, t), atol=1e-7 * np.abs(p1).max())


def test_keyframe_velocity_is_the_pieces_scaled_to_their_spans():
    a = np.array([[1.0, 0.0], [0.0, 2.0]])
    keys = [a, so2.rotate(1.0, a) + 1.0, so2.rotate(2.5, a) - 2.0]
    frames = [np.eye(2), so2.matrix_from_angle(1.0), so2.matrix_from_angle(2.5)]
    f = KeyframeFlow(keys, frames, [0.0, 0.2, 1.0])
    for t in (0.1, 0.5, 0.9):
        np.testing.assert_allclose(f.velocities(t), richardson(f, t, h=1e-4), atol=1e-7)
    # at a key the following piece's velocity (the path has a corner there)
    np.testing.assert_allclose(f.velocities(0.2), f.pieces[1].velocities(0.0) / 0.8, rtol=1e-13)


def test_series_velocity_uses_the_closed_form_and_falls_back_for_the_medial_boundary():
    a, b = read_shape(DATA / "bent" / "g01_bent00.vtk"), read_shape(DATA / "bent" / "g01_bent05.vtk")
    flow = flow_between(a.points, b.points, faces=a.faces)
    for t in (0.0, 0.3, 1.0):
        np.testing.assert_array_equal(velocity(flow, t), flow.velocities(t))
        np.testing.assert_allclose(velocity(flow, t), richardson(flow, t), atol=1e-8 * np.abs(a.points).max())
    from rotflow.medial import bend_model, ellipsoid_model
    from rotflow.medial.flow import BoundaryFlow, MedialFlow

    m = ellipsoid_model(3, 5)
    boundary = BoundaryFlow(MedialFlow(m, bend_model(m, 0.3)))
    assert not hasattr(boundary, "velocities")
    np.testing.assert_allclose(velocity(boundary, 0.5), richardson(boundary, 0.5), atol=1e-7)


class _Quadratic:
    """A path ``x(t) = (t + t^2) (1, 2, 3)`` defined on [0, 1] only, without a closed-form velocity."""

    def positions(self, t):
        if not 0.0 <= t <= 1.0:
            raise ValueError(f"t = {t} outside [0, 1]")
        return (t + t * t) * np.array([[1.0, 2.0, 3.0]])


@pytest.mark.parametrize("t", [0.0, 1e-7, 0.5, 1.0 - 1e-7, 1.0])
def test_the_finite_difference_velocity_stays_inside_the_path_and_is_exact_for_a_quadratic(t):
    """At the ends the one-sided second-order differences (never a time outside [0, 1]); inside, the central one."""
    np.testing.assert_allclose(velocity(_Quadratic(), t), (1 + 2 * t) * np.array([[1.0, 2.0, 3.0]]), rtol=1e-6)
