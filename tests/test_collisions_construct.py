"""Repair's last resort, constructed key shapes (rotflow.collisions.construct): the articulated body whose arms swing
through its torso on every candidate, a thin slab bent into a U, ends that touch or cross, hostile meshes, the CLI.

Every repaired path is checked again here, independently of the certificate it carries: rotflow's exact detector on
the returned flow, ipctk's static test at 129 evenly spaced times, both ends bit for bit. The shapes are small (a
242-vertex body, a 144-vertex slab) to keep the module to seconds; benchmarks/construct.py runs the 2,000-vertex ones.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from rotflow import flow_between, shapes
from rotflow.collisions import RepairError, find_collisions, repair
from rotflow.collisions.construct import ConstructInfo, construct_path, element_names
from rotflow.collisions.shell import ShellEnergy, dihedral_angles, hinges
from rotflow.examples import articulated_pair, bent_plate_pair

ipctk = pytest.importorskip("ipctk")

pytestmark = pytest.mark.usefixtures("numba_kernels")


def _ipctk_hits(flow, faces, n=129):
    """Times among n evenly spaced ones in [0, 1] at which ipctk's static test finds the mesh crossing itself."""
    f32 = np.ascontiguousarray(faces, dtype=np.int32)
    x0 = np.ascontiguousarray(flow.positions(0.0))
    mesh = ipctk.CollisionMesh(x0, ipctk.edges(f32), f32)
    return [float(t) for t in np.linspace(0.0, 1.0, n)
            if ipctk.has_intersections(mesh, np.ascontiguousarray(flow.positions(float(t))))]


def _area(x, f):
    a, b, c = x[..., f[:, 0], :], x[..., f[:, 1], :], x[..., f[:, 2], :]
    return 0.5 * np.linalg.norm(np.cross(b - a, c - a), axis=-1).sum(axis=-1)


@pytest.fixture(scope="module")
def body():
    """The small articulated pair, its unaligned rotational flow, the detector's verdict and the repair."""
    p0, p1, f = articulated_pair(rings=20, around=12)
    flow = flow_between(p0, p1, faces=f, align="none")
    before = find_collisions(flow, faces=f)
    fixed = repair(flow, faces=f, report=before)
    return p0, p1, f, flow, before, fixed


def test_both_paths_and_every_old_candidate_collide_on_the_articulated_pair(body):
    """The case this exists for: the paper's flow, the prealigned flow and the straight line all pass the arms through
    the torso, and repair without construction gives up as it did before."""
    p0, p1, f, flow, before, _ = body
    assert not before.collision_free
    for method, align in (("rotational", "rigid"), ("straight", "none")):
        assert not find_collisions(flow_between(p0, p1, faces=f, method=method, align=align), faces=f).collision_free
    with pytest.raises(RepairError, match="no collision-free flow found"):
        repair(flow, faces=f, report=before, construct=False)


def test_the_articulated_pair_is_repaired_by_constructed_keys_and_the_certificate_holds(body):
    p0, p1, f, flow, before, fixed = body
    info = fixed.repair_info
    assert info.method == "constructed keys" and info.before is before
    assert all(not a["collision_free"] for a in info.attempts[:-1]) and info.attempts[-1]["method"] == "constructed keys"
    again = find_collisions(fixed, faces=f)  # the exact check, run anew on the returned flow
    assert again.collision_free and again.in_source == [] and again.in_target == []
    assert info.after.collision_free and info.construct.certificate is info.after
    assert _ipctk_hits(fixed, f) == []
    np.testing.assert_array_equal(fixed.positions(0.0), p0)
    np.testing.assert_array_equal(fixed.positions(1.0), p1)
    # the keys are where the flow passes, at their times
    built = info.construct
    assert built.keys == len(built.key_times) >= 1 and all(0 < t < 1 for t in built.key_times)
    np.testing.assert_array_equal(fixed.times, [0.0, *built.key_times, 1.0])


