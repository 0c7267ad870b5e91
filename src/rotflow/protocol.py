"""The :class:`Flow` protocol every consumer may use: ``dim``, ``positions(t)`` (``(n, d)`` or ``(T, n, d)``), ``frames(t)``.

Optionally ``iter_positions(times, chunk)``; every flow keeps the contract of tests/test_flow_contract.py.
"""

from __future__ import annotations

from typing import Iterator, Protocol, runtime_checkable

import numpy as np

from ._times import check_chunk

__all__ = ["Flow", "iter_positions"]


@runtime_checkable
class Flow(Protocol):
    """A flow of oriented points; check with ``isinstance(obj, Flow)``.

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
        """Positions at a float t or at times; the shapes exactly at 0 and 1.

        Parameters
        ----------
        t : float or array_like, shape (T,)

        Examples
        --------
        >>> import numpy as np
        >>> from rotflow import StraightFlow
        >>> StraightFlow([[0.0, 0.0]], np.eye(2), [[2.0, 0.0]], np.eye(2)).positions(0.5).tolist()
        [[1.0, 0.0]]
        """

    def frames(self, t) -> np.ndarray:
        """Frames at a float t or at times (columns, right-handed); exact at 0 and 1.

        Parameters
        ----------
        t : float or array_like, shape (T,)

        Examples
        --------
        >>> import numpy as np
        >>> from rotflow import StraightFlow
        >>> StraightFlow([[0.0, 0.0]], np.eye(2), [[2.0, 0.0]], np.eye(2)).frames([0.0, 1.0]).shape
        (2, 1, 2, 2)
        """


def iter_positions(flow: Flow, times, chunk: int = 64) -> Iterator[np.ndarray]:
    """Yield ``flow.positions(t)`` per time, at most ``chunk`` in memory: the flow's own ``iter_positions`` if it has one, else ``positions`` in blocks.

    Parameters
    ----------
    flow : Flow
    times : array_like, shape (T,)
        Times.
    chunk : int
        Times evaluated together.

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
