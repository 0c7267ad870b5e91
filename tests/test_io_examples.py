"""The examples of the io format modules and their checks (vtk, arrays, meshfiles, nifti,
io.limits) that write files, run as tests (they were doctests)."""

from __future__ import annotations

import os

import numpy as np
import pytest

from rotflow import shapes
from rotflow.io import ShapeFileError, read_shape
from rotflow.io.limits import (ascii_bytes, check_faces, check_fits, check_values, check_vertices, human_bytes, mapped,
                               max_faces, max_gifti_bytes, max_values, regular_file, vertex_cap)
from rotflow.io.shape import Shape

RAISE = "(raise it with --max-vertices or ROTFLOW_MAX_VERTICES)"


def problem(fn, *args):
    with pytest.raises(ShapeFileError) as info:
        fn(*args)
    return info.value.problem


# -- io.limits ---------------------------------------------------------------------------------------

def test_caps_derived_from_the_vertex_cap():
    with vertex_cap(100):
        assert max_faces() == 1424 and max_values() == 5696
    with vertex_cap(1000):
        assert human_bytes(max_gifti_bytes()) == "67.3 MB"


def test_byte_counts_in_words():
    assert (human_bytes(114), human_bytes(1500), human_bytes(24e9)) == ("114 bytes", "1.5 kB", "24.0 GB")
    assert (ascii_bytes(3), ascii_bytes(0)) == (5, 0)


def test_cap_messages():
    with vertex_cap(100):
        assert str(pytest.raises(ShapeFileError, check_vertices, "dense.ply", 101).value) == \
            f"dense.ply: has 101 vertices, more than the limit of 100 {RAISE}"
        assert str(pytest.raises(ShapeFileError, check_faces, "dense.ply", 1425).value) == \
            "dense.ply: has 1425 faces, more than the limit of 1424 (4 x the vertex limit + 1024; raise it with --max-vertices or ROTFLOW_MAX_VERTICES)"
        assert str(pytest.raises(ShapeFileError, check_values, "frames.npz", 5697, "values in array 'frames'").value) == \
            ("frames.npz: has 5697 values in array 'frames', more than the limit of 5696 (16 x the vertex limit + 4096; "
             "raise it with --max-vertices or ROTFLOW_MAX_VERTICES)")
        check_vertices("ok.ply", 100), check_faces("ok.ply", 1424), check_values("ok.npz", 5696)


def test_check_fits():
    msg = str(pytest.raises(ShapeFileError, check_fits, "tiny.vtk", "2000000000 points", "24.0 GB of float32",
                            24_000_000_000, 60, 114).value)
    assert msg == ("tiny.vtk: declares 2000000000 points (24.0 GB of float32) but the file holds 114 bytes "
                   "(60 bytes after its header); truncated or corrupt")
    check_fits("tiny.vtk", "3 points", "36 bytes of float32", 36, 60, 114)  # fits: no error


def test_mapped_and_regular_file(tmp_path):
    path = tmp_path / "head.vtk"
    path.write_bytes(b"# vtk DataFile Version 4.2\n")
    with mapped(path) as mm:
        assert (len(mm), mm.find(b"Version"), mm[:5]) == (27, 15, b"# vtk")
    csv = tmp_path / "curve.csv"
    csv.write_text("x,y\n0,0\n")
    assert regular_file(csv) == csv
    assert problem(regular_file, tmp_path) == "is a folder, not a shape file"
    assert problem(regular_file, tmp_path / "missing.csv") == "no such file"


def test_a_truncated_npy_is_refused_naming_its_sizes(tmp_path):
    path = tmp_path / "points.npy"
    np.save(path, np.zeros((1000, 3)))
    assert read_shape(path).points.shape == (1000, 3)
    path.write_bytes(path.read_bytes()[:200])
    assert problem(read_shape, path) == ("declares an array of shape (1000, 3) (24.0 kB of float64) but the file holds "
                                         "200 bytes (72 bytes after its header); truncated or corrupt")


# -- io.vtk ------------------------------------------------------------------------------------------

def test_vtk_tags_and_polydata():
    from rotflow.io.vtk import legacy_ascii_digits, polydata, space_of, tag_provenance, tag_space

    assert space_of(Shape(np.zeros((3, 3)))) is None
    mesh = polydata(Shape(np.zeros((3, 3))))
    tag_space(mesh, "RAS")
    assert mesh.field_data["SPACE"].tolist() == ["RAS"]
    tag_provenance(mesh)
    assert mesh.field_data["rotflow_command"].tolist() == ["python API"]
    sphere = polydata(Shape(*shapes.icosphere(0)))
    assert (sphere.n_points, sphere.n_cells, sphere.points.dtype) == (12, 20, np.dtype("float64"))
    loop = polydata(Shape(shapes.ellipse(6)))  # closed: 7 indices, back to 0
    assert loop.points[0].tolist() == [2.0, 0.0, 0.0] and loop.lines.tolist() == [7, 0, 1, 2, 3, 4, 5, 0]
    assert legacy_ascii_digits() in (11, 17)


