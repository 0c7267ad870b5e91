"""Legacy .vtk outputs keep the version and the encoding of the input (3D Slicer writes 4.2; VTK's
default is 5.1), read back with VTK; both encodings keep every bit of the float64 positions (ASCII
with 17 significant digits; tests/test_cli_encoding.py covers --ascii and --binary)."""

from __future__ import annotations

import numpy as np
import pytest

from conftest import DATA
from rotflow import flow_between
from rotflow.cli.main import main
from rotflow.io import read_shape, write_shape

A = DATA / "bent" / "g01_bent00.vtk"  # version 4.2, ASCII
B = DATA / "bent" / "g01_bent05.vtk"


def _head(path) -> list[bytes]:
    return path.read_bytes()[:200].split(b"\n")[:3]


@pytest.mark.parametrize("binary", [False, True])
def test_frames_are_written_in_the_input_s_version_and_encoding(tmp_path, binary, capsys):
    src = tmp_path / "a.vtk"
    from rotflow.io.vtk import polydata, save_polydata

    a = read_shape(A)
    save_polydata(polydata(a), src, binary=binary, version_42=True)  # a 4.2 input in each encoding
    assert _head(src)[0] == b"# vtk DataFile Version 4.2"
    out = tmp_path / "frames"
    assert main(["interpolate", str(src), str(B), "-o", str(out), "--steps", "3", "-q"]) == 0, capsys.readouterr().err
    frame = next(out.glob("*_001.vtk"))
    head = _head(frame)
    assert head[0] == b"# vtk DataFile Version 4.2" and head[2] == (b"BINARY" if binary else b"ASCII")
    got = read_shape(frame)
    s = read_shape(src)
    flow = flow_between(s.points, read_shape(B).points, faces=s.faces)
    # every bit kept; the series is evaluated incrementally, the API call directly: rounding
    np.testing.assert_allclose(got.points, flow.positions(0.5), rtol=0, atol=1e-13 * np.abs(a.points).max())
    np.testing.assert_array_equal(got.faces, a.faces)


def test_a_shape_of_no_legacy_file_is_written_as_vtk_5_1_binary(tmp_path):
    from rotflow import shapes
    from rotflow.io import Shape

    path = tmp_path / "s.vtk"
    write_shape(path, Shape(*shapes.icosphere(0)))
    head = _head(path)
    assert head[0] == b"# vtk DataFile Version 5.1" and head[2] == b"BINARY"
