"""The collision detector's guarantee, pinned directly, for the numba kernels and their numpy references.

The kernels (``rotflow._kernels.collide``) are called through both implementations in this process;
the detector runs on the backend in use (``.ci/run`` runs this file again under
``ROTFLOW_KERNELS=numpy``). The clearance: a pair whose chords (each vertex straying ``dev``) come
within ``dev_A + dev_B + tol`` is always flagged, and one that stays farther than ``dev_A + dev_B +
2 tol`` is always cleared (advancement stops at a gap of ``tol`` above the inflated distance); the
detector refines flagged pairs until the slack ``M h^2 / 8`` vanishes, so along the true paths a
clearance below ``tol`` is always a contact and one above ``2 tol`` never is.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rotflow import TOL, RotationalFlow, StraightFlow, so2
from rotflow import _kernels as kernels
from rotflow._kernels import collide as C
from rotflow.collisions import find_collisions, static_contacts, trajectory_of

# the detector on numba at every size here (the default gives small shapes to numpy); .ci/run runs these
# modules again under ROTFLOW_KERNELS=numpy
pytestmark = pytest.mark.usefixtures("numba_kernels")

IMPLS = {"numba": ("_numba",), "numpy": ("_numpy",)}
POINTS = np.arange(4, dtype=np.int64)[:, None]
SEGMENT = np.array([[2, 3]], dtype=np.int64)


def _kernel(name, impl):
    return getattr(C, f"_{name}_{impl}")


def _passing_point(gap):
    """Point 0 runs along x from (-1, gap) to (1, gap) past point 1 at the origin (closest at t = 1/2)."""
    xa = np.array([[-1.0, gap, 0.0], [0.0, 0.0, 0.0], [5.0, 5.0, 0.0], [6.0, 5.0, 0.0]])
    xb = xa.copy()
    xb[0, 0] = 1.0
    return xa, xb


@pytest.mark.parametrize("impl", ["numba", "numpy"])
@pytest.mark.parametrize("dev", [0.0, 0.02])
def test_chord_ccd_flags_inside_the_slack_and_clears_outside_it(impl, dev):
    ccd, tol = _kernel("chord_ccd", impl), 1e-3
    devs = np.array([dev, 0.0, 0.0, 0.0])
    pair = np.array([[0, 1]], dtype=np.int64)
    for gap, flagged in ((dev + 0.95 * tol, True), (dev + 1.95 * tol, True), (dev + 2.05 * tol, False), (dev + 0.1, False)):
        xa, xb = _passing_point(gap)
        toi = ccd(pair, POINTS, POINTS, xa, xb, devs, tol, 10_000)[0]
        if not flagged:
            assert toi == C.NONE, (gap, toi)
            continue
        # within the band dev + 2 tol (the speed is 2), and never later than the first time the
        # chord comes within dev + tol
        half = np.sqrt((dev + 2 * tol) ** 2 - gap**2) / 2
        latest = 0.5 - np.sqrt((dev + tol) ** 2 - gap**2) / 2 if gap <= dev + tol else 0.5 + half
        assert 0.5 - half - 1e-12 <= toi <= latest + 1e-12, (gap, toi)


@pytest.mark.parametrize("impl", ["numba", "numpy"])
def test_chord_ccd_at_time_zero_and_without_motion(impl):
    ccd = _kernel("chord_ccd", impl)
    xa = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0]])
    xb = xa + [[0.0, 1.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]
    pairs = np.array([[0, 1], [1, 2], [2, 3]], dtype=np.int64)
    toi = ccd(pairs, POINTS, POINTS, xa, xb, np.zeros(4), 1e-9, 10_000)
    assert toi[0] == 0.0  # touching at t = 0
    assert toi[1] == C.NONE and toi[2] == C.NONE  # apart and not moving relative to each other
    # a pair that only gives up after max_iter steps is flagged at the time reached, never cleared
    xa, xb = _passing_point(0.5)
    one = np.array([[0, 1]], dtype=np.int64)
    assert ccd(one, POINTS, POINTS, xa, xb, np.zeros(4), 1e-6, 1)[0] == pytest.approx((np.sqrt(1.25) - 1e-6) / 2, rel=1e-14)
    assert ccd(one, POINTS, POINTS, xa, xb, np.zeros(4), 1e-6, 10_000)[0] == C.NONE


@pytest.mark.parametrize("impl", ["numba", "numpy"])
def test_chord_ccd_of_a_point_crossing_a_segment(impl):
    """A point crossing a static segment half-way, and one passing at distance 1."""
    xa = np.array([[0.0, -1.0, 0.0], [-1.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, -1.0, 1.0]])
    xb = xa + [0.0, 2.0, 0.0]
    xb[1:3] = xa[1:3]
    toi = _kernel("chord_ccd", impl)(np.array([[0, 0], [3, 0]]), POINTS, np.array([[1, 2]]), xa, xb, np.zeros(4), 1e-9, 1000)
    assert round(float(toi[0]), 6) == 0.5 and toi[1] == C.NONE


@pytest.mark.parametrize("impl", ["numba", "numpy"])
def test_distances_closest_points_and_hits(impl):
    x = np.array([[0.0, 0.0, 0.0], [2.0, 0.0, 0.0], [1.0, 3.0, 0.0]])
    points, segments = np.arange(3)[:, None], np.array([[0, 1]])
    assert _kernel("pair_distances", impl)(np.array([[2, 0]]), points, segments, x).tolist() == [3.0]
    assert _kernel("closest_points", impl)(np.array([[2, 0]]), points, segments, x).tolist() == [[[1.0, 3.0, 0.0], [1.0, 0.0, 0.0]]]
    x = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0],
                  [0.2, 0.2, -1.0], [0.2, 0.2, 1.0], [2.0, 2.0, -1.0], [2.0, 2.0, 1.0], [0.5, -0.5, 0.0], [0.5, -1e-10, 0.0]])
    edges, faces = np.array([[3, 4], [5, 6], [7, 8]]), np.array([[0, 1, 2]])
    hits = _kernel("segment_triangle_hits", impl)(np.array([[0, 0], [1, 0], [2, 0]]), edges, faces, x, 1e-9)
    assert hits.tolist() == [True, False, True]  # through it, beside it, an end on its edge
    # a point on a triangle's face, on its edge, at a vertex, and a degenerate (collinear) triangle
    tri = np.array([[0, 1, 2]])
    q = np.array([[0.0, 0.0, 0.0], [2.0, 0.0, 0.0], [0.0, 2.0, 0.0], [0.5, 0.5, 1.0], [1.5, 1.5, 0.0], [-1.0, -1.0, 0.0],
                  [3.0, -1.0, 0.0], [-1.0, 0.5, 0.0], [1.0, -2.0, 0.0]])
    d = _kernel("pair_distances", impl)(np.array([[k, 0] for k in range(3, 9)]), np.arange(9)[:, None], tri, q)
    np.testing.assert_allclose(d, [1.0, np.sqrt(0.5), np.sqrt(2.0), np.sqrt(2.0), 1.0, 2.0], rtol=1e-15)
    flat = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [2.0, 0.0, 0.0], [1.0, 1.0, 0.0]])
    assert _kernel("pair_distances", impl)(np.array([[3, 0]]), np.arange(4)[:, None], np.array([[0, 1, 2]]), flat).tolist() == [1.0]


@pytest.mark.parametrize("impl", ["numba", "numpy"])
def test_segment_pairs_parallel_crossed_and_degenerate(impl):
    x = np.array([[0.0, 0, 0], [2.0, 0, 0], [0.0, 1, 0], [2.0, 1, 0], [1.0, -1, 0.5], [1.0, 1, 0.5], [3.0, 0, 0], [3.0, 0, 0],
                  [1.0, 0, 2], [1.0, 0, 2], [1.0, 1, -1], [1.0, 1, 1], [0.0, 0, 5], [0.0, 0, 5], [-0.25, 1, 5], [0.25, 1, 5]])
    seg = np.array([[0, 1], [2, 3], [4, 5], [6, 7], [8, 9], [10, 11], [12, 13], [14, 15]])
    pairs = np.array([[0, 1], [0, 2], [0, 3], [3, 0], [4, 3], [0, 4], [0, 5], [6, 7]])
    d = _kernel("pair_distances", impl)(pairs, seg, seg, x)
    np.testing.assert_allclose(d, [1.0, 0.5, 1.0, 1.0, np.sqrt(4 + 4), 2.0, 1.0, 1.0], rtol=1e-15)
    c = _kernel("closest_points", impl)(pairs[6:], seg, seg, x)  # across in 3D; a point against a short segment
    np.testing.assert_allclose(c, [[[1.0, 0, 0], [1.0, 1, 0]], [[0.0, 0, 5], [0.0, 1, 5]]], atol=1e-15)


# numpy against the compiled kernels (under ROTFLOW_KERNELS=numpy the kernels' code runs as Python, on numpy
# scalars: not the same roundings)
compiled = pytest.mark.skipif(not kernels.available(), reason="the kernels are not compiled")


# coordinates on a half-unit grid: coincident, collinear and coplanar elements, segments parallel, touches exactly
# at tol; nudged off the grid's ties or not
def _shape(draw, n, nan=True):
    x = np.array(draw(st.lists(st.sampled_from([0.0, 0.5, 1.0, 1.5, 2.0, -0.5]), min_size=3 * n, max_size=3 * n)))
    x = x.reshape(n, 3) + draw(st.sampled_from([0.0, 1e-12, 1e-3])) * np.sin(np.arange(3 * n)).reshape(n, 3)
    if nan and draw(st.booleans()):  # a degenerate element
        x[draw(st.integers(0, n - 1)), draw(st.integers(0, 2))] = np.nan
    return x


def _elements(draw, n, k, m):
    return np.array(draw(st.lists(st.lists(st.integers(0, n - 1), min_size=k, max_size=k), min_size=m, max_size=m)),
                    dtype=np.int64).reshape(m, k)


@compiled
@settings(max_examples=100, deadline=None)
@given(data=st.data(), kinds=st.sampled_from([(1, 1), (1, 2), (1, 3), (2, 2)]), tol=st.sampled_from([1e-9, 0.5]))
def test_the_numpy_references_give_the_kernels_distances_and_times_bit_for_bit(data, kinds, tol):
    """numpy's batches keep the kernels' order of operations: the same distances, closest points and times of
    advancement, bit for bit."""
    n, m = data.draw(st.integers(3, 8)), data.draw(st.integers(0, 30))
    x = _shape(data.draw, n)
    ea, eb = _elements(data.draw, n, kinds[0], m), _elements(data.draw, n, kinds[1], m)
    pairs = np.c_[np.arange(m), np.arange(m)].astype(np.int64)
    for name in ("pair_distances", "closest_points"):
        np.testing.assert_array_equal(*(_kernel(name, impl)(pairs, ea, eb, x) for impl in IMPLS))
    xa, xb = _shape(data.draw, n, nan=False), _shape(data.draw, n, nan=False)
    dev = np.array(data.draw(st.lists(st.sampled_from([0.0, 0.25]), min_size=n, max_size=n)))
    max_iter = data.draw(st.sampled_from([1, 3, 10_000]))
    toi = [_kernel("chord_ccd", impl)(pairs, ea, eb, xa, xb, dev, tol, max_iter) for impl in IMPLS]
    np.testing.assert_array_equal(*toi)


@compiled
@settings(max_examples=100, deadline=None)
@given(data=st.data(), tol=st.sampled_from([0.0, 1e-9, 0.5]))
def test_the_numpy_segment_triangle_hits_are_the_kernels(data, tol):
    """numpy tests an end or an edge only where the segment comes near the plane: it still finds every touch."""
    n, m = data.draw(st.integers(3, 8)), data.draw(st.integers(0, 30))
    x, edges, faces = _shape(data.draw, n), _elements(data.draw, n, 2, m), _elements(data.draw, n, 3, m)
    pairs = np.c_[np.arange(m), np.arange(m)].astype(np.int64)
    hits = [_kernel("segment_triangle_hits", impl)(pairs, edges, faces, x, tol).tolist() for impl in IMPLS]
    assert hits[0] == hits[1]


@compiled
def test_the_numpy_references_on_the_cases_a_grid_rarely_draws():
    """A segment crossing the plane beside the triangle but passing within tol of its edge (the edge test decides);
    a triangle at a scale of 2^-256, whose squared area underflows to a subnormal (the degenerate branch): numpy
    as numba, bit for bit."""
    x = np.array([[0.0, 0, 0], [1.0, 0, 0], [0.0, 1, 0], [0.5, 3.0, 0.35], [0.5, -3.0, -0.25]])
    hits = [_kernel("segment_triangle_hits", impl)(np.array([[0, 0]]), np.array([[3, 4]]), np.array([[0, 1, 2]]), x, 0.1)
            for impl in IMPLS]
    assert hits[0].tolist() == hits[1].tolist() == [True]
    x = np.array([[0.0, 0, 0], [1.0, 0, 0], [0.0, 1, 0], [0.25, 0.25, 1.0]]) * 2.0**-256
    d = [_kernel("pair_distances", impl)(np.array([[3, 0]]), np.arange(4)[:, None], np.array([[0, 1, 2]]), x) for impl in IMPLS]
    np.testing.assert_array_equal(*d)
    assert np.isfinite(d[1]).all()


def _boxes(draw, n, k):
    """``n`` boxes of integer corners (so that boxes touch), some long, and their ``k`` vertex ids each."""
    lo = np.array(draw(st.lists(st.lists(st.integers(0, 9), min_size=3, max_size=3), min_size=n, max_size=n)),
                  dtype=np.float64).reshape(n, 3)
    size = np.array(draw(st.lists(st.lists(st.sampled_from([0, 1, 2, 3, 15]), min_size=3, max_size=3), min_size=n,
                                  max_size=n)), dtype=np.float64).reshape(n, 3)
    ids = np.array(draw(st.lists(st.lists(st.integers(0, 20), min_size=k, max_size=k), min_size=n, max_size=n)),
                   dtype=np.int64).reshape(n, k)
    return lo, lo + size, ids


def _pairs_by_definition(lo_a, hi_a, ea, lo_b, hi_b, eb, self_join):
    return sorted((i, j) for i in range(len(lo_a)) for j in range(len(lo_b))
                  if np.all(lo_a[i] <= hi_b[j]) and np.all(lo_b[j] <= hi_a[i]) and not set(ea[i]) & set(eb[j])
                  and (j > i or not self_join))


@settings(max_examples=60, deadline=None)
@given(data=st.data())
def test_box_pairs_are_the_overlapping_pairs_sharing_no_vertex(data):
    """Every pair of boxes that overlap or touch and share no vertex, once, sorted; infinite and NaN corners too
    (a NaN corner overlaps nothing, an infinite one reaches every box on its side)."""
    lo_a, hi_a, ea = _boxes(data.draw, data.draw(st.integers(0, 25)), 2)
    lo_b, hi_b, eb = _boxes(data.draw, data.draw(st.integers(0, 25)), 3)
    if data.draw(st.booleans()) and len(lo_a):
        corner = data.draw(st.sampled_from([np.nan, np.inf, -np.inf]))
        (lo_a if corner < 0 or np.isnan(corner) else hi_a)[data.draw(st.integers(0, len(lo_a) - 1)), data.draw(st.integers(0, 2))] = corner
    pairs = C.box_pairs  # numpy's grid under both backends
    assert pairs(lo_a, hi_a, ea, lo_b, hi_b, eb).tolist() == [list(p) for p in _pairs_by_definition(lo_a, hi_a, ea, lo_b, hi_b, eb, False)]
    assert pairs(lo_a, hi_a, ea).tolist() == [list(p) for p in _pairs_by_definition(lo_a, hi_a, ea, lo_a, hi_a, ea, True)]


def test_box_pairs_on_a_grid_of_more_cells_than_16_bits_count():
    """Small boxes spread over 1000 units: the grid's cells are about a unit (over 2^16 of them, so its entries are
    sorted by their 64-bit cells), and each box has a neighbour shifted by up to a box, across cells' edges."""
    rng = np.random.default_rng(7)
    lo = np.repeat(rng.uniform(0.0, 1000.0, (60, 3)), 2, axis=0)
    lo[1::2] += rng.uniform(-0.6, 0.6, (60, 3))
    hi, ids = lo + 0.5, np.arange(120)[:, None]
    assert np.ptp(lo, axis=0).min() / 1024 > 0.5  # cells larger than the boxes: the extent's 1024th
    want = _pairs_by_definition(lo, hi, ids, lo, hi, ids, True)
    assert 10 < len(want) and C.box_pairs(lo, hi, ids).tolist() == [list(p) for p in want]
    a, b = lo[::2], lo[1::2]
    assert C.box_pairs(a, a + 0.5, ids[::2], b, b + 0.5, ids[1::2]).tolist() == [
        list(p) for p in _pairs_by_definition(a, a + 0.5, ids[::2], b, b + 0.5, ids[1::2], False)]


