"""rotflow.medial.symmetry: the radial layout's half turns re-index a model without changing its geometry."""

from pathlib import Path

import numpy as np
import pytest

from rotflow.io.medial import read_medial
from rotflow.medial import MedialModel, bend_model, ellipsoid_model, twist_model
from rotflow.medial.frames import medial_frames
from rotflow.medial.resample import lattice_to_radial
from rotflow.medial.symmetry import HALF_TURNS, best_half_turn, half_turn, half_turn_atoms

COHORT = Path(__file__).parent / "data" / "cohorts" / "srep-twist"
#: the rotation of each half turn in the layout's own axes (x along the spine, z the sheet normal)
TURNS = {"spine": np.diag([1.0, -1.0, -1.0]), "across": np.diag([-1.0, 1.0, -1.0]), "normal": np.diag([-1.0, -1.0, 1.0])}


def _radial(curvature=0.0, twist=0.0):
    m = ellipsoid_model(3, 7)
    if twist:
        m = twist_model(m, twist)
    if curvature:
        m = bend_model(m, curvature)
    return lattice_to_radial(m)


def _same(a, b, atol=1e-12):
    for name in ("hubs", "up_dirs", "down_dirs", "up_lengths", "down_lengths", "crest_dirs", "crest_lengths", "crest_bases"):
        assert np.allclose(getattr(a, name), getattr(b, name), rtol=0, atol=atol), name
    assert np.array_equal(a.crest_atoms, b.crest_atoms)


@pytest.mark.parametrize("axis", ["spine", "across", "normal"])
def test_a_turned_symmetric_model_re_indexed_is_the_model(axis):
    # an ellipsoid's radial model is symmetric under its three half turns: turned rigidly and
    # re-indexed by the same half turn, every atom and spoke is back in place
    m = _radial()
    _same(half_turn(m.transformed(TURNS[axis]), axis), m)


@pytest.mark.parametrize("axis", ["spine", "across", "normal"])
def test_other_re_indexings_do_not_undo_the_turn(axis):
    m = _radial()
    turned = m.transformed(TURNS[axis])
    for other in set(HALF_TURNS) - {axis}:
        back = half_turn(turned, other) if other != "none" else turned
        assert not np.allclose(back.up_ends(), m.up_ends(), atol=1e-6)


@pytest.mark.parametrize("axis", HALF_TURNS)
def test_an_involution_that_keeps_the_geometry(axis):
    m = read_medial(COHORT / "control" / "top_srep_twist1.vtk")
    once = half_turn(m, axis)
    _same(half_turn(once, axis), m, atol=0)
    # the same points, relabelled: hubs, the up and down ends together, the crest ends
    key = lambda p: np.lexsort(np.round(p, 9).T)  # noqa: E731
    for got, want in ((once.hubs, m.hubs), (np.r_[once.up_ends(), once.down_ends()], np.r_[m.up_ends(), m.down_ends()]),
                      (once.crest_ends(), m.crest_ends())):
        assert np.allclose(got[key(got)], want[key(want)], rtol=0, atol=1e-12)
    source, swap = half_turn_atoms(m, axis)
    assert np.array_equal(source[source], np.arange(m.n_atoms)) and swap == (axis in ("spine", "across"))
    # the frames of a relabelled model are still right-handed rotations
    f = medial_frames(once)
    assert np.allclose(np.einsum("nji,njk->nik", f, f), np.eye(3), atol=1e-12) and np.allclose(np.linalg.det(f), 1.0)


def test_best_half_turn_finds_a_bent_model_stored_turned():
    m = _radial(curvature=0.2, twist=0.1)
    rotation = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    stored = half_turn(m, "spine").transformed(rotation, (3.0, -2.0, 1.0))
    found, axis, residuals = best_half_turn(stored, m)
    assert axis == "spine" and residuals["spine"] < 1e-12 < 0.1 < residuals["none"]
    assert np.allclose(found.transformed(rotation.T, -rotation.T @ [3.0, -2.0, 1.0]).hubs, m.hubs, atol=1e-12)
    assert best_half_turn(m, m)[1] == "none"


def test_the_turned_members_of_the_srep_twist_cohort():
    # 15 of the 65 top files are stored with the layout turned about the long axis (their up spokes
    # point to +z): re-indexed, they fit top_0 as well as the others do
    ref = read_medial(COHORT / "control" / "top_srep_twist0.vtk")
    turned, fits = [], {"spine": [], "none": []}
    for group in ("bent", "control"):
        for path in sorted(Path(COHORT, group).glob("top_*.vtk")):
            m = read_medial(path)
            _, axis, residuals = best_half_turn(m, ref)
            if axis == "spine":
                turned.append(path.name)
                assert np.mean((m.up_dirs - m.down_dirs)[:, 2]) > 0  # its up spokes point the other way
                if group == "control":  # (a bent member is farther from top_0 either way)
                    assert residuals["none"] > 1.5 * residuals["spine"]
            else:
                assert np.mean((m.up_dirs - m.down_dirs)[:, 2]) < 0
                if group == "control":
                    assert residuals["spine"] > 1.5 * residuals["none"]
            if group == "control" and path.name != "top_srep_twist0.vtk":
                fits[axis].append(residuals[axis])
    assert len(turned) == 15
    assert abs(np.median(fits["spine"]) - np.median(fits["none"])) < 0.3  # as close as the unturned members


def test_refusals():
    with pytest.raises(ValueError, match="lattice"):
        half_turn(ellipsoid_model(3, 5))
    m = _radial()
    with pytest.raises(ValueError, match="axis"):
        half_turn(m, "diagonal")
    a = np.arange(5) * 2 * np.pi / 5  # 5 lines of 2 atoms: no half turn about the normal or across
    ring = np.c_[np.cos(a), np.sin(a), 0 * a]
    hubs = np.stack([ring * [0.5, 0, 0], ring * [2, 1, 0]], axis=1).reshape(-1, 3)
    up, down = np.tile([0.0, 0, 1], (10, 1)), np.tile([0.0, 0, -1], (10, 1))
    odd = MedialModel("radial", (5, 2), hubs, up, np.ones(10), down, np.ones(10), [1, 3, 5, 7, 9], ring, np.ones(5), hubs[1::2])
    for axis in ("normal", "across"):
        with pytest.raises(ValueError, match="even"):
            half_turn(odd, axis)
    _same(half_turn(half_turn(odd)), odd, atol=0)
    with pytest.raises(ValueError, match="correspond"):
        best_half_turn(m, _radial().copy(crest_atoms=m.crest_atoms[:-1], crest_dirs=m.crest_dirs[:-1],
                                         crest_lengths=m.crest_lengths[:-1], crest_bases=m.crest_bases[:-1]))
