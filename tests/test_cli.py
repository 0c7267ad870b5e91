"""The rotflow command: real files in, every output form out, bad input refused with exit code 2."""

import json
import shutil
import sys

import numpy as np
import pytest

from rotflow import flow_between
from rotflow.cli.main import build_parser, main
from rotflow.io import read_shape, write_shape
from conftest import DATA

A = str(DATA / "bent" / "g01_bent00.vtk")
B = str(DATA / "bent" / "g01_bent05.vtk")


def run(argv, capsys):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def test_demo_writes_pictures_and_prints_table(tmp_path, capsys, monkeypatch):
    code, out, err = run(["demo", "-o", tmp_path / "demo"], capsys)
    assert code == 0, err
    rows = {tuple(line.split()[:2]): line.split()[2:] for line in out.splitlines() if line.startswith(("similar", "bent", "congruent", "mrep"))}
    assert len(rows) == 10
    # the congruent pair turned by 160 degrees: rotational keeps shape (FA 0), the straight line does not
    assert float(rows[("congruent-3d", "rotational")][0]) < 1e-4
    assert float(rows[("congruent-3d", "straight")][0]) > 0.5
    names = sorted(p.name for p in (tmp_path / "demo").iterdir() if p.name != ".rotflow-output.json")
    for ex in ("similar-2d", "bent-ellipse-2d", "congruent-3d", "bent-surface-3d", "mrep"):
        for ext in (".png", ".gif", ".html"):
            assert f"{ex}{ext}" in names
    summary = json.loads((tmp_path / "demo" / "summary.json").read_text())
    assert summary["congruent-3d"]["rotational"]["folds"] == 0
    # run again: refused without --force, replaced with it (by a demo cut to its first example, so that
    # the folder then holds exactly that example's outputs)
    code, _, err = run(["demo", "-o", tmp_path / "demo", "-q"], capsys)
    assert code == 2 and "--force" in err
    import rotflow.cli.demo
    import rotflow.examples

    first = rotflow.examples.example_pairs()[:1]
    monkeypatch.setattr(rotflow.examples, "example_pairs", lambda: first)
    monkeypatch.setattr(rotflow.cli.demo, "_demo_mrep", lambda tmp, times, results: None)
    assert run(["demo", "-o", tmp_path / "demo", "-q", "--force"], capsys)[0] == 0
    names = sorted(p.name for p in (tmp_path / "demo").iterdir() if p.name != ".rotflow-output.json")
    assert names == sorted([f"{first[0].name}{ext}" for ext in (".png", "-centres.png", ".gif", ".html")] + ["summary.json"])
    assert list(json.loads((tmp_path / "demo" / "summary.json").read_text())) == [first[0].name, "rotflow"]


def test_help_of_every_command(capsys):
    parser = build_parser()
    for cmd in ("demo", "interpolate", "compare", "view"):
        with pytest.raises(SystemExit) as info:
            parser.parse_args([cmd, "--help"])
        assert info.value.code == 0
        text = capsys.readouterr().out
        assert "--quiet" in text
        if cmd != "demo":
            for opt in ("--steps", "--times", "--frames", "--align", "--key"):
                assert opt in text
    assert main([]) == 2  # bare rotflow: a usage error, exit 2, the usage on stderr
    captured = capsys.readouterr()
    assert captured.out == "" and "usage: rotflow" in captured.err and "rotflow: error: a command is needed" in captured.err


def test_interpolate_npz_equals_python_api(tmp_path, capsys):
    out = tmp_path / "series.npz"
    code, _, err = run(["interpolate", A, B, "-o", out, "--steps", "7", "-q"], capsys)
    assert code == 0, err
    a, b = read_shape(A), read_shape(B)
    flow = flow_between(a.points, b.points, faces=a.faces)
    t = np.arange(7) / 6  # the grid of --steps: k / (steps - 1), each the nearest double to its decimal
    with np.load(out) as z:
        np.testing.assert_array_equal(z["times"], t)
        np.testing.assert_array_equal(z["positions"], flow.positions(t))
        np.testing.assert_array_equal(z["frames"], flow.frames(t))
        np.testing.assert_array_equal(z["faces"], a.faces)


