"""Legacy s-rep files: ``header.xml`` with ``up.vtp``, ``down.vtp``, ``crest.vtp`` (3D Slicer's SkeletalRepresentation).

Up and down share the hubs, row-major ``r * nCols + c``, with point data ``spokeDirection`` and
``spokeLength``; how the crest spokes are matched and the layout told is in docs/medial.md.
"""

from __future__ import annotations

from pathlib import Path
from xml.etree import ElementTree as ET

import numpy as np

from ..medial.model import MedialModel
from ..tolerances import TOL
from .._optional import require
from .formats import Format, register
from .shape import ShapeFileError
from .srep_common import refuse_merge_markers, resolve_path

__all__: list[str] = []  # read and written through rotflow.io.medial

_FIELDS = ("nRows", "nCols", "meshType", "color", "isMean", "meanStatPath", "upSpoke", "downSpoke", "crestSpoke", "crestShift")


_SPOKES = ("up", "down", "crest")


def legacy_files(path) -> list[Path]:
    """The files :func:`write_legacy` writes for the header ``path``: the three ``STEM-*.vtp``, then the header."""
    p = Path(path)
    return [p.with_name(f"{p.stem}-{k}.vtp") for k in _SPOKES] + [p]


def _read_vtp(path: Path):
    from .vtk import load_polydata

    refuse_merge_markers(path)
    mesh = load_polydata(path)  # counts checked against the file first; VTK's messages silenced
    for name in ("spokeDirection", "spokeLength"):
        if name not in mesh.point_data:
            raise ShapeFileError(path, f"has no point-data array '{name}' (not an s-rep spoke file)")
    d = np.asarray(mesh.point_data["spokeDirection"], dtype=np.float64).reshape(-1, 3)
    l = np.asarray(mesh.point_data["spokeLength"], dtype=np.float64).reshape(-1)
    if len(d) != mesh.n_points or len(l) != mesh.n_points:
        raise ShapeFileError(path, f"has {mesh.n_points} points but {len(d)} directions and {len(l)} lengths")
    return np.asarray(mesh.points, dtype=np.float64), d, l


