"""Value tests that kill the mutants tools/mutation.py found surviving (issue 11), through the public API.

Every expected value is computed here by hand (closed forms, elementary geometry), never copied
from the library's output. docs/testing.md lists the survivors judged equivalent.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, strategies as st

from rotflow import AlignedFlow, KeyframeFlow, RotationalFlow, StraightFlow, metrics, so2, so3


def _rz(a):
    """Rotation by a about z, written out."""
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


# -- so2 ------------------------------------------------------------------------------------------
ANGLES32 = np.array([0.25, 2.75, -3.0, 1.5], dtype=np.float32)  # exactly representable in binary


def test_so2_float32_input_is_computed_in_float64():
    a = ANGLES32.astype(np.float64)
    w = so2.wrap_angle(ANGLES32)
    assert w.dtype == np.float64
    np.testing.assert_array_equal(w, a)  # already in (-pi, pi]: returned as they are
    m = so2.matrix_from_angle(ANGLES32)
    assert m.dtype == np.float64
    hand = np.array([[[np.cos(x), -np.sin(x)], [np.sin(x), np.cos(x)]] for x in a])
    np.testing.assert_allclose(m, hand, rtol=0, atol=1e-16)
    back = so2.angle_from_matrix(hand.astype(np.float32))
    assert back.dtype == np.float64
    # atan2 of the float32-rounded entries, evaluated in float64
    h32 = hand.astype(np.float32).astype(np.float64)
    expect = np.arctan2(h32[:, 1, 0] - h32[:, 0, 1], h32[:, 0, 0] + h32[:, 1, 1])
    np.testing.assert_allclose(back, expect, rtol=0, atol=1e-15)
    rel = so2.relative_angle(h32[:1].astype(np.float32), h32.astype(np.float32))
    prod = h32 @ h32[0].T  # E1 E0^T of the float32-rounded frames, in float64
    np.testing.assert_allclose(rel, np.arctan2(prod[:, 1, 0] - prod[:, 0, 1], prod[:, 0, 0] + prod[:, 1, 1]), rtol=0, atol=1e-15)
    r = so2.rotate(ANGLES32, np.array([1.0, 0.0]))
    assert r.dtype == np.float64
    np.testing.assert_allclose(r, np.c_[np.cos(a), np.sin(a)], rtol=0, atol=1e-16)


def test_so2_relative_angle_of_batched_frames():
    a = np.array([0.1, 0.2, 0.3, -2.5])
    b = np.array([1.0, -2.0, 3.0, 2.5])
    # b - a wrapped into (-pi, pi] by hand: 0.9, -2.2, 2.7, 5.0 - 2 pi
    expect = np.array([0.9, -2.2, 2.7, 5.0 - 2 * np.pi])
    np.testing.assert_allclose(so2.relative_angle(so2.matrix_from_angle(a), so2.matrix_from_angle(b)), expect, atol=1e-14)
    # a (2, 2) batch of batches
    got = so2.relative_angle(so2.matrix_from_angle(a.reshape(2, 2)), so2.matrix_from_angle(b.reshape(2, 2)))
    np.testing.assert_allclose(got, expect.reshape(2, 2), atol=1e-14)


def test_so2_perp_and_rotate_on_lists_single_vectors_and_batches():
    np.testing.assert_array_equal(so2.perp([1.0, 2.0]), [-2.0, 1.0])
    v = np.arange(12.0).reshape(2, 3, 2)
    p = so2.perp(v)
    assert p.shape == (2, 3, 2)
    np.testing.assert_array_equal(p[..., 0], -v[..., 1])
    np.testing.assert_array_equal(p[..., 1], v[..., 0])
    np.testing.assert_allclose(so2.rotate(np.pi / 2, [1.0, 2.0]), [-2.0, 1.0], atol=1e-15)
    got = so2.rotate(np.array([[0.5], [1.0]]), v[:, :1])
    for i, a in enumerate([0.5, 1.0]):
        x, y = v[i, 0]
        np.testing.assert_allclose(got[i, 0], [np.cos(a) * x - np.sin(a) * y, np.sin(a) * x + np.cos(a) * y], atol=1e-14)


# -- so3 ------------------------------------------------------------------------------------------
def test_so3_log_of_float32_matrices_is_computed_in_float64():
    r = np.stack([_rz(a) for a in (0.5, 2.0, 3.0)]).astype(np.float32)
    axis, angle = so3.axis_angle_from_matrix(r)
    assert angle.dtype == np.float64 and axis.dtype == np.float64
    # the angle of the float32-rounded matrix, by the atan2 formula of the docstring, in float64
    r64 = r.astype(np.float64)
    skew = 0.5 * np.stack([r64[:, 2, 1] - r64[:, 1, 2], r64[:, 0, 2] - r64[:, 2, 0], r64[:, 1, 0] - r64[:, 0, 1]], -1)
    expect = np.arctan2(np.linalg.norm(skew, axis=1), 0.5 * (np.trace(r64, axis1=1, axis2=2) - 1))
    np.testing.assert_allclose(angle, expect, rtol=0, atol=1e-15)
    np.testing.assert_allclose(axis[:, 2], 1.0, atol=1e-7)


def test_so3_hat_and_rotate_about_axis_by_hand():
    v, w = np.array([1.0, -2.0, 0.5]), np.array([0.3, 0.7, -1.1])
    np.testing.assert_allclose(so3.hat(v) @ w, np.cross(v, w), atol=1e-15)
    np.testing.assert_array_equal(so3.hat([1.0, 2.0, 3.0]), [[0.0, -3.0, 2.0], [3.0, 0.0, -1.0], [-2.0, 1.0, 0.0]])
    a = 0.7
    np.testing.assert_allclose(so3.rotate_about_axis([0.0, 0.0, 1.0], a, [2.0, 0.0, 5.0]), [2 * np.cos(a), 2 * np.sin(a), 5.0], atol=1e-15)
    # broadcasting: one axis, a batch of angles and vectors
    got = so3.rotate_about_axis([1.0, 0.0, 0.0], np.array([np.pi / 2, np.pi]), np.array([[0.0, 1.0, 0.0], [0.0, 1.0, 1.0]]))
    np.testing.assert_allclose(got, [[0.0, 0.0, 1.0], [0.0, -1.0, -1.0]], atol=1e-15)


def test_nearest_rotation_fixes_the_determinant_of_a_reflection():
    # diag(1, 1, -1) is orthogonal with det -1; its nearest rotation flips the smallest singular direction
    m = np.diag([3.0, 2.0, -1.0])
    np.testing.assert_allclose(so3.nearest_rotation(m), np.eye(3), atol=1e-15)
    batch = np.stack([m, np.diag([1.0, 2.0, 3.0]), -np.eye(3) * 2 + np.diag([0.0, 0.0, 4.0])])
    r = so3.nearest_rotation(batch)
    np.testing.assert_allclose(r, np.stack([np.eye(3), np.eye(3), np.diag([-1.0, -1.0, 1.0])]), atol=1e-15)


# -- turning (axis_sign="consistent") -------------------------------------------------------------
from rotflow.turning import consistent_turning  # noqa: E402

PATH3 = [[0, 1], [1, 2]]


def test_consistent_turning_2d_weighted_vote_by_hand():
    # weights pi - |a|: 0.1416 (clockwise), 0.0416 (clockwise), 0.0416 (counter-clockwise): the group
    # turns clockwise, so only the last vertex flips, to 3.1 - 2 pi
    a, _ = consistent_turning([-3.0, -3.1, 3.1], PATH3)
    np.testing.assert_allclose(a, [-3.0, -3.1, 3.1 - 2 * np.pi], atol=1e-15)
    # two vertices at 3.1 (0.0416 each) against one at -3.0 (0.1416): weights, not heads, decide
    a, _ = consistent_turning([3.1, 3.1, -3.0], PATH3)
    np.testing.assert_allclose(a, [3.1 - 2 * np.pi, 3.1 - 2 * np.pi, -3.0], atol=1e-15)
    # an exact tie turns counter-clockwise, like the canonical theta = +pi
    a, _ = consistent_turning([3.0, -3.0], [[0, 1]])
    np.testing.assert_allclose(a, [3.0, 2 * np.pi - 3.0], atol=1e-15)
    # vertices away from pi, and ambiguous ones not connected to the group, are left alone
    a, _ = consistent_turning([3.1, 1.0, -3.1, -3.0], [[0, 1], [1, 2], [2, 3]])
    np.testing.assert_allclose(a, [3.1, 1.0, -3.1, -3.0], atol=0)


def _turning_3d_case():
    z = np.array([0.0, 0.0, 1.0])
    axes = np.array([z, z, -z])
    angles = np.array([3.1, 3.12, 2.9])
    return angles, axes


def test_consistent_turning_3d_weighted_vote_by_hand():
    # the group's line is z; the votes (pi - phi) z: 0.0416 + 0.0216 for +z against 0.2416 for -z,
    # so the group turns about -z and the two +z vertices flip to (-z, 2 pi - phi)
    angles, axes = _turning_3d_case()
    a, ax = consistent_turning(angles, PATH3, axes)
    np.testing.assert_allclose(a, [2 * np.pi - 3.1, 2 * np.pi - 3.12, 2.9], atol=1e-15)
    np.testing.assert_allclose(ax, np.tile([0.0, 0.0, -1.0], (3, 1)), atol=1e-15)
    # a neighbour far from pi is not ambiguous and keeps its axis and angle, whichever way it turns
    for tail in ([0.0, 0.0, -1.0], [0.0, 0.0, 1.0], [-1.0, 0.0, 0.0]):
        a, ax = consistent_turning(np.r_[angles, 1.0], PATH3 + [[2, 3]], np.vstack([axes, tail]))
        np.testing.assert_allclose(a, [2 * np.pi - 3.1, 2 * np.pi - 3.12, 2.9, 1.0], atol=1e-15)
        np.testing.assert_allclose(ax[3], tail, atol=0)
    # tilted axes: the line is the principal direction of sum z z^T, whatever the members' signs
    tilt = np.array([[0.0, 0.1, 1.0], [0.0, -0.1, 1.0], [0.0, 0.0, -1.0]])
    tilt /= np.linalg.norm(tilt, axis=1, keepdims=True)
    a, ax = consistent_turning([3.0, 3.0, 3.1], PATH3, tilt)
    # votes: 0.1416 (z0 + z1) against 0.0416 z2: the +z side wins, vertex 2 flips
    np.testing.assert_allclose(a, [3.0, 3.0, 2 * np.pi - 3.1], atol=1e-15)
    np.testing.assert_allclose(ax, tilt * [[1.0], [1.0], [-1.0]], atol=1e-15)


def test_consistent_turning_3d_through_the_flow():
    angles, axes = _turning_3d_case()
    e1 = so3.matrix_from_axis_angle(axes, angles)
    x0 = np.array([[1.0, 0.0, 0.0], [1.5, 0.0, 0.0], [2.0, 0.0, 0.0]])
    x1 = np.array([[-1.0, 0.0, 0.3], [-1.5, 0.0, 0.3], [-2.0, 0.0, 0.3]])
    flow = RotationalFlow(x0, np.eye(3), x1, e1, axis_sign="consistent", edges=PATH3)
    np.testing.assert_allclose(flow.angles, [2 * np.pi - 3.1, 2 * np.pi - 3.12, 2.9], atol=1e-12)
    np.testing.assert_allclose(flow.axes, np.tile([0.0, 0.0, -1.0], (3, 1)), atol=1e-12)
    # every vertex now turns clockwise about z (seen from +z): at t = 1/2 the frames have turned by
    # -angle/2 about z
    half = flow.frames(0.5)
    for k, phi in enumerate([2 * np.pi - 3.1, 2 * np.pi - 3.12, 2.9]):
        np.testing.assert_allclose(half[k], _rz(-phi / 2), atol=1e-12)
    # the canonical rule keeps each vertex's own logarithm
    canon = RotationalFlow(x0, np.eye(3), x1, e1)
    np.testing.assert_allclose(canon.angles, angles, atol=1e-12)
    np.testing.assert_allclose(canon.axes, axes, atol=1e-12)


# -- align ----------------------------------------------------------------------------------------
def _star(n=24):
    k = np.arange(n)
    r = 1.0 + 0.3 * np.cos(3 * 2 * np.pi * k / n)
    return np.c_[r * np.cos(2 * np.pi * k / n) * 2.0, r * np.sin(2 * np.pi * k / n)]


def test_translate_alignment_removes_no_rotation():
    p0 = _star()
    r = so2.matrix_from_angle(np.pi / 2)
    p1 = p0 @ r.T + [5.0, -1.0]
    e0, e1 = np.eye(2), r
    f = AlignedFlow(p0, e0, p1, e1, align="translate")
    np.testing.assert_array_equal(f.alignment.rotation, np.eye(2))
    assert float(f.alignment.scale) == 1.0
    # S[1] is moved onto S[0]'s centroid only; the inner flow does the turning, and the centroid
    # offset c1 - c0 is added back linearly in t
    shift = p1.mean(0) - p0.mean(0)
    inner = RotationalFlow(p0, e0, p1 - shift, e1)
    for t in (0.25, 0.5, 0.8):
        np.testing.assert_allclose(f.positions(t), inner.positions(t) + t * shift, atol=1e-12)
        np.testing.assert_allclose(f.frames(t), inner.frames(t), atol=1e-14)


def test_rigid_alignment_keeps_the_scale():
    p0 = _star()
    r = so2.matrix_from_angle(2.0)
    p1 = 1.5 * p0 @ r.T + [3.0, 4.0]
    f = AlignedFlow(p0, np.eye(2), p1, r, align="rigid")
    assert float(f.alignment.scale) == 1.0
    np.testing.assert_allclose(f.alignment.rotation, r.T, atol=1e-12)
    # similarity alignment takes the scale too: the aligned target is S[0] and the inner flow stands
    g = AlignedFlow(p0, np.eye(2), p1, r, align="similarity")
    assert float(g.alignment.scale) == pytest.approx(1 / 1.5, rel=1e-12)
    # halfway: turned by 1.0 about the centroid, scaled by sqrt(1.5), centroid halfway
    c0, c1 = p0.mean(0), p1.mean(0)
    expect = np.sqrt(1.5) * (p0 - c0) @ so2.matrix_from_angle(1.0).T + (c0 + c1) / 2
    np.testing.assert_allclose(g.positions(0.5), expect, atol=1e-12)


# -- metrics --------------------------------------------------------------------------------------
T11 = np.linspace(0.0, 1.0, 11)
SQUARE = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])


def test_element_orientations_by_hand():
    p = np.array([[0.0, 0.0], [2.0, 0.0], [0.0, 3.0]])
    np.testing.assert_array_equal(metrics.element_orientations(p, [[0, 1], [2, 1]]), [[2.0, 0.0], [2.0, -3.0]])
    np.testing.assert_array_equal(metrics.element_orientations(p, [[0, 1, 2], [0, 2, 1]]), [6.0, -6.0])
    p3 = np.array([[0.0, 0.0, 0.0], [2.0, 0.0, 0.0], [0.0, 3.0, 0.0]])
    np.testing.assert_array_equal(metrics.element_orientations(p3, [[0, 1, 2]]), [[0.0, 0.0, 6.0]])
    # a batch of shapes
    got = metrics.element_orientations(np.stack([p, 2 * p]), [[0, 1, 2]])
    np.testing.assert_array_equal(got, [[6.0], [24.0]])


def test_folds_of_a_2d_triangle_by_hand():
    # vertices 1 and 2 swap on straight lines: the signed double area is 1 - 2t, folded from t = 1/2
    p = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
    q = p[[0, 2, 1]]
    f = StraightFlow(p, np.eye(2), q, np.eye(2))
    np.testing.assert_array_equal(metrics.folds(f, T11, [[0, 1, 2]])[:, 0], T11 >= 0.5)


def test_fa_over_time_of_a_linear_stretch_by_hand():
    rng = np.random.default_rng(3)
    p = rng.normal(size=(12, 2))
    f = StraightFlow(p, np.eye(2), p @ np.diag([3.0, 1.0]), np.eye(2))
    # the map S[0] -> S[t] is diag(1 + 2t, 1): FA = |l1 - l2| / sqrt(l1^2 + l2^2)
    l1 = 1 + 2 * T11
    np.testing.assert_allclose(metrics.fa_over_time(f, T11), 2 * T11 / np.sqrt(l1**2 + 1), atol=1e-12)
    p3 = rng.normal(size=(12, 3))
    f3 = StraightFlow(p3, np.eye(3), p3 @ np.diag([3.0, 1.0, 1.0]), np.eye(3))
    lam = np.stack([1 + 2 * T11, np.ones(11), np.ones(11)], -1)
    dev = lam - lam.mean(1, keepdims=True)
    expect = np.sqrt(1.5 * (dev**2).sum(1) / (lam**2).sum(1))  # eq. 15
    np.testing.assert_allclose(metrics.fa_over_time(f3, T11), expect, atol=1e-12)


def test_procrustes_residual_by_hand():
    cross = np.array([[-1.0, 0.0], [1.0, 0.0], [0.0, -1.0], [0.0, 1.0]])
    stretched = cross * [2.0, 1.0]
    # best similarity: identity rotation, scale 1.5; residual 1 against a spread of 10
    assert float(metrics.procrustes_residual(cross, stretched)) == pytest.approx(np.sqrt(0.1), rel=1e-12)
    got = metrics.procrustes_residual(np.stack([cross, cross]), np.stack([stretched, 3 * cross + 1]))
    np.testing.assert_allclose(got, [np.sqrt(0.1), 0.0], atol=1e-12)
    f = StraightFlow(cross, np.eye(2), stretched, np.eye(2))
    # S[t] = cross * (1 + t, 1): the same computation with scale (2 + t)/2
    a = 1 + T11
    s = (2 * a + 2) / 4
    res = 2 * (a - s) ** 2 + 2 * (1 - s) ** 2
    np.testing.assert_allclose(metrics.procrustes_over_time(f, T11), np.sqrt(res / (2 * a**2 + 2)), atol=1e-12)


def test_size_over_time_and_summarize_of_a_growing_square_by_hand():
    f = StraightFlow(SQUARE, np.eye(2), 2 * SQUARE, np.eye(2))
    np.testing.assert_allclose(metrics.size_over_time(f, T11), (1 + T11) ** 2, atol=1e-14)
    with pytest.raises(ValueError, match="open curve"):
        metrics.size_over_time(f, T11, closed=False)
    s = metrics.summarize(f)
    # A(t) = (1 + t)^2 against the linear (1 + 3t): largest gap 1/4 at t = 1/2, relative to 5/2
    assert s["size_dev"] == pytest.approx(0.1, rel=1e-12)
    assert s["max_fa"] < 1e-12 and abs(s["fa_excess"]) < 1e-12
    assert s["folds"] == 0
    assert s["closest"] == pytest.approx(1.0, rel=1e-12)  # the closest pair only grows apart
    # an open polyline encloses nothing: no size, and its closing segment is not an element
    o = metrics.summarize(f, closed=False)
    assert np.isnan(o["size_dev"]) and o["folds"] == 0
    # the square mirrored on straight lines: x -> (1 - 2t) x about x = 1/2. At t = 1/2 vertices 0, 1
    # (and 2, 3) meet and the shape is a segment (a rank-one map, FA 1); at t = 1 a mirror image
    # (FA 0). Of the open polyline's segments (0,1) and (2,3) reverse, (1,2) keeps its direction.
    g = StraightFlow(SQUARE, np.eye(2), SQUARE[[1, 0, 3, 2]], np.eye(2))
    sg = metrics.summarize(g, times=T11, closed=False)
    assert sg["closest"] == 0.0
    assert sg["folds"] == 2
    assert sg["max_fa"] == pytest.approx(1.0, abs=1e-12) and sg["fa_excess"] == pytest.approx(1.0, abs=1e-12)
    np.testing.assert_array_equal(metrics.folds(g, T11, [[0, 1], [1, 2], [2, 3]]).any(axis=0), [True, False, True])


def test_summarize_in_3d_with_faces_by_hand():
    p = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], float)
    faces = [[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]]
    f = StraightFlow(p, np.eye(3), 2 * p, np.eye(3))
    t = np.linspace(0, 1, 41)
    vol = (1 + t) ** 3 / 6
    np.testing.assert_allclose(metrics.size_over_time(f, t, faces=faces), vol, atol=1e-14)
    lin = (1 - t) / 6 + t * 8 / 6
    s = metrics.summarize(f, faces=faces)
    assert s["size_dev"] == pytest.approx(np.abs(vol - lin).max() / (4.5 / 6), rel=1e-12)
    assert s["folds"] == 0
    assert np.isnan(metrics.summarize(f)["size_dev"])  # a 3D point set without faces has no volume


def test_closest_approach_by_hand():
    p = np.array([[0.0, 0.0], [3.0, 0.0], [3.0, 1.0]])
    q = np.array([[0.0, 0.0], [1.0, 0.0], [5.0, 5.0]])
    f = StraightFlow(p, np.eye(2), q, np.eye(2))
    # pairs at t: |p0 p1| = 3 - 2t, |p1 p2| = |(2t, 1 + 4t)|, |p0 p2| grows
    t = np.array([0.0, 0.5, 1.0])
    expect = np.minimum(3 - 2 * t, np.hypot(2 * t, 1 + 4 * t))
    np.testing.assert_allclose(metrics.closest_approach(f, t), expect, atol=1e-14)


# -- key frames -----------------------------------------------------------------------------------
def _keys():
    a = _star(12)
    k = so2.rotate(0.8, a) + [1.0, 2.0]
    b = 1.3 * so2.rotate(2.0, a) - [3.0, 0.5]
    frames = [so2.matrix_from_angle(np.full(12, x)) for x in (0.0, 0.8, 2.0)]
    return [a, k, b], frames


def test_keyframe_pieces_on_uneven_key_times_and_extrapolation():
    pts, fr = _keys()
    f = KeyframeFlow(pts, fr, [0, 0.25, 1])  # integer-valued times are fine
    assert isinstance(f.times, np.ndarray) and f.times.dtype == np.float64
    np.testing.assert_array_equal(f.times * 2, [0.0, 0.5, 2.0])
    first, second = RotationalFlow(pts[0], fr[0], pts[1], fr[1]), RotationalFlow(pts[1], fr[1], pts[2], fr[2])
    # local time (t - t_k) / (t_{k+1} - t_k) on each piece; before the first key and after the last,
    # the first and last pieces continue
    cases = {0.1: (first, 0.4), 0.625: (second, 0.5), -0.5: (first, -2.0), 1.5: (second, 5 / 3), 0.25: (second, 0.0)}
    got = f.positions(list(cases))
    for row, (t, (piece, local)) in zip(got, cases.items()):
        np.testing.assert_allclose(row, piece.positions(local), atol=1e-12)
        np.testing.assert_allclose(f.frames(t), piece.frames(local), atol=1e-14)
    np.testing.assert_array_equal(f.positions(0.25), pts[1])
    np.testing.assert_array_equal(f.frames(1.0), fr[2])


def test_keyframe_validation_names_the_offending_key():
    pts, fr = _keys()
    with pytest.raises(ValueError, match="at least two keys"):
        KeyframeFlow(pts[:1], fr[:1], [0.0])
    with pytest.raises(ValueError, match="key 2 is not"):
        KeyframeFlow(pts, fr, [0.0, 0.7, 0.5])
    with pytest.raises(ValueError, match="key 1 is not"):
        KeyframeFlow(pts, fr, [0.0, 0.0, 0.5])
    with pytest.raises(ValueError, match="finite"):
        KeyframeFlow(pts, fr, [0.0, np.nan, 1.0])


def test_area_and_volume_of_far_off_shapes():
    # shoelace and divergence-theorem sums cancel badly far from the origin unless centred first
    far = SQUARE + [3e7, -2e7]
    assert float(metrics.polygon_area(far)) == pytest.approx(1.0, abs=1e-6)
    assert float(metrics.polygon_area(np.array(SQUARE * 2, dtype=int))) == 4.0  # integer input
    p = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], float)
    faces = [[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]]
    for offset in ([1e7, 0.0, 0.0], [0.0, -3e6, 5e6]):
        assert float(metrics.mesh_volume(p + offset, faces)) == pytest.approx(1 / 6, abs=1e-6)
    np.testing.assert_allclose(metrics.mesh_volume(np.stack([p + [1e7, 0, 0], 2 * p]), faces), [1 / 6, 8 / 6], atol=1e-6)


def test_summarize_counts_the_closing_segment_only_for_closed_curves():
    # an L whose corner vertex 0 slides to (3, 0): segments (0,1) and (1,2) keep their direction,
    # the closing segment (2,0) goes from (-1, -1) to (2, -1), folding from t = 2/3
    p = np.array([[0.0, 0.0], [0.0, 1.0], [1.0, 1.0]])
    q = p.copy()
    q[0] = [3.0, 0.0]
    f = StraightFlow(p, np.eye(2), q, np.eye(2))
    assert metrics.summarize(f, closed=False)["folds"] == 0
    assert metrics.summarize(f)["folds"] == 1
    np.testing.assert_array_equal(metrics.folds(f, T11, [[2, 0]])[:, 0], T11 >= 2 / 3)


# -- medial ---------------------------------------------------------------------------------------
def _hand_lattice_edges(a, b, radial):
    along = {(i * b + j, i * b + j + 1) for i in range(a) for j in range(b - 1)}
    rows = range(a) if radial else range(a - 1)
    across = {(i * b + j, ((i + 1) % a) * b + j) for i in rows for j in range(b)}
    return along | across


def test_lattice_edges_by_hand():
    from conftest import DATA
    from rotflow.io.medial import read_medial
    from rotflow.medial import ellipsoid_model
    from rotflow.medial.flow import lattice_edges

    lat = ellipsoid_model(3, 7)
    assert lat.layout == "lattice"
    got = lattice_edges(lat)
    assert {tuple(e) for e in got.tolist()} == _hand_lattice_edges(*lat.grid, radial=False) and len(got) == 3 * 6 + 2 * 7
    rad = read_medial(DATA / "srep" / "reordered_srep.srep.json")
    assert rad.layout == "radial"
    a, b = rad.grid
    got = lattice_edges(rad)
    assert {tuple(e) for e in got.tolist()} == _hand_lattice_edges(a, b, radial=True) and len(got) == a * (b - 1) + a * b


@pytest.mark.parametrize("n", [1, 3])
@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_a_group_at_exactly_a_half_turn_takes_the_canonical_axis(sign, n):
    """All members at exactly pi (also a group of one): no vote decides the direction, so the group
    turns about the canonical axis (first non-negligible component positive), whichever sign the
    frames gave."""
    axes = np.tile(sign * np.array([0.0, -0.6, 0.8]), (n, 1))
    angles, out = consistent_turning(np.full(n, np.pi), [[0, 1], [1, 2]][: n - 1], axes)
    np.testing.assert_allclose(out, np.tile([0.0, 0.6, -0.8], (n, 1)), atol=1e-12)
    np.testing.assert_allclose(angles, np.pi, atol=1e-12)  # 2 pi - pi for the flipped: the same turn


def test_consistent_turning_refuses_axes_of_the_wrong_shape():
    with pytest.raises(ValueError, match=r"axes: expected shape \(3, 3\)"):
        consistent_turning(np.full(3, 3.0), [[0, 1]], np.zeros((2, 3)))


# -- flow: the constructor's options and refusals (survivors of the run at the refactored core) --------
def _half_turn_2d(n=20, seed=3):
    """A closed curve whose frames turn by pi -+ 0.3: the two turning rules differ on it."""
    from rotflow import shapes
    from rotflow.neighbours import polyline_edges

    rng = np.random.default_rng(seed)
    p = shapes.ellipse(n)
    turn = np.pi - 0.3 * np.where(np.arange(n) % 2 == 0, 1.0, -1.0) + 0.01 * rng.normal(size=n)
    return p, np.eye(2), 1.5 * p, so2.matrix_from_angle(turn), polyline_edges(n, closed=True)


def test_turning_rules_by_name_and_by_default():
    p, e0, q, e1, edges = _half_turn_2d()
    canonical = RotationalFlow(p, e0, q, e1).angles  # no edges: "auto" is the plain logarithm
    np.testing.assert_allclose(canonical, so2.angle_from_matrix(e1), rtol=0, atol=1e-15)
    np.testing.assert_array_equal(RotationalFlow(p, e0, q, e1, axis_sign="canonical", edges=edges).angles, canonical)
    consistent = RotationalFlow(p, e0, q, e1, axis_sign="consistent", edges=edges).angles
    assert np.all(consistent > 0) and np.any(canonical < 0)  # one direction for the whole group
    np.testing.assert_array_equal(RotationalFlow(p, e0, q, e1, edges=edges).angles, consistent)  # "auto" with edges
    with pytest.raises(ValueError, match="axis_sign='consistent' needs edges"):
        RotationalFlow(p, e0, q, e1, axis_sign="consistent")
    with pytest.raises(ValueError, match="axis_sign: expected one of"):
        RotationalFlow(p, e0, q, e1, axis_sign="both")
    with pytest.raises(ValueError, match=r"edges: vertex indices must lie in \[0, 20\)"):
        RotationalFlow(p, e0, q, e1, axis_sign="consistent", edges=[[0, 1], [5, 20]])
    with pytest.raises(ValueError, match=r"edges: vertex indices must lie in \[0, 20\)"):
        RotationalFlow(p, e0, q, e1, axis_sign="consistent", edges=[[-1, 1]])


def test_project_applies_to_both_frame_arrays_and_checks_name_each():
    rng = np.random.default_rng(4)
    p, q = rng.normal(size=(6, 3)), rng.normal(size=(6, 3))
    r0 = so3.matrix_from_axis_angle(np.tile([0.0, 0.0, 1.0], (6, 1)), rng.uniform(0, 3, 6))
    r1 = so3.matrix_from_axis_angle(np.tile([0.6, 0.8, 0.0], (6, 1)), rng.uniform(0, 3, 6))
    noisy1 = r1 + 1e-3 * rng.normal(size=r1.shape)
    with pytest.raises(ValueError, match="frames1: frame at index 0 is not orthonormal"):
        RotationalFlow(p, r0, q, noisy1)
    f = RotationalFlow(p, r0, q, noisy1, project=True)
    np.testing.assert_allclose(f.frames(1.0), so3.nearest_rotation(noisy1), atol=1e-12)
    reflected = r1.copy()
    reflected[3, :, 0] *= -1
    with pytest.raises(ValueError, match="frames1: frame at index 3 has determinant"):
        RotationalFlow(p, r0, q, reflected)  # frames0 fine, frames1 not: the check reads frames1's figures


def test_float32_positions_and_chunks_and_out_checks():
    p, e0, q, e1, _ = _half_turn_2d()
    f = RotationalFlow(p, e0, q, e1)
    t = np.linspace(0, 1, 5)
    got = f.positions(t, dtype=np.float32)
    assert got.dtype == np.float32 and np.array_equal(got, f.positions(t).astype(np.float32))
    assert f.positions(t, dtype=np.float64).dtype == np.float64
    for chunk in (0, -3):
        with pytest.raises(ValueError, match="chunk: expected a positive number of times"):
            next(f.iter_positions(t, chunk))
    with pytest.raises(ValueError, match="out: expected a C-contiguous, writeable float64 array of shape"):
        f.positions(t, out=np.empty((4, 20, 2)))
    ro = np.empty((5, 20, 2))
    ro.flags.writeable = False
    with pytest.raises(ValueError, match="got a read-only array"):
        f.positions(t, out=ro)


def test_even_steps_and_chunks_by_hand():
    """The times helper every flow reads: which times are evenly spaced (the kernels then advance sin
    and cos by the step; under the numpy backend the step is unused, so it is tested directly)."""
    from rotflow._times import check_chunk, step_of

    assert step_of(np.linspace(0.0, 1.0, 5)) == 0.25
    assert step_of(np.linspace(1.0, 0.0, 5)) == -0.25
    assert step_of(np.linspace(2.0, 3.0, 100001)) == pytest.approx(1e-5, rel=1e-12)  # long: still even
    assert step_of(np.array([0.0, 0.5, 1.0])) == 0.5  # three times are enough
    assert step_of(np.array([0.0, 1.0])) is None  # two are not a sequence
    assert step_of(np.array([0.0, 0.1, 0.2, 0.3005])) is None  # nearly even is not even
    assert step_of(np.array([0.0, 0.2, 0.1, 0.3])) is None  # the ends alone do not decide
    assert step_of(np.array([0.4, 0.4, 0.4])) is None  # no step
    assert step_of(np.array([0.0, 0.5 + 1e-13, 1.0])) == 0.5  # rounding of the times' size is even
    assert step_of(np.array([0.0, 0.5 + 1e-10, 1.0])) is None
    assert check_chunk(1) == 1 and check_chunk(np.int64(7)) == 7
    for bad in (0, -1, True, 2.5, "3"):
        with pytest.raises(ValueError, match="chunk: expected a positive number of times"):
            check_chunk(bad)


def test_aligned_chunks_and_two_keys_and_folds_at_any_scale():
    from rotflow import shapes

    p = shapes.ellipse(12)
    f = AlignedFlow(p, np.eye(2), so2.rotate(0.4, p) + 2.0, so2.matrix_from_angle(0.4), align="rigid")
    with pytest.raises(ValueError, match="chunk: expected a positive number of times"):
        next(f.iter_positions([0.1, 0.2], 0))
    # two keys are a plain flow between them, on [0, 1]
    two = KeyframeFlow([p, 2.0 * p], [np.eye(2)] * 2, [0.0, 1.0])
    np.testing.assert_allclose(two.positions(0.25), 1.25 * p, atol=1e-12)
    # a triangle collapsing to area ratio 1e-10 (below Tolerances.collapse: folded) or 1e-8 (not),
    # the same at every scale: the threshold is relative to the element's size at t = 0
    tri = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
    for scale in (1e-3, 1.0, 1e3):
        for ratio, folded in ((1e-10, True), (1e-8, False)):
            flat = tri * [1.0, ratio]
            g = StraightFlow(scale * tri, np.eye(2), scale * flat, np.eye(2))
            assert bool(metrics.folds(g, [1.0], [[0, 1, 2]])[0, 0]) is folded, (scale, ratio)


def test_summarize_of_a_shape_without_area_and_of_a_doubled_approach():
    line = np.c_[np.linspace(0.0, 1.0, 5), np.zeros(5)]  # a closed polyline of zero area at both ends
    f = StraightFlow(line, np.eye(2), 2.0 * line, np.eye(2))
    assert np.isnan(metrics.summarize(f, np.linspace(0, 1, 3))["size_dev"])
    # summarize's closest is the approach on the way relative to the nearer end (here not 1: the ratio
    # must be formed, not the product)
    a = np.array([[0.0, 0.0], [4.0, 0.0], [4.0, 4.0], [0.0, 4.0]])
    b = 0.5 * a[[2, 3, 0, 1]]  # a half turn and half the size: straight lines pass near the centre
    got = metrics.summarize(StraightFlow(a, np.eye(2), b, np.eye(2)), np.linspace(0, 1, 5))["closest"]
    c = metrics.closest_approach(StraightFlow(a, np.eye(2), b, np.eye(2)), np.linspace(0, 1, 5))
    assert got == pytest.approx(c.min() / min(c[0], c[-1]), rel=1e-12) and c[0] != 1.0


def test_lines_no_selection_ran_before():
    """Covered for the first time: key-frame flows at no times and as f(t); a prealigned flow
    projecting its frames1; the relative rotations, the 2D axes and a float t written into out."""
    from rotflow import shapes

    a = shapes.ellipse(8)
    kf = KeyframeFlow([a, a + 1.0, a + 3.0], [np.eye(2)] * 3, [0.0, 0.5, 1.0])
    assert kf.positions([]).shape == (0, 8, 2) and kf.frames([]).shape == (0, 8, 2, 2)
    pos, fr = kf(0.75)
    np.testing.assert_array_equal(pos, kf.positions(0.75))
    np.testing.assert_array_equal(fr, kf.frames(0.75))
    rng = np.random.default_rng(9)
    p = rng.normal(size=(6, 3))
    r1 = so3.matrix_from_axis_angle(np.tile([0.0, 0.6, 0.8], (6, 1)), rng.uniform(0, 3, 6))
    noisy = r1 + 1e-3 * rng.normal(size=r1.shape)
    al = AlignedFlow(p, np.eye(3), p @ r1[0].T, noisy, align="rigid", project=True)
    np.testing.assert_allclose(al.frames(1.0), so3.nearest_rotation(noisy), atol=1e-12)
    f2 = RotationalFlow(a, np.eye(2), a + 1.0, so2.matrix_from_angle(np.linspace(0.1, 0.8, 8)))
    np.testing.assert_allclose(f2.relative_rotations, so2.matrix_from_angle(np.linspace(0.1, 0.8, 8)), atol=1e-15)
    np.testing.assert_array_equal(f2.axes, np.tile([0.0, 0.0, 1.0], (8, 1)))
    one = np.empty((8, 2))
    assert f2.positions(0.3, out=one) is not None
    np.testing.assert_array_equal(one, f2.positions(0.3))
    from rotflow._times import step_of

    late = np.linspace(1000.0, 1001.0, 101)
    late[50] += 1e-11  # 1e-14 of the times' size: rounding there, although 1e-9 of the step
    assert step_of(late) == pytest.approx(0.01, rel=1e-9)  # the tolerance scales with |t|
    late[50] += 1e-8
    assert step_of(late) is None


def test_spoke_geodesic_of_parallel_and_opposite_directions():
    """Parallel (angle 0) and opposite (angle pi) spokes have no cross product: the axis is then a unit
    vector perpendicular to u0, and turning u0 by the angle about it reaches u1."""
    from rotflow.medial.flow import vector_geodesic

    u0 = np.array([[0.0, 0.6, 0.8], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.6, 0.0, 0.8]])
    u1 = np.array([[0.0, 0.6, 0.8], [-1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [-0.6, 0.0, -0.8]])
    axis, angle = vector_geodesic(u0, u1)
    np.testing.assert_allclose(angle, [0.0, np.pi, np.pi / 2, np.pi], atol=1e-15)
    np.testing.assert_allclose(np.linalg.norm(axis, axis=1), 1.0, atol=1e-15)
    np.testing.assert_allclose(np.sum(axis * u0, axis=1), 0.0, atol=1e-15)
    np.testing.assert_allclose(so3.rotate_about_axis(axis, angle, u0), u1, atol=1e-15)
    axis, angle = vector_geodesic(u0[:2], u1[:2])  # only parallel and opposite ones
    np.testing.assert_allclose(np.linalg.norm(axis, axis=1), 1.0, atol=1e-15)
    np.testing.assert_allclose(so3.rotate_about_axis(axis, angle, u0[:2]), u1[:2], atol=1e-15)


def test_rotation_helpers_compute_in_float64_from_float32_input():
    """float32 input (read from files) is computed in float64, as every array rotflow returns is."""
    v = np.array([[0.3, -1.2], [2.0, 0.7]], dtype=np.float32)
    a = np.array([0.4, -2.0], dtype=np.float32)
    assert so2.perp(v).dtype == np.float64 and so2.rotate(a, v).dtype == np.float64
    np.testing.assert_allclose(so2.rotate(a, v), so2.rotate(a.astype(float), v.astype(float)), rtol=0, atol=0)
    e32 = so2.matrix_from_angle(a).astype(np.float32)
    assert so2.relative_angle(e32, e32[::-1]).dtype == np.float64
    axis = np.array([[0.0, 0.6, 0.8], [1.0, 0.0, 0.0]], dtype=np.float32)
    w = np.array([[1.0, 2.0, 3.0], [0.5, -1.0, 0.25]], dtype=np.float32)
    for got in (so3.matrix_from_axis_angle(axis, a), so3.rotate_about_axis(axis, a, w)):
        assert got.dtype == np.float64
    np.testing.assert_array_equal(so3.rotate_about_axis(axis, a, w), so3.rotate_about_axis(axis.astype(float), a.astype(float), w.astype(float)))
