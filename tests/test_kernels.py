"""The fused kernels against the numpy reference, and the incremental evaluation's error bound."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from rotflow import RotationalFlow, so2
from rotflow import _kernels as kernels


def _pair(rng, n, d):
    x0, x1 = rng.normal(size=(n, d)) * 10, rng.normal(size=(n, d)) * 10
    if d == 3:
        e0, e1 = Rotation.random(n, rng=rng).as_matrix(), Rotation.random(n, rng=rng).as_matrix()
    else:
        e0, e1 = so2.matrix_from_angle(rng.uniform(-3, 3, n)), so2.matrix_from_angle(rng.uniform(-3, 3, n))
    # exact degenerate cases in the batch: angle 0, angle pi, coincident points
    e1[0] = e0[0]
    e1[1] = (so2.matrix_from_angle(np.pi) if d == 2 else np.diag([-1.0, -1.0, 1.0])) @ e0[1]
    x1[2] = x0[2]
    return x0, e0, x1, e1


def test_kernels_in_use():
    assert kernels.available(), "numba is in the test extra; the fused path must be what the tests measure"


@pytest.mark.parametrize("d", [2, 3])
def test_fused_equals_numpy_to_1e12(monkeypatch, d):
    rng = np.random.default_rng(5)
    args = _pair(rng, 2000, d)
    times = np.array([0.0, 0.13, 0.5, 0.77, 1.0, 1.4, -0.2])
    even = np.linspace(0, 1, 37)
    fused = RotationalFlow(*args)
    a, b = fused.positions(times), fused.positions(even)
    angles, centers = fused.angles, fused.centers
    monkeypatch.setattr(kernels, "_HAVE", False)
    ref = RotationalFlow(*args)
    scale = 1 + np.abs(args[0]).max() + np.abs(args[2]).max()
    np.testing.assert_allclose(a, ref.positions(times), rtol=0, atol=1e-12 * scale)
    np.testing.assert_allclose(b, ref.positions(even), rtol=0, atol=1e-12 * scale)
    np.testing.assert_allclose(angles, ref.angles, rtol=0, atol=1e-12)
    np.testing.assert_allclose(centers[2:], ref.centers[2:], rtol=0, atol=1e-9 * scale)


@pytest.mark.parametrize("d", [2, 3])
def test_incremental_error_bounded_over_1000_steps(d):
    rng = np.random.default_rng(6)
    f = RotationalFlow(*_pair(rng, 500, d))
    times = np.linspace(0.0, 1.0, 1001)
    inc = f.positions(times)
    direct = np.stack([f.positions(float(t)) for t in times])
    scale = np.abs(inc).max()
    err = np.abs(inc - direct).max() / scale
    assert err < kernels.RESEED * 4 * np.finfo(float).eps  # the stated bound: RESEED steps of rounding


def test_iter_positions_is_bit_identical_and_bounded():
    rng = np.random.default_rng(7)
    f = RotationalFlow(*_pair(rng, 300, 3))
    times = np.linspace(0.0, 1.0, 101)
    full = f.positions(times)
    streamed = np.stack([p.copy() for p in f.iter_positions(times, batch=32)])  # each view is valid until the next
    np.testing.assert_array_equal(streamed, full)
    uneven = np.array([0.0, 0.1, 0.35, 0.9])
    np.testing.assert_array_equal(np.stack([p.copy() for p in f.iter_positions(uneven)]), f.positions(uneven))


def test_float32_on_request():
    rng = np.random.default_rng(8)
    f = RotationalFlow(*_pair(rng, 1000, 3))
    t = np.linspace(0, 1, 11)
    p64, p32 = f.positions(t), f.positions(t, dtype=np.float32)
    assert p32.dtype == np.float32
    assert np.abs(p32 - p64).max() <= 6e-8 * np.abs(p64).max()


def test_fused_validation_names_the_offending_frame():
    rng = np.random.default_rng(9)
    x0, e0, x1, e1 = _pair(rng, 50, 3)
    bad = e1.copy()
    bad[17] *= 1.001
    with pytest.raises(ValueError, match="frames1: frame at index 17 is not orthonormal"):
        RotationalFlow(x0, e0, x1, bad)
    bad = e0.copy()
    bad[4, :, 0] *= -1
    with pytest.raises(ValueError, match="frames0: frame at index 4 has determinant"):
        RotationalFlow(x0, bad, x1, e1)
    bad = e0.copy()
    bad[9, 1, 1] = np.nan
    with pytest.raises(ValueError, match="frames0: non-finite entries .* index 9"):
        RotationalFlow(x0, bad, x1, e1)


def test_fused_mesh_frames_equal_numpy(monkeypatch):
    from rotflow import mesh_frames, shapes

    p, f = shapes.ellipsoid((2.0, 1.0, 0.6), 3)
    p = shapes.bend(p, 0.3, axis=0, up=2)
    fused = mesh_frames(p, f)
    monkeypatch.setattr(kernels, "_HAVE", False)
    np.testing.assert_allclose(fused, mesh_frames(p, f), rtol=0, atol=1e-12)



def test_every_kernel_entry_point_says_none_without_numba():
    """Under ROTFLOW_KERNELS=numpy every fused entry point returns None (the callers then take the
    numpy path); none may raise (kernels.mesh_frames raised NameError)."""
    import subprocess
    import sys

    code = (
        "import numpy as np\n"
        "from rotflow import _kernels as kernels\n"
        "assert not kernels.available()\n"
        "p = np.random.default_rng(0).normal(size=(5, 3))\n"
        "assert kernels.mesh_accumulate(p, np.array([[0, 1, 2]])) is None\n"
        "assert kernels.mesh_frames(p, np.ones((5, 3)), np.zeros(5, dtype=np.int64)) is None\n"
        "assert kernels.helix3(p, p + 1, np.tile([0.0, 0, 1], (5, 1)), np.ones(5), 1e-8) is None\n"
        "print('ok')\n"
    )
    env = {**__import__("os").environ, "ROTFLOW_KERNELS": "numpy"}
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=60)
    assert done.returncode == 0 and done.stdout.strip() == "ok", done.stderr
