"""Fused per-vertex kernels (numba), with the pure-numpy path as the reference.

The flows evaluate, per vertex, ``x_t = x0 + t u + A(t) w + B(t) v`` (see :mod:`rotflow.flow`).
numpy computes it as a dozen whole-array passes; the kernels here do it in one pass per vertex, on
all cores, and for evenly spaced times advance each vertex's ``(sin, cos)`` by a fixed rotation
instead of calling sin and cos again, re-seeding from a direct evaluation every
:data:`RESEED` steps so that the accumulated error stays below ``RESEED * 2 eps`` relative (tested
against direct evaluation over 1000 steps).

numba is optional (``pip install 'rotflow[fast]'``). Without it, or with the environment variable
``ROTFLOW_KERNELS=numpy``, the numpy path runs; both give the same positions to 1e-12.
"""

from __future__ import annotations

import os

import numpy as np

__all__ = ["available", "positions", "sequence", "precompute3", "RESEED", "evenly_spaced"]

#: Steps of the incremental rotation between two direct evaluations of sin and cos.
RESEED = 16

try:  # pragma: no cover - depends on the environment
    if os.environ.get("ROTFLOW_KERNELS", "").lower() == "numpy":
        raise ImportError
    import numba as _nb

    _njit = _nb.njit(parallel=True, cache=True, fastmath=False, nogil=True)
    _inline = _nb.njit(cache=True, fastmath=False, nogil=True, inline="always")
    _HAVE = True
except ImportError:  # pragma: no cover
    _nb = None
    _HAVE = False


def available() -> bool:
    """Whether the numba kernels are in use."""
    return _HAVE


def evenly_spaced(t: np.ndarray) -> bool:
    """Whether times ``(T,)`` are evenly spaced (to 1e-12 of their step), with T >= 3."""
    if t.ndim != 1 or len(t) < 3:
        return False
    d = np.diff(t)
    return bool(d[0] != 0 and np.all(np.abs(d - d[0]) <= 1e-12 * abs(d[0])))


