"""Per-vertex kernels, private: one function per computation, the backend chosen once.

:mod:`.backend` decides between numba (``rotflow[fast]``) and numpy; every function here has one
signature and runs the fused numba kernel or its numpy reference behind it. The tests compare the two
for every option of the flows (``tests/test_flow_contract.py``).
"""

from __future__ import annotations

from .backend import HAVE_NUMBA
from .flow import RESEED, evenly_spaced, helix3, positions, precompute2, precompute3, sequence
from .mesh import mesh_accumulate, mesh_frames

__all__ = [
    "HAVE_NUMBA",
    "available",
    "RESEED",
    "evenly_spaced",
    "helix3",
    "positions",
    "precompute2",
    "precompute3",
    "sequence",
    "mesh_accumulate",
    "mesh_frames",
]


def available() -> bool:
    """Whether the numba kernels are in use."""
    return HAVE_NUMBA
