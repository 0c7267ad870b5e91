"""Best-fit rotations of CSR neighbourhoods (vertex i's is ``cols[indptr[i]:indptr[i + 1]]``), fused.

Each copy is centred on its centroid and the rotation maximising ``trace(R M)``, ``M = sum_j a_j b_j^T``,
is sought (Kabsch). 2D: ``rot(atan2(sum a x b, sum a . b))``. 3D: Horn's unit quaternion, the eigenvector
of the largest eigenvalue ``l1`` of the traceless 4 x 4 ``N(M)`` (always proper: the det-corrected SVD):
numba finds ``l1`` by Newton's method on N's characteristic polynomial from an upper bound and the
eigenvector from the adjugate of ``N - l1 I`` (two steps of inverse iteration); the numpy path does the
same on arrays, all neighbourhoods at once, Newton's steps from l1's closed form where l1 is a simple root.
``gap = -trace(adj(N - l1 I)) / (12 |M|_F^3)`` bounds ``(l1 - l2) / |M|_F`` from below; the caller refits
vertices whose gap is small or NaN by the SVD (docs/frames.md).
"""

from __future__ import annotations

import numpy as np

from .backend import PARALLEL_FROM, inline, jit, pick, prange, sized

__all__ = ["one_rings", "upper_edges", "neighbourhood_rotations", "cross_covariances"]

#: Newton steps on the characteristic polynomial at most (a handful suffice; near a double root the SVD decides).
_NEWTON = 60


@inline
def _adjugate(a00, a01, a02, a03, a11, a12, a13, a22, a23, a33):  # pragma: no cover - compiled
    # adjugate (det times inverse) of a symmetric 4 x 4 by the 2 x 2 minors of rows (0, 1) and (2, 3):
    # its upper triangle b00, b01, b02, b03, b11, b12, b13, b22, b23, b33, and the determinant
    s0 = a00 * a11 - a01 * a01
    s1 = a00 * a12 - a01 * a02
    s2 = a00 * a13 - a01 * a03
    s3 = a01 * a12 - a11 * a02
    s4 = a01 * a13 - a11 * a03
    s5 = a02 * a13 - a12 * a03
    c5 = a22 * a33 - a23 * a23
    c4 = a12 * a33 - a13 * a23
    c3 = a12 * a23 - a13 * a22
    c2 = a02 * a33 - a03 * a23
    c1 = a02 * a23 - a03 * a22
    c0 = a02 * a13 - a03 * a12
    return (
        a11 * c5 - a12 * c4 + a13 * c3,
        -a01 * c5 + a02 * c4 - a03 * c3,
        a13 * s5 - a23 * s4 + a33 * s3,
        -a12 * s5 + a22 * s4 - a23 * s3,
        a00 * c5 - a02 * c2 + a03 * c1,
        -a03 * s5 + a23 * s2 - a33 * s1,
        a02 * s5 - a22 * s2 + a23 * s1,
        a03 * s4 - a13 * s2 + a33 * s0,
        -a02 * s4 + a12 * s2 - a23 * s0,
        a02 * s3 - a12 * s1 + a22 * s0,
        s0 * c5 - s1 * c4 + s2 * c3 + s3 * c2 - s4 * c1 + s5 * c0,
    )


