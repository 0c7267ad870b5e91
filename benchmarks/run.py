"""rotflow benchmarks: medians and ratios to the straight-line floor, measured side by side.

    python benchmarks/run.py                      # n = 1e3 ... 1e6, writes docs/performance.md
    python benchmarks/run.py --smoke              # tiny sizes, checks that everything runs (CI)
    python benchmarks/run.py --sizes 100000 --out -

The floor is straight-line interpolation in numpy, ``x0 + t * dx`` per frame (dx precomputed): a
flow cannot be cheaper than writing its output. Every other time is reported as a multiple of the
floor measured in the same run, for the same n, because these machines are shared and noisy.
Peers: the same screw motion through scipy's ``RigidTransform`` (exponential coordinates times t,
batched) and through pytransform3d's batch dual-quaternion ScLERP.
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time

import numpy as np


def median_time(fn, repeat: int, min_time: float = 0.05) -> float:
    fn()  # warm up (and compile)
    times = []
    for _ in range(repeat):
        k, t0 = 0, time.perf_counter()
        while True:
            fn()
            k += 1
            el = time.perf_counter() - t0
            if el >= min_time or k >= 1000:
                break
        times.append(el / k)
    return float(np.median(times))


def data(n, d, seed=0):
    from scipy.spatial.transform import Rotation

    from rotflow import so2

    rng = np.random.default_rng(seed)
    x0, x1 = rng.normal(size=(n, d)), rng.normal(size=(n, d))
    if d == 3:
        e0, e1 = Rotation.random(n, rng=rng).as_matrix(), Rotation.random(n, rng=rng).as_matrix()
    else:
        e0, e1 = so2.matrix_from_angle(rng.uniform(-3, 3, n)), so2.matrix_from_angle(rng.uniform(-3, 3, n))
    return x0, e0, x1, e1


def mesh_of_size(n):
    from rotflow import shapes

    k = int(np.clip(round(np.log(max(n - 2, 10) / 10) / np.log(4)), 1, 8))
    p, f = shapes.ellipsoid((2.0, 1.0, 0.6), k)
    return p, f


def bench(n, frames, repeat):
    from scipy.spatial.transform import RigidTransform, Rotation

    import rotflow
    from rotflow import _kernels as kernels
    from rotflow.frames import mesh_frames, neighbourhood_rotations
    from rotflow.neighbours import mesh_edges

    rows = {}
    times = np.linspace(0.0, 1.0, frames + 2)[1:-1]  # interior times: no endpoint shortcut
    for d in (3, 2):
        x0, e0, x1, e1 = data(n, d)
        dx = x1 - x0
        floor = median_time(lambda: x0 + 0.37 * dx, repeat)
        flow = rotflow.RotationalFlow(x0, e0, x1, e1)
        rows[f"floor {d}D (ms per frame)"] = floor * 1e3
        rows[f"{d}D sequence of {frames} frames, per frame"] = median_time(lambda: flow.positions(times), repeat) / frames / floor
        buf = np.empty((frames, n, d))
        rows[f"{d}D sequence into a reused buffer, per frame"] = median_time(lambda: flow.positions(times, out=buf), repeat) / frames / floor
        rows[f"{d}D one arbitrary t"] = median_time(lambda: flow.positions(0.37), repeat) / floor
        rows[f"{d}D constructor (precompute)"] = median_time(lambda: rotflow.RotationalFlow(x0, e0, x1, e1), max(3, repeat // 2)) / floor
        rows[f"{d}D float32 sequence, per frame"] = median_time(lambda: flow.positions(times, dtype=np.float32), repeat) / frames / floor
        if d == 3:
            floor3 = floor
            # peers: the same screw motion per vertex
            t0 = RigidTransform.from_components(x0, Rotation.from_matrix(e0))
            t1 = RigidTransform.from_components(x1, Rotation.from_matrix(e1))
            xi = (t1 * t0.inv()).as_exp_coords()
            scipy_t = median_time(lambda: (RigidTransform.from_exp_coords(0.37 * xi) * t0).translation, max(3, repeat // 2))
            ours = flow.positions(0.37)
            ref = (RigidTransform.from_exp_coords(0.37 * xi) * t0).translation
            keep = flow.angles < np.pi - 1e-3
            rows["scipy RigidTransform, one t"] = scipy_t / floor
            rows["scipy RigidTransform / rotflow (one t)"] = scipy_t / median_time(lambda: flow.positions(0.37), repeat)
            rows["max abs difference rotflow vs scipy (positions)"] = float(np.abs(ours[keep] - ref[keep]).max())
            try:
                import pytransform3d.trajectories as ptr

                from scipy.spatial.transform import Rotation as R

                def dq(x, e):
                    q = R.from_matrix(e).as_quat(scalar_first=True)
                    return ptr.dual_quaternions_from_pqs(np.c_[x, q])

                s, e = dq(x0, e0), dq(x1, e1)
                tt = np.full(n, 0.37)
                pt = median_time(lambda: ptr.pqs_from_dual_quaternions(ptr.dual_quaternions_sclerp(s, e, tt))[:, :3], max(3, repeat // 2))
                rows["pytransform3d ScLERP, one t"] = pt / floor
                got = ptr.pqs_from_dual_quaternions(ptr.dual_quaternions_sclerp(s, e, tt))[:, :3]
                rows["max abs difference rotflow vs pytransform3d (positions)"] = float(np.abs(ours[keep] - got[keep]).max())
            except ImportError:
                rows["pytransform3d ScLERP, one t"] = float("nan")
    p, f = mesh_of_size(n)
    m = len(p)
    q = shapes_bent(p)
    edges = mesh_edges(f, m)
    mfloor = median_time(lambda: p + 0.37 * (q - p), repeat)
    rows["mesh for frames: vertices (an icosphere near n)"] = f"{m}"
    rows["mesh frames (normals) of both meshes"] = median_time(lambda: (mesh_frames(p, f), mesh_frames(q, f)), max(3, repeat // 2)) / mfloor
    rows["neighbourhood rotations (one-ring Kabsch, Horn's quaternion)"] = median_time(lambda: neighbourhood_rotations(p, q, edges), max(3, repeat // 2)) / mfloor
    # the whole call from two meshes to a flow: edges, neighbourhood rotations, rigid prealignment,
    # consistent turning, the constructor (default options)
    rows["flow_between on the mesh (frames derived, default options)"] = median_time(lambda: rotflow.flow_between(p, q, faces=f), max(3, repeat // 2)) / mfloor
    rows["mesh edges (once per mesh structure)"] = median_time(lambda: mesh_edges(f, m), max(3, repeat // 2)) / mfloor
    rows["kernels"] = "numba" if kernels.available() else "numpy"
    return rows, floor3


def shapes_bent(p):
    from rotflow import shapes

    return shapes.bend(p, 0.3, axis=0, up=2) + [1.0, 0.0, 0.0]


def machine() -> str:
    import numpy
    import scipy

    try:
        import numba

        nb = numba.__version__
    except ImportError:
        nb = "not installed"
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    return (f"{cpu}, {os.cpu_count()} cores; Python {platform.python_version()}, numpy {numpy.__version__}, "
            f"scipy {scipy.__version__}, numba {nb}")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="1000,10000,100000,1000000")
    ap.add_argument("--frames", type=int, default=20)
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--out", default=os.path.join(os.path.dirname(__file__), "..", "docs", "performance.md"),
                    help="Markdown file whose table section (between the table markers) is replaced, or - for stdout only")
    ap.add_argument("--smoke", action="store_true", help="tiny sizes, one repeat: only check that it runs")
    args = ap.parse_args(argv)
    sizes = [int(float(s)) for s in args.sizes.split(",")]
    if args.smoke:
        sizes, args.frames, args.repeat = [200], 10, 1
    results = {}
    for n in sizes:
        print(f"n = {n} ...", file=sys.stderr)
        results[n], _ = bench(n, args.frames, args.repeat)
    keys = list(next(iter(results.values())))
    head = "| quantity (x floor unless stated) | " + " | ".join(f"n = {n:.0e}".replace("+0", "") for n in sizes) + " |"
    lines = [f"Machine: {machine()}", "", head, "|" + " --- |" * (len(sizes) + 1)]
    for k in keys:
        cells = []
        for n in sizes:
            v = results[n][k]
            cells.append(v if isinstance(v, str) else (f"{v:.2e}" if "difference" in k else f"{v:.3g}" if "ms per" in k else f"{v:.2f}"))
        lines.append(f"| {k} | " + " | ".join(cells) + " |")
    text = "\n".join(lines) + "\n"
    print(text)
    if args.out != "-" and not args.smoke:
        write_table(args.out, text)
    return 0


def write_table(path: str, text: str) -> None:
    """Put ``text`` between the table markers of ``path`` (a new file holds just the table)."""
    begin, end = "<!-- table: written by benchmarks/run.py -->\n", "<!-- /table -->\n"
    old = open(path).read() if os.path.exists(path) else begin + end
    if begin not in old or end not in old:
        old = old + "\n" + begin + end
    head, rest = old.split(begin, 1)
    _, tail = rest.split(end, 1)
    with open(path, "w") as fh:
        fh.write(head + begin + text + end + tail)


if __name__ == "__main__":
    raise SystemExit(main())
