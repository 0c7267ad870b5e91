"""rotflow batch reruns: a row is skipped only when its recorded inputs and options match, and the
record beside each output (OUTPUT.metrics.json) follows the ownership rule of every output."""

import csv
import json
import os

import numpy as np
import pytest

from rotflow import shapes
from rotflow.cli import pair as pipeline
from rotflow.cli.batch import RECORD_KIND, read_manifest
from rotflow.cli.main import main
from rotflow.io import Shape, write_shape
from rotflow.errors import InputError


def _manifest(folder, rows, name="m.csv"):
    m = folder / name
    with open(m, "w", newline="") as fh:
        csv.writer(fh).writerows([("source", "target", "output", "options")] + rows)
    return m


def _summary(path):
    with open(path) as fh:
        return list(csv.DictReader(fh))


@pytest.fixture()
def curves(tmp_path):
    e = shapes.ellipse(24)
    files = {}
    for name, bend in (("a", 0.0), ("b", 0.3), ("c", 0.8)):
        files[name] = write_shape(tmp_path / f"{name}.csv", Shape(shapes.bend(e, bend) if bend else e))
    return files


def _batch(capsys, *argv):
    code = main(["batch", *map(str, argv), "--workers", "1"])
    out, err = capsys.readouterr()
    return code, out, err


def test_a_rerun_recomputes_a_row_whose_target_or_options_changed(tmp_path, curves, capsys):
    m = _manifest(tmp_path, [("a.csv", "b.csv", "ab.npz", "--steps 5")])
    code, out, err = _batch(capsys, m)
    assert code == 0 and "1 done, 0 skipped (complete), 0 failed" in out, err
    record = json.loads((tmp_path / "ab.npz.metrics.json").read_text())
    assert record["kind"] == RECORD_KIND and record["options"]["steps"] == 5 and len(record["inputs"]["target"]) == 64
    code, out, _ = _batch(capsys, m)  # nothing changed: skipped
    assert code == 0 and "0 done, 1 skipped (complete)" in out

    # the row's target changes from b.csv to c.csv: computed again, with c's numbers
    m = _manifest(tmp_path, [("a.csv", "c.csv", "ab.npz", "--steps 5")])
    code, out, err = _batch(capsys, m)
    assert code == 0 and "1 done, 0 skipped (complete), 0 failed" in out, err
    row = _summary(tmp_path / "m-summary.csv")[0]
    want = pipeline.compare(curves["a"], curves["c"], steps=5)
    assert float(row["rotational_max_fa"]) == pytest.approx(want["rotational"]["max_fa"], rel=1e-9, abs=1e-12)
    assert float(row["straight_max_fa"]) == pytest.approx(want["straight"]["max_fa"], rel=1e-9, abs=1e-12)
    with np.load(tmp_path / "ab.npz") as z:
        np.testing.assert_array_equal(z["positions"][-1], np.loadtxt(curves["c"], delimiter=",", skiprows=1))

    # the target file itself rewritten under the same name: its content hash differs, computed again
    os.replace(write_shape(tmp_path / "new.csv", Shape(shapes.bend(shapes.ellipse(24), 0.5))), curves["c"])
    code, out, _ = _batch(capsys, m)
    assert "1 done, 0 skipped" in out
    # other options: computed again (7 times now)
    m = _manifest(tmp_path, [("a.csv", "c.csv", "ab.npz", "--steps 7")])
    code, out, _ = _batch(capsys, m)
    assert code == 0 and "1 done, 0 skipped" in out
    with np.load(tmp_path / "ab.npz") as z:
        assert z["positions"].shape[0] == 7


def test_an_output_the_user_replaced_is_not_overwritten_without_force(tmp_path, curves, capsys):
    m = _manifest(tmp_path, [("a.csv", "b.csv", "ab.npz", "--steps 3")])
    assert _batch(capsys, m)[0] == 0
    (tmp_path / "ab.npz").write_bytes(b"the user's own file")
    code, out, _ = _batch(capsys, m)  # not the output rotflow recorded: neither skipped nor replaced
    assert code == 1 and "exists already; pass --force" in out
    assert (tmp_path / "ab.npz").read_bytes() == b"the user's own file"
    assert _batch(capsys, m, "--force")[0] == 0
    assert (tmp_path / "ab.npz").read_bytes()[:2] == b"PK"


def test_the_record_does_not_replace_a_user_file_without_force(tmp_path, curves, capsys):
    mine = tmp_path / "ab.npz.metrics.json"
    mine.write_text('{"my": "notes"}')
    m = _manifest(tmp_path, [("a.csv", "b.csv", "ab.npz", "--steps 3")])
    code, out, _ = _batch(capsys, m)
    assert code == 1 and "ab.npz.metrics.json: exists already; pass --force to replace it" in out
    assert mine.read_text() == '{"my": "notes"}'
    assert not (tmp_path / "ab.npz").exists()  # refused before any work
    code, out, _ = _batch(capsys, m, "--force")
    assert code == 0 and json.loads(mine.read_text())["kind"] == RECORD_KIND


def test_a_manifest_or_summary_named_as_a_record_is_refused(tmp_path, curves, capsys):
    m = _manifest(tmp_path, [("a.csv", "b.csv", "r.npz", "")], name="r.npz.metrics.json")
    text = m.read_text()
    code, _, err = _batch(capsys, m)
    assert code == 2 and "would replace the manifest" in err
    assert m.read_text() == text
    # one row's output is another row's record
    m2 = _manifest(tmp_path, [("a.csv", "b.csv", "x.npz", ""), ("a.csv", "c.csv", "x.npz.metrics.json", "")])
    with pytest.raises(InputError, match="also written by line 2"):
        read_manifest(m2)
    m3 = _manifest(tmp_path, [("a.csv", "b.csv", "x.npz", "")])
    code, _, err = _batch(capsys, m3, "--summary", tmp_path / "x.npz.metrics.json")
    assert code == 2 and "output's record" in err
