"""The implied boundary of a medial model: the spoke ends, triangulated in lattice order (up ends, down
ends, crest ends, so two corresponding models' boundaries correspond vertex by vertex; docs/medial.md),
and :func:`smooth_boundary`, its Loop subdivision (one linear operator, so correspondence is kept).
"""

from __future__ import annotations

import numpy as np

from .model import MedialModel

__all__ = ["boundary_mesh", "smooth_boundary"]


def _sheet(model: MedialModel) -> np.ndarray:
    a, b = model.grid
    if model.layout == "radial":
        l = np.arange(a)[:, None]
        s = np.arange(b - 1)[None, :]
        l1 = (l + 1) % a
        i00, i01 = model.index(l, s), model.index(l, s + 1)
        i10, i11 = model.index(l1, s), model.index(l1, s + 1)
        t1 = np.stack([i00, i01, i11], -1)
        t2 = np.stack([i00, i11, i10], -1)
    else:
        if a < 2 or b < 2:
            raise ValueError(f"a {a} x {b} lattice has no cells to triangulate")
        r = np.arange(a - 1)[:, None]
        c = np.arange(b - 1)[None, :]
        i00, i01 = model.index(r, c), model.index(r, c + 1)
        i10, i11 = model.index(r + 1, c), model.index(r + 1, c + 1)
        t1 = np.stack([i00, i01, i11], -1)
        t2 = np.stack([i00, i11, i10], -1)
    return np.concatenate([t1.reshape(-1, 3), t2.reshape(-1, 3)])


def boundary_faces(model: MedialModel) -> np.ndarray:
    """Triangles ``(m, 3)`` over :func:`boundary_points`, the same for every model of one structure: two per
    cell on the up sheet, reversed on the down sheet, four per crest edge in the band up end -> crest end ->
    down end; consistently oriented, not necessarily outward (:func:`boundary_mesh` fixes the sign).
    """
    n = model.n_atoms
    up = _sheet(model)
    down = up[:, ::-1] + n
    ring = model.edge_atoms()
    pos = np.full(n, -1)
    pos[model.crest_atoms] = np.arange(len(model.crest_atoms))
    if np.any(pos[ring] < 0):
        raise ValueError("every edge atom needs a crest spoke to close the boundary")
    u0, u1 = ring, np.roll(ring, -1)
    c0, c1 = 2 * n + pos[u0], 2 * n + pos[u1]
    d0, d1 = u0 + n, u1 + n
    band = np.concatenate([
        np.stack([u1, u0, c0], 1), np.stack([u1, c0, c1], 1),
        np.stack([c1, c0, d0], 1), np.stack([c1, d0, d1], 1),
    ])
    return np.concatenate([up, down, band]).astype(np.int64)


def boundary_points(model: MedialModel) -> np.ndarray:
    """The implied boundary's points ``(2 n + m, 3)``: up ends, down ends, crest ends."""
    return np.concatenate([model.up_ends(), model.down_ends(), model.crest_ends()])


def boundary_mesh(model: MedialModel) -> tuple[np.ndarray, np.ndarray]:
    """``(points, faces)`` of the implied boundary, oriented outward (positive volume).

    Parameters
    ----------
    model : MedialModel
        The model whose implied boundary is built.

    Returns
    -------
    points : ndarray, shape (2 n + m, 3)
        :func:`boundary_points`.
    faces : ndarray of int64, shape (k, 3)
        :func:`boundary_faces`, reversed if needed so that
        :func:`rotflow.metrics.mesh_volume` is not negative.

    Raises
    ------
    ValueError
        As :func:`boundary_faces`.

    Examples
    --------
    >>> from rotflow.medial import ellipsoid_model
    >>> from rotflow.metrics import mesh_volume
    >>> p, f = boundary_mesh(ellipsoid_model(3, 5))
    >>> p.shape, f.shape, bool(mesh_volume(p, f) > 0)
    ((42, 3), (80, 3), True)
    """
    from ..metrics import mesh_volume

    pts = boundary_points(model)
    faces = boundary_faces(model)
    if mesh_volume(pts, faces) < 0:
        faces = faces[:, ::-1].copy()
    return pts, faces


def smooth_boundary(model: MedialModel, iterations: int = 2, faces=None) -> tuple[np.ndarray, np.ndarray]:
    """The implied boundary refined by ``iterations`` of Loop subdivision (needs trimesh).

    Pass the ``faces`` of one model's :func:`boundary_mesh` to refine others with the very same
    connectivity (and orientation).

    Parameters
    ----------
    model : MedialModel
        The model whose implied boundary is refined.
    iterations : int
        Loop subdivision steps; each one multiplies the number of triangles by 4.
    faces : array_like of int, shape (k, 3), optional
        Triangles over :func:`boundary_points`; default those of :func:`boundary_mesh` of ``model``.

    Returns
    -------
    points : ndarray, shape (p, 3)
        Refined vertices; the first ``2 n + m`` correspond to :func:`boundary_points`, moved by
        the subdivision's smoothing.
    faces : ndarray of int64, shape (4**iterations * k, 3)

    Raises
    ------
    ImportError
        If trimesh is not installed (``pip install 'rotflow[io]'``).
    ValueError
        As :func:`boundary_faces`, when ``faces`` is not given.

    Examples
    --------
    >>> from rotflow.medial import ellipsoid_model
    >>> v, f = smooth_boundary(ellipsoid_model(3, 5), iterations=1)
    >>> v.shape, f.shape
    ((162, 3), (320, 3))
    """
    from .._optional import require

    remesh = require("trimesh.remesh", "the smooth implied boundary")
    pts = boundary_points(model)
    if faces is None:
        _, faces = boundary_mesh(model)
    v, f = remesh.subdivide_loop(pts, faces, iterations=int(iterations))
    return np.asarray(v), np.asarray(f, dtype=np.int64)
