"""Silence third-party readers and writers: what they print, log or warn never reaches the user.

meshio prints its complaints on stdout before calling ``sys.exit``; VTK writes warnings from C++
straight to file descriptor 2; pyvista falls back to meshio. rotflow reports one line of its own
instead, so inside :func:`silenced` both descriptors (and Python's ``sys.stdout``/``sys.stderr``)
point at a scratch file, whose text is kept for that one line.
"""

from __future__ import annotations

import contextlib
import io
import os
import sys
import tempfile
import warnings

__all__ = ["silenced", "Captured"]


class Captured:
    """What the silenced code printed (its last non-empty line is the most useful)."""

    text = ""

    @property
    def last_line(self) -> str:
        lines = [ln.strip() for ln in self.text.splitlines() if ln.strip()]
        return lines[-1][:160] if lines else ""


@contextlib.contextmanager
def silenced():
    """Redirect fds 1 and 2, ``sys.stdout``, ``sys.stderr`` and warnings for the duration."""
    captured = Captured()
    py = io.StringIO()
    saved = []
    with tempfile.TemporaryFile(mode="w+b") as scratch:
        try:
            for fd in (1, 2):
                try:
                    saved.append((fd, os.dup(fd)))
                except OSError:  # no such descriptor (a daemon): nothing to redirect
                    continue
                os.dup2(scratch.fileno(), fd)
            with contextlib.redirect_stdout(py), contextlib.redirect_stderr(py), warnings.catch_warnings():
                warnings.simplefilter("ignore")
                yield captured
        finally:
            for stream in (sys.__stdout__, sys.__stderr__):
                with contextlib.suppress(AttributeError, ValueError, OSError):
                    stream.flush()
            for fd, copy in saved:
                os.dup2(copy, fd)
                os.close(copy)
            scratch.seek(0)
            captured.text = py.getvalue() + scratch.read(1 << 16).decode("utf-8", "replace")