def test_vtk_files(tmp_path):
    from rotflow.io.vtk import polydata, read_vtk, save_polydata, write_bytes, write_vtk

    write_vtk(tmp_path / "open.vtp", Shape(shapes.ellipse(6), closed=False))
    curve = read_vtk(tmp_path / "open.vtp")
    assert (curve.kind, curve.closed, curve.points.shape) == ("curve", False, (6, 2))
    write_bytes(tmp_path / "a.bin", b"\x00\x01")
    assert (tmp_path / "a.bin").read_bytes() == b"\x00\x01"
    save_polydata(polydata(Shape(*shapes.icosphere(0))), tmp_path / "sphere.vtk", binary=False)
    assert (tmp_path / "sphere.vtk").read_text().splitlines()[1:5] == \
        [f"rotflow {_version()} output", "ASCII", "DATASET POLYDATA", "FIELD FieldData 2"]
    points, faces = shapes.icosphere(0)
    frames = np.tile(np.eye(3).ravel(), (12, 1))
    write_vtk(tmp_path / "f.vtk", Shape(points, faces, point_data={"frames": frames}))
    assert (tmp_path / "f.vtk").read_bytes()[:26] == b"# vtk DataFile Version 5.1"
    back = read_vtk(tmp_path / "f.vtk")
    assert np.array_equal(back.points, points) and back.frames().shape == (12, 3, 3)


def _version():
    from rotflow.io.provenance import version

    return version()


def test_vtk_header_checks(tmp_path):
    from rotflow.io.vtk import check_legacy, check_xml, write_vtk

    path = tmp_path / "sphere.vtk"
    write_vtk(path, Shape(*shapes.icosphere(1)))
    path.write_bytes(path.read_bytes()[:400])
    assert problem(check_legacy, path, 400) == "declares 42 points (1.0 kB of float64) but the file holds 400 bytes; truncated or corrupt"
    path = tmp_path / "sphere.vtp"
    write_vtk(path, Shape(*shapes.icosphere(1)))
    with vertex_cap(10):
        assert problem(check_xml, path, path.stat().st_size) == f"has 42 vertices, more than the limit of 10 {RAISE}"


# -- io.arrays ---------------------------------------------------------------------------------------

def test_text_tables(tmp_path):
    from rotflow.io.arrays import read_text, write_text

    path = tmp_path / "outline.csv"
    path.write_text("x,y\n0,0\n1,0  # a comment\n\n1,1\n")
    curve = read_text(path)
    assert curve.kind == "curve" and curve.points.tolist() == [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]]
    points = np.array([[0.1, 0.2], [1.0 / 3.0, 2.0]])
    write_text(path, Shape(points))
    assert path.read_text() == "x,y\n0.10000000000000001,0.20000000000000001\n0.33333333333333331,2\n"
    assert np.array_equal(read_text(path).points, points)
    path.write_text("x,y\n0,0\n# a comment\n1,0\n")
    with vertex_cap(2):
        assert read_shape(path).points.shape == (2, 2)  # 2 rows: within the cap
        path.write_text("x,y\n0,0\n1,0\n1,1\n")
        assert problem(read_shape, path) == f"has 3 vertices, more than the limit of 2 {RAISE}"


def test_npy_and_npz(tmp_path):
    from rotflow.io.arrays import check_npy, check_npz, read_npy, read_npz, write_npy, write_npz

    path = tmp_path / "points.npy"
    np.save(path, np.arange(6).reshape(3, 2))
    shape = read_npy(path)
    assert (shape.kind, shape.points.dtype, shape.points.shape) == ("curve", np.dtype("float64"), (3, 2))
    write_npy(tmp_path / "ellipse.npy", Shape(shapes.ellipse(16)))
    assert np.load(tmp_path / "ellipse.npy").shape == (16, 2)
    np.save(path, np.zeros((4, 3), dtype=complex))
    assert problem(check_npy, path, path.stat().st_size) == "holds complex numbers; coordinates must be real"
    points, faces = shapes.icosphere(0)
    path = tmp_path / "sphere.npz"
    np.savez(path, points=points, faces=faces, frames=np.tile(np.eye(3), (12, 1, 1)))
    mesh = read_npz(path)
    assert (mesh.kind, mesh.faces.shape, mesh.frames().shape) == ("mesh", (20, 3), (12, 3, 3))
    with vertex_cap(12):
        check_npz(path, path.stat().st_size)  # 12 vertices: within the cap
    with vertex_cap(10):
        assert problem(check_npz, path, path.stat().st_size) == f"has 12 vertices, more than the limit of 10 {RAISE}"
    np.savez(path, vertices=points)
    assert problem(read_npz, path) == "has no 'points' array (arrays: ['vertices'])"
    curve = Shape(shapes.ellipse(8), closed=False)
    write_npz(tmp_path / "open.npz", curve)
    assert sorted(np.load(tmp_path / "open.npz").files) == ["closed", "points", "rotflow_command", "rotflow_version"]
    back = read_npz(tmp_path / "open.npz")
    assert back.closed is False and np.array_equal(back.points, curve.points)


