"""Pictures a reader can trust: anatomical letters, scale and intensities on image slices (picture and
slice viewer, the viewer in headless Chromium), file names drawn literally, cohort pictures that say
who is who, modes in standard deviations, demo pictures framed on the shapes, compare's labels."""

from __future__ import annotations

import csv

import numpy as np
import pytest

from rotflow import shapes
from rotflow.cli.main import main
from rotflow.io import Shape, write_shape

from conftest import DATA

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
    from rotflow.plot.slices import figure_slices, slice_orientation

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

    from rotflow.plot.slices import OBLIQUE_DEGREES, _conventions_said, slice_orientation

    a = np.eye(4)
    a[:3, :3] = Rotation.from_rotvec([0.0, 0.0, np.radians(20.0)]).as_matrix()
    o = [slice_orientation(a, k) for k in range(3)]
    assert o[2]["oblique"] == pytest.approx(20.0, abs=0.01) and o[2]["oblique"] > OBLIQUE_DEGREES
    assert "oblique by 20 degrees" in _conventions_said(o)
    assert "oblique" not in _conventions_said([slice_orientation(np.eye(4), k) for k in range(3)])


def test_the_picture_has_a_scale_bar_in_mm_and_a_colour_bar_of_the_window():
    from rotflow.plot.slices import figure_slices, scale_bar_length, to_bytes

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

    from rotflow.plot.slices import scale_bar_length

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

    from rotflow.plot.drawing import literal, pyplot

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


def _dominant_letters(a):
    """The letter of each voxel axis by hand: the sign of its largest world component (RAS+)."""
    out = []
    for k in range(3):
        col = np.asarray(a, dtype=float)[:3, k]
        m = int(np.argmax(np.abs(col)))
        out.append(("RAS" if col[m] > 0 else "LPI")[m])
    return out


@pytest.mark.parametrize("name, matrix", [
    ("LPS", np.diag([-0.9, -0.9, 1.2])),  # DICOM's patient axes, as a scanner stores them
    ("sagittal acquisition", np.array([[0.0, 0.0, -1.0], [0.0, 1.1, 0.0], [1.3, 0.0, 0.0]])),  # i runs up, k to the left
    ("oblique", None),
])
def test_letters_follow_real_like_affines(name, matrix):
    """The letters on each slice's edges are the world directions its axes run, found here by hand from
    the affine's columns (not by nibabel): LPS storage, a sagittal acquisition and an oblique affine."""
    from scipy.spatial.transform import Rotation

    from rotflow.plot.slices import figure_slices

    a = np.eye(4)
    if matrix is None:
        matrix = Rotation.from_euler("xyz", [25.0, -15.0, 35.0], degrees=True).as_matrix() @ np.diag([1.0, 1.2, 0.8])
    a[:3, :3] = matrix
    a[:3, 3] = [12.0, -30.0, 8.0]
    codes = _dominant_letters(a)
    opposite = {"L": "R", "R": "L", "A": "P", "P": "A", "S": "I", "I": "S"}
    vol = np.zeros(SHAPE)
    p, f = shapes.icosphere(1)
    fig = figure_slices([vol], [0.0], [(4 * p + np.array(SHAPE) / 2, f)], affine=a)
    got = _letters(fig)
    for axis in range(3):
        u, v = [k for k in range(3) if k != axis]
        assert got[axis] == (opposite[codes[u]], codes[u], opposite[codes[v]], codes[v]), (name, axis)
    words = {"L": "sagittal", "R": "sagittal", "A": "coronal", "P": "coronal", "S": "axial", "I": "axial"}
    labels = [fig.axes[axis].get_ylabel() for axis in range(3)]
    assert [lab.split(",")[0] for lab in labels] == [words[codes[k]] for k in range(3)]
    said = fig.get_supxlabel().replace("\n", " ")
    assert ("oblique by" in said) == (name == "oblique")
    if name == "LPS":  # i runs to the patient's left: the axial slice puts the patient's right on the viewer's left
        assert got[2][:2] == ("R", "L") and "radiological" in labels[2] and "radiological" in said


# -- cohort pictures -----------------------------------------------------------------------------------

def _boxes(fig, texts):
    r = fig.canvas.get_renderer()
    return np.array([[b.x0, b.y0, b.x1, b.y1] for b in (t.get_window_extent(r) for t in texts)])


