"""rotflow.io.nifti: images read, volumes streamed, displacement fields as ITK applies them.

Every output is read back with nibabel or SimpleITK. The displacement fields are built here in
closed form (a rotation about an oblique axis), independent of rotflow.warp, so that these tests
check the file convention alone.
"""

from __future__ import annotations

import gzip
import json

import numpy as np
import pytest
from scipy.ndimage import map_coordinates
from scipy.spatial.transform import Rotation

from rotflow.io import OutputError
from rotflow.io import nifti

nib = pytest.importorskip("nibabel")
sitk = pytest.importorskip("SimpleITK")


def oblique_affine():
    """Voxel -> RAS: turned about an oblique axis, anisotropic spacing, off-centre (no shear)."""
    r = Rotation.from_rotvec(np.array([0.3, -0.5, 0.7])).as_matrix()
    a = np.eye(4)
    a[:3, :3] = r @ np.diag([1.1, 0.9, 1.4])
    a[:3, 3] = [-12.0, 7.5, 3.0]
    return a


def blobs(shape, affine):
    """A smooth volume with structure along every axis (sums of Gaussians in world coordinates)."""
    idx = np.stack(np.meshgrid(*[np.arange(n) for n in shape], indexing="ij"), axis=-1).astype(np.float64)
    world = idx @ affine[:3, :3].T + affine[:3, 3]
    centre = world.reshape(-1, 3).mean(axis=0)
    out = np.zeros(shape)
    for k, (off, s) in enumerate([((3, 0, 0), 4.0), ((-4, 3, 1), 3.0), ((0, -3, 4), 5.0), ((1, 2, -4), 2.5)]):
        out += (k + 1) * np.exp(-np.sum((world - centre - off) ** 2, axis=-1) / (2 * s * s))
    return out.astype(np.float32), centre


def voxel_world(affine, shape):
    idx = np.stack(np.meshgrid(*[np.arange(n) for n in shape], indexing="ij"), axis=-1).astype(np.float64)
    return idx @ affine[:3, :3].T + affine[:3, 3]


def rotation_backward(centre, angle=0.35, axis=(1.0, 2.0, -1.5)):
    """phi^-1(x) = R (x - c) + c: a rotation about an oblique axis through c (in the coordinates given)."""
    axis = np.asarray(axis) / np.linalg.norm(axis)
    r = Rotation.from_rotvec(angle * axis).as_matrix()
    return lambda x: (x - centre) @ r.T + centre


def sitk_resample(image_path, field_path):
    """Resample the image through the field with SimpleITK (linear, 0 outside), as an (X, Y, Z) array."""
    img = sitk.ReadImage(str(image_path), sitk.sitkFloat64)
    field = sitk.ReadImage(str(field_path), sitk.sitkVectorFloat64)
    tx = sitk.DisplacementFieldTransform(field)
    out = sitk.Resample(img, img, tx, sitk.sitkLinear, 0.0, sitk.sitkFloat64)
    return np.transpose(sitk.GetArrayFromImage(out), (2, 1, 0))  # SimpleITK's arrays are (Z, Y, X)


def scipy_resample(volume, affine, backward_world):
    """out(v) = in(affine^-1 phi^-1(affine v)), linear, and the continuous indices sampled."""
    x = voxel_world(affine, volume.shape)
    y = backward_world(x.reshape(-1, 3))
    inv = np.linalg.inv(affine)
    idx = y @ inv[:3, :3].T + inv[:3, 3]
    vals = map_coordinates(volume.astype(np.float64), idx.T, order=1, mode="constant", cval=0.0)
    return vals.reshape(volume.shape), idx.reshape(volume.shape + (3,))


@pytest.mark.parametrize("space", ["ras", "lps"])
def test_simpleitk_applies_the_written_field_as_rotflow_resamples(tmp_path, space):
    """The field written for phi^-1 (a rotation about an oblique axis, on an oblique grid), applied
    by SimpleITK's Resample, gives scipy's backward resampling through the same map."""
    affine = oblique_affine()
    shape = (28, 24, 20)
    volume, centre = blobs(shape, affine)
    image_path = tmp_path / "scan.nii.gz"
    nib.save(nib.Nifti1Image(volume, affine), image_path)
    # the map in the shapes' coordinates: RAS, or LPS (the same physical rotation expressed there)
    world = nifti.world_affine(affine, space)
    c = (nifti.LPS_FROM_RAS[:3, :3] @ centre) if space == "lps" else centre
    back = rotation_backward(c)
    x = voxel_world(world, shape)
    d = back(x.reshape(-1, 3)).reshape(x.shape) - x
    field_path = nifti.write_displacement(tmp_path / "warp.nii.gz", d, affine, space=space)
    ours, idx = scipy_resample(volume, world, back)
    theirs = sitk_resample(image_path, field_path)
    inside = np.all((idx >= 0) & (idx <= np.array(shape) - 1), axis=-1)
    assert inside.mean() > 0.5 and ours[inside].max() > 0.5  # the comparison covers most of the volume
    assert np.abs(theirs[inside] - ours[inside]).max() < 1e-4 * np.abs(ours).max()
    # and it is not the identity nor the map read with RAS/LPS confused
    assert np.abs(theirs - volume).max() > 0.2
    confused = nifti.LPS_FROM_RAS[:3, :3]
    wrong, _ = scipy_resample(volume, world, lambda p: p + (back(p) - p) @ confused.T)
    assert np.abs(theirs[inside] - wrong[inside]).max() > 0.1


