"""Curves and point sets as plain arrays: CSV or whitespace text (x y [z] per line), .npy, .npz.

A ``.npz`` holds ``points`` and optionally ``faces`` (a mesh), ``frames`` ``(n, d, d)`` and ``closed``.
"""

from __future__ import annotations

import math
import re
import zipfile
import zlib

import numpy as np

from . import limits
from .formats import Format, register
from .shape import Shape, ShapeFileError, integer_faces

__all__ = ["read_text", "write_text", "read_npy", "write_npy", "read_npz", "write_npz"]
__all__ += ["check_text", "check_npy", "check_npz"]

# What a corrupt .npz can raise from zipfile and its decompressors (BadZipFile derives from
# Exception only), besides numpy's ValueError.
_ZIP_ERRORS = (zipfile.BadZipFile, zipfile.LargeZipFile, zlib.error, NotImplementedError, EOFError, OSError)
_NPZ_KEYS = ("points", "faces", "frames", "closed")


def _dtype_problem(dtype: np.dtype, what: str = "coordinates") -> str | None:
    """Why an array of this dtype cannot hold ``what``, or None."""
    if dtype.hasobject:
        return "holds Python objects, not numbers"
    if dtype.kind == "c":
        return f"holds complex numbers; {what} must be real"
    if dtype.kind not in "iuf":
        return f"holds non-numeric values (dtype {dtype})"
    return None


def _check(points, path) -> np.ndarray:
    p = np.asarray(points)
    if p.dtype.kind == "c":  # before the shape, which may look right: astype would drop the imaginary part
        raise ShapeFileError(path, _dtype_problem(p.dtype))
    if p.ndim != 2 or p.shape[1] not in (2, 3) or len(p) == 0:
        raise ShapeFileError(path, f"expected rows of 2 or 3 coordinates, got an array of shape {p.shape}")
    problem = _dtype_problem(p.dtype)
    if problem:
        raise ShapeFileError(path, problem)
    return p.astype(np.float64)


_faces = integer_faces


def read_text(path) -> Shape:
    """Read ``x y`` or ``x y z`` rows separated by commas or white space; ``#`` starts a comment.

    The separator is a comma if the first 4 kB hold one, else white space. A first line that is not
    numbers (a CSV header such as ``x,y``) is skipped.

    Parameters
    ----------
    path : str or Path
        A UTF-8 text file (``.csv``, ``.txt``, ``.xy``, ``.xyz``).

    Returns
    -------
    Shape
        The points as float64, no faces, ``closed`` True (:func:`rotflow.io.read_shape` applies its
        ``closed`` argument).

    Raises
    ------
    ShapeFileError
        Rows that are not numbers or not all of 2 or 3 values, no rows, or more rows than the
        vertex cap; the message names the file.
    UnicodeDecodeError
        When the file is not UTF-8 text (:func:`rotflow.io.read_shape` reports it as a
        ShapeFileError, "is not a text file").

    Examples
    --------
    >>> import tempfile
    >>> from pathlib import Path
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     path = Path(tmp, "outline.csv")
    ...     _ = path.write_text("x,y\\n0,0\\n1,0  # a comment\\n\\n1,1\\n")
    ...     curve = read_text(path)
    >>> curve.kind, curve.points.tolist()
    ('curve', [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]])
    """
    with open(path, encoding="utf-8", errors="strict") as fh:
        sample = fh.read(4096)
    delim = "," if "," in sample else None
    try:
        arr = np.loadtxt(path, delimiter=delim, ndmin=2, comments="#")
    except (ValueError, UnicodeDecodeError) as exc:
        # a header line (x,y) is common in CSV: retry once without it
        try:
            arr = np.loadtxt(path, delimiter=delim, ndmin=2, comments="#", skiprows=1)
        except (ValueError, UnicodeDecodeError):
            raise ShapeFileError(path, f"not a table of numbers ({exc})") from exc
    limits.check_vertices(path, len(arr))  # exact, where the precheck estimated rows
    return Shape(_check(arr, path), None, True, {}, str(path))


