"""``rotflow warp``: both directions of the map, read by ANTs (antspyx), and files carried by it.

ANTs runs in an environment of its own (tests/consumers.py: antspyx caps scipy below 1.16), on the
files rotflow wrote, as its users run it.

The image grid is oblique (turned about an oblique axis, anisotropic voxels), so that a field
written in the wrong convention, or used in the wrong direction, shows. B is A stretched, turned
and shifted (not rigid), far field still.
"""

from __future__ import annotations

import csv
import textwrap

import numpy as np
import pytest
from scipy.ndimage import map_coordinates
from scipy.spatial.transform import Rotation

from rotflow import shapes
from rotflow.cli.main import main
from rotflow.io import Shape, read_shape, write_shape
from rotflow.warp.voxelise import dice, voxelise

from consumers import run_ants

# the module's fixture is costly: its tests stay on one xdist worker (--dist loadgroup), which runs it once
pytestmark = pytest.mark.xdist_group(__name__)

nib = pytest.importorskip("nibabel")

SHAPE = (34, 30, 28)
LPS = np.array([-1.0, -1.0, 1.0])


def oblique_affine():
    a = np.eye(4)
    a[:3, :3] = Rotation.from_rotvec([0.2, -0.3, 0.5]).as_matrix() @ np.diag([1.0, 1.1, 1.2])
    a[:3, 3] = [-18.0, 3.0, -9.0]
    return a


