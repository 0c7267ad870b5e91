"""The io modules' examples that write files (once doctests in temporary folders), with the same assertions."""

from __future__ import annotations

import json
import os

import numpy as np
import pytest

from rotflow import shapes
from rotflow.io import OutputError, Shape, ShapeFileError, read_shape, write_shape
from rotflow.medial import MedialModel, ellipsoid_model


def _disc() -> MedialModel:
    """A radial model of 4 lines of 2 points: spine, then crest."""
    rim = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])
    hubs = np.stack([np.zeros((4, 3)), rim], axis=1).reshape(-1, 3)
    up = np.tile([0.0, 0.0, 1.0], (8, 1))
    return MedialModel("radial", (4, 2), hubs, up, np.ones(8), -up, np.ones(8), [1, 3, 5, 7], rim, np.full(4, 0.5), rim)


def _shanapy_model() -> MedialModel:
    a = np.arange(4) * np.pi / 2  # 4 lines, 2 points each: spine (x = cos / 2) and crest
    ring = np.c_[np.cos(a), np.sin(a), 0 * a]
    hubs = np.stack([ring * [0.5, 0, 0], ring * [2, 1, 0]], axis=1).reshape(-1, 3)
    up, down = np.tile([0.0, 0, 1], (8, 1)), np.tile([0.0, 0, -1], (8, 1))
    return MedialModel("radial", (4, 2), hubs, up, np.ones(8), down, np.ones(8), [1, 3, 5, 7], ring, np.ones(4), hubs[1::2])


# --- shapes -------------------------------------------------------------------------------------


def test_read_shape_example(tmp_path):
    points, faces = shapes.icosphere(1)
    mesh = read_shape(write_shape(tmp_path / "sphere.vtp", Shape(points, faces)))
    (tmp_path / "outline.csv").write_text("x,y\n0,0\n1,0\n1,1\n")
    curve = read_shape(tmp_path / "outline.csv", closed=False)
    with pytest.raises(ShapeFileError) as info:
        read_shape(tmp_path / "notes.docx")
    assert (mesh.kind, mesh.faces.shape, np.array_equal(mesh.points, points)) == ("mesh", (80, 3), True)
    assert (curve.kind, curve.closed, curve.points.tolist()) == ("curve", False, [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]])
    assert info.value.problem[:30] == "unknown file type '.docx' (kno"


def test_write_shape_example(tmp_path):
    curve = Shape(shapes.ellipse(6))
    path = write_shape(tmp_path / "ellipse.csv", curve)
    assert path.read_text().splitlines()[:2] == ["x,y", "2,0"]
    write_shape(path, curve, force=True)  # replaced only with force
    with pytest.raises(OutputError) as info:
        write_shape(path, curve)
    assert str(info.value).replace(str(path), "ellipse.csv") == "ellipse.csv: exists already; pass --force to replace it"


def test_freesurfer_examples(tmp_path):
    import nibabel.freesurfer

    from rotflow.io.freesurfer import is_freesurfer_file, read_freesurfer, write_freesurfer

    points, faces = shapes.icosphere(0)
    nibabel.freesurfer.write_geometry(tmp_path / "lh.white", points, faces)
    (tmp_path / "notes").write_text("not a surface")
    assert is_freesurfer_file(tmp_path / "lh.white") and not is_freesurfer_file(tmp_path / "notes")

    points, faces = shapes.icosphere(1)
    nibabel.freesurfer.write_geometry(tmp_path / "lh.sphere", points, faces)
    surface = read_freesurfer(tmp_path / "lh.sphere")
    assert (surface.kind, surface.points.shape, bool((surface.faces == faces).all())) == ("mesh", (42, 3), True)
    assert np.abs(surface.points - points).max() < 1e-6  # stored as float32

    points, faces = shapes.icosphere(0)
    write_freesurfer(tmp_path / "lh.pial", Shape(points, faces))
    coords, tris, stamp = nibabel.freesurfer.read_geometry(tmp_path / "lh.pial", read_stamp=True)
    assert (coords.shape, tris.shape, stamp) == ((12, 3), (20, 3), "created by rotflow 0.1.0: python API")


