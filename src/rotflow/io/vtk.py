"""Legacy VTK (.vtk, SPHARM-PDM's and Slicer's meshes) and VTK XML PolyData (.vtp), through pyvista."""

from __future__ import annotations

import re
from contextlib import contextmanager

import numpy as np

from ._optional import require
from .shape import Shape, ShapeFileError

__all__ = ["read_vtk", "write_vtk", "polydata", "save_polydata", "write_bytes"]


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
    faces = mesh.irregular_faces
    if len(faces) == 0:
        return None
    sizes = np.array([len(f) for f in faces])
    if np.all(sizes == 3):
        return np.asarray(faces, dtype=np.int64).reshape(-1, 3)
    if np.any(sizes < 3):
        raise ShapeFileError(path, "has polygons with fewer than 3 vertices")
    # Fan triangulation of each polygon: adds no vertex and keeps the vertex order.
    tris = [np.c_[np.full(len(f) - 2, f[0]), f[1:-1], f[2:]] for f in faces]
    return np.concatenate(tris).astype(np.int64)


def read_vtk(path) -> Shape:
    """Read a legacy ``.vtk`` or XML ``.vtp`` file: points, triangles (polygons fan-triangulated)."""
    pv = require("pyvista", f"reading {path}")
    from pyvista.core.utilities.observers import VtkErrorCatcher

    try:
        with _vtk_quiet(), VtkErrorCatcher(raise_errors=True, send_to_logging=False):
            mesh = pv.read(str(path))
    except (RuntimeError, ValueError, OSError) as exc:
        msg = str(exc).strip().splitlines()[-1] if str(exc).strip() else type(exc).__name__
        msg = re.sub(r"^.*?\(0x[0-9a-f]+\):\s*", "", msg)  # drop VTK's "vtkReader (0x...):" prefix
        raise ShapeFileError(path, f"not a readable VTK file ({msg})") from exc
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
    return Shape(points, faces, closed, data, str(path))


def polydata(shape: Shape):
    """The shape as a ``pyvista.PolyData`` (2D points padded with z = 0; curves as a polyline)."""
    pv = require("pyvista", "writing VTK files")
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


def write_bytes(path, data) -> None:
    """Write ``data`` to ``path`` through Python, so a full disk or a file-size limit is an OSError."""
    with open(path, "wb") as fh:
        fh.write(data)


def save_polydata(mesh, path, *, binary: bool = True) -> None:
    """Write a PolyData as legacy ``.vtk`` or XML ``.vtp`` by suffix.

    VTK renders the file into memory and Python writes it: VTK's own file output crashes the
    process (SIGSEGV) when the disk fills up, where Python raises ENOSPC and the output is removed.
    """
    from vtkmodules.vtkIOLegacy import vtkPolyDataWriter
    from vtkmodules.vtkIOXML import vtkXMLPolyDataWriter

    if str(path).lower().endswith(".vtk"):
        w = vtkPolyDataWriter()
        w.SetFileTypeToBinary() if binary else w.SetFileTypeToASCII()
    else:
        w = vtkXMLPolyDataWriter()
        if binary:
            w.SetDataModeToAppended()
            w.EncodeAppendedDataOff()
        else:
            w.SetDataModeToAscii()
    w.SetInputData(mesh)
    w.WriteToOutputStringOn()
    with _vtk_quiet():
        ok = w.Write()
    if not ok:
        raise ShapeFileError(path, "VTK could not render the file")
    write_bytes(path, w.GetOutputStdString() if isinstance(w, vtkPolyDataWriter) else w.GetOutputString())


def write_vtk(path, shape: Shape, *, binary: bool = True) -> None:
    """Write ``.vtk`` (legacy) or ``.vtp`` (XML); float64 points are kept as float64."""
    save_polydata(polydata(shape), path, binary=binary)
