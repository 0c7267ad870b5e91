"""The ``rotflow`` command line: it parses arguments, calls :mod:`rotflow.cli.pair`, and prints.

``main(argv=None) -> int`` is the console script's entry point and is called directly by the tests.
Exit codes: 0 success, 1 a collision found by ``check``, a batch pair failed (or an internal
error), 2 bad input (one line on
stderr naming the file and the problem; nothing written), 130 interrupted (Ctrl-C), 143 terminated
(SIGTERM). Third-party warnings and log lines never reach the terminal; stdout holds only results.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import sys
import warnings
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from . import pair as pipeline
from .._process import Terminated, quiet_process, terminate_on_signals
from ..limits import MAX_THREADS, MAX_VERTICES, VERTICES_ENV
from .progress import displayed
from ..notes import plural
from .pair import InputError

__all__ = ["main", "InputError", "quiet_process", "terminate_on_signals", "Terminated"]

EXIT_BAD_INPUT = 2
EXIT_INTERRUPTED = 130
EXIT_TERMINATED = 143


@contextmanager
def _quiet_warnings():
    """Third-party warnings off the terminal; rotflow's own notes (:mod:`rotflow.notes`) collected
    into the yielded list, for :func:`main` to print once the command has succeeded (a failed run
    says one line: its error)."""
    from ..notes import Note

    notes: list[str] = []

    def show(message, category, *rest, **kw):
        if issubclass(category, Note) and str(message) not in notes:
            notes.append(str(message))

    with warnings.catch_warnings(), np.errstate(all="ignore"):
        warnings.simplefilter("ignore")
        warnings.simplefilter("always", Note)
        warnings.showwarning = show
        yield notes


class _Parser(argparse.ArgumentParser):
    """Usage errors as one line on stderr, exit 2 (argparse prints the whole usage otherwise)."""

    def parse_known_args(self, args=None, namespace=None):
        self._argv = list(sys.argv[1:] if args is None else args)
        return super().parse_known_args(args, namespace)

    def error(self, message):
        hint = ""
        if "required" in message and "--times" in getattr(self, "_argv", ()):
            hint = ("; --times takes all the words after it: put it after the files, or write the times with "
                    "commas (--times 0,0.5,1)")
        self.exit(EXIT_BAD_INPUT, f"rotflow: error: {message}{hint} (see {self.prog} --help)\n")


# -- shared helpers --------------------------------------------------------------------------------

def _on_terminal() -> bool:
    return sys.stderr is not None and sys.stderr.isatty()


def _progress(total: int, desc: str, quiet: bool, unit: str = "frame"):
    """A tqdm bar on a terminal (off with --quiet or when stderr is not a terminal), else a no-op."""
    if quiet or not _on_terminal():
        return None
    try:
        from tqdm import tqdm
    except ImportError:
        return None
    return tqdm(total=total, desc=desc, unit=unit, leave=False)


def _pair_kwargs(args) -> dict:
    """The pipeline's keyword arguments from parsed options."""
    kw = dict(steps=args.steps, times=args.times, frame_method=args.frames, align=args.align, keys=tuple(args.key or ()),
              axis_sign=args.axis_sign, neighbours=args.neighbours, project_frames=args.project_frames,
              open_curves=args.open, max_vertices=args.max_vertices, repair=args.repair)
    for name in ("method", "format", "fps", "binary"):
        if getattr(args, name, None) is not None:
            kw[name] = getattr(args, name)
    return kw


