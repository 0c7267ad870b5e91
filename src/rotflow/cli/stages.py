"""The stages of a run (reading a file, building a flow, writing the output), timed for a listener.

The pipeline marks where a stage begins in one line, ``begin("reading a.vtk", done="read a.vtk")``,
and may end it with what it found (``.end("40962 vertices")``); a stage left open ends where the
next one begins, or with the stage around it. ``with stage(...)`` opens a stage that stays open
around the stages begun inside it. Nothing is recorded unless a listener is :func:`listening`
(the command line's ``-v`` lines and its status line): for the library a stage costs one call.

A listener has two methods, ``begin(stage)`` and ``end(stage)``; a :class:`Stage` has ``doing``
("reading a.vtk"), ``done`` ("read a.vtk"), ``detail`` (what ``end`` was given), ``depth`` (how
many stages hold it), ``status`` (False when the code that runs it draws its own progress bar),
``started`` and, once ended, ``seconds`` and ``failed``.
"""

from __future__ import annotations

import threading
from contextlib import contextmanager
from time import perf_counter

__all__ = ["Stage", "begin", "stage", "listening"]

_state = threading.local()  # .listener, .open (the stack of open stages; a leaf on top, if any)


class Stage:
    """One stage of a run: what it does, how long it took (see the module notes).

    Parameters
    ----------
    doing : str
        What the stage does, as a status line says it ("building the rotational flow").
    done : str, optional
        What it did, as the ``-v`` line says it ("built the rotational flow"); default ``doing``.
    leaf : bool
        A stage begun by :func:`begin`, ended by the next one (False: a :func:`stage` block).
    depth : int
        How many open stages hold it.
    status : bool
        Whether a status line may show it (False: its code draws a progress bar of its own).

    Examples
    --------
    >>> s = Stage("reading a.vtk", "read a.vtk")
    >>> s.end("12 vertices") is s, s.detail, s.seconds >= 0, s.failed
    (True, '12 vertices', True, False)
    """

    def __init__(self, doing: str, done: str | None = None, *, leaf: bool = True, depth: int = 0, status: bool = True):
        self.doing, self.done, self.leaf, self.depth, self.status = doing, done or doing, leaf, depth, status
        self.detail: str | None = None
        self.started = perf_counter()
        self.seconds: float | None = None
        self.failed = False

    def end(self, detail: str | None = None, *, failed: bool = False) -> "Stage":
        """End the stage (once: later calls do nothing) and tell the listener.

        Parameters
        ----------
        detail : str, optional
            What the stage found, for the ``-v`` line ("40962 vertices").
        failed : bool
            Whether it ended by an error.

        Returns
        -------
        Stage
            The stage itself.

        Examples
        --------
        >>> Stage("writing out.vtk").end().seconds < 1
        True
        """
        if self.seconds is not None:
            return self
        if detail is not None:
            self.detail = detail
        self.seconds, self.failed = perf_counter() - self.started, failed
        opened = getattr(_state, "open", None)
        if opened and self in opened:
            while opened:  # the stages begun inside it end with it
                top = opened.pop()
                if top is not self:
                    top.end(failed=failed)
                else:
                    break
        listener = getattr(_state, "listener", None)
        if listener is not None:
            listener.end(self)
        return self


class _Nothing(Stage):
    """The stage :func:`begin` returns when nobody listens: ending it records nothing."""

    def end(self, detail=None, *, failed=False):
        return self


def _open(doing: str, done: str | None, leaf: bool, status: bool = True) -> Stage:
    listener = getattr(_state, "listener", None)
    if listener is None:
        return _Nothing(doing, done)
    opened = _state.open
    while opened and opened[-1].leaf:  # a leaf ends where the next stage begins
        opened[-1].end()
    s = Stage(doing, done, leaf=leaf, depth=len(opened), status=status)
    opened.append(s)
    listener.begin(s)
    return s


def begin(doing: str, done: str | None = None, *, status: bool = True) -> Stage:
    """Begin a stage; it ends with :meth:`Stage.end`, the next stage begun, or its holder.

    Parameters
    ----------
    doing : str
        What it does ("reading a.vtk").
    done : str, optional
        What it did, for the ``-v`` line ("read a.vtk"); default ``doing``.
    status : bool
        False when the caller draws its own progress bar for it (no status line then).

    Returns
    -------
    Stage
        The stage, to end with what was found.

    Examples
    --------
    >>> class Say:
    ...     def begin(self, s): print("begin", s.doing)
    ...     def end(self, s): print("end", s.done, s.detail)
    >>> with listening(Say()):
    ...     s = begin("reading a.vtk", "read a.vtk")
    ...     _ = s.end("12 vertices")
    ...     _ = begin("writing b.vtk", "wrote b.vtk")  # ends when the listening ends
    begin reading a.vtk
    end read a.vtk 12 vertices
    begin writing b.vtk
    end wrote b.vtk None
    >>> begin("reading a.vtk").end().seconds is None  # nobody listens: nothing is timed
    True
    """
    return _open(doing, done, leaf=True, status=status)


@contextmanager
def stage(doing: str, done: str | None = None):
    """A stage around a block: the stages begun inside it end before it does.

    Parameters
    ----------
    doing : str
        What it does ("building the rotational flow").
    done : str, optional
        What it did ("built the rotational flow"); default ``doing``.

    Yields
    ------
    Stage
        The stage (``end`` it early with a detail if the block knows one).

    Examples
    --------
    >>> class Say:
    ...     def begin(self, s): print("  " * s.depth + "begin " + s.doing)
    ...     def end(self, s): print("  " * s.depth + "end " + s.done)
    >>> with listening(Say()):
    ...     with stage("building the flow", "built the flow"):
    ...         _ = begin("reading key.vtk", "read key.vtk")
    begin building the flow
      begin reading key.vtk
      end read key.vtk
    end built the flow
    """
    s = _open(doing, done, leaf=False)
    try:
        yield s
    except BaseException:
        s.end(failed=True)
        raise
    s.end()


@contextmanager
def listening(listener):
    """Tell ``listener`` of the stages begun in this thread inside the block.

    Parameters
    ----------
    listener : object
        With ``begin(stage)`` and ``end(stage)``.

    Yields
    ------
    listener
        The listener; the stages still open when the block ends are ended then (as failed if
        the block raised).

    Examples
    --------
    >>> class Count:
    ...     n = 0
    ...     def begin(self, s): self.n += 1
    ...     def end(self, s): pass
    >>> with listening(Count()) as counter:
    ...     _ = begin("one"), begin("two")
    >>> counter.n
    2
    """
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
