"""Exponentials and logarithms of SO(2) and SO(3), and the frames' validation figures.

:func:`log3` and :func:`relative_log` have a numba kernel (one matrix at a time) and a numpy reference.
SO(2): the angle ``atan2(R10 - R01, R00 + R11)`` in (-pi, pi]. SO(3): ``atan2(|k|, (tr R - 1) / 2)`` in
[0, pi], ``k`` the skew part's vector; the axis ``k / |k|`` while ``cos(phi) >=`` ``symmetric_log_cos``,
else the column of largest diagonal of ``(R + R^T)/2 - cos(phi) I`` with the sign of ``k``, or the
canonical sign (first component above ``canonical_component`` positive) where ``|k| <=
half_turn_skew``; ``(0, 0, 1)`` at angle 0 (thresholds: :class:`~rotflow.tolerances.Tolerances`).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .backend import inline, pick, prange, sized, writable

__all__ = ["exp2", "exp3", "log2", "log3", "frame_errors", "relative_log", "RelativeLog", "canonical_sign", "turned"]


def exp2(angle: np.ndarray) -> np.ndarray:
    """Rotations ``[[cos a, -sin a], [sin a, cos a]]`` ``(..., 2, 2)`` of float64 angles."""
    c, s = np.cos(angle), np.sin(angle)
    return np.stack([np.stack([c, -s], axis=-1), np.stack([s, c], axis=-1)], axis=-2)


def hat(v: np.ndarray) -> np.ndarray:
    """Skew matrices ``(..., 3, 3)`` with ``hat(v) u = v x u``."""
    x, y, z = v[..., 0], v[..., 1], v[..., 2]
    o = np.zeros_like(x)
    return np.stack([np.stack([o, -z, y], axis=-1), np.stack([z, o, -x], axis=-1), np.stack([-y, x, o], axis=-1)], axis=-2)


def exp3(axis: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """Rodrigues ``I + sin(a) K + 2 sin^2(a/2) K^2`` (no cancellation at small angles) of float64 unit axes."""
    a = angle[..., None, None]
    k = hat(axis)
    return np.eye(3) + np.sin(a) * k + 2.0 * np.sin(0.5 * a) ** 2 * (k @ k)


def log2(r: np.ndarray) -> np.ndarray:
    """Signed angles in (-pi, pi] of rotations ``(..., 2, 2)`` (numpy; both columns are used, which
    averages small non-orthogonality symmetrically)."""
    a = np.arctan2(r[..., 1, 0] - r[..., 0, 1], r[..., 0, 0] + r[..., 1, 1])
    return np.where(a <= -np.pi, a + 2 * np.pi, a)


def canonical_sign(axis: np.ndarray, component: float) -> np.ndarray:
    """+1 or -1 per axis ``(..., 3)``: the sign making its first component above ``component`` positive."""
    big = np.abs(axis) > component
    first = np.argmax(big, axis=-1)
    comp = np.take_along_axis(axis, first[..., None], axis=-1)[..., 0]
    return np.where(comp < 0, -1.0, 1.0)


def _log3_numpy(r: np.ndarray, tol) -> tuple[np.ndarray, np.ndarray]:
    r = np.asarray(r, dtype=np.float64)
    with np.errstate(invalid="ignore", over="ignore"):  # non-finite input gives NaN, refused by callers
        return _log3_batch(r, tol)


def _log3_batch(r: np.ndarray, tol) -> tuple[np.ndarray, np.ndarray]:
    skew = 0.5 * np.stack([r[..., 2, 1] - r[..., 1, 2], r[..., 0, 2] - r[..., 2, 0], r[..., 1, 0] - r[..., 0, 1]], axis=-1)
    sin_phi = np.linalg.norm(skew, axis=-1)
    cos_phi = 0.5 * (np.trace(r, axis1=-2, axis2=-1) - 1.0)
    angle = np.arctan2(sin_phi, cos_phi)
    with np.errstate(invalid="ignore", divide="ignore"):
        axis_skew = skew / sin_phi[..., None]
    sym = 0.5 * (r + np.swapaxes(r, -1, -2)) - cos_phi[..., None, None] * np.eye(3)
    k = np.argmax(np.diagonal(sym, axis1=-2, axis2=-1), axis=-1)
    col = np.take_along_axis(sym, k[..., None, None], axis=-1)[..., 0]
    col_norm = np.linalg.norm(col, axis=-1)
    with np.errstate(invalid="ignore", divide="ignore"):  # col_norm = 0 only at angle 0, not used there
        axis_sym = col / col_norm[..., None]
        sign = np.sign(np.sum(axis_sym * skew, axis=-1))
    at_pi = sin_phi <= tol.half_turn_skew
    sign = np.where(at_pi | (sign == 0), canonical_sign(axis_sym, tol.canonical_component), sign)
    axis_sym = axis_sym * sign[..., None]
    use_sym = (cos_phi < tol.symmetric_log_cos) & (col_norm > 0)
    axis = np.where(use_sym[..., None], axis_sym, axis_skew)
    zero = ~use_sym & (sin_phi == 0)
    axis = np.where(zero[..., None], np.array([0.0, 0.0, 1.0]), axis)
    return axis, angle


def frame_errors(e: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``max |E^T E - I|`` (NaN for a frame with a non-finite entry) and ``det E`` of frames ``(n, d, d)``."""
    d = e.shape[-1]
    with np.errstate(invalid="ignore", over="ignore"):
        gram = np.swapaxes(e, -1, -2) @ e
        err = np.abs(gram - np.eye(d)).max(axis=(-2, -1)) if len(e) else np.zeros(0)
        det = np.linalg.det(e) if len(e) else np.zeros(0)
    finite = np.isfinite(e).all(axis=(-2, -1))
    return np.where(finite, err, np.nan), np.where(finite, det, np.nan)


