"""Dense maps of 3D space from the shapes' rotational flows, and image volumes deformed by them.

A stationary velocity field fused from the vertices' screws (:class:`Warp`, :mod:`.field`), its
exponential sampled on a grid (:class:`FieldGrid`, :mod:`.svf`) and images resampled through it
(:mod:`.resample`); world coordinates are the shapes' throughout.
"""

from .field import Warp
from .grid import FieldGrid
from .resample import apply_grid, displacement_jacobian, jacobian_determinant, resample, voxel_world

__all__ = ["Warp", "FieldGrid", "apply_grid", "resample", "voxel_world", "jacobian_determinant", "displacement_jacobian"]
