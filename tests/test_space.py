"""The coordinate rule (:mod:`rotflow.io.space`): models tagged by their files are read in their own space.

A real caudate pair (tests/data/caudate) is moved so that it lies 12 mm right of and 8 mm in front
of the world's origin, in an image centred on the origin: the structure's mirror image (x and y
negated, what reading LPS coordinates as RAS gives) lies inside the field of view too, so the
field-of-view check cannot catch a tag that is ignored; only the Dice of the warped label against
the target's label can.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from rotflow.cli.main import main
from rotflow.io import Shape, read_shape, write_shape

# the module's fixture is costly: its tests stay on one xdist worker (--dist loadgroup), which runs it once
pytestmark = pytest.mark.xdist_group(__name__)

nib = pytest.importorskip("nibabel")
pytest.importorskip("pyvista")

DATA = Path(__file__).parent / "data"
FLIP = np.array([-1.0, -1.0, 1.0])  # RAS <-> LPS
SHAPE = (44, 46, 26)
VOXEL = 1.5
CENTRE = np.array([12.0, 8.0, 0.0])  # RAS, off the mid-planes x = 0 and y = 0, mirror inside the image


def image_affine():
    """LAS storage (x flipped, as many scans), the world's origin at the image's centre."""
    a = np.diag([-VOXEL, VOXEL, VOXEL, 1.0])
    a[:3, 3] = (np.array(SHAPE) - 1) / 2 * VOXEL * [1.0, -1.0, -1.0]
    return a


def slicer_vtk(path, points, faces, space):
    """A legacy ASCII .vtk as 3D Slicer writes it: ``3D Slicer output. SPACE=...`` (no tag for None)."""
    head = "3D Slicer output." + (f" SPACE={space}" if space else "")
    lines = ["# vtk DataFile Version 4.2", head, "ASCII", "DATASET POLYDATA", f"POINTS {len(points)} double"]
    lines += [" ".join(repr(float(c)) for c in p) for p in points]
    lines.append(f"POLYGONS {len(faces)} {4 * len(faces)}")
    lines += ["3 " + " ".join(str(int(i)) for i in f) for f in faces]
    path.write_text("\n".join(lines) + "\n")


def dice(a, b):
    a, b = np.asarray(a) != 0, np.asarray(b) != 0
    return 2.0 * np.count_nonzero(a & b) / (np.count_nonzero(a) + np.count_nonzero(b))


def warp(d, a, b, out, *extra):
    code = main(["warp", str(d / "labels.nii.gz"), str(d / a), str(d / b), "-o", str(d / out), "--labels", "--times", "1",
                 "-q", *extra])
    return code, (np.asarray(nib.load(d / out).dataobj) if code == 0 else None)


@pytest.fixture(scope="module")
def caudates(tmp_path_factory):
    """labels.nii.gz (caudate A voxelised, RAS image), B's label, A and B in RAS (untagged) and in LPS
    (coordinates negated in x and y, Slicer's SPACE=LPS header), and the Dice of the RAS warp."""
    from rotflow.warp.voxelise import voxelise

    d = tmp_path_factory.mktemp("space")
    a, b = read_shape(DATA / "caudate" / "caudate_a.vtk"), read_shape(DATA / "caudate" / "caudate_b.vtk")
    shift = CENTRE - a.points.mean(axis=0)
    pa, pb, faces = a.points + shift, b.points + shift + [0.0, 3.0, 2.0], a.faces
    affine = image_affine()
    lab_a, lab_b = voxelise(pa, faces, affine, SHAPE), voxelise(pb, faces, affine, SHAPE)
    nib.save(nib.Nifti1Image(lab_a, affine), d / "labels.nii.gz")
    for name, p in (("a", pa), ("b", pb)):
        slicer_vtk(d / f"{name}_ras.vtk", p, faces, None)
        slicer_vtk(d / f"{name}_lps.vtk", p * FLIP, faces, "LPS")
        slicer_vtk(d / f"{name}_lps_bare.vtk", p * FLIP, faces, None)  # LPS coordinates, the tag lost
        slicer_vtk(d / f"{name}_ras_tagged.vtk", p, faces, "RAS")
    code, out = warp(d, "a_ras.vtk", "b_ras.vtk", "ras.nii.gz")
    assert code == 0
    return {"dir": d, "target": lab_b, "ras": out, "dice": dice(out, lab_b), "before": dice(lab_a, lab_b),
            "a": pa, "b": pb, "faces": faces}


def test_an_lps_tagged_pair_warps_its_label_as_the_ras_pair_does(caudates):
    """The tag is honoured without --space: the same Dice as in RAS; the same coordinates without the tag
    pass the field-of-view check (the mirror lies in the image) and warp the wrong place."""
    c, d = caudates, caudates["dir"]
    assert c["dice"] > 0.9 and c["before"] < 0.5  # the warp moves the label onto the target's
    assert read_shape(d / "a_lps.vtk").meta["space"] == "LPS"
    code, out = warp(d, "a_lps.vtk", "b_lps.vtk", "lps.nii.gz")
    assert code == 0
    assert abs(dice(out, c["target"]) - c["dice"]) < 0.01
    assert np.count_nonzero(out != c["ras"]) <= 0.02 * np.count_nonzero(c["ras"])
    code, bare = warp(d, "a_lps_bare.vtk", "b_lps_bare.vtk", "bare.nii.gz")  # what ignoring the tag gives
    assert code == 0 and dice(bare, c["target"]) < c["dice"] - 0.3


def test_tags_that_disagree_convert_the_target_with_a_note(caudates, capsys):
    c, d = caudates, caudates["dir"]
    code, out = warp(d, "a_lps.vtk", "b_ras_tagged.vtk", "mixed.nii.gz")
    assert code == 0
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"rotflow: note: {d / 'b_ras_tagged.vtk'}: tagged SPACE=RAS, {d / 'a_lps.vtk'} SPACE=LPS: converted to LPS "
                   "(x and y negated)"]
    assert abs(dice(out, c["target"]) - c["dice"]) < 0.01


