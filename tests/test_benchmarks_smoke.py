"""The benchmark scripts run (smoke size). Timing is never asserted in tests: see benchmarks/."""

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


def quick_run(script: str, out: Path):
    """Run ``benchmarks/<script> --quick --out <out>``: its stdout and the JSON it wrote."""
    import json

    proc = subprocess.run([sys.executable, str(ROOT / "benchmarks" / script), "--quick", "--out", str(out)],
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    return proc, json.loads(out.read_text())


def test_group_tests_script_runs(tmp_path):
    proc, doc = quick_run("group_tests.py", tmp_path / "g.json")
    assert doc["count"] == 10 and doc["calibration"]["splits"] == 40
    assert 0 <= doc["calibration"]["pseudo-F"]["rate"] <= 1 and "random halvings (5 / 5)" in proc.stdout


def test_group_maps_script_runs(tmp_path):
    proc, doc = quick_run("group_maps.py", tmp_path / "m.json")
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