if _HAVE:  # pragma: no cover - compiled code is measured by the tests through its results

    @_njit
    def _positions(t, x0, u, w, v, q, cq, sq, iq, out):
        n, d = x0.shape
        has_u = u.shape[0] == n
        for i in _nb.prange(n):
            a = t * q[i]
            sa = np.sin(a)
            ca = np.cos(a)
            s = sa * iq[i]
            cw = s * (ca * cq[i] + sa * sq[i])
            cv = s * (sa * cq[i] - ca * sq[i])
            for k in range(d):
                val = x0[i, k] + cw * w[i, k] + cv * v[i, k]
                if has_u:
                    val += t * u[i, k]
                out[i, k] = val

    @_njit
    def _sequence(times, dt, x0, u, w, v, q, cq, sq, iq, out, chunk, reseed):
        # vertices in chunks (one per task), times inside: the chunk's state stays in cache, and the
        # coordinates are written out explicitly (2D or 3D) so the inner loop has no branch
        nt = times.shape[0]
        n, d = x0.shape
        nchunks = (n + chunk - 1) // chunk
        for c in _nb.prange(nchunks):
            lo = c * chunk
            hi = min(n, lo + chunk)
            m = hi - lo
            sa = np.empty(m)
            ca = np.empty(m)
            sd = np.empty(m)
            cd = np.empty(m)
            for j in range(m):
                qq = q[lo + j]
                sd[j] = np.sin(dt * qq)
                cd[j] = np.cos(dt * qq)
            for k in range(nt):
                t = times[k]
                if k % reseed == 0:
                    for j in range(m):
                        a = t * q[lo + j]
                        sa[j] = np.sin(a)
                        ca[j] = np.cos(a)
                if d == 3:
                    for j in range(m):
                        i = lo + j
                        s = sa[j] * iq[i]
                        cw = s * (ca[j] * cq[i] + sa[j] * sq[i])
                        cv = s * (sa[j] * cq[i] - ca[j] * sq[i])
                        out[k, i, 0] = x0[i, 0] + t * u[i, 0] + cw * w[i, 0] + cv * v[i, 0]
                        out[k, i, 1] = x0[i, 1] + t * u[i, 1] + cw * w[i, 1] + cv * v[i, 1]
                        out[k, i, 2] = x0[i, 2] + t * u[i, 2] + cw * w[i, 2] + cv * v[i, 2]
                else:
                    for j in range(m):
                        i = lo + j
                        s = sa[j] * iq[i]
                        cw = s * (ca[j] * cq[i] + sa[j] * sq[i])
                        cv = s * (sa[j] * cq[i] - ca[j] * sq[i])
                        out[k, i, 0] = x0[i, 0] + cw * w[i, 0] + cv * v[i, 0]
                        out[k, i, 1] = x0[i, 1] + cw * w[i, 1] + cv * v[i, 1]
                for j in range(m):
                    # advance (sin, cos) of t q by dt q: the angle-addition formulas
                    s1 = sa[j] * cd[j] + ca[j] * sd[j]
                    ca[j] = ca[j] * cd[j] - sa[j] * sd[j]
                    sa[j] = s1

    @_inline
    def _half_angle(qq, tiny, i, q, cq, sq, iq):
        """q, cos q, sin q and 1/sin q of vertex i, q clamped away from 0 (Tolerances.tiny_half_angle)."""
        if abs(qq) < tiny:
            qq = tiny
        q[i] = qq
        cq[i] = np.cos(qq)
        s = np.sin(qq)
        sq[i] = s
        iq[i] = 1.0 / s

    @_inline
    def _gram_det(e, i):
        """max |E^T E - I| (NaN for non-finite entries) and det of frame i."""
        em = 0.0
        nan = False
        for a in range(3):
            for b in range(a, 3):
                g = e[i, 0, a] * e[i, 0, b] + e[i, 1, a] * e[i, 1, b] + e[i, 2, a] * e[i, 2, b]
                g = abs(g - (1.0 if a == b else 0.0))
                if g != g:
                    nan = True
                elif g > em:
                    em = g
        dd = (e[i, 0, 0] * (e[i, 1, 1] * e[i, 2, 2] - e[i, 1, 2] * e[i, 2, 1])
              - e[i, 0, 1] * (e[i, 1, 0] * e[i, 2, 2] - e[i, 1, 2] * e[i, 2, 0])
              + e[i, 0, 2] * (e[i, 1, 0] * e[i, 2, 1] - e[i, 1, 1] * e[i, 2, 0]))
        return (np.nan if nan else em), dd

    @_njit
    def _precompute3(p0, p1, e0, e1, tiny, skew_tol, comp_tol, axis, angle, err, det, c0, c1):
        n = p0.shape[0]
        for i in _nb.prange(n):
            # validation figures of both frames, and the flow's own copies of them, in the same pass
            g0, d0 = _gram_det(e0, i)
            g1, d1 = _gram_det(e1, i)
            err[i] = max(g0, g1) if (g0 == g0 and g1 == g1) else np.nan
            det[0, i] = d0
            det[1, i] = d1
            for a in range(3):
                for b in range(3):
                    c0[i, a, b] = e0[i, a, b]
                    c1[i, a, b] = e1[i, a, b]
            # R = E1 E0^T, entry by entry (scalars: no allocation in the loop)
            r00 = e1[i, 0, 0] * e0[i, 0, 0] + e1[i, 0, 1] * e0[i, 0, 1] + e1[i, 0, 2] * e0[i, 0, 2]
            r01 = e1[i, 0, 0] * e0[i, 1, 0] + e1[i, 0, 1] * e0[i, 1, 1] + e1[i, 0, 2] * e0[i, 1, 2]
            r02 = e1[i, 0, 0] * e0[i, 2, 0] + e1[i, 0, 1] * e0[i, 2, 1] + e1[i, 0, 2] * e0[i, 2, 2]
            r10 = e1[i, 1, 0] * e0[i, 0, 0] + e1[i, 1, 1] * e0[i, 0, 1] + e1[i, 1, 2] * e0[i, 0, 2]
            r11 = e1[i, 1, 0] * e0[i, 1, 0] + e1[i, 1, 1] * e0[i, 1, 1] + e1[i, 1, 2] * e0[i, 1, 2]
            r12 = e1[i, 1, 0] * e0[i, 2, 0] + e1[i, 1, 1] * e0[i, 2, 1] + e1[i, 1, 2] * e0[i, 2, 2]
            r20 = e1[i, 2, 0] * e0[i, 0, 0] + e1[i, 2, 1] * e0[i, 0, 1] + e1[i, 2, 2] * e0[i, 0, 2]
            r21 = e1[i, 2, 0] * e0[i, 1, 0] + e1[i, 2, 1] * e0[i, 1, 1] + e1[i, 2, 2] * e0[i, 1, 2]
            r22 = e1[i, 2, 0] * e0[i, 2, 0] + e1[i, 2, 1] * e0[i, 2, 1] + e1[i, 2, 2] * e0[i, 2, 2]
            kx = 0.5 * (r21 - r12)
            ky = 0.5 * (r02 - r20)
            kz = 0.5 * (r10 - r01)
            sn = np.sqrt(kx * kx + ky * ky + kz * kz)
            c = 0.5 * (r00 + r11 + r22 - 1.0)
            angle[i] = np.arctan2(sn, c)
            done = False
            if c < 0.0:
                # symmetric part (R + R^T)/2 - c I; its column of largest diagonal
                if r00 >= r11 and r00 >= r22:
                    cx, cy, cz = r00 - c, 0.5 * (r10 + r01), 0.5 * (r20 + r02)
                elif r11 >= r22:
                    cx, cy, cz = 0.5 * (r01 + r10), r11 - c, 0.5 * (r21 + r12)
                else:
                    cx, cy, cz = 0.5 * (r02 + r20), 0.5 * (r12 + r21), r22 - c
                cn = np.sqrt(cx * cx + cy * cy + cz * cz)
                if cn > 0.0:
                    cx /= cn
                    cy /= cn
                    cz /= cn
                    dot = cx * kx + cy * ky + cz * kz
                    if sn <= skew_tol or dot == 0.0:
                        first = cx
                        if abs(cx) <= comp_tol:
                            first = cy if abs(cy) > comp_tol else cz
                        sgn = -1.0 if first < 0 else 1.0
                    else:
                        sgn = 1.0 if dot > 0 else -1.0
                    axis[i, 0] = sgn * cx
                    axis[i, 1] = sgn * cy
                    axis[i, 2] = sgn * cz
                    done = True
            if not done:
                if sn > 0.0:
                    axis[i, 0] = kx / sn
                    axis[i, 1] = ky / sn
                    axis[i, 2] = kz / sn
                else:
                    axis[i, 0] = 0.0
                    axis[i, 1] = 0.0
                    axis[i, 2] = 1.0


    @_njit
    def _helix3(p0, p1, axis, angle, tiny, u, w, v, q, cq, sq, iq):
        n = p0.shape[0]
        for i in _nb.prange(n):
            zx, zy, zz = axis[i, 0], axis[i, 1], axis[i, 2]
            dx, dy, dz = p1[i, 0] - p0[i, 0], p1[i, 1] - p0[i, 1], p1[i, 2] - p0[i, 2]
            h = dx * zx + dy * zy + dz * zz
            u[i, 0], u[i, 1], u[i, 2] = h * zx, h * zy, h * zz
            wx, wy, wz = dx - h * zx, dy - h * zy, dz - h * zz
            w[i, 0], w[i, 1], w[i, 2] = wx, wy, wz
            v[i, 0], v[i, 1], v[i, 2] = zy * wz - zz * wy, zz * wx - zx * wz, zx * wy - zy * wx
            _half_angle(0.5 * angle[i], tiny, i, q, cq, sq, iq)


    @_njit
    def _precompute2(p0, p1, e0, e1, tiny, angle, err, det, w, v, q, cq, sq, iq, c0, c1):
        n = p0.shape[0]
        pi = np.pi
        for i in _nb.prange(n):
            em = 0.0
            nan = False
            for f in range(2):
                e = e0 if f == 0 else e1
                g00 = abs(e[i, 0, 0] * e[i, 0, 0] + e[i, 1, 0] * e[i, 1, 0] - 1.0)
                g11 = abs(e[i, 0, 1] * e[i, 0, 1] + e[i, 1, 1] * e[i, 1, 1] - 1.0)
                g01 = abs(e[i, 0, 0] * e[i, 0, 1] + e[i, 1, 0] * e[i, 1, 1])
                for g in (g00, g11, g01):
                    if g != g:
                        nan = True
                    elif g > em:
                        em = g
                det[f, i] = e[i, 0, 0] * e[i, 1, 1] - e[i, 0, 1] * e[i, 1, 0]
            err[i] = np.nan if nan else em
            for a in range(2):
                for b in range(2):
                    c0[i, a, b] = e0[i, a, b]
                    c1[i, a, b] = e1[i, a, b]
            # R = E1 E0^T; theta = atan2(R10 - R01, R00 + R11) in (-pi, pi]
            r00 = e1[i, 0, 0] * e0[i, 0, 0] + e1[i, 0, 1] * e0[i, 0, 1]
            r01 = e1[i, 0, 0] * e0[i, 1, 0] + e1[i, 0, 1] * e0[i, 1, 1]
            r10 = e1[i, 1, 0] * e0[i, 0, 0] + e1[i, 1, 1] * e0[i, 0, 1]
            r11 = e1[i, 1, 0] * e0[i, 1, 0] + e1[i, 1, 1] * e0[i, 1, 1]
            th = np.arctan2(r10 - r01, r00 + r11)
            if th <= -pi:
                th += 2.0 * pi
            angle[i] = th
            dx = p1[i, 0] - p0[i, 0]
            dy = p1[i, 1] - p0[i, 1]
            w[i, 0], w[i, 1] = dx, dy
            v[i, 0], v[i, 1] = -dy, dx
            _half_angle(0.5 * th, tiny, i, q, cq, sq, iq)


