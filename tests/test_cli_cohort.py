"""rotflow mean, distances and modes on the ten bent meshes and the three shanapy s-reps: every output
read back (pyvista, meshio, csv, PIL) and checked against rotflow.stats on the same members."""

from __future__ import annotations

import csv
import shutil

import numpy as np
import pytest

from rotflow.cli.main import main
from rotflow.fit import fit_similarity
from rotflow.interpolate import frames_for
from rotflow.io import Shape, read_shape, write_shape
from rotflow.io.medial import read_medial
from rotflow.stats import (flow_distance, mean_medial, mean_shape, medial_distance, mode_shape, path_lengths,
                           principal_modes)
from rotflow.stats.distance import size
from rotflow.stats.medial import model_points
from conftest import DATA

BENT = [str(p) for p in sorted((DATA / "bent").glob("*.vtk"))]
SREP = [str(p) for p in sorted((DATA / "srep" / "shanapy").glob("*/*.vtk"))]


def run(argv, capsys):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def read_csv(path):
    with open(path, newline="") as f:
        return list(csv.reader(f))


@pytest.fixture(scope="module")
def bent():
    shapes = [read_shape(p) for p in BENT]
    x = np.stack([s.points for s in shapes])
    return x, shapes[0].faces, mean_shape(x, faces=shapes[0].faces, align="rigid")


@pytest.fixture(scope="module")
def sreps():
    models = [read_medial(p) for p in SREP]
    models = [models[0]] + [m.in_crest_order_of(models[0]) for m in models[1:]]
    return models, mean_medial(models, align="rigid")


def _pv_points_faces(path):
    import pyvista as pv

    mesh = pv.read(path)
    return np.asarray(mesh.points, dtype=np.float64), mesh.faces.reshape(-1, 4)[:, 1:], mesh


# -- mean ------------------------------------------------------------------------------------------

def test_mean_of_the_bent_meshes_is_the_library_mean_with_the_first_member_s_faces(tmp_path, capsys, bent):
    import meshio

    x, faces, lib = bent
    out = tmp_path / "mean.vtk"
    code, stdout, err = run(["mean", *BENT, "-o", out], capsys)
    assert code == 0, err
    assert "the rotational-flow mean of 10 meshes (492 vertices; aligned rigid" in stdout
    points, got_faces, _ = _pv_points_faces(out)
    scale = np.abs(x).max()
    np.testing.assert_allclose(points, lib.points, atol=1e-9 * scale, rtol=0)
    np.testing.assert_array_equal(got_faces, faces)
    ply = tmp_path / "mean.ply"  # another format, another consumer
    code, _, err = run(["mean", *BENT, "-o", ply, "-q"], capsys)
    assert code == 0, err
    m = meshio.read(ply)
    np.testing.assert_allclose(m.points, lib.points, atol=1e-9 * scale, rtol=0)
    np.testing.assert_array_equal(m.cells_dict["triangle"], faces)
    # the straight-line mean is not what was written: the flow's mean keeps the bending
    assert np.abs(points - lib.members.mean(axis=0)).max() > 1e-3 * scale


def test_mean_weights_and_no_alignment(tmp_path, capsys, bent):
    x, faces, _ = bent
    out = tmp_path / "first.vtp"
    weights = ",".join(["1"] + ["0"] * 9)
    code, _, err = run(["mean", *BENT, "-o", out, "--align", "none", "--weights", weights, "-q"], capsys)
    assert code == 0, err
    points, _, _ = _pv_points_faces(out)
    np.testing.assert_allclose(points, x[0], atol=1e-9 * np.abs(x).max(), rtol=0)  # all the weight on one member
    code, _, err = run(["mean", *BENT, "-o", tmp_path / "w.vtp", "--weights", "1,2"], capsys)
    assert code == 2 and "--weights: got 2 weights for 10 members" in err


