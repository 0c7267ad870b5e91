"""Frames from data: curves, meshes, neighbourhood rotations, validation."""

import numpy as np
import pytest
from hypothesis import assume, given, strategies as st
from scipy.spatial.transform import Rotation

from rotflow import curve_frames, mesh_frames, neighbourhood_rotations, shapes, so2, so3, validate_frames
from rotflow.frames import mesh_normals
from rotflow.neighbours import knn_edges, mesh_edges, polyline_edges
from conftest import rotations3


def test_curve_frames_on_circle_are_exact_even_unevenly_sampled():
    s = np.sort(np.random.default_rng(0).uniform(0, 2 * np.pi, 30))
    p = np.c_[np.cos(s), np.sin(s)]
    f = curve_frames(p, closed=True)
    np.testing.assert_allclose(f[:, :, 0], np.c_[-np.sin(s), np.cos(s)], atol=1e-12)  # tangent
    np.testing.assert_allclose(f[:, :, 1], -p, atol=1e-12)  # normal, inward for a ccw curve
    np.testing.assert_allclose(np.linalg.det(f), 1.0)


def test_open_curve_frames_one_sided_at_ends():
    p = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]])
    f = curve_frames(p)
    np.testing.assert_allclose(f[0, :, 0], [1, 0])
    np.testing.assert_allclose(f[-1, :, 0], [0, 1])
    np.testing.assert_allclose(f[1, :, 0], [np.sqrt(0.5), np.sqrt(0.5)])


def test_curve_frames_rotate_with_the_curve():
    p = shapes.bladder(40)
    r = so2.matrix_from_angle(2.2)
    np.testing.assert_allclose(curve_frames(p @ r.T + 3, closed=True), r @ curve_frames(p, closed=True), atol=1e-12)


def test_curve_frames_refuse_repeated_points_and_cusps():
    with pytest.raises(ValueError, match="vertices 1 and 2 coincide"):
        curve_frames([[0, 0], [1, 0], [1, 0], [2, 1]])
    with pytest.raises(ValueError, match="doubles back"):
        curve_frames([[0, 0], [1, 0], [0, 0.0]])


def test_mesh_frames_hand_value_and_orientation():
    p, f = shapes.icosphere(3)
    fr = mesh_frames(p, f)
    # area-weighted normals of a fine sphere point outward, within a degree of the radius
    assert np.arccos(np.clip(np.sum(fr[:, :, 2] * p, axis=1), -1, 1)).max() < np.radians(1.0)
    np.testing.assert_allclose(np.linalg.det(fr), 1.0, atol=1e-12)
    np.testing.assert_allclose(np.swapaxes(fr, 1, 2) @ fr, np.broadcast_to(np.eye(3), fr.shape), atol=1e-12)


@given(rotations3(), st.tuples(*[st.floats(-50, 50)] * 3))
def test_mesh_frames_equivariant_under_rigid_motion(r, tau):
    p, f = shapes.ellipsoid((2, 1, 0.5), 2)
    moved = mesh_frames(p @ r.T + np.asarray(tau), f)
    np.testing.assert_allclose(moved, r @ mesh_frames(p, f), atol=1e-10)


def test_mesh_frames_equivariant_on_real_bent_mesh(bent_meshes):
    pts, faces = bent_meshes
    r = so3.matrix_from_axis_angle(np.array([1.0, -2.0, 0.5]) / np.sqrt(5.25), 2.0)
    np.testing.assert_allclose(mesh_frames(pts[4] @ r.T + 7.0, faces), r @ mesh_frames(pts[4], faces), atol=1e-9)


def test_mesh_frames_refuse_unreferenced_vertex():
    p, f = shapes.icosphere(1)
    p = np.vstack([p, [[5.0, 5.0, 5.0]]])
    with pytest.raises(ValueError, match="vertex 42 is in no face"):
        mesh_frames(p, f)
    with pytest.raises(ValueError, match="vertex 42"):
        mesh_normals(p, f)


@given(rotations3())
def test_neighbourhood_rotations_recover_a_rigid_motion(r):
    p, f = shapes.ellipsoid((2, 1, 0.5), 1)
    rot = neighbourhood_rotations(p, p @ r.T + 3.0, mesh_edges(f, len(p)))
    np.testing.assert_allclose(rot, np.broadcast_to(r, rot.shape), atol=1e-10)


