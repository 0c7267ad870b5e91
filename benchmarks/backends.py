"""Where numba pays: a flow's kernels on numba against numpy, by size, side by side in one run.

    python benchmarks/backends.py            # icospheres of 42 to 40,962 vertices, 21 positions each
    python benchmarks/backends.py --smoke    # two sizes, one repeat: only check that it runs

A third table replays every kernel call of ``rotflow check`` and ``compare`` on the real caudate pair
(1,002 vertices, where the default backend chooses numpy for every one) on both implementations in one
process: the numpy / numba ratio of each kernel's total time, numba warm (its first call excluded), the
best of five passes over the recorded calls, the two implementations in turn.

A second table does the same for the collision detector (``find_collisions`` of a rotational flow
between an icosphere and a stretched, turned copy of itself), forced onto each backend
(``ROTFLOW_KERNELS=numba|numpy``); its first call is timed apart from the warm ones (the best of
two). ``BOX_WEIGHT`` and ``PAIR_WEIGHT`` in ``rotflow/_kernels/collide.py`` are set from it.

Each backend runs in a fresh interpreter (``ROTFLOW_KERNELS`` is read at import), in turn. The
first call is timed from the interpreter's start (imports, numba's import and its cached kernels
loaded); then ``flow_between`` plus 21 evenly spaced positions on each size, the best of three.
The one-time cost of numba is earned back where numpy's extra time per call exceeds it:
``backend.NUMBA_FROM`` (docs/performance.md) is set from this table.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

CHILD = r"""
import json, sys, time
start = time.perf_counter()
import numpy as np
from rotflow import flow_between, shapes
levels, repeats = json.loads(sys.argv[1]), int(sys.argv[2])
p, f = shapes.icosphere(1)
flow_between(p, 1.1 * p, faces=f).positions(np.linspace(0, 1, 3))
out = {"first": time.perf_counter() - start}
for level in levels:
    p, f = shapes.icosphere(level)
    q = p * [1.2, 0.9, 1.0] + [0.0, 0.3, 0.0]
    best = float("inf")
    for _ in range(repeats):
        s = time.perf_counter()
        flow_between(p, q, faces=f).positions(np.linspace(0, 1, 21))
        best = min(best, time.perf_counter() - s)
    out[len(p)] = best
print(json.dumps(out))
"""


DETECT = r"""
import json, sys, time
import numpy as np
from scipy.spatial.transform import Rotation
from rotflow import flow_between, shapes
from rotflow.collisions import find_collisions
out = {}
for level in json.loads(sys.argv[1]):
    p, f = shapes.icosphere(level)
    turn = Rotation.from_rotvec(np.radians(90) * np.array([1.0, 2.0, 2.0]) / 3).as_matrix()
    flow = flow_between(p * [0.8, 1.0, 1.2], (p * [1.3, 1.0, 0.8]) @ turn.T, faces=f, align="none")
    s = time.perf_counter()
    find_collisions(flow, faces=f)
    first = time.perf_counter() - s
    best = float("inf")
    for _ in range(int(sys.argv[2])):
        s = time.perf_counter()
        find_collisions(flow, faces=f)
        best = min(best, time.perf_counter() - s)
    out[len(p)] = [first, best]
print(json.dumps(out))
"""


REPLAY = r"""
import json, sys, time
import numpy as np
import rotflow
from rotflow import flow_between
from rotflow._kernels import backend
from rotflow.collisions import find_collisions
from rotflow.io import read_shape

calls = {}
choosers = {}
for name, mod in list(sys.modules.items()):
    if name.startswith("rotflow._kernels.") and mod is not None:
        for attr, f in vars(mod).items():
            if callable(f) and getattr(f, "__closure__", None) and "numpy_impl" in f.__code__.co_freevars:
                cells = dict(zip(f.__code__.co_freevars, (c.cell_contents for c in f.__closure__)))
                if cells["numba_impl"].__module__ == name:  # where it is defined, not where it is imported
                    choosers[f] = (f"{name.rpartition('.')[2]}.{attr}", cells["numba_impl"], cells["numpy_impl"])


def recorder(f, label):
    def call(*args, **kwargs):
        calls.setdefault(label, []).append((args, kwargs))
        return f(*args, **kwargs)
    return call


