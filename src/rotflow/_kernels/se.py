"""SE(2) and SE(3) in closed form (numpy) and the exponential barycentre of each point's poses (fused).

A pose ``(E, x)`` is the motion ``[[E, x], [0, 1]]``; its logarithm the twist ``(omega, v)`` (3D
``(omega_x, omega_y, omega_z, v_x, v_y, v_z)``, 2D ``(theta, v_x, v_y)``, as scipy's
``RigidTransform.as_exp_coords``) with ``x = V v``: 3D ``V = I + B K + C K^2``, ``V^-1 = I - K / 2 + D K^2``;
2D ``V = a I + b J`` (formulas in :func:`coefficients_3d`, :func:`coefficients_2d`; Taylor series below
:data:`SMALL`). :func:`barycentre` runs, per point, the fixed-point iteration ``M <- exp(s) M``,
``s = sum_k w_k log(g_k M^-1)``, until ``|s|`` is below ``tol`` (radians) and ``length_tol``; the
update of the last step is applied. Numba runs each point's whole iteration on one thread
(``prange`` over points); the numpy reference iterates on the batch of points not yet converged.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .backend import inline, pick, prange, sized
from .logarithm import _log3_one, exp2, exp3, log2, log3

__all__ = ["Barycentre", "barycentre", "relative_twists", "SMALL", "coefficients_2d", "coefficients_3d",
           "log", "exp", "relative", "compose_left"]

#: Below this rotation angle the SE(d) coefficients are their Taylor series (truncation below 1e-17).
SMALL = 1e-4


class Barycentre(NamedTuple):
    """The exponential barycentre per point and the figures its caller checks."""

    points: np.ndarray  #: (n, d)
    frames: np.ndarray  #: (n, d, d)
    converged: np.ndarray  #: (n,) bool
    max_angle: np.ndarray  #: (n,) the largest rotation angle (radians) of a member from the mean
    iterations: int  #: the most iterations any point took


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


def coefficients_3d(t: np.ndarray):
    """``A = sin t / t``, ``B = (1 - cos t) / t^2``, ``C = (t - sin t) / t^3`` and ``D = (1 - A / (2 B)) / t^2``.

    ``1 - cos t`` is computed as ``2 sin^2(t / 2)`` (no cancellation); C and D lose digits as t falls
    but multiply ``K^2`` (of size t^2), so their contribution stays accurate to rounding of ``|x|``.
    """
    small = t < SMALL
    ts = np.where(small, 1.0, t)  # no 0/0 where the series is used
    t2 = t * t
    a = np.where(small, 1.0 - t2 / 6.0, np.sin(ts) / ts)
    b = np.where(small, 0.5 - t2 / 24.0, 0.5 * (np.sin(0.5 * ts) / (0.5 * ts)) ** 2)
    c = np.where(small, 1.0 / 6.0 - t2 / 120.0, (ts - np.sin(ts)) / ts**3)
    d = np.where(small, 1.0 / 12.0 + t2 / 720.0, (1.0 - a / (2.0 * np.where(small, 1.0, b))) / ts**2)
    return a, b, c, d


def coefficients_2d(t: np.ndarray):
    """``a = sin t / t`` and ``b = (1 - cos t) / t`` of ``V = a I + b J`` (``V^-1 = (a I - b J) / (a^2 + b^2)``)."""
    small = np.abs(t) < SMALL
    ts = np.where(small, 1.0, t)
    t2 = t * t
    a = np.where(small, 1.0 - t2 / 6.0, np.sin(ts) / ts)
    b = np.where(small, t / 2.0 - t * t2 / 24.0, 2.0 * np.sin(0.5 * ts) ** 2 / ts)
    return a, b


def _perp(v):
    return np.stack([-v[..., 1], v[..., 0]], axis=-1)


def log(r: np.ndarray, x: np.ndarray, tol) -> np.ndarray:
    """Twists ``(..., 6)`` or ``(..., 3)`` of float64 poses ``(r, x)`` (the SO(3) logarithm :func:`~.logarithm.log3`)."""
    if r.shape[-1] == 2:
        theta = log2(r)
        a, b = coefficients_2d(theta)
        v = (a[..., None] * x - b[..., None] * _perp(x)) / (a * a + b * b)[..., None]
        return np.concatenate([theta[..., None], v], axis=-1)
    axis, angle = log3(r, tol)
    omega = axis * angle[..., None]
    d = coefficients_3d(angle)[3]
    kx = np.cross(omega, x)
    return np.concatenate([omega, x - 0.5 * kx + d[..., None] * np.cross(omega, kx)], axis=-1)


def exp(xi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Poses ``(frames, points)`` of float64 twists ``(..., 6)`` or ``(..., 3)``."""
    if xi.shape[-1] == 3:
        theta, v = xi[..., 0], xi[..., 1:]
        a, b = coefficients_2d(theta)
        return exp2(theta), a[..., None] * v + b[..., None] * _perp(v)
    omega, v = xi[..., :3], xi[..., 3:]
    t = np.linalg.norm(omega, axis=-1)
    _, b, c, _ = coefficients_3d(t)
    axis = np.where((t > 0)[..., None], omega / np.where(t > 0, t, 1.0)[..., None], [0.0, 0.0, 1.0])
    kv = np.cross(omega, v)
    return exp3(axis, t), v + b[..., None] * kv + c[..., None] * np.cross(omega, kv)


