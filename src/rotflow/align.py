"""Prealignment before the flow (paper section 3.1), mapped back so the ends are the user's shapes.

The target is first brought onto the reference by the best translation, rigid motion or similarity
(Procrustes). The flow then runs between the reference and the aligned target, and the removed
global motion is put back progressively: at time t the flow's shape is scaled by ``s^t``
(geometrically), turned by ``t`` times the global rotation (the SO(d) geodesic) about the reference's
centroid, and that centroid travels on a straight line to the target's. At t = 0 and t = 1 the
result is exactly the user's shapes and frames.
"""

from __future__ import annotations

import numpy as np

from . import so2, so3
from ._checks import as_point_pair, as_frames, as_times
from .fit import fit_similarity
from .flow import RotationalFlow

__all__ = ["AlignedFlow", "ALIGN_MODES"]

ALIGN_MODES = ("none", "translate", "rigid", "similarity")


class AlignedFlow:
    """A flow run between prealigned shapes, with the global motion interpolated separately.

    Parameters
    ----------
    points0, frames0, points1, frames1
        As for :class:`~rotflow.RotationalFlow` (points ``(n, d)``, frames ``(n, d, d)``, columns).
    align : {"none", "translate", "rigid", "similarity"}
        What global motion to remove before the flow.
    flow : type
        The flow class run between the aligned shapes (default :class:`~rotflow.RotationalFlow`).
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
    >>> p1 = p0 + [10.0, 0.0]
    >>> flow = AlignedFlow(p0, np.eye(2), p1, np.eye(2), align="translate")
    >>> bool(np.allclose(flow.positions(0.5), p0 + [5.0, 0.0]))
    True
    """

    def __init__(self, points0, frames0, points1, frames1, *, align: str = "translate", flow=RotationalFlow, **kwargs):
        if align not in ALIGN_MODES:
            raise ValueError(f"align: expected one of {ALIGN_MODES}, got {align!r}")
        p0, p1 = as_point_pair(points0, points1)
        d = p0.shape[-1]
        project = kwargs.get("project", False)
        e0 = as_frames("frames0", frames0, p0.shape[:-1], d, project=project)
        e1 = as_frames("frames1", frames1, p1.shape[:-1], d, project=project)
        if align == "none":
            sim = fit_similarity(p1, p0, scale=False, rotation=False)
            sim = type(sim)(np.float64(1.0), np.eye(d), np.zeros(d))
        else:
            sim = fit_similarity(p1, p0, scale=align == "similarity", rotation=align in ("rigid", "similarity"))
        self.alignment = sim
        self._p0, self._p1, self._e0, self._e1 = p0, p1, e0, e1
        p1a = sim.apply(p1)
        e1a = sim.rotation @ e1
        self.inner = flow(p0, e0, p1a, e1a, **kwargs)
        self._dim = d
        # The global motion turns and scales about S[0]'s centroid c0 while c0 travels to where the
        # inverse alignment sends it (S[1]'s centroid, for a Procrustes fit).
        self._c0 = p0.mean(axis=0)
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
        return self._dim

    def _global(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        a = t * self._angle
        rot = so2.matrix_from_angle(a) if self._dim == 2 else so3.matrix_from_axis_angle(self._axis, a)
        return rot, np.exp(t * self._log_scale)

    def positions(self, t) -> np.ndarray:
        """Positions ``(n, d)`` for a float t, ``(T, n, d)`` for an array."""
        tt, scalar = as_times(t)
        flat = np.atleast_1d(tt)
        inner = self.inner.positions(flat)  # (T, n, d)
        out = np.empty_like(inner)
        for k, tk in enumerate(flat):  # time by time, exactly as iter_positions does
            out[k] = self._place(tk, inner[k])
        return out[0] if scalar else out

    def _place(self, t: float, inner: np.ndarray) -> np.ndarray:
        """The global motion at time t applied to the inner flow's positions ``(n, d)``."""
        if t == 0.0:
            return self._p0.copy()
        if t == 1.0:
            return self._p1.copy()
        rot, scale = self._global(np.array([t]))
        centre = self._c0 + t * (self._c1 - self._c0)
        return scale[0] * ((inner - self._c0) @ rot[0].T) + centre

    def iter_positions(self, times, batch: int = 64):
        """Yield ``positions(t)`` ``(n, d)`` for each time, bit-identical to ``positions(times)``."""
        flat = np.atleast_1d(as_times(times)[0])
        if hasattr(self.inner, "iter_positions"):
            inner = self.inner.iter_positions(flat, batch)
        else:
            inner = (self.inner.positions(flat[k:k + batch]) for k in range(0, len(flat), batch))
            inner = (x for block in inner for x in block)
        for tk, x in zip(flat, inner):
            yield self._place(float(tk), x)

    def frames(self, t) -> np.ndarray:
        """Frames ``(n, d, d)`` for a float t, ``(T, n, d, d)`` for an array."""
        tt, scalar = as_times(t)
        flat = np.atleast_1d(tt)
        rot, _ = self._global(flat)
        out = rot[:, None] @ self.inner.frames(flat)
        out[flat == 0.0] = self._e0
        out[flat == 1.0] = self._e1
        return out[0] if scalar else out

    def __call__(self, t):
        return self.positions(t), self.frames(t)
