"""Frames from data: curves, meshes, neighbourhood rotations, validation."""

import numpy as np
import pytest
from hypothesis import given, strategies as st
from scipy.spatial.transform import Rotation

from rotflow import curve_frames, mesh_frames, neighbourhood_rotations, shapes, so2, so3, validate_frames
from rotflow.frames import mesh_normals
from rotflow.neighbours import knn_edges, mesh_edges, polyline_edges
from conftest import rotations3


def test_curve_frames_on_circle_are_exact_even_unevenly_sampled():
    s = np.sort(np.random.default_rng(0).uniform(0, 2 * np.pi, 30))
    p = np.c_[np.cos(s), np.sin(s)]
    f = curve_frames(p, closed=True)
    np.testing.assert_allclose(f[:, :, 0], np.c_[-np.sin(s), np.cos(s)], atol=1e-12)  # tangent
    np.testing.assert_allclose(f[:, :, 1], -p, atol=1e-12)  # normal, inward for a ccw curve
    np.testing.assert_allclose(np.linalg.det(f), 1.0)


def test_open_curve_frames_one_sided_at_ends():
    p = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]])
    f = curve_frames(p)
    np.testing.assert_allclose(f[0, :, 0], [1, 0])
    np.testing.assert_allclose(f[-1, :, 0], [0, 1])
    np.testing.assert_allclose(f[1, :, 0], [np.sqrt(0.5), np.sqrt(0.5)])


def test_curve_frames_rotate_with_the_curve():
    p = shapes.bladder(40)
    r = so2.matrix_from_angle(2.2)
    np.testing.assert_allclose(curve_frames(p @ r.T + 3, closed=True), r @ curve_frames(p, closed=True), atol=1e-12)


def test_curve_frames_refuse_repeated_points_and_cusps():
    with pytest.raises(ValueError, match="vertices 1 and 2 coincide"):
        curve_frames([[0, 0], [1, 0], [1, 0], [2, 1]])
    with pytest.raises(ValueError, match="doubles back"):
        curve_frames([[0, 0], [1, 0], [0, 0.0]])


def test_mesh_frames_hand_value_and_orientation():
    p, f = shapes.icosphere(3)
    fr = mesh_frames(p, f)
    # area-weighted normals of a fine sphere point outward, within a degree of the radius
    assert np.arccos(np.clip(np.sum(fr[:, :, 2] * p, axis=1), -1, 1)).max() < np.radians(1.0)
    np.testing.assert_allclose(np.linalg.det(fr), 1.0, atol=1e-12)
    np.testing.assert_allclose(np.swapaxes(fr, 1, 2) @ fr, np.broadcast_to(np.eye(3), fr.shape), atol=1e-12)


@given(rotations3(), st.tuples(*[st.floats(-50, 50)] * 3))
def test_mesh_frames_equivariant_under_rigid_motion(r, tau):
    p, f = shapes.ellipsoid((2, 1, 0.5), 2)
    moved = mesh_frames(p @ r.T + np.asarray(tau), f)
    np.testing.assert_allclose(moved, r @ mesh_frames(p, f), atol=1e-10)


def test_mesh_frames_equivariant_on_real_bent_mesh(bent_meshes):
    pts, faces = bent_meshes
    r = so3.matrix_from_axis_angle(np.array([1.0, -2.0, 0.5]) / np.sqrt(5.25), 2.0)
    np.testing.assert_allclose(mesh_frames(pts[4] @ r.T + 7.0, faces), r @ mesh_frames(pts[4], faces), atol=1e-9)


def test_mesh_frames_refuse_unreferenced_vertex():
    p, f = shapes.icosphere(1)
    p = np.vstack([p, [[5.0, 5.0, 5.0]]])
    with pytest.raises(ValueError, match="vertex 42 is in no face"):
        mesh_frames(p, f)
    with pytest.raises(ValueError, match="vertex 42"):
        mesh_normals(p, f)


@given(rotations3())
def test_neighbourhood_rotations_recover_a_rigid_motion(r):
    p, f = shapes.ellipsoid((2, 1, 0.5), 1)
    rot = neighbourhood_rotations(p, p @ r.T + 3.0, mesh_edges(f, len(p)))
    np.testing.assert_allclose(rot, np.broadcast_to(r, rot.shape), atol=1e-10)


def test_neighbourhood_rotations_2d_polyline_and_knn():
    p = shapes.bladder(30)
    r = so2.matrix_from_angle(-2.5)
    rot = neighbourhood_rotations(p, p @ r.T, polyline_edges(30, closed=True))
    np.testing.assert_allclose(rot, np.broadcast_to(r, rot.shape), atol=1e-12)
    cloud = np.random.default_rng(2).normal(size=(60, 3))
    r3 = so3.matrix_from_axis_angle([0, 1, 0], 1.0)
    rot3 = neighbourhood_rotations(cloud, cloud @ r3.T, knn_edges(cloud, 6))
    np.testing.assert_allclose(rot3, np.broadcast_to(r3, rot3.shape), atol=1e-10)


def test_neighbourhood_rotation_hand_value_one_ring():
    # A square's centre vertex with its 4 neighbours, the target turned by 90 degrees about z
    # and squashed along x: Kabsch of that neighbourhood is the 90 degree turn.
    p = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [-1, 0, 0], [0, -1, 0]], float)
    q = p @ so3.matrix_from_axis_angle([0, 0, 1], np.pi / 2).T * [1.0, 0.5, 1.0]
    edges = np.array([[0, 1], [0, 2], [0, 3], [0, 4], [1, 2], [2, 3], [3, 4], [1, 4]])
    rot = neighbourhood_rotations(p, q, edges)
    np.testing.assert_allclose(rot[0], so3.matrix_from_axis_angle([0, 0, 1], np.pi / 2), atol=1e-12)


def test_neighbourhood_rotations_refuse_collinear_3d():
    p = np.array([[0, 0, 0], [1, 0, 0], [2, 0, 0.0]])
    with pytest.raises(ValueError, match="index 0 is degenerate"):
        neighbourhood_rotations(p, p, polyline_edges(3))


def test_validate_frames():
    good = Rotation.random(4, rng=np.random.default_rng(0)).as_matrix()
    np.testing.assert_array_equal(validate_frames(good), good)
    bad = good.copy()
    bad[2] *= 1.01
    with pytest.raises(ValueError, match="frame at index 2 is not orthonormal"):
        validate_frames(bad)
    proj = validate_frames(bad, project=True)
    np.testing.assert_allclose(proj, good, atol=1e-12)
    refl = good.copy()
    refl[3, :, 0] *= -1
    with pytest.raises(ValueError, match="index 3 has determinant"):
        validate_frames(refl, project=True)
    # float32-rounded frames pass the stated tolerance
    validate_frames(good.astype(np.float32))
