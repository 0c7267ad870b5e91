"""The ``rotflow`` command line: the parser, the one error boundary and the exit codes (0 success, 1 a collision
found by ``check``, a failed batch pair or an internal error, 2 bad input, 130 interrupted, 143 terminated);
each command's code is in its module, imported when it runs."""

from __future__ import annotations

import argparse
import os
import signal
import sys
import warnings
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from . import pair as pipeline
from .pair import print_json
from .._process import Terminated, quiet_process, terminate_on_signals
from ..limits import MAX_THREADS, MAX_VERTICES, VERTICES_ENV
from .progress import compile_notices, displayed, say
from ..notes import plural
from ..errors import InputError

__all__ = ["main"]

EXIT_BAD_INPUT = 2
EXIT_INTERRUPTED = 130
EXIT_TERMINATED = 143


@contextmanager
def _quiet_warnings():
    """Third-party warnings silenced; rotflow's notes collected into the yielded list, printed once the command succeeds."""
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
                        progress=args.display.counter(len(rows), "pairs", unit="pair"))
    begin(f"writing {summary}", f"wrote {summary}")
    write_summary(summary, results, force=args.force or summary_is_ours(summary))  # checked again: it may have appeared
    if args.verbose:
        for r in results:
            say(f"rotflow:   {r['status']} in {r.get('seconds') or 0.0:.2f} s: {r['source']} -> {r['target']}")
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
    with atomic_paths(out, force=args.force, folders=[True]) as (tmp,):
        claims = reproduce(tmp, progress=args.display.counter(6, "reproduce"))
    if args.json:
        print_json({"output": str(out), "claims": claims})
    elif not args.quiet:
        for c in claims:
            print(f"{c['verdict']}:  {c['claim']}  [{c['measured']}]")
        print(headline(claims))
        print(f"figures, numbers (CSV) and report.md in {out}/")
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


def _version() -> str:
    """The installed distribution's version, else the package's ``__version__`` (a source tree)."""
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


def _folder_options(p: argparse.ArgumentParser, default: str) -> None:
    """-o DIR, --force, --quiet, --json, --threads: the options of the commands that write one output folder."""
    p.add_argument("-o", "--output", default=default, metavar="DIR", help=f"output folder (default {default})")
    p.add_argument("--force", action="store_true", help="replace DIR if it exists")
    p.add_argument("-q", "--quiet", action="store_true", help="print nothing but errors; no progress bars")
    _report_options(p, "print the numbers as JSON")


def _report_options(p: argparse.ArgumentParser, json_help: str) -> None:
    """--json and --threads, on every command."""
    p.add_argument("--json", action="store_true", help=json_help + " (stdout holds only the JSON document)")
    p.add_argument("--threads", type=int, default=None, metavar="N",
                   help="threads of the compiled kernels (numba) and of numpy's linear algebra, in this process and in "
                        "the worker processes it starts (default: all cores; NUMBA_NUM_THREADS also works)")


@contextmanager
def kernel_threads(n: int | None):
    """Run the body with ``n`` numba and BLAS threads (``--threads``), the thread variables also set for the worker
    processes it starts (so numba, imported later, has n threads even above the core count); all restored after."""
    if n is None:
        yield
        return
    if isinstance(n, bool) or not 1 <= n <= MAX_THREADS:
        raise InputError(f"--threads: expected 1 to {MAX_THREADS}, got {n}")
    names = ("NUMBA_NUM_THREADS", "OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")
    from contextlib import ExitStack, suppress

    with ExitStack() as stack:  # every setting undone on leaving, the last first
        stack.callback(os.environ.update, {k: os.environ[k] for k in names if k in os.environ})
        for k in names:
            stack.callback(os.environ.pop, k, None)
        os.environ.update(dict.fromkeys(names, str(n)))
        from .._kernels.backend import HAVE_NUMBA

        if HAVE_NUMBA:
            import numba

            stack.callback(numba.set_num_threads, numba.get_num_threads())
            numba.set_num_threads(min(n, numba.config.NUMBA_NUM_THREADS))
        with suppress(ImportError):
            from threadpoolctl import threadpool_limits

            stack.enter_context(threadpool_limits(limits=n))
        yield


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
    _folder_options(demo, "rotflow-demo")

    rep = sub.add_parser("reproduce", help="remake the paper's figures and check its claims by numbers",
                         description="Regenerate Figs. 1, 2, 4, 5, 6 and 7 of the paper from shapes built in code; write "
                         "the PNGs, the plotted numbers as CSV and report.md (each claim, the measured numbers, holds or not).")
    _folder_options(rep, "rotflow-paper")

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

    interp = sub.add_parser("interpolate", help="write the in-between shapes (files, ParaView series, npz, animation, viewer, picture)",
                            description="Interpolate from SOURCE to TARGET and write the shapes at the requested times, in the "
                            "form OUT asks for.")
    _pair_options(interp, outputs=True)
    interp.add_argument("--method", choices=("rotational", "straight", "both"), default="rotational",
                        help="the rotational flow (default), the straight line, or both side by side (pictures and viewer)")

    comp = sub.add_parser("compare", help="shape metrics of the rotational flow against the straight line",
                          description="Print max FA, FA excess, area/volume deviation, folds and closest vertex approach for "
                          "both methods.")
    _pair_options(comp, outputs=False)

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

    view = sub.add_parser("view", help="write the browser viewer page alone",
                          description="Write a self-contained HTML page (works offline) with a time slider, play/pause, "
                          "the source and target ghosted, and both methods side by side.")
    _pair_options(view, outputs=True)
    _cohort_parsers(sub)
    _warp_parser(sub)
    return parser


