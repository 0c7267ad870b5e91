"""Medial models as vectors at a base model: the coordinates in which MedialFlow moves on straight lines.

The *medial twist* of a model ``A`` at a base ``B`` collects the initial velocities of
:class:`~rotflow.medial.MedialFlow`'s paths from ``B`` to ``A``: per atom the hub's ``omega_i`` (radians)
and ``u_i = omega_i x m_i + v_i`` (a length), per spoke ``log_mu(R_A^T u_A)`` on the unit sphere in the
hub frame and ``log(l_A / l_B)``, per crest spoke the offset's change in the frame. Along the flow each
grows linearly in ``t``. Scaled (``rho`` on angles and log ratios, all over ``sqrt(n)``) the squared
norm is

    |y|^2 = (1/n) [ sum_atoms (L_i^2 + rho^2 phi_i^2)
                    + rho^2 sum_spokes (theta_s^2 + log^2(l_A / l_B)) + sum_crest |o_A - o_B|^2 ]

:func:`medial_distance` is that norm (symmetric, zero only for equal models, rigid-invariant, scaled
with the models; not a metric). The PCA of these vectors at the mean gives a medial cohort's modes, and
:func:`medial_from_twists` maps a vector back to a model exactly.
"""

from __future__ import annotations

import numpy as np

from .. import _kernels as kernels
from ..tolerances import TOL
from .. import se
from .distance import size

__all__ = ["medial_twists", "medial_from_twists", "medial_distance"]


def medial_parts(n: int, m: int) -> dict:
    """Slices ``{name: (slice, shape, is_angle)}`` of the parts of a medial twist vector of ``n`` atoms and
    ``m`` crest spokes, in order omega, velocity, up, down, crest, up_log, down_log, crest_log, offsets
    (``is_angle``: radians or log ratios, scaled by rho).
    """
    shapes = [("omega", (n, 3), True), ("velocity", (n, 3), False), ("up", (n, 3), True), ("down", (n, 3), True),
              ("crest", (m, 3), True), ("up_log", (n,), True), ("down_log", (n,), True), ("crest_log", (m,), True),
              ("offsets", (m, 3), False)]
    out, at = {}, 0
    for name, shape, angle in shapes:
        width = int(np.prod(shape))
        out[name] = (slice(at, at + width), shape, angle)
        at += width
    return out


def medial_scale(base, rho: float) -> np.ndarray:
    """The factors ``(p,)`` that turn a medial twist vector into lengths per atom: ``rho`` on angles and
    log ratios, 1 on lengths, all over ``sqrt(n)``; ``rho`` must be a positive finite length.
    """
    if not (np.isfinite(rho) and rho > 0):
        raise ValueError(f"rho: expected a positive length, got {rho}")
    n, m = base.n_atoms, len(base.crest_atoms)
    parts = medial_parts(n, m)
    out = np.empty(parts["offsets"][0].stop)
    for sl, _, angle in parts.values():
        out[sl] = rho if angle else 1.0
    return out / np.sqrt(n)


def _sphere_log(mu, u):
    """``log_mu(u)`` on the unit sphere, ``(..., 3)``: the tangent at mu toward u of norm the angle."""
    c = np.sum(u * mu, axis=-1)
    perp = u - c[..., None] * mu
    s = np.linalg.norm(perp, axis=-1)
    theta = np.arctan2(s, c)
    factor = np.where(s > 0, theta / np.where(s > 0, s, 1.0), 1.0)
    return factor[..., None] * perp


def _sphere_exp(mu, t):
    """``exp_mu(t)`` on the unit sphere (``t`` tangent at mu)."""
    a = np.linalg.norm(t, axis=-1)
    with np.errstate(invalid="ignore"):  # sin(inf); the division is guarded
        sinc = np.where(a > 0, np.sin(a) / np.where(a > 0, a, 1.0), 1.0)
    u = np.cos(a)[..., None] * mu + sinc[..., None] * t
    return u / np.linalg.norm(u, axis=-1, keepdims=True)


def _frames(model, frames):
    from ..medial.frames import medial_frames

    return medial_frames(model) if frames is None else np.asarray(frames, dtype=np.float64)


