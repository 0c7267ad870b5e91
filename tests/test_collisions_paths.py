"""The detector's and the repair's own paths on small constructed shapes (each test well under a second).

How the time line is cut (the chords' slack rule, in world units), point sets, contacts at exactly ``tol``,
crossings already in S[0] that slide along the path, the position cache, units, and repair's local blend.
"""

from __future__ import annotations

import numpy as np
import pytest

from rotflow import TOL, RotationalFlow, StraightFlow, so2, so3
from rotflow.collisions import CollisionReport, find_collisions, motion_bounds, repair, static_contacts, trajectory_of
from rotflow.collisions.detect import _Positions
from rotflow.collisions.trajectory import Trajectory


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
    ends when vertex 1 passes over segment (2, 3) at t = 1/3, a contact of two elements already meeting in S[0]."""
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
