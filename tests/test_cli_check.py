"""``rotflow check`` and ``--repair`` on real files: two subjects' caudates, the target turned."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from rotflow import so3
from rotflow.cli.main import main
from rotflow.io import Shape, read_shape, write_shape

DATA = Path(__file__).parent / "data"
A = str(DATA / "caudate" / "caudate_a.vtk")


def run(argv, capsys):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


@pytest.fixture(scope="module")
def turned(tmp_path_factory):
    """caudate_b turned about its centre by 90 and 150 degrees, as legacy VTK files."""
    folder = tmp_path_factory.mktemp("turned")
    b = read_shape(DATA / "caudate" / "caudate_b.vtk")
    c = b.points.mean(axis=0)
    out = {}
    for deg in (90, 150):
        rot = so3.matrix_from_axis_angle(np.array([1.0, 2.0, 3.0]) / np.sqrt(14), np.radians(deg))
        out[deg] = write_shape(folder / f"caudate_b_{deg}.vtk", Shape((b.points - c) @ rot.T + c, b.faces))
    return out


def test_check_json_is_keyed_by_method_and_exit_code_follows_the_rotational_flow(turned, capsys):
    code, out, err = run(["check", A, turned[150], "--json"], capsys)
    # only the straight line collides: the path rotflow interpolate writes (the rotational flow) is free
    assert code == 0, err
    doc = json.loads(out)
    assert set(doc) == {"rotational", "straight"}
    assert doc["rotational"]["collision_free"] is True and doc["rotational"]["first_collision"] is None
    s = doc["straight"]
    assert s["collision_free"] is False and 0 < s["first_collision"] < 1
    c = s["contacts"][0]
    assert c["kind"] in ("vertex-face", "edge-edge", "degenerate") and len(c["point"]) == 3
    assert all(0 <= v < 1002 for e in c["elements"] for v in e)
    assert "folds" in s and "in_source" in s
    # the straight line alone: its own collision decides; the text says which path the exit code follows
    code, out, err = run(["check", A, turned[150], "--method", "straight", "-q"], capsys)
    assert code == 1 and out == "", err
    code, out, err = run(["check", A, turned[150]], capsys)
    assert code == 0, err
    assert out.startswith("rotational: collision-free") and "straight: passes through itself" in out
    assert out.rstrip().splitlines()[-1].startswith("exit code 0: the rotational flow, the path rotflow interpolate writes")


def test_check_exit_code_is_one_when_the_rotational_flow_collides_even_beside_a_free_straight_line(turned, capsys):
    code, out, err = run(["check", A, turned[90], "--align", "none", "--json"], capsys)
    doc = json.loads(out)
    assert doc["rotational"]["collision_free"] is False
    assert code == 1, err
    # and --help says which path decides
    assert main(["check", "--help"]) == 0
    text = " ".join(capsys.readouterr().out.split())
    assert "The exit code follows the path rotflow interpolate writes, the rotational flow" in text


def test_check_exit_zero_when_every_checked_method_is_free_and_text_names_the_contact(turned, capsys):
    code, out, err = run(["check", A, turned[150], "--method", "rotational"], capsys)
    assert code == 0, err
    assert out.startswith("rotational: collision-free")
    code, out, _ = run(["check", A, turned[90], "--method", "rotational", "--align", "none"], capsys)
    assert code == 1
    assert "passes through itself at t* = 0.2256" in out and " meets " in out


def test_check_bad_input_is_exit_two_with_one_line(tmp_path, capsys):
    code, out, err = run(["check", A, tmp_path / "missing.vtk"], capsys)
    assert code == 2 and out == "" and len(err.strip().splitlines()) == 1
    code, _, err = run(["check", A, DATA / "bent" / "g01_bent05.vtk"], capsys)  # 1002 vs 492 vertices
    assert code == 2 and "vertices" in err


def test_check_picture_marks_the_collision_and_respects_outputs(turned, tmp_path, capsys):
    png = tmp_path / "t-star.png"
    code, _, err = run(["check", A, turned[150], "--picture", png, "-q"], capsys)
    assert code == 0, err  # the straight line collides (marked in the picture), the rotational flow does not
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 10_000
    code, _, err = run(["check", A, turned[150], "--picture", png, "-q"], capsys)
    assert code == 2 and "exists" in err
    assert run(["check", A, turned[150], "--picture", png, "-q", "--force"], capsys)[0] == 0
    code, _, err = run(["check", A, turned[150], "--picture", tmp_path / "t.gif"], capsys)
    assert code == 2 and ".png" in err
    code, _, err = run(["check", A, turned[150], "--picture", A], capsys)
    assert code == 2
    assert read_shape(A).points.shape == (1002, 3)  # the input is untouched


def test_interpolate_repair_writes_a_collision_free_series_and_says_what_changed(turned, tmp_path, capsys):
    out = tmp_path / "series.npz"
    code, text, err = run(["interpolate", A, turned[90], "--align", "none", "--repair", "-o", out, "--steps", "9"], capsys)
    assert code == 0, err
    assert "repair: the path first collided at t = 0.2256" in text and "ends unchanged" in text
    with np.load(out) as z:
        pos = z["positions"]
    np.testing.assert_array_equal(pos[0], read_shape(A).points)
    np.testing.assert_array_equal(pos[-1], read_shape(turned[90]).points)
    code, text, _ = run(["check", A, turned[90], "--align", "none", "--repair", "--method", "rotational"], capsys)
    assert code == 0 and "now collision-free" in text


def test_compare_repair_reports_the_change_in_json(turned, capsys):
    code, out, err = run(["compare", A, turned[90], "--align", "none", "--repair", "--json"], capsys)
    assert code == 0, err
    rep = json.loads(out)["metrics"]["rotational"]["repair"]
    assert rep["method"] in ("local blend", "global blend") and rep["vertices_changed"] > 0
    assert 0 < rep["first_collision_before"] < 1


def test_the_viewer_marks_where_the_path_collides(turned, tmp_path, capsys):
    page = tmp_path / "view.html"
    assert run(["view", A, turned[150], "-o", page, "-q"], capsys)[0] == 0
    text = page.read_text()
    assert "straight line (passes through itself at t* = 0.356, marked)" in text
    assert "rotational flow (collision-free)" in text
