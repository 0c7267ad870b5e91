"""Limits on what a shape file may declare, checked before a library allocates for it.

The libraries behind the readers trust the counts a header declares and allocate for them before
they read any data: a 114-byte legacy VTK file that declares 2e9 points makes VTK ask for 24 GB. So
:func:`rotflow.io.read_shape` runs the format's guard (``Format.guard``), which reads only headers (or streams the file) and refuses, with a
:class:`~rotflow.io.shape.ShapeFileError` naming the count and the file size,

* a count whose data cannot fit in the file (the file is truncated or corrupt), and
* more vertices than the cap in force (:func:`max_vertices`), or more faces or array values than
  the cap implies (:func:`max_faces`, :func:`max_values`).

The per-format header scanners live beside their readers (``check_*`` functions in
:mod:`~rotflow.io.vtk`, :mod:`~rotflow.io.meshfiles`, :mod:`~rotflow.io.arrays`), each registered as its
format's guard; GIfTI is checked inside :func:`~rotflow.io.gifti.read_gifti`, which reads the bytes itself. None of them reads a
file other than the one named.
"""

from __future__ import annotations

import contextvars
import mmap
import os
from pathlib import Path
import stat
from contextlib import contextmanager

from .shape import ShapeFileError

__all__ = [
    "DEFAULT_MAX_VERTICES",
    "ENV_VAR",
    "max_vertices",
    "vertex_cap",
    "max_faces",
    "max_values",
    "max_gifti_bytes",
    "human_bytes",
    "ascii_bytes",
    "check_vertices",
    "check_faces",
    "check_values",
    "check_fits",
    "regular_file",
    "count_in_file",
    "mapped",
]

DEFAULT_MAX_VERTICES = 10_000_000
ENV_VAR = "ROTFLOW_MAX_VERTICES"
_RAISE = f"raise it with --max-vertices or {ENV_VAR}"

# None: no context has set a cap (fall back to the environment, then the default).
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
    """The vertex cap in force.

    Returns
    -------
    int
        The value set by the innermost :func:`vertex_cap`, else the environment variable
        ``ROTFLOW_MAX_VERTICES``, else :data:`DEFAULT_MAX_VERTICES`.

    Raises
    ------
    ValueError
        When ``ROTFLOW_MAX_VERTICES`` is set but is not a positive integer (the message names it).

    Examples
    --------
    >>> DEFAULT_MAX_VERTICES
    10000000
    >>> with vertex_cap(5000):
    ...     max_vertices()
    5000
    """
    cap = _CAP.get()
    if cap is not None:
        return cap
    env = os.environ.get(ENV_VAR)
    if env is None or not env.strip():
        return DEFAULT_MAX_VERTICES
    return _positive(env, f"the environment variable {ENV_VAR}")


