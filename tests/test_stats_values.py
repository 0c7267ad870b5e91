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
from rotflow.medial import bend_model, ellipsoid_model, medial_frames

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
    # the converging round may be the last one allowed
    assert procrustes(x, lambda s, acc: s.apply(x).mean(axis=0), "translate", np.full(3, 1 / 3), tol=1e-12, max_iter=2)[1] == 2
    # a mean that stops moving is final at once, even to a tolerance of zero
    assert procrustes(x, lambda s, acc: s.apply(x).mean(axis=0), "translate", np.full(3, 1 / 3), tol=0.0, max_iter=10)[1] == 2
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


@pytest.mark.parametrize("c, tol", [(0.25, 3e-6), (0.4, 1e-5), (0.25, 1e-9)])
def test_procrustes_stops_once_the_linear_bound_is_within_tol(c, tol):
    """A mean converging linearly, m_j = (1 + c^j) CROSS at call j: the changes are c^(j-1) (1 - c), their
    ratio c, and c / (1 - c) times the last change is c^j, the mean's exact distance from its limit. The
    ratio is known from the third round, so the loop stops at the first j >= 3 with c^j <= tol size(m_j)
    = tol (1 + c^j); the means are asked loosely (1e-6) at first, never more loosely later, and the last
    one to the full tolerance."""
    x = np.stack([CROSS, CROSS + [1.0, 2.0]])
    asked = []

    def converging(s, accuracy):
        asked.append(accuracy)
        return CROSS * (1.0 + c ** len(asked))

    sims, iterations = procrustes(x, converging, "translate", np.full(2, 0.5), tol=tol, max_iter=50)
    assert iterations == len(asked) == next(j for j in range(3, 50) if c**j <= tol * (1.0 + c**j))
    np.testing.assert_allclose(sims.apply(x), np.stack([CROSS, CROSS]), atol=1e-15)
    # round r + 1 is asked to a hundredth of round r's change relative to the size, never more
    # loosely than before, and to tol once c^2 / (1 - c) times the change (its own bound) is within it
    want = [max(tol, 1e-6)] * 2
    for r in range(2, iterations):
        change, scale = c ** (r - 1) * (1.0 - c), 1.0 + c**r
        nxt = max(tol, min(want[-1], 1e-2 * change / scale))
        want.append(tol if r >= 3 and c ** (r + 1) <= tol * scale else nxt)
    np.testing.assert_allclose(asked, want, rtol=1e-12)
    assert asked[-1] == tol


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


# -- the examples of the private helpers, as tests ------------------------------------------------
def test_barycentre_of_two_translations_is_their_midpoint():
    from rotflow.stats.poses import barycentre

    x = np.array([[[0.0, 0.0]], [[2.0, 0.0]]])
    m, r = barycentre(x, np.broadcast_to(np.eye(2), (2, 1, 2, 2)), np.full((2, 1), 0.5), tol=1e-12, max_iter=100)
    assert m.tolist() == [[1.0, 0.0]]
    assert np.array_equal(r, np.eye(2)[None])
    # the means of shapes and medial models rely on its default radius: 90 degrees
    from rotflow.stats import UniquenessWarning

    e3 = np.stack([so2.matrix_from_angle(a) for a in (0.0, 1.2, -2.0)])[:, None]
    with pytest.warns(UniquenessWarning, match="member 2 is 99.3 degrees from the mean at point 0, beyond the 90 degrees"):
        barycentre(np.zeros((3, 1, 2)), e3, np.full((3, 1), 1 / 3), tol=1e-12, max_iter=100)


def test_the_barycentre_s_lengths_converge_relative_to_the_coordinates_or_the_spread(monkeypatch):
    """The length tolerance is tol times the larger of the largest coordinate and the cohort's largest
    deviation from its mean point: x = -1, 1, 1, 1 (mean 0.5) deviates by 1.5, more than its largest
    coordinate 1; x = -1, 0, 0, 0 (mean -0.25) deviates by at most 0.75, so its coordinate 1 sets it."""
    from rotflow.stats import frechet_mean, poses

    seen = []
    solve = poses.kernels.barycentre

    def spy(x, e, w, m, r, tol, length_tol, *rest):
        seen.append(length_tol / tol)
        return solve(x, e, w, m, r, tol, length_tol, *rest)

    monkeypatch.setattr(poses.kernels, "barycentre", spy)
    e = np.broadcast_to(np.eye(2), (4, 1, 2, 2))
    for xs, scale in (([-1.0, 1.0, 1.0, 1.0], 1.5), ([-1.0, 0.0, 0.0, 0.0], 1.0)):
        x = np.array([[[v, 0.0]] for v in xs])
        m, _ = frechet_mean(x, e, tol=1e-10)
        np.testing.assert_allclose(m, [[np.mean(xs), 0.0]], atol=1e-12)
        assert seen[-1] == pytest.approx(scale, rel=1e-12)


