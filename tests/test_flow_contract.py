"""The contract every flow class keeps (issue 11, part 1), and metric values against hand computations.

Every flow: exactly the inputs at t = 0 and 1, *continuous* there (1e-9 away from an end it is within
1e-6 of that end: snapping the ends must not hide a jump), an array of times gives the same rows as
one time at a time, frames are rotations, and ``iter_positions`` (where present) equals
``positions``. Run over every flow class: rotational 2D/3D with single and per-vertex frames, both
turning rules, projection; straight; prealigned (translate, rigid, similarity); key frames; the
medial flows and their boundary.
"""

from __future__ import annotations

import numpy as np
import pytest

from rotflow import AlignedFlow, RotationalFlow, StraightFlow, shapes, so2, so3
from rotflow.keyframes import KeyframeFlow
from rotflow.neighbours import polyline_edges
from rotflow.protocol import Flow, iter_positions


def _rot3(rng, n):
    axes = rng.normal(size=(n, 3))
    return so3.matrix_from_axis_angle(axes / np.linalg.norm(axes, axis=1, keepdims=True), rng.uniform(0, np.pi, n))


def _cases():
    rng = np.random.default_rng(11)
    c2 = shapes.ellipse(40)
    t2 = shapes.similarity_2d(c2, angle=2.9, scale=1.4, translation=(2.0, -1.0)) + rng.normal(size=c2.shape) * 0.05
    e2 = so2.matrix_from_angle(rng.uniform(-np.pi, np.pi, 40))
    half = so2.matrix_from_angle(np.full(40, np.pi))  # a half turn everywhere: the turning rule matters
    p3, q3 = rng.normal(size=(30, 3)), rng.normal(size=(30, 3)) * 2
    e3a, e3b = _rot3(rng, 30), _rot3(rng, 30)
    edges = polyline_edges(40, closed=True)
    out = {
        "rotational-2d": lambda: RotationalFlow(c2, np.eye(2), t2, e2),
        "rotational-2d-batched-frames": lambda: RotationalFlow(c2, np.stack([np.eye(2)] * 40), t2, e2),
        "rotational-2d-half-consistent": lambda: RotationalFlow(c2, np.eye(2), t2, half, axis_sign="consistent", edges=edges),
        "rotational-2d-half-canonical": lambda: RotationalFlow(c2, np.eye(2), t2, half),
        "rotational-3d": lambda: RotationalFlow(p3, e3a, q3, e3b),
        "rotational-3d-single-frame": lambda: RotationalFlow(p3, np.eye(3), q3, e3b),
        "rotational-3d-projected": lambda: RotationalFlow(p3, e3a + 1e-4, q3, e3b, project=True),
        "straight-2d": lambda: StraightFlow(c2, np.eye(2), t2, e2),
        "straight-3d": lambda: StraightFlow(p3, e3a, q3, e3b),
        "keyframes-3d": lambda: KeyframeFlow([p3, rng.normal(size=(30, 3)), q3], [e3a, _rot3(rng, 30), e3b], [0, 0.3, 1]),
    }
    for mode in ("translate", "rigid", "similarity"):
        out[f"aligned-{mode}-2d"] = lambda mode=mode: AlignedFlow(c2, np.eye(2), t2, e2, align=mode)
        out[f"aligned-{mode}-3d"] = lambda mode=mode: AlignedFlow(p3, e3a, q3 @ _rot3(rng, 1)[0].T, e3b, align=mode)
    return out


def _medial_cases():
    from rotflow.medial import MedialFlow, MedialStraightFlow, bend_model, ellipsoid_model, twist_model
    from rotflow.medial.flow import BoundaryFlow

    a = ellipsoid_model(3, 5)
    b = twist_model(bend_model(a, 0.4), 0.3).transformed(so3.matrix_from_axis_angle([0, 0, 1], 2.5), [1, 0, 0], 1.3)
    from pathlib import Path

    from rotflow.io.medial import read_medial

    refined = Path(__file__).parent / "data" / "srep" / "ellipsoid-refined"
    r0, r1 = read_medial(refined / "header.xml"), read_medial(refined / "refined_header.xml")  # crest shift 0.02
    return {"medial-rotational": lambda: MedialFlow(a, b), "medial-straight": lambda: MedialStraightFlow(a, b),
            "boundary-rotational": lambda: BoundaryFlow(MedialFlow(a, b)),
            "boundary-straight": lambda: BoundaryFlow(MedialStraightFlow(a, b)),
            "boundary-refined-srep": lambda: BoundaryFlow(MedialFlow(r0, r1)),
            "boundary-refined-srep-straight": lambda: BoundaryFlow(MedialStraightFlow(r0, r1))}


CASES = {**_cases(), **_medial_cases()}


