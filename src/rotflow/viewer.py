"""The browser viewer: one self-contained HTML file (plotly.js embedded, works offline).

A time slider and play/pause buttons drive the interpolation; the source and target are drawn
ghosted; the rotational flow and the straight line are shown side by side (2D curves or 3D meshes).
"""

from __future__ import annotations

import html

import numpy as np

from .io._optional import require

__all__ = ["viewer_figure", "write_viewer"]

_COLOURS = {"rotational": "#1f6fb2", "straight": "#c0392b"}


def _loop(p: np.ndarray, closed: bool) -> np.ndarray:
    return np.vstack([p, p[:1]]) if closed else p


def _trace(go, pos, faces, closed, colour, opacity, name, showlegend=True):
    if pos.shape[-1] == 3:
        if faces is None:
            return go.Scatter3d(x=pos[:, 0], y=pos[:, 1], z=pos[:, 2], mode="markers", marker=dict(size=2, color=colour),
                                opacity=opacity, name=name, showlegend=showlegend)
        f = np.asarray(faces)
        return go.Mesh3d(x=pos[:, 0], y=pos[:, 1], z=pos[:, 2], i=f[:, 0], j=f[:, 1], k=f[:, 2], color=colour,
                         opacity=opacity, flatshading=False, name=name, showlegend=showlegend,
                         lighting=dict(ambient=0.45, diffuse=0.7, specular=0.15))
    p = _loop(pos, closed)
    return go.Scatter(x=p[:, 0], y=p[:, 1], mode="lines", line=dict(color=colour, width=3 if opacity == 1 else 1.5),
                      opacity=opacity, name=name, showlegend=showlegend)


def viewer_figure(paths: dict, times, *, faces=None, closed: bool = True, title: str = "rotflow", marks=None):
    """A plotly figure with one panel per method, ghosted ends, animation frames and a slider.

    Parameters
    ----------
    paths : dict of str -> ndarray (T, n, d)
        Positions over ``times`` per method label ("rotational", "straight").
        Every array must have the same T and d; d = 2 draws curves, d = 3 meshes or points.
    times : array_like, shape (T,)
        The times of the rows of each path; they label the slider steps and animation frames.
    faces : array_like of int, shape (m, 3), optional
        Triangles (3D meshes); without them 3D points are drawn as markers.
    closed : bool
        Whether 2D curves are drawn closed (the last vertex joined to the first).
    title : str
        Figure title, shown as text (HTML-escaped, never interpreted as markup).
    marks : dict of str -> (float or None, ndarray (k, d)), optional
        Per method, the first collision's time t* and the points where elements meet
        (:func:`rotflow.collisions.find_collisions`); drawn as red crosses, the time in the panel title.
        A time of None labels the panel "collision-free".

    Returns
    -------
    plotly.graph_objects.Figure
        One panel per entry of ``paths``, in their order, each with the source and target ghosted
        and the moving shape animated by one frame per time.

    Raises
    ------
    ImportError
        If plotly is not installed (``pip install 'rotflow[view]'``).

    See Also
    --------
    write_viewer : the same figure written as a self-contained HTML page.

    Examples
    --------
    >>> import numpy as np
    >>> from rotflow import RotationalFlow, StraightFlow, shapes, so2
    >>> a = shapes.ellipse(16)
    >>> args = (a, np.eye(2), -a, so2.matrix_from_angle(np.pi))
    >>> t = np.linspace(0.0, 1.0, 5)
    >>> paths = {"rotational": RotationalFlow(*args).positions(t), "straight": StraightFlow(*args).positions(t)}
    >>> fig = viewer_figure(paths, t, title="half turn")
    >>> len(fig.frames), [a.text for a in fig.layout.annotations]
    (5, ['rotational flow', 'straight line'])
    """
    go = require("plotly.graph_objects", "the viewer")
    from plotly.subplots import make_subplots

    times = np.asarray(times, dtype=float)
    labels = list(paths)
    d = next(iter(paths.values())).shape[-1]
    kind = "scene" if d == 3 else "xy"
    names = ["rotational flow" if k == "rotational" else "straight line" if k == "straight" else k for k in labels]
    marks = marks or {}
    titles = []
    for k, name in zip(labels, names):
        if k in marks:
            t_star = marks[k][0]
            name += " (collision-free)" if t_star is None else f" (passes through itself at t* = {t_star:.3f}, marked)"
        titles.append(name)
    fig = make_subplots(rows=1, cols=len(labels), specs=[[{"type": kind}] * len(labels)], subplot_titles=titles,
                        horizontal_spacing=0.02)
    moving = []
    for c, label in enumerate(labels, start=1):
        pos = paths[label]
        first = c == 1
        fig.add_trace(_trace(go, pos[0], faces, closed, "#7f8c8d", 0.18, "source (t = 0)", first), row=1, col=c)
        fig.add_trace(_trace(go, pos[-1], faces, closed, "#2c3e50", 0.18, "target (t = 1)", first), row=1, col=c)
        fig.add_trace(_trace(go, pos[0], faces, closed, _COLOURS.get(label, "#1f6fb2"), 1.0, names[c - 1]), row=1, col=c)
        moving.append(len(fig.data) - 1)
        if label in marks and marks[label][0] is not None and len(marks[label][1]):
            q = np.asarray(marks[label][1], dtype=float).reshape(-1, d)
            name = f"collision at t* = {marks[label][0]:.3f}"
            if d == 3:
                tr = go.Scatter3d(x=q[:, 0], y=q[:, 1], z=q[:, 2], mode="markers", name=name,
                                  marker=dict(size=6, color="#e31a1c", symbol="x"))
            else:
                tr = go.Scatter(x=q[:, 0], y=q[:, 1], mode="markers", name=name,
                                marker=dict(size=12, color="#e31a1c", symbol="x"))
            fig.add_trace(tr, row=1, col=c)

    frames = []
    for k, t in enumerate(times):
        data = []
        for label in labels:
            p = paths[label][k]
            if d == 3:
                data.append(dict(type="mesh3d" if faces is not None else "scatter3d", x=p[:, 0], y=p[:, 1], z=p[:, 2]))
            else:
                q = _loop(p, closed)
                data.append(dict(type="scatter", x=q[:, 0], y=q[:, 1]))
        frames.append(go.Frame(name=f"{t:.4f}", data=data, traces=moving))
    fig.frames = frames

    anim = dict(frame=dict(duration=60, redraw=True), transition=dict(duration=0), mode="immediate")
    steps = [dict(label=f"{t:.2f}", method="animate", args=[[f"{t:.4f}"], anim]) for t in times]
    fig.update_layout(
        title=dict(text=html.escape(str(title)), x=0.5),  # file names are text, never markup
        sliders=[dict(active=0, steps=steps, currentvalue=dict(prefix="t = "), pad=dict(t=30), len=0.9, x=0.05)],
        updatemenus=[dict(type="buttons", direction="left", x=0.0, y=1.16, xanchor="left", yanchor="top",
                          buttons=[dict(label="Play", method="animate", args=[None, dict(anim, fromcurrent=True)]),
                                   dict(label="Pause", method="animate", args=[[None], dict(anim, mode="immediate")])])],
        legend=dict(orientation="h", x=0.5, xanchor="center", y=1.08),
        margin=dict(l=10, r=10, t=90, b=90),
        height=620,
    )
    allp = np.concatenate([p.reshape(-1, d) for p in paths.values()])
    lo, hi = allp.min(0), allp.max(0)
    pad = 0.05 * (hi - lo).max()
    if d == 3:
        span = hi - lo + 2 * pad
        for c in range(1, len(labels) + 1):
            key = "scene" if c == 1 else f"scene{c}"
            fig.layout[key].update(
                xaxis=dict(range=[lo[0] - pad, hi[0] + pad], visible=False),
                yaxis=dict(range=[lo[1] - pad, hi[1] + pad], visible=False),
                zaxis=dict(range=[lo[2] - pad, hi[2] + pad], visible=False),
                aspectmode="manual", aspectratio=dict(x=span[0] / span.max(), y=span[1] / span.max(), z=span[2] / span.max()),
            )
    else:
        fig.update_xaxes(range=[lo[0] - pad, hi[0] + pad], visible=False)
        for c in range(1, len(labels) + 1):
            fig.update_yaxes(range=[lo[1] - pad, hi[1] + pad], visible=False, scaleanchor=f"x{'' if c == 1 else c}", row=1, col=c)
    return fig


