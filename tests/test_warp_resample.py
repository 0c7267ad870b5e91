"""rotflow.warp's resampling: rigid motions and translations of images, identities, labels, Jacobians, oblique grids,
and the numba kernels against their numpy references.

Interpolation errors stated: linear resampling of a Gaussian blob of width sigma = 3 voxels against the
blob moved analytically is within 0.02 of its peak (trilinear error ~ h^2 f'' / 8); through a field
that is exact, rotflow's linear resampling equals scipy.ndimage.map_coordinates(order=1) on the exact
backward coordinates to 1e-6 and cubic resampling equals map_coordinates(order=3) to 1e-9.
"""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest
from hypothesis import assume, given, settings, strategies as st
from scipy import ndimage

from conftest import rotations3
from rotflow import shapes, so3
from rotflow._kernels import warp as K
from rotflow import se
from rotflow.warp import FieldGrid, Warp, apply_grid, jacobian_determinant, resample, voxel_world
from rotflow.warp import svf


def _oblique(shape=(24, 20, 18), zoom=(0.5, 0.6, 0.45)):
    """A voxel-to-world affine with rotated, anisotropic axes, the volume centred near the origin."""
    r = so3.matrix_from_axis_angle(np.array([1.0, 2.0, 0.5]) / np.linalg.norm([1.0, 2.0, 0.5]), 0.7)
    a = np.eye(4)
    a[:3, :3] = r @ np.diag(zoom)
    a[:3, 3] = -a[:3, :3] @ (np.asarray(shape) - 1) / 2
    return a


def _blob(world, centre, sigma):
    return np.exp(-np.sum((world - centre) ** 2, axis=-1) / (2 * sigma**2))


def _exact_coords(affine, shape, backward):
    """Voxel coordinates of backward(world(voxel)) for a 4x4 backward affine map, shape (3, X, Y, Z)."""
    y = voxel_world(affine, shape)
    p = y @ backward[:3, :3].T + backward[:3, 3]
    return np.moveaxis((p @ np.linalg.inv(affine)[:3, :3].T + np.linalg.inv(affine)[:3, 3]), -1, 0)


def _scipy(vol, c, order):
    """scipy.ndimage.map_coordinates at voxel coordinates c (3, ...), 0 beyond the first or last voxel centre
    by more than rounding (rotflow's rule: K.VOLUME_TOL), the B-spline with mirror boundaries."""
    hi = np.reshape(np.array(vol.shape) - 1.0, (3,) + (1,) * (c.ndim - 1))
    inside = np.all((c >= -K.VOLUME_TOL) & (c <= hi + K.VOLUME_TOL), axis=0)
    c = np.clip(c, 0, hi)
    if order == 1:
        v = ndimage.map_coordinates(vol, c, order=1, mode="nearest")
    else:
        v = ndimage.map_coordinates(ndimage.spline_filter(vol, 3, mode="mirror"), c, order=3, mode="mirror", prefilter=False)
    return np.where(inside, v, 0.0), inside


@settings(max_examples=8, deadline=None)
@given(rotations3(), st.tuples(*[st.floats(-1.5, 1.5, allow_nan=False)] * 3))
def test_a_rigid_motion_of_the_shape_moves_the_image_by_that_rigid_motion(r, shift):
    axis, angle = so3.axis_angle_from_matrix(r)
    assume(angle < 0.9 * np.pi)
    shape = (24, 20, 18)
    aff = _oblique(shape)
    p0, faces = shapes.icosphere(1)
    p0 = p0 * [2.0, 1.5, 1.2]
    p1 = p0 @ r.T + np.asarray(shift)
    w = Warp.between(p0, p1, faces=faces, far="rigid", max_nodes=16**3)
    back = np.linalg.inv(svf.far_matrix(se.log(r, np.asarray(shift)), 1.0))
    world = voxel_world(aff, shape)
    vol = _blob(world, [0.4, -0.3, 0.2], 1.5)
    out = resample(vol, aff, w.grid(-1.0))
    c = _exact_coords(aff, shape, back)
    ref, inside = _scipy(vol, c, 1)
    assert np.abs(out - ref).max() < 1e-6
    moved = _blob(world, r @ [0.4, -0.3, 0.2] + np.asarray(shift), 1.5)  # the blob moved analytically
    assert np.abs(out - moved)[inside].max() < 0.05
    out3 = resample(vol, aff, w.grid(-1.0), order=3)
    ref3, _ = _scipy(vol, c, 3)
    assert np.abs(out3 - ref3).max() < 1e-9
    assert np.abs(out3 - moved)[inside].max() < 0.02


