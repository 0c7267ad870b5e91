"""Prealignment (paper section 3.1): the flow runs between S[0] and the aligned S[1], and the removed
global motion comes back progressively (scale ``s^t``, rotation on the SO(d) geodesic about S[0]'s
centroid, centroid on a straight line), so the ends are exactly the user's shapes.
"""

from __future__ import annotations

import numpy as np

from . import so2, so3
from ._checks import as_frames, as_point_pair, frame_array
from ._kernels.logarithm import turned
from ._times import check_chunk, pin_ends, times_of
from .fit import centroid, fit_similarity
from .flow import RotationalFlow
from .protocol import iter_positions

__all__ = ["AlignedFlow", "ALIGN_MODES"]

ALIGN_MODES = ("none", "translate", "rigid", "similarity")


class AlignedFlow:
    """A flow between prealigned shapes, the global motion interpolated separately.

    Parameters
    ----------
    points0, frames0, points1, frames1
        As for :class:`~rotflow.RotationalFlow`.
    align : {"none", "translate", "rigid", "similarity"}
        The global motion removed first (Procrustes).
    flow : type
        The flow class between the aligned shapes.
    copy : bool
        False keeps float64 points and frames as given, not copied: the caller must not change them afterwards.
    **kwargs
        Passed on to ``flow``.

    Attributes
    ----------
    inner : the flow between S[0] and the aligned S[1]
    alignment : :class:`~rotflow.fit.Similarity` mapping S[1] onto S[0]

    Examples
    --------
    >>> import numpy as np
    >>> from rotflow import shapes
    >>> p0 = shapes.ellipse(16)
    >>> flow = AlignedFlow(p0, np.eye(2), p0 + [10.0, 0.0], np.eye(2), align="translate")
    >>> bool(np.allclose(flow.positions(0.5), p0 + [5.0, 0.0]))
    True
    """

    def __init__(self, points0, frames0, points1, frames1, *, align: str = "translate", flow=RotationalFlow,
                 copy: bool = True, **kwargs):
        if align not in ALIGN_MODES:
            raise ValueError(f"align: expected one of {ALIGN_MODES}, got {align!r}")
        p0, p1 = as_point_pair(points0, points1)
        d = p0.shape[-1]
        # own copies (unless ``copy=False``): the flow must not change when the caller reuses its arrays
        keep = np.array if copy else np.asarray
        if kwargs.get("project", False):  # projected copies
            e0 = as_frames("frames0", frames0, p0.shape[:-1], d, project=True)
            e1 = as_frames("frames1", frames1, p1.shape[:-1], d, project=True)
        else:  # shapes only: the inner flow validates the values; one (d, d) frame0 is kept as given
            frame_array("frames0", frames0, p0.shape[:-1], d)
            e0 = keep(frames0, dtype=np.float64)
            e1 = keep(frame_array("frames1", frames1, p1.shape[:-1], d))
        if align == "none":
            sim = fit_similarity(p1, p0, scale=False, rotation=False)
            sim = type(sim)(np.float64(1.0), np.eye(d), np.zeros(d))
        else:
            sim = fit_similarity(p1, p0, scale=align == "similarity", rotation=align in ("rigid", "similarity"))
        self.alignment = sim
        self._p0, self._p1, self._e0, self._e1 = keep(p0), keep(p1), e0, e1
        e1_turned = turned(sim.rotation, e1.reshape((-1, d, d))).reshape(e1.shape)  # R E1
        self.inner = flow(self._p0, self._e0, sim.apply(p1), e1_turned, copy=False, **kwargs)  # arrays of its own
        self._dim = d
        # the global motion turns and scales about S[0]'s centroid c0 while c0 travels to its inverse-aligned image
        self._c0 = centroid(p0)
        self._c1 = sim.inverse().apply(self._c0[None])[0]
        back = np.swapaxes(sim.rotation, -1, -2)  # global rotation from aligned S[1] back to S[1]
        if d == 2:
            self._angle = float(so2.angle_from_matrix(back))
            self._axis = None
        else:
            axis, angle = so3.axis_angle_from_matrix(back)
            self._axis, self._angle = axis, float(angle)
        self._log_scale = -float(np.log(sim.scale))

    @property
    def dim(self) -> int:
        """Spatial dimension d (2 or 3)."""
        return self._dim

    def _global(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The global motion at times ``(T,)``: rotations ``(T, d, d)``, scales ``(T,)``, centres ``(T, d)``."""
        a = t * self._angle
        rot = so2.matrix_from_angle(a) if self._dim == 2 else so3.matrix_from_axis_angle(self._axis, a)
        centre = self._c0 + t[:, None] * (self._c1 - self._c0)
        return rot, np.exp(t * self._log_scale), centre

    def _place(self, flat: np.ndarray, inner: np.ndarray) -> np.ndarray:
        """The global motion applied to the inner positions ``(T, n, d)``, summed column by column so that any block of times gives the same bits."""
        rot, scale, centre = self._global(flat)
        x = inner - self._c0
        turned = x[..., 0, None] * rot[:, None, :, 0]
        for j in range(1, self._dim):
            turned += x[..., j, None] * rot[:, None, :, j]
        out = scale[:, None, None] * turned + centre[:, None]
        return pin_ends(flat, out, self._p0, self._p1)

    def positions(self, t) -> np.ndarray:
        """The inner flow's positions moved by the interpolated global motion; the user's shapes at 0 and 1.

        Parameters
        ----------
        t : float or array_like, shape (T,)

        Examples
        --------
        >>> import numpy as np
        >>> from rotflow import shapes
        >>> p0 = shapes.ellipse(16)
        >>> flow = AlignedFlow(p0, np.eye(2), 2.0 * p0, np.eye(2), align="similarity")
        >>> bool(np.allclose(flow.positions(0.5), np.sqrt(2.0) * p0))  # the scale geometrically
        True
        """
        times = times_of(t)
        return times.shaped(self._place(times.flat, self.inner.positions(times.flat)))

    def velocities(self, t) -> np.ndarray:
        """Time derivative of :meth:`positions` in closed form (the inner flow needs ``velocities``).

        ``d/dt [s R (x - c0) + c] = s (log s1 + angle K) R (x - c0) + s R dx/dt + (c1 - c0)``.

        Parameters
        ----------
        t : float or array_like, shape (T,)

        Examples
        --------
        >>> import numpy as np
        >>> from rotflow import shapes
        >>> p0 = shapes.ellipse(16)
        >>> flow = AlignedFlow(p0, np.eye(2), 2.0 * p0, np.eye(2), align="similarity")
        >>> bool(np.allclose(flow.velocities(0.0), np.log(2.0) * p0))  # the scale's rate
        True
        """
        times = times_of(t)
        flat = times.flat
        rot, scale, _ = self._global(flat)
        x = self.inner.positions(flat) - self._c0
        dx = self.inner.velocities(flat)
        z = np.einsum("tij,tnj->tni", rot, x)
        rdx = np.einsum("tij,tnj->tni", rot, dx)
        if self._dim == 2:
            kz = np.stack([-z[..., 1], z[..., 0]], axis=-1)
        else:
            kz = np.cross(self._axis, z)
        out = scale[:, None, None] * (self._log_scale * z + self._angle * kz + rdx) + (self._c1 - self._c0)
        return times.shaped(out)

    def iter_positions(self, times, chunk: int = 64):
        """Yield ``positions(t)`` per time, ``chunk`` at once, bit-identical to ``positions(times)``.

        Parameters
        ----------
        times : array_like, shape (T,)
        chunk : int
            Times evaluated (and held) together.

        Examples
        --------
        >>> import numpy as np
        >>> from rotflow import shapes
        >>> p0 = shapes.ellipse(16)
        >>> flow = AlignedFlow(p0, np.eye(2), p0 + 1.0, np.eye(2))
        >>> times = np.linspace(0, 1, 5)
        >>> all(np.array_equal(a, b) for a, b in zip(flow.iter_positions(times, 2), flow.positions(times)))
        True
        """
        flat = times_of(times).flat
        chunk = check_chunk(chunk)
        inner = iter_positions(self.inner, flat, chunk)
        buf = np.empty((min(chunk, len(flat)),) + self._p0.shape)
        for k0 in range(0, len(flat), chunk):
            block = flat[k0:k0 + chunk]
            for k in range(len(block)):  # copied at once: the inner flow may reuse its buffer
                buf[k] = next(inner)
            yield from self._place(block, buf[: len(block)])

    def frames(self, t) -> np.ndarray:
        """The inner flow's frames turned by the interpolated global rotation; the user's frames at 0 and 1.

        Parameters
        ----------
        t : float or array_like, shape (T,)

        Examples
        --------
        >>> import numpy as np
        >>> from rotflow import shapes, so2
        >>> p0 = shapes.ellipse(16)
        >>> flow = AlignedFlow(p0, np.eye(2), so2.rotate(1.0, p0), so2.matrix_from_angle(1.0), align="rigid")
        >>> round(float(so2.angle_from_matrix(flow.frames(0.5)[3])), 12)
        0.5
        """
        times = times_of(t)
        rot, _, _ = self._global(times.flat)
        return times.shaped(times.pin(rot[:, None] @ self.inner.frames(times.flat), self._e0, self._e1))

    def __call__(self, t):
        """``(positions(t), frames(t))``."""
        return self.positions(t), self.frames(t)
