"""Hostile shape files: declared counts are checked against the file's size and the vertex cap
before a library allocates for them, or refused by the library within the bounds (docs/safety.md).

Every file here is crafted in tmp_path. The bombs are built from repeated deflate segments (a full
flush makes each one independent), so a 2 MB file that expands to gigabytes takes a second to make.
The memory test reads them all in a child process whose address space is capped at 1.5 GB.
"""

from __future__ import annotations

import base64
import gzip
import io
import json
import os
import re
import struct
import subprocess
import sys
import threading
import zlib
from pathlib import Path

import numpy as np
import pytest

from rotflow import shapes
from rotflow.io import Shape, ShapeFileError, read_shape, suffixes, write_shape
from rotflow.io.formats import find
from rotflow.io.limits import max_faces, max_vertices, vertex_cap
from rotflow.limits import MAX_VERTICES

CURVE_FORMATS = (".csv", ".txt", ".xy", ".xyz", ".npy", ".npz")  # the table and array formats
from conftest import DATA

BENT = sorted((DATA / "bent").glob("*.vtk"))
RAISE = r"\(raise it with --max-vertices or ROTFLOW_MAX_VERTICES\)"
VTK42 = b"# vtk DataFile Version 4.2\nhostile\n"
ONE_POINT = VTK42 + b"BINARY\nDATASET POLYDATA\nPOINTS 1 float\n" + bytes(12) + b"\n"
MB16 = 1 << 24


@pytest.fixture(scope="module")
def bent():
    return read_shape(BENT[0])


def refused(path, pattern):
    """Read ``path``, expecting a one-line ShapeFileError that names it and matches ``pattern``."""
    with pytest.raises(ShapeFileError, match=pattern) as info:
        read_shape(path)
    assert str(path) in str(info.value) and "\n" not in str(info.value)
    return str(info.value)


# --- bombs: small files that expand to gigabytes ------------------------------------------------


def _segment(data: bytes, wbits: int) -> bytes:
    co = zlib.compressobj(9, zlib.DEFLATED, wbits)
    return co.compress(data) + co.flush(zlib.Z_FULL_FLUSH)


_ZEROS = bytes(MB16)


def zlib_bomb(n_blocks: int) -> bytes:
    """A valid zlib stream of ``n_blocks`` x 16 MB of zeros (about 16 kB a block)."""
    adler = 1
    for _ in range(n_blocks):
        adler = zlib.adler32(_ZEROS, adler)
    return b"\x78\xda" + _segment(_ZEROS, -15) * n_blocks + b"\x03\x00" + adler.to_bytes(4, "big")


def npz_bomb(path, rows: int, declared_rows: int | None = None) -> Path:
    """A .npz whose 'points' member is ``rows`` x 2 float64 zeros, written as a real zip by hand.

    ``declared_rows`` puts another shape in the member's .npy header (inconsistent with its size).
    """
    header = io.BytesIO()
    np.lib.format.write_array_header_1_0(header, {"descr": "<f8", "fortran_order": False, "shape": (declared_rows or rows, 2)})
    header = header.getvalue()
    blocks, rest = divmod(rows * 16, MB16)
    assert rest == 0
    data = _segment(header, -15) + _segment(_ZEROS, -15) * blocks + b"\x03\x00"
    crc = zlib.crc32(header)
    for _ in range(blocks):
        crc = zlib.crc32(_ZEROS, crc)
    usize, name = len(header) + rows * 16, b"points.npy"
    local = struct.pack("<4s5H3L2H", b"PK\x03\x04", 20, 0, 8, 0, 0x21, crc, len(data), usize, len(name), 0) + name
    central = struct.pack("<4s6H3L5H2L", b"PK\x01\x02", 20, 20, 0, 8, 0, 0x21, crc, len(data), usize, len(name), 0, 0, 0, 0, 0, 0) + name
    end = struct.pack("<4s4H2LH", b"PK\x05\x06", 0, 0, 1, 1, len(central), len(local) + len(data), 0)
    Path(path).write_bytes(local + data + central + end)
    return Path(path)


GII_ARRAY = (
    '<DataArray Intent="NIFTI_INTENT_{intent}" DataType="NIFTI_TYPE_{dtype}" ArrayIndexingOrder="RowMajorOrder" '
    'Dimensionality="2" Dim0="{dim0}" Dim1="3" Encoding="{encoding}" Endian="LittleEndian" '
    'ExternalFileName="{ext}" ExternalFileOffset="{offset}"><Data>{data}</Data></DataArray>'
)


def gifti(points: dict, faces: dict | None = None, doctype: str = "") -> bytes:
    """A GIfTI document with a POINTSET array and a TRIANGLE array (fields of GII_ARRAY)."""
    base = dict(dim0=1, encoding="ASCII", ext="", offset="", data="0 0 0")
    p = GII_ARRAY.format(**{**base, "intent": "POINTSET", "dtype": "FLOAT32", **points})
    f = GII_ARRAY.format(**{**base, "intent": "TRIANGLE", "dtype": "INT32", **(faces or {})})
    return f'<?xml version="1.0" encoding="UTF-8"?>{doctype}<GIFTI Version="1.0" NumberOfDataArrays="2">{p}{f}</GIFTI>'.encode()


