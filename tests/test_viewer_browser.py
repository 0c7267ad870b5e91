"""The viewer page in real headless Chromium: it loads offline without errors, and the shapes it
draws at the slider's time (or the Play loop's) are the Python flows' positions at that time."""

import io

import numpy as np
import pytest

from rotflow import flow_between
from rotflow.cli.main import main
from rotflow.io import read_shape
from rotflow.cli.pair import DEFAULTS, pair_flow
from browser import FLAGS, chromium
from conftest import DATA

# the module's fixture is costly: its tests stay on one xdist worker (--dist loadgroup), which runs it once
pytestmark = pytest.mark.xdist_group(__name__)

A = str(DATA / "bent" / "g01_bent00.vtk")
B = str(DATA / "bent" / "g01_bent05.vtk")
ELL = str(DATA / "srep" / "ellipsoid-5x5" / "header.xml")
HIP = str(DATA / "srep" / "hippocampus-5x5" / "header.xml")
#: Drawn coordinates agree with Python's to this fraction of the shape's extent (float32 coefficients).
REL = 1e-5


@pytest.fixture(scope="module")
def browser():
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=chromium(), args=FLAGS[1:], headless=True)
        yield b
        b.close()


class Page:
    """One viewer page open in Chromium, with what it logged and tried to fetch."""

    def __init__(self, browser, path, timeout=120_000):
        self.page = page = browser.new_page(viewport={"width": 1200, "height": 700})
        self.problems, self.remote = [], []
        page.on("console", lambda m: self.problems.append(m.text) if m.type == "error" else None)
        page.on("pageerror", lambda e: self.problems.append(str(e)))

        def route(r):
            if r.request.url.startswith("file:"):
                r.continue_()
            else:  # the page must work offline: nothing may be fetched
                self.remote.append(r.request.url)
                r.abort()

        page.route("**/*", route)
        # every wait of the page, navigation included, gets the same allowance: playwright's default 30 s
        # for page.goto is what timed out the 100,000-vertex page on a busy machine
        page.set_default_timeout(timeout)
        page.set_default_navigation_timeout(timeout)
        page.goto(path.as_uri(), timeout=timeout)
        page.wait_for_function("() => document.getElementById('rotflow-plot').dataset.ready === '1'", timeout=timeout)

    def settled(self, timeout=120_000) -> float:
        """Wait until the page has drawn the time it was last asked for; that time."""
        self.page.wait_for_function("() => { const s = rotflowViewer.state; return !s.busy && s.drawn === s.t; }",
                                    timeout=timeout)
        return float(self.page.evaluate("() => rotflowViewer.state.drawn"))

    def slide(self, t) -> float:
        """Move the slider (its value, then an input event, as a drag does); the time drawn."""
        self.page.evaluate("(t) => { const s = document.getElementById('rotflow-t'); s.value = String(t);"
                           " s.dispatchEvent(new Event('input')); }", t)
        return self.settled()

    def click_slider(self, fraction) -> float:
        box = self.page.locator("#rotflow-t").bounding_box()
        self.page.mouse.click(box["x"] + box["width"] * fraction, box["y"] + box["height"] / 2)
        return self.settled()

    def play_for(self, ms) -> float:
        self.page.get_by_text("Play", exact=True).click()
        self.page.wait_for_timeout(ms)
        self.page.get_by_text("Pause", exact=True).click()
        return self.settled()

    def drawn(self, trace: int) -> np.ndarray:
        """The coordinates plotly holds for a trace, (k, d) (NaN where a line has a gap)."""
        cols = self.page.evaluate("(i) => { const d = document.getElementById('rotflow-plot')._fullData[i];"
                                  " return [d.x, d.y, d.z].filter(c => c).map(c => Array.from(c, v => v === null ? NaN : v)); }",
                                  trace)
        return np.array(cols, dtype=float).T

    def panels(self) -> list:
        return self.page.evaluate("() => JSON.parse(document.getElementById('rotflow-data').textContent).panels"
                                  ".map(p => ({label: p.label, moving: p.moving, spokes: p.spokes.map(s => [s.name, s.trace])}))")

    def clean(self):
        assert self.problems == [] and self.remote == []


