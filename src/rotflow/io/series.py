"""Time series of shapes, written frame by frame (never all frames in memory at once)."""

from __future__ import annotations

import json
import warnings
import zipfile
from contextlib import contextmanager
from pathlib import Path
from xml.etree import ElementTree as ET

import numpy as np

from . import format_of, write_raw
from . import provenance
from .vtk import save_polydata, space_of
from .atomic import OutputError, atomic_paths, index_of
from ..notes import Note
from .shape import Shape

# the two writers docs/cli.md names for the Python API; the others serve cli/outputs.py
__all__ = ["write_folder", "write_pvd"]

VTK_FORMATS = (".vtk", ".vtp")
VELOCITY_STEP = 1e-6  # h of the finite differences of ``velocity``
#: Values of the ``spokeKind`` cell array of :func:`spoke_polydata`.
SPOKE_KINDS = {"up": 0, "down": 1, "crest": 2}
_OURS = ("displacement", "velocity", "angle", "frame_e1", "frame_e2", "frame_e3")


def _time(t) -> str:
    """The shortest decimal that reads back as ``t`` (``repr`` of the float, never ``np.float64(...)``)."""
    return repr(float(t))


def _pad3(v: np.ndarray) -> np.ndarray:
    """Vectors with 3 components (2D ones get z = 0), as ParaView's filters want them."""
    return v if v.shape[-1] == 3 else np.concatenate([v, np.zeros(v.shape[:-1] + (3 - v.shape[-1],))], axis=-1)


def _normals(points, faces) -> np.ndarray:
    """Area-weighted unit vertex normals; NaN where a vertex's neighbourhood has no area, rather than no file."""
    from .._kernels import mesh_accumulate
    from ..frames import mesh_normals

    try:
        return mesh_normals(points, faces)
    except ValueError:
        acc = mesh_accumulate(np.asarray(points, dtype=np.float64), np.asarray(faces, dtype=np.int64))[0]
        norm = np.linalg.norm(acc, axis=1, keepdims=True)
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.where(norm > 0, acc / norm, np.nan)


def velocity(flow, t: float, h: float = VELOCITY_STEP) -> np.ndarray:
    """``d x / d t`` of ``flow.positions`` at ``t``: the flow's closed form where it has one."""
    t = float(t)
    if hasattr(flow, "velocities") and hasattr(getattr(flow, "inner", flow), "velocities"):
        return np.asarray(flow.velocities(t), dtype=np.float64)
    x = lambda s: np.asarray(flow.positions(float(s)), dtype=np.float64)  # noqa: E731
    if 0.0 <= t < h:
        return (-3.0 * x(t) + 4.0 * x(t + h) - x(t + 2 * h)) / (2 * h)
    if 1.0 - h < t <= 1.0:
        return (3.0 * x(t) - 4.0 * x(t - h) + x(t - 2 * h)) / (2 * h)
    return (x(t + h) - x(t - h)) / (2 * h)


