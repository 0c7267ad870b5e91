"""The viewer page in real headless Chromium: loads offline without errors, the slider moves the shape."""

import io

import numpy as np
import pytest

from rotflow import flow_between
from rotflow.cli import main
from rotflow.io import read_shape
from browser import FLAGS, chromium
from conftest import DATA

A = str(DATA / "bent" / "g01_bent00.vtk")
B = str(DATA / "bent" / "g01_bent05.vtk")


@pytest.fixture(scope="module")
def browser():
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=chromium(), args=FLAGS[1:], headless=True)
        yield b
        b.close()


def _open(browser, page_path):
    page = browser.new_page(viewport={"width": 1200, "height": 700})
    problems, remote = [], []
    page.on("console", lambda m: problems.append(m.text) if m.type == "error" else None)
    page.on("pageerror", lambda e: problems.append(str(e)))

    def route(r):
        if r.request.url.startswith("file:"):
            r.continue_()
        else:  # the page must work offline: nothing may be fetched
            remote.append(r.request.url)
            r.abort()

    page.route("**/*", route)
    page.goto(page_path.as_uri())
    page.wait_for_selector(".js-plotly-plot .main-svg")
    page.wait_for_timeout(800)
    return page, problems, remote


def _moving(page):
    return np.array(page.evaluate("() => { const d = document.querySelector('.js-plotly-plot')._fullData[2];"
                                  " return [Array.from(d.x), Array.from(d.y), d.z ? Array.from(d.z) : []]; }"), dtype=object)


def _not_blank(png: bytes) -> None:
    from PIL import Image

    img = np.asarray(Image.open(io.BytesIO(png)).convert("RGB")).astype(float)
    assert img.std() > 10  # not one flat colour
    assert len(np.unique(img.reshape(-1, 3), axis=0)) > 200  # shaded geometry, not just text


def _click_slider(page, fraction):
    rail = page.locator(".slider-rail-rect").first.bounding_box()
    page.mouse.click(rail["x"] + rail["width"] * fraction, rail["y"] + rail["height"] / 2)
    page.wait_for_timeout(800)


def test_viewer_3d_mesh(browser, tmp_path):
    out = tmp_path / "view.html"
    assert main(["view", A, B, "-o", str(out), "--steps", "11", "-q"]) == 0
    page, problems, remote = _open(browser, out)
    before = _moving(page)
    shot0 = page.screenshot()
    _not_blank(shot0)
    _click_slider(page, 0.5)
    after = _moving(page)
    shot1 = page.screenshot()
    assert problems == [] and remote == []
    a, b = read_shape(A), read_shape(B)
    flow = flow_between(a.points, b.points, faces=a.faces)
    np.testing.assert_allclose(np.array(before[0], float), flow.positions(0.0)[:, 0], atol=1e-9)
    # after the click the drawn mesh is the rotational flow at the slider's time
    t = float(page.evaluate("() => document.querySelector('.js-plotly-plot').layout.sliders[0].active")) / 10
    assert 0 < t < 1
    np.testing.assert_allclose(np.array(after[0], float), flow.positions(t)[:, 0], atol=1e-9)
    assert shot0 != shot1
    page.close()


def test_viewer_2d_curve_and_play(browser, tmp_path):
    from rotflow import shapes
    from rotflow.io import Shape, write_shape

    write_shape(tmp_path / "a.csv", Shape(shapes.bladder(60)))
    write_shape(tmp_path / "b.csv", Shape(shapes.similarity_2d(shapes.bladder(60), angle=2.0, scale=1.4, translation=(3, 1))))
    out = tmp_path / "v.html"
    assert main(["view", str(tmp_path / "a.csv"), str(tmp_path / "b.csv"), "-o", str(out), "-q"]) == 0
    page, problems, remote = _open(browser, out)
    before = _moving(page)
    page.get_by_text("Play", exact=True).click()
    page.wait_for_timeout(2500)
    after = _moving(page)
    assert problems == [] and remote == []
    assert not np.allclose(np.array(before[0], float), np.array(after[0], float))
    _not_blank(page.screenshot())
    page.close()
