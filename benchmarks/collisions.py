"""Exact collision detection and repair along flows, checked against dense static sampling.

    python benchmarks/collisions.py                          # data in ../shared/data (next to the repo)
    python benchmarks/collisions.py --data DIR --json out.json
    python benchmarks/collisions.py --quick                  # fewer cases, 128 samples (a smoke run)

A measurement, not a test. Three parts:

1. **Zero missed collisions.** For each case (bent ellipsoids, caudate, the paper's Fig. 4 bottom
   pairs, s-reps of the twisted-ellipsoid cohort, a synthetic GIfTI white/pial pair), for the
   rotational (``align="none"``) and the straight flow: :func:`rotflow.collisions.find_collisions`'s
   verdict and t*, beside a static test at 1024 evenly spaced times in [0, 1]
   (``ipctk.has_intersections`` on ``ipctk.CollisionMesh(V0, ipctk.edges(F), F)``; 2D curves: the
   same on a CollisionMesh of 2D vertices and the curve's edges). A sampled intersection at a time
   before t* (or on a path the detector calls collision-free) would be a detector miss.
   ipctk's static test reports crossings of an edge and a triangle sharing no vertex; the detector
   also reports touching (within 1e-9 of the shapes' size) and folds (a vertex meeting a triangle
   next to it), so its t* may come before the first sampled intersection, or a path may collide by
   the detector and never by sampling.
2. **Speed.** A ~10^4-vertex mesh (caudate pair, Loop-subdivided twice, target turned 90 degrees):
   the detector on the whole path against 128 static tests with ipctk and with libigl
   (``igl.copyleft.cgal.remesh_self_intersections(..., detect_only=True, first_only=True)``; the PyPI
   wheel of libigl 2.6 has no ``fast_find_self_intersections``), positions included; rounds
   interleaved, medians.
3. **Repair.** Every colliding rotational case: :func:`rotflow.collisions.repair`, checked by the
   detector and by 1024-time ipctk sampling, both ends exact, and its cost (FA excess, mean path
   deviation from the unrepaired flow and from the straight line).

Targets are turned about their centroid about the fixed oblique unit axis (1, 2, 2) / 3 (``--axis``).
Needs ipctk, libigl, trimesh, nibabel, pyvista (pip install -e ".[test,bench]").
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_DATA = ROOT.parent / "shared" / "data"
N_DENSE = 1024
N_SPEED = 128
N_DEV = 41


# -- shapes ----------------------------------------------------------------------------------------

def turn(points, axis, degrees):
    from scipy.spatial.transform import Rotation

    c = points.mean(axis=0)
    r = Rotation.from_rotvec(np.radians(degrees) * np.asarray(axis, dtype=np.float64)).as_matrix()
    return (points - c) @ r.T + c


def load_mesh_pair(data: Path, a: str, b: str):
    from rotflow.io import read_shape

    s, t = read_shape(data / a), read_shape(data / b)
    if s.faces is None or not np.array_equal(s.faces, t.faces):
        raise SystemExit(f"{a}, {b}: expected two meshes with the same faces")
    return np.asarray(s.points, np.float64), np.asarray(t.points, np.float64), np.asarray(s.faces, np.int64)


def subdivided(p0, p1, faces, levels: int):
    """Both meshes Loop-subdivided ``levels`` times (trimesh) on one face list: ``(v0, v1, faces)``."""
    import trimesh

    if not levels:
        return np.asarray(p0, np.float64), np.asarray(p1, np.float64), np.asarray(faces, np.int64)
    v0, f0 = trimesh.remesh.subdivide_loop(p0, faces, iterations=levels)
    v1, f1 = trimesh.remesh.subdivide_loop(p1, faces, iterations=levels)
    if not np.array_equal(f0, f1):
        raise SystemExit("Loop subdivision gave different faces")
    return np.asarray(v0, np.float64), np.asarray(v1, np.float64), np.asarray(f0, np.int64)


def fig4_bottom():
    """The paper's Fig. 4 bottom panes 1 and 4, as rotflow.cli.reproduce.paper builds them."""
    from rotflow import shapes
    from rotflow.correspondence import best_cyclic_shift

    e = shapes.ellipse(64, 2.0, 1.0)
    b0, b1 = shapes.bend(e, 0.5), shapes.bend(e, -0.5) + [0.0, 0.6]
    order, _ = best_cyclic_shift(b0, b1, allow_reverse=True)
    return {"bottom 1 (concave to convex)": (b0, b1), "bottom 4 (correspondence repaired)": (b0, b1[order])}