# -- commands --------------------------------------------------------------------------------------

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
    """The name ``rotflow compare`` gives a shape or medial model: a legacy s-rep (``header.xml``) is
    named by its folder, a ``.srep.json`` without that suffix, any other file by its stem.

    Parameters
    ----------
    path : str or path-like

    Returns
    -------
    str

    Examples
    --------
    >>> shape_name("subjects/case-0042/header.xml"), shape_name("a.srep.json"), shape_name("b.vtk")
    ('case-0042', 'a', 'b')
    """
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
    if pipeline.is_medial(source, target):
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
    """NaN and infinities (a metric that does not apply, e.g. the size of a point set) as JSON null;
    numpy arrays and scalars, tuples and paths as plain JSON values."""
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
    methods = ("rotational", "straight") if args.method == "both" else (args.method,)
    if args.repair and "rotational" not in methods and not args.quiet:
        print(STRAIGHT_NOT_REPAIRED, file=sys.stderr)
    kw = _pair_kwargs(args)
    kw.pop("method", None)
    bars = {m: args.display.counter(1000, f"check {m}", unit="/1000 of a path") for m in methods}
    done = {m: 0 for m in methods}

    def advance(method, t):  # each method's bar opens as its check starts, closes as it ends
        step = int(1000 * min(max(t, 0.0), 1.0)) - done[method]
        if step > 0:
            done[method] += step
            bars[method](step)

    rows = pipeline.check(args.source, args.target, methods=methods, picture=args.picture, force=args.force,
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
    """The method whose path decides ``rotflow check``'s exit code: the one ``rotflow interpolate``
    writes with the same ``--method``-free options, the rotational flow, unless only the straight line
    is checked (``--method straight``)."""
    return "straight" if method == "straight" else "rotational"


def cmd_compare(args) -> int:
    rows = pipeline.compare(args.source, args.target, **_pair_kwargs(args))
    name = shape_name(args.source) + (" (boundary)" if pipeline.is_medial(args.source, args.target) else "")
    if args.json:
        times = len(pipeline.time_grid(args.steps, args.times))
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


def _irrelevant_options(args) -> None:
    """Refuse output options the output does not use (they were ignored silently)."""
    from ..io import format_of

    form = format_of(args.output)
    if getattr(args, "fps", None) is not None and form not in (".gif", ".mp4"):
        raise InputError(f"--fps: only .gif and .mp4 animations have a frame rate; {args.output} is "
                         f"{'a folder' if not form else 'a ' + form + ' output'}")
    if getattr(args, "format", None) is not None and form:
        raise InputError(f"--format: chooses the file format of a folder series (OUT without a suffix); "
                         f"{args.output} is a {form} output")
    pipeline.check_encoding_option(args.output, getattr(args, "binary", None), args.source, args.target,
                                   getattr(args, "format", None))


def cmd_interpolate(args) -> int:
    _irrelevant_options(args)
    kw = _pair_kwargs(args)
    if args.repair and args.method == "straight" and not args.quiet:
        print(STRAIGHT_NOT_REPAIRED, file=sys.stderr)
    bar = args.display.counter(len(pipeline.time_grid(args.steps, args.times)), Path(args.output).name)
    info = pipeline.interpolate(args.source, args.target, args.output, force=args.force, progress=bar, **kw)
    if args.json:
        print_json(info)
    elif not args.quiet:
        what = "medial models" if info["kind"] == "medial" else plural(info["vertices"], "vertex")
        print(f"wrote {info['output']} ({plural(info['times'], 'time')}, {what})")
        line = repair_line(info.get("repair"))
        if line:
            print(line)
    return 0


def cmd_view(args) -> int:
    if Path(args.output).suffix.lower() != ".html":
        raise InputError(f"{args.output}: the viewer is written as an .html page")
    args.method = "both"
    return cmd_interpolate(args)


def _demo_mrep(tmp: Path, times, results: dict) -> None:
    """The m-rep example (Fig. 7-like): an ellipsoid m-rep and a bent, twisted, shrunken copy."""
    from ..plot import figures as plots
    from ..plot import viewer
    from ..medial import bend_model, ellipsoid_model, twist_model
    from ..medial.boundary import boundary_mesh
    from ..medial.flow import BoundaryFlow
    from ..medial.outputs import figure_medial, medial_flows, smooth_paths
    from ..so3 import matrix_from_axis_angle

    a = ellipsoid_model(5, 9)
    b = twist_model(bend_model(a, 0.35), 0.25).transformed(matrix_from_axis_angle([0, 0, 1], 0.6), [0.5, 0.8, 0.3], 0.85)
    flows = medial_flows(a, b)
    title = "an ellipsoid m-rep and a bent, twisted, smaller copy"
    plots.save_figure(figure_medial(flows["rotational"], np.linspace(0, 1, 5), title=title), tmp / "mrep.png")
    sub = times[::2]
    paths, faces = smooth_paths(flows, sub)
    plots.write_animation(tmp / "mrep.gif", plots.animation_frames(paths, sub, faces=faces, title=title))
    viewer.write_viewer(tmp / "mrep.html", paths, sub, faces=faces, title=title, spokes=flows)
    _, coarse = boundary_mesh(a)
    results["mrep-boundary"] = pipeline.summaries(lambda m: BoundaryFlow(flows[m]), times, coarse, True)


def cmd_demo(args) -> int:
    from ..plot import figures as plots
    from ..plot import viewer
    from ..examples import example_pairs
    from ..interpolate import flow_between
    from ..io import atomic_paths

    out = Path(args.output)
    pairs = example_pairs()
    times = np.linspace(0.0, 1.0, 41)
    snap = np.linspace(0.0, 1.0, 5)
    results = {}
    bar = _progress(len(pairs) + 1, "demo", args.quiet)
    with atomic_paths(out, force=args.force, folders=[True]) as (tmp,):
        for pair in pairs:
            faces = pair.faces
            flows = {m: flow_between(pair.points0, pair.points1, faces=faces, method=m) for m in ("rotational", "straight")}
            paths = {m: f.positions(times) for m, f in flows.items()}
            if faces is None:
                fig = plots.figure_curves({m: f.positions(times[::5]) for m, f in flows.items()}, times[::5], title=pair.description)
                plots.save_figure(fig, tmp / f"{pair.name}.png")
                rf = flow_between(pair.points0, pair.points1, align="none")  # the paper's arcs and their centres
                fig = plots.figure_centers(pair.points0, pair.points1, rf.centers, rf.positions(0.5), title="centres of rotation")
                plots.save_figure(fig, tmp / f"{pair.name}-centres.png")
            else:
                fig = plots.figure_snapshots({m: f.positions(snap) for m, f in flows.items()}, faces, snap, title=pair.description)
                plots.save_figure(fig, tmp / f"{pair.name}.png")
            sub = slice(None, None, 2)
            plots.write_animation(tmp / f"{pair.name}.gif",
                                  plots.animation_frames({m: p[sub] for m, p in paths.items()}, times[sub], faces=faces, title=pair.description))
            viewer.write_viewer(tmp / f"{pair.name}.html", flows, times[sub], faces=faces, title=pair.description)
            results[pair.name] = pipeline.summaries(flows.__getitem__, times, faces, True)
            if bar is not None:
                bar.update(1)
        _demo_mrep(tmp, times, results)
        from ..io.provenance import info

        (tmp / "summary.json").write_text(json.dumps({**results, "rotflow": info()}, indent=2))
    if bar is not None:
        bar.close()
    if args.json:
        print_json({"output": str(out), "times": len(times), "metrics": results})
    elif not args.quiet:
        print(f"rotational flow vs straight line on built-in shapes ({plural(len(times), 'time')} in [0, 1])")
        print(format_table(results))
        print(LEGEND)
        print(f"pictures, animations and viewer pages in {out}/")
    return 0


def cmd_batch(args) -> int:
    from .batch import _metrics_path, read_manifest, run_batch, summary_is_ours, write_summary

    if not (np.isfinite(args.timeout) and args.timeout > 0):
        raise InputError(f"--timeout: expected a positive number of seconds, got {args.timeout}")
    if not 1 <= args.workers <= 256:
        raise InputError(f"--workers: expected 1 to 256, got {args.workers}")
    from .stages import begin

    read = begin(f"reading {args.manifest}", f"read {args.manifest}")
    rows = read_manifest(args.manifest, output_root=args.output_root)
    read.end(plural(len(rows), "pair"))
    summary = Path(args.summary) if args.summary else Path(args.manifest).with_name(Path(args.manifest).stem + "-summary.csv")
    keys = [k.rpartition("@")[0] for r in rows for k in r["options"].get("keys", ())]
    taken = ([Path(args.manifest)] + [Path(p) for r in rows for p in (r["source"], r["target"], r["output"])]
             + [_metrics_path(r["output"]) for r in rows] + [Path(k) for k in keys])
    if any(os.path.realpath(summary) == os.path.realpath(p) for p in taken):
        raise InputError(f"{summary}: the summary would replace the manifest, an input, an output or an output's record "
                         "(OUTPUT.metrics.json); choose another --summary")
    if summary.suffix.lower() != ".csv":
        raise InputError(f"{summary}: the summary is a .csv file")
    from ..io import check_output

    check_output(summary, force=args.force or summary_is_ours(summary), inputs=[args.manifest], folder=False)
    results = run_batch(rows, workers=args.workers, scheduler=args.scheduler, force=args.force, timeout=args.timeout,
                        progress=not args.quiet and _on_terminal())
    from .stages import begin

    begin(f"writing {summary}", f"wrote {summary}")
    write_summary(summary, results, force=args.force or summary_is_ours(summary))  # checked again: it may have appeared
    if args.verbose:
        for r in results:
            print(f"rotflow:   {r['status']} in {r.get('seconds') or 0.0:.2f} s: {r['source']} -> {r['target']}", file=sys.stderr)
    failed = [r for r in results if r["status"] in ("failed", "timed out")]
    done = sum(r["status"] == "ok" for r in results)
    skipped = sum(r["status"].startswith("skipped") for r in results)
    if args.json:
        print_json({"summary": str(summary), "done": done, "skipped": skipped, "failed": len(failed), "pairs": results})
    elif not args.quiet:
        print(f"{done} done, {skipped} skipped (complete), {len(failed)} failed; summary in {summary}")
        for r in failed:
            print(f"  {r['status']}: {r['source']} -> {r['target']}: {r['error']}")
    return 1 if failed else 0


def cmd_reproduce(args) -> int:
    from .reproduce.report import headline, reproduce
    from ..io import atomic_paths

    out = Path(args.output)
    bar = _progress(6, "reproduce", args.quiet)
    with atomic_paths(out, force=args.force, folders=[True]) as (tmp,):
        claims = reproduce(tmp, progress=bar.update if bar is not None else None)
    if bar is not None:
        bar.close()
    if args.json:
        print_json({"output": str(out), "claims": claims})
    elif not args.quiet:
        for c in claims:
            print(f"{c['verdict']}:  {c['claim']}  [{c['measured']}]")
        print(headline(claims))
        print(f"figures, numbers (CSV) and report.md in {out}/")
    return 0


# -- cohorts ---------------------------------------------------------------------------------------

def _cohort_kwargs(args) -> dict:
    return dict(align=args.align, force=args.force, open_curves=args.open, max_vertices=args.max_vertices)


def cmd_mean(args) -> int:
    from . import cohort

    info = cohort.mean(args.files, args.output, weights=args.weights, **_cohort_kwargs(args))
    if args.json:
        print_json(info)
    elif not args.quiet:
        what = plural(info["vertices"], "atom" if info["kind"] == "medial" else "vertex")
        how = "not aligned" if info["align"] == "none" else f"aligned {info['align']}, {plural(info['iterations'], 'iteration')}"
        print(f"wrote {info['output']}: the rotational-flow mean of {_members(info['members'], info['kind'])} ({what}; {how})")
    return 0


def _members(n: int, kind: str) -> str:
    """``n`` members of a cohort's kind, in plain grammar ("1 mesh", "3 point sets")."""
    return plural(n, {"mesh": "mesh", "curve": "curve", "points": "point set", "medial": "medial model"}[kind])


def cmd_distances(args) -> int:
    from . import cohort

    k = len(args.files)
    bar = args.display.counter(k * (k - 1) // 2, "pairs", unit="pair") if k >= 2 else None
    info = cohort.distances(args.files, args.output, workers=args.workers, scheduler=args.scheduler, progress=bar,
                            groups=args.groups, **_cohort_kwargs(args))
    if args.json:
        fails, triples, worst = info["triangle"]
        print_json({**info, "triangle": {"fails": fails, "triples": triples, "worst": worst}})
    elif not args.quiet:
        d = info["matrix"]
        off = d[np.triu_indices(len(d), 1)]
        csv_path, png, emb = info["outputs"]
        print(f"wrote {csv_path} ({info['members']} x {info['members']} flow distances of {_members(info['members'], info['kind'])}, "
              f"aligned {args.align}), {png} (heatmap) and {emb} (2D classical MDS)")
        if info["groups"] is not None:
            counts = {g: info["groups"].count(g) for g in dict.fromkeys(info["groups"])}
            source = args.groups if args.groups else "the members' folders"
            print(f"groups (from {source}, coloured in the pictures): "
                  + ", ".join(f"{g} ({n} member{'s' if n != 1 else ''})" for g, n in counts.items()))
        points = "hubs and spoke ends" if info["kind"] == "medial" else "points"
        print(f"rho = {info['rho']:.6g} (the cohort's size: root mean square distance of the members' {points} from their "
              f"centroids); distances {off.min():.6g} to {off.max():.6g}, median {np.median(off):.6g}")
        fails, triples, worst = info["triangle"]
        if triples:
            tail = f", by at most {100 * worst:.3g}%" if fails else ""
            print(f"triangle inequality: fails in {fails} of {triples} cases{tail} (the flow distance is not a metric)")
    return 0


def cmd_modes(args) -> int:
    from . import cohort

    k = args.modes or min(3, max(1, len(args.files) - 1))
    bar = args.display.counter(1 + 6 * k, Path(args.output).name, unit="file")
    info = cohort.modes(args.files, args.output, n_modes=args.modes, progress=bar, **_cohort_kwargs(args))
    for text in info["notes"]:
        _error(text, prefix="rotflow: note: ")
    if args.json:
        print_json({k: v for k, v in info.items() if k != "notes"})
    elif not args.quiet:
        print(f"wrote {info['output']}/: the mean and {plural(info['modes'], 'mode')} at -3..+3 SD ({info['format']} files), "
              "modes.csv, scores.csv, fringe.vtp, explained.png, " + ("mode1.gif, " if "mode1.gif" in info["files"] else "")
              + "modes.html")
        cumulative = np.cumsum(info["explained"])
        shown, every = info["shown"], len(info["explained"])
        print(f"{'mode':>4s} {'sd':>12s} {'explained':>10s} {'cumulative':>10s}")
        for j, (sd, ex) in enumerate(zip(info["sd"][:shown], info["explained"][:shown])):
            print(f"{j + 1:4d} {sd:12.6g} {100 * ex:9.2f}% {100 * cumulative[j]:9.2f}%")
        if shown < every:
            print(f"modes 1 to {shown} of {every} shown (the first reaching {100 * cohort.SHOWN_SHARE:g}% of the variance, "
                  f"or the {info['modes']} written); all {every} in {info['output']}/modes.csv")
    return 0


# -- images --------------------------------------------------------------------------------------

def cmd_warp(args) -> int:
    from . import warp as warping

    times = ",".join(args.times) if args.times else None
    count = len(pipeline.time_grid(args.steps, times))
    bar = args.display.counter(count, "times", unit="time")
    info = warping.warp_image(args.image, args.source, args.target, args.output, steps=args.steps, times=times,
                              labels=args.labels, fields=args.fields, far=args.far, space=args.space, order=args.order,
                              force=args.force, max_vertices=args.max_vertices, margin=args.margin,
                              carry=args.carry or (), progress=bar)
    if args.json:
        print_json(info)
    elif not args.quiet:
        out = info["outputs"]
        x, y, z = info["shape"]
        what = "label map" if args.labels else "image"
        print(f"wrote {out['volumes']} ({x}x{y}x{z} {what} at {plural(len(info['times']), 'time')}), {out['picture']} (slices) and "
              f"{out['viewer']} (slice viewer)" + (f"; fields, Jacobians and summary in {out['fields']}/" if args.fields else ""))
        for src, dest in zip(args.carry or (), info["carried"]):
            print(f"carried {src} by the map: {dest}" + ("/ (one file per time, times.csv)" if len(info["times"]) > 1 else ""))
        cols = ["t", "residual_max", "residual_mean"] + (["min_jacobian", "folded_voxels"] if args.fields else [])
        print(" ".join(f"{c:>13s}" for c in cols))
        for r in info["rows"]:
            print(" ".join(f"{r[c]:13d}" if isinstance(r[c], int) else f"{r[c]:13.6g}" for c in cols))
        print("residual: |phi_t(A_i) - S[t]_i| at the vertices (shape units)"
              + ("; min_jacobian, folded_voxels (det <= 0) of the backward map written as the field" if args.fields else "")
              + f"; the vertices move by up to {info['motion']:.6g}")
    return 0


def _warp_parser(sub) -> None:
    w = sub.add_parser("warp", help="carry an image (or label map) along the flow between two shapes: volumes, fields, viewer",
                       description="Deform IMAGE, in which shape A lies, along the rotational flow from A to B (a dense, "
                       "invertible warp: the vertices' screw motions fused into a stationary velocity field). Writes OUT.nii.gz "
                       "(the image at each time on its own grid, time on the 4th axis; 3D for one time) or a folder OUT of 3D "
                       "volumes, OUT-slices.png (slices over t with the shape's contour) and OUT.html (a slice viewer); with "
                       "--fields also OUT-fields/ (ITK displacement fields: displacement_K.nii.gz moves images, for "
                       "antsApplyTransforms, SimpleITK, 3D Slicer; points_displacement_K.nii.gz moves points, for "
                       "antsApplyTransformsToPoints; Jacobian-determinant maps as ANTs computes them; summary.json and "
                       "summary.csv); with --carry F, F moved by the same map beside OUT.")
    w.add_argument("image", metavar="IMAGE", help="a 3D NIfTI image (.nii, .nii.gz) in which A lies")
    w.add_argument("source", metavar="A", help="the shape in IMAGE: a 3D mesh or point set in the image's world coordinates, "
                   "or a medial model (its implied boundary)")
    w.add_argument("target", metavar="B", help="the corresponding shape (same vertex count and faces; a medial model of the "
                   "same structure)")
    w.add_argument("-o", "--output", required=True, metavar="OUT", help="OUT.nii.gz or OUT.nii (one file), or a folder OUT")
    when = w.add_mutually_exclusive_group()
    when.add_argument("--steps", type=int, default=11, metavar="N", help="N evenly spaced times in [0, 1] (default 11)")
    pipeline.TIMES_OPTION.add_to(when)
    w.add_argument("--labels", action="store_true", help="IMAGE is a label map: label-preserving resampling (no new "
                   "values), its stored type kept")
    w.add_argument("--fields", action="store_true", help="also write the displacement fields, Jacobian maps and summary")
    w.add_argument("--far", choices=("still", "rigid"), default="still", help="far from the shape the image stays still "
                   "(default) or follows the shapes' least-squares rigid motion")
    w.add_argument("--space", choices=("ras", "lps", "auto"), default="auto", help="the shapes' coordinates: ras (NIfTI, "
                   "FreeSurfer) or lps (3D Slicer models since 4.11, ITK, ANTs); default auto: the shapes' own tags "
                   "(3D Slicer's SPACE, a .srep.json's CoordinateSystem; B tagged otherwise than A is converted), else ras; "
                   "a tag against --space is refused")
    w.add_argument("--order", type=int, choices=(1, 3), default=1, help="intensity interpolation: 1 linear (default), 3 cubic")
    w.add_argument("--margin", type=float, default=None, metavar="L", help="the width over which the field blends into "
                   "the far field, in the shapes' units (default 0.4 x the shape's RMS radius); deeper points of a thick "
                   "shape follow it only with a margin as large as their depth; at most 10 x the RMS radius")
    w.add_argument("--carry", action="append", metavar="F", help="also move the mesh or point set F (any shape format, in "
                   "A's coordinates: landmarks, another structure) by the same map to each time, written in F's format as "
                   "OUT-<F's stem><suffix> (one time) or a folder OUT-<F's stem> (a series); repeatable")
    w.add_argument("--max-vertices", type=int, default=None, metavar="N", help="refuse shapes with more vertices")
    w.add_argument("--force", action="store_true", help="replace the outputs if rotflow wrote them (inputs are never "
                   "replaced; OUT-slices.png and OUT.html only if they carry rotflow's mark)")
    _talk_options(w, "progress bar")
    w.set_defaults(func=cmd_warp)


# -- parser ----------------------------------------------------------------------------------------

def _version() -> str:
    """The installed distribution's version (the package's ``__version__`` when run from a source tree)."""
    try:
        from importlib.metadata import version

        return version("rotflow")
    except Exception:  # PackageNotFoundError, or broken metadata
        from .. import __version__

        return __version__


class _VersionAction(argparse._VersionAction):
    """``--version``, the version looked up only when it is asked for (``--help`` does not pay for it)."""

    def __call__(self, parser, namespace, values, option_string=None):
        self.version = f"rotflow {_version()}"
        super().__call__(parser, namespace, values, option_string)


def _pair_options(p: argparse.ArgumentParser, *, outputs: bool, json_help: str | None = None) -> None:
    p.add_argument("source", metavar="SOURCE", help="S[0]: a mesh (.vtk .vtp .ply .obj .off .stl .gii .gii.gz), a curve/point set "
                   "(.csv .txt .npy .npz), or a medial model (s-rep header.xml, .srep.json, Pablo .m3d, shanapy spoke .vtk)")
    p.add_argument("target", metavar="TARGET", help="S[1], in vertex correspondence with SOURCE (same count, same faces)")
    g = p.add_argument_group("times and the flow")
    for o in pipeline.PAIR_OPTIONS:
        g.add_argument(*o.flags, **o.kwargs)
    if outputs:
        g = p.add_argument_group("output")
        g.add_argument("-o", "--output", required=True, metavar="OUT",
                       help="a folder (one file per time), OUT.pvd (ParaView series), OUT.npz (positions, frames, times), "
                            "OUT.gif / OUT.mp4 (animation), OUT.html (viewer page) or OUT.png (snapshots)")
        for o in pipeline.OUTPUT_OPTIONS:
            g.add_argument(*o.flags, **o.kwargs)
        encoding = g.add_mutually_exclusive_group()
        for o in pipeline.ENCODING_OPTIONS:
            encoding.add_argument(*o.flags, **o.kwargs)
        g.add_argument("--force", action="store_true", help="replace OUT if it exists and rotflow wrote it (inputs, and "
                       "folders holding files rotflow did not write, are never replaced)")
    _talk_options(p, json_help=json_help or ("print what was written as JSON" if outputs else "print JSON instead of a table"))


def _talk_options(p: argparse.ArgumentParser, bar: str = "progress bars", json_help: str = "print the numbers as JSON") -> None:
    """-q or -v (not both); --json and --threads."""
    _report_options(p, json_help)
    talk = p.add_mutually_exclusive_group()
    talk.add_argument("-q", "--quiet", action="store_true", help=f"print nothing but errors; no {bar} or status line")
    talk.add_argument("-v", "--verbose", action="store_true",
                      help="also say on stderr each stage as it ends, with its wall time (reading each input, with its "
                           "vertex count; building each flow; checking for collisions; writing), and the total")


def _folder_options(p: argparse.ArgumentParser, default: str, func) -> None:
    """-o DIR, --force, --quiet, --json, --threads: the options of the commands that write one output folder."""
    p.add_argument("-o", "--output", default=default, metavar="DIR", help=f"output folder (default {default})")
    p.add_argument("--force", action="store_true", help="replace DIR if it exists")
    p.add_argument("-q", "--quiet", action="store_true", help="print nothing but errors; no progress bars")
    _report_options(p, "print the numbers as JSON")
    p.set_defaults(func=func)




def _report_options(p: argparse.ArgumentParser, json_help: str) -> None:
    """--json and --threads, on every command."""
    p.add_argument("--json", action="store_true", help=json_help + " (stdout holds only the JSON document)")
    p.add_argument("--threads", type=int, default=None, metavar="N",
                   help="threads of the compiled kernels (numba) and of numpy's linear algebra, in this process and in "
                        "the worker processes it starts (default: all cores; NUMBA_NUM_THREADS also works)")


@contextmanager
def kernel_threads(n: int | None):
    """Run the body with ``n`` kernel threads (``--threads``): numba's (:func:`numba.set_num_threads`,
    numba imported with ``NUMBA_NUM_THREADS=n`` if it is not yet loaded, so that n threads exist even
    above the core count) and the BLAS pools' (threadpoolctl, when installed); ``NUMBA_NUM_THREADS``
    and ``OMP_NUM_THREADS`` are set for the processes the body starts (batch and dask workers).
    Everything is restored afterwards."""
    if n is None:
        yield
        return
    if isinstance(n, bool) or not 1 <= n <= MAX_THREADS:
        raise InputError(f"--threads: expected 1 to {MAX_THREADS}, got {n}")
    names = ("NUMBA_NUM_THREADS", "OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")
    saved = {k: os.environ.get(k) for k in names}
    previous = None
    from contextlib import ExitStack

    with ExitStack() as stack:
        try:
            for k in names:
                os.environ[k] = str(n)
            from .._kernels.backend import HAVE_NUMBA

            if HAVE_NUMBA:
                import numba

                previous = numba.get_num_threads()
                numba.set_num_threads(min(n, numba.config.NUMBA_NUM_THREADS))
            try:
                from threadpoolctl import threadpool_limits
            except ImportError:
                pass
            else:
                stack.enter_context(threadpool_limits(limits=n))
            yield
        finally:
            if previous is not None:
                import numba

                numba.set_num_threads(previous)
            for k, v in saved.items():
                if v is None:
                    os.environ.pop(k, None)
                else:
                    os.environ[k] = v


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="rotflow",
        description="Interpolate between corresponding shapes along rotational flows (arcs in 2D, helices in 3D), "
        "with the straight line as the baseline.",
        epilog="Exit codes: 0 success (check: the rotational flow's path collision-free), 1 a collision found (check: on the "
        "rotational flow's path, the one interpolate writes) or a batch pair failed, 2 bad input. Conventions: frames are "
        "columns, right-handed; angles in radians.",
    )
    parser.add_argument("--version", action=_VersionAction)
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)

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
    batch.add_argument("--output-root", metavar="DIR", help="outputs are relative paths under DIR (default: the manifest's folder)")
    batch.add_argument("--timeout", type=float, default=600.0, metavar="S",
                       help="seconds one pair may take before it is ended and recorded as timed out (default 600)")
    batch.add_argument("--force", action="store_true", help="recompute and replace complete outputs")
    _talk_options(batch, "progress bar")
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
    comp.set_defaults(func=cmd_compare)

    check = sub.add_parser("check", help="find exactly where and when the path passes the shape through itself",
                           description="Check each method's whole path t in (0, 1] for collisions: non-adjacent triangles "
                           "or segments meeting, a triangle folding onto its neighbour or collapsing. Exact, not sampled: "
                           "no collision between times is missed. Prints t*, the elements and the point. The exit code "
                           "follows the path rotflow interpolate writes, the rotational flow (with --repair, the repaired "
                           "one): 0 when it is collision-free, even if the straight line collides; 1 when it collides; with "
                           "--method straight, the straight line's; 2 for bad input.")
    _pair_options(check, outputs=False, json_help="print one JSON object keyed by method")
    check.add_argument("--method", choices=("rotational", "straight", "both"), default="both",
                       help="which paths to check (default both; the exit code follows the rotational flow's)")
    check.add_argument("--picture", metavar="OUT.png", help="also draw the shape at t* with the colliding elements marked")
    check.add_argument("--force", action="store_true", help="replace OUT.png if rotflow wrote it")
    check.set_defaults(func=cmd_check)

    view = sub.add_parser("view", help="write the browser viewer page alone",
                          description="Write a self-contained HTML page (works offline) with a time slider, play/pause, "
                          "the source and target ghosted, and both methods side by side.")
    _pair_options(view, outputs=True)
    view.set_defaults(func=cmd_view)
    _cohort_parsers(sub)
    _warp_parser(sub)
    return parser


