"""The browser viewer: one self-contained HTML page (plotly.js embedded, offline) that evaluates the flows itself.

Per flow the page gets the few float32 numbers per vertex its closed form needs (rotational,
straight, aligned, key-frame flows and medial spokes: exact to about 1e-7 of the extent); anything
else is sampled at the given times and interpolated linearly. docs/viewer.md has the table.
"""

from __future__ import annotations

import base64
import hashlib
import html
import importlib.util
import json
from importlib import resources
from pathlib import Path

import numpy as np

from .._optional import require

__all__ = ["viewer_page", "write_viewer", "page_bytes_bound"]

_COLOURS = {"rotational": "#1f6fb2", "straight": "#c0392b"}
_SPOKE_COLOURS = {"up": "#1f6fb2", "down": "#c0392b", "crest": "#27ae60"}
#: Meshes of at least this many vertices are redrawn by writing plotly's WebGL buffers directly
#: (see viewer.js): plotly's own restyle takes about 4 s per 10^5-vertex panel in headless Chromium.
FAST_VERTICES = 20_000
#: Times the page's bounds are taken at (the axes' ranges, fixed while playing).
_BOUND_TIMES = 17


class _Blobs:
    """The page's arrays: float32 / int32, deduplicated by content, positions relative to ``centre``."""

    def __init__(self, centre: np.ndarray):
        self.centre = centre
        self.items: list[tuple[str, bytes]] = []
        self._seen: dict = {}

    def add(self, array, *, dtype: str = "f4", centred: bool = False) -> int:
        a = np.asarray(array, dtype=np.float64 if dtype == "f4" else np.int64)
        if centred:
            a = a - self.centre
        data = np.ascontiguousarray(a, dtype="<f4" if dtype == "f4" else "<i4").tobytes()
        key = (dtype, hashlib.sha1(data).digest())
        if key not in self._seen:
            self._seen[key] = len(self.items)
            self.items.append((dtype, data))
        return self._seen[key]

    def to_json(self) -> list:
        return [{"dtype": d, "data": base64.b64encode(b).decode("ascii")} for d, b in self.items]

    @property
    def nbytes(self) -> int:
        return sum(len(b) for _, b in self.items)


def _rotvec(axis, angle, d):
    angle = np.asarray(angle, dtype=np.float64).reshape(-1)
    if d == 2:
        return angle
    return np.asarray(axis, dtype=np.float64).reshape(-1, 3) * angle[:, None]


def _encode(flow, times, blobs: _Blobs, n: int, d: int) -> dict:
    """The page's description of ``flow`` (closed form where the class is known, else sampled)."""
    from ..align import AlignedFlow
    from ..flow import RotationalFlow, StraightFlow
    from ..keyframes import KeyframeFlow

    kind = type(flow)
    if isinstance(flow, np.ndarray):
        return _sampled(flow, times, blobs)
    if kind in (RotationalFlow, StraightFlow) and flow._p0.shape == (n, d):
        spec = {"kind": "line" if kind is StraightFlow else "helix",
                "x0": blobs.add(flow._p0, centred=True), "x1": blobs.add(flow._p1, centred=True)}
        if kind is RotationalFlow:
            spec["r"] = blobs.add(_rotvec(flow._axis, flow._angle, d))
        return spec
    if kind is AlignedFlow and flow.dim == d:
        return {"kind": "aligned", "inner": _encode(flow.inner, times, blobs, n, d), "angle": float(flow._angle),
                "axis": None if flow._axis is None else np.asarray(flow._axis, float).tolist(),
                "c0": (flow._c0 - blobs.centre).tolist(), "c1": (flow._c1 - blobs.centre).tolist(),
                "log_scale": float(flow._log_scale)}
    if kind is KeyframeFlow and flow.dim == d:
        return {"kind": "keys", "times": [float(t) for t in flow.times],
                "pieces": [_encode(p, times, blobs, n, d) for p in flow.pieces]}
    return _sampled(np.asarray(flow.positions(times), dtype=np.float64), times, blobs)


def _sampled(positions: np.ndarray, times, blobs: _Blobs) -> dict:
    times = np.asarray(times, dtype=np.float64)
    order = np.argsort(times, kind="stable")
    keep = order[np.r_[True, np.diff(times[order]) > 0]]  # increasing, each time once
    return {"kind": "sampled", "times": times[keep].tolist(), "x": blobs.add(positions[keep], centred=True)}


