"""Hostile tests of the refactored core: flows, times, kernels, frames, under both backends.

The numba backend runs in this process (when numba is installed); the numpy reference runs in a
child process with ``ROTFLOW_KERNELS=numpy`` (the backend is chosen once, at import), computing the
same cases (:func:`_cases`), whose answers are compared here. Every test in this file can fail: the
plain failing ones are bugs found by this file (see each test's docstring for observed vs expected).
"""

from __future__ import annotations

import os
import pickle
import subprocess
import sys
import threading
import warnings
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

import rotflow
from rotflow import (
    AlignedFlow,
    KeyframeFlow,
    RotationalFlow,
    StraightFlow,
    flow_between,
    neighbourhood_rotations,
    shapes,
    so2,
    so3,
)
from rotflow.neighbours import knn_edges, mesh_edges, polyline_edges
from rotflow.protocol import iter_positions

# the in-process side of each comparison runs numba's kernels, at every size
pytestmark = pytest.mark.usefixtures("numba_kernels")

HERE = Path(__file__).parent
NUMBA = rotflow._kernels.available()


# -- helpers -------------------------------------------------------------------------------------------
def _rot3(seed, n):
    return Rotation.random(n, random_state=seed).as_matrix()


def _rand_case(d, n, seed):
    rng = np.random.default_rng(seed)
    p0, p1 = rng.normal(size=(n, d)), rng.normal(size=(n, d))
    if d == 2:
        e0, e1 = so2.matrix_from_angle(rng.uniform(-3, 3, n)), so2.matrix_from_angle(rng.uniform(-3, 3, n))
    else:
        e0, e1 = _rot3(seed, n), _rot3(seed + 1000, n)
    return p0, e0, p1, e1


def _half_turns(d, n, seed):
    if d == 2:
        return so2.matrix_from_angle(np.full(n, np.pi))
    rng = np.random.default_rng(seed)
    ax = rng.normal(size=(n, 3))
    ax /= np.linalg.norm(ax, axis=1, keepdims=True)
    return Rotation.from_rotvec(np.pi * ax).as_matrix()


def _outcome(f):
    """The value of ``f()`` or ``("raise", type name, message)``: errors compare across backends too."""
    try:
        return f()
    except Exception as exc:  # noqa: BLE001 - the type is part of what is compared
        return ("raise", type(exc).__name__, str(exc))


def _kabsch(a, b):
    """Independent Kabsch (numpy SVD): the rotation R minimising sum |R a_j - b_j|^2."""
    a = a - a.mean(0)
    b = b - b.mean(0)
    u, _, vt = np.linalg.svd(a.T @ b)
    dm = np.eye(a.shape[1])
    dm[-1, -1] = np.sign(np.linalg.det(vt.T @ u.T))
    return vt.T @ dm @ u.T


def _rings(edges, n):
    nb = [{i} for i in range(n)]
    for a, b in edges:
        nb[a].add(b)
        nb[b].add(a)
    return [sorted(s) for s in nb]


def _ref_helix(p0, e0, p1, e1, t):
    """Independent reference of the paper (eqs. 1-2 and 10): centre by least squares, scipy rotations."""
    d = p0.shape[1]
    out = np.empty((len(t),) + p0.shape)
    for i in range(len(p0)):
        r = e1[i] @ e0[i].T
        if d == 2:
            th = np.arctan2(r[1, 0], r[0, 0])
            c = np.linalg.solve(np.eye(2) - r, p1[i] - r @ p0[i])
            for k, tk in enumerate(t):
                out[k, i] = c + so2.matrix_from_angle(tk * th) @ (p0[i] - c)
        else:
            rv = Rotation.from_matrix(r).as_rotvec()
            phi = np.linalg.norm(rv)
            z = rv / phi
            h = z @ (p1[i] - p0[i])
            a = np.vstack([np.eye(3) - r, z[None]])
            c = np.linalg.lstsq(a, np.r_[p1[i] - h * z - r @ p0[i], z @ p0[i]], rcond=None)[0]
            for k, tk in enumerate(t):
                out[k, i] = c + Rotation.from_rotvec(tk * phi * z).as_matrix() @ (p0[i] - c) + tk * h * z
    return out


def _child(code: str, numpy_backend: bool = True, extra_env=None, strict: bool = True) -> subprocess.CompletedProcess:
    env = dict(os.environ, ROTFLOW_KERNELS="numpy" if numpy_backend else "numba")
    env.update(extra_env or {})
    flags = ["-W", "error::RuntimeWarning"] if strict else ["-W", "ignore::RuntimeWarning"]
    return subprocess.run([sys.executable, *flags, "-c", code], env=env,
                          capture_output=True, text=True, timeout=120)


# -- the cases both backends compute -------------------------------------------------------------------------
T_EVEN = np.linspace(-0.5, 1.5, 41)
T_RAND = np.sort(np.r_[np.random.default_rng(7).uniform(-0.5, 1.5, 15), 0.0, 1.0])


