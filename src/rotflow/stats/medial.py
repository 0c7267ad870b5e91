"""The mean of a cohort of medial models (m-reps, s-reps), consistent with their interpolation.

As :class:`~rotflow.medial.flow.MedialFlow` interpolates, the mean takes the exponential barycentre of
the hub poses with their frames (:func:`rotflow.stats.frechet_mean`), the spherical Fréchet mean of
each spoke direction in its hub frame, the geometric mean of lengths and the mean crest offset in the
frame; so the mean of two models is ``MedialFlow(a, b).model(0.5)``. Models are aligned, if asked, by
their hubs and spoke ends (:mod:`rotflow.stats.procrustes`).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .poses import barycentre, one_uniqueness_warning, cohort_weights
from ..notes import plural
from .procrustes import procrustes

__all__ = ["MedialMean", "mean_medial"]


class MedialMean(NamedTuple):
    """The mean model of a cohort and what it was computed from (:func:`mean_medial`).

    Examples
    --------
    >>> from rotflow.medial import bend_model, ellipsoid_model
    >>> a = ellipsoid_model(3, 5)
    >>> result = mean_medial([a, bend_model(a, 0.2)])
    >>> result.model.grid, len(result.members), result.weights.tolist()
    ((3, 5), 2, [0.5, 0.5])
    """

    model: object  #: the mean MedialModel (the first member's layout, grid, crest order and meta)
    members: list  #: the members as aligned, in the first member's crest order
    alignments: object  #: Similarity batch (k,): member -> aligned member
    weights: np.ndarray  #: (k,) normalised
    iterations: int
    frames: np.ndarray  #: (n, 3, 3) the mean's hub frames (the hub poses' barycentre; the mean directions are in them)
    member_frames: np.ndarray  #: (k, n, 3, 3) the aligned members' medial frames


def sphere_mean(vectors, weights, *, tol: float = 1e-13, max_iter: int = 100) -> np.ndarray:
    """The weighted Fréchet mean on the unit sphere of each column of ``vectors (k, m, 3)``, to ``tol``
    radians; refused when a member is 90 degrees or more from the mean (no unique mean).
    """
    u = np.asarray(vectors, dtype=np.float64)
    w = np.asarray(weights, dtype=np.float64)
    mu = np.einsum("k,kmi->mi", w, u)
    norm = np.linalg.norm(mu, axis=-1, keepdims=True)
    mu = np.where(norm > 1e-8, mu / np.where(norm > 0, norm, 1.0), u[0])
    for _ in range(max_iter):
        c = np.einsum("kmi,mi->km", u, mu)
        perp = u - c[..., None] * mu
        s = np.linalg.norm(perp, axis=-1)
        theta = np.arctan2(s, c)
        with np.errstate(invalid="ignore", divide="ignore"):
            factor = np.where(s > 0, theta / s, 1.0)
        step = np.einsum("k,km,kmi->mi", w, factor, perp)
        size = np.linalg.norm(step, axis=-1)
        direction = step / np.where(size > 0, size, 1.0)[:, None]
        mu = np.cos(size)[:, None] * mu + np.sin(size)[:, None] * direction
        mu /= np.linalg.norm(mu, axis=-1, keepdims=True)
        if size.max() <= tol:
            break
    else:
        raise ValueError(f"the spoke directions' mean did not converge in {plural(max_iter, 'iteration')}")
    far = np.einsum("kmi,mi->km", u, mu) <= 0
    if far.any():
        member, place = np.unravel_index(int(np.argmax(far)), far.shape)
        raise ValueError(f"spoke {place} of member {member} is 90 degrees or more from the mean direction: no unique mean")
    return mu


def model_points(model) -> np.ndarray:
    """The points ``(3 n + m, 3)`` by which a medial model is aligned: hubs, then up, down and crest spoke ends."""
    return np.concatenate([model.hubs, model.up_ends(), model.down_ends(), model.crest_ends()])


#: the arrays of a medial model that vary over a cohort (stacked with a leading member axis)
FIELDS = ("hubs", "up_dirs", "down_dirs", "crest_dirs", "up_lengths", "down_lengths", "crest_lengths", "crest_bases")


def stack(models) -> dict:
    """The members' :data:`FIELDS` stacked with a leading member axis (one structure, one crest order)."""
    return {f: np.stack([getattr(m, f) for m in models]) for f in FIELDS}


def moved(cohort: dict, sims) -> dict:
    """The stacked members moved by a batch of similarities, as :meth:`MedialModel.transformed` moves one
    model (points move, directions turn, lengths scale).
    """
    r, t, sc = sims.rotation, sims.translation, np.asarray(sims.scale, dtype=np.float64).reshape(-1)
    turn = lambda v: np.einsum("kij,kmj->kmi", r, v)  # noqa: E731
    out = {f: turn(cohort[f]) for f in ("up_dirs", "down_dirs", "crest_dirs")}
    out.update({f: sc[:, None, None] * turn(cohort[f]) + t[:, None, :] for f in ("hubs", "crest_bases")})
    out.update({f: sc[:, None] * cohort[f] for f in ("up_lengths", "down_lengths", "crest_lengths")})
    return out


