"""Input validation: every check raises ValueError naming the argument, the expected shape and the first offending index."""

from __future__ import annotations

import numpy as np

from ._kernels.logarithm import frame_errors
from .tolerances import TOL

__all__ = [
    "as_points", "as_frames", "frame_array", "check_frames", "as_times", "as_faces", "same_shape",
    "as_point_pair", "first_index",
]


def first_index(mask: np.ndarray) -> tuple[int, ...]:
    """Index of the first True entry of ``mask`` (as a tuple, for messages)."""
    return tuple(int(i) for i in np.unravel_index(int(np.argmax(mask)), mask.shape))


def _fmt_index(idx: tuple[int, ...]) -> str:
    return str(idx[0]) if len(idx) == 1 else str(idx)


def as_points(name: str, value, dim: int | None = None, *, allow_empty: bool = False) -> np.ndarray:
    """Return ``value`` as a float64 array of shape ``(..., d)`` with d in {2, 3}, finite."""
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


def frame_array(name: str, value, batch_shape: tuple[int, ...], dim: int) -> np.ndarray:
    """``value`` as float64 of shape ``batch_shape + (dim, dim)``, a single ``(dim, dim)`` frame
    broadcast to all; only the shape is checked (the values by :func:`check_frames`)."""
    expected = batch_shape + (dim, dim)
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name}: expected a numeric array of shape {expected}") from exc
    if arr.shape == (dim, dim) and arr.shape != expected:
        return np.broadcast_to(arr, expected)
    if arr.shape != expected:
        raise ValueError(f"{name}: expected shape {expected} (frames as columns), got shape {arr.shape}")
    return arr


def as_frames(name: str, value, batch_shape: tuple[int, ...], dim: int, *, project: bool = False) -> np.ndarray:
    """``value`` as float64 frames ``batch_shape + (dim, dim)`` in SO(dim), orthonormal to ``TOL.frame_orthonormal``
    or (``project``) replaced by their nearest rotation; reflections are refused either way."""
    arr = frame_array(name, value, batch_shape, dim)
    err, det = frame_errors(arr.reshape((-1, dim, dim)))
    if project:  # only non-finite entries and reflections are refused; the rest is projected
        err = np.where(np.isfinite(err), 0.0, err)
    check_frames(name, err, det, batch_shape, dim)
    if project:
        from .so3 import nearest_rotation

        return nearest_rotation(arr)
    return np.ascontiguousarray(arr)


def check_frames(name: str, err: np.ndarray, det: np.ndarray, batch_shape: tuple[int, ...], dim: int) -> None:
    """Refuse frames by their flat figures (max ``|E^T E - I|``, NaN if non-finite; det), naming the first bad index:
    non-finite, then reflected, then not orthonormal."""
    if err.size == 0 or (bool((err <= TOL.frame_orthonormal).all()) and bool((det > 0).all())):
        return  # the usual case in two passes (NaN fails both comparisons); the messages below
    for bad, message in (
        (~np.isfinite(err) | ~np.isfinite(det), lambda i: "non-finite entries (NaN or inf) in the frame at index {}"),
        (det <= 0, lambda i: f"frame at index {{}} has determinant {float(det[i]):.3g}; frames must be right-handed rotations (det = +1)"),
        (err > TOL.frame_orthonormal, lambda i: (
            f"frame at index {{}} is not orthonormal (max |E^T E - I| = {float(err[i]):.3g} > {TOL.frame_orthonormal:g}); "
            f"pass project=True to project frames onto SO({dim})")),
    ):
        if bad.any():
            i = int(np.argmax(bad))
            idx = tuple(int(k) for k in np.unravel_index(i, batch_shape)) if batch_shape else (0,)
            raise ValueError(f"{name}: " + message(i).format(_fmt_index(idx)))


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
    if arr.size and (arr.min() < 0 or arr.max() >= n_points):  # two passes, no temporaries; the mask on failure
        idx = first_index((arr < 0) | (arr >= n_points))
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
