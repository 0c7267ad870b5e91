"""Repair's last resort, constructed key shapes, on the pairs it exists for (docs/collisions.md, "Constructed keys").

    python benchmarks/construct.py                       # all four cases, table on stdout
    python benchmarks/construct.py --json out.json       # and the records
    python benchmarks/construct.py --cases body plate
    python benchmarks/construct.py --smoke               # a 242-vertex body only (tests/test_benchmarks_smoke.py)

A measurement, not a test. Cases (same connectivity at both ends):

* ``body``: :func:`rotflow.examples.articulated_pair` (1,986 vertices), arms bent 110 degrees forward, then back;
* ``caudate150``, ``caudate170``: tests/data/caudate a -> b, b turned 150 / 170 degrees about its centroid about
  (1, 2, 2) / 3, ``align="none"`` (the paper's flow);
* ``plate``: :func:`rotflow.examples.bent_plate_pair` (2,000 vertices), flat -> U.

For each: :func:`rotflow.collisions.construct_path` on the unaligned rotational flow (the wall time includes the
certificate), its keys, the certificate, ipctk's static test at 129 and 513 evenly spaced times, both ends bit for
bit, and the distortion (area and volume: largest deviation from the linear trend; edge strain: largest
``|l / l_lin - 1|``; 513 times) of the constructed path beside the original flow's and the straight line's; also
what :func:`rotflow.collisions.repair` does with the original (a candidate, or construction). Needs ipctk and pyvista.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
CAUDATE = ROOT / "tests" / "data" / "caudate"
N_DIST = 513


def caudate(turn_deg: float, files=(CAUDATE / "caudate_a.vtk", CAUDATE / "caudate_b.vtk")):
    """A real pair (default the caudates), b turned ``turn_deg`` about its centroid about (1, 2, 2) / 3."""
    from rotflow.io import read_shape
    from rotflow.so3 import matrix_from_axis_angle

    a, b = (read_shape(f) for f in files)
    p0, p1 = np.asarray(a.points, float), np.asarray(b.points, float)
    c = p1.mean(axis=0)
    rot = matrix_from_axis_angle(np.array([1.0, 2.0, 2.0]) / 3.0, np.radians(turn_deg))
    return p0, (p1 - c) @ rot.T + c, np.asarray(a.faces, np.int64)


def cases():
    from rotflow.examples import articulated_pair, bent_plate_pair

    bent = (ROOT / "tests" / "data" / "bent" / "g01_bent00.vtk", ROOT / "tests" / "data" / "bent" / "g01_bent09.vtk")
    return {"body": articulated_pair, "caudate150": lambda: caudate(150.0), "caudate170": lambda: caudate(170.0),
            "bent150": lambda: caudate(150.0, bent), "bent170": lambda: caudate(170.0, bent),
            "plate": bent_plate_pair, "small_body": lambda: articulated_pair(rings=20, around=12)}


def ipctk_hits(flow, faces, n):
    import ipctk

    f32 = np.ascontiguousarray(faces, dtype=np.int32)
    mesh = ipctk.CollisionMesh(np.ascontiguousarray(flow.positions(0.0)), ipctk.edges(f32), f32)
    return sum(bool(ipctk.has_intersections(mesh, np.ascontiguousarray(x))) for x in flow.positions(np.linspace(0, 1, n)))


def run_case(name, make):
    from rotflow import flow_between
    from rotflow.collisions import RepairError, find_collisions, repair
    from rotflow.collisions.construct import construct_path, distortion

    p0, p1, f = make()
    flow = flow_between(p0, p1, faces=f, align="none")
    straight = flow_between(p0, p1, faces=f, method="straight", align="none")
    before = find_collisions(flow, faces=f)
    t = time.perf_counter()
    path = construct_path(flow, f, report=before)
    seconds = time.perf_counter() - t
    info = path.construct_info
    t = time.perf_counter()
    try:
        fixed = repair(flow, faces=f, report=before)
        repaired = fixed.repair_info.method
    except RepairError as exc:
        fixed, repaired = None, f"refused: {exc}"
    repair_s = time.perf_counter() - t
    # what --repair gives (the old candidates where one is free): its distortion and ipctk's verdict beside
    fixed_row = None if fixed is None else {"distortion": distortion(fixed, f, N_DIST), "ipctk_129": ipctk_hits(fixed, f, 129)}
    return {
        "case": name, "vertices": len(p0), "seconds": round(seconds, 1), "keys": info.keys,
        "key_times": [round(k, 4) for k in info.key_times], "rounds": info.rounds,
        "certificate": info.certificate.collision_free,
        "ipctk_129": ipctk_hits(path, f, 129), "ipctk_513": ipctk_hits(path, f, 513),
        "ends_exact": bool(np.array_equal(path.positions(0.0), p0) and np.array_equal(path.positions(1.0), p1)),
        "constructed": distortion(path, f, N_DIST), "original": distortion(flow, f, N_DIST),
        "straight": distortion(straight, f, N_DIST),
        "original_first_collision": before.first_collision,
        "straight_first_collision": find_collisions(straight, faces=f).first_collision,
        "original_ipctk_129": ipctk_hits(flow, f, 129), "straight_ipctk_129": ipctk_hits(straight, f, 129),
        "repair": repaired, "repair_seconds": round(repair_s, 1), "repaired": fixed_row,
        "solver": {k: getattr(info, k) for k in ("newton_steps", "ccd_cuts", "barrier_steps", "dhat", "end_residual")},
    }


def _repaired(r, pct) -> str:
    """What ``--repair`` gave, where it is not the constructed path: its area deviation and ipctk's hits."""
    got = r.get("repaired")
    if got is None or r["repair"] in ("constructed keys", "none"):
        return ""
    return f": area dev {pct(got['distortion']['area'])}, ipctk {got['ipctk_129']}/129"


