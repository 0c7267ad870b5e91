"""Frames from real data: curves, triangle meshes and point sets.

The paper assumes a frame at every sample; users bring curves and meshes. Two ways to get the
relative rotation each vertex needs:

* *geometric frames* from each shape on its own: the tangent-normal frame of a curve
  (:func:`curve_frames`), the tangent-bitangent-normal frame of a mesh (:func:`mesh_frames`);
* *neighbourhood rotations* from the pair (:func:`neighbourhood_rotations`): the best-fit rotation
  of each vertex's neighbourhood from shape 0 to shape 1, used as ``E0 = I``, ``E1 = R``,
  optionally smoothed over the neighbours (:func:`smooth_rotations`).

All frames hold their basis vectors as COLUMNS and are right-handed (det = +1).
"""

from __future__ import annotations

import numpy as np

from . import _kernels, so2
from ._checks import as_point_pair, as_faces, as_frames, as_points
from ._kernels import fit as fit_kernels
from .fit import _degenerate as degenerate_neighbourhood, _kabsch as kabsch
from .neighbours import adjacency
from .tolerances import TOL

__all__ = [
    "validate_frames",
    "curve_frames",
    "mesh_normals",
    "mesh_frames",
    "neighbourhood_rotations",
    "smooth_rotations",
]


def validate_frames(frames, *, project: bool = False, name: str = "frames") -> np.ndarray:
    """Check frames ``(..., d, d)`` are rotations (orthonormal, det +1) or project them by SVD.

    Parameters
    ----------
    frames : array_like, shape (..., d, d)
        Basis vectors as columns.
    project : bool
        Replace each frame by its nearest rotation instead of refusing non-orthonormal ones
        (reflections, det <= 0, are refused either way).
    name : str
        What the error messages call the array.

    Returns
    -------
    ndarray, shape (..., d, d)
        The frames as float64 (projected if ``project``).

    Raises
    ------
    ValueError
        Naming the first offending index.

    Examples
    --------
    >>> import numpy as np
    >>> validate_frames(np.diag([1.0, 1.001]), project=True).round(12).tolist()
    [[1.0, 0.0], [0.0, 1.0]]
    """
    arr = np.asarray(frames, dtype=np.float64)
    if arr.ndim < 2 or arr.shape[-1] != arr.shape[-2] or arr.shape[-1] not in (2, 3):
        raise ValueError(f"{name}: expected shape (n, d, d) with d = 2 or 3, got {arr.shape}")
    return as_frames(name, arr, arr.shape[:-2], arr.shape[-1], project=project)


def _unit(v: np.ndarray, what: str, scale: float) -> np.ndarray:
    n = np.linalg.norm(v, axis=-1)
    bad = n <= TOL.degenerate_length * scale
    if bad.any():
        raise ValueError(f"{what} at vertex {int(np.argmax(bad))}")
    return v / n[..., None]


def _size(p: np.ndarray) -> float:
    return float(np.ptp(p, axis=0).max()) or 1.0


def curve_frames(points, closed: bool = False) -> np.ndarray:
    """Tangent-normal frames of an ordered planar polyline.

    The tangent at a vertex is that of the circle through it and its two neighbours,
    ``|e-| e+/|e+| + |e+| e-/|e-|`` for the edges ``e-`` (in) and ``e+`` (out), which is exact for
    points sampled on a circle however unevenly and second-order accurate elsewhere; at the ends of an
    open curve it is the end edge. The normal is the tangent turned counter-clockwise by 90 degrees.

    Parameters
    ----------
    points : array_like, shape (n, 2)
        Vertices in order, n >= 2 (n >= 3 if closed).
    closed : bool
        Whether the last vertex joins the first.

    Returns
    -------
    ndarray, shape (n, 2, 2)
        Columns ``(tangent, normal)``.

    Raises
    ------
    ValueError
        For repeated consecutive points or a cusp (the curve doubles back on itself).

    Examples
    --------
    >>> import numpy as np
    >>> s = np.linspace(0, 2 * np.pi, 4, endpoint=False)
    >>> f = curve_frames(np.c_[np.cos(s), np.sin(s)], closed=True)
    >>> f[0].round(12).tolist()  # tangent (0, 1), normal (-1, 0) at (1, 0)
    [[0.0, -1.0], [1.0, 0.0]]
    """
    p = as_points("points", points, dim=2)
    if p.ndim != 2:
        raise ValueError(f"points: expected shape (n, 2), got {p.shape}")
    n = len(p)
    if n < (3 if closed else 2):
        raise ValueError(f"points: a {'closed' if closed else 'open'} curve needs at least {3 if closed else 2} points, got {n}")
    scale = _size(p)
    nxt = np.roll(p, -1, axis=0) - p  # edge i -> i+1 (the last wraps)
    if not closed:
        nxt = nxt[:-1]
    lens = np.linalg.norm(nxt, axis=1)
    bad = lens <= TOL.degenerate_length * scale
    if bad.any():
        i = int(np.argmax(bad))
        raise ValueError(f"points: vertices {i} and {(i + 1) % n} coincide; a curve needs distinct consecutive points")
    unit_e = nxt / lens[:, None]
    # Inscribed-angle weights: chord i -> i+1 leans off the tangent by half its arc, so each unit
    # chord is weighted by the other chord's length.
    if closed:
        prev_u, prev_l = np.roll(unit_e, 1, axis=0), np.roll(lens, 1)
        tangent = unit_e * prev_l[:, None] + prev_u * lens[:, None]
    else:
        tangent = np.empty_like(p)
        tangent[0] = unit_e[0]
        tangent[-1] = unit_e[-1]
        tangent[1:-1] = unit_e[1:] * lens[:-1, None] + unit_e[:-1] * lens[1:, None]
    tangent = _unit(tangent, "points: the curve doubles back (cusp)", 1.0)
    return np.stack([tangent, so2.perp(tangent)], axis=-1)