_ALIGN_HELP = ("align the members: none, translate, rigid (default, as the pair commands' prealignment) or similarity; "
               "{how}")


def _cohort_options(p: argparse.ArgumentParser, *, output: str, out_help: str, how: str) -> None:
    p.add_argument("files", nargs="+", metavar="FILE", help="the members: corresponding meshes, curves or point sets (same "
                   "vertex count and faces), or medial models (same structure); all of one kind")
    p.add_argument("-o", "--output", required=True, metavar=output, help=out_help)
    p.add_argument("--align", choices=("none", "translate", "rigid", "similarity"), default="rigid",
                   help=_ALIGN_HELP.format(how=how))
    p.add_argument("--open", action="store_true", help="curves are open (default closed)")
    p.add_argument("--max-vertices", type=int, default=None, metavar="N",
                   help=f"refuse members with more vertices (default {MAX_VERTICES}, or {VERTICES_ENV})")
    p.add_argument("--force", action="store_true", help=f"replace {output} if it exists and rotflow wrote it (inputs are never replaced)")
    _talk_options(p, "progress bar")


def _cohort_parsers(sub) -> None:
    gpa = "generalized Procrustes to the mean"
    mean = sub.add_parser("mean", help="the rotational-flow mean of a cohort, in the members' format",
                          description="The mean of corresponding shapes along rotational flows: per vertex the pose whose "
                          "flows to the members have zero total initial velocity (the exponential barycentre), frames "
                          "derived as the pair commands derive them (neighbourhood rotations; the section 2.3 frames of "
                          "medial models). A mesh mean keeps the first member's faces and metadata; a medial mean is a "
                          "medial-model file.")
    _cohort_options(mean, output="MEAN", out_help="the mean's file: a shape file (.vtk .vtp .ply .obj .off .stl .gii .csv "
                    "...) for shapes, a medial-model file (.srep.json .m3d header.xml shanapy .vtk) for medial models",
                    how=gpa)
    mean.add_argument("--weights", metavar="W,W,...", help="one non-negative weight per FILE, in order (default equal)")
    mean.set_defaults(func=cmd_mean)

    dist = sub.add_parser("distances", help="the matrix of flow distances of a cohort, a heatmap and a 2D embedding",
                          description="The flow distance of every pair: d^2 = mean over vertices of (L^2 + rho^2 phi^2), "
                          "L the length of the vertex's helix, phi its frame's turn, one rho for the whole matrix (the "
                          "cohort's size: root mean square distance of all members' points from their centroids). Medial "
                          "models: the medial distance of rotflow.stats (hubs, spokes' turns and length ratios, crest "
                          "offsets). Writes D.csv (a header row and a first column of member names), D.png (heatmap) and "
                          "D-embedding.png (classical MDS) beside it. Pairs run on dask.distributed with --workers or "
                          "--scheduler, in this process otherwise.")
    _cohort_options(dist, output="D.csv", out_help="the matrix as CSV; D.png and D-embedding.png are written beside it",
                    how="each pair's later FILE is aligned onto the earlier one (for similarity, the earlier keeps its size)")
    where = dist.add_mutually_exclusive_group()
    where.add_argument("--workers", type=int, default=None, metavar="N", help="run the pairs on a local dask cluster of N worker processes")
    where.add_argument("--scheduler", metavar="ADDRESS", help="run the pairs on an existing dask scheduler, e.g. tcp://host:8786")
    dist.add_argument("--groups", metavar="CSV", default=None, help="each member's group, rows 'file,group', for the "
                      "pictures' colours (default: the members' folders, when they lie in 2 to 20 of them)")
    dist.set_defaults(func=cmd_distances)

    modes = sub.add_parser("modes", help="principal modes of a cohort: shapes at -3..+3 SD, scores, fringe maps, animation, viewer",
                           description="PCA of the members' twists at their rotational-flow mean (the initial velocities of "
                           "the flows from the mean, in lengths). DIR holds mean.EXT and modeJ_+CSD.EXT for C = 1, 2, 3 "
                           "both ways along each of the first K modes (EXT: the first member's format; each shape is the "
                           "flow from the mean along the mode), modes.csv (mode, sd, explained, cumulative), scores.csv "
                           "(member by mode, in SD), explained.png, fringe.vtp (the mean with per-vertex arrays: how far "
                           "each vertex travels at +1 SD of each mode, and each member's per-vertex path length from the "
                           "mean; on the hubs for medial models), mode1.gif (mean, -2 SD, +2 SD, mean) and modes.html "
                           "(the viewer, mode 1 from -3 to +3 SD).")
    _cohort_options(modes, output="DIR", out_help="the output folder", how=gpa)
    modes.add_argument("--modes", type=int, default=None, metavar="K", help="modes whose shapes are written (default 3, "
                       "or all the cohort has if fewer)")
    modes.set_defaults(func=cmd_modes)


