"""Construct a collision-free path through key shapes when no flow :func:`~rotflow.collisions.repair` tries is free.

The method (docs/collisions.md, "Constructed keys"): in units of the mean edge length, the key shape at each of
``steps`` times ``t_k = k / steps`` is solved from the previous one by projected Gauss-Newton on the discrete-shell
energy of :mod:`.shell` (edge lengths and dihedral angles interpolated linearly between the ends) plus ipctk's
barrier potential (stiffness 1, active below ``dhat = min(1, clearance of S[0], clearance of S[1]) / 2``, so it is
0 at both ends); every Newton step is capped by ipctk's continuous collision detection (x 0.8) and backtracked
(Armijo), so no key passes through itself on the way to the next. The keys float (the energy does not see rigid
motions): a rigid motion per connected part, interpolated in t, makes the last key land on S[1]'s pose; the first
and last keys are then S[0] and S[1] exactly. Rotational flows connect the keys (``flow_between(keys=...,
align="none")``), :func:`~rotflow.collisions.find_collisions` certifies the whole path, and the segment holding a
collision gets a key at its midpoint (solved from its left key), up to ``max_subdivisions`` times.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from .._optional import require
from ..fit import centroid, fit_similarity
from ..neighbours import adjacency, mesh_edges
from ..tolerances import TOL
from .detect import CollisionReport, find_collisions, static_contacts
from .errors import RepairError
from .shell import ShellEnergy

__all__ = ["construct_path", "ConstructInfo"]

PURPOSE = "constructing a collision-free path (rotflow.collisions.construct_path, repair's last resort)"
_NAMES = {1: "vertex", 2: "edge", 3: "triangle"}


@dataclass
class ConstructInfo:
    """What :func:`construct_path` did.

    Attributes
    ----------
    key_times : list of float
        Times of the key shapes added between S[0] and S[1] (sorted).
    distortion : dict
        Over ``samples`` evenly spaced times: ``area`` and ``volume`` (largest relative deviation from the linear trend
        between the ends; volume None for a mesh with a boundary) and ``edge_strain`` (largest ``|l / l_lin - 1|`` of
        an edge against its length interpolated linearly), each ``{"path": ..., "original": ...}``.
    certificate : CollisionReport
        The exact check of the returned path.
    rounds : list of dict
        Each certification: ``keys``, ``collision_free``, ``first_collision``.
    end_residual : float
        Largest distance of the last solved key, pose-corrected, from S[1], in mean edge lengths (before S[1]
        replaced it).
    newton_steps, ccd_cuts, barrier_steps : int
        Gauss-Newton steps; steps cut short by the continuous collision detection; steps with the barrier active.
    dhat : float
        The barrier's activation distance, in mean edge lengths.
    seconds : float
        Wall time of the construction, certificate included.

    Examples
    --------
    >>> info = ConstructInfo([0.5], {"area": {"path": 0.01, "original": 0.02}}, CollisionReport(True, None))
    >>> d = info.to_dict()
    >>> d["keys"], d["key_times"], d["certificate"]["collision_free"]
    (1, [0.5], True)
    """

    key_times: list
    distortion: dict
    certificate: CollisionReport
    rounds: list = field(default_factory=list)
    end_residual: float = 0.0
    newton_steps: int = 0
    ccd_cuts: int = 0
    barrier_steps: int = 0
    dhat: float = 0.0
    seconds: float = 0.0

    @property
    def keys(self) -> int:
        """Number of key shapes added."""
        return len(self.key_times)

    def to_dict(self) -> dict:
        """A JSON-ready summary: keys, key_times, distortion, the certificate's verdict and the solver's counts.

        Examples
        --------
        >>> sorted(ConstructInfo([], {}, CollisionReport(True, None)).to_dict())  # doctest: +NORMALIZE_WHITESPACE
        ['barrier_steps', 'ccd_cuts', 'certificate', 'dhat', 'distortion', 'end_residual', 'key_times', 'keys',
         'newton_steps', 'rounds', 'seconds']
        """
        cert = self.certificate
        return {"keys": self.keys, "key_times": [float(t) for t in self.key_times], "distortion": self.distortion,
                "certificate": {"collision_free": cert.collision_free, "first_collision": cert.first_collision,
                                "chords": cert.stats.get("chords")},
                "rounds": list(self.rounds), "end_residual": self.end_residual, "newton_steps": self.newton_steps,
                "ccd_cuts": self.ccd_cuts, "barrier_steps": self.barrier_steps, "dhat": self.dhat,
                "seconds": self.seconds}


def element_names(pairs, limit: int = 3) -> str:
    """``"vertex 3 and edge 7-8, ..."`` for ``limit`` element pairs, the smallest elements first (a collapsed triangle's
    vertex and edge, or two coincident vertices' vertex and triangle, before the edges dragged along with them)."""
    pairs = sorted(pairs, key=lambda pair: (min(len(e) for e in pair), sum(len(e) for e in pair), pair))
    text = ", ".join(" and ".join(f"{_NAMES.get(len(e), 'element')} {'-'.join(map(str, e))}" for e in pair)
                     for pair in pairs[:limit])
    return text + (f" and {len(pairs) - limit} more" if len(pairs) > limit else "")


def end_contacts(p0: np.ndarray, p1: np.ndarray, faces: np.ndarray, tol: float | None = None):
    """Element pairs touching or crossing in S[0] and in S[1], as the detector finds them (``in_source``, ``in_target``)."""
    from ..flow import StraightFlow
    from .trajectory import trajectory_of

    traj = trajectory_of(StraightFlow(p0, np.eye(3), p1, np.eye(3)), faces=faces)
    both = np.concatenate([p0, p1])
    size = float(np.linalg.norm(both.max(axis=0) - both.min(axis=0))) or 1.0
    tol = TOL.contact * size if tol is None else float(tol)
    return static_contacts(traj, p0, tol), static_contacts(traj, p1, tol)


def refuse_touching_ends(in_source, in_target, report=None) -> None:
    """Raise :class:`RepairError` naming the elements when either end touches or crosses itself (no path can be free)."""
    parts = [f"S[{i}] {len(pairs)} element pairs ({element_names(pairs)})" for i, pairs in ((0, in_source), (1, in_target))
             if pairs]
    if parts:
        raise RepairError("repair: the ends themselves touch or cross, so every path between them does: "
                          + "; ".join(parts), report)


def _solve(a, b: np.ndarray) -> np.ndarray:
    """``a x = b`` for the symmetric positive definite Newton matrix (SuperLU, COLAMD ordering: docs/collisions.md)."""
    from scipy.sparse.linalg import splu

    return splu(a, permc_spec="COLAMD", options={"SymmetricMode": True}).solve(b)


def _clearance(ipctk, mesh, x: np.ndarray, dhat: float) -> float:
    """Smallest distance between two elements sharing no vertex, capped at ``dhat``."""
    c = ipctk.NormalCollisions()
    c.build(mesh, x, dhat)
    if len(c) == 0:
        return dhat
    return float(np.sqrt(min(c[i].compute_distance(c[i].dof(x, mesh.edges, mesh.faces)) for i in range(len(c)))))


class _KeySolver:
    """Key shapes in mean-edge units about S[0]'s centroid, each solved from the previous one (see the module)."""

    def __init__(self, ipctk, p0, p1, faces, *, stretch=1.0, bend=1.0, stiffness=1.0, proximal=1e-6, max_newton=30,
                 step_tol=1e-4):
        from scipy import sparse

        self.ipctk = ipctk
        edges = mesh_edges(faces, len(p0))
        self.scale = float(np.mean(np.linalg.norm(p0[edges[:, 1]] - p0[edges[:, 0]], axis=1)))
        self.origin = p0.mean(axis=0)
        self.q0, self.q1 = (p0 - self.origin) / self.scale, (p1 - self.origin) / self.scale
        f32 = np.ascontiguousarray(faces, dtype=np.int32)
        self.mesh = ipctk.CollisionMesh(np.ascontiguousarray(self.q0), ipctk.edges(f32), f32)
        self.shell = ShellEnergy(self.q0, self.q1, faces, stretch=stretch, bend=bend)
        self.dhat = 0.5 * min(1.0, _clearance(ipctk, self.mesh, self.q0, 1.0), _clearance(ipctk, self.mesh, self.q1, 1.0))
        self.barrier = ipctk.BarrierPotential(self.dhat, stiffness)
        self.proximal, self.max_newton, self.step_tol = proximal, max_newton, step_tol
        self.eye = sparse.identity(3 * len(p0), format="csc")
        self.counts = {"newton_steps": 0, "ccd_cuts": 0, "barrier_steps": 0}

    def _collisions(self, x):
        c = self.ipctk.NormalCollisions()
        c.build(self.mesh, x, self.dhat)
        return c

    def _energy(self, x, previous, c=None) -> float:
        c = self._collisions(x) if c is None else c
        d = x - previous
        return self.shell.energy(x) + 0.5 * self.proximal * float(np.sum(d * d)) + float(self.barrier(c, self.mesh, x))

    def solve(self, previous: np.ndarray, t: float) -> np.ndarray:
        """The key at time ``t`` from the collision-free shape ``previous`` (never passing through itself)."""
        ipctk = self.ipctk
        self.shell.set_time(t)
        x = previous.copy()
        for _ in range(self.max_newton):
            c = self._collisions(x)
            _, g, hess = self.shell.derivatives(x)
            g = g.ravel() + self.proximal * (x - previous).ravel()
            hess = hess + (self.proximal + 1e-8) * self.eye
            if len(c):
                self.counts["barrier_steps"] += 1
                g = g + self.barrier.gradient(c, self.mesh, x)
                hess = hess + self.barrier.hessian(c, self.mesh, x, ipctk.PSDProjectionMethod.CLAMP)
            d = -_solve(hess.tocsc(), g).reshape(x.shape)
            self.counts["newton_steps"] += 1
            if np.abs(d).max() < self.step_tol:
                break
            a = float(ipctk.compute_collision_free_stepsize(self.mesh, x, x + d))
            if a < 1.0:
                self.counts["ccd_cuts"] += 1
                a *= 0.8
            e0 = self._energy(x, previous, c)
            slope = float(g @ d.ravel())
            while a > 1e-10 and self._energy(x + a * d, previous) > e0 + 1e-4 * a * slope:
                a *= 0.5
            x = x + a * d
        return x


def _parts(faces: np.ndarray, n: int) -> list[np.ndarray]:
    """The vertex sets of the mesh's connected parts (a vertex in no triangle is a part of its own)."""
    from scipy.sparse.csgraph import connected_components

    count, label = connected_components(adjacency(mesh_edges(faces, n), n), directed=False)
    return [np.flatnonzero(label == k) for k in range(count)]


def _between_parts(cert: CollisionReport, parts) -> str:
    """A note when the first contact is between two connected parts (whose relative motion stays rigid), else ""."""
    if len(parts) < 2 or not cert.contacts:
        return ""
    label = np.empty(sum(len(p) for p in parts), dtype=np.int64)
    for k, idx in enumerate(parts):
        label[idx] = k
    c = cert.contacts[0]
    if label[c.first[0]] == label[c.second[0]]:
        return ""
    return ("; the contact is between two separate parts of the mesh, each of which the construction moves by its own "
            "interpolated rigid motion, so it cannot steer them apart")


def _posed(keys: dict, target: np.ndarray, parts) -> dict:
    """The floating keys with each part's rigid motion to S[1]'s pose interpolated in t (rotation by its vector)."""
    from scipy.spatial.transform import Rotation

    out = {t: x.copy() for t, x in keys.items()}
    last = keys[1.0]
    for idx in parts:
        ca, cb = centroid(last[idx]), centroid(target[idx])
        rv = Rotation.from_matrix(fit_similarity(last[idx], target[idx], scale=False).rotation).as_rotvec()
        for t, x in keys.items():
            rt = Rotation.from_rotvec(t * rv).as_matrix()
            c = x[idx].mean(axis=0)
            out[t][idx] = (x[idx] - c) @ rt.T + c + t * (cb - ca)
    return out


def _areas(x: np.ndarray, faces: np.ndarray) -> np.ndarray:
    a, b, c = x[..., faces[:, 0], :], x[..., faces[:, 1], :], x[..., faces[:, 2], :]
    return 0.5 * np.linalg.norm(np.cross(b - a, c - a), axis=-1).sum(axis=-1)


def _trend_deviation(values: np.ndarray, ts: np.ndarray) -> float:
    """Largest ``|v(t) / linear trend(t) - 1|`` (the trend from the ends' values)."""
    trend = (1.0 - ts) * values[0] + ts * values[-1]
    return float(np.max(np.abs(values / trend - 1.0)))


def distortion(flow, faces: np.ndarray, samples: int = 65) -> dict:
    """Area, volume and edge-length distortion of a mesh flow over ``samples`` evenly spaced times (ConstructInfo)."""
    from ..metrics import mesh_volume

    ts = np.linspace(0.0, 1.0, samples)
    x = flow.positions(ts)
    edges = mesh_edges(faces, x.shape[1])
    length = np.linalg.norm(x[:, edges[:, 1]] - x[:, edges[:, 0]], axis=-1)
    linear = (1.0 - ts)[:, None] * length[0] + ts[:, None] * length[-1]
    closed = len(faces) and not _has_boundary(faces)
    return {"area": _trend_deviation(_areas(x, faces), ts),
            "volume": _trend_deviation(mesh_volume(x, faces), ts) if closed else None,
            "edge_strain": float(np.max(np.abs(length / linear - 1.0)))}


def _has_boundary(faces: np.ndarray) -> bool:
    e = np.sort(np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]]), axis=1)
    _, count = np.unique(e, axis=0, return_counts=True)
    return bool((count == 1).any())