def test_interpolate_pvd_opens_in_vtk_with_time_values(tmp_path, capsys):
    import pyvista as pv

    out = tmp_path / "series.pvd"
    assert run(["interpolate", A, B, "-o", out, "--times", "0,0.25,0.5,1", "-q"], capsys)[0] == 0
    reader = pv.get_reader(str(out))
    np.testing.assert_allclose(reader.time_values, [0, 0.25, 0.5, 1])
    a, b = read_shape(A), read_shape(B)
    expected = flow_between(a.points, b.points, faces=a.faces).positions(0.5)
    reader.set_active_time_value(0.5)
    block = reader.read()
    mesh = block[0] if isinstance(block, pv.MultiBlock) else block
    np.testing.assert_array_equal(np.asarray(mesh.points), expected)
    np.testing.assert_array_equal(mesh.faces.reshape(-1, 4)[:, 1:], a.faces)


@pytest.mark.parametrize("fmt", [None, "ply", ".obj", ".gii", ".vtp"])
def test_interpolate_folder_in_input_format_or_format(tmp_path, capsys, fmt):
    out = tmp_path / "frames"
    args = ["interpolate", A, B, "-o", out, "--steps", "3", "-q"] + (["--format", fmt] if fmt else [])
    assert run(args, capsys)[0] == 0
    ext = "." + (fmt or "vtk").lstrip(".")
    files = sorted(p.name for p in out.iterdir() if p.name != ".rotflow-output.json")
    named = ".surf.gii" if ext == ".gii" else ext  # GIfTI frames are named as surfaces
    assert files == [f"g01_bent00_{k:03d}{named}" for k in range(3)] + ["times.csv"]
    mid = read_shape(out / f"g01_bent00_001{named}")
    a, b = read_shape(A), read_shape(B)
    flow = flow_between(a.points, b.points, faces=a.faces)
    # the files hold exactly what the API gives for the same times (evenly spaced times are
    # evaluated incrementally, so t = 0.5 of the sequence agrees with positions(0.5) to 1e-14)
    expected = flow.positions(np.linspace(0, 1, 3))[1]
    np.testing.assert_allclose(mid.points, expected, rtol=0, atol=1e-5 if ext == ".gii" else 0)
    np.testing.assert_allclose(mid.points, flow.positions(0.5), rtol=0, atol=1e-5 if ext == ".gii" else 1e-12 * np.abs(expected).max())
    np.testing.assert_array_equal(mid.faces, a.faces)


@pytest.mark.parametrize("suffix", [".gif", ".mp4", ".html", ".png"])
def test_interpolate_pictures_animations_viewer(tmp_path, capsys, suffix):
    out = tmp_path / f"anim{suffix}"
    code, _, err = run(["interpolate", A, B, "-o", out, "--steps", "5", "--method", "both", "-q"], capsys)
    assert code == 0, err
    data = out.read_bytes()
    assert len(data) > 1000
    magic = {".gif": b"GIF8", ".png": b"\x89PNG", ".html": b"<html"}
    if suffix == ".mp4":
        assert data[4:8] == b"ftyp"
    else:
        assert magic[suffix] in data[:200]


def test_2d_curves_and_keys_and_align(tmp_path, capsys):
    from rotflow import shapes
    from rotflow.io import Shape

    e = shapes.ellipse(40)
    write_shape(tmp_path / "a.csv", Shape(shapes.bend(e, 0.4)))
    write_shape(tmp_path / "b.csv", Shape(shapes.bend(e, -0.4) + [5, 0]))
    write_shape(tmp_path / "k.csv", Shape(e + [2.5, 0]))
    out = tmp_path / "o.npz"
    code, _, err = run(["interpolate", tmp_path / "a.csv", tmp_path / "b.csv", "--key", f"{tmp_path / 'k.csv'}@0.5",
                        "--align", "translate", "-o", out, "--steps", "5", "-q"], capsys)
    assert code == 0, err
    with np.load(out) as z:
        np.testing.assert_allclose(z["positions"][2], e + [2.5, 0], atol=1e-12)
        assert bool(z["closed"])
    code, out_txt, _ = run(["compare", tmp_path / "a.csv", tmp_path / "b.csv", "--json"], capsys)
    rows = json.loads(out_txt)["metrics"]
    assert set(rows) == {"rotational", "straight"}
    assert rows["rotational"]["size_dev"] < rows["straight"]["size_dev"]


