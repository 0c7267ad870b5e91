"""The kernels' backend choice: numba or numpy, made once at import and, by default, per call by size.

``ROTFLOW_KERNELS=numba|numpy|auto`` (read at import; default ``auto`` when numba is installed, else
numpy) sets :data:`HAVE_NUMBA` (numba kernels available), and :func:`pick` binds each computation's
public name once, when its module is imported: to its numba or its numpy implementation (one
signature), or, under ``auto``, for the kernels that name a size (the flows', the statistics' and the
collision detector's), to a chooser that runs numba from :data:`NUMBA_FROM` vertices' worth of work
and numpy below (loading numba and its cached kernels costs more than it saves on small shapes). numba itself is imported by the first compiled call, not by ``import
rotflow`` (it would triple the import time): the decorators return stand-ins that, on that call,
compile every kernel declared so far and rebind the stand-ins (and ``prange``) in their modules, so
that numba sees the helpers a kernel calls as dispatchers. ``error_model="numpy"`` everywhere: a
division by zero gives inf or NaN, which the callers check.
"""

from __future__ import annotations

import contextlib
import functools
import importlib.util
import os
import threading
import time
import types

import numpy as np

__all__ = ["HAVE_NUMBA", "pick", "writable", "jit", "pjit", "inline", "prange", "sized", "PARALLEL_FROM", "NUMBA_FROM"]

#: Below this much work (elements, times elements for a sequence) a kernel runs on one core: waking
#: the thread pool costs more than it saves (benchmarks/run.py: two threads win from about 10^4).
PARALLEL_FROM = 8192

#: Under ``ROTFLOW_KERNELS=auto`` (the default) a flow's kernels run on numba from this many vertices
#: (points; points times members for the statistics) and on numpy below: numba's import and cached
#: kernels cost about 0.6 s once per process, which numpy's slower per-vertex work only exceeds from
#: about 2x10^4 vertices (benchmarks/backends.py; docs/performance.md). Not read under ``numba``.
NUMBA_FROM = 20_000

_CHOICE = os.environ.get("ROTFLOW_KERNELS", "").strip().lower() or "auto"
if _CHOICE not in ("auto", "numba", "numpy"):
    raise ImportError(f"ROTFLOW_KERNELS={_CHOICE!r}: expected 'auto', 'numba' or 'numpy'")
#: whether numba kernels are available (installed, and not ``ROTFLOW_KERNELS=numpy``)
HAVE_NUMBA = _CHOICE != "numpy" and importlib.util.find_spec("numba") is not None


def pick(numba_impl, numpy_impl, size=None):
    """The implementation of one computation (both take the same arguments): numpy's without numba;
    numba's when ``size`` is None (the image kernels, whose numpy paths are references) or under
    ``ROTFLOW_KERNELS=numba``; else a chooser by ``size(*args)`` (work in a flow's vertices) against
    :data:`NUMBA_FROM`, read at each call."""
    if not HAVE_NUMBA:
        return numpy_impl
    if size is None or _CHOICE == "numba":
        return numba_impl

    def chosen(*args, **kwargs):
        return (numba_impl if size(*args, **kwargs) >= NUMBA_FROM else numpy_impl)(*args, **kwargs)

    chosen.__name__, chosen.__doc__, chosen.__wrapped__ = numba_impl.__name__, numba_impl.__doc__, numba_impl
    return chosen


def writable(a, dtype=None):
    """``a`` as a C-contiguous, writeable array (a copy only when needed): numba compiles a kernel once
    per argument type, and Fortran order or a read-only flag (``np.broadcast_to``, ``np.load(mmap_mode="r")``)
    would each be another type, another compilation."""
    a = np.ascontiguousarray(a, dtype=dtype)
    return a if a.flags.writeable else a.copy()


_OPTIONS = {
    "jit": dict(cache=True, nogil=True, error_model="numpy"),
    "pjit": dict(cache=True, nogil=True, parallel=True, error_model="numpy"),
    "inline": dict(cache=True, nogil=True, error_model="numpy", inline="always"),
}
_lock = threading.RLock()
_pending: list = []
_watching: list = []


def _prange(*args):
    return range(*args)


class _Lazy:
    """A kernel whose numba dispatcher is made on the first call of any kernel."""

    def __init__(self, f, kind: str):
        self._f, self._kind, self._dispatcher = f, kind, None
        functools.update_wrapper(self, f)
        _pending.append(self)

    def __call__(self, *args, **kwargs):
        return (self._dispatcher or _resolve(self))(*args, **kwargs)

    def __getattr__(self, name):  # dispatcher attributes (py_func, signatures, ...) on request
        if name.startswith("__") or name in ("_f", "_kind", "_dispatcher"):
            raise AttributeError(name)
        return getattr(self._dispatcher or _resolve(self), name)


#: Called with one line of text once a process's compiling has taken :data:`NOTICE_AFTER` seconds (the
#: command line prints it on stderr; the library itself stays silent); see :func:`compiled_seconds`.
compile_notice = None
NOTICE_AFTER = 1.0
_compiles = {"depth": 0, "started": 0.0, "seconds": 0.0, "base": 0.0, "said": False, "timer": None}


