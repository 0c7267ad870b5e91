"""The detector's and the repair's own paths on small constructed shapes, with expected values from the geometry.

How the time line is cut (the chords' slack rule, the affine fit), point sets, contacts at exactly ``tol`` and at
t = 1, crossings already in S[0] that slide along the path, the position cache, units, the bounds reached, repair's
blend, bisection, region and fallbacks on a slot, and kernel cases (parallel segments, plane near misses, the grid).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from rotflow import TOL, RotationalFlow, StraightFlow, shapes, so2, so3
from rotflow._kernels import collide as C
from rotflow.collisions import CollisionReport, find_collisions, motion_bounds, repair, static_contacts, trajectory_of
from rotflow.collisions.bounds import breakpoints
from rotflow.collisions.detect import _Positions
from rotflow.collisions.trajectory import Trajectory

# the detector on numba at every size here (the default gives small shapes to numpy); .ci/run runs these
# modules again under ROTFLOW_KERNELS=numpy
pytestmark = pytest.mark.usefixtures("numba_kernels")


def _helices(alpha, h, r=1.0):
    """Point A at (r, 0, 0) turns by +alpha about z rising h, B at (-r, 0, 0) by -alpha rising -h (they pass 2 h t* apart
    at t* = pi / (2 alpha), and meet there when h = 0)."""
    p0 = np.array([[r, 0.0, 0.0], [-r, 0.0, 0.0]])
    rot = np.stack([so3.matrix_from_axis_angle([0, 0, 1], alpha), so3.matrix_from_axis_angle([0, 0, 1], -alpha)])
    p1 = np.einsum("nij,nj->ni", rot, p0) + np.array([[0, 0, h], [0, 0, -h]])
    return RotationalFlow(p0, np.stack([np.eye(3)] * 2), p1, rot)


def test_chords_keep_the_slack_below_a_sixteenth_of_the_typical_length():
    """Two points on helices of radius r, turning alpha: |x''| = r alpha^2, and (fewer than 5 points: no affine fit)
    every chord of span s strays M s^2 / 8, at most chord_slack times the nearest-neighbour distance 2 r; the first chord
    fits, so none is halved, and none is shorter than half the longest allowed (the chords are not wasted)."""
    alpha, r = 0.8 * np.pi, 1.0
    flow = _helices(alpha, 3.0, r)  # tall helices: the shapes' size (6.4) is far from the typical length (2)
    speed, accel = motion_bounds(flow)
    np.testing.assert_allclose(accel, r * alpha**2, rtol=1e-12)
    np.testing.assert_allclose(speed, np.hypot(r * alpha, 3.0), rtol=1e-12)
    ends = []
    rep = find_collisions(flow, progress=ends.append)  # a 3D point set: no segments given
    assert rep.collision_free and rep.contacts == [] and rep.in_source == [] and rep.in_target == []
    assert rep.stats["chords"] == len(ends) and rep.stats["retries"] == 0
    assert ends[-1] == 1.0 and np.all(np.diff(ends) > 0)
    spans = np.diff(np.r_[0.0, ends])
    allowed = TOL.chord_slack * 2 * r
    stray = r * alpha**2 * spans**2 / 8
    assert np.all(stray <= allowed * (1 + 1e-12)), stray / allowed
    assert np.all(stray[:-1] >= allowed / 4), stray / allowed


def test_a_point_set_meets_at_the_closed_form_time():
    """The same helices at equal heights meet at t* = pi / (2 alpha); a point set needs no segments."""
    alpha = 0.7 * np.pi
    flow = _helices(alpha, 0.0)
    rep = find_collisions(flow)
    t_star = np.pi / (2 * alpha)
    assert not rep.collision_free and t_star - 1e-6 <= rep.first_collision <= t_star + 1e-8
    c = rep.contacts[0]
    assert (c.kind, c.first, c.second) == ("vertex-vertex", (0,), (1,))
    np.testing.assert_allclose(c.point, [0.0, 1.0, 0.0], atol=1e-6)  # A at angle pi/2 meets B at angle -pi/2 + pi
    assert c.distance <= 2 * rep.stats["tol"]


@pytest.mark.parametrize("scale, shift", [(1e-3, 0.0), (1e3, 0.0), (1.0, 1e6)])
@pytest.mark.parametrize("factor, collides", [(0.95, True), (2.05, False)])
def test_the_curvature_bound_holds_in_any_units(scale, shift, factor, collides):
    """A point on an arc passing a static one at 0.95 or 2.05 tol outside the circle (the chord is farther from it
    than the arc), the whole scene scaled or moved: contacts do not depend on units or position."""
    theta = 1.0
    tol = 1e-3 * scale
    rad = 1.0 + factor * 1e-3
    p0 = np.array([[1.0, 0.0], rad * np.array([np.cos(theta / 2), np.sin(theta / 2)])])
    e1 = so2.matrix_from_angle(np.array([theta, 0.0]))
    p1 = p0.copy()
    p1[0] = e1[0] @ p0[0]
    flow = RotationalFlow(p0 * scale + shift, np.stack([np.eye(2)] * 2), p1 * scale + shift, e1)
    rep = find_collisions(flow, segments=np.zeros((0, 2), int), tol=tol)
    assert rep.collision_free is not collides
    assert rep.stats["tol"] == pytest.approx(tol, rel=1e-12)
    if collides:
        assert abs(rep.first_collision - 0.5) < 0.06
        np.testing.assert_allclose(rep.contacts[0].point[:2], np.array([np.cos(0.5), np.sin(0.5)]) * scale + shift,
                                   atol=3e-3 * scale)


def test_static_contacts_count_a_distance_of_exactly_tol():
    """A thin closed rectangle, its long sides 0.25 apart: with tol = 0.25 every vertex touches the opposite side and the
    two sides touch; a hair below, nothing does."""
    p = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 0.25], [0.0, 0.25]])
    traj = trajectory_of(StraightFlow(p, np.eye(2), p, np.eye(2)))
    x = traj.evaluate(0.0)
    assert static_contacts(traj, x, 0.25) == [((0,), (2, 3)), ((0, 1), (2, 3)), ((1,), (2, 3)), ((2,), (0, 1)),
                                              ((3,), (0, 1))]
    assert static_contacts(traj, x, 0.2499) == []
    points = trajectory_of(StraightFlow(p[:2], np.eye(2), p[:2], np.eye(2)), segments=np.zeros((0, 2), int))
    assert static_contacts(points, points.evaluate(0.0), 1.0) == [((0,), (1,))]
    assert static_contacts(points, points.evaluate(0.0), 0.999) == []


def test_a_crossing_already_in_the_source_that_slides_off_is_not_blamed_on_the_path():
    """A bow tie whose vertex 1 slides from (1, 1) to (1/4, 1/4): the crossing of (0, 1) and (2, 3) it starts with
    ends when vertex 1 passes over segment (2, 3) at t = 2/3, a contact of two elements already meeting in S[0]."""
    p0 = np.array([[0.0, 0.0], [1.0, 1.0], [1.0, 0.0], [0.0, 1.0]])
    p1 = p0.copy()
    p1[1] = [0.25, 0.25]
    rep = find_collisions(StraightFlow(p0, np.eye(2), p1, np.eye(2)))
    assert rep.in_source == [((0, 1), (2, 3))] and rep.in_target == []
    assert rep.collision_free and rep.first_collision is None
    # a clean quadrilateral whose vertex 1 is pushed through the opposite side is blamed
    q0 = np.array([[0.0, 0.0], [0.4, 0.4], [1.0, 0.0], [0.0, 1.0]])
    q1 = q0.copy()
    q1[1] = [0.8, 0.8]  # crosses x + y = 1 at t = 1/4, so (0, 1) crosses (2, 3) in S[1]
    rep = find_collisions(StraightFlow(q0, np.eye(2), q1, np.eye(2)))
    assert rep.in_source == [] and rep.in_target == [((0, 1), (2, 3))]
    assert not rep.collision_free and rep.first_collision == pytest.approx(0.25, abs=1e-8)
    assert {(c.first, c.second) for c in rep.contacts} == {((1,), (2, 3))}


def test_a_contact_at_time_zero_of_the_last_points_is_left_out():
    """Points 2 and 3 (the last) touch at t = 0 and separate; points 0 and 1 meet at t = 1/2."""
    a = np.array([[5.0, 0.0, 0.0], [7.0, 0.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]])
    b = np.array([[7.0, 0.0, 0.0], [5.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, -1.0, 0.0]])
    rep = find_collisions(StraightFlow(a, np.eye(3), b, np.eye(3)), segments=np.zeros((0, 2), int))
    assert rep.in_source == [((2,), (3,))] and rep.in_target == []
    assert rep.first_collision == pytest.approx(0.5, abs=1e-8)
    assert [(c.first, c.second) for c in rep.contacts] == [((0,), (1,))]


@pytest.mark.parametrize("static, far, runner, other", [(0, 1, 2, 3), (2, 3, 1, 0)])
def test_only_the_pairs_of_elements_meeting_in_the_source_are_left_out(static, far, runner, other):
    """Points ``runner`` and ``other`` touch at t = 0 and separate; the runner goes on past a static point (t = 1/2), a
    pair that shares the runner with the excluded one but not the other point: it is still searched, and found."""
    a, b = np.zeros((4, 3)), np.zeros((4, 3))
    a[[static, far, runner, other]] = [[5.0, 0.0, 0.0], [0.0, 10.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]
    b[[static, far, runner, other]] = [[5.0, 0.0, 0.0], [0.0, 10.0, 0.0], [10.0, 0.0, 0.0], [0.0, -1.0, 0.0]]
    rep = find_collisions(StraightFlow(a, np.eye(3), b, np.eye(3)), segments=np.zeros((0, 2), int))
    assert rep.in_source == [tuple(sorted([(runner,), (other,)]))] and rep.in_target == []
    assert rep.first_collision == pytest.approx(0.5, abs=1e-8)
    assert [(c.first, c.second) for c in rep.contacts] == [tuple(sorted([(static,), (runner,)]))]


def test_a_vertex_leaving_the_segment_it_touches_in_the_source_is_still_checked_against_the_others():
    """Vertex 4 lies on segment (2, 3) in S[0] and drops from (1, 0) to (1, -3), through segment (0, 1) at y = -2 at
    t = 2/3: only its pairs with (2, 3)'s primitives are left out, not those with lower-numbered ones."""
    p0 = np.array([[0.0, -2.0], [4.0, -2.0], [0.0, 0.0], [2.0, 0.0], [1.0, 0.0]])
    p1 = p0.copy()
    p1[4] = [1.0, -3.0]
    rep = find_collisions(StraightFlow(p0, np.eye(2), p1, np.eye(2)), segments=np.array([[0, 1], [2, 3]]))
    assert rep.in_source == [((4,), (2, 3))] and rep.in_target == []
    assert rep.first_collision == pytest.approx(2 / 3, abs=1e-8)
    assert [(c.first, c.second) for c in rep.contacts] == [((4,), (0, 1))]


