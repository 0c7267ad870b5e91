"""The dense stationary velocity field fused from the vertices' screw motions, and its exponential.

World coordinates are the shapes'; frames are columns, right-handed; twists are ``(omega, v)``, rotation
vector first, acting as the velocity ``u(y) = omega x y + v``. docs/images.md states the method (the
centres on each vertex's helix, the weights, the lever-arm damping, the far field, the field grid and
its levels) and the folds measured for the margin and damping choices.
"""

from __future__ import annotations

from typing import Iterator

import numpy as np
from scipy.spatial import cKDTree

from .._kernels import se as _kse
from .._kernels import warp as _k
from .. import se
from ..neighbours import mesh_edges
from .grid import FieldGrid
from .svf import compose, evaluate, exponential, far_matrix

__all__ = ["Warp", "FAR_MODES"]

#: the far-field choices of :meth:`Warp.between`
FAR_MODES = ("still", "rigid")
_EXACT_WITHIN = 1.5  # coarse spacings: nodes whose neighbourhood radius is below this are computed exactly
_VARIATION = 0.05  # of the largest speed: nodes whose twists' second difference (as a velocity) is larger are refined
_CHUNK = 1 << 16
#: the lever arms' damping: full within LEVER_NEAR mean edge lengths of a centre, none beyond
#: LEVER_DECAY margins more
LEVER_NEAR = 2.0
#: the default margin in RMS radii of S0 about its centroid
MARGIN_RMS = 0.4
LEVER_DECAY = 0.5


def _flow_twists(flow, p0, p1) -> np.ndarray:
    """``xi_i = log(g1 g0^-1)`` with the flow's angles and axes (which may carry a turn past pi)."""
    omega = flow.angles[:, None] * flow.axes
    rot = flow.relative_rotations
    shift = p1 - np.einsum("nij,nj->ni", rot, p0)
    _, _, _, d = _kse.coefficients_3d(np.linalg.norm(omega, axis=1))
    kx = np.cross(omega, shift)
    v = shift - 0.5 * kx + d[:, None] * np.cross(omega, kx)
    return np.concatenate([omega, v], axis=1)


def _mean_edge(points, faces) -> float:
    if faces is not None and len(faces):
        e = mesh_edges(faces, len(points))
        return float(np.linalg.norm(points[e[:, 0]] - points[e[:, 1]], axis=1).mean())
    if len(points) < 2:
        return 0.0
    d, _ = cKDTree(points).query(points, k=2, workers=-1)
    return float(d[:, 1].mean())