def compiled_seconds() -> float:
    """Seconds this process has spent compiling kernels (0 when every kernel came from numba's cache)."""
    with _lock:
        c = _compiles
        return c["seconds"] + (time.monotonic() - c["started"] if c["depth"] else 0.0)


def notice_from_here() -> float:
    """Count compiling for :data:`compile_notice` from now (one command of a longer process); the seconds so far."""
    with _lock:
        _compiles["base"], _compiles["said"] = compiled_seconds(), False
        return _compiles["base"]


def _announce() -> None:
    with _lock:
        said, _compiles["said"] = _compiles["said"], True
    if not said and compile_notice is not None:
        compile_notice("compiling kernels, first run only (numba caches them for later runs) ...")


def _watch_compiles(event) -> None:
    """Time numba's compilations (not its cache loads, which raise no compile event), and announce them once
    they pass :data:`NOTICE_AFTER` seconds: during a long one, or once short ones have added up to it."""
    class Watch(event.Listener):
        def on_start(self, ev):
            with _lock:
                c = _compiles
                if c["depth"] == 0:
                    c["started"] = time.monotonic()
                    if not c["said"] and c["timer"] is None:
                        c["timer"] = threading.Timer(max(0.0, NOTICE_AFTER - (c["seconds"] - c["base"])), _announce)
                        c["timer"].daemon = True
                        c["timer"].start()
                c["depth"] += 1

        def on_end(self, ev):
            late = False
            with _lock:
                c = _compiles
                c["depth"] -= 1
                if c["depth"] == 0:
                    c["seconds"] += time.monotonic() - c["started"]
                    if c["timer"] is not None:
                        c["timer"].cancel()
                        c["timer"] = None
                    late = not c["said"] and c["seconds"] - c["base"] >= NOTICE_AFTER
            if late:
                _announce()

    event.register("numba:compile", Watch())


def _resolve(kernel: _Lazy):
    """Import numba, make the dispatchers of every pending stand-in, and rebind them in their modules."""
    with _lock:
        if kernel._dispatcher is None:
            try:
                import numba
            except ImportError as exc:  # pragma: no cover - depends on the environment
                raise ImportError(f"numba is installed but cannot be imported ({exc}); set ROTFLOW_KERNELS=numpy "
                                  "to run rotflow without it") from exc
            if not _watching:
                from numba.core import event

                _watch_compiles(event)
                _watching.append(True)
            pending = list(_pending)
            for k in pending:
                if k._dispatcher is None:
                    k._dispatcher = numba.njit(**_OPTIONS[k._kind])(k._f)
                    _tolerant(getattr(k._dispatcher, "_cache", None))
            for namespace in {id(k._f.__globals__): k._f.__globals__ for k in pending}.values():
                for name, value in list(namespace.items()):
                    if isinstance(value, _Lazy) and value._dispatcher is not None:
                        namespace[name] = value._dispatcher
                    elif value is _prange:
                        namespace[name] = numba.prange
            del _pending[: len(pending)]
    return kernel._dispatcher


def _tolerant(cache) -> None:
    """A cache that cannot be written (a full disk, a file-size limit) costs a compilation next time,
    not the command: numba would raise the OSError of saving out of the kernel's call."""
    save = getattr(cache, "save_overload", None)
    if save is not None:
        def save_overload(sig, data):
            with contextlib.suppress(OSError):
                save(sig, data)
        cache.save_overload = save_overload


def _plain(f):
    return f


if HAVE_NUMBA:  # pragma: no cover - depends on the environment
    jit = functools.partial(_Lazy, kind="jit")
    pjit = functools.partial(_Lazy, kind="pjit")
    inline = functools.partial(_Lazy, kind="inline")
    prange = _prange
else:  # pragma: no cover
    jit = pjit = inline = _plain
    prange = range


class sized:
    """``sized(arg, times=None)(f)``: ``f`` compiled serial and parallel, run in parallel from
    :data:`PARALLEL_FROM` elements of work (``len`` of positional ``arg``, times ``len`` of ``times``).

    The parallel twin is compiled from a copy of ``f`` under its own name: numba's cache keys an
    entry by qualified name and line, not by options, so the two would otherwise share one entry.
    """

    def __init__(self, arg: int = 0, times: int | None = None):
        self.arg, self.times = arg, times

    def __call__(self, f):
        twin = types.FunctionType(f.__code__, f.__globals__, f.__name__ + "_parallel", f.__defaults__, f.__closure__)
        twin.__qualname__ = f.__qualname__ + "_parallel"
        serial, parallel, arg, times = jit(f), pjit(twin), self.arg, self.times

        def run(*args):
            work = len(args[arg]) * (1 if times is None else max(1, len(args[times])))
            return (parallel if work >= PARALLEL_FROM else serial)(*args)

        run.__name__, run.__doc__, run.__wrapped__ = f.__name__, f.__doc__, f
        return run
