"""Reading and writing shapes, medial models and images, by file format (one record of :func:`formats` each;
docs/cli.md lists them). Readers never reorder or merge vertices; writers are atomic; what a reader keeps
about the shape as a whole is in :attr:`Shape.meta`, which the writer of the same format writes again.
"""

from __future__ import annotations

from pathlib import Path

from .atomic import OutputError, atomic_paths, check_output
from .formats import Format, _key, find, formats, suffixes
from .shape import Shape, ShapeFileError

__all__ = ["Shape", "ShapeFileError", "OutputError", "Format", "formats", "suffixes", "read_shape", "write_shape", "format_of",
           "atomic_paths", "check_output"]


def format_of(path) -> str:
    """The format key of a path, in lower case: its longest shape-format suffix (``.gii.gz``), else its suffix.

    Parameters
    ----------
    path : str or Path
        A file name; the file need not exist.

    Examples
    --------
    >>> format_of("lh.pial.GII.GZ"), format_of("subjects/bladder.VTK"), format_of("README"), format_of("surf/lh.white")
    ('.gii.gz', '.vtk', '', '.white')
    """
    return _key(Path(path).name.lower(), "shape")


def _unknown(p: Path, writing: bool = False) -> ShapeFileError:
    what = format_of(p) or p.name
    if writing:
        return ShapeFileError(p, f"unknown file type '{what}' for writing")
    return ShapeFileError(p, f"unknown file type '{what}' (known: {', '.join(suffixes('shape'))})")


def read_shape(path, *, closed: bool | None = None) -> Shape:
    """Read a shape file; the suffix chooses the format (no suffix: a FreeSurfer surface by its magic number).

    Points come as float64 in the file's order, a mesh's polygons fan-triangulated; declared counts are
    checked against the file's size and :func:`rotflow.io.limits.max_vertices` before reading (docs/safety.md).

    Parameters
    ----------
    path : str or Path
        The file.
    closed : bool, optional
        For 2D curves: whether the curve is closed (default: as the file says, else closed).

    Raises
    ------
    ShapeFileError
        Unknown suffix, unreadable file, counts over the cap, bad faces, non-finite coordinates,
        or anything a reader's library raised; the message names the file.
    ImportError
        When the format's library is missing (the message names the extra).

    Examples
    --------
    >>> try:
    ...     read_shape("notes.docx")
    ... except ShapeFileError as exc:
    ...     print(exc.problem[:30])
    unknown file type '.docx' (kno
    """
    from ._quiet import silenced
    from .limits import max_vertices, regular_file

    p = Path(path)
    fmt = find(p, "shape", sniff=False)
    if fmt is None:
        raise _unknown(p)
    regular_file(p)
    max_vertices()  # a bad ROTFLOW_MAX_VERTICES fails as a setting, before the file
    said = None
    try:
        if format_of(p) == "":  # no suffix: the content decides
            fmt = find(p, "shape")
            if fmt is None:
                raise ShapeFileError(p, "unknown file type: no suffix, and not a FreeSurfer surface (it does not start with "
                                        f"FreeSurfer's magic number); known: {', '.join(suffixes('shape'))}")
        size = p.stat().st_size
        if fmt.guard is not None and size > 0:  # an empty file: the reader says so in its own words
            fmt.guard(p, size)
        with silenced() as said:  # libraries print, log, warn and sys.exit; we say one line
            shape = fmt.reader(p)
    except (ShapeFileError, ImportError):
        raise
    except UnicodeDecodeError as exc:
        raise ShapeFileError(p, "is not a text file") from exc
    except MemoryError as exc:
        raise ShapeFileError(p, "is too large to read into memory") from exc
    except OSError as exc:
        raise ShapeFileError(p, f"cannot be read ({exc.strerror or type(exc).__name__})") from exc
    except (Exception, SystemExit) as exc:
        text = " ".join(str(exc).split())[:160]
        if isinstance(exc, SystemExit) and said is not None and said.last_line:
            text = said.last_line  # meshio says why before it exits
        raise ShapeFileError(p, f"not a readable {format_of(p)} file ({type(exc).__name__}{': ' + text if text else ''})") from exc
    import numpy as np

    bad = ~np.isfinite(shape.points).all(axis=1)
    if bad.any():
        raise ShapeFileError(p, f"has non-finite coordinates (NaN or inf) at vertex {int(np.argmax(bad))}")
    if shape.faces is not None:
        f = shape.faces
        if f.ndim != 2 or f.shape[1] != 3:
            raise ShapeFileError(p, f"faces must be triangles, got an array of shape {f.shape}")
        bad = (f < 0) | (f >= len(shape.points))
        if bad.any():
            k = int(np.argmax(bad.any(axis=1)))
            raise ShapeFileError(p, f"face {k} refers to vertex {int(f[k][bad[k]][0])}, but the vertices are 0 to {len(shape.points) - 1}")
    if shape.kind == "curve" and closed is not None:
        shape.closed = bool(closed)
    shape.path = str(p)
    return shape


def write_shape(path, shape: Shape, *, force: bool = False, inputs=(), binary: bool | None = None) -> Path:
    """Write ``shape`` to ``path`` atomically; the suffix chooses the format.

    Parameters
    ----------
    path : str or Path
        The output.
    shape : Shape
        What to write, to a format that holds its kind (2D curves go to VTK in z = 0).
    force : bool
        Replace an existing regular file at ``path``.
    inputs : iterable of str or Path
        The run's input files, which ``path`` must not be.
    binary : bool, optional
        The encoding, for formats with two (default: the one the shape was read in, else binary
        for VTK and ASCII for PLY and STL).

    Raises
    ------
    ShapeFileError
        An unknown suffix, a format that cannot hold the shape, or ``binary`` for one encoding.
    OutputError
        ``path`` may not be written (:func:`check_output`) or the disk is full; nothing is written.

    Examples
    --------
    >>> import numpy as np
    >>> try:
    ...     write_shape("ellipse.csv", Shape(np.zeros((3, 2))), binary=True)
    ... except ShapeFileError as exc:
    ...     print(exc.problem)
    .csv files have one encoding; ASCII or binary is chosen for .ply, .stl, .vtk, .vtp
    """
    p = Path(path)
    writer = _writer(p, binary)
    with atomic_paths(p, force=force, inputs=inputs) as (tmp,):
        writer(tmp, shape)
    return p


def _writer(p: Path, binary):
    """The writer of ``p``'s format with ``binary`` bound; refuses an unknown suffix or an encoding the format lacks."""
    fmt = find(p, "shape", sniff=False)
    if fmt is None or fmt.writer is None:
        raise _unknown(p, writing=True)
    if binary is not None and not fmt.encodings:
        raise ShapeFileError(p, f"{format_of(p) or 'this'} files have one encoding; ASCII or binary is chosen "
                                f"for {', '.join(suffixes('shape', encoded=True))}")
    return lambda target, shape: fmt.writer(target, shape, **({} if binary is None else {"binary": bool(binary)}))


def write_raw(path, shape: Shape, binary: bool | None = None) -> None:
    """Write without the atomic wrapper, for files inside a temporary folder that is itself atomic."""
    _writer(Path(path), binary)(path, shape)
