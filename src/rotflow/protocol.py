"""The :class:`Flow` protocol: what every flow in rotflow offers, and what every consumer may use.

A flow maps times to oriented point sets. Every flow class (:class:`~rotflow.RotationalFlow`,
:class:`~rotflow.StraightFlow`, :class:`~rotflow.AlignedFlow`, :class:`~rotflow.KeyframeFlow`, the
medial flows and :class:`~rotflow.medial.flow.BoundaryFlow`) satisfies it, and the writers, metrics,
pictures, the viewer and the collision detector accept any object that does:

* ``dim``: the spatial dimension, 2 or 3;
* ``positions(t)``: ``(n, d)`` for a float t, ``(T, n, d)`` for times ``(T,)``;
* ``frames(t)``: ``(n, d, d)`` or ``(T, n, d, d)``, basis vectors as columns, right-handed;
* optionally ``iter_positions(times, chunk)``: the same positions one time at a time, holding at most
  ``chunk`` of them in memory (:func:`iter_positions` falls back on ``positions`` in blocks).

The contract every flow keeps (``tests/test_flow_contract.py``): t = 0 and t = 1 give the user's
shapes and frames exactly; the flow is continuous at the ends (at 1e-9 from either end it is within
1e-9 of the end); evaluating times together equals evaluating them one by one; the fused kernels
equal the numpy reference.
"""

from __future__ import annotations

from typing import Iterator, Protocol, runtime_checkable

import numpy as np

from ._times import check_chunk

__all__ = ["Flow", "iter_positions"]


@runtime_checkable
class Flow(Protocol):
    """A flow of oriented points (see the module). Check with ``isinstance(obj, Flow)``.

    Examples
    --------
    >>> import numpy as np
    >>> from rotflow import RotationalFlow
    >>> isinstance(RotationalFlow([[0.0, 0.0]], np.eye(2), [[1.0, 0.0]], np.eye(2)), Flow)
    True
    """

    @property
    def dim(self) -> int:
        """Spatial dimension, 2 or 3."""

    def positions(self, t) -> np.ndarray:
        """Positions at a float t or at times.

        Parameters
        ----------
        t : float or array_like, shape (T,)
            Times; 0 and 1 give the shapes exactly.

        Examples
        --------
        >>> import numpy as np
        >>> from rotflow import StraightFlow
        >>> StraightFlow([[0.0, 0.0]], np.eye(2), [[2.0, 0.0]], np.eye(2)).positions(0.5).tolist()
        [[1.0, 0.0]]
        """

    def frames(self, t) -> np.ndarray:
        """Frames at a float t or at times: basis vectors as columns, right-handed.

        Parameters
        ----------
        t : float or array_like, shape (T,)
            Times; 0 and 1 give the frames exactly.

        Examples
        --------
        >>> import numpy as np
        >>> from rotflow import StraightFlow
        >>> StraightFlow([[0.0, 0.0]], np.eye(2), [[2.0, 0.0]], np.eye(2)).frames([0.0, 1.0]).shape
        (2, 1, 2, 2)
        """


def iter_positions(flow: Flow, times, chunk: int = 64) -> Iterator[np.ndarray]:
    """Yield ``flow.positions(t)`` for each of ``times``, at most ``chunk`` times in memory at once.

    Uses the flow's own ``iter_positions`` when it has one (bit-identical to ``positions(times)``),
    else evaluates ``positions`` on blocks of ``chunk`` times.

    Parameters
    ----------
    flow : Flow
        Any flow.
    times : array_like, shape (T,)
        The times.
    chunk : int
        Times evaluated together (and held in memory).

    Examples
    --------
    >>> import numpy as np
    >>> from rotflow import KeyframeFlow, shapes
    >>> a = shapes.ellipse(8)
    >>> flow = KeyframeFlow([a, a + 1.0, a + 3.0], [np.eye(2)] * 3, [0.0, 0.5, 1.0])
    >>> [float(x[0, 0] - a[0, 0]) for x in iter_positions(flow, [0.0, 0.5, 1.0], chunk=2)]
    [0.0, 1.0, 3.0]
    """
    chunk = check_chunk(chunk)
    flat = np.atleast_1d(np.asarray(times, dtype=np.float64))
    own = getattr(flow, "iter_positions", None)
    if own is not None:
        yield from own(flat, chunk)
        return
    for k in range(0, len(flat), chunk):
        yield from flow.positions(flat[k:k + chunk])
