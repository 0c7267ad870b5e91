"""Interpolating medial models (paper section 2.3), and the straight-line baseline (docs/medial.md).

:class:`MedialFlow`: hubs on the 3D rotational flow with the medial frames, lengths geometric, spoke
directions geodesic in frame coordinates (eq. 11-14); :class:`MedialStraightFlow`: hubs on straight
lines, spokes slerped in world coordinates, lengths geometric (the Fletcher-style baseline).
"""

from __future__ import annotations

import numpy as np

from ..flow import RotationalFlow, StraightFlow
from .._times import times_of, which_end
from ..flow import turning_rule
from ..so3 import rotate_about_axis
from ..tolerances import TOL
from .boundary import boundary_mesh, boundary_points, smooth_boundary
from .frames import medial_frames
from .model import MedialModel

__all__ = ["MedialFlow", "MedialStraightFlow"]


def lattice_edges(model: MedialModel) -> np.ndarray:
    """Neighbouring atoms ``(e, 2)`` along u and v (cyclic across lines in the radial layout)."""
    a, b = model.grid
    i, j = np.meshgrid(np.arange(a), np.arange(b), indexing="ij")
    edges = [np.stack([model.index(i[:, :-1], j[:, :-1]), model.index(i[:, 1:], j[:, 1:])], -1).reshape(-1, 2)]
    if model.layout == "radial":
        edges.append(np.stack([model.index(i, j), model.index((i + 1) % a, j)], -1).reshape(-1, 2))
    else:
        edges.append(np.stack([model.index(i[:-1], j[:-1]), model.index(i[1:], j[1:])], -1).reshape(-1, 2))
    return np.concatenate(edges)