def srep_pairs(data: Path, quick: bool):
    from rotflow.io.srep_shanapy import read_shanapy

    root = data / "cohorts" / "srep-twist"
    pairs = [("bent", "top_srep_twist0", "bent", "top_srep_twist1"), ("bent", "top_srep_twist0", "bent", "top_srep_twist5"),
             ("bent", "top_srep_twist0", "bent", "top_srep_twist10"), ("control", "top_srep_twist0", "control", "top_srep_twist1"),
             ("control", "top_srep_twist0", "control", "bot_srep_twist0"),
             ("bent", "top_srep_twist0", "control", "top_srep_twist0")]
    if quick:
        pairs = pairs[:2]
    out = []
    for g0, a, g1, b in pairs:
        out.append((f"{g0}/{a} -> {g1}/{b}", read_shanapy(root / g0 / f"{a}.vtk"), read_shanapy(root / g1 / f"{b}.vtk")))
    return out


def turn_model(model, axis, degrees):
    """A medial model turned rigidly about its hubs' centroid."""
    from scipy.spatial.transform import Rotation

    r = Rotation.from_rotvec(np.radians(degrees) * np.asarray(axis, dtype=np.float64)).as_matrix()
    c = model.hubs.mean(axis=0)
    return model.copy(hubs=(model.hubs - c) @ r.T + c, up_dirs=model.up_dirs @ r.T, down_dirs=model.down_dirs @ r.T,
                      crest_dirs=model.crest_dirs @ r.T, crest_bases=(model.crest_bases - c) @ r.T + c)


def vertex_normals(v, f):
    fn = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])  # area-weighted
    n = np.zeros_like(v)
    for k in range(3):
        np.add.at(n, f[:, k], fn)
    return n / np.linalg.norm(n, axis=1, keepdims=True)


def gifti_pair(folder: Path, subdivisions: int = 5, k: int = 6):
    """A synthetic white surface (folded icosphere) and its pial surface, written as .surf.gii and read back."""
    import nibabel as nib
    from nibabel.gifti import GiftiDataArray, GiftiImage

    from rotflow import shapes
    from rotflow.io import read_shape

    p, f = shapes.icosphere(subdivisions)
    theta = np.arccos(np.clip(p[:, 2], -1, 1))
    phi = np.arctan2(p[:, 1], p[:, 0])
    # folds r = 1 + 0.15 sin(k theta) sin(k phi), damped by sin(theta)^2 so the surface stays smooth at the
    # poles (undamped it has a cone point there, and the pial surface pushed out from it crosses itself)
    white = p * (1.0 + 0.15 * np.sin(k * theta) * np.sin(k * phi) * np.sin(theta) ** 2)[:, None]
    thickness = 0.05 + 0.025 * np.sin(3 * theta) * np.cos(2 * phi)  # 0.025 .. 0.075
    pial = white + thickness[:, None] * vertex_normals(white, f)
    paths = []
    for name, v in (("white", white), ("pial", pial)):
        img = GiftiImage(darrays=[
            GiftiDataArray(v.astype(np.float32), intent="NIFTI_INTENT_POINTSET", datatype="NIFTI_TYPE_FLOAT32"),
            GiftiDataArray(f.astype(np.int32), intent="NIFTI_INTENT_TRIANGLE", datatype="NIFTI_TYPE_INT32"),
        ])
        path = folder / f"synthetic.{name}.surf.gii"
        nib.save(img, str(path))
        paths.append(path)
    s, t = (read_shape(x) for x in paths)
    if not np.array_equal(s.faces, t.faces) or not np.array_equal(np.asarray(s.faces), f):
        raise SystemExit("GIfTI round trip: faces changed")
    return np.asarray(s.points, np.float64), np.asarray(t.points, np.float64), np.asarray(s.faces, np.int64)


# -- the static test -------------------------------------------------------------------------------

