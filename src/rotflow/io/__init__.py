"""Reading and writing shapes, medial models and images, by file format.

Each format is one record of :func:`formats` (:mod:`rotflow.io.formats`), registered by the module
that implements it; docs/cli.md lists them for users. Readers never reorder or merge vertices;
writers are atomic (:mod:`rotflow.io.atomic`). What a reader keeps about the shape as a whole (GIfTI
metadata, FreeSurfer volume geometry) is in :attr:`Shape.meta`, and the writer of the same format
writes it again.
"""

from __future__ import annotations

from pathlib import Path

from .atomic import OutputError, atomic_paths, check_output
from .formats import Format, find, formats, suffixes
from .shape import Shape, ShapeFileError

__all__ = ["Shape", "ShapeFileError", "OutputError", "Format", "formats", "suffixes", "read_shape", "write_shape", "format_of",
           "atomic_paths", "check_output"]


def format_of(path) -> str:
    """The format key of a path, in lower case: its longest shape-format suffix (``.gii.gz``), else its suffix, ``""`` for none.

    Parameters
    ----------
    path : str or Path
        A file name; the file need not exist.

    Returns
    -------
    str

    Examples
    --------
    >>> format_of("lh.pial.GII.GZ"), format_of("subjects/bladder.VTK"), format_of("README"), format_of("surf/lh.white")
    ('.gii.gz', '.vtk', '', '.white')
    """
    name = Path(path).name.lower()
    known = [s for s in suffixes("shape") if name.endswith(s) and len(name) > len(s)]
    return max(known, key=len) if known else Path(name).suffix


def _unknown(p: Path, writing: bool = False) -> ShapeFileError:
    what = format_of(p) or p.name
    if writing:
        return ShapeFileError(p, f"unknown file type '{what}' for writing")
    return ShapeFileError(p, f"unknown file type '{what}' (known: {', '.join(suffixes('shape'))})")


def read_shape(path, *, closed: bool | None = None) -> Shape:
    """Read a shape file; the suffix chooses the format (:func:`rotflow.io.formats`).

    Each reader checks the counts the file declares against its size and the vertex cap
    (:func:`rotflow.io.limits.max_vertices`), so that a small hostile file cannot make a library
    allocate gigabytes (docs/safety.md).

    Parameters
    ----------
    path : str or Path
        The file. One without a suffix is read as a FreeSurfer surface if it starts with
        FreeSurfer's magic number.
    closed : bool, optional
        For 2D curves: whether the curve is closed. Default: as the file says, else closed.

    Returns
    -------
    Shape
        Points as float64 in the file's order (never reordered or merged), triangles for a mesh
        (polygons fan-triangulated), the file's point data, ``path``, and ``meta``.

    Raises
    ------
    ShapeFileError
        Unknown suffix, missing or unreadable file, counts the file cannot hold or over the cap, no
        points, bad faces, NaN or inf coordinates, or anything a reader's library raised; the
        message names the file.
    ImportError
        When the format's library is missing (the message names the extra to install).
    ValueError
        When ``ROTFLOW_MAX_VERTICES`` is set but is not a positive integer.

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
    regular_file(p)  # a FIFO or a device could block or never end
    max_vertices()  # a bad ROTFLOW_MAX_VERTICES is the user's setting, not this file's fault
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
        # A library's unexpected error (or its sys.exit) on a bad file; KeyboardInterrupt passes.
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
    """Write ``shape`` to ``path`` atomically (a temporary name beside it, renamed when complete); the suffix chooses the format.

    Parameters
    ----------
    path : str or Path
        The output.
    shape : Shape
        What to write, to a format that holds its kind (``suffixes(holds="curve")``, ...; 2D curves
        go to VTK in z = 0). Point data is kept by VTK and (frames only) ``.npz``; ``shape.meta`` by
        the format it was read from.
    force : bool
        Replace an existing regular file at ``path``.
    inputs : iterable of str or Path
        The run's input files, which ``path`` must not be.
    binary : bool, optional
        Binary data or ASCII text, for the formats with two encodings (``suffixes(encoded=True)``).
        Default: the encoding of the file of the same format the shape was read from, else binary
        for VTK and ASCII for PLY and STL.

    Returns
    -------
    Path

    Raises
    ------
    ShapeFileError
        An unknown suffix, a format that cannot hold the shape, or ``binary`` for a format with one
        encoding; the message names ``path``.
    OutputError
        ``path`` exists without ``force``, is an input, a folder, a link or a special file, another
        run is writing it, or the disk is full; nothing is written then.
    ImportError
        When the format's library is missing (the message names the extra to install).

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