def write_text(path, shape: Shape) -> None:
    """Write one point per line, comma separated, with 17 significant digits (exact round trip).

    The first line is a header, ``x,y`` or ``x,y,z``. Only the points are written: a text table
    keeps neither ``closed`` nor point data (read back, a curve is closed unless told otherwise).

    Parameters
    ----------
    path : str or Path
        The file, written directly (:func:`rotflow.io.write_shape` makes it atomic).
    shape : Shape
        A curve or point set.

    Raises
    ------
    ShapeFileError
        When ``shape`` is a mesh (it has faces); the message suggests the mesh formats.

    Examples
    --------
    >>> import tempfile
    >>> from pathlib import Path
    >>> import numpy as np
    >>> points = np.array([[0.1, 0.2], [1.0 / 3.0, 2.0]])
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     path = Path(tmp, "curve.csv")
    ...     write_text(path, Shape(points))
    ...     print(path.read_text(), end="")
    ...     same = np.array_equal(read_text(path).points, points)
    x,y
    0.10000000000000001,0.20000000000000001
    0.33333333333333331,2
    >>> same
    True
    """
    if shape.faces is not None:
        raise ShapeFileError(path, "a text table holds curves and point sets, not meshes; use .vtk, .vtp, .ply, ...")
    header = ",".join("xyz"[: shape.dim])
    np.savetxt(path, shape.points, delimiter=",", fmt="%.17g", header=header, comments="")


def read_npy(path) -> Shape:
    """Read a ``.npy`` array of points, ``(n, 2)`` or ``(n, 3)``, as a curve or point set.

    Loaded without pickles (``allow_pickle=False``): an object array is refused, never executed.

    Parameters
    ----------
    path : str or Path
        The file.

    Returns
    -------
    Shape
        The points as float64, no faces, ``closed`` True.

    Raises
    ------
    ShapeFileError
        Not a readable ``.npy`` file, or an array that is not ``(n, 2)`` or ``(n, 3)`` real numbers
        with n >= 1 (complex, object or string arrays are refused, not converted).

    Examples
    --------
    >>> import tempfile
    >>> from pathlib import Path
    >>> import numpy as np
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     path = Path(tmp, "points.npy")
    ...     np.save(path, np.arange(6).reshape(3, 2))
    ...     shape = read_npy(path)
    >>> shape.kind, shape.points.dtype, shape.points.shape
    ('curve', dtype('float64'), (3, 2))
    """
    try:
        arr = np.load(path, allow_pickle=False)
    except (ValueError, OSError, EOFError) as exc:
        raise ShapeFileError(path, f"not a readable .npy array ({exc})") from exc
    return Shape(_check(arr, path), None, True, {}, str(path))


def write_npy(path, shape: Shape) -> None:
    """Write the points of a curve or point set as one ``.npy`` array (their dtype kept).

    Only the points are written; ``closed`` and point data are not (use ``.npz`` to keep frames).

    Parameters
    ----------
    path : str or Path
        The file, written directly (:func:`rotflow.io.write_shape` makes it atomic).
    shape : Shape
        A curve or point set.

    Raises
    ------
    ShapeFileError
        When ``shape`` is a mesh; the message suggests ``.npz``, ``.vtk`` or ``.vtp``.

    Examples
    --------
    >>> import tempfile
    >>> from pathlib import Path
    >>> import numpy as np
    >>> from rotflow import shapes
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     path = Path(tmp, "ellipse.npy")
    ...     write_npy(path, Shape(shapes.ellipse(16)))
    ...     print(np.load(path).shape)
    (16, 2)
    """
    if shape.faces is not None:
        raise ShapeFileError(path, ".npy holds one array; write meshes as .npz, .vtk, .vtp, ...")
    with open(path, "wb") as fh:
        np.save(fh, shape.points)