def _cases() -> dict:
    """Answers of the public API on hostile inputs; the same code under either backend."""
    out = {}
    for d in (2, 3):
        n = 40
        p0, e0, p1, e1 = _rand_case(d, n, 11 + d)
        eye = np.broadcast_to(np.eye(d), (n, d, d))
        for scale in (1.0, 1e12, 1e-300):
            f = RotationalFlow(p0 * scale, e0, p1 * scale, e1)
            out[f"rand{d}_{scale}"] = (f.positions(T_EVEN), f.positions(T_RAND), f.frames(T_RAND), f.centers, f.angles, f.axes)
            g = StraightFlow(p0 * scale, e0, p1 * scale, e1)
            out[f"straight{d}_{scale}"] = (g.positions(T_EVEN), g.frames(T_RAND))
        half = _half_turns(d, n, 5)
        special = {"half": (p0, eye, p1, half), "zero": (p0, eye, p1, eye), "coincident": (p0, eye, p0, half),
                   "coincident_rand": (p0, e0, p0, e1)}
        for name, (a, b, c, e) in special.items():
            f = RotationalFlow(a, b, c, e)
            out[f"{name}{d}"] = (f.positions(T_EVEN), f.positions(T_RAND), f.angles, f.axes, f.frames(T_RAND))
        chain = np.c_[np.arange(n - 1), np.arange(1, n)]
        f = RotationalFlow(p0, eye, p1, half, axis_sign="consistent", edges=chain)
        out[f"half_consistent{d}"] = (f.positions(T_EVEN), f.angles, f.axes)
        # input forms: Fortran order, reversed views, transposed frames, read-only, float32, ints, lists
        rev = np.ascontiguousarray(p0[:, ::-1])[:, ::-1]
        e0t = np.ascontiguousarray(np.swapaxes(e0, 1, 2)).transpose(0, 2, 1)
        ro = p1.copy()
        ro.flags.writeable = False
        out[f"forms{d}"] = (
            RotationalFlow(np.asfortranarray(p0), np.asfortranarray(e0), p1, e1).positions(T_RAND),
            RotationalFlow(rev, e0t, ro, e1).positions(T_RAND),
            RotationalFlow(p0.astype(np.float32), e0.astype(np.float32), p1, e1).positions(T_RAND),
            RotationalFlow(np.rint(p0 * 10).astype(int), np.eye(d, dtype=int), p1.tolist(), e1.tolist()).positions(T_RAND),
            RotationalFlow(p0, np.eye(d) * 1.001, p1, e1 + 1e-3, project=True).positions(T_RAND),
        )
        # refusals: NaN / inf with index, reflections, non-orthonormal, empty, n mismatch
        bad = p1.copy()
        bad[17, 1] = np.nan
        badf = e1.copy()
        badf[9, 0, 0] = np.inf
        refl = e1.copy()
        refl[4] = -refl[4] if d == 3 else refl[4][:, ::-1]
        skew = e1.copy()
        skew[30] *= 1.01
        out[f"refuse{d}"] = (
            _outcome(lambda: RotationalFlow(p0, e0, bad, e1)),
            _outcome(lambda: RotationalFlow(p0, e0, p1, badf)),
            _outcome(lambda: RotationalFlow(p0, e0, p1, badf, project=True)),
            _outcome(lambda: RotationalFlow(p0, e0, p1, refl)),
            _outcome(lambda: RotationalFlow(p0, e0, p1, refl, project=True)),
            _outcome(lambda: RotationalFlow(p0, e0, p1, skew)),
            _outcome(lambda: RotationalFlow(np.zeros((0, d)), np.eye(d), np.zeros((0, d)), np.eye(d))),
            _outcome(lambda: RotationalFlow(p0, e0, p1[:-1], e1[:-1])),
            _outcome(lambda: RotationalFlow(p0, e0, p1, e1).positions([[0.5]])),
            _outcome(lambda: RotationalFlow(p0, e0, p1, e1).positions([0.5, np.nan])),
            _outcome(lambda: RotationalFlow(p0, e0, p1, e1, axis_sign="sideways")),
        )
    # flow_between: every frame method, alignment and axis sign; 2D curves and a 3D mesh
    ell = shapes.ellipse(24)
    target2 = 1.5 * so2.rotate(2.0, ell) + 0.05 * np.random.default_rng(1).normal(size=ell.shape)
    mesh, faces = shapes.ellipsoid(subdivisions=1)
    target3 = mesh @ _rot3(3, 1)[0].T + 0.05 * np.random.default_rng(2).normal(size=mesh.shape)
    for fm in ("auto", "neighbourhood", "normals"):
        for al in ("auto", "none", "translate", "rigid", "similarity"):
            for axs in ("auto", "canonical", "consistent"):
                for closed in (None, False):
                    f = flow_between(ell, target2, frame_method=fm, align=al, axis_sign=axs, closed=closed)
                    out[f"fb2_{fm}_{al}_{axs}_{closed}"] = (f.positions(T_RAND), f.frames(T_RAND))
                f = flow_between(mesh, target3, faces=faces, frame_method=fm, align=al, axis_sign=axs)
                out[f"fb3_{fm}_{al}_{axs}"] = (f.positions(T_RAND), f.frames(T_RAND))
    f = flow_between(mesh, target3)  # a 3D point set: k nearest neighbours
    out["fb3_points"] = f.positions(T_RAND)
    f = flow_between(ell, target2, keys=[(1.2 * ell, 0.5)], method="straight")
    out["fb2_keys"] = f.positions(T_RAND)
    return out


@pytest.fixture(scope="module")
def numpy_cases(tmp_path_factory):
    path = tmp_path_factory.mktemp("numpy_backend") / "cases.pkl"
    code = (
        "import sys, pickle; sys.path.insert(0, %r); import rotflow; assert not rotflow._kernels.available(); "
        "import test_core_hostile as m; pickle.dump(m._cases(), open(%r, 'wb'))" % (str(HERE), str(path))
    )
    res = _child(code, strict=False)  # RuntimeWarnings: test_inf_frame_refused_without_runtime_warning_numpy_backend
    assert res.returncode == 0, res.stderr[-3000:]
    with open(path, "rb") as fh:
        return pickle.load(fh)


def _compare(a, b, key, rel=1e-12):
    if isinstance(a, tuple) and a and isinstance(a[0], str) and a[0] == "raise":
        assert a == b, f"{key}: backends disagree: {a} vs {b}"
        return
    if isinstance(a, tuple):
        assert isinstance(b, tuple) and len(a) == len(b), key
        for k, (x, y) in enumerate(zip(a, b)):
            _compare(x, y, f"{key}[{k}]", rel)
        return
    a, b = np.asarray(a), np.asarray(b)
    assert a.shape == b.shape, f"{key}: shapes {a.shape} vs {b.shape}"
    assert np.array_equal(np.isnan(a), np.isnan(b)), f"{key}: NaN in different places"
    m = np.isfinite(a)
    if m.any():
        scale = max(float(np.abs(a[m]).max()), np.finfo(float).tiny)
        err = float(np.abs(a[m] - b[m]).max()) / scale
        assert err <= rel, f"{key}: backends differ by {err:.3g} relative"


