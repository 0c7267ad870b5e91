"""``rotflow warp`` used as a hostile user would: each test is a case that once broke.

Inputs that are not what they claim, headers that lie about their size, output names that are no
names, options given twice, label maps stored as floats. Outputs are read back with nibabel.
"""

from __future__ import annotations

import gzip

import numpy as np
import pytest

from rotflow import shapes
from rotflow.cli.main import main
from rotflow.io import Shape, write_shape
from safety import Tree, assert_ok, assert_refused, run_cli

import nibabel as nib

SHAPE = (24, 24, 24)


def affine():
    a = np.diag([2.0, 2.0, 2.0, 1.0])
    a[:3, 3] = -23.0
    return a


def radius():
    idx = np.stack(np.meshgrid(*[np.arange(n) for n in SHAPE], indexing="ij"), axis=-1)
    x = idx @ affine()[:3, :3].T + affine()[:3, 3]
    return np.linalg.norm(x, axis=-1)


@pytest.fixture
def scene(tmp_path):
    """scan.nii.gz (a blob) and two spheres a.vtk -> b.vtk (a translation by 4 mm) inside it."""
    nib.save(nib.Nifti1Image(np.exp(-radius() ** 2 / 100).astype(np.float32), affine()), tmp_path / "scan.nii.gz")
    p, f = shapes.icosphere(2)
    write_shape(tmp_path / "a.vtk", Shape(9.0 * p, f))
    write_shape(tmp_path / "b.vtk", Shape(9.0 * p + [4.0, 0.0, 0.0], f))
    return tmp_path


def warp(d, image, *args):
    return main(["warp", str(d / image), str(d / "a.vtk"), str(d / "b.vtk"), *map(str, args), "-q"])


def lying_header(path, dims, gz):
    """A NIfTI header that declares ``dims`` float32 voxels, followed by 64 bytes of data."""
    h = nib.Nifti1Header()
    h.set_data_shape((2, 2, 2))
    h.set_data_dtype(np.float32)
    h.set_sform(affine(), 1)
    h["dim"][1:4] = dims
    data = h.binaryblock + b"\0" * 4 + b"\0" * 64
    if gz:
        with gzip.open(path, "wb") as f:
            f.write(data)
    else:
        path.write_bytes(data)


def test_a_nifti2_image_warps_without_nibabel_s_log_line(scene):
    """nibabel logged "sizeof_hdr should be 348; set sizeof_hdr to 348" on stderr when the
    NIfTI-2 input's header was copied into the NIfTI-1 output's (in a real process: nibabel's
    handler holds the stderr of the moment it was imported)."""
    vol = np.exp(-radius() ** 2 / 100).astype(np.float32)
    nib.save(nib.Nifti2Image(vol, affine()), scene / "scan2.nii")
    r = run_cli(["warp", "scan2.nii", "a.vtk", "b.vtk", "-o", "out.nii.gz", "--steps", "2", "-q"], scene,
                mem=8 << 30, timeout=300)
    assert_ok(r, tree=scene, max_seconds=300, max_rss=2 << 30)
    back = nib.load(scene / "out.nii.gz")
    assert back.shape == SHAPE + (2,) and int(back.header["sizeof_hdr"]) == 348
    np.testing.assert_allclose(back.get_fdata()[..., 0], vol, atol=1e-6)  # t = 0: the image


@pytest.mark.parametrize("gz", [False, True])
def test_a_header_declaring_terabytes_is_refused_at_once_naming_the_sizes(scene, gz):
    """A 416-byte file declaring 30000^3 float32 voxels (108 TB) was reported as "corrupt or
    truncated: MemoryError: " (after numpy was asked for the 108 TB); 2000^3 (32 GB) in a .nii.gz
    was allocated by nibabel before it found the data missing (here: under a 2 GB address-space
    limit, a MemoryError)."""
    name = "huge.nii.gz" if gz else "huge.nii"
    for dims in ([30000, 30000, 30000], [2000, 2000, 2000], [900, 900, 900]):
        lying_header(scene / name, dims, gz)
        tree = Tree(scene)
        r = run_cli(["warp", name, "a.vtk", "b.vtk", "-o", "out.nii.gz", "-q"], scene)
        assert_refused(r, tree=scene, absent=["MemoryError", "out of memory"],
                       mentions=[f"{name}: declares {'x'.join(map(str, dims))} voxels of float32", "truncated or corrupt"]
                       + (["expands to at most"] if gz else []))
        tree.assert_unchanged()


