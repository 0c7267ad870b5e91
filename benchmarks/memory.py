"""Peak memory and throughput of streamed outputs: 10^6 vertices x 100 frames to .pvd and .npz.

    python benchmarks/memory.py                 # n = 1e6, 100 frames, both forms, prints a table
    python benchmarks/memory.py --n 20000 --frames 10

Each measurement runs in a child process and reads the OS's own accounting of its peak resident
memory (``getrusage(RUSAGE_CHILDREN).ru_maxrss``, what ``/usr/bin/time -v`` reports). The budget it
is compared with: 3 x (the two input meshes + one output frame + the flow's precompute). Throughput
is in frames per second beside the floor's: the same writer writing straight-line frames.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time

import numpy as np


def sheet(n: int):
    """A bent height-field sheet with about n vertices (a side x side grid), and a moved copy."""
    from rotflow import shapes
    from rotflow.so3 import matrix_from_axis_angle

    side = int(round(np.sqrt(n)))
    u, v = np.meshgrid(np.linspace(-1, 1, side), np.linspace(-1, 1, side))
    p0 = np.c_[u.ravel() * 3, v.ravel() * 2, 0.3 * np.sin(2 * u.ravel()) * np.cos(v.ravel())]
    idx = np.arange(side * side).reshape(side, side)
    a, b, c, d = idx[:-1, :-1].ravel(), idx[:-1, 1:].ravel(), idx[1:, 1:].ravel(), idx[1:, :-1].ravel()
    faces = np.concatenate([np.c_[a, b, c], np.c_[a, c, d]])
    p1 = shapes.bend(p0, 0.4, axis=0, up=2) @ matrix_from_axis_angle([0, 0, 1], 1.0).T + [1.0, 2.0, 0.5]
    return p0, p1, faces


def child(args) -> None:
    from rotflow import StraightFlow, flow_between
    from rotflow.io import Shape
    from rotflow.io.series import write_npz_series, write_pvd

    p0, p1, faces = sheet(args.n)
    times = np.linspace(0.0, 1.0, args.frames)
    if args.method == "straight":
        eye = np.broadcast_to(np.eye(3), (len(p0), 3, 3))
        flow = StraightFlow(p0, eye, p1, eye)
    else:
        flow = flow_between(p0, p1, faces=faces)
    inputs = p0.nbytes + p1.nbytes + 2 * faces.nbytes
    pre = sum(v.nbytes for v in vars(flow).values() if isinstance(v, np.ndarray))
    frame = p0.nbytes + (9 * 8 * len(p0) if args.form == "npz" else 0)
    shape = Shape(p0, faces)
    out = os.path.join(args.dir, f"out-{args.method}.{args.form}")
    t0 = time.perf_counter()
    if args.form == "pvd":
        write_pvd(out, shape, flow, times)
    else:
        write_npz_series(out, shape, flow, times)
    el = time.perf_counter() - t0
    print(json.dumps({"inputs": inputs, "precompute": pre, "frame": frame, "seconds": el}))


def measure(form, method, n, frames, work):
    cmd = [sys.executable, __file__, "--child", "--form", form, "--method", method, "--n", str(n), "--frames", str(frames), "--dir", work]
    timer = "/usr/bin/time"
    if os.path.exists(timer):
        proc = subprocess.run([timer, "-v"] + cmd, capture_output=True, text=True, check=True)
        kib = next(int(line.split(":")[1]) for line in proc.stderr.splitlines() if "Maximum resident set size" in line)
    else:  # the same accounting through getrusage (a maximum over all children so far)
        proc = subprocess.run(cmd, capture_output=True, text=True, check=True)
        kib = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    info = json.loads(proc.stdout.strip().splitlines()[-1])
    info["peak"] = kib * 1024
    return info


def measure_imports() -> int:
    code = "import numpy, scipy, pyvista, rotflow, rotflow.io.series, rotflow.interpolate"
    timer = "/usr/bin/time"
    if not os.path.exists(timer):
        return 0
    proc = subprocess.run([timer, "-v", sys.executable, "-c", code], capture_output=True, text=True, check=True)
    return 1024 * next(int(line.split(":")[1]) for line in proc.stderr.splitlines() if "Maximum resident set size" in line)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=1_000_000)
    ap.add_argument("--frames", type=int, default=100)
    ap.add_argument("--child", action="store_true")
    ap.add_argument("--form", default="pvd")
    ap.add_argument("--method", default="rotational")
    ap.add_argument("--dir", default=None)
    args = ap.parse_args(argv)
    if args.child:
        child(args)
        return 0
    rows = []
    with tempfile.TemporaryDirectory(dir=args.dir) as work:
        for form in ("pvd", "npz"):
            for method in ("straight", "rotational"):
                info = measure(form, method, args.n, args.frames, work)
                for f in os.listdir(work):
                    p = os.path.join(work, f)
                    if os.path.isfile(p):
                        os.remove(p)
                    else:
                        import shutil

                        shutil.rmtree(p)
                rows.append((form, method, info))
    mb = 1024 * 1024
    print(f"n = {args.n}, {args.frames} frames")
    base = measure_imports()
    print(f"(the interpreter with numpy, scipy and pyvista imported holds {base / mb:.0f} MB before any data)")
    print("| output | method | peak RSS (MB) | peak minus imports (MB) | budget 3 x (inputs + frame + precompute) (MB) | frames/s |")
    print("| --- | --- | --- | --- | --- | --- |")
    for form, method, i in rows:
        budget = 3 * (i["inputs"] + i["frame"] + i["precompute"])
        print(f"| .{form} | {method} | {i['peak'] / mb:.0f} | {(i['peak'] - base) / mb:.0f} | {budget / mb:.0f} | {args.frames / i['seconds']:.1f} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
