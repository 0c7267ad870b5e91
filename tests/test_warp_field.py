"""rotflow.warp's dense field: rigid motions exactly, identities, the group property, the residual on bent shapes.

Stated bounds (measured, then about 3x): with the field grid at its default spacing (or the
``max_nodes`` cap below), on an elongated icosphere bent by ``rotflow.shapes.bend``, the grid carries
S0's vertices to S[t] within 0.2 mean edge lengths (measured 0.07); ``phi_s o phi_t`` differs from
``phi_{s+t}`` and ``phi_t o phi_{-t}`` from the identity by under 0.05 edges at the vertices (measured
0.009 and 0.015). A rigid motion with ``far="rigid"`` is exact to rounding (the screw steps and the
trilinear compositions are exact for affine maps).
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import assume, given, settings, strategies as st

from conftest import rotations3
from rotflow import shapes, so3
from rotflow import se
from rotflow.warp import FieldGrid, Warp, apply_grid
from rotflow.warp import svf
from rotflow.warp.field import _mean_edge

SMALL = dict(max_nodes=16**3)


@pytest.fixture(scope="module")
def sphere():
    return shapes.icosphere(1)


@pytest.fixture(scope="module")
def bent():
    p0, faces = shapes.icosphere(2)
    p0 = p0 * [2.0, 0.7, 0.7]
    p1 = shapes.bend(p0, 0.5)
    return p0, p1, faces, Warp.between(p0, p1, faces=faces, max_nodes=40**3), _mean_edge(p0, faces)


def _rigid(r, x, t):
    m = svf.far_matrix(se.log(r, x), t)
    return m


@settings(max_examples=12, deadline=None)
@given(rotations3(), st.tuples(*[st.floats(-2, 2, allow_nan=False)] * 3), st.floats(-1.5, 1.5, allow_nan=False))
def test_a_rigid_motion_with_a_rigid_far_field_is_that_rigid_motion_everywhere(r, shift, t):
    axis, angle = so3.axis_angle_from_matrix(r)
    assume(angle < 0.9 * np.pi)  # away from the half turn, where the turning direction is a choice
    p0, faces = shapes.icosphere(1)
    p0 = p0 * [1.5, 1.0, 0.8] + [0.3, -0.2, 0.1]
    p1 = p0 @ r.T + np.asarray(shift)
    w = Warp.between(p0, p1, faces=faces, far="rigid", **SMALL)
    m = _rigid(r, np.asarray(shift), t)
    rng = np.random.default_rng(0)
    y = np.concatenate([p0, rng.uniform(-15, 15, (200, 3))])  # inside and outside the field grid
    expected = y @ m[:3, :3].T + m[:3, 3]
    assert np.abs(w.map_points(y, t) - expected).max() < 1e-9
    assert np.abs(w.velocity(y) - (np.cross(se.log(r, np.asarray(shift))[:3], y) + se.log(r, np.asarray(shift))[3:])).max() < 1e-9
    assert w.residual(t).max() < 1e-9
    assert np.allclose(w.grid(t).far, m, atol=1e-12)


def test_a_translation_translates(sphere):
    p0, faces = sphere
    w = Warp.between(p0, p0 + [0.4, -0.1, 0.2], faces=faces, far="rigid", **SMALL)
    g = w.grid(0.5)
    assert np.abs(g.values - [0.2, -0.05, 0.1]).max() < 1e-12
    # with a still far field the shape and its surroundings translate, the far field stays; the
    # margin of one RMS radius (the unit sphere's) keeps the sphere's whole interior in the moving part
    # (the default, 0.4 of it, blends the sphere's centre into the far field)
    w = Warp.between(p0, p0 + [0.4, -0.1, 0.2], faces=faces, far="still", margin=1.0, **SMALL)
    assert np.abs(w.map_points(p0, 1.0) - (p0 + [0.4, -0.1, 0.2])).max() < 1e-3  # measured 2.5e-4 on this coarse grid
    far = np.array([[40.0, 0.0, 0.0], [0.0, -30.0, 5.0]])
    assert np.array_equal(w.map_points(far, 1.0), far)
    assert np.array_equal(w.velocity(far), np.zeros((2, 3)))


@pytest.mark.parametrize("far", ["still", "rigid"])
def test_identical_shapes_give_the_identity(sphere, far):
    p0, faces = sphere
    w = Warp.between(p0, p0, faces=faces, far=far, **SMALL)
    tol = 0.0 if far == "still" else 1e-14  # the rigid fit of a shape to itself is the identity to rounding
    assert np.abs(w.grid(0.8).values).max() <= tol
    assert np.abs(w.grid(0.8).far - np.eye(4)).max() <= tol
    for t, g in w.inverse_grids([0.0, 0.5, 1.0]):
        assert np.abs(g.values).max() <= tol
    assert w.residual(1.0).max() <= tol


def test_the_field_carries_the_vertices_to_the_flow_within_the_stated_residual(bent):
    p0, p1, faces, w, edge = bent
    for t in (0.25, 0.5, 1.0):
        r = w.residual(t)
        assert r.max() < 0.2 * edge, (t, r.max() / edge)
    assert np.allclose(w.flow.positions(1.0), p1)
    # and the field is not the identity: the vertices do move by the bend
    assert np.abs(w.map_points(p0, 1.0) - p0).max() > 2 * edge


def test_the_group_property_and_the_inverse(bent):
    p0, p1, faces, w, edge = bent
    for s, t in [(0.3, 0.5), (0.5, 0.5), (-0.4, 1.0)]:
        a = apply_grid(w.grid(s), apply_grid(w.grid(t), p0))
        assert np.abs(a - w.map_points(p0, s + t)).max() < 0.05 * edge, (s, t)
    for t in (0.5, 1.0):
        assert np.abs(apply_grid(w.grid(-t), w.map_points(p0, t)) - p0).max() < 0.05 * edge
        assert np.abs(apply_grid(w.grid(t), w.map_points(p0, -t)) - p0).max() < 0.05 * edge
    # the grid's composition of grids is the composition of the maps
    g = svf.compose(w.grid(0.5), w.grid(0.25))
    assert np.abs(apply_grid(g, p0) - w.map_points(p0, 0.75)).max() < 0.05 * edge


def test_inverse_grids_step_by_composition_and_agree_with_the_direct_exponential(bent):
    p0, p1, faces, w, edge = bent
    times = np.linspace(0.0, 1.0, 6)
    seen = []
    for t, g in w.inverse_grids(times):
        seen.append(t)
        x = w.flow.positions(t)
        assert np.abs(apply_grid(g, x) - p0).max() < 0.2 * edge
        assert np.abs(g.values - w.grid(-t).values).mean() < 0.01 * edge
        assert np.allclose(g.far, np.eye(4))
    assert seen == list(times)
    # uneven times: each by scaling and squaring, the same as grid(-t)
    for t, g in w.inverse_grids([0.7, 0.1, 0.35]):
        assert np.array_equal(g.values, w.grid(-t).values)
    # even to 1e-9 of the unit time counts as even, also for times all below 1: [0, 0.2, 0.4 + 5e-10] steps by
    # composition, as [0, 0.2, 0.4] does (its last grid is not the direct exponential's)
    near = [g.values for _, g in w.inverse_grids([0.0, 0.2, 0.4 + 5e-10])]
    even = [g.values for _, g in w.inverse_grids([0.0, 0.2, 0.4])]
    assert np.array_equal(near[2], even[2]) and not np.array_equal(even[2], w.grid(-0.4).values)


def test_the_velocity_blends_into_the_far_field(bent):
    p0, p1, faces, w, edge = bent
    c = p0.mean(axis=0)
    far_points = c + np.array([[3 * w.margin + 5, 0, 0], [0, 0, -(3 * w.margin + 5)]])
    assert np.array_equal(w.velocity(far_points), np.zeros((2, 3)))
    # at a vertex the velocity is a blend of its neighbours' screws, close to its own
    v0 = np.cross(w.twists[:, :3], p0) + w.twists[:, 3:]
    assert np.abs(w.velocity(p0) - v0).max() < 0.3 * np.abs(v0).max()


def test_the_screws_are_the_flow(bent):
    """exp(t xi_i) x0_i is the flow's helix (so the centres sit on the paths)."""
    p0, p1, faces, w, edge = bent
    for t in (0.3, 1.0):
        r, x = se.exp(t * w.twists)
        assert np.abs(np.einsum("nij,nj->ni", r, p0) + x - w.flow.positions(t)).max() < 1e-9


