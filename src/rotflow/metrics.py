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
    "shape_elements",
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
        Linear maps, d >= 2 (one FA per trailing ``(d, d)`` matrix).

    Returns
    -------
    ndarray, shape (...)
        Values in [0, 1]. The zero matrix (``sum lambda_i^2 = 0``: the shape collapsed onto one
        point, as a straight line through a half turn of a point-symmetric shape does) gets 1, the
        worst value: nothing of the shape is left.

    Notes
    -----
    ``mean`` is the arithmetic mean of the d singular values. Singular values rather than
    eigenvalues make the value independent of any rotation part: ``fa(R M) = fa(M)``.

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
    """FA of the linear part of the least-squares affine map from ``source`` to ``target``.

    ``fractional_anisotropy(A)`` with ``A`` from :func:`rotflow.fit.fit_affine`, i.e. the ``A``
    minimising ``sum_i |A x_i + b - y_i|^2``. It is 0 when ``target`` is a similar copy of
    ``source`` and grows as the target is stretched unevenly.

    Parameters
    ----------
    source, target : array_like, shape (..., n, d)
        Corresponding points; leading dimensions broadcast. The source should span d dimensions;
        if it does not, the least-norm ``A`` (pseudo-inverse) is used.

    Returns
    -------
    ndarray, shape (...)
        One FA per pair of point sets.

    Raises
    ------
    ValueError
        If the covariances of the points overflow float64.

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
    """How far ``target`` is from a similar copy of ``source``: 0 when similar.

    The RMS residual of the best similarity from source onto target, divided by the RMS distance of
    the target's points from their centroid (so the value is scale free, in [0, 1])::

        residual = sqrt( sum_i |s R a_i + t - b_i|^2 / sum_i |b_i - mean(b)|^2 )

    with ``s, R, t`` from :func:`rotflow.fit.fit_similarity` (least squares, a proper rotation,
    no reflection).

    Parameters
    ----------
    source, target : array_like, shape (..., n, d)
        Corresponding points; leading dimensions broadcast.

    Returns
    -------
    ndarray, shape (...)
        One residual per pair of point sets; NaN when all target points coincide (0/0).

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

    With ``p_i`` the vertices minus their mean (centring keeps the cross products small) and
    ``q_i = p_{(i+1) mod n}``::

        area = 0.5 * sum_i (p_i[0] q_i[1] - p_i[1] q_i[0])

    Parameters
    ----------
    points : array_like, shape (..., n, 2)
        Polygon vertices in order; the last joins the first.

    Returns
    -------
    ndarray, shape (...)
        Signed areas: positive for counter-clockwise vertices, negative for clockwise ones.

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

    Positive when the faces are oriented counter-clockwise seen from outside. With ``a, b, c`` the
    corners of face ``f`` after subtracting the mean of all vertices::

        volume = sum_f a . (b x c) / 6

    Parameters
    ----------
    points : array_like, shape (..., n, 3)
        Vertex positions; leading dimensions (e.g. time) broadcast.
    faces : array_like of int, shape (m, 3)
        Triangles, as indices into the ``n`` vertices.

    Returns
    -------
    ndarray, shape (...)
        Signed volumes. For a mesh that is not closed the value depends on the vertex mean and is
        not a volume.

    Raises
    ------
    ValueError
        If ``faces`` is not an integer ``(m, k)`` array of indices in ``[0, n)``.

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
    """Orientation of each element: segment direction, triangle normal or signed double area.

    For an element ``(i, j)`` (k = 2) the direction ``p_j - p_i``; for a triangle ``(i, j, l)``
    (k = 3) with ``u = p_j - p_i`` and ``v = p_l - p_i``, in 3D ``u x v`` (normal times twice the
    area), in 2D ``u[0] v[1] - u[1] v[0]`` (twice the signed area).

    Parameters
    ----------
    points : array_like, shape (..., n, d)
        Vertex positions, d = 2 or 3; leading dimensions broadcast.
    elements : array_like of int, shape (m, 2) or (m, 3)
        Segments or triangles, as indices into the ``n`` vertices.

    Returns
    -------
    ndarray, shape (..., m, d) or (..., m)
        ``(..., m)`` for 2D triangles, ``(..., m, d)`` otherwise.

    Raises
    ------
    ValueError
        If ``elements`` is not an integer ``(m, k)`` array of indices in ``[0, n)``.

    Examples
    --------
    >>> p = [[0.0, 0.0], [2.0, 0.0], [0.0, 1.0]]
    >>> element_orientations(p, [[0, 1], [1, 2]]).tolist()
    [[2.0, 0.0], [-2.0, 1.0]]
    >>> element_orientations(p, [[0, 1, 2]]).tolist()  # twice the area, counter-clockwise
    [2.0]
    """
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
    """FA (eq. 15) of the least-squares affine map from S[0] to S[t], for each time ``(T,)``.

    ``fa[k] = affine_fa(flow.positions(0.0), flow.positions(times[k]))``: 0 while S[t] is a similar
    copy of S[0].

    Parameters
    ----------
    flow : RotationalFlow, StraightFlow or any flow
        Anything with ``positions(t)`` returning ``(n, d)`` for a float and ``(T, n, d)`` for
        an array of times.
    times : float or array_like, shape (T,)
        Sampled times (a float counts as one time).

    Returns
    -------
    ndarray, shape (T,)

    Raises
    ------
    ValueError
        If ``times`` is not one-dimensional or holds NaN/inf.

    Examples
    --------
    >>> import numpy as np
    >>> from rotflow import RotationalFlow, shapes
    >>> a = shapes.ellipse(16)
    >>> b = shapes.similarity_2d(a, angle=1.0, scale=2.0)
    >>> flow = RotationalFlow(a, np.eye(2), b, np.eye(2))
    >>> fa = fa_over_time(flow, [0.0, 0.5, 1.0])
    >>> fa.shape, bool(fa[0] < 1e-12)
    ((3,), True)
    """
    t = _times(times)
    s0 = flow.positions(0.0)
    return affine_fa(s0[None], flow.positions(t))


