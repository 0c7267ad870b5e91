"""The pair pipeline (read and check two shapes, build their flows), ``rotflow compare`` and ``rotflow check``; the
pair options are declared once (:data:`PAIR_OPTIONS`), for the command line and (``in_batch``) a manifest row."""

from __future__ import annotations

import json
from contextlib import nullcontext
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .progress import say
from .stages import begin, stage
from ..errors import InputError
from ..limits import COORD_MAX, MAX_STEPS, MAX_VERTICES, VERTICES_ENV
from ..notes import plural

__all__ = [
    "PAIR_OPTIONS", "TIMES_OPTION", "OUTPUT_OPTIONS", "time_grid", "parse_times", "parse_key",
    "load_pair", "check_pair", "build_flow", "compare", "summaries", "is_medial", "check",
]

#: Shapes smaller than this are refused: their squared distances are subnormal or underflow to 0.
COORD_MIN_EXTENT = 1e-100


@dataclass(frozen=True)
class Option:
    flags: tuple
    kwargs: dict
    in_batch: bool = True

    def add_to(self, parser, **changes):
        """Add this option to an argparse parser or group (``changes`` override its keywords)."""
        return parser.add_argument(*self.flags, **{**self.kwargs, **changes})


_FRAMES_HELP = ("per-vertex rotations: best-fit rotation of each neighbourhood (neighbourhood), the shapes' own "
                "normal/tangent frames (normals), or the files' point-data array 'frames' (data). auto: data if "
                "both files carry frames, else neighbourhood (default)")

#: ``--times``, one definition for every command that takes times (the pair commands, warp, a batch row).
TIMES_OPTION = Option(("--times",), dict(
    nargs="+", action="extend", metavar="T",
    help="explicit times, as 0,0.25,0.5,1 or as 0 0.25 0.5 1 (values outside [0, 1] extrapolate; a list of separate numbers takes every number after "
         "--times, so put it after SOURCE and TARGET; a first negative time: --times=-0.5,0,1)"))

PAIR_OPTIONS = (
    Option(("--steps",), dict(type=int, default=11, metavar="N", help=f"N evenly spaced times in [0, 1] (default 11, at most {MAX_STEPS})")),
    TIMES_OPTION,
    Option(("--frames",), dict(choices=("auto", "neighbourhood", "normals", "data"), default="auto", help=_FRAMES_HELP)),
    Option(("--align",), dict(choices=("auto", "none", "translate", "rigid", "similarity"), default="auto",
                              help="prealign TARGET onto SOURCE, run the flow, put the global motion back "
                                   "(default auto: rigid for the rotational flow, none for the straight line)")),
    Option(("--key",), dict(action="append", metavar="SHAPE@T", help="a key shape the flow passes through at time T (repeatable)")),
    Option(("--axis-sign",), dict(choices=("auto", "consistent", "canonical"), default="auto",
                                  help="turning direction near a half turn: make neighbours agree (default) or the per-vertex canonical choice")),
    Option(("--neighbours",), dict(type=int, default=8, metavar="K", help="neighbours per point for 3D point sets (default 8)")),
    Option(("--project-frames",), dict(action="store_true", help="project given frames onto rotations instead of refusing non-orthonormal ones")),
    Option(("--open",), dict(action="store_true", help="curves are open (default closed)")),
    Option(("--repair",), dict(action="store_true", help="check the rotational flow's whole path for collisions (exactly, "
                               "not by sampling) and, if it passes through itself, repair it with both ends kept exact; "
                               "what changed is reported")),
    Option(("--max-vertices",), dict(type=int, default=None, metavar="N",
                                     help=f"refuse shapes with more vertices (default {MAX_VERTICES}, or {VERTICES_ENV})"), in_batch=False),
)

OUTPUT_OPTIONS = (
    Option(("--format",), dict(metavar="EXT", help="file format inside an output folder (default: SOURCE's)")),
    Option(("--fps",), dict(type=float, default=None, help="frames per second of .gif and .mp4 animations (default 12)")),
)

