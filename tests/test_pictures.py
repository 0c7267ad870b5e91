"""Pictures a reader can trust: anatomical letters, scale and intensities on image slices (picture and
slice viewer, the viewer in headless Chromium), file names drawn literally, cohort pictures that say
who is who, modes in standard deviations, demo pictures framed on the shapes, compare's labels."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest

from rotflow import shapes
from rotflow.cli import main
from rotflow.io import Shape, write_shape

nib = pytest.importorskip("nibabel")
pytest.importorskip("matplotlib")

SHAPE = (30, 26, 22)
SIZES = (1.0, 1.25, 1.5)


def _affine(flip_x: bool) -> np.ndarray:
    a = np.diag([*SIZES, 1.0])
    a[:3, 3] = -(np.array(SHAPE) - 1) / 2 * SIZES
    if flip_x:  # the same voxels stored the other way round in x: i now runs to the patient's left
        a[0, 0], a[0, 3] = -a[0, 0], -a[0, 3]
    return a


def _scene(d, flip_x=False, name="scan.nii.gz"):
    a = _affine(flip_x)
    idx = np.stack(np.meshgrid(*[np.arange(n) for n in SHAPE], indexing="ij"), axis=-1).astype(float)
    x = idx @ a[:3, :3].T + a[:3, 3]
    vol = np.exp(-np.sum((x - [3.0, 0, 0]) ** 2, axis=-1) / 20.0) + 0.3 * (x[..., 0] > 6)  # brighter on the right
    nib.save(nib.Nifti1Image(vol.astype(np.float32), a), d / name)
    p, f = shapes.icosphere(2)
    write_shape(d / "a.vtk", Shape(5.0 * p, f))
    write_shape(d / "b.vtk", Shape(5.0 * p * [1.2, 0.9, 1.0] + [1.0, 0.5, 0.0], f))
    return d / name


def _letters(fig):
    """Per axes with letters: (left, right, bottom, top), in the order the figure drew them."""
    out = []
    for ax in fig.axes:
        t = [x.get_text() for x in ax.texts if x.get_gid() == "orientation"]
        if t:
            out.append(tuple(t))
    return out


# -- image slices ------------------------------------------------------------------------------------

def test_letters_follow_the_affine_and_flip_with_x():
    """The letters come from the affine (nibabel's axis codes): an affine flipped in x swaps R and L on
    every slice that shows x, keeps A/P and S/I, and turns neurological into radiological."""
    from rotflow.slices import figure_slices, slice_orientation

    vol = np.zeros(SHAPE)
    p, f = shapes.icosphere(1)
    contour = [(4 * p + np.array(SHAPE) / 2, f)]
    ras = _letters(figure_slices([vol], [0.0], contour, affine=_affine(False)))
    flipped = _letters(figure_slices([vol], [0.0], contour, affine=_affine(True)))
    assert ras == [("P", "A", "I", "S"), ("L", "R", "I", "S"), ("L", "R", "P", "A")]  # sagittal, coronal, axial
    swap = {"L": "R", "R": "L"}
    assert flipped == [tuple(swap.get(c, c) for c in row) for row in ras]
    assert flipped[0] == ras[0]  # the sagittal slice does not show x
    assert [slice_orientation(_affine(False), k)["convention"] for k in range(3)] == ["", "neurological", "neurological"]
    assert [slice_orientation(_affine(True), k)["convention"] for k in range(3)] == ["", "radiological", "radiological"]
    # the pixel sizes are the affine's: a slice of the (j, k) plane is 1.25 by 1.5 mm per voxel
    assert slice_orientation(_affine(True), 0)["spacing"] == SIZES[1:]
    assert slice_orientation(_affine(True), 0, step=2)["spacing"] == (2 * SIZES[1], 2 * SIZES[2])


def test_an_oblique_affine_says_the_letters_are_the_nearest():
    from scipy.spatial.transform import Rotation

    from rotflow.slices import OBLIQUE_DEGREES, _conventions_said, slice_orientation

    a = np.eye(4)
    a[:3, :3] = Rotation.from_rotvec([0.0, 0.0, np.radians(20.0)]).as_matrix()
    o = [slice_orientation(a, k) for k in range(3)]
    assert o[2]["oblique"] == pytest.approx(20.0, abs=0.01) and o[2]["oblique"] > OBLIQUE_DEGREES
    assert "oblique by 20 degrees" in _conventions_said(o)
    assert "oblique" not in _conventions_said([slice_orientation(np.eye(4), k) for k in range(3)])


def test_the_picture_has_a_scale_bar_in_mm_and_a_colour_bar_of_the_window():
    from rotflow.slices import figure_slices, scale_bar_length, to_bytes

    rng = np.random.default_rng(1)
    vol = rng.normal(size=SHAPE)
    p, f = shapes.icosphere(1)
    fig = figure_slices([vol, vol], [0.0, 1.0], [(4 * p + np.array(SHAPE) / 2, f)] * 2, affine=_affine(False))
    bars = [a for ax in fig.axes for a in ax.artists if a.get_gid() == "scale bar"]
    assert len(bars) == 3  # one per slicing axis, in the last column
    mm = scale_bar_length(SHAPE[0] * SIZES[0])
    texts = [t.get_text() for b in bars for t in b.findobj(lambda o: hasattr(o, "get_text"))]
    assert f"{mm:g} mm" in texts
    colourbars = [ax for ax in fig.axes if ax.get_label() == "<colorbar>"]
    assert len(colourbars) == 1
    lo, hi = colourbars[0].get_ylim()
    assert (lo, hi) == pytest.approx(to_bytes(vol, labels=False)[1])
    assert "mm" in texts[0] or any("mm" in t for t in texts)
    # label maps: no intensity colour bar
    lab = figure_slices([vol > 0], [0.0], [(4 * p + np.array(SHAPE) / 2, f)], labels=True, affine=_affine(False))
    assert not [ax for ax in lab.axes if ax.get_label() == "<colorbar>"]


def test_scale_bar_lengths_are_round_and_fit():
    from hypothesis import given, strategies as st

    from rotflow.slices import scale_bar_length

    @given(st.floats(1e-3, 1e6))
    def prop(extent):
        L = scale_bar_length(extent)
        assert 0 < L <= extent / 4 * (1 + 1e-12)
        assert L > extent / 4 / 2.5 * (1 - 1e-12)  # the largest of 1, 2, 5 x 10^k that fits
        mantissa = L / 10.0 ** np.floor(np.log10(L) + 1e-12)
        assert min(abs(mantissa - m) for m in (1, 2, 5)) < 1e-9

    prop()


def test_warp_draws_letters_on_its_picture_and_in_its_viewer(tmp_path):
    """rotflow warp on the same image stored both ways in x: the slice viewer, opened in headless
    Chromium, letters the axial slice L..R for one and R..L for the other, says radiological for the
    flipped one, draws voxels at their true aspect and a scale bar of the stated millimetres."""
    playwright = pytest.importorskip("playwright.sync_api")
    from browser import FLAGS, chromium
    import matplotlib.image

    found = {}
    for flip in (False, True):
        d = tmp_path / ("flipped" if flip else "ras")
        d.mkdir()
        img = _scene(d, flip)
        assert main(["warp", str(img), str(d / "a.vtk"), str(d / "b.vtk"), "-o", str(d / "out.nii.gz"), "--steps", "2",
                     "-q"]) == 0
        assert matplotlib.image.imread(d / "out-slices.png").shape[1] > 500
        with playwright.sync_playwright() as p:
            b = p.chromium.launch(executable_path=chromium(), args=FLAGS[1:], headless=True)
            page = b.new_page(viewport={"width": 1000, "height": 1000})
            problems = []
            page.on("pageerror", lambda e: problems.append(str(e)))
            page.on("console", lambda m: problems.append(m.text) if m.type == "error" else None)
            page.goto((d / "out.html").as_uri(), timeout=120_000)
            page.wait_for_function("() => document.getElementById('view').dataset.ready === '1'", timeout=120_000)
            found[flip] = {}
            for axis in (0, 2):
                found[flip][axis] = page.evaluate("""(axis) => {
                    const a = document.getElementById('axis'); a.value = String(axis); a.onchange();
                    const t = id => document.getElementById(id).textContent;
                    const cv = getComputedStyle(document.getElementById('view'));  // the drawn image, without its border
                    return {letters: [t('oL'), t('oR'), t('oB'), t('oT')], convention: t('convention'),
                            bar: document.getElementById('bar').getBoundingClientRect().width, barlabel: t('barlabel'),
                            w: parseFloat(cv.width), h: parseFloat(cv.height), lo: t('lo'), hi: t('hi'), note: t('note')};
                }""", axis)
            b.close()
        assert problems == []
    ras, flipped = found[False], found[True]
    assert ras[2]["letters"] == ["L", "R", "P", "A"] and flipped[2]["letters"] == ["R", "L", "P", "A"]
    assert ras[0]["letters"] == flipped[0]["letters"] == ["P", "A", "I", "S"]
    assert "neurological" in ras[2]["convention"] and "radiological" in flipped[2]["convention"]
    assert "axial" in ras[2]["convention"] and ras[0]["convention"] == "sagittal"
    for got, (u, v) in ((ras[2], (0, 1)), (ras[0], (1, 2))):
        mm_w, mm_h = SHAPE[u] * SIZES[u], SHAPE[v] * SIZES[v]
        assert got["w"] / got["h"] == pytest.approx(mm_w / mm_h, rel=1e-3)  # true aspect
        mm = float(got["barlabel"].split()[0])
        assert got["barlabel"].endswith(" mm") and got["bar"] == pytest.approx(mm * got["w"] / mm_w, rel=1e-3)
    assert float(ras[2]["lo"]) < float(ras[2]["hi"])
    assert "Letters: the patient's directions" in ras[2]["note"]


# -- texts from file names are literal ----------------------------------------------------------------

WEIRD = "x$_$y_1"  # mathtext would read "$_$" and fail


def test_names_with_dollars_are_drawn_literally(tmp_path, capsys):
    """A `$` (and `_`) in file names reaches titles and labels as text: warp, distances and interpolate's
    picture run and exit 0 (matplotlib's mathtext raised on these names)."""
    img = _scene(tmp_path, name=f"{WEIRD}.nii.gz")
    a, b = tmp_path / f"{WEIRD}a.vtk", tmp_path / f"{WEIRD}b.vtk"
    (tmp_path / "a.vtk").rename(a)
    (tmp_path / "b.vtk").rename(b)
    assert main(["warp", str(img), str(a), str(b), "-o", str(tmp_path / f"{WEIRD}.out.nii.gz"), "--steps", "2", "-q"]) == 0
    assert (tmp_path / f"{WEIRD}.out-slices.png").stat().st_size > 10_000
    files = []
    for k in range(3):
        files.append(tmp_path / f"{WEIRD}m{k}.csv")
        write_shape(files[-1], Shape(shapes.bend(shapes.ellipse(16), 0.2 * k)))
    assert main(["distances", *map(str, files), "-o", str(tmp_path / f"{WEIRD}D.csv"), "-q"]) == 0
    assert (tmp_path / f"{WEIRD}D-embedding.png").exists() and (tmp_path / f"{WEIRD}D.png").exists()
    assert main(["interpolate", str(files[0]), str(files[2]), "-o", str(tmp_path / f"{WEIRD}.png"), "-q"]) == 0
    assert (tmp_path / f"{WEIRD}.png").stat().st_size > 10_000


def test_literal_draws_dollars_as_characters():
    """The helper every figure uses: a text with "$" is drawn as those characters (mathtext raised on
    it before), a backslash before a "$" survives, other texts are unchanged, and matplotlib's own
    settings are left alone."""
    import matplotlib

    from rotflow.drawing import literal, pyplot

    plt = pyplot()
    before = matplotlib.rcParams["text.parse_math"]
    fig, ax = plt.subplots()
    bare = ax.text(0.1, 0.5, "$_$")
    with pytest.raises(ValueError):
        fig.canvas.draw()  # the bug: mathtext reads the name
    bare.remove()
    for text in ("$_$", "x$_$y.vtk", r"a\$b$", "plain_name.vtk"):
        t = ax.set_title(literal(text))
        fig.canvas.draw()
        shown, is_math = t._preprocess_math(t.get_text())
        assert (shown, is_math) == (text, False)
    assert literal("plain_name.vtk") == "plain_name.vtk"
    assert matplotlib.rcParams["text.parse_math"] == before
    plt.close(fig)
