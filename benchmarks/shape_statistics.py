"""The numbers of rotflow's shape statistics (issue 13), side by side in one run.

    python benchmarks/shape_statistics.py                      # full run: statistics.json and docs/images/stats-*.png
    python benchmarks/shape_statistics.py --quick              # small sizes (a check that the script runs, ~20 s)
    python benchmarks/shape_statistics.py --geomstats-python VENV/bin/python   # compare with geomstats too

Sections (the keys of ``statistics.json``):

* ``pose_mean`` -- rotflow's :func:`~rotflow.stats.frechet_mean` against a reference loop on scipy's
  ``RigidTransform`` exp/log and against geomstats' ``ExponentialBarycenter`` on SpecialEuclidean(3)
  (vector and matrix representations), 40 members per point: agreement and time per point. geomstats
  does not import under numpy 2, so it runs in a separate environment, as a child process that reads
  and writes ``.npz`` files (``--geomstats-python``, or the ``GEOMSTATS_PYTHON`` variable); without one
  the section says "geomstats: not available". Make it with
  ``python -m venv gs && gs/bin/pip install geomstats "numpy<2" scipy``.
* ``turned`` -- the top s-reps stored with their layout turned half a turn about the long axis, found
  and re-indexed by :func:`rotflow.medial.symmetry.best_half_turn` against ``control/top_0`` (the
  re-indexed members are what every later section uses), with the rigid residuals before and after.
* ``separation`` -- the s-rep cohort ``srep-twist`` (bent, control): permutation test of the ratio of
  between- to within-group mean distance and leave-one-out nearest-neighbour accuracy, for the medial
  flow distance (:func:`rotflow.stats.medial_distance`) of the aligned models beside the straight-line
  (Procrustes) distance of their hubs and spoke ends; the principal modes' scores (the medial PCA of
  :func:`rotflow.stats.principal_modes` on the MedialMean, the Euclidean PCA of the points).
* ``bending`` -- the bending angle and volume of the rotational mean and of the Euclidean mean of the
  same aligned members, beside the members' mean values (bent meshes; bent s-reps' implied boundaries).
* ``triangle`` -- how often ``d(a, c) > d(a, b) + d(b, c)`` over all ordered triples of the cohorts
  (meshes: the flow distance; s-reps: the medial distance).
* ``mean_timing`` -- the means of the cohorts used here (benchmarks/stats_speed.py times the large ones).

``--sections separation,bending`` runs only those sections and merges them into the existing JSON
(each section records the command, load average and seconds of the run that made it, under ``runs``).

Not a test: timings are never asserted (tests/test_benchmarks_stats.py runs ``--quick``).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

from scipy.spatial.transform import RigidTransform, Rotation  # noqa: E402

from rotflow.io import read_shape  # noqa: E402
from rotflow.io.medial import read_medial  # noqa: E402
from rotflow.medial.boundary import boundary_mesh  # noqa: E402
from rotflow.medial.symmetry import best_half_turn  # noqa: E402
from rotflow.metrics import mesh_volume  # noqa: E402
from rotflow.stats import barycentre_residual, frechet_mean, mean_medial, mean_shape, principal_modes  # noqa: E402
from rotflow import se  # noqa: E402
from rotflow.stats.distance import path_lengths, size  # noqa: E402
from rotflow.stats.medial import model_points  # noqa: E402
from rotflow.stats.medial_twists import medial_scale, medial_twists  # noqa: E402

#: the two-group s-rep cohort, copied into the project (tests/data/SOURCES.md)
DEFAULT_SREPS = ROOT / "tests" / "data" / "cohorts" / "srep-twist"
DEFAULT_MESHES = ROOT / "tests" / "data" / "bent"
K_MEMBERS = 40  # members per point in the pose-mean comparison (the anchor)

# -- the geomstats child ------------------------------------------------------------------------------
GEOMSTATS_CHILD = r"""
import logging, sys, time, warnings
import numpy as np
warnings.simplefilter("ignore")
logging.disable(logging.WARNING)
import geomstats
from geomstats.geometry.special_euclidean import SpecialEuclidean
from geomstats.learning.exponential_barycenter import ExponentialBarycenter
from scipy.spatial.transform import Rotation
data = np.load(sys.argv[1])
frames, points = data["frames"], data["points"]
eps, n_vector, n_matrix = float(data["epsilon"]), int(data["n_vector"]), int(data["n_matrix"])
out = {"version": np.array(geomstats.__version__), "numpy": np.array(np.__version__)}
used = []
def fit(space, x):
    # the matrix form's generic logm can return NaN once the iteration is very close (scipy's logm on
    # near-identity products): then the next looser epsilon is used, and recorded
    for e in (eps, 1e-12, 1e-11, 1e-10, 1e-8):
        est = ExponentialBarycenter(space).set(epsilon=e, max_iter=200)
        t = time.perf_counter()
        try:
            est.fit(x)
        except ValueError:
            continue
        if np.all(np.isfinite(est.estimate_)):
            used.append(e)
            return est, time.perf_counter() - t
    raise RuntimeError("geomstats' ExponentialBarycenter failed at every epsilon")
vec = SpecialEuclidean(n=3, point_type="vector")
res_p, res_f, secs = [], [], []
for i in range(n_vector):
    x = np.concatenate([Rotation.from_matrix(frames[:, i]).as_rotvec(), points[:, i]], axis=1)
    est, t = fit(vec, x)
    secs.append(t)
    res_f.append(Rotation.from_rotvec(est.estimate_[:3]).as_matrix()); res_p.append(est.estimate_[3:])
