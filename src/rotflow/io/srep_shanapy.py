"""shanapy's s-rep files: one legacy ``.vtk`` POLYDATA of spokes as 2-point line cells (via pyvista/VTK).

Facts (from shanapy's ``Initializer`` and ``srep_io.read_from_simulation_vtk``, and the
twisted-ellipsoid cohort of the geomstats ICLR 2021 challenge): the s-rep of ``L`` lines from the
spine to the crest, ``S`` points per line (``S = steps + 1``, ``s = 0`` on the spine), is written as
up spokes, then down spokes, then crest spokes, appended into one polydata. Spoke ``k`` is the line
cell ``(2k, 2k + 1)``: its base (skeletal point) then its tip (boundary point). Up and down spokes are
numbered line-major (line ``l``, step ``s`` is spoke ``l * S + s``) and share their bases; there is
one crest spoke per line, based at the line's last point (or shifted outward from it). No point data: a spoke's direction and
length are its tip minus its base. shanapy writes ``L = 24``, ``S = 3`` (168 spokes, 336 points) and
ASCII float32 points.

Recognition (:func:`is_shanapy_srep`): a ``.vtk`` is read as such an s-rep, not a mesh, when it is a
legacy POLYDATA with line cells and no polygons or triangle strips, every cell is the 2-point line
``(2k, 2k + 1)`` over all the points in order, and the spoke count ``N`` is ``L (2 S + 1)`` for some
``S >= 2`` for which the up and down bases agree (to 1e-5 relative: float32 files); of several such
``S``, the one for which each crest base is its line's last up base, then the smallest. Anything
else is a mesh. (Crest bases may be shifted outward from the hub, as in legacy files: kept as read.)

The model is the radial layout ``grid = (L, S)`` of :class:`rotflow.medial.MedialModel`, crest atom
``l * S + S - 1``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..medial.model import MedialModel
from ..tolerances import TOL
from .._optional import require
from .formats import Format, register
from .shape import ShapeFileError
from .srep_common import refuse_merge_markers

__all__ = ["is_shanapy_srep", "read_shanapy", "write_shanapy", "SNIFF_MAX_BYTES"]

#: A .vtk larger than this is never sniffed as an s-rep (shanapy's are about 10 kB): a big mesh is
#: not read twice just to be told apart.
SNIFF_MAX_BYTES = 64 << 20


def _bases_agree(a, b) -> bool:
    return bool(np.allclose(a, b, rtol=0, atol=TOL.stored_twice * (1 + np.abs(a).max()) + 1e-5 * (1 + np.abs(a).max())))


def _layout(base) -> tuple[int, int] | None:
    """``(L, S)`` of ``N = L (2 S + 1)`` spokes whose up and down bases agree.

    Of several, the one whose crest bases are the lines' last points; then the smallest S.
    """
    n = len(base)
    fits = []
    for s in range(2, n):
        if 2 * s + 1 > n:
            break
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
    """Whether ``path`` is an existing legacy ``.vtk`` holding a shanapy s-rep (the module's rule).

    Cheap for meshes: a file larger than :data:`SNIFF_MAX_BYTES`, not a legacy POLYDATA, or naming
    ``POLYGONS`` or ``TRIANGLE_STRIPS`` is refused before VTK parses anything.

    Parameters
    ----------
    path : str or Path
        Any file name; a missing file, or one that cannot be read, is not an s-rep.

    Returns
    -------
    bool

    Examples
    --------
    >>> import tempfile
    >>> from pathlib import Path
    >>> import numpy as np
    >>> from rotflow.medial import MedialModel
    >>> a = np.arange(4) * np.pi / 2  # 4 lines, 2 points each: spine (x = cos / 2) and crest
    >>> ring = np.c_[np.cos(a), np.sin(a), 0 * a]
    >>> hubs = np.stack([ring * [0.5, 0, 0], ring * [2, 1, 0]], axis=1).reshape(-1, 3)
    >>> up, down = np.tile([0.0, 0, 1], (8, 1)), np.tile([0.0, 0, -1], (8, 1))
    >>> m = MedialModel("radial", (4, 2), hubs, up, np.ones(8), down, np.ones(8), [1, 3, 5, 7], ring, np.ones(4), hubs[1::2])
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     write_shanapy(Path(tmp, "srep.vtk"), m)
    ...     print(is_shanapy_srep(Path(tmp, "srep.vtk")), is_shanapy_srep(Path(tmp, "missing.vtk")))
    True False
    """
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
    """Read a shanapy s-rep ``.vtk`` (spokes as 2-point line cells) as a radial model.

    Parameters
    ----------
    path : str or Path
        The legacy VTK file.

    Returns
    -------
    MedialModel
        The radial layout ``(L, S)`` (see the module notes), directions and lengths from tip minus
        base. ``meta`` records the format and how the points were stored (``"points_dtype"``,
        ``"binary"``), which :func:`write_shanapy` repeats by default.

    Raises
    ------
    ShapeFileError
        Merge-conflict markers, a file VTK cannot read, cells other than the 2-point spokes in
        point order, a spoke count or bases that fit no layout, non-finite coordinates, or a
        zero-length spoke.
    ImportError
        When pyvista is not installed.

    Examples
    --------
    >>> import tempfile
    >>> from pathlib import Path
    >>> import numpy as np
    >>> from rotflow.medial import MedialModel
    >>> a = np.arange(4) * np.pi / 2  # 4 lines, 2 points each: spine (x = cos / 2) and crest
    >>> ring = np.c_[np.cos(a), np.sin(a), 0 * a]
    >>> hubs = np.stack([ring * [0.5, 0, 0], ring * [2, 1, 0]], axis=1).reshape(-1, 3)
    >>> up, down = np.tile([0.0, 0, 1], (8, 1)), np.tile([0.0, 0, -1], (8, 1))
    >>> m = MedialModel("radial", (4, 2), hubs, up, np.ones(8), down, np.ones(8), [1, 3, 5, 7], ring, np.ones(4), hubs[1::2])
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     write_shanapy(Path(tmp, "srep.vtk"), m, binary=False, points_dtype="float32")
    ...     back = read_shanapy(Path(tmp, "srep.vtk"))
    >>> back.layout, back.grid, back.crest_atoms.tolist(), back.meta["points_dtype"], back.meta["binary"]
    ('radial', (4, 2), [1, 3, 5, 7], 'float32', False)
    """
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
    """Write a radial model as a shanapy s-rep ``.vtk``: up, down, crest spokes as 2-point lines.

    Parameters
    ----------
    path : str or Path
        The file, written directly (not atomic by itself).
    model : MedialModel
        A radial model whose crest atoms are the lines' last points (as every radial model rotflow
        reads has); the crest spokes are written in line order.
    binary : bool, optional
        BINARY rather than ASCII legacy VTK.
    points_dtype : {"float32", "float64"}, optional
        The point type (VTK writes float32 ASCII to 6 significant digits, float64 ASCII to 11).

        With neither given, the file is written as the one the model was read from (shanapy's
        float32 ASCII: a model read and written back gives the same points) when that loses nothing
        (to ``TOL.stored_twice`` of the points' size); otherwise, and for models from other
        formats, as exact BINARY float64 (shanapy's ``vtkPolyDataReader`` reads both).

    Raises
    ------
    ShapeFileError
        A lattice model, or crest atoms that are not one per line at its end.
    ImportError
        When pyvista is not installed.

    Examples
    --------
    >>> import tempfile
    >>> from pathlib import Path
    >>> import numpy as np
    >>> from rotflow.medial import MedialModel
    >>> a = np.arange(4) * np.pi / 2  # 4 lines, 2 points each: spine (x = cos / 2) and crest
    >>> ring = np.c_[np.cos(a), np.sin(a), 0 * a]
    >>> hubs = np.stack([ring * [0.5, 0, 0], ring * [2, 1, 0]], axis=1).reshape(-1, 3)
    >>> up, down = np.tile([0.0, 0, 1], (8, 1)), np.tile([0.0, 0, -1], (8, 1))
    >>> m = MedialModel("radial", (4, 2), hubs, up, np.ones(8), down, np.ones(8), [1, 3, 5, 7], ring, np.ones(4), hubs[1::2])
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     write_shanapy(Path(tmp, "a.vtk"), m)
    ...     back = read_shanapy(Path(tmp, "a.vtk"))
    ...     print(Path(tmp, "a.vtk").read_bytes().splitlines()[2:5])
    [b'BINARY', b'DATASET POLYDATA', b'FIELD FieldData 2']
    >>> np.array_equal(back.up_ends(), m.up_ends()), np.array_equal(back.hubs, m.hubs)
    (True, True)
    """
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
        # VTK writes float32 ascii to 6 digits, float64 ascii to 11: keep the file's form only when
        # that loses nothing (a model read and written back), else write exact binary float64
        from .vtk import load_polydata

        got = np.asarray(load_polydata(Path(path)).points, dtype=np.float64)
        if not np.allclose(got, pts, rtol=0, atol=TOL.stored_twice * (1 + np.abs(pts).max())):
            save_polydata(pv.PolyData(pts, lines=cells), Path(path), binary=True)


# A .vtk is a mesh unless its content is an s-rep: is_shanapy_srep decides (see rotflow.io.formats.find).
register(Format("shanapy", "medial", (".vtk",), read_shanapy, write_shanapy, ("pyvista",), ("pyvista",), sniff=is_shanapy_srep))