class Sampler:
    """Static intersection test (ipctk) of a moving shape at many times."""

    def __init__(self, v0, faces=None, edges=None, index=None):
        import ipctk

        self.ipctk = ipctk
        self.index = index  # positions -> the sampled vertices (welded medial boundary)
        v0 = np.ascontiguousarray(v0 if index is None else v0[index], dtype=np.float64)
        if faces is not None:
            f32 = np.ascontiguousarray(faces, dtype=np.int32)
            self.mesh = ipctk.CollisionMesh(v0, ipctk.edges(f32), f32)
        else:
            self.mesh = ipctk.CollisionMesh(v0, np.ascontiguousarray(edges, dtype=np.int32))

    def hits(self, positions, times, chunk: int = 64):
        out = np.zeros(len(times), dtype=bool)
        for s in range(0, len(times), chunk):
            x = positions(times[s:s + chunk])
            if self.index is not None:
                x = x[:, self.index]
            for i, xi in enumerate(x):
                out[s + i] = self.ipctk.has_intersections(self.mesh, np.ascontiguousarray(xi, dtype=np.float64))
        return out


def adjacency_label(contact, edge_set):
    """'1 edge apart' if a mesh edge joins a vertex of one element to a vertex of the other, else 'apart'."""
    if contact.kind == "degenerate":
        return "degenerate triangle"
    joined = any((min(u, v), max(u, v)) in edge_set for u in contact.first for v in contact.second)
    return "1 edge apart" if joined else "apart"


# -- part 1 ----------------------------------------------------------------------------------------

def check(case, flow, sampler, elements, edge_set, times, n_vertices):
    from rotflow.collisions import find_collisions

    t0 = time.perf_counter()
    rep = find_collisions(flow, **elements)
    t_det = time.perf_counter() - t0
    pos = flow.boundary if hasattr(flow, "hub_flow") else flow.positions
    t0 = time.perf_counter()
    hits = sampler.hits(pos, times)
    t_smp = time.perf_counter() - t0
    inner = hits[1:-1]
    first_s = float(times[1:-1][np.argmax(inner)]) if inner.any() else None
    t_star = rep.first_collision
    slack = 2 * rep.stats.get("time_tol", 1e-9) + 1e-12
    missed = first_s is not None and (t_star is None or first_s < t_star - slack)
    c = rep.contacts[0] if rep.contacts else None
    if c is None:
        where = "-"
    else:
        b = (c.first + c.second)
        where = f"{c.kind}, {adjacency_label(c, edge_set)}"
        if any(v >= n_vertices for v in b):
            where += ", spoke/hub"
    return {
        **case,
        "detector_free": rep.collision_free, "t_star": t_star, "contact": where,
        "in_source": len(rep.in_source), "in_target": len(rep.in_target),
        "end0_hit": bool(hits[0]), "end1_hit": bool(hits[-1]),
        "first_sampled": first_s, "n_sampled_hits": int(inner.sum()),
        "detector_miss": bool(missed),
        "between_samples": bool(t_star is not None and first_s is None),
        "detector_s": t_det, "sampling_s": t_smp, "chords": rep.stats.get("chords"),
    }


def mesh_cases(args, data):
    """(family, case, turn, p0, p1, faces) of the mesh pairs."""
    out = []
    bent_targets = ("g01_bent03", "g01_bent05", "g01_bent09") if not args.quick else ("g01_bent05",)
    bent_turns = (0, 90, 150, 170) if not args.quick else (0, 150)
    for name in bent_targets:
        p0, p1, f = load_mesh_pair(data, "meshes/bent/g01_bent00.vtk", f"meshes/bent/{name}.vtk")
        for deg in bent_turns:
            out.append(("bent", f"g01_bent00 -> {name}", deg, p0, turn(p1, args.axis, deg), f))
    p0, p1, f = load_mesh_pair(data, "meshes/caudate/caudate_a.vtk", "meshes/caudate/caudate_b.vtk")
    for deg in ((0, 60, 90, 150, 170) if not args.quick else (0, 90)):
        out.append(("caudate", "caudate_a -> caudate_b", deg, p0, turn(p1, args.axis, deg), f))
    return out