#: ``--ascii`` / ``--binary`` (one or the other): the encoding of VTK, PLY and STL outputs.
ENCODING_OPTIONS = (
    Option(("--ascii",), dict(dest="binary", action="store_false", default=None,
                              help="write .vtk/.vtp/.ply/.stl outputs (and a .pvd's files) as text, doubles with 17 "
                                   "significant digits (they read back exactly; legacy .vtk writes float32 arrays with 6)")),
    Option(("--binary",), dict(dest="binary", action="store_true", default=None,
                               help="write them as binary data (keeps every bit; binary STL is float32). Default: "
                                    "the encoding of SOURCE when it is of the same family (.vtk/.vtp, .ply, .stl), "
                                    "else binary for VTK and ASCII for PLY and STL; a .pvd's files: binary")),
)

#: The option values a pipeline call takes, with the command line's defaults.
DEFAULTS = dict(steps=11, times=None, frame_method="auto", align="auto", keys=(), axis_sign="auto", neighbours=8,
                project_frames=False, open_curves=False, method="rotational", format=None, fps=12.0, repair=False,
                binary=None)


def parse_times(text) -> list[float]:
    """Times as floats from ``"0,0.5,1"``, ``"0 0.5 1"`` or a sequence of such items (every command's ``--times``)."""
    import re

    items = [text] if isinstance(text, str) else list(text)
    out = []
    for item in items:
        words = [w for w in re.split(r"[,\s]+", item) if w] if isinstance(item, str) else [item]
        for w in words:
            try:
                out.append(float(w))
            except (TypeError, ValueError) as exc:
                raise InputError(f"--times: expected numbers separated by commas or spaces, got {w!r}") from exc
    return out


def time_grid(steps: int = 11, times=None) -> np.ndarray:
    """The times of a run: ``times`` if given, else ``steps`` evenly spaced in [0, 1]."""
    if times is not None:
        t = np.asarray(parse_times(times), dtype=np.float64)
        if t.size == 0 or not np.all(np.isfinite(t)) or np.any(np.abs(t) > 1e6):
            text = times if isinstance(times, str) else " ".join(str(t) for t in times)
            raise InputError(f"--times: expected finite numbers of magnitude up to 1e6, got {text!r}")
        if t.size > MAX_STEPS:
            raise InputError(f"--times: {t.size} times, more than the limit of {MAX_STEPS}")
        return t
    if not isinstance(steps, (int, np.integer)) or isinstance(steps, bool):
        raise InputError(f"--steps: expected an integer, got {steps!r}")
    if not 2 <= steps <= MAX_STEPS:
        raise InputError(f"--steps: expected 2 to {MAX_STEPS}, got {steps}")
    # not np.linspace: k / (steps - 1) is the nearest double to the decimal (0.15, not 0.15000000000000002)
    return np.arange(int(steps), dtype=np.float64) / (int(steps) - 1)


def parse_key(spec) -> tuple[str, float]:
    """``"shape.csv@0.5"`` (or a ``(path, t)`` pair) as ``(path, t)`` with 0 < t < 1."""
    if isinstance(spec, str):
        path, sep, t = spec.rpartition("@")
        if not sep or not path:
            raise InputError(f"--key: expected SHAPE@T (for example ellipse.csv@0.5), got {spec!r}")
    else:
        path, t = spec
    try:
        tk = float(t)
    except ValueError as exc:
        raise InputError(f"--key {spec}: the time {t!r} is not a number") from exc
    if not 0.0 < tk < 1.0:
        raise InputError(f"--key {spec}: key times must lie strictly between 0 and 1")
    return str(path), tk


def check_values(name, shape) -> None:
    """Refuse coordinates no computation can hold, and shapes of zero extent."""
    p = shape.points
    big = np.abs(p).max(axis=1) > COORD_MAX
    if big.any():
        i = int(np.argmax(big))
        raise InputError(f"{name}: coordinate {np.abs(p[i]).max():.3g} at vertex {i} is beyond +-{COORD_MAX:.0e}; rescale the shape")
    if len(p) < 3:
        raise InputError(f"{name}: has {len(p)} point{'s' if len(p) != 1 else ''}; a shape needs at least 3")
    extent = float(np.ptp(p, axis=0).max())
    if extent == 0:
        raise InputError(f"{name}: all {len(p)} points coincide (the shape has zero extent)")
    if extent < COORD_MIN_EXTENT:
        raise InputError(f"{name}: the shape's extent {extent:.3g} is below {COORD_MIN_EXTENT:.0e}; rescale the shape")