def test_displacement_file_is_itk_vector_form(tmp_path):
    """5D (X, Y, Z, 1, 3) float32, intent vector, LPS components, the image's grid; ITK reads it so."""
    affine = oblique_affine()
    d = np.zeros((4, 5, 6, 3))
    d[..., 0], d[..., 1], d[..., 2] = 1.0, 2.0, 3.0  # RAS
    f = nifti.write_displacement(tmp_path / "warp.nii.gz", d, affine)
    img = nib.load(f)
    assert img.shape == (4, 5, 6, 1, 3) and img.get_data_dtype() == np.float32
    assert img.header.get_intent()[0] == "vector"
    assert np.allclose(img.affine, affine, atol=1e-6)
    assert np.allclose(np.asarray(img.dataobj)[1, 2, 3, 0], [-1.0, -2.0, 3.0])
    field = sitk.ReadImage(str(f), sitk.sitkVectorFloat64)
    assert field.GetSize() == (4, 5, 6) and field.GetNumberOfComponentsPerPixel() == 3
    assert np.allclose(field.GetPixel(1, 2, 3), [-1.0, -2.0, 3.0])  # read as LPS, unchanged
    # ITK's physical point of voxel (1, 2, 3) is the RAS point with x and y negated
    p_ras = affine[:3, :3] @ [1, 2, 3] + affine[:3, 3]
    assert np.allclose(field.TransformIndexToPhysicalPoint((1, 2, 3)), p_ras * [-1, -1, 1], atol=1e-4)


def test_displacement_refuses_shear_and_bad_arrays(tmp_path):
    sheared = np.eye(4)
    sheared[0, 1] = 0.4
    with pytest.raises(ValueError, match="shear"):
        nifti.displacement_image(np.zeros((2, 2, 2, 3)), sheared)
    with pytest.raises(ValueError, match=r"\(X, Y, Z, 3\)"):
        nifti.displacement_image(np.zeros((2, 2, 2)), np.eye(4))
    with pytest.raises(ValueError, match="NaN"):
        nifti.displacement_image(np.full((2, 2, 2, 3), np.nan), np.eye(4))
    with pytest.raises(OutputError, match="nii"):
        nifti.write_displacement(tmp_path / "warp.vtk", np.zeros((2, 2, 2, 3)), np.eye(4))


# -- reading --------------------------------------------------------------------------------------

def test_read_image_affine_and_axes_on_an_oblique_image(tmp_path):
    """Voxel (i, j, k) of the array is voxel (i, j, k) of the file, at affine @ (i, j, k) in RAS;
    LPS world negates x and y."""
    affine = oblique_affine()
    data = np.arange(3 * 4 * 5, dtype=np.float32).reshape(3, 4, 5)
    nib.save(nib.Nifti1Image(data, affine), tmp_path / "a.nii.gz")
    im = nifti.read_image(tmp_path / "a.nii.gz")
    assert np.array_equal(im.data, data) and np.allclose(im.affine, affine)
    # SimpleITK sees the same voxel at the LPS point
    s = sitk.ReadImage(str(tmp_path / "a.nii.gz"))
    p = np.array(s.TransformIndexToPhysicalPoint((2, 1, 3)))
    assert s.GetPixel(2, 1, 3) == data[2, 1, 3]
    assert np.allclose(nifti.world_affine(im.affine, "lps") @ [2, 1, 3, 1], np.r_[p, 1], atol=1e-4)
    assert np.allclose(nifti.world_affine(im.affine, "ras") @ [2, 1, 3, 1], np.r_[p * [-1, -1, 1], 1], atol=1e-4)
    with pytest.raises(ValueError, match="space"):
        nifti.world_affine(affine, "ijk")


