"""Speed of the dense warp (rotflow.warp) on a 256^3 scan with a 10^4-vertex shape, beside map_coordinates and thin-plate splines.

    python benchmarks/warp_speed.py                    # 256^3, icosphere(5) (10242 vertices), 3 runs
    python benchmarks/warp_speed.py --size 192 --subdivisions 4 --runs 5 --frames 4
    python benchmarks/warp_speed.py --smoke --out s.json   # 40^3, 642 vertices (a check that it runs)

A measurement, not a test. The volume is nibabel's ``anatomical.nii`` (tests/data/images, 33 x 41 x 25
voxels of 2 mm, x flipped) resampled to ``--size``^3 by ``scipy.ndimage.zoom(order=1)`` as float32,
its affine scaled so that the first and last voxel centres stay where they were (``--synthetic``: a
smooth synthetic image on the same grid instead). The shape is ``rotflow.shapes.icosphere(
--subdivisions)`` stretched to an ellipsoid of 0.3 x 0.18 x 0.15 times the field of view, bent
along x (S0), and bent the other way, twisted about x and moved a little (S1), centred in the scan.

1. **Build** (end to end, counted in image voxels): ``Warp.between(S0, S1, faces=F)`` + the first
   backward grid (``next(warp.inverse_grids(times))``, t = 1 / frames) + ``resample`` of the whole
   volume (order 1) through it. Voxels/s = image voxels / that wall time (target >= 1e6).
2. **Each further frame** (times 2/frames .. 1): the next grid from ``inverse_grids`` + ``resample``
   of the whole volume, each beside ``scipy.ndimage.map_coordinates(volume, coords, order=1)`` of the
   same volume (coords: the voxel indices of the last backward map, computed once, not timed),
   interleaved; the ratio frame / map_coordinates per frame, median over frames and runs (target <= 3).
3. **Thin-plate splines on a subset**: ``scipy.interpolate.RBFInterpolator(kernel="thin_plate_spline")``
   of ``--tps-points`` control points (a subset of the vertices, S1 -> S0) evaluated at
   ``--tps-voxels`` voxel centres; VTK's ``vtkThinPlateSplineTransform`` (basis R, ``--vtk-points``
   landmarks, in voxel-index space) driving ``vtkImageReslice`` (linear) over a slab of the volume.
   Fit and evaluation timed apart; voxels/s of the evaluation.

Wall times by ``time.perf_counter``, process CPU time beside (all threads), the machine's load average
at the start and the end; medians of ``--runs``. The first build of a process includes numba's
compilation or cache load: one unmeasured warm-up build on a small volume runs first.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT / "src") not in sys.path and "PYTHONPATH" not in os.environ:
    sys.path.insert(0, str(ROOT / "src"))

import numpy as np  # noqa: E402

DEFAULT_IMAGE = ROOT / "tests" / "data" / "images" / "anatomical.nii"


def scan(path: Path, size: int, synthetic: bool):
    """The volume (float32, size^3) and its voxel -> world affine."""
    import nibabel as nib
    from scipy import ndimage

    img = nib.load(str(path))
    old = np.asarray(img.shape[:3])
    scale = (old - 1) / (size - 1.0)
    affine = img.affine @ np.diag(list(scale) + [1.0])
    if synthetic:
        g = np.linspace(-1.0, 1.0, size, dtype=np.float32)
        x, y, z = np.meshgrid(g, g, g, indexing="ij", sparse=True)
        vol = (np.sin(6 * x) * np.cos(5 * y) + np.sin(4 * z + 3 * x) + 1000.0 * (x * x + y * y + z * z < 0.6)).astype(np.float32)
    else:
        data = np.asarray(img.dataobj, dtype=np.float32)
        vol = ndimage.zoom(data, size / old, order=1, grid_mode=False)  # corner centres kept: scale (old - 1) / (size - 1)
        assert vol.shape == (size,) * 3, vol.shape
    return np.ascontiguousarray(vol), affine


def shapes_in(affine, size: int, subdivisions: int):
    """S0, S1 (10 * 4**k + 2 vertices) and the faces, inside the scan's field of view."""
    from scipy.spatial.transform import Rotation

    from rotflow import shapes

    corners = np.array([[0, 0, 0], [size - 1] * 3], float) @ affine[:3, :3].T + affine[:3, 3]
    fov = np.abs(corners[1] - corners[0])
    centre = corners.mean(axis=0)
    p, f = shapes.icosphere(subdivisions)
    p = p * (fov * [0.3, 0.18, 0.15])
    length = 2 * 0.3 * fov[0]
    s0 = shapes.bend(p, 1.0 / length, axis=0, up=2)
    s1 = shapes.bend(p, -1.2 / length, axis=0, up=2)
    twist = 0.6 * s1[:, 0] / length
    c, s = np.cos(twist), np.sin(twist)
    s1 = np.stack([s1[:, 0], c * s1[:, 1] - s * s1[:, 2], s * s1[:, 1] + c * s1[:, 2]], axis=1)
    s1 = s1 @ Rotation.from_rotvec([0.0, 0.0, 0.15]).as_matrix().T + 0.03 * fov
    return s0 + centre, s1 + centre, f


