"""Medial models (paper section 2.3): frames, interpolation properties, boundary, synthetic models."""

import numpy as np
import pytest
from hypothesis import given, strategies as st

from rotflow import so3
from rotflow.fit import fit_similarity
from rotflow.medial import (MedialFlow, MedialModel, MedialStraightFlow, bend_model, boundary_mesh, ellipsoid_model,
                            medial_frames, smooth_boundary, twist_model)
from rotflow.medial.boundary import boundary_points
from rotflow.medial.frames import lattice_derivatives
from rotflow.metrics import mesh_volume
from conftest import DATA, rotations3

T = np.linspace(0, 1, 9)
RADII = np.array([3.0, 1.6, 0.8])


def test_ellipsoid_model_spokes_end_on_the_surface():
    m = ellipsoid_model(5, 9, RADII)
    for ends in (m.up_ends(), m.down_ends(), m.crest_ends()):
        np.testing.assert_allclose(np.sum((ends / RADII) ** 2, axis=1), 1.0, atol=1e-12)
    np.testing.assert_allclose(m.hubs[:, 2], 0.0)
    np.testing.assert_allclose(m.up_lengths, m.down_lengths)  # an m-rep atom: one radius r
    assert len(m.crest_atoms) == 2 * 5 + 2 * 7


def test_frames_follow_section_2_3():
    m = bend_model(ellipsoid_model(4, 7), 0.3)
    f = medial_frames(m)
    np.testing.assert_allclose(np.swapaxes(f, 1, 2) @ f, np.broadcast_to(np.eye(3), f.shape), atol=1e-12)
    np.testing.assert_allclose(np.linalg.det(f), 1.0, atol=1e-12)
    d = m.up_dirs - m.down_dirs
    np.testing.assert_allclose(f[:, :, 0], d / np.linalg.norm(d, axis=1, keepdims=True), atol=1e-12)  # e1
    dxdu, _ = lattice_derivatives(m)
    proj = dxdu - np.sum(dxdu * f[:, :, 0], 1, keepdims=True) * f[:, :, 0]
    np.testing.assert_allclose(f[:, :, 1], proj / np.linalg.norm(proj, axis=1, keepdims=True), atol=1e-12)  # e2
    np.testing.assert_allclose(f[:, :, 2], np.cross(f[:, :, 0], f[:, :, 1]), atol=1e-12)  # e3


def test_dxdu_hand_value():
    m = ellipsoid_model(3, 5)
    dxdu, dxdv = lattice_derivatives(m)
    h = m.hubs.reshape(3, 5, 3)
    np.testing.assert_allclose(dxdu.reshape(3, 5, 3)[1, 2], 0.5 * (h[1, 3] - h[1, 1]))  # central inside
    np.testing.assert_allclose(dxdu.reshape(3, 5, 3)[1, 0], h[1, 1] - h[1, 0])  # one-sided at the edge
    np.testing.assert_allclose(dxdv.reshape(3, 5, 3)[0, 2], h[1, 2] - h[0, 2])


