"""One command-line grammar: --times in both spellings on every command that takes times, --json and
--threads on every command, counts in plain grammar."""

from __future__ import annotations

import argparse
import json

import numpy as np
import pytest

from rotflow import shapes
from rotflow.cli import pair as pipeline
from rotflow.cli.batch import read_manifest
from rotflow.cli.main import build_parser, main
from rotflow.io import Shape, write_shape
from rotflow.notes import plural


def run(argv, capsys):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


@pytest.fixture()
def pair(tmp_path):
    e = shapes.ellipse(24)
    return (write_shape(tmp_path / "a.csv", Shape(e)), write_shape(tmp_path / "b.csv", Shape(shapes.bend(e, 0.4))),
            write_shape(tmp_path / "c.csv", Shape(shapes.bend(e, 0.2))))


def _commands():
    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return sub.choices


def test_every_command_has_json_and_threads_and_times_is_one_definition():
    commands = _commands()
    assert set(commands) >= {"demo", "reproduce", "batch", "interpolate", "compare", "check", "view", "mean",
                             "distances", "modes", "warp"}
    for name, p in commands.items():
        flags = {f for a in p._actions for f in a.option_strings}
        assert {"--json", "--threads"} <= flags, name
        times = [a for a in p._actions if "--times" in a.option_strings]
        if times:  # the one definition: both spellings, the same help everywhere
            assert times[0].nargs == "+" and times[0].help == pipeline.TIMES_OPTION.kwargs["help"], name
    assert {n for n, p in commands.items() if any("--times" in a.option_strings for a in p._actions)} == {
        "interpolate", "compare", "check", "view", "warp"}


def test_times_with_commas_or_spaces_are_the_same_times(pair, tmp_path, capsys):
    a, b, _ = pair
    for k, times in enumerate((["0,0.5,1"], ["0", "0.5", "1"], ["0 0.5 1"], ["0,0.5", "1"])):
        code, out, err = run(["interpolate", a, b, "-o", tmp_path / f"o{k}.npz", "--times", *times], capsys)
        assert code == 0, err
        with np.load(tmp_path / f"o{k}.npz") as z:
            assert z["times"].tolist() == [0.0, 0.5, 1.0]
    docs = []
    for times in (["0,0.25,1"], ["0", "0.25", "1"]):
        code, out, err = run(["compare", a, b, "--json", "--times", *times], capsys)
        assert code == 0, err
        docs.append(json.loads(out))
    assert docs[0] == docs[1] and docs[0]["times"] == 3
    code, out, err = run(["check", a, b, "--json", "--times", "0", "0.5", "1"], capsys)
    assert code == 0 and set(json.loads(out)) == {"rotational", "straight"}
    # a negative first time needs the = form; a word that is not a number is named
    code, out, err = run(["interpolate", a, b, "-o", tmp_path / "neg.npz", "--times=-0.5,0,1"], capsys)
    assert code == 0, err
    code, _, err = run(["interpolate", a, b, "-o", tmp_path / "bad.npz", "--times", "0", "x"], capsys)
    assert code == 2 and "--times: expected numbers separated by commas or spaces, got 'x'" in err
    # times before the files take the files too: the usage error says how to write them
    code, _, err = run(["interpolate", "--times", "0", "1", a, b, "-o", tmp_path / "x.npz"], capsys)
    assert code == 2 and "put it after the files, or write the times with commas" in err


def test_warp_and_a_batch_row_take_both_spellings(tmp_path):
    ns = build_parser().parse_args(["warp", "i.nii.gz", "a.vtk", "b.vtk", "-o", "o.nii.gz", "--times", "0", "0.5,1"])
    assert pipeline.time_grid(11, ns.times).tolist() == [0.0, 0.5, 1.0]
    m = tmp_path / "m.csv"
    m.write_text('source,target,output,options\na.csv,b.csv,ab.npz,--times 0 0.5 1\na.csv,b.csv,ac.npz,"--times 0,0.25,1"\n')
    rows = read_manifest(m)
    assert [pipeline.time_grid(11, r["options"]["times"]).tolist() for r in rows] == [[0.0, 0.5, 1.0], [0.0, 0.25, 1.0]]


