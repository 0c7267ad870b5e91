"""Legacy VTK (.vtk) and VTK XML PolyData (.vtp) through pyvista; the s-rep readers load spoke files with
:func:`load_polydata`. VTK's C++ readers trust the file, so every file is checked first
(:func:`check_legacy`, :func:`check_xml`): small hostile files crash VTK or make it allocate gigabytes
(docs/safety.md measures each class).
"""

from __future__ import annotations

import base64
import binascii
import bisect
import math
import re
import struct
import sys
from contextlib import contextmanager

import numpy as np

from . import limits
from .._optional import require
from ..limits import DEFLATE_RATIO, LZ4_RATIO, LZMA_RATIO
from .formats import Format, binary_default, register
from .shape import Shape, ShapeFileError

__all__: list[str] = []

# 3D Slicer's coordinate tag: "SPACE=..." in a legacy header line, field data "SPACE" in a .vtp (else LPS).
SPACES = ("RAS", "LPS")
_HEADER_SPACE = re.compile(rb"SPACE=(RAS|LPS)")


def space_of(shape) -> str | None:
    """The coordinate system ``shape`` is tagged with (``meta["space"]``: ``"RAS"``, ``"LPS"``), or None."""
    meta = getattr(shape, "meta", None) or {}
    space = meta.get("space")
    return space if space in SPACES else None


def _set_string(mesh, name: str, value) -> None:
    """Set (or, with None, remove) the field-data string array ``name`` of a PolyData."""
    fd = mesh.GetFieldData()
    if fd.GetAbstractArray(name) is not None:
        fd.RemoveArray(name)
    if value is not None:
        from vtkmodules.vtkCommonCore import vtkStringArray

        arr = vtkStringArray()
        arr.SetName(name)
        arr.InsertNextValue(str(value))
        fd.AddArray(arr)


def tag_space(mesh, space) -> None:
    """Set (or, with None, remove) the field-data string array ``SPACE`` of a PolyData, as Slicer reads it."""
    _set_string(mesh, "SPACE", space)


def _file_space(path, mesh) -> str | None:
    """Slicer's tag of a file: its legacy header line, else the field data ``SPACE``."""
    if not str(path).lower().endswith(".vtp"):
        with open(path, "rb") as fh:
            lines = fh.read(600).split(b"\n", 2)  # line 2 is the header (at most 256 bytes)
        m = _HEADER_SPACE.search(lines[1]) if len(lines) > 1 else None
        if m:
            return m.group(1).decode()
    arr = mesh.GetFieldData().GetAbstractArray("SPACE") if mesh.GetFieldData() is not None else None
    if arr is not None and arr.GetNumberOfValues() > 0 and hasattr(arr, "GetValue"):
        value = str(arr.GetValue(0))
        for space in SPACES:
            if space in value:
                return space
    return None


def _pyvista(purpose: str):
    """pyvista, imported with Ctrl-C held back: a KeyboardInterrupt raised while VTK's modules load crashes the process."""
    loaded = sys.modules.get("pyvista")  # None there means "import pyvista fails": require says which extra
    if loaded is not None:
        return loaded
    from .._process import signals_held

    with signals_held():
        return require("pyvista", purpose)


@contextmanager
def _vtk_quiet():
    """Keep VTK's own logger off stderr: errors reach the user once, as one line of ours."""
    from vtkmodules.vtkCommonCore import vtkLogger

    old = vtkLogger.GetCurrentVerbosityCutoff()
    vtkLogger.SetStderrVerbosity(vtkLogger.VERBOSITY_OFF)
    try:
        yield
    finally:
        vtkLogger.SetStderrVerbosity(old)


def _triangles(mesh, path) -> np.ndarray | None:
    packed = np.asarray(mesh.faces)  # [3, i, j, k, 3, ...] when every polygon is a triangle
    if len(packed) and len(packed) % 4 == 0 and np.all(packed[0::4] == 3):
        return packed.reshape(-1, 4)[:, 1:].astype(np.int64)  # 100 times faster than the loop below
    faces = mesh.irregular_faces
    if len(faces) == 0:
        return None
    sizes = np.array([len(f) for f in faces])
    if np.all(sizes == 3):
        return np.asarray(faces, dtype=np.int64).reshape(-1, 3)
    if np.any(sizes < 3):
        raise ShapeFileError(path, "has polygons with fewer than 3 vertices")
    tris = [np.c_[np.full(len(f) - 2, f[0]), f[1:-1], f[2:]] for f in faces]
    return np.concatenate(tris).astype(np.int64)


