"""Label images of closed triangle meshes on image grids, and the Dice overlap of two label images.

:func:`voxelise` marks the voxels whose centres lie inside a closed mesh, on the grid of an image
given by its voxel -> world affine (any affine: oblique, anisotropic, reflected). The mesh is taken
into voxel-index space by the inverse affine and rasterised there by VTK
(``vtkPolyDataToImageStencil``, slice by slice, on a unit grid), so that an oblique grid costs the
same as an axis-aligned one and gives the same voxel set as transforming the mesh. The points and
triangles are used as given (never reordered, merged or cleaned). :func:`grid_for` makes an
axis-aligned grid around a shape; :func:`dice` compares two label images.
"""

from __future__ import annotations

import numpy as np

from .._optional import require

__all__ = ["voxelise", "grid_for", "dice"]


def _check_closed(faces: np.ndarray) -> None:
    edges = np.sort(np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]]), axis=1)
    _, counts = np.unique(edges, axis=0, return_counts=True)
    if np.any(counts != 2):
        bad = int(np.count_nonzero(counts != 2))
        raise ValueError(f"voxelise needs a closed triangle mesh (every edge in exactly two triangles); {bad} edges are not")


def voxelise(points, faces, affine, shape, *, value: int = 1) -> np.ndarray:
    """The label image of a closed triangle mesh on an image grid.

    A voxel is inside when its centre is inside the mesh (VTK's ``vtkPolyDataToImageStencil``
    applied in voxel-index space, where voxel ``(i, j, k)``'s centre is the point ``(i, j, k)``).

    Parameters
    ----------
    points : array_like, shape (n, 3)
        Vertices in world coordinates (the coordinates ``affine`` maps voxel indices to).
    faces : array_like of int, shape (m, 3)
        Triangles (vertex indices) of a closed surface; their orientation does not matter.
    affine : array_like, shape (4, 4)
        The image's voxel -> world affine (invertible; oblique and reflected affines are fine).
    shape : tuple of int
        The image's three dimensions ``(X, Y, Z)``.
    value : int
        The label of the inside voxels (1 to 255); outside voxels are 0.

    Returns
    -------
    ndarray of uint8, shape ``shape``
        ``value`` where the voxel centre is inside the mesh, else 0; indexed ``[i, j, k]`` like
        the image (nibabel's order).

    Raises
    ------
    ValueError
        Points not (n, 3) or not finite, faces not (m, 3) valid indices, an open mesh, a singular
        affine, a shape not of three positive sizes, or ``value`` outside 1..255.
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
    """An axis-aligned image grid around a shape.

    Parameters
    ----------
    points : array_like, shape (n, 3)
        The shape's vertices (world coordinates).
    spacing : float or array_like, shape (3,)
        Voxel size along x, y and z (positive).
    margin : float
        Space left around the shape's bounding box on every side (>= 0).

    Returns
    -------
    affine : ndarray, shape (4, 4)
        Voxel -> world: ``diag(spacing)`` and voxel (0, 0, 0)'s centre at the box's low corner
        less the margin.
    shape : tuple of int
        The number of voxels along each axis, enough for the box plus the margin on both sides.

    Raises
    ------
    ValueError
        Points not a finite (n, 3) array, a spacing not positive or a negative margin.

    Examples
    --------
    >>> affine, shape = grid_for([[0, 0, 0], [1, 2, 3]], 0.5, 1.0)
    >>> shape, affine[:3, 3].tolist(), affine[0, 0]
    ((7, 9, 11), [-1.0, -1.0, -1.0], np.float64(0.5))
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
    """The Dice overlap ``2 |A & B| / (|A| + |B|)`` of the nonzero voxels of two label images.

    Parameters
    ----------
    a, b : array_like
        Label images of one shape (any dtype; nonzero is inside).

    Returns
    -------
    float
        In [0, 1]; 1.0 when both are empty.

    Raises
    ------
    ValueError
        The images differ in shape.

    Examples
    --------
    >>> import numpy as np
    >>> a = np.zeros((4, 4, 4), np.uint8); a[:2] = 1
    >>> b = np.zeros((4, 4, 4), np.uint8); b[1:3] = 1
    >>> dice(a, b)
    0.5
    """
    x, y = np.asarray(a) != 0, np.asarray(b) != 0
    if x.shape != y.shape:
        raise ValueError(f"label images differ in shape: {x.shape} and {y.shape}")
    total = int(np.count_nonzero(x)) + int(np.count_nonzero(y))
    if total == 0:
        return 1.0
    return 2.0 * int(np.count_nonzero(x & y)) / total
