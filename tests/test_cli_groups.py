"""rotflow test: the global group test from a manifest, its outputs against the library on the same matrix, --json's
keys, and the refusals (exit 2, one line naming the file and line)."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest

import rotflow
from rotflow import shapes
from rotflow.cli.main import main
from rotflow.io import Shape, read_shape, write_shape
from rotflow.stats import mean_shape, test_groups
from conftest import DATA

BENT = [p for p in sorted((DATA / "bent").glob("*.vtk"))]


def run(argv, capsys):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def manifest(path, rows, header=("path", "group")):
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(header)
        w.writerows(rows)
    return path


@pytest.fixture(scope="module")
def curves(tmp_path_factory):
    """Eight straight and eight bent noisy ellipses as .csv curves, in two folders."""
    root = tmp_path_factory.mktemp("curves")
    rng = np.random.default_rng(0)
    rows = []
    for kind in ("straight", "bent"):
        (root / kind).mkdir()
        for i in range(8):
            c = shapes.ellipse(40, 2.0, 0.6) + rng.normal(scale=0.01, size=(40, 2))
            if kind == "bent":
                c = shapes.bend(c, 0.5)
            c = shapes.similarity_2d(c, angle=rng.uniform(-np.pi, np.pi), translation=rng.normal(size=2))
            write_shape(root / kind / f"c{i}.csv", Shape(c, None, True))
            rows.append((f"{kind}/c{i}.csv", kind))
    return root, rows


def test_a_planted_difference_is_found_and_the_outputs_agree_with_the_library(tmp_path, capsys, curves):
    root, rows = curves
    m = manifest(root / "m.csv", rows)
    out = tmp_path / "out"
    code, stdout, err = run(["test", m, "-o", out, "--permutations", "199", "--seed", "3", "--json"], capsys)
    assert code == 0, err
    doc = json.loads(stdout)
    assert {"groups", "statistic", "value", "p", "permutations", "energy", "seed", "align", "members"} <= set(doc)
    assert doc["groups"] == {"straight": 8, "bent": 8}
    assert doc["statistic"] == "pseudo-F" and doc["permutations"] == 199 and doc["seed"] == 3
    assert doc["p"] == doc["energy"]["p"] == 1 / 200 and doc["align"] == "rigid"
    saved = json.loads((out / "result.json").read_text())
    assert {k: saved[k] for k in doc if k != "output"} == {k: doc[k] for k in doc if k != "output"}
    assert saved["member_groups"]["straight/c0.csv"] == "straight"
    assert saved["rotflow"]["version"] == rotflow.__version__ and saved["rotflow"]["command"].startswith("rotflow test ")
    assert set(saved["files"]) == {"result.json", "distances.csv", "map.vtk", "map.png", "means.gif", "means.html"}
    assert {p.name for p in out.iterdir() if not p.name.startswith(".")} == set(saved["files"])
    with open(out / "distances.csv", newline="") as f:
        table = list(csv.reader(f))
    d = np.array([[float(v) for v in r[1:]] for r in table[1:]])
    x = np.stack([read_shape(root / p).points for p, _ in rows])
    r = test_groups(d, [g for _, g in rows], mean=mean_shape(x, closed=True, align="rigid"), permutations=199, seed=3)
    assert r.value == pytest.approx(doc["value"], rel=1e-12) and r.p == doc["p"]
    # the means and the map: the library's, on the same relabellings; map.vtk read back by pyvista
    assert doc["means"]["p"] == r.means.p and doc["means"]["value"] == pytest.approx(r.means.value, rel=1e-9)
    assert doc["means"]["distances"]["straight - bent"] == pytest.approx(r.means.distances[0, 1], rel=1e-9)
    v = doc["per_vertex"]
    assert v == {"fdr": 0.05, "significant": int(r.maps.significant.sum()), "of": 40, "statistic": "Hotelling T2",
                 "family_wise": int((r.maps.p_fwe <= 0.05).sum()), "locations": "vertices"}
    assert v["significant"] >= 30  # a bend moves every vertex of the curve
    import pyvista

    grid = pyvista.read(out / "map.vtk")
    assert grid.n_points == 40
    for name in ("p", "q", "p_fwe", "effect", "statistic"):
        np.testing.assert_allclose(grid.point_data[name], getattr(r.maps, {"statistic": "values"}.get(name, name)), rtol=1e-6)
    assert (np.asarray(grid.point_data["significant"]) == r.maps.significant).all()
    import imageio.v3 as iio

    assert iio.imread(out / "map.png").ndim == 3 and len(iio.imread(out / "means.gif", index=None)) > 10
    assert "intensity" in (out / "means.html").read_text() or "Magma" in (out / "means.html").read_text()
    # the same command again: refused without --force, repeated exactly with it
    code, _, err = run(["test", m, "-o", out, "--seed", "3"], capsys)
    assert code == 2 and "exists already; pass --force" in err
    code, stdout, _ = run(["test", m, "-o", out, "--permutations", "199", "--seed", "3", "--json", "--force"], capsys)
    assert code == 0 and json.loads(stdout) == doc
    # labels that cut across the kinds: no difference
    mixed = manifest(tmp_path / "mixed.csv", [(str(root / p), "xy"[i % 2]) for i, (p, _) in enumerate(rows)])
    code, stdout, err = run(["test", mixed, "-o", tmp_path / "mixed", "--seed", "3"], capsys)
    assert code == 0, err
    assert "PERMANOVA pseudo-F = " in stdout and "999 permutations, seed 3" in stdout
    mixed_result = json.loads((tmp_path / "mixed" / "result.json").read_text())
    assert mixed_result["p"] > 0.05 and mixed_result["means"]["p"] > 0.05
    assert mixed_result["per_vertex"]["significant"] <= 4


def test_medial_members_get_a_per_spoke_map_and_the_mean_model(tmp_path, capsys):
    from rotflow.io.medial import read_medial

    twist = DATA / "cohorts" / "srep-twist"
    rows = [(str(p), "bent") for p in sorted((twist / "bent").glob("*.vtk"))[:10]]
    rows += [(str(p), "control") for p in sorted((twist / "control").glob("top_*.vtk"))[:10]]  # k - 2 > 13 components
    m = manifest(tmp_path / "m.csv", rows)
    out = tmp_path / "out"
    code, stdout, err = run(["test", m, "-o", out, "--permutations", "199", "--seed", "0", "--json"], capsys)
    assert code == 0, err
    doc = json.loads(stdout)
    assert doc["kind"] == "medial" and doc["per_vertex"]["locations"] == "spokes"
    with open(out / "map.csv", newline="") as f:
        table = list(csv.DictReader(f))
    mean = read_medial(out / "mean.vtk")
    assert len(table) == doc["per_vertex"]["of"] == 2 * mean.n_atoms + len(mean.crest_atoms)
    assert [r["kind"] for r in table[:1] + table[mean.n_atoms:mean.n_atoms + 1] + table[-1:]] == ["up", "down", "crest"]
    assert sum(int(r["significant"]) for r in table) == doc["per_vertex"]["significant"] > 0
    assert all(0 < float(r["p"]) <= 1 and float(r["q"]) >= float(r["p"]) for r in table)
    assert {"map.png", "means.gif", "means.html", "mean.vtk", "map.csv"} <= {p.name for p in out.iterdir()}


def test_the_meshes_by_absolute_paths_with_a_drawn_seed(tmp_path, capsys):
    m = manifest(tmp_path / "m.csv", [(str(p), "ab"[i // 5]) for i, p in enumerate(BENT)])
    code, stdout, err = run(["test", m, "-o", tmp_path / "o", "--json", "--permutations", "99", "--align", "none"], capsys)
    assert code == 0, err
    doc = json.loads(stdout)
    assert doc["groups"] == {"a": 5, "b": 5} and doc["kind"] == "mesh" and doc["align"] == "none"
    seed = doc["seed"]
    code, stdout, _ = run(["test", m, "-o", tmp_path / "o2", "--json", "--permutations", "99", "--align", "none",
                           "--seed", seed], capsys)
    assert code == 0 and json.loads(stdout)["p"] == doc["p"]


def _refused(capsys, argv, *needles):
    code, stdout, err = run(argv, capsys)
    assert code == 2, err
    assert stdout == "" and len(err.strip().splitlines()) == 1, err
    for n in needles:
        assert n in err, err
    return err


def test_bad_manifests_are_refused_by_file_and_line(tmp_path, capsys, curves):
    root, rows = curves
    out = tmp_path / "out"
    one = manifest(root / "one.csv", rows[:8] + rows[8:9])
    _refused(capsys, ["test", one, "-o", out], f"{one}: line 10: group 'bent' has one member")
    single = manifest(root / "single.csv", rows[:8])
    _refused(capsys, ["test", single, "-o", out], f"{single}: every member is in group 'straight'")
    unknown = manifest(root / "unknown.csv", rows[:4] + [("straight/nope.csv", "straight")] + rows[8:12])
    _refused(capsys, ["test", unknown, "-o", out], f"{unknown}: line 6: no such file: straight/nope.csv")
    columns = manifest(root / "columns.csv", rows, header=("file", "group"))
    _refused(capsys, ["test", columns, "-o", out], f"{columns}: the manifest needs a header with the columns path and group",
             "missing: path")
    twice = manifest(root / "twice.csv", rows[:3] + [rows[0]] + rows[8:11])
    _refused(capsys, ["test", twice, "-o", out], f"{twice}: line 5: straight/c0.csv is also line 2")
    empty = manifest(root / "empty.csv", rows[:3] + [("straight/c3.csv", "")] + rows[8:11])
    _refused(capsys, ["test", empty, "-o", out], f"{empty}: line 5: empty group")
    _refused(capsys, ["test", root / "absent.csv", "-o", out], "absent.csv")
    # a member that does not correspond to the others: named by load_cohort
    write_shape(root / "odd.csv", Shape(shapes.ellipse(41), None, True))
    odd = manifest(root / "odd.csv.m.csv", rows[:3] + [("odd.csv", "straight")] + rows[8:11])
    _refused(capsys, ["test", odd, "-o", out], "odd.csv: has 41 vertices but", "the shapes must correspond")
    assert not out.exists()


def test_bad_options_are_refused(tmp_path, capsys, curves):
    root, rows = curves
    m = manifest(root / "opts.csv", rows)
    _refused(capsys, ["test", m, "-o", tmp_path / "o", "--permutations", "0"], "--permutations: expected 1 to")
    _refused(capsys, ["test", m, "-o", tmp_path / "o", "--seed", "-1"], "--seed: expected a non-negative integer")
    _refused(capsys, ["test", m, "-o", tmp_path / "o", "--fdr", "0"], "--fdr: expected a rate between 0 and 1")
    _refused(capsys, ["test", m, "-o", tmp_path / "o", "--fdr", "1.5"], "--fdr: expected a rate between 0 and 1")
    _refused(capsys, ["test", m, "-o", tmp_path / "o.json"], "rotflow test writes a folder")
    _refused(capsys, ["test", m, "-o", tmp_path / "o", "--workers", "2", "--scheduler", "tcp://x:1"], "not allowed with")
    _refused(capsys, ["test", m, "-o", tmp_path / "o", "--workers", "0"], "--workers: expected 1 to 256")
    assert not (tmp_path / "o").exists()


def test_too_few_members_are_said_before_anyone_reads_a_p(tmp_path, capsys, curves):
    root, rows = curves
    m = manifest(root / "tiny.csv", rows[:2] + rows[8:10])
    code, stdout, err = run(["test", m, "-o", tmp_path / "o", "--permutations", "99", "--seed", "1"], capsys)
    assert code == 0, err
    assert "note: 4 members in groups of 2, 2 have only 6 distinct labellings" in stdout
    assert "note: the per-vertex test has no power: each vertex has 3 components and the members less the groups are 2" in stdout
    saved = json.loads((tmp_path / "o" / "result.json").read_text())
    assert len(saved["notes"]) == 2 and saved["p"] >= 1 / 6 and saved["per_vertex"]["significant"] == 0
    # enough members: no note
    code, stdout, _ = run(["test", manifest(root / "eight.csv", rows[:4] + rows[8:12]), "-o", tmp_path / "o8",
                           "--permutations", "99", "--seed", "1"], capsys)
    assert code == 0 and "note:" not in stdout