def test_member_rotations_fit_each_member_at_once():
    from rotflow.neighbours import polyline_edges, rings_and_edges
    from rotflow.stats.shapes import member_rotations

    a = shapes.ellipse(16)
    e = polyline_edges(16, closed=True)
    rings = rings_and_edges(e, 16)[0]
    rot = member_rotations(a, np.stack([a, so2.rotate(0.3, a)]), rings)
    assert rot.shape == (2, 16, 2, 2)
    np.testing.assert_allclose(so2.angle_from_matrix(rot[1]), 0.3, atol=1e-12)
    np.testing.assert_allclose(rot[0], np.broadcast_to(np.eye(2), (16, 2, 2)), atol=1e-12)


def test_sphere_mean_is_the_arc_midpoint_and_refuses_opposite_spokes():
    from rotflow.stats.medial import sphere_mean

    u = np.array([[[1.0, 0.0, 0.0]], [[0.0, 1.0, 0.0]]])
    np.testing.assert_allclose(sphere_mean(u, np.array([0.5, 0.5])), [[np.sqrt(0.5), np.sqrt(0.5), 0.0]], atol=1e-12)
    # weights 3:1: a quarter of the arc from the first
    np.testing.assert_allclose(sphere_mean(u, np.array([0.75, 0.25])), [[np.cos(np.pi / 8), np.sin(np.pi / 8), 0.0]], atol=1e-12)
    with pytest.raises(ValueError, match="90 degrees or more from the mean direction"):
        sphere_mean(np.array([[[1.0, 0.0, 0.0]], [[0.0, 1.0, 0.0]], [[-1.0, 0.0, 0.0]], [[0.0, -0.9, 0.436]]]), np.full(4, 0.25))


def test_medial_stacks_points_and_frames():
    from rotflow.stats.medial import model_points, moved, stack, stack_frames, stack_points

    m = ellipsoid_model(3, 5)
    assert model_points(m).shape == (3 * m.n_atoms + len(m.crest_atoms), 3)
    c = stack([m, bend_model(m, 0.3)])
    assert c["crest_dirs"].shape == (2, 12, 3) and c["hubs"].shape == (2, 15, 3)
    assert np.array_equal(moved(c, identity(2, 3))["hubs"], c["hubs"])
    assert np.array_equal(stack_points(stack([m]))[0], model_points(m))
    assert stack_frames(m, stack([m, m])).shape == (2, 15, 3, 3)
    # a similarity moves points, turns directions and scales lengths as MedialModel.transformed does
    r = so3.matrix_from_axis_angle(np.array([0.0, 0.6, 0.8]), 0.9)
    sims = Similarity(np.array([2.0]), r[None], np.array([[1.0, -2.0, 0.5]]))
    out = moved(stack([m]), sims)
    want = m.transformed(r, (1.0, -2.0, 0.5), scale=2.0)
    np.testing.assert_allclose(stack_points(out)[0], model_points(want), atol=1e-12)
    np.testing.assert_allclose(out["up_dirs"][0], want.up_dirs, atol=1e-12)
    np.testing.assert_allclose(out["crest_lengths"][0], want.crest_lengths, atol=1e-12)


