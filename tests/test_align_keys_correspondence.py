import numpy as np
import pytest
from hypothesis import given, strategies as st

from rotflow import AlignedFlow, KeyframeFlow, RotationalFlow, StraightFlow, curve_frames, flow_between, shapes, so2, so3
from rotflow.correspondence import best_cyclic_shift, resample_closed
from rotflow.metrics import procrustes_residual

T = np.linspace(0, 1, 11)


@pytest.mark.parametrize("align", ["none", "translate", "rigid", "similarity"])
def test_aligned_flow_ends_are_the_users_shapes(align):
    p0 = shapes.bend(shapes.ellipse(40), 0.3)
    p1 = shapes.similarity_2d(shapes.bend(shapes.ellipse(40, 2.3, 0.8), -0.2), angle=2.0, scale=1.7, translation=(4, -2))
    e0, e1 = curve_frames(p0, closed=True), curve_frames(p1, closed=True)
    f = AlignedFlow(p0, e0, p1, e1, align=align)
    np.testing.assert_array_equal(f.positions(0.0), p0)
    np.testing.assert_array_equal(f.positions(1.0), p1)
    np.testing.assert_array_equal(f.frames(1.0), e1)
    x = f.positions(T)
    np.testing.assert_allclose(x[1], f.positions(0.1), atol=1e-12)
    # continuous at the ends (the snap only removes rounding)
    np.testing.assert_allclose(f.positions(1 - 1e-12), p1, atol=1e-9)


@given(st.floats(-3, 3), st.floats(0.5, 2.0), st.floats(-5, 5), st.floats(-5, 5))
def test_similarity_alignment_of_similar_shapes_is_similar_throughout(phi, sigma, tx, ty):
    p0 = shapes.bladder(30)
    p1 = shapes.similarity_2d(p0, angle=phi, scale=sigma, translation=(tx, ty))
    f = AlignedFlow(p0, curve_frames(p0, closed=True), p1, curve_frames(p1, closed=True), align="similarity")
    # aligned target equals the reference: the inner flow is the identity, all motion is global
    assert procrustes_residual(p0[None], f.positions(T)).max() < 1e-9
    scale = np.linalg.norm(f.positions(T) - f.positions(T).mean(1, keepdims=True), axis=(1, 2))
    np.testing.assert_allclose(scale / scale[0], sigma**T, rtol=1e-9)  # geometric scale


def test_translate_alignment_moves_centroid_linearly():
    p0 = shapes.ellipse(20)
    p1 = shapes.bend(shapes.ellipse(20), 0.5) + [10.0, 3.0]
    f = AlignedFlow(p0, np.eye(2), p1, np.eye(2), align="translate")
    c = f.positions(T).mean(axis=1)
    np.testing.assert_allclose(c, p0.mean(0) + T[:, None] * (p1.mean(0) - p0.mean(0)), atol=1e-12)


def test_rigid_alignment_3d():
    p0, faces = shapes.ellipsoid((2, 1, 0.6), 2)
    p1 = shapes.bend(p0, 0.3, axis=0, up=2)
    r = so3.matrix_from_axis_angle([0, 1, 0], 2.0)
    p1 = p1 @ r.T + [0, 0, 5]
    f = flow_between(p0, p1, faces=faces, align="rigid")
    np.testing.assert_array_equal(f.positions(1.0), p1)
    np.testing.assert_allclose(f.frames(0.5) @ np.swapaxes(f.frames(0.0), 1, 2), f.frames(0.5), atol=1e-12)


def test_keyframe_flow_passes_through_keys():
    a = shapes.bend(shapes.ellipse(40), 0.4)
    b = shapes.bend(shapes.ellipse(40), -0.4)
    k = shapes.ellipse(40)
    fr = [curve_frames(x, closed=True) for x in (a, k, b)]
    f = KeyframeFlow([a, k, b], fr, [0.0, 0.5, 1.0])
    np.testing.assert_array_equal(f.positions(0.5), k)
    np.testing.assert_array_equal(f.positions(1.0), b)
    # each piece is an ordinary flow on its own interval
    piece = RotationalFlow(k, fr[1], b, fr[2])
    np.testing.assert_allclose(f.positions(0.75), piece.positions(0.5), atol=1e-14)
    np.testing.assert_allclose(f.positions([0.25, 0.75]), np.stack([f.positions(0.25), f.positions(0.75)]))
    g = flow_between(a, b, keys=[(k, 0.5)], align="translate")
    np.testing.assert_allclose(g.positions(0.5), k, atol=1e-12)


def test_keyframe_validation():
    a = shapes.ellipse(8)
    with pytest.raises(ValueError, match="strictly increasing"):
        KeyframeFlow([a, a, a], [np.eye(2)] * 3, [0.0, 0.7, 0.5])
    with pytest.raises(ValueError, match="same length"):
        KeyframeFlow([a, a], [np.eye(2)], [0.0, 1.0])


def test_resample_closed_even_arclength():
    p = shapes.ellipse(500, 3, 1)
    q = resample_closed(p, 64)
    seg = np.linalg.norm(np.diff(np.vstack([q, q[:1]]), axis=0), axis=1)
    assert seg.std() / seg.mean() < 1e-2
    np.testing.assert_array_equal(q[0], p[0])


@given(st.integers(0, 49), st.booleans(), st.floats(-3, 3))
def test_best_cyclic_shift_recovers_shift_and_direction(shift, rev, phi):
    a = shapes.bladder(50)
    b = so2.rotate(phi, np.roll(a, -shift, axis=0)) + 2.0
    if rev:
        b = b[::-1]
    order, res = best_cyclic_shift(a, b)
    np.testing.assert_allclose(b[order], so2.rotate(phi, a) + 2.0, atol=1e-9)
    assert res < 1e-9


def test_repaired_correspondence_makes_congruent_flow_rigid():
    # Fig. 4, last pane: with a corrupted correspondence the flow deforms; repaired, it is rigid.
    a = shapes.ellipse(60, 2, 1)
    b = shapes.similarity_2d(a, angle=1.2, translation=(3, 1))
    bad = np.roll(b, 9, axis=0)
    order, _ = best_cyclic_shift(a, bad, allow_reverse=False)
    fixed = flow_between(a, bad[order])
    broken = flow_between(a, bad)
    assert procrustes_residual(a[None], fixed.positions(T)).max() < 1e-9
    assert procrustes_residual(a[None], broken.positions(T)).max() > 1e-2


def test_straight_flow_through_flow_between():
    p0 = shapes.ellipse(10)
    f = flow_between(p0, p0 + 1.0, method="straight")
    assert isinstance(f, StraightFlow)
    np.testing.assert_allclose(f.positions(0.5), p0 + 0.5)


def test_similarity_apply_broadcasts_a_batch_of_translations_over_one_rotation():
    """Similarity.apply adds the translation in place where the product has the whole shape, and broadcasts
    where the translation's batch is larger (one rotation, a translation per member)."""
    from rotflow.fit import Similarity

    pts = np.array([[0.0, 0.0], [1.0, 1.0]])
    s = Similarity(np.array(1.0), np.eye(2), np.array([[1.0, 0.0], [0.0, 2.0]]))
    np.testing.assert_array_equal(s.apply(pts), [pts + [1.0, 0.0], pts + [0.0, 2.0]])
    one = Similarity(np.array(2.0), so2.matrix_from_angle(np.pi / 2), np.array([1.0, 0.0]))
    np.testing.assert_allclose(one.apply(pts), [[1.0, 0.0], [-1.0, 2.0]], atol=1e-15)