@pytest.mark.parametrize("impl", ["numba", "numpy"])
def test_boxes_and_pairs(impl):
    boxes, pairs = _kernel("primitive_boxes", impl), C.box_pairs
    lo_v = np.array([[0.0, 0.0, 0.0], [2.0, -1.0, 0.0], [1.0, 1.0, 1.0]])
    lo, hi = boxes(lo_v, lo_v + 0.5, np.array([[0, 1], [1, 2]]))
    assert lo.tolist() == [[0.0, -1.0, 0.0], [1.0, -1.0, 0.0]] and hi.tolist() == [[2.5, 0.5, 0.5], [2.5, 1.5, 1.5]]
    lo = np.array([[0.0, 0.0, 0.0], [0.5, 0.5, 0.0], [3.0, 0.0, 0.0], [1.0, 1.0, 1.0]])
    pts = np.arange(4)[:, None]
    assert sorted(map(tuple, pairs(lo, lo + 1.0, pts).tolist())) == [(0, 1), (0, 3), (1, 3)]  # touching counts
    assert pairs(lo, lo + 1.0, np.array([[0, 1], [1, 2], [2, 0], [0, 1]])).shape == (0, 2)  # all share a vertex
    assert sorted(map(tuple, pairs(lo[:2], lo[:2] + 1.0, pts[:2], lo[2:], lo[2:] + 1.0, pts[2:]).tolist())) == [(0, 1), (1, 1)]
    assert pairs(lo[:0], lo[:0], pts[:0]).shape == (0, 2)


