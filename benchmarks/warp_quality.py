"""Quality of the dense warp (rotflow.warp) on the bent meshes, beside a thin-plate-spline baseline.

    python benchmarks/warp_quality.py                         # all 45 pairs of the ten bent meshes
    python benchmarks/warp_quality.py --pairs first           # (bent00, bentJ), J = 1..9
    python benchmarks/warp_quality.py --pairs consecutive     # (bentJ, bentJ+1), J = 0..8
    python benchmarks/warp_quality.py --meshes DIR --out q.json --images DIR
    python benchmarks/warp_quality.py --smoke --out q.json    # one pair, coarse voxels (a check that it runs)

A measurement, not a test. The meshes (``--meshes``, default ``tests/data/bent``: the ten bent
ellipsoid-like surfaces of DCBIA-OrthoLab/ShapeVariationAnalyzer, 492 vertices in correspondence,
tests/data/SOURCES.md) are paired as ``--pairs`` says; each pair (S0, S1) is taken in that order
(S0 the lower number). For each pair:

0. **Collisions.** Whether the shape's own rotational flow (``warp.flow``) is collision-free
   (:func:`rotflow.collisions.find_collisions`): the fold target is for those pairs.

1. **Images.** One axis-aligned grid (:func:`rotflow.warp.voxelise.grid_for`) around both shapes plus
   ``--margin-factor`` times the warp's margin on every side (so that the blend to the far field is on
   the grid), voxel size the pair's mean edge length / ``--voxels-per-edge`` (default 2). S0 and S1
   are voxelised independently on it (:func:`rotflow.warp.voxelise.voxelise`).
2. **rotflow.** ``Warp.between(S0, S1, faces=F, far="still")``; S0's label image is resampled to
   t = 1 through the backward map phi_1^-1 = ``warp.grid(-1)`` (``resample(..., labels=True)``) and
   compared with S1's label image (Dice). Folded voxels (``jacobian_determinant <= 0``) and the
   minimum Jacobian are counted for the backward map (the one the resampling uses) and for phi_1;
   the JSON says how far the folded voxels are from the nearest vertex and how many are inside S0 or S1.
   Inverse consistency ``|phi_1(phi_1^-1(x)) - x|`` and ``|phi_1^-1(phi_1(x)) - x|`` (mean, max; the
   table gives the worse order) over the BAND (voxel centres within one warp margin of a vertex of S0
   or S1) and over its NEAR part (within two mean edge lengths of a vertex). Vertex residuals:
   ``warp.residual(1)`` (forward,
   ``|phi_1(S0_i) - S1_i|``) and ``|phi_1^-1(S1_i) - S0_i|`` (backward).
3. **Thin-plate spline** of the same control points (the vertices):
   ``scipy.interpolate.RBFInterpolator(S1, S0 - S1, kernel="thin_plate_spline")`` (the backward map,
   interpolating), evaluated at every voxel centre; the label image is resampled through it with the
   same label-preserving resampler (the TPS displacement put on a FieldGrid whose nodes are the voxel
   centres, so only the map differs); its Jacobian by central differences (``numpy.gradient`` of the
   displacement, world units; one-sided at the grid's faces). Its inverse consistency is measured
   against the forward TPS fitted S0 -> S1: ``|tps_fwd(tps_bwd(x)) - x|`` and the other order.

The table puts both side by side per pair (Dice before warping as a reference); the JSON holds every
figure and the settings; pictures (``docs/images/warp-*.png``; matplotlib): a slice of S0's labels
warped at several t with S[t]'s contour (the worst pair of rotflow by Dice, or ``--picture-pair``),
and the Dice bars of every pair. Needs pyvista (VTK), scipy, matplotlib for the pictures.
"""

from __future__ import annotations

import argparse
import itertools
import json
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT / "src") not in sys.path and "PYTHONPATH" not in os.environ:
    sys.path.insert(0, str(ROOT / "src"))
#: the ten bent meshes, copied into the project (tests/data/SOURCES.md); the same files as
#: ../shared/data/meshes/bent
DEFAULT_MESHES = ROOT / "tests" / "data" / "bent"
PICTURE_TIMES = (0.0, 0.25, 0.5, 0.75, 1.0)


