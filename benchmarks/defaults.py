"""Which defaults? Self-intersection and folds of the flows on real mesh pairs, turned by 0..170 degrees.

    python benchmarks/defaults.py                           # data in ../shared/data (next to the repo)
    python benchmarks/defaults.py --data DIR --json out.json
    python benchmarks/defaults.py --angles 0 90 --smooth 0 5

A measurement, not a test. For each pair (S[0], S[1]) below, S[1] is turned about its own centroid
by each angle about the fixed oblique unit axis ``(1, 2, 2) / 3`` (``--axis``), and each flow is
sampled at 63 evenly spaced times in [0, 1]. Reported per flow:

* ``collide``: at how many of the 63 times S[t] intersects itself (``ipctk.has_intersections`` on an
  ``ipctk.CollisionMesh(S[0], ipctk.edges(faces), faces)``, a static test of the triangles), and
  ``first``, the first such time;
* ``folds``, ``max_fa``, ``fa_excess``, ``size_dev``, ``closest``: :func:`rotflow.metrics.summarize`
  over the same 63 times;
* ``build_ms``: the time to build the flow (frames, smoothing, prealignment).

Flows: the straight line; the rotational flow with neighbourhood frames and align none, rigid,
similarity; and the rotational flow with the neighbourhood rotations smoothed ``k`` times
(:func:`rotflow.frames.smooth_rotations`) for align none and rigid. It also says whether S[0] and
S[1] themselves self-intersect (the turn is rigid, so the turned S[1] does iff S[1] does).

Needs ``ipctk`` (pip install ipctk). The data folder holds ``meshes/caudate/caudate_{a,b}.vtk`` and
``meshes/bent/g01_bent{00,05,09}.vtk`` (legacy VTK, same faces within a pair).
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_DATA = ROOT.parent / "shared" / "data"
PAIRS = {
    "caudate a-b": ("meshes/caudate/caudate_a.vtk", "meshes/caudate/caudate_b.vtk"),
    "bent 00-05": ("meshes/bent/g01_bent00.vtk", "meshes/bent/g01_bent05.vtk"),
    "bent 00-09": ("meshes/bent/g01_bent00.vtk", "meshes/bent/g01_bent09.vtk"),
}
ANGLES = (0, 30, 60, 90, 150, 170)
SMOOTH = (0, 1, 2, 5, 10)
N_TIMES = 63


def flows(smooth_counts):
    """(label, method, align, smooth) of every flow measured."""
    out = [("straight", "straight", "none", 0)]
    out += [(f"rotational {a}", "rotational", a, 0) for a in ("none", "rigid", "similarity")]
    for a in ("none", "rigid"):
        out += [(f"rotational {a} smooth {k}", "rotational", a, k) for k in smooth_counts if k]
    return out


def turn(points, axis, degrees):
    from scipy.spatial.transform import Rotation

    c = points.mean(axis=0)
    r = Rotation.from_rotvec(np.radians(degrees) * np.asarray(axis, dtype=np.float64)).as_matrix()
    return (points - c) @ r.T + c


def load_pair(data: Path, names):
    from rotflow.io import read_shape

    a, b = (read_shape(data / n) for n in names)
    if a.faces is None or b.faces is None or not np.array_equal(a.faces, b.faces) or a.points.shape != b.points.shape:
        raise SystemExit(f"{names}: expected two meshes with the same faces")
    return a.points, b.points, np.asarray(a.faces, dtype=np.int64)


def measure(p0, p1, faces, method, align, smooth, times, cmesh):
    import ipctk

    import rotflow
    from rotflow.metrics import summarize

    t0 = time.perf_counter()
    flow = rotflow.flow_between(p0, p1, faces=faces, method=method, align=align, smooth=smooth)
    build = time.perf_counter() - t0
    pts = flow.positions(times)
    hits = np.array([ipctk.has_intersections(cmesh, np.ascontiguousarray(p)) for p in pts])
    s = summarize(flow, times, faces=faces)
    return {
        "collide": int(hits.sum()),
        "first": float(times[np.argmax(hits)]) if hits.any() else None,
        "folds": s["folds"],
        "max_fa": s["max_fa"],
        "fa_excess": s["fa_excess"],
        "size_dev": s["size_dev"],
        "closest": s["closest"],
        "build_ms": 1e3 * build,
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--data", type=Path, default=DEFAULT_DATA, help="the shared data folder (default: ../shared/data next to the repo)")
    ap.add_argument("--angles", type=float, nargs="+", default=ANGLES, help="turns of S[1] in degrees")
    ap.add_argument("--smooth", type=int, nargs="+", default=SMOOTH, help="smoothing iterations")
    ap.add_argument("--axis", type=float, nargs=3, default=(1.0, 2.0, 2.0), help="turning axis (normalised)")
    ap.add_argument("--pairs", nargs="+", choices=list(PAIRS), default=list(PAIRS))
    ap.add_argument("--json", type=Path, help="also write the rows as JSON")
    args = ap.parse_args(argv)

    import ipctk

    import rotflow

    axis = np.asarray(args.axis, dtype=np.float64)
    axis /= np.linalg.norm(axis)
    times = np.linspace(0.0, 1.0, N_TIMES)
    flow_list = flows(args.smooth)
    start = time.perf_counter()
    rows, ends = [], []
    print(f"# rotflow {rotflow.__version__}, ipctk {getattr(ipctk, '__version__', '?')}, numpy {np.__version__}, "
          f"python {platform.python_version()}, {platform.machine()}")
    print(f"# S[1] turned about its centroid, axis ({', '.join(f'{x:.4f}' for x in axis)}); {N_TIMES} times in [0, 1]\n")
    for pair in args.pairs:
        p0, p1, faces = load_pair(args.data, PAIRS[pair])
        f32 = faces.astype(np.int32)
        cmesh = ipctk.CollisionMesh(p0, ipctk.edges(f32), f32)
        rotflow.flow_between(p0, p1, faces=faces, smooth=1)  # warm up (imports, compiled kernels): not in build_ms
        ends.append({"pair": pair, "n": len(p0), "faces": len(faces),
                     "s0_intersects": bool(ipctk.has_intersections(cmesh, p0)),
                     "s1_intersects": bool(ipctk.has_intersections(cmesh, p1))})
        for deg in args.angles:
            p1t = turn(p1, axis, deg)
            for label, method, align, k in flow_list:
                r = measure(p0, p1t, faces, method, align, k, times, cmesh)
                rows.append({"pair": pair, "angle": deg, "flow": label, "method": method, "align": align, "smooth": k, **r})
                print(f"  {pair} {deg:g} {label}: {r['collide']} collide, {r['folds']} folds", file=sys.stderr, flush=True)
    wall = time.perf_counter() - start

    print("## End shapes\n")
    print("| pair | vertices | triangles | S[0] self-intersects | S[1] self-intersects |")
    print("|---|---:|---:|---|---|")
    for e in ends:
        print(f"| {e['pair']} | {e['n']} | {e['faces']} | {'yes' if e['s0_intersects'] else 'no'} | {'yes' if e['s1_intersects'] else 'no'} |")

    print(f"\n## Every flow (collide: times of {N_TIMES} at which S[t] self-intersects; first: the first such t)\n")
    print("| pair | turn (deg) | flow | collide | first | folds | max_fa | fa_excess | size_dev | closest | build (ms) |")
    print("|---|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|")
    for r in rows:
        first = "-" if r["first"] is None else f"{r['first']:.3f}"
        print(f"| {r['pair']} | {r['angle']:g} | {r['flow']} | {r['collide']} | {first} | {r['folds']} | {r['max_fa']:.4f} | "
              f"{r['fa_excess']:.4f} | {r['size_dev']:.4f} | {r['closest']:.3f} | {r['build_ms']:.0f} |")

    cases = len(args.pairs) * len(args.angles)
    print(f"\n## Per flow, over the {cases} cases ({len(args.pairs)} pairs x {len(args.angles)} turns)\n")
    print("| flow | cases with a collision | colliding times (sum) | max collide | folds (sum) | max folds | max fa_excess | max size_dev | median build (ms) |")
    print("|---|---:|---:|---:|---:|---:|---:|---:|---:|")
    for label, *_ in flow_list:
        rs = [r for r in rows if r["flow"] == label]
        print(f"| {label} | {sum(r['collide'] > 0 for r in rs)} | {sum(r['collide'] for r in rs)} | {max(r['collide'] for r in rs)} | "
              f"{sum(r['folds'] for r in rs)} | {max(r['folds'] for r in rs)} | {max(r['fa_excess'] for r in rs):.4f} | "
              f"{max(r['size_dev'] for r in rs):.4f} | {np.median([r['build_ms'] for r in rs]):.0f} |")
    print(f"\nwall time {wall:.1f} s")

    if args.json:
        args.json.write_text(json.dumps({"axis": axis.tolist(), "times": N_TIMES, "ends": ends, "rows": rows, "wall_s": wall}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