@pytest.mark.parametrize("impl", ["numba", "numpy"])
def test_chord_pass_flags_what_meets_and_leaves_out_exclusions(impl):
    chord_pass = _kernel("chord_pass", impl)
    xa = np.array([[0.0, 0.0, 0.0], [2.0, 0.0, 0.0], [0.0, 5.0, 0.0]])
    xb = np.array([[2.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 6.0, 0.0]])
    pts = np.arange(3)[:, None]
    lo, hi = np.minimum(xa, xb) - 1e-9, np.maximum(xa, xb) + 1e-9
    pairs, toi = chord_pass(lo, hi, pts, lo, hi, pts, True, None, xa, xb, np.zeros(3), 1e-9)
    assert pairs.tolist() == [[0, 1]] and round(float(toi[0]), 6) == 0.5
    pairs, toi = chord_pass(lo, hi, pts, lo, hi, pts, True, np.array([0 * 3 + 1]), xa, xb, np.zeros(3), 1e-9)
    assert pairs.shape == (0, 2) and toi.shape == (0,)
    pairs, _ = chord_pass(lo, hi, pts, lo, hi, pts, True, np.array([0, 2, 7]), xa, xb, np.zeros(3), 1e-9)
    assert pairs.tolist() == [[0, 1]]  # other codes, one past the last pair's, exclude nothing
    pairs, _ = chord_pass(lo, hi, pts, lo, hi, pts, False, None, xa, xb, np.zeros(3), 1e-9)
    assert sorted(map(tuple, pairs.tolist())) == [(0, 1), (1, 0)]
    assert chord_pass(lo[:0], hi[:0], pts[:0], lo, hi, pts, False, None, xa, xb, np.zeros(3), 1e-9)[0].shape == (0, 2)
    far = hi.copy()
    far[2, 1] = np.inf  # an infinite box (numba's grid loops ran for ever on it): it reaches point 0's and 1's
    pairs, toi = chord_pass(lo, far, pts, lo, far, pts, True, None, xa, xb, np.zeros(3), 1e-9)
    assert pairs.tolist() == [[0, 1]] and round(float(toi[0]), 6) == 0.5  # and advancement clears those


