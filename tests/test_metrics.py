import numpy as np
import pytest
from hypothesis import given, strategies as st

from rotflow import KeyframeFlow, RotationalFlow, StraightFlow, flow_between, metrics, shapes, so2, so3
from rotflow.fit import fit_affine, fit_similarity
from conftest import rotations3

T = np.linspace(0, 1, 11)


def test_fa_hand_values_eq15():
    # lambda = (3, 1, 1): mean 5/3; sum of squared deviations 8/3; sum of squares 11
    expected = np.sqrt(1.5 * (8 / 3) / 11)
    assert float(metrics.fractional_anisotropy(np.diag([3.0, 1.0, 1.0]))) == pytest.approx(expected, rel=1e-14)
    # 2D analogue: |l1 - l2| / sqrt(l1^2 + l2^2)
    assert float(metrics.fractional_anisotropy(np.diag([3.0, 1.0]))) == pytest.approx(2 / np.sqrt(10), rel=1e-14)


@given(rotations3(), st.floats(0.1, 10))
def test_fa_zero_for_similarities(r, s):
    assert float(metrics.fractional_anisotropy(s * r)) < 1e-12


def test_fit_affine_and_similarity_recover_known_maps():
    rng = np.random.default_rng(0)
    x = rng.normal(size=(30, 3))
    a = rng.normal(size=(3, 3))
    mat, off = fit_affine(x, x @ a.T + [1, 2, 3])
    np.testing.assert_allclose(mat, a, atol=1e-12)
    np.testing.assert_allclose(off, [1, 2, 3], atol=1e-12)
    r = so3.matrix_from_axis_angle([0, 0.6, 0.8], 2.9)
    sim = fit_similarity(x, 2.5 * x @ r.T - 4)
    np.testing.assert_allclose(sim.rotation, r, atol=1e-12)
    assert float(sim.scale) == pytest.approx(2.5, rel=1e-12)
    np.testing.assert_allclose(sim.inverse().apply(sim.apply(x)), x, atol=1e-12)


def test_area_and_volume():
    assert float(metrics.polygon_area(shapes.ellipse(2000, 2, 1))) == pytest.approx(2 * np.pi, rel=1e-5)
    p, f = shapes.ellipsoid((2, 1, 0.5), 4)
    assert float(metrics.mesh_volume(p, f)) == pytest.approx(4 / 3 * np.pi, rel=5e-3)
    assert float(metrics.mesh_volume(p, f[:, ::-1])) < 0  # orientation flips the sign


def test_fa_over_time_rotational_below_straight_for_rotated_similar_surface():
    p, f = shapes.ellipsoid((2, 1, 0.6), 2)
    r = so3.matrix_from_axis_angle(np.array([1.0, 1.0, 0.0]) / np.sqrt(2), 2.0)
    p1 = 1.5 * p @ r.T + [3, 0, 1]
    rot = flow_between(p0 := p, p1, faces=f)
    straight = flow_between(p0, p1, faces=f, method="straight")
    fa_r, fa_s = metrics.fa_over_time(rot, T), metrics.fa_over_time(straight, T)
    assert fa_r[0] < 1e-12 and fa_r[-1] < 1e-9 and fa_s[-1] < 1e-9
    assert fa_r.max() < 0.5 * fa_s.max()


def test_folds_straight_line_collapses_a_half_turn_but_rotational_does_not():
    p = shapes.ellipse(40)
    segs = np.c_[np.arange(40), (np.arange(40) + 1) % 40]
    p1 = shapes.similarity_2d(p, angle=np.pi, translation=(0.0, 0.0))
    e = so2.matrix_from_angle(np.zeros(40))
    e1 = so2.matrix_from_angle(np.full(40, np.pi))
    rot = RotationalFlow(p, e, p1, e1)
    straight = StraightFlow(p, e, p1, e1)
    assert not metrics.folds(rot, T, segs).any()
    # the straight line passes every point through the centroid at t = 0.5: every segment collapses
    assert metrics.folds(straight, T, segs)[5].all()
    assert metrics.closest_approach(straight, T)[5] < 1e-12
    assert metrics.closest_approach(rot, T).min() == pytest.approx(metrics.closest_approach(rot, [0.0])[0], rel=1e-9)


def test_folds_counts_a_flipped_triangle():
    p = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0.0]])
    q = np.array([[0, 0, 0], [0, 1, 0], [1, 0, 0.0]])  # vertices 1 and 2 swap: the triangle flips
    f = StraightFlow(p, np.eye(3), q, np.eye(3))
    folded = metrics.folds(f, T, [[0, 1, 2]])
    assert not folded[0].any() and folded[-1].all()


def test_size_over_time_needs_faces_in_3d():
    p, f = shapes.icosphere(1)
    flow = StraightFlow(p, np.eye(3), 2 * p, np.eye(3))
    np.testing.assert_allclose(metrics.size_over_time(flow, [0, 1], faces=f)[1] / metrics.size_over_time(flow, [0], faces=f)[0], 8)
    with pytest.raises(ValueError, match="needs faces"):
        metrics.size_over_time(flow, T)


def test_a_collapse_onto_one_point_has_the_worst_fa_not_nan():
    """A straight line through a half turn of a point-symmetric shape passes every vertex through the
    centroid at t = 0.5: the map S[0] -> S[0.5] is zero; its FA is 1 by definition (no warning)."""
    square = np.array([[1.0, 1.0], [-1.0, 1.0], [-1.0, -1.0], [1.0, -1.0]])
    flow = StraightFlow(square, np.eye(2), square[[2, 3, 0, 1]], np.eye(2))
    assert metrics.fractional_anisotropy(np.zeros((3, 3))) == 1.0
    fa = metrics.fa_over_time(flow, [0.0, 0.25, 0.5, 1.0])
    np.testing.assert_allclose(fa, [0.0, 0.0, 1.0, 0.0], atol=1e-12)  # S[0.25] is S[0] scaled by 1/2
    assert metrics.summarize(flow, np.linspace(0, 1, 5))["max_fa"] == 1.0


def test_size_deviation_of_a_mirror_image_is_relative_to_the_mean_size():
    """The signed area of a mirror image has the opposite sign: the trend passes through 0 and the
    deviation is taken relative to the mean of the two sizes, 0.5 (|A0| + |A1|), not |A0 + A1| = 0."""
    square = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    mirror = square * [-1.0, 1.0]  # area -1
    flow = StraightFlow(square, np.eye(2), mirror, np.eye(2))
    t = np.linspace(0.0, 1.0, 5)
    # x scales by (1 - 2t): area(t) = 1 - 2t exactly, on its linear trend
    np.testing.assert_allclose(metrics.size_over_time(flow, t), 1 - 2 * t, atol=1e-15)
    assert metrics.summarize(flow, t)["size_dev"] == pytest.approx(0.0, abs=1e-15)
    bulge = KeyframeFlow([square, square * [1.0, 2.0], mirror], [np.eye(2)] * 3, [0.0, 0.5, 1.0], flow=StraightFlow)
    # through a key of area 2 at t = 0.5, where the trend (1 - 2t) is 0; the mean size is 1
    assert metrics.summarize(bulge, t)["size_dev"] == pytest.approx(2.0, rel=1e-12)