out.update(vector_points=np.array(res_p), vector_frames=np.array(res_f), vector_seconds=np.array(secs))
mat = SpecialEuclidean(n=3)
res_p, res_f, secs = [], [], []
for i in range(n_matrix):
    g = np.tile(np.eye(4), (frames.shape[0], 1, 1)); g[:, :3, :3] = frames[:, i]; g[:, :3, 3] = points[:, i]
    est, t = fit(mat, g)
    secs.append(t)
    res_f.append(est.estimate_[:3, :3]); res_p.append(est.estimate_[:3, 3])
out.update(matrix_points=np.array(res_p).reshape(-1, 3), matrix_frames=np.array(res_f).reshape(-1, 3, 3),
           matrix_seconds=np.array(secs), epsilons=np.array(used))
np.savez(sys.argv[2], **out)
"""


def run_geomstats(python, frames, points, n_vector, n_matrix, epsilon=1e-13):
    """geomstats' ExponentialBarycenter on the first points, in a child process of ``python``; None if unavailable."""
    if not python or not Path(python).exists():
        return None, "geomstats: not available (no --geomstats-python / GEOMSTATS_PYTHON environment)"
    with tempfile.TemporaryDirectory() as tmp:
        src, dst = Path(tmp, "in.npz"), Path(tmp, "out.npz")
        np.savez(src, frames=frames, points=points, epsilon=epsilon, n_vector=n_vector, n_matrix=n_matrix)
        proc = subprocess.run([str(python), "-c", GEOMSTATS_CHILD, str(src), str(dst)], capture_output=True, text=True)
        if proc.returncode != 0:
            return None, "geomstats: not available (" + (proc.stderr.strip().splitlines() or ["failed"])[-1] + ")"
        with np.load(dst) as out:
            return {key: out[key] for key in out.files}, "geomstats " + str(out["version"])


# -- poses ----------------------------------------------------------------------------------------------
def pose_cohort(n, k=K_MEMBERS, seed=0):
    """k members of n poses: random base poses (positions ~ N(0, 10)), each member exp(xi) base with
    rotation parts ~ N(0, 0.25 rad) per component and translations ~ N(0, 2)."""
    rng = np.random.default_rng(seed)
    base_r = Rotation.random(n, random_state=rng).as_matrix()
    base_x = rng.normal(scale=10.0, size=(n, 3))
    xi = np.concatenate([rng.normal(scale=0.25, size=(k, n, 3)), rng.normal(scale=2.0, size=(k, n, 3))], axis=-1)
    frames, points = se.compose_left(xi, base_r[None], base_x[None])
    return points, frames


def scipy_mean(points, frames, tol=1e-14, max_iter=200):
    """Reference: per point, M <- exp(mean_k log(g_k M^-1)) M with scipy's RigidTransform (from member 0)."""
    k, n, _ = points.shape
    out_p, out_f = np.empty((n, 3)), np.empty((n, 3, 3))
    for i in range(n):
        g = RigidTransform.from_components(points[:, i], Rotation.from_matrix(frames[:, i]))
        m = g[0]
        for _ in range(max_iter):
            xi = (g * m.inv()).as_exp_coords().mean(axis=0)
            m = RigidTransform.from_exp_coords(xi) * m
            if np.abs(xi[:3]).max() <= tol and np.abs(xi[3:]).max() <= tol * np.abs(points).max():
                break
        mat = m.as_matrix()
        out_f[i], out_p[i] = mat[:3, :3], mat[:3, 3]
    return out_p, out_f


def agreement(pa, fa, pb, fb):
    """Max |position difference| (length units) and max |frame entry difference| (~ radians) over points."""
    return {"position": float(np.abs(pa - pb).max()), "frame": float(np.abs(fa - fb).max())}


def best_time(fn, runs):
    times = []
    for _ in range(runs):
        t = time.perf_counter()
        result = fn()
        times.append(time.perf_counter() - t)
    return min(times), result


