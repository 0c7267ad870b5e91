"""rotflow.warp.voxelise: label images of closed meshes on (oblique) image grids, and Dice."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from rotflow import shapes
from rotflow.warp.voxelise import dice, grid_for, voxelise

import pyvista as pv


def _sphere(r=3.0, k=5):
    p, f = shapes.icosphere(k)
    return p * r, f


def _oblique(spacing=(0.23, 0.31, 0.19), angle=(0.4, -0.7, 1.1), reflect=False):
    a = np.eye(4)
    m = Rotation.from_rotvec(angle).as_matrix() @ np.diag(spacing)
    if reflect:
        m = m @ np.diag([-1.0, 1.0, 1.0])
    a[:3, :3] = m
    return a


def _centred(a, shape, centre=(0.0, 0.0, 0.0)):
    """Move the affine so that the grid's middle voxel is at ``centre``."""
    a = a.copy()
    mid = (np.asarray(shape) - 1) / 2.0
    a[:3, 3] = np.asarray(centre) - a[:3, :3] @ mid
    return a


def test_sphere_volume_matches_the_ball_and_the_mesh():
    r = 3.0
    p, f = _sphere(r)
    h = 0.05
    affine, shape = grid_for(p, h, 2 * h)
    lab = voxelise(p, f, affine, shape)
    assert lab.dtype == np.uint8 and set(np.unique(lab)) == {0, 1}
    vol = lab.sum() * h**3
    mesh_volume = pv.PolyData.from_regular_faces(p, f).volume  # the polyhedron's own volume (VTK)
    ball = 4.0 / 3.0 * np.pi * r**3
    assert abs(vol - mesh_volume) < 2e-3 * mesh_volume
    assert abs(vol - ball) < 3e-3 * ball  # the inscribed polyhedron is ~0.1 % smaller than the ball


def test_sphere_voxels_inside_and_outside_by_distance():
    # independent of VTK: centres clearly inside the polyhedron (|x| < its inradius) are labelled,
    # centres outside the ball are not
    r = 3.0
    p, f = _sphere(r, 4)
    tri = p[f]
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    inradius = np.min(np.abs(np.einsum("ij,ij->i", n / np.linalg.norm(n, axis=1, keepdims=True), tri[:, 0])))
    shape = (40, 44, 37)
    affine = _centred(_oblique(spacing=(0.18, 0.17, 0.2)), shape, centre=(0.1, -0.2, 0.05))
    lab = voxelise(p, f, affine, shape)
    ijk = np.stack(np.meshgrid(*[np.arange(s) for s in shape], indexing="ij"), axis=-1).reshape(-1, 3)
    d = np.linalg.norm(ijk @ affine[:3, :3].T + affine[:3, 3], axis=1).reshape(shape)
    assert np.all(lab[d < inradius - 1e-6] == 1)
    assert np.all(lab[d > r + 1e-6] == 0)
    assert np.count_nonzero(lab) > 0.9 * np.count_nonzero(d < inradius)


@pytest.mark.parametrize("reflect", [False, True])
def test_oblique_affine_agrees_with_vtk_signed_distance(reflect):
    # a bent ellipsoid on an oblique, anisotropic (and reflected) grid, checked voxel by voxel
    # against VTK's other inside test (pyvista's select_interior_points: VTK's implicit signed distance) at the voxel centres in world space
    p, f = shapes.ellipsoid((2.0, 1.0, 0.7), 4)
    p = shapes.bend(p, 0.3, axis=0, up=2)
    shape = (30, 22, 26)
    affine = _centred(_oblique(reflect=reflect), shape)
    lab = voxelise(p, f, affine, shape)
    ijk = np.stack(np.meshgrid(*[np.arange(s) for s in shape], indexing="ij"), axis=-1).reshape(-1, 3)
    world = ijk @ affine[:3, :3].T + affine[:3, 3]
    sel = pv.PolyData(world).select_interior_points(pv.PolyData.from_regular_faces(p, f))  # signed distance
    inside = np.asarray(sel.point_data["selected_points"]).reshape(shape) != 0
    assert inside.sum() > 300
    assert np.count_nonzero(inside != (lab != 0)) <= 2  # voxel centres within rounding of the surface aside


