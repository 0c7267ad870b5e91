"""Collision kernels: distances between primitives, continuous detection along chords, the hash grid.

A *primitive pair* is A (a point ``ka = 1`` or segment ``ka = 2``) and B (point, segment or triangle,
``kb = 1, 2, 3``), as rows of vertex indices into positions ``(n, 3)`` (2D lifted to z = 0). Chord
detection is additive conservative advancement (Li et al. 2021, ipctk's AdditiveCCD): each vertex runs
on its chord ``xa -> xb`` and may stray ``dev`` from it; the distance of a pair changes at most by
``lp`` per unit time (the largest displacement of a point of A against one of B, relative to their
mean), so stepping by ``(d - slack) / lp`` never steps over a contact. Every computation has a numba
kernel and a numpy reference with one signature (``_name_numba``, ``_name_numpy``), bound once.
"""

from __future__ import annotations

import functools
import math

import numpy as np

from ..tolerances import TOL
from .backend import jit, pick, pjit, prange

__all__ = ["NONE", "pair_distances", "closest_points", "chord_ccd", "segment_triangle_hits", "primitive_boxes", "kept_pairs",
           "box_pairs", "chord_pass"]

#: Returned by :func:`chord_ccd` for a pair that does not come within the tolerance.
NONE = 2.0
#: Tolerances.parallel_segments, a compile-time constant of the kernels
_PARALLEL = TOL.parallel_segments
#: Below this many pairs or elements the kernels run on one thread (waking the pool costs more).
_PARALLEL_FROM = 20_000
_P1, _P2, _P3 = 73856093, 19349663, 83492791

@jit
def _clamp01(x):
    return 0.0 if x < 0.0 else (1.0 if x > 1.0 else x)


@jit
def _pt_seg(px, py, pz, ax, ay, az, bx, by, bz):
    """Closest point to p on segment ab: returns (cx, cy, cz)."""
    dx, dy, dz = bx - ax, by - ay, bz - az
    dd = dx * dx + dy * dy + dz * dz
    s = 0.0
    if dd > 0.0:
        s = _clamp01(((px - ax) * dx + (py - ay) * dy + (pz - az) * dz) / dd)
    return ax + s * dx, ay + s * dy, az + s * dz


@jit
def _pt_tri(px, py, pz, ax, ay, az, bx, by, bz, cx, cy, cz):
    """Closest point to p on triangle abc (Ericson, Real-Time Collision Detection, 5.1.5)."""
    abx, aby, abz = bx - ax, by - ay, bz - az
    acx, acy, acz = cx - ax, cy - ay, cz - az
    apx, apy, apz = px - ax, py - ay, pz - az
    d1 = abx * apx + aby * apy + abz * apz
    d2 = acx * apx + acy * apy + acz * apz
    if d1 <= 0.0 and d2 <= 0.0:
        return ax, ay, az
    bpx, bpy, bpz = px - bx, py - by, pz - bz
    d3 = abx * bpx + aby * bpy + abz * bpz
    d4 = acx * bpx + acy * bpy + acz * bpz
    if d3 >= 0.0 and d4 <= d3:
        return bx, by, bz
    vc = d1 * d4 - d3 * d2
    if vc <= 0.0 and d1 >= 0.0 and d3 <= 0.0:
        v = d1 / (d1 - d3) if d1 != d3 else 0.0  # d1 = d3 = 0: a and b coincide
        return ax + v * abx, ay + v * aby, az + v * abz
    cpx, cpy, cpz = px - cx, py - cy, pz - cz
    d5 = abx * cpx + aby * cpy + abz * cpz
    d6 = acx * cpx + acy * cpy + acz * cpz
    if d6 >= 0.0 and d5 <= d6:
        return cx, cy, cz
    vb = d5 * d2 - d1 * d6
    if vb <= 0.0 and d2 >= 0.0 and d6 <= 0.0:
        w = d2 / (d2 - d6) if d2 != d6 else 0.0
        return ax + w * acx, ay + w * acy, az + w * acz
    va = d3 * d6 - d5 * d4
    if va <= 0.0 and (d4 - d3) >= 0.0 and (d5 - d6) >= 0.0:
        den = (d4 - d3) + (d5 - d6)
        w = (d4 - d3) / den if den > 0.0 else 0.0
        return bx + w * (cx - bx), by + w * (cy - by), bz + w * (cz - bz)
    s = va + vb + vc
    if not (s > 0.0) or not math.isfinite(1.0 / s):
        # degenerate (collinear) triangle: the nearest of its three edges
        q1 = _pt_seg(px, py, pz, ax, ay, az, bx, by, bz)
        q2 = _pt_seg(px, py, pz, bx, by, bz, cx, cy, cz)
        q3 = _pt_seg(px, py, pz, cx, cy, cz, ax, ay, az)
        e1 = (q1[0] - px) ** 2 + (q1[1] - py) ** 2 + (q1[2] - pz) ** 2
        e2 = (q2[0] - px) ** 2 + (q2[1] - py) ** 2 + (q2[2] - pz) ** 2
        e3 = (q3[0] - px) ** 2 + (q3[1] - py) ** 2 + (q3[2] - pz) ** 2
        if e1 <= e2 and e1 <= e3:
            return q1
        return q2 if e2 <= e3 else q3
    denom = 1.0 / s
    v = vb * denom
    w = vc * denom
    return ax + abx * v + acx * w, ay + aby * v + acy * w, az + abz * v + acz * w


