"""Closed forms of the paper's equations and the shape measures its figure statements need.

The closed forms (eq. 7 as printed and corrected, eq. 8, eq. 9, the FA of a similar 3D pair) are
computed from the transformation's parameters alone, never from a flow, so that they check the flows
independently. The shape measures turn the paper's words about Fig. 4 into numbers:

* :func:`indentation`: how deep a curve dents into its convex hull ("an indentation forming");
* :func:`end_protrusions`: how many separate tips a curve has at each end of its long axis
  ("two protrusions at each end");
* :func:`conic_residual`: how far a curve is from its best-fitting conic ("no longer ellipses");
* :func:`bent_ellipse_residual`: how far a curve is from the family of bent ellipses ("a bent
  version of the ellipse").
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import ConvexHull

from ... import shapes

__all__ = [
    "scale2_eq8",
    "scale2_eq9",
    "centres_eq7",
    "fa_similar_3d",
    "fractional_anisotropy",
    "indentation",
    "end_protrusions",
    "conic_residual",
    "bent_ellipse_residual",
]


def scale2_eq8(t, phi, sigma):
    """Eq. 8: the squared scale from S[0] to S[t] for similar planar curves (Theorem 3).

    Parameters
    ----------
    t : array_like
        Times.
    phi : float
        Rotation angle of the similarity S[0] -> S[1] (non-zero, in (-pi, pi]).
    sigma : float
        Its scale factor.

    Returns
    -------
    ndarray
        ``|x_i,t - x_j,t|^2 / |x_i,0 - x_j,0|^2``.

    Examples
    --------
    >>> float(scale2_eq8(0.0, 1.0, 2.0)), round(float(scale2_eq8(1.0, 1.0, 2.0)), 12)
    (1.0, 4.0)
    """
    t = np.asarray(t, dtype=float)
    s2 = np.sin(phi / 2)
    return 1 + (sigma - 1) ** 2 / (2 * s2**2) - (sigma - 1) / s2 * (
        np.sin(phi / 2 - t * phi) - s2 + (sigma - 1) / (2 * s2) * np.cos(t * phi))


def scale2_eq9(phi, sigma, psi):
    """Eq. 9: squared scale of a set rotated by ``psi`` about a similar set (Theorem 2).

    Parameters
    ----------
    phi : float
        Rotation of the similarity that makes the second set from the first.
    sigma : float
        Its scale.
    psi : array_like
        The angle each point is rotated by about its partner.

    Returns
    -------
    ndarray

    Examples
    --------
    >>> float(scale2_eq9(0.7, 0.0, 1.3))  # sigma = 0: rotation about one point is rigid
    1.0
    """
    psi = np.asarray(psi, dtype=float)
    return 1 + 2 * sigma**2 - 2 * sigma * (np.cos(phi) - np.cos(phi - psi) + sigma * np.cos(psi))


def centres_eq7(points, phi, sigma, translation, *, printed: bool = False) -> np.ndarray:
    """The centres of rotation of ``points`` under a similarity, by eq. 7.

    Parameters
    ----------
    points : array_like, shape (n, 2)
        S[0].
    phi, sigma : float
        Rotation angle (non-zero) and scale of the similarity ``x -> sigma R_phi x + translation``.
    translation : array_like, shape (2,)
        Its translation ``(dx, dy)``.
    printed : bool
        True: the constant term as printed,
        ``1/2 (dx (sigma + 1) + dy (sigma - 1) cot(phi/2), dy (sigma + 1) - dx (sigma - 1) cot(phi/2))``;
        False: the constant that follows from eq. 1, ``1/2 (dx - dy cot(phi/2), dy + dx cot(phi/2))``.
        The linear part ``sigma' R_phi' x`` is eq. 7's in both, with ``phi' = (pi + phi) / 2``
        when ``sigma' = (sigma - 1) / (2 sin(phi/2)) > 0`` and half a turn more otherwise.

    Returns
    -------
    ndarray, shape (n, 2)

    Examples
    --------
    >>> c = centres_eq7([[0.0, 0.0]], np.pi / 2, 1.0, (2.0, 0.0))  # quarter turn, x -> R x + (2, 0)
    >>> c.round(12).tolist()
    [[1.0, 1.0]]
    """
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
    """Eq. 15 on the singular values ``lam`` (the first axis runs over the three values).

    Parameters
    ----------
    lam : array_like, shape (3, ...)
        Singular values of the linear part of a map.

    Returns
    -------
    ndarray, shape (...)

    Examples
    --------
    >>> float(fractional_anisotropy([2.0, 2.0, 2.0])), float(fractional_anisotropy([1.0, 0.0, 0.0]))
    (0.0, 1.0)
    """
    lam = np.asarray(lam, dtype=float)
    m = lam.mean(axis=0)
    return np.sqrt(0.5 * ((lam - m) ** 2).sum(axis=0) / ((lam**2).sum(axis=0) / 3))


def fa_similar_3d(t, phi, sigma):
    """FA of S[0] -> S[t] for the rotational flow between similar surfaces, in closed form.

    Between surfaces related by ``x -> sigma R x + tau``, every vertex turns by the same rotation
    (angle ``phi`` about one axis ``z``), so eq. 10 moves the plane normal to ``z`` by the planar flow,
    a similarity of squared scale eq. 8, and the ``z`` coordinate linearly, scaling it by
    ``1 + t (sigma - 1)``. The linear part of S[0] -> S[t] thus has singular values
    ``(sqrt(eq. 8), sqrt(eq. 8), 1 + t (sigma - 1))`` (section 2.2: the two scale factors differ).

    Parameters
    ----------
    t : array_like
        Times.
    phi : float
        Rotation angle, in (0, pi].
    sigma : float
        Scale.

    Returns
    -------
    ndarray

    Examples
    --------
    >>> fa = fa_similar_3d(np.linspace(0, 1, 5), np.pi, 1.5)
    >>> float(fa[0]), float(fa[-1]), round(float(fa.max()), 4)
    (0.0, 0.0, 0.0255)
    """
    t = np.asarray(t, dtype=float)
    s = np.sqrt(scale2_eq8(t, phi, sigma))
    z = 1 + t * (sigma - 1)
    return fractional_anisotropy(np.stack([s, s, z]))


def _diameter(c) -> float:
    return float(np.ptp(c, axis=0).max())


def indentation(curve) -> float:
    """Depth of the deepest dent of a closed planar curve into its convex hull, over its width.

    0 for a convex curve (an ellipse); an "indentation" in the paper's words is a positive depth at
    an interior time between two convex curves.

    Parameters
    ----------
    curve : array_like, shape (n, 2)
        Vertices of a closed curve.

    Returns
    -------
    float
        Largest distance from a vertex to the hull's boundary, over the curve's largest extent
        along x or y.

    Examples
    --------
    >>> square = [[0, 0], [2, 0], [2, 2], [1, 1.5], [0, 2]]  # a notch 0.5 deep in the top edge
    >>> indentation(square)
    0.25
    >>> indentation([[0, 0], [1, 0], [1, 1], [0, 1]])
    0.0
    """
    c = np.asarray(curve, dtype=float)
    eq = ConvexHull(c).equations
    depth = -(c @ eq[:, :2].T + eq[:, 2])  # distance to each hull edge's line, >= 0 inside
    return float(max(0.0, depth.min(axis=1).max()) / _diameter(c))


def end_protrusions(curve, *, axis: int = 0, prominence: float = 0.02) -> tuple[int, int]:
    """Count the separate tips of a closed curve at each end of coordinate ``axis``.

    A tip is a local maximum of the coordinate (of minus the coordinate at the low end) along the
    curve, in the outer half of that end, that stands out from the curve on both sides by at least
    ``prominence`` times the curve's extent along ``axis``. A rounded or pointed end has one tip;
    an end split into two lobes, as in the paper's Fig. 4 bottom 1, has two.

    Parameters
    ----------
    curve : array_like, shape (n, 2)
        Vertices of a closed curve, in order.
    axis : int
        The coordinate along the curve's length.
    prominence : float
        Least prominence of a tip, relative to the extent along ``axis``.

    Returns
    -------
    low, high : int
        Tips at the low and at the high end.

    Examples
    --------
    >>> from rotflow import shapes
    >>> end_protrusions(shapes.ellipse(64, 2.0, 1.0))
    (1, 1)
    >>> s = np.linspace(0, 2 * np.pi, 200, endpoint=False)
    >>> r = 1 - 0.3 * np.cos(4 * s)  # tips at 45 degrees off each end, a dent between
    >>> lobed = np.c_[2 * r * np.cos(s), r * np.sin(s)]
    >>> end_protrusions(lobed)
    (2, 2)
    """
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
    """Largest distance of a curve's vertices to their least-squares conic, over the curve's width.

    The conic ``a x^2 + b xy + c y^2 + d x + e y + f = 0`` is the smallest singular vector of the
    design matrix (in coordinates centred and scaled to unit size); distances are the first-order
    (Sampson) estimate ``|F| / |grad F|``. 0 (to rounding) for any sampled ellipse.

    Parameters
    ----------
    curve : array_like, shape (n, 2)
        Vertices (at least 6).

    Returns
    -------
    float

    Examples
    --------
    >>> from rotflow import shapes
    >>> bool(conic_residual(shapes.ellipse(40, 3.0, 1.0, angle=0.4)) < 1e-9)
    True
    >>> s = np.linspace(0, 2 * np.pi, 40, endpoint=False)
    >>> round(conic_residual(np.c_[np.cos(s), np.sin(s) * (1 + 0.3 * np.cos(3 * s))]), 3) > 0.01
    True
    """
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
    """How far a curve is from the nearest translated ``bend(ellipse, k)``, vertex by vertex.

    Parameters
    ----------
    curve : array_like, shape (n, 2)
        The curve, in correspondence with ``ellipse``.
    ellipse : array_like, shape (n, 2)
        The unbent curve.
    curvatures : array_like
        The bends ``k`` to try first (:func:`rotflow.shapes.bend`); the best is then refined on
        a grid 20 times finer around it.

    Returns
    -------
    residual : float
        Root-mean-square distance after the best translation, over the curve's width, at the best k.
    k : float
        The best k.

    Examples
    --------
    >>> from rotflow import shapes
    >>> e = shapes.ellipse(32)
    >>> r, k = bent_ellipse_residual(shapes.bend(e, 0.3) + 1.0, e)
    >>> bool(r < 1e-9), round(k, 6)
    (True, 0.3)
    """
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