def world(affine, shape):
    idx = np.stack(np.meshgrid(*[np.arange(n) for n in shape], indexing="ij"), axis=-1).astype(np.float64)
    return idx @ affine[:3, :3].T + affine[:3, 3]


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    """One warp of a label map (labels.nii.gz, the ball A encloses) with --fields and two carried files:
    A itself (a mesh) and landmarks (a point set, .csv), at t = 0.5 and 1."""
    d = tmp_path_factory.mktemp("carry")
    affine = oblique_affine()
    c = affine[:3, :3] @ ((np.array(SHAPE) - 1) / 2) + affine[:3, 3]
    p, f = shapes.icosphere(3)
    a = 7.0 * p + c
    turn = Rotation.from_rotvec([0.0, 0.0, 0.25]).as_matrix()
    b = ((a - c) * [1.15, 0.9, 1.0]) @ turn.T + c + [1.5, -1.0, 0.5]
    write_shape(d / "a.vtk", Shape(a, f))
    write_shape(d / "b.vtk", Shape(b, f))
    lab = voxelise(a, f, affine, SHAPE, value=5).astype(np.uint8)
    nib.save(nib.Nifti1Image(lab, affine), d / "labels.nii.gz")
    rng = np.random.default_rng(3)
    landmarks = c + rng.uniform(-6.0, 6.0, size=(40, 3))
    write_shape(d / "landmarks.csv", Shape(landmarks))
    assert main(["warp", str(d / "labels.nii.gz"), str(d / "a.vtk"), str(d / "b.vtk"), "-o", str(d / "out.nii.gz"),
                 "--labels", "--times", "0.5", "1", "--fields", "--carry", str(d / "a.vtk"), "--carry",
                 str(d / "landmarks.csv"), "-q"]) == 0
    with open(d / "out-fields" / "summary.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    return {"dir": d, "affine": affine, "a": a, "b": b, "faces": f, "landmarks": landmarks, "rows": rows}


def ants_points(points_ras, fields, tmp, extra=""):
    """ANTs' antsApplyTransformsToPoints (antspyx) of RAS points with each transform file; RAS back.

    One ANTs process for all of them (importing antspyx takes seconds); ``extra`` is more code for it.
    """
    np.save(tmp / "points.npy", points_ras * LPS)  # ANTs' points are LPS
    run_ants(textwrap.dedent(f"""
        import pandas as pd
        df = pd.DataFrame(np.load({str(tmp / "points.npy")!r}), columns=["x", "y", "z"])
        for k, field in enumerate({[str(f) for f in fields]!r}):
            out = ants.apply_transforms_to_points(3, df, [field])
            np.save({str(tmp)!r} + f"/moved{{k}}.npy", out[["x", "y", "z"]].to_numpy())
    """) + extra)
    return [np.load(tmp / f"moved{k}.npy") * LPS for k in range(len(fields))]


def ants_jacobian(domain, field, tmp):
    """ants.create_jacobian_determinant_image of a displacement field file on the grid of ``domain``."""
    run_ants(f"""
        jac = ants.create_jacobian_determinant_image(ants.image_read({str(domain)!r}), {str(field)!r})
        np.save({str(tmp / "jacobian.npy")!r}, jac.numpy())
    """)
    return np.load(tmp / "jacobian.npy")


def test_carried_series_are_written_beside_the_output_in_their_own_format(run):
    d = run["dir"]
    for name, fmt in (("a", ".vtk"), ("landmarks", ".csv")):
        folder = d / f"out-{name}"
        assert sorted(p.name for p in folder.iterdir() if not p.name.startswith(".")) == [
            f"{name}_000{fmt}", f"{name}_001{fmt}", "times.csv"]
        with open(folder / "times.csv", newline="") as fh:
            assert [float(r["t"]) for r in csv.DictReader(fh)] == [0.5, 1.0]
    carried = read_shape(d / "out-a" / "a_001.vtk")
    assert carried.points.shape == run["a"].shape and np.array_equal(carried.faces, run["faces"])  # order kept
    assert read_shape(d / "out-landmarks" / "landmarks_001.csv").points.shape == (40, 3)


def test_the_source_carried_to_t1_lands_on_the_target_within_the_map_residual(run):
    carried = read_shape(run["dir"] / "out-a" / "a_001.vtk").points
    residual = float(run["rows"][1]["residual_max"])
    motion = np.linalg.norm(run["b"] - run["a"], axis=1).max()
    miss = np.linalg.norm(carried - run["b"], axis=1).max()
    assert np.linalg.norm(carried - run["a"], axis=1).max() > 0.5 * motion  # it moved
    assert miss <= residual * (1 + 1e-6) + 1e-6 and residual < 0.05 * motion


def test_the_voxelised_carried_mesh_agrees_with_the_warped_label(run):
    d = run["dir"]
    warped = np.asarray(nib.load(d / "out.nii.gz").dataobj)[..., 1] == 5
    carried = read_shape(d / "out-a" / "a_001.vtk")
    mine = voxelise(carried.points, carried.faces, run["affine"], SHAPE) > 0
    assert dice(mine, warped) >= 0.95


def test_ants_moves_points_with_the_points_field_as_carry_does_and_images_with_the_other(run, tmp_path):
    """antsApplyTransformsToPoints with points_displacement_K gives --carry's points; with the image's
    field (displacement_K) it moves them the other way: points and images use opposite fields."""
    d = run["dir"]
    carried = read_shape(d / "out-landmarks" / "landmarks_001.csv").points
    pull = f"""
lab = ants.image_read({str(d / "labels.nii.gz")!r})
pulled = ants.apply_transforms(lab, lab, [{str(d / "out-fields" / "displacement_001.nii.gz")!r}], interpolator="genericLabel")
np.save({str(tmp_path / "pulled.npy")!r}, pulled.numpy())
"""  # and ANTs pulls the image with displacement_K (below)
    theirs, wrong = ants_points(run["landmarks"], [d / "out-fields" / "points_displacement_001.nii.gz",
                                                   d / "out-fields" / "displacement_001.nii.gz"], tmp_path, pull)
    moved = np.linalg.norm(carried - run["landmarks"], axis=1)
    assert moved.max() > 1.0
    # ANTs applies the written field exactly: x + u(x), u trilinear between the voxel centres
    img = nib.load(d / "out-fields" / "points_displacement_001.nii.gz")
    u = np.asarray(img.dataobj)[:, :, :, 0, :].astype(np.float64)
    idx = (run["landmarks"] @ np.linalg.inv(img.affine)[:3, :3].T + np.linalg.inv(img.affine)[:3, 3]).T
    own = run["landmarks"] + np.stack([map_coordinates(u[..., k], idx, order=1) for k in range(3)], axis=1) * LPS
    assert np.abs(theirs - own).max() < 1e-4
    # and that is --carry's map up to the field's sampling at the voxel centres
    miss = np.linalg.norm(theirs - carried, axis=1)
    assert np.median(miss) < 0.01 * moved.max() and miss.max() < 0.1 * moved.max()
    assert np.abs(wrong - carried).max() > 0.5 * moved.max()
    # and ANTs pulls the image with displacement_K: its label is rotflow's warped label
    pulled = np.load(tmp_path / "pulled.npy")
    ours = np.asarray(nib.load(d / "out.nii.gz").dataobj)[..., 1]
    assert dice(pulled == 5, ours == 5) > 0.97


def test_the_jacobian_is_the_one_ants_computes_from_the_written_field(run, tmp_path):
    """ants.create_jacobian_determinant_image on displacement_K equals jacobian.nii.gz inside; on the two
    outermost voxel layers ITK clamps its indices (documented), rotflow does not."""
    d = run["dir"]
    ours = nib.load(d / "out-fields" / "jacobian.nii.gz").get_fdata()[..., 1]
    theirs = ants_jacobian(d / "labels.nii.gz", d / "out-fields" / "displacement_001.nii.gz", tmp_path)
    inner = (slice(2, -2),) * 3
    assert np.abs(ours - 1).max() > 0.05  # a deformation that changes volumes
    assert np.abs(ours[inner] - theirs[inner]).max() < 1e-4


def test_a_rigid_motion_has_jacobian_one_up_to_the_faces(tmp_path):
    """A rotation with a rigid far field: det = 1 on every voxel (ANTs' clamped faces read 0.98 here)."""
    affine = oblique_affine()
    c = affine[:3, :3] @ ((np.array(SHAPE) - 1) / 2) + affine[:3, 3]
    p, f = shapes.icosphere(2)
    a = 7.0 * p + c
    r = Rotation.from_rotvec([0.0, 0.3, 0.1]).as_matrix()
    write_shape(tmp_path / "a.vtk", Shape(a, f))
    write_shape(tmp_path / "b.vtk", Shape((a - c) @ r.T + c + [1.0, 0.0, 0.0], f))
    x = world(affine, SHAPE)
    nib.save(nib.Nifti1Image(np.exp(-np.sum((x - c) ** 2, axis=-1) / 40).astype(np.float32), affine),
             tmp_path / "scan.nii.gz")
    assert main(["warp", str(tmp_path / "scan.nii.gz"), str(tmp_path / "a.vtk"), str(tmp_path / "b.vtk"), "-o",
                 str(tmp_path / "r.nii.gz"), "--times", "1", "--far", "rigid", "--fields", "-q"]) == 0
    jac = nib.load(tmp_path / "r-fields" / "jacobian.nii.gz").get_fdata()
    assert np.abs(jac - 1).max() < 1e-3
    theirs = ants_jacobian(tmp_path / "scan.nii.gz", tmp_path / "r-fields" / "displacement_000.nii.gz", tmp_path)
    assert np.abs(theirs[(slice(2, -2),) * 3] - 1).max() < 1e-3 and np.abs(theirs - 1).max() > 5e-3


def test_one_time_carries_to_a_file_and_two_carried_files_of_one_name_are_refused(run, tmp_path, capsys):
    d = run["dir"]
    args = ["warp", str(d / "labels.nii.gz"), str(d / "a.vtk"), str(d / "b.vtk"), "--labels", "--times", "1", "-q"]
    assert main(args + ["-o", str(tmp_path / "one.nii.gz"), "--carry", str(d / "landmarks.csv")]) == 0
    assert (tmp_path / "one-landmarks.csv").is_file()
    (tmp_path / "sub").mkdir()
    write_shape(tmp_path / "sub" / "landmarks.csv", Shape(run["landmarks"]))
    capsys.readouterr()
    assert main(args + ["-o", str(tmp_path / "two.nii.gz"), "--carry", str(d / "landmarks.csv"), "--carry",
                        str(tmp_path / "sub" / "landmarks.csv")]) == 2
    assert "two-landmarks.csv" in capsys.readouterr().err and not (tmp_path / "two.nii.gz").exists()


def test_nitransforms_reads_both_fields_in_their_directions(run):
    """nitransforms (NiPy's reader of ITK displacement fields, RAS inside): the image pulled through
    displacement_K is rotflow's warped label, and A mapped by points_displacement_K lands on B."""
    from nitransforms.io.itk import ITKDisplacementsField
    from nitransforms.nonlinear import DenseFieldTransform
    from nitransforms.resampling import apply

    d = run["dir"]
    fields, labels = d / "out-fields", str(d / "labels.nii.gz")
    images = DenseFieldTransform(ITKDisplacementsField.from_filename(fields / "displacement_001.nii.gz"), reference=labels)
    pulled = np.asarray(apply(images, labels, reference=labels, order=0).dataobj)
    ours = np.asarray(nib.load(d / "out.nii.gz").dataobj)[..., 1]
    assert dice(pulled == 5, ours == 5) > 0.97
    points = DenseFieldTransform(ITKDisplacementsField.from_filename(fields / "points_displacement_001.nii.gz"),
                                 reference=labels)
    motion = np.linalg.norm(run["b"] - run["a"], axis=1).max()
    assert np.abs(points.map(run["a"]) - run["b"]).max() < 0.03 * motion
    assert np.abs(images.map(run["a"]) - run["b"]).max() > 0.3 * motion  # the image field moves points the other way
