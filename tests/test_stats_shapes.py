"""The mean of cohorts of shapes, the flow distance and the principal modes (rotflow.stats) on real meshes."""

import numpy as np
import pytest
from hypothesis import given, strategies as st
from scipy.spatial.transform import Rotation

from rotflow import flow_between, shapes, so2
from rotflow.interpolate import frames_for
from rotflow.io import read_shape
from rotflow.stats import (barycentre_residual, flow_distance, mean_shape, mode_shape, path_lengths,
                           principal_modes, reconstruct)
from rotflow.stats.distance import distance_from_lengths, size
from conftest import DATA

BENT = sorted((DATA / "bent").glob("*.vtk"))


@pytest.fixture(scope="module")
def bent():
    meshes = [read_shape(p) for p in BENT]
    return np.stack([m.points for m in meshes]), meshes[0].faces


def _moved(x, seed):
    rng = np.random.default_rng(seed)
    rot = Rotation.random(rng=rng).as_matrix()
    return rot, rng.normal(size=3) * 20.0


@pytest.mark.parametrize("frame_method", ["neighbourhood", "normals"])
@pytest.mark.parametrize("align", ["none", "translate", "rigid", "similarity"])
def test_the_mean_satisfies_the_barycentre_equation(bent, frame_method, align):
    x, faces = bent
    mean = mean_shape(x, faces=faces, frame_method=frame_method, align=align)
    res = barycentre_residual(mean.members, mean.member_frames, mean.points, mean.frames)
    assert np.abs(res[:, :3]).max() <= 1e-10
    assert np.abs(res[:, 3:]).max() <= 1e-10 * np.abs(x).max()
    np.testing.assert_allclose(mean.alignments.apply(x), mean.members, atol=1e-10 * np.abs(x).max())
    assert mean.points.shape == x.shape[1:]


def test_the_mean_of_two_with_the_flow_s_frames_is_its_midpoint(bent):
    x, faces = bent
    e0, e1 = frames_for(x[0], x[5], faces=faces)
    flow = flow_between(x[0], x[5], frames0=e0, frames1=e1, align="none")
    mean = mean_shape(x[[0, 5]], frames=np.stack([e0, e1]))
    np.testing.assert_allclose(mean.points, flow.positions(0.5), atol=1e-10 * np.abs(x).max())
    np.testing.assert_allclose(mean.frames, flow.frames(0.5), atol=1e-10)
    # with frames derived from a reference moved to the mean: close to the midpoint (it fits from x[0])
    derived = mean_shape(x[[0, 5]], faces=faces)
    assert np.abs(derived.points - flow.positions(0.5)).max() <= 1e-3 * size(x[0])


def test_identical_members_give_that_member(bent):
    x, faces = bent
    mean = mean_shape(np.repeat(x[3:4], 3, axis=0), faces=faces)
    np.testing.assert_allclose(mean.points, x[3], atol=1e-10 * np.abs(x).max())


@pytest.mark.parametrize("align", ["none", "rigid"])
def test_a_rigid_motion_of_every_member_moves_the_mean(bent, align):
    x, faces = bent
    rot, shift = _moved(x, 1)
    a = mean_shape(x, faces=faces, align=align)
    b = mean_shape(x @ rot.T + shift, faces=faces, align=align)
    np.testing.assert_allclose(b.points, a.points @ rot.T + shift, atol=1e-8 * np.abs(x).max())


def test_the_mean_does_not_depend_on_the_members_order(bent):
    x, faces = bent
    order = np.random.default_rng(2).permutation(len(x))
    a, b = mean_shape(x, faces=faces), mean_shape(x[order], faces=faces)
    np.testing.assert_allclose(b.points, a.points, atol=1e-8 * np.abs(x).max())


def test_similarity_alignment_removes_scale_and_pose(bent):
    x, faces = bent
    rng = np.random.default_rng(3)
    moved = np.stack([1.0 + 0.5 * rng.random() * p @ Rotation.random(rng=rng).as_matrix().T for p in x])
    moved = np.stack([(1.0 + 0.5 * rng.random()) * (p @ Rotation.random(rng=rng).as_matrix().T) + rng.normal(size=3) for p in x])
    a = mean_shape(x, faces=faces, align="similarity")
    b = mean_shape(moved, faces=faces, align="similarity")
    fit = __import__("rotflow.fit", fromlist=["fit_similarity"]).fit_similarity(b.points, a.points)
    np.testing.assert_allclose(fit.apply(b.points), a.points, atol=1e-6 * size(a.points))