@inline
def _log3_one(r00, r01, r02, r10, r11, r12, r20, r21, r22, sym_cos, skew_tol, comp_tol):  # pragma: no cover
    kx = 0.5 * (r21 - r12)
    ky = 0.5 * (r02 - r20)
    kz = 0.5 * (r10 - r01)
    sn = np.sqrt(kx * kx + ky * ky + kz * kz)
    c = 0.5 * (r00 + r11 + r22 - 1.0)
    angle = np.arctan2(sn, c)
    if c < sym_cos:
        # symmetric part (R + R^T)/2 - c I; its column of largest diagonal
        if r00 >= r11 and r00 >= r22:
            cx, cy, cz = r00 - c, 0.5 * (r10 + r01), 0.5 * (r20 + r02)
        elif r11 >= r22:
            cx, cy, cz = 0.5 * (r01 + r10), r11 - c, 0.5 * (r21 + r12)
        else:
            cx, cy, cz = 0.5 * (r02 + r20), 0.5 * (r12 + r21), r22 - c
        cn = np.sqrt(cx * cx + cy * cy + cz * cz)
        if cn > 0.0:
            cx, cy, cz = cx / cn, cy / cn, cz / cn
            dot = cx * kx + cy * ky + cz * kz
            if sn <= skew_tol or dot == 0.0:
                first = cx
                if abs(cx) <= comp_tol:
                    first = cy if abs(cy) > comp_tol else cz
                sgn = -1.0 if first < 0 else 1.0
            else:
                sgn = 1.0 if dot > 0 else -1.0
            return angle, sgn * cx, sgn * cy, sgn * cz
    if sn > 0.0:
        return angle, kx / sn, ky / sn, kz / sn
    return angle, 0.0, 0.0, 1.0


@sized(0)
def _log3_kernel(r, sym_cos, skew_tol, comp_tol, axis, angle):  # pragma: no cover - compiled
    for i in prange(r.shape[0]):
        a, x, y, z = _log3_one(r[i, 0, 0], r[i, 0, 1], r[i, 0, 2], r[i, 1, 0], r[i, 1, 1], r[i, 1, 2],
                               r[i, 2, 0], r[i, 2, 1], r[i, 2, 2], sym_cos, skew_tol, comp_tol)
        angle[i] = a
        axis[i, 0], axis[i, 1], axis[i, 2] = x, y, z


@inline
def _errors3(e, i):  # pragma: no cover - compiled
    """max |E^T E - I| (NaN for non-finite entries) and det of the 3 x 3 frame i of e."""
    em = 0.0
    nan = False
    for a in range(3):  # literal bounds: unrolled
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
    if nan or dd != dd:
        return np.nan, np.nan
    return em, dd