def write_viewer(path, paths: dict, times, *, faces=None, closed: bool = True, title: str = "rotflow", marks=None) -> None:
    """Write the viewer page: one HTML file with plotly.js inside it (no network needed).

    The page holds the figure of :func:`viewer_figure` (a few megabytes, most of it plotly.js) and
    does not start playing on its own.

    Parameters
    ----------
    path : str or path-like
        The HTML file to write; an existing file is overwritten.
    paths : dict of str -> ndarray (T, n, d)
        Positions over ``times`` per method label ("rotational", "straight").
    times : array_like, shape (T,)
        The times of the rows of each path.
    faces : array_like of int, shape (m, 3), optional
        Triangles (3D meshes); without them 3D points are drawn as markers.
    closed : bool
        Whether 2D curves are drawn closed.
    title : str
        Page title, shown as text.
    marks : dict of str -> (float or None, ndarray (k, d)), optional
        Per method, the first collision's time and the contact points, as in :func:`viewer_figure`.

    Raises
    ------
    ImportError
        If plotly is not installed (``pip install 'rotflow[view]'``).
    OSError
        If the file cannot be written.

    Examples
    --------
    >>> import os, tempfile
    >>> import numpy as np
    >>> from rotflow import RotationalFlow, shapes
    >>> a = shapes.ellipse(12)
    >>> t = np.linspace(0.0, 1.0, 3)
    >>> paths = {"rotational": RotationalFlow(a, np.eye(2), a + 1.0, np.eye(2)).positions(t)}
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     write_viewer(os.path.join(tmp, "view.html"), paths, t)
    ...     with open(os.path.join(tmp, "view.html"), encoding="utf-8") as f:
    ...         page = f.read()
    >>> "<html>" in page, "Plotly.newPlot" in page
    (True, True)
    """
    fig = viewer_figure(paths, times, faces=faces, closed=closed, title=title, marks=marks)
    fig.write_html(str(path), include_plotlyjs=True, full_html=True, auto_play=False,
                   config=dict(displaylogo=False, responsive=True))