class _StepData:
    """Sorts the template's point data once; gives each step's arrays (see :func:`step_point_data`)."""

    def __init__(self, template: Shape, flow, target: Shape | None = None, *, warn: bool = True):
        self.faces = template.faces
        self.flow = flow
        self.has_frames = callable(getattr(flow, "frames", None))
        self.p0 = np.asarray(flow.positions(0.0), dtype=np.float64)
        self.f0 = np.asarray(flow.frames(0.0), dtype=np.float64) if self.has_frames else None
        self.normals, self.frames, self.kept, self.mixed, self.nearest, dropped = [], [], {}, {}, {}, []
        other = target.point_data if target is not None else {}
        for name, arr in template.point_data.items():
            a0 = np.asarray(arr)
            if name in _OURS:
                dropped.append(f"{name} (replaced by the step's own)")
            elif "normal" in name.lower() and a0.ndim == 2 and a0.shape[1] == 3:
                if self.faces is not None:
                    self.normals.append((name, a0.dtype if a0.dtype.kind == "f" else np.float64))
                else:
                    dropped.append(f"{name} (no faces to recompute it on)")
            elif name == "frames":
                if self.has_frames:
                    self.frames.append(name)
                else:
                    dropped.append(f"{name} (the flow has no frames)")
            elif name in other and np.shape(other[name]) == a0.shape:
                a1 = np.asarray(other[name])
                if np.array_equal(a0, a1):
                    self.kept[name] = a0
                elif a0.dtype.kind == "f" or a1.dtype.kind == "f":  # measurements: interpolated in t
                    if a0.dtype.kind not in "biuf" or a1.dtype.kind not in "biuf":
                        dropped.append(f"{name} (not numbers)")
                        continue
                    kind = a0.dtype if a0.dtype.kind == "f" else np.float64
                    self.mixed[name] = (a0.astype(np.float64), a1.astype(np.float64), kind)
                elif a0.dtype.kind in "biu" and a1.dtype.kind in "biu":
                    # labels, counts, colours: never a value in between (3.5 is no label); the nearer end's
                    self.nearest[name] = (a0, a1.astype(a0.dtype) if np.can_cast(a1, a0.dtype) else a1)
                else:
                    dropped.append(f"{name} (not numbers)")
            else:
                dropped.append(name)
        self.dropped = dropped
        if dropped and warn:
            note = "" if target is not None else " (no target shape was given)"
            warnings.warn(Note(f"point data of {template.path or 'the source'} not written to the series: {', '.join(dropped)}; "
                               f"an array other than normals is written only where the target has one of the same name and "
                               f"shape (floating-point values interpolated in t, integer ones the nearer end's){note}"), stacklevel=3)

    def __call__(self, t: float, pts) -> dict:
        pts = np.asarray(pts, dtype=np.float64)
        out = {"displacement": _pad3(pts - self.p0), "velocity": _pad3(velocity(self.flow, t))}
        if self.has_frames:
            ft = np.asarray(self.flow.frames(float(t)), dtype=np.float64)
            from .. import so3

            out["angle"] = np.asarray(so3.geodesic_angle(self.f0, ft), dtype=np.float64)
            out.update({f"frame_e{k + 1}": _pad3(ft[..., :, k]) for k in range(ft.shape[-1])})
            out.update({name: ft.reshape(len(ft), -1) for name in self.frames})
        if self.normals:
            n = _normals(_pad3(pts), self.faces)
            out.update({name: n.astype(dtype) for name, dtype in self.normals})
        out.update(self.kept)
        out.update({name: ((1.0 - t) * a0 + t * a1).astype(dtype) for name, (a0, a1, dtype) in self.mixed.items()})
        out.update({name: a0 if t < 0.5 else a1 for name, (a0, a1) in self.nearest.items()})
        return out


def step_point_data(template: Shape, flow, t: float, points=None, *, target: Shape | None = None) -> dict:
    """The point data a VTK file of the series holds at time ``t``."""
    pts = flow.positions(float(t)) if points is None else points
    return _StepData(template, flow, target)(float(t), pts)


def positions_stream(flow, times):
    """Each time's positions, a few frames at a time when the flow can (never all at once)."""
    if hasattr(flow, "iter_positions"):
        yield from flow.iter_positions(times)
    else:
        for t in times:
            yield flow.positions(float(t))


def _iterate(flow, times, progress):
    for k, (t, pts) in enumerate(zip(times, positions_stream(flow, times))):
        yield k, float(t), pts
        if progress is not None:
            progress(1)


