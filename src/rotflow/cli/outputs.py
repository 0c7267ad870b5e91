"""The output forms of ``rotflow interpolate`` and ``rotflow view``, one registry (:data:`FORMS`, by suffix; any other
known suffix is one file) for shapes and medial models: each form is one function of a :class:`Job`, and
:func:`interpolate` checks the output and options before anything is read or computed."""

from __future__ import annotations

import shutil
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import pair
from .progress import say
from .stages import begin
from ..errors import InputError
from ..limits import MAX_ANIMATION_FRAMES, MAX_MARKED_VERTICES, MAX_PICTURE_VALUES
from ..medial.flow import medial_flows, smooth_paths
from ..notes import note, plural

__all__ = ["FORMS", "Job", "interpolate", "require_for_output", "check_encoding_option", "cmd_interpolate", "cmd_view"]

#: Smooth boundary points per atom of a medial model's pictures (two subdivisions of the coarse one).
_SMOOTH_PER_ATOM = 16

@dataclass
class Job:
    """One run of an output form: ``shape`` the template every frame keeps (a medial source's coarse boundary), ``models``
    the medial pair (None for shapes); :meth:`flow` builds a method's flow once, a repair noted in ``info``."""

    source: str
    target: str
    out: Path
    suffix: str
    times: np.ndarray
    methods: tuple
    options: dict
    fps: float
    force: bool
    inputs: list
    progress: object
    shape: object
    target_shape: object = None
    models: tuple | None = None
    info: dict = field(default_factory=dict)
    flows: dict = field(default_factory=dict)

    @property
    def medial(self) -> bool:
        return self.models is not None

    @property
    def title(self) -> str:
        if self.medial:
            return " -> ".join(f"{Path(p).parent.name}/{Path(p).name}" for p in (self.source, self.target))
        return pair._title(self.source, self.target)

    def flow(self, method: str):
        if method not in self.flows:
            if self.medial:
                self.flows[method] = medial_flows(*self.models, (method,))[method]
            else:
                self.flows[method] = pair.pair_flow(self.shape, self.target_shape, source=self.source, target=self.target,
                                                    method=method, opts=self.options)
                if pair.repair_note(self.flows[method]) is not None:
                    self.info["repair"] = pair.repair_note(self.flows[method])
        return self.flows[method]

    def surface(self, method: str):
        from ..medial.flow import BoundaryFlow

        return BoundaryFlow(self.flow(method)) if self.medial else self.flow(method)

    def paths(self, times) -> tuple[dict, np.ndarray | None]:
        """Each method's positions at ``times`` and their faces (a medial model's smooth boundary)."""
        if self.medial:
            return smooth_paths({m: self.flow(m) for m in self.methods}, times)
        return {m: self.flow(m).positions(times) for m in self.methods}, self.shape.faces

    def vertices(self) -> int:
        """The points one picture frame holds per method (a medial model's smooth boundary)."""
        return _SMOOTH_PER_ATOM * len(self.models[0].hubs) if self.medial else len(self.shape.points)


def write_one_file(job: Job) -> None:
    """One time into one shape file (any shape format) or one medial-model file."""
    t = float(job.times[0])
    if job.medial:
        from ..io import suffixes
        from ..io.medial import save_medial

        if job.suffix not in suffixes("medial"):
            raise InputError(f"{job.out}: medial models are written as {', '.join(suffixes('medial'))} files, not {job.suffix} "
                             f"(their implied boundary: a .pvd series)")
        save_medial(job.out, job.flow(job.methods[0]).model(t), job.suffix, force=job.force, inputs=job.inputs)
        return
    from ..io import write_shape

    require_for_output(job.out, "", job.suffix)
    _note_correspondence(job.out, job.suffix)
    flow = job.flow(job.methods[0])
    begin(f"writing {job.out}", f"wrote {job.out}")
    shape = job.shape.with_points(flow.positions(t), flow.frames(t))  # the source's other point data not
    write_shape(job.out, shape, force=job.force, inputs=job.inputs, binary=job.options["binary"])