def pose_section(args):
    n_cmp = 4 if args.quick else 20  # points compared with the reference loops (geomstats vector form)
    n_mat = 1 if args.quick else 3  # geomstats' matrix form (its generic logm takes seconds per point)
    n_big = 2000 if args.quick else 20000  # points timed for rotflow's per-point time
    points, frames = pose_cohort(n_big)
    frechet_mean(points[:, :10], frames[:, :10])  # warm-up (numba compilation or cache load)
    t_big, _ = best_time(lambda: frechet_mean(points, frames), 3)
    t_small, (rp, rf) = best_time(lambda: frechet_mean(points[:, :n_cmp], frames[:, :n_cmp]), 5)
    t_sp, (sp, sf) = best_time(lambda: scipy_mean(points[:, :n_cmp], frames[:, :n_cmp]), 1)
    gs, gs_label = run_geomstats(args.geomstats_python, frames[:, :n_cmp], points[:, :n_cmp], n_cmp, n_mat)

    def resid(p, f, m):
        r = barycentre_residual(points[:, :m], frames[:, :m], p, f)
        return {"rotation": float(np.abs(r[:, :3]).max()), "translation": float(np.abs(r[:, 3:]).max())}

    out = {
        "members": K_MEMBERS, "points_compared": n_cmp, "points_timed": n_big,
        "cohort": "random base poses (positions ~ N(0, 10)); members exp(xi) base, xi rotation ~ N(0, 0.25 rad), translation ~ N(0, 2)",
        "metric": "max over points of |x_a - x_b| (lengths; coordinates ~10) and of |E_a - E_b| entries (~radians)",
        "rotflow_s_per_point": t_big / n_big, "rotflow_s_per_point_small_batch": t_small / n_cmp,
        "scipy_s_per_point": t_sp / n_cmp,
        "rotflow_vs_scipy": agreement(rp, rf, sp, sf),
        "residual": {"rotflow": resid(rp, rf, n_cmp), "scipy": resid(sp, sf, n_cmp)},
        "geomstats": {"available": gs is not None, "label": gs_label},
    }
    out["speedup_vs_scipy"] = out["scipy_s_per_point"] / out["rotflow_s_per_point"]
    if gs is not None:
        g = out["geomstats"]
        g.update(version=str(gs["version"]), numpy=str(gs["numpy"]),
                 vector_s_per_point=float(np.median(gs["vector_seconds"])), vector_points=n_cmp,
                 matrix_s_per_point=float(np.median(gs["matrix_seconds"])), matrix_points=n_mat,
                 epsilon_requested=1e-13, epsilons_used=sorted({float(e) for e in gs["epsilons"]}))
        g["rotflow_vs_vector"] = agreement(rp, rf, gs["vector_points"], gs["vector_frames"])
        g["rotflow_vs_matrix"] = agreement(rp[:n_mat], rf[:n_mat], gs["matrix_points"], gs["matrix_frames"])
        g["residual_vector"] = resid(gs["vector_points"], gs["vector_frames"], n_cmp)
        g["speedup_vs_vector"] = g["vector_s_per_point"] / out["rotflow_s_per_point"]
        g["speedup_vs_matrix"] = g["matrix_s_per_point"] / out["rotflow_s_per_point"]
    return out


# -- distances and tests ------------------------------------------------------------------------------
def flow_matrix(points, frames, rho):
    """Flow distances d^2 = mean_i (L_i^2 + rho^2 phi_i^2) between all members, (k, k)."""
    k = len(points)
    d = np.zeros((k, k))
    for a in range(k - 1):
        lengths, angles = path_lengths(points[a][None], frames[a][None], points[a + 1:], frames[a + 1:])
        d[a, a + 1:] = np.sqrt(np.mean(lengths**2 + (rho * angles) ** 2, axis=1))
    return d + d.T


def euclid_matrix(points):
    """Root mean square distance of corresponding points between all members, (k, k)."""
    x = points.reshape(len(points), -1)
    sq = np.sum(x * x, axis=1)
    g = np.maximum(sq[:, None] + sq[None] - 2 * x @ x.T, 0.0) / points.shape[1]
    np.fill_diagonal(g, 0.0)
    return np.sqrt(g)


def permutation_test(d, labels, n_perm, seed=1):
    """Ratio of between- to within-group mean distance, its permutation p-value and z-score."""
    rng = np.random.default_rng(seed)
    k = len(labels)
    off = 1.0 - np.eye(k)

    def ratio(lab):  # lab: (p, k) of 0/1
        a, b = lab, 1.0 - lab
        da, db = a @ d, b @ d
        s_aa, s_bb, s_ab = (da * a).sum(1), (db * b).sum(1), (da * b).sum(1)
        na, nb = a.sum(1), b.sum(1)
        within = (s_aa + s_bb) / (na * (na - 1) + nb * (nb - 1))
        return (s_ab / (na * nb)) / within

    lab = np.asarray(labels, dtype=float)[None]
    observed = float(ratio(lab)[0])
    perms = np.stack([rng.permutation(lab[0]) for _ in range(n_perm)])
    null = ratio(perms)
    assert np.allclose(d * off, d)
    return {"ratio": observed, "p": float((1 + np.sum(null >= observed)) / (n_perm + 1)),
            "z": float((observed - null.mean()) / null.std()) if null.std() > 0 else None, "permutations": n_perm}, null


def loo_nn(d, labels):
    """Leave-one-out nearest-neighbour accuracy."""
    dd = d + np.diag(np.full(len(d), np.inf))
    labels = np.asarray(labels)
    return float(np.mean(labels[np.argmin(dd, axis=1)] == labels))


def loo_nn_features(features, labels):
    f = np.asarray(features)
    return loo_nn(np.linalg.norm(f[:, None] - f[None], axis=-1), labels)


def cohen_d(scores, labels):
    labels = np.asarray(labels)
    a, b = scores[labels == 1], scores[labels == 0]
    pooled = np.sqrt(((len(a) - 1) * a.var(ddof=1, axis=0) + (len(b) - 1) * b.var(ddof=1, axis=0)) / (len(a) + len(b) - 2))
    return np.abs(a.mean(axis=0) - b.mean(axis=0)) / pooled


def _flipped(model):
    """Whether a model's up spokes point to +z on average (the top objects' majority points them to -z; the
    bottom objects' to +z: counted for top objects only, by their hubs above z = 50)."""
    top = model.hubs[:, 2].mean() > 50.0
    return bool(top and np.mean((model.up_dirs - model.down_dirs)[:, 2]) > 0)


def medial_matrix(models, rho):
    """Medial flow distances (:func:`rotflow.stats.medial_distance`, one ``rho``) between all members, (k, k)."""
    k = len(models)
    d = np.zeros((k, k))
    for a in range(k - 1):
        y = medial_twists(models[a], models[a + 1:]) * medial_scale(models[a], rho)
        d[a, a + 1:] = np.linalg.norm(y, axis=1)
    return d + d.T