def part1(args, data, times, tmp):
    import rotflow
    from rotflow.medial import MedialFlow, MedialStraightFlow
    from rotflow.medial.boundary import boundary_faces, boundary_points
    from rotflow.neighbours import mesh_edges

    rows, keep = [], {}  # keep: the rotational flows that collide, for repair

    def edge_set_of(faces, n):
        e = mesh_edges(faces, n)
        return {(int(min(a, b)), int(max(a, b))) for a, b in e}

    meshes = mesh_cases(args, data)
    w, p, f = gifti_pair(tmp, 5 if not args.quick else 4)
    for deg in ((0, 90, 150) if not args.quick else (0, 90)):
        meshes.append(("gifti", f"white -> pial ({len(w)} vertices)", deg, w, turn(p, args.axis, deg), f))
    for family, name, deg, p0, p1, faces in meshes:
        sampler = Sampler(p0, faces)
        es = edge_set_of(faces, len(p0))
        for method in ("rotational", "straight"):
            flow = rotflow.flow_between(p0, p1, faces=faces, method=method, align="none")
            case = {"family": family, "case": name, "turn": deg, "method": method, "n": len(p0)}
            r = check(case, flow, sampler, {"faces": faces}, es, times, len(p0))
            rows.append(r)
            log(r)
            if method == "rotational" and not r["detector_free"]:
                keep[(family, name, deg)] = dict(p0=p0, p1=p1, faces=faces, flow=flow, sampler=sampler, kind="mesh")

    for name, (b0, b1) in fig4_bottom().items():
        n = len(b0)
        edges = np.c_[np.arange(n), (np.arange(n) + 1) % n]
        sampler = Sampler(b0, edges=edges)
        es = {(int(min(a, b)), int(max(a, b))) for a, b in edges}
        for method in ("rotational", "straight"):
            flow = rotflow.flow_between(b0, b1, method=method, align="none", closed=True)
            case = {"family": "fig4", "case": name, "turn": 0, "method": method, "n": n}
            r = check(case, flow, sampler, {"closed": True}, es, times, n)
            rows.append(r)
            log(r)
            if method == "rotational" and not r["detector_free"]:
                keep[("fig4", name, 0)] = dict(p0=b0, p1=b1, faces=None, flow=flow, sampler=sampler, kind="curve")

    sreps = srep_pairs(data, args.quick)
    first = sreps[0]
    sreps.append((first[0] + " (target turned 150)", first[1], turn_model(first[2], args.axis, 150)))
    for name, m0, m1 in sreps:
        b = boundary_points(m0)
        faces = boundary_faces(m0)
        # spine twins (lines l and L - l share their spine atom) give coincident boundary points:
        # weld them for the static test (they stay coincident along both flows; checked below)
        _, index, inverse = np.unique(b, axis=0, return_index=True, return_inverse=True)
        inverse = inverse.reshape(-1)
        wf = inverse[faces]
        wf = wf[(wf[:, 0] != wf[:, 1]) & (wf[:, 1] != wf[:, 2]) & (wf[:, 0] != wf[:, 2])]
        sampler = Sampler(b, wf, index=index)
        es = edge_set_of(faces, len(b))
        for label, cls in (("rotational", MedialFlow), ("straight", MedialStraightFlow)):
            flow = cls(m0, m1)
            drift = max(float(np.abs(flow.boundary(t) - flow.boundary(t)[index][inverse]).max()) for t in (0.25, 0.5, 0.75))
            case = {"family": "s-rep", "case": name, "turn": 150 if "turned" in name else 0, "method": label,
                    "n": len(b), "twins_welded": int(len(b) - len(index)), "twin_drift": drift}
            r = check(case, flow, sampler, {}, es, times, len(b))
            rows.append(r)
            log(r)
            if label == "rotational" and not r["detector_free"]:
                keep[("s-rep", name, case["turn"])] = dict(p0=b, p1=boundary_points(m1), faces=None, flow=flow, sampler=sampler, kind="medial")
    return rows, keep


# -- part 2 ----------------------------------------------------------------------------------------

