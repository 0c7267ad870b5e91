"""``rotflow batch``: many shape pairs on dask.distributed, one task per pair.

The manifest is a CSV with one row per pair and the columns ``source``, ``target``, ``output`` and,
optionally, ``options`` (more ``rotflow interpolate`` options, e.g. ``--steps 21 --align rigid``).
Relative paths are taken from the manifest's folder. Each pair runs as one task on a local cluster
(``--workers N`` processes) or on an existing scheduler (``--scheduler ADDRESS``). A failing pair is
recorded with its error and does not stop the others. Outputs are written atomically, so an output
that exists is complete: a rerun skips it (and reuses its recorded metrics, ``OUTPUT.metrics.json``).
The summary CSV gives each pair's status, seconds and the metrics of both methods.
"""

from __future__ import annotations

import csv
import json
import shlex
import time
from pathlib import Path

__all__ = ["read_manifest", "run_pair", "run_batch", "SUMMARY_FIELDS"]

METRICS = ("max_fa", "fa_excess", "size_dev", "folds", "closest")
SUMMARY_FIELDS = ["source", "target", "output", "status", "seconds", "error"] + [
    f"{m}_{k}" for m in ("rotational", "straight") for k in METRICS
]


def read_manifest(path) -> list[dict]:
    """Rows of the manifest with paths resolved against its folder."""
    path = Path(path)
    try:
        with open(path, newline="") as fh:
            reader = csv.DictReader(fh)
            missing = {"source", "target", "output"} - set(reader.fieldnames or [])
            if missing:
                raise ValueError(f"{path}: the manifest needs the columns source, target, output (missing: {', '.join(sorted(missing))})")
            rows = []
            for k, r in enumerate(reader, start=2):
                if not any((v or "").strip() for v in r.values()):
                    continue
                for key in ("source", "target", "output"):
                    if not (r.get(key) or "").strip():
                        raise ValueError(f"{path}: line {k}: empty {key}")
                resolve = lambda p: str(p if Path(p).is_absolute() else path.parent / p)  # noqa: E731
                rows.append({"source": resolve(r["source"].strip()), "target": resolve(r["target"].strip()),
                             "output": resolve(r["output"].strip()), "options": (r.get("options") or "").strip(), "line": k})
    except OSError as exc:
        raise ValueError(f"{path}: cannot be read ({exc.strerror})") from exc
    return rows


def _metrics_path(output: str) -> Path:
    p = Path(output)
    return p.with_name(p.name + ".metrics.json")


def run_pair(row: dict, force: bool = False) -> dict:
    """Interpolate one pair (a dask task): write its output and metrics; never raises."""
    from .cli import InputError, _compare, _is_medial, _load_pair, _build, _medial_compare, build_parser, write_output, _times, _medial_interpolate
    from .io import atomic_paths

    start = time.perf_counter()
    out = {"source": row["source"], "target": row["target"], "output": row["output"], "status": "ok", "error": ""}
    mpath = _metrics_path(row["output"])
    try:
        if Path(row["output"]).exists() and mpath.exists() and not force:
            out.update(json.loads(mpath.read_text()))
            out["status"] = "skipped (complete)"
            out["seconds"] = 0.0
            return out
        argv = ["interpolate", row["source"], row["target"], "-o", row["output"], "-q"] + shlex.split(row.get("options", ""))
        if force:
            argv.append("--force")
        try:
            args = build_parser().parse_args(argv)
        except SystemExit as exc:
            raise InputError(f"options {row.get('options', '')!r} are not valid rotflow interpolate options") from exc
        times = _times(args)
        if _is_medial(args):
            _medial_interpolate(args, times)
            rows = _medial_compare(args, times)
        else:
            a, b = _load_pair(args)
            write_output(args.output, args, a, b, times)
            rows = _compare(lambda m: _build(args, a, b, m), times, a.faces, a.closed)
        flat = {f"{m}_{k}": rows[m][k] for m in rows for k in METRICS}
        with atomic_paths(mpath, force=True) as (tmp,):
            tmp.write_text(json.dumps(flat))
        out.update(flat)
    except Exception as exc:  # a failing pair is reported, not raised: the batch goes on
        out["status"] = "failed"
        out["error"] = " ".join(str(exc).split()) or type(exc).__name__
    out["seconds"] = round(time.perf_counter() - start, 3)
    return out


def run_batch(rows: list[dict], *, workers: int = 2, scheduler: str | None = None, force: bool = False, progress: bool = False) -> list[dict]:
    """Run every row on dask.distributed and return one result per row, in manifest order."""
    from .io._optional import require

    distributed = require("distributed", "rotflow batch")
    if scheduler:
        client = distributed.Client(scheduler)
        cluster = None
    else:
        cluster = distributed.LocalCluster(n_workers=int(workers), threads_per_worker=1, processes=True,
                                           dashboard_address=None, silence_logs=50)
        client = distributed.Client(cluster)
    try:
        futures = [client.submit(run_pair, row, force, pure=False, key=f"rotflow-pair-{i}") for i, row in enumerate(rows)]
        index = {f.key: i for i, f in enumerate(futures)}
        results = [None] * len(rows)
        bar = None
        if progress:
            try:
                from tqdm import tqdm

                bar = tqdm(total=len(rows), desc="pairs", unit="pair")
            except ImportError:
                bar = None
        for fut in distributed.as_completed(futures):
            i = index[fut.key]
            try:
                results[i] = fut.result()
            except Exception as exc:  # a worker that died: record it, go on
                results[i] = {"source": rows[i]["source"], "target": rows[i]["target"], "output": rows[i]["output"],
                              "status": "failed", "error": f"worker failure: {exc}", "seconds": 0.0}
            if bar is not None:
                bar.update(1)
        if bar is not None:
            bar.close()
        return results
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def write_summary(path, results: list[dict]) -> None:
    from .io import atomic_paths

    with atomic_paths(path, force=True) as (tmp,):
        with open(tmp, "w", newline="") as fh:
            w = csv.DictWriter(fh, fieldnames=SUMMARY_FIELDS, extrasaction="ignore")
            w.writeheader()
            for r in results:
                w.writerow({k: r.get(k, "") for k in SUMMARY_FIELDS})
