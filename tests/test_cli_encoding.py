"""VTK, PLY and STL outputs are written in SOURCE's encoding by default; --ascii / --binary choose.

Each output is checked twice: its bytes say the encoding (the legacy header line, the .vtp
arrays' ``format``, the PLY ``format`` line, binary STL's exact size), and its values, read back
by the consumers' libraries (pyvista/VTK, meshio, trimesh), are the flow's positions to the
precision the encoding keeps: every bit but for binary STL (float32). Legacy ASCII .vtk keeps every
bit too since rotflow sets the writer's precision to 17 digits (VTK's default, 11, does not).
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from rotflow import flow_between, shapes
from rotflow.cli.main import main
from rotflow.io import Shape, read_shape, write_shape
from rotflow.so3 import matrix_from_axis_angle

FORMATS = (".vtk", ".vtp", ".ply", ".stl")
#: Relative precision of each (format, binary): 0 is every bit (the API's own rounding allowed).
PRECISION = {(".vtk", False): 0, (".vtk", True): 0, (".vtp", False): 0, (".vtp", True): 0,
             (".ply", False): 0, (".ply", True): 0, (".stl", False): 0, (".stl", True): 1e-6}


def _pair(tmp_path, fmt, binary):
    """Two corresponding meshes with full-precision coordinates, written in ``fmt`` and one encoding."""
    points, faces = shapes.icosphere(2)
    rng = np.random.default_rng(7)
    a = points * [3.1, 2.2, 1.7] + rng.normal(scale=1e-3, size=points.shape) + [10.0, -20.0, 5.0]
    b = a @ matrix_from_axis_angle([1, 2, 3], 0.9).T * 1.3 + [1.0, 2.0, 3.0]
    src, tgt = tmp_path / f"a{fmt}", tmp_path / f"b{fmt}"
    write_shape(src, Shape(a, faces), binary=binary)
    write_shape(tgt, Shape(b, faces), binary=binary)
    return src, tgt


def file_is_binary(path) -> bool:
    """The encoding a file's bytes say (not what rotflow's reader records)."""
    data = path.read_bytes()
    fmt = path.suffix.lower()
    if fmt == ".vtk":
        line = data.split(b"\n")[2].strip()
        assert line in (b"ASCII", b"BINARY")
        return line == b"BINARY"
    if fmt == ".vtp":
        m = re.search(rb'<Points>\s*<DataArray[^>]*format="(\w+)"', data)
        assert m is not None and m.group(1) in (b"ascii", b"appended", b"binary")
        return m.group(1) != b"ascii"
    if fmt == ".ply":
        m = re.search(rb"^format (\w+)", data, re.MULTILINE)
        return m.group(1) != b"ascii"
    n = int.from_bytes(data[80:84], "little")
    binary = len(data) == 84 + 50 * n
    assert binary or (data.startswith(b"solid") and b"facet normal" in data and b"vertex" in data)
    return binary


def read_back(path):
    """Points and triangles as the consumers read them (STL: the triangles' corners, in order)."""
    fmt = path.suffix.lower()
    if fmt in (".vtk", ".vtp"):
        import pyvista as pv

        mesh = pv.read(path)
        return np.asarray(mesh.points, dtype=np.float64), mesh.faces.reshape(-1, 4)[:, 1:]
    if fmt == ".ply":
        import meshio

        m = meshio.read(path)
        return np.asarray(m.points, dtype=np.float64), m.cells_dict["triangle"]
    import trimesh

    m = trimesh.load(path, file_type="stl", process=False, force="mesh")
    return np.asarray(m.vertices, dtype=np.float64), np.asarray(m.faces)


def _expected(src, tgt, t):
    a, b = read_shape(src), read_shape(tgt)
    return flow_between(a.points, b.points, faces=a.faces).positions(t), a.faces


def _check_values(path, expected, faces, precision):
    points, got_faces = read_back(path)
    scale = np.abs(expected).max()
    if path.suffix.lower() == ".stl":  # the corners of each triangle
        np.testing.assert_allclose(points[got_faces], expected[faces], rtol=0, atol=max(precision, 1e-12) * scale)
    else:
        np.testing.assert_array_equal(got_faces, faces)
        np.testing.assert_allclose(points, expected, rtol=0, atol=max(precision, 1e-12) * scale)
    return np.abs((points[got_faces] if path.suffix.lower() == ".stl" else points) -
                  (expected[faces] if path.suffix.lower() == ".stl" else expected)).max() / scale


@pytest.mark.parametrize("fmt", FORMATS)
@pytest.mark.parametrize("source_binary", [False, True])
@pytest.mark.parametrize("option", [None, "--ascii", "--binary"])
def test_one_time_file_in_source_encoding_or_the_option(tmp_path, capsys, fmt, source_binary, option):
    src, tgt = _pair(tmp_path, fmt, source_binary)
    assert file_is_binary(src) == source_binary  # the inputs really are of that encoding
    out = tmp_path / f"mid{fmt}"
    code = main(["interpolate", str(src), str(tgt), "--times", "0.5", "-o", str(out), "-q"] + ([option] if option else []))
    assert code == 0, capsys.readouterr().err
    binary = source_binary if option is None else option == "--binary"
    assert file_is_binary(out) == binary
    expected, faces = _expected(src, tgt, 0.5)
    error = _check_values(out, expected, faces, PRECISION[fmt, binary])
    if PRECISION[fmt, binary]:  # the lossy encodings really lose: the stated precision is the right one
        assert error > PRECISION[fmt, binary] / 1000


@pytest.mark.parametrize("source", [(".vtk", False), (".vtp", True), (".ply", True), (".stl", False)])
@pytest.mark.parametrize("fmt", [".vtk", ".vtp", ".ply", ".stl"])
def test_folders_follow_the_family_of_the_source(tmp_path, capsys, source, fmt):
    """.vtk and .vtp are one family; across families the writer's own default holds (binary VTK,
    ASCII PLY and STL)."""
    src, tgt = _pair(tmp_path, *source)
    out = tmp_path / "frames"
    code = main(["interpolate", str(src), str(tgt), "--steps", "3", "-o", str(out), "--format", fmt, "-q"])
    assert code == 0, capsys.readouterr().err
    family = {".vtk": "vtk", ".vtp": "vtk", ".ply": "ply", ".stl": "stl"}
    binary = source[1] if family[source[0]] == family[fmt] else fmt in (".vtk", ".vtp")
    files = sorted(out.glob(f"*{fmt}"))
    assert len(files) == 3 and all(file_is_binary(f) == binary for f in files)
    expected, faces = _expected(src, tgt, 1.0)
    _check_values(files[-1], expected, faces, PRECISION[fmt, binary])


@pytest.mark.parametrize("option", [None, "--ascii", "--binary"])
def test_pvd_steps(tmp_path, capsys, option):
    import pyvista as pv

    src, tgt = _pair(tmp_path, ".vtk", False)  # an ASCII source: binary .vtp steps all the same, unless --ascii
    out = tmp_path / "series.pvd"
    code = main(["interpolate", str(src), str(tgt), "--times", "0,0.25,1", "-o", str(out), "-q"] + ([option] if option else []))
    assert code == 0, capsys.readouterr().err
    steps = sorted((tmp_path / "series").glob("*.vtp"))
    assert len(steps) == 3 and all(file_is_binary(f) == (option != "--ascii") for f in steps)
    reader = pv.get_reader(out)
    reader.set_active_time_value(0.25)
    block = reader.read()
    mesh = block[0] if isinstance(block, pv.MultiBlock) else block
    expected, faces = _expected(src, tgt, 0.25)
    np.testing.assert_allclose(np.asarray(mesh.points), expected, rtol=0, atol=1e-12 * np.abs(expected).max())
    assert np.asarray(mesh.point_data["displacement"]).shape == (len(expected), 3)


def test_the_lossy_choices_are_noted_and_the_others_are_not(tmp_path, capsys):
    src, tgt = _pair(tmp_path, ".vtk", True)
    for out, option, says in [("m.vtk", "--ascii", None), ("m.stl", "--binary", "float32"),
                              ("m.vtp", "--ascii", None), ("m.ply", "--binary", None), ("n.vtk", "--binary", None)]:
        code = main(["interpolate", str(src), str(tgt), "--times", "0.5", "-o", str(tmp_path / out), option])
        err = capsys.readouterr().err
        assert code == 0, err
        notes = [line for line in err.splitlines() if line.startswith("rotflow: note:") and "STL stores every" not in line]
        if says is None:
            assert notes == [], (out, option, err)
        else:
            assert len(notes) == 1 and says in notes[0] and out in notes[0], (out, option, err)


def _refused(capsys, argv, says):
    code = main(argv)
    err = capsys.readouterr().err
    assert code == 2 and says in err and len(err.strip().splitlines()) == 1, err


def test_the_options_are_refused_where_the_output_has_one_encoding(tmp_path, capsys):
    src, tgt = _pair(tmp_path, ".vtk", True)
    pair = ["interpolate", str(src), str(tgt)]
    for out in ("s.npz", "s.gif", "s.html", "s.png"):
        _refused(capsys, pair + ["-o", str(tmp_path / out), "--ascii"], f"--ascii: chooses the encoding of .ply, .stl, .vtk, .vtp")
    _refused(capsys, ["view", str(src), str(tgt), "-o", str(tmp_path / "v.html"), "--binary"], "--binary: chooses")
    _refused(capsys, pair + ["-o", str(tmp_path / "f"), "--format", ".obj", "--binary"], "is a folder of .obj files")
    _refused(capsys, pair + ["-o", str(tmp_path / "one.off"), "--times", "0.5", "--ascii"], "is a .off output")
    csv_a, csv_b = tmp_path / "a.csv", tmp_path / "b.csv"
    write_shape(csv_a, Shape(shapes.ellipse(20)))
    write_shape(csv_b, Shape(shapes.bend(shapes.ellipse(20), 0.4)))
    _refused(capsys, ["interpolate", str(csv_a), str(csv_b), "-o", str(tmp_path / "g"), "--ascii"], "is a folder of .csv files")
    _refused(capsys, pair + ["-o", str(tmp_path / "h"), "--ascii", "--binary"], "not allowed with argument")
    srep = Path(__file__).parent / "data" / "srep" / "shanapy"
    medial = ["interpolate", str(srep / "control" / "top_srep_twist0.vtk"), str(srep / "bent" / "top_srep_twist0.vtk")]
    _refused(capsys, medial + ["-o", str(tmp_path / "m.pvd"), "--ascii"], "m.pvd is a .pvd output of medial models")
    _refused(capsys, medial + ["-o", str(tmp_path / "m"), "--binary"], "is a folder of medial models")
    assert not any(p.name in ("f", "g", "h", "s.npz", "one.off", "m.pvd", "m") for p in tmp_path.iterdir())  # nothing written


def test_the_library_keyword_and_the_recorded_encoding(tmp_path):
    from rotflow.io import ShapeFileError
    from rotflow.io.series import write_folder

    points, faces = shapes.icosphere(1)
    for fmt in FORMATS:
        for binary in (False, True):
            path = write_shape(tmp_path / f"{int(binary)}{fmt}", Shape(points, faces), binary=binary)
            assert file_is_binary(path) == binary
            family = {".vtp": "vtk"}.get(fmt, fmt[1:])
            assert read_shape(path).meta["encoding"] == {family: "binary" if binary else "ascii"}
    with pytest.raises(ShapeFileError, match="one encoding"):
        write_shape(tmp_path / "x.csv", Shape(shapes.ellipse(8)), binary=True)
    with pytest.raises(ShapeFileError, match="text only|one encoding"):
        write_shape(tmp_path / "x.obj", Shape(points, faces), binary=False)
    start = read_shape(tmp_path / "0.vtk")  # ASCII: a folder of it is ASCII unless told
    flow = flow_between(start.points, start.points * 2, faces=faces)
    write_folder(tmp_path / "asis", start, flow, [0.0, 1.0], fmt=".vtp")
    write_folder(tmp_path / "told", start, flow, [0.0, 1.0], fmt=".vtp", binary=True)
    assert [file_is_binary(f) for f in sorted((tmp_path / "asis").glob("*.vtp"))] == [False, False]
    assert [file_is_binary(f) for f in sorted((tmp_path / "told").glob("*.vtp"))] == [True, True]


def test_a_batch_row_may_choose_the_encoding(tmp_path):
    from rotflow.cli.batch import read_manifest
    from rotflow.errors import InputError

    manifest = tmp_path / "pairs.csv"
    manifest.write_text("source,target,output,options\na.vtk,b.vtk,o1,--ascii\na.vtk,b.vtk,o2,--binary\na.vtk,b.vtk,o3,\n")
    assert [r["options"]["binary"] for r in read_manifest(manifest)] == [False, True, None]
    manifest.write_text("source,target,output,options\na.vtk,b.vtk,o1,--ascii --binary\n")
    with pytest.raises(InputError, match="not allowed with"):
        read_manifest(manifest)


def test_legacy_ascii_with_vtk_s_default_precision_would_lose_digits(tmp_path):
    """Why rotflow sets the legacy writer's precision: VTK's default (11 digits) does not read back."""
    from vtkmodules.vtkIOLegacy import vtkPolyDataWriter

    from rotflow.io.vtk import legacy_ascii_digits, polydata

    points = np.array([[np.pi, np.e, 1 / 3], [1e-7 * np.pi, 2.0, 3.0], [1.0, 1e5 / 7, 0.1]])
    mesh = polydata(Shape(points, np.array([[0, 1, 2]])))
    w = vtkPolyDataWriter()
    w.SetInputData(mesh)
    w.SetFileTypeToASCII()
    w.WriteToOutputStringOn()
    w.Write()
    (tmp_path / "default.vtk").write_text(w.GetOutputStdString())
    assert not np.array_equal(read_shape(tmp_path / "default.vtk").points, points)
    write_shape(tmp_path / "ours.vtk", Shape(points, np.array([[0, 1, 2]])), binary=False)
    assert legacy_ascii_digits() == 17 and file_is_binary(tmp_path / "ours.vtk") is False
    np.testing.assert_array_equal(read_back(tmp_path / "ours.vtk")[0], points)
