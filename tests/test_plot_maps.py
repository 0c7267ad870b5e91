"""Per-vertex maps (a group test's effect or p per vertex): figure_map outlines exactly the border of the
significant region, colours follow the values; animations and the viewer page colour a method's moving
shape by its values, and leave every other shape as it was."""

from __future__ import annotations

import base64
import json
import time

import numpy as np
import pytest

from rotflow import flow_between, shapes

pytest.importorskip("matplotlib")

from rotflow.plot.drawing import pyplot, shade  # noqa: E402
from rotflow.plot.figures import animation_frames, border_edges, figure_map  # noqa: E402


def _border_by_hand(faces, significant):
    """The border edges of the significant faces, counted one edge at a time (the test's own reading)."""
    sides = {}
    for tri in faces.tolist():
        sig = all(significant[v] for v in tri)
        for a, b in ((tri[0], tri[1]), (tri[1], tri[2]), (tri[2], tri[0])):
            sides.setdefault((min(a, b), max(a, b)), []).append(sig)
    return {e for e, s in sides.items() if any(s) and (not all(s) or len(s) == 1)}


def _outline(fig):
    """Per 3D view, the outline's segments as sorted vertex-coordinate pairs."""
    out = []
    for ax in fig.axes:
        segs = [seg for c in ax.collections if c.get_gid() == "outline" for seg in c._segments3d]
        out.append(segs)
    return out


def _cap():
    p, f = shapes.icosphere(3)
    return p, f, p[:, 2] > 0.6


def test_outline_is_the_border_of_a_significant_cap():
    p, f, sig = _cap()
    expected = _border_by_hand(f, sig)
    assert 20 < len(expected) < len(f)
    edges, beside = border_edges(f, sig)
    assert {tuple(e) for e in edges.tolist()} == expected
    assert sig[f[beside]].all()  # the face named beside each edge is a significant one
    fig = figure_map(p, f, p[:, 2], significant=sig, title="cap", label="effect (mm)")
    front, back = _outline(fig)[:2]
    assert front and back  # the cap's rim shows from both sides (elevation 20 degrees)
    key = {tuple(np.round(p[i], 9)): i for i in range(len(p))}
    drawn = [tuple(sorted(key[tuple(np.round(q, 9))] for q in seg)) for seg in front + back]
    assert set(drawn) == expected  # every border edge in one view or the other, nothing else
    assert len(front) + len(back) >= len(expected)
    assert [ax.get_title() for ax in fig.axes[:2]] == ["front", "back"]
    assert fig.axes[2].get_ylabel() == "effect (mm)"
    pyplot().close(fig)


def test_an_open_patch_borders_where_it_ends():
    p, f, sig = _cap()
    patch = f[sig[f].all(axis=1)]  # only the significant faces: every edge on the patch's rim has no face beyond
    edges, _ = border_edges(patch, sig)
    assert {tuple(e) for e in edges.tolist()} == _border_by_hand(f, sig)
    assert len(border_edges(f, np.zeros(len(p), bool))[0]) == 0
    assert len(border_edges(f, np.ones(len(p), bool))[0]) == 0  # the whole closed sphere: no border


def test_nothing_significant_draws_no_outline_and_colours_follow_the_values():
    p, f, _ = _cap()
    v = p[:, 2]
    fig = figure_map(p, f, v, significant=np.zeros(len(p), bool), title="none$")
    assert _outline(fig)[:2] == [[], []]
    assert fig._suptitle.get_text() == "none\\$"
    mesh = [c for c in fig.axes[0].collections if c.get_gid() == "map"][0]
    colours = mesh._facecolor3d  # per triangle in the given order (get_facecolor: sorted by depth)
    cm = pyplot().get_cmap("viridis")
    mean = v[f].mean(axis=1)
    norm = (mean - v.min()) / (v.max() - v.min())
    np.testing.assert_allclose(colours, shade(p[f], cm(norm)), atol=1e-6)
    low, high = colours[np.argmin(mean)], colours[np.argmax(mean)]
    assert low[2] > low[1] and high[1] > 2 * high[2]  # viridis: purple-blue at the bottom, yellow at the top
    pyplot().close(fig)


