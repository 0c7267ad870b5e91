"""rotflow.warp's defaults, its small maps and its refusals pinned to values computed by hand (fast, on
small grids: the first selection of tools/mutation.py for warp/)."""

from __future__ import annotations

import numpy as np
import pytest

from rotflow import se, shapes, so3
from rotflow.warp import FieldGrid, Warp, apply_grid, displacement_jacobian, jacobian_determinant, resample, voxel_world
from rotflow.warp import field as F
from rotflow.warp.svf import compose, evaluate, exponential, far_matrix, halvings, screw_step
from rotflow.warp.voxelise import dice, grid_for

SHIFT = np.array([0.5, 0.0, 0.0])


@pytest.fixture(scope="module")
def sphere():
    return shapes.icosphere(1)


def _edge(p, f):
    e = np.unique(np.sort(np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]]), axis=1), axis=0)
    return float(np.linalg.norm(p[e[:, 0]] - p[e[:, 1]], axis=1).mean())


# -- the defaults -------------------------------------------------------------------------------
def test_the_default_margin_lever_and_spacing(sphere):
    p0, faces = sphere
    p0 = 2.0 * p0 + [1.0, -3.0, 0.5]  # RMS radius 2 about the centroid
    w = Warp.between(p0, p0 + SHIFT, faces=faces, max_nodes=32**3)
    edge = _edge(p0, faces)
    assert F.MARGIN_RMS == 0.4 and F.LEVER_NEAR == 2.0 and F.LEVER_DECAY == 0.5
    assert np.isclose(w.margin, 0.4 * 2.0, rtol=1e-12)
    assert np.allclose(w.lever, (2.0 * edge, 0.5 * w.margin), rtol=1e-12)
    np.testing.assert_allclose(w.spacing, 0.5 * edge, rtol=1e-12)
    assert w.far == "still" and np.array_equal(w.twists.shape, (len(p0), 6))
    # the grid covers the centres plus 2 margins and 2 spacings on every side
    lo = w.centres.min(axis=0) - 2.0 * w.margin - 2.0 * w.spacing
    np.testing.assert_allclose(w.origin, lo, rtol=1e-12, atol=1e-12)
    hi = w.origin + (np.array(w.shape) - 1) * w.spacing
    assert np.all(hi >= w.centres.max(axis=0) + 2.0 * w.margin + 2.0 * w.spacing - 1e-9)
    assert np.all(hi < w.centres.max(axis=0) + 2.0 * w.margin + 3.0 * w.spacing + 1e-9)
    assert repr(w).startswith(f"Warp({len(p0)} vertices, {len(w.centres)} centres, grid {w.shape}")
    assert "far='still', margin=0.8)" in repr(w)


def test_options_replace_the_defaults(sphere):
    p0, faces = sphere
    w = Warp.between(p0, p0 + SHIFT, faces=faces, margin=0.7, spacing=(0.3, 0.4, 0.5), lever=0.25, max_nodes=40**3)
    assert w.margin == 0.7 and w.lever == (0.25, 0.0)
    np.testing.assert_allclose(w.spacing, [0.3, 0.4, 0.5])
    w2 = Warp.between(p0, p0 + SHIFT, faces=faces, lever=(np.inf, 0.0), max_nodes=16**3)
    assert w2.lever == (np.inf, 0.0)
    # a grid over max_nodes is coarsened until it fits
    small = Warp.between(p0, p0 + SHIFT, faces=faces, max_nodes=8**3)
    assert np.prod(small.shape) <= 8**3 and np.all(small.spacing > 0.5 * _edge(p0, faces))


def test_centres_sample_each_helix(sphere):
    p0, faces = sphere
    still = Warp.between(p0, p0, faces=faces, max_nodes=16**3)
    assert len(still.centres) == len(p0)  # no motion: only each start
    w = Warp.between(p0, p0 + [3.0, 0.0, 0.0], faces=faces, samples=5, max_nodes=16**3)
    assert len(w.centres) == 5 * len(p0)  # a long path: every sample
    np.testing.assert_allclose(np.sort(w.centres[:, 0])[[0, -1]], [p0[:, 0].min(), p0[:, 0].max() + 3.0], atol=1e-12)
    one = Warp.between(p0, p0 + [3.0, 0.0, 0.0], faces=faces, samples=1, max_nodes=16**3)
    np.testing.assert_allclose(one.centres, p0, atol=1e-12)
    short = Warp.between(p0, p0 + [1e-3, 0.0, 0.0], faces=faces, samples=9, max_nodes=16**3)
    assert len(short.centres) == 2 * len(p0)  # a short path keeps its start and its end


