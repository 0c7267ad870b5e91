"""Viewer page size and write time: one animation frame per step (the old page) against the page
that evaluates the flows itself (rotflow.plot.viewer), side by side in one run.

    python benchmarks/viewer.py                  # 10,242 v at 11 steps, 40,962 v at 21, 10^5 v at 21
    python benchmarks/viewer.py --quick          # the 10,242-vertex case only

Both pages draw the rotational flow and the straight line between an icosphere (trimesh) and a
bent, stretched copy, or for 10^5 vertices between two tori (400 x 250 grid); both start from the
built flows, so the old page's time includes evaluating the positions at every step and the new
page's includes its bounds (17 times). The old page is a small reimplementation of the previous
viewer: a plotly figure with one frame per step holding every vertex of both panels, written by
``fig.write_html`` with plotly.js embedded. Sizes are bytes on disk; the last column is what the new
page costs per vertex beyond plotly.js. Not a test: numbers are printed, never asserted.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time

import numpy as np


def _old_page(path, flows, times, faces) -> None:
    """The previous viewer's page: a mesh per panel, and one frame per time with every position."""
    import plotly.graph_objects as go
    from plotly.subplots import make_subplots

    paths = {m: f.positions(times) for m, f in flows.items()}
    fig = make_subplots(rows=1, cols=len(paths), specs=[[{"type": "scene"}] * len(paths)])
    moving = []
    for c, (m, p) in enumerate(paths.items(), start=1):
        for q, op in ((p[0], 0.18), (p[-1], 0.18), (p[0], 1.0)):
            fig.add_trace(go.Mesh3d(x=q[:, 0], y=q[:, 1], z=q[:, 2], i=faces[:, 0], j=faces[:, 1], k=faces[:, 2],
                                    opacity=op), row=1, col=c)
        moving.append(len(fig.data) - 1)
    fig.frames = [go.Frame(name=f"{t:.4f}", traces=moving,
                           data=[dict(type="mesh3d", x=p[k][:, 0], y=p[k][:, 1], z=p[k][:, 2]) for p in paths.values()])
                  for k, t in enumerate(times)]
    anim = dict(frame=dict(duration=60, redraw=True), transition=dict(duration=0), mode="immediate")
    fig.update_layout(sliders=[dict(steps=[dict(label=f"{t:.2f}", method="animate", args=[[f"{t:.4f}"], anim])
                                           for t in times])])
    fig.write_html(str(path), include_plotlyjs=True, full_html=True, auto_play=False)


def _pair(n: int):
    if n == 100_000:
        # the torus of tests/test_viewer_browser.py
        u, v = np.meshgrid(np.linspace(0, 2 * np.pi, 400, endpoint=False), np.linspace(0, 2 * np.pi, 250, endpoint=False),
                           indexing="ij")

        def torus(bend):
            r = 1 + 0.25 * bend * np.cos(2 * u)
            return np.stack([(3 + r * np.cos(v)) * np.cos(u), (3 + r * np.cos(v)) * np.sin(u),
                             r * np.sin(v) + bend * np.sin(u)], -1).reshape(-1, 3)

        i, j = np.meshgrid(np.arange(400), np.arange(250), indexing="ij")
        a, b = i * 250 + j, ((i + 1) % 400) * 250 + j
        c, d = ((i + 1) % 400) * 250 + (j + 1) % 250, i * 250 + (j + 1) % 250
        faces = np.concatenate([np.stack([a, b, c], -1).reshape(-1, 3), np.stack([a, c, d], -1).reshape(-1, 3)])
        return torus(0.0), torus(1.0), faces
    import trimesh

    sub = {642: 3, 10_242: 5, 40_962: 6}[n]
    s = trimesh.creation.icosphere(subdivisions=sub)
    p0 = np.asarray(s.vertices, dtype=float)
    x, y, z = p0.T
    p1 = np.stack([1.6 * x + 0.4 * z ** 2, y * (1 + 0.3 * x), 0.7 * z + 0.5 * np.sin(2 * x)], -1)
    return p0, p1, np.asarray(s.faces)


def _timed(fn):
    t = time.perf_counter()
    fn()
    return time.perf_counter() - t


def main(argv=None) -> int:
    from plotly.offline import get_plotlyjs

    from rotflow import flow_between
    from rotflow.plot.viewer import write_viewer

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="the 10,242-vertex case only")
    args = ap.parse_args(argv)
    cases = [(10_242, 11)] if args.quick else [(10_242, 11), (40_962, 21), (100_000, 21)]
    plotly_js = len(get_plotlyjs().encode("utf-8"))
    print(f"plotly.js: {plotly_js / 1e6:.2f} MB (in both pages)\n")
    print("| vertices | steps | old page | old write | new page | new write | size ratio | new bytes per vertex |")
    print("|---:|---:|---:|---:|---:|---:|---:|---:|")
    with tempfile.TemporaryDirectory() as tmp:
        for n, steps in [(642, 3)] + cases:  # the first, small, untimed: imports and compilation
            p0, p1, faces = _pair(n)
            flows = {m: flow_between(p0, p1, faces=faces, method=m) for m in ("rotational", "straight")}
            times = np.linspace(0.0, 1.0, steps)
            old, new = os.path.join(tmp, "old.html"), os.path.join(tmp, "new.html")
            t_old = _timed(lambda: _old_page(old, flows, times, faces))
            t_new = _timed(lambda: write_viewer(new, flows, times, faces=faces, title="bench"))
            s_old, s_new = os.path.getsize(old), os.path.getsize(new)
            os.remove(old), os.remove(new)
            if n == 642:
                continue
            print(f"| {n:,} | {steps} | {s_old / 1e6:.1f} MB | {t_old:.1f} s | {s_new / 1e6:.1f} MB | {t_new:.1f} s | "
                  f"{s_old / s_new:.1f} | {(s_new - plotly_js) / n:.0f} |", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