def test_curve_and_point_set_maps():
    e = shapes.ellipse(40)
    v = e[:, 1]
    sig = v > 0.5
    for closed, segments in ((True, 40), (False, 39)):
        fig = figure_map(e, None, v, significant=sig, closed=closed, label="p")
        ax = fig.axes[0]
        (lines,) = [c for c in ax.collections if c.get_gid() == "map"]
        assert len(lines.get_segments()) == segments
        i = np.arange(40)
        pairs = np.c_[i, np.roll(i, -1)][:segments]
        np.testing.assert_allclose(lines.get_array(), v[pairs].mean(axis=1))
        c = lines.get_facecolor() if len(lines.get_facecolor()) == segments else lines.to_rgba(lines.get_array())
        assert not np.allclose(c[np.argmin(lines.get_array())], c[np.argmax(lines.get_array())])
        (dots,) = [c for c in ax.collections if c.get_gid() == "significant"]
        np.testing.assert_allclose(dots.get_offsets(), e[sig])
        pyplot().close(fig)
    p, _, sig = _cap()
    fig = figure_map(p, None, p[:, 0], significant=sig)
    (rest,) = [c for c in fig.axes[0].collections if c.get_gid() == "map"]
    (marked,) = [c for c in fig.axes[0].collections if c.get_gid() == "significant"]
    assert len(marked.get_offsets()) == sig.sum() and len(rest.get_offsets()) == (~sig).sum()
    np.testing.assert_allclose(marked.get_edgecolor(), [[0.0, 0.0, 0.0, 1.0]])  # black edges on the significant only
    assert len(rest.get_edgecolor()) == 0 or (rest.get_edgecolor()[:, 3] == 0).all()
    np.testing.assert_allclose(marked.get_array(), p[sig, 0])
    pyplot().close(fig)


def _torus(nu, nv):
    u, w = np.meshgrid(np.linspace(0, 2 * np.pi, nu, endpoint=False), np.linspace(0, 2 * np.pi, nv, endpoint=False),
                       indexing="ij")
    p = np.stack([(3 + np.cos(w)) * np.cos(u), (3 + np.cos(w)) * np.sin(u), np.sin(w)], -1).reshape(-1, 3)
    i, j = np.meshgrid(np.arange(nu), np.arange(nv), indexing="ij")
    a, b = i * nv + j, ((i + 1) % nu) * nv + j
    c, d = ((i + 1) % nu) * nv + (j + 1) % nv, i * nv + (j + 1) % nv
    return p, np.concatenate([np.stack([a, b, c], -1).reshape(-1, 3), np.stack([a, c, d], -1).reshape(-1, 3)])


def test_a_10000_face_map_is_drawn_quickly():
    p, f = _torus(70, 72)
    assert len(f) == 10080
    figure_map(p[:3], np.array([[0, 1, 2]]), [0.0, 1.0, 2.0])  # imports paid before the clock starts
    start = time.perf_counter()
    fig = figure_map(p, f, p[:, 0], significant=p[:, 0] > 2.0)
    fig.canvas.draw()
    assert time.perf_counter() - start < 2.0
    assert sum(len(s) for s in _outline(fig)[:2]) > 0
    pyplot().close(fig)


def test_animation_values_colour_only_their_method():
    p, f = shapes.icosphere(2)
    paths = {"rotational": np.stack([p, 1.3 * p + 0.2]), "straight": np.stack([p, 1.3 * p])}
    plain = list(animation_frames(paths, [0.0, 1.0], faces=f, title="x"))
    none = list(animation_frames(paths, [0.0, 1.0], faces=f, title="x", values=None))
    assert all((a == b).all() for a, b in zip(plain, none))  # values=None: bit-identical frames
    coloured = list(animation_frames(paths, [0.0, 1.0], faces=f, title="x", values={"straight": p[:, 2]}))
    half = plain[0].shape[1] // 2
    for a, b in zip(plain, coloured):
        assert (a[:, :half] == b[:, :half]).all()  # the rotational panel is untouched
        assert (a[:, half:] != b[:, half:]).any(axis=2).mean() > 0.02  # the straight one is recoloured
    ranged = list(animation_frames(paths, [0.0, 1.0], faces=f, title="x", values={"straight": p[:, 2]},
                                   value_range=(-5.0, 5.0)))
    assert (ranged[1] != coloured[1]).any()
    e = shapes.ellipse(30)
    curves = {"rotational": np.stack([e, 1.4 * e])}
    a = list(animation_frames(curves, [0.0, 1.0], closed=False))
    b = list(animation_frames(curves, [0.0, 1.0], closed=False, values={"rotational": e[:, 0]}, value_cmap="magma"))
    assert a[0].shape == b[0].shape and (a[1] != b[1]).any()
    with pytest.raises(ValueError, match="values"):
        next(animation_frames(curves, [0.0, 1.0], values={"rotational": e[:5, 0]}))


