"""Smoothing of rotation fields: sign-aligned quaternion averaging over neighbours (frames.smooth_rotations)."""

import numpy as np
import pytest
from hypothesis import assume, given, settings, strategies as st
from scipy.spatial.transform import Rotation

from rotflow import flow_between, neighbourhood_rotations, shapes, so2, so3
from rotflow.frames import _smooth_quaternions, smooth_rotations
from rotflow.neighbours import adjacency, mesh_edges, polyline_edges
from conftest import rotations3

P, F = shapes.ellipsoid((2.0, 1.0, 0.6), 1)  # 42 vertices
E = mesh_edges(F, len(P))
seeds = st.integers(0, 2**32 - 1)
iters = st.integers(0, 4)


def is_rotation(r, atol=1e-12):
    d = r.shape[-1]
    return np.allclose(np.swapaxes(r, -1, -2) @ r, np.eye(d), atol=atol) and np.allclose(np.linalg.det(r), 1.0, atol=atol)


def no_ties(r, edges=E):
    """No two neighbours exactly a half turn apart (quaternion dot 0: a tie, taken with its sign as given)."""
    q = Rotation.from_matrix(r).as_quat()
    return np.abs(np.einsum("ij,ij->i", q[edges[:, 0]], q[edges[:, 1]])).min() > 1e-6


def mean_neighbour_angle(r, edges):
    return float(so3.geodesic_angle(r[edges[:, 0]], r[edges[:, 1]]).mean())


def noisy_field(seed, noise):
    """A rotation varying smoothly over the ellipsoid (about a fixed axis, by the x coordinate) plus noise."""
    rng = np.random.default_rng(seed)
    axis = rng.normal(size=3)
    axis /= np.linalg.norm(axis)
    smooth = Rotation.from_rotvec(0.4 * P[:, :1] * axis)
    kick = Rotation.from_rotvec(rng.normal(size=(len(P), 3)) * noise)
    return (kick * smooth).as_matrix()


def reference(r, edges, iterations):
    """The definition, vertex by vertex (a Python loop, for comparison only)."""
    q = Rotation.from_matrix(r).as_quat()
    nbrs = [{i} for i in range(len(r))]
    for a, b in edges:
        nbrs[a].add(b)
        nbrs[b].add(a)
    for _ in range(iterations):
        new = np.empty_like(q)
        for i, ns in enumerate(nbrs):
            acc = np.zeros(4)
            for j in ns:
                acc += q[j] if q[j] @ q[i] >= 0 else -q[j]
            new[i] = acc / np.linalg.norm(acc)
        q = new
    return Rotation.from_quat(q).as_matrix()


@given(rotations3(), iters)
def test_one_global_rotation_is_unchanged(r, k):
    field = np.broadcast_to(r, (len(P), 3, 3))
    np.testing.assert_allclose(smooth_rotations(field, E, k), field, atol=1e-12)


@given(rotations3(n=len(P)), iters)
def test_results_are_rotations(r, k):
    assert is_rotation(smooth_rotations(r, E, k))


@given(rotations3(n=len(P)))
def test_zero_iterations_is_the_identity(r):
    r = Rotation.from_matrix(r).as_matrix()  # exactly representable rotations
    np.testing.assert_array_equal(smooth_rotations(r, E, 0), r)


@given(seeds)
def test_smooth_zero_keeps_the_best_fit_rotations(seed):
    rng = np.random.default_rng(seed)
    p1 = shapes.bend(P, 1.0) if hasattr(shapes, "bend") else P
    p1 = p1 + 0.05 * rng.normal(size=P.shape)
    np.testing.assert_array_equal(neighbourhood_rotations(P, p1, E, smooth=0), neighbourhood_rotations(P, p1, E))


@given(seeds, st.floats(0.05, 0.8), st.integers(1, 3))
def test_smoothing_reduces_the_mean_neighbour_angle_on_a_noisy_field(seed, noise, k):
    r = noisy_field(seed, noise)
    before = mean_neighbour_angle(r, E)
    after = mean_neighbour_angle(smooth_rotations(r, E, k), E)
    assert after < before


def test_more_iterations_smooth_more():
    r = noisy_field(1, 0.5)
    angles = [mean_neighbour_angle(smooth_rotations(r, E, k), E) for k in (0, 1, 2, 5, 10)]
    assert all(b < a for a, b in zip(angles, angles[1:])), angles


@given(rotations3(n=len(P)), seeds, st.integers(1, 3))
def test_sign_flipped_quaternions_give_the_same_rotations(r, seed, k):
    assume(no_ties(r))
    q = Rotation.from_matrix(r).as_quat()
    flip = np.where(np.random.default_rng(seed).random(len(q)) < 0.5, -1.0, 1.0)
    adj = adjacency(E, len(q), self_loops=True)
    a = Rotation.from_quat(_smooth_quaternions(q, adj, k)).as_matrix()
    b = Rotation.from_quat(_smooth_quaternions(q * flip[:, None], adj, k)).as_matrix()
    np.testing.assert_allclose(a, b, atol=1e-12)


