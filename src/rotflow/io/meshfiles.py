"""PLY, OBJ, OFF (meshio) and STL (read with trimesh, written with meshio).

STL stores every triangle with its own three corners and no shared vertices. meshio's STL reader
merges equal corners and sorts them by coordinates, which would destroy the correspondence, so STL
is read with trimesh without processing: vertex ``3k + j`` is corner j of triangle k, in file order.
"""

from __future__ import annotations

import numpy as np

from ._optional import require
from .shape import Shape, ShapeFileError

__all__ = ["read_meshio", "write_meshio", "read_stl"]


def _one_line(exc: BaseException, limit: int = 160) -> str:
    text = " ".join(f"{type(exc).__name__}: {exc}".split())
    return text if len(text) <= limit else text[: limit - 3] + "..."


def read_meshio(path) -> Shape:
    """Read PLY, OBJ or OFF through meshio (vertex order kept)."""
    meshio = require("meshio", f"reading {path}")
    if str(path).lower().endswith(".ply"):
        # meshio loops forever on a PLY whose header is cut short: check the header ends first.
        with open(path, "rb") as fh:
            head = fh.read(1 << 16)
        if not head.startswith(b"ply") or b"end_header" not in head:
            raise ShapeFileError(path, "not a readable mesh file (no complete PLY header)")
    try:
        m = meshio.read(str(path))
    except Exception as exc:  # meshio raises many types for bad files
        raise ShapeFileError(path, f"not a readable mesh file ({_one_line(exc)})") from exc
    points = np.asarray(m.points, dtype=np.float64)
    if len(points) == 0:
        raise ShapeFileError(path, "has no points (empty or truncated file)")
    tris = [np.asarray(c.data, dtype=np.int64) for c in m.cells if c.type == "triangle"]
    others = [c.type for c in m.cells if c.type not in ("triangle", "vertex")]
    if others:
        quads = [np.asarray(c.data, dtype=np.int64) for c in m.cells if c.type == "quad"]
        if len(quads) + len(tris) != len([c for c in m.cells if c.type != "vertex"]):
            raise ShapeFileError(path, f"holds cells of type {sorted(set(others))}; expected triangles or quads")
        tris += [q[:, [0, 1, 2]] for q in quads] + [q[:, [0, 2, 3]] for q in quads]
    faces = np.concatenate(tris) if tris else None
    data = {k: np.asarray(v) for k, v in m.point_data.items()}
    return Shape(points, faces, True, data, str(path))


def read_stl(path) -> Shape:
    """Read STL (ascii or binary) as its triangles' corners, in file order (see module notes)."""
    trimesh = require("trimesh", f"reading {path}")
    try:
        m = trimesh.load(str(path), file_type="stl", process=False, force="mesh")
    except Exception as exc:
        raise ShapeFileError(path, f"not a readable STL file ({_one_line(exc)})") from exc
    points = np.asarray(m.vertices, dtype=np.float64)
    if len(points) == 0:
        raise ShapeFileError(path, "has no triangles (empty or truncated file)")
    return Shape(points, np.asarray(m.faces, dtype=np.int64), True, {}, str(path))


def write_meshio(path, shape: Shape) -> None:
    """Write PLY, OBJ, OFF or STL through meshio (3D meshes only)."""
    meshio = require("meshio", f"writing {path}")
    if shape.faces is None or shape.dim != 3:
        raise ShapeFileError(path, "this format holds 3D triangle meshes; write curves and point sets as .csv, .npy or .vtp")
    kwargs = {"binary": False} if str(path).lower().endswith((".ply", ".stl")) else {}
    faces = np.asarray(shape.faces, dtype=np.int32)  # every one of these formats stores 32-bit indices
    meshio.write(str(path), meshio.Mesh(shape.points, [("triangle", faces)]), **kwargs)
