"""Hostile tests of the outputs issue 12 added (series indexes, GIfTI frames, shanapy s-reps), through the CLI.

Each run is a warm forked child under the limits of ``safety.py`` (``safety.Zygote``); outputs are
read back with the consumers' libraries (json as ParaView's ``.series`` reader, ElementTree for the
``.pvd``, pyvista, nibabel). The attacks that broke something are here; the ones that did not are
listed in the branch report.
"""

from __future__ import annotations

import json
import os
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

from safety import BENT, SREP, Tree, Zygote, assert_ok, assert_refused, bent, leftovers, write_gifti

# the module's fixture is costly: its tests stay on one xdist worker (--dist loadgroup), which runs it once
pytestmark = pytest.mark.xdist_group(__name__)

A, B = BENT / "g01_bent00.vtk", BENT / "g01_bent05.vtk"


@pytest.fixture(scope="module")
def zygote():
    z = Zygote()
    yield z
    z.close()


def interp(*extra, a=A, b=B):
    return ["interpolate", str(a), str(b), *map(str, extra)]


def indexed(index: Path) -> list[str]:
    """The file names a ParaView index lists (.pvd DataSet files, .series names)."""
    if index.name.endswith(".pvd"):
        return [d.get("file") for d in ET.parse(index).getroot().iter("DataSet")]
    return [f["name"] for f in json.loads(index.read_text())["files"]]


def assert_no_dangling_index(folder: Path):
    """Every ParaView index beside ``folder`` (OUT.pvd, OUT.vtk.series, OUT.vtp.series) lists files that exist."""
    for suffix in (".pvd", ".vtk.series", ".vtp.series"):
        index = folder.with_name(folder.name + suffix)
        if index.exists():
            missing = [n for n in indexed(index) if not (index.parent / n).is_file()]
            assert not missing, f"{index.name} lists files that are gone: {missing[:3]}"


# -- the index files beside a folder ---------------------------------------------------------------

@pytest.mark.parametrize("first, second", [
    (("-o", "st.pvd"), ("-o", "st")),                                   # a .pvd's folder replaced by a .vtk folder
    (("-o", "st"), ("-o", "st", "--format", ".vtp")),                   # .vtk frames replaced by .vtp ones
    (("-o", "st"), ("-o", "st", "--format", ".ply")),                   # ... by a format without an index
    (("-o", "st"), ("-o", "st.pvd")),                                   # a .vtk folder replaced by a .pvd's
])
def test_replacing_a_folder_leaves_no_index_of_its_old_files(zygote, tmp_path, first, second):
    """A folder replaced with --force took its old frames away; rotflow's own index of them (the .pvd
    or .series ParaView opens) was left beside it listing files that no longer exist."""
    assert_ok(zygote.run(interp(*first, "--steps", 3), tmp_path))
    assert_ok(zygote.run(interp(*second, "--steps", 3, "--force"), tmp_path), tree=tmp_path)
    assert_no_dangling_index(tmp_path / "st")
    # what the second run wrote is complete and indexed
    written = sorted(n for n in os.listdir(tmp_path / "st") if n[-4:] in (".vtk", ".vtp", ".ply"))
    assert len(written) == 3
    if second[-1] == "st.pvd":
        assert sorted(indexed(tmp_path / "st.pvd")) == [f"st/{n}" for n in written]


def test_medial_pvd_replaced_by_a_folder_leaves_no_index(zygote, tmp_path):
    ell, hip = SREP / "ellipsoid-5x5" / "header.xml", SREP / "hippocampus-5x5" / "header.xml"
    assert_ok(zygote.run(interp("-o", "m.pvd", "--steps", 3, a=ell, b=hip), tmp_path))
    assert_ok(zygote.run(interp("-o", "m", "--steps", 3, "--force", a=ell, b=hip), tmp_path), tree=tmp_path)
    assert_no_dangling_index(tmp_path / "m")
    assert len([n for n in os.listdir(tmp_path / "m") if n.endswith(".xml")]) == 3


def test_an_index_rotflow_did_not_write_is_kept(zygote, tmp_path):
    """Only rotflow's own index of the old folder goes: one the user wrote (listing other files) stays."""
    assert_ok(zygote.run(interp("-o", "st", "--steps", 3), tmp_path))
    mine = tmp_path / "st.vtp.series"
    mine.write_text(json.dumps({"file-series-version": "1.0", "files": [{"name": "elsewhere/x.vtp", "time": 0}]}))
    before = mine.read_bytes()
    assert_ok(zygote.run(interp("-o", "st", "--steps", 3, "--format", ".ply", "--force"), tmp_path))
    assert mine.read_bytes() == before


