"""Which frames should meshes get: mesh normal frames against neighbourhood rotations (and the straight
line), scored on corresponding meshes and rigid copies by ``max_fa``, ``fa_excess``, ``vol_dev``,
``folds`` and ``rigid_res`` (the Procrustes residual of a rigid copy; 0 when every S[t] is congruent).
"""

from __future__ import annotations

from itertools import combinations

import numpy as np

from ... import metrics
from ...interpolate import flow_between
from ...so3 import matrix_from_axis_angle

__all__ = ["score", "compare_on_pairs", "rigid_copy", "VARIANTS"]

#: (label, flow_between keyword arguments)
VARIANTS = {
    "rotational, neighbourhood rotations": dict(method="rotational", frame_method="neighbourhood"),
    "rotational, mesh normal frames": dict(method="rotational", frame_method="normals"),
    "straight line": dict(method="straight", frame_method="neighbourhood"),
}


def rigid_copy(points, angle: float, axis=(1.0, 2.0, 0.5), shift=(30.0, -10.0, 5.0)) -> np.ndarray:
    """``points`` turned by ``angle`` about ``axis`` through their centroid and shifted."""
    p = np.asarray(points, dtype=np.float64)
    ax = np.asarray(axis, dtype=np.float64)
    rot = matrix_from_axis_angle(ax / np.linalg.norm(ax), angle)
    c = p.mean(axis=0)
    return (p - c) @ rot.T + c + np.asarray(shift)


def score(p0, p1, faces, times=None, **kwargs) -> dict:
    """The scores of one flow between meshes ``p0`` and ``p1`` with shared ``faces``."""
    times = np.linspace(0.0, 1.0, 21) if times is None else np.asarray(times)
    flow = flow_between(p0, p1, faces=faces, **{"align": "none", **kwargs})  # as measured in docs/frames.md
    summary = metrics.summarize(flow, times, faces=faces)  # the numbers rotflow compare reports
    return {
        "max_fa": summary["max_fa"],
        "fa_excess": summary["fa_excess"],
        "vol_dev": summary["size_dev"],
        "folds": summary["folds"],
        "rigid_res": float(metrics.procrustes_over_time(flow, times).max()),
    }


def compare_on_pairs(meshes, faces, *, angles=(0.0, np.pi / 2, 5 * np.pi / 6), pairs=None) -> list[dict]:
    """Score every variant on every pair of ``meshes``, each target also rigidly moved by ``angles``."""
    pairs = list(combinations(range(len(meshes)), 2)) if pairs is None else pairs
    rows = []
    for i, j in pairs:
        for ang in angles:
            target = rigid_copy(meshes[j], ang) if ang else meshes[j]
            for label, kw in VARIANTS.items():
                rows.append(dict(pair=(i, j), angle=float(ang), variant=label, **score(meshes[i], target, faces, **kw)))
    return rows


def markdown_table(rows) -> str:
    """Mean (and max) of each score per rigid angle and variant, as a Markdown table."""
    lines = [
        "| target turned by | variant | mean max FA | FA excess mean / max | volume deviation mean / max | folded triangles mean / max | pairs with folds |",
        "| --- | --- | --- | --- | --- | --- | --- |",
    ]
    keys = sorted({(r["angle"], r["variant"]) for r in rows}, key=lambda k: (k[0], list(VARIANTS).index(k[1])))
    for ang, var in keys:
        sel = [r for r in rows if r["angle"] == ang and r["variant"] == var]
        g = {k: np.array([r[k] for r in sel]) for k in ("max_fa", "fa_excess", "vol_dev", "folds")}
        lines.append(
            f"| {np.degrees(ang):.0f} deg | {var} | {g['max_fa'].mean():.4f} | {g['fa_excess'].mean():.4f} / "
            f"{g['fa_excess'].max():.4f} | {g['vol_dev'].mean():.4f} / {g['vol_dev'].max():.4f} | "
            f"{g['folds'].mean():.2f} / {g['folds'].max()} | {(g['folds'] > 0).sum()} of {len(sel)} |"
        )
    return "\n".join(lines)


def main(argv=None) -> int:
    """``python -m rotflow.cli.reproduce.frame_choice FILE.vtk ...``: print the comparison table."""
    import sys

    from ...io import read_shape

    meshes = [read_shape(f) for f in (sys.argv[1:] if argv is None else argv)]
    print(markdown_table(compare_on_pairs([m.points for m in meshes], meshes[0].faces)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
