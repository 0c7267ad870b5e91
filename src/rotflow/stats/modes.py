"""Principal modes of a cohort: PCA of the members' twists at the mean, for meshes and medial models.

Each member is a row of lengths at the mean, on which one PCA runs (:func:`pca_rows`): for shapes per
point ``(rho omega, omega x m_i + v) / sqrt(n)`` from the twist ``log(g_ki M_i^-1)`` (``theta J m_i + v``
in 2D), whose squared norm is the squared flow distance from the mean
(:func:`rotflow.stats.flow_distance`); for medial models the scaled medial twist vectors of
:mod:`rotflow.stats.medial_twists`. ``sd`` are the standard deviations over the members with the mean's
weights; a shape ``c`` standard deviations along mode ``j`` is the flow from the mean along
``c sd_j`` times the mode.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .. import se
from .distance import size

__all__ = ["Modes", "principal_modes", "mode_shape", "reconstruct"]


class Modes(NamedTuple):
    """Principal modes of a cohort's twists at its mean (:func:`principal_modes`).

    Examples
    --------
    >>> import numpy as np
    >>> from rotflow import shapes, so2
    >>> from rotflow.stats import mean_shape
    >>> a = shapes.ellipse(24)
    >>> modes = principal_modes(mean_shape(np.stack([so2.rotate(t, a) for t in (-0.1, 0.0, 0.2)])))
    >>> modes.components.shape, modes.scores.shape  # one mode (the turn) of 24 points' 2D twists
    ((1, 24, 3), (3, 1))
    """

    components: np.ndarray  #: shapes: (K, n, t) twist fields (omega, v) (t = 6 in 3D, 3 in 2D; radians, lengths); medial: (K, p) medial twist vectors; each of unit norm once scaled as the module says
    sd: np.ndarray  #: (K,) standard deviations along them (lengths)
    explained: np.ndarray  #: (K,) fraction of the total variance
    scores: np.ndarray  #: (k, K) the members' coordinates, in standard deviations
    rho: float  #: the length scale of a radian
    offset: np.ndarray  #: as one component: the weighted mean twist (zero to the mean's tolerance)


def _rot(t: int) -> int:
    return 1 if t == 3 else 3


def _scaled(twists, rho, points):
    """Shape twists ``(k, n, t)`` -> rows ``(k, n t)`` in lengths: ``(rho omega, omega x m + v) / sqrt(n)``."""
    tw = np.asarray(twists, dtype=np.float64)
    k, n, t = tw.shape
    r = _rot(t)
    y = np.empty_like(tw)
    y[..., :r] = rho * tw[..., :r]
    if t == 3:
        y[..., 1:] = tw[..., 1:] + tw[..., :1] * np.stack([-points[:, 1], points[:, 0]], axis=-1)
    else:
        y[..., 3:] = tw[..., 3:] + np.cross(tw[..., :3], points)
    return y.reshape(k, n * t) / np.sqrt(n)


def _unscaled(rows, n, t, rho, points):
    y = (np.asarray(rows) * np.sqrt(n)).reshape(rows.shape[:-1] + (n, t))
    r = _rot(t)
    out = np.empty_like(y)
    out[..., :r] = y[..., :r] / rho
    if t == 3:
        out[..., 1:] = y[..., 1:] - out[..., :1] * np.stack([-points[:, 1], points[:, 0]], axis=-1)
    else:
        out[..., 3:] = y[..., 3:] - np.cross(out[..., :3], points)
    return out


class _Rows(NamedTuple):
    """How a mean's members become rows and back (shapes or medial models)."""

    rows: np.ndarray  #: (k, p)
    unscale: object  #: rows (..., p) -> components in the kind's natural units


def _rows(mean, rho):
    from .medial import MedialMean

    if isinstance(mean, MedialMean):
        from .medial_twists import medial_scale, medial_twists

        tw = medial_twists(mean.model, mean.members, base_frames=mean.frames, frames=mean.member_frames)
        scale = medial_scale(mean.model, rho)
        return _Rows(tw * scale, lambda y: np.asarray(y) / scale)
    tw = np.asarray(mean.twists, dtype=np.float64)
    k, n, t = tw.shape
    points = np.asarray(mean.points, dtype=np.float64)
    return _Rows(_scaled(tw, rho, points), lambda y: _unscaled(np.asarray(y), n, t, rho, points))


def _default_rho(mean) -> float:
    from .medial import MedialMean, model_points

    return size(model_points(mean.model)) if isinstance(mean, MedialMean) else size(mean.points)


def pca_rows(rows, weights, n_modes: int | None = None):
    """The weighted PCA ``(axes (K, p), sd, explained, scores (k, K), offset (p,))`` of members' rows
    (lengths): orthonormal axes, each with its largest coordinate positive, scores in standard deviations,
    the offset the weighted mean row; ``n_modes`` defaults to every mode with variance (at most k - 1).
    """
    y = np.asarray(rows, dtype=np.float64)
    w = np.asarray(weights, dtype=np.float64)
    offset = w @ y
    yc = (y - offset) * np.sqrt(w)[:, None]
    _, s, vt = np.linalg.svd(yc, full_matrices=False)
    var = s**2
    total = var.sum()
    keep = int(np.sum(var > max(total, np.finfo(float).tiny) * 1e-24))
    if n_modes is not None:
        if int(n_modes) != n_modes or n_modes < 1 or n_modes > max(keep, 1):
            raise ValueError(f"n_modes: expected 1 to {max(keep, 1)} (the cohort's modes with variance), got {n_modes}")
        keep = int(n_modes)
    keep = max(keep, 1)
    sd = np.sqrt(var[:keep])
    vt = vt[:keep]
    # a deterministic sign: the largest coordinate of each mode positive
    sign = np.sign(vt[np.arange(keep), np.argmax(np.abs(vt), axis=1)])
    vt = vt * sign[:, None]
    with np.errstate(divide="ignore", invalid="ignore"):
        scores = np.where(sd > 0, ((y - offset) @ vt.T) / sd, 0.0)
    explained = var[:keep] / total if total > 0 else np.zeros(keep)
    return vt, sd, explained, scores, offset


