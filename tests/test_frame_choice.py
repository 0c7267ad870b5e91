"""The documented default frames for meshes must stay the better choice on the real bent meshes."""

import numpy as np

from rotflow.cli.reproduce.frame_choice import compare_on_pairs, rigid_copy, score
from rotflow.interpolate import DEFAULT_FRAMES


def _mean(rows, variant, key):
    return np.mean([r[key] for r in rows if r["variant"] == variant])


def test_default_is_neighbourhood_and_wins_on_folds(bent_meshes):
    pts, faces = bent_meshes
    assert DEFAULT_FRAMES == "neighbourhood"
    rows = compare_on_pairs(pts, faces, angles=(np.pi / 2, 5 * np.pi / 6))  # all 45 pairs
    nb, nm, st = "rotational, neighbourhood rotations", "rotational, mesh normal frames", "straight line"
    assert _mean(rows, nb, "folds") < _mean(rows, nm, "folds")
    # both rotational variants keep FA far below the straight line once the target is turned
    for v in (nb, nm):
        assert _mean(rows, v, "fa_excess") < 0.1 * _mean(rows, st, "fa_excess")
        assert _mean(rows, v, "vol_dev") < 0.2 * _mean(rows, st, "vol_dev")


def test_rigid_copy_of_real_mesh_is_interpolated_rigidly(bent_meshes):
    pts, faces = bent_meshes
    for frames in ("neighbourhood", "normals"):
        s = score(pts[2], rigid_copy(pts[2], 2.8), faces, method="rotational", frame_method=frames)
        assert s["rigid_res"] < 1e-9 and s["folds"] == 0 and s["max_fa"] < 1e-9
    s = score(pts[2], rigid_copy(pts[2], 2.8), faces, method="straight")
    assert s["rigid_res"] > 0.1
