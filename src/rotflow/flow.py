"""Rotational flows (Levy, Foskey & Pizer) and the straight-line baseline.

Each oriented point ``(x0, E0)`` moves to ``(x1, E1)``. Its frame turns along the geodesic of SO(d),
``E_t = R_{t angle} E0`` with ``R = E1 E0^T``. In the rotational flow its position turns with it:

* 2D (paper section 2.1): along the circular arc about the centre ``c`` of eq. (1) that subtends the
  signed angle theta of ``R``, ``x_t = c + R_{t theta} (x0 - c)`` (eq. 2);
* 3D (section 2.2): along the helix about the axis ``z`` of ``R``: the 2D flow of the projections of
  ``x0`` and ``x1`` onto the plane normal to ``z`` plus linear travel along ``z`` (eq. 10).

Both are evaluated in the equivalent form, with ``q = angle / 2``, ``dx = x1 - x0``,
``h = z . dx`` (0 in 2D), ``w = dx - h z`` and ``v = z x w`` (2D: ``w`` turned by 90 degrees)::

    x_t = x0 + t h z + (sin(t q) / sin(q)) * (cos(b) w + sin(b) v),   b = (t - 1) q

which follows from eq. (1)-(2) by the half-angle identities; it never forms the centre, so it is
continuous through angle 0 (where it is the straight line of eq. 3), exact for coincident points
(``w = 0``: the point stays, the frame turns), and free of division blow-up. Times outside [0, 1]
continue along the same circle or helix (extrapolation).

Conventions: frames hold basis vectors as COLUMNS and are right-handed; angles in radians; 2D angles
signed, counter-clockwise positive, in (-pi, pi]; 3D angles in [0, pi] about a unit axis.
"""

from __future__ import annotations

import numpy as np

from . import _kernels as kernels, so2, so3
from ._checks import as_frames, as_points, as_times, same_shape
from .tolerances import TOL
from .turning import consistent_turning

__all__ = ["RotationalFlow", "StraightFlow"]