def test_neighbourhood_rotations_2d_polyline_and_knn():
    p = shapes.bladder(30)
    r = so2.matrix_from_angle(-2.5)
    rot = neighbourhood_rotations(p, p @ r.T, polyline_edges(30, closed=True))
    np.testing.assert_allclose(rot, np.broadcast_to(r, rot.shape), atol=1e-12)
    cloud = np.random.default_rng(2).normal(size=(60, 3))
    r3 = so3.matrix_from_axis_angle([0, 1, 0], 1.0)
    rot3 = neighbourhood_rotations(cloud, cloud @ r3.T, knn_edges(cloud, 6))
    np.testing.assert_allclose(rot3, np.broadcast_to(r3, rot3.shape), atol=1e-10)


def test_neighbourhood_rotation_hand_value_one_ring():
    # A square's centre vertex with its 4 neighbours, the target turned by 90 degrees about z
    # and squashed along x: Kabsch of that neighbourhood is the 90 degree turn.
    p = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [-1, 0, 0], [0, -1, 0]], float)
    q = p @ so3.matrix_from_axis_angle([0, 0, 1], np.pi / 2).T * [1.0, 0.5, 1.0]
    edges = np.array([[0, 1], [0, 2], [0, 3], [0, 4], [1, 2], [2, 3], [3, 4], [1, 4]])
    rot = neighbourhood_rotations(p, q, edges)
    np.testing.assert_allclose(rot[0], so3.matrix_from_axis_angle([0, 0, 1], np.pi / 2), atol=1e-12)


def test_neighbourhood_rotations_refuse_collinear_3d():
    p = np.array([[0, 0, 0], [1, 0, 0], [2, 0, 0.0]])
    with pytest.raises(ValueError, match="index 0 is degenerate"):
        neighbourhood_rotations(p, p, polyline_edges(3))


def test_validate_frames():
    good = Rotation.random(4, rng=np.random.default_rng(0)).as_matrix()
    np.testing.assert_array_equal(validate_frames(good), good)
    bad = good.copy()
    bad[2] *= 1.01
    with pytest.raises(ValueError, match="frame at index 2 is not orthonormal"):
        validate_frames(bad)
    proj = validate_frames(bad, project=True)
    np.testing.assert_allclose(proj, good, atol=1e-12)
    refl = good.copy()
    refl[3, :, 0] *= -1
    with pytest.raises(ValueError, match="index 3 has determinant"):
        validate_frames(refl, project=True)
    # float32-rounded frames pass the stated tolerance
    validate_frames(good.astype(np.float32))


# -- neighbourhood rotations: Horn's closed form against the SVD ----------------------------------

from rotflow import _kernels as kernel_backend  # noqa: E402
from rotflow._kernels import fit as fit_kernels  # noqa: E402
from rotflow.tolerances import TOL  # noqa: E402
from rotflow.neighbours import adjacency  # noqa: E402


def _svd_kabsch(p0, p1, edges):
    """Vertex by vertex, written out: the det-corrected SVD fit of {i} and its neighbours, and the
    gap (s2 + sign(det H) s3) / s1 of the covariance H (zero where the fit is not unique)."""
    n = len(p0)
    nbrs = [{i} for i in range(n)]
    for a, b in np.asarray(edges).reshape(-1, 2):
        nbrs[a].add(b)
        nbrs[b].add(a)
    rot, gap = np.empty((n, p0.shape[1], p0.shape[1])), np.empty(n)
    for i, js in enumerate(nbrs):
        js = sorted(js)
        a = p0[js] - p0[js].mean(axis=0)
        b = p1[js] - p1[js].mean(axis=0)
        h = a.T @ b
        u, s, vt = np.linalg.svd(h)
        fix = np.eye(len(s))
        fix[-1, -1] = np.sign(np.linalg.det(vt.T @ u.T))
        rot[i] = vt.T @ fix @ u.T
        gap[i] = (s[1] + (np.sign(np.linalg.det(h)) * s[2] if len(s) == 3 else 0.0)) / s[0]
    return rot, gap


