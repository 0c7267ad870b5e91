"""Lattice medial models written as Slicer's .srep.json (resampled onto the EllipticalSRep layout)."""

import json
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rotflow.io.medial import read_medial, save_medial, write_medial
from rotflow.io.shape import ShapeFileError
from rotflow.io.srep_json import read_srep_json, slicer_type_errors, write_srep_json
from rotflow.medial import MedialFlow, bend_model, ellipsoid_model, twist_model
from rotflow.medial.resample import boundary_distances, lattice_to_radial, triangulation_ambiguity

DATA = Path(__file__).parent / "data"
SREP = DATA / "srep"


def _lattices():
    out = []
    for folder in (SREP,):  # the shared data's lattices are byte-identical copies of these
        for path in sorted(list(folder.rglob("*.xml")) + list(folder.rglob("*.m3d"))):
            if path.parent.name == "corrupt-merge-markers" and path.suffix == ".xml":
                continue  # refused by the reader (merge-conflict markers)
            out.append(path)
    return out


LATTICES = _lattices()


def test_every_lattice_sample_is_found():
    names = {f"{p.parent.name}/{p.name}" for p in LATTICES}
    assert {"ellipsoid-5x5/header.xml", "hippocampus-5x5/header.xml", "hippo-3x8/header.xml", "ellipsoid-refined/header.xml",
            "ellipsoid-refined/refined_header.xml", "ellipsoid-refined/ellipsoid.m3d", "corrupt-merge-markers/before.m3d"} <= names