def timed(fn):
    c0, t0 = time.process_time(), time.perf_counter()
    out = fn()
    return out, time.perf_counter() - t0, time.process_time() - c0


def rotflow_run(vol, affine, s0, s1, faces, frames: int, coords, out_buf):
    """One build + the further frames, each frame beside map_coordinates; returns the timings."""
    from scipy import ndimage

    from rotflow.warp import Warp, resample

    times = [(k + 1) / frames for k in range(frames)]
    rec = {}
    c0, t0 = time.process_time(), time.perf_counter()
    warp = Warp.between(s0, s1, faces=faces, far="still")
    rec["between_s"] = time.perf_counter() - t0
    grids = warp.inverse_grids(times)
    t1 = time.perf_counter()
    _, g = next(grids)
    rec["first_grid_s"] = time.perf_counter() - t1
    t2 = time.perf_counter()
    resample(vol, affine, g, order=1, out=out_buf)
    rec["first_resample_s"] = time.perf_counter() - t2
    rec["build_s"] = time.perf_counter() - t0
    rec["build_cpu_s"] = time.process_time() - c0
    rec["field_nodes"] = list(g.shape)
    rec["field_spacing"] = [float(v) for v in g.spacing]
    frame_s, grid_s, mc_s, frame_cpu, mc_cpu = [], [], [], [], []
    for _ in times[1:]:
        c0, t0 = time.process_time(), time.perf_counter()
        _, g = next(grids)
        tg = time.perf_counter()
        resample(vol, affine, g, order=1, out=out_buf)
        frame_s.append(time.perf_counter() - t0)
        grid_s.append(tg - t0)
        frame_cpu.append(time.process_time() - c0)
        _, dt, dc = timed(lambda: ndimage.map_coordinates(vol, coords, order=1, output=out_buf))
        mc_s.append(dt)
        mc_cpu.append(dc)
    rec.update(frame_s=frame_s, frame_grid_s=grid_s, frame_cpu_s=frame_cpu, map_coordinates_s=mc_s, map_coordinates_cpu_s=mc_cpu,
               ratios=[a / b for a, b in zip(frame_s, mc_s)])
    rec["residual_max"] = float(np.max(warp.residual(1.0)))
    return rec, warp


def tps_scipy(s0, s1, affine, shape, n_points: int, n_voxels: int, rng):
    from scipy.interpolate import RBFInterpolator

    pick = rng.choice(len(s0), size=min(n_points, len(s0)), replace=False)
    (tps, fit_s, _) = timed(lambda: RBFInterpolator(s1[pick], s0[pick] - s1[pick], kernel="thin_plate_spline"))
    ijk = np.column_stack([rng.integers(0, n, n_voxels) for n in shape]).astype(np.float64)
    world = ijk @ affine[:3, :3].T + affine[:3, 3]
    _, ev_s, ev_cpu = timed(lambda: tps(world))
    return {"control_points": int(len(pick)), "voxels": int(n_voxels), "fit_s": fit_s, "eval_s": ev_s, "eval_cpu_s": ev_cpu,
            "voxels_per_second": n_voxels / ev_s}


