"""What a front end does with a pair of shapes: load, check, build the flow, compare, write.

``rotflow.cli.main`` parses the command line into these functions' keyword arguments and prints;
``rotflow.cli.batch`` reads a manifest into them and schedules. Neither knows the other. The options a
pair takes are declared once here (:data:`PAIR_OPTIONS`): the command line adds all of them, a
batch manifest row may use those marked ``in_batch``.

Every user error is an :class:`InputError`, :class:`~rotflow.io.ShapeFileError` or
:class:`~rotflow.io.OutputError`: one line naming the user's file and the problem.
"""

from __future__ import annotations

import shutil
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .stages import begin, stage
from ..notes import plural

__all__ = [
    "InputError", "PAIR_OPTIONS", "TIMES_OPTION", "OUTPUT_OPTIONS", "MAX_STEPS", "time_grid", "parse_times", "parse_key",
    "load_pair", "check_pair", "build_flow", "compare", "summaries", "interpolate", "is_medial", "check",
    "require_for_output",
]

#: Most times one run may ask for: 10^5 files or frames is already far past any animation.
MAX_STEPS = 100_000
#: Pictures, animations and viewer pages hold every frame in memory (and the page on disk):
#: at most this many coordinates over all times and methods (~1 GB of page text, 0.8 GB in memory).
MAX_PICTURE_VALUES = 100_000_000
#: Animations draw one frame at a time (about 0.1 s each on a 2-core machine).
MAX_ANIMATION_FRAMES = 5_000
#: The viewer marks each path's first collision (``rotflow check``'s exact search) up to this many
#: vertices; the search took over 3 minutes at 163,842 vertices, so larger pages are written without
#: marks and a note says to run ``rotflow check`` (with its own progress) for them.
MAX_MARKED_VERTICES = 50_000
#: Coordinates beyond this size are refused: float64 keeps fewer than 4 decimals there, and squared
#: distances of a large mesh would overflow the covariances and SVDs every frame derives from.
COORD_MAX = 1e12
#: Shapes smaller than this are refused: their squared distances are subnormal or underflow to 0.
COORD_MIN_EXTENT = 1e-100


class InputError(ValueError):
    """A problem with the user's input, reported as one line and exit code 2.

    A :class:`ValueError`, so that callers catching bad input in general catch it too. The message
    names the option or file at fault.

    Examples
    --------
    >>> try:
    ...     time_grid(steps=1)
    ... except InputError as err:
    ...     print(err)
    --steps: expected 2 to 100000, got 1
    """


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
                                     help="refuse shapes with more vertices (default 10000000, or ROTFLOW_MAX_VERTICES)"), in_batch=False),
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
                project_frames=False, open_curves=False, method="rotational", format=None, fps=12.0, repair=False)
DEFAULTS["binary"] = None  # VTK, PLY and STL outputs: binary (True), ASCII (False), None: as SOURCE's file


# -- times and keys --------------------------------------------------------------------------------

def parse_times(text) -> list[float]:
    """Times as a list of floats: ``"0,0.5,1"``, ``"0 0.5 1"``, or a sequence of such items.

    The one parser of times for every command (``--times`` of the pair commands and of ``warp``,
    the ``--times`` of a batch manifest row): commas and white space both separate numbers, so
    ``--times 0,0.5,1``, ``--times 0 0.5 1`` (argparse gives the tokens as a list) and a quoted
    ``--times "0 0.5 1"`` are the same times.

    Parameters
    ----------
    text : str or sequence of (str or float)
        Numbers separated by commas and/or white space (empty items are skipped), or a sequence
        of numbers or of such texts.

    Returns
    -------
    list of float
        In the given order; not checked for range or finiteness (see :func:`time_grid`).

    Raises
    ------
    InputError
        If an item is not a number (naming it).

    Examples
    --------
    >>> parse_times("0, 0.25,1,")
    [0.0, 0.25, 1.0]
    >>> parse_times(["0", "0.5,0.75", "1"]), parse_times("0 0.5\t1")
    ([0.0, 0.5, 0.75, 1.0], [0.0, 0.5, 1.0])
    >>> parse_times([0, 1])
    [0.0, 1.0]
    """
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


def _times_text(times) -> str:
    return times if isinstance(times, str) else " ".join(str(t) for t in times)


def time_grid(steps: int = 11, times=None) -> np.ndarray:
    """The times of a run: ``times`` if given, else ``steps`` evenly spaced in [0, 1].

    Parameters
    ----------
    steps : int
        Number of evenly spaced times in [0, 1], from 2 to :data:`MAX_STEPS`; ignored when
        ``times`` is given.
    times : str or sequence of float, optional
        Explicit times (see :func:`parse_times`), at most :data:`MAX_STEPS` of them, finite and of
        magnitude up to 1e6 (outside [0, 1] the flow extrapolates).

    Returns
    -------
    ndarray of float64, shape (T,)

    Raises
    ------
    InputError
        If ``steps`` is not an integer in range, or ``times`` is empty, not numbers, not finite,
        too large or too many.

    Examples
    --------
    >>> time_grid(5).tolist()
    [0.0, 0.25, 0.5, 0.75, 1.0]
    >>> time_grid(times="0,0.1,1").tolist()
    [0.0, 0.1, 1.0]
    """
    if times is not None:
        t = np.asarray(parse_times(times), dtype=np.float64)
        if t.size == 0 or not np.all(np.isfinite(t)) or np.any(np.abs(t) > 1e6):
            raise InputError(f"--times: expected finite numbers of magnitude up to 1e6, got {_times_text(times)!r}")
        if t.size > MAX_STEPS:
            raise InputError(f"--times: {t.size} times, more than the limit of {MAX_STEPS}")
        return t
    if not isinstance(steps, (int, np.integer)) or isinstance(steps, bool):
        raise InputError(f"--steps: expected an integer, got {steps!r}")
    if not 2 <= steps <= MAX_STEPS:
        raise InputError(f"--steps: expected 2 to {MAX_STEPS}, got {steps}")
    # k / (steps - 1), not np.linspace: the times are then the nearest doubles to the decimals they
    # stand for (0.15, not linspace's 0.15000000000000002), as written into .pvd, .series and times.csv
    return np.arange(int(steps), dtype=np.float64) / (int(steps) - 1)


