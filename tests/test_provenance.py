"""Every output records the rotflow version and the command line, read back by each format's own
reader; the VTK files beside Slicer's files carry Slicer's SPACE tag of the coordinates they hold."""

import json
import shlex
import warnings
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

import rotflow
from rotflow import shapes
from rotflow.cli.main import main
from rotflow.io import Shape, write_shape
from conftest import DATA

VERSION = rotflow.__version__


def run(argv, capsys):
    argv = [str(a) for a in argv]
    code = main(argv)
    assert code == 0, capsys.readouterr().err
    return "rotflow " + shlex.join(argv)  # what the outputs must record


def pair(tmp_path, ext):
    """Two small meshes in ``ext`` (an icosphere and a bent copy): a pair and a cohort of two."""
    points, faces = shapes.icosphere(1)
    a, b = tmp_path / f"in a{ext}", tmp_path / f"in-b{ext}"  # a space in a name: quoted as a shell would
    write_shape(a, Shape(points, faces))
    write_shape(b, Shape(shapes.bend(points, 0.3), faces))
    return a, b


def xml_safe(command):
    """The command as an XML comment holds it: "--" is not allowed there, written "\\x2d-"."""
    assert "---" not in command
    return command.replace("--", "\\x2d-")


def vtk_field(mesh, name):
    """A field-data string array as VTK's own readers give it (what Slicer and ParaView see)."""
    arr = mesh.GetFieldData().GetAbstractArray(name)
    assert arr is not None and arr.IsA("vtkStringArray"), name
    return [arr.GetValue(i) for i in range(arr.GetNumberOfValues())]


def test_vtk_family_legacy_xml_and_pvd(tmp_path, capsys):
    from vtkmodules.vtkIOLegacy import vtkPolyDataReader
    from vtkmodules.vtkIOXML import vtkXMLPolyDataReader
    import pyvista as pv

    a, b = pair(tmp_path, ".vtk")
    command = run(["mean", a, b, "-o", tmp_path / "mean.vtk"], capsys)
    reader = vtkPolyDataReader()
    reader.SetFileName(str(tmp_path / "mean.vtk"))
    reader.ReadAllFieldsOn()
    reader.Update()
    assert reader.GetHeader() == f"rotflow {VERSION} output"
    assert vtk_field(reader.GetOutput(), "rotflow_version") == [VERSION]
    assert vtk_field(reader.GetOutput(), "rotflow_command") == [command]

    command = run(["interpolate", a, b, "-o", tmp_path / "s.pvd", "--steps", "3", "-q"], capsys)
    root = ET.parse(tmp_path / "s.pvd", parser=ET.XMLParser(target=ET.TreeBuilder(insert_comments=True))).getroot()
    comments = [c.text for c in root.iter(ET.Comment)]
    assert comments == [f" rotflow {VERSION}: {xml_safe(command)} "]
    members = [tmp_path / d.get("file") for d in root.iter("DataSet")]
    assert len(members) == 3
    xml = vtkXMLPolyDataReader()
    xml.SetFileName(str(members[1]))
    xml.Update()
    assert vtk_field(xml.GetOutput(), "rotflow_command") == [command]
    assert pv.read(members[2]).field_data["rotflow_version"].tolist() == [VERSION]


