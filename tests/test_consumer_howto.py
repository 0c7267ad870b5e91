"""The loading steps of docs/cli.md, "Opening the outputs in other tools", run with the consumers'
own Python libraries: pyvista/VTK as ParaView reads (PVD reader, .series reader, Warp By Vector,
Glyph), the times.csv the Slicer sequence script walks, nibabel on the Workbench file names, and
shanapy's reader of its spoke .vtk step by step. What other test files already check (the arrays
of each step, the SPACE tag, GIfTI metadata and FreeSurfer geometry, the .m3d header, the spoke
.vtk round trip) is not repeated here."""

from __future__ import annotations

import csv
import importlib.util
import json
from pathlib import Path

import numpy as np
import pytest

pv = pytest.importorskip("pyvista")

from conftest import DATA  # noqa: E402
from rotflow import flow_between  # noqa: E402
from rotflow.cli.main import main  # noqa: E402
from rotflow.io import read_shape  # noqa: E402

A = DATA / "bent" / "g01_bent00.vtk"
B = DATA / "bent" / "g01_bent05.vtk"
TIMES = [0.0, 0.25, 0.5, 0.75, 1.0]
ROOT = Path(__file__).resolve().parents[1]


def _run(*args):
    assert main(["interpolate", *map(str, args), "-q"]) == 0


@pytest.fixture(scope="module")
def flow():
    a, b = read_shape(A), read_shape(B)
    return flow_between(a.points, b.points, faces=a.faces)


def _step(reader, t):
    reader.set_active_time_value(t)
    block = reader.read()
    return block[0] if isinstance(block, pv.MultiBlock) else block


def test_pvd_warp_by_vector_and_glyphs_as_in_paraview(tmp_path, flow):
    _run(A, B, "-o", tmp_path / "flow.pvd", "--steps", 5)
    reader = pv.get_reader(str(tmp_path / "flow.pvd"))
    assert isinstance(reader, pv.PVDReader) and reader.time_values == TIMES
    source = _step(reader, 0.0)
    size = np.linalg.norm(np.ptp(np.asarray(source.points), axis=0))
    for t in TIMES[1:]:
        step = _step(reader, t)
        np.testing.assert_allclose(step.points, flow.positions(t), rtol=0, atol=1e-12 * size)
        # Warp By Vector of SOURCE (the t = 0 step) by the step's displacement is the step ...
        src = source.copy()
        src.point_data["displacement"] = step.point_data["displacement"]
        warped = src.warp_by_vector("displacement")
        assert np.abs(warped.points - step.points).max() <= 1e-9 * size
        # ... and the docs' ParaView check: the step warped with Scale Factor -1 is SOURCE
        back = step.warp_by_vector("displacement", factor=-1.0)
        assert np.abs(back.points - source.points).max() <= 1e-9 * size
        assert np.array_equal(back.faces, source.faces)
    # Glyph, Orientation Array and Scale Array velocity: one arrow per point, along the velocity
    step = _step(reader, 0.5)
    arrow = pv.Arrow()
    v = np.asarray(step.point_data["velocity"])
    arrows = step.glyph(orient="velocity", scale="velocity", factor=1.0, geom=arrow)
    assert arrows.n_points == step.n_points * arrow.n_points
    tips = np.asarray(arrows.points).reshape(step.n_points, arrow.n_points, 3)
    tip = int(np.argmax(np.asarray(arrow.points)[:, 0]))  # the arrow's tip, at x = 1 of the unit arrow
    np.testing.assert_allclose(tips[:, tip] - step.points, v, rtol=0, atol=1e-4 * np.abs(v).max())


@pytest.mark.parametrize("fmt", [".vtk", ".vtp"])
def test_series_file_through_pyvistas_series_reader(tmp_path, flow, fmt):
    _run(A, B, "-o", tmp_path / "frames", "--steps", 5, "--format", fmt)
    reader = pv.get_reader(str(tmp_path / f"frames{fmt}.series"))  # ParaView's JSON file series
    assert type(reader).__name__ == "SeriesReader"
    assert reader.time_values == TIMES
    for t in TIMES:
        mesh = _step(reader, t)
        assert reader.active_time_value == t
        np.testing.assert_allclose(mesh.points, flow.positions(t), rtol=0, atol=1e-12)
        np.testing.assert_allclose(mesh.point_data["displacement"], flow.positions(t) - flow.positions(0.0), rtol=0, atol=1e-12)