def parse_key(spec) -> tuple[str, float]:
    """``"shape.csv@0.5"`` (or a ``(path, t)`` pair) as ``(path, t)`` with 0 < t < 1.

    Parameters
    ----------
    spec : str or (path, float)
        ``"SHAPE@T"`` (split at the last ``@``, so the path may contain one) or a pair.

    Returns
    -------
    path : str
        The key shape's file (not checked here).
    t : float
        Its time, strictly between 0 and 1.

    Raises
    ------
    InputError
        If the text has no ``@`` or no path, the time is not a number or not in (0, 1).

    Examples
    --------
    >>> parse_key("mid.csv@0.5")
    ('mid.csv', 0.5)
    >>> parse_key(("mid.csv", "0.25"))
    ('mid.csv', 0.25)
    """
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


# -- loading and checking --------------------------------------------------------------------------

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
        if max_vertices is not None:
            with vertex_cap(max_vertices):
                shape = read_shape(path, closed=closed)
        else:
            shape = read_shape(path, closed=closed)
    except ShapeFileError:
        raise
    except ValueError as exc:  # the user's settings (ROTFLOW_MAX_VERTICES), not the file
        raise InputError(str(exc)) from exc
    read.end(f"{len(shape.points)} vertices")
    check_values(path, shape)
    return shape


def load_pair(source, target, *, open_curves: bool = False, max_vertices: int | None = None, space: str | None = None):
    """Read two shape files and check that they correspond (same dimension, count and faces).

    Both are then in one coordinate space (:func:`rotflow.io.space.common_space`: a target tagged
    otherwise than the source is converted to the source's space; a tag against ``space`` refused).

    Parameters
    ----------
    source, target : str or path-like
        The shape files; the suffix chooses the reader (:func:`rotflow.io.read_shape`).
    open_curves : bool
        Read curves as open polylines (default: closed, or as the file says).
    max_vertices : int, optional
        Refuse files with more vertices (default the library's cap,
        :func:`rotflow.io.limits.max_vertices`).
    space : {"ras", "lps"}, optional
        The space the user gave (``rotflow warp --space``); default: from the files' tags.

    Returns
    -------
    a, b : rotflow.io.Shape
        The two shapes, vertices in the files' order, in one space (``meta["space"]``, when known).

    Raises
    ------
    rotflow.io.ShapeFileError
        If a file cannot be read as a shape.
    InputError
        If a name is empty, ``max_vertices`` is not positive, a shape has fewer than 3 points, zero
        or subnormal extent or coordinates beyond +-1e12, or the shapes do not correspond
        (:func:`check_pair`).

    Examples
    --------
    >>> import os, tempfile
    >>> from rotflow import shapes
    >>> from rotflow.io import Shape, write_shape
    >>> tmp = tempfile.TemporaryDirectory()
    >>> source, target = os.path.join(tmp.name, "a.csv"), os.path.join(tmp.name, "b.csv")
    >>> curve = shapes.bladder(40)
    >>> _ = write_shape(source, Shape(curve))
    >>> _ = write_shape(target, Shape(shapes.similarity_2d(curve, angle=2.0, scale=1.5)))
    >>> a, b = load_pair(source, target)
    >>> a.kind, a.closed, b.points.shape
    ('curve', True, (40, 2))
    >>> tmp.cleanup()
    """
    closed = False if open_curves else None
    a = _read(source, closed=closed, max_vertices=max_vertices)
    b = _read(target, closed=closed, max_vertices=max_vertices)
    check_pair(source, a, target, b)
    from ..io.space import common_space

    return tuple(common_space([(source, a), (target, b)], explicit=space)[1])


def check_pair(name_a, a, name_b, b) -> None:
    """InputError naming the file that differs, and where, unless ``a`` and ``b`` correspond.

    Shapes correspond when they have the same dimension, the same number of vertices and, for
    meshes, the very same faces (vertex ``i`` of one is vertex ``i`` of the other).

    Parameters
    ----------
    name_a : str or path-like
        How to name ``a`` in a message (its file).
    a : rotflow.io.Shape
        The first shape.
    name_b : str or path-like
        How to name ``b`` in a message.
    b : rotflow.io.Shape
        The shape checked against ``a``.

    Raises
    ------
    InputError
        On a difference in dimension, vertex count, presence of faces, face count, or the first
        differing triangle.

    Examples
    --------
    >>> from rotflow import shapes
    >>> from rotflow.io import Shape
    >>> c = shapes.ellipse(8)
    >>> check_pair("a.csv", Shape(c), "b.csv", Shape(2 * c))  # corresponds: no error
    >>> check_pair("a.csv", Shape(c), "c.csv", Shape(c[:-1]))
    Traceback (most recent call last):
        ...
    rotflow.cli.pair.InputError: c.csv: has 7 vertices but a.csv has 8; the shapes must correspond vertex by vertex
    """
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
        k = _in_space_of(a, source, k, path)
        out.append((k.points, t))
    return sorted(out, key=lambda kt: kt[1])