def test_frame_fallbacks():
    m = ellipsoid_model(3, 5)
    # atom 7: up and down spokes made equal -> e1 from the sheet normal dx/du x dx/dv, toward up
    up = m.up_dirs.copy()
    up[7] = [0.0, 0.0, 1.0]
    down = m.down_dirs.copy()
    down[7] = [0.0, 0.0, 1.0]
    f = medial_frames(m.copy(up_dirs=up, down_dirs=down))
    np.testing.assert_allclose(f[7, :, 0], [0.0, 0.0, 1.0], atol=1e-12)
    # dx/du along e1 -> e2 from dx/dv
    hubs = m.hubs.copy().reshape(3, 5, 3)
    hubs[1, :, 2] = np.linspace(0, 4, 5)  # row 1 rises along z: dx/du has a large e1 part but not all
    f2 = medial_frames(m.copy(hubs=hubs.reshape(-1, 3)))
    assert np.all(np.isfinite(f2))
    # a single column: dx/du vanishes everywhere -> dx/dv
    col = ellipsoid_model(3, 5)
    one = MedialModel("lattice", (3, 1), col.hubs[2::5], col.up_dirs[2::5], col.up_lengths[2::5], col.down_dirs[2::5],
                      col.down_lengths[2::5], [], np.zeros((0, 3)), [], np.zeros((0, 3)))
    f3 = medial_frames(one)
    _, dxdv = lattice_derivatives(one)
    np.testing.assert_allclose(np.abs(np.sum(f3[:, :, 1] * dxdv / np.linalg.norm(dxdv, axis=1, keepdims=True), 1)), 1.0, atol=1e-9)
    # a single atom: no derivative at all -> the coordinate axis least aligned with e1
    single = MedialModel("lattice", (1, 1), [[0, 0, 0]], [[0, 0, 1]], [1.0], [[0, 0, -1]], [1.0], [], np.zeros((0, 3)), [], np.zeros((0, 3)))
    fs = medial_frames(single)[0]
    np.testing.assert_allclose(fs[:, 0], [0, 0, 1], atol=1e-12)  # e1 along up - down
    np.testing.assert_allclose(fs[:, 1], [1, 0, 0], atol=1e-12)  # e2: x, the axis least aligned with e1
    np.testing.assert_allclose(fs[:, 2], [0, 1, 0], atol=1e-12)
    with pytest.raises(ValueError, match="atom 0: its up and down spokes coincide"):
        medial_frames(MedialModel("lattice", (1, 1), [[0, 0, 0]], [[0, 0, 1]], [1.0], [[0, 0, 1]], [1.0], [], np.zeros((0, 3)), [], np.zeros((0, 3))))


@given(st.floats(-0.5, 0.5), st.floats(-0.6, 0.6), st.floats(0.0, 1.0))
def test_spoke_difference_stays_along_e1(curv, twist, t):
    a = ellipsoid_model(3, 7)
    b = twist_model(bend_model(a, curv), twist).transformed(so3.matrix_from_axis_angle([0, 1, 0], 0.7), [1, 2, 3])
    flow = MedialFlow(a, b)
    m = flow.model(t)
    e1 = flow.frames(t)[:, :, 0]
    d = m.up_dirs - m.down_dirs
    np.testing.assert_allclose(np.cross(d / np.linalg.norm(d, axis=1, keepdims=True), e1), 0.0, atol=1e-10)
    np.testing.assert_allclose(np.linalg.norm(m.up_dirs, axis=1), 1.0, atol=1e-12)


@given(st.floats(0.0, 1.0))
def test_lengths_geometric_and_endpoints(t):
    a = ellipsoid_model(3, 7)
    b = bend_model(a, 0.4).transformed(np.eye(3), scale=1.7)
    for cls in (MedialFlow, MedialStraightFlow):
        flow = cls(a, b)
        m = flow.model(t)
        np.testing.assert_allclose(m.up_lengths, a.up_lengths * (b.up_lengths / a.up_lengths) ** t, rtol=1e-12)
        np.testing.assert_allclose(m.crest_lengths, a.crest_lengths * (b.crest_lengths / a.crest_lengths) ** t, rtol=1e-12)
    flow = MedialFlow(a, b)
    for name in ("hubs", "up_dirs", "down_dirs", "crest_dirs", "crest_bases", "up_lengths"):
        np.testing.assert_array_equal(getattr(flow.model(0.0), name), getattr(a, name))
        np.testing.assert_array_equal(getattr(flow.model(1.0), name), getattr(b, name))
        np.testing.assert_allclose(getattr(flow.model(1 - 1e-12), name), getattr(b, name), atol=1e-9)