def _horn_took(p0, p1, edges):
    """Whether the closed form itself (not the SVD the caller falls back to) fitted every vertex."""
    adj = adjacency(edges, len(p0), self_loops=True)
    _, gap = fit_kernels.neighbourhood_rotations(p0, p1, adj.indptr, adj.indices)
    return bool((gap >= TOL.horn_gap).all())


@given(st.integers(0, 2**32 - 1), st.sampled_from([0.0, 1e-6, 0.05, 0.3, 1.0]), st.integers(3, 9))
def test_neighbourhood_rotations_equal_the_svd_fit_on_noisy_point_sets(seed, noise, k):
    rng = np.random.default_rng(seed)
    p0 = rng.normal(size=(40, 3)) * [3.0, 1.0, 0.3] + rng.uniform(-100, 100, 3)
    r = Rotation.random(rng=rng).as_matrix()
    p1 = p0 @ r.T + noise * rng.normal(size=p0.shape) + rng.uniform(-100, 100, 3)
    edges = knn_edges(p0, k)
    want, gap = _svd_kabsch(p0, p1, edges)
    got = neighbourhood_rotations(p0, p1, edges)
    well = gap > 1e-3  # where the fit is unique and not close to a tie
    np.testing.assert_allclose(got[well], want[well], rtol=0, atol=1e-10)
    np.testing.assert_allclose(np.linalg.det(got), 1.0, atol=1e-12)


@given(rotations3(), st.integers(0, 2**32 - 1), st.sampled_from([0.0, 0.01, 0.2]))
def test_planar_one_rings_equal_the_svd_fit(r, seed, noise):
    # A flat triangulated grid: every one-ring lies in the plane z = 0 (rank-2 covariances, the
    # smallest singular value exactly 0), moved rigidly and jittered.
    rng = np.random.default_rng(seed)
    g = np.stack(np.meshgrid(np.arange(6.0), np.arange(5.0), indexing="ij"), -1).reshape(-1, 2)
    p0 = np.c_[g + rng.uniform(-0.2, 0.2, g.shape), np.zeros(len(g))]
    idx = np.arange(30).reshape(6, 5)
    faces = np.r_[np.c_[idx[:-1, :-1].ravel(), idx[1:, :-1].ravel(), idx[1:, 1:].ravel()],
                  np.c_[idx[:-1, :-1].ravel(), idx[1:, 1:].ravel(), idx[:-1, 1:].ravel()]]
    p1 = p0 @ r.T + noise * rng.normal(size=p0.shape)
    edges = mesh_edges(faces, len(p0))
    want, gap = _svd_kabsch(p0, p1, edges)
    assume(gap.min() > 1e-2)  # well posed (noise 0.2 can make a one-ring nearly degenerate: rare)
    assert _horn_took(p0, p1, edges)  # and fitted by Horn itself, not the SVD fallback
    np.testing.assert_allclose(neighbourhood_rotations(p0, p1, edges), want, rtol=0, atol=1e-10)


@given(st.floats(-12, -1), st.integers(0, 2**32 - 1), st.sampled_from([0.0, 1e-3]))
def test_near_half_turns_equal_the_svd_fit(log_eps, seed, noise):
    rng = np.random.default_rng(seed)
    axis = rng.normal(size=3)
    r = so3.matrix_from_axis_angle(axis / np.linalg.norm(axis), np.pi - 10.0**log_eps)
    p, f = shapes.ellipsoid((2, 1, 0.5), 1)
    q = p @ r.T + noise * rng.normal(size=p.shape)
    edges = mesh_edges(f, len(p))
    want, gap = _svd_kabsch(p, q, edges)
    assert _horn_took(p, q, edges)
    np.testing.assert_allclose(neighbourhood_rotations(p, q, edges), want, rtol=0, atol=1e-10)
    if noise == 0.0:
        np.testing.assert_allclose(neighbourhood_rotations(p, q, edges), np.broadcast_to(r, want.shape), atol=1e-10)


