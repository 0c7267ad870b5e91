"""``rotflow batch``: many shape pairs on dask.distributed, one task per manifest row, every row checked first.

Each pair runs in a child process of its worker under the row's time limit (a hang, crash or exhausted memory is
a failed row, its temporaries removed); the record ``OUTPUT.metrics.json`` beside each output holds the metrics and
the hashes of inputs, options and output, and a rerun skips a row only when all match."""

from __future__ import annotations

import argparse
import csv
import hashlib
import io
import json
import os
import select
import shlex
import signal
import subprocess
import sys
import threading
import time
from contextlib import contextmanager, suppress
from pathlib import Path

from ..io import provenance
from .stages import begin
from ..limits import MAX_MANIFEST_BYTES
from ..notes import plural
from ..errors import InputError
from .pair import ENCODING_OPTIONS, OUTPUT_OPTIONS, PAIR_OPTIONS

METRICS = ("max_fa", "fa_excess", "size_dev", "folds", "closest")
SUMMARY_FIELDS = ["source", "target", "output", "status", "seconds", "error"] + [
    f"{m}_{k}" for m in ("rotational", "straight") for k in METRICS
]
#: Seconds one pair may take before its process is ended and the pair recorded as timed out.
DEFAULT_TIMEOUT = 600.0
#: Seconds a worker's pair process may take to start (not counted in a pair's time).
STARTUP_TIMEOUT = 120.0

#: The options a manifest row may give (the pipeline's flow and output options, and --method).
BATCH_OPTIONS = tuple(o for o in PAIR_OPTIONS + OUTPUT_OPTIONS + ENCODING_OPTIONS if o.in_batch)


class _RowParser(argparse.ArgumentParser):
    def error(self, message):
        raise InputError(message)


def _row_parser() -> argparse.ArgumentParser:
    p = _RowParser(prog="options", add_help=False, allow_abbrev=False, exit_on_error=False)
    encoding = p.add_mutually_exclusive_group()  # --ascii or --binary
    for o in BATCH_OPTIONS:
        (encoding if o in ENCODING_OPTIONS else p).add_argument(*o.flags, **o.kwargs)
    p.add_argument("--method", choices=("rotational", "straight"), default="rotational")
    return p


def parse_options(cell: str, where: str, base: Path) -> dict:
    """A manifest row's options cell as pipeline keyword arguments (allow-listed options only)."""
    try:
        tokens = shlex.split(cell or "")
    except ValueError as exc:
        raise InputError(f"{where}: options {cell!r} cannot be split ({exc})") from exc
    try:
        ns = _row_parser().parse_args(tokens)
    except (InputError, argparse.ArgumentError) as exc:
        allowed = ", ".join(o.flags[0] for o in BATCH_OPTIONS) + ", --method"
        raise InputError(f"{where}: options {cell!r}: {exc} (a row may give only {allowed})") from exc
    keys = []
    for spec in ns.key or ():
        path, sep, t = spec.rpartition("@")
        keys.append(f"{path if not sep or Path(path).is_absolute() else base / path}{sep}{t}")
    return dict(steps=ns.steps, times=ns.times, frame_method=ns.frames, align=ns.align, keys=tuple(keys), axis_sign=ns.axis_sign,
                neighbours=ns.neighbours, project_frames=ns.project_frames, open_curves=ns.open, method=ns.method,
                format=ns.format, fps=ns.fps, repair=ns.repair, binary=ns.binary)


def _confined(output: str, root: Path, where: str) -> Path:
    p = Path(output)
    if p.is_absolute() or ".." in p.parts or output.startswith("~"):
        raise InputError(f"{where}: output {output!r} must be a relative path under the output root ({root}), without '..'")
    full = root / p
    try:
        real, real_root = Path(os.path.realpath(full)), Path(os.path.realpath(root))
    except (ValueError, OSError) as exc:
        raise InputError(f"{where}: output {output!r} is not a usable path ({exc})") from exc
    if not real.is_relative_to(real_root) or real == real_root:
        raise InputError(f"{where}: output {output!r} leaves the output root ({root}) through a link")
    return full


