"""The 2D rotational flow (paper section 2.1): eq. 1-4, resumption, Theorems 1 and 3."""

import numpy as np
import pytest
from hypothesis import assume, given, strategies as st
from hypothesis.extra import numpy as hnp

from rotflow import RotationalFlow, StraightFlow, so2
from rotflow.fit import fit_similarity
from rotflow.metrics import procrustes_residual
from conftest import angle, coord, points

TIMES = np.linspace(0.0, 1.0, 11)


def point_flow(x0, th0, x1, th1):
    return RotationalFlow([x0], so2.matrix_from_angle([th0]), [x1], so2.matrix_from_angle([th1]))


def test_hand_value_quarter_turn():
    # x0 = (2, 0) -> x1 = (0, 2), frames turn by +90 degrees: centre (0, 0) (eq. 1), radius 2.
    f = point_flow([2.0, 0.0], 0.0, [0.0, 2.0], np.pi / 2)
    np.testing.assert_allclose(f.centers, [[0.0, 0.0]], atol=1e-15)
    assert f.angles[0] == pytest.approx(np.pi / 2, abs=1e-15)
    np.testing.assert_allclose(f.positions(1 / 3), [[2 * np.cos(np.pi / 6), 2 * np.sin(np.pi / 6)]], atol=1e-15)
    np.testing.assert_allclose(f.frames(1 / 3)[0], so2.matrix_from_angle(np.pi / 6), atol=1e-15)


def test_hand_value_centre_eq1():
    # theta = 60 degrees between (0,0) and (1,0): c = xbar + cot(30 deg)/2 * (0, 1)
    f = point_flow([0.0, 0.0], 0.3, [1.0, 0.0], 0.3 + np.pi / 3)
    np.testing.assert_allclose(f.centers, [[0.5, np.sqrt(3) / 2]], atol=1e-15)


def test_negative_angle_turns_clockwise():
    f = point_flow([2.0, 0.0], 0.0, [0.0, -2.0], -np.pi / 2)
    assert f.angles[0] == pytest.approx(-np.pi / 2)
    np.testing.assert_allclose(f.positions(0.5), [[np.sqrt(2), -np.sqrt(2)]], atol=1e-15)


@given(points(1, 10), points(1, 10), st.data())
def test_endpoints_exact_and_radius_constant(p0, p1, data):
    n = min(len(p0), len(p1))
    p0, p1 = p0[:n], p1[:n]
    th0 = data.draw(hnp.arrays(np.float64, (n,), elements=angle))
    th1 = data.draw(hnp.arrays(np.float64, (n,), elements=angle))
    f = RotationalFlow(p0, so2.matrix_from_angle(th0), p1, so2.matrix_from_angle(th1))
    np.testing.assert_array_equal(f.positions(0.0), p0)
    np.testing.assert_array_equal(f.positions(1.0), p1)
    np.testing.assert_array_equal(f.frames(1.0), so2.matrix_from_angle(th1))
    # just inside the ends the path meets them continuously
    scale = 1 + np.abs(p0).max() + np.abs(p1).max()
    np.testing.assert_allclose(f.positions(1 - 1e-13), p1, atol=1e-11 * scale)
    np.testing.assert_allclose(f.positions(1e-13), p0, atol=1e-11 * scale)
    # every point stays on its circle (eq. 2) where the centre is finite
    ok = np.abs(f.angles) > 1e-3
    c = f.centers[ok]
    r0 = np.linalg.norm(p0[ok] - c, axis=-1)
    rt = np.linalg.norm(f.positions(TIMES)[:, ok] - c, axis=-1)
    np.testing.assert_allclose(rt, np.broadcast_to(r0, rt.shape), rtol=1e-9, atol=1e-9 * scale)


