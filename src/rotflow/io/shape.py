"""The in-memory shape every reader returns and every writer takes."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = ["Shape", "ShapeFileError", "integer_faces"]


class ShapeFileError(ValueError):
    """A file that cannot be read or written as a shape; the message names the file."""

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
        Per-vertex arrays read with the shape (for example ``"frames"``, ``(n, d*d)`` row-major).
    path : str or None
        Where it was read from.
    """

    points: np.ndarray
    faces: np.ndarray | None = None
    closed: bool = True
    point_data: dict = field(default_factory=dict)
    path: str | None = None

    @property
    def dim(self) -> int:
        return int(self.points.shape[1])

    @property
    def kind(self) -> str:
        """"mesh", "curve" (2D, no faces) or "points" (3D, no faces)."""
        if self.faces is not None:
            return "mesh"
        return "curve" if self.dim == 2 else "points"

    def frames(self) -> np.ndarray | None:
        """The ``"frames"`` point-data array as ``(n, d, d)`` (columns are basis vectors), if any."""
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
        """A copy with new points (same faces) and optionally new frames as point data."""
        pd = {} if frames is None else {"frames": np.asarray(frames).reshape(len(points), -1)}
        return Shape(np.asarray(points), self.faces, self.closed, pd, None)


def integer_faces(arr, path) -> np.ndarray:
    """Faces as int64; floats are accepted when every value is a whole number."""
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