def read_csv_records(path) -> tuple[list, list]:
    """A CSV manifest's header and its ``(line, row dict)`` records, read with the manifests' guards (a regular file of
    at most MAX_MANIFEST_BYTES, UTF-8 with or without a BOM, no NUL byte); an InputError names the file. Shared by
    ``rotflow batch`` and ``rotflow test``."""
    from ..io import ShapeFileError
    from ..io.limits import regular_file

    path = Path(path)
    try:
        regular_file(path)  # a FIFO would block for ever
        if path.stat().st_size > MAX_MANIFEST_BYTES:
            raise InputError(f"{path}: a manifest of more than {MAX_MANIFEST_BYTES >> 20} MB is not read (split it)")
        with open(path, newline="", encoding="utf-8-sig") as fh:  # -sig: Excel's "CSV UTF-8" starts with a BOM
            text = fh.read()
    except ShapeFileError as exc:
        raise InputError(str(exc)) from exc
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"{path}: cannot be read ({getattr(exc, 'strerror', None) or exc})") from exc
    if "\0" in text:
        raise InputError(f"{path}: holds a NUL byte at line {text[:text.index(chr(0))].count(chr(10)) + 1}; not a text manifest")
    try:
        reader = csv.DictReader(io.StringIO(text, newline=""))  # quoted newlines stay in their cell
        fields = reader.fieldnames or []
        records = [(reader.line_num, r) for r in reader]
    except csv.Error as exc:
        raise InputError(f"{path}: not a readable CSV manifest ({exc})") from exc
    return fields, records


def read_manifest(path, *, output_root=None) -> list[dict]:
    """The manifest's rows (``source``, ``target``, ``output``, ``options``, ``line``), every one checked by the rules of
    docs/cli.md; an InputError names the file and line."""
    path = Path(path)
    root = Path(output_root) if output_root else path.parent
    if output_root and os.path.exists(root) and not os.path.isdir(root):
        raise InputError(f"{root}: the output root is not a folder")
    fields, records = read_csv_records(path)
    missing = {"source", "target", "output"} - set(fields)
    if missing:
        raise InputError(f"{path}: the manifest needs the columns source, target, output (missing: {', '.join(sorted(missing))})")
    rows, seen = [], {}
    for k, r in records:
        where = f"{path}: line {k}"
        if not any((v or "").strip() for v in r.values() if isinstance(v, str)):
            continue
        if None in r:
            raise InputError(f"{where}: more cells than columns")
        for key in ("source", "target", "output"):
            if not (r.get(key) or "").strip():
                raise InputError(f"{where}: empty {key}")
        resolve = lambda p: str(p if Path(p).is_absolute() else path.parent / p)  # noqa: E731
        source, target = resolve(r["source"].strip()), resolve(r["target"].strip())
        output = _confined(r["output"].strip(), root, where)
        opts = parse_options((r.get("options") or "").strip(), where, path.parent)
        for c in _row_outputs(output):
            key = os.path.normcase(os.path.realpath(c))
            if key in seen:
                raise InputError(f"{where}: output {r['output'].strip()!r} is also written by line {seen[key]}")
            seen[key] = k
        rows.append({"source": source, "target": target, "output": str(output), "options": opts, "line": k})
    _refuse_overlaps(rows, path)
    return rows


def _refuse_overlaps(rows: list[dict], manifest: Path) -> None:
    """No output may be an input, the manifest, or hold (as a folder) another row's output or an input."""
    real = lambda p: Path(os.path.realpath(p))  # noqa: E731
    inputs = {real(manifest): "the manifest"}
    for r in rows:
        keys = [k.rpartition("@")[0] for k in r["options"].get("keys", ())]
        for p in [r["source"], r["target"]] + keys:
            inputs[real(p)] = f"an input of line {r['line']}"
    outs = [(real(p), r) for r in rows for p in _row_outputs(r["output"])]
    for out, r in outs:
        for src, what in inputs.items():
            if src == out or src.is_relative_to(out):
                raise InputError(f"{manifest}: line {r['line']}: output {out} would replace {what}")
        for other, r2 in outs:
            if r2 is not r and other.is_relative_to(out):
                raise InputError(f"{manifest}: line {r['line']}: output {out} holds the output of line {r2['line']}")


def _metrics_path(output) -> Path:
    """The record beside a row's output: ``OUTPUT.metrics.json``."""
    p = Path(output)
    return p.with_name(p.name + ".metrics.json")


