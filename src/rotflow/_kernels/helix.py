"""Positions on the arcs and helices: the per-vertex coefficients and their evaluation at times.

``x_t = x0 + t u + A(t) w + B(t) v`` with, for ``q = angle / 2``, ``A(t) = s (cos(tq) cos q + sin(tq) sin q)``,
``B(t) = s (sin(tq) cos q - cos(tq) sin q)``, ``s = sin(tq) / sin q``; ``dx/dt = u + A'(t) w + B'(t) v``
with ``A'(t) = q cos((2t - 1) q) / sin q``, ``B'(t) = q sin((2t - 1) q) / sin q``. For evenly spaced times
numba advances each vertex's ``(sin, cos)`` of ``t q`` by the rotation of ``step q``, re-seeded from a
direct evaluation at every multiple of :data:`RESEED` time indices: the error stays below
``RESEED * 2 eps`` relative, and blocks starting at multiples of RESEED are bit-identical.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .backend import inline, pick, prange, sized, writable

__all__ = ["RESEED", "Helix", "helix_coefficients", "positions_at", "velocities_at"]

#: Steps of the incremental rotation between two direct evaluations of sin and cos.
RESEED = 16
#: Vertices per task of the sequence kernel (its state stays in cache while the times run).
_CHUNK = 2048


class Helix(NamedTuple):
    """Per-vertex coefficients of ``x_t`` (see the module)."""

    u: np.ndarray  #: (n, 3) travel along the axis; (0, d) in 2D (none)
    w: np.ndarray  #: (n, d) the in-plane part of x1 - x0
    v: np.ndarray  #: (n, d) w turned by 90 degrees about the axis
    q: np.ndarray  #: (n,) half angles, clamped away from 0 (Tolerances.tiny_half_angle)
    cos_q: np.ndarray
    sin_q: np.ndarray
    inv_sin_q: np.ndarray


@inline
def _half_angle(qq, tiny, i, q, cq, sq, iq):  # pragma: no cover - compiled
    if abs(qq) < tiny:
        qq = tiny
    q[i] = qq
    cq[i] = np.cos(qq)
    s = np.sin(qq)
    sq[i] = s
    iq[i] = 1.0 / s


@sized(0)
def _coefficients(p0, p1, angle, axis, tiny, u, w, v, q, cq, sq, iq):  # pragma: no cover - compiled
    n, d = p0.shape
    for i in prange(n):
        if d == 3:
            zx, zy, zz = axis[i, 0], axis[i, 1], axis[i, 2]
            dx, dy, dz = p1[i, 0] - p0[i, 0], p1[i, 1] - p0[i, 1], p1[i, 2] - p0[i, 2]
            h = dx * zx + dy * zy + dz * zz
            u[i, 0], u[i, 1], u[i, 2] = h * zx, h * zy, h * zz
            wx, wy, wz = dx - h * zx, dy - h * zy, dz - h * zz
            w[i, 0], w[i, 1], w[i, 2] = wx, wy, wz
            v[i, 0], v[i, 1], v[i, 2] = zy * wz - zz * wy, zz * wx - zx * wz, zx * wy - zy * wx
        else:
            dx, dy = p1[i, 0] - p0[i, 0], p1[i, 1] - p0[i, 1]
            w[i, 0], w[i, 1] = dx, dy
            v[i, 0], v[i, 1] = -dy, dx
        _half_angle(0.5 * angle[i], tiny, i, q, cq, sq, iq)


@sized(1)
def _direct(t, x0, u, w, v, q, cq, sq, iq, out):  # pragma: no cover - compiled
    n, d = x0.shape
    has_u = u.shape[0] == n
    for i in prange(n):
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


@sized(2, times=0)
def _sequence(times, dt, x0, u, w, v, q, cq, sq, iq, out, chunk, reseed):  # pragma: no cover - compiled
    # vertices in chunks (one per task), times inside: the chunk's state stays in cache
    nt = times.shape[0]
    n, d = x0.shape
    nchunks = (n + chunk - 1) // chunk
    for c in prange(nchunks):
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


def _coefficients_numpy(p0, p1, angle, axis, tiny) -> Helix:
    dx = p1 - p0
    if axis is None:
        u = np.empty((0, 2))
        w = dx
        v = np.stack([-dx[:, 1], dx[:, 0]], axis=-1)
    else:  # on the components: np.einsum and np.cross cost more in their set-up than in their products
        zx, zy, zz = axis.T
        u = (dx[:, 0] * zx + dx[:, 1] * zy + dx[:, 2] * zz)[:, None] * axis
        w = dx - u
        wx, wy, wz = w.T
        v = np.stack([zy * wz - zz * wy, zz * wx - zx * wz, zx * wy - zy * wx], axis=1)
    # the clamp turns the 0/0 of sin(tq)/sin(q) at q = 0 into t (Tolerances.tiny_half_angle)
    q = 0.5 * angle
    q = np.where(np.abs(q) < tiny, tiny, q)
    sin_q = np.sin(q)
    return Helix(u, w, v, q, np.cos(q), sin_q, 1.0 / sin_q)


def _direct_numpy(t, x0, h: Helix, out):
    a = t * h.q
    sa, ca = np.sin(a), np.cos(a)
    s = sa * h.inv_sin_q
    np.multiply((s * (ca * h.cos_q + sa * h.sin_q))[:, None], h.w, out=out)
    out += (s * (sa * h.cos_q - ca * h.sin_q))[:, None] * h.v
    out += x0
    if len(h.u):
        out += t * h.u
    return out


def _coefficients_numba(p0, p1, angle, axis, tiny) -> Helix:
    n, d = p0.shape
    u = np.empty((n, 3)) if d == 3 else np.empty((0, 2))
    w, v = np.empty((n, d)), np.empty((n, d))
    q, cq, sq, iq = np.empty(n), np.empty(n), np.empty(n), np.empty(n)
    ax = writable(axis) if axis is not None else np.empty((0, 3))
    _coefficients(writable(p0), writable(p1), writable(angle), ax, tiny, u, w, v, q, cq, sq, iq)
    return Helix(u, w, v, q, cq, sq, iq)


def _positions_numba(times, x0, h: Helix, out, step=None):
    times, x0 = writable(times, np.float64), writable(x0)
    if step is not None:
        _sequence(times, float(step), x0, h.u, h.w, h.v, h.q, h.cos_q, h.sin_q, h.inv_sin_q, out, _CHUNK, RESEED)
        return out
    for k, tk in enumerate(times):
        _direct(float(tk), x0, h.u, h.w, h.v, h.q, h.cos_q, h.sin_q, h.inv_sin_q, out[k])
    return out


def _positions_numpy(times, x0, h: Helix, out, step=None):
    for k, tk in enumerate(np.asarray(times, dtype=np.float64)):
        _direct_numpy(float(tk), x0, h, out[k])
    return out


#: ``helix_coefficients(p0, p1, angle, axis, tiny)``: the :class:`Helix` of every vertex's arc (2D,
#: ``axis`` None) or helix (3D, unit ``axis`` ``(n, 3)``); ``p0, p1`` float64 ``(n, d)``, ``angle``
#: ``(n,)``, ``tiny`` the clamp of the half angle (:attr:`~rotflow.tolerances.Tolerances.tiny_half_angle`).
helix_coefficients = pick(_coefficients_numba, _coefficients_numpy, size=lambda p0, *rest: len(p0))
#: ``positions_at(times, x0, h, out, step=None)``: the positions at ``times`` ``(T,)`` written into
#: ``out`` ``(T, n, d)``. With ``step`` (evenly spaced times starting a multiple of :data:`RESEED`
#: steps from the sequence's start) numba advances sin and cos incrementally (see the module).
def _positions_size(times, x0, *rest, **kw) -> int:
    """The work of ``positions_at`` in vertices: numpy's loop costs about 2,000 vertices' worth per time."""
    return max(len(x0), len(times) * (len(x0) + 2000) // 1000)


positions_at = pick(_positions_numba, _positions_numpy, size=_positions_size)


def velocities_at(times: np.ndarray, h: Helix, out: np.ndarray) -> np.ndarray:
    """Write the velocities ``dx/dt`` at ``times`` ``(T,)`` into ``out`` ``(T, n, d)`` and return it
    (closed form, exact at every t, ``u + w = x1 - x0`` to rounding for straight-moving vertices)."""
    ratio = h.q * h.inv_sin_q
    for k, tk in enumerate(np.asarray(times, dtype=np.float64)):
        a = (2.0 * float(tk) - 1.0) * h.q
        np.multiply((ratio * np.cos(a))[:, None], h.w, out=out[k])
        out[k] += (ratio * np.sin(a))[:, None] * h.v
        if len(h.u):
            out[k] += h.u
    return out
