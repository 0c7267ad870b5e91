"""Image volumes through a map: backward resampling, voxel centres in world coordinates, Jacobian determinants.

A volume is an array ``(X, Y, Z)`` with a 4x4 ``affine`` from voxel indices (columns) to world points,
the shapes' coordinates. Resampling is backward: output voxel ``v`` takes the input's value at
``affine^-1 field(affine v)``, ``field`` the inverse of the motion (``Warp.grid(-t)``); points beyond
the input's first or last voxel centre (by more than :data:`rotflow._kernels.warp.VOLUME_TOL`) read 0.
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage

from .._kernels import warp as _k
from .grid import FieldGrid
from .svf import evaluate

__all__ = ["apply_grid", "resample", "voxel_world", "jacobian_determinant", "displacement_jacobian"]

_SLAB_VOXELS = 1 << 20  # voxels per slab of cubic resampling and of the Jacobian (bounded memory)


def _affine(affine) -> tuple[np.ndarray, np.ndarray]:
    a = np.asarray(affine, dtype=np.float64)
    if a.shape != (4, 4) or not np.all(np.isfinite(a)):
        raise ValueError(f"affine: expected a finite 4x4 matrix, got shape {a.shape}")
    if abs(np.linalg.det(a[:3, :3])) <= 1e-12 * max(1.0, float(np.abs(a[:3, :3]).max()) ** 3):
        raise ValueError("affine: the voxel-to-world matrix is singular")
    return np.ascontiguousarray(a), np.ascontiguousarray(np.linalg.inv(a))


def _field(field: FieldGrid):
    return (np.asarray(field.origin, np.float64), np.asarray(field.spacing, np.float64),
            np.ascontiguousarray(field.values, np.float64), np.ascontiguousarray(field.far, np.float64))


def apply_grid(field: FieldGrid, points) -> np.ndarray:
    """``phi(points)`` for world points: trilinear displacement inside the grid, ``field.far`` outside.

    Parameters
    ----------
    field : FieldGrid
        The map.
    points : array_like, shape (m, 3) or (..., 3)
        World points (the shapes' coordinates).

    Returns
    -------
    ndarray, same shape as ``points``

    Examples
    --------
    >>> import numpy as np
    >>> far = np.eye(4); far[:3, 3] = [1.0, 0.0, 0.0]  # a unit shift along x everywhere
    >>> g = FieldGrid(np.zeros(3), np.ones(3), np.tile([1.0, 0.0, 0.0], (2, 2, 2, 1)), far)
    >>> apply_grid(g, [[0.5, 0.5, 0.5], [9.0, 9.0, 9.0]]).tolist()
    [[1.5, 0.5, 0.5], [10.0, 9.0, 9.0]]
    """
    return evaluate(field, points)


def voxel_world(affine, shape) -> np.ndarray:
    """World points of the voxel centres of a volume.

    Parameters
    ----------
    affine : array_like, shape (4, 4)
        Voxel indices to world.
    shape : tuple of int
        ``(X, Y, Z)`` (further axes are ignored).

    Returns
    -------
    ndarray, shape (X, Y, Z, 3)

    Examples
    --------
    >>> import numpy as np
    >>> voxel_world(np.diag([2.0, 2.0, 2.0, 1.0]), (2, 1, 1))[:, 0, 0].tolist()
    [[0.0, 0.0, 0.0], [2.0, 0.0, 0.0]]
    """
    a, _ = _affine(affine)
    idx = np.stack(np.meshgrid(*(np.arange(int(s)) for s in tuple(shape)[:3]), indexing="ij"), axis=-1)
    return idx @ a[:3, :3].T + a[:3, 3]


def resample(volume, affine, field: FieldGrid, *, order: int = 1, labels: bool = False, out=None) -> np.ndarray:
    """The volume deformed by backward mapping: ``volume(affine^-1 field(affine v))`` at every voxel ``v``.

    Parameters
    ----------
    volume : array_like, shape (X, Y, Z)
        Intensities, or integer labels with ``labels=True``.
    affine : array_like, shape (4, 4)
        Voxel indices to world (the shapes' coordinates); the output is on the same grid.
    field : FieldGrid
        The BACKWARD map: the inverse of the motion to apply (``phi_t^-1``).
    order : {1, 3}
        Linear (the fused kernel) or cubic B-spline (scipy.ndimage.map_coordinates on the kernel's
        coordinates) interpolation of intensities; ignored with ``labels=True``.
    labels : bool
        Label-preserving resampling: the label of largest trilinear weight among the 8 voxels
        around each point (ties to the smaller label); only values of the input appear.
    out : ndarray, optional
        Where to write the result (shape ``(X, Y, Z)``, the output dtype).

    Returns
    -------
    ndarray, shape (X, Y, Z)
        Labels keep the input dtype; intensities are float32 for inputs that fit (float32 and
        integers of up to 16 bits), else float64. 0 outside the input volume.

    Raises
    ------
    ValueError
        On a volume that is not 3D, a bad affine, an order other than 1 or 3, or a wrong ``out``.

    Examples
    --------
    >>> import numpy as np
    >>> vol = np.arange(27.0).reshape(3, 3, 3)
    >>> back = np.eye(4); back[0, 3] = 1.0  # read one voxel further along x: the image moves by -1
    >>> g = FieldGrid(np.full(3, 50.0), np.ones(3), np.zeros((1, 1, 1, 3)), back)  # the map is `back` here
    >>> resample(vol, np.eye(4), g)[:, 0, 0].tolist()
    [9.0, 18.0, 0.0]
    """
    vol = np.asarray(volume)
    if vol.ndim != 3:
        raise ValueError(f"volume: expected a 3D array, got shape {vol.shape}")
    if order not in (1, 3):
        raise ValueError(f"order: expected 1 or 3, got {order!r}")
    m, minv = _affine(affine)
    origin, spacing, values, far = _field(field)
    if labels:
        if vol.dtype.kind not in "iub":
            raise ValueError(f"volume: labels must be integers or booleans, got dtype {vol.dtype}")
        dtype = vol.dtype
    else:
        dtype = np.result_type(vol.dtype, np.float32) if vol.dtype.itemsize <= 2 or vol.dtype == np.float32 else np.float64
    if out is None:
        out = np.empty(vol.shape, dtype=dtype)
    elif out.shape != vol.shape or out.dtype != dtype:
        raise ValueError(f"out: expected shape {vol.shape} and dtype {np.dtype(dtype)}, got {out.shape} {out.dtype}")
    src = np.ascontiguousarray(vol)
    if labels:
        # the kernel runs on one of three label types (int32 for the booleans, int32 and every integer of up
        # to 16 bits; uint64 for uint64; int64 for the rest): one compilation each, not one per input dtype
        small = src.dtype.itemsize <= 2 or src.dtype == np.int32
        work = np.dtype(np.int32 if small else np.uint64 if src.dtype == np.uint64 else np.int64)
        if src.dtype == work:
            _k.resample_labels(src, m, minv, origin, spacing, values, far, out)
            return out
        res = np.empty(vol.shape, work)
        _k.resample_labels(src.astype(work), m, minv, origin, spacing, values, far, res)
        out[...] = res  # every value is one of the input's: the cast back is exact
        return out
    if order == 1:
        if src.dtype.kind not in "f":
            src = src.astype(dtype)
        _k.resample_linear(src, m, minv, origin, spacing, values, far, out)
        return out
    # cubic: the B-spline coefficients once, then slabs of coordinates (mirror boundary inside; 0 outside)
    coef = ndimage.spline_filter(src.astype(np.float64), order=3, mode="mirror", output=np.float64)
    X, Y, Z = vol.shape
    step = max(1, _SLAB_VOXELS // max(1, Y * Z))
    hi = np.asarray(vol.shape, dtype=np.float64) - 1
    for i0 in range(0, X, step):
        i1 = min(X, i0 + step)
        c = np.empty((3, i1 - i0, Y, Z))
        _k.resample_coords(m, minv, origin, spacing, values, far, i0, c)
        flat = c.reshape(3, -1)
        inside = np.all((flat >= -_k.VOLUME_TOL) & (flat <= hi[:, None] + _k.VOLUME_TOL), axis=0)
        vals = ndimage.map_coordinates(coef, np.clip(flat, 0, hi[:, None]), order=3, mode="mirror", prefilter=False)
        out[i0:i1] = np.where(inside, vals, 0.0).reshape(i1 - i0, Y, Z)
    return out


def jacobian_determinant(field: FieldGrid, affine, shape) -> np.ndarray:
    """``det(d phi / d y)`` at the voxel centres of an image grid, by central differences in world units.

    Differences along the voxel axes (one-sided on the first and last voxel) over ``det`` of the
    affine's 3x3 part, so oblique grids are exact too. Values <= 0 are folded voxels.

    Parameters
    ----------
    field : FieldGrid
        The map.
    affine : array_like, shape (4, 4)
        Voxel indices to world of the image grid.
    shape : tuple of int
        ``(X, Y, Z)`` of the image grid (each at least 2).

    Returns
    -------
    ndarray, shape (X, Y, Z), float64

    Raises
    ------
    ValueError
        On an axis shorter than 2 voxels or a bad affine.

    Examples
    --------
    >>> import numpy as np
    >>> far = np.diag([2.0, 2.0, 2.0, 1.0])  # a scaling by 2 everywhere
    >>> g = FieldGrid(np.full(3, 50.0), np.ones(3), np.zeros((1, 1, 1, 3)), far)
    >>> float(jacobian_determinant(g, np.diag([10.0, 10.0, 10.0, 1.0]), (3, 3, 3)).mean().round(12))
    8.0
    """
    m, _ = _affine(affine)
    X, Y, Z = (int(s) for s in tuple(shape)[:3])
    if min(X, Y, Z) < 2:
        raise ValueError(f"shape: each axis needs at least 2 voxels, got {(X, Y, Z)}")
    out = np.empty((X, Y, Z))
    step = max(1, _SLAB_VOXELS // (Y * Z))
    jk = np.stack(np.meshgrid(np.arange(Y), np.arange(Z), indexing="ij"), axis=-1).astype(np.float64)
    det_m = np.linalg.det(m[:3, :3])

    def phi(i0, i1):  # phi at voxel slabs i0..i1-1, shape (i1 - i0, Y, Z, 3)
        idx = np.concatenate([np.broadcast_to(np.arange(i0, i1, dtype=np.float64)[:, None, None, None], (i1 - i0, Y, Z, 1)),
                              np.broadcast_to(jk, (i1 - i0, Y, Z, 2))], axis=-1)
        return evaluate(field, idx @ m[:3, :3].T + m[:3, 3])

    for s0 in range(0, X, step):
        s1 = min(X, s0 + step)
        lo, hi = max(0, s0 - 1), min(X, s1 + 1)
        p = phi(lo, hi)
        di = np.gradient(p, axis=0)[s0 - lo : s0 - lo + (s1 - s0)]
        pp = p[s0 - lo : s0 - lo + (s1 - s0)]
        dj = np.gradient(pp, axis=1)
        dk = np.gradient(pp, axis=2)
        # det of the columns (d phi/di, d phi/dj, d phi/dk) as a triple product (faster than det)
        out[s0:s1] = np.einsum("...i,...i->...", di, np.cross(dj, dk)) / det_m
    return out


def _derivative(a: np.ndarray, axis: int) -> np.ndarray:
    """``d a / d(index)`` along ``axis``: ITK's fourth-order central differences inside, second-order
    ones (central, one-sided on the faces) on the two outermost layers, exact for affine fields."""
    n = a.shape[axis]
    if n == 1:
        return np.zeros_like(a)
    g = np.gradient(a, axis=axis, edge_order=2 if n >= 3 else 1)
    if n >= 5:
        a0 = np.moveaxis(a, axis, 0)
        g0 = np.moveaxis(g, axis, 0)
        g0[2:-2] = (8.0 * (a0[3:-1] - a0[1:-3]) - (a0[4:] - a0[:-4])) / 12.0
    return g


def displacement_jacobian(displacement, affine) -> np.ndarray:
    """``det(I + d u / d y)`` of a displacement field ``u`` sampled at the voxel centres, as ANTs computes it.

    ITK's scheme (``DisplacementFieldTransform``, used by ANTs' ``CreateJacobianDeterminantImage``):
    fourth-order central differences along the voxel axes, turned into world derivatives by the affine.
    On the two outermost layers, where ITK clamps indices and halves the derivative, second-order
    differences instead, exact for affine fields (docs/images.md). Values <= 0 are folded voxels.

    Parameters
    ----------
    displacement : array_like, shape (X, Y, Z, 3)
        ``u(x)`` at the voxel centres, in the world coordinates of ``affine``.
    affine : array_like, shape (4, 4)
        Voxel indices to world.

    Returns
    -------
    ndarray, shape (X, Y, Z), float64

    Raises
    ------
    ValueError
        On a displacement that is not (X, Y, Z, 3) or a bad affine.

    Examples
    --------
    >>> import numpy as np
    >>> idx = np.stack(np.meshgrid(*[np.arange(5.0)] * 3, indexing="ij"), axis=-1)
    >>> u = 0.1 * (2.0 * idx)  # a grid of 2 mm voxels stretched by 10% along every axis
    >>> jac = displacement_jacobian(u, np.diag([2.0, 2.0, 2.0, 1.0]))
    >>> float(jac.min().round(12)), float(jac.max().round(12))
    (1.331, 1.331)
    """
    m, _ = _affine(affine)
    u = np.asarray(displacement)
    if u.ndim != 4 or u.shape[3] != 3:
        raise ValueError(f"displacement: expected (X, Y, Z, 3), got shape {u.shape}")
    X, Y, Z = u.shape[:3]
    minv = np.linalg.inv(m[:3, :3])
    out = np.empty((X, Y, Z))
    step = max(1, _SLAB_VOXELS // max(1, Y * Z))
    for s0 in range(0, X, step):
        s1 = min(X, s0 + step)
        lo, hi = max(0, s0 - 2), min(X, s1 + 2)
        # the block's own faces are the grid's wherever its derivatives are kept
        block = np.asarray(u[lo:hi], dtype=np.float64)
        di = _derivative(block, 0)[s0 - lo : s1 - lo]
        mid = block[s0 - lo : s1 - lo]
        g = np.stack([di, _derivative(mid, 1), _derivative(mid, 2)], axis=-1)  # (.., component, index axis)
        jac = g @ minv
        jac[..., 0, 0] += 1.0
        jac[..., 1, 1] += 1.0
        jac[..., 2, 2] += 1.0
        out[s0:s1] = np.linalg.det(jac)
    return out
