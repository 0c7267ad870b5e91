"""Curves and point sets as plain arrays: CSV or whitespace text (x y [z] per line), .npy, .npz.

A ``.npz`` holds ``points`` and optionally ``faces`` (a mesh), ``frames`` ``(n, d, d)`` and ``closed``.
"""

from __future__ import annotations

import numpy as np

from .shape import Shape, ShapeFileError

__all__ = ["read_text", "write_text", "read_npy", "write_npy", "read_npz", "write_npz"]


def _check(points, path) -> np.ndarray:
    p = np.asarray(points)
    if p.ndim != 2 or p.shape[1] not in (2, 3) or len(p) == 0:
        raise ShapeFileError(path, f"expected rows of 2 or 3 coordinates, got an array of shape {p.shape}")
    if not np.issubdtype(p.dtype, np.number):
        raise ShapeFileError(path, "holds non-numeric values")
    return p.astype(np.float64)


def read_text(path) -> Shape:
    """Read ``x y`` or ``x y z`` rows separated by commas or white space; ``#`` starts a comment."""
    with open(path, encoding="utf-8", errors="strict") as fh:
        sample = fh.read(4096)
    delim = "," if "," in sample else None
    try:
        arr = np.loadtxt(path, delimiter=delim, ndmin=2, comments="#")
    except (ValueError, UnicodeDecodeError) as exc:
        # a header line (x,y) is common in CSV: retry once without it
        try:
            arr = np.loadtxt(path, delimiter=delim, ndmin=2, comments="#", skiprows=1)
        except (ValueError, UnicodeDecodeError):
            raise ShapeFileError(path, f"not a table of numbers ({exc})") from exc
    return Shape(_check(arr, path), None, True, {}, str(path))


def write_text(path, shape: Shape) -> None:
    """Write one point per line, comma separated, with 17 significant digits (exact round trip)."""
    if shape.faces is not None:
        raise ShapeFileError(path, "a text table holds curves and point sets, not meshes; use .vtk, .vtp, .ply, ...")
    header = ",".join("xyz"[: shape.dim])
    np.savetxt(path, shape.points, delimiter=",", fmt="%.17g", header=header, comments="")


def read_npy(path) -> Shape:
    try:
        arr = np.load(path, allow_pickle=False)
    except (ValueError, OSError, EOFError) as exc:
        raise ShapeFileError(path, f"not a readable .npy array ({exc})") from exc
    return Shape(_check(arr, path), None, True, {}, str(path))


def write_npy(path, shape: Shape) -> None:
    if shape.faces is not None:
        raise ShapeFileError(path, ".npy holds one array; write meshes as .npz, .vtk, .vtp, ...")
    with open(path, "wb") as fh:
        np.save(fh, shape.points)


def read_npz(path) -> Shape:
    try:
        with np.load(path, allow_pickle=False) as z:
            if "points" not in z:
                raise ShapeFileError(path, f"has no 'points' array (arrays: {sorted(z.files)})")
            points = _check(z["points"], path)
            faces = np.asarray(z["faces"], dtype=np.int64) if "faces" in z else None
            data = {"frames": np.asarray(z["frames"], dtype=np.float64)} if "frames" in z else {}
            closed = bool(z["closed"]) if "closed" in z else True
    except (ValueError, OSError, EOFError, KeyError) as exc:
        if isinstance(exc, ShapeFileError):
            raise
        raise ShapeFileError(path, f"not a readable .npz archive ({exc})") from exc
    return Shape(points, faces, closed, data, str(path))


def write_npz(path, shape: Shape) -> None:
    arrays = {"points": shape.points, "closed": np.bool_(shape.closed)}
    if shape.faces is not None:
        arrays["faces"] = np.asarray(shape.faces)
    fr = shape.frames()
    if fr is not None:
        arrays["frames"] = fr
    with open(path, "wb") as fh:
        np.savez(fh, **arrays)