@inline
def _horn3_one(p0, p1, sc, indptr, cols, rot, gap, rank, i):  # pragma: no cover - compiled; measured through its results
    lo, hi = indptr[i], indptr[i + 1]
    k = hi - lo
    u0 = u1 = u2 = v0 = v1 = v2 = 0.0
    for t in range(lo, hi):
        j = cols[t]
        u0 += p0[j, 0] * sc
        u1 += p0[j, 1] * sc
        u2 += p0[j, 2] * sc
        v0 += p1[j, 0] * sc
        v1 += p1[j, 1] * sc
        v2 += p1[j, 2] * sc
    ik = 1.0 / k
    u0, u1, u2, v0, v1, v2 = u0 * ik, u1 * ik, u2 * ik, v0 * ik, v1 * ik, v2 * ik
    sxx = sxy = sxz = syx = syy = syz = szx = szy = szz = 0.0
    ga = gb = 0.0
    for t in range(lo, hi):
        j = cols[t]
        ax, ay, az = p0[j, 0] * sc - u0, p0[j, 1] * sc - u1, p0[j, 2] * sc - u2
        bx, by, bz = p1[j, 0] * sc - v0, p1[j, 1] * sc - v1, p1[j, 2] * sc - v2
        sxx += ax * bx
        sxy += ax * by
        sxz += ax * bz
        syx += ay * bx
        syy += ay * by
        syz += ay * bz
        szx += az * bx
        szy += az * by
        szz += az * bz
        ga += ax * ax + ay * ay + az * az
        gb += bx * bx + by * by + bz * bz
    m = max(abs(sxx), abs(sxy), abs(sxz), abs(syx), abs(syy), abs(syz), abs(szx), abs(szy), abs(szz))
    if not (m > 0.0 and m < np.inf):  # zero (coincident points) or not finite: the SVD decides
        gap[i] = np.nan
        for r in range(3):
            for c in range(3):
                rot[i, r, c] = np.nan
        return
    im = 1.0 / m
    sxx, sxy, sxz, syx, syy, syz, szx, szy, szz = sxx * im, sxy * im, sxz * im, syx * im, syy * im, syz * im, szx * im, szy * im, szz * im
    # Horn's N (symmetric, traceless)
    n00 = sxx + syy + szz
    n01 = syz - szy
    n02 = szx - sxz
    n03 = sxy - syx
    n11 = sxx - syy - szz
    n12 = sxy + syx
    n13 = szx + sxz
    n22 = -sxx + syy - szz
    n23 = syz + szy
    n33 = -sxx - syy + szz
    f2 = sxx * sxx + sxy * sxy + sxz * sxz + syx * syx + syy * syy + syz * syz + szx * szx + szy * szy + szz * szz
    det_m = sxx * (syy * szz - syz * szy) - sxy * (syx * szz - syz * szx) + sxz * (syx * szy - syy * szx)
    # |cof M|_F^2 = s1^2 s2^2 + s1^2 s3^2 + s2^2 s3^2: at most rank |M|_F^4 where M is (near) rank 1 (points on a
    # line): l1 = l2 there and no gap figure is trustworthy, so the SVD decides (and refuses, as its rank test does)
    e2 = ((syy * szz - syz * szy) ** 2 + (syz * szx - syx * szz) ** 2 + (syx * szy - syy * szx) ** 2
          + (szy * sxz - szz * sxy) ** 2 + (szz * sxx - szx * sxz) ** 2 + (szx * sxy - szy * sxx) ** 2
          + (sxy * syz - sxz * syy) ** 2 + (sxz * syx - sxx * syz) ** 2 + (sxx * syy - sxy * syx) ** 2)
    if not e2 > rank * f2 * f2:
        gap[i] = np.nan
        for r in range(3):
            for c in range(3):
                rot[i, r, c] = np.nan
        return
    det_n = _adjugate(n00, n01, n02, n03, n11, n12, n13, n22, n23, n33)[10]
    c2, c1 = -2.0 * f2, -8.0 * det_m
    # upper bounds of l1 = max trace(R M): the nuclear norm <= sqrt(3) |M|_F, and (|a|^2 + |b|^2) / 2
    lam = min(np.sqrt(3.0 * f2), 0.5 * (ga + gb) * im)
    for _ in range(_NEWTON):
        pv = ((lam * lam + c2) * lam + c1) * lam + det_n
        dv = (4.0 * lam * lam + 2.0 * c2) * lam + c1
        if not dv > 0.0:
            break
        step = pv / dv
        lam -= step
        if abs(step) <= 1e-9 * lam:  # quadratic convergence: the error left is about step^2
            break
    b00, b01, b02, b03, b11, b12, b13, b22, b23, b33, _ = _adjugate(
        n00 - lam, n01, n02, n03, n11 - lam, n12, n13, n22 - lam, n23, n33 - lam
    )
    gap[i] = -(b00 + b11 + b22 + b33) / (12.0 * f2 * np.sqrt(f2))
    # the column of the largest diagonal entry (|q_c|^2 >= 1/4 of it), then inverse iteration
    q0, q1, q2, q3, big = b00, b01, b02, b03, abs(b00)
    if abs(b11) > big:
        q0, q1, q2, q3, big = b01, b11, b12, b13, abs(b11)
    if abs(b22) > big:
        q0, q1, q2, q3, big = b02, b12, b22, b23, abs(b22)
    if abs(b33) > big:
        q0, q1, q2, q3 = b03, b13, b23, b33
    for _ in range(2):  # no overflow: after the scaling the entries are at most about 6^3
        q0, q1, q2, q3 = (
            b00 * q0 + b01 * q1 + b02 * q2 + b03 * q3,
            b01 * q0 + b11 * q1 + b12 * q2 + b13 * q3,
            b02 * q0 + b12 * q1 + b22 * q2 + b23 * q3,
            b03 * q0 + b13 * q1 + b23 * q2 + b33 * q3,
        )
    s = 1.0 / np.sqrt(q0 * q0 + q1 * q1 + q2 * q2 + q3 * q3)
    w, x, y, z = q0 * s, q1 * s, q2 * s, q3 * s
    rot[i, 0, 0] = 1.0 - 2.0 * (y * y + z * z)
    rot[i, 0, 1] = 2.0 * (x * y - z * w)
    rot[i, 0, 2] = 2.0 * (x * z + y * w)
    rot[i, 1, 0] = 2.0 * (x * y + z * w)
    rot[i, 1, 1] = 1.0 - 2.0 * (x * x + z * z)
    rot[i, 1, 2] = 2.0 * (y * z - x * w)
    rot[i, 2, 0] = 2.0 * (x * z - y * w)
    rot[i, 2, 1] = 2.0 * (y * z + x * w)
    rot[i, 2, 2] = 1.0 - 2.0 * (x * x + y * y)