@pytest.mark.parametrize("with_folder", [False, True])
def test_force_does_not_replace_a_users_file_named_like_the_series(zygote, tmp_path, with_folder):
    """`-o frames --force` names the folder; `frames.vtk.series` beside it, a file the user wrote and
    rotflow never did, was silently replaced (--force replaces only rotflow's own outputs)."""
    if with_folder:
        assert_ok(zygote.run(interp("-o", "frames", "--steps", 3, "--format", ".ply"), tmp_path))
    (tmp_path / "frames.vtk.series").write_text("the user's notes, not a series\n")
    tree = Tree(tmp_path)
    r = zygote.run(interp("-o", "frames", "--steps", 3, "--force"), tmp_path)
    assert_refused(r, tree=tmp_path, trees=[tree], mentions=("frames.vtk.series",))


def test_force_still_replaces_rotflows_own_series(zygote, tmp_path):
    assert_ok(zygote.run(interp("-o", "frames", "--steps", 3), tmp_path))
    assert_ok(zygote.run(interp("-o", "frames", "--steps", 4, "--force"), tmp_path), tree=tmp_path)
    names = indexed(tmp_path / "frames.vtk.series")
    assert len(names) == 4 and all((tmp_path / n).is_file() for n in names)
    assert [f["time"] for f in json.loads((tmp_path / "frames.vtk.series").read_text())["files"]] == [0.0, 1 / 3, 2 / 3, 1.0]


# -- GIfTI frames ------------------------------------------------------------------------------------

@pytest.mark.parametrize("fmt", [".surf.gii", "surf.gii", ".surf.gii.gz"])
def test_format_surf_gii_is_the_name_rotflow_gives_gifti_frames(zygote, tmp_path, fmt):
    """GIfTI frames are named `*.surf.gii`, and `-o mid.surf.gii` is accepted, yet `--format .surf.gii`
    was refused as an unknown format."""
    nib = pytest.importorskip("nibabel")
    r = zygote.run(interp("-o", "g", "--steps", 3, "--format", fmt), tmp_path)
    assert_ok(r, tree=tmp_path)
    want = ".surf.gii.gz" if fmt.endswith(".gz") else ".surf.gii"
    files = sorted(n for n in os.listdir(tmp_path / "g") if n != "times.csv" and not n.startswith("."))
    assert files == [f"g01_bent00_00{k}{want}" for k in range(3)]
    (p0, f0), (p1, _) = bent(0), bent(5)
    img = nib.load(tmp_path / "g" / files[2])
    np.testing.assert_allclose(img.agg_data("pointset"), p1, atol=1e-4 * np.abs(p1).max())  # float32, t = 1
    np.testing.assert_array_equal(img.agg_data("triangle"), f0)


def test_surf_gii_format_from_a_gifti_source_keeps_its_metadata(zygote, tmp_path):
    nib = pytest.importorskip("nibabel")
    (p0, f0), (p1, _) = bent(0), bent(5)
    a, b = tmp_path / "a.gii", tmp_path / "b.gii"
    write_gifti(a, p0, f0), write_gifti(b, p1, f0)
    img = nib.load(a)
    img.meta["AnatomicalStructurePrimary"] = "CortexLeft"
    nib.save(img, a)
    assert_ok(zygote.run(interp("-o", "g", "--steps", 2, "--format", ".surf.gii", a=a, b=b), tmp_path), tree=tmp_path)
    out = nib.load(tmp_path / "g" / "a_001.surf.gii")
    assert out.meta["AnatomicalStructurePrimary"] == "CortexLeft"


# -- shanapy s-reps --------------------------------------------------------------------------------

@pytest.mark.parametrize("value, where", [(4, "nan"), (1, "nan"), (2, "-inf")])
def test_shanapy_srep_with_a_nan_coordinate_is_refused_as_such(zygote, tmp_path, value, where):
    """A NaN in a spoke's tip was refused as "spoke 0 has zero length", in a base as "fit no layout":
    the wrong reasons."""
    src = SREP / "shanapy" / "bent" / "top_srep_twist0.vtk"
    text = src.read_text().splitlines()
    start = next(i for i, line in enumerate(text) if line.startswith("POINTS")) + 1
    values = text[start].split()
    values[value] = where  # 4: point 1 (spoke 0's tip), y; 1, 2: point 0 (its base)
    text[start] = " ".join(values)
    bad = tmp_path / "nan_srep.vtk"
    bad.write_text("\n".join(text) + "\n")
    r = zygote.run(interp("-o", "mid.srep.json", "--times", 0.5, a=bad, b=src), tmp_path)
    assert_refused(r, tree=tmp_path, mentions=("nan_srep.vtk", "non-finite"), absent=("zero length",))
    assert not leftovers(tmp_path) and not (tmp_path / "mid.srep.json").exists()


# -- an interrupt while the outputs are renamed into place -----------------------------------------

