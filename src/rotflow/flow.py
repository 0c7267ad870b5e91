"""Rotational flows (Levy, Foskey & Pizer) and the straight-line baseline.

Each oriented point ``(x0, E0)`` moves to ``(x1, E1)``; its frame turns along the SO(d) geodesic
``E_t = R_{t angle} E0`` with ``R = E1 E0^T``, and its position along a circular arc (2D) or a helix
(3D), evaluated in the half-angle form of docs/method.md that never forms the centre. Frames are
columns, right-handed; 2D angles in (-pi, pi], 3D angles in [0, pi] about a unit axis.
"""

from __future__ import annotations

import numpy as np

from . import _kernels, so2, so3
from ._checks import as_frames, as_points, check_frames, frame_array, same_shape
from ._times import Times, check_chunk, pin_ends, times_of
from .tolerances import TOL
from .turning import consistent_turning

__all__ = ["RotationalFlow", "StraightFlow", "AXIS_SIGNS"]

#: Turning rules near a half turn; "auto" is "consistent" where neighbour edges are given, else "canonical".
AXIS_SIGNS = ("auto", "canonical", "consistent")


def turning_rule(axis_sign: str, edges) -> str:
    """Resolve ``axis_sign`` ("auto" is "consistent" with edges, "canonical" without) and check it."""
    if axis_sign not in AXIS_SIGNS:
        raise ValueError(f"axis_sign: expected one of {AXIS_SIGNS}, got {axis_sign!r}")
    if axis_sign == "auto":
        return "canonical" if edges is None else "consistent"
    if axis_sign == "consistent" and edges is None:
        raise ValueError("axis_sign='consistent' needs edges (mesh, polyline or k-nearest-neighbour edges)")
    return axis_sign


