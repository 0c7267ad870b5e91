"""PLY, OBJ, OFF (meshio) and STL (read with trimesh, written with meshio).

STL is read with trimesh unprocessed (vertex ``3k + j`` is corner j of triangle k): meshio merges and
sorts equal corners, which destroys the correspondence. Each format's guard checks the counts against
the caps before its library reads the file (docs/safety.md measures why).
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from . import limits
from .._optional import require
from ..limits import HEADER_BYTES as _HEAD
from .formats import Format, binary_default, register
from .shape import Shape, ShapeFileError, integer_faces

__all__: list[str] = []

_PLY_SIZES = {"char": 1, "int8": 1, "uchar": 1, "uint8": 1, "short": 2, "int16": 2, "ushort": 2, "uint16": 2}
_PLY_SIZES.update({"int": 4, "int32": 4, "uint": 4, "uint32": 4, "float": 4, "float32": 4, "double": 8, "float64": 8})


def _one_line(exc: BaseException, limit: int = 160) -> str:
    text = " ".join(f"{type(exc).__name__}: {exc}".split())
    return text if len(text) <= limit else text[: limit - 3] + "..."


def read_meshio(path) -> Shape:
    """Read PLY, OBJ or OFF through meshio in vertex order (quads split, point data kept; other cells refused)."""
    meshio = require("meshio", f"reading {path}")
    if str(path).lower().endswith(".ply"):
        # meshio loops forever on a PLY whose header is cut short: check the header ends first.
        with open(path, "rb") as fh:
            head = fh.read(_HEAD)
        if not head.startswith(b"ply") or b"end_header" not in head:
            raise ShapeFileError(path, "not a readable mesh file (no complete PLY header)")
        fmt = re.search(rb"^format[ \t]+(ascii|binary_little_endian|binary_big_endian)\b", head, re.MULTILINE)
    try:
        m = meshio.read(str(path))
    except Exception as exc:  # meshio raises many types for bad files
        raise ShapeFileError(path, f"not a readable mesh file ({_one_line(exc)})") from exc
    points = np.asarray(m.points, dtype=np.float64)
    if len(points) == 0:
        raise ShapeFileError(path, "has no points (empty or truncated file)")
    tris = [integer_faces(c.data, path) for c in m.cells if c.type == "triangle"]
    others = [c.type for c in m.cells if c.type not in ("triangle", "vertex")]
    if others:
        quads = [integer_faces(c.data, path) for c in m.cells if c.type == "quad"]
        if len(quads) + len(tris) != len([c for c in m.cells if c.type != "vertex"]):
            raise ShapeFileError(path, f"holds cells of type {sorted(set(others))}; expected triangles or quads")
        tris += [q[:, [0, 1, 2]] for q in quads] + [q[:, [0, 2, 3]] for q in quads]
    faces = np.concatenate(tris) if tris else None
    limits.check_vertices(path, len(points))
    if faces is not None:
        limits.check_faces(path, len(faces))
    data = {k: np.asarray(v) for k, v in m.point_data.items()}
    shape = Shape(points, faces, True, data, str(path))
    if str(path).lower().endswith(".ply") and fmt is not None:  # PLY outputs are written in it again
        shape.meta["encoding"] = {"ply": "ascii" if fmt.group(1) == b"ascii" else "binary"}
    return _tagged(shape, path)


# Slicer's coordinate tag where Slicer reads it (and :func:`_sign` writes it): a PLY header's comments, an
# OBJ's (or OFF's) comment lines, an STL's 80-byte header or ASCII solid name
_TAG_LINE = {".ply": rb"^comment[ \t][^\n]*?SPACE=(RAS|LPS)", ".obj": rb"^#[^\n]*?SPACE=(RAS|LPS)",
             ".off": rb"^#[^\n]*?SPACE=(RAS|LPS)", ".stl": rb"\A[^\n]*?SPACE=(RAS|LPS)"}


def _tagged(shape: Shape, path) -> Shape:
    fmt = Path(path).suffix.lower()
    with open(path, "rb") as fh:
        binary_stl = shape.meta.get("encoding", {}).get("stl") == "binary"  # read_stl has looked
        head = fh.read(_STL_HEADER if binary_stl else _HEAD)
    if fmt == ".ply":
        head = head.split(b"end_header", 1)[0]
    found = re.search(_TAG_LINE[fmt], head, re.MULTILINE)
    if found:
        shape.meta["space"] = found.group(1).decode()
    return shape


def read_stl(path) -> Shape:
    """Read STL (ASCII or binary) as its triangles' corners in file order, none merged: ``3 m`` points, ``m`` faces."""
    trimesh = require("trimesh", f"reading {path}")
    try:
        m = trimesh.load(str(path), file_type="stl", process=False, force="mesh")
    except Exception as exc:
        raise ShapeFileError(path, f"not a readable STL file ({_one_line(exc)})") from exc
    points = np.asarray(m.vertices, dtype=np.float64)
    if len(points) == 0:
        raise ShapeFileError(path, "has no triangles (empty or truncated file)")
    limits.check_vertices(path, len(points), "vertices (triangle corners)")
    encoding = "binary" if _stl_is_binary(path) else "ascii"  # STL outputs are written in it again
    return _tagged(Shape(points, np.asarray(m.faces, dtype=np.int64), True, {}, str(path), {"encoding": {"stl": encoding}}), path)


