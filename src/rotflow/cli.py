"""The ``rotflow`` command line.

``main(argv=None) -> int`` is the console script's entry point and is called directly by the tests.
Exit codes: 0 success, 2 bad input (one line on stderr naming the file and the problem; nothing
written).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from . import __version__

__all__ = ["main", "InputError"]

EXIT_BAD_INPUT = 2


class InputError(ValueError):
    """A problem with the user's input, reported as one line and exit code 2."""


# -- shared helpers --------------------------------------------------------------------------------

def _progress(total: int, desc: str, quiet: bool):
    """A tqdm bar on a terminal (off with --quiet or when stderr is not a terminal), else a no-op."""
    if quiet or not sys.stderr.isatty():
        return None
    try:
        from tqdm import tqdm
    except ImportError:
        return None
    return tqdm(total=total, desc=desc, unit="frame", leave=False)


def _times(args) -> np.ndarray:
    if args.times:
        try:
            t = np.array([float(x) for x in args.times.split(",") if x.strip()], dtype=np.float64)
        except ValueError as exc:
            raise InputError(f"--times: expected comma-separated numbers, got {args.times!r}") from exc
        if t.size == 0 or not np.all(np.isfinite(t)):
            raise InputError(f"--times: expected finite numbers, got {args.times!r}")
        return t
    if args.steps < 2:
        raise InputError(f"--steps: expected at least 2, got {args.steps}")
    return np.linspace(0.0, 1.0, args.steps)


def _load_pair(args):
    from .io import read_shape

    closed = False if getattr(args, "open", False) else None
    a = read_shape(args.source, closed=closed)
    b = read_shape(args.target, closed=closed)
    _check_pair(args.source, a, args.target, b)
    return a, b


def _check_pair(name_a, a, name_b, b) -> None:
    if a.dim != b.dim:
        raise InputError(f"{name_b}: has {b.dim}D points but {name_a} has {a.dim}D points")
    if len(a.points) != len(b.points):
        raise InputError(
            f"{name_b}: has {len(b.points)} vertices but {name_a} has {len(a.points)}; the shapes must correspond vertex by vertex"
        )
    if (a.faces is None) != (b.faces is None):
        which, other = (name_a, name_b) if a.faces is None else (name_b, name_a)
        raise InputError(f"{which}: has no faces but {other} is a mesh")
    if a.faces is not None:
        if a.faces.shape != b.faces.shape:
            raise InputError(f"{name_b}: has {len(b.faces)} triangles but {name_a} has {len(a.faces)}; the shapes must share their faces")
        diff = np.any(a.faces != b.faces, axis=1)
        if diff.any():
            i = int(np.argmax(diff))
            raise InputError(
                f"{name_b}: faces differ from {name_a}'s, first at triangle {i} ({b.faces[i].tolist()} vs {a.faces[i].tolist()}); the shapes must share their faces"
            )


def _keys(args, a):
    from .io import read_shape

    keys = []
    for spec in args.key or []:
        path, sep, t = spec.rpartition("@")
        if not sep or not path:
            raise InputError(f"--key: expected SHAPE@T (for example ellipse.csv@0.5), got {spec!r}")
        try:
            tk = float(t)
        except ValueError as exc:
            raise InputError(f"--key {spec}: the time {t!r} is not a number") from exc
        if not 0.0 < tk < 1.0:
            raise InputError(f"--key {spec}: key times must lie strictly between 0 and 1")
        k = read_shape(path, closed=a.closed if a.kind == "curve" else None)
        _check_pair(args.source, a, path, k)
        keys.append((k.points, tk))
    keys.sort(key=lambda kt: kt[1])
    return keys