@given(st.integers(0, 2**32 - 1), st.sampled_from([0.0, 0.1]))
def test_reflected_targets_give_the_det_corrected_svd_rotation(seed, noise):
    # The target is a mirror image: the unconstrained orthogonal fit would be a reflection; Horn's
    # quaternion is always a proper rotation, and it must be the SVD's det-corrected one.
    rng = np.random.default_rng(seed)
    p0 = rng.normal(size=(30, 3)) * [2.0, 1.0, 0.5]
    mirror = np.linalg.qr(rng.normal(size=(3, 3)))[0]
    mirror = mirror if np.linalg.det(mirror) < 0 else -mirror  # an improper orthogonal map
    p1 = p0 @ mirror.T + noise * rng.normal(size=p0.shape)
    edges = knn_edges(p0, 6)
    want, gap = _svd_kabsch(p0, p1, edges)
    got = neighbourhood_rotations(p0, p1, edges)
    well = gap > 1e-3
    assert well.mean() > 0.5  # most mirrored neighbourhoods are still well posed
    np.testing.assert_allclose(got[well], want[well], rtol=0, atol=1e-10)
    np.testing.assert_allclose(np.linalg.det(got), 1.0, atol=1e-12)


def _with_component(extra):
    """A well-posed five-point cloud (vertices 0-4) followed by the points ``extra``, each group
    joined all to all (so every neighbourhood is its whole group), and the edges."""
    rng = np.random.default_rng(5)
    pts = np.vstack([rng.normal(size=(5, 3)), extra])
    groups = [range(5), range(5, len(pts))]
    return pts, np.array([[i, j] for g in groups for i in g for j in g if i < j])


@pytest.mark.parametrize(
    "extra",
    [np.array([[0.0, 0.0, 0.0], [1.0, 2.0, 3.0], [2.0, 4.0, 6.0], [3.0, 6.0, 9.0]]),  # on a line
     np.full((4, 3), 7.0)],  # coincident
    ids=["collinear", "coincident"],
)
def test_degenerate_neighbourhoods_are_refused_by_name(extra):
    pts, edges = _with_component(extra)
    r = so3.matrix_from_axis_angle([0, 0, 1], 0.4)
    with pytest.raises(ValueError, match=r"neighbourhood at index 5 is degenerate \(its points lie on a line or coincide\)"):
        neighbourhood_rotations(pts, pts @ r.T, edges)
    # Only the first offending vertex is named: the cloud alone is fine.
    np.testing.assert_allclose(neighbourhood_rotations(pts[:5], pts[:5] @ r.T, edges[:10]), np.broadcast_to(r, (5, 3, 3)), atol=1e-12)


def test_a_nearly_collinear_neighbourhood_falls_back_to_the_svd():
    # Vertices 5-8 see four points, one off their line by 1e-3: well posed for the SVD (s2 / s1
    # about 1.5e-7, the square of the relative offset, above its 1e-10 rank check), too close to a
    # tie for Horn's eigenvector, so the SVD fits them.
    extra = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 1e-3], [2.0, 0.0, 0.0], [3.0, 0.0, 0.0]])
    pts, edges = _with_component(extra)
    r = so3.matrix_from_axis_angle(np.array([1.0, 2.0, 2.0]) / 3.0, 0.7)
    assert not _horn_took(pts, pts @ r.T, edges)
    got = neighbourhood_rotations(pts, pts @ r.T, edges)
    np.testing.assert_allclose(got[5:], np.broadcast_to(r, (4, 3, 3)), atol=1e-7)  # the SVD's accuracy at s2 / s1 = 1e-7
    np.testing.assert_allclose(got[:5], np.broadcast_to(r, (5, 3, 3)), atol=1e-12)


@pytest.mark.parametrize("scale", [1e-300, 1e-160, 1e160, 1e300])
def test_the_fit_does_not_depend_on_the_scale(scale):
    """Coordinates whose products would underflow (1e-300) or overflow (1e160: it was refused) give
    the rotations of the same shapes at scale 1: both are rescaled by one power of two first."""
    rng = np.random.default_rng(1)
    p = rng.normal(size=(12, 3))
    q = p @ so3.matrix_from_axis_angle([0.0, 0.6, 0.8], 1.1).T + 0.01 * rng.normal(size=p.shape)
    edges = knn_edges(p, 4)
    np.testing.assert_allclose(neighbourhood_rotations(p * scale, q * scale, edges), neighbourhood_rotations(p, q, edges),
                               rtol=0, atol=1e-12)