def test_transforming_the_mesh_and_the_affine_gives_the_same_set():
    p, f = shapes.ellipsoid((2.0, 1.0, 0.7), 3)
    shape = (28, 20, 18)
    affine = _centred(_oblique(), shape)
    m = np.eye(4)
    m[:3, :3] = Rotation.from_rotvec([0.3, 0.9, -0.5]).as_matrix()
    m[:3, 3] = [5.0, -2.0, 7.0]
    a = voxelise(p, f, affine, shape)
    b = voxelise(p @ m[:3, :3].T + m[:3, 3], f, m @ affine, shape)
    assert a.sum() > 300
    assert np.count_nonzero(a != b) <= 2


def test_the_inputs_are_untouched_and_face_order_and_winding_do_not_matter():
    p, f = shapes.ellipsoid((2.0, 1.0, 0.7), 3)
    p0, f0 = p.copy(), f.copy()
    affine, shape = grid_for(p, 0.15, 0.3)
    a = voxelise(p, f, affine, shape)
    assert np.array_equal(p, p0) and np.array_equal(f, f0)  # never reordered or written into
    rng = np.random.default_rng(0)
    shuffled = f[rng.permutation(len(f))][:, ::-1]  # triangles in another order, all turned over
    b = voxelise(p, shuffled, affine, shape, value=7)
    assert set(np.unique(b)) == {0, 7}
    assert np.array_equal(a != 0, b != 0)


def test_value_and_bad_input():
    p, f = shapes.icosphere(2)
    affine, shape = grid_for(p, 0.2, 0.2)
    with pytest.raises(ValueError, match="closed"):
        voxelise(p, f[1:], affine, shape)
    with pytest.raises(ValueError, match="invertible"):
        voxelise(p, f, np.zeros((4, 4)), shape)
    with pytest.raises(ValueError, match="value"):
        voxelise(p, f, affine, shape, value=0)
    with pytest.raises(ValueError, match="outside"):
        voxelise(p, f + len(p), affine, shape)
    # a negative index (numpy's "from the end") is outside too, even -1
    with pytest.raises(ValueError, match=rf"faces index vertices outside 0\.\.{len(p) - 1}"):
        voxelise(p, np.where(f == 0, -1, f), affine, shape)
    with pytest.raises(ValueError, match="shape"):
        voxelise(p, f, affine, (3, 4))


def test_grid_for_covers_the_shape_with_the_margin():
    p, _ = shapes.ellipsoid((2.0, 1.0, 0.7), 2)
    affine, shape = grid_for(p + [10.0, -3.0, 1.0], (0.1, 0.2, 0.3), 0.5)
    lo = affine[:3, 3]
    hi = affine[:3, :3] @ (np.asarray(shape) - 1) + lo
    assert np.allclose(np.diag(affine[:3, :3]), [0.1, 0.2, 0.3]) and np.allclose(affine[3], [0, 0, 0, 1])
    assert np.allclose(lo, p.min(axis=0) + [10.0, -3.0, 1.0] - 0.5)
    assert np.all(hi >= p.max(axis=0) + [10.0, -3.0, 1.0] + 0.5 - 1e-9)
    assert np.all(hi < p.max(axis=0) + [10.0, -3.0, 1.0] + 0.5 + [0.1, 0.2, 0.3])
    with pytest.raises(ValueError):
        grid_for(p, 0.0, 0.1)
    with pytest.raises(ValueError):
        grid_for(p, 0.1, -1.0)


def test_dice():
    a = np.zeros((5, 5, 5), np.uint8)
    b = np.zeros((5, 5, 5), np.uint8)
    assert dice(a, b) == 1.0
    a[:2] = 1
    assert dice(a, b) == 0.0 and dice(a, a) == 1.0
    b[1:4] = 3
    assert dice(a, b) == pytest.approx(2 * 25 / (50 + 75))
    with pytest.raises(ValueError):
        dice(a, b[:4])
