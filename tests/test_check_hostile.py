"""Hostile inputs for ``rotflow check`` / the exact collision detector (found by a hostile test run).

Each test reproduces a problem a hostile test run found in ``rotflow check`` and the detector
(tiny and far-off shapes, degenerate triangles, a closed 3-point curve, a signal inside compiled
code, a source with thousands of contacts); all are fixed and kept as regression tests.
"""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from rotflow import flow_between
from rotflow.cli.main import main
from rotflow.collisions import find_collisions
from rotflow.collisions.trajectory import Trajectory
from rotflow.io import Shape, read_shape, write_shape

DATA = Path(__file__).parent / "data"
CAUDATE_A = DATA / "caudate" / "caudate_a.vtk"
CAUDATE_B = DATA / "caudate" / "caudate_b.vtk"


def run(argv, capsys):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def _turn_z(points, degrees):
    c = points.mean(axis=0)
    a = np.radians(degrees)
    rot = np.array([[np.cos(a), -np.sin(a), 0.0], [np.sin(a), np.cos(a), 0.0], [0.0, 0.0, 1.0]])
    return (points - c) @ rot.T + c


@pytest.fixture(scope="module")
def caudates():
    """S[0] = caudate_a, S[1] = caudate_b turned 150 degrees about z through its centroid, both
    centred on caudate_a's centroid (so scaling and shifting act on a shape about the origin)."""
    a, b = read_shape(CAUDATE_A), read_shape(CAUDATE_B)
    c = a.points.mean(axis=0)
    return a.points - c, _turn_z(b.points, 150.0) - c, a.faces


def _t_star(p0, p1, faces):
    flow = flow_between(p0, p1, faces=faces, method="straight", align="none")
    return find_collisions(flow, faces=faces).first_collision


# -- contacts do not depend on the units or the position of the shapes --------------------------

def test_a_tiny_shape_collides_exactly_like_the_same_shape_at_unit_scale(caudates):
    p0, p1, f = caudates
    ref = _t_star(p0, p1, f)
    assert ref is not None
    t = _t_star(p0 * 1e-85, p1 * 1e-85, f)
    assert t is not None and abs(t - ref) < 1e-6


def test_check_of_a_tiny_colliding_pair_exits_one(caudates, tmp_path, capsys):
    p0, p1, f = caudates
    a = write_shape(tmp_path / "tiny_a.vtk", Shape(p0 * 1e-90, f))
    b = write_shape(tmp_path / "tiny_b.vtk", Shape(p1 * 1e-90, f))
    code, out, err = run(["check", a, b, "--align", "none", "--method", "straight", "--json"], capsys)
    assert code == 1, (out, err)
    assert json.loads(out)["straight"]["first_collision"] is not None


def test_t_star_does_not_move_when_the_shapes_are_far_from_the_origin(caudates):
    p0, p1, f = caudates
    ref = _t_star(p0, p1, f)
    t = _t_star(p0 + 1e9, p1 + 1e9, f)
    assert t is not None and abs(t - ref) < 1e-6, (t, ref)


# -- degenerate elements: an answer, never a crash ----------------------------------------------

def test_a_triangle_with_coincident_vertices_touched_by_another_is_a_contact_not_a_crash():
    faces = np.array([[0, 1, 2], [3, 4, 5]])
    s0 = np.array([[0, 0, 0], [0, 0.2, 0], [1, 0, 0], [0.5, 0, 2], [0.5, 1, 2], [0.5, 0, 3.0]])
    s1 = np.array([[0, 0, 0], [0, 0, 0], [1, 0, 0], [0.5, 0, 0], [0.5, 1, 0], [0.5, 0, 1.0]])
    traj = Trajectory(evaluate=lambda t: (1 - t) * s0 + t * s1, speed=np.linalg.norm(s1 - s0, axis=1),
                      accel=np.zeros(6), breaks=np.empty(0), dim=3, faces=faces)
    rep = find_collisions(traj)
    assert rep.in_target  # vertex 3 lies on triangle 0 in S[1]
    assert not rep.collision_free


@pytest.mark.parametrize("flat_first", [True, False])
def test_check_of_a_flattened_mesh_answers_instead_of_an_internal_error(tmp_path, capsys, flat_first):
    trimesh = pytest.importorskip("trimesh")
    m = trimesh.creation.icosphere(2)
    v = np.asarray(m.vertices, dtype=np.float64)
    flat = v * [1.0, 1.0, 0.0]
    a = write_shape(tmp_path / "sphere.vtk", Shape(v, np.asarray(m.faces)))
    b = write_shape(tmp_path / "flat.vtk", Shape(flat, np.asarray(m.faces)))
    pair = [b, a] if flat_first else [a, b]
    code, out, err = run(["check", *pair, "--json"], capsys)
    assert "internal error" not in err
    assert code in (0, 1), err
    json.loads(out)


