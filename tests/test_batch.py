"""rotflow batch on a two-worker local dask cluster: the 45 pairs of the bent meshes, one broken."""

import csv
from itertools import combinations

import numpy as np
import pytest

from rotflow.cli.main import main
from conftest import DATA


def test_batch_bent_cohort_on_local_cluster(tmp_path, capsys):
    files = sorted((DATA / "bent").glob("*.vtk"))
    broken = tmp_path / "broken.vtk"
    broken.write_bytes(files[3].read_bytes()[:15000])  # cut inside its polygons
    manifest = tmp_path / "pairs.csv"
    rows = [("source", "target", "output", "options")]
    for k, (i, j) in enumerate(combinations(range(10), 2)):
        tgt = broken if k == 7 else files[j]
        rows.append((str(files[i]), str(tgt), f"out/pair{k:02d}.npz", "--steps 5"))
    with open(manifest, "w", newline="") as fh:
        csv.writer(fh).writerows(rows)
    assert len(rows) == 46

    code = main(["batch", str(manifest), "--workers", "2"])
    out = capsys.readouterr().out
    assert code == 1  # one pair failed
    assert "44 done, 0 skipped (complete), 1 failed" in out and "broken.vtk: declares" in out and "truncated or corrupt" in out
    with open(tmp_path / "pairs-summary.csv") as fh:
        summary = list(csv.DictReader(fh))
    assert len(summary) == 45
    assert [r["status"] for r in summary].count("ok") == 44
    bad = summary[7]
    assert bad["status"] == "failed" and "broken.vtk" in bad["error"]
    ok = [r for r in summary if r["status"] == "ok"]
    from rotflow.cli import pair as pipeline

    for r in (ok[0], ok[-1]):  # the summary holds the pair's own numbers, as compare computes them
        want = pipeline.compare(r["source"], r["target"], steps=5)
        for m in ("rotational", "straight"):
            assert float(r[f"{m}_max_fa"]) == pytest.approx(want[m]["max_fa"], rel=1e-9, abs=1e-12)
            assert int(r[f"{m}_folds"]) == want[m]["folds"]
    assert not (tmp_path / "out" / "pair07.npz").exists()
    with np.load(tmp_path / "out" / "pair00.npz") as z:
        assert z["positions"].shape == (5, 492, 3)

    # a rerun skips the complete outputs and tries the broken pair again
    code = main(["batch", str(manifest), "--workers", "2"])
    out = capsys.readouterr().out
    assert code == 1 and "0 done, 44 skipped (complete), 1 failed" in out
    with open(tmp_path / "pairs-summary.csv") as fh:
        again = list(csv.DictReader(fh))
    assert again[0]["rotational_max_fa"] == summary[0]["rotational_max_fa"]


def test_bad_manifest(tmp_path, capsys):
    m = tmp_path / "m.csv"
    m.write_text("a,b\n1,2\n")
    assert main(["batch", str(m)]) == 2
    assert "needs the columns source, target, output" in capsys.readouterr().err


def _manifest(tmp_path, rows, name="m.csv"):
    m = tmp_path / name
    with open(m, "w", newline="") as fh:
        csv.writer(fh).writerows([("source", "target", "output", "options")] + rows)
    return m


def test_slow_pairs_time_out_and_leave_nothing(tmp_path, capsys):
    files = sorted((DATA / "bent").glob("*.vtk"))
    # 2000 files per pair cannot be written in 50 ms: both pairs are ended by the time limit
    m = _manifest(tmp_path, [(str(files[0]), str(files[1]), "out/a.pvd", "--steps 2000"),
                             (str(files[2]), str(files[3]), "out/b.pvd", "--steps 2000")])
    code = main(["batch", str(m), "--workers", "1", "--timeout", "0.05"])
    out = capsys.readouterr().out
    assert code == 1 and "0 done, 0 skipped (complete), 2 failed" in out
    with open(tmp_path / "m-summary.csv") as fh:
        summary = list(csv.DictReader(fh))
    assert [r["status"] for r in summary] == ["timed out", "timed out"]
    assert "timed out after 0.05 s" in summary[0]["error"]
    left = sorted(p.name for p in (tmp_path / "out").iterdir()) if (tmp_path / "out").exists() else []
    assert left == []  # the ended pairs' temporaries and locks were removed


def test_a_crashed_pair_process_is_recorded_and_replaced(tmp_path):
    import threading

    from rotflow.cli.batch import _Child, read_manifest

    files = sorted((DATA / "bent").glob("*.vtk"))
    m = _manifest(tmp_path, [(str(files[0]), str(files[1]), "a.pvd", "--steps 3000"),
                             (str(files[0]), str(files[1]), "b.npz", "--steps 3")])
    slow, quick = read_manifest(m)
    child = _Child()
    child._start()
    pid = child.proc.pid
    killer = threading.Timer(1.0, lambda: child.proc.kill())
    killer.start()
    try:
        child.run(slow, False, 120.0)
        raise AssertionError("the killed process was not noticed")
    except RuntimeError as exc:
        assert "ended (signal 9)" in str(exc)
    killer.join()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["m.csv"]  # its temporaries removed
    result = child.run(quick, False, 120.0)  # a new process takes the next pair
    assert result["status"] == "ok" and child.proc.pid != pid
    with np.load(tmp_path / "b.npz") as z:
        assert z["positions"].shape == (3, 492, 3)
    child._end()
