"""The fused kernels against the numpy reference for every option, and the incremental evaluation's error bound.

The reference runs in a child process with ``ROTFLOW_KERNELS=numpy`` (the backend is chosen once, at
import), the fused path in another child with the same script, and every array is compared.
"""

import importlib.util

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st
from scipy.spatial.transform import Rotation

from rotflow import TOL, RotationalFlow, so2
from rotflow import _kernels as kernels
from conftest import run_under_backend

# the in-process side of each comparison runs numba's kernels, at every size
pytestmark = pytest.mark.usefixtures("numba_kernels")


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
    """numba is in the test extra: the fused path is what the tests measure, unless ROTFLOW_KERNELS=numpy."""
    import os

    assert kernels.available() is (os.environ.get("ROTFLOW_KERNELS", "").lower() != "numpy")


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
    streamed = np.stack([p.copy() for p in f.iter_positions(times, chunk=32)])  # each view is valid until the next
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


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 2**32 - 1), st.booleans(), st.sampled_from([2, 3]))
def test_numpy_logarithms_and_helices_equal_numba_on_every_branch(seed, one, d):
    """relative_log, log3, canonical_sign and helix_coefficients: the numpy paths against numba's (or, without
    numba, the same kernels run as Python) on angle 0, tiny angles, generic ones, past 90 degrees, half turns
    with diagonal ties and no skew part (the canonical sign), near half turns, and hostile frames."""
    from rotflow._kernels import helix, logarithm as L

    rng = np.random.default_rng(seed)
    n = 40
    e0 = (Rotation.random(1 if one else n, rng=rng).as_matrix() if d == 3
          else so2.matrix_from_angle(rng.uniform(-4, 4, 1 if one else n)))
    if d == 3:
        z = rng.choice([[0, 0, 1.0], [1, 1, 0], [1, 1, 1], [0, -1, 1], [0.3, -0.9, 0.2]], n)
        z /= np.linalg.norm(z, axis=1)[:, None]
        half = 2 * z[:, :, None] * z[:, None, :] - np.eye(3)  # exactly symmetric half turns
        turn = Rotation.from_rotvec(z * rng.choice([0.0, 1e-12, 0.3, 2.5, np.pi - 1e-9, np.pi], n)[:, None]).as_matrix()
        rel = np.where(rng.random(n)[:, None, None] < 0.3, half, turn)
    else:
        rel = so2.matrix_from_angle(rng.choice([0.0, 1e-12, 0.3, 2.5, np.pi, -np.pi], n))
    e1 = rel @ e0
    hostile = rng.choice(n, 4, replace=False)
    e1[hostile[0], 1, 1] = np.inf
    e1[hostile[1], 0, d - 1] = np.nan
    e1[hostile[2]] *= 1.1
    e1[hostile[3], :, 0] *= -1  # a reflection
    with np.errstate(invalid="ignore", over="ignore"):
        a, b = L._relative_log_numba(e0, e1, TOL), L._relative_log_numpy(e0, e1, TOL)
    good = np.isfinite(a.err) & np.isfinite(a.det)  # numba gives inf or NaN for a non-finite entry, numpy NaN
    np.testing.assert_array_equal(np.isfinite(b.err) & np.isfinite(b.det), good)
    np.testing.assert_allclose(b.err[good], a.err[good], rtol=0, atol=1e-15)
    np.testing.assert_allclose(b.det[good], a.det[good], rtol=0, atol=1e-15)
    np.testing.assert_array_equal(b.frames0, e0)
    np.testing.assert_array_equal(b.frames1, e1)
    good = good.all(axis=0)
    np.testing.assert_allclose(b.angle[good], a.angle[good], rtol=0, atol=1e-14)
    m = int(good.sum())
    args = (rng.normal(size=(m, d)), rng.normal(size=(m, d)), a.angle[good], None if d == 2 else a.axis[good], TOL.tiny_half_angle)
    for want, got in zip(helix._coefficients_numba(*args), helix._coefficients_numpy(*args)):
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-13)
    if d == 2:
        assert a.axis is None and b.axis is None
        return
    np.testing.assert_allclose(b.axis[good], a.axis[good], rtol=0, atol=1e-14)
    for r in (rel, rel[int(rng.integers(n))]):  # a batch, and one rotation
        (ax, ang), (bx, bng) = L._log3_numba(r, TOL), L._log3_numpy(r, TOL)
        assert bx.shape == ax.shape and np.shape(bng) == np.shape(ang)
        np.testing.assert_allclose(bx, ax, rtol=0, atol=1e-14)
        np.testing.assert_allclose(bng, ang, rtol=0, atol=1e-14)
    v = rng.choice([0.0, 1e-10, -1e-10, 0.5, -0.5], (n, 3))  # the first component above 1e-9 (x when none is)
    first = v[np.arange(n), np.argmax(np.abs(v) > 1e-9, axis=1)]
    np.testing.assert_array_equal(L.canonical_sign(v, 1e-9), np.where(first < 0, -1.0, 1.0))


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



