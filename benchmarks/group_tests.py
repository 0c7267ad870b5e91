"""The global group test's type I error: random splits of one group into two, tested by ``rotflow.stats.test_groups``.

The distances are those ``rotflow test`` uses: ``rotflow distances`` of the members (rigid alignment) is run once and its
CSV read back. Then ``--splits`` times, the members are split at random into two halves and tested with
``--permutations`` relabellings. Under the null (one group, split at random) every split's labels are exchangeable, so
the share of splits rejected at 0.05 should be near 0.05; the script reports it with its 95% Clopper-Pearson interval,
for the headline pseudo-F and for the energy statistic, the Kolmogorov-Smirnov p-value of the split p-values against
the uniform law, and the time of one test of the whole matrix with 9,999 permutations.

Default cohort: the 90 control s-reps of tests/data/cohorts/srep-twist (``control/``: 45 ``top_*`` and 45 ``bot_*``).
``--quick``: the ten bent meshes, 40 splits, 199 permutations (what tests/test_benchmarks_smoke.py runs).

Usage::

    python benchmarks/group_tests.py [--members 'control/*.vtk'] [--splits 4000] [--permutations 999]
                                     [--seed 0] [--out benchmarks/group_tests.json] [--quick]
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from scipy import stats as sps

from rotflow.cli.main import main as rotflow
from rotflow.stats import test_groups

ROOT = Path(__file__).resolve().parents[1]
COHORT = ROOT / "tests" / "data" / "cohorts" / "srep-twist"


def flow_distances(paths, align: str = "rigid") -> np.ndarray:
    """The matrix ``rotflow distances`` writes for these members (and so the one ``rotflow test`` tests)."""
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "d.csv"
        code = rotflow(["distances", *map(str, paths), "-o", str(out), "--align", align, "-q"])
        if code != 0:
            raise SystemExit(f"rotflow distances failed with exit code {code}")
        with open(out, newline="") as f:
            rows = list(csv.reader(f))
    return np.array([[float(v) for v in r[1:]] for r in rows[1:]])


def calibration(d: np.ndarray, splits: int, permutations: int, seed: int = 0) -> dict:
    """Random halvings of one group, each tested; rejection rates at 0.05 with 95% intervals, and the KS check."""
    k = len(d)
    rng = np.random.default_rng(seed)
    base = np.array(["x"] * (k // 2) + ["y"] * (k - k // 2))
    p, e = np.empty(splits), np.empty(splits)
    t0 = time.perf_counter()
    for i in range(splits):
        r = test_groups(d, rng.permutation(base), permutations=permutations, seed=seed + 1 + i)
        p[i], e[i] = r.p, r.energy_p
    seconds = time.perf_counter() - t0
    out = {"splits": splits, "permutations": permutations, "sizes": [k // 2, k - k // 2], "seconds": round(seconds, 2)}
    for name, values in (("pseudo-F", p), ("energy", e)):
        rejected = int(np.count_nonzero(values <= 0.05))
        ci = sps.binomtest(rejected, splits, 0.05).proportion_ci(0.95, method="exact")
        out[name] = {"rejected": rejected, "rate": rejected / splits, "interval": [round(ci.low, 4), round(ci.high, 4)],
                     "ks_uniform_p": float(sps.kstest(values, "uniform").pvalue)}
    return out


def timing(d: np.ndarray, permutations: int = 9999, runs: int = 3) -> float:
    """Median seconds of one test of the whole matrix (two halves) with ``permutations`` relabellings."""
    k = len(d)
    labels = [0] * (k // 2) + [1] * (k - k // 2)
    times = []
    for _ in range(runs):
        t0 = time.perf_counter()
        test_groups(d, labels, permutations=permutations, seed=0)
        times.append(time.perf_counter() - t0)
    return float(np.median(times))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--members", default="control/*.vtk", help="a glob under the srep-twist cohort (default control/*.vtk)")
    ap.add_argument("--splits", type=int, default=4000)
    ap.add_argument("--permutations", type=int, default=999)
    ap.add_argument("--seed", type=int, default=0, help="seed of the splits; split i is tested with seed + 1 + i")
    ap.add_argument("--out", default=str(ROOT / "benchmarks" / "group_tests.json"))
    ap.add_argument("--quick", action="store_true", help="the ten bent meshes, 40 splits, 199 permutations")
    args = ap.parse_args(argv)
    if args.quick:
        paths = sorted((ROOT / "tests" / "data" / "bent").glob("*.vtk"))
        args.splits, args.permutations, what = 40, 199, "tests/data/bent/*.vtk"
    else:
        paths = sorted(COHORT.glob(args.members))
        what = f"tests/data/cohorts/srep-twist/{args.members}"
    t0 = time.perf_counter()
    d = flow_distances(paths)
    matrix_seconds = time.perf_counter() - t0
    result = {"members": what, "count": len(paths), "align": "rigid", "distances_seconds": round(matrix_seconds, 2),
              "load": round(os.getloadavg()[0], 2), "command": " ".join(["python", "benchmarks/group_tests.py", *sys.argv[1:]]),
              "seed": args.seed, "calibration": calibration(d, args.splits, args.permutations, seed=args.seed),
              "test_seconds_9999": round(timing(d), 4)}
    Path(args.out).write_text(json.dumps(result, indent=2) + "\n")
    c = result["calibration"]
    print(f"{what}: {len(paths)} members, distances in {matrix_seconds:.1f} s; {c['splits']} random halvings "
          f"({c['sizes'][0]} / {c['sizes'][1]}), {c['permutations']} permutations each")
    for name in ("pseudo-F", "energy"):
        s = c[name]
        print(f"  {name}: rejected at 0.05 in {s['rejected']} of {c['splits']} = {s['rate']:.3f} "
              f"(95% interval {s['interval'][0]:.3f} to {s['interval'][1]:.3f}); KS against uniform p = {s['ks_uniform_p']:.3g}")
    print(f"  one test of all {len(paths)} with 9999 permutations: {result['test_seconds_9999']:.3f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
