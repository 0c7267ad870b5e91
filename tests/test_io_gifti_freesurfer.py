"""GIfTI metadata and coordinate systems carried to every GIfTI output; FreeSurfer surfaces read and written.

Every written file is read back with nibabel itself, not with rotflow's readers.
"""

from __future__ import annotations

import numpy as np
import pytest

nib = pytest.importorskip("nibabel")

from nibabel.freesurfer import read_geometry, write_geometry  # noqa: E402
from nibabel.gifti import GiftiCoordSystem, GiftiDataArray, GiftiImage, GiftiMetaData  # noqa: E402

import rotflow  # noqa: E402
from rotflow import shapes  # noqa: E402
from rotflow.cli.main import main  # noqa: E402
from rotflow.io import Shape, ShapeFileError, format_of, read_shape, suffixes, write_shape  # noqa: E402
from rotflow.io.formats import find  # noqa: E402

IMAGE_META = {"AnatomicalStructurePrimary": "CortexLeft", "UserName": "someone", "Date": "2026-01-01"}
POINTSET_META = {"AnatomicalStructurePrimary": "CortexLeft", "AnatomicalStructureSecondary": "GrayWhite",
                 "GeometricType": "Anatomical"}
TRIANGLE_META = {"TopologicalType": "Closed"}
XFORM = np.array([[1.0, 0.0, 0.0, -2.5], [0.0, 0.0, -1.0, 12.25], [0.0, 1.0, 0.0, 3.0], [0.0, 0.0, 0.0, 1.0]])
TALAIRACH, SCANNER = 3, 1  # NIFTI_XFORM_TALAIRACH, NIFTI_XFORM_SCANNER_ANAT
VOLUME_INFO = {"head": np.array([2, 0, 20]), "valid": "1  # volume info valid", "filename": "../mri/filled-pretess255.mgz",
               "volume": np.array([256, 256, 256]), "voxelsize": np.array([1.0, 1.0, 1.0]),
               "xras": np.array([-1.0, 0.0, 0.0]), "yras": np.array([0.0, 0.0, -1.0]), "zras": np.array([0.0, 1.0, 0.0]),
               "cras": np.array([1.5, -17.25, 20.0])}


@pytest.fixture(scope="module")
def surfaces():
    points, faces = shapes.icosphere(2)
    points = points * np.array([30.0, 20.0, 15.0])
    return points, shapes.bend(points, 0.3), faces


def gifti(path, points, faces):
    """A Workbench-style GIfTI surface, written by nibabel."""
    img = GiftiImage(
        meta=GiftiMetaData(IMAGE_META),
        darrays=[
            GiftiDataArray(points.astype(np.float32), intent="NIFTI_INTENT_POINTSET", meta=GiftiMetaData(POINTSET_META),
                           coordsys=GiftiCoordSystem(TALAIRACH, SCANNER, XFORM)),
            GiftiDataArray(faces.astype(np.int32), intent="NIFTI_INTENT_TRIANGLE", meta=GiftiMetaData(TRIANGLE_META)),
        ],
    )
    nib.save(img, str(path))
    return path


def assert_gifti_meta(path, expected_points=None):
    img = nib.load(str(path))
    meta = dict(img.meta)
    assert meta.pop("rotflow_version") == rotflow.__version__ and meta.pop("rotflow_command")  # provenance
    assert meta == IMAGE_META
    (pointset,) = img.get_arrays_from_intent("NIFTI_INTENT_POINTSET")
    (triangle,) = img.get_arrays_from_intent("NIFTI_INTENT_TRIANGLE")
    assert dict(pointset.meta) == POINTSET_META
    assert dict(triangle.meta) == TRIANGLE_META
    assert pointset.coordsys.dataspace == TALAIRACH and pointset.coordsys.xformspace == SCANNER
    np.testing.assert_allclose(pointset.coordsys.xform, XFORM, atol=1e-6)  # GIfTI stores 6 decimals
    if expected_points is not None:
        np.testing.assert_allclose(pointset.data, expected_points, rtol=1e-6, atol=1e-5)
    return img


# --- GIfTI ------------------------------------------------------------------------------------------


@pytest.mark.parametrize("name", ["lh.white.surf.gii", "lh.white.surf.gii.gz"])
def test_gifti_single_file_keeps_meta_and_transform(tmp_path, surfaces, name):
    points, _, faces = surfaces
    source = gifti(tmp_path / "in.surf.gii", points, faces)
    shape = read_shape(source)
    assert shape.meta["gifti"]["meta"] == IMAGE_META
    assert shape.meta["gifti"]["pointset"]["meta"] == POINTSET_META
    out = write_shape(tmp_path / name, shape.with_points(shape.points + 1.0))  # moved points keep the meta
    img = assert_gifti_meta(out, points + 1.0)
    np.testing.assert_array_equal(img.agg_data("NIFTI_INTENT_TRIANGLE"), faces)