def _read(path, *, closed, max_vertices):
    from ..io import ShapeFileError, read_shape
    from ..io.limits import vertex_cap

    if str(path) == "":
        raise InputError("an input file name is empty")
    if max_vertices is not None and max_vertices < 1:
        raise InputError(f"--max-vertices: expected a positive integer, got {max_vertices}")
    read = begin(f"reading {path}", f"read {path}")
    try:
        with vertex_cap(max_vertices) if max_vertices is not None else nullcontext():
            shape = read_shape(path, closed=closed)
    except ShapeFileError:
        raise
    except ValueError as exc:  # the user's settings (ROTFLOW_MAX_VERTICES), not the file
        raise InputError(str(exc)) from exc
    read.end(f"{len(shape.points)} vertices")
    check_values(path, shape)
    return shape


def load_pair(source, target, *, open_curves: bool = False, max_vertices: int | None = None, space: str | None = None):
    """Read two shape files, check that they correspond and bring them into one coordinate space (``common_space``)."""
    closed = False if open_curves else None
    a = _read(source, closed=closed, max_vertices=max_vertices)
    b = _read(target, closed=closed, max_vertices=max_vertices)
    check_pair(source, a, target, b)
    from ..io.space import common_space

    return tuple(common_space([(source, a), (target, b)], explicit=space)[1])


def check_pair(name_a, a, name_b, b) -> None:
    """InputError naming the file that differs, and where, unless ``a`` and ``b`` share dimension, count and faces."""
    if a.dim != b.dim:
        raise InputError(f"{name_b}: has {b.dim}D points but {name_a} has {a.dim}D points")
    if len(a.points) != len(b.points):
        raise InputError(f"{name_b}: has {len(b.points)} vertices but {name_a} has {len(a.points)}; the shapes must correspond vertex by vertex")
    if (a.faces is None) != (b.faces is None):
        which, other = (name_a, name_b) if a.faces is None else (name_b, name_a)
        raise InputError(f"{which}: has no faces but {other} is a mesh")
    if a.faces is not None:
        if a.faces.shape != b.faces.shape:
            raise InputError(f"{name_b}: has {len(b.faces)} triangles but {name_a} has {len(a.faces)}; the shapes must share their faces")
        diff = np.any(a.faces != b.faces, axis=1)
        if diff.any():
            i = int(np.argmax(diff))
            raise InputError(f"{name_b}: faces differ from {name_a}'s, first at triangle {i} ({b.faces[i].tolist()} vs "
                             f"{a.faces[i].tolist()}); the shapes must share their faces")


def load_keys(keys, a, source, *, max_vertices=None):
    """Key shapes ``[(points, t), ...]`` sorted by time, each checked against S[0]."""
    out = []
    for spec in keys or ():
        path, t = parse_key(spec)
        k = _read(path, closed=a.closed if a.kind == "curve" else None, max_vertices=max_vertices)
        check_pair(source, a, path, k)
        from ..io.space import common_space

        out.append((common_space([(source, a), (path, k)])[1][1].points, t))
    return sorted(out, key=lambda kt: kt[1])


def build_flow(a, b, *, source, target, method="rotational", frame_method="auto", align="auto", keys=(), axis_sign="auto",
               neighbours=8, project_frames=False, max_vertices=None):
    """The flow between two loaded shapes, frames from the files (``frame_method="data"``) or the data."""
    from ..interpolate import flow_between

    frames0 = frames1 = None
    if frame_method in ("auto", "data"):
        f0, f1 = a.frames(), b.frames()
        if f0 is not None and f1 is not None:
            frames0, frames1 = f0, f1
        elif frame_method == "data":
            missing = source if f0 is None else target
            raise InputError(f"{missing}: --frames data needs a point-data array 'frames' ({a.dim * a.dim} values per vertex)")
        frame_method = "auto"
    if not 1 <= int(neighbours) <= 1000:
        raise InputError(f"--neighbours: expected 1 to 1000, got {neighbours}")
    key_shapes = load_keys(keys, a, source, max_vertices=max_vertices)
    try:
        return flow_between(a.points, b.points, frames0=frames0, frames1=frames1, faces=a.faces, closed=a.closed,
                            frame_method=frame_method, method=method, align=align, keys=key_shapes, axis_sign=axis_sign,
                            k=int(neighbours), project=project_frames)
    except ValueError as exc:
        raise InputError(f"{source} -> {target}: {exc}") from exc


