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
    v : array_like, shape (..., 3)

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
    """Unit axes ``(..., 3)`` and angles in [0, pi] of rotation matrices (the logarithm of SO(3)), robust at 0 and pi.

    At angle 0 the axis is ``(0, 0, 1)``; at pi it has :func:`canonical_sign`. Past 90 degrees the axis
    is read from the symmetric part (docs/method.md, "The logarithm").

    Parameters
    ----------
    matrix : array_like, shape (..., 3, 3)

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
    """+1 or -1 per axis: the sign making its first component above :attr:`Tolerances.canonical_component` positive.

    Parameters
    ----------
    axis : array_like, shape (..., 3)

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
