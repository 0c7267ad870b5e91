"""Broad phase: which primitives' (swept) bounding boxes overlap, on a uniform hash grid.

Boxes of set B are entered into every grid cell they cover (a sorted key array, no Python dict);
each box of A looks up the cells it covers. A pair is reported once, by the cell holding the low
corner of the two boxes' intersection. Pairs whose primitives share a vertex are left out (a
vertex is always at distance 0 from its own edges and faces). The cost is about linear in the number
of boxes plus pairs, with cells near the boxes' median size.
"""

from __future__ import annotations

import numpy as np

from ._jit import jit, pjit, prange

__all__ = ["box_pairs", "primitive_boxes"]


@jit
def _share(ea, eb, i, j):
    for p in range(ea.shape[1]):
        for q in range(eb.shape[1]):
            if ea[i, p] == eb[j, q]:
                return True
    return False


@jit
def _cells(lo, hi, origin, h, dims):
    c0 = np.empty(3, dtype=np.int64)
    c1 = np.empty(3, dtype=np.int64)
    for k in range(3):
        a = int(np.floor((lo[k] - origin[k]) / h))
        b = int(np.floor((hi[k] - origin[k]) / h))
        c0[k] = min(max(a, 0), dims[k] - 1)
        c1[k] = min(max(b, 0), dims[k] - 1)
    return c0, c1


@jit
def _entries(lo_b, hi_b, origin, h, dims):
    nb = lo_b.shape[0]
    count = 0
    for j in range(nb):
        c0, c1 = _cells(lo_b[j], hi_b[j], origin, h, dims)
        count += (c1[0] - c0[0] + 1) * (c1[1] - c0[1] + 1) * (c1[2] - c0[2] + 1)
    keys = np.empty(count, dtype=np.int64)
    owner = np.empty(count, dtype=np.int64)
    n = 0
    for j in range(nb):
        c0, c1 = _cells(lo_b[j], hi_b[j], origin, h, dims)
        for z in range(c0[2], c1[2] + 1):
            for y in range(c0[1], c1[1] + 1):
                for x in range(c0[0], c1[0] + 1):
                    keys[n] = x + dims[0] * (y + dims[1] * z)
                    owner[n] = j
                    n += 1
    order = np.argsort(keys, kind="mergesort")
    return keys[order], owner[order]


@jit
def _visit(i, lo_a, hi_a, lo_b, hi_b, ea, eb, self_join, origin, h, dims, keys, owner, out, base):
    """Count (out is None-like: base < 0) or write the pairs of box i of A; returns the count."""
    c0, c1 = _cells(lo_a[i], hi_a[i], origin, h, dims)
    n = 0
    for z in range(c0[2], c1[2] + 1):
        for y in range(c0[1], c1[1] + 1):
            for x in range(c0[0], c1[0] + 1):
                key = x + dims[0] * (y + dims[1] * z)
                s = np.searchsorted(keys, key)
                while s < keys.shape[0] and keys[s] == key:
                    j = owner[s]
                    s += 1
                    if self_join and j <= i:
                        continue
                    ok = True
                    for k in range(3):
                        if lo_a[i, k] > hi_b[j, k] or lo_b[j, k] > hi_a[i, k]:
                            ok = False
                            break
                    if not ok:
                        continue
                    # report in the cell of the intersection's low corner only
                    own = True
                    cell = (x, y, z)
                    for k in range(3):
                        c = int(np.floor((max(lo_a[i, k], lo_b[j, k]) - origin[k]) / h))
                        c = min(max(c, 0), dims[k] - 1)
                        if c != cell[k]:
                            own = False
                    if not own or _share(ea, eb, i, j):
                        continue
                    if base >= 0:
                        out[base + n, 0] = i
                        out[base + n, 1] = j
                    n += 1
    return n


@pjit
def _count(lo_a, hi_a, lo_b, hi_b, ea, eb, self_join, origin, h, dims, keys, owner):
    na = lo_a.shape[0]
    counts = np.zeros(na, dtype=np.int64)
    dummy = np.empty((0, 2), dtype=np.int64)
    for i in prange(na):
        counts[i] = _visit(i, lo_a, hi_a, lo_b, hi_b, ea, eb, self_join, origin, h, dims, keys, owner, dummy, -1)
    return counts


@pjit
def _fill(lo_a, hi_a, lo_b, hi_b, ea, eb, self_join, origin, h, dims, keys, owner, starts, out):
    na = lo_a.shape[0]
    for i in prange(na):
        _visit(i, lo_a, hi_a, lo_b, hi_b, ea, eb, self_join, origin, h, dims, keys, owner, out, starts[i])