def test_gifti_examples(tmp_path):
    import nibabel
    from nibabel.gifti import GiftiCoordSystem, GiftiDataArray, GiftiImage, GiftiMetaData

    from rotflow.io.gifti import gifti_meta, read_gifti, write_gifti

    points, faces = shapes.icosphere(1)
    write_gifti(tmp_path / "lh.sphere.gii.gz", Shape(points, faces))
    surface = read_gifti(tmp_path / "lh.sphere.gii.gz")
    assert (surface.kind, surface.points.shape, surface.faces.shape) == ("mesh", (42, 3), (80, 3))
    assert np.abs(surface.points - points).max() < 1e-6  # stored as float32

    points, faces = shapes.icosphere(0)
    write_gifti(tmp_path / "sphere.gii", Shape(points, faces))
    image = nibabel.load(tmp_path / "sphere.gii")
    assert [(a.intent, a.data.dtype.name, a.data.shape) for a in image.darrays] == [(1008, "float32", (12, 3)), (1009, "int32", (20, 3))]

    pointset = GiftiDataArray(np.zeros((3, 3), np.float32), intent="NIFTI_INTENT_POINTSET", meta=GiftiMetaData(GeometricType="Anatomical"),
                              coordsys=GiftiCoordSystem(3, 3, np.diag([1.0, 1, 1, 1])))
    info = gifti_meta(GiftiImage(meta=GiftiMetaData(AnatomicalStructurePrimary="CortexLeft"), darrays=[pointset]))
    assert info["meta"] == {"AnatomicalStructurePrimary": "CortexLeft"} and info["pointset"]["meta"] == {"GeometricType": "Anatomical"}
    assert info["pointset"]["coordsys"]["dataspace"] == 3 and info["triangle"] is None


# --- medial models -------------------------------------------------------------------------------


def test_read_and_write_medial_examples(tmp_path):
    from rotflow.io.medial import read_medial, save_medial, write_medial

    write_medial(tmp_path / "ellipsoid.m3d", ellipsoid_model(3, 5))
    model = read_medial(tmp_path / "ellipsoid.m3d")
    with pytest.raises(ShapeFileError) as info:
        read_medial(tmp_path / "ellipsoid.ply")
    assert (model.layout, model.grid, len(model.crest_atoms)) == ("lattice", (3, 5), 12)
    assert info.value.problem == "not a medial-model file (expected one of .m3d, .srep.json, .xml, .vtk)"

    legacy = tmp_path / "legacy"
    legacy.mkdir()
    write_medial(legacy / "ellipsoid.xml", ellipsoid_model(3, 5))
    assert sorted(os.listdir(legacy)) == ["ellipsoid-crest.vtp", "ellipsoid-down.vtp", "ellipsoid-up.vtp", "ellipsoid.xml"]

    saved = tmp_path / "saved"
    saved.mkdir()
    save_medial(saved / "e.xml", ellipsoid_model(3, 5))
    save_medial(saved / "e.srep.json", ellipsoid_model(3, 5))
    assert sorted(os.listdir(saved)) == ["e-crest.vtp", "e-down.vtp", "e-up.vtp", "e.srep.json", "e.xml"]
    assert (saved / "e.xml").read_text().count("./e-up.vtp") == 1
    from rotflow.io.atomic import OutputError

    with pytest.raises(OutputError):  # the outputs exist: replaced only with force
        save_medial(saved / "e.xml", ellipsoid_model(3, 4))
    assert read_medial(saved / "e.xml").grid == (3, 5)
    save_medial(saved / "e.xml", ellipsoid_model(3, 4), force=True)
    assert read_medial(saved / "e.xml").grid == (3, 4)


def test_srep_common_examples(tmp_path):
    from rotflow.io.srep_common import refuse_merge_markers, resolve_path

    path = tmp_path / "model.m3d"
    path.write_text("model {\n<<<<<<< HEAD\n}\n")
    with pytest.raises(ShapeFileError) as info:
        refuse_merge_markers(path)
    assert info.value.problem == ("line 2: unresolved merge-conflict marker '<<<<<<<' (the file was committed mid-merge); "
                                  "resolve it first")

    header, spoke = tmp_path / "header.xml", tmp_path / "up.vtp"
    spoke.write_bytes(b"")
    assert resolve_path("./up.vtp", header) == spoke and resolve_path("/data/old/up.vtp", header) == spoke
    with pytest.raises(ShapeFileError) as info:
        resolve_path("../other/down.vtp", header)
    assert info.value.problem == "names '../other/down.vtp', which is neither in the header's folder nor there as 'down.vtp'"


