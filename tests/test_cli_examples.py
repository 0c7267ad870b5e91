"""The application's small contracts, one test each (they were the examples of cli/'s docstrings)."""

from __future__ import annotations

import csv
import json
import os
from contextlib import redirect_stdout
from io import StringIO

import numpy as np
import pytest

from rotflow import RotationalFlow, StraightFlow, shapes, so2
from rotflow.cli import cohort, outputs, pair, warp
from rotflow.cli.main import main
from rotflow.errors import InputError
from rotflow.io import Shape, read_shape, write_shape


@pytest.fixture
def curves(tmp_path):
    """Two corresponding closed curves: a bladder and a turned, scaled copy."""
    source, target = str(tmp_path / "a.csv"), str(tmp_path / "b.csv")
    curve = shapes.bladder(40)
    write_shape(source, Shape(curve))
    write_shape(target, Shape(shapes.similarity_2d(curve, angle=2.0, scale=1.5)))
    return source, target


def _cohort_files(tmp_path, bend):
    files = [str(tmp_path / f"{k}.csv") for k in range(3)]
    for k, f in enumerate(files):
        write_shape(f, Shape(shapes.bend(shapes.ellipse(16), bend * k)))
    return files


# -- pair ------------------------------------------------------------------------------------------

def test_times_and_keys_parse():
    assert pair.parse_times("0, 0.25,1,") == [0.0, 0.25, 1.0]
    assert (pair.parse_times(["0", "0.5,0.75", "1"]), pair.parse_times("0 0.5\t1")) == ([0.0, 0.5, 0.75, 1.0], [0.0, 0.5, 1.0])
    assert pair.parse_times([0, 1]) == [0.0, 1.0]
    assert pair.time_grid(5).tolist() == [0.0, 0.25, 0.5, 0.75, 1.0]
    assert pair.time_grid(times="0,0.1,1").tolist() == [0.0, 0.1, 1.0]
    with pytest.raises(InputError) as err:
        pair.time_grid(steps=1)
    assert str(err.value) == "--steps: expected 2 to 100000, got 1"
    assert pair.parse_key("mid.csv@0.5") == ("mid.csv", 0.5)
    assert pair.parse_key(("mid.csv", "0.25")) == ("mid.csv", 0.25)


def test_load_pair(curves):
    a, b = pair.load_pair(*curves)
    assert (a.kind, a.closed, b.points.shape) == ("curve", True, (40, 2))


def test_check_pair():
    c = shapes.ellipse(8)
    pair.check_pair("a.csv", Shape(c), "b.csv", Shape(2 * c))  # corresponds: no error
    with pytest.raises(InputError) as err:
        pair.check_pair("a.csv", Shape(c), "c.csv", Shape(c[:-1]))
    assert str(err.value) == "c.csv: has 7 vertices but a.csv has 8; the shapes must correspond vertex by vertex"


def test_build_flow_prealigns_rigidly():
    c = shapes.bladder(40)
    a, b = Shape(c), Shape(shapes.similarity_2d(c, angle=2.0, translation=(3.0, 0.0)))
    flow = pair.build_flow(a, b, source="a.csv", target="b.csv")
    assert (type(flow).__name__, flow.positions(0.5).shape) == ("AlignedFlow", (40, 2))
    assert abs(flow.positions(1.0) - b.points).max() < 1e-9


def test_is_medial_and_shape_name():
    assert (pair.is_medial("a.vtk", "b.vtk"), pair.is_medial("a.vtk", "caudate.srep.json")) == (False, True)
    assert (pair.shape_name("subjects/case-0042/header.xml"), pair.shape_name("a.srep.json"), pair.shape_name("b.vtk")) == (
        "case-0042", "a", "b")


def test_summaries_show_the_straight_line_shrinking():
    a = shapes.bladder(40)
    turn = so2.matrix_from_angle(2.5)
    args = (a, np.eye(2), a @ turn.T, turn)
    flows = {"rotational": RotationalFlow(*args), "straight": StraightFlow(*args)}
    rows = pair.summaries(flows.__getitem__, np.linspace(0, 1, 5), None, True)
    assert (round(rows["rotational"]["closest"], 6), round(rows["straight"]["closest"], 2)) == (1.0, 0.32)