@pytest.mark.parametrize("o, a, c, s, f", [(0, 1, 2, 3, 4), (0, 3, 2, 1, 4)])
def test_a_vertex_sliding_along_the_segment_it_touches_in_the_source_onto_the_next_is_not_blamed(o, a, c, s, f):
    """Vertex s lies on segment (a, c) in S[0] and slides along the line past c onto (c, f): every pair of a primitive
    holding s and one holding a or c is left out of the search (here s against (c, f)), whatever the labels."""
    p0 = np.zeros((5, 2))
    p0[[o, a, c, s, f]] = [[0.0, 5.0], [0.0, 0.0], [2.0, 0.0], [1.0, 0.0], [4.0, 0.0]]
    p1 = p0.copy()
    p1[s] = [3.0, 0.0]
    rep = find_collisions(StraightFlow(p0, np.eye(2), p1, np.eye(2)), segments=np.array([[o, a], [a, c], [c, f]]))
    assert rep.in_source == [((s,), (a, c))] and rep.in_target == [((s,), (c, f))]
    assert rep.collision_free and rep.stats["flagged"] == 0


_TRIANGLE = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.5, np.sqrt(0.75), 0.0]])


@pytest.mark.parametrize("elements", ["points", "mesh", "curve"])
def test_a_chord_is_halved_while_a_point_moves_more_than_twice_the_typical_length(elements):
    """Straight paths (no curvature slack), too few points for an affine fit, a typical length of 1 (the nearest
    neighbour's distance, the median edge of a mesh or of a curve): point 1 runs 10 past the static point 0, or a unit
    triangle moves 10 across its plane or along it. A chord moving a point more than 2 is halved, 1 -> 1/2 -> 1/4 -> 1/8
    (3 retries), then 8 chords of 1/8, the positions evaluated once per time; with max_chords = 4 no chord is halved
    below 2 / 4."""
    if elements == "points":
        a, move, kwargs = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]]), np.array([[0.0, 0.0, 0.0], [0.0, 10.0, 0.0]]), {}
    elif elements == "mesh":
        a, move, kwargs = _TRIANGLE, np.array([0.0, 0.0, 10.0]), dict(faces=np.array([[0, 1, 2]]))
    else:
        a, move, kwargs = _TRIANGLE[:, :2], np.array([10.0, 0.0]), dict(closed=True)
    flow = StraightFlow(a, np.eye(a.shape[1]), a + move, np.eye(a.shape[1]))
    for max_chords, span, retries in ((100_000, 1 / 8, 3), (4, 1 / 2, 1)):
        ends = []
        rep = find_collisions(flow, max_chords=max_chords, progress=ends.append, **kwargs)
        assert rep.collision_free and rep.stats["flagged"] == 0
        np.testing.assert_array_equal(ends, np.arange(1, round(1 / span) + 1) * span)
        assert (rep.stats["chords"], rep.stats["retries"]) == (len(ends), retries)
        assert rep.stats["evaluations"] == len(ends) + 1  # t = 0 and every chord's end (the halved chords' among them)