@sized(3)
def _horn3(p0, p1, sc, indptr, cols, rot, gap, rank):  # pragma: no cover - compiled; serial below backend.PARALLEL_FROM
    n = indptr.shape[0] - 1
    for i in prange(n):
        _horn3_one(p0, p1, sc, indptr, cols, rot, gap, rank, i)


@inline
def _turn2_one(p0, p1, sc, indptr, cols, rot, i):  # pragma: no cover - compiled; measured through its results
    lo, hi = indptr[i], indptr[i + 1]
    k = hi - lo
    u0 = u1 = v0 = v1 = 0.0
    for t in range(lo, hi):
        j = cols[t]
        u0 += p0[j, 0] * sc
        u1 += p0[j, 1] * sc
        v0 += p1[j, 0] * sc
        v1 += p1[j, 1] * sc
    u0, u1, v0, v1 = u0 / k, u1 / k, v0 / k, v1 / k
    dot = cross = 0.0
    for t in range(lo, hi):
        j = cols[t]
        ax, ay = p0[j, 0] * sc - u0, p0[j, 1] * sc - u1
        bx, by = p1[j, 0] * sc - v0, p1[j, 1] * sc - v1
        dot += ax * bx + ay * by
        cross += ax * by - ay * bx
    a = np.arctan2(cross, dot)
    c, s = np.cos(a), np.sin(a)
    rot[i, 0, 0], rot[i, 0, 1], rot[i, 1, 0], rot[i, 1, 1] = c, -s, s, c


@sized(3)
def _turn2(p0, p1, sc, indptr, cols, rot):  # pragma: no cover - compiled; serial below backend.PARALLEL_FROM
    n = indptr.shape[0] - 1
    for i in prange(n):
        _turn2_one(p0, p1, sc, indptr, cols, rot, i)


