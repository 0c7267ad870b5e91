"""Time series of shapes, written frame by frame (never all frames in memory at once).

* a folder of meshes in one format, ``<stem>_<k>.<ext>`` plus ``times.csv``;
* a ParaView collection: ``OUT.pvd`` with one ``.vtp`` per time in the folder ``OUT/``, time values
  set, so ParaView's time slider plays it;
* ``.npz``: ``positions (T, n, d)``, ``frames (T, n, d, d)``, ``times (T,)``, and ``faces`` or
  ``closed``; the arrays are streamed into the archive.
"""

from __future__ import annotations

import zipfile
from pathlib import Path
from xml.etree import ElementTree as ET

import numpy as np

from . import format_of, write_raw
from .vtk import write_bytes
from .atomic import atomic_paths
from .shape import Shape

__all__ = ["write_folder", "write_pvd", "write_npz_series"]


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


def write_folder(out, template: Shape, flow, times, *, fmt: str, force=False, inputs=(), progress=None) -> Path:
    """Write one mesh (or curve) file per time into the folder ``out``.

    The files are ``<stem>_<k>.<ext>`` (k zero-padded to at least 3 digits) and ``times.csv``, whose
    rows ``index,t,file`` give each file's time. The folder is written atomically and marked as
    rotflow's (:func:`rotflow.io.atomic.atomic_paths`), so a later run may replace it with ``force``.

    Parameters
    ----------
    out : str or Path
        The folder to write.
    template : Shape
        The shape whose faces (or ``closed``) every frame keeps; its file name's stem names the
        files (``shape`` when it has no path).
    flow : flow object
        Anything with ``positions(t)`` (an ``(n, d)`` array per time), such as
        :class:`rotflow.RotationalFlow`; with ``iter_positions(times)`` the positions are computed
        a few frames at a time.
    times : sequence of float
        The times to write, in order; usually in [0, 1].
    fmt : str
        The files' suffix, with its dot (``".vtk"``, ``".ply"``, ``".csv"``, ...); any format
        :func:`rotflow.io.write_shape` writes that holds the template.
    force : bool
        Replace an existing output that rotflow wrote (see :mod:`rotflow.io.atomic`).
    inputs : iterable of str or Path
        The run's input files, which the output must not be nor hold.
    progress : callable, optional
        Called with 1 after each file as the work advances (one per time),
        e.g. a progress bar's ``update``.

    Returns
    -------
    Path
        ``out``, as a Path.

    Raises
    ------
    OutputError
        When the output may not be written (it exists without ``force``, is an input, is not
        rotflow's, another run writes it) or writing fails (a full disk); nothing is left behind.
    ShapeFileError
        When ``fmt`` is unknown or cannot hold the template (a mesh as ``.csv``).

    Examples
    --------
    >>> import os
    >>> import tempfile
    >>> from pathlib import Path
    >>> import numpy as np
    >>> from rotflow import RotationalFlow, shapes, so2
    >>> from rotflow.io import Shape
    >>> start = shapes.ellipse(8)
    >>> quarter = so2.matrix_from_angle(np.pi / 2)
    >>> flow = RotationalFlow(start, np.eye(2), start @ quarter.T, quarter)
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     out = write_folder(Path(tmp, "turn"), Shape(start, path="ellipse.csv"), flow, [0.0, 0.5, 1.0], fmt=".csv")
    ...     print(sorted(os.listdir(out)))
    ...     print((out / "times.csv").read_text().splitlines()[1])
    ['.rotflow-output.json', 'ellipse_000.csv', 'ellipse_001.csv', 'ellipse_002.csv', 'times.csv']
    0,0.0,ellipse_000.csv
    """
    out = Path(out)
    stem = Path(template.path).name.split(".")[0] if template.path else "shape"
    width = max(3, len(str(len(times) - 1)))
    with atomic_paths(out, force=force, inputs=inputs, folders=[True]) as (tmp,):
        rows = []
        for k, t, pts in _iterate(flow, times, progress):
            name = f"{stem}_{k:0{width}d}{fmt}"
            write_raw(tmp / name, template.with_points(pts))
            rows.append(f"{k},{t!r},{name}")
        (tmp / "times.csv").write_text("index,t,file\n" + "\n".join(rows) + "\n")
    return out


