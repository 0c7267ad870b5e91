"""Flows through key frames (paper section 3.1): S0 -> K1 -> ... -> S1, one flow per interval; times
outside the keys extrapolate the first or last piece.
"""

from __future__ import annotations

import numpy as np

from ._times import times_of
from .flow import RotationalFlow

__all__ = ["KeyframeFlow"]


class KeyframeFlow:
    """A piecewise flow through key shapes at given times.

    Parameters
    ----------
    points : sequence of array_like, each (n, d)
        Key shapes in time order (at least two).
    frames : sequence of array_like, each (n, d, d)
    times : sequence of float
        Strictly increasing.
    flow : type
        Flow class of each piece, given ``**kwargs``.

    Examples
    --------
    >>> import numpy as np
    >>> from rotflow import shapes
    >>> a, b, k = shapes.ellipse(8), shapes.ellipse(8) + 4.0, shapes.ellipse(8) + [0.0, 10.0]
    >>> flow = KeyframeFlow([a, k, b], [np.eye(2)] * 3, [0.0, 0.5, 1.0])
    >>> bool(np.allclose(flow.positions(0.5), k))
    True
    """

    def __init__(self, points, frames, times, *, flow=RotationalFlow, **kwargs):
        times = np.array(times, dtype=np.float64)  # a copy: the caller may reuse the array
        if len(points) != len(frames) or len(points) != len(times):
            raise ValueError(
                f"points, frames and times must have the same length, got {len(points)}, {len(frames)} and {len(times)}"
            )
        if len(times) < 2:
            raise ValueError("times: a key-frame flow needs at least two keys")
        if not np.all(np.isfinite(times)) or np.any(np.diff(times) <= 0):
            i = int(np.argmax(~(np.diff(times) > 0))) + 1
            raise ValueError(f"times: key times must be finite and strictly increasing; key {i} is not")
        self.times = times
        self.pieces = [
            flow(points[k], frames[k], points[k + 1], frames[k + 1], **kwargs) for k in range(len(times) - 1)
        ]
        self._dim = self.pieces[0].dim

    @property
    def dim(self) -> int:
        """Spatial dimension d (2 or 3)."""
        return self._dim

    def _evaluate(self, t, method: str) -> np.ndarray:
        """``method`` of each time's piece at its local time (velocities scaled by the span), all times of a piece at once."""
        times = times_of(t)
        flat = times.flat
        piece = np.clip(np.searchsorted(self.times, flat, side="right") - 1, 0, len(self.pieces) - 1)
        out = None
        if len(flat) == 0:  # no times: the shape of the result from one evaluation
            out = np.empty((0,) + getattr(self.pieces[0], method)(0.0).shape)
        for k in np.unique(piece):  # loop over pieces (few), each evaluated on all its times at once
            sel = piece == k
            span = self.times[k + 1] - self.times[k]
            local = (flat[sel] - self.times[k]) / span
            vals = getattr(self.pieces[k], method)(local)
            if method == "velocities":  # d/dt of the piece at (t - t_k) / span
                vals = vals / span
            if out is None:
                out = np.empty((len(flat),) + vals.shape[1:])
            out[sel] = vals
        return times.shaped(out)

    def positions(self, t) -> np.ndarray:
        """Positions, each time on its piece; exactly the keys at key times.

        Parameters
        ----------
        t : float or array_like, shape (T,)

        Examples
        --------
        >>> import numpy as np
        >>> from rotflow import shapes
        >>> a = shapes.ellipse(8)
        >>> flow = KeyframeFlow([a, a + 1.0, a + 3.0], [np.eye(2)] * 3, [0.0, 0.5, 1.0])
        >>> (flow.positions([0.25, 0.75])[:, 0] - a[0]).round(12).tolist()  # halfway along each piece
        [[0.5, 0.5], [2.0, 2.0]]
        """
        return self._evaluate(t, "positions")

    def velocities(self, t) -> np.ndarray:
        """Time derivative of :meth:`positions` in closed form; at a key time, the following piece's.

        Parameters
        ----------
        t : float or array_like, shape (T,)

        Examples
        --------
        >>> import numpy as np
        >>> from rotflow import StraightFlow, shapes
        >>> a = shapes.ellipse(8)
        >>> flow = KeyframeFlow([a, a + 1.0, a + 3.0], [np.eye(2)] * 3, [0.0, 0.5, 1.0], flow=StraightFlow)
        >>> flow.velocities([0.25, 0.75])[:, 0].round(12).tolist()  # 1 in half the time, then 2
        [[2.0, 2.0], [4.0, 4.0]]
        """
        return self._evaluate(t, "velocities")

    def frames(self, t) -> np.ndarray:
        """Frames, each time on its piece; exactly the keys' frames at key times.

        Parameters
        ----------
        t : float or array_like, shape (T,)

        Examples
        --------
        >>> import numpy as np
        >>> from rotflow import shapes, so2
        >>> a = shapes.ellipse(8)
        >>> keys = [np.eye(2), so2.matrix_from_angle(1.0), so2.matrix_from_angle(1.5)]
        >>> flow = KeyframeFlow([a, a, a], keys, [0.0, 0.5, 1.0])
        >>> so2.angle_from_matrix(flow.frames([0.25, 0.75])[:, 0]).round(12).tolist()
        [0.5, 1.25]
        """
        return self._evaluate(t, "frames")

    def __call__(self, t):
        """``(positions(t), frames(t))``."""
        return self.positions(t), self.frames(t)