class _GeodesicFrames:
    """Shared part of both flows: validated inputs, relative rotations, geodesic frames."""

    def __init__(
        self,
        points0,
        frames0,
        points1,
        frames1,
        *,
        project: bool = False,
        axis_sign: str = "canonical",
        edges=None,
    ) -> None:
        p0 = as_points("points0", points0)
        d = p0.shape[-1]
        p1 = as_points("points1", points1, dim=d)
        same_shape("points0", p0, "points1", p1)
        batch = p0.shape[:-1]
        fused = None
        self._fused2 = None
        if d == 2 and not project and kernels.available() and np.shape(frames0) == batch + (2, 2) and np.shape(frames1) == batch + (2, 2):
            e0 = np.ascontiguousarray(frames0, dtype=np.float64).reshape(-1, 2, 2)
            e1 = np.ascontiguousarray(frames1, dtype=np.float64).reshape(-1, 2, 2)
            f2 = kernels.precompute2(p0.reshape(-1, 2), p1.reshape(-1, 2), e0, e1, TOL)
            if not (np.all(f2["err"] <= TOL.frame_orthonormal) and np.all(f2["det"] > 0)):
                as_frames("frames0", frames0, batch, d)
                as_frames("frames1", frames1, batch, d)
                raise ValueError("frames0, frames1: not rotations")  # pragma: no cover
            fused = (None, f2["angle"], None, None, f2["c0"], f2["c1"])
            self._fused2 = f2
            e0, e1 = e0.reshape(batch + (2, 2)), e1.reshape(batch + (2, 2))
        elif d == 3 and not project and kernels.available() and np.shape(frames0) == batch + (3, 3) and np.shape(frames1) == batch + (3, 3):
            # One fused pass validates both frames and takes the logarithm of E1 E0^T.
            e0 = np.ascontiguousarray(frames0, dtype=np.float64).reshape(-1, 3, 3)
            e1 = np.ascontiguousarray(frames1, dtype=np.float64).reshape(-1, 3, 3)
            fused = kernels.precompute3(p0.reshape(-1, 3), p1.reshape(-1, 3), e0, e1, TOL)
            err, det = fused[2], fused[3]
            if not (np.all(err <= TOL.frame_orthonormal) and np.all(det > 0)):
                # let the reference validation name the argument and the first offending index
                as_frames("frames0", frames0, batch, d)
                as_frames("frames1", frames1, batch, d)
                raise ValueError("frames0, frames1: not rotations")  # pragma: no cover
            e0, e1 = e0.reshape(batch + (3, 3)), e1.reshape(batch + (3, 3))
        else:
            e0 = as_frames("frames0", frames0, batch, d, project=project)
            e1 = as_frames("frames1", frames1, batch, d, project=project)
        if axis_sign not in ("canonical", "consistent"):
            raise ValueError(f"axis_sign: expected 'canonical' or 'consistent', got {axis_sign!r}")
        if axis_sign == "consistent" and edges is None:
            raise ValueError("axis_sign='consistent' needs edges (mesh, polyline or k-nearest-neighbour edges)")

        n = int(np.prod(batch, dtype=np.int64))
        self._batch = batch
        self._dim = d
        # Own copies: a flow must not change when the caller later reuses its arrays (the fused
        # kernel has already written copies of the frames while reading them).
        self._p0 = np.array(p0.reshape(n, d))
        self._p1 = np.array(p1.reshape(n, d))
        self._e0 = fused[4] if fused is not None else np.array(e0.reshape(n, d, d))
        self._e1 = fused[5] if fused is not None else np.array(e1.reshape(n, d, d))
        if fused is not None:
            axis, angle = (fused[0], fused[1]) if d == 3 else (None, fused[1])
        elif d == 2:
            angle = so2.angle_from_matrix(self._e1 @ np.swapaxes(self._e0, -1, -2))
            axis = None
        else:
            axis, angle = so3.axis_angle_from_matrix(self._e1 @ np.swapaxes(self._e0, -1, -2))
        if axis_sign == "consistent":
            edges = np.asarray(edges, dtype=np.int64).reshape(-1, 2)
            if edges.size and (edges.min() < 0 or edges.max() >= n):
                raise ValueError(f"edges: vertex indices must lie in [0, {n})")
            angle, axis = consistent_turning(angle, edges, axis)
        self._angle = angle
        self._axis = axis

    # -- properties -------------------------------------------------------------------------------
    @property
    def dim(self) -> int:
        """Spatial dimension d (2 or 3)."""
        return self._dim

    @property
    def angles(self) -> np.ndarray:
        """Rotation angle of each vertex's frame, shape ``batch``.

        2D: signed theta in (-pi, pi], counter-clockwise positive. 3D: phi in [0, pi]. With
        ``axis_sign="consistent"`` some vertices may carry the equivalent angle past pi.
        """
        return self._angle.reshape(self._batch).copy()

    @property
    def axes(self) -> np.ndarray:
        """Unit rotation axes, shape ``batch + (3,)``; in 2D the out-of-plane axis ``(0, 0, 1)``.

        Where the angle is 0 the axis is arbitrary and ``(0, 0, 1)`` is reported.
        """
        if self._axis is None:
            return np.broadcast_to(np.array([0.0, 0.0, 1.0]), self._batch + (3,)).copy()
        return self._axis.reshape(self._batch + (3,)).copy()

    @property
    def relative_rotations(self) -> np.ndarray:
        """``E1 E0^T`` per vertex, shape ``batch + (d, d)``."""
        return (self._e1 @ np.swapaxes(self._e0, -1, -2)).reshape(self._batch + (self._dim, self._dim))

    @property
    def n_vertices(self) -> int:
        return len(self._p0)

    # -- evaluation -------------------------------------------------------------------------------
    def _shape_out(self, t: np.ndarray, tail: tuple[int, ...]) -> tuple[int, ...]:
        return t.shape + self._batch + tail

    def _snap(self, t: np.ndarray, out: np.ndarray, at0: np.ndarray, at1: np.ndarray) -> np.ndarray:
        """Return the given data exactly at t = 0 and t = 1 (out has shape (T, n, ...))."""
        flat_t = t.reshape(-1)
        out[flat_t == 0.0] = at0
        out[flat_t == 1.0] = at1
        return out

    def frames(self, t) -> np.ndarray:
        """Interpolated frames ``E_t = R_{t angle} E0`` (the geodesic of SO(d)).

        Parameters
        ----------
        t : float or array_like, shape (T,)
            Times; 0 gives frames0, 1 gives frames1 (exactly), others extrapolate the rotation.

        Returns
        -------
        ndarray, shape ``batch + (d, d)`` or ``(T,) + batch + (d, d)``
        """
        tt, _ = as_times(t)
        flat = tt.reshape(-1, 1)
        a = flat * self._angle  # (T, n)
        if self._dim == 2:
            rot = so2.matrix_from_angle(a)
        else:
            rot = so3.matrix_from_axis_angle(self._axis, a)
        out = rot @ self._e0
        out = self._snap(tt, out, self._e0, self._e1)
        return out.reshape(self._shape_out(tt, (self._dim, self._dim)))

    def positions(self, t) -> np.ndarray:  # pragma: no cover - abstract
        raise NotImplementedError

    def __call__(self, t) -> tuple[np.ndarray, np.ndarray]:
        """``(positions(t), frames(t))``: the paper's ``f(t)``."""
        return self.positions(t), self.frames(t)

    def __repr__(self) -> str:
        return f"{type(self).__name__}(n={self.n_vertices}, dim={self._dim}, batch={self._batch})"