@given(st.integers(0, 2**32 - 1), st.sampled_from([0.0, 0.05, 0.5]))
def test_2d_closed_form_equals_the_svd_fit(seed, noise):
    rng = np.random.default_rng(seed)
    p0 = shapes.bladder(25) + 0.05 * rng.normal(size=(25, 2))
    p1 = p0 @ so2.matrix_from_angle(rng.uniform(-np.pi, np.pi)).T + noise * rng.normal(size=p0.shape)
    edges = polyline_edges(25, closed=True)
    want, _ = _svd_kabsch(p0, p1, edges)  # 2 x 2 SVD, det-corrected
    np.testing.assert_allclose(neighbourhood_rotations(p0, p1, edges), want, rtol=0, atol=1e-10)


def test_real_caudate_pair_equals_the_svd_fit():
    from conftest import DATA
    from rotflow.io import read_shape

    a, b = read_shape(DATA / "caudate" / "caudate_a.vtk"), read_shape(DATA / "caudate" / "caudate_b.vtk")
    r = so3.matrix_from_axis_angle([0.0, 0.6, 0.8], 2.5)
    p0, p1 = a.points, b.points @ r.T
    edges = mesh_edges(a.faces, len(p0))
    want, gap = _svd_kabsch(p0, p1, edges)
    assert gap.min() > 1e-3 and _horn_took(p0, p1, edges)
    got = neighbourhood_rotations(p0, p1, edges)
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-10)
    # and the same through flow_between's frames (E1 of the unaligned rotational flow)
    from rotflow.interpolate import frames_for

    np.testing.assert_array_equal(frames_for(p0, p1, faces=a.faces)[1], got)


_REFERENCE_CASES = """
import numpy as np
from scipy.spatial.transform import Rotation
from rotflow import neighbourhood_rotations, shapes, so2
from rotflow.io import read_shape
from rotflow.neighbours import knn_edges, mesh_edges, polyline_edges
rng = np.random.default_rng(3)
out = {}
a, b = read_shape(DATA + "/caudate/caudate_a.vtk"), read_shape(DATA + "/caudate/caudate_b.vtk")
q = b.points @ Rotation.from_rotvec([0.3, -2.0, 1.0]).as_matrix().T
e = mesh_edges(a.faces, len(a.points))
out["caudate"] = neighbourhood_rotations(a.points, q, e)
out["caudate smooth 3"] = neighbourhood_rotations(a.points, q, e, smooth=3)
c = rng.normal(size=(300, 3))
d = c @ Rotation.random(rng=rng).as_matrix().T + 0.3 * rng.normal(size=c.shape)
out["cloud"] = neighbourhood_rotations(c, d, knn_edges(c, 5))
m = np.linalg.qr(rng.normal(size=(3, 3)))[0]
out["mirrored"] = neighbourhood_rotations(c, c @ (m if np.linalg.det(m) < 0 else -m).T, knn_edges(c, 6))
p, f = shapes.ellipsoid((2, 1, 0.5), 2)
out["half turn"] = neighbourhood_rotations(p, p @ Rotation.from_rotvec([0, np.pi - 1e-9, 0]).as_matrix().T, mesh_edges(f, len(p)))
s = shapes.bladder(50)
t = s @ so2.matrix_from_angle(2.9).T + 0.1 * rng.normal(size=s.shape)
out["2d"] = neighbourhood_rotations(s, t, polyline_edges(50, closed=True))
out["2d smooth 2"] = neighbourhood_rotations(s, t, polyline_edges(50, closed=True), smooth=2)
np.savez(OUT, **out)
"""


def test_fused_horn_equals_the_numpy_reference(tmp_path):
    """The fused kernel and the numpy path (ROTFLOW_KERNELS=numpy: the same Newton steps and adjugate on
    arrays) give the same rotations, with and without smoothing."""
    from conftest import DATA, run_under_backend

    assert kernel_backend.available(), "numba is in the test extra; there must be a fused path to compare"
    outs = {mode: run_under_backend(tmp_path, backend, _REFERENCE_CASES, DATA=str(DATA))
            for mode, backend in (("fused", "numba"), ("numpy", "numpy"))}
    assert outs["fused"].keys() == outs["numpy"].keys()
    for key, ref in outs["numpy"].items():
        np.testing.assert_allclose(outs["fused"][key], ref, rtol=0, atol=1e-11, err_msg=key)