_RENAME_INTERRUPTED = r"""
import os, shutil, signal, sys
from pathlib import Path
from rotflow.io import atomic

tmp, when = Path(sys.argv[1]), sys.argv[2]
signal.signal(signal.SIGINT, signal.default_int_handler)  # as in a terminal, also under a parent that ignores it
def write(name):
    with atomic.atomic_paths(tmp / name, tmp / (name + ".pvd"), folders=[True, False], force=True) as (folder, index):
        (folder / "s_000.vtp").write_text("frame")
        index.write_text("<VTKFile/>")
write("s")  # the outputs to replace
real = {"replace": os.replace, "rmtree": shutil.rmtree}
def replace(a, b):  # SIGINT arrives just after the folder is in place, before its .pvd
    real["replace"](a, b)
    if when == "rename" and Path(b).name == "s":
        os.kill(os.getpid(), signal.SIGINT)
def rmtree(p, **kw):  # ... or while the old folder is being removed
    if when == "rmtree":
        os.kill(os.getpid(), signal.SIGINT)
    real["rmtree"](p, **kw)
atomic.os.replace, atomic.shutil.rmtree = replace, rmtree
try:
    write("s")
except KeyboardInterrupt:
    print("interrupted")
"""


@pytest.mark.parametrize("when", ["rename", "rmtree"])
def test_an_interrupt_while_renaming_leaves_no_temporary(tmp_path, when):
    """Ctrl-C between renaming a folder into place and renaming its .pvd (or while the replaced
    folder is removed, which takes a while for thousands of frames) left the .pvd's temporary
    behind, and the old .pvd beside the new folder: the renames now finish first."""
    import subprocess
    import sys

    r = subprocess.run([sys.executable, "-c", _RENAME_INTERRUPTED, str(tmp_path), when], capture_output=True, text=True,
                       timeout=60, env={**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)})
    assert r.returncode == 0 and r.stdout.strip() == "interrupted", r.stderr
    assert leftovers(tmp_path) == [], leftovers(tmp_path)
    assert sorted(os.listdir(tmp_path)) == ["s", "s.pvd"]


def test_a_large_viewer_page_is_written_without_the_minutes_long_collision_search(tmp_path, capsys):
    """A mesh above MAX_MARKED_VERTICES: the page is written at once, a note says how to find collisions."""
    from rotflow.cli.main import main
    from rotflow.io import Shape, write_shape
    from rotflow.limits import MAX_MARKED_VERTICES

    nu, nv = 300, 200  # 60,000 vertices on a torus, bent
    u, v = np.meshgrid(np.linspace(0, 2 * np.pi, nu, endpoint=False), np.linspace(0, 2 * np.pi, nv, endpoint=False), indexing="ij")
    i, j = np.meshgrid(np.arange(nu), np.arange(nv), indexing="ij")
    a_, b_ = i * nv + j, ((i + 1) % nu) * nv + j
    c_, d_ = ((i + 1) % nu) * nv + (j + 1) % nv, i * nv + (j + 1) % nv
    faces = np.concatenate([np.stack([a_, b_, c_], -1).reshape(-1, 3), np.stack([a_, c_, d_], -1).reshape(-1, 3)])
    shapes = []
    for bend in (0.0, 0.8):
        p = np.stack([(3 + np.cos(v)) * np.cos(u), (3 + np.cos(v)) * np.sin(u), np.sin(v) + bend * np.sin(u)], -1)
        shapes.append(p.reshape(-1, 3))
    assert len(shapes[0]) > MAX_MARKED_VERTICES
    write_shape(tmp_path / "a.vtp", Shape(shapes[0], faces))
    write_shape(tmp_path / "b.vtp", Shape(shapes[1], faces))
    assert main(["view", str(tmp_path / "a.vtp"), str(tmp_path / "b.vtp"), "-o", str(tmp_path / "v.html"), "-q"]) == 0
    err = capsys.readouterr().err
    assert "collisions are not marked on a shape of more than 50000 vertices" in err and "rotflow check" in err
    assert (tmp_path / "v.html").stat().st_size < 30e6


@pytest.mark.filterwarnings("ignore::pytest.PytestUnraisableExceptionWarning")  # the swallowed interrupt, on purpose
def test_a_ctrl_c_that_a_destructor_swallowed_still_interrupts_the_write(tmp_path):
    """A SIGINT whose KeyboardInterrupt is raised inside a destructor is dropped by Python ("Exception
    ignored in ... __del__"): CI caught `rotflow interpolate` finishing, exit 0, after a Ctrl-C that
    landed while pyvista freed an object. The handler remembers it and the atomic writer raises it
    again before it renames: the output is not written, no temporary is left."""
    import signal

    from rotflow import _process
    from rotflow.io.atomic import atomic_paths

    class Freed:
        def __del__(self):
            signal.raise_signal(signal.SIGINT)  # its KeyboardInterrupt is raised here, and ignored

    outer = signal.signal(signal.SIGINT, signal.default_int_handler)  # as in a terminal, also under a parent ignoring it
    previous = _process.terminate_on_signals()
    try:
        out = tmp_path / "out.txt"
        with pytest.raises(KeyboardInterrupt):
            with atomic_paths(out) as (tmp,):
                tmp.write_text("written before the Ctrl-C")
                Freed()  # freed at once: the interrupt is swallowed inside __del__
                tmp.write_text("and the run went on")
        assert not out.exists() and [p.name for p in tmp_path.iterdir()] == []
    finally:
        signal.signal(signal.SIGTERM, previous[0])
        signal.signal(signal.SIGINT, outer)