def _spoke_specs(flow, times, blobs: _Blobs) -> list[tuple[str, int, dict]]:
    """``(name, count, spec)`` per spoke kind (up, down, crest) of a medial flow; spec gives bases then tips."""
    from ..flow import RotationalFlow, StraightFlow
    from ..medial.flow import MedialFlow, MedialStraightFlow

    m0, m1 = flow.model0, flow.model1
    lengths = {"up": (m0.up_lengths, m1.up_lengths), "down": (m0.down_lengths, m1.down_lengths),
               "crest": (m0.crest_lengths, m1.crest_lengths)}
    hub = flow.hub_flow
    closed_form = ((type(flow) is MedialFlow and type(hub) is RotationalFlow)
                   or (type(flow) is MedialStraightFlow and type(hub) is StraightFlow))
    out = []
    for name in ("up", "down", "crest"):
        count = len(lengths[name][0])
        if not closed_form:
            models = [flow.model(float(t)) for t in times]
            ends = {"up": lambda m: (m.hubs, m.up_ends()), "down": lambda m: (m.hubs, m.down_ends()),
                    "crest": lambda m: (m.crest_bases, m.crest_ends())}[name]
            seq = np.stack([np.concatenate(ends(m)) for m in models])
            out.append((name, count, _sampled(seq, times, blobs)))
            continue
        u0, axis, angle = flow._spokes[name]
        spec = {"kind": "spokes", "u0": blobs.add(u0), "dir_r": blobs.add(_rotvec(axis, angle, 3)),
                "l0": blobs.add(lengths[name][0]), "l1": blobs.add(lengths[name][1]),
                "frame_r": None, "e0": None, "off0": None, "off1": None}
        crest = name == "crest"
        rotational = type(flow) is MedialFlow
        if crest and not rotational:  # straight: crest bases on their own straight lines
            spec.update(hub={"kind": "line", "x0": blobs.add(m0.crest_bases, centred=True),
                             "x1": blobs.add(m1.crest_bases, centred=True)},
                        n_hubs=count, atom=blobs.add(np.arange(count), dtype="i4"))
        else:
            spec.update(hub=_encode(hub, times, blobs, m0.n_atoms, 3), n_hubs=m0.n_atoms,
                        atom=blobs.add(flow._ca if crest else np.arange(m0.n_atoms), dtype="i4"))
        if rotational:
            spec.update(frame_r=blobs.add(_rotvec(hub._axis, hub._angle, 3)),
                        e0=blobs.add(np.broadcast_to(hub._e0, (m0.n_atoms, 3, 3))))
            if crest:
                spec.update(off0=blobs.add(flow._offset0), off1=blobs.add(flow._offset1))
        out.append((name, count, spec))
    return out


def _positions_at(value, t, times):
    if isinstance(value, np.ndarray):
        return value[int(np.argmin(np.abs(np.asarray(times) - t)))]
    return np.asarray(value.positions(float(t)), dtype=np.float64)


def _bounds(flows: dict, spokes: dict, times) -> tuple[np.ndarray, np.ndarray]:
    t0, t1 = float(np.min(times)), float(np.max(times))
    lo, hi = np.full(3, np.inf), np.full(3, -np.inf)

    def take(p):
        nonlocal lo, hi
        p = np.asarray(p, dtype=np.float64).reshape(-1, p.shape[-1])
        lo[: p.shape[1]] = np.minimum(lo[: p.shape[1]], p.min(0))
        hi[: p.shape[1]] = np.maximum(hi[: p.shape[1]], p.max(0))

    for value in flows.values():
        if isinstance(value, np.ndarray):
            take(value)
        else:
            for t in np.linspace(t0, t1, _BOUND_TIMES):
                take(_positions_at(value, t, times))
    for flow in spokes.values():
        for t in np.linspace(t0, t1, _BOUND_TIMES):
            m = flow.model(float(t))
            take(np.concatenate([m.up_ends(), m.down_ends(), m.crest_ends()]))
    return lo, hi


