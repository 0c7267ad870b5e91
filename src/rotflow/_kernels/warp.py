"""The warp's grid kernels: screw steps, compositions, evaluations and resampling.

Numba kernels (``prange`` over the first grid axis, no temporaries) and numpy/scipy references take
the same decisions: a point is inside a grid of ``n`` nodes on an axis when its grid coordinate is in
``[-tol, n - 1 + tol]`` (:data:`INSIDE_TOL` for fields, :data:`VOLUME_TOL` voxels for images); the
cell is the one below, clamped to the last, weights trilinear; an axis of one node is constant;
fields map points outside through their far affine, volumes give 0; labels: each label's weight is
the sum of its corners' trilinear weights, the largest wins, the smaller label on a tie.
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage

from .backend import inline, pick, pjit, prange
from .se import coefficients_3d

__all__ = ["INSIDE_TOL", "VOLUME_TOL", "max_speed", "screw_step", "compose", "evaluate", "blend_damped", "damping",
           "resample_linear", "resample_coords", "resample_labels"]

#: Grid units by which a point may lie outside a field grid's first or last node and still be inside.
INSIDE_TOL = 1e-9
#: voxels by which a point may lie outside a volume's first or last voxel centre and still be sampled.
VOLUME_TOL = 1e-6
_CHUNK = 1 << 16  # points per pass of the numpy references


@inline
def _cell(f, n):  # pragma: no cover - compiled
    """Lower node, upper node and weight of the upper one for grid coordinate ``f`` (inside)."""
    if n == 1:
        return 0, 0, 0.0
    i = int(np.floor(f))
    if i < 0:
        i = 0
    if i > n - 2:
        i = n - 2
    w = f - i
    if w < 0.0:
        w = 0.0
    if w > 1.0:
        w = 1.0
    return i, i + 1, w


@inline
def _tri(a, i0, i1, j0, j1, k0, k1, wx, wy, wz, c):  # pragma: no cover - compiled
    """Trilinear value of component ``c`` of ``a (nx, ny, nz, C)``."""
    ux, uy, uz = 1.0 - wx, 1.0 - wy, 1.0 - wz
    a00 = a[i0, j0, k0, c] * uz + a[i0, j0, k1, c] * wz
    a01 = a[i0, j1, k0, c] * uz + a[i0, j1, k1, c] * wz
    a10 = a[i1, j0, k0, c] * uz + a[i1, j0, k1, c] * wz
    a11 = a[i1, j1, k0, c] * uz + a[i1, j1, k1, c] * wz
    return (a00 * uy + a01 * wy) * ux + (a10 * uy + a11 * wy) * wx


@inline
def _disp(px, py, pz, origin, spacing, values, far):  # pragma: no cover - compiled
    """``phi(p) - p`` of a field grid at one point."""
    nx, ny, nz = values.shape[0], values.shape[1], values.shape[2]
    fx = (px - origin[0]) / spacing[0]
    fy = (py - origin[1]) / spacing[1]
    fz = (pz - origin[2]) / spacing[2]
    tol = 1e-9
    if (fx >= -tol and fx <= nx - 1 + tol and fy >= -tol and fy <= ny - 1 + tol
            and fz >= -tol and fz <= nz - 1 + tol):
        i0, i1, wx = _cell(fx, nx)
        j0, j1, wy = _cell(fy, ny)
        k0, k1, wz = _cell(fz, nz)
        return (_tri(values, i0, i1, j0, j1, k0, k1, wx, wy, wz, 0),
                _tri(values, i0, i1, j0, j1, k0, k1, wx, wy, wz, 1),
                _tri(values, i0, i1, j0, j1, k0, k1, wx, wy, wz, 2))
    return ((far[0, 0] - 1.0) * px + far[0, 1] * py + far[0, 2] * pz + far[0, 3],
            far[1, 0] * px + (far[1, 1] - 1.0) * py + far[1, 2] * pz + far[1, 3],
            far[2, 0] * px + far[2, 1] * py + (far[2, 2] - 1.0) * pz + far[2, 3])


@inline
def _backward(i, j, k, m, minv, origin, spacing, values, far):  # pragma: no cover - compiled
    """Voxel coordinates of ``field(world(voxel))``: where output voxel ``(i, j, k)`` reads the volume."""
    yx = m[0, 0] * i + m[0, 1] * j + m[0, 2] * k + m[0, 3]
    yy = m[1, 0] * i + m[1, 1] * j + m[1, 2] * k + m[1, 3]
    yz = m[2, 0] * i + m[2, 1] * j + m[2, 2] * k + m[2, 3]
    dx, dy, dz = _disp(yx, yy, yz, origin, spacing, values, far)
    px, py, pz = yx + dx, yy + dy, yz + dz
    return (minv[0, 0] * px + minv[0, 1] * py + minv[0, 2] * pz + minv[0, 3],
            minv[1, 0] * px + minv[1, 1] * py + minv[1, 2] * pz + minv[1, 3],
            minv[2, 0] * px + minv[2, 1] * py + minv[2, 2] * pz + minv[2, 3])


@inline
def _inside(f, n):  # pragma: no cover - compiled
    return f >= -1e-6 and f <= n - 1 + 1e-6


@pjit
def _max_speed(origin, spacing, twists):  # pragma: no cover - compiled
    nx, ny, nz = twists.shape[0], twists.shape[1], twists.shape[2]
    best = np.zeros(nx)
    for i in prange(nx):
        b = 0.0
        x = origin[0] + i * spacing[0]
        for j in range(ny):
            y = origin[1] + j * spacing[1]
            for k in range(nz):
                z = origin[2] + k * spacing[2]
                w = twists[i, j, k]
                ux = w[1] * z - w[2] * y + w[3]
                uy = w[2] * x - w[0] * z + w[4]
                uz = w[0] * y - w[1] * x + w[5]
                s = ux * ux + uy * uy + uz * uz
                if not s <= b:  # NaN propagates
                    b = s
        best[i] = b
    return np.sqrt(best.max())


@pjit
def _screw_step(origin, spacing, twists, h, out):  # pragma: no cover - compiled
    nx, ny, nz = twists.shape[0], twists.shape[1], twists.shape[2]
    for i in prange(nx):
        x = origin[0] + i * spacing[0]
        for j in range(ny):
            y = origin[1] + j * spacing[1]
            for k in range(nz):
                z = origin[2] + k * spacing[2]
                wx, wy, wz = h * twists[i, j, k, 0], h * twists[i, j, k, 1], h * twists[i, j, k, 2]
                vx, vy, vz = h * twists[i, j, k, 3], h * twists[i, j, k, 4], h * twists[i, j, k, 5]
                t2 = wx * wx + wy * wy + wz * wz
                t = np.sqrt(t2)
                if t < 1e-4:
                    a, b, c = 1.0 - t2 / 6.0, 0.5 - t2 / 24.0, 1.0 / 6.0 - t2 / 120.0
                else:
                    a = np.sin(t) / t
                    s = np.sin(0.5 * t) / (0.5 * t)
                    b = 0.5 * s * s
                    c = (t - np.sin(t)) / (t2 * t)
                    # d = A (w x y) + B w x (w x y) + v + B (w x v) + C w x (w x v)
                kx, ky, kz = wy * z - wz * y, wz * x - wx * z, wx * y - wy * x
                qx, qy, qz = wy * kz - wz * ky, wz * kx - wx * kz, wx * ky - wy * kx
                lx, ly, lz = wy * vz - wz * vy, wz * vx - wx * vz, wx * vy - wy * vx
                rx, ry, rz = wy * lz - wz * ly, wz * lx - wx * lz, wx * ly - wy * lx
                out[i, j, k, 0] = a * kx + b * qx + vx + b * lx + c * rx
                out[i, j, k, 1] = a * ky + b * qy + vy + b * ly + c * ry
                out[i, j, k, 2] = a * kz + b * qz + vz + b * lz + c * rz


@pjit
def _compose(oo, os_, ov, of, io, is_, iv, out):  # pragma: no cover - compiled
    nx, ny, nz = iv.shape[0], iv.shape[1], iv.shape[2]
    for i in prange(nx):
        x = io[0] + i * is_[0]
        for j in range(ny):
            y = io[1] + j * is_[1]
            for k in range(nz):
                z = io[2] + k * is_[2]
                dx, dy, dz = iv[i, j, k, 0], iv[i, j, k, 1], iv[i, j, k, 2]
                ex, ey, ez = _disp(x + dx, y + dy, z + dz, oo, os_, ov, of)
                out[i, j, k, 0] = dx + ex
                out[i, j, k, 1] = dy + ey
                out[i, j, k, 2] = dz + ez


@pjit
def _evaluate(origin, spacing, values, far, points, out):  # pragma: no cover - compiled
    for n in prange(points.shape[0]):
        px, py, pz = points[n, 0], points[n, 1], points[n, 2]
        dx, dy, dz = _disp(px, py, pz, origin, spacing, values, far)
        out[n, 0], out[n, 1], out[n, 2] = px + dx, py + dy, pz + dz


@pjit
def _blend_damped(dist, idx, dev, shift, r0, r1, out):  # pragma: no cover - compiled
    m, kk = dist.shape
    for n in prange(m):
        r = dist[n, kk - 1]
        total = 0.0
        acc = np.zeros(6)
        flat = True
        for q in range(kk - 1):
            s = dist[n, q] / r if r > 0.0 else 1.0
            if s < 1.0:
                flat = False
        for q in range(kk - 1):
            if flat:
                w = 1.0
            else:
                s = dist[n, q] / r if r > 0.0 else 1.0
                w = 1.0 - s * s
                w = w * w if s < 1.0 else 0.0
            total += w
            x = (dist[n, q] - r0) / r1 if r1 > 0.0 else (1.0 if dist[n, q] > r0 else 0.0)
            x = min(max(x, 0.0), 1.0)
            lam = 1.0 - x * x * (3.0 - 2.0 * x)
            j = idx[n, q]
            for c in range(3):
                acc[c] += w * lam * dev[j, c]
                acc[3 + c] += w * (lam * dev[j, 3 + c] + (1.0 - lam) * shift[j, c])
        for c in range(6):
            out[n, c] = acc[c] / total


@pjit
def _resample_linear(volume, m, minv, origin, spacing, values, far, out):  # pragma: no cover - compiled
    X, Y, Z = out.shape
    vx, vy, vz = volume.shape
    for i in prange(X):
        for j in range(Y):
            for k in range(Z):
                cx, cy, cz = _backward(i, j, k, m, minv, origin, spacing, values, far)
                if _inside(cx, vx) and _inside(cy, vy) and _inside(cz, vz):
                    i0, i1, wx = _cell(cx, vx)
                    j0, j1, wy = _cell(cy, vy)
                    k0, k1, wz = _cell(cz, vz)
                    ux, uy, uz = 1.0 - wx, 1.0 - wy, 1.0 - wz
                    a00 = volume[i0, j0, k0] * uz + volume[i0, j0, k1] * wz
                    a01 = volume[i0, j1, k0] * uz + volume[i0, j1, k1] * wz
                    a10 = volume[i1, j0, k0] * uz + volume[i1, j0, k1] * wz
                    a11 = volume[i1, j1, k0] * uz + volume[i1, j1, k1] * wz
                    out[i, j, k] = (a00 * uy + a01 * wy) * ux + (a10 * uy + a11 * wy) * wx
                else:
                    out[i, j, k] = 0


@pjit
def _resample_coords(m, minv, origin, spacing, values, far, i0, out):  # pragma: no cover - compiled
    X, Y, Z = out.shape[1], out.shape[2], out.shape[3]
    for i in prange(X):
        for j in range(Y):
            for k in range(Z):
                cx, cy, cz = _backward(i0 + i, j, k, m, minv, origin, spacing, values, far)
                out[0, i, j, k], out[1, i, j, k], out[2, i, j, k] = cx, cy, cz


@pjit
def _resample_labels(volume, m, minv, origin, spacing, values, far, out):  # pragma: no cover - compiled
    X, Y, Z = out.shape
    vx, vy, vz = volume.shape
    for i in prange(X):
        lab = np.empty(8, dtype=volume.dtype)
        wt = np.empty(8)
        for j in range(Y):
            for k in range(Z):
                cx, cy, cz = _backward(i, j, k, m, minv, origin, spacing, values, far)
                if not (_inside(cx, vx) and _inside(cy, vy) and _inside(cz, vz)):
                    out[i, j, k] = 0
                    continue
                i0, i1, wx = _cell(cx, vx)
                j0, j1, wy = _cell(cy, vy)
                k0, k1, wz = _cell(cz, vz)
                n = 0
                for a in range(2):
                    ia = i1 if a else i0
                    fa = wx if a else 1.0 - wx
                    for b in range(2):
                        jb = j1 if b else j0
                        fb = wy if b else 1.0 - wy
                        for c in range(2):
                            kc = k1 if c else k0
                            fc = wz if c else 1.0 - wz
                            lab[n] = volume[ia, jb, kc]
                            wt[n] = fa * fb * fc
                            n += 1
                same = True
                for p in range(1, 8):
                    if lab[p] != lab[0]:
                        same = False
                        break
                if same:  # the common case: one label around the point
                    out[i, j, k] = lab[0]
                    continue
                best_l = lab[0]
                best_w = -1.0
                for p in range(8):
                    total = 0.0
                    for q in range(8):
                        if lab[q] == lab[p]:
                            total += wt[q]
                    if total > best_w or (total == best_w and lab[p] < best_l):
                        best_w, best_l = total, lab[p]
                out[i, j, k] = best_l


def _cells(f, n):
    """Vectorised :func:`_cell`: lower index, upper index, upper weight (f inside)."""
    if n == 1:
        z = np.zeros(f.shape, dtype=np.intp)
        return z, z, np.zeros(f.shape)
    i = np.clip(np.floor(f), 0, n - 2).astype(np.intp)
    return i, i + 1, np.clip(f - i, 0.0, 1.0)


def _trilinear_ref(a, f):
    """Trilinear values of ``a (nx, ny, nz, ...)`` at grid coordinates ``f (m, 3)`` (all inside)."""
    (i0, i1, wx), (j0, j1, wy), (k0, k1, wz) = (_cells(f[:, c], a.shape[c]) for c in range(3))
    ex = (slice(None),) + (None,) * (a.ndim - 3)
    wx, wy, wz = wx[ex], wy[ex], wz[ex]
    a00 = a[i0, j0, k0] * (1 - wz) + a[i0, j0, k1] * wz
    a01 = a[i0, j1, k0] * (1 - wz) + a[i0, j1, k1] * wz
    a10 = a[i1, j0, k0] * (1 - wz) + a[i1, j0, k1] * wz
    a11 = a[i1, j1, k0] * (1 - wz) + a[i1, j1, k1] * wz
    return (a00 * (1 - wy) + a01 * wy) * (1 - wx) + (a10 * (1 - wy) + a11 * wy) * wx


def _inside_ref(f, shape, tol):
    return np.all((f >= -tol) & (f <= np.asarray(shape[:3]) - 1 + tol), axis=1)


def _disp_ref(p, origin, spacing, values, far):
    f = (p - origin) / spacing
    inside = _inside_ref(f, values.shape, INSIDE_TOL)
    d = p @ (far[:3, :3] - np.eye(3)).T + far[:3, 3]
    d[inside] = _trilinear_ref(values, f[inside])
    return d


def _nodes_ref(origin, spacing, shape, i):
    """World points of the nodes of slab ``i`` of a grid, shape (ny * nz, 3)."""
    j, k = np.meshgrid(np.arange(shape[1]), np.arange(shape[2]), indexing="ij")
    idx = np.stack([np.full(j.shape, i), j, k], axis=-1).reshape(-1, 3)
    return origin + idx * spacing


def _screw_ref(y, tw, h):
    w, v = h * tw[:, :3], h * tw[:, 3:]
    a, b, c, _ = coefficients_3d(np.linalg.norm(w, axis=1))
    k = np.cross(w, y)
    ell = np.cross(w, v)
    return a[:, None] * k + b[:, None] * np.cross(w, k) + v + b[:, None] * ell + c[:, None] * np.cross(w, ell)


def _backward_ref(points_vox, m, minv, origin, spacing, values, far):
    y = points_vox @ m[:3, :3].T + m[:3, 3]
    p = y + _disp_ref(y, origin, spacing, values, far)
    return p @ minv[:3, :3].T + minv[:3, 3]


def _voxels_ref(shape, i):
    j, k = np.meshgrid(np.arange(shape[1]), np.arange(shape[2]), indexing="ij")
    return np.stack([np.full(j.shape, i), j, k], axis=-1).reshape(-1, 3).astype(np.float64)


def _labels_ref(volume, c):
    (i0, i1, wx), (j0, j1, wy), (k0, k1, wz) = (_cells(c[:, a], volume.shape[a]) for a in range(3))
    labs, wts = [], []
    for ia, fa in ((i0, 1 - wx), (i1, wx)):
        for jb, fb in ((j0, 1 - wy), (j1, wy)):
            for kc, fc in ((k0, 1 - wz), (k1, wz)):
                labs.append(volume[ia, jb, kc])
                wts.append(fa * fb * fc)
    lab, wt = np.stack(labs, axis=1), np.stack(wts, axis=1)
    same = (lab[:, :, None] == lab[:, None, :]).astype(np.float64)
    total = np.einsum("mpq,mq->mp", same, wt)  # each corner's label weight
    best = total.max(axis=1, keepdims=True)
    wide = lab.astype(np.int64)
    cand = np.where(total == best, wide, np.iinfo(np.int64).max)
    return cand.min(axis=1).astype(volume.dtype)


def _max_speed_numba(origin, spacing, twists):
    return float(_max_speed(origin, spacing, twists))


def _max_speed_numpy(origin, spacing, twists):
    best = 0.0
    for i in range(twists.shape[0]):
        y = _nodes_ref(origin, spacing, twists.shape, i)
        tw = twists[i].reshape(-1, 6)
        u = np.cross(tw[:, :3], y) + tw[:, 3:]
        best = max(best, float(np.sqrt(np.max(np.einsum("ij,ij->i", u, u), initial=0.0))))
        if not np.isfinite(best):
            return float("nan")
    return best


def _screw_step_numba(origin, spacing, twists, h, out):
    _screw_step(origin, spacing, twists, float(h), out)
    return out


def _screw_step_numpy(origin, spacing, twists, h, out):
    for i in range(twists.shape[0]):
        y = _nodes_ref(origin, spacing, twists.shape, i)
        out[i] = _screw_ref(y, twists[i].reshape(-1, 6), float(h)).reshape(out.shape[1:])
    return out


def _compose_numba(oo, os_, ov, of, io, is_, iv, out):
    _compose(oo, os_, ov, of, io, is_, iv, out)
    return out


def _compose_numpy(oo, os_, ov, of, io, is_, iv, out):
    for i in range(iv.shape[0]):
        y = _nodes_ref(io, is_, iv.shape, i)
        d = iv[i].reshape(-1, 3)
        out[i] = (d + _disp_ref(y + d, oo, os_, ov, of)).reshape(out.shape[1:])
    return out


def _evaluate_numba(origin, spacing, values, far, points, out):
    _evaluate(origin, spacing, values, far, points, out)
    return out


def _evaluate_numpy(origin, spacing, values, far, points, out):
    for s in range(0, len(points), _CHUNK):
        p = points[s : s + _CHUNK]
        out[s : s + _CHUNK] = p + _disp_ref(p, origin, spacing, values, far)
    return out


def damping(dist, r0, r1):
    """The lever arms' factor ``lambda(d)``: 1 within ``r0``, a smoothstep down to 0 at ``r0 + r1``."""
    if r1 > 0:
        x = np.clip((dist - r0) / r1, 0.0, 1.0)
    else:
        x = (dist > r0).astype(np.float64)
    return 1.0 - x * x * (3.0 - 2.0 * x)