def test_a_planar_3d_shape_s_chords_carry_the_curvature_slack_alone():
    """Six points in the plane z = 0 of 3D (the affine fit is singular: no fit, a stretch of 1), each 0.51 (L) from its
    nearest neighbour; point 0 turns 1 rad on the unit circle (M = 1). The first chord is sqrt(L / (3 M)) long, its
    slack M s^2 / 8 = L / 24 within L / 16, so none is halved; the second runs to t = 1."""
    p0 = np.zeros((6, 3))
    p0[0, :2], p0[1, :2] = [1.0, 0.0], 1.5 * np.array([np.cos(0.5), np.sin(0.5)])
    near = np.linalg.norm(p0[0] - p0[1])
    p0[2:, :2] = [[9.0, 9.0], [9.0, 9.0 + near], [-9.0, -9.0], [-9.0, -9.0 - near]]
    e1 = np.stack([np.eye(3)] * 6)
    e1[0, :2, :2] = so2.matrix_from_angle(1.0)
    p1 = p0.copy()
    p1[0] = e1[0] @ p0[0]
    ends = []
    rep = find_collisions(RotationalFlow(p0, np.stack([np.eye(3)] * 6), p1, e1), progress=ends.append)
    assert rep.collision_free and rep.stats["retries"] == 0
    np.testing.assert_allclose(ends, [np.sqrt(near / 3), 1.0], rtol=1e-12)


@pytest.mark.parametrize("scale", [1.0, 1e-3])
def test_the_default_tol_is_a_billionth_of_the_diagonal_of_both_shapes(scale):
    """Two points swapping places on the x axis beside a third 5 above, all moved by 7 (and scaled): the box around both
    ends is 2 by 5, its diagonal sqrt(29)."""
    a = (np.array([[-1.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 5.0, 0.0]]) + 7.0) * scale
    b = a[[1, 0, 2]]
    rep = find_collisions(StraightFlow(a, np.eye(3), b, np.eye(3)), segments=np.zeros((0, 2), int))
    assert TOL.contact == 1e-9 and rep.stats["tol"] == pytest.approx(1e-9 * np.sqrt(29.0) * scale, rel=1e-12)
    assert rep.first_collision == pytest.approx(0.5, abs=1e-8)


def test_chords_lengthen_by_half_once_their_slack_falls_below_a_quarter_of_the_allowed():
    """A closed curve growing at a constant rate, x(t) = (1 + k t) x0: each chord's affine fit takes the growth out
    exactly and leaves the slack 2 |A^-1 - I| V s / 8, |A^-1 - I| = k s / (1 + k b) on the chord [b - s, b], which falls
    along the path. Every chord's slack is within a sixteenth of the typical length (the edge), and the next chord is
    1.5 times as long when it was below a quarter of that, as long otherwise (the last one: what is left)."""
    k, p0 = 3.0, shapes.ellipse(16)
    ends = []
    assert find_collisions(StraightFlow(p0, np.eye(2), (1 + k) * p0, np.eye(2)), progress=ends.append).collision_free
    t = np.r_[0.0, ends]
    s = np.diff(t)
    allowed = TOL.chord_slack * np.median(np.linalg.norm(p0 - np.roll(p0, -1, axis=0), axis=1))
    slack = 2 * (k * s / (1 + k * t[1:])) * (k * np.linalg.norm(p0, axis=1).max()) * s / 8
    assert np.all(slack <= allowed * (1 + 1e-9))
    grown = slack[:-2] < allowed / 4
    assert grown.any() and not grown.all()
    np.testing.assert_allclose(s[1:-1] / s[:-2], np.where(grown, 1.5, 1.0), rtol=1e-9)


def test_points_that_touch_all_along_are_not_blamed_on_the_path():
    """Points 1 and 2 coincide and turn together (over several chords): touching in S[0], all along and in S[1], which
    is never a new contact."""
    turn = so3.matrix_from_axis_angle([0, 0, 1], 0.8 * np.pi)
    p0 = np.array([[5.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 0.0, 0.0]])
    p1 = np.r_[p0[:1], [turn @ p0[1]] * 2]
    flow = RotationalFlow(p0, np.stack([np.eye(3)] * 3), p1, np.stack([np.eye(3), turn, turn]))
    rep = find_collisions(flow)
    assert rep.stats["chords"] > 1
    assert rep.in_source == [((1,), (2,))] and rep.in_target == [((1,), (2,))]
    assert rep.collision_free and rep.contacts == []
    assert rep.stats["flagged"] == 0  # left out of the search, not refined to time_tol and dropped afterwards


def test_the_position_cache_keeps_the_most_recently_used_times():
    calls = []

    def evaluate(t):
        calls.append(t)
        return np.full((2, 3), t)

    traj = Trajectory(evaluate, np.zeros(2), np.zeros(2), np.zeros(0), 3)
    assert _Positions(traj).size == 256
    pos = _Positions(traj, size=4)
    for t in (0.0, 0.1, 0.2, 0.3, 0.0):  # the last is a hit, and becomes the most recent
        pos(t)
    assert pos.evaluations == 4 and calls == [0.0, 0.1, 0.2, 0.3]
    pos(0.4)  # evicts 0.1, the least recently used
    assert pos(0.0)[0, 0] == 0.0 and pos.evaluations == 5
    pos(0.1)
    assert pos.evaluations == 6 and calls[-1] == 0.1
    # about 5e8 bytes of float64 points at most: 208 times of 10^5 points (24 bytes a point)
    big = Trajectory(evaluate, np.zeros(10**5), np.zeros(10**5), np.zeros(0), 3)
    assert _Positions(big).size == 208
    bad = Trajectory(lambda t: np.full((2, 3), np.nan), np.zeros(2), np.zeros(2), np.zeros(0), 3)
    with pytest.raises(ValueError, match="not finite"):
        _Positions(bad)(0.5)


def test_a_report_built_from_its_verdict_alone():
    rep = CollisionReport(True, None)
    assert rep.contacts == [] and rep.in_source == [] and rep.in_target == [] and rep.stats == {} and rep.dim == 3
    assert rep.to_dict() == {"collision_free": True, "first_collision": None, "contacts": [], "n_contacts": 0,
                             "in_source": 0, "in_target": 0}


# -- repair on a slot: one vertex's turn lifts it through the opposite side ------------------------------------


def _slot(turn=-0.9 * np.pi, m=12, gap=0.1, k=6, d=0.5):
    """A closed slot of 2 m points, unit spacing, its sides ``gap`` apart; vertex k of the bottom side slides d along it
    while its frame turns by ``turn``: its arc (radius d / (2 sin(turn/2))) bulges into the slot and meets the top side."""
    p0 = np.r_[np.c_[np.arange(m, dtype=float), np.zeros(m)], np.c_[np.arange(m, dtype=float)[::-1], np.full(m, gap)]]
    p1 = p0.copy()
    p1[k, 0] += d
    e1 = np.stack([np.eye(2)] * len(p0))
    e1[k] = so2.matrix_from_angle(turn)
    return p0, p1, e1


def _slot_contact_time(turn=-0.9 * np.pi, gap=0.1, d=0.5):
    """When the arc of the sliding vertex first rises to the top side (y = gap), from the circle's centre and radius."""
    half = abs(turn) / 2
    rho, below = d / (2 * np.sin(half)), d / (2 * np.tan(half))
    start = np.pi - (np.pi / 2 - half)  # the start's angle about the centre, which turns clockwise by |turn|
    return (start - (np.pi - np.arcsin((gap + below) / rho))) / abs(turn)


