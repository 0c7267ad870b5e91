"""The series writers of rotflow.io.series on small flows: the files each writes and what they hold."""

from __future__ import annotations

import os

import numpy as np

from rotflow import RotationalFlow, shapes, so2
from rotflow.io import Shape
from rotflow.io.series import write_folder, write_medial_pvd, write_medial_series, write_npz_series, write_pvd
from rotflow.medial import MedialFlow, bend_model, ellipsoid_model
from rotflow.medial.flow import medial_flows


def _quarter_turn():
    start = shapes.ellipse(8)
    quarter = so2.matrix_from_angle(np.pi / 2)
    return start, quarter, RotationalFlow(start, np.eye(2), start @ quarter.T, quarter)


def test_write_folder(tmp_path):
    start, _, flow = _quarter_turn()
    out = write_folder(tmp_path / "turn", Shape(start, path="ellipse.csv"), flow, [0.0, 0.5, 1.0], fmt=".csv")
    assert sorted(os.listdir(out)) == ['.rotflow-output.json', 'ellipse_000.csv', 'ellipse_001.csv', 'ellipse_002.csv', 'times.csv']
    assert (out / "times.csv").read_text().splitlines()[1] == "0,0.0,ellipse_000.csv"


def test_write_pvd(tmp_path):
    start, _, flow = _quarter_turn()
    out = write_pvd(tmp_path / "turn.pvd", Shape(start), flow, [0.0, 0.5, 1.0])
    assert sorted(os.listdir(tmp_path)) == ["turn", "turn.pvd"]
    assert sorted(os.listdir(tmp_path / "turn"))[1:] == ["turn_000.vtp", "turn_001.vtp", "turn_002.vtp"]
    assert out.read_text().count('<DataSet timestep="0.5"') == 1


def test_write_npz_series(tmp_path):
    start, quarter, flow = _quarter_turn()
    out = write_npz_series(tmp_path / "turn.npz", Shape(start), flow, [0.0, 0.5, 1.0], dtype=np.float32)
    with np.load(out) as series:
        assert {key: series[key].shape for key in series.files} == {
            'positions': (3, 8, 2), 'frames': (3, 8, 2, 2), 'times': (3,), 'closed': (), 'rotflow_version': (),
            'rotflow_command': ()}
        assert np.allclose(series["positions"][-1], start @ quarter.T, atol=1e-6)
        assert str(series["rotflow_command"]) == "python API"


def test_write_medial_series(tmp_path):
    a = ellipsoid_model(3, 5)
    flow = medial_flows(a, bend_model(a, 0.3), methods=("rotational",))["rotational"]
    steps = []
    write_medial_series(tmp_path / "s", flow, [0.0, 1.0], fmt=".m3d", stem="m", progress=steps.append)
    assert steps == [1, 1]  # one step a model written
    assert sorted(p.name for p in (tmp_path / "s").iterdir()) == [
        'm_000.m3d', 'm_000_boundary.vtp', 'm_001.m3d', 'm_001_boundary.vtp', 'times.csv']


def test_write_medial_pvd(tmp_path):
    import pyvista as pv

    a = ellipsoid_model(3, 5)
    out = write_medial_pvd(tmp_path / "m.pvd", MedialFlow(a, bend_model(a, 0.3)), [0.0, 0.5, 1.0])
    reader = pv.get_reader(out)
    reader.set_active_time_value(0.5)
    boundary, spokes = reader.read()
    assert (reader.time_values, boundary.n_points, spokes.n_cells) == ([0.0, 0.5, 1.0], 42, 42)


def test_velocity_is_the_closed_form():
    from rotflow import StraightFlow
    from rotflow.io.series import velocity

    flow = StraightFlow([[0.0, 0.0]], np.eye(2), [[2.0, 0.0]], np.eye(2))
    assert (velocity(flow, 0.0).round(9).tolist(), velocity(flow, 0.5).round(9).tolist()) == ([[2.0, 0.0]], [[2.0, 0.0]])


def test_step_point_data_interpolates_the_source_arrays_towards_the_target():
    from rotflow import StraightFlow
    from rotflow.io.series import step_point_data

    eye = np.tile(np.eye(2), (2, 1, 1))
    flow = StraightFlow([[0.0, 0.0], [1.0, 0.0]], eye, [[0.0, 2.0], [1.0, 2.0]], eye)
    a = Shape(flow.positions(0.0), point_data={"heat": np.array([0.0, 1.0])})
    b = Shape(flow.positions(1.0), point_data={"heat": np.array([2.0, 3.0])})
    data = step_point_data(a, flow, 0.25, target=b)
    assert sorted(data) == ['angle', 'displacement', 'frame_e1', 'frame_e2', 'heat', 'velocity']
    assert (data["heat"].tolist(), data["displacement"][0].tolist()) == ([0.5, 1.5], [0.0, 0.5, 0.0])


def test_spoke_polydata():
    from rotflow.io.series import spoke_polydata

    model = ellipsoid_model(3, 5)
    spokes = spoke_polydata(model)
    assert (spokes.n_cells, spokes.n_points, spokes.cell_data.active_scalars_name, spokes.cell_data.active_vectors_name) == (
        42, 84, 'spokeLength', 'spokeDirection')
    # each line cell is one spoke: from its base to its tip, the tip its length along its direction
    ends = np.array([spokes.points[spokes.get_cell(c).point_ids] for c in range(spokes.n_cells)])
    bases = np.concatenate([model.hubs, model.hubs, model.crest_bases])
    np.testing.assert_allclose(ends[:, 0], bases, atol=1e-12)
    np.testing.assert_allclose(ends[:, 1] - ends[:, 0], spokes.cell_data["spokeDirection"] * spokes.cell_data["spokeLength"][:, None],
                               atol=1e-12)