# -- the detector on true paths: the curvature bound ------------------------------------------------------------


def _arc_past_a_point(side, clearance, theta=1.0, r=1.0):
    """Point 0 turns by ``theta`` on the unit circle; point 1 sits at radius ``r +- clearance`` on the
    bisector, outside the circle (the chords pass farther from it than the arc) or inside (nearer)."""
    rad = r + clearance if side == "outside" else r - clearance
    p0 = np.array([[r, 0.0], rad * np.array([np.cos(theta / 2), np.sin(theta / 2)])])
    e1 = so2.matrix_from_angle(np.array([theta, 0.0]))
    p1 = p0.copy()
    p1[0] = e1[0] @ p0[0]
    return RotationalFlow(p0, np.stack([np.eye(2)] * 2), p1, e1)


@pytest.mark.parametrize("side", ["outside", "inside"])
@pytest.mark.parametrize("factor, collides", [(0.95, True), (1.95, True), (2.05, False), (3.0, False)])
def test_a_near_miss_at_the_curvature_bound(side, factor, collides):
    tol = 1e-3
    flow = _arc_past_a_point(side, factor * tol)
    rep = find_collisions(flow, segments=np.zeros((0, 2), int), tol=tol)
    assert rep.collision_free is not collides
    assert rep.in_source == [] and rep.in_target == []
    stats = rep.stats
    assert stats["chords"] >= 1 and stats["evaluations"] >= 2 and stats["retries"] >= 0
    assert stats["tol"] == pytest.approx(tol, rel=1e-12) and stats["time_tol"] == TOL.contact_time
    if collides:
        assert stats["flagged"] >= 1
        t = rep.first_collision
        x = flow.positions(t)
        assert np.linalg.norm(x[0] - x[1]) <= 2 * tol  # a reported contact is real
        assert rep.contacts[0].distance <= 2 * tol and rep.contacts[0].kind == "vertex-vertex"
        assert abs(t - 0.5) < 0.06  # within the band around the closest approach at t = 1/2