def repaired(flow, a, *, source, target):
    """``flow`` checked along its whole path and repaired if it collides (:func:`rotflow.collisions.repair`)."""
    from ..collisions import RepairError, repair

    try:
        return repair(flow, faces=a.faces, closed=a.closed)
    except RepairError as exc:
        raise InputError(f"{source} -> {target}: {exc}") from exc


def pair_flow(a, b, *, source, target, method, opts: dict):
    """The flow of one method with the pipeline's options, repaired when ``opts['repair']`` asks."""
    keys = ("frame_method", "align", "keys", "axis_sign", "neighbours", "project_frames", "max_vertices")
    with stage(f"building the {method} flow", f"built the {method} flow"):
        flow = build_flow(a, b, source=source, target=target, method=method, **{k: opts[k] for k in keys if k in opts})
    if opts.get("repair") and method == "rotational":
        with stage("checking the rotational path for collisions and repairing it (--repair)", "checked and repaired the path"):
            flow = repaired(flow, a, source=source, target=target)
    return flow


def repair_note(flow) -> dict | None:
    """What a repair changed (``None`` when none was asked for)."""
    info = getattr(flow, "repair_info", None)
    return None if info is None else info.to_dict()


def _options(given: dict) -> dict:
    unknown = set(given) - set(DEFAULTS) - {"max_vertices", "progress"}
    if unknown:
        raise TypeError(f"unknown options: {', '.join(sorted(unknown))}")
    return {**DEFAULTS, **given}


def is_medial(*paths) -> bool:
    """Whether any of the files is a medial model (s-rep / m-rep)."""
    from ..io.medial import is_medial_path

    return any(is_medial_path(p) for p in paths)


def summaries(flow_of, times, faces, closed) -> dict:
    """``{method: metrics.summarize(...)}`` for both methods, ``flow_of(method)`` giving each flow."""
    from ..metrics import summarize

    return {m: summarize(flow_of(m), times, faces=faces, closed=closed) for m in ("rotational", "straight")}


def compare(source, target, **options) -> dict:
    """Shape metrics of both methods: ``{"rotational": {...}, "straight": {...}}`` (see metrics.summarize).
    What ``rotflow compare`` prints. Medial models (:func:`is_medial`) are compared by their implied
    boundaries."""
    o = _options(options)
    times = time_grid(o["steps"], o["times"])
    if is_medial(source, target):
        from ..medial.flow import BoundaryFlow

        flows, faces = _medial_flows(source, target, o, ("rotational", "straight"))
        return summaries(lambda m: BoundaryFlow(flows[m]), times, faces, True)
    a, b = load_pair(source, target, open_curves=o["open_curves"], max_vertices=o.get("max_vertices"))
    flows = {m: pair_flow(a, b, source=source, target=target, method=m, opts=o) for m in ("rotational", "straight")}
    begin("computing the shape metrics", "computed the shape metrics")
    rows = summaries(flows.__getitem__, times, a.faces, a.closed)
    note = repair_note(flows["rotational"])
    if note is not None:
        rows["rotational"]["repair"] = note
    return rows


def _medial_flows(source, target, o: dict, methods):
    """The medial pair's flows of ``methods`` and its implied boundary's faces."""
    from ..medial.boundary import boundary_mesh
    from ..medial.flow import medial_flows

    _no_medial_repair(o)
    a, b = medial_pair(source, target)
    return medial_flows(a, b, tuple(methods)), boundary_mesh(a)[1]


def _no_medial_repair(o: dict) -> None:
    if o.get("repair"):
        raise InputError("--repair: medial models are checked for collisions (rotflow check) but not yet repaired")