def construct_path(flow, faces, *, steps: int = 8, max_subdivisions: int = 4, report: CollisionReport | None = None,
                   samples: int = 65, **detect_options):
    """A collision-free path between a flow's two end shapes, through key shapes solved to avoid contact.

    Parameters
    ----------
    flow : a 3D flow
        Gives the ends (``positions(0.0)``, ``positions(1.0)``, kept bit for bit) and the distortion to compare with.
    faces : array_like of int, shape (m, 3)
        Consistently oriented triangles.
    steps : int
        Time steps of the solve: ``steps - 1`` keys at ``k / steps`` (the last solved one is replaced by S[1]).
    max_subdivisions : int
        Rounds of adding a midpoint key to the segment where the certificate finds a collision.
    report : CollisionReport, optional
        The detector's verdict on ``flow`` (its end contacts are reused).
    samples : int
        Times at which the distortion is measured.
    **detect_options
        Passed to :func:`~rotflow.collisions.find_collisions` (``tol``, ``time_tol``).

    Returns
    -------
    KeyframeFlow
        Rotational flows through the keys, collision-free by the detector, with ``construct_info``
        (:class:`ConstructInfo`).

    Raises
    ------
    RepairError
        When an end touches or crosses itself (the elements named), or no free path was certified.
    ImportError
        Without ipctk (``pip install 'rotflow[repair]'``).
    ValueError
        For a shape that is not a 3D triangle mesh.

    Examples
    --------
    >>> import numpy as np
    >>> from rotflow import flow_between
    >>> from rotflow.examples import articulated_pair
    >>> p0, p1, f = articulated_pair(rings=18, around=10)
    >>> path = construct_path(flow_between(p0, p1, faces=f, align="none"), f, steps=4)
    >>> path.construct_info.certificate.collision_free, bool(np.array_equal(path.positions(1.0), p1))
    (True, True)
    """
    from .._checks import as_faces
    from ..interpolate import flow_between

    ipctk = require("ipctk", PURPOSE)
    start = time.perf_counter()
    if flow.dim != 3:
        raise ValueError("construct_path: 2D curves are not covered (a 3D triangle mesh is)")
    p0 = np.asarray(flow.positions(0.0), dtype=np.float64)
    p1 = np.asarray(flow.positions(1.0), dtype=np.float64)
    f = as_faces("faces", faces, len(p0))
    if f.shape[1] != 3 or not len(f):
        raise ValueError(f"construct_path: faces must be triangles, shape (m, 3), got {f.shape}")
    if int(steps) < 1 or int(max_subdivisions) < 0:
        raise ValueError(f"construct_path: steps >= 1 and max_subdivisions >= 0, got {steps} and {max_subdivisions}")
    if report is not None and "tol" not in detect_options:
        ends = (report.in_source, report.in_target)
    else:
        ends = end_contacts(p0, p1, f, detect_options.get("tol"))
    refuse_touching_ends(*ends, report)

    solver = _KeySolver(ipctk, p0, p1, f)
    keys = {0.0: solver.q0.copy()}
    times = [k / int(steps) for k in range(1, int(steps) + 1)]
    for prev, t in zip([0.0] + times[:-1], times):
        keys[t] = solver.solve(keys[prev], t)
    parts = _parts(f, len(p0))
    rounds = []
    for round_ in range(int(max_subdivisions) + 1):
        posed = _posed(keys, solver.q1, parts)
        inner = sorted(t for t in posed if 0.0 < t < 1.0)
        world = [(posed[t] * solver.scale + solver.origin, t) for t in inner]
        path = flow_between(p0, p1, faces=f, align="none", keys=world)
        cert = find_collisions(path, faces=f, **detect_options)
        rounds.append({"keys": len(inner), "collision_free": cert.collision_free, "first_collision": cert.first_collision})
        if cert.collision_free:
            break
        if round_ == int(max_subdivisions):
            raise RepairError(f"repair: the constructed path still collides at t = {cert.first_collision:.6g} after "
                              f"{max_subdivisions} subdivisions ({len(inner)} keys){_between_parts(cert, parts)}", cert)
        ts = sorted(keys)
        j = min(max(int(np.searchsorted(ts, cert.first_collision, side="right")) - 1, 0), len(ts) - 2)
        mid = 0.5 * (ts[j] + ts[j + 1])
        keys[mid] = solver.solve(keys[ts[j]], mid)
    residual = float(np.abs(posed[1.0] - solver.q1).max())
    moved = distortion(path, f, samples)
    before = distortion(flow, f, samples)
    info = ConstructInfo(inner, {k: {"path": moved[k], "original": before[k]} for k in moved}, cert, rounds, residual,
                         dhat=solver.dhat, seconds=time.perf_counter() - start, **solver.counts)
    path.construct_info = info
    return path
