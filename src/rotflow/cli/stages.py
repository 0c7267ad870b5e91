"""The stages of a run, timed for a listener: ``begin(doing, done)`` opens a leaf that ends where the next begins (or
with ``.end(detail)``), ``with stage(...)`` holds those begun inside; with no listener a stage records nothing."""

from __future__ import annotations

import threading
from contextlib import contextmanager
from time import perf_counter

_state = threading.local()  # .listener, .open (the stack of open stages; a leaf on top, if any)


class Stage:
    """One stage: ``doing`` ("reading a.vtk", for the status line), ``done`` ("read a.vtk", for ``-v``),
    ``detail`` (what ``end`` was given), ``depth`` (how many stages hold it), ``status`` (False when
    its code draws its own progress bar), ``started`` and, once ended, ``seconds`` and ``failed``."""

    def __init__(self, doing: str, done: str | None = None, *, leaf: bool = True, depth: int = 0, status: bool = True):
        self.doing, self.done, self.leaf, self.depth, self.status = doing, done or doing, leaf, depth, status
        self.detail: str | None = None
        self.started = perf_counter()
        self.seconds: float | None = None
        self.failed = False

    def end(self, detail: str | None = None, *, failed: bool = False) -> "Stage":
        """End the stage (once) with what it found, and the stages begun inside it; tell the listener."""
        if self.seconds is not None:
            return self
        if detail is not None:
            self.detail = detail
        self.seconds, self.failed = perf_counter() - self.started, failed
        opened = getattr(_state, "open", None)
        if opened and self in opened:
            while opened and (top := opened.pop()) is not self:
                top.end(failed=failed)
        if getattr(_state, "listener", None) is not None:
            _state.listener.end(self)
        return self


class _Nothing(Stage):
    def end(self, detail=None, *, failed=False):
        return self


def _open(doing: str, done: str | None, leaf: bool, status: bool = True) -> Stage:
    if getattr(_state, "listener", None) is None:
        return _Nothing(doing, done)
    opened = _state.open
    while opened and opened[-1].leaf:  # a leaf ends where the next stage begins
        opened[-1].end()
    s = Stage(doing, done, leaf=leaf, depth=len(opened), status=status)
    opened.append(s)
    _state.listener.begin(s)
    return s


def begin(doing: str, done: str | None = None, *, status: bool = True) -> Stage:
    """Begin a leaf stage (``status=False``: its caller draws its own bar); end it with what it found."""
    return _open(doing, done, leaf=True, status=status)


@contextmanager
def stage(doing: str, done: str | None = None):
    """A stage around a block (failed if the block raises); the stages begun inside end before it."""
    s = _open(doing, done, leaf=False)
    try:
        yield s
    except BaseException:
        s.end(failed=True)
        raise
    s.end()


@contextmanager
def listening(listener):
    """Tell ``listener`` of the stages begun in this thread inside the block; those still open end
    with it (failed if it raised)."""
    previous = getattr(_state, "listener", None), getattr(_state, "open", None)
    _state.listener, _state.open = listener, []
    failed = False
    try:
        yield listener
    except BaseException:
        failed = True
        raise
    finally:
        while _state.open:
            _state.open[0].end(failed=failed)
        _state.listener, _state.open = previous