@contextmanager
def vertex_cap(n: int):
    """Set the vertex cap for the code inside a ``with`` block (this thread or task only).

    Parameters
    ----------
    n : int
        The largest number of vertices a file may hold; a positive integer. It takes precedence over
        ``ROTFLOW_MAX_VERTICES``; blocks nest, the innermost wins.

    Raises
    ------
    ValueError
        On entering the block, when ``n`` is not a positive integer.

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
    """Faces (or cells, or records of any other element) allowed: 4 x the vertex cap + 1024.

    A closed triangle mesh has about 2 faces per vertex; the constant lets tiny caps still hold
    small meshes.

    Examples
    --------
    >>> with vertex_cap(100):
    ...     max_faces()
    1424
    """
    return 4 * max_vertices() + 1024


def max_values() -> int:
    """Values allowed in one array: 16 x the vertex cap + 4096.

    That holds 16 components per vertex (a 3 x 3 frame needs 9) and the legacy VTK connectivity of
    :func:`max_faces` triangles (4 values each).

    Examples
    --------
    >>> with vertex_cap(100):
    ...     max_values()
    5696
    """
    return 16 * max_vertices() + 4096


def max_gifti_bytes() -> int:
    """Bytes a GIfTI surface may decompress to: 200 per allowed vertex + 64 MB.

    ASCII-encoded vertices with their faces take well under 200 bytes; base64 takes about 45.

    Examples
    --------
    >>> with vertex_cap(1000):
    ...     human_bytes(max_gifti_bytes())
    '67.3 MB'
    """
    return 200 * max_vertices() + (64 << 20)


def human_bytes(n: int | float) -> str:
    """A byte count in user terms: ``"114 bytes"``, ``"24.0 GB"`` (decimal units).

    Parameters
    ----------
    n : int or float
        A number of bytes, >= 0.

    Returns
    -------
    str
        Whole bytes below 1000, else one decimal in kB, MB, GB, TB or PB (powers of 1000).

    Examples
    --------
    >>> human_bytes(114), human_bytes(1500), human_bytes(24e9)
    ('114 bytes', '1.5 kB', '24.0 GB')
    """
    if n < 1000:
        return f"{int(n)} bytes"
    for unit in ("kB", "MB", "GB", "TB", "PB"):
        n /= 1000
        if n < 1000 or unit == "PB":
            return f"{n:.1f} {unit}"
    raise AssertionError("unreachable")


def ascii_bytes(values: int) -> int:
    """The fewest bytes ``values`` numbers take as text: one digit and one separator each.

    The last value may end the file without a separator, hence the ``- 1``.

    Parameters
    ----------
    values : int
        How many numbers an ASCII block declares.

    Returns
    -------
    int
        A lower bound on the bytes they take; 0 for no values.

    Examples
    --------
    >>> ascii_bytes(3), ascii_bytes(0)  # "1 2 3"
    (5, 0)
    """
    return max(0, 2 * values - 1)


def _over(path, n: int, noun: str, limit: int, why: str = "") -> ShapeFileError:
    why = f"{why}; " if why else ""
    return ShapeFileError(path, f"has {n} {noun}, more than the limit of {limit} ({why}{_RAISE})")


def check_vertices(path, n: int, noun: str = "vertices") -> None:
    """Refuse more than :func:`max_vertices` vertices.

    Parameters
    ----------
    path : str or Path
        The file, for the message.
    n : int
        The count the file declares or holds.
    noun : str
        What is counted, for the message (e.g. ``"vertices (triangle corners)"`` for STL).

    Raises
    ------
    ShapeFileError
        When ``n`` is over the cap; the message names the file, the count and the limit, and says
        how to raise it (``--max-vertices`` or ``ROTFLOW_MAX_VERTICES``).

    Examples
    --------
    >>> with vertex_cap(100):
    ...     check_vertices("dense.ply", 101)
    Traceback (most recent call last):
        ...
    rotflow.io.shape.ShapeFileError: dense.ply: has 101 vertices, more than the limit of 100 (raise it with --max-vertices or ROTFLOW_MAX_VERTICES)
    """
    if n > max_vertices():
        raise _over(path, n, noun, max_vertices())


def check_faces(path, n: int, noun: str = "faces") -> None:
    """Refuse more than :func:`max_faces` faces (or cells, or other records).

    Parameters
    ----------
    path : str or Path
        The file, for the message.
    n : int
        The count the file declares or holds.
    noun : str
        What is counted, for the message (e.g. ``"cells"``, ``"'edge' records"``).

    Raises
    ------
    ShapeFileError
        When ``n`` is over the cap; the message names the file, the count and the limit, and says
        how to raise it (``--max-vertices`` or ``ROTFLOW_MAX_VERTICES``).

    Examples
    --------
    >>> with vertex_cap(100):
    ...     check_faces("dense.ply", 1425)
    Traceback (most recent call last):
        ...
    rotflow.io.shape.ShapeFileError: dense.ply: has 1425 faces, more than the limit of 1424 (4 x the vertex limit + 1024; raise it with --max-vertices or ROTFLOW_MAX_VERTICES)
    """
    if n > max_faces():
        raise _over(path, n, noun, max_faces(), "4 x the vertex limit + 1024")


def check_values(path, n: int, noun: str = "values in one array") -> None:
    """Refuse more than :func:`max_values` values in one array.

    Parameters
    ----------
    path : str or Path
        The file, for the message.
    n : int
        The count the file declares or holds.
    noun : str
        What is counted, for the message (e.g. ``"values in array 'frames'"``).

    Raises
    ------
    ShapeFileError
        When ``n`` is over the cap; the message names the file, the count and the limit, and says
        how to raise it (``--max-vertices`` or ``ROTFLOW_MAX_VERTICES``).

    Examples
    --------
    >>> with vertex_cap(100):
    ...     check_values("frames.npz", 5697, "values in array 'frames'")
    Traceback (most recent call last):
        ...
    rotflow.io.shape.ShapeFileError: frames.npz: has 5697 values in array 'frames', more than the limit of 5696 (16 x the vertex limit + 4096; raise it with --max-vertices or ROTFLOW_MAX_VERTICES)
    """
    if n > max_values():
        raise _over(path, n, noun, max_values(), "16 x the vertex limit + 4096")


def check_fits(path, declared: str, detail: str, need: int, available: int, size: int) -> None:
    """Refuse a declaration whose data (``need`` bytes) cannot fit in ``available`` bytes.

    Parameters
    ----------
    path : str or Path
        The file, for the message.
    declared : str
        What the header declares, e.g. ``"2000000000 points"``.
    detail : str
        The bytes it implies in user terms, e.g. ``"24.0 GB of float32"``.
    need, available : int
        Bytes the declaration needs at least, and bytes left for it in the file.
    size : int
        The whole file's size, for the message.

    Raises
    ------
    ShapeFileError
        When ``need > available``: the file is truncated or corrupt, whatever its header says.

    Examples
    --------
    A 114-byte file whose header declares two billion float32 points:

    >>> check_fits("tiny.vtk", "2000000000 points", "24.0 GB of float32", 24_000_000_000, 60, 114)
    Traceback (most recent call last):
        ...
    rotflow.io.shape.ShapeFileError: tiny.vtk: declares 2000000000 points (24.0 GB of float32) but the file holds 114 bytes (60 bytes after its header); truncated or corrupt
    >>> check_fits("tiny.vtk", "3 points", "36 bytes of float32", 36, 60, 114)  # fits: no error
    """
    if need > available:
        held = human_bytes(size) + (f" ({human_bytes(available)} after its header)" if available < size else "")
        raise ShapeFileError(path, f"declares {declared} ({detail}) but the file holds {held}; truncated or corrupt")


def count_in_file(path, *needles: bytes, line_start: bool = True, chunk: int = 1 << 22) -> list[int]:
    """How often each byte string occurs in the file (by default only at the start of a line).

    Streams the file in chunks, so memory stays at ``chunk`` bytes whatever its size. At a line
    start means after a ``b"\\n"`` or at the very start of the file. The byte strings to count are
    the positional arguments ``*needles`` (bytes, one count each).

    Parameters
    ----------
    path : str or Path
        The file.
    line_start : bool
        Count only occurrences at the start of a line (as a ``v`` line of an OBJ file); False counts
        every occurrence.
    chunk : int
        Bytes read at a time.

    Returns
    -------
    list of int
        One count per needle, in their order. Occurrences of one needle do not overlap.

    Examples
    --------
    >>> import tempfile
    >>> from pathlib import Path
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     obj = Path(tmp, "tri.obj")
    ...     _ = obj.write_text("# a triangle\\nv 0 0 0\\nv 1 0 0\\nv 0 1 0\\nf 1 2 3\\n")
    ...     print(count_in_file(obj, b"v ", b"f ", b"#"), count_in_file(obj, b"0", line_start=False))
    [3, 1, 1] [7]
    """
    patterns = [b"\n" + n if line_start else n for n in needles]
    counts = [0] * len(needles)
    tails = [b"\n"] * len(needles)  # as if a newline preceded the file
    with open(path, "rb") as fh:
        while block := fh.read(chunk):
            for i, pattern in enumerate(patterns):
                # keep len(pattern) - 1 bytes of the previous chunk: a match can straddle two
                # chunks, and none fits in so short a tail, so nothing is counted twice
                buf = tails[i] + block
                counts[i] += buf.count(pattern)
                tails[i] = buf[len(buf) - len(pattern) + 1 :]
    return counts


@contextmanager
def mapped(path):
    """The file's bytes as a read-only ``mmap`` (pages are read on demand, never copied).

    A context manager: the map and the file are closed on leaving the block.

    Parameters
    ----------
    path : str or Path
        A regular, non-empty file (``mmap`` cannot map an empty one: ValueError).

    Examples
    --------
    >>> import tempfile
    >>> from pathlib import Path
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     path = Path(tmp, "head.vtk")
    ...     _ = path.write_bytes(b"# vtk DataFile Version 4.2\\n")
    ...     with mapped(path) as mm:
    ...         print(len(mm), mm.find(b"Version"), mm[:5])
    27 15 b'# vtk'
    """
    with open(path, "rb") as fh, mmap.mmap(fh.fileno(), 0, access=mmap.ACCESS_READ) as mm:
        yield mm


def regular_file(path) -> Path:
    """``path`` as a Path if it is a regular file (links followed); else a ShapeFileError.

    A FIFO, device or socket is refused before anything opens it: reading a FIFO blocks until some
    other process writes to it, and ``/dev/zero`` never ends.

    Parameters
    ----------
    path : str or Path
        The file to be read.

    Returns
    -------
    Path
        ``path``, as a Path.

    Raises
    ------
    ShapeFileError
        "no such file", "is a folder, not a shape file", "is not a regular file (a FIFO, device or
        socket)", or "cannot be read" with the system's reason (permission denied, ...).

    Examples
    --------
    >>> import tempfile
    >>> from pathlib import Path
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     path = Path(tmp, "curve.csv")
    ...     _ = path.write_text("x,y\\n0,0\\n")
    ...     print(regular_file(path) == path)
    ...     for bad in (Path(tmp), Path(tmp, "missing.csv")):
    ...         try:
    ...             regular_file(bad)
    ...         except ShapeFileError as exc:
    ...             print(exc.problem)
    True
    is a folder, not a shape file
    no such file
    """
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