@given(rotations3(n=len(P)), st.integers(1, 3))
@settings(max_examples=15)
def test_matches_the_vertex_by_vertex_definition(r, k):
    assume(no_ties(r))
    np.testing.assert_allclose(smooth_rotations(r, E, k), reference(r, E, k), atol=1e-10)


@given(rotations3(n=len(P)), rotations3(), rotations3(), st.integers(1, 3))
def test_turning_every_rotation_on_either_side_commutes_with_smoothing(r, g, h, k):
    # quaternion products on either side preserve the dot products the averaging uses
    assume(no_ties(r))
    np.testing.assert_allclose(smooth_rotations(g @ r @ h, E, k), g @ smooth_rotations(r, E, k) @ h, atol=1e-10)


@given(st.lists(st.floats(-3.0, 3.0), min_size=3, max_size=20), st.integers(0, 4))
def test_2d_smooths_like_its_embedding_in_3d(angles, k):
    a = np.asarray(angles)
    e = polyline_edges(len(a), closed=True)
    r2 = smooth_rotations(so2.matrix_from_angle(a), e, k)
    r3 = smooth_rotations(Rotation.from_rotvec(np.c_[0 * a, 0 * a, a]).as_matrix(), e, k)
    assert is_rotation(r2)
    np.testing.assert_allclose(r2, r3[:, :2, :2], atol=1e-10)


def test_a_vertex_without_neighbours_keeps_its_rotation():
    r = Rotation.from_rotvec([[0, 0, 0.1], [0, 0, 0.5], [0.3, 0, 0]]).as_matrix()
    out = smooth_rotations(r, [[0, 1]], 3)
    np.testing.assert_allclose(out[2], r[2], atol=1e-12)
    np.testing.assert_allclose(out[0], out[1], atol=1e-12)  # two vertices meet at their mean
    np.testing.assert_allclose(so3.geodesic_angle(out[0], Rotation.from_rotvec([0, 0, 0.3]).as_matrix()), 0.0, atol=1e-12)


@pytest.mark.parametrize("bad", [-1, 1.5, True, "2", None])
def test_bad_iteration_counts_are_refused(bad):
    r = np.broadcast_to(np.eye(3), (len(P), 3, 3))
    with pytest.raises(ValueError, match="non-negative integer"):
        smooth_rotations(r, E, bad)
    with pytest.raises(ValueError, match="smooth: expected a non-negative integer"):
        neighbourhood_rotations(P, P, E, smooth=bad)


def test_non_rotations_are_refused():
    with pytest.raises(ValueError, match="rotations"):
        smooth_rotations(np.broadcast_to(np.diag([1.0, 1.0, -1.0]), (len(P), 3, 3)), E, 1)
    with pytest.raises(ValueError, match="rotations: expected shape"):
        smooth_rotations(np.eye(3), E, 1)


def test_flow_between_threads_smooth_into_the_frames():
    rng = np.random.default_rng(3)
    p1 = P @ Rotation.from_rotvec([0.2, 0.9, -0.4]).as_matrix().T + 0.08 * rng.normal(size=P.shape)
    want = smooth_rotations(neighbourhood_rotations(P, p1, E), E, 2)
    for align in ("none", "rigid"):
        flow = flow_between(P, p1, faces=F, smooth=2, align=align)
        np.testing.assert_allclose(flow.frames(1.0), want, atol=1e-12)
        np.testing.assert_allclose(flow.positions(1.0), p1, atol=1e-12)
    plain = flow_between(P, p1, faces=F)
    np.testing.assert_allclose(plain.frames(1.0), neighbourhood_rotations(P, p1, E), atol=1e-12)
    # key shapes: each key's rotations (against S[0]) are smoothed the same way
    key = 0.5 * (P + p1)
    kf = flow_between(P, p1, faces=F, smooth=2, keys=[(key, 0.5)])
    np.testing.assert_allclose(kf.frames(0.5), smooth_rotations(neighbourhood_rotations(P, key, E), E, 2), atol=1e-9)


def test_smooth_is_refused_where_it_would_be_ignored():
    eye = np.broadcast_to(np.eye(3), (len(P), 3, 3))
    with pytest.raises(ValueError, match="smooth"):
        flow_between(P, P, faces=F, frames0=eye, frames1=eye, smooth=1)
    with pytest.raises(ValueError, match="smooth"):
        flow_between(P, P, faces=F, frame_method="normals", smooth=1)