def check(source, target, *, methods=("rotational", "straight"), max_contacts: int = 20, picture=None, force: bool = False,
          progress=None, **options) -> dict:
    """Exact collision check of each method's whole path: ``{method: {...}}``."""
    if picture is not None:
        from ..io import check_output

        if Path(picture).suffix.lower() != ".png":
            raise InputError(f"{picture}: the collision picture is written as a .png")
        check_output(Path(picture), force=force, inputs=[source, target], folder=False)
    from ..collisions import find_collisions
    from ..metrics import folds, shape_elements

    o = _options(options)
    times = time_grid(o["steps"], o["times"])
    out = {}
    ticks = (lambda m: None) if progress is None else (lambda m: lambda t: progress(m, t))
    if is_medial(source, target):
        from ..medial.flow import BoundaryFlow

        flows, faces = _medial_flows(source, target, o, methods)
        shots = {}
        nb = BoundaryFlow(flows[methods[0]]).positions(0.0).shape[0]
        for m in methods:
            rep = find_collisions(flows[m], progress=ticks(m))
            out[m] = {**rep.to_dict(max_contacts), "folds": int(folds(BoundaryFlow(flows[m]), times, faces).any(axis=0).sum())}
            t = rep.first_collision if rep.first_collision is not None else 0.5
            on_boundary = [c for c in out[m]["contacts"] if max(max(e) for e in c["elements"]) < nb]
            shots[m] = (t, BoundaryFlow(flows[m]).positions(t), on_boundary if rep.contacts else None)
        if picture is not None:
            _collision_picture(picture, shots, faces, True, _title(source, target), force, [source, target])
        return out
    a, b = load_pair(source, target, open_curves=o["open_curves"], max_vertices=o.get("max_vertices"))
    elements = shape_elements(len(a.points), a.dim, faces=a.faces, closed=a.closed)
    shots = {}
    for m in methods:
        flow = pair_flow(a, b, source=source, target=target, method=m, opts=o)
        info = getattr(flow, "repair_info", None)
        begin(f"checking the {m} path for collisions", f"checked the {m} path for collisions")
        rep = info.after if info is not None else find_collisions(flow, faces=a.faces, closed=a.closed, progress=ticks(m))
        row = rep.to_dict(max_contacts)
        row["folds"] = 0 if elements is None else int(folds(flow, times, elements).any(axis=0).sum())
        if info is not None:
            row["repair"] = info.to_dict()
        out[m] = row
        t = rep.first_collision if rep.first_collision is not None else 0.5
        shots[m] = (t, flow.positions(t), row["contacts"] or None)
    if picture is not None:
        begin(f"drawing {picture}", f"drew {picture}")
        _collision_picture(picture, shots, a.faces, a.closed, _title(source, target), force, [source, target])
    return out


def _collision_picture(path, shots, faces, closed, title, force, inputs) -> None:
    from ..plot import figures as plots
    from ..io import atomic_paths

    fig = plots.figure_collisions(shots, faces=faces, closed=closed, title=title)
    with atomic_paths(Path(path), force=force, inputs=inputs) as (tmp,):
        plots.save_figure(fig, tmp)


def medial_pair(source, target, *, space: str | None = None):
    from ..io.medial import read_medial
    from ..io.space import common_space

    begin(f"reading {source} and {target}", f"read {source} and {target}")
    a, b = read_medial(source), read_medial(target)
    diff = a.same_structure(b)
    if diff is not None:
        raise InputError(f"{target}: does not correspond to {source}: {diff}")
    return tuple(common_space([(source, a), (target, b)], explicit=space)[1])


def _title(source, target) -> str:
    return f"{Path(source).name} -> {Path(target).name}"


def pair_kwargs(args) -> dict:
    """The pipeline's keyword arguments from parsed options."""
    kw = dict(steps=args.steps, times=args.times, frame_method=args.frames, align=args.align, keys=tuple(args.key or ()),
              axis_sign=args.axis_sign, neighbours=args.neighbours, project_frames=args.project_frames,
              open_curves=args.open, max_vertices=args.max_vertices, repair=args.repair)
    kw.update({name: getattr(args, name) for name in ("method", "format", "fps", "binary")
               if getattr(args, name, None) is not None})
    return kw


