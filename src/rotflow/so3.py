"""Spatial rotations, SO(3), on batches of ``(..., 3, 3)`` matrices and axis-angle pairs.

Conventions: a rotation matrix holds the rotated basis vectors as columns and has det = +1; an
axis-angle pair is a unit axis ``z`` and an angle ``phi`` in [0, pi] (radians, right-hand rule).
"""

from __future__ import annotations

import numpy as np

from . import _kernels
from .tolerances import TOL

__all__ = [
    "hat",
    "matrix_from_axis_angle",
    "axis_angle_from_matrix",
    "rotate_about_axis",
    "canonical_sign",
    "nearest_rotation",
    "geodesic_angle",
]

def hat(v) -> np.ndarray:
    """Skew-symmetric matrices ``K`` with ``K @ w == cross(v, w)``.

    Parameters
    ----------
    v : array_like, shape (..., 3)
        Vectors.

    Returns
    -------
    ndarray, shape (..., 3, 3)

    Examples
    --------
    >>> import numpy as np
    >>> bool(np.allclose(hat([1.0, 2.0, 3.0]) @ [0.5, -1.0, 2.0], np.cross([1.0, 2.0, 3.0], [0.5, -1.0, 2.0])))
    True
    """
    return _kernels.logarithm.hat(np.asarray(v, dtype=np.float64))


def matrix_from_axis_angle(axis, angle) -> np.ndarray:
    """Rotation matrices by Rodrigues' formula, ``I + sin(a) K + 2 sin^2(a/2) K^2``.

    Parameters
    ----------
    axis : array_like, shape (..., 3)
        Unit rotation axes.
    angle : array_like, shape (...)
        Angles in radians (any real value; the right-hand rule about ``axis``).

    Returns
    -------
    ndarray, shape (..., 3, 3)

    Examples
    --------
    >>> import numpy as np
    >>> matrix_from_axis_angle([0, 0, 1], np.pi / 2).round(12).tolist()
    [[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]
    """
    return _kernels.exp3(np.asarray(axis, dtype=np.float64), np.asarray(angle, dtype=np.float64))


def rotate_about_axis(axis, angle, v) -> np.ndarray:
    """Rotate vectors about unit axes by angles (right-hand rule), broadcasting over the batch.

    Parameters
    ----------
    axis : array_like, shape (..., 3)
        Unit rotation axes.
    angle : array_like, shape (...)
        Angles in radians.
    v : array_like, shape (..., 3)
        Vectors to rotate.

    Returns
    -------
    ndarray, shape (..., 3)

    Examples
    --------
    >>> import numpy as np
    >>> rotate_about_axis([0, 0, 1], np.pi / 2, [1.0, 0.0, 0.0]).round(12).tolist()
    [0.0, 1.0, 0.0]
    """
    axis = np.asarray(axis, dtype=np.float64)
    v = np.asarray(v, dtype=np.float64)
    a = np.asarray(angle, dtype=np.float64)[..., None]
    c = np.cross(axis, v)
    return v + np.sin(a) * c + 2.0 * np.sin(0.5 * a) ** 2 * np.cross(axis, c)