def tps_vtk(vol, s0, s1, affine, n_points: int, slab: int, rng):
    from vtkmodules.util.numpy_support import numpy_to_vtk
    from vtkmodules.vtkCommonCore import vtkPoints
    from vtkmodules.vtkCommonDataModel import vtkImageData
    from vtkmodules.vtkCommonTransforms import vtkThinPlateSplineTransform
    from vtkmodules.vtkImagingCore import vtkImageReslice

    inv = np.linalg.inv(affine)
    pick = rng.choice(len(s0), size=min(n_points, len(s0)), replace=False)

    def points(p):
        out = vtkPoints()
        out.SetData(numpy_to_vtk(np.ascontiguousarray(p @ inv[:3, :3].T + inv[:3, 3]), deep=True))
        return out

    tps = vtkThinPlateSplineTransform()
    tps.SetSourceLandmarks(points(s1[pick]))  # output (t = 1) voxel -> input (S0) voxel: the backward map
    tps.SetTargetLandmarks(points(s0[pick]))
    tps.SetBasisToR()
    _, fit_s, _ = timed(lambda: (tps.Update(), tps.TransformPoint(0.0, 0.0, 0.0)))
    image = vtkImageData()
    image.SetDimensions(*vol.shape)
    image.GetPointData().SetScalars(numpy_to_vtk(vol.ravel(order="F"), deep=True))
    reslice = vtkImageReslice()
    reslice.SetInputData(image)
    reslice.SetResliceTransform(tps)
    reslice.SetInterpolationModeToLinear()
    z0 = vol.shape[2] // 2
    reslice.SetOutputExtent(0, vol.shape[0] - 1, 0, vol.shape[1] - 1, z0, z0 + slab - 1)
    reslice.SetOutputOrigin(0.0, 0.0, 0.0)
    reslice.SetOutputSpacing(1.0, 1.0, 1.0)
    _, ev_s, ev_cpu = timed(reslice.Update)
    n = vol.shape[0] * vol.shape[1] * slab
    return {"control_points": int(len(pick)), "voxels": int(n), "fit_s": fit_s, "eval_s": ev_s, "eval_cpu_s": ev_cpu,
            "voxels_per_second": n / ev_s, "threads": "vtkImageReslice's default (SMP)"}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--image", type=Path, default=DEFAULT_IMAGE, help="the scan resampled to --size^3 (default tests/data/images/anatomical.nii)")
    ap.add_argument("--synthetic", action="store_true", help="a synthetic image on the scan's grid instead of its data")
    ap.add_argument("--size", type=int, default=256, help="voxels along each axis (default 256)")
    ap.add_argument("--subdivisions", type=int, default=5, help="icosphere subdivisions of the shape (default 5: 10242 vertices)")
    ap.add_argument("--frames", type=int, default=4, help="times 1/frames .. 1 (default 4: one build + 3 further frames)")
    ap.add_argument("--runs", type=int, default=3, help="repeats of build + frames (default 3)")
    ap.add_argument("--tps-points", type=int, default=2000, help="scipy TPS control points (default 2000)")
    ap.add_argument("--tps-voxels", type=int, default=20000, help="voxels the scipy TPS is evaluated at (default 20000)")
    ap.add_argument("--vtk-points", type=int, default=500, help="VTK TPS landmarks (default 500)")
    ap.add_argument("--vtk-slab", type=int, default=4, help="z slices VTK's reslice fills (default 4)")
    ap.add_argument("--no-tps", action="store_true", help="skip the thin-plate splines")
    ap.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "warp_speed.json", help="the JSON written")
    ap.add_argument("--smoke", action="store_true", help="40^3, 642 vertices, one run, tiny TPS subsets")
    args = ap.parse_args(argv)
    if args.smoke:
        args.size, args.subdivisions, args.runs, args.frames = 40, 3, 1, 3
        args.tps_points, args.tps_voxels, args.vtk_points, args.vtk_slab = 100, 2000, 50, 1

    from scipy import ndimage

    from rotflow.warp import apply_grid, voxel_world

    load0 = os.getloadavg()
    vol, affine = scan(args.image, args.size, args.synthetic)
    s0, s1, faces = shapes_in(affine, args.size, args.subdivisions)
    n_vox = vol.size
    print(f"# rotflow.warp speed: {'synthetic' if args.synthetic else args.image.name} resampled to {vol.shape}, {len(s0)} vertices, "
          f"{args.frames} frames x {args.runs} runs; load average at start {load0[0]:.2f} {load0[1]:.2f} {load0[2]:.2f}")

    # warm-up (numba compilation / cache load), not measured
    small = np.ascontiguousarray(vol[::8, ::8, ::8])
    a_small = affine @ np.diag([8.0, 8.0, 8.0, 1.0])
    rotflow_run(small, a_small, s0, s1, faces, 2, np.indices(small.shape, dtype=np.float64), np.empty_like(small))

    # map_coordinates' coordinates: the voxel indices of a backward map of this shape pair (not timed)
    from rotflow.warp import Warp

    g = Warp.between(s0, s1, faces=faces, far="still").grid(-1.0)
    inv = np.linalg.inv(affine)
    coords = np.empty((3,) + vol.shape, np.float64)
    world = voxel_world(affine, vol.shape)
    for k in range(vol.shape[2]):  # slab by slab: bounded memory
        y = apply_grid(g, world[:, :, k].reshape(-1, 3))
        coords[:, :, :, k] = (y @ inv[:3, :3].T + inv[:3, 3]).T.reshape(3, vol.shape[0], vol.shape[1])
    del world, g
    out_buf = np.empty_like(vol)

    runs = []
    for r in range(args.runs):
        rec, warp = rotflow_run(vol, affine, s0, s1, faces, args.frames, coords, out_buf)
        runs.append(rec)
        print(f"run {r + 1}: build {rec['build_s']:.2f} s (between {rec['between_s']:.2f}, first grid {rec['first_grid_s']:.2f}, "
              f"resample {rec['first_resample_s']:.2f}), frames {' '.join(f'{v:.2f}' for v in rec['frame_s'])} s, "
              f"map_coordinates {' '.join(f'{v:.2f}' for v in rec['map_coordinates_s'])} s", flush=True)
    build = statistics.median(r["build_s"] for r in runs)
    frame = statistics.median(v for r in runs for v in r["frame_s"]) if args.frames > 1 else float("nan")
    mc = statistics.median(v for r in runs for v in r["map_coordinates_s"]) if args.frames > 1 else float("nan")
    ratio = statistics.median(v for r in runs for v in r["ratios"]) if args.frames > 1 else float("nan")
    doc = {
        "what": "rotflow.warp speed (benchmarks/warp_speed.py)",
        "command": "python benchmarks/warp_speed.py " + " ".join(argv if argv is not None else sys.argv[1:]),
        "settings": {"size": args.size, "subdivisions": args.subdivisions, "frames": args.frames, "runs": args.runs,
                     "synthetic": args.synthetic, "smoke": args.smoke},
        "machine": {"python": platform.python_version(), "cpus": os.cpu_count(), "kernels": os.environ.get("ROTFLOW_KERNELS", "default"),
                    "load_average_at_start": list(load0)},
        "volume": {"shape": list(vol.shape), "voxels": int(n_vox), "dtype": str(vol.dtype), "affine": affine.tolist()},
        "vertices": int(len(s0)),
        "build": {"median_s": build, "voxels_per_second": n_vox / build, "runs": runs},
        "frames": {"median_s": frame, "map_coordinates_median_s": mc, "ratio_median": ratio,
                   "voxels_per_second": n_vox / frame, "map_coordinates_voxels_per_second": n_vox / mc},
        "field_nodes": runs[0]["field_nodes"], "residual_max": runs[0]["residual_max"],
    }

    rows = [("rotflow build (Warp.between + first grid + resample)", f"{len(s0)}", f"{n_vox}", build, n_vox / build),
            ("rotflow each further frame (grid + resample)", f"{len(s0)}", f"{n_vox}", frame, n_vox / frame),
            ("scipy.ndimage.map_coordinates(order=1)", "-", f"{n_vox}", mc, n_vox / mc)]
    if not args.no_tps:
        rng = np.random.default_rng(0)
        doc["tps_scipy"] = tps_scipy(s0, s1, affine, vol.shape, args.tps_points, args.tps_voxels, rng)
        doc["tps_vtk"] = tps_vtk(vol, s0, s1, affine, args.vtk_points, args.vtk_slab, rng)
        for name, d in (("scipy RBFInterpolator thin-plate spline (evaluation)", doc["tps_scipy"]),
                        ("VTK vtkThinPlateSplineTransform + vtkImageReslice", doc["tps_vtk"])):
            rows.append((name + f" (fit {d['fit_s']:.2f} s)", str(d["control_points"]), str(d["voxels"]), d["eval_s"], d["voxels_per_second"]))
    load1 = os.getloadavg()
    doc["machine"]["load_average_at_end"] = list(load1)

    print(f"\nfield grid {doc['field_nodes']} nodes; vertex residual max {doc['residual_max']:.3g} (world units)\n")
    print("| what | control points | voxels | seconds (median) | voxels/s |\n| --- | --- | --- | --- | --- |")
    for name, cp, nv, s, vps in rows:
        print(f"| {name} | {cp} | {nv} | {s:.3f} | {vps:.3g} |")
    print(f"\neach further frame / map_coordinates (interleaved, median of {sum(len(r['ratios']) for r in runs)}): {ratio:.2f}x; "
          f"build {n_vox / build:.3g} voxels/s; load average at end {load1[0]:.2f} {load1[1]:.2f} {load1[2]:.2f}")

    args.out.parent.mkdir(parents=True, exist_ok=True)
    tmp = args.out.with_name(args.out.name + ".part")
    tmp.write_text(json.dumps(doc, indent=1) + "\n")
    tmp.replace(args.out)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
