"""Collision check and repair by size, beside ipctk's static test at 128 times of the same path.

    python benchmarks/collisions_scale.py                 # the caudate pair Loop-subdivided 0, 2, 3 and 4 times
    python benchmarks/collisions_scale.py --levels 0 2    # fewer sizes
    python benchmarks/collisions_scale.py --smoke         # the caudate pair only, 8 samples: only check that it runs

The real caudate pair of two subjects (1,002 vertices), Loop-subdivided (trimesh) 2, 3 and 4 times
(16,002, 64,002 and 256,002 vertices), the target turned 90 degrees about (1, 2, 2) / 3 and the
rotational flow built with ``align="none"``: a path that passes the organ through itself (t* near
0.25 on the caudate). For each size, in one process, one after the other:

* ``find_collisions`` of the whole path (exact: the first contact time t*, nothing sampled), warm
  (a first call untimed loads or compiles the kernels);
* ``ipctk.has_intersections`` at 128 evenly spaced times of the same path, positions included (a
  static test: a collision between samples is not seen);
* ``repair`` (sizes up to ``--repair-up-to`` vertices; each attempt is a whole detection) and the
  detector's verdict on the repaired path.

Needs ipctk and trimesh (pip install -e ".[test,bench]"). A measurement, not a test.
"""

from __future__ import annotations

import argparse
import platform
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
AXIS = np.array([1.0, 2.0, 2.0]) / 3


def pair(level: int):
    from collisions import load_mesh_pair, subdivided, turn  # this folder's benchmark of the detector

    v0, v1, f = subdivided(*load_mesh_pair(ROOT / "tests" / "data", "caudate/caudate_a.vtk", "caudate/caudate_b.vtk"), level)
    return v0, turn(v1, AXIS, 90), f


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--levels", type=int, nargs="+", default=[0, 2, 3, 4], help="Loop subdivisions of the caudate pair")
    ap.add_argument("--repair-up-to", type=int, default=70_000, help="repair sizes up to this many vertices")
    ap.add_argument("--samples", type=int, default=128, help="ipctk's sampled times")
    ap.add_argument("--smoke", action="store_true", help="the caudate pair only, 8 samples")
    args = ap.parse_args(argv)
    if args.smoke:
        args.levels, args.samples = [0], 8
    import ipctk

    import rotflow
    from rotflow._kernels import backend
    from rotflow.collisions import find_collisions, repair

    rows = []
    for level in args.levels:
        p, q, f = pair(level)
        flow = rotflow.flow_between(p, q, faces=f, align="none")
        find_collisions(flow, faces=f)  # kernels loaded (or compiled) before the timing
        t0 = time.perf_counter()
        report = find_collisions(flow, faces=f)
        detect = time.perf_counter() - t0
        f32 = f.astype(np.int32)
        mesh = ipctk.CollisionMesh(p, ipctk.edges(f32), f32)
        times = np.linspace(0.0, 1.0, args.samples)
        t0 = time.perf_counter()
        hits = [ipctk.has_intersections(mesh, np.ascontiguousarray(x)) for s in range(0, len(times), 16)
                for x in flow.positions(times[s:s + 16])]
        sampled = time.perf_counter() - t0
        first = times[int(np.argmax(hits))] if any(hits) else None
        fix = after = None
        if len(p) <= args.repair_up_to:
            t0 = time.perf_counter()
            fixed = repair(flow, faces=f)
            fix = time.perf_counter() - t0
            after = find_collisions(fixed, faces=f).collision_free
        rows.append((len(p), len(f), report.first_collision, detect, first, sum(hits), sampled, fix, after))
        print(f"  {len(p)} vertices: check {detect:.2f} s, ipctk x {args.samples} {sampled:.2f} s, repair "
              f"{'-' if fix is None else f'{fix:.1f} s'}", file=sys.stderr, flush=True)
    print(f"rotflow {rotflow.__version__}, ipctk {getattr(ipctk, '__version__', '?')}, numpy {np.__version__}, python "
          f"{platform.python_version()}, {platform.machine()}; kernels: {backend._CHOICE} (numba from "
          f"{backend.NUMBA_FROM:,} vertices' worth of work). Produced by `python benchmarks/collisions_scale.py`.\n")
    print(f"| vertices | triangles | t* (exact) | check (s) | first sampled hit | sampled hits of {args.samples} | "
          f"ipctk x {args.samples} (s) | ipctk / check | repair (s) | repaired path |")
    print("|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|")
    for n, m, t_star, detect, first, nhits, sampled, fix, after in rows:
        print(f"| {n:,} | {m:,} | {'free' if t_star is None else f'{t_star:.4f}'} | {detect:.2f} | "
              f"{'-' if first is None else f'{first:.4f}'} | {nhits} | {sampled:.2f} | {sampled / detect:.1f} | "
              f"{'-' if fix is None else f'{fix:.1f}'} | {'-' if after is None else ('collision-free' if after else 'collides')} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
