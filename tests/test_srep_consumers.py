"""Files rotflow writes, read by the consumers of s-reps: shanapy's .m3d reader, VTK's active
attributes of spoke files, shanapy's own spoke-line .vtk (issue 12, items 5-7)."""

from pathlib import Path

import numpy as np
import pytest

import rotflow
from rotflow.io.m3d import read_m3d, write_m3d
from rotflow.io.medial import read_medial
from rotflow.medial import ellipsoid_model
from conftest import DATA

SREP = DATA / "srep"


# -- (a) .m3d read the way shanapy reads it --------------------------------------------------------
def _section(lines, start, stop):
    # shanapy.srep_io.getSectionDict: every line 'key = value;' split on ' = ' into exactly two parts
    return dict(line.strip(";").split(" = ") for line in lines[start:stop])


def shanapy_read_m3d(path):
    """shanapy's readSrepFromM3D step by step (it is not on PyPI): the hubs and the spokes per atom.

    Returns (rows, cols, atoms) with atoms[(r, c)] = (hub, [(u, r) up, down, crest if EndPrimitive]).
    """
    lines = [line.strip() for line in open(path)]
    figidx = lines.index("figure[0] {")
    coloridx = lines.index("color {")
    endidx = lines.index("}", coloridx)
    figparams = _section(lines, figidx + 1, coloridx)
    rows, cols = int(figparams["numRows"]), int(figparams["numColumns"])
    atoms = {}
    primidx = endidx + 1
    for r in range(rows):
        for c in range(cols):
            endprimidx = lines.index("}", primidx)
            d = _section(lines, primidx + 1, endprimidx)
            hub = np.array([float(d[k]) for k in "xyz"])
            spokes = [(np.array([float(d[f"u{ax}[{k}]"]) for ax in "xyz"]), float(d[f"r[{k}]"])) for k in (0, 1)]
            if d["type"] == "EndPrimitive":
                spokes.append((np.array([float(d[f"u{ax}[2]"]) for ax in "xyz"]), float(d["r[2]"])))
            atoms[(r, c)] = (hub, spokes)
            primidx = endprimidx + 1
    return rows, cols, atoms


def _check_shanapy_reads(path, model):
    text = path.read_text()
    assert text.startswith("pabloVersion = ") and "coordSystem {" in text
    rows, cols, atoms = shanapy_read_m3d(path)
    assert (rows, cols) == model.grid
    crest_of = {int(a): k for k, a in enumerate(model.crest_atoms)}
    for (r, c), (hub, spokes) in atoms.items():
        i = r * cols + c
        np.testing.assert_array_equal(hub, model.hubs[i])
        want = [(model.up_dirs[i], model.up_lengths[i]), (model.down_dirs[i], model.down_lengths[i])]
        if i in crest_of:
            want.append((model.crest_dirs[crest_of[i]], model.crest_lengths[crest_of[i]]))
        assert len(spokes) == len(want), (r, c)
        for (u, l), (u0, l0) in zip(spokes, want):
            np.testing.assert_array_equal(u, u0)
            assert l == l0


@pytest.mark.parametrize("source", ["hippo-3x8/header.xml", "ellipsoid-5x5/header.xml", "synthetic",
                                    "ellipsoid-refined/ellipsoid.m3d"])
def test_m3d_has_the_pablo_header_shanapy_needs(tmp_path, source):
    model = ellipsoid_model(3, 5) if source == "synthetic" else read_medial(SREP / source)
    path = tmp_path / "model.m3d"
    write_m3d(path, model)
    _check_shanapy_reads(path, model)
    back = read_m3d(path)
    assert back.layout == "lattice" and back.grid == model.grid


def test_m3d_colour_of_a_legacy_header_is_kept(tmp_path):
    model = read_medial(SREP / "hippo-3x8" / "header.xml")
    write_m3d(tmp_path / "h.m3d", model)
    fig = read_m3d(tmp_path / "h.m3d").meta["m3d_figure"]
    assert fig["color"] == {k: model.meta["color"][k] for k in ("blue", "green", "red")}


def test_m3d_of_a_radial_srep_json_model(tmp_path):
    model = read_medial(SREP / "reordered_srep.srep.json")
    path = tmp_path / "radial.m3d"
    write_m3d(path, model, radial=True)
    _check_shanapy_reads(path, model)
    back = read_m3d(path)
    assert back.layout == "radial" and back.grid == model.grid
    np.testing.assert_array_equal(back.crest_atoms, model.crest_atoms)
    for name in ("hubs", "up_dirs", "up_lengths", "down_dirs", "down_lengths", "crest_dirs", "crest_lengths"):
        np.testing.assert_array_equal(getattr(back, name), getattr(model, name), err_msg=name)
    write_m3d(tmp_path / "again.m3d", back)  # read back as radial, it writes as radial without asking
    assert read_m3d(tmp_path / "again.m3d").layout == "radial"