def test_times_csv_is_what_the_slicer_sequence_script_walks(tmp_path):
    times = [k / 100 for k in range(101)]  # 101 frames: file 100 sorts after file 099 by name too
    _run(A, B, "-o", tmp_path / "frames", "--steps", 101, "--format", ".vtp")
    with open(tmp_path / "frames" / "times.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert [float(r["t"]) for r in rows] == times and [int(r["index"]) for r in rows] == list(range(101))
    assert [r["file"] for r in rows] == sorted(p.name for p in (tmp_path / "frames").glob("*.vtp"))
    series = json.loads((tmp_path / "frames.vtp.series").read_text())
    assert [f["name"] for f in series["files"]] == [f"frames/{r['file']}" for r in rows]
    assert [f["time"] for f in series["files"]] == [float(r["t"]) for r in rows]
    mid = pv.read(tmp_path / "frames" / rows[50]["file"])
    assert mid.n_points == 492 and "displacement" in mid.point_data


def _gifti_pair(tmp_path):
    nib = pytest.importorskip("nibabel")
    from nibabel.gifti import GiftiDataArray, GiftiImage, GiftiMetaData

    from rotflow import shapes

    points, faces = shapes.icosphere(2)
    points = points * np.array([30.0, 20.0, 15.0])
    paths = []
    for name, p in [("lh.white.surf.gii", points), ("lh.pial.surf.gii", shapes.bend(points, 0.3))]:
        img = GiftiImage(meta=GiftiMetaData({"AnatomicalStructurePrimary": "CortexLeft"}), darrays=[
            GiftiDataArray(p.astype(np.float32), intent="NIFTI_INTENT_POINTSET",
                           meta=GiftiMetaData({"GeometricType": "Anatomical"})),
            GiftiDataArray(faces.astype(np.int32), intent="NIFTI_INTENT_TRIANGLE")])
        nib.save(img, str(tmp_path / name))
        paths.append(tmp_path / name)
    return nib, paths, faces


def _own(meta):
    """The image's metadata but rotflow's provenance (rotflow_version, rotflow_command), which every output adds."""
    import rotflow

    meta = dict(meta)
    assert meta.pop("rotflow_version") == rotflow.__version__ and meta.pop("rotflow_command").startswith("rotflow ")
    return meta


def test_workbench_single_time_keeps_its_surf_gii_name_and_meta(tmp_path):
    nib, (a, b), faces = _gifti_pair(tmp_path)
    _run(a, b, "-o", tmp_path / "lh.mid.surf.gii", "--times", 0.5)
    img = nib.load(str(tmp_path / "lh.mid.surf.gii"))
    assert _own(img.meta) == {"AnatomicalStructurePrimary": "CortexLeft"}
    assert dict(img.get_arrays_from_intent("NIFTI_INTENT_POINTSET")[0].meta) == {"GeometricType": "Anatomical"}
    np.testing.assert_array_equal(img.agg_data("NIFTI_INTENT_TRIANGLE"), faces)
    # folder frames are named as surfaces, which Workbench takes as such, metadata intact
    _run(a, b, "-o", tmp_path / "frames", "--steps", 3)
    frames = sorted((tmp_path / "frames").glob("*.gii"))
    assert [f.name for f in frames] == ["lh_000.surf.gii", "lh_001.surf.gii", "lh_002.surf.gii"]
    assert all(_own(nib.load(str(f)).meta) == {"AnatomicalStructurePrimary": "CortexLeft"} for f in frames)
    assert (tmp_path / "frames" / "times.csv").read_text().splitlines()[1] == "0,0.0,lh_000.surf.gii"


def shanapy_read_spokes(path):
    """shanapy's read_from_simulation_vtk step by step (srep_io.py; shanapy is not on PyPI): VTK's
    legacy reader, then the points split into up, down and crest spokes (24 crest spokes), spoke i
    from point 2i (base) to 2i + 1 (tip): bases, unit directions, lengths."""
    import vtk

    reader = vtk.vtkPolyDataReader()
    reader.SetFileName(str(path))
    reader.Update()
    srep = reader.GetOutput()
    total = srep.GetNumberOfPoints()
    end_down = total - 2 * 24
    end_up = end_down // 2

    def spokes(start, stop):
        base = np.array([srep.GetPoint(i) for i in range(start, stop, 2)])
        tip = np.array([srep.GetPoint(i + 1) for i in range(start, stop, 2)])
        r = np.linalg.norm(tip - base, axis=1)
        return base, (tip - base) / r[:, None], r

    return spokes(0, end_up), spokes(end_up, end_down), spokes(end_down, total)


def test_shanapy_reads_the_interpolated_spokes(tmp_path):
    from rotflow.io.medial import read_medial
    from rotflow.medial import MedialFlow

    src = DATA / "srep" / "shanapy" / "control" / "top_srep_twist0.vtk"
    dst = DATA / "srep" / "shanapy" / "bent" / "top_srep_twist0.vtk"
    _run(src, dst, "-o", tmp_path / "twist", "--steps", 5)
    model = MedialFlow(read_medial(src), read_medial(dst)).model(0.5)
    up, down, crest = shanapy_read_spokes(tmp_path / "twist" / "top_srep_twist0_002.vtk")
    assert len(up[0]) == len(down[0]) == 72 and len(crest[0]) == 24
    want = [(model.hubs, model.up_dirs, model.up_lengths), (model.hubs, model.down_dirs, model.down_lengths),
            (model.crest_bases, model.crest_dirs, model.crest_lengths)]
    for (base, u, r), (base0, u0, r0) in zip((up, down, crest), want):
        np.testing.assert_allclose(base, base0, rtol=0, atol=1e-12)
        np.testing.assert_allclose(r, r0, rtol=1e-12, atol=0)
        np.testing.assert_allclose(u, u0, rtol=0, atol=1e-12)


def test_consumer_pictures_smoke(tmp_path, capsys):
    import imageio.v3 as imageio
    spec = importlib.util.spec_from_file_location("consumer_pictures", ROOT / "tools" / "consumer_pictures.py")
    tool = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(tool)
    png = tmp_path / "warp.png"
    assert tool.main(["-o", str(png), "--workdir", str(tmp_path / "work"), "--steps", "3"]) == 0
    said = capsys.readouterr().out
    assert "times [0.0, 0.5, 1.0]" in said and ": holds)" in said
    assert (tmp_path / "work" / "flow.pvd").is_file()
    image = imageio.imread(png)
    assert image.shape[:2] == (600, 960) and png.stat().st_size < 300_000
    colours = np.unique(image[..., :3].reshape(-1, 3), axis=0)
    assert len(colours) > 200  # a shaded, coloured surface, not a blank window
