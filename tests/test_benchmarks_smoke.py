"""The benchmark scripts run (smoke size). Timing is never asserted in tests: see benchmarks/."""

import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_benchmark_script_runs():
    proc = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "run.py"), "--smoke"], capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    assert "3D sequence of 10 frames, per frame" in proc.stdout and "scipy RigidTransform" in proc.stdout


def test_memory_script_runs(tmp_path):
    proc = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "memory.py"), "--n", "2500", "--frames", "4", "--dir", str(tmp_path)],
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    assert "| .pvd | rotational |" in proc.stdout and "| .npz | straight |" in proc.stdout


def test_backends_script_runs():
    proc = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "backends.py"), "--smoke"], capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    assert "| vertices | numba (s) | numpy (s) |" in proc.stdout and "| 162 |" in proc.stdout
    assert "| `collide.chord_pass` |" in proc.stdout and "| `fit.neighbourhood_rotations` |" in proc.stdout  # the replay


def test_first_run_script_runs():
    proc = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "first_run.py"), "--smoke"], capture_output=True, text=True,
                          timeout=600)
    assert proc.returncode == 0, proc.stderr
    assert "| command | auto cold | auto warm |" in proc.stdout and "| `view -o v.html` | - |" in proc.stdout


def test_collisions_scale_script_runs():
    proc = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "collisions_scale.py"), "--smoke"], capture_output=True,
                          text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    assert "| 1,002 | 2,000 |" in proc.stdout and "collision-free |" in proc.stdout


def test_construct_script_runs():
    proc = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "construct.py"), "--smoke"], capture_output=True,
                          text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    assert "| case | vertices | time | keys | certificate |" in proc.stdout
    assert "| small_body | 242 |" in proc.stdout and "| free | 0 (0); original" in proc.stdout


def _quick_json(script, tmp_path):
    """Run ``benchmarks/script --quick`` with its JSON in tmp_path: the process and the JSON read back."""
    out = tmp_path / "out.json"
    proc = subprocess.run([sys.executable, str(ROOT / "benchmarks" / script), "--quick", "--out", str(out)],
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    return proc, json.loads(out.read_text())


def test_group_tests_script_runs(tmp_path):
    proc, doc = _quick_json("group_tests.py", tmp_path)
    assert doc["count"] == 10 and doc["calibration"]["splits"] == 40
    assert 0 <= doc["calibration"]["pseudo-F"]["rate"] <= 1 and "random halvings (5 / 5)" in proc.stdout


def test_mode_collisions_script_runs(tmp_path):
    proc, doc = _quick_json("mode_collisions.py", tmp_path)
    assert doc["modes"] == 1 and doc["sds"] == [-3, -2, -1, 1, 2, 3]
    assert [c["cohort"] for c in doc["cohorts"]] == ["meshes/bent", "srep-twist/bent/top"]
    # the radial s-reps store 11 spine atoms twice (22 boundary vertices welded); the meshes none
    assert [c["welded_vertices"] for c in doc["cohorts"]] == [0, 22]
    for cohort in doc["cohorts"]:
        assert cohort["members_self_intersecting"] == 0 and cohort["mean_contacts"] == 0  # the baseline is clean
        assert set(cohort["methods"]) == {"rotflow", "euclidean"}
        for m in cohort["methods"].values():
            assert m["shapes"] == len(m["rows"]) == 6 and [r["sd"] for r in m["rows"]] == doc["sds"]
            for key in ("self_intersecting", "invalid", "ipctk_agrees", "pymeshlab_agrees"):
                assert type(m[key]) is int and 0 <= m[key] <= m["shapes"], (key, m[key])
            assert m["self_intersecting"] == len(m["which"]) == sum(r["contacts"] > 0 for r in m["rows"])
            assert all(type(r["contacts"]) is int and r["contacts"] >= 0 for r in m["rows"])
            assert set(m["beyond"]["first"]) == {"mode 1 +", "mode 1 -"}
    assert "| meshes/bent (10) | rotflow |" in proc.stdout


def test_group_maps_script_runs(tmp_path):
    proc, doc = _quick_json("group_maps.py", tmp_path)
    assert "| method | components | any p_fwe <= 0.05 (FWER) |" in proc.stdout and "| rotflow | 13 |" in proc.stdout
    medial, meshes = doc["calibration"]
    assert medial["members"] == 45 and medial["locations"] == 168 and meshes["locations"] == 300
    for c in doc["calibration"]:
        assert set(c["maps"]) >= {"rotflow"} and len(c["maps"]) >= 2
        for s in [*c["maps"].values(), *c["global"].values()]:
            r = s.get("fwer", s)
            assert r["of"] == c["splits"] == 8 and 0 <= r["count"] <= r["of"] and 0 <= r["rate"] <= 1
            assert r["interval"][0] <= r["rate"] <= r["interval"][1]
        assert all(0 <= s["share_p"] <= 1 and 0 <= s["any_q"]["rate"] <= 1 for s in c["maps"].values())
    s = doc["srep-twist"]
    assert s["members"] == [20, 45] and 0 < s["p"] <= 1 and s["means_distance"] > 0
    assert set(s["maps"]) == {"rotflow", "euclidean hub+end", "euclidean end", "agreement_q"}
    for m in ("rotflow", "euclidean hub+end", "euclidean end"):
        r = s["maps"][m]
        assert 0 <= r["fwe"] <= s["spokes"] and 0 <= r["q"] <= s["spokes"] and sum(r["q_by_kind"].values()) == r["q"]
    for b in doc["bump"]:
        assert b["cohorts"] == 2 and b["vertices"] == 300 and 0 < b["bump_vertices_mean"] < b["far_vertices_mean"] < 300
        for r in b["methods"].values():
            assert all(0 <= r[level][w]["min"] <= r[level][w]["mean"] <= r[level][w]["max"] <= 1 for level in ("q", "fwe")
                       for w in ("bump", "far"))
