"""Slices of warped volumes with the shape's contour: a picture (matplotlib) and a self-contained slice-viewer page (``slices.html``).

Coordinates are voxel indices; slices are drawn as stored (first in-plane axis right, second up),
never turned or mirrored. Given the image's RAS+ affine, both say where the patient is (letters,
view, radiological or neurological, true aspect, scale bar): docs/images.md.
"""

from __future__ import annotations

import base64
import html
import json
from importlib import resources

import numpy as np

__all__ = ["figure_slices", "write_slice_viewer", "slice_orientation", "VIEWER_BUDGET", "OBLIQUE_DEGREES"]

#: The most voxels (over all times) the viewer page holds; larger volumes are subsampled.
VIEWER_BUDGET = 24_000_000
#: The most times the viewer page holds (evenly chosen among the run's).
VIEWER_TIMES = 41
_AXES = ("i", "j", "k")
#: An affine whose voxel axes lie further than this from the nearest anatomical axes (nibabel's
#: obliquity) is called oblique in the pictures: the letters then name the nearest direction.
OBLIQUE_DEGREES = 1.0
_OPPOSITE = {"L": "R", "R": "L", "A": "P", "P": "A", "S": "I", "I": "S"}
_VIEW = {"L": "sagittal", "R": "sagittal", "A": "coronal", "P": "coronal", "S": "axial", "I": "axial"}


def slice_orientation(affine, axis: int, step: int = 1) -> dict:
    """Where the patient is on a slice across voxel ``axis`` (letters by ``nibabel.orientations.aff2axcodes``).

    Parameters
    ----------
    affine : array_like, shape (4, 4)
        Voxel-to-world affine, RAS+ millimetres.
    axis : int
        The voxel axis across the slice; the other two are drawn right and up.
    step : int
        Subsampling of the drawn voxels (scales the spacing).

    Returns
    -------
    dict
        ``left``, ``right``, ``bottom``, ``top`` (letters), ``view``, ``convention`` ("radiological",
        "neurological" or "" for sagittal), ``spacing`` (mm per drawn pixel, right and up), ``oblique`` (degrees).

    Examples
    --------
    >>> import numpy as np
    >>> o = slice_orientation(np.diag([1.0, 1.0, 2.0, 1.0]), 2)
    >>> o["left"], o["right"], o["bottom"], o["top"], o["view"], o["convention"], o["spacing"]
    ('L', 'R', 'P', 'A', 'axial', 'neurological', (1.0, 1.0))
    >>> o = slice_orientation(np.diag([-1.0, 1.0, 2.0, 1.0]), 1)
    >>> o["left"], o["right"], o["bottom"], o["top"], o["view"], o["convention"], o["spacing"]
    ('R', 'L', 'I', 'S', 'coronal', 'radiological', (1.0, 2.0))
    """
    from .._optional import require

    require("nibabel", "naming a slice's anatomical directions")
    import nibabel as nib

    a = np.asarray(affine, dtype=np.float64)
    codes = [c or "?" for c in nib.orientations.aff2axcodes(a)]  # None: an axis with no direction (a degenerate affine)
    u, v = [k for k in range(3) if k != axis]
    sizes = np.linalg.norm(a[:3, :3], axis=0) * int(step)
    right, top = codes[u], codes[v]
    convention = {"R": "neurological", "L": "radiological"}.get(right, "")
    with np.errstate(divide="ignore", invalid="ignore"):
        oblique = float(np.degrees(np.nanmax(nib.affines.obliquity(a)))) if "?" not in codes else 0.0
    return {"left": _OPPOSITE.get(right, "?"), "right": right, "bottom": _OPPOSITE.get(top, "?"), "top": top,
            "view": _VIEW.get(codes[axis], "slice"), "convention": convention,
            "spacing": (float(sizes[u]), float(sizes[v])), "oblique": oblique}


def scale_bar_length(extent: float) -> float:
    """A scale bar's length: 1, 2 or 5 times a power of ten, at most a quarter of ``extent``."""
    quarter = float(extent) / 4.0
    k = np.floor(np.log10(quarter))
    best = 10.0 ** k
    for m in (2.0, 5.0):
        if m * 10.0 ** k <= quarter:
            best = m * 10.0 ** k
    return float(best)


def _conventions_said(orients) -> str:
    """One sentence on how the slices are drawn: the letters, and radiological or neurological."""
    said = []
    for conv, who in (("radiological", "the patient's right on the viewer's left"),
                      ("neurological", "the patient's right on the viewer's right")):
        views = sorted({o["view"] for o in orients if o["convention"] == conv}, key=["sagittal", "coronal", "axial"].index)
        if views:
            said.append(f"{' and '.join(views)} slices {conv} ({who})")
    text = "Letters: the patient's directions from the image's affine (R/L right/left, A/P anterior/posterior, " \
           "S/I superior/inferior)"
    if orients and orients[0]["oblique"] > OBLIQUE_DEGREES:
        text += f"; the affine is oblique by {orients[0]['oblique']:.0f} degrees: each letter names the nearest direction"
    text += ". Drawn as stored, not reoriented" + (": " + "; ".join(said) if said else "") + "."
    return text