def _row_outputs(output) -> list[Path]:
    """Every path a row writes: its output, the record beside it and, for a ``.pvd``, the folder beside it."""
    out = Path(output)
    return [out, _metrics_path(output)] + ([out.with_suffix("")] if out.suffix.lower() == ".pvd" else [])


#: The first key of a record rotflow wrote (``OUTPUT.metrics.json``): how a rerun knows it is its own.
RECORD_KIND = "rotflow batch record"
_HASH_CHUNK = 1 << 20


def _file_hash(path) -> str | None:
    """SHA-256 of a regular file (``header.xml``: with the meshes of its folder), or None."""
    p = Path(path)
    try:
        if not os.path.isfile(p):  # a folder output is checked by its marker instead
            return None
        h = hashlib.sha256()
        parts = [p]
        if p.name.lower().endswith(".xml"):  # a legacy s-rep: the header and its up/down/crest meshes
            parts += sorted(q for q in p.parent.iterdir() if q.suffix.lower() in (".vtp", ".vtk") and q.is_file())
        for q in parts:
            h.update(q.name.encode() + b"\0")
            with open(q, "rb") as fh:
                while chunk := fh.read(_HASH_CHUNK):
                    h.update(chunk)
        return h.hexdigest()
    except OSError:
        return None


def _inputs_of(row: dict) -> dict:
    """What a row's result depends on: its inputs' content hashes and its options (JSON values)."""
    keys = [k.rpartition("@")[0] for k in (row.get("options") or {}).get("keys", ())]
    return {"source": _file_hash(row["source"]), "target": _file_hash(row["target"]),
            "keys": [_file_hash(k) for k in keys],
            "options": json.loads(json.dumps(row.get("options") or {}))}


def _read_record(path: Path) -> dict | None:
    """The record rotflow wrote at ``path`` (its first key says so), or None (absent, or not ours)."""
    try:
        if not os.path.isfile(path) or os.path.getsize(path) > (16 << 20):
            return None
        doc = json.loads(Path(path).read_text())
    except (OSError, ValueError):
        return None
    if isinstance(doc, dict) and doc.get("kind") == RECORD_KIND and isinstance(doc.get("metrics"), dict):
        return doc
    return None


def _output_is_ours(output: str, record: dict | None) -> bool:
    """Whether the existing output is the one the record says rotflow wrote (a folder: its marker)."""
    from ..io.atomic import owned_folder

    if record is None:
        return False
    p = Path(output)
    parts = [p] + ([p.with_suffix("")] if p.suffix.lower() == ".pvd" else [])
    for q in parts:
        if not os.path.lexists(q):
            continue
        if q.is_dir() and not q.is_symlink():
            if owned_folder(q) is not None:
                return False
        elif q == p and _file_hash(q) != record.get("output"):
            return False
    return True


def record_state(row: dict) -> tuple[str, dict | None]:
    """``(state, record)`` of a row: "complete" (skipped), "changed" (rotflow's record, but inputs, options or output
    differ: recomputed), "absent" (no record) or "foreign" (not rotflow's: replaced only with ``--force``)."""
    out, mpath = Path(row["output"]), _metrics_path(row["output"])
    record = _read_record(mpath)
    if record is None:
        return ("foreign", None) if os.path.lexists(mpath) else ("absent", None)
    if not os.path.lexists(out):
        return "changed", record  # the output was removed: computed again
    if not _output_is_ours(row["output"], record):
        return "foreign", record
    now = _inputs_of(row)
    same = record.get("inputs") == {k: now[k] for k in ("source", "target", "keys")} and record.get("options") == now["options"]
    return ("complete" if same and now["source"] is not None and now["target"] is not None else "changed"), record


def _result(row: dict, **fields) -> dict:
    return {"source": row["source"], "target": row["target"], "output": row["output"], "status": "ok", "error": "", **fields}


def _one_line(exc: BaseException) -> str:
    return " ".join(str(exc).split()) or type(exc).__name__