def table(rows) -> str:
    pct = lambda v: "-" if v is None else f"{100 * v:.2f} %"  # noqa: E731
    head = ("| case | vertices | time | keys | certificate | ipctk hits /129 (/513) | ends exact | area dev: constructed; "
            "original; straight | volume dev | edge strain | repair of the original |")
    lines = [head, "| --- | ---: | ---: | ---: | --- | ---: | --- | --- | --- | --- | --- |"]
    for r in rows:
        c, o, s = r["constructed"], r["original"], r["straight"]
        lines.append(
            f"| {r['case']} | {r['vertices']} | {r['seconds']:.1f} s | {r['keys']} | "
            f"{'free' if r['certificate'] else 'COLLIDES'} | {r['ipctk_129']} ({r['ipctk_513']}); original "
            f"{r['original_ipctk_129']}, straight {r['straight_ipctk_129']} | {r['ends_exact']} | "
            f"{pct(c['area'])}; {pct(o['area'])}; {pct(s['area'])} | {pct(c['volume'])}; {pct(o['volume'])}; "
            f"{pct(s['volume'])} | {pct(c['edge_strain'])}; {pct(o['edge_strain'])}; {pct(s['edge_strain'])} | "
            f"{r['repair']} ({r['repair_seconds']:.1f} s){_repaired(r, pct)} |")
    return "\n".join(lines)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cases", nargs="*", default=["body", "caudate150", "caudate170", "bent150", "bent170", "plate"])
    parser.add_argument("--json", type=Path)
    parser.add_argument("--smoke", action="store_true", help="the small body only")
    args = parser.parse_args(argv)
    if args.smoke:
        args.cases = ["small_body"]
    rows = []
    for name in args.cases:
        rows.append(run_case(name, cases()[name]))
        print(json.dumps(rows[-1]), flush=True)
    print(table(rows))
    if args.json:
        args.json.write_text(json.dumps(rows, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