def write_folder(out, template: Shape, flow, times, *, fmt: str, force=False, inputs=(), progress=None, target=None,
                 binary=None) -> Path:
    """Write one mesh (or curve) file per time into the folder ``out``.

    The files are ``<stem>_<k>.<ext>`` (k zero-padded to at least 3 digits; GIfTI frames are
    ``<stem>_<k>.surf.gii``, the name Workbench needs) and ``times.csv`` (rows ``index,t,file``). The
    folder is written atomically and marked as rotflow's, so a later run may replace it with ``force``.

    Parameters
    ----------
    out : str or Path
        The folder.
    template : Shape
        The source shape: its faces, point data and name.
    flow : Flow
        Any flow (:class:`rotflow.protocol.Flow`).
    times : array_like
        The times, in [0, 1].
    fmt : str
        The files' format (``".vtk"``, ``".ply"``, ...).
    force, inputs, progress, binary
        Replace rotflow's own earlier output; the inputs it must never replace; ``progress(1)`` per
        file; the encoding (None: the template's).
    target : Shape, optional
        The target shape: its point data is interpolated into VTK files (docs/cli.md).

    Examples
    --------
    ``write_folder("out", a, flow, times, fmt=".csv")`` writes ``out/shape_000.csv`` ... and
    ``out/times.csv`` (run in ``tests/test_series_writers.py``).
    """
    out = Path(out)
    stem = Path(template.path).name.split(".")[0] if template.path else "shape"
    width = max(3, len(str(len(times) - 1)))
    vtk = fmt.lower() in VTK_FORMATS
    step = _StepData(template, flow, target) if vtk else None
    paths = [out] + ([out.with_name(out.name + fmt + ".series")] if vtk else [])
    ext = ".surf" + fmt if fmt.lower() in (".gii", ".gii.gz") else fmt
    if vtk and force and paths[1].is_file() and not paths[1].is_symlink() and not index_of(paths[1], out):
        # the user named the folder, not its index: a file of that name rotflow did not write is theirs
        raise OutputError(f"{paths[1]}: exists and is not the ParaView index rotflow wrote for {out}; rotflow "
                          "replaces only its own outputs, even with --force (move it, or name another output)")
    with atomic_paths(*paths, force=force, inputs=inputs, folders=[True, False][: len(paths)]) as (tmp, *tmp_series):
        rows, files = [], []
        for k, t, pts in _iterate(flow, times, progress):
            name = f"{stem}_{k:0{width}d}{ext}"
            shape = template.with_points(pts)
            if vtk:
                shape.point_data = step(t, pts)
            write_raw(tmp / name, shape, binary=binary)
            rows.append(f"{k},{_time(t)},{name}")
            files.append({"name": f"{out.name}/{name}", "time": float(t)})  # json writes repr: shortest
        (tmp / "times.csv").write_text("index,t,file\n" + "\n".join(rows) + "\n")
        if vtk:
            series = {"file-series-version": "1.0", "files": files, "rotflow": provenance.info()}
            Path(tmp_series[0]).write_text(json.dumps(series, indent=1) + "\n")
    return out


def write_pvd(out, template: Shape, flow, times, *, force=False, inputs=(), progress=None, target=None, binary=None) -> Path:
    """Write ``out`` (``.pvd``) and its folder of ``.vtp`` files, one per time.

    The folder is ``out`` without its suffix and holds ``<name>_<k>.vtp`` (raw appended binary); the
    ``.pvd`` collection lists them with their times and is renamed into place last, so a complete
    ``.pvd`` means complete data.

    Parameters
    ----------
    out : str or Path
        The ``.pvd`` file.
    template, flow, times, force, inputs, progress, target, binary
        As for :func:`write_folder`.

    Examples
    --------
    ``write_pvd("s.pvd", a, flow, [0, 0.5, 1], target=b)`` writes ``s/s_000.vtp`` ... ``s/s_002.vtp``
    with the interpolated point data, then ``s.pvd`` (run in ``tests/test_series_writers.py``).
    """
    from .vtk import polydata

    mesh = polydata(Shape(template.points, template.faces, template.closed))  # point data per step
    step = _StepData(template, flow, target)
    pad = template.dim == 2
    width = max(3, len(str(len(times) - 1)))
    with _collection(out, force, inputs) as (stem, add):
        for k, t, pts in _iterate(flow, times, progress):
            if pad:
                mesh.points[:, :2] = pts
            else:
                mesh.points[:] = pts  # one PolyData reused: the points and point data change
            for key, arr in step(t, pts).items():
                mesh.point_data[key] = arr
            mesh.Modified()
            add(f"{stem}_{k:0{width}d}.vtp", mesh, t, binary=binary is not False, space=space_of(template))
    return Path(out)