def test_compare_table_holds_the_metrics_of_the_flows(capsys):
    """Each row of the printed table is metrics.summarize of the flow the Python API builds."""
    from rotflow.metrics import summarize

    code, out, _ = run(["compare", A, B], capsys)
    assert code == 0
    a, b = read_shape(A), read_shape(B)
    rows = {line.split()[1]: [float(x) for x in line.split()[2:]] for line in out.splitlines()
            if line.startswith("g01_bent00 ")}
    assert set(rows) == {"rotational", "straight"}
    for method, printed in rows.items():
        want = summarize(flow_between(a.points, b.points, faces=a.faces, method=method), faces=a.faces)
        expected = [want["max_fa"], want["fa_excess"], want["size_dev"], want["folds"], want["closest"]]
        for got, value, digits in zip(printed, expected, (4, 4, 4, 0, 3)):  # as the table rounds them
            assert abs(got - value) <= 0.5 * 10.0**-digits + 1e-12, (method, printed, expected)


def _assert_refused(tmp_path, capsys, argv, message):
    before = sorted(p.name for p in tmp_path.iterdir())
    code, out, err = run(argv, capsys)
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert message in lines[0], lines[0]
    assert sorted(p.name for p in tmp_path.iterdir()) == before  # nothing written


def test_bad_inputs_exit_2_one_line_nothing_written(tmp_path, capsys):
    from rotflow import shapes
    from rotflow.io import Shape

    bent = read_shape(A)
    small = tmp_path / "small.vtk"
    write_shape(small, Shape(*shapes.icosphere(1)))
    other_faces = tmp_path / "faces.vtk"
    write_shape(other_faces, Shape(bent.points, np.roll(bent.faces, 1, axis=0)))
    nan = tmp_path / "nan.csv"
    nan.write_text("0,0\n1,nan\n2,2\n")
    cut = tmp_path / "cut.vtk"
    cut.write_bytes((DATA / "bent" / "g01_bent00.vtk").read_bytes()[:20000])  # inside POLYGONS
    cut_early = tmp_path / "cut_early.vtk"
    cut_early.write_bytes((DATA / "bent" / "g01_bent00.vtk").read_bytes()[:9000])  # inside POINTS (VTK fills the rest with garbage)
    unknown = tmp_path / "shape.wrl"
    unknown.write_text("#VRML V2.0 utf8\n")
    out = tmp_path / "out.npz"
    _assert_refused(tmp_path, capsys, ["interpolate", A, small, "-o", out], "has 42 vertices but")
    _assert_refused(tmp_path, capsys, ["interpolate", A, other_faces, "-o", out], "faces differ")
    _assert_refused(tmp_path, capsys, ["interpolate", nan, nan, "-o", out], "non-finite coordinates")
    _assert_refused(tmp_path, capsys, ["interpolate", A, cut, "-o", out], "cut.vtk: declares 980 polygons in 3920 values but holds only 2004 there")
    _assert_refused(tmp_path, capsys, ["interpolate", A, cut_early, "-o", out], "cut_early.vtk: declares 492 points (1476 values) but holds only 1040")
    _assert_refused(tmp_path, capsys, ["interpolate", A, unknown, "-o", out], "unknown file type '.wrl'")
    _assert_refused(tmp_path, capsys, ["interpolate", A, tmp_path / "missing.vtk", "-o", out], "missing.vtk: no such file")
    _assert_refused(tmp_path, capsys, ["interpolate", A, B, "-o", tmp_path / "x.vtk"], "cannot hold a time series")
    _assert_refused(tmp_path, capsys, ["interpolate", A, B, "-o", tmp_path / "x.abc"], "unknown output form")
    _assert_refused(tmp_path, capsys, ["interpolate", A, B, "-o", out, "--times", "0,a"], "--times")
    _assert_refused(tmp_path, capsys, ["interpolate", A, B, "-o", out, "--key", "nothing"], "--key")
    _assert_refused(tmp_path, capsys, ["view", A, B, "-o", tmp_path / "v.png"], "viewer is written as an .html")
    _assert_refused(tmp_path, capsys, ["interpolate", A, B, "-o", out, "--frames", "data"], "needs a point-data array 'frames'")