def build_flow(a, b, *, source, target, method="rotational", frame_method="auto", align="auto", keys=(), axis_sign="auto",
               neighbours=8, project_frames=False, max_vertices=None):
    """The flow between two loaded shapes, frames from the files (``frame_method="data"``) or the data.

    Parameters
    ----------
    a, b : rotflow.io.Shape
        Corresponding shapes (see :func:`check_pair`), S[0] and S[1].
    source, target : str or path-like
        Their files, to name in messages (and to check key shapes against).
    method : {"rotational", "straight"}
        The rotational flow or the straight-line baseline.
    frame_method : {"auto", "neighbourhood", "normals", "data"}
        Where the per-vertex rotations come from: "data" the files' point-data array
        ``frames``, "auto" that when both files carry one and else the neighbourhood fits;
        otherwise as :func:`rotflow.flow_between`.
    align : {"auto", "none", "translate", "rigid", "similarity"}
        Prealignment (:func:`rotflow.flow_between`).
    keys : sequence of str or (path, float)
        Key shapes the flow passes through, ``"SHAPE@T"`` (:func:`parse_key`); read and checked
        against ``a``.
    axis_sign : {"auto", "consistent", "canonical"}
        Turning direction near a half turn ("auto": consistent over the shape's edges).
    neighbours : int
        Neighbours per point for 3D point sets, 1 to 1000.
    project_frames : bool
        Project given frames onto rotations instead of refusing non-orthonormal ones.
    max_vertices : int, optional
        Vertex cap for the key shapes' files.

    Returns
    -------
    flow
        A :class:`~rotflow.RotationalFlow`, :class:`~rotflow.StraightFlow`,
        :class:`~rotflow.AlignedFlow` or key-frame flow, as :func:`rotflow.flow_between` builds it.

    Raises
    ------
    InputError
        If ``frame_method="data"`` and a file has no frames, ``neighbours`` is out of range, a key is
        bad, or the flow cannot be built (the message starts ``"SOURCE -> TARGET:"``).
    rotflow.io.ShapeFileError
        If a key shape's file cannot be read.

    Examples
    --------
    >>> from rotflow import shapes
    >>> from rotflow.io import Shape
    >>> c = shapes.bladder(40)
    >>> a, b = Shape(c), Shape(shapes.similarity_2d(c, angle=2.0, translation=(3.0, 0.0)))
    >>> flow = build_flow(a, b, source="a.csv", target="b.csv")
    >>> type(flow).__name__, flow.positions(0.5).shape  # rigidly prealigned by default
    ('AlignedFlow', (40, 2))
    >>> bool(abs(flow.positions(1.0) - b.points).max() < 1e-9)
    True
    """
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
    with stage(f"building the {method} flow", f"built the {method} flow"):
        flow = build_flow(a, b, source=source, target=target, method=method, **_flow_options(opts))
    if opts.get("repair") and method == "rotational":
        with stage("checking the rotational path for collisions and repairing it (--repair)", "checked and repaired the path"):
            flow = repaired(flow, a, source=source, target=target)
    return flow


def repair_note(flow) -> dict | None:
    """What a repair changed (``None`` when none was asked for)."""
    info = getattr(flow, "repair_info", None)
    return None if info is None else info.to_dict()


def _flow_options(opts: dict) -> dict:
    keys = ("frame_method", "align", "keys", "axis_sign", "neighbours", "project_frames", "max_vertices")
    return {k: opts[k] for k in keys if k in opts}


def _options(given: dict) -> dict:
    unknown = set(given) - set(DEFAULTS) - {"max_vertices", "progress"}
    if unknown:
        raise TypeError(f"unknown options: {', '.join(sorted(unknown))}")
    return {**DEFAULTS, **given}


def is_medial(*paths) -> bool:
    """Whether any of the files is a medial model (s-rep / m-rep).

    Other Parameters
    ----------------
    *paths : str or path-like
        Files, judged by :func:`rotflow.io.medial.is_medial_path`: by the suffix, and for a legacy
        ``.vtk`` by its content (shanapy's s-reps are POLYDATA of spoke lines only; see
        :mod:`rotflow.io.srep_shanapy`).

    Returns
    -------
    bool

    Examples
    --------
    >>> is_medial("a.vtk", "b.vtk"), is_medial("a.vtk", "caudate.srep.json")
    (False, True)
    """
    from ..io.medial import is_medial_path

    return any(is_medial_path(p) for p in paths)


# -- comparing -------------------------------------------------------------------------------------

def summaries(flow_of, times, faces, closed) -> dict:
    """``{method: metrics.summarize(...)}`` for both methods, ``flow_of(method)`` giving each flow.

    Parameters
    ----------
    flow_of : callable
        ``flow_of("rotational")`` and ``flow_of("straight")`` return the two flows.
    times : array_like, shape (T,), optional
        Sampled times, from 0 to 1 (None: :func:`rotflow.metrics.summarize`'s default).
    faces : array_like of int, shape (m, 3), optional
        Triangles of a mesh.
    closed : bool
        Whether a curve is closed.

    Returns
    -------
    dict
        ``{"rotational": {...}, "straight": {...}}``, each :func:`rotflow.metrics.summarize`.

    Examples
    --------
    >>> import numpy as np
    >>> from rotflow import RotationalFlow, StraightFlow, shapes, so2
    >>> a = shapes.bladder(40)
    >>> turn = so2.matrix_from_angle(2.5)
    >>> args = (a, np.eye(2), a @ turn.T, turn)
    >>> flows = {"rotational": RotationalFlow(*args), "straight": StraightFlow(*args)}
    >>> rows = summaries(flows.__getitem__, np.linspace(0, 1, 5), None, True)
    >>> round(rows["rotational"]["closest"], 6), round(rows["straight"]["closest"], 2)  # the straight line shrinks it
    (1.0, 0.32)
    """
    from ..metrics import summarize

    return {m: summarize(flow_of(m), times, faces=faces, closed=closed) for m in ("rotational", "straight")}


