"""Files rotflow writes, read by the consumers of s-reps: shanapy's .m3d reader, VTK's active
attributes of spoke files, shanapy's own spoke-line .vtk (issue 12, items 5-7)."""

import numpy as np
import pytest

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