def read_legacy(path) -> MedialModel:
    """Read a legacy s-rep from its ``header.xml`` (a lattice, or radial when the counts say so), spoke files
    from the header's folder only; ``meta`` keeps the header's fields; messages name the file at fault."""
    header = Path(path)
    data = refuse_merge_markers(header)
    try:
        root = ET.fromstring(data)
    except ET.ParseError as exc:
        raise ShapeFileError(header, f"not a readable XML header ({exc})") from exc
    if root.tag != "s-rep":
        raise ShapeFileError(header, f"root element is <{root.tag}>, expected <s-rep>")
    meta = {}
    for child in root:
        if child.tag == "color":
            meta["color"] = {c.tag: (c.text or "").strip() for c in child}
        else:
            meta[child.tag] = (child.text or "").strip()
    for key in ("nRows", "nCols", "upSpoke", "downSpoke", "crestSpoke"):
        if not meta.get(key):
            raise ShapeFileError(header, f"has no <{key}>")
    try:
        rows, cols = int(meta["nRows"]), int(meta["nCols"])
        shift = float(meta.get("crestShift") or 0.0)
    except ValueError as exc:
        raise ShapeFileError(header, f"bad number in the header ({exc})") from exc
    if not (np.isfinite(shift) and abs(shift) < 1e12) or rows < 1 or cols < 1:
        raise ShapeFileError(header, f"bad header values (nRows {rows}, nCols {cols}, crestShift {meta.get('crestShift')})")
    up, down, crest = (_read_vtp(resolve_path(meta[f"{k}Spoke"], header)) for k in _SPOKES)
    n, m = len(up[0]), len(crest[0])
    if len(down[0]) != n:
        raise ShapeFileError(header, f"up and down spoke files hold {n} and {len(down[0])} points")
    if not np.allclose(up[0], down[0], rtol=0, atol=TOL.stored_twice * (1 + np.abs(up[0]).max())):
        raise ShapeFileError(header, "up and down spokes start at different skeletal points")
    if n == rows * cols:
        layout, grid = "lattice", (rows, cols)
    elif m and n % m == 0 and n // m >= 2:
        layout, grid = "radial", (m, n // m)
    else:
        raise ShapeFileError(header, f"{n} up spokes fit neither the {rows} x {cols} lattice nor a radial layout with {m} crest spokes")
    base = dict(layout=layout, grid=grid, hubs=up[0], up_dirs=up[1], up_lengths=up[2], down_dirs=down[1], down_lengths=down[2])
    probe = MedialModel(**base, crest_atoms=[], crest_dirs=np.zeros((0, 3)), crest_lengths=[], crest_bases=np.zeros((0, 3)))
    edge = probe.edge_atoms()
    if len(edge) != m:
        raise ShapeFileError(header, f"{m} crest spokes for {len(edge)} edge atoms of the {grid[0]} x {grid[1]} {layout} layout")
    from scipy.optimize import linear_sum_assignment

    seat = crest[0] - shift * crest[1]  # undo the outward shift, then match one to one
    cost = np.linalg.norm(seat[:, None, :] - up[0][edge][None, :, :], axis=-1)
    rows_i, cols_i = linear_sum_assignment(cost)
    atoms = np.empty(m, dtype=np.int64)
    atoms[rows_i] = edge[cols_i]
    meta["files"] = {k: Path(meta[f"{k}Spoke"]).name for k in _SPOKES}
    meta["format"] = "legacy"
    try:
        return MedialModel(**base, crest_atoms=atoms, crest_dirs=crest[1], crest_lengths=crest[2], crest_bases=crest[0], meta=meta)
    except ValueError as exc:
        raise ShapeFileError(header, str(exc)) from exc


def _polydata(pv, points, dirs, lengths, cells=None, lines=None):
    mesh = pv.PolyData(np.array(points, dtype=np.float64), faces=cells, lines=lines)
    mesh.point_data["spokeDirection"] = np.array(dirs, dtype=np.float64)
    mesh.point_data["spokeLength"] = np.array(lengths, dtype=np.float64)
    # the active attributes of Slicer's files (pyvista would make the first array the scalars, no vectors)
    mesh.point_data.active_scalars_name = "spokeLength"
    mesh.point_data.active_vectors_name = "spokeDirection"
    return mesh


def write_legacy(path, model: MedialModel, *, binary: bool = True) -> None:
    """Write the header ``path`` and its three spoke files beside it (named relative to it, so the four move
    together), with the fields read and the provenance comment; a radial model not read from a legacy
    radial file is refused, since its header's numbers would read back as a lattice."""
    header = Path(path)
    a, b = model.grid
    meta = model.meta if model.meta.get("format") == "legacy" else {}
    if model.layout == "radial":
        try:
            a, b = int(meta.get("nRows")), int(meta.get("nCols"))
        except (TypeError, ValueError):
            a = b = 0
        if a < 1 or b < 1 or a * b == model.n_atoms:
            raise ShapeFileError(header, "a legacy header describes a lattice; this model has the radial layout "
                                         "(write .srep.json, as current 3D Slicer reads, or shanapy's .vtk)")
    pv = require("pyvista", f"writing {path}")
    names = dict(zip(_SPOKES, (f.name for f in legacy_files(header))))
    cells = None
    if model.layout == "lattice" and a > 1 and b > 1:
        r, c = np.meshgrid(np.arange(a - 1), np.arange(b - 1), indexing="ij")
        q = np.stack([model.index(r, c), model.index(r, c + 1), model.index(r + 1, c + 1), model.index(r + 1, c)], -1).reshape(-1, 4)
        cells = np.c_[np.full(len(q), 4), q].ravel()
    m = len(model.crest_atoms)
    ring = np.r_[m, np.arange(m)] if m else None
    from .space import space_tag
    from .vtk import save_polydata

    space = space_tag(model)  # Slicer's tag, when the model's coordinate system is known
    spokes = {"up": (model.hubs, model.up_dirs, model.up_lengths, cells, None),
              "down": (model.hubs, model.down_dirs, model.down_lengths, cells, None),
              "crest": (model.crest_bases, model.crest_dirs, model.crest_lengths, None, ring)}
    for k, (points, dirs, lengths, polygons, lines) in spokes.items():
        save_polydata(_polydata(pv, points, dirs, lengths, polygons, lines), header.parent / names[k], binary=binary, space=space)
    root = ET.Element("s-rep")
    values = {
        "nRows": str(a), "nCols": str(b), "meshType": meta.get("meshType", "Quad"), "isMean": meta.get("isMean", "False"),
        "meanStatPath": meta.get("meanStatPath", ""), "upSpoke": f"./{names['up']}", "downSpoke": f"./{names['down']}",
        "crestSpoke": f"./{names['crest']}",
    }
    if meta.get("crestShift"):
        values["crestShift"] = meta["crestShift"]
    for key in _FIELDS:
        if key == "color":
            col = ET.SubElement(root, "color")
            for ck, cv in (meta.get("color") or {"red": "0", "green": "0.5", "blue": "0"}).items():
                ET.SubElement(col, ck).text = cv
        elif key in values:
            ET.SubElement(root, key).text = values[key]
    from . import provenance

    root.append(ET.Comment(provenance.xml_comment()))  # last: XML readers skip comments, the fields keep their lines
    ET.indent(root)
    ET.ElementTree(root).write(header, xml_declaration=True, encoding="utf-8")


register(Format("legacy", "medial", (".xml",), read_legacy, write_legacy, ("pyvista",), ("pyvista",), files=legacy_files))
