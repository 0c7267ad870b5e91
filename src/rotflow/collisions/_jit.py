"""numba when it is installed (``rotflow[fast]``), else the same functions as plain Python.

Without numba the detector gives the same answers, far more slowly (fine for a few hundred
vertices; install ``rotflow[fast]`` for real meshes).
"""

from __future__ import annotations

import os

try:  # pragma: no cover - depends on the environment
    if os.environ.get("ROTFLOW_KERNELS", "").lower() == "numpy":
        raise ImportError
    import numba as _nb

    # error_model="numpy": a division by zero gives inf or NaN (handled by the callers), not an exception
    jit = _nb.njit(cache=True, nogil=True, error_model="numpy")
    pjit = _nb.njit(cache=True, nogil=True, parallel=True, error_model="numpy")
    prange = _nb.prange
    HAVE_NUMBA = True
except ImportError:  # pragma: no cover
    def jit(f):
        return f

    pjit = jit
    prange = range
    HAVE_NUMBA = False