def test_gifti_without_meta_is_written_as_before(tmp_path, surfaces):
    points, _, faces = surfaces
    out = write_shape(tmp_path / "plain.gii", Shape(points, faces))
    img = nib.load(str(out))
    assert dict(img.meta) == {"rotflow_version": rotflow.__version__, "rotflow_command": "python API"}
    assert all(dict(d.meta) == {} for d in img.darrays)
    assert img.darrays[0].coordsys.dataspace == 0 and np.array_equal(img.darrays[0].coordsys.xform, np.eye(4))


def test_old_positional_constructor_still_works(surfaces):
    points, _, faces = surfaces
    shape = Shape(points, faces, True, {}, "a.vtk")
    assert shape.meta == {} and shape.path == "a.vtk" and shape.with_points(points).meta == {}


def test_interpolate_folder_frames_keep_gifti_meta(tmp_path, surfaces):
    points, bent, faces = surfaces
    a = gifti(tmp_path / "A.gii", points, faces)
    b = gifti(tmp_path / "B.gii", bent, faces)
    out = tmp_path / "out"
    assert main(["interpolate", str(a), str(b), "-o", f"{out}/", "--steps", "3"]) == 0
    frames = sorted(out.glob("*.gii"))
    assert [f.name for f in frames] == ["A_000.surf.gii", "A_001.surf.gii", "A_002.surf.gii"]  # named as surfaces
    for f in frames:
        img = assert_gifti_meta(f)
        np.testing.assert_array_equal(img.agg_data("NIFTI_INTENT_TRIANGLE"), faces)
    np.testing.assert_allclose(nib.load(str(frames[0])).agg_data("NIFTI_INTENT_POINTSET"), points, atol=1e-4)
    np.testing.assert_allclose(nib.load(str(frames[-1])).agg_data("NIFTI_INTENT_POINTSET"), bent, atol=1e-4)


# --- FreeSurfer -------------------------------------------------------------------------------------


def test_freesurfer_names_are_recognised():
    for name in ("lh.white", "rh.pial", "lh.inflated", "lh.sphere", "lh.orig", "rh.smoothwm", "surf/LH.WHITE"):
        assert find(name, "shape").name == "freesurfer" and format_of(name) in suffixes(holds="mesh")


@pytest.mark.parametrize("name", ["lh.white", "rh.pial", "lh.inflated", "lh.sphere", "lh.orig", "lh.smoothwm", "white"])
def test_freesurfer_geometry_round_trip(tmp_path, surfaces, name):
    points, _, faces = surfaces
    source = tmp_path / "in" / name
    source.parent.mkdir()
    write_geometry(str(source), points, faces, create_stamp="created by a test", volume_info=VOLUME_INFO)
    shape = read_shape(source)
    np.testing.assert_array_equal(shape.points, points.astype(np.float32).astype(np.float64))
    np.testing.assert_array_equal(shape.faces, faces)
    info = shape.meta["freesurfer"]
    assert info["create_stamp"] == "created by a test" and info["volume_info"]["filename"] == VOLUME_INFO["filename"]
    out = write_shape(tmp_path / "rh.out.pial", shape)
    coords, tris, volume_info, stamp = read_geometry(str(out), read_metadata=True, read_stamp=True)
    np.testing.assert_array_equal(coords, points.astype(np.float32))  # float32 precision
    np.testing.assert_array_equal(tris, faces)
    assert stamp == f"created by rotflow {rotflow.__version__}: python API"
    assert set(volume_info) == set(VOLUME_INFO)
    for key, value in VOLUME_INFO.items():
        if isinstance(value, str):
            assert volume_info[key] == value
        else:
            np.testing.assert_allclose(volume_info[key], value)


def test_freesurfer_without_volume_info(tmp_path, surfaces):
    points, _, faces = surfaces
    write_geometry(str(tmp_path / "lh.white"), points, faces, create_stamp="plain")
    shape = read_shape(tmp_path / "lh.white")
    assert shape.meta["freesurfer"]["volume_info"] == {}
    out = write_shape(tmp_path / "lh.copy.white", shape)
    coords, tris = read_geometry(str(out))
    np.testing.assert_array_equal(tris, faces)


def test_freesurfer_to_gifti_and_back(tmp_path, surfaces):
    points, _, faces = surfaces
    write_geometry(str(tmp_path / "lh.white"), points, faces, volume_info=VOLUME_INFO)
    gii = write_shape(tmp_path / "lh.white.gii", read_shape(tmp_path / "lh.white"))
    np.testing.assert_allclose(nib.load(str(gii)).agg_data("NIFTI_INTENT_POINTSET"), points, rtol=1e-6)
    back = write_shape(tmp_path / "lh.back.white", read_shape(gii))
    coords, tris = read_geometry(str(back))
    np.testing.assert_array_equal(coords, points.astype(np.float32))
    np.testing.assert_array_equal(tris, faces)


