"""How many of the ±1, 2, 3 SD mode shapes pass through themselves: rotflow's modes beside the Euclidean
PCA of the same aligned points (issue 25).

Each cohort is aligned once as ``benchmarks/compactness.py`` aligns it (``mean_shape`` / ``mean_medial``,
rigid; its helpers are imported). For the first three modes (or as many as there are) and c in -3, -2,
-1, 1, 2, 3 the shape c standard deviations along the mode is built twice:

* rotflow: :func:`rotflow.stats.mode_shape` (the flow from the mean along c sd_j times the mode);
* Euclidean PCA: mean + c sd_j component_j of the aligned coordinates, sd_j the standard deviation of the
  members' scores (for s-reps the coordinates are the hubs and spoke ends, from which a medial model is
  rebuilt: spoke direction the normalised end - tail, length ``|end - tail|``, crest tails the hubs
  moved by the members' mean crest offset).

The surface checked is the triangle mesh: the meshes' own faces; for s-reps the implied boundary
(:func:`rotflow.medial.boundary.boundary_mesh`: the spoke ends, the triangles the collision detector
checks on a medial flow; not ``smooth_boundary``, a Loop subdivision of them). Vertices that coincide in
every member are welded first: the radial s-reps store each spine atom twice (once per side of the fold)
and their spoke ends would otherwise count as touching in every member. Each surface is checked by
rotflow's exact static detector (:func:`rotflow.collisions.static_contacts`, the check
``find_collisions`` makes of a flow's ends, in the same normalised units and tolerance), and again by
ipctk's ``has_intersections`` and pymeshlab's self-intersecting faces where they are installed; the
JSON counts where they agree. The mean and the members are checked too (the baseline), and the modes
are followed on from ±4 to ±10 SD (``"beyond"``) to say where each first passes through itself.

Usage::

    python benchmarks/mode_collisions.py [--out benchmarks/mode_collisions.json] [--meshes tests/data/bent]
                                         [--sreps tests/data/cohorts/srep-twist] [--quick]

``--quick`` (a check that the script runs, about 2 s; tests/test_benchmarks_smoke.py): one mode, the 20
bent s-reps.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import NamedTuple

import numpy as np
from compactness import ROOT, euclidean_pca, mesh_mean, srep_mean  # beside this script
from scipy.spatial import cKDTree

from rotflow.collisions import Trajectory, static_contacts
from rotflow.io.provenance import info
from rotflow.medial.boundary import boundary_mesh
from rotflow.stats import mode_shape, principal_modes
from rotflow.tolerances import TOL

SDS = (-3, -2, -1, 1, 2, 3)
BEYOND = tuple(c for k in range(4, 11) for c in (-k, k))  # how far along each mode the first crossing is
SREP_GROUPS = [("bent", "top"), ("control", "top")]  # the 65 top s-reps (20 bent, 45 control)


# -- the checkers ------------------------------------------------------------------------------------
def rotflow_contacts(points: np.ndarray, faces: np.ndarray) -> int:
    """Element pairs of a static triangle mesh that touch or cross (:func:`rotflow.collisions.static_contacts`).

    The mesh is put in units of its bounding box's diagonal about its centre and checked at
    ``TOL.contact``, as :func:`rotflow.collisions.find_collisions` checks a flow's ends.
    """
    x = np.asarray(points, dtype=np.float64)
    lo, hi = x.min(axis=0), x.max(axis=0)
    x = np.ascontiguousarray((x - 0.5 * (lo + hi)) / (np.linalg.norm(hi - lo) or 1.0))
    f = np.ascontiguousarray(faces, dtype=np.int64)
    still = np.zeros(len(x))
    traj = Trajectory(lambda t: x, still, still, np.zeros(0), 3, f)
    return len(static_contacts(traj, x, TOL.contact))


def ipctk_intersects(points: np.ndarray, faces: np.ndarray) -> bool | None:
    """ipctk's ``has_intersections`` of the mesh (None without ipctk)."""
    try:
        import ipctk
    except ImportError:
        return None
    v = np.asfortranarray(points, dtype=np.float64)
    f = np.asfortranarray(faces, dtype=np.int32)
    return bool(ipctk.has_intersections(ipctk.CollisionMesh(v, ipctk.edges(f), f), v))


