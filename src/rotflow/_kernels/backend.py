"""The one place where rotflow chooses its compute backend: numba if installed, else plain numpy.

numba is optional (``pip install 'rotflow[fast]'``). Without it, or with the environment variable
``ROTFLOW_KERNELS=numpy`` set before rotflow is imported, every kernel runs its numpy reference
(or, for the few kernels with no vectorised form, the same function as plain Python).

``error_model="numpy"`` everywhere: a division by zero gives inf or NaN, which the callers check,
instead of an exception raised from compiled code.
"""

from __future__ import annotations

import os
import types

__all__ = ["HAVE_NUMBA", "jit", "pjit", "inline", "prange", "sized", "PARALLEL_FROM"]

#: Below this much work (elements, times elements for a sequence) a kernel runs on one core: waking
#: the thread pool costs more than it saves (tens of microseconds idle, milliseconds on a loaded
#: machine), and the collision detector calls the flow kernels thousands of times on small shapes.
#: On an idle 2-core machine two threads win from about 10^4 vertices (benchmarks/run.py).
PARALLEL_FROM = 8192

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


class sized:
    """A kernel compiled twice, serial and parallel, run in parallel from :data:`PARALLEL_FROM` elements.

    ``sized(arg)(f)``: the work of a call is ``len`` of its positional argument ``arg``, times
    ``len`` of argument ``times`` when given (a kernel looping over times inside). Without numba
    both are the plain function.
    """

    def __init__(self, arg: int = 0, times: int | None = None):
        self.arg, self.times = arg, times

    def __call__(self, f):
        # numba's cache keys an entry by the function's qualified name and line, not by its options:
        # the parallel twin is compiled from a copy of f under its own name, or the two would share
        # one cache entry and whichever was compiled first would be loaded for both
        twin = types.FunctionType(f.__code__, f.__globals__, f.__name__ + "_parallel", f.__defaults__, f.__closure__)
        twin.__qualname__ = f.__qualname__ + "_parallel"
        serial, parallel, arg, times = jit(f), pjit(twin), self.arg, self.times

        def run(*args):
            work = len(args[arg]) * (1 if times is None else max(1, len(args[times])))
            return (parallel if work >= PARALLEL_FROM else serial)(*args)

        run.__name__, run.__doc__, run.__wrapped__ = f.__name__, f.__doc__, f
        return run
