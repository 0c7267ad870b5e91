"""Logarithms of SO(2) and SO(3) and the frames' validation figures: numba kernels, numpy references.

Each computation is written once per backend, side by side: the numba kernel works on one matrix at a
time (scalars, no allocation), the numpy reference on whole batches. :func:`log3` and
:func:`relative_log` run the kernel when numba is in use and the reference otherwise; the tests
compare the two on every input form.

Conventions: rotation matrices hold the rotated basis vectors as columns. SO(2): the signed angle in
(-pi, pi], by ``atan2(R10 - R01, R00 + R11)``. SO(3): the angle in [0, pi] by ``atan2(|k|, (tr R - 1)/2)``
with ``k`` the skew part's vector; the unit axis from the skew part while ``cos(phi) >=``
:attr:`~rotflow.tolerances.Tolerances.symmetric_log_cos`, else from the column of largest diagonal of the
symmetric part ``(R + R^T)/2 - cos(phi) I = (1 - cos phi) z z^T`` with the sign of the skew part, or
the canonical sign (first component above ``canonical_component`` positive) where the skew part is
rounding noise (``|k| <= half_turn_skew``); ``(0, 0, 1)`` at angle 0.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .backend import HAVE_NUMBA, inline, prange, sized

__all__ = ["log2", "log3", "frame_errors", "relative_log", "RelativeLog", "canonical_sign"]


# -- numpy references ----------------------------------------------------------------------------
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


# -- numba kernels (one matrix at a time) -----------------------------------------------------------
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
    n, d = e0.shape[0], e0.shape[1]
    pi = np.pi
    for i in prange(n):
        # validation figures of both frames, and the flow's own copies of them, in the same pass
        if d == 2:
            err[0, i], det[0, i] = _errors2(e0, i)
            err[1, i], det[1, i] = _errors2(e1, i)
        else:
            err[0, i], det[0, i] = _errors3(e0, i)
            err[1, i], det[1, i] = _errors3(e1, i)
        for a in range(e0.shape[1]):
            for b in range(e0.shape[2]):
                c0[i, a, b] = e0[i, a, b]
                c1[i, a, b] = e1[i, a, b]
        if d == 2:
            # R = E1 E0^T; theta = atan2(R10 - R01, R00 + R11) in (-pi, pi]
            r00 = e1[i, 0, 0] * e0[i, 0, 0] + e1[i, 0, 1] * e0[i, 0, 1]
            r01 = e1[i, 0, 0] * e0[i, 1, 0] + e1[i, 0, 1] * e0[i, 1, 1]
            r10 = e1[i, 1, 0] * e0[i, 0, 0] + e1[i, 1, 1] * e0[i, 0, 1]
            r11 = e1[i, 1, 0] * e0[i, 1, 0] + e1[i, 1, 1] * e0[i, 1, 1]
            th = np.arctan2(r10 - r01, r00 + r11)
            angle[i] = th + 2.0 * pi if th <= -pi else th
        else:
            # R = E1 E0^T entry by entry (scalars: no allocation in the loop)
            r00 = e1[i, 0, 0] * e0[i, 0, 0] + e1[i, 0, 1] * e0[i, 0, 1] + e1[i, 0, 2] * e0[i, 0, 2]
            r01 = e1[i, 0, 0] * e0[i, 1, 0] + e1[i, 0, 1] * e0[i, 1, 1] + e1[i, 0, 2] * e0[i, 1, 2]
            r02 = e1[i, 0, 0] * e0[i, 2, 0] + e1[i, 0, 1] * e0[i, 2, 1] + e1[i, 0, 2] * e0[i, 2, 2]
            r10 = e1[i, 1, 0] * e0[i, 0, 0] + e1[i, 1, 1] * e0[i, 0, 1] + e1[i, 1, 2] * e0[i, 0, 2]
            r11 = e1[i, 1, 0] * e0[i, 1, 0] + e1[i, 1, 1] * e0[i, 1, 1] + e1[i, 1, 2] * e0[i, 1, 2]
            r12 = e1[i, 1, 0] * e0[i, 2, 0] + e1[i, 1, 1] * e0[i, 2, 1] + e1[i, 1, 2] * e0[i, 2, 2]
            r20 = e1[i, 2, 0] * e0[i, 0, 0] + e1[i, 2, 1] * e0[i, 0, 1] + e1[i, 2, 2] * e0[i, 0, 2]
            r21 = e1[i, 2, 0] * e0[i, 1, 0] + e1[i, 2, 1] * e0[i, 1, 1] + e1[i, 2, 2] * e0[i, 1, 2]
            r22 = e1[i, 2, 0] * e0[i, 2, 0] + e1[i, 2, 1] * e0[i, 2, 1] + e1[i, 2, 2] * e0[i, 2, 2]
            a, x, y, z = _log3_one(r00, r01, r02, r10, r11, r12, r20, r21, r22, sym_cos, skew_tol, comp_tol)
            angle[i] = a
            axis[i, 0], axis[i, 1], axis[i, 2] = x, y, z


# -- the entry points ------------------------------------------------------------------------------
def log3(r: np.ndarray, tol) -> tuple[np.ndarray, np.ndarray]:
    """Axis ``(..., 3)`` and angle ``(...)`` in [0, pi] of rotations ``(..., 3, 3)`` (see the module)."""
    r = np.asarray(r, dtype=np.float64)
    if not HAVE_NUMBA:
        with np.errstate(invalid="ignore", over="ignore"):  # non-finite input gives NaN, refused by callers
            return _log3_numpy(r, tol)
    batch = r.shape[:-2]
    flat = np.ascontiguousarray(r.reshape(-1, 3, 3))
    axis, angle = np.empty((len(flat), 3)), np.empty(len(flat))
    _log3_kernel(flat, tol.symmetric_log_cos, tol.half_turn_skew, tol.canonical_component, axis, angle)
    return axis.reshape(batch + (3,)), angle.reshape(batch)


class RelativeLog(NamedTuple):
    """The logarithm of ``E1 E0^T`` per vertex, the frames' validation figures and copies of the frames."""

    angle: np.ndarray  #: (n,) 2D signed in (-pi, pi]; 3D in [0, pi]
    axis: np.ndarray | None  #: (n, 3) unit axes in 3D; None in 2D
    err: np.ndarray  #: (2, n) max |E^T E - I| of frames0 and frames1 (NaN: a non-finite entry)
    det: np.ndarray  #: (2, n) their determinants
    frames0: np.ndarray  #: (n, d, d) a copy of frames0 (the flow's own)
    frames1: np.ndarray  #: (n, d, d) a copy of frames1