def gii_gz_bomb(path, n_blocks: int) -> Path:
    """A valid multi-member gzip file: a surface whose triangle data are followed by n x 16 MB of spaces."""
    head, tail = gifti({}, {"data": "0 0 0SPACES"}).split(b"SPACES")
    Path(path).write_bytes(gzip.compress(head) + gzip.compress(b" " * MB16, 9) * n_blocks + gzip.compress(tail))
    return Path(path)


def gii_b64gz_bomb(path, n_blocks: int) -> Path:
    """A .gii whose 1 x 3 float32 POINTSET is GZipBase64Binary data of n x 16 MB of zeros."""
    data = base64.b64encode(zlib_bomb(n_blocks)).decode()
    Path(path).write_bytes(gifti({"encoding": "GZipBase64Binary", "data": data}))
    return Path(path)


# --- the cap and its settings ---------------------------------------------------------------


def test_cap_default_environment_and_context(monkeypatch):
    monkeypatch.delenv("ROTFLOW_MAX_VERTICES", raising=False)
    assert max_vertices() == MAX_VERTICES == 10_000_000
    assert max_faces() == 4 * MAX_VERTICES + 1024
    monkeypatch.setenv("ROTFLOW_MAX_VERTICES", "500")
    assert max_vertices() == 500
    with vertex_cap(7):
        assert max_vertices() == 7
        with vertex_cap(3):
            assert max_vertices() == 3
        assert max_vertices() == 7
        seen = []
        t = threading.Thread(target=lambda: seen.append(max_vertices()))  # a new thread: its own context
        t.start()
        t.join()
        assert seen == [500]
    assert max_vertices() == 500
    for bad in ("0", "-3", "lots", "1.5"):
        monkeypatch.setenv("ROTFLOW_MAX_VERTICES", bad)
        with pytest.raises(ValueError, match="ROTFLOW_MAX_VERTICES"):
            max_vertices()
    with pytest.raises(ValueError, match="ROTFLOW_MAX_VERTICES") as info:
        read_shape(BENT[0])
    assert not isinstance(info.value, ShapeFileError)  # the user's setting is at fault, not the file
    for bad in (0, -1):
        with pytest.raises(ValueError, match="vertex cap"):
            with vertex_cap(bad):
                pass


# --- declared counts the file cannot hold ---------------------------------------------------

VTP = (
    b'<?xml version="1.0"?><VTKFile type="PolyData" version="1.0" byte_order="LittleEndian" header_type="UInt64"{comp}>'
    b'<PolyData><Piece NumberOfPoints="{n}" NumberOfVerts="0" NumberOfLines="0" NumberOfStrips="0" NumberOfPolys="{p}">'
    b'<Points><DataArray type="Float32" NumberOfComponents="3" format="{fmt}">AAAA</DataArray></Points>'
    b'<Polys><DataArray type="Int64" Name="connectivity" format="{fmt}">AAAA</DataArray>'
    b'<DataArray type="Int64" Name="offsets" format="{fmt}">AAAA</DataArray></Polys></Piece></PolyData></VTKFile>'
)


def vtp(n=1, p=0, fmt=b"binary", comp=b""):
    return VTP.replace(b"{n}", str(n).encode()).replace(b"{p}", str(p).encode()).replace(b"{fmt}", fmt).replace(b"{comp}", comp)


def npy_header(shape, descr="<f8"):
    out = io.BytesIO()
    np.lib.format.write_array_header_1_0(out, {"descr": descr, "fortran_order": False, "shape": shape})
    return out.getvalue()


def ply(fmt, vertices, faces=None, data=b""):
    head = f"ply\nformat {fmt} 1.0\nelement vertex {vertices}\nproperty float x\nproperty float y\nproperty float z\n"
    if faces is not None:
        head += f"element face {faces}\nproperty list uchar int vertex_indices\n"
    return (head + "end_header\n").encode() + data