def part2(args, data):
    import igl.copyleft.cgal as cgal
    import ipctk

    import rotflow
    from rotflow.collisions import find_collisions

    p0, p1, f = load_mesh_pair(data, "meshes/caudate/caudate_a.vtk", "meshes/caudate/caudate_b.vtk")
    levels = 2 if not args.quick else 1
    v0, v1, f2 = subdivided(p0, p1, f, levels)
    v1 = turn(v1, args.axis, 90)
    f32 = f2.astype(np.int32)
    cmesh = ipctk.CollisionMesh(v0, ipctk.edges(f32), f32)
    times = np.linspace(0.0, 1.0, N_SPEED)
    flows = {"straight": rotflow.flow_between(v0, v1, faces=f2, method="straight", align="none"),
             "rotational, align rigid": rotflow.flow_between(v0, v1, faces=f2, method="rotational", align="rigid")}

    def detector(flow):
        return find_collisions(flow, faces=f2)

    def ipc(flow):
        hit = False
        for s in range(0, len(times), 32):
            for x in flow.positions(times[s:s + 32]):
                hit |= ipctk.has_intersections(cmesh, np.ascontiguousarray(x))
        return hit

    def libigl(flow):
        hit = False
        for s in range(0, len(times), 32):
            for x in flow.positions(times[s:s + 32]):
                hit |= len(cgal.remesh_self_intersections(np.ascontiguousarray(x), f2, detect_only=True, first_only=True)[2]) > 0
        return hit

    # warm up (numba kernels, ipctk/CGAL first calls)
    ipctk.has_intersections(cmesh, v0)
    cgal.remesh_self_intersections(v0, f2, detect_only=True, first_only=True)
    verdicts = {k: detector(fl) for k, fl in flows.items()}
    tests = (("detector (exact, whole path)", detector), (f"ipctk has_intersections x {N_SPEED}", ipc),
             (f"libigl remesh_self_intersections x {N_SPEED}", libigl))
    secs = {(k, name): [] for k in flows for name, _ in tests}
    results = {}
    for _ in range(args.rounds):
        for k, fl in flows.items():
            for name, fn in tests:
                t0 = time.perf_counter()
                res = fn(fl)
                secs[(k, name)].append(time.perf_counter() - t0)
                results[(k, name)] = res
        print(f"  speed round done", file=sys.stderr, flush=True)
    rows = []
    for k in flows:
        base = float(np.median(secs[(k, tests[0][0])]))
        for name, _ in tests:
            med = float(np.median(secs[(k, name)]))
            res = results[(k, name)]
            verdict = ("collision-free" if res.collision_free else f"collides at {res.first_collision:.4f}") if name.startswith("detector") \
                else ("intersection found" if res else "no intersection")
            rows.append({"flow": k, "test": name, "median_s": med, "all_s": secs[(k, name)], "ratio_to_detector": med / base,
                         "verdict": verdict, "stats": verdicts[k].stats if name.startswith("detector") else None})
    return {"vertices": len(v0), "triangles": len(f2), "subdivisions": levels, "rows": rows}


# -- part 3 ----------------------------------------------------------------------------------------

def part3(keep, times):
    import rotflow
    from rotflow.collisions import RepairError, find_collisions, repair
    from rotflow.metrics import summarize

    rows = []
    t_dev = np.linspace(0.0, 1.0, N_DEV)
    for (family, name, deg), k in keep.items():
        row = {"family": family, "case": name, "turn": deg}
        flow = k["flow"]
        if k["kind"] == "medial":
            try:
                repair(flow)
                row["error"] = "repair returned a flow for a medial flow (not checked here)"
            except RepairError as exc:
                row["error"] = f"RepairError: {exc}"
            rows.append(row)
            log(row)
            continue
        elements = {"faces": k["faces"]} if k["faces"] is not None else {"closed": True}
        t0 = time.perf_counter()
        try:
            fixed = repair(flow, **elements)
        except RepairError as exc:
            row["error"] = f"RepairError: {exc}"
            row["repair_s"] = time.perf_counter() - t0
            rows.append(row)
            log(row)
            continue
        row["repair_s"] = time.perf_counter() - t0
        info = fixed.repair_info
        rep = find_collisions(fixed, **elements)
        hits = k["sampler"].hits(fixed.positions, times)
        p0, p1 = k["p0"], k["p1"]
        straight = rotflow.flow_between(p0, p1, faces=k["faces"], method="straight", align="none")
        x_fix, x_orig, x_str = fixed.positions(t_dev), flow.positions(t_dev), straight.positions(t_dev)
        diag = float(np.linalg.norm(p0.max(axis=0) - p0.min(axis=0)))
        dev = lambda a, b: float(np.linalg.norm(a - b, axis=-1).mean() / diag)  # noqa: E731
        summ = (lambda fl: summarize(fl, faces=k["faces"])) if k["faces"] is not None else (lambda fl: summarize(fl, closed=True))
        row.update({
            "method": info.method, "blend": info.blend, "rings": info.rings, "vertices_changed": info.vertices_changed,
            "n": len(p0), "max_rotation_change_deg": info.max_rotation_change_deg, "attempts": len(info.attempts),
            "detector_free": rep.collision_free, "t_star_after": rep.first_collision, "sampled_hits": int(hits.sum()),
            "ends_exact": bool(np.array_equal(fixed.positions(0.0), p0) and np.array_equal(fixed.positions(1.0), p1)),
            "fa_excess": summ(fixed)["fa_excess"], "fa_excess_orig": summ(flow)["fa_excess"], "fa_excess_straight": summ(straight)["fa_excess"],
            "dev_orig": dev(x_fix, x_orig), "dev_straight": dev(x_fix, x_str), "dev_orig_straight": dev(x_orig, x_str),
        })
        rows.append(row)
        log(row)
    return rows