def precompute2(p0, p1, e0, e1, tol):
    """2D: angle, validation figures, frame copies and the flow's w, v, q, cos q, sin q, 1/sin q; None without numba."""
    if not _HAVE:
        return None
    n = len(p0)
    angle, err, det = np.empty(n), np.empty(n), np.empty((2, n))
    w, v = np.empty((n, 2)), np.empty((n, 2))
    q, cq, sq, iq = np.empty(n), np.empty(n), np.empty(n), np.empty(n)
    c0, c1 = np.empty((n, 2, 2)), np.empty((n, 2, 2))
    _precompute2(p0, p1, e0, e1, tol.tiny_half_angle, angle, err, det, w, v, q, cq, sq, iq, c0, c1)
    return dict(angle=angle, err=err, det=det, w=w, v=v, q=q, cq=cq, sq=sq, iq=iq, c0=c0, c1=c1)


def helix3(p0, p1, axis, angle, tiny):
    """``u, w, v, q, cos q, sin q, 1/sin q`` of the 3D flow (see :mod:`rotflow.flow`), fused; None without numba."""
    if not _HAVE:
        return None
    n = len(p0)
    arrs = (np.empty((n, 3)), np.empty((n, 3)), np.empty((n, 3)), np.empty(n), np.empty(n), np.empty(n), np.empty(n))
    _helix3(p0, p1, axis, angle, tiny, *arrs)
    return arrs