def _npy_header(fh, shape, dtype) -> None:
    np.lib.format.write_array_header_2_0(fh, {"descr": np.dtype(dtype).str, "fortran_order": False, "shape": tuple(shape)})


def write_npz_series(out, template: Shape, flow, times, *, force=False, inputs=(), progress=None, dtype=np.float64) -> Path:
    """Write positions, frames and times to ``out`` (``.npz``), streamed into the archive member by member,
    so memory does not grow with the number of times."""
    out = Path(out)
    times = np.asarray(times, dtype=np.float64)
    n, d = template.points.shape
    extra = {"times": times}
    if template.faces is not None:
        extra["faces"] = np.asarray(template.faces)
    else:
        extra["closed"] = np.bool_(template.closed)
    extra.update(provenance.arrays())
    with atomic_paths(out, force=force, inputs=inputs) as (tmp,):
        with zipfile.ZipFile(tmp, "w", compression=zipfile.ZIP_STORED, allowZip64=True) as zf:
            frames = (flow.frames(float(t)) for t in times)
            for key, shape, stream in (("positions", (n, d), positions_stream(flow, times)), ("frames", (n, d, d), frames)):
                with zf.open(f"{key}.npy", "w", force_zip64=True) as fh:
                    _npy_header(fh, (len(times),) + shape, dtype)
                    for a in stream:
                        fh.write(np.ascontiguousarray(a, dtype=dtype).tobytes())
                        if progress is not None:
                            progress(0.5)
            for key, arr in extra.items():
                with zf.open(f"{key}.npy", "w", force_zip64=True) as fh:
                    np.lib.format.write_array(fh, np.asarray(arr), allow_pickle=False)
    return out


def default_format(shape: Shape) -> str:
    """The format a series of ``shape`` is written in by default: the input's own (else .vtp)."""
    if shape.path:
        fmt = format_of(shape.path)
        if fmt:
            return fmt
    return ".vtp" if shape.faces is not None else ".csv"


def write_medial_series(out: Path, flow, times, *, fmt: str, stem: str, progress=None) -> None:
    """Into the (temporary) folder ``out``: one model file per time in ``fmt``, its implied boundary
    (``_boundary.vtp``, coarse, in lattice order) and ``times.csv``."""
    from ..medial.boundary import boundary_mesh
    from ..medial.flow import BoundaryFlow
    from .medial import write_medial
    from .space import FLIP, space_tag

    out.mkdir(exist_ok=True)  # atomic_paths made it, marked as rotflow's
    _, faces = boundary_mesh(flow.model0)
    held = written = space_tag(flow.model0)
    if fmt == ".srep.json":  # the system write_srep_json writes, from RAS unless held in LPS
        held, written = held or "RAS", flow.model0.meta.get("coordinate_system", "LPS")
    sign = np.diag(FLIP) if held != written else 1.0
    meta = {} if written is None else {"space": written}
    boundary = BoundaryFlow(flow)
    width = max(3, len(str(len(times) - 1)))
    rows = []
    for k, t in enumerate(times):
        m = flow.model(float(t))
        name = f"{stem}_{k:0{width}d}"
        write_medial(out / f"{name}{fmt}", m, fmt)
        write_raw(out / f"{name}_boundary.vtp", Shape(boundary.positions(float(t)) * sign, faces, meta=meta))
        rows.append(f"{k},{float(t)!r},{name}{fmt}")
        if progress is not None:
            progress(1)
    (out / "times.csv").write_text("index,t,file\n" + "\n".join(rows) + "\n")