# -- io.meshfiles ------------------------------------------------------------------------------------

def test_meshio_files(tmp_path):
    from rotflow.io.meshfiles import check_ply, read_meshio, read_stl, write_meshio

    points, faces = shapes.icosphere(1)
    path = tmp_path / "sphere.ply"
    write_meshio(path, Shape(points, faces))
    mesh = read_meshio(path)
    assert mesh.faces.shape == (80, 3) and np.array_equal(mesh.points, points) and np.array_equal(mesh.faces, faces)
    path.write_bytes(path.read_bytes()[:300])
    assert problem(check_ply, path, 300) == ("declares 42 'vertex' records (126 values, at least 251 bytes as text) but the "
                                             "file holds 300 bytes (105 bytes after its header); truncated or corrupt")
    points, faces = shapes.icosphere(0)
    write_meshio(tmp_path / "sphere.stl", Shape(points, faces))
    soup = read_stl(tmp_path / "sphere.stl")
    assert soup.points.shape == (60, 3) and soup.faces[:2].tolist() == [[0, 1, 2], [3, 4, 5]]
    write_meshio(tmp_path / "sphere.off", Shape(points, faces))
    lines = [line for line in (tmp_path / "sphere.off").read_text().splitlines() if line][:3]
    assert lines == ["OFF", f"# rotflow {_version()}: python API", "12 20 0"]


def test_off_obj_and_stl_lies_are_refused_by_their_readers(tmp_path):
    """OFF, OBJ and STL have no header check of rotflow's (docs/safety.md): their readers refuse these."""
    path = tmp_path / "huge.off"
    path.write_text("OFF\n1000 2000 0\n0 0 0\n")
    assert problem(read_shape, path) == "not a readable mesh file (ValueError: cannot reshape array of size 3 into shape (1000,3))"
    path = tmp_path / "triangle.obj"
    path.write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    with vertex_cap(2):
        assert problem(read_shape, path) == f"has 3 vertices, more than the limit of 2 {RAISE}"
    path = tmp_path / "cut.stl"  # a binary header that declares 1000 triangles, followed by one
    path.write_bytes(bytes(80) + (1000).to_bytes(4, "little") + bytes(50))
    assert problem(read_shape, path) == "has no triangles (empty or truncated file)"


# -- io.nifti ----------------------------------------------------------------------------------------

def test_nifti_files(tmp_path):
    import nibabel as nib

    from rotflow.io.nifti import VolumeStream, read_image, save_image, write_displacement, write_volumes

    f = os.path.join(tmp_path, "scan.nii.gz")
    nib.save(nib.Nifti1Image(np.arange(24, dtype=np.int16).reshape(2, 3, 4), np.diag([2.0, 2, 2, 1])), f)
    im, lab = read_image(f), read_image(f, labels=True)
    assert (im.shape, im.data.dtype, float(im.data[1, 2, 3]), im.affine[0, 0], lab.data.dtype) == \
        ((2, 3, 4), np.dtype("float32"), 23.0, 2.0, np.dtype("int16"))
    f = os.path.join(tmp_path, "series.nii.gz")
    with VolumeStream(f, (2, 3, 4), 5, np.float32, np.eye(4), times=np.linspace(0, 1, 5)) as s:
        for k in range(5):
            s.write(np.full((2, 3, 4), k, np.float32))
    back = nib.load(f)
    assert (back.shape, float(back.get_fdata()[1, 2, 3, 4]), back.header.get_zooms()[3]) == ((2, 3, 4, 5), 4.0, 0.25)
    with VolumeStream(os.path.join(tmp_path, "a.nii"), (1, 1, 2), 1, np.uint8, np.eye(4)) as s:
        s.write([[[3, 4]]])
        assert s.written == 1
    s = VolumeStream(os.path.join(tmp_path, "b.nii"), (1, 1, 1), 2, np.float32, np.eye(4))
    s.write(np.zeros((1, 1, 1)))
    with pytest.raises(ValueError, match="^1 of the 2 frames announced were written$"):
        s.close()
    frames = (np.full((4, 4, 2), k, np.float32) for k in range(3))
    out = write_volumes(os.path.join(tmp_path, "warped.nii.gz"), frames, np.eye(4), count=3)
    assert nib.load(out).shape == (4, 4, 2, 3)
    folder = write_volumes(os.path.join(tmp_path, "frames"), [np.zeros((2, 2, 2))] * 2, np.eye(4), times=[0, 1])
    assert sorted(os.listdir(folder)) == [".rotflow-output.json", "frames_000.nii.gz", "frames_001.nii.gz", "times.csv"]
    f = write_displacement(os.path.join(tmp_path, "warp.nii.gz"), np.zeros((3, 3, 3, 3)), np.eye(4))
    assert nib.load(f).shape == (3, 3, 3, 1, 3)
    save_image(nib.Nifti1Image(np.zeros((2, 2, 2), np.float32), np.eye(4)), os.path.join(tmp_path, "c.nii.gz"))
    assert nib.load(os.path.join(tmp_path, "c.nii.gz")).shape == (2, 2, 2)