_ALIGN_HELP = ("align the members: none, translate, rigid (default, as the pair commands' prealignment) or similarity; {how}")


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
                          description="The mean of corresponding shapes along rotational flows: per vertex the pose whose flows "
                          "to the members have zero total initial velocity (the exponential barycentre), frames derived as the "
                          "pair commands derive them (neighbourhood rotations; the section 2.3 frames of medial models). A mesh "
                          "mean keeps the first member's faces and metadata; a medial mean is a medial-model file.")
    _cohort_options(mean, output="MEAN", out_help="the mean's file: a shape file (.vtk .vtp .ply .obj .off .stl .gii .csv "
                    "...) for shapes, a medial-model file (.srep.json .m3d header.xml shanapy .vtk) for medial models",
                    how=gpa)
    mean.add_argument("--weights", metavar="W,W,...", help="one non-negative weight per FILE, in order (default equal)")

    dist = sub.add_parser("distances", help="the matrix of flow distances of a cohort, a heatmap and a 2D embedding",
                          description="The flow distance of every pair: d^2 = mean over vertices of (L^2 + rho^2 phi^2), L the "
                          "length of the vertex's helix, phi its frame's turn, one rho for the whole matrix (the cohort's size: "
                          "root mean square distance of all members' points from their centroids). Medial models: the medial "
                          "distance of rotflow.stats (hubs, spokes' turns and length ratios, crest offsets). Writes D.csv (a "
                          "header row and a first column of member names), D.png (heatmap) and D-embedding.png (classical MDS) "
                          "beside it. Pairs run on dask.distributed with --workers or --scheduler, in this process otherwise.")
    _cohort_options(dist, output="D.csv", out_help="the matrix as CSV; D.png and D-embedding.png are written beside it",
                    how="each pair's later FILE is aligned onto the earlier one (for similarity, the earlier keeps its size)")
    where = dist.add_mutually_exclusive_group()
    where.add_argument("--workers", type=int, default=None, metavar="N", help="run the pairs on a local dask cluster of N worker processes")
    where.add_argument("--scheduler", metavar="ADDRESS", help="run the pairs on an existing dask scheduler, e.g. tcp://host:8786")
    dist.add_argument("--groups", metavar="CSV", default=None, help="each member's group, rows 'file,group', for the "
                      "pictures' colours (default: the members' folders, when they lie in 2 to 20 of them)")

    modes = sub.add_parser("modes", help="principal modes of a cohort: shapes at -3..+3 SD, scores, fringe maps, animation, viewer",
                           description="PCA of the members' twists at their rotational-flow mean (the initial velocities of the "
                           "flows from the mean, in lengths). DIR holds mean.EXT and modeJ_+CSD.EXT for C = 1, 2, 3 both ways "
                           "along each of the first K modes (EXT: the first member's format; each shape is the flow from the "
                           "mean along the mode), modes.csv (mode, sd, explained, cumulative), scores.csv (member by mode, in "
                           "SD), explained.png, fringe.vtp (the mean with per-vertex arrays: how far each vertex travels at +1 "
                           "SD of each mode, and each member's per-vertex path length from the mean; on the hubs for medial "
                           "models), mode1.gif (mean, -2 SD, +2 SD, mean) and modes.html (the viewer, mode 1 from -3 to +3 SD).")
    _cohort_options(modes, output="DIR", out_help="the output folder", how=gpa)
    modes.add_argument("--modes", type=int, default=None, metavar="K", help="modes whose shapes are written (default 3, "
                       "or all the cohort has if fewer)")

    test = sub.add_parser("test", help="do groups of shapes differ, and where? permutation tests on their flows",
                          description="Group tests: the flow distances of the members (as rotflow distances computes "
                          "them) with PERMANOVA's pseudo-F (the headline p) and the energy statistic; the distance between "
                          "the groups' means; and per vertex (per spoke of a medial model) Hotelling's T2 on the members' "
                          "tangent vectors at their pooled mean (as rotflow mean computes it), with Benjamini-Hochberg "
                          "q-values and family-wise p-values; all against the same random relabellings (group sizes "
                          "kept), p = (1 + count) / (1 + N). MANIFEST.csv has a header with the columns path and group "
                          "(paths relative to its folder, or absolute); two or more groups of at least two members. OUT "
                          "holds result.json (the numbers, the seed that repeats them, each member's group), "
                          "distances.csv, the map (map.vtk: the pooled mean with the point arrays p, q, p_fwe, effect, "
                          "statistic, significant; for medial models map.csv per spoke and the mean model's file), "
                          "map.png, means.gif and means.html (the flow from one group's mean to the other's, coloured "
                          "by q).")
    test.add_argument("manifest", metavar="MANIFEST.csv", help="the members and their groups: a CSV with the columns path, group")
    test.add_argument("-o", "--output", required=True, metavar="OUT", help="the output folder")
    test.add_argument("--permutations", type=int, default=999, metavar="N", help="random relabellings (default 999; "
                      "the smallest p is 1 / (N + 1))")
    test.add_argument("--seed", type=int, default=None, metavar="S", help="seed of the relabellings (default: drawn, and "
                      "written in result.json so the run can be repeated)")
    test.add_argument("--fdr", type=float, default=0.05, metavar="Q", help="the false discovery rate of the maps' "
                      "significant vertices (default 0.05)")
    test.add_argument("--align", choices=("none", "translate", "rigid", "similarity"), default="rigid",
                      help=_ALIGN_HELP.format(how="each pair's later member is aligned onto the earlier one, as in "
                                                  "rotflow distances"))
    test.add_argument("--open", action="store_true", help="curves are open (default closed)")
    test.add_argument("--max-vertices", type=int, default=None, metavar="N",
                      help=f"refuse members with more vertices (default {MAX_VERTICES}, or {VERTICES_ENV})")
    test.add_argument("--force", action="store_true",
                      help="replace OUT if it exists and rotflow wrote it (inputs are never replaced)")
    where = test.add_mutually_exclusive_group()
    where.add_argument("--workers", type=int, default=None, metavar="N",
                       help="compute the distances on a local dask cluster of N worker processes")
    where.add_argument("--scheduler", metavar="ADDRESS",
                       help="compute the distances on an existing dask scheduler, e.g. tcp://host:8786")
    _talk_options(test, "progress bar")