_CONFIGS = """
import numpy as np
from rotflow import AlignedFlow, KeyframeFlow, RotationalFlow, StraightFlow, flow_between, mesh_frames, shapes, so2, so3
from rotflow.neighbours import mesh_edges, polyline_edges

def rot3(rng, n):
    axes = rng.normal(size=(n, 3))
    return so3.matrix_from_axis_angle(axes / np.linalg.norm(axes, axis=1, keepdims=True), rng.uniform(0, np.pi, n))

rng = np.random.default_rng(5)
e = shapes.ellipse(60)
t2 = shapes.similarity_2d(e, angle=np.pi, scale=1.2, translation=(1.0, 0.5))
half = so2.matrix_from_angle(np.where(np.arange(60) % 2 == 0, 1.0, -1.0) * (np.pi - 1e-3))  # turning both ways
eye2 = np.stack([np.eye(2)] * 60)
p3, q3 = rng.normal(size=(40, 3)) * 10, rng.normal(size=(40, 3)) * 10
a3, b3 = rot3(rng, 40), rot3(rng, 40)
# exact degenerate vertices: angle 0, exact half turn, coincident points
b3[0] = a3[0]
b3[1] = np.diag([-1.0, -1.0, 1.0]) @ a3[1]
q3[2] = p3[2]
near_pi = so3.matrix_from_axis_angle(np.tile([0.0, 0.6, 0.8], (40, 1)), np.full(40, np.pi - 1e-9))
noisy = a3 + 1e-3 * rng.normal(size=a3.shape)  # for project=True
edges2, edges3 = polyline_edges(60, closed=True), polyline_edges(40)
mesh, faces = shapes.ellipsoid((2.0, 1.0, 0.6), 2)
bent = shapes.bend(mesh, 0.8, axis=0, up=2)
flows = {
    "2d-half-consistent-batched": RotationalFlow(e, eye2, t2, half, axis_sign="consistent", edges=edges2),
    "2d-half-canonical-batched": RotationalFlow(e, eye2, t2, half, axis_sign="canonical"),
    "2d-half-auto-edges": RotationalFlow(e, eye2, t2, half, edges=edges2),
    "2d-single-frames": RotationalFlow(e, np.eye(2), t2, so2.matrix_from_angle(2.5)),
    "2d-random-batched": RotationalFlow(e, eye2, t2, so2.matrix_from_angle(rng.uniform(-3, 3, 60))),
    "2d-project": RotationalFlow(e, eye2 + 1e-3, t2, half, project=True),
    "2d-straight": StraightFlow(e, eye2, t2, half),
    "3d-random": RotationalFlow(p3, a3, q3, b3),
    "3d-single-frames": RotationalFlow(p3, np.eye(3), q3, b3[5]),
    "3d-project": RotationalFlow(p3, noisy, q3, b3, project=True),
    "3d-near-pi-consistent": RotationalFlow(p3, np.stack([np.eye(3)] * 40), q3, near_pi, axis_sign="consistent", edges=edges3),
    "3d-near-pi-canonical": RotationalFlow(p3, np.eye(3), q3, near_pi),
    "3d-batched-shape": RotationalFlow(p3.reshape(4, 10, 3), a3.reshape(4, 10, 3, 3), q3.reshape(4, 10, 3), b3.reshape(4, 10, 3, 3)),
    "3d-straight": StraightFlow(p3, a3, q3, b3),
    "3d-aligned": AlignedFlow(p3, a3, q3, b3, align="similarity"),
    "2d-aligned-one-frame0": AlignedFlow(e, np.eye(2), t2, half, align="rigid"),
    "3d-keyframes": KeyframeFlow([p3, 0.5 * (p3 + q3), q3], [a3, a3, b3], [0.0, 0.4, 1.0]),
    "mesh-default": flow_between(mesh, bent, faces=faces),
    "mesh-normals": flow_between(mesh, bent, faces=faces, frame_method="normals", align="none"),
}
times = np.array([0.0, 1e-9, 0.1, 0.25, 0.5, 0.9, 1 - 1e-9, 1.0, 1.3, -0.2])
even = np.linspace(0.0, 1.0, 37)
out = {}
for k, f in flows.items():
    out[f"{k}|pos"] = f.positions(times)
    out[f"{k}|even"] = f.positions(even)
    out[f"{k}|frames"] = f.frames(times)
    if hasattr(f, "angles"):
        out[f"{k}|angles"] = f.angles
        out[f"{k}|axes"] = f.axes
        out[f"{k}|float32"] = f.positions(even, dtype=np.float32)
        out[f"{k}|scalar"] = f.positions(0.37)
    if hasattr(f, "centers"):
        c = f.centers
        out[f"{k}|centers"] = np.where(np.isfinite(c), c, 0.0)
# the logarithms on their own, over the cases that branch: 0, small, 90 degrees, past 90, pi, pi - 1e-9
angles = np.array([0.0, 1e-12, 0.3, np.pi / 2, 2.5, np.pi - 1e-9, np.pi, np.pi, np.pi])
axes = np.array([[0, 0, 1.0], [1, 0, 0], [0.6, 0.8, 0], [0, 0, 1], [0.48, -0.6, 0.64], [0, 0.6, 0.8],
                 [0, -1.0, 0], [0, 0.6, -0.8], [1e-17, -0.6, 0.8]])
r = so3.matrix_from_axis_angle(axes, angles)
r = np.concatenate([r, rot3(rng, 200)])
out["log3|axis"], out["log3|angle"] = so3.axis_angle_from_matrix(r)
out["log2"] = so2.angle_from_matrix(so2.matrix_from_angle(np.concatenate([[np.pi, -np.pi, 0.0], rng.uniform(-4, 4, 50)])))
out["mesh_frames"] = mesh_frames(bent, faces)
np.savez(OUT, **out)
"""