def test_a_tag_on_one_input_only_sets_the_space_of_both(caudates, capsys):
    """Source tagged, target's tag lost (and the other way round): both read in LPS, each with a note."""
    c, d = caudates, caudates["dir"]
    for a, b, bare in (("a_lps.vtk", "b_lps_bare.vtk", "b_lps_bare.vtk"), ("a_lps_bare.vtk", "b_lps.vtk", "a_lps_bare.vtk")):
        code, out = warp(d, a, b, f"one-{a}.nii.gz")
        assert code == 0
        err = capsys.readouterr().err
        assert f"{d / bare}: no coordinate tag; taken to be in LPS" in err
        assert abs(dice(out, c["target"]) - c["dice"]) < 0.01


def test_an_explicit_space_against_a_tag_is_refused_in_one_line(caudates, capsys):
    """Legacy header and .vtp field data alike; an explicit space that agrees runs."""
    import pyvista as pv

    c, d = caudates, caudates["dir"]
    assert warp(d, "a_lps.vtk", "b_lps.vtk", "no.nii.gz", "--space", "ras")[0] == 2
    err = capsys.readouterr().err
    assert err == (f"rotflow: error: {d / 'a_lps.vtk'}: is tagged SPACE=LPS (its file's coordinate tag) but --space ras was "
                   "given; give --space lps, or leave --space out\n")
    mesh = pv.PolyData(c["b"] * FLIP, np.hstack([np.full((len(c["faces"]), 1), 3), c["faces"]]).ravel())
    mesh.field_data["SPACE"] = np.array(["LPS"])
    mesh.save(d / "b_lps.vtp")
    assert warp(d, "a_ras.vtk", "b_lps.vtp", "no.nii.gz", "--space", "ras")[0] == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "b_lps.vtp: is tagged SPACE=LPS" in err
    assert not (d / "no.nii.gz").exists() and not (d / "no-slices.png").exists() and not (d / "no.html").exists()
    code, out = warp(d, "a_lps_bare.vtk", "b_lps.vtk", "agree.nii.gz", "--space", "lps")
    assert code == 0 and abs(dice(out, c["target"]) - c["dice"]) < 0.01
    assert "note" not in capsys.readouterr().err  # the explicit space says where the untagged one is