def pymeshlab_faces(points: np.ndarray, faces: np.ndarray) -> int | None:
    """How many faces pymeshlab selects as self-intersecting (None without pymeshlab)."""
    try:
        import pymeshlab
    except ImportError:
        return None
    ms = pymeshlab.MeshSet()
    ms.add_mesh(pymeshlab.Mesh(np.asarray(points, dtype=np.float64), np.asarray(faces, dtype=np.int32)))
    ms.compute_selection_by_self_intersections_per_face()
    return int(ms.current_mesh().selected_face_number())


def check(points: np.ndarray, faces: np.ndarray) -> dict:
    """One mesh through the three checkers."""
    return {"contacts": rotflow_contacts(points, faces), "ipctk": ipctk_intersects(points, faces),
            "pymeshlab_faces": pymeshlab_faces(points, faces)}


def shared_vertices(members: np.ndarray) -> np.ndarray:
    """For each vertex of the members ``(k, n, 3)`` the first vertex that coincides with it in every member
    (within ``TOL.contact`` of each member's bounding box diagonal): a layout's vertices stored twice."""
    x = np.asarray(members, dtype=np.float64)
    tol = TOL.contact * np.linalg.norm(x.max(axis=1) - x.min(axis=1), axis=1)
    pairs = cKDTree(x[0]).query_pairs(tol[0], output_type="ndarray").reshape(-1, 2)
    rep = np.arange(x.shape[1])
    for i, j in sorted((tuple(sorted(q)) for q in pairs), key=lambda q: q[::-1]):
        if np.all(np.linalg.norm(x[:, i] - x[:, j], axis=1) <= tol):
            rep[j] = min(rep[j], rep[i])
    return rep


def welded(faces: np.ndarray, rep: np.ndarray) -> np.ndarray:
    """The faces with each vertex replaced by its representative (:func:`shared_vertices`), those left
    with a repeated vertex dropped."""
    f = np.asarray(rep)[np.asarray(faces)]
    return f[(f[:, 0] != f[:, 1]) & (f[:, 1] != f[:, 2]) & (f[:, 0] != f[:, 2])]


# -- the shapes --------------------------------------------------------------------------------------
def medial_from_points(template, pts: np.ndarray, crest_offset: np.ndarray):
    """A medial model of ``template``'s structure from its points in ``model_points`` order (hubs, up,
    down and crest spoke ends); raises ValueError where a spoke has no length."""
    n, ca = template.n_atoms, template.crest_atoms
    hubs, up, down, crest = pts[:n], pts[n:2 * n], pts[2 * n:3 * n], pts[3 * n:]
    bases = hubs[ca] + crest_offset
    spokes = {}
    for name, end, tail in (("up", up, hubs), ("down", down, hubs), ("crest", crest, bases)):
        spokes[f"{name}_dirs"] = end - tail
        spokes[f"{name}_lengths"] = np.linalg.norm(end - tail, axis=1)
    return template.copy(hubs=hubs, crest_bases=bases, **spokes)


def rotflow_shapes(mean, n_modes: int, sds):
    """``(mode, c, shape())`` of rotflow's modes of the mean, for each c of ``sds``."""
    modes = principal_modes(mean)
    for j in range(min(n_modes, len(modes.sd))):
        for c in sds:
            yield j, c, lambda j=j, c=c: mode_shape(mean, modes, j, float(c))[0]


def euclidean_shapes(pts: np.ndarray, n_modes: int, sds, to_shape):
    """``(mode, c, shape())`` of the Euclidean PCA of the aligned points ``(k, n, 3)``, for each c of ``sds``;
    ``to_shape`` makes the shape of ``(n, 3)`` points (it may raise ValueError: no shape)."""
    centre, sd, comps = euclidean_pca(pts)
    for j in range(min(n_modes, int(np.sum(sd > 0)))):
        for c in sds:
            yield j, c, lambda j=j, c=c: to_shape((centre + c * sd[j] * comps[j]).reshape(pts.shape[1:]))


