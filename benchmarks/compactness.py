"""How compact rotflow's modes are beside the Euclidean PCA of the same aligned points, and how far the
mean of two lies from the flow's midpoint when frames are derived.

Compactness is measured where both PCAs can be compared: in positions. Each cohort is aligned once
(``mean_shape`` / ``mean_medial``, rigid); the medial (or flow) PCA is rotflow's ``principal_modes`` of
that mean, the Euclidean PCA is the SVD of the same aligned points (hubs and spoke ends for s-reps).
For every truncation k the members are rebuilt from their first k scores (``reconstruct`` for rotflow,
the projection for the Euclidean PCA) and the root mean square position error over all members and
points is reported, relative to the cohort's RMS radius. The "explained" shares of the two PCAs are not
comparable (rotflow's is of twists: rotations scaled by rho, and translations), the errors are.

Usage::

    python benchmarks/compactness.py [--out benchmarks/compactness.json] [--data ../shared/data]
"""

from __future__ import annotations

import argparse
import itertools
import json
import sys
import time
from pathlib import Path

import numpy as np

import rotflow
from rotflow.io import read_shape
from rotflow.io.medial import read_medial
from rotflow.medial.symmetry import best_half_turn
from rotflow.stats import mean_medial, mean_shape, principal_modes, reconstruct
from rotflow.stats.distance import size  # the RMS radius (root mean square distance from each member's centroid)
from rotflow.stats.medial import model_points

ROOT = Path(__file__).resolve().parents[1]


