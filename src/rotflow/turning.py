"""Which way to turn near a half turn: each connected group of near-pi vertices turns the same way (docs/method.md, "Half turns")."""

from __future__ import annotations

import numpy as np

from .neighbours import adjacency
from .so3 import canonical_sign
from .tolerances import TOL

__all__: list[str] = []


def _groups(ambiguous: np.ndarray, edges) -> tuple[np.ndarray, int, np.ndarray]:
    """The ambiguous vertices, the number of connected groups among them (only they enter the graph) and each one's group."""
    idx = np.flatnonzero(ambiguous)
    if len(idx) == 0:  # the common case: no half turn, and no scipy.sparse to import
        return idx, 0, idx
    from scipy.sparse.csgraph import connected_components

    e = np.asarray(edges, dtype=np.int64).reshape(-1, 2)
    e = e[ambiguous[e[:, 0]] & ambiguous[e[:, 1]]]
    local = np.full(len(ambiguous), -1, dtype=np.int64)
    local[idx] = np.arange(len(idx))
    ncomp, labels = connected_components(adjacency(local[e], len(idx)), directed=False)
    return idx, ncomp, labels


def consistent_turning(angles, edges, axes=None, near_pi: float | None = None):
    """``(angles, axes)`` with the turning of near-half-turn vertices made to agree across ``edges``, each the same rotation:
    flipped vertices get ``theta - 2 pi sign(theta)`` (2D, ``axes`` omitted and returned None) or ``2 pi - phi`` about ``-z``
    (3D unit axes); the band below pi is ``near_pi`` wide, default :attr:`Tolerances.near_pi`."""
    near_pi = TOL.near_pi if near_pi is None else float(near_pi)
    ang = np.asarray(angles, dtype=np.float64)  # copied below only where a vertex flips: the common case copies nothing
    n = len(ang)
    if axes is None:
        ambiguous = np.abs(ang) > np.pi - near_pi
        idx, ncomp, lab = _groups(ambiguous, edges)
        a = ang[idx]
        vote = np.bincount(lab, weights=(np.pi - np.abs(a)) * np.sign(a), minlength=ncomp)
        direction = np.where(vote < 0, -1.0, 1.0)[lab]
        flip = np.sign(a) != direction  # a != 0: ambiguous angles are near pi
        ang = ang.copy()
        ang[idx[flip]] -= 2 * np.pi * np.sign(a[flip])
        return ang, None

    ax = np.asarray(axes, dtype=np.float64)
    if ax.shape != (n, 3):
        raise ValueError(f"axes: expected shape ({n}, 3), got {ax.shape}")
    ambiguous = ang > np.pi - near_pi
    idx, ncomp, lab = _groups(ambiguous, edges)
    if len(idx) == 0:
        return ang, ax
    a, z = ang[idx], ax[idx]
    # the group's axis line (principal direction of sum z z^T), signed by the members' vote; a tie: canonical
    tensor = np.zeros((ncomp, 3, 3))
    np.add.at(tensor, lab, np.einsum("ni,nj->nij", z, z))
    _, vecs = np.linalg.eigh(tensor)
    line = vecs[..., -1]
    vote = np.zeros((ncomp, 3))
    np.add.at(vote, lab, z * (np.pi - a)[:, None])
    s = np.sum(line * vote, axis=-1)
    s = np.where(s == 0, canonical_sign(line), s)
    line = line * np.where(s < 0, -1.0, 1.0)[:, None]
    flip = idx[np.sum(z * line[lab], axis=-1) < 0]
    ang, ax = ang.copy(), ax.copy()
    ax[flip] = -ax[flip]
    ang[flip] = 2 * np.pi - ang[flip]
    return ang, ax
