"""Medial-model files: every sample read and written back losslessly; the corrupt one refused."""

import json
import re
import shutil

import numpy as np
import pytest

from rotflow.io import ShapeFileError
from rotflow.io.m3d import format_m3d, parse_m3d, write_m3d
from rotflow.io.medial import read_medial, write_medial
from rotflow.io.srep_json import slicer_type_errors
from rotflow.medial import ellipsoid_model
from conftest import DATA

SREP = DATA / "srep"
SAMPLES = [
    "hippo-3x8/header.xml",
    "ellipsoid-5x5/header.xml",
    "hippocampus-5x5/header.xml",
    "ellipsoid-refined/header.xml",
    "ellipsoid-refined/refined_header.xml",
    "ellipsoid-refined/ellipsoid.m3d",
    "corrupt-merge-markers/before.m3d",
    "reordered_srep.srep.json",
]
ARRAYS = ("hubs", "up_dirs", "up_lengths", "down_dirs", "down_lengths", "crest_dirs", "crest_lengths", "crest_bases")


def _same(a, b, atol, skip=()):
    assert a.layout == b.layout and a.grid == b.grid
    np.testing.assert_array_equal(a.crest_atoms, b.crest_atoms)
    for name in ARRAYS:
        if name in skip:
            continue
        np.testing.assert_allclose(getattr(b, name), getattr(a, name), rtol=0, atol=atol, err_msg=name)


@pytest.mark.parametrize("sample", SAMPLES)
def test_round_trip_of_every_sample(tmp_path, sample):
    m = read_medial(SREP / sample)
    suffix = ".srep.json" if sample.endswith(".srep.json") else "." + sample.rsplit(".", 1)[1]
    out = tmp_path / f"copy{suffix}"
    write_medial(out, m)
    back = read_medial(out)
    # binary VTK (legacy) is exact; ascii formats (json, m3d) print 17 digits: 1e-12 is generous
    _same(m, back, 0.0 if suffix == ".xml" else 1e-12)
    if suffix == ".xml":
        assert back.meta["color"] == m.meta["color"] and back.meta.get("crestShift") == m.meta.get("crestShift")


def test_legacy_sample_contents():
    m = read_medial(SREP / "hippo-3x8" / "header.xml")
    assert m.layout == "lattice" and m.grid == (3, 8) and len(m.crest_atoms) == 18
    assert sorted(m.crest_atoms) == sorted(m.edge_atoms())  # matched one to one with the edge hubs
    np.testing.assert_allclose(m.up_dirs[0], [0.097427293452, 0.92597781646, -0.36479172951], atol=1e-11)
    r = read_medial(SREP / "ellipsoid-refined" / "header.xml")
    assert r.meta["crestShift"] == "0.02"
    # the crest tail is shifted outward from its hub by crestShift along the crest direction
    np.testing.assert_allclose(r.crest_bases, r.hubs[r.crest_atoms] + 0.02 * r.crest_dirs, atol=1e-5)


def test_header_paths_are_resolved_beside_the_header(tmp_path):
    # ellipsoid-5x5 names bookFigure/mcfEll/up.vtp: found as up.vtp beside the header
    m = read_medial(SREP / "ellipsoid-5x5" / "header.xml")
    assert m.grid == (5, 5)
    shutil.copytree(SREP / "hippo-3x8", tmp_path / "h")
    (tmp_path / "h" / "up.vtp").unlink()
    with pytest.raises(ShapeFileError, match="names './up.vtp', which is neither in the header's folder"):
        read_medial(tmp_path / "h" / "header.xml")


def test_spoke_files_never_come_from_the_working_directory(tmp_path, monkeypatch):
    shutil.copytree(SREP / "hippo-3x8", tmp_path / "h")
    shutil.copytree(SREP / "hippocampus-5x5", tmp_path / "cwd")
    (tmp_path / "h" / "up.vtp").unlink()
    monkeypatch.chdir(tmp_path / "cwd")  # holds an up.vtp of another model
    with pytest.raises(ShapeFileError, match="neither in the header's folder"):
        read_medial(tmp_path / "h" / "header.xml")
    # a header naming ../ or absolute paths reads the files of its own folder, by base name
    shutil.copy(SREP / "hippo-3x8" / "up.vtp", tmp_path / "h" / "up.vtp")
    own = read_medial(tmp_path / "h" / "header.xml")
    text = (tmp_path / "h" / "header.xml").read_text()
    for named in ("../cwd/up.vtp", str(tmp_path / "cwd" / "up.vtp")):
        (tmp_path / "h" / "header.xml").write_text(text.replace("./up.vtp", named))
        m = read_medial(tmp_path / "h" / "header.xml")
        np.testing.assert_array_equal(m.up_dirs, own.up_dirs)
        assert m.grid == own.grid == (3, 8)