def test_a_source_with_many_contacts_is_checked_in_bounded_time(tmp_path):
    """S[0] = caudate_a flattened: 9748 element pairs already meeting. At 9c155c7 _exclusions looped in
    Python over every pair of elements near them (about 110 s per method; rotflow check did not end in
    120 s); fixed by 3700e03 (about 3 s)."""
    a, b = read_shape(CAUDATE_A), read_shape(CAUDATE_B)
    flat = a.points.copy()
    flat[:, 2] = 0.0
    np.save(tmp_path / "flat.npy", flat)
    np.save(tmp_path / "b.npy", _turn_z(b.points, 90.0))
    np.save(tmp_path / "faces.npy", a.faces)
    code = textwrap.dedent("""
        import numpy as np
        from rotflow import flow_between
        from rotflow.collisions import find_collisions
        p0, p1, f = np.load("flat.npy"), np.load("b.npy"), np.load("faces.npy")
        rep = find_collisions(flow_between(p0, p1, faces=f, method="straight", align="none"), faces=f)
        print(len(rep.in_source))
    """)
    try:
        done = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, timeout=25)
    except subprocess.TimeoutExpired:
        pytest.fail("find_collisions took more than 25 s on a 1002-vertex mesh")
    assert done.returncode == 0, done.stderr
    assert int(done.stdout) > 1000


# -- a closed curve of three points ------------------------------------------------------------

def test_a_collinear_three_point_target_is_reported_as_meeting_itself(tmp_path, capsys):
    a, b = tmp_path / "tri.csv", tmp_path / "line.csv"
    np.savetxt(a, [[0, 0], [1, 0], [0, 1]], delimiter=",")
    np.savetxt(b, [[0, 0], [1, 0], [2, 0]], delimiter=",")
    code, out, err = run(["check", a, b, "--json"], capsys)
    assert code == 1
    rows = json.loads(out)
    assert rows["rotational"]["in_target"] >= 1 and rows["straight"]["in_target"] >= 1
    code, out, err = run(["check", a, b, "--repair", "--method", "rotational"], capsys)
    assert code == 2 and "S[1] itself" in err


# -- things that held: kept as regression tests -------------------------------------------------

def test_repair_when_the_target_intersects_itself_is_one_line_and_writes_nothing(caudates, tmp_path, capsys):
    p0, p1, f = caudates
    bad = p1.copy()
    c = bad.mean(axis=0)
    i = f[100, 0]
    bad[i] = c - (bad[i] - c)  # one vertex pushed through the far side
    a = write_shape(tmp_path / "a.vtk", Shape(p0, f))
    b = write_shape(tmp_path / "b_bad.vtk", Shape(bad, f))
    for argv in (["interpolate", a, b, "--repair", "-o", tmp_path / "out.npz"],
                 ["compare", a, b, "--repair", "--json"],
                 ["check", a, b, "--repair", "--picture", tmp_path / "pic.png"]):
        code, out, err = run(argv, capsys)
        assert code == 2 and out == "" and len(err.splitlines()) == 1 and "S[1] itself" in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.vtk", "b_bad.vtk"]


def test_medial_repair_is_refused_in_one_line(tmp_path, capsys):
    header = DATA / "srep" / "ellipsoid-5x5" / "header.xml"
    for argv in (["check", header, header, "--repair"], ["compare", header, header, "--repair"],
                 ["interpolate", header, header, "--repair", "-o", tmp_path / "m.npz"]):
        code, out, err = run(argv, capsys)
        assert code == 2 and out == "" and "--repair: medial models" in err
    assert not list(tmp_path.iterdir())


# -- an interrupt that arrives inside a numba kernel ----------------------------------------------

def _wrapped(exc_type):
    def boom(*args, **kwargs):
        try:
            raise exc_type()
        except exc_type as exc:  # what numba's dispatcher does with an exception raised inside it
            raise SystemError("CPUDispatcher(<function _table>) returned a result with an exception set") from exc
    return boom


@pytest.mark.parametrize("signal_exc, code_expected", [("KeyboardInterrupt", 130), ("Terminated", 143)])
def test_an_interrupt_inside_a_kernel_is_still_an_interrupt(monkeypatch, capsys, signal_exc, code_expected):
    import rotflow.collisions as collisions
    from rotflow._process import Terminated

    exc_type = KeyboardInterrupt if signal_exc == "KeyboardInterrupt" else Terminated
    monkeypatch.setattr(collisions, "find_collisions", _wrapped(exc_type))
    code, out, err = run(["check", CAUDATE_A, CAUDATE_B], capsys)
    assert code == code_expected, err
    assert "internal error" not in err and out == ""