# -- backends agree ------------------------------------------------------------------------------------------
@pytest.mark.skipif(not NUMBA, reason="needs numba for the comparison")
def test_backends_agree_on_every_case(numpy_cases):
    mine = _cases()
    assert set(mine) == set(numpy_cases)
    for key in mine:
        _compare(mine[key], numpy_cases[key], key)


def test_refusals_name_argument_and_index():
    p0, e0, p1, e1 = _rand_case(3, 40, 14)
    ref = _cases()["refuse3"]
    assert "points1" in ref[0][2] and "index 17" in ref[0][2]
    assert "frames1" in ref[1][2] and "index 9" in ref[1][2] and "non-finite" in ref[1][2]
    assert ref[2] == ref[1]  # project=True refuses non-finite frames the same way
    assert "index 4" in ref[3][2] and "determinant" in ref[3][2]
    assert ref[4] == ref[3]  # and reflections
    assert "index 30" in ref[5][2] and "project=True" in ref[5][2]
    assert "points0" in ref[6][2] and "at least one point" in ref[6][2]
    assert "correspond" in ref[7][2]
    assert ref[8][2].startswith("t:") and ref[9][2] == "t: non-finite time at index 1"
    assert "axis_sign" in ref[10][2] and "'sideways'" in ref[10][2]
    assert all(r[0] == "raise" and r[1] == "ValueError" for r in ref)


def test_inf_frame_refused_without_runtime_warning_numpy_backend():
    """Was a bug (numpy backend only). Observed: with RuntimeWarnings as errors (the project's own pytest
    setting), ``RotationalFlow(p, I, q, E1)`` with ``E1[2, 1, 1] = inf`` in 3D raises
    ``RuntimeWarning: invalid value encountered in multiply`` from ``_log3_numpy`` (called outside
    the ``np.errstate`` of ``relative_log``); expected: the named ValueError "frames1: non-finite
    entries ... at index 2", as the numba backend and the 2D numpy path give."""
    code = (
        "import numpy as np\nfrom rotflow import RotationalFlow\n"
        "e = np.broadcast_to(np.eye(3), (4, 3, 3)).copy(); e1 = e.copy(); e1[2, 1, 1] = np.inf\n"
        "try:\n    RotationalFlow(np.zeros((4, 3)), e, np.ones((4, 3)), e1)\n"
        "except ValueError as exc:\n    print('OK', exc)\n"
    )
    res = _child(code)
    assert res.returncode == 0 and "OK frames1: non-finite entries" in res.stdout and "index 2" in res.stdout, res.stderr[-800:]


# -- numerics against an independent reference --------------------------------------------------------------
@pytest.mark.parametrize("d", [2, 3])
@pytest.mark.parametrize("scale", [1.0, 1e12, 1e-300])
def test_positions_match_independent_helix(d, scale):
    rng = np.random.default_rng(20 + d)
    n = 12
    p0, p1 = rng.normal(size=(n, d)), rng.normal(size=(n, d))
    if d == 2:
        e0 = so2.matrix_from_angle(rng.uniform(-3, 3, n))
        e1 = so2.matrix_from_angle(rng.uniform(0.3, 3.0, n) * rng.choice([-1, 1], n)) @ e0
    else:
        e0, e1 = _rot3(5, n), _rot3(6, n)
    t = np.r_[np.linspace(-0.3, 1.3, 17), 0.123]
    got = RotationalFlow(p0 * scale, e0, p1 * scale, e1).positions(t) / scale
    assert np.abs(got - _ref_helix(p0, e0, p1, e1, t)).max() < 1e-12


@pytest.mark.parametrize("d", [2, 3])
def test_special_angles(d):
    n = 8
    p0, _, p1, _ = _rand_case(d, n, 3)
    eye = np.broadcast_to(np.eye(d), (n, d, d))
    t = np.linspace(0, 1, 11)
    # angle 0: the straight line exactly (to rounding)
    f = RotationalFlow(p0, eye, p1, eye)
    assert np.abs(f.positions(t) - (p0 + t[:, None, None] * (p1 - p0))).max() < 1e-14
    assert np.isnan(f.centers).all() and (f.angles == 0).all()
    # coincident points: the point stays while the frame turns
    half = _half_turns(d, n, 1)
    f = RotationalFlow(p0, eye, p0, half)
    assert np.array_equal(f.positions(t), np.broadcast_to(p0, (len(t),) + p0.shape))
    # exact half turn: the midpoint is on the circle of diameter x0 x1 (2D) / the helix's circle (3D)
    f = RotationalFlow(p0, eye, p1, half)
    np.testing.assert_allclose(f.angles, np.pi, atol=1e-15)
    mid = f.positions(0.5)
    c = f.centers
    if d == 2:
        np.testing.assert_allclose(c, 0.5 * (p0 + p1), atol=1e-13)
        np.testing.assert_allclose(np.linalg.norm(mid - c, axis=1), np.linalg.norm(p0 - c, axis=1), atol=1e-13)
    f32 = RotationalFlow(p0, eye, p1, half).positions(t, dtype=np.float32)
    assert f32.dtype == np.float32 and np.abs(f32 - f.positions(t)).max() < 1e-6


@pytest.mark.parametrize("d", [2, 3])
def test_serial_parallel_switch_identical(d):
    """19999 / 20000 / 20001 vertices straddle PARALLEL_FROM: the common vertices agree bit for bit."""
    p0, e0, p1, e1 = _rand_case(d, 20001, 40 + d)
    te, tr = np.linspace(0, 1, 33), np.array([0.3, 0.71, -0.2])
    res = []
    for m in (19999, 20000, 20001):
        f = RotationalFlow(p0[:m], e0[:m], p1[:m], e1[:m])
        res.append([f.positions(te)[:, :19999], f.positions(tr)[:, :19999], f.frames(tr)[:, :19999],
                    f.angles[:19999], f.axes[:19999]])
    for other in res[1:]:
        for x, y in zip(res[0], other):
            assert np.array_equal(x, y)


