"""Shape metrics: how well an interpolation keeps shape, size and orientation.

Functions of point sets take leading batch dimensions ``(..., n, d)``. Functions of a flow take the
flow (anything with ``positions(t)`` and ``frames(t)``) and an array of times, and return one value
per time, so that the experiments, the CLI and the tests use the same code.
"""

from __future__ import annotations

import numpy as np

from ._checks import as_faces, as_times
from .fit import fit_affine, fit_similarity
from .tolerances import TOL

__all__ = [
    "fractional_anisotropy",
    "affine_fa",
    "procrustes_residual",
    "polygon_area",
    "mesh_volume",
    "element_orientations",
    "fa_over_time",
    "procrustes_over_time",
    "size_over_time",
    "folds",
    "closest_approach",
    "summarize",
]


def fractional_anisotropy(matrix) -> np.ndarray:
    """Fractional anisotropy of linear maps (paper eq. 15), and its d-dimensional analogue.

    With ``lambda_i`` the singular values of ``M`` (square roots of the eigenvalues of ``M M^T``)::

        fa = sqrt( d / (d - 1) * sum (lambda_i - mean)^2 / sum lambda_i^2 )

    which for d = 3 is exactly eq. (15) and for d = 2 is ``|l1 - l2| / sqrt(l1^2 + l2^2)``. It is 0
    for a similarity (shape kept) and 1 for a map onto a single axis.

    Parameters
    ----------
    matrix : array_like, shape (..., d, d)

    Examples
    --------
    >>> import numpy as np
    >>> float(fractional_anisotropy(2 * np.eye(3)))
    0.0
    >>> float(fractional_anisotropy(np.diag([1.0, 0.0, 0.0])))
    1.0
    """
    m = np.asarray(matrix, dtype=np.float64)
    d = m.shape[-1]
    lam = np.linalg.svd(m, compute_uv=False)
    dev = lam - lam.mean(axis=-1, keepdims=True)
    num = np.sum(dev * dev, axis=-1)
    den = np.sum(lam * lam, axis=-1)
    return np.sqrt(d / (d - 1) * num / den)


def affine_fa(source, target) -> np.ndarray:
    """FA of the linear part of the least-squares affine map from ``source`` to ``target`` (..., n, d)."""
    mat, _ = fit_affine(source, target)
    return fractional_anisotropy(mat)


def procrustes_residual(source, target) -> np.ndarray:
    """How far ``target`` is from a similar copy of ``source``: 0 when similar.

    The RMS residual of the best similarity from source onto target, divided by the RMS distance of
    the target's points from their centroid (so the value is scale free, in [0, 1]).

    Examples
    --------
    >>> import numpy as np
    >>> a = np.random.default_rng(0).normal(size=(10, 2))
    >>> bool(procrustes_residual(a, 2 * a @ [[0.0, 1.0], [-1.0, 0.0]] + 3) < 1e-12)
    True
    """
    a = np.asarray(source, dtype=np.float64)
    b = np.asarray(target, dtype=np.float64)
    sim = fit_similarity(a, b)
    res = sim.apply(a) - b
    b0 = b - b.mean(axis=-2, keepdims=True)
    return np.sqrt(np.sum(res * res, axis=(-2, -1)) / np.sum(b0 * b0, axis=(-2, -1)))


def polygon_area(points) -> np.ndarray:
    """Signed area of closed polygons ``(..., n, 2)`` (shoelace; positive when counter-clockwise).

    Examples
    --------
    >>> float(polygon_area([[0, 0], [2, 0], [2, 1], [0, 1]]))
    2.0
    """
    p = np.asarray(points, dtype=np.float64)
    p = p - p.mean(axis=-2, keepdims=True)  # centring keeps the cross products small
    q = np.roll(p, -1, axis=-2)
    return 0.5 * np.sum(p[..., 0] * q[..., 1] - p[..., 1] * q[..., 0], axis=-1)