def test_weights_and_refusals(bent):
    x, faces = bent
    one = mean_shape(x[:3], faces=faces, weights=[0.0, 1.0, 0.0])
    np.testing.assert_allclose(one.points, x[1], atol=1e-9 * np.abs(x).max())
    with pytest.raises(ValueError, match="align: expected one of"):
        mean_shape(x, faces=faces, align="affine")
    with pytest.raises(ValueError, match="frame_method: expected one of"):
        mean_shape(x, faces=faces, frame_method="pca")
    with pytest.raises(ValueError, match="weights: expected one weight per member"):
        mean_shape(x[:2], faces=faces, weights=np.ones((2, x.shape[1])))
    with pytest.raises(ValueError, match="non-finite coordinate at member 1, point 7"):
        bad = x[:3].copy()
        bad[1, 7, 2] = np.inf
        mean_shape(bad, faces=faces)
    with pytest.raises(ValueError, match="normals' needs faces"):
        mean_shape(x[:2], frame_method="normals")


def test_the_mean_of_turned_curves_is_the_unturned_curve_and_keeps_their_size():
    a = shapes.bladder(60)
    turns = (-0.6, -0.2, 0.1, 0.7)
    cohort = np.stack([so2.rotate(t, a) for t in turns])
    mean = mean_shape(cohort)
    np.testing.assert_allclose(mean.points, so2.rotate(np.mean(turns), a), atol=1e-9 * np.abs(a).max())
    straight = cohort.mean(axis=0)  # the straight-line mean shrinks
    assert size(straight) < 0.95 * size(a) and abs(size(mean.points) - size(a)) < 1e-9 * size(a)


# -- the distance ---------------------------------------------------------------------------------
def _bent_pair_distance(x, faces, i, j, rho):
    e0, e1 = frames_for(x[i], x[j], faces=faces)
    return flow_distance(x[i], e0, x[j], e1, rho=rho)


def test_distance_properties_on_real_meshes(bent):
    x, faces = bent
    rho = size(x)
    d01 = _bent_pair_distance(x, faces, 0, 4, rho)
    d10 = _bent_pair_distance(x, faces, 4, 0, rho)
    assert d01 > 0 and abs(d01 - d10) <= 1e-9 * d01  # symmetric: the same helices backwards
    assert _bent_pair_distance(x, faces, 2, 2, rho) == 0.0
    rot, shift = _moved(x, 4)
    y = x @ rot.T + shift
    assert abs(_bent_pair_distance(y, faces, 0, 4, rho) - d01) <= 1e-9 * d01  # a common rigid motion
    assert abs(_bent_pair_distance(3.0 * x, faces, 0, 4, 3.0 * rho) - 3.0 * d01) <= 1e-9 * d01  # scale


@given(st.integers(0, 10**6))
def test_path_lengths_are_the_lengths_of_the_flow_s_paths(seed):
    rng = np.random.default_rng(seed)
    x0, x1 = rng.normal(size=(2, 6, 3)) * 3
    e0, e1 = Rotation.random(6, rng=rng).as_matrix(), Rotation.random(6, rng=rng).as_matrix()
    from rotflow import RotationalFlow

    flow = RotationalFlow(x0, e0, x1, e1)
    lengths, angles = path_lengths(x0, e0, x1, e1)
    keep = flow.angles < np.pi - 1e-6
    np.testing.assert_allclose(lengths[keep], np.linalg.norm(flow.velocities(0.3), axis=-1)[keep], atol=1e-9 * (1 + lengths.max()))
    np.testing.assert_allclose(angles[keep], flow.angles[keep], atol=1e-12)
    back, back_angles = path_lengths(x1, e1, x0, e0)
    np.testing.assert_allclose(back[keep], lengths[keep], atol=1e-9 * (1 + lengths.max()))


def test_distance_zero_only_for_equal_poses_and_rho():
    x = np.array([[1.0, 0.0, 0.0], [0.0, 2.0, 0.0]])
    e = np.broadcast_to(np.eye(3), (2, 3, 3))
    assert flow_distance(x, e, x, e) == 0.0
    turned = Rotation.from_rotvec([0.0, 0.0, 1e-6]).as_matrix() @ e  # a turn of the frames alone
    assert flow_distance(x, e, x, turned, rho=1.0) > 0
    assert distance_from_lengths([0.0], [1.0], rho=2.0) == 2.0
    with pytest.raises(ValueError, match="rho: expected a non-negative length"):
        distance_from_lengths([1.0], [1.0], rho=-1.0)