def relative(e, x, r, m, tol) -> np.ndarray:
    """``log(g M^-1)`` of float64 poses ``g = (e, x)`` relative to ``M = (r, m)``, broadcast: the
    rotation ``E R^T`` and translation ``x - E R^T m``."""
    batch = np.broadcast_shapes(e.shape[:-2], r.shape[:-2], x.shape[:-1], m.shape[:-1])
    d = x.shape[-1]
    rel = np.broadcast_to(e @ np.swapaxes(r, -1, -2), batch + (d, d))
    shift = np.broadcast_to(x - np.einsum("...ij,...j->...i", rel, m), batch + (d,))
    return log(rel, shift, tol)


def compose_left(xi, e, x) -> tuple[np.ndarray, np.ndarray]:
    """``exp(xi) M`` of float64 twists and poses ``M = (e, x)``."""
    dr, dx = exp(xi)
    return dr @ e, np.einsum("...ij,...j->...i", dr, x) + dx


def _barycentre_numpy(x, e, w, m, r, tol, length_tol, max_iter, tolerances) -> Barycentre:
    m = np.array(m, dtype=np.float64, order="C")
    r = np.array(r, dtype=np.float64, order="C")
    w = np.ascontiguousarray(w, dtype=np.float64)
    k, n, d = x.shape
    rot_part = slice(0, 1 if d == 2 else 3)
    active = np.arange(n)  # points not yet converged
    converged = np.zeros(n, dtype=bool)
    iterations = 0
    for iterations in range(1, max_iter + 1):
        step = np.einsum("kn,kni->ni", w[:, active] if w.shape[1] > 1 else w,
                         relative(e[:, active], x[:, active], r[active], m[active], tolerances))
        rot_err = np.abs(step[:, rot_part]).max(axis=1)
        len_err = np.abs(step[:, rot_part.stop:]).max(axis=1)
        r[active], m[active] = compose_left(step, r[active], m[active])
        done = (rot_err <= tol) & (len_err <= length_tol)
        converged[active[done]] = True
        active = active[~done]
        if len(active) == 0:
            break
    rel = e @ np.swapaxes(r, -1, -2)[None]
    cos = (np.trace(rel, axis1=-2, axis2=-1) - 1.0) / 2.0 if d == 3 else rel[..., 0, 0]
    angle = np.arccos(np.clip(cos, -1.0, 1.0))
    return Barycentre(m, r, converged, angle.max(axis=0), iterations)


def _twists_numpy(x, e, m, r, tolerances) -> np.ndarray:
    return relative(np.asarray(e, dtype=np.float64), np.asarray(x, dtype=np.float64), np.asarray(r, dtype=np.float64)[None],
                    np.asarray(m, dtype=np.float64)[None], tolerances)


def _twists_numba(x, e, m, r, tolerances) -> np.ndarray:
    x, e = np.ascontiguousarray(x, dtype=np.float64), np.ascontiguousarray(e, dtype=np.float64)
    m, r = np.ascontiguousarray(m, dtype=np.float64), np.ascontiguousarray(r, dtype=np.float64)
    k, n, d = x.shape
    out = np.empty((k, n, 6 if d == 3 else 3))
    if d == 3:
        _twists3(x, e, r, m, tolerances.symmetric_log_cos, tolerances.half_turn_skew, tolerances.canonical_component, out)
    else:
        _twists2(x, e, r, m, out)
    return out


def _barycentre_numba(x, e, w, m, r, tol, length_tol, max_iter, tolerances) -> Barycentre:
    m = np.array(m, dtype=np.float64, order="C")
    r = np.array(r, dtype=np.float64, order="C")
    w = np.ascontiguousarray(w, dtype=np.float64)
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


def _poses(x, *rest) -> int:
    """The work of a kernel over poses ``x`` ``(k, n, ...)``: members times points."""
    return len(x) * len(x[0]) if len(x) else 0


#: ``relative_twists(x, e, m, r, tolerances)``: ``log(g_k M^-1)`` ``(k, n, 6)`` (3D) or ``(k, n, 3)``
#: of poses ``(e, x)`` ``(k, n, ...)`` relative to ``M = (r, m)`` ``(n, ...)``.
relative_twists = pick(_twists_numba, _twists_numpy, size=_poses)
#: ``barycentre(x, e, w, m, r, tol, length_tol, max_iter, tolerances)``: the exponential barycentre
#: per point from the start ``(m, r)`` (not modified); ``x`` ``(k, n, d)``, ``e`` ``(k, n, d, d)``
#: checked frames, ``w`` ``(k, 1)`` or ``(k, n)`` normalised weights; ``tolerances`` the SO(3) log's.
barycentre = pick(_barycentre_numba, _barycentre_numpy, size=_poses)