# -- (b) active attributes of written spoke .vtp files ----------------------------------------------
def _active(path):
    import vtk

    reader = vtk.vtkXMLPolyDataReader()
    reader.SetFileName(str(path))
    reader.Update()
    pd = reader.GetOutput().GetPointData()
    s, v = pd.GetScalars(), pd.GetVectors()
    return (s.GetName() if s else None), (v.GetName() if v else None)


ORIGINALS = sorted(p for p in SREP.glob("*/*.vtp") if "corrupt" not in p.parent.name)


def test_original_spoke_files_have_these_active_attributes():
    assert ORIGINALS
    for p in ORIGINALS:
        assert _active(p) == ("spokeLength", "spokeDirection"), p


@pytest.mark.parametrize("binary", [True, False])
@pytest.mark.parametrize("source", ["hippo-3x8/header.xml", "ellipsoid-refined/refined_header.xml", "synthetic"])
def test_written_spoke_files_keep_the_active_attributes(tmp_path, source, binary):
    import pyvista as pv

    from rotflow.io.srep_legacy import write_legacy

    model = ellipsoid_model(3, 5) if source == "synthetic" else read_medial(SREP / source)
    write_legacy(tmp_path / "m.xml", model, binary=binary)
    for kind in ("up", "down", "crest"):
        path = tmp_path / f"m-{kind}.vtp"
        assert _active(path) == ("spokeLength", "spokeDirection"), kind
        mesh = pv.read(path)
        assert mesh.point_data.active_scalars_name == "spokeLength"
        assert mesh.point_data.active_vectors_name == "spokeDirection"
    if source != "synthetic":  # the same as the original file beside the header
        folder = (SREP / source).parent
        orig = {"up": "up.vtp", "down": "down.vtp", "crest": "crest.vtp"}
        if "refined" in source:
            orig = {"up": "refined_up.vtp", "down": "refined_down.vtp", "crest": "crest.vtp"}
        for kind, name in orig.items():
            assert _active(tmp_path / f"m-{kind}.vtp") == _active(folder / name)


# -- (c) shanapy's own s-rep files: one .vtk of spokes as 2-point lines ----------------------------
SHANAPY = sorted((SREP / "shanapy").glob("*/*.vtk"))
# the whole two-group cohort (110 s-reps, 1.4 MB), copied into the project (tests/data/SOURCES.md)
COHORT = DATA / "cohorts" / "srep-twist"


def _round_trip(src, tmp):
    import pyvista as pv

    from rotflow.io.srep_shanapy import read_shanapy, write_shanapy

    a = read_shanapy(src)
    assert a.layout == "radial" and a.grid == (24, 3)
    out = tmp / f"{src.parent.name}-{src.name}"
    write_shanapy(out, a)
    b = read_shanapy(out)
    assert b.grid == a.grid and np.array_equal(b.crest_atoms, a.crest_atoms)
    for name in ("hubs", "up_dirs", "up_lengths", "down_dirs", "down_lengths", "crest_dirs", "crest_lengths", "crest_bases"):
        assert np.array_equal(getattr(b, name), getattr(a, name)), (src, name)
    orig, back = pv.read(src), pv.read(out)
    assert back.n_points == orig.n_points == 336 and back.n_cells == back.n_lines == orig.n_lines == 168
    assert np.array_equal(back.lines, orig.lines)
    assert back.points.dtype == orig.points.dtype and np.array_equal(back.points, orig.points)
    return out


@pytest.mark.parametrize("src", SHANAPY, ids=lambda p: f"{p.parent.name}/{p.stem}")
def test_shanapy_sample_round_trip(tmp_path, src):
    out = _round_trip(src, tmp_path)
    _same_but_provenance(out, src)


def _same_but_provenance(out, src, command="python API"):
    """shanapy's float32 ascii, written back to the same file but for rotflow's header line and its
    provenance (the field data rotflow_version and rotflow_command, which VTK's reader reads)."""
    import pyvista as pv

    lines = out.read_bytes().split(b"\n")
    assert lines[1] == b"rotflow %s output" % rotflow.__version__.encode() and lines[4] == b"FIELD FieldData 2"
    assert lines[5] == b"rotflow_version 1 1 string" and lines[8] == b"rotflow_command 1 1 string"
    fd = pv.read(out).field_data
    assert fd["rotflow_version"].tolist() == [rotflow.__version__] and fd["rotflow_command"].tolist() == [command]
    orig = src.read_bytes().split(b"\n")
    assert lines[:1] + lines[2:4] + lines[11:] == orig[:1] + orig[2:]


