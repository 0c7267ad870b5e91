"""Exact collision detection along a flow's whole path, t in (0, 1) (the method: docs/collisions.md).

The time line is cut into chords (never across a key time), each point within ``M (b - a)^2 / 8`` of its chord;
swept boxes on a grid give candidate pairs, conservative advancement clears them or flags the earliest time
they may come within ``tol``, flagged pairs are refined on shorter chords. Pairs meeting in S[0] are reported apart
(``in_source``) and left out of the verdict; those of S[1] count.
"""

from __future__ import annotations

import hashlib
import math
import threading
from collections import OrderedDict
from dataclasses import dataclass, field

import numpy as np

from .._kernels import collide as geo
from .._kernels.collide import box_pairs, chord_pass, primitive_boxes
from ..tolerances import TOL
from .trajectory import Trajectory, trajectory_of

__all__ = ["Contact", "CollisionReport", "find_collisions", "static_contacts"]

_CCD_STEPS = 10_000  # advancement steps on one pair before it is flagged at the time reached


@dataclass
class Contact:
    """Two elements meeting at ``time``: their vertex indices, the meeting point and distance.

    Attributes
    ----------
    time : float
        When they meet, in (0, 1], to the detector's ``time_tol``.
    kind : str
        "vertex-face", "edge-edge", "vertex-edge", "vertex-vertex", or "degenerate" (a vertex on its triangle's opposite edge).
    first, second : tuple of int
        The two elements as vertex indices.
    point : ndarray, shape (3,)
        Midpoint of their closest points at ``time``, in the flow's coordinates (2D lifted to z = 0).
    distance : float
        Distance between the closest points at ``time``.

    Examples
    --------
    >>> import numpy as np
    >>> c = Contact(0.5, "vertex-edge", (3,), (7, 8), np.array([1.0, 2.0, 0.0]), 1e-10)
    >>> c.to_dict(dim=2)
    {'time': 0.5, 'kind': 'vertex-edge', 'elements': [[3], [7, 8]], 'point': [1.0, 2.0], 'distance': 1e-10}
    """

    time: float
    kind: str
    first: tuple
    second: tuple
    point: np.ndarray
    distance: float

    def to_dict(self, dim: int = 3) -> dict:
        """A JSON-ready dict: time, kind, elements (two lists), point (``dim`` floats), distance.

        Parameters
        ----------
        dim : int
            How many coordinates of ``point`` to keep (2 for a planar shape).

        Examples
        --------
        >>> import numpy as np
        >>> Contact(0.25, "vertex-vertex", (0,), (1,), np.zeros(3), 0.0).to_dict()["point"]
        [0.0, 0.0, 0.0]
        """
        return {"time": self.time, "kind": self.kind, "elements": [list(self.first), list(self.second)],
                "point": [float(v) for v in self.point[:dim]], "distance": self.distance}


@dataclass
class CollisionReport:
    """What :func:`find_collisions` found.

    Attributes
    ----------
    collision_free : bool
        No contact at any t in (0, 1], apart from element pairs already meeting in S[0].
    first_collision : float or None
        t* of the first contact.
    contacts : list of Contact
        The contacts at t* (with ``all_contacts=True``, each colliding pair's first contact).
    in_source, in_target : list of (tuple, tuple)
        Element pairs already touching or crossing in S[0] and S[1].
    stats : dict
        ``chords``, ``retries``, ``flagged``, ``evaluations``, ``tol`` and ``time_tol``.
    dim : int
        The shape's own dimension, for :meth:`to_dict`'s contact points.

    Examples
    --------
    >>> import numpy as np
    >>> from rotflow import RotationalFlow, shapes
    >>> a = shapes.ellipse(16)
    >>> rep = find_collisions(RotationalFlow(a, np.eye(2), a + 1.0, np.eye(2)))  # a translation
    >>> rep.collision_free, rep.first_collision, rep.contacts
    (True, None, [])
    """

    collision_free: bool
    first_collision: float | None
    contacts: list = field(default_factory=list)
    in_source: list = field(default_factory=list)
    in_target: list = field(default_factory=list)
    stats: dict = field(default_factory=dict)
    dim: int = 3

    def to_dict(self, max_contacts: int = 100) -> dict:
        """A JSON-ready summary (at most ``max_contacts`` contacts listed; ``n_contacts`` counts them all).

        Parameters
        ----------
        max_contacts : int
            How many contacts to list under ``contacts``.

        Examples
        --------
        >>> import numpy as np
        >>> rep = CollisionReport(False, 0.5, [Contact(0.5, "vertex-vertex", (0,), (1,), np.zeros(3), 0.0)], dim=2)
        >>> d = rep.to_dict(max_contacts=0)
        >>> d["first_collision"], d["contacts"], d["n_contacts"]
        (0.5, [], 1)
        """
        return {
            "collision_free": self.collision_free,
            "first_collision": self.first_collision,
            "contacts": [c.to_dict(self.dim) for c in self.contacts[:max_contacts]],
            "n_contacts": len(self.contacts),
            "in_source": len(self.in_source),
            "in_target": len(self.in_target),
            **{k: v for k, v in self.stats.items()},
        }


