"""Slices of warped volumes with the shape's contour: a picture (matplotlib) and a slice-viewer page.

``rotflow warp`` (:mod:`rotflow.warping`) draws, for a few times, the three orthogonal slices
through the shape's centre with the contour where the shape at that time cuts each slice
(:func:`figure_slices`), and writes one self-contained HTML page (no network, no library) with a
slider over the times, one over the slices and a choice of the slicing axis, the contour drawn by
the page itself from the shape's triangles (:func:`write_slice_viewer`).

Coordinates are voxel indices of the image: a shape is passed as its points mapped by the inverse
of the image's affine (in the shapes' coordinates). Slices are drawn with the first in-plane axis
to the right and the second upwards.
"""

from __future__ import annotations

import base64
import html
import json

import numpy as np

__all__ = ["plane_segments", "to_bytes", "figure_slices", "slice_viewer_page", "write_slice_viewer",
           "VIEWER_BUDGET"]

#: The most voxels (over all times) the viewer page holds; larger volumes are subsampled.
VIEWER_BUDGET = 24_000_000
#: The most times the viewer page holds (evenly chosen among the run's).
VIEWER_TIMES = 41
_AXES = ("i", "j", "k")


def plane_segments(points, faces, axis: int, value: float) -> np.ndarray:
    """Where a triangle mesh cuts the plane ``points[:, axis] = value``: one segment per cut triangle.

    Parameters
    ----------
    points : array_like, shape (n, 3)
        Vertices (voxel indices).
    faces : array_like of int, shape (m, 3)
        Triangles.
    axis : int
        0, 1 or 2.
    value : float
        The plane.

    Returns
    -------
    ndarray, shape (s, 2, 2)
        Each segment's two end points in the plane's coordinates (the two other axes, in order).

    Examples
    --------
    >>> import numpy as np
    >>> p = np.array([[0.0, 0, -1], [1, 0, 1], [0, 1, 1]])
    >>> plane_segments(p, [[0, 1, 2]], 2, 0.0).round(3).tolist()
    [[[0.5, 0.0], [0.0, 0.5]]]
    """
    p = np.asarray(points, dtype=np.float64)
    f = np.asarray(faces, dtype=np.int64).reshape(-1, 3)
    others = [a for a in range(3) if a != axis]
    h = p[:, axis] - value
    hf = h[f]  # (m, 3)
    above = hf > 0
    cut = above.any(axis=1) & ~above.all(axis=1)  # such a triangle has exactly two edges that cross
    f, hf, above = f[cut], hf[cut], above[cut]
    if len(f) == 0:
        return np.zeros((0, 2, 2))
    ends = np.zeros((len(f), 2, 2))
    filled = np.zeros(len(f), dtype=np.int64)
    rows = np.arange(len(f))
    for e0, e1 in ((0, 1), (1, 2), (2, 0)):
        crosses = above[:, e0] != above[:, e1]
        a, b = hf[crosses, e0], hf[crosses, e1]
        q = p[f[crosses, e0]] + (a / (a - b))[:, None] * (p[f[crosses, e1]] - p[f[crosses, e0]])
        r = rows[crosses]
        ends[r, filled[r]] = q[:, others]
        filled[r] += 1
    return ends


def to_bytes(volume, *, labels: bool, window=None):
    """A volume as uint8 for display, and the window used.

    Parameters
    ----------
    volume : array_like
        The voxels.
    labels : bool
        Label maps: each distinct label gets its own code (0 stays 0; 1.. in sorted order of the
        labels, modulo 255).
    window : (float, float), optional
        Intensities: the values shown as black and white; default the 1st and 99.5th percentiles.

    Returns
    -------
    codes : ndarray of uint8, the volume's shape
    window : (float, float) or ndarray
        The window (intensities), or the sorted labels (labels).

    Examples
    --------
    >>> import numpy as np
    >>> codes, w = to_bytes(np.array([0.0, 5.0, 10.0]), labels=False, window=(0, 10))
    >>> codes.tolist(), w
    ([0, 127, 255], (0, 10))
    >>> to_bytes(np.array([0, 7, 3, 7]), labels=True)[0].tolist()
    [0, 2, 1, 2]
    """
    v = np.asarray(volume)
    if labels:
        values = np.unique(v) if window is None else np.asarray(window)
        nonzero = values[values != 0]
        code = np.searchsorted(nonzero, v) % 255 + 1
        return np.where(v == 0, 0, code).astype(np.uint8), values
    if window is None:
        lo, hi = np.percentile(v, [1.0, 99.5]) if v.size else (0.0, 1.0)
        window = (float(lo), float(hi) if hi > lo else float(lo) + 1.0)
    lo, hi = window
    scaled = np.clip((v.astype(np.float64) - lo) / (hi - lo), 0.0, 1.0)
    return (scaled * 255.0).astype(np.uint8), window


