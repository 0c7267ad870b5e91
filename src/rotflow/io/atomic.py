"""Outputs that are complete or absent: written under a temporary name, renamed when done.

An existing output is refused unless ``force``; an input is never written to, not even with force.
"""

from __future__ import annotations

import os
import shutil
from contextlib import contextmanager
from pathlib import Path

__all__ = ["OutputError", "check_output", "atomic_paths"]


class OutputError(ValueError):
    """An output that must not be written (it exists, or it is an input)."""


def _same(a: Path, b: Path) -> bool:
    try:
        return a.exists() and b.exists() and os.path.samefile(a, b)
    except OSError:
        return False


def check_output(path, *, force: bool = False, inputs=()) -> Path:
    """Raise OutputError if ``path`` is an input, or exists and ``force`` is False."""
    p = Path(path)
    for src in inputs:
        s = Path(src)
        if _same(p, s) or p.resolve() == s.resolve():
            raise OutputError(f"{p}: refusing to write over an input file")
        if p.exists() and p.is_dir() and s.resolve().is_relative_to(p.resolve()):
            raise OutputError(f"{p}: refusing to replace a folder that holds an input file ({s})")
    if p.exists() and not force:
        raise OutputError(f"{p}: exists already; pass --force to replace it")
    return p


def _remove(p: Path) -> None:
    if p.is_dir() and not p.is_symlink():
        shutil.rmtree(p)
    elif p.exists() or p.is_symlink():
        p.unlink()


@contextmanager
def atomic_paths(*paths, force: bool = False, inputs=()):
    """Yield temporary siblings of ``paths``; on success rename them into place, in order.

    Use one temporary per final path (a file or a folder). If the body raises, every temporary is
    removed and no final path is touched. With several paths the last is renamed last, so a
    complete last file (a ``.pvd`` index) implies complete data before it.
    """
    finals = [check_output(p, force=force, inputs=inputs) for p in paths]
    temps = []
    for f in finals:
        f.parent.mkdir(parents=True, exist_ok=True)
        # keep the suffixes: writers choose the format from them
        temps.append(f.with_name(f".{f.stem}.partial-{os.getpid()}{''.join(f.suffixes[-2:]) if f.suffix else ''}"))
    for t in temps:
        _remove(t)
    try:
        yield temps
    except BaseException:
        for t in temps:
            _remove(t)
        raise
    for t, f in zip(temps, finals):
        if not (t.exists() or t.is_symlink()):
            raise OutputError(f"{f}: nothing was written")
        if f.exists():
            _remove(f)
        os.replace(t, f)