HOSTILE = {
    # legacy VTK, binary 4.2: the brief's 2e9 points in ~100 bytes
    "points-binary.vtk": (
        VTK42 + b"BINARY\nDATASET POLYDATA\nPOINTS 2000000000 float\n" + bytes(24),
        r"declares 2000000000 points \(24\.0 GB of float32\) but the file holds 107 bytes; truncated or corrupt",
    ),
    "points-ascii.vtk": (
        VTK42 + b"ASCII\nDATASET POLYDATA\nPOINTS 2000000000 double\n0 0 0\n",
        r"declares 2000000000 points \(6000000000 values, at least 12\.0 GB as text\) but the file holds 89 bytes",
    ),
    "polygons.vtk": (
        ONE_POINT + b"POLYGONS 1000000 4000000\n" + bytes(16),
        r"declares 1000000 polygons in 4000000 values \(16\.0 MB of int32\) but the file holds 1\d\d bytes",
    ),
    "offsets-5.1.vtk": (
        ONE_POINT.replace(b"4.2", b"5.1") + b"POLYGONS 1000001 3000000\nOFFSETS vtktypeint64\n" + bytes(16),
        r"declares 1000001 offsets of polygons \(8\.0 MB of int64\) but the file holds",
    ),
    "connectivity-5.1.vtk": (
        ONE_POINT.replace(b"4.2", b"5.1") + b"POLYGONS 2 3000000\nOFFSETS vtktypeint64\n" + bytes(16) + b"\nCONNECTIVITY vtktypeint64\n",
        r"declares 3000000 connectivity values of polygons \(24\.0 MB of int64\)",
    ),
    "scalars.vtk": (
        ONE_POINT + b"POINT_DATA 5000000\nSCALARS s double 3\nLOOKUP_TABLE default\n" + bytes(8),
        r"declares point-data array 's' of 5000000 x 3 values \(120\.0 MB of float64\)",
    ),
    "normals.vtk": (ONE_POINT + b"POINT_DATA 900000\nNORMALS n float\n", r"point-data array 'n' of 900000 x 3 values \(10\.8 MB of float32\)"),
    "tensors.vtk": (ONE_POINT + b"CELL_DATA 100000\nTENSORS t double\n", r"cell-data array 't' of 100000 x 9 values \(7\.2 MB of float64\)"),
    "texture.vtk": (ONE_POINT + b"POINT_DATA 100000\nTEXTURE_COORDINATES tc 2 float\n", r"'tc' of 100000 x 2 values \(800\.0 kB of float32\)"),
    "colours.vtk": (ONE_POINT + b"POINT_DATA 100000\nCOLOR_SCALARS c 4\n", r"'c' of 100000 x 4 values \(400\.0 kB of uint8\)"),
    "lookup.vtk": (ONE_POINT + b"LOOKUP_TABLE lut 1000000\n", r"lookup table 'lut' of 1000000 colours \(4\.0 MB of uint8\)"),
    "field.vtk": (
        ONE_POINT + b"FIELD FieldData 1\nframes 9 2000000 double\n",
        r"declares field array 'frames' of 2000000 x 9 values \(144\.0 MB of float64\) but the file holds 1\d\d bytes",
    ),
    "together.vtk": (  # each block fits alone, not both
        VTK42 + b"BINARY\nDATASET POLYDATA\nPOINTS 10 float\n" + bytes(60) + b"\nPOINT_DATA 10\nSCALARS s float 3\n" + bytes(10),
        r"declares point-data array 's' of 10 x 3 values \(120 bytes of float32, after 120 bytes of earlier blocks\) but the file holds 178 bytes",
    ),
    # VTK XML
    "points-ascii.vtp": (vtp(2_000_000_000, fmt=b"ascii"), r"declares 2000000000 points \(6000000000 values, at least 12\.0 GB as text\)"),
    "points-base64.vtp": (vtp(2_000_000_000), r"declares 2000000000 points \(24\.0 GB of Float32\) but the file holds \d+ bytes; truncated"),
    "points-zlib.vtp": (
        vtp(2_000_000_000, comp=b' compressor="vtkZLibDataCompressor"'),
        r"declares 2000000000 points \(24\.0 GB of Float32, at least 23\.3 MB compressed\)",
    ),
    "polys.vtp": (vtp(1, 1_000_000_000), r"declares 1000000000 polys \(connectivity\) \(8\.0 GB of Int64\)"),
    # PLY
    "binary.ply": (
        ply("binary_little_endian", 2_000_000_000, 0, bytes(12)),
        r"declares 2000000000 'vertex' records \(24\.0 GB at 12 bytes each\) but the file holds 1\d\d bytes \(12 bytes after its header\)",
    ),
    "ascii.ply": (ply("ascii", 2_000_000_000, data=b"0 0 0\n"), r"declares 2000000000 'vertex' records \(6000000000 values, at least 12\.0 GB as text\)"),
    "faces.ply": (ply("binary_big_endian", 1, 3_000_000, bytes(12 + 13)), r"declares 3000000 'face' records \(3\.0 MB at 1 bytes each\)"),
    # OFF: the counts line over the cap; counts under it that the file cannot hold are meshio's to refuse
    "counts.off": (b"OFF\n# a comment\n2000000000 1 0\n0 0 0\n", rf"has 2000000000 vertices, more than the limit of \d+ {RAISE}"),
    "short.off": (b"OFF\n1000 2000 0\n0 0 0\n", r"not a readable mesh file \(ValueError: cannot reshape array of size 3 into shape \(1000,3\)\)"),
    # STL: neither a consistent binary file nor ASCII; trimesh finds no triangles (no check of rotflow's)
    "count.stl": (bytes(80) + struct.pack("<I", 2_000_000_000), r"has no triangles \(empty or truncated file\)$"),
    # numpy
    "shape.npy": (npy_header((2_000_000_000, 3)) + bytes(48), r"declares an array of shape \(2000000000, 3\) \(48\.0 GB of float64\) but the file holds 176 bytes \(48 bytes after its header\)"),
}