def test_mesh_family_ply_obj_stl_comments_and_headers(tmp_path, capsys):
    import meshio
    import trimesh
    from vtkmodules.vtkIOGeometry import vtkOBJReader, vtkSTLReader
    from vtkmodules.vtkIOPLY import vtkPLYReader

    for ext in (".ply", ".obj", ".stl"):
        a, b = pair(tmp_path, ext)
        out = tmp_path / f"mean{ext}"
        command = run(["mean", a, b, "-o", out], capsys)
        line = f"rotflow {VERSION}: {command}"
        if ext == ".ply":  # where 3D Slicer looks for its SPACE tag: the PLY comments
            r = vtkPLYReader()
            r.SetFileName(str(out))
            r.Update()
            comments = [r.GetComments().GetValue(i) for i in range(r.GetComments().GetNumberOfValues())]
            assert line in comments
        elif ext == ".obj":
            r = vtkOBJReader()
            r.SetFileName(str(out))
            r.Update()
            assert line in r.GetComment()
        else:  # ASCII STL (as the inputs): the solid's name, which VTK's reader gives as the header
            r = vtkSTLReader()
            r.SetFileName(str(out))
            r.Update()
            assert r.GetHeader() == line
        assert r.GetOutput().GetNumberOfCells() == 80  # the 80 triangles (an STL holds no shared vertices)
        # the files stay what their readers read: meshio and trimesh get the mesh, in order
        with warnings.catch_warnings():  # meshio reads bytes 80-84 of an ASCII STL as a count first (overflow warning)
            warnings.simplefilter("ignore", RuntimeWarning)
            back = meshio.read(out)
        np.testing.assert_allclose(back.points, trimesh.load(out, process=False).vertices, rtol=0, atol=1e-6)
    # a binary STL: its 80-byte header, the line cut to fit
    write_shape(tmp_path / "bin.stl", Shape(*shapes.icosphere(1)), binary=True)
    b = tmp_path / "bin-b.stl"
    write_shape(b, Shape(shapes.bend(shapes.icosphere(1)[0], 0.2), shapes.icosphere(1)[1]), binary=True)
    command = run(["mean", tmp_path / "bin.stl", b, "-o", tmp_path / "mean-bin.stl"], capsys)
    r = vtkSTLReader()
    r.SetFileName(str(tmp_path / "mean-bin.stl"))
    r.Update()
    header = (tmp_path / "mean-bin.stl").read_bytes()[:80].decode("ascii")
    assert header == f"rotflow {VERSION}: {command}"[:77] + "..." and r.GetHeader().strip() == header


def test_gifti_and_npz_entries(tmp_path, capsys):
    import nibabel as nib

    a, b = pair(tmp_path, ".gii")
    command = run(["mean", a, b, "-o", tmp_path / "mean.gii"], capsys)
    meta = nib.load(tmp_path / "mean.gii").meta
    assert meta["rotflow_version"] == VERSION and meta["rotflow_command"] == command

    a, b = pair(tmp_path, ".npz")
    command = run(["mean", a, b, "-o", tmp_path / "mean.npz"], capsys)
    with np.load(tmp_path / "mean.npz") as z:  # no pickles needed
        assert str(z["rotflow_version"]) == VERSION and str(z["rotflow_command"]) == command
    command = run(["interpolate", a, b, "-o", tmp_path / "s.npz", "--steps", "3", "-q"], capsys)
    with np.load(tmp_path / "s.npz") as z:
        assert str(z["rotflow_command"]) == command and z["positions"].shape == (3, 42, 3)


def test_nifti_descrip_and_summary_json(tmp_path, capsys):
    import nibabel as nib

    affine = np.diag([2.0, 2.0, 2.0, 1.0])
    affine[:3, 3] = -16.0
    data = np.zeros((17, 17, 17), dtype=np.uint8)
    data[5:12, 5:12, 5:12] = 1
    img = nib.Nifti1Image(data, affine)
    img.header["descrip"] = b"the user's own description"
    nib.save(img, tmp_path / "label.nii.gz")
    points, faces = shapes.icosphere(1)
    write_shape(tmp_path / "a.vtk", Shape(6.0 * points, faces))
    write_shape(tmp_path / "b.vtk", Shape(6.0 * points + [1.0, 0.0, 0.0], faces))
    out = tmp_path / "warped.nii.gz"
    command = run(["warp", tmp_path / "label.nii.gz", tmp_path / "a.vtk", tmp_path / "b.vtk", "-o", out, "--labels",
                   "--fields", "-q"], capsys)
    line = f"rotflow {VERSION}: {command}"
    hdr = nib.load(out).header
    descrip = hdr["descrip"].tobytes().rstrip(b"\0").decode("ascii")
    assert descrip == line[:76] + "..." and len(descrip) == 79  # the whole line is longer than descrip's 80 bytes
    [ext] = [e for e in hdr.extensions if e.get_code() == 6]  # NIfTI's "comment" extension
    assert json.loads(ext.get_content())["rotflow"]["command"] == command
    fields = tmp_path / "warped-fields"
    field = nib.load(next(fields.glob("displacement_*.nii.gz")))
    assert field.header["descrip"].tobytes().rstrip(b"\0").decode("ascii") == descrip
    summary = json.loads((fields / "summary.json").read_text())
    assert summary["rotflow"] == {"version": VERSION, "command": command}
    # the slice picture and the slice viewer beside the output
    from PIL import Image

    assert Image.open(tmp_path / "warped-slices.png").text["Software"] == line
    assert f"<!-- rotflow {VERSION}: {xml_safe(command)} -->" in (tmp_path / "warped.html").read_text(encoding="utf-8")