def _build(args, a, b, method: str):
    from .interpolate import flow_between

    frames0 = frames1 = None
    frames = args.frames
    if frames in ("auto", "data"):
        f0, f1 = a.frames(), b.frames()
        if f0 is not None and f1 is not None:
            frames0, frames1 = f0, f1
        elif frames == "data":
            missing = args.source if f0 is None else args.target
            raise InputError(f"{missing}: --frames data needs a point-data array 'frames' ({a.dim * a.dim} values per vertex)")
        frames = "auto"
    try:
        return flow_between(
            a.points, b.points, frames0=frames0, frames1=frames1, faces=a.faces, closed=a.closed,
            frames=frames, method=method, align=args.align, keys=_keys(args, a), axis_sign=args.axis_sign,
            k=args.neighbours, project=args.project_frames,
        )
    except ValueError as exc:
        if isinstance(exc, InputError):
            raise
        raise InputError(f"{args.source} -> {args.target}: {exc}") from exc


def _paths(args, a, b, times, methods=("rotational", "straight")):
    return {m: _build(args, a, b, m).positions(times) for m in methods}


# -- outputs ---------------------------------------------------------------------------------------

SERIES_FORMS = (".pvd", ".npz", ".gif", ".mp4", ".html", ".png")


def _write_pictures(out: Path, paths: dict, times, a, *, title: str, fps: float, tmp: Path) -> None:
    from . import plots, viewer

    suffix = out.suffix.lower()
    if suffix in (".gif", ".mp4"):
        plots.write_animation(tmp, plots.animation_frames(paths, times, faces=a.faces, closed=a.closed, title=title), fps=fps)
    elif suffix == ".html":
        viewer.write_viewer(tmp, paths, times, faces=a.faces, closed=a.closed, title=title)
    elif suffix == ".png":
        pick = np.unique(np.linspace(0, len(times) - 1, min(len(times), 5)).round().astype(int))
        sub = {k: v[pick] for k, v in paths.items()}
        if a.faces is not None:
            fig = plots.figure_snapshots(sub, a.faces, times[pick], title=title)
        elif a.dim == 2:
            fig = plots.figure_curves(paths, times, closed=a.closed, title=title)
        else:
            raise InputError(f"{out}: pictures of 3D point sets are not drawn; write .html for the viewer")
        plots.save_figure(fig, tmp)


def write_output(out, args, a, b, times) -> Path:
    """Write what OUT's form asks for (folder, .pvd, .npz, .gif/.mp4, .html, .png)."""
    from .io import CURVE_FORMATS, MESH_FORMATS, atomic_paths, format_of
    from .io.series import default_format, write_folder, write_npz_series, write_pvd

    out = Path(out)
    inputs = [args.source, args.target] + [k.rpartition("@")[0] for k in args.key or []]
    suffix = format_of(out)
    title = f"{Path(args.source).name} -> {Path(args.target).name}"
    if suffix in (".gif", ".mp4", ".html", ".png"):
        methods = ("rotational", "straight") if args.method == "both" else (args.method,)
        paths = _paths(args, a, b, times, methods)
        with atomic_paths(out, force=args.force, inputs=inputs) as (tmp,):
            _write_pictures(out, paths, times, a, title=title, fps=args.fps, tmp=tmp)
        return out
    method = "rotational" if args.method == "both" else args.method
    flow = _build(args, a, b, method)
    bar = _progress(len(times), out.name, args.quiet)
    update = bar.update if bar is not None else None
    try:
        if suffix == ".pvd":
            return write_pvd(out, a, flow, times, force=args.force, inputs=inputs, progress=update)
        if suffix == ".npz":
            return write_npz_series(out, a, flow, times, force=args.force, inputs=inputs, progress=update)
        if suffix in MESH_FORMATS + CURVE_FORMATS:
            raise InputError(
                f"{out}: one {suffix} file cannot hold a time series; give a folder (OUT without a suffix, --format {suffix}), "
                "a .pvd series or an .npz"
            )
        if suffix:
            raise InputError(f"{out}: unknown output form '{suffix}' (a folder, or one of {', '.join(SERIES_FORMS)})")
        fmt = args.format or default_format(a)
        fmt = fmt if fmt.startswith(".") else "." + fmt
        if fmt not in MESH_FORMATS + CURVE_FORMATS:
            raise InputError(f"--format: unknown format '{fmt}' (known: {', '.join(MESH_FORMATS + CURVE_FORMATS)})")
        return write_folder(out, a, flow, times, fmt=fmt, force=args.force, inputs=inputs, progress=update)
    finally:
        if bar is not None:
            bar.close()


