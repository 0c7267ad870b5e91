"""What a command shows on stderr while it works (docs/cli.md): with ``-v`` a line per ended stage and the total; on a
terminal without ``--quiet`` or ``--json`` a status line naming the running stage, and tqdm bars."""

from __future__ import annotations

import shutil
import sys
from contextlib import contextmanager, redirect_stdout, suppress
from time import perf_counter


def say(line: str) -> None:
    """``line`` on stderr, if it can be written there: what is only said never fails a command."""
    with suppress(OSError, ValueError):  # stderr closed (2>&-) or gone: what is said is not worth the command
        if sys.stderr is not None:
            print(line, file=sys.stderr, flush=True)


class Display:
    """The listener of a command's stages and the owner of its bars (see the module notes)."""

    def __init__(self, *, verbose: bool = False, status: bool = False):
        self.verbose, self.status = verbose, status
        self.running: list = []  # the open stages, innermost last
        self.bar = None  # the open counted bar: (tqdm, its stage)
        self.drawn = 0  # characters of the status line on the screen
        self.started = perf_counter()

    def begin(self, stage) -> None:
        self._close_bar()
        self.running.append(stage)
        self._draw()

    def end(self, stage) -> None:
        if self.bar is not None and self.bar[1] is stage:
            self._close_bar()
        if stage in self.running:
            self.running.remove(stage)
        self._erase()
        if self.verbose and not stage.failed:
            detail = f" ({stage.detail})" if stage.detail else ""
            say(f"rotflow: {'  ' * stage.depth}{stage.done}{detail} in {stage.seconds:.2f} s")
        self._draw()

    def counter(self, total: int, desc: str, unit: str = "frame"):
        """``update(n)`` of a tqdm bar opened at its first call (None off a terminal), closed when this stage ends."""
        if not self.status:
            return None
        try:
            from tqdm import tqdm
        except ImportError:
            return None
        owner, mine = (self.running[-1] if self.running else None), []

        def update(n=1):
            if not mine:
                self._close_bar()
                self._erase()
                mine.append(tqdm(total=total, desc=desc, unit=unit, leave=False))
                self.bar = (mine[0], owner)
            if self.bar is not None and self.bar[0] is mine[0]:
                mine[0].update(n)

        return update

    def close(self, failed: bool = False) -> None:
        """Close the bar, erase the line and, with ``-v``, say the total time."""
        self._close_bar()
        self._erase()
        if self.verbose and not failed:
            say(f"rotflow: done in {perf_counter() - self.started:.2f} s")

    def _close_bar(self) -> None:
        if self.bar is not None:
            self.bar[0].close()
            self.bar = None

    def _erase(self) -> None:
        if self.drawn and sys.stderr is not None:
            sys.stderr.write("\r" + " " * self.drawn + "\r")
            sys.stderr.flush()
        self.drawn = 0

    def _draw(self) -> None:
        self._erase()
        if not (self.status and self.running and self.running[-1].status and self.bar is None and sys.stderr is not None):
            return  # off a terminal, a bar is shown, or the innermost stage draws its own
        text = f"rotflow: {self.running[-1].doing} ..."[:max(20, shutil.get_terminal_size((80, 24)).columns - 1)]
        sys.stderr.write("\r" + text)
        sys.stderr.flush()
        self.drawn = len(text)


class _Erasing:
    """stdout that erases the status line before the command prints its results on the same terminal."""

    def __init__(self, out, display):
        self._out, self._display = out, display

    def write(self, text):
        self._display._erase()
        return self._out.write(text)

    def __getattr__(self, name):
        return getattr(self._out, name)


@contextmanager
def displayed(args):
    """The :class:`Display` of a command (``args.display``), listening to its stages."""
    from .stages import listening

    status = not getattr(args, "quiet", False) and sys.stderr is not None and sys.stderr.isatty() and not getattr(args, "json", False)
    display = args.display = Display(verbose=bool(getattr(args, "verbose", False)), status=status)
    failed = True
    try:
        with listening(display), redirect_stdout(_Erasing(sys.stdout, display) if status else sys.stdout):
            yield display
        failed = False
    finally:
        display.close(failed=failed)


@contextmanager
def compile_notices(args):
    """Say on stderr when a first run compiles kernels for more than a second, and how long it took (not with ``--quiet``)."""
    from .._kernels import backend

    if getattr(args, "quiet", False):
        yield
        return

    def notice(text: str) -> None:  # on a line of its own: the status line erased first
        args.display._erase()
        say(f"rotflow: {text}")

    before = backend.notice_from_here()  # this command's compiling only (main may run in a longer process)
    backend.compile_notice = notice
    try:
        yield
    finally:
        backend.compile_notice = None
        seconds = backend.compiled_seconds() - before
        if seconds >= backend.NOTICE_AFTER:
            notice(f"kernels compiled in {seconds:.1f} s; later runs load them from numba's cache")
