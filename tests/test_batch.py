"""rotflow batch on a two-worker local dask cluster: the 45 pairs of the bent meshes, one broken."""

import csv
import os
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
    for k, (i, j) in enumerate(combinations(range(5), 2)):  # 10 pairs of 5 of the bent meshes
        tgt = broken if k == 7 else files[j]
        rows.append((str(files[i]), str(tgt), f"out/pair{k:02d}.npz", "--steps 5"))
    with open(manifest, "w", newline="") as fh:
        csv.writer(fh).writerows(rows)
    assert len(rows) == 11

    code = main(["batch", str(manifest), "--workers", "2"])
    out = capsys.readouterr().out
    assert code == 1  # one pair failed
    assert "9 done, 0 skipped (complete), 1 failed" in out and "broken.vtk: declares" in out and "truncated or corrupt" in out
    with open(tmp_path / "pairs-summary.csv") as fh:
        summary = list(csv.DictReader(fh))
    assert len(summary) == 10
    assert [r["status"] for r in summary].count("ok") == 9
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
    assert code == 1 and "0 done, 9 skipped (complete), 1 failed" in out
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


def _kill_pair_process_writing(folder):
    """SIGKILL the pair's process this process started once it writes in ``folder`` (as the OOM killer would)."""
    import os
    import signal
    import time

    end = time.monotonic() + 100
    while not any(".partial-" in n for n in os.listdir(folder)) and time.monotonic() < end:
        time.sleep(0.02)
    time.sleep(0.2)
    for d in filter(str.isdigit, os.listdir("/proc")):
        try:
            with open(f"/proc/{d}/stat") as fh:
                ppid = int(fh.read().rsplit(")", 1)[1].split()[1])
            with open(f"/proc/{d}/cmdline", "rb") as fh:
                cmd = fh.read()
        except OSError:
            continue
        if ppid == os.getpid() and b"rotflow.cli.batch" in cmd:
            os.kill(int(d), signal.SIGKILL)
            return


def test_a_crashed_pair_process_is_recorded_and_the_next_pair_runs(tmp_path):
    import threading

    from rotflow.cli import batch

    files = sorted((DATA / "bent").glob("*.vtk"))
    m = _manifest(tmp_path, [(str(files[0]), str(files[1]), "a.pvd", "--steps 3000"),
                             (str(files[0]), str(files[1]), "b.npz", "--steps 3")])
    slow, quick = batch.read_manifest(m)
    killer = threading.Thread(target=_kill_pair_process_writing, args=(tmp_path,))
    killer.start()
    try:
        result = batch.run_pair(slow, timeout=120.0)
        killer.join()
        assert result["status"] == "failed" and "ended (signal 9)" in result["error"], result
        assert sorted(p.name for p in tmp_path.iterdir()) == ["m.csv"]  # its temporaries removed
        assert batch.run_pair(quick, timeout=120.0)["status"] == "ok"  # a new process takes the next pair
        with np.load(tmp_path / "b.npz") as z:
            assert z["positions"].shape == (3, 492, 3)
    finally:
        if batch._child["proc"] is not None:
            batch._child["proc"].kill()
            batch._child["proc"].wait()


def test_a_complete_pair_is_skipped_its_metrics_read_back(tmp_path):
    import distributed

    from rotflow import shapes
    from rotflow.cli.batch import pair_job, record_state, run_batch, run_pair
    from rotflow.io import Shape, write_shape

    e = shapes.ellipse(16)
    a, b, c = (write_shape(tmp_path / f"{n}.csv", Shape(shapes.bend(e, k) if k else e)) for n, k in (("a", 0), ("b", 0.3), ("c", 0.5)))
    row = {"source": str(a), "target": str(b), "output": str(tmp_path / "pair.npz"), "options": {"steps": 3}}
    assert record_state(row) == ("absent", None)
    assert pair_job(row)["status"] == "ok"  # what a first run does in the pair's process
    assert record_state(row)[0] == "complete"
    assert run_pair(row)["status"] == "skipped (complete)" and run_pair(row)["seconds"] == 0.0
    assert record_state({**row, "target": str(c)})[0] == "changed"  # another target: computed again
    with distributed.LocalCluster(n_workers=1, processes=False, dashboard_address=None) as cluster:
        assert [r["status"] for r in run_batch([row], scheduler=cluster)] == ["skipped (complete)"]
    (tmp_path / "pair.npz.metrics.json").write_text("{}")  # not rotflow's
    assert record_state(row) == ("foreign", None)


def test_dask_client_of_a_running_cluster(tmp_path):
    import distributed

    from rotflow.cli.batch import dask_client

    with distributed.LocalCluster(n_workers=1, processes=False, dashboard_address=None) as cluster:
        with dask_client(scheduler=cluster) as (client, dist):
            assert client.submit(sum, [1, 2]).result() == 3 and dist is distributed


def test_read_manifest_resolves_rows_and_refuses_forbidden_options(tmp_path):
    from rotflow.cli.batch import read_manifest
    from rotflow.cli.pair import InputError

    m = tmp_path / "pairs.csv"
    m.write_text("source,target,output,options\na.vtk,b.vtk,out/ab.npz,--steps 21 --align rigid\na.vtk,c.vtk,out/ac,\n")
    rows = read_manifest(m)
    assert [os.path.relpath(r["output"], tmp_path) for r in rows] == ["out/ab.npz", "out/ac"]
    assert (rows[0]["options"]["steps"], rows[0]["options"]["align"], rows[1]["line"]) == (21, "rigid", 3)
    assert rows[0]["source"] == str(tmp_path / "a.vtk")
    m.write_text("source,target,output,options\na.vtk,b.vtk,ab.npz,--force\n")
    with pytest.raises(InputError, match="line 2: options '--force': unrecognized arguments: --force"):
        read_manifest(m)


def test_write_summary(tmp_path):
    from rotflow.cli.batch import summary_is_ours, write_summary

    summary = tmp_path / "summary.csv"
    write_summary(summary, [{"source": "a.vtk", "target": "b.vtk", "output": "ab.npz", "status": "ok"}])
    header, first = summary.read_text().splitlines()[:2]
    assert header.split(",")[:6] == ["source", "target", "output", "status", "seconds", "error"]
    assert first.split(",")[:4] == ["a.vtk", "b.vtk", "ab.npz", "ok"] and summary_is_ours(summary)
