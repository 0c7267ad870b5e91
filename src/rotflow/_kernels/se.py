"""The exponential barycentre of each point's poses, fused: numba kernel and numpy reference.

:func:`barycentre` runs, for every point, the fixed-point iteration of :mod:`rotflow.stats.poses`
over the k members to convergence: ``M <- exp(s) M`` with ``s = sum_k w_k log(g_k M^-1)``, the
relative pose ``g_k M^-1 = (E_k R^T, x_k - E_k R^T m)``, its SE(d) logarithm (the robust SO(3)
logarithm of :mod:`.logarithm`, then ``v = V^-1 x``), the weighted sum, the exponential and the update,
and stops at the point where ``|s|`` is below ``tol`` (radians) and ``length_tol`` (lengths). The
update of the last step is applied, as the reference does. It returns the mean poses, which points
converged, and each point's largest rotation angle of a member from its mean (for the uniqueness
check of :func:`rotflow.stats.frechet_mean`). :func:`relative_twists` is the logarithm alone, for
all members and points at once.

With numba, each point runs its whole iteration on one thread, with its members' data in cache
(``prange`` over points). The numpy reference, used under ``ROTFLOW_KERNELS=numpy`` or without
numba, iterates on the whole batch of points not yet converged with :mod:`rotflow.se`. The
two compute the same formulas (the coefficients' series below ``t = 1e-4`` included) and agree to
rounding (tests/test_kernels.py).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .backend import HAVE_NUMBA, inline, prange, sized
from .logarithm import _log3_one

__all__ = ["Barycentre", "barycentre", "relative_twists", "SMALL"]

#: Below this rotation angle the SE(d) coefficients are their Taylor series (as rotflow.se).
SMALL = 1e-4


class Barycentre(NamedTuple):
    """The exponential barycentre per point and the figures its caller checks."""

    points: np.ndarray  #: (n, d)
    frames: np.ndarray  #: (n, d, d)
    converged: np.ndarray  #: (n,) bool
    max_angle: np.ndarray  #: (n,) the largest rotation angle (radians) of a member from the mean
    iterations: int  #: the most iterations any point took


# -- numba kernels ------------------------------------------------------------------------------------
@inline
def _d_coefficient(t):  # pragma: no cover - compiled
    """``D = (1 - A / (2 B)) / t^2`` of V^-1 (rotflow.se), series below SMALL."""
    if t < 1e-4:
        return 1.0 / 12.0 + t * t / 720.0
    a = np.sin(t) / t
    h = np.sin(0.5 * t) / (0.5 * t)
    b = 0.5 * h * h
    return (1.0 - a / (2.0 * b)) / (t * t)


@inline
def _twist3(e, x, j, i, a00, a01, a02, a10, a11, a12, a20, a21, a22, mx, my, mz, sym_cos, skew_tol, comp_tol):  # pragma: no cover
    """``log(g M^-1)`` of pose ``(e[j, i], x[j, i])`` relative to ``M = (A, m)``: ``(omega, v)``."""
    # rel = E A^T
    r00 = e[j, i, 0, 0] * a00 + e[j, i, 0, 1] * a01 + e[j, i, 0, 2] * a02
    r01 = e[j, i, 0, 0] * a10 + e[j, i, 0, 1] * a11 + e[j, i, 0, 2] * a12
    r02 = e[j, i, 0, 0] * a20 + e[j, i, 0, 1] * a21 + e[j, i, 0, 2] * a22
    r10 = e[j, i, 1, 0] * a00 + e[j, i, 1, 1] * a01 + e[j, i, 1, 2] * a02
    r11 = e[j, i, 1, 0] * a10 + e[j, i, 1, 1] * a11 + e[j, i, 1, 2] * a12
    r12 = e[j, i, 1, 0] * a20 + e[j, i, 1, 1] * a21 + e[j, i, 1, 2] * a22
    r20 = e[j, i, 2, 0] * a00 + e[j, i, 2, 1] * a01 + e[j, i, 2, 2] * a02
    r21 = e[j, i, 2, 0] * a10 + e[j, i, 2, 1] * a11 + e[j, i, 2, 2] * a12
    r22 = e[j, i, 2, 0] * a20 + e[j, i, 2, 1] * a21 + e[j, i, 2, 2] * a22
    # shift = x - rel m
    px = x[j, i, 0] - (r00 * mx + r01 * my + r02 * mz)
    py = x[j, i, 1] - (r10 * mx + r11 * my + r12 * mz)
    pz = x[j, i, 2] - (r20 * mx + r21 * my + r22 * mz)
    angle, ux, uy, uz = _log3_one(r00, r01, r02, r10, r11, r12, r20, r21, r22, sym_cos, skew_tol, comp_tol)
    ox, oy, oz = ux * angle, uy * angle, uz * angle
    d = _d_coefficient(angle)
    # v = x - K x / 2 + D K^2 x
    kx, ky, kz = oy * pz - oz * py, oz * px - ox * pz, ox * py - oy * px
    qx, qy, qz = oy * kz - oz * ky, oz * kx - ox * kz, ox * ky - oy * kx
    return ox, oy, oz, px - 0.5 * kx + d * qx, py - 0.5 * ky + d * qy, pz - 0.5 * kz + d * qz


@inline
def _twist2(e, x, j, i, c0, s0, mx, my):  # pragma: no cover
    """``log(g M^-1)`` of pose ``(e[j, i], x[j, i])`` relative to ``M = (rot(c0, s0), m)``: ``(theta, v)``."""
    pi = np.pi
    r00 = e[j, i, 0, 0] * c0 - e[j, i, 0, 1] * s0
    r01 = e[j, i, 0, 0] * s0 + e[j, i, 0, 1] * c0
    r10 = e[j, i, 1, 0] * c0 - e[j, i, 1, 1] * s0
    r11 = e[j, i, 1, 0] * s0 + e[j, i, 1, 1] * c0
    th = np.arctan2(r10 - r01, r00 + r11)
    if th <= -pi:
        th += 2.0 * pi
    px = x[j, i, 0] - (r00 * mx + r01 * my)
    py = x[j, i, 1] - (r10 * mx + r11 * my)
    if abs(th) < 1e-4:
        a = 1.0 - th * th / 6.0
        b = th / 2.0 - th * th * th / 24.0
    else:
        a = np.sin(th) / th
        h = np.sin(0.5 * th)
        b = 2.0 * h * h / th
    den = a * a + b * b
    return th, (a * px + b * py) / den, (a * py - b * px) / den  # (a x - b J x) / (a^2 + b^2), J x = (-y, x)


@sized(3, times=0)
def _twists3(x, e, r, m, sym_cos, skew_tol, comp_tol, out):  # pragma: no cover - compiled
    k, n = x.shape[0], x.shape[1]
    for i in prange(n):
        for j in range(k):
            ox, oy, oz, vx, vy, vz = _twist3(e, x, j, i, r[i, 0, 0], r[i, 0, 1], r[i, 0, 2], r[i, 1, 0], r[i, 1, 1],
                                             r[i, 1, 2], r[i, 2, 0], r[i, 2, 1], r[i, 2, 2], m[i, 0], m[i, 1], m[i, 2],
                                             sym_cos, skew_tol, comp_tol)
            out[j, i, 0], out[j, i, 1], out[j, i, 2], out[j, i, 3], out[j, i, 4], out[j, i, 5] = ox, oy, oz, vx, vy, vz


@sized(3, times=0)
def _twists2(x, e, r, m, out):  # pragma: no cover - compiled
    k, n = x.shape[0], x.shape[1]
    for i in prange(n):
        for j in range(k):
            th, vx, vy = _twist2(e, x, j, i, r[i, 0, 0], r[i, 1, 0], m[i, 0], m[i, 1])
            out[j, i, 0], out[j, i, 1], out[j, i, 2] = th, vx, vy


@sized(3, times=0)
def _barycentre3(x, e, w, m, r, tol, length_tol, max_iter, sym_cos, skew_tol, comp_tol, converged, max_angle, its):  # pragma: no cover
    k, n = x.shape[0], x.shape[1]
    per_point = w.shape[1] > 1
    for i in prange(n):
        mx, my, mz = m[i, 0], m[i, 1], m[i, 2]
        a00, a01, a02 = r[i, 0, 0], r[i, 0, 1], r[i, 0, 2]
        a10, a11, a12 = r[i, 1, 0], r[i, 1, 1], r[i, 1, 2]
        a20, a21, a22 = r[i, 2, 0], r[i, 2, 1], r[i, 2, 2]
        done = False
        it = 0
        while it < max_iter and not done:
            it += 1
            s0 = s1 = s2 = s3 = s4 = s5 = 0.0
            for j in range(k):
                wj = w[j, i] if per_point else w[j, 0]
                ox, oy, oz, vx, vy, vz = _twist3(e, x, j, i, a00, a01, a02, a10, a11, a12, a20, a21, a22, mx, my, mz,
                                                 sym_cos, skew_tol, comp_tol)
                s0 += wj * ox
                s1 += wj * oy
                s2 += wj * oz
                s3 += wj * vx
                s4 += wj * vy
                s5 += wj * vz
            rot_err = max(abs(s0), abs(s1), abs(s2))
            len_err = max(abs(s3), abs(s4), abs(s5))
            # exp(s): rotation by matrix_from_axis_angle's formula, x = v + B K v + C K^2 v
            t = np.sqrt(s0 * s0 + s1 * s1 + s2 * s2)
            if t > 0.0:
                zx, zy, zz = s0 / t, s1 / t, s2 / t
            else:
                zx, zy, zz = 0.0, 0.0, 1.0
            sn = np.sin(t)
            h = np.sin(0.5 * t)
            cc = 2.0 * h * h
            d00 = 1.0 + cc * (zx * zx - 1.0)
            d11 = 1.0 + cc * (zy * zy - 1.0)
            d22 = 1.0 + cc * (zz * zz - 1.0)
            d01, d10 = cc * zx * zy - sn * zz, cc * zx * zy + sn * zz
            d02, d20 = cc * zx * zz + sn * zy, cc * zx * zz - sn * zy
            d12, d21 = cc * zy * zz - sn * zx, cc * zy * zz + sn * zx
            if t < 1e-4:
                b = 0.5 - t * t / 24.0
                c = 1.0 / 6.0 - t * t / 120.0
            else:
                hh = h / (0.5 * t)
                b = 0.5 * hh * hh
                c = (t - sn) / (t * t * t)
            kx, ky, kz = s1 * s5 - s2 * s4, s2 * s3 - s0 * s5, s0 * s4 - s1 * s3
            qx, qy, qz = s1 * kz - s2 * ky, s2 * kx - s0 * kz, s0 * ky - s1 * kx
            tx, ty, tz = s3 + b * kx + c * qx, s4 + b * ky + c * qy, s5 + b * kz + c * qz
            # M <- exp(s) M
            nx = d00 * mx + d01 * my + d02 * mz + tx
            ny = d10 * mx + d11 * my + d12 * mz + ty
            nz = d20 * mx + d21 * my + d22 * mz + tz
            mx, my, mz = nx, ny, nz
            b00 = d00 * a00 + d01 * a10 + d02 * a20
            b01 = d00 * a01 + d01 * a11 + d02 * a21
            b02 = d00 * a02 + d01 * a12 + d02 * a22
            b10 = d10 * a00 + d11 * a10 + d12 * a20
            b11 = d10 * a01 + d11 * a11 + d12 * a21
            b12 = d10 * a02 + d11 * a12 + d12 * a22
            b20 = d20 * a00 + d21 * a10 + d22 * a20
            b21 = d20 * a01 + d21 * a11 + d22 * a21
            b22 = d20 * a02 + d21 * a12 + d22 * a22
            a00, a01, a02, a10, a11, a12, a20, a21, a22 = b00, b01, b02, b10, b11, b12, b20, b21, b22
            done = rot_err <= tol and len_err <= length_tol
        m[i, 0], m[i, 1], m[i, 2] = mx, my, mz
        r[i, 0, 0], r[i, 0, 1], r[i, 0, 2] = a00, a01, a02
        r[i, 1, 0], r[i, 1, 1], r[i, 1, 2] = a10, a11, a12
        r[i, 2, 0], r[i, 2, 1], r[i, 2, 2] = a20, a21, a22
        converged[i] = done
        its[i] = it
        worst = 0.0
        for j in range(k):
            tr = 0.0
            for p in range(3):
                for q in range(3):
                    tr += e[j, i, p, q] * r[i, p, q]  # trace of E R^T
            cs = min(1.0, max(-1.0, 0.5 * (tr - 1.0)))
            ang = np.arccos(cs)
            if ang > worst:
                worst = ang
        max_angle[i] = worst


@sized(3, times=0)
def _barycentre2(x, e, w, m, r, tol, length_tol, max_iter, converged, max_angle, its):  # pragma: no cover
    k, n = x.shape[0], x.shape[1]
    per_point = w.shape[1] > 1
    for i in prange(n):
        mx, my = m[i, 0], m[i, 1]
        c0, s0_ = r[i, 0, 0], r[i, 1, 0]  # R = [[c, -s], [s, c]]
        done = False
        it = 0
        while it < max_iter and not done:
            it += 1
            st = sx = sy = 0.0
            for j in range(k):
                wj = w[j, i] if per_point else w[j, 0]
                th, vx, vy = _twist2(e, x, j, i, c0, s0_, mx, my)
                st += wj * th
                sx += wj * vx
                sy += wj * vy
            rot_err = abs(st)
            len_err = max(abs(sx), abs(sy))
            if abs(st) < 1e-4:
                a = 1.0 - st * st / 6.0
                b = st / 2.0 - st * st * st / 24.0
            else:
                a = np.sin(st) / st
                h = np.sin(0.5 * st)
                b = 2.0 * h * h / st
            tx, ty = a * sx - b * sy, a * sy + b * sx
            dc, ds = np.cos(st), np.sin(st)
            mx, my = dc * mx - ds * my + tx, ds * mx + dc * my + ty
            c0, s0_ = dc * c0 - ds * s0_, ds * c0 + dc * s0_
            done = rot_err <= tol and len_err <= length_tol
        m[i, 0], m[i, 1] = mx, my
        r[i, 0, 0], r[i, 0, 1], r[i, 1, 0], r[i, 1, 1] = c0, -s0_, s0_, c0
        converged[i] = done
        its[i] = it
        worst = 0.0
        for j in range(k):
            cs = min(1.0, max(-1.0, e[j, i, 0, 0] * c0 - e[j, i, 0, 1] * s0_))  # (E R^T)_00
            ang = np.arccos(cs)
            if ang > worst:
                worst = ang
        max_angle[i] = worst


# -- numpy reference ----------------------------------------------------------------------------------
def _barycentre_numpy(x, e, w, m, r, tol, length_tol, max_iter):
    from .. import se  # the batch SE(d) log and exp (imported here: rotflow.stats imports this module)

    k, n, d = x.shape
    rot_part = slice(0, 1 if d == 2 else 3)
    active = np.arange(n)  # points not yet converged
    converged = np.zeros(n, dtype=bool)
    iterations = 0
    for iterations in range(1, max_iter + 1):
        step = np.einsum("kn,kni->ni", w[:, active] if w.shape[1] > 1 else w,
                         se.relative_twists(e[:, active], x[:, active], r[active], m[active]))
        rot_err = np.abs(step[:, rot_part]).max(axis=1)
        len_err = np.abs(step[:, rot_part.stop:]).max(axis=1)
        r[active], m[active] = se.compose_left(step, r[active], m[active])
        done = (rot_err <= tol) & (len_err <= length_tol)
        converged[active[done]] = True
        active = active[~done]
        if len(active) == 0:
            break
    rel = e @ np.swapaxes(r, -1, -2)[None]
    cos = (np.trace(rel, axis1=-2, axis2=-1) - 1.0) / 2.0 if d == 3 else rel[..., 0, 0]
    angle = np.arccos(np.clip(cos, -1.0, 1.0))
    return Barycentre(m, r, converged, angle.max(axis=0), iterations)


# -- the entry points -------------------------------------------------------------------------------------
def relative_twists(x, e, m, r, tolerances) -> np.ndarray:
    """``log(g_k M^-1)`` ``(k, n, 6)`` (3D) or ``(k, n, 3)`` (2D) of poses ``(e, x)`` ``(k, n, ...)``
    relative to ``M = (r, m)`` ``(n, ...)``, as :func:`rotflow.se.relative_twists`."""
    if not HAVE_NUMBA:
        from .. import se

        return se.relative_twists(e, x, r[None], m[None])
    x, e = np.ascontiguousarray(x, dtype=np.float64), np.ascontiguousarray(e, dtype=np.float64)
    m, r = np.ascontiguousarray(m, dtype=np.float64), np.ascontiguousarray(r, dtype=np.float64)
    k, n, d = x.shape
    out = np.empty((k, n, 6 if d == 3 else 3))
    if d == 3:
        _twists3(x, e, r, m, tolerances.symmetric_log_cos, tolerances.half_turn_skew, tolerances.canonical_component, out)
    else:
        _twists2(x, e, r, m, out)
    return out


def barycentre(x, e, w, m, r, tol: float, length_tol: float, max_iter: int, tolerances) -> Barycentre:
    """The exponential barycentre per point (see the module), from the start ``(m, r)``.

    ``x`` ``(k, n, d)``, ``e`` ``(k, n, d, d)`` float64 checked frames; ``w`` ``(k, 1)`` or ``(k, n)``
    normalised weights; ``m`` ``(n, d)`` and ``r`` ``(n, d, d)`` the start (not modified);
    ``tolerances``: :data:`rotflow.tolerances.TOL` (the SO(3) logarithm's branch thresholds).
    """
    m = np.array(m, dtype=np.float64, order="C")
    r = np.array(r, dtype=np.float64, order="C")
    w = np.ascontiguousarray(w, dtype=np.float64)
    if not HAVE_NUMBA:
        return _barycentre_numpy(x, e, w, m, r, tol, length_tol, max_iter)
    x = np.ascontiguousarray(x, dtype=np.float64)
    e = np.ascontiguousarray(e, dtype=np.float64)
    n, d = m.shape
    converged, max_angle, its = np.zeros(n, dtype=np.bool_), np.empty(n), np.zeros(n, dtype=np.int64)
    if d == 3:
        _barycentre3(x, e, w, m, r, float(tol), float(length_tol), int(max_iter), tolerances.symmetric_log_cos,
                     tolerances.half_turn_skew, tolerances.canonical_component, converged, max_angle, its)
    else:
        _barycentre2(x, e, w, m, r, float(tol), float(length_tol), int(max_iter), converged, max_angle, its)
    return Barycentre(m, r, converged, max_angle, int(its.max()) if n else 0)