def load_polydata(path):
    """A ``.vtk`` or ``.vtp`` as a pyvista dataset: counts checked first, bytes read by Python and parsed by VTK
    from memory, VTK's messages silenced, its errors one line."""
    from .._process import signals_held

    with signals_held():  # see _pyvista
        pv = _pyvista(f"reading {path}")
        from pyvista.core.utilities.observers import VtkErrorCatcher
        from vtkmodules.vtkIOLegacy import vtkGenericDataObjectReader
        from vtkmodules.vtkIOXML import vtkXMLPolyDataReader

    from ._quiet import silenced

    p = limits.regular_file(path)
    size = p.stat().st_size
    xml = p.name.lower().endswith(".vtp")
    if size:
        (check_xml if xml else check_legacy)(p, size)
    data = p.read_bytes()
    try:
        with _vtk_quiet(), silenced() as said, VtkErrorCatcher(raise_errors=True, send_to_logging=False):
            if xml:
                reader = vtkXMLPolyDataReader()
                reader.ReadFromInputStringOn()
                reader.SetInputString(data)
            else:
                reader = vtkGenericDataObjectReader()
                reader.ReadFromInputStringOn()
                reader.SetBinaryInputString(data, len(data))
            reader.Update()
            out = reader.GetOutput()
    except (RuntimeError, ValueError, OSError) as exc:
        msg = str(exc).strip().splitlines()[-1] if str(exc).strip() else type(exc).__name__
        msg = re.sub(r"^.*?\(0x[0-9a-f]+\):\s*", "", msg)  # drop VTK's "vtkReader (0x...):" prefix
        raise ShapeFileError(p, f"not a readable VTK file ({msg})") from exc
    if out is None or (xml and reader.GetErrorCode()):
        raise ShapeFileError(p, f"not a readable VTK file ({said.last_line or 'VTK read nothing'})")
    return pv.wrap(out)


def read_vtk(path) -> Shape:
    """Read a legacy ``.vtk`` (1.0 to 5.1) or ``.vtp`` in file order: polygons fanned around their first vertex,
    every point-data array, a polyline in z = 0 as a 2D curve; the space tag, legacy version and encoding go
    to ``meta`` for the writers."""
    pv = _pyvista(f"reading {path}")
    mesh = load_polydata(path)
    if isinstance(mesh, pv.MultiBlock):
        raise ShapeFileError(path, "holds several blocks; expected one polygon mesh")
    if not isinstance(mesh, pv.PolyData):
        # e.g. an UnstructuredGrid of triangles: take the triangles as they are, points untouched
        cells = mesh.cells_dict if hasattr(mesh, "cells_dict") else {}
        tri = cells.get(pv.CellType.TRIANGLE)
        if tri is None:
            raise ShapeFileError(path, f"holds a {type(mesh).__name__} without triangles; expected a surface mesh")
        faces = np.asarray(tri, dtype=np.int64)
    else:
        faces = _triangles(mesh, path) if mesh.n_cells else None
    points = np.asarray(mesh.points, dtype=np.float64)
    if len(points) == 0:
        raise ShapeFileError(path, "has no points (empty or truncated file)")
    data = {name: np.asarray(mesh.point_data[name]) for name in mesh.point_data.keys()}
    closed = True
    if faces is None and isinstance(mesh, pv.PolyData) and mesh.n_lines and not np.any(points[:, 2]):
        # A polyline in the plane z = 0 is a 2D curve (as rotflow writes them); closed if it returns.
        line = np.asarray(mesh.lines)
        closed = bool(line[0] > 1 and line[1] == line[line[0]])
        points = points[:, :2]
    shape = Shape(points, faces, closed, data, str(path))
    space = _file_space(path, mesh)
    if isinstance(getattr(shape, "meta", None), dict):
        if space is not None:
            shape.meta["space"] = space
        legacy = _legacy_form(path)
        if legacy is not None:  # written back in the same version (Slicer writes 4.2)
            shape.meta["vtk_legacy"] = legacy
        binary = legacy["binary"] if legacy is not None else _xml_binary(path)
        if binary is not None:  # and the VTK family's outputs in the same encoding
            shape.meta["encoding"] = {"vtk": "binary" if binary else "ascii"}
    return shape