# -- output ----------------------------------------------------------------------------------------

def log(r):
    print("  " + ", ".join(f"{k}={v:.4g}" if isinstance(v, float) else f"{k}={v}" for k, v in r.items()
                           if k in ("family", "case", "turn", "method", "detector_free", "t_star", "first_sampled", "error", "detector_miss")),
          file=sys.stderr, flush=True)


def fmt_t(t):
    return "-" if t is None else f"{t:.4f}"


def print_part1(rows):
    print("## 1. Detector against dense static sampling\n")
    print(f"`t*`: the detector's first contact; `first sampled`: first of the {N_DENSE} evenly spaced times in [0, 1] (ends "
          "excluded) at which ipctk finds an edge-triangle crossing (2D: segment crossing); `hits`: how many of the "
          f"{N_DENSE - 2} interior times intersect; `S0/S1 pairs`: element pairs already touching in S[0] / S[1] "
          "(left out of the detector's verdict); `missed`: sampling found an intersection before t* or on a path the "
          "detector calls free (a detector bug); `between samples`: the detector finds a contact and no sample "
          "intersects. The contact column names the first contact's kind and whether a mesh edge joins its two elements "
          "(neighbours sharing no vertex: a fold starting) or they are apart; `spoke/hub`: a spoke of the s-rep is involved.\n")
    print("| family | case | turn (deg) | flow | detector | t* | first contact | S0/S1 pairs | first sampled | hits | missed | between samples | detector (s) | sampling (s) |")
    print("|---|---|---:|---|---|---:|---|---:|---:|---:|---|---|---:|---:|")
    for r in rows:
        ends = f"{r['in_source']}/{r['in_target']}"
        if r["end0_hit"] or r["end1_hit"]:
            ends += f" (ipctk: S0 {'x' if r['end0_hit'] else 'ok'}, S1 {'x' if r['end1_hit'] else 'ok'})"
        print(f"| {r['family']} | {r['case']} | {r['turn']:g} | {r['method']} | {'free' if r['detector_free'] else 'collides'} | "
              f"{fmt_t(r['t_star'])} | {r['contact']} | {ends} | {fmt_t(r['first_sampled'])} | {r['n_sampled_hits']} | "
              f"{'**YES**' if r['detector_miss'] else 'no'} | {'yes' if r['between_samples'] else '-'} | {r['detector_s']:.2f} | {r['sampling_s']:.2f} |")
    n_miss = sum(r["detector_miss"] for r in rows)
    n_col = sum(not r["detector_free"] for r in rows)
    n_smp = sum(r["first_sampled"] is not None for r in rows)
    n_between = sum(r["between_samples"] for r in rows)
    earlier = [r["first_sampled"] - r["t_star"] for r in rows if r["t_star"] is not None and r["first_sampled"] is not None]
    print(f"\n**{len(rows)} flows: {n_miss} detector misses.** The detector finds a collision on {n_col}, sampling on {n_smp}; "
          f"on {n_between} the detector's contact falls between samples or never becomes a crossing ipctk sees. Where both "
          f"find one, the first sampled time comes {min(earlier, default=0):.4f} to {max(earlier, default=0):.4f} after t* "
          f"(median {np.median(earlier) if earlier else 0:.4f}).")
    srep = [r for r in rows if r["family"] == "s-rep"]
    if srep:
        print(f"\ns-rep boundaries: {srep[0]['twins_welded']} coincident spine-twin boundary points welded for the static test "
              f"(largest twin separation along the flows {max(r['twin_drift'] for r in srep):.1e}); the detector also checks "
              "the spokes (segments from hubs and crest bases to the boundary points), which sampling does not.")

    print("\n### Rotational against straight (detector verdicts)\n")
    by = {}
    for r in rows:
        by.setdefault((r["family"], r["case"], r["turn"]), {})[r["method"]] = r
    rot_only = [k for k, v in by.items() if not v["rotational"]["detector_free"] and v["straight"]["detector_free"]]
    str_only = [k for k, v in by.items() if v["rotational"]["detector_free"] and not v["straight"]["detector_free"]]
    both = [k for k, v in by.items() if not v["rotational"]["detector_free"] and not v["straight"]["detector_free"]]
    for title, ks in (("Rotational collides, straight does not", rot_only), ("Straight collides, rotational does not", str_only),
                      ("Both collide", both)):
        print(f"* {title} ({len(ks)}): " + ("; ".join(f"{f} {c} turned {t:g} (t* {fmt_t(by[(f, c, t)]['rotational']['t_star'])} / "
                                                     f"{fmt_t(by[(f, c, t)]['straight']['t_star'])})" for f, c, t in ks) or "none"))
    print(f"* Neither collides: {len(by) - len(rot_only) - len(str_only) - len(both)} of {len(by)} cases.")