# -- the modes --------------------------------------------------------------------------------------
def test_modes_reconstruct_the_members(bent):
    x, faces = bent
    mean = mean_shape(x, faces=faces, align="rigid")
    modes = principal_modes(mean)
    assert len(modes.sd) == len(x) - 1 and np.all(np.diff(modes.sd) <= 0)
    np.testing.assert_allclose(modes.explained.sum(), 1.0, atol=1e-12)
    for k in range(len(x)):
        points, frames = reconstruct(mean, modes, k)
        np.testing.assert_allclose(points, mean.members[k], atol=1e-8 * np.abs(x).max())
        np.testing.assert_allclose(frames, mean.member_frames[k], atol=1e-9)
    # truncated: the twist-space error of a member is the part of its scores left out (Pythagoras)
    from rotflow.stats.modes import _scaled

    full = _scaled(mean.twists, modes.rho, mean.points)
    for j in (1, 3):
        axes = _scaled(modes.components[:j], modes.rho, mean.points)  # the principal axes, unit rows
        np.testing.assert_allclose(axes @ axes.T, np.eye(j), atol=1e-12)
        approx = np.stack([(modes.scores[k, :j] * modes.sd[:j]) @ axes for k in range(len(x))])
        err = np.linalg.norm(full - approx - _scaled(modes.offset[None], modes.rho, mean.points), axis=1) ** 2
        left = ((modes.scores[:, j:] * modes.sd[j:]) ** 2).sum(axis=1)
        np.testing.assert_allclose(err, left, rtol=1e-8, atol=1e-12 * full.max() ** 2)


def test_mode_shapes_move_along_the_mode(bent):
    x, faces = bent
    mean = mean_shape(x, faces=faces, align="rigid")
    modes = principal_modes(mean, 2)
    zero, _ = mode_shape(mean, modes, 0, 0.0)
    np.testing.assert_allclose(zero, mean.points, atol=1e-9 * np.abs(x).max())
    plus, _ = mode_shape(mean, modes, 0, 2.0)
    minus, _ = mode_shape(mean, modes, 0, -2.0)
    assert np.abs(plus - mean.points).max() > 0.01 * size(mean.points)
    # +2 and -2 SD are the two ways along the same helices: equally far, on either side
    lp, _ = path_lengths(mean.points, mean.frames, *mode_shape(mean, modes, 0, 2.0))
    lm, _ = path_lengths(mean.points, mean.frames, *mode_shape(mean, modes, 0, -2.0))
    np.testing.assert_allclose(lp, lm, rtol=1e-9)
    with pytest.raises(IndexError, match="mode: expected 0 to 1"):
        mode_shape(mean, modes, 2, 1.0)
    with pytest.raises(ValueError, match="n_modes: expected 1 to 9"):
        principal_modes(mean, 10)


@pytest.mark.parametrize("d", [2, 3])
def test_a_member_s_row_is_its_flow_distance_from_the_mean(bent, d):
    """The rows of the PCA are (rho omega, omega x m + v) / sqrt(n): a member's squared norm is the
    squared flow distance from the mean (helix lengths and turns), so the total variance is the mean
    squared flow distance, and neither changes under a rigid motion of the cohort."""
    from rotflow.stats.modes import _scaled

    if d == 3:
        x, faces = bent
        x = x[:6]
        rot, shift = _moved(x, 5)
    else:
        a = shapes.bladder(50)
        x = np.stack([so2.rotate(t, shapes.bend(a, c)) * s for t, c, s in ((0.3, 0.1, 1.0), (-0.2, 0.3, 1.1), (0.0, -0.2, 0.9), (0.5, 0.0, 1.0))])
        faces = None
        rot, shift = so2.matrix_from_angle(1.1), np.array([4.0, -2.0])
    mean = mean_shape(x, faces=faces)
    modes = principal_modes(mean)
    rows = _scaled(mean.twists, modes.rho, mean.points)
    dist = np.array([flow_distance(mean.points, mean.frames, mean.members[k], mean.member_frames[k], rho=modes.rho)
                     for k in range(len(x))])
    np.testing.assert_allclose(np.linalg.norm(rows, axis=1), dist, rtol=1e-9)
    np.testing.assert_allclose((modes.sd**2).sum(), np.mean(dist**2) - np.linalg.norm(mean.weights @ rows) ** 2, rtol=1e-8)
    moved = mean_shape(x @ rot.T + shift, faces=faces)
    np.testing.assert_allclose(principal_modes(moved, rho=modes.rho).sd, modes.sd, rtol=1e-7, atol=1e-9 * modes.sd[0])


