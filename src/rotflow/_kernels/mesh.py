"""Mesh kernels: vertex normals (vector areas) and tangent frames, fused; numpy references beside them.

Both functions take and return plain arrays; :func:`rotflow.frames.mesh_frames` validates the input
and checks the results (zero-area neighbourhoods, tangents parallel to the normal).
"""

from __future__ import annotations

import numpy as np

from .backend import jit, pick, prange, sized

__all__ = ["mesh_accumulate", "mesh_frames"]


@jit
def _accumulate(p, f, normal, first):  # pragma: no cover - compiled; measured through its results
    # serial over faces: vector areas summed at the corners, first face's next corner per vertex
    m, k = f.shape
    for j in range(m):
        ax = ay = az = 0.0
        for c in range(k):
            a = f[j, c]
            b = f[j, (c + 1) % k]
            ax += p[a, 1] * p[b, 2] - p[a, 2] * p[b, 1]
            ay += p[a, 2] * p[b, 0] - p[a, 0] * p[b, 2]
            az += p[a, 0] * p[b, 1] - p[a, 1] * p[b, 0]
        for c in range(k):
            a = f[j, c]
            normal[a, 0] += 0.5 * ax
            normal[a, 1] += 0.5 * ay
            normal[a, 2] += 0.5 * az
            if first[a] < 0:
                first[a] = f[j, (c + 1) % k]


@sized(0)
def _frames(p, normal, first, tiny, out):  # pragma: no cover - compiled; measured through its results
    n = p.shape[0]
    for i in prange(n):
        nx, ny, nz = normal[i, 0], normal[i, 1], normal[i, 2]
        nn = np.sqrt(nx * nx + ny * ny + nz * nz)
        nx, ny, nz = nx / nn, ny / nn, nz / nn
        j = first[i]
        ex, ey, ez = p[j, 0] - p[i, 0], p[j, 1] - p[i, 1], p[j, 2] - p[i, 2]
        h = ex * nx + ey * ny + ez * nz
        tx, ty, tz = ex - h * nx, ey - h * ny, ez - h * nz
        tn = np.sqrt(tx * tx + ty * ty + tz * tz)
        if tn <= tiny:
            tn = np.nan
        tx, ty, tz = tx / tn, ty / tn, tz / tn
        out[i, 0, 0], out[i, 1, 0], out[i, 2, 0] = tx, ty, tz
        out[i, 0, 1], out[i, 1, 1], out[i, 2, 1] = ny * tz - nz * ty, nz * tx - nx * tz, nx * ty - ny * tx
        out[i, 0, 2], out[i, 1, 2], out[i, 2, 2] = nx, ny, nz


def _accumulate_numba(p: np.ndarray, f: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    p = np.ascontiguousarray(p, dtype=np.float64)
    normal = np.zeros_like(p)
    first = np.full(len(p), -1, dtype=np.int64)
    _accumulate(p, np.ascontiguousarray(f, dtype=np.int64), normal, first)
    return normal, first


def _accumulate_numpy(p: np.ndarray, f: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    p = np.ascontiguousarray(p, dtype=np.float64)
    f = np.ascontiguousarray(f, dtype=np.int64)
    n = len(p)
    corners = p[f]  # (m, k, 3)
    area = 0.5 * np.cross(corners, np.roll(corners, -1, axis=1)).sum(axis=1)  # (m, 3) per face
    idx = f.reshape(-1)
    rep = np.repeat(area, f.shape[1], axis=0)
    normal = np.stack([np.bincount(idx, weights=rep[:, c], minlength=n) for c in range(3)], axis=1)
    nxt = np.roll(f, -1, axis=1).reshape(-1)
    vertices, at = np.unique(idx, return_index=True)  # first occurrence in face order
    first = np.full(n, -1, dtype=np.int64)
    first[vertices] = nxt[at]
    return normal, first


def _frames_numba(p: np.ndarray, normal: np.ndarray, first: np.ndarray, tiny: float) -> np.ndarray:
    p = np.ascontiguousarray(p, dtype=np.float64)
    out = np.empty((len(p), 3, 3))
    _frames(p, np.ascontiguousarray(normal), np.ascontiguousarray(first), float(tiny), out)
    return out


def _frames_numpy(p: np.ndarray, normal: np.ndarray, first: np.ndarray, tiny: float) -> np.ndarray:
    p = np.ascontiguousarray(p, dtype=np.float64)
    with np.errstate(invalid="ignore", divide="ignore"):
        nrm = normal / np.linalg.norm(normal, axis=1, keepdims=True)
        edge = p[first] - p
        tangent = edge - np.einsum("ni,ni->n", edge, nrm)[:, None] * nrm
        length = np.linalg.norm(tangent, axis=1, keepdims=True)
        tangent = tangent / np.where(length <= tiny, np.nan, length)
    return np.stack([tangent, np.cross(nrm, tangent), nrm], axis=-1)


#: ``mesh_accumulate(p, f)``: vector-area sums at the vertices ``(n, 3)`` and each vertex's first
#: neighbour ``(n,)`` (the corner after it in the first face holding it; -1 for a vertex in no face).
mesh_accumulate = pick(_accumulate_numba, _accumulate_numpy, size=lambda p, f: len(p))
#: ``mesh_frames(p, normal, first, tiny)``: frames ``(n, 3, 3)``, columns (tangent, normal x tangent,
#: normal); NaN where a normal is zero or the projected first edge is not longer than ``tiny``.
mesh_frames = pick(_frames_numba, _frames_numpy, size=lambda p, *rest: len(p))