def test_a_contact_at_time_zero_is_reported_apart_and_a_later_one_still_counts():
    """Points 0 and 1 touch at t = 0 and separate; points 2 and 3 meet at t = 1/2."""
    a = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [5.0, 0.0, 0.0], [7.0, 0.0, 0.0]])
    b = np.array([[0.0, 1.0, 0.0], [0.0, -1.0, 0.0], [7.0, 0.0, 0.0], [5.0, 0.0, 0.0]])
    none = np.zeros((0, 2), int)
    rep = find_collisions(StraightFlow(a, np.eye(3), b, np.eye(3)), segments=none)
    assert rep.in_source == [((0,), (1,))] and rep.in_target == []
    assert not rep.collision_free and rep.first_collision == pytest.approx(0.5, abs=1e-8)
    assert {(c.first, c.second) for c in rep.contacts} == {((2,), (3,))}
    alone = find_collisions(StraightFlow(a[:2], np.eye(3), b[:2], np.eye(3)), segments=none)
    assert alone.collision_free and alone.in_source == [((0,), (1,))]
    traj = trajectory_of(StraightFlow(a, np.eye(3), b, np.eye(3)), segments=none)
    assert static_contacts(traj, traj.evaluate(0.5), 1e-9) == [((2,), (3,))]


def test_a_curve_touching_itself_at_time_zero_is_not_blamed_on_the_path():
    """A square whose vertex 2 lies on the segment (4, 5) at t = 0 and moves off it."""
    p0 = np.array([[0.0, 0.0], [2.0, 0.0], [1.0, 1.0], [2.0, 2.0], [0.0, 2.0], [0.0, 1.0]])
    p0[2] = [0.0, 1.5]  # on the segment from (0, 2) to (0, 1)
    p1 = p0.copy()
    p1[2] = [1.0, 1.0]
    rep = find_collisions(StraightFlow(p0, np.eye(2), p1, np.eye(2)), closed=True)
    assert rep.in_source == [((1, 2), (4, 5)), ((2,), (4, 5)), ((2, 3), (4, 5))]  # the vertex and its two edges
    assert rep.collision_free and rep.in_target == []


@pytest.mark.parametrize("factor, collides", [(0.95, True), (2.05, False)])
def test_the_curvature_bound_holds_when_the_chord_cannot_follow_the_shape(factor, collides):
    """The 2D case above lifted into the plane z = 0 of 3D, with static points far off: the affine fit
    of a planar 3D shape is singular, so the chords are checked in plain coordinates and the slack is
    the curvature bound alone."""
    tol = 1e-3
    inner = _arc_past_a_point("outside", factor * tol)
    p0 = np.zeros((6, 3))
    p0[:2, :2] = inner.positions(0.0)
    p0[2:, :2] = [[9.0, 9.0], [-9.0, 9.0], [9.0, -9.0], [-9.0, -9.0]]
    p1 = p0.copy()
    p1[:2, :2] = inner.positions(1.0)
    e1 = np.stack([np.eye(3)] * 6)
    e1[0, :2, :2] = so2.matrix_from_angle(1.0)
    flow = RotationalFlow(p0, np.stack([np.eye(3)] * 6), p1, e1)
    rep = find_collisions(flow, segments=np.zeros((0, 2), int), tol=tol)
    assert rep.collision_free is not collides
    if collides:
        assert {(c.first, c.second) for c in rep.contacts} == {((0,), (1,))}