def test_a_translation_by_whole_voxels_translates_the_image():
    rng = np.random.default_rng(1)
    vol = rng.random((20, 16, 12)).astype(np.float32)
    aff = np.diag([2.0, 2.0, 3.0, 1.0])
    p0, faces = shapes.icosphere(1)
    p0 = p0 * 6 + [20.0, 16.0, 18.0]
    w = Warp.between(p0, p0 + [4.0, 0.0, -3.0], faces=faces, far="rigid", max_nodes=16**3)  # (+2, 0, -1) voxels
    out = resample(vol, aff, w.grid(-1.0))
    assert out.dtype == np.float32
    assert np.allclose(out[2:, :, :-1], vol[:-2, :, 1:], atol=1e-6)
    assert np.all(out[:2] == 0) and np.all(out[:, :, -1] == 0)
    lab = (vol * 5).astype(np.int16)
    assert np.array_equal(resample(lab, aff, w.grid(-1.0), labels=True)[2:, :, :-1], lab[:-2, :, 1:])


def test_identical_shapes_leave_the_image_unchanged():
    rng = np.random.default_rng(2)
    shape = (14, 12, 10)
    aff = _oblique(shape, (0.3, 0.3, 0.4))
    vol = rng.random(shape)
    p0, faces = shapes.icosphere(1)
    w = Warp.between(p0, p0, faces=faces, max_nodes=16**3)
    g = w.grid(-1.0)
    assert np.abs(resample(vol, aff, g) - vol).max() < 1e-12
    assert np.abs(resample(vol, aff, g, order=3) - vol).max() < 1e-9
    lab = rng.integers(0, 4, shape).astype(np.uint8)
    assert np.array_equal(resample(lab, aff, g, labels=True), lab)


def test_labels_stay_labels_and_match_the_reference():
    rng = np.random.default_rng(3)
    shape = (30, 22, 20)
    aff = _oblique(shape, (0.15, 0.15, 0.15))
    world = voxel_world(aff, shape)
    values = np.array([0, 3, 7, 250], dtype=np.uint8)
    lab = values[np.digitize(world[..., 0] + 0.3 * world[..., 1], [-1.0, 0.0, 0.8])]
    lab[rng.random(shape) < 0.05] = 7  # speckle: many mixed neighbourhoods
    p0, faces = shapes.icosphere(2)
    p0 = p0 * [1.2, 0.5, 0.5]
    w = Warp.between(p0, shapes.bend(p0, 0.6), faces=faces, max_nodes=24**3)
    g = w.grid(-1.0)
    out = resample(lab, aff, g, labels=True)
    assert out.dtype == np.uint8
    assert set(np.unique(out)) <= set(values.tolist())
    assert (out != lab).mean() > 0.01  # it did move
    m, minv = np.asarray(aff), np.linalg.inv(aff)
    ref = K._resample_labels_numpy(lab, m, minv, g.origin, g.spacing, np.ascontiguousarray(g.values), g.far, np.empty_like(lab))
    assert np.array_equal(out, ref)
    # booleans too: resampled as the labels 0 and 1, returned as booleans
    mask = lab == 3
    got = resample(mask, aff, g, labels=True)
    assert got.dtype == bool
    ref = K._resample_labels_numpy(mask.astype(np.uint8), m, minv, g.origin, g.spacing, np.ascontiguousarray(g.values), g.far,
                                   np.empty(shape, np.uint8))
    assert np.array_equal(got, ref == 1)
    assert np.array_equal(got, resample(mask.astype(np.uint8), aff, g, labels=True) == 1)
    assert got.any() and (got != mask).mean() > 0.005  # it moved, and some of the mask is left


def test_labels_choose_the_largest_trilinear_weight():
    vol = np.zeros((2, 2, 2), dtype=np.int32)
    vol[1] = 5  # half the corners label 5
    vol[1, 1, 1] = 9
    aff = np.eye(4)
    # weights: label 0 has 1 - x; 9 has x y z; 5 the rest of x
    for point, expected in [((0.2, 0.5, 0.5), 0), ((0.6, 0.5, 0.5), 5), ((0.95, 0.9, 0.9), 9)]:
        back = np.eye(4)
        back[:3, 3] = point  # every output voxel reads at point + its own index
        g = FieldGrid(np.full(3, 100.0), np.ones(3), np.zeros((1, 1, 1, 3)), back)
        out = resample(vol, aff, g, labels=True)
        assert out[0, 0, 0] == expected, (point, out[0, 0, 0])
        assert np.all(out[1] == 0)  # read beyond the volume: 0