def principal_modes(mean, n_modes: int | None = None, *, rho: float | None = None) -> Modes:
    """PCA of the members' twists at the mean (see the module).

    Parameters
    ----------
    mean : ShapeMean or MedialMean
        From :func:`rotflow.stats.mean_shape` (or any object with ``points``, ``twists`` and
        ``weights``) or :func:`rotflow.stats.mean_medial`.
    n_modes : int, optional
        Modes to keep; default all with non-zero variance (at most k - 1).
    rho : float, optional
        The length scale of a radian; default the mean's size (:func:`rotflow.stats.distance.size`
        of its points; of a medial mean's hubs and spoke ends).

    Returns
    -------
    Modes

    Raises
    ------
    ValueError
        If ``n_modes`` is not a positive integer or exceeds the members less one.

    Examples
    --------
    >>> import numpy as np
    >>> from rotflow import shapes, so2
    >>> from rotflow.stats import mean_shape
    >>> a = shapes.ellipse(24)
    >>> cohort = np.stack([so2.rotate(angle, a) for angle in (-0.2, -0.1, 0.0, 0.1, 0.3)])
    >>> modes = principal_modes(mean_shape(cohort))
    >>> len(modes.sd), round(float(modes.explained[0]), 12)  # turned copies: one mode, the turn
    (1, 1.0)
    """
    rho = _default_rho(mean) if rho is None else float(rho)
    if not (np.isfinite(rho) and rho > 0):
        raise ValueError(f"rho: expected a positive length, got {rho}")
    rows = _rows(mean, rho)
    axes, sd, explained, scores, offset = pca_rows(rows.rows, mean.weights, n_modes)
    return Modes(rows.unscale(axes), sd, explained, scores, rho, rows.unscale(offset[None])[0])


def _twist_field(modes: Modes, coefficients) -> np.ndarray:
    """``sum_j c_j sd_j components_j`` in twist units, plus the offset: ``(n, t)`` or ``(p,)``."""
    c = np.asarray(coefficients, dtype=np.float64)
    return np.tensordot(c * modes.sd[: len(c)], modes.components[: len(c)], axes=1) + modes.offset


def _shape_at(mean, field):
    """The shape (points, or a MedialModel) and its frames at a twist field from the mean."""
    from .medial import MedialMean

    if isinstance(mean, MedialMean):
        from .medial_twists import medial_from_twists

        return medial_from_twists(mean.model, field, base_frames=mean.frames)
    return se.compose_left(field, mean.frames, mean.points)[::-1]


def mode_shape(mean, modes: Modes, mode: int, sd: float) -> tuple[np.ndarray, np.ndarray]:
    """The shape ``sd`` standard deviations along ``mode``: ``exp(sd sd_j xi_j) M`` per point.

    Parameters
    ----------
    mean : ShapeMean or MedialMean
    modes : Modes
        Of that mean (:func:`principal_modes`).
    mode : int
        Mode index (0 is the first).
    sd : float
        Standard deviations (negative: the other way).

    Returns
    -------
    points : ndarray, shape (n, d), or MedialModel
        The shape: its points, or for a medial mean the model (:func:`medial_from_twists`).
    frames : ndarray, shape (n, d, d)
        Its frames (a medial model's hub frames).

    Raises
    ------
    IndexError
        If ``mode`` is not one of the modes.

    Examples
    --------
    >>> import numpy as np
    >>> from rotflow import shapes
    >>> from rotflow.stats import mean_shape
    >>> a = shapes.ellipse(24)
    >>> mean = mean_shape(np.stack([a * [1.0 + s, 1.0 - s] for s in (-0.2, 0.0, 0.2)]))
    >>> plus, _ = mode_shape(mean, principal_modes(mean), 0, 1.0)
    >>> plus.shape
    (24, 2)
    """
    if not 0 <= mode < len(modes.sd):
        raise IndexError(f"mode: expected 0 to {len(modes.sd) - 1}, got {mode}")
    c = np.zeros(mode + 1)
    c[mode] = sd
    return _shape_at(mean, _twist_field(modes, c) - modes.offset)


def reconstruct(mean, modes: Modes, member: int, n_modes: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """A member rebuilt from its first ``n_modes`` scores (all by default): exact with all modes.

    Parameters
    ----------
    mean : ShapeMean or MedialMean
    modes : Modes
        Of that mean.
    member : int
        The member's index in the cohort.
    n_modes : int, optional
        Modes used.

    Returns
    -------
    points : ndarray, shape (n, d), or MedialModel
        The member as aligned (``mean.members[member]``), up to the discarded modes.
    frames : ndarray, shape (n, d, d)
        Its frames (``mean.member_frames[member]``).

    Examples
    --------
    >>> import numpy as np
    >>> from rotflow import shapes
    >>> from rotflow.stats import mean_shape
    >>> a = shapes.ellipse(24)
    >>> mean = mean_shape(np.stack([a * [1.0 + s, 1.0 - s] for s in (-0.2, 0.0, 0.2)]))
    >>> points, _ = reconstruct(mean, principal_modes(mean), 2)
    >>> bool(np.allclose(points, mean.members[2], atol=1e-9))
    True
    """
    k = len(modes.sd) if n_modes is None else int(n_modes)
    return _shape_at(mean, _twist_field(modes, modes.scores[member, :k]))
