"""Where groups differ, measured: rotflow's per-vertex / per-spoke maps beside the Euclidean per-point Hotelling T².

rotflow's maps (``rotflow.stats.test_groups(..., mean=...)``, :mod:`rotflow.stats.maps`) test each location's
tangent vectors at the pooled mean (a vertex: 6 components; a spoke: its hub's 6, the direction's log, the
log length ratio and a crest spoke's offset). Beside them, on the same relabellings (the same seed), the
Euclidean per-point Hotelling T² (ShapeWorks' group differences): ``rotflow.stats.maps.vertex_test`` of the
members' coordinates as the pooled mean aligned them (``mean.members``; so both methods see one and the same
rigid generalized Procrustes alignment). For medial models the Euclidean rows of a spoke are its hub and its
end (6 coordinates, "euclidean hub+end") and, second, its end alone (3, "euclidean end": the implied
boundary's point, as a surface method would see it). The global tests are those of ``test_groups`` with
``distance=None``: the flow (medial) distances of the members as the pooled mean aligned them.

Sections (``--sections``, comma-separated; all by default):

``calibration``
    The null: ``--splits`` random halvings of one group, each tested with ``--permutations`` relabellings.
    Two cohorts: the 45 control tops of tests/data/cohorts/srep-twist (``mean_medial(align="rigid")``
    computed once; a split only relabels) and a synthetic mesh cohort (:func:`mesh_cohort`, no bump).
    Per method: the share of splits with any location at p_fwe <= 0.05 (the family-wise error; should be
    <= 0.05), the mean share of locations at p <= 0.05 (~0.05), the share of splits with any q <= 0.05
    (under the global null the FDR is the FWER), each with its exact 95% Clopper-Pearson interval, and for
    the global tests (pseudo-F, energy, means) their rejection rates and the Kolmogorov-Smirnov p of their
    split p-values against the uniform law.
``srep-twist``
    The 20 bent s-reps against the 45 control tops, 9,999 permutations: the global p-values, the test of
    the means (its value, the tangent distance of the means, and the exact medial distance between the
    groups' Fréchet means), how many spokes each method finds (q <= 0.05, p_fwe <= 0.05) and the seconds.
``bump``
    Power and localisation: ``--cohorts`` synthetic cohorts of 12 + 12 meshes (:func:`mesh_cohort`, ~1,000
    vertices), group B with a smooth outward Gaussian bump of radius ``r`` along the normal at one vertex.
    Each of ``--heights`` with each of ``--jitters`` (the i.i.d. vertex noise beside the smooth fields: the
    rotation components of rotflow's vectors see the local slope, so they gain on a bump narrower than the
    smooth fields and lose with high-frequency noise). Per method, at q <= 0.05 and at p_fwe <= 0.05: the
    share of bump vertices flagged (the bump's height over half its peak) and of far vertices (beyond 3 r),
    averaged over the cohorts, and the median p in the bump; and the seconds of the
    mean, of rotflow's test (``test_groups``: distances, global, means and maps), of its maps alone
    (``vertex_test`` of the same tangent rows) and of the Euclidean test.

Every section prints a markdown table; the JSON (``--out``) holds everything, with the seeds and the load average.
``--quick``: a tiny version of every section (seconds; what tests/test_benchmarks_smoke.py runs).

Usage::

    python benchmarks/group_maps.py [--sections calibration,srep-twist,bump] [--splits 400] [--permutations 999]
                                    [--srep-permutations 9999] [--cohorts 20] [--bump-permutations 1999]
                                    [--heights 0.05,0.08] [--jitters 0.004,0.012] [--radius 0.25]
                                    [--members 24] [--vertices 1000] [--seed 0]
                                    [--out benchmarks/group_maps.json] [--quick]
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

import numpy as np
from group_tests import COHORT, ROOT
from scipy import stats as sps
from scipy.spatial import ConvexHull
from scipy.spatial.transform import Rotation

from rotflow.io.medial import read_medial
from rotflow.medial.boundary import boundary_points
from rotflow.stats import mean_medial, mean_shape, test_groups
from rotflow.stats.groups import member_distances
from rotflow.stats.maps import location_rows, vertex_test
from rotflow.stats.modes import _default_rho, _rows

SECTIONS = ("calibration", "srep-twist", "bump")
ALPHA = 0.05
#: the RMS of the synthetic meshes' smooth normal displacement field (member to member)
NOISE = 0.03


# ---------------------------------------------------------------- cohorts

def ellipsoid_mesh(n: int = 1000, radii=(1.5, 1.0, 0.8)):
    """An icosphere-like closed mesh of ``n`` vertices: a Fibonacci lattice on the sphere, its convex hull's
    triangles (outward), stretched to an ellipsoid. Returns points (n, 3), faces and the unit directions."""
    i = np.arange(n) + 0.5
    z = 1.0 - 2.0 * i / n
    phi = np.pi * (1.0 + 5.0**0.5) * i
    u = np.stack([np.sqrt(1 - z * z) * np.cos(phi), np.sqrt(1 - z * z) * np.sin(phi), z], axis=1)
    faces = ConvexHull(u).simplices.astype(np.int64)
    a, b, c = u[faces[:, 0]], u[faces[:, 1]], u[faces[:, 2]]
    flip = np.einsum("ij,ij->i", np.cross(b - a, c - a), a + b + c) < 0
    faces[flip] = faces[flip][:, ::-1]
    return u * radii, faces, u


def normals(points, faces):
    """Area-weighted vertex normals (unit)."""
    a, b, c = (points[faces[:, j]] for j in range(3))
    fn = np.cross(b - a, c - a)
    out = np.zeros_like(points)
    for j in range(3):
        np.add.at(out, faces[:, j], fn)
    return out / np.linalg.norm(out, axis=1, keepdims=True)


def _monomials(u, degree: int = 3):
    """The monomials of the unit directions up to ``degree`` (1 excluded): smooth, low-frequency fields."""
    x, y, z = u.T
    cols = [x**i * y**j * z**m for i in range(degree + 1) for j in range(degree + 1 - i) for m in range(degree + 1 - i - j)
            if 0 < i + j + m]
    return np.stack(cols, axis=1)


def mesh_cohort(members: int, n: int, seed: int, *, noise: float = NOISE, jitter: float = 0.004, bump=None):
    """``members`` meshes of :func:`ellipsoid_mesh`: each displaced along the normal by a random smooth field
    (random cubic polynomial of the direction, RMS ``noise``) and tangentially by another, plus an i.i.d.
    jitter of ``jitter`` per coordinate, then moved by a random rigid motion (any rotation, translation ~ 1).
    ``bump = (height, radius, centre, members)``: those members get ``height exp(-d^2 / 2 r^2)`` along the
    normal, ``d`` the distance from vertex ``centre`` on the base mesh. Returns (k, n, 3), faces, the base
    points and the bump's profile on them (zeros without a bump)."""
    rng = np.random.default_rng(seed)
    base, faces, u = ellipsoid_mesh(n)
    nrm = normals(base, faces)
    basis = _monomials(u)
    basis = basis / np.sqrt(np.mean(basis**2, axis=0))  # unit RMS per field
    profile = np.zeros(len(base))
    if bump is not None:
        height, radius, centre, _ = bump
        profile = height * np.exp(-np.sum((base - base[centre]) ** 2, axis=1) / (2 * radius**2))
    out = np.empty((members, len(base), 3))
    for j in range(members):
        field = basis @ rng.normal(size=basis.shape[1]) * noise / np.sqrt(basis.shape[1])
        tangential = basis @ rng.normal(size=(basis.shape[1], 3)) * 0.5 * noise / np.sqrt(basis.shape[1])
        tangential -= np.einsum("ni,ni->n", tangential, nrm)[:, None] * nrm
        p = base + field[:, None] * nrm + tangential + jitter * rng.normal(size=base.shape)
        if bump is not None and j in bump[3]:
            p = p + profile[:, None] * nrm
        out[j] = p @ Rotation.random(random_state=rng).as_matrix().T + rng.normal(size=3)
    return out, faces, base, profile