def _show(ax, plane, *, labels: bool, window):
    if labels:
        ax.imshow(plane.T, origin="lower", cmap="tab20", interpolation="nearest", vmin=0, vmax=20)
    else:
        ax.imshow(plane.T, origin="lower", cmap="gray", interpolation="nearest", vmin=window[0], vmax=window[1])


def figure_slices(volumes, times, contours, *, labels: bool = False, centre=None, title: str = ""):
    """The three orthogonal slices through ``centre`` at each time, with the shape's contour.

    Parameters
    ----------
    volumes : sequence of ndarray (X, Y, Z)
        The warped volumes, one per time (a few: one column each).
    times : sequence of float
    contours : sequence of (points (n, 3), faces (m, 3) or None)
        The shape at each time, in voxel indices; without faces its points near the slice are drawn.
    labels : bool
        Draw label colours instead of grey levels.
    centre : array_like, shape (3,), optional
        The voxel the slices pass through; default the first shape's centroid.
    title : str

    Returns
    -------
    matplotlib.figure.Figure

    Raises
    ------
    ImportError
        Without matplotlib (``pip install 'rotflow[plot]'``).

    Examples
    --------
    >>> import numpy as np
    >>> from rotflow import shapes
    >>> p, f = shapes.icosphere(1)
    >>> vol = np.zeros((12, 12, 12))
    >>> vol[3:9, 3:9, 3:9] = 1.0
    >>> fig = figure_slices([vol, vol], [0.0, 1.0], [(3 * p + 6, f)] * 2)
    >>> len(fig.axes)
    6
    """
    from .drawing import pyplot

    plt = pyplot()
    volumes = list(volumes)
    n = len(volumes)
    shape = np.array(volumes[0].shape)
    if centre is None:
        centre = np.asarray(contours[0][0], dtype=np.float64).mean(axis=0)
    c = np.clip(np.round(np.asarray(centre, dtype=np.float64)), 0, shape - 1).astype(int)
    window = None if labels else to_bytes(volumes[0], labels=False)[1]
    fig, axes = plt.subplots(3, n, figsize=(2.6 * n + 0.4, 7.8), squeeze=False)
    for col, (vol, t, (pts, faces)) in enumerate(zip(volumes, times, contours)):
        pts = np.asarray(pts, dtype=np.float64)
        for axis in range(3):
            ax = axes[axis, col]
            plane = np.take(vol, c[axis], axis=axis)
            _show(ax, plane, labels=labels, window=window)
            others = [a for a in range(3) if a != axis]
            if faces is not None:
                from matplotlib.collections import LineCollection

                ax.add_collection(LineCollection(plane_segments(pts, faces, axis, float(c[axis])), colors="#ff3b30",
                                                 linewidths=1.0))
            else:
                near = np.abs(pts[:, axis] - c[axis]) <= 0.5
                ax.plot(pts[near, others[0]], pts[near, others[1]], ".", color="#ff3b30", ms=2)
            ax.set_xlim(-0.5, plane.shape[0] - 0.5)
            ax.set_ylim(-0.5, plane.shape[1] - 0.5)
            ax.set_xticks([])
            ax.set_yticks([])
            if col == 0:
                ax.set_ylabel(f"{_AXES[axis]} = {c[axis]}  ({_AXES[others[0]]} right, {_AXES[others[1]]} up)", fontsize=8)
            if axis == 0:
                ax.set_title(f"t = {t:.3g}", fontsize=10)
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return fig