def _not_blank(png: bytes) -> None:
    from PIL import Image

    img = np.asarray(Image.open(io.BytesIO(png)).convert("RGB")).astype(float)
    assert img.std() > 10  # not one flat colour
    assert len(np.unique(img.reshape(-1, 3), axis=0)) > 200  # shaded geometry, not just text


def _close(drawn, expected, extent):
    np.testing.assert_allclose(drawn, expected, rtol=0, atol=REL * extent)


def _extent(p):
    return float(np.ptp(p.reshape(-1, p.shape[-1]), axis=0).max())


def _flows(a, b, source, target, methods=("rotational", "straight"), **opts):
    return {m: pair_flow(a, b, source=source, target=target, method=m, opts={**DEFAULTS, **opts}) for m in methods}


def test_mesh_pair_both_methods_at_the_slider_time(browser, tmp_path):
    out = tmp_path / "view.html"
    assert main(["view", A, B, "-o", str(out), "--steps", "11", "-q"]) == 0
    a, b = read_shape(A), read_shape(B)
    flows = _flows(a, b, A, B)
    assert type(flows["rotational"]).__name__ == "AlignedFlow"  # the default: rigidly prealigned
    extent = _extent(a.points)
    page = Page(browser, out)
    panels = page.panels()
    assert [p["label"] for p in panels] == ["rotational", "straight"]
    shots = {}
    for t in (0.0, 0.37, 0.5, 1.0):
        drawn_t = page.slide(t)
        assert drawn_t == pytest.approx(t, abs=1e-12)
        for p in panels:  # both methods at the same time, one restyle
            _close(page.drawn(p["moving"]), flows[p["label"]].positions(drawn_t), extent)
        shots[t] = page.page.screenshot()
    drawn_t = page.click_slider(0.73)  # a real click on the range input
    assert 0.6 < drawn_t < 0.85
    for p in panels:
        _close(page.drawn(p["moving"]), flows[p["label"]].positions(drawn_t), extent)
    # the ghosts: source and target
    _close(page.drawn(0), a.points, extent)
    _close(page.drawn(1), b.points, extent)
    page.clean()
    _not_blank(shots[0.5])
    assert shots[0.0] != shots[0.5]
    page.page.close()


def test_2d_curve_played_and_keys(browser, tmp_path):
    from rotflow import shapes
    from rotflow.io import Shape, write_shape

    curve = shapes.bladder(60)
    write_shape(tmp_path / "a.csv", Shape(curve))
    write_shape(tmp_path / "b.csv", Shape(shapes.similarity_2d(shapes.bend(curve, 0.5), angle=2.0, scale=1.4, translation=(3, 1))))
    write_shape(tmp_path / "k.csv", Shape(shapes.similarity_2d(curve, angle=1.0, translation=(1, 2))))
    src, dst = str(tmp_path / "a.csv"), str(tmp_path / "b.csv")
    a, b = read_shape(src), read_shape(dst)
    extent = _extent(a.points)
    out = tmp_path / "v.html"
    assert main(["view", src, dst, "-o", str(out), "-q"]) == 0
    flows = _flows(a, b, src, dst)
    page = Page(browser, out)
    panels = page.panels()
    t = page.play_for(1500)  # seconds=4 per sweep: somewhere inside
    assert 0.05 < t < 1
    for p in panels:
        drawn = page.drawn(p["moving"])
        assert len(drawn) == len(curve) + 1 and (drawn[0] == drawn[-1]).all()  # closed
        _close(drawn[:-1], flows[p["label"]].positions(t), extent)
    t = page.slide(0.37)
    for p in panels:
        _close(page.drawn(p["moving"])[:-1], flows[p["label"]].positions(t), extent)
    _not_blank(page.page.screenshot())
    page.clean()
    page.page.close()

    # through a key shape (piecewise closed form) with translation-only prealignment
    out = tmp_path / "keys.html"
    assert main(["view", src, dst, "-o", str(out), "--key", f"{tmp_path / 'k.csv'}@0.4", "--align", "translate", "-q"]) == 0
    from rotflow.cli.pair import parse_key

    flows = _flows(a, b, src, dst, keys=[parse_key(f"{tmp_path / 'k.csv'}@0.4")], align="translate")
    assert type(flows["rotational"]).__name__ == "KeyframeFlow"
    page = Page(browser, out)
    for t in (0.2, 0.4, 0.77):
        t = page.slide(t)
        for p in page.panels():
            _close(page.drawn(p["moving"])[:-1], flows[p["label"]].positions(t), extent)
    page.clean()
    page.page.close()


