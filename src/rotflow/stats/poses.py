"""The mean of oriented points: the exponential (bi-invariant) barycentre of poses in SE(d).

The mean ``M`` of poses ``g_k`` with weights ``w_k`` solves ``sum_k w_k log(g_k M^-1) = 0`` (the
flows' initial velocities cancel; invariant under left and right rigid motions). It is found per point
by the fixed-point iteration ``M <- exp(sum_k w_k log(g_k M^-1)) M`` from the chordal mean
(:func:`rotflow._kernels.barycentre`). The mean is guaranteed unique only with every member within
90 degrees of it; beyond, the converged barycentre is returned with a :class:`UniquenessWarning`.
"""

from __future__ import annotations

import functools
import threading
import warnings

import numpy as np

from .. import _kernels as kernels
from .._checks import as_frames
from ..so3 import geodesic_angle, nearest_rotation
from ..notes import Note, plural
from ..tolerances import TOL
from .. import se

__all__ = ["frechet_mean", "barycentre_residual", "UniquenessWarning"]


class UniquenessWarning(Note):
    """The mean converged, but a member lies 90 degrees or more from it: another barycentre may exist.

    A :class:`rotflow.notes.Note` (a :class:`UserWarning` the command line prints as one note line).

    Examples
    --------
    >>> issubclass(UniquenessWarning, UserWarning)
    True
    """


_held = threading.local()  # inside one_uniqueness_warning: the last barycentre's warning, or None


def one_uniqueness_warning(f):
    """Decorate a function that solves many barycentres (a mean inside an alignment loop) so that it
    raises at most one :class:`UniquenessWarning`: the last barycentre's, i.e. its result's.
    """

    @functools.wraps(f)
    def wrapper(*args, **kwargs):
        if getattr(_held, "stack", None) is None:
            _held.stack = []
        _held.stack.append(None)
        try:
            out = f(*args, **kwargs)
        finally:
            message = _held.stack.pop()
        if message is not None:
            _warn(message)
        return out

    return wrapper


def _warn(message: str) -> None:
    stack = getattr(_held, "stack", None)
    if stack:
        stack[-1] = message
    else:
        warnings.warn(UniquenessWarning(message), stacklevel=4)


def cohort_points(points) -> np.ndarray:
    """``points`` as a checked float64 array ``(k, n, d)``, d = 2 or 3 (the message names the member)."""
    x = np.asarray(points, dtype=np.float64)
    if x.ndim != 3 or x.shape[-1] not in (2, 3):
        raise ValueError(f"points: expected an array (k members, n points, d = 2 or 3), got shape {x.shape}")
    if x.shape[0] == 0 or x.shape[1] == 0:
        raise ValueError(f"points: the cohort is empty (shape {x.shape})")
    if not np.isfinite(x).all():
        idx = np.argwhere(~np.isfinite(x))[0]
        raise ValueError(f"points: non-finite coordinate at member {idx[0]}, point {idx[1]}")
    return x


def cohort_weights(weights, k: int, n: int) -> np.ndarray:
    """Weights ``(k,)`` or ``(k, n)`` checked and normalised per point, as ``(k, 1)`` or ``(k, n)``."""
    if weights is None:
        return np.full((k, 1), 1.0 / k)
    w = np.asarray(weights, dtype=np.float64)
    if w.shape == (k,):
        w = w[:, None]
    elif w.shape != (k, n):
        raise ValueError(f"weights: expected shape ({k},) or ({k}, {n}), got {w.shape}")
    if not np.isfinite(w).all() or (w < 0).any():
        raise ValueError("weights: must be finite and non-negative")
    top = w.max(axis=0)
    if (top <= 0).any():
        raise ValueError(f"weights: all zero at point {int(np.argmax(top <= 0))}")
    w = w / top  # relative weights first: the sum of 1e308 and 1e308 is inf, and w / inf is 0
    return w / w.sum(axis=0)


def _members(points, frames, weights):
    x = cohort_points(points)
    k, n, d = x.shape
    return x, as_frames("frames", frames, (k, n), d), cohort_weights(weights, k, n)