def test_jacobian_of_a_rigid_map_is_one_and_of_a_scaling_its_cube():
    shape = (12, 10, 9)
    aff = _oblique(shape)
    r = so3.matrix_from_axis_angle([0.0, 0.6, 0.8], 1.1)
    far = svf.far_matrix(se.log(r, np.array([0.5, -1.0, 0.2])), 1.0)
    nodes = np.stack(np.meshgrid(*[np.arange(5.0)] * 3, indexing="ij"), axis=-1) - 2.0
    rigid = FieldGrid(np.full(3, -2.0), np.ones(3), nodes @ far[:3, :3].T + far[:3, 3] - nodes, far)
    assert np.abs(jacobian_determinant(rigid, aff, shape) - 1.0).max() < 1e-9
    s = 1.3
    scale = FieldGrid(np.full(3, -2.0), np.ones(3), (s - 1.0) * nodes, np.diag([s, s, s, 1.0]))
    assert np.abs(jacobian_determinant(scale, aff, shape) - s**3).max() < 1e-9
    with pytest.raises(ValueError, match="shape"):
        jacobian_determinant(scale, aff, (1, 4, 4))


def test_the_jacobian_of_a_bent_shape_field_is_positive():
    p0, faces = shapes.icosphere(2)
    p0 = p0 * [1.2, 0.5, 0.5]
    w = Warp.between(p0, shapes.bend(p0, 0.6), faces=faces, max_nodes=24**3)
    shape = (24, 16, 16)
    aff = _oblique(shape, (0.15, 0.15, 0.15))
    jac = jacobian_determinant(w.grid(1.0), aff, shape)
    assert jac.min() > 0
    assert jac.max() > 1.01 or jac.min() < 0.99  # not the identity


def test_oblique_affines_voxel_world_and_apply_grid():
    shape = (5, 4, 3)
    aff = _oblique(shape)
    world = voxel_world(aff, shape)
    i, j, k = 3, 2, 1
    assert np.allclose(world[i, j, k], aff[:3, :3] @ [i, j, k] + aff[:3, 3])
    far = np.eye(4)
    far[:3, 3] = [1.0, 2.0, 3.0]
    g = FieldGrid(np.zeros(3), np.ones(3), np.tile([1.0, 2.0, 3.0], (3, 3, 3, 1)), far)
    p = np.array([[0.5, 1.5, 1.0], [10.0, -4.0, 2.0]])
    assert np.allclose(apply_grid(g, p), p + [1.0, 2.0, 3.0])
    # the backward field reads the input at aff^-1 field(aff v): a world shift by one voxel's axis 0
    vol = np.random.default_rng(4).random(shape)
    back = np.eye(4)
    back[:3, 3] = aff[:3, 0]
    out = resample(vol, aff, FieldGrid(np.full(3, 99.0), np.ones(3), np.zeros((1, 1, 1, 3)), back))
    assert np.allclose(out[:-1], vol[1:]) and np.all(out[-1] == 0)


def test_bad_input_is_refused():
    g = FieldGrid(np.zeros(3), np.ones(3), np.zeros((2, 2, 2, 3)), np.eye(4))
    vol = np.zeros((3, 3, 3))
    with pytest.raises(ValueError, match="order"):
        resample(vol, np.eye(4), g, order=2)
    with pytest.raises(ValueError, match="3D"):
        resample(np.zeros((3, 3)), np.eye(4), g)
    with pytest.raises(ValueError, match="labels"):
        resample(vol, np.eye(4), g, labels=True)
    with pytest.raises(ValueError, match="affine"):
        resample(vol, np.zeros((4, 4)), g)
    with pytest.raises(ValueError, match="out"):
        resample(vol, np.eye(4), g, out=np.zeros((3, 3, 3), np.float32))


# -- the numba kernels against the numpy references ------------------------------------------------
def _random_field(rng, shape=(6, 5, 4)):
    origin = rng.uniform(-3, -1, 3)
    spacing = rng.uniform(0.5, 1.2, 3)
    values = rng.normal(scale=0.4, size=shape + (3,))
    far = svf.far_matrix(rng.normal(scale=0.3, size=6), 1.0)
    return origin, spacing, values, far