# -- commands --------------------------------------------------------------------------------------

def format_table(results: dict) -> str:
    """A plain-text table: one line per (example or pair, method)."""
    head = f"{'shapes':18s} {'method':11s} {'max FA':>8s} {'FA excess':>9s} {'size dev':>8s} {'folds':>6s} {'closest':>8s}"
    lines = [head, "-" * len(head)]
    for name, rows in results.items():
        for method, r in rows.items():
            lines.append(
                f"{name[:18]:18s} {method:11s} {r['max_fa']:8.4f} {r['fa_excess']:9.4f} {r['size_dev']:8.4f} "
                f"{r['folds']:6d} {r['closest']:8.3f}"
            )
    return "\n".join(lines)


LEGEND = (
    "max FA: max over t of the fractional anisotropy of S[0] -> S[t] (0 = shape kept); FA excess: how far an\n"
    "interior shape exceeds the target's FA; size dev: area/volume off its linear trend; folds: elements\n"
    "that flip or collapse; closest: nearest vertex pair along the way relative to the ends (< 1: they approach)"
)


def _compare(flow_of, times, faces, closed) -> dict:
    from .metrics import summarize

    return {m: summarize(flow_of(m), times, faces=faces, closed=closed) for m in ("rotational", "straight")}


def _medial_pair(args):
    from .io.medial import read_medial

    a, b = read_medial(args.source), read_medial(args.target)
    diff = a.same_structure(b)
    if diff is not None:
        raise InputError(f"{args.target}: does not correspond to {args.source}: {diff}")
    return a, b


def _is_medial(args) -> bool:
    from .io.medial import is_medial_path

    return is_medial_path(args.source) or is_medial_path(args.target)


def _medial_compare(args, times) -> dict:
    from .medial.boundary import boundary_mesh
    from .medial.flow import BoundaryFlow
    from .medial.outputs import medial_flows

    a, b = _medial_pair(args)
    flows = medial_flows(a, b)
    _, faces = boundary_mesh(a)
    return _compare(lambda m: BoundaryFlow(flows[m]), times, faces, True)


def _medial_interpolate(args, times) -> Path:
    from .io import atomic_paths, format_of
    from .io.medial import MEDIAL_FORMATS, medial_format
    from .io.series import write_npz_series, write_pvd
    from .medial.flow import BoundaryFlow
    from .medial.outputs import figure_medial, medial_flows, smooth_paths, write_medial_series
    from .io import Shape

    a, b = _medial_pair(args)
    out = Path(args.output)
    inputs = [args.source, args.target]
    suffix = format_of(out)
    title = f"{Path(args.source).parent.name}/{Path(args.source).name} -> {Path(args.target).parent.name}/{Path(args.target).name}"
    methods = ("rotational", "straight") if args.method == "both" else (args.method,)
    flows = medial_flows(a, b, methods)
    main_flow = flows[methods[0]]
    try:
        if suffix in (".gif", ".mp4", ".html"):
            paths, faces = smooth_paths(flows, times)
            shape = Shape(paths[methods[0]][0], faces)
            with atomic_paths(out, force=args.force, inputs=inputs) as (tmp,):
                _write_pictures(out, paths, times, shape, title=title, fps=args.fps, tmp=tmp)
            return out
        if suffix == ".png":
            from . import plots

            pick = np.unique(np.linspace(0, len(times) - 1, min(len(times), 5)).round().astype(int))
            with atomic_paths(out, force=args.force, inputs=inputs) as (tmp,):
                plots.save_figure(figure_medial(main_flow, times[pick], title=title), tmp)
            return out
        boundary = BoundaryFlow(main_flow)
        from .medial.boundary import boundary_mesh

        shape = Shape(boundary.positions(0.0), boundary_mesh(a)[1])
        if suffix == ".pvd":
            return write_pvd(out, shape, boundary, times, force=args.force, inputs=inputs)
        if suffix == ".npz":
            return write_npz_series(out, shape, boundary, times, force=args.force, inputs=inputs)
        if suffix:
            raise InputError(f"{out}: unknown output form '{suffix}' for medial models (a folder, or one of {', '.join(SERIES_FORMS)})")
        fmt = args.format or medial_format(args.source)
        fmt = fmt if fmt.startswith(".") else "." + fmt
        if fmt not in MEDIAL_FORMATS:
            raise InputError(f"--format: medial models are written as {', '.join(MEDIAL_FORMATS)}, not '{fmt}'")
        stem = Path(args.source).name.split(".")[0]
        with atomic_paths(out, force=args.force, inputs=inputs) as (tmp,):
            write_medial_series(tmp, main_flow, times, fmt=fmt, stem=stem)
        return out
    except ValueError as exc:
        if isinstance(exc, (InputError,)) or type(exc).__name__ in ("ShapeFileError", "OutputError"):
            raise
        raise InputError(f"{args.source} -> {args.target}: {exc}") from exc