def test_missing_optional_dependency_names_the_extra(tmp_path, capsys, monkeypatch):
    for name in [m for m in sys.modules if m == "pyvista" or m.startswith("pyvista.")]:
        monkeypatch.delitem(sys.modules, name)
    monkeypatch.setitem(sys.modules, "pyvista", None)  # import pyvista now raises ImportError
    _assert_refused(tmp_path, capsys, ["interpolate", A, B, "-o", tmp_path / "o.npz"], "pip install 'rotflow[io]'")


def test_outputs_are_not_overwritten_and_inputs_never(tmp_path, capsys):
    a = tmp_path / "a.vtk"
    shutil.copy(A, a)
    original = a.read_bytes()
    out = tmp_path / "o.npz"
    assert run(["interpolate", a, B, "-o", out, "-q"], capsys)[0] == 0
    first = out.read_bytes()
    _assert_refused(tmp_path, capsys, ["interpolate", a, B, "-o", out, "--steps", "3"], "exists already; pass --force")
    assert out.read_bytes() == first
    assert run(["interpolate", a, B, "-o", out, "--steps", "3", "--force", "-q"], capsys)[0] == 0
    assert out.read_bytes() != first
    code, _, err = run(["interpolate", a, B, "-o", tmp_path, "--force"], capsys)  # the folder holding an input
    assert code == 2 and "holds an input" in err
    code, _, err = run(["interpolate", a, B, "-o", a, "--force"], capsys)
    assert code == 2
    assert a.read_bytes() == original


def test_failure_midway_leaves_nothing(tmp_path, capsys, monkeypatch):
    import rotflow.io.series as series

    calls = {"n": 0}
    real = series.write_raw

    def flaky(path, shape, **kw):
        calls["n"] += 1
        if calls["n"] == 2:
            raise OSError(28, "No space left on device", str(path))
        return real(path, shape, **kw)

    monkeypatch.setattr(series, "write_raw", flaky)
    code, _, err = run(["interpolate", A, B, "-o", tmp_path / "frames", "--steps", "4"], capsys)
    assert code == 2 and "no space left on device" in err
    assert list(tmp_path.iterdir()) == []


def test_progress_bar_only_on_a_terminal(tmp_path, capsys, monkeypatch):
    code, out, err = run(["interpolate", A, B, "-o", tmp_path / "o.pvd"], capsys)
    assert code == 0 and err == ""  # not a terminal: no bar
    monkeypatch.setattr(sys.stderr, "isatty", lambda: True, raising=False)
    code, out, err = run(["interpolate", A, B, "-o", tmp_path / "p.pvd", "--steps", "30"], capsys)
    assert code == 0 and "frame" in err  # tqdm's bar
    code, out, err = run(["interpolate", A, B, "-o", tmp_path / "q.pvd", "--quiet"], capsys)
    assert code == 0 and err == "" and out == ""