def main(argv=None) -> int:
    """Run the command line and return the exit code: results on stdout, an error as one line on stderr with nothing
    written, SIGTERM handled (temporary outputs removed) until return; ``ROTFLOW_DEBUG`` shows an internal traceback."""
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
                compile_notices(args), recorded(sys.argv[1:] if argv is None else argv):
            code = _command(args.command)(args)
        for text in notes:
            _error(text, prefix="rotflow: note: ")
        return code
    except (InputError, ShapeFileError, OutputError, ImportError) as exc:
        _error(exc)
    except MemoryError:
        _error("out of memory; the input is too large for this machine (see --max-vertices)")
    except OSError as exc:
        _error(f"{exc.filename or ''}: {exc.strerror or exc}" if exc.filename else (exc.strerror or exc))
    except Exception as exc:  # a bug of ours: one line, not a traceback, unless asked for
        signalled = _signal_behind(exc)
        if signalled is not None:
            return _signalled(signalled)
        if os.environ.get("ROTFLOW_DEBUG"):
            raise
        _error(f"internal error ({type(exc).__name__}: {' '.join(str(exc).split())}); please report it "
               "(ROTFLOW_DEBUG=1 shows the traceback)", prefix="rotflow: ")
        return 1
    except (KeyboardInterrupt, Terminated) as exc:
        return _signalled(exc)
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous[0])
            if previous[1] is not None:
                signal.signal(signal.SIGINT, previous[1])
    return EXIT_BAD_INPUT


def _command(name: str):
    """The function of a command, its module imported only when it runs (``--help`` imports none)."""
    if name in ("interpolate", "view"):
        from . import outputs as module
    elif name in ("compare", "check"):
        module = pipeline
    elif name in ("mean", "distances", "modes"):
        from . import cohort as module
    elif name == "test":
        from . import groups as module
    elif name == "warp":
        from . import warp as module
    elif name == "demo":
        from . import demo as module
    else:
        return {"batch": cmd_batch, "reproduce": cmd_reproduce}[name]
    return getattr(module, f"cmd_{name}")


def _signalled(exc) -> int:
    if isinstance(exc, KeyboardInterrupt):
        _error("interrupted; nothing was left behind", prefix="rotflow: ")
        return EXIT_INTERRUPTED
    return EXIT_TERMINATED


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
    say(f"{prefix}{' '.join(str(message).split())}")  # a closed or unwritable stderr: nothing, the exit code says it


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
