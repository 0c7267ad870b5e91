"""``rotflow demo``: the rotational flow and the straight line on built-in shapes, with pictures of each."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ..notes import plural
from .pair import LEGEND, format_table, print_json, summaries

__all__ = ["cmd_demo"]


def _demo_mrep(tmp: Path, times, results: dict) -> None:
    """The m-rep example (Fig. 7-like): an ellipsoid m-rep and a bent, twisted, shrunken copy."""
    from ..plot import figures as plots
    from ..plot import viewer
    from ..medial import bend_model, ellipsoid_model, twist_model
    from ..medial.boundary import boundary_mesh
    from ..medial.flow import BoundaryFlow, medial_flows, smooth_paths
    from ..plot.medial import figure_medial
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
    results["mrep-boundary"] = summaries(lambda m: BoundaryFlow(flows[m]), times, coarse, True)


def cmd_demo(args) -> int:
    """``rotflow demo``: both methods on the built-in shapes, their pictures and the metrics table."""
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
    bar = args.display.counter(len(pairs) + 1, "demo", unit="example")
    with atomic_paths(out, force=args.force, folders=[True]) as (tmp,):
        for pair in pairs:
            faces = pair.faces
            flows = {m: flow_between(pair.points0, pair.points1, faces=faces, method=m) for m in ("rotational", "straight")}
            paths = {m: f.positions(times) for m, f in flows.items()}
            if faces is None:
                fig = plots.figure_curves({m: f.positions(times[::5]) for m, f in flows.items()}, times[::5], title=pair.description)
                rf = flow_between(pair.points0, pair.points1, align="none")  # the paper's arcs and their centres
                centres = plots.figure_centers(pair.points0, pair.points1, rf.centers, rf.positions(0.5), title="centres of rotation")
                plots.save_figure(centres, tmp / f"{pair.name}-centres.png")
            else:
                fig = plots.figure_snapshots({m: f.positions(snap) for m, f in flows.items()}, faces, snap, title=pair.description)
            plots.save_figure(fig, tmp / f"{pair.name}.png")
            sub = slice(None, None, 2)
            plots.write_animation(tmp / f"{pair.name}.gif",
                                  plots.animation_frames({m: p[sub] for m, p in paths.items()}, times[sub], faces=faces, title=pair.description))
            viewer.write_viewer(tmp / f"{pair.name}.html", flows, times[sub], faces=faces, title=pair.description)
            results[pair.name] = summaries(flows.__getitem__, times, faces, True)
            if bar is not None:
                bar(1)
        _demo_mrep(tmp, times, results)
        from ..io.provenance import info

        (tmp / "summary.json").write_text(json.dumps({**results, "rotflow": info()}, indent=2))
    if args.json:
        print_json({"output": str(out), "times": len(times), "metrics": results})
    elif not args.quiet:
        print(f"rotational flow vs straight line on built-in shapes ({plural(len(times), 'time')} in [0, 1])")
        print(format_table(results))
        print(LEGEND)
        print(f"pictures, animations and viewer pages in {out}/")
    return 0