def test_repair_blends_the_rotations_near_the_contact_by_the_least_amount():
    p0, p1, e1 = _slot()
    n = len(p0)
    flow = RotationalFlow(p0, np.stack([np.eye(2)] * n), p1, e1)
    rep = find_collisions(flow)
    t_star = _slot_contact_time()
    assert not rep.collision_free and t_star - 1e-6 <= rep.first_collision <= t_star + 1e-8
    assert [(c.first, c.second) for c in rep.contacts] == [((6,), (16, 17))]
    assert find_collisions(RotationalFlow(p0, np.stack([np.eye(2)] * n), p1, np.swapaxes(e1, 1, 2))).collision_free  # outward
    fixed = repair(flow, report=rep)
    info = fixed.repair_info
    # the vertex's turn is blended toward the (nearly identity) global rotation: half of it, 0.45 pi, keeps the arc
    # below the top side ((d / 2) tan(turn / 4) < gap), a quarter or 3/8 or 7/16 less does not
    assert (info.method, info.blend, info.rings) == ("local blend", 0.5, 2)
    assert [(a["method"], a["rings"], a["blend"], a["collision_free"]) for a in info.attempts] == [
        ("local blend", 2, 1.0, True), ("local blend", 2, 0.5, True), ("local blend", 2, 0.25, False),
        ("local blend", 2, 0.375, False), ("local blend", 2, 0.4375, False)]
    # the weights reach 4 rings (2 fully, then 2/3 and 1/3) around the contact's vertices 6, 16, 17 of the cycle
    ring = np.min([np.minimum(np.abs(np.arange(n) - s), n - np.abs(np.arange(n) - s)) for s in (6, 16, 17)], axis=0)
    assert info.vertices_changed == int((ring <= 4).sum()) == 19
    assert info.max_rotation_change_deg == pytest.approx(81.0, abs=0.05)  # half of 162 degrees, less the tiny global turn
    assert info.before is rep and info.after.collision_free and find_collisions(fixed).collision_free
    assert np.array_equal(fixed.positions(0.0), p0) and np.array_equal(fixed.positions(1.0), p1)
    d = info.to_dict()
    assert (d["method"], d["blend"], d["rings"], d["first_collision_before"], d["attempts"]) == (
        "local blend", 0.5, 2, rep.first_collision, 5)


def test_repair_of_a_prealigned_flow_keeps_it_prealigned():
    from rotflow import AlignedFlow

    p0, p1, e1 = _slot()
    flow = AlignedFlow(p0, np.stack([np.eye(2)] * len(p0)), p1, e1, align="rigid")
    assert not find_collisions(flow).collision_free
    fixed = repair(flow, bisect_steps=1)
    assert isinstance(fixed, AlignedFlow) and fixed.repair_info.method == "local blend" and fixed.repair_info.blend == 0.5
    assert np.array_equal(fixed.positions(0.0), p0) and np.array_equal(fixed.positions(1.0), p1)
    assert find_collisions(fixed).collision_free


def test_repair_falls_back_to_the_prealigned_flow_and_then_the_straight_line():
    from rotflow.collisions import RepairError

    p0, p1, e1 = _slot()
    flow = RotationalFlow(p0, np.stack([np.eye(2)] * len(p0)), p1, e1)
    fixed = repair(flow, max_rings=1)  # no region tried: straight to the fallbacks
    info = fixed.repair_info
    assert isinstance(fixed, StraightFlow) and (info.method, info.vertices_changed) == ("straight line", len(p0))
    assert [(a["method"], a["collision_free"]) for a in info.attempts] == [("rigid prealignment", False), ("straight line", True)]
    assert np.array_equal(fixed.positions(1.0), p1)
    with pytest.raises(RepairError, match=r"0 candidates tried; the original first collides at t = 0\.15105") as err:
        repair(flow, max_rings=1, fallback=False)
    assert err.value.report.first_collision == pytest.approx(_slot_contact_time(), abs=1e-6)
    # two points turning by 0.9 pi in opposite directions: their common half turn, as one rigid motion, is free
    q0 = np.array([[1.0, 0.0], [-1.0, 0.0]])
    r1 = so2.matrix_from_angle(np.array([0.9, -0.9]) * np.pi)
    two = RotationalFlow(q0, np.eye(2), np.einsum("nij,nj->ni", r1, q0), r1)
    none = np.zeros((0, 2), int)
    rigid = repair(two, segments=none, max_rings=1)
    assert rigid.repair_info.method == "rigid prealignment" and rigid.repair_info.vertices_changed == 2
    assert [(a["method"], a["collision_free"]) for a in rigid.repair_info.attempts] == [("rigid prealignment", True)]
    np.testing.assert_allclose(rigid.positions(1.0), two.positions(1.0), atol=1e-12)
    blended = repair(two, segments=none, bisect_steps=1).repair_info
    assert (blended.method, blended.blend, blended.vertices_changed) == ("global blend", 1.0, 2)
    assert blended.max_rotation_change_deg == pytest.approx(18.0, abs=1e-9)  # 162 degrees each, the global turn 180


@pytest.mark.parametrize("far", [4, 5])
def test_the_blend_is_global_when_its_weights_reach_every_vertex(far):
    """The slot with a graph of its own: a chain from the contact vertex 6 to a vertex ``far`` rings away, every other
    vertex beside 6. Two rings are blended fully and two more partly, so at 4 rings every vertex changes (a global blend)
    and at 5 the last one does not (a local blend)."""
    p0, p1, e1 = _slot()
    n = len(p0)
    path = [6] + list(range(far))
    edges = list(zip(path[:-1], path[1:])) + [(6, v) for v in range(n) if v not in path]
    info = repair(RotationalFlow(p0, np.stack([np.eye(2)] * n), p1, e1), edges=np.array(edges), bisect_steps=1).repair_info
    assert (info.rings, info.blend) == (2, 0.5)
    assert (info.method, info.vertices_changed) == (("global blend", n) if far == 4 else ("local blend", n - 1))


def test_repair_depends_on_the_frames_relative_rotations_only():
    """The slot with every frame turned by 0.7 rad at both ends (e0 = R0, e1 = E1 R0): the same relative rotations, the
    same repair."""
    p0, p1, e1 = _slot()
    n, r0 = len(p0), so2.matrix_from_angle(0.7)
    plain = repair(RotationalFlow(p0, np.stack([np.eye(2)] * n), p1, e1), bisect_steps=1).repair_info
    turned = repair(RotationalFlow(p0, np.stack([r0] * n), p1, e1 @ r0), bisect_steps=1).repair_info
    assert (turned.method, turned.blend, turned.rings, turned.vertices_changed) == ("local blend", 0.5, 2, 19)
    assert turned.max_rotation_change_deg == pytest.approx(plain.max_rotation_change_deg, abs=1e-9)