@dataclass
class _Group:
    kind: str
    ea: np.ndarray
    eb: np.ndarray
    self_join: bool
    extra: np.ndarray | None = None  # only these pairs, no broad search (within-triangle degeneracy)
    excluded: np.ndarray | None = None  # sorted codes i * len(eb) + j of pre-existing pairs


def _groups(traj: Trajectory) -> list[_Group]:
    n = traj.n_points
    verts = np.arange(n, dtype=np.int64)[:, None]
    out = []
    if traj.faces is not None:
        from ..neighbours import mesh_edges

        f = traj.faces
        edges = np.ascontiguousarray(mesh_edges(f, n), dtype=np.int64)
        on_mesh = np.ascontiguousarray(np.unique(f)[:, None], dtype=np.int64)  # not the hubs of a medial model
        out.append(_Group("vertex-face", on_mesh, f, False))
        out.append(_Group("edge-edge", edges, edges, True))
        # a triangle degenerates when a vertex meets its opposite edge: (vertex, edge) rows
        opp_edges = np.ascontiguousarray(np.concatenate([f[:, [1, 2]], f[:, [2, 0]], f[:, [0, 1]]]))
        extra = np.c_[np.concatenate([f[:, 0], f[:, 1], f[:, 2]]), np.arange(len(opp_edges))]
        out.append(_Group("degenerate", verts, opp_edges, False, np.ascontiguousarray(extra, dtype=np.int64)))
    if traj.segments is not None:
        s = traj.segments
        if traj.dim == 2:
            out.append(_Group("vertex-edge", verts, s, False))
        else:
            out.append(_Group("edge-edge", s, s, True))
    if traj.faces is None and (traj.segments is None or not len(traj.segments)):
        out.append(_Group("vertex-vertex", verts, verts, True))
    return out


def _flagged(g: _Group, lo_v, hi_v, xa, xb, dev, tol):
    """The pairs of one group the chord cannot clear, with their local times."""
    if g.extra is None:
        lo_a, hi_a = primitive_boxes(lo_v, hi_v, g.ea)
        lo_b, hi_b = (lo_a, hi_a) if g.self_join else primitive_boxes(lo_v, hi_v, g.eb)
        return chord_pass(lo_a, hi_a, g.ea, lo_b, hi_b, g.eb, g.self_join, g.excluded, xa, xb, dev, tol)
    extra = geo.kept_pairs(g.extra, len(g.eb), g.excluded)
    toi = geo.chord_ccd(extra, g.ea, g.eb, xa, xb, dev, tol, _CCD_STEPS)
    hit = toi < geo.NONE
    return extra[hit], toi[hit]


