"""Shape metrics: how well an interpolation keeps shape, size and orientation.

Functions of point sets take batches ``(..., n, d)``; functions of a flow take the flow and times and
return one value per time. The formulas are in docs/method.md.
"""

from __future__ import annotations

import numpy as np

from ._checks import as_faces, as_times
from .fit import fit_affine, fit_similarity
from .tolerances import TOL

__all__ = ["fractional_anisotropy", "affine_fa", "procrustes_residual", "polygon_area", "mesh_volume", "fa_over_time", "procrustes_over_time", "size_over_time", "folds", "closest_approach", "summarize"]


def fractional_anisotropy(matrix) -> np.ndarray:
    """Fractional anisotropy of linear maps over their singular values (paper eq. 15): 0 similar, 1 onto one axis or zero.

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
    collapsed = den == 0
    return np.where(collapsed, 1.0, np.sqrt(d / (d - 1) * num / np.where(collapsed, 1.0, den)))


def affine_fa(source, target) -> np.ndarray:
    """FA of the least-squares affine map (:func:`rotflow.fit.fit_affine`) from source to target: 0 when similar.

    Parameters
    ----------
    source, target : array_like, shape (..., n, d)

    Examples
    --------
    >>> import numpy as np
    >>> x = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [1.0, 1.0]])
    >>> float(affine_fa(x, 3 * x + 1))
    0.0
    >>> round(float(affine_fa(x, x * [3.0, 1.0])), 12)  # |3 - 1| / sqrt(3^2 + 1^2)
    0.632455532034
    """
    mat, _ = fit_affine(source, target)
    return fractional_anisotropy(mat)


def procrustes_residual(source, target) -> np.ndarray:
    """Residual of the best similarity (:func:`rotflow.fit.fit_similarity`) over the target's spread, in [0, 1] (NaN if it has none).

    Parameters
    ----------
    source, target : array_like, shape (..., n, d)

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
    """Signed area of closed polygons (shoelace), positive when counter-clockwise.

    Parameters
    ----------
    points : array_like, shape (..., n, 2)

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
    """Signed volume ``sum_f a . (b x c) / 6`` of a closed triangle mesh, positive for faces counter-clockwise from outside.

    Parameters
    ----------
    points : array_like, shape (..., n, 3)
    faces : array_like of int, shape (m, 3)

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
    """Orientation of each element: a segment's direction, a 3D triangle's ``u x v``, a 2D triangle's twice signed area."""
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
    """Times as a 1D float array, checked by :func:`rotflow._checks.as_times`."""
    t, _ = as_times(times)
    return np.atleast_1d(t)


def fa_over_time(flow, times) -> np.ndarray:
    """:func:`affine_fa` from S[0] to S[t] for each time.

    Parameters
    ----------
    flow, times : Flow, float or array_like (T,)

    Examples
    --------
    >>> import numpy as np
    >>> from rotflow import RotationalFlow, shapes
    >>> a = shapes.ellipse(16)
    >>> b = shapes.similarity_2d(a, angle=1.0, scale=2.0)
    >>> fa = fa_over_time(RotationalFlow(a, np.eye(2), b, np.eye(2)), [0.0, 0.5, 1.0])
    >>> fa.shape, bool(fa[0] < 1e-12)
    ((3,), True)
    """
    t = _times(times)
    s0 = flow.positions(0.0)
    return affine_fa(s0[None], flow.positions(t))


def procrustes_over_time(flow, times) -> np.ndarray:
    """:func:`procrustes_residual` of S[t] against S[0] for each time.

    Parameters
    ----------
    flow, times : Flow, float or array_like (T,)
        Any flow and the sampled times.

    Examples
    --------
    >>> import numpy as np
    >>> from rotflow import RotationalFlow, shapes, so2
    >>> a = shapes.bladder(20)
    >>> b = shapes.similarity_2d(a, angle=2.0, translation=(3.0, 0.0))
    >>> flow = RotationalFlow(a, np.eye(2), b, so2.matrix_from_angle(2.0))
    >>> bool(procrustes_over_time(flow, np.linspace(0, 1, 5)).max() < 1e-9)
    True
    """
    t = _times(times)
    return procrustes_residual(flow.positions(0.0)[None], flow.positions(t))


