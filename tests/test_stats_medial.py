"""The mean of medial models (rotflow.stats.mean_medial): the flow's midpoint, invariances, a real s-rep cohort."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from rotflow.io.medial import read_medial
from rotflow.medial import MedialFlow, bend_model, ellipsoid_model, twist_model
from rotflow.stats import mean_medial
from rotflow.stats.medial import model_points, sphere_mean
from conftest import DATA

FIELDS = ("hubs", "up_dirs", "down_dirs", "crest_dirs", "up_lengths", "down_lengths", "crest_lengths", "crest_bases")
COHORT = sorted((DATA / "srep" / "shanapy").glob("*/*.vtk"))


def _close(a, b, atol):
    for f in FIELDS:
        np.testing.assert_allclose(getattr(a, f), getattr(b, f), atol=atol, err_msg=f)


@pytest.mark.parametrize("make", [lambda a: bend_model(a, 0.5), lambda a: twist_model(a, 0.3)])
def test_the_mean_of_two_models_is_the_medial_flow_midpoint(make):
    a = ellipsoid_model(3, 7)
    b = make(a)
    _close(mean_medial([a, b], align="none").model, MedialFlow(a, b).model(0.5), 1e-10)


def test_identical_members_and_weights():
    a = ellipsoid_model(3, 5)
    b, c = bend_model(a, 0.4), twist_model(a, 0.2)
    _close(mean_medial([b, b, b], align="none").model, b, 1e-11)
    _close(mean_medial([a, b, c], [0.0, 1.0, 0.0], align="none").model, b, 1e-11)
    two = mean_medial([a, b, b], align="none").model
    weighted = mean_medial([a, b], [1.0, 2.0], align="none").model
    _close(two, weighted, 1e-10)


def test_a_rigid_motion_of_every_member_moves_the_mean():
    a = ellipsoid_model(3, 7)
    members = [a, bend_model(a, 0.3), twist_model(a, 0.25), bend_model(a, -0.2)]
    rot = Rotation.from_rotvec([0.4, -1.2, 2.0]).as_matrix()
    shift = np.array([3.0, -7.0, 11.0])
    before = mean_medial(members, align="none").model
    after = mean_medial([m.transformed(rot, shift) for m in members], align="none").model
    _close(after, before.transformed(rot, shift), 1e-9)


def test_a_real_cohort_with_alignment():
    models = [read_medial(p) for p in COHORT]
    assert len(models) >= 3
    mean = mean_medial(models, align="rigid")
    pts = np.stack([model_points(m) for m in mean.members])
    # aligned: the members are closer to the mean than before alignment (they were placed apart)
    before = np.stack([model_points(m) for m in models])
    mp = model_points(mean.model)
    assert np.linalg.norm(pts - mp, axis=-1).mean() < np.linalg.norm(before - mp, axis=-1).mean()
    np.testing.assert_allclose(mean.alignments.apply(before), pts, atol=1e-9 * np.abs(before).max())


def test_refusals():
    a = ellipsoid_model(3, 5)
    with pytest.raises(ValueError, match="member 1 does not correspond to member 0"):
        mean_medial([a, ellipsoid_model(3, 7)])
    with pytest.raises(ValueError, match="the cohort is empty"):
        mean_medial([])
    # spokes reversed (frames half a turn from a's): the hubs' pose mean is only warned about beyond 90
    # degrees, but antipodal spoke directions have no mean at all, and that is refused
    flipped = a.copy(up_dirs=-a.up_dirs, down_dirs=-a.down_dirs)
    with pytest.raises(ValueError, match="spoke .* 90 degrees or more from the mean direction: no unique mean"):
        mean_medial([a, flipped, flipped.copy(), a.copy()], align="none")


def test_sphere_mean():
    rng = np.random.default_rng(0)
    u = rng.normal(size=(5, 7, 3)) * 0.2 + [0.0, 0.0, 1.0]
    u /= np.linalg.norm(u, axis=-1, keepdims=True)
    w = np.full(5, 0.2)
    mu = sphere_mean(u, w)
    # the mean's equation: the weighted sum of the logarithms at the mean vanishes
    c = np.einsum("kmi,mi->km", u, mu)
    perp = u - c[..., None] * mu
    s = np.linalg.norm(perp, axis=-1)
    log = (np.arctan2(s, c) / s)[..., None] * perp
    assert np.abs(np.einsum("k,kmi->mi", w, log)).max() < 1e-12
    with pytest.raises(ValueError, match="no unique mean"):
        sphere_mean(np.array([[[1.0, 0.0, 0.0]], [[-1.0, 1e-3, 0.0]], [[0.0, -1.0, 0.0]]]) / [[[1.0]], [[1.0000005]], [[1.0]]], np.full(3, 1 / 3))


# -- batched frames, medial twists, distance and modes ---------------------------------------------------
from hypothesis import given, settings, strategies as st

from rotflow.medial.frames import medial_frames, medial_frames_stack
from rotflow.stats import medial_distance, medial_from_twists, medial_twists, mode_shape, principal_modes, reconstruct
from rotflow.stats.medial import stack
from rotflow.stats.medial_twists import medial_parts, medial_scale


def _stack_frames(models):
    c = stack(models)
    return medial_frames_stack(models[0], c["hubs"], c["up_dirs"], c["down_dirs"], c["up_lengths"], c["down_lengths"])


def test_the_batched_medial_frames_are_medial_frames_member_by_member():
    a = ellipsoid_model(3, 7)
    weak = a.copy(down_dirs=np.where(np.arange(a.n_atoms)[:, None] == 10, a.up_dirs, a.down_dirs))  # e1 from the sheet normal
    flat = ellipsoid_model(1, 5)  # one row: dx/dv is zero, e2 from dx/du or an axis
    lattices = [a, bend_model(a, 0.5), twist_model(a, 0.4), weak, a.transformed(Rotation.from_rotvec([0.3, 2.0, -1.0]).as_matrix(), (5.0, 0, 0), 1e3)]
    radial = [read_medial(p) for p in COHORT]
    for cohort in (lattices, radial, [flat, bend_model(flat, 0.3)]):
        got = _stack_frames(cohort)
        for j, m in enumerate(cohort):
            np.testing.assert_array_equal(got[j], medial_frames(m))
    bad = a.copy(down_dirs=a.up_dirs)
    bad = bad.copy(hubs=np.zeros_like(a.hubs) + [0.0, 0.0, 1.0] * np.arange(a.n_atoms)[:, None])  # a line: no sheet normal
    with pytest.raises(ValueError, match="member 1, atom 0: its up and down spokes coincide"):
        _stack_frames([a, bad])


def _pair(seed):
    rng = np.random.default_rng(seed)
    a = bend_model(twist_model(ellipsoid_model(3, 7), rng.uniform(-0.3, 0.3)), rng.uniform(-0.4, 0.4))
    b = bend_model(twist_model(ellipsoid_model(3, 7, radii=(3.0, 1.6, 0.8) * rng.uniform(0.8, 1.2, 3)), rng.uniform(-0.3, 0.3)),
                   rng.uniform(-0.4, 0.4))
    return a, b.transformed(Rotation.from_rotvec(rng.uniform(-0.5, 0.5, 3)).as_matrix(), rng.normal(size=3))


@settings(deadline=None, max_examples=30)
@given(st.integers(0, 10**6), st.floats(0.1, 10.0))
def test_the_medial_distance_s_properties(seed, scale):
    a, b = _pair(seed)
    rho = 2.0
    d = medial_distance(a, b, rho=rho)
    assert d > 0 and abs(medial_distance(b, a, rho=rho) - d) <= 1e-10 * d  # symmetric
    assert medial_distance(a, a.copy(), rho=rho) <= 1e-14 * rho  # zero to rounding (E E^T is I to rounding)
    rng = np.random.default_rng(seed + 1)
    rot, shift = Rotation.random(rng=rng).as_matrix(), rng.normal(size=3) * 10
    moved = medial_distance(a.transformed(rot, shift), b.transformed(rot, shift), rho=rho)
    assert abs(moved - d) <= 1e-9 * d  # a common rigid motion
    assert abs(medial_distance(a.transformed(np.eye(3), (0, 0, 0), scale), b.transformed(np.eye(3), (0, 0, 0), scale), rho=rho * scale)
               - scale * d) <= 1e-9 * scale * d
    # zero only for equal models: each part alone makes it positive
    for change in (dict(up_lengths=a.up_lengths * (1 + 1e-6)), dict(crest_bases=a.crest_bases + 1e-6),
                   dict(crest_dirs=Rotation.from_rotvec([0, 0, 1e-6]).apply(a.crest_dirs)),
                   dict(hubs=a.hubs + [0.0, 1e-6, 0.0])):
        assert medial_distance(a, a.copy(**change), rho=rho) > 1e-8


def test_the_distance_is_the_length_of_the_medial_flow_s_path():
    """Along MedialFlow(a, b), with the flow's own hub frames, the medial twist at a grows linearly:
    the path is the straight line t y, so its length is |y| = medial_distance(a, b)."""
    a, b = _pair(3)
    rho = 1.5
    flow = MedialFlow(a, b)
    y = medial_twists(a, [b])[0]
    scale = medial_scale(a, rho)
    times = np.linspace(0.0, 1.0, 9)
    path = np.stack([medial_twists(a, [flow.model(t)], frames=flow.frames(t)[None])[0] for t in times])
    np.testing.assert_allclose(path, times[:, None] * y, atol=1e-11 * (1 + np.abs(y).max()))
    length = np.linalg.norm(np.diff(path * scale, axis=0), axis=1).sum()
    np.testing.assert_allclose(length, medial_distance(a, b, rho=rho), rtol=1e-10)
    # the terms are the flow's own: hub helix lengths and turns (the flow distance of the hubs)
    from rotflow.stats import flow_distance

    hub_sq = sum(np.sum((y[medial_parts(a.n_atoms, 12)[p][0]] * scale[medial_parts(a.n_atoms, 12)[p][0]]) ** 2) for p in ("omega", "velocity"))
    np.testing.assert_allclose(hub_sq, flow_distance(a.hubs, medial_frames(a), b.hubs, medial_frames(b), rho=rho) ** 2, rtol=1e-10)


def test_medial_twists_invert_and_vanish_at_the_mean():
    a, b = _pair(5)
    back, frames = medial_from_twists(a, medial_twists(a, [b])[0])
    _close(back, b, 1e-12)
    np.testing.assert_allclose(frames, medial_frames(b), atol=1e-13)
    members = [a, b, bend_model(a, 0.2), twist_model(b, 0.1)]
    mean = mean_medial(members, [1.0, 2.0, 1.0, 0.5])
    tw = medial_twists(mean.model, mean.members, base_frames=mean.frames, frames=mean.member_frames)
    assert np.abs(mean.weights @ tw).max() < 1e-11  # the mean's equations, every part at once


@pytest.mark.parametrize("cohort", ["synthetic", "shanapy"])
def test_medial_modes_reconstruct_the_members_exactly_with_all_modes(cohort):
    if cohort == "synthetic":
        a = ellipsoid_model(3, 7)
        models = [bend_model(twist_model(a, t), c) for t, c in ((0.0, 0.0), (0.2, 0.3), (-0.1, 0.4), (0.3, -0.2), (0.1, 0.1))]
        mean = mean_medial(models)
    else:
        models = [read_medial(p) for p in COHORT]
        mean = mean_medial(models, align="rigid")
    modes = principal_modes(mean)
    assert len(modes.sd) == len(models) - 1 and np.all(np.diff(modes.sd) <= 0)
    np.testing.assert_allclose(modes.explained.sum(), 1.0, atol=1e-12)
    for k, member in enumerate(mean.members):
        back, frames = reconstruct(mean, modes, k)
        _close(back, member, 1e-10 * (1 + np.abs(member.hubs).max()))
        np.testing.assert_allclose(frames, mean.member_frames[k], atol=1e-11)
    # a truncated reconstruction leaves out exactly the dropped scores (Pythagoras in the rows)
    scale = medial_scale(mean.model, modes.rho)
    rows = medial_twists(mean.model, mean.members, base_frames=mean.frames, frames=mean.member_frames) * scale
    one = np.stack([medial_twists(mean.model, [reconstruct(mean, modes, k, 1)[0]], base_frames=mean.frames,
                                  frames=reconstruct(mean, modes, k, 1)[1][None])[0] for k in range(len(models))]) * scale
    left = ((modes.scores[:, 1:] * modes.sd[1:]) ** 2).sum(axis=1)
    np.testing.assert_allclose(np.linalg.norm(rows - one, axis=1) ** 2, left, rtol=1e-8, atol=1e-20)
    # the shapes along a mode are MedialModels, the mean at 0 SD
    zero, _ = mode_shape(mean, modes, 0, 0.0)
    _close(zero, mean.model, 1e-12 * (1 + np.abs(mean.model.hubs).max()))
    # +-2 SD: the mode's vector and its opposite (2 sd_0 from the mean), read back from the models
    for c in (2.0, -2.0):
        model, frames = mode_shape(mean, modes, 0, c)
        y = medial_twists(mean.model, [model], base_frames=mean.frames, frames=frames[None])[0] - modes.offset
        np.testing.assert_allclose(y, c * modes.sd[0] * modes.components[0], atol=1e-10 * (1 + np.abs(y).max()))
        assert np.linalg.norm(y * scale) == pytest.approx(2.0 * modes.sd[0], rel=1e-9)