def test_repair_of_a_point_set_grows_its_region_over_nearest_neighbours():
    """The two points on helices meeting at t* (a 3D point set, no elements): each is the other's nearest neighbour, so
    the region of two rings holds both, and half their turn blended toward the global one clears the path."""
    info = repair(_helices(0.7 * np.pi, 0.0), bisect_steps=1).repair_info
    assert (info.method, info.blend, info.rings, info.vertices_changed) == ("global blend", 0.5, 2, 2)
    assert info.after.collision_free


def test_the_fallbacks_of_a_prealigned_flow_end_at_its_own_target():
    """The slot prealigned, no region tried: the fallbacks start from the flow's own ends, not its inner flow's (whose
    target is S[1] rigidly moved back onto S[0], 0.02 off here)."""
    from rotflow import AlignedFlow

    p0, p1, e1 = _slot()
    flow = AlignedFlow(p0, np.stack([np.eye(2)] * len(p0)), p1, e1, align="rigid")
    assert np.abs(flow.inner.positions(1.0) - p1).max() > 0.01
    fixed = repair(flow, max_rings=1)
    assert isinstance(fixed, StraightFlow) and fixed.repair_info.method == "straight line"
    assert np.array_equal(fixed.positions(0.0), p0) and np.array_equal(fixed.positions(1.0), p1)
    assert np.array_equal(fixed.frames(1.0), e1)


def test_repair_checks_an_open_curve_as_open():
    """Vertex 1 of the open curve (0,0)-(0,2)-(2,2)-(2,0) drops to (1, -1): it crosses the closing segment (3, 0) at
    t = 2/3, which only a closed curve has; open, the flow is free and repair leaves it alone."""
    p0 = np.array([[0.0, 0.0], [0.0, 2.0], [2.0, 2.0], [2.0, 0.0]])
    p1 = p0.copy()
    p1[1] = [1.0, -1.0]
    flow = StraightFlow(p0, np.eye(2), p1, np.eye(2))
    assert find_collisions(flow).first_collision == pytest.approx(2 / 3, abs=1e-8)
    assert repair(flow, closed=False) is flow and flow.repair_info.method == "none"


def test_ring_distances_and_the_geodesic_blend():
    from rotflow.collisions.repair import _log_blend, _rings

    path = np.array([[0, 1], [1, 2], [2, 3], [3, 4], [4, 5]])
    assert _rings(path, 6, np.array([0]), 3).tolist() == [0, 1, 2, 3, 4, 4]
    assert _rings(path, 7, np.array([2, 5]), 2).tolist() == [2, 1, 0, 1, 1, 0, 3]  # vertex 6 is on no edge
    angles, g, keep = np.array([0.3, -2.0, 2.5]), 0.5, np.array([1.0, 0.0, 0.5])
    out = _log_blend(so2.matrix_from_angle(angles), so2.matrix_from_angle(g), keep)
    np.testing.assert_allclose(so2.angle_from_matrix(out), [0.3, 0.5, 0.5 + 0.5 * 2.0], atol=1e-12)
    rel3 = so3.matrix_from_axis_angle([0.0, 0.0, 1.0], angles)
    out3 = _log_blend(rel3, so3.matrix_from_axis_angle([0.0, 0.0, 1.0], g), keep)
    np.testing.assert_allclose(out3, so3.matrix_from_axis_angle([0.0, 0.0, 1.0], np.array([0.3, 0.5, 1.5])), atol=1e-12)


def test_the_blend_weights_fall_to_zero_over_as_many_rings_again():
    """Repaired frames at t = 1: vertex i's rotation is the global one's angle g blended by lam w_i, with w = 1 within 2
    rings of the contact and (5 - ring) / 3 beyond (2/3, 1/3, then 0); g from a Kabsch fit of S[0] onto S[1]."""
    p0, p1, e1 = _slot()
    n = len(p0)
    fixed = repair(RotationalFlow(p0, np.stack([np.eye(2)] * n), p1, e1), bisect_steps=1)
    a, b = p0 - p0.mean(axis=0), p1 - p1.mean(axis=0)
    u, _, vt = np.linalg.svd(a.T @ b)
    g = so2.angle_from_matrix((u @ vt).T)
    assert 0 < abs(g) < 0.01
    ring = np.min([np.minimum(np.abs(np.arange(n) - s), n - np.abs(np.arange(n) - s)) for s in (6, 16, 17)], axis=0)
    w = np.clip((5 - ring) / 3, 0.0, 1.0)
    rel = np.zeros(n)
    rel[6] = -0.9 * np.pi
    expect = rel + 0.5 * w * (g - rel)  # lam = 1/2
    np.testing.assert_allclose(so2.angle_from_matrix(fixed.frames(1.0)), expect, rtol=1e-9, atol=1e-15)


def test_bounds_are_tight_for_helices_and_per_piece_for_key_frames():
    """On a helix |x'| and |x''| are constant: the bounds are reached (finite differences); a key-frame flow's bound is
    its pieces' over their durations (squared for |x''|), reached on the piece that turns fastest."""
    from rotflow.keyframes import KeyframeFlow

    flow = _helices(0.8 * np.pi, 0.5, 2.0)
    key_p = flow.positions(0.5)
    kf = KeyframeFlow([flow.positions(0.0), key_p, flow.positions(1.0)], [flow.frames(0.0), flow.frames(0.5), flow.frames(1.0)],
                      [0.0, 0.25, 1.0])
    t = np.linspace(0, 1, 4001)
    h = t[1] - t[0]
    for f, ends in ((flow, (0.0, 1.0)), (kf, (0.0, 0.25))):
        v, m = motion_bounds(f)
        x = f.positions(t)
        inside = (t[1:-1] > ends[0] + 2 * h) & (t[1:-1] < ends[1] - 2 * h)
        acc = np.linalg.norm(x[2:] - 2 * x[1:-1] + x[:-2], axis=-1)[inside] / h**2
        speed = np.linalg.norm(x[2:] - x[:-2], axis=-1)[inside] / (2 * h)
        np.testing.assert_allclose(acc.max(axis=0), m, rtol=1e-4)
        np.testing.assert_allclose(speed.max(axis=0), v, rtol=1e-4)
    v, m = motion_bounds(kf)  # the first piece turns 0.4 pi in a quarter of the time: 2 alpha r / 1, r (2 alpha)^2
    np.testing.assert_allclose(m, 2.0 * (0.8 * np.pi * 2) ** 2, rtol=1e-9)
    assert breakpoints(kf).tolist() == [0.25] and breakpoints(flow).tolist() == []


def test_a_key_frame_flow_s_later_piece_is_checked_too():
    """A circle that stands still until t = 1/4, then two opposite vertices are pushed 1.5 toward each other (they meet
    at 2/3 of the piece): the contact at t = 1/4 + 3/4 * 2/3 = 3/4."""
    from rotflow.keyframes import KeyframeFlow

    a = np.linspace(0, 2 * np.pi, 16, endpoint=False)
    p0 = np.c_[np.cos(a), np.sin(a)]
    key = p0.copy()
    key[0], key[8] = p0[0] - [1.5, 0], p0[8] + [1.5, 0]
    rep = find_collisions(KeyframeFlow([p0, p0, key], [np.eye(2)] * 3, [0.0, 0.25, 1.0], flow=StraightFlow), closed=True)
    assert rep.first_collision == pytest.approx(0.75, abs=1e-8)