def stack_points(cohort: dict) -> np.ndarray:
    """:func:`model_points` of every stacked member: ``(k, 3 n + m, 3)``."""
    h = cohort["hubs"]
    return np.concatenate([h, h + cohort["up_lengths"][..., None] * cohort["up_dirs"],
                           h + cohort["down_lengths"][..., None] * cohort["down_dirs"],
                           cohort["crest_bases"] + cohort["crest_lengths"][..., None] * cohort["crest_dirs"]], axis=1)


def stack_frames(first, cohort: dict) -> np.ndarray:
    """The stacked members' medial frames ``(k, n, 3, 3)`` (:func:`rotflow.medial.frames.medial_frames_stack`)."""
    from ..medial.frames import medial_frames_stack

    return medial_frames_stack(first, cohort["hubs"], cohort["up_dirs"], cohort["down_dirs"],
                               cohort["up_lengths"], cohort["down_lengths"])


def _local(e, v):
    return np.einsum("kmji,kmj->kmi", e, v)  # E^T v: frame coordinates


def _mean_of(first, cohort, w, tol, max_iter, start=None):
    """The mean's fields, its hub frames and the members' frames, from stacked members."""
    ca = first.crest_atoms
    frames = stack_frames(first, cohort)
    hubs, mean_frames = barycentre(cohort["hubs"], frames, w[:, None], tol=tol, max_iter=max_iter, start=start)
    out = lambda e, v: np.einsum("mij,mj->mi", e, v)  # noqa: E731
    fields = {"hubs": hubs}
    for key, fr, mf in (("up", frames, mean_frames), ("down", frames, mean_frames),
                        ("crest", frames[:, ca], mean_frames[ca])):
        fields[f"{key}_dirs"] = out(mf, sphere_mean(_local(fr, cohort[f"{key}_dirs"]), w))
        fields[f"{key}_lengths"] = np.exp(np.einsum("k,km->m", w, np.log(cohort[f"{key}_lengths"])))
    offsets = _local(frames[:, ca], cohort["crest_bases"] - cohort["hubs"][:, ca])
    fields["crest_bases"] = hubs[ca] + out(mean_frames[ca], np.einsum("k,kmi->mi", w, offsets))
    return fields, mean_frames, frames


@one_uniqueness_warning
def mean_medial(models, weights=None, *, align: str = "none", tol: float = 1e-12, max_iter: int = 100) -> MedialMean:
    """The mean of corresponding medial models (see the module).

    Parameters
    ----------
    models : sequence of MedialModel
        Same layout, grid and crest atoms (crest order may differ; it is matched by atom).
    weights : array_like, shape (k,), optional
        Non-negative member weights; equal by default.
    align : {"none", "translate", "rigid", "similarity"}
        Generalized Procrustes alignment by hubs and spoke ends.
    tol, max_iter
        Convergence of the means and of the alignment.

    Returns
    -------
    MedialMean

    Raises
    ------
    ValueError
        If the models do not correspond (naming the member), on bad weights, or when the members
        are too spread for a unique mean.

    Examples
    --------
    >>> import numpy as np
    >>> from rotflow.medial import MedialFlow, bend_model, ellipsoid_model
    >>> a = ellipsoid_model(3, 5)
    >>> b = bend_model(a, 0.4)
    >>> mean = mean_medial([a, b]).model
    >>> bool(np.allclose(mean.hubs, MedialFlow(a, b).model(0.5).hubs, atol=1e-10))  # the flow's midpoint
    True
    """
    models = list(models)
    if not models:
        raise ValueError("models: the cohort is empty")
    first = models[0]
    members = [first]
    for j, m in enumerate(models[1:], start=1):
        diff = first.same_structure(m)
        if diff is not None:
            raise ValueError(f"member {j} does not correspond to member 0: {diff}")
        members.append(m.in_crest_order_of(first))
    w = cohort_weights(weights, len(members), 1)[:, 0]
    cohort = stack(members)
    last = {}  # the previous mean's hub poses: the next one's warm start

    def mean_points(sims, accuracy):
        fields, mean_frames, _ = _mean_of(first, moved(cohort, sims), w, max(tol, accuracy), max_iter, last.get("start"))
        last["start"] = (fields["hubs"], mean_frames)
        return stack_points({f: v[None] for f, v in fields.items()})[0]

    sims, iterations = procrustes(stack_points(cohort), mean_points, align, w, tol=max(tol, 1e-10), max_iter=max_iter)
    aligned = moved(cohort, sims) if align != "none" else cohort
    fields, mean_frames, member_frames = _mean_of(first, aligned, w, tol, max_iter, last.get("start"))
    models = members if align == "none" else [first.copy(**{f: aligned[f][j] for f in FIELDS}) for j in range(len(members))]
    return MedialMean(first.copy(**fields), models, sims, w, iterations, mean_frames, member_frames)