def test_given_frames_and_bad_options(sphere):
    p0, faces = sphere
    r = so3.matrix_from_axis_angle([0.0, 0.0, 1.0], 0.5)
    w = Warp.between(p0, p0 @ r.T, frames0=np.broadcast_to(np.eye(3), (len(p0), 3, 3)),
                     frames1=np.broadcast_to(r, (len(p0), 3, 3)), far="rigid", **SMALL)
    assert w.residual(1.0).max() < 1e-9
    with pytest.raises(ValueError, match="far"):
        Warp.between(p0, p0, far="elastic")
    with pytest.raises(ValueError, match="points0"):
        Warp.between(p0[:, :2], p0[:, :2])
    with pytest.raises(ValueError, match="margin"):
        Warp.between(p0, p0, margin=-1.0)
    with pytest.raises(ValueError, match="spacing"):
        Warp.between(p0, p0, spacing=0.0)


def test_the_grid_respects_max_nodes_and_covers_the_paths(bent):
    p0, p1, faces, w, edge = bent
    assert np.prod(w.shape) <= 40**3
    hi = w.origin + (np.asarray(w.shape) - 1) * w.spacing
    c = w.centres
    assert np.all(c.min(axis=0) - 2 * w.margin >= w.origin - 1e-9)
    assert np.all(c.max(axis=0) + 2 * w.margin <= hi + 1e-9)
    assert np.allclose(w.spacing, w.spacing[0])