def read_npz(path) -> Shape:
    """Read a ``.npz`` archive: ``points`` and optionally ``faces``, ``frames`` and ``closed``.

    Other arrays in the archive are ignored. Loaded without pickles (``allow_pickle=False``).

    Parameters
    ----------
    path : str or Path
        The archive.

    Returns
    -------
    Shape
        A mesh if the archive holds ``faces``, else a curve or point set; ``frames`` ``(n, d, d)``
        (or flattened ``(n, d*d)``) as the ``"frames"`` point data; ``closed`` as stored, default
        True.

    Raises
    ------
    ShapeFileError
        No ``points`` array (the message lists the arrays there are), points that are not
        ``(n, 2)`` or ``(n, 3)`` real numbers, faces that are not whole numbers, or an archive that
        zip or numpy cannot read.

    Examples
    --------
    >>> import tempfile
    >>> from pathlib import Path
    >>> import numpy as np
    >>> from rotflow import shapes
    >>> points, faces = shapes.icosphere(0)
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     path = Path(tmp, "sphere.npz")
    ...     np.savez(path, points=points, faces=faces, frames=np.tile(np.eye(3), (12, 1, 1)))
    ...     mesh = read_npz(path)
    ...     np.savez(path, vertices=points)
    ...     try:
    ...         read_npz(path)
    ...     except ShapeFileError as exc:
    ...         problem = exc.problem
    >>> mesh.kind, mesh.faces.shape, mesh.frames().shape
    ('mesh', (20, 3), (12, 3, 3))
    >>> problem
    "has no 'points' array (arrays: ['vertices'])"
    """
    try:
        with np.load(path, allow_pickle=False) as z:
            if "points" not in z:
                raise ShapeFileError(path, f"has no 'points' array (arrays: {sorted(z.files)})")
            points = _check(z["points"], path)
            faces = _faces(z["faces"], path) if "faces" in z else None
            data = {"frames": np.asarray(z["frames"], dtype=np.float64)} if "frames" in z else {}
            closed = bool(z["closed"]) if "closed" in z else True
    except (ValueError, KeyError, *_ZIP_ERRORS) as exc:
        if isinstance(exc, ShapeFileError):
            raise
        raise ShapeFileError(path, f"not a readable .npz archive ({type(exc).__name__}: {exc})") from exc
    return Shape(points, faces, closed, data, str(path))


def write_npz(path, shape: Shape) -> None:
    """Write a shape as a ``.npz`` archive that :func:`read_npz` reads back whole.

    The archive holds ``points``, ``closed`` (a numpy bool), ``faces`` for a mesh and ``frames``
    ``(n, d, d)`` when the shape has them, and rotflow's provenance, ``rotflow_version`` and
    ``rotflow_command`` (0-d strings, :func:`rotflow.io.provenance.arrays`); other point data are
    not written. Uncompressed.

    Parameters
    ----------
    path : str or Path
        The file, written directly (:func:`rotflow.io.write_shape` makes it atomic).
    shape : Shape
        Any shape: mesh, curve or point set.

    Raises
    ------
    ShapeFileError
        When the shape's ``"frames"`` point data has the wrong shape (see :meth:`Shape.frames`).

    Examples
    --------
    >>> import tempfile
    >>> from pathlib import Path
    >>> import numpy as np
    >>> from rotflow import shapes
    >>> curve = Shape(shapes.ellipse(8), closed=False)
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     path = Path(tmp, "open.npz")
    ...     write_npz(path, curve)
    ...     print(sorted(np.load(path).files))
    ...     back = read_npz(path)
    ['closed', 'points', 'rotflow_command', 'rotflow_version']
    >>> back.closed, np.array_equal(back.points, curve.points)
    (False, True)
    """
    arrays = {"points": shape.points, "closed": np.bool_(shape.closed)}
    if shape.faces is not None:
        arrays["faces"] = np.asarray(shape.faces)
    fr = shape.frames()
    if fr is not None:
        arrays["frames"] = fr
    from . import provenance

    arrays.update(provenance.arrays())
    with open(path, "wb") as fh:
        np.savez(fh, **arrays)


# --- header checks, run by rotflow.io.limits.precheck before numpy allocates ---------------------