def compare(source, target, **options) -> dict:
    """Shape metrics of both methods: ``{"rotational": {...}, "straight": {...}}`` (see metrics.summarize).

    What ``rotflow compare`` prints. Medial models (:func:`is_medial`) are compared by their
    implied boundaries.

    Parameters
    ----------
    source, target : str or path-like
        The two shape files (or medial model files).

    Other Parameters
    ----------------
    **options
        The run's options, keys of ``DEFAULTS`` (the command line's option names with ``_``):
        ``steps`` (int, default 11) or ``times`` (comma-separated text or numbers), ``frames``,
        ``align``, ``keys``, ``axis_sign``, ``neighbours``, ``project_frames`` (as for
        :func:`build_flow`), ``open_curves`` (bool: curves are open), ``repair`` (bool: repair the
        rotational flow if its path collides), ``max_vertices``; and, for writing, ``method``,
        ``format`` and ``fps``.

    Returns
    -------
    dict
        ``{"rotational": {...}, "straight": {...}}``, each :func:`rotflow.metrics.summarize` at
        the run's times; with ``repair=True`` the rotational entry also has ``"repair"``
        (:meth:`rotflow.collisions.RepairInfo.to_dict`).

    Raises
    ------
    InputError
        On bad options, shapes that do not correspond, a flow that cannot be built or repaired,
        or ``repair`` asked for medial models.
    rotflow.io.ShapeFileError
        If a file cannot be read.
    TypeError
        On an unknown option.

    Examples
    --------
    >>> import os, tempfile
    >>> from rotflow import shapes
    >>> from rotflow.io import Shape, write_shape
    >>> tmp = tempfile.TemporaryDirectory()
    >>> source, target = os.path.join(tmp.name, "a.csv"), os.path.join(tmp.name, "b.csv")
    >>> curve = shapes.bladder(40)
    >>> _ = write_shape(source, Shape(curve))
    >>> _ = write_shape(target, Shape(shapes.similarity_2d(curve, angle=2.0, scale=1.5)))
    >>> rows = compare(source, target, steps=5)
    >>> sorted(rows), rows["rotational"]["max_fa"] < 1e-9, rows["straight"]["closest"] < 1
    (['rotational', 'straight'], True, True)
    >>> tmp.cleanup()
    """
    o = _options(options)
    times = time_grid(o["steps"], o["times"])
    if is_medial(source, target):
        from ..medial.boundary import boundary_mesh
        from ..medial.flow import BoundaryFlow
        from ..medial.outputs import medial_flows

        _no_medial_repair(o)
        a, b = medial_pair(source, target)
        flows = medial_flows(a, b)
        return summaries(lambda m: BoundaryFlow(flows[m]), times, boundary_mesh(a)[1], True)
    a, b = load_pair(source, target, open_curves=o["open_curves"], max_vertices=o.get("max_vertices"))
    flows = {m: pair_flow(a, b, source=source, target=target, method=m, opts=o) for m in ("rotational", "straight")}
    begin("computing the shape metrics", "computed the shape metrics")
    rows = summaries(flows.__getitem__, times, a.faces, a.closed)
    note = repair_note(flows["rotational"])
    if note is not None:
        rows["rotational"]["repair"] = note
    return rows


def _no_medial_repair(o: dict) -> None:
    if o.get("repair"):
        raise InputError("--repair: medial models are checked for collisions (rotflow check) but not yet repaired")


def check(source, target, *, methods=("rotational", "straight"), max_contacts: int = 20, picture=None, force: bool = False,
          progress=None, **options) -> dict:
    """Exact collision check of each method's whole path: ``{method: {...}}``.

    Each entry holds ``collision_free``, ``first_collision`` (t* or None), the contacts at t* (kind,
    elements as vertex indices, point), ``in_source``/``in_target`` (element pairs already meeting in
    S[0]/S[1]), ``folds`` (elements that flip at the sampled times, :func:`rotflow.metrics.folds`) and
    the detector's figures. With ``repair=True`` the rotational flow is the repaired one, and its
    entry says what changed. ``picture`` (a .png path) draws each method's shape at t* with the
    colliding elements marked. ``progress(method, t)`` is called as each path is checked up to t.

    Parameters
    ----------
    source, target : str or pathlib.Path
        The two shape files (or medial model files) in correspondence.
    methods : sequence of {"rotational", "straight"}
        The paths to check.
    max_contacts : int
        At most this many contacts listed per method.
    picture : str or pathlib.Path, optional
        A .png to draw the shapes at their first contact into (refused if it exists, without
        ``force``, or if it is an input).
    force : bool
        Overwrite ``picture``.
    progress : callable, optional
        ``progress(method, t)``.
    **options
        The pair options of :data:`PAIR_OPTIONS` (``frame_method``, ``align``, ``repair``, ...).

    Returns
    -------
    dict
        ``{method: {...}}`` as above (JSON-ready).

    Raises
    ------
    InputError
        Bad files or options (one line, naming the file or option).

    Examples
    --------
    >>> import os, tempfile
    >>> from rotflow import shapes
    >>> from rotflow.io import Shape, write_shape
    >>> tmp = tempfile.TemporaryDirectory()
    >>> a, b = os.path.join(tmp.name, "a.csv"), os.path.join(tmp.name, "b.csv")
    >>> e = shapes.ellipse(24)
    >>> _ = write_shape(a, Shape(e)), write_shape(b, Shape(shapes.bend(e, 0.4) + [3.0, 0.0]))
    >>> out = check(a, b)
    >>> sorted(out), out["rotational"]["collision_free"]
    (['rotational', 'straight'], True)
    >>> tmp.cleanup()
    """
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
    if is_medial(source, target):
        from ..medial.boundary import boundary_mesh
        from ..medial.flow import BoundaryFlow
        from ..medial.outputs import medial_flows

        _no_medial_repair(o)
        a, b = medial_pair(source, target)
        flows = medial_flows(a, b, tuple(methods))
        faces = boundary_mesh(a)[1]
        shots = {}
        nb = BoundaryFlow(flows[methods[0]]).positions(0.0).shape[0]
        for m in methods:
            rep = find_collisions(flows[m], progress=None if progress is None else (lambda t, m=m: progress(m, t)))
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
        rep = info.after if info is not None else find_collisions(
            flow, faces=a.faces, closed=a.closed, progress=None if progress is None else (lambda t, m=m: progress(m, t)))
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


