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
    return _first_sign(axis[..., 0], axis[..., 1], axis[..., 2], component)


def _first_sign(x, y, z, component):
    """:func:`canonical_sign` of the axes of components ``x, y, z`` (the first, x, when none is above)."""
    first = np.where(np.abs(z) > component, z, x)
    first = np.where(np.abs(y) > component, y, first)
    first = np.where(np.abs(x) > component, x, first)
    return np.where(first < 0, -1.0, 1.0)


def _log3_numpy(r: np.ndarray, tol) -> tuple[np.ndarray, np.ndarray]:
    r = np.asarray(r, dtype=np.float64)
    with np.errstate(invalid="ignore", over="ignore"):  # non-finite input gives NaN, refused by callers
        if r.shape == (3, 3):  # one rotation: numba's scalar code on Python floats costs less than numpy's calls
            angle, *axis = _log3_scalar(*r.ravel().tolist(), tol.symmetric_log_cos, tol.half_turn_skew,
                                        tol.canonical_component)
            return np.array(axis), np.array(angle)
        return _log3_batch(r, tol)


def _log3_batch(r: np.ndarray, tol) -> tuple[np.ndarray, np.ndarray]:
    """:func:`_log3_one` on rotations ``(..., 3, 3)`` as whole-array steps on their entries (``t[a, b]``
    the ``(n,)`` entries ``(a, b)``), each branch only where it applies."""
    batch = r.shape[:-2]
    t = r.reshape(-1, 3, 3).transpose(1, 2, 0)
    k = 0.5 * (t[[2, 0, 1], [1, 2, 0]] - t[[1, 2, 0], [2, 0, 1]])  # the skew part's vector (3, n)
    sn = np.sqrt((k * k).sum(axis=0))
    c = 0.5 * (t[0, 0] + t[1, 1] + t[2, 2] - 1.0)
    angle = np.arctan2(sn, c)
    with np.errstate(invalid="ignore", divide="ignore"):  # 0 / 0 only at angle 0, replaced below
        axis = np.ascontiguousarray((k / sn).T)
    axis[sn == 0] = (0.0, 0.0, 1.0)
    # past symmetric_log_cos: the column of largest diagonal of (R + R^T)/2 - c I (numba's tie order)
    half = np.flatnonzero(c < tol.symmetric_log_cos)
    if len(half):
        h, k, sn = t[:, :, half], k[:, half], sn[half]
        sym = 0.5 * (h + h.transpose(1, 0, 2))
        sym[[0, 1, 2], [0, 1, 2]] -= c[half]
        d0, d1, d2 = h[0, 0], h[1, 1], h[2, 2]
        j = np.where((d0 >= d1) & (d0 >= d2), 0, np.where(d1 >= d2, 1, 2))
        col = sym[:, j, np.arange(len(half))]
        cn = np.sqrt((col * col).sum(axis=0))
        with np.errstate(invalid="ignore", divide="ignore"):  # cn = 0 (not a rotation): the skew axis stays
            col /= cn
        sign = np.sign((col * k).sum(axis=0))
        # no skew part to tell the sign (a half turn): the canonical one
        sign = np.where((sn <= tol.half_turn_skew) | (sign == 0), _first_sign(*col, tol.canonical_component), sign)
        use = cn > 0
        axis[half[use]] = (sign * col).T[use]
    return axis.reshape(batch + (3,)), angle.reshape(batch)


def frame_errors(e: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``max |E^T E - I|`` (NaN for a frame with a non-finite entry) and ``det E`` of frames ``(n, d, d)``."""
    return _frame_errors(np.ascontiguousarray(np.transpose(e, (1, 2, 0))))


def _frame_errors(t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """:func:`frame_errors` of frames given entry by entry, ``t[i, a]`` the ``(n,)`` entries ``(i, a)``."""
    d = len(t)
    with np.errstate(invalid="ignore", over="ignore"):
        # E^T E: its diagonal, and the products of each column with the next (every pair in 2D and 3D)
        diag = (t * t).sum(axis=0) - 1.0
        off = (t * t[:, [1, 2, 0] if d == 3 else [1, 0]]).sum(axis=0)
        err = np.maximum(np.abs(diag).max(axis=0), np.abs(off).max(axis=0))
        if d == 2:
            det = t[0, 0] * t[1, 1] - t[0, 1] * t[1, 0]
        else:
            det = (t[0, 0] * (t[1, 1] * t[2, 2] - t[1, 2] * t[2, 1]) - t[0, 1] * (t[1, 0] * t[2, 2] - t[1, 2] * t[2, 0])
                   + t[0, 2] * (t[1, 0] * t[2, 1] - t[1, 1] * t[2, 0]))
    # a non-finite entry makes its column's diagonal of E^T E non-finite: only then look for them
    if not np.isfinite(err).all():
        bad = ~np.isfinite(t).all(axis=(0, 1))
        err[bad], det[bad] = np.nan, np.nan
    return err, det


def _log3_scalar(r00, r01, r02, r10, r11, r12, r20, r21, r22, sym_cos, skew_tol, comp_tol):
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


_log3_one = inline(_log3_scalar)  # the kernels' copy; the plain function serves numpy's single rotation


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
    # entry by entry (t[a, b] the (n,) entries (a, b)): whole-array products instead of numpy's loop over n small ones
    t0, t1 = (np.ascontiguousarray(c.transpose(1, 2, 0)) for c in (c0, c1))
    (err0, det0), (err1, det1) = _frame_errors(t0), _frame_errors(t1)
    err0, det0 = np.broadcast_to(err0, err1.shape), np.broadcast_to(det0, det1.shape)  # one frame0 for all
    with np.errstate(invalid="ignore", over="ignore"):
        rel = t1[:, None, 0] * t0[:, 0]  # R = E1 E0^T: R[a, b] = sum_k E1[a, k] E0[b, k], numba's order
        for k in range(1, len(t1)):
            rel += t1[:, None, k] * t0[:, k]
        if len(t1) == 2:
            angle, axis = log2(rel.transpose(2, 0, 1)), None
        else:
            axis, angle = _log3_batch(rel.transpose(2, 0, 1), tol)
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