def axis_angle_from_matrix(matrix) -> tuple[np.ndarray, np.ndarray]:
    """Axis and angle of rotation matrices (the logarithm of SO(3)), robust at 0 and at pi.

    Parameters
    ----------
    matrix : array_like, shape (..., 3, 3)
        Rotation matrices.

    Returns
    -------
    axis : ndarray, shape (..., 3)
        Unit axes. Where the angle is exactly 0 the axis is arbitrary and ``(0, 0, 1)`` is returned.
        Where the angle is pi (to rounding, :attr:`Tolerances.half_turn_skew`) the sign is
        ambiguous; the returned axis is the one whose first non-negligible component is positive
        (:func:`canonical_sign`), so that it is deterministic.
    angle : ndarray, shape (...)
        Angles in [0, pi], by atan2 of ``|skew part|`` and ``(trace - 1)/2``.

    Notes
    -----
    The skew part of ``R`` is ``sin(phi) [z]_x``; it determines the axis well while ``sin(phi)`` is
    large, and not at all at pi. Past 90 degrees (``cos(phi) <`` :attr:`Tolerances.symmetric_log_cos`)
    the axis is read instead from the symmetric part ``(R + R^T)/2 - cos(phi) I = (1 - cos phi) z z^T``,
    whose column of largest diagonal entry is parallel to ``z`` with relative accuracy of order
    machine epsilon; the skew part then only chooses the sign.

    Examples
    --------
    >>> import numpy as np
    >>> axis, angle = axis_angle_from_matrix(matrix_from_axis_angle([0, 1, 0], 3.0))
    >>> axis.round(12).tolist(), round(float(angle), 12)
    ([0.0, 1.0, 0.0], 3.0)
    >>> axis, angle = axis_angle_from_matrix(np.diag([-1.0, -1.0, 1.0]))  # exactly pi
    >>> axis.tolist(), float(angle)
    ([0.0, 0.0, 1.0], 3.141592653589793)
    """
    return _kernels.log3(np.asarray(matrix, dtype=np.float64), TOL)


def canonical_sign(axis) -> np.ndarray:
    """+1 or -1 per axis ``(..., 3)``: the sign making its first non-negligible component positive.

    "Non-negligible" means larger in magnitude than :attr:`Tolerances.canonical_component`, so
    that axes like ``(0, 1, -1)/sqrt(2)`` get the same sign whatever the rounding of their zeros.

    Parameters
    ----------
    axis : array_like, shape (..., 3)
        Axes (any length).

    Returns
    -------
    ndarray, shape (...)

    Examples
    --------
    >>> canonical_sign([[0.0, -0.6, 0.8], [1e-17, 0.6, -0.8]]).tolist()
    [-1.0, 1.0]
    """
    return _kernels.logarithm.canonical_sign(np.asarray(axis, dtype=np.float64), TOL.canonical_component)


def nearest_rotation(matrix) -> np.ndarray:
    """Project square matrices onto SO(d) by SVD (the polar factor, det fixed to +1).

    Parameters
    ----------
    matrix : array_like, shape (..., d, d)
        Square matrices.

    Returns
    -------
    ndarray, shape (..., d, d)
        The nearest rotations in the Frobenius norm (for matrices with positive determinant).

    Examples
    --------
    >>> import numpy as np
    >>> r = nearest_rotation(np.array([[1.0, 0.01], [0.0, 1.0]]))
    >>> bool(np.allclose(r @ r.T, np.eye(2))), round(float(np.linalg.det(r)), 12)
    (True, 1.0)
    """
    m = np.asarray(matrix, dtype=np.float64)
    u, _, vt = np.linalg.svd(m)
    det = np.linalg.det(u @ vt)
    u = u.copy()
    u[..., :, -1] *= np.where(det < 0, -1.0, 1.0)[..., None]
    return u @ vt


def geodesic_angle(rot0, rot1) -> np.ndarray:
    """Angle in [0, pi] of the rotation ``rot1 rot0^T`` (the geodesic distance on SO(d)), d = 2 or 3.

    Parameters
    ----------
    rot0, rot1 : array_like, shape (..., d, d)
        Rotations (broadcast against each other).

    Returns
    -------
    ndarray, shape (...)

    Examples
    --------
    >>> import numpy as np
    >>> float(geodesic_angle(np.eye(3), matrix_from_axis_angle([1, 0, 0], 0.5)))
    0.5
    """
    r0 = np.asarray(rot0, dtype=np.float64)
    r1 = np.asarray(rot1, dtype=np.float64)
    rel = r1 @ np.swapaxes(r0, -1, -2)
    if rel.shape[-1] == 2:
        return np.abs(_kernels.log2(rel))
    return axis_angle_from_matrix(rel)[1]
