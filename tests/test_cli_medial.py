"""rotflow interpolate on s-rep files: the 5 x 5 ellipsoid / hippocampus pair end to end."""

import json

import numpy as np

from rotflow.cli.main import main
from rotflow.io import read_shape
from rotflow.io.medial import read_medial
from rotflow.medial import MedialFlow
from conftest import DATA

ELL = str(DATA / "srep" / "ellipsoid-5x5" / "header.xml")
HIP = str(DATA / "srep" / "hippocampus-5x5" / "header.xml")


def run(argv, capsys):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def test_pair_end_to_end_folder_of_models_and_boundaries(tmp_path, capsys):
    out = tmp_path / "series"
    code, _, err = run(["interpolate", ELL, HIP, "-o", out, "--steps", "5", "-q"], capsys)
    assert code == 0, err
    a, b = read_medial(ELL), read_medial(HIP)
    flow = MedialFlow(a, b)
    first, mid, last = (read_medial(out / f"header_{k:03d}.xml") for k in (0, 2, 4))
    np.testing.assert_array_equal(first.hubs, a.hubs)
    np.testing.assert_array_equal(last.up_lengths, b.up_lengths)
    np.testing.assert_allclose(mid.hubs, flow.model(0.5).hubs, atol=1e-12)
    boundary = read_shape(out / "header_002_boundary.vtp")
    np.testing.assert_allclose(boundary.points, flow.boundary(0.5), atol=1e-12)
    # in another medial format
    code, _, err = run(["interpolate", ELL, HIP, "-o", tmp_path / "m3d", "--format", ".m3d", "--steps", "3", "-q"], capsys)
    assert code == 0, err
    np.testing.assert_allclose(read_medial(tmp_path / "m3d" / "header_001.m3d").hubs, flow.model(0.5).hubs, atol=1e-12)


def test_pair_pictures_viewer_and_compare(tmp_path, capsys):
    for suffix in (".png", ".gif", ".html", ".npz", ".pvd"):
        code, _, err = run(["interpolate", ELL, HIP, "-o", tmp_path / f"o{suffix}", "--steps", "4", "--method", "both", "-q"], capsys)
        assert code == 0, (suffix, err)
        assert (tmp_path / f"o{suffix}").stat().st_size > (300 if suffix == ".pvd" else 1000)
    assert len(list((tmp_path / "o").glob("o_[0-9]*.vtp"))) == 4  # the .pvd's boundary meshes
    assert len(list((tmp_path / "o").glob("o_spokes_*.vtp"))) == 4  # and its spokes
    code, out, _ = run(["compare", ELL, HIP, "--json"], capsys)
    rows = json.loads(out)["metrics"]
    assert set(rows) == {"rotational", "straight"}


def test_medial_bad_input(tmp_path, capsys):
    corrupt = DATA / "srep" / "corrupt-merge-markers" / "header.xml"
    code, _, err = run(["interpolate", ELL, corrupt, "-o", tmp_path / "o.npz"], capsys)
    assert code == 2 and "header.xml: line 2: unresolved merge-conflict marker" in err and len(err.strip().splitlines()) == 1
    code, _, err = run(["interpolate", ELL, DATA / "srep" / "hippo-3x8" / "header.xml", "-o", tmp_path / "o.npz"], capsys)
    assert code == 2 and "grids differ (5 x 5 vs 3 x 8)" in err
    code, _, err = run(["interpolate", ELL, HIP, "-o", tmp_path / "f", "--format", ".ply"], capsys)
    assert code == 2 and "--format" in err
    assert list(tmp_path.iterdir()) == []


def test_one_time_into_one_model_file_in_every_medial_format(tmp_path, capsys):
    shanapy = DATA / "srep" / "shanapy"
    radial = (str(shanapy / "control" / "top_srep_twist0.vtk"), str(shanapy / "bent" / "top_srep_twist0.vtk"))
    for (src, tgt), names in ((radial, ("mid.srep.json", "mid.vtk")), ((ELL, HIP), ("mid.m3d", "mid.xml", "lat.srep.json"))):
        flow = MedialFlow(read_medial(src), read_medial(tgt))
        want = flow.model(0.25)
        for name in names:
            assert main(["interpolate", src, tgt, "-o", str(tmp_path / name), "--times", "0.25", "-q"]) == 0
            got = read_medial(tmp_path / name)
            if name == "lat.srep.json":  # a lattice resampled onto Slicer's layout: its crest ends are kept
                from scipy.spatial import cKDTree

                gap, _ = cKDTree(got.crest_ends()).query(want.crest_ends())
                assert gap.max() <= 1e-9 * np.ptp(want.hubs)
                continue
            atol = 1e-5 if name.endswith((".vtk", ".m3d")) else 1e-9  # .vtk float32, .m3d printed digits
            np.testing.assert_allclose(got.hubs, want.hubs, atol=atol * np.abs(want.hubs).max())
            np.testing.assert_allclose(got.up_ends(), want.up_ends(), atol=atol * np.abs(want.hubs).max())
    capsys.readouterr()
    for args, message in (((*radial, "-o", str(tmp_path / "s.srep.json"), "--steps", "3"), "holds one model; give one time"),
                          ((*radial, "-o", str(tmp_path / "b.ply"), "--times", "0.5"), "medial models are written as"),
                          ((*radial, "-o", str(tmp_path / "r.xml"), "--times", "0.5"), "this model has the radial layout"),
                          ((*radial, "-o", str(tmp_path / "mid.srep.json"), "--times", "0.5"), "exists already")):
        assert main(["interpolate", *args]) == 2
        assert message in capsys.readouterr().err
    assert not any((tmp_path / name).exists() for name in ("s.srep.json", "b.ply", "r.xml", "r-up.vtp"))
