"""One chord of the path, broad and narrow phase fused: the pairs that may touch on it.

The broad phase of :mod:`~rotflow.collisions.broadphase` hands every overlapping pair to the narrow
phase; on a path cut into many chords most pairs are neighbours that stay apart, and materialising
them costs more than testing them. Here each element of A walks the hash-grid cells its swept box
covers, and every overlapping element of B that shares no vertex is tested at once by
:func:`~rotflow.collisions.geometry.chord_ccd`'s advancement; only the pairs it cannot clear are
returned. The grid is a hash table filled by counting sort (no sorting of keys, linear time).
"""

from __future__ import annotations

import math

import numpy as np

from ._jit import jit, pjit, prange
from .broadphase import _share
from .geometry import NONE, advance, load_pair

__all__ = ["chord_pass"]

_P1, _P2, _P3 = 73856093, 19349663, 83492791


@jit
def _hash(x, y, z, size):
    return ((x * _P1) ^ (y * _P2) ^ (z * _P3)) % size


@jit
def _cell(v, o, h):
    return int(math.floor((v - o) / h))


@jit
def _table(lo_b, hi_b, origin, h, size):
    nb = lo_b.shape[0]
    counts = np.zeros(size + 1, dtype=np.int64)
    for j in range(nb):
        for z in range(_cell(lo_b[j, 2], origin[2], h), _cell(hi_b[j, 2], origin[2], h) + 1):
            for y in range(_cell(lo_b[j, 1], origin[1], h), _cell(hi_b[j, 1], origin[1], h) + 1):
                for x in range(_cell(lo_b[j, 0], origin[0], h), _cell(hi_b[j, 0], origin[0], h) + 1):
                    counts[_hash(x, y, z, size) + 1] += 1
    start = np.cumsum(counts)
    fill = start[:-1].copy()
    entries = np.empty(start[-1], dtype=np.int64)
    boxes = np.empty((start[-1], 6))
    cells = np.empty((start[-1], 3), dtype=np.int64)  # the cell of each box's low corner
    for j in range(nb):
        for z in range(_cell(lo_b[j, 2], origin[2], h), _cell(hi_b[j, 2], origin[2], h) + 1):
            for y in range(_cell(lo_b[j, 1], origin[1], h), _cell(hi_b[j, 1], origin[1], h) + 1):
                for x in range(_cell(lo_b[j, 0], origin[0], h), _cell(hi_b[j, 0], origin[0], h) + 1):
                    b = _hash(x, y, z, size)
                    entries[fill[b]] = j
                    for c in range(3):  # the box beside its index: buckets are scanned in order
                        boxes[fill[b], c] = lo_b[j, c]
                        boxes[fill[b], 3 + c] = hi_b[j, c]
                        cells[fill[b], c] = _cell(lo_b[j, c], origin[c], h)
                    fill[b] += 1
    return start, entries, boxes, cells


@jit
def _excluded(codes, code):
    if codes.shape[0] == 0:
        return False
    s = np.searchsorted(codes, code)
    return s < codes.shape[0] and codes[s] == code


@jit
def _one(i, lo_a, hi_a, ea, eb, self_join, excluded, xa, xb, dev, tol, origin, h, size, start, entries, boxes, cells,
         cap, out_j, out_t, counts, P0, D, P, hits):
    """The pairs of element i of A: box tests, then advancement of the few that overlap."""
    ka, kb = ea.shape[1], eb.shape[1]
    nbb = eb.shape[0]
    n = 0
    cz0, cz1 = _cell(lo_a[i, 2], origin[2], h), _cell(hi_a[i, 2], origin[2], h)
    cy0, cy1 = _cell(lo_a[i, 1], origin[1], h), _cell(hi_a[i, 1], origin[1], h)
    cx0, cx1 = _cell(lo_a[i, 0], origin[0], h), _cell(hi_a[i, 0], origin[0], h)
    ax0, ay0, az0 = lo_a[i, 0], lo_a[i, 1], lo_a[i, 2]
    ax1, ay1, az1 = hi_a[i, 0], hi_a[i, 1], hi_a[i, 2]
    for z in range(cz0, cz1 + 1):
        for y in range(cy0, cy1 + 1):
            for x in range(cx0, cx1 + 1):
                bkt = _hash(x, y, z, size)
                for c0 in range(start[bkt], start[bkt + 1], 512):
                    # box tests without branches first (they mispredict), the few hits after
                    k = 0
                    for s in range(c0, min(start[bkt + 1], c0 + 512)):
                        ok = ((ax0 <= boxes[s, 3]) & (boxes[s, 0] <= ax1) & (ay0 <= boxes[s, 4])
                              & (boxes[s, 1] <= ay1) & (az0 <= boxes[s, 5]) & (boxes[s, 2] <= az1))
                        hits[k] = s
                        k += np.int64(ok)
                    for hq in range(k):
                        s = hits[hq]
                        j = entries[s]
                        if self_join and j <= i:
                            continue
                        # the cell of the intersection's low corner reports the pair (once);
                        # floor is monotonic, so that cell is the larger of the two low cells
                        if (max(cx0, cells[s, 0]) != x or max(cy0, cells[s, 1]) != y
                                or max(cz0, cells[s, 2]) != z):
                            continue
                        if _share(ea, eb, i, j):
                            continue
                        if _excluded(excluded, i * nbb + j):
                            continue
                        slack = load_pair(P0, D, i, j, ea, eb, xa, xb, dev)
                        toi = advance(P0, D, P, ka, kb, slack + tol, tol, 10_000)
                        if toi < NONE:
                            if n < cap:
                                out_j[i, n] = j
                                out_t[i, n] = toi
                            n += 1
    counts[i] = n