def srep_models(pattern: str):
    return [read_medial(p) for p in sorted(COHORT.glob(pattern))]


def euclidean_rows(mean) -> dict:
    """The Euclidean rows of the pooled mean's aligned members: a mesh's vertices; a medial model's spokes
    (hub and end, 6 coordinates; end alone, 3), in the order of rotflow's locations."""
    if not hasattr(mean, "model"):
        return {"euclidean": np.asarray(mean.members)}
    model = mean.model
    atoms = np.r_[np.arange(model.n_atoms), np.arange(model.n_atoms), np.asarray(model.crest_atoms)]
    ends = np.stack([boundary_points(m) for m in mean.members])
    hubs = np.stack([m.hubs[atoms] for m in mean.members])
    return {"euclidean hub+end": np.concatenate([hubs, ends], axis=2), "euclidean end": ends}


def tangent_rows(mean) -> np.ndarray:
    """rotflow's per-location rows (k, L, c): the members' tangent vectors at the pooled mean (as test_groups uses them)."""
    return location_rows(mean, _rows(mean, _default_rho(mean)).rows)[0]


# ---------------------------------------------------------------- measures

def rate(count: int, n: int) -> dict:
    """A count of ``n`` as a rate with its exact (Clopper-Pearson) 95% interval."""
    ci = sps.binomtest(int(count), int(n), ALPHA).proportion_ci(0.95, method="exact")
    return {"count": int(count), "of": int(n), "rate": round(count / n, 4), "interval": [round(ci.low, 4), round(ci.high, 4)]}