def test_the_node_twists_are_the_exact_field_near_the_shape_and_close_to_it_elsewhere(bent):
    """The levels (strides 8, 4, 2, 1) compute the twists exactly near the centres and where the field
    bends; elsewhere they are trilinear from a coarser level: within 5% of the largest speed (stated
    in rotflow.warp.field; measured 2%)."""
    p0, p1, faces, w, edge = bent
    idx = np.stack(np.meshgrid(*[np.arange(n) for n in w.shape], indexing="ij"), axis=-1).reshape(-1, 3)
    y = w.origin + idx * w.spacing
    exact = w.velocity(y)
    nodes = w._nodes.reshape(-1, 6)
    grid_u = np.cross(nodes[:, :3], y) + nodes[:, 3:]
    err = np.linalg.norm(grid_u - exact, axis=1)
    speed = np.linalg.norm(exact, axis=1).max()
    assert err.max() < 0.05 * speed
    from scipy.spatial import cKDTree

    d, _ = cKDTree(w.centres).query(y)
    assert err[d < 1.5 * w.spacing[0]].max() < 1e-12  # exact next to the paths


def test_the_lever_damping_leaves_the_near_field_polyrigid_and_drops_the_lever_arms_far_away(bent):
    """lambda = 1 within LEVER_NEAR edges: where all k centres are that close, the field is the plain
    polyrigid fusion; far from the centres the damped field is an average of the centres' velocities
    (no faster than the fastest of them), where the undamped one's lever arms are faster."""
    from scipy.spatial import cKDTree

    p0, p1, faces, w, edge = bent
    r0, r1 = w.lever
    assert np.isclose(r0, 2.0 * edge) and np.isclose(r1, 0.5 * w.margin)
    plain = Warp.between(p0, p1, faces=faces, max_nodes=40**3, lever=np.inf)
    assert plain.lever == (np.inf, 0.0)
    rng = np.random.default_rng(1)
    c = p0.mean(axis=0)
    y = np.concatenate([p0, w.flow.positions(0.5), c + rng.uniform(-1, 1, (4000, 3)) * (np.ptp(p0, axis=0) / 2 + 2 * w.margin)])
    d, _ = cKDTree(w.centres).query(y, k=17)
    near = d[:, 15] <= r0  # the k = 16 nearest centres within r0
    assert near.sum() > len(p0)
    assert np.abs(w.velocity(y[near]) - plain.velocity(y[near])).max() < 1e-12
    # a wide margin (no blend into the far field within it): beyond r0 + r1 of every centre the
    # damped field is a weighted average of the centres' velocities, the plain one has lever arms
    wide = dict(faces=faces, margin=6.0, max_nodes=12**3)
    w, plain = Warp.between(p0, p1, **wide), Warp.between(p0, p1, lever=np.inf, **wide)
    r0, r1 = w.lever
    ctw = w._ctwists
    centre_speed = np.linalg.norm(np.cross(ctw[:, :3], w.centres) + ctw[:, 3:], axis=1).max()
    y = c + rng.uniform(-6, 6, (4000, 3))
    d = cKDTree(w.centres).query(y)[0]
    far = (d > r0 + r1) & (d < w.margin)
    assert far.sum() > 100
    assert np.linalg.norm(w.velocity(y[far]), axis=1).max() <= centre_speed * (1 + 1e-12)
    assert np.linalg.norm(plain.velocity(y[far]), axis=1).max() > 1.5 * centre_speed