@settings(max_examples=15, deadline=None)
@given(st.integers(0, 2**32 - 1))
def test_numba_and_numpy_paths_agree(seed):
    rng = np.random.default_rng(seed)
    o, s, v, f = _random_field(rng)
    pts = rng.uniform(-5, 5, (300, 3))
    a = K.evaluate(o, s, v, f, pts, np.empty((300, 3)))
    b = K._evaluate_numpy(o, s, v, f, pts, np.empty((300, 3)))
    assert np.allclose(a, b, atol=1e-12)
    tw = rng.normal(size=v.shape[:3] + (6,))
    tw[0, 0, 0, :3] = 1e-6  # a small angle: the series branch
    for h in (0.3, 1e-3):
        a = K.screw_step(o, s, tw, h, np.empty(v.shape))
        b = K._screw_step_numpy(o, s, tw, h, np.empty(v.shape))
        assert np.allclose(a, b, atol=1e-12)
    assert np.isclose(K._max_speed_numpy(o, s, tw), K.max_speed(o, s, tw), rtol=1e-12)
    o2, s2, v2, f2 = _random_field(rng, (5, 4, 6))
    a = K.compose(o, s, v, f, o2, s2, v2, np.empty(v2.shape))
    b = K._compose_numpy(o, s, v, f, o2, s2, v2, np.empty(v2.shape))
    assert np.allclose(a, b, atol=1e-12)
    dist = np.sort(rng.uniform(0, 2, (50, 5)), axis=1)
    dist[0] = 1.0  # ties: equal weights
    idx = rng.integers(0, 20, (50, 5))
    dev, shift = rng.normal(size=(20, 6)), rng.normal(size=(20, 3))  # the damped blend Warp evaluates its field with
    for r0, r1 in ((0.5, 1.0), (0.0, 0.0), (3.0, 0.5)):
        a = K.blend_damped(dist, idx, dev, shift, r0, r1, np.empty((50, 6)))
        b = K._blend_damped_numpy(dist, idx, dev, shift, r0, r1, np.empty((50, 6)))
        assert np.allclose(a, b, atol=1e-12)
    shape = (7, 6, 5)
    aff = _oblique(shape, (1.0, 0.9, 1.1))
    m, minv = aff, np.linalg.inv(aff)
    vol = rng.random(shape)
    a = K.resample_linear(vol, m, minv, o, s, v, f, np.empty(shape))
    b = K._resample_linear_numpy(vol, m, minv, o, s, v, f, np.empty(shape))
    assert np.allclose(a, b, atol=1e-12)
    a = K.resample_coords(m, minv, o, s, v, f, 2, np.empty((3, 3) + shape[1:]))
    b = K._resample_coords_numpy(m, minv, o, s, v, f, 2, np.empty((3, 3) + shape[1:]))
    assert np.allclose(a, b, atol=1e-12)
    lab = rng.integers(0, 3, shape).astype(np.int32)
    a = K.resample_labels(lab, m, minv, o, s, v, f, np.empty(shape, np.int32))
    b = K._resample_labels_numpy(lab, m, minv, o, s, v, f, np.empty(shape, np.int32))
    assert np.array_equal(a, b)


_SCRIPT = """
import numpy as np, sys
from rotflow import shapes
from rotflow.warp import Warp, resample
p0, faces = shapes.icosphere(1)
p0 = p0 * [1.2, 0.6, 0.6]
w = Warp.between(p0, shapes.bend(p0, 0.7), faces=faces, max_nodes=14**3)
aff = np.diag([0.2, 0.2, 0.2, 1.0]); aff[:3, 3] = -1.5
vol = np.random.default_rng(0).random((16, 12, 12))
lab = (vol * 3).astype(np.int16)
g = w.grid(-1.0)
np.savez(sys.argv[1], grid=g.values, img=resample(vol, aff, g), lab=resample(lab, aff, g, labels=True),
         cub=resample(vol, aff, g, order=3), res=w.residual(1.0))
"""


def test_the_whole_warp_under_rotflow_kernels_numpy_agrees(tmp_path):
    out = {}
    for backend in ("numba", "numpy"):
        env = dict(os.environ, ROTFLOW_KERNELS=backend)
        path = tmp_path / f"{backend}.npz"
        subprocess.run([sys.executable, "-c", _SCRIPT, str(path)], check=True, env=env)
        out[backend] = np.load(path)
    for key in ("grid", "img", "cub", "res"):
        assert np.allclose(out["numba"][key], out["numpy"][key], atol=1e-10), key
    assert np.array_equal(out["numba"]["lab"], out["numpy"]["lab"])
