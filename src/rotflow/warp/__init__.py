"""Dense maps of 3D space from the shapes' rotational flows, and image volumes deformed by them.

A stationary velocity field fused from the vertices' screw motions
(:class:`Warp`, :mod:`.field`), its exponential, a one-parameter group of diffeomorphisms sampled on
a grid (:class:`FieldGrid`, :mod:`.svf`), and the resampling of images through it (:mod:`.resample`).
World coordinates are the shapes' coordinates throughout.
"""

from .field import Warp
from .grid import FieldGrid
from .resample import apply_grid, jacobian_determinant, resample, voxel_world

__all__ = ["Warp", "FieldGrid", "apply_grid", "resample", "voxel_world", "jacobian_determinant"]
