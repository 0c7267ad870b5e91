"""The exponential and logarithm of SE(2) and SE(3) on batches of poses, in closed form.

A pose is a point ``x`` with a frame ``E`` (basis vectors as columns, right-handed): the rigid motion
``g = [[E, x], [0, 1]]``. Its logarithm is the twist ``xi = (omega, v)`` with ``g = exp([[K, v], [0, 0]])``,
``K`` the generator of the rotation (3D: ``K = hat(omega)``, ``omega`` the rotation vector; 2D:
``K = theta J``), laid out as scipy's ``RigidTransform.as_exp_coords``: 3D ``(omega_x, omega_y, omega_z,
v_x, v_y, v_z)``, 2D ``(theta, v_x, v_y)``. Then ``x = V(omega) v`` with

* 3D: ``V = I + B K + C K^2``, ``B = (1 - cos t) / t^2``, ``C = (t - sin t) / t^3``, ``t = |omega|``;
  ``V^-1 = I - K / 2 + D K^2``, ``D = (1 - t sin t / (2 (1 - cos t))) / t^2`` (``1 - cos t`` as
  ``2 sin^2(t / 2)``, which does not cancel);
* 2D: ``V = a I + b J``, ``a = sin t / t``, ``b = (1 - cos t) / t``, ``V^-1 = (a I - b J) / (a^2 + b^2)``.

Below ``t = 1e-4`` the coefficients are their Taylor series (truncation below 1e-17). The rotational
flow of :mod:`rotflow.flow` is ``g_t = exp(t log(g1 g0^-1)) g0`` in these terms.
"""

from __future__ import annotations

import numpy as np

from . import so2, so3

__all__ = ["log", "exp", "relative_twists", "compose_left"]

_SMALL = 1e-4


def _coefficients_3d(t: np.ndarray):
    """``A = sin t / t``, ``B``, ``C``, ``D`` of the module's formulas, series below ``_SMALL``."""
    small = t < _SMALL
    ts = np.where(small, 1.0, t)  # no 0/0 where the series is used
    t2 = t * t
    a = np.where(small, 1.0 - t2 / 6.0, np.sin(ts) / ts)
    b = np.where(small, 0.5 - t2 / 24.0, 0.5 * (np.sin(0.5 * ts) / (0.5 * ts)) ** 2)  # (1 - cos t) / t^2, no cancellation
    c = np.where(small, 1.0 / 6.0 - t2 / 120.0, (ts - np.sin(ts)) / ts**3)
    # D = (1 - A / (2 B)) / t^2 (and C) lose digits as t falls, but they multiply K^2 (of size t^2),
    # so their contribution to v or x stays accurate to rounding of |x|
    d = np.where(small, 1.0 / 12.0 + t2 / 720.0, (1.0 - a / (2.0 * np.where(small, 1.0, b))) / ts**2)
    return a, b, c, d


def _coefficients_2d(t: np.ndarray):
    small = np.abs(t) < _SMALL
    ts = np.where(small, 1.0, t)
    t2 = t * t
    a = np.where(small, 1.0 - t2 / 6.0, np.sin(ts) / ts)
    b = np.where(small, t / 2.0 - t * t2 / 24.0, 2.0 * np.sin(0.5 * ts) ** 2 / ts)
    return a, b


def log(frames, points) -> np.ndarray:
    """Twists ``(omega, v)`` of poses: the logarithm of SE(d).

    Parameters
    ----------
    frames : array_like, shape (..., d, d)
        Rotations (columns are the frame's axes), d = 2 or 3.
    points : array_like, shape (..., d)
        Translations.

    Returns
    -------
    ndarray, shape (..., 6) in 3D, (..., 3) in 2D
        The twists, rotation part first; the rotation angle is in [0, pi] (3D, with the axis of
        :func:`rotflow.so3.axis_angle_from_matrix` at pi) or (-pi, pi] (2D).

    Examples
    --------
    >>> import numpy as np
    >>> from rotflow import so3
    >>> xi = log(so3.matrix_from_axis_angle([0.0, 0.0, 1.0], np.pi / 2), [1.0, 0.0, 0.0])
    >>> xi.round(12).tolist()  # a quarter turn about z, and the v that sweeps the point there
    [0.0, 0.0, 1.570796326795, 0.785398163397, -0.785398163397, 0.0]
    """
    r = np.asarray(frames, dtype=np.float64)
    x = np.asarray(points, dtype=np.float64)
    if r.shape[-1] == 2:
        theta = so2.angle_from_matrix(r)
        a, b = _coefficients_2d(theta)
        jx = so2.perp(x)
        v = (a[..., None] * x - b[..., None] * jx) / (a * a + b * b)[..., None]
        return np.concatenate([theta[..., None], v], axis=-1)
    axis, angle = so3.axis_angle_from_matrix(r)
    omega = axis * angle[..., None]
    _, _, _, d = _coefficients_3d(angle)
    kx = np.cross(omega, x)
    v = x - 0.5 * kx + d[..., None] * np.cross(omega, kx)
    return np.concatenate([omega, v], axis=-1)


