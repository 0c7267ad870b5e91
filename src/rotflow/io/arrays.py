"""Curves and point sets as plain arrays: CSV or whitespace text (x y [z] per line), .npy, .npz.

A ``.npz`` holds ``points`` and optionally ``faces``, ``frames`` ``(n, d, d)`` and ``closed``. The guards
check .npy/.npz headers (numpy allocates what they declare) and count a text table's rows by streaming.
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

__all__: list[str] = []

# What a corrupt .npz raises from zipfile and its decompressors, besides numpy's ValueError.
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


def read_text(path) -> Shape:
    """Read ``x y [z]`` rows (comma or white space separated, ``#`` comments, a header line skipped); closed."""
    with open(path, encoding="utf-8", errors="strict") as fh:
        sample = fh.read(4096)
    delim = "," if "," in sample else None
    try:
        arr = np.loadtxt(path, delimiter=delim, ndmin=2, comments="#")
    except (ValueError, UnicodeDecodeError) as exc:
        try:  # a header line (x,y) is common in CSV: retry once without it
            arr = np.loadtxt(path, delimiter=delim, ndmin=2, comments="#", skiprows=1)
        except (ValueError, UnicodeDecodeError):
            raise ShapeFileError(path, f"not a table of numbers ({exc})") from exc
    limits.check_vertices(path, len(arr))
    return Shape(_check(arr, path), None, True, {}, str(path))


def write_text(path, shape: Shape) -> None:
    """Write a curve or point set as ``x,y[,z]`` rows, 17 significant digits; no ``closed``, no point data."""
    if shape.faces is not None:
        raise ShapeFileError(path, "a text table holds curves and point sets, not meshes; use .vtk, .vtp, .ply, ...")
    header = ",".join("xyz"[: shape.dim])
    np.savetxt(path, shape.points, delimiter=",", fmt="%.17g", header=header, comments="")


def read_npy(path) -> Shape:
    """Read a ``.npy`` array of points, ``(n, 2)`` or ``(n, 3)`` real numbers, without pickles; closed."""
    try:
        arr = np.load(path, allow_pickle=False)
    except (ValueError, OSError, EOFError) as exc:
        raise ShapeFileError(path, f"not a readable .npy array ({exc})") from exc
    return Shape(_check(arr, path), None, True, {}, str(path))


def write_npy(path, shape: Shape) -> None:
    """Write the points of a curve or point set as one ``.npy`` array (their dtype kept)."""
    if shape.faces is not None:
        raise ShapeFileError(path, ".npy holds one array; write meshes as .npz, .vtk, .vtp, ...")
    with open(path, "wb") as fh:
        np.save(fh, shape.points)


def read_npz(path) -> Shape:
    """Read a ``.npz`` without pickles: ``points``, and ``faces``, ``frames``, ``closed`` when present."""
    try:
        with np.load(path, allow_pickle=False) as z:
            if "points" not in z:
                raise ShapeFileError(path, f"has no 'points' array (arrays: {sorted(z.files)})")
            points = _check(z["points"], path)
            faces = integer_faces(z["faces"], path) if "faces" in z else None
            data = {"frames": np.asarray(z["frames"], dtype=np.float64)} if "frames" in z else {}
            closed = bool(z["closed"]) if "closed" in z else True
    except (ValueError, KeyError, *_ZIP_ERRORS) as exc:
        if isinstance(exc, ShapeFileError):
            raise
        raise ShapeFileError(path, f"not a readable .npz archive ({type(exc).__name__}: {exc})") from exc
    return Shape(points, faces, closed, data, str(path))


def write_npz(path, shape: Shape) -> None:
    """Write ``points``, ``closed``, ``faces`` and ``frames`` when present, and the provenance, uncompressed."""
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


def check_text(path, size: int) -> None:
    """Refuse a text table of more rows than the vertex cap, counted by streaming (``size`` unused)."""
    starts, comments, blank, blank_crlf = limits.count_in_file(path, b"", b"#", b"\n", b"\r\n")
    with open(path, "rb") as fh:
        first = fh.readline(4096)
        fh.seek(-1, 2)
        ends_with_newline = fh.read(1) == b"\n"
    header = bool(first.strip()) and not first.startswith(b"#") and re.search(rb"[^\d\s,.eE+-]", first) is not None
    limits.check_vertices(path, starts - ends_with_newline - comments - blank - blank_crlf - header)


def _npy_header(fh):
    """``(shape, fortran_order, dtype)`` from an open .npy stream; None for a version numpy does not read."""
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
    """Refuse a .npy header numpy cannot read, of non-real values, not in the file, or over the caps."""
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
    """Check each member :func:`read_npz` loads before it inflates: its .npy header must match the member's
    declared size, hold real values and keep within the caps."""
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
