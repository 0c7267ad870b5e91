"""Planar rotations, SO(2), on batches of angles and ``(..., 2, 2)`` matrices.

Conventions: a rotation matrix holds the rotated basis vectors as columns; angles are in radians,
signed, counter-clockwise positive, and wrapped into (-pi, pi].
"""

from __future__ import annotations

import numpy as np

from . import _kernels

__all__ = ["wrap_angle", "matrix_from_angle", "angle_from_matrix", "relative_angle", "rotate", "perp"]


def wrap_angle(angle) -> np.ndarray:
    """Wrap angles into (-pi, pi].

    Parameters
    ----------
    angle : array_like, shape (...)

    Examples
    --------
    >>> import numpy as np
    >>> wrap_angle([-np.pi, 3 * np.pi / 2, 0.5]).round(6).tolist()
    [3.141593, -1.570796, 0.5]
    """
    a = np.asarray(angle, dtype=np.float64)
    w = np.remainder(a + np.pi, 2 * np.pi) - np.pi  # in [-pi, pi)
    return np.where(w <= -np.pi, w + 2 * np.pi, w)


def matrix_from_angle(angle) -> np.ndarray:
    """Rotation matrices ``[[cos a, -sin a], [sin a, cos a]]``.

    Parameters
    ----------
    angle : array_like, shape (...)

    Examples
    --------
    >>> import numpy as np
    >>> matrix_from_angle(np.pi / 2).round(12).tolist()
    [[0.0, -1.0], [1.0, 0.0]]
    """
    return _kernels.exp2(np.asarray(angle, dtype=np.float64))


def angle_from_matrix(matrix) -> np.ndarray:
    """Signed angle in (-pi, pi] of rotation matrices, by atan2 (the logarithm of SO(2)).

    Parameters
    ----------
    matrix : array_like, shape (..., 2, 2)
        Rotations; ``atan2(R10 - R01, R00 + R11)`` averages small non-orthogonality.

    Examples
    --------
    >>> import numpy as np
    >>> float(angle_from_matrix(matrix_from_angle(-2.0)))
    -2.0
    >>> float(angle_from_matrix(-np.eye(2)))  # a half turn is +pi, never -pi
    3.141592653589793
    """
    return _kernels.log2(np.asarray(matrix, dtype=np.float64))


def relative_angle(frames0, frames1) -> np.ndarray:
    """Signed angle theta in (-pi, pi] of the rotation ``E1 E0^T`` carrying frames0 onto frames1.

    Parameters
    ----------
    frames0, frames1 : array_like, shape (..., 2, 2)

    Examples
    --------
    >>> round(float(relative_angle(matrix_from_angle(0.25), matrix_from_angle(1.0))), 12)
    0.75
    """
    e0 = np.asarray(frames0, dtype=np.float64)
    e1 = np.asarray(frames1, dtype=np.float64)
    return angle_from_matrix(e1 @ np.swapaxes(e0, -1, -2))


def perp(v) -> np.ndarray:
    """Vectors rotated counter-clockwise by 90 degrees: ``(x, y) -> (-y, x)``.

    Parameters
    ----------
    v : array_like, shape (..., 2)

    Examples
    --------
    >>> perp([[1.0, 0.0], [0.0, 2.0]]).tolist()
    [[-0.0, 1.0], [-2.0, 0.0]]
    """
    v = np.asarray(v, dtype=np.float64)
    return np.stack([-v[..., 1], v[..., 0]], axis=-1)


def rotate(angle, v) -> np.ndarray:
    """Rotate vectors counter-clockwise by angles (broadcast over the batch).

    Parameters
    ----------
    angle : array_like, shape (...)
    v : array_like, shape (..., 2)

    Examples
    --------
    >>> import numpy as np
    >>> rotate(np.pi / 2, [1.0, 0.0]).round(12).tolist()
    [0.0, 1.0]
    """
    a = np.asarray(angle, dtype=np.float64)[..., None]
    v = np.asarray(v, dtype=np.float64)
    return np.cos(a) * v + np.sin(a) * perp(v)