def exp(twists) -> tuple[np.ndarray, np.ndarray]:
    """Poses ``(frames, points)`` of twists: the exponential of SE(d).

    Parameters
    ----------
    twists : array_like, shape (..., 6) or (..., 3)
        ``(omega, v)`` as :func:`log` returns them (any rotation angle).

    Returns
    -------
    frames : ndarray, shape (..., d, d)
    points : ndarray, shape (..., d)

    Examples
    --------
    >>> import numpy as np
    >>> r, x = exp(log(np.eye(3), [1.0, 2.0, 3.0]))  # a pure translation
    >>> r.tolist() == np.eye(3).tolist(), x.tolist()
    (True, [1.0, 2.0, 3.0])
    """
    xi = np.asarray(twists, dtype=np.float64)
    if xi.shape[-1] == 3:
        theta, v = xi[..., 0], xi[..., 1:]
        a, b = _coefficients_2d(theta)
        return so2.matrix_from_angle(theta), a[..., None] * v + b[..., None] * so2.perp(v)
    omega, v = xi[..., :3], xi[..., 3:]
    t = np.linalg.norm(omega, axis=-1)
    _, b, c, _ = _coefficients_3d(t)
    axis = np.where((t > 0)[..., None], omega / np.where(t > 0, t, 1.0)[..., None], [0.0, 0.0, 1.0])
    kv = np.cross(omega, v)
    x = v + b[..., None] * kv + c[..., None] * np.cross(omega, kv)
    return so3.matrix_from_axis_angle(axis, t), x


def relative_twists(frames, points, ref_frames, ref_points) -> np.ndarray:
    """``log(g M^-1)`` of poses ``g`` relative to reference poses ``M``, broadcast.

    ``g M^-1`` has the rotation ``E R^T`` and translation ``x - E R^T m``; its twist is the
    initial velocity (in space coordinates) of the rotational flow from ``M`` to ``g``.

    Parameters
    ----------
    frames, points : array_like, shapes (..., d, d) and (..., d)
        The poses ``g``.
    ref_frames, ref_points : array_like, shapes (..., d, d) and (..., d)
        The references ``M`` (``R`` and ``m``), broadcast against ``g``.

    Returns
    -------
    ndarray, shape (..., 6) or (..., 3)

    Examples
    --------
    >>> import numpy as np
    >>> relative_twists(np.eye(2), [3.0, 1.0], np.eye(2), [1.0, 1.0]).tolist()  # a translation by (2, 0)
    [0.0, 2.0, 0.0]
    """
    e = np.asarray(frames, dtype=np.float64)
    r = np.asarray(ref_frames, dtype=np.float64)
    x = np.asarray(points, dtype=np.float64)
    m = np.asarray(ref_points, dtype=np.float64)
    batch = np.broadcast_shapes(e.shape[:-2], r.shape[:-2], x.shape[:-1], m.shape[:-1])
    d = x.shape[-1]
    rel = np.broadcast_to(e @ np.swapaxes(r, -1, -2), batch + (d, d))
    shift = np.broadcast_to(x - np.einsum("...ij,...j->...i", rel, m), batch + (d,))
    return log(rel, shift)


def compose_left(twists, frames, points) -> tuple[np.ndarray, np.ndarray]:
    """``exp(xi) M``: the poses reached from ``M`` along the twists (the rotational flow at t = 1).

    Parameters
    ----------
    twists : array_like, shape (..., 6) or (..., 3)
    frames, points : array_like, shapes (..., d, d) and (..., d)
        The poses ``M``.

    Returns
    -------
    frames : ndarray, shape (..., d, d)
    points : ndarray, shape (..., d)

    Examples
    --------
    >>> import numpy as np
    >>> e, x = compose_left([0.0, 2.0, 0.0], np.eye(2), [1.0, 1.0])
    >>> x.tolist()
    [3.0, 1.0]
    """
    dr, dx = exp(twists)
    e = np.asarray(frames, dtype=np.float64)
    x = np.asarray(points, dtype=np.float64)
    return dr @ e, np.einsum("...ij,...j->...i", dr, x) + dx