def load_meshes(folder: Path, names=None):
    from rotflow.io import read_shape

    files = sorted(folder.glob("*.vtk"))
    if names is not None:
        files = [f for f in files if f.stem in names or f.name in names]
    if len(files) < 2:
        raise SystemExit(f"{folder}: expected at least two .vtk meshes")
    shapes = [read_shape(f) for f in files]
    faces = np.asarray(shapes[0].faces, np.int64)
    for f, s in zip(files, shapes):
        if s.faces is None or not np.array_equal(s.faces, faces):
            raise SystemExit(f"{f.name}: expected the same triangles as {files[0].name}")
    return [f.stem for f in files], [np.asarray(s.points, np.float64) for s in shapes], faces


def make_pairs(n: int, how: str):
    if how == "all":
        return list(itertools.combinations(range(n), 2))
    if how == "first":
        return [(0, j) for j in range(1, n)]
    if how == "consecutive":
        return [(j, j + 1) for j in range(n - 1)]
    raise SystemExit(f"unknown --pairs {how!r}")


def mean_edge(points, faces):
    e = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    e = np.unique(np.sort(e, axis=1), axis=0)
    return float(np.linalg.norm(points[e[:, 0]] - points[e[:, 1]], axis=1).mean())


def jacobian_central(disp, spacing):
    """det(I + d disp / d y) by central differences (numpy.gradient) of a displacement on a grid."""
    jac = np.empty(disp.shape[:3] + (3, 3))
    for c in range(3):
        grads = np.gradient(disp[..., c], *spacing)
        for k in range(3):
            jac[..., c, k] = grads[k]
    jac += np.eye(3)
    return np.linalg.det(jac)


def _stats(x):
    x = np.asarray(x, np.float64)
    return {"mean": float(x.mean()), "max": float(x.max())} if x.size else {"mean": 0.0, "max": 0.0}