def medial_twists(base, models, *, base_frames=None, frames=None) -> np.ndarray:
    """The medial twist vectors ``(k, p)`` of ``models`` at ``base`` (see the module; natural units).

    Parameters
    ----------
    base : MedialModel
        The base (the mean of a cohort, or the first model of a pair).
    models : sequence of MedialModel
        Models of ``base``'s structure (crest order matched by atom).
    base_frames : array_like, shape (n, 3, 3), optional
        The base's hub frames (a mean's are its barycentre frames, :attr:`MedialMean.frames`); by
        default its medial frames.
    frames : array_like, shape (k, n, 3, 3), optional
        The models' hub frames; by default their medial frames.

    Returns
    -------
    ndarray, shape (k, p)
        Laid out as :func:`medial_parts` says: radians, lengths and log ratios.

    Raises
    ------
    ValueError
        If a model does not correspond to ``base``.

    Examples
    --------
    >>> import numpy as np
    >>> from rotflow.medial import ellipsoid_model
    >>> a = ellipsoid_model(3, 5)
    >>> bool(np.abs(medial_twists(a, [a])).max() < 1e-12)  # a model at itself: zero
    True
    """
    from .medial import stack, stack_frames

    models = list(models)
    for j, mm in enumerate(models):
        diff = base.same_structure(mm)
        if diff is not None:
            raise ValueError(f"model {j} does not correspond to the base: {diff}")
    models = [mm.in_crest_order_of(base) for mm in models]
    c = stack(models)
    e = stack_frames(base, c) if frames is None else np.asarray(frames, dtype=np.float64)
    r = _frames(base, base_frames)
    ca = base.crest_atoms
    k, n, m = len(models), base.n_atoms, len(ca)
    xi = kernels.relative_twists(c["hubs"], e, base.hubs, r, TOL)  # (k, n, 6): (omega, v)
    omega = xi[..., :3]
    parts = medial_parts(n, m)
    out = np.empty((k, parts["offsets"][0].stop))

    def put(name, value):
        out[:, parts[name][0]] = value.reshape(k, -1)

    put("omega", omega)
    put("velocity", np.cross(omega, base.hubs) + xi[..., 3:])
    local = lambda fr, v: np.einsum("...ji,...j->...i", fr, v)  # noqa: E731  E^T v
    for key, fr, rb in (("up", e, r), ("down", e, r), ("crest", e[:, ca], r[ca])):
        mu = local(rb, getattr(base, f"{key}_dirs"))
        put(key, _sphere_log(mu[None], local(fr, c[f"{key}_dirs"])))
        put(f"{key}_log", np.log(c[f"{key}_lengths"]) - np.log(getattr(base, f"{key}_lengths")))
    put("offsets", local(e[:, ca], c["crest_bases"] - c["hubs"][:, ca]) - local(r[ca], base.crest_bases - base.hubs[ca])[None])
    return out


def medial_from_twists(base, twists, *, base_frames=None):
    """The model a medial twist vector stands for at ``base``: the inverse of :func:`medial_twists`.

    Parameters
    ----------
    base : MedialModel
    twists : array_like, shape (p,)
        A medial twist vector (natural units), as :func:`medial_twists` gives.
    base_frames : array_like, shape (n, 3, 3), optional
        The base's hub frames, as for :func:`medial_twists`.

    Returns
    -------
    model : MedialModel
        Of ``base``'s structure and meta.
    frames : ndarray, shape (n, 3, 3)
        Its hub frames (the poses': they equal the model's medial frames when it was built by
        :func:`medial_twists` with those).

    Examples
    --------
    >>> import numpy as np
    >>> from rotflow.medial import bend_model, ellipsoid_model
    >>> a = ellipsoid_model(3, 5)
    >>> b = bend_model(a, 0.4)
    >>> back, _ = medial_from_twists(a, medial_twists(a, [b])[0])
    >>> bool(np.abs(back.hubs - b.hubs).max() < 1e-12)
    True
    """
    y = np.asarray(twists, dtype=np.float64)
    r = _frames(base, base_frames)
    ca = base.crest_atoms
    n, m = base.n_atoms, len(ca)
    parts = medial_parts(n, m)
    get = lambda name: y[parts[name][0]].reshape(parts[name][1])  # noqa: E731
    omega = get("omega")
    v = get("velocity") - np.cross(omega, base.hubs)
    frames, hubs = se.compose_left(np.concatenate([omega, v], axis=1), r, base.hubs)
    local = lambda fr, vec: np.einsum("...ji,...j->...i", fr, vec)  # noqa: E731
    out = lambda fr, vec: np.einsum("...ij,...j->...i", fr, vec)  # noqa: E731
    fields = {"hubs": hubs}
    for key, fr, rb in (("up", frames, r), ("down", frames, r), ("crest", frames[ca], r[ca])):
        mu = local(rb, getattr(base, f"{key}_dirs"))
        fields[f"{key}_dirs"] = out(fr, _sphere_exp(mu, get(key)))
        fields[f"{key}_lengths"] = getattr(base, f"{key}_lengths") * np.exp(get(f"{key}_log"))
    offsets = local(r[ca], base.crest_bases - base.hubs[ca]) + get("offsets")
    fields["crest_bases"] = hubs[ca] + out(frames[ca], offsets)
    return base.copy(**fields), frames


def medial_distance(a, b, rho: float | None = None) -> float:
    """The distance of two medial models: the scaled norm of ``b``'s medial twist at ``a`` (see the module).

    Parameters
    ----------
    a, b : MedialModel
        Of one structure (crest order matched by atom).
    rho : float, optional
        The length scale of a radian; default the root mean square of the two models' sizes
        (:func:`rotflow.stats.distance.size` of hubs and spoke ends).

    Returns
    -------
    float

    Raises
    ------
    ValueError
        If the models do not correspond, or ``rho`` is not positive.

    Examples
    --------
    >>> import numpy as np
    >>> from rotflow.medial import ellipsoid_model
    >>> a = ellipsoid_model(3, 5)
    >>> round(medial_distance(a, a.transformed(np.eye(3), (3.0, 4.0, 0.0))), 12)  # a translation by 5
    5.0
    """
    from .medial import model_points

    if rho is None:
        rho = float(np.sqrt(0.5 * (size(model_points(a)) ** 2 + size(model_points(b)) ** 2)))
    y = medial_twists(a, [b])[0] * medial_scale(a, rho)
    return float(np.linalg.norm(y))