def test_the_constructed_path_keeps_the_area_near_its_trend_and_reports_its_distortion_truly(body):
    p0, p1, f, flow, _, fixed = body
    d = fixed.repair_info.construct.distortion
    ts = np.linspace(0.0, 1.0, 65)  # the report's own sampling
    area = _area(fixed.positions(ts), f)
    dev = np.abs(area / ((1 - ts) * area[0] + ts * area[-1]) - 1).max()
    assert d["area"]["path"] == pytest.approx(dev, rel=1e-9) and dev < 0.02
    orig = _area(flow.positions(ts), f)
    assert d["area"]["original"] == pytest.approx(np.abs(orig / ((1 - ts) * orig[0] + ts * orig[-1]) - 1).max(), rel=1e-9)
    assert d["edge_strain"]["path"] < 0.1 < d["edge_strain"]["original"]  # the arms' edges, not stretched through
    assert d["volume"]["path"] is not None and d["volume"]["path"] < 0.05


def test_repair_info_to_dict_carries_the_keys_their_times_the_distortion_and_the_certificate(body):
    info = body[-1].repair_info
    doc = json.loads(json.dumps(info.to_dict()))
    assert doc["method"] == "constructed keys" and doc["keys"] == info.construct.keys
    assert doc["key_times"] == info.construct.key_times
    assert set(doc["distortion"]) == {"area", "volume", "edge_strain"}
    assert doc["certificate"]["collision_free"] is True and doc["certificate"]["chords"] > 0
    assert doc["construction"]["newton_steps"] > 0 and doc["first_collision_before"] == info.before.first_collision


def test_a_subdivision_adds_a_midpoint_key_where_one_step_collides():
    """One step (no interior key) cannot be free: the arms' rotational flow from S[0] to S[1] is the colliding one;
    the certificate finds it, and a key at t = 1/2 (solved from S[0]) is added, then more if needed."""
    p0, p1, f = articulated_pair(rings=20, around=12)
    path = construct_path(flow_between(p0, p1, faces=f, align="none"), f, steps=1, max_subdivisions=4)
    info = path.construct_info
    assert info.rounds[0] == {"keys": 0, "collision_free": False, "first_collision": info.rounds[0]["first_collision"]}
    assert info.rounds[-1]["collision_free"] and 0.5 in info.key_times
    assert find_collisions(path, faces=f).collision_free and _ipctk_hits(path, f) == []
    with pytest.raises(RepairError, match=r"still collides at t = .* after 0 subdivisions \(0 keys\)"):
        construct_path(flow_between(p0, p1, faces=f, align="none"), f, steps=1, max_subdivisions=0)


def test_a_thin_slab_bent_into_a_u_gets_a_certified_path():
    p0, p1, f = bent_plate_pair(12, 6, radius=0.12, thickness=0.08)
    flow = flow_between(p0, p1, faces=f, align="rigid")
    path = construct_path(flow, f)
    assert path.construct_info.certificate.collision_free
    assert find_collisions(path, faces=f).collision_free and _ipctk_hits(path, f) == []
    np.testing.assert_array_equal(path.positions(0.0), p0)
    np.testing.assert_array_equal(path.positions(1.0), p1)
    assert path.construct_info.distortion["area"]["path"] < 0.05


def _with_ball(p0, p1, f, c0, c1):
    """The body with a small separate ball (one more part of the same mesh) centred at c0 in S[0] and c1 in S[1]."""
    s, sf = shapes.icosphere(1)
    s = 0.15 * s
    return np.r_[p0, s + c0], np.r_[p1, s + c1], np.r_[f, sf + len(p0)]