@given(rotations3(), st.tuples(*[st.floats(-5, 5)] * 3))
def test_rigid_motion_is_interpolated_rigidly(r, tau):
    a = bend_model(ellipsoid_model(3, 7), 0.3)
    b = a.transformed(r, tau)
    flow = MedialFlow(a, b)
    p0 = boundary_points(a)
    ref = np.concatenate([a.hubs, p0])
    for t in T:
        m = flow.model(t)
        cur = np.concatenate([m.hubs, boundary_points(m)])
        sim = fit_similarity(ref, cur)
        assert float(sim.scale) == pytest.approx(1.0, abs=1e-9)
        np.testing.assert_allclose(sim.apply(ref), cur, atol=1e-9)  # hubs, spokes and boundary: one rigid motion
        np.testing.assert_allclose(m.up_dirs, a.up_dirs @ sim.rotation.T, atol=1e-9)


def test_straight_baseline_moves_hubs_on_lines_and_slerps_spokes_in_world():
    a = ellipsoid_model(3, 7)
    b = a.transformed(so3.matrix_from_axis_angle([0, 0, 1], 2.0), [3, 0, 0])
    s = MedialStraightFlow(a, b)
    m = s.model(0.5)
    np.testing.assert_allclose(m.hubs, 0.5 * (a.hubs + b.hubs))
    # world slerp: halfway along the great circle from each up spoke to its target
    ang = lambda x, y: np.arctan2(np.linalg.norm(np.cross(x, y), axis=1), np.sum(x * y, axis=1))  # noqa: E731
    np.testing.assert_allclose(ang(a.up_dirs, m.up_dirs), 0.5 * ang(a.up_dirs, b.up_dirs), atol=1e-12)
    np.testing.assert_allclose(ang(m.up_dirs, b.up_dirs), 0.5 * ang(a.up_dirs, b.up_dirs), atol=1e-12)
    # and it is not rigid, unlike the rotational flow
    assert abs(mesh_volume(s.boundary(0.5), boundary_mesh(a)[1]) - mesh_volume(*boundary_mesh(a))) > 1e-2


def test_boundary_is_closed_oriented_and_corresponds():
    a = ellipsoid_model(4, 8)
    pts, faces = boundary_mesh(a)
    assert len(pts) == 2 * a.n_atoms + len(a.crest_atoms)
    edges = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    keys = {tuple(e) for e in edges}
    assert len(keys) == len(edges) and all((b, c) in keys for c, b in keys)  # closed, consistently oriented
    assert mesh_volume(pts, faces) > 0
    v, f = smooth_boundary(a, 2)
    ellipsoid_volume = 4 / 3 * np.pi * np.prod([3.0, 1.6, 0.8])
    assert mesh_volume(pts, faces) < mesh_volume(v, f) * 1.2 and mesh_volume(v, f) < ellipsoid_volume
    b = bend_model(a, 0.3)
    _, fb = boundary_mesh(b)
    np.testing.assert_array_equal(fb, faces)  # same structure, same triangles


def test_radial_model_from_json_rigid_and_spine_twins():
    from rotflow.io.medial import read_medial

    a = read_medial(DATA / "srep" / "reordered_srep.srep.json")
    b = a.transformed(so3.matrix_from_axis_angle([1, 0, 0], 1.0), [0, 5, 0])
    flow = MedialFlow(a, b)
    lines = a.grid[0]
    for t in (0.3, 0.7):
        m = flow.model(t)
        sim = fit_similarity(a.hubs, m.hubs)
        np.testing.assert_allclose(sim.apply(a.hubs), m.hubs, atol=1e-9)
        l = np.arange(1, lines // 2)
        np.testing.assert_array_equal(m.hubs[a.index(l, 0)], m.hubs[a.index(lines - l, 0)])  # shared spine points
    pts, faces = boundary_mesh(a)
    assert mesh_volume(pts, faces) > 0


def test_models_that_do_not_correspond_are_refused():
    with pytest.raises(ValueError, match="grids differ"):
        MedialFlow(ellipsoid_model(3, 7), ellipsoid_model(3, 5))
