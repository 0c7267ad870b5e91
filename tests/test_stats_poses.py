"""The exponential barycentre of poses (rotflow.stats): its equation, its invariances, an independent oracle."""

import numpy as np
import pytest
from hypothesis import given, strategies as st
from hypothesis.extra import numpy as hnp
from scipy.spatial.transform import RigidTransform, Rotation

from rotflow import RotationalFlow, so2
from rotflow.stats import UniquenessWarning, barycentre_residual, frechet_mean
from rotflow import se
from conftest import coord


def cohort(seed, k, n, d, spread=0.4):
    """k members of n oriented points: frames scattered by ``spread`` radians about a base frame."""
    rng = np.random.default_rng(seed)
    x = rng.normal(size=(k, n, d)) * 3.0
    if d == 2:
        base = rng.uniform(-np.pi, np.pi, n)
        e = so2.matrix_from_angle(base + spread * rng.uniform(-1, 1, (k, n)))
    else:
        base = Rotation.random(n, rng=rng)
        e = np.stack([(Rotation.from_rotvec(spread / 2 * rng.uniform(-1, 1, (n, 3))) * base).as_matrix() for _ in range(k)])
    return x, e


def scipy_mean(x, e, w):
    """An independent fixed point for one point's poses with scipy's RigidTransform exp/log (3D)."""
    g = RigidTransform.from_components(x, Rotation.from_matrix(e))
    m = g[0]
    for _ in range(200):
        xi = np.einsum("k,ki->i", w, (g * m.inv()).as_exp_coords())
        m = RigidTransform.from_exp_coords(xi) * m
        if np.abs(xi).max() < 1e-14:
            break
    return m.translation, m.rotation.as_matrix()


@given(st.integers(0, 10**6), st.integers(1, 12), st.integers(1, 6), st.sampled_from([2, 3]))
def test_the_barycentre_equation_holds_at_the_mean(seed, k, n, d):
    x, e = cohort(seed, k, n, d)
    m, r = frechet_mean(x, e)
    res = barycentre_residual(x, e, m, r)
    rot = 1 if d == 2 else 3
    assert np.abs(res[:, :rot]).max() <= 1e-12
    assert np.abs(res[:, rot:]).max() <= 1e-12 * max(1.0, np.abs(x).max())
    np.testing.assert_allclose(np.swapaxes(r, -1, -2) @ r, np.broadcast_to(np.eye(d), r.shape), atol=1e-13)
    assert np.all(np.linalg.det(r) > 0)


@pytest.mark.parametrize("seed", range(5))
def test_agrees_with_an_independent_scipy_implementation(seed):
    x, e = cohort(seed, 9, 7, 3, spread=1.0)
    w = np.random.default_rng(seed).uniform(0.1, 2.0, 9)
    m, r = frechet_mean(x, e, w)
    for i in range(7):
        mi, ri = scipy_mean(x[:, i], e[:, i], w / w.sum())
        np.testing.assert_allclose(m[i], mi, atol=1e-10)
        np.testing.assert_allclose(r[i], ri, atol=1e-10)


@given(hnp.arrays(np.float64, (2, 5, 3), elements=coord), st.integers(0, 10**6))
def test_the_mean_of_two_is_the_rotational_flow_midpoint(x, seed):
    rng = np.random.default_rng(seed)
    e0 = Rotation.random(5, rng=rng)
    e1 = (Rotation.from_rotvec(rng.uniform(-1.2, 1.2, (5, 3))) * e0).as_matrix()  # under 180 degrees apart
    e = np.stack([e0.as_matrix(), e1])
    flow = RotationalFlow(x[0], e[0], x[1], e[1])
    m, r = frechet_mean(x, e, max_angle=np.pi)
    scale = 1 + np.abs(x).max()
    np.testing.assert_allclose(m, flow.positions(0.5), atol=1e-10 * scale)
    np.testing.assert_allclose(r, flow.frames(0.5), atol=1e-10)


@pytest.mark.parametrize("d", [2, 3])
def test_identical_members_give_that_member(d):
    x, e = cohort(3, 1, 20, d)
    m, r = frechet_mean(np.repeat(x, 4, axis=0), np.repeat(e, 4, axis=0))
    np.testing.assert_allclose(m, x[0], atol=1e-13 * np.abs(x).max())
    np.testing.assert_allclose(r, e[0], atol=1e-14)