def test_medial_parts_and_scale():
    from rotflow.stats.medial_twists import medial_parts, medial_scale

    parts = medial_parts(15, 12)
    assert parts["omega"][0] == slice(0, 45) and parts["offsets"][1] == (12, 3)
    assert parts["velocity"][0] == slice(45, 90) and parts["velocity"][2] is False
    assert parts["crest_log"] == (slice(45 * 4 + 36 + 30, 45 * 4 + 36 + 42), (12,), True)
    assert parts["offsets"][0].stop == 15 * 3 * 4 + 12 * 3 + 15 * 2 + 12 + 12 * 3
    scale = medial_scale(ellipsoid_model(2, 2), 2.0)
    p = medial_parts(4, len(ellipsoid_model(2, 2).crest_atoms))
    np.testing.assert_allclose(scale[p["omega"][0]], 1.0)  # rho / sqrt(4)
    np.testing.assert_allclose(scale[p["velocity"][0]], 0.5)  # 1 / sqrt(4)
    np.testing.assert_allclose(scale[p["up_log"][0]], 1.0)
    with pytest.raises(ValueError, match="rho: expected a positive length"):
        medial_scale(ellipsoid_model(2, 2), 0.0)
    # the whole layout: consecutive parts, radians and log ratios scaled by rho, lengths not
    layout = [("omega", (15, 3), True), ("velocity", (15, 3), False), ("up", (15, 3), True), ("down", (15, 3), True),
              ("crest", (12, 3), True), ("up_log", (15,), True), ("down_log", (15,), True), ("crest_log", (12,), True),
              ("offsets", (12, 3), False)]
    starts = np.cumsum([0] + [int(np.prod(shape)) for _, shape, _ in layout])
    assert parts == {name: (slice(a, b), shape, angle) for (name, shape, angle), a, b in zip(layout, starts, starts[1:])}
    base = ellipsoid_model(3, 5)
    scale = medial_scale(base, 3.0)
    for name, (sl, _, angle) in medial_parts(base.n_atoms, len(base.crest_atoms)).items():
        np.testing.assert_allclose(scale[sl], (3.0 if angle else 1.0) / np.sqrt(15), rtol=1e-15, err_msg=name)


def test_medial_distance_default_rho_is_the_rms_of_both_sizes():
    from rotflow.stats import medial_distance
    from rotflow.stats.medial import model_points

    a = ellipsoid_model(3, 5)
    b = bend_model(a, 0.4).transformed(np.eye(3), scale=1.5)
    rho = np.sqrt(0.5 * (size(model_points(a)) ** 2 + size(model_points(b)) ** 2))
    assert np.isclose(medial_distance(a, b), medial_distance(a, b, rho=rho), rtol=1e-14)
    assert not np.isclose(medial_distance(a, b), medial_distance(a, b, rho=size(model_points(a))), rtol=1e-6)
    assert np.isclose(medial_distance(a, a.transformed(np.eye(3), (3.0, 4.0, 0.0))), 5.0, rtol=1e-12)


def test_pca_rows_of_two_and_three_members():
    from rotflow.stats.modes import pca_rows

    axes, sd, explained, scores, offset = pca_rows([[1.0, 0.0], [-1.0, 0.0]], np.array([0.5, 0.5]))
    assert axes.tolist() == [[1.0, 0.0]] and np.allclose(sd, [1.0]) and np.allclose(scores, [[1.0], [-1.0]])
    assert explained.tolist() == [1.0] and offset.tolist() == [0.0, 0.0]
    # the sign: the largest coordinate positive, whatever the SVD returns
    axes, sd, explained, scores, offset = pca_rows([[0.0, -3.0], [0.0, 3.0], [1.0, 0.0]], np.full(3, 1 / 3))
    assert axes.shape == (2, 2) and axes[0, 1] > 0 and axes[1, 0] > 0
    np.testing.assert_allclose(offset, [1 / 3, 0.0], atol=1e-15)
    np.testing.assert_allclose(sd, [np.sqrt(6.0), np.sqrt(2 / 9)], rtol=1e-12)
    np.testing.assert_allclose(explained, [6.0 / (6.0 + 2 / 9), (2 / 9) / (6.0 + 2 / 9)], rtol=1e-12)
    np.testing.assert_allclose(scores[:, 0], [-3.0 / np.sqrt(6.0), 3.0 / np.sqrt(6.0), 0.0], atol=1e-12)
    assert len(pca_rows([[0.0, -3.0], [0.0, 3.0], [1.0, 0.0]], np.full(3, 1 / 3), n_modes=1)[1]) == 1
    for bad in (0, 3, 1.5):
        with pytest.raises(ValueError, match="n_modes: expected 1 to 2"):
            pca_rows([[0.0, -3.0], [0.0, 3.0], [1.0, 0.0]], np.full(3, 1 / 3), n_modes=bad)