def write_folder(job: Job) -> None:
    """A folder of one file per time (``--format``, else SOURCE's) and ``times.csv``; medial models as model files."""
    from ..io import atomic_paths, series, suffixes

    o = job.options
    if job.medial:
        from ..io.medial import medial_format

        _disk_budget(job)
        fmt = _dotted(o["format"] or medial_format(job.source))
        if fmt not in suffixes("medial"):
            raise InputError(f"--format: medial models are written as {', '.join(suffixes('medial'))}, not '{fmt}'")
        require_for_output(job.out, "", fmt, medial=True)
        with atomic_paths(job.out, force=job.force, inputs=job.inputs) as (tmp,):
            series.write_medial_series(tmp, job.flow(job.methods[0]), job.times, fmt=fmt,
                                       stem=Path(job.source).name.split(".")[0], progress=job.progress)
        return
    fmt = _dotted(o["format"] or series.default_format(job.shape))
    if fmt.lower() in (".surf.gii", ".surf.gii.gz"):  # the name GIfTI frames get anyway
        fmt = fmt.lower()[len(".surf"):]
    if fmt not in suffixes("shape"):
        raise InputError(f"--format: unknown format '{fmt}' (known: {', '.join(suffixes('shape'))})")
    require_for_output(job.out, "", fmt)
    _note_correspondence(job.out, fmt)
    _disk_budget(job)
    flow = job.flow(job.methods[0])
    begin(f"writing {job.out}", f"wrote {job.out}")
    series.write_folder(job.out, job.shape, flow, job.times, fmt=fmt, force=job.force, inputs=job.inputs,
                        progress=job.progress, target=job.target_shape, binary=o["binary"])


def write_pvd(job: Job) -> None:
    """A ParaView collection: per time the shape (or a medial model's boundary, part 0, and spokes, part 1)."""
    from ..io import series

    _disk_budget(job)
    flow = job.flow(job.methods[0])
    begin(f"writing {job.out}", f"wrote {job.out}")
    if job.medial:
        series.write_medial_pvd(job.out, flow, job.times, force=job.force, inputs=job.inputs, progress=job.progress)
    else:
        series.write_pvd(job.out, job.shape, flow, job.times, force=job.force, inputs=job.inputs, progress=job.progress,
                         target=job.target_shape, binary=job.options["binary"])


def write_npz(job: Job) -> None:
    """Positions, frames and times in one ``.npz`` (a medial model's: of its coarse boundary)."""
    from ..io.series import write_npz_series

    _disk_budget(job)
    flow = job.surface(job.methods[0])
    begin(f"writing {job.out}", f"wrote {job.out}")
    write_npz_series(job.out, job.shape, flow, job.times, force=job.force, inputs=job.inputs, progress=job.progress)


def write_animation(job: Job) -> None:
    """A ``.gif`` or ``.mp4`` of every method side by side, one frame per time."""
    from ..io import atomic_paths
    from ..plot import figures as plots

    _picture_budget(job)
    paths, faces = job.paths(job.times)
    begin(f"writing {job.out}", f"wrote {job.out}")
    with atomic_paths(job.out, force=job.force, inputs=job.inputs) as (tmp,):
        frames = plots.animation_frames(paths, job.times, faces=faces, closed=job.shape.closed, title=job.title)
        plots.write_animation(tmp, frames if job.progress is None else _counted(frames, job.progress), fps=job.fps)