def test_one_time_into_one_shape_file_and_no_stdout_series(tmp_path, capsys, monkeypatch):
    """``--times 0.5 -o mid.vtk`` writes the shape at t = 0.5 (it was refused); ``-o -`` is refused
    by name (it made a folder called '-')."""
    out = tmp_path / "mid.vtk"
    code, _, err = run(["interpolate", A, B, "--times", "0.5", "-o", out, "-q"], capsys)
    assert code == 0, err
    a, b = read_shape(A), read_shape(B)
    flow = flow_between(a.points, b.points, faces=a.faces)
    mid = read_shape(out)
    np.testing.assert_allclose(mid.points, flow.positions(0.5), rtol=0, atol=1e-12 * np.abs(a.points).max())
    np.testing.assert_array_equal(mid.faces, a.faces)
    np.testing.assert_allclose(mid.frames(), flow.frames(0.5), atol=1e-6)  # stored as float32 point data
    _assert_refused(tmp_path, capsys, ["interpolate", A, B, "--times", "0.2,0.5", "-o", tmp_path / "two.vtk"],
                    "cannot hold a time series; give one time")
    monkeypatch.chdir(tmp_path)  # where a folder named '-' would appear
    _assert_refused(tmp_path, capsys, ["interpolate", A, B, "-o", "-"], "-o -: rotflow does not stream")
    assert not (tmp_path / "-").exists()


def test_the_cli_interpolates_the_source_arrays_towards_the_target_and_times_are_short_decimals(tmp_path, capsys):
    """``rotflow interpolate`` hands the target to the series writer: a scalar array the two files
    share is written as (1 - t) a0 + t a1; the steps' times are the decimals they stand for."""
    import pyvista as pv

    from rotflow.io import Shape
    from rotflow.cli.pair import time_grid

    a, b = read_shape(A), read_shape(B)
    n = len(a.points)
    write_shape(tmp_path / "a.vtk", Shape(a.points, a.faces, point_data={"thickness": np.full(n, 2.0)}))
    write_shape(tmp_path / "b.vtk", Shape(b.points, b.faces, point_data={"thickness": np.full(n, 4.0)}))
    out = tmp_path / "s.pvd"
    assert run(["interpolate", tmp_path / "a.vtk", tmp_path / "b.vtk", "-o", out, "--steps", "21", "-q"], capsys)[0] == 0
    assert "0.15" in out.read_text() and "0.15000000000000002" not in out.read_text()
    assert repr(float(time_grid(21)[3])) == "0.15"
    step = pv.read(next((tmp_path / "s").glob("*_003.vtp")))
    np.testing.assert_allclose(np.asarray(step.point_data["thickness"]), 2.0 + 2.0 * 0.15, rtol=1e-6)


def test_irrelevant_output_options_are_refused_and_notes_reach_stderr(tmp_path, capsys):
    """--fps with anything but an animation, --format with anything but a folder: refused by name
    (they were ignored); a format that cannot keep the correspondence (STL) gets a note on stderr."""
    _assert_refused(tmp_path, capsys, ["view", A, B, "-o", tmp_path / "v.html", "--fps", "5"], "--fps: only .gif and .mp4")
    _assert_refused(tmp_path, capsys, ["view", A, B, "-o", tmp_path / "v.html", "--format", ".vtk"], "--format: chooses the file format of a folder")
    _assert_refused(tmp_path, capsys, ["interpolate", A, B, "-o", tmp_path / "s.npz", "--fps", "5"], "--fps: only .gif and .mp4")
    _assert_refused(tmp_path, capsys, ["interpolate", A, B, "-o", tmp_path / "s.pvd", "--format", ".vtp"], "--format: chooses")
    code, _, err = run(["interpolate", A, B, "-o", tmp_path / "frames", "--format", ".stl", "--steps", "3", "-q"], capsys)
    assert code == 0, err
    notes = [line for line in err.splitlines() if line.startswith("rotflow: note: ")]
    assert len(notes) == 1 and "STL stores every triangle's corners separately" in notes[0], err
    assert not [line for line in err.splitlines() if "Warning" in line]  # third-party warnings stay off


@pytest.mark.parametrize("suffix", [".gif", ".mp4"])
def test_animations_report_progress_frame_by_frame(tmp_path, suffix):
    """GIF and MP4, the slowest outputs, move the progress bar once per frame (they did not at all)."""
    from rotflow.cli.outputs import interpolate

    calls = []
    info = interpolate(A, B, tmp_path / f"a{suffix}", steps=5, progress=calls.append)
    assert info["times"] == 5 and calls == [1] * 5
