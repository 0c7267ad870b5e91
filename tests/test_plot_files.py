"""The picture writers of rotflow.plot write the files they name (and nothing else)."""

from __future__ import annotations

import numpy as np

from rotflow import RotationalFlow, shapes
from rotflow.plot.drawing import pyplot, save_figure
from rotflow.plot.figures import write_animation
from rotflow.plot.slices import write_slice_viewer
from rotflow.plot.viewer import write_viewer


def test_save_figure(tmp_path):
    fig, _ = pyplot().subplots(figsize=(1, 1))
    save_figure(fig, tmp_path / "x.png", dpi=20)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["x.png"]


def test_write_animation(tmp_path):
    images = [np.full((8, 8, 3), v, dtype=np.uint8) for v in (0, 255)]
    write_animation(tmp_path / "a.gif", images, fps=2)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.gif"]


def test_write_slice_viewer(tmp_path):
    path = tmp_path / "v.html"
    write_slice_viewer(path, [np.zeros((2, 2, 2), np.uint8)], [0.0], [np.zeros((1, 3))])
    assert path.stat().st_size > 1000


def test_write_viewer(tmp_path):
    a = shapes.ellipse(12)
    flows = {"rotational": RotationalFlow(a, np.eye(2), a + 1.0, np.eye(2))}
    write_viewer(tmp_path / "view.html", flows, [0.0, 1.0])
    page = (tmp_path / "view.html").read_text(encoding="utf-8")
    assert "<html>" in page and "Plotly.newPlot" in page
