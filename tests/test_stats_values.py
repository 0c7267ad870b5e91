"""rotflow.stats's defaults and small results pinned to values computed by hand (fast: the first
selection of tools/mutation.py for stats/)."""

from __future__ import annotations

import numpy as np
import pytest

from rotflow import metrics, shapes, so2, so3
from rotflow.stats import flow_distance, mean_medial, mean_shape, path_lengths, principal_modes
from rotflow.stats.distance import distance_from_lengths, size
from rotflow.stats.medial import model_points
from rotflow.stats.procrustes import change_of, identity, procrustes
from rotflow.fit import Similarity
from rotflow.medial import bend_model, ellipsoid_model

CROSS = np.array([[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]])


def test_size_is_the_rms_distance_from_the_centroid():
    assert size([[1.0, 0.0], [-1.0, 0.0]]) == 1.0
    assert size(CROSS + 7.0) == 1.0
    assert size([[0.0, 0.0, 0.0], [3.0, 0.0, 0.0]]) == 1.5
    # a stack: the root mean square over all its shapes
    assert np.isclose(size(np.stack([CROSS, 3 * CROSS])), np.sqrt(5.0), rtol=1e-15)


def test_flow_distance_default_rho_is_the_rms_of_both_sizes():
    """a = (+-1, 0), b = a turned a quarter and doubled: each point's arc has chord sqrt(5) over a quarter
    turn, radius sqrt(5) / (2 sin(pi/4)) = sqrt(2.5), length sqrt(2.5) pi/2; the default rho is
    sqrt((1 + 4) / 2) = sqrt(2.5), so d^2 = 2.5 (pi/2)^2 + 2.5 (pi/2)^2 and d = sqrt(5) pi / 2."""
    a = np.array([[1.0, 0.0], [-1.0, 0.0]])
    q = so2.matrix_from_angle(np.pi / 2)
    b = 2.0 * a @ q.T
    lengths, angles = path_lengths(a, np.eye(2), b, q)
    np.testing.assert_allclose(lengths, np.sqrt(2.5) * np.pi / 2, rtol=1e-12)
    np.testing.assert_allclose(angles, np.pi / 2, rtol=1e-12)
    assert np.isclose(flow_distance(a, np.eye(2), b, q), np.sqrt(5.0) * np.pi / 2, rtol=1e-12)
    assert np.isclose(flow_distance(b, q, a, np.eye(2)), np.sqrt(5.0) * np.pi / 2, rtol=1e-12)
    # an explicit rho replaces it: rho = 0 leaves the lengths alone, rho = 1 adds (pi/2)^2
    assert np.isclose(flow_distance(a, np.eye(2), b, q, rho=0.0), np.sqrt(2.5) * np.pi / 2, rtol=1e-12)
    assert np.isclose(flow_distance(a, np.eye(2), b, q, rho=1.0), np.sqrt(3.5) * np.pi / 2, rtol=1e-12)


def test_path_lengths_in_3d_are_the_helix_lengths():
    """A screw of a half turn about the z axis with a rise of 2: a point at radius 1 travels
    sqrt(pi^2 + 4), the axis' point travels 2."""
    r = so3.matrix_from_axis_angle(np.array([0.0, 0.0, 1.0]), np.pi / 2)
    x0 = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 0.0]])
    x1 = x0 @ r.T + [0.0, 0.0, 1.0]
    lengths, angles = path_lengths(x0, np.eye(3), x1, r)
    np.testing.assert_allclose(lengths, [np.hypot(np.pi / 2, 1.0), 1.0], rtol=1e-12)
    np.testing.assert_allclose(angles, np.pi / 2, rtol=1e-12)


def test_distance_from_lengths_weights_and_rho():
    assert distance_from_lengths([3.0, 4.0], [0.0, 0.0], rho=1.0) == pytest.approx(np.sqrt(12.5), rel=1e-15)
    assert distance_from_lengths([3.0, 4.0], [0.0, 0.0], rho=1.0, weights=[1.0, 0.0]) == pytest.approx(3.0, rel=1e-15)
    assert distance_from_lengths([0.0, 0.0], [1.0, 2.0], rho=2.0, weights=[3.0, 1.0]) == pytest.approx(np.sqrt((3 * 4 + 16) / 4), rel=1e-15)
    assert distance_from_lengths([0.0], [1.0], rho=0.0) == 0.0
    for bad in (-1.0, np.inf, np.nan):
        with pytest.raises(ValueError, match="rho: expected a non-negative length"):
            distance_from_lengths([1.0], [1.0], rho=bad)


def test_procrustes_residual_of_a_stretched_cross():
    """Source the cross (+-1, 0), (0, +-1), target the cross stretched to (+-2, 0): the best rotation
    is the identity, the best scale (2 + 2 + 1 + 1) / 4 = 1.5, residual sum 4 * 0.25 = 1 over the
    target's spread 10: sqrt(0.1), the same for any similar copy of the source."""
    target = CROSS * [2.0, 1.0]
    assert np.isclose(metrics.procrustes_residual(CROSS, target), np.sqrt(0.1), rtol=1e-12)
    moved = 3.0 * CROSS @ so2.matrix_from_angle(0.4).T + [5.0, -2.0]
    assert np.isclose(metrics.procrustes_residual(moved, target), np.sqrt(0.1), rtol=1e-12)
    assert metrics.procrustes_residual(moved, CROSS) < 1e-12
    np.testing.assert_allclose(metrics.procrustes_residual(np.stack([CROSS, moved]), np.stack([target, CROSS])), [np.sqrt(0.1), 0.0], atol=1e-12)


