"""Shape files: round trips through every format on real data, and bad files refused clearly."""

import gzip

import numpy as np
import pytest

from rotflow import shapes
from rotflow.io import OutputError, Shape, ShapeFileError, read_shape, suffixes, write_shape
from conftest import DATA

BENT = DATA / "bent" / "g01_bent00.vtk"


@pytest.fixture(scope="module")
def bent():
    return read_shape(BENT)


def test_reads_real_legacy_vtk_in_file_order(bent):
    assert bent.points.shape == (492, 3) and bent.faces.shape == (980, 3)
    # the first POINTS of the file, in file order (vertex order is the correspondence)
    np.testing.assert_allclose(bent.points[0], [-23.6021, -0.000117863, -10.2645], rtol=1e-6)
    np.testing.assert_allclose(bent.points[2], [-18.1479, -0.00409828, 18.2567], rtol=1e-6)
    assert bent.faces[0].tolist() == [12, 0, 18]


@pytest.mark.parametrize("fmt", [f for f in suffixes(holds="mesh") if f != ".stl"])
def test_mesh_round_trip(tmp_path, bent, fmt):
    path = tmp_path / f"m{fmt}"
    write_shape(path, bent)
    back = read_shape(path)
    # the test mesh's coordinates are float32 values, so every format (GIfTI: float32) is exact
    np.testing.assert_array_equal(back.points, bent.points)
    np.testing.assert_array_equal(back.faces, bent.faces)


def test_stl_is_read_as_triangle_corners_without_merging(tmp_path, bent):
    path = tmp_path / "m.stl"
    write_shape(path, bent)
    back = read_shape(path)
    np.testing.assert_array_equal(back.points, bent.points[bent.faces].reshape(-1, 3))
    np.testing.assert_array_equal(back.faces, np.arange(3 * len(bent.faces)).reshape(-1, 3))
    again = tmp_path / "m2.stl"
    write_shape(again, back)
    np.testing.assert_array_equal(read_shape(again).points, back.points)


@pytest.mark.parametrize("fmt", suffixes(holds="curve"))
@pytest.mark.parametrize("closed", [True, False])
def test_curve_round_trip(tmp_path, fmt, closed):
    c = Shape(shapes.bladder(33) * np.pi, None, closed)
    path = tmp_path / f"c{fmt}"
    write_shape(path, c)
    back = read_shape(path, closed=None if fmt in (".vtk", ".vtp", ".npz") else closed)
    np.testing.assert_array_equal(back.points, c.points)
    assert back.kind == "curve" and back.closed == closed


def test_point_set_round_trip(tmp_path):
    pts = np.random.default_rng(0).normal(size=(20, 3))
    for fmt in (".csv", ".npy", ".npz", ".vtp"):
        write_shape(tmp_path / f"p{fmt}", Shape(pts))
        back = read_shape(tmp_path / f"p{fmt}")
        np.testing.assert_array_equal(back.points, pts)
        assert back.kind == "points"


def test_frames_as_point_data(tmp_path, bent):
    fr = np.broadcast_to(np.eye(3), (492, 3, 3)).reshape(492, 9).copy()
    s = Shape(bent.points, bent.faces, True, {"frames": fr})
    for fmt in (".vtk", ".vtp", ".npz"):
        write_shape(tmp_path / f"f{fmt}", s)
        np.testing.assert_array_equal(read_shape(tmp_path / f"f{fmt}").frames(), fr.reshape(492, 3, 3))


def test_csv_with_header_and_whitespace_text(tmp_path):
    (tmp_path / "a.csv").write_text("x,y\n0,0\n1,0\n0,1\n")
    (tmp_path / "b.txt").write_text("# a curve\n0 0\n1 0\n0 1\n")
    np.testing.assert_array_equal(read_shape(tmp_path / "a.csv").points, read_shape(tmp_path / "b.txt").points)


def _truncate(src, dst, keep):
    data = src.read_bytes()
    dst.write_bytes(data[:keep])
    return dst