def _normalised(traj: Trajectory, centre: np.ndarray, size: float) -> Trajectory:
    """The trajectory in units of ``size`` about ``centre``; ``to_world`` maps points back."""
    inner = traj.evaluate
    back = traj.to_world

    def to_world(t, pts):
        world = np.asarray(pts) * size + centre
        return world if back is None else back(t, world)

    return Trajectory(lambda t: (inner(t) - centre) / size, traj.speed / size, traj.accel / size, traj.breaks,
                      traj.dim, traj.faces, traj.segments, traj.labels, to_world)


def _size(x: np.ndarray) -> float:
    return float(np.linalg.norm(x.max(axis=0) - x.min(axis=0)))


def _typical_length(traj: Trajectory, x: np.ndarray) -> float:
    elements = traj.faces if traj.faces is not None else traj.segments
    if elements is not None:  # a triangle's first edge, or each segment
        e = np.linalg.norm(x[elements[:, 0]] - x[elements[:, 1]], axis=1)
    else:
        from scipy.spatial import cKDTree

        e = cKDTree(x).query(x, k=2)[0][:, 1] if len(x) > 1 else np.ones(1)
    e = e[e > 0]
    return float(np.median(e)) if len(e) else max(_size(x), 1.0)


def static_contacts(traj: Trajectory, x: np.ndarray, tol: float) -> list:
    """Element pairs touching (within ``tol``) or crossing at positions x, sorted; pairs sharing a vertex never count.

    Parameters
    ----------
    traj : Trajectory
        Gives the elements and the dimension (not the positions).
    x : ndarray of float64, shape (n, 3)
        The positions of all points of ``traj``.
    tol : float
        Distance at which two elements count as touching, in the units of ``x``.

    Examples
    --------
    A closed curve shaped like a bow tie crosses itself:

    >>> import numpy as np
    >>> from rotflow import StraightFlow
    >>> from rotflow.collisions import trajectory_of
    >>> bow = [[0.0, 0.0], [1.0, 1.0], [1.0, 0.0], [0.0, 1.0]]
    >>> traj = trajectory_of(StraightFlow(bow, np.eye(2), bow, np.eye(2)))
    >>> static_contacts(traj, traj.evaluate(0.0), 1e-9)
    [((0, 1), (2, 3))]
    """
    key = _static_key(traj, x, tol)
    with _STATIC_LOCK:
        if key in _STATIC:
            _STATIC.move_to_end(key)
            return list(_STATIC[key])
    found = _static_contacts(traj, np.asarray(x, dtype=np.float64), float(tol))
    with _STATIC_LOCK:
        _STATIC[key] = found
        while len(_STATIC) > 4:
            _STATIC.popitem(last=False)
    return list(found)


# The last few end shapes' static contacts: each attempt of a repair, and a second check of the same flows, has
# the same end shapes and finds them once; four, for the two methods' ends (the prealigned flow is checked in its
# aligned frame: its ends differ from the straight line's). The key is a digest of everything static_contacts reads.
_STATIC: OrderedDict = OrderedDict()
_STATIC_LOCK = threading.Lock()


def _static_key(traj: Trajectory, x, tol: float) -> bytes:
    h = hashlib.blake2b(repr((traj.n_points, traj.dim, float(tol))).encode(), digest_size=20)
    for part in (x, traj.faces, traj.segments):  # None: an empty float array, unlike any faces or segments
        a = np.ascontiguousarray(() if part is None else part)
        h.update(repr((a.dtype.str, a.shape)).encode() + a.tobytes())
    return h.digest()


