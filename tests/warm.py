"""Fill numba's kernel cache once, before the test processes start, by running each command once.

A fresh clone has an empty cache: without this, every test worker and every child process a test
starts would compile the same kernels at once (minutes of the suite's time on two cores). conftest's
``pytest_sessionstart`` runs ``python tests/warm.py PART`` for both parts in the controlling process
before the xdist workers start. (The safety zygote's own warm-up in tests/safety.py is another
thing: imports and compiled kernels loaded into the process it forks from.) A kernel a test calls
with other argument types still compiles in that test: this tour covers the commands.
"""

from __future__ import annotations

import io
import os
import sys
import tempfile
from contextlib import redirect_stderr, redirect_stdout
from pathlib import Path

DATA = Path(__file__).parent / "data"
#: the kernel modules the tour compiles (mesh.py's normal frames and the parallel twins of large
#: inputs are left to the few tests that use them: one process compiles them either way)
TOURED = ("collide", "fit", "helix", "logarithm", "se", "warp")


def warm(part: str = "all") -> None:
    """Run the commands once on small real and built-in shapes: part ``"flows"`` (compare, interpolate,
    mean, modes, check, a flow of 10,242 vertices: the fit, helix, logarithm, SE(3) and collision
    kernels, the flows' serial and parallel), ``"warp"`` (warp and resampling: the warp kernels) or
    ``"all"``; the two parts take about equal times."""
    import nibabel as nib
    import numpy as np

    from rotflow import flow_between, shapes
    from rotflow.cli.main import main
    from rotflow.io import Shape, write_shape

    bent = sorted((DATA / "bent").glob("*.vtk"))
    a, b = bent[0], bent[5]
    srep = DATA / "srep"
    with tempfile.TemporaryDirectory() as tmp, redirect_stdout(io.StringIO()), redirect_stderr(io.StringIO()):
        t = Path(tmp)
        if part in ("flows", "all"):
            curve = shapes.ellipse(32)
            flow_between(curve, shapes.bend(curve, 0.5)).positions([0.0, 0.5])
            main(["compare", str(a), str(b), "--json"])
            main(["interpolate", str(a), str(b), "-o", str(t / "w.npz"), "--steps", "3", "-q"])
            main(["compare", str(srep / "ellipsoid-5x5" / "header.xml"), str(srep / "hippocampus-5x5" / "header.xml"),
                  "--json"])
            main(["mean", *map(str, bent[:3]), "-o", str(t / "mean.vtk"), "-q"])
            main(["modes", *map(str, bent[:4]), "-o", str(t / "modes"), "-q"])
            main(["check", str(DATA / "caudate" / "caudate_a.vtk"), str(DATA / "caudate" / "caudate_b.vtk"), "--json"])
            p, f = shapes.icosphere(5)  # 10,242 vertices: the flow's parallel kernels (PARALLEL_FROM)
            flow_between(p, shapes.bend(p, 0.5), faces=f).positions([0.0, 0.5])
        # numba's index of a kernel's compiled signatures is one file that the last writer replaces: a kernel
        # compiled in both parts loses the signatures of one, so the parts share only kernels of one signature
        if part in ("warp", "all"):
            p, f = shapes.icosphere(2)
            write_shape(t / "a.vtk", Shape(7.0 * p + 12.0, f))
            write_shape(t / "b.vtk", Shape(6.0 * p + 12.5, f))
            image = np.random.default_rng(0).random((24, 24, 24), dtype=np.float32)
            nib.save(nib.Nifti1Image(image, np.eye(4)), t / "scan.nii.gz")
            main(["warp", str(t / "scan.nii.gz"), str(t / "a.vtk"), str(t / "b.vtk"), "-o", str(t / "out.nii.gz"),
                  "--steps", "2", "-q"])
            from rotflow.warp import FieldGrid, resample  # the resampling kernels the tests call besides the command's

            far = np.eye(4)
            far[:3, 3] = [0.3, -0.2, 0.1]
            grid = FieldGrid(np.zeros(3), np.ones(3), np.zeros((2, 2, 2, 3)), far)
            vol = np.random.default_rng(0).random((6, 5, 4))
            resample(vol, np.eye(4), grid)
            resample(vol, np.eye(4), grid, order=3)
            for labels in (np.int32, np.int64):
                resample((vol * 4).astype(labels), np.eye(4), grid, labels=True)


def cache_is_warm() -> bool:
    """Whether every kernel module has a cache index newer than its source (numba's own check is
    finer, by signature; this one only decides whether the tour is worth its ~10 s when warm)."""
    import rotflow._kernels as kernels

    folder = Path(kernels.__file__).parent
    cache = os.environ.get("NUMBA_CACHE_DIR")
    indexes = list(Path(cache).rglob("*.nbi")) if cache else list((folder / "__pycache__").glob("*.nbi"))
    for source in (folder / f"{name}.py" for name in TOURED):
        mine = [p.stat().st_mtime for p in indexes if p.name.startswith(source.stem + ".")]
        if not mine or max(mine) < source.stat().st_mtime:
            return False
    return True


if __name__ == "__main__":
    from rotflow._kernels.backend import HAVE_NUMBA

    if HAVE_NUMBA:
        warm(sys.argv[1] if len(sys.argv) > 1 else "all")
