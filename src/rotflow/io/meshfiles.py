"""PLY, OBJ, OFF (meshio) and STL (read with trimesh, written with meshio).

STL stores every triangle with its own three corners and no shared vertices. meshio's STL reader
merges equal corners and sorts them by coordinates, which would destroy the correspondence, so STL
is read with trimesh without processing: vertex ``3k + j`` is corner j of triangle k, in file order.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from . import limits
from .._optional import require
from .formats import Format, binary_default, register
from .shape import Shape, ShapeFileError, integer_faces

__all__ = ["read_meshio", "write_meshio", "read_stl", "check_ply", "check_off", "check_obj", "check_stl"]

_HEAD = 1 << 16  # a PLY or OFF header longer than this is not one meshio would read either
_PLY_SIZES = {"char": 1, "int8": 1, "uchar": 1, "uint8": 1, "short": 2, "int16": 2, "ushort": 2, "uint16": 2}
_PLY_SIZES.update({"int": 4, "int32": 4, "uint": 4, "uint32": 4, "float": 4, "float32": 4, "double": 8, "float64": 8})


def _one_line(exc: BaseException, limit: int = 160) -> str:
    text = " ".join(f"{type(exc).__name__}: {exc}".split())
    return text if len(text) <= limit else text[: limit - 3] + "..."


def read_meshio(path) -> Shape:
    """Read PLY, OBJ or OFF through meshio (vertex order kept).

    Parameters
    ----------
    path : str or Path
        The mesh file; meshio chooses the format by its suffix.

    Returns
    -------
    Shape
        The points as float64 in the file's order, the triangles (quads split in two along a
        diagonal), and the file's per-vertex arrays as point data.

    Raises
    ------
    ShapeFileError
        An incomplete PLY header, anything meshio cannot read, no points, cells other than
        triangles and quads (lines, polygons of 5 or more), faces that are not whole numbers, or
        (OBJ) more vertices than the cap.
    ImportError
        When meshio is not installed (the message names the extra, ``rotflow[io]``).

    Examples
    --------
    >>> import tempfile
    >>> from pathlib import Path
    >>> import numpy as np
    >>> from rotflow import shapes
    >>> points, faces = shapes.icosphere(1)
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     path = Path(tmp, "sphere.ply")
    ...     write_meshio(path, Shape(points, faces))
    ...     mesh = read_meshio(path)
    >>> mesh.faces.shape, np.array_equal(mesh.points, points), np.array_equal(mesh.faces, faces)
    ((80, 3), True, True)
    """
    meshio = require("meshio", f"reading {path}")
    if str(path).lower().endswith(".ply"):
        # meshio loops forever on a PLY whose header is cut short: check the header ends first.
        with open(path, "rb") as fh:
            head = fh.read(1 << 16)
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
    if str(path).lower().endswith(".obj"):
        limits.check_vertices(path, len(points))  # the precheck counted "v " lines; this is exact
    data = {k: np.asarray(v) for k, v in m.point_data.items()}
    shape = Shape(points, faces, True, data, str(path))
    if str(path).lower().endswith(".ply") and fmt is not None:  # PLY outputs are written in it again
        shape.meta["encoding"] = {"ply": "ascii" if fmt.group(1) == b"ascii" else "binary"}
    return shape


def read_stl(path) -> Shape:
    """Read STL (ascii or binary) as its triangles' corners, in file order (see module notes).

    Parameters
    ----------
    path : str or Path
        The STL file.

    Returns
    -------
    Shape
        ``3 m`` points for ``m`` triangles (vertex ``3k + j`` is corner j of triangle k; corners
        shared by several triangles are repeated, not merged) and faces ``[[0, 1, 2], [3, 4, 5], ...]``.

    Raises
    ------
    ShapeFileError
        Anything trimesh cannot read, no triangles, or more corners than the vertex cap.
    ImportError
        When trimesh is not installed (the message names the extra, ``rotflow[io]``).

    Notes
    -----
    STL has no shared vertices. Merging equal corners (as meshio's STL reader does, which also
    sorts them) would lose the correspondence between files that rotflow relies on, so none is
    done: meshes meant to correspond vertex by vertex are better stored in a format that shares
    vertices (PLY, OBJ, OFF, VTK).

    Examples
    --------
    >>> import tempfile
    >>> from pathlib import Path
    >>> from rotflow import shapes
    >>> points, faces = shapes.icosphere(0)
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     path = Path(tmp, "sphere.stl")
    ...     write_meshio(path, Shape(points, faces))
    ...     soup = read_stl(path)
    >>> soup.points.shape, soup.faces[:2].tolist()  # 20 triangles, 3 corners each
    ((60, 3), [[0, 1, 2], [3, 4, 5]])
    """
    trimesh = require("trimesh", f"reading {path}")
    try:
        m = trimesh.load(str(path), file_type="stl", process=False, force="mesh")
    except Exception as exc:
        raise ShapeFileError(path, f"not a readable STL file ({_one_line(exc)})") from exc
    points = np.asarray(m.vertices, dtype=np.float64)
    if len(points) == 0:
        raise ShapeFileError(path, "has no triangles (empty or truncated file)")
    limits.check_vertices(path, len(points), "vertices (triangle corners)")  # exact, where ASCII was estimated
    encoding = "binary" if _stl_is_binary(path) else "ascii"  # STL outputs are written in it again
    return Shape(points, np.asarray(m.faces, dtype=np.int64), True, {}, str(path), {"encoding": {"stl": encoding}})


def _stl_is_binary(path) -> bool:
    """A binary STL is exactly ``84 + 50 n`` bytes for the count n in its header (its 80-byte
    header may start with ``solid`` too); any other file is ASCII."""
    size = Path(path).stat().st_size
    with open(path, "rb") as fh:
        head = fh.read(84)
    return len(head) == 84 and size == 84 + 50 * int.from_bytes(head[80:84], "little")


def write_meshio(path, shape: Shape, *, binary: bool | None = None) -> None:
    """Write PLY, OBJ, OFF or STL through meshio (3D meshes only).

    Indices as 32-bit integers, which every one of these formats stores. Point data is not written.
    The file records rotflow's version and command line, and 3D Slicer's coordinate tag of a tagged
    shape (``meta["space"]``), where meshio writes its own comment (:func:`_sign`).

    Parameters
    ----------
    path : str or Path
        The file, written directly (:func:`rotflow.io.write_shape` makes it atomic); its suffix
        (``.ply``, ``.obj``, ``.off``, ``.stl``) chooses the format.
    shape : Shape
        A 3D triangle mesh.
    binary : bool, optional
        PLY and STL: binary data or ASCII text. Default: the encoding of the file of the same
        format the shape was read from (``meta["encoding"]``), else ASCII. Binary PLY keeps the
        float64 coordinates; binary STL stores float32 (about 7 significant digits, as the format
        prescribes), where ASCII STL and PLY write every digit of the doubles. OBJ and OFF are
        text only (``binary`` must be None).

    Raises
    ------
    ShapeFileError
        When ``shape`` is not a 3D mesh (the message suggests formats for curves and point sets),
        or ``binary`` is given for OBJ or OFF.
    ImportError
        When meshio is not installed.

    Examples
    --------
    >>> import tempfile
    >>> from pathlib import Path
    >>> from rotflow import shapes
    >>> points, faces = shapes.icosphere(0)
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     path = Path(tmp, "sphere.off")
    ...     write_meshio(path, Shape(points, faces))
    ...     print([line for line in path.read_text().splitlines() if line][:3])
    ['OFF', '# rotflow 0.1.0: python API', '12 20 0']
    """
    meshio = require("meshio", f"writing {path}")
    if shape.faces is None or shape.dim != 3:
        raise ShapeFileError(path, "this format holds 3D triangle meshes; write curves and point sets as .csv, .npy or .vtp")
    fmt = Path(path).suffix.lower()
    if fmt in (".ply", ".stl"):
        kwargs = {"binary": binary_default(shape, fmt, False) if binary is None else bool(binary)}
    elif binary is not None:
        raise ShapeFileError(path, f"{fmt} files are text only; ASCII or binary is chosen for .vtk, .vtp, .ply and .stl")
    else:
        kwargs = {}
    faces = np.asarray(shape.faces, dtype=np.int32)  # every one of these formats stores 32-bit indices
    meshio.write(str(path), meshio.Mesh(shape.points, [("triangle", faces)]), **kwargs)
    _sign(path, fmt, getattr(shape, "meta", None) or {})


#: meshio's own line in each format it writes (the first of its kind in the file), replaced by ours
_MESHIO_LINES = {".ply": b"comment Created by meshio", ".obj": b"# Created by meshio", ".off": b"# Created by meshio"}
_STL_HEADER = 80


def _sign(path, fmt: str, meta: dict) -> None:
    """Put rotflow's provenance (and Slicer's coordinate tag) where meshio wrote its own line.

    PLY: ``comment SPACE=RAS`` (when the shape is tagged) and ``comment rotflow VERSION: COMMAND``
    in place of meshio's ``comment Created by meshio ...``; OBJ and OFF: the same as ``#`` lines; a
    binary STL: its 80-byte header (``SPACE=RAS rotflow VERSION: COMMAND``, cut to fit and padded
    with spaces); an ASCII STL: the same line, whole, as the solid's name (``solid SPACE=RAS ...``,
    where VTK's and Slicer's writers put their header). 3D Slicer reads ``SPACE=`` in these places
    (PLY comments, the OBJ comment, the STL header); the command writes ``SPACE=`` as
    ``SPACE\x3d`` so that a file name is never taken for a tag.
    """
    from . import provenance
    from .vtk import space_of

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
            from .vtk import write_bytes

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
    from .vtk import write_bytes

    write_bytes(path, data[:at] + lines + data[end + 1:])


# --- header checks, run by rotflow.io.limits.precheck before meshio or trimesh allocates ----------


def check_ply(path, size: int) -> None:
    """Check a PLY header's ``element`` counts against the file's size and the caps.

    Binary: each record needs its scalar properties' bytes and each list's count; ASCII: 2 bytes a
    value at least (a list: its count at least). Reads the header only (up to 64 kB); run by
    :func:`rotflow.io.limits.precheck` before meshio allocates. An incomplete header is left to
    :func:`read_meshio` to refuse.

    Parameters
    ----------
    path : str or Path
        The file (non-empty).
    size : int
        The file's size in bytes.

    Raises
    ------
    ShapeFileError
        Elements whose records cannot fit in the file after its header (truncated or corrupt),
        or counts over the caps.

    Examples
    --------
    A PLY file cut short after 300 bytes:

    >>> import tempfile
    >>> from pathlib import Path
    >>> from rotflow import shapes
    >>> points, faces = shapes.icosphere(1)
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     path = Path(tmp, "sphere.ply")
    ...     write_meshio(path, Shape(points, faces))
    ...     _ = path.write_bytes(path.read_bytes()[:300])
    ...     try:
    ...         check_ply(path, 300)
    ...     except ShapeFileError as exc:
    ...         print(exc.problem)
    declares 42 'vertex' records (126 values, at least 251 bytes as text) but the file holds 300 bytes (105 bytes after its header); truncated or corrupt
    """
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
    """Check an OFF file's counts line (``nv nf ne``) against its size and the caps.

    meshio reads 3 values per vertex and 4 per face (``3 i j k``): 2 bytes each at least. Reads
    the first 64 kB only; run by :func:`rotflow.io.limits.precheck` before meshio allocates.

    Parameters
    ----------
    path : str or Path
        The file (non-empty).
    size : int
        The file's size in bytes.

    Raises
    ------
    ShapeFileError
        Counts whose values cannot fit in the file after the counts line, or over the caps.

    Examples
    --------
    >>> import tempfile
    >>> from pathlib import Path
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     path = Path(tmp, "huge.off")
    ...     _ = path.write_text("OFF\\n1000 2000 0\\n0 0 0\\n")
    ...     try:
    ...         check_off(path, path.stat().st_size)
    ...     except ShapeFileError as exc:
    ...         print(exc.problem)
    declares 1000 vertices and 2000 faces (11000 values, at least 22.0 kB as text) but the file holds 22 bytes (6 bytes after its header); truncated or corrupt
    """
    with open(path, "rb") as fh:
        head = fh.read(_HEAD)
    lines = head.split(b"\n")
    if lines[0].strip() != b"OFF":
        return  # meshio refuses it
    pos = len(lines[0]) + 1
    for line in lines[1:-1]:  # the last one may be cut short by the read
        pos += len(line) + 1
        t = line.split()
        if not t or t[0].startswith(b"#"):
            continue
        if len(t) < 2 or not (t[0].isdigit() and t[1].isdigit()):
            return  # not a counts line: meshio refuses it
        nv, nf = int(t[0]), int(t[1])
        values = 3 * nv + 4 * nf
        need = limits.ascii_bytes(values)
        detail = f"{values} values, at least {limits.human_bytes(need)} as text"
        limits.check_fits(path, f"{nv} vertices and {nf} faces", detail, need, size - pos, size)
        limits.check_vertices(path, nv)
        limits.check_faces(path, nf)
        return


def check_obj(path, size: int) -> None:
    """Count an OBJ file's ``v`` and ``f`` lines (streamed) against the caps; OBJ declares no counts.

    Run by :func:`rotflow.io.limits.precheck` before meshio reads the file.

    Parameters
    ----------
    path : str or Path
        The file (non-empty).
    size : int
        The file's size in bytes (unused: the lines are counted; every header check takes it).

    Raises
    ------
    ShapeFileError
        More ``v`` lines than the vertex cap, or more ``f`` lines than the face cap.

    Examples
    --------
    >>> import tempfile
    >>> from pathlib import Path
    >>> from rotflow.io.limits import vertex_cap
    >>> with tempfile.TemporaryDirectory() as tmp, vertex_cap(2):
    ...     path = Path(tmp, "triangle.obj")
    ...     _ = path.write_text("v 0 0 0\\nv 1 0 0\\nv 0 1 0\\nf 1 2 3\\n")
    ...     try:
    ...         check_obj(path, path.stat().st_size)
    ...     except ShapeFileError as exc:
    ...         print(exc.problem)
    has 3 vertices, more than the limit of 2 (raise it with --max-vertices or ROTFLOW_MAX_VERTICES)
    """
    v, v_tab, f, f_tab = limits.count_in_file(path, b"v ", b"v\t", b"f ", b"f\t")
    limits.check_vertices(path, v + v_tab)
    limits.check_faces(path, f + f_tab)


def check_stl(path, size: int) -> None:
    """Check an STL file's triangle count: binary (exactly ``84 + 50 n`` bytes) or ASCII (``vertex`` lines).

    A file that is neither and whose binary count needs more bytes than it holds is refused. Run by
    :func:`rotflow.io.limits.precheck` before trimesh allocates; an STL of n triangles is read as
    3 n vertices (:func:`read_stl`), and those are checked against the vertex cap.

    Parameters
    ----------
    path : str or Path
        The file (non-empty).
    size : int
        The file's size in bytes.

    Raises
    ------
    ShapeFileError
        A binary count the file cannot hold, or more triangle corners than the vertex cap.

    Examples
    --------
    A binary STL header that declares 1000 triangles, followed by one:

    >>> import tempfile
    >>> from pathlib import Path
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     path = Path(tmp, "cut.stl")
    ...     _ = path.write_bytes(bytes(80) + (1000).to_bytes(4, "little") + bytes(50))
    ...     try:
    ...         check_stl(path, path.stat().st_size)
    ...     except ShapeFileError as exc:
    ...         print(exc.problem)
    declares 1000 triangles (50.1 kB as binary STL) but the file holds 134 bytes; truncated or corrupt
    """
    with open(path, "rb") as fh:
        head = fh.read(84)
    n = int.from_bytes(head[80:84], "little") if len(head) == 84 else -1
    if n >= 0 and size == 84 + 50 * n:
        limits.check_vertices(path, 3 * n, f"vertices ({n} triangles of 3 corners)")
    elif head.lstrip()[:5].lower() == b"solid":
        corners = sum(limits.count_in_file(path, b"vertex", b"VERTEX", line_start=False))
        limits.check_vertices(path, corners, "vertices (triangle corners)")
    elif n >= 0:
        need = 84 + 50 * n
        limits.check_fits(path, f"{n} triangles", f"{limits.human_bytes(need)} as binary STL", need, size, size)


register(Format("ply", "shape", (".ply",), read_meshio, write_meshio, ("meshio",), ("meshio",), ("binary", "ascii"),
                guard=check_ply, holds=("mesh",)))
register(Format("obj", "shape", (".obj",), read_meshio, write_meshio, ("meshio",), ("meshio",), guard=check_obj, holds=("mesh",)))
register(Format("off", "shape", (".off",), read_meshio, write_meshio, ("meshio",), ("meshio",), guard=check_off, holds=("mesh",)))
register(Format("stl", "shape", (".stl",), read_stl, write_meshio, ("trimesh",), ("meshio",), ("binary", "ascii"),
                guard=check_stl, holds=("mesh",)))