def procrustes_over_time(flow, times) -> np.ndarray:
    """:func:`procrustes_residual` of S[t] against S[0] for each time ``(T,)``: 0 while S[t] is similar.

    ``res[k] = procrustes_residual(flow.positions(0.0), flow.positions(times[k]))``.

    Parameters
    ----------
    flow : RotationalFlow, StraightFlow or any flow
        Anything with ``positions(t)`` returning ``(n, d)`` for a float and ``(T, n, d)`` for
        an array of times.
    times : float or array_like, shape (T,)
        Sampled times (a float counts as one time).

    Returns
    -------
    ndarray, shape (T,)

    Raises
    ------
    ValueError
        If ``times`` is not one-dimensional or holds NaN/inf.

    Examples
    --------
    A congruent pair with frames that carry the turn keeps its shape all the way:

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
    """Enclosed area (2D closed curve) or volume (3D closed mesh, ``faces``) of S[t], ``(T,)``.

    :func:`polygon_area` of ``flow.positions(times)`` in 2D, :func:`mesh_volume` with ``faces``
    in 3D.

    Parameters
    ----------
    flow : RotationalFlow, StraightFlow or any flow
        Anything with ``positions(t)`` returning ``(n, d)`` for a float and ``(T, n, d)`` for
        an array of times.
    times : float or array_like, shape (T,)
        Sampled times (a float counts as one time).
    faces : array_like of int, shape (m, 3), optional
        Triangles of a closed 3D mesh; required in 3D, ignored in 2D.
    closed : bool
        Whether a 2D shape is a closed curve; an open one has no area.

    Returns
    -------
    ndarray, shape (T,)
        Signed areas or volumes (positive for counter-clockwise curves and outward-facing meshes).

    Raises
    ------
    ValueError
        For a 2D shape with ``closed=False``, a 3D shape without ``faces``, or bad ``times``.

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
    """Which elements fold (flip or collapse) at each sampled time.

    An element's orientation at t (segment direction, triangle normal) is compared with its
    orientation at 0 carried along by the flow's own rotations (the mean over its vertices of
    ``E_t E_0^T``): the element folds at t when the two point into opposite half-spaces or the
    element has collapsed (its length or area, along the carried direction, below
    :attr:`Tolerances.collapse` of its initial one). Comparing against the transported orientation, not
    the raw one, keeps a shape that simply turns by 180 degrees from counting as folded. For 2D
    triangles the sign of the area is compared.

    Precisely, with ``o_0`` and ``o_t`` the :func:`element_orientations` at 0 and t, ``k`` the
    number of vertices of an element and ``c = sum_v E_t[v] E_0[v]^T o_0`` over its vertices
    ``v`` (``k`` times the mean carried orientation), an element folds at t when::

        c . o_t <= TOL.collapse * k * |o_0|^2            (segments; triangles in 3D)
        o_t * o_0 <= TOL.collapse * o_0^2                 (triangles in 2D)

    Parameters
    ----------
    flow : RotationalFlow, StraightFlow or any flow
        Anything with ``positions(t)`` and ``frames(t)`` (per-vertex frames ``(T, n, d, d)`` for
        an array of times).
    times : float or array_like, shape (T,)
        Sampled times (a float counts as one time).
    elements : array_like of int, shape (m, 2) or (m, 3)
        Segments or triangles.

    Returns
    -------
    ndarray of bool, shape (T, m)
        ``True`` where element ``j`` is folded at ``times[i]``.

    Raises
    ------
    ValueError
        If ``elements`` holds indices outside ``[0, n)`` or ``times`` is bad.

    Examples
    --------
    The straight line between a curve and its half-turned copy passes every point through the
    center, so every segment collapses at t = 1/2; the rotational flow keeps them all:

    >>> import numpy as np
    >>> from rotflow import RotationalFlow, StraightFlow, shapes, so2
    >>> a = shapes.ellipse(8)
    >>> half = so2.matrix_from_angle(np.pi)
    >>> segments = np.c_[np.arange(8), (np.arange(8) + 1) % 8]
    >>> straight = StraightFlow(a, np.eye(2), -a, half)
    >>> folds(straight, [0.0, 0.5, 1.0], segments).sum(axis=1).tolist()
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
    # carried has |o0| per vertex of the element (k of them): cos(angle) * |o_t| / |o0| below the
    # collapse tolerance means flipped (negative) or shrunk to nothing.
    k = e.shape[1]
    size0 = np.einsum("mi,mi->m", o0, o0)
    return np.einsum("tmi,tmi->tm", carried, ot) <= TOL.collapse * k * size0


def closest_approach(flow, times) -> np.ndarray:
    """Smallest distance between two distinct vertices of S[t], for each time ``(T,)``.

    A value near 0 at an interior time, where the end shapes keep their vertices apart, means that
    two vertices collide on their way (the interpolation is not a diffeomorphism there).

    ``closest[k] = min_{i != j} |p_i(t_k) - p_j(t_k)|`` over the vertices of
    ``flow.positions(times[k])`` (a k-d tree nearest-neighbour query). Vertices that coincide give
    0.

    Parameters
    ----------
    flow : RotationalFlow, StraightFlow or any flow
        Anything with ``positions(t)`` returning ``(n, d)`` for a float, n >= 2.
    times : float or array_like, shape (T,)
        Sampled times (a float counts as one time).

    Returns
    -------
    ndarray, shape (T,)

    Raises
    ------
    ValueError
        If ``times`` is not one-dimensional or holds NaN/inf.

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
    """The elements whose folds :func:`summarize` counts (and the collision detector checks).

    Parameters
    ----------
    n : int
        Number of vertices.
    dim : int
        2 or 3.
    faces : array_like of int, shape (m, 3), optional
        3D: the triangles.
    closed : bool
        2D: whether the polyline closes with the segment ``(n-1, 0)``.

    Returns
    -------
    ndarray of int, shape (m, 2) or (m, 3), or None
        2D: the segments ``(i, i+1)``; 3D: the faces (checked against ``n``), None for a point set.

    Examples
    --------
    >>> shape_elements(4, 2).tolist()
    [[0, 1], [1, 2], [2, 3], [3, 0]]
    >>> shape_elements(4, 2, closed=False).tolist()
    [[0, 1], [1, 2], [2, 3]]
    >>> shape_elements(4, 3) is None
    True
    """
    if dim == 2:
        i = np.arange(n)
        segments = np.c_[i, (i + 1) % n]
        return segments if closed else segments[:-1]
    return None if faces is None else as_faces("faces", faces, n)