def test_path_lengths_of_stacks_of_shapes():
    """Leading dimensions broadcast: two pairs of two points, in 3D and in 2D."""
    r = so3.matrix_from_axis_angle(np.array([0.0, 0.0, 1.0]), np.pi / 2)
    x0 = np.array([[[1.0, 0.0, 0.0], [0.0, 0.0, 0.0]], [[2.0, 0.0, 0.0], [0.0, 3.0, 0.0]]])
    x1 = x0 @ r.T + [0.0, 0.0, 1.0]
    lengths, angles = path_lengths(x0, np.eye(3), x1, r)
    assert lengths.shape == angles.shape == (2, 2)
    np.testing.assert_allclose(lengths, np.hypot(np.pi / 2 * np.array([[1.0, 0.0], [2.0, 3.0]]), 1.0), rtol=1e-12)
    np.testing.assert_allclose(angles, np.pi / 2, rtol=1e-12)
    q = so2.matrix_from_angle(np.pi / 2)
    y0 = np.array([[[1.0, 0.0], [0.0, 0.0]], [[0.0, 2.0], [3.0, 0.0]]])
    lengths, angles = path_lengths(y0, np.eye(2), y0 @ q.T, q)
    np.testing.assert_allclose(lengths, np.pi / 2 * np.array([[1.0, 0.0], [2.0, 3.0]]), rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(angles, np.pi / 2, rtol=1e-12)


def test_an_antipodal_spoke_is_refused_without_a_numpy_warning():
    import warnings

    from rotflow.stats.medial import sphere_mean

    u = np.array([[[1.0, 0.0, 0.0]], [[-1.0, 0.0, 0.0]]])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(ValueError, match="spoke 0 of member 1 is 90 degrees or more"):
            sphere_mean(u, np.array([0.5, 0.5]))
        # a mean of norm below 1 (120 degrees apart) is normalised before the iteration
        v = np.array([[[1.0, 0.0, 0.0]], [[-0.5, np.sqrt(0.75), 0.0]]])
        np.testing.assert_allclose(sphere_mean(v, np.array([0.5, 0.5]), max_iter=1), [[0.5, np.sqrt(0.75), 0.0]] / np.linalg.norm([0.5, np.sqrt(0.75)]), atol=1e-12)


def test_medial_twists_of_a_translation_and_a_scaling():
    from rotflow.stats import medial_from_twists, medial_twists
    from rotflow.stats.medial_twists import medial_parts

    a = ellipsoid_model(3, 5)
    n, m = a.n_atoms, len(a.crest_atoms)
    parts = medial_parts(n, m)
    get = lambda y, name: y[parts[name][0]].reshape(parts[name][1])  # noqa: E731
    y = medial_twists(a, [a.transformed(np.eye(3), (1.0, -2.0, 0.5))])[0]
    np.testing.assert_allclose(get(y, "velocity"), np.tile([1.0, -2.0, 0.5], (n, 1)), atol=1e-12)
    for name in ("omega", "up", "down", "crest", "up_log", "down_log", "crest_log", "offsets"):
        np.testing.assert_allclose(get(y, name), 0.0, atol=1e-12)
    y = medial_twists(a, [a.transformed(np.eye(3), scale=2.0)])[0]
    np.testing.assert_allclose(get(y, "velocity"), a.hubs, atol=1e-12)  # (2 - 1) m_i
    for name in ("up_log", "down_log", "crest_log"):
        np.testing.assert_allclose(get(y, name), np.log(2.0), atol=1e-12)
    np.testing.assert_allclose(get(y, "offsets"), 0.0, atol=1e-12)  # the ellipsoid's crest bases are its hubs
    back, frames = medial_from_twists(a, y)
    np.testing.assert_allclose(back.hubs, 2.0 * a.hubs, atol=1e-12)
    np.testing.assert_allclose(back.crest_ends(), 2.0 * a.crest_ends(), atol=1e-12)
    np.testing.assert_allclose(frames, medial_frames(a), atol=1e-12)
    with pytest.raises(ValueError, match="model 0 does not correspond to the base"):
        medial_twists(a, [ellipsoid_model(3, 7)])


def test_per_point_weights_start_at_the_weighted_chordal_mean():
    """Translations only: the chordal start with per-point weights is already the mean, so one
    iteration converges (a start from other weights would not)."""
    from rotflow.stats import frechet_mean

    x = np.array([[[0.0, 0.0], [0.0, 0.0]], [[4.0, 0.0], [0.0, 8.0]]])
    e = np.broadcast_to(np.eye(2), (2, 2, 2, 2))
    w = np.array([[3.0, 1.0], [1.0, 3.0]])
    m, r = frechet_mean(x, e, w, max_iter=1)
    np.testing.assert_allclose(m, [[1.0, 0.0], [0.0, 6.0]], atol=1e-12)
    np.testing.assert_allclose(r, np.broadcast_to(np.eye(2), (2, 2, 2)), atol=1e-15)


def test_modes_of_translations_in_closed_form():
    """A cohort that differs by translations only, v = (3, 1), (-1, 1), (1, 2) of every point: the mean
    twist (the offset) is (0, 1, 4/3), the deviations (2, -1/3), (-2, -1/3), (0, 2/3) have the variances
    8/3 along x and 2/9 along y and no covariance, so the modes are the two axes; a shape along a mode
    leaves the offset out, a member rebuilt from its scores puts it back (from the first mode only: the
    member's x deviation)."""
    from types import SimpleNamespace

    from rotflow.stats import mode_shape, reconstruct

    points = shapes.ellipse(6)
    v = np.array([[3.0, 1.0], [-1.0, 1.0], [1.0, 2.0]])
    twists = np.concatenate([np.zeros((3, 6, 1)), np.repeat(v[:, None], 6, axis=1)], axis=-1)
    mean = SimpleNamespace(points=points, frames=np.broadcast_to(np.eye(2), (6, 2, 2)), twists=twists, weights=np.full(3, 1 / 3))
    modes = principal_modes(mean)
    np.testing.assert_allclose(modes.sd, [np.sqrt(8 / 3), np.sqrt(2 / 9)], rtol=1e-12)
    np.testing.assert_allclose(modes.offset, np.tile([0.0, 1.0, 4 / 3], (6, 1)), atol=1e-14)
    np.testing.assert_allclose(modes.components, [np.tile([0.0, 1.0, 0.0], (6, 1)), np.tile([0.0, 0.0, 1.0], (6, 1))], atol=1e-14)
    np.testing.assert_allclose(modes.scores[:, 0], np.array([2.0, -2.0, 0.0]) / np.sqrt(8 / 3), atol=1e-12)
    np.testing.assert_allclose(mode_shape(mean, modes, 0, 0.0)[0], points, atol=1e-14)
    np.testing.assert_allclose(mode_shape(mean, modes, 1, 1.0)[0], points + [0.0, np.sqrt(2 / 9)], atol=1e-14)
    for j in range(3):
        np.testing.assert_allclose(reconstruct(mean, modes, j)[0], points + v[j], atol=1e-12)
    np.testing.assert_allclose(reconstruct(mean, modes, 0, n_modes=1)[0], points + [3.0, 4 / 3], atol=1e-12)
    np.testing.assert_allclose(reconstruct(mean, modes, 2, n_modes=1)[0], points + [1.0, 4 / 3], atol=1e-12)


def test_pca_rows_of_identical_members_is_one_mode_without_variance():
    from rotflow.stats.modes import pca_rows

    axes, sd, explained, scores, offset = pca_rows([[1.0, 2.0], [1.0, 2.0]], np.array([0.5, 0.5]))
    assert axes.shape == (1, 2) and sd.tolist() == [0.0] and explained.tolist() == [0.0]
    assert scores.tolist() == [[0.0], [0.0]] and offset.tolist() == [1.0, 2.0]
    # weights: the offset is their weighted mean, the variance theirs (1 at 0, 3 at 4: 3 / 4 * 1 / 4 * 16)
    axes, sd, explained, scores, offset = pca_rows([[0.0], [4.0]], np.array([0.25, 0.75]))
    np.testing.assert_allclose([offset[0], sd[0]], [3.0, np.sqrt(3.0)], rtol=1e-14)
    np.testing.assert_allclose(scores[:, 0], [-np.sqrt(3.0), 1 / np.sqrt(3.0)], rtol=1e-14)


def test_frechet_mean_s_start_max_angle_and_refusal_message():
    """Frames turned 0, 0 and 1.5 rad about points at the origin: the mean is the turn 0.5 (the chordal
    start, atan2(sin 1.5, 2 + cos 1.5) = 0.448, is not), so one iteration from the chordal start is
    refused naming the spread (1.5 rad = 85.9 degrees) and one from the mean converges; the members are
    0.5 and 1.0 rad from the mean, beyond a max_angle of 0.9 rad, not of 1.1."""
    import warnings

    from rotflow.stats import UniquenessWarning, frechet_mean

    x = np.zeros((3, 1, 2))
    e = np.stack([so2.matrix_from_angle(a) for a in (0.0, 0.0, 1.5)])[:, None]
    with pytest.raises(ValueError, match=r"did not converge in 1 iteration at point 0 \(its members' frames are up to 85\.9 degrees"):
        frechet_mean(x, e, max_iter=1)
    m, r = frechet_mean(x, e, max_iter=1, start=(np.zeros((1, 2)), so2.matrix_from_angle(0.5)[None]))
    np.testing.assert_allclose(so2.angle_from_matrix(r), [0.5], atol=1e-15)
    with pytest.warns(UniquenessWarning, match=r"member 2 is 57\.3 degrees from the mean at point 0, beyond the 52 degrees"):
        frechet_mean(x, e, max_angle=0.9)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        frechet_mean(x, e, max_angle=1.1)


@pytest.mark.parametrize("tol, poses, steps, dist", [(2e-4, None, None, 1.0), (1e-9, None, None, 1.0), (1e-9, "warm", None, 1.0),
                                                     (1e-9, None, 2, 1.0), (1e-8, None, None, 1e-7)])
def test_the_reference_loop_of_neighbourhood_frames_stops_on_its_linear_bound(monkeypatch, tol, poses, steps, dist):
    """The mean shape's loop with the reference's rotations and the barycentre replaced: the mean from a
    reference ``ref`` is ``L + c (ref - L)``, so the changes are ``(1 - c) c^j D`` (``D`` the start's
    distance from the limit ``L``), their ratio ``c``, and ``c / (1 - c)`` times the last change is
    ``c^(j+1) D``, the exact error. Lengths are relative to the largest coordinate (4 here: members at
    x = 4, 4, 4, -3); the barycentre is given the cohort's largest deviation from its mean point (-3
    from 2.25) as its length scale, its last start and a tolerance 1e-6 (the full one from a warm
    start) tightened after each step to a thousandth of c times the change relative to the scale; a
    last solve to the full tolerance follows if the one that met the bound was looser (a start close
    to the limit: the second step meets it)."""
    from rotflow.stats import shapes as shape_means

    c, limit = 0.25, np.array([[1.0, 2.0]])
    start = limit + [dist, 0.0]
    x = np.array([[[4.0, 0.0]], [[4.0, 0.0]], [[4.0, 0.0]], [[-3.0, 0.0]]])
    solves = []

    def barycentre(x_, rot, wk, *, tol, max_iter, start, length_scale):
        solves.append((tol, None if start is None else start[0].copy(), length_scale, max_iter))
        return limit + c * (rot - limit), np.eye(2)[None]

    monkeypatch.setattr(shape_means, "member_rotations", lambda ref, x_, rings: ref.copy())
    monkeypatch.setattr(shape_means, "barycentre", barycentre)
    warm = (start, np.eye(2)[None]) if poses else None
    m, r, rot = shape_means._neighbourhood_mean(x, np.full(4, 0.25), None, start, tol, 50, warm, steps)
    if steps:
        assert len(solves) == steps
        np.testing.assert_allclose(m, limit + c**steps * (start - limit), rtol=1e-15)
        return
    j = next(j for j in range(50) if (1 - c) * c**j * dist <= 4.0 * tol or (j and c ** (j + 1) * dist <= 4.0 * tol))
    np.testing.assert_allclose(m, limit + c ** (j + 1) * (start - limit), rtol=1e-15)
    np.testing.assert_allclose(rot, limit + c**j * (start - limit), rtol=1e-15)
    want = [tol if poses else max(tol, 1e-6)] * 2
    for i in range(1, j):
        want.append(max(tol, min(want[-1], 1e-3 * c * (1.0 - c) * c**i * dist / 4.0)))
    if want[-1] > tol:
        want.append(tol)
    np.testing.assert_allclose([s[0] for s in solves], want, rtol=1e-12)
    assert all(s[2] == 5.25 and s[3] == 50 for s in solves)
    assert (solves[0][1] is None) != bool(poses)
    for i, s in enumerate(solves[1: j + 1], start=1):  # each solve starts from the last mean
        np.testing.assert_allclose(s[1], limit + c**i * (start - limit), rtol=1e-15)


def test_pca_rows_of_many_coordinates_keeps_the_thin_factors():
    """Three members of 200,000 coordinates (a mesh of 33,000 vertices): the PCA is of the 3 x p rows,
    never a p x p matrix (320 GB here)."""
    from rotflow.stats.modes import pca_rows

    rows = np.zeros((3, 200_000))
    rows[0, 0], rows[1, 0], rows[2, 1] = 1.0, -1.0, 3.0
    axes, sd, explained, scores, offset = pca_rows(rows, np.full(3, 1 / 3))
    assert axes.shape == (2, 200_000)
    np.testing.assert_allclose(sd, [np.sqrt(2.0), np.sqrt(2 / 3)], rtol=1e-12)  # mean (0, 1): variance 2 along e1, 2 / 3 along e0


def test_the_reference_loop_never_stops_on_the_bound_of_growing_changes(monkeypatch):
    """Changes that grow (ratio c = 1.2 > 1) have no linear bound (c / (1 - c) < 0 would claim the
    limit is reached): the loop runs out of steps and says so."""
    from rotflow.stats import shapes as shape_means

    c, limit = 1.2, np.array([[1.0, 2.0]])
    x = np.array([[[4.0, 0.0]], [[4.0, 0.0]], [[4.0, 0.0]], [[-3.0, 0.0]]])
    monkeypatch.setattr(shape_means, "member_rotations", lambda ref, x_, rings: ref.copy())
    monkeypatch.setattr(shape_means, "barycentre", lambda x_, rot, wk, **kw: (limit + c * (rot - limit), np.eye(2)[None]))
    with pytest.raises(ValueError, match="the mean shape did not converge in 8 iterations"):
        shape_means._neighbourhood_mean(x, np.full(4, 0.25), None, limit + [1.0, 0.0], 1e-9, 8)


@pytest.mark.parametrize("align", ["translate", "rigid", "similarity"])
def test_mean_shape_takes_one_reference_step_per_alignment_round(monkeypatch, align):
    """With alignment and neighbourhood frames, each round of the loop moves the reference once (one
    pass of the neighbourhoods' rotations) and the last round's mean, solved to the full tolerance, is
    the answer: as many passes as rounds."""
    from rotflow.stats import shapes as shape_means

    passes = []
    fit = shape_means.member_rotations
    monkeypatch.setattr(shape_means, "member_rotations", lambda *args: passes.append(1) or fit(*args))
    a = shapes.ellipse(32)
    cohort = np.stack([so2.rotate(t, a * [1 + s, 1 - s]) + [t, 2 * s] for t, s in ((-0.3, 0.0), (0.2, 0.1), (0.5, -0.15))])
    mean = mean_shape(cohort, align=align)
    assert mean.iterations > 1 and len(passes) == mean.iterations


def test_cohort_points_and_weights_are_checked_and_normalised():
    from rotflow.stats.poses import cohort_points, cohort_weights

    x = cohort_points([[[1, 2]], [[3, 4]]])
    assert x.dtype == np.float64 and x.tolist() == [[[1.0, 2.0]], [[3.0, 4.0]]]
    for shape in ((0, 3, 2), (2, 0, 3)):
        with pytest.raises(ValueError, match=r"points: the cohort is empty \(shape"):
            cohort_points(np.zeros(shape))
    for shape in ((2, 3, 4), (2, 3, 1), (3, 2)):
        with pytest.raises(ValueError, match=r"points: expected an array \(k members, n points, d = 2 or 3\)"):
            cohort_points(np.zeros(shape))
    bad = np.zeros((3, 4, 3))
    bad[1, 2, 2] = np.inf
    with pytest.raises(ValueError, match="points: non-finite coordinate at member 1, point 2"):
        cohort_points(bad)
    assert cohort_weights(None, 4, 3).tolist() == [[0.25]] * 4
    assert cohort_weights([1e308, 1e308], 2, 5).tolist() == [[0.5], [0.5]]  # no overflow to inf
    np.testing.assert_allclose(cohort_weights([[1.0, 0.0], [3.0, 2.0]], 2, 2), [[0.25, 0.0], [0.75, 1.0]], rtol=1e-15)
    with pytest.raises(ValueError, match=r"weights: all zero at point 1"):
        cohort_weights([[1.0, 0.0], [1.0, 0.0]], 2, 2)
    for bad in ([1.0, np.inf], [1.0, np.nan], [1.0, -0.5]):
        with pytest.raises(ValueError, match="weights: must be finite and non-negative"):
            cohort_weights(bad, 2, 3)
    with pytest.raises(ValueError, match=r"weights: expected shape \(2,\) or \(2, 3\), got \(3,\)"):
        cohort_weights(np.ones(3), 2, 3)


def test_medial_twists_and_means_match_crest_spokes_by_atom():
    """A member listing its crest spokes in reverse order is the same model: the same twist, distance and mean."""
    from rotflow.stats import medial_distance, medial_twists

    a = ellipsoid_model(3, 5)
    b = bend_model(a, 0.3)
    rev = b.copy(crest_atoms=b.crest_atoms[::-1], crest_dirs=b.crest_dirs[::-1], crest_lengths=b.crest_lengths[::-1],
                 crest_bases=b.crest_bases[::-1])
    np.testing.assert_allclose(medial_twists(a, [rev]), medial_twists(a, [b]), atol=1e-14)
    assert np.isclose(medial_distance(a, rev), medial_distance(a, b), rtol=1e-14)
    np.testing.assert_allclose(model_points(mean_medial([a, rev]).model), model_points(mean_medial([a, b]).model), atol=1e-13)


def test_medial_means_warm_start_each_hub_barycentre_from_the_last(monkeypatch):
    """Inside the alignment loop each round's hub barycentre starts from the previous round's mean poses
    (the alignments change less and less), the first from the chordal mean."""
    from rotflow.stats import medial as medial_means

    calls = []
    solve = medial_means.barycentre

    def recording(*args, start=None, **kwargs):
        out = solve(*args, start=start, **kwargs)
        calls.append((start, out))
        return out

    monkeypatch.setattr(medial_means, "barycentre", recording)
    a = ellipsoid_model(3, 5)
    mean_medial([a, bend_model(a, 0.3).transformed(so3.matrix_from_axis_angle(np.array([0.0, 0.0, 1.0]), 0.2))], align="rigid")
    assert len(calls) > 2 and calls[0][0] is None
    for (_, previous), (start, _) in zip(calls, calls[1:]):
        np.testing.assert_array_equal(start[0], previous[0])
        np.testing.assert_array_equal(start[1], previous[1])


def test_medial_twists_take_any_iterable_of_models():
    from rotflow.stats import medial_twists

    a = ellipsoid_model(3, 5)
    b = bend_model(a, 0.3)
    np.testing.assert_array_equal(medial_twists(a, (m for m in [a, b])), medial_twists(a, [a, b]))
    assert mean_medial(m for m in [a, b]).weights.tolist() == [0.5, 0.5]


def test_members_exactly_90_degrees_from_the_mean_are_named():
    """Frames a quarter turn either side of the identity: the mean is the identity (so is the half turn:
    two barycentres), each member exactly 90 degrees from it, which is "max_angle or more"."""
    from rotflow.stats import UniquenessWarning, frechet_mean

    e = np.stack([so2.matrix_from_angle(a) for a in (np.pi / 2, -np.pi / 2)])[:, None]
    with pytest.warns(UniquenessWarning, match=r"member 0 is 90.0 degrees from the mean at point 0, beyond the 90 degrees .*; 1 more member-point pair lies beyond it\)"):
        m, r = frechet_mean(np.zeros((2, 1, 2)), e)
    np.testing.assert_allclose(r, np.eye(2)[None], atol=1e-15)


def test_normals_frames_of_curves_are_each_member_s_own_closed_or_open():
    from rotflow.frames import curve_frames

    a = shapes.ellipse(12)
    cohort = np.stack([a, so2.rotate(0.3, a * [1.2, 0.9])])
    for closed, want in ((None, True), (True, True), (False, False)):
        mean = mean_shape(cohort, frame_method="normals", closed=closed)
        for member, frames in zip(cohort, mean.member_frames):
            np.testing.assert_allclose(frames, curve_frames(member, closed=want), atol=1e-15)
    assert not np.allclose(curve_frames(a, closed=True)[0], curve_frames(a, closed=False)[0])  # the ends differ