def cohort_rho(models):
    """The cohort's size: root mean square of the members' sizes (hubs and spoke ends)."""
    return float(np.sqrt(np.mean([size(model_points(m)) ** 2 for m in models])))


def separation_case(models, labels, align, n_perm):
    """Distances, tests and modes of one treatment of the s-rep cohort."""
    t = time.perf_counter()
    mean = mean_medial(models, align=align)
    t_mean = time.perf_counter() - t
    members = mean.members
    pts = np.stack([model_points(m) for m in members])
    rho = cohort_rho(members)
    t = time.perf_counter()
    flow = medial_matrix(members, rho)
    t_dist = time.perf_counter() - t
    dists = {"flow": flow, "euclidean": euclid_matrix(pts)}
    turns = np.degrees(np.linalg.norm(Rotation.from_matrix(mean.alignments.rotation).as_rotvec(), axis=1))
    out = {"members": len(models), "groups": {"bent": int(np.sum(labels)), "control": int(len(labels) - np.sum(labels))},
           "align": align, "rho": rho, "mean_seconds": t_mean, "distance_matrix_seconds": t_dist,
           "members_turned_by_the_alignment": int(np.sum(turns > 90.0)),
           "up_spokes_flipped_after_reindexing": int(sum(_flipped(m) for m in models))}
    nulls = {}
    for name, d in dists.items():
        test, nulls[name] = permutation_test(d, labels, n_perm)
        out[name] = dict(test, loo_nn=loo_nn(d, labels))
    # modes: the medial PCA of the members' medial twists at the mean (the rows whose norms are the
    # medial distances from the mean); the Euclidean PCA of the same points the straight line measures
    fm = principal_modes(mean, rho=rho)
    x = pts.reshape(len(pts), -1) / np.sqrt(pts.shape[1])
    xc = x - x.mean(axis=0)
    _, sv, vt = np.linalg.svd(xc / np.sqrt(len(x)), full_matrices=False)
    e_scores = xc @ vt.T / np.where(sv > 0, sv, 1.0)
    modes = {"flow": (fm.scores, fm.explained, fm.sd), "euclidean": (e_scores, sv**2 / np.sum(sv**2), sv)}
    for name, (scores, explained, sd) in modes.items():
        out[name]["modes"] = {"explained": [float(v) for v in explained[:5]],
                              "cohen_d": [float(v) for v in cohen_d(scores[:, :3], labels)],
                              "loo_nn_3_modes": loo_nn_features(scores[:, :3] * sd[:3], labels)}
    for key in ("ratio_z", "loo_nn"):
        f, e = (out["flow"]["z"], out["euclidean"]["z"]) if key == "ratio_z" else (out["flow"]["loo_nn"], out["euclidean"]["loo_nn"])
        out.setdefault("winner", {})[key] = "flow" if f > e else "euclidean" if e > f else "tie"
    return out, dists, nulls, modes


def read_sreps(folder, limit=None):
    groups = {}
    for group, prefix in (("bent", "top"), ("control", "top"), ("control", "bot")):
        files = sorted(Path(folder, group).glob(f"{prefix}_*.vtk"), key=lambda p: int("".join(filter(str.isdigit, p.stem))))
        groups[f"{group}_{prefix}"] = [read_medial(f) for f in files[:limit]]
        groups[f"{group}_{prefix}_names"] = [f.name for f in files[:limit]]
    return groups


def reindex_turned(sreps):
    """The top members stored with the layout turned about the long axis, re-indexed (the cohort in place).

    Each top member is compared with ``control/top_0`` as stored and re-indexed by the layout's half turn
    about its spine (:func:`rotflow.medial.symmetry.best_half_turn`, rigid residual of hubs and spoke
    ends) and kept in the better indexing. The bottom objects are not re-indexed: they are another
    object, whose residual to top_0 is about 2.4 either way, and the rigid alignment turns them.
    """
    ref = sreps["control_top"][0]
    out = {"reference": "control/" + sreps["control_top_names"][0], "axes": ["none", "spine"], "members": {}}
    residual = {"turned_as_stored": [], "turned_reindexed": [], "unturned": []}
    for group in ("bent_top", "control_top"):
        names, fixed = [], []
        for name, m in zip(sreps[f"{group}_names"], sreps[group]):
            best, axis, res = best_half_turn(m, ref)
            fixed.append(best)
            if axis != "none":
                names.append(name)
            if group == "control_top" and name != sreps["control_top_names"][0]:
                if axis == "none":
                    residual["unturned"].append(res["none"])
                else:
                    residual["turned_as_stored"].append(res["none"])
                    residual["turned_reindexed"].append(res[axis])
            if axis != "none" and not _flipped(m):
                raise AssertionError(f"{group} {name}: re-indexed, but its up spokes point as the reference's")
        out["members"][group] = names
        sreps[f"{group}_as_stored"], sreps[group] = sreps[group], fixed
    out["count"] = sum(len(v) for v in out["members"].values())
    out["control_residual_to_reference"] = {key: _summary(v) for key, v in residual.items()}
    out["definition"] = ("rigid residual: root mean square distance of hubs and up, down, crest spoke ends to the reference's "
                         "after the best rotation and translation (rotflow.fit.fit_similarity without scale); control top members")
    return out


