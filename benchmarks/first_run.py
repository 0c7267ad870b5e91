"""The first minute: four commands on the caudate pair, cold (an empty kernel cache) and warm, on each backend.

    python benchmarks/first_run.py               # writes its table into docs/performance.md
    python benchmarks/first_run.py --out -       # print only
    python benchmarks/first_run.py --smoke       # the default backend, the caller's cache, one run: only check that it runs

``rotflow interpolate ... -o c.pvd --steps 21``, ``compare --json``, ``check --json`` and ``view -o
v.html`` on the real caudate pair of two subjects (1,002 vertices, the copy in tests/data/caudate),
each in a fresh interpreter, under ``ROTFLOW_KERNELS`` = ``auto`` (the default), ``numba`` and
``numpy``. Cold: ``NUMBA_CACHE_DIR`` an empty folder of its own per backend and command, so the run
compiles whatever it needs (and says so on stderr); warm: the median of ``--runs`` more runs with the
cache the cold run filled. The floor is the same interpreter importing pyvista and reading both files
with rotflow's reader. Wall times on this machine, measured in turn in one run.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PAIR = [str(ROOT / "tests" / "data" / "caudate" / f"caudate_{k}.vtk") for k in "ab"]
BACKENDS = ("auto", "numba", "numpy")
BEGIN, END = "<!-- first-run table: written by benchmarks/first_run.py -->\n", "<!-- /first-run table -->\n"
FLOOR = ("import pyvista\nfrom rotflow.io import read_shape\n"
         f"read_shape({PAIR[0]!r}); read_shape({PAIR[1]!r})")


def commands(out: Path) -> dict[str, list[str]]:
    a, b = PAIR
    return {"interpolate -o c.pvd --steps 21": ["interpolate", a, b, "-o", str(out / "c.pvd"), "--steps", "21", "--force"],
            "compare --json": ["compare", a, b, "--json"],
            "check --json": ["check", a, b, "--json"],
            "view -o v.html": ["view", a, b, "-o", str(out / "v.html"), "--force"]}


def wall(argv: list[str], env: dict) -> tuple[float, str]:
    t0 = time.perf_counter()
    done = subprocess.run(argv, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, env=env)
    seconds = time.perf_counter() - t0
    if done.returncode != 0:
        raise SystemExit(f"{' '.join(argv)}: exit {done.returncode}\n{done.stderr}")
    return seconds, done.stderr


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=3, help="warm runs per cell (median; default 3)")
    ap.add_argument("--out", default=str(ROOT / "docs" / "performance.md"), help="file to write the table into, or -")
    ap.add_argument("--smoke", action="store_true", help="the default backend only, the caller's kernel cache, one run, print only")
    args = ap.parse_args(argv)
    runs = 1 if args.smoke else args.runs
    backends = BACKENDS[:1] if args.smoke else BACKENDS
    base = {k: v for k, v in os.environ.items() if k not in ("ROTFLOW_KERNELS", "NUMBA_CACHE_DIR")}
    rotflow = [sys.executable, "-m", "rotflow"]
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        cmds = commands(tmp)
        floor = statistics.median(wall([sys.executable, "-c", FLOOR], base)[0] for _ in range(max(3, runs)))
        cold, warm, said = {}, {}, {}
        for backend in backends:
            for k, (name, cmd) in enumerate(cmds.items()):
                cache = tmp / f"cache-{backend}-{k}"
                cache.mkdir()
                env = dict(base, ROTFLOW_KERNELS=backend, NUMBA_CACHE_DIR=str(cache))
                if args.smoke:
                    env = dict(os.environ, ROTFLOW_KERNELS=backend)  # the caller's cache: nothing to compile
                else:
                    cold[backend, name], err = wall(rotflow + cmd, env)
                    said[backend, name] = "compiling kernels" in err
                warm[backend, name] = statistics.median(wall(rotflow + cmd, env)[0] for _ in range(runs))
                print(f"  {backend:5} {name}: cold {cold.get((backend, name), float('nan')):.2f} s, warm {warm[backend, name]:.2f} s",
                      file=sys.stderr, flush=True)
    lines = [f"Machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores; Python "
             f"{platform.python_version()}; floor (python, pyvista imported, both files read): {floor:.2f} s. "
             "Cold: an empty kernel cache (a first run after install); warm: the median of "
             f"{runs} runs after it; in parentheses, times the floor.", "",
             "| command | " + " | ".join(f"{b} cold | {b} warm" for b in backends) + " |",
             "| --- |" + " ---: | ---: |" * len(backends)]
    for name in cmds:
        cells = []
        for b in backends:
            c = cold.get((b, name))
            cells.append("-" if c is None else f"{c:.2f} s ({c / floor:.1f})" + (" *" if said.get((b, name)) else ""))
            cells.append(f"{warm[b, name]:.2f} s ({warm[b, name] / floor:.1f})")
        lines.append(f"| `{name}` | " + " | ".join(cells) + " |")
    lines += ["", "\\* the run compiled kernels and said so on stderr (\"compiling kernels, first run only\")."]
    text = "\n".join(lines) + "\n"
    print(text)
    if args.out != "-" and not args.smoke:
        write_table(Path(args.out), text)
    return 0


def write_table(path: Path, text: str) -> None:
    """Put ``text`` between the markers of ``path`` (appended with them when it has none)."""
    old = path.read_text() if path.exists() else ""
    if BEGIN in old and END in old:
        head, rest = old.split(BEGIN, 1)
        old = head + BEGIN + text + END + rest.split(END, 1)[1]
    else:
        old += "\n" + BEGIN + text + END
    path.write_text(old)


if __name__ == "__main__":
    sys.exit(main())