def _xml_binary(path) -> bool | None:
    """Whether a ``.vtp`` stores its points as binary data (its ``<Points>`` ``format``); None if it says neither."""
    if not str(path).lower().endswith(".vtp"):
        return None
    with limits.mapped(path) as mm:
        at = mm.find(b"<Points")
        m = re.search(rb"""\bformat\s*=\s*["'](\w+)["']""", mm[at:at + 4096]) if at >= 0 else None
    return None if m is None else {b"ascii": False, b"binary": True, b"appended": True}.get(m.group(1).lower())


def _legacy_form(path) -> dict | None:
    """``{"version": "4.2", "binary": False}`` of a legacy file (its first and third lines), else None."""
    if not str(path).lower().endswith(".vtk"):
        return None
    with open(path, "rb") as fh:
        lines = fh.read(600).split(b"\n", 3)
    m = re.match(rb"# vtk DataFile Version (\d+\.\d+)", lines[0]) if lines else None
    if m is None or len(lines) < 3:
        return None
    return {"version": m.group(1).decode(), "binary": lines[2].strip().upper() == b"BINARY"}


def polydata(shape: Shape):
    """The shape as a new ``pyvista.PolyData`` (float64, 2D padded with z = 0): faces as polygons, a 2D curve as
    one polyline (closed: its first point repeated), point data under the same names."""
    pv = _pyvista("writing VTK files")
    pts = np.array(shape.points, dtype=np.float64)  # a copy: VTK may share, and writers reuse it
    if pts.shape[1] == 2:
        pts = np.c_[pts, np.zeros(len(pts))]
    if shape.faces is not None:
        f = np.asarray(shape.faces, dtype=np.int64)
        mesh = pv.PolyData(pts, np.c_[np.full(len(f), f.shape[1]), f].ravel())
    elif shape.dim == 2:
        n = len(pts)
        idx = np.arange(n + 1) % n if shape.closed else np.arange(n)
        mesh = pv.PolyData(pts, lines=np.r_[len(idx), idx])
    else:
        mesh = pv.PolyData(pts)
    for name, arr in shape.point_data.items():
        mesh.point_data[name] = np.asarray(arr)
    return mesh


def legacy_ascii_digits() -> int:
    """Digits of a double in a legacy ASCII ``.vtk``: 17 where VTK (9.3+) lets them be set, else 11; float32 6."""
    from vtkmodules.vtkIOLegacy import vtkPolyDataWriter

    return 17 if hasattr(vtkPolyDataWriter(), "SetPrecision") else 11


def write_bytes(path, data) -> None:
    """Write ``data`` through Python, so a full disk or file-size limit is an OSError rather than VTK's crash."""
    with open(path, "wb") as fh:
        fh.write(data)


def save_polydata(mesh, path, *, binary: bool = True, space: str | None = None, version_42: bool = False,
                  compress: bool = True) -> None:
    """Write a PolyData as legacy ``.vtk`` or ``.vtp``, rendered by VTK into memory and written by Python, with
    the provenance; ``binary`` (else ASCII, 17 digits), ``space`` Slicer's tag (legacy: the header line;
    ``.vtp``: field data), ``version_42`` legacy 4.2 cells instead of 5.1, ``compress`` a binary ``.vtp``'s zlib."""
    from vtkmodules.vtkIOLegacy import vtkPolyDataWriter
    from vtkmodules.vtkIOXML import vtkXMLPolyDataWriter

    if space is not None and space not in SPACES:
        raise ValueError(f"space must be one of {SPACES} or None, got {space!r}")
    if str(path).lower().endswith(".vtk"):
        w = vtkPolyDataWriter()
        w.SetFileTypeToBinary() if binary else w.SetFileTypeToASCII()
        if not binary and hasattr(w, "SetPrecision"):
            w.SetPrecision(17)  # doubles read back exactly (VTK's default, 11 digits, does not)
        if version_42:
            w.SetFileVersion(42)  # vtkDataWriter.VTK_LEGACY_READER_VERSION_4_2
        w.SetHeader(_legacy_header(space))
        mesh = _with_provenance(mesh)
        tag_space(mesh, None)
    else:
        mesh = _with_provenance(mesh)
        if space is not None:
            tag_space(mesh, space)
        w = vtkXMLPolyDataWriter()
        if binary:
            w.SetDataModeToAppended()
            w.EncodeAppendedDataOff()
        else:
            w.SetDataModeToAscii()
        if not compress:
            w.SetCompressorTypeToNone()
    w.SetInputData(mesh)
    w.WriteToOutputStringOn()
    with _vtk_quiet():
        ok = w.Write()
    if not ok:
        raise ShapeFileError(path, "VTK could not render the file")
    data = w.GetOutputStdString() if isinstance(w, vtkPolyDataWriter) else w.GetOutputString()
    write_bytes(path, data.encode() if isinstance(data, str) else data)  # ASCII mode gives text