def size_over_time(flow, times, *, faces=None, closed: bool = True) -> np.ndarray:
    """Signed enclosed area (2D closed curve) or volume (3D mesh with faces) of S[t] for each time.

    Parameters
    ----------
    flow, times : Flow, float or array_like (T,)
        Any flow and the sampled times.
    faces : array_like of int, shape (m, 3), optional
        Triangles; required in 3D.
    closed : bool
        Whether a 2D curve is closed; an open one raises ValueError.

    Examples
    --------
    >>> import numpy as np
    >>> from rotflow import RotationalFlow
    >>> a = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])  # the unit square
    >>> flow = RotationalFlow(a, np.eye(2), 2 * a, np.eye(2))  # no turn: straight paths
    >>> size_over_time(flow, [0.0, 0.5, 1.0]).round(12).tolist()
    [1.0, 2.25, 4.0]
    """
    pts = flow.positions(_times(times))
    if pts.shape[-1] == 2:
        if not closed:
            raise ValueError("size_over_time: an open curve encloses no area")
        return polygon_area(pts)
    if faces is None:
        raise ValueError("size_over_time: a 3D shape needs faces to enclose a volume")
    return mesh_volume(pts, faces)


def folds(flow, times, elements) -> np.ndarray:
    """Which elements fold at each time: orientation opposite, or below ``TOL.collapse``, of the one at 0 carried by ``E_t E_0^T``.

    Parameters
    ----------
    flow, times : Flow, float or array_like (T,)
    elements : array_like of int, shape (m, 2) or (m, 3)

    Examples
    --------
    >>> import numpy as np
    >>> from rotflow import RotationalFlow, StraightFlow, shapes, so2
    >>> a = shapes.ellipse(8)
    >>> half = so2.matrix_from_angle(np.pi)
    >>> segments = np.c_[np.arange(8), (np.arange(8) + 1) % 8]
    >>> folds(StraightFlow(a, np.eye(2), -a, half), [0.0, 0.5, 1.0], segments).sum(axis=1).tolist()
    [0, 8, 0]
    >>> bool(folds(RotationalFlow(a, np.eye(2), -a, half), [0.0, 0.5, 1.0], segments).any())
    False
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
    k = e.shape[1]
    size0 = np.einsum("mi,mi->m", o0, o0)
    return np.einsum("tmi,tmi->tm", carried, ot) <= TOL.collapse * k * size0


def closest_approach(flow, times) -> np.ndarray:
    """Smallest distance between two distinct vertices of S[t] for each time (near 0 inside: a collision).

    Parameters
    ----------
    flow, times : Flow, float or array_like (T,)

    Examples
    --------
    >>> import numpy as np
    >>> from rotflow import StraightFlow, so2
    >>> a = np.array([[1.0, 0.0], [-1.0, 0.0]])
    >>> flow = StraightFlow(a, np.eye(2), -a, so2.matrix_from_angle(np.pi))
    >>> closest_approach(flow, [0.0, 0.5, 1.0]).tolist()  # the two points meet at the origin
    [2.0, 0.0, 2.0]
    """
    from scipy.spatial import cKDTree

    out = []
    for t in _times(times):  # one k-d tree per time; the query itself is vectorised
        p = flow.positions(float(t))
        d, _ = cKDTree(p).query(p, k=2)
        out.append(d[:, 1].min())
    return np.asarray(out)


def shape_elements(n: int, dim: int, *, faces=None, closed: bool = True):
    """The elements :func:`summarize` checks for folds: 2D segments, 3D faces, None for a 3D point set."""
    if dim == 2:
        i = np.arange(n)
        segments = np.c_[i, (i + 1) % n]
        return segments if closed else segments[:-1]
    return None if faces is None else as_faces("faces", faces, n)


def summarize(flow, times=None, *, faces=None, closed: bool = True) -> dict:
    """The comparison numbers of one flow: ``max_fa``, ``fa_excess``, ``size_dev``, ``folds``, ``closest`` (docs/method.md).

    Parameters
    ----------
    flow : Flow
    times : array_like, shape (T,), optional
        Default 41 evenly spaced in [0, 1].
    faces : array_like of int, shape (m, 3), optional
        Without them a 3D shape is a point set (no volume, no folds).
    closed : bool

    Examples
    --------
    >>> import numpy as np
    >>> from rotflow import RotationalFlow, shapes, so2
    >>> a = shapes.bladder(40)
    >>> b = shapes.similarity_2d(a, angle=2.0, scale=1.5)
    >>> s = summarize(RotationalFlow(a, np.eye(2), b, so2.matrix_from_angle(2.0)))
    >>> sorted(s)
    ['closest', 'fa_excess', 'folds', 'max_fa', 'size_dev']
    >>> bool(s["max_fa"] < 1e-9), s["folds"]
    (True, 0)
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
        scale = 0.5 * (abs(size[0]) + abs(size[-1]))  # not |A0 + A1|: a mirror image has the opposite sign
        size_dev = float(np.abs(size - lin).max() / scale) if scale > 0 else float("nan")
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
