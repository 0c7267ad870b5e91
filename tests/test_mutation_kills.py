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
