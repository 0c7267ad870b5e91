"""The collision kernels' decorators: rotflow's one backend choice (:mod:`rotflow._kernels.backend`).

Without numba the detector gives the same answers, far more slowly (fine for a few hundred
vertices; install ``rotflow[fast]`` for real meshes).
"""

from __future__ import annotations

from .._kernels.backend import HAVE_NUMBA, jit, pjit, prange

__all__ = ["HAVE_NUMBA", "jit", "pjit", "prange"]
