"""The one place where rotflow chooses its compute backend: numba if installed, else plain numpy.

numba is optional (``pip install 'rotflow[fast]'``). Without it, or with the environment variable
``ROTFLOW_KERNELS=numpy`` set before rotflow is imported, every kernel runs its numpy reference
(or, for the few kernels with no vectorised form, the same function as plain Python).

``error_model="numpy"`` everywhere: a division by zero gives inf or NaN, which the callers check,
instead of an exception raised from compiled code.
"""

from __future__ import annotations

import os

__all__ = ["HAVE_NUMBA", "jit", "pjit", "inline", "prange"]

try:  # pragma: no cover - depends on the environment
    if os.environ.get("ROTFLOW_KERNELS", "").lower() == "numpy":
        raise ImportError
    import numba as _nb

    #: serial compiled function
    jit = _nb.njit(cache=True, nogil=True, error_model="numpy")
    #: compiled function whose ``prange`` loops run on all cores
    pjit = _nb.njit(cache=True, nogil=True, parallel=True, error_model="numpy")
    #: small scalar helper, inlined into its callers
    inline = _nb.njit(cache=True, nogil=True, error_model="numpy", inline="always")
    prange = _nb.prange
    HAVE_NUMBA = True
except ImportError:  # pragma: no cover
    def jit(f):
        return f

    pjit = inline = jit
    prange = range
    HAVE_NUMBA = False