class Warp:
    """A dense, invertible map of 3D space along the rotational flow between two shapes (see the module).

    Build it with :meth:`between`; ``grid(t)`` samples ``phi_t``, ``inverse_grids(times)`` the backward
    maps that :func:`rotflow.warp.resample` takes.

    Parameters
    ----------
    flow : RotationalFlow
        The vertices' flow (no prealignment).
    twists : ndarray, shape (n, 6)
        Each vertex's screw ``xi_i``.
    centres, centre_twists : ndarray, shapes (c, 3) and (c, 6)
        The sampled helices and their vertices' twists.
    far, far_twist : str, ndarray of shape (6,)
        The far field ("still" or "rigid") and its twist.
    margin : float
        The blend's length scale (world units).
    origin, spacing : ndarray, shape (3,)
        The field grid.
    node_twists : ndarray, shape (nx, ny, nz, 6)
        The field's twists at the grid's nodes.
    k : int
        Neighbours in the blend.
    lever : (float, float), optional
        The lever arms' damping ``(r0, r1)`` (default none, ``(inf, 0)``).

    Attributes
    ----------
    flow, far, margin, spacing, origin, twists, lever
        As given (``flow.positions(t)`` is S[t]).

    Examples
    --------
    >>> import numpy as np
    >>> from rotflow import shapes
    >>> p0, faces = shapes.icosphere(1)
    >>> w = Warp.between(p0, p0 + [0.5, 0.0, 0.0], faces=faces, far="rigid", max_nodes=20**3)
    >>> bool(np.abs(w.map_points(p0, 1.0) - (p0 + [0.5, 0.0, 0.0])).max() < 1e-9)
    True
    """

    def __init__(self, flow, twists, centres, centre_twists, far, far_twist, margin, origin, spacing, node_twists, k,
                 lever=None):
        self.flow = flow
        self.twists = twists
        self.far = far
        self.margin = float(margin)
        self.origin = np.asarray(origin, dtype=np.float64)
        self.spacing = np.asarray(spacing, dtype=np.float64)
        self._centres = centres
        self._ctwists = np.ascontiguousarray(centre_twists)
        self._tree = cKDTree(centres)
        self._far_twist = np.asarray(far_twist, dtype=np.float64)
        self._nodes = np.ascontiguousarray(node_twists)
        self._k = int(k)
        self.lever = (np.inf, 0.0) if lever is None else (float(lever[0]), float(lever[1]))
        dev = self._ctwists - self._far_twist
        self._dev = np.ascontiguousarray(dev)
        self._shift = np.ascontiguousarray(np.cross(dev[:, :3], centres) + dev[:, 3:])
        self._cache: tuple[float, FieldGrid] | None = None

    # -- construction -----------------------------------------------------------------------------
    @classmethod
    def between(cls, points0, points1, *, faces=None, frames0=None, frames1=None, far="still",
                margin=None, spacing=None, samples=9, k=16, max_nodes=128**3, lever=None) -> "Warp":
        """The warp along the rotational flow from ``points0`` to ``points1``.

        Parameters
        ----------
        points0, points1 : array_like, shape (n, 3)
            Corresponding vertices of S0 and S1 (world coordinates).
        faces : array_like of int, shape (m, 3), optional
            Shared triangles (used for the frames, the turning rule and the mean edge length).
        frames0, frames1 : array_like, shape (n, 3, 3), optional
            Frames (columns, right-handed); by default derived as ``rotflow.flow_between`` does
            (neighbourhood rotations S0 -> S1, frames0 = I).
        far : {"still", "rigid"}
            The map far from the shape: the identity, or the least-squares rigid motion S0 -> S1.
        margin : float, optional
            Length scale of the blend into the far field; default ``MARGIN_RMS`` (0.4) times the RMS
            radius of S0 about its centroid.
        spacing : float or array_like of 3 floats, optional
            The field grid's spacing; default half the mean edge length (or nearest-neighbour
            distance), raised if needed to keep within ``max_nodes``.
        samples : int
            Times (from 0 to 1) at which each vertex's helix is sampled as centres (at least 1).
        k : int
            Nearest centres fused at every point (at least 1).
        max_nodes : int
            The most nodes of the field grid (a given ``spacing`` is raised too if it would exceed it).
        lever : float or (float, float), optional
            The lever arms' damping ``(r0, r1)`` in world units: full within ``r0`` of a centre, none
            beyond ``r0 + r1``; default (``LEVER_NEAR`` mean edges, ``LEVER_DECAY`` margins); one number
            is a step at ``r0``; ``numpy.inf`` turns it off.

        Returns
        -------
        Warp

        Raises
        ------
        ValueError
            On points that are not 3D, bad options, or what ``rotflow.flow_between`` refuses.

        Examples
        --------
        >>> import numpy as np
        >>> from rotflow import shapes
        >>> p0, faces = shapes.icosphere(1)
        >>> w = Warp.between(p0, p0, faces=faces, max_nodes=16**3)  # identical shapes: the identity
        >>> float(np.abs(w.grid(1.0).values).max())
        0.0
        """
        from ..fit import fit_similarity
        from ..interpolate import flow_between

        if far not in FAR_MODES:
            raise ValueError(f"far: expected one of {FAR_MODES}, got {far!r}")
        samples, k, max_nodes = int(samples), int(k), int(max_nodes)
        if samples < 1 or k < 1 or max_nodes < 8:
            raise ValueError("samples and k must be at least 1, max_nodes at least 8")
        p0 = np.asarray(points0, dtype=np.float64)
        p1 = np.asarray(points1, dtype=np.float64)
        if p0.ndim != 2 or p0.shape[1] != 3 or p1.shape != p0.shape:
            raise ValueError(f"points0, points1: expected two (n, 3) arrays, got {p0.shape} and {p1.shape}")
        flow = flow_between(p0, p1, faces=faces, align="none", frames0=frames0, frames1=frames1)
        twists = _flow_twists(flow, p0, p1)
        if far == "rigid":
            fit = fit_similarity(p0, p1, scale=False)
            far_twist = se.log(fit.rotation, fit.translation)
        else:
            far_twist = np.zeros(6)
        if margin is None:
            margin = MARGIN_RMS * float(np.sqrt(np.mean(np.sum((p0 - p0.mean(axis=0)) ** 2, axis=1))))
        margin = float(margin)
        if not (np.isfinite(margin) and margin > 0):
            raise ValueError(f"margin: expected a positive length, got {margin!r}")
        edge = _mean_edge(p0, faces)
        if not edge > 0:
            edge = margin / 8.0

        # centres: the helices sampled, fewer samples on short paths
        path = flow.positions(np.linspace(0.0, 1.0, samples))  # (samples, n, 3)
        length = np.linalg.norm(np.diff(path, axis=0), axis=2).sum(axis=0)
        count = np.clip(1 + np.ceil(length / (0.5 * edge)), 1 + (length > 0), samples).astype(int)  # a moving point: 2 at least (samples allowing)
        centres, ctw = [], []
        for m in np.unique(count):
            sel = np.flatnonzero(count == m)
            idx = np.unique(np.round(np.linspace(0, samples - 1, m)).astype(int))
            centres.append(path[idx][:, sel].reshape(-1, 3))
            ctw.append(np.broadcast_to(twists[sel], (len(idx),) + twists[sel].shape).reshape(-1, 6))
        centres, ctw = np.concatenate(centres), np.concatenate(ctw)

        # the field grid
        h = np.broadcast_to(np.asarray(0.5 * edge if spacing is None else spacing, dtype=np.float64), (3,)).copy()
        if not np.all(np.isfinite(h) & (h > 0)):
            raise ValueError(f"spacing: expected positive lengths, got {spacing!r}")
        lo_box = centres.min(axis=0) - 2.0 * margin
        hi_box = centres.max(axis=0) + 2.0 * margin
        while True:
            lo = lo_box - 2.0 * h
            n = np.ceil((hi_box + 2.0 * h - lo) / h) + 1  # in floats: a huge margin must not wrap the integers
            if not (np.all(np.isfinite(n)) and np.all(np.isfinite(lo))):
                raise ValueError(f"margin {margin!r}: the field grid's extent is not finite")
            with np.errstate(over="ignore"):
                count = float(np.prod(n))
            if count <= max_nodes:
                shape = n.astype(np.int64)
                break
            h = h * max(1.01, min(1e100, count / max_nodes) ** (1.0 / 3.0))
        if lever is None:
            lever = (LEVER_NEAR * edge, LEVER_DECAY * margin)
        elif np.isscalar(lever):
            lever = (float(lever), 0.0)
        lever = (float(lever[0]), float(lever[1]))
        if not (lever[0] >= 0 and np.isfinite(lever[1]) and lever[1] >= 0):
            raise ValueError(f"lever: expected (r0 >= 0, r1 >= 0), got {lever!r}")
        self = cls(flow, twists, centres, ctw, far, far_twist, margin, lo, h, np.zeros((0, 0, 0, 6)), k, lever)
        self._nodes = self._node_twists(tuple(int(s) for s in shape))
        return self

    def _twists_at(self, points: np.ndarray, *, radius: bool = False):
        """The fused twists at world points ``(m, 3)`` (and the neighbourhood radius ``d_{k+1}``)."""
        kk = min(self._k + 1, len(self._centres))
        out = np.empty((len(points), 6))
        rad = np.empty(len(points))
        for s in range(0, len(points), _CHUNK):
            p = points[s : s + _CHUNK]
            # beyond 2 margins of every centre the field is the far field: the search stops there
            d, i = self._tree.query(p, k=kk, workers=-1, distance_upper_bound=2.0 * self.margin)
            d, i = d.reshape(len(p), kk), i.reshape(len(p), kk)
            near = np.isfinite(d[:, 0])
            redo = near & ~np.isfinite(d[:, -1])  # near, but the (k+1)-th centre is further
            if redo.any():
                d2, i2 = self._tree.query(p[redo], k=kk, workers=-1)
                d[redo], i[redo] = d2.reshape(-1, kk), i2.reshape(-1, kk)
            dev = np.zeros((len(p), 6))  # the fused deviation from the far twist
            r0, r1 = self.lever
            if kk == 1 and near.any():
                lam = _k.damping(d[near, :1], r0, r1)
                dev[near] = lam * self._dev[i[near, 0]]
                dev[near, 3:] += (1.0 - lam) * self._shift[i[near, 0]]
            elif near.any():
                _k.blend_damped(np.ascontiguousarray(d[near]), np.ascontiguousarray(i[near], dtype=np.int64),
                                self._dev, self._shift, r0, r1, dev_near := np.empty((int(near.sum()), 6)))
                dev[near] = dev_near
            x = np.clip((d[:, 0] - self.margin) / self.margin, 0.0, 1.0)  # 1 where d is inf
            beta = (x * x * (3.0 - 2.0 * x))[:, None]
            out[s : s + _CHUNK] = self._far_twist + (1.0 - beta) * dev
            rad[s : s + _CHUNK] = d[:, -1]
        return (out, rad) if radius else out

    def _node_twists(self, shape) -> np.ndarray:
        """The field's twists at every node: exact on the coarsest level of strides ``8, 4, 2, 1`` and, on
        each finer one, in the cells near the centres or where the field bends; interpolated elsewhere.
        """
        shape = tuple(int(n) for n in shape)
        strides = [s for s in (8, 4, 2) if min(shape) >= 2 * s + 1] + [1]

        def level_index(s):  # fine indices of a level's nodes along each axis (the last clamped to n - 1)
            return [np.minimum(np.arange((n - 1 + s - 1) // s + 1) * s, n - 1) for n in shape]

        s = strides[0]
        pos = level_index(s)
        idx = np.stack(np.meshgrid(*pos, indexing="ij"), axis=-1).reshape(-1, 3)
        tw, rad = self._twists_at(self.origin + idx * self.spacing, radius=True)
        tw, rad = tw.reshape(tuple(len(p) for p in pos) + (6,)), rad.reshape(tuple(len(p) for p in pos))
        h = float(self.spacing.min())
        speed = None
        for child in strides[1:]:
            cpos = level_index(child)
            near = rad < _EXACT_WITHIN * s * h
            cshape = tuple(max(1, len(p) - 1) for p in pos)
            y = self.origin + np.stack(np.meshgrid(*pos, indexing="ij"), axis=-1) * self.spacing
            if speed is None:
                speed = float(np.linalg.norm(np.cross(tw[..., :3], y) + tw[..., 3:], axis=-1).max())
            # and nodes where the field bends on this level's scale (neighbour sets of opposite sides meet)
            bumpy = np.zeros(rad.shape, dtype=bool)
            for axis in range(3):
                if tw.shape[axis] < 3:
                    continue
                mid = tuple(slice(1, -1) if a == axis else slice(None) for a in range(3))
                d2 = np.diff(tw, n=2, axis=axis)
                u2 = np.cross(d2[..., :3], y[mid]) + d2[..., 3:]
                bumpy[mid] |= np.linalg.norm(u2, axis=-1) > _VARIATION * speed
            near |= bumpy
            cell = np.zeros(cshape, dtype=bool)
            for corner in np.ndindex(2, 2, 2):
                cell |= near[tuple(slice(c, c + cshape[a]) for a, c in enumerate(corner))]
            stacked = np.concatenate([tw, np.where(np.isfinite(rad), rad, 1e300)[..., None]], axis=-1)
            up = _interpolate_levels(stacked, pos, cpos)
            tw, rad = up[..., :6], up[..., 6]
            # the parent cell of each child node
            owner = [np.clip(np.searchsorted(p, c, side="right") - 1, 0, max(0, len(p) - 2)) for p, c in zip(pos, cpos)]
            flag = cell[np.ix_(*owner)]
            sel = np.argwhere(flag)
            if len(sel):
                fine = np.stack([cpos[a][sel[:, a]] for a in range(3)], axis=1)
                t_exact, r_exact = self._twists_at(self.origin + fine * self.spacing, radius=True)
                tw[flag], rad[flag] = t_exact, r_exact
            pos, s = cpos, child
        return np.ascontiguousarray(tw)

    # -- the field --------------------------------------------------------------------------------
    @property
    def shape(self) -> tuple[int, int, int]:
        """The number of nodes of the field grid along each axis."""
        return tuple(int(n) for n in self._nodes.shape[:3])

    @property
    def centres(self) -> np.ndarray:
        """The centres (sampled helices), shape (c, 3)."""
        return self._centres.copy()

    def velocity(self, y) -> np.ndarray:
        """The stationary velocity field at world points, evaluated exactly (not through the grid).

        Parameters
        ----------
        y : array_like, shape (m, 3)
            World points.

        Returns
        -------
        ndarray, shape (m, 3)

        Examples
        --------
        >>> import numpy as np
        >>> from rotflow import shapes
        >>> p0, faces = shapes.icosphere(1)
        >>> w = Warp.between(p0, p0 + [0.0, 0.0, 2.0], faces=faces, max_nodes=16**3)
        >>> (w.velocity([[0.0, 0.0, 0.0], [100.0, 0.0, 0.0]]).round(12) + 0.0).tolist()  # the shift inside, still far away
        [[0.0, 0.0, 2.0], [0.0, 0.0, 0.0]]
        """
        p = np.asarray(y, dtype=np.float64).reshape(-1, 3)
        tw = self._twists_at(p)
        return np.cross(tw[:, :3], p) + tw[:, 3:]

    def grid(self, t: float) -> FieldGrid:
        """``phi_t`` sampled on the field grid (negative ``t``: the inverse ``phi_{|t|}^-1``).

        Parameters
        ----------
        t : float
            The time.

        Returns
        -------
        FieldGrid
            Displacements at the nodes; ``far`` the far field's closed form ``exp(t xi_far)``.

        Examples
        --------
        >>> import numpy as np
        >>> from rotflow import shapes
        >>> p0, faces = shapes.icosphere(1)
        >>> w = Warp.between(p0, p0 + [1.0, 0.0, 0.0], faces=faces, far="rigid", max_nodes=16**3)
        >>> g = w.grid(-0.5)
        >>> bool(np.allclose(g.values, [-0.5, 0.0, 0.0])), (g.far[:3, 3].round(12) + 0.0).tolist()
        (True, [-0.5, 0.0, 0.0])
        """
        t = float(t)
        if self._cache is not None and self._cache[0] == t:
            return self._cache[1]
        g = exponential(self.origin, self.spacing, self._nodes, self._far_twist, t)
        self._cache = (t, g)
        return g

    def inverse_grids(self, times) -> Iterator[tuple[float, FieldGrid]]:
        """The backward maps ``phi_t^-1 = phi_{-t}`` at each time, in order, one grid in memory at a time.

        For evenly spaced times each next one is one composition with the step, ``psi_{t + dt} = psi_dt o psi_t``;
        otherwise each by scaling and squaring.

        Parameters
        ----------
        times : sequence of float
            The times.

        Yields
        ------
        t : float
        grid : FieldGrid
            ``phi_t^-1``.

        Examples
        --------
        >>> import numpy as np
        >>> from rotflow import shapes
        >>> p0, faces = shapes.icosphere(1)
        >>> w = Warp.between(p0, p0 + [1.0, 0.0, 0.0], faces=faces, far="rigid", max_nodes=16**3)
        >>> [(t, round(float(g.values[..., 0].mean()), 9)) for t, g in w.inverse_grids([0.0, 0.5, 1.0])]
        [(0.0, 0.0), (0.5, -0.5), (1.0, -1.0)]
        """
        ts = [float(t) for t in np.asarray(times, dtype=np.float64).reshape(-1)]
        if not ts:
            return
        steps = np.diff(ts)
        scale = max(1.0, max(abs(t) for t in ts))
        uniform = len(ts) > 2 and np.all(np.abs(steps - steps[0]) <= 1e-9 * scale)
        if not uniform:
            for t in ts:
                yield t, exponential(self.origin, self.spacing, self._nodes, self._far_twist, -t)
            return
        dt = float(steps[0])
        step = exponential(self.origin, self.spacing, self._nodes, self._far_twist, -dt)
        psi = exponential(self.origin, self.spacing, self._nodes, self._far_twist, -ts[0])
        yield ts[0], psi
        for t in ts[1:]:
            psi = compose(step, psi)._replace(far=far_matrix(self._far_twist, -t))
            yield t, psi

    def map_points(self, points, t: float) -> np.ndarray:
        """``phi_t`` at world points, through the grid (trilinear inside, closed form outside).

        Parameters
        ----------
        points : array_like, shape (m, 3)
            World points.
        t : float
            The time.

        Returns
        -------
        ndarray, shape (m, 3)

        Examples
        --------
        >>> import numpy as np
        >>> from rotflow import shapes
        >>> p0, faces = shapes.icosphere(1)
        >>> w = Warp.between(p0, p0, faces=faces, max_nodes=16**3)
        >>> bool(np.array_equal(w.map_points(p0, 0.7), p0))
        True
        """
        return evaluate(self.grid(t), np.asarray(points, dtype=np.float64))

    def residual(self, t: float) -> np.ndarray:
        """``|phi_t(S0_i) - S[t]_i|`` per vertex, S[t] the rotational flow (no prealignment).

        Parameters
        ----------
        t : float
            The time.

        Returns
        -------
        ndarray, shape (n,)

        Examples
        --------
        >>> import numpy as np
        >>> from rotflow import shapes
        >>> p0, faces = shapes.icosphere(1)
        >>> w = Warp.between(p0, p0 + [0.3, 0.0, 0.0], faces=faces, margin=1.0, max_nodes=20**3)
        >>> bool(w.residual(1.0).max() < 1e-6)  # a translation blended into a still far field one radius away
        True
        """
        p0 = self.flow.positions(0.0)
        return np.linalg.norm(self.map_points(p0, t) - self.flow.positions(float(t)), axis=1)

    def __repr__(self) -> str:
        return (f"Warp({self.flow.n_vertices} vertices, {len(self._centres)} centres, grid {self.shape} "
                f"spacing {np.round(self.spacing, 6).tolist()}, far={self.far!r}, margin={self.margin:.6g})")


def _interpolate_levels(a: np.ndarray, pos, cpos) -> np.ndarray:
    """Trilinear interpolation of ``a`` from nodes at fine indices ``pos`` (per axis) to ``cpos``."""
    for axis in range(3):
        p = pos[axis].astype(np.float64)
        c = cpos[axis].astype(np.float64)
        if len(p) == 1:
            a = np.take(a, np.zeros(len(c), dtype=np.intp), axis=axis)
            continue
        lo = np.clip(np.searchsorted(p, c, side="right") - 1, 0, len(p) - 2)
        w = ((c - p[lo]) / (p[lo + 1] - p[lo])).reshape((-1,) + (1,) * (a.ndim - axis - 1))
        a = np.take(a, lo, axis=axis) * (1 - w) + np.take(a, lo + 1, axis=axis) * w
    return a