@inline
def _errors2(e, i):  # pragma: no cover - compiled
    """max |E^T E - I| (NaN for non-finite entries) and det of the 2 x 2 frame i of e."""
    g00 = abs(e[i, 0, 0] * e[i, 0, 0] + e[i, 1, 0] * e[i, 1, 0] - 1.0)
    g11 = abs(e[i, 0, 1] * e[i, 0, 1] + e[i, 1, 1] * e[i, 1, 1] - 1.0)
    g01 = abs(e[i, 0, 0] * e[i, 0, 1] + e[i, 1, 0] * e[i, 1, 1])
    dd = e[i, 0, 0] * e[i, 1, 1] - e[i, 0, 1] * e[i, 1, 0]
    if g00 != g00 or g11 != g11 or g01 != g01 or dd != dd:
        return np.nan, np.nan
    return max(g00, g11, g01), dd


@sized(0)
def _relative_log_kernel(e0, e1, sym_cos, skew_tol, comp_tol, angle, axis, err, det, c0, c1):  # pragma: no cover
    n, d = e1.shape[0], e1.shape[1]
    pi = np.pi
    for i in prange(n):
        o = i if e0.shape[0] == n else i - i  # one frame0 for every vertex, or one each (i - i: 0 of the type of i)
        # validation figures of both frames, and the flow's own copies of them, in the same pass
        if d == 2:
            err[0, i], det[0, i] = _errors2(e0, o)
            err[1, i], det[1, i] = _errors2(e1, i)
        else:
            err[0, i], det[0, i] = _errors3(e0, o)
            err[1, i], det[1, i] = _errors3(e1, i)
        for a in range(d):
            for b in range(d):
                if i < c0.shape[0]:
                    c0[i, a, b] = e0[i, a, b]
                c1[i, a, b] = e1[i, a, b]
        if d == 2:
            # R = E1 E0^T; theta = atan2(R10 - R01, R00 + R11) in (-pi, pi]
            r00 = e1[i, 0, 0] * e0[o, 0, 0] + e1[i, 0, 1] * e0[o, 0, 1]
            r01 = e1[i, 0, 0] * e0[o, 1, 0] + e1[i, 0, 1] * e0[o, 1, 1]
            r10 = e1[i, 1, 0] * e0[o, 0, 0] + e1[i, 1, 1] * e0[o, 0, 1]
            r11 = e1[i, 1, 0] * e0[o, 1, 0] + e1[i, 1, 1] * e0[o, 1, 1]
            th = np.arctan2(r10 - r01, r00 + r11)
            angle[i] = th + 2.0 * pi if th <= -pi else th
        else:
            # R = E1 E0^T entry by entry (scalars: no allocation in the loop)
            r00 = e1[i, 0, 0] * e0[o, 0, 0] + e1[i, 0, 1] * e0[o, 0, 1] + e1[i, 0, 2] * e0[o, 0, 2]
            r01 = e1[i, 0, 0] * e0[o, 1, 0] + e1[i, 0, 1] * e0[o, 1, 1] + e1[i, 0, 2] * e0[o, 1, 2]
            r02 = e1[i, 0, 0] * e0[o, 2, 0] + e1[i, 0, 1] * e0[o, 2, 1] + e1[i, 0, 2] * e0[o, 2, 2]
            r10 = e1[i, 1, 0] * e0[o, 0, 0] + e1[i, 1, 1] * e0[o, 0, 1] + e1[i, 1, 2] * e0[o, 0, 2]
            r11 = e1[i, 1, 0] * e0[o, 1, 0] + e1[i, 1, 1] * e0[o, 1, 1] + e1[i, 1, 2] * e0[o, 1, 2]
            r12 = e1[i, 1, 0] * e0[o, 2, 0] + e1[i, 1, 1] * e0[o, 2, 1] + e1[i, 1, 2] * e0[o, 2, 2]
            r20 = e1[i, 2, 0] * e0[o, 0, 0] + e1[i, 2, 1] * e0[o, 0, 1] + e1[i, 2, 2] * e0[o, 0, 2]
            r21 = e1[i, 2, 0] * e0[o, 1, 0] + e1[i, 2, 1] * e0[o, 1, 1] + e1[i, 2, 2] * e0[o, 1, 2]
            r22 = e1[i, 2, 0] * e0[o, 2, 0] + e1[i, 2, 1] * e0[o, 2, 1] + e1[i, 2, 2] * e0[o, 2, 2]
            a, x, y, z = _log3_one(r00, r01, r02, r10, r11, r12, r20, r21, r22, sym_cos, skew_tol, comp_tol)
            angle[i] = a
            axis[i, 0], axis[i, 1], axis[i, 2] = x, y, z


