"""A distance between shapes from their rotational flows.

Each oriented point's flow is a helix (an arc in 2D) of length ``L_i`` turning its frame by ``phi_i``;
with a length scale ``rho``, ``d^2 = mean_i (L_i^2 + rho^2 phi_i^2)`` (``rho phi`` is the arc a point at
distance ``rho`` from the axis travels, so both terms are lengths). The default ``rho`` is the shapes'
size, the RMS distance of the points from their centroid averaged in squares over the two shapes (or a
whole cohort, so that one matrix uses one scale). Symmetric, zero only for equal poses, rigid-invariant
and scaled with the shapes; not a metric (no bi-invariant metric exists on SE(3)).
"""

from __future__ import annotations

import numpy as np

from .. import se

__all__ = ["path_lengths", "flow_distance"]


def size(points) -> float:
    """Root mean square distance of the points ``(..., n, d)`` from their centroid (over a whole stack)."""
    p = np.asarray(points, dtype=np.float64)
    c = p - p.mean(axis=-2, keepdims=True)
    return float(np.sqrt(np.mean(np.sum(c * c, axis=-1))))


def path_lengths(points0, frames0, points1, frames1) -> tuple[np.ndarray, np.ndarray]:
    """Per oriented point, the length ``|omega x x0 + v|`` of its rotational-flow path and the angle ``|omega|``
    its frame turns, ``(omega, v) = log(g1 g0^-1)``.

    Parameters
    ----------
    points0, points1 : array_like, shape (..., d)
    frames0, frames1 : array_like, shape (..., d, d)
        The poses at the two ends (frames as columns, right-handed).

    Returns
    -------
    lengths : ndarray, shape (...)
    angles : ndarray, shape (...)
        In [0, pi].

    Examples
    --------
    A half turn about the origin: the half circle of radius 1.

    >>> import numpy as np
    >>> from rotflow import so2
    >>> lengths, angles = path_lengths([[1.0, 0.0]], np.eye(2), [[-1.0, 0.0]], so2.matrix_from_angle(np.pi))
    >>> round(float(lengths[0]), 12), round(float(angles[0]), 12)
    (3.14159265359, 3.14159265359)
    """
    x0 = np.asarray(points0, dtype=np.float64)
    xi = se.relative_twists(frames1, points1, frames0, x0)
    if xi.shape[-1] == 3:
        theta = xi[..., 0]
        r = np.stack([-x0[..., 1], x0[..., 0]], axis=-1)  # J x0
        return np.linalg.norm(theta[..., None] * r + xi[..., 1:], axis=-1), np.abs(theta)
    omega = xi[..., :3]
    return np.linalg.norm(np.cross(omega, x0) + xi[..., 3:], axis=-1), np.linalg.norm(omega, axis=-1)


def distance_from_lengths(lengths, angles, rho: float, weights=None) -> float:
    """``sqrt(mean_i (L_i^2 + rho^2 phi_i^2))``, optionally weighted per point; ``rho`` must be a
    non-negative finite length.
    """
    if not (np.isfinite(rho) and rho >= 0):
        raise ValueError(f"rho: expected a non-negative length, got {rho}")
    sq = np.asarray(lengths, dtype=np.float64) ** 2 + (rho * np.asarray(angles, dtype=np.float64)) ** 2
    w = None if weights is None else np.asarray(weights, dtype=np.float64)
    return float(np.sqrt(np.average(sq, weights=w)))


def flow_distance(points0, frames0, points1, frames1, *, rho: float | None = None) -> float:
    """The flow distance between two oriented point sets (see the module).

    Parameters
    ----------
    points0, points1 : array_like, shape (n, d)
    frames0, frames1 : array_like, shape (n, d, d)
        Corresponding poses (a single ``(d, d)`` frame is broadcast).
    rho : float, optional
        The length scale; default the two shapes' size (:func:`size`, root mean square of both).

    Returns
    -------
    float

    Examples
    --------
    >>> import numpy as np
    >>> a = np.array([[1.0, 0.0], [-1.0, 0.0]])
    >>> flow_distance(a, np.eye(2), a + [3.0, 4.0], np.eye(2))  # a translation by 5
    5.0
    """
    p0 = np.asarray(points0, dtype=np.float64)
    p1 = np.asarray(points1, dtype=np.float64)
    if rho is None:
        rho = float(np.sqrt(0.5 * (size(p0) ** 2 + size(p1) ** 2)))
    lengths, angles = path_lengths(p0, frames0, p1, frames1)
    return distance_from_lengths(lengths, angles, rho)
