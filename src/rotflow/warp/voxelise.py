"""Label images of closed triangle meshes on image grids, and the Dice overlap of two label images.

:func:`voxelise` takes the mesh into voxel-index space by the inverse affine and rasterises it there
by VTK (``vtkPolyDataToImageStencil`` on a unit grid), so an oblique grid costs the same as an
axis-aligned one and gives the voxel set of the transformed mesh; points and triangles are used as
given (never reordered, merged or cleaned).
"""

from __future__ import annotations

import numpy as np

from .._optional import require

__all__ = ["voxelise"]


def _check_closed(faces: np.ndarray) -> None:
    edges = np.sort(np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]]), axis=1)
    _, counts = np.unique(edges, axis=0, return_counts=True)
    if np.any(counts != 2):
        bad = int(np.count_nonzero(counts != 2))
        raise ValueError(f"voxelise needs a closed triangle mesh (every edge in exactly two triangles); {bad} edges are not")


def voxelise(points, faces, affine, shape, *, value: int = 1) -> np.ndarray:
    """The label image of a closed triangle mesh on an image grid: ``value`` where a voxel's centre is inside.

    Parameters
    ----------
    points : array_like, shape (n, 3)
        Vertices in world coordinates (those ``affine`` maps voxel indices to).
    faces : array_like of int, shape (m, 3)
        Triangles of a closed surface (any orientation).
    affine : array_like, shape (4, 4)
        The image's voxel -> world affine (invertible; oblique and reflected are fine).
    shape : tuple of int
        The image's dimensions ``(X, Y, Z)``.
    value : int
        The label of the inside voxels (1 to 255); outside voxels are 0.

    Returns
    -------
    ndarray of uint8, shape ``shape``
        Indexed ``[i, j, k]`` like the image (nibabel's order).

    Raises
    ------
    ValueError
        Points not finite (n, 3), faces not valid (m, 3) indices, an open mesh, a singular affine, a
        shape not of three positive sizes, or ``value`` outside 1..255.
    ImportError
        pyvista (VTK) is not installed.

    Examples
    --------
    >>> import numpy as np
    >>> from rotflow import shapes
    >>> p, f = shapes.icosphere(3)
    >>> affine, shape = grid_for(p, 0.1, 0.2)
    >>> lab = voxelise(p, f, affine, shape)
    >>> lab.dtype, lab.shape
    (dtype('uint8'), (25, 25, 25))
    >>> bool(abs(lab.sum() * 0.1**3 - 4 / 3 * np.pi) < 0.1)
    True
    """
    pv = require("pyvista", "rotflow.warp.voxelise")
    from vtkmodules.vtkImagingStencil import vtkImageStencilToImage, vtkPolyDataToImageStencil

    p = np.asarray(points, dtype=np.float64)
    f = np.asarray(faces)
    if p.ndim != 2 or p.shape[1] != 3 or len(p) == 0 or not np.all(np.isfinite(p)):
        raise ValueError(f"points must be a finite (n, 3) array, got shape {p.shape}")
    if f.ndim != 2 or f.shape[1] != 3 or len(f) == 0 or not np.issubdtype(f.dtype, np.integer):
        raise ValueError(f"faces must be an (m, 3) integer array, got shape {f.shape} of {f.dtype}")
    if f.min() < 0 or f.max() >= len(p):
        raise ValueError(f"faces index vertices outside 0..{len(p) - 1}")
    a = np.asarray(affine, dtype=np.float64)
    if a.shape != (4, 4) or not np.all(np.isfinite(a)) or abs(np.linalg.det(a[:3, :3])) < 1e-300:
        raise ValueError("affine must be a finite, invertible 4 x 4 matrix")
    dims = tuple(int(s) for s in shape)
    if len(dims) != 3 or min(dims) < 1:
        raise ValueError(f"shape must be three positive sizes, got {shape!r}")
    if not 1 <= int(value) <= 255:
        raise ValueError(f"value must be in 1..255, got {value}")
    _check_closed(f)

    inv = np.linalg.inv(a)
    idx = p @ inv[:3, :3].T + inv[:3, 3]  # the vertices in voxel-index space (a copy: the input is untouched)
    mesh = pv.PolyData.from_regular_faces(idx, f.astype(np.int64, copy=False))

    stencil = vtkPolyDataToImageStencil()
    stencil.SetInputData(mesh)
    stencil.SetOutputOrigin(0.0, 0.0, 0.0)
    stencil.SetOutputSpacing(1.0, 1.0, 1.0)
    stencil.SetOutputWholeExtent(0, dims[0] - 1, 0, dims[1] - 1, 0, dims[2] - 1)
    image = vtkImageStencilToImage()
    image.SetInputConnection(stencil.GetOutputPort())
    image.SetInsideValue(int(value))
    image.SetOutsideValue(0)
    image.SetOutputScalarTypeToUnsignedChar()
    image.Update()
    out = pv.wrap(image.GetOutput())
    scalars = np.asarray(out.point_data.active_scalars)
    return np.array(scalars.reshape(dims, order="F"), dtype=np.uint8)  # VTK's x runs fastest


def grid_for(points, spacing, margin) -> tuple[np.ndarray, tuple[int, int, int]]:
    """An axis-aligned image grid ``(affine, shape)`` around a shape: voxels of ``spacing``, voxel (0, 0, 0)'s
    centre at the bounding box's low corner less ``margin``, enough voxels for the box plus the margin on
    both sides.
    """
    p = np.asarray(points, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 3 or len(p) == 0 or not np.all(np.isfinite(p)):
        raise ValueError(f"points must be a finite (n, 3) array, got shape {p.shape}")
    s = np.broadcast_to(np.asarray(spacing, dtype=np.float64), (3,)).copy()
    if not np.all(s > 0) or not np.all(np.isfinite(s)):
        raise ValueError(f"spacing must be positive, got {spacing!r}")
    m = float(margin)
    if not m >= 0:
        raise ValueError(f"margin must be >= 0, got {margin!r}")
    lo, hi = p.min(axis=0) - m, p.max(axis=0) + m
    shape = tuple(int(n) for n in np.ceil((hi - lo) / s - 1e-9).astype(np.int64) + 1)
    affine = np.eye(4)
    affine[:3, :3] = np.diag(s)
    affine[:3, 3] = lo
    return affine, shape


def dice(a, b) -> float:
    """The Dice overlap ``2 |A & B| / (|A| + |B|)`` of the nonzero voxels of two label images of one shape
    (1.0 when both are empty).
    """
    x, y = np.asarray(a) != 0, np.asarray(b) != 0
    if x.shape != y.shape:
        raise ValueError(f"label images differ in shape: {x.shape} and {y.shape}")
    total = int(np.count_nonzero(x)) + int(np.count_nonzero(y))
    return 2.0 * int(np.count_nonzero(x & y)) / total if total else 1.0
