"""The exponential and logarithm of SE(2) and SE(3) on batches of poses, in closed form.

A pose is a point ``x`` with a frame ``E`` (basis vectors as columns, right-handed): the rigid motion
``g = [[E, x], [0, 1]]``. Its logarithm is the twist ``xi = (omega, v)`` with ``g = exp([[K, v], [0, 0]])``,
laid out as scipy's ``RigidTransform.as_exp_coords`` (3D ``(omega, v)``, 2D ``(theta, v_x, v_y)``).
The rotational flow is ``g_t = exp(t log(g1 g0^-1)) g0``.
"""

from __future__ import annotations

import numpy as np

from ._kernels import se as _se
from .tolerances import TOL

__all__ = ["log", "exp", "relative_twists", "compose_left"]


def log(frames, points) -> np.ndarray:
    """Twists ``(omega, v)``, shape (..., 6) or (..., 3), of poses: the logarithm of SE(d).

    Parameters
    ----------
    frames : array_like, shape (..., d, d)
    points : array_like, shape (..., d)

    Examples
    --------
    >>> import numpy as np
    >>> from rotflow import so3
    >>> xi = log(so3.matrix_from_axis_angle([0.0, 0.0, 1.0], np.pi / 2), [1.0, 0.0, 0.0])
    >>> xi.round(12).tolist()  # a quarter turn about z, and the v that sweeps the point there
    [0.0, 0.0, 1.570796326795, 0.785398163397, -0.785398163397, 0.0]
    """
    return _se.log(np.asarray(frames, dtype=np.float64), np.asarray(points, dtype=np.float64), TOL)


def exp(twists) -> tuple[np.ndarray, np.ndarray]:
    """Poses ``(frames, points)`` of twists: the exponential of SE(d).

    Parameters
    ----------
    twists : array_like, shape (..., 6) or (..., 3)

    Examples
    --------
    >>> import numpy as np
    >>> r, x = exp(log(np.eye(3), [1.0, 2.0, 3.0]))  # a pure translation
    >>> r.tolist() == np.eye(3).tolist(), x.tolist()
    (True, [1.0, 2.0, 3.0])
    """
    return _se.exp(np.asarray(twists, dtype=np.float64))


def relative_twists(frames, points, ref_frames, ref_points) -> np.ndarray:
    """``log(g M^-1)`` of poses ``g`` relative to reference poses ``M`` (broadcast): the flow's initial velocity.

    Parameters
    ----------
    frames, points : array_like, shapes (..., d, d) and (..., d)
    ref_frames, ref_points : array_like, shapes (..., d, d) and (..., d)

    Examples
    --------
    >>> import numpy as np
    >>> relative_twists(np.eye(2), [3.0, 1.0], np.eye(2), [1.0, 1.0]).tolist()  # a translation by (2, 0)
    [0.0, 2.0, 0.0]
    """
    f64 = np.float64
    return _se.relative(np.asarray(frames, dtype=f64), np.asarray(points, dtype=f64), np.asarray(ref_frames, dtype=f64),
                        np.asarray(ref_points, dtype=f64), TOL)


def compose_left(twists, frames, points) -> tuple[np.ndarray, np.ndarray]:
    """``exp(xi) M``: the poses reached from ``M`` along the twists (the rotational flow at t = 1).

    Parameters
    ----------
    twists : array_like, shape (..., 6) or (..., 3)
    frames, points : array_like, shapes (..., d, d) and (..., d)

    Examples
    --------
    >>> import numpy as np
    >>> e, x = compose_left([0.0, 2.0, 0.0], np.eye(2), [1.0, 1.0])
    >>> x.tolist()
    [3.0, 1.0]
    """
    return _se.compose_left(np.asarray(twists, dtype=np.float64), np.asarray(frames, dtype=np.float64),
                            np.asarray(points, dtype=np.float64))