def check_text(path, size: int) -> None:
    """Count a text table's rows (streamed) against the vertex cap.

    Rows are lines that are neither blank nor ``#`` comments, less a first line that is a header.
    Run by :func:`rotflow.io.limits.precheck` before numpy reads the table.

    Parameters
    ----------
    path : str or Path
        A non-empty text file.
    size : int
        The file's size in bytes (unused: the rows are counted; every header check takes it).

    Raises
    ------
    ShapeFileError
        More rows than the vertex cap (:func:`rotflow.io.limits.max_vertices`).

    Examples
    --------
    >>> import tempfile
    >>> from pathlib import Path
    >>> from rotflow.io.limits import vertex_cap
    >>> with tempfile.TemporaryDirectory() as tmp, vertex_cap(2):
    ...     path = Path(tmp, "outline.csv")
    ...     _ = path.write_text("x,y\\n0,0\\n# a comment\\n1,0\\n")
    ...     check_text(path, path.stat().st_size)  # 2 rows: within the cap
    ...     _ = path.write_text("x,y\\n0,0\\n1,0\\n1,1\\n")
    ...     try:
    ...         check_text(path, path.stat().st_size)
    ...     except ShapeFileError as exc:
    ...         print(exc.problem)
    has 3 vertices, more than the limit of 2 (raise it with --max-vertices or ROTFLOW_MAX_VERTICES)
    """
    starts, comments, blank, blank_crlf = limits.count_in_file(path, b"", b"#", b"\n", b"\r\n")
    with open(path, "rb") as fh:
        first = fh.readline(4096)
        fh.seek(-1, 2)
        ends_with_newline = fh.read(1) == b"\n"
    header = bool(first.strip()) and not first.startswith(b"#") and re.search(rb"[^\d\s,.eE+-]", first) is not None
    limits.check_vertices(path, starts - ends_with_newline - comments - blank - blank_crlf - header)


def _npy_header(fh):
    """``(shape, fortran_order, dtype)`` from an open .npy stream, left just after the header.

    None for a format version numpy does not read (``np.load`` refuses it in its own words).
    """
    version = np.lib.format.read_magic(fh)
    if version == (1, 0):
        return np.lib.format.read_array_header_1_0(fh)
    if version in ((2, 0), (3, 0)):  # 3.0 differs only in allowing utf-8 field names
        return np.lib.format.read_array_header_2_0(fh)
    return None


def _header_of(fh, path, problem: str):
    """``(header or None, offset of the data)``; a header numpy cannot read is ``problem``."""
    try:
        header = _npy_header(fh)
    except ValueError as exc:
        raise ShapeFileError(path, f"{problem} ({exc})") from exc
    return header, fh.tell()


def check_npy(path, size: int) -> None:
    """Check a .npy header: real numbers, a data size that fits in the file, rows within the cap.

    Reads the header only; run by :func:`rotflow.io.limits.precheck` before numpy allocates the
    array. A format version numpy does not read is left to ``np.load`` to refuse.

    Parameters
    ----------
    path : str or Path
        The ``.npy`` file.
    size : int
        The file's size in bytes.

    Raises
    ------
    ShapeFileError
        A header numpy cannot read; an array of complex numbers, Python objects or other non-numeric
        values; a declared shape whose data the file cannot hold (truncated or corrupt); more rows
        than the vertex cap or more values than :func:`rotflow.io.limits.max_values`.

    Examples
    --------
    >>> import tempfile
    >>> from pathlib import Path
    >>> import numpy as np
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     path = Path(tmp, "points.npy")
    ...     np.save(path, np.zeros((4, 3), dtype=complex))
    ...     try:
    ...         check_npy(path, path.stat().st_size)
    ...     except ShapeFileError as exc:
    ...         print(exc.problem)
    holds complex numbers; coordinates must be real
    """
    with open(path, "rb") as fh:
        header, start = _header_of(fh, path, "not a readable .npy array")
    if header is None:
        return
    shape, _, dtype = header
    problem = _dtype_problem(dtype)
    if problem:
        raise ShapeFileError(path, problem)
    need = math.prod(shape) * dtype.itemsize
    limits.check_fits(path, f"an array of shape {shape}", f"{limits.human_bytes(need)} of {dtype}", need, size - start, size)
    limits.check_vertices(path, shape[0] if shape else 1)
    limits.check_values(path, math.prod(shape))