def test_an_srep_json_in_lps_beside_a_ras_image(tmp_path, capsys):
    """A .srep.json names the system of every vector: written in LPS, it warps a RAS image where its
    boundary lies (Dice against the target's boundary); --space ras against it is refused."""
    from scipy.spatial import Delaunay
    from scipy.spatial.transform import Rotation

    from rotflow.io.medial import read_medial
    from rotflow.io.srep_json import write_srep_json
    from rotflow.medial.boundary import boundary_points

    m = read_medial(DATA / "srep" / "reordered_srep.srep.json")
    assert m.meta["coordinate_system"] == "LPS"
    a = m.transformed(np.eye(3), CENTRE - 2.0 * boundary_points(m).mean(axis=0), scale=2.0)
    r = Rotation.from_rotvec([0.0, 0.0, 0.25]).as_matrix()
    b = a.transformed(r, CENTRE - r @ CENTRE + [0.0, 3.0, 1.0])
    write_srep_json(tmp_path / "a.srep.json", a, system="LPS")
    write_srep_json(tmp_path / "b.srep.json", b, system="LPS")
    first = json.loads((tmp_path / "a.srep.json").read_text())["EllipticalSRep"]["Skeleton"][0][0]["UpSpoke"]["SkeletalPoint"]
    assert first["CoordinateSystem"] == "LPS" and first["Value"][0] < 0  # right of the origin, LPS: negative x
    affine = image_affine()
    idx = np.stack(np.meshgrid(*[np.arange(n) for n in SHAPE], indexing="ij"), axis=-1).reshape(-1, 3)
    x = idx @ affine[:3, :3].T + affine[:3, 3]
    inside = lambda model: (Delaunay(boundary_points(model)).find_simplex(x) >= 0).reshape(SHAPE).astype(np.uint8)  # noqa: E731
    lab_a, lab_b = inside(a), inside(b)
    nib.save(nib.Nifti1Image(lab_a, affine), tmp_path / "labels.nii.gz")
    code, out = warp(tmp_path, "a.srep.json", "b.srep.json", "out.nii.gz")
    assert code == 0
    assert dice(out, lab_b) > 0.9 and dice(lab_a, lab_b) < 0.8
    assert warp(tmp_path, "a.srep.json", "b.srep.json", "no.nii.gz", "--space", "ras")[0] == 2
    err = capsys.readouterr().err
    assert err.endswith(f"rotflow: error: {tmp_path / 'a.srep.json'}: is written in LPS (its CoordinateSystem) but --space "
                        "ras was given; give --space lps, or leave --space out\n")
    assert warp(tmp_path, "a.srep.json", "b.srep.json", "lps.nii.gz", "--space", "lps")[0] == 0


def test_pair_and_cohort_outputs_are_in_the_users_space(tmp_path, capsys):
    """interpolate: an LPS source and a RAS target give LPS shapes (tagged), the source itself at t = 0;
    mean: members tagged LPS and RAS (one shape) give that shape in LPS."""
    a, b = read_shape(DATA / "bent" / "g01_bent00.vtk"), read_shape(DATA / "bent" / "g01_bent03.vtk")
    slicer_vtk(tmp_path / "a.vtk", a.points * FLIP, a.faces, "LPS")
    slicer_vtk(tmp_path / "b.vtk", b.points, b.faces, "RAS")
    assert main(["interpolate", str(tmp_path / "a.vtk"), str(tmp_path / "b.vtk"), "-o", str(tmp_path / "out"), "--format",
                 ".vtk", "--times", "0,1", "--align", "none", "-q"]) == 0
    assert "b.vtk: tagged SPACE=RAS" in capsys.readouterr().err
    s0, s1 = read_shape(tmp_path / "out" / "a_000.vtk"), read_shape(tmp_path / "out" / "a_001.vtk")
    assert s0.meta["space"] == s1.meta["space"] == "LPS"
    assert np.abs(s0.points - a.points * FLIP).max() < 1e-9 and np.abs(s1.points - b.points * FLIP).max() < 1e-6
    write_shape(tmp_path / "a_ras.vtp", Shape(a.points, a.faces, meta={"space": "RAS"}))
    assert main(["mean", str(tmp_path / "a.vtk"), str(tmp_path / "a_ras.vtp"), "-o", str(tmp_path / "mean.vtk"), "-q"]) == 0
    mean = read_shape(tmp_path / "mean.vtk")
    assert mean.meta["space"] == "LPS" and np.abs(mean.points - a.points * FLIP).max() < 1e-6


