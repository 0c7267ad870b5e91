"""The format registry: one record per format, registered by its module, and the docs list them all."""

from __future__ import annotations

import re
import sys
from pathlib import Path

import pytest

from rotflow.io import Shape, ShapeFileError, format_of, formats, read_shape, suffixes, write_shape
from rotflow.io.formats import Format, find, register, require_writer

DOCS = Path(__file__).resolve().parents[1] / "docs" / "cli.md"
SRC = Path(__file__).resolve().parents[1] / "src" / "rotflow" / "io"


def _inputs_table() -> str:
    text = DOCS.read_text(encoding="utf-8")
    section = text[text.index("## Inputs"):]
    section = section[: section.index("\n#", 1)]
    return "\n".join(line for line in section.splitlines() if line.startswith("| `"))


def test_docs_list_every_registered_suffix_and_only_those():
    table = _inputs_table()
    listed = set(re.findall(r"`[\w.-]*?(\.[a-z][\w.]*)`", table))
    registered = {s for f in formats() for s in f.suffixes if s}
    assert registered - listed == set(), "registered but missing from docs/cli.md's Inputs table"
    assert listed - registered == set(), "in docs/cli.md's Inputs table but not registered"
    assert "no suffix" in table and "" in next(f for f in formats() if f.name == "freesurfer").suffixes


def test_every_format_is_one_record_registered_by_its_own_module():
    names = [f.name for f in formats()]
    assert len(names) == len(set(names))
    for f in formats():
        assert f.kind in ("shape", "medial", "image")
        assert f.reader is not None and f.reader.__module__.startswith("rotflow.io.")
        assert f.writer is None or f.writer.__module__ == f.reader.__module__
        assert all(s == s.lower() and (not s or s.startswith(".")) for s in f.suffixes)
        if f.kind == "shape":
            assert f.holds and set(f.holds) <= {"mesh", "curve", "points"}
    # the registering module is the module that implements the reader: nothing else knows the format
    for path in sorted(set(SRC.glob("*.py")) - {SRC / "formats.py"}):
        text = path.read_text(encoding="utf-8")
        for name in re.findall(r'register\(Format\("([^"]+)"', text):
            assert next(f for f in formats() if f.name == name).reader.__module__ == f"rotflow.io.{path.stem}"


def test_the_guards_are_the_scanners_beside_the_readers():
    guarded = {f.name: f.guard for f in formats("shape")}
    assert {n for n, g in guarded.items() if g is None} == {"vtk", "gifti", "freesurfer"}  # their readers bound themselves
    for name, guard in guarded.items():
        if guard is not None:
            assert guard.__module__ == next(f for f in formats() if f.name == name).reader.__module__


def test_lookup_by_suffix_longest_first_and_by_content_where_the_suffix_does_not_decide(tmp_path):
    assert find("lh.pial.GII.GZ").name == "gifti" and find("a.gii").name == "gifti"
    assert find("m.srep.json").name == "srep.json" and find("m.json") is None
    assert find("scan.nii.gz").name == "nifti" and find("scan.nii.gz", "shape") is None
    assert find("header.xml", "medial").name == "legacy" and find("header.xml", "shape") is None
    assert find("mesh.vtk", "shape").name == "vtk"
    assert find("absent.vtk", "medial") is None and find("absent.vtk", "medial", sniff=False).name == "shanapy"
    assert find(tmp_path / "notes") is None  # no suffix, no file: no content to decide
    assert format_of("a.GII.GZ") == ".gii.gz" and format_of("a.nii.gz") == ".gz"  # shape keys only
    assert suffixes("shape", encoded=True) == (".ply", ".stl", ".vtk", ".vtp")
    assert suffixes("medial") == (".m3d", ".srep.json", ".xml", ".vtk")
    assert ".npz" in suffixes(holds="mesh") and ".npy" not in suffixes(holds="mesh")


def test_register_refuses_a_second_format_of_the_same_name_and_bad_records():
    with pytest.raises(ValueError, match="registered already"):
        register(Format("ply", "shape", (".ply",), lambda p: None))
    with pytest.raises(ValueError, match="kind must be one of"):
        register(Format("x", "picture", (".x",)))
    with pytest.raises(ValueError, match="lower case and start with a dot"):
        register(Format("x", "shape", (".X",)))
    assert "x" not in [f.name for f in formats()]