def separation_section(args, sreps, images):
    n_perm = 500 if args.quick else 10_000
    bent, ctop, cbot = sreps["bent_top"], sreps["control_top"], sreps["control_bot"]
    cases, figures = {}, {}
    two = bent + ctop
    lab2 = np.array([1] * len(bent) + [0] * len(ctop))
    # no "none": 3 bent members are the object (and its layout) turned 180 degrees about the sheet normal,
    # the bottom objects 180 degrees about the long axis, so unaligned hub frames have no mean
    for align in ("rigid", "similarity"):
        cases[f"bent_vs_control_top/{align}"], *figures[f"bent_vs_control_top/{align}"] = separation_case(two, lab2, align, n_perm)
    # the same with the 15 turned top members as stored (not re-indexed): what the re-indexing changes
    cases["bent_vs_control_top/rigid/as_stored"] = separation_case(sreps["bent_top_as_stored"] + sreps["control_top_as_stored"],
                                                                   lab2, "rigid", n_perm)[0]
    everyone = bent + ctop + cbot
    lab3 = np.array([1] * len(bent) + [0] * (len(ctop) + len(cbot)))
    cases["all/rigid"], *figures["all/rigid"] = separation_case(everyone, lab3, "rigid", n_perm)
    sub = np.array([0] * len(bent) + [1] * len(ctop) + [2] * len(cbot))
    if images:
        separation_pictures(images, figures, lab2, sub)
    return cases


# -- bending and volume -----------------------------------------------------------------------------------
def bending_angle(points):
    """Degrees between the end tangents of the shape's centre line, fitted by least squares as the quadratic
    ``c(s) = (s, q2(s), q3(s))`` over all vertices, ``s, 2, 3`` the shape's principal coordinates, between the
    smallest and largest ``s`` (0 for a straight shape; for an arc of angle a, about a)."""
    c = points - points.mean(axis=0)
    axes = np.linalg.svd(c, full_matrices=False)[2]
    q = c @ axes.T
    s = q[:, 0]
    design = np.stack([s * s, s, np.ones_like(s)], axis=1)
    coef = np.linalg.lstsq(design, q[:, 1:], rcond=None)[0]  # (3, 2): q2, q3 = a s^2 + b s + c
    tangent = lambda t: np.concatenate([[1.0], 2 * coef[0] * t + coef[1]])  # noqa: E731
    u, v = tangent(s.min()), tangent(s.max())
    return float(np.degrees(np.arccos(np.clip(u @ v / np.linalg.norm(u) / np.linalg.norm(v), -1.0, 1.0))))


def _summary(values):
    v = np.asarray(values, dtype=float)
    return {"mean": float(v.mean()), "median": float(np.median(v)), "sd": float(v.std(ddof=1)) if len(v) > 1 else 0.0, "min": float(v.min()), "max": float(v.max())}


def euclidean_medial_mean(members):
    """The straight-line mean of the same points: hubs, spoke ends and crest bases averaged; each spoke
    the vector from its (mean) tail to its (mean) end."""
    avg = lambda f: np.mean([f(m) for m in members], axis=0)  # noqa: E731
    hubs, up, down, crest = avg(lambda m: m.hubs), avg(lambda m: m.up_ends()), avg(lambda m: m.down_ends()), avg(lambda m: m.crest_ends())
    bases = avg(lambda m: m.crest_bases)
    spoke = lambda e, b: (e - b, np.linalg.norm(e - b, axis=1))  # noqa: E731
    (ud, ul), (dd, dl), (cd, cl) = spoke(up, hubs), spoke(down, hubs), spoke(crest, bases)
    return members[0].copy(hubs=hubs, up_dirs=ud, up_lengths=ul, down_dirs=dd, down_lengths=dl,
                           crest_dirs=cd, crest_lengths=cl, crest_bases=bases)


def bending_section(args, sreps, images):
    files = sorted(Path(args.meshes).glob("*.vtk"))
    shapes = [read_shape(f) for f in files]
    x = np.stack([s.points for s in shapes])
    faces = shapes[0].faces
    out = {"definition": "bending: degrees between the end tangents of the least-squares quadratic centre line "
                         "(s, q2(s), q3(s)) in the principal coordinates of the vertices; volume: rotflow.metrics.mesh_volume "
                         "(s-reps: of the implied boundary, rotflow.medial.boundary.boundary_mesh)"}
    meshes = {"members": len(shapes), "vertices": int(x.shape[1]),
              "member_bending": _summary([bending_angle(p) for p in x]),
              "member_volume": _summary([float(mesh_volume(p, faces)) for p in x])}
    pics = {}
    for align in (("rigid",) if args.quick else ("none", "rigid")):
        m = mean_shape(x, faces=faces, align=align)
        eu = m.members.mean(axis=0)
        meshes[align] = {"rotational": {"bending": bending_angle(m.points), "volume": float(mesh_volume(m.points, faces))},
                         "euclidean": {"bending": bending_angle(eu), "volume": float(mesh_volume(eu, faces))}}
        pics[align] = (m.members, m.points, eu)
    out["meshes"] = meshes
    bent = sreps["bent_top"]
    mm = mean_medial(bent, align="rigid")
    surf = lambda model: boundary_mesh(model)  # noqa: E731
    em = euclidean_medial_mean(mm.members)
    member_b = [surf(m) for m in mm.members]
    rb, eb = surf(mm.model), surf(em)
    out["sreps"] = {"members": len(bent), "align": "rigid",
                    "member_bending": _summary([bending_angle(p) for p, _ in member_b]),
                    "member_volume": _summary([float(mesh_volume(p, f)) for p, f in member_b]),
                    "rotational": {"bending": bending_angle(rb[0]), "volume": float(mesh_volume(*rb))},
                    "euclidean": {"bending": bending_angle(eb[0]), "volume": float(mesh_volume(*eb))}}
    if images:
        means_picture(images, pics["rigid"], faces, (member_b, rb, eb), meshes, out["sreps"])
    return out


