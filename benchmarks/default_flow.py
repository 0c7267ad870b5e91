"""The default flow's exact collision verdicts beside the paper's flow and the straight line.

For the caudate pair and the bent-ellipsoid pairs, targets turned about their centroid about the
axis (1, 2, 2)/3: `rotflow.collisions.find_collisions` on the default rotational flow
(`align="auto"`, rigid prealignment), the paper's flow (`align="none"`) and the straight line.
Prints a markdown table. Usage: python benchmarks/default_flow.py [--data ../shared/data]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

DEFAULT_DATA = Path(__file__).resolve().parents[1].parent / "shared" / "data"
PAIRS = (("caudate", "meshes/caudate/caudate_a.vtk", "meshes/caudate/caudate_b.vtk", (0, 60, 90, 150, 170)),
         ("bent 00-03", "meshes/bent/g01_bent00.vtk", "meshes/bent/g01_bent03.vtk", (90, 150, 170)),
         ("bent 00-05", "meshes/bent/g01_bent00.vtk", "meshes/bent/g01_bent05.vtk", (90, 150, 170)),
         ("bent 00-09", "meshes/bent/g01_bent00.vtk", "meshes/bent/g01_bent09.vtk", (90, 150, 170)))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--data", type=Path, default=DEFAULT_DATA)
    args = ap.parse_args(argv)
    from rotflow import flow_between, so3
    from rotflow.collisions import find_collisions
    from rotflow.io import read_shape

    axis = np.array([1.0, 2.0, 2.0]) / 3.0
    flows = {"default (rigid)": dict(), "paper (align none)": dict(align="none"), "straight": dict(method="straight")}
    print("| pair | turn (deg) | " + " | ".join(flows) + " |")
    print("|---|---:|" + "---|" * len(flows))
    counts = {k: 0 for k in flows}
    start = time.perf_counter()
    for name, a, b, turns in PAIRS:
        sa, sb = read_shape(args.data / a), read_shape(args.data / b)
        c = sb.points.mean(axis=0)
        for deg in turns:
            p1 = (sb.points - c) @ so3.matrix_from_axis_angle(axis, np.radians(deg)).T + c
            cells = []
            for k, kw in flows.items():
                rep = find_collisions(flow_between(sa.points, p1, faces=sa.faces, **kw), faces=sa.faces)
                counts[k] += not rep.collision_free
                cells.append("free" if rep.collision_free else f"t* = {rep.first_collision:.4f}")
            print(f"| {name} | {deg} | " + " | ".join(cells) + " |", flush=True)
    print("\ncolliding cases: " + ", ".join(f"{k} {v}" for k, v in counts.items())
          + f" (of {sum(len(p[3]) for p in PAIRS)}); {time.perf_counter() - start:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