def format_table(results: dict) -> str:
    """A plain-text table: one line per (example or pair, method); the first column as wide as the longest name."""
    width = max([18] + [len(name) for name in results])
    head = f"{'shapes':{width}s} {'method':11s} {'max FA':>8s} {'FA excess':>9s} {'size dev':>8s} {'folds':>6s} {'closest':>8s}"
    lines = [head, "-" * len(head)]
    for name, rows in results.items():
        for method, r in rows.items():
            lines.append(
                f"{name:{width}s} {method:11s} {r['max_fa']:8.4f} {r['fa_excess']:9.4f} {r['size_dev']:8.4f} "
                f"{r['folds']:6d} {r['closest']:8.3f}"
            )
    return "\n".join(lines)


def shape_name(path) -> str:
    """A shape's name in ``rotflow compare``: a ``header.xml`` s-rep's folder, a ``.srep.json`` without it, else the stem."""
    p = Path(path)
    if p.name.lower() == "header.xml":
        return p.resolve().parent.name or p.name
    if p.name.lower().endswith(".srep.json"):
        return p.name[: -len(".srep.json")]
    return p.stem


def _closest_note(source, target, rows: dict) -> str | None:
    """Why ``closest`` is NaN, when it is: vertices that coincide at an end leave the approach no scale."""
    if not any(np.isnan(r["closest"]) for r in rows.values()):
        return None
    text = ("closest is nan: two vertices of the source or the target coincide (their nearest pair is 0 apart), so "
            "the approach along the way has no distance at the ends to be measured against")
    if is_medial(source, target):
        from ..io.medial import read_medial

        if any(read_medial(p).layout == "radial" for p in (source, target)):
            text += ("; a radial s-rep (the elliptical s-rep of a .srep.json) holds each spine point twice, once per side "
                     "of the spine, so the tips of those spokes coincide on its implied boundary")
    return text


LEGEND = (
    "max FA: max over t of the fractional anisotropy of S[0] -> S[t] (0 = shape kept); FA excess: how far an\n"
    "interior shape exceeds the target's FA; size dev: area/volume off its linear trend; folds: elements\n"
    "that flip or collapse; closest: nearest vertex pair along the way relative to the ends (< 1: they approach)"
)


def json_safe(value):
    """``value`` as plain JSON values: NaN and infinities (a metric that does not apply) as null, numpy and paths converted."""
    if isinstance(value, dict):
        return {str(k): json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_safe(v) for v in value]
    if isinstance(value, np.ndarray):
        return json_safe(value.tolist())
    if isinstance(value, np.generic):
        return json_safe(value.item())
    if isinstance(value, Path):
        return str(value)
    if isinstance(value, float) and not np.isfinite(value):
        return None
    return value


def print_json(doc) -> None:
    """``doc`` on stdout as one JSON document (``--json``: stdout holds nothing else)."""
    print(json.dumps(json_safe(doc), indent=2, allow_nan=False))


def repair_line(note: dict | None) -> str | None:
    """One line saying what --repair changed, or None."""
    if note is None:
        return None
    if note["method"] == "none":
        return "repair: the rotational flow's path is collision-free; nothing changed"
    was = note["first_collision_before"]
    if note["method"] in ("local blend", "global blend"):
        where = (f"within {note['rings']} rings of the contact" if note["method"] == "local blend" else "everywhere")
        how = (f"rotations of {plural(note['vertices_changed'], 'vertex')} {where} blended {note['blend']:.3g} of the way to the "
               f"shape's global rotation (at most {note['max_rotation_change_deg']:.1f} degrees)")
    elif note["method"] == "constructed keys":
        d = note["distortion"]
        times = ", ".join(f"{t:.4g}" for t in note["key_times"])
        how = (f"no candidate was free ({note['attempts'] - 1} tried), so {plural(note['keys'], 'key shape')} were constructed "
               f"at t = {times} and joined by rotational flows (area within {100 * d['area']['path']:.2f} % of its linear "
               f"trend, the original's {100 * d['area']['original']:.2f} %; edge strain at most "
               f"{100 * d['edge_strain']['path']:.2f} %, the original's {100 * d['edge_strain']['original']:.2f} %)")
    else:
        how = f"replaced by the {note['method']} flow (blending rotations was not enough)"
    return f"repair: the path first collided at t = {was:.6g}; {how}; now collision-free (checked exactly), ends unchanged"