def shape_rows(shapes, to_surface) -> list[dict]:
    """One row per mode shape: its mode (1 is the first), c and the checks of ``to_surface(shape)``
    (``(points, faces)``); a shape that could not be built (a Euclidean s-rep with a spoke of no length)
    has ``"shape": "invalid"`` and no checks."""
    rows = []
    for j, c, shape in shapes:
        row = {"mode": j + 1, "sd": c}
        try:
            row.update(check(*to_surface(shape())))
        except ValueError as err:
            row.update({"shape": "invalid", "reason": str(err)})
        rows.append(row)
    return rows


# -- the cohorts ---------------------------------------------------------------------------------------
def summary(rows: list[dict]) -> dict:
    """How many shapes were checked, how many self-intersect (rotflow's detector) and which."""
    hit = [r for r in rows if r.get("contacts", 0) > 0]
    ipc = [r for r in rows if r.get("ipctk") is not None]
    pml = [r for r in rows if r.get("pymeshlab_faces") is not None]
    return {"shapes": len(rows), "invalid": sum(r.get("shape") == "invalid" for r in rows),
            "self_intersecting": len(hit), "which": [f"mode {r['mode']} {r['sd']:+d}" for r in hit],
            "ipctk_agrees": sum(r["ipctk"] == (r["contacts"] > 0) for r in ipc), "ipctk_checked": len(ipc),
            "pymeshlab_agrees": sum((r["pymeshlab_faces"] > 0) == (r["contacts"] > 0) for r in pml),
            "pymeshlab_checked": len(pml)}


def first_crossings(rows: list[dict]) -> dict:
    """For each mode and sign (``"mode 1 +"``) the smallest |c| of ``rows`` whose shape self-intersects, or None."""
    out = {}
    for r in sorted(rows, key=lambda r: abs(r["sd"])):
        key = f"mode {r['mode']} {'+' if r['sd'] > 0 else '-'}"
        out.setdefault(key, None)
        if out[key] is None and r.get("contacts", 0) > 0:
            out[key] = abs(r["sd"])
    return out


class Cohort(NamedTuple):
    """One aligned cohort as the checks need it."""

    name: str
    mean: object  #: the ShapeMean or MedialMean
    mean_shape: object  #: its shape: points, or the mean MedialModel
    members: list  #: the aligned members' shapes
    surface: object  #: shape -> (points, faces)
    to_shape: object  #: (n, 3) aligned points -> shape (may raise ValueError)
    points: np.ndarray  #: (k, n, 3) the aligned points of the Euclidean PCA


def welded_surface(surface, rep: np.ndarray):
    """``surface`` with its faces :func:`welded` by ``rep``."""
    def checked(shape):
        points, faces = surface(shape)
        return points, welded(faces, rep)
    return checked


def method_record(shapes, checked) -> dict:
    """The checks of one method's mode shapes, ``shapes(sds)``, at ``SDS`` and (``"beyond"``) at ``BEYOND``."""
    t0 = time.perf_counter()
    rows = shape_rows(shapes(SDS), checked)
    seconds = time.perf_counter() - t0
    far = shape_rows(shapes(BEYOND), checked)
    return {**summary(rows), "seconds": seconds, "rows": rows, "beyond": {**summary(far), "first": first_crossings(far), "rows": far}}


def cohort_record(cohort: Cohort, n_modes: int) -> dict:
    """Checks of one cohort: its mean shape and members (the baseline), then both methods' mode shapes, the
    surfaces welded where every member has coincident vertices (:func:`shared_vertices`)."""
    rep = shared_vertices(np.stack([cohort.surface(m)[0] for m in cohort.members]))
    checked = welded_surface(cohort.surface, rep)
    out = {"cohort": cohort.name, "members": len(cohort.members), "welded_vertices": int(np.sum(rep != np.arange(len(rep)))),
           "mean_contacts": rotflow_contacts(*checked(cohort.mean_shape)),
           "members_self_intersecting": sum(rotflow_contacts(*checked(m)) > 0 for m in cohort.members)}
    out["methods"] = {"rotflow": method_record(lambda sds: rotflow_shapes(cohort.mean, n_modes, sds), checked),
                      "euclidean": method_record(lambda sds: euclidean_shapes(cohort.points, n_modes, sds, cohort.to_shape), checked)}
    return out