def barycentre_residual(points, frames, mean_points, mean_frames, weights=None) -> np.ndarray:
    """``sum_k w_k log(g_k M^-1)`` per point: zero at the exponential barycentre.

    Parameters
    ----------
    points : array_like, shape (k, n, d)
        The members' points.
    frames : array_like, shape (k, n, d, d)
        Their frames (columns, right-handed).
    mean_points : array_like, shape (n, d)
    mean_frames : array_like, shape (n, d, d)
        The candidate mean ``M``.
    weights : array_like, shape (k,) or (k, n), optional
        Non-negative weights (normalised per point); equal by default.

    Returns
    -------
    ndarray, shape (n, 6) in 3D, (n, 3) in 2D
        The weighted mean twist, rotation part first (radians, then lengths).

    Raises
    ------
    ValueError
        On shapes that do not match or invalid frames or weights.

    Examples
    --------
    >>> import numpy as np
    >>> x = np.array([[[0.0, 0.0]], [[2.0, 0.0]]])
    >>> barycentre_residual(x, np.broadcast_to(np.eye(2), (2, 1, 2, 2)), [[1.0, 0.0]], [np.eye(2)]).tolist()
    [[0.0, 0.0, 0.0]]
    """
    x, e, w = _members(points, frames, weights)
    m = np.asarray(mean_points, dtype=np.float64)
    r = np.asarray(mean_frames, dtype=np.float64)
    if m.shape != x.shape[1:] or r.shape != e.shape[1:]:
        raise ValueError(f"mean: expected points {x.shape[1:]} and frames {e.shape[1:]}, got {m.shape} and {r.shape}")
    return np.einsum("kn,kni->ni", w, se.relative_twists(e, x, r, m))


def frechet_mean(points, frames, weights=None, *, tol: float = 1e-12, max_iter: int = 100,
                 max_angle: float = np.pi / 2, start=None) -> tuple[np.ndarray, np.ndarray]:
    """The exponential barycentre of each point's poses over a cohort (see the module).

    Parameters
    ----------
    points : array_like, shape (k, n, d)
        Corresponding points of the k members, d = 2 or 3.
    frames : array_like, shape (k, n, d, d)
        Their frames: basis vectors as columns, right-handed, orthonormal.
    weights : array_like, shape (k,) or (k, n), optional
        Non-negative weights of the members (per member, or per member and point), normalised per
        point; equal by default.
    tol : float
        Convergence: the barycentre equation's residual below ``tol`` in radians and ``tol`` times the
        largest coordinate in lengths, at every point.
    max_iter : int
        Iterations before giving up (the iteration converges linearly, in about 5 to 20 steps for
        members within 90 degrees of each other).
    max_angle : float
        The radius (radians of rotation from the mean) within which the mean is guaranteed unique:
        default 90 degrees. A member beyond it is not refused: the converged barycentre is returned
        with a :class:`UniquenessWarning` naming the point and the member.
    start : tuple of ndarray, optional
        ``(points (n, d), frames (n, d, d))`` to start the iteration from (a previous mean); by default
        the chordal mean.

    Returns
    -------
    points : ndarray, shape (n, d)
    frames : ndarray, shape (n, d, d)
        The mean pose of each point. For two members it is the rotational flow's midpoint; for
        identical members, that member.

    Raises
    ------
    ValueError
        On bad shapes, non-finite values, invalid frames or weights, or when the iteration does not
        converge (naming the point).

    Warns
    -----
    UniquenessWarning
        When the iteration converged but a member is ``max_angle`` or more from the mean (naming the
        point, the member and its angle): the barycentre is returned, but it may not be unique.

    Examples
    --------
    Two oriented points: the mean is the rotational flow's midpoint (on the arc, not the chord).

    >>> import numpy as np
    >>> from rotflow import RotationalFlow, so2
    >>> x = np.array([[[1.0, 0.0]], [[0.0, 1.0]]])
    >>> e = np.stack([np.eye(2), so2.matrix_from_angle(np.pi / 2)])[:, None]
    >>> mean, frames = frechet_mean(x, e)
    >>> mean.round(12).tolist(), RotationalFlow(x[0], e[0], x[1], e[1]).positions(0.5).round(12).tolist()
    ([[0.707106781187, 0.707106781187]], [[0.707106781187, 0.707106781187]])

    Members beyond the guaranteed radius: the barycentre is still returned, with a warning.

    >>> import warnings
    >>> e3 = np.stack([so2.matrix_from_angle(a) for a in (0.0, 1.2, -2.0)])[:, None]
    >>> with warnings.catch_warnings(record=True) as caught:
    ...     warnings.simplefilter("always")
    ...     mean, frames = frechet_mean(np.zeros((3, 1, 2)), e3)
    >>> print(caught[0].message)
    member 2 is 99.3 degrees from the mean at point 0, beyond the 90 degrees within which every member must lie for the mean to be guaranteed unique (the iteration converged; the barycentre is returned, but another may exist)
    """
    x, e, w = _members(points, frames, weights)
    return barycentre(x, e, w, tol=tol, max_iter=max_iter, max_angle=max_angle, start=start)