def _contact_text(c: dict) -> str:
    names = {"vertex-face": ("vertex", "triangle"), "edge-edge": ("edge", "edge"), "vertex-edge": ("vertex", "edge"),
             "vertex-vertex": ("vertex", "vertex"), "degenerate": ("vertex", "opposite edge")}
    a, b = names.get(c["kind"], ("element", "element"))
    first, second = ("-".join(map(str, e)) for e in c["elements"])
    point = ", ".join(f"{v:.6g}" for v in c["point"])
    return f"{a} {first} meets {b} {second} at ({point})"


STRAIGHT_NOT_REPAIRED = "repair: only the rotational flow is repaired; the straight line is the baseline and is left as it is"


def cmd_check(args) -> int:
    """``rotflow check``: each method's collision report; the exit code follows :func:`check_decides`."""
    methods = ("rotational", "straight") if args.method == "both" else (args.method,)
    if args.repair and "rotational" not in methods and not args.quiet:
        say(STRAIGHT_NOT_REPAIRED)
    kw = pair_kwargs(args)
    kw.pop("method", None)
    bars = {m: args.display.counter(1000, f"check {m}", unit="/1000 of a path") for m in methods}
    done = {m: 0 for m in methods}

    def advance(method, t):  # each method's bar opens as its check starts, closes as it ends
        step = int(1000 * min(max(t, 0.0), 1.0)) - done[method]
        if step > 0:
            done[method] += step
            bars[method](step)

    rows = check(args.source, args.target, methods=methods, picture=args.picture, force=args.force,
                          progress=advance if all(bars.values()) else None, **kw)
    decides = check_decides(args.method)
    if args.json:
        print_json(rows)
    elif not args.quiet:
        for m, r in rows.items():
            if r["collision_free"]:
                head = f"{m}: collision-free along the whole path (checked exactly, {r['chords']} chords)"
            else:
                more = f"; {r['n_contacts'] - 1} more contacts at t*" if r["n_contacts"] > 1 else ""
                head = f"{m}: passes through itself at t* = {r['first_collision']:.6g}: {_contact_text(r['contacts'][0])}{more}"
            extra = []
            if r["in_source"] or r["in_target"]:
                extra.append(f"already meeting in S[0]: {r['in_source']} element pairs, in S[1]: {r['in_target']}")
            extra.append(f"folds at the sampled times: {r['folds']} (elements flipped against the flow's own rotations, "
                         "as rotflow compare counts them)")
            print(head)
            print("  " + "; ".join(extra))
            line = repair_line(r.get("repair"))
            if line:
                print("  " + line)
        if decides != "straight" and len(rows) > 1 and not rows["straight"]["collision_free"] and rows[decides]["collision_free"]:
            print("exit code 0: the rotational flow, the path rotflow interpolate writes, is collision-free "
                  "(the straight line is the baseline)")
    return 0 if rows[decides]["collision_free"] else 1


def check_decides(method: str) -> str:
    """The method deciding ``rotflow check``'s exit code: the rotational flow (what interpolate writes) unless ``straight``."""
    return "straight" if method == "straight" else "rotational"


def cmd_compare(args) -> int:
    """``rotflow compare``: the metrics table (or JSON) of both methods."""
    rows = compare(args.source, args.target, **pair_kwargs(args))
    name = shape_name(args.source) + (" (boundary)" if is_medial(args.source, args.target) else "")
    if args.json:
        times = len(time_grid(args.steps, args.times))
        print_json({"source": str(args.source), "target": str(args.target), "times": times, "metrics": rows})
    elif not args.quiet:
        print(format_table({name: rows}))
        print(LEGEND)
        note = _closest_note(args.source, args.target, rows)
        if note:
            import textwrap

            print(textwrap.fill(note, 105))
        line = repair_line(rows["rotational"].get("repair"))
        if line:
            print(line)
    return 0