def one_pair(p0, p1, faces, args, keep=False):
    from scipy.interpolate import RBFInterpolator
    from scipy.spatial import cKDTree

    from rotflow.collisions import find_collisions
    from rotflow.warp import FieldGrid, Warp, apply_grid, jacobian_determinant, resample, voxel_world
    from rotflow.warp.voxelise import dice, grid_for, voxelise

    out = {}
    t0 = time.perf_counter()
    margin = None
    if args.margin_scale != 1.0:  # a multiple of the default margin (MARGIN_RMS of S0's RMS radius about its centroid)
        from rotflow.warp.field import MARGIN_RMS

        margin = args.margin_scale * MARGIN_RMS * float(np.sqrt(((p0 - p0.mean(axis=0)) ** 2).sum(axis=1).mean()))
    warp = Warp.between(p0, p1, faces=faces, far="still", margin=margin)
    back = warp.grid(-1.0)
    fwd = warp.grid(1.0)
    out["warp_seconds"] = time.perf_counter() - t0

    h = 0.5 * (mean_edge(p0, faces) + mean_edge(p1, faces)) / args.voxels_per_edge
    affine, shape = grid_for(np.concatenate([p0, p1]), h, args.margin_factor * float(warp.margin))
    lab0 = voxelise(p0, faces, affine, shape)
    lab1 = voxelise(p1, faces, affine, shape)
    world = voxel_world(affine, shape)
    flat = world.reshape(-1, 3)
    tree = cKDTree(np.concatenate([p0, p1]))
    near = tree.query(flat, distance_upper_bound=float(warp.margin))[0]
    band = np.isfinite(near)
    close = near[band] <= 2 * args.voxels_per_edge * h  # within two mean edge lengths of a vertex
    out["collision_free"] = bool(find_collisions(warp.flow, faces=faces).collision_free)
    out.update(voxel_size=h, shape=list(shape), voxels=int(np.prod(shape)), band_voxels=int(band.sum()), near_voxels=int(close.sum()),
               margin=float(warp.margin), dice_unwarped=dice(lab0, lab1))

    # rotflow
    t0 = time.perf_counter()
    warped = resample(lab0, affine, back, labels=True)
    jb = jacobian_determinant(back, affine, shape)
    jf = jacobian_determinant(fwd, affine, shape)
    xb = flat[band]
    ic = np.linalg.norm(apply_grid(fwd, apply_grid(back, xb)) - xb, axis=1)  # phi_1(phi_1^-1(x))
    ic2 = np.linalg.norm(apply_grid(back, apply_grid(fwd, xb)) - xb, axis=1)  # phi_1^-1(phi_1(x))
    res_f = np.asarray(warp.residual(1.0))
    res_b = np.linalg.norm(warp.map_points(p1, -1.0) - p0, axis=1)
    folded = flat[(jb <= 0).reshape(-1)]
    fold_d = tree.query(folded)[0] if len(folded) else np.zeros(0)
    fold_in = int(np.count_nonzero(lab0.reshape(-1)[(jb <= 0).reshape(-1)] | lab1.reshape(-1)[(jb <= 0).reshape(-1)]))
    out["rotflow"] = {
        "dice": dice(warped, lab1), "labels": sorted(int(v) for v in np.unique(warped)),
        "folded_backward": int(np.count_nonzero(jb <= 0)), "min_jacobian_backward": float(jb.min()),
        "folded_backward_distance_to_vertices": _stats(fold_d) if len(fold_d) else None,
        "folded_backward_inside_s0_or_s1": fold_in,
        "folded_forward": int(np.count_nonzero(jf <= 0)), "min_jacobian_forward": float(jf.min()),
        "inverse_consistency": _stats(ic), "inverse_consistency_near": _stats(ic[close]),
        "inverse_consistency_other_order": _stats(ic2), "inverse_consistency_other_order_near": _stats(ic2[close]),
        "residual_forward": _stats(res_f), "residual_backward": _stats(res_b),
        "seconds": out.pop("warp_seconds") + time.perf_counter() - t0,
    }

    # thin-plate spline of the same control points (backward S1 -> S0, interpolating)
    t0 = time.perf_counter()
    tps_b = RBFInterpolator(p1, p0 - p1, kernel="thin_plate_spline")
    disp = tps_b(flat).reshape(shape + (3,))
    spacing = np.diag(affine)[:3]
    tps_grid = FieldGrid(affine[:3, 3].copy(), spacing.copy(), disp, np.eye(4))
    warped_tps = resample(lab0, affine, tps_grid, labels=True)
    jt = jacobian_central(disp, spacing)
    tps_f = RBFInterpolator(p0, p1 - p0, kernel="thin_plate_spline")
    yb = xb + disp.reshape(-1, 3)[band]
    ic_t = np.linalg.norm(yb + tps_f(yb) - xb, axis=1)
    zb = xb + tps_f(xb)
    ic_t2 = np.linalg.norm(zb + tps_b(zb) - xb, axis=1)
    res_t = np.linalg.norm(p1 + tps_b(p1) - p0, axis=1)
    out["tps"] = {
        "dice": dice(warped_tps, lab1), "labels": sorted(int(v) for v in np.unique(warped_tps)),
        "folded_backward": int(np.count_nonzero(jt <= 0)), "min_jacobian_backward": float(jt.min()),
        "inverse_consistency": _stats(ic_t), "inverse_consistency_near": _stats(ic_t[close]),
        "inverse_consistency_other_order": _stats(ic_t2), "inverse_consistency_other_order_near": _stats(ic_t2[close]),
        "residual_backward": _stats(res_t),
        "seconds": time.perf_counter() - t0,
    }
    if keep:
        out["_keep"] = dict(warp=warp, affine=affine, shape=shape, lab0=lab0, lab1=lab1, warped=warped, warped_tps=warped_tps)
    return out


ROW = ("| {pair} | {free} | {grid} | {dice_unwarped:.3f} | {rd:.3f} | {td:.3f} | {rfold} ({rj:.2f}) | {tfold} ({tj:.2f}) | "
       "{rin:.2g} / {rinx:.2g} | {tin:.2g} / {tinx:.2g} | {ric:.2g} / {ricx:.2g} | {tic:.2g} / {ticx:.2g} | {rres:.2g} / {rresx:.2g} | {rs:.1f} | {ts:.1f} |")