def positions(t: float, x0, u, w, v, q, cq, sq, iq, out) -> np.ndarray:
    """One time: fused kernel (numba) or numpy; writes and returns ``out`` ``(n, d)``."""
    if _HAVE:
        _positions(float(t), x0, u if u is not None else np.empty((0, 3)), w, v, q, cq, sq, iq, out)
        return out
    a = t * q
    sa, ca = np.sin(a), np.cos(a)
    s = sa * iq
    np.multiply((s * (ca * cq + sa * sq))[:, None], w, out=out)
    out += (s * (sa * cq - ca * sq))[:, None] * v
    out += x0
    if u is not None:
        out += t * u
    return out


def sequence(times, dt: float, x0, u, w, v, q, cq, sq, iq, out) -> np.ndarray:
    """Evenly spaced ``times`` (step ``dt``): writes ``out`` ``(T, n, d)``.

    sin and cos of ``times[k] q`` are evaluated directly at every k that is a multiple of
    :data:`RESEED` and advanced by the rotation of ``dt q`` in between, so evaluating a sequence
    in blocks that start at multiples of RESEED gives bit-identical results.
    """
    times = np.ascontiguousarray(times, dtype=np.float64)
    if _HAVE:
        _sequence(times, float(dt), x0, u if u is not None else np.empty((0, 3)), w, v, q, cq, sq, iq, out, 2048, RESEED)
        return out
    for k, tk in enumerate(times):
        positions(tk, x0, u, w, v, q, cq, sq, iq, out[k])
    return out


def precompute3(p0, p1, e0, e1, tol):
    """Axis and angle of ``E1 E0^T`` per vertex and the frames' validation figures, in one pass.

    Returns ``axis (n, 3)``, ``angle (n,)``, ``err (n,)`` (max ``|E^T E - I|`` over both frames, NaN
    for non-finite input), ``det (2, n)`` and copies of both frame arrays; None without numba.
    """
    if not _HAVE:
        return None
    n = len(p0)
    axis = np.empty((n, 3))
    angle = np.empty(n)
    err = np.empty(n)
    det = np.empty((2, n))
    c0 = np.empty((n, 3, 3))
    c1 = np.empty((n, 3, 3))
    _precompute3(p0, p1, e0, e1, tol.tiny_half_angle, tol.half_turn_skew, tol.canonical_component, axis, angle, err, det, c0, c1)
    return axis, angle, err, det, c0, c1