def test_srep_json_examples(tmp_path):
    from rotflow.io.srep_json import read_srep_json, slicer_type_errors, write_srep_json

    model = _disc()
    write_srep_json(tmp_path / "disc.srep.json", model)
    back = read_srep_json(tmp_path / "disc.srep.json")
    assert (back.layout, back.grid, back.crest_atoms.tolist(), back.meta["coordinate_system"]) == ("radial", (4, 2), [1, 3, 5, 7], "LPS")
    assert np.allclose(back.hubs, model.hubs) and np.allclose(back.crest_lengths, 0.5)

    path = tmp_path / "lps.srep.json"
    write_srep_json(path, model, system="LPS")
    text = path.read_text()
    crest = json.loads(text)["EllipticalSRep"]["Skeleton"][0][1]["CrestSpoke"]["Direction"]  # LPS: x and y negated
    assert crest == {"CoordinateSystem": "LPS", "Value": [-0.5, -0.0, 0.0]}
    assert slicer_type_errors(text) == []

    write_srep_json(tmp_path / "lattice.srep.json", ellipsoid_model(3, 5))  # a lattice is resampled
    back = read_srep_json(tmp_path / "lattice.srep.json")
    assert (back.layout, back.grid) == ("radial", (12, 3))


def test_srep_legacy_examples(tmp_path):
    from rotflow.io.srep_legacy import read_legacy, write_legacy

    model = ellipsoid_model(3, 5)
    write_legacy(tmp_path / "header.xml", model)
    back = read_legacy(tmp_path / "header.xml")
    assert (back.layout, back.grid, back.meta["files"]["up"]) == ("lattice", (3, 5), "header-up.vtp")
    assert np.array_equal(back.hubs, model.hubs) and np.allclose(back.crest_dirs, model.crest_dirs)

    other = tmp_path / "caudate"
    other.mkdir()
    write_legacy(other / "caudate.xml", ellipsoid_model(3, 5))
    assert sorted(os.listdir(other)) == ["caudate-crest.vtp", "caudate-down.vtp", "caudate-up.vtp", "caudate.xml"]
    lines = [line.strip() for line in (other / "caudate.xml").read_text().splitlines()[2:4]]
    assert lines == ["<nRows>3</nRows>", "<nCols>5</nCols>"]


def test_srep_shanapy_examples(tmp_path):
    from rotflow.io.srep_shanapy import is_shanapy_srep, read_shanapy, write_shanapy

    m = _shanapy_model()
    write_shanapy(tmp_path / "srep.vtk", m)
    assert is_shanapy_srep(tmp_path / "srep.vtk") and not is_shanapy_srep(tmp_path / "missing.vtk")

    write_shanapy(tmp_path / "ascii.vtk", m, binary=False, points_dtype="float32")
    back = read_shanapy(tmp_path / "ascii.vtk")
    assert (back.layout, back.grid, back.crest_atoms.tolist(), back.meta["points_dtype"], back.meta["binary"]) == (
        "radial", (4, 2), [1, 3, 5, 7], "float32", False)

    write_shanapy(tmp_path / "a.vtk", m)
    back = read_shanapy(tmp_path / "a.vtk")
    assert (tmp_path / "a.vtk").read_bytes().splitlines()[2:5] == [b"BINARY", b"DATASET POLYDATA", b"FIELD FieldData 2"]
    assert np.array_equal(back.up_ends(), m.up_ends()) and np.array_equal(back.hubs, m.hubs)


def test_m3d_examples(tmp_path):
    from rotflow.io.m3d import read_m3d, write_m3d

    model = ellipsoid_model(3, 5)
    write_m3d(tmp_path / "ellipsoid.m3d", model)
    back = read_m3d(tmp_path / "ellipsoid.m3d")
    assert (back.grid, back.meta["m3d_kind"], np.array_equal(back.hubs, model.hubs)) == ((3, 5), "srep", True)
    lines = [line.strip() for line in (tmp_path / "ellipsoid.m3d").read_text().splitlines()]
    assert lines[:6] == ["pabloVersion = 9974 2009/07/24 19:36:23;", "coordSystem {", "yDirection = 1;", "}", "model {", "figureCount = 1;"]
    assert lines[lines.index("figure[0] {") + 1:lines.index("color {") + 5] == [
        "name = rotflow;", "numColumns = 5;", "numLandmarks = 0;", "numRows = 3;", "positivePolarity = 1;", "positiveSpace = 1;",
        "smoothness = 50;", "type = QuadFigure;", "color {", "blue = 0;", "green = 1;", "red = 0;", "}"]


