"""Reading and writing shapes, by file format.

| suffix | what | through |
| --- | --- | --- |
| ``.vtk`` | legacy VTK POLYDATA (SPHARM-PDM, 3D Slicer) | pyvista |
| ``.vtp`` | VTK XML PolyData | pyvista |
| ``.ply``, ``.obj``, ``.off`` | triangle meshes | meshio |
| ``.stl`` | triangle soup (no shared vertices; read without merging) | trimesh / meshio |
| ``.gii``, ``.gii.gz`` | GIfTI surfaces (metadata and coordinate systems kept) | nibabel |
| ``.white``, ``.pial``, ``.inflated``, ``.sphere``, ``.orig``, ``.smoothwm``, or no suffix | FreeSurfer surfaces (``lh.white``; volume geometry kept) | nibabel |
| ``.csv``, ``.txt``, ``.xy``, ``.xyz`` | curves and point sets, one point per line | numpy |
| ``.npy``, ``.npz`` | arrays (``.npz``: points, faces, frames, closed) | numpy |

A file without a suffix is read as a FreeSurfer surface when it starts with FreeSurfer's magic
number; written files need a suffix (an output without one is a folder). What a reader keeps about
the shape as a whole (GIfTI metadata, FreeSurfer volume geometry) is in :attr:`Shape.meta`; the
writer of the same family writes it again.

Readers never reorder or merge vertices. Writers are atomic (:mod:`rotflow.io.atomic`).
"""

from __future__ import annotations

from pathlib import Path

from .atomic import OutputError, atomic_paths, check_output
from .shape import Shape, ShapeFileError

__all__ = [
    "Shape",
    "ShapeFileError",
    "OutputError",
    "read_shape",
    "write_shape",
    "format_of",
    "MESH_FORMATS",
    "CURVE_FORMATS",
    "FREESURFER_FORMATS",
    "atomic_paths",
    "check_output",
]

FREESURFER_FORMATS = (".white", ".pial", ".inflated", ".sphere", ".orig", ".smoothwm")
MESH_FORMATS = (".vtk", ".vtp", ".ply", ".obj", ".off", ".stl", ".gii", ".gii.gz") + FREESURFER_FORMATS
CURVE_FORMATS = (".csv", ".txt", ".xy", ".xyz", ".npy", ".npz")


def format_of(path) -> str:
    """The format key of a path: its suffix in lower case (``.gii.gz`` counts as one).

    The key :func:`read_shape` and :func:`write_shape` choose the reader and writer by; compare it
    with :data:`MESH_FORMATS` and :data:`CURVE_FORMATS`. The file need not exist.

    Parameters
    ----------
    path : str or Path
        A file name, with or without folders.

    Returns
    -------
    str
        The suffix with its dot, in lower case; ``""`` for a name without one.

    Examples
    --------
    >>> format_of("lh.pial.GII.GZ"), format_of("subjects/bladder.VTK"), format_of("README")
    ('.gii.gz', '.vtk', '')
    >>> format_of("surf/lh.white") in FREESURFER_FORMATS
    True
    >>> format_of("mesh.ply") in MESH_FORMATS
    True
    """
    name = Path(path).name.lower()
    if name.endswith(".gii.gz"):
        return ".gii.gz"
    return Path(name).suffix


def _no_suffix(path) -> Shape:
    """A file without a suffix: a FreeSurfer surface if it starts with FreeSurfer's magic number."""
    from . import freesurfer

    if not freesurfer.is_freesurfer_file(path):
        known = ", ".join(MESH_FORMATS + CURVE_FORMATS)
        raise ShapeFileError(path, f"unknown file type: no suffix, and not a FreeSurfer surface (it does not start with "
                                   f"FreeSurfer's magic number); known: {known}")
    return freesurfer.read_freesurfer(path)