HEADER = ("| pair | flow collision-free | image grid | Dice before | Dice rotflow | Dice TPS | folded rotflow (min J) | folded TPS (min J) | "
          "inverse consistency near, rotflow mean / max | TPS | inverse consistency band, rotflow mean / max | TPS | "
          "vertex residual rotflow mean / max | rotflow s | TPS s |\n"
          "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")


def worst(m, near=False):
    """The worse of the two orders (phi(phi^-1(x)), phi^-1(phi(x))) of the inverse-consistency error."""
    tail = "_near" if near else ""
    one, two = m["inverse_consistency" + tail], m["inverse_consistency_other_order" + tail]
    return max(one["mean"], two["mean"]), max(one["max"], two["max"])


def row(name, r):
    a, b = r["rotflow"], r["tps"]
    (rin, rinx), (tin, tinx) = worst(a, True), worst(b, True)
    (ric, ricx), (tic, ticx) = worst(a), worst(b)
    return ROW.format(pair=name, free="yes" if r["collision_free"] else "no", grid="x".join(map(str, r["shape"])), dice_unwarped=r["dice_unwarped"], rd=a["dice"], td=b["dice"],
                      rfold=a["folded_backward"], rj=a["min_jacobian_backward"], tfold=b["folded_backward"], tj=b["min_jacobian_backward"],
                      rin=rin, rinx=rinx, tin=tin, tinx=tinx, ric=ric, ricx=ricx, tic=tic, ticx=ticx,
                      rres=a["residual_forward"]["mean"], rresx=a["residual_forward"]["max"], rs=a["seconds"], ts=b["seconds"])


