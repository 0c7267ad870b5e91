"""Distances between primitives, and continuous collision detection along chords.

A *primitive pair* is two small sets of vertices: A (a point, ``ka = 1``, or a segment, ``ka = 2``)
and B (a point, segment or triangle, ``kb = 1, 2, 3``). The kinds used are point-point (VV),
point-segment (VE), segment-segment (EE) and point-triangle (VF); together they catch the first
contact of any two curves or surfaces (at first contact, a vertex touches a face or an edge touches
an edge). All computations are in 3D; 2D shapes are lifted to z = 0.

:func:`chord_ccd` is additive continuous collision detection (conservative advancement, as in Li et
al. 2021 and ipctk's AdditiveCCD) on linear trajectories, with each vertex allowed to stray ``dev``
from its chord: the distance between the primitives changes at most by ``lp`` per unit time, where
``lp`` is the largest relative displacement of a point of A against a point of B (displacements
taken relative to their mean), so stepping by ``(d - slack) / lp`` can never step over a contact.
"""

from __future__ import annotations

import math

import numpy as np

from ..tolerances import TOL
from ._jit import jit, pjit, prange

__all__ = ["pair_distances", "chord_ccd", "closest_points", "segment_triangle_hits", "NONE"]

#: Returned by :func:`chord_ccd` for a pair that does not come within the tolerance.
NONE = 2.0

#: Tolerances.parallel_segments, a compile-time constant of the kernels
_PARALLEL = TOL.parallel_segments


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
def pair_distances(pairs, ea, eb, x):
    """Distance ``(m,)`` between primitive ``ea[pairs[:, 0]]`` and ``eb[pairs[:, 1]]`` at positions x.

    Parameters
    ----------
    pairs : ndarray of int64, shape (m, 2)
        Rows ``(i, j)``: primitive ``ea[i]`` of A against ``eb[j]`` of B.
    ea : ndarray of int64, shape (ma, ka)
        Primitives of A as rows of vertex indices (ka = 1 point, 2 segment).
    eb : ndarray of int64, shape (mb, kb)
        Primitives of B (kb = 1 point, 2 segment, 3 triangle).
    x : ndarray of float64, shape (n, 3)
        Positions of all vertices.

    Returns
    -------
    ndarray, shape (m,)
        Euclidean distance between the closest points of each pair; NaN is possible for a
        degenerate element (callers treat it as touching).

    Examples
    --------
    >>> import numpy as np
    >>> x = np.array([[0.0, 0.0, 0.0], [2.0, 0.0, 0.0], [1.0, 3.0, 0.0]])
    >>> points, segments = np.arange(3)[:, None], np.array([[0, 1]])
    >>> pair_distances(np.array([[2, 0]]), points, segments, x).tolist()  # point 2 to segment 0-1
    [3.0]
    """
    m = pairs.shape[0]
    ka, kb = ea.shape[1], eb.shape[1]
    out = np.empty(m)
    for i in prange(m):
        P = np.empty((4, 3))
        _gather(P, pairs[i, 0], pairs[i, 1], ea, eb, ka, kb, x)
        out[i] = _dist(ka, kb, P)
    return out


@pjit
def closest_points(pairs, ea, eb, x):
    """Closest points ``(m, 2, 3)`` of each primitive pair at positions x (where they touch).

    Parameters
    ----------
    pairs : ndarray of int64, shape (m, 2)
        Rows ``(i, j)``: primitive ``ea[i]`` of A against ``eb[j]`` of B.
    ea : ndarray of int64, shape (ma, ka)
        Primitives of A as rows of vertex indices (ka = 1 point, 2 segment).
    eb : ndarray of int64, shape (mb, kb)
        Primitives of B (kb = 1 point, 2 segment, 3 triangle).
    x : ndarray of float64, shape (n, 3)
        Positions of all vertices.

    Returns
    -------
    ndarray, shape (m, 2, 3)
        For each pair, the point of A's primitive and the point of B's primitive closest to each
        other.

    Examples
    --------
    >>> import numpy as np
    >>> x = np.array([[0.0, 0.0, 0.0], [2.0, 0.0, 0.0], [1.0, 3.0, 0.0]])
    >>> closest_points(np.array([[2, 0]]), np.arange(3)[:, None], np.array([[0, 1]]), x).tolist()
    [[[1.0, 3.0, 0.0], [1.0, 0.0, 0.0]]]
    """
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
def load_pair(P0, D, ia, ib, ea, eb, xa, xb, dev):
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