def test_srep_json_and_its_boundary_in_slicer_space(tmp_path, capsys):
    """The boundary .vtp beside an LPS .srep.json is LPS, tagged SPACE=LPS as Slicer reads it, and
    its points are the s-rep's implied boundary in LPS (not RAS: Slicer would mirror it)."""
    from vtkmodules.vtkIOXML import vtkXMLPolyDataReader

    from rotflow.io.srep_json import read_srep_json, write_srep_json
    from rotflow.medial.boundary import boundary_points
    from rotflow.so3 import matrix_from_axis_angle

    src = DATA / "srep" / "reordered_srep.srep.json"
    a = read_srep_json(src)
    assert a.meta["coordinate_system"] == "LPS"
    # the target: the source turned, moved and scaled, as Slicer writes it (LPS)
    write_srep_json(tmp_path / "b.srep.json", a.transformed(matrix_from_axis_angle([0, 0, 1], 0.4), [3.0, -2.0, 1.0], 1.1))
    command = run(["interpolate", src, tmp_path / "b.srep.json", "-o", tmp_path / "series", "--steps", "3", "-q"], capsys)
    for k in range(3):
        doc = json.loads((tmp_path / "series" / f"reordered_srep_{k:03d}.srep.json").read_text())
        assert doc["rotflow"] == {"version": VERSION, "command": command}
        assert doc["EllipticalSRep"]["Skeleton"][0][0]["UpSpoke"]["SkeletalPoint"]["CoordinateSystem"] == "LPS"
        model = read_srep_json(tmp_path / "series" / f"reordered_srep_{k:03d}.srep.json")  # held in RAS
        lps = boundary_points(model) * [-1.0, -1.0, 1.0]
        reader = vtkXMLPolyDataReader()
        reader.SetFileName(str(tmp_path / "series" / f"reordered_srep_{k:03d}_boundary.vtp"))
        reader.Update()
        mesh = reader.GetOutput()
        # Slicer's vtkMRMLModelStorageNode: the string array "SPACE", its first value naming RAS or LPS
        assert vtk_field(mesh, "SPACE") == ["LPS"]
        assert vtk_field(mesh, "rotflow_command") == [command]
        from vtkmodules.util.numpy_support import vtk_to_numpy

        points = vtk_to_numpy(mesh.GetPoints().GetData())
        np.testing.assert_allclose(points, lps, rtol=0, atol=1e-9 * np.abs(lps).max())
        assert np.abs(points[:, 0] - lps[:, 0] * -1).max() > 1.0  # RAS would be elsewhere: the test can tell


