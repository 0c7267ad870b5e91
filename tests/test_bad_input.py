"""Bad input: a ValueError naming the argument, the expected shape and the first offending index."""

import numpy as np
import pytest

from rotflow import RotationalFlow, StraightFlow, flow_between, shapes, so2

P = np.zeros((4, 2))
E = np.broadcast_to(np.eye(2), (4, 2, 2))


@pytest.mark.parametrize("cls", [RotationalFlow, StraightFlow])
@pytest.mark.parametrize(
    "args, message",
    [
        ((np.zeros((4, 2)), E, np.zeros((5, 2)), np.broadcast_to(np.eye(2), (5, 2, 2))), "shapes \\(4, 2\\) and \\(5, 2\\) differ"),
        ((np.zeros((4, 4)), E, np.zeros((4, 4)), E), "points0: expected shape \\(n, d\\) with d = 2 or 3"),
        ((np.zeros((4, 2)), E, np.zeros((4, 3)), E), "points1: expected shape \\(n, 2\\)"),
        ((np.zeros((0, 2)), E[:0], np.zeros((0, 2)), E[:0]), "points0: expected at least one point"),
        ((np.array([[0, 0], [0, 0], [np.nan, 0], [0, 0]]), E, P, E), "points0: non-finite coordinates .* at index 2"),
        ((P, E, np.array([[0, 0], [0, 0], [0, 0], [0, np.inf]]), E), "points1: non-finite .* at index 3"),
        ((P, np.zeros((4, 3, 3)), P, E), "frames0: expected shape \\(4, 2, 2\\)"),
        ((P, E, P, np.stack([np.eye(2)] * 3 + [np.diag([1.0, -1.0])]) * -1), "frames1: frame at index 3 has determinant"),
        ((P, E, P, np.stack([np.eye(2)] * 2 + [np.diag([1.0, -1.0])] + [np.eye(2)])), "frames1: frame at index 2 has determinant"),
        ((P, np.stack([np.eye(2)] + [2 * np.eye(2)] * 3), P, E), "frames0: frame at index 1 is not orthonormal"),
        ((P, E, P, np.full((4, 2, 2), np.nan)), "frames1: non-finite entries .* index 0"),
        (("abc", E, P, E), "points0: expected a numeric array"),
    ],
)
def test_bad_input_messages(cls, args, message):
    with pytest.raises(ValueError, match=message):
        cls(*args)


def test_projection_on_request():
    e = np.stack([np.eye(2) * 1.01] * 4)
    f = RotationalFlow(P, e, P + 1, e, project=True)
    np.testing.assert_allclose(f.frames(0.0), np.broadcast_to(np.eye(2), (4, 2, 2)), atol=1e-12)


def test_bad_times_and_modes():
    f = RotationalFlow(P, E, P + 1, E)
    with pytest.raises(ValueError, match="t: non-finite time at index 1"):
        f.positions([0.0, np.nan])
    with pytest.raises(ValueError, match="t: expected a float or an array of shape \\(T,\\)"):
        f.positions(np.zeros((2, 2)))
    with pytest.raises(ValueError, match="axis_sign"):
        RotationalFlow(P, E, P, E, axis_sign="sideways")
    with pytest.raises(ValueError, match="needs edges"):
        RotationalFlow(P, E, P, E, axis_sign="consistent")
    with pytest.raises(ValueError, match="edges: vertex indices"):
        RotationalFlow(P, E, P, E, axis_sign="consistent", edges=[[0, 9]])


def test_flow_between_bad_input():
    p = shapes.ellipse(10)
    with pytest.raises(ValueError, match="method: expected one of"):
        flow_between(p, p, method="curvy")
    with pytest.raises(ValueError, match="align: expected one of"):
        flow_between(p, p, align="magic")
    with pytest.raises(ValueError, match="give both or neither"):
        flow_between(p, p, frames0=so2.matrix_from_angle(np.zeros(10)))
    pts, faces = shapes.icosphere(1)
    with pytest.raises(ValueError, match="faces: vertex index 99 at face 1 is outside"):
        bad = faces.copy()
        bad[1, 2] = 99
        flow_between(pts, pts, faces=bad)
    with pytest.raises(ValueError, match="needs faces"):
        flow_between(pts, pts, frame_method="normals")


def test_inputs_are_not_modified():
    p0 = shapes.ellipse(12)
    p1 = p0 * 2 + 1
    e = so2.matrix_from_angle(np.linspace(0, 1, 12))
    copies = [a.copy() for a in (p0, p1, e)]
    f = RotationalFlow(p0, e, p1, e)
    f.positions(0.0)[:] = 99.0  # the returned arrays are the caller's; the flow keeps its own
    f.positions(np.linspace(0, 1, 3))
    for a, b in zip((p0, p1, e), copies):
        np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(f.positions(0.0), p0)


def test_flow_keeps_its_own_copy_of_the_inputs():
    p0 = shapes.ellipse(12)
    p1 = p0 * 2 + 1
    e = so2.matrix_from_angle(np.linspace(0, 1, 12))
    f = RotationalFlow(p0, e, p1, e)
    expected = f.positions(0.5)
    p0 += 100.0  # the caller reuses its arrays
    e[:] = np.eye(2)
    np.testing.assert_array_equal(f.positions(0.5), expected)
