"""The 3D rotational flow (paper section 2.2, eq. 10): helices, the screw-motion oracle, half turns."""

import numpy as np
import pytest
from hypothesis import given, strategies as st
from hypothesis.extra import numpy as hnp
from scipy.spatial.transform import RigidTransform, Rotation

from rotflow import RotationalFlow, StraightFlow, so3
from rotflow.metrics import procrustes_residual
from conftest import coord, points, rotations3

TIMES = np.linspace(0.0, 1.0, 11)


def screw_oracle(x0, e0, x1, e1, t):
    """scipy: the screw motion T_t = exp(t log(T1 T0^-1)) T0 of one pose, batched."""
    t0 = RigidTransform.from_components(x0, Rotation.from_matrix(e0))
    t1 = RigidTransform.from_components(x1, Rotation.from_matrix(e1))
    xi = (t1 * t0.inv()).as_exp_coords()
    tt = RigidTransform.from_exp_coords(t * xi) * t0
    return tt.translation, tt.rotation.as_matrix()


@given(points(1, 10, d=3), st.data(), st.floats(-0.5, 1.5))
def test_matches_scipy_screw_motion(p0, data, t):
    n = len(p0)
    p1 = data.draw(hnp.arrays(np.float64, (n, 3), elements=coord))
    e0 = data.draw(rotations3(n))
    e1 = data.draw(rotations3(n))
    f = RotationalFlow(p0, e0, p1, e1)
    keep = f.angles < np.pi - 1e-3  # away from pi, where the screw's direction is ambiguous
    x_ref, e_ref = screw_oracle(p0[keep], e0[keep], p1[keep], e1[keep], t)
    np.testing.assert_allclose(f.positions(t)[keep], x_ref, atol=1e-10 * (1 + np.abs(p0).max() + np.abs(p1).max()))
    np.testing.assert_allclose(f.frames(t)[keep], e_ref, atol=1e-10)


def test_hand_value_helix():
    # A quarter turn about z with a rise of 4: x0 = (1, 0, 0) -> x1 = (0, 1, 4).
    r = so3.matrix_from_axis_angle([0, 0, 1], np.pi / 2)
    f = RotationalFlow([[1.0, 0.0, 0.0]], np.eye(3), [[0.0, 1.0, 4.0]], r)
    np.testing.assert_allclose(f.axes, [[0, 0, 1]], atol=1e-15)
    np.testing.assert_allclose(f.centers, [[0.0, 0.0, 0.0]], atol=1e-15)
    c, s = np.cos(np.pi / 8), np.sin(np.pi / 8)
    np.testing.assert_allclose(f.positions(0.25), [[c, s, 1.0]], atol=1e-15)


def test_paper_eq10_projection_form():
    # eq. (10) written out: 2D flow of the projections plus linear travel along z.
    rng = np.random.default_rng(3)
    p0, p1 = rng.normal(size=(20, 3)), rng.normal(size=(20, 3))
    e0, e1 = Rotation.random(20, rng=rng).as_matrix(), Rotation.random(20, rng=rng).as_matrix()
    f = RotationalFlow(p0, e0, p1, e1)
    z, phi = f.axes, f.angles
    for t in (0.2, 0.7):
        z0, z1 = np.sum(p0 * z, 1), np.sum(p1 * z, 1)
        q0, q1 = p0 - z0[:, None] * z, p1 - z1[:, None] * z
        # 2D flow in the plane: rotate q0 about the in-plane centre c by t phi
        dq = q1 - q0
        c = 0.5 * (q0 + q1) + (0.5 / np.tan(phi / 2))[:, None] * np.cross(z, dq)
        qt = c + so3.rotate_about_axis(z, t * phi, q0 - c)
        expected = qt + (z0 + t * (z1 - z0))[:, None] * z
        np.testing.assert_allclose(f.positions(t), expected, atol=1e-12)


@given(points(3, 12, d=3), rotations3(), st.tuples(coord, coord, coord))
def test_rigid_motion_reproduced_rigidly(p0, r, tau):
    e0 = Rotation.random(len(p0), rng=np.random.default_rng(0)).as_matrix()
    p1 = p0 @ r.T + np.asarray(tau)
    f = RotationalFlow(p0, e0, p1, r @ e0)
    x = f.positions(TIMES)
    i, j = np.triu_indices(len(p0), 1)
    d0 = np.linalg.norm(p0[i] - p0[j], axis=1)
    dt = np.linalg.norm(x[:, i] - x[:, j], axis=-1)
    np.testing.assert_allclose(dt, np.broadcast_to(d0, dt.shape), atol=1e-9 * (1 + np.abs(p0).max() + np.abs(tau).max()))


@given(points(1, 12, d=3), st.tuples(coord, coord, coord), rotations3())
def test_pure_translation_moves_straight(p0, tau, e):
    p1 = p0 + np.asarray(tau)
    f = RotationalFlow(p0, e, p1, e)
    np.testing.assert_array_equal(f.angles, 0.0)
    np.testing.assert_allclose(f.positions(TIMES), StraightFlow(p0, e, p1, e).positions(TIMES), atol=1e-12)


@given(points(1, 8, d=3), st.data(), st.floats(0.05, 0.95), st.floats(0, 1))
def test_resumption_3d(p0, data, t, s):
    n = len(p0)
    p1 = p0 + data.draw(hnp.arrays(np.float64, (n, 3), elements=st.floats(-5, 5)))
    e1 = data.draw(rotations3(n))
    f = RotationalFlow(p0, np.eye(3), p1, e1)
    keep = f.angles < np.pi - 1e-3
    g = RotationalFlow(f.positions(t), f.frames(t), p1, e1)
    np.testing.assert_allclose(g.positions(s)[keep], f.positions(t + s * (1 - t))[keep], atol=1e-9)


