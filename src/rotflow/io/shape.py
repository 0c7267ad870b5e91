"""The in-memory shape every reader returns and every writer takes."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = ["Shape", "ShapeFileError"]


class ShapeFileError(ValueError):
    """A file that cannot be read or written as a shape (a ValueError); the message ``PATH: PROBLEM`` is one line.

    Parameters
    ----------
    path : str or Path
        The file, as the user named it (kept as :attr:`path`, a str).
    problem : str
        What is wrong with it, collapsed to one line (:attr:`problem`).

    Examples
    --------
    >>> err = ShapeFileError("heart.vtk", "has no points\\n  (empty or truncated file)")
    >>> str(err), err.path
    ('heart.vtk: has no points (empty or truncated file)', 'heart.vtk')
    """

    def __init__(self, path, problem: str):
        self.path = str(path)
        self.problem = " ".join(str(problem).split())  # one line, whatever a library said
        super().__init__(f"{self.path}: {self.problem}")


@dataclass
class Shape:
    """Points in the user's order, with triangles for a mesh.

    Attributes
    ----------
    points : ndarray, shape (n, d)
        Vertices, float64, exactly as stored (never reordered or merged).
    faces : ndarray of int, shape (m, 3), or None
        Triangles of a mesh; None for a curve or a point set.
    closed : bool
        For a 2D curve (no faces): whether the last point joins the first.
    point_data : dict of str -> ndarray (n, ...)
        Per-vertex arrays (``"frames"``: ``(n, d*d)`` row-major, columns the basis vectors).
    path : str or None
        Where it was read from.
    meta : dict
        What the file said about the whole shape (``"gifti"``, ``"freesurfer"``, ``"space"``,
        ``"vtk_legacy"``, ``"encoding"``), for writers of the same format; kept by :meth:`with_points`.

    Examples
    --------
    >>> from rotflow import shapes
    >>> curve = Shape(shapes.ellipse(8))
    >>> curve.kind, curve.dim, curve.closed
    ('curve', 2, True)
    >>> points, faces = shapes.icosphere(0)
    >>> Shape(points, faces).kind, Shape(points).kind
    ('mesh', 'points')
    """

    points: np.ndarray
    faces: np.ndarray | None = None
    closed: bool = True
    point_data: dict = field(default_factory=dict)
    path: str | None = None
    meta: dict = field(default_factory=dict)

    @property
    def dim(self) -> int:
        """The number of coordinates per point: 2 or 3."""
        return int(self.points.shape[1])

    @property
    def kind(self) -> str:
        """"mesh", "curve" (2D, no faces) or "points" (3D, no faces)."""
        if self.faces is not None:
            return "mesh"
        return "curve" if self.dim == 2 else "points"

    def frames(self) -> np.ndarray | None:
        """The ``"frames"`` point data as ``(n, d, d)`` float64 (columns are basis vectors), or None.

        Examples
        --------
        >>> import numpy as np
        >>> s = Shape(np.zeros((2, 2)), point_data={"frames": np.tile(np.eye(2).ravel(), (2, 1))})
        >>> s.frames().shape, Shape(np.zeros((2, 2))).frames()
        ((2, 2, 2), None)
        """
        arr = self.point_data.get("frames")
        if arr is None:
            return None
        d = self.dim
        arr = np.asarray(arr, dtype=np.float64)
        if arr.shape[1:] == (d, d):
            return arr
        if arr.ndim == 2 and arr.shape[1] == d * d:
            return arr.reshape(-1, d, d)
        raise ShapeFileError(self.path, f"point-data array 'frames' has shape {arr.shape}; expected ({len(self.points)}, {d * d})")

    def with_points(self, points, frames=None) -> "Shape":
        """A copy with new ``points``, the same faces, ``closed`` and ``meta``, no path, and ``frames`` as its only point data.

        Parameters
        ----------
        points : array_like, shape (n, d)
            The new points, in the old order.
        frames : array_like, shape (n, d, d), optional
            Their frames.

        Examples
        --------
        >>> import numpy as np
        >>> from rotflow import shapes
        >>> points, faces = shapes.icosphere(0)
        >>> moved = Shape(points, faces, path="sphere.ply").with_points(2 * points, np.tile(np.eye(3), (12, 1, 1)))
        >>> moved.faces is faces, moved.path, moved.point_data["frames"].shape
        (True, None, (12, 9))
        """
        pd = {} if frames is None else {"frames": np.asarray(frames).reshape(len(points), -1)}
        return Shape(np.asarray(points), self.faces, self.closed, pd, None, self.meta)


def integer_faces(arr, path) -> np.ndarray:
    """Faces as int64, floats accepted when whole (some writers store floats), else a ShapeFileError naming ``path``."""
    f = np.asarray(arr)
    if f.dtype.kind in "iu":
        return f.astype(np.int64)
    if f.dtype.kind != "f":
        raise ShapeFileError(path, f"faces must be integers; got dtype {f.dtype}")
    bad = ~np.isfinite(f) | (f != np.round(f))
    if bad.any():
        at = np.unravel_index(int(np.argmax(bad)), f.shape)
        raise ShapeFileError(path, f"faces must be integers; got {f[at]} at face {at[0] if at else 0}")
    # whole numbers beyond int64 stay out of range once clipped: read_shape refuses them as indices
    return np.clip(f, -(2.0**62), 2.0**62).astype(np.int64)