def _static_contacts(traj: Trajectory, x: np.ndarray, tol: float) -> list:
    lo, hi = x - tol, x + tol
    found = set()
    for g in _groups(traj):
        if g.extra is None:
            la, ha = primitive_boxes(lo, hi, g.ea)
            if g.self_join:
                pairs = box_pairs(la, ha, g.ea)
            else:
                lb, hb = primitive_boxes(lo, hi, g.eb)
                pairs = box_pairs(la, ha, g.ea, lb, hb, g.eb)
        else:
            pairs = g.extra
        if len(pairs):
            d = geo.pair_distances(pairs, g.ea, g.eb, x)
            for i, j in pairs[~(d > tol)]:  # NaN (a degenerate element) counts as touching
                found.add((_ints(g.ea[i]), _ints(g.eb[j])))
    if traj.faces is not None:
        from ..neighbours import mesh_edges

        f = traj.faces
        edges = np.ascontiguousarray(mesh_edges(f, traj.n_points), dtype=np.int64)
        lo_e, hi_e = primitive_boxes(lo, hi, edges)
        lo_f, hi_f = primitive_boxes(lo, hi, f)
        pairs = box_pairs(lo_e, hi_e, edges, lo_f, hi_f, f)
        if len(pairs):
            hit = geo.segment_triangle_hits(pairs, edges, f, x, tol)
            for e, g in pairs[hit]:
                found.add((tuple(sorted(_ints(edges[e]))), tuple(sorted(_ints(f[g])))))
    if traj.segments is not None and traj.dim == 2:  # 2D crossings (3D segments: the edge-edge group above)
        s = traj.segments
        lo_s, hi_s = primitive_boxes(lo, hi, s)
        pairs = box_pairs(lo_s, hi_s, s)
        if len(pairs):
            d = geo.pair_distances(pairs, s, s, x)
            for i, j in pairs[d <= tol]:
                found.add((_ints(s[i]), _ints(s[j])))
    return sorted(found)


def _ints(row) -> tuple:
    return tuple(int(v) for v in row)


def _rows_of(elems: np.ndarray, n: int):
    """Inverted index: for vertex v, the rows of ``elems`` holding it are ``order[start[v]:start[v+1]]``."""
    flat = elems.ravel()
    order = np.argsort(flat, kind="stable")
    start = np.searchsorted(flat[order], np.arange(n + 1))
    return order // elems.shape[1], start


def _exclusions(groups, contacts, n) -> None:
    """Leave out of the path every primitive pair with a vertex in each of two elements already meeting."""
    if not contacts:
        return
    uv = {pair for a, b in contacts for u in a for v in b for pair in ((u, v), (v, u))}
    uv = np.array(sorted(uv), dtype=np.int64).reshape(-1, 2)
    for g in groups:
        rows_a, start_a = _rows_of(g.ea, n)
        rows_b, start_b = _rows_of(g.eb, n)
        ca = start_a[uv[:, 0] + 1] - start_a[uv[:, 0]]
        cb = start_b[uv[:, 1] + 1] - start_b[uv[:, 1]]
        codes = []
        for (u, v), na, nb in zip(uv, ca, cb):  # one small product per vertex pair (few rows each)
            if na and nb:
                ia = rows_a[start_a[u]:start_a[u + 1]]
                ib = rows_b[start_b[v]:start_b[v + 1]]
                codes.append((ia[:, None] * len(g.eb) + ib[None, :]).ravel())
        g.excluded = np.unique(np.concatenate(codes)) if codes else None


