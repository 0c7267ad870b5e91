"""Start-up time: ``import rotflow`` and ``rotflow --help`` against ``import numpy``, the floor.

    python benchmarks/startup.py              # 15 fresh interpreters per command, a markdown table
    python benchmarks/startup.py --runs 5
    python benchmarks/startup.py --no-cache   # every module compiled from source, numpy's too

Each command runs in a fresh interpreter (``python -c ...``, ``python -m rotflow --help`` and the
``rotflow`` console script of this interpreter's environment), one after the other in turn so that
a change of load on the machine touches all of them alike; the table gives the median, the fastest
and the slowest wall time of each, and the median less the floor's.

By default the bytecode caches are used, as after ``pip install``: PYTHONDONTWRITEBYTECODE is
removed from the children's environment and a first, untimed run of each command writes them.
``--no-cache`` points PYTHONPYCACHEPREFIX at an empty temporary folder that is never written, so
that every module (the floor's too) is compiled from source on every run.

Not a test: timings are never asserted (the test suite checks what is imported instead,
tests/test_startup.py).
"""

from __future__ import annotations

import argparse
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def commands() -> list[tuple[str, list[str]]]:
    """The measured commands, the floor first."""
    py = sys.executable
    out = [("python -c 'import numpy' (floor)", [py, "-c", "import numpy"]),
           ("python -c 'import rotflow'", [py, "-c", "import rotflow"]),
           ("python -m rotflow --help", [py, "-m", "rotflow", "--help"])]
    script = Path(py).parent / "rotflow"  # this environment's console script, not a shim on PATH
    script = str(script) if script.exists() else shutil.which("rotflow")
    if script:
        out.append(("rotflow --help", [script, "--help"]))
    return out


def wall(cmd: list[str], env: dict) -> float:
    """Seconds of one run of ``cmd`` (its output discarded; a failure stops the benchmark)."""
    t0 = time.perf_counter()
    subprocess.run(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env, check=True)
    return time.perf_counter() - t0


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=15, help="fresh interpreters per command (default 15)")
    parser.add_argument("--no-cache", action="store_true", help="no bytecode caches: compile every module from source")
    args = parser.parse_args(argv)
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONDONTWRITEBYTECODE", "PYTHONPYCACHEPREFIX")}
    with tempfile.TemporaryDirectory() as empty:
        if args.no_cache:
            env.update(PYTHONDONTWRITEBYTECODE="1", PYTHONPYCACHEPREFIX=empty)
        cmds = commands()
        for _, cmd in cmds:  # untimed: the caches written, the files in the OS's cache
            wall(cmd, env)
        times: dict[str, list[float]] = {name: [] for name, _ in cmds}
        for _ in range(max(1, args.runs)):
            for name, cmd in cmds:
                times[name].append(wall(cmd, env))
    floor = statistics.median(times[cmds[0][0]])
    cache = "no bytecode caches" if args.no_cache else "bytecode caches"
    print(f"Start-up, {args.runs} fresh interpreters each, {cache} (Python {sys.version.split()[0]}), seconds\n")
    print("| command | median | fastest | slowest | median - floor |")
    print("|---|---:|---:|---:|---:|")
    for name, _ in cmds:
        t = times[name]
        med = statistics.median(t)
        print(f"| `{name}` | {med:.3f} | {min(t):.3f} | {max(t):.3f} | {med - floor:+.3f} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
