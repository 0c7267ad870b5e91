"""Drawing helpers shared by rotflow's matplotlib figures (plots, medial figures, the paper).

matplotlib is the optional ``plot`` extra: :func:`pyplot` imports it on first use on the headless Agg
backend. Every text drawn from a file name or file content passes through :func:`literal`.
"""

from __future__ import annotations

import numpy as np

from .._optional import require

__all__ = ["literal"]

#: colour map of each method's drawings
METHOD_COLOURS = {"rotational": "viridis", "straight": "magma"}
#: unit direction of the light that :func:`shade` uses
LIGHT = np.array([0.4, -0.5, 0.75]) / np.linalg.norm([0.4, -0.5, 0.75])


def pyplot():
    """``matplotlib.pyplot`` on the headless Agg backend, imported on first use (an ImportError names the extra)."""
    mpl = require("matplotlib", "drawing pictures")
    mpl.use("Agg", force=False)
    import matplotlib.pyplot as plt

    return plt


def literal(text) -> str:
    r"""``text`` with every ``$`` escaped, so matplotlib draws it literally (``x$_$y.vtk`` would be mathtext and raise).

    Parameters
    ----------
    text : object
        Converted with ``str``.

    Examples
    --------
    >>> literal("x$_$y.vtk")
    'x\\$_\\$y.vtk'
    """
    return str(text).replace("$", "\\$")


def closed_loop(points, closed: bool = True) -> np.ndarray:
    """A curve's points ready to draw: the first repeated at the end when ``closed``."""
    p = np.asarray(points)
    return np.vstack([p, p[:1]]) if closed else p


def limits(arrays, pad: float = 0.05):
    """Common axis limits ``(lo, hi)`` of several point arrays (each (..., d)), padded by ``pad`` times their span."""
    arrays = [np.asarray(a, dtype=float) for a in arrays]
    allp = np.concatenate([a.reshape(-1, a.shape[-1]) for a in arrays])
    lo, hi = allp.min(axis=0), allp.max(axis=0)
    span = np.maximum(hi - lo, 1e-12)
    return lo - pad * span, hi + pad * span


def setup_2d(ax, lo=None, hi=None) -> None:
    """The 2D twin of :func:`setup_3d`: give 2D axes equal aspect, no ticks, and the limits ``lo``-``hi`` when given."""
    if lo is not None:
        ax.set(xlim=(lo[0], hi[0]), ylim=(lo[1], hi[1]))
    ax.set(aspect="equal", xticks=[], yticks=[])


def setup_3d(ax, lo, hi, elev: float, azim: float) -> None:
    """Give a 3D axes the limits ``lo``-``hi`` at true scale, the camera ``elev``/``azim`` (degrees), no decorations."""
    lo, hi = np.asarray(lo, dtype=float), np.asarray(hi, dtype=float)
    ax.set(xlim=(lo[0], hi[0]), ylim=(lo[1], hi[1]), zlim=(lo[2], hi[2]))
    ax.set_box_aspect(hi - lo, zoom=1.25)
    ax.view_init(elev=elev, azim=azim)
    ax.set_axis_off()


def shade(verts, base) -> np.ndarray:
    """RGBA colours of triangles ``verts`` (m, 3, 3) of colour ``base`` (one RGB(A), or one per triangle (m, 3 or 4)) lit
    by :data:`LIGHT`, two-sided so a fold stays visible (edge-on: 35%)."""
    verts = np.asarray(verts, dtype=float)
    n = np.cross(verts[:, 1] - verts[:, 0], verts[:, 2] - verts[:, 0])
    n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-300)
    lum = 0.35 + 0.65 * np.abs(n @ LIGHT)
    base = np.asarray(base, dtype=float)
    rgb = np.clip((base[:, :3] if base.ndim == 2 else base[None, :3]) * lum[:, None], 0, 1)
    return np.c_[rgb, np.ones(len(rgb))]


def check_times(paths: dict, times) -> None:
    """Raise ValueError unless every path (label -> (T, n, d)) holds one shape per time."""
    for label, pos in paths.items():
        if len(pos) != len(times):
            raise ValueError(f"paths[{label!r}] has {len(pos)} shapes for {len(times)} times")


def save_figure(fig, path, dpi: float = 110) -> None:
    """Save a figure (``.png``, ``.svg`` or ``.pdf``) and close it; a PNG's ``Software`` text is rotflow's provenance line,
    how ``--force`` knows the picture is rotflow's to replace (:func:`rotflow.io.atomic.owned_file`)."""
    from ..io.provenance import line

    plt = pyplot()
    png = str(path).lower().endswith(".png")
    fig.savefig(path, dpi=dpi, **({"metadata": {"Software": line(ascii=True)}} if png else {}))
    plt.close(fig)
