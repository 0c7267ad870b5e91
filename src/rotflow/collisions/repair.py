"""Repair a flow whose path passes the shape through itself, keeping both ends exact (docs/collisions.md).

Around the first contact (a region grown ring by ring) each vertex's rotation moves along the SO(d) geodesic
toward the global rotation, ``exp((1 - lam w_i) log(R_i R_g^T)) R_g``; the smallest ``lam`` and region found
collision-free is kept. Fallbacks: the rigidly prealigned flow, then the straight line, and for a 3D triangle mesh
with ipctk installed a path through constructed key shapes (:mod:`.construct`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .. import so3
from .detect import CollisionReport, find_collisions
from .errors import RepairError

__all__ = ["repair", "RepairError", "RepairInfo"]


@dataclass
class RepairInfo:
    """What :func:`repair` changed.

    Attributes
    ----------
    method : str
        "none", "local blend", "global blend", "rigid prealignment", "straight line" or "constructed keys".
    blend : float
        The blend ``lam`` toward the global rotation (0 = unchanged, 1 = fully).
    rings : int or None
        Size of the blended region, in rings of edges around the contact vertices.
    vertices_changed : int
        Vertices whose rotation changed.
    max_rotation_change_deg : float
        Largest change of a vertex's relative rotation, degrees.
    before, after : CollisionReport
        The detector's verdicts on the original and the repaired flow.
    attempts : list of dict
        Every candidate tried with its verdict (``method``, ``rings``, ``blend``, ``collision_free``, ``first_collision``).
    construct : ConstructInfo or None
        For "constructed keys": the keys, their times, the distortion and the certificate
        (:class:`~rotflow.collisions.construct.ConstructInfo`).

    Examples
    --------
    >>> info = RepairInfo("local blend", blend=0.5, rings=2, vertices_changed=12)
    >>> info.to_dict()["vertices_changed"], info.to_dict()["first_collision_before"]
    (12, None)
    """

    method: str
    blend: float = 0.0
    rings: int | None = None
    vertices_changed: int = 0
    max_rotation_change_deg: float = 0.0
    before: CollisionReport | None = None
    after: CollisionReport | None = None
    attempts: list = field(default_factory=list)
    construct: object = None

    def to_dict(self) -> dict:
        """A JSON-ready summary: the scalar fields, ``first_collision_before``, the number of ``attempts``, and ``keys``,
        ``key_times``, ``distortion`` and ``certificate`` (the exact check of the result; 0, [] and None but the
        certificate unless keys were constructed, when ``construction`` holds the rest of its record).

        Examples
        --------
        >>> sorted(RepairInfo("none").to_dict())  # doctest: +NORMALIZE_WHITESPACE
        ['attempts', 'blend', 'certificate', 'distortion', 'first_collision_before', 'key_times', 'keys',
         'max_rotation_change_deg', 'method', 'rings', 'vertices_changed']
        """
        out = {"method": self.method, "blend": self.blend, "rings": self.rings,
               "vertices_changed": self.vertices_changed, "max_rotation_change_deg": self.max_rotation_change_deg,
               "first_collision_before": None if self.before is None else self.before.first_collision,
               "attempts": len(self.attempts), "keys": 0, "key_times": [], "distortion": None,
               "certificate": None if self.after is None else {"collision_free": self.after.collision_free,
                                                               "first_collision": self.after.first_collision,
                                                               "chords": self.after.stats.get("chords")}}
        if self.construct is not None:
            built = self.construct.to_dict()
            out.update({k: built.pop(k) for k in ("keys", "key_times", "distortion", "certificate")})
            out["construction"] = built
        return out


def _log_blend(rel: np.ndarray, rg: np.ndarray, keep: np.ndarray) -> np.ndarray:
    """``exp(keep * log(rel rg^T)) rg`` per vertex: keep = 1 leaves rel, 0 gives rg."""
    dev = rel @ rg.T
    if len(rg) == 2:
        from .. import so2

        a = so2.angle_from_matrix(dev)
        return so2.matrix_from_angle(keep * a) @ rg
    from scipy.spatial.transform import Rotation

    rv = Rotation.from_matrix(dev).as_rotvec()
    return Rotation.from_rotvec(keep[:, None] * rv).as_matrix() @ rg


def _rings(edges: np.ndarray, n: int, seeds: np.ndarray, k: int) -> np.ndarray:
    """Ring distance (0 at the seeds, up to k; k + 1 beyond) of every vertex over ``edges``."""
    from scipy import sparse  # here, not at import: a check imports this module too

    adj = sparse.coo_matrix((np.ones(2 * len(edges)), (np.r_[edges[:, 0], edges[:, 1]], np.r_[edges[:, 1], edges[:, 0]])),
                            shape=(n, n)).tocsr()
    dist = np.full(n, k + 1, dtype=np.int64)
    front = np.zeros(n, dtype=bool)
    front[seeds] = True
    dist[front] = 0
    seen = front.copy()
    for r in range(1, k + 1):
        front = (adj @ front.astype(np.float64) > 0) & ~seen
        if not front.any():
            break
        dist[front] = r
        seen |= front
    return dist


def repair(flow, *, faces=None, closed: bool | None = None, segments=None, edges=None, report=None,
           max_rings: int | None = None, bisect_steps: int = 4, fallback: bool = True, construct: bool = True,
           **detect_options):
    """A collision-free flow with the same end shapes (an already free flow returned itself, method "none").

    Parameters
    ----------
    flow : RotationalFlow, or an AlignedFlow whose inner flow is one
        The flow to repair.
    faces : array_like of int (m, 3), optional
        Triangles of a 3D mesh.
    closed : bool, optional
        2D curves: closed unless ``closed=False``.
    segments : array_like of int (s, 2), optional
        Segments to check (an empty array makes the shape a point set).
    edges : array_like of int (m, 2), optional
        Neighbour pairs for growing the region; default the mesh's or curve's edges.
    report : CollisionReport, optional
        The detector's verdict on ``flow`` if already computed.
    max_rings : int, optional
        Largest region tried before blending everywhere.
    bisect_steps : int
        Bisection steps on the blend once a collision-free one is found.
    fallback : bool
        Try the rigidly prealigned flow and the straight line when blending fails.
    construct : bool
        When no candidate is free, a 3D triangle mesh and ipctk installed: construct a path through key shapes
        (:func:`~rotflow.collisions.construct.construct_path`, method "constructed keys").
    **detect_options
        Passed to :func:`~rotflow.collisions.find_collisions` (``tol``, ``time_tol``).

    Returns
    -------
    flow
        Collision-free by the detector, with a ``repair_info`` (:class:`RepairInfo`).

    Raises
    ------
    RepairError
        When no candidate is collision-free and none could be constructed, when an end touches or crosses itself
        (the elements named), or for a flow class it cannot change.

    Examples
    --------
    >>> import numpy as np
    >>> from rotflow import RotationalFlow, so2
    >>> p0 = np.array([[1.0, 0.0], [-1.0, 0.0]])
    >>> e1 = so2.matrix_from_angle(np.array([0.9, -0.9]) * np.pi)
    >>> flow = RotationalFlow(p0, np.eye(2), np.einsum("nij,nj->ni", e1, p0), e1)
    >>> fixed = repair(flow, segments=np.zeros((0, 2), int))
    >>> fixed.repair_info.method, fixed.repair_info.after.collision_free
    ('global blend', True)
    >>> bool(np.allclose(fixed.positions(1.0), flow.positions(1.0), atol=1e-12))
    True
    """
    from ..align import AlignedFlow
    from ..fit import fit_similarity
    from ..flow import RotationalFlow, StraightFlow
    from ..neighbours import mesh_edges, polyline_edges

    elements = dict(faces=faces, closed=closed, segments=segments)

    def check(candidate):
        return find_collisions(candidate, **elements, **detect_options)

    before = check(flow) if report is None else report
    info = RepairInfo("none", before=before, after=before)
    if before.collision_free:
        flow.repair_info = info
        return flow
    inner = flow.inner if isinstance(flow, AlignedFlow) else flow
    if before.in_target:
        from .construct import element_names

        raise RepairError(f"repair: S[1] itself touches or crosses itself ({len(before.in_target)} element pairs: "
                          f"{element_names(before.in_target)}); every path to it collides", before)
    if not isinstance(inner, RotationalFlow):
        raise RepairError(f"repair: cannot change a {type(inner).__name__}; give a rotational flow", before)
    n = inner.n_vertices
    if edges is None:
        if faces is not None:
            edges = mesh_edges(faces, n)
        elif segments is not None:
            edges = segments
        elif inner.dim == 2:
            edges = polyline_edges(n, closed=closed is not False)
        else:
            from ..neighbours import knn_edges

            edges = knn_edges(inner._p0, 8)
    edges = np.asarray(edges, dtype=np.int64).reshape(-1, 2)
    rel = inner._e1 @ np.swapaxes(inner._e0, -1, -2)
    rg = np.asarray(fit_similarity(inner._p0, inner._p1).rotation, dtype=np.float64)  # = the rigid fit's rotation
    kwargs = {"axis_sign": "consistent", "edges": edges}

    def candidate(keep):
        e1 = _log_blend(rel, rg, keep) @ inner._e0
        new_inner = RotationalFlow(inner._p0, inner._e0, inner._p1, e1, **kwargs)
        if isinstance(flow, AlignedFlow):
            out = AlignedFlow.__new__(AlignedFlow)
            out.__dict__.update(flow.__dict__)
            out.inner = new_inner
            return out
        return new_inner

    def attempt(weights, lam, rings, method):
        keep = 1.0 - lam * weights
        cand = candidate(keep)
        return cand, tried(cand, method, rings, lam), keep

    def tried(cand, method, rings=None, lam=None):
        rep = check(cand)
        info.attempts.append({"method": method, "rings": rings, "blend": lam, "collision_free": rep.collision_free,
                              "first_collision": rep.first_collision})
        return rep

    def vertices_of(rep):
        return np.fromiter({v for c in rep.contacts for v in (*c.first, *c.second) if v < n}, dtype=np.int64)

    seeds = vertices_of(before)
    rings = 2
    limit = max_rings if max_rings is not None else n
    best = None
    while rings <= limit:
        dist = _rings(edges, n, seeds, 2 * rings)
        weights = np.clip((2 * rings + 1 - dist) / (rings + 1.0), 0.0, 1.0)
        weights[dist <= rings] = 1.0
        cand, rep, keep = attempt(weights, 1.0, rings, "local blend")
        if rep.collision_free:
            lo, hi = 0.0, 1.0
            best = (cand, rep, keep, 1.0)
            for _ in range(bisect_steps):
                mid = 0.5 * (lo + hi)
                c2, r2, k2 = attempt(weights, mid, rings, "local blend")
                if r2.collision_free:
                    hi, best = mid, (c2, r2, k2, mid)
                else:
                    lo = mid
            method = "local blend" if (dist > 2 * rings).any() else "global blend"
            break
        seeds = np.union1d(seeds, vertices_of(rep))
        if (dist <= rings).all():
            break
        rings *= 2
    if best is not None:
        cand, rep, keep, lam = best
        change = np.degrees(np.abs(1.0 - keep) * so3.geodesic_angle(rg, rel))  # angle of rel rg^T
        info.method, info.blend, info.rings = method, lam, rings
        info.vertices_changed = int((keep < 1.0).sum())
        info.max_rotation_change_deg = float(change.max())
        info.after = rep
        cand.repair_info = info
        return cand
    if fallback:
        p0, p1 = inner._p0, inner._p1
        e0, e1 = inner._e0, inner._e1
        if isinstance(flow, AlignedFlow):
            p1, e1 = flow._p1, flow._e1
        for method, make in (("rigid prealignment", lambda: AlignedFlow(p0, e0, p1, e1, align="rigid", **kwargs)),
                             ("straight line", lambda: StraightFlow(p0, e0, p1, e1))):
            cand = make()
            rep = tried(cand, method)
            if rep.collision_free:
                info.method, info.after = method, rep
                info.vertices_changed = n
                cand.repair_info = info
                return cand
    gave_up = (f"repair: no collision-free flow found ({len(info.attempts)} candidates tried; the original first collides "
               f"at t = {before.first_collision:.6g})")
    if construct and faces is not None and inner.dim == 3:
        import importlib.util

        if importlib.util.find_spec("ipctk") is None:
            raise RepairError(gave_up + "; with ipctk installed (pip install 'rotflow[repair]') a path through "
                              "constructed key shapes would be tried", before)
        from .construct import construct_path

        path = construct_path(flow, faces, report=before, **detect_options)  # refuses ends that touch, naming them
        built = path.construct_info
        info.method, info.after, info.construct = "constructed keys", built.certificate, built
        info.vertices_changed = n
        info.attempts.append({"method": "constructed keys", "rings": None, "blend": None, "collision_free": True,
                              "first_collision": None})
        path.repair_info = info
        return path
    raise RepairError(gave_up, before)