def _in_space_of(a, source, k, path):
    """A key shape ``k`` in the space of the pair's source ``a`` (:func:`rotflow.io.space.common_space`)."""
    from ..io.space import common_space

    return common_space([(source, a), (path, k)])[1][1]


# -- writing ---------------------------------------------------------------------------------------

SERIES_FORMS = (".pvd", ".npz", ".gif", ".mp4", ".html", ".png")
PICTURE_FORMS = (".gif", ".mp4", ".html", ".png")


def _picture_budget(out, times, n, d, methods) -> None:
    values = len(times) * n * d * len(methods)
    if values > MAX_PICTURE_VALUES:
        raise InputError(f"{out}: {plural(len(times), 'time')} of {plural(n, 'vertex')} is too much for one {Path(out).suffix} "
                         f"(at most {plural(MAX_PICTURE_VALUES // (n * d * len(methods)), 'time')}); write a .pvd or .npz series")
    if Path(out).suffix.lower() in (".gif", ".mp4") and len(times) > MAX_ANIMATION_FRAMES:
        raise InputError(f"{out}: {len(times)} frames; an animation holds at most {MAX_ANIMATION_FRAMES}")


def _disk_budget(out, times, n, d, faces) -> None:
    """Refuse a series that cannot fit on its disk before writing any of it."""
    per = n * d * 8 + (0 if faces is None else faces.size * 8) + 4096
    if Path(out).suffix.lower() == ".npz":
        per = n * (d + d * d) * 8
    need = len(times) * per
    parent = Path(out).absolute().parent
    while not parent.exists() and parent != parent.parent:
        parent = parent.parent
    try:
        free = shutil.disk_usage(parent).free
    except OSError:
        return
    if need > free:
        raise InputError(f"{out}: needs about {need / 1e9:.2f} GB but {free / 1e9:.2f} GB are free on its disk")


def _title(source, target) -> str:
    return f"{Path(source).name} -> {Path(target).name}"


def _counted(frames, progress):
    """The frames, calling ``progress(1)`` as each is handed on (the animation's progress bar)."""
    for frame in frames:
        yield frame
        progress(1)


def _write_pictures(tmp: Path, suffix: str, paths: dict, times, shape, *, title: str, fps: float, out, marks=None,
                    progress=None) -> None:
    from ..plot import figures as plots
    from ..plot import viewer

    if suffix in (".gif", ".mp4"):
        frames = plots.animation_frames(paths, times, faces=shape.faces, closed=shape.closed, title=title)
        plots.write_animation(tmp, frames if progress is None else _counted(frames, progress), fps=fps)
    elif suffix == ".html":
        viewer.write_viewer(tmp, paths, times, faces=shape.faces, closed=shape.closed, title=title, marks=marks)
    else:
        if shape.faces is not None:
            fig = plots.figure_snapshots(paths, shape.faces, times, title=title)
        elif shape.dim == 2:
            fig = plots.figure_curves(paths, times, closed=shape.closed, title=title)
        else:
            raise InputError(f"{out}: pictures of 3D point sets are not drawn; write .html for the viewer")
        plots.save_figure(fig, tmp)