def test_the_mean_edge_of_point_sets():
    pts = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 3.0, 0.0]])
    assert F._mean_edge(pts, None) == pytest.approx((1.0 + 1.0 + 3.0) / 3, rel=1e-12)
    faces = np.array([[0, 1, 2]])
    assert F._mean_edge(pts, faces) == pytest.approx((1.0 + 3.0 + np.sqrt(10.0)) / 3, rel=1e-12)
    assert F._mean_edge(pts[:1], None) == 0.0


def test_the_flow_twists_are_the_screws(sphere):
    p0, faces = sphere
    r = so3.matrix_from_axis_angle(np.array([0.0, 0.0, 1.0]), 0.8)
    p1 = p0 @ r.T + [0.2, 0.1, 0.3]
    w = Warp.between(p0, p1, faces=faces, far="rigid", max_nodes=16**3)
    want = se.log(r, np.array([0.2, 0.1, 0.3]))
    np.testing.assert_allclose(w.twists, np.broadcast_to(want, w.twists.shape), atol=1e-9)
    np.testing.assert_allclose(w.velocity([[0.0, 0.0, 0.0], [50.0, 0.0, 0.0]]),
                               [want[3:], np.cross(want[:3], [50.0, 0.0, 0.0]) + want[3:]], atol=1e-9)
    assert w.residual(1.0).max() < 1e-6
    np.testing.assert_allclose(w.map_points([[40.0, 0.0, 0.0]], 1.0), [[40.0, 0.0, 0.0] @ r.T + [0.2, 0.1, 0.3]], atol=1e-9)


def test_a_still_far_field_is_still_far_away(sphere):
    p0, faces = sphere
    w = Warp.between(p0, p0 + [0.0, 0.0, 2.0], faces=faces, max_nodes=16**3)
    np.testing.assert_allclose(w.velocity([[0.0, 0.0, 0.0], [100.0, 0.0, 0.0]]), [[0.0, 0.0, 2.0], [0.0, 0.0, 0.0]], atol=1e-12)
    # within one margin of the nearest centre the deviation is whole; beyond two it is gone
    near = p0[0] * (1.0 + 0.5 * w.margin)
    np.testing.assert_allclose(w.velocity([near]), [[0.0, 0.0, 2.0]], atol=1e-9)
    far = p0[0] * (1.0 + 2.5 * w.margin)
    np.testing.assert_allclose(w.velocity([far]), [[0.0, 0.0, 0.0]], atol=1e-12)