@given(points(1, 8), points(1, 8), st.data())
def test_path_matches_eq2_centre_form(p0, p1, data):
    n = min(len(p0), len(p1))
    p0, p1 = p0[:n], p1[:n]
    th = data.draw(hnp.arrays(np.float64, (n,), elements=st.floats(0.05, np.pi).map(lambda a: a * data.draw(st.sampled_from([-1, 1])))))
    th = np.where(th <= -np.pi, np.pi, th)
    f = RotationalFlow(p0, np.eye(2), p1, so2.matrix_from_angle(th))
    # eq. (1) and (2) directly
    xbar, dx = 0.5 * (p0 + p1), p1 - p0
    c = xbar + (np.cos(th / 2) / (2 * np.sin(th / 2)))[:, None] * so2.perp(dx)
    np.testing.assert_allclose(f.centers, c, atol=1e-9)
    for t in (0.25, 0.5, 0.8, 1.7, -0.4):  # extrapolation continues on the circle
        expected = c + so2.rotate(t * th, p0 - c)
        np.testing.assert_allclose(f.positions(t), expected, atol=1e-9)


def test_angle_zero_is_straight_line_exactly():
    p0 = np.array([[0.0, 0.0], [1.0, 2.0]])
    p1 = np.array([[3.0, 1.0], [-1.0, 5.0]])
    e = so2.matrix_from_angle([0.4, -1.0])
    f = RotationalFlow(p0, e, p1, e)
    np.testing.assert_array_equal(f.angles, [0.0, 0.0])
    straight = StraightFlow(p0, e, p1, e).positions(TIMES)
    np.testing.assert_allclose(f.positions(TIMES), straight, rtol=0, atol=1e-15)
    assert np.isnan(f.centers).all()  # the centre is at infinity (documented)


@pytest.mark.parametrize("theta", [1e-8, -1e-8, 1e-9, 1e-13])
def test_small_angle_continuous_through_zero(theta):
    # The exact arc deviates from the chord by its sagitta, theta t (1 - t) / 2 |dx| to first order;
    # the implementation must give that (no blow-up, no cancellation), so the straight line is the
    # continuous limit. (At theta = 1e-9 the deviation is itself 1.25e-10 |dx|: a result within
    # 1e-12 of the straight line there would be wrong.)
    p0, p1 = np.array([[1.0, -2.0]]), np.array([[4.0, 2.0]])
    f = RotationalFlow(p0, np.eye(2), p1, so2.matrix_from_angle([theta]))
    dx = p1 - p0
    x = f.positions(TIMES)
    first_order = p0 + TIMES[:, None, None] * dx + (theta / 2 * TIMES * (TIMES - 1))[:, None, None] * so2.perp(dx)
    np.testing.assert_allclose(x, first_order, rtol=0, atol=theta**2 * 10 + 1e-15 * 5)
    dev = np.abs(x - (p0 + TIMES[:, None, None] * dx)).max() / np.linalg.norm(dx)
    assert dev <= abs(theta) / 8 * (1 + 1e-6)
    if abs(theta) <= 1e-13:
        assert dev < 1e-12


@pytest.mark.parametrize("delta", [0.0, 1e-8])
def test_half_turn(delta):
    # theta = pi (exactly, and 1e-8 below): the centre is the midpoint and the path a half circle.
    p0, p1 = np.array([[0.0, 0.0]]), np.array([[2.0, 0.0]])
    f = RotationalFlow(p0, np.eye(2), p1, so2.matrix_from_angle([np.pi - delta]))
    assert f.angles[0] == pytest.approx(np.pi - delta, abs=1e-15)
    np.testing.assert_allclose(f.centers, [[1.0, delta / 2]], atol=1e-12)
    # counter-clockwise from (0,0) to (2,0) about (1,0) passes through (1, -1)
    np.testing.assert_allclose(f.positions(0.5), [[1.0, -1.0 + delta / 2]], atol=1e-8)
    np.testing.assert_array_equal(f.positions(1.0), p1)


def test_minus_pi_frames_turn_counter_clockwise():
    # A frame given at -pi is the same rotation as +pi: theta is +pi by convention.
    f = point_flow([0.0, 0.0], 0.0, [2.0, 0.0], -np.pi)
    assert f.angles[0] == np.pi
    assert f.positions(0.5)[0, 1] == pytest.approx(-1.0)