@jit
def _seg_seg(p1x, p1y, p1z, q1x, q1y, q1z, p2x, p2y, p2z, q2x, q2y, q2z):
    """Closest points of segments p1q1 and p2q2 (Ericson 5.1.9): returns (c1, c2) as 6 floats."""
    d1x, d1y, d1z = q1x - p1x, q1y - p1y, q1z - p1z
    d2x, d2y, d2z = q2x - p2x, q2y - p2y, q2z - p2z
    rx, ry, rz = p1x - p2x, p1y - p2y, p1z - p2z
    a = d1x * d1x + d1y * d1y + d1z * d1z
    e = d2x * d2x + d2y * d2y + d2z * d2z
    f = d2x * rx + d2y * ry + d2z * rz
    s = 0.0
    t = 0.0
    if a <= 0.0 and e <= 0.0:
        pass
    elif a <= 0.0:
        t = _clamp01(f / e)
    else:
        c = d1x * rx + d1y * ry + d1z * rz
        if e <= 0.0:
            s = _clamp01(-c / a)
        else:
            b = d1x * d2x + d1y * d2y + d1z * d2z
            denom = a * e - b * b
            if denom > _PARALLEL * a * e:
                s = _clamp01((b * f - c * e) / denom)
            t = (b * s + f) / e
            if t < 0.0:
                t = 0.0
                s = _clamp01(-c / a)
            elif t > 1.0:
                t = 1.0
                s = _clamp01((b - c) / a)
    return (p1x + d1x * s, p1y + d1y * s, p1z + d1z * s, p2x + d2x * t, p2y + d2y * t, p2z + d2z * t)


@jit
def _closest(ka, kb, P):
    """Closest points of primitive A (P[0:ka]) and B (P[ka:ka+kb]); P is (4, 3)."""
    if ka == 1 and kb == 1:
        return P[0, 0], P[0, 1], P[0, 2], P[1, 0], P[1, 1], P[1, 2]
    if ka == 1 and kb == 2:
        c = _pt_seg(P[0, 0], P[0, 1], P[0, 2], P[1, 0], P[1, 1], P[1, 2], P[2, 0], P[2, 1], P[2, 2])
        return P[0, 0], P[0, 1], P[0, 2], c[0], c[1], c[2]
    if ka == 1 and kb == 3:
        c = _pt_tri(P[0, 0], P[0, 1], P[0, 2], P[1, 0], P[1, 1], P[1, 2], P[2, 0], P[2, 1], P[2, 2],
                    P[3, 0], P[3, 1], P[3, 2])
        return P[0, 0], P[0, 1], P[0, 2], c[0], c[1], c[2]
    return _seg_seg(P[0, 0], P[0, 1], P[0, 2], P[1, 0], P[1, 1], P[1, 2], P[2, 0], P[2, 1], P[2, 2],
                    P[3, 0], P[3, 1], P[3, 2])


@jit
def _dist(ka, kb, P):
    c = _closest(ka, kb, P)
    return math.sqrt((c[0] - c[3]) ** 2 + (c[1] - c[4]) ** 2 + (c[2] - c[5]) ** 2)


@jit
def _gather(P, ia, ib, ea, eb, ka, kb, x):
    for k in range(ka):
        v = ea[ia, k]
        P[k, 0], P[k, 1], P[k, 2] = x[v, 0], x[v, 1], x[v, 2]
    for k in range(kb):
        v = eb[ib, k]
        P[ka + k, 0], P[ka + k, 1], P[ka + k, 2] = x[v, 0], x[v, 1], x[v, 2]


@pjit
def _pair_distances_numba(pairs, ea, eb, x):
    """Distance ``(m,)`` between primitive ``ea[pairs[:, 0]]`` and ``eb[pairs[:, 1]]`` at positions x."""
    m = pairs.shape[0]
    ka, kb = ea.shape[1], eb.shape[1]
    out = np.empty(m)
    for i in prange(m):
        P = np.empty((4, 3))
        _gather(P, pairs[i, 0], pairs[i, 1], ea, eb, ka, kb, x)
        out[i] = _dist(ka, kb, P)
    return out


@pjit
def _closest_points_numba(pairs, ea, eb, x):
    """Closest points ``(m, 2, 3)`` of each primitive pair at positions x (where they touch)."""
    m = pairs.shape[0]
    ka, kb = ea.shape[1], eb.shape[1]
    out = np.empty((m, 2, 3))
    for i in prange(m):
        P = np.empty((4, 3))
        _gather(P, pairs[i, 0], pairs[i, 1], ea, eb, ka, kb, x)
        c = _closest(ka, kb, P)
        for j in range(3):
            out[i, 0, j] = c[j]
            out[i, 1, j] = c[3 + j]
    return out


@jit
def _load_pair(P0, D, ia, ib, ea, eb, xa, xb, dev):
    """Rows of P0: the pair's points at the chord's start (A's, then B's); of D: their displacements
    along the chord. Returns how far the two primitives together may stray from their chords."""
    ka, kb = ea.shape[1], eb.shape[1]
    e_a = 0.0
    for q in range(ka):
        v = ea[ia, q]
        e_a = max(e_a, dev[v])
        for c in range(3):
            P0[q, c] = xa[v, c]
            D[q, c] = xb[v, c] - xa[v, c]
    e_b = 0.0
    for q in range(kb):
        v = eb[ib, q]
        e_b = max(e_b, dev[v])
        for c in range(3):
            P0[ka + q, c] = xa[v, c]
            D[ka + q, c] = xb[v, c] - xa[v, c]
    return e_a + e_b