def map_summary(maps) -> dict:
    """What one split's map says: any p_fwe / q at 0.05, the share of locations at p <= 0.05."""
    return {"any_fwe": bool((maps.p_fwe <= ALPHA).any()), "any_q": bool((maps.q <= ALPHA).any()),
            "share_p": float(np.mean(maps.p <= ALPHA))}


def calibrate(name: str, mean, splits: int, permutations: int, seed: int) -> dict:
    """Random halvings of the pooled mean's members: every method on the same relabellings (seed + 1 + i)."""
    k = len(mean.members)
    d = member_distances(mean)
    euclid = euclidean_rows(mean)
    rng = np.random.default_rng(seed)
    base = np.array([0] * (k // 2) + [1] * (k - k // 2))
    maps = {m: [] for m in ("rotflow", *euclid)}
    globs = {"pseudo-F": [], "energy": [], "means": []}
    same = 0  # splits whose means p is the pseudo-F's
    t0 = time.perf_counter()
    for i in range(splits):
        labels = rng.permutation(base)
        r = test_groups(d, labels, mean=mean, permutations=permutations, seed=seed + 1 + i)
        maps["rotflow"].append(map_summary(r.maps))
        globs["pseudo-F"].append(r.p), globs["energy"].append(r.energy_p), globs["means"].append(r.means.p)
        same += r.p == r.means.p
        for m, rows in euclid.items():
            maps[m].append(map_summary(vertex_test(rows, labels, permutations=permutations, seed=seed + 1 + i)))
    out = {"cohort": name, "members": k, "locations": len(r.maps.p), "sizes": [k // 2, k - k // 2], "splits": splits,
           "permutations": permutations, "seed": seed, "seconds": round(time.perf_counter() - t0, 1), "maps": {}, "global": {},
           "means_p_equals_pseudo_F_p": int(same)}
    for m, rows in maps.items():
        share = np.array([s["share_p"] for s in rows])
        out["maps"][m] = {"components": int(tangent_rows(mean).shape[2] if m == "rotflow" else euclid[m].shape[2]),
                          "fwer": rate(sum(s["any_fwe"] for s in rows), splits),
                          "any_q": rate(sum(s["any_q"] for s in rows), splits),
                          "share_p": round(float(share.mean()), 4), "share_p_sd": round(float(share.std()), 4)}
    for g, values in globs.items():
        v = np.array(values)
        out["global"][g] = rate(int(np.count_nonzero(v <= ALPHA)), splits) | {"ks_uniform_p": round(float(sps.kstest(v, "uniform").pvalue), 4)}
    return out


def srep_twist(permutations: int, seed: int, control: str = "control/top_*.vtk", bent: str = "bent/*.vtk") -> dict:
    """Bent against control s-reps: the global tests, the means, and the spokes each method finds."""
    a, b = srep_models(bent), srep_models(control)
    labels = np.array(["bent"] * len(a) + ["control"] * len(b))
    t0 = time.perf_counter()
    mean = mean_medial(a + b, align="rigid")
    t_mean = time.perf_counter() - t0
    t0 = time.perf_counter()
    d = member_distances(mean)
    t_dist = time.perf_counter() - t0
    t0 = time.perf_counter()
    glob = test_groups(d, labels, permutations=permutations, seed=seed)
    t_glob = time.perf_counter() - t0
    t0 = time.perf_counter()
    r = test_groups(d, labels, mean=mean, permutations=permutations, seed=seed)
    t_all = time.perf_counter() - t0
    assert r.p == glob.p  # the same relabellings
    out = {"bent": f"tests/data/cohorts/srep-twist/{bent}", "control": f"tests/data/cohorts/srep-twist/{control}",
           "members": [len(a), len(b)], "spokes": len(r.maps.p), "permutations": permutations, "seed": seed,
           "pseudo-F": round(r.value, 4), "p": r.p, "energy_p": r.energy_p, "means_p": r.means.p,
           "means_value": round(r.means.value, 5), "means_distance": round(float(r.means.distances[0, 1]), 5),
           "seconds": {"mean_medial": round(t_mean, 3), "distances": round(t_dist, 3), "global_test": round(t_glob, 3),
                       "test_with_means_and_maps": round(t_all, 3)}, "maps": {}}
    euclid = euclidean_rows(mean)
    kinds = np.array([kind for kind, _ in r.maps.locations])
    for m, maps, seconds in [("rotflow", r.maps, None)] + [(m, *timed(vertex_test, rows, labels, permutations, seed)) for m, rows in euclid.items()]:
        q, f = maps.q <= ALPHA, maps.p_fwe <= ALPHA
        out["maps"][m] = {"components": int(tangent_rows(mean).shape[2] if m == "rotflow" else euclid[m].shape[2]),
                          "q": int(q.sum()), "fwe": int(f.sum()),
                          "q_by_kind": {kd: int(q[kinds == kd].sum()) for kd in ("up", "down", "crest")},
                          "min_p": float(maps.p.min()), "seconds": None if seconds is None else round(seconds, 3)}
    both = r.maps.q <= ALPHA
    out["maps"]["agreement_q"] = {m: int((both & (vertex_test(rows, labels, permutations=permutations, seed=seed).q <= ALPHA)).sum())
                                  for m, rows in euclid.items()}
    return out


def timed(f, rows, labels, permutations, seed):
    t0 = time.perf_counter()
    maps = f(rows, labels, permutations=permutations, seed=seed)
    return maps, time.perf_counter() - t0


def bump(cohorts: int, members: int, n: int, permutations: int, seed: int, height: float, radius: float,
         jitter: float = 0.004) -> dict:
    """Power and localisation of a known bump in group B; every method on the same relabellings."""
    half = members // 2
    labels = np.array([0] * half + [1] * (members - half))
    hits = {m: {"q": {"bump": [], "far": []}, "fwe": {"bump": [], "far": []}} for m in ("rotflow", "euclidean")}
    median_p = {m: [] for m in hits}
    secs = {"mean_shape": [], "rotflow_test": [], "rotflow_maps": [], "euclidean": []}
    glob = {"pseudo-F": [], "means": []}
    sizes, spread = [], []  # spread: the RMS distance of group A's aligned vertices from their mean
    for c in range(cohorts):
        rng = np.random.default_rng(seed + 1000 + c)
        centre = int(rng.integers(n))
        x, faces, base, profile = mesh_cohort(members, n, seed + 1000 + c, jitter=jitter,
                                              bump=(height, radius, centre, range(half, members)))
        far = np.linalg.norm(base - base[centre], axis=1) > 3 * radius
        inside = profile > 0.5 * height
        sizes.append([int(inside.sum()), int(far.sum())])
        if c == 0:  # warm-up: the first mean_shape of a process compiles or loads the kernels
            mean_shape(x[:3], faces=faces, align="rigid")
        t0 = time.perf_counter()
        mean = mean_shape(x, faces=faces, align="rigid")
        secs["mean_shape"].append(time.perf_counter() - t0)
        spread.append(float(np.sqrt(np.mean(np.var(mean.members[:half], axis=0).sum(axis=-1)))))
        t0 = time.perf_counter()
        r = test_groups(None, labels, mean=mean, permutations=permutations, seed=seed + c)
        secs["rotflow_test"].append(time.perf_counter() - t0)
        glob["pseudo-F"].append(r.p), glob["means"].append(r.means.p)
        _, s = timed(vertex_test, tangent_rows(mean), labels, permutations, seed + c)
        secs["rotflow_maps"].append(s)
        e, s = timed(vertex_test, mean.members, labels, permutations, seed + c)
        secs["euclidean"].append(s)
        for m, maps in (("rotflow", r.maps), ("euclidean", e)):
            median_p[m].append(float(np.median(maps.p[inside])))
            for level, flagged in (("q", maps.q <= ALPHA), ("fwe", maps.p_fwe <= ALPHA)):
                hits[m][level]["bump"].append(float(flagged[inside].mean()))
                hits[m][level]["far"].append(float(flagged[far].mean()))
    out = {"cohorts": cohorts, "members": [half, members - half], "vertices": n, "permutations": permutations,
           "seeds": [seed + 1000 + c for c in range(cohorts)], "test_seeds": [seed + c for c in range(cohorts)],
           "height": height, "radius": radius, "noise_rms": NOISE, "jitter": jitter,
           "vertex_spread_rms": round(float(np.mean(spread)), 4),
           "bump_vertices_mean": round(float(np.mean([s[0] for s in sizes])), 1),
           "far_vertices_mean": round(float(np.mean([s[1] for s in sizes])), 1),
           "global_rejected": {g: rate(int(np.count_nonzero(np.array(v) <= ALPHA)), cohorts) for g, v in glob.items()},
           "seconds_median": {kk: round(float(np.median(v)), 3) for kk, v in secs.items()}, "methods": {}}
    out["seconds_median"]["rotflow_with_mean"] = round(float(np.median(np.add(secs["mean_shape"], secs["rotflow_test"]))), 3)
    for m, levels in hits.items():
        out["methods"][m] = {level: {w: {"mean": round(float(np.mean(v)), 4), "min": round(float(np.min(v)), 4),
                                         "max": round(float(np.max(v)), 4)} for w, v in parts.items()}
                             for level, parts in levels.items()}
        out["methods"][m]["components"] = 6 if m == "rotflow" else 3
        out["methods"][m]["median_p_in_bump"] = round(float(np.median(median_p[m])), 5)
    return out


# ---------------------------------------------------------------- tables

def _ci(r) -> str:
    return f"{r['rate']:.3f} [{r['interval'][0]:.3f}, {r['interval'][1]:.3f}]"


def calibration_table(c) -> str:
    lines = [(f"**{c['cohort']}**: {c['members']} members ({c['sizes'][0]} / {c['sizes'][1]}), {c['locations']} locations, "
             f"{c['splits']} splits x {c['permutations']} permutations ({c['seconds']} s)"), "",
             "| method | components | any p_fwe <= 0.05 (FWER) | any q <= 0.05 | mean share p <= 0.05 |",
             "| --- | --- | --- | --- | --- |"]
    for m, s in c["maps"].items():
        lines.append(f"| {m} | {s['components']} | {_ci(s['fwer'])} | {_ci(s['any_q'])} | {s['share_p']:.4f} (sd {s['share_p_sd']:.4f}) |")
    lines += ["", "| global test | rejected at 0.05 | KS vs uniform p |", "| --- | --- | --- |"]
    for g, s in c["global"].items():
        lines.append(f"| {g} | {_ci(s)} | {s['ks_uniform_p']:.3g} |")
    return "\n".join(lines)


def srep_table(s) -> str:
    sec = s["seconds"]
    lines = [(f"**srep-twist**: {s['members'][0]} bent vs {s['members'][1]} control tops, {s['spokes']} spokes, "
             f"{s['permutations']} permutations"), "",
             (f"pseudo-F {s['pseudo-F']}, p = {s['p']:.4g}; energy p = {s['energy_p']:.4g}; means p = {s['means_p']:.4g} "
             f"(tangent value {s['means_value']}, exact medial distance of the means {s['means_distance']})"), "",
             (f"seconds: mean_medial {sec['mean_medial']}, distances {sec['distances']}, global test {sec['global_test']}, "
             f"test with means and maps {sec['test_with_means_and_maps']}"), "",
             "| method | components | spokes q <= 0.05 (up / down / crest) | spokes p_fwe <= 0.05 | smallest p | seconds |",
             "| --- | --- | --- | --- | --- | --- |"]
    for m, r in s["maps"].items():
        if m == "agreement_q":
            continue
        k = r["q_by_kind"]
        lines.append(f"| {m} | {r['components']} | {r['q']} ({k['up']} / {k['down']} / {k['crest']}) | {r['fwe']} | "
                     f"{r['min_p']:.4g} | {'in test' if r['seconds'] is None else r['seconds']} |")
    lines.append("")
    lines.append("spokes at q <= 0.05 for both rotflow and " + ", ".join(f"{m}: {v}" for m, v in s["maps"]["agreement_q"].items()))
    return "\n".join(lines)


def bump_table(b) -> str:
    sec = b["seconds_median"]
    g = b["global_rejected"]
    lines = [(f"**bump**: {b['cohorts']} cohorts of {b['members'][0]} + {b['members'][1]} meshes x {b['vertices']} vertices, "
             f"{b['permutations']} permutations; bump height {b['height']}, radius {b['radius']}; noise RMS {b['noise_rms']}, "
              f"jitter {b['jitter']} (a vertex's RMS spread about its group mean {b['vertex_spread_rms']}); "
             f"~{b['bump_vertices_mean']} bump and ~{b['far_vertices_mean']} far vertices"), "",
             ("| method | components | bump flagged q <= 0.05 | far flagged q <= 0.05 | bump flagged p_fwe <= 0.05 | far flagged p_fwe <= 0.05 "
             "| median p in bump |"), "| --- | --- | --- | --- | --- | --- | --- |"]
    for m, r in b["methods"].items():
        cells = [f"{r[level][w]['mean']:.3f} ({r[level][w]['min']:.2f}-{r[level][w]['max']:.2f})"
                 for level in ("q", "fwe") for w in ("bump", "far")]
        lines.append(f"| {m} | {r['components']} | {' | '.join(cells)} | {r['median_p_in_bump']:.4g} |")
    lines += ["", f"global rejected: pseudo-F {_ci(g['pseudo-F'])}, means {_ci(g['means'])}", "",
              (f"median seconds: mean_shape(align=rigid) {sec['mean_shape']}, rotflow test_groups {sec['rotflow_test']} "
              f"(with the mean {sec['rotflow_with_mean']}), rotflow maps alone {sec['rotflow_maps']}, euclidean {sec['euclidean']}")]
    return "\n".join(lines)


# ---------------------------------------------------------------- main

def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--sections", default=",".join(SECTIONS), help=f"comma-separated, of {', '.join(SECTIONS)}")
    ap.add_argument("--splits", type=int, default=400, help="calibration: random halvings per cohort")
    ap.add_argument("--permutations", type=int, default=999, help="calibration: permutations per split")
    ap.add_argument("--srep-permutations", type=int, default=9999)
    ap.add_argument("--cohorts", type=int, default=20, help="bump: random cohorts")
    ap.add_argument("--bump-permutations", type=int, default=1999)
    ap.add_argument("--members", type=int, default=24, help="synthetic mesh cohorts: members")
    ap.add_argument("--vertices", type=int, default=1000, help="synthetic mesh cohorts: vertices")
    ap.add_argument("--heights", default="0.05,0.08", help="bump: peak heights along the normal, comma-separated (noise RMS 0.03)")
    ap.add_argument("--jitters", default="0.004,0.012", help="bump: i.i.d. vertex jitters (SD per coordinate), comma-separated")
    ap.add_argument("--radius", type=float, default=0.25, help="bump: Gaussian radius (the ellipsoid's radii are 1.5, 1, 0.8)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "group_maps.json"))
    ap.add_argument("--quick", action="store_true", help="a tiny version of every section")
    args = ap.parse_args(argv)
    sections = [s.strip() for s in args.sections.split(",") if s.strip()]
    bad = [s for s in sections if s not in SECTIONS]
    if bad:
        ap.error(f"--sections: unknown {bad}; expected some of {SECTIONS}")
    if args.quick:
        args.splits, args.permutations, args.srep_permutations = 8, 99, 199
        args.cohorts, args.bump_permutations, args.members, args.vertices = 2, 199, 16, 300
    result = {"command": " ".join(["python", "benchmarks/group_maps.py", *sys.argv[1:]]), "seed": args.seed,
              "load": [round(v, 2) for v in os.getloadavg()], "alignment": "rigid generalized Procrustes of the pooled mean "
              "(mean_medial / mean_shape align='rigid'); the Euclidean rows are mean.members, the members as it aligned them"}
    if "calibration" in sections:
        tops = srep_models("control/top_*.vtk")
        x, faces, _, _ = mesh_cohort(args.members, args.vertices, args.seed)
        result["calibration"] = [
            calibrate("srep-twist control tops (medial)", mean_medial(tops, align="rigid"), args.splits, args.permutations, args.seed),
            calibrate(f"synthetic null meshes (seed {args.seed})", mean_shape(x, faces=faces, align="rigid"), args.splits,
                      args.permutations, args.seed)]
        for c in result["calibration"]:
            print(calibration_table(c) + "\n")
    if "srep-twist" in sections:
        result["srep-twist"] = srep_twist(args.srep_permutations, args.seed)
        print(srep_table(result["srep-twist"]) + "\n")
    if "bump" in sections:
        result["bump"] = [bump(args.cohorts, args.members, args.vertices, args.bump_permutations, args.seed, float(h), args.radius,
                               float(j)) for j in args.jitters.split(",") for h in args.heights.split(",")]
        for b in result["bump"]:
            print(bump_table(b) + "\n")
    result["load_after"] = [round(v, 2) for v in os.getloadavg()]
    Path(args.out).write_text(json.dumps(result, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