def euclidean_pca(x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The Euclidean PCA of (k, n, 3) aligned points: the mean (n 3,), the standard deviations (K,) of the
    scores over the k members and the unit components (K, n 3), all of the flattened coordinates."""
    flat = x.reshape(len(x), -1)
    mean = flat.mean(axis=0)
    _, s, vt = np.linalg.svd(flat - mean, full_matrices=False)
    return mean, s / np.sqrt(len(x)), vt


def euclidean_errors(x: np.ndarray, ks) -> list[float]:
    """RMS position error of the (k, n, 3) members rebuilt from k Euclidean modes, for each k."""
    flat = x.reshape(len(x), -1)
    mean, _, vt = euclidean_pca(x)
    out = []
    for k in ks:
        v = vt[:k]
        rebuilt = mean + (flat - mean) @ v.T @ v
        out.append(float(np.sqrt(np.mean(np.sum((rebuilt - flat).reshape(x.shape) ** 2, axis=-1)))))
    return out


def rotflow_errors(mean, members_points, as_points, ks) -> tuple[list[float], list[float]]:
    modes = principal_modes(mean)
    out = []
    for k in ks:
        err = [np.sum((as_points(reconstruct(mean, modes, i, k)[0]) - members_points[i]) ** 2, axis=-1)
               for i in range(len(members_points))]
        out.append(float(np.sqrt(np.mean(err))))
    return out, [float(v) for v in modes.explained[:3]]


def compare(name, mean, pts, as_points, ks):
    radius = size(pts)
    flow, explained = rotflow_errors(mean, pts, as_points, ks)
    euclid = euclidean_errors(pts, ks)
    return {"cohort": name, "members": int(len(pts)), "rms_radius": radius, "k": list(ks),
            "rotflow_rms_error": [e / radius for e in flow], "euclidean_rms_error": [e / radius for e in euclid],
            "rotflow_explained_3": explained,
            "rotflow_better_at": [int(k) for k, f, e in zip(ks, flow, euclid) if f < e]}


def mesh_mean(folder: Path):
    """The rigid ``mean_shape`` of the folder's .vtk meshes (in name order), its aligned members' points and
    the meshes' (common) faces."""
    shapes = [read_shape(p) for p in sorted(folder.glob("*.vtk"))]
    mean = mean_shape(np.stack([s.points for s in shapes]), faces=shapes[0].faces, align="rigid")
    return mean, np.asarray(mean.members), shapes[0].faces


def mesh_cohort(folder: Path):
    mean, pts, _ = mesh_mean(folder)
    return compare(f"meshes/{folder.name}", mean, pts, lambda p: p, range(1, len(pts)))


def srep_mean(folder: Path, groups):
    """The rigid ``mean_medial`` of the s-reps ``folder/group/prefix_*.vtk`` of each (group, prefix), the
    turned top layouts re-indexed, and its aligned members' points (``model_points``: hubs, spoke ends)."""
    models = []
    ref = read_medial(folder / "control" / "top_srep_twist0.vtk")  # the reference of docs/statistics.md, section 2
    for group, prefix in groups:
        for p in sorted((folder / group).glob(f"{prefix}_*.vtk"), key=lambda p: int("".join(filter(str.isdigit, p.stem)))):
            m = read_medial(p)
            if prefix == "top":  # the layouts stored turned half a turn, re-indexed (docs/statistics.md)
                m = best_half_turn(m, ref)[0]
            models.append(m)
    mean = mean_medial(models, align="rigid")
    return mean, np.stack([model_points(m) for m in mean.members])


def srep_cohort(folder: Path, groups):
    mean, pts = srep_mean(folder, groups)
    ks = [k for k in (1, 2, 3, 5, 10, 20, 40) if k < len(pts)]
    return compare("srep-twist/" + "+".join(f"{g}/{p}" for g, p in groups), mean, pts, model_points, ks)


def mean_of_two(folders):
    """The mean of two members against the flow's midpoint, frames derived for each (the defaults)."""
    rows = []
    for folder in folders:
        files = sorted(folder.glob("*.vtk"))
        for p, q in itertools.combinations(files, 2):
            a, b = read_shape(p), read_shape(q)
            m = mean_shape(np.stack([a.points, b.points]), faces=a.faces)
            mid = rotflow.flow_between(a.points, b.points, faces=a.faces).positions(0.5)
            r = size(mid[None])
            d = np.linalg.norm(m.points - mid, axis=1)
            rows.append({"pair": [f"{folder.name}/{p.name}", f"{folder.name}/{q.name}"],
                         "rms": float(np.sqrt(np.mean(d**2)) / r), "max": float(d.max() / r)})
    return rows


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", default=str(ROOT.parent / "shared" / "data"))
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "compactness.json"))
    ap.add_argument("--quick", action="store_true", help="the bent meshes only")
    args = ap.parse_args(argv)
    data = Path(args.data)
    t0 = time.perf_counter()
    out = {"command": "python benchmarks/compactness.py" + (" --quick" if args.quick else ""), "compactness": []}
    out["compactness"].append(mesh_cohort(data / "meshes" / "bent"))
    if not args.quick:
        twist = data / "cohorts" / "srep-twist"
        out["compactness"].append(srep_cohort(twist, [("bent", "top"), ("control", "top")]))
        out["compactness"].append(srep_cohort(twist, [("bent", "top"), ("control", "top"), ("control", "bot")]))
    pairs = mean_of_two([data / "meshes" / "bent", data / "meshes" / "caudate"])
    out["mean_of_two"] = {"pairs": pairs, "median_rms": float(np.median([p["rms"] for p in pairs])),
                          "max_rms": float(max(p["rms"] for p in pairs)), "max_vertex": float(max(p["max"] for p in pairs))}
    out["seconds"] = time.perf_counter() - t0
    Path(args.out).write_text(json.dumps(out, indent=1) + "\n")
    for c in out["compactness"]:
        print(c["cohort"], "k", c["k"])
        print("  rotflow  ", " ".join(f"{v:.4f}" for v in c["rotflow_rms_error"]))
        print("  euclidean", " ".join(f"{v:.4f}" for v in c["euclidean_rms_error"]))
    m = out["mean_of_two"]
    print(f"mean of two vs midpoint: median RMS {m['median_rms']:.2e}, max RMS {m['max_rms']:.2e}, max vertex {m['max_vertex']:.2e}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
