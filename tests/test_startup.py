"""What ``import rotflow`` and ``rotflow --help`` import: neither numba nor scipy.sparse.

Start-up time itself is measured in benchmarks/startup.py, never asserted here; these tests check
its cause, in fresh interpreters (this process has long imported everything).
"""

import json
import os
import subprocess
import sys

import pytest

HEAVY = ("numba", "scipy.sparse", "scipy.spatial", "llvmlite")


def _imported(code: str, **env) -> dict:
    """Run ``code`` in a fresh interpreter, then report which of HEAVY it left in ``sys.modules``."""
    report = f"\nimport json, sys\nprint(json.dumps({{m: m in sys.modules for m in {HEAVY!r}}}))"
    child_env = {k: v for k, v in os.environ.items() if k != "ROTFLOW_KERNELS"}
    child_env.update(env)
    done = subprocess.run([sys.executable, "-c", code + report], capture_output=True, text=True, env=child_env, timeout=120)
    assert done.returncode == 0, done.stderr
    return json.loads(done.stdout.strip().splitlines()[-1])


def test_import_rotflow_imports_neither_numba_nor_scipy_sparse():
    assert not any(_imported("import rotflow").values())


def test_help_imports_neither_numba_nor_scipy_sparse():
    code = "import contextlib, io\nfrom rotflow.cli.main import main\nwith contextlib.redirect_stdout(io.StringIO()):\n    assert main(['--help']) == 0"
    assert not any(_imported(code).values())


def test_the_backend_is_chosen_without_importing_numba():
    from importlib.util import find_spec

    code = "from rotflow import _kernels\nprint(_kernels.available())"
    assert not any(_imported(code).values())
    assert not any(_imported(code, ROTFLOW_KERNELS="numpy").values())
    if find_spec("numba") is None:
        pytest.skip("numba is not installed")
    # numba is imported by the first kernel call that runs on it: by default one of NUMBA_FROM frames
    # and not one of a single frame; with ROTFLOW_KERNELS=numba any; with numpy none
    call = ("import numpy as np\nfrom rotflow import TOL\nfrom rotflow._kernels import log3\nfrom rotflow._kernels.backend import NUMBA_FROM\n"
            "log3(np.repeat(np.eye(3)[None], {}, axis=0), TOL)")
    small, large = call.format(1), call.format("NUMBA_FROM")
    assert not _imported(small)["numba"] and _imported(large)["numba"]
    assert _imported(small, ROTFLOW_KERNELS="numba")["numba"]
    assert not _imported(large, ROTFLOW_KERNELS="numpy")["numba"]


def test_version_is_the_installed_distribution():
    from importlib.metadata import version

    done = subprocess.run([sys.executable, "-m", "rotflow", "--version"], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0 and done.stdout.strip() == f"rotflow {version('rotflow')}"


def test_a_small_pair_is_checked_without_numba_or_scipy_sparse(tmp_path):
    """``rotflow check`` of the caudate pair (1,002 vertices) in a fresh interpreter: the detector's
    kernels run on numpy below their size (as the flows' do), and no half turn asks for scipy.sparse."""
    from conftest import DATA

    code = ("import contextlib, io\nfrom rotflow.cli.main import main\nwith contextlib.redirect_stdout(io.StringIO()):\n"
            f"    assert main(['check', {str(DATA / 'caudate' / 'caudate_a.vtk')!r}, {str(DATA / 'caudate' / 'caudate_b.vtk')!r}, '--json']) == 0")
    imported = _imported(code)
    assert not imported["numba"] and not imported["scipy.sparse"] and not imported["llvmlite"]
    assert _imported(code, ROTFLOW_KERNELS="numba")["numba"]