@pytest.mark.parametrize("end", [0, 1])
def test_ends_that_cross_themselves_are_refused_with_the_elements_named(end):
    """A ball through the torso's surface at one end: every path to or from that end collides. S[1]: refused before any
    candidate (as always, now naming the elements); S[0]: the detector leaves S[0]'s contacts out of its verdict, so the
    candidates are tried, and the construction refuses once they fail."""
    p0, p1, f = articulated_pair(rings=20, around=12)
    inside, away = [0.0, 0.0, 0.69], [0.0, 0.0, 3.0]
    a, b, ff = _with_ball(p0, p1, f, *((inside, away) if end == 0 else (away, inside)))
    flow = flow_between(a, b, faces=ff, align="none")
    before = find_collisions(flow, faces=ff)
    pairs = before.in_source if end == 0 else before.in_target
    assert pairs and all(min(e) < len(p0) <= max(e2) or min(e2) < len(p0) <= max(e) for e, e2 in pairs)
    with pytest.raises(RepairError) as err:
        repair(flow, faces=ff, report=before)
    text = str(err.value)
    assert f"S[{end}]" in text and f"{len(pairs)} element pairs" in text
    assert element_names(pairs) in text  # each named: "edge 12-25 and triangle 243-250-251, ..."
    assert err.value.report is before
    with pytest.raises(RepairError, match=r"the ends themselves touch or cross"):
        construct_path(flow, ff)


def test_a_degenerate_triangle_and_coincident_vertices_are_refused_with_the_elements_named():
    p0, p1, f = articulated_pair(rings=20, around=12)
    i, j, k = f[100]
    flat = p0.copy()
    flat[i] = 0.5 * (flat[j] + flat[k])  # triangle 100 collapses onto its edge j-k
    flow = flow_between(flat, p1, faces=f, align="none")
    with pytest.raises(RepairError, match="the ends themselves touch or cross") as err:
        construct_path(flow, f)
    assert f"S[0] " in str(err.value) and f"(vertex {i} and edge {j}-{k}" in str(err.value)  # named first
    assert ((int(i),), (int(j), int(k))) in find_collisions(flow, faces=f).in_source
    twin = p1.copy()
    twin[7] = twin[150]  # two vertices of the target on top of each other
    flow = flow_between(p0, twin, faces=f, align="none")
    with pytest.raises(RepairError, match=r"S\[1\] \d+ element pairs \(vertex 7 and triangle") as err:
        construct_path(flow, f)
    named = str(err.value).split("(vertex 7 and triangle ")[1].split(",")[0]
    assert 150 in [int(v) for v in named.split("-")]  # a triangle of the vertex it sits on
    assert "S[0]" not in str(err.value)


def test_a_path_free_but_at_one_instant():
    """Two balls, one gliding past the other so that two vertices meet at t = 1/2 and nowhere else. repair's global blend
    frees it (a correct result, checked anew); the construction alone moves each ball by its own rigid motion and says
    that it cannot steer two parts apart."""
    s, sf = shapes.icosphere(1)
    s = 0.15 * s
    top, bot = np.argmax(s[:, 2]), np.argmin(s[:, 2])
    other = s + [s[top, 0] - s[bot, 0], s[top, 1] - s[bot, 1], s[top, 2] - s[bot, 2]]
    p0, p1 = np.r_[s - [1.0, 0, 0], other], np.r_[s + [1.0, 0, 0], other]
    f = np.r_[sf, sf + len(s)]
    flow = flow_between(p0, p1, faces=f, align="none")
    before = find_collisions(flow, faces=f)
    assert before.first_collision == pytest.approx(0.5, abs=1e-6)
    fixed = repair(flow, faces=f, report=before)
    assert fixed.repair_info.method != "constructed keys"
    assert find_collisions(fixed, faces=f).collision_free and _ipctk_hits(fixed, f) == []
    np.testing.assert_array_equal(fixed.positions(1.0), p1)
    with pytest.raises(RepairError, match="two separate parts"):
        construct_path(flow, f, max_subdivisions=1)


def test_hostile_arguments_are_refused_clearly():
    p0, p1, f = articulated_pair(rings=20, around=12)
    flow = flow_between(p0, p1, faces=f, align="none")
    with pytest.raises(ValueError, match="steps >= 1"):
        construct_path(flow, f, steps=0)
    with pytest.raises(ValueError, match="faces"):
        construct_path(flow, f[:, :2])
    with pytest.raises(ValueError, match="2D curves are not covered"):
        construct_path(flow_between(shapes.ellipse(16), shapes.ellipse(16) + 1.0), [[0, 1, 2]])