@pytest.mark.skipif(not NUMBA, reason="numba only")
def test_parallel_variant_really_runs_in_parallel(tmp_path):
    """Was a bug (numba cache). ``backend.sized`` compiles ONE Python function twice (``njit`` and
    ``njit(parallel=True)``), both with ``cache=True``. numba's cache index keys an entry by the
    signature and the bytecode, not the target options, so both variants share one cache entry and
    whichever is compiled first is loaded for both. Reproducer, with a fresh ``NUMBA_CACHE_DIR``:
    ``helix_coefficients`` on 3 vertices, then on 25000, then ``numba.threading_layer()``.
    Observed: "Threading layer is not initialized" (the >= 20000 "parallel" call ran the serial
    code); expected: a threading layer (the parallel kernel launched). Compiled in the other order,
    the serial variant is the parallel code instead (the pool is woken for 3 vertices)."""
    code = (
        "import numpy as np, numba\nfrom rotflow._kernels import helix\n"
        "helix.helix_coefficients(np.zeros((3, 2)), np.ones((3, 2)), np.ones(3), None, 1e-150)\n"
        "helix.helix_coefficients(np.zeros((25000, 2)), np.ones((25000, 2)), np.ones(25000), None, 1e-150)\n"
        "print('LAYER', numba.threading_layer())\n"
    )
    res = _child(code, numpy_backend=False, extra_env={"NUMBA_CACHE_DIR": str(tmp_path / "cache")})
    assert res.returncode == 0 and "LAYER" in res.stdout, res.stderr[-600:]


# -- batches and broadcasting --------------------------------------------------------------------------------
def test_batched_shapes_and_broadcast_frames():
    p0, e0, p1, e1 = _rand_case(3, 6, 8)
    fb = RotationalFlow(p0.reshape(2, 3, 3), e0.reshape(2, 3, 3, 3), p1.reshape(2, 3, 3), e1.reshape(2, 3, 3, 3))
    fr = RotationalFlow(p0, e0, p1, e1)
    t = np.linspace(0, 1, 7)
    assert fb.positions(t).shape == (7, 2, 3, 3) and fb.frames(0.4).shape == (2, 3, 3, 3)
    assert np.array_equal(fb.positions(t).reshape(7, 6, 3), fr.positions(t))
    assert fb.centers.shape == (2, 3, 3) and fb.angles.shape == (2, 3) and fb.axes.shape == (2, 3, 3)
    one = RotationalFlow(p0, np.eye(3), p1, e1)
    many = RotationalFlow(p0, np.broadcast_to(np.eye(3), (6, 3, 3)), p1, e1)
    assert np.array_equal(one.positions(t), many.positions(t)) and np.array_equal(one.frames(t), many.frames(t))
    bad = p1.reshape(2, 3, 3).copy()
    bad[1, 2, 0] = np.inf
    with pytest.raises(ValueError, match=r"points1: .*index \(1, 2\)"):
        RotationalFlow(p0.reshape(2, 3, 3), np.eye(3), bad, np.eye(3))
    n1 = RotationalFlow([[1.0, 0.0]], np.eye(2), [[0.0, 1.0]], so2.matrix_from_angle(np.pi / 2))
    np.testing.assert_allclose(n1.positions(0.5), [[np.sqrt(0.5), np.sqrt(0.5)]], atol=1e-15)


# -- mutation safety -------------------------------------------------------------------------------------------
def _mutation_subjects():
    return {
        "rotational": lambda a, b, c, e: RotationalFlow(a, b, c, e),
        "straight": lambda a, b, c, e: StraightFlow(a, b, c, e),
        "keyframe": lambda a, b, c, e: KeyframeFlow([a, 0.5 * (a + c), c], [b, b, e], [0.0, 0.5, 1.0]),
        "aligned_rigid": lambda a, b, c, e: AlignedFlow(a, b, c, e, align="rigid"),
        "aligned_none": lambda a, b, c, e: AlignedFlow(a, b, c, e, align="none"),
        "flow_between_frames": lambda a, b, c, e: flow_between(a, c, frames0=b, frames1=e),
        "flow_between_derived": lambda a, b, c, e: flow_between(a, c),
    }


@pytest.mark.parametrize("d", [2, 3])
@pytest.mark.parametrize("kind", ["rotational", "straight", "keyframe"])
def test_flow_survives_mutation_of_inputs(kind, d):
    p0, e0, p1, e1 = _rand_case(d, 6, 9)
    a, b, c, e = p0.copy(), e0.copy(), p1.copy(), e1.copy()
    f = _mutation_subjects()[kind](a, b, c, e)
    t = np.array([0.0, 0.3, 1.0])
    before = f.positions(t), f.frames(t)
    a += 5.0
    c -= 3.0
    b[...] = 0.0
    e[...] = 7.0
    assert np.array_equal(f.positions(t), before[0]) and np.array_equal(f.frames(t), before[1])


@pytest.mark.parametrize("d", [2, 3])
@pytest.mark.parametrize("kind", ["aligned_rigid", "aligned_none", "flow_between_frames", "flow_between_derived"])
def test_aligned_flow_survives_mutation_of_inputs(kind, d):
    """Was a bug. ``AlignedFlow`` keeps the caller's arrays (``as_point_pair`` / ``as_frames`` return them
    uncopied when they are float64 C-contiguous) and pins t = 0 and t = 1 to them, so does
    ``flow_between`` (rigid prealignment by default). Reproducer:
    ``a = p0.copy(); f = flow_between(a, p1); a += 5; f.positions(0.0)`` returns ``p0 + 5``.
    Expected: ``p0`` (the flow is fixed at construction, as RotationalFlow and StraightFlow are)."""
    p0, e0, p1, e1 = _rand_case(d, 6, 9)
    a, b, c, e = p0.copy(), e0.copy(), p1.copy(), e1.copy()
    f = _mutation_subjects()[kind](a, b, c, e)
    t = np.array([0.0, 0.3, 1.0])
    before = f.positions(t), f.frames(t)
    a += 5.0
    c -= 3.0
    b[...] = 0.0
    e[...] = 7.0
    assert np.array_equal(f.positions(t), before[0]), "positions changed with the caller's arrays"
    assert np.array_equal(f.frames(t), before[1]), "frames changed with the caller's arrays"