def cmd_compare(args) -> int:
    if _is_medial(args):
        rows = _medial_compare(args, _times(args))
        if args.json:
            print(json.dumps({"source": str(args.source), "target": str(args.target), "metrics": rows}, indent=2))
        elif not args.quiet:
            print(format_table({Path(args.source).stem + " (boundary)": rows}))
            print(LEGEND)
        return 0
    a, b = _load_pair(args)
    times = _times(args)
    rows = _compare(lambda m: _build(args, a, b, m), times, a.faces, a.closed)
    if args.json:
        print(json.dumps({"source": str(args.source), "target": str(args.target), "times": len(times), "metrics": rows}, indent=2))
    elif not args.quiet:
        print(format_table({Path(args.source).stem: rows}))
        print(LEGEND)
    return 0


def cmd_interpolate(args) -> int:
    times = _times(args)
    if _is_medial(args):
        out = _medial_interpolate(args, times)
        if not args.quiet:
            print(f"wrote {out} ({len(times)} times, medial models)")
        return 0
    a, b = _load_pair(args)
    out = write_output(args.output, args, a, b, times)
    if not args.quiet:
        print(f"wrote {out} ({len(times)} times, {len(a.points)} vertices)")
    return 0


def cmd_view(args) -> int:
    if Path(args.output).suffix.lower() != ".html":
        raise InputError(f"{args.output}: the viewer is written as an .html page")
    args.method = "both"
    return cmd_interpolate(args)


def _demo_mrep(tmp: Path, times, results: dict) -> None:
    """The m-rep example (Fig. 7-like): an ellipsoid m-rep and a bent, twisted, shrunken copy."""
    from . import plots, viewer
    from .medial import bend_model, ellipsoid_model, twist_model
    from .medial.boundary import boundary_mesh
    from .medial.flow import BoundaryFlow
    from .medial.outputs import figure_medial, medial_flows, smooth_paths
    from .so3 import matrix_from_axis_angle

    a = ellipsoid_model(5, 9)
    b = twist_model(bend_model(a, 0.35), 0.25).transformed(matrix_from_axis_angle([0, 0, 1], 0.6), [0.5, 0.8, 0.3], 0.85)
    flows = medial_flows(a, b)
    title = "an ellipsoid m-rep and a bent, twisted, smaller copy"
    plots.save_figure(figure_medial(flows["rotational"], np.linspace(0, 1, 5), title=title), tmp / "mrep.png")
    sub = times[::2]
    paths, faces = smooth_paths(flows, sub)
    plots.write_animation(tmp / "mrep.gif", plots.animation_frames(paths, sub, faces=faces, title=title))
    viewer.write_viewer(tmp / "mrep.html", paths, sub, faces=faces, title=title)
    _, coarse = boundary_mesh(a)
    results["mrep-boundary"] = _compare(lambda m: BoundaryFlow(flows[m]), times, coarse, True)


