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


def test_group_tests_script_runs(tmp_path):
    out = tmp_path / "g.json"
    proc = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "group_tests.py"), "--quick", "--out", str(out)],
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    import json

    doc = json.loads(out.read_text())
    assert doc["count"] == 10 and doc["calibration"]["splits"] == 40
    assert 0 <= doc["calibration"]["pseudo-F"]["rate"] <= 1 and "random halvings (5 / 5)" in proc.stdout