def test_compare(curves):
    rows = pair.compare(*curves, steps=5)
    assert sorted(rows) == ["rotational", "straight"]
    assert rows["rotational"]["max_fa"] < 1e-9 and rows["straight"]["closest"] < 1


def test_check(tmp_path):
    a, b = str(tmp_path / "a.csv"), str(tmp_path / "b.csv")
    e = shapes.ellipse(24)
    write_shape(a, Shape(e)), write_shape(b, Shape(shapes.bend(e, 0.4) + [3.0, 0.0]))
    out = pair.check(a, b)
    assert sorted(out) == ["rotational", "straight"] and out["rotational"]["collision_free"] is True


def test_an_npz_needs_no_optional_package():
    outputs.require_for_output("series.npz", ".npz")  # numpy only: nothing to ask for


def test_main_prints_json_and_refuses_a_missing_file(tmp_path):
    a, b = str(tmp_path / "a.csv"), str(tmp_path / "b.csv")
    write_shape(a, Shape(shapes.ellipse(32)))
    write_shape(b, Shape(shapes.bend(shapes.ellipse(32), 0.4)))
    out = StringIO()
    with redirect_stdout(out):
        code = main(["compare", a, b, "--steps", "5", "--json"])
    missing = main(["compare", a, str(tmp_path / "none.csv")])  # one line on stderr
    assert (code, sorted(json.loads(out.getvalue())["metrics"]), missing) == (0, ["rotational", "straight"], 2)


# -- outputs ---------------------------------------------------------------------------------------

def test_interpolate_writes_an_npz_and_a_folder(curves, tmp_path):
    info = outputs.interpolate(*curves, tmp_path / "series.npz", steps=3)
    assert (info["times"], info["vertices"], info["kind"]) == (3, 40, "curve")
    outputs.interpolate(*curves, tmp_path / "frames", steps=3)  # one file per time
    assert sorted(f for f in os.listdir(tmp_path / "frames") if f.startswith("a_")) == ["a_000.csv", "a_001.csv", "a_002.csv"]


def test_the_encoding_option_applies_where_there_is_an_encoding():
    outputs.check_encoding_option("frames", True, "a.vtk", "b.vtk")  # a folder of .vtk files: binary
    with pytest.raises(InputError) as err:
        outputs.check_encoding_option("series.npz", False, "a.vtk", "b.vtk")
    assert str(err.value) == ("--ascii: chooses the encoding of .ply, .stl, .vtk, .vtp files (and a .pvd's); series.npz is "
                              "a .npz output")


# -- cohort ----------------------------------------------------------------------------------------

def test_cohort_record():
    c = cohort.Cohort(["a.csv", "b.csv"], ["a.csv", "b.csv"], "curve", [Shape(np.eye(3)[:, :2])] * 2, None, ["a.csv", "b.csv"])
    assert (c.kind, len(c.paths)) == ("curve", 2)


def test_member_names_and_groups():
    assert cohort.member_names(["data/bent/top.vtk", "data/control/top.vtk", "data/control/bot.vtk"]) == [
        "bent/top.vtk", "control/top.vtk", "bot.vtk"]
    assert cohort.member_names(["a.vtk", "a.vtk"]) == ["a.vtk", "a.vtk#2"]
    assert cohort.member_names(["/data/a.vtk", "/data/a.vtk", "/data/b/a.vtk"]) == ["data/a.vtk", "data/a.vtk#2", "b/a.vtk"]
    assert cohort.member_groups(["data/bent/a.vtk", "data/control/b.vtk", "data/control/c.vtk"]) == ["bent", "control", "control"]
    assert cohort.member_groups(["a.vtk", "b.vtk"]) is None  # one folder: no groups


def test_weights_mds_triangles_and_shown_modes():
    assert cohort.parse_weights("1, 2,1", 3).tolist() == [1.0, 2.0, 1.0]
    a = shapes.ellipse(16)
    x = np.stack([a, a + [3.0, 4.0], a + [6.0, 8.0]])
    assert cohort.distance_row(x, 0, kind="curve", align="none", rho=1.0).round(12).tolist() == [5.0, 10.0]  # translations
    p = np.array([[0.0, 0.0], [3.0, 0.0], [0.0, 4.0]])
    d = np.linalg.norm(p[:, None] - p[None], axis=-1)
    y, _ = cohort.classical_mds(d)
    assert np.allclose(np.linalg.norm(y[:, None] - y[None], axis=-1), d)  # Euclidean distances come back
    assert cohort.triangle_failures([[0, 1, 3], [1, 0, 1], [3, 1, 0]]) == (1, 3, 0.5)
    assert (cohort.shown_modes([0.6, 0.3, 0.06, 0.04]), cohort.shown_modes([0.6, 0.3, 0.06, 0.04], at_least=4)) == (3, 4)