def test_shanapy_layout_of_the_model():
    from rotflow.io.srep_shanapy import read_shanapy

    m = read_shanapy(SHANAPY[0])
    lines, s = m.grid
    np.testing.assert_array_equal(m.crest_atoms, np.arange(lines) * s + s - 1)
    hubs = m.hubs.reshape(lines, s, 3)
    for l in range(1, lines // 2):  # lines l and L - l share their spine point
        np.testing.assert_allclose(hubs[l, 0], hubs[lines - l, 0], atol=1e-4)
    np.testing.assert_allclose(m.crest_bases, m.hubs[m.crest_atoms], atol=1e-4)


def test_shanapy_vtk_told_apart_from_mesh_vtk(tmp_path):
    from rotflow.io import ShapeFileError
    from rotflow.io.medial import is_medial_path, medial_format

    assert medial_format(SHANAPY[0]) == ".vtk" and is_medial_path(SHANAPY[0])
    meshes = [DATA / "caudate" / "caudate_a.vtk", sorted((DATA / "bent").glob("*.vtk"))[0]]
    for mesh in meshes:
        assert medial_format(mesh) is None and not is_medial_path(mesh)
        with pytest.raises(ShapeFileError, match="not a shanapy s-rep"):
            read_medial(mesh)
    assert medial_format(tmp_path / "missing.vtk") is None
    # lines that are not the 2-point spokes in point order: a mesh
    import pyvista as pv

    from rotflow.io.vtk import save_polydata

    m = pv.read(SHANAPY[0])
    save_polydata(pv.PolyData(np.asarray(m.points), lines=np.r_[3, 0, 1, 2]), tmp_path / "poly.vtk", binary=False)
    assert medial_format(tmp_path / "poly.vtk") is None
    # the right cells but the bases of up and down differ: no layout
    p = np.asarray(m.points, dtype=np.float64).copy()
    p[144] += 1.0
    save_polydata(pv.PolyData(p, lines=np.asarray(m.lines)), tmp_path / "moved.vtk", binary=False)
    assert medial_format(tmp_path / "moved.vtk") is None
    with pytest.raises(ShapeFileError, match="fit no layout"):
        read_medial(tmp_path / "moved.vtk")


def test_shanapy_through_read_medial_and_write_medial(tmp_path):
    from rotflow.io import ShapeFileError
    from rotflow.io.medial import write_medial

    a = read_medial(SHANAPY[0])
    write_medial(tmp_path / "a.vtk", a)
    _same_but_provenance(tmp_path / "a.vtk", SHANAPY[0])
    # a radial .srep.json model as a shanapy file (new models: binary float64, exact)
    j = read_medial(SREP / "reordered_srep.srep.json")
    write_medial(tmp_path / "j.vtk", j)
    back = read_medial(tmp_path / "j.vtk")
    assert back.grid == j.grid
    for name in ("hubs", "up_lengths", "down_lengths", "crest_lengths", "crest_bases"):
        np.testing.assert_allclose(getattr(back, name), getattr(j, name), rtol=0, atol=1e-12, err_msg=name)
    with pytest.raises(ShapeFileError, match="radial layout"):
        write_medial(tmp_path / "lattice.vtk", ellipsoid_model(3, 5))


def test_shanapy_pair_on_the_command_line(tmp_path, capsys):
    from rotflow.cli.main import main
    from rotflow.medial import MedialFlow

    src, dst = SREP / "shanapy" / "control" / "top_srep_twist0.vtk", SREP / "shanapy" / "bent" / "top_srep_twist0.vtk"
    code = main(["interpolate", str(src), str(dst), "-o", str(tmp_path / "series"), "--steps", "3", "-q"])
    assert code == 0, capsys.readouterr().err
    mid = read_medial(tmp_path / "series" / "top_srep_twist0_001.vtk")
    flow = MedialFlow(read_medial(src), read_medial(dst))
    # shanapy's float32 ascii would round the model at t = 0.5 to 6 digits: written exact instead
    assert mid.meta["points_dtype"] == "float64" and mid.meta["binary"]
    np.testing.assert_allclose(mid.hubs, flow.model(0.5).hubs, rtol=0, atol=1e-12)
    first = tmp_path / "series" / "top_srep_twist0_000.vtk"  # t = 0 is the source itself: its own form
    _same_but_provenance(first, src, "rotflow interpolate " + " ".join([str(src), str(dst), "-o", str(tmp_path / "series"),
                                                                        "--steps", "3", "-q"]))


def test_shanapy_cohort_round_trip(tmp_path):
    files = sorted(COHORT.glob("*/*.vtk"))
    assert len(files) == 110 and {f.parent.name for f in files} == {"bent", "control"}
    for f in files:
        _round_trip(f, tmp_path)