def test_a_real_image_too_large_for_the_memory_is_refused_before_it_is_read(scene, capsys, monkeypatch):
    """The data are all there (a gzip of zeros compresses 1000:1), but the warp cannot hold them."""
    import rotflow.io.nifti as nifti

    nib.save(nib.Nifti1Image(np.zeros((64, 64, 64), np.uint8), affine()), scene / "zeros.nii.gz")
    monkeypatch.setattr(nifti, "_memory_bytes", lambda: 1_000_000)  # a machine with 1 MB
    assert warp(scene, "zeros.nii.gz", "-o", scene / "out.nii.gz") == 2
    err = capsys.readouterr().err
    assert "64x64x64 voxels of uint8 (262.1 kB); warping it needs" in err and "this process may use 1.0 MB" in err
    assert "corrupt" not in err and "MemoryError" not in err
    monkeypatch.setattr(nifti, "_memory_bytes", lambda: None)  # unknown: not refused
    assert nifti.read_image(scene / "zeros.nii.gz").shape == (64, 64, 64)


@pytest.mark.parametrize("name", ["", ".", "/", ".."])
def test_an_output_without_a_name_is_bad_input_not_an_internal_error(scene, capsys, name):
    """``-o .`` or ``-o ""`` ended in "internal error (ValueError: PosixPath('.') has an empty name)", exit 1."""
    assert warp(scene, "scan.nii.gz", "-o", name) == 2
    err = capsys.readouterr().err
    assert "give the output's name" in err and "internal error" not in err


def test_times_given_twice_are_all_kept(scene):
    """``--times 0 --times 1`` kept only the last (argparse's store), silently dropping t = 0."""
    assert warp(scene, "scan.nii.gz", "-o", scene / "out.nii.gz", "--times", "0", "--times", "0.5", "1") == 0
    back = nib.load(scene / "out.nii.gz")
    assert back.shape == SHAPE + (3,)
    ext = [e for e in back.header.extensions if e.get_code() == 6]
    assert b'"times": [0.0, 0.5, 1.0]' in ext[0].get_content()


@pytest.mark.parametrize("t", ["1000000", "-0.5", "1.01"])
def test_times_outside_the_two_shapes_are_refused_before_any_work(scene, capsys, t):
    """``--times 1000000`` ran to the end, exit 0, with a residual of 4e6 and thousands of folded
    voxels: the warp is the flow between A and B, and far beyond it the field's grid is meaningless."""
    out = scene / "far.nii.gz"
    assert warp(scene, "scan.nii.gz", "-o", out, "--times", "0", t) == 2
    err = capsys.readouterr().err
    assert "outside [0, 1]" in err and not out.exists()


def test_a_label_map_stored_as_floats_warps_as_labels(scene, capsys):
    """read_image accepts a float32 label map of integer values; the resampler refused it ("labels
    must be integers"), reported against the output's name."""
    r = radius()
    lab = np.where(r < 8, 70000.0, np.where(r < 14, -5.0, 0.0)).astype(np.float32)
    nib.save(nib.Nifti1Image(lab, affine()), scene / "labels.nii.gz")
    assert warp(scene, "labels.nii.gz", "-o", scene / "out.nii.gz", "--steps", "3", "--labels") == 0, capsys.readouterr().err
    back = nib.load(scene / "out.nii.gz")
    assert back.get_data_dtype() == np.float32  # the stored type kept
    data = back.get_fdata()
    assert set(np.unique(data).tolist()) <= {-5.0, 0.0, 70000.0}  # no new values
    np.testing.assert_array_equal(data[..., 0], lab)
    # the inner ball moved 4 mm (2 voxels) towards +x: its centre of mass follows
    idx = np.argwhere(data[..., 2] == 70000.0).mean(axis=0) - np.argwhere(lab == 70000.0).mean(axis=0)
    np.testing.assert_allclose(idx, [2.0, 0.0, 0.0], atol=0.25)