def test_grids_and_inverse_grids(sphere):
    p0, faces = sphere
    w = Warp.between(p0, p0 + [1.0, 0.0, 0.0], faces=faces, far="rigid", max_nodes=16**3)
    g = w.grid(-0.5)
    assert w.grid(-0.5) is g  # cached
    np.testing.assert_allclose(g.values, np.broadcast_to([-0.5, 0.0, 0.0], g.values.shape), atol=1e-12)
    np.testing.assert_allclose(g.far[:3, 3], [-0.5, 0.0, 0.0], atol=1e-12)
    got = [(t, float(gr.values[..., 0].mean())) for t, gr in w.inverse_grids([0.0, 0.5, 1.0])]
    assert [t for t, _ in got] == [0.0, 0.5, 1.0]
    np.testing.assert_allclose([v for _, v in got], [0.0, -0.5, -1.0], atol=1e-9)
    uneven = list(w.inverse_grids([0.2, 1.0]))
    np.testing.assert_allclose(uneven[1][1].far[:3, 3], [-1.0, 0.0, 0.0], atol=1e-12)
    assert list(w.inverse_grids([])) == []
    steps = list(w.inverse_grids(np.linspace(0.0, 1.0, 4)))
    np.testing.assert_allclose(steps[-1][1].far[:3, 3], [-1.0, 0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(steps[-1][1].values[..., 0], -1.0, atol=1e-9)


def test_grid_caches_by_the_time_s_value(sphere):
    """The cached grid is keyed on t's value when asked: a 0-d array reused for another time gets
    that time's grid (a translation by (1, 0, 0): phi_t displaces by (t, 0, 0))."""
    p0, faces = sphere
    w = Warp.between(p0, p0 + [1.0, 0.0, 0.0], faces=faces, far="rigid", max_nodes=16**3)
    t = np.array(0.25)
    np.testing.assert_allclose(w.grid(t).values[..., 0], 0.25, atol=1e-12)
    t[()] = 0.75
    np.testing.assert_allclose(w.grid(t).values[..., 0], 0.75, atol=1e-12)


def test_evenly_spaced_inverse_grids_take_one_exponential_for_the_step(sphere, monkeypatch):
    """Three or more evenly spaced times: the step's exponential and the first time's, then compositions;
    two times or uneven ones: one exponential per time (of -t, the backward map)."""
    p0, faces = sphere
    w = Warp.between(p0, p0 + [1.0, 0.0, 0.0], faces=faces, far="rigid", max_nodes=16**3)
    calls = []
    exp = F.exponential
    monkeypatch.setattr(F, "exponential", lambda *a: calls.append(a[-1]) or exp(*a))
    for times, want in (([0.0, 0.25, 0.5, 0.75], [-0.25, 0.0]), ([1.0, 0.5, 0.0], [0.5, -1.0]),
                        (np.linspace(0.2, 1.0, 4), [-0.8 / 3, -0.2]), ([0.0, 0.25, 1.0], [0.0, -0.25, -1.0]),
                        ([0.0, 1.0], [0.0, -1.0])):
        calls.clear()
        got = list(w.inverse_grids(times))
        np.testing.assert_allclose(calls, want, rtol=1e-12, atol=0)
        np.testing.assert_allclose([g.far[0, 3] for _, g in got], -np.asarray(times), atol=1e-12)


def test_the_neighbourhood_radius_is_the_distance_of_the_k_plus_first_centre(sphere):
    """_twists_at's radius is d_{k+1}, the distance of the (k+1)-th nearest centre, wherever the nearest
    is within 2 margins (even when that one is further), and inf beyond (the far field)."""
    p0, faces = sphere
    w = Warp.between(p0, p0 + [1.0, 0.0, 0.0], faces=faces, samples=3, k=4, max_nodes=16**3)
    ray = np.array([1.0, 0.3, -0.2]) / np.linalg.norm([1.0, 0.3, -0.2])
    points = np.array([[0.0, 0.0, 0.0]] + [ray * (2.0 + f * w.margin) for f in (0.1, 0.9, 1.6, 1.95, 2.1, 4.0)])
    d = np.sort(np.linalg.norm(points[:, None] - w.centres[None], axis=2), axis=1)
    near = d[:, 0] < 2.0 * w.margin
    assert near.sum() >= 3 and (~near).sum() >= 2 and (d[near, 4] > 2.0 * w.margin).any()
    _, rad = w._twists_at(points, radius=True)
    np.testing.assert_allclose(rad[near], d[near, 4], rtol=1e-12)
    assert np.isinf(rad[~near]).all()


def test_identical_shapes_give_the_identity(sphere):
    p0, faces = sphere
    w = Warp.between(p0, p0, faces=faces, max_nodes=16**3)
    assert float(np.abs(w.grid(1.0).values).max()) == 0.0
    assert np.array_equal(w.map_points(p0, 0.7), p0)


@pytest.mark.parametrize("kwargs, match", [
    ({"far": "elastic"}, "far: expected one of"),
    ({"samples": 0}, "samples and k must be at least 1"),
    ({"k": 0}, "samples and k must be at least 1"),
    ({"max_nodes": 7}, "max_nodes at least 8"),
    ({"margin": 0.0}, "margin: expected a positive length"),
    ({"margin": np.inf}, "margin: expected a positive length"),
    ({"spacing": -1.0}, "spacing: expected positive lengths"),
    ({"lever": (-1.0, 0.0)}, "lever: expected"),
    ({"lever": (1.0, np.inf)}, "lever: expected"),
    ({"margin": 1e308}, "field grid's extent is not finite"),
])
def test_between_refuses_bad_options(sphere, kwargs, match):
    p0, faces = sphere
    with pytest.raises(ValueError, match=match):
        Warp.between(p0, p0 + SHIFT, faces=faces, **kwargs)


def test_between_refuses_points_that_are_not_3d(sphere):
    p0, faces = sphere
    with pytest.raises(ValueError, match="expected two"):
        Warp.between(p0[:, :2], p0[:, :2])
    with pytest.raises(ValueError, match="expected two"):
        Warp.between(p0, p0[:-1])


# -- the scaling and squaring ---------------------------------------------------------------------
def test_far_matrix_and_halvings():
    np.testing.assert_allclose(far_matrix([0.0, 0.0, 0.0, 1.0, 2.0, 3.0], 0.5)[:3, 3], [0.5, 1.0, 1.5])
    m = far_matrix([0.0, 0.0, np.pi / 2, 0.0, 0.0, 0.0], 1.0)
    np.testing.assert_allclose(m, [[0, -1, 0, 0], [1, 0, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]], atol=1e-15)
    tw = np.zeros((2, 2, 2, 6))
    tw[..., 3] = 1.0  # a unit translation along x
    assert halvings(tw, np.zeros(3), np.full(3, 0.5), 1.0) == 3  # 1 / 2^3 <= 0.25 * 0.5
    assert halvings(tw, np.zeros(3), np.full(3, 0.5), -1.0) == 3
    assert halvings(tw, np.zeros(3), np.full(3, 0.5), 0.125) == 0
    assert halvings(tw, np.zeros(3), np.array([0.5, 4.0, 4.0]), 1.0, max_step=0.5) == 2  # the smallest spacing
    assert halvings(np.zeros((2, 2, 2, 6)), np.zeros(3), np.ones(3), 1.0) == 0
    tw[0, 0, 0, 3] = np.inf
    with pytest.raises(ValueError, match="the velocity field is not finite"):
        halvings(tw, np.zeros(3), np.ones(3), 1.0)


def test_screw_step_compose_and_evaluate():
    tw = np.zeros((2, 2, 2, 6))
    tw[..., 2] = np.pi  # a half turn about z through the origin
    g = screw_step(np.zeros(3), np.ones(3), tw, tw[0, 0, 0], 1.0)
    np.testing.assert_allclose(g.node(1, 0, 0) + g.values[1, 0, 0], [-1.0, 0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(g.far, far_matrix(tw[0, 0, 0], 1.0), atol=1e-15)
    half = screw_step(np.zeros(3), np.ones(3), tw, tw[0, 0, 0], 0.5)
    np.testing.assert_allclose(half.node(1, 0, 0) + half.values[1, 0, 0], [0.0, 1.0, 0.0], atol=1e-12)
    shift = np.zeros((2, 2, 2, 3))
    shift[..., 0] = 0.25
    far = np.eye(4)
    far[0, 3] = 0.25
    s = FieldGrid(np.zeros(3), np.ones(3), shift, far)
    ss = compose(s, s)
    np.testing.assert_allclose(ss.values[..., 0], 0.5)
    np.testing.assert_allclose(ss.values[..., 1:], 0.0)
    assert ss.far[0, 3] == 0.5
    d = np.zeros((2, 2, 2, 3))
    d[1, :, :, 0] = 1.0  # x displaced by x inside, the identity outside
    grid = FieldGrid(np.zeros(3), np.ones(3), d, np.eye(4))
    assert evaluate(grid, [[0.5, 0.5, 0.5], [3.0, 0.0, 0.0]]).tolist() == [[1.0, 0.5, 0.5], [3.0, 0.0, 0.0]]
    assert evaluate(grid, np.zeros((2, 1, 3))).shape == (2, 1, 3)
    assert apply_grid(grid, [[0.25, 0.0, 1.0]]).tolist() == [[0.5, 0.0, 1.0]]


def test_exponential_of_a_rotation_field():
    tw = np.zeros((3, 3, 3, 6))
    tw[..., 2] = 1.0  # unit angular speed about z
    g = exponential(np.full(3, -1.0), np.ones(3), tw, tw[0, 0, 0], np.pi / 2)
    np.testing.assert_allclose(g.node(2, 1, 1) + g.values[2, 1, 1], [0.0, 1.0, 0.0], atol=1e-9)  # (1, 0, 0) a quarter on
    np.testing.assert_allclose(g.far, far_matrix(tw[0, 0, 0], np.pi / 2), atol=1e-15)
    back = exponential(np.full(3, -1.0), np.ones(3), tw, tw[0, 0, 0], -np.pi / 2)
    np.testing.assert_allclose(back.node(2, 1, 1) + back.values[2, 1, 1], [0.0, -1.0, 0.0], atol=1e-9)


def test_field_grid_nodes():
    g = FieldGrid(np.ones(3), np.full(3, 0.5), np.zeros((3, 1, 2, 3)), np.eye(4))
    assert g.shape == (3, 1, 2)
    assert g.node(1, 0, 1).tolist() == [1.5, 1.0, 1.5]
    assert g.node([0, 2], 0, 0).tolist() == [[1.0, 1.0, 1.0], [2.0, 1.0, 1.0]]


# -- images -----------------------------------------------------------------------------------------
def test_voxel_world_and_resample_by_a_shift():
    assert voxel_world(np.diag([2.0, 2.0, 2.0, 1.0]), (2, 1, 1))[:, 0, 0].tolist() == [[0.0, 0.0, 0.0], [2.0, 0.0, 0.0]]
    vol = np.arange(27.0).reshape(3, 3, 3)
    back = np.eye(4)
    back[0, 3] = 1.0  # read one voxel further along x
    g = FieldGrid(np.full(3, 50.0), np.ones(3), np.zeros((1, 1, 1, 3)), back)
    assert resample(vol, np.eye(4), g)[:, 0, 0].tolist() == [9.0, 18.0, 0.0]
    assert resample(vol, np.eye(4), g, order=3)[:2, 1, 1].round(9).tolist() == [13.0, 22.0]
    assert resample(vol.astype(np.int16), np.eye(4), g).dtype == np.float32
    assert resample(vol, np.eye(4), g).dtype == np.float64
    labels = resample(vol.astype(np.int32), np.eye(4), g, labels=True)
    assert labels.dtype == np.int32 and labels[:, 0, 0].tolist() == [9, 18, 0]
    out = np.empty((3, 3, 3))
    assert resample(vol, np.eye(4), g, out=out) is out
    for kwargs, match in (({"order": 2}, "order: expected 1 or 3"), ({"out": np.empty((3, 3, 3), np.float32)}, "out: expected")):
        with pytest.raises(ValueError, match=match):
            resample(vol, np.eye(4), g, **kwargs)
    with pytest.raises(ValueError, match="labels must be integers or booleans"):
        resample(vol, np.eye(4), g, labels=True)
    with pytest.raises(ValueError, match="expected a 3D array"):
        resample(vol[0], np.eye(4), g)
    with pytest.raises(ValueError, match="the voxel-to-world matrix is singular"):
        resample(vol, np.diag([1.0, 0.0, 1.0, 1.0]), g)
    with pytest.raises(ValueError, match="expected a finite 4x4 matrix"):
        resample(vol, np.eye(3), g)


def test_jacobians_of_scalings():
    far = np.diag([2.0, 2.0, 2.0, 1.0])  # a scaling by 2 everywhere
    g = FieldGrid(np.full(3, 50.0), np.ones(3), np.zeros((1, 1, 1, 3)), far)
    np.testing.assert_allclose(jacobian_determinant(g, np.diag([10.0, 10.0, 10.0, 1.0]), (3, 3, 4)), 8.0, rtol=1e-12)
    with pytest.raises(ValueError, match="each axis needs at least 2 voxels"):
        jacobian_determinant(g, np.eye(4), (3, 1, 3))
    idx = np.stack(np.meshgrid(*[np.arange(6.0)] * 3, indexing="ij"), axis=-1)
    u = 0.1 * (2.0 * idx) * [1.0, 2.0, 3.0]  # 2 mm voxels stretched by 10%, 20%, 30%
    np.testing.assert_allclose(displacement_jacobian(u, np.diag([2.0, 2.0, 2.0, 1.0])), 1.1 * 1.2 * 1.3, rtol=1e-12)
    q = (idx ** 2)[..., [0, 0, 0]] * [0.01, 0.0, 0.0]  # u_x = 0.01 i^2: d u_x / d x = 0.02 i / h
    jac = displacement_jacobian(q, np.eye(4))
    np.testing.assert_allclose(jac[:, 2, 2], 1.0 + 0.02 * np.arange(6.0), rtol=1e-12)
    assert displacement_jacobian(np.zeros((1, 2, 3, 3)), np.eye(4)).tolist() == np.ones((1, 2, 3)).tolist()
    with pytest.raises(ValueError, match=r"displacement: expected \(X, Y, Z, 3\)"):
        displacement_jacobian(np.zeros((2, 2, 2)), np.eye(4))


def test_grid_for_and_dice():
    affine, shape = grid_for([[0, 0, 0], [1, 2, 3]], 0.5, 1.0)
    assert shape == (7, 9, 11) and affine[:3, 3].tolist() == [-1.0, -1.0, -1.0]
    assert np.array_equal(affine, np.diag([0.5, 0.5, 0.5, 1.0]) + np.array([[0, 0, 0, -1.0]] * 3 + [[0, 0, 0, 0]]))
    assert grid_for([[0, 0, 0], [1, 1, 1]], [0.5, 1.0, 0.25], 0.0)[1] == (3, 2, 5)
    for args, match in ((([[0, 0]], 1.0, 0.0), "points must be"), (([[0, 0, 0]], 0.0, 0.0), "spacing must be positive"),
                        (([[0, 0, 0]], 1.0, -1.0), "margin must be >= 0")):
        with pytest.raises(ValueError, match=match):
            grid_for(*args)
    a = np.zeros((4, 4, 4), np.uint8)
    a[:2] = 1
    b = np.zeros((4, 4, 4), np.uint8)
    b[1:3] = 7
    assert dice(a, b) == 0.5 and dice(a, a) == 1.0 and dice(np.zeros(3), np.zeros(3)) == 1.0
    with pytest.raises(ValueError, match="label images differ in shape"):
        dice(a, b[:3])


def test_slabs_give_the_whole_volume_result(monkeypatch):
    """Cubic resampling and both Jacobians work in slabs of voxels: slabs of 1, 2 and 3 x-planes give
    what one slab gives (the slabs' halos and their ends)."""
    import importlib

    R = importlib.import_module("rotflow.warp.resample")  # the module (the package exports the function)
    rng = np.random.default_rng(5)
    g = FieldGrid(np.full(3, -0.5), np.full(3, 2.0), 0.3 * rng.normal(size=(6, 5, 5, 3)), np.eye(4))
    shape = (9, 7, 6)
    affine = np.diag([1.1, 1.2, 0.9, 1.0])
    affine[:3, 3] = [0.2, -0.1, 0.3]
    vol = rng.random(shape)
    u = 0.2 * rng.normal(size=shape + (3,))
    whole = (resample(vol, affine, g, order=3), jacobian_determinant(g, affine, shape), displacement_jacobian(u, affine))
    for planes in (1, 2, 3):
        monkeypatch.setattr(R, "_SLAB_VOXELS", planes * 7 * 6)
        np.testing.assert_allclose(resample(vol, affine, g, order=3), whole[0], rtol=0, atol=1e-12)
        np.testing.assert_allclose(jacobian_determinant(g, affine, shape), whole[1], rtol=0, atol=1e-12)
        np.testing.assert_allclose(displacement_jacobian(u, affine), whole[2], rtol=0, atol=1e-12)
    # the whole-volume results themselves: central differences of phi, ITK's fourth-order stencil inside
    y = voxel_world(affine, shape)
    phi = apply_grid(g, y.reshape(-1, 3)).reshape(y.shape)
    d = [np.gradient(phi, axis=a) for a in range(3)]
    want = np.einsum("...i,...i->...", d[0], np.cross(d[1], d[2])) / np.linalg.det(affine[:3, :3])
    np.testing.assert_allclose(whole[1], want, rtol=1e-10, atol=1e-12)
    i = 4
    du = (8.0 * (u[i + 1] - u[i - 1]) - (u[i + 2] - u[i - 2])) / 12.0  # d u / d i at x-plane 4
    assert whole[2].shape == shape
    dj = (8.0 * (u[i, 3:-1] - u[i, 1:-3]) - (u[i, 4:] - u[i, :-4])) / 12.0
    dk = (8.0 * (u[i, :, 3:-1] - u[i, :, 1:-3]) - (u[i, :, 4:] - u[i, :, :-4])) / 12.0
    inner = np.stack([du[2:-2, 2:-2], dj[:, 2:-2], dk[2:-2]], axis=-1)  # (component, index axis), fourth-order
    jac = inner @ np.linalg.inv(affine[:3, :3]) + np.eye(3)
    np.testing.assert_allclose(whole[2][i, 2:-2, 2:-2], np.linalg.det(jac), rtol=1e-10)


def test_the_blend_into_the_far_field_is_a_smoothstep_of_the_nearest_distance(sphere):
    p0, faces = sphere
    w = Warp.between(p0, p0 + [0.0, 0.0, 2.0], faces=faces, max_nodes=16**3)
    c = w.centres
    y = np.array([[1.0 + s * w.margin, 0.1, 0.2] for s in (1.1, 1.3, 1.5, 1.7, 1.9)])
    d1 = np.min(np.linalg.norm(y[:, None] - c[None], axis=2), axis=1)
    x = np.clip((d1 - w.margin) / w.margin, 0.0, 1.0)
    assert np.all((x > 0) & (x < 1))
    beta = x * x * (3.0 - 2.0 * x)
    np.testing.assert_allclose(w.velocity(y), np.outer(1.0 - beta, [0.0, 0.0, 2.0]), atol=1e-12)