def cmd_demo(args) -> int:
    from . import plots, viewer
    from .examples import example_pairs
    from .interpolate import flow_between
    from .io import atomic_paths

    out = Path(args.output)
    pairs = example_pairs()
    times = np.linspace(0.0, 1.0, 41)
    snap = np.linspace(0.0, 1.0, 5)
    results = {}
    bar = _progress(len(pairs) + 1, "demo", args.quiet)
    with atomic_paths(out, force=args.force) as (tmp,):
        tmp.mkdir()
        for pair in pairs:
            faces = pair.faces
            flows = {m: flow_between(pair.points0, pair.points1, faces=faces, method=m) for m in ("rotational", "straight")}
            paths = {m: f.positions(times) for m, f in flows.items()}
            if faces is None:
                fig = plots.figure_curves({m: f.positions(times[::5]) for m, f in flows.items()}, times[::5], title=pair.description)
                plots.save_figure(fig, tmp / f"{pair.name}.png")
                rf = flows["rotational"]
                fig = plots.figure_centres(pair.points0, pair.points1, rf.centers, rf.positions(0.5), title="centres of rotation")
                plots.save_figure(fig, tmp / f"{pair.name}-centres.png")
            else:
                fig = plots.figure_snapshots({m: f.positions(snap) for m, f in flows.items()}, faces, snap, title=pair.description)
                plots.save_figure(fig, tmp / f"{pair.name}.png")
            sub = slice(None, None, 2)
            plots.write_animation(tmp / f"{pair.name}.gif",
                                  plots.animation_frames({m: p[sub] for m, p in paths.items()}, times[sub], faces=faces, title=pair.description))
            viewer.write_viewer(tmp / f"{pair.name}.html", {m: p[sub] for m, p in paths.items()}, times[sub], faces=faces, title=pair.description)
            results[pair.name] = _compare(flows.__getitem__, times, faces, True)
            if bar is not None:
                bar.update(1)
        _demo_mrep(tmp, times, results)
        (tmp / "summary.json").write_text(json.dumps(results, indent=2))
    if bar is not None:
        bar.close()
    if not args.quiet:
        print(f"rotational flow vs straight line on built-in shapes ({len(times)} times in [0, 1])")
        print(format_table(results))
        print(LEGEND)
        print(f"pictures, animations and viewer pages in {out}/")
    return 0


def cmd_batch(args) -> int:
    from .batch import read_manifest, run_batch, write_summary

    try:
        rows = read_manifest(args.manifest)
    except ValueError as exc:
        raise InputError(str(exc)) from exc
    summary = Path(args.summary) if args.summary else Path(args.manifest).with_name(Path(args.manifest).stem + "-summary.csv")
    if summary.exists() and summary.resolve() == Path(args.manifest).resolve():
        raise InputError(f"{summary}: refusing to write the summary over the manifest")
    results = run_batch(rows, workers=args.workers, scheduler=args.scheduler, force=args.force,
                        progress=not args.quiet and sys.stderr.isatty())
    write_summary(summary, results)
    failed = [r for r in results if r["status"] == "failed"]
    if not args.quiet:
        done = sum(r["status"] == "ok" for r in results)
        skipped = sum(r["status"].startswith("skipped") for r in results)
        print(f"{done} done, {skipped} skipped (complete), {len(failed)} failed; summary in {summary}")
        for r in failed:
            print(f"  failed: {r['source']} -> {r['target']}: {r['error']}")
    return 1 if failed else 0


