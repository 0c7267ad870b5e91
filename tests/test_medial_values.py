"""The medial helpers' results pinned (the examples their docstrings no longer carry, with more)."""

from __future__ import annotations

import numpy as np
import pytest

from rotflow.medial import MedialFlow, bend_model, ellipsoid_model, medial_frames
from rotflow.medial.boundary import boundary_faces, boundary_points
from rotflow.medial.flow import BoundaryFlow, lattice_edges, vector_geodesic
from rotflow.medial.frames import lattice_derivatives, medial_frames_stack
from rotflow.medial.resample import boundary_distances, lattice_to_radial, triangulation_ambiguity
from rotflow.medial.symmetry import best_half_turn, half_turn, half_turn_atoms


@pytest.fixture(scope="module")
def a():
    return ellipsoid_model(3, 5)


def test_boundary_points_and_faces(a):
    pts = boundary_points(a)
    assert pts.shape == (42, 3)  # 15 up, 15 down, 12 crest ends
    np.testing.assert_array_equal(pts[:15], a.up_ends())
    np.testing.assert_array_equal(pts[15:30], a.down_ends())
    np.testing.assert_array_equal(pts[30:], a.crest_ends())
    faces = boundary_faces(a)
    assert faces.shape == (80, 3)  # 2 x 8 cells x 2 sheets + 4 x 12 in the band
    assert faces.min() == 0 and faces.max() == 41
    assert np.array_equal(boundary_faces(bend_model(a, 0.3)), faces)  # one structure, one triangulation


def test_lattice_edges_and_vector_geodesic(a):
    e = lattice_edges(a)
    assert e.shape == (22, 2)  # 3 x 4 along u, 2 x 5 along v
    assert {tuple(x) for x in np.sort(e, axis=1).tolist()} >= {(0, 1), (0, 5), (13, 14), (9, 14)}
    axis, angle = vector_geodesic(np.array([[1.0, 0, 0]]), np.array([[0.0, 1, 0]]))
    np.testing.assert_allclose(axis, [[0.0, 0.0, 1.0]], atol=1e-15)
    np.testing.assert_allclose(angle, [np.pi / 2], rtol=1e-15)
    axis, angle = vector_geodesic(np.array([[1.0, 0, 0], [0, 0, 1.0]]), np.array([[-1.0, 0, 0], [0, 0, 1.0]]))
    np.testing.assert_allclose(angle, [np.pi, 0.0], atol=1e-15)
    np.testing.assert_allclose(np.linalg.norm(axis, axis=1), 1.0)
    assert abs(axis[0, 0]) < 1e-15 and abs(axis[1, 2]) < 1e-15  # perpendicular to u0


def test_the_boundary_flow(a):
    flow = MedialFlow(a, bend_model(a, 0.4))
    boundary = BoundaryFlow(flow)
    assert boundary.positions(0.5).shape == (42, 3) and boundary.frames(0.5).shape == (42, 3, 3)
    assert boundary.positions([0.0, 1.0]).shape == (2, 42, 3) and boundary.frames([0.0, 1.0]).shape == (2, 42, 3, 3)
    np.testing.assert_allclose(boundary.positions(1.0), boundary_points(flow.model1), atol=1e-12)
    np.testing.assert_allclose(boundary.positions(0.5), flow.boundary(0.5), atol=1e-15)
    np.testing.assert_allclose(boundary.frames(0.0)[:15], medial_frames(a), atol=1e-12)
    np.testing.assert_allclose(boundary.frames(0.0)[30:], medial_frames(a)[a.crest_atoms], atol=1e-12)


def test_lattice_derivatives_and_stacked_frames(a):
    dxdu, dxdv = lattice_derivatives(a)
    assert dxdu.shape == dxdv.shape == (15, 3)
    np.testing.assert_allclose(dxdu[7], [1.3919, 0.0, 0.0], atol=1e-4)  # the centre: u along x, v along y
    np.testing.assert_allclose(dxdv[7], [0.0, 1.1988, 0.0], atol=1e-4)
    np.testing.assert_allclose(dxdu[5], a.hubs[6] - a.hubs[5], atol=1e-15)  # one-sided at the ends
    np.testing.assert_allclose(dxdv[2], a.hubs[7] - a.hubs[2], atol=1e-15)
    np.testing.assert_allclose(dxdu[7], (a.hubs[8] - a.hubs[6]) / 2, atol=1e-15)
    b = bend_model(a, 0.4)
    f = medial_frames_stack(a, *(np.stack([getattr(m, k) for m in (a, b)]) for k in ("hubs", "up_dirs", "down_dirs", "up_lengths", "down_lengths")))
    assert np.array_equal(f[0], medial_frames(a)) and np.array_equal(f[1], medial_frames(b))


def test_lattice_to_radial_keeps_the_crest(a):
    radial = lattice_to_radial(a)
    assert (radial.layout, radial.grid, radial.meta["resampled_from"]) == ("radial", (12, 3), "3 x 5 lattice")
    assert np.isin(radial.crest_ends(), a.crest_ends()).all(axis=1).all()
    assert lattice_to_radial(radial) is radial
    assert lattice_to_radial(a, steps=4).grid == (12, 5)
    d = boundary_distances(a, radial)
    assert d["hausdorff_rel"] < 0.05
    same = boundary_distances(a, a)
    assert same["hausdorff_rel"] < 1e-12
    assert triangulation_ambiguity(a) > 0
    assert np.isclose(triangulation_ambiguity(a.transformed(np.eye(3), scale=2.0)), 2.0 * triangulation_ambiguity(a), rtol=1e-12)
    up = a.up_ends().reshape(3, 5, 3)
    quads = np.linalg.norm(up[:-1, :-1] + up[1:, 1:] - up[:-1, 1:] - up[1:, :-1], axis=-1) / 4
    assert triangulation_ambiguity(a) >= quads.max() - 1e-15


def test_half_turns_reindex_the_radial_layout():
    m = lattice_to_radial(ellipsoid_model(3, 7))  # 16 lines of 3 atoms
    source, swap = half_turn_atoms(m, "spine")
    assert source[:9].tolist() == [0, 1, 2, 45, 46, 47, 42, 43, 44] and swap is True  # line l <- line 16 - l
    source, swap = half_turn_atoms(m, "normal")
    assert source[:3].tolist() == [24, 25, 26] and swap is False  # line l <- line l + 8
    turned = m.transformed(np.diag([1.0, -1.0, -1.0]))
    back = half_turn(turned, "spine")
    np.testing.assert_allclose(back.hubs, m.hubs, atol=1e-12)
    np.testing.assert_allclose(back.up_ends(), m.up_ends(), atol=1e-12)
    assert np.array_equal(half_turn(half_turn(m, "across"), "across").hubs, m.hubs)  # twice: the model itself
    bent = lattice_to_radial(bend_model(ellipsoid_model(3, 7), 0.2))  # not symmetric about its spine
    stored = half_turn(bent, "spine").transformed(np.eye(3), (5.0, 0.0, 0.0))  # labels turned, then moved
    found, axis, residuals = best_half_turn(stored, bent)
    assert axis == "spine" and residuals["spine"] < 1e-9 and residuals["none"] > 0.1
    np.testing.assert_allclose(found.hubs - [5.0, 0.0, 0.0], bent.hubs, atol=1e-9)