def test_fused_kernels_equal_the_numpy_reference_for_every_option(tmp_path):
    """Every flow class and option (axis_sign auto/canonical/consistent, project, single or batched
    frames, 2D and 3D, float32, a float t, extrapolation, 1e-9 from the ends), the two logarithms on
    their branch cases and the mesh frames: numba's fused kernels against ROTFLOW_KERNELS=numpy."""
    assert importlib.util.find_spec("numba") is not None, "numba is in the test extra; there must be a fused path to compare"
    fused, ref = run_under_backend(tmp_path, "numba", _CONFIGS), run_under_backend(tmp_path, "numpy", _CONFIGS)
    assert fused.keys() == ref.keys()
    for key, want in ref.items():
        got = fused[key]
        assert got.dtype == want.dtype and got.shape == want.shape, key
        scale = 1.0 + np.abs(want).max()
        atol = (1e-6 if want.dtype == np.float32 else 1e-11) * scale
        np.testing.assert_allclose(got, want, rtol=0, atol=atol, err_msg=key)


def test_a_cache_that_cannot_be_written_costs_a_compilation_not_the_call():
    """numba raises the OSError of saving a compiled kernel (a full disk, a file-size limit) out of the call;
    every dispatcher's save is wrapped so that the kernel runs and is simply not cached."""
    from rotflow._kernels import backend, collide

    class Full:
        def save_overload(self, sig, data):
            raise OSError(28, "No space left on device")

    cache = Full()
    backend._tolerant(cache)
    assert cache.save_overload("sig", "data") is None
    backend._tolerant(None)  # a dispatcher without a cache: nothing to wrap
    if backend.HAVE_NUMBA:
        assert collide._clamp01(1.5) == 1.0  # the first call makes every pending kernel's dispatcher
        assert collide._clamp01._cache.save_overload.__qualname__.startswith("_tolerant")