def test_fields_of_a_sheared_image_are_refused_naming_the_image_before_any_work(scene, capsys):
    """ITK cannot hold a sheared grid; the refusal came from inside the writing, after the warp was
    built and the first volume resampled, and named the output ("out.nii.gz: the image's affine
    has shear")."""
    a = affine()
    a[0, 1] = 0.8
    nib.save(nib.Nifti1Image(np.exp(-radius() ** 2 / 100).astype(np.float32), a), scene / "shear.nii.gz")
    import rotflow.warp as warp_module

    def built(*args, **kw):
        raise AssertionError("the warp was built before the refusal")

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(warp_module.Warp, "between", built)
        assert warp(scene, "shear.nii.gz", "-o", scene / "out.nii.gz", "--steps", "2", "--fields") == 2
    err = capsys.readouterr().err
    assert err.startswith(f"rotflow: error: {scene / 'shear.nii.gz'}: --fields: the image's affine has shear")
    assert not any(p.name.startswith("out") for p in scene.iterdir())
    # without --fields the sheared image warps (only the ITK field needs a grid without shear)
    assert warp(scene, "shear.nii.gz", "-o", scene / "out.nii.gz", "--steps", "2") == 0
    assert nib.load(scene / "out.nii.gz").shape == SHAPE + (2,)


_CTRL_C_WHILE_VTK_LOADS = r"""
import os, signal, sys
signal.signal(signal.SIGINT, signal.default_int_handler)  # as in a terminal, also under a parent that ignores it

class CtrlC:  # a Ctrl-C that arrives while the named module loads
    def find_spec(self, name, path=None, target=None):
        if name == sys.argv[1]:
            sys.meta_path.remove(self)
            os.kill(os.getpid(), signal.SIGINT)
        return None

sys.meta_path.insert(0, CtrlC())
try:
    if sys.argv[2] == "start":
        from rotflow._process import quiet_process
        quiet_process()
    else:
        from rotflow.io import read_shape
        read_shape(sys.argv[2])
    print("no interrupt")
except KeyboardInterrupt:
    print("interrupted", sys.argv[1] in sys.modules)
"""


@pytest.mark.parametrize("module, what", [("vtkmodules", "start"), ("pyvista", "a.vtk")])  # (VTK's own finder
# takes its submodules before any other, so the Ctrl-C is sent as the package loads, inside the same import)
def test_ctrl_c_while_vtk_loads_is_raised_after_it_has_loaded(scene, module, what):
    """VTK's modules call back into Python from C++ while they load; a Ctrl-C landing there crashed
    ``rotflow warp`` (SIGSEGV, seen with faulthandler inside vtkCommonCore's import in
    quiet_process), was lost (the run went on to the end) or became "error: Failed to load
    vtkIOLegacy" (exit 2). The interrupt is now held until the module has loaded."""
    import os
    import subprocess
    import sys

    env = {**os.environ, "PYTHONPATH": os.pathsep.join(sys.path)}
    arg = what if what == "start" else str(scene / what)
    r = subprocess.run([sys.executable, "-c", _CTRL_C_WHILE_VTK_LOADS, module, arg], capture_output=True, text=True,
                       timeout=120, env=env, cwd=scene)
    assert r.returncode == 0 and r.stdout.strip() == "interrupted True", (r.stdout, r.stderr)


def test_a_valid_image_too_large_for_the_warp_is_refused_from_its_header_in_words(scene):
    """An 88 kB .nii.gz of 450^3 voxels (valid: gzip of zeros) ran for 51 s and 2.9 GB (the check allowed
    8 bytes per voxel, the warp uses about 32), or ended "corrupt or truncated: MemoryError". Under a
    2 GB limit it is refused at once, saying what the warp needs and what the process may use."""
    h = nib.Nifti1Header()
    h.set_data_shape((450, 450, 450))
    h.set_data_dtype(np.uint8)
    h.set_sform(affine(), 1)
    with gzip.open(scene / "big.nii.gz", "wb", compresslevel=9) as f:
        f.write(h.binaryblock + b"\0" * 4)
        zeros = b"\0" * (450 * 450)
        for _ in range(450):
            f.write(zeros)
    assert (scene / "big.nii.gz").stat().st_size < 400_000
    tree = Tree(scene)
    r = run_cli(["warp", "big.nii.gz", "a.vtk", "b.vtk", "-o", "out.nii.gz", "-q"], scene)
    assert_refused(r, tree=scene, absent=["MemoryError", "corrupt", "truncated"],
                   mentions=["big.nii.gz: holds 450x450x450 voxels of uint8", "warping it needs", "GB", "may use"])
    tree.assert_unchanged()