class _Wobble:
    """A flow the viewer has no closed form for: sampled at the times, linear between them."""

    dim = 2

    def __init__(self, p):
        self.p = p

    def positions(self, t):
        t = np.asarray(t, dtype=float)
        return self.p * (1 + 0.3 * np.sin(3 * t))[..., None, None] + np.stack([np.cos(2 * t), np.sin(5 * t)], -1)[..., None, :]


def test_sampled_flow_is_exact_at_its_times_and_linear_between(browser, tmp_path):
    from rotflow import shapes
    from rotflow.plot.viewer import write_viewer

    flow = _Wobble(shapes.ellipse(30))
    times = np.linspace(0, 1, 6)
    out = tmp_path / "s.html"
    write_viewer(out, {"wobble": flow}, times, closed=False, title="sampled")
    page = Page(browser, out)
    (p,) = page.panels()
    samples = flow.positions(times)
    extent = _extent(samples)
    for t in (0.4, 0.37, 0.8):
        t = page.slide(t)
        k = min(int(np.searchsorted(times, t, side="right")) - 1, len(times) - 2)
        f = (t - times[k]) / (times[k + 1] - times[k])
        drawn = page.drawn(p["moving"])
        assert len(drawn) == 30  # open: not joined
        _close(drawn, (1 - f) * samples[k] + f * samples[k + 1], extent)
        if f == pytest.approx(0, abs=1e-9):
            _close(drawn, flow.positions(t), extent)
    page.clean()
    page.page.close()


def test_srep_page_draws_the_spokes(browser, tmp_path):
    from rotflow.io.medial import read_medial
    from rotflow.medial.flow import medial_flows, smooth_paths

    out = tmp_path / "m.html"
    assert main(["interpolate", ELL, HIP, "-o", str(out), "--steps", "5", "--method", "both", "-q"]) == 0
    flows = medial_flows(read_medial(ELL), read_medial(HIP))
    page = Page(browser, out)
    panels = page.panels()
    assert [p["label"] for p in panels] == ["rotational", "straight"]
    times = np.linspace(0, 1, 5)
    boundary, _ = smooth_paths(flows, times)
    extent = _extent(boundary["rotational"])
    for t in (0.37, 0.75, 1.0):
        t = page.slide(t)
        for p in panels:
            m = flows[p["label"]].model(t)
            spokes = dict(p["spokes"])
            assert set(spokes) == {"up", "down", "crest"}
            for name, (base, tip) in {"up": (m.hubs, m.up_ends()), "down": (m.hubs, m.down_ends()),
                                      "crest": (m.crest_bases, m.crest_ends())}.items():
                seg = page.drawn(spokes[name]).reshape(-1, 3, 3)  # base, tip, gap per spoke
                assert np.isnan(seg[:, 2]).all()
                _close(seg[:, 0], base, extent)
                _close(seg[:, 1], tip, extent)
            # the smooth boundary is sampled: exact at the written times, linear between
            k = min(int(np.searchsorted(times, t, side="right")) - 1, len(times) - 2)
            f = (t - times[k]) / (times[k + 1] - times[k])
            path = boundary[p["label"]]
            _close(page.drawn(p["moving"]), (1 - f) * path[k] + f * path[k + 1], extent)
    _not_blank(page.page.screenshot())
    page.clean()
    page.page.close()