def test_read_image_labels_kept_as_stored(tmp_path):
    lab = np.zeros((4, 4, 4), np.uint8)
    lab[1:3, 1:3, 1:3] = 7
    nib.save(nib.Nifti1Image(lab, np.eye(4)), tmp_path / "lab.nii")
    im = nifti.read_image(tmp_path / "lab.nii", labels=True)
    assert im.data.dtype == np.uint8 and set(np.unique(im.data)) == {0, 7}
    nib.save(nib.Nifti1Image(np.full((2, 2, 2), 0.5, np.float32), np.eye(4)), tmp_path / "soft.nii")
    with pytest.raises(nifti.ImageFileError, match="non-integer"):
        nifti.read_image(tmp_path / "soft.nii", labels=True)


def test_read_image_refusals(tmp_path):
    with pytest.raises(nifti.ImageFileError, match="no such file"):
        nifti.read_image(tmp_path / "none.nii.gz")
    (tmp_path / "junk.nii.gz").write_bytes(b"not an image at all" * 10)
    with pytest.raises(nifti.ImageFileError, match="junk.nii.gz: cannot be read"):
        nifti.read_image(tmp_path / "junk.nii.gz")
    nib.save(nib.Nifti1Image(np.zeros((8, 8, 8), np.float32), np.eye(4)), tmp_path / "whole.nii")
    raw = (tmp_path / "whole.nii").read_bytes()
    (tmp_path / "cut.nii").write_bytes(raw[: len(raw) // 2])
    with pytest.raises(nifti.ImageFileError, match="cut.nii"):
        nifti.read_image(tmp_path / "cut.nii")
    nib.save(nib.Nifti1Image(np.zeros((3, 3), np.float32), np.eye(4)), tmp_path / "flat.nii")
    with pytest.raises(nifti.ImageFileError, match="2D image"):
        nifti.read_image(tmp_path / "flat.nii")
    nib.save(nib.Nifti1Image(np.zeros((3, 3, 3, 2), np.float32), np.eye(4)), tmp_path / "series.nii")
    with pytest.raises(nifti.ImageFileError, match="4D image.*one volume"):
        nifti.read_image(tmp_path / "series.nii")
    nib.save(nib.Nifti1Image(np.zeros((3, 3, 3, 1), np.float32), np.eye(4)), tmp_path / "one.nii")
    assert nifti.read_image(tmp_path / "one.nii").shape == (3, 3, 3)
    nib.save(nib.MGHImage(np.zeros((3, 3, 3), np.float32), np.eye(4)), tmp_path / "brain.mgz")
    with pytest.raises(nifti.ImageFileError, match="MGHImage, not a NIfTI"):
        nifti.read_image(tmp_path / "brain.mgz")
    nib.save(nib.Nifti1Image(np.full((2, 2, 2), np.nan, np.float32), np.eye(4)), tmp_path / "nan.nii")
    with pytest.raises(nifti.ImageFileError, match="NaN"):
        nifti.read_image(tmp_path / "nan.nii")
    (tmp_path / "folder.nii").mkdir()
    with pytest.raises(nifti.ImageFileError, match="not a regular file"):
        nifti.read_image(tmp_path / "folder.nii")


# -- writing volumes --------------------------------------------------------------------------------

def test_streamed_4d_equals_nibabels_write_of_the_array(tmp_path):
    """Frame by frame through gzip: the same bytes as nibabel's save of the whole 4D array with the
    same header, and read back as that array, affine and times."""
    affine = oblique_affine()
    rng = np.random.default_rng(3)
    arr = rng.normal(size=(9, 7, 5, 4)).astype(np.float32)
    src = nib.Nifti1Image(np.zeros((9, 7, 5), np.int16), affine)
    src.header.set_xyzt_units("mm", "sec")
    times = np.linspace(0.0, 1.0, 4)
    frames = (arr[..., k] for k in range(4))  # a generator: one frame at a time
    out = nifti.write_volumes(tmp_path / "warped.nii.gz", frames, affine, src.header, count=4, times=times)
    hdr = nifti._output_header(src.header, arr.shape, np.float32, affine, times=times)
    nib.save(nib.Nifti1Image(arr, affine, header=hdr), tmp_path / "nibabel.nii.gz")
    assert gzip.open(out).read() == gzip.open(tmp_path / "nibabel.nii.gz").read()
    back = nib.load(out)
    assert back.shape == arr.shape and np.array_equal(back.get_fdata(dtype=np.float32), arr)
    assert np.allclose(back.affine, affine) and back.header.get_xyzt_units() == ("mm", "unknown")
    assert np.isclose(back.header.get_zooms()[3], 1 / 3)
    kept = json.loads(back.header.extensions[0].get_content())
    assert np.allclose(kept["rotflow"]["times"], times)
    # SimpleITK reads the 4D series too: voxel (i, j, k) of frame 2
    s = sitk.ReadImage(str(out))
    assert s.GetSize() == (9, 7, 5, 4) and np.isclose(s.GetPixel(4, 3, 2, 2), arr[4, 3, 2, 2])


def test_one_time_is_a_3d_file_and_integers_keep_their_type(tmp_path):
    lab = np.zeros((5, 4, 3), np.int16)
    lab[1:4, 1:3, 1] = 3
    src = nib.Nifti1Image(lab, np.eye(4))
    src.header.set_slope_inter(2.0, 0.0)  # stored values kept, their scaling written back
    out = nifti.write_volumes(tmp_path / "lab.nii", [lab], src.affine, src.header, slope_inter=(2.0, 0.0))
    back = nib.load(out)
    assert back.shape == (5, 4, 3) and back.get_data_dtype() == np.int16
    assert np.array_equal(np.asarray(back.dataobj.get_unscaled()), lab)
    assert np.array_equal(back.get_fdata(), 2.0 * lab)
    with pytest.raises(OutputError, match="range of uint8|integer"):
        nifti.write_volumes(tmp_path / "bad.nii", [np.full((2, 2, 2), 300.0)], np.eye(4), dtype=np.uint8)
    assert not (tmp_path / "bad.nii").exists()


def test_folder_of_3d_volumes(tmp_path):
    frames = [np.full((3, 3, 3), k, np.float32) for k in range(3)]
    out = nifti.write_volumes(tmp_path / "frames", frames, np.eye(4), times=[0.0, 0.5, 1.0])
    names = sorted(p.name for p in out.iterdir() if not p.name.startswith("."))
    assert names == ["frames_000.nii.gz", "frames_001.nii.gz", "frames_002.nii.gz", "times.csv"]
    assert nib.load(out / "frames_002.nii.gz").get_fdata().max() == 2.0
    assert (out / "times.csv").read_text().splitlines()[2] == "1,frames_001.nii.gz,0.5"


def test_write_refusals_leave_nothing(tmp_path):
    image = tmp_path / "scan.nii.gz"
    nib.save(nib.Nifti1Image(np.ones((2, 2, 2), np.float32), np.eye(4)), image)
    before = image.read_bytes()
    frame = np.zeros((2, 2, 2), np.float32)
    with pytest.raises(OutputError, match="input"):
        nifti.write_volumes(image, [frame], np.eye(4), force=True, inputs=[image])
    assert image.read_bytes() == before
    out = nifti.write_volumes(tmp_path / "out.nii.gz", [frame], np.eye(4))
    with pytest.raises(OutputError, match="exists already"):
        nifti.write_volumes(out, [frame], np.eye(4))
    nifti.write_volumes(out, [frame + 1], np.eye(4), force=True)
    assert nib.load(out).get_fdata().max() == 1.0
    with pytest.raises(OutputError, match="OUT.nii.gz"):
        nifti.write_volumes(tmp_path / "out.vtk", [frame], np.eye(4))

    def failing():
        yield frame
        raise RuntimeError("the warp failed")

    with pytest.raises(RuntimeError, match="warp failed"):
        nifti.write_volumes(tmp_path / "half.nii.gz", failing(), np.eye(4), count=2)
    with pytest.raises(OutputError, match="1 frames for the 2"):
        nifti.write_volumes(tmp_path / "short.nii.gz", iter([frame]), np.eye(4), count=2)
    with pytest.raises(OutputError, match="shape"):
        nifti.write_volumes(tmp_path / "odd.nii.gz", [frame, np.zeros((3, 2, 2))], np.eye(4))
    left = sorted(p.name for p in tmp_path.iterdir())
    assert left == ["out.nii.gz", "scan.nii.gz"]


def test_the_time_step_is_the_even_positive_spacing_else_one(tmp_path):
    """The 4th zoom is the times' spacing when they are evenly spaced and increasing; descending or
    uneven times (kept in the extension) get 1; a frame must be a 3D volume of positive size."""
    for times, step in (([0.0, 0.25, 0.5], 0.25), ([1.0, 0.5, 0.0], 1.0), ([0.0, 0.1, 0.5], 1.0)):
        hdr = nifti._output_header(None, (4, 3, 2, 3), np.float32, np.eye(4), times=times)
        assert np.isclose(hdr.get_zooms()[3], step)
    for shape in ((4, 3), (4, 3, 2, 2), (4, 0, 2)):
        with pytest.raises(ValueError, match="a frame is a 3D volume of positive size"):
            nifti.VolumeStream(tmp_path / "v.nii", shape, 2, np.float32, np.eye(4))


def test_nifti_is_the_image_format_of_nii_and_nii_gz():
    from rotflow.io.formats import find

    for name in ("scan.nii", "scan.nii.gz", "SCAN.NII.GZ"):
        fmt = find(name, "image")
        assert fmt.name == "nifti" and fmt.reader is nifti.read_image