def test_srep_pvd_members_and_legacy_header(tmp_path, capsys):
    import pyvista as pv

    from rotflow.io.medial import write_medial
    from rotflow.medial import bend_model, ellipsoid_model

    src = DATA / "srep" / "reordered_srep.srep.json"
    run(["interpolate", src, src, "-o", tmp_path / "m.pvd", "--steps", "2", "-q"], capsys)
    reader = pv.get_reader(tmp_path / "m.pvd")
    boundary, spokes = reader.read()
    for part in (boundary, spokes):  # held in RAS (the .srep.json reader's), and tagged so
        assert part.field_data["SPACE"].tolist() == ["RAS"] and part.field_data["rotflow_version"].tolist() == [VERSION]
    # a legacy s-rep names no coordinate system: its boundary stays untagged, its header records the run
    a = ellipsoid_model(3, 5)
    for name, model in (("a", a), ("b", bend_model(a, 0.3))):
        (tmp_path / name).mkdir()
        write_medial(tmp_path / name / "header.xml", model)
    command = run(["interpolate", tmp_path / "a" / "header.xml", tmp_path / "b" / "header.xml", "-o", tmp_path / "legacy",
                   "--steps", "2", "-q"], capsys)
    headers = sorted((tmp_path / "legacy").rglob("*.xml"))
    assert headers
    root = ET.parse(headers[0], parser=ET.XMLParser(target=ET.TreeBuilder(insert_comments=True))).getroot()
    assert [c.text for c in root.iter(ET.Comment)] == [f" rotflow {VERSION}: {xml_safe(command)} "]
    boundary = pv.read(sorted((tmp_path / "legacy").rglob("*_boundary.vtp"))[0])
    assert "SPACE" not in boundary.field_data and boundary.field_data["rotflow_command"].tolist() == [command]


def test_statistics_meshes_keep_the_members_tag(tmp_path, capsys):
    import pyvista as pv

    points, faces = shapes.icosphere(1)
    files = []
    for k in range(3):
        mesh = pv.PolyData(shapes.bend(points, 0.1 * k), np.c_[np.full(len(faces), 3), faces])
        mesh.field_data["SPACE"] = ["LPS"]  # as 3D Slicer saves a model
        files.append(tmp_path / f"m{k}.vtp")
        mesh.save(files[-1])
    command = run(["modes", *files, "-o", tmp_path / "modes", "-q"], capsys)
    for name in ("fringe.vtp", "mean.vtp", "mode1_+1sd.vtp"):
        fd = pv.read(tmp_path / "modes" / name).field_data
        assert fd["SPACE"].tolist() == ["LPS"], name
        assert fd["rotflow_command"].tolist() == [command], name


def test_batch_records_its_command_in_every_pair(tmp_path, capsys):
    import csv

    a, b = pair(tmp_path, ".vtk")
    manifest = tmp_path / "pairs.csv"
    with open(manifest, "w", newline="") as fh:
        csv.writer(fh).writerows([("source", "target", "output", "options"), (a, b, "ab.npz", "--steps 3")])
    command = run(["batch", manifest, "--workers", "1", "-q"], capsys)  # the pair runs in a child process: it records its parent's command
    doc = json.loads((tmp_path / "ab.npz.metrics.json").read_text())
    assert doc["rotflow"] == {"version": VERSION, "command": command}
    with np.load(tmp_path / "ab.npz") as z:
        assert str(z["rotflow_command"]) == command
    from rotflow.cli.batch import read_manifest, run_pair

    # a rerun skips the pair (same inputs, same options): its recorded metrics, not the provenance, fill the row
    again = run_pair(read_manifest(manifest)[0])
    assert again["status"] == "skipped (complete)" and "rotflow" not in again
    assert again["rotational_max_fa"] == doc["metrics"]["rotational_max_fa"]


def test_pictures_and_the_viewer_page(tmp_path, capsys):
    from PIL import Image

    a, b = pair(tmp_path, ".vtk")
    for ext in (".png", ".gif", ".mp4", ".html"):
        out = tmp_path / f"flow{ext}"
        command = run(["interpolate", a, b, "-o", out, "--steps", "3", "-q"], capsys)
        line = f"rotflow {VERSION}: {command}"
        if ext == ".png":  # the PNG text chunk every image viewer's "properties" shows
            assert Image.open(out).text["Software"] == line
        elif ext == ".gif":
            assert Image.open(out).info["comment"] == line.encode("ascii")
        elif ext == ".mp4":  # the container's metadata, as ffmpeg itself exports it (no "=", ";", "#" to escape here)
            import subprocess

            import imageio_ffmpeg

            probe = subprocess.run([imageio_ffmpeg.get_ffmpeg_exe(), "-v", "error", "-i", str(out), "-f", "ffmetadata", "-"],
                                   capture_output=True, text=True, check=True)
            assert f"comment={line}" in probe.stdout.splitlines()
        else:
            assert f"<!-- rotflow {VERSION}: {xml_safe(command)} -->" in out.read_text(encoding="utf-8")