def _check_layout(lattice, radial):
    rows, cols = lattice.grid
    lines, npts = radial.grid
    h = lattice.hubs.reshape(rows, cols, 3)
    along_rows = np.linalg.norm(np.diff(h, axis=1), axis=2).sum(axis=1).mean()
    along_cols = np.linalg.norm(np.diff(h, axis=0), axis=2).sum(axis=0).mean()
    across = rows if along_rows >= along_cols else cols  # the spine follows the axis the hubs reach further along
    assert radial.layout == "radial" and npts == 3
    assert lines == 2 * rows + 2 * cols - 4 + (2 if across % 2 == 0 else 0)
    h = radial.hubs.reshape(lines, npts, 3)
    for l in range(1, lines // 2):  # lines l and L - l share their spine point
        np.testing.assert_array_equal(h[l, 0], h[lines - l, 0])
    # the crest: the lattice's perimeter atoms with their own crest spokes, bit for bit
    pos = {int(a): k for k, a in enumerate(lattice.crest_atoms)}
    matched = set()
    for k, atom in enumerate(radial.crest_atoms):
        same = np.flatnonzero((lattice.hubs == radial.hubs[atom]).all(axis=1))
        if len(same) == 0:  # a pole between two atoms (an even count across the spine)
            assert across % 2 == 0
            continue
        a = int(same[0])
        matched.add(a)
        j = pos[a]
        np.testing.assert_array_equal(radial.crest_dirs[k], lattice.crest_dirs[j])
        np.testing.assert_array_equal(radial.crest_lengths[k], lattice.crest_lengths[j])
        np.testing.assert_allclose(radial.crest_bases[k], lattice.crest_bases[j], rtol=0, atol=1e-12)
        for side in ("up", "down"):
            np.testing.assert_array_equal(getattr(radial, f"{side}_dirs")[atom], getattr(lattice, f"{side}_dirs")[a])
            np.testing.assert_array_equal(getattr(radial, f"{side}_lengths")[atom], getattr(lattice, f"{side}_lengths")[a])
    assert matched == set(int(a) for a in lattice.edge_atoms())
    # lines counter-clockwise seen from the up side
    ring = radial.crest_ends()
    normal = np.cross(ring - ring.mean(0), np.roll(ring, -1, axis=0) - ring.mean(0)).sum(0)
    assert normal @ lattice.up_dirs.sum(0) > 0


@pytest.mark.parametrize("path", LATTICES, ids=lambda p: f"{p.parents[1].name}/{p.parent.name}/{p.name}")
def test_every_lattice_sample_converts(path, tmp_path):
    lattice = read_medial(path)
    assert lattice.layout == "lattice"
    radial = lattice_to_radial(lattice)
    _check_layout(lattice, radial)
    # the implied boundary moves by under 3 % of the model's size (docs/medial.md has the table)
    d = boundary_distances(lattice, radial)
    assert d["hausdorff_rel"] < 0.03, d
    assert d["mean_ab"] < 0.003 * d["size"] and d["mean_ba"] < 0.003 * d["size"]
    # written as .srep.json: Slicer's typing rules hold, and rotflow reads back the resampled model
    out = tmp_path / "m.srep.json"
    write_medial(out, lattice)
    text = out.read_text()
    assert slicer_type_errors(text) == []
    doc = json.loads(text)["EllipticalSRep"]
    assert (doc["CrestPoints"], doc["Steps"]) == (radial.grid[0], 2)
    assert {v["CoordinateSystem"] for v in (doc["Skeleton"][0][0]["UpSpoke"]["SkeletalPoint"],)} == {"LPS"}
    np.testing.assert_allclose(doc["Skeleton"][0][0]["UpSpoke"]["SkeletalPoint"]["Value"], radial.hubs[0] * [-1, -1, 1], rtol=0, atol=0)
    back = read_srep_json(out)
    for name in ("hubs", "up_dirs", "down_dirs", "up_lengths", "down_lengths", "crest_dirs", "crest_lengths", "crest_bases"):
        np.testing.assert_allclose(getattr(back, name), getattr(radial, name), rtol=1e-12, atol=1e-12, err_msg=name)
    np.testing.assert_array_equal(back.crest_atoms, radial.crest_atoms)


@pytest.mark.parametrize("grid", [(3, 5), (4, 6), (6, 4), (2, 2), (5, 5), (2, 7)])
def test_synthetic_lattices(grid):
    lattice = twist_model(bend_model(ellipsoid_model(*grid, radii=(3.0, 1.6, 0.8)), 0.3), 0.4)
    radial = lattice_to_radial(lattice, 2)
    _check_layout(lattice, radial)
    # the spine follows the ellipsoid's long axis (x), whichever lattice axis has more atoms
    spine = radial.hubs.reshape(radial.grid[0], 3, 3)[: radial.grid[0] // 2 + 1, 0]
    extent = np.ptp(spine, axis=0)
    assert extent[0] == extent.max()
    # within the lattice's own triangulation ambiguity, plus 5 % of its size
    d = boundary_distances(lattice, radial)
    assert d["hausdorff"] < triangulation_ambiguity(lattice) + 0.05 * d["size"], d
    d4 = boundary_distances(lattice, lattice_to_radial(lattice, 4))  # more steps: as close (not always closer)
    assert d4["hausdorff"] < triangulation_ambiguity(lattice) + 0.05 * d4["size"], d4


def test_interior_points_lie_on_the_lattice_sheet():
    # a flat lattice (hubs in z = 0) stays flat, and interior hubs stay inside the lattice's hull
    lattice = ellipsoid_model(5, 7)
    radial = lattice_to_radial(lattice, 3)
    assert np.abs(radial.hubs[:, 2]).max() == 0.0
    lo, hi = lattice.hubs.min(0), lattice.hubs.max(0)
    assert (radial.hubs >= lo - 1e-12).all() and (radial.hubs <= hi + 1e-12).all()
    # lengths geometric inside a cell: between the smallest and largest of the lattice
    assert radial.up_lengths.min() >= lattice.up_lengths.min() - 1e-12
    assert radial.up_lengths.max() <= lattice.up_lengths.max() + 1e-12


@settings(max_examples=25, deadline=None)
@given(st.floats(-np.pi, np.pi), st.floats(-1, 1), st.floats(-1, 1), st.floats(0.2, 5.0), st.sampled_from([(3, 5), (4, 4), (5, 3)]))
def test_resampling_commutes_with_rigid_motions_and_scale(angle, ay, az, scale, grid):
    from rotflow.so3 import rotate_about_axis

    axis = np.array([1.0, ay, az]) / np.linalg.norm([1.0, ay, az])
    rot = np.stack([rotate_about_axis(axis[None], np.array([angle]), e[None])[0] for e in np.eye(3)], axis=1)
    lattice = bend_model(ellipsoid_model(*grid), 0.3)
    moved = lattice.transformed(rot, (1.0, -2.0, 0.5), scale)
    a = lattice_to_radial(lattice).transformed(rot, (1.0, -2.0, 0.5), scale)
    b = lattice_to_radial(moved)
    for name in ("hubs", "up_dirs", "crest_dirs", "crest_bases"):
        np.testing.assert_allclose(getattr(a, name), getattr(b, name), rtol=0, atol=1e-9 * max(1.0, scale * 5), err_msg=name)
    np.testing.assert_allclose(a.up_lengths, b.up_lengths, rtol=1e-12)


def test_radial_models_and_bad_lattices():
    radial = read_medial(SREP / "reordered_srep.srep.json")
    assert lattice_to_radial(radial) is radial
    with pytest.raises(ValueError, match="no cells"):
        lattice_to_radial(ellipsoid_model(3, 5).copy(grid=(1, 15)))
    with pytest.raises(ValueError, match="steps"):
        lattice_to_radial(ellipsoid_model(3, 5), 0)
    m = ellipsoid_model(3, 5)
    with pytest.raises(ValueError, match="edge atom"):
        lattice_to_radial(m.copy(crest_atoms=m.crest_atoms[1:], crest_dirs=m.crest_dirs[1:], crest_lengths=m.crest_lengths[1:],
                                 crest_bases=m.crest_bases[1:]))


def test_ras_output_and_steps(tmp_path):
    lattice = read_medial(SREP / "hippo-3x8" / "header.xml")
    write_srep_json(tmp_path / "h.srep.json", lattice, system="RAS", steps=4)
    text = (tmp_path / "h.srep.json").read_text()
    assert slicer_type_errors(text) == [] and '"LPS"' not in text
    back = read_srep_json(tmp_path / "h.srep.json")
    assert back.grid == (18, 5)
    np.testing.assert_allclose(back.hubs, lattice_to_radial(lattice, 4).hubs, rtol=0, atol=1e-15)
    with pytest.raises(ShapeFileError, match="coordinate system"):
        write_srep_json(tmp_path / "x.srep.json", lattice, system="XYZ")


def test_series_of_a_lattice_pair_as_srep_json(tmp_path, capsys):
    from rotflow.cli.main import main

    ell, hip = SREP / "ellipsoid-5x5" / "header.xml", SREP / "hippocampus-5x5" / "header.xml"
    code = main(["interpolate", str(ell), str(hip), "-o", str(tmp_path / "series"), "--format", ".srep.json", "--steps", "3", "-q"])
    assert code == 0, capsys.readouterr().err
    flow = MedialFlow(read_medial(ell), read_medial(hip))
    files = sorted((tmp_path / "series").glob("*.srep.json"))
    assert [f.name for f in files] == ["header_000.srep.json", "header_001.srep.json", "header_002.srep.json"]
    for f, t in zip(files, (0.0, 0.5, 1.0)):
        assert slicer_type_errors(f.read_text()) == []
        back = read_medial(f)
        expected = lattice_to_radial(flow.model(t))  # the lattices interpolated, each step converted
        np.testing.assert_allclose(back.hubs, expected.hubs, rtol=0, atol=1e-12)
        np.testing.assert_allclose(back.crest_ends(), expected.crest_ends(), rtol=0, atol=1e-12)


def test_save_medial_names_final_paths(tmp_path):
    lattice = read_medial(SREP / "ellipsoid-5x5" / "header.xml")
    written = save_medial(tmp_path / "e.xml", lattice)
    assert [p.name for p in written] == ["e-up.vtp", "e-down.vtp", "e-crest.vtp", "e.xml"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["e-crest.vtp", "e-down.vtp", "e-up.vtp", "e.xml"]
    back = read_medial(tmp_path / "e.xml")  # the header names the final spoke files
    np.testing.assert_array_equal(back.hubs, lattice.hubs)
    save_medial(tmp_path / "e.srep.json", lattice)  # the format from the final name, not a temporary's
    assert read_medial(tmp_path / "e.srep.json").layout == "radial"
    # refusals name the user's file, never a temporary one; nothing is left behind
    radial = read_medial(SREP / "reordered_srep.srep.json")
    for name, match in (("r.m3d", "holds a lattice"), ("r.xml", None), ("l.vtk", "radial layout")):
        model = lattice if name == "l.vtk" else radial
        try:
            save_medial(tmp_path / name, model)
        except ShapeFileError as exc:
            assert str(exc).startswith(str(tmp_path / name)) and "partial" not in str(exc) and "rotflow-medial" not in str(exc)
            assert match is None or match in str(exc)
        else:
            assert match is None  # a radial model as a legacy header is allowed
    leftovers = [p.name for p in tmp_path.iterdir() if p.name.startswith(".")]
    assert leftovers == []


def test_a_merge_marker_is_refused_naming_its_line(tmp_path):
    path = tmp_path / "model.srep.json"
    path.write_text('{\n  "EllipticalSRep": {\n<<<<<<< HEAD\n  }\n}\n')
    with pytest.raises(ShapeFileError, match=r"line 3: unresolved merge-conflict marker '<<<<<<<'"):
        read_medial(path)


def test_a_ras_srep_json_is_written_back_in_ras(tmp_path):
    """The coordinate system a file's vectors are stored in is kept: a RAS file read and written stays RAS."""
    write_medial(tmp_path / "e.srep.json", ellipsoid_model(3, 5))
    text = (tmp_path / "e.srep.json").read_text()
    (tmp_path / "r.srep.json").write_text(text.replace('"LPS"', '"RAS"'))
    model = read_medial(tmp_path / "r.srep.json")
    assert model.meta["coordinate_system"] == "RAS"
    write_medial(tmp_path / "back.srep.json", model)
    back = (tmp_path / "back.srep.json").read_text()
    assert back.count('"RAS"') == text.count('"LPS"') > 0 and '"LPS"' not in back
