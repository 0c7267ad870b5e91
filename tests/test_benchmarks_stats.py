"""benchmarks/shape_statistics.py runs (``--quick``) and writes its JSON and pictures. Timings are never asserted."""

import json
import os
import subprocess
import sys
from pathlib import Path

import imageio.v3 as iio
import pytest

# the module's fixture is costly: its tests stay on one xdist worker (--dist loadgroup), which runs it once
pytestmark = pytest.mark.xdist_group(__name__)

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = ROOT / "benchmarks" / "shape_statistics.py"


def _sreps():
    import importlib.util

    spec = importlib.util.spec_from_file_location("stats_bench", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture(scope="module")
def quick(tmp_path_factory):
    assert Path(_sreps().DEFAULT_SREPS, "bent").is_dir()
    out = tmp_path_factory.mktemp("stats")
    env = {key: value for key, value in os.environ.items() if key != "GEOMSTATS_PYTHON"}
    proc = subprocess.run([sys.executable, str(SCRIPT), "--quick", "--out", str(out / "statistics.json"), "--images", str(out)],
                          capture_output=True, text=True, timeout=600, env=env)
    assert proc.returncode == 0, proc.stderr
    return out, json.loads((out / "statistics.json").read_text()), proc.stdout


def test_json_has_every_section(quick):
    _, result, stdout = quick
    for key in ("pose_mean", "separation", "bending", "triangle", "mean_timing", "sreps"):
        assert key in result
    assert result["sreps"] == {"bent_top": 20, "control_top": 45, "control_bot": 45}
    # the 15 top members stored with the layout turned about the long axis are re-indexed, and then fit
    # the reference about as well as the unturned members do
    turned = result["turned"]
    assert turned["count"] == 15 and {g: len(v) for g, v in turned["members"].items()} == {"bent_top": 7, "control_top": 8}
    res = turned["control_residual_to_reference"]
    assert res["turned_reindexed"]["max"] < res["turned_as_stored"]["min"]
    assert res["turned_reindexed"]["median"] < 2 * res["unturned"]["median"] < res["turned_as_stored"]["median"]
    assert set(result["runs"]) == {"pose_mean", "separation", "bending", "triangle", "mean_timing"}
    pose = result["pose_mean"]
    assert pose["members"] == 40 and not pose["geomstats"]["available"]
    assert "geomstats: not available" in stdout
    # the rotflow mean and the scipy reference loop solve the same equation
    assert pose["rotflow_vs_scipy"]["position"] < 1e-9 and pose["rotflow_vs_scipy"]["frame"] < 1e-10
    assert result["separation"]["bent_vs_control_top/rigid/as_stored"]["up_spokes_flipped_after_reindexing"] == 15
    for case in ("bent_vs_control_top/rigid", "bent_vs_control_top/similarity", "all/rigid"):
        c = result["separation"][case]
        for kind in ("flow", "euclidean"):
            assert 0 < c[kind]["p"] <= 1 and 0 <= c[kind]["loo_nn"] <= 1
            assert set(c[kind]["modes"]) == {"explained", "cohen_d", "loo_nn_3_modes"}
            assert abs(sum(c[kind]["modes"]["explained"]) - 1) < 0.5
        assert set(c["winner"]) == {"ratio_z", "loo_nn"}
        assert c["up_spokes_flipped_after_reindexing"] == 0
    for what in ("meshes", "sreps"):
        b = result["bending"][what]
        res = b.get("rigid", b)
        for mean in ("rotational", "euclidean"):
            assert res[mean]["volume"] > 0 and 0 <= res[mean]["bending"] <= 180
    tri = result["triangle"]
    for what in ("meshes", "sreps"):
        for align in ("none", "rigid"):
            for kind in ("flow", "euclidean"):
                t = tri[what][align][kind]
                assert t["triples"] > 0 and 0 <= t["failures"] <= t["triples"]
                if kind == "euclidean":  # a true metric: never fails
                    assert t["failures"] == 0
    assert tri["meshes"]["none"]["flow"]["triples"] == 10 * 9 * 8
    assert len(result["mean_timing"]) == 4


def test_pictures_written(quick):
    out, _, _ = quick
    for name in ("stats-modes.png", "stats-explained.png", "stats-distances.png", "stats-bent-means.png"):
        image = iio.imread(out / name)
        assert image.ndim == 3 and image.shape[0] > 200 and image.shape[1] > 200
        assert image[..., :3].std() > 5  # not blank


def test_bending_angle_of_an_arc():
    import numpy as np

    module = _sreps()
    t = np.radians(np.linspace(-30.0, 30.0, 201))
    arc = np.stack([np.sin(t), 1.0 - np.cos(t), 0.0 * t], axis=1) * 10.0
    tube = np.concatenate([arc + [0.0, 0.0, 0.5], arc - [0.0, 0.0, 0.5]])
    assert abs(module.bending_angle(tube) - 60.0) < 6.0  # a quadratic fit of a 60 degree arc
    straight = np.stack([np.linspace(-10, 10, 50), np.zeros(50), np.zeros(50)], axis=1)
    assert module.bending_angle(np.concatenate([straight + [0, 0.5, 0], straight - [0, 0.5, 0]])) < 1e-6


def test_sections_merge_into_the_existing_json(quick, tmp_path):
    # a subset of sections replaces those keys of an existing JSON and keeps the others
    _, result, _ = quick
    out = tmp_path / "statistics.json"
    old = dict(result, pose_mean=dict(result["pose_mean"], kept=True))
    out.write_text(json.dumps(old))
    # bending: the cheapest section whose values hold no timing
    proc = subprocess.run([sys.executable, str(SCRIPT), "--quick", "--out", str(out), "--no-images", "--sections", "bending"],
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    new = json.loads(out.read_text())
    assert new["pose_mean"]["kept"] and new["separation"] == result["separation"] and new["triangle"] == result["triangle"]
    assert new["bending"] == result["bending"]  # the same computation again
    assert new["runs"]["bending"]["command"].endswith("--quick --sections bending")
    assert new["runs"]["separation"] == result["runs"]["separation"]