def test_the_npy_guard_refuses_a_file_cut_short_after_its_header(tmp_path):
    from rotflow.io.formats import find

    path = tmp_path / "points.npy"
    np.save(path, np.zeros((1000, 3)))
    guard = find(path, "shape").guard
    guard(path, path.stat().st_size)  # complete: no error
    path.write_bytes(path.read_bytes()[:200])
    with pytest.raises(ShapeFileError) as info:
        guard(path, path.stat().st_size)
    assert info.value.problem == ("declares an array of shape (1000, 3) (24.0 kB of float64) but the file holds 200 bytes "
                                  "(72 bytes after its header); truncated or corrupt")


def test_m3d_text_parsed_and_formatted():
    from rotflow.io.m3d import format_m3d, parse_m3d

    assert parse_m3d("model {\n  name = demo;\n  figure[0] { numRows = 1; }\n}\n") == {"model": {"name": "demo", "figure[0]": {"numRows": "1"}}}
    with pytest.raises(ShapeFileError, match=r"^demo\.m3d: line 3: 'name = demo' before '}' \(missing ';'\)$"):
        parse_m3d("model {\n  name = demo\n}\n", "demo.m3d")
    assert format_m3d({"model": {"name": "demo", "figure[0]": {"numRows": "1"}}}).splitlines() == [
        "model {", "\tname = demo;", "\tfigure[0] {", "\t\tnumRows = 1;", "\t}", "}"]


def test_provenance_and_space_helpers():
    from rotflow.io import provenance
    from rotflow.io.space import declared_space, parse_space, space_tag

    assert provenance.version() == __import__("rotflow").__version__
    assert sorted(provenance.info()) == ["command", "version"]
    assert {k: str(v) for k, v in provenance.arrays().items()}["rotflow_command"] == "python API"
    before = provenance.command()
    provenance.set_command("rotflow interpolate a.vtk b.vtk -o out")
    assert provenance.command() == "rotflow interpolate a.vtk b.vtk -o out"
    provenance.set_command(None)
    assert provenance.command() == "python API"
    provenance.set_command(None if before == "python API" else before)
    with provenance.recorded(["warp", "--force", "a-"]):
        assert provenance.xml_comment().replace(provenance.version(), "V") == " rotflow V: rotflow warp \\x2d-force a\\x2d "

    assert (parse_space("lps"), parse_space(None), parse_space("auto")) == ("LPS", None, None)
    m = ellipsoid_model(3, 5)
    m.meta.update(format="srep.json", coordinate_system="LPS")
    assert (space_tag(m), declared_space(m)) == ("RAS", "LPS")


def test_medial_format_by_name():
    from rotflow.io.medial import is_medial_path, medial_format

    assert (medial_format("caudate/Header.XML"), medial_format("model.SRep.json"), medial_format("old.m3d")) == (".xml", ".srep.json", ".m3d")
    assert medial_format("mesh.vtk") is None
    assert is_medial_path("subject.srep.json") and not is_medial_path("subject.vtk")


def test_integer_faces_refuses_fractions():
    from rotflow.io.shape import integer_faces

    with pytest.raises(ShapeFileError, match=r"^tri\.npz: faces must be integers; got 1\.5 at face 0$"):
        integer_faces(np.array([[0.0, 1.5, 2.0]]), "tri.npz")
    assert isinstance(ShapeFileError("a", "b"), ValueError)


def test_shape_frames_and_faces_are_checked_and_converted():
    from rotflow.io.shape import integer_faces

    s = Shape(np.zeros((2, 2)), point_data={"frames": np.tile(np.eye(2, dtype=np.int64).ravel(), (2, 1))})
    assert s.frames().dtype == np.float64 and s.frames().shape == (2, 2, 2)
    with pytest.raises(ShapeFileError, match=r"point-data array 'frames' has shape \(2, 3\); expected \(2, 4\)"):
        Shape(np.zeros((2, 2)), point_data={"frames": np.zeros((2, 3))}).frames()
    moved = Shape(np.zeros((2, 2))).with_points(np.ones((2, 2)), np.tile(np.eye(2), (2, 1, 1)))
    assert moved.point_data["frames"].shape == (2, 4) and moved.frames().tolist() == np.tile(np.eye(2), (2, 1, 1)).tolist()
    assert integer_faces(np.array([[1e30, -1e30, 0.0]]), "f.npz")[0].tolist() == [2**62, -(2**62), 0]