def main(argv=None) -> int:
    """Run the command line; returns the exit code (0 success, 2 bad input, 130/143 interrupted).

    Results go to stdout; an error is one line on stderr (``rotflow: error: FILE: problem``) and
    nothing is written. Third-party warnings and log lines are kept off the terminal, and SIGTERM
    removes temporary outputs on the way out (the previous handler is restored afterwards).

    Parameters
    ----------
    argv : list of str, optional
        The arguments after the program name; default ``sys.argv[1:]``.

    Returns
    -------
    int
        0 success (``check``: every checked path collision-free); 1 a collision found by
        ``check``, a failed batch pair, or an internal error; 2 bad input (or a usage error);
        130 interrupted; 143 terminated. ``--help`` and ``--version`` print and return 0.

    Notes
    -----
    Set the environment variable ``ROTFLOW_DEBUG`` to see the traceback of an internal error
    instead of its one-line summary.

    Examples
    --------
    >>> import json, os, tempfile
    >>> from contextlib import redirect_stdout
    >>> from io import StringIO
    >>> from rotflow import shapes
    >>> from rotflow.io import Shape, write_shape
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     a, b = os.path.join(tmp, "a.csv"), os.path.join(tmp, "b.csv")
    ...     _ = write_shape(a, Shape(shapes.ellipse(32)))
    ...     _ = write_shape(b, Shape(shapes.bend(shapes.ellipse(32), 0.4)))
    ...     out = StringIO()
    ...     with redirect_stdout(out):
    ...         code = main(["compare", a, b, "--steps", "5", "--json"])
    ...     missing = main(["compare", a, os.path.join(tmp, "none.csv")])  # one line on stderr
    >>> code, sorted(json.loads(out.getvalue())["metrics"]), missing
    (0, ['rotational', 'straight'], 2)
    """
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # --help, --version, usage errors (already printed, one line)
        return int(exc.code or 0)
    if not getattr(args, "command", None):  # bare `rotflow`: a usage error, like a missing argument
        if sys.stderr is not None:
            parser.print_usage(sys.stderr)
        _error(f"a command is needed (see {parser.prog} --help)")
        return EXIT_BAD_INPUT
    from ..io import OutputError, ShapeFileError  # after parsing: --help and --version do not import the readers

    from ..io.provenance import recorded  # the command line every output records

    quiet_process()
    previous = terminate_on_signals()
    try:
        with _quiet_warnings() as notes, kernel_threads(getattr(args, "threads", None)), displayed(args), \
                recorded(sys.argv[1:] if argv is None else argv):
            code = args.func(args)
        for text in notes:
            _error(text, prefix="rotflow: note: ")
        return code
    except (InputError, ShapeFileError, OutputError) as exc:
        _error(exc)
    except ImportError as exc:
        _error(exc)
    except MemoryError:
        _error("out of memory; the input is too large for this machine (see --max-vertices)")
    except OSError as exc:
        _error(f"{exc.filename or ''}: {exc.strerror or exc}" if exc.filename else (exc.strerror or exc))
    except KeyboardInterrupt:
        _error("interrupted; nothing was left behind", prefix="rotflow: ")
        return EXIT_INTERRUPTED
    except Terminated:
        return EXIT_TERMINATED
    except Exception as exc:  # a bug of ours: one line, not a traceback, unless asked for
        signalled = _signal_behind(exc)
        if isinstance(signalled, KeyboardInterrupt):  # a Ctrl-C that landed inside compiled code
            _error("interrupted; nothing was left behind", prefix="rotflow: ")
            return EXIT_INTERRUPTED
        if signalled is not None:
            return EXIT_TERMINATED
        if os.environ.get("ROTFLOW_DEBUG"):
            raise
        _error(f"internal error ({type(exc).__name__}: {' '.join(str(exc).split())}); please report it "
               "(ROTFLOW_DEBUG=1 shows the traceback)", prefix="rotflow: ")
        return 1
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous[0])
            if previous[1] is not None:
                signal.signal(signal.SIGINT, previous[1])
    return EXIT_BAD_INPUT


def _signal_behind(exc: BaseException):
    """The KeyboardInterrupt or Terminated an exception was raised from (numba's dispatcher wraps a
    signal that arrives inside a compiled call in a SystemError), or None."""
    seen = set()
    while exc is not None and id(exc) not in seen:
        seen.add(id(exc))
        if isinstance(exc, (KeyboardInterrupt, Terminated)):
            return exc
        exc = exc.__cause__ or exc.__context__
    return None


def _error(message, prefix: str = "rotflow: error: ") -> None:
    text = " ".join(str(message).split())
    if sys.stderr is not None:  # a closed stderr: say nothing rather than pollute stdout
        print(f"{prefix}{text}", file=sys.stderr)


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