def mesh_volume(points, faces) -> np.ndarray:
    """Signed volume enclosed by a closed triangle mesh ``(..., n, 3)`` (divergence theorem).

    Positive when the faces are oriented counter-clockwise seen from outside.

    Examples
    --------
    >>> import numpy as np
    >>> p = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], float)
    >>> f = [[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]]
    >>> round(float(mesh_volume(p, f)), 12)  # the unit corner tetrahedron
    0.166666666667
    """
    p = np.asarray(points, dtype=np.float64)
    f = as_faces("faces", faces, p.shape[-2])
    p = p - p.mean(axis=-2, keepdims=True)
    a, b, c = p[..., f[:, 0], :], p[..., f[:, 1], :], p[..., f[:, 2], :]
    return np.sum(a * np.cross(b, c), axis=(-2, -1)) / 6.0


def element_orientations(points, elements) -> np.ndarray:
    """Orientation of each element: segment direction (k = 2), triangle normal times twice its area
    (k = 3, in 3D) or signed double area (k = 3, in 2D). Shape ``(..., m, d)`` or ``(..., m)``."""
    p = np.asarray(points, dtype=np.float64)
    e = as_faces("elements", elements, p.shape[-2])
    if e.shape[1] == 2:
        return p[..., e[:, 1], :] - p[..., e[:, 0], :]
    u = p[..., e[:, 1], :] - p[..., e[:, 0], :]
    v = p[..., e[:, 2], :] - p[..., e[:, 0], :]
    if p.shape[-1] == 2:
        return u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]
    return np.cross(u, v)


def _times(times) -> np.ndarray:
    t, _ = as_times(times)
    return np.atleast_1d(t)


def fa_over_time(flow, times) -> np.ndarray:
    """FA (eq. 15) of the least-squares affine map from S[0] to S[t], for each time ``(T,)``."""
    t = _times(times)
    s0 = flow.positions(0.0)
    return affine_fa(s0[None], flow.positions(t))


def procrustes_over_time(flow, times) -> np.ndarray:
    """:func:`procrustes_residual` of S[t] against S[0] for each time ``(T,)``: 0 while S[t] is similar."""
    t = _times(times)
    return procrustes_residual(flow.positions(0.0)[None], flow.positions(t))


def size_over_time(flow, times, *, faces=None, closed: bool = True) -> np.ndarray:
    """Enclosed area (2D closed curve) or volume (3D closed mesh, ``faces``) of S[t], ``(T,)``."""
    pts = flow.positions(_times(times))
    if pts.shape[-1] == 2:
        if not closed:
            raise ValueError("size_over_time: an open curve encloses no area")
        return polygon_area(pts)
    if faces is None:
        raise ValueError("size_over_time: a 3D shape needs faces to enclose a volume")
    return mesh_volume(pts, faces)


def folds(flow, times, elements) -> np.ndarray:
    """Which elements fold (flip or collapse) at each sampled time.

    An element's orientation at t (segment direction, triangle normal) is compared with its
    orientation at 0 carried along by the flow's own rotations (the mean over its vertices of
    ``E_t E_0^T``): the element folds at t when the two point into opposite half-spaces or the
    element has collapsed (its length or area, along the carried direction, below
    :attr:`Tolerances.collapse` of its initial one). Comparing against the transported orientation, not
    the raw one, keeps a shape that simply turns by 180 degrees from counting as folded. For 2D
    triangles the sign of the area is compared.

    Parameters
    ----------
    flow : RotationalFlow, StraightFlow or any flow
    times : array_like, shape (T,)
    elements : array_like of int, shape (m, 2) or (m, 3)
        Segments or triangles.

    Returns
    -------
    ndarray of bool, shape (T, m)
    """
    t = _times(times)
    pts = flow.positions(t)
    e = as_faces("elements", elements, pts.shape[-2])
    o0 = element_orientations(flow.positions(0.0), e)
    ot = element_orientations(pts, e)
    if o0.ndim == 1:  # 2D triangles: signed areas
        return (ot * o0) <= TOL.collapse * o0 * o0
    q = flow.frames(t) @ np.swapaxes(flow.frames(0.0), -1, -2)  # (T, n, d, d)
    carried = np.einsum("tmkij,mj->tmi", q[:, e], o0)
    # carried has |o0| per vertex of the element (k of them): cos(angle) * |o_t| / |o0| below the
    # collapse tolerance means flipped (negative) or shrunk to nothing.
    k = e.shape[1]
    size0 = np.einsum("mi,mi->m", o0, o0)
    return np.einsum("tmi,tmi->tm", carried, ot) <= TOL.collapse * k * size0