def test_a_prealigned_flow_has_bounds_its_paths_respect_and_maps_contacts_back():
    """The slot prealigned: its global motion is nearly nothing, so the sliding vertex's own arc dominates the bound; the
    contact found on the inner flow is reported where the vertex is at t*."""
    from rotflow import AlignedFlow

    p0, p1, e1 = _slot()
    flow = AlignedFlow(p0, np.stack([np.eye(2)] * len(p0)), p1, e1, align="rigid")
    v, m = motion_bounds(flow)
    t = np.linspace(0, 1, 2001)
    h = t[1] - t[0]
    x = flow.positions(t)
    acc = np.linalg.norm(x[2:] - 2 * x[1:-1] + x[:-2], axis=-1) / h**2
    assert np.all(acc <= m * (1 + 1e-6)) and acc[:, 6].max() > 0.9 * m[6]
    assert np.all(np.linalg.norm(np.diff(x, axis=0), axis=-1) / h <= v * (1 + 1e-6))
    rep = find_collisions(flow)
    c = rep.contacts[0]
    assert (c.first, c.second) == ((6,), (16, 17))
    np.testing.assert_allclose(c.point[:2], flow.positions(rep.first_collision)[6], atol=1e-6)
    assert c.point[2] == 0.0 and rep.to_dict()["contacts"][0]["point"] == pytest.approx(list(c.point[:2]))
    # a prealigned mesh keeps its triangles
    from rotflow import shapes

    pts, faces = shapes.icosphere(1)
    traj = trajectory_of(AlignedFlow(pts, np.eye(3), pts * 1.1, np.eye(3), align="rigid"), faces=faces)
    assert np.array_equal(traj.faces, faces) and traj.segments is None and traj.dim == 3


def test_elements_are_kept_as_int64_whatever_integers_they_are_given_in():
    """The kernels are compiled for int64 elements: int32 faces and segments are converted, with the same values."""
    pts, faces = shapes.icosphere(1)
    flow = StraightFlow(pts, np.eye(3), pts * 1.1, np.eye(3))
    for key, elems in (("faces", faces), ("segments", faces[:, :2])):
        traj = trajectory_of(flow, **{key: elems.astype(np.int32)})
        assert getattr(traj, key).dtype == np.int64 and np.array_equal(getattr(traj, key), elems)


def _sampled_motion(traj, t):
    """Each point's acceleration (second differences) and speed (first differences) on the even times ``t``."""
    h = t[1] - t[0]
    x = np.stack([traj.evaluate(s) for s in t])
    return np.linalg.norm(x[2:] - 2 * x[1:-1] + x[:-2], axis=-1) / h**2, np.linalg.norm(np.diff(x, axis=0), axis=-1) / h


def test_medial_bounds_are_reached_by_a_growing_spoke_and_segments_join_hubs_to_ends():
    """One up spoke grows e^3 times, nothing else moves: its end accelerates by 9 l(t) and runs at 3 l(t), at most
    9 l_max and 3 l_max, both reached at t = 1. The segments join every spoke's tail to its end."""
    from rotflow.medial import MedialFlow, MedialStraightFlow, ellipsoid_model

    a = ellipsoid_model(3, 5)
    lengths = a.up_lengths.copy()
    lengths[7] *= np.exp(3.0)
    b = a.copy(up_lengths=lengths)
    t = np.linspace(0, 1, 201)
    for cls in (MedialFlow, MedialStraightFlow):
        traj = trajectory_of(cls(a, b))
        assert traj.accel[7] == pytest.approx(9 * lengths[7], rel=1e-12)
        assert traj.speed[7] == pytest.approx(3 * lengths[7], rel=1e-12)
        acc, speed = _sampled_motion(traj, t)
        assert np.all(acc <= traj.accel * (1 + 1e-6) + 1e-6) and acc[:, 7].max() > 0.98 * traj.accel[7]
        assert np.all(speed <= traj.speed * (1 + 1e-6) + 1e-6) and speed[:, 7].max() > 0.98 * traj.speed[7]
    n, m = a.n_atoms, len(a.crest_atoms)
    assert traj.dim == 3 and traj.labels == {"boundary": (0, 2 * n + m), "hubs": (2 * n + m, 3 * n + m), "crest bases": (3 * n + m, 3 * n + 2 * m)}
    x0 = traj.evaluate(0.0)
    tails, ends = x0[traj.segments[:, 0]], x0[traj.segments[:, 1]]
    np.testing.assert_allclose(tails, np.r_[a.hubs, a.hubs, a.crest_bases], atol=1e-12)
    np.testing.assert_allclose(ends, np.r_[a.up_ends(), a.down_ends(), a.crest_ends()], atol=1e-12)


# -- kernels: both implementations ------------------------------------------------------------------------------


@pytest.mark.parametrize("impl", ["numba", "numpy"])
def test_parallel_segments_meet_where_they_start_to_overlap_and_a_plane_near_miss_is_no_hit(impl):
    """Parallel segments: Ericson's choice, the closest pair at the start of their overlap (both kernels alike).
    A segment crossing a triangle's plane 0.7 beside it does not hit it; one crossing inside does."""
    x = np.array([[0.0, 0, 0], [2.0, 0, 0], [0.5, 1, 0], [2.5, 1, 0]])
    seg = np.array([[0, 1], [2, 3]])
    c = getattr(C, f"_closest_points_{impl}")(np.array([[0, 1]]), seg, seg, x)
    np.testing.assert_allclose(c, [[[0.5, 0, 0], [0.5, 1, 0]]], atol=1e-15)
    x = np.array([[0.0, 0, 0], [1.0, 0, 0], [0.0, 1, 0], [1.0, 1, -1], [1.0, 1, 1], [0.25, 0.25, -1], [0.25, 0.25, 1]])
    hits = getattr(C, f"_segment_triangle_hits_{impl}")(np.array([[0, 0], [1, 0]]), np.array([[3, 4], [5, 6]]),
                                                          np.array([[0, 1, 2]]), x, 1e-9)
    assert hits.tolist() == [False, True]


@pytest.mark.parametrize("impl", ["numba", "numpy"])
def test_chord_pass_reports_a_pair_once_when_its_boxes_share_many_cells(impl):
    """Ten static points and two that sweep 11 units along x toward each other (meeting at t = 1/2): the two long
    boxes overlap in several grid cells, and the pair is reported once."""
    xa = np.r_[np.c_[np.arange(10.0), np.ones(10), np.zeros(10)], [[-1.0, 0, 0], [10.0, 0, 0]]]
    xb = xa.copy()
    xb[10, 0], xb[11, 0] = 10.0, -1.0
    pts = np.arange(12)[:, None]
    lo, hi = np.minimum(xa, xb) - 1e-9, np.maximum(xa, xb) + 1e-9
    pairs, toi = getattr(C, f"_chord_pass_{impl}")(lo, hi, pts, lo, hi, pts, True, None, xa, xb, np.zeros(12), 1e-9)
    assert pairs.tolist() == [[10, 11]] and toi[0] == pytest.approx(0.5, abs=1e-9)
    pairs, _ = getattr(C, f"_chord_pass_{impl}")(lo, hi, pts, lo, hi, pts, False, None, xa, xb, np.zeros(12), 1e-9)
    assert sorted(map(tuple, pairs.tolist())) == [(10, 11), (11, 10)]