def test_without_ipctk_repair_says_what_to_install(body, monkeypatch):
    import importlib.util

    find = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name == "ipctk" else find(name, *a))
    _, _, f, flow, before, _ = body
    with pytest.raises(RepairError, match=r"no collision-free flow found .*pip install 'rotflow\[repair\]'"):
        repair(flow, faces=f, report=before)


def test_shell_gradient_and_dihedral_signs_against_finite_differences():
    """The energy's gradient by central differences at a perturbed shape between two targets, and the dihedral
    angle's gradient per hinge (the Gauss-Newton Hessian is J^T J of those, so a wrong sign would show here)."""
    p0, p1, f = articulated_pair(rings=8, around=6)
    shell = ShellEnergy(p0, p1, f)
    shell.set_time(0.4)
    rng = np.random.default_rng(3)
    x = p0 + 0.01 * rng.normal(size=p0.shape)
    _, g, hess = shell.derivatives(x)
    for _ in range(3):
        d = rng.normal(size=x.shape)
        h = 1e-6
        fd = (shell.energy(x + h * d) - shell.energy(x - h * d)) / (2 * h)
        assert fd == pytest.approx(float((g * d).sum()), rel=1e-5)
        assert float(d.ravel() @ (hess @ d.ravel())) >= 0  # positive semi-definite
    hh = hinges(f)
    assert len(hh) == 3 * len(f) // 2  # a closed mesh: every edge a hinge
    theta, grads = dihedral_angles(x, hh, gradient=True)
    d = rng.normal(size=x.shape)
    fd = (dihedral_angles(x + 1e-7 * d, hh) - dihedral_angles(x - 1e-7 * d, hh)) / 2e-7
    an = sum(np.einsum("ij,ij->i", gk, d[hh[:, col]]) for col, gk in enumerate(grads))
    np.testing.assert_allclose(fd, an, rtol=1e-4, atol=1e-6)


def test_construct_info_counts_its_keys():
    from rotflow.collisions import CollisionReport

    info = ConstructInfo([0.25, 0.5], {}, CollisionReport(True, None))
    assert info.keys == 2 and info.to_dict()["key_times"] == [0.25, 0.5]


def test_the_cli_repair_reports_the_constructed_keys_in_json_and_text(tmp_path, capsys):
    from rotflow.cli.main import main
    from rotflow.io import Shape, read_shape, write_shape

    p0, p1, f = articulated_pair(rings=20, around=12)
    a = write_shape(tmp_path / "arms_front.vtk", Shape(p0, f))
    b = write_shape(tmp_path / "arms_back.vtk", Shape(p1, f))
    code = main(["check", str(a), str(b), "--align", "none", "--repair", "--method", "rotational", "--json"])
    out, err = capsys.readouterr()
    assert code == 0, err
    row = json.loads(out)["rotational"]
    assert row["collision_free"] is True and row["first_collision"] is None  # the certificate is the row's verdict
    rep = row["repair"]
    assert rep["method"] == "constructed keys" and rep["keys"] == len(rep["key_times"]) > 0
    assert all(0 < t < 1 for t in rep["key_times"]) and rep["certificate"]["collision_free"] is True
    assert rep["distortion"]["area"]["path"] < rep["distortion"]["area"]["original"]
    series = tmp_path / "series.npz"
    code = main(["interpolate", str(a), str(b), "--align", "none", "--repair", "-o", str(series), "--steps", "5"])
    text, err = capsys.readouterr()
    assert code == 0, err
    assert f"so {rep['keys']} key shapes were constructed at t = " in text and "now collision-free" in text
    with np.load(series) as z:
        pos = z["positions"]
    np.testing.assert_array_equal(pos[0], read_shape(a).points)
    np.testing.assert_array_equal(pos[-1], read_shape(b).points)
