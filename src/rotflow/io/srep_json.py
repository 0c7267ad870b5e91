"""``.srep.json``: the EllipticalSRep of current 3D Slicer / SlicerSALT (radial layout; docs/medial.md).

Lines of ``Steps + 1`` points from the spine to the crest, each with an Up- and DownSpoke, the last
also a CrestSpoke; a spoke's Direction is the whole vector, each vector in its own CoordinateSystem.
rotflow holds RAS, writes the system read (LPS for new models), doubles as ``0.0`` (Slicer is strict).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ..medial.model import MedialModel
from ..tolerances import TOL
from .formats import Format, register
from .shape import ShapeFileError
from .srep_common import refuse_merge_markers

__all__ = ["write_srep_json", "slicer_type_errors"]  # read through rotflow.io.medial.read_medial

_SIGN = {"RAS": np.array([1.0, 1.0, 1.0]), "LPS": np.array([-1.0, -1.0, 1.0])}


def _vector(v, where, path, systems):
    try:
        system = v["CoordinateSystem"]
        value = np.asarray(v["Value"], dtype=np.float64)
    except (KeyError, TypeError, ValueError) as exc:
        raise ShapeFileError(path, f"{where}: expected {{'CoordinateSystem': ..., 'Value': [x, y, z]}}") from exc
    if system not in _SIGN:
        raise ShapeFileError(path, f"{where}: unknown CoordinateSystem {system!r} (expected 'LPS' or 'RAS')")
    if value.shape != (3,):
        raise ShapeFileError(path, f"{where}: Value must hold 3 numbers")
    if not (np.isfinite(value).all() and np.abs(value).max() <= 1e12):
        raise ShapeFileError(path, f"{where}: Value {value.tolist()} is not a finite coordinate of magnitude up to 1e12")
    systems.append(system)
    return value * _SIGN[system]  # to RAS


def _spoke(s, where, path, systems):
    if not isinstance(s, dict) or "SkeletalPoint" not in s or "Direction" not in s:
        raise ShapeFileError(path, f"{where}: a spoke needs 'SkeletalPoint' and 'Direction'")
    base = _vector(s["SkeletalPoint"], where + ".SkeletalPoint", path, systems)
    vec = _vector(s["Direction"], where + ".Direction", path, systems)
    length = float(np.linalg.norm(vec))
    if not length > 0:
        raise ShapeFileError(path, f"{where}: zero-length spoke")
    return base, vec / length, length


def read_srep_json(path) -> MedialModel:
    """Read a ``.srep.json`` as a radial MedialModel ``(CrestPoints, Steps + 1)``, every vector converted to RAS;
    ``meta`` keeps the system most vectors were in and the ``Display``; a breach of the form is a
    ShapeFileError naming its place (``Skeleton[l][s].UpSpoke``).
    """
    p = Path(path)
    text = refuse_merge_markers(p)
    try:
        doc = json.loads(text)
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise ShapeFileError(p, f"not valid JSON ({exc})") from exc
    except RecursionError as exc:
        raise ShapeFileError(p, "is nested too deeply to be an s-rep") from exc
    if not isinstance(doc, dict) or "EllipticalSRep" not in doc:
        raise ShapeFileError(p, "has no 'EllipticalSRep' (not a Slicer s-rep)")
    srep = doc["EllipticalSRep"]
    try:
        lines, steps, skel = srep["CrestPoints"], srep["Steps"], srep["Skeleton"]
    except (KeyError, TypeError) as exc:
        raise ShapeFileError(p, "EllipticalSRep needs CrestPoints, Steps and Skeleton") from exc
    if not (isinstance(lines, int) and isinstance(steps, int)) or lines < 3 or steps < 1:
        raise ShapeFileError(p, f"CrestPoints and Steps must be integers (>= 3 and >= 1), got {lines!r} and {steps!r}")
    if not isinstance(skel, list) or len(skel) != lines or any(not isinstance(l, list) or len(l) != steps + 1 for l in skel):
        raise ShapeFileError(p, f"Skeleton must hold {lines} lines of {steps + 1} points")
    systems: list = []
    hubs, up, down = [], [], []
    cb, cd, cl = [], [], []
    for l, line in enumerate(skel):
        for s, point in enumerate(line):
            where = f"Skeleton[{l}][{s}]"
            if not isinstance(point, dict) or "UpSpoke" not in point or "DownSpoke" not in point:
                raise ShapeFileError(p, f"{where}: needs an UpSpoke and a DownSpoke")
            ub, ud, ul = _spoke(point["UpSpoke"], where + ".UpSpoke", p, systems)
            db, dd, dl = _spoke(point["DownSpoke"], where + ".DownSpoke", p, systems)
            if not np.allclose(ub, db, rtol=0, atol=TOL.stored_twice * (1 + np.abs(ub).max())):
                raise ShapeFileError(p, f"{where}: up and down spokes start at different skeletal points")
            hubs.append(ub), up.append((ud, ul)), down.append((dd, dl))
            has_crest = "CrestSpoke" in point
            if s == steps and not has_crest:
                raise ShapeFileError(p, f"{where}: the last step of a line needs a CrestSpoke")
            if s < steps and has_crest:
                raise ShapeFileError(p, f"{where}: a CrestSpoke is allowed only at the last step ({steps})")
            if has_crest:
                b, d, length = _spoke(point["CrestSpoke"], where + ".CrestSpoke", p, systems)
                cb.append(b), cd.append(d), cl.append(length)
    meta = {"format": "srep.json", "coordinate_system": max(set(systems), key=systems.count) if systems else "LPS"}
    if "Display" in doc:
        meta["Display"] = doc["Display"]
    grid = (lines, steps + 1)
    return MedialModel(
        "radial", grid, np.array(hubs), np.array([u[0] for u in up]), np.array([u[1] for u in up]),
        np.array([d[0] for d in down]), np.array([d[1] for d in down]),
        np.arange(lines) * (steps + 1) + steps, np.array(cd), np.array(cl), np.array(cb), meta,
    )


def _v(x, system):
    return {"CoordinateSystem": system, "Value": [float(c) for c in np.asarray(x) * _SIGN[system]]}


def write_srep_json(path, model: MedialModel, *, system: str | None = None, steps: int | None = None) -> None:
    """Write a ``.srep.json`` Slicer's strict reader accepts (a lattice resampled to radial; not atomic by itself).

    A model read from one keeps its ``Display``; the key ``"rotflow"`` records the provenance.

    Parameters
    ----------
    path : str or Path
        The file.
    model : MedialModel
        Radial or lattice, held in RAS (or LPS when its ``meta["space"]`` says so).
    system : {"LPS", "RAS"}, optional
        The system of every vector (default: the one read, else LPS).
    steps : int, optional
        A lattice's steps per line (default :data:`rotflow.medial.resample.DEFAULT_STEPS`).

    Examples
    --------
    >>> from rotflow.medial import ellipsoid_model
    >>> try:
    ...     write_srep_json("model.srep.json", ellipsoid_model(3, 5), system="XYZ")
    ... except ShapeFileError as exc:
    ...     print(exc.problem)
    unknown coordinate system 'XYZ' (expected 'LPS' or 'RAS')
    """
    if model.layout != "radial":
        from ..medial.resample import DEFAULT_STEPS, lattice_to_radial

        try:
            model = lattice_to_radial(model, DEFAULT_STEPS if steps is None else steps)
        except ValueError as exc:
            raise ShapeFileError(path, f"a .srep.json holds the radial layout, and this {model.grid[0]} x {model.grid[1]} "
                                       f"lattice cannot be resampled onto it ({exc}); write header.xml or .m3d") from exc
    if model.meta.get("space") == "LPS":  # held in LPS (converted to match an LPS-tagged model): back to RAS
        from .space import converted

        model = converted(model, "RAS")
    system = system or model.meta.get("coordinate_system", "LPS")
    if system not in _SIGN:
        raise ShapeFileError(path, f"unknown coordinate system {system!r} (expected 'LPS' or 'RAS')")
    lines, npts = model.grid
    steps = npts - 1
    crest_of = {int(a): k for k, a in enumerate(model.crest_atoms)}
    skel = []
    for l in range(lines):
        line = []
        for s in range(npts):
            i = int(model.index(l, s))
            point = {
                "UpSpoke": {"SkeletalPoint": _v(model.hubs[i], system), "Direction": _v(model.up_dirs[i] * model.up_lengths[i], system)},
                "DownSpoke": {"SkeletalPoint": _v(model.hubs[i], system), "Direction": _v(model.down_dirs[i] * model.down_lengths[i], system)},
            }
            if s == steps:
                k = crest_of[i]
                point["CrestSpoke"] = {"SkeletalPoint": _v(model.crest_bases[k], system),
                                       "Direction": _v(model.crest_dirs[k] * model.crest_lengths[k], system)}
            line.append(point)
        skel.append(line)
    doc = {"EllipticalSRep": {"CrestPoints": int(lines), "Steps": int(steps), "Skeleton": skel}}
    if "Display" in model.meta:
        doc["Display"] = model.meta["Display"]
    from . import provenance

    doc["rotflow"] = provenance.info()  # Slicer's reader looks up EllipticalSRep and Display only
    Path(path).write_text(json.dumps(doc, indent=2, allow_nan=True))


class _Int(int):
    pass


def slicer_type_errors(text: str) -> list[str]:
    """Where a .srep.json breaks Slicer's typing rules, one line per breach naming its place (empty: none).

    ``Value`` numbers are doubles, CrestPoints and Steps integers, Display colours integers 0-255,
    visibilities booleans.

    Parameters
    ----------
    text : str
        The JSON text (``1`` is an integer, ``1.0`` a double, as written).

    Examples
    --------
    >>> slicer_type_errors('{"EllipticalSRep": {"CrestPoints": 4.0, "Steps": 1, "Skeleton": [{"Value": [0, 1.0, 2.5]}]}}')
    ['EllipticalSRep.CrestPoints is 4.0, not an integer', 'EllipticalSRep.Skeleton[0].Value[0] is 0, not a double']
    """
    doc = json.loads(text, parse_int=_Int)
    errors = []

    def walk(node, where):
        if isinstance(node, dict):
            if "Value" in node and isinstance(node["Value"], list):
                errors.extend(f"{where}.Value[{k}] is {x!r}, not a double" for k, x in enumerate(node["Value"])
                              if isinstance(x, _Int) or not isinstance(x, float))
            for key, val in node.items():
                walk(val, f"{where}.{key}")
        elif isinstance(node, list):
            for k, val in enumerate(node):
                walk(val, f"{where}[{k}]")

    srep = doc.get("EllipticalSRep", {})
    errors.extend(f"EllipticalSRep.{key} is {srep.get(key)!r}, not an integer" for key in ("CrestPoints", "Steps")
                  if not isinstance(srep.get(key), _Int))
    walk(srep, "EllipticalSRep")
    display = doc.get("Display", {})
    for key, val in (display.get("Colors") or {}).items():
        vals = val if isinstance(val, list) else [val]
        if not all(isinstance(c, _Int) and 0 <= c <= 255 for c in vals):
            errors.append(f"Display.Colors.{key} must be integers 0-255")
    errors.extend(f"Display.PiecewiseVisibility.{key} must be a boolean"
                  for key, val in (display.get("PiecewiseVisibility") or {}).items() if not isinstance(val, bool))
    if "Visibility" in display and not isinstance(display["Visibility"], bool):
        errors.append("Display.Visibility must be a boolean")
    return errors


register(Format("srep.json", "medial", (".srep.json",), read_srep_json, write_srep_json))
