"""Shared strategies and helpers for the tests.

Tolerances: the flows are closed-form, so on well-conditioned inputs (coordinates of order 1-10,
angles away from the stated degenerate values) results agree with independent computations to
about 1e-14; tests use 1e-9 (the bound the issue asks for) unless a tighter one is the point.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from hypothesis import settings, strategies as st
from hypothesis.extra import numpy as hnp

from rotflow import so2, so3

settings.register_profile("default", max_examples=60, deadline=None)
settings.load_profile("default")

DATA = Path(__file__).parent / "data"

coord = st.floats(-10, 10, allow_nan=False, width=64)
angle = st.floats(-np.pi, np.pi, allow_nan=False, exclude_min=True)


def points(n_min=1, n_max=12, d=2):
    return st.integers(n_min, n_max).flatmap(lambda n: hnp.arrays(np.float64, (n, d), elements=coord))


@st.composite
def rotations3(draw, n=None):
    """Rotation matrices (n, 3, 3) (or (3, 3) when n is None) from unit quaternions."""
    shape = (4,) if n is None else (n, 4)
    q = draw(hnp.arrays(np.float64, shape, elements=st.floats(-1, 1, allow_nan=False)))
    norm = np.linalg.norm(q, axis=-1, keepdims=True)
    q = np.where(norm < 1e-3, np.array([1.0, 0.0, 0.0, 0.0]), q / np.maximum(norm, 1e-3))
    w, x, y, z = np.moveaxis(q, -1, 0)
    return np.stack(
        [
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], -1),
            np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], -1),
            np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], -1),
        ],
        -2,
    )


def rotations2(n):
    return hnp.arrays(np.float64, (n,), elements=angle).map(so2.matrix_from_angle)


def random_rotations(rng, n):
    from scipy.spatial.transform import Rotation

    return Rotation.random(n, rng=rng).as_matrix()


def geodesic(a, b):
    return so3.geodesic_angle(a, b)


def pytest_sessionstart(session):
    """On a run with xdist workers, fill numba's kernel cache first, in the controlling process
    (tests/warm.py, its two parts side by side): otherwise on a fresh clone every worker and every
    child process a test starts compiles the same kernels at once."""
    import os
    import subprocess
    import sys
    import time

    from rotflow._kernels.backend import HAVE_NUMBA

    config = session.config
    if hasattr(config, "workerinput") or not getattr(config.option, "numprocesses", None) or not HAVE_NUMBA:
        return
    from warm import cache_is_warm

    if cache_is_warm():
        return
    report = config.pluginmanager.get_plugin("terminalreporter")
    say = report.write_line if report else print
    say("filling numba's kernel cache before the workers start (a fresh clone only) ...")
    start = time.monotonic()
    warm = str(Path(__file__).parent / "warm.py")
    env = dict(os.environ, ROTFLOW_KERNELS="numba")  # every kernel the tests may force, not only the large inputs
    parts = [subprocess.Popen([sys.executable, warm, part], env=env) for part in ("flows", "warp")]
    codes = [p.wait() for p in parts]
    say(f"kernel cache filled in {time.monotonic() - start:.0f} s (exit codes {codes}; a failure shows in its tests)")


@pytest.fixture()
def numba_kernels(monkeypatch):
    """The flows' kernels on numba at every size (ROTFLOW_KERNELS=numba), where numba is in use: the
    tests of the fused kernels use small inputs, which the default choice gives to numpy."""
    from rotflow._kernels import backend

    monkeypatch.setattr(backend, "NUMBA_FROM", 0)


@pytest.fixture(scope="session")
def bent_meshes():
    """The ten bent ellipsoid meshes of tests/data/bent (legacy VTK, read through pyvista)."""
    import pyvista as pv  # in the test extra: a missing reader must fail the run, not skip it
    files = sorted((DATA / "bent").glob("*.vtk"))
    assert len(files) == 10
    meshes = [pv.read(f) for f in files]
    faces = meshes[0].faces.reshape(-1, 4)[:, 1:].astype(np.int64)
    return [np.asarray(m.points, dtype=np.float64) for m in meshes], faces


def run_under_backend(tmp_path, backend: str, code: str, **constants) -> dict:
    """Run ``code`` in a child process with the kernels backend ``"numba"`` or ``"numpy"``
    (``ROTFLOW_KERNELS``, read once at import) and return the arrays it saved to ``OUT``.

    ``constants`` are defined in the child before ``code`` (their repr); ``OUT`` is a file in
    ``tmp_path``. The fused-against-reference tests compare the two backends with it.
    """
    import os
    import subprocess
    import sys

    out = tmp_path / f"{backend}.npz"
    env = dict(os.environ, ROTFLOW_KERNELS=backend)
    head = "".join(f"{k} = {v!r}\n" for k, v in {"OUT": str(out), **constants}.items())
    done = subprocess.run([sys.executable, "-c", head + code], capture_output=True, text=True, env=env, timeout=300)
    assert done.returncode == 0, done.stderr
    with np.load(out) as z:
        return dict(z)


@pytest.fixture(autouse=True)
def _close_figures():
    """Close the figures a test left open (the pictures' tests read them back from matplotlib's
    objects): past 20 open figures matplotlib warns, and the suite turns RuntimeWarnings into errors."""
    yield
    import sys

    plt = sys.modules.get("matplotlib.pyplot")
    if plt is not None:
        plt.close("all")