def test_load_cohort_and_mean(tmp_path):
    files = _cohort_files(tmp_path, 0.1)
    c = cohort.load_cohort(files)
    assert (c.kind, c.names, c.shapes[2].points.shape) == ("curve", ["0.csv", "1.csv", "2.csv"], (16, 2))
    info = cohort.mean(files, str(tmp_path / "mean.csv"))
    assert (info["members"], info["vertices"], read_shape(info["output"]).points.shape) == (3, 16, (16, 2))


def test_distances_and_modes(tmp_path):
    files = _cohort_files(tmp_path, 0.2)
    info = cohort.distances(files, str(tmp_path / "D.csv"))
    with open(info["outputs"][0]) as f:
        rows = list(csv.reader(f))
    assert rows[0] == ["member", "0.csv", "1.csv", "2.csv"]
    assert sorted(os.path.basename(p) for p in info["outputs"]) == ["D-embedding.png", "D.csv", "D.png"]
    info = cohort.modes(files, str(tmp_path / "modes"), n_modes=1)
    assert info["modes"] == 1 and sorted(f for f in info["files"] if f.startswith("mode1_"))[:2] == ["mode1_+1sd.csv", "mode1_+2sd.csv"]


# -- warp ------------------------------------------------------------------------------------------

def test_warp_output_names():
    assert {k: str(v) for k, v in warp.output_paths("runs/warped.nii.gz", fields=True).items()} == {
        "volumes": "runs/warped.nii.gz", "picture": "runs/warped-slices.png", "viewer": "runs/warped.html",
        "fields": "runs/warped-fields"}
    assert [str(p) for p in warp.carried_paths("runs/w.nii.gz", ["lm/landmarks.csv", "hippo.vtk"], 1)] == [
        "runs/w-landmarks.csv", "runs/w-hippo.vtk"]
    assert [str(p) for p in warp.carried_paths("runs/w.nii.gz", ["hippo.vtk"], 3)] == ["runs/w-hippo"]


def test_warp_memory_need_and_field_of_view():
    from rotflow.io.nifti import Image

    n, what = warp.memory_need((450, 450, 450), np.uint8, times=11)
    assert (round(n / 1e9, 1), what.split(":")[0]) == (4.2, "36 bytes per voxel")
    im = Image(np.zeros((10, 10, 10)), np.eye(4), None, "scan.nii")
    warp.check_in_view(im, {"a.vtk": np.full((4, 3), 5.0)}, "ras")  # inside: no error
    with pytest.raises(InputError) as err:
        warp.check_in_view(im, {"a.vtk": np.array([[-5.0, -5.0, 5.0]] * 4)}, "ras")  # LPS points read as RAS
    assert str(err.value).split("; ")[1] == "read as LPS, 100% do: pass --space lps if the shapes are in LPS (3D Slicer models, ITK, ANTs)"


def test_warp_image(tmp_path):
    import nibabel as nib

    p, f = shapes.icosphere(2)
    a, b, img = (str(tmp_path / n) for n in ("a.vtk", "b.vtk", "scan.nii.gz"))
    write_shape(a, Shape(8 * p + 16, f))
    write_shape(b, Shape(8 * p + [18.0, 16.0, 16.0], f))
    vol = np.zeros((32, 32, 32), np.float32)
    vol[10:22, 10:22, 10:22] = 1.0
    nib.save(nib.Nifti1Image(vol, np.eye(4)), img)
    info = warp.warp_image(img, a, b, str(tmp_path / "warped.nii.gz"), steps=3)
    assert nib.load(info["outputs"]["volumes"]).shape == (32, 32, 32, 3)
    assert sorted(os.path.basename(v) for v in map(str, info["outputs"].values())) == ["warped-slices.png", "warped.html", "warped.nii.gz"]