class RotationalFlow(_GeodesicFrames):
    """The rotational flow between oriented point sets (circular arcs in 2D, helices in 3D).

    Parameters
    ----------
    points0, points1 : array_like, shape (..., d)
        Corresponding points of the reference shape S[0] and the target S[1], d = 2 or 3.
    frames0, frames1 : array_like, shape (..., d, d)
        Their frames, basis vectors as COLUMNS, right-handed (det = +1), orthonormal to
        :attr:`Tolerances.frame_orthonormal`. A single ``(d, d)`` frame is broadcast to all points.
    project : bool
        Project frames onto SO(d) by SVD instead of refusing non-orthonormal ones.
    axis_sign : {"canonical", "consistent"}
        At a half turn the direction of turning is ambiguous. "canonical" keeps the deterministic
        logarithm (2D: theta = +pi; 3D: the axis with positive largest component). "consistent" makes
        near-half-turn vertices connected by ``edges`` turn the same way (see :mod:`rotflow.turning`).
    edges : array_like of int, shape (m, 2), optional
        Neighbour pairs, required by ``axis_sign="consistent"``.

    Attributes
    ----------
    angles, axes, centers, relative_rotations
        Per-vertex quantities computed once by the constructor.

    Raises
    ------
    ValueError
        On mismatched counts or shapes, d not in {2, 3}, NaN/inf, empty input, reflected or
        non-orthonormal frames; the message names the argument and the first offending index.

    Examples
    --------
    A quarter turn of an oriented point about the origin (2D):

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

    def __init__(self, points0, frames0, points1, frames1, *, project=False, axis_sign="canonical", edges=None):
        super().__init__(points0, frames0, points1, frames1, project=project, axis_sign=axis_sign, edges=edges)
        fused = None
        f2 = self._fused2
        if f2 is not None and np.array_equal(f2["angle"], self._angle):  # not changed by axis_sign
            self._u, self._w, self._v = None, f2["w"], f2["v"]
            self._q, self._cos_q, self._sin_q, self._inv_sin_q = f2["q"], f2["cq"], f2["sq"], f2["iq"]
            self._fused2 = None
            return
        self._fused2 = None
        if self._dim == 3:
            fused = kernels.helix3(self._p0, self._p1, np.ascontiguousarray(self._axis), np.ascontiguousarray(self._angle), TOL.tiny_half_angle)
        if fused is not None:
            self._u, self._w, self._v, self._q, self._cos_q, self._sin_q, self._inv_sin_q = fused
            return
        dx = self._p1 - self._p0
        if self._dim == 2:
            self._u = None
            self._w = dx
            self._v = so2.perp(dx)
        else:
            z = self._axis
            h = np.einsum("ni,ni->n", dx, z)
            self._u = h[:, None] * z
            self._w = dx - self._u
            self._v = np.cross(z, self._w)
        q = 0.5 * self._angle
        # q = 0 exactly would make sin(tq)/sin(q) = 0/0; see Tolerances.tiny_half_angle for why a
        # clamp (not a branch) is exact here.
        q = np.where(np.abs(q) < TOL.tiny_half_angle, TOL.tiny_half_angle, q)
        self._q = q
        self._cos_q = np.cos(q)
        self._sin_q = np.sin(q)
        self._inv_sin_q = 1.0 / self._sin_q

    @property
    def centers(self) -> np.ndarray:
        """Centres of rotation, shape ``batch + (d,)``.

        2D: the centre ``c`` of eq. (1). 3D: the point of the helix axis nearest ``x0`` (the 2D
        centre of the projected points, lifted to ``x0``'s height along the axis). Where the angle is
        0 the centre is at infinity and NaN is returned.
        """
        with np.errstate(divide="ignore", invalid="ignore"):
            cot = self._cos_q / self._sin_q
            c = self._p0 + 0.5 * (self._w + cot[:, None] * self._v)
        c[self._angle == 0] = np.nan
        return c.reshape(self._batch + (self._dim,))

    def positions(self, t, dtype=None, out=None) -> np.ndarray:
        """Positions ``x_t`` on the arcs (2D, eq. 2) or helices (3D, eq. 10).

        Parameters
        ----------
        t : float or array_like, shape (T,)
            Times; t = 0 and t = 1 return points0 and points1 exactly. Evenly spaced times are
            evaluated incrementally (see :mod:`rotflow.kernels`).
        dtype : numpy dtype, optional
            ``np.float32`` returns float32 positions, computed in float64 and rounded once (relative
            error below 6e-8 of the coordinates' magnitude).
        out : ndarray, optional
            A float64 array of the result's shape to write into (saves allocating a large result).

        Returns
        -------
        ndarray, shape ``batch + (d,)`` for a float, ``(T,) + batch + (d,)`` for an array.
        """
        tt, _ = as_times(t)
        flat = tt.reshape(-1)
        dt = (flat[-1] - flat[0]) / (len(flat) - 1) if kernels.evenly_spaced(flat) else None
        if out is not None:
            expected = self._shape_out(tt, (self._dim,))
            if out.shape != expected or out.dtype != np.float64 or not out.flags.c_contiguous:
                raise ValueError(f"out: expected a C-contiguous float64 array of shape {expected}, got {out.dtype} {out.shape}")
            out = out.reshape(len(flat), *self._p0.shape)
        res = self._evaluate(flat, dt, out)
        res = res.reshape(self._shape_out(tt, (self._dim,)))
        return res if dtype is None or np.dtype(dtype) == np.float64 else res.astype(dtype)

    def _evaluate(self, flat: np.ndarray, dt, out=None) -> np.ndarray:
        n, d = self._p0.shape
        args = (self._p0, self._u, self._w, self._v, self._q, self._cos_q, self._sin_q, self._inv_sin_q)
        if out is None:
            out = np.empty((len(flat), n, d), dtype=np.float64)
        if dt is not None:
            kernels.sequence(flat, dt, *args, out)
        else:
            for k, tk in enumerate(flat):
                kernels.positions(tk, *args, out[k])
        return self._snap(flat, out, self._p0, self._p1)

    def iter_positions(self, times, batch: int = kernels.RESEED):
        """Yield ``positions(t)`` ``(n, d)`` for each time, evaluating ``batch`` times at once.

        The results are bit-identical to ``positions(times)`` (blocks start at multiples of
        :data:`rotflow.kernels.RESEED`), and at most ``batch`` frames are held in memory: one
        buffer, reused, so each yielded array is valid until the next is requested.
        """
        flat, _ = as_times(times)
        flat = np.atleast_1d(flat)
        batch = max(kernels.RESEED, batch - batch % kernels.RESEED)
        dt = (flat[-1] - flat[0]) / (len(flat) - 1) if kernels.evenly_spaced(flat) else None
        buf = np.empty((min(batch, len(flat)),) + self._p0.shape)
        for k0 in range(0, len(flat), batch):
            chunk = flat[k0:k0 + batch]
            block = self._evaluate(chunk, dt, buf[: len(chunk)])
            for k in range(len(block)):
                yield block[k].reshape(self._batch + (self._dim,))


class StraightFlow(_GeodesicFrames):
    """The straight-line baseline: ``x_t = x0 + t (x1 - x0)``, frames on the SO(d) geodesic.

    Same signature, attributes and methods as :class:`RotationalFlow` (except ``centers``); the frames
    are identical to the rotational flow's, so comparisons isolate the effect of the paths.

    Examples
    --------
    >>> import numpy as np
    >>> from rotflow import StraightFlow, so2
    >>> flow = StraightFlow([[1.0, 0.0]], np.eye(2), [[0.0, 1.0]], so2.matrix_from_angle(np.pi / 2))
    >>> flow.positions(0.5).tolist()
    [[0.5, 0.5]]
    """

    def positions(self, t) -> np.ndarray:
        """Positions on the straight segments, shape ``batch + (d,)`` or ``(T,) + batch + (d,)``."""
        tt, _ = as_times(t)
        flat = tt.reshape(-1, 1, 1)
        out = self._p0 + flat * (self._p1 - self._p0)
        out = self._snap(tt, out, self._p0, self._p1)
        return out.reshape(self._shape_out(tt, (self._dim,)))