def _chord_ccd(pairs, ea, eb, xa, xb, dev, tol, max_iter):
    """First local time in [0, 1] at which a primitive pair may come within ``tol``.

    Each vertex runs along its chord ``xa -> xb`` and may stray ``dev`` from it. Returns ``(m,)``:
    a conservative lower bound on that time (no contact earlier), or :data:`NONE`. A pair whose
    advancement has not settled after ``max_iter`` steps is returned at the time reached (flagged,
    never cleared).

    Parameters
    ----------
    pairs : ndarray of int64, shape (m, 2)
        Rows ``(i, j)``: primitive ``ea[i]`` of A against ``eb[j]`` of B.
    ea : ndarray of int64, shape (ma, ka)
        Primitives of A as rows of vertex indices (ka = 1 point, 2 segment).
    eb : ndarray of int64, shape (mb, kb)
        Primitives of B (kb = 1 point, 2 segment, 3 triangle).
    xa, xb : ndarray of float64, shape (n, 3)
        Positions of all vertices at the chord's start (local time 0) and end (1).
    dev : ndarray of float64, shape (n,)
        How far each vertex may stray from its chord; a pair is inflated by the largest ``dev``
        of A's vertices plus that of B's.
    tol : float
        Distance at which two primitives count as touching.
    max_iter : int
        Advancement steps per pair before giving up (and flagging it).

    Returns
    -------
    ndarray, shape (m,)
        Local times in [0, 1], or :data:`NONE` (2.0) for a pair cleared on the whole chord.

    Notes
    -----
    ``chord_ccd`` runs the pairs in parallel; ``chord_ccd_serial`` is the same on one thread,
    faster for a few pairs.

    Examples
    --------
    A point crossing a segment half-way along the chord, and one passing at distance 1:

    >>> import numpy as np
    >>> xa = np.array([[0.0, -1.0, 0.0], [-1.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, -1.0, 1.0]])
    >>> xb = xa + [0.0, 2.0, 0.0]
    >>> xb[1:3] = xa[1:3]  # the segment stays put
    >>> pairs = np.array([[0, 0], [3, 0]])
    >>> toi = chord_ccd(pairs, np.arange(4)[:, None], np.array([[1, 2]]), xa, xb, np.zeros(4), 1e-9, 1000)
    >>> round(float(toi[0]), 6), float(toi[1]) == NONE
    (0.5, True)
    """
    m = pairs.shape[0]
    ka, kb = ea.shape[1], eb.shape[1]
    out = np.empty(m)
    nchunk = 64
    for c in prange((m + nchunk - 1) // nchunk):
        P0 = np.empty((4, 3))
        D = np.empty((4, 3))
        P = np.empty((4, 3))
        for i in range(c * nchunk, min(m, (c + 1) * nchunk)):
            slack = load_pair(P0, D, pairs[i, 0], pairs[i, 1], ea, eb, xa, xb, dev)
            out[i] = advance(P0, D, P, ka, kb, slack + tol, tol, max_iter)
    return out


#: Parallel on all cores (many pairs) and serial (a few pairs: thread start-up costs more than the work).
chord_ccd = pjit(_chord_ccd)
chord_ccd_serial = jit(_chord_ccd)


@jit
def advance(P0, D, P, ka, kb, slack, tol, max_iter):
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


@pjit
def segment_triangle_hits(pairs, edges, faces, x, tol):
    """Whether segment ``edges[p0]`` meets triangle ``faces[p1]`` (within ``tol``), ``(m,)`` bool.

    A hit is the segment crossing the triangle's plane at a point within ``tol`` of the triangle,
    an end of the segment within ``tol`` of the triangle, or the segment within ``tol`` of one of
    its edges.

    Parameters
    ----------
    pairs : ndarray of int64, shape (m, 2)
        Rows ``(p0, p1)``: an index into ``edges`` and one into ``faces``.
    edges : ndarray of int64, shape (me, 2)
        Segments as vertex index pairs.
    faces : ndarray of int64, shape (mf, 3)
        Triangles as vertex index triples.
    x : ndarray of float64, shape (n, 3)
        Positions of all vertices.
    tol : float
        Distance at which they count as meeting.

    Returns
    -------
    ndarray of bool, shape (m,)

    Examples
    --------
    >>> import numpy as np
    >>> x = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0],
    ...               [0.2, 0.2, -1.0], [0.2, 0.2, 1.0], [2.0, 2.0, -1.0], [2.0, 2.0, 1.0]])
    >>> edges, faces = np.array([[3, 4], [5, 6]]), np.array([[0, 1, 2]])
    >>> segment_triangle_hits(np.array([[0, 0], [1, 0]]), edges, faces, x, 1e-9).tolist()
    [True, False]
    """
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
            if _dist(1, 3, P) <= tol:
                hit = True
            for j in range(3):
                P[0, j] = q[j]
            if _dist(1, 3, P) <= tol:
                hit = True
            for r in range(3):
                u, v = f[r], f[(r + 1) % 3]
                for j in range(3):
                    P[0, j] = p[j]
                    P[1, j] = q[j]
                    P[2, j] = x[u, j]
                    P[3, j] = x[v, j]
                if _dist(2, 2, P) <= tol:
                    hit = True
        out[i] = hit
    return out
