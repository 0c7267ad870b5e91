"""Series outputs read back with VTK: point data true at every time, ParaView's .series and time
values, and 3D Slicer's SPACE tag (issue 12, items 2 and 4)."""

from __future__ import annotations

import json
import warnings
from xml.etree import ElementTree as ET

import numpy as np
import pytest

pv = pytest.importorskip("pyvista")

from conftest import DATA  # noqa: E402
from rotflow import flow_between, so3  # noqa: E402
from rotflow.cli.main import main  # noqa: E402
from rotflow.frames import mesh_normals  # noqa: E402
from rotflow.io import Shape, read_shape  # noqa: E402
from rotflow.io.series import VELOCITY_STEP, write_folder, write_pvd  # noqa: E402

A = DATA / "bent" / "g01_bent00.vtk"
B = DATA / "bent" / "g01_bent05.vtk"
TIMES = [0.0, 0.25, 0.5, 0.75, 1.0]


def _slicer_copy(src, dst, space="RAS"):
    """A copy of a legacy test mesh with Slicer's header line."""
    lines = src.read_bytes().split(b"\n")
    lines[1] = f"3D Slicer output. SPACE={space}".encode()
    dst.write_bytes(b"\n".join(lines))
    return dst


@pytest.fixture(scope="module")
def pair():
    a, b = read_shape(A), read_shape(B)
    flow = flow_between(a.points, b.points, faces=a.faces)
    rng = np.random.default_rng(0)
    n = len(a.points)
    a.point_data = {"Normals": mesh_normals(a.points, a.faces).astype(np.float32), "thickness": rng.random(n),
                    "only_source": rng.random(n), "label": np.arange(n)}
    b.point_data = {"Normals": mesh_normals(b.points, b.faces).astype(np.float32), "thickness": rng.random(n),
                    "label": np.arange(n), "only_target": rng.random(n)}
    return a, b, flow


def _central(flow, t, h=VELOCITY_STEP):
    if t - h < 0:
        return (-3 * flow.positions(t) + 4 * flow.positions(t + h) - flow.positions(t + 2 * h)) / (2 * h)
    if t + h > 1:
        return (3 * flow.positions(t) - 4 * flow.positions(t - h) + flow.positions(t - 2 * h)) / (2 * h)
    return (flow.positions(t + h) - flow.positions(t - h)) / (2 * h)


def _check_step(mesh, a, b, flow, t, *, x0):
    pts = np.asarray(mesh.points, dtype=np.float64)
    np.testing.assert_allclose(pts, flow.positions(t), rtol=0, atol=1e-12)
    # normals of the step's own mesh, stored in the source's float32
    assert mesh.point_data["Normals"].dtype == np.float32
    np.testing.assert_allclose(mesh.point_data["Normals"], mesh_normals(pts, a.faces), rtol=0, atol=1e-6)
    np.testing.assert_allclose(mesh.point_data["displacement"], pts - x0, rtol=0, atol=1e-12)
    v = np.asarray(mesh.point_data["velocity"])
    scale = np.abs(v).max()
    np.testing.assert_allclose(v, flow.velocities(t), rtol=0, atol=1e-12 * scale)  # the closed form
    np.testing.assert_allclose(v, _central(flow, t), rtol=0, atol=1e-7 * scale)  # is d/dt of the positions
    frames = flow.frames(t)
    for k in range(3):
        np.testing.assert_allclose(mesh.point_data[f"frame_e{k + 1}"], frames[:, :, k], rtol=0, atol=1e-14)
    np.testing.assert_allclose(mesh.point_data["angle"], so3.geodesic_angle(flow.frames(0.0), frames), rtol=0, atol=1e-14)
    np.testing.assert_allclose(mesh.point_data["thickness"], (1 - t) * a.point_data["thickness"] + t * b.point_data["thickness"], rtol=0, atol=1e-15)
    np.testing.assert_array_equal(mesh.point_data["label"], np.arange(len(pts)))  # equal at both ends: kept
    assert "only_source" not in mesh.point_data and "only_target" not in mesh.point_data