def test_mean_of_the_s_reps_is_the_library_mean_in_their_format(tmp_path, capsys, sreps):
    import pyvista as pv

    models, lib = sreps
    out = tmp_path / "mean.vtk"
    code, stdout, err = run(["mean", *SREP, "-o", out], capsys)
    assert code == 0, err
    assert "3 medial models (72 atoms" in stdout
    back = read_medial(out)
    np.testing.assert_allclose(back.hubs, lib.model.hubs, atol=1e-9 * np.abs(lib.model.hubs).max())
    np.testing.assert_allclose(back.up_lengths, lib.model.up_lengths, rtol=1e-9)
    spokes = pv.read(out)  # shanapy's form: spokes as 2-point lines
    assert spokes.n_lines > 0 and spokes.n_cells == spokes.n_lines
    code, _, err = run(["mean", *SREP, "-o", tmp_path / "m.srep.json", "-q"], capsys)
    assert code == 0, err
    np.testing.assert_allclose(read_medial(tmp_path / "m.srep.json").hubs, lib.model.hubs, atol=1e-9 * np.abs(lib.model.hubs).max())


# -- distances -------------------------------------------------------------------------------------

def _pair(x, faces, i, j, rho):
    b = fit_similarity(x[j], x[i], scale=False).apply(x[j])  # rigid, the later member onto the earlier
    e0, e1 = frames_for(x[i], b, faces=faces)
    return flow_distance(x[i], e0, b, e1, rho=rho)


def test_distances_of_the_bent_meshes(tmp_path, capsys, bent):
    from PIL import Image

    x, faces, _ = bent
    out = tmp_path / "D.csv"
    code, stdout, err = run(["distances", *BENT, "-o", out], capsys)
    assert code == 0, err
    rows = read_csv(out)
    names = [p.rsplit("/", 1)[-1] for p in BENT]
    assert rows[0] == ["member"] + names and [r[0] for r in rows[1:]] == names
    d = np.array([[float(v) for v in r[1:]] for r in rows[1:]])
    assert d.shape == (10, 10)
    np.testing.assert_array_equal(d, d.T)
    assert (np.diag(d) == 0).all() and (d[~np.eye(10, dtype=bool)] > 0).all()
    rho = size(x)
    assert f"rho = {rho:.6g}" in stdout
    for i, j in ((0, 1), (2, 7), (4, 9)):
        expected = _pair(x, faces, i, j, rho)
        assert d[i, j] == pytest.approx(expected, rel=1e-12)
        assert _pair(x, faces, j, i, rho) == pytest.approx(d[i, j], rel=1e-9)  # either order: the same distance
    brute = sum(d[i, m] > (d[i, j] + d[j, m]) * (1 + 1e-12) for i in range(10) for m in range(i + 1, 10) for j in range(10)
                if j not in (i, m))
    assert f"triangle inequality: fails in {brute} of 360 cases" in stdout
    for picture in (tmp_path / "D.png", tmp_path / "D-embedding.png"):
        im = np.asarray(Image.open(picture).convert("RGB"))
        assert im.shape[0] > 200 and len(np.unique(im.reshape(-1, 3), axis=0)) > 20  # drawn, not blank


def test_distances_on_dask_equal_the_in_process_matrix(tmp_path, capsys):
    import distributed

    few = BENT[:4]
    code, _, err = run(["distances", *few, "-o", tmp_path / "here.csv", "-q"], capsys)
    assert code == 0, err
    here = np.array([[float(v) for v in r[1:]] for r in read_csv(tmp_path / "here.csv")[1:]])
    code, _, err = run(["distances", *few, "-o", tmp_path / "local.csv", "--workers", "2", "-q"], capsys)
    assert code == 0, err
    local = np.array([[float(v) for v in r[1:]] for r in read_csv(tmp_path / "local.csv")[1:]])
    np.testing.assert_allclose(local, here, rtol=1e-13, atol=0)
    with distributed.LocalCluster(n_workers=1, processes=False, dashboard_address=None) as cluster:
        code, _, err = run(["distances", *few, "-o", tmp_path / "sched.csv", "--scheduler", cluster.scheduler_address, "-q"], capsys)
    assert code == 0, err
    sched = np.array([[float(v) for v in r[1:]] for r in read_csv(tmp_path / "sched.csv")[1:]])
    np.testing.assert_allclose(sched, here, rtol=1e-13, atol=0)


