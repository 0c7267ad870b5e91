"""``rotflow warp``: outputs read back with nibabel and SimpleITK, conventions, refusals.

The image has an oblique affine (turned about an oblique axis, anisotropic voxels, off-centre), so
that confusing voxel axes, world axes, RAS and LPS shows.
"""

from __future__ import annotations

import base64
import csv
import json

import numpy as np
import pytest
from scipy.ndimage import map_coordinates
from scipy.spatial.transform import Rotation

from rotflow import shapes
from rotflow.cli.main import main
from rotflow.io import Shape, write_shape
from rotflow.io.nifti import LPS_FROM_RAS

nib = pytest.importorskip("nibabel")
sitk = pytest.importorskip("SimpleITK")

SHAPE = (36, 32, 30)


def oblique_affine():
    r = Rotation.from_rotvec([0.25, -0.4, 0.6]).as_matrix()
    a = np.eye(4)
    a[:3, :3] = r @ np.diag([1.0, 1.2, 1.3])
    a[:3, 3] = [-20.0, 4.0, -8.0]
    return a


def world(affine, shape):
    idx = np.stack(np.meshgrid(*[np.arange(n) for n in shape], indexing="ij"), axis=-1).astype(np.float64)
    return idx @ affine[:3, :3].T + affine[:3, 3]


def centre_of(affine, shape):
    return affine[:3, :3] @ ((np.array(shape) - 1) / 2) + affine[:3, 3]


@pytest.fixture
def scene(tmp_path):
    """scan.nii.gz (smooth blobs), labels.nii.gz (a ball), a.vtk (a sphere in the image, RAS)."""
    affine = oblique_affine()
    x = world(affine, SHAPE)
    c = centre_of(affine, SHAPE)
    vol = np.zeros(SHAPE)
    for k, (off, s) in enumerate([((3, 0, 0), 3.0), ((-3, 3, 1), 2.5), ((0, -3, 3), 3.5), ((0, 0, 0), 6.0)]):
        vol += (k + 1) * np.exp(-np.sum((x - c - off) ** 2, axis=-1) / (2 * s * s))
    nib.save(nib.Nifti1Image(vol.astype(np.float32), affine), tmp_path / "scan.nii.gz")
    lab = (np.linalg.norm(x - c, axis=-1) < 6.0).astype(np.uint8) * 5
    lab[np.linalg.norm(x - c - [3, 0, 0], axis=-1) < 2.5] = 9
    nib.save(nib.Nifti1Image(lab, affine), tmp_path / "labels.nii.gz")
    p, f = shapes.icosphere(2)
    a = 7.0 * p + c
    write_shape(tmp_path / "a.vtk", Shape(a, f))
    return {"dir": tmp_path, "affine": affine, "centre": c, "points": a, "faces": f, "volume": vol.astype(np.float32),
            "labels": lab}


def run(*args):
    return main(["warp", *map(str, args), "-q"])


def backward_resample(volume, affine, backward, order=1):
    """volume(affine^-1 backward(affine v)) by scipy, and the continuous indices sampled."""
    x = world(affine, volume.shape).reshape(-1, 3)
    inv = np.linalg.inv(affine)
    idx = backward(x) @ inv[:3, :3].T + inv[:3, 3]
    out = map_coordinates(volume.astype(np.float64), idx.T, order=order, mode="constant", cval=0.0)
    return out.reshape(volume.shape), idx.reshape(volume.shape + (3,))


def interior(idx, shape, pad=1.0):
    return np.all((idx >= pad) & (idx <= np.array(shape) - 1 - pad), axis=-1)


# -- refusals (before any warp is built) ------------------------------------------------------------

