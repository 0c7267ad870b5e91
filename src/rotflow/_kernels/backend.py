"""The one place where rotflow chooses its compute backend: numba if installed, else plain numpy.

numba is optional (``pip install 'rotflow[fast]'``). Without it, or with the environment variable
``ROTFLOW_KERNELS=numpy`` set before rotflow is imported, every kernel runs its numpy reference
(or, for the few kernels with no vectorised form, the same function as plain Python).

numba is found at import (:data:`HAVE_NUMBA`, from ``importlib.util.find_spec``) but imported only
when the first kernel is called: ``import rotflow`` does not pay for it. The decorators return a
stand-in that, on the first call of any kernel, imports numba, makes the dispatcher of every kernel
declared so far (with the same options as before: ``cache=True``, ``nogil``, ``error_model``,
``parallel``, ``inline="always"``) and puts the dispatchers, and ``numba.prange``, in place of the
stand-ins in the kernels' modules, so that numba sees the helpers a kernel calls as dispatchers
(and inlines the ``inline`` ones) when it compiles it. A numba that is found but fails to import
raises an ImportError at that first call (``ROTFLOW_KERNELS=numpy`` runs without it).

``error_model="numpy"`` everywhere: a division by zero gives inf or NaN, which the callers check,
instead of an exception raised from compiled code.
"""

from __future__ import annotations

import functools
import importlib.util
import os
import threading
import types

__all__ = ["HAVE_NUMBA", "jit", "pjit", "inline", "prange", "sized", "PARALLEL_FROM"]

#: Below this much work (elements, times elements for a sequence) a kernel runs on one core: waking
#: the thread pool costs more than it saves (tens of microseconds idle, milliseconds on a loaded
#: machine), and the collision detector calls the flow kernels thousands of times on small shapes.
#: On an idle 2-core machine two threads win from about 10^4 vertices (benchmarks/run.py).
PARALLEL_FROM = 8192

#: whether the kernels are compiled by numba (installed, and not ``ROTFLOW_KERNELS=numpy``)
HAVE_NUMBA = os.environ.get("ROTFLOW_KERNELS", "").lower() != "numpy" and importlib.util.find_spec("numba") is not None

_OPTIONS = {
    "jit": dict(cache=True, nogil=True, error_model="numpy"),
    "pjit": dict(cache=True, nogil=True, parallel=True, error_model="numpy"),
    "inline": dict(cache=True, nogil=True, error_model="numpy", inline="always"),
}

_lock = threading.RLock()
_pending: list = []  # stand-ins declared since the last resolution


def _prange(*args):
    """``range`` until numba is imported; then ``numba.prange`` replaces it in the kernels' modules."""
    return range(*args)


class _Lazy:
    """A kernel whose numba dispatcher is made on the first call of any kernel (see the module notes)."""

    def __init__(self, f, kind: str):
        self._f, self._kind, self._dispatcher = f, kind, None
        functools.update_wrapper(self, f)
        _pending.append(self)

    def __call__(self, *args, **kwargs):
        d = self._dispatcher
        if d is None:
            d = _resolve(self)
        return d(*args, **kwargs)

    def __getattr__(self, name):  # dispatcher attributes (py_func, signatures, ...) on request
        if name.startswith("__") or name in ("_f", "_kind", "_dispatcher"):
            raise AttributeError(name)
        return getattr(self._dispatcher or _resolve(self), name)

    def __repr__(self):
        return f"<rotflow kernel {self.__qualname__} ({self._kind}, {'compiled lazily' if self._dispatcher is None else 'resolved'})>"


def _resolve(kernel: _Lazy):
    """Import numba, make the dispatchers of every stand-in pending, and patch the kernels' modules."""
    with _lock:
        if kernel._dispatcher is None:
            try:
                import numba
            except ImportError as exc:  # pragma: no cover - depends on the environment
                raise ImportError(f"numba is installed but cannot be imported ({exc}); set ROTFLOW_KERNELS=numpy "
                                  "to run rotflow without it") from exc
            pending = list(_pending)
            for k in pending:
                if k._dispatcher is None:
                    k._dispatcher = numba.njit(**_OPTIONS[k._kind])(k._f)
            for namespace in {id(k._f.__globals__): k._f.__globals__ for k in pending}.values():
                for name, value in list(namespace.items()):
                    if isinstance(value, _Lazy) and value._dispatcher is not None:
                        namespace[name] = value._dispatcher
                    elif value is _prange:
                        namespace[name] = numba.prange
            del _pending[: len(pending)]
    return kernel._dispatcher


if HAVE_NUMBA:  # pragma: no cover - depends on the environment
    def jit(f):
        """Serial compiled function."""
        return _Lazy(f, "jit")

    def pjit(f):
        """Compiled function whose ``prange`` loops run on all cores."""
        return _Lazy(f, "pjit")

    def inline(f):
        """Small scalar helper, inlined into its callers."""
        return _Lazy(f, "inline")

    prange = _prange
else:  # pragma: no cover
    def jit(f):
        return f

    pjit = inline = jit
    prange = range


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