def test_keyframe_flow_survives_mutation_of_key_times():
    """Was a bug. ``KeyframeFlow`` stores ``np.asarray(times)``: the caller's float64 array itself.
    Reproducer: ``kt = np.array([0, .5, 1.]); f = KeyframeFlow([a, a+1, a+3], [I]*3, kt);
    kt[1] = 0.9`` changes ``f.positions(0.75)`` (a + 2.0 -> a + 1.6). Expected: unchanged."""
    a = shapes.ellipse(8)
    kt = np.array([0.0, 0.5, 1.0])
    f = KeyframeFlow([a, a + 1.0, a + 3.0], [np.eye(2)] * 3, kt)
    before = f.positions(0.75)
    kt[1] = 0.9
    assert np.array_equal(f.positions(0.75), before)


@pytest.mark.parametrize("kind", sorted(_mutation_subjects()))
def test_returned_arrays_do_not_alias_state(kind):
    p0, e0, p1, e1 = _rand_case(3, 6, 10)
    f = _mutation_subjects()[kind](p0.copy(), e0.copy(), p1.copy(), e1.copy())
    t = np.array([0.0, 0.3, 1.0])
    before = f.positions(t), f.frames(t)
    props = [nm for nm in ("angles", "axes", "centers", "relative_rotations") if hasattr(f, nm)]
    snap = [getattr(f, nm) for nm in props]
    for arr in [f.positions(0.0), f.positions(1.0), f.frames(0.0), f.frames(1.0), f.positions(t), f.frames(t)] + [
        getattr(f, nm) for nm in props
    ]:
        arr[...] = 99.0
    assert np.array_equal(f.positions(t), before[0]) and np.array_equal(f.frames(t), before[1])
    for nm, s in zip(props, snap):
        assert np.array_equal(getattr(f, nm), s, equal_nan=True), nm


def test_out_argument_written_and_not_aliased():
    p0, e0, p1, e1 = _rand_case(3, 5, 12)
    f = RotationalFlow(p0, e0, p1, e1)
    t = np.r_[np.linspace(0, 1, 9), 0.37]
    buf = np.empty((len(t), 5, 3))
    res = f.positions(t, out=buf)
    assert np.shares_memory(res, buf) and np.array_equal(buf, f.positions(t))
    buf[...] = 0.0  # the caller reusing its buffer changes nothing in the flow
    assert np.array_equal(f.positions(t, out=np.empty((len(t), 5, 3))), f.positions(t))
    one = np.empty((5, 3))
    f.positions(0.3, out=one)
    assert np.array_equal(one, f.positions(0.3))
    for bad in (np.empty((len(t), 5, 3), order="F"), np.empty((len(t), 5, 3), np.float32), np.empty((len(t), 3, 5)),
                np.empty((1, 5, 3))):
        with pytest.raises(ValueError, match="out: expected a C-contiguous, writeable float64"):
            f.positions(t if bad.shape[0] != 1 else 0.3, out=bad)


def test_read_only_out_refused_with_value_error():
    """Was a bug (numba backend). Observed: ``f.positions([0.1, 0.2], out=ro)`` with ``ro`` a read-only
    float64 array of the right shape raises numba's ``TypingError`` ("No implementation of function
    setitem ... readonly array") after an attempted compile; the numpy backend raises
    ``ValueError: output array is read-only``. Expected: a ValueError naming ``out`` (or at least
    the same ValueError under both backends)."""
    p0, e0, p1, e1 = _rand_case(2, 5, 12)
    f = RotationalFlow(p0, e0, p1, e1)
    ro = np.empty((2, 5, 2))
    ro.flags.writeable = False
    with pytest.raises(ValueError):
        f.positions([0.1, 0.2], out=ro)


# -- times ------------------------------------------------------------------------------------------------------
def test_time_forms():
    p0, e0, p1, e1 = _rand_case(3, 5, 13)
    f = RotationalFlow(p0, e0, p1, e1)
    assert f.positions(0.5).shape == (5, 3) and f.positions(np.array(0.5)).shape == (5, 3)
    assert f.positions([0.5]).shape == (1, 5, 3) and f.positions([]).shape == (0, 5, 3)
    assert f.frames([]).shape == (0, 5, 3, 3)
    assert np.array_equal(f.positions(np.array(0.5)), f.positions(0.5))
    t = np.array([0.2, 0.0, 0.7, 1.0, 0.0])
    x, e = f.positions(t), f.frames(t)
    assert np.array_equal(x[1], p0) and np.array_equal(x[3], p1) and np.array_equal(x[4], p0)
    assert np.array_equal(e[1], e0) and np.array_equal(e[3], e1)
    lin = np.linspace(0, 1, 33)
    assert np.array_equal(f.positions(lin)[-1], p1) and np.array_equal(f.positions(lin[::-1])[0], p1)
    # evenly spaced (incremental), nearly even, decreasing, one by one: all agree
    direct = np.stack([f.positions(float(s)) for s in lin])
    assert np.abs(f.positions(lin) - direct).max() < 1e-13
    assert np.abs(f.positions(lin[::-1])[::-1] - direct).max() < 1e-13
    near = lin.copy()
    near[20] += 1e-9
    assert np.abs(f.positions(near) - np.stack([f.positions(float(s)) for s in near])).max() < 1e-13
    big = np.linspace(-40, 40, 4001)
    assert np.abs(f.positions(big)[::250] - np.stack([f.positions(float(s)) for s in big[::250]])).max() < 1e-11
    for bad, msg in (([[0.1, 0.2]], "shape"), ([0.1, np.inf], "index 1"), (np.nan, "non-finite"), ("x", None)):
        with pytest.raises(ValueError, match=msg):
            f.positions(bad)