def check_npz(path, size: int) -> None:
    """Check the .npz members the reader loads before ``np.load`` decompresses any of them.

    Each member's .npy header (its first bytes only are decompressed) must match the size the zip
    declares for it, hold real numbers and keep within the caps. Python's zipfile never returns
    more than the declared size, so this also bounds decompression. Run by
    :func:`rotflow.io.limits.precheck`.

    Parameters
    ----------
    path : str or Path
        The ``.npz`` archive.
    size : int
        The file's size in bytes (unused: the zip directory declares each member's size).

    Raises
    ------
    ShapeFileError
        An archive zip cannot read; a member whose header numpy cannot read, that holds the wrong
        kind of values (complex or non-numeric points, boolean faces, a ``closed`` that is not one
        value) or whose declared shape disagrees with its stored size; counts over the caps.

    Examples
    --------
    >>> import tempfile
    >>> from pathlib import Path
    >>> import numpy as np
    >>> from rotflow import shapes
    >>> from rotflow.io.limits import vertex_cap
    >>> points, faces = shapes.icosphere(0)
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     path = Path(tmp, "sphere.npz")
    ...     np.savez(path, points=points, faces=faces)
    ...     with vertex_cap(12):
    ...         check_npz(path, path.stat().st_size)  # 12 vertices: within the cap
    ...     with vertex_cap(10):
    ...         try:
    ...             check_npz(path, path.stat().st_size)
    ...         except ShapeFileError as exc:
    ...             print(exc.problem)
    has 12 vertices, more than the limit of 10 (raise it with --max-vertices or ROTFLOW_MAX_VERTICES)
    """
    try:
        with zipfile.ZipFile(path) as zf:
            names = set(zf.namelist())
            for key in _NPZ_KEYS:
                # the member np.load takes for this key: the name itself first, then name + ".npy"
                member = key if key in names else f"{key}.npy" if f"{key}.npy" in names else None
                if member is not None:
                    _check_member(path, zf, key, zf.getinfo(member))
    except _ZIP_ERRORS as exc:
        raise ShapeFileError(path, f"not a readable .npz archive ({type(exc).__name__}: {exc})") from exc


def _check_member(path, zf: zipfile.ZipFile, key: str, info: zipfile.ZipInfo) -> None:
    with zf.open(info) as fh:
        header, start = _header_of(fh, path, f"array '{key}' is not a .npy array")
    if header is None:
        return
    shape, _, dtype = header
    if dtype.hasobject:
        raise ShapeFileError(path, f"array '{key}' holds Python objects, not numbers")
    need = math.prod(shape) * dtype.itemsize
    if start + need != info.file_size:
        raise ShapeFileError(
            path,
            f"array '{key}' declares shape {shape} of {dtype} ({need} bytes) but the archive stores "
            f"{max(info.file_size - start, 0)} bytes for it; corrupt",
        )
    if key == "closed":
        problem = None if dtype.kind in "biuf" else f"must be one true or false value; got dtype {dtype}"
    elif key == "faces" and dtype.kind == "b":
        problem = "holds booleans; faces must be integers"
    else:
        problem = _dtype_problem(dtype, "coordinates" if key == "points" else key)
    if problem:
        raise ShapeFileError(path, f"array '{key}' {problem}")
    rows, values = (shape[0] if shape else 1), math.prod(shape)
    if key == "closed" and values != 1:
        raise ShapeFileError(path, f"array 'closed' must be one true or false value; got shape {shape}")
    if key == "faces":
        limits.check_faces(path, rows)
    elif key != "closed":
        limits.check_vertices(path, rows)
    limits.check_values(path, values, f"values in array '{key}'")


register(Format("text", "shape", (".csv", ".txt", ".xy", ".xyz"), read_text, write_text, guard=check_text,
                holds=("curve", "points")))
register(Format("npy", "shape", (".npy",), read_npy, write_npy, guard=check_npy, holds=("curve", "points")))
register(Format("npz", "shape", (".npz",), read_npz, write_npz, guard=check_npz, holds=("mesh", "curve", "points")))