@jit
def _advance(P0, D, P, ka, kb, slack, tol, max_iter):
    """Conservative advancement of one pair: points ``P0 + t D`` (rows: A then B), each allowed to
    stray ``slack - tol`` in all; first t in [0, 1] with distance <= slack + tol, or NONE."""
    k = ka + kb
    mx, my, mz = 0.0, 0.0, 0.0
    for j in range(k):
        mx += D[j, 0]
        my += D[j, 1]
        mz += D[j, 2]
    mx /= k
    my /= k
    mz /= k
    la = 0.0
    lb = 0.0
    for j in range(k):
        r = math.sqrt((D[j, 0] - mx) ** 2 + (D[j, 1] - my) ** 2 + (D[j, 2] - mz) ** 2)
        if j < ka:
            la = max(la, r)
        else:
            lb = max(lb, r)
    lp = la + lb
    t = 0.0
    for it in range(max_iter + 1):
        for j in range(k):
            P[j, 0] = P0[j, 0] + t * D[j, 0]
            P[j, 1] = P0[j, 1] + t * D[j, 1]
            P[j, 2] = P0[j, 2] + t * D[j, 2]
        d = _dist(ka, kb, P) - slack
        if not (d > tol) or it == max_iter:  # NaN (a degenerate element): flagged, never cleared
            return t
        if lp <= 0.0:
            return NONE
        t += d / lp
        if t > 1.0:
            return NONE
    return NONE


