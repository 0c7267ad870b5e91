"""benchmarks/warp_quality.py and warp_speed.py run (smoke size); their JSON is read back. Timing is never asserted."""

import json
import subprocess
import sys
from pathlib import Path

import pyvista  # noqa: F401 - the scripts need it (the io extra, in the test extra)

from conftest import DATA

ROOT = Path(__file__).resolve().parents[1]


def test_warp_quality_script_runs(tmp_path):
    out = tmp_path / "q.json"
    proc = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "warp_quality.py"), "--smoke", "--meshes", str(DATA / "bent"),
                           "--out", str(out), "--images", str(tmp_path)], capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stderr
    assert "| Dice rotflow | Dice TPS |" in proc.stdout and "| bent00-bent01 |" in proc.stdout
    doc = json.loads(out.read_text())
    (r,) = doc["results"]
    assert r["pair"] == ["g01_bent00", "g01_bent01"] and doc["settings"]["smoke"] is True
    for method in ("rotflow", "tps"):
        assert 0.0 <= r[method]["dice"] <= 1.0
        assert set(r[method]["labels"]) <= {0, 1}  # labels stay labels
    assert r["tps"]["residual_backward"]["max"] < 1e-6  # the spline interpolates its control points
    assert r["rotflow"]["inverse_consistency"]["max"] >= 0.0 and r["voxels"] == r["shape"][0] * r["shape"][1] * r["shape"][2]
    import imageio.v3 as iio

    for name in ("warp-dice.png", "warp-slices.png"):
        img = iio.imread(tmp_path / name)
        assert img.ndim == 3 and img.shape[0] > 100 and img.std() > 1  # a picture, not a blank


def test_warp_speed_script_runs(tmp_path):
    out = tmp_path / "s.json"
    proc = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "warp_speed.py"), "--smoke", "--out", str(out)],
                          capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stderr
    assert "map_coordinates" in proc.stdout and "voxels/s" in proc.stdout
    doc = json.loads(out.read_text())
    assert doc["settings"]["smoke"] is True
    assert doc["volume"]["voxels"] == doc["volume"]["shape"][0] * doc["volume"]["shape"][1] * doc["volume"]["shape"][2]
    assert doc["build"]["voxels_per_second"] > 0 and doc["frames"]["ratio_median"] > 0
    assert doc["vertices"] == 642
