"""The .pvd series of a medial interpolation holds, per time, the implied boundary and the spokes."""

from pathlib import Path
from xml.etree import ElementTree as ET

import numpy as np
import pytest

from rotflow.cli.main import main
from rotflow.io.medial import read_medial
from rotflow.medial import MedialFlow
from rotflow.medial.boundary import boundary_mesh

pv = pytest.importorskip("pyvista")

SREP = Path(__file__).parent / "data" / "srep"
PAIRS = {
    "lattice": (SREP / "ellipsoid-5x5" / "header.xml", SREP / "hippocampus-5x5" / "header.xml"),
    "radial": (SREP / "shanapy" / "control" / "top_srep_twist0.vtk", SREP / "shanapy" / "bent" / "top_srep_twist0.vtk"),
}


def _expected(model):
    bases = np.concatenate([model.hubs, model.hubs, model.crest_bases])
    dirs = np.concatenate([model.up_dirs, model.down_dirs, model.crest_dirs])
    lengths = np.concatenate([model.up_lengths, model.down_lengths, model.crest_lengths])
    tips = np.concatenate([model.up_ends(), model.down_ends(), model.crest_ends()])
    return bases, dirs, lengths, tips


@pytest.mark.parametrize("kind", sorted(PAIRS))
def test_pvd_has_boundary_and_spokes_per_time(kind, tmp_path, capsys):
    src, dst = PAIRS[kind]
    out = tmp_path / "m.pvd"
    code = main(["interpolate", str(src), str(dst), "-o", str(out), "--steps", "5", "-q"])
    assert code == 0, capsys.readouterr().err
    flow = MedialFlow(read_medial(src), read_medial(dst))
    times = [0.0, 0.25, 0.5, 0.75, 1.0]
    _, faces = boundary_mesh(flow.model0)
    # the collection: two datasets per time, part 0 the boundary, part 1 the spokes, named
    entries = ET.parse(out).getroot().find("Collection").findall("DataSet")
    assert [(float(e.get("timestep")), e.get("part"), e.get("name")) for e in entries] == [
        (t, p, n) for t in times for p, n in (("0", "boundary"), ("1", "spokes"))]
    reader = pv.PVDReader(str(out))
    assert reader.time_values == times
    for k, t in enumerate(times):
        reader.set_active_time_point(k)
        blocks = reader.read()
        assert len(blocks) == 2
        boundary, spokes = blocks[0], blocks[1]
        model = flow.model(t)
        bases, dirs, lengths, tips = _expected(model)
        # the boundary as before: the implied boundary mesh with the series' point data
        np.testing.assert_allclose(boundary.points, flow.boundary(t), rtol=0, atol=1e-12)
        np.testing.assert_array_equal(boundary.regular_faces, faces)
        assert "displacement" in boundary.point_data and "velocity" in boundary.point_data
        # the spokes: one line cell per spoke, base then tip
        n_spokes = 2 * model.n_atoms + len(model.crest_atoms)
        assert spokes.n_cells == n_spokes and spokes.n_points == 2 * n_spokes
        cells = spokes.lines.reshape(-1, 3)
        np.testing.assert_array_equal(cells, np.c_[np.full(n_spokes, 2), np.arange(0, 2 * n_spokes, 2), np.arange(1, 2 * n_spokes, 2)])
        np.testing.assert_allclose(spokes.points[cells[:, 1]], bases, rtol=0, atol=1e-12)
        np.testing.assert_allclose(spokes.points[cells[:, 2]], tips, rtol=0, atol=1e-12)
        # the tips are the implied boundary's points, in its order
        np.testing.assert_allclose(spokes.points[cells[:, 2]], boundary.points, rtol=0, atol=1e-12)
        np.testing.assert_allclose(spokes.cell_data["spokeLength"], lengths, rtol=1e-15)
        np.testing.assert_allclose(spokes.cell_data["spokeDirection"], dirs, rtol=0, atol=1e-15)
        assert spokes.cell_data.active_scalars_name == "spokeLength"
        assert spokes.cell_data.active_vectors_name == "spokeDirection"
        np.testing.assert_array_equal(spokes.cell_data["spokeKind"], np.repeat([0, 1, 2], [model.n_atoms, model.n_atoms, len(model.crest_atoms)]))
    # pv.read of the .pvd gives the first time's two blocks too
    first = pv.read(out)
    assert len(first) == 2 and first[1].n_cells == spokes.n_cells


def test_spoke_files_active_attributes_as_vtk_reads_them(tmp_path, capsys):
    from vtkmodules.vtkIOXML import vtkXMLPolyDataReader

    src, dst = PAIRS["lattice"]
    assert main(["interpolate", str(src), str(dst), "-o", str(tmp_path / "m.pvd"), "--steps", "2", "-q"]) == 0
    files = sorted((tmp_path / "m").glob("m_spokes_*.vtp"))
    assert len(files) == 2
    for f in files:
        r = vtkXMLPolyDataReader()
        r.SetFileName(str(f))
        r.Update()
        data = r.GetOutput().GetCellData()
        assert data.GetScalars().GetName() == "spokeLength" and data.GetVectors().GetName() == "spokeDirection"
        assert r.GetOutput().GetNumberOfLines() == 2 * 25 + 16