def _ccd_py(pairs, ea, eb, xa, xb, dev, tol, max_iter):
    """First local time in [0, 1] at which a primitive pair may come within ``tol``."""
    m = pairs.shape[0]
    ka, kb = ea.shape[1], eb.shape[1]
    out = np.empty(m)
    nchunk = 64
    for c in prange((m + nchunk - 1) // nchunk):
        P0 = np.empty((4, 3))
        D = np.empty((4, 3))
        P = np.empty((4, 3))
        for i in range(c * nchunk, min(m, (c + 1) * nchunk)):
            slack = _load_pair(P0, D, pairs[i, 0], pairs[i, 1], ea, eb, xa, xb, dev)
            out[i] = _advance(P0, D, P, ka, kb, slack + tol, tol, max_iter)
    return out


@pjit
def _segment_triangle_hits_numba(pairs, edges, faces, x, tol):
    """Whether segment ``edges[p0]`` meets triangle ``faces[p1]`` (within ``tol``), ``(m,)`` bool."""
    m = pairs.shape[0]
    out = np.zeros(m, dtype=np.bool_)
    for i in prange(m):
        e = edges[pairs[i, 0]]
        f = faces[pairs[i, 1]]
        p, q = x[e[0]], x[e[1]]
        a, b, c = x[f[0]], x[f[1]], x[f[2]]
        n0 = (b[1] - a[1]) * (c[2] - a[2]) - (b[2] - a[2]) * (c[1] - a[1])
        n1 = (b[2] - a[2]) * (c[0] - a[0]) - (b[0] - a[0]) * (c[2] - a[2])
        n2 = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
        sp = n0 * (p[0] - a[0]) + n1 * (p[1] - a[1]) + n2 * (p[2] - a[2])
        sq = n0 * (q[0] - a[0]) + n1 * (q[1] - a[1]) + n2 * (q[2] - a[2])
        hit = False
        if (sp < 0.0 < sq) or (sq < 0.0 < sp):
            s = sp / (sp - sq)
            y = (p[0] + s * (q[0] - p[0]), p[1] + s * (q[1] - p[1]), p[2] + s * (q[2] - p[2]))
            c3 = _pt_tri(y[0], y[1], y[2], a[0], a[1], a[2], b[0], b[1], b[2], c[0], c[1], c[2])
            hit = (c3[0] - y[0]) ** 2 + (c3[1] - y[1]) ** 2 + (c3[2] - y[2]) ** 2 <= tol * tol
        if not hit:  # touching: an end on the triangle, or the segment on one of its edges
            P = np.empty((4, 3))
            for j in range(3):
                P[0, j] = p[j]
                P[1, j] = a[j]
                P[2, j] = b[j]
                P[3, j] = c[j]
            if _dist(np.int64(1), np.int64(3), P) <= tol:
                hit = True
            for j in range(3):
                P[0, j] = q[j]
            if _dist(np.int64(1), np.int64(3), P) <= tol:
                hit = True
            for r in range(3):
                u, v = f[r], f[(r + 1) % 3]
                for j in range(3):
                    P[0, j] = p[j]
                    P[1, j] = q[j]
                    P[2, j] = x[u, j]
                    P[3, j] = x[v, j]
                if _dist(np.int64(2), np.int64(2), P) <= tol:
                    hit = True
        out[i] = hit
    return out


@jit
def _share(ea, eb, i, j):
    for p in range(ea.shape[1]):
        for q in range(eb.shape[1]):
            if ea[i, p] == eb[j, q]:
                return True
    return False


@jit
def _primitive_boxes_numba(lo_v, hi_v, elems):
    """Boxes of primitives (rows of vertex indices) from per-vertex boxes: ``(lo, hi)``, each (m, 3)."""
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


@jit
def _hash(x, y, z, size):
    return ((x * _P1) ^ (y * _P2) ^ (z * _P3)) % size


@jit
def _grid_cell(v, o, h):
    return int(math.floor((v - o) / h))


@jit
def _table(lo_b, hi_b, origin, h, size):
    nb = lo_b.shape[0]
    counts = np.zeros(size + 1, dtype=np.int64)
    for j in range(nb):
        for z in range(_grid_cell(lo_b[j, 2], origin[2], h), _grid_cell(hi_b[j, 2], origin[2], h) + 1):
            for y in range(_grid_cell(lo_b[j, 1], origin[1], h), _grid_cell(hi_b[j, 1], origin[1], h) + 1):
                for x in range(_grid_cell(lo_b[j, 0], origin[0], h), _grid_cell(hi_b[j, 0], origin[0], h) + 1):
                    counts[_hash(x, y, z, size) + 1] += 1
    start = np.cumsum(counts)
    fill = start[:-1].copy()
    entries = np.empty(start[-1], dtype=np.int64)
    boxes = np.empty((start[-1], 6))
    cells = np.empty((start[-1], 3), dtype=np.int64)  # the cell of each box's low corner
    for j in range(nb):
        for z in range(_grid_cell(lo_b[j, 2], origin[2], h), _grid_cell(hi_b[j, 2], origin[2], h) + 1):
            for y in range(_grid_cell(lo_b[j, 1], origin[1], h), _grid_cell(hi_b[j, 1], origin[1], h) + 1):
                for x in range(_grid_cell(lo_b[j, 0], origin[0], h), _grid_cell(hi_b[j, 0], origin[0], h) + 1):
                    b = _hash(x, y, z, size)
                    entries[fill[b]] = j
                    for c in range(3):  # the box beside its index: buckets are scanned in order
                        boxes[fill[b], c] = lo_b[j, c]
                        boxes[fill[b], 3 + c] = hi_b[j, c]
                        cells[fill[b], c] = _grid_cell(lo_b[j, c], origin[c], h)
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
    cz0, cz1 = _grid_cell(lo_a[i, 2], origin[2], h), _grid_cell(hi_a[i, 2], origin[2], h)
    cy0, cy1 = _grid_cell(lo_a[i, 1], origin[1], h), _grid_cell(hi_a[i, 1], origin[1], h)
    cx0, cx1 = _grid_cell(lo_a[i, 0], origin[0], h), _grid_cell(hi_a[i, 0], origin[0], h)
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
                        slack = _load_pair(P0, D, i, j, ea, eb, xa, xb, dev)
                        toi = _advance(P0, D, P, ka, kb, slack + tol, tol, 10_000)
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
            _one(i, lo_a, hi_a, ea, eb, self_join, excluded, xa, xb, dev, tol, origin, h, size, start, entries,
                 boxes, cells, cap, out_j, out_t, counts, P0, D, P, hits)


_pass_par = pjit(_pass_py)
_pass_ser = jit(_pass_py)


def _chord_pass_numba(lo_a, hi_a, ea, lo_b, hi_b, eb, self_join, excluded, xa, xb, dev, tol):
    """The pairs of overlapping boxes sharing no vertex, not excluded and not cleared by advancement along the
    chord, found on a hash grid filled by counting sort; their local times. Infinite or NaN boxes take the numpy
    path (the grid's cells of such a box are not integers: its loops would run for ever)."""
    if not all(bool(np.isfinite(b).all()) for b in (lo_a, hi_a, lo_b, hi_b)):
        return _chord_pass_numpy(lo_a, hi_a, ea, lo_b, hi_b, eb, self_join, excluded, xa, xb, dev, tol)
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
        kernel = _pass_par if len(lo_a) >= _PARALLEL_FROM else _pass_ser
        kernel(lo_a, hi_a, ea, eb, self_join, excluded, xa, xb, dev, tol, origin, h, size, start,
               entries, boxes, cells, c, out_j, out_t, counts)
        if counts.max(initial=0) <= c:
            break
    rows = np.repeat(np.arange(len(lo_a)), counts)
    cols = np.concatenate([np.arange(k) for k in counts]) if len(rows) else np.empty(0, dtype=np.int64)
    return np.c_[rows, out_j[rows, cols]].astype(np.int64), out_t[rows, cols]


_ccd_par = pjit(_ccd_py)
_ccd_ser = jit(_ccd_py)


def _chord_ccd_numba(pairs, ea, eb, xa, xb, dev, tol, max_iter):
    return (_ccd_par if len(pairs) >= _PARALLEL_FROM else _ccd_ser)(pairs, ea, eb, xa, xb, dev, tol, max_iter)


# -- numpy references: the same decisions on whole batches of pairs -----------------------------------------
# A batch of points is a tuple of three 1D arrays (x, y, z): a (3, m) or (m, k, 3) temporary of a few thousand
# pairs is above malloc's mmap threshold (128 KiB), and its page faults cost more than its arithmetic. The formulas
# keep the kernels' order of operations (the same roundings); a branch is computed only on the pairs that take it.
def _sub(u, v):
    return u[0] - v[0], u[1] - v[1], u[2] - v[2]


def _dot(u, v):
    return u[0] * v[0] + u[1] * v[1] + u[2] * v[2]


def _along(a, s, d):
    """``a + s d``, s a number per pair."""
    return a[0] + s * d[0], a[1] + s * d[1], a[2] + s * d[2]


def _at(u, i):
    return u[0][i], u[1][i], u[2][i]


def _put(out, i, value):
    for row, val in zip(out, value):
        row[i] = val


def _ratio(num, den, ok):
    """``num / den`` where ``ok``, else 0."""
    return np.divide(num, den, out=np.zeros(np.shape(num)), where=ok)


def _unit(s):
    """_clamp01 in place (NaN stays NaN)."""
    return np.minimum(np.maximum(s, 0.0, out=s), 1.0, out=s)


def _pt_seg_numpy(p, a, b):
    d = _sub(b, a)
    dd = _dot(d, d)
    return _along(a, _unit(_ratio(_dot(_sub(p, a), d), dd, dd > 0.0)), d)


def _pt_tri_numpy(p, a, b, c):
    """Ericson's regions (5.1.5) in the kernel's order, each point's closest point from the first that holds."""
    ab, ac, ap, bp, cp = _sub(b, a), _sub(c, a), _sub(p, a), _sub(p, b), _sub(p, c)
    d1, d2, d3, d4, d5, d6 = _dot(ab, ap), _dot(ac, ap), _dot(ab, bp), _dot(ac, bp), _dot(ab, cp), _dot(ac, cp)
    vc, vb, va = d1 * d4 - d3 * d2, d5 * d2 - d1 * d6, d3 * d6 - d5 * d4
    out = np.empty_like(p[0]), np.empty_like(p[0]), np.empty_like(p[0])
    left = np.ones(len(p[0]), dtype=bool)  # not decided yet

    def region(case):
        i = np.flatnonzero(left & case)
        left[i] = False
        return i

    i = region((d1 <= 0.0) & (d2 <= 0.0))
    _put(out, i, _at(a, i))
    i = region((d3 >= 0.0) & (d4 <= d3))
    _put(out, i, _at(b, i))
    i = region((vc <= 0.0) & (d1 >= 0.0) & (d3 <= 0.0))
    _put(out, i, _along(_at(a, i), _ratio(d1[i], d1[i] - d3[i], d1[i] != d3[i]), _at(ab, i)))  # d1 = d3 = 0: a = b
    i = region((d6 >= 0.0) & (d5 <= d6))
    _put(out, i, _at(c, i))
    i = region((vb <= 0.0) & (d2 >= 0.0) & (d6 <= 0.0))
    _put(out, i, _along(_at(a, i), _ratio(d2[i], d2[i] - d6[i], d2[i] != d6[i]), _at(ac, i)))
    i = region((va <= 0.0) & ((d4 - d3) >= 0.0) & ((d5 - d6) >= 0.0))
    den = (d4[i] - d3[i]) + (d5[i] - d6[i])
    _put(out, i, _along(_at(b, i), _ratio(d4[i] - d3[i], den, den > 0.0), _sub(_at(c, i), _at(b, i))))
    i = np.flatnonzero(left)
    s = va[i] + vb[i] + vc[i]
    with np.errstate(divide="ignore", over="ignore"):
        inv = 1.0 / s
    flat = ~(s > 0.0) | ~np.isfinite(inv)
    j, i, inv = i[flat], i[~flat], inv[~flat]
    _put(out, i, _along(_along(_at(a, i), vb[i] * inv, _at(ab, i)), vc[i] * inv, _at(ac, i)))
    # degenerate (collinear) triangle: the nearest of its three edges
    p, a, b, c = (_at(u, j) for u in (p, a, b, c))
    q = [_pt_seg_numpy(p, u, v) for u, v in ((a, b), (b, c), (c, a))]
    e = [_dot(_sub(qk, p), _sub(qk, p)) for qk in q]
    first, second = (e[0] <= e[1]) & (e[0] <= e[2]), e[1] <= e[2]
    _put(out, j, [np.where(first, q0, np.where(second, q1, q2)) for q0, q1, q2 in zip(*q)])
    return out


def _seg_seg_numpy(p1, q1, p2, q2):
    """Ericson 5.1.9 as the kernel: the general case on every pair, then the pairs with a point for a segment."""
    d1, d2, r = _sub(q1, p1), _sub(q2, p2), _sub(p1, p2)
    a, e, f, c, b = _dot(d1, d1), _dot(d2, d2), _dot(d2, r), _dot(d1, r), _dot(d1, d2)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        denom = a * e - b * b
        s = _unit(_ratio(b * f - c * e, denom, denom > _PARALLEL * a * e))
        t = (b * s + f) / e
        i = np.flatnonzero(t < 0.0)
        s[i], t[i] = _unit(-c[i] / a[i]), 0.0
        i = np.flatnonzero(t > 1.0)
        s[i], t[i] = _unit((b[i] - c[i]) / a[i]), 1.0
        i = np.flatnonzero(~(a <= 0.0) & (e <= 0.0))  # the second a point
        s[i], t[i] = _unit(-c[i] / a[i]), 0.0
        i = np.flatnonzero(a <= 0.0)  # the first a point (or both)
        s[i], t[i] = 0.0, np.where(e[i] <= 0.0, 0.0, _unit(f[i] / e[i]))
    return _along(p1, s, d1), _along(p2, t, d2)


def _closest_numpy(ka, kb, P):
    """Closest points of A (``P[:ka]``) and B (``P[ka:ka + kb]``) of every pair, ``P`` a list of batches."""
    if ka == 1 and kb == 1:
        return P[0], P[1]
    if ka == 1 and kb == 2:
        return P[0], _pt_seg_numpy(P[0], P[1], P[2])
    if ka == 1:
        return P[0], _pt_tri_numpy(P[0], P[1], P[2], P[3])
    return _seg_seg_numpy(P[0], P[1], P[2], P[3])


def _gather_numpy(pairs, ea, eb, *xs):
    """The pairs' vertices (an array per corner: A's, then B's) and, for each of xs, the batches of their points."""
    ia, ib = np.ascontiguousarray(pairs[:, 0]), np.ascontiguousarray(pairs[:, 1])
    rows = [np.take(v, ia) for v in ea.T] + [np.take(v, ib) for v in eb.T]
    return rows, *([tuple(np.take(col, v) for col in np.ascontiguousarray(x.T)) for v in rows] for x in xs)


def _distance_numpy(ka, kb, P):
    w = _sub(*_closest_numpy(ka, kb, P))
    return np.sqrt(_dot(w, w))


def _pair_distances_numpy(pairs, ea, eb, x):
    return _distance_numpy(ea.shape[1], eb.shape[1], _gather_numpy(pairs, ea, eb, x)[1])


def _closest_points_numpy(pairs, ea, eb, x):
    ca, cb = _closest_numpy(ea.shape[1], eb.shape[1], _gather_numpy(pairs, ea, eb, x)[1])
    return np.stack([np.stack(ca, axis=1), np.stack(cb, axis=1)], axis=1)


def _chord_ccd_numpy(pairs, ea, eb, xa, xb, dev, tol, max_iter):
    ka, kb = ea.shape[1], eb.shape[1]
    rows, p0, d = _gather_numpy(pairs, ea, eb, xa, xb - xa)  # the kernel's displacements D, a vertex's once
    dev = [np.take(dev, v) for v in rows]
    slack = functools.reduce(np.maximum, dev[:ka], 0.0) + functools.reduce(np.maximum, dev[ka:], 0.0) + tol
    mean = [sum(dj[c] for dj in d) / (ka + kb) for c in range(3)]
    r = [np.sqrt(_dot(_sub(dj, mean), _sub(dj, mean))) for dj in d]  # each vertex's displacement about the mean
    lp = functools.reduce(np.maximum, r[:ka]) + functools.reduce(np.maximum, r[ka:])
    out = np.full(len(pairs), NONE)
    t = np.zeros(len(pairs))
    live = np.arange(len(pairs))
    for it in range(max_iter + 1):
        if not len(live):
            break
        gap = _distance_numpy(ka, kb, [_along(pj, t, dj) for pj, dj in zip(p0, d)]) - slack
        stop = ~(gap > tol) | (it == max_iter)  # NaN (a degenerate element): flagged, never cleared
        out[live[stop]] = t[stop]
        go = np.flatnonzero(~stop & (lp > 0.0))
        t = t[go] + gap[go] / lp[go]
        go, t = go[t <= 1.0], t[t <= 1.0]
        # the live pairs' arrays compacted once a step
        live, slack, lp = live[go], slack[go], lp[go]
        p0, d = [_at(pj, go) for pj in p0], [_at(dj, go) for dj in d]
    return out


def _segment_triangle_hits_numpy(pairs, edges, faces, x, tol):
    """The kernel's tests, each only on the pairs it could decide: the crossing test where the segment crosses the
    plane, the touching tests where an end is near the plane or the crossing point near the edge."""
    p, q, a, b, c = _gather_numpy(pairs, edges, faces, x)[1]
    ab, ac, pq = _sub(b, a), _sub(c, a), _sub(q, p)
    n = ab[1] * ac[2] - ab[2] * ac[1], ab[2] * ac[0] - ab[0] * ac[2], ab[0] * ac[1] - ab[1] * ac[0]
    sp, sq = _dot(n, _sub(p, a)), _dot(n, _sub(q, a))
    hit = np.zeros(len(pairs), dtype=bool)
    k = np.flatnonzero(((sp < 0.0) & (0.0 < sq)) | ((sq < 0.0) & (0.0 < sp)))  # is the crossing point on the triangle?
    y = _along(_at(p, k), sp[k] / (sp[k] - sq[k]), _at(pq, k))
    w = _sub(_pt_tri_numpy(y, _at(a, k), _at(b, k), _at(c, k)), y)
    hit[k] = _dot(w, w) <= tol * tol
    # A point within tol of the triangle is within tol of its plane: |sp| <= tol |n| at an end. The margin, a
    # millionth of the coordinates (in sp, of |x| |ab| |ac|), lies far above the roundings of sp and the distances.
    margin = 1e-6 * np.abs(x).max(initial=0.0)
    with np.errstate(invalid="ignore", over="ignore"):
        bound = (tol + margin) * np.sqrt(_dot(n, n)) + margin * np.sqrt(_dot(ab, ab) * _dot(ac, ac))
        near = [~(np.abs(sp) > bound), ~(np.abs(sq) > bound)]  # NaN: near
        # a crossing segment is that near the plane only within rho of the crossing point (twice the
        # parameter's range: its roundings)
        rho = 2.0 * bound[k] * np.sqrt(_dot(pq, pq)[k]) / np.abs(sp[k] - sq[k]) + (tol + margin)
    for end, near_end in zip((p, q), near):
        i = np.flatnonzero(near_end & ~hit)
        w = _sub(_pt_tri_numpy(_at(end, i), _at(a, i), _at(b, i), _at(c, i)), _at(end, i))
        hit[i] |= np.sqrt(_dot(w, w)) <= tol
    for u, v in ((a, b), (b, c), (c, a)):
        test = near[0] | near[1]
        w = _sub(_pt_seg_numpy(y, _at(u, k), _at(v, k)), y)
        test[k] |= ~(np.sqrt(_dot(w, w)) > rho)
        i = np.flatnonzero(test & ~hit)
        w = _sub(*_seg_seg_numpy(_at(p, i), _at(q, i), _at(u, i), _at(v, i)))
        hit[i] |= np.sqrt(_dot(w, w)) <= tol
    return hit


def _primitive_boxes_numpy(lo_v, hi_v, elems):
    # one gather by corner into (k, m, 3) and a reduce over its leading axis (np.take: fancy indexing is slower)
    return np.minimum.reduce(np.take(lo_v, elems.T, axis=0)), np.maximum.reduce(np.take(hi_v, elems.T, axis=0))


def _runs(starts, stops):
    """The concatenated ``arange(starts[k], stops[k])`` and each one's ``k``."""
    counts = np.maximum(stops - starts, 0)
    owner = np.repeat(np.arange(len(starts)), counts)
    value = np.repeat(starts - np.cumsum(counts) + counts, counts)
    value += np.arange(len(owner))
    return owner, value


_GRID_BIG = 729  # a box over more cells than this (none that is finite) is compared with every box of the other side


def _grid_cells(lo, hi, finite, origin, h, sweep):
    """Each box's first and last cell (rows x, y, z; the sweep axis in one layer; the origin's if not finite), which
    boxes are small, and the columns of the others (big or not finite)."""
    with np.errstate(invalid="ignore", over="ignore"):
        c0 = np.floor((np.where(finite, lo, origin[:, None]) - origin[:, None]) / h).astype(np.int64)
        c1 = np.floor((np.where(finite, hi, origin[:, None]) - origin[:, None]) / h).astype(np.int64)
    c0[sweep] = c1[sweep] = 0
    small = finite & ((c1 - c0 + 1).prod(axis=0) <= _GRID_BIG)
    return c0, c1, small, np.flatnonzero(~small)


def _grid_entries(c0, c1, rows, dims, rank_lo, rank_hi, n_ranks):
    """One entry per (box, cell it covers) of the boxes ``rows`` (in the order of their low ends along the sweep) in a
    grid of ``dims``, sorted by cell and then by low end: each entry's box and the keys (cell, rank) of its ends."""
    x, y, z = np.take(c0, rows, axis=1)
    sx, sy, sz = np.take(c1, rows, axis=1) - (x, y, z) + 1
    owner, local = _runs(np.zeros(len(rows), dtype=np.int64), sx * sy * sz)
    sy, sz = sy[owner], sz[owner]
    cell = ((x[owner] + local // (sy * sz)) * dims[1] + y[owner] + (local // sz) % sy) * dims[2] + z[owner] + local % sz
    # a stable sort by cell keeps the low ends' order within one (and is a radix sort of 16-bit keys)
    order = np.argsort(cell.astype(np.uint16) if dims.prod() <= 1 << 16 else cell, kind="stable")
    box, cell = rows[owner[order]], cell[order] * n_ranks
    return box, cell + rank_lo[box], cell + rank_hi[box]


def _overlaps_numpy(lo_a, hi_a, ea, lo_b, hi_b, eb, self_join):
    """Pairs ``(i, j)`` (sorted) of boxes that overlap or touch, sharing no vertex (``i < j`` in a self join), in
    whole arrays: a uniform grid over two axes and in each cell a sweep along the third (each box with the boxes
    starting within its span), the other two axes tested exactly, the repeats of boxes that share several cells
    dropped; boxes over more than :data:`_GRID_BIG` cells, or not finite, against every box of the other side."""
    if not len(lo_a) or not len(lo_b):
        return np.empty((0, 2), dtype=np.int64)
    la, ha, lb, hb = (np.ascontiguousarray(c.T) for c in (lo_a, hi_a, lo_b, hi_b))  # rows x, y, z: fast gathers
    fa = np.isfinite(la).all(axis=0) & np.isfinite(ha).all(axis=0)
    fb = np.isfinite(lb).all(axis=0) & np.isfinite(hb).all(axis=0)
    lo = np.concatenate([la.compress(fa, axis=1), lb.compress(fb, axis=1)], axis=1)
    hi = np.concatenate([ha.compress(fa, axis=1), hb.compress(fb, axis=1)], axis=1)
    origin, h, sweep = np.zeros(3), 1.0, 0
    if lo.shape[1]:  # cells as large as 9 in 10 boxes and an eighth of the largest; the sweep along the thinnest axis
        origin, span = lo.min(axis=1), hi - lo
        ext = span.max(axis=0)
        h = max(float(np.quantile(ext, 0.9)), float(ext.max()) / 8.0, float((hi.max(axis=1) - origin).max()) / 1024.0,
                np.finfo(float).tiny)
        sweep = int(np.argmin(span.sum(axis=1)))
    a0, a1, small_a, big_a = _grid_cells(la, ha, fa, origin, h, sweep)
    b0, b1, small_b, big_b = _grid_cells(lb, hb, fb, origin, h, sweep)
    dims = np.maximum(a1.max(axis=1), b1.max(axis=1)) + 1
    # the ends' ranks along the sweep, low ends first and A's before B's on ties: lo <= hi exactly when rank < rank,
    # and a tie of low ends counts as A's first (the runs below split on it)
    ends = [lb[sweep], hb[sweep]] if self_join else [la[sweep], lb[sweep], ha[sweep], hb[sweep]]
    by_end = np.argsort(np.concatenate(ends), kind="stable")
    rank = np.empty(len(by_end), dtype=np.int64)
    rank[by_end] = np.arange(len(rank))
    na = 0 if self_join else len(lo_a)
    rows_b = np.compress((by_end >= na) & (by_end < na + len(lo_b)), by_end) - na  # B's boxes by their low ends
    rows_b = np.compress(small_b[rows_b], rows_b)  # the small ones
    if self_join:  # each entry with the next ones of its cell that start within its span
        jb, sb, tb = _grid_entries(b0, b1, rows_b, dims, rank[:len(lo_b)], rank[len(lo_b):], len(rank))
        e, r = _runs(np.arange(1, len(sb) + 1), np.searchsorted(sb, tb))
        i, j = jb[e], jb[r]
    else:  # B's entries starting within the span of A's (a tie of low ends included), then A's within B's
        rlo_a, rlo_b, rhi_a, rhi_b = np.split(rank, np.cumsum([na, len(lo_b), na]))
        rows_a = np.compress(by_end < na, by_end)
        ia, sa, ta = _grid_entries(a0, a1, np.compress(small_a[rows_a], rows_a), dims, rlo_a, rhi_a, len(rank))
        jb, sb, tb = _grid_entries(b0, b1, rows_b, dims, rlo_b, rhi_b, len(rank))
        e, r = _runs(np.searchsorted(sb, sa), np.searchsorted(sb, ta))
        i, j = ia[e], jb[r]
        r, e = _runs(np.searchsorted(sa, sb), np.searchsorted(sa, tb))
        i, j = np.concatenate([i, ia[e]]), np.concatenate([j, jb[r]])
    del e, r  # the candidates' arrays are large: the fewer alive at once, the fewer fresh pages to fault in
    for axis in (sweep + 1) % 3, (sweep + 2) % 3:  # the exact test on the other two axes
        keep = np.take(la[axis], i) <= np.take(hb[axis], j)
        keep &= np.take(lb[axis], j) <= np.take(ha[axis], i)
        i, j = np.compress(keep, i), np.compress(keep, j)  # np.compress: a boolean index is slower
    parts_i, parts_j = [i], [j]
    # big A with all of B, small A with big B
    for rows_a, rows_b in ((big_a, np.arange(len(lo_b))), (np.flatnonzero(small_a), big_b)):
        block = max(1, 2_000_000 // max(1, len(rows_b)))
        for s in range(0, len(rows_a) if len(rows_b) else 0, block):
            ra = rows_a[s:s + block]
            x, y = np.nonzero(np.all((lo_a[ra, None] <= hi_b[None, rows_b]) & (lo_b[None, rows_b] <= hi_a[ra, None]), axis=-1))
            parts_i.append(ra[x])
            parts_j.append(rows_b[y])
    i, j = np.concatenate(parts_i), np.concatenate(parts_j)
    if self_join:  # each pair once as (i < j); a box does not pair with itself
        i, j = np.minimum(i, j), np.maximum(i, j)
    keep = (j > i) if self_join else np.ones(len(i), dtype=bool)
    for u in ea.T:  # sharing no vertex
        for v in eb.T:
            keep &= np.take(u, i) != np.take(v, j)
    code = np.sort(np.compress(keep, i) * len(lo_b) + np.compress(keep, j))
    code = np.compress(np.r_[True, code[1:] != code[:-1]][:len(code)], code)  # once from each cell a pair shares
    return np.stack([code // len(lo_b), code % len(lo_b)], axis=1)


def _box_pairs_numpy(lo_a, hi_a, ea, lo_b=None, hi_b=None, eb=None) -> np.ndarray:
    if lo_b is None:
        return _overlaps_numpy(lo_a, hi_a, ea, lo_a, hi_a, ea, True)
    return _overlaps_numpy(lo_a, hi_a, ea, lo_b, hi_b, eb, False)


def kept_pairs(pairs, mb: int, excluded) -> np.ndarray:
    """The pairs ``(p, 2)`` whose codes ``i * mb + j`` are not in ``excluded`` (sorted codes, or None): a binary
    search, where ``np.isin`` sorts or hashes the codes anew on every call."""
    if excluded is None or not len(excluded):
        return pairs
    code = pairs[:, 0] * mb + pairs[:, 1]
    return pairs[excluded[np.minimum(np.searchsorted(excluded, code), len(excluded) - 1)] != code]


def _chord_pass_numpy(lo_a, hi_a, ea, lo_b, hi_b, eb, self_join, excluded, xa, xb, dev, tol):
    pairs = kept_pairs(_overlaps_numpy(lo_a, hi_a, ea, lo_b, hi_b, eb, self_join), len(eb), excluded)
    toi = _chord_ccd_numpy(pairs, ea, eb, xa, xb, dev, tol, 10_000)
    hit = toi < NONE
    return pairs[hit], toi[hit]


# Sizes for backend.pick, in a flow's vertices (numba from backend.NUMBA_FROM = 20,000), where numpy's extra time
# a call reaches what numba's import and cached collision kernels cost once, about 0.6 s (benchmarks/backends.py):
# the grid passes from 6,000 boxes a call (numpy about 3x slower), so a box weighs 20,000 / 6,000 vertices; the
# per-pair kernels from 100,000 pairs (numpy 10-20x slower, but about 1.5 us a pair), so a pair weighs 0.2.
BOX_WEIGHT = 10 / 3
PAIR_WEIGHT = 0.2


def _pairs_size(pairs, *rest):
    return PAIR_WEIGHT * len(pairs)


def _pass_size(lo_a, hi_a, ea, lo_b, hi_b, eb, self_join, *rest):
    return BOX_WEIGHT * (len(lo_a) + (0 if self_join else len(lo_b)))


#: ``pair_distances(pairs, ea, eb, x)``: the distance ``(m,)`` between primitives ``ea[pairs[:, 0]]`` and
#: ``eb[pairs[:, 1]]`` at positions ``x`` (NaN possible for a degenerate element: callers count it as touching).
pair_distances = pick(_pair_distances_numba, _pair_distances_numpy, size=_pairs_size)
#: ``closest_points(pairs, ea, eb, x)``: the closest points ``(m, 2, 3)`` of each pair, A's then B's.
closest_points = pick(_closest_points_numba, _closest_points_numpy, size=_pairs_size)
#: ``chord_ccd(pairs, ea, eb, xa, xb, dev, tol, max_iter)``: per pair, a lower bound in [0, 1] on the local
#: time at which it may come within ``tol`` (its vertices on their chords, each straying ``dev``; the pair
#: inflated by A's largest ``dev`` plus B's), or :data:`NONE` if cleared; after ``max_iter`` steps a pair
#: is returned at the time reached (flagged, never cleared).
chord_ccd = pick(_chord_ccd_numba, _chord_ccd_numpy, size=_pairs_size)
#: ``segment_triangle_hits(pairs, edges, faces, x, tol)``: whether segment ``edges[p0]`` meets triangle
#: ``faces[p1]`` within ``tol`` (crossing its plane inside it, an end on it, or the segment on one of its edges).
segment_triangle_hits = pick(_segment_triangle_hits_numba, _segment_triangle_hits_numpy, size=_pairs_size)
#: ``primitive_boxes(lo_v, hi_v, elems)``: the boxes ``(lo, hi)`` of primitives from their vertices' boxes.
primitive_boxes = pick(_primitive_boxes_numba, _primitive_boxes_numpy, size=lambda lo_v, hi_v, elems: BOX_WEIGHT * len(elems))
#: ``box_pairs(lo_a, hi_a, ea, lo_b=None, hi_b=None, eb=None)``: index pairs ``(p, 2)`` of overlapping (or
#: touching) boxes of A and B whose primitives share no vertex; A with itself (``i < j``) when B is omitted.
#: numpy's grid under both backends: only the static contacts of the end shapes use it, once per pair of shapes.
box_pairs = _box_pairs_numpy
#: ``chord_pass(lo_a, hi_a, ea, lo_b, hi_b, eb, self_join, excluded, xa, xb, dev, tol)``: the pairs ``(p, 2)``
#: of overlapping swept boxes, sharing no vertex and not ``excluded`` (sorted codes ``i * mb + j``), that the
#: chord's advancement cannot clear, grouped by ``i``, and their local times (no contact earlier).
chord_pass = pick(_chord_pass_numba, _chord_pass_numpy, size=_pass_size)