def _log3_numba(r: np.ndarray, tol) -> tuple[np.ndarray, np.ndarray]:
    r = np.asarray(r, dtype=np.float64)
    batch = r.shape[:-2]
    flat = writable(r.reshape(-1, 3, 3))
    axis, angle = np.empty((len(flat), 3)), np.empty(len(flat))
    _log3_kernel(flat, tol.symmetric_log_cos, tol.half_turn_skew, tol.canonical_component, axis, angle)
    return axis.reshape(batch + (3,)), angle.reshape(batch)


#: ``log3(r, tol)``: axis ``(..., 3)`` and angle ``(...)`` in [0, pi] of rotations ``(..., 3, 3)`` (see the module).
log3 = pick(_log3_numba, _log3_numpy, size=lambda r, tol: len(r))


class RelativeLog(NamedTuple):
    """The logarithm of ``E1 E0^T`` per vertex, the frames' validation figures and copies of the frames."""

    angle: np.ndarray  #: (n,) 2D signed in (-pi, pi]; 3D in [0, pi]
    axis: np.ndarray | None  #: (n, 3) unit axes in 3D; None in 2D
    err: np.ndarray  #: (2, n) max |E^T E - I| of frames0 and frames1 (NaN: a non-finite entry)
    det: np.ndarray  #: (2, n) their determinants
    frames0: np.ndarray  #: (n, d, d) a copy of frames0 (the flow's own); (1, d, d) for one frame0
    frames1: np.ndarray  #: (n, d, d) a copy of frames1


def _relative_log_numba(e0: np.ndarray, e1: np.ndarray, tol) -> RelativeLog:
    n, d = e1.shape[0], e1.shape[-1]
    e0, e1 = writable(e0, np.float64), writable(e1, np.float64)
    angle, axis = np.empty(n), np.empty((n, 3)) if d == 3 else np.empty((0, 3))
    err, det = np.empty((2, n)), np.empty((2, n))
    c0, c1 = np.empty(e0.shape), np.empty((n, d, d))
    _relative_log_kernel(e0, e1, tol.symmetric_log_cos, tol.half_turn_skew, tol.canonical_component,
                         angle, axis, err, det, c0, c1)
    return RelativeLog(angle, axis if d == 3 else None, err, det, c0, c1)


def _relative_log_numpy(e0: np.ndarray, e1: np.ndarray, tol) -> RelativeLog:
    c0, c1 = np.array(e0, dtype=np.float64), np.array(e1, dtype=np.float64)
    (err0, det0), (err1, det1) = frame_errors(c0), frame_errors(c1)
    err0, det0 = np.broadcast_to(err0, err1.shape), np.broadcast_to(det0, det1.shape)  # one frame0 for all
    with np.errstate(invalid="ignore", over="ignore"):
        rel = c1 @ np.swapaxes(c0, -1, -2)
        if c0.shape[-1] == 2:
            angle, axis = log2(rel), None
        else:
            axis, angle = _log3_batch(rel, tol)
    return RelativeLog(angle, axis, np.stack([err0, err1]), np.stack([det0, det1]), c0, c1)


#: ``relative_log(e0, e1, tol)``: the validation figures of two frame arrays ``(n, d, d)`` (e0 may be one
#: ``(1, d, d)`` for all) and the logarithm of ``E1 E0^T``, one pass; it means something only where the figures pass.
relative_log = pick(_relative_log_numba, _relative_log_numpy, size=lambda e0, e1, tol: len(e1))


@sized(1)
def _turn_kernel(r, e, out):  # pragma: no cover - compiled
    for i in prange(e.shape[0]):
        for a in range(r.shape[0]):
            for b in range(r.shape[0]):
                out[i, a, b] = r[a, 0] * e[i, 0, b]
                for k in range(1, r.shape[0]):
                    out[i, a, b] += r[a, k] * e[i, k, b]


def _turned_numba(r: np.ndarray, e: np.ndarray) -> np.ndarray:
    out = np.empty(np.shape(e))
    _turn_kernel(writable(r, np.float64), writable(e, np.float64), out)
    return out


#: ``turned(r, e)``: ``r @ e[i]`` ``(n, d, d)`` for one rotation ``r`` ``(d, d)`` and frames ``e`` ``(n, d, d)``
#: (numpy's stacked product runs about three times slower: it loops over the n small products).
turned = pick(_turned_numba, np.matmul, size=lambda r, e: len(e))