def summarize(flow, times=None, *, faces=None, closed: bool = True) -> dict:
    """The comparison numbers of one flow, as used by ``rotflow compare`` and the demo.

    Parameters
    ----------
    flow : RotationalFlow, StraightFlow or any flow
        A flow between two shapes: anything with ``positions(t)`` and ``frames(t)``.
    times : array_like, shape (T,), optional
        Sampled times; default 41 evenly spaced in [0, 1]. The formulas below use the first and
        last sampled times as the ends, so the times should run from 0 to 1.
    faces : array_like of int, shape (m, 3), optional
        Triangles of a 3D mesh (for volume and folds). Without faces a 2D shape is a polyline,
        closed unless ``closed=False``, and a 3D shape a point set (no volume, no folds).
    closed : bool
        Whether a 2D polyline is closed (its last vertex joins the first): only a closed one has
        an area, and an open one has no closing segment to fold.

    Returns
    -------
    dict
        With ``t_0..t_{T-1}`` the sampled times, ``FA(t)`` from :func:`fa_over_time` and ``A(t)``
        the enclosed area (2D, closed) or volume (3D, faces) from :func:`size_over_time`:

        ``max_fa``
            ``max_k FA(t_k)``.
        ``fa_excess``
            ``max_k FA(t_k) - FA(t_{T-1})``.
        ``size_dev``
            ``max_k |A(t_k) - ((1 - t_k) A(t_0) + t_k A(t_{T-1}))| / (0.5 (|A(t_0)| + |A(t_{T-1})|))``
            (signed sizes: a mirror image has the opposite sign), NaN when there is no area or
            volume.
        ``folds``
            The number of elements (:func:`shape_elements`: segments in 2D, faces in 3D) that
            :func:`folds` flags at one sampled time or more; 0 for a 3D point set.
        ``closest``
            ``min_k C(t_k) / min(C(t_0), C(t_{T-1}))`` with ``C`` from :func:`closest_approach`
            (below 1: vertices approach on the way); NaN when an end has coinciding vertices.

    Raises
    ------
    ValueError
        If ``times`` is bad or ``faces`` holds indices outside the shape.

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
