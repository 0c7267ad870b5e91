"""Correspondence of closed curves: arclength resampling and the best cyclic shift. rotflow never
reorders vertices itself; these return a curve or a re-indexing for the user to apply.
"""

from __future__ import annotations

import numpy as np

from ._checks import as_points, same_shape
from .fit import rotation_from_covariance

__all__ = ["resample_closed", "best_cyclic_shift"]


def resample_closed(points, n: int) -> np.ndarray:
    """A closed polyline resampled to ``n`` points evenly spaced in arclength (closing segment included), starting at point 0.

    Parameters
    ----------
    points : array_like, shape (m, d)
    n : int
        Output points, at least 3.

    Examples
    --------
    >>> resample_closed([[0, 0], [2, 0], [2, 2], [0, 2]], 8).tolist()[:3]
    [[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]]
    """
    p = as_points("points", points)
    if p.ndim != 2 or len(p) < 3:
        raise ValueError(f"points: a closed curve needs shape (m, d) with m >= 3, got {p.shape}")
    if int(n) < 3:
        raise ValueError(f"n: expected at least 3 points, got {n}")
    loop = np.vstack([p, p[:1]])
    seg = np.linalg.norm(np.diff(loop, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    if s[-1] <= 0:
        raise ValueError("points: the curve has zero length")
    target = np.linspace(0.0, s[-1], int(n), endpoint=False)
    return np.stack([np.interp(target, s, loop[:, k]) for k in range(p.shape[1])], axis=1)


def best_cyclic_shift(points0, points1, *, allow_reverse: bool = True) -> tuple[np.ndarray, float]:
    """``(order, residual)``: ``points1[order]`` is the cyclic (or reversed) shift best matching ``points0`` after rigid alignment.

    All shifts are scored at once by FFT cross-correlation; ``residual`` is the RMS distance.

    Parameters
    ----------
    points0, points1 : array_like, shape (n, d)
    allow_reverse : bool
        Also try ``points1`` traversed the other way.

    Examples
    --------
    >>> import numpy as np
    >>> from rotflow import shapes
    >>> a = shapes.bladder(40)
    >>> order, res = best_cyclic_shift(a, np.roll(a, 7, axis=0))
    >>> int(order[0]), bool(res < 1e-9)
    (7, True)
    """
    a = as_points("points0", points0)
    b = as_points("points1", points1, dim=a.shape[-1])
    same_shape("points0", a, "points1", b)
    n, d = a.shape
    a = a - a.mean(axis=0)
    b = b - b.mean(axis=0)
    candidates = [(False, b)] + ([(True, b[::-1])] if allow_reverse else [])
    best = None
    fa = np.fft.rfft(a, axis=0)
    for reverse, bb in candidates:
        fb = np.fft.rfft(bb, axis=0)
        # cov[s, p, q] = sum_i a[i, p] * bb[(i + s) % n, q]
        cov = np.fft.irfft(np.conj(fa)[:, :, None] * fb[:, None, :], n=n, axis=0)
        rot = rotation_from_covariance(cov, check_rank=False)
        score = np.einsum("spq,sqp->s", rot, cov)  # trace(R cov)
        s = int(np.argmax(score))
        idx = (np.arange(n) + s) % n
        order = (n - 1 - idx) if reverse else idx
        # the winner is scored directly: base - 2 score cancels to ~eps * base
        moved = a @ np.swapaxes(rot[s], -1, -2)
        res = float(np.sum((moved - b[order]) ** 2))
        if best is None or res < best[0]:
            best = (res, order)
    return best[1], float(np.sqrt(best[0] / n))