def _torus(nu, nv, bend):
    u, v = np.meshgrid(np.linspace(0, 2 * np.pi, nu, endpoint=False), np.linspace(0, 2 * np.pi, nv, endpoint=False),
                       indexing="ij")
    r = 1 + 0.25 * bend * np.cos(2 * u)
    p = np.stack([(3 + r * np.cos(v)) * np.cos(u), (3 + r * np.cos(v)) * np.sin(u), r * np.sin(v) + bend * np.sin(u)], -1)
    i, j = np.meshgrid(np.arange(nu), np.arange(nv), indexing="ij")
    a, b = i * nv + j, ((i + 1) % nu) * nv + j
    c, d = ((i + 1) % nu) * nv + (j + 1) % nv, i * nv + (j + 1) % nv
    faces = np.concatenate([np.stack([a, b, c], -1).reshape(-1, 3), np.stack([a, c, d], -1).reshape(-1, 3)])
    return p.reshape(-1, 3), faces


def test_a_100000_vertex_mesh_opens_and_plays(browser, tmp_path):
    from rotflow.plot.viewer import page_bytes_bound, write_viewer

    p0, faces = _torus(400, 250, 0.0)
    p1, _ = _torus(400, 250, 1.0)
    n = len(p0)
    assert n == 100_000
    flows = {m: flow_between(p0, p1, faces=faces, method=m) for m in ("rotational", "straight")}
    out = tmp_path / "big.html"
    write_viewer(out, flows, np.linspace(0, 1, 50), faces=faces, title="torus")
    assert out.stat().st_size <= page_bytes_bound(n, len(faces), methods=2)
    page = Page(browser, out, timeout=300_000)  # a busy 2-core machine: minutes, not a failure
    # software WebGL (headless, no GPU) draws six 2 * 10^5-triangle meshes in a few seconds a frame
    frames = page.page.evaluate("() => rotflowViewer.state.frames")
    page.page.get_by_text("Play", exact=True).click()
    page.page.wait_for_function(f"() => rotflowViewer.state.frames >= {frames + 3}", timeout=300_000)
    page.page.evaluate("() => rotflowViewer.pause()")  # between frames (a click waits for a busy page)
    t = page.settled()
    assert 0 < t < 1
    assert page.page.evaluate("() => rotflowViewer.state.fast")  # written into plotly's WebGL buffers
    extent = _extent(p0)
    pick = np.random.default_rng(0).choice(len(faces), 2000, replace=False)
    for p in page.panels():
        expected = flows[p["label"]].positions(t)
        drawn = page.page.evaluate(
            "([i, pick]) => { const u = rotflowViewer.uploaded[i]; const P = u.positions;"
            " return [u.scale, pick.map(f => Array.from(P.subarray(9 * f, 9 * f + 9)))]; }", [p["moving"], pick.tolist()])
        scale, corners = np.array(drawn[0]), np.array(drawn[1]).reshape(-1, 3, 3) / np.array(drawn[0])
        _close(corners, expected[faces[pick][:, ::-1]], extent)  # per triangle, corners in reverse order
    page.clean()
    page.page.close()


def _coloured(page, trace):
    """What plotly holds for a trace's per-vertex colours: (its input's intensity or marker colours, its full data's,
    whether the input has a constant colour)."""
    return page.page.evaluate(
        "(i) => { const gd = document.getElementById('rotflow-plot'), d = gd.data[i], f = gd._fullData[i];"
        " const pick = (t) => Array.from(t.type === 'mesh3d' ? t.intensity || [] : (t.marker && t.marker.color) || []);"
        " return [pick(d), pick(f), d.color !== undefined]; }", trace)