def spoke_polydata(model):
    """The model's spokes as a ``pyvista.PolyData`` of line cells, one per spoke."""
    from .._optional import require

    pv = require("pyvista", "the spokes of a medial model")
    n, m = model.n_atoms, len(model.crest_atoms)
    bases = np.concatenate([model.hubs, model.hubs, model.crest_bases])
    dirs = np.concatenate([model.up_dirs, model.down_dirs, model.crest_dirs])
    lengths = np.concatenate([model.up_lengths, model.down_lengths, model.crest_lengths])
    tips = bases + lengths[:, None] * dirs
    k = len(bases)
    points = np.stack([bases, tips], axis=1).reshape(-1, 3)
    lines = np.c_[np.full(k, 2), np.arange(0, 2 * k, 2), np.arange(1, 2 * k, 2)].ravel()
    mesh = pv.PolyData(points, lines=lines)
    mesh.cell_data["spokeKind"] = np.repeat(np.array([SPOKE_KINDS["up"], SPOKE_KINDS["down"], SPOKE_KINDS["crest"]], dtype=np.int32),
                                            [n, n, m])
    mesh.cell_data["atom"] = np.concatenate([np.arange(n), np.arange(n), model.crest_atoms]).astype(np.int64)
    mesh.cell_data["spokeDirection"] = dirs
    mesh.cell_data["spokeLength"] = lengths
    mesh.cell_data.active_scalars_name = "spokeLength"
    mesh.cell_data.active_vectors_name = "spokeDirection"
    return mesh


@contextmanager
def _collection(out, force, inputs):
    """A ParaView ``.pvd`` (rotflow's comment in it: its reader skips comments) and its folder, written atomically; yields
    the folder's name and ``add(file, mesh, t, part, binary, space, **attributes)``, which lists a ``.vtp`` written there
    uncompressed (zlib costs ~40x the writing on large meshes)."""
    out = Path(out)
    folder = out.with_suffix("")
    root = ET.Element("VTKFile", type="Collection", version="0.1", byte_order="LittleEndian")
    root.append(ET.Comment(provenance.xml_comment()))
    coll = ET.SubElement(root, "Collection")
    with atomic_paths(folder, out, force=force, inputs=inputs, folders=[True, False]) as (tmp_dir, tmp_pvd):
        def add(file, mesh, t, part=0, binary=True, space=None, **attributes):
            save_polydata(mesh, tmp_dir / file, binary=binary, space=space, compress=False)
            ET.SubElement(coll, "DataSet", timestep=_time(t), group="", part=str(part), **attributes,
                          file=f"{folder.name}/{file}")

        yield folder.name, add
        ET.ElementTree(root).write(tmp_pvd, xml_declaration=True, encoding="utf-8")


def write_medial_pvd(out, flow, times, *, force=False, inputs=(), progress=None) -> Path:
    """A ParaView collection of a medial interpolation: per time the implied boundary and the spokes."""
    from ..medial.boundary import boundary_mesh
    from ..medial.flow import BoundaryFlow
    from .space import space_tag
    from .vtk import polydata

    boundary = BoundaryFlow(flow)
    _, faces = boundary_mesh(flow.model0)
    template = Shape(boundary.positions(0.0), faces)
    space = space_tag(flow.model0)
    width = max(3, len(str(len(times) - 1)))
    with _collection(out, force, inputs) as (stem, add):
        for k, t in enumerate(times):
            t = float(t)
            model = flow.model(t)
            pts = boundary.positions(t)
            mesh = polydata(Shape(pts, faces))
            for key, arr in step_point_data(template, boundary, t, pts).items():
                mesh.point_data[key] = arr
            names = (f"{stem}_{k:0{width}d}.vtp", f"{stem}_spokes_{k:0{width}d}.vtp")
            for part, (name, data, label) in enumerate(zip(names, (mesh, spoke_polydata(model)), ("boundary", "spokes"))):
                add(name, data, t, part, space=space, name=label)
            if progress is not None:
                progress(1)
    return Path(out)