@given(points(2, 8, d=3), rotations3(), st.floats(0.3, 3.0), st.tuples(coord, coord, coord), st.data())
def test_similarity_invariance_3d(p0, r, sigma, tau, data):
    n = len(p0)
    p1 = p0 + data.draw(hnp.arrays(np.float64, (n, 3), elements=st.floats(-3, 3)))
    e0, e1 = data.draw(rotations3(n)), data.draw(rotations3(n))
    f = RotationalFlow(p0, e0, p1, e1)
    keep = f.angles < np.pi - 1e-3
    g = RotationalFlow(sigma * p0 @ r.T + tau, r @ e0, sigma * p1 @ r.T + tau, r @ e1)
    np.testing.assert_allclose(g.positions(TIMES)[:, keep], (sigma * f.positions(TIMES) @ r.T + tau)[:, keep], atol=1e-9 * (1 + sigma) * 20)


@pytest.mark.parametrize("phi", [0.0, 1e-8])
def test_angle_zero_3d(phi):
    p0, p1 = np.array([[1.0, 2.0, 3.0]]), np.array([[-2.0, 0.5, 7.0]])
    f = RotationalFlow(p0, np.eye(3), p1, so3.matrix_from_axis_angle([0.0, 1.0, 0.0], phi))
    straight = p0 + TIMES[:, None, None] * (p1 - p0)
    np.testing.assert_allclose(f.positions(TIMES), straight, rtol=0, atol=2 * phi * 10 + 1e-14)
    if phi == 0:
        assert np.isnan(f.centers).all()


@pytest.mark.parametrize("delta", [0.0, 1e-8])
def test_half_turn_3d(delta):
    # a half turn about z (exactly, and 1e-8 below): helix about the axis through the midpoint's projection
    r = so3.matrix_from_axis_angle([0, 0, 1], np.pi - delta)
    if delta == 0.0:
        r = np.diag([-1.0, -1.0, 1.0])  # exactly symmetric
    p0, p1 = np.array([[0.0, 0.0, 0.0]]), np.array([[2.0, 0.0, 2.0]])
    f = RotationalFlow(p0, np.eye(3), p1, r)
    np.testing.assert_allclose(f.axes, [[0, 0, 1]], atol=1e-7)
    x = f.positions(TIMES)
    c = f.centers[0]
    np.testing.assert_allclose(c, [1.0, delta / 2, 0.0], atol=1e-7)
    radial = x[:, 0, :2] - c[:2]
    np.testing.assert_allclose(np.linalg.norm(radial, axis=1), np.linalg.norm(radial[0]), atol=1e-12)
    np.testing.assert_allclose(x[:, 0, 2], 2 * TIMES, atol=1e-12)
    np.testing.assert_array_equal(x[-1], p1)


@pytest.mark.parametrize("gap", [0.0, 1e-8])
def test_coincident_points_3d(gap):
    p0 = np.array([[1.0, -1.0, 0.5]])
    f = RotationalFlow(p0, np.eye(3), p0 + gap, so3.matrix_from_axis_angle([1, 0, 0], 2.5))
    assert np.abs(f.positions(TIMES) - p0).max() <= 2 * gap + 1e-15
    np.testing.assert_allclose(f.frames(0.5)[0], so3.matrix_from_axis_angle([1, 0, 0], 1.25), atol=1e-15)


@given(points(1, 6, d=3), st.data())
def test_batch_equals_loop_3d(p0, data):
    n = len(p0)
    p1 = data.draw(hnp.arrays(np.float64, (n, 3), elements=coord))
    e0, e1 = data.draw(rotations3(n)), data.draw(rotations3(n))
    f = RotationalFlow(p0, e0, p1, e1)
    xs = f.positions(TIMES)
    for i in range(n):
        single = RotationalFlow(p0[i], e0[i], p1[i], e1[i])
        np.testing.assert_allclose(single.positions(TIMES), xs[:, i], rtol=0, atol=1e-12)
        np.testing.assert_allclose(single.frames(TIMES), f.frames(TIMES)[:, i], rtol=0, atol=1e-12)


def test_consistent_axis_sign_keeps_a_half_turned_shape_together():
    # An ellipsoid turned by ~180 degrees about z, each vertex's frame perturbed by a small random
    # rotation: about half the vertices land past pi and the canonical log turns them the other way.
    from rotflow import shapes
    from rotflow.neighbours import mesh_edges

    p, faces = shapes.ellipsoid((2.0, 1.0, 0.7), 2)
    rng = np.random.default_rng(7)
    noise = Rotation.from_rotvec(rng.normal(scale=0.02, size=(len(p), 3))).as_matrix()
    r = so3.matrix_from_axis_angle([0, 0, 1], np.pi)
    e1 = noise @ r
    p1 = p @ r.T + [5.0, 0.0, 0.0]
    canonical = RotationalFlow(p, np.eye(3), p1, e1)
    consistent = RotationalFlow(p, np.eye(3), p1, e1, axis_sign="consistent", edges=mesh_edges(faces, len(p)))
    # canonical: some vertices turn about +z and others about -z
    assert (canonical.axes[:, 2] > 0).any() and (canonical.axes[:, 2] < 0).any()
    # consistent: all turn the same way, describing the same end rotations
    assert (consistent.axes[:, 2] > 0).all() or (consistent.axes[:, 2] < 0).all()
    np.testing.assert_allclose(
        so3.matrix_from_axis_angle(consistent.axes, consistent.angles), canonical.relative_rotations, atol=1e-12
    )
    np.testing.assert_array_equal(consistent.positions(1.0), p1)
    half_c = procrustes_residual(p, consistent.positions(0.5))
    half_t = procrustes_residual(p, canonical.positions(0.5))
    assert half_c < 0.1 * half_t