def _blend_damped_numba(dist, idx, dev, shift, r0, r1, out):
    _blend_damped(dist, idx, dev, shift, float(r0), float(r1), out)
    return out


def _blend_damped_numpy(dist, idx, dev, shift, r0, r1, out):
    r = dist[:, -1:]
    dk = dist[:, :-1]
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.where(r > 0, dk / np.where(r > 0, r, 1.0), 1.0)
    w = np.where(s < 1.0, (1.0 - s * s) ** 2, 0.0)
    flat = ~(w.sum(axis=1) > 0)
    w[flat] = 1.0
    total = w.sum(axis=1)
    lam = damping(dk, float(r0), float(r1))
    ii = idx[:, :-1]
    out[:, :3] = np.einsum("mk,mkc->mc", w * lam, dev[ii, :3])
    out[:, 3:] = np.einsum("mk,mkc->mc", w * lam, dev[ii, 3:]) + np.einsum("mk,mkc->mc", w * (1.0 - lam), shift[ii])
    out /= total[:, None]
    return out


def _resample_linear_numba(volume, m, minv, origin, spacing, values, far, out):
    _resample_linear(volume, m, minv, origin, spacing, values, far, out)
    return out


def _resample_linear_numpy(volume, m, minv, origin, spacing, values, far, out):
    for i in range(out.shape[0]):
        c = _backward_ref(_voxels_ref(out.shape, i), m, minv, origin, spacing, values, far)
        inside = _inside_ref(c, volume.shape, VOLUME_TOL)
        c = np.clip(c, 0, np.asarray(volume.shape) - 1)
        vals = ndimage.map_coordinates(volume, c.T, order=1, mode="nearest", output=out.dtype)
        out[i] = np.where(inside, vals, 0).reshape(out.shape[1:])
    return out


