"""What the Python mesh libraries users open rotflow's outputs with do to them: docs/cli.md's table
"Mesh libraries in Python" is measured here, reader by reader and format by format.

Each format rotflow writes (one bent mesh at t = 0.5) is read by trimesh (``process=False``), meshio,
pyvista, open3d and pymeshlab, and the vertices it returns are compared with rotflow's own positions:
kept in order to every bit, in order at float32 precision, reordered (or with vertices added or merged),
merged or split, or not read at all. The documented table is parsed from docs/cli.md and must equal the measurement,
so a reader that changes its behaviour (or a row written wrongly) fails here."""

from __future__ import annotations

import contextlib
import io
import re
import warnings
from pathlib import Path

import numpy as np
import pytest

from conftest import DATA
from rotflow.cli.main import main
from rotflow.io import read_shape

# the module's fixture is costly: its tests stay on one xdist worker (--dist loadgroup), which runs it once
pytestmark = pytest.mark.xdist_group(__name__)

ROOT = Path(__file__).resolve().parents[1]
FORMATS = (".ply", ".obj", ".off", ".stl", ".vtk", ".vtp")
READERS = ("trimesh", "meshio", "pyvista", "open3d", "pymeshlab")
# float32 keeps 24 bits: a coordinate of size s is rounded by at most s * 2^-24
FLOAT32 = 2.0 ** -24


def _trimesh(path):
    import trimesh

    with warnings.catch_warnings():  # trimesh reads some formats through meshio, with a deprecation note
        warnings.simplefilter("ignore", DeprecationWarning)
        return np.asarray(trimesh.load(path, process=False).vertices)


def _meshio(path):
    import meshio

    try:
        with warnings.catch_warnings():  # its binary-STL size test overflows on an ASCII file, harmlessly
            warnings.simplefilter("ignore", RuntimeWarning)
            return meshio.read(path).points
    except SystemExit as exc:  # meshio's legacy-VTK reader exits the process on POLYDATA
        raise RuntimeError("meshio exits on this file") from exc


def _pyvista(path):
    import pyvista

    return np.asarray(pyvista.read(path).points)


def _open3d(path):
    import open3d

    mesh = open3d.io.read_triangle_mesh(str(path))
    return np.asarray(mesh.vertices)


def _pymeshlab(path):
    import pymeshlab

    ms = pymeshlab.MeshSet()
    ms.load_new_mesh(str(path))
    return ms.current_mesh().vertex_matrix()


READ = {"trimesh": _trimesh, "meshio": _meshio, "pyvista": _pyvista, "open3d": _open3d, "pymeshlab": _pymeshlab}


def verdict(points: np.ndarray, expected: np.ndarray) -> str:
    """``exact``, ``float32`` (in order, to single precision), ``reordered`` (as many vertices, not in
    rotflow's order or not its values), ``recounted`` (vertices merged or split) or ``not read``."""
    points = np.asarray(points, dtype=float)
    if points.size == 0:
        return "not read"
    if points.shape != expected.shape:
        return "recounted"
    err = np.abs(points - expected).max()
    if err == 0.0:
        return "exact"
    if err <= FLOAT32 * np.abs(expected).max():
        return "float32"
    return "reordered"


def _documented() -> dict:
    """The table of docs/cli.md: {(reader, format): verdict}."""
    text = (ROOT / "docs" / "cli.md").read_text(encoding="utf-8")
    section = text.split("### Mesh libraries in Python", 1)[1].split("\n#", 1)[0]
    rows = [r for r in section.splitlines() if r.startswith("| ") and not r.startswith("| ---")]
    header = [c.strip(" `") for c in rows[0].strip("|").split("|")]
    table = {}
    for row in rows[1:]:
        cells = [c.strip() for c in row.strip("|").split("|")]
        reader = cells[0].split()[0]
        for fmt, cell in zip(header[1:], cells[1:]):
            table[reader, fmt] = re.sub(r"[*`]", "", cell).split(":")[0].strip()
    return table


@pytest.fixture(scope="module")
def outputs(tmp_path_factory):
    folder = tmp_path_factory.mktemp("readers")
    a, b = DATA / "bent" / "g01_bent00.vtk", DATA / "bent" / "g01_bent05.vtk"
    paths = {}
    for fmt in FORMATS:
        paths[fmt] = folder / f"mid{fmt}"
        with contextlib.redirect_stderr(io.StringIO()):  # the STL note
            assert main(["interpolate", str(a), str(b), "-o", str(paths[fmt]), "--times", "0.5", "-q"]) == 0
    return paths


@pytest.fixture(scope="module")
def measured(outputs):
    expected = read_shape(outputs[".vtk"]).points
    # rotflow reads its own files back to every bit: the reference is the same whichever is read
    assert np.array_equal(read_shape(outputs[".ply"]).points, expected)
    table = {}
    for reader in READERS:
        for fmt, path in outputs.items():
            with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
                try:
                    points = READ[reader](path)
                except Exception:  # noqa: BLE001 - a reader that refuses the file is what is measured
                    points = np.empty((0, 3))
            table[reader, fmt] = verdict(points, expected)
    return table


def test_the_verdicts_tell_order_from_precision():
    x = np.random.default_rng(1).normal(size=(50, 3)) * 40.0
    assert verdict(x, x) == "exact"
    assert verdict(x.astype(np.float32), x) == "float32"
    assert verdict(x[::-1], x) == "reordered"
    assert verdict(np.vstack([x, x[:1]]), x) == "recounted"
    assert verdict(np.empty((0, 3)), x) == "not read"


def test_docs_say_what_each_reader_does(measured):
    documented = _documented()
    assert set(documented) == set(measured), "docs/cli.md's table must have one row per reader and one column per format"
    wrong = {k: (documented[k], v) for k, v in measured.items() if documented[k] != v}
    assert not wrong, f"docs/cli.md (documented, measured): {wrong}"


def test_ply_is_read_in_order_by_every_library(measured):
    # the docs' advice: PLY is the one format every tested library reads with rotflow's vertex order
    assert all(measured[r, ".ply"] in ("exact", "float32") for r in READERS)
