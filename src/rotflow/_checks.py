"""Input validation shared by the public functions.

Every check raises :class:`ValueError` naming the argument, the expected shape and the first
offending index, so that a user with a 10^5-vertex mesh learns *where* the input is wrong.
"""

from __future__ import annotations

import numpy as np

from .tolerances import TOL

__all__ = [
    "as_points",
    "as_frames",
    "as_times",
    "as_faces",
    "same_shape",
    "as_point_pair",
    "first_index",
]


def first_index(mask: np.ndarray) -> tuple[int, ...]:
    """Index of the first True entry of ``mask`` (as a tuple, for messages)."""
    return tuple(int(i) for i in np.unravel_index(int(np.argmax(mask)), mask.shape))


def _fmt_index(idx: tuple[int, ...]) -> str:
    return str(idx[0]) if len(idx) == 1 else str(idx)


def as_points(name: str, value, dim: int | None = None, *, allow_empty: bool = False) -> np.ndarray:
    """Return ``value`` as a float64 array of shape ``(..., d)`` with d in {2, 3}, finite.

    Raises
    ------
    ValueError
        If the array is not numeric, has the wrong trailing dimension, is empty or holds NaN/inf.
    """
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name}: expected a numeric array of shape (n, d), got {type(value).__name__}") from exc
    if arr.ndim < 1:
        raise ValueError(f"{name}: expected an array of shape (n, d) with d = 2 or 3, got a scalar")
    d = arr.shape[-1]
    if dim is None and d not in (2, 3):
        raise ValueError(f"{name}: expected shape (n, d) with d = 2 or 3, got shape {arr.shape}")
    if dim is not None and d != dim:
        raise ValueError(f"{name}: expected shape (n, {dim}), got shape {arr.shape}")
    if arr.size == 0 and not allow_empty:
        raise ValueError(f"{name}: expected at least one point, got shape {arr.shape}")
    if not np.isfinite(arr).all():  # one pass; the per-row search only for the message
        idx = first_index(~np.isfinite(arr).all(axis=-1))
        raise ValueError(f"{name}: non-finite coordinates (NaN or inf) at index {_fmt_index(idx)}")
    return arr


def as_frames(name: str, value, batch_shape: tuple[int, ...], dim: int, *, project: bool = False) -> np.ndarray:
    """Return ``value`` as float64 frames of shape ``batch_shape + (dim, dim)`` in SO(dim).

    Frames hold their basis vectors as columns and must be right-handed (det = +1) and orthonormal to
    :attr:`Tolerances.frame_orthonormal`. With ``project=True`` any frame with positive determinant
    is replaced by its nearest rotation (SVD) instead; reflections are refused in both modes, since
    the nearest rotation to a reflection is not a sensible reading of the user's intent.
    """
    expected = batch_shape + (dim, dim)
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name}: expected a numeric array of shape {expected}") from exc
    if arr.shape != expected:
        # A single frame may be given for all vertices.
        if arr.shape == (dim, dim):
            arr = np.broadcast_to(arr, expected)
        else:
            raise ValueError(f"{name}: expected shape {expected} (frames as columns), got shape {arr.shape}")
    bad = ~np.isfinite(arr).all(axis=(-2, -1))
    if bad.any():
        raise ValueError(f"{name}: non-finite entries (NaN or inf) in the frame at index {_fmt_index(first_index(bad))}")
    det = np.linalg.det(arr) if arr.size else np.zeros(batch_shape)
    reflected = det <= 0
    if reflected.any():
        idx = first_index(reflected)
        raise ValueError(
            f"{name}: frame at index {_fmt_index(idx)} has determinant {float(det[idx]):.3g}; frames must be "
            "right-handed rotations (det = +1)"
        )
    if project:
        from .so3 import nearest_rotation

        return nearest_rotation(arr)
    gram = np.swapaxes(arr, -1, -2) @ arr
    err = np.abs(gram - np.eye(dim)).max(axis=(-2, -1))
    off = err > TOL.frame_orthonormal
    if off.any():
        idx = first_index(off)
        raise ValueError(
            f"{name}: frame at index {_fmt_index(idx)} is not orthonormal (max |E^T E - I| = {float(err[idx]):.3g} > "
            f"{TOL.frame_orthonormal:g}); pass project=True to project frames onto SO({dim})"
        )
    return np.ascontiguousarray(arr)


def as_times(t) -> tuple[np.ndarray, bool]:
    """Return times as a float64 array and whether the input was a scalar."""
    arr = np.asarray(t, dtype=np.float64)
    if arr.ndim > 1:
        raise ValueError(f"t: expected a float or an array of shape (T,), got shape {arr.shape}")
    bad = ~np.isfinite(arr)
    if bad.any():
        raise ValueError(f"t: non-finite time at index {_fmt_index(first_index(np.atleast_1d(bad)))}")
    return arr, arr.ndim == 0


def as_faces(name: str, value, n_points: int) -> np.ndarray:
    """Return faces as an int64 array ``(m, k)`` of vertex indices in ``[0, n_points)``."""
    arr = np.asarray(value)
    if arr.ndim != 2 or arr.shape[1] < 2:
        raise ValueError(f"{name}: expected an integer array of shape (m, 3) (or (m, 2) for segments), got shape {arr.shape}")
    if arr.size and not np.issubdtype(arr.dtype, np.integer):
        as_int = arr.astype(np.int64)
        if not np.array_equal(as_int, arr):
            raise ValueError(f"{name}: vertex indices must be integers")
        arr = as_int
    arr = arr.astype(np.int64, copy=False)
    out = (arr < 0) | (arr >= n_points)
    if out.any():
        idx = first_index(out)
        raise ValueError(
            f"{name}: vertex index {int(arr[idx])} at face {idx[0]} is outside [0, {n_points}) for {n_points} points"
        )
    return arr


def as_point_pair(points0, points1, names=("points0", "points1")) -> tuple[np.ndarray, np.ndarray]:
    """Two corresponding point arrays ``(n, d)`` (same d, same n), validated as :func:`as_points`."""
    p0 = as_points(names[0], points0)
    p1 = as_points(names[1], points1, dim=p0.shape[-1])
    same_shape(names[0], p0, names[1], p1)
    if p0.ndim != 2:
        raise ValueError(f"{names[0]}: expected shape (n, d), got {p0.shape}")
    return p0, p1


def same_shape(name0: str, a: np.ndarray, name1: str, b: np.ndarray) -> None:
    """Raise if two point arrays do not correspond one to one."""
    if a.shape != b.shape:
        raise ValueError(
            f"{name0} and {name1} must correspond vertex by vertex: shapes {a.shape} and {b.shape} differ"
        )