def test_large_linspace_is_evaluated_incrementally():
    """Was a bug (performance, documentation). ``Tolerances.even_step`` (1e-12) is documented as "far above
    the rounding of np.linspace (a few eps)", but the rounding of ``np.diff(np.linspace(0, 1, T))``
    relative to the step is about ``eps * T``: ``times_of(np.linspace(0, 1, 100000)).step`` is
    None (also ``np.linspace(0, 1, 10000)[::-1]``), so long animations, where the incremental
    evaluation matters most, never get it. Expected: the step of these linspaces."""
    from rotflow._times import times_of

    assert times_of(np.linspace(0, 1, 1000)).step is not None  # holds
    assert times_of(np.linspace(0, 1, 10000)[::-1]).step is not None
    assert times_of(np.linspace(0, 1, 100000)).step is not None


def test_keyframe_flow_empty_times():
    """Was a bug. ``KeyframeFlow.positions([])`` and ``.frames([])`` return None (``out`` is only
    allocated inside the loop over pieces); expected arrays of shape (0, n, d) and (0, n, d, d),
    as every other flow returns."""
    a = shapes.ellipse(8)
    f = KeyframeFlow([a, a + 1.0, a + 3.0], [np.eye(2)] * 3, [0.0, 0.5, 1.0])
    assert isinstance(f.positions([]), np.ndarray) and f.positions([]).shape == (0, 8, 2)
    assert isinstance(f.frames([]), np.ndarray) and f.frames([]).shape == (0, 8, 2, 2)


# -- iter_positions ----------------------------------------------------------------------------------------------
def _iter_subjects():
    p0, e0, p1, e1 = _rand_case(3, 7, 15)
    a = shapes.ellipse(10)
    return {
        "rotational": RotationalFlow(p0, e0, p1, e1),
        "straight": StraightFlow(p0, e0, p1, e1),
        "aligned": AlignedFlow(p0, e0, p1, e1, align="similarity"),
        "keyframe": KeyframeFlow([a, a + 1.0, so2.rotate(1.0, a)], [np.eye(2)] * 2 + [so2.matrix_from_angle(1.0)], [0, 0.4, 1]),
    }


@pytest.mark.parametrize("kind", ["rotational", "straight", "aligned", "keyframe"])
@pytest.mark.parametrize("chunk", [1, 3, 16, 17, 1000])
def test_iter_positions_equals_positions(kind, chunk):
    f = _iter_subjects()[kind]
    for times in (np.linspace(0, 1, 50), np.r_[np.linspace(-0.2, 1.2, 37), 0.5, 0.25, 1.0]):
        got = [x.copy() for x in iter_positions(f, times, chunk)]
        assert len(got) == len(times)
        if hasattr(f, "iter_positions"):  # the flow's own: bit-identical (documented)
            assert all(np.array_equal(x, y) for x, y in zip(got, f.positions(times)))
        else:  # positions in blocks: evenly spaced blocks may take the incremental path, to rounding
            assert np.abs(np.stack(got) - f.positions(times)).max() < 1e-13
        if hasattr(f, "iter_positions"):
            own = [x.copy() for x in f.iter_positions(times, chunk)]
            assert all(np.array_equal(x, y) for x, y in zip(own, got))
    assert list(iter_positions(f, [], chunk)) == []


@pytest.mark.parametrize("kind", ["rotational", "straight", "aligned", "keyframe"])
def test_iter_positions_is_lazy(kind):
    f = _iter_subjects()[kind]
    it = iter_positions(f, np.linspace(0, 1, 3_000_000), 16)  # the whole result would be hundreds of MB
    first = [next(it).copy() for _ in range(3)]
    assert np.array_equal(first[0], f.positions(0.0))
    it.close()


def test_iter_positions_refuses_non_positive_chunk_protocol():
    f = _iter_subjects()["keyframe"]
    for chunk in (0, -5):
        with pytest.raises(ValueError, match="chunk"):
            list(iter_positions(f, [0.1, 0.2], chunk))
    # every flow's own iter_positions refuses it the same way (RotationalFlow rounds positive chunks
    # to multiples of RESEED, but a non-positive one is an error, not a request)
    for kind in ("rotational", "straight", "aligned"):
        for chunk in (0, -5, 2.5):
            with pytest.raises(ValueError, match="chunk: expected a positive number of times"):
                list(_iter_subjects()[kind].iter_positions([0.1, 0.2], chunk))


@pytest.mark.parametrize("chunk", [0, -1])
def test_aligned_iter_positions_non_positive_chunk(chunk):
    """Was a bug. ``AlignedFlow.iter_positions(times, 0)`` raises ``ValueError: range() arg 3 must not be
    zero`` and ``chunk=-1`` ``ValueError: negative dimensions are not allowed``: neither names the
    argument, and ``rotflow.protocol.iter_positions`` refuses with "chunk: expected a positive
    number of times" while RotationalFlow clamps. Expected: the protocol's named refusal (or the
    clamp)."""
    f = _iter_subjects()["aligned"]
    try:
        got = list(f.iter_positions([0.1, 0.2], chunk))
    except ValueError as exc:
        assert "chunk" in str(exc), str(exc)
    else:
        assert all(np.array_equal(x, y) for x, y in zip(got, f.positions([0.1, 0.2])))