# -- the fast paths ---------------------------------------------------------------------------------
def test_all_members_rotations_in_one_pass_are_the_member_by_member_fits(bent):
    from rotflow.frames import rotations_on_rings
    from rotflow.interpolate import _structure
    from rotflow.stats.shapes import member_rotations

    x, faces = bent
    rings = _structure(x[0], faces, None, 8)[0]
    ref = x.mean(axis=0)
    got = member_rotations(ref, x, rings)
    for j in range(len(x)):
        np.testing.assert_array_equal(got[j], rotations_on_rings(ref, x[j], rings))
    flat = x[:3].copy()
    flat[2, rings[1][rings[0][4]:rings[0][5]]] = flat[2, 4]  # member 2: vertex 4's ring collapsed to a point
    with pytest.raises(ValueError, match="neighbourhood at index 4 is degenerate"):  # the member's vertex, not 2 n + 4
        member_rotations(ref, flat, rings)


@pytest.mark.parametrize("align", ["none", "rigid"])
def test_the_stopping_rules_give_the_mean_to_its_tolerance(bent, align):
    """The reference and alignment loops stop on their linear-convergence bounds (and solve early
    barycentres loosely): the mean at tol = 1e-10 is that at 1e-13 to about 1e-10 of its size."""
    x, faces = bent
    loose, tight = mean_shape(x, faces=faces, align=align, tol=1e-10), mean_shape(x, faces=faces, align=align, tol=1e-13)
    assert np.abs(loose.points - tight.points).max() <= 1e-9 * size(tight.points)
    res = barycentre_residual(tight.members, tight.member_frames, tight.points, tight.frames)
    assert np.abs(res[:, :3]).max() <= 1e-13
    # the mean kept from the alignment loop's last round is a whole answer: its members are the
    # alignments applied, it solves the barycentre equation to its tolerance, and its frames are the
    # fits from the mean itself (the reference moved to the mean) to about the tolerance
    from rotflow.interpolate import _structure
    from rotflow.stats.shapes import member_rotations

    np.testing.assert_array_equal(loose.members, loose.alignments.apply(x))
    res = barycentre_residual(loose.members, loose.member_frames, loose.points, loose.frames)
    assert np.abs(res[:, :3]).max() <= 1e-10 and np.abs(res[:, 3:]).max() <= 1e-10 * np.abs(loose.members).max()
    refit = member_rotations(loose.points, loose.members, _structure(x[0], faces, None, 8)[0])
    assert np.abs(refit - loose.member_frames).max() <= 1e-8


def test_no_convergence_names_the_point():
    from rotflow.stats import frechet_mean

    rng = np.random.default_rng(0)
    x = rng.normal(size=(5, 4, 3))
    e = np.stack([Rotation.from_rotvec(0.6 * rng.uniform(-1, 1, (4, 3))).as_matrix() for _ in range(5)])
    with pytest.raises(ValueError, match=r"the mean did not converge in 1 iteration at point 0"):
        frechet_mean(x, e, max_iter=1)


@pytest.mark.parametrize("magnitude", [1e-315, 1e-200, 1.0, 1e150])
@pytest.mark.parametrize("d", [2, 3])
def test_the_alignment_loop_s_member_fits_are_fit_similarity(magnitude, d):
    """procrustes fits the fixed members onto each new mean with their centred points computed once
    (stats.procrustes._MemberFits): the same similarities as fit_similarity, at any scale (down to
    subnormal coordinates, where the target's own power-of-two scaling keeps the products' precision)."""
    from rotflow.fit import fit_similarity
    from rotflow.stats.procrustes import _MemberFits

    rng = np.random.default_rng(d)
    x = rng.normal(size=(4, 30, d)) * magnitude
    m = (x[0] @ Rotation.random(rng=rng).as_matrix()[:d, :d].T) * 1.3 + magnitude
    for scale, rotation in ((True, True), (False, True), (False, False)):
        got, want = _MemberFits(x, scale, rotation).onto(m), fit_similarity(x, m[None], scale=scale, rotation=rotation)
        np.testing.assert_allclose(got.rotation, want.rotation, atol=1e-12)
        np.testing.assert_allclose(got.scale, want.scale, rtol=1e-12)
        np.testing.assert_allclose(got.apply(x), want.apply(x), atol=1e-11 * magnitude)
