"""What the detector checks: moving points in 3D (2D lifted to z = 0), their bounds and their elements."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .bounds import breakpoints, motion_bounds

__all__ = ["Trajectory", "trajectory_of"]


@dataclass
class Trajectory:
    """Points moving over t in [0, 1] (lifted to 3D), with the elements whose contacts are sought.

    Attributes
    ----------
    evaluate : callable
        ``evaluate(t)`` -> ``(n, 3)`` positions at a float time.
    speed, accel : ndarray (n,)
        Bounds on ``|x'(t)|`` and ``|x''(t)|`` per point.
    breaks : ndarray
        Times in (0, 1) no chord may span.
    dim : int
        The shape's own dimension (2 or 3).
    faces, segments : ndarray of int or None
        Triangles ``(m, 3)`` and segments ``(s, 2)`` over the points.
    labels : dict
        Names of point ranges for reports, e.g. ``{"boundary": (0, 120), "hubs": (120, 170)}``.
    to_world : callable, optional
        ``to_world(t, points)``: points of ``evaluate``'s frame in the flow's own space.

    Examples
    --------
    >>> import numpy as np
    >>> from rotflow.collisions import find_collisions
    >>> start, end = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]]), np.array([[1.0, 1.0, 0.0], [0.0, 1.0, 0.0]])
    >>> traj = Trajectory(lambda t: (1 - t) * start + t * end, np.linalg.norm(end - start, axis=1),
    ...                   np.zeros(2), np.zeros(0), 3)
    >>> traj.n_points, round(find_collisions(traj).first_collision, 6)
    (2, 0.5)
    """

    evaluate: object
    speed: np.ndarray
    accel: np.ndarray
    breaks: np.ndarray
    dim: int
    faces: np.ndarray | None = None
    segments: np.ndarray | None = None
    labels: dict | None = None
    to_world: object = None

    @property
    def n_points(self) -> int:
        """Number of moving points (the length of ``accel``)."""
        return len(self.accel)


def _lift(p: np.ndarray) -> np.ndarray:
    p = np.asarray(p, dtype=np.float64)
    if p.shape[-1] == 3:
        return np.ascontiguousarray(p)
    out = np.zeros(p.shape[:-1] + (3,))
    out[..., :2] = p
    return out


def _medial(flow) -> Trajectory:
    from ..medial.boundary import boundary_faces
    from ..medial.flow import MedialFlow

    m0, m1 = flow.model0, flow.model1
    n, ca = m0.n_atoms, m0.crest_atoms
    v_hub, m_hub = motion_bounds(flow.hub_flow)
    rotational = isinstance(flow, MedialFlow)
    theta = np.abs(flow.hub_flow.angles) if rotational else np.zeros(n)
    if not rotational:
        m_hub = np.zeros(n)

    def spoke(key, l0, l1, atoms, v_base, a_base):
        k = np.abs(np.log(l1 / l0)) + theta[atoms] + np.abs(flow._spokes[key][2])
        l_max = np.maximum(l0, l1)
        return v_base + l_max * k, a_base + l_max * k ** 2

    every = np.arange(n)
    v_up, a_up = spoke("up", m0.up_lengths, m1.up_lengths, every, v_hub, m_hub)
    v_down, a_down = spoke("down", m0.down_lengths, m1.down_lengths, every, v_hub, m_hub)
    if rotational:  # base = hub + E(t) o(t), o linear in frame coordinates
        o0, o1 = flow._offset0, flow._offset1
        omax = np.maximum(np.linalg.norm(o0, axis=1), np.linalg.norm(o1, axis=1))
        do = np.linalg.norm(o1 - o0, axis=1)
        v_base = v_hub[ca] + theta[ca] * omax + do
        a_base = m_hub[ca] + theta[ca] ** 2 * omax + 2 * theta[ca] * do
    else:  # bases on straight lines
        v_base = np.linalg.norm(m1.crest_bases - m0.crest_bases, axis=1)
        a_base = np.zeros(len(ca))
    v_crest, a_crest = spoke("crest", m0.crest_lengths, m1.crest_lengths, ca, v_base, a_base)
    nb = 2 * n + len(ca)
    speed = np.concatenate([v_up, v_down, v_crest, v_hub, v_base])
    accel = np.concatenate([a_up, a_down, a_crest, m_hub, a_base])

    def evaluate(t):
        m = flow.model(float(t))
        return np.concatenate([m.up_ends(), m.down_ends(), m.crest_ends(), m.hubs, m.crest_bases])

    hubs = nb + np.arange(n)
    bases = nb + n + np.arange(len(ca))
    segments = np.concatenate([
        np.c_[hubs, np.arange(n)], np.c_[hubs, n + np.arange(n)], np.c_[bases, 2 * n + np.arange(len(ca))],
    ])
    labels = {"boundary": (0, nb), "hubs": (nb, nb + n), "crest bases": (nb + n, nb + n + len(ca))}
    return Trajectory(evaluate, speed, accel, np.zeros(0), 3, boundary_faces(m0), segments, labels)


def trajectory_of(flow, *, faces=None, closed: bool | None = None, segments=None) -> Trajectory:
    """The :class:`Trajectory` of a flow (a medial flow: its implied boundary and spokes; a prealigned flow: its inner flow's).

    Parameters
    ----------
    flow : any rotflow flow, or one with ``positions(t)`` and ``motion_bounds()``
        The flow to check.
    faces : array_like of int (m, 3), optional
        Triangles of a 3D mesh (a 2D shape with faces raises ValueError).
    closed : bool, optional
        A 2D shape without faces is a polyline, closed unless ``closed=False``.
    segments : array_like of int (s, 2), optional
        Segments to check instead; a 3D shape with neither faces nor segments is a point set.

    Examples
    --------
    >>> import numpy as np
    >>> from rotflow import RotationalFlow, shapes
    >>> a = shapes.ellipse(6)
    >>> traj = trajectory_of(RotationalFlow(a, np.eye(2), a + 1.0, np.eye(2)))
    >>> traj.n_points, traj.dim, traj.segments[-1].tolist()  # a closed curve: segment (5, 0)
    (6, 2, [5, 0])
    >>> traj.evaluate(1.0)[0].tolist()  # lifted to z = 0
    [3.0, 1.0, 0.0]
    >>> len(trajectory_of(RotationalFlow(a, np.eye(2), a, np.eye(2)), closed=False).segments)
    5
    """
    if hasattr(flow, "model0") and hasattr(flow, "hub_flow"):
        return _medial(flow)
    from ..align import AlignedFlow

    if isinstance(flow, AlignedFlow):
        # S[t] is one similarity of the inner flow's shape, which makes no contact: check the inner flow, map points back
        inner = trajectory_of(flow.inner, faces=faces, closed=closed, segments=segments)
        dim = inner.dim

        def to_world(t, pts, _flow=flow, _dim=dim):
            rot, scale, centre = _flow._global(np.array([float(t)]))
            world = scale[0] * ((np.asarray(pts)[..., :_dim] - _flow._c0) @ rot[0].T) + centre[0]
            return _lift(world)

        inner.to_world = to_world
        return inner
    speed, accel = motion_bounds(flow)
    p0 = np.asarray(flow.positions(0.0))
    n, dim = p0.shape[-2], p0.shape[-1]
    if faces is not None:
        faces = np.ascontiguousarray(faces, dtype=np.int64).reshape(-1, 3)
        if dim != 3:
            raise ValueError("faces: collision checks of triangles need a 3D shape")
    elif segments is not None:
        segments = np.ascontiguousarray(segments, dtype=np.int64).reshape(-1, 2)
    elif dim == 2:
        from ..metrics import shape_elements

        segments = np.ascontiguousarray(shape_elements(n, 2, closed=closed is not False), dtype=np.int64)
    return Trajectory(lambda t: _lift(flow.positions(float(t))).reshape(n, 3), np.asarray(speed, dtype=np.float64),
                      np.asarray(accel, dtype=np.float64),
                      breakpoints(flow), dim, faces, segments, None)
