"""Who neighbours whom: edges of meshes, polylines and point sets, as ``(m, 2)`` index arrays.

Edges are undirected, listed once with ``i < j``, sorted.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from ._checks import as_faces, as_points

if TYPE_CHECKING:  # scipy is imported where it is used: ``import rotflow`` does not pay for scipy.sparse
    from scipy import sparse

__all__ = ["mesh_edges"]


def rings_and_edges(cells, n: int, cyclic: bool = False):
    """The CSR one-rings ``(indptr, cols)`` (each vertex and its sorted neighbours) of edges ``(m, 2)``, or of
    polygons ``(m, k)`` with ``cyclic``, in ``[0, n)``, and their sorted unique edges ``i < j``; the
    neighbourhood rotations reuse the rings."""
    from ._kernels.fit import one_rings, upper_edges

    indptr, cols = one_rings(cells, n, cyclic)
    return (indptr, cols), upper_edges(indptr, cols)


def mesh_edges(faces, n_points: int) -> np.ndarray:
    """Undirected edges of a polygon mesh.

    Parameters
    ----------
    faces : array_like of int, shape (m, k)
    n_points : int

    Examples
    --------
    >>> mesh_edges([[0, 1, 2], [0, 2, 3]], 4).tolist()
    [[0, 1], [0, 2], [0, 3], [1, 2], [2, 3]]
    """
    f = as_faces("faces", faces, n_points)
    return rings_and_edges(f, n_points, cyclic=True)[1]


def polyline_edges(n_points: int, closed: bool = False) -> np.ndarray:
    """Edges ``(i, i+1)`` of an ordered polyline, with ``(0, n-1)`` when closed."""
    i = np.arange(n_points - 1)
    a, b = i, i + 1
    if closed and n_points > 2:
        a, b = np.append(a, n_points - 1), np.append(b, 0)
    return rings_and_edges(np.stack([a, b], axis=1), n_points)[1]


def knn_edges(points, k: int = 8) -> np.ndarray:
    """Edges joining each point to its ``k`` nearest neighbours (symmetrised), for point sets."""
    from scipy.spatial import cKDTree

    p = as_points("points", points)
    n = len(p)
    k = int(min(k, n - 1))
    if k < 1:
        return np.zeros((0, 2), dtype=np.int64)
    _, idx = cKDTree(p).query(p, k=k + 1)
    return rings_and_edges(np.stack([np.repeat(np.arange(n), k), idx[:, 1:].reshape(-1)], axis=1), n)[1]


def adjacency(edges, n_points: int, *, self_loops: bool = False) -> sparse.csr_array:
    """Symmetric CSR adjacency matrix of ``edges`` (optionally with each vertex its own neighbour)."""
    from scipy import sparse

    e = np.asarray(edges, dtype=np.int64).reshape(-1, 2)
    rows = np.concatenate([e[:, 0], e[:, 1]])
    cols = np.concatenate([e[:, 1], e[:, 0]])
    if self_loops:
        ar = np.arange(n_points)
        rows, cols = np.concatenate([rows, ar]), np.concatenate([cols, ar])
    data = np.ones(len(rows), dtype=np.float64)
    a = sparse.csr_array((data, (rows, cols)), shape=(n_points, n_points))
    a.sum_duplicates()
    a.data[:] = 1.0
    a.sort_indices()
    return a