def test_chords_follow_an_affine_fit_only_when_it_is_determined_and_near_the_identity():
    """The chord's coordinates: the best affine map A from its start to its end is taken out when at least d + 2 points
    fix it and |A^-1 - I| < 1/2; otherwise the identity (and a stretch of 1)."""
    from rotflow.collisions.detect import _compensation

    square = np.array([[0.0, 0, 0], [1.0, 0, 0], [1.0, 1, 0], [0.0, 1, 0]])
    for angle, fitted in ((np.radians(20), True), (np.radians(40), False)):  # |R^T - I| = 2 sin(angle / 2)
        xb = square @ np.r_[np.c_[so2.matrix_from_angle(angle).T, np.zeros(2)], [[0, 0, 1]]] + [3.0, -1.0, 0.0]
        yb, off, stretch = _compensation(square, xb, 2)
        if fitted:
            np.testing.assert_allclose(yb, square, atol=1e-12)
            assert off == pytest.approx(2 * np.sin(angle / 2), rel=1e-12) and stretch == pytest.approx(1.0, rel=1e-12)
        else:
            assert yb is xb and (off, stretch) == (0.0, 1.0)
    yb, off, stretch = _compensation(square, 0.8 * square, 2)  # a shrink: A^-1 = 1.25 I
    np.testing.assert_allclose(yb, square, atol=1e-12)
    assert off == pytest.approx(0.25, rel=1e-12) and stretch == pytest.approx(1.25, rel=1e-12)
    three = square[:3]  # d + 1 points: any affine map fits exactly, so none is taken out
    yb, off, stretch = _compensation(three, 0.8 * three, 2)
    assert (off, stretch) == (0.0, 1.0) and np.array_equal(yb, 0.8 * three)


def test_a_repair_by_a_fraction_of_a_degree_reports_it():
    """A slot 0.0013 wide and a turn of 1.6 degrees (the arc rises 0.25 tan(0.4 degrees) = 0.0017): half the blend (0.8
    degrees) is enough."""
    p0, p1, e1 = _slot(turn=-np.radians(1.6), gap=0.0013)
    fixed = repair(RotationalFlow(p0, np.stack([np.eye(2)] * len(p0)), p1, e1), bisect_steps=1)
    info = fixed.repair_info
    assert (info.method, info.blend) == ("local blend", 0.5)
    assert [a["collision_free"] for a in info.attempts] == [True, True]
    assert info.max_rotation_change_deg == pytest.approx(0.8, rel=1e-3)


def test_when_no_blend_can_help_the_region_grows_over_the_shape_then_the_fallbacks_are_tried():
    """Two points swap places on straight lines (identity frames), four static points around them make the global
    rotation exactly the identity: every blend is the same flow. Over a path of edges the region reaches every point at 4
    rings, the last region tried; then the prealigned flow and the straight line, which collide the same way."""
    from rotflow.collisions import RepairError

    q0 = np.array([[0.0, 0.0], [2.0, 0.0], [1.0, 10.0], [1.0, -10.0], [11.0, 0.0], [-9.0, 0.0]])
    q1 = q0.copy()
    q1[[0, 1]] = q0[[1, 0]]
    flow = RotationalFlow(q0, np.eye(2), q1, np.eye(2))
    none = np.zeros((0, 2), int)
    with pytest.raises(RepairError, match=r"\(4 candidates tried; the original first collides at t = 0\.5\)") as err:
        repair(flow, segments=none, edges=np.array([[0, 1], [1, 2], [2, 3], [3, 4], [4, 5]]), max_rings=100)
    assert err.value.report.contacts[0].first == (0,) and err.value.report.contacts[0].second == (1,)
    assert err.value.report.first_collision == pytest.approx(0.5, abs=1e-7)


def test_a_contact_made_at_the_end_counts_and_all_contacts_lists_every_pair():
    """Points 0 and 1 meet exactly at t = 1 (S[1] has them touching); points 2 and 3 meet at t = 1/2, 4 and 5 at 3/4."""
    a = np.array([[0.0, 0, 0], [2.0, 0, 0], [5.0, 0, 0], [7.0, 0, 0], [5.0, 5, 0], [8.0, 5, 0]])
    b = np.array([[1.0, 0, 0], [1.0, 0, 0], [7.0, 0, 0], [5.0, 0, 0], [8.0, 5, 0], [7.0, 5, 0]])
    none = np.zeros((0, 2), int)
    end = find_collisions(StraightFlow(a[:2], np.eye(3), b[:2], np.eye(3)), segments=none)
    assert end.in_target == [((0,), (1,))] and not end.collision_free
    assert 1.0 - 1e-8 <= end.first_collision <= 1.0
    flow = StraightFlow(a, np.eye(3), b, np.eye(3))
    first = find_collisions(flow, segments=none)
    assert first.first_collision == pytest.approx(0.5, abs=1e-8) and [c.first for c in first.contacts] == [(2,)]
    every = find_collisions(flow, segments=none, all_contacts=True)
    assert every.first_collision == pytest.approx(0.5, abs=1e-8)
    assert [(c.first, c.second) for c in every.contacts] == [((2,), (3,)), ((4,), (5,)), ((0,), (1,))]
    np.testing.assert_allclose([c.time for c in every.contacts], [0.5, 0.75, 1.0], atol=1e-8)


@pytest.mark.parametrize("order", [[0, 1, 2], [1, 2, 0], [2, 0, 1]])
def test_a_vertex_pushed_through_its_own_triangle_collapses_it_at_the_closed_form_time(order):
    """Vertex 1 goes straight from (1, 1) to (1, -1), through the opposite edge (2, 0) at t = 1/2: only the degenerate
    group sees it (the face's own vertex and its adjacent edges are never pairs), whichever column it stands in."""
    p0 = np.array([[0.0, 0.0, 0.0], [1.0, 1.0, 0.0], [2.0, 0.0, 0.0]])
    p1 = np.array([[0.0, 0.0, 0.0], [1.0, -1.0, 0.0], [2.0, 0.0, 0.0]])
    rep = find_collisions(StraightFlow(p0, np.eye(3), p1, np.eye(3)), faces=np.array([order]))
    assert rep.in_source == [] and rep.in_target == []
    assert [(c.kind, c.first, c.second) for c in rep.contacts] == [("degenerate", (1,), (2, 0))]
    assert rep.first_collision == pytest.approx(0.5, abs=1e-6)


def test_two_crossing_edges_of_a_mesh_meet_once():
    """Two triangles standing in the planes y = 0 and x = 1, the second moved down by 2: its bottom edge (3, 4) crosses
    the first's top edge (0, 1) at (1, 0, 0) at t = 1/2, one edge-edge contact (the pair counted once)."""
    pts = np.array([[0.0, 0, 0], [2.0, 0, 0], [1.0, 0, -2.0], [1.0, -1, 1], [1.0, 1, 1], [1.0, 0, 3.0]])
    p1 = pts.copy()
    p1[3:, 2] -= 2.0
    rep = find_collisions(StraightFlow(pts, np.eye(3), p1, np.eye(3)), faces=np.array([[0, 1, 2], [3, 4, 5]]))
    assert rep.in_source == [] and rep.first_collision == pytest.approx(0.5, abs=1e-8)
    assert [(c.kind, c.first, c.second) for c in rep.contacts] == [("edge-edge", (0, 1), (3, 4))]
    np.testing.assert_allclose(rep.contacts[0].point, [1.0, 0.0, 0.0], atol=1e-7)