def _yellow(png: bytes, right: int) -> int:
    """Pixels of viridis's yellow end left of column ``right`` of a screenshot."""
    from PIL import Image

    img = np.asarray(Image.open(io.BytesIO(png)).convert("RGB")).astype(int)[:, :right]
    return int(((img[..., 0] > 170) & (img[..., 1] > 170) & (img[..., 2] < 90)).sum())


@pytest.mark.parametrize("fast", [False, True], ids=["restyle", "webgl-buffers"])
def test_a_coloured_mesh_keeps_its_intensity_while_it_moves(browser, tmp_path, monkeypatch, fast):
    """rotflow test's maps: the moving mesh coloured per vertex keeps its intensity through the slider and Play, by
    plotly's restyle and by the fast path that writes plotly's WebGL buffers (made to run on a small mesh here)."""
    from rotflow import shapes
    from rotflow.plot import viewer

    if fast:
        monkeypatch.setattr(viewer, "FAST_VERTICES", 100)
    p, f = shapes.icosphere(3)
    flows = {m: flow_between(p, 1.4 * p + [1.0, 0.0, 0.0], faces=f, method=m) for m in ("rotational", "straight")}
    z = p[:, 2]
    out = tmp_path / "map.html"
    viewer.write_viewer(out, flows, [0.0, 1.0], faces=f, title="map",
                        colours={"rotational": {"values": z, "cmin": -1.0, "cmax": 1.0, "title": "effect (mm)"}})
    page = Page(browser, out)
    rot, straight = page.panels()
    expected = z.astype(np.float32)
    t = page.slide(0.37)
    t = page.play_for(400)
    assert 0.37 < t <= 1
    assert page.page.evaluate("() => rotflowViewer.state.fast") is fast
    _close(page.drawn(rot["moving"]), flows["rotational"].positions(t), _extent(p))
    data, full, constant = _coloured(page, rot["moving"])
    np.testing.assert_array_equal(np.array(data, np.float32), expected)
    np.testing.assert_array_equal(np.array(full, np.float32), expected)
    assert not constant
    assert _coloured(page, straight["moving"])[0] == []  # the other method keeps its constant colour
    if fast:  # the WebGL mesh object plotly draws from: its intensity too
        held = page.page.evaluate(
            "(i) => { const gd = document.getElementById('rotflow-plot'), fd = gd._fullData[i];"
            " const o = gd._fullLayout[fd.scene]._scene.traces[fd.uid]; return Array.from(o.data.intensity); }",
            rot["moving"])
        np.testing.assert_array_equal(np.array(held, np.float32), expected)
    shot = page.page.screenshot()
    assert _yellow(shot, 450) > 200  # the coloured mesh's top (left of its colour bar) is still yellow
    page.clean()
    page.page.close()


def test_a_coloured_curve_keeps_its_marker_colours(browser, tmp_path):
    from rotflow import shapes
    from rotflow.plot.viewer import write_viewer

    e = shapes.ellipse(40)
    flow = flow_between(e, 1.3 * e + 1.0, method="rotational")
    out = tmp_path / "curve.html"
    write_viewer(out, {"rotational": flow}, [0.0, 1.0],
                 colours={"rotational": {"values": e[:, 0], "cmin": -1.0, "cmax": 1.0, "title": "x", "colorscale": "RdBu"}})
    page = Page(browser, out)
    (p,) = page.panels()
    t = page.play_for(500)
    t = page.slide(0.6)
    data, full, _ = _coloured(page, p["moving"])
    expected = np.r_[e[:, 0], e[0, 0]].astype(np.float32)  # closed: the first vertex again at the end
    np.testing.assert_array_equal(np.array(data, np.float32), expected)
    np.testing.assert_array_equal(np.array(full, np.float32), expected)
    _close(page.drawn(p["moving"])[:-1], flow.positions(t), _extent(e))
    page.clean()
    page.page.close()