def pair_job(row: dict, force: bool = False, replace: bool | None = None) -> dict:
    """Interpolate and compare one pair here, writing its output and record; a failure is the result's status, never
    raised. ``force`` replaces any existing output and record, ``replace`` (default ``force``) only rotflow's own."""
    from . import pair as pipeline
    from .outputs import interpolate
    from ..io import atomic_paths, check_output

    replace = force if replace is None else (force or replace)
    out = _result(row)
    try:
        opts = dict(row.get("options") or {})
        mpath = _metrics_path(row["output"])
        ours = force or _read_record(mpath) is not None  # a file the user put there is replaced only with --force
        check_output(mpath, force=ours, inputs=[row["source"], row["target"]], folder=False)  # before any work
        state = _inputs_of(row)  # the inputs as read now, before the pair reads them
        interpolate(row["source"], row["target"], row["output"], force=replace, **opts)
        opts.pop("format", None), opts.pop("fps", None), opts.pop("method", None), opts.pop("binary", None)
        rows = pipeline.compare(row["source"], row["target"], **opts)
        flat = {f"{m}_{k}": rows[m][k] for m in rows for k in METRICS}
        from ..io.provenance import info

        record = {"kind": RECORD_KIND, "rotflow": info(),
                  "inputs": {k: state[k] for k in ("source", "target", "keys")}, "options": state["options"],
                  "output": _file_hash(row["output"]), "metrics": {k: (v if v == v else None) for k, v in flat.items()}}
        with atomic_paths(mpath, force=ours, inputs=[row["source"], row["target"]]) as (tmp,):
            tmp.write_text(json.dumps(record, allow_nan=False, indent=1))
        out.update(flat)
    except Exception as exc:  # a failing pair is reported, not raised: the batch goes on
        out["status"] = "failed"
        out["error"] = _one_line(exc)
    return out


def serve() -> None:
    """The worker's pair process: JSON tasks on stdin, results on a copy of stdout (fd 1 itself to /dev/null)."""
    from .._process import quiet_process, terminate_on_signals

    results = os.fdopen(os.dup(1), "w")
    os.dup2(os.open(os.devnull, os.O_WRONLY), 1)
    quiet_process()
    terminate_on_signals()
    from . import outputs  # noqa: F401  (with the pair pipeline, before "ready", so a pair's time limit excludes it)
    from ..io import series, vtk  # noqa: F401

    results.write("ready\n")
    results.flush()
    for line in sys.stdin:
        task = json.loads(line)
        provenance.set_command(task["command"])  # the batch's command line, which the pair's files record
        results.write(json.dumps(pair_job(task["row"], task["force"], task["replace"])) + "\n")
        results.flush()


def _die_with_parent() -> None:  # pragma: no cover - runs in the child between fork and exec
    import ctypes

    with suppress(OSError, AttributeError):
        ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG: a dead worker ends it


_child = {"proc": None, "lock": threading.Lock()}  # this worker's pair process, started at its first pair


def _run_child(row: dict, force: bool, timeout: float, command: str | None = None, replace: bool = False) -> dict:
    """Run one pair in this worker's reused pair process (:func:`serve`: a fresh one spends seconds importing), ended
    after ``timeout`` or a crash with its temporaries removed and a TimeoutError or RuntimeError raised."""
    from ..io.atomic import clean_stale

    task = json.dumps({"row": row, "force": force, "command": command or provenance.command(), "replace": replace})
    with _child["lock"]:
        proc = _child["proc"]
        if proc is None or proc.poll() is not None:
            proc = _child["proc"] = subprocess.Popen(
                [sys.executable, "-c", "from rotflow.cli.batch import serve; serve()"], stdin=subprocess.PIPE,
                stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True, bufsize=1,
                preexec_fn=_die_with_parent if sys.platform == "linux" else None)
            if not select.select([proc.stdout], [], [], STARTUP_TIMEOUT)[0] or proc.stdout.readline() != "ready\n":
                proc.kill()
                proc.wait()
                _child["proc"] = None
                raise RuntimeError(f"the pair's process did not start within {STARTUP_TIMEOUT:g} s")
        try:
            proc.stdin.write(task + "\n")
            proc.stdin.flush()
            line = proc.stdout.readline() if select.select([proc.stdout], [], [], timeout)[0] else None
        except OSError:
            line = ""
        if line:
            return json.loads(line)
        proc.kill()
        code = proc.wait()
        _child["proc"] = None
        for p in _row_outputs(row["output"]):  # the temporaries the ended process left
            clean_stale(p)
        if line is None:
            raise TimeoutError(f"timed out after {timeout:g} s (the pair's process was ended)")
        raise RuntimeError(f"the pair's process ended ({f'signal {-code}' if code < 0 else f'exit code {code}'}) before finishing")