def cmd_reproduce(args) -> int:
    from .experiments.report import reproduce
    from .io import atomic_paths

    out = Path(args.output)
    bar = _progress(6, "reproduce", args.quiet)
    with atomic_paths(out, force=args.force) as (tmp,):
        tmp.mkdir()
        claims = reproduce(tmp, progress=bar.update if bar is not None else None)
    if bar is not None:
        bar.close()
    if not args.quiet:
        for c in claims:
            print(f"{'holds        ' if c['holds'] else 'DOES NOT HOLD'}  {c['claim']}  [{c['measured']}]")
        print(f"figures, numbers (CSV) and report.md in {out}/")
    return 0


# -- parser ----------------------------------------------------------------------------------------

def _pair_options(p: argparse.ArgumentParser, *, outputs: bool) -> None:
    p.add_argument("source", metavar="SOURCE", help="S[0]: a mesh (.vtk .vtp .ply .obj .off .stl .gii .gii.gz), a curve/point set "
                   "(.csv .txt .npy .npz), or a medial model (s-rep header.xml, .srep.json, Pablo .m3d)")
    p.add_argument("target", metavar="TARGET", help="S[1], in vertex correspondence with SOURCE (same count, same faces)")
    g = p.add_argument_group("times")
    g.add_argument("--steps", type=int, default=11, metavar="N", help="N evenly spaced times in [0, 1] (default 11)")
    g.add_argument("--times", metavar="T,T,...", help="explicit times, e.g. 0,0.25,0.5,1 (values outside [0, 1] extrapolate)")
    g = p.add_argument_group("the flow")
    g.add_argument("--frames", choices=("auto", "neighbourhood", "normals", "data"), default="auto",
                   help="per-vertex rotations: best-fit rotation of each neighbourhood (neighbourhood), the shapes' own "
                        "normal/tangent frames (normals), or the files' point-data array 'frames' (data). auto: data if "
                        "both files carry frames, else neighbourhood (default)")
    g.add_argument("--align", choices=("none", "translate", "rigid", "similarity"), default="none",
                   help="prealign TARGET onto SOURCE, run the flow, put the global motion back (default none)")
    g.add_argument("--key", action="append", metavar="SHAPE@T", help="a key shape the flow passes through at time T (repeatable)")
    g.add_argument("--axis-sign", choices=("consistent", "canonical"), default="consistent",
                   help="turning direction near a half turn: make neighbours agree (default) or the per-vertex canonical choice")
    g.add_argument("--neighbours", type=int, default=8, metavar="K", help="neighbours per point for 3D point sets (default 8)")
    g.add_argument("--project-frames", action="store_true", help="project given frames onto rotations instead of refusing non-orthonormal ones")
    g.add_argument("--open", action="store_true", help="curves are open (default closed)")
    if outputs:
        g = p.add_argument_group("output")
        g.add_argument("-o", "--output", required=True, metavar="OUT",
                       help="a folder (one file per time), OUT.pvd (ParaView series), OUT.npz (positions, frames, times), "
                            "OUT.gif / OUT.mp4 (animation), OUT.html (viewer page) or OUT.png (snapshots)")
        g.add_argument("--format", metavar="EXT", help="file format inside an output folder (default: SOURCE's)")
        g.add_argument("--fps", type=float, default=12.0, help="frames per second of animations (default 12)")
        g.add_argument("--force", action="store_true", help="replace OUT if it exists (inputs are never overwritten)")
    p.add_argument("-q", "--quiet", action="store_true", help="print nothing but errors; no progress bars")