@pytest.mark.parametrize("d", [2, 3])
def test_a_rigid_motion_of_every_member_moves_the_mean_by_it(d):
    x, e = cohort(4, 6, 15, d, spread=0.8)
    rot = so2.matrix_from_angle(2.3) if d == 2 else Rotation.from_rotvec([1.0, -2.0, 0.5]).as_matrix()
    shift = np.arange(1.0, d + 1.0) * 7.0
    m, r = frechet_mean(x, e)
    m2, r2 = frechet_mean(x @ rot.T + shift, rot @ e)  # left: a motion of space
    np.testing.assert_allclose(m2, m @ rot.T + shift, atol=1e-11 * 30)
    np.testing.assert_allclose(r2, rot @ r, atol=1e-12)
    # right: every frame turned in its own coordinates and each point moved along its frame
    body = so2.matrix_from_angle(-0.7) if d == 2 else Rotation.from_rotvec([0.2, 0.3, -0.9]).as_matrix()
    offset = np.array([0.5, -1.0, 2.0][:d])
    m3, r3 = frechet_mean(x + e @ offset, e @ body)
    np.testing.assert_allclose(m3, m + r @ offset, atol=1e-11 * 30)
    np.testing.assert_allclose(r3, r @ body, atol=1e-12)


def test_weights():
    x, e = cohort(5, 3, 10, 3)
    # all weight on one member: that member
    m, r = frechet_mean(x, e, [0.0, 1.0, 0.0])
    np.testing.assert_allclose(m, x[1], atol=1e-12 * np.abs(x).max())
    np.testing.assert_allclose(r, e[1], atol=1e-13)
    # integer weights are repeated members; weights are normalised
    m, r = frechet_mean(x, e, [2.0, 1.0, 1.0])
    m2, r2 = frechet_mean(np.concatenate([x[:1], x]), np.concatenate([e[:1], e]))
    np.testing.assert_allclose(m, m2, atol=1e-11)
    np.testing.assert_allclose(r, r2, atol=1e-12)
    m3, _ = frechet_mean(x, e, [20.0, 10.0, 10.0])
    np.testing.assert_allclose(m3, m, atol=1e-12)
    # per point weights: each point its own
    w = np.array([[1.0] * 10, [0.0] * 10, [0.0] * 5 + [1.0] * 5])
    m4, _ = frechet_mean(x, e, w)
    np.testing.assert_allclose(m4[:5], x[0, :5], atol=1e-12 * np.abs(x).max())
    np.testing.assert_allclose(m4[5:], frechet_mean(x[[0, 2], 5:], e[[0, 2], 5:])[0], atol=1e-11)


def test_refusals_name_the_problem():
    x, e = cohort(6, 3, 4, 3)
    with pytest.raises(ValueError, match="weights: must be finite and non-negative"):
        frechet_mean(x, e, [1.0, -1.0, 1.0])
    with pytest.raises(ValueError, match="all zero at point 0"):
        frechet_mean(x, e, [0.0, 0.0, 0.0])
    with pytest.raises(ValueError, match=r"weights: expected shape \(3,\) or \(3, 4\)"):
        frechet_mean(x, e, [1.0, 1.0])
    with pytest.raises(ValueError, match=r"points: expected an array \(k members, n points"):
        frechet_mean(x[0], e[0])
    bad = x.copy()
    bad[2, 1, 0] = np.nan
    with pytest.raises(ValueError, match="member 2, point 1"):
        frechet_mean(bad, e)
    refl = e.copy()
    refl[1, 3] = -refl[1, 3]
    with pytest.raises(ValueError, match="frames"):
        frechet_mean(x, refl)
    # three members about a third of a turn apart about one axis: three barycentres (near each member's
    # turn, none preferred), which is what the warning says; the one returned solves the equation
    far = e.copy()
    for j, a in enumerate((0.0, 2.1, -2.1)):
        far[j, 2] = Rotation.from_rotvec([0.0, 0.0, a]).as_matrix() @ e[0, 2]
    with pytest.warns(UniquenessWarning, match=r"member \d is 1[12]\d\.\d degrees from the mean at point 2, beyond the 90 "
                      r"degrees .*; 1 more member-point pair lies beyond it"):
        m, r = frechet_mean(x, far)
    assert np.abs(barycentre_residual(x, far, m, r)[2]).max() < 1e-9
    turn = Rotation.from_matrix(r[2] @ e[0, 2].T).as_rotvec()  # the turn from member 0 (left: about the fixed z axis)
    assert abs(turn[:2]).max() < 1e-9 and min(abs(turn[2] - c) for c in (0.0, 2 * np.pi / 3, -2 * np.pi / 3)) < 0.01
    # an iteration that does not converge is refused, naming the point
    with pytest.raises(ValueError, match=r"the mean did not converge in 1 iteration at point \d"):
        frechet_mean(x, far, max_iter=1)