@sized(0)
def _scatter(cells, cyclic, n, count, start, cols):  # pragma: no cover - compiled; measured through its results
    # each vertex itself first, then both ends of every pair of consecutive corners (equal ends add nothing);
    # chunk c of the cells counts into count[c] and writes after the chunks before it: rows are sorted later
    m, k = cells.shape
    chunks = count.shape[0]
    pairs = k if cyclic else k - 1
    for c in prange(chunks):
        for t in range(c * m // chunks, (c + 1) * m // chunks):
            for j in range(pairs):
                a, b = cells[t, j], cells[t, (j + 1) % k]
                if a != b:
                    count[c, a] += 1
                    count[c, b] += 1
    s = 0
    for i in range(n):
        start[i] = s
        cols[s] = i
        s += 1
        for c in range(chunks):
            v = count[c, i]
            count[c, i] = s
            s += v
    start[n] = s
    for c in prange(chunks):
        for t in range(c * m // chunks, (c + 1) * m // chunks):
            for j in range(pairs):
                a, b = cells[t, j], cells[t, (j + 1) % k]
                if a != b:
                    cols[count[c, a]] = b
                    count[c, a] += 1
                    cols[count[c, b]] = a
                    count[c, b] += 1


@inline
def _sort_rows_one(start, cols, kept, i):  # pragma: no cover - compiled; measured through its results
    # sort each row (insertion sort: rows are short) and move its distinct entries to its front
    lo, hi = start[i], start[i + 1]
    for t in range(lo + 1, hi):
        v = cols[t]
        u = t - 1
        while u >= lo and cols[u] > v:
            cols[u + 1] = cols[u]
            u -= 1
        cols[u + 1] = v
    w = lo + 1
    for t in range(lo + 1, hi):
        if cols[t] != cols[w - 1]:
            cols[w] = cols[t]
            w += 1
    kept[i] = w - lo


@sized(0)
def _sort_rows(start, cols, kept):  # pragma: no cover - compiled; serial below backend.PARALLEL_FROM
    n = start.shape[0] - 1
    for i in prange(n):
        _sort_rows_one(start, cols, kept, i)


@inline
def _compact_one(start, cols, indptr, out, i):  # pragma: no cover - compiled; measured through its results
    lo, k = start[i], indptr[i + 1] - indptr[i]
    for t in range(k):
        out[indptr[i] + t] = cols[lo + t]


@sized(2)
def _compact(start, cols, indptr, out):  # pragma: no cover - compiled; serial below backend.PARALLEL_FROM
    n = start.shape[0] - 1
    for i in prange(n):
        _compact_one(start, cols, indptr, out, i)


def _one_rings_numpy(cells: np.ndarray, n: int, cyclic: bool = False):
    c = np.asarray(cells, dtype=np.int64)
    a, b = (c, c[:, np.r_[1 : c.shape[1], 0]]) if cyclic else (c[:, :-1], c[:, 1:])
    # vertex numbers in the smallest unsigned type: stable argsorts of 8 and 16 bit keys are radix sorts
    key = np.min_scalar_type(n)
    lo, hi = np.minimum(a, b).astype(key).ravel(), np.maximum(a, b).astype(key).ravel()
    o = np.argsort(hi, kind="stable")
    o = o[np.argsort(lo[o], kind="stable")]  # sorted by (lo, hi): duplicates adjacent
    lo, hi = lo[o], hi[o]
    new = np.r_[True, (lo[1:] != lo[:-1]) | (hi[1:] != hi[:-1])] & (lo != hi)  # equal ends add nothing
    lo, hi = lo[new], hi[new]
    # row i: its lower neighbours (edges (lo, i)), itself, its upper ones (edges (i, hi)), in order if sorted stably
    own = np.arange(n, dtype=key)
    rows = np.concatenate([hi, own, lo])
    indptr = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(np.bincount(rows, minlength=n), out=indptr[1:])
    return indptr, np.concatenate([lo, own, hi])[np.argsort(rows, kind="stable")].astype(np.int64)


def _one_rings_numba(cells: np.ndarray, n: int, cyclic: bool = False):
    from numba import get_num_threads

    c = np.ascontiguousarray(cells, dtype=np.int64)
    pairs = c.shape[1] if cyclic else c.shape[1] - 1
    chunks = min(get_num_threads(), 8) if c.size >= PARALLEL_FROM else 1
    start = np.empty(n + 1, dtype=np.int64)
    cols = np.empty(n + 2 * pairs * len(c), dtype=np.int64)
    _scatter(c, bool(cyclic), n, np.zeros((chunks, n), dtype=np.int64), start, cols)
    kept = np.empty(n, dtype=np.int64)
    _sort_rows(start, cols, kept)
    indptr = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(kept, out=indptr[1:])
    if indptr[-1] == len(cols):  # no duplicates: already compact
        return indptr, cols
    out = np.empty(indptr[-1], dtype=np.int64)
    _compact(start, cols, indptr, out)
    return indptr, out


@jit
def _upper(indptr, cols, out):  # pragma: no cover - compiled; measured through its results
    m = 0
    for i in range(indptr.shape[0] - 1):
        for t in range(indptr[i], indptr[i + 1]):
            if cols[t] > i:
                out[m, 0] = i
                out[m, 1] = cols[t]
                m += 1
    return m


def _upper_edges_numpy(indptr: np.ndarray, cols: np.ndarray) -> np.ndarray:
    rows = np.arange(len(indptr) - 1, dtype=np.int64).repeat(indptr[1:] - indptr[:-1])
    keep = (cols > rows).nonzero()[0]
    out = np.empty((len(keep), 2), dtype=np.int64)
    out[:, 0] = rows[keep]
    out[:, 1] = cols[keep]
    return out


def _upper_edges_numba(indptr: np.ndarray, cols: np.ndarray) -> np.ndarray:
    n = len(indptr) - 1
    out = np.empty(((len(cols) - n) // 2 + 1, 2), dtype=np.int64)  # each edge is in two rows
    m = _upper(indptr, cols, out)
    return out[:m]


def cross_covariances(p0: np.ndarray, p1: np.ndarray, indptr: np.ndarray, cols: np.ndarray) -> np.ndarray:
    """``M_i = sum_j a_j b_j^T`` ``(n, d, d)`` of the centred neighbourhoods (numpy; every row non-empty)."""
    n, d = len(indptr) - 1, p0.shape[1]
    cov = np.empty((n, d, d))
    if n == 0:
        return cov
    deg = np.diff(indptr).astype(np.float64)
    start = indptr[:-1]
    rows = np.repeat(np.arange(n), np.diff(indptr))
    a, b = p0[cols], p1[cols]
    with np.errstate(over="ignore", invalid="ignore"):  # an overflow is refused by the caller
        a -= (np.add.reduceat(a, start, axis=0) / deg[:, None])[rows]
        b -= (np.add.reduceat(b, start, axis=0) / deg[:, None])[rows]
        for i in range(d):  # component by component: temporaries of one column per edge, not d*d
            for j in range(d):
                cov[:, i, j] = np.add.reduceat(a[:, i] * b[:, j], start)
    return cov


def _centred_products(xy: np.ndarray, indptr: np.ndarray, cols: np.ndarray):
    """The 3D sums ``M`` ``(3, 3, n)`` of :func:`cross_covariances` of the points ``xy`` ``(6, n)`` (both copies'
    coordinates) and ``sum_j |a_j|^2 + |b_j|^2`` ``(n,)``: every row padded to the longest, coordinates by (row
    entry, vertex), so each sum runs over a short first axis."""
    n = len(indptr) - 1
    deg = np.diff(indptr)
    k = int(deg.max(initial=0))
    if n * k > 4 * len(cols):  # a few rows much longer than the rest: segment sums, and no second bound of l1
        return np.moveaxis(cross_covariances(xy[:3].T, xy[3:].T, indptr, cols), 0, -1), np.full(n, np.inf)
    t = np.arange(k)[:, None]
    ab = xy.take(cols[np.minimum(indptr[:-1] + t, indptr[1:] - 1)], axis=1)  # (6, k, n)
    pad = np.flatnonzero(t >= deg)  # the slots past a short row's end add nothing (few: by flat index)
    with np.errstate(over="ignore", invalid="ignore"):  # an overflow is refused as not finite
        ab.reshape(6, -1)[:, pad] = 0.0
        ab -= (ab.sum(axis=1) * (1.0 / deg))[:, None]
        ab.reshape(6, -1)[:, pad] = 0.0
        return np.einsum("ikn,jkn->ijn", ab[:3], ab[3:]), np.einsum("ckn,ckn->n", ab, ab)


# The numpy path keeps N's upper triangle as rows n00 n11 n22 n33 n01 n02 n03 n23 n13 n12 (the diagonal and
# the differences and sums of M's off-diagonal pairs together); _ROW maps _adjugate's order n00 n01 .. n33 to it.
_ROW = np.array([0, 4, 5, 6, 1, 9, 8, 2, 7, 3])
#: _adjugate's minors s0 .. s5, c5 .. c1 (c0 is s5), each u v - w x of those entries (stacked: u, v, w, x)
_MINORS = _ROW[[[0, 0, 0, 1, 1, 2, 7, 5, 5, 2, 2], [4, 5, 6, 5, 6, 6, 9, 9, 8, 9, 8],
                [1, 1, 1, 4, 4, 5, 8, 6, 6, 3, 3], [1, 2, 3, 2, 3, 3, 8, 8, 7, 8, 7]]]
#: its entries b00 b01 .. b33, each sign (e0 m0 - e1 m1 + e2 m2) of entries e and minors m (then stacked by t, row)
_ADJ_E = [[4, 5, 6], [1, 2, 3], [6, 8, 9], [5, 7, 8], [0, 2, 3], [3, 8, 9], [2, 7, 8], [3, 6, 9], [2, 5, 8], [2, 5, 7]]
_ADJ_M = [[6, 7, 8], [6, 7, 8], [5, 4, 3], [5, 4, 3], [6, 9, 10], [5, 2, 1], [5, 2, 1], [4, 2, 0], [4, 2, 0], [3, 1, 0]]
_ADJ_E, _ADJ_M = _ROW[np.array(_ADJ_E)[_ROW.argsort()].T], np.array(_ADJ_M)[_ROW.argsort()].T
_ADJ_SIGN = np.array([1.0, -1, 1, -1, 1, -1, 1, 1, -1, 1])[_ROW.argsort(), None]
#: M's cofactors (row by row) as u v - w x of its entries sxx sxy .. szz: the products of the next two rows' entries
_COF = np.array([[4, 5, 3, 7, 8, 6, 1, 2, 0], [8, 6, 7, 2, 0, 1, 5, 3, 4], [5, 3, 4, 8, 6, 7, 2, 0, 1], [7, 8, 6, 1, 2, 0, 4, 5, 3]])
#: the symmetric 4 x 4 from those rows
_FULL = _ROW[[[0, 1, 2, 3], [1, 4, 5, 6], [2, 5, 7, 8], [3, 6, 8, 9]]]


def _horn_numpy(cov: np.ndarray, g: np.ndarray, rank: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """:func:`_horn3_one` on arrays: ``cov`` the sums ``M`` ``(3, 3, n)``, ``g`` their ``|a|^2 + |b|^2`` (inf: none);
    each formula a few operations on stacks ``(k, n)`` of its terms (numpy's cost is per call). Newton's method
    starts at the closed form of ``l1``, ``s1 + s2 + sign(det M) s3`` (M's singular values), a step or two from
    it, where that is well apart from ``l2`` (else at the kernel's bounds: near a double root its steps stop early)."""
    n = cov.shape[-1]
    rot, gap = np.empty((n, 3, 3)), np.empty(n)
    m = np.abs(cov).reshape(9, n).max(axis=0, initial=0.0)
    ok = (m > 0.0) & (m < np.inf)  # else zero (coincident points) or not finite: the SVD decides
    if ok.all():
        ok, r = slice(None), rot.reshape(n, 9).T  # the rotations' entries written in place
    else:
        rot[~ok], gap[~ok] = np.nan, np.nan
        ok = np.flatnonzero(ok)
        r = np.empty((9, len(ok)))
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):  # a subnormal M: NaN, the SVD decides
        h = cov.reshape(9, n)[:, ok] * (1.0 / m[ok])
        a = np.empty((10, h.shape[1]))
        np.add(h[0], h[4], out=a[0])
        a[0] += h[8]
        np.subtract(2.0 * h[::4], a[0], out=a[1:4])
        u, v = h[[5, 6, 1]], h[[7, 2, 3]]
        np.subtract(u, v, out=a[4:7])
        np.add(u, v, out=a[7:])
        # l^4 + c2 l^2 + c1 l + c0 N's characteristic polynomial: c2 = -2 |M|_F^2, c1 = -8 det M, c0 = det N =
        # |M|_F^4 - 4 e2, e2 = |cof M|_F^2 the sum of the products of pairs of M^T M's eigenvalues
        f2 = np.einsum("in,in->n", h, h)
        cof = h[_COF[0]] * h[_COF[1]]  # cofactor row i the cross product of rows i + 1, i + 2
        cof -= h[_COF[2]] * h[_COF[3]]
        dm, e2 = np.einsum("in,in->n", h[:3], cof[:3]), np.einsum("in,in->n", cof, cof)
        line = ~(e2 > rank * f2 * f2)  # (near) rank 1, as in the kernel: the SVD decides
        # M^T M's largest eigenvalue z1 by the trigonometric form, the next two from their sum and product:
        # l1 = s1 + s2 + det M / (s1 s2) up to rounding, s = sqrt(z), and (l1 - l2) / 2 = s2 + det M / (s1 s2)
        q = f2 * (1.0 / 3.0)
        p2 = (f2 * q - e2) * (1.0 / 3.0)  # |M^T M - q I|_F^2 / 6
        chi = ((q - f2) * q + e2) * q - dm * dm  # M^T M's characteristic polynomial at q
        z1 = q + 2.0 * np.sqrt(p2) * np.cos(np.arccos(np.clip(-0.5 * chi / (p2 * np.sqrt(p2)), -1.0, 1.0)) * (1.0 / 3.0))
        z2 = f2 - z1
        z2 = 0.5 * (z2 + np.sqrt(z2 * z2 - 4.0 * dm * dm / z1))
        z1, z2 = np.sqrt(z1), np.sqrt(z2)
        z2 += dm / (z1 * z2)
        lam = np.minimum(np.sqrt(3.0 * f2), 0.5 * g[ok] * (1.0 / m[ok]))  # upper bounds of l1, as in the kernel
        lam = np.where(z2 > 1e-3 * np.sqrt(f2), z1 + z2, lam)  # NaN: the bounds
        todo, x, a2, b2, a1, a0 = np.arange(len(lam)), lam, -2.0 * f2, -4.0 * f2, -8.0 * dm, f2 * f2 - 4.0 * e2
        for _ in range(_NEWTON):  # Newton's steps on the fits still moving, each stopping as the kernel's does
            xx = x * x
            dv = (4.0 * xx + b2) * x + a1
            step = (((xx + a2) * x + a1) * x + a0) / dv
            go = dv > 0.0
            x = x - step if go.all() else np.where(go, x - step, x)
            more = go & (np.abs(step) > 1e-9 * x)
            if not more.all():
                lam[todo] = x
                todo, x, a2, b2, a1, a0 = todo[more], x[more], a2[more], b2[more], a1[more], a0[more]
                if not len(todo):
                    break
        lam[todo] = x
        # the adjugate b of N - l1 I by _adjugate's formulas, each a few operations on stacks of its terms
        a[:4] -= lam
        s = a[_MINORS[0]] * a[_MINORS[1]]
        s -= a[_MINORS[2]] * a[_MINORS[3]]
        b = a[_ADJ_E[0]] * s[_ADJ_M[0]]
        b -= a[_ADJ_E[1]] * s[_ADJ_M[1]]
        b += a[_ADJ_E[2]] * s[_ADJ_M[2]]
        b *= _ADJ_SIGN
        gap[ok] = np.where(line, np.nan, -b[:4].sum(axis=0) / (12.0 * f2 * np.sqrt(f2)))
        # the column of the largest diagonal entry (the first of equal ones), then two steps of inverse iteration
        c = np.abs(b[:4]).argmax(axis=0) * len(lam)
        b = b[_FULL]
        q = b.reshape(4, -1).take(c + np.arange(len(lam)), axis=1)
        for _ in range(2):
            q = np.einsum("rcn,cn->rn", b, q)
        # the rotation of the unit quaternion (w, x, y, z): diagonal 1 - 2 (y^2 + z^2) .., off it 2 (x y -+ z w) ..
        q *= np.sqrt(2.0 / np.einsum("rn,rn->n", q, q))
        sq = q[1:] * q[1:]
        r[::4] = 1.0 - sq[[1, 0, 0]] - sq[[2, 2, 1]]
        u, v = q[[1, 1, 2]] * q[[2, 3, 3]], q[0] * q[[3, 2, 1]]  # 2 (x y, x z, y z), 2 (z w, y w, x w)
        r[[1, 6, 5]] = u - v
        r[[3, 2, 7]] = u + v
    r[:, line] = np.nan
    if not isinstance(ok, slice):
        rot.reshape(n, 9)[ok] = r.T
    return rot, gap


def _rotations_numba(p0: np.ndarray, p1: np.ndarray, indptr: np.ndarray, cols: np.ndarray, scale: float = 1.0,
                     rank: float = 0.0):
    p0 = np.ascontiguousarray(p0, dtype=np.float64)
    p1 = np.ascontiguousarray(p1, dtype=np.float64)
    n, d = len(indptr) - 1, p0.shape[1]
    indptr, cols = np.ascontiguousarray(indptr), np.ascontiguousarray(cols)
    rot = np.empty((n, d, d))
    if d == 2:
        _turn2(p0, p1, float(scale), indptr, cols, rot)
        return rot, np.full(n, np.inf)
    gap = np.empty(n)
    _horn3(p0, p1, float(scale), indptr, cols, rot, gap, float(rank))
    return rot, gap


def _rotations_numpy(p0: np.ndarray, p1: np.ndarray, indptr: np.ndarray, cols: np.ndarray, scale: float = 1.0,
                     rank: float = 0.0):
    if p0.shape[1] == 2:
        cov = cross_covariances(np.asarray(p0, dtype=np.float64) * scale, np.asarray(p1, dtype=np.float64) * scale, indptr, cols)
        with np.errstate(invalid="ignore"):
            a = np.arctan2(cov[:, 0, 1] - cov[:, 1, 0], cov[:, 0, 0] + cov[:, 1, 1])
        c, s = np.cos(a), np.sin(a)
        return np.stack([np.stack([c, -s], -1), np.stack([s, c], -1)], -2), np.full(len(cov), np.inf)
    xy = np.empty((6, len(p0)))
    np.multiply(np.asarray(p0).T, scale, out=xy[:3])
    np.multiply(np.asarray(p1).T, scale, out=xy[3:])
    return _horn_numpy(*_centred_products(xy, indptr, cols), rank)


#: ``one_rings(cells, n, cyclic=False)``: the CSR neighbourhoods ``(indptr, cols)`` of ``n`` vertices, each
#: vertex and its neighbours along the cells (int ``(m, k)`` in ``[0, n)``: edges, or faces with ``cyclic``),
#: corners ``j`` and ``j + 1`` (and the last and the first, cyclic) joined; sorted, each listed once.
one_rings = pick(_one_rings_numba, _one_rings_numpy, size=lambda cells, n, cyclic=False: n)
#: ``upper_edges(indptr, cols)``: the edges ``(i, j)``, ``i < j``, of sorted CSR one-rings, sorted.
upper_edges = pick(_upper_edges_numba, _upper_edges_numpy, size=lambda indptr, cols: len(indptr) - 1)
#: ``neighbourhood_rotations(p0, p1, indptr, cols, scale=1.0, rank=0.0)``: best-fit rotations ``(n, d, d)`` of the
#: CSR neighbourhoods (non-empty) of ``scale`` (a power of two) times the points, and gap figures ``(n,)``: 3D the
#: lower bound of ``(l1 - l2) / |M|_F`` of the module, NaN (rotation NaN) where M is 0, not finite or of rank 1
#: (``|cof M|_F^2 <= rank |M|_F^4``); 2D inf.
neighbourhood_rotations = pick(_rotations_numba, _rotations_numpy, size=lambda p0, *rest: len(p0))