@jit
def primitive_boxes(lo_v, hi_v, elems):
    """Boxes of primitives (rows of vertex indices) from per-vertex boxes: ``(lo, hi)``, each (m, 3).

    Parameters
    ----------
    lo_v, hi_v : ndarray of float64, shape (n, 3)
        Low and high corners of each vertex's box (e.g. its swept chord, grown by a slack).
    elems : ndarray of int64, shape (m, k)
        Primitives as rows of k >= 1 vertex indices.

    Returns
    -------
    lo, hi : ndarray, shape (m, 3)
        The smallest box holding the boxes of each primitive's vertices.

    Examples
    --------
    >>> import numpy as np
    >>> lo_v = np.array([[0.0, 0.0, 0.0], [2.0, -1.0, 0.0], [1.0, 1.0, 1.0]])
    >>> lo, hi = primitive_boxes(lo_v, lo_v + 0.5, np.array([[0, 1], [1, 2]]))
    >>> lo.tolist(), hi.tolist()
    ([[0.0, -1.0, 0.0], [1.0, -1.0, 0.0]], [[2.5, 0.5, 0.5], [2.5, 1.5, 1.5]])
    """
    m, k = elems.shape
    lo = np.empty((m, 3))
    hi = np.empty((m, 3))
    for i in range(m):
        for d in range(3):
            a = lo_v[elems[i, 0], d]
            b = hi_v[elems[i, 0], d]
            for j in range(1, k):
                a = min(a, lo_v[elems[i, j], d])
                b = max(b, hi_v[elems[i, j], d])
            lo[i, d] = a
            hi[i, d] = b
    return lo, hi


def box_pairs(lo_a, hi_a, ea, lo_b=None, hi_b=None, eb=None, *, cell: float | None = None) -> np.ndarray:
    """Index pairs ``(p, 2)`` of overlapping boxes of A and B whose primitives share no vertex.

    With ``lo_b`` omitted, A is joined with itself and each pair is reported once (``i < j``).

    Boxes that touch (a shared face, edge or corner) count as overlapping.

    Parameters
    ----------
    lo_a, hi_a : ndarray of float64, shape (ma, 3)
        Low and high corners of the boxes of A.
    ea : ndarray of int64, shape (ma, ka)
        The primitives of A as rows of vertex indices (to leave out pairs sharing a vertex).
    lo_b, hi_b : ndarray of float64, shape (mb, 3), optional
        The boxes of B; omit all three of ``lo_b``, ``hi_b``, ``eb`` to join A with itself.
    eb : ndarray of int64, shape (mb, kb), optional
        The primitives of B.
    cell : float, optional
        Grid cell size; default the median of B's box sizes (their largest side), and never below
        ``1 / 2**20`` of the boxes' total extent.

    Returns
    -------
    ndarray of int64, shape (p, 2)
        Rows ``(i, j)``: box ``i`` of A overlaps box ``j`` of B, and ``ea[i]`` and ``eb[j]``
        share no vertex. Each pair appears once, in no particular order.

    Examples
    --------
    >>> import numpy as np
    >>> lo = np.array([[0.0, 0.0, 0.0], [0.5, 0.5, 0.0], [3.0, 0.0, 0.0]])
    >>> points = np.arange(3)[:, None]  # three points: no shared vertices
    >>> box_pairs(lo, lo + 1.0, points).tolist()
    [[0, 1]]
    >>> segments = np.array([[0, 1], [1, 2], [2, 0]])  # every pair shares a vertex
    >>> box_pairs(lo, lo + 1.0, segments).shape
    (0, 2)
    """
    self_join = lo_b is None
    if self_join:
        lo_b, hi_b, eb = lo_a, hi_a, ea
    if len(lo_a) == 0 or len(lo_b) == 0:
        return np.empty((0, 2), dtype=np.int64)
    lo_all = np.minimum(lo_a.min(axis=0), lo_b.min(axis=0))
    hi_all = np.maximum(hi_a.max(axis=0), hi_b.max(axis=0))
    extent = float(np.max(hi_all - lo_all))
    if cell is None:
        cell = float(np.median(np.max(hi_b - lo_b, axis=1)))
    # keep the grid within 2**20 cells a side (and non-degenerate)
    h = max(cell, extent / 2 ** 20, 1e-300)
    if not np.isfinite(h) or h <= 0:
        h = 1.0
    dims = (np.floor((hi_all - lo_all) / h).astype(np.int64) + 1).clip(1, 2 ** 20)
    keys, owner = _entries(lo_b, hi_b, lo_all, h, dims)
    counts = _count(lo_a, hi_a, lo_b, hi_b, ea, eb, self_join, lo_all, h, dims, keys, owner)
    starts = np.concatenate([[0], np.cumsum(counts)[:-1]]).astype(np.int64)
    out = np.empty((int(counts.sum()), 2), dtype=np.int64)
    _fill(lo_a, hi_a, lo_b, hi_b, ea, eb, self_join, lo_all, h, dims, keys, owner, starts, out)
    return out