def _legacy_header(space) -> str:
    """A legacy header line ``rotflow VERSION output`` plus ``SPACE=...``: no command line, which could hold a ``SPACE=``."""
    from .provenance import version

    return f"rotflow {version()} output" + ("" if space is None else f". SPACE={space}")


def tag_provenance(mesh) -> None:
    """Set the field-data strings ``rotflow_version`` and ``rotflow_command`` of a PolyData."""
    from . import provenance

    _set_string(mesh, provenance.VERSION_KEY, provenance.version())
    _set_string(mesh, provenance.COMMAND_KEY, provenance.command())


def _with_provenance(mesh):
    """A shallow copy of ``mesh`` with its own field data and the provenance (:func:`tag_provenance`), so tagging
    it leaves the caller's mesh alone."""
    from vtkmodules.vtkCommonDataModel import vtkFieldData, vtkPolyData

    out = vtkPolyData()
    out.ShallowCopy(mesh)
    fd = vtkFieldData()
    if mesh.GetFieldData() is not None:
        fd.ShallowCopy(mesh.GetFieldData())
    out.SetFieldData(fd)
    tag_provenance(out)
    return out


def write_vtk(path, shape: Shape, *, binary: bool | None = None) -> None:
    """Write ``.vtk`` or ``.vtp`` with the point data and the space tag, every float64 bit kept; ``binary`` defaults
    to the encoding read, else binary; legacy 4.2 when read from a file older than 5 (Slicer, SPHARM-PDM), else 5.1."""
    legacy = (getattr(shape, "meta", None) or {}).get("vtk_legacy") or {}
    if binary is None:
        binary = binary_default(shape, ".vtk", True)
    old = legacy.get("version", "5.1").split(".")[0] < "5"
    save_polydata(polydata(shape), path, binary=binary, space=space_of(shape), version_42=old)


# --- header checks, run by load_polydata before VTK allocates ---------------------------------------

# Bytes per value of each legacy VTK type as VTK reads it here, and its name (an unknown type: 1; VTK refuses it).
_LEGACY_TYPES = {
    "bit": (0.125, "bits"),
    "char": (1, "int8"),
    "signed_char": (1, "int8"),
    "unsigned_char": (1, "uint8"),
    "short": (2, "int16"),
    "unsigned_short": (2, "uint16"),
    "int": (4, "int32"),
    "unsigned_int": (4, "uint32"),
    "long": (struct.calcsize("l"), f"int{8 * struct.calcsize('l')}"),
    "unsigned_long": (struct.calcsize("L"), f"uint{8 * struct.calcsize('L')}"),
    "vtkidtype": (4, "int32"),  # legacy files store ids as 32-bit ints
    "vtktypeint64": (8, "int64"),
    "vtktypeuint64": (8, "uint64"),
    "float": (4, "float32"),
    "double": (8, "float64"),
    "string": (1, "strings"),
    "utf8_string": (1, "strings"),
}
_CELL_NOUNS = {
    "POLYGONS": "polygons",
    "LINES": "lines",
    "VERTICES": "vertex cells",
    "TRIANGLE_STRIPS": "triangle strips",
    "CELLS": "cells",
}
# A line that starts with a word, as every declaration does and no number; a false match in binary data
# only refuses a file whose implied size exceeds it.
_LEGACY_LINE = re.compile(rb"\n[ \t]*([^\s\d.+-][^ \t\r\n]{0,255})[ \t]+([^\r\n]{1,512})")
_FIELD_ARRAY = re.compile(r"(\d+)\s+(\d+)\s+([A-Za-z_]\w*)\s*$", re.ASCII)  # "name ncomp ntuples type"


def _num(text: str) -> int | None:
    return int(text) if text.isascii() and text.isdigit() else None  # not "²": binary decodes as latin-1


