"""ANTs (antspyx) for the consumer tests, in a Python of its own.

Every antspyx release to date (0.6.3 and earlier) requires ``scipy < 1.16``, while rotflow's
benchmarks compare with scipy's ``RigidTransform`` (scipy 1.16 and newer): one environment with both
would hold scipy back for the whole suite. So antspyx is not in the ``test`` extra; the tests run ANTs
as its users do, in an environment of its own, on the files rotflow wrote.

:func:`ants_python` is a Python that imports ``ants``: ``$ROTFLOW_ANTS_PYTHON`` if set, else the
current interpreter if it has antspyx, else a virtual environment made once in a cache folder
(``$ROTFLOW_TEST_CACHE``, default ``~/.cache/rotflow-tests``) with ``pip install antspyx`` (a few
minutes, once). ``python tests/consumers.py`` makes it ahead of the suite, as ``.ci/run`` does, and
prints its path. Two test runs at once share it: making it holds a lock.
"""

from __future__ import annotations

import importlib.util
import os
import subprocess
import sys
import textwrap
import venv
from pathlib import Path

ANTS = "antspyx>=0.6,<0.7"


def cache() -> Path:
    return Path(os.environ.get("ROTFLOW_TEST_CACHE") or Path.home() / ".cache" / "rotflow-tests")


def _venv_python(root: Path) -> Path:
    return root / ("Scripts/python.exe" if os.name == "nt" else "bin/python")


def _imports_ants(python: str) -> bool:
    return subprocess.run([python, "-c", "import ants"], capture_output=True).returncode == 0


def ants_python() -> str:
    """The path of a Python that imports antspyx; makes the cached environment when there is none."""
    env = os.environ.get("ROTFLOW_ANTS_PYTHON")
    if env:
        return env
    if importlib.util.find_spec("ants") is not None:
        return sys.executable
    root = cache() / "ants-venv"
    python = _venv_python(root)
    root.parent.mkdir(parents=True, exist_ok=True)
    with open(root.parent / "ants-venv.lock", "w") as lock:
        if os.name != "nt":
            import fcntl

            fcntl.flock(lock, fcntl.LOCK_EX)  # a second run waits for the first one's install
        if python.exists() and (root / ".complete").exists() and _imports_ants(str(python)):
            return str(python)
        venv.create(root, with_pip=True, clear=True)
        subprocess.run([str(python), "-m", "pip", "install", "-q", ANTS], check=True)
        if not _imports_ants(str(python)):
            raise RuntimeError(f"{ANTS} installed in {root} but does not import")
        (root / ".complete").write_text(ANTS + "\n")
    return str(python)


def run_ants(code: str, timeout: float = 600) -> str:
    """Run ``code`` in :func:`ants_python` with ``ants`` and ``numpy as np`` imported; its stdout.

    The code reads and writes files (the tests pass paths in it); a failure raises with ANTs' stderr.
    """
    prelude = "import numpy as np\nimport ants\n"
    proc = subprocess.run([ants_python(), "-c", prelude + textwrap.dedent(code)], capture_output=True, text=True,
                          timeout=timeout)
    if proc.returncode != 0:
        raise RuntimeError(f"ANTs failed (exit {proc.returncode}):\n{proc.stderr[-4000:]}")
    return proc.stdout


if __name__ == "__main__":
    print(ants_python())
    sys.exit(0)