for name, mod in list(sys.modules.items()):  # every module's binding of a chooser, also ``from ... import`` ones
    if name.startswith("rotflow") and mod is not None:
        for attr, f in list(vars(mod).items()):
            if callable(f) and f in choosers:
                setattr(mod, attr, recorder(f, choosers[f][0]))
a, b = (read_shape(p) for p in sys.argv[1:3])
for method in ("rotational", "straight"):
    flow = flow_between(a.points, b.points, faces=a.faces, method=method)
    find_collisions(flow, faces=a.faces)
    flow.positions(np.linspace(0, 1, 21))
impls = {label: (nb, npy) for label, nb, npy in choosers.values()}
out = {}
for label, seen in calls.items():
    nb, npy = impls[label]
    nb(*seen[0][0], **seen[0][1])  # compiled or loaded from the cache: not timed
    times = [float("inf"), float("inf")]
    for _ in range(5):  # the best of five passes of every call, the two implementations in turn
        for k, impl in enumerate((nb, npy)):
            s = time.perf_counter()
            for args, kwargs in seen:
                impl(*args, **kwargs)
            times[k] = min(times[k], time.perf_counter() - s)
    out[label] = [len(seen)] + times
print(json.dumps(out))
"""


def run(backend: str, levels, repeats: int, child: str = CHILD) -> dict:
    env = dict(os.environ, ROTFLOW_KERNELS=backend)
    done = subprocess.run([sys.executable, "-c", child, json.dumps(levels), str(repeats)], env=env, capture_output=True,
                          text=True, check=True)
    return json.loads(done.stdout.splitlines()[-1])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--smoke", action="store_true", help="two sizes, one repeat")
    args = ap.parse_args(argv)
    levels, repeats = ([1, 2], 1) if args.smoke else ([1, 2, 3, 4, 5, 6], 3)
    res = {b: run(b, levels, repeats) for b in ("numba", "numpy")}
    print(f"fresh interpreter to the first flow: numba {res['numba']['first']:.2f} s, numpy {res['numpy']['first']:.2f} s")
    print("| vertices | numba (s) | numpy (s) | numpy - numba (s) |")
    print("|---:|---:|---:|---:|")
    for n in (k for k in res["numba"] if k != "first"):
        a, b = res["numba"][n], res["numpy"][n]
        print(f"| {int(n):,} | {a:.4f} | {b:.4f} | {b - a:+.4f} |")
    levels = [1, 2] if args.smoke else [2, 3, 4, 5]
    det = {b: run(b, levels, 1 if args.smoke else 2, DETECT) for b in ("numba", "numpy")}
    print("\nfind_collisions, forced onto each backend (first call, then the best warm one):\n")
    print("| vertices | edges | numba first (s) | numba warm (s) | numpy first (s) | numpy warm (s) | numpy / numba warm |")
    print("|---:|---:|---:|---:|---:|---:|---:|")
    for n in det["numba"]:
        (a0, a), (b0, b) = det["numba"][n], det["numpy"][n]
        edges = 3 * (int(n) - 2)  # a closed triangle mesh of genus 0
        print(f"| {int(n):,} | {edges:,} | {a0:.3f} | {a:.3f} | {b0:.3f} | {b:.3f} | {b / a:.1f} |")
    pair = [str(ROOT / "tests" / "data" / "caudate" / f"caudate_{k}.vtk") for k in "ab"]
    done = subprocess.run([sys.executable, "-c", REPLAY, *pair], env=dict(os.environ, ROTFLOW_KERNELS="auto"),
                          capture_output=True, text=True, check=True)
    rep = json.loads(done.stdout.splitlines()[-1])
    print("\nevery kernel call of a check and 21 positions of both methods on the caudate pair (1,002 vertices), "
          "replayed on each implementation in one process, in turn (numba warm; the best of five passes):\n")
    print("| kernel | calls | numba (ms) | numpy (ms) | numpy / numba |")
    print("|---|---:|---:|---:|---:|")
    for label, (count, a, b) in sorted(rep.items(), key=lambda kv: -kv[1][2]):
        print(f"| `{label}` | {count} | {1e3 * a:.2f} | {1e3 * b:.2f} | {b / a:.1f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