# -- triangle inequality ----------------------------------------------------------------------------------
def triangle_failures(d):
    """Ordered triples (a, b, c) of distinct members with d(a, c) > d(a, b) + d(b, c) (relative 1e-12)."""
    k = len(d)
    lhs = d[:, None, :]  # d(a, c)
    rhs = d[:, :, None] + d[None, :, :]  # d(a, b) + d(b, c)
    distinct = (np.arange(k)[:, None, None] != np.arange(k)[None, :, None]) & \
               (np.arange(k)[None, :, None] != np.arange(k)[None, None, :]) & \
               (np.arange(k)[:, None, None] != np.arange(k)[None, None, :])
    excess = np.where(distinct, lhs - rhs, -np.inf)
    fails = excess > 1e-12 * np.maximum(rhs, 1e-300)
    worst = float(np.max(np.where(distinct, (lhs - rhs) / np.where(rhs > 0, rhs, 1.0), -np.inf)))
    return {"triples": int(distinct.sum()), "failures": int(fails.sum()), "fraction": float(fails.sum() / distinct.sum()),
            "worst_relative_excess": worst}


def triangle_section(args, sreps):
    files = sorted(Path(args.meshes).glob("*.vtk"))
    shapes = [read_shape(f) for f in files]
    x = np.stack([s.points for s in shapes])
    out = {"meshes": {}, "sreps": {}}
    for align in ("none", "rigid"):
        m = mean_shape(x, faces=shapes[0].faces, align=align)
        rho = float(np.sqrt(np.mean([size(p) ** 2 for p in m.members])))
        out["meshes"][align] = {"flow": triangle_failures(flow_matrix(m.members, m.member_frames, rho)),
                                "euclidean": triangle_failures(euclid_matrix(m.members))}
    models = sreps["bent_top"] + sreps["control_top"] + sreps["control_bot"]
    for align in ("none", "rigid"):
        members = mean_medial(models, align="rigid").members if align == "rigid" else models
        pts = np.stack([model_points(mm) for mm in members])
        out["sreps"][align] = {"flow": triangle_failures(medial_matrix(members, cohort_rho(members))),
                               "euclidean": triangle_failures(euclid_matrix(pts))}
    out["frames"] = ("meshes: the flow distance, each member's neighbourhood frames as mean_shape fits them (from the mean); "
                     "s-reps: the medial distance (rotflow.stats.medial_distance), the turned top members re-indexed; "
                     "rho the cohort's size")
    return out


# -- mean timing ----------------------------------------------------------------------------------------
def timing_section(args, sreps):
    files = sorted(Path(args.meshes).glob("*.vtk"))
    shapes = [read_shape(f) for f in files]
    x, faces = np.stack([s.points for s in shapes]), shapes[0].faces
    models = sreps["bent_top"] + sreps["control_top"] + sreps["control_bot"]
    runs = 1 if args.quick else 3
    rows = []
    mean_shape(x[:2], faces=faces)  # warm-up
    for label, fn in ((f"mean_shape, {len(x)} bent meshes ({x.shape[1]} vertices), align none", lambda: mean_shape(x, faces=faces)),
                      (f"mean_shape, {len(x)} bent meshes, align rigid", lambda: mean_shape(x, faces=faces, align="rigid")),
                      (f"mean_medial, {len(models)} s-reps, align rigid", lambda: mean_medial(models, align="rigid")),
                      (f"mean_medial, {len(sreps['bent_top']) + len(sreps['control_top'])} top s-reps, align rigid",
                       lambda: mean_medial(sreps["bent_top"] + sreps["control_top"], align="rigid"))):
        times = []
        for _ in range(runs):
            t = time.perf_counter()
            fn()
            times.append(time.perf_counter() - t)
        rows.append({"case": label, "median_s": float(np.median(times)), "best_s": float(min(times)), "runs": runs})
    return rows