def test_similarity_procrustes_holds_the_geometric_mean_size():
    a = shapes.ellipse(32)
    turns = (-0.3, 0.1, 0.5)
    scales = (1.0, 2.0, 4.0)
    cohort = np.stack([s * so2.rotate(t, a) + [3.0 * s, -s] for s, t in zip(scales, turns)])
    mean = mean_shape(cohort, align="similarity")
    assert np.isclose(size(mean.points), 2.0 * size(a), rtol=1e-8)  # (1 * 2 * 4)^(1/3) = 2
    weighted = mean_shape(cohort, align="similarity", weights=[1.0, 1.0, 2.0])
    assert np.isclose(size(weighted.points), 2.0 ** 1.25 * size(a), rtol=1e-8)  # exp((0 + ln 2 + 2 ln 4) / 4)
    # the aligned members are the same shape at that size
    for m in mean.members:
        assert metrics.procrustes_residual(a, m) < 1e-8
        assert np.isclose(size(m), 2.0 * size(a), rtol=1e-8)
    rigid = mean_shape(cohort, align="rigid")  # each member keeps its size
    for m, s in zip(rigid.members, scales):
        assert np.isclose(size(m), s * size(a), rtol=1e-12)


def test_procrustes_translate_moves_the_members_onto_the_first():
    x = np.stack([CROSS, CROSS + [5.0, 5.0], CROSS - [1.0, 2.0]])
    sims, iterations = procrustes(x, lambda s, acc: s.apply(x).mean(axis=0), "translate", np.full(3, 1 / 3), tol=1e-12, max_iter=10)
    np.testing.assert_allclose(sims.apply(x), np.stack([CROSS] * 3), atol=1e-12)
    np.testing.assert_allclose(sims.scale, 1.0)
    np.testing.assert_allclose(sims.rotation, np.broadcast_to(np.eye(2), (3, 2, 2)))
    assert iterations == 2
    none, n = procrustes(x, None, "none", np.full(3, 1 / 3), tol=1e-12, max_iter=10)
    assert n == 1 and np.array_equal(none.apply(x), x)
    with pytest.raises(ValueError, match="align: expected one of"):
        procrustes(x, None, "affine", np.full(3, 1 / 3), tol=1e-12, max_iter=10)
    with pytest.raises(ValueError, match="member 1 has all its points at one place"):
        procrustes(np.stack([CROSS, np.zeros((4, 2))]), None, "rigid", np.full(2, 0.5), tol=1e-12, max_iter=10)


def test_procrustes_that_does_not_converge_says_so():
    x = np.stack([CROSS, 2.0 * CROSS @ so2.matrix_from_angle(1.0).T])

    def drifting(s, acc):  # a mean that never settles
        drifting.k += 1
        return s.apply(x).mean(axis=0) * (1.0 + 0.1 * (-1) ** drifting.k)

    drifting.k = 0
    with pytest.raises(ValueError, match="did not converge in 3 iterations"):
        procrustes(x, drifting, "rigid", np.full(2, 0.5), tol=1e-12, max_iter=3)


def test_identity_and_change_of():
    ident = identity(2, 3)
    assert ident.scale.tolist() == [1.0, 1.0]
    assert np.array_equal(ident.rotation, np.broadcast_to(np.eye(3), (2, 3, 3)))
    assert np.array_equal(ident.translation, np.zeros((2, 3)))
    r = so2.matrix_from_angle(0.7)
    old = Similarity(np.array([2.0, 1.0]), np.stack([r, np.eye(2)]), np.array([[1.0, -1.0], [0.0, 0.0]]))
    step = Similarity(np.float64(3.0), so2.matrix_from_angle(-0.2), np.array([0.5, 2.0]))
    new = Similarity(old.scale * 3.0, np.einsum("ij,kjl->kil", step.rotation, old.rotation),
                     3.0 * old.translation @ step.rotation.T + step.translation)
    c = change_of(new, old)
    assert np.isclose(float(c.scale), 3.0, rtol=1e-14)
    np.testing.assert_allclose(c.rotation, step.rotation, atol=1e-14)
    np.testing.assert_allclose(c.translation, step.translation, atol=1e-13)


def test_principal_modes_default_rho_is_the_mean_size():
    a = shapes.ellipse(24)
    mean = mean_shape(np.stack([so2.rotate(t, 2.5 * a) for t in (-0.2, 0.0, 0.3)]))
    modes = principal_modes(mean)
    assert np.isclose(modes.rho, size(mean.points), rtol=1e-15)
    assert np.isclose(modes.rho, 2.5 * size(a), rtol=1e-9)
    assert principal_modes(mean, rho=7.0).rho == 7.0
    for bad in (0.0, -1.0, np.inf):
        with pytest.raises(ValueError, match="rho: expected a positive length"):
            principal_modes(mean, rho=bad)


def test_medial_means_default_rho_is_the_size_of_hubs_and_spoke_ends():
    a = ellipsoid_model(3, 5)
    mean = mean_medial([a, bend_model(a, 0.2), bend_model(a, -0.1)])
    modes = principal_modes(mean)
    assert np.isclose(modes.rho, size(model_points(mean.model)), rtol=1e-15)