def mesh_normals(points, faces) -> np.ndarray:
    """Area-weighted vertex normals of a polygon mesh (sum of the incident faces' vector areas).

    Parameters
    ----------
    points : array_like, shape (n, 3)
    faces : array_like of int, shape (m, k)
        Polygons, consistently oriented (counter-clockwise seen from outside for outward normals).

    Returns
    -------
    ndarray, shape (n, 3)
        Unit normals.

    Raises
    ------
    ValueError
        For a vertex in no face, or whose incident faces have zero total vector area.

    Examples
    --------
    >>> import numpy as np
    >>> p = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
    >>> n = mesh_normals(p, [[0, 1, 2], [0, 3, 1]])  # two faces folded at edge 0-1: normals +z and +y
    >>> n.round(6).tolist()  # the vertices of the shared edge get the mean direction
    [[0.0, 0.707107, 0.707107], [0.0, 0.707107, 0.707107], [0.0, 0.0, 1.0], [0.0, 1.0, 0.0]]
    """
    p = as_points("points", points, dim=3)
    f = as_faces("faces", faces, len(p))
    normal, _ = _kernels.mesh_accumulate(p, f)
    return _unit(normal, "faces: zero-area neighbourhood (or a vertex in no face)", _size(p) ** 2)


def mesh_frames(points, faces) -> np.ndarray:
    """Tangent-bitangent-normal frames of a polygon mesh, chosen the same way on every shape.

    The normal is the area-weighted vertex normal; the tangent is the edge from the vertex to the
    next corner of the first face (in face order) that contains it, projected onto the tangent plane.
    Two shapes with the same faces therefore pick the tangent along the *same* edge, so their frames
    are comparable, and moving a mesh rigidly moves its frames with it.

    Parameters
    ----------
    points : array_like, shape (n, 3)
    faces : array_like of int, shape (m, k)

    Returns
    -------
    ndarray, shape (n, 3, 3)
        Columns ``(tangent, normal x tangent, normal)``.

    Examples
    --------
    >>> import numpy as np
    >>> p = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    >>> mesh_frames(p, [[0, 1, 2]])[0].round(12).tolist()
    [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]
    """
    p = as_points("points", points, dim=3)
    if p.ndim != 2:
        raise ValueError(f"points: expected shape (n, 3), got {p.shape}")
    f = as_faces("faces", faces, len(p))
    scale = _size(p)
    area, nb = _kernels.mesh_accumulate(p, f)
    if (nb < 0).any():
        raise ValueError(f"faces: vertex {int(np.argmax(nb < 0))} is in no face, so it has no normal")
    bad = np.linalg.norm(area, axis=1) <= TOL.degenerate_length * scale**2
    if bad.any():
        raise ValueError(f"faces: zero-area neighbourhood at vertex {int(np.argmax(bad))}")
    out = _kernels.mesh_frames(p, area, nb, TOL.degenerate_length * scale)
    bad = ~np.isfinite(out).all(axis=(1, 2))
    if bad.any():
        raise ValueError(f"points: the tangent edge is parallel to the normal at vertex {int(np.argmax(bad))}")
    return out