def test_heatmap_has_units_names_and_groups():
    from rotflow.plot.figures import HEATMAP_NAMES, figure_distances

    rng = np.random.default_rng(3)
    for k in (7, 110):
        x = rng.normal(size=(k, 2))
        d = np.linalg.norm(x[:, None] - x[None], axis=-1)
        names = [f"{WEIRD}-{i}.vtk" for i in range(k)]
        groups = ["bent" if i < k // 5 else "control" for i in range(k)]
        fig = figure_distances(d, names, rho=2.5, align="rigid", groups=groups)
        fig.canvas.draw()  # "$" in the names is drawn literally (mathtext raised)
        ax = fig.axes[0]
        xt = [t.get_text() for t in ax.get_xticklabels()]
        yt = [t.get_text() for t in ax.get_yticklabels()]
        step = int(np.ceil(k / HEATMAP_NAMES))
        assert xt == yt == [n.replace("$", "\\$") for n in names[::step]]
        assert len(xt) <= HEATMAP_NAMES and (step == 1) == (k == 7)
        assert list(ax.get_xticks()) == list(range(0, k, step))  # each name at its own member's row
        bar = [a for a in fig.axes if a.get_label() == "<colorbar>"][0]
        assert bar.get_ylabel() == "flow distance (the members' length unit)"
        assert ("one name in" in fig.get_suptitle()) == (k > HEATMAP_NAMES)
        colours = {t.get_color() for t in ax.get_xticklabels()}
        assert len(colours) == 2  # names coloured by group
        assert [t.get_text() for t in fig.legends[0].get_texts()] == ["bent", "control"]
        assert any(a.get_gid() == "groups" for a in fig.axes)
    fig = figure_distances(d, names, rho=2.5, align="rigid", unit="mm")
    assert [a for a in fig.axes if a.get_label() == "<colorbar>"][0].get_ylabel() == "flow distance (mm)"
    assert not fig.legends


def test_embedding_names_do_not_overlap_and_groups_are_coloured():
    from matplotlib.colors import to_hex

    from rotflow.plot.figures import figure_embedding, group_colours

    rng = np.random.default_rng(5)
    k = 110  # the real cohort's size: two tight clusters, far apart
    coords = np.r_[rng.normal(0, 0.3, (90, 2)), rng.normal([4.0, 1.0], 0.6, (20, 2))]
    names = [f"bot_srep_twist{i}.vtk" for i in range(90)] + [f"top_srep_twist{i}.vtk" for i in range(20)]
    groups = ["control"] * 90 + ["bent"] * 20
    fig = figure_embedding(coords, np.r_[5.0, 2.0, np.zeros(k - 2)], names, groups=groups)
    fig.canvas.draw()
    ax = fig.axes[0]
    texts = [t for t in ax.texts if t.get_gid() == "member"]
    assert 5 <= len(texts) < k
    b = _boxes(fig, texts)
    overlap = (b[:, None, 0] < b[None, :, 2]) & (b[None, :, 0] < b[:, None, 2]) & \
              (b[:, None, 1] < b[None, :, 3]) & (b[None, :, 1] < b[:, None, 3])
    np.fill_diagonal(overlap, False)
    assert not overlap.any()
    frame = ax.get_window_extent(fig.canvas.get_renderer())
    assert (b[:, 0] >= frame.x0).all() and (b[:, 2] <= frame.x1).all()
    assert (b[:, 1] >= frame.y0).all() and (b[:, 3] <= frame.y1).all()
    assert f"{len(texts)} of {k} named" in ax.get_title()
    # each name sits beside its own point; the points are coloured by group, one colour each
    for t in texts:
        i = names.index(t.get_text())
        assert np.allclose(t.xy, coords[i])
    colours = group_colours(groups)
    for coll in ax.collections:
        label = coll.get_label()
        want = np.flatnonzero(np.array(groups) == label)
        assert np.allclose(coll.get_offsets(), coords[want])
        assert to_hex(coll.get_facecolor()[0]) == colours[label]
    assert sorted(t.get_text() for t in ax.get_legend().get_texts()) == ["bent", "control"]


def test_member_groups_from_folders_and_a_csv(tmp_path):
    from rotflow.cli.cohort import member_groups
    from rotflow.errors import InputError

    root = DATA / "cohorts" / "srep-twist"
    files = sorted((root / "bent").glob("*.vtk"))[:2] + sorted((root / "control").glob("*.vtk"))[:3]
    assert member_groups(files) == ["bent"] * 2 + ["control"] * 3
    assert member_groups(files[2:]) is None  # one folder
    # legacy s-reps: each in its own folder (header.xml): the group is the folder above
    srep = DATA / "srep"
    assert member_groups([srep / "hippo-3x8" / "header.xml", srep / "ellipsoid-5x5" / "header.xml"]) is None
    g = tmp_path / "groups.csv"
    g.write_text("file,group\n" + "\n".join(f"{f},{'a' if k % 2 else 'b'}" for k, f in enumerate(files)) + "\nother.vtk,c\n")
    assert member_groups(files, g) == ["b", "a", "b", "a", "b"]
    g.write_text("\n".join(f"{f.name},x" for f in files[:4]))  # by file name; the last member has none
    with pytest.raises(InputError, match=f"names no group for {files[4]}"):
        member_groups(files, g)


def test_distances_colours_the_real_cohort_by_its_folders(tmp_path, capsys):
    """rotflow distances on members of the real two-group cohort (bent/, control/): the groups are found
    from the folders and said; with --groups the CSV's groups are used."""
    from rotflow.cli import cohort

    root = DATA / "cohorts" / "srep-twist"
    files = sorted((root / "bent").glob("*.vtk"))[:3] + sorted((root / "control").glob("*.vtk"))[:3]
    assert main(["distances", *map(str, files), "-o", str(tmp_path / "D.csv")]) == 0
    out = capsys.readouterr().out
    assert "groups (from the members' folders, coloured in the pictures): bent (3 members), control (3 members)" in out
    g = tmp_path / "g.csv"
    g.write_text("file,group\n" + "\n".join(f"{f},{'odd' if k % 2 else 'even'}" for k, f in enumerate(files)))
    info = cohort.distances(files, tmp_path / "E.csv", groups=g)
    assert info["groups"] == ["even", "odd"] * 3
    assert (tmp_path / "E-embedding.png").stat().st_size > 10_000
    # the groups file is an input: never an output; a member without a row is refused in one line, before any work
    before = g.read_bytes()
    assert main(["distances", *map(str, files), "-o", str(g), "--groups", str(g), "--force", "-q"]) == 2
    assert g.read_bytes() == before
    capsys.readouterr()
    g2 = tmp_path / "g2.csv"
    g2.write_text("".join(f"{f},x\n" for f in files[1:]))
    assert main(["distances", *map(str, files), "-o", str(tmp_path / "H.csv"), "--groups", str(g2), "-q"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and f"names no group for {files[0]}" in err
    assert not list(tmp_path.glob("H*"))


# -- modes -----------------------------------------------------------------------------------------------

def test_explained_shows_the_modes_up_to_the_stated_share():
    from matplotlib.ticker import MaxNLocator

    from rotflow.cli.cohort import SHOWN_SHARE, shown_modes
    from rotflow.plot.figures import figure_explained

    explained = 0.8 ** np.arange(109)
    explained /= explained.sum()
    m = shown_modes(explained)
    cum = np.cumsum(explained)
    assert cum[m - 1] >= SHOWN_SHARE > cum[m - 2]
    assert shown_modes(explained, at_least=m + 5) == m + 5 and shown_modes(explained, at_least=500) == 109
    fig = figure_explained(explained, 110, shown=m, share=SHOWN_SHARE)
    fig.canvas.draw()
    ax = fig.axes[0]
    assert len(ax.patches) == m
    ticks = [t for t in ax.get_xticklabels() if t.get_text()]
    assert 2 <= len(ticks) <= 13 and isinstance(ax.xaxis.get_major_locator(), MaxNLocator)
    assert all(float(t.get_text()).is_integer() for t in ticks)
    b = _boxes(fig, ticks)
    assert (b[1:, 0] > b[:-1, 2]).all()  # tick labels do not overlap
    assert f"the other {109 - m}" in ax.get_title() and "modes.csv" in ax.get_title()


def test_modes_prints_the_shown_modes_and_labels_its_viewer_in_sd(tmp_path, capsys):
    files = []
    rng = np.random.default_rng(0)
    base = shapes.ellipse(24)
    for k in range(12):  # 11 modes; the first few carry most of the variance
        pts = shapes.bend(base, 0.3 * rng.normal()) * (1 + 0.1 * rng.normal()) + 0.01 * rng.normal(size=base.shape)
        files.append(tmp_path / f"m{k}.csv")
        write_shape(files[-1], Shape(pts))
    assert main(["modes", *map(str, files), "-o", str(tmp_path / "modes"), "--modes", "2"]) == 0
    out = capsys.readouterr().out
    with open(tmp_path / "modes" / "modes.csv", newline="") as f:
        rows = list(csv.reader(f))[1:]
    cum = [float(r[3]) for r in rows]
    m = max(2, next(i for i, c in enumerate(cum) if c >= 0.95 - 1e-12) + 1)
    assert m < len(rows) == 11
    printed = [line for line in out.splitlines() if line[:4].strip().isdigit()]
    assert [int(line.split()[0]) for line in printed] == list(range(1, m + 1))
    assert f"modes 1 to {m} of 11 shown (the first reaching 95% of the variance, or the 2 written)" in out
    page = (tmp_path / "modes" / "modes.html").read_text(encoding="utf-8")
    assert '"-3 SD"' in page and '"+3 SD"' in page and "source (t =" not in page and "-3.00 SD</span>" in page


def test_the_viewer_slider_in_sd():
    from rotflow.plot.viewer import viewer_page

    a = shapes.ellipse(12)
    sampled = {"mode 1": np.stack([a * (1 + 0.1 * c) for c in (-3.0, 0.0, 3.0)])}
    page = viewer_page(sampled, [-3.0, 0.0, 3.0], slider="sd")
    assert '"-3 SD"' in page and '"+3 SD"' in page and 'aria-label="standard deviations"' in page
    assert "source (t = -3)" in viewer_page(sampled, [-3.0, 0.0, 3.0])
    with pytest.raises(ValueError, match="slider"):
        viewer_page(sampled, [-3.0, 0.0, 3.0], slider="years")


# -- the demo's centres ---------------------------------------------------------------------------------

def test_demo_centres_are_framed_on_the_shapes():
    """The demo's bent ellipse: two vertices barely turn and their centres lie ~1e17 away; the picture
    keeps to the shapes and its legend says how many centres are left out."""
    from rotflow.examples import example_pairs
    from rotflow.interpolate import flow_between
    from rotflow.plot.figures import CENTRE_REACH, figure_centers, figure_curves, near_centres

    pair = next(p for p in example_pairs() if p.name == "bent-ellipse-2d")
    rf = flow_between(pair.points0, pair.points1, align="none")
    c = rf.centers
    assert np.nanmax(np.abs(c)) > 1e12  # the case the issue is about
    kept = near_centres(c, [pair.points0, pair.points1])
    assert 0 < (~kept).sum() < 10
    span = np.ptp(np.r_[pair.points0, pair.points1], axis=0).max()
    for fig in (figure_centers(pair.points0, pair.points1, c, rf.positions(0.5)),
                figure_curves({"rotational": rf.positions(np.linspace(0, 1, 5))}, np.linspace(0, 1, 5), centers=c)):
        ax = fig.axes[0]
        width = max(np.ptp(ax.get_xlim()), np.ptp(ax.get_ylim()))
        assert width < (1 + 2 * CENTRE_REACH) * span * 1.2
        legend = " ".join(t.get_text() for t in ax.get_legend().get_texts())
        assert f"{kept.sum()} of {len(c)}" in legend and "left out" in legend
        drawn = [ln for ln in ax.lines if "centres" in ln.get_label()][0]
        xy = np.c_[drawn.get_xdata(), drawn.get_ydata()]
        assert np.isfinite(xy).all(axis=1).sum() == kept.sum() + kept[0]  # the closed loop repeats the first


# -- compare --------------------------------------------------------------------------------------------

def test_compare_names_legacy_sreps_by_folder_and_explains_nan(tmp_path, capsys):
    srep = DATA / "srep"
    long = tmp_path / "a-rather-long-subject-name-0042"
    long.mkdir()
    for f in (srep / "ellipsoid-5x5").iterdir():
        (long / f.name).write_bytes(f.read_bytes())
    assert main(["compare", str(long / "header.xml"), str(srep / "ellipsoid-5x5" / "header.xml"), "--steps", "3"]) == 0
    out = capsys.readouterr().out
    rows = [line for line in out.splitlines() if "rotational" in line or "straight " in line]
    assert rows and all(line.startswith("a-rather-long-subject-name-0042 (boundary) ") for line in rows)
    assert "header (boundary)" not in out and "closest is nan" not in out
    j = srep / "reordered_srep.srep.json"
    assert main(["compare", str(j), str(j), "--steps", "3"]) == 0
    out = capsys.readouterr().out
    assert "reordered_srep (boundary)" in out
    assert " nan" in out and "closest is nan: two vertices of the source or the target coincide" in out
    assert "radial s-rep" in out


def test_the_viewer_labels_its_slider_in_sd_in_chromium(tmp_path):
    """The page's script writes the slider's label in SD as it moves (headless Chromium)."""
    playwright = pytest.importorskip("playwright.sync_api")
    from browser import FLAGS, chromium

    from rotflow.plot.viewer import write_viewer

    a = shapes.ellipse(12)
    sds = [-3.0, 0.0, 3.0]
    write_viewer(tmp_path / "m.html", {"mode 1": np.stack([a * (1 + 0.1 * c) for c in sds])}, sds, slider="sd")
    with playwright.sync_playwright() as p:
        b = p.chromium.launch(executable_path=chromium(), args=FLAGS[1:], headless=True)
        page = b.new_page()
        page.goto((tmp_path / "m.html").as_uri(), timeout=120_000)
        page.wait_for_function("() => window.rotflowViewer !== undefined", timeout=120_000)
        labels = []
        for value in (-1.25, 2.0):
            page.evaluate(f"() => window.rotflowViewer.setT({value})")
            page.wait_for_function(f"() => window.rotflowViewer.state.drawn === {value}", timeout=120_000)
            labels.append(page.evaluate("() => document.getElementById('rotflow-label').textContent"))
        b.close()
    assert labels == ["-1.25 SD", "+2.00 SD"]