def test_json_of_the_writing_commands(pair, tmp_path, capsys):
    a, b, c = pair
    code, out, err = run(["interpolate", a, b, "-o", tmp_path / "o.npz", "--steps", "4", "--json"], capsys)
    assert code == 0, err
    assert json.loads(out) == {"output": str(tmp_path / "o.npz"), "times": 4, "vertices": 24, "kind": "curve"}
    code, out, err = run(["mean", a, b, c, "-o", tmp_path / "mean.csv", "--json"], capsys)
    assert code == 0, err
    doc = json.loads(out)
    assert doc["members"] == 3 and doc["vertices"] == 24 and doc["output"] == str(tmp_path / "mean.csv")
    code, out, err = run(["distances", a, b, c, "-o", tmp_path / "D.csv", "--json"], capsys)
    assert code == 0, err
    doc = json.loads(out)
    d = np.array(doc["matrix"])
    assert d.shape == (3, 3) and np.allclose(d, d.T) and np.all(np.diag(d) == 0) and doc["rho"] > 0
    written = np.genfromtxt(tmp_path / "D.csv", delimiter=",", skip_header=1)[:, 1:]
    np.testing.assert_allclose(written, d, rtol=1e-12)
    assert set(doc["triangle"]) == {"fails", "triples", "worst"}


def test_threads_limit_the_kernels_during_the_command_and_are_restored(pair, monkeypatch, capsys):
    numba = pytest.importorskip("numba")
    from rotflow._kernels.backend import HAVE_NUMBA

    if not HAVE_NUMBA:
        pytest.skip("the kernels run without numba here (ROTFLOW_KERNELS=numpy)")
    a, b, _ = pair
    before = numba.get_num_threads()
    seen = {}
    compare = pipeline.compare

    def spy(*args, **kwargs):
        import os

        seen["threads"], seen["env"] = numba.get_num_threads(), os.environ.get("NUMBA_NUM_THREADS")
        return compare(*args, **kwargs)

    monkeypatch.setattr(pipeline, "compare", spy)
    code, out, err = run(["compare", a, b, "--threads", "1", "--json"], capsys)
    assert code == 0, err
    assert seen == {"threads": 1, "env": "1"}
    assert numba.get_num_threads() == before
    for bad in ("0", "-2"):
        code, _, err = run(["compare", a, b, "--threads", bad], capsys)
        assert code == 2 and "--threads: expected 1 to 1024" in err


def test_counts_are_said_in_plain_grammar(pair, tmp_path, capsys):
    a, b, _ = pair
    code, out, err = run(["interpolate", a, b, "-o", tmp_path / "one.npz", "--times", "0.5"], capsys)
    assert code == 0, err
    assert out.startswith(f"wrote {tmp_path / 'one.npz'} (1 time, 24 vertices)")
    code, out, _ = run(["interpolate", a, b, "-o", tmp_path / "two.npz", "--times", "0", "1"], capsys)
    assert "(2 times, 24 vertices)" in out
    assert [plural(n, "time") for n in (0, 1, 2)] == ["0 times", "1 time", "2 times"]
    assert plural(1, "vertex") == "1 vertex" and plural(3, "vertex") == "3 vertices"


def test_warp_json_reports_the_rows_it_prints(tmp_path, capsys):
    nib = pytest.importorskip("nibabel")
    affine = np.diag([1.5, 1.5, 1.5, 1.0])
    affine[:3, 3] = -12.0
    idx = np.stack(np.meshgrid(*[np.arange(16)] * 3, indexing="ij"), axis=-1) @ affine[:3, :3].T + affine[:3, 3]
    nib.save(nib.Nifti1Image(np.exp(-np.sum(idx**2, axis=-1) / 20.0).astype(np.float32), affine), tmp_path / "im.nii.gz")
    p, f = shapes.icosphere(1)
    a = write_shape(tmp_path / "a.vtk", Shape(5.0 * p, f))
    b = write_shape(tmp_path / "b.vtk", Shape(5.0 * p * [1.2, 1.0, 0.9] + [1.0, 0.0, 0.0], f))
    code, out, err = run(["warp", tmp_path / "im.nii.gz", a, b, "-o", tmp_path / "w.nii.gz", "--times", "0", "1", "--json"],
                         capsys)
    assert code == 0, err
    doc = json.loads(out)
    assert doc["times"] == [0.0, 1.0] and [r["t"] for r in doc["rows"]] == [0.0, 1.0]
    assert doc["shape"][:3] == [16, 16, 16] and all(r["residual_max"] >= 0 for r in doc["rows"])