def _png_times(times, shape) -> np.ndarray:
    """The times a picture draws: five snapshots of a mesh, about fifty curves."""
    if shape.faces is not None:
        return times[np.unique(np.linspace(0, len(times) - 1, min(len(times), 5)).round().astype(int))]
    return times[:: max(1, len(times) // 50)]


def _check_fps(fps) -> float:
    fps = DEFAULTS["fps"] if fps is None else float(fps)  # None: not given (the default)
    if not (np.isfinite(fps) and 0.1 <= fps <= 240):
        raise InputError(f"--fps: expected 0.1 to 240 frames per second, got {fps}")
    return fps


#: The optional packages each output form needs (a file's format says its own: rotflow.io.formats), checked
#: before any work so that a minimal install (numpy and scipy) is told at once which extra to add.
_FORM_NEEDS = {".png": ("matplotlib",), ".gif": ("matplotlib", "imageio"), ".mp4": ("matplotlib", "imageio", "imageio_ffmpeg"),
               ".html": ("plotly",), ".pvd": ("pyvista",)}
#: What medial outputs need besides: the coarse boundary of a folder or .pvd is a .vtp, the smooth
#: boundary of pictures and the viewer is subdivided by trimesh.
_MEDIAL_NEEDS = {"": ("pyvista",), ".pvd": ("pyvista",), ".gif": ("trimesh",), ".mp4": ("trimesh",),
                 ".html": ("trimesh",), ".png": ("trimesh",)}


def require_for_output(out, suffix: str, fmt: str | None = None, medial: bool = False) -> None:
    """Raise ImportError naming the extra to install if writing ``out`` needs a missing package.

    Parameters
    ----------
    out : str or pathlib.Path
        The output, for the message.
    suffix : str
        Its form (``""`` for a folder, ``".pvd"``, ``".gif"``, ...) or its file format.
    fmt : str, optional
        A folder's file format (``".vtk"``, ...).
    medial : bool
        Whether the series is of medial models.

    Raises
    ------
    ImportError
        ``writing OUT needs the Python package 'pyvista', which is not installed: pip install 'rotflow[io]'``.

    Examples
    --------
    >>> require_for_output("series.npz", ".npz")  # numpy only: nothing to ask for
    """
    from .._optional import require
    from ..io.formats import require_writer

    needs = _FORM_NEEDS.get(suffix, ()) + (_MEDIAL_NEEDS.get(suffix, ()) if medial else ())
    for module in dict.fromkeys(needs):
        require(module, f"writing {out}")
    require_writer(out, suffix, fmt or "")


def _series_form(out: Path, method: str, n_times: int = 2) -> tuple[str, tuple]:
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
    elif suffix in SERIES_FORMS:
        pass
    elif suffix in suffixes("shape"):
        if n_times != 1:
            raise InputError(f"{out}: one {suffix} file cannot hold a time series; give one time (--times 0.5), a "
                             f"folder (OUT without a suffix, --format {suffix}), a .pvd series or an .npz")
    elif suffix:
        raise InputError(f"{out}: unknown output form '{suffix}' (a folder, or one of {', '.join(SERIES_FORMS)})")
    methods = ("rotational", "straight") if method == "both" else (method,)
    return suffix, methods


def interpolate(source, target, output, *, force: bool = False, progress=None, **options) -> dict:
    """Interpolate SOURCE to TARGET and write what OUTPUT's form asks for; returns what was written.

    Forms: a folder (one file per time, ``format`` or SOURCE's), ``.pvd``, ``.npz``, ``.gif``/``.mp4``,
    ``.html`` (viewer), ``.png``. Options are :data:`DEFAULTS`' keys. Nothing is read or computed
    for an output that may not be written (it exists without ``force``, is an input, ...).

    Parameters
    ----------
    source, target : str or path-like
        The two shape files (or medial model files).
    output : str or path-like
        What to write; its suffix chooses the form (none: a folder). Files are written
        atomically: a failed run leaves no half-written output.
    force : bool
        Replace an existing output.
    progress : callable, optional
        Called with 1 as each file of a series or each frame of an animation is written.

    Other Parameters
    ----------------
    **options
        The run's options, keys of ``DEFAULTS`` (the command line's option names with ``_``):
        ``steps`` (int, default 11) or ``times`` (comma-separated text or numbers), ``frames``,
        ``align``, ``keys``, ``axis_sign``, ``neighbours``, ``project_frames`` (as for
        :func:`build_flow`), ``open_curves`` (bool: curves are open), ``repair`` (bool: repair the
        rotational flow if its path collides), ``max_vertices``; and, for writing, ``method``,
        ``format``, ``fps`` and ``binary`` (True or False: binary or ASCII VTK, PLY and STL
        files; None: as SOURCE's, see :func:`check_encoding_option`).
        ``method`` is "rotational", "straight" or, for pictures and the viewer, "both"; a
        folder, ``.pvd`` or ``.npz`` holds one method's series (the first of "both").

    Returns
    -------
    dict
        ``output`` (str), ``times`` (count), ``vertices``, ``kind`` ("curve", "mesh", "points" or
        "medial"), and ``repair`` when a repair changed the flow.

    Raises
    ------
    InputError
        On bad options, an unknown output form, a single shape file asked to hold a series, a
        series too large for the pictures' budget or the disk, or the errors of
        :func:`compare`.
    rotflow.io.OutputError
        If the output exists (without ``force``), is an input, or cannot be written.
    rotflow.io.ShapeFileError
        If an input file cannot be read.
    TypeError
        On an unknown option.

    Examples
    --------
    >>> import os, tempfile
    >>> from rotflow import shapes
    >>> from rotflow.io import Shape, write_shape
    >>> tmp = tempfile.TemporaryDirectory()
    >>> source, target = os.path.join(tmp.name, "a.csv"), os.path.join(tmp.name, "b.csv")
    >>> curve = shapes.bladder(40)
    >>> _ = write_shape(source, Shape(curve))
    >>> _ = write_shape(target, Shape(shapes.similarity_2d(curve, angle=2.0, scale=1.5)))
    >>> info = interpolate(source, target, os.path.join(tmp.name, "series.npz"), steps=3)
    >>> info["times"], info["vertices"], info["kind"]
    (3, 40, 'curve')
    >>> _ = interpolate(source, target, os.path.join(tmp.name, "frames"), steps=3)  # one file per time
    >>> sorted(f for f in os.listdir(os.path.join(tmp.name, "frames")) if f.startswith("a_"))
    ['a_000.csv', 'a_001.csv', 'a_002.csv']
    >>> tmp.cleanup()
    """
    from ..io import atomic_paths, check_output

    o = _options(options)
    out = Path(output)
    times = time_grid(o["steps"], o["times"])
    fps = _check_fps(o["fps"])
    suffix, methods = _series_form(out, o["method"], len(times))
    check_encoding_option(out, o["binary"], source, target, o["format"])
    inputs = [source, target] + [parse_key(k)[0] for k in o["keys"] or ()]
    check_output(out, force=force, inputs=inputs, folder=not suffix)  # before any work; checked again when claimed
    if suffix == ".pvd":
        check_output(out.with_suffix(""), force=force, inputs=inputs, folder=True)
    medial = is_medial(source, target)
    if suffix or medial:  # a folder's own format is known once the inputs are (checked below)
        require_for_output(out, suffix, medial=medial)
    if medial:
        return _medial_interpolate(source, target, out, suffix, methods, times, o, fps=fps, force=force, inputs=inputs, progress=progress)
    from ..io.series import default_format, write_folder, write_npz_series, write_pvd

    a, b = load_pair(source, target, open_curves=o["open_curves"], max_vertices=o.get("max_vertices"))
    n, d = a.points.shape
    info = {"output": str(out), "times": len(times), "vertices": n, "kind": a.kind}
    if suffix in PICTURE_FORMS:
        if suffix != ".png":
            _picture_budget(out, times, n, d, methods)
        drawn = times if suffix != ".png" else _png_times(times, a)  # a picture draws a few times only
        flows = {m: pair_flow(a, b, source=source, target=target, method=m, opts=o) for m in methods}
        # the viewer evaluates the flows in the page (closed form): it is handed the flows themselves
        paths = flows if suffix == ".html" else {m: f.positions(drawn) for m, f in flows.items()}
        if "rotational" in flows and repair_note(flows["rotational"]) is not None:
            info["repair"] = repair_note(flows["rotational"])
        marks = None
        if suffix == ".html" and n > MAX_MARKED_VERTICES:
            from ..notes import note

            note(f"{out}: collisions are not marked on a shape of more than {MAX_MARKED_VERTICES} vertices "
                 f"(the exact search takes minutes there); rotflow check {source} {target} finds them")
        elif suffix == ".html":  # the viewer marks where each path first passes the shape through itself
            from ..collisions import find_collisions

            begin("checking the paths for collisions (the viewer marks them)", "checked the paths for collisions")
            marks = {}
            for m, f in flows.items():
                info_m = getattr(f, "repair_info", None)
                rep = info_m.after if info_m is not None else find_collisions(f, faces=a.faces, closed=a.closed)
                marks[m] = (rep.first_collision, np.array([c.point[:d] for c in rep.contacts]).reshape(-1, d))
        begin(f"writing {out}", f"wrote {out}")
        with atomic_paths(out, force=force, inputs=inputs) as (tmp,):
            _write_pictures(tmp, suffix, paths, drawn, a, title=_title(source, target), fps=fps, out=out, marks=marks,
                            progress=progress)
        return info
    fmt = None
    if suffix not in SERIES_FORMS and suffix:  # one time into one shape file
        from ..io import write_shape

        require_for_output(out, "", suffix)
        _note_correspondence(out, suffix)
        flow = pair_flow(a, b, source=source, target=target, method=methods[0], opts=o)
        if repair_note(flow) is not None:
            info["repair"] = repair_note(flow)
        begin(f"writing {out}", f"wrote {out}")
        write_shape(out, _shape_at(a, flow, float(times[0])), force=force, inputs=inputs, binary=o["binary"])
        return info
    if not suffix:
        from ..io import suffixes

        fmt = o["format"] or default_format(a)
        fmt = fmt if fmt.startswith(".") else "." + fmt
        if fmt.lower() in (".surf.gii", ".surf.gii.gz"):  # the name GIfTI frames get anyway
            fmt = fmt.lower()[len(".surf"):]
        if fmt not in suffixes("shape"):
            raise InputError(f"--format: unknown format '{fmt}' (known: {', '.join(suffixes('shape'))})")
        require_for_output(out, suffix, fmt)
        _note_correspondence(out, fmt)
    _disk_budget(out, times, n, d, a.faces)
    flow = pair_flow(a, b, source=source, target=target, method=methods[0], opts=o)
    if repair_note(flow) is not None:
        info["repair"] = repair_note(flow)
    begin(f"writing {out}", f"wrote {out}")
    if suffix == ".pvd":
        write_pvd(out, a, flow, times, force=force, inputs=inputs, progress=progress, target=b, binary=o["binary"])
    elif suffix == ".npz":
        write_npz_series(out, a, flow, times, force=force, inputs=inputs, progress=progress)
    else:
        write_folder(out, a, flow, times, fmt=fmt, force=force, inputs=inputs, progress=progress, target=b, binary=o["binary"])
    return info


def _note_correspondence(out, fmt: str) -> None:
    """A note when the output format cannot keep the vertex correspondence (STL: corners per triangle)."""
    if fmt == ".stl":
        from ..notes import note

        note(f"{out}: STL stores every triangle's corners separately, so the vertex correspondence is not "
             "kept in the files (rotflow reads them back without merging; other programs merge or reorder)")


def _shape_at(a, flow, t: float):
    """The shape ``a`` moved to the flow's positions and frames at ``t`` (what a series writes for
    one of its times: faces, closedness and file metadata kept, the source's other point data not,
    since it belongs to the source's points)."""
    return a.with_points(flow.positions(t), flow.frames(t))


def _medial_interpolate(source, target, out, suffix, methods, times, o, *, fps, force, inputs, progress) -> dict:
    from ..io import Shape, atomic_paths
    from ..io import suffixes
    from ..io.medial import medial_format
    from ..io.series import write_npz_series
    from ..medial.boundary import boundary_mesh
    from ..medial.flow import BoundaryFlow
    from ..medial.outputs import figure_medial, medial_flows, smooth_paths, write_medial_pvd, write_medial_series

    _no_medial_repair(o)
    a, b = medial_pair(source, target)
    title = f"{Path(source).parent.name}/{Path(source).name} -> {Path(target).parent.name}/{Path(target).name}"
    flows = medial_flows(a, b, methods)
    main_flow = flows[methods[0]]
    info = {"output": str(out), "times": len(times), "vertices": len(a.hubs), "kind": "medial"}
    try:
        if suffix and suffix not in SERIES_FORMS:  # one time into one model file
            if suffix not in suffixes("medial"):
                raise InputError(f"{out}: medial models are written as {', '.join(suffixes('medial'))} files, not {suffix} "
                                 f"(their implied boundary: a .pvd series)")
            from ..io.medial import save_medial

            save_medial(out, main_flow.model(float(times[0])), suffix, force=force, inputs=inputs)
            return info
        if suffix == ".html":  # the viewer: the smooth boundary sampled at the times, the spokes in closed form
            from ..plot import viewer

            _picture_budget(out, times, 16 * len(a.hubs), 3, methods)
            paths, faces = smooth_paths(flows, times)
            with atomic_paths(out, force=force, inputs=inputs) as (tmp,):
                viewer.write_viewer(tmp, paths, times, faces=faces, title=title, spokes=flows)
            return info
        if suffix in (".gif", ".mp4"):
            _picture_budget(out, times, 16 * len(a.hubs), 3, methods)
            paths, faces = smooth_paths(flows, times)
            with atomic_paths(out, force=force, inputs=inputs) as (tmp,):
                _write_pictures(tmp, suffix, paths, times, Shape(paths[methods[0]][0], faces), title=title, fps=fps, out=out,
                                progress=progress)
            return info
        if suffix == ".png":
            from ..plot import figures as plots

            pick = np.unique(np.linspace(0, len(times) - 1, min(len(times), 5)).round().astype(int))
            with atomic_paths(out, force=force, inputs=inputs) as (tmp,):
                plots.save_figure(figure_medial(main_flow, times[pick], title=title), tmp)
            return info
        boundary = BoundaryFlow(main_flow)
        shape = Shape(boundary.positions(0.0), boundary_mesh(a)[1])
        _disk_budget(out, times, len(shape.points) * 4, 3, shape.faces)
        if suffix == ".pvd":  # per time the boundary (part 0) and the spokes (part 1)
            write_medial_pvd(out, main_flow, times, force=force, inputs=inputs, progress=progress)
        elif suffix == ".npz":
            write_npz_series(out, shape, boundary, times, force=force, inputs=inputs, progress=progress)
        else:
            fmt = o["format"] or medial_format(source)
            fmt = fmt if fmt.startswith(".") else "." + fmt
            if fmt not in suffixes("medial"):
                raise InputError(f"--format: medial models are written as {', '.join(suffixes('medial'))}, not '{fmt}'")
            require_for_output(out, "", fmt, medial=True)
            stem = Path(source).name.split(".")[0]
            with atomic_paths(out, force=force, inputs=inputs) as (tmp,):
                write_medial_series(tmp, main_flow, times, fmt=fmt, stem=stem, progress=progress)
        return info
    except ValueError as exc:
        from ..io import OutputError, ShapeFileError

        if isinstance(exc, (InputError, ShapeFileError, OutputError)):
            raise
        raise InputError(f"{source} -> {target}: {exc}") from exc


def check_encoding_option(out, binary, source, target, fmt=None) -> None:
    """Refuse ``binary`` (``--ascii``/``--binary``) where the output has one encoding; note a lossy choice.

    The option applies to a ``.pvd`` (its ``.vtp`` files), a ``.vtk``, ``.vtp``, ``.ply`` or
    ``.stl`` file, and a folder of those (``fmt``, else SOURCE's format) of shapes that are not
    medial models. Chosen explicitly, binary ``.stl`` (float32, about 7 significant digits) is
    noted (:class:`rotflow.notes.Note`), and so is ASCII legacy ``.vtk`` where VTK's writer keeps
    11 digits (:func:`rotflow.io.vtk.legacy_ascii_digits`): the other choices keep every bit.

    Parameters
    ----------
    out : str or pathlib.Path
        The output.
    binary : bool or None
        True for binary, False for ASCII, None for the default (SOURCE's encoding).
    source, target : str or pathlib.Path
        The inputs (their format is a folder's default, and medial models take no encoding).
    fmt : str, optional
        A folder's ``--format``.

    Raises
    ------
    InputError
        When ``binary`` is given for an output that does not use it.

    Examples
    --------
    >>> check_encoding_option("frames", True, "a.vtk", "b.vtk")  # a folder of .vtk files: binary
    >>> check_encoding_option("series.npz", False, "a.vtk", "b.vtk")
    Traceback (most recent call last):
        ...
    rotflow.cli.pair.InputError: --ascii: chooses the encoding of .ply, .stl, .vtk, .vtp files (and a .pvd's); series.npz is a .npz output
    """
    if binary is None:
        return
    from ..io import format_of, suffixes

    option = "--binary" if binary else "--ascii"
    form = format_of(out)
    written = form
    if not form and not is_medial(source, target):
        written = (fmt if fmt is None or str(fmt).startswith(".") else "." + str(fmt)) or format_of(source) or ".vtp"
    elif form == ".pvd":
        written = ".vtp"
    medial = is_medial(source, target)  # medial outputs have one encoding each (a .pvd's .vtp binary)
    if written not in suffixes("shape", encoded=True) or medial:
        what = ("a folder of medial models" if not form else f"a {form} output of medial models") if medial else (
            f"a folder of {written} files" if not form else f"a {form} output")
        raise InputError(f"{option}: chooses the encoding of {', '.join(suffixes('shape', encoded=True))} files (and a .pvd's); {out} is {what}")
    from ..notes import note

    from ..io.vtk import legacy_ascii_digits

    if written == ".vtk" and not binary and legacy_ascii_digits() < 17:
        note(f"{out}: this VTK's legacy ASCII writer keeps 11 significant digits of a double (about 1e-11 relative); "
             "--binary (or .vtp) keeps every bit")
    elif written == ".stl" and binary:
        note(f"{out}: binary STL stores float32 coordinates (about 7 significant digits); ASCII STL keeps every digit")