def _count_tokens(mm, start: int, stop: int, chunk: int = 1 << 24) -> int:
    """White-space separated tokens in ``mm[start:stop]``, counted in chunks of bounded memory."""
    count, prev_space = 0, True
    for a in range(start, stop, chunk):
        buf = np.frombuffer(mm, dtype=np.uint8, count=min(chunk, stop - a), offset=a)
        space = (buf == 32) | (buf == 10) | (buf == 13) | (buf == 9)
        count += int(np.count_nonzero(~space[1:] & space[:-1])) + int(prev_space and not space[0])
        prev_space = bool(space[-1])
    return count


def _ints(mm, at: int, stop: int, count: int, binary: bool, vtype: str) -> np.ndarray:
    """The first ``count`` integers of the block after the declaration line ending at ``at``."""
    if binary:
        item = 8 if vtype.lower() in ("vtktypeint64", "vtktypeuint64", "long", "unsigned_long") else 4
        start = mm.find(b"\n", at) + 1
        return np.frombuffer(mm, dtype=f">i{item}", count=count, offset=start).astype(np.int64)
    text = bytes(mm[at:stop]).decode("latin-1")
    return np.array(text.split(maxsplit=count)[:count], dtype=np.float64)


def _check_cell_lists(path, mm, binary: bool, v5: bool, bounds: list) -> None:
    """Refuse inconsistent cell lists, which VTK walks unchecked: 4.x runs ``k id_1 .. id_k`` filling ``size``
    exactly, 5.x ``OFFSETS`` rising from 0 to the connectivity's length."""
    pending = None
    for m in _LEGACY_LINE.finditer(mm):
        key = m.group(1).decode("latin-1").upper()
        args = m.group(2).decode("latin-1").split()
        n = [_num(a) for a in args]
        stop = bounds[bisect.bisect_right(bounds, m.end())]
        if key in _CELL_NOUNS and len(n) >= 2 and None not in n[:2]:
            if v5:
                pending = (_CELL_NOUNS[key], n[0], n[1])
                continue
            cells, total = n[0], n[1]
            v = _ints(mm, m.end(), stop, total, binary, "int")
            if cells and total == 4 * cells and np.all(v[0::4] == 3):
                continue  # triangles: the common case, checked at numpy speed
            i = 0
            for _ in range(cells):
                k = int(v[i]) if i < total else -1
                if k < 0 or i + k + 1 > total:
                    raise ShapeFileError(path, f"{_CELL_NOUNS[key]}: a cell at value {i} claims {k} vertices, past the "
                                               f"{total} values declared; corrupt")
                i += k + 1
            if i != total:
                raise ShapeFileError(path, f"{_CELL_NOUNS[key]}: {cells} cells fill {i} of the {total} values declared; corrupt")
        elif key == "OFFSETS" and pending and args:
            noun, offsets, connectivity = pending
            pending = None
            off = _ints(mm, m.end(), stop, offsets, binary, args[0])
            if offsets and (off[0] != 0 or off[-1] != connectivity or np.any(np.diff(off) < 0)):
                raise ShapeFileError(path, f"{noun}: offsets must rise from 0 to the {connectivity} connectivity values; corrupt")