@pytest.mark.parametrize("gap", [0.0, 1e-8])
def test_coincident_points(gap):
    # The point stays (within the gap), the frame turns.
    p0 = np.array([[1.0, 1.0]])
    p1 = p0 + [gap, 0.0]
    f = RotationalFlow(p0, np.eye(2), p1, so2.matrix_from_angle([2.0]))
    x = f.positions(TIMES)
    assert np.abs(x - p0).max() <= gap * 1.01 + 1e-16
    np.testing.assert_allclose(f.frames(0.5)[0], so2.matrix_from_angle(1.0), atol=1e-15)
    if gap == 0:
        np.testing.assert_array_equal(x[:, 0], np.broadcast_to(p0[0], (len(TIMES), 2)))
        np.testing.assert_array_equal(f.centers, p0)


similarity_params = st.tuples(
    st.floats(-np.pi + 0.05, np.pi - 0.05).filter(lambda a: abs(a) > 0.05),  # rotation phi
    st.floats(0.3, 3.0),  # scale sigma
    coord,
    coord,
)


@given(points(2, 10), similarity_params, st.data())
def test_similarity_invariance_eq4(p0, params, data):
    phi, sigma, tx, ty = params
    n = len(p0)
    p1 = p0 + data.draw(hnp.arrays(np.float64, (n, 2), elements=st.floats(-3, 3)))
    th0 = data.draw(hnp.arrays(np.float64, (n,), elements=angle))
    th1 = data.draw(hnp.arrays(np.float64, (n,), elements=angle))
    e0, e1 = so2.matrix_from_angle(th0), so2.matrix_from_angle(th1)
    r = so2.matrix_from_angle(phi)
    f = RotationalFlow(p0, e0, p1, e1)
    g = RotationalFlow(sigma * p0 @ r.T + [tx, ty], r @ e0, sigma * p1 @ r.T + [tx, ty], r @ e1)
    np.testing.assert_allclose(g.positions(TIMES), sigma * f.positions(TIMES) @ r.T + [tx, ty], atol=1e-9)
    np.testing.assert_allclose(g.frames(TIMES), r @ f.frames(TIMES), atol=1e-9)


@given(points(1, 8), st.data(), st.floats(0.05, 0.95), st.floats(0.0, 1.0))
def test_resumption(p0, data, t, s):
    n = len(p0)
    p1 = p0 + data.draw(hnp.arrays(np.float64, (n, 2), elements=st.floats(-5, 5)))
    th1 = data.draw(hnp.arrays(np.float64, (n,), elements=st.floats(-3.0, 3.0)))
    f = RotationalFlow(p0, np.eye(2), p1, so2.matrix_from_angle(th1))
    g = RotationalFlow(f.positions(t), f.frames(t), p1, so2.matrix_from_angle(th1))
    np.testing.assert_allclose(g.positions(s), f.positions(t + s * (1 - t)), atol=1e-9)
    np.testing.assert_allclose(g.frames(s), f.frames(t + s * (1 - t)), atol=1e-9)
    np.testing.assert_allclose(g.centers[np.abs(th1) > 1e-3], f.centers[np.abs(th1) > 1e-3], atol=1e-8)


def similar_pair(p0, th0, phi, sigma, tx, ty):
    r = so2.matrix_from_angle(phi)
    p1 = sigma * p0 @ r.T + [tx, ty]
    e0 = so2.matrix_from_angle(th0)
    return RotationalFlow(p0, e0, p1, r @ e0), p1


