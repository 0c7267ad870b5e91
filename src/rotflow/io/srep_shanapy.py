"""shanapy's s-rep files: one legacy ``.vtk`` POLYDATA of spokes as 2-point line cells, read as the radial
``grid = (L, S)``; the layout, and which ``.vtk`` is one (:func:`is_shanapy_srep`), are in docs/medial.md."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..medial.model import MedialModel
from ..tolerances import TOL
from .._optional import require
from ..limits import SNIFF_MAX_BYTES
from .formats import Format, register
from .shape import ShapeFileError
from .srep_common import refuse_merge_markers

__all__: list[str] = []  # read and written through rotflow.io.medial


def _bases_agree(a, b) -> bool:
    return bool(np.allclose(a, b, rtol=0, atol=TOL.stored_twice * (1 + np.abs(a).max()) + 1e-5 * (1 + np.abs(a).max())))


def _layout(base) -> tuple[int, int] | None:
    """``(L, S)`` of ``N = L (2 S + 1)`` spokes whose up and down bases agree (1e-5 relative, for float32 files);
    of several, the one whose crest bases are the lines' last points, then the smallest S."""
    n = len(base)
    fits = []
    for s in range(2, (n - 1) // 2 + 1):  # 2 s + 1 <= n
        if n % (2 * s + 1):
            continue
        lines = n // (2 * s + 1)
        k = lines * s
        up, down, crest = base[:k], base[k:2 * k], base[2 * k:]
        if _bases_agree(up, down):
            fits.append((not _bases_agree(crest, up[s - 1::s]), s, lines))
    return (min(fits)[2], min(fits)[1]) if fits else None


def _spokes(path: Path):
    """The polydata of a candidate file, its spoke bases and tips, or the reason it is not one."""
    from .vtk import load_polydata

    mesh = load_polydata(path)
    if mesh.n_points == 0 or mesh.n_lines == 0:
        return None, "has no line cells"
    if mesh.n_cells != mesh.n_lines:
        return None, "has cells other than lines (polygons, strips or vertices)"
    lines = np.asarray(mesh.lines)
    n = mesh.n_points // 2
    want = np.c_[np.full(n, 2), np.arange(2 * n).reshape(-1, 2)].ravel()
    if mesh.n_points % 2 or not np.array_equal(lines, want):
        return None, "its lines are not the 2-point spokes (0, 1), (2, 3), ... over all its points"
    p = np.asarray(mesh.points, dtype=np.float64)
    return (mesh, p[0::2], p[1::2]), None


def is_shanapy_srep(path) -> bool:
    """Whether ``path`` is an existing legacy ``.vtk`` holding a shanapy s-rep; cheap for meshes (size, header
    and ``POLYGONS``/``TRIANGLE_STRIPS`` checked before VTK parses anything)."""
    p = Path(path)
    try:
        if not p.is_file() or p.stat().st_size > SNIFF_MAX_BYTES:
            return False
        data = p.read_bytes()
    except OSError:
        return False
    head = data[:1024]
    if not head.startswith(b"# vtk DataFile") or b"DATASET POLYDATA" not in head:
        return False
    if b"\nPOLYGONS " in data or b"\nTRIANGLE_STRIPS " in data or b"\nLINES " not in data:
        return False
    try:
        got, _ = _spokes(p)
    except (ShapeFileError, ImportError, ValueError):
        return False
    return got is not None and _layout(got[1]) is not None


def read_shanapy(path) -> MedialModel:
    """Read a shanapy s-rep ``.vtk`` as the radial MedialModel ``(L, S)``; ``meta`` records the points' storage
    (``"points_dtype"``, ``"binary"``) for :func:`write_shanapy`."""
    p = Path(path)
    data = refuse_merge_markers(p)
    got, why = _spokes(p)
    if got is None:
        raise ShapeFileError(p, f"not a shanapy s-rep: {why}")
    mesh, base, tip = got
    bad = ~np.isfinite(np.c_[base, tip]).all(axis=1)
    if bad.any():  # (a NaN base fit no layout, a NaN tip read as a zero-length spoke)
        raise ShapeFileError(p, f"has non-finite coordinates (NaN or inf) in spoke {int(np.argmax(bad))}")
    shape = _layout(base)
    if shape is None:
        raise ShapeFileError(p, f"not a shanapy s-rep: {len(base)} spokes fit no layout of L lines x S steps "
                                "(L S up, L S down on the same bases, L crest at each line's end)")
    lines, s = shape
    vec = tip - base
    length = np.linalg.norm(vec, axis=1)
    if not np.all(length > 0):
        raise ShapeFileError(p, f"spoke {int(np.argmin(length))} has zero length")
    dirs = vec / length[:, None]
    k = lines * s
    up, down, crest = slice(0, k), slice(k, 2 * k), slice(2 * k, None)
    binary = b"\nBINARY" in data[:1024]
    meta = {"format": "shanapy", "points_dtype": str(np.asarray(mesh.points).dtype), "binary": binary}
    try:
        return MedialModel("radial", (lines, s), base[up], dirs[up], length[up], dirs[down], length[down],
                           np.arange(lines) * s + s - 1, dirs[crest], length[crest], base[crest], meta)
    except ValueError as exc:
        raise ShapeFileError(p, str(exc)) from exc


def write_shanapy(path, model: MedialModel, *, binary: bool | None = None, points_dtype: str | None = None) -> None:
    """Write a radial model as a shanapy s-rep ``.vtk``: as read (float32 ASCII) when that loses nothing
    (``TOL.stored_twice``), else exact BINARY float64, which shanapy reads too."""
    if model.layout != "radial":
        raise ShapeFileError(path, "a shanapy s-rep .vtk holds the radial layout; this model is a lattice (write .xml or .m3d)")
    lines, s = model.grid
    ends = np.arange(lines) * s + s - 1
    order = np.argsort(model.crest_atoms, kind="stable")
    if not np.array_equal(model.crest_atoms[order], ends):
        raise ShapeFileError(path, "a shanapy s-rep has one crest spoke at the end of each line; this model's crest atoms differ")
    pv = require("pyvista", f"writing {path}")
    from .vtk import save_polydata

    meta = model.meta if model.meta.get("format") == "shanapy" else {}
    as_read = binary is None and points_dtype is None
    binary = meta.get("binary", True) if binary is None else binary
    dtype = np.dtype(points_dtype or meta.get("points_dtype", "float64"))
    base = np.concatenate([model.hubs, model.hubs, model.crest_bases[order]])
    tip = np.concatenate([model.up_ends(), model.down_ends(), model.crest_ends()[order]])
    pts = np.empty((2 * len(base), 3), dtype=np.float64)
    pts[0::2], pts[1::2] = base, tip
    n = len(base)
    cells = np.c_[np.full(n, 2), np.arange(2 * n).reshape(-1, 2)].ravel()
    save_polydata(pv.PolyData(pts.astype(dtype), lines=cells), Path(path), binary=binary)
    if as_read and not (binary and dtype == np.float64):
        # VTK writes float32 ascii to 6 digits, float64 to 11: the file's form only when it loses nothing
        from .vtk import load_polydata

        got = np.asarray(load_polydata(Path(path)).points, dtype=np.float64)
        if not np.allclose(got, pts, rtol=0, atol=TOL.stored_twice * (1 + np.abs(pts).max())):
            save_polydata(pv.PolyData(pts, lines=cells), Path(path), binary=True)


register(Format("shanapy", "medial", (".vtk",), read_shanapy, write_shanapy, ("pyvista",), ("pyvista",), sniff=is_shanapy_srep))
