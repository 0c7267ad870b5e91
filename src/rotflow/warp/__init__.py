"""Dense maps of 3D space from the shapes' rotational flows, and image volumes deformed by them.

The room for issue 14: a stationary velocity field fused from the vertices' screw motions, its
exponential (a one-parameter group of diffeomorphisms), resampling of images through it, and the
field in forms registration tools apply.
"""

from .grid import FieldGrid

__all__ = ["FieldGrid"]