@given(st.integers(0, 2**32 - 1), st.booleans(), st.sampled_from([np.nan, np.inf]))
def test_horn_on_arrays_equals_the_kernel_on_uneven_and_degenerate_neighbourhoods(seed, hub, bad):
    """The numpy path (every shape under 2x10^4 vertices by default) against the kernel's loop: rows of uneven
    length (padded), with a hub (summed by segments instead), and groups all to all whose points coincide
    (M = 0), are not finite, lie on a line (M of rank 1), or are a mirrored tetrahedron (three equal top
    eigenvalues)."""
    rng = np.random.default_rng(seed)
    p0 = rng.normal(size=(36, 3))
    p1 = p0 @ Rotation.random(rng=rng).as_matrix().T + rng.choice([0.0, 0.01, 0.5]) * rng.normal(size=p0.shape)
    p0[20:24], p1[20:24] = p0[20], p1[20]
    p1[25] = bad
    p0[28:32] = np.outer(np.arange(4.0), rng.normal(size=3))
    p0[32:36] = np.array([[1, 1, 1], [1, -1, -1], [-1, 1, -1], [-1, -1, 1]]) @ Rotation.random(rng=rng).as_matrix()
    p1[28:36] = p0[28:36] * [1.0, 1.0, -1.0]
    groups = [np.array([(i, j) for i in range(g, g + 4) for j in range(i + 1, g + 4)]) for g in (20, 24, 28, 32)]
    e = np.vstack([rng.integers(0, 20, size=(30, 2)), np.c_[np.zeros(20 * hub, int), np.arange(20 * hub)], *groups])
    indptr, cols = fit_kernels.one_rings(e, 36)
    rank = 3.0 * TOL.degenerate_singular ** 2  # as frames.rotations_on_rings passes it
    rot, gap = fit_kernels._rotations_numpy(p0, p1, indptr, cols, 0.5, rank)
    with np.errstate(all="ignore"):  # without numba the kernel runs as Python on numpy scalars
        want, want_gap = fit_kernels._rotations_numba(p0, p1, indptr, cols, 0.5, rank)
    np.testing.assert_array_equal(np.isnan(gap), np.isnan(want_gap))
    # coincident, not finite, on a line: no gap figure, the SVD decides (a line's Newton steps gave either backend
    # a figure as large as 16 before the rank test)
    assert np.isnan(gap[20:32]).all() and np.isnan(rot[np.isnan(gap)]).all()
    fitted = gap >= TOL.horn_gap  # the others (ties, where the two may differ) go to the SVD
    np.testing.assert_array_equal(fitted, want_gap >= TOL.horn_gap)
    assert not fitted[20:].any()
    np.testing.assert_allclose(gap[fitted], want_gap[fitted], rtol=0, atol=1e-12)
    np.testing.assert_allclose(rot[fitted], want[fitted], rtol=0, atol=1e-11)


@given(st.integers(0, 2**32 - 1), st.integers(1, 40), st.integers(0, 200), st.integers(1, 4), st.booleans())
def test_one_rings_are_the_sparse_adjacency_with_self_loops(seed, n, m, k, cyclic):
    # random cells of k corners: duplicate pairs, both orders and equal corners (self-loop edges) among them
    cells = np.random.default_rng(seed).integers(0, n, size=(m, k))
    ends = (cells, np.roll(cells, -1, axis=1)) if cyclic else (cells[:, :-1], cells[:, 1:])
    e = np.c_[ends[0].ravel(), ends[1].ravel()]
    indptr, cols = fit_kernels.one_rings(cells, n, cyclic)
    adj = adjacency(e, n, self_loops=True)
    np.testing.assert_array_equal(indptr, adj.indptr)
    np.testing.assert_array_equal(cols, adj.indices)
    upper = np.unique(np.sort(e[e[:, 0] != e[:, 1]], axis=1), axis=0).reshape(-1, 2)
    np.testing.assert_array_equal(fit_kernels.upper_edges(indptr, cols), upper)


def test_edges_that_are_not_vertex_indices_are_refused():
    p = np.random.default_rng(0).normal(size=(3, 3))
    with pytest.raises(ValueError, match=r"edges: vertex indices must lie in \[0, 3\)"):
        neighbourhood_rotations(p, p, [[0, 1], [1, 5]])
    with pytest.raises(ValueError, match=r"edges: vertex indices must lie in \[0, 3\)"):
        neighbourhood_rotations(p, p, [[0, -1]])