def _reader(fmt: str):
    from . import arrays, freesurfer, gifti, meshfiles, vtk

    if fmt in FREESURFER_FORMATS:
        return freesurfer.read_freesurfer
    if fmt == "":
        return _no_suffix
    return {
        ".vtk": vtk.read_vtk,
        ".vtp": vtk.read_vtk,
        ".ply": meshfiles.read_meshio,
        ".obj": meshfiles.read_meshio,
        ".off": meshfiles.read_meshio,
        ".stl": meshfiles.read_stl,
        ".gii": gifti.read_gifti,
        ".gii.gz": gifti.read_gifti,
        ".csv": arrays.read_text,
        ".txt": arrays.read_text,
        ".xy": arrays.read_text,
        ".xyz": arrays.read_text,
        ".npy": arrays.read_npy,
        ".npz": arrays.read_npz,
    }.get(fmt)


def _writer(fmt: str):
    from . import arrays, freesurfer, gifti, meshfiles, vtk

    if fmt in FREESURFER_FORMATS:
        return freesurfer.write_freesurfer
    return {
        ".vtk": vtk.write_vtk,
        ".vtp": vtk.write_vtk,
        ".ply": meshfiles.write_meshio,
        ".obj": meshfiles.write_meshio,
        ".off": meshfiles.write_meshio,
        ".stl": meshfiles.write_meshio,
        ".gii": gifti.write_gifti,
        ".gii.gz": gifti.write_gifti,
        ".csv": arrays.write_text,
        ".txt": arrays.write_text,
        ".xy": arrays.write_text,
        ".xyz": arrays.write_text,
        ".npy": arrays.write_npy,
        ".npz": arrays.write_npz,
    }.get(fmt)