def closest_approach(flow, times) -> np.ndarray:
    """Smallest distance between two distinct vertices of S[t], for each time ``(T,)``.

    A value near 0 at an interior time, where the end shapes keep their vertices apart, means that
    two vertices collide on their way (the interpolation is not a diffeomorphism there).
    """
    from scipy.spatial import cKDTree

    out = []
    for t in _times(times):  # one k-d tree per time; the query itself is vectorised
        p = flow.positions(float(t))
        d, _ = cKDTree(p).query(p, k=2)
        out.append(d[:, 1].min())
    return np.asarray(out)


def shape_elements(n: int, dim: int, *, faces=None, closed: bool = True):
    """The elements whose folds :func:`summarize` counts: in 2D the segments ``(i, i+1)`` of the
    polyline, closed by ``(n-1, 0)`` unless ``closed=False``; in 3D the triangles, or None for a
    point set."""
    if dim == 2:
        i = np.arange(n)
        segments = np.c_[i, (i + 1) % n]
        return segments if closed else segments[:-1]
    return None if faces is None else as_faces("faces", faces, n)


def summarize(flow, times=None, *, faces=None, closed: bool = True) -> dict:
    """The comparison numbers of one flow, as used by ``rotflow compare`` and the demo.

    Parameters
    ----------
    flow : a flow between two shapes
    times : array_like, shape (T,), optional
        Sampled times; default 41 evenly spaced in [0, 1].
    faces : array_like of int, shape (m, 3), optional
        Triangles of a 3D mesh (for volume and folds). Without faces a 2D shape is a polyline,
        closed unless ``closed=False``.

    Returns
    -------
    dict
        ``max_fa``: max over t of FA(S[0] -> S[t]); ``fa_excess``: ``max_t FA - FA(1)``;
        ``size_dev``: max over t of ``|A(t) - ((1 - t) A0 + t A1)|`` relative to ``(A0 + A1)/2``,
        A the enclosed area (2D, closed) or volume (3D, faces), NaN when there is none;
        ``folds``: number of elements that fold at some t; ``closest``: smallest distance between
        two vertices over t divided by that at the ends (below 1: vertices approach on the way).
    """
    t = np.linspace(0.0, 1.0, 41) if times is None else _times(times)
    pts0 = flow.positions(0.0)
    d = pts0.shape[-1]
    n = pts0.shape[-2]
    fa = fa_over_time(flow, t)
    elements = shape_elements(n, d, faces=faces, closed=closed)
    has_size = closed if d == 2 else faces is not None
    if has_size:
        size = size_over_time(flow, t, faces=faces, closed=closed)
        lin = (1 - t) * size[0] + t * size[-1]
        size_dev = float(np.abs(size - lin).max() / (0.5 * abs(size[0] + size[-1])))
    else:
        size_dev = float("nan")
    n_folds = int(folds(flow, t, elements).any(axis=0).sum()) if elements is not None else 0
    close = closest_approach(flow, t)
    ends = min(close[0], close[-1])
    return {
        "max_fa": float(fa.max()),
        "fa_excess": float(fa.max() - fa[-1]),
        "size_dev": size_dev,
        "folds": n_folds,
        "closest": float(close.min() / ends) if ends > 0 else float("nan"),
    }
