"""Process hygiene shared by the front ends: signals that clean up, third-party logs kept quiet."""

from __future__ import annotations

import contextlib
import logging
import signal
import threading

__all__ = ["Terminated", "terminate_on_signals", "quiet_process", "signals_held", "raise_pending_signal"]


class Terminated(BaseException):
    """SIGTERM, raised so that every temporary output is removed on the way out."""


#: signals whose exception was raised but may not have propagated (see :func:`raise_pending_signal`)
_pending: list[int] = []


def terminate_on_signals():
    """Make SIGTERM raise :class:`Terminated` (once; a second one during clean-up is ignored), and
    SIGINT raise KeyboardInterrupt as Python's own handler does; both are remembered.

    Python cannot propagate an exception raised inside a destructor (it prints "Exception ignored
    in ... __del__" and goes on): a Ctrl-C that lands while VTK's objects are freed is lost that way,
    and the run would finish as if never interrupted. Remembered, it is raised again by
    :func:`raise_pending_signal`, which the atomic writer calls before it renames its outputs.

    Returns the previous handlers ``(sigterm, sigint)``, or None outside the main thread (where
    signals cannot be set).
    """
    def handler(signum, frame):
        signal.signal(signal.SIGTERM, signal.SIG_IGN)
        _pending.append(signum)
        raise Terminated()

    def interrupt(signum, frame):
        _pending.append(signum)
        raise KeyboardInterrupt

    _pending.clear()
    try:
        term = signal.signal(signal.SIGTERM, handler)
        if signal.getsignal(signal.SIGINT) is not signal.default_int_handler:
            return term, None  # someone else's Ctrl-C handling: left as it is
        return term, signal.signal(signal.SIGINT, interrupt)
    except ValueError:
        return None


def raise_pending_signal() -> None:
    """Raise again the KeyboardInterrupt or :class:`Terminated` of a signal that came since
    :func:`terminate_on_signals` and may have been swallowed (in a destructor); a no-op otherwise.

    Raises
    ------
    KeyboardInterrupt, Terminated
        For a pending SIGINT, SIGTERM.
    """
    if _pending:
        signum = _pending[-1]
        _pending.clear()
        raise Terminated() if signum == signal.SIGTERM else KeyboardInterrupt


@contextlib.contextmanager
def signals_held():
    """SIGINT and SIGTERM held back for the duration; a signal that came runs its Python handler on exit.

    For what must not be cut half-way: renaming a run's outputs into place
    (:func:`rotflow.io.atomic_paths`), and loading VTK's modules, which run Python callbacks from C++
    while they load (a KeyboardInterrupt raised inside one crashed the process with SIGSEGV, or was
    cleared so that the Ctrl-C was lost). Ctrl-C still raises KeyboardInterrupt, afterwards. Only the
    main thread can set handlers; elsewhere (and for signals without a Python handler) this does
    nothing. Nested holds hand the signal outwards and it runs once, at the outermost exit.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    got, old = [], {}

    def defer(signum, frame):
        got.append((signum, frame))

    for sig in (signal.SIGINT, signal.SIGTERM):
        handler = signal.getsignal(sig)
        if callable(handler):  # Python's KeyboardInterrupt, rotflow's SIGTERM; not SIG_IGN / SIG_DFL
            old[sig] = handler
            signal.signal(sig, defer)
    try:
        yield
    finally:
        for sig, handler in old.items():
            signal.signal(sig, handler)
        if got:
            signum, frame = got[0]
            old[signum](signum, frame)


def quiet_process() -> None:
    """Keep third-party log lines (VTK, dask, Python's last-resort logger) off the terminal."""
    root = logging.getLogger()
    if not any(isinstance(h, logging.NullHandler) for h in root.handlers):
        root.addHandler(logging.NullHandler())  # Python's last-resort handler would print to stderr
    try:
        with signals_held():  # a Ctrl-C while VTK loads: raised after it has loaded
            from vtkmodules.vtkCommonCore import vtkLogger

        vtkLogger.SetStderrVerbosity(vtkLogger.VERBOSITY_OFF)
    except ImportError:
        pass
