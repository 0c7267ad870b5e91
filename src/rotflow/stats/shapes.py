"""The mean of a cohort of corresponding shapes (curves, meshes, point sets) along rotational flows.

Per point, the mean solves ``sum_k w_k log(g_k M^-1) = 0`` (:mod:`rotflow.stats.poses`), the members'
poses being their points with frames derived as :func:`rotflow.flow_between` derives them:
``"neighbourhood"`` (default; best-fit rotations of each vertex's neighbourhood from a reference shape,
which is moved to the mean and re-fitted until the mean stops moving, so no member is privileged),
``"normals"`` (each member's own geometric frames) or given frames. With ``align`` the mean is found
inside a generalized Procrustes loop (:mod:`rotflow.stats.procrustes`), one reference step per round.
The mean keeps the members' vertex order and faces.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .._checks import as_frames
from ..fit import Similarity
from ..notes import plural
from .. import _kernels as kernels
from ..tolerances import TOL
from .poses import barycentre, one_uniqueness_warning, cohort_points, cohort_weights
from .procrustes import change_of, procrustes

__all__ = ["ShapeMean", "mean_shape"]

class ShapeMean(NamedTuple):
    """The mean of a cohort and what it was computed from (:func:`mean_shape`).

    Examples
    --------
    >>> import numpy as np
    >>> from rotflow import shapes
    >>> mean = mean_shape(np.stack([shapes.ellipse(12), shapes.ellipse(12) + 1.0]))
    >>> mean.points.shape, mean.twists.shape, mean.iterations
    ((12, 2), (2, 12, 3), 1)
    """

    points: np.ndarray  #: (n, d) the mean shape
    frames: np.ndarray  #: (n, d, d) its frames (the identity for neighbourhood frames)
    members: np.ndarray  #: (k, n, d) the members as aligned to the mean
    member_frames: np.ndarray  #: (k, n, d, d) their frames
    twists: np.ndarray  #: (k, n, 6) or (k, n, 3): log(g_k M^-1), the flows' initial velocities
    alignments: Similarity  #: batch (k,): member -> aligned member
    weights: np.ndarray  #: (k,) normalised
    iterations: int  #: of the alignment loop (1 without alignment)


def member_rotations(ref, x, rings) -> np.ndarray:
    """Best-fit rotations ``(k, n, d, d)`` of every vertex's neighbourhood (CSR ``rings``) from ``ref`` to
    each member of ``x``, in one :func:`rotflow.frames.rotations_on_rings` pass over all members; a
    degenerate neighbourhood is refused naming the member's vertex.
    """
    from ..frames import rotations_on_rings

    k, n, d = x.shape
    indptr, cols = (np.asarray(a) for a in rings)
    nnz = int(indptr[-1])
    offsets = np.arange(k, dtype=indptr.dtype)
    big_ptr = np.append((indptr[:-1][None, :] + nnz * offsets[:, None]).ravel(), k * nnz)
    big_cols = (cols[None, :] + n * offsets.astype(cols.dtype)[:, None]).ravel()
    try:
        rot = rotations_on_rings(np.tile(ref, (k, 1)), x.reshape(k * n, d), (big_ptr, big_cols))
    except ValueError:
        for j in range(k):  # the same refusal, naming the vertex of the member
            rotations_on_rings(ref, x[j], rings)
        raise
    return rot.reshape(k, n, d, d)


def _neighbourhood_mean(x, w, rings, start, tol, max_iter, poses=None, steps=None):
    """Mean poses with neighbourhood frames, the reference moved to the mean until the two agree: stopped once
    ``c / (1 - c)`` times the last change is below the tolerance (``c`` the last ratio of changes), the barycentre
    solved loosely while the reference is far; ``steps`` caps the reference steps (one per alignment round)."""
    k, n, d = x.shape
    ref = start
    length_scale = max(float(np.abs(x).max()), np.finfo(float).tiny)
    length_tol = tol * length_scale
    spread = max(length_scale, float(np.abs(x - x.mean(axis=0)).max()))  # frechet_mean's length scale, once
    wk = w[:, None]
    previous = poses
    change = last = np.inf
    inner_tol = tol if poses is not None else max(tol, 1e-6)  # a warm start is close already
    if steps is not None:
        inner_tol = tol
    for step in range(max_iter):
        rot = member_rotations(ref, x, rings)
        m, r = barycentre(x, rot, wk, tol=inner_tol, max_iter=max_iter, start=previous, length_scale=spread)
        if steps is not None and step + 1 >= steps:
            return m, r, rot
        change = float(np.abs(m - ref).max())
        ratio = change / last if np.isfinite(last) and last > 0 else np.inf  # unknown at the first step
        bound = change * ratio / (1.0 - ratio) if ratio < 0.5 else change
        ref, previous, last = m, (m, r), change
        if bound <= length_tol or change <= length_tol:
            if inner_tol > tol:  # the last inner solve to the full tolerance, with the same frames
                m, r = barycentre(x, rot, wk, tol=tol, max_iter=max_iter, start=previous, length_scale=spread)
            return m, r, rot
        # the inner solve to a small fraction of the reference's expected error at the next step
        inner_tol = max(tol, min(inner_tol, 1e-3 * ratio * change / length_scale if ratio < 0.5 else inner_tol))
    raise ValueError(f"the mean shape did not converge in {plural(max_iter, 'iteration')} (last change {change:.3g})")


def _own_frames(x, faces, closed):
    from ..frames import curve_frames, mesh_frames

    if faces is not None:
        return np.stack([mesh_frames(p, faces) for p in x])
    if x.shape[-1] == 2:
        return np.stack([curve_frames(p, closed=closed is not False) for p in x])
    raise ValueError("frame_method='normals' needs faces for 3D points (a point set has no normals); use 'neighbourhood'")


@one_uniqueness_warning
def mean_shape(points, *, faces=None, closed: bool | None = None, frames=None, frame_method: str = "auto",
               align: str = "none", weights=None, k: int = 8, tol: float = 1e-10, max_iter: int = 100) -> ShapeMean:
    """The rotational-flow mean of corresponding shapes (see the module).

    Parameters
    ----------
    points : array_like, shape (k, n, d)
        The members' corresponding vertices (k >= 1; d = 2 curves or 3 meshes and point sets).
    faces : array_like of int, shape (m, 3), optional
        The members' shared triangles (meshes).
    closed : bool, optional
        2D curves: closed (default) or open.
    frames : array_like, shape (k, n, d, d), optional
        The members' frames, if known (columns, right-handed); otherwise derived by ``frame_method``.
    frame_method : {"auto", "neighbourhood", "normals"}
        As for :func:`rotflow.flow_between` ("auto" is its default, "neighbourhood").
    align : {"none", "translate", "rigid", "similarity"}
        The generalized Procrustes alignment of the members to the mean.
    weights : array_like, shape (k,), optional
        Non-negative member weights; equal by default.
    k : int
        Neighbours per point for 3D point sets.
    tol : float
        Convergence of the barycentre equation (radians; lengths relative to the largest coordinate)
        and of the alignments (relative to the mean's size).
    max_iter : int
        Iterations of each loop.

    Returns
    -------
    ShapeMean

    Raises
    ------
    ValueError
        On bad shapes, options or weights, degenerate neighbourhoods, or no convergence.

    Warns
    -----
    UniquenessWarning
        Once, when a member is 90 degrees or more from the mean at some point (the mean is the
        converged barycentre, not guaranteed unique; :func:`rotflow.stats.frechet_mean`).

    Examples
    --------
    >>> import numpy as np
    >>> from rotflow import shapes, so2
    >>> a = shapes.ellipse(32)
    >>> cohort = np.stack([so2.rotate(angle, a) for angle in (-0.4, 0.0, 0.4)])
    >>> mean = mean_shape(cohort)
    >>> bool(np.allclose(mean.points, a, atol=1e-9))  # turned copies average to the unturned one
    True
    """
    from ..interpolate import DEFAULT_FRAMES, FRAME_METHODS, _structure

    if frame_method not in FRAME_METHODS:
        raise ValueError(f"frame_method: expected one of {FRAME_METHODS}, got {frame_method!r}")
    x = cohort_points(points)
    kk, n, d = x.shape
    w = cohort_weights(weights, kk, n)[:, 0] if np.ndim(weights) < 2 else None
    if w is None:
        raise ValueError("weights: expected one weight per member, shape (k,)")
    method = "given" if frames is not None else (DEFAULT_FRAMES if frame_method == "auto" else frame_method)
    given = as_frames("frames", frames, (kk, n), d) if frames is not None else None
    rings = _structure(x[0], faces, closed, k)[0] if method == "neighbourhood" else None

    # the previous mean (aligned, points, frames, member frames), the alignments it was computed for
    # and whether it was solved to the full tolerance: the next one's warm start (the alignments
    # change less and less), and the answer when it was the alignment loop's last round
    last = {}

    def inner(sims, accuracy=tol, steps=None):
        aligned = sims.apply(x)
        if "out" in last:  # the previous mean, moved as the alignments moved
            step = change_of(sims, last["sims"])
            start = step.apply(last["out"][1])
            poses = (start, np.einsum("ij,njk->nik", step.rotation, last["out"][2]))
        else:
            start, poses = np.tensordot(w, aligned, axes=1), None
        if method == "neighbourhood":
            out = _neighbourhood_mean(aligned, w, rings, start, accuracy, max_iter, poses, steps)
        else:
            e = np.einsum("kij,knjl->knil", sims.rotation, given) if method == "given" else _own_frames(aligned, faces, closed)
            out = barycentre(aligned, e, w[:, None], tol=accuracy, max_iter=max_iter, start=poses) + (e,)
        # a mean to the full tolerance is final when it is the last round's (with neighbourhood frames
        # the alignment loop's convergence bound covers the reference step too: both are in its change)
        last.update(out=(aligned,) + out, sims=sims, final=accuracy <= tol)
        return (aligned,) + out

    def mean_points(sims, accuracy):
        return inner(sims, accuracy, steps=1)[1]  # one reference step per alignment round

    sims, iterations = procrustes(x, mean_points, align, w, tol=tol, max_iter=max_iter)
    if last.get("sims") is sims and last.get("final"):
        aligned, m, r, e = last["out"]  # the last round's mean, to the full tolerance already
    else:
        aligned, m, r, e = inner(sims)
    twists = kernels.relative_twists(aligned, e, m, r, TOL)
    return ShapeMean(m, r, aligned, e, twists, sims, w, iterations)
