"""Per-vertex kernels, private: for each computation a numba kernel and its numpy reference, one signature.

:mod:`.backend` chooses the backend once, at import (``ROTFLOW_KERNELS=numba|numpy``, default numba
when installed), and each module binds its public names with :func:`.backend.pick`. The suite runs
its kernel tests under both (``.ci/run``). Modules: :mod:`.logarithm` (SO(2)/SO(3) exp and log, frame
checks), :mod:`.helix` (arcs and helices), :mod:`.mesh` (normals, tangent frames), :mod:`.fit`
(neighbourhood rotations), :mod:`.se` (SE(d), barycentres), :mod:`.warp` (grids), :mod:`.collide`
(collision detection).
"""

from __future__ import annotations

from .backend import HAVE_NUMBA
from .helix import RESEED, Helix, helix_coefficients, positions_at, velocities_at
from .logarithm import RelativeLog, exp2, exp3, frame_errors, log2, log3, relative_log
from .mesh import mesh_accumulate, mesh_frames
from .se import Barycentre, barycentre, relative_twists

__all__ = ["HAVE_NUMBA", "available", "RESEED", "Helix", "helix_coefficients", "positions_at", "velocities_at",
           "RelativeLog", "exp2", "exp3", "frame_errors", "log2", "log3", "relative_log", "mesh_accumulate",
           "mesh_frames", "Barycentre", "barycentre", "relative_twists"]


def available() -> bool:
    """Whether the numba kernels are in use."""
    return HAVE_NUMBA
