"""Frames from real data: geometric frames of one curve or mesh, or best-fit neighbourhood rotations of a pair.

Frames hold their basis vectors as columns and are right-handed (det = +1).
"""

from __future__ import annotations

import numpy as np

from . import _kernels, so2
from ._checks import as_point_pair, as_faces, as_frames, as_points
from ._kernels import fit as fit_kernels
from .fit import _degenerate as degenerate_neighbourhood, _kabsch as kabsch, abs_max
from .neighbours import adjacency
from .tolerances import TOL

__all__ = ["validate_frames", "curve_frames", "mesh_frames", "neighbourhood_rotations", "smooth_rotations"]


def validate_frames(frames, *, project: bool = False, name: str = "frames") -> np.ndarray:
    """Check frames ``(..., d, d)`` are rotations (orthonormal, det +1) or project them by SVD.

    Parameters
    ----------
    frames : array_like, shape (..., d, d)
    project : bool
        Replace non-orthonormal frames by their nearest rotation (reflections are refused either way).
    name : str
        What the error messages call the array.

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
    """Tangent-normal frames ``(n, 2, 2)``, columns ``(tangent, normal)``, of an ordered planar polyline.

    The tangent is that of the circle through a vertex and its neighbours (the end edge at open ends);
    the normal is the tangent turned counter-clockwise. Raises ValueError for repeated points or a cusp.

    Parameters
    ----------
    points : array_like, shape (n, 2)
    closed : bool
        Whether the last vertex joins the first.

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
    """Area-weighted vertex normals (n, 3) of a polygon mesh (sum of the incident faces' vector areas; faces counter-clockwise
    from outside give outward normals)."""
    p = as_points("points", points, dim=3)
    f = as_faces("faces", faces, len(p))
    normal, _ = _kernels.mesh_accumulate(p, f)
    return _unit(normal, "faces: zero-area neighbourhood (or a vertex in no face)", _size(p) ** 2)


def mesh_frames(points, faces) -> np.ndarray:
    """Frames ``(n, 3, 3)``, columns ``(tangent, normal x tangent, normal)``, of a polygon mesh.

    The tangent follows the vertex's edge in its first face, so two shapes with the same faces get
    comparable frames.

    Parameters
    ----------
    points : array_like, shape (n, 3)
    faces : array_like of int, shape (m, k)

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
    """Best-fit rotations ``R_i`` (``b = R a``) of each vertex's centred neighbourhood from shape 0 to shape 1.

    Use them as ``frames0 = I``, ``frames1 = R``; the method (Horn, SVD fallback) is in docs/method.md.
    Raises ValueError in 3D for a neighbourhood on a line.

    Parameters
    ----------
    points0, points1 : array_like, shape (n, d)
    edges : array_like of int, shape (m, 2)
        Neighbour pairs (:mod:`rotflow.neighbours`).
    smooth : int
        Iterations of :func:`smooth_rotations` over the same ``edges``.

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
    if len(e) and (e.min() < 0 or e.max() >= n):
        raise ValueError(f"edges: vertex indices must lie in [0, {n})")
    return rotations_on_rings(p0, p1, fit_kernels.one_rings(e, n), smooth)


def rotations_on_rings(p0: np.ndarray, p1: np.ndarray, rings, smooth: int = 0) -> np.ndarray:
    """:func:`neighbourhood_rotations` on CSR one-rings ``(indptr, cols)`` from :func:`rotflow.neighbours.rings_and_edges`;
    both shapes are first scaled by one power of two so the fit's products neither underflow nor overflow."""
    big = max(abs_max(p0), abs_max(p1))
    shift = -int(np.frexp(big)[1]) if big > 0 else 0
    if abs(shift) > 1000:  # the factor itself would not be a normal float: scaled copies
        p0, p1, shift = np.ldexp(p0, shift), np.ldexp(p1, shift), 0
    n = len(p0)
    indptr, cols = rings
    # Horn's fit only where the SVD's rank test would pass too (s2 <= tol s1 gives |cof M|^2 <= 3 tol^2 |M|_F^4)
    rot, gap = fit_kernels.neighbourhood_rotations(p0, p1, indptr, cols, np.ldexp(1.0, shift), 3.0 * TOL.degenerate_singular ** 2)
    redo = ~(gap >= TOL.horn_gap)  # also NaN: a zero or non-finite covariance
    if redo.any():
        # fits Horn cannot settle to 1e-10 go to the SVD, which also words the errors
        idx = np.flatnonzero(redo)
        deg = np.diff(indptr)[idx]
        sub_ptr = np.r_[0, np.cumsum(deg)]
        sub_cols = cols[np.repeat(indptr[idx] - sub_ptr[:-1], deg) + np.arange(sub_ptr[-1])]
        fixed, bad = kabsch(fit_kernels.cross_covariances(np.ldexp(p0, shift), np.ldexp(p1, shift), sub_ptr, sub_cols),
                            check_rank=True)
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
    """Smooth rotations ``(n, d, d)`` by Jacobi averaging of sign-aligned unit quaternions over each vertex's neighbours.

    A constant field is unchanged; a 2D turn is averaged as the same turn about z (docs/method.md).

    Parameters
    ----------
    rotations : array_like, shape (n, d, d)
    edges : array_like of int, shape (m, 2)
    iterations : int
        Averaging passes; 0 returns a copy.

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