def _folder_options(p: argparse.ArgumentParser, default: str, func) -> None:
    """-o DIR, --force, --quiet: the options of the commands that write one output folder."""
    p.add_argument("-o", "--output", default=default, metavar="DIR", help=f"output folder (default {default})")
    p.add_argument("--force", action="store_true", help="replace DIR if it exists")
    p.add_argument("-q", "--quiet", action="store_true", help="print nothing but errors; no progress bars")
    p.set_defaults(func=func)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="rotflow",
        description="Interpolate between corresponding shapes along rotational flows (arcs in 2D, helices in 3D), "
        "with the straight line as the baseline.",
        epilog="Exit codes: 0 success, 2 bad input. Conventions: frames are columns, right-handed; angles in radians.",
    )
    parser.add_argument("--version", action="version", version=f"rotflow {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")

    demo = sub.add_parser("demo", help="the main job on built-in shapes: pictures, animations, viewer pages and a comparison table",
                          description="Run rotational flows and straight lines on built-in shapes (similar 2D contours, bent "
                          "ellipses, a congruent 3D pair turned by 160 degrees, bent surfaces); write a figure, an animation "
                          "and a viewer page for each into DIR and print a table of shape metrics.")
    _folder_options(demo, "rotflow-demo", cmd_demo)

    rep = sub.add_parser("reproduce", help="remake the paper's figures and check its claims by numbers",
                         description="Regenerate Figs. 1, 2, 4, 5, 6 and 7 of the paper from shapes built in code; write "
                         "the PNGs, the plotted numbers as CSV and report.md (each claim, the measured numbers, holds or not).")
    _folder_options(rep, "rotflow-paper", cmd_reproduce)

    batch = sub.add_parser("batch", help="run many pairs from a CSV manifest on dask.distributed",
                           description="Run one interpolation per manifest row (columns source, target, output and optional "
                           "options) on a local dask cluster or an existing scheduler; failures are recorded without stopping "
                           "the others, complete outputs are skipped on a rerun, and a summary CSV gives each pair's metrics "
                           "for both methods. Exit code 1 if any pair failed.")
    batch.add_argument("manifest", metavar="MANIFEST.csv")
    batch.add_argument("--workers", type=int, default=2, help="worker processes of the local cluster (default 2)")
    batch.add_argument("--scheduler", metavar="ADDRESS", help="use an existing dask scheduler, e.g. tcp://host:8786")
    batch.add_argument("--summary", metavar="CSV", help="summary file (default MANIFEST-summary.csv beside the manifest)")
    batch.add_argument("--force", action="store_true", help="recompute and replace complete outputs")
    batch.add_argument("-q", "--quiet", action="store_true", help="print nothing but errors; no progress bar")
    batch.set_defaults(func=cmd_batch)

    interp = sub.add_parser("interpolate", help="write the in-between shapes (files, ParaView series, npz, animation, viewer, picture)",
                            description="Interpolate from SOURCE to TARGET and write the shapes at the requested times, in the "
                            "form OUT asks for.")
    _pair_options(interp, outputs=True)
    interp.add_argument("--method", choices=("rotational", "straight", "both"), default="rotational",
                        help="the rotational flow (default), the straight line, or both side by side (pictures and viewer)")
    interp.set_defaults(func=cmd_interpolate)

    comp = sub.add_parser("compare", help="shape metrics of the rotational flow against the straight line",
                          description="Print max FA, FA excess, area/volume deviation, folds and closest vertex approach for "
                          "both methods.")
    _pair_options(comp, outputs=False)
    comp.add_argument("--json", action="store_true", help="print JSON instead of a table")
    comp.set_defaults(func=cmd_compare)

    view = sub.add_parser("view", help="write the browser viewer page alone",
                          description="Write a self-contained HTML page (works offline) with a time slider, play/pause, "
                          "the source and target ghosted, and both methods side by side.")
    _pair_options(view, outputs=True)
    view.set_defaults(func=cmd_view)
    return parser


def main(argv=None) -> int:
    """Run the command line; returns the exit code (0 success, 2 bad input)."""
    from .io import OutputError, ShapeFileError

    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "command", None):
        parser.print_help()
        return 0
    try:
        return args.func(args)
    except (InputError, ShapeFileError, OutputError) as exc:
        print(f"rotflow: error: {exc}", file=sys.stderr)
    except ImportError as exc:
        print(f"rotflow: error: {exc}", file=sys.stderr)
    except OSError as exc:
        print(f"rotflow: error: {exc.filename or ''}: {exc.strerror or exc}", file=sys.stderr)
    return EXIT_BAD_INPUT


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