@pytest.mark.parametrize("margin", ["1e6", "1e300", "inf", "0"])
def test_a_margin_out_of_range_is_refused_in_words(scene, capsys, margin):
    """``--margin 1e6`` gave a garbage map (vertex residual 4896 mm for shapes moving 20 mm), exit 0;
    ``--margin 1e300`` ended "x.nii.gz: zero-size array ..." (an internal error named as the output's)."""
    assert warp(scene, "scan.nii.gz", "-o", scene / "x.nii.gz", "--margin", margin) == 2
    err = capsys.readouterr().err
    assert "--margin" in err and "zero-size" not in err and "x.nii.gz" not in err and err.count("\n") == 1
    assert not (scene / "x.nii.gz").exists()


def test_a_map_that_misses_the_vertices_says_so(scene, capsys):
    """A margin far too narrow for the motion leaves the vertices behind: written, with a note."""
    assert warp(scene, "scan.nii.gz", "-o", scene / "x.nii.gz", "--times", "1", "--margin", "0.05") == 0
    err = capsys.readouterr().err
    assert "rotflow: note:" in err and "misses the shapes' vertices" in err and "--margin" in err
    assert warp(scene, "scan.nii.gz", "-o", scene / "y.nii.gz", "--times", "1") == 0  # the default: no note
    assert capsys.readouterr().err == ""


def test_companions_of_another_owner_survive_force_and_rotflow_s_own_are_replaced(scene, capsys):
    """``-o notes.nii.gz --force`` replaced the user's notes.html and notes-slices.png."""
    (scene / "notes.html").write_text("<html><body>my notes</body></html>")
    import matplotlib.pyplot as plt

    fig = plt.figure(figsize=(1, 1))
    fig.savefig(scene / "notes-slices.png")  # a user's picture (matplotlib's own Software text)
    plt.close(fig)
    mine = (scene / "notes-slices.png").read_bytes()
    for keep in ("notes.html", "notes-slices.png"):
        assert warp(scene, "scan.nii.gz", "-o", scene / "notes.nii.gz", "--times", "1", "--force") == 2
        err = capsys.readouterr().err
        assert "is not a file that rotflow wrote" in err and err.count("\n") == 1
        assert not (scene / "notes.nii.gz").exists()
        if keep == "notes.html":
            assert (scene / "notes.html").read_text() == "<html><body>my notes</body></html>"
            (scene / "notes.html").rename(scene / "kept.html")
    assert (scene / "notes-slices.png").read_bytes() == mine
    (scene / "notes-slices.png").rename(scene / "kept.png")
    # rotflow's own companions are replaced with --force, and only with it
    assert warp(scene, "scan.nii.gz", "-o", scene / "notes.nii.gz", "--times", "1") == 0
    assert warp(scene, "scan.nii.gz", "-o", scene / "notes.nii.gz", "--times", "1") == 2
    assert "exists already" in capsys.readouterr().err
    assert warp(scene, "scan.nii.gz", "-o", scene / "notes.nii.gz", "--times", "0", "1", "--force") == 0
    assert nib.load(scene / "notes.nii.gz").shape == SHAPE + (2,)


def test_an_internal_error_inside_the_writer_is_not_reported_as_the_output_s(scene, capsys, monkeypatch):
    """A ValueError raised by the work inside the atomic writer's body was reported as bad input
    naming the output ("x.nii.gz: zero-size array ..."), exit 2: it is a bug's, exit 1, "please report"."""
    import rotflow.warp as warp_pkg

    def broken(*args, **kwargs):
        raise ValueError("zero-size array to reduction operation maximum which has no identity")

    monkeypatch.setattr(warp_pkg, "resample", broken)
    assert warp(scene, "scan.nii.gz", "-o", scene / "x.nii.gz", "--times", "1") == 1
    err = capsys.readouterr().err
    assert "internal error" in err and "please report" in err and "x.nii.gz" not in err
    assert sorted(p.name for p in scene.iterdir()) == ["a.vtk", "b.vtk", "scan.nii.gz"]