def test_legacy_spoke_files_of_a_model_in_a_known_space_are_tagged(tmp_path):
    import pyvista as pv

    from rotflow.io.medial import read_medial, write_medial
    from rotflow.medial import ellipsoid_model

    model = ellipsoid_model(3, 5).copy(meta={"space": "LPS"})  # as where models of different tags meet
    write_medial(tmp_path / "header.xml", model)
    spokes = [p for p in tmp_path.iterdir() if p.suffix in (".vtp", ".vtk")]
    assert len(spokes) == 3
    for p in spokes:
        assert pv.read(p).field_data["SPACE"].tolist() == ["LPS"], p.name
    back = read_medial(tmp_path / "header.xml")  # the tag does not change what rotflow reads
    np.testing.assert_array_equal(back.hubs, model.hubs)


def test_a_file_name_that_is_not_utf8_is_recorded_readably():
    """A Latin-1 name on a UTF-8 system reaches Python as a lone surrogate: the record shows its byte, and the
    line encodes (as every output's text must)."""
    import os

    from rotflow.io import provenance

    with provenance.recorded(["compare", os.fsdecode(b"caf\xe9.vtk"), "b.vtk"]):
        line = provenance.command()
    assert line == "rotflow compare 'caf\\xe9.vtk' b.vtk" and line.encode("utf-8")


def test_a_mesh_file_of_an_lps_shape_carries_slicers_space_tag(tmp_path):
    """PLY, OBJ and STL written from a shape tagged LPS carry SPACE=LPS beside the provenance (a PLY's
    comments, where 3D Slicer's reader looks for it; an OBJ's comment; an STL's header)."""
    from vtkmodules.vtkIOPLY import vtkPLYReader

    from rotflow.io import Shape, write_shape

    p, f = shapes.ellipsoid(subdivisions=1)
    for ext in (".ply", ".obj", ".stl"):
        out = tmp_path / f"lps{ext}"
        write_shape(out, Shape(p, f, meta={"space": "LPS"}))
        assert b"SPACE=LPS" in out.read_bytes()[:4096], ext
        if ext == ".ply":
            r = vtkPLYReader()
            r.SetFileName(str(out))
            r.Update()
            comments = [r.GetComments().GetValue(i) for i in range(r.GetComments().GetNumberOfValues())]
            assert "SPACE=LPS" in " ".join(comments)


def test_mesh_files_read_back_the_space_tag_where_slicer_reads_it(tmp_path):
    """The tag written above is read back by rotflow (a PLY's comments, ASCII and binary; an OBJ's and OFF's comment
    lines; a binary STL's header and an ASCII STL's solid name), where VTK's readers, Slicer's, find it too; a file
    without it, or with the words only in its data, stays untagged."""
    from vtkmodules.vtkIOGeometry import vtkOBJReader, vtkSTLReader

    from rotflow.io import Shape, read_shape, write_shape

    p, f = shapes.ellipsoid(subdivisions=1)
    for space in ("LPS", "RAS"):
        for ext, binary in ((".ply", False), (".ply", True), (".obj", None), (".off", None), (".stl", False), (".stl", True)):
            out = tmp_path / f"{space}{binary}{ext}"
            write_shape(out, Shape(p, f, meta={"space": space}), **({} if binary is None else {"binary": binary}))
            back = read_shape(out)
            assert back.meta.get("space") == space, (out.name, back.meta)
            assert np.array_equal(back.points, p) or ext == ".stl"
            if ext in (".obj", ".stl"):
                r = vtkOBJReader() if ext == ".obj" else vtkSTLReader()
                r.SetFileName(str(out))
                r.Update()
                assert f"SPACE={space}" in (r.GetComment() if ext == ".obj" else r.GetHeader()), out.name
    write_shape(tmp_path / "bare.ply", Shape(p, f))
    bare = tmp_path / "bare.obj"
    bare.write_text("# a comment\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\no SPACE=LPS\n")
    assert "space" not in read_shape(tmp_path / "bare.ply").meta and "space" not in read_shape(bare).meta