class _Positions:
    """Positions of the trajectory at float times, with a small cache (refinement revisits times)."""

    def __init__(self, traj: Trajectory, size: int = 256, budget: float = 5e8):
        self.traj = traj
        self.cache: OrderedDict = OrderedDict()
        # at most ``size`` times and about ``budget`` bytes (a 10^7-vertex mesh keeps two)
        self.size = int(max(4, min(size, budget // max(1, 24 * traj.n_points))))
        self.evaluations = 0

    def __call__(self, t: float) -> np.ndarray:
        t = float(t)
        x = self.cache.get(t)
        if x is None:
            x = np.ascontiguousarray(self.traj.evaluate(t), dtype=np.float64)
            if not np.all(np.isfinite(x)):
                raise ValueError(f"the flow's positions at t = {t:.6g} are not finite")
            self.evaluations += 1
            self.cache[t] = x
            if len(self.cache) > self.size:
                self.cache.popitem(last=False)
        else:
            self.cache.move_to_end(t)
        return x


def _compensation(xa: np.ndarray, xb: np.ndarray, dim: int):
    """The best affine map from the chord's start to its end, ``(yb, |L^-1 - I|, max |(1-s) I + s L^-1|)``; contacts are unchanged by one affine map of all points, so the chord is checked in coordinates following the shape's motion (the identity when the map is far from it or under-determined)."""
    n = len(xa)
    if n < dim + 2:
        return xb, 0.0, 1.0
    X = np.c_[xa[:, :dim], np.ones(n)]
    try:
        w, *_ = np.linalg.lstsq(X, xb[:, :dim], rcond=None)
        lin, shift = w[:dim].T, w[dim]
        inv = np.linalg.inv(lin)
    except np.linalg.LinAlgError:
        return xb, 0.0, 1.0
    off = float(np.linalg.norm(inv - np.eye(dim), 2))
    if not np.isfinite(off) or off >= 0.5:
        return xb, 0.0, 1.0
    yb = xb.copy()
    yb[:, :dim] = (xb[:, :dim] - shift) @ inv.T
    return yb, off, max(1.0, float(np.linalg.norm(inv, 2)))


def _refine(g: _Group, pair, lo: float, hi: float, pos: _Positions, accel, tol, time_tol, limit) -> float | None:
    """Earliest contact time of one pair in [lo, hi], or None (depth-first, earliest half first)."""
    one = np.asarray([pair], dtype=np.int64)
    stack = [(lo, hi)]
    while stack:
        a, b = stack.pop()
        if a >= limit:
            continue
        dev = accel * ((b - a) ** 2 / 8.0)
        toi = geo.chord_ccd(one, g.ea, g.eb, pos(a), pos(b), dev, tol, _CCD_STEPS)[0]
        if toi >= geo.NONE:
            continue
        tc = a + toi * (b - a)
        if b - a <= time_tol or toi == 0.0 and b - a <= 4 * time_tol:
            return tc
        mid = 0.5 * (tc + b)
        if mid <= tc or mid >= b:  # no more room in floating point
            return tc
        stack.append((mid, b))
        stack.append((tc, mid))
    return None


def find_collisions(flow, *, faces=None, closed: bool | None = None, segments=None, tol: float | None = None,
                    time_tol: float = TOL.contact_time, all_contacts: bool = False, max_chords: int = 100_000,
                    progress=None) -> CollisionReport:
    """Find the first time t* in (0, 1) at which the shape touches or passes through itself (exact, not sampled).

    Parameters
    ----------
    flow : a flow (rotational, straight, aligned, key-frame, medial, or with ``motion_bounds()``) or a Trajectory
        The path to check.
    faces : array_like of int (m, 3), optional
        Triangles of a 3D mesh.
    closed : bool, optional
        2D curves: closed unless ``closed=False``.
    segments : array_like of int (s, 2), optional
        For 3D curves: the segments to check.
    tol : float, optional
        Distance at which two elements count as touching; default 1e-9 of the shapes' size.
    time_tol : float
        Accuracy of t*.
    all_contacts : bool
        Go on past t* and report every colliding pair's first contact.
    max_chords : int
        Upper bound on chords per smooth piece of the path.
    progress : callable, optional
        ``progress(t)`` after each chord.

    Returns
    -------
    CollisionReport

    Raises
    ------
    ValueError
        Positions not finite, or ``faces`` for a 2D shape.
    TypeError
        For a flow with no known bound on its paths' curvature.

    Examples
    --------
    Two points turning by 0.9 pi in opposite directions meet at t = 1 / 1.8:

    >>> import numpy as np
    >>> from rotflow import RotationalFlow, so2
    >>> p0 = np.array([[1.0, 0.0], [-1.0, 0.0]])
    >>> e1 = so2.matrix_from_angle(np.array([0.9, -0.9]) * np.pi)
    >>> flow = RotationalFlow(p0, np.eye(2), np.einsum("nij,nj->ni", e1, p0), e1)
    >>> rep = find_collisions(flow, segments=np.zeros((0, 2), int))
    >>> rep.collision_free, round(rep.first_collision, 6), rep.contacts[0].kind
    (False, 0.555556, 'vertex-vertex')
    """
    traj = flow if isinstance(flow, Trajectory) else trajectory_of(flow, faces=faces, closed=closed, segments=segments)
    raw0, raw1 = traj.evaluate(0.0), traj.evaluate(1.0)
    both = np.concatenate([raw0, raw1])
    if not np.all(np.isfinite(both)):
        raise ValueError("the flow's end positions are not finite")
    size = _size(both) or 1.0  # finite here: 0 only for a shape that is one point
    tol = TOL.contact * size if tol is None else float(tol)
    # in units of the shapes' size about their centre: products of four coordinates neither underflow nor lose digits
    traj = _normalised(traj, 0.5 * (both.min(axis=0) + both.max(axis=0)), size)
    tol = tol / size
    pos = _Positions(traj)
    x0, x1 = pos(0.0), pos(1.0)
    groups = _groups(traj)
    in_source = static_contacts(traj, x0, tol)
    in_target = static_contacts(traj, x1, tol)
    _exclusions(groups, in_source, traj.n_points)  # the path cannot be blamed for what S[0] has
    length = _typical_length(traj, x0)
    speed, accel = traj.speed, traj.accel
    pieces = np.unique(np.concatenate([[0.0], traj.breaks, [1.0]]))
    best = math.inf
    contacts: list[Contact] = []
    n_flag = n_chords = n_retries = 0
    m_max = float(accel.max())  # n > 0 here: _size above fails on an empty shape
    for p, q in zip(pieces[:-1], pieces[1:]):
        min_step = (q - p) / max_chords
        step = math.sqrt(length / (3.0 * m_max)) if m_max > 0 else math.inf  # b = min(q, t + step) below
        t = float(p)
        while t < q and (all_contacts or t < best):
            b = float(min(q, t + step))
            if q - b < TOL.time_snap * (q - p):
                b = float(q)
            xa, xb = pos(t), pos(b)
            yb, off, stretch = _compensation(xa, xb, traj.dim)
            span = b - t
            dev = (2.0 * off * speed * span + stretch * accel * span * span) / 8.0
            resid = float(np.max(np.abs(yb - xa)))
            if (dev.max() > TOL.chord_slack * length or resid > 2 * length) and span > 2 * min_step:
                step = span / 2
                n_retries += 1
                continue
            n_chords += 1
            grow = (dev + tol)[:, None]
            lo_v = np.minimum(xa, yb) - grow
            hi_v = np.maximum(xa, yb) + grow
            for g in groups:
                pairs, toi = _flagged(g, lo_v, hi_v, xa, yb, dev, tol)
                n_flag += len(pairs)
                for i in np.argsort(toi, kind="stable"):
                    start = t + toi[i] * span
                    limit = math.inf if all_contacts else best
                    if start > limit:
                        continue
                    t_hit = _refine(g, pairs[i], start, b, pos, accel, tol, time_tol, limit)
                    if t_hit is None or t_hit <= 0.0:
                        continue
                    x = pos(t_hit)
                    cp = traj.to_world(t_hit, geo.closest_points(pairs[[i]], g.ea, g.eb, x)[0])
                    contacts.append(Contact(float(t_hit), g.kind, _ints(g.ea[pairs[i, 0]]), _ints(g.eb[pairs[i, 1]]),
                                            0.5 * (cp[0] + cp[1]), float(np.linalg.norm(cp[0] - cp[1]))))
                    best = min(best, t_hit)
            t = b
            if dev.max() < TOL.chord_slack * length / 4 and resid < length / 2:
                step = span * 1.5
            if progress is not None:
                progress(t)
    first = None if not contacts else float(min(c.time for c in contacts))
    if not all_contacts and contacts:
        contacts = [c for c in contacts if c.time <= first + max(time_tol, TOL.time_snap) * 4]
    contacts.sort(key=lambda c: c.time)
    stats = {"chords": n_chords, "retries": n_retries, "flagged": int(n_flag),
             "evaluations": pos.evaluations, "tol": tol * size, "time_tol": time_tol}
    return CollisionReport(first is None, first, contacts, in_source, in_target, stats, traj.dim)