# -- flow_between --------------------------------------------------------------------------------------------
def test_flow_between_options_and_messages():
    ell = shapes.ellipse(16)
    tgt = so2.rotate(1.0, ell) * 1.3
    mesh, faces = shapes.ellipsoid(subdivisions=1)
    for kwargs, msg in (
        (dict(axis_sign="both"), "axis_sign: expected one of"),
        (dict(align="affine"), "align: expected one of"),
        (dict(method="curved"), "method: expected one of"),
        (dict(frame_method="tangent"), "frame_method: expected one of"),
        (dict(frames0=np.eye(2)), "frames0 and frames1: give both or neither"),
        (dict(smooth=-1), "smooth"),
        (dict(keys=[(ell[:5], 0.5)]), "keys\\[0\\]"),
        (dict(keys=[(ell, 1.5)]), "strictly increasing"),
    ):
        with pytest.raises(ValueError, match=msg):
            flow_between(ell, tgt, **kwargs)
    with pytest.raises(TypeError):
        flow_between(ell, tgt, frames="normals")  # the old keyword is gone, not silently ignored
    with pytest.raises(ValueError, match="needs faces"):
        flow_between(mesh, mesh, frame_method="normals")
    with pytest.raises(ValueError, match="at least one point"):
        flow_between(np.zeros((0, 2)), np.zeros((0, 2)))
    with pytest.raises(ValueError, match="faces: vertex index"):
        flow_between(mesh, mesh, faces=faces + 1)
    # keys are hit exactly; ends are the user's shapes
    f = flow_between(ell, tgt, keys=[(1.2 * ell, 0.5)])
    assert np.array_equal(f.positions(0.5), 1.2 * ell)
    for closed in (None, False):
        for fm in ("neighbourhood", "normals"):
            g = flow_between(ell, tgt, closed=closed, frame_method=fm)
            assert np.array_equal(g.positions(0.0), ell) and np.array_equal(g.positions(1.0), tgt)


def test_flow_between_refuses_bad_frame_method_with_given_frames():
    """Was a bug. ``flow_between(p0, p1, frames0=E0, frames1=E1, frame_method="tangent")`` is accepted
    (the value is only checked when frames are derived), while every other option (``axis_sign``,
    ``align``, ``method``) is checked whatever the other arguments. Expected: ValueError naming
    ``frame_method``."""
    ell = shapes.ellipse(16)
    e = np.broadcast_to(np.eye(2), (16, 2, 2))
    with pytest.raises(ValueError, match="frame_method"):
        flow_between(ell, so2.rotate(1.0, ell), frames0=e, frames1=e, frame_method="tangent")


def test_degenerate_one_ring_refused_naming_vertex():
    p = np.array([[0, 0, 0], [1, 0, 0], [2, 0, 0], [0, 1, 0], [1, 1, 1.0], [3, 0, 0]])
    faces = np.array([[0, 1, 3], [1, 2, 4], [1, 4, 3], [2, 5, 1]])  # vertex 5's one-ring {1, 2, 5} is collinear
    q = p @ _rot3(5, 1)[0].T
    with pytest.raises(ValueError, match="neighbourhood at index 5 is degenerate"):
        flow_between(p, q, faces=faces)
    with pytest.raises(ValueError, match="neighbourhood at index 5 is degenerate"):
        neighbourhood_rotations(p, q, mesh_edges(faces, len(p)))
    flow_between(p[:5], q[:5], faces=faces[:3])  # without it the mesh is accepted


# -- neighbourhood rotations vs an independent Kabsch ------------------------------------------------------
def _check_against_kabsch(p, q, edges, tol):
    r = neighbourhood_rotations(p, q, edges)
    rings = _rings(edges, len(p))
    err = max(float(np.abs(r[i] - _kabsch(p[ring], q[ring])).max()) for i, ring in enumerate(rings))
    assert err < tol, err
    assert np.abs(np.linalg.det(r) - 1).max() < 1e-12


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_neighbourhood_fit_matches_kabsch_on_meshes(seed):
    rng = np.random.default_rng(seed)
    p, faces = shapes.ellipsoid(subdivisions=2)
    p = p * rng.uniform(0.5, 2.0, 3)
    q = p @ _rot3(seed, 1)[0].T + 0.1 * rng.normal(size=p.shape) + rng.normal(size=3)
    _check_against_kabsch(p, q, mesh_edges(faces, len(p)), 1e-10)
    # reflected target: Horn must give the det-corrected SVD rotation
    _check_against_kabsch(p, q * [1, 1, -1], mesh_edges(faces, len(p)), 1e-9)
    _check_against_kabsch(p, q, knn_edges(p, 6), 1e-10)


def test_neighbourhood_fit_matches_kabsch_planar_and_near_collinear():
    rng = np.random.default_rng(3)
    g = np.stack(np.meshgrid(np.arange(8.0), np.arange(8.0)), -1).reshape(-1, 2)
    flat = np.c_[g, np.zeros(len(g))]
    tgt = flat @ _rot3(2, 1)[0].T + 1e-3 * rng.normal(size=flat.shape)
    _check_against_kabsch(flat, tgt, knn_edges(flat, 4), 1e-10)
    # thin (anisotropic) but not collinear neighbourhoods
    thin = np.c_[np.arange(30.0), 1e-3 * rng.normal(size=30), 1e-3 * rng.normal(size=30)]
    _check_against_kabsch(thin, thin @ _rot3(4, 1)[0].T + 1e-6 * rng.normal(size=thin.shape), knn_edges(thin, 6), 1e-8)
    # 2D polylines
    ell = shapes.ellipse(20)
    _check_against_kabsch(ell, so2.rotate(2.5, ell) + 0.05 * rng.normal(size=ell.shape), polyline_edges(20, closed=True), 1e-12)
    line = np.c_[np.arange(20.0), 1e-7 * rng.normal(size=20), 1e-7 * rng.normal(size=20)]
    with pytest.raises(ValueError, match="degenerate"):
        neighbourhood_rotations(line, line @ _rot3(3, 1)[0].T, polyline_edges(20))


