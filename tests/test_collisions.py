"""Exact collision detection along the path and its repair (rotflow.collisions).

Closed-form cases: two points on helices that meet, a curve that pinches, a triangle folded onto its
neighbour by a turned frame. Then agreement with dense sampling by an independent static test (a
segment-crossing test written here for curves; ipctk's for meshes), the curvature bounds against
finite differences, and repair.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from rotflow import RotationalFlow, StraightFlow, flow_between, shapes, so2, so3
from rotflow.collisions import find_collisions, motion_bounds, repair, static_contacts, trajectory_of
from rotflow._kernels.collide import pair_distances

# the detector on numba at every size here (the default gives small shapes to numpy); .ci/run runs these
# modules again under ROTFLOW_KERNELS=numpy
pytestmark = pytest.mark.usefixtures("numba_kernels")

DATA = Path(__file__).parent / "data"
SETTINGS = dict(deadline=None, max_examples=25, suppress_health_check=[HealthCheck.too_slow])


def _rigid(seed):
    rng = np.random.default_rng(seed)
    axis = rng.normal(size=3)
    axis /= np.linalg.norm(axis)
    return so3.matrix_from_axis_angle(axis, rng.uniform(0, np.pi)), rng.normal(size=3) * 3


# -- two points on helices ---------------------------------------------------------------------


def _helix_pair(alpha, h_a, h_b, r, seed):
    """A at angle 0 turns by +alpha about z, B at angle pi by -alpha; both rise h per unit time."""
    p0 = np.array([[r, 0.0, 0.0], [-r, 0.0, 0.0]])
    rot = np.stack([so3.matrix_from_axis_angle([0, 0, 1], alpha), so3.matrix_from_axis_angle([0, 0, 1], -alpha)])
    p1 = np.einsum("nij,nj->ni", rot, p0) + np.array([[0, 0, h_a], [0, 0, h_b]])
    g, shift = _rigid(seed)  # the same rigid motion of both ends changes nothing
    return RotationalFlow(p0 @ g.T + shift, np.stack([g, g]), p1 @ g.T + shift, g @ rot)


@settings(**SETTINGS)
@given(alpha=st.floats(0.55 * np.pi, 0.95 * np.pi), h=st.floats(-2, 2), r=st.floats(0.2, 5), seed=st.integers(0, 2**31))
def test_two_points_on_helices_meet_at_the_closed_form_time(alpha, h, r, seed):
    flow = _helix_pair(alpha, h, h, r, seed)
    rep = find_collisions(flow, segments=np.zeros((0, 2), int))
    t_star = np.pi / (2 * alpha)  # alpha t = pi - alpha t
    assert not rep.collision_free
    assert rep.contacts[0].kind == "vertex-vertex"
    assert t_star - 1e-6 <= rep.first_collision <= t_star + 1e-8  # conservative: never after t*
    # and the point is where the helices cross: on the z axis of the turned frame, at the top
    x = flow.positions(rep.first_collision)
    assert np.linalg.norm(x[0] - x[1]) < 1e-5 * r


@settings(**SETTINGS)
@given(alpha=st.floats(0.55 * np.pi, 0.95 * np.pi), h=st.floats(0.05, 2), r=st.floats(0.2, 5), seed=st.integers(0, 2**31))
def test_two_points_on_helices_that_pass_do_not_collide(alpha, h, r, seed):
    flow = _helix_pair(alpha, h, -h, r, seed)  # same angles, opposite heights: they pass 2 h t* apart
    rep = find_collisions(flow, segments=np.zeros((0, 2), int))
    assert rep.collision_free and rep.first_collision is None
    assert rep.contacts == [] and rep.in_source == [] and rep.in_target == []


# -- a curve that pinches ------------------------------------------------------------------------


@settings(**SETTINGS)
@given(n=st.integers(4, 40).map(lambda k: 2 * k), push=st.floats(1.2, 3.0), seed=st.integers(0, 2**31))
def test_a_pinching_curve_touches_at_the_closed_form_time(n, push, seed):
    """Two opposite vertices of a circle pushed through each other meet at the centre at t = 1/push."""
    a = np.linspace(0, 2 * np.pi, n, endpoint=False)
    p0 = np.c_[np.cos(a), np.sin(a)]
    p1 = p0.copy()
    h = n // 2
    p1[0] = p0[0] - [push, 0]
    p1[h] = p0[h] + [push, 0]
    rot = so2.matrix_from_angle(np.random.default_rng(seed).uniform(-3, 3))
    flow = StraightFlow(p0 @ rot.T, np.eye(2), p1 @ rot.T, np.eye(2))
    rep = find_collisions(flow, closed=True)
    t_star = 1.0 / push
    assert not rep.collision_free
    assert t_star - 1e-6 <= rep.first_collision <= t_star + 1e-8
    assert {0, h} & (set(rep.contacts[0].first) | set(rep.contacts[0].second))
    assert np.linalg.norm(rep.contacts[0].point[:2]) < 1e-5  # at the centre
    # the same curve pushed only part of the way does not pinch
    p1[0], p1[h] = p0[0] - [0.9, 0], p0[h] + [0.9, 0]
    assert find_collisions(StraightFlow(p0, np.eye(2), p1, np.eye(2))).collision_free


# -- a fold made by a turned frame -------------------------------------------------------------------


@settings(**SETTINGS)
@given(y0=st.floats(0.05, 0.45), z0=st.floats(-0.6, -0.1), extra=st.floats(1.05, 1.3), seed=st.integers(0, 2**31))
def test_a_turned_frame_folds_a_triangle_onto_its_neighbour_at_the_closed_form_time(y0, z0, extra, seed):
    """d turns about an axis parallel to edge ab, over the top, and lands inside abc."""
    a, b, c, d = [0.0, 0, 0], [1.0, 0, 0], [0.5, -1.0, 0], [0.5, 1.0, 0]
    p0 = np.array([a, b, c, d])
    half, rad = 1.0 - y0, np.hypot(1.0 - y0, z0)
    phi_star = 2 * np.arcsin(half / rad)  # the minor arc from d down to the plane at y = 2 y0 - 1
    theta = min(0.97 * np.pi, phi_star * extra)  # not a half turn: its direction would be ambiguous
    centre = np.array([0.5, y0, z0])
    rot_d = so3.matrix_from_axis_angle([1.0, 0, 0], theta)  # up and over toward -y
    p1 = p0.copy()
    p1[3] = centre + rot_d @ (p0[3] - centre)
    e1 = np.stack([np.eye(3)] * 3 + [rot_d])
    g, shift = _rigid(seed)
    flow = RotationalFlow(p0 @ g.T + shift, np.stack([g] * 4), p1 @ g.T + shift, g @ e1)
    faces = np.array([[0, 1, 2], [0, 3, 1]])
    rep = find_collisions(flow, faces=faces)
    t_star = phi_star / theta
    assert not rep.collision_free
    assert t_star - 1e-6 <= rep.first_collision <= t_star + 1e-8
    assert any(c.kind == "vertex-face" and c.first == (3,) and set(c.second) == {0, 1, 2} for c in rep.contacts)
    # turned less, it stays above the plane: no fold
    flow2 = RotationalFlow(p0, np.eye(3), np.r_[p0[:3], [centre + so3.matrix_from_axis_angle([1.0, 0, 0], 0.9 * phi_star) @ (p0[3] - centre)]],
                           np.stack([np.eye(3)] * 3 + [so3.matrix_from_axis_angle([1.0, 0, 0], 0.9 * phi_star)]))
    assert find_collisions(flow2, faces=faces).collision_free


def test_a_collapsing_triangle_is_reported_as_degenerate():
    p0 = np.array([[0.0, 0, 0], [1.0, 0, 0], [0.0, 1.0, 0]])
    p1 = np.array([[0.0, 0, 0], [1.0, 0, 0], [1.0, -1.0, 0]])  # c crosses ab at t = 1/2 (x = 0.5)
    rep = find_collisions(StraightFlow(p0, np.eye(3), p1, np.eye(3)), faces=np.array([[0, 1, 2]]))
    assert not rep.collision_free
    assert abs(rep.first_collision - 0.5) < 1e-6 and rep.contacts[0].kind == "degenerate"


# -- what is already there -------------------------------------------------------------------------


def test_collisions_already_in_the_end_shapes_are_reported_apart():
    from rotflow.collisions import RepairError

    # a figure-eight: two of its segments cross in S[0] and S[1]; the path adds nothing
    p0 = np.array([[0.0, 0], [2, 2], [2, 0], [0, 2]])
    flow = StraightFlow(p0, np.eye(2), p0 * 1.5, np.eye(2))
    rep = find_collisions(flow, closed=True)
    assert rep.collision_free
    assert len(rep.in_source) == 1 and len(rep.in_target) == 1
    # a clean square going to the figure-eight: the path must create the crossing
    sq = np.array([[0.0, 0], [2, 0], [2, 2], [0, 2]])
    flow = flow_between(sq, p0, align="none")
    rep = find_collisions(flow, closed=True)
    assert rep.in_source == [] and len(rep.in_target) == 1 and not rep.collision_free
    with pytest.raises(RepairError, match="S\\[1\\] itself"):
        repair(flow, closed=True)


# -- agreement with dense sampling --------------------------------------------------------------


def _crossings(x, seg):
    """Independent static test: do two non-adjacent segments of a 2D polyline meet? (O(n^2))"""
    p, q = x[seg[:, 0]], x[seg[:, 1]]
    i, j = np.triu_indices(len(seg), 1)
    ok = ~((seg[i, 0] == seg[j, 0]) | (seg[i, 0] == seg[j, 1]) | (seg[i, 1] == seg[j, 0]) | (seg[i, 1] == seg[j, 1]))
    i, j = i[ok], j[ok]

    def orient(a, b, c):
        return np.sign((b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0]))

    o1, o2 = orient(p[i], q[i], p[j]), orient(p[i], q[i], q[j])
    o3, o4 = orient(p[j], q[j], p[i]), orient(p[j], q[j], q[i])
    return bool(np.any((o1 * o2 < 0) & (o3 * o4 < 0)))


@settings(deadline=None, max_examples=30, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 2**31), n=st.integers(6, 16), turn=st.floats(-3.0, 3.0), noise=st.floats(0.0, 0.6),
       method=st.sampled_from(["rotational", "straight"]))
def test_the_detector_finds_every_collision_dense_sampling_finds(seed, n, turn, noise, method):
    rng = np.random.default_rng(seed)
    a = np.sort(rng.uniform(0, 2 * np.pi, n))
    p0 = np.c_[np.cos(a), np.sin(a)] * rng.uniform(0.6, 1.4, (n, 1))
    if _crossings(p0, np.c_[np.arange(n), (np.arange(n) + 1) % n]):
        return
    p1 = so2.matrix_from_angle(turn) @ (p0 + rng.normal(size=(n, 2)) * noise).T
    p1 = p1.T
    seg = np.c_[np.arange(n), (np.arange(n) + 1) % n]
    if _crossings(p1, seg):
        return
    flow = flow_between(p0, p1, method=method, align="none")
    rep = find_collisions(flow, closed=True)
    times = np.linspace(0, 1, 257)[1:-1]
    hit = [t for t, x in zip(times, flow.positions(times)) if _crossings(x, seg)]
    if hit:
        assert not rep.collision_free, f"sampling sees a crossing at t = {hit[0]}"
        assert rep.first_collision <= hit[0] + 1e-9
    if not rep.collision_free:  # a reported contact is real: the two elements touch at t*
        c = rep.contacts[0]
        x = np.c_[flow.positions(rep.first_collision), np.zeros(n)]
        pairs = np.array([[0, 0]])
        d = pair_distances(pairs, np.array([c.first]), np.array([c.second]), x)[0]
        assert d <= 10 * rep.stats["tol"] + 1e-12


def test_curvature_bounds_hold_for_every_flow_class():
    """|x''| never exceeds the bound (finite differences on random helices, aligned and key-frame flows)."""
    from rotflow import AlignedFlow
    from rotflow.keyframes import KeyframeFlow

    rng = np.random.default_rng(3)
    p0, p1 = rng.normal(size=(50, 3)), rng.normal(size=(50, 3)) * 1.5
    axes = rng.normal(size=(50, 3))
    e1 = so3.matrix_from_axis_angle(axes / np.linalg.norm(axes, axis=1, keepdims=True), rng.uniform(0, np.pi, 50))
    key = rng.normal(size=(50, 3))
    flows = [RotationalFlow(p0, np.eye(3), p1, e1), StraightFlow(p0, np.eye(3), p1, e1),
             AlignedFlow(p0, np.eye(3), p1, e1, align="similarity"),
             KeyframeFlow([p0, key, p1], [np.eye(3), e1, e1], [0.0, 0.4, 1.0])]
    t = np.linspace(0, 1, 2001)
    h = t[1] - t[0]
    for flow in flows:
        v, m = motion_bounds(flow)
        x = flow.positions(t)
        acc = np.linalg.norm(x[2:] - 2 * x[1:-1] + x[:-2], axis=-1) / h**2
        near_key = np.zeros(len(t) - 2, bool)
        for k in getattr(flow, "times", [])[1:-1]:
            near_key |= np.abs(t[1:-1] - k) <= 1.5 * h
        assert np.all(acc[~near_key] <= m * (1 + 1e-3) + 1e-6), type(flow).__name__
        speed = np.linalg.norm(np.diff(x, axis=0), axis=-1) / h
        assert np.all(speed <= v * (1 + 1e-3) + 1e-6), type(flow).__name__


def test_medial_flows_have_bounds_and_are_checked():
    from rotflow.medial import MedialFlow, MedialStraightFlow, bend_model, ellipsoid_model

    a = ellipsoid_model(3, 5)
    b = bend_model(a, 0.4)
    for cls in (MedialFlow, MedialStraightFlow):
        flow = cls(a, b)
        traj = trajectory_of(flow)
        t = np.linspace(0, 1, 401)
        x = np.stack([traj.evaluate(s) for s in t])
        acc = np.linalg.norm(x[2:] - 2 * x[1:-1] + x[:-2], axis=-1) / (t[1] - t[0]) ** 2
        assert np.all(acc <= traj.accel * (1 + 1e-3) + 1e-6)
        rep = find_collisions(flow)
        assert rep.collision_free, rep.to_dict()


def test_a_flow_without_bounds_is_refused():
    class Mine:
        def positions(self, t):
            return np.zeros((3, 3)) + t

    with pytest.raises(TypeError, match="motion_bounds"):
        find_collisions(Mine(), faces=np.array([[0, 1, 2]]))


# -- real anatomy and repair ------------------------------------------------------------------------


def _caudates(turn_deg):
    from rotflow.io import read_shape

    a, b = read_shape(DATA / "caudate" / "caudate_a.vtk"), read_shape(DATA / "caudate" / "caudate_b.vtk")
    axis = np.array([1.0, 2.0, 3.0]) / np.sqrt(14)
    rot = so3.matrix_from_axis_angle(axis, np.radians(turn_deg))
    c = b.points.mean(axis=0)
    return a.points, (b.points - c) @ rot.T + c, a.faces


def _ipctk_sampled(flow, faces, times):
    import ipctk  # in the test extra
    x0 = flow.positions(0.0)
    mesh = ipctk.CollisionMesh(x0, ipctk.edges(faces), faces)
    return [float(t) for t, x in zip(times, flow.positions(times)) if ipctk.has_intersections(mesh, x)]


@pytest.mark.parametrize("turn", [90, 150])
def test_the_unaligned_flow_collides_on_real_caudates_and_repair_removes_it(turn):
    p0, p1, faces = _caudates(turn)
    flow = flow_between(p0, p1, faces=faces, align="none")
    rep = find_collisions(flow, faces=faces)
    times = np.linspace(0, 1, 129)[1:-1]
    sampled = _ipctk_sampled(flow, faces, times)
    assert sampled, "the data no longer shows the collision this test is about"
    assert not rep.collision_free and rep.first_collision <= sampled[0]
    fixed = repair(flow, faces=faces, report=rep)
    assert fixed.repair_info.method in ("local blend", "global blend")
    assert np.array_equal(fixed.positions(0.0), p0) and np.array_equal(fixed.positions(1.0), p1)
    assert find_collisions(fixed, faces=faces).collision_free
    assert _ipctk_sampled(fixed, faces, times) == []


def test_the_default_flow_is_collision_free_on_the_caudates_where_the_straight_line_is_not():
    p0, p1, faces = _caudates(150)
    assert find_collisions(flow_between(p0, p1, faces=faces), faces=faces).collision_free
    assert not find_collisions(flow_between(p0, p1, faces=faces, method="straight"), faces=faces).collision_free


def test_repair_leaves_a_collision_free_flow_alone_and_refuses_what_it_cannot_change():
    from rotflow.collisions import RepairError

    p0 = np.c_[np.cos(np.linspace(0, 2 * np.pi, 12, endpoint=False)), np.sin(np.linspace(0, 2 * np.pi, 12, endpoint=False))]
    flow = flow_between(p0, p0 * 2)
    assert repair(flow, closed=True) is flow and flow.repair_info.method == "none"
    info = flow.repair_info.to_dict()  # nothing changed, and it says so
    assert (info["blend"], info["rings"], info["vertices_changed"], info["max_rotation_change_deg"], info["attempts"]) == (
        0.0, None, 0, 0.0, 0)
    a, b = np.array([[1.0, 0, 0], [-1.0, 0, 0]]), np.array([[-1.0, 1, 0], [1.0, 1, 0]])  # they cross at t = 1/2
    none = np.zeros((0, 2), int)
    assert find_collisions(StraightFlow(a, np.eye(3), b, np.eye(3)), segments=none).first_collision == pytest.approx(0.5)
    with pytest.raises(RepairError, match="cannot change a StraightFlow"):
        repair(StraightFlow(a, np.eye(3), b, np.eye(3)), segments=none)


def test_a_key_frame_flow_is_checked_piece_by_piece_at_the_closed_form_time():
    """Through a pinched key shape at t = 1/2 and back: the pinch of the first piece at 1/2 * 2/3."""
    from rotflow.keyframes import KeyframeFlow

    n = 16
    a = np.linspace(0, 2 * np.pi, n, endpoint=False)
    p0 = np.c_[np.cos(a), np.sin(a)]
    key = p0.copy()
    key[0], key[n // 2] = p0[0] - [1.5, 0], p0[n // 2] + [1.5, 0]  # they meet at 2/3 of the piece
    flow = KeyframeFlow([p0, key, p0], [np.eye(2)] * 3, [0.0, 0.5, 1.0], flow=StraightFlow)
    rep = find_collisions(flow, closed=True)
    assert rep.in_target == [] and not rep.collision_free
    assert 1 / 3 - 1e-6 <= rep.first_collision <= 1 / 3 + 1e-8


def _sphere(level):
    """An octahedron Loop-free midpoint-subdivided ``level`` times, on the unit sphere."""
    v = np.array([[1.0, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]])
    f = np.array([[0, 2, 4], [2, 1, 4], [1, 3, 4], [3, 0, 4], [2, 0, 5], [1, 2, 5], [3, 1, 5], [0, 3, 5]])
    for _ in range(level):
        edges = {}
        verts = list(v)

        def mid(i, j):
            key = (min(i, j), max(i, j))
            if key not in edges:
                m = (verts[i] + verts[j]) / 2
                verts.append(m / np.linalg.norm(m))
                edges[key] = len(verts) - 1
            return edges[key]

        nf = []
        for i, j, k in f:
            a, b, c = mid(i, j), mid(j, k), mid(k, i)
            nf += [[i, a, c], [a, j, b], [c, b, k], [a, b, c]]
        v, f = np.array(verts), np.array(nf)
    return v, f


def _mesh_against_ipctk(seed, turn, noise, method, align):
    """Ellipsoids, bumped along a random direction, noisy, turned: about a quarter collide on the way."""
    import ipctk  # in the test extra

    rng = np.random.default_rng(seed)
    p0, faces = _sphere(2)
    p0 = p0 * rng.uniform(0.5, 1.5, 3)
    p1 = p0 * (1 + 0.4 * np.sin(2 * p0 @ rng.normal(size=3)))[:, None] + rng.normal(size=p0.shape) * noise
    axis = rng.normal(size=3)
    p1 = p1 @ so3.matrix_from_axis_angle(axis / np.linalg.norm(axis), turn).T
    mesh = ipctk.CollisionMesh(p0, ipctk.edges(faces), faces)
    if ipctk.has_intersections(mesh, p0) or ipctk.has_intersections(mesh, p1):
        return
    flow = flow_between(p0, p1, faces=faces, method=method, align=align if method == "rotational" else "none")
    rep = find_collisions(flow, faces=faces)
    times = np.linspace(0, 1, 257)[1:-1]
    hit = [t for t, x in zip(times, flow.positions(times)) if ipctk.has_intersections(mesh, x)]
    event("sampling sees a collision" if hit else "sampling sees none")
    event("detector: collides" if not rep.collision_free else "detector: free")
    if hit:
        assert not rep.collision_free and rep.first_collision <= hit[0] + 1e-9


_MESH_CASES = dict(seed=st.integers(0, 2**31), turn=st.floats(0.0, 3.1), noise=st.floats(0.0, 0.08),
                   method=st.sampled_from(["rotational", "straight"]), align=st.sampled_from(["none", "rigid"]))


@settings(deadline=None, max_examples=20, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
@given(**_MESH_CASES)
def test_the_detector_finds_every_collision_ipctk_sampling_finds_in_20_meshes(seed, turn, noise, method, align):
    """The fuzz run below, 20 fixed cases, inside every run of the suite."""
    _mesh_against_ipctk(seed, turn, noise, method, align)


@pytest.mark.fuzz
@settings(deadline=None, max_examples=300, suppress_health_check=[HealthCheck.too_slow])
@given(**_MESH_CASES)
def test_fuzz_meshes_the_detector_finds_every_collision_ipctk_sampling_finds(seed, turn, noise, method, align):
    _mesh_against_ipctk(seed, turn, noise, method, align)


def test_static_contacts_of_end_shapes_are_found_once_and_keyed_by_all_they_read(monkeypatch):
    """Both methods' flows between two shapes share S[0] and S[1]: their static contacts are computed once (a
    repair's attempts and a check of both methods reuse them); other positions, another tolerance or other
    elements are another key."""
    from rotflow.collisions import detect

    calls = []
    real = detect._static_contacts
    monkeypatch.setattr(detect, "_static_contacts", lambda *a: calls.append(1) or real(*a))
    monkeypatch.setattr(detect, "_STATIC", type(detect._STATIC)())
    bow = np.array([[0.0, 0.0], [1.0, 1.0], [1.0, 0.0], [0.0, 1.0]])  # a closed curve that crosses itself
    traj = trajectory_of(StraightFlow(bow, np.eye(2), bow, np.eye(2)))
    x = traj.evaluate(0.0)
    first = static_contacts(traj, x, 1e-9)
    assert first == [((0, 1), (2, 3))] and static_contacts(traj, x.copy(), 1e-9) == first and len(calls) == 1
    first.append("changed by the caller")
    assert static_contacts(traj, x, 1e-9) == [((0, 1), (2, 3))] and len(calls) == 1  # a copy each time
    assert len(static_contacts(traj, x, 1.0)) > 1 and len(calls) == 2  # wider: the sides 1 apart touch too
    apart = x[[0, 2, 1, 3]]  # the same points in square order: no crossing
    assert static_contacts(traj, apart, 1e-9) == [] and len(calls) == 3
    open_curve = trajectory_of(StraightFlow(bow, np.eye(2), bow, np.eye(2)), closed=False)
    assert static_contacts(open_curve, x, 1e-9) == [((0, 1), (2, 3))] and len(calls) == 4  # other segments
    find_collisions(StraightFlow(bow, np.eye(2), bow + 1.0, np.eye(2)))
    n = len(calls)
    find_collisions(RotationalFlow(bow, np.eye(2), bow + 1.0, np.eye(2)))  # the same ends: nothing new
    assert len(calls) == n


def test_repeated_checks_of_both_methods_find_the_four_end_shapes_once(monkeypatch):
    """A check of the prealigned rotational flow and of the straight line meets four end shapes (the rotational
    flow is checked in its aligned frame, so its S[1] and its scale differ); the cache keeps all four, so a
    second check of both (a view after a check, a repair's next attempt) computes none again."""
    from rotflow.collisions import detect

    calls = []
    real = detect._static_contacts
    monkeypatch.setattr(detect, "_static_contacts", lambda *a: calls.append(1) or real(*a))
    monkeypatch.setattr(detect, "_STATIC", type(detect._STATIC)())
    a = shapes.ellipse(24)
    b = shapes.similarity_2d(shapes.bend(a, 0.4), angle=0.8, scale=1.3, translation=(2.0, 1.0))
    flows = [flow_between(a, b, method=m) for m in ("rotational", "straight")]
    for f in flows:
        find_collisions(f)
    assert len(calls) == 4
    for f in flows:
        find_collisions(f)
    assert len(calls) == 4


@pytest.mark.parametrize("n", [1, 2])
def test_a_shape_that_is_one_point_is_checked(n):
    """All vertices at one point at both ends: the shapes have size 0, so the detector works in units of 1 (not of
    the size); coincident vertices touch in S[0] and S[1] and make no contact on the path."""
    p = np.zeros((n, 3))
    rep = find_collisions(StraightFlow(p, np.eye(3), p, np.eye(3)))
    assert rep.collision_free and rep.contacts == []
    assert rep.in_source == rep.in_target == ([((0,), (1,))] if n == 2 else [])