def test_refusals_are_one_line_and_leave_nothing(scene, tmp_path, capsys):
    d = scene["dir"]
    write_shape(d / "b.vtk", Shape(scene["points"] + [1.0, 0, 0], scene["faces"]))
    before = sorted(p.name for p in d.iterdir())
    image_bytes = (d / "scan.nii.gz").read_bytes()
    # the output is the input image
    assert run(d / "scan.nii.gz", d / "a.vtk", d / "b.vtk", "-o", d / "scan.nii.gz", "--force") == 2
    assert "input" in capsys.readouterr().err
    assert (d / "scan.nii.gz").read_bytes() == image_bytes
    # an output that exists already (a companion counts)
    (d / "out.html").write_text("mine")
    assert run(d / "scan.nii.gz", d / "a.vtk", d / "b.vtk", "-o", d / "out.nii.gz") == 2
    err = capsys.readouterr().err
    assert "out.html: is not a file that rotflow wrote" in err and err.count("\n") == 1
    assert run(d / "scan.nii.gz", d / "a.vtk", d / "b.vtk", "-o", d / "out.nii.gz", "--force") == 2  # not even so
    assert (d / "out.html").read_text() == "mine" and not (d / "out.nii.gz").exists()
    capsys.readouterr()
    (d / "out.html").unlink()
    # not an image
    (d / "junk.nii.gz").write_bytes(b"\x1f\x8b not really gzip")
    assert run(d / "junk.nii.gz", d / "a.vtk", d / "b.vtk", "-o", d / "out.nii.gz") == 2
    assert "junk.nii.gz: cannot be read as a NIfTI image" in capsys.readouterr().err
    (d / "junk.nii.gz").unlink()
    # an output name of another kind
    assert run(d / "scan.nii.gz", d / "a.vtk", d / "b.vtk", "-o", d / "out.vtk") == 2
    assert "OUT.nii.gz" in capsys.readouterr().err
    # shapes that do not correspond
    p2, f2 = shapes.icosphere(1)
    write_shape(d / "small.vtk", Shape(7 * p2 + scene["centre"], f2))
    assert run(d / "scan.nii.gz", d / "a.vtk", d / "small.vtk", "-o", d / "out.nii.gz") == 2
    assert "small.vtk" in capsys.readouterr().err
    (d / "small.vtk").unlink()
    # 2D shapes
    write_shape(d / "c0.csv", Shape(shapes.ellipse(12)))
    write_shape(d / "c1.csv", Shape(shapes.ellipse(12) * 1.1))
    assert run(d / "scan.nii.gz", d / "c0.csv", d / "c1.csv", "-o", d / "out.nii.gz") == 2
    assert "3D shapes" in capsys.readouterr().err
    for n in ("c0.csv", "c1.csv"):
        (d / n).unlink()
    assert sorted(p.name for p in d.iterdir()) == before


def test_shapes_in_the_other_convention_are_refused_with_the_option_named(scene, capsys):
    """Meshes in LPS (as 3D Slicer writes them) read as RAS fall outside the image: the error says --space lps."""
    d = scene["dir"]
    lps = scene["points"] @ LPS_FROM_RAS[:3, :3]
    write_shape(d / "a_lps.vtk", Shape(lps, scene["faces"]))
    write_shape(d / "b_lps.vtk", Shape(lps + [1.0, 0, 0], scene["faces"]))
    assert run(d / "scan.nii.gz", d / "a_lps.vtk", d / "b_lps.vtk", "-o", d / "out.nii.gz") == 2
    err = capsys.readouterr().err
    assert "a_lps.vtk: 0% of its vertices lie inside the field of view" in err and "pass --space lps" in err
    far = scene["points"] + [500.0, 0, 0]
    write_shape(d / "far.vtk", Shape(far, scene["faces"]))
    write_shape(d / "far2.vtk", Shape(far + 1.0, scene["faces"]))
    assert run(d / "scan.nii.gz", d / "far.vtk", d / "far2.vtk", "-o", d / "out.nii.gz", "--space", "lps") == 2
    err = capsys.readouterr().err
    assert "nor as RAS" in err and "world coordinates" in err
    assert not (d / "out.nii.gz").exists()


# -- warping ----------------------------------------------------------------------------------------