def test_neighbourhood_fit_huge_coordinates():
    p, faces = shapes.ellipsoid(subdivisions=1)
    q = p @ _rot3(8, 1)[0].T + 0.05
    e = mesh_edges(faces, len(p))
    np.testing.assert_allclose(neighbourhood_rotations(p * 1e12, q * 1e12, e), neighbourhood_rotations(p, q, e), atol=1e-12)
    ell = shapes.ellipse(12)
    r = neighbourhood_rotations(ell * 1e12, so2.rotate(0.5, ell) * 1e12, polyline_edges(12, closed=True))
    np.testing.assert_allclose(so2.angle_from_matrix(r), 0.5, atol=1e-12)
    # far past float64's products (1e320): the fit is scale invariant and rescales first
    np.testing.assert_allclose(neighbourhood_rotations(p * 1e160, q * 1e160, e), neighbourhood_rotations(p, q, e), atol=1e-12)


def test_neighbourhood_fit_2d_tiny_coordinates():
    """Was a bug. The 2D fit forms ``sum a . b`` and ``sum a x b`` unscaled: at coordinates 1e-300 both
    underflow to 0 and ``atan2(0, 0) = 0``. Reproducer: ``e = shapes.ellipse(12);
    neighbourhood_rotations(e * 1e-300, so2.rotate(0.5, e) * 1e-300, polyline_edges(12, True))``
    gives identity rotations (angle 0, silently); expected angle 0.5 (the fit is scale invariant,
    as at 1e-150 and 1e12), or a refusal. (1e-160 already gives 0.4991.)"""
    ell = shapes.ellipse(12)
    r = neighbourhood_rotations(ell * 1e-300, so2.rotate(0.5, ell) * 1e-300, polyline_edges(12, closed=True))
    np.testing.assert_allclose(so2.angle_from_matrix(r), 0.5, atol=1e-9)


def test_neighbourhood_fit_3d_tiny_coordinates():
    """Was a bug. In 3D at coordinates 1e-300 the cross-covariance underflows to 0 and the SVD fallback
    refuses a well-spread ellipsoid mesh with "neighbourhood at index 0 is degenerate (its points
    lie on a line or coincide)", which is false. Expected: the same rotations as the unscaled mesh
    (or a message saying the coordinates are too small, as the overflow case says too large)."""
    p, faces = shapes.ellipsoid(subdivisions=1)
    q = p @ _rot3(8, 1)[0].T
    e = mesh_edges(faces, len(p))
    try:
        r = neighbourhood_rotations(p * 1e-300, q * 1e-300, e)
    except ValueError as exc:
        assert "line" not in str(exc), str(exc)
    else:
        np.testing.assert_allclose(r, neighbourhood_rotations(p, q, e), atol=1e-9)


def test_flow_between_2d_overflow_message():
    """Was a bug. ``flow_between(e * 1e160, so2.rotate(0.5, e) * 1e160)`` (no frames given) fails with
    "frames1: non-finite entries (NaN or inf) in the frame at index 0": the 2D neighbourhood fit
    overflows silently to NaN and the error names frames the user never passed. The 3D fit says
    "the cross-covariance of the points overflows ...; rescale the shapes". Expected: that message
    (or a correct flow)."""
    ell = shapes.ellipse(12)
    try:
        flow_between(ell * 1e160, so2.rotate(0.5, ell) * 1e160)
    except ValueError as exc:
        assert "frames1" not in str(exc) and "overflow" in str(exc), str(exc)


# -- threads ------------------------------------------------------------------------------------------------------
def test_flows_from_four_threads_equal_serial():
    def job(seed):
        p0, e0, p1, e1 = _rand_case(3, 3000, seed)
        f = RotationalFlow(p0, e0, p1, e1, axis_sign="consistent", edges=np.c_[np.arange(2999), np.arange(1, 3000)])
        g = flow_between(p0[:300], p1[:300])
        return [f.positions(np.linspace(0, 1, 20)), f.positions(np.array([0.3, 0.7])), f.frames(0.4), f.angles,
                g.positions(np.linspace(0, 1, 5)), neighbourhood_rotations(p0[:500], p1[:500], knn_edges(p0[:500], 6))]

    serial = [job(s) for s in range(4)]
    results: list = [None] * 4
    errors: list = []

    def run(i):
        try:
            for _ in range(2):
                results[i] = job(i)
        except Exception as exc:  # noqa: BLE001
            errors.append(exc)

    threads = [threading.Thread(target=run, args=(i,)) for i in range(4)]
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    assert not errors
    for s, r in zip(serial, results):
        assert all(np.array_equal(a, b) for a, b in zip(s, r))


@pytest.mark.parametrize("scale", [1e-310, 1e-300, 1e300])
@pytest.mark.parametrize("kernels", ["numba", "numpy"])
def test_neighbourhood_fit_scales_exactly_at_the_ends_of_float64(scale, kernels, monkeypatch):
    """The fit scales both shapes by one power of two: a factor passed to the kernels where it is a normal
    float, scaled copies where it is not (subnormal coordinates, 1e-310, need 2^1030); either way the same
    rotations as the unscaled shapes, on numba (at every size) and on numpy."""
    from rotflow._kernels import backend

    monkeypatch.setattr(backend, "NUMBA_FROM", 0 if kernels == "numba" else 10**12)
    p, faces = shapes.ellipsoid(subdivisions=1)
    q = p @ _rot3(8, 1)[0].T
    e = mesh_edges(faces, len(p))
    np.testing.assert_allclose(neighbourhood_rotations(p * scale, q * scale, e), neighbourhood_rotations(p, q, e),
                               atol=1e-6 if scale < 1e-308 else 1e-12)  # subnormals keep fewer digits
    ell = shapes.ellipse(12)
    r = neighbourhood_rotations(ell * scale, so2.rotate(0.5, ell) * scale, polyline_edges(12, closed=True))
    np.testing.assert_allclose(so2.angle_from_matrix(r), 0.5, atol=1e-6 if scale < 1e-308 else 1e-12)