def _trace(faces, dim, colour, opacity, name, showlegend=True) -> dict:
    """An empty trace of plotly.js's figure JSON (the page fills its coordinates)."""
    if dim == 3 and faces is None:
        return dict(type="scatter3d", x=[], y=[], z=[], mode="markers", marker=dict(size=2, color=colour),
                    opacity=opacity, name=name, showlegend=showlegend)
    if dim == 3:
        return dict(type="mesh3d", x=[], y=[], z=[], color=colour, opacity=opacity, flatshading=False, name=name,
                    showlegend=showlegend, lighting=dict(ambient=0.45, diffuse=0.7, specular=0.15))
    return dict(type="scatter", x=[], y=[], mode="lines", line=dict(color=colour, width=3 if opacity == 1 else 1.5),
                opacity=opacity, name=name, showlegend=showlegend)


#: plotly.js's named colour scales (it falls back on its default, silently, for any other name)
_COLORSCALES = ("Greys", "YlGnBu", "Greens", "YlOrRd", "Bluered", "RdBu", "Reds", "Blues", "Picnic", "Rainbow", "Portland",
                "Jet", "Hot", "Blackbody", "Earth", "Electric", "Viridis", "Cividis")


def _colour_trace(trace: dict, spec: dict, label, n: int, blobs: _Blobs, right: float) -> dict:
    """Colour a panel's moving trace per vertex by ``spec`` (values, cmin, cmax, title, colorscale): plotly's keys set
    on ``trace``; returns the page's note of it (the values' blob, filled in by viewer.js)."""
    values = np.asarray(spec["values"], dtype=np.float64).reshape(-1)
    if len(values) != n:
        raise ValueError(f"colours[{label!r}]: expected {n} values (one per vertex), got {len(values)}")
    if not np.all(np.isfinite(values)):
        raise ValueError(f"colours[{label!r}]: the values must be finite")
    cmin, cmax = float(spec["cmin"]), float(spec["cmax"])
    if not (np.isfinite(cmin) and np.isfinite(cmax) and cmin < cmax):
        raise ValueError(f"colours[{label!r}]: expected finite cmin < cmax, got {cmin!r}, {cmax!r}")
    scale = spec.get("colorscale", "Viridis")
    if isinstance(scale, str):
        named = {s.lower(): s for s in _COLORSCALES}
        if scale.lower() not in named:
            raise ValueError(f"colours[{label!r}]: colorscale {scale!r} is not one of plotly's ({', '.join(_COLORSCALES)})")
        scale = named[scale.lower()]
    else:
        scale = [[float(f), str(c)] for f, c in scale]
    bar = {"title": {"text": html.escape(str(spec.get("title", "")))}, "x": right, "xanchor": "right", "len": 0.7,
           "thickness": 14}
    colour = {"colorscale": scale, "cmin": cmin, "cmax": cmax, "colorbar": bar, "showscale": True}
    if trace["type"] == "mesh3d":
        trace.pop("color", None)
        trace.update(colour, intensitymode="vertex")  # "intensity": filled in by viewer.js
        where = "intensity"
    else:
        marker = trace.setdefault("marker", {})
        marker.pop("color", None)
        marker.update(colour, size=marker.get("size", 6))
        if trace["type"] == "scatter":  # the markers carry the colours, the line between them grey
            trace.update(mode="lines+markers", line={**trace["line"], "color": "#95a5a6"})
        where = "marker.color"
    return {"values": blobs.add(values), "where": where}


def _plotly_js() -> str:
    """plotly.js as the plotly package bundles it, read without importing plotly's Python side (0.1-0.3 s)."""
    try:
        spec = importlib.util.find_spec("plotly")
    except ValueError:  # a module entry without a spec
        spec = None
    if spec is None or not spec.submodule_search_locations:
        require("plotly", "the viewer")  # not installed: refused with the extra to install
    return (Path(next(iter(spec.submodule_search_locations))) / "package_data" / "plotly.min.js").read_text(encoding="utf-8")


def _panel(c: int, k: int, dim: int) -> tuple[dict, dict, float]:
    """Panel ``c`` (1-based) of ``k`` side by side, laid out as plotly's make_subplots does (spacing 0.02): the
    keys that place a trace in it, its layout entries (their domains) and the centre of its width."""
    w = (1.0 - 0.02 * (k - 1)) / k
    x = [(c - 1) * (w + 0.02), (c - 1) * (w + 0.02) + w]
    tail = "" if c == 1 else str(c)
    if dim == 3:
        return {"scene": f"scene{tail}"}, {f"scene{tail}": {"domain": {"x": x, "y": [0.0, 1.0]}}}, 0.5 * (x[0] + x[1])
    layout = {f"xaxis{tail}": {"anchor": f"y{tail}", "domain": x}, f"yaxis{tail}": {"anchor": f"x{tail}", "domain": [0.0, 1.0]}}
    return {"xaxis": f"x{tail}", "yaxis": f"y{tail}"}, layout, 0.5 * (x[0] + x[1])