def barycentre(x, e, w, *, tol: float, max_iter: int, max_angle: float = np.pi / 2,
               start=None, length_scale: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """:func:`frechet_mean` of checked arrays ``x (k, n, d)``, rotations ``e (k, n, d, d)`` and weights
    ``w (k, 1) or (k, n)`` normalised per point; lengths converge to ``tol`` times ``length_scale`` (by
    default the largest coordinate or the cohort's largest deviation from its mean point, if larger).
    """
    k, n, d = x.shape
    # lengths converge relative to the coordinates (their rounding) or the cohort's spread, if larger
    if length_scale is None:
        length_scale = max(float(np.abs(x).max()), float(np.abs(x - x.mean(axis=0)).max()))
    length_tol = tol * max(length_scale, np.finfo(float).tiny)
    # start: the chordal mean (weighted mean of the matrices, projected on SO(d)) and the mean point
    if start is None:
        m = np.einsum("kn,kni->ni", w, x) if w.shape[1] > 1 else np.tensordot(w[:, 0], x, axes=1)
        r = nearest_rotation(np.einsum("kn,knij->nij", w, e) if w.shape[1] > 1 else np.tensordot(w[:, 0], e, axes=1))
    else:
        m = np.asarray(start[0], dtype=np.float64).reshape(n, d)
        r = np.asarray(start[1], dtype=np.float64).reshape(n, d, d)
    out = kernels.barycentre(x, e, w, m, r, tol, length_tol, max_iter, TOL)
    if not out.converged.all():
        worst = int(np.argmin(out.converged))
        spread = float(np.degrees(geodesic_angle(e[:1, worst], e[:, worst]).max()))
        raise ValueError(f"the mean did not converge in {plural(max_iter, 'iteration')} at point {worst} (its members' frames "
                         f"are up to {spread:.1f} degrees from the first member's: too spread for a mean; if they "
                         "are placed or turned differently, align them first, e.g. align='rigid')")
    m, r = out.points, out.frames
    # uniqueness is guaranteed with every member within max_angle of the mean: beyond, say so
    message = None
    if (out.max_angle >= max_angle).any():
        angle = geodesic_angle(r[None], e)  # (k, n): each member's turn from the mean
        far = angle >= max_angle
        if far.any():
            member, point = np.unravel_index(int(np.argmax(np.where(far, angle, -1.0))), angle.shape)
            others = int(far.sum()) - 1
            more = (f"; {others} more member-point pair{'s lie' if others > 1 else ' lies'} beyond it" if others else "")
            message = (f"member {member} is {np.degrees(angle[member, point]):.1f} degrees from the mean at point "
                       f"{point}, beyond the {np.degrees(max_angle):.0f} degrees within which every member must lie "
                       f"for the mean to be guaranteed unique (the iteration converged; the barycentre is returned, "
                       f"but another may exist{more})")
    if message is not None:
        _warn(message)
    elif getattr(_held, "stack", None):
        _held.stack[-1] = None  # this result is within the radius: an earlier solve's warning is void
    return m, r