def test_distances_of_the_s_reps_are_medial_distances_and_names_are_unique(tmp_path, capsys, sreps):
    models, _ = sreps
    out = tmp_path / "D.csv"
    code, stdout, err = run(["distances", *SREP, "-o", out], capsys)
    assert code == 0, err
    rows = read_csv(out)
    assert rows[0] == ["member", "bent/top_srep_twist0.vtk", "bot_srep_twist0.vtk", "control/top_srep_twist0.vtk"]
    d = np.array([[float(v) for v in r[1:]] for r in rows[1:]])
    rho = size(np.stack([model_points(m) for m in models]))
    for i, j in ((0, 1), (0, 2), (1, 2)):
        sim = fit_similarity(model_points(models[j]), model_points(models[i]), scale=False)
        b = models[j].transformed(sim.rotation, sim.translation, float(sim.scale))
        assert d[i, j] == d[j, i] == pytest.approx(medial_distance(models[i], b, rho=rho), rel=1e-12)
    assert (np.diag(d) == 0).all()


# -- modes -----------------------------------------------------------------------------------------

def test_modes_of_the_bent_meshes(tmp_path, capsys, bent):
    import pyvista as pv
    from PIL import Image

    x, faces, lib = bent
    modes = principal_modes(lib)
    out = tmp_path / "modes"
    code, stdout, err = run(["modes", *BENT, "-o", out, "--modes", "2"], capsys)
    assert code == 0, err
    scale = np.abs(x).max()
    names = sorted(p.name for p in out.iterdir() if p.name != ".rotflow-output.json")  # rotflow's mark of its folder
    assert names == sorted(["mean.vtk", "modes.csv", "scores.csv", "fringe.vtp", "explained.png", "mode1.gif", "modes.html"]
                           + [f"mode{j}_{c:+d}sd.vtk" for j in (1, 2) for c in (-3, -2, -1, 1, 2, 3)])
    np.testing.assert_allclose(_pv_points_faces(out / "mean.vtk")[0], lib.points, atol=1e-9 * scale, rtol=0)
    for j, c in ((0, 2.0), (0, -3.0), (1, 1.0)):
        points, got_faces, _ = _pv_points_faces(out / f"mode{j + 1}_{int(c):+d}sd.vtk")
        np.testing.assert_allclose(points, mode_shape(lib, modes, j, c)[0], atol=1e-9 * scale, rtol=0)
        np.testing.assert_array_equal(got_faces, faces)
    table = read_csv(out / "modes.csv")
    assert table[0] == ["mode", "sd", "explained", "cumulative"] and len(table) == 1 + len(modes.sd)
    got = np.array([[float(v) for v in r] for r in table[1:]])
    np.testing.assert_allclose(got[:, 1], modes.sd, rtol=1e-12)
    np.testing.assert_allclose(got[:, 2], modes.explained, rtol=1e-12)
    np.testing.assert_allclose(got[:, 3], np.cumsum(modes.explained), rtol=1e-12)
    scores = read_csv(out / "scores.csv")
    assert scores[0][:3] == ["member", "mode1", "mode2"] and scores[1][0] == "g01_bent00.vtk"
    np.testing.assert_allclose(np.array([[float(v) for v in r[1:]] for r in scores[1:]]), modes.scores, rtol=1e-12, atol=1e-12)
    fringe = pv.read(out / "fringe.vtp")
    plus, frames = mode_shape(lib, modes, 0, 1.0)
    np.testing.assert_allclose(fringe.point_data["mode1_path_length_at_1sd"], path_lengths(lib.points, lib.frames, plus, frames)[0],
                               rtol=1e-12, atol=1e-12 * scale)
    member = path_lengths(lib.points, lib.frames, lib.members[3], lib.member_frames[3])[0]
    np.testing.assert_allclose(fringe.point_data["path_length_from_mean g01_bent03.vtk"], member, rtol=1e-12, atol=1e-12 * scale)
    assert fringe.n_cells == len(faces)
    gif = Image.open(out / "mode1.gif")
    assert gif.n_frames == 33
    assert "Plotly.newPlot" in (out / "modes.html").read_text(encoding="utf-8")
    assert Image.open(out / "explained.png").size[0] > 300
    assert "   1 " in stdout and "%" in stdout