def _pass_py(lo_a, hi_a, ea, eb, self_join, excluded, xa, xb, dev, tol, origin, h, size, start,
             entries, boxes, cells, cap, out_j, out_t, counts):
    na = lo_a.shape[0]
    block = 256
    for blk in prange((na + block - 1) // block):
        # buffers once per block of elements (an allocation per element costs more than its test)
        P0 = np.empty((4, 3))
        D = np.empty((4, 3))
        P = np.empty((4, 3))
        hits = np.empty(512, dtype=np.int64)
        for i in range(blk * block, min(na, (blk + 1) * block)):
            _one(i, lo_a, hi_a, ea, eb, self_join, excluded, xa, xb, dev, tol, origin, h, size, start, entries, boxes,
                 cells, cap, out_j, out_t, counts, P0, D, P, hits)


_pass_par = pjit(_pass_py)
_pass_ser = jit(_pass_py)
#: Below this many elements the pass runs on one thread (waking the pool costs more than it saves).
PARALLEL_FROM = 20_000


def chord_pass(lo_a, hi_a, ea, lo_b, hi_b, eb, self_join, excluded, xa, xb, dev, tol):
    """Pairs ``(i, j)`` and local times that the chord's advancement cannot clear.

    Every element of A whose box overlaps a box of B (in the hash grid) and that shares no vertex
    with it, and whose pair is not ``excluded``, is tested by conservative advancement along the
    chord (:func:`~rotflow.collisions.geometry.advance`); the pairs it cannot clear are returned.
    An element of A with more than two flagged partners is re-run with room for all of them.

    Parameters
    ----------
    lo_a, hi_a : ndarray of float64, shape (ma, 3)
        Swept boxes of the elements of A over the chord (grown by their slack and ``tol``).
    ea : ndarray of int64, shape (ma, ka)
        Elements of A as rows of vertex indices (ka = 1 point, 2 segment).
    lo_b, hi_b : ndarray of float64, shape (mb, 3)
        Swept boxes of the elements of B.
    eb : ndarray of int64, shape (mb, kb)
        Elements of B (kb = 1, 2 or 3).
    self_join : bool
        A and B are the same set: only pairs ``i < j`` are tested.
    excluded : ndarray of int64 or None
        Sorted codes ``i * mb + j`` of pairs to leave out (those already meeting in S[0]).
    xa, xb : ndarray of float64, shape (n, 3)
        All vertices at the chord's start and end.
    dev : ndarray of float64, shape (n,)
        How far each vertex may stray from its chord.
    tol : float
        Distance at which two elements count as touching.

    Returns
    -------
    pairs : ndarray of int64, shape (p, 2)
        Rows ``(i, j)`` of flagged pairs, grouped by ``i`` in increasing order.
    toi : ndarray, shape (p,)
        For each, a lower bound in [0, 1] on the local time (fraction of the chord) at which the
        pair may come within ``tol``: no contact happens earlier.

    Examples
    --------
    Two points swapping places along the x axis meet half-way:

    >>> import numpy as np
    >>> xa = np.array([[0.0, 0.0, 0.0], [2.0, 0.0, 0.0]])
    >>> xb = xa[::-1].copy()
    >>> pts = np.arange(2)[:, None]
    >>> lo, hi = np.minimum(xa, xb) - 1e-9, np.maximum(xa, xb) + 1e-9
    >>> pairs, toi = chord_pass(lo, hi, pts, lo, hi, pts, True, None, xa, xb, np.zeros(2), 1e-9)
    >>> pairs.tolist(), round(float(toi[0]), 6)
    ([[0, 1]], 0.5)
    """
    if len(lo_a) == 0 or len(lo_b) == 0:
        return np.empty((0, 2), dtype=np.int64), np.empty(0)
    origin = np.minimum(lo_a.min(axis=0), lo_b.min(axis=0))
    ext_b = np.max(hi_b - lo_b, axis=1)
    ext_a = np.max(hi_a - lo_a, axis=1)
    med = float(np.median(ext_b))
    h = max(med, float(np.quantile(ext_a, 0.9)), float(ext_b.max()) / 8.0,
            float(np.max(np.maximum(lo_a.max(axis=0), lo_b.max(axis=0)) - origin)) / 2 ** 20, 1e-300)
    size = int(2 * len(lo_b) + 1)
    start, entries, boxes, cells = _table(lo_b, hi_b, origin, h, size)
    excluded = np.empty(0, dtype=np.int64) if excluded is None else excluded
    for cap in (2, None):  # flagged pairs are rare: room for two per element, re-run if more
        c = cap if cap is not None else int(counts.max())
        out_j = np.empty((len(lo_a), c), dtype=np.int64)
        out_t = np.empty((len(lo_a), c))
        counts = np.zeros(len(lo_a), dtype=np.int64)
        kernel = _pass_par if len(lo_a) >= PARALLEL_FROM else _pass_ser
        kernel(lo_a, hi_a, ea, eb, self_join, excluded, xa, xb, dev, tol, origin, h, size, start,
               entries, boxes, cells, c, out_j, out_t, counts)
        if counts.max(initial=0) <= c:
            break
    rows = np.repeat(np.arange(len(lo_a)), counts)
    cols = np.concatenate([np.arange(k) for k in counts]) if len(rows) else np.empty(0, dtype=np.int64)
    return np.c_[rows, out_j[rows, cols]].astype(np.int64), out_t[rows, cols]