def neighbourhood_rotations(points0, points1, edges, *, smooth: int = 0) -> np.ndarray:
    """Best-fit rotation of each vertex's neighbourhood from shape 0 to shape 1 (Kabsch).

    The neighbourhood of vertex i is i itself and its neighbours along ``edges``; both copies are
    centred on their own centroid, and R_i minimises ``sum_j |R_i a_j - b_j|^2``. Use the result as
    ``frames0 = I``, ``frames1 = R`` of a flow.

    How: one fused pass per vertex (:mod:`rotflow._kernels.fit`) forms the centroids and the
    cross-covariance ``M = sum_j a_j b_j^T``; in 2D the rotation is the closed form
    ``atan2(sum a x b, sum a . b)``, in 3D Horn's unit quaternion, the eigenvector of the largest
    eigenvalue of a symmetric 4 x 4 matrix built from M (always a proper rotation: the SVD solution
    with its reflection corrected). Where that eigenvalue is not well separated (the gap figure
    below :attr:`Tolerances.horn_gap`: points on or near a line, coincident points, a tie under a reflection,
    a covariance that overflows) the vertex is fitted by the SVD of
    :func:`~rotflow.fit.rotation_from_covariance` instead, which also words the errors. The two
    agree to 1e-10 wherever the fit is well posed (about 1e-12 measured; ``tests/test_frames.py``).

    Parameters
    ----------
    points0, points1 : array_like, shape (n, d)
        Corresponding vertices.
    edges : array_like of int, shape (m, 2)
        Neighbour pairs: :func:`~rotflow.neighbours.mesh_edges` (one-ring),
        :func:`~rotflow.neighbours.polyline_edges` or :func:`~rotflow.neighbours.knn_edges`.
    smooth : int
        Iterations of neighbour averaging of the rotations (:func:`smooth_rotations`) over the
        same ``edges``; 0 (the default) leaves the best-fit rotations as they are.

    Returns
    -------
    ndarray, shape (n, d, d)
        Rotations (orthonormal, det +1), each the map of column vectors ``b = R a``.

    Raises
    ------
    ValueError
        In 3D, for a neighbourhood whose points lie on a line (its rotation is not unique); for
        ``smooth`` not a non-negative integer.

    Examples
    --------
    >>> import numpy as np
    >>> from rotflow.neighbours import polyline_edges
    >>> p = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 1.0]])
    >>> r = neighbourhood_rotations(p, p @ np.array([[0.0, -1.0], [1.0, 0.0]]).T, polyline_edges(3))
    >>> r[1].round(12).tolist()
    [[0.0, -1.0], [1.0, 0.0]]
    """
    smooth = _iterations(smooth, "smooth")
    p0, p1 = as_point_pair(points0, points1)
    n = len(p0)
    e = np.asarray(edges, dtype=np.int64).reshape(-1, 2)
    if len(e) and (e.min() < 0 or e.max() >= n):  # not vertex indices: the sparse adjacency says so
        adj = adjacency(edges, n, self_loops=True)
        return rotations_on_rings(p0, p1, (adj.indptr, adj.indices), smooth)
    return rotations_on_rings(p0, p1, fit_kernels.one_rings(e, n), smooth)


def rotations_on_rings(p0: np.ndarray, p1: np.ndarray, rings, smooth: int = 0) -> np.ndarray:
    """:func:`neighbourhood_rotations` of checked point arrays on CSR one-rings ``(indptr, cols)``
    (each vertex's own index and its neighbours', sorted), as :func:`rotflow.neighbours.rings_and_edges`
    builds them: for callers that have the rings already."""
    # Rotations do not depend on the scale: both shapes are scaled by one power of two (exactly) so
    # that their largest coordinate is about 1, and the products the fit sums can neither underflow
    # (coordinates of 1e-300) nor overflow (1e160).
    big = max(float(np.abs(p0).max()), float(np.abs(p1).max()))
    if big > 0:
        shift = -int(np.frexp(big)[1])
        p0, p1 = np.ldexp(p0, shift), np.ldexp(p1, shift)
    n = len(p0)
    indptr, cols = rings
    rot, gap = fit_kernels.neighbourhood_rotations(p0, p1, indptr, cols)
    redo = ~(gap >= TOL.horn_gap)  # also NaN: a zero or non-finite covariance
    if redo.any():
        # The few fits Horn's eigenvector cannot settle to 1e-10 (lines, coincident points, tied
        # reflections, overflow) by the SVD, which refuses them by name or fits them as before.
        idx = np.flatnonzero(redo)
        deg = np.diff(indptr)[idx]
        sub_ptr = np.r_[0, np.cumsum(deg)]
        sub_cols = cols[np.repeat(indptr[idx] - sub_ptr[:-1], deg) + np.arange(sub_ptr[-1])]
        fixed, bad = kabsch(fit_kernels.cross_covariances(p0, p1, sub_ptr, sub_cols), check_rank=True)
        if bad.any():
            raise degenerate_neighbourhood(int(idx[np.argmax(bad)]))
        rot[idx] = fixed
    if not smooth:
        return rot
    from scipy import sparse

    return _smooth(rot, sparse.csr_array((np.ones(len(cols)), cols, indptr), shape=(n, n)), smooth)