@pytest.mark.parametrize("name", sorted(HOSTILE))
def test_declared_counts_beyond_the_file_are_refused(tmp_path, name):
    content, pattern = HOSTILE[name]
    path = tmp_path / name
    path.write_bytes(content)
    refused(path, pattern)


def test_npz_member_size_must_match_its_header(tmp_path):
    path = npz_bomb(tmp_path / "lie.npz", rows=1 << 20, declared_rows=1 << 30)
    refused(path, r"array 'points' declares shape \(1073741824, 2\) of float64 \(17179869184 bytes\) but the archive stores 16777216 bytes for it; corrupt")


# --- over the cap ------------------------------------------------------------------------------


@pytest.mark.parametrize("fmt", suffixes(holds="mesh"))
def test_meshes_over_the_cap_are_refused_in_every_format(tmp_path, bent, fmt):
    path = tmp_path / f"m{fmt}"
    write_shape(path, bent)
    count = 2940 if fmt == ".stl" else 492  # STL: 3 corners a triangle
    with vertex_cap(100):
        refused(path, rf"has {count} vertices.*, more than the limit of 100 {RAISE}")
    with vertex_cap(count):  # at the cap exactly: read as before
        back = read_shape(path)
    assert len(back.points) == count


@pytest.mark.parametrize("fmt", CURVE_FORMATS)
def test_curves_over_the_cap_are_refused(tmp_path, fmt, monkeypatch):
    path = tmp_path / f"c{fmt}"
    write_shape(path, Shape(shapes.ellipse(50)))
    monkeypatch.setenv("ROTFLOW_MAX_VERTICES", "49")
    refused(path, rf"has 50 vertices, more than the limit of 49 {RAISE}")
    monkeypatch.setenv("ROTFLOW_MAX_VERTICES", "50")
    assert len(read_shape(path).points) == 50


def test_text_rows_counted_without_header_comments_or_blank_lines(tmp_path):
    path = tmp_path / "c.csv"
    path.write_bytes(b"x,y\n# a comment\n0,0\n\n1,0\r\n\r\n0,1\n")
    with vertex_cap(3):
        assert read_shape(path).points.shape == (3, 2)
    with vertex_cap(2):
        refused(path, rf"has 3 vertices, more than the limit of 2 {RAISE}")