def mesh_cohort(folder: Path) -> Cohort:
    """The meshes of ``folder`` (their own faces)."""
    if not any(Path(folder).glob("*.vtk")):
        raise SystemExit(f"{folder}: no .vtk meshes here (--meshes names the folder of the bent meshes)")
    mean, pts, faces = mesh_mean(folder)
    return Cohort(f"meshes/{folder.name}", mean, mean.points, list(pts), lambda p: (np.asarray(p), faces), lambda p: p, pts)


def srep_cohort(folder: Path, groups) -> Cohort:
    """The s-reps of ``groups`` (their implied boundaries)."""
    mean, pts = srep_mean(folder, groups)
    offset = np.mean([m.crest_bases - m.hubs[m.crest_atoms] for m in mean.members], axis=0)
    return Cohort("srep-twist/" + "+".join(f"{g}/{p}" for g, p in groups), mean, mean.model, list(mean.members),
                  boundary_mesh, lambda p: medial_from_points(mean.model, p, offset), pts)


# -- the report ----------------------------------------------------------------------------------------
def first_text(first: dict) -> str:
    """``"mode 1: -6, +6"`` from :func:`first_crossings` (``"none"`` where no mode self-intersects)."""
    by_mode = {}
    for key, c in first.items():
        if c is not None:
            mode, sign = key.rsplit(" ", 1)
            by_mode.setdefault(mode, []).append(f"{sign}{c}")
    return "; ".join(f"{mode}: {', '.join(v)}" for mode, v in by_mode.items()) or "none"


def table(records) -> str:
    """The markdown table of docs/statistics.md, section 7."""
    head = (f"| cohort (members) | method | self-intersecting at ±1, 2, 3 SD | which | first self-intersection, "
            f"±{min(map(abs, BEYOND))} to ±{max(BEYOND)} SD | ipctk / pymeshlab agree | seconds |")
    lines = [head, "| --- | --- | --- | --- | --- | --- | --- |"]
    for rec in records:
        for method, m in rec["methods"].items():
            b = m["beyond"]
            count = f"{m['self_intersecting']} of {m['shapes']}" + (f" ({m['invalid']} invalid)" if m["invalid"] else "")
            agree = (f"{m['ipctk_agrees'] + b['ipctk_agrees']}/{m['ipctk_checked'] + b['ipctk_checked']} / "
                     f"{m['pymeshlab_agrees'] + b['pymeshlab_agrees']}/{m['pymeshlab_checked'] + b['pymeshlab_checked']}")
            lines.append(f"| {rec['cohort']} ({rec['members']}) | {method} | {count} | {', '.join(m['which']) or 'none'} "
                         f"| {first_text(b['first'])} | {agree} | {m['seconds']:.2f} |")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--meshes", default=str(ROOT / "tests" / "data" / "bent"),
                    help="the folder of the bent meshes (default: the project's copies, tests/data/bent)")
    ap.add_argument("--sreps", default=str(ROOT / "tests" / "data" / "cohorts" / "srep-twist"))
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "mode_collisions.json"))
    ap.add_argument("--quick", action="store_true", help="one mode, the 20 bent s-reps")
    args = ap.parse_args(argv)
    n_modes, groups = (1, SREP_GROUPS[:1]) if args.quick else (3, SREP_GROUPS)
    t0 = time.perf_counter()
    records = [cohort_record(c, n_modes) for c in (mesh_cohort(Path(args.meshes)),
                                                    srep_cohort(Path(args.sreps), groups))]
    out = {"command": "python benchmarks/mode_collisions.py" + (" --quick" if args.quick else ""), "rotflow": info(),
           "sds": list(SDS), "beyond": list(BEYOND), "modes": n_modes, "cohorts": records, "seconds": time.perf_counter() - t0}
    Path(args.out).write_text(json.dumps(out, indent=1) + "\n")
    for rec in records:
        print(f"{rec['cohort']}: mean {rec['mean_contacts']} contacts, {rec['members_self_intersecting']} of "
              f"{rec['members']} members self-intersect")
    print(table(records))
    return 0


if __name__ == "__main__":
    sys.exit(main())