class _GeodesicFrames:
    """What both flows share: inputs checked in one order (points, frames, logarithm, turning), geodesic frames, exact ends."""

    def __init__(self, points0, frames0, points1, frames1, *, project: bool = False, axis_sign: str = "auto", edges=None,
                 copy: bool = True) -> None:
        # checked in order: points, turning rule, frame shapes, then (with the logarithm) frame values
        p0 = as_points("points0", points0)
        d = p0.shape[-1]
        p1 = as_points("points1", points1, dim=d)
        same_shape("points0", p0, "points1", p1)
        batch = p0.shape[:-1]
        n = int(np.prod(batch, dtype=np.int64))
        rule = turning_rule(axis_sign, edges)
        if project:
            e0 = as_frames("frames0", frames0, batch, d, project=True)
            e1 = as_frames("frames1", frames1, batch, d, project=True)
        else:
            e0, e1 = frame_array("frames0", frames0, batch, d), frame_array("frames1", frames1, batch, d)
        # one pass: the logarithm, both frames' figures, the flow's copies (of one frame0 where one is broadcast)
        one = n > 1 and not any(e0.strides[:-2])
        log = _kernels.relative_log(e0.reshape(n, d, d)[:1] if one else e0.reshape(n, d, d), e1.reshape(n, d, d), TOL)
        check_frames("frames0", log.err[0], log.det[0], batch, d)
        check_frames("frames1", log.err[1], log.det[1], batch, d)
        angle, axis = log.angle, log.axis
        if rule == "consistent":
            edges = np.asarray(edges, dtype=np.int64).reshape(-1, 2)
            if edges.size and (edges.min() < 0 or edges.max() >= n):
                raise ValueError(f"edges: vertex indices must lie in [0, {n})")
            angle, axis = consistent_turning(angle, edges, axis)
        self._batch, self._dim = batch, d
        keep = np.array if copy else np.ascontiguousarray
        self._p0, self._p1 = keep(p0.reshape(n, d)), keep(p1.reshape(n, d))
        self._e0, self._e1 = log.frames0[0] if one else log.frames0, log.frames1
        self._angle, self._axis = angle, axis

    # -- properties -------------------------------------------------------------------------------
    @property
    def dim(self) -> int:
        """Spatial dimension d (2 or 3)."""
        return self._dim

    @property
    def angles(self) -> np.ndarray:
        """Rotation angle per vertex, shape ``batch``: 2D in (-pi, pi], 3D in [0, pi] (past pi where ``axis_sign="consistent"`` flipped it)."""
        return self._angle.reshape(self._batch).copy()

    @property
    def axes(self) -> np.ndarray:
        """Unit rotation axes, shape ``batch + (3,)``; ``(0, 0, 1)`` in 2D and where the angle is 0."""
        if self._axis is None:
            return np.broadcast_to(np.array([0.0, 0.0, 1.0]), self._batch + (3,)).copy()
        return self._axis.reshape(self._batch + (3,)).copy()

    @property
    def relative_rotations(self) -> np.ndarray:
        """``E1 E0^T`` per vertex, shape ``batch + (d, d)``."""
        return (self._e1 @ np.swapaxes(self._e0, -1, -2)).reshape(self._batch + (self._dim, self._dim))

    @property
    def n_vertices(self) -> int:
        """Number of oriented points."""
        return len(self._p0)

    # -- evaluation -------------------------------------------------------------------------------
    def _shaped(self, times: Times, out: np.ndarray, tail: tuple[int, ...]) -> np.ndarray:
        """Reshape a flat ``(T, n, ...)`` result to the times' and the batch's shape."""
        return times.shaped(out.reshape((len(times.flat),) + self._batch + tail))

    def frames(self, t) -> np.ndarray:
        """Frames on the SO(d) geodesic, ``E_t = R_{t angle} E0``; exact at 0 and 1.

        Parameters
        ----------
        t : float or array_like, shape (T,)

        Examples
        --------
        >>> import numpy as np
        >>> from rotflow import RotationalFlow, so2
        >>> flow = RotationalFlow([[1.0, 0.0]], np.eye(2), [[0.0, 1.0]], so2.matrix_from_angle(np.pi / 2))
        >>> float(so2.angle_from_matrix(flow.frames(0.5)[0]))  # half of the quarter turn
        0.7853981633974483
        """
        times = times_of(t)
        a = times.flat[:, None] * self._angle  # (T, n)
        rot = so2.matrix_from_angle(a) if self._dim == 2 else so3.matrix_from_axis_angle(self._axis, a)
        out = times.pin(rot @ self._e0, self._e0, self._e1)
        return self._shaped(times, out, (self._dim, self._dim))

    def positions(self, t, dtype=None, out=None) -> np.ndarray:
        """Positions at times ``t``; points0 and points1 exactly at 0 and 1, extrapolation outside [0, 1].

        Parameters
        ----------
        t : float or array_like, shape (T,)
            Evenly spaced times are evaluated incrementally.
        dtype : numpy dtype, optional
            ``np.float32`` rounds the float64 result once.
        out : ndarray, optional
            C-contiguous float64 array of the result's shape to write into.

        Examples
        --------
        >>> import numpy as np
        >>> from rotflow import RotationalFlow, so2
        >>> flow = RotationalFlow([[1.0, 0.0]], np.eye(2), [[-1.0, 0.0]], so2.matrix_from_angle(np.pi))
        >>> flow.positions([0.0, 0.5, 1.0]).round(12).tolist()  # a half circle about the origin
        [[[1.0, 0.0]], [[0.0, 1.0]], [[-1.0, 0.0]]]
        """
        times = times_of(t)
        if out is not None:
            expected = (len(times.flat),) + self._batch + (self._dim,)
            expected = expected[1:] if times.scalar else expected
            if out.shape != expected or out.dtype != np.float64 or not out.flags.c_contiguous or not out.flags.writeable:
                got = "a read-only array" if not out.flags.writeable else (
                    "a non-contiguous array" if not out.flags.c_contiguous else f"{out.dtype} {out.shape}")
                raise ValueError(f"out: expected a C-contiguous, writeable float64 array of shape {expected}, got {got}")
            out = out.reshape((len(times.flat),) + self._p0.shape)
        res = self._shaped(times, self._evaluate(times.flat, times.step, out), (self._dim,))
        return res if dtype is None or np.dtype(dtype) == np.float64 else res.astype(dtype)

    def iter_positions(self, times, chunk: int = _kernels.RESEED):
        """Yield ``positions(t)`` per time, bit-identical, with at most ``chunk`` frames in memory.

        Parameters
        ----------
        times : array_like, shape (T,)
        chunk : int
            Times evaluated together (a multiple of ``RESEED``); a yielded array is valid until the next.

        Examples
        --------
        >>> import numpy as np
        >>> from rotflow import RotationalFlow, so2
        >>> flow = RotationalFlow([[1.0, 0.0]], np.eye(2), [[0.0, 1.0]], so2.matrix_from_angle(np.pi / 2))
        >>> times = np.linspace(0, 1, 40)
        >>> all(np.array_equal(x, y) for x, y in zip(flow.iter_positions(times), flow.positions(times)))
        True
        """
        tt = times_of(times)
        chunk = check_chunk(chunk)
        chunk = max(_kernels.RESEED, chunk - chunk % _kernels.RESEED)
        buf = np.empty((min(chunk, len(tt.flat)),) + self._p0.shape)
        for k0 in range(0, len(tt.flat), chunk):
            block = tt.flat[k0:k0 + chunk]
            for x in self._evaluate(block, tt.step, buf[: len(block)]):
                yield x.reshape(self._batch + (self._dim,))

    def velocities(self, t) -> np.ndarray:
        """Time derivative of :meth:`positions` in closed form; constant length along each arc or helix.

        Parameters
        ----------
        t : float or array_like, shape (T,)

        Examples
        --------
        >>> import numpy as np
        >>> from rotflow import RotationalFlow, so2
        >>> flow = RotationalFlow([[1.0, 0.0]], np.eye(2), [[-1.0, 0.0]], so2.matrix_from_angle(np.pi))
        >>> (flow.velocities([0.0, 0.5]).round(6) + 0.0).tolist()  # pi times the unit tangent
        [[[0.0, 3.141593]], [[-3.141593, 0.0]]]
        """
        times = times_of(t)
        out = self._rates(times.flat, np.empty((len(times.flat),) + self._p0.shape))
        return self._shaped(times, out, (self._dim,))

    def _evaluate(self, flat: np.ndarray, step, out=None) -> np.ndarray:
        """Positions ``(T, n, d)`` at ``flat`` (``step``: their even spacing or None), ends pinned."""
        raise NotImplementedError  # pragma: no cover - abstract

    def _rates(self, flat: np.ndarray, out: np.ndarray) -> np.ndarray:
        """Velocities ``(T, n, d)`` at ``flat``, written into ``out``."""
        raise NotImplementedError  # pragma: no cover - abstract

    def __call__(self, t) -> tuple[np.ndarray, np.ndarray]:
        """``(positions(t), frames(t))``: the paper's ``f(t)``."""
        return self.positions(t), self.frames(t)

    def __repr__(self) -> str:
        return f"{type(self).__name__}(n={self.n_vertices}, dim={self._dim}, batch={self._batch})"