@given(hnp.arrays(np.float64, (6,), elements=st.floats(-3, 3)), st.sampled_from([0.0, 1e-9, 1e-5, 1e-4, 0.1, 3.14159]))
def test_se3_log_and_exp_match_scipy(xi, angle):
    if angle:
        xi = xi.copy()
        norm = np.linalg.norm(xi[:3])
        xi[:3] = angle * (xi[:3] / norm if norm > 1e-3 else np.array([0.0, 0.0, 1.0]))
    r, x = se.exp(xi)
    g = RigidTransform.from_exp_coords(xi)
    np.testing.assert_allclose(r, g.rotation.as_matrix(), atol=1e-14)
    np.testing.assert_allclose(x, g.translation, atol=1e-13 * (1 + np.abs(xi).max()))
    if np.linalg.norm(xi[:3]) < np.pi - 1e-6:
        np.testing.assert_allclose(se.log(r, x), xi, atol=1e-12 * (1 + np.abs(xi).max()))


@given(st.floats(-np.pi, np.pi, exclude_min=True), hnp.arrays(np.float64, (2,), elements=coord))
def test_se2_is_se3_about_z(theta, v):
    r2, x2 = se.exp([theta, v[0], v[1]])
    r3, x3 = se.exp([0.0, 0.0, theta, v[0], v[1], 0.0])
    np.testing.assert_allclose(r2, r3[:2, :2], atol=1e-15)
    np.testing.assert_allclose(x2, x3[:2], atol=1e-13 * (1 + np.abs(v).max()))
    np.testing.assert_allclose(se.log(r2, x2), [theta, v[0], v[1]], atol=1e-11 * (1 + np.abs(v).max()))


def _series(t, offset: int, terms: int = 40):
    """``sum_k (-1)^k t^(2k) / (2k + offset)!`` in exact rational arithmetic (sin t / t for 1, B for 2, C for 3)."""
    from fractions import Fraction
    from math import factorial

    return sum(Fraction((-1) ** k, factorial(2 * k + offset)) * t ** (2 * k) for k in range(terms))


@pytest.mark.parametrize("t", [0.0, 1e-6, 9e-5, 1.1e-4, 1e-2, 0.5, 2.0, 3.1])
def test_the_se_coefficients_equal_their_power_series(t):
    """A = sin t / t, B = (1 - cos t) / t^2, C = (t - sin t) / t^3 and D = (1 - A / (2 B)) / t^2 from their
    power series, exactly: below SMALL (1e-4) to rounding, above it A and B to rounding and C and D to
    rounding of their products with t^2 (the size of K^2, which they multiply); in 2D a = A t / t and
    b = B t, odd in t."""
    from fractions import Fraction

    from rotflow._kernels.se import coefficients_2d, coefficients_3d

    q = Fraction(t)
    a, b, c = (float(_series(q, k)) for k in (1, 2, 3))
    d = 1.0 / 12.0 if t == 0 else float((1 - _series(q, 1) / (2 * _series(q, 2))) / q**2)
    got = [float(v) for v in coefficients_3d(np.array(t))]
    np.testing.assert_allclose(got[:2], [a, b], rtol=2e-16)
    if t < 1e-4:
        np.testing.assert_allclose(got[2:], [c, d], rtol=2e-16)
    else:
        np.testing.assert_allclose(np.array(got[2:]) * t**2, [c * t**2, d * t**2], rtol=0, atol=4e-16)
    for s in (t, -t):
        got2 = [float(v) for v in coefficients_2d(np.array(s))]
        np.testing.assert_allclose(got2, [a, float(_series(Fraction(s), 2) * Fraction(s))], rtol=2e-16, atol=1e-300)


@pytest.mark.parametrize("th", [9.9e-5, -9.9e-5, 1.01e-4, 0.3])
def test_the_kernel_s_2d_twists_near_the_series_threshold(th):
    """``log(g M^-1)`` of a pose turned by ``th`` from ``M = (I, 0)``, by the kernel in use (fused or
    numpy): ``(th, V^-1 x)`` with ``V^-1 x = (a x - b J x) / (a^2 + b^2)`` from the exact power series
    of ``a = sin th / th`` and ``b = (1 - cos th) / th``."""
    from fractions import Fraction

    from rotflow import _kernels as kernels
    from rotflow.tolerances import TOL

    x = np.array([2.0, -3.0])
    q = Fraction(th)
    a, b = _series(q, 1), _series(q, 2) * q
    fx, fy = Fraction(x[0]), Fraction(x[1])
    den = a * a + b * b
    want = [th, float((a * fx + b * fy) / den), float((a * fy - b * fx) / den)]
    got = kernels.relative_twists(x[None, None], so2.matrix_from_angle(th)[None, None], np.zeros((1, 2)), np.eye(2)[None], TOL)
    np.testing.assert_allclose(got[0, 0], want, rtol=1e-15)