@pytest.mark.parametrize("lever", [None, (0.0, 0.0), 0.1])
def test_damped_or_not_a_rigid_motion_with_a_rigid_far_field_stays_exact(sphere, lever):
    p0, faces = sphere
    r = so3.matrix_from_axis_angle(np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8]), 1.1)
    shift = np.array([0.4, 1.0, -0.3])
    w = Warp.between(p0 * [1.6, 1.0, 0.7], p0 * [1.6, 1.0, 0.7] @ r.T + shift, faces=faces, far="rigid", lever=lever, **SMALL)
    xi = se.log(r, shift)
    y = np.random.default_rng(2).uniform(-6, 6, (500, 3))
    assert np.abs(w.velocity(y) - (np.cross(xi[:3], y) + xi[3:])).max() < 1e-9
    m = svf.far_matrix(xi, 0.8)
    assert np.abs(w.map_points(y, 0.8) - (y @ m[:3, :3].T + m[:3, 3])).max() < 1e-9
    with pytest.raises(ValueError, match="lever"):
        Warp.between(p0, p0, faces=faces, lever=(-1.0, 0.0), **SMALL)


def _bent_pair(a, b):
    from pathlib import Path

    from rotflow.io import read_shape

    folder = Path(__file__).parent / "data" / "bent"
    s0, s1 = read_shape(folder / f"g01_bent{a}.vtk"), read_shape(folder / f"g01_bent{b}.vtk")
    return np.asarray(s0.points, np.float64), np.asarray(s1.points, np.float64), np.asarray(s0.faces, np.int64)


def _folds(w, p0, p1, faces):
    """Folded voxels of phi_1^-1 and phi_1 on an image grid of 1 voxel per mean edge, 2 margins around."""
    from rotflow.warp import jacobian_determinant

    h = _mean_edge(p0, faces)
    lo = np.minimum(p0.min(axis=0), p1.min(axis=0)) - 2 * w.margin
    hi = np.maximum(p0.max(axis=0), p1.max(axis=0)) + 2 * w.margin
    shape = tuple(int(n) for n in np.ceil((hi - lo) / h) + 1)
    affine = np.diag([h, h, h, 1.0])
    affine[:3, 3] = lo
    jb = jacobian_determinant(w.grid(-1.0), affine, shape)
    jf = jacobian_determinant(w.grid(1.0), affine, shape)
    return int((jb <= 0).sum()), int((jf <= 0).sum())


@pytest.mark.parametrize("pair", [("05", "06"), ("06", "07")])
def test_the_default_field_folds_no_voxel_on_bent_pairs(pair):
    """bent05-bent06 folded the forward map, bent06-bent07 the backward one (3950 and 1127 voxels in
    benchmarks/warp_quality.py) before the lever arms were damped and the margin halved; the
    undamped field with the old margin still folds on this coarse grid (so the grid can see folds)."""
    p0, p1, faces = _bent_pair(*pair)
    assert _folds(Warp.between(p0, p1, faces=faces), p0, p1, faces) == (0, 0)
    if pair == ("06", "07"):
        rms = float(np.sqrt(((p0 - p0.mean(axis=0)) ** 2).sum(axis=1).mean()))
        back, _ = _folds(Warp.between(p0, p1, faces=faces, margin=rms, lever=np.inf), p0, p1, faces)
        assert back > 0


def test_a_huge_margin_gives_a_finite_grid_not_an_error_from_inside_numpy():
    """margin=1e300 wrapped the grid's node counts to negative integers: "zero-size array" later."""
    p0, faces = shapes.icosphere(1)
    w = Warp.between(p0, p0 + [0.5, 0.0, 0.0], faces=faces, margin=1e300, max_nodes=16 ** 3)
    assert all(1 < n <= 16 for n in w.shape) and np.all(np.isfinite(w.spacing))
    assert np.isfinite(w.residual(1.0)).all()


def test_max_nodes_is_an_inclusive_cap_on_the_grid():
    """A grid of exactly ``max_nodes`` nodes keeps the asked spacing; one node fewer allowed coarsens it to fit."""
    p0, faces = shapes.icosphere(1)
    free = Warp.between(p0, 1.1 * p0, faces=faces, spacing=0.5, max_nodes=10**6)
    count = int(np.prod(free.shape))
    exact = Warp.between(p0, 1.1 * p0, faces=faces, spacing=0.5, max_nodes=count)
    assert exact.shape == free.shape and np.array_equal(exact.spacing, free.spacing)
    tight = Warp.between(p0, 1.1 * p0, faces=faces, spacing=0.5, max_nodes=count - 1)
    assert np.prod(tight.shape) <= count - 1 and np.all(tight.spacing > 0.5)
