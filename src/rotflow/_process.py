"""Process hygiene shared by the front ends: signals that clean up, third-party logs kept quiet."""

from __future__ import annotations

import contextlib
import logging
import signal
import threading

__all__ = ["Terminated", "terminate_on_signals", "quiet_process", "signals_held", "raise_pending_signal"]


class Terminated(BaseException):
    """SIGTERM, raised so that every temporary output is removed on the way out."""


_pending: list[int] = []  # signals whose exception was raised but may have been swallowed


def terminate_on_signals():
    """Make SIGTERM raise :class:`Terminated` (a second one is ignored) and SIGINT KeyboardInterrupt,
    both remembered: Python drops an exception raised inside a destructor (a Ctrl-C that lands while
    VTK frees an object), so the atomic writer asks :func:`raise_pending_signal` before it renames.
    SIGINT is left alone when someone else handles it. Returns the previous handlers ``(sigterm,
    sigint or None)``, or None outside the main thread."""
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
            return term, None
        return term, signal.signal(signal.SIGINT, interrupt)
    except ValueError:
        return None


def raise_pending_signal() -> None:
    """Raise again the KeyboardInterrupt or :class:`Terminated` of a signal that came since
    :func:`terminate_on_signals` and may have been swallowed; a no-op otherwise."""
    if _pending:
        signum = _pending[-1]
        _pending.clear()
        raise Terminated() if signum == signal.SIGTERM else KeyboardInterrupt


@contextlib.contextmanager
def signals_held():
    """Hold SIGINT and SIGTERM back for the block and run their Python handler after it: for what must
    not be cut half-way (renaming outputs into place; loading VTK's modules, whose C++ callbacks
    crashed or lost a KeyboardInterrupt raised inside them). Main thread only; nested holds hand the
    signal outwards, where it runs once."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    got, old = [], {}
    for sig in (signal.SIGINT, signal.SIGTERM):
        handler = signal.getsignal(sig)
        if callable(handler):  # Python's KeyboardInterrupt, rotflow's SIGTERM; not SIG_IGN / SIG_DFL
            old[sig] = handler
            signal.signal(sig, lambda signum, frame: got.append((signum, frame)))
    try:
        yield
    finally:
        for sig, handler in old.items():
            signal.signal(sig, handler)
        if got:
            old[got[0][0]](*got[0])


def quiet_process() -> None:
    """Keep third-party log lines (VTK, dask, Python's last-resort logger) off the terminal."""
    root = logging.getLogger()
    if not any(isinstance(h, logging.NullHandler) for h in root.handlers):
        root.addHandler(logging.NullHandler())  # Python's last-resort handler would print to stderr
    with contextlib.suppress(ImportError):
        with signals_held():  # a Ctrl-C while VTK loads: raised after it has loaded
            from vtkmodules.vtkCommonCore import vtkLogger

        vtkLogger.SetStderrVerbosity(vtkLogger.VERBOSITY_OFF)
