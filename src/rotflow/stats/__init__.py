"""Statistics of shapes along rotational flows: means, a distance and principal modes.

* :mod:`rotflow.se` -- the logarithm and exponential of SE(2) and SE(3) on batches of poses;
* :mod:`rotflow.stats.poses` -- :func:`frechet_mean` (also ``rotflow.frechet_mean``), the exponential
  barycentre of each point's poses, and :class:`UniquenessWarning`;
* :mod:`rotflow.stats.shapes` -- :func:`mean_shape`, the mean of a cohort of curves, meshes or point
  sets, with generalized Procrustes alignment;
* :mod:`rotflow.stats.medial` -- :func:`mean_medial`, the mean of m-reps and s-reps consistent with
  :class:`~rotflow.medial.MedialFlow`;
* :mod:`rotflow.stats.procrustes` -- the generalized Procrustes loop the means share;
* :mod:`rotflow.stats.distance` -- :func:`flow_distance` and the helix lengths it is made of;
* :mod:`rotflow.stats.medial_twists` -- medial models as vectors at a base model (the coordinates in
  which MedialFlow is a straight line): :func:`medial_twists`, :func:`medial_from_twists`,
  :func:`medial_distance`;
* :mod:`rotflow.stats.modes` -- :func:`principal_modes` (PCA of the twists at the mean, of shapes or
  medial models), :func:`mode_shape` and :func:`reconstruct`.
"""

from .distance import flow_distance, path_lengths
from .medial_twists import medial_distance, medial_from_twists, medial_twists
from .modes import Modes, mode_shape, principal_modes, reconstruct
from .medial import MedialMean, mean_medial
from .poses import UniquenessWarning, barycentre_residual, frechet_mean
from .shapes import ShapeMean, mean_shape

__all__ = ["frechet_mean", "barycentre_residual", "UniquenessWarning", "mean_shape", "ShapeMean", "flow_distance", "path_lengths",
           "principal_modes", "mode_shape", "reconstruct", "Modes", "mean_medial", "MedialMean", "medial_distance", "medial_twists", "medial_from_twists"]