def plane_segments(points, faces, axis: int, value: float) -> np.ndarray:
    """Where a triangle mesh cuts the plane ``points[:, axis] = value``: one segment ``(2, 2)`` per cut triangle, in the other two axes."""
    p = np.asarray(points, dtype=np.float64)
    f = np.asarray(faces, dtype=np.int64).reshape(-1, 3)
    others = [a for a in range(3) if a != axis]
    h = p[:, axis] - value
    hf = h[f]
    above = hf > 0
    cut = above.any(axis=1) & ~above.all(axis=1)  # exactly two edges cross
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
    """A volume as uint8 display codes, and the window (intensities; default the 1st and 99.5th percentiles) or the sorted labels (label maps: 0 stays 0, the others 1.. in sorted order, modulo 255)."""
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


def _show(ax, plane, *, labels: bool, window, aspect=1.0):
    if labels:
        return ax.imshow(plane.T, origin="lower", cmap="tab20", interpolation="nearest", vmin=0, vmax=20, aspect=aspect)
    return ax.imshow(plane.T, origin="lower", cmap="gray", interpolation="nearest", vmin=window[0], vmax=window[1],
                     aspect=aspect)


def _letter(ax, text, x, y, ha, va):
    ax.text(x, y, text, transform=ax.transAxes, ha=ha, va=va, color="#ffd60a", fontsize=9, fontweight="bold",
            gid="orientation", bbox=dict(boxstyle="square,pad=0.1", facecolor="black", alpha=0.55, linewidth=0))


def figure_slices(volumes, times, contours, *, labels: bool = False, centre=None, title: str = "", affine=None):
    """The three orthogonal slices through ``centre`` at each time with the shape's contour (a matplotlib figure).

    Parameters
    ----------
    volumes : sequence of ndarray (X, Y, Z)
        The warped volumes, one column per time.
    times : sequence of float
    contours : sequence of (points (n, 3), faces (m, 3) or None)
        The shape per time in voxel indices; without faces, the points near the slice.
    labels : bool
        Label colours instead of grey levels.
    centre : array_like, shape (3,), optional
        The voxel the slices pass through; default the first shape's centroid.
    title : str
    affine : array_like, shape (4, 4), optional
        RAS+ affine: letters, views, true aspect and a scale bar (:func:`slice_orientation`).

    Examples
    --------
    >>> from rotflow import shapes
    >>> p, f = shapes.icosphere(1)
    >>> vol = np.zeros((12, 12, 12))
    >>> vol[3:9, 3:9, 3:9] = 1.0
    >>> fig = figure_slices([vol, vol], [0.0, 1.0], [(3 * p + 6, f)] * 2, affine=np.diag([-2.0, 2.0, 2.0, 1.0]))
    >>> len(fig.axes)  # six slices and the colour bar
    7
    >>> [t.get_text() for t in fig.axes[4].texts if t.get_gid() == "orientation"]  # axial: i right, j up
    ['R', 'L', 'P', 'A']
    """
    from .drawing import literal, pyplot

    plt = pyplot()
    volumes = list(volumes)
    n = len(volumes)
    shape = np.array(volumes[0].shape)
    if centre is None:
        centre = np.asarray(contours[0][0], dtype=np.float64).mean(axis=0)
    c = np.clip(np.round(np.asarray(centre, dtype=np.float64)), 0, shape - 1).astype(int)
    window = None if labels else to_bytes(volumes[0], labels=False)[1]
    orients = [slice_orientation(affine, axis) for axis in range(3)] if affine is not None else None
    fig, axes = plt.subplots(3, n, figsize=(2.6 * n + 1.4, 8.4), squeeze=False, layout="constrained")
    shown = None
    for col, (vol, t, (pts, faces)) in enumerate(zip(volumes, times, contours)):
        pts = np.asarray(pts, dtype=np.float64)
        for axis in range(3):
            ax = axes[axis, col]
            plane = np.take(vol, c[axis], axis=axis)
            o = orients[axis] if orients else None
            shown = _show(ax, plane, labels=labels, window=window, aspect=o["spacing"][1] / o["spacing"][0] if o else 1.0)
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
            if o:
                _letter(ax, o["left"], 0.02, 0.5, "left", "center")
                _letter(ax, o["right"], 0.98, 0.5, "right", "center")
                _letter(ax, o["bottom"], 0.5, 0.02, "center", "bottom")
                _letter(ax, o["top"], 0.5, 0.98, "center", "top")
                if col == n - 1:
                    from matplotlib.font_manager import FontProperties
                    from mpl_toolkits.axes_grid1.anchored_artists import AnchoredSizeBar

                    mm = scale_bar_length(plane.shape[0] * o["spacing"][0])
                    ax.add_artist(AnchoredSizeBar(ax.transData, mm / o["spacing"][0], f"{mm:g} mm", "lower right",
                                                  color="white", frameon=False, pad=0.3, borderpad=1.2, sep=2,
                                                  size_vertical=0.012 * plane.shape[1], gid="scale bar",
                                                  fontproperties=FontProperties(size=7)))
            if col == 0:
                what = f"{o['view']}, " if o else ""
                conv = f"\n{o['convention']}" if o and o["convention"] else ""
                ax.set_ylabel(f"{what}{_AXES[axis]} = {c[axis]}  ({_AXES[others[0]]} right, {_AXES[others[1]]} up){conv}",
                              fontsize=8)
            if axis == 0:
                ax.set_title(f"t = {t:.3g}", fontsize=10)
    if not labels and shown is not None:
        fig.colorbar(shown, ax=axes, shrink=0.5, label="intensity (grey window: 1st to 99.5th percentile "
                     "at the first time)")
    if title:
        fig.suptitle(literal(title), fontsize=10)
    if orients:
        fig.supxlabel(_wrap(_conventions_said(orients) + " Red: the shape at that time.", 40 * n + 30), fontsize=7)
    return fig