def print_part2(sp, rounds):
    print(f"\n## 2. Speed: {sp['vertices']} vertices, {sp['triangles']} triangles (caudate pair Loop-subdivided "
          f"{sp['subdivisions']}x, target turned 90 deg)\n")
    print(f"Medians of {rounds} interleaved rounds on this machine (2 shared cores); sampling includes evaluating the "
          f"positions at the {N_SPEED} times.\n")
    print("| flow | test | verdict | median (s) | all rounds (s) | time / detector |")
    print("|---|---|---|---:|---|---:|")
    for r in sp["rows"]:
        print(f"| {r['flow']} | {r['test']} | {r['verdict']} | {r['median_s']:.2f} | {', '.join(f'{x:.2f}' for x in r['all_s'])} | {r['ratio_to_detector']:.2f} |")
    for r in sp["rows"]:
        if r["stats"]:
            print(f"\n{r['flow']}: detector {r['stats']['chords']} chords, {r['stats']['evaluations']} position evaluations, "
                  f"{r['stats']['flagged']} flagged pairs.", end="")
    print()


def print_part3(rows):
    print("\n## 3. Repair of every colliding rotational flow\n")
    print(f"Checked: the detector on the repaired flow, ipctk at {N_DENSE} times (`hits`), and positions at t = 0 and 1 equal "
          "to the inputs bit for bit (`ends exact`). Cost: `fa_excess` of `summarize()` (repaired; unrepaired; straight), "
          f"and the mean over {N_DEV} times and all vertices of |x_repaired(t) - x(t)| over the bounding-box diagonal of "
          "S[0], against the unrepaired rotational flow and against the straight line (last: unrepaired against straight).\n")
    print("| family | case | turn | method | blend | rings | vertices changed | max rot. change (deg) | detector after | hits | ends exact | fa_excess (rep.; orig.; straight) | dev. from orig. | dev. from straight | orig. vs straight | repair (s) |")
    print("|---|---|---:|---|---:|---:|---:|---:|---|---:|---|---|---:|---:|---:|---:|")
    for r in rows:
        if "error" in r:
            print(f"| {r['family']} | {r['case']} | {r['turn']:g} | {r['error']} |" + " |" * 12)
            continue
        rings = "-" if r["rings"] is None else r["rings"]
        print(f"| {r['family']} | {r['case']} | {r['turn']:g} | {r['method']} | {r['blend']:.4f} | {rings} | {r['vertices_changed']} of {r['n']} | "
              f"{r['max_rotation_change_deg']:.1f} | {'free' if r['detector_free'] else 'COLLIDES at ' + fmt_t(r['t_star_after'])} | {r['sampled_hits']} | "
              f"{'yes' if r['ends_exact'] else '**NO**'} | {r['fa_excess']:.4f}; {r['fa_excess_orig']:.4f}; {r['fa_excess_straight']:.4f} | "
              f"{r['dev_orig']:.4f} | {r['dev_straight']:.4f} | {r['dev_orig_straight']:.4f} | {r['repair_s']:.1f} |")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--data", type=Path, default=DEFAULT_DATA, help="the shared data folder (default: ../shared/data next to the repo)")
    ap.add_argument("--axis", type=float, nargs=3, default=(1.0, 2.0, 2.0), help="turning axis (normalised)")
    ap.add_argument("--rounds", type=int, default=3, help="interleaved timing rounds")
    ap.add_argument("--quick", action="store_true", help="a few cases, fewer samples (smoke run)")
    ap.add_argument("--json", type=Path, help="also write the rows as JSON")
    ap.add_argument("--parts", default="1,2,3", help="which parts to run, e.g. 2 for the speed comparison alone")
    args = ap.parse_args(argv)
    parts = {int(p) for p in args.parts.split(",")}
    args.axis = np.asarray(args.axis, dtype=np.float64) / np.linalg.norm(args.axis)
    global N_DENSE
    if args.quick:
        N_DENSE = 128

    import igl
    import ipctk
    import numba

    import rotflow
    from rotflow.collisions import find_collisions

    start = time.perf_counter()
    # warm up numba (the first call compiles the detector's kernels)
    b0, b1 = fig4_bottom()["bottom 1 (concave to convex)"]
    find_collisions(rotflow.flow_between(b0, b1, method="rotational", align="none", closed=True), closed=True)
    p0, p1, f = load_mesh_pair(args.data, "meshes/bent/g01_bent00.vtk", "meshes/bent/g01_bent05.vtk")
    find_collisions(rotflow.flow_between(p0, p1, faces=f, method="rotational", align="none"), faces=f)
    times = np.linspace(0.0, 1.0, N_DENSE)

    rows, keep, sp, rep_rows = [], [], None, []
    if 1 in parts or 3 in parts:
        with tempfile.TemporaryDirectory() as tmp:
            rows, keep = part1(args, args.data, times, Path(tmp))
    t1 = time.perf_counter()
    if 2 in parts:
        sp = part2(args, args.data)
    t2 = time.perf_counter()
    if 3 in parts:
        rep_rows = part3(keep, times)
    wall = time.perf_counter() - start

    from importlib.metadata import version

    print(f"# Collisions along flows: exact detector, dense sampling, repair\n")
    print(f"rotflow {rotflow.__version__}, ipctk {getattr(ipctk, '__version__', '?')}, libigl {version('libigl')}, numba {numba.__version__}, "
          f"numpy {np.__version__}, python {platform.python_version()}, {platform.machine()}. Targets turned about their centroid "
          f"about the axis ({', '.join(f'{x:.4f}' for x in args.axis)}); every flow built with an explicit `align=\"none\"` "
          "(part 2 also `align=\"rigid\"`). Produced by `python benchmarks/collisions.py`.\n")
    if 1 in parts:
        print_part1(rows)
    if sp is not None:
        print_part2(sp, args.rounds)
    if 3 in parts:
        print_part3(rep_rows)
    print(f"\nwall time {wall:.0f} s (part 1 {t1 - start:.0f} s, part 2 {t2 - t1:.0f} s, part 3 {wall - (t2 - start):.0f} s)")
    if args.json:
        def clean(o):
            if isinstance(o, dict):
                return {str(k): clean(v) for k, v in o.items()}
            if isinstance(o, (list, tuple)):
                return [clean(v) for v in o]
            if isinstance(o, (np.floating, np.integer, np.bool_)):
                return o.item()
            return o
        args.json.write_text(json.dumps(clean({"axis": args.axis.tolist(), "samples": N_DENSE, "part1": rows, "part2": sp,
                                               "part3": rep_rows, "wall_s": wall}), indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