def picture_slices(keep, faces, title, path: Path):
    """S0's labels warped to several t (a slice through the middle of y) with S[t]'s contour."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import pyvista as pv

    from rotflow.warp import resample

    warp, affine, shape, lab0 = keep["warp"], keep["affine"], keep["shape"], keep["lab0"]
    j = shape[1] // 2
    y = affine[1, 1] * j + affine[1, 3]
    lo = affine[:3, 3]
    hi = lo + np.diag(affine)[:3] * (np.asarray(shape) - 1)
    both = np.concatenate([warp.flow.positions(0.0), warp.flow.positions(1.0)])
    pad = 0.1 * (both.max(axis=0) - both.min(axis=0))
    box_lo, box_hi = both.min(axis=0) - pad, both.max(axis=0) + pad
    fig, axes = plt.subplots(1, len(PICTURE_TIMES), figsize=(3.2 * len(PICTURE_TIMES), 3.0), constrained_layout=True)
    for ax, t in zip(axes, PICTURE_TIMES):
        img = lab0 if t == 0 else resample(lab0, affine, warp.grid(-t), labels=True)
        ax.imshow(img[:, j, :].T, origin="lower", cmap="Greys", vmin=0, vmax=2,
                  extent=(lo[0] - affine[0, 0] / 2, hi[0] + affine[0, 0] / 2, lo[2] - affine[2, 2] / 2, hi[2] + affine[2, 2] / 2))
        pts = warp.flow.positions(t)
        cut = pv.PolyData.from_regular_faces(np.asarray(pts, np.float64), faces).slice(normal="y", origin=(0.0, y, 0.0))
        if cut.n_points:
            lines = np.asarray(cut.lines).reshape(-1, 3)[:, 1:]
            for a, b in lines:
                ax.plot(*cut.points[[a, b]][:, [0, 2]].T, color="tab:red", lw=1.2)
        ax.set_xlim(box_lo[0], box_hi[0])
        ax.set_ylim(box_lo[2], box_hi[2])
        ax.set_title(f"t = {t:g}")
        ax.set_xlabel("x")
        ax.set_aspect("equal")
    axes[0].set_ylabel("z")
    fig.suptitle(f"{title}: S0's label image warped to t (grey), S[t]'s contour (red), slice y = {y:.1f}")
    fig.savefig(path, dpi=110)
    plt.close(fig)


def picture_dice(names, results, path: Path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    x = np.arange(len(results))
    fig, ax = plt.subplots(figsize=(max(6.0, 0.28 * len(results) + 2), 3.6), constrained_layout=True)
    ax.bar(x - 0.27, [r["dice_unwarped"] for r in results], 0.27, label="before warping", color="0.7")
    ax.bar(x, [r["rotflow"]["dice"] for r in results], 0.27, label="rotflow.warp", color="tab:blue")
    ax.bar(x + 0.27, [r["tps"]["dice"] for r in results], 0.27, label="thin-plate spline", color="tab:orange")
    ax.axhline(0.9, color="k", lw=0.8, ls="--")
    ax.set_xticks(x, names, rotation=90, fontsize=7)
    ax.set_ylim(min(0.5, min(r["dice_unwarped"] for r in results) - 0.05), 1.0)
    ax.set_ylabel("Dice vs S1's label image")
    ax.legend(loc="lower center", bbox_to_anchor=(0.5, 1.0), ncol=3, fontsize=8, frameon=False)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--meshes", type=Path, default=DEFAULT_MESHES, help="folder of meshes in correspondence (default tests/data/bent)")
    ap.add_argument("--pairs", choices=("all", "first", "consecutive"), default="all", help="which pairs (default all 45)")
    ap.add_argument("--voxels-per-edge", type=float, default=2.0, help="voxels per mean edge length (default 2)")
    ap.add_argument("--margin-scale", type=float, default=1.0, help="the warp's margin in multiples of its default, 0.4 of S0's RMS radius (default 1)")
    ap.add_argument("--margin-factor", type=float, default=2.0, help="image grid margin in warp margins (default 2)")
    ap.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "warp_quality.json", help="the JSON written")
    ap.add_argument("--images", type=Path, default=None, help="folder of the warp-*.png pictures (default docs/images; none in --smoke)")
    ap.add_argument("--no-images", action="store_true", help="no pictures")
    ap.add_argument("--picture-pair", default=None, help="'I,J': the pair of the slice picture (default: rotflow's worst Dice)")
    ap.add_argument("--smoke", action="store_true", help="one pair, 1 voxel per edge, no pictures unless --images")
    args = ap.parse_args(argv)

    names, points, faces = load_meshes(args.meshes)
    pairs = make_pairs(len(names), args.pairs)
    if args.smoke:
        pairs = pairs[:1]
        args.voxels_per_edge = min(args.voxels_per_edge, 1.0)
        args.margin_factor = min(args.margin_factor, 1.0)
    images = None if args.no_images or (args.smoke and args.images is None) else (args.images or ROOT / "docs" / "images")
    if images is not None:
        try:
            import matplotlib  # noqa: F401
        except ImportError:
            print("matplotlib is not installed: no pictures", file=sys.stderr)
            images = None

    load = os.getloadavg()
    results, pair_names = [], []
    want = tuple(int(v) for v in args.picture_pair.split(",")) if args.picture_pair else None
    kept = {}
    print(f"# rotflow.warp vs thin-plate spline: {len(pairs)} pairs of {args.meshes.name}, {args.voxels_per_edge:g} voxels per mean edge, "
          f"load average at start {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}\n")
    print(HEADER)
    for i, j in pairs:
        r = one_pair(points[i], points[j], faces, args, keep=images is not None)
        keep = r.pop("_keep", None)
        name = f"{names[i].split('_')[-1]}-{names[j].split('_')[-1]}"
        r.update(pair=[names[i], names[j]])
        if keep is not None and (want is None or want == (i, j)):
            if want is None:  # keep only the worst so far
                lowest = min(results, key=lambda q: q["rotflow"]["dice"], default=None)
                if lowest is None or r["rotflow"]["dice"] < lowest["rotflow"]["dice"]:
                    kept = {"keep": keep, "name": name}
            else:
                kept = {"keep": keep, "name": name}
        results.append(r)
        pair_names.append(name)
        print(row(name, r), flush=True)

    rd = np.array([r["rotflow"]["dice"] for r in results])
    td = np.array([r["tps"]["dice"] for r in results])
    summary = {
        "pairs": len(results), "pairs_collision_free": int(sum(r["collision_free"] for r in results)),
        "rotflow": {"dice_min": float(rd.min()), "dice_mean": float(rd.mean()), "pairs_below_0.9": int(np.sum(rd < 0.9)),
                    "folded_backward_total": int(sum(r["rotflow"]["folded_backward"] for r in results)),
                    "folded_forward_total": int(sum(r["rotflow"]["folded_forward"] for r in results)),
                    "pairs_folded_collision_free": int(sum(r["rotflow"]["folded_backward"] > 0 and r["collision_free"] for r in results)),
                    "min_jacobian": float(min(r["rotflow"]["min_jacobian_backward"] for r in results)),
                    "inverse_consistency_max": float(max(worst(r["rotflow"])[1] for r in results)),
                    "inverse_consistency_near_max": float(max(worst(r["rotflow"], True)[1] for r in results)),
                    "residual_forward_max": float(max(r["rotflow"]["residual_forward"]["max"] for r in results))},
        "tps": {"dice_min": float(td.min()), "dice_mean": float(td.mean()), "pairs_below_0.9": int(np.sum(td < 0.9)),
                "folded_backward_total": int(sum(r["tps"]["folded_backward"] for r in results)),
                "min_jacobian": float(min(r["tps"]["min_jacobian_backward"] for r in results)),
                "inverse_consistency_max": float(max(worst(r["tps"])[1] for r in results)),
                "inverse_consistency_near_max": float(max(worst(r["tps"], True)[1] for r in results))},
    }
    s, t = summary["rotflow"], summary["tps"]
    print(f"\nDice min / mean: rotflow {s['dice_min']:.3f} / {s['dice_mean']:.3f} ({s['pairs_below_0.9']} pairs below 0.9), "
          f"TPS {t['dice_min']:.3f} / {t['dice_mean']:.3f} ({t['pairs_below_0.9']} below 0.9)")
    print(f"folded voxels (backward map): rotflow {s['folded_backward_total']} (forward {s['folded_forward_total']}), "
          f"TPS {t['folded_backward_total']}; rotflow pairs with folds among the {summary['pairs_collision_free']} collision-free flows: "
          f"{s['pairs_folded_collision_free']}; min Jacobian rotflow {s['min_jacobian']:.3f}, TPS {t['min_jacobian']:.3f}")
    print(f"inverse consistency max (worse order) near / band: rotflow {s['inverse_consistency_near_max']:.3g} / {s['inverse_consistency_max']:.3g}, "
          f"TPS (forward and backward fits) {t['inverse_consistency_near_max']:.3g} / {t['inverse_consistency_max']:.3g}; "
          f"rotflow vertex residual max {s['residual_forward_max']:.3g} (mesh units)")

    doc = {"what": "rotflow.warp vs thin-plate spline on the bent meshes (benchmarks/warp_quality.py)",
           "command": "python benchmarks/warp_quality.py " + " ".join(argv if argv is not None else sys.argv[1:]),
           "settings": {"meshes": args.meshes.name, "pairs": args.pairs, "voxels_per_edge": args.voxels_per_edge,
                        "margin_factor": args.margin_factor, "margin_scale": args.margin_scale, "far": "still", "smoke": args.smoke},
           "machine": {"python": platform.python_version(), "cpus": os.cpu_count(), "load_average_at_start": list(load)},
           "summary": summary, "results": results}
    args.out.parent.mkdir(parents=True, exist_ok=True)
    tmp = args.out.with_name(args.out.name + ".part")
    tmp.write_text(json.dumps(doc, indent=1) + "\n")
    tmp.replace(args.out)
    print(f"\nwrote {args.out}")

    if images is not None:
        images.mkdir(parents=True, exist_ok=True)
        picture_dice(pair_names, results, images / "warp-dice.png")
        print(f"wrote {images / 'warp-dice.png'}")
        if kept:
            picture_slices(kept["keep"], faces, kept["name"], images / "warp-slices.png")
            print(f"wrote {images / 'warp-slices.png'} ({kept['name']})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
