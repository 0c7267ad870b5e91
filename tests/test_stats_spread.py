"""Members beyond 90 degrees of the mean: the converged barycentre, a warning, and an independent check.

Every member within 90 degrees of the mean is sufficient for a unique mean, not necessary: frames
scattered by rotation vectors of 0.5 rad per axis (normal), one member turned by 1.9 rad, still have
one exponential barycentre, and an independent Karcher iteration (written here with scipy's Rotation
and the closed-form SE(3) exponential, started from another pose) finds the same one. (With fewer
members and one turned further, two barycentres do appear: then the warning is all one can say.)
"""

import warnings

import numpy as np
import pytest
from hypothesis import assume, given, settings, strategies as st
from scipy.spatial.transform import Rotation

import rotflow
from rotflow.stats import UniquenessWarning, barycentre_residual, frechet_mean, mean_shape


def _hat(w):
    return np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])


def _v(w):
    """The SE(3) exponential's V matrix: t = V v for the twist (w, v)."""
    theta = np.linalg.norm(w)
    k = _hat(w)
    if theta < 1e-8:
        return np.eye(3) + k / 2 + k @ k / 6
    return np.eye(3) + (1 - np.cos(theta)) / theta**2 * k + (theta - np.sin(theta)) / theta**3 * k @ k


def karcher_mean(x, e, w, iterations=500):
    """One point's exponential barycentre by Karcher's fixed point M <- exp(sum w_k log(g_k M^-1)) M,
    started from the first member (rotflow starts from the chordal mean)."""
    mr, mx = e[0].copy(), x[0].copy()
    for _ in range(iterations):
        xi = np.zeros(6)
        for xk, ek, wk in zip(x, e, w):
            q = ek @ mr.T  # g_k M^-1 = (R_k R_M^T, x_k - R_k R_M^T m)
            t = xk - q @ mx
            omega = Rotation.from_matrix(q).as_rotvec()
            xi += wk * np.concatenate([omega, np.linalg.solve(_v(omega), t)])
        step_r = Rotation.from_rotvec(xi[:3]).as_matrix()
        mr, mx = step_r @ mr, step_r @ mx + _v(xi[:3]) @ xi[3:]
        if np.abs(xi).max() < 1e-14:
            break
    return mx, mr


def far_cohort(seed, k, n):
    """Frames scattered by rotation vectors of 0.5 rad per axis (normal) about a base frame per point,
    the last member turned by 1.9 rad about a random axis: mostly a member beyond 90 degrees of the mean."""
    rng = np.random.default_rng(seed)
    x = rng.normal(size=(k, n, 3)) * 3.0
    base = Rotation.random(n, rng=rng)
    e = np.stack([(Rotation.from_rotvec(rng.normal(0.0, 0.5, (n, 3))) * base).as_matrix() for _ in range(k)])
    axis = rng.normal(size=(n, 3))
    e[-1] = (Rotation.from_rotvec(1.9 * axis / np.linalg.norm(axis, axis=1, keepdims=True)) * base).as_matrix()
    return x, e


def angles_from(mean_frames, frames):
    """(k, n) rotation angles of the members' frames from the mean's."""
    rel = np.einsum("nji,knjl->knil", mean_frames, frames)
    return Rotation.from_matrix(rel.reshape(-1, 3, 3)).magnitude().reshape(frames.shape[:2])


@settings(max_examples=30, deadline=None)
@given(st.integers(0, 10**6), st.integers(8, 16), st.integers(1, 4))
def test_members_beyond_90_degrees_get_the_barycentre_and_a_warning(seed, k, n):
    x, e = far_cohort(seed, k, n)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        m, r = frechet_mean(x, e)
    angle = angles_from(r, e)
    assume((angle >= np.pi / 2).any())  # the case in question (about 95% of draws): a member beyond the radius
    # the barycentre equation holds: the members' logarithms at the mean sum to zero
    res = barycentre_residual(x, e, m, r)
    assert np.abs(res[:, :3]).max() <= 1e-12
    assert np.abs(res[:, 3:]).max() <= 1e-12 * max(1.0, np.abs(x).max())
    # and it is the barycentre an independent Karcher iteration finds
    for i in range(n):
        mi, ri = karcher_mean(x[:, i], e[:, i], np.full(k, 1.0 / k))
        np.testing.assert_allclose(m[i], mi, atol=1e-9)
        np.testing.assert_allclose(r[i], ri, atol=1e-10)
    # one warning, naming the farthest member, its point and its angle
    spread = [c for c in caught if issubclass(c.category, UniquenessWarning)]
    assert len(spread) == 1
    member, point = np.unravel_index(np.argmax(angle), angle.shape)
    assert str(spread[0].message).startswith(f"member {member} is {np.degrees(angle[member, point]):.1f} degrees "
                                             f"from the mean at point {point}, beyond the 90 degrees")


def test_the_warning_is_a_user_warning_and_members_within_90_degrees_raise_none():
    assert issubclass(UniquenessWarning, UserWarning)
    rng = np.random.default_rng(11)
    x = rng.normal(size=(8, 6, 3))
    base = Rotation.random(6, rng=rng)
    e = np.stack([(Rotation.from_rotvec(rng.uniform(-0.3, 0.3, (6, 3))) * base).as_matrix() for _ in range(8)])
    with warnings.catch_warnings():
        warnings.simplefilter("error", UniquenessWarning)
        frechet_mean(x, e)


def test_no_convergence_is_still_refused():
    x, e = far_cohort(3, 9, 2)
    with pytest.raises(ValueError, match=r"the mean did not converge in 2 iterations at point \d"):
        frechet_mean(x, e, max_iter=2)


def test_mean_shape_warns_once_about_its_result():
    x, e = far_cohort(5, 10, 30)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        mean = mean_shape(x, frames=e, align="rigid")
    spread = [c for c in caught if issubclass(c.category, UniquenessWarning)]
    assert len(spread) == 1  # the alignment loop solves many barycentres: one warning, about the result
    angle = angles_from(mean.frames, mean.member_frames)
    assert f"{np.degrees(angle.max()):.1f} degrees" in str(spread[0].message)


def test_frechet_mean_is_exported_at_the_top():
    assert rotflow.frechet_mean is frechet_mean and "frechet_mean" in rotflow.__all__


def test_rotflow_mean_answers_with_a_note_naming_the_member_file(tmp_path, capsys):
    from rotflow import shapes, so2
    from rotflow.cli.main import main
    from rotflow.io import Shape, read_shape, write_shape

    e = shapes.bend(shapes.ellipse(24), 0.3)
    files = [str(write_shape(tmp_path / f"turned{k}.csv", Shape(e @ so2.matrix_from_angle(a).T)))
             for k, a in enumerate((0.0, 1.2, -2.0))]  # the whole curve turned: every frame with it
    code = main(["mean", *files, "-o", str(tmp_path / "mean.csv"), "--align", "none"])
    out, err = capsys.readouterr()
    assert code == 0, err
    notes = [line for line in err.splitlines() if line.startswith("rotflow: note: ")]  # (a first run also says it compiled)
    assert notes[0].startswith("rotflow: note: member 2 (turned2.csv) is 99.3 degrees from the mean at point ")
    # the mean of curves turned by 0, 1.2 and -2 rad about the origin: the curve turned by their mean angle
    want = e @ so2.matrix_from_angle((1.2 - 2.0) / 3).T
    np.testing.assert_allclose(read_shape(tmp_path / "mean.csv").points, want, atol=1e-9)