def test_a_triangle_collapsed_in_the_source_that_stays_collapsed_is_left_out_of_the_search():
    """Vertex 1 lies on the opposite edge (2, 0) of face (0, 1, 2) in S[0] and the mesh translates: a degenerate pair
    already meeting, reported in S[0] and S[1], never flagged on the path (the degenerate group's exclusion)."""
    p0 = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [2.0, 0.0, 0.0], [0.0, 3.0, 0.0]])
    faces = np.array([[0, 1, 2], [0, 2, 3]])
    rep = find_collisions(StraightFlow(p0, np.eye(3), p0 + [0.0, 0.0, 1.0], np.eye(3)), faces=faces)
    assert rep.in_source == rep.in_target == [((1,), (0, 2, 3)), ((1,), (2, 0))]
    assert rep.collision_free and rep.contacts == []
    assert rep.stats["flagged"] == 0


def test_the_crest_bases_of_a_turning_medial_model_stay_within_their_bounds():
    """A model turned as a whole by 1.2 rad about an axis off its centre: every hub and crest base swings on a circle
    about that axis, a base at hub + E(t) o with o fixed in its hub's frame, so its acceleration adds theta^2 |o| to
    the hub's. On the ellipsoid (bases on their hubs) the bases reach exactly their circles' theta^2 r; on the real
    hippocampus s-rep (bases up to 0.5 off their hubs) the bounds hold everywhere and are nearly reached."""
    from rotflow.io.medial import read_medial
    from rotflow.medial import MedialFlow, ellipsoid_model

    turn = so3.matrix_from_axis_angle([0.0, 0.0, 1.0], 1.2)
    t = np.linspace(0, 1, 401)
    for a in (ellipsoid_model(3, 5), read_medial(Path(__file__).parent / "data" / "srep" / "hippocampus-5x5" / "header.xml")):
        pivot = a.hubs.mean(axis=0) + [3.0, 0.0, 0.0]
        b = a.transformed(turn, pivot - turn @ pivot)
        traj = trajectory_of(MedialFlow(a, b))
        acc, speed = _sampled_motion(traj, t)
        assert np.all(acc <= traj.accel * (1 + 1e-6) + 1e-6)
        assert np.all(speed <= traj.speed * (1 + 1e-6) + 1e-6)
        lo, hi = traj.labels["crest bases"]
        assert acc[:, lo:hi].max() > 0.95 * traj.accel[lo:hi].max()
        if not np.abs(a.crest_bases - a.hubs[a.crest_atoms]).max():  # the ellipsoid: the circles' own
            radius = np.linalg.norm((a.crest_bases - pivot)[:, :2], axis=1)
            np.testing.assert_allclose(acc[:, lo:hi].max(axis=0), 1.2**2 * radius, rtol=1e-3)


@pytest.mark.parametrize("align", ["translate", "rigid", "similarity"])
def test_a_translated_shape_s_aligned_flow_is_bounded_by_the_drift_of_its_centre(align):
    """A curve centred at (5, 2) moved by (3, 4): the aligned flow's inner flow stands still and the global motion is
    the centre's drift c1 - c0, so every point runs at exactly 5, without acceleration, and the bounds are exactly that."""
    from rotflow.align import AlignedFlow

    p0 = shapes.ellipse(16, center=(5.0, 2.0))
    flow = AlignedFlow(p0, np.eye(2), p0 + [3.0, 4.0], np.eye(2), align=align)
    v, m = motion_bounds(flow)
    np.testing.assert_allclose(v, 5.0, rtol=1e-12)
    np.testing.assert_allclose(m, 0.0, atol=1e-12)
    np.testing.assert_allclose(flow.velocities(0.5), np.tile([3.0, 4.0], (16, 1)), atol=1e-12)


def test_a_turned_shape_s_aligned_flow_is_bounded_by_its_circles():
    """A curve turned rigidly by 1 rad about its centroid, prealigned: the inner flow stands still and every point runs
    on a circle of radius r about the centroid, at speed r and acceleration r exactly, which the bounds are."""
    from rotflow.align import AlignedFlow

    p0 = shapes.ellipse(16, center=(5.0, 2.0))
    c, turn = p0.mean(axis=0), so2.matrix_from_angle(1.0)
    v, m = motion_bounds(AlignedFlow(p0, np.eye(2), (p0 - c) @ turn.T + c, np.stack([turn] * 16), align="rigid"))
    np.testing.assert_allclose(v, np.linalg.norm(p0 - c, axis=1), rtol=1e-12)
    np.testing.assert_allclose(m, np.linalg.norm(p0 - c, axis=1), rtol=1e-12)


def test_a_contact_s_point_and_distance_are_those_of_the_two_points_at_its_time():
    """Two points on a line approach at relative speed 2 and meet at t = 1/2: the contact's point is the midpoint of
    the two positions at the contact's time and its distance their gap there (at most the clearance band, not 0)."""
    a = np.array([[-1.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 5.0, 0.0]])
    b = np.array([[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 5.0, 0.0]])
    flow = StraightFlow(a, np.eye(3), b, np.eye(3))
    rep = find_collisions(flow, segments=np.zeros((0, 2), int))
    [c] = rep.contacts
    assert (c.first, c.second) == ((0,), (1,)) and c.time == pytest.approx(0.5, abs=1e-8)
    x = flow.positions(c.time)
    np.testing.assert_allclose(c.point, 0.5 * (x[0] + x[1]), atol=1e-15)
    assert c.distance == pytest.approx(np.linalg.norm(x[0] - x[1]), rel=1e-9) and 0 < c.distance <= 2 * rep.stats["tol"]


def test_each_contact_of_two_edges_is_listed_once():
    """Triangle (3, 4, 5) falls through triangle (0, 1, 2): its edge (3, 4) crosses edge (0, 1) at t = 1/2, and
    with ``all_contacts`` that pair is listed once, not once in each order (edges meet edges in one self-join)."""
    a = np.array([[0.0, 0.0, 0.0], [4.0, 0.0, 0.0], [0.0, 4.0, 0.0], [1.0, -1.0, 1.0], [1.0, 1.0, 1.0], [1.0, 0.0, 3.0]])
    b = a.copy()
    b[3:, 2] -= 2.0
    faces = np.array([[0, 1, 2], [3, 4, 5]])
    rep = find_collisions(StraightFlow(a, np.eye(3), b, np.eye(3)), faces=faces, all_contacts=True)
    edges = [(c.first, c.second) for c in rep.contacts if c.kind == "edge-edge"]
    assert len(edges) == 1 and {frozenset(edges[0])} == {frozenset([(0, 1), (3, 4)])}
    assert rep.first_collision == pytest.approx(0.5, abs=1e-8)