def _ends(flow):
    """The flow's own inputs (positions at the ends as built)."""
    if hasattr(flow, "medial"):  # BoundaryFlow
        from rotflow.medial.boundary import boundary_points

        return boundary_points(flow.medial.model0), boundary_points(flow.medial.model1)
    if hasattr(flow, "model0"):
        return flow.model0.hubs, flow.model1.hubs
    if hasattr(flow, "pieces"):
        return flow.pieces[0]._p0, flow.pieces[-1]._p1
    return flow._p0, flow._p1


@pytest.mark.parametrize("name", sorted(CASES))
def test_every_flow_keeps_the_contract(name):
    flow = CASES[name]()
    assert isinstance(flow, Flow)
    p0, p1 = _ends(flow)
    assert flow.dim == p0.shape[-1]
    np.testing.assert_array_equal(flow.positions(0.0), p0)
    np.testing.assert_array_equal(flow.positions(1.0), p1)
    size = float(np.ptp(np.concatenate([p0, p1]), axis=0).max())
    eps = 1e-9
    # continuous at both ends: snapping must not hide a jump
    assert np.abs(flow.positions(eps) - p0).max() <= 1e-6 * size, "jump at t = 0"
    assert np.abs(flow.positions(1.0 - eps) - p1).max() <= 1e-6 * size, "jump at t = 1"
    assert np.abs(flow.frames(eps) - flow.frames(0.0)).max() <= 1e-6, "frames jump at t = 0"
    assert np.abs(flow.frames(1.0 - eps) - flow.frames(1.0)).max() <= 1e-6, "frames jump at t = 1"
    # an array of times is the same as one time at a time (uneven times: no incremental shortcut)
    for times in (np.array([0.0, 0.013, 0.31, 0.5, 0.77, 0.999, 1.0]),
                  np.array([0.0, 0.1, 0.2, 0.3005])):  # nearly even: must not be taken for evenly spaced
        batch = flow.positions(times)
        for k, t in enumerate(times):
            np.testing.assert_allclose(batch[k], flow.positions(float(t)), rtol=0, atol=1e-12 * size)
    frames = flow.frames(times)
    d = frames.shape[-1]
    np.testing.assert_allclose(np.swapaxes(frames, -1, -2) @ frames, np.broadcast_to(np.eye(d), frames.shape), atol=1e-12)
    assert np.all(np.linalg.det(frames) > 0)
    # evenly spaced times (the incremental path) agree with direct evaluation
    even = np.linspace(0.0, 1.0, 37)
    direct = np.stack([flow.positions(float(t)) for t in even])
    np.testing.assert_allclose(flow.positions(even), direct, rtol=0, atol=1e-11 * size)
    streamed = [x.copy() for x in iter_positions(flow, even, chunk=5)]  # each valid until the next
    assert len(streamed) == len(even)
    for got, want in zip(streamed, flow.positions(even)):
        if hasattr(flow, "iter_positions"):  # its own: bit-identical
            np.testing.assert_array_equal(got, want)
        else:  # positions on blocks of 5 times: the same to rounding
            np.testing.assert_allclose(got, want, rtol=0, atol=1e-12 * size)
    # a closed-form velocity, where the flow has one, is the derivative of its positions
    if hasattr(flow, "velocities") and hasattr(getattr(flow, "inner", flow), "velocities"):
        h = 1e-3
        for t in (0.0, 0.37, 1.0):
            x = flow.positions
            fd = (8 * (x(t + h) - x(t - h)) - (x(t + 2 * h) - x(t - 2 * h))) / (12 * h)
            np.testing.assert_allclose(flow.velocities(t), fd, rtol=0, atol=1e-7 * (1 + np.abs(fd).max()))
        assert flow.velocities(even[:3]).shape == flow.positions(even[:3]).shape


def test_summarize_matches_a_hand_computation():
    """A square on straight lines to a stretched, 150-degree turned copy: S(t) = M_t S0 with
    M_t = (1 - t) I + t R D, so FA(t) and the area ratio det(M_t) are known in closed form."""
    from rotflow.metrics import summarize

    sq = np.array([[1.0, 1.0], [-1.0, 1.0], [-1.0, -1.0], [1.0, -1.0]])
    rd = so2.matrix_from_angle(np.radians(150.0)) @ np.diag([1.3, 1.0])
    flow = StraightFlow(sq, np.eye(2), sq @ rd.T, np.eye(2))
    times = np.linspace(0, 1, 41)
    got = summarize(flow, times)

    def fa_by_hand(m):
        # singular values of a 2x2 matrix from the eigenvalues of M^T M, in closed form
        g = m.T @ m
        tr, det = np.trace(g), np.linalg.det(g)
        disc = np.sqrt(max(tr * tr / 4 - det, 0.0))
        l1, l2 = np.sqrt(tr / 2 + disc), np.sqrt(max(tr / 2 - disc, 0.0))
        return abs(l1 - l2) / np.hypot(l1, l2)

    mats = [(1 - t) * np.eye(2) + t * rd for t in times]
    fa = np.array([fa_by_hand(m) for m in mats])
    area = np.array([np.linalg.det(m) for m in mats]) * 4.0  # the square's area is 4
    lin = (1 - times) * area[0] + times * area[-1]
    assert got["max_fa"] == pytest.approx(fa.max(), abs=1e-12)
    assert got["fa_excess"] == pytest.approx(fa.max() - fa[-1], abs=1e-12)
    assert got["fa_excess"] > 0.1  # the path overshoots the target's anisotropy on the way: a real excess
    assert got["size_dev"] == pytest.approx(np.abs(area - lin).max() / (0.5 * (abs(area[0]) + abs(area[-1]))), abs=1e-12)
    # a segment folds when it turns against its own start (the frames do not turn here)
    from rotflow.tolerances import TOL

    segs = np.roll(sq, -1, axis=0) - sq
    flips = [any((m @ v) @ v <= TOL.collapse * 2 * (v @ v) for m in mats) for v in segs]
    assert got["folds"] == sum(flips) > 0