def write_picture(job: Job) -> None:
    """A ``.png``: five snapshots of a mesh (a medial model's spokes over its boundary), about fifty curves."""
    from ..io import atomic_paths
    from ..plot import figures as plots

    times = job.times
    five = times[np.unique(np.linspace(0, len(times) - 1, min(len(times), 5)).round().astype(int))]
    if job.medial:
        from ..plot.medial import figure_medial

        fig = figure_medial(job.flow(job.methods[0]), five, title=job.title)
    else:
        drawn = five if job.shape.faces is not None else times[:: max(1, len(times) // 50)]
        paths, faces = job.paths(drawn)
        if faces is not None:
            fig = plots.figure_snapshots(paths, faces, drawn, title=job.title)
        elif job.shape.dim == 2:
            fig = plots.figure_curves(paths, drawn, closed=job.shape.closed, title=job.title)
        else:
            raise InputError(f"{job.out}: pictures of 3D point sets are not drawn; write .html for the viewer")
    begin(f"writing {job.out}", f"wrote {job.out}")
    with atomic_paths(job.out, force=job.force, inputs=job.inputs) as (tmp,):
        plots.save_figure(fig, tmp)


def write_page(job: Job) -> None:
    """The ``.html`` viewer of the flows (evaluated in the page), each path's first collision marked."""
    from ..io import atomic_paths
    from ..plot import viewer

    _picture_budget(job)
    if job.medial:
        paths, faces = job.paths(job.times)
        with atomic_paths(job.out, force=job.force, inputs=job.inputs) as (tmp,):
            viewer.write_viewer(tmp, paths, job.times, faces=faces, title=job.title, spokes={m: job.flow(m) for m in job.methods})
        return
    a = job.shape
    flows = {m: job.flow(m) for m in job.methods}
    marks = None
    if len(a.points) > MAX_MARKED_VERTICES:
        note(f"{job.out}: collisions are not marked on a shape of more than {MAX_MARKED_VERTICES} vertices "
             f"(the exact search takes minutes there); rotflow check {job.source} {job.target} finds them")
    else:
        from ..collisions import find_collisions

        begin("checking the paths for collisions (the viewer marks them)", "checked the paths for collisions")
        marks = {}
        for m, f in flows.items():
            repaired = getattr(f, "repair_info", None)
            rep = repaired.after if repaired is not None else find_collisions(f, faces=a.faces, closed=a.closed)
            marks[m] = (rep.first_collision, np.array([c.point[:a.dim] for c in rep.contacts]).reshape(-1, a.dim))
    begin(f"writing {job.out}", f"wrote {job.out}")
    with atomic_paths(job.out, force=job.force, inputs=job.inputs) as (tmp,):
        viewer.write_viewer(tmp, flows, job.times, faces=a.faces, closed=a.closed, title=job.title, marks=marks)


#: The optional packages each form needs (a file's format says its own), checked before any work.
_FORM_NEEDS = {".png": ("matplotlib",), ".gif": ("matplotlib",), ".mp4": ("matplotlib", "imageio_ffmpeg"),
               ".html": ("plotly",), ".pvd": ("pyvista",)}
#: What medial outputs need besides: a .vtp boundary (pyvista), the smooth boundary (trimesh).
_MEDIAL_NEEDS = {"": ("pyvista",), ".pvd": ("pyvista",), ".gif": ("trimesh",), ".mp4": ("trimesh",),
                 ".html": ("trimesh",), ".png": ("trimesh",)}


def require_for_output(out, suffix: str, fmt: str | None = None, medial: bool = False) -> None:
    """Raise ImportError naming the extra to install if writing ``out`` needs a missing package."""
    from .._optional import require
    from ..io.formats import require_writer

    needs = _FORM_NEEDS.get(suffix, ()) + (_MEDIAL_NEEDS.get(suffix, ()) if medial else ())
    for module in dict.fromkeys(needs):
        require(module, f"writing {out}")
    require_writer(out, suffix, fmt or "")


#: The output forms by suffix ("" a folder); a suffix not here is one shape or model file.
FORMS = {"": write_folder, ".pvd": write_pvd, ".npz": write_npz, ".gif": write_animation, ".mp4": write_animation,
         ".html": write_page, ".png": write_picture}


def interpolate(source, target, output, *, force: bool = False, progress=None, **options) -> dict:
    """Interpolate SOURCE to TARGET into the form OUTPUT's suffix asks for; returns ``output``, ``times``, ``vertices``,
    ``kind`` and ``repair``. Options are ``pair.DEFAULTS``' keys; nothing is computed for an output that may not be written."""
    from ..io import check_output

    o = pair._options(options)
    out = Path(output)
    times = pair.time_grid(o["steps"], o["times"])
    fps = _check_fps(o["fps"])
    suffix, methods = _series_form(out, o["method"], len(times))
    check_encoding_option(out, o["binary"], source, target, o["format"])
    inputs = [source, target] + [pair.parse_key(k)[0] for k in o["keys"] or ()]
    check_output(out, force=force, inputs=inputs, folder=not suffix)  # before any work; checked again when claimed
    if suffix == ".pvd":
        check_output(out.with_suffix(""), force=force, inputs=inputs, folder=True)
    medial = pair.is_medial(source, target)
    if suffix or medial:  # a folder's own format is known once the inputs are (checked by its form)
        require_for_output(out, suffix, medial=medial)
    job = dict(source=source, target=target, out=out, suffix=suffix, times=times, methods=methods, options=o, fps=fps,
               force=force, inputs=inputs, progress=progress)
    form = FORMS.get(suffix, write_one_file)
    if not medial:
        a, b = pair.load_pair(source, target, open_curves=o["open_curves"], max_vertices=o.get("max_vertices"))
        job = Job(shape=a, target_shape=b, **job)
        job.info.update(output=str(out), times=len(times), vertices=len(a.points), kind=a.kind)
        form(job)
        return job.info
    from ..io import OutputError, Shape, ShapeFileError
    from ..medial.boundary import boundary_mesh

    pair._no_medial_repair(o)
    models = pair.medial_pair(source, target)
    points, faces = boundary_mesh(models[0])
    job = Job(shape=Shape(points, faces), models=models, **job)
    job.info.update(output=str(out), times=len(times), vertices=len(models[0].hubs), kind="medial")
    try:
        form(job)
    except (InputError, ShapeFileError, OutputError):
        raise
    except ValueError as exc:
        raise InputError(f"{source} -> {target}: {exc}") from exc
    return job.info


def _dotted(fmt: str) -> str:
    return fmt if fmt.startswith(".") else "." + fmt


def _series_form(out: Path, method: str, n_times: int = 2) -> tuple[str, tuple]:
    """The output's form (its suffix; "" a folder) and methods, refusing an unknown suffix or one file of many times."""
    from ..io import format_of, suffixes
    from ..io.medial import medial_format

    if str(out) == "-":
        raise InputError("-o -: rotflow does not stream a series to standard output; give a file or a folder to write")
    suffix = format_of(out)
    if medial_format(out) in (".srep.json", ".m3d", ".xml"):  # one medial model file (by its name)
        suffix = medial_format(out)
        if n_times != 1:
            raise InputError(f"{out}: one {suffix} file holds one model; give one time (--times 0.5), a folder "
                             f"(OUT without a suffix, --format {suffix}) or a .pvd series")
    elif suffix in suffixes("shape") and suffix not in FORMS:
        if n_times != 1:
            raise InputError(f"{out}: one {suffix} file cannot hold a time series; give one time (--times 0.5), a "
                             f"folder (OUT without a suffix, --format {suffix}), a .pvd series or an .npz")
    elif suffix and suffix not in FORMS:
        raise InputError(f"{out}: unknown output form '{suffix}' (a folder, or one of {', '.join(list(FORMS)[1:])})")
    return suffix, ("rotational", "straight") if method == "both" else (method,)


def _picture_budget(job: Job) -> None:
    """Refuse a picture, animation or page too large to hold in memory, before any flow is built."""
    n, d, k = job.vertices(), 3 if job.medial else job.shape.dim, len(job.methods)
    if len(job.times) * n * d * k > MAX_PICTURE_VALUES:
        raise InputError(f"{job.out}: {plural(len(job.times), 'time')} of {plural(n, 'vertex')} is too much for one "
                         f"{job.out.suffix} (at most {plural(MAX_PICTURE_VALUES // (n * d * k), 'time')}); write a .pvd or .npz series")
    if job.suffix in (".gif", ".mp4") and len(job.times) > MAX_ANIMATION_FRAMES:
        raise InputError(f"{job.out}: {len(job.times)} frames; an animation holds at most {MAX_ANIMATION_FRAMES}")


def _disk_budget(job: Job) -> None:
    """Refuse a series that cannot fit on its disk (a medial model's: about four times its coarse boundary)."""
    n, d = job.shape.points.shape
    if job.medial:
        n, d = 4 * n, 3
    faces = job.shape.faces
    per = n * (d + d * d) * 8 if job.suffix == ".npz" else n * d * 8 + (0 if faces is None else faces.size * 8) + 4096
    need = len(job.times) * per
    parent = job.out.absolute().parent
    while not parent.exists() and parent != parent.parent:
        parent = parent.parent
    try:
        free = shutil.disk_usage(parent).free
    except OSError:
        return
    if need > free:
        raise InputError(f"{job.out}: needs about {need / 1e9:.2f} GB but {free / 1e9:.2f} GB are free on its disk")


def _counted(frames, progress):
    for frame in frames:
        yield frame
        progress(1)


def _check_fps(fps) -> float:
    fps = pair.DEFAULTS["fps"] if fps is None else float(fps)  # None: not given (the default)
    if not (np.isfinite(fps) and 0.1 <= fps <= 240):
        raise InputError(f"--fps: expected 0.1 to 240 frames per second, got {fps}")
    return fps


def _note_correspondence(out, fmt: str) -> None:
    if fmt == ".stl":
        note(f"{out}: STL stores every triangle's corners separately, so the vertex correspondence is not "
             "kept in the files (rotflow reads them back without merging; other programs merge or reorder)")


def check_encoding_option(out, binary, source, target, fmt=None) -> None:
    """Refuse ``--ascii``/``--binary`` (``binary``; None not given) where the output has one encoding (medial models
    included), and note a lossy choice (binary STL is float32, this VTK's ASCII legacy writer may keep 11 digits)."""
    if binary is None:
        return
    from ..io import format_of, suffixes
    from ..io.vtk import legacy_ascii_digits

    option = "--binary" if binary else "--ascii"
    form = format_of(out)
    medial = pair.is_medial(source, target)
    written = form
    if not form and not medial:
        written = (fmt if fmt is None or str(fmt).startswith(".") else "." + str(fmt)) or format_of(source) or ".vtp"
    elif form == ".pvd":
        written = ".vtp"
    if written not in suffixes("shape", encoded=True) or medial:
        what = ("a folder of medial models" if not form else f"a {form} output of medial models") if medial else (
            f"a folder of {written} files" if not form else f"a {form} output")
        raise InputError(f"{option}: chooses the encoding of {', '.join(suffixes('shape', encoded=True))} files (and a .pvd's); {out} is {what}")
    if written == ".vtk" and not binary and legacy_ascii_digits() < 17:
        note(f"{out}: this VTK's legacy ASCII writer keeps 11 significant digits of a double (about 1e-11 relative); "
             "--binary (or .vtp) keeps every bit")
    elif written == ".stl" and binary:
        note(f"{out}: binary STL stores float32 coordinates (about 7 significant digits); ASCII STL keeps every digit")


def _irrelevant_options(args) -> None:
    """Refuse output options the output does not use (rather than ignore them silently)."""
    from ..io import format_of

    form = format_of(args.output)
    if getattr(args, "fps", None) is not None and form not in (".gif", ".mp4"):
        raise InputError(f"--fps: only .gif and .mp4 animations have a frame rate; {args.output} is "
                         f"{'a folder' if not form else 'a ' + form + ' output'}")
    if getattr(args, "format", None) is not None and form:
        raise InputError(f"--format: chooses the file format of a folder series (OUT without a suffix); "
                         f"{args.output} is a {form} output")
    check_encoding_option(args.output, getattr(args, "binary", None), args.source, args.target, getattr(args, "format", None))


def cmd_interpolate(args) -> int:
    """``rotflow interpolate``: write the output and say what was written (and what a repair changed)."""

    _irrelevant_options(args)
    kw = pair.pair_kwargs(args)
    if args.repair and args.method == "straight" and not args.quiet:
        say(pair.STRAIGHT_NOT_REPAIRED)
    bar = args.display.counter(len(pair.time_grid(args.steps, args.times)), Path(args.output).name)
    info = interpolate(args.source, args.target, args.output, force=args.force, progress=bar, **kw)
    if args.json:
        pair.print_json(info)
    elif not args.quiet:
        what = "medial models" if info["kind"] == "medial" else plural(info["vertices"], "vertex")
        print(f"wrote {info['output']} ({plural(info['times'], 'time')}, {what})")
        line = pair.repair_line(info.get("repair"))
        if line:
            print(line)
    return 0


def cmd_view(args) -> int:
    """``rotflow view``: the viewer page of both methods."""
    if Path(args.output).suffix.lower() != ".html":
        raise InputError(f"{args.output}: the viewer is written as an .html page")
    args.method = "both"
    return cmd_interpolate(args)