def test_rigid_motion_warps_the_image_by_it_and_simpleitk_applies_the_fields(scene, capsys):
    """B = a rotation about an oblique axis plus a shift of A, far field rigid: the image at t = 1 is the
    image moved by that motion (scipy, same interpolation); the written field applied by SimpleITK gives
    rotflow's own output; Jacobians are 1; summary, picture and viewer read back."""
    d = scene["dir"]
    r = Rotation.from_rotvec(0.3 * np.array([1.0, 2.0, -1.0]) / np.sqrt(6)).as_matrix()
    c, shift = scene["centre"], np.array([1.5, -1.0, 0.5])
    b = (scene["points"] - c) @ r.T + c + shift
    write_shape(d / "b.vtk", Shape(b, scene["faces"]))
    assert main(["warp", str(d / "scan.nii.gz"), str(d / "a.vtk"), str(d / "b.vtk"), "-o", str(d / "out.nii.gz"),
                 "--times", "0", "0.5", "1", "--far", "rigid", "--fields"]) == 0
    printed = capsys.readouterr().out
    assert "out.nii.gz" in printed and "min_jacobian" in printed
    img = nib.load(d / "out.nii.gz")
    assert img.shape == SHAPE + (3,) and np.allclose(img.affine, scene["affine"], atol=1e-5)
    out = img.get_fdata(dtype=np.float32)
    assert np.abs(out[..., 0] - scene["volume"]).max() < 1e-4 * scene["volume"].max()  # t = 0: the image
    backward = lambda x: (x - c - shift) @ r + c  # noqa: E731  (phi_1^-1 of the rigid motion)
    expect, idx = backward_resample(scene["volume"], scene["affine"], backward)
    inside = interior(idx, SHAPE)
    peak = scene["volume"].max()
    assert inside.mean() > 0.5 and np.abs(out[..., 2] - scene["volume"]).max() > 0.2 * peak  # it moved
    assert np.abs(out[..., 2][inside] - expect[inside]).max() < 0.02 * peak
    # the field of t = 1 applied by SimpleITK to the input gives rotflow's own t = 1 volume
    fields = d / "out-fields"
    disp = nib.load(fields / "displacement_002.nii.gz")
    assert disp.shape == SHAPE + (1, 3) and disp.header.get_intent()[0] == "vector"
    s_img = sitk.ReadImage(str(d / "scan.nii.gz"), sitk.sitkFloat64)
    tx = sitk.DisplacementFieldTransform(sitk.ReadImage(str(fields / "displacement_002.nii.gz"), sitk.sitkVectorFloat64))
    theirs = np.transpose(sitk.GetArrayFromImage(sitk.Resample(s_img, s_img, tx, sitk.sitkLinear, 0.0)), (2, 1, 0))
    assert np.abs(theirs[inside] - out[..., 2][inside]).max() < 1e-3 * peak
    # the rigid motion's field is the motion itself: phi^-1(x) - x in LPS
    x = world(scene["affine"], SHAPE)
    d_lps = (backward(x.reshape(-1, 3)) - x.reshape(-1, 3)) @ LPS_FROM_RAS[:3, :3]
    assert np.abs(np.asarray(disp.dataobj).reshape(-1, 3) - d_lps).max() < 1e-3
    jac = nib.load(fields / "jacobian.nii.gz").get_fdata()
    assert jac.shape == SHAPE + (3,) and np.abs(jac - 1.0).max() < 1e-3
    summary = json.loads((fields / "summary.json").read_text())
    assert [row["t"] for row in summary["times"]] == [0.0, 0.5, 1.0]
    assert all(row["folded_voxels"] == 0 and abs(row["min_jacobian"] - 1) < 1e-3 for row in summary["times"])
    assert max(row["residual_max"] for row in summary["times"]) < 1e-3 * 7.0
    with open(fields / "summary.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert [float(r["t"]) for r in rows] == [0.0, 0.5, 1.0] and all(int(r["folded_voxels"]) == 0 for r in rows)
    import matplotlib.image

    picture = matplotlib.image.imread(d / "out-slices.png")
    assert picture.shape[0] > 300 and picture.shape[1] > 3 * 200
    page = (d / "out.html").read_text()
    assert "http://" not in page and "https://" not in page and '"times": [0.0, 0.5, 1.0]' in page


def test_translation_translates_and_lps_shapes_give_the_same_image(scene):
    """B = A shifted, far field rigid: the image is shifted; the same shapes written in LPS and warped with
    --space lps give the very same volumes."""
    d = scene["dir"]
    shift = np.array([2.0, -1.5, 1.0])
    write_shape(d / "b.vtk", Shape(scene["points"] + shift, scene["faces"]))
    assert run(d / "scan.nii.gz", d / "a.vtk", d / "b.vtk", "-o", d / "ras.nii.gz", "--times", "1", "--far", "rigid") == 0
    out = nib.load(d / "ras.nii.gz")
    assert out.shape == SHAPE  # one time: a 3D file
    expect, idx = backward_resample(scene["volume"], scene["affine"], lambda x: x - shift)
    inside = interior(idx, SHAPE)
    assert np.abs(out.get_fdata()[inside] - expect[inside]).max() < 0.02 * scene["volume"].max()
    flip = LPS_FROM_RAS[:3, :3]
    write_shape(d / "a_lps.vtk", Shape(scene["points"] @ flip, scene["faces"]))
    write_shape(d / "b_lps.vtk", Shape((scene["points"] + shift) @ flip, scene["faces"]))
    assert run(d / "scan.nii.gz", d / "a_lps.vtk", d / "b_lps.vtk", "-o", d / "lps.nii.gz", "--times", "1", "--far", "rigid",
               "--space", "lps") == 0
    assert np.abs(nib.load(d / "lps.nii.gz").get_fdata() - out.get_fdata()).max() < 1e-4 * scene["volume"].max()


def test_a_margin_as_deep_as_the_shape_carries_its_interior_with_a_still_far_field(scene):
    """--margin: B = A shifted, far field still. With a margin wider than the shape, every voxel within
    the shape moves with it (the default margin, 0.4 RMS radii, lets the deep interior lag); the
    margin is in the summary; a margin that is not a positive length is bad input."""
    d = scene["dir"]
    shift = np.array([1.5, -1.0, 0.5])
    write_shape(d / "b.vtk", Shape(scene["points"] + shift, scene["faces"]))
    radius = float(np.sqrt(((scene["points"] - scene["points"].mean(axis=0)) ** 2).sum(axis=1).mean()))
    assert run(d / "scan.nii.gz", d / "a.vtk", d / "b.vtk", "-o", d / "deep.nii.gz", "--times", "1",
               "--margin", str(3 * radius), "--fields") == 0
    assert json.loads((d / "deep-fields" / "summary.json").read_text())["warp"]["margin"] == pytest.approx(3 * radius)
    expect, idx = backward_resample(scene["volume"], scene["affine"], lambda x: x - shift)
    x = world(scene["affine"], SHAPE).reshape(-1, 3)
    within = (np.linalg.norm(x - scene["points"].mean(axis=0) - shift, axis=1) < 0.8 * radius).reshape(SHAPE)
    got = nib.load(d / "deep.nii.gz").get_fdata()
    assert np.abs(got[within] - expect[within]).max() < 0.02 * scene["volume"].max()
    assert run(d / "scan.nii.gz", d / "a.vtk", d / "b.vtk", "-o", d / "bad.nii.gz", "--margin", "-1") == 2
    assert not (d / "bad.nii.gz").exists()


def test_identity_shapes_give_the_image(scene):
    d = scene["dir"]
    assert run(d / "scan.nii.gz", d / "a.vtk", d / "a.vtk", "-o", d / "same.nii.gz", "--steps", "2", "--order", "3") == 0
    out = nib.load(d / "same.nii.gz").get_fdata(dtype=np.float32)
    assert out.shape == SHAPE + (2,)
    assert np.abs(out - scene["volume"][..., None]).max() < 1e-4 * scene["volume"].max()


def test_labels_stay_labels_in_a_folder_of_volumes(scene):
    """--labels: the stored type is kept and no new value appears; a folder of 3D volumes and times.csv."""
    d = scene["dir"]
    c = scene["centre"]
    b = (scene["points"] - c) * [1.25, 0.9, 1.0] + c + [1.0, 0.0, 0.0]  # stretched and moved
    write_shape(d / "b.vtk", Shape(b, scene["faces"]))
    assert run(d / "labels.nii.gz", d / "a.vtk", d / "b.vtk", "-o", d / "frames", "--steps", "3", "--labels") == 0
    files = sorted(p.name for p in (d / "frames").iterdir() if not p.name.startswith("."))
    assert files == ["frames_000.nii.gz", "frames_001.nii.gz", "frames_002.nii.gz", "times.csv"]
    last = nib.load(d / "frames" / "frames_002.nii.gz")
    assert last.get_data_dtype() == np.uint8 and np.allclose(last.affine, scene["affine"], atol=1e-5)
    data = np.asarray(last.dataobj)
    assert set(np.unique(data)) <= {0, 5, 9} and {5, 9} <= set(np.unique(data))
    assert not np.array_equal(data, scene["labels"])  # the ball moved
    first = np.asarray(nib.load(d / "frames" / "frames_000.nii.gz").dataobj)
    assert np.array_equal(first, scene["labels"])
    assert (d / "frames.html").exists() and (d / "frames-slices.png").exists()


def test_slice_viewer_draws_the_warped_slices_offline(scene, tmp_path):
    """The page opens in headless Chromium without errors or fetches; the slice it draws at the last
    time is the written volume's slice (as display codes), and the contour is drawn on it."""
    playwright = pytest.importorskip("playwright.sync_api")
    from browser import FLAGS, chromium

    from rotflow.plot.slices import to_bytes

    d = scene["dir"]
    write_shape(d / "b.vtk", Shape(scene["points"] + [2.0, 0.0, 1.0], scene["faces"]))
    assert run(d / "scan.nii.gz", d / "a.vtk", d / "b.vtk", "-o", d / "out.nii.gz", "--steps", "3") == 0
    volumes = nib.load(d / "out.nii.gz").get_fdata(dtype=np.float32)
    window = to_bytes(scene["volume"], labels=False)[1]
    with playwright.sync_playwright() as p:
        b = p.chromium.launch(executable_path=chromium(), args=FLAGS[1:], headless=True)
        page = b.new_page(viewport={"width": 900, "height": 900})
        problems, remote = [], []
        page.on("console", lambda m: problems.append(m.text) if m.type == "error" else None)
        page.on("pageerror", lambda e: problems.append(str(e)))
        page.route("**/*", lambda r: r.continue_() if r.request.url.startswith("file:") else (remote.append(r.request.url), r.abort()))
        page.goto((d / "out.html").as_uri())
        page.wait_for_function("() => document.getElementById('view').dataset.ready === '1'")
        k = 17
        # the canvas's RGBA bytes come back base64-encoded (as a JSON list of numbers they took seconds)
        pixels = page.evaluate("""(k) => {
            const b64 = (d) => { let s = ''; for (let i = 0; i < d.length; i += 32768) s += String.fromCharCode.apply(null, d.subarray(i, i + 32768)); return btoa(s); };
            document.getElementById('time').value = 2; document.getElementById('slice').value = k;
            const c = document.getElementById('contour'); c.checked = false; rotflowSlices.draw();
            const cv = rotflowSlices.canvas, g = cv.getContext('2d');
            const plain = b64(g.getImageData(0, 0, cv.width, cv.height).data);
            c.checked = true; rotflowSlices.draw();
            const lined = b64(g.getImageData(0, 0, cv.width, cv.height).data);
            return {w: cv.width, h: cv.height, plain: plain, lined: lined};
        }""", k)
        b.close()
    assert not problems and not remote
    nx, ny = SHAPE[0], SHAPE[1]
    scale = pixels["w"] // nx
    assert pixels["w"] == nx * scale and pixels["h"] == ny * scale
    def rgba(key):
        return np.frombuffer(base64.b64decode(pixels[key]), dtype=np.uint8).astype(np.int64).reshape(pixels["h"], pixels["w"], 4)

    grey = rgba("plain")[::scale, ::scale, 0]
    codes, _ = to_bytes(volumes[:, :, k, 2], labels=False, window=window)
    assert np.array_equal(grey, codes.T[::-1])  # rows from the top: the second axis runs upwards
    lined = rgba("lined")
    red = (lined[..., 0] > 200) & (lined[..., 1] < 120) & (lined[..., 2] < 120)
    assert red.sum() > 20