def test_a_wrong_tag_is_named_when_the_shapes_fall_outside_the_image(caudates, capsys):
    """RAS coordinates tagged SPACE=LPS, in an image that holds them but not their mirror: refused, and
    the message blames the tag (--space lps would itself be refused), not a missing option."""
    c, d = caudates, caudates["dir"]
    affine = np.diag([VOXEL, VOXEL, VOXEL, 1.0])
    affine[:3, 3] = c["a"].min(axis=0) - 6.0
    nib.save(nib.Nifti1Image(np.zeros((24, 40, 30), np.uint8), affine), d / "corner.nii.gz")
    slicer_vtk(d / "a_wrong.vtk", c["a"], c["faces"], "LPS")
    slicer_vtk(d / "b_wrong.vtk", c["b"], c["faces"], "LPS")
    assert main(["warp", str(d / "corner.nii.gz"), str(d / "a_wrong.vtk"), str(d / "b_wrong.vtk"), "-o", str(d / "w.nii.gz"),
                 "--labels", "-q"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "a_wrong.vtk: 0% of its vertices lie inside" in err
    assert "tagged SPACE=LPS; if they hold RAS coordinates, their tag is wrong" in err and not (d / "w.nii.gz").exists()


def test_conversion_turns_positions_frames_normals_and_spokes_and_keeps_lengths():
    """RAS <-> LPS is a rotation: frames stay right-handed, normals and spokes turn, lengths are kept,
    scalars stay; the input is not changed."""
    from scipy.spatial.transform import Rotation

    from rotflow.io.space import converted
    from rotflow.medial import ellipsoid_model

    rng = np.random.default_rng(3)
    p, r = rng.normal(size=(6, 3)), Rotation.random(6, random_state=4).as_matrix()
    s = Shape(p, point_data={"frames": r.reshape(6, 9), "Normals": r[:, :, 0].copy(), "thickness": np.arange(6.0)},
              meta={"space": "LPS"})
    c = converted(s, "RAS")
    assert c.meta["space"] == "RAS" and s.meta["space"] == "LPS" and np.array_equal(s.points, p)
    assert np.array_equal(c.points, p * FLIP) and np.array_equal(c.frames(), FLIP[:, None] * r)
    assert np.allclose(np.linalg.det(c.frames()), 1.0) and np.array_equal(c.point_data["Normals"], r[:, :, 0] * FLIP)
    assert np.array_equal(c.point_data["thickness"], np.arange(6.0))
    m = ellipsoid_model(3, 5)
    m.meta.update(format="srep.json", coordinate_system="LPS")
    lps = converted(m, "LPS")  # held in RAS (a .srep.json's reader converts), wanted in LPS
    assert lps.same_structure(m) is None and lps.meta["space"] == "LPS"
    assert np.array_equal(lps.hubs, m.hubs * FLIP) and np.array_equal(lps.up_ends(), m.up_ends() * FLIP)
    assert np.array_equal(lps.crest_ends(), m.crest_ends() * FLIP) and np.array_equal(lps.up_lengths, m.up_lengths)


def test_a_batch_row_follows_the_rule(tmp_path, capsys):
    """A manifest row with an LPS source and a RAS target is interpolated in LPS, as interpolate does."""
    import csv

    a, b = read_shape(DATA / "bent" / "g01_bent00.vtk"), read_shape(DATA / "bent" / "g01_bent05.vtk")
    slicer_vtk(tmp_path / "a.vtk", a.points * FLIP, a.faces, "LPS")
    slicer_vtk(tmp_path / "b.vtk", b.points, b.faces, "RAS")
    with open(tmp_path / "pairs.csv", "w", newline="") as fh:
        csv.writer(fh).writerows([("source", "target", "output", "options"),
                                  (str(tmp_path / "a.vtk"), str(tmp_path / "b.vtk"), "out/ab.npz", "--steps 3 --align none")])
    assert main(["batch", str(tmp_path / "pairs.csv"), "--workers", "1"]) == 0
    with np.load(tmp_path / "out" / "ab.npz") as z:
        positions = z["positions"]
    assert np.abs(positions[0] - a.points * FLIP).max() < 1e-9 and np.abs(positions[-1] - b.points * FLIP).max() < 1e-6