def _wrap(text: str, width: int) -> str:
    import textwrap

    return "\n".join(textwrap.wrap(text, max(40, width)))


def _b64(a) -> str:
    return base64.b64encode(np.ascontiguousarray(a).tobytes()).decode("ascii")


def slice_viewer_page(volumes, times, vertices, faces=None, *, labels: bool = False, step: int = 1,
                      title: str = "rotflow warp", note: str = "", affine=None, window=None) -> str:
    """The slice-viewer page as text: self-contained HTML (no network, no library) that cuts the contour itself; arguments as :func:`write_slice_viewer`."""
    vols = [np.asarray(v, dtype=np.uint8) for v in volumes]
    shape = vols[0].shape
    orient = None
    if affine is not None:
        orient = [slice_orientation(affine, axis, step) for axis in range(3)]
        note = (note + " " if note else "") + _conventions_said(orient)
    data = {
        "title": title, "note": note, "labels": bool(labels), "step": int(step), "shape": [int(s) for s in shape],
        "orient": orient, "window": None if window is None else [float(window[0]), float(window[1])],
        "times": [float(t) for t in times],
        "volumes": [_b64(np.asfortranarray(v).ravel(order="F")) for v in vols],  # i fastest, as the page indexes
        "vertices": [_b64(np.asarray(p, dtype="<f4").reshape(-1)) for p in vertices],
        "faces": None if faces is None else _b64(np.asarray(faces, dtype="<i4").reshape(-1)),
    }
    text = json.dumps(data).replace("</", "<\\/")
    from ..io.provenance import xml_comment

    template = resources.files("rotflow.plot").joinpath("slices.html").read_text(encoding="utf-8")
    page = template.replace("__TITLE__", html.escape(title)).replace("__DATA__", text)
    return page.replace("<!DOCTYPE html>\n", f"<!DOCTYPE html>\n<!--{xml_comment()}-->\n", 1)


def write_slice_viewer(path, volumes, times, vertices, faces=None, **kw) -> None:
    """Write the self-contained slice-viewer page (no network, no library) to ``path``; not atomic (the caller passes a temporary of :func:`rotflow.io.atomic_paths`).

    Parameters
    ----------
    path : str or Path
    volumes : sequence of ndarray of uint8, (X, Y, Z)
        Display codes per time (:func:`to_bytes`).
    times : sequence of float
    vertices : sequence of ndarray (n, 3)
        The shape per time, in voxel indices.
    faces : array_like of int, shape (m, 3), optional
        Triangles; without them, the points near the slice.
    **kw
        ``labels`` (codes are labels), ``step`` (the image's subsampling), ``title``, ``note``, ``affine`` (RAS+, as
        in :func:`figure_slices`), ``window`` (the intensities of grey levels 0 and 255).

    Examples
    --------
    ``write_slice_viewer("v.html", volumes, times, vertices, faces)`` writes the file (tests/test_plot_files.py).
    """
    with open(path, "w", encoding="utf-8") as f:
        f.write(slice_viewer_page(volumes, times, vertices, faces, **kw))