def _legacy_blocks(path, mm, v5: bool):
    """The data blocks a legacy file declares, in order: ``(declared, values, vtk_type, cap, at)``."""
    section, tuples = "point-data", 0  # the POINT_DATA or CELL_DATA section in force
    pending = None  # a 5.x cell block (noun, offsets, connectivity) awaiting OFFSETS / CONNECTIVITY
    for m in _LEGACY_LINE.finditer(mm):
        word = m.group(1).decode("latin-1")
        key, args = word.upper(), m.group(2).decode("latin-1").split()
        n = [_num(a) for a in args]
        field = _FIELD_ARRAY.match(" ".join(args))
        if key == "POINTS" and len(n) >= 2 and n[0] is not None:
            yield f"{n[0]} points", 3 * n[0], args[1], (limits.check_vertices, n[0], "vertices"), m.end()
        elif key in _CELL_NOUNS and len(n) >= 2 and None not in n[:2]:
            noun = _CELL_NOUNS[key]
            if v5:  # "POLYGONS offsets connectivity"; the types follow as OFFSETS and CONNECTIVITY
                pending = (noun, n[0], n[1])
            else:  # "POLYGONS cells size": size int32 values (each cell's count, then its ids)
                yield f"{n[0]} {noun} in {n[1]} values", n[1], "int", (limits.check_faces, n[0], noun), m.end()
        elif key in ("OFFSETS", "CONNECTIVITY") and pending and args:
            noun, offsets, connectivity = pending
            if key == "OFFSETS":  # one more offset than cells
                yield f"{offsets} offsets of {noun}", offsets, args[0], (limits.check_faces, max(offsets - 1, 0), noun), m.end()
            else:
                yield f"{connectivity} connectivity values of {noun}", connectivity, args[0], None, m.end()
        elif key == "CELL_TYPES" and n and n[0] is not None:
            yield f"{n[0]} cell types", n[0], "int", (limits.check_faces, n[0], "cells"), m.end()
        elif key in ("POINT_DATA", "CELL_DATA") and n and n[0] is not None:
            section, tuples = key.lower().replace("_", "-"), n[0]
            cap = (limits.check_vertices, tuples, "vertices") if key == "POINT_DATA" else (limits.check_faces, tuples, "cells")
            yield f"{key} {tuples}", 0, "int", cap, m.end()
        elif key in ("SCALARS", "VECTORS", "NORMALS", "TENSORS", "TENSORS6", "TEXTURE_COORDINATES", "COLOR_SCALARS") and len(args) >= 2:
            comps = {"VECTORS": 3, "NORMALS": 3, "TENSORS": 9, "TENSORS6": 6}.get(key)
            vtype = args[1]
            if key == "SCALARS":
                comps = n[2] if len(n) > 2 and n[2] is not None else 1
            elif key == "TEXTURE_COORDINATES" and len(n) > 2:
                comps, vtype = n[1], args[2]
            elif key == "COLOR_SCALARS":
                comps, vtype = n[1], "unsigned_char"
            if comps is not None:
                yield f"{section} array '{args[0]}' of {tuples} x {comps} values", tuples * comps, vtype, None, m.end()
        elif key == "LOOKUP_TABLE" and len(n) >= 2 and n[1] is not None:
            yield f"lookup table '{args[0]}' of {n[1]} colours", 4 * n[1], "unsigned_char", None, m.end()
        elif key in ("X_COORDINATES", "Y_COORDINATES", "Z_COORDINATES") and len(n) >= 2 and n[0] is not None:
            yield f"{n[0]} {key[0].lower()}-coordinates", n[0], args[1], None, m.end()
        elif key == "DIMENSIONS" and len(n) >= 3 and None not in n[:3]:
            yield f"dimensions {n[0]} x {n[1]} x {n[2]}", 0, "int", (limits.check_vertices, n[0] * n[1] * n[2], "vertices"), m.end()
        elif field and field.group(3).lower() in _LEGACY_TYPES:
            comps, count = int(field.group(1)), int(field.group(2))
            yield f"field array '{word}' of {count} x {comps} values", comps * count, field.group(3), None, m.end()


def check_legacy(path, size: int) -> None:
    """Refuse a legacy ``.vtk`` with a bad version line, blocks that cannot fit in the file (ASCII values must be
    there: VTK fills a short block with stale memory), inconsistent cell lists or counts over the caps."""
    with limits.mapped(path) as mm:
        head = mm[:1024].split(b"\n", 3)
        version = re.match(rb"\s*#\s*vtk\s+DataFile\s+Version\s+(\d+)", head[0], re.IGNORECASE)
        shown = head[0][:60].decode("latin-1", "replace").strip()
        if version is None or len(head) < 4:
            # VTK parses a mangled version line on its own and can crash on it (a fuzzed "-5.1")
            raise ShapeFileError(path, f"not a legacy VTK file (it starts '{shown}', not '# vtk DataFile Version N.N' and 3 more header lines)")
        exact = re.match(rb"\s*#\s*vtk\s+DataFile\s+Version\s+(\d{1,2})\.(\d{1,2})\s*$", head[0].rstrip(b"\r"), re.IGNORECASE)
        if exact is None or int(exact.group(1)) > 5:
            raise ShapeFileError(path, f"declares '{shown}'; rotflow reads legacy VTK files of versions 1.0 to 5.1")
        binary = head[2].strip().upper().startswith(b"BINARY")
        total = 0
        # ASCII blocks are counted token by token: VTK fills a short one with whatever memory held
        bounds = [m.start() for m in _LEGACY_LINE.finditer(mm)] + [size]
        for declared, values, vtype, cap, at in _legacy_blocks(path, mm, int(version.group(1)) >= 5):
            if values:
                item, name = _LEGACY_TYPES.get(vtype.lower(), (1, vtype))
                if binary:
                    need = math.ceil(values * item)
                    detail = f"{limits.human_bytes(need)} of {name}"
                else:
                    need = limits.ascii_bytes(values)
                    detail = f"{values} values, at least {limits.human_bytes(need)} as text"
                limits.check_fits(path, declared, detail, need, size, size)
                total += need
                if total > size:
                    detail += f", after {limits.human_bytes(total - need)} of earlier blocks"
                    limits.check_fits(path, declared, detail, total, size, size)
            if cap is not None:
                cap[0](path, cap[1], cap[2])
            limits.check_values(path, values)
            if values and not binary:
                found = _count_tokens(mm, at, bounds[bisect.bisect_right(bounds, at)])
                if found < values:
                    what = declared if "values" in declared else f"{declared} ({values} values)"
                    raise ShapeFileError(path, f"declares {what} but holds only {found} there; truncated or corrupt")
        _check_cell_lists(path, mm, binary, int(version.group(1)) >= 5, bounds)  # once every block fits