@given(points(3, 10), similarity_params, st.data())
def test_theorem1_centres_similar_eq5_eq6_eq7(p0, params, data):
    phi, sigma, tx, ty = params
    spread = np.linalg.norm(p0 - p0.mean(0), axis=1).max()
    assume(spread > 1e-2)
    th0 = data.draw(hnp.arrays(np.float64, (len(p0),), elements=angle))
    f, _ = similar_pair(p0, th0, phi, sigma, tx, ty)
    c = f.centers
    # eq. (7), linear part (for any sigma: sigma' < 0 when sigma < 1): c_i = sigma' R_{phi'} x_i + const.
    # The constant term printed in eq. (7) does not hold (at sigma = 1 it drops the cot term that a
    # rigid motion's fixed point needs); the correct constant, from eq. (1), is (I + cot(phi/2) J) tau / 2,
    # the fixed point of x -> R x + tau when sigma = 1.
    sp = (sigma - 1) / (2 * np.sin(phi / 2))
    lin = sp * p0 @ so2.matrix_from_angle((np.pi + phi) / 2).T
    cot = 1 / np.tan(phi / 2)
    const = 0.5 * np.array([tx - cot * ty, ty + cot * tx])
    np.testing.assert_allclose(c, lin + const, atol=1e-9 * (1 + abs(sp) + abs(cot)) * (1 + np.abs(p0).max() + abs(tx) + abs(ty)))
    # eq. (5): squared distance ratio
    i, j = np.triu_indices(len(p0), 1)
    dx = np.linalg.norm(p0[i] - p0[j], axis=1)
    keep = dx > 1e-3
    ratio = np.linalg.norm(c[i] - c[j], axis=1)[keep] ** 2 / dx[keep] ** 2
    np.testing.assert_allclose(ratio, (sigma - 1) ** 2 / (4 * np.sin(phi / 2) ** 2), rtol=1e-8, atol=1e-9)
    # eq. (6): the centre differences are the point differences turned by (pi + phi)/2 when
    # sigma' > 0 (as printed: sigma > 1 with phi > 0); a negative sigma' adds a half turn.
    if abs(sigma - 1) > 1e-3:
        d0 = (p0[i] - p0[j])[keep]
        dc = (c[i] - c[j])[keep]
        ang = so2.wrap_angle(np.arctan2(dc[:, 1], dc[:, 0]) - np.arctan2(d0[:, 1], d0[:, 0]))
        expected = (np.pi + phi) / 2 + (0.0 if sp > 0 else np.pi)
        assert np.abs(so2.wrap_angle(ang - expected)).max() < 1e-7


def eq8(t, phi, sigma):
    s2 = np.sin(phi / 2)
    return 1 + (sigma - 1) ** 2 / (2 * s2**2) - (sigma - 1) / s2 * (
        np.sin(phi / 2 - t * phi) - s2 + (sigma - 1) / (2 * s2) * np.cos(t * phi)
    )


@given(points(3, 10), similarity_params, st.data())
def test_theorem3_similar_at_every_t_with_scale_eq8(p0, params, data):
    phi, sigma, tx, ty = params
    assume(np.linalg.svd(p0 - p0.mean(0), compute_uv=False)[-1] > 0.1)  # a real 2D shape
    th0 = data.draw(hnp.arrays(np.float64, (len(p0),), elements=angle))
    f, _ = similar_pair(p0, th0, phi, sigma, tx, ty)
    t = np.linspace(0, 1, 21)
    x = f.positions(t)
    assert procrustes_residual(p0[None], x).max() < 1e-9
    scale2 = fit_similarity(p0[None], x).scale ** 2
    np.testing.assert_allclose(scale2, eq8(t, phi, sigma), rtol=1e-9)
    # monotone in t (strictly, away from sigma = 1)
    step = np.diff(scale2)
    if sigma > 1 + 1e-3:
        assert np.all(step > 0)
    elif sigma < 1 - 1e-3:
        assert np.all(step < 0)


