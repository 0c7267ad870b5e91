"""The sampled form of a dense map: a displacement on a regular, axis-aligned grid in world coordinates."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

__all__ = ["FieldGrid"]


class FieldGrid(NamedTuple):
    """A map ``phi`` of 3D space sampled as displacements ``phi(y) - y`` on a regular grid.

    Node ``(i, j, k)`` is at ``origin + (i, j, k) * spacing``; between nodes the displacement is
    trilinear, outside the grid ``phi`` is the affine map ``far`` (the identity for a still far field).

    Examples
    --------
    >>> import numpy as np
    >>> g = FieldGrid(np.zeros(3), np.ones(3), np.zeros((2, 2, 2, 3)), np.eye(4))
    >>> g.shape, g.node(1, 1, 0).tolist()
    ((2, 2, 2), [1.0, 1.0, 0.0])
    """

    origin: np.ndarray  #: (3,) world coordinates of node (0, 0, 0)
    spacing: np.ndarray  #: (3,) node spacing along each world axis (positive)
    values: np.ndarray  #: (nx, ny, nz, 3) displacement phi(y) - y at the nodes (world units)
    far: np.ndarray  #: (4, 4) the affine map phi outside the grid (homogeneous, acting on columns)

    @property
    def shape(self) -> tuple[int, int, int]:
        """The number of nodes along each axis."""
        return tuple(int(s) for s in self.values.shape[:3])

    def node(self, i, j, k) -> np.ndarray:
        """World coordinates of node ``(i, j, k)``.

        Parameters
        ----------
        i, j, k : int or array_like of int

        Returns
        -------
        ndarray, shape (..., 3)

        Examples
        --------
        >>> import numpy as np
        >>> FieldGrid(np.ones(3), np.full(3, 0.5), np.zeros((2, 2, 2, 3)), np.eye(4)).node(1, 0, 1).tolist()
        [1.5, 1.0, 1.5]
        """
        idx = np.stack(np.broadcast_arrays(i, j, k), axis=-1).astype(np.float64)
        return np.asarray(self.origin, dtype=np.float64) + idx * np.asarray(self.spacing, dtype=np.float64)