def relative_log(e0: np.ndarray, e1: np.ndarray, tol) -> RelativeLog:
    """Validation figures of two frame arrays ``(n, d, d)`` and the logarithm of ``E1 E0^T``, one pass.

    The figures are computed for any input; the logarithm is meaningful only where they pass (the
    caller refuses the input otherwise).
    """
    n, d = e0.shape[0], e0.shape[-1]
    if HAVE_NUMBA:
        e0 = np.ascontiguousarray(e0, dtype=np.float64)
        e1 = np.ascontiguousarray(e1, dtype=np.float64)
        angle, axis = np.empty(n), np.empty((n, 3)) if d == 3 else np.empty((0, 3))
        err, det = np.empty((2, n)), np.empty((2, n))
        c0, c1 = np.empty((n, d, d)), np.empty((n, d, d))
        _relative_log_kernel(e0, e1, tol.symmetric_log_cos, tol.half_turn_skew, tol.canonical_component,
                             angle, axis, err, det, c0, c1)
        return RelativeLog(angle, axis if d == 3 else None, err, det, c0, c1)
    c0, c1 = np.array(e0, dtype=np.float64), np.array(e1, dtype=np.float64)
    (err0, det0), (err1, det1) = frame_errors(c0), frame_errors(c1)
    with np.errstate(invalid="ignore", over="ignore"):
        rel = c1 @ np.swapaxes(c0, -1, -2)
        if d == 2:
            angle, axis = log2(rel), None
        else:
            axis, angle = _log3_numpy(rel, tol)
    return RelativeLog(angle, axis, np.stack([err0, err1]), np.stack([det0, det1]), c0, c1)