def write_pvd(out, template: Shape, flow, times, *, force=False, inputs=(), progress=None) -> Path:
    """Write ``out`` (``.pvd``) and its folder of ``.vtp`` files, one per time.

    The folder is ``out`` without its suffix; it holds ``<name>_<k>.vtp`` (raw appended binary,
    uncompressed). The ``.pvd`` collection lists them with their times and is renamed into place
    last, so a complete ``.pvd`` means complete data.

    Parameters
    ----------
    out : str or Path
        The ``.pvd`` file to write.
    template : Shape
        The shape whose faces (or ``closed``) every frame keeps (2D points get z = 0, a curve is a
        polyline). Only the points change from frame to frame: the template's point data, if it
        has any, is written unchanged into every file.
    flow : flow object
        Anything with ``positions(t)`` (an ``(n, d)`` array per time), such as
        :class:`rotflow.RotationalFlow`; with ``iter_positions(times)`` the positions are computed
        a few frames at a time.
    times : sequence of float
        The times to write, in order; usually in [0, 1].
    force : bool
        Replace an existing output that rotflow wrote (see :mod:`rotflow.io.atomic`).
    inputs : iterable of str or Path
        The run's input files, which the output must not be nor hold.
    progress : callable, optional
        Called with 1 after each file as the work advances (one per time),
        e.g. a progress bar's ``update``.

    Returns
    -------
    Path
        ``out``, as a Path.

    Raises
    ------
    OutputError
        When the output may not be written (it exists without ``force``, is an input, is not
        rotflow's, another run writes it) or writing fails (a full disk); nothing is left behind.

    Notes
    -----
    ParaView opens the ``.pvd`` as one dataset whose time slider plays the series: each ``DataSet``
    entry carries its ``timestep`` and a path relative to the ``.pvd``.

    Examples
    --------
    >>> import os
    >>> import tempfile
    >>> from pathlib import Path
    >>> import numpy as np
    >>> from rotflow import RotationalFlow, shapes, so2
    >>> from rotflow.io import Shape
    >>> start = shapes.ellipse(8)
    >>> quarter = so2.matrix_from_angle(np.pi / 2)
    >>> flow = RotationalFlow(start, np.eye(2), start @ quarter.T, quarter)
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     out = write_pvd(Path(tmp, "turn.pvd"), Shape(start), flow, [0.0, 0.5, 1.0])
    ...     print(sorted(os.listdir(tmp)), sorted(os.listdir(Path(tmp, "turn")))[1:])
    ...     print(out.read_text().count('<DataSet timestep="0.5"'))
    ['turn', 'turn.pvd'] ['turn_000.vtp', 'turn_001.vtp', 'turn_002.vtp']
    1
    """
    from vtkmodules.vtkIOXML import vtkXMLPolyDataWriter

    from .vtk import polydata

    out = Path(out)
    folder = out.with_suffix("")
    mesh = polydata(template)
    # One writer, raw appended binary: no base64, no compression (zlib would cost ~40x the writing
    # itself on large meshes); ParaView and VTK read it as any .vtp.
    writer = vtkXMLPolyDataWriter()
    writer.SetInputData(mesh)
    writer.SetDataModeToAppended()
    writer.EncodeAppendedDataOff()
    writer.SetCompressorTypeToNone()
    writer.WriteToOutputStringOn()
    pad = template.dim == 2
    root = ET.Element("VTKFile", type="Collection", version="0.1", byte_order="LittleEndian")
    coll = ET.SubElement(root, "Collection")
    width = max(3, len(str(len(times) - 1)))
    with atomic_paths(folder, out, force=force, inputs=inputs, folders=[True, False]) as (tmp_dir, tmp_pvd):
        for k, t, pts in _iterate(flow, times, progress):
            name = f"{folder.name}_{k:0{width}d}.vtp"
            if pad:
                mesh.points[:, :2] = pts
            else:
                mesh.points[:] = pts  # one PolyData reused: only the points change
            mesh.Modified()
            # VTK's own file output crashes on a full disk: write its bytes through Python instead,
            # which reports ENOSPC / EFBIG as an error.
            if not writer.Write():
                raise OSError(f"{tmp_dir / name}: VTK could not write the file")
            write_bytes(tmp_dir / name, writer.GetOutputString())
            ET.SubElement(coll, "DataSet", timestep=repr(t), group="", part="0", file=f"{folder.name}/{name}")
        ET.ElementTree(root).write(tmp_pvd, xml_declaration=True, encoding="utf-8")
    return out