def test_a_new_format_is_one_registration(tmp_path, monkeypatch):
    """A format registered from anywhere is read and written by read_shape/write_shape, checked by its guard."""
    import numpy as np

    registry = sys.modules["rotflow.io.formats"]._REGISTRY
    seen = []

    def read(path):
        return Shape(np.loadtxt(path, ndmin=2))

    def write(path, shape):
        np.savetxt(path, shape.points)

    monkeypatch.setitem(registry, "plain", Format("plain", "shape", (".pts",), read, write, guard=lambda p, n: seen.append(n),
                                                 holds=("curve",)))
    out = write_shape(tmp_path / "c.pts", Shape(np.eye(3)[:, :2]))
    back = read_shape(out)
    assert back.points.tolist() == np.eye(3)[:, :2].tolist() and seen == [out.stat().st_size]
    assert ".pts" in suffixes("shape") and format_of("a.PTS") == ".pts"


def test_unknown_and_wrong_encodings_are_refused_before_anything_is_written(tmp_path):
    import numpy as np

    curve = Shape(np.zeros((3, 2)))
    with pytest.raises(ShapeFileError, match=r"unknown file type '\.docx' for writing"):
        write_shape(tmp_path / "c.docx", curve)
    with pytest.raises(ShapeFileError, match=r"\.csv files have one encoding; ASCII or binary is chosen for \.ply, \.stl, \.vtk, \.vtp"):
        write_shape(tmp_path / "c.csv", curve, binary=True)
    assert list(tmp_path.iterdir()) == []


def test_the_writer_needs_are_asked_by_suffix_or_name(monkeypatch):
    monkeypatch.setitem(sys.modules, "nibabel", None)
    with pytest.raises(ImportError, match=r"writing out/mid\.gii\.gz needs the Python package 'nibabel'.*rotflow\[io\]"):
        require_writer("out/mid.gii.gz", "out/mid.gii.gz")
    with pytest.raises(ImportError, match="'nibabel'"):
        require_writer("frames", "", ".pial")
    require_writer("series.npz", ".npz", "", ".png")  # numpy, or not a file format: nothing to ask
    stl = next(f for f in formats() if f.name == "stl")
    assert stl.read_needs == ("trimesh",) and stl.write_needs == ("meshio",) and stl.extra == "io"
    assert next(f for f in formats() if f.name == "npz").extra is None


def test_the_pieces_of_a_lookup(monkeypatch):
    import numpy as np

    from rotflow.io.formats import binary_default

    module = sys.modules["rotflow.io.formats"]
    # a suffix the kinds do not share decides without the file (a missing lh.white is FreeSurfer's)
    assert find("missing/lh.white", "shape").name == "freesurfer"
    assert find(".npz", "shape", sniff=False).name == "freesurfer"  # a hidden file: no suffix
    assert format_of(".vtk") == ""
    # the longest suffix wins, whatever the order of the registry
    monkeypatch.setattr(module, "_REGISTRY", dict(module._REGISTRY))
    gz = Format("gz", "shape", (".gz",), lambda p: None)
    assert register(gz) is gz
    assert find("a.gii.gz").name == "gifti" and find("a.gz").name == "gz"
    # the extra of a dotted package is its top-level package's
    assert Format("p", "shape", (".p",), read_needs=("matplotlib.pyplot",)).extra == "plot"
    # the encoding a shape was read in is the default of its format's writer, and only of its format
    ply = Shape(np.zeros((3, 3)), meta={"encoding": {"ply": "binary"}})
    assert binary_default(ply, ".ply", False) is True and binary_default(ply, ".stl", False) is False
    assert binary_default(Shape(np.zeros((3, 3)), meta={"encoding": {"vtk": "ascii"}}), ".VTP", True) is False
    assert binary_default(object(), ".vtk", True) is True


def test_the_order_of_the_formats_does_not_depend_on_what_was_imported_first():
    """Messages list suffixes in registry order: by module name, not by which module a run imported first."""
    import subprocess
    import sys

    code = "import rotflow.io.{}; from rotflow.io import suffixes; print(suffixes())"
    seen = {subprocess.run([sys.executable, "-c", code.format(m)], capture_output=True, text=True, check=True).stdout
            for m in ("vtk", "meshfiles", "srep_shanapy")}
    assert len(seen) == 1 and seen.pop().startswith("('.csv', '.txt'")