def test_compressed_appended_vtp_is_read():
    a = read_medial(SREP / "ellipsoid-refined" / "refined_header.xml")
    b = read_medial(SREP / "ellipsoid-refined" / "header.xml")
    assert a.grid == b.grid and not np.allclose(a.up_lengths, b.up_lengths)


def test_corrupt_sample_is_refused_naming_file_and_line(tmp_path):
    with pytest.raises(ShapeFileError) as info:
        read_medial(SREP / "corrupt-merge-markers" / "header.xml")
    msg = str(info.value)
    assert "header.xml" in msg and "line 2" in msg and "merge-conflict marker" in msg
    # a clean header pointing at the corrupt spoke files: the .vtp is named
    shutil.copy(SREP / "corrupt-merge-markers" / "up.vtp", tmp_path / "up.vtp")
    for k in ("down", "crest"):
        shutil.copy(SREP / "hippo-3x8" / f"{k}.vtp", tmp_path / f"{k}.vtp")
    shutil.copy(SREP / "hippo-3x8" / "header.xml", tmp_path / "header.xml")
    with pytest.raises(ShapeFileError, match=r"up\.vtp: line \d+: unresolved merge-conflict marker"):
        read_medial(tmp_path / "header.xml")


def test_srep_json_lps_and_ras_and_slicer_typing(tmp_path):
    src = SREP / "reordered_srep.srep.json"
    m = read_medial(src)
    doc = json.loads(src.read_text())
    first = doc["EllipticalSRep"]["Skeleton"][0][0]["UpSpoke"]["SkeletalPoint"]
    assert first["CoordinateSystem"] == "LPS"
    np.testing.assert_allclose(m.hubs[0], np.array(first["Value"]) * [-1, -1, 1])  # held as RAS
    out = tmp_path / "o.srep.json"
    write_medial(out, m)
    text = out.read_text()
    assert slicer_type_errors(text) == []
    assert '"CoordinateSystem": "LPS"' in text
    # the same model written in RAS reads back identically
    from rotflow.io.srep_json import write_srep_json

    write_srep_json(tmp_path / "r.srep.json", m, system="RAS")
    _same(m, read_medial(tmp_path / "r.srep.json"), 1e-12)
    # the typing check itself catches an integer literal
    import re

    bad = re.sub(r'("Value": \[\s*)-?[0-9.eE+-]+', r"\g<1>0", text, count=1)  # the first coordinate as an integer
    assert bad != text
    errors = slicer_type_errors(bad)
    assert len(errors) == 1 and errors[0].endswith("Value[0] is 0, not a double"), errors
    assert slicer_type_errors(json.dumps({"EllipticalSRep": {"CrestPoints": 1.0, "Steps": 2, "Skeleton": [[{"Value": [0, 1.0, 2.0]}]]}}))


@pytest.mark.parametrize(
    "mutate, message",
    [
        (lambda d: d.pop("EllipticalSRep"), "no 'EllipticalSRep'"),
        (lambda d: d["EllipticalSRep"].__setitem__("Steps", 2.0), "must be integers"),
        (lambda d: d["EllipticalSRep"]["Skeleton"][3][2].pop("CrestSpoke"), r"Skeleton\[3\]\[2\]: the last step of a line needs a CrestSpoke"),
        (lambda d: d["EllipticalSRep"]["Skeleton"][3][1].__setitem__("CrestSpoke", d["EllipticalSRep"]["Skeleton"][3][2]["CrestSpoke"]), "only at the last step"),
        (lambda d: d["EllipticalSRep"]["Skeleton"][0][0]["UpSpoke"]["Direction"].__setitem__("CoordinateSystem", "XYZ"), "unknown CoordinateSystem"),
    ],
)
def test_bad_srep_json(tmp_path, mutate, message):
    doc = json.loads((SREP / "reordered_srep.srep.json").read_text())
    mutate(doc)
    path = tmp_path / "bad.srep.json"
    path.write_text(json.dumps(doc))
    with pytest.raises(ShapeFileError, match=message):
        read_medial(path)


