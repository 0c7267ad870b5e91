"""Statistics of shapes along rotational flows: means, a distance and principal modes.

Pose means (:mod:`.poses`), means of shapes (:mod:`.shapes`) and of medial models (:mod:`.medial`)
around one Procrustes loop (:mod:`.procrustes`), the flow distance (:mod:`.distance`), medial models
as vectors at a base (:mod:`.medial_twists`), principal modes (:mod:`.modes`), group tests on a distance matrix
(:mod:`.groups`) and, at the pooled mean, of the groups' means and of every vertex or spoke (:mod:`.maps`).
"""

from .distance import flow_distance, path_lengths
from .groups import GroupTest, test_groups
from .maps import MeansTest, VertexMaps, vertex_test
from .medial_twists import medial_distance, medial_from_twists, medial_twists
from .modes import Modes, mode_shape, principal_modes, reconstruct
from .medial import MedialMean, mean_medial
from .poses import UniquenessWarning, barycentre_residual, frechet_mean
from .shapes import ShapeMean, mean_shape

__all__ = ["frechet_mean", "barycentre_residual", "UniquenessWarning", "mean_shape", "ShapeMean", "flow_distance", "path_lengths",
           "principal_modes", "mode_shape", "reconstruct", "Modes", "mean_medial", "MedialMean", "medial_distance", "medial_twists", "medial_from_twists",
           "test_groups", "GroupTest", "vertex_test", "VertexMaps", "MeansTest"]