# -- pictures -----------------------------------------------------------------------------------------
def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def separation_pictures(images, figures, lab2, sub):
    plt = _plt()
    names = {0: "bent (top)", 1: "control top", 2: "control bottom (turned)"}
    colours = {0: "tab:red", 1: "tab:blue", 2: "tab:cyan"}
    fig, axes = plt.subplots(2, 2, figsize=(10, 9))
    for row, (case, groups) in enumerate((("bent_vs_control_top/rigid", 1 - lab2), ("all/rigid", sub))):
        _, _, modes = figures[case]
        for col, kind in enumerate(("flow", "euclidean")):
            ax = axes[row, col]
            scores, explained, sd = modes[kind]
            for g in np.unique(groups):
                sel = groups == g
                ax.scatter(scores[sel, 0] * sd[0], scores[sel, 1] * sd[1], s=16, c=colours[g], label=names[g])
            ax.set_xlabel(f"PC1 ({100 * explained[0]:.1f} %)")
            ax.set_ylabel(f"PC2 ({100 * explained[1]:.1f} %)")
            ax.set_title(f"{'medial flow (medial twists at the mean)' if kind == 'flow' else 'Euclidean (hubs, spoke ends)'}: "
                         f"{'bent vs control top' if row == 0 else 'all 110'}", fontsize=10)
            ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(Path(images, "stats-modes.png"), dpi=90)
    plt.close(fig)
    fig, ax = plt.subplots(figsize=(6, 4))
    for case, ls in (("bent_vs_control_top/rigid", "-"), ("all/rigid", "--")):
        for kind, c in (("flow", "tab:green"), ("euclidean", "tab:gray")):
            ex = figures[case][2][kind][1][:10]
            ax.plot(np.arange(1, len(ex) + 1), np.cumsum(ex), ls, marker="o", c=c, label=f"{kind}, {case.split('/')[0]}")
    ax.set_xlabel("modes")
    ax.set_ylabel("cumulative explained variance")
    ax.set_ylim(0, 1.02)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(Path(images, "stats-explained.png"), dpi=90)
    plt.close(fig)
    dists, nulls, _ = figures["bent_vs_control_top/rigid"]
    fig, axes = plt.subplots(1, 3, figsize=(14, 4.6))
    for ax, kind in zip(axes[:2], ("flow", "euclidean")):
        im = ax.imshow(dists[kind], cmap="viridis")
        ax.set_title(f"{'medial flow' if kind == 'flow' else 'straight-line'} distance (20 bent, then 45 control top)", fontsize=9)
        fig.colorbar(im, ax=ax, shrink=0.8)
    for kind, c in (("flow", "tab:green"), ("euclidean", "tab:gray")):
        d = dists[kind]
        obs = permutation_test(d, lab2, 1)[0]["ratio"]
        axes[2].hist(nulls[kind], bins=40, color=c, alpha=0.6, label=f"{kind}: permutations")
        axes[2].axvline(obs, color=c, lw=2, label=f"{kind}: observed {obs:.3f}")
    axes[2].set_xlabel("between / within mean distance")
    axes[2].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(Path(images, "stats-distances.png"), dpi=90)
    plt.close(fig)


def means_picture(images, mesh_pics, faces, srep_pics, meshes, sreps):
    plt = _plt()
    members, rot, eu = mesh_pics
    member_b, rb, eb = srep_pics
    fig = plt.figure(figsize=(13, 8))
    rows = ((members[0], rot, eu, faces, meshes["rigid"], meshes, "mesh"),
            (member_b[0][0], rb[0], eb[0], rb[1], sreps, sreps, "s-rep boundary"))
    for r, (mem, rp, ep, f, res, summ, what) in enumerate(rows):
        lo, hi = np.min([mem, rp, ep], axis=(0, 1)), np.max([mem, rp, ep], axis=(0, 1))
        for c, (p, title) in enumerate(((mem, f"a member ({what})\nmembers: bending {summ['member_bending']['mean']:.1f} deg, "
                                              f"volume {summ['member_volume']['mean']:.4g}"),
                                             (rp, f"rotational mean\nbending {res['rotational']['bending']:.1f} deg, "
                                                  f"volume {res['rotational']['volume']:.4g}"),
                                             (ep, f"Euclidean mean\nbending {res['euclidean']['bending']:.1f} deg, "
                                                  f"volume {res['euclidean']['volume']:.4g}"))):
            ax = fig.add_subplot(2, 3, 3 * r + c + 1, projection="3d")
            ax.plot_trisurf(p[:, 0], p[:, 1], p[:, 2], triangles=f, color=("tab:orange", "tab:green", "tab:gray")[c],
                            linewidth=0.1, edgecolor="k", alpha=0.9)
            ax.set_xlim(lo[0], hi[0]); ax.set_ylim(lo[1], hi[1]); ax.set_zlim(lo[2], hi[2])  # noqa: E702
            ax.set_box_aspect(hi - lo)
            ax.view_init(elev=12, azim=-80)
            ax.set_title(title, fontsize=9)
            ax.set_axis_off()
    fig.tight_layout()
    fig.savefig(Path(images, "stats-bent-means.png"), dpi=90)
    plt.close(fig)