def _iterations(value, name: str) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 0:
        raise ValueError(f"{name}: expected a non-negative integer (iterations), got {value!r}")
    return int(value)


def smooth_rotations(rotations, edges, iterations: int = 1) -> np.ndarray:
    """Smooth a field of rotations by repeated averaging over each vertex's neighbours.

    One iteration replaces the rotation of vertex i by the normalised sum of the unit quaternions
    of i and of its neighbours along ``edges``, each neighbour's quaternion first given the sign
    that puts it in the same hemisphere as i's own (``q_j`` and ``-q_j`` are the same rotation).
    Vertex i's own quaternion is in the sum with weight 1 and every other term has a non-negative
    dot product with it, so the sum is never zero. (A neighbour exactly a half turn away, quaternion
    dot product 0, is a tie and is taken with the sign it has.) All vertices are updated together (Jacobi), in
    one sparse product per iteration. A field of one rotation is unchanged; the operation commutes
    with turning every rotation by the same rotation on either side.

    In 2D a turn by ``a`` is the quaternion of the same turn about z, ``(cos a/2, sin a/2)``, and
    is averaged the same way, so a 2D field and its embedding in 3D smooth alike.

    Parameters
    ----------
    rotations : array_like, shape (n, d, d), d = 2 or 3
        Rotations (orthonormal, det +1; columns are the images of the basis vectors, so the frame
        convention of the library: basis vectors as columns, right-handed).
    edges : array_like of int, shape (m, 2)
        Neighbour pairs (:mod:`rotflow.neighbours`).
    iterations : int
        Number of averaging passes; 0 returns a copy.

    Returns
    -------
    ndarray, shape (n, d, d)
        Rotations.

    Examples
    --------
    >>> import numpy as np
    >>> from scipy.spatial.transform import Rotation
    >>> from rotflow.neighbours import polyline_edges
    >>> r = Rotation.from_rotvec([[0, 0, 0.1], [0, 0, 0.2], [0, 0, 0.6]]).as_matrix()
    >>> out = smooth_rotations(r, polyline_edges(3), 1)
    >>> np.round(Rotation.from_matrix(out).as_rotvec()[:, 2], 4).tolist()
    [0.15, 0.2997, 0.4]
    """
    iterations = _iterations(iterations, "iterations")
    arr = np.asarray(rotations, dtype=np.float64)
    if arr.ndim != 3 or arr.shape[1] != arr.shape[2] or arr.shape[1] not in (2, 3):
        raise ValueError(f"rotations: expected shape (n, d, d) with d = 2 or 3, got {arr.shape}")
    r = as_frames("rotations", arr, arr.shape[:1], arr.shape[-1])
    return _smooth(r, adjacency(edges, len(r), self_loops=True), iterations)


def _smooth(r: np.ndarray, adj, iterations: int) -> np.ndarray:
    """:func:`smooth_rotations` on checked rotations with a CSR adjacency that has self loops."""
    if iterations == 0 or len(r) == 0:
        return r.copy()
    if r.shape[-1] == 2:  # a turn by a about z: quaternion (cos a/2, sin a/2), as in 3D
        half = 0.5 * so2.angle_from_matrix(r)
        q = _smooth_quaternions(np.c_[np.cos(half), np.sin(half)], adj, iterations)
        return so2.matrix_from_angle(2.0 * np.arctan2(q[:, 1], q[:, 0]))
    from scipy.spatial.transform import Rotation

    q = _smooth_quaternions(Rotation.from_matrix(r).as_quat(), adj, iterations)
    return Rotation.from_quat(q).as_matrix()


def _smooth_quaternions(q: np.ndarray, adj, iterations: int) -> np.ndarray:
    """Sign-aligned neighbour averaging of unit quaternions ``(n, k)`` (any component order)."""
    from scipy import sparse

    indptr, cols = adj.indptr, adj.indices
    rows = np.repeat(np.arange(adj.shape[0]), np.diff(indptr))
    for _ in range(iterations):
        sign = np.where(np.einsum("ij,ij->i", q[rows], q[cols]) < 0.0, -1.0, 1.0)
        w = sparse.csr_array((sign, cols, indptr), shape=adj.shape)
        q = w @ q
        q = q / np.linalg.norm(q, axis=1, keepdims=True)  # >= 1: q_i . sum >= |q_i|^2 = 1
    return q