_RATIOS = {"vtkzlibdatacompressor": DEFLATE_RATIO, "vtklz4datacompressor": LZ4_RATIO, "vtklzmadatacompressor": LZMA_RATIO}
_XML_TYPES = {"Int8": 1, "UInt8": 1, "Int16": 2, "UInt16": 2, "Int32": 4, "UInt32": 4, "Int64": 8, "UInt64": 8, "Float32": 4, "Float64": 8}
_XML_TAG = re.compile(rb"<(VTKFile|Piece|Points|PointData|CellData|Verts|Lines|Strips|Polys|FieldData|DataArray)\b([^>]*)>")
_XML_ATTR = re.compile(rb"""([A-Za-z_][\w.-]*)\s*=\s*(?:"([^"]*)"|'([^']*)')""")
_XML_CELLS = ("Verts", "Lines", "Strips", "Polys")


def check_xml(path, size: int) -> None:
    """Refuse a ``.vtp`` whose ``<Piece>`` counts are not counts, whose arrays cannot fit in the file, whose
    compressed block headers are corrupt, or whose counts are over the caps (the XML head only is read)."""
    with limits.mapped(path) as mm:
        end = mm.find(b"<AppendedData")
        ratio, piece, section, total, pieces, largest = 1, {}, "", 0, [], 0
        for m in _XML_TAG.finditer(mm, 0, size if end < 0 else end):
            tag = m.group(1).decode()
            attrs = {a.decode(): (b + c).decode("utf-8", "replace") for a, b, c in _XML_ATTR.findall(m.group(2))}  # one of b, c is empty
            counts = {}
            for k, v in attrs.items():
                if k.startswith("Number"):
                    counts[k] = _num(v.strip())
                    if counts[k] is None:
                        raise ShapeFileError(path, f"<{tag}> declares {k}=\"{v[:40]}\", not a count (a whole number >= 0)")
            if tag == "VTKFile" and attrs.get("compressor"):
                ratio = _RATIOS.get(attrs["compressor"].lower(), LZMA_RATIO)  # unknown: the most generous
            if tag == "VTKFile":
                word = 8 if attrs.get("header_type", "UInt32") == "UInt64" else 4
            elif tag == "Piece":
                piece = {k: counts.get(f"NumberOf{k}", 0) for k in ("Points",) + _XML_CELLS}
                pieces.append(piece)
            elif tag != "DataArray":
                section = tag
            else:
                tuples, comps = _xml_tuples(section, piece), counts.get("NumberOfComponents", 1)
                tuples = counts.get("NumberOfTuples", tuples)
                values, item = tuples * max(comps, 1), _XML_TYPES.get(attrs.get("type", ""), 1)
                raw = values * item
                if attrs.get("format", "").lower() == "ascii":
                    need = limits.ascii_bytes(values)
                    detail = f"{values} values, at least {limits.human_bytes(need)} as text"
                else:
                    need = math.ceil(raw / ratio)
                    detail = f"{limits.human_bytes(raw)} of {attrs.get('type', 'data')}"
                    detail += f", at least {limits.human_bytes(need)} compressed" if ratio > 1 else ""
                declared = _xml_declared(section, tuples, comps, attrs.get("Name", ""))
                limits.check_fits(path, declared, detail, need, size, size)
                total += need
                limits.check_fits(path, declared, f"{detail}, after {limits.human_bytes(total - need)} of earlier arrays", total, size, size)
                if ratio > 1 and attrs.get("format", "").lower() in ("binary", "appended"):
                    exact = section in ("Points", "PointData", "CellData") or attrs.get("Name") == "offsets"
                    _check_blocks(path, mm, m.end(), attrs, raw, word, declared, end, exact=exact)
                largest = max(largest, values)
    # the caps once the sizes are known to fit: a file that cannot be true is reported as such
    for p in pieces:
        limits.check_vertices(path, p["Points"])
        for k in _XML_CELLS:
            limits.check_faces(path, p[k], k.lower())
    limits.check_vertices(path, sum(p["Points"] for p in pieces))
    limits.check_values(path, largest)


