"""The vertex cap and the checks the readers run with it (the numbers are in :mod:`rotflow.limits`): a count
over the cap or a declared size the file cannot hold is a one-line ShapeFileError. Which formats need a
pre-read guard, and why, is measured in docs/safety.md. Nothing here imports a format module.
"""

from __future__ import annotations

import contextvars
import mmap
import os
import stat
from contextlib import contextmanager
from pathlib import Path

from .. import limits as L
from .shape import ShapeFileError

__all__ = ["max_vertices", "vertex_cap"]

_RAISE = f"raise it with --max-vertices or {L.VERTICES_ENV}"
_CAP: contextvars.ContextVar[int | None] = contextvars.ContextVar("rotflow_max_vertices", default=None)


def _positive(value, what: str) -> int:
    try:
        n = int(str(value).strip())
    except ValueError:
        n = 0
    if n <= 0:
        raise ValueError(f"{what} must be a positive integer, got {value!r}")
    return n


def max_vertices() -> int:
    """The vertex cap in force: the innermost :func:`vertex_cap`, else ``ROTFLOW_MAX_VERTICES``, else 10,000,000.

    A ValueError names ``ROTFLOW_MAX_VERTICES`` when it is set but not a positive integer.

    Examples
    --------
    >>> with vertex_cap(5000):
    ...     max_vertices()
    5000
    """
    cap = _CAP.get()
    if cap is not None:
        return cap
    env = os.environ.get(L.VERTICES_ENV)
    if env is None or not env.strip():
        return L.MAX_VERTICES
    return _positive(env, f"the environment variable {L.VERTICES_ENV}")


@contextmanager
def vertex_cap(n: int):
    """Set the vertex cap for the code inside a ``with`` block (this thread or task; the innermost wins).

    Parameters
    ----------
    n : int
        The largest number of vertices a file may hold (a positive integer, else ValueError on entering).

    Examples
    --------
    >>> with vertex_cap(100):
    ...     with vertex_cap(20):
    ...         print(max_vertices())
    ...     print(max_vertices())
    20
    100
    >>> with vertex_cap(0):
    ...     pass
    Traceback (most recent call last):
        ...
    ValueError: the vertex cap must be a positive integer, got 0
    """
    token = _CAP.set(_positive(n, "the vertex cap"))
    try:
        yield
    finally:
        _CAP.reset(token)


def max_faces() -> int:
    """Faces (cells, records of any other element) allowed: 4 x the vertex cap + 1024."""
    return L.FACES_PER_VERTEX * max_vertices() + L.FACES_SLACK


def max_values() -> int:
    """Values allowed in one array: 16 x the vertex cap + 4096 (16 components a vertex; legacy VTK
    connectivity of :func:`max_faces` triangles takes 4 values each)."""
    return L.VALUES_PER_VERTEX * max_vertices() + L.VALUES_SLACK


def max_gifti_bytes() -> int:
    """Bytes a GIfTI surface may decompress to: 200 per allowed vertex + 64 MB."""
    return L.GIFTI_BYTES_PER_VERTEX * max_vertices() + L.GIFTI_BYTES_SLACK


def human_bytes(n: int | float) -> str:
    """A byte count in user terms: ``"114 bytes"``, else one decimal in kB ... PB (powers of 1000: ``"24.0 GB"``)."""
    if n < 1000:
        return f"{int(n)} bytes"
    for unit in ("kB", "MB", "GB", "TB", "PB"):
        n /= 1000
        if n < 1000 or unit == "PB":
            return f"{n:.1f} {unit}"
    raise AssertionError("unreachable")


def ascii_bytes(values: int) -> int:
    """The fewest bytes ``values`` numbers take as text: a digit and a separator each, but the last."""
    return max(0, 2 * values - 1)


def _over(path, n: int, noun: str, limit: int, why: str = "") -> ShapeFileError:
    why = f"{why}; " if why else ""
    return ShapeFileError(path, f"has {n} {noun}, more than the limit of {limit} ({why}{_RAISE})")


def check_vertices(path, n: int, noun: str = "vertices") -> None:
    """Refuse ``n`` ``noun`` over :func:`max_vertices`, naming the file, the count, the limit and how to raise it."""
    if n > max_vertices():
        raise _over(path, n, noun, max_vertices())


def check_faces(path, n: int, noun: str = "faces") -> None:
    """Refuse ``n`` faces (cells, records) over :func:`max_faces`, as :func:`check_vertices`."""
    if n > max_faces():
        raise _over(path, n, noun, max_faces(), f"{L.FACES_PER_VERTEX} x the vertex limit + {L.FACES_SLACK}")


def check_values(path, n: int, noun: str = "values in one array") -> None:
    """Refuse ``n`` values in one array over :func:`max_values`, as :func:`check_vertices`."""
    if n > max_values():
        raise _over(path, n, noun, max_values(), f"{L.VALUES_PER_VERTEX} x the vertex limit + {L.VALUES_SLACK}")


def check_fits(path, declared: str, detail: str, need: int, available: int, size: int) -> None:
    """Refuse a declaration whose data need ``need`` bytes where ``available`` are left of the file's ``size``."""
    if need > available:
        held = human_bytes(size) + (f" ({human_bytes(available)} after its header)" if available < size else "")
        raise ShapeFileError(path, f"declares {declared} ({detail}) but the file holds {held}; truncated or corrupt")


def count_in_file(path, *needles: bytes, line_start: bool = True, chunk: int = 1 << 22) -> list[int]:
    """How often each byte string occurs in the file (by default at a line's start), streamed; no overlaps."""
    patterns = [b"\n" + n if line_start else n for n in needles]
    counts = [0] * len(needles)
    tails = [b"\n"] * len(needles)  # as if a newline preceded the file
    with open(path, "rb") as fh:
        while block := fh.read(chunk):
            for i, pattern in enumerate(patterns):
                # a tail of len(pattern) - 1 bytes: a match may straddle chunks, none fits in the tail
                buf = tails[i] + block
                counts[i] += buf.count(pattern)
                tails[i] = buf[len(buf) - len(pattern) + 1 :]
    return counts


@contextmanager
def mapped(path):
    """The (non-empty, regular) file's bytes as a read-only ``mmap``, closed on leaving the block."""
    with open(path, "rb") as fh, mmap.mmap(fh.fileno(), 0, access=mmap.ACCESS_READ) as mm:
        yield mm


def regular_file(path) -> Path:
    """``path`` as a Path if it is a regular file (links followed), else a ShapeFileError; a FIFO, device or
    socket is refused before anything opens it (a FIFO blocks, ``/dev/zero`` never ends)."""
    p = Path(path)
    try:
        st = os.stat(p)
    except FileNotFoundError as exc:
        raise ShapeFileError(p, "no such file") from exc
    except OSError as exc:
        raise ShapeFileError(p, f"cannot be read ({exc.strerror})") from exc
    if stat.S_ISDIR(st.st_mode):
        raise ShapeFileError(p, "is a folder, not a shape file")
    if not stat.S_ISREG(st.st_mode):
        raise ShapeFileError(p, "is not a regular file (a FIFO, device or socket); rotflow reads files")
    return p