def _resample_coords_numba(m, minv, origin, spacing, values, far, i0, out):
    _resample_coords(m, minv, origin, spacing, values, far, int(i0), out)
    return out


def _resample_coords_numpy(m, minv, origin, spacing, values, far, i0, out):
    for i in range(out.shape[1]):
        c = _backward_ref(_voxels_ref(out.shape[1:], i0 + i), m, minv, origin, spacing, values, far)
        out[:, i] = c.T.reshape((3,) + out.shape[2:])
    return out


def _resample_labels_numba(volume, m, minv, origin, spacing, values, far, out):
    _resample_labels(volume, m, minv, origin, spacing, values, far, out)
    return out


def _resample_labels_numpy(volume, m, minv, origin, spacing, values, far, out):
    for i in range(out.shape[0]):
        c = _backward_ref(_voxels_ref(out.shape, i), m, minv, origin, spacing, values, far)
        inside = _inside_ref(c, volume.shape, VOLUME_TOL)
        res = np.zeros(len(c), dtype=volume.dtype)
        if inside.any():
            res[inside] = _labels_ref(volume, c[inside])
        out[i] = res.reshape(out.shape[1:])
    return out


#: ``max_speed(origin, spacing, twists)``: the largest ``|omega x y + v|`` over the nodes of a twist grid.
max_speed = pick(_max_speed_numba, _max_speed_numpy)
#: ``screw_step(origin, spacing, twists, h, out)``: ``out[i, j, k] = exp(h xi) y - y`` per node ``y``, twist ``xi``.
screw_step = pick(_screw_step_numba, _screw_step_numpy)
#: ``compose(oo, os_, ov, of, io, is_, iv, out)``: ``out = d_inner + d_outer(y + d_inner)`` on the inner nodes ``y``.
compose = pick(_compose_numba, _compose_numpy)
#: ``evaluate(origin, spacing, values, far, points, out)``: ``out = phi(points)`` of a field grid (points (m, 3)).
evaluate = pick(_evaluate_numba, _evaluate_numpy)
#: ``blend_damped(dist, idx, dev, shift, r0, r1, out)``: weighted twist deviations with damped lever arms
#: over the first k of the ``k + 1`` nearest centres: per centre j, ``lambda_j (domega_j, dv_j) + (1 -
#: lambda_j) (0, shift_j)`` (``dev`` its twist minus the far twist, ``shift_j`` that deviation's velocity at
#: the centre, ``lambda_j = damping(d_j, r0, r1)``), weighted ``W = (1 - (d / d_{k+1})^2)^2``
#: (equal weights when every W is 0).
blend_damped = pick(_blend_damped_numba, _blend_damped_numpy)
#: ``resample_linear(volume, m, minv, origin, spacing, values, far, out)``: backward mapping and trilinear
#: sampling of ``volume`` into ``out`` (0 outside).
resample_linear = pick(_resample_linear_numba, _resample_linear_numpy)
#: ``resample_coords(m, minv, origin, spacing, values, far, i0, out)``: voxel coordinates ``out (3, x, Y, Z)``
#: where output slab ``i0 ..`` reads the volume.
resample_coords = pick(_resample_coords_numba, _resample_coords_numpy)
#: ``resample_labels(volume, m, minv, origin, spacing, values, far, out)``: label-preserving backward
#: resampling (see the module) of ``volume`` into ``out`` (0 outside).
resample_labels = pick(_resample_labels_numba, _resample_labels_numpy)