def test_modes_of_the_s_reps(tmp_path, capsys, sreps):
    import pyvista as pv

    models, lib = sreps
    modes = principal_modes(lib)
    out = tmp_path / "modes"
    code, _, err = run(["modes", *SREP, "-o", out, "-q"], capsys)
    assert code == 0, err
    assert len(list(out.glob("mode*_*sd.vtk"))) == 6 * len(modes.sd) == 12  # three members: two modes
    back = read_medial(out / "mode1_-2sd.vtk")
    expected = mode_shape(lib, modes, 0, -2.0)[0]
    np.testing.assert_allclose(back.hubs, expected.hubs, atol=1e-9 * np.abs(expected.hubs).max())
    np.testing.assert_allclose(back.crest_lengths, expected.crest_lengths, rtol=1e-9)
    fringe = pv.read(out / "fringe.vtp")  # on the hubs
    np.testing.assert_allclose(fringe.points, lib.model.hubs, atol=1e-9 * np.abs(lib.model.hubs).max())
    scores = np.array([[float(v) for v in r[1:]] for r in read_csv(out / "scores.csv")[1:]])
    np.testing.assert_allclose(scores, modes.scores, rtol=1e-12, atol=1e-12)


# -- refusals --------------------------------------------------------------------------------------

def test_a_member_that_does_not_correspond_is_named(tmp_path, capsys):
    odd = tmp_path / "odd.vtk"
    s = read_shape(BENT[0])
    write_shape(odd, Shape(s.points[:-1]))  # a point set of 491 points
    code, _, err = run(["mean", BENT[0], BENT[1], str(odd), "-o", tmp_path / "m.vtk"], capsys)
    assert code == 2 and str(odd) in err and "491 vertices" in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "m.vtk").exists()
    code, _, err = run(["distances", BENT[0], SREP[0], "-o", tmp_path / "D.csv"], capsys)
    assert code == 2 and f"{SREP[0]}: is a medial model" in err
    from rotflow.medial import ellipsoid_model
    from rotflow.io.medial import save_medial

    save_medial(tmp_path / "other.srep.json", ellipsoid_model(3, 5))
    code, _, err = run(["modes", *SREP, str(tmp_path / "other.srep.json"), "-o", tmp_path / "modes"], capsys)
    assert code == 2 and "other.srep.json: does not correspond to" in err and not (tmp_path / "modes").exists()


def test_existing_outputs_inputs_and_single_members_are_refused(tmp_path, capsys):
    out = tmp_path / "D.csv"
    few = BENT[:3]
    assert run(["distances", *few, "-o", out, "-q"], capsys)[0] == 0
    before = out.read_bytes()
    code, _, err = run(["distances", *few, "-o", out], capsys)
    assert code == 2 and "exists already; pass --force" in err and out.read_bytes() == before
    (tmp_path / "E.csv").write_text("x")
    (tmp_path / "E-embedding.png").write_text("not ours")  # one of the three outputs exists: nothing is written
    code, _, err = run(["distances", *few, "-o", tmp_path / "E.csv"], capsys)
    assert code == 2 and "exists already" in err and not (tmp_path / "E.png").exists()
    assert run(["distances", *few, "-o", out, "--force", "-q"], capsys)[0] == 0
    # an input is never an output, --force or not
    copy = tmp_path / "member.vtk"
    shutil.copy(BENT[0], copy)
    original = copy.read_bytes()
    code, _, err = run(["mean", str(copy), BENT[1], "-o", copy, "--force"], capsys)
    assert code == 2 and "refusing to write over an input file" in err and copy.read_bytes() == original
    # distances and modes need two members
    for command, target in (("distances", tmp_path / "one.csv"), ("modes", tmp_path / "one")):
        code, _, err = run([command, BENT[0], "-o", target], capsys)
        assert code == 2 and "needs at least 2 member files, got 1" in err and not target.exists()
    code, _, err = run(["modes", *few, "-o", tmp_path / "m", "--modes", "5"], capsys)
    assert code == 2 and "--modes: expected 1 to 2" in err
    code, _, err = run(["distances", *few, "-o", tmp_path / "D.txt"], capsys)
    assert code == 2 and "written as a .csv file" in err
    code, _, err = run(["distances", *few, "-o", tmp_path / "F.csv", "--workers", "2", "--scheduler", "tcp://x:1"], capsys)
    assert code == 2 and "not allowed with argument" in err