def test_pvd_point_data_is_true_at_every_time(pair, tmp_path):
    a, b, flow = pair
    out = tmp_path / "s.pvd"
    with pytest.warns(UserWarning, match="only_source") as said:
        write_pvd(out, a, flow, TIMES, target=b)
    assert len(said) == 1 and "only_target" not in str(said[0].message)
    reader = pv.get_reader(str(out))
    np.testing.assert_array_equal(reader.time_values, TIMES)
    x0 = flow.positions(0.0)
    for t in TIMES:
        reader.set_active_time_value(t)
        block = reader.read()
        _check_step(block[0] if isinstance(block, pv.MultiBlock) else block, a, b, flow, t, x0=x0)


@pytest.mark.parametrize("fmt", [".vtk", ".vtp"])
def test_folder_point_data_and_series_file(pair, tmp_path, fmt):
    a, b, flow = pair
    out = tmp_path / "frames"
    with pytest.warns(UserWarning, match="only_source"):
        write_folder(out, a, flow, TIMES, fmt=fmt, target=b)
    series = json.loads((tmp_path / f"frames{fmt}.series").read_text())
    assert series["file-series-version"] == "1.0"
    assert [f["name"] for f in series["files"]] == [f"frames/g01_bent00_{k:03d}{fmt}" for k in range(5)]
    assert [f["time"] for f in series["files"]] == TIMES
    x0 = flow.positions(0.0)
    for entry in series["files"]:
        _check_step(pv.read(tmp_path / entry["name"]), a, b, flow, entry["time"], x0=x0)


def test_without_target_other_arrays_are_dropped_with_one_warning(pair, tmp_path):
    a, _, flow = pair
    with pytest.warns(UserWarning, match="no target shape") as said:
        write_folder(tmp_path / "f", a, flow, [0.0, 1.0], fmt=".vtp")
    assert len(said) == 1
    mesh = pv.read(tmp_path / "f" / "g01_bent00_001.vtp")
    assert set(mesh.point_data.keys()) == {"Normals", "displacement", "velocity", "angle", "frame_e1", "frame_e2", "frame_e3"}


def test_ply_folder_has_no_series_file(pair, tmp_path):
    a, b, flow = pair
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no point data to speak of: no warning either
        write_folder(tmp_path / "f", a, flow, [0.0, 1.0], fmt=".ply", target=b)
    assert not list(tmp_path.glob("*.series"))


def test_times_are_shortest_decimals_in_pvd_series_and_csv(tmp_path, capsys):
    times = [k / 20 for k in range(21)]  # 3/20 is the float 0.15
    arg = ",".join(repr(t) for t in times)
    assert main(["interpolate", str(A), str(B), "-o", str(tmp_path / "o.pvd"), "--times", arg, "-q"]) == 0
    assert main(["interpolate", str(A), str(B), "-o", str(tmp_path / "f"), "--times", arg, "-q"]) == 0
    steps = [d.get("timestep") for d in ET.parse(tmp_path / "o.pvd").getroot().iter("DataSet")]
    assert steps == [repr(t) for t in times] and steps[3] == "0.15"
    text = (tmp_path / "f.vtk.series").read_text()
    assert '"time": 0.15\n' in text and "0.15000000000000002" not in text
    rows = (tmp_path / "f" / "times.csv").read_text().splitlines()
    assert rows[4] == "3,0.15,g01_bent00_003.vtk"
    # a grid value that is not 0.15 is written as its own shortest repr, which reads back exactly
    odd = float(np.linspace(0, 1, 21)[3])
    assert main(["interpolate", str(A), str(B), "-o", str(tmp_path / "p.pvd"), "--times", f"0,{odd!r}", "-q"]) == 0
    steps = [d.get("timestep") for d in ET.parse(tmp_path / "p.pvd").getroot().iter("DataSet")]
    assert steps == ["0.0", repr(float(odd))] and float(steps[1]) == odd