def _json_script(obj) -> str:
    """JSON that is safe inside ``<script>``: no ``<``, ``>`` or ``&`` appear raw."""
    text = json.dumps(obj, separators=(",", ":"), allow_nan=False)
    return text.replace("<", "\\u003c").replace(">", "\\u003e").replace("&", "\\u0026")


def viewer_page(flows: dict, times, *, faces=None, closed: bool = True, title: str = "rotflow", marks=None,
                spokes=None, seconds: float = 4.0, slider: str = "time", colours=None) -> str:
    """The viewer page's HTML: plotly.js, the flows' coefficients and the script ``viewer.js`` that evaluates them.

    Parameters
    ----------
    flows : dict of str -> flow or ndarray (T, n, d)
        Per method label, the flow drawn in its panel, or its positions sampled at ``times``.
    times : array_like, shape (T,)
        The slider's range; sampled flows are sampled at these times.
    faces : array_like of int, shape (m, 3), optional
        Triangles; without them 3D points are drawn as markers.
    closed : bool
    title : str
        HTML-escaped.
    marks : dict of str -> (float or None, ndarray (k, d)), optional
        Per method, the first collision's time (None: collision-free) and contact points (red crosses).
    spokes : dict of str -> medial flow, optional
        Per method, a medial flow whose spokes are drawn as moving segments.
    seconds : float
        How long Play takes from the first time to the last.
    slider : {"time", "sd"}
        Time t, or standard deviations along a mode (``rotflow modes``).
    colours : dict of str -> dict, optional
        Per method label, a colour per vertex of its moving shape: ``values`` (n,) finite, ``cmin`` < ``cmax`` (the
        colour scale's ends), ``title`` (the colour bar's, HTML-escaped) and ``colorscale`` (one of plotly's names,
        any case, or a plotly colour scale list ``[[0.0, "#440154"], ..., [1.0, "#fde725"]]``; default Viridis).
        A mesh gets them as plotly's ``intensity``, points and 2D curves as marker colours. Methods not given keep
        their constant colour.

    Returns
    -------
    str

    Examples
    --------
    >>> from rotflow import RotationalFlow, StraightFlow, shapes, so2
    >>> a = shapes.ellipse(16)
    >>> args = (a, np.eye(2), -a, so2.matrix_from_angle(np.pi))
    >>> page = viewer_page({"rotational": RotationalFlow(*args), "straight": StraightFlow(*args)}, [0.0, 1.0],
    ...                    title="half <turn>")
    >>> page.startswith("<!DOCTYPE html>"), "half &lt;turn&gt;" in page, "half <turn>" in page
    (True, True, False)
    """
    from ..tolerances import TOL

    js = _plotly_js()  # first: a missing plotly is refused before any work
    if slider not in ("time", "sd"):
        raise ValueError(f"slider: expected 'time' or 'sd', got {slider!r}")
    if not flows:
        raise ValueError("flows: give at least one flow to draw")
    times = np.asarray(times, dtype=np.float64).reshape(-1)
    if len(times) == 0 or not np.all(np.isfinite(times)):
        raise ValueError("times: expected finite times")
    spokes = dict(spokes or {})
    colours = dict(colours or {})
    if set(colours) - set(flows):
        raise ValueError(f"colours: no flow labelled {sorted(set(colours) - set(flows))[0]!r}")
    t0, t1 = float(times.min()), float(times.max())
    labels = list(flows)
    first = _positions_at(flows[labels[0]], t0, times)
    n, d = first.shape
    for k in labels:
        if _positions_at(flows[k], t0, times).shape != (n, d):
            raise ValueError(f"flows[{k!r}]: expected {n} points in {d}D like flows[{labels[0]!r}]")
    closed = bool(closed) and d == 2
    ends = np.concatenate([first, _positions_at(flows[labels[0]], t1, times)])
    centre = 0.5 * (ends.min(0) + ends.max(0))
    blobs = _Blobs(centre)

    names = ["rotational flow" if k == "rotational" else "straight line" if k == "straight" else k for k in labels]
    marks = marks or {}
    lo, hi = _bounds(flows, spokes, times)
    pad = 0.05 * float((hi[:d] - lo[:d]).max())
    ranges = [[float(lo[i] - pad), float(hi[i] + pad)] for i in range(d)]
    span = hi - lo + 2 * pad
    # plotly.js's figure JSON, written directly (plotly's Python figure objects took most of the page's time)
    layout = dict(title=dict(text=html.escape(str(title)), x=0.5),  # file names are text, never markup
                  legend=dict(orientation="h", x=0.5, xanchor="center", y=1.08),
                  margin=dict(l=10, r=10, t=90, b=20), height=620, annotations=[])
    traces, panels, mesh_traces = [], [], []
    for c, label in enumerate(labels, start=1):
        place, axes, middle = _panel(c, len(labels), d)
        for key, entry in axes.items():  # hidden axes over the page's bounds, equal scales
            if d == 3:
                entry.update({f"{a}axis": dict(range=ranges[i], visible=False) for i, a in enumerate("xyz")},
                             aspectmode="manual", aspectratio={a: float(span[i] / span.max()) for i, a in enumerate("xyz")})
            else:
                entry.update(range=ranges[key[0] == "y"], visible=False)
                if key[0] == "y":
                    entry["scaleanchor"] = place["xaxis"]
        layout.update(axes)
        text = names[c - 1]
        if label in marks:
            t_star = marks[label][0]
            text += " (collision-free)" if t_star is None else f" (passes through itself at t* = {t_star:.3f}, marked)"
        layout["annotations"].append(dict(text=text, x=middle, y=1.0, xref="paper", yref="paper", xanchor="center",
                                          yanchor="bottom", showarrow=False, font=dict(size=16)))
        show = c == 1
        ghosts = []
        ends = ((f"source (t = {t0:g})", f"target (t = {t1:g})") if slider == "time" else
                (f"{t0:+g} SD", f"{t1:+g} SD"))
        for t, colour, name in ((t0, "#7f8c8d", ends[0]), (t1, "#2c3e50", ends[1])):
            traces.append(_trace(faces, d, colour, 0.18, name, show) | place)
            ghosts.append({"trace": len(traces) - 1, "t": t})
        traces.append(_trace(faces, d, _COLOURS.get(label, "#1f6fb2"), 1.0, names[c - 1]) | place)
        moving = len(traces) - 1
        coloured = None
        if label in colours:
            right = c / len(labels) - 0.02 * (len(labels) - c) / len(labels)  # the panel's right edge (_panel)
            coloured = _colour_trace(traces[moving], colours[label], label, n, blobs, right)
        if faces is not None and d == 3:
            mesh_traces += [g["trace"] for g in ghosts] + [moving]
        if label in marks and marks[label][0] is not None and len(marks[label][1]):
            q = np.asarray(marks[label][1], dtype=float).reshape(-1, d)
            traces.append(dict(type="scatter3d" if d == 3 else "scatter", **dict(zip("xyz", q.T.tolist())), mode="markers",
                               name=f"collision at t* = {marks[label][0]:.3f}",
                               marker=dict(size=6 if d == 3 else 12, color="#e31a1c", symbol="x")) | place)
        spoke_list = []
        if label in spokes:
            for name, count, spec in _spoke_specs(spokes[label], times, blobs):
                traces.append(dict(type="scatter3d", x=[], y=[], z=[], mode="lines", name=f"{name} spokes", showlegend=show,
                                   line=dict(color=_SPOKE_COLOURS[name], width=3), connectgaps=False) | place)
                spoke_list.append({"trace": len(traces) - 1, "m": count, "flow": spec, "name": name})
        panels.append({"label": label, "moving": moving, "ghosts": ghosts, "spokes": spoke_list, "colour": coloured,
                       "shape": _encode(flows[label], times, blobs, n, d)})
    figure = {"data": traces, "layout": layout}
    data = {"dim": d, "n": n, "closed": closed, "centre": centre.tolist(), "tiny": TOL.tiny_half_angle,
            "t0": t0, "t1": t1, "seconds": float(seconds), "sd": slider == "sd", "fast_vertices": FAST_VERTICES, "faces": None, "mesh_traces": mesh_traces,
            "panels": panels, "traces": figure["data"], "layout": figure["layout"],
            "config": {"displaylogo": False, "responsive": True}}
    if faces is not None and d == 3:
        data["faces"] = blobs.add(np.asarray(faces).reshape(-1, 3), dtype="i4")
    data["blobs"] = blobs.to_json()
    script = resources.files("rotflow.plot").joinpath("viewer.js").read_text(encoding="utf-8")
    step = (t1 - t0) / 1000 if t1 > t0 else "any"
    from ..io.provenance import xml_comment

    return (
        f"<!DOCTYPE html>\n<html>\n<!--{xml_comment()}-->\n<head>\n<meta charset=\"utf-8\">\n"
        f"<title>{html.escape(str(title))}</title>\n"
        "<style>body{font-family:sans-serif;margin:8px}#rotflow-controls{display:flex;align-items:center;gap:12px;"
        "margin:4px 16px}#rotflow-t{flex:1}#rotflow-label{font-variant-numeric:tabular-nums;min-width:6em}</style>\n"
        "<script type=\"text/javascript\">window.PlotlyConfig = {MathJaxConfig: 'local'};</script>\n"
        f"<script type=\"text/javascript\">{js}</script>\n</head>\n<body>\n"
        "<div id=\"rotflow-plot\" style=\"height:620px\"></div>\n"
        "<div id=\"rotflow-controls\"><button id=\"rotflow-play\" type=\"button\">Play</button>"
        f"<input id=\"rotflow-t\" type=\"range\" min=\"{t0!r}\" max=\"{t1!r}\" step=\"{step}\" value=\"{t0!r}\" "
        f"aria-label=\"{'time' if slider == 'time' else 'standard deviations'}\"><span id=\"rotflow-label\">"
        f"{_slider_text(t0, slider)}</span></div>\n"
        f"<script type=\"application/json\" id=\"rotflow-data\">{_json_script(data)}</script>\n"
        f"<script type=\"text/javascript\">{script}</script>\n</body>\n</html>\n"
    )