class RotationalFlow(_GeodesicFrames):
    """The rotational flow between oriented point sets: circular arcs in 2D, helices in 3D.

    Parameters
    ----------
    points0, points1 : array_like, shape (..., d)
        Corresponding points of S[0] and S[1], d = 2 or 3.
    frames0, frames1 : array_like, shape (..., d, d)
        Orthonormal to ``TOL.frame_orthonormal``; one ``(d, d)`` frame broadcasts.
    project : bool
        Project frames onto SO(d) by SVD instead of refusing non-orthonormal ones.
    axis_sign : {"auto", "canonical", "consistent"}
        Turning at a half turn (:mod:`rotflow.turning`); "auto" is "consistent" when edges are given.
    edges : array_like of int, shape (m, 2), optional
        Neighbour pairs for ``axis_sign="consistent"``.
    copy : bool
        False keeps float64 ``points0`` and ``points1`` as given, not copied: the caller must not change them
        afterwards (the frames are copied in the logarithm's pass either way).

    Examples
    --------
    >>> import numpy as np
    >>> from rotflow import RotationalFlow, so2
    >>> flow = RotationalFlow([[1.0, 0.0]], np.eye(2), [[0.0, 1.0]], so2.matrix_from_angle(np.pi / 2))
    >>> flow.positions(0.5).round(12).tolist()  # on the unit circle, not the chord
    [[0.707106781187, 0.707106781187]]
    >>> (flow.centers.round(12) + 0.0).tolist()
    [[0.0, 0.0]]
    >>> flow.positions([0.0, 1.0]).shape
    (2, 1, 2)
    """

    def __init__(self, points0, frames0, points1, frames1, *, project=False, axis_sign="auto", edges=None, copy=True):
        super().__init__(points0, frames0, points1, frames1, project=project, axis_sign=axis_sign, edges=edges, copy=copy)
        self._helix = _kernels.helix_coefficients(self._p0, self._p1, self._angle, self._axis, TOL.tiny_half_angle)

    @property
    def centers(self) -> np.ndarray:
        """Centres of rotation, shape ``batch + (d,)`` (3D: the axis point nearest ``x0``); NaN where the angle is 0."""
        h = self._helix
        with np.errstate(divide="ignore", invalid="ignore"):
            c = self._p0 + 0.5 * (h.w + (h.cos_q / h.sin_q)[:, None] * h.v)
        c[self._angle == 0] = np.nan
        return c.reshape(self._batch + (self._dim,))

    def _evaluate(self, flat, step, out=None):
        if out is None:
            out = np.empty((len(flat),) + self._p0.shape)
        _kernels.positions_at(flat, self._p0, self._helix, out, step)
        return pin_ends(flat, out, self._p0, self._p1)

    def _rates(self, flat, out):
        return _kernels.velocities_at(flat, self._helix, out)


class StraightFlow(_GeodesicFrames):
    """The straight-line baseline ``x_t = x0 + t (x1 - x0)`` with the rotational flow's frames.

    Parameters
    ----------
    points0, frames0, points1, frames1, project, axis_sign, edges, copy
        As for :class:`RotationalFlow`.

    Examples
    --------
    >>> import numpy as np
    >>> from rotflow import StraightFlow, so2
    >>> flow = StraightFlow([[1.0, 0.0]], np.eye(2), [[0.0, 1.0]], so2.matrix_from_angle(np.pi / 2))
    >>> flow.positions(0.5).tolist()
    [[0.5, 0.5]]
    """

    def _evaluate(self, flat, step, out=None):
        if out is None:
            out = np.empty((len(flat),) + self._p0.shape)
        dx = self._p1 - self._p0
        for k, tk in enumerate(flat):
            np.multiply(tk, dx, out=out[k])
            out[k] += self._p0
        return pin_ends(flat, out, self._p0, self._p1)

    def _rates(self, flat, out):
        out[...] = self._p1 - self._p0
        return out