def run_pair(row: dict, force: bool = False, timeout: float = DEFAULT_TIMEOUT, command: str | None = None) -> dict:
    """One row as a dask task: its recorded metrics if complete, else run in the worker's pair process; the result
    (``status`` "ok", "failed", "timed out" or "skipped (complete)") holds :data:`SUMMARY_FIELDS`; it never raises."""
    start = time.perf_counter()
    out = _result(row)
    try:
        state, record = ("absent", None) if force else record_state(row)
        if state == "complete":
            out.update({k: ("nan" if v is None else v) for k, v in record["metrics"].items()})
            out.update(status="skipped (complete)", seconds=0.0)
            return out
        out = _run_child(row, force, timeout, command, replace=state == "changed")
    except Exception as exc:
        out.update(status="timed out" if isinstance(exc, TimeoutError) else "failed", error=_one_line(exc))
    out["seconds"] = round(time.perf_counter() - start, 3)
    return out


def run_batch(rows: list[dict], *, workers: int = 2, scheduler: str | None = None, force: bool = False,
              timeout: float = DEFAULT_TIMEOUT, progress=None) -> list[dict]:
    """Run every row as a :func:`run_pair` task on dask (a local cluster or ``scheduler``), ``progress(1)`` per
    finished pair; results in manifest order."""
    with dask_client(workers, scheduler, "rotflow batch") as (client, distributed):
        begin(f"running {plural(len(rows), 'pair')}", f"ran {plural(len(rows), 'pair')}", status=progress is None)
        command = provenance.command()  # the workers' processes record the batch's command line, not their own
        futures = [client.submit(run_pair, row, force, timeout, command, pure=False, key=f"rotflow-pair-{i}")
                   for i, row in enumerate(rows)]
        index = {f.key: i for i, f in enumerate(futures)}
        results = [None] * len(rows)
        for fut in distributed.as_completed(futures):
            i = index[fut.key]
            try:
                results[i] = fut.result()
            except Exception as exc:  # the worker itself died: record it, go on
                results[i] = _result(rows[i], status="failed", error=f"worker failure: {_one_line(exc)}", seconds=0.0)
            if progress is not None:
                progress(1)
    return results


@contextmanager
def dask_client(workers: int = 2, scheduler=None, what: str = "rotflow batch"):
    """``(client, distributed)`` of ``scheduler`` or of a local cluster started here, SIGINT ignored while it starts (the
    workers inherit that, so Ctrl-C is the caller's); ImportError names the extra when dask.distributed is missing."""
    from .._optional import require

    distributed = require("distributed", what)
    if scheduler:
        client = distributed.Client(scheduler)
        cluster = None
    else:
        begin(f"starting a local dask cluster of {plural(workers, 'worker')}", f"started {plural(workers, 'dask worker')}")
        previous = signal.signal(signal.SIGINT, signal.SIG_IGN) if threading.current_thread() is threading.main_thread() else None
        try:
            cluster = distributed.LocalCluster(n_workers=int(workers), threads_per_worker=1, processes=True,
                                               dashboard_address=None, silence_logs=50)
        finally:
            if previous is not None:
                signal.signal(signal.SIGINT, previous)
        client = distributed.Client(cluster)
    try:
        yield client, distributed
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def write_summary(path, results: list[dict], *, force: bool = True) -> None:
    """Write the results as a CSV of :data:`SUMMARY_FIELDS` (missing fields empty), atomically."""
    from ..io import atomic_paths

    with atomic_paths(path, force=force) as (tmp,):
        with open(tmp, "w", newline="") as fh:
            w = csv.DictWriter(fh, fieldnames=SUMMARY_FIELDS, extrasaction="ignore")
            w.writeheader()
            for r in results:
                w.writerow({k: r.get(k, "") for k in SUMMARY_FIELDS})


def summary_is_ours(path: Path) -> bool:
    """Whether ``path`` is a summary rotflow wrote (its header is ours): a rerun may replace it."""
    try:
        if not os.path.isfile(path):  # never open a FIFO or a device
            return False
        with open(path, newline="") as fh:
            return fh.readline().strip() == ",".join(SUMMARY_FIELDS)
    except (OSError, UnicodeDecodeError):
        return False