def test_m3d_tokenizer_is_tolerant():
    text = (SREP / "ellipsoid-refined" / "ellipsoid.m3d").read_text()
    tree = parse_m3d(text)
    squeezed = format_m3d(tree).replace("\t", "   ").replace(" = ", "=")
    # reorder keys inside one primitive and change spacing: same model
    squeezed = squeezed.replace("x=-83.713776;", "").replace("selected=1;", "selected=1; x  =  -83.713776 ;")
    a = read_medial(SREP / "ellipsoid-refined" / "ellipsoid.m3d")
    import tempfile, pathlib

    with tempfile.TemporaryDirectory() as d:
        p = pathlib.Path(d) / "s.m3d"
        p.write_text(squeezed)
        _same(a, read_medial(p), 0.0)
        p.write_text(text[: len(text) // 2])
        with pytest.raises(ShapeFileError, match="ends inside a block"):
            read_medial(p)


def test_m3d_classic_primitives_round_trip(tmp_path):
    m = ellipsoid_model(3, 6)
    # a classic atom's end spoke is its bisector: make the model's crest spokes so
    b = m.up_dirs[m.crest_atoms] + m.down_dirs[m.crest_atoms]
    m = m.copy(crest_dirs=b / np.linalg.norm(b, axis=1, keepdims=True))
    write_m3d(tmp_path / "c.m3d", m, kind="classic")
    text = (tmp_path / "c.m3d").read_text()
    assert "qw = " in text and "theta = " in text and "elongation = " in text and "ux[0]" not in text
    back = read_medial(tmp_path / "c.m3d")
    assert back.meta["m3d_kind"] == "classic"
    _same(m.in_crest_order_of(back), back, 1e-12)


def test_cross_format_legacy_to_m3d():
    import tempfile, pathlib

    a = read_medial(SREP / "hippocampus-5x5" / "header.xml")
    with tempfile.TemporaryDirectory() as d:
        write_medial(pathlib.Path(d) / "h.m3d", a)
        b = read_medial(pathlib.Path(d) / "h.m3d")
    assert sorted(b.crest_atoms) == sorted(a.crest_atoms)
    # .m3d has no crest tails (a crest spoke starts at its hub): everything else carries over
    _same(a.in_crest_order_of(b), b, 1e-12, skip=("crest_bases",))
    np.testing.assert_array_equal(b.crest_bases, b.hubs[b.crest_atoms])


def test_layout_mismatch_writes_refused(tmp_path):
    # a lattice is resampled for .srep.json (tests/test_srep_lattice_json.py), unless it cannot be
    single_row = ellipsoid_model(3, 5)
    single_row = single_row.copy(grid=(1, 15))
    with pytest.raises(ShapeFileError, match="cannot be resampled"):
        write_medial(tmp_path / "x.srep.json", single_row)
    with pytest.raises(ShapeFileError, match="holds a lattice"):
        write_medial(tmp_path / "x.m3d", read_medial(SREP / "reordered_srep.srep.json"))


def test_m3d_parse_refuses_text_after_the_last_block():
    assert parse_m3d("model { a = 1; }\n  \n") == {"model": {"a": "1"}}
    with pytest.raises(ShapeFileError, match=r"s\.m3d: text after the last block: 'stray words'"):
        parse_m3d("model { a = 1; }\nstray words\n", "s.m3d")


@pytest.mark.parametrize("drop", ["ux[0]", "r[0]"])
def test_an_m3d_spoke_primitive_missing_one_spoke_entry_is_named(tmp_path, drop):
    """A primitive with either a spoke's length ``r[0]`` or its direction ``ux[0]`` is an s-rep primitive: the
    entry it lacks is named (not the classic primitive's quaternion)."""
    lines = (SREP / "ellipsoid-refined" / "ellipsoid.m3d").read_text().splitlines(keepends=True)
    first = next(k for k, line in enumerate(lines) if line.strip().startswith(drop + " ="))
    path = tmp_path / "s.m3d"
    path.write_text("".join(lines[:first] + lines[first + 1:]))
    with pytest.raises(ShapeFileError, match=re.escape(drop)):
        read_medial(path)
