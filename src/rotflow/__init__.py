"""rotflow: interpolation between sampled shapes along rotational flows.

Each oriented sample turns toward its target: along a circular arc in the plane, along a helix in
space (Levy, Foskey & Pizer, "Rotational-Flows for Interpolation Between Sampled Surfaces").

Conventions, used everywhere: frames hold their basis vectors as COLUMNS and are right-handed
(det = +1); angles are in radians; 2D angles are signed, counter-clockwise positive, in (-pi, pi];
3D angles are in [0, pi] about a unit axis.
"""

from . import so2, so3
from .flow import RotationalFlow, StraightFlow
from .tolerances import TOL, Tolerances

__version__ = "0.1.0"

__all__ = [
    "RotationalFlow",
    "StraightFlow",
    "TOL",
    "Tolerances",
    "so2",
    "so3",
    "__version__",
]