def read_shape(path, *, closed: bool | None = None) -> Shape:
    """Read a shape file, choosing the reader by suffix.

    Each reader checks the counts the file declares against its size and the vertex cap
    (:func:`rotflow.io.limits.max_vertices`), so that a small hostile file cannot make a library
    allocate gigabytes (docs/safety.md).

    Parameters
    ----------
    path : str or Path
        The file; its suffix (see :func:`format_of`) chooses the reader, whatever its content. A
        file without a suffix is read as a FreeSurfer surface if it starts with FreeSurfer's magic
        number (FreeSurfer names such as ``lh.white`` have a suffix, ``.white``).
    closed : bool, optional
        For curves (2D points without faces): whether the curve is closed. Default: as the file
        says (a VTK polyline that returns to its start), else closed.

    Returns
    -------
    Shape
        Points as float64 in the file's order (never reordered or merged), triangles for a mesh
        (polygons fan-triangulated, quads split in two), the file's point data, ``path`` set, and
        in ``meta`` what a GIfTI or FreeSurfer file says about the surface as a whole.

    Raises
    ------
    ShapeFileError
        Unknown suffix, missing or unreadable file, counts the file cannot hold or over the vertex
        cap, no points, bad faces, NaN or inf coordinates, or anything else a reader's library
        raised; the message names the file.
    ImportError
        When the format's library is missing (the message names the extra to install).
    ValueError
        When ``ROTFLOW_MAX_VERTICES`` is set but is not a positive integer.

    Examples
    --------
    >>> import tempfile
    >>> from pathlib import Path
    >>> import numpy as np
    >>> from rotflow import shapes
    >>> points, faces = shapes.icosphere(1)
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     path = write_shape(Path(tmp, "sphere.vtp"), Shape(points, faces))
    ...     mesh = read_shape(path)
    ...     _ = Path(tmp, "outline.csv").write_text("x,y\\n0,0\\n1,0\\n1,1\\n")
    ...     curve = read_shape(Path(tmp, "outline.csv"), closed=False)
    ...     try:
    ...         read_shape(Path(tmp, "notes.docx"))
    ...     except ShapeFileError as exc:
    ...         problem = exc.problem
    >>> mesh.kind, mesh.faces.shape, np.array_equal(mesh.points, points)
    ('mesh', (80, 3), True)
    >>> curve.kind, curve.closed, curve.points.tolist()
    ('curve', False, [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]])
    >>> problem[:30]
    "unknown file type '.docx' (kno"
    """
    from ._quiet import silenced
    from .limits import max_vertices, regular_file

    p = Path(path)
    fmt = format_of(p)
    reader = _reader(fmt)
    if reader is None:
        known = ", ".join(MESH_FORMATS + CURVE_FORMATS)
        raise ShapeFileError(p, f"unknown file type '{fmt or p.name}' (known: {known})")
    regular_file(p)  # a FIFO or a device could block or never end
    max_vertices()  # a bad ROTFLOW_MAX_VERTICES is the user's setting, not this file's fault
    said = None
    try:
        with silenced() as said:  # libraries print, log, warn and sys.exit; we say one line
            shape = reader(p)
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
        raise ShapeFileError(p, f"not a readable {fmt} file ({type(exc).__name__}{': ' + text if text else ''})") from exc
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
    """Write ``shape`` to ``path`` atomically, choosing the writer by suffix.

    The file is written under a temporary name beside ``path`` and renamed into place when complete
    (:func:`rotflow.io.atomic.atomic_paths`): ``path`` is never left half-written.

    Parameters
    ----------
    path : str or Path
        The output; its suffix (see :func:`format_of`) chooses the format.
    shape : Shape
        What to write. Meshes go to any of :data:`MESH_FORMATS` and to ``.npz``; curves and point
        sets to ``.vtk``/``.vtp`` (2D padded with z = 0, a curve as a polyline) and to
        :data:`CURVE_FORMATS`. Point data (``"frames"``, ...) is kept by ``.vtk``, ``.vtp`` and
        (frames only) ``.npz``. ``shape.meta`` is written by the format it was read from: GIfTI
        metadata and coordinate systems to GIfTI, FreeSurfer volume geometry to FreeSurfer names
        (:data:`FREESURFER_FORMATS`).
    force : bool
        Replace an existing regular file at ``path``.
    inputs : iterable of str or Path
        The run's input files, which ``path`` must not be.
    binary : bool, optional
        For ``.vtk``, ``.vtp``, ``.ply`` and ``.stl`` (:data:`rotflow.io.shape.ENCODED_FORMATS`):
        binary data (True) or ASCII text (False). Default: the encoding of the file of the same
        family the shape was read from, else binary for VTK and ASCII for PLY and STL.

    Returns
    -------
    Path
        ``path``, as a Path.

    Raises
    ------
    ShapeFileError
        An unknown suffix, a format that cannot hold the shape (a mesh as a text table or
        ``.npy``, a curve as a triangle-mesh format or GIfTI), or ``binary`` given for a format
        with one encoding; the message names ``path``.
    OutputError
        When ``path`` exists and ``force`` is not given, is an input, a folder, a link or a special
        file, another run is writing it, or the disk is full; nothing is written then.
    ImportError
        When the format's library is missing (the message names the extra to install).

    Examples
    --------
    >>> import tempfile
    >>> from pathlib import Path
    >>> from rotflow import shapes
    >>> curve = Shape(shapes.ellipse(6))
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     path = write_shape(Path(tmp, "ellipse.csv"), curve)
    ...     print(path.read_text().splitlines()[:2])
    ...     _ = write_shape(path, curve, force=True)  # replaced only with force
    ...     try:
    ...         write_shape(path, curve)
    ...     except OutputError as exc:
    ...         print(str(exc).replace(str(path), "ellipse.csv"))
    ['x,y', '2,0']
    ellipse.csv: exists already; pass --force to replace it
    """
    p = Path(path)
    writer = _writer(format_of(p))
    if writer is None:
        raise ShapeFileError(p, f"unknown file type '{format_of(p) or p.name}' for writing")
    _encoding_applies(p, binary)
    with atomic_paths(p, force=force, inputs=inputs) as (tmp,):
        writer(tmp, shape, **({} if binary is None else {"binary": bool(binary)}))
    return p


def _encoding_applies(path, binary) -> None:
    from .shape import ENCODED_FORMATS

    if binary is not None and format_of(path) not in ENCODED_FORMATS:
        raise ShapeFileError(path, f"{format_of(path) or 'this'} files have one encoding; ASCII or binary is chosen "
                                   f"for {', '.join(ENCODED_FORMATS)}")


def write_raw(path, shape: Shape, binary: bool | None = None) -> None:
    """Write without the atomic wrapper (for files inside a temporary folder)."""
    writer = _writer(format_of(path))
    if writer is None:
        raise ShapeFileError(path, f"unknown file type '{format_of(path)}' for writing")
    _encoding_applies(path, binary)
    writer(path, shape, **({} if binary is None else {"binary": bool(binary)}))