def _check_blocks(path, mm, after: int, attrs: dict, raw: int, word: int, declared: str, appended_at: int, *, exact: bool) -> None:
    """Refuse a compressed array's block header that does not describe the array or fit in the file: VTK trusts it."""
    fmt = "<I" if word == 4 else "<Q"

    def words(blob: bytes, k: int):
        return struct.unpack(f"<{k}{fmt[1]}", blob[: k * word])

    try:
        if attrs.get("format", "").lower() == "binary":
            stop = mm.find(b"<", after)
            text = b"".join(bytes(mm[after:stop if stop >= 0 else len(mm)]).split())
            first = base64.b64decode(text[: 4 * math.ceil(3 * word / 3)])
            nblocks, bsize, last = words(first, 3)
            hlen = 4 * math.ceil((3 + nblocks) * word / 3)
            if nblocks > 8 * limits.max_values() or hlen > len(text):
                raise ValueError
            sizes = words(base64.b64decode(text[:hlen]), 3 + nblocks)[3:]
            packed_len = len(base64.b64decode(text[hlen:]))
        else:
            if appended_at < 0 or "offset" not in attrs:
                return
            start = mm.find(b"_", appended_at) + 1 + int(attrs["offset"])
            encoded = b'encoding="base64"' in bytes(mm[appended_at:appended_at + 200])
            if encoded:
                return  # rare in practice; VTK's own checks stand
            nblocks, bsize, last = words(bytes(mm[start:start + 3 * word]), 3)
            if nblocks > 8 * limits.max_values() or start + (3 + nblocks) * word > len(mm):
                raise ValueError
            sizes = words(bytes(mm[start:start + (3 + nblocks) * word]), 3 + nblocks)[3:]
            packed_len = len(mm) - start - (3 + nblocks) * word
    except (ValueError, struct.error, binascii.Error):
        raise ShapeFileError(path, f"the compressed data of {declared} has a corrupt block header") from None
    whole = (nblocks - 1) * bsize + (last or bsize) if nblocks else 0
    # a cell connectivity array's length is not declared: at least one value per cell, within the caps
    fits = whole == raw if exact else raw <= whole <= 8 * limits.max_values()
    if not fits or sum(sizes) > packed_len:
        raise ShapeFileError(path, f"the compressed data of {declared} declare {whole} bytes in {nblocks} blocks "
                                   f"({sum(sizes)} compressed), but the array needs {'' if exact else 'at least '}{raw} bytes and the file holds "
                                   f"{packed_len} there; corrupt")


def _xml_tuples(section: str, piece: dict) -> int:
    """Tuples of a DataArray by where it stands (a cell array's connectivity: 1 per cell at least)."""
    if section in ("Points", "PointData"):
        return piece.get("Points", 0)
    if section == "CellData":
        return sum(piece.get(k, 0) for k in _XML_CELLS)
    return piece.get(section, 0) if section in _XML_CELLS else 0


def _xml_declared(section: str, tuples: int, comps: int, name: str) -> str:
    if section == "Points":
        return f"{tuples} points"
    if section in _XML_CELLS:
        return f"{tuples} {section.lower()} ({name or 'array'})"
    kind = {"PointData": "point-data", "CellData": "cell-data", "FieldData": "field"}.get(section, "data")
    return f"{kind} array '{name}' of {tuples} x {comps} values"


register(Format("vtk", "shape", (".vtk", ".vtp"), read_vtk, write_vtk, ("pyvista",), ("pyvista",), ("binary", "ascii"),
                holds=("mesh", "curve", "points")))
