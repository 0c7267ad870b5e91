"""Process hygiene shared by the front ends: signals that clean up, third-party logs kept quiet."""

from __future__ import annotations

import logging
import signal

__all__ = ["Terminated", "terminate_on_signals", "quiet_process"]


class Terminated(BaseException):
    """SIGTERM, raised so that every temporary output is removed on the way out."""


def terminate_on_signals():
    """Make SIGTERM raise :class:`Terminated` (once; a second one during clean-up is ignored).

    Returns the previous handler, or None outside the main thread (where signals cannot be set).
    """
    def handler(signum, frame):
        signal.signal(signal.SIGTERM, signal.SIG_IGN)
        raise Terminated()

    try:
        return signal.signal(signal.SIGTERM, handler)
    except ValueError:
        return None


def quiet_process() -> None:
    """Keep third-party log lines (VTK, dask, Python's last-resort logger) off the terminal."""
    root = logging.getLogger()
    if not any(isinstance(h, logging.NullHandler) for h in root.handlers):
        root.addHandler(logging.NullHandler())  # Python's last-resort handler would print to stderr
    try:
        from vtkmodules.vtkCommonCore import vtkLogger

        vtkLogger.SetStderrVerbosity(vtkLogger.VERBOSITY_OFF)
    except ImportError:
        pass