def vector_geodesic(u0: np.ndarray, u1: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Axis ``b`` (eq. 12, normalised) and angle ``phi`` (eq. 11, by atan2) from unit u0 to unit u1; where
    the two are parallel (:attr:`Tolerances.near_parallel`) the axis is any unit vector perpendicular to u0,
    every one a geodesic for an angle of 0 or pi.
    """
    cross = np.cross(u0, u1)
    s = np.linalg.norm(cross, axis=-1)
    c = np.sum(u0 * u1, axis=-1)
    angle = np.arctan2(s, c)
    axis = np.empty_like(cross)
    ok = s > TOL.near_parallel
    axis[ok] = cross[ok] / s[ok, None]
    if (~ok).any():
        other = np.eye(3)[np.argmin(np.abs(u0[~ok]), axis=1)]
        perp = np.cross(u0[~ok], other)
        axis[~ok] = perp / np.linalg.norm(perp, axis=1, keepdims=True)
    return axis, angle


def _geometric(l0, l1, t):
    return np.exp((1.0 - t) * np.log(l0) + t * np.log(l1))


class _MedialBase:
    def __init__(self, model0: MedialModel, model1: MedialModel):
        diff = model0.same_structure(model1)
        if diff is not None:
            raise ValueError(f"the two medial models do not correspond: {diff}")
        self.model0 = model0
        self.model1 = model1.in_crest_order_of(model0)
        self._ca = self.model0.crest_atoms

    def _lengths(self, t):
        m0, m1 = self.model0, self.model1
        return (_geometric(m0.up_lengths, m1.up_lengths, t), _geometric(m0.down_lengths, m1.down_lengths, t),
                _geometric(m0.crest_lengths, m1.crest_lengths, t))

    @property
    def dim(self) -> int:
        """Spatial dimension: 3."""
        return 3

    def model(self, t: float) -> MedialModel:
        """The interpolated model at time ``t`` (exactly model0 at 0 and model1 at 1).

        Parameters
        ----------
        t : float
            The time (others than [0, 1] extrapolate).

        Returns
        -------
        MedialModel

        Examples
        --------
        >>> from rotflow.medial import MedialFlow, bend_model, ellipsoid_model
        >>> a = ellipsoid_model(3, 5)
        >>> flow = MedialFlow(a, bend_model(a, 0.4))
        >>> bool((flow.model(1.0).hubs == flow.model1.hubs).all())
        True
        """
        t = float(t)
        end = which_end(t)
        if end is not None:
            return (self.model0, self.model1)[end].copy()
        return self._model(t)

    def models(self, times) -> list:
        """The interpolated models at each of ``times``.

        Parameters
        ----------
        times : array_like, shape (T,)
            The times.

        Returns
        -------
        list of MedialModel

        Examples
        --------
        >>> from rotflow.medial import MedialFlow, bend_model, ellipsoid_model
        >>> a = ellipsoid_model(3, 5)
        >>> len(MedialFlow(a, bend_model(a, 0.4)).models([0.0, 0.5, 1.0]))
        3
        """
        return [self.model(t) for t in times_of(times).flat]

    def boundary(self, t) -> np.ndarray:
        """Implied boundary points (up ends, down ends, crest ends) at ``t``.

        Parameters
        ----------
        t : float or array_like, shape (T,)
            Times.

        Returns
        -------
        ndarray, shape (p, 3) for a float, (T, p, 3) for an array

        Examples
        --------
        >>> from rotflow.medial import MedialFlow, bend_model, ellipsoid_model
        >>> a = ellipsoid_model(3, 5)
        >>> MedialFlow(a, bend_model(a, 0.4)).boundary([0.0, 0.5]).shape  # 15 up, 15 down, 12 crest ends
        (2, 42, 3)
        """
        times = times_of(t)
        return times.shaped(np.stack([boundary_points(self.model(x)) for x in times.flat]))

    def positions(self, t):
        """Hub positions (for the shape metrics of :mod:`rotflow.metrics`).

        Parameters
        ----------
        t : float or array_like, shape (T,)
            Times.

        Returns
        -------
        ndarray, shape (n_atoms, 3) or (T, n_atoms, 3)

        Examples
        --------
        >>> from rotflow.medial import MedialFlow, bend_model, ellipsoid_model
        >>> a = ellipsoid_model(3, 5)
        >>> MedialFlow(a, bend_model(a, 0.4)).positions([0.0, 1.0]).shape
        (2, 15, 3)
        """
        return self.hub_flow.positions(t)

    def frames(self, t):
        """Hub frames (the medial frames of :func:`~rotflow.medial.frames.medial_frames`, interpolated).

        Parameters
        ----------
        t : float or array_like, shape (T,)
            Times.

        Returns
        -------
        ndarray, shape (n_atoms, 3, 3) or (T, n_atoms, 3, 3)

        Examples
        --------
        >>> from rotflow.medial import MedialFlow, bend_model, ellipsoid_model
        >>> a = ellipsoid_model(3, 5)
        >>> MedialFlow(a, bend_model(a, 0.4)).frames(0.5).shape
        (15, 3, 3)
        """
        return self.hub_flow.frames(t)


class MedialFlow(_MedialBase):
    """Rotational-flow interpolation of two medial models of one structure (section 2.3).

    Parameters
    ----------
    model0, model1 : MedialModel
        Same layout, grid and crest atoms (the crest order may differ; it is matched by atom).
    axis_sign : {"auto", "consistent", "canonical"}
        Turning direction of the hubs near a half turn (see :mod:`rotflow.turning`); "auto" (the
        default) is "consistent" over the lattice's edges.

    Examples
    --------
    >>> import numpy as np
    >>> from rotflow.medial import ellipsoid_model, bend_model
    >>> a = ellipsoid_model(3, 7)
    >>> flow = MedialFlow(a, bend_model(a, 0.3))
    >>> m = flow.model(0.5)
    >>> e1 = flow.frames(0.5)[:, :, 0]
    >>> d = m.up_dirs - m.down_dirs
    >>> bool(np.abs(np.cross(d, e1)).max() < 1e-12)  # U+1 - U-1 stays along e1
    True
    """

    def __init__(self, model0: MedialModel, model1: MedialModel, *, axis_sign: str = "auto"):
        super().__init__(model0, model1)
        m0, m1 = self.model0, self.model1
        e0, e1 = medial_frames(m0), medial_frames(m1)
        edges = lattice_edges(m0)
        axis_sign = turning_rule(axis_sign, edges)
        self.hub_flow = RotationalFlow(m0.hubs, e0, m1.hubs, e1, axis_sign=axis_sign, edges=edges)
        local = lambda e, v: np.einsum("nji,nj->ni", e, v)  # noqa: E731  E^T v: frame coordinates
        self._spokes = {}
        for key, a0, a1, ea, eb in (
            ("up", m0.up_dirs, m1.up_dirs, e0, e1),
            ("down", m0.down_dirs, m1.down_dirs, e0, e1),
            ("crest", m0.crest_dirs, m1.crest_dirs, e0[self._ca], e1[self._ca]),
        ):
            u0, u1 = local(ea, a0), local(eb, a1)
            axis, angle = vector_geodesic(u0, u1)
            self._spokes[key] = (u0, axis, angle)
        self._offset0 = local(e0[self._ca], m0.crest_bases - m0.hubs[self._ca])
        self._offset1 = local(e1[self._ca], m1.crest_bases - m1.hubs[self._ca])

    def _model(self, t: float) -> MedialModel:
        hubs = self.hub_flow.positions(t)
        frames = self.hub_flow.frames(t)
        dirs = {}
        for key, (u0, axis, angle) in self._spokes.items():
            e = frames if key != "crest" else frames[self._ca]
            dirs[key] = np.einsum("nij,nj->ni", e, rotate_about_axis(axis, t * angle, u0))
        up_l, down_l, crest_l = self._lengths(t)
        offset = (1.0 - t) * self._offset0 + t * self._offset1
        bases = hubs[self._ca] + np.einsum("nij,nj->ni", frames[self._ca], offset)
        return self.model0.copy(hubs=hubs, up_dirs=dirs["up"], down_dirs=dirs["down"], crest_dirs=dirs["crest"],
                                up_lengths=up_l, down_lengths=down_l, crest_lengths=crest_l, crest_bases=bases)


class MedialStraightFlow(_MedialBase):
    """The baseline: hubs on straight lines, spokes slerped in world coordinates, lengths geometric.

    Parameters
    ----------
    model0, model1 : MedialModel
        Same layout, grid and crest atoms (the crest order may differ; it is matched by atom).

    Examples
    --------
    >>> import numpy as np
    >>> from rotflow.medial import ellipsoid_model, bend_model
    >>> a = ellipsoid_model(3, 5)
    >>> b = bend_model(a, 0.4)
    >>> flow = MedialStraightFlow(a, b)
    >>> bool(np.allclose(flow.model(0.5).hubs, 0.5 * (a.hubs + b.hubs)))
    True
    """

    def __init__(self, model0: MedialModel, model1: MedialModel):
        super().__init__(model0, model1)
        m0, m1 = self.model0, self.model1
        e0, e1 = medial_frames(m0), medial_frames(m1)
        self.hub_flow = StraightFlow(m0.hubs, e0, m1.hubs, e1)
        self._spokes = {key: (a0,) + vector_geodesic(a0, a1) for key, a0, a1 in (
            ("up", m0.up_dirs, m1.up_dirs), ("down", m0.down_dirs, m1.down_dirs), ("crest", m0.crest_dirs, m1.crest_dirs))}

    def _model(self, t: float) -> MedialModel:
        dirs = {k: rotate_about_axis(axis, t * angle, u0) for k, (u0, axis, angle) in self._spokes.items()}
        up_l, down_l, crest_l = self._lengths(t)
        m0, m1 = self.model0, self.model1
        return m0.copy(hubs=(1 - t) * m0.hubs + t * m1.hubs, up_dirs=dirs["up"], down_dirs=dirs["down"],
                       crest_dirs=dirs["crest"], up_lengths=up_l, down_lengths=down_l, crest_lengths=crest_l,
                       crest_bases=(1 - t) * m0.crest_bases + t * m1.crest_bases)


class BoundaryFlow:
    """The implied boundary of a medial flow as a flow of points: ``positions(t)`` the spoke ends
    (:func:`~rotflow.medial.boundary.boundary_points`), ``frames(t)`` each end's atom frame, so that
    :mod:`rotflow.metrics` (FA, volume, folds), pictures and the viewer apply.
    """

    def __init__(self, medial_flow):
        self.medial = medial_flow
        m = medial_flow.model0
        self.atom_of_vertex = np.concatenate([np.arange(m.n_atoms), np.arange(m.n_atoms), m.crest_atoms])

    @property
    def dim(self) -> int:
        """Spatial dimension: 3."""
        return 3

    def positions(self, t):
        """The implied boundary points at ``t`` (:meth:`MedialFlow.boundary`)."""
        return self.medial.boundary(t)

    def frames(self, t):
        """The frame of each boundary point's atom at ``t``."""
        f = self.medial.frames(t)
        return f[..., self.atom_of_vertex, :, :]


def medial_flows(m0, m1, methods=("rotational", "straight")) -> dict:
    """The flows between two medial models, one per method.

    Parameters
    ----------
    m0, m1 : MedialModel
        S[0] and S[1], same layout.
    methods : sequence of {"rotational", "straight"}
        ``"rotational"`` is :class:`~rotflow.medial.flow.MedialFlow` (section 2.3), ``"straight"``
        :class:`~rotflow.medial.flow.MedialStraightFlow` (hubs on straight lines).

    Returns
    -------
    dict of str -> flow

    Examples
    --------
    >>> from rotflow.medial import bend_model, ellipsoid_model
    >>> a = ellipsoid_model(3, 5)
    >>> flows = medial_flows(a, bend_model(a, 0.3))
    >>> sorted(flows)
    ['rotational', 'straight']
    """
    cls = {"rotational": MedialFlow, "straight": MedialStraightFlow}
    return {m: cls[m](m0, m1) for m in methods}


def smooth_paths(flows: dict, times, iterations: int = 2):
    """Smooth boundary points over ``times`` per method, and the shared faces.

    Parameters
    ----------
    flows : dict of str -> flow
        Medial flows (see :func:`medial_flows`).
    times : array_like
        Times in [0, 1].
    iterations : int
        Subdivision steps of the implied boundary.

    Returns
    -------
    paths : dict of str -> ndarray, shape (T, n, 3)
    faces : ndarray of int, shape (m, 3)

    Examples
    --------
    >>> from rotflow.medial import bend_model, ellipsoid_model
    >>> a = ellipsoid_model(3, 5)
    >>> paths, faces = smooth_paths(medial_flows(a, bend_model(a, 0.3)), [0.0, 1.0], iterations=1)
    >>> paths["rotational"].shape[:1], faces.shape[1]
    ((2,), 3)
    """
    first = next(iter(flows.values()))
    _, coarse = boundary_mesh(first.model0)
    paths = {}
    for name, flow in flows.items():
        seq = [smooth_boundary(flow.model(float(t)), iterations, faces=coarse) for t in np.atleast_1d(times)]
        paths[name] = np.stack([v for v, _ in seq])
    return paths, seq[-1][1]
