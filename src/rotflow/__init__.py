"""rotflow: interpolation between sampled shapes along rotational flows.

Each oriented sample turns toward its target: along a circular arc in the plane, along a helix in
space (Levy, Foskey & Pizer, "Rotational-Flows for Interpolation Between Sampled Surfaces").

Conventions, used everywhere: frames hold their basis vectors as COLUMNS and are right-handed
(det = +1); angles are in radians; 2D angles are signed, counter-clockwise positive, in (-pi, pi];
3D angles are in [0, pi] about a unit axis.
"""

from . import correspondence, fit, frames, metrics, neighbours, protocol, shapes, so2, so3
from .align import AlignedFlow
from .flow import RotationalFlow, StraightFlow
from .frames import curve_frames, mesh_frames, neighbourhood_rotations, smooth_rotations, validate_frames
from .interpolate import flow_between, frames_for
from .keyframes import KeyframeFlow
from .protocol import Flow
from .tolerances import TOL, Tolerances

__version__ = "0.1.0"

__all__ = [
    "RotationalFlow", "StraightFlow", "AlignedFlow", "KeyframeFlow", "Flow", "flow_between", "frames_for",
    "curve_frames", "mesh_frames", "neighbourhood_rotations", "smooth_rotations", "validate_frames",
    "frechet_mean", "TOL", "Tolerances", "correspondence", "fit", "frames", "metrics", "neighbours", "protocol",
    "shapes", "so2", "so3", "__version__",
]


def __getattr__(name):
    # rotflow.frechet_mean is rotflow.stats.frechet_mean, imported on first use: the statistics
    # package costs about a tenth of `import rotflow`, which the other entry points do not pay for
    if name == "frechet_mean":
        from .stats import frechet_mean

        return frechet_mean
    raise AttributeError(f"module 'rotflow' has no attribute {name!r}")