def test_cli_pvd_and_folder_point_data(tmp_path, capsys):
    assert main(["interpolate", str(A), str(B), "-o", str(tmp_path / "o.pvd"), "--steps", "3", "-q"]) == 0
    assert main(["interpolate", str(A), str(B), "-o", str(tmp_path / "f"), "--steps", "3", "-q"]) == 0
    a, b = read_shape(A), read_shape(B)
    flow = flow_between(a.points, b.points, faces=a.faces)
    series = json.loads((tmp_path / "f.vtk.series").read_text())
    assert [f["time"] for f in series["files"]] == [0.0, 0.5, 1.0]
    for path, t in [(tmp_path / "o" / "o_001.vtp", 0.5), (tmp_path / "f" / "g01_bent00_002.vtk", 1.0)]:
        mesh = pv.read(path)
        np.testing.assert_allclose(mesh.point_data["displacement"], flow.positions(t) - a.points, rtol=0, atol=1e-12)
        np.testing.assert_allclose(mesh.point_data["frame_e3"], flow.frames(t)[:, :, 2], rtol=0, atol=1e-14)
        v = mesh.point_data["velocity"]
        np.testing.assert_allclose(v, flow.velocities(t), rtol=0, atol=1e-12 * np.abs(v).max())


@pytest.mark.parametrize("space", ["RAS", "LPS"])
def test_slicer_space_round_trip_legacy_and_xml(tmp_path, capsys, space):
    src = _slicer_copy(A, tmp_path / "a.vtk", space)
    tgt = _slicer_copy(B, tmp_path / "b.vtk", space)
    assert read_shape(src).meta["space"] == space
    assert main(["interpolate", str(src), str(tgt), "-o", str(tmp_path / "o.pvd"), "--steps", "2", "-q"]) == 0
    assert main(["interpolate", str(src), str(tgt), "-o", str(tmp_path / "f"), "--steps", "2", "-q"]) == 0
    assert main(["interpolate", str(src), str(tgt), "-o", str(tmp_path / "g"), "--steps", "2", "--format", "vtp", "-q"]) == 0
    for vtp in [tmp_path / "o" / "o_001.vtp", tmp_path / "g" / "a_001.vtp"]:
        assert pv.read(vtp).field_data["SPACE"].tolist() == [space]
        assert read_shape(vtp).meta["space"] == space
    legacy = tmp_path / "f" / "a_001.vtk"
    import rotflow

    assert legacy.read_bytes().split(b"\n")[1] == f"rotflow {rotflow.__version__} output. SPACE={space}".encode()
    assert "SPACE" not in pv.read(legacy).field_data  # Slicer would carry a stale tag into a .vtp
    assert read_shape(legacy).meta["space"] == space


def test_space_from_field_data_and_none_without_a_tag(tmp_path):
    from rotflow.io import write_shape
    from rotflow.io.vtk import tag_space

    mesh = pv.read(A)
    tag_space(mesh, "RAS")
    mesh.save(tmp_path / "tagged.vtk")  # a legacy file with the tag as field data only
    assert read_shape(tmp_path / "tagged.vtk").meta["space"] == "RAS"
    plain = read_shape(A)
    assert "space" not in plain.meta
    write_shape(tmp_path / "plain.vtp", plain)
    write_shape(tmp_path / "plain.vtk", plain)
    assert "SPACE" not in pv.read(tmp_path / "plain.vtp").field_data
    assert b"SPACE" not in (tmp_path / "plain.vtk").read_bytes().split(b"\n")[1]


def test_integer_arrays_are_never_given_values_in_between(tmp_path):
    a, b = read_shape(A), read_shape(B)
    flow = flow_between(a.points, b.points, faces=a.faces)
    n = len(a.points)
    region = np.zeros(n, dtype=np.int32)
    region[: n // 2] = 3
    moved = region.copy()
    moved[:10] = 4  # a relabelled patch
    a.point_data = {"region": region, "mask": region > 0, "heat": np.linspace(0.0, 1.0, n)}
    b.point_data = {"region": moved, "mask": moved > 3, "heat": np.linspace(1.0, 2.0, n)}
    times = np.array([0.0, 0.25, 0.5, 0.75, 1.0])
    out = write_folder(tmp_path / "f", a, flow, times, fmt=".vtp", target=b)
    for k, t in enumerate(times):
        mesh = pv.read(out / f"g01_bent00_{k:03d}.vtp")
        want = region if t < 0.5 else moved
        assert mesh.point_data["region"].dtype == np.int32
        np.testing.assert_array_equal(mesh.point_data["region"], want)  # 3 or 4, never 3.5
        np.testing.assert_array_equal(np.asarray(mesh.point_data["mask"], dtype=bool), want > (0 if t < 0.5 else 3))
        np.testing.assert_allclose(mesh.point_data["heat"], np.linspace(t, 1.0 + t, n), atol=1e-12)  # measurements