def test_boundary_frames_are_the_frames_of_each_vertex_s_own_atom():
    """Vertex k of the implied boundary (up ends, down ends, crest ends) carries its atom's frame."""
    from rotflow.medial import MedialFlow, bend_model, ellipsoid_model
    from rotflow.medial.flow import BoundaryFlow

    a = ellipsoid_model(3, 5)
    flow = MedialFlow(a, bend_model(a, 0.5))
    boundary = BoundaryFlow(flow)
    n = a.n_atoms
    atom = np.concatenate([np.arange(n), np.arange(n), a.crest_atoms])  # written out, not taken from the class
    for t in (0.0, 0.4, 1.0):
        np.testing.assert_array_equal(boundary.frames(t), flow.frames(t)[atom])


def test_geodesic_angle_is_the_angle_between_two_rotations_by_hand():
    rng = np.random.default_rng(2)
    a, b = rng.uniform(-np.pi, np.pi, 200), rng.uniform(-np.pi, np.pi, 200)
    want = np.abs((b - a + np.pi) % (2 * np.pi) - np.pi)
    np.testing.assert_allclose(so3.geodesic_angle(so2.matrix_from_angle(a), so2.matrix_from_angle(b)), want, atol=1e-12)
    r0, r1 = _rot3(rng, 200), _rot3(rng, 200)
    rel = r1 @ np.swapaxes(r0, -1, -2)
    want3 = np.arccos(np.clip((np.trace(rel, axis1=-2, axis2=-1) - 1) / 2, -1, 1))
    np.testing.assert_allclose(so3.geodesic_angle(r0, r1), want3, atol=1e-7)


@pytest.mark.parametrize("align", ["none", "rigid"])
@pytest.mark.parametrize("axis_sign", ["consistent", "canonical"])
def test_flows_own_their_inputs_unless_told_not_to(align, axis_sign):
    """A flow built by ``flow_between`` (which hands its own arrays on with ``copy=False``) does not change when the
    caller overwrites the points afterwards; the turning rule returns new arrays only where it flips a vertex, never
    the caller's changed. ``copy=False`` keeps the caller's points: the flow's end is then the caller's array."""
    from rotflow import flow_between
    from rotflow.turning import consistent_turning

    p, f = shapes.icosphere(1)
    q = (p * [1.3, 1.0, 0.8]) @ so3.matrix_from_axis_angle(np.array([0.0, 0.6, 0.8]), 2.0).T
    a, b = p.copy(), q.copy()
    flow = flow_between(a, b, faces=f, align=align, axis_sign=axis_sign)
    before = flow.positions([0.0, 0.5, 1.0])
    a[:], b[:] = 7.0, -7.0
    assert np.array_equal(flow.positions([0.0, 0.5, 1.0]), before)
    ang, ax = np.full(4, np.pi - 1e-12), np.tile([0.0, 0.0, 1.0], (4, 1))
    ax[1] = -ax[1]
    ang0, ax0 = ang.copy(), ax.copy()
    out_ang, out_ax = consistent_turning(ang, np.array([[0, 1], [1, 2], [2, 3]]), ax)
    assert np.array_equal(ang, ang0) and np.array_equal(ax, ax0)  # the caller's arrays untouched
    assert len(np.unique(np.round(out_ax * out_ang[:, None], 9), axis=0)) == 1  # one turn for the group
    turns = np.array([np.pi - 1e-12, -(np.pi - 1e-12), np.pi - 1e-12])  # 2D: the middle one flips
    turns0 = turns.copy()
    flipped, _ = consistent_turning(turns, np.array([[0, 1], [1, 2]]))
    assert np.array_equal(turns, turns0) and np.all(flipped > 0)
    c, d = p.copy(), q.copy()
    kept = RotationalFlow(c, np.eye(3), d, np.eye(3), copy=False)
    c[0] = 5.0
    assert np.array_equal(kept.positions(0.0)[0], [5.0, 5.0, 5.0])
    assert not np.array_equal(RotationalFlow(p, np.eye(3), q, np.eye(3)).positions(0.0)[0], [5.0, 5.0, 5.0])
