"""Generalized Procrustes alignment around any mean: the loop :func:`mean_shape` and :func:`mean_medial` share.

Each member is aligned to the current mean by the least-squares translation, rigid motion or
similarity of its points, and the mean of the aligned members is recomputed until it stops changing.
The mean's placement is free, so after each step it is held where the last one was by one common
motion (the means are equivariant under common similarities); with similarity alignment its size is
held at the weighted geometric mean of the members' sizes. The loop starts by aligning to the first
member, solves the means loosely while the alignments move, and keeps the last round's mean, solved to
the full tolerance.
"""

from __future__ import annotations

import numpy as np

from ..fit import Similarity, fit_similarity, rotation_from_covariance
from ..notes import plural
from .distance import size

__all__: list[str] = []  # the loop of the means, not public API

ALIGN_MODES = ("none", "translate", "rigid", "similarity")


def identity(k: int, d: int) -> Similarity:
    """``k`` identity similarities in ``d`` dimensions (a batch ``(k,)``)."""
    return Similarity(np.ones(k), np.broadcast_to(np.eye(d), (k, d, d)).copy(), np.zeros((k, d)))


def _then(outer: Similarity, inner: Similarity) -> Similarity:
    """``outer o inner`` for a single ``outer`` and a batch ``inner``."""
    rot = np.einsum("ij,kjl->kil", outer.rotation, inner.rotation)
    shift = outer.scale * np.einsum("ij,kj->ki", outer.rotation, inner.translation) + outer.translation
    return Similarity(inner.scale * outer.scale, rot, shift)


def change_of(new: Similarity, old: Similarity) -> Similarity:
    """``new[0] o old[0]^-1``: the common motion between two batches of alignments, as member 0 sees it
    (applied to the previous mean it gives the next mean's start).
    """
    rt = old.rotation[0].T
    s = float(new.scale[0] / old.scale[0])
    rot = new.rotation[0] @ rt
    shift = new.translation[0] - s * rot @ old.translation[0]
    return Similarity(np.float64(s), rot, shift)


class _MemberFits:
    """:func:`rotflow.fit.fit_similarity` of the fixed members onto a changing target, with the members'
    centroids, centred points (scaled exactly by a power of two) and squared norms computed once.
    """

    def __init__(self, points, scale: bool, rotation: bool):
        self.centroids = points.mean(axis=-2)
        a0 = points - self.centroids[:, None, :]
        big = float(np.abs(a0).max(initial=0.0))
        self.shift = -int(np.frexp(big)[1])
        self.a0t = np.ascontiguousarray(np.swapaxes(np.ldexp(a0, self.shift), -1, -2))  # (k, d, n)
        self.norms = np.einsum("kdn,kdn->k", self.a0t, self.a0t) if scale else None
        self.scale, self.rotation = scale, rotation

    def onto(self, target) -> Similarity:
        k, d = self.centroids.shape
        cb = target.mean(axis=0)
        b0 = target - cb
        big = float(np.abs(b0).max(initial=0.0))
        shift = -int(np.frexp(big)[1])
        cov = self.a0t @ np.ldexp(b0, shift)  # (k, d, d): sum_n a_n b_n^T, both scaled
        rot = rotation_from_covariance(cov, check_rank=False) if self.rotation else np.broadcast_to(np.eye(d), (k, d, d)).copy()
        if self.scale:  # sum_n b_n . (R a_n) = trace(R cov), back from the two scalings
            s = np.ldexp(np.einsum("kij,kji->k", rot, cov) / self.norms, self.shift - shift)
        else:
            s = np.ones(k)
        return Similarity(s, rot, cb - s[:, None] * np.einsum("kij,kj->ki", rot, self.centroids))


def procrustes(points, mean_points, align: str, weights, *, tol: float, max_iter: int):
    """Alignments ``(similarities (k,), iterations)`` of the members' ``points (k, n, d)`` for which
    ``mean_points(similarities, accuracy) -> (n, d)`` of the aligned members is stable (``weights``, normalised, set
    the size held under similarity alignment): stopped when the mean changes by less than ``tol`` times its size or,
    converging linearly at a ratio ``c < 1/2``, is within that of its limit (``c / (1 - c)`` times the last change);
    when the last mean was computed to ``tol`` the similarities passed for it are returned, so the caller may keep
    it. ValueError on an unknown ``align``, a member whose points all coincide, or no convergence."""
    if align not in ALIGN_MODES:
        raise ValueError(f"align: expected one of {ALIGN_MODES}, got {align!r}")
    k, n, d = points.shape
    sims = identity(k, d)
    if align == "none":
        return sims, 1
    sizes = np.array([size(p) for p in points])
    if (sizes <= 0).any():
        raise ValueError(f"points: member {int(np.argmax(sizes <= 0))} has all its points at one place")
    rotation, scale = align in ("rigid", "similarity"), align == "similarity"
    target = float(np.exp(np.average(np.log(sizes), weights=weights))) if scale else None
    fits = _MemberFits(points, scale, rotation)
    m = points[0]  # the first alignment is to the first member (a straight-line Procrustes start was measured: no round fewer)
    change = np.inf
    accuracy = max(tol, 1e-6)  # inexact means while the alignments move (each a fraction of the last change)
    for iterations in range(1, max_iter + 1):
        used, exact = fits.onto(m), accuracy <= tol
        new = mean_points(used, accuracy)
        hold = fit_similarity(new, m, scale=False, rotation=rotation)
        sims, new = _then(hold, used), hold.apply(new)
        if target is not None:
            c, f = new.mean(axis=0), target / size(new)
            about = Similarity(np.float64(f), np.eye(d), (1.0 - f) * c)
            sims, new = _then(about, sims), about.apply(new)
        last, change = change, (float(np.abs(new - m).max()) if iterations > 1 else np.inf)
        m = new
        scale_m = max(size(m), np.finfo(float).tiny)
        # linear convergence: with c the last ratio of changes, the mean is within c / (1 - c) times
        # the last change of where it converges
        ratio = change / last if np.isfinite(last) and last > 0 else np.inf
        bound = change * ratio / (1.0 - ratio) if ratio < 0.5 else change
        if min(change, bound) <= tol * scale_m:
            # a mean computed to ``tol`` is final as it is: its alignments are returned as used for
            # it (the drift that the hold would take back is below the tolerance), so the caller
            # can keep it instead of computing it again
            return (used if exact else sims), iterations
        if np.isfinite(change):
            accuracy = max(tol, min(accuracy, 1e-2 * change / scale_m))
            if ratio < 0.5 and change * ratio * ratio / (1.0 - ratio) <= tol * scale_m:
                accuracy = tol  # the next round is expected to be the last: its mean to the full tolerance
    raise ValueError(f"the alignment did not converge in {plural(max_iter, 'iteration')} (last change {change:.3g})")