@pytest.mark.parametrize(
    "name, content, message",
    [
        ("a.xyz9", b"1 2\n", "unknown file type '.xyz9'"),
        ("a.csv", b"1,2\n3,banana\n", "not a table of numbers"),
        ("a.csv", b"1,2,3,4\n5,6,7,8\n", "expected rows of 2 or 3 coordinates"),
        ("a.csv", b"0,0\nnan,1\n2,2\n", "non-finite coordinates .* at vertex 1"),
        ("a.ply", b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\n", "not a readable mesh file"),
        ("a.npy", b"\x93NUMPY garbage", "not a readable .npy"),
        ("a.gii", b"<?xml version='1.0'?><GIFTI", "not a readable GIfTI"),
        ("a.stl", b"", "has no triangles|not a readable STL"),
        ("b.ply", b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nend_header\n0 0 0\n1 0", "declares 3 'vertex' records .* truncated or corrupt"),
        ("a.vtk", b"", "not a readable VTK file"),
    ],
)
def test_bad_files_are_refused_naming_the_file(tmp_path, name, content, message):
    path = tmp_path / name
    path.write_bytes(content)
    with pytest.raises(ShapeFileError, match=message) as info:
        read_shape(path)
    assert str(path) in str(info.value)


def test_a_reader_s_error_is_one_line_of_at_most_160_characters():
    from rotflow.io.meshfiles import _one_line

    assert _one_line(ValueError("bad\n  header")) == "ValueError: bad header"
    long = _one_line(ValueError("x" * 300))
    assert len(long) == 160 and long == "ValueError: " + "x" * 145 + "..."


def test_silenced_catches_both_descriptors_python_s_streams_and_warnings(capfd):
    """What a reader prints on fds 1 and 2 or on sys.stdout/sys.stderr is kept in the captured text
    (Python's first), not shown; its warnings are dropped; the descriptors are restored afterwards."""
    import os
    import sys
    import warnings

    from rotflow.io._quiet import silenced

    with warnings.catch_warnings(record=True) as warned:
        warnings.simplefilter("always")
        with silenced() as captured:
            os.write(1, b"fd one\n")
            os.write(2, b"fd two\n")
            print("python out")
            print("python err", file=sys.stderr)
            warnings.warn("a reader's warning")
    assert warned == []
    assert capfd.readouterr() == ("", "")
    assert captured.text.splitlines() == ["python out", "python err", "fd one", "fd two"]
    assert captured.last_line == "fd two"
    os.write(2, b"back\n")
    assert capfd.readouterr().err == "back\n"


def test_truncated_real_vtk_is_refused(tmp_path, capfd):
    for keep in (100, 12000):
        path = _truncate(BENT, tmp_path / f"t{keep}.vtk", keep)
        with pytest.raises(ShapeFileError, match="not a readable VTK file|truncated or corrupt"):
            read_shape(path)
    assert capfd.readouterr().err == ""  # VTK's own logger kept quiet


@pytest.mark.parametrize("fmt", [".ply", ".obj", ".off", ".stl", ".vtp", ".gii"])
@pytest.mark.parametrize("fraction", [0.005, 0.05, 0.3, 0.9])
def test_truncated_mesh_files_are_refused(tmp_path, bent, fmt, fraction):
    full = tmp_path / f"full{fmt}"
    write_shape(full, bent)
    path = _truncate(full, tmp_path / f"cut{fmt}", int(fraction * full.stat().st_size))
    if fmt == ".obj":
        # OBJ declares no counts: a file cut at a line end is a valid, smaller mesh. The pair check
        # of the command line refuses it against its partner.
        from rotflow.cli.pair import check_pair as _check_pair
        from rotflow.errors import InputError

        try:
            cut = read_shape(path)
        except ShapeFileError as exc:
            assert "\n" not in str(exc)
            return
        with pytest.raises(InputError, match="vertices|triangles|no faces"):
            _check_pair("full.obj", bent, str(path), cut)
        return
    with pytest.raises(ShapeFileError) as info:
        read_shape(path)
    assert "\n" not in str(info.value) and str(path) in str(info.value)


def test_missing_file_and_folder(tmp_path):
    with pytest.raises(ShapeFileError, match="no such file"):
        read_shape(tmp_path / "nothing.vtk")
    (tmp_path / "d.vtk").mkdir()
    with pytest.raises(ShapeFileError, match="is a folder"):
        read_shape(tmp_path / "d.vtk")


def test_gii_gz(tmp_path, bent):
    write_shape(tmp_path / "s.gii.gz", bent)
    with gzip.open(tmp_path / "s.gii.gz") as fh:
        assert b"GIFTI" in fh.read(400)
    np.testing.assert_array_equal(read_shape(tmp_path / "s.gii.gz").points, bent.points)


def test_writes_refuse_to_overwrite_and_never_touch_inputs(tmp_path, bent):
    out = tmp_path / "o.vtk"
    write_shape(out, bent)
    before = out.read_bytes()
    with pytest.raises(OutputError, match="exists already; pass --force"):
        write_shape(out, bent.with_points(bent.points + 1))
    assert out.read_bytes() == before
    write_shape(out, bent.with_points(bent.points + 1), force=True)
    assert out.read_bytes() != before
    with pytest.raises(OutputError, match="refusing to write over an input"):
        write_shape(out, bent, force=True, inputs=[out])
    assert [p.name for p in tmp_path.iterdir()] == ["o.vtk"]  # no temporaries left


def test_failed_write_leaves_nothing(tmp_path):
    with pytest.raises(ShapeFileError, match="holds 3D triangle meshes"):
        write_shape(tmp_path / "c.ply", Shape(shapes.ellipse(5)))
    assert list(tmp_path.iterdir()) == []


def test_an_npz_closed_flag_of_two_values_is_refused(tmp_path):
    np.savez(tmp_path / "c.npz", points=np.random.default_rng(0).random((5, 2)), closed=np.array([True, False]))
    with pytest.raises(ShapeFileError, match=r"array 'closed' must be one true or false value; got shape \(2,\)"):
        read_shape(tmp_path / "c.npz")


def test_an_ascii_stl_with_a_word_for_a_coordinate_is_refused_in_one_line(tmp_path):
    path = tmp_path / "bad.stl"
    path.write_text("solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex a b c\nendloop\nendfacet\n"
                    "endsolid x\n")
    with pytest.raises(ShapeFileError, match="not a readable STL file") as info:
        read_shape(path)
    assert "\n" not in str(info.value)



@pytest.mark.parametrize("version, readable", [("5.1", True), ("6.0", False)])
def test_legacy_vtk_versions_up_to_5_1_are_read_and_later_ones_refused(tmp_path, version, readable):
    path = tmp_path / "m.vtk"
    write_shape(path, Shape(*shapes.icosphere(1)))
    lines = path.read_bytes().split(b"\n")
    path.write_bytes(b"\n".join([f"# vtk DataFile Version {version}".encode()] + lines[1:]))
    if readable:
        assert len(read_shape(path).points) == 42
    else:
        with pytest.raises(ShapeFileError, match="rotflow reads legacy VTK files of versions 1.0 to 5.1"):
            read_shape(path)