def _slider_text(value: float, slider: str) -> str:
    """The slider's label, as viewer.js writes it: "t = 0.500" or "+1.50 SD"."""
    return f"t = {value:.3f}" if slider == "time" else f"{value:+.2f} SD"


def page_bytes_bound(n: int, n_faces: int = 0, *, methods: int = 2, samples: int = 0, coloured: int = 0) -> int:
    """Upper bound of a page's bytes: plotly.js, 64 kB, ``4 (9 + 3 samples) n`` per method, ``4 n`` per coloured
    method, 12 per triangle, times 4/3.

    Parameters
    ----------
    n, n_faces : int
        Vertices and triangles.
    methods : int
        Panels.
    samples : int
        Times sampled (0 when every flow is in closed form).
    coloured : int
        Panels coloured per vertex (``colours`` of :func:`viewer_page`).

    Returns
    -------
    int

    Examples
    --------
    >>> page_bytes_bound(1000, 2000) - page_bytes_bound(0)  # 128 bytes per vertex of a closed mesh
    128000
    >>> page_bytes_bound(1000, 2000, coloured=2) - page_bytes_bound(1000, 2000)  # float32 values, base64
    10666
    """
    raw = methods * 4 * (9 + 3 * samples) * n + 4 * coloured * n + 12 * n_faces
    return len(_plotly_js().encode("utf-8")) + 65536 + (4 * raw) // 3 + 4


def write_viewer(path, flows: dict, times, *, faces=None, closed: bool = True, title: str = "rotflow", marks=None,
                 spokes=None, seconds: float = 4.0, slider: str = "time", colours=None) -> None:
    """Write :func:`viewer_page` to ``path`` (overwritten); the page does not start playing on its own.

    Parameters
    ----------
    path : str or path-like
    flows, times, faces, closed, title, marks, spokes, seconds, slider, colours
        As for :func:`viewer_page`.

    Examples
    --------
    ``write_viewer("view.html", {"rotational": flow}, [0.0, 1.0])`` writes the file (tests/test_plot_files.py).
    """
    page = viewer_page(flows, times, faces=faces, closed=closed, title=title, marks=marks, spokes=spokes,
                       seconds=seconds, slider=slider, colours=colours)
    with open(path, "w", encoding="utf-8") as f:
        f.write(page)