def _stl_is_binary(path) -> bool:
    """Whether an STL is binary: exactly ``84 + 50 n`` bytes for the count n in its header (it may start ``solid``)."""
    size = Path(path).stat().st_size
    with open(path, "rb") as fh:
        head = fh.read(84)
    return len(head) == 84 and size == 84 + 50 * int.from_bytes(head[80:84], "little")


def write_meshio(path, shape: Shape, *, binary: bool | None = None) -> None:
    """Write a 3D triangle mesh as PLY, OBJ, OFF or STL through meshio (32-bit indices, no point data), signed
    by :func:`_sign`; ``binary`` (PLY and STL only) defaults to the encoding read, else ASCII."""
    meshio = require("meshio", f"writing {path}")
    if shape.faces is None or shape.dim != 3:
        raise ShapeFileError(path, "this format holds 3D triangle meshes; write curves and point sets as .csv, .npy or .vtp")
    fmt = Path(path).suffix.lower()
    encoded = fmt in (".ply", ".stl")
    if binary is not None and not encoded:
        raise ShapeFileError(path, f"{fmt} files are text only; ASCII or binary is chosen for .vtk, .vtp, .ply and .stl")
    kwargs = {"binary": binary_default(shape, fmt, False) if binary is None else bool(binary)} if encoded else {}
    faces = np.asarray(shape.faces, dtype=np.int32)  # every one of these formats stores 32-bit indices
    meshio.write(str(path), meshio.Mesh(shape.points, [("triangle", faces)]), **kwargs)
    _sign(path, fmt, getattr(shape, "meta", None) or {})


#: meshio's own line in each format it writes (the first of its kind in the file), replaced by ours
_MESHIO_LINES = {".ply": b"comment Created by meshio", ".obj": b"# Created by meshio", ".off": b"# Created by meshio"}
_STL_HEADER = 80


def _sign(path, fmt: str, meta: dict) -> None:
    """Put rotflow's provenance and Slicer's coordinate tag where meshio wrote its own line (PLY and OBJ/OFF
    comments, a binary STL's header, an ASCII STL's solid name)."""
    from . import provenance
    from .vtk import space_of, write_bytes

    space = space_of(Shape(np.zeros((1, 3)), meta=dict(meta)))
    tag = [] if space is None else [f"SPACE={space}"]
    if fmt == ".stl":
        if _stl_is_binary(path):
            text = " ".join(tag + [""])
            text += provenance.line(_STL_HEADER - len(text), ascii=True)
            with open(path, "r+b") as fh:
                fh.write(text.encode("ascii").ljust(_STL_HEADER, b" "))
            return
        data = Path(path).read_bytes()
        if data.startswith(b"solid\n"):  # ASCII: the solid's name, where VTK's writer puts its header
            write_bytes(path, b"solid " + " ".join([*tag, provenance.line(ascii=True)]).encode("ascii") + data[5:])
        return
    ours = [*tag, provenance.line(ascii=True)]
    lead = b"comment " if fmt == ".ply" else b"# "
    data = Path(path).read_bytes()
    at = data.find(_MESHIO_LINES[fmt])
    if at < 0:  # another meshio: leave its file alone rather than guess
        return
    end = data.find(b"\n", at)
    lines = b"".join(lead + text.encode("ascii") + b"\n" for text in ours)
    write_bytes(path, data[:at] + lines + data[end + 1:])


