"""What ``rotflow interpolate`` writes for medial models, and the medial figure."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .boundary import boundary_mesh, smooth_boundary
from ..io.space import FLIP, space_tag
from .flow import BoundaryFlow, MedialFlow, MedialStraightFlow

__all__ = ["medial_flows", "smooth_paths", "figure_medial", "write_medial_series", "spoke_polydata", "write_medial_pvd",
           "SPOKE_KINDS"]

#: Values of the ``spokeKind`` cell array of :func:`spoke_polydata`.
SPOKE_KINDS = {"up": 0, "down": 1, "crest": 2}


def medial_flows(m0, m1, methods=("rotational", "straight")) -> dict:
    """The flows between two medial models, one per method.

    Parameters
    ----------
    m0, m1 : MedialModel
        S[0] and S[1], same layout.
    methods : sequence of {"rotational", "straight"}
        ``"rotational"`` is :class:`~rotflow.medial.flow.MedialFlow` (section 2.3), ``"straight"``
        :class:`~rotflow.medial.flow.MedialStraightFlow` (hubs on straight lines).

    Returns
    -------
    dict of str -> flow

    Examples
    --------
    >>> from rotflow.medial import bend_model, ellipsoid_model
    >>> a = ellipsoid_model(3, 5)
    >>> flows = medial_flows(a, bend_model(a, 0.3))
    >>> sorted(flows)
    ['rotational', 'straight']
    """
    cls = {"rotational": MedialFlow, "straight": MedialStraightFlow}
    return {m: cls[m](m0, m1) for m in methods}


def smooth_paths(flows: dict, times, iterations: int = 2):
    """Smooth boundary points over ``times`` per method, and the shared faces.

    Parameters
    ----------
    flows : dict of str -> flow
        Medial flows (see :func:`medial_flows`).
    times : array_like
        Times in [0, 1].
    iterations : int
        Subdivision steps of the implied boundary.

    Returns
    -------
    paths : dict of str -> ndarray, shape (T, n, 3)
    faces : ndarray of int, shape (m, 3)

    Examples
    --------
    >>> from rotflow.medial import bend_model, ellipsoid_model
    >>> a = ellipsoid_model(3, 5)
    >>> paths, faces = smooth_paths(medial_flows(a, bend_model(a, 0.3)), [0.0, 1.0], iterations=1)
    >>> paths["rotational"].shape[:1], faces.shape[1]
    ((2,), 3)
    """
    first = next(iter(flows.values()))
    _, coarse = boundary_mesh(first.model0)
    faces = None
    paths = {}
    for name, flow in flows.items():
        seq = []
        for t in np.atleast_1d(times):
            v, f = smooth_boundary(flow.model(float(t)), iterations, faces=coarse)
            seq.append(v)
            faces = f
        paths[name] = np.stack(seq)
    return paths, faces


def figure_medial(flow, times, *, title=None, iterations: int = 2):
    """Fig. 7 style: top row the model (hubs, up/down/crest spokes), bottom row its boundary.

    Parameters
    ----------
    flow : MedialFlow or MedialStraightFlow
        The interpolation to draw.
    times : array_like
        One column per time.
    title : str, optional
        Figure title.
    iterations : int
        Subdivision steps of the drawn boundary.

    Returns
    -------
    matplotlib.figure.Figure

    Examples
    --------
    >>> from rotflow.plot.drawing import pyplot
    >>> from rotflow.medial import bend_model, ellipsoid_model
    >>> a = ellipsoid_model(3, 5)
    >>> fig = figure_medial(medial_flows(a, bend_model(a, 0.3))["rotational"], [0.0, 1.0], iterations=1)
    >>> len(fig.axes)
    4
    >>> pyplot().close(fig)
    """
    from ..plot.drawing import limits, literal, pyplot, setup_3d, shade
    from mpl_toolkits.mplot3d.art3d import Line3DCollection, Poly3DCollection

    plt = pyplot()
    times = np.atleast_1d(np.asarray(times, dtype=float))
    models = [flow.model(t) for t in times]
    _, coarse = boundary_mesh(flow.model0)
    surfaces = [smooth_boundary(m, iterations, faces=coarse) for m in models]
    lo, hi = limits([s[0] for s in surfaces])
    fig = plt.figure(figsize=(2.4 * len(times), 4.8))
    for k, (t, m, (v, f)) in enumerate(zip(times, models, surfaces)):
        ax = fig.add_subplot(2, len(times), k + 1, projection="3d")
        ax.scatter(*m.hubs.T, s=4, color="k", depthshade=False)
        for ends, base, colour in ((m.up_ends(), m.hubs, "#1f6fb2"), (m.down_ends(), m.hubs, "#c0392b"),
                                   (m.crest_ends(), m.crest_bases, "#27ae60")):
            ax.add_collection3d(Line3DCollection(np.stack([base, ends], axis=1), colors=colour, linewidths=0.8))
        setup_3d(ax, lo, hi, 25.0, -60.0)
        ax.set_title(f"t = {t:.2f}", fontsize=9)
        ax = fig.add_subplot(2, len(times), len(times) + k + 1, projection="3d")
        verts = v[f]
        ax.add_collection3d(Poly3DCollection(verts, facecolors=shade(verts, (0.85, 0.55, 0.45)), edgecolor="none"))
        setup_3d(ax, lo, hi, 25.0, -60.0)
    if title:
        fig.suptitle(literal(title), fontsize=11)
    fig.subplots_adjust(left=0, right=1, bottom=0, top=0.9, wspace=0, hspace=0.05)
    return fig


def write_medial_series(out: Path, flow, times, *, fmt: str, stem: str, progress=None) -> None:
    """Into the (temporary) folder ``out``: one model file per time in ``fmt``, its implied boundary
    (``_boundary.vtp``, coarse, in lattice order) and ``times.csv``.

    Beside a ``.srep.json`` the boundary is written in the file's ``CoordinateSystem`` (LPS for new
    models, as Slicer writes them) and carries 3D Slicer's ``SPACE`` tag of it, so that Slicer
    draws the boundary on its s-rep; beside other formats it holds the model's coordinates, tagged
    when their system is known (:func:`rotflow.io.space.space_tag`).

    Parameters
    ----------
    out : pathlib.Path
        Folder to write into (made if missing).
    flow : MedialFlow or MedialStraightFlow
        The interpolation.
    times : sequence of float
        Times in [0, 1], one model file each.
    fmt : {".srep.json", ".xml", ".m3d"}
        Model file format.
    stem : str
        File name stem; files are ``{stem}_{index}{fmt}``.
    progress : callable, optional
        Called with 1 after each time.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> from rotflow.medial import bend_model, ellipsoid_model
    >>> a = ellipsoid_model(3, 5)
    >>> flow = medial_flows(a, bend_model(a, 0.3), methods=("rotational",))["rotational"]
    >>> with tempfile.TemporaryDirectory() as d:
    ...     write_medial_series(pathlib.Path(d) / "s", flow, [0.0, 1.0], fmt=".m3d", stem="m")
    ...     print(sorted(p.name for p in (pathlib.Path(d) / "s").iterdir()))
    ['m_000.m3d', 'm_000_boundary.vtp', 'm_001.m3d', 'm_001_boundary.vtp', 'times.csv']
    """
    from ..io import Shape, write_raw
    from ..io.medial import write_medial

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


def figure_frames(model, *, title=None, scale: float = 0.35):
    """The section 2.3 frames of a model: e1 (red, along U+1 - U-1), e2 (green, along dx/du), e3 (blue)."""
    from ..plot.drawing import limits, literal, pyplot, setup_3d
    from mpl_toolkits.mplot3d.art3d import Line3DCollection
    from .frames import medial_frames

    plt = pyplot()
    f = medial_frames(model)
    fig = plt.figure(figsize=(6.0, 4.2))
    ax = fig.add_subplot(1, 1, 1, projection="3d")
    from .frames import lattice_derivatives

    size = 1.6 * scale * float(np.median(np.linalg.norm(lattice_derivatives(model)[0], axis=1)))
    for k, colour in enumerate(("#c0392b", "#27ae60", "#1f6fb2")):
        seg = np.stack([model.hubs, model.hubs + size * f[:, :, k]], axis=1)
        ax.add_collection3d(Line3DCollection(seg, colors=colour, linewidths=1.4, label=f"e{k + 1}"))
    for ends, colour in ((model.up_ends(), "0.6"), (model.down_ends(), "0.8")):
        ax.add_collection3d(Line3DCollection(np.stack([model.hubs, ends], axis=1), colors=colour, linewidths=0.6))
    ax.scatter(*model.hubs.T, s=6, color="k", depthshade=False)
    lo, hi = limits([model.up_ends(), model.down_ends(), model.crest_ends()])
    setup_3d(ax, lo, hi, 28.0, -70.0)
    ax.set_box_aspect(hi - lo, zoom=1.45)
    ax.legend(loc="upper left", fontsize=8, frameon=False)
    if title:
        ax.set_title(literal(title), fontsize=10)
    return fig


def spoke_polydata(model):
    """The model's spokes as a ``pyvista.PolyData`` of line cells, one per spoke.

    Spoke ``k`` is the line cell ``(2k, 2k + 1)`` from its base (the skeletal point; a crest
    spoke's own tail) to its tip, ``base + length * direction``; the spokes are listed as the
    implied boundary's points are (:func:`~rotflow.medial.boundary.boundary_points`): up spokes in
    atom order, down spokes, then crest spokes in crest order, so tip ``k`` is boundary point ``k``.
    Cell data: ``spokeLength`` (active scalars) and ``spokeDirection`` (unit, active vectors), the
    arrays and active attributes of Slicer's legacy spoke files; ``spokeKind``
    (:data:`SPOKE_KINDS`: 0 up, 1 down, 2 crest) and ``atom`` (the spoke's atom).

    Parameters
    ----------
    model : MedialModel
        The model.

    Returns
    -------
    pyvista.PolyData
        ``2 (2 n + m)`` points and ``2 n + m`` lines (n atoms, m crest spokes).

    Raises
    ------
    ImportError
        Without pyvista (``pip install 'rotflow[io]'``).

    Examples
    --------
    >>> from rotflow.medial import ellipsoid_model
    >>> spokes = spoke_polydata(ellipsoid_model(3, 5))
    >>> spokes.n_cells, spokes.n_points, spokes.cell_data.active_scalars_name, spokes.cell_data.active_vectors_name
    (42, 84, 'spokeLength', 'spokeDirection')
    """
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


def _vtp_bytes(mesh) -> bytes:
    """A PolyData as VTK XML, raw appended binary (as :func:`rotflow.io.series.write_pvd` writes)."""
    from vtkmodules.vtkIOXML import vtkXMLPolyDataWriter

    writer = vtkXMLPolyDataWriter()
    writer.SetInputData(mesh)
    writer.SetDataModeToAppended()
    writer.EncodeAppendedDataOff()
    writer.SetCompressorTypeToNone()
    writer.WriteToOutputStringOn()
    if not writer.Write():
        raise OSError("VTK could not write the file")
    return writer.GetOutputString()


def write_medial_pvd(out, flow, times, *, force=False, inputs=(), progress=None) -> Path:
    """A ParaView collection of a medial interpolation: per time the implied boundary and the spokes.

    ``out`` (``.pvd``) lists two datasets per time, both with the time's ``timestep``: ``part="0"``
    ``name="boundary"``, the implied boundary mesh (``OUT/OUT_<k>.vtp``, with the point data of
    :func:`rotflow.io.series.step_point_data`, as a mesh series has), and ``part="1"``
    ``name="spokes"``, :func:`spoke_polydata` of ``flow.model(t)`` (``OUT/OUT_spokes_<k>.vtp``).
    Both carry the provenance field data (:func:`rotflow.io.vtk.tag_provenance`) and, when the
    model's system is known (:func:`rotflow.io.space.space_tag`), 3D Slicer's ``SPACE`` tag; the ``.pvd`` the
    provenance comment.
    ParaView's PVD reader gives a multiblock of the two named blocks per time; pyvista's
    ``PVDReader`` a ``MultiBlock`` of the two (boundary first, as its datasets are sorted by part).
    Written atomically: the folder first, the ``.pvd`` last.

    Parameters
    ----------
    out : str or Path
        The ``.pvd`` file; its folder is ``out`` without the suffix.
    flow : MedialFlow or MedialStraightFlow
        The interpolation.
    times : sequence of float
        The times, in order.
    force : bool
        Replace an existing output that rotflow wrote (see :mod:`rotflow.io.atomic`).
    inputs : iterable of str or Path
        The run's input files, which the output must not be nor hold.
    progress : callable, optional
        Called with 1 after each time.

    Returns
    -------
    Path
        ``out``.

    Raises
    ------
    OutputError
        When the output may not be written or writing fails; nothing is left behind.

    Examples
    --------
    >>> import tempfile
    >>> from pathlib import Path
    >>> import pyvista as pv
    >>> from rotflow.medial import MedialFlow, bend_model, ellipsoid_model
    >>> a = ellipsoid_model(3, 5)
    >>> flow = MedialFlow(a, bend_model(a, 0.3))
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     out = write_medial_pvd(Path(tmp, "m.pvd"), flow, [0.0, 0.5, 1.0])
    ...     reader = pv.get_reader(out)
    ...     reader.set_active_time_value(0.5)
    ...     boundary, spokes = reader.read()
    >>> reader.time_values, boundary.n_points, spokes.n_cells
    ([0.0, 0.5, 1.0], 42, 42)
    """
    from xml.etree import ElementTree as ET

    from ..io import Shape
    from ..io.atomic import atomic_paths
    from ..io.series import step_point_data
    from ..io import provenance
    from ..io.vtk import polydata, tag_provenance, tag_space, write_bytes

    out = Path(out)
    folder = out.with_suffix("")
    boundary = BoundaryFlow(flow)
    _, faces = boundary_mesh(flow.model0)
    template = Shape(boundary.positions(0.0), faces)
    space = space_tag(flow.model0)
    root = ET.Element("VTKFile", type="Collection", version="0.1", byte_order="LittleEndian")
    root.append(ET.Comment(provenance.xml_comment()))  # ParaView's reader skips comments
    coll = ET.SubElement(root, "Collection")
    width = max(3, len(str(len(times) - 1)))
    with atomic_paths(folder, out, force=force, inputs=inputs, folders=[True, False]) as (tmp_dir, tmp_pvd):
        for k, t in enumerate(times):
            t = float(t)
            model = flow.model(t)
            pts = boundary.positions(t)
            mesh = polydata(Shape(pts, faces))
            for key, arr in step_point_data(template, boundary, t, pts).items():
                mesh.point_data[key] = arr
            names = (f"{folder.name}_{k:0{width}d}.vtp", f"{folder.name}_spokes_{k:0{width}d}.vtp")
            for part, (name, data, label) in enumerate(zip(names, (mesh, spoke_polydata(model)), ("boundary", "spokes"))):
                tag_space(data, space)
                tag_provenance(data)
                write_bytes(tmp_dir / name, _vtp_bytes(data))
                ET.SubElement(coll, "DataSet", timestep=repr(t), group="", part=str(part), name=label,
                              file=f"{folder.name}/{name}")
            if progress is not None:
                progress(1)
        ET.ElementTree(root).write(tmp_pvd, xml_declaration=True, encoding="utf-8")
    return out