@given(points(3, 10), st.floats(-3.0, 3.0), coord, coord, st.data())
def test_congruent_keeps_size_and_shape(p0, phi, tx, ty, data):
    th0 = data.draw(hnp.arrays(np.float64, (len(p0),), elements=angle))
    f, _ = similar_pair(p0, th0, phi, 1.0, tx, ty)
    x = f.positions(TIMES)
    i, j = np.triu_indices(len(p0), 1)
    d0 = np.linalg.norm(p0[i] - p0[j], axis=1)
    dt = np.linalg.norm(x[:, i] - x[:, j], axis=-1)
    np.testing.assert_allclose(dt, np.broadcast_to(d0, dt.shape), atol=1e-9 * (1 + d0.max()))


@given(points(1, 8), st.data())
def test_batch_equals_loop(p0, data):
    n = len(p0)
    p1 = data.draw(hnp.arrays(np.float64, (n, 2), elements=coord))
    th0 = data.draw(hnp.arrays(np.float64, (n,), elements=angle))
    th1 = data.draw(hnp.arrays(np.float64, (n,), elements=angle))
    f = RotationalFlow(p0, so2.matrix_from_angle(th0), p1, so2.matrix_from_angle(th1))
    xs, es = f.positions(TIMES), f.frames(TIMES)
    assert xs.shape == (len(TIMES), n, 2) and es.shape == (len(TIMES), n, 2, 2)
    for i in range(n):
        single = RotationalFlow(p0[i], so2.matrix_from_angle(th0[i]), p1[i], so2.matrix_from_angle(th1[i]))
        assert single.positions(0.3).shape == (2,)
        for k, t in enumerate(TIMES):
            np.testing.assert_allclose(single.positions(t), xs[k, i], rtol=0, atol=1e-12)
            np.testing.assert_allclose(single.frames(t), es[k, i], rtol=0, atol=1e-12)


def test_leading_batch_dimensions():
    rng = np.random.default_rng(1)
    p0, p1 = rng.normal(size=(3, 4, 2)), rng.normal(size=(3, 4, 2))
    e1 = so2.matrix_from_angle(rng.uniform(-3, 3, (3, 4)))
    f = RotationalFlow(p0, np.eye(2), p1, e1)
    flat = RotationalFlow(p0.reshape(12, 2), np.eye(2), p1.reshape(12, 2), e1.reshape(12, 2, 2))
    assert f.positions(TIMES).shape == (11, 3, 4, 2)
    np.testing.assert_array_equal(f.positions(TIMES).reshape(11, 12, 2), flat.positions(TIMES))
    assert f.frames(0.5).shape == (3, 4, 2, 2)
    assert f.angles.shape == (3, 4) and f.centers.shape == (3, 4, 2)


def test_straight_flow_moves_on_chord_with_geodesic_frames():
    f = StraightFlow([[0.0, 0.0]], np.eye(2), [[2.0, 4.0]], so2.matrix_from_angle([1.0]))
    np.testing.assert_allclose(f.positions(0.25), [[0.5, 1.0]])
    np.testing.assert_allclose(f.frames(0.25)[0], so2.matrix_from_angle(0.25), atol=1e-15)


def test_consistent_turning_2d_closed_curve_half_turn():
    from rotflow.neighbours import polyline_edges
    from rotflow.metrics import procrustes_residual
    from rotflow import shapes

    p = shapes.ellipse(60)
    rng = np.random.default_rng(4)
    th = np.pi + rng.normal(scale=0.02, size=60)  # about a half turn, some just past it
    e1 = so2.matrix_from_angle(th)
    p1 = so2.rotate(np.pi, p) + [3.0, 0.0]
    canonical = RotationalFlow(p, np.eye(2), p1, e1)
    consistent = RotationalFlow(p, np.eye(2), p1, e1, axis_sign="consistent", edges=polyline_edges(60, closed=True))
    assert (canonical.angles > 0).any() and (canonical.angles < 0).any()
    assert (consistent.angles > 0).all() or (consistent.angles < 0).all()
    np.testing.assert_allclose(so2.matrix_from_angle(consistent.angles), so2.matrix_from_angle(canonical.angles), atol=1e-12)
    assert procrustes_residual(p, consistent.positions(0.5)) < 0.1 * procrustes_residual(p, canonical.positions(0.5))