def test_faces_and_cells_over_their_cap(tmp_path):
    faces = 1029  # 4 x 1 + 1024 + 1
    path = tmp_path / "f.ply"
    path.write_bytes(ply("ascii", 1, faces, b"0 0 0\n" + b"3 0 0 0\n" * faces))
    with vertex_cap(1):
        refused(path, rf"has 1029 faces, more than the limit of 1028 \(4 x the vertex limit \+ 1024; raise it with")
    path = tmp_path / "c.vtk"
    path.write_bytes(VTK42 + b"ASCII\nDATASET POLYDATA\nPOINTS 1 float\n0 0 0\nPOLYGONS 1029 4116\n" + b"3 0 0 0\n" * faces)
    with vertex_cap(1):
        refused(path, r"has 1029 polygons, more than the limit of 1028")
    path = tmp_path / "o.obj"
    path.write_bytes(b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    with vertex_cap(2):
        refused(path, rf"has 3 vertices, more than the limit of 2 {RAISE}")


def test_obj_faces_separated_by_tabs_are_counted_before_reading(tmp_path, monkeypatch):
    """OBJ lines separated by a tab count as much as by a space (faces "f\\t" only, and a mix of both), and the
    count refuses the file before meshio reads it."""
    import meshio

    monkeypatch.setattr(meshio, "read", lambda *a, **k: pytest.fail("meshio read a file over the face cap"))
    path = tmp_path / "tabs.obj"
    for body in (b"f\t1 1 1\n" * 1029, b"f\t1 1 1\n" * 600 + b"f 1 1 1\n" * 429):
        path.write_bytes(b"v 0 0 0\n" + body)
        with vertex_cap(1):
            refused(path, r"has 1029 faces, more than the limit of 1028")


# --- decompression bombs ----------------------------------------------------------------------


def test_npz_zip_bomb_refused_before_decompressing(tmp_path):
    path = npz_bomb(tmp_path / "bomb.npz", rows=100 << 20)  # 1.7 GB of zeros in 1.6 MB
    assert path.stat().st_size < 2 << 20
    refused(path, rf"has 104857600 vertices, more than the limit of 10000000 {RAISE}")


def test_gii_gz_bomb_refused_without_materialising_it(tmp_path):
    path = gii_gz_bomb(tmp_path / "bomb.gii.gz", 5)  # 84 MB of XML in 80 kB
    with vertex_cap(100):  # 64 MB + 200 bytes a vertex
        refused(path, rf"decompresses to more than 67\.1 MB, more than a surface within the limit of 100 vertices needs {RAISE}")
    with vertex_cap(200_000):  # 107 MB: the same file is a (padded) surface
        assert read_shape(path).points.shape == (1, 3)


def test_gzip_base64_data_beyond_their_dims_are_refused(tmp_path):
    path = gii_b64gz_bomb(tmp_path / "bomb.gii", 4)  # 12 bytes declared, 64 MB inside
    refused(path, r"DataArray 0 declares 1 x 3 values of float32 \(12 bytes\) but its compressed data expand to more; corrupt, or a decompression bomb")


def test_gifti_dims_checked_against_the_cap_and_the_data(tmp_path):
    path = tmp_path / "big.gii"
    path.write_bytes(gifti({"dim0": 2, "data": "0 0 0 1 1 1"}))
    with vertex_cap(1):
        refused(path, rf"has 2 vertices, more than the limit of 1 {RAISE}")
    path.write_bytes(gifti({"dim0": 1000}))
    refused(path, r"DataArray 0 declares 1000 x 3 values of float32 but its data hold 5 bytes of text; truncated or corrupt")
    path.write_bytes(gifti({"encoding": "Base64Binary", "dim0": 1000, "data": "AAAAAAAAAAAAAAAA"}))
    refused(path, r"DataArray 0 declares 1000 x 3 values of float32 \(12\.0 kB\) but its data hold 12 bytes")
    path.write_bytes(gifti({"dim0": -1}))
    refused(path, r"DataArray 0 declares a negative dimension \(-1, 3\)")
    path.write_bytes(gifti({"dtype": "COMPLEX64"}))
    refused(path, r"DataArray 0 holds complex numbers; coordinates must be real")


# --- GIfTI external data files: never read --------------------------------------------------


@pytest.fixture
def secret(tmp_path):
    """A file beside the test folder that a hostile GIfTI points at, and a log of what is opened."""
    path = tmp_path.parent / f"{tmp_path.name}-secret.bin"
    path.write_bytes(np.array([11.5, 22.5, 33.5, 44.5], dtype="<f4").tobytes())
    opened = []
    _AUDIT.append(opened)
    yield path
    _AUDIT.remove(opened)
    path.unlink()
    assert not [p for p in opened if "secret" in p], f"opened {opened}"


_AUDIT: list = []


def _audit(event, args):
    if event == "open" and _AUDIT and isinstance(args[0], (str, bytes, os.PathLike)):
        _AUDIT[-1].append(os.fsdecode(args[0]))


sys.addaudithook(_audit)


@pytest.mark.parametrize("how", ["absolute", "relative", "empty-name"])
def test_gifti_external_file_is_never_read(tmp_path, secret, how):
    name = {"absolute": str(secret), "relative": f"../{secret.name}", "empty-name": ""}[how]
    path = tmp_path / "ext.gii"
    path.write_bytes(gifti({"encoding": "ExternalFileBinary", "ext": name, "offset": "0", "data": ""}))
    message = refused(path, r"DataArray 0 uses an external data file \(.*\); rotflow reads only the files it is given")
    assert (f"ExternalFileName={name})" if name else "Encoding=ExternalFileBinary)") in message
    # nibabel itself, parsing from memory as rotflow has it do, refuses to follow the name
    import nibabel as nib

    with pytest.raises(Exception, match="ExternalFileBinary is not supported when loading from in-memory XML"):
        nib.gifti.GiftiImage.from_bytes(path.read_bytes())


@pytest.mark.filterwarnings("ignore:loadtxt")  # nibabel skips the entity, leaving no data
def test_gifti_external_entity_is_never_read(tmp_path, secret):
    path = tmp_path / "xxe.gii"
    doctype = f'<!DOCTYPE GIFTI [<!ENTITY x SYSTEM "file://{secret}">]>'
    path.write_bytes(gifti({"data": "&x;"}, doctype=doctype))
    with pytest.raises(ShapeFileError) as info:
        read_shape(path)
    assert "11.5" not in str(info.value)


# --- arrays: real numbers, integer faces, corrupt archives -------------------------------------


def test_quads_split_into_triangles_count_twice_for_the_face_cap(tmp_path):
    """An OBJ of 600 quads passes the header's count (600 face lines, under 4 x 4 + 1024 = 1040 with the
    cap at its 4 vertices) but is 1200 triangles once read: refused."""
    path = tmp_path / "quads.obj"
    path.write_text("v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n" + "f 1 2 3 4\n" * 600)
    assert read_shape(path).faces.shape == (1200, 3)
    with vertex_cap(4):
        refused(path, r"has 1200 faces, more than the limit of 1040")


def test_a_scalar_npy_counts_as_one_vertex_for_the_cap(tmp_path):
    """A 0-d array's header passes a vertex cap of 1 (one value) and is refused for its shape; a (1, 3)
    array is read under that cap, a (2, 3) one is over it."""
    np.save(tmp_path / "scalar.npy", np.array(1.5))
    np.save(tmp_path / "one.npy", np.zeros((1, 3)))
    np.save(tmp_path / "two.npy", np.zeros((2, 3)))
    with vertex_cap(1):
        refused(tmp_path / "scalar.npy", r"expected rows of 2 or 3 coordinates, got an array of shape \(\)")
        assert read_shape(tmp_path / "one.npy").points.shape == (1, 3)
        refused(tmp_path / "two.npy", r"has 2 vertices, more than the limit of 1")


def test_npy_and_npz_refuse_complex_and_non_numeric(tmp_path):
    np.save(tmp_path / "c.npy", np.ones((4, 3), dtype=complex))
    refused(tmp_path / "c.npy", r"holds complex numbers; coordinates must be real")
    np.save(tmp_path / "b.npy", np.ones((4, 3), dtype=bool))
    refused(tmp_path / "b.npy", r"holds non-numeric values \(dtype bool\)")
    np.save(tmp_path / "s.npy", np.array([["a", "b"]] * 3))
    refused(tmp_path / "s.npy", r"holds non-numeric values \(dtype <U1\)")
    np.save(tmp_path / "o.npy", np.array([[1, None]] * 3, dtype=object), allow_pickle=True)
    refused(tmp_path / "o.npy", r"holds Python objects, not numbers")
    np.savez(tmp_path / "c.npz", points=np.ones((4, 3), dtype=np.complex64))
    refused(tmp_path / "c.npz", r"array 'points' holds complex numbers; coordinates must be real")
    np.savez(tmp_path / "f.npz", points=np.ones((4, 3)), faces=np.ones((1, 3), dtype=complex))
    refused(tmp_path / "f.npz", r"array 'faces' holds complex numbers; faces must be real")
    np.savez(tmp_path / "k.npz", points=np.ones((4, 3)), closed=np.array("False"))
    refused(tmp_path / "k.npz", r"array 'closed' must be one true or false value; got dtype <U5")


def test_npz_faces_must_be_whole_numbers(tmp_path, bent):
    faces = bent.faces.astype(np.float64)
    np.savez(tmp_path / "whole.npz", points=bent.points, faces=faces)
    np.testing.assert_array_equal(read_shape(tmp_path / "whole.npz").faces, bent.faces)
    faces[3, 1] = 0.5
    np.savez(tmp_path / "half.npz", points=bent.points, faces=faces)
    refused(tmp_path / "half.npz", r"faces must be integers; got 0\.5 at face 3$")
    faces[3, 1] = np.nan
    np.savez(tmp_path / "nan.npz", points=bent.points, faces=faces)
    refused(tmp_path / "nan.npz", r"faces must be integers; got nan at face 3$")
    np.savez(tmp_path / "bool.npz", points=bent.points, faces=np.ones((2, 3), dtype=bool))
    refused(tmp_path / "bool.npz", r"array 'faces' holds booleans; faces must be integers")


@pytest.mark.parametrize(
    "content, pattern",
    [
        (b"PK\x03\x04 not really a zip", r"not a readable \.npz archive \(BadZipFile: File is not a zip file\)"),
        (npy_header((2, 2)) + bytes(32), r"not a readable \.npz archive \(BadZipFile"),  # a .npy named .npz
        ("cut", r"not a readable \.npz archive"),
        ("crc", r"not a readable \.npz archive \(BadZipFile: Bad CRC-32"),
    ],
)
def test_corrupt_npz_is_a_shape_file_error(tmp_path, bent, content, pattern):
    path = tmp_path / "bad.npz"
    if isinstance(content, bytes):
        path.write_bytes(content)
    else:
        buf = io.BytesIO()
        np.savez(buf, points=bent.points)
        data = bytearray(buf.getvalue())
        if content == "cut":
            data = data[: len(data) // 2]
        else:
            data[200] ^= 0xFF  # inside the stored points: the CRC no longer matches
        path.write_bytes(bytes(data))
    refused(path, pattern)


def test_unexpected_reader_errors_become_shape_file_errors(tmp_path, monkeypatch):
    import dataclasses
    import sys

    registry = sys.modules["rotflow.io.formats"]._REGISTRY
    npy = find("p.npy", "shape")
    path = tmp_path / "p.npy"
    np.save(path, np.ones((3, 3)))
    for exc in (RuntimeError("library bug"), SystemExit(3), RecursionError()):

        def boom(p, exc=exc):
            raise exc

        monkeypatch.setitem(registry, "npy", dataclasses.replace(npy, reader=boom))
        refused(path, rf"not a readable \.npy file \({type(exc).__name__}")

    def interrupt(p):
        raise KeyboardInterrupt

    monkeypatch.setitem(registry, "npy", dataclasses.replace(npy, reader=interrupt))
    with pytest.raises(KeyboardInterrupt):
        read_shape(path)


# --- bounded memory: the hostile files, read in a child capped at 1.5 GB of address space ------

CHILD = r"""
import json, resource, sys
resource.setrlimit(resource.RLIMIT_AS, (1536 << 20, 1536 << 20))
from rotflow.io import read_shape
out = {}
for path in sys.argv[1:]:
    try:
        s = read_shape(path)
        out[path] = "read " + str(s.points.shape)
    except Exception as exc:
        out[path] = f"{type(exc).__name__}: {exc}"
# VmHWM is this process's own peak; ru_maxrss would include the parent's, kept across exec
peak = [int(line.split()[1]) for line in open("/proc/self/status") if line.startswith("VmHWM:")][0]
print(json.dumps({"results": out, "peak_kb": peak}))
"""


def test_hostile_files_are_refused_in_bounded_memory(tmp_path):
    files = {}
    for name in ("points-binary.vtk", "points-ascii.vtk", "offsets-5.1.vtk", "field.vtk", "points-base64.vtp", "binary.ply", "counts.off", "short.off", "shape.npy"):
        (tmp_path / name).write_bytes(HOSTILE[name][0])
        files[tmp_path / name] = HOSTILE[name][1]
    files[npz_bomb(tmp_path / "bomb.npz", rows=100 << 20)] = r"has 104857600 vertices"  # 1.7 GB inside
    files[gii_b64gz_bomb(tmp_path / "bomb.gii", 100)] = r"compressed data expand to more"  # 1.7 GB inside 2.2 MB
    files[gii_gz_bomb(tmp_path / "bomb.gii.gz", 128)] = r"decompresses to more than 64 times its 2\.1 MB"  # 2.1 GB inside 2.1 MB
    env = {**os.environ, "ROTFLOW_MAX_VERTICES": "1000000"}  # the .gii.gz budget: 267 MB
    run = subprocess.run([sys.executable, "-c", CHILD, *map(str, files)], capture_output=True, text=True, env=env, timeout=300)
    assert run.returncode == 0, run.stderr[-2000:]
    report = json.loads(run.stdout)
    for path, pattern in files.items():
        message = report["results"][str(path)]
        assert message.startswith("ShapeFileError: ") and re.search(pattern, message), message
    assert report["peak_kb"] < 400_000, report["peak_kb"]  # Python, numpy and nibabel take about 150 MB


# --- real files still read, exactly -------------------------------------------------------


@pytest.mark.parametrize("path", BENT, ids=lambda p: p.name)
def test_real_samples_still_read_as_the_library_reads_them(path):
    import pyvista as pv

    from rotflow.io.vtk import check_legacy

    check_legacy(path, path.stat().st_size)  # what load_polydata runs before VTK reads
    shape = read_shape(path)
    mesh = pv.read(str(path))
    np.testing.assert_array_equal(shape.points, np.asarray(mesh.points, dtype=np.float64))
    assert shape.points.shape == (492, 3) and shape.faces.shape == (980, 3)


@pytest.mark.parametrize("fmt", suffixes("shape"))
def test_round_trips_pass_the_header_checks_and_read_identically(tmp_path, bent, fmt):
    fr = np.broadcast_to(np.eye(3), (492, 3, 3)).reshape(492, 9).copy()
    shape = Shape(bent.points, bent.faces, True, {"frames": fr})
    if fmt in CURVE_FORMATS:
        shape = Shape(shapes.bladder(40) * np.pi, None, False)
    path = tmp_path / f"s{fmt}"
    write_shape(path, shape)
    guard = find(path, "shape").guard
    if guard is not None:  # the check each reader runs first (VTK and GIfTI: inside the reader)
        guard(path, path.stat().st_size)
    back = read_shape(path, closed=False if shape.faces is None else None)
    expected = shape.points[shape.faces].reshape(-1, 3) if fmt == ".stl" else shape.points
    np.testing.assert_array_equal(back.points, expected)
    if fmt in (".vtk", ".vtp", ".npz") and shape.faces is not None:
        np.testing.assert_array_equal(back.frames(), fr.reshape(492, 3, 3))


@pytest.mark.parametrize("fmt", [".vtk", ".vtp"])
def test_ascii_vtk_with_point_data_reads(tmp_path, bent, fmt):
    from rotflow.io.vtk import polydata

    fr = np.arange(492 * 9, dtype=np.float64).reshape(492, 9)
    path = tmp_path / f"a{fmt}"
    polydata(Shape(bent.points, bent.faces, True, {"frames": fr})).save(str(path), binary=False)  # VTK's own ASCII writer
    back = read_shape(path)
    import pyvista as pv

    np.testing.assert_array_equal(back.points, pv.read(str(path)).points)  # legacy ASCII keeps 11 digits
    np.testing.assert_allclose(back.points, bent.points, rtol=1e-9)
    np.testing.assert_array_equal(back.point_data["frames"], fr)


def test_gii_gz_far_past_any_surface_ratio_is_refused_early(tmp_path):
    path = gii_gz_bomb(tmp_path / "bomb.gii.gz", 8)  # far more than 64 times its size, past 128 MB
    with vertex_cap(1_000_000):  # the cap alone would let 264 MB through
        refused(path, r"decompresses to more than 64 times its .*; a surface does not compress that well")


# -- structure VTK trusts and walks unchecked (found by tests/test_fuzz.py: segfaults, aborts) ------

def test_a_cell_count_past_its_list_is_refused(tmp_path):
    text = BENT[0].read_text()
    head, rest = text.split("POLYGONS", 1)
    line, body = rest.split("\n", 1)
    bad = tmp_path / "count.vtk"  # the second triangle claims 3000009 vertices (VTK read far past the list)
    bad.write_text(head + "POLYGONS" + line + "\n" + body.replace("\n3 ", "\n3000009 ", 1))
    refused(bad, r"polygons: a cell at value \d+ claims 3000009 vertices, past the 3920 values declared; corrupt")
    short = tmp_path / "fill.vtk"  # counts that end before the declared size
    short.write_text(head + "POLYGONS" + line + "\n" + body.replace("\n3 ", "\n2 ", 1))
    with pytest.raises(ShapeFileError, match="polygons: "):
        read_shape(short)


def test_binary_51_offsets_must_rise_from_zero_to_the_connectivity(tmp_path):
    good = tmp_path / "good.vtk"
    bent = read_shape(BENT[0])
    write_shape(good, Shape(bent.points, bent.faces))  # binary 5.1 (no older input version to keep): OFFSETS / CONNECTIVITY, int64 big-endian
    data = bytearray(good.read_bytes())
    at = data.index(b"OFFSETS")
    start = data.index(b"\n", at) + 1
    data[start + 8 * 5:start + 8 * 6] = struct.pack(">q", 10**6)  # one offset far past the rest
    bad = tmp_path / "offsets.vtk"
    bad.write_bytes(bytes(data))
    refused(bad, r"polygons: offsets must rise from 0 to the 2940 connectivity values; corrupt")  # 980 triangles
    assert read_shape(good).points.shape == (492, 3)


def test_compressed_vtp_block_headers_must_describe_the_array(tmp_path):
    import pyvista as pv

    mesh = pv.read(BENT[0])
    path = tmp_path / "z.vtp"
    mesh.save(path)  # pyvista's default: zlib-compressed inline base64 blocks
    assert read_shape(path).points.shape == (492, 3)
    text = path.read_text()
    at = text.index('Name="Points"')
    start = text.index(">", at) + 1
    blob = text[start:text.index("<", start)].strip()
    header = bytearray(base64.b64decode(blob[:16]))
    header[8:12] = struct.pack("<I", 8)  # its one block now holds 8 bytes, not the 492 points
    bad = tmp_path / "bad.vtp"
    bad.write_text(text.replace(blob[:16], base64.b64encode(bytes(header)).decode(), 1))
    refused(bad, r"the compressed data of 492 points declare \d+ bytes in 1 blocks .* but the array needs \d+ bytes")


@pytest.mark.parametrize("version", [b"-5.1", b"9223372036854775808", b"9.0", b"five"])
def test_a_mangled_version_line_is_refused_before_vtk_parses_it(tmp_path, version):
    data = BENT[0].read_bytes()
    bad = tmp_path / "v.vtk"  # VTK crashed (SIGSEGV) on "-5.1" and on a huge version number
    bad.write_bytes(data.replace(b"Version 4.2", b"Version " + version, 1))
    refused(bad, r"not a legacy VTK file|rotflow reads legacy VTK files of versions 1\.0 to 5\.1")


def test_triangle_leaders_do_not_excuse_a_list_of_the_wrong_length(tmp_path):
    """Both cells begin with 3, but 7 values cannot hold two triangles: not the triangles' fast path."""
    path = tmp_path / "cells.vtk"
    path.write_bytes(VTK42 + b"ASCII\nDATASET POLYDATA\nPOINTS 1 float\n0 0 0\nPOLYGONS 2 7\n3 0 0 0\n3 0 0\n")
    refused(path, r"polygons: a cell at value 4 claims 3 vertices, past the 7 values declared; corrupt$")


@pytest.mark.parametrize("eol", [b"\n", b"\r\n", b"\t"])
def test_ascii_values_one_a_line_are_counted_and_polygons_fanned(tmp_path, eol):
    """Values separated by line ends (or tabs) only, no spaces: every one counts towards its block; a quad
    beside a triangle is split into two triangles around its first vertex."""
    values = [0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0]
    path = tmp_path / "lines.vtk"
    path.write_bytes(VTK42 + b"ASCII\nDATASET POLYDATA\nPOINTS 4 float\n" + eol.join(b"%d" % v for v in values)
                     + b"\nPOLYGONS 2 9\n" + eol.join(b"4 0 1 2 3 3 0 1 2".split()) + b"\n")
    shape = read_shape(path)
    assert shape.points.tolist() == np.reshape(values, (4, 3)).tolist()
    assert shape.faces.tolist() == [[0, 1, 2], [0, 2, 3], [0, 1, 2]]


def test_structured_dimensions_over_the_cap_are_refused_before_vtk_allocates(tmp_path):
    path = tmp_path / "grid.vtk"
    path.write_bytes(VTK42 + b"BINARY\nDATASET STRUCTURED_POINTS\nDIMENSIONS 100000 100000 3\n")
    refused(path, rf"has 30000000000 vertices, more than the limit of {MAX_VERTICES} {RAISE}$")


def test_a_binary_stl_is_refused_by_its_header_count(tmp_path):
    """The count after the 80-byte header, when the file's size agrees with it, is checked before trimesh reads."""
    path = tmp_path / "b.stl"
    triangle = struct.pack("<12fH", *np.arange(12.0), 0)
    path.write_bytes(bytes(80) + struct.pack("<I", 10) + triangle * 10)
    assert read_shape(path).points.shape == (30, 3)
    with vertex_cap(20):
        refused(path, rf"has 30 vertices \(10 triangles of 3 corners\), more than the limit of 20 {RAISE}$")