def check_ply(path, size: int) -> None:
    """Refuse PLY ``element`` counts whose records cannot fit in the file after its header, or over the caps."""
    with open(path, "rb") as fh:
        head = fh.read(_HEAD)
    end = head.find(b"end_header")
    if not head.startswith(b"ply") or end < 0:
        return  # read_meshio refuses an incomplete header in its own words
    start = head.find(b"\n", end) + 1 or len(head)  # the data follow the end_header line
    binary, elements = False, []  # [name, count, bytes per record, values per record]
    for line in head[:end].decode("latin-1").splitlines():
        t = line.split()
        if len(t) >= 2 and t[0] == "format":
            binary = t[1].startswith("binary")
        elif len(t) >= 3 and t[0] == "element" and t[2].isascii() and t[2].isdigit():
            elements.append([t[1], int(t[2]), 0, 0])
        elif len(t) >= 3 and t[0] == "property" and elements:
            # a list property holds its count, then maybe no items: count its count only
            elements[-1][2] += _PLY_SIZES.get(t[2] if t[1] == "list" else t[1], 1)
            elements[-1][3] += 1
    total = 0
    for name, count, record, values in elements:
        if binary:
            need = count * record
            detail = f"{limits.human_bytes(need)} at {record} bytes each"
        else:
            need = limits.ascii_bytes(count * values)
            detail = f"{count * values} values, at least {limits.human_bytes(need)} as text"
        total += need
        limits.check_fits(path, f"{count} '{name}' records", detail, need, size - start, size)
        detail += f", after {limits.human_bytes(total - need)} of earlier records"
        limits.check_fits(path, f"{count} '{name}' records", detail, total, size - start, size)
    for name, count, _, _ in elements:
        if name == "vertex":
            limits.check_vertices(path, count)
        else:
            limits.check_faces(path, count, "faces" if name == "face" else f"'{name}' records")


def check_off(path, size: int) -> None:
    """Refuse an OFF counts line (``nv nf ne``, in the first 64 kB) over the caps (``size`` unused)."""
    with open(path, "rb") as fh:
        lines = fh.read(_HEAD).split(b"\n")
    if lines[0].strip() != b"OFF":
        return
    for line in lines[1:-1]:  # the last one may be cut short by the read
        t = line.split()
        if not t or t[0].startswith(b"#"):
            continue
        if len(t) >= 2 and t[0].isdigit() and t[1].isdigit():
            limits.check_vertices(path, int(t[0]))
            limits.check_faces(path, int(t[1]))
        return


def check_obj(path, size: int) -> None:
    """Refuse more ``v`` or ``f`` lines than the caps, counted by streaming (``size`` unused)."""
    v, v_tab, f, f_tab = limits.count_in_file(path, b"v ", b"v\t", b"f ", b"f\t")
    limits.check_vertices(path, v + v_tab)
    limits.check_faces(path, f + f_tab)


def check_stl(path, size: int) -> None:
    """Refuse an STL of more triangle corners than the vertex cap (binary: its count; ASCII: ``vertex`` words)."""
    with open(path, "rb") as fh:
        head = fh.read(84)
    n = int.from_bytes(head[80:84], "little") if len(head) == 84 else -1
    if n >= 0 and size == 84 + 50 * n:
        limits.check_vertices(path, 3 * n, f"vertices ({n} triangles of 3 corners)")
    elif head.lstrip()[:5].lower() == b"solid":
        corners = sum(limits.count_in_file(path, b"vertex", b"VERTEX", line_start=False))
        limits.check_vertices(path, corners, "vertices (triangle corners)")


register(Format("ply", "shape", (".ply",), read_meshio, write_meshio, ("meshio",), ("meshio",), ("binary", "ascii"),
                guard=check_ply, holds=("mesh",)))
register(Format("obj", "shape", (".obj",), read_meshio, write_meshio, ("meshio",), ("meshio",), guard=check_obj, holds=("mesh",)))
register(Format("off", "shape", (".off",), read_meshio, write_meshio, ("meshio",), ("meshio",), guard=check_off, holds=("mesh",)))
register(Format("stl", "shape", (".stl",), read_stl, write_meshio, ("trimesh",), ("meshio",), ("binary", "ascii"),
                guard=check_stl, holds=("mesh",)))