# -- the viewer page --------------------------------------------------------------------------------


def _data(page: str) -> dict:
    start = page.index('id="rotflow-data">') + len('id="rotflow-data">')
    return json.loads(page[start:page.index("</script>", start)])


def _blob(data, i):
    b = data["blobs"][i]
    return np.frombuffer(base64.b64decode(b["data"]), dtype="<f4" if b["dtype"] == "f4" else "<i4")


def test_viewer_page_carries_the_intensity():
    from rotflow.plot.viewer import page_bytes_bound, viewer_page

    p, f = shapes.icosphere(3)
    flows = {m: flow_between(p, 1.4 * p + [1.0, 0, 0], faces=f, method=m) for m in ("rotational", "straight")}
    z = p[:, 2]
    spec = {"values": z, "cmin": -1.0, "cmax": 1.0, "title": "effect <mm>", "colorscale": "viridis"}
    page = viewer_page(flows, [0.0, 1.0], faces=f, colours={"rotational": spec})
    data = _data(page)
    rot, straight = data["panels"]
    trace = data["traces"][rot["moving"]]
    assert trace["type"] == "mesh3d" and "color" not in trace
    assert trace["colorscale"] == "Viridis" and (trace["cmin"], trace["cmax"]) == (-1.0, 1.0)
    assert trace["colorbar"]["title"]["text"] == "effect &lt;mm&gt;"
    assert rot["colour"]["where"] == "intensity"
    np.testing.assert_array_equal(_blob(data, rot["colour"]["values"]), z.astype(np.float32))
    assert straight["colour"] is None and data["traces"][straight["moving"]]["color"] == "#c0392b"
    both = viewer_page(flows, [0.0, 1.0], faces=f, colours={"rotational": spec, "straight": {**spec, "values": -z}})
    assert len(both.encode()) <= page_bytes_bound(len(p), len(f), methods=2, coloured=2)
    assert len(both) > len(viewer_page(flows, [0.0, 1.0], faces=f))
    scale = [[0.0, "#000000"], [1.0, "#ff0000"]]
    listed = _data(viewer_page(flows, [0.0, 1.0], faces=f, colours={"straight": {**spec, "colorscale": scale}}))
    assert listed["traces"][listed["panels"][1]["moving"]]["colorscale"] == scale
    for bad, match in (({**spec, "values": z[:10]}, "one per vertex"), ({**spec, "cmin": 2.0}, "cmin"),
                       ({**spec, "colorscale": "nope"}, "colorscale"), ({**spec, "values": z * np.nan}, "finite")):
        with pytest.raises(ValueError, match=match):
            viewer_page(flows, [0.0, 1.0], faces=f, colours={"rotational": bad})
    with pytest.raises(ValueError, match="no flow labelled"):
        viewer_page(flows, [0.0, 1.0], faces=f, colours={"other": spec})


def test_viewer_points_and_curves_are_coloured_by_markers():
    from rotflow.plot.viewer import viewer_page

    p, _ = shapes.icosphere(2)
    data = _data(viewer_page({"rotational": flow_between(p, 1.2 * p, method="rotational")}, [0.0, 1.0],
                             colours={"rotational": {"values": p[:, 0], "cmin": -1, "cmax": 1, "title": "x"}}))
    trace = data["traces"][data["panels"][0]["moving"]]
    assert trace["type"] == "scatter3d" and "color" not in trace["marker"] and data["panels"][0]["colour"]["where"] == "marker.color"
    e = shapes.ellipse(20)
    data = _data(viewer_page({"rotational": flow_between(e, 1.2 * e, method="rotational")}, [0.0, 1.0],
                             colours={"rotational": {"values": e[:, 0], "cmin": -1, "cmax": 1, "title": "x"}}))
    trace = data["traces"][data["panels"][0]["moving"]]
    assert trace["type"] == "scatter" and trace["mode"] == "lines+markers" and trace["marker"]["colorscale"] == "Viridis"
    np.testing.assert_array_equal(_blob(data, data["panels"][0]["colour"]["values"]), e[:, 0].astype(np.float32))