# -- main ---------------------------------------------------------------------------------------------
def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="small sizes and 500 permutations (a check that it runs)")
    parser.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "statistics.json", help="the JSON written")
    parser.add_argument("--images", type=Path, default=ROOT / "docs" / "images", help="folder of the stats-*.png pictures")
    parser.add_argument("--no-images", action="store_true", help="write no pictures")
    parser.add_argument("--sreps", type=Path, default=DEFAULT_SREPS, help="the srep-twist cohort (bent/, control/)")
    parser.add_argument("--meshes", type=Path, default=DEFAULT_MESHES, help="folder of the bent .vtk meshes")
    parser.add_argument("--geomstats-python", default=os.environ.get("GEOMSTATS_PYTHON"),
                        help="python of an environment with geomstats (numpy < 2); default $GEOMSTATS_PYTHON")
    parser.add_argument("--sections", default=",".join(SECTIONS),
                        help="comma-separated sections to run (default all); a subset is merged into the existing --out JSON")
    args = parser.parse_args(argv)
    wanted = [key.strip() for key in args.sections.split(",") if key.strip()]
    unknown = sorted(set(wanted) - set(SECTIONS))
    if unknown or not wanted:
        parser.error(f"--sections: expected some of {', '.join(SECTIONS)}; got {args.sections!r}")
    images = None if args.no_images else args.images
    if images:
        images.mkdir(parents=True, exist_ok=True)
    command = "python benchmarks/shape_statistics.py" + (" --quick" if args.quick else "") + \
        ("" if set(wanted) == set(SECTIONS) else " --sections " + ",".join(wanted))
    merge = set(wanted) != set(SECTIONS) and args.out.exists()
    result = json.loads(args.out.read_text()) if merge else {}
    runs = result.setdefault("runs", {})
    for key in SECTIONS:  # sections kept from a run before "runs" existed: that run's command and load
        if key in result and key not in runs and "command" in result:
            runs[key] = {"command": result["command"], "load_average_before": result.get("load_average")}
    result.update(command=command, load_average=list(os.getloadavg()), numpy=np.__version__)
    t0 = time.perf_counter()
    sreps = read_sreps(args.sreps, limit=None)
    result["sreps"] = {key: len(v) for key, v in sreps.items() if not key.endswith(("_names", "_as_stored"))}
    result["turned"] = reindex_turned(sreps)  # every later section uses the re-indexed members
    sections = {"pose_mean": lambda: pose_section(args), "separation": lambda: separation_section(args, sreps, images),
                "bending": lambda: bending_section(args, sreps, images), "triangle": lambda: triangle_section(args, sreps),
                "mean_timing": lambda: timing_section(args, sreps)}
    for key in SECTIONS:
        if key not in wanted:
            continue
        load = list(os.getloadavg())
        t = time.perf_counter()
        result[key] = sections[key]()
        runs[key] = {"command": command, "load_average_before": load, "load_average_after": list(os.getloadavg()),
                     "seconds": time.perf_counter() - t}
        print(f"{key}: {time.perf_counter() - t:.1f} s", file=sys.stderr)
    result["seconds"] = time.perf_counter() - t0
    args.out.parent.mkdir(parents=True, exist_ok=True)
    tmp = args.out.with_name(args.out.name + ".tmp")
    tmp.write_text(json.dumps(result, indent=1) + "\n")
    tmp.replace(args.out)
    report(result)


#: the sections, in the order they run (the keys of the JSON)
SECTIONS = ("pose_mean", "separation", "bending", "triangle", "mean_timing")


def report(r):
    t = r["turned"]
    c = t["control_residual_to_reference"]
    print(f"turned: {t['count']} top members re-indexed ({', '.join(f'{g} {len(v)}' for g, v in t['members'].items())}); "
          f"control residual to {t['reference']}: unturned median {c['unturned']['median']:.2f}, turned as stored "
          f"{c['turned_as_stored']['median']:.2f}, re-indexed {c['turned_reindexed']['median']:.2f}")
    if "pose_mean" in r:
        report_poses(r["pose_mean"])
    report_rest(r)


def report_poses(p):
    print(f"pose mean, {p['members']} members per point: rotflow {p['rotflow_s_per_point'] * 1e6:.2f} us/point "
          f"({p['points_timed']} points), scipy RigidTransform loop {p['scipy_s_per_point'] * 1e3:.2f} ms/point "
          f"({p['speedup_vs_scipy']:.0f}x); rotflow vs scipy: positions {p['rotflow_vs_scipy']['position']:.1e}, "
          f"frames {p['rotflow_vs_scipy']['frame']:.1e}")
    g = p["geomstats"]
    if g["available"]:
        print(f"  {g['label']} ExponentialBarycenter: vector form {g['vector_s_per_point'] * 1e3:.1f} ms/point "
              f"({g['speedup_vs_vector']:.0f}x), matrix form {g['matrix_s_per_point']:.2f} s/point ({g['speedup_vs_matrix']:.0f}x); "
              f"agreement vector {g['rotflow_vs_vector']['position']:.1e} / {g['rotflow_vs_vector']['frame']:.1e}, "
              f"matrix {g['rotflow_vs_matrix']['position']:.1e} / {g['rotflow_vs_matrix']['frame']:.1e}")
    else:
        print(f"  {g['label']}")


def report_rest(r):
    for case, c in r.get("separation", {}).items():
        for kind in ("flow", "euclidean"):
            k = c[kind]
            print(f"separation {case} {kind}: ratio {k['ratio']:.4f} p {k['p']:.2g} z {k['z']:.1f} LOO-NN {k['loo_nn']:.3f}; "
                  f"modes explained {k['modes']['explained'][:3]}, Cohen d {[round(v, 2) for v in k['modes']['cohen_d']]}, "
                  f"LOO-NN(3 modes) {k['modes']['loo_nn_3_modes']:.3f}")
    b = r.get("bending", {})
    for what in [w for w in ("meshes", "sreps") if w in b]:
        s = b[what]
        res = s.get("rigid", s)
        print(f"bending {what}: members {s['member_bending']['mean']:.1f} deg / volume {s['member_volume']['mean']:.5g}; "
              f"rotational mean {res['rotational']['bending']:.1f} / {res['rotational']['volume']:.5g}; "
              f"Euclidean mean {res['euclidean']['bending']:.1f} / {res['euclidean']['volume']:.5g}")
    for what, cases in r.get("triangle", {}).items():
        if what == "frames":
            continue
        for align, kinds in cases.items():
            print(f"triangle {what} {align}: flow {kinds['flow']['failures']}/{kinds['flow']['triples']}, "
                  f"euclidean {kinds['euclidean']['failures']}/{kinds['euclidean']['triples']}")
    for row in r.get("mean_timing", []):
        print(f"timing {row['case']}: median {row['median_s']:.3f} s")


if __name__ == "__main__":
    main()