_PAGE = """<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>__TITLE__</title>
<style>
body { font-family: sans-serif; margin: 16px; background: #111; color: #eee; }
canvas { image-rendering: pixelated; border: 1px solid #444; background: #000; }
.row { margin: 6px 0; } label { display: inline-block; min-width: 7em; }
input[type=range] { width: 360px; vertical-align: middle; }
</style></head><body>
<h3 id="title"></h3>
<div class="row"><label for="time">time</label><input id="time" type="range" min="0" value="0" step="1">
 <span id="tval"></span></div>
<div class="row"><label for="slice">slice</label><input id="slice" type="range" min="0" value="0" step="1">
 <span id="sval"></span></div>
<div class="row"><label for="axis">axis</label><select id="axis"><option value="0">i</option>
<option value="1">j</option><option value="2" selected>k</option></select>
 <label for="contour" style="min-width:0">contour</label><input id="contour" type="checkbox" checked></div>
<canvas id="view"></canvas>
<p id="note" style="font-size: 80%; color: #aaa"></p>
<script id="data" type="application/json">__DATA__</script>
<script>
"use strict";
const D = JSON.parse(document.getElementById("data").textContent);
function bytes(b64) { const s = atob(b64); const a = new Uint8Array(s.length); for (let i = 0; i < s.length; i++) a[i] = s.charCodeAt(i); return a; }
const vols = D.volumes.map(bytes);
const verts = D.vertices.map(v => new Float32Array(bytes(v).buffer));
const faces = D.faces ? new Int32Array(bytes(D.faces).buffer) : null;
const [NX, NY, NZ] = D.shape;
const tS = document.getElementById("time"), sS = document.getElementById("slice"), aS = document.getElementById("axis");
const cB = document.getElementById("contour"), cv = document.getElementById("view"), g = cv.getContext("2d");
document.getElementById("title").textContent = D.title;
document.getElementById("note").textContent = D.note;
tS.max = D.times.length - 1;
const palette = [[0,0,0]];
for (let i = 1; i < 256; i++) { const h = (i * 0.618034) % 1; palette.push(hsv(h, 0.75, 1)); }
function hsv(h, s, v) { const i = Math.floor(h * 6), f = h * 6 - i, p = v * (1 - s), q = v * (1 - f * s), t = v * (1 - (1 - f) * s);
  const c = [[v,t,p],[q,v,p],[p,v,t],[p,q,v],[t,p,v],[v,p,q]][i % 6]; return c.map(x => Math.round(255 * x)); }
function dims(axis) { const n = [NX, NY, NZ]; const o = [0, 1, 2].filter(a => a != axis); return [n[axis], n[o[0]], n[o[1]], o]; }
function at(v, i, j, k) { return v[i + NX * (j + NY * k)]; }
function setAxis() { const [n] = dims(+aS.value); sS.max = n - 1; sS.value = Math.floor(n / 2); }
function draw() {
  const t = +tS.value, axis = +aS.value, s = +sS.value; const [n, w, h, o] = dims(axis);
  const scale = Math.max(1, Math.floor(560 / Math.max(w, h)));
  cv.width = w * scale; cv.height = h * scale;
  const img = g.createImageData(w, h), v = vols[t];
  for (let y = 0; y < h; y++) for (let x = 0; x < w; x++) {
    const idx = [0, 0, 0]; idx[axis] = s; idx[o[0]] = x; idx[o[1]] = y;
    const c = at(v, idx[0], idx[1], idx[2]); const p = 4 * ((h - 1 - y) * w + x);
    const rgb = D.labels ? palette[c] : [c, c, c];
    img.data[p] = rgb[0]; img.data[p + 1] = rgb[1]; img.data[p + 2] = rgb[2]; img.data[p + 3] = 255;
  }
  const off = document.createElement("canvas"); off.width = w; off.height = h; off.getContext("2d").putImageData(img, 0, 0);
  g.imageSmoothingEnabled = false; g.drawImage(off, 0, 0, w * scale, h * scale);
  document.getElementById("tval").textContent = "t = " + D.times[t].toPrecision(3);
  document.getElementById("sval").textContent = "ijk"[axis] + " = " + s + " of " + n + (D.step > 1 ? " (every " + D.step + "th voxel of the image)" : "");
  if (!cB.checked) return;
  g.strokeStyle = "#ff3b30"; g.lineWidth = 1.5; g.beginPath();
  const P = verts[t], X = q => (q + 0.5) * scale, Y = q => (h - 0.5 - q) * scale;
  if (faces) {
    for (let f = 0; f < faces.length; f += 3) {
      const pts = [];
      for (const [a, b] of [[0, 1], [1, 2], [2, 0]]) {
        const A = 3 * faces[f + a], B = 3 * faces[f + b]; const ha = P[A + axis] - s, hb = P[B + axis] - s;
        if ((ha > 0) != (hb > 0)) { const u = ha / (ha - hb);
          pts.push([P[A + o[0]] + u * (P[B + o[0]] - P[A + o[0]]), P[A + o[1]] + u * (P[B + o[1]] - P[A + o[1]])]); }
      }
      if (pts.length >= 2) { g.moveTo(X(pts[0][0]), Y(pts[0][1])); g.lineTo(X(pts[1][0]), Y(pts[1][1])); }
    }
    g.stroke();
  } else {
    g.fillStyle = "#ff3b30";
    for (let a = 0; a < P.length; a += 3) if (Math.abs(P[a + axis] - s) <= 0.5) g.fillRect(X(P[a + o[0]]) - 1, Y(P[a + o[1]]) - 1, 3, 3);
  }
}
tS.oninput = draw; sS.oninput = draw; cB.onchange = draw; aS.onchange = () => { setAxis(); draw(); };
setAxis(); draw();
window.rotflowSlices = { draw: draw, data: D, canvas: cv };
cv.dataset.ready = "1";
</script></body></html>
"""