def test_interpolate_freesurfer_inputs_to_freesurfer_frames(tmp_path, surfaces):
    points, bent, faces = surfaces
    write_geometry(str(tmp_path / "lh.white"), points, faces, volume_info=VOLUME_INFO)
    write_geometry(str(tmp_path / "lh.pial"), bent, faces, volume_info=VOLUME_INFO)
    out = tmp_path / "out"
    assert main(["interpolate", str(tmp_path / "lh.white"), str(tmp_path / "lh.pial"), "-o", f"{out}/", "--steps", "3"]) == 0
    frames = sorted(out.glob("lh_*.white"))
    assert len(frames) == 3
    for f in frames:
        coords, tris, volume_info = read_geometry(str(f), read_metadata=True)
        np.testing.assert_array_equal(tris, faces)
        np.testing.assert_allclose(volume_info["cras"], VOLUME_INFO["cras"])
    np.testing.assert_allclose(read_geometry(str(frames[0]))[0], points, atol=1e-4)
    np.testing.assert_allclose(read_geometry(str(frames[-1]))[0], bent, atol=1e-4)
    gii = tmp_path / "gii"
    assert main(["interpolate", str(tmp_path / "lh.white"), str(tmp_path / "lh.pial"), "-o", str(gii), "--steps", "2",
                 "--format", ".gii"]) == 0
    np.testing.assert_array_equal(nib.load(str(gii / "lh_001.surf.gii")).agg_data("NIFTI_INTENT_TRIANGLE"), faces)


# --- refusals ---------------------------------------------------------------------------------------


def refused(path, pattern):
    with pytest.raises(ShapeFileError, match=pattern) as info:
        read_shape(path)
    assert str(path) in str(info.value) and "\n" not in str(info.value)


def test_refusals(tmp_path, surfaces):
    points, _, faces = surfaces
    (tmp_path / "lh.white").write_bytes(b"not a surface at all")
    refused(tmp_path / "lh.white", r"is not a FreeSurfer surface \(it does not start with a FreeSurfer triangle or quad magic")
    (tmp_path / "notes").write_text("hello\n")
    refused(tmp_path / "notes", r"unknown file type: no suffix, and not a FreeSurfer surface")
    write_geometry(str(tmp_path / "lh.pial"), points, faces)
    whole = (tmp_path / "lh.pial").read_bytes()
    (tmp_path / "lh.cut.pial").write_bytes(whole[: len(whole) // 2])
    refused(tmp_path / "lh.cut.pial", r"not a readable \.pial file")
    from rotflow.io.limits import vertex_cap

    with vertex_cap(100):
        refused(tmp_path / "lh.pial", r"has 162 vertices, more than the limit of 100")
    # the size bound leaves room for the faces: a surface of 10242 vertices and 20480 faces (360 KiB,
    # most of it faces) is read with the limit at exactly its vertices
    big, big_faces = shapes.icosphere(5)
    write_geometry(str(tmp_path / "rh.white"), big, big_faces)
    with vertex_cap(len(big)):
        assert read_shape(tmp_path / "rh.white").points.shape == (10242, 3)
    with pytest.raises(ShapeFileError, match=r"FreeSurfer geometry holds 3D triangle surfaces"):
        write_shape(tmp_path / "curve.white", Shape(shapes.ellipse(12)))
    with pytest.raises(ShapeFileError, match=r"GIfTI holds 3D triangle surfaces"):
        write_shape(tmp_path / "curve.gii", Shape(shapes.ellipse(12)))


def test_interpolate_one_time_into_one_gifti_or_freesurfer_file(tmp_path, surfaces):
    points, bent, faces = surfaces
    a = gifti(tmp_path / "A.gii", points, faces)
    b = gifti(tmp_path / "B.gii", bent, faces)
    assert main(["interpolate", str(a), str(b), "-o", str(tmp_path / "mid.gii"), "--times", "0.5"]) == 0
    img = assert_gifti_meta(tmp_path / "mid.gii")
    np.testing.assert_array_equal(img.agg_data("NIFTI_INTENT_TRIANGLE"), faces)
    write_geometry(str(tmp_path / "lh.white"), points, faces, volume_info=VOLUME_INFO)
    write_geometry(str(tmp_path / "lh.pial"), bent, faces, volume_info=VOLUME_INFO)
    out = tmp_path / "lh.mid.white"
    assert main(["interpolate", str(tmp_path / "lh.white"), str(tmp_path / "lh.pial"), "-o", str(out), "--times", "1"]) == 0
    coords, tris, volume_info = read_geometry(str(out), read_metadata=True)
    np.testing.assert_allclose(coords, bent, atol=1e-4)
    np.testing.assert_array_equal(tris, faces)
    np.testing.assert_allclose(volume_info["cras"], VOLUME_INFO["cras"])
