"""Discrete medial models (the paper's m-reps and today's s-reps) and their interpolation (section 2.3).

* :mod:`.model`: :class:`MedialModel`, atoms on a lattice (rows x cols) or in the radial layout of
  current Slicer s-reps (lines x steps), with up, down and crest spokes;
* :mod:`.frames`: the paper's frame at each hub, e1 along U+1 - U-1, e2 from dx/du;
* :mod:`.flow`: :class:`MedialFlow` (hubs on helices, spokes geodesic in frame coordinates, lengths
  geometric) and :class:`MedialStraightFlow` (the Fletcher-style baseline);
* :mod:`.boundary`: the implied boundary surface, coarse and smooth;
* :mod:`.resample`: a lattice resampled onto the radial layout of Slicer's EllipticalSRep, and the
  distance between two implied boundaries;
* :mod:`.synthetic`: ellipsoid models built analytically, and bent and twisted variants;
* :mod:`.symmetry`: the radial layout's half turns, re-indexing a model stored with its labels turned.
"""

from .boundary import boundary_mesh, smooth_boundary
from .flow import MedialFlow, MedialStraightFlow
from .frames import medial_frames
from .model import MedialModel
from .synthetic import bend_model, ellipsoid_model, twist_model

__all__ = [
    "MedialModel",
    "medial_frames",
    "MedialFlow",
    "MedialStraightFlow",
    "boundary_mesh",
    "smooth_boundary",
    "ellipsoid_model",
    "bend_model",
    "twist_model",
]
