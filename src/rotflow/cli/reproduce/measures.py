"""Closed forms of the paper's equations (eq. 7 printed and corrected, 8, 9, the FA of a similar 3D
pair), computed from the transformation's parameters alone so that they check the flows
independently, and the shape measures that turn the words about Fig. 4 into numbers (indentation,
end protrusions, conic residual, bent-ellipse residual).
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import ConvexHull

from ... import shapes

__all__ = [
    "scale2_eq8", "scale2_eq9", "centres_eq7", "fa_similar_3d", "fractional_anisotropy", "indentation",
    "end_protrusions", "conic_residual", "bent_ellipse_residual",
]


def scale2_eq8(t, phi, sigma):
    """Eq. 8: the squared scale from S[0] to S[t] for similar planar curves (Theorem 3)."""
    t = np.asarray(t, dtype=float)
    s2 = np.sin(phi / 2)
    return 1 + (sigma - 1) ** 2 / (2 * s2**2) - (sigma - 1) / s2 * (
        np.sin(phi / 2 - t * phi) - s2 + (sigma - 1) / (2 * s2) * np.cos(t * phi))


def scale2_eq9(phi, sigma, psi):
    """Eq. 9: squared scale of a set rotated by ``psi`` about a similar set (Theorem 2)."""
    psi = np.asarray(psi, dtype=float)
    return 1 + 2 * sigma**2 - 2 * sigma * (np.cos(phi) - np.cos(phi - psi) + sigma * np.cos(psi))


def centres_eq7(points, phi, sigma, translation, *, printed: bool = False) -> np.ndarray:
    """The centres of rotation of ``points`` under a similarity, by eq. 7."""
    p = np.asarray(points, dtype=float)
    dx, dy = np.asarray(translation, dtype=float)
    sp = (sigma - 1) / (2 * np.sin(phi / 2))
    ang = (np.pi + phi) / 2
    rot = np.array([[np.cos(ang), -np.sin(ang)], [np.sin(ang), np.cos(ang)]])
    cot = 1 / np.tan(phi / 2)
    if printed:
        const = 0.5 * np.array([dx * (sigma + 1) + dy * (sigma - 1) * cot, dy * (sigma + 1) - dx * (sigma - 1) * cot])
    else:
        const = 0.5 * np.array([dx - dy * cot, dy + dx * cot])
    return sp * p @ rot.T + const


def fractional_anisotropy(lam) -> np.ndarray:
    """Eq. 15 on the singular values ``lam`` (the first axis runs over the three values)."""
    lam = np.asarray(lam, dtype=float)
    m = lam.mean(axis=0)
    return np.sqrt(0.5 * ((lam - m) ** 2).sum(axis=0) / ((lam**2).sum(axis=0) / 3))


def fa_similar_3d(t, phi, sigma):
    """FA of S[0] -> S[t] for the rotational flow between similar surfaces, in closed form."""
    t = np.asarray(t, dtype=float)
    s = np.sqrt(scale2_eq8(t, phi, sigma))
    z = 1 + t * (sigma - 1)
    return fractional_anisotropy(np.stack([s, s, z]))


def _diameter(c) -> float:
    return float(np.ptp(c, axis=0).max())


def indentation(curve) -> float:
    """Depth of the deepest dent of a closed planar curve into its convex hull, over its width."""
    c = np.asarray(curve, dtype=float)
    eq = ConvexHull(c).equations
    depth = -(c @ eq[:, :2].T + eq[:, 2])  # distance to each hull edge's line, >= 0 inside
    return float(max(0.0, depth.min(axis=1).max()) / _diameter(c))


def end_protrusions(curve, *, axis: int = 0, prominence: float = 0.02) -> tuple[int, int]:
    """Count the separate tips of a closed curve at each end of coordinate ``axis``."""
    from scipy.signal import find_peaks

    c = np.asarray(curve, dtype=float)
    x = c[:, axis] - 0.5 * (c[:, axis].max() + c[:, axis].min())
    extent = float(np.ptp(x))
    out = []
    n = len(x)
    for sign in (-1.0, 1.0):
        y = sign * x
        start = int(np.argmin(y))  # start at the far end so no tip straddles the seam
        yy = np.r_[y[start:], y[:start]]
        peaks, _ = find_peaks(np.r_[yy, yy[:1]], prominence=prominence * extent)
        peaks = peaks[peaks < n]
        out.append(int(np.sum(yy[peaks] > 0.5 * yy.max())))
    return out[0], out[1]


def conic_residual(curve) -> float:
    """Largest distance of a curve's vertices to their least-squares conic, over the curve's width."""
    c = np.asarray(curve, dtype=float)
    size = _diameter(c)
    p = (c - c.mean(axis=0)) / size
    x, y = p[:, 0], p[:, 1]
    design = np.c_[x * x, x * y, y * y, x, y, np.ones_like(x)]
    a, b, cc, d, e, _ = coef = np.linalg.svd(design)[2][-1]
    value = design @ coef
    grad = np.hypot(2 * a * x + b * y + d, b * x + 2 * cc * y + e)
    return float(np.max(np.abs(value) / np.maximum(grad, 1e-300)))


def bent_ellipse_residual(curve, ellipse, curvatures=np.linspace(-1.0, 1.0, 41)) -> tuple[float, float]:
    """How far a curve is from the nearest translated ``bend(ellipse, k)``, vertex by vertex."""
    c = np.asarray(curve, dtype=float)

    def rms(k):
        d = c - shapes.bend(ellipse, k)
        d -= d.mean(axis=0)
        return float(np.sqrt((d**2).sum(axis=1).mean()))

    ks = np.asarray(curvatures, dtype=float)
    k0 = ks[int(np.argmin([rms(k) for k in ks]))]
    step = float(np.min(np.diff(np.sort(ks)))) if len(ks) > 1 else 0.0
    fine = np.linspace(k0 - step, k0 + step, 41)
    r = [rms(k) for k in fine]
    i = int(np.argmin(r))
    return r[i] / _diameter(c), float(fine[i])
