"""Example shapes built in code, so that no files are needed: ellipses, a bladder-like contour, spheres, bending.

Curves are ``(n, 2)`` counter-clockwise; meshes are ``(points (n, 3), faces (m, 3))`` with faces
counter-clockwise seen from outside.
"""

from __future__ import annotations

import numpy as np

__all__ = ["ellipse", "bladder", "similarity_2d", "bend", "icosphere", "ellipsoid"]


def ellipse(n: int = 64, a: float = 2.0, b: float = 1.0, *, center=(0.0, 0.0), angle: float = 0.0, phase: float = 0.0) -> np.ndarray:
    """``n`` points ``(a cos s, b sin s)``, ``s = phase + 2 pi k / n``, turned by ``angle`` and moved to ``center``.

    Parameters
    ----------
    n : int
    a, b : float
        Semi-axes along x and y before the turn.
    center : array_like, shape (2,)
    angle : float
    phase : float

    Examples
    --------
    >>> ellipse(4).round(12).tolist()
    [[2.0, 0.0], [0.0, 1.0], [-2.0, 0.0], [-0.0, -1.0]]
    """
    s = phase + np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)
    p = np.c_[a * np.cos(s), b * np.sin(s)]
    return similarity_2d(p, angle=angle, translation=center)


def bladder(n: int = 80) -> np.ndarray:
    """An asymmetric (no symmetry hides a wrong correspondence) contour, ``r = 1 + 0.18 cos 2s - 0.08 cos 3s + 0.06 sin s``, x * 1.3.

    Parameters
    ----------
    n : int

    Examples
    --------
    >>> c = bladder(80)
    >>> c.shape
    (80, 2)
    >>> c[0].round(12).tolist()  # s = 0: r = 1 + 0.18 - 0.08 = 1.1, x = 1.3 r
    [1.43, 0.0]
    """
    s = np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)
    r = 1.0 + 0.18 * np.cos(2 * s) - 0.08 * np.cos(3 * s) + 0.06 * np.sin(s)
    return np.c_[1.3 * r * np.cos(s), r * np.sin(s)]


def similarity_2d(points, *, angle: float = 0.0, scale: float = 1.0, translation=(0.0, 0.0)) -> np.ndarray:
    """``scale * R(angle) p + translation``: the transform of Theorem 1.

    Parameters
    ----------
    points : array_like, shape (..., 2)
    angle, scale : float
    translation : array_like, shape (2,)

    Examples
    --------
    >>> import numpy as np
    >>> similarity_2d([[1.0, 0.0]], angle=np.pi / 2, scale=2.0, translation=(1.0, 1.0)).round(12).tolist()
    [[1.0, 3.0]]
    """
    p = np.asarray(points, dtype=np.float64)
    c, s = np.cos(angle), np.sin(angle)
    return scale * p @ np.array([[c, -s], [s, c]]).T + np.asarray(translation, dtype=np.float64)


def bend(points, curvature: float, *, axis: int = 0, up: int = 1) -> np.ndarray:
    """Wrap the line ``up = 0`` onto a circle of radius ``1/curvature`` (centre at ``up = 1/curvature``) without stretching.

    Other points keep their distance along the normals; curvature 0 is the exact identity.

    Parameters
    ----------
    points : array_like, shape (..., d)
    curvature : float
    axis, up : int
        Coordinates along the arc and toward the centre.

    Examples
    --------
    >>> import numpy as np
    >>> p = np.array([[0.0, 0.0], [np.pi / 2, 0.0]])
    >>> bend(p, 1.0).round(12).tolist()  # a quarter of the unit circle
    [[0.0, 0.0], [1.0, 1.0]]
    """
    p = np.array(points, dtype=np.float64)
    x, y = p[..., axis], p[..., up]
    a = curvature * x
    h = 0.5 * a
    out = p.copy()
    out[..., axis] = x * np.sinc(a / np.pi) - y * np.sin(a)
    out[..., up] = y + x * np.sin(h) * np.sinc(h / np.pi) - y * 2.0 * np.sin(h) ** 2
    return out


def icosphere(subdivisions: int = 3) -> tuple[np.ndarray, np.ndarray]:
    """Unit sphere from a subdivided icosahedron: ``10 * 4**k + 2`` vertices, ``20 * 4**k`` triangles.

    Parameters
    ----------
    subdivisions : int
        Times ``k`` each triangle splits into four.

    Examples
    --------
    >>> p, f = icosphere(1)
    >>> p.shape, f.shape
    ((42, 3), (80, 3))
    """
    g = (1.0 + 5.0**0.5) / 2.0
    p = np.array(
        [[-1, g, 0], [1, g, 0], [-1, -g, 0], [1, -g, 0], [0, -1, g], [0, 1, g],
         [0, -1, -g], [0, 1, -g], [g, 0, -1], [g, 0, 1], [-g, 0, -1], [-g, 0, 1]],
        dtype=np.float64,
    )
    f = np.array(
        [[0, 11, 5], [0, 5, 1], [0, 1, 7], [0, 7, 10], [0, 10, 11], [1, 5, 9], [5, 11, 4], [11, 10, 2],
         [10, 7, 6], [7, 1, 8], [3, 9, 4], [3, 4, 2], [3, 2, 6], [3, 6, 8], [3, 8, 9], [4, 9, 5],
         [2, 4, 11], [6, 2, 10], [8, 6, 7], [9, 8, 1]],
        dtype=np.int64,
    )
    p /= np.linalg.norm(p, axis=1, keepdims=True)
    for _ in range(int(subdivisions)):
        edges = np.concatenate([f[:, [0, 1]], f[:, [1, 2]], f[:, [2, 0]]])
        key = np.sort(edges, axis=1)
        uniq, inv = np.unique(key, axis=0, return_inverse=True)
        mid = p[uniq[:, 0]] + p[uniq[:, 1]]
        mid /= np.linalg.norm(mid, axis=1, keepdims=True)
        m = len(f)
        ids = len(p) + inv.reshape(3, m).T  # midpoints of edges (0,1), (1,2), (2,0)
        a, b, c = f[:, 0], f[:, 1], f[:, 2]
        ab, bc, ca = ids[:, 0], ids[:, 1], ids[:, 2]
        f = np.concatenate([np.c_[a, ab, ca], np.c_[b, bc, ab], np.c_[c, ca, bc], np.c_[ab, bc, ca]])
        p = np.concatenate([p, mid])
    return p, f


def ellipsoid(radii=(2.0, 1.0, 0.7), subdivisions: int = 3) -> tuple[np.ndarray, np.ndarray]:
    """The :func:`icosphere` scaled by ``radii`` along x, y, z.

    Parameters
    ----------
    radii : array_like, shape (3,)
    subdivisions : int

    Examples
    --------
    >>> p, f = ellipsoid((2.0, 1.0, 0.5), 1)
    >>> p.shape, f.shape
    ((42, 3), (80, 3))
    >>> p.max(axis=0).round(12).tolist()
    [2.0, 1.0, 0.5]
    """
    p, f = icosphere(subdivisions)
    return p * np.asarray(radii, dtype=np.float64), f
