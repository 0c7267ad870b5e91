"""The paper's frame at each medial atom (section 2.3): ``e1`` along ``U+1 - U-1``, ``e2`` along ``dx/du``
made orthogonal to e1, ``e3 = e1 x e2``; frames hold these as COLUMNS and are right-handed. The
fallbacks where a choice vanishes (below :attr:`~rotflow.tolerances.Tolerances.degenerate_length`) are
in docs/medial.md; atoms that are one point (the radial layout's spine) share one frame.
"""

from __future__ import annotations

import numpy as np

from ..tolerances import TOL
from .model import MedialModel

__all__ = ["medial_frames"]


def lattice_derivatives(model: MedialModel) -> tuple[np.ndarray, np.ndarray]:
    """``dx/du`` and ``dx/dv`` ``(n, 3)`` at every hub by finite differences per grid step: ``u`` along the
    second grid axis and, for a lattice, ``v`` along the first (central inside, one-sided at the ends);
    cyclic central differences across the lines of a radial model; zero along an axis of size 1.
    """
    a, b = model.grid
    x = model.hubs.reshape(a, b, 3)
    # u runs along the second grid axis; v along the first (cyclic across the lines of a radial model)
    dxdu = np.gradient(x, axis=1, edge_order=1) if b > 1 else np.zeros_like(x)
    if model.layout == "radial":
        dxdv = 0.5 * (np.roll(x, -1, axis=0) - np.roll(x, 1, axis=0))
    else:
        dxdv = np.gradient(x, axis=0, edge_order=1) if a > 1 else np.zeros_like(x)
    return dxdu.reshape(-1, 3), dxdv.reshape(-1, 3)


def medial_frames(model: MedialModel) -> np.ndarray:
    """Frames ``(n, 3, 3)`` (columns e1, e2, e3) of the model's atoms, by section 2.3.

    ``e1`` is ``U+1 - U-1`` normalized, ``e2`` is ``dx/du`` (:func:`lattice_derivatives`) minus its
    component along e1, normalized, and ``e3 = e1 x e2``; the fallbacks of docs/medial.md
    apply where these vanish, and atoms that are one point share the frame of their
    :meth:`~rotflow.medial.MedialModel.spine_twins` atom.

    Parameters
    ----------
    model : MedialModel
        The model whose atoms get frames.

    Returns
    -------
    ndarray, shape (n, 3, 3)
        Right-handed orthonormal frames, basis vectors as columns, in atom order.

    Raises
    ------
    ValueError
        If an atom's up and down spokes coincide and the lattice gives no sheet normal there.

    Examples
    --------
    >>> import numpy as np
    >>> from rotflow.medial import ellipsoid_model
    >>> f = medial_frames(ellipsoid_model(3, 5))
    >>> f.shape, bool(abs(np.linalg.det(f) - 1).max() < 1e-12)
    ((15, 3, 3), True)
    """
    one = (a[None] for a in (model.hubs, model.up_dirs, model.down_dirs, model.up_lengths, model.down_lengths))
    try:
        return medial_frames_stack(model, *one)[0]
    except ValueError as exc:  # one model: its atom, not "member 0"
        raise ValueError(str(exc).removeprefix("member 0, ")) from None


def medial_frames_stack(model: MedialModel, hubs, up_dirs, down_dirs, up_lengths, down_lengths) -> np.ndarray:
    """:func:`medial_frames` of k models of ``model``'s structure at once from their stacked arrays (each
    member's degeneracy threshold from its own size), for the cohort means of :mod:`rotflow.stats`.
    """
    hubs = np.asarray(hubs, dtype=np.float64)
    up, down = np.asarray(up_dirs, dtype=np.float64), np.asarray(down_dirs, dtype=np.float64)
    ul, dl = np.asarray(up_lengths, dtype=np.float64), np.asarray(down_lengths, dtype=np.float64)
    k, n = hubs.shape[:2]
    # each member's size: the largest extent of its hubs and up and down ends
    every = np.concatenate([hubs, hubs + ul[..., None] * up, hubs + dl[..., None] * down], axis=1)
    span = np.ptp(every, axis=1).max(axis=1)
    eps = (TOL.degenerate_length * np.where(span > 0, span, 1.0))[:, None]  # (k, 1)
    a, b = model.grid
    x = hubs.reshape(k, a, b, 3)
    dxdu = np.gradient(x, axis=2, edge_order=1) if b > 1 else np.zeros_like(x)
    if model.layout == "radial":
        dxdv = 0.5 * (np.roll(x, -1, axis=1) - np.roll(x, 1, axis=1))
    else:
        dxdv = np.gradient(x, axis=1, edge_order=1) if a > 1 else np.zeros_like(x)
    dxdu, dxdv = dxdu.reshape(k, n, 3), dxdv.reshape(k, n, 3)
    diff = up - down
    e1 = diff.copy()
    weak = np.linalg.norm(diff, axis=-1) <= TOL.degenerate_length * 2.0
    if weak.any():
        normal = np.cross(dxdu[weak], dxdv[weak])
        side = np.sign(np.sum(normal * up[weak], axis=-1))
        normal *= np.where(side < 0, -1.0, 1.0)[:, None]
        small = np.linalg.norm(normal, axis=-1) <= np.broadcast_to(eps, (k, n))[weak] ** 2
        if small.any():
            j, i = (int(v[np.argmax(small)]) for v in np.nonzero(weak))
            raise ValueError(f"member {j}, atom {i}: its up and down spokes coincide and the lattice gives no sheet normal there")
        e1[weak] = normal
    e1 /= np.linalg.norm(e1, axis=-1, keepdims=True)

    def orth(v):
        return v - np.sum(v * e1, axis=-1, keepdims=True) * e1

    e2 = orth(dxdu)
    bad = np.linalg.norm(e2, axis=-1) <= eps
    if bad.any():
        e2[bad] = orth(dxdv)[bad]
        bad = np.linalg.norm(e2, axis=-1) <= eps
    if bad.any():
        axis = np.eye(3)[np.argmin(np.abs(e1[bad]), axis=-1)]
        e2[bad] = axis - np.sum(axis * e1[bad], axis=-1, keepdims=True) * e1[bad]
    e2 /= np.linalg.norm(e2, axis=-1, keepdims=True)
    e3 = np.cross(e1, e2)
    frames = np.stack([e1, e2, e3], axis=-1)
    return frames[:, model.spine_twins()]