def _npy_header(fh, shape, dtype) -> None:
    np.lib.format.write_array_header_2_0(fh, {"descr": np.dtype(dtype).str, "fortran_order": False, "shape": tuple(shape)})


def write_npz_series(out, template: Shape, flow, times, *, force=False, inputs=(), progress=None, dtype=np.float64) -> Path:
    """Write positions, frames and times to ``out`` (``.npz``), streamed into the archive.

    Two passes over the times (positions, then frames), each member written as it is computed, so
    memory does not grow with the number of times and nothing but the archive touches the disk.

    The archive (uncompressed, zip64) holds ``positions`` ``(T, n, d)``, ``frames``
    ``(T, n, d, d)``, ``times`` ``(T,)`` as float64, and ``faces`` for a mesh or ``closed`` for a
    curve or point set; ``np.load`` reads it.

    Parameters
    ----------
    out : str or Path
        The ``.npz`` file to write.
    template : Shape
        The shape whose faces (or ``closed``) every frame keeps.
    flow : flow object
        Anything with ``positions(t)`` (an ``(n, d)`` array per time) and ``frames(t)``
        (``(n, d, d)``), such as :class:`rotflow.RotationalFlow`; with ``iter_positions(times)``
        the positions are computed a few frames at a time.
    times : sequence of float
        The times to write, in order; usually in [0, 1].
    force : bool
        Replace an existing output that rotflow wrote (see :mod:`rotflow.io.atomic`).
    inputs : iterable of str or Path
        The run's input files, which the output must not be nor hold.
    progress : callable, optional
        Called with 0.5 after each time of each pass as the work advances (one per time in all),
        e.g. a progress bar's ``update``.
    dtype : numpy dtype
        The type of ``positions`` and ``frames`` (``np.float32`` halves the file).

    Returns
    -------
    Path
        ``out``, as a Path.

    Raises
    ------
    OutputError
        When the output may not be written (it exists without ``force``, is an input, is not
        rotflow's, another run writes it) or writing fails (a full disk); nothing is left behind.

    Examples
    --------
    >>> import os
    >>> import tempfile
    >>> from pathlib import Path
    >>> import numpy as np
    >>> from rotflow import RotationalFlow, shapes, so2
    >>> from rotflow.io import Shape
    >>> start = shapes.ellipse(8)
    >>> quarter = so2.matrix_from_angle(np.pi / 2)
    >>> flow = RotationalFlow(start, np.eye(2), start @ quarter.T, quarter)
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     out = write_npz_series(Path(tmp, "turn.npz"), Shape(start), flow, [0.0, 0.5, 1.0], dtype=np.float32)
    ...     with np.load(out) as series:
    ...         print({key: series[key].shape for key in series.files})
    ...         print(bool(np.allclose(series["positions"][-1], start @ quarter.T, atol=1e-6)))
    {'positions': (3, 8, 2), 'frames': (3, 8, 2, 2), 'times': (3,), 'closed': ()}
    True
    """
    out = Path(out)
    times = np.asarray(times, dtype=np.float64)
    n, d = template.points.shape
    extra = {"times": times}
    if template.faces is not None:
        extra["faces"] = np.asarray(template.faces)
    else:
        extra["closed"] = np.bool_(template.closed)
    with atomic_paths(out, force=force, inputs=inputs) as (tmp,):
        with zipfile.ZipFile(tmp, "w", compression=zipfile.ZIP_STORED, allowZip64=True) as zf:
            with zf.open("positions.npy", "w", force_zip64=True) as fh:
                _npy_header(fh, (len(times), n, d), dtype)
                for pts in positions_stream(flow, times):
                    fh.write(np.ascontiguousarray(pts, dtype=dtype).tobytes())
                    if progress is not None:
                        progress(0.5)
            with zf.open("frames.npy", "w", force_zip64=True) as fh:
                _npy_header(fh, (len(times), n, d, d), dtype)
                for t in times:
                    fh.write(np.ascontiguousarray(flow.frames(float(t)), dtype=dtype).tobytes())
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