def _b64(a) -> str:
    return base64.b64encode(np.ascontiguousarray(a).tobytes()).decode("ascii")


def slice_viewer_page(volumes, times, vertices, faces=None, *, labels: bool = False, step: int = 1,
                      title: str = "rotflow warp", note: str = "") -> str:
    """The slice-viewer page as text (self-contained HTML: no network, no library).

    Parameters
    ----------
    volumes : sequence of ndarray of uint8, (X, Y, Z)
        Display codes per time (:func:`to_bytes`), all of one shape.
    times : sequence of float
    vertices : sequence of ndarray (n, 3)
        The shape at each time, in the volumes' voxel indices.
    faces : array_like of int, shape (m, 3), optional
        Triangles: the page draws the cut of each slice; without them, the points near the slice.
    labels : bool
        Codes are labels (coloured), not grey levels.
    step : int
        The subsampling of the image the volumes hold (said on the page).
    title, note : str
        Shown on the page.

    Returns
    -------
    str

    Examples
    --------
    >>> import numpy as np
    >>> page = slice_viewer_page([np.zeros((2, 3, 4), np.uint8)], [0.0], [np.zeros((1, 3))])
    >>> page.startswith("<!DOCTYPE html>"), "http" in page
    (True, False)
    """
    vols = [np.asarray(v, dtype=np.uint8) for v in volumes]
    shape = vols[0].shape
    data = {
        "title": title, "note": note, "labels": bool(labels), "step": int(step), "shape": [int(s) for s in shape],
        "times": [float(t) for t in times],
        "volumes": [_b64(np.asfortranarray(v).ravel(order="F")) for v in vols],  # i fastest, as the page indexes
        "vertices": [_b64(np.asarray(p, dtype="<f4").reshape(-1)) for p in vertices],
        "faces": None if faces is None else _b64(np.asarray(faces, dtype="<i4").reshape(-1)),
    }
    text = json.dumps(data).replace("</", "<\\/")
    from .io.provenance import xml_comment  # the version and command line, as an HTML comment

    page = _PAGE.replace("__TITLE__", html.escape(title)).replace("__DATA__", text)
    return page.replace("<!DOCTYPE html>\n", f"<!DOCTYPE html>\n<!--{xml_comment()}-->\n", 1)


def write_slice_viewer(path, volumes, times, vertices, faces=None, **kw) -> None:
    """Write :func:`slice_viewer_page` to ``path`` (not atomic: a temporary of :func:`rotflow.io.atomic_paths`).

    Parameters
    ----------
    path : str or Path
    volumes, times, vertices, faces
        As :func:`slice_viewer_page`.
    **kw
        ``labels``, ``step``, ``title``, ``note``.

    Examples
    --------
    >>> import os, tempfile
    >>> import numpy as np
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     write_slice_viewer(os.path.join(tmp, "v.html"), [np.zeros((2, 2, 2), np.uint8)], [0.0], [np.zeros((1, 3))])
    ...     print(os.path.getsize(os.path.join(tmp, "v.html")) > 1000)
    True
    """
    with open(path, "w", encoding="utf-8") as f:
        f.write(slice_viewer_page(volumes, times, vertices, faces, **kw))
