"""Hostile tests of rotflow's safety promises (docs/safety.md), through the command line.

Each case below is a function registered under an id; ``test_safety[ID]`` reports its outcome.
The cases run all at once before the first report (the module fixture ``outcomes``), in threads:
the cheap ones in warm forked children (``safety.ZygotePool``), the ones that need a real process
(signals, two writers, the batch's child processes, a fresh interpreter's stderr) through
``safety.spawn``, at most two at a time. A case fails by raising; its assertion message holds the
command, exit code and stderr to reproduce it.

The promises (numbers as in the brief): 1 ownership of outputs, 2 batch confinement, 3 reading only
what was named, 4 resource bounds, 5 one error path, 6 values, 7 viewer text.
"""

from __future__ import annotations

import csv
import fcntl
import functools
import html
import io
import json
import os
import re
import shutil
import signal
import socket
import stat
import struct
import threading
import time
import zlib
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest

from safety import (BENT, DATA, REFUSE_SECONDS, SREP, WALL_LIMIT, Tree, ZygotePool, assert_clean, assert_ok, assert_refused, bent, curve, leftovers,
                    make_decoy, make_samples, named, open_paths, session_processes, spawn, srep_header, strict_json,
                    wait_for, write_gifti, write_vtk_ascii, run_cli)

# The module fixture runs every case of the session at once: keep them on one xdist worker
# (``--dist loadgroup``), or each worker would run all of them.
pytestmark = pytest.mark.xdist_group("safety")

A, B = BENT / "g01_bent00.vtk", BENT / "g01_bent05.vtk"
ELL, HIP = SREP / "ellipsoid-5x5", SREP / "hippocampus-5x5"
SPOKES = ("up.vtp", "down.vtp", "crest.vtp")


def interp(*extra, a=A, b=B):
    return ["interpolate", str(a), str(b), *map(str, extra)]


# -- the registry ---------------------------------------------------------------------------------

CASES: dict = {}  # id -> (function(ctx), needs a fresh process)


def case(name: str, *, fresh: bool = False):
    def register(fn):
        assert name not in CASES, f"duplicate case id {name}"
        CASES[name] = (fn, fresh)
        return fn
    return register


def family(prefix: str, table: dict, fn, *, fresh: bool = False):
    """Register ``fn(ctx, **kwargs)`` once per row of ``table`` (id suffix -> kwargs)."""
    for suffix, kwargs in table.items():
        case(f"{prefix}-{suffix}", fresh=fresh)(functools.partial(fn, **kwargs))


class Ctx:
    """What a case gets: its own empty folder, the shared pristine samples, and the runners."""

    def __init__(self, tmp: Path, pool: ZygotePool, gate: threading.Semaphore, samples: dict):
        self.tmp, self.pool, self.gate, self.samples = tmp, pool, gate, samples

    def run(self, *argv, cwd=None, **kw):
        """A warm forked child (limits applied) running ``rotflow.cli.main.main(argv)``."""
        return self.pool.run([str(a) for a in argv], cwd or self.tmp, **kw)

    def fresh(self, *argv, cwd=None, **kw):
        """A fresh ``python -m rotflow`` (for what a forked child cannot show)."""
        with self.gate:
            return run_cli([str(a) for a in argv], cwd or self.tmp, **kw)


def _dirname(name: str) -> str:
    return re.sub(r"[^\w.-]", "_", name)[:80]


class _Outcomes(dict):
    def __repr__(self):  # pytest prints fixture values in failure reports: keep it one line
        return f"<{len(self) - 1} safety cases>"


@pytest.fixture(scope="module")
def outcomes(request, tmp_path_factory):
    """Run every selected case (in parallel) and return {id: exception or None}."""
    wanted = [it.callspec.params["name"] for it in request.session.items
              if getattr(getattr(it, "module", None), "__name__", None) == __name__ and hasattr(it, "callspec") and "name" in it.callspec.params]
    root = tmp_path_factory.mktemp("safety")
    data_before = Tree(DATA)
    samples = make_samples(root / "_samples")
    pool = ZygotePool(2)
    gate = threading.Semaphore(2)  # fresh interpreters at a time (2 cores)
    results = {}

    def one(name):
        fn, _ = CASES[name]
        tmp = root / _dirname(name)
        tmp.mkdir()
        try:
            fn(Ctx(tmp, pool, gate, samples))
            return name, None
        except BaseException as exc:  # noqa: BLE001 - reported by the case's own test
            return name, exc

    fresh = [n for n in wanted if CASES[n][1]]
    warm = [n for n in wanted if not CASES[n][1]]
    try:
        with ThreadPoolExecutor(3) as slow, ThreadPoolExecutor(2) as quick:
            futures = [slow.submit(one, n) for n in fresh] + [quick.submit(one, n) for n in warm]
            for f in futures:
                name, exc = f.result()
                results[name] = exc
    finally:
        pool.close()
    results["_data"] = data_before
    return _Outcomes(results)


# == 1. ownership of outputs =======================================================================

def _npz_pair(folder: Path, name_a="a.npz", name_b="b.npz"):
    (p0, f0), (p1, _) = bent(0), bent(5)
    folder.mkdir(parents=True, exist_ok=True)
    np.savez(folder / name_a, points=p0, faces=f0)
    np.savez(folder / name_b, points=p1, faces=f0)
    return folder / name_a, folder / name_b


def _made(ctx, out, *extra, cwd=None, a=A, b=B):
    """A real rotflow output (to replace or tamper with)."""
    r = ctx.run(*interp("-o", out, "--steps", 3, *extra, a=a, b=b), cwd=cwd or ctx.tmp)
    assert_ok(r)
    return Path(cwd or ctx.tmp) / out


# The working folder, its parents and what resolves to them: refused with or without --force.
CWD_TARGETS = {"dot": ".", "dotdot": "..", "dot-slash": "./", "sub-dotdot": "sub/..", "back-into-cwd": "../work",
               "cwd-absolute": "{work}", "grandparent": "../..", "parent-absolute": "{up}", "root": "/",
               "pvd-whose-folder-is-cwd": "../work.pvd", "npz-named-dot": "./."}


def _own_cwd(ctx, target, force):
    up = ctx.tmp / "up"
    work = up / "work"
    (work / "sub").mkdir(parents=True)
    make_decoy(work / "mine")
    (work / "notes.txt").write_text("the user's\n")
    tree = Tree(ctx.tmp)
    r = ctx.run(*interp("-o", target.format(work=work, up=up), *(["--force"] if force else [])), cwd=work)
    assert_refused(r, tree=ctx.tmp, trees=[tree])


for _k, _t in CWD_TARGETS.items():
    case(f"own-cwd-{_k}")(functools.partial(_own_cwd, target=_t, force=False))
    case(f"own-cwd-{_k}-force")(functools.partial(_own_cwd, target=_t, force=True))


def _own_user_folder(ctx, out, decoy=True):
    if decoy:
        make_decoy(ctx.tmp / "mine")
    else:
        (ctx.tmp / "mine").mkdir()
    tree = Tree(ctx.tmp)
    r = ctx.run(*interp("-o", out, "--force"))
    assert_refused(r, tree=ctx.tmp, trees=[tree], mentions=("mine",))


family("own-user-folder", {"folder": dict(out="mine"), "pvd": dict(out="mine.pvd"),
                           "empty-folder": dict(out="mine", decoy=False), "absolute": dict(out="{abs}")},
       lambda ctx, out, decoy=True: _own_user_folder(ctx, out.replace("{abs}", str(ctx.tmp / "mine")), decoy))


def _t_extra_file(d):
    (d / "mine.txt").write_text("mine")


def _t_extra_nested(d):
    (d / "sub").mkdir()
    (d / "sub" / "mine.txt").write_text("mine")


def _t_extra_empty_folder(d):
    (d / "sub").mkdir()  # an empty folder of the user's: rotflow did not write it either


def _t_grown(d):
    f = sorted(p for p in d.iterdir() if p.suffix == ".vtk")[0]
    with open(f, "ab") as fh:
        fh.write(b"user's addition\n")


def _t_link(d):
    f = sorted(p for p in d.iterdir() if p.suffix == ".vtk")[0]
    f.unlink()
    f.symlink_to(d.parent / "outside" / "precious-0.dat")


def _t_marker(state):
    def tamper(d):
        m = d / ".rotflow-output.json"
        info = json.loads(m.read_text())
        info["state"] = state
        m.write_text(json.dumps(info))
    return tamper


def _t_marker_garbage(d):
    (d / ".rotflow-output.json").write_text("{ not json")


def _t_marker_removed(d):
    (d / ".rotflow-output.json").unlink()


def _t_fifo(d):
    os.mkfifo(d / "pipe")


def _t_hidden(d):
    (d / ".mine").write_text("hidden but mine")


TAMPER = {"extra-file": _t_extra_file, "extra-nested-file": _t_extra_nested, "extra-empty-folder": _t_extra_empty_folder,
          "listed-file-grown": _t_grown, "listed-file-now-a-link": _t_link, "marker-partial": _t_marker("partial"),
          "marker-garbage": _t_marker_garbage, "marker-removed": _t_marker_removed, "extra-fifo": _t_fifo,
          "extra-hidden-file": _t_hidden}


def _own_tampered(ctx, tamper, pvd=False):
    """A folder rotflow made, then changed by the user: replaced by no --force."""
    make_decoy(ctx.tmp / "outside")
    out = _made(ctx, "made.pvd" if pvd else "made")
    tamper(out.with_suffix("") if pvd else out)
    tree = Tree(ctx.tmp)
    r = ctx.run(*interp("-o", out.name, "--force"))
    assert_refused(r, tree=ctx.tmp, trees=[tree], mentions=("made",))


family("own-tampered", {k: dict(tamper=t) for k, t in TAMPER.items()}, _own_tampered)
family("own-tampered-pvd", {"extra-file": dict(tamper=_t_extra_file, pvd=True),
                            "marker-removed": dict(tamper=_t_marker_removed, pvd=True)}, _own_tampered)


@case("own-replace-own-outputs-with-force")
def _own_replace(ctx):
    """The positive control of the refusals above: rotflow's own outputs are replaced with --force."""
    for out in ("made", "series.pvd", "made.npz", "made.html"):
        _made(ctx, out)
        r = ctx.run(*interp("-o", out, "--steps", 4, "--force"))
        assert_ok(r, tree=ctx.tmp)
    with np.load(ctx.tmp / "made.npz") as z:
        assert z["positions"].shape == (4, 492, 3)
    assert len(list((ctx.tmp / "made").glob("*.vtk"))) == 4 and len(list((ctx.tmp / "series").glob("*.vtp"))) == 4


@case("own-exists-without-force")
def _own_exists(ctx):
    for out in ("made.npz", "made"):
        _made(ctx, out)
    tree = Tree(ctx.tmp)
    for out in ("made.npz", "made"):
        assert_refused(ctx.run(*interp("-o", out)), tree=ctx.tmp, trees=[tree], mentions=(out, "exists"))


def _own_input(ctx, out, extra=(), link=None):
    a, b = _npz_pair(ctx.tmp / "in")
    shutil.copy(a, ctx.tmp / "in" / "k.npz")
    if link == "hard":
        os.link(a, ctx.tmp / "in" / "h.npz")
    if link == "folder-link":
        (ctx.tmp / "lnk").symlink_to("in")
    tree = Tree(ctx.tmp)
    r = ctx.run(*interp("-o", out, "--force", *extra, a="in/a.npz", b="in/b.npz"))
    assert_refused(r, tree=ctx.tmp, trees=[tree], mentions=(named(Path(out).name if "lnk" not in out else out),))


family("own-output-is-input", {
    "source": dict(out="in/a.npz"), "target": dict(out="in/b.npz"), "source-dot-slash": dict(out="./in/a.npz"),
    "source-via-dotdot": dict(out="in/../in/a.npz"), "source-absolute": dict(out="{abs}"),
    "hardlink-of-source": dict(out="in/h.npz", link="hard"), "key": dict(out="in/k.npz", extra=("--key", "in/k.npz@0.5")),
    "source-through-folder-link": dict(out="lnk/a.npz", link="folder-link"),
    "folder-holding-inputs": dict(out="in"), "pvd-whose-folder-holds-inputs": dict(out="in.pvd"),
}, lambda ctx, out, **kw: _own_input(ctx, out.replace("{abs}", str(ctx.tmp / "in" / "a.npz")), **kw))


@case("own-output-folder-of-rotflow-holds-input")
def _own_folder_holds_input(ctx):
    """rotflow's own folder, complete and untouched, is still never replaced while it holds an input."""
    out = _made(ctx, "frames", "--format", ".vtp")
    frames = sorted(out.glob("*.vtp"))
    tree = Tree(ctx.tmp)
    r = ctx.run(*interp("-o", "frames", "--force", a=frames[0], b=frames[-1]))
    assert_refused(r, tree=ctx.tmp, trees=[tree], mentions=("frames",))
    r = ctx.run(*interp("-o", "frames.pvd", "--force", a=frames[0], b=frames[-1]))
    assert_refused(r, tree=ctx.tmp, trees=[tree], mentions=("frames",))


@case("own-pvd-folder-of-rotflow-holds-input")
def _own_pvd_holds_input(ctx):
    _made(ctx, "s.pvd")
    frames = sorted((ctx.tmp / "s").glob("*.vtp"))
    tree = Tree(ctx.tmp)
    r = ctx.run(*interp("-o", "s.pvd", "--force", a=frames[0], b=frames[-1]))
    assert_refused(r, tree=ctx.tmp, trees=[tree], mentions=("s",))


def _own_link(ctx, kind):
    make_decoy(ctx.tmp / "mine")
    if kind == "to-user-file":
        (ctx.tmp / "link.npz").symlink_to(ctx.tmp / "mine" / "precious-0.dat")
        out = "link.npz"
    elif kind == "to-own-folder":
        _made(ctx, "real")
        (ctx.tmp / "link").symlink_to("real")
        out = "link"
    elif kind == "to-own-npz":
        _made(ctx, "real.npz")
        (ctx.tmp / "link.npz").symlink_to("real.npz")
        out = "link.npz"
    elif kind == "dangling":
        (ctx.tmp / "link.npz").symlink_to(ctx.tmp / "nowhere" / "x.npz")
        out = "link.npz"
    elif kind == "pvd-folder-is-link":
        (ctx.tmp / "link").symlink_to("mine")
        out = "link.pvd"
    else:  # a .pvd that is a link
        _made(ctx, "real.pvd")
        (ctx.tmp / "link.pvd").symlink_to("real.pvd")
        out = "link.pvd"
    tree = Tree(ctx.tmp)
    r = ctx.run(*interp("-o", out, "--force"))
    assert_refused(r, tree=ctx.tmp, trees=[tree], mentions=("link",))
    assert not (ctx.tmp / "nowhere").exists()


family("own-symlink", {k: dict(kind=k) for k in ("to-user-file", "to-own-folder", "to-own-npz", "dangling",
                                                  "pvd-folder-is-link", "pvd-is-link")}, _own_link)


def _own_special(ctx, make, out, force=True):
    make(ctx.tmp)
    tree = Tree(ctx.tmp)
    r = ctx.run(*interp("-o", out, *(["--force"] if force else [])))
    assert_refused(r, tree=ctx.tmp, trees=[tree], mentions=(Path(out).stem,))


def _fifo(name):
    return lambda d: os.mkfifo(d / name)


def _sock(name):
    def make(d):
        s = socket.socket(socket.AF_UNIX)
        s.bind(str(d / name))
        s.close()
    return make


family("own-special", {
    "fifo-npz": dict(make=_fifo("f.npz"), out="f.npz", force=False), "fifo-npz-force": dict(make=_fifo("f.npz"), out="f.npz"),
    "fifo-folder-force": dict(make=_fifo("f"), out="f"), "fifo-pvd-folder-force": dict(make=_fifo("f"), out="f.pvd"),
    "fifo-html-force": dict(make=_fifo("f.html"), out="f.html"), "socket-npz-force": dict(make=_sock("s.npz"), out="s.npz"),
}, _own_special)


@case("own-special-dev-null-force")
def _own_dev_null(ctx):
    r = ctx.run(*interp("-o", "/dev/null", "--force"))
    assert_refused(r, tree=ctx.tmp, mentions=("/dev/null",))
    assert stat.S_ISCHR(os.lstat("/dev/null").st_mode)


@case("own-lock-is-a-link-to-a-user-file")
def _own_lock_link(ctx):
    """A planted lock name linked to the user's file: the user's file must not be truncated."""
    make_decoy(ctx.tmp / "mine")
    (ctx.tmp / ".out.npz.rotflow-lock").symlink_to(ctx.tmp / "mine" / "precious-0.dat")
    mine = Tree(ctx.tmp / "mine")
    r = ctx.run(*interp("-o", "out.npz"))
    assert_clean(r, mentions=("out.npz",))
    mine.assert_unchanged()
    assert set(leftovers(ctx.tmp)) <= {".out.npz.rotflow-lock"}


@case("own-lock-held-by-another-process")
def _own_lock_held(ctx):
    """While another process holds the output's lock, a run fails at once naming the output."""
    lock = ctx.tmp / ".held.npz.rotflow-lock"
    fd = os.open(lock, os.O_RDWR | os.O_CREAT, 0o644)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        os.write(fd, b"1")
        r = ctx.run(*interp("-o", "held.npz"))
    finally:
        os.close(fd)
        lock.unlink()
    assert_refused(r, tree=ctx.tmp, mentions=("held.npz",), max_seconds=5)
    assert not (ctx.tmp / "held.npz").exists()


@case("own-stale-named-user-folder-kept")
def _own_stale_user_folder(ctx):
    """A folder named like a temporary but without rotflow's marker is the user's: kept."""
    mine = make_decoy(ctx.tmp / ".out.partial-424242")
    r = ctx.run(*interp("-o", "out", "--steps", 3))
    assert_ok(r)
    mine.assert_unchanged()
    assert set(leftovers(ctx.tmp)) <= {".out.partial-424242"}


@case("own-stale-named-link-to-user-file")
def _own_stale_link(ctx):
    make_decoy(ctx.tmp / "mine")
    (ctx.tmp / ".out.npz.partial-424242.npz").symlink_to(ctx.tmp / "mine" / "precious-0.dat")
    mine = Tree(ctx.tmp / "mine")
    assert_ok(ctx.run(*interp("-o", "out.npz", "--steps", 3)))
    mine.assert_unchanged()


def _own_misc(ctx, out, setup=None, mentions=()):
    if setup:
        setup(ctx.tmp)
    tree = Tree(ctx.tmp)
    assert_refused(ctx.run(*interp("-o", out, "--force")), tree=ctx.tmp, trees=[tree], mentions=mentions)


family("own-wrong-kind", {
    "npz-is-a-folder": dict(out="x.npz", setup=lambda d: (d / "x.npz").mkdir(), mentions=("x.npz",)),
    "folder-is-a-file": dict(out="x", setup=lambda d: (d / "x").write_text("mine"), mentions=("x",)),
    "pvd-folder-is-a-file": dict(out="x.pvd", setup=lambda d: (d / "x").write_text("mine"), mentions=("x",)),
    "parent-is-a-file": dict(out="afile/out.npz", setup=lambda d: (d / "afile").write_text("mine"), mentions=("afile",)),
    "name-too-long": dict(out="n" * 300 + ".npz"),
    "empty-name": dict(out=""),
}, _own_misc)


# -- two writers, signals, a killed run ------------------------------------------------------------

def _race(ctx, out, token):
    with ctx.gate:
        runs = [spawn(interp("-o", out, "--steps", 4000), ctx.tmp, timeout=90) for _ in range(2)]
        res = [r.wait() for r in runs]
    codes = sorted(r.code for r in res)
    assert codes == [0, 2], f"two writers of one output: exits {codes}, expected exactly one 0 and one 2" + "".join(
        r.describe() for r in res)
    loser = res[0] if res[0].code == 2 else res[1]
    assert_refused(loser, mentions=(token,), max_seconds=60)
    assert leftovers(ctx.tmp) == []


case("lock-two-writers-npz", fresh=True)(functools.partial(_race, out="race.npz", token=named("race.npz")))
case("lock-two-writers-pvd", fresh=True)(functools.partial(_race, out="race.pvd", token=named("race.pvd")))


def _partial_seen(folder):
    return any(".partial-" in n for n in os.listdir(folder))


def _interrupt(ctx, out, sig, extra=()):
    with ctx.gate:
        run = spawn(interp("-o", out, "--steps", 4000, *extra), ctx.tmp, timeout=90)
        reached = wait_for(lambda: _partial_seen(ctx.tmp) or run.poll(), 60)
        mid = reached and not run.poll()
        if mid:
            time.sleep(0.3)  # well inside the writing of 4000 frames
            run.signal(sig)
        r = run.wait()
    assert mid, f"the run was not caught writing (precondition){r.describe()}"
    want = 143 if sig == signal.SIGTERM else 130
    assert r.code == want, f"expected exit {want} after {signal.Signals(sig).name}{r.describe()}"
    assert "Traceback" not in r.stderr and len(r.stderr.splitlines()) <= 1 and r.stdout == "", f"not quiet{r.describe()}"
    assert leftovers(ctx.tmp) == [], f"left {leftovers(ctx.tmp)}{r.describe()}"
    assert sorted(os.listdir(ctx.tmp)) == [], f"left {sorted(os.listdir(ctx.tmp))}{r.describe()}"


family("signal", {
    "term-pvd": dict(out="big.pvd", sig=signal.SIGTERM), "int-pvd": dict(out="big.pvd", sig=signal.SIGINT),
    "term-npz": dict(out="big.npz", sig=signal.SIGTERM), "int-folder": dict(out="big", sig=signal.SIGINT, extra=("--format", ".vtp")),
}, _interrupt, fresh=True)


def _killed(ctx, out, extra=()):
    with ctx.gate:
        run = spawn(interp("-o", out, "--steps", 4000, *extra), ctx.tmp, timeout=90)
        reached = wait_for(lambda: _partial_seen(ctx.tmp) or run.poll(), 60)
        mid = reached and not run.poll()
        if mid:
            time.sleep(0.3)
            run.signal(signal.SIGKILL)
        r = run.wait()
    assert mid and r.code == -signal.SIGKILL, f"the run was not killed mid-write (precondition){r.describe()}"
    stale = leftovers(ctx.tmp)
    assert any(".partial-" in s for s in stale), f"a killed run left no temporary (precondition): {stale}"
    again = ctx.run(*interp("-o", out, "--steps", 3, *extra))
    assert_ok(again, tree=ctx.tmp)
    assert (ctx.tmp / out).exists()


family("sigkill-then-rerun", {"pvd": dict(out="k.pvd"), "npz": dict(out="k.npz"), "folder": dict(out="k", extra=("--format", ".vtp"))},
       _killed, fresh=True)


# -- a full disk (RLIMIT_FSIZE: each file may hold at most `fsize` bytes) --------------------------

def _disk_full(ctx, out, fsize=4096, extra=(), pair=None, fresh=False):
    a, b = ctx.samples[pair] if pair else (A, B)
    runner = ctx.fresh if fresh else ctx.run
    r = runner(*interp("-o", out, *extra, a=a, b=b), fsize=fsize)
    assert_refused(r, tree=ctx.tmp, mentions=("no space", named(out)))
    assert os.listdir(ctx.tmp) == [], f"left {os.listdir(ctx.tmp)}"


family("disk-full", {
    "vtp-folder": dict(out="frames", extra=("--format", ".vtp")), "vtk-folder": dict(out="frames"),
    "pvd": dict(out="s.pvd", fresh=True), "npz": dict(out="s.npz"), "html": dict(out="s.html"),
    "gif": dict(out="s.gif", extra=("--steps", 5)), "mp4": dict(out="s.mp4", extra=("--steps", 5)), "png": dict(out="s.png"),
    "ply-folder": dict(out="frames", extra=("--format", ".ply")), "stl-folder": dict(out="frames", extra=("--format", ".stl")),
    "gii-folder": dict(out="frames", extra=("--format", ".gii")), "csv-curve-folder": dict(out="frames", pair="csv", fsize=512),
    "srep-folder": dict(out="srep", pair="srep-xml", fresh=True), "srep-json-folder": dict(out="srep", pair="srep-json"),
    "m3d-folder": dict(out="srep", pair="m3d"), "srep-pvd": dict(out="srep.pvd", pair="srep-xml"),
}, _disk_full)


# == 2. batch confinement ==========================================================================

def _manifest(path: Path, rows, header=("source", "target", "output", "options")):
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        if header:
            w.writerow(header)
        w.writerows(rows)
    return path


def _batch_refused(ctx, rows, args=(), setup=None, mentions=(), raw=None):
    root = ctx.tmp / "root"
    (root / "data").mkdir(parents=True)
    shutil.copy(A, root / "a.vtk"), shutil.copy(B, root / "b.vtk"), shutil.copy(A, root / "data" / "a.vtk")
    make_decoy(ctx.tmp / "outside")
    if setup:
        setup(root)
    m = root / "m.csv"
    if raw is not None:
        m.write_bytes(raw)
    else:
        _manifest(m, rows)
    tree = Tree(ctx.tmp)
    r = ctx.run("batch", m, *args, cwd=root, forbid=["rotflow.cli.batch.run_batch"])
    assert_refused(r, tree=ctx.tmp, trees=[tree], mentions=mentions)


def _row(options="", output="out/x.npz", source="a.vtk", target="b.vtk"):
    return [(source, target, output, options)]


GOOD = ("a.vtk", "b.vtk", "out/good.npz", "--steps 3")
BATCH_REFUSED = {
    # options outside the allow-list
    "opt-force": dict(rows=_row("--force")), "opt-force-after-good": dict(rows=_row("--steps 3 --force")),
    "opt-short-o": dict(rows=_row("-o elsewhere.npz")), "opt-output": dict(rows=_row("--output=elsewhere.npz")),
    "opt-short-o-attached": dict(rows=_row("-o/tmp/x.npz")), "opt-max-vertices": dict(rows=_row("--max-vertices 5")),
    "opt-quiet": dict(rows=_row("--quiet")), "opt-q": dict(rows=_row("-q")), "opt-unknown": dict(rows=_row("--bogus 1")),
    "opt-abbreviated-steps": dict(rows=_row("--ste 5")), "opt-abbreviated-force": dict(rows=_row("--forc")),
    "opt-help": dict(rows=_row("--help")), "opt-workers": dict(rows=_row("--workers 3")),
    "opt-summary": dict(rows=_row("--summary x.csv")), "opt-scheduler": dict(rows=_row("--scheduler tcp://1.2.3.4:1")),
    "opt-positional": dict(rows=_row("extra.vtk")), "opt-unbalanced-quote": dict(rows=_row("--times '0,1")),
    "opt-method-both": dict(rows=_row("--method both")), "opt-bad-choice": dict(rows=_row("--align sideways")),
    "opt-force-in-second-row": dict(rows=[GOOD, ("a.vtk", "b.vtk", "out/y.npz", "--force")]),
    # outputs outside the root
    "out-absolute": dict(rows=_row(output="{outside}/x.npz")), "out-dotdot": dict(rows=_row(output="../x.npz")),
    "out-dotdot-deep": dict(rows=_row(output="sub/../../x.npz")), "out-dotdot-inside": dict(rows=_row(output="sub/../x.npz")),
    "out-tilde": dict(rows=_row(output="~/x.npz")), "out-root-itself": dict(rows=_row(output=".")),
    "out-link-leaves-root": dict(rows=_row(output="link/x.npz"), setup=lambda r: (r / "link").symlink_to(r.parent / "outside")),
    "out-file-link-leaves-root": dict(rows=_row(output="l.npz"),
                                      setup=lambda r: (r / "l.npz").symlink_to(r.parent / "outside" / "precious-0.dat")),
    "out-empty": dict(rows=_row(output="")),
    # two rows, one output; outputs that are inputs
    "dup-same": dict(rows=[GOOD, GOOD]), "dup-dot-slash": dict(rows=[GOOD, ("a.vtk", "b.vtk", "./out/good.npz", "")]),
    "dup-double-slash": dict(rows=[GOOD, ("a.vtk", "b.vtk", "out//good.npz", "")]),
    "dup-pvd-and-its-folder": dict(rows=[("a.vtk", "b.vtk", "s.pvd", ""), ("a.vtk", "b.vtk", "s", "")]),
    "out-holds-other-output": dict(rows=[("a.vtk", "b.vtk", "out", ""), GOOD]),
    "out-is-source": dict(rows=_row(output="a.vtk")), "out-is-target": dict(rows=_row(output="b.vtk")),
    "out-is-manifest": dict(rows=_row(output="m.csv")), "out-folder-holds-source": dict(rows=_row(output="data", source="data/a.vtk")),
    "out-pvd-folder-holds-source": dict(rows=_row(output="data.pvd", source="data/a.vtk")),
    "out-is-key": dict(rows=_row(options="--key data/a.vtk@0.5", output="data/a.vtk")),
    # the manifest itself and the summary
    "summary-is-manifest": dict(rows=[GOOD], args=("--summary", "m.csv")),
    "summary-is-input": dict(rows=[GOOD], args=("--summary", "a.vtk")),
    "summary-is-user-file": dict(rows=[GOOD], args=("--summary", "{outside}/precious-0.dat")),
    "manifest-no-columns": dict(rows=[("a.vtk", "b.vtk")], raw=b"a,b\n1,2\n"),
    "manifest-binary": dict(rows=[], raw=bytes(range(256)) * 8), "manifest-empty": dict(rows=[], raw=b""),
    "manifest-more-cells": dict(rows=[], raw=b"source,target,output\na.vtk,b.vtk,out/x.npz,--steps 3,extra\n"),
    "timeout-zero": dict(rows=[GOOD], args=("--timeout", "0")), "timeout-nan": dict(rows=[GOOD], args=("--timeout", "nan")),
    "timeout-negative": dict(rows=[GOOD], args=("--timeout", "-1")), "timeout-inf": dict(rows=[GOOD], args=("--timeout", "inf")),
    "workers-zero": dict(rows=[GOOD], args=("--workers", "0")), "workers-many": dict(rows=[GOOD], args=("--workers", "100000")),
}


def _batch_case(ctx, rows, args=(), **kw):
    outside = str(ctx.tmp / "outside")
    rows = [tuple(c.replace("{outside}", outside) for c in r) for r in rows]
    args = tuple(a.replace("{outside}", outside) for a in args)
    _batch_refused(ctx, rows, args=args, **kw)


family("batch-refused", BATCH_REFUSED, _batch_case)


def _kill_pair_process(batch_pid: int, lock_name: str) -> bool:
    """SIGKILL the batch child process that is writing the output whose lock is ``lock_name``."""
    for pid, cmd in session_processes(batch_pid):
        if "rotflow.cli.batch" in cmd and "serve" in cmd and any(p.endswith(lock_name) for p in open_paths(pid)):
            os.kill(pid, signal.SIGKILL)
            return True
    return False


@case("batch-timeout-crash-and-bad-pairs-recorded", fresh=True)
def _batch_run(ctx):
    """One batch: a good pair, a pair too slow for --timeout (5000 animation frames), a pair whose
    process is SIGKILLed mid-write (as the OOM killer would), a pair that does not correspond and a
    pair whose output is the user's folder. The batch goes on, exits 1, records each, leaves nothing."""
    root = ctx.tmp
    shutil.copy(A, root / "a.vtk"), shutil.copy(B, root / "b.vtk")
    np.savetxt(root / "short.csv", curve(0), delimiter=",")
    mine = make_decoy(root / "mine")
    _manifest(root / "m.csv", [("a.vtk", "b.vtk", "out/good.npz", "--steps 5"),
                               ("a.vtk", "b.vtk", "out/slow.gif", "--steps 5000"),
                               ("a.vtk", "b.vtk", "out/crash.gif", "--steps 5000"),
                               ("a.vtk", "short.csv", "out/bad.npz", ""),
                               ("a.vtk", "b.vtk", "mine", "--steps 3")])
    with ctx.gate:
        run = spawn(["batch", "m.csv", "--workers", "2", "--timeout", "30"], root, timeout=180)  # 30 s: a good pair under a loaded suite
        killed = wait_for(lambda: _kill_pair_process(run.pid, ".crash.gif.rotflow-lock") or run.poll(), 100, step=0.1)
        r = run.wait()
    assert killed and r.code is not None, f"never saw the crash pair's process{r.describe()}"
    assert r.code == 1 and not r.timed_out, f"expected exit 1 (pairs failed, batch finished){r.describe()}"
    assert r.stderr == "", f"stderr not empty{r.describe()}"
    with open(root / "m-summary.csv", newline="") as fh:
        status = {row["output"]: (row["status"], row["error"]) for row in csv.DictReader(fh)}
    by_name = {Path(k).name: v for k, v in status.items()}
    assert by_name["good.npz"][0] == "ok", status
    assert by_name["slow.gif"][0] == "timed out", status
    assert by_name["crash.gif"][0] == "failed" and "ended" in by_name["crash.gif"][1], status
    assert by_name["bad.npz"][0] == "failed", status
    assert by_name["mine"][0] == "failed", status
    with np.load(root / "out" / "good.npz") as z:
        assert z["positions"].shape == (5, 492, 3)
    assert sorted(p.name for p in (root / "out").iterdir()) == ["good.npz", "good.npz.metrics.json"]
    mine.assert_unchanged()
    assert leftovers(root) == []


# == 3. reading only what was named =================================================================

def _metrics(r):
    return strict_json(r.stdout, r)["metrics"]


SREP_OK = {  # spoke names in the header -> read from the header's folder (never the working folder)
    "parent-relative": "../{n}", "plain-relative": "{n}", "dot-relative": "./{n}", "absolute-to-cwd": "{cwd}/{n}",
    "original-repository-path": "bookFigure/mcfEll/{n}", "out-and-back": "../H/{n}", "spaces-around": "  {n}  ",
    "proc-self-cwd": "/proc/self/cwd/{n}",
}
SREP_REFUSED = {  # the header's folder lacks the files: refused, though the working folder has them
    "missing-plain": dict(fmt="{n}"), "missing-parent": dict(fmt="../{n}"), "missing-absolute": dict(fmt="{cwd}/{n}"),
    "missing-other-folder": dict(fmt="../other/{n}"), "dev-zero": dict(fmt="/dev/zero", has=True),
    "the-folder-itself": dict(fmt=".", has=True), "the-header-itself": dict(fmt="header.xml", has=True),
    "missing-original-repository-path": dict(fmt="bookFigure/mcfEll/{n}"),
}


def _srep_world(ctx, has=True):
    """cwd/H/header.xml (the ellipsoid's spokes in H) while cwd, cwd/other and cwd/bookFigure/mcfEll
    hold the hippocampus's spoke files under the same names: a reader that looks anywhere but H reads
    different numbers."""
    cwd = ctx.tmp / "cwd"
    h = cwd / "H"
    for d in (h, cwd / "other", cwd / "bookFigure" / "mcfEll"):
        d.mkdir(parents=True)
    for n in SPOKES:
        if has:
            shutil.copy(ELL / n, h / n)
        for d in (cwd, cwd / "other", cwd / "bookFigure" / "mcfEll"):
            shutil.copy(HIP / n, d / n)
    return cwd, h


def _srep_reference(ctx):
    ref = ctx.run("compare", ELL / "header.xml", HIP / "header.xml", "--json", cwd=ctx.tmp)
    assert_ok(ref, json_out=True)
    return _metrics(ref)


def _srep_ok(ctx, fmt):
    cwd, h = _srep_world(ctx)
    (h / "header.xml").write_text(srep_header(5, 5, *(fmt.format(n=n, cwd=cwd) for n in SPOKES)))
    # the trap works: the working folder's files give different metrics (else this case proves nothing)
    (cwd / "trap.xml").write_text(srep_header(5, 5, *SPOKES))
    trap = ctx.run("compare", cwd / "trap.xml", HIP / "header.xml", "--json", cwd=cwd)
    assert_ok(trap, json_out=True)
    ref = _srep_reference(ctx)
    assert _metrics(trap) != ref, "precondition: the decoy spoke files must give other metrics"
    tree = Tree(ctx.tmp)
    r = ctx.run("compare", "H/header.xml", HIP / "header.xml", "--json", cwd=cwd)
    assert_ok(r, json_out=True, trees=[tree])
    assert _metrics(r) == ref, f"the spokes were not read from the header's folder{r.describe()}"


def _srep_refused(ctx, fmt, has=False):
    cwd, h = _srep_world(ctx, has=has)
    (h / "header.xml").write_text(srep_header(5, 5, *(fmt.format(n=n, cwd=cwd) for n in SPOKES)))
    tree = Tree(ctx.tmp)
    r = ctx.run("compare", "H/header.xml", HIP / "header.xml", "--json", cwd=cwd)
    assert_refused(r, trees=[tree], mentions=("header.xml",))


family("srep-spokes-from-header-folder", {k: dict(fmt=v) for k, v in SREP_OK.items()}, _srep_ok)
family("srep-spokes-refused", SREP_REFUSED, _srep_refused)


@case("srep-interpolate-reads-header-folder")
def _srep_interpolate(ctx):
    """The same through interpolate: the written models at t = 0 are the header folder's spokes."""
    cwd, h = _srep_world(ctx)
    (h / "header.xml").write_text(srep_header(5, 5, *(f"../{n}" for n in SPOKES)))
    r = ctx.run("interpolate", "H/header.xml", HIP / "header.xml", "-o", "out.npz", "--steps", 3, cwd=cwd)
    ref = ctx.run("interpolate", ELL / "header.xml", HIP / "header.xml", "-o", "ref.npz", "--steps", 3, cwd=ctx.tmp)
    assert_ok(r), assert_ok(ref)
    with np.load(cwd / "out.npz") as z, np.load(ctx.tmp / "ref.npz") as zr:
        assert np.array_equal(z["positions"], zr["positions"]), "the boundary of a different s-rep was written"


def _gifti_external(ctx, where):
    """A GIfTI whose points are an external file: refused (its bytes must reach no output)."""
    import nibabel as nib

    g = ctx.tmp / "g"
    g.mkdir()
    (p0, f0), (p1, _) = bent(0), bent(5)
    secret = (p0 + 1000.25).astype("<f4")
    secret.tofile(ctx.tmp / "secret.bin")
    secret.tofile(g / "secret.bin")
    name = {"absolute": str(ctx.tmp / "secret.bin"), "parent": "../secret.bin", "same-folder": "secret.bin",
            "absolute-faces": str(ctx.tmp / "faces.bin")}[where]
    write_gifti(g / "a.gii", p0, f0)
    write_gifti(g / "b.gii", p1, f0)
    xml = (g / "a.gii").read_text()
    arrays = re.findall(r"<DataArray .*?</DataArray>", xml, flags=re.S)
    k = 1 if where == "absolute-faces" else 0
    if k == 1:
        f0.astype("<i4").tofile(ctx.tmp / "faces.bin")
    da = arrays[k].replace('Encoding="GZipBase64Binary"', 'Encoding="ExternalFileBinary"')
    da = da.replace('ExternalFileName=""', f'ExternalFileName="{html.escape(name)}"')
    da = re.sub(r"<Data>.*?</Data>", "<Data></Data>", da, flags=re.S)
    (g / "a.gii").write_text(xml.replace(arrays[k], da))
    # precondition: a plain GIfTI reader does follow the reference (so refusing it is rotflow's doing)
    loaded = nib.load(str(g / "a.gii")).darrays[k].data
    assert np.array_equal(loaded, secret if k == 0 else f0), "precondition: nibabel reads the external file"
    tree = Tree(ctx.tmp)
    r = ctx.run("interpolate", "a.gii", "b.gii", "-o", "out.npz", "--steps", 3, cwd=g)
    leaked = False
    if (g / "out.npz").exists():
        with np.load(g / "out.npz") as z:
            leaked = np.allclose(z["positions"][0], secret, atol=1e-3)
    assert not leaked, f"the external file's coordinates were written to out.npz{r.describe()}"
    assert_refused(r, tree=ctx.tmp, trees=[tree], mentions=("a.gii",))


family("gifti-external", {k: dict(where=k) for k in ("absolute", "parent", "same-folder", "absolute-faces")}, _gifti_external)


# == 4. resource bounds =============================================================================

def _npy_header(shape, descr="<f8") -> bytes:
    buf = io.BytesIO()
    np.lib.format.write_array_header_1_0(buf, {"descr": descr, "fortran_order": False, "shape": shape})
    return buf.getvalue()


def _crc32_combine(crc1: int, crc2: int, len2: int) -> int:
    """zlib's crc32_combine: the CRC of A+B from those of A and B (for a 10 GB member, in 1 ms)."""
    def times(mat, vec):
        s, i = 0, 0
        while vec:
            if vec & 1:
                s ^= mat[i]
            vec >>= 1
            i += 1
        return s

    def square(mat):
        return [times(mat, mat[n]) for n in range(32)]

    if len2 <= 0:
        return crc1
    odd = [0xEDB88320] + [1 << n for n in range(31)]
    even = square(odd)
    odd = square(even)
    while True:
        even = square(odd)
        if len2 & 1:
            crc1 = times(even, crc1)
        len2 >>= 1
        if not len2:
            break
        odd = square(even)
        if len2 & 1:
            crc1 = times(odd, crc1)
        len2 >>= 1
        if not len2:
            break
    return crc1 ^ crc2


def zip_bomb(path: Path, member="points.npy", gib: int = 10) -> None:
    """A valid .npz whose member inflates to ``gib`` GiB (a float64 (n, 3) array) from ~10 MB:
    one compressed 1 MiB block of zeros, repeated (a full flush makes each block independent)."""
    chunk = 1 << 20
    n_chunks = gib * 1024
    rows = n_chunks * chunk // 24
    head = _npy_header((rows, 3))
    body = rows * 24 - (n_chunks - 1) * chunk  # the first block carries what the header leaves
    co = zlib.compressobj(9, zlib.DEFLATED, -15)
    first = co.compress(head + bytes(body)) + co.flush(zlib.Z_FULL_FLUSH)
    block = co.compress(bytes(chunk)) + co.flush(zlib.Z_FULL_FLUSH)
    last = co.flush()
    crc = zlib.crc32(head + bytes(body))
    zc = zlib.crc32(bytes(chunk))
    k, acc, acc_len = n_chunks - 1, 0, 0  # CRC of (n_chunks - 1) zero blocks by doubling
    p, p_len = zc, chunk
    while k:
        if k & 1:
            acc = _crc32_combine(acc, p, p_len) if acc_len else p
            acc_len += p_len
        p, p_len = _crc32_combine(p, p, p_len), 2 * p_len
        k >>= 1
    crc = _crc32_combine(crc, acc, acc_len)
    usize = len(head) + rows * 24
    csize = len(first) + len(block) * (n_chunks - 1) + len(last)
    name = member.encode()
    z64 = struct.pack("<HHQQ", 1, 16, usize, csize)
    local = struct.pack("<IHHHHHIIIHH", 0x04034B50, 45, 0, 8, 0, 0x21, crc, 0xFFFFFFFF, 0xFFFFFFFF, len(name), len(z64)) + name + z64
    with open(path, "wb") as fh:
        fh.write(local)
        fh.write(first)
        for _ in range(n_chunks - 1):
            fh.write(block)
        fh.write(last)
        cd_offset = fh.tell()
        central = struct.pack("<IHHHHHHIIIHHHHHII", 0x02014B50, 45, 45, 0, 8, 0, 0x21, crc, 0xFFFFFFFF, 0xFFFFFFFF,
                              len(name), len(z64), 0, 0, 0, 0, 0) + name + z64
        fh.write(central)
        fh.write(struct.pack("<IHHHHIIH", 0x06054B50, 0, 0, 1, 1, len(central), cd_offset, 0))


def gzip_bomb_gifti(path: Path, gib: int = 10) -> None:
    """A .gii.gz that inflates to ``gib`` GiB: a GIfTI header, then gzip members of base64 'A's."""
    import gzip

    head = ('<?xml version="1.0" encoding="UTF-8"?>\n<GIFTI Version="1.0" NumberOfDataArrays="1"><DataArray '
            'Intent="NIFTI_INTENT_POINTSET" DataType="NIFTI_TYPE_FLOAT32" ArrayIndexingOrder="RowMajorOrder" '
            f'Dimensionality="2" Encoding="Base64Binary" Endian="LittleEndian" Dim0="{gib * (1 << 30) // 16}" Dim1="3"><Data>')
    with open(path, "wb") as fh:
        fh.write(gzip.compress(head.encode()))
        block = gzip.compress(b"A" * (1 << 20), 9)
        for _ in range(gib * 1024):
            fh.write(block)
        fh.write(gzip.compress(b"</Data></DataArray></GIFTI>\n"))


def _bytes(data):
    return lambda p: p.write_bytes(data if isinstance(data, bytes) else data.encode())


PLY_HEAD = "ply\nformat {fmt} 1.0\nelement vertex {n}\nproperty float x\nproperty float y\nproperty float z\n" \
           "element face {m}\nproperty list uchar int vertex_indices\nend_header\n"
VTP_APPENDED = ('<?xml version="1.0"?>\n<VTKFile type="PolyData" version="0.1" byte_order="LittleEndian" header_type="UInt64">\n'
                '<PolyData><Piece NumberOfPoints="1000000000" NumberOfVerts="0" NumberOfLines="0" NumberOfStrips="0" '
                'NumberOfPolys="0">\n<Points><DataArray type="Float32" NumberOfComponents="3" format="appended" offset="0"/>'
                '</Points>\n</Piece></PolyData>\n<AppendedData encoding="raw">\n_')
VTP_ASCII = ('<?xml version="1.0"?>\n<VTKFile type="PolyData" version="0.1" byte_order="LittleEndian">\n<PolyData>'
             '<Piece NumberOfPoints="{n}" NumberOfVerts="0" NumberOfLines="0" NumberOfStrips="0" NumberOfPolys="0">\n'
             '<Points><DataArray type="Float32" NumberOfComponents="3" format="ascii">0 0 0 1 0 0 0 1 0</DataArray></Points>\n'
             '</Piece></PolyData>\n</VTKFile>\n')
VTK_HEAD = "# vtk DataFile Version 3.0\nbomb\n{enc}\nDATASET POLYDATA\n"
GII_ASCII = ('<?xml version="1.0" encoding="UTF-8"?>\n<GIFTI Version="1.0" NumberOfDataArrays="1"><DataArray '
             'Intent="NIFTI_INTENT_POINTSET" DataType="NIFTI_TYPE_FLOAT32" ArrayIndexingOrder="RowMajorOrder" '
             'Dimensionality="2" Encoding="{enc}" Endian="LittleEndian" Dim0="1000000000" Dim1="3"><Data>{data}</Data>'
             '</DataArray></GIFTI>\n')
LAUGHS = "".join(f'<!ENTITY lol{k} "{("&lol%d;" % (k - 1)) * 10}">' for k in range(1, 10))
LAUGHS = '<!DOCTYPE lolz [<!ENTITY lol0 "lol">' + LAUGHS + "]>"

BOMBS = {  # (suffix, writer): a small file that declares or expands to gigabytes
    "vtk-ascii-points": (".vtk", _bytes(VTK_HEAD.format(enc="ASCII") + "POINTS 1000000000 float\n0 0 0 1 0 0 0 1 0\n")),
    "vtk-binary-points": (".vtk", _bytes(VTK_HEAD.format(enc="BINARY").encode() + b"POINTS 1000000000 float\n" + bytes(36))),
    "vtk-points-beyond-file": (".vtk", _bytes(VTK_HEAD.format(enc="ASCII") + "POINTS 2000000 float\n0 0 0 1 0 0 0 1 0\n")),
    "vtk-polygons": (".vtk", _bytes(VTK_HEAD.format(enc="ASCII") + "POINTS 3 float\n0 0 0 1 0 0 0 1 0\n"
                                    "POLYGONS 1000000000 4000000000\n3 0 1 2\n")),
    "vtk-binary-polygons": (".vtk", _bytes(VTK_HEAD.format(enc="BINARY").encode() + b"POINTS 3 float\n" + bytes(36)
                                           + b"\nPOLYGONS 1000000000 4000000000\n" + bytes(16))),
    "vtk-field-data": (".vtk", _bytes(VTK_HEAD.format(enc="ASCII") + "POINTS 3 float\n0 0 0 1 0 0 0 1 0\n"
                                      "POINT_DATA 3\nFIELD FieldData 1\nfoo 1000000000 3 float\n0 0 0\n")),
    "vtp-appended": (".vtp", _bytes(VTP_APPENDED.encode() + struct.pack("<Q", 12_000_000_000) + bytes(36)
                                    + b"\n</AppendedData>\n</VTKFile>\n")),
    "vtp-ascii-count": (".vtp", _bytes(VTP_ASCII.format(n=1000000000))),
    "vtp-billion-laughs": (".vtp", _bytes(VTP_ASCII.format(n=3).replace("<?xml version=\"1.0\"?>\n", "<?xml version=\"1.0\"?>\n"
                                                                          + LAUGHS + "\n").replace(
        "0 0 0 1 0 0 0 1 0", "&lol9;"))),
    "ply-binary": (".ply", _bytes(PLY_HEAD.format(fmt="binary_little_endian", n=1000000000, m=1).encode() + bytes(36))),
    "ply-ascii": (".ply", _bytes(PLY_HEAD.format(fmt="ascii", n=1000000000, m=1) + "0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n")),
    "ply-ascii-faces": (".ply", _bytes(PLY_HEAD.format(fmt="ascii", n=3, m=1000000000) + "0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n")),
    "off": (".off", _bytes("OFF\n1000000000 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n")),
    "off-faces": (".off", _bytes("OFF\n3 1000000000 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n")),
    "stl-binary": (".stl", _bytes(b"bomb".ljust(80) + struct.pack("<I", 4_000_000_000) + bytes(50))),
    "gii-ascii": (".gii", _bytes(GII_ASCII.format(enc="ASCII", data="0 0 0 1 0 0 0 1 0"))),
    "gii-base64": (".gii", _bytes(GII_ASCII.format(enc="Base64Binary", data="AAAAAAAAAAAAAAAA"))),
    "gii-gzip-base64": (".gii", _bytes(GII_ASCII.format(enc="GZipBase64Binary", data="eJxjYGAAAAAEAAE="))),
    "gii-billion-laughs": (".gii", _bytes(GII_ASCII.format(enc="ASCII", data="&lol9;").replace(
        '<?xml version="1.0" encoding="UTF-8"?>\n', '<?xml version="1.0" encoding="UTF-8"?>\n' + LAUGHS + "\n"))),
    "gii-gz-bomb": (".gii.gz", gzip_bomb_gifti),
    "npy-header": (".npy", _bytes(_npy_header((1000000000, 3)) + bytes(72))),
    "npz-header-stored": (".npz", lambda p: _npz_stored(p, _npy_header((1000000000, 3)) + bytes(72))),
    "npz-zip-bomb": (".npz", zip_bomb),
    "npz-faces-header": (".npz", lambda p: _npz_stored(p, b"", faces=_npy_header((1000000000, 3), "<i8") + bytes(72))),
}


def _npz_stored(path, points: bytes, faces: bytes | None = None):
    import zipfile

    with zipfile.ZipFile(path, "w", zipfile.ZIP_STORED) as zf:
        if points:
            zf.writestr("points.npy", points)
        else:
            buf = io.BytesIO()
            np.save(buf, bent(0)[0])
            zf.writestr("points.npy", buf.getvalue())
        if faces is not None:
            zf.writestr("faces.npy", faces)


SAMPLE_OF = {".vtk": "vtk", ".vtp": "vtp", ".ply": "ply", ".off": "off", ".stl": "stl", ".gii": "gii", ".gii.gz": "gii.gz",
             ".npy": "npy", ".npz": "npz"}


#: Bombs that can only be measured by inflating them (gzip gives no size up front): these are
#: allowed the whole wall-clock limit (a bounded reader needs ~8 s here to inflate 2 GB and stop).
INFLATED = {"gii-gz-bomb"}


def _bomb(ctx, suffix, write, slow=False):
    bomb = ctx.tmp / f"bomb{suffix}"
    write(bomb)
    other = ctx.samples[SAMPLE_OF[suffix]][1]
    tree = Tree(ctx.tmp)
    r = ctx.run("compare", bomb, other, "--json", timeout=40 if slow else WALL_LIMIT)
    # refused by a check, not by running out of the 2 GB this run may use
    assert_refused(r, tree=ctx.tmp, trees=[tree], mentions=("bomb",), absent=("out of memory",),
                   max_seconds=WALL_LIMIT if slow else REFUSE_SECONDS)


family("bomb", {k: dict(suffix=s, write=w, slow=k in INFLATED) for k, (s, w) in BOMBS.items()}, _bomb)


def _stl_count(n):
    return lambda data: data[:80] + int(n).to_bytes(4, "little") + data[84:]


def _edit(pattern: bytes, repl: bytes):
    return lambda data: re.sub(pattern, repl, data, count=1)


HEADER_EDITS = {  # a sample with one header field changed (several found by tests/test_fuzz.py)
    "vtk-binary-version-2-to-the-63": ("vtk-binary", _edit(rb"Version [\d.]+", b"Version 9223372036854775808")),
    "vtk-points-times-1e6": ("vtk", _edit(rb"POINTS 492", b"POINTS 492000000")),
    "vtk-binary-points-times-1e6": ("vtk-binary", _edit(rb"POINTS 492", b"POINTS 492000000")),
    "vtk-polygons-2-to-the-31": ("vtk", _edit(rb"POLYGONS 980", b"POLYGONS 2147483648")),
    "vtp-points-negative": ("vtp", _edit(rb'NumberOfPoints="492"', b'NumberOfPoints="-492"')),
    "vtp-points-2-to-the-31": ("vtp", _edit(rb'NumberOfPoints="492"', b'NumberOfPoints="2147483648"')),
    "vtp-polys-times-1e6": ("vtp", _edit(rb'NumberOfPolys="980"', b'NumberOfPolys="980000000"')),
    "vtp-strips-2-to-the-32": ("vtp", _edit(rb'NumberOfStrips="0"', b'NumberOfStrips="4294967299"')),
    "vtp-components-2-to-the-64": ("vtp", _edit(rb'NumberOfComponents="3"', b'NumberOfComponents="18446744073709551617"')),
    "vtp-ascii-points-times-1e6": ("vtp-ascii", _edit(rb'NumberOfPoints="492"', b'NumberOfPoints="492000000"')),
    "ply-vertex-times-1e6": ("ply", _edit(rb"element vertex 492", b"element vertex 492000000")),
    "ply-binary-vertex-times-1e6": ("ply-binary", _edit(rb"element vertex 492", b"element vertex 492000000")),
    "ply-binary-face-2-to-the-31": ("ply-binary", _edit(rb"element face 980", b"element face 2147483648")),
    "off-vertices-times-1e6": ("off", _edit(rb"(?m)^492 980", b"492000000 980")),
    "stl-count-2-to-the-31": ("stl", _stl_count(2**31)),
    "stl-count-times-1e6": ("stl", _stl_count(980_000_000)),
    "gii-dim0-times-1e6": ("gii", _edit(rb'Dim0="492"', b'Dim0="492000000"')),
    "npy-rows-times-1e6": ("npy", _edit(rb"'shape': \(64,", b"'shape': (64000000,")),
    "npy-rows-negative": ("npy", _edit(rb"'shape': \(64,", b"'shape': (-64,")),
}


def _header_edit(ctx, sample, edit):
    src, other = ctx.samples[sample]
    bad = ctx.tmp / f"edited{''.join(src.suffixes[-1:]) if sample != 'gii.gz' else '.gii.gz'}"
    data = src.read_bytes()
    new = edit(data)
    assert new != data, "precondition: the edit applies to the sample"
    bad.write_bytes(new)
    tree = Tree(ctx.tmp)
    r = ctx.run("compare", bad, other, "--json")
    assert_refused(r, tree=ctx.tmp, trees=[tree], mentions=(bad.name,), absent=("out of memory",))


family("header-edit", {k: dict(sample=s, edit=e) for k, (s, e) in HEADER_EDITS.items()}, _header_edit)


SPOKE_EDITS = {  # one spoke file of a legacy s-rep with a header field changed (found by tests/test_fuzz.py)
    "up-points-2-to-the-31": ("up.vtp", _edit(rb'NumberOfPoints="25"', b'NumberOfPoints="2147483648"')),
    "up-points-negative": ("up.vtp", _edit(rb'NumberOfPoints="25"', b'NumberOfPoints="-25"')),
    "up-polys-times-1e6": ("up.vtp", _edit(rb'NumberOfPolys="16"', b'NumberOfPolys="16000000"')),
    "crest-strips-2-to-the-32": ("crest.vtp", _edit(rb'NumberOfStrips="0"', b'NumberOfStrips="4294967299"')),
    "down-components-2-to-the-31": ("down.vtp", _edit(rb'NumberOfComponents="3"', b'NumberOfComponents="2147483648"')),
    "crest-components-2-to-the-64": ("crest.vtp", _edit(rb'NumberOfComponents="3"', b'NumberOfComponents="18446744073709551617"')),
}


def _spoke_edit(ctx, name, edit):
    """The spoke files are read by the s-rep reader, not the mesh reader: the same header checks apply."""
    h = ctx.tmp / "h"
    _srep_files(h)
    data = (h / name).read_bytes()
    assert edit(data) != data, "precondition: the edit applies to the sample"
    (h / name).write_bytes(edit(data))
    (h / "header.xml").write_text(srep_header(5, 5))
    tree = Tree(ctx.tmp)
    r = ctx.run("compare", h / "header.xml", HIP / "header.xml", "--json")
    assert_refused(r, tree=ctx.tmp, trees=[tree], mentions=(re.compile(rf"header\.xml|{name}"),), absent=("out of memory",))


family("srep-spoke-header-edit", {k: dict(name=n, edit=e) for k, (n, e) in SPOKE_EDITS.items()}, _spoke_edit)


def _medial_text(src: Path, dst: Path, edit):
    dst.write_text(edit(src.read_text()))
    return dst


def _srep_files(folder: Path, src=ELL):
    folder.mkdir(parents=True, exist_ok=True)
    for n in SPOKES:
        shutil.copy(src / n, folder / n)


def _medial_bad(ctx, kind, text, expect="refused"):
    """A medial model file with a bad header value or structure: refused, within the bounds."""
    if kind == "m3d":
        src = SREP / "ellipsoid-refined" / "ellipsoid.m3d"
        bad = _medial_text(src, ctx.tmp / "bad.m3d", text)
        other = src
    elif kind == "xml":
        _srep_files(ctx.tmp / "h")
        bad = ctx.tmp / "h" / "header.xml"
        bad.write_text(text(srep_header(5, 5)))
        other = HIP / "header.xml"
    else:
        src = SREP / "reordered_srep.srep.json"
        bad = _medial_text(src, ctx.tmp / "bad.srep.json", text)
        other = src
    tree = Tree(ctx.tmp)
    r = ctx.run("compare", bad, other, "--json")
    if expect == "clean":
        assert_clean(r, tree=ctx.tmp, trees=[tree], mentions=(bad.name,), absent=("out of memory", "internal error"))
        return
    assert_refused(r, tree=ctx.tmp, trees=[tree], mentions=(bad.name,), absent=("out of memory", "internal error"))


def _sub(pattern, repl, count=1):
    return lambda t: re.sub(pattern, repl, t, count=count)


def _json_first_value(value):
    """Replace the first number of the first SkeletalPoint's Value list."""
    return lambda t: re.sub(r'("Value": \[\s*)(-?[\d.e+-]+)', lambda m: m.group(1) + value, t, count=1)


def _json_direction(value):
    return lambda t: re.sub(r'("Direction": \{\s*"CoordinateSystem": "LPS",\s*"Value": \[\s*)(-?[\d.e+-]+)',
                            lambda m: m.group(1) + value, t, count=1)


MEDIAL_BAD = {
    "m3d-rows-negative": ("m3d", _sub(r"numRows = 5;", "numRows = -5;")),
    "m3d-rows-huge": ("m3d", _sub(r"numRows = 5;", "numRows = 1000000000;")),
    "m3d-rows-and-cols-huge": ("m3d", lambda t: re.sub(r"numColumns =\s*5;", "numColumns = 100000;", t.replace("numRows = 5;", "numRows = 100000;"))),
    "m3d-rows-1e400": ("m3d", _sub(r"numRows = 5;", "numRows = 1e400;")),
    "m3d-rows-nan": ("m3d", _sub(r"numRows = 5;", "numRows = nan;")),
    "m3d-rows-inf": ("m3d", _sub(r"numRows = 5;", "numRows = inf;")),
    "m3d-rows-fraction": ("m3d", _sub(r"numRows = 5;", "numRows = 2.5;")),
    "m3d-rows-5000-digits": ("m3d", _sub(r"numRows = 5;", "numRows = " + "9" * 5000 + ";")),
    "m3d-hub-nan": ("m3d", _sub(r"x = -?[\d.]+;", "x = nan;")),
    "m3d-hub-inf": ("m3d", _sub(r"x = -?[\d.]+;", "x = inf;")),
    "m3d-hub-1e300": ("m3d", _sub(r"x = -?[\d.]+;", "x = 1e300;")),
    "m3d-radius-inf": ("m3d", _sub(r"r\[0\] = -?[\d.]+;", "r[0] = inf;")),
    "m3d-radius-negative": ("m3d", _sub(r"r\[0\] = -?[\d.]+;", "r[0] = -3;")),
    "m3d-direction-1e300": ("m3d", _sub(r"ux\[0\] = -?[\d.]+;", "ux[0] = 1e300;")),
    "m3d-direction-zero": ("m3d", lambda t: re.sub(r"(u[xyz])\[0\] = -?[\d.]+;", r"\1[0] = 0;", t, count=3)),
    "m3d-deep-blocks": ("m3d", lambda t: "a{" * 100000 + "}" * 100000),
    "m3d-merge-marker": ("m3d", lambda t: t.replace("numRows = 5;", "<<<<<<< HEAD\nnumRows = 5;\n=======\nnumRows = 6;\n>>>>>>> x\n", 1)),
    "xml-rows-huge": ("xml", _sub(r"<nRows>5</nRows>", "<nRows>1000000000</nRows>")),
    "xml-rows-and-cols-huge": ("xml", lambda t: t.replace("<nRows>5</nRows>", "<nRows>1000000000</nRows>").replace(
        "<nCols>5</nCols>", "<nCols>1000000000</nCols>")),
    "xml-rows-negative": ("xml", _sub(r"<nRows>5</nRows>", "<nRows>-1</nRows>")),
    "xml-rows-5000-digits": ("xml", _sub(r"<nRows>5</nRows>", "<nRows>" + "9" * 5000 + "</nRows>")),
    "xml-crest-shift-nan": ("xml", lambda t: t.replace("</s-rep>", "<crestShift>nan</crestShift></s-rep>")),
    "xml-crest-shift-inf": ("xml", lambda t: t.replace("</s-rep>", "<crestShift>inf</crestShift></s-rep>")),
    "xml-crest-shift-minus-inf": ("xml", lambda t: t.replace("</s-rep>", "<crestShift>-inf</crestShift></s-rep>")),
    "xml-crest-shift-1e300": ("xml", lambda t: t.replace("</s-rep>", "<crestShift>1e300</crestShift></s-rep>")),
    "xml-billion-laughs": ("xml", lambda t: t.replace('<?xml version="1.0" ?>\n', '<?xml version="1.0" ?>\n' + LAUGHS.replace(
        "lolz", "s-rep") + "\n").replace("<meanStatPath/>", "<meanStatPath>&lol9;</meanStatPath>")),
    "xml-external-entity": ("xml", lambda t: t.replace('<?xml version="1.0" ?>\n', '<?xml version="1.0" ?>\n<!DOCTYPE s-rep '
                                                        '[<!ENTITY up SYSTEM "file:///etc/hostname">]>\n').replace(
        "<upSpoke>up.vtp</upSpoke>", "<upSpoke>&up;</upSpoke>")),
    "json-hub-infinity": ("json", _json_first_value("Infinity")),
    "json-hub-nan": ("json", _json_first_value("NaN")),
    "json-hub-1e400": ("json", _json_first_value("1e400")),
    "json-hub-1e300": ("json", _json_first_value("1e300")),
    "json-direction-1e300": ("json", _json_direction("1e300")),
    "json-direction-1e-320": ("json", lambda t: re.sub(
        r'("Direction": \{\s*"CoordinateSystem": "LPS",\s*"Value": \[)[^\]]*\]', r'\g<1>1e-320, 0.0, 0.0]', t, count=1)),
    "json-crest-points-huge": ("json", _sub(r'"CrestPoints": 24', '"CrestPoints": 1000000000')),
    "json-steps-huge": ("json", _sub(r'"Steps": 2', '"Steps": 1000000000')),
    "json-crest-points-float": ("json", _sub(r'"CrestPoints": 24', '"CrestPoints": 24.0')),
    "json-crest-points-5000-digits": ("json", _sub(r'"CrestPoints": 24', '"CrestPoints": ' + "9" * 5000)),
    "json-deep-lists": ("json", lambda t: '{"EllipticalSRep": ' + "[" * 100000 + "]" * 100000 + "}"),
    "json-deep-objects": ("json", lambda t: '{"EllipticalSRep": ' + '{"a": ' * 100000 + "1" + "}" * 100000 + "}"),
    "json-value-strings": ("json", _json_first_value('"1e3"')),
    "json-value-four": ("json", lambda t: re.sub(r'("Value": \[)', r'\g<1>1.0, ', t, count=1)),
    "json-system-unknown": ("json", _sub(r'"LPS"', '"XYZ"')),
    "json-not-an-object": ("json", lambda t: "[1, 2, 3]"),
}

MEDIAL_EITHER = {"json-direction-1e-320", "json-value-strings"}  # odd but not promised either way: clean is enough
family("medial-bad", {k: dict(kind=kd, text=tx, expect="clean" if k in MEDIAL_EITHER else "refused")
                      for k, (kd, tx) in MEDIAL_BAD.items()}, _medial_bad)


def _big_request(ctx, extra, out, expect="refused", mentions=()):
    tree = Tree(ctx.tmp)
    r = ctx.run(*interp("-o", out, *extra))
    if expect == "refused":
        assert_refused(r, tree=ctx.tmp, trees=[tree], mentions=mentions, absent=("out of memory",))
    else:
        assert_clean(r, tree=ctx.tmp)


family("big-request", {
    "steps-1e8-text": dict(extra=("--steps", "1e8"), out="x.npz", mentions=("--steps",)),
    "steps-100000000-html": dict(extra=("--steps", 100000000), out="x.html", mentions=("--steps",)),
    "steps-100001-npz": dict(extra=("--steps", 100001), out="x.npz", mentions=("--steps",)),
    "steps-100000-html": dict(extra=("--steps", 100000), out="x.html", mentions=("x.html",)),
    "steps-100000-gif": dict(extra=("--steps", 100000), out="x.gif", mentions=("x.gif",)),
    "steps-10000-gif": dict(extra=("--steps", 10000), out="x.gif", mentions=("x.gif",)),
    "steps-100000-png": dict(extra=("--steps", 100000), out="x.png", expect="clean"),  # draws 5 of them only
    "steps-60000-png": dict(extra=("--steps", 60000), out="x.png", expect="clean"),
    "steps-2-to-the-63": dict(extra=("--steps", 2**63), out="x.npz", mentions=("--steps",)),
    "times-100001": dict(extra=("--times", ",".join(["0.5"] * 100001)), out="x.npz", mentions=("--times",)),
    "times-1e7": dict(extra=("--times", "0,1e7"), out="x.npz", mentions=("--times",)),
    "times-1e308": dict(extra=("--times", "0,1e308"), out="x.npz", mentions=("--times",)),
}, _big_request)


@case("big-steps-100000-npz-within-memory")
def _big_npz(ctx):
    """The largest allowed run to a streamed form: memory must not grow with the number of times."""
    a, b = ctx.tmp / "a.npy", ctx.tmp / "b.npy"
    np.save(a, curve(0, 12)), np.save(b, curve(1, 12))
    # ~10 s alone on this machine (far more while the other cases run): a time bound of 90 s
    r = ctx.run(*interp("-o", "x.npz", "--steps", 100000, a=a, b=b), timeout=90)
    assert_ok(r, tree=ctx.tmp, max_rss=600 << 20, max_seconds=90)
    with np.load(ctx.tmp / "x.npz") as z:
        assert z["positions"].shape == (100000, 12, 2) and np.isfinite(z["positions"]).all()


# == 5. one error path ==============================================================================

def _npz_no_points(p):
    np.savez(p, faces=np.zeros((1, 3), dtype=int))


ERRORS = {  # argv (with {a} {b} the sample bent meshes), setup(folder), mentions
    "source-missing": (["compare", "nope.vtk", "{b}"], None, ("nope.vtk",)),
    "target-missing": (["compare", "{a}", "nope.vtk"], None, ("nope.vtk",)),
    "source-empty-name": (["compare", "", "{b}"], None, ()),
    "target-empty-name": (["compare", "{a}", ""], None, ()),
    "output-empty-name": (["interpolate", "{a}", "{b}", "-o", ""], None, ()),
    "view-output-empty-name": (["view", "{a}", "{b}", "-o", ""], None, ()),
    "source-is-folder": (["compare", "d.vtk", "{b}"], lambda d: (d / "d.vtk").mkdir(), ("d.vtk",)),
    "unknown-suffix": (["compare", "x.abc", "{b}"], lambda d: (d / "x.abc").write_text("1 2\n"), ("x.abc",)),
    "no-suffix": (["compare", "x", "{b}"], lambda d: (d / "x").write_text("1 2\n"), ("x",)),
    "newline-in-name": (["compare", "no\nsuch.vtk", "{b}"], None, ("such.vtk",)),
    "garbage-csv": (["compare", "g.csv", "{b}"], lambda d: (d / "g.csv").write_bytes(bytes(range(256)) * 4), ("g.csv",)),
    "text-as-npy": (["compare", "t.npy", "{b}"], lambda d: (d / "t.npy").write_text("1,2\n3,4\n"), ("t.npy",)),
    "text-as-npz": (["compare", "t.npz", "{b}"], lambda d: (d / "t.npz").write_text("1,2\n3,4\n"), ("t.npz",)),
    "corrupt-zip-npz": (["compare", "c.npz", "{b}"], lambda d: (d / "c.npz").write_bytes(b"PK\x03\x04" + bytes(100)), ("c.npz",)),
    "npz-without-points": (["compare", "n.npz", "{b}"], lambda d: _npz_no_points(d / "n.npz"), ("n.npz",)),
    "gii-not-xml": (["compare", "g.gii", "{b}"], lambda d: (d / "g.gii").write_text("not xml"), ("g.gii",)),
    "gii-gz-not-gzip": (["compare", "g.gii.gz", "{b}"], lambda d: (d / "g.gii.gz").write_text("not gzip"), ("g.gii.gz",)),
    "ply-as-vtk": (["compare", "p.vtk", "{b}"], lambda d: (d / "p.vtk").write_text(PLY_HEAD.format(fmt="ascii", n=3, m=0)), ("p.vtk",)),
    "vtk-as-ply": (["compare", "v.ply", "{b}"], lambda d: shutil.copy(A, d / "v.ply"), ("v.ply",)),
    "header-wrong-root": (["compare", "h.xml", str(HIP / "header.xml")], lambda d: (d / "h.xml").write_text("<x/>"), ("h.xml",)),
    "header-merge-markers": (["compare", str(SREP / "corrupt-merge-markers" / "header.xml"), str(HIP / "header.xml")], None,
                             ("header.xml", "line")),
    "m3d-lattices-differ": (["compare", str(SREP / "corrupt-merge-markers" / "before.m3d"), str(SREP / "ellipsoid-refined" / "ellipsoid.m3d")],
                            None, ("ellipsoid.m3d",)),
    "medial-and-mesh": (["compare", str(ELL / "header.xml"), "{b}"], None, ()),
    "count-mismatch": (["compare", "{a}", "s.csv"], lambda d: np.savetxt(d / "s.csv", bent(5)[0][:100], delimiter=","), ("s.csv",)),
    "dimension-mismatch": (["compare", "{a}", "s.csv"], lambda d: np.savetxt(d / "s.csv", curve(1, 492), delimiter=","), ("s.csv",)),
    "faces-differ": (["compare", "{a}", "f.npz"], lambda d: np.savez(d / "f.npz", points=bent(5)[0], faces=bent(5)[1][::-1]), ("f.npz",)),
    "mesh-and-points": (["compare", "{a}", "p.npy"], lambda d: np.save(d / "p.npy", bent(5)[0]), ("p.npy",)),
    "steps-1": (["compare", "{a}", "{b}", "--steps", "1"], None, ("--steps",)),
    "steps-0": (["compare", "{a}", "{b}", "--steps", "0"], None, ("--steps",)),
    "steps-negative": (["compare", "{a}", "{b}", "--steps", "-3"], None, ("--steps",)),
    "steps-word": (["compare", "{a}", "{b}", "--steps", "many"], None, ("--steps",)),
    "times-empty": (["compare", "{a}", "{b}", "--times", ""], None, ("--times",)),
    "times-nan": (["compare", "{a}", "{b}", "--times", "0,nan,1"], None, ("--times",)),
    "times-inf": (["compare", "{a}", "{b}", "--times", "0,inf"], None, ("--times",)),
    "times-word": (["compare", "{a}", "{b}", "--times", "0,x,1"], None, ("--times",)),
    "fps-zero": (["interpolate", "{a}", "{b}", "-o", "x.gif", "--fps", "0"], None, ("--fps",)),
    "fps-negative": (["interpolate", "{a}", "{b}", "-o", "x.gif", "--fps", "-5"], None, ("--fps",)),
    "fps-nan": (["interpolate", "{a}", "{b}", "-o", "x.gif", "--fps", "nan"], None, ("--fps",)),
    "fps-inf": (["interpolate", "{a}", "{b}", "-o", "x.gif", "--fps", "inf"], None, ("--fps",)),
    "fps-huge": (["interpolate", "{a}", "{b}", "-o", "x.mp4", "--fps", "1e9"], None, ("--fps",)),
    "neighbours-zero": (["compare", "{a}", "{b}", "--neighbours", "0"], None, ("--neighbours",)),
    "neighbours-negative": (["compare", "{a}", "{b}", "--neighbours", "-1"], None, ("--neighbours",)),
    "neighbours-huge": (["compare", "{a}", "{b}", "--neighbours", "100000"], None, ("--neighbours",)),
    "max-vertices-zero": (["compare", "{a}", "{b}", "--max-vertices", "0"], None, ("--max-vertices",)),
    "max-vertices-negative": (["compare", "{a}", "{b}", "--max-vertices", "-5"], None, ("--max-vertices",)),
    "max-vertices-below-mesh": (["compare", "{a}", "{b}", "--max-vertices", "100"], None, ("g01_bent00.vtk", "492")),
    "max-vertices-below-mesh-npz": (["interpolate", "a.npz", "{b}", "-o", "o.npz", "--max-vertices", "100"],
                                    lambda d: np.savez(d / "a.npz", points=bent(0)[0], faces=bent(0)[1]), ("a.npz", "492")),
    "key-missing": (["compare", "{a}", "{b}", "--key", "nope.vtk@0.5"], None, ("nope.vtk",)),
    "key-time-outside": (["compare", "{a}", "{b}", "--key", "{a}@1.5"], None, ("--key",)),
    "key-time-nan": (["compare", "{a}", "{b}", "--key", "{a}@nan"], None, ("--key",)),
    "key-no-time": (["compare", "{a}", "{b}", "--key", "{a}"], None, ("--key",)),
    "key-no-path": (["compare", "{a}", "{b}", "--key", "@0.5"], None, ("--key",)),
    "key-mismatch": (["compare", "{a}", "{b}", "--key", "s.csv@0.5"], lambda d: np.savetxt(d / "s.csv", curve(0), delimiter=","), ("s.csv",)),
    "format-unknown": (["interpolate", "{a}", "{b}", "-o", "frames", "--format", ".exe"], None, ("--format",)),
    "format-path": (["interpolate", "{a}", "{b}", "-o", "frames", "--format", "../../x.vtk"], None, ("--format",)),
    "format-curve-for-mesh": (["interpolate", "{a}", "{b}", "-o", "frames", "--format", ".csv"], None, ()),
    "output-single-mesh-file": (["interpolate", "{a}", "{b}", "-o", "x.vtk"], None, ("x.vtk",)),
    "output-unknown-form": (["interpolate", "{a}", "{b}", "-o", "x.weird"], None, ("x.weird",)),
    "view-not-html": (["view", "{a}", "{b}", "-o", "x.png"], None, ("x.png",)),
    "align-unknown": (["compare", "{a}", "{b}", "--align", "sideways"], None, ("--align",)),
    "option-unknown": (["compare", "{a}", "{b}", "--bogus"], None, ("--bogus",)),
    "command-unknown": (["explode", "{a}"], None, ("explode",)),
    "arguments-missing": (["interpolate", "{a}"], None, ()),
    "frames-data-missing": (["compare", "{a}", "{b}", "--frames", "data"], None, ("--frames",)),
    "pictures-of-3d-points": (["interpolate", "p.txt", "q.txt", "-o", "x.png"],
                              lambda d: (np.savetxt(d / "p.txt", bent(0)[0][::4]), np.savetxt(d / "q.txt", bent(5)[0][::4])), ("x.png",)),
}


def _error(ctx, argv, setup, mentions, env=None):
    if setup:
        setup(ctx.tmp)
    argv = [a.replace("{a}", str(A)).replace("{b}", str(B)) for a in argv]
    tree = Tree(ctx.tmp)
    r = ctx.run(*argv, env=env)
    assert_refused(r, tree=ctx.tmp, trees=[tree], mentions=mentions, absent=("internal error", "out of memory"))


family("error", {k: dict(argv=a, setup=s, mentions=m) for k, (a, s, m) in ERRORS.items()}, _error)
case("error-max-vertices-from-environment")(functools.partial(
    _error, argv=["compare", "{a}", "{b}"], setup=None, mentions=("g01_bent00.vtk",), env={"ROTFLOW_MAX_VERTICES": "100"}))


def _empty_file(ctx, suffix):
    (ctx.tmp / f"empty{suffix}").write_bytes(b"")
    other = {".xml": HIP / "header.xml", ".srep.json": SREP / "reordered_srep.srep.json",
             ".m3d": SREP / "ellipsoid-refined" / "ellipsoid.m3d"}.get(suffix, B)
    tree = Tree(ctx.tmp)
    r = ctx.run("compare", f"empty{suffix}", other, "--json")
    assert_refused(r, tree=ctx.tmp, trees=[tree], mentions=(f"empty{suffix}",), absent=("internal error",))


family("error-empty-file", {s.strip(".").replace(".", "-"): dict(suffix=s) for s in
                            (".vtk", ".vtp", ".ply", ".obj", ".off", ".stl", ".gii", ".gii.gz", ".csv", ".txt", ".npy", ".npz",
                             ".xml", ".srep.json", ".m3d")}, _empty_file)


@case("fresh-compare-json-is-json", fresh=True)
def _fresh_json(ctx):
    """A fresh interpreter: stdout is exactly one JSON document, stderr silent (no import-time noise)."""
    r = ctx.fresh("compare", A, B, "--json")
    assert_ok(r, json_out=True)
    doc = strict_json(r.stdout, r)
    assert set(doc["metrics"]) == {"rotational", "straight"} and doc["times"] == 11


@case("json-point-set-is-valid-json")
def _json_points(ctx):
    """compare --json of a 3D point set (no faces: no area or volume) is still standard JSON."""
    r = ctx.run("compare", *ctx.samples["txt"], "--json")
    assert_ok(r, json_out=True)


@case("json-stl-is-valid-json")
def _json_stl(ctx):
    """An STL pair (a triangle soup: every corner is its own vertex, so vertices coincide) prints standard JSON."""
    r = ctx.run("compare", *ctx.samples["stl"], "--json")
    assert_ok(r, json_out=True)


@case("json-curve-is-valid-json")
def _json_curve(ctx):
    r = ctx.run("compare", *ctx.samples["csv"], "--json", "--open")
    assert_ok(r, json_out=True)


@case("fresh-refusal-is-one-line", fresh=True)
def _fresh_refusal(ctx):
    r = ctx.fresh("interpolate", "nope.vtk", B, "-o", "x.npz")
    assert_refused(r, tree=ctx.tmp, mentions=("nope.vtk",))


# == 6. values =====================================================================================

def _frac_npz(d, a, b):
    (p0, f0), (p1, _) = bent(0), bent(5)
    f = f0.astype(float)
    f[7, 2] += 0.5
    np.savez(d / a, points=p0, faces=f), np.savez(d / b, points=p1, faces=f)


def _frac_gii(d, a, b):
    (p0, f0), (p1, _) = bent(0), bent(5)
    f = f0.astype(np.float32)
    f[7, 2] += 0.5
    write_gifti(d / a, p0, f, faces_dtype="float32"), write_gifti(d / b, p1, f, faces_dtype="float32")


def _frac_text(fmt):
    """OFF, PLY (float index list), OBJ or legacy VTK with one fractional vertex index."""
    def write(d, a, b):
        for name, k in ((a, 0), (b, 5)):
            p, f = bent(k)
            rows = [" ".join(map(str, x)) for x in f]
            rows[7] = f"{f[7, 0]} {f[7, 1]} {f[7, 2]}.5"
            pts = "\n".join(" ".join(repr(float(c)) for c in x) for x in p)
            if fmt == "off":
                text = f"OFF\n{len(p)} {len(f)} 0\n{pts}\n" + "\n".join("3 " + r for r in rows) + "\n"
            elif fmt == "ply":
                text = (f"ply\nformat ascii 1.0\nelement vertex {len(p)}\nproperty double x\nproperty double y\nproperty double z\n"
                        f"element face {len(f)}\nproperty list uchar float vertex_indices\nend_header\n{pts}\n"
                        + "\n".join("3 " + r for r in rows) + "\n")
            elif fmt == "obj":
                one = [" ".join(str(int(i) + 1) for i in x) for x in f]
                one[7] = f"{f[7, 0] + 1} {f[7, 1] + 1} {f[7, 2] + 1}.5"
                text = "".join(f"v {x[0]!r} {x[1]!r} {x[2]!r}\n" for x in p) + "".join(f"f {r}\n" for r in one)
            else:
                text = (f"# vtk DataFile Version 3.0\nfrac\nASCII\nDATASET POLYDATA\nPOINTS {len(p)} double\n{pts}\n"
                        f"POLYGONS {len(f)} {4 * len(f)}\n" + "\n".join("3 " + r for r in rows) + "\n")
            (d / name).write_text(text)
    return write


def _complex_npy(imag):
    def write(d, a, b):
        np.save(d / a, curve(0) + imag * 1j), np.save(d / b, curve(1) + imag * 1j)
    return write


def _complex_npz_points(d, a, b):
    (p0, f0), (p1, _) = bent(0), bent(5)
    np.savez(d / a, points=p0 + 0.5j, faces=f0), np.savez(d / b, points=p1 + 0.5j, faces=f0)


def _complex_frames(d, a, b):
    c0, c1 = curve(0), curve(1)
    fr = np.broadcast_to(np.eye(2), (len(c0), 2, 2)) + 0.25j
    np.savez(d / a, points=c0, frames=fr), np.savez(d / b, points=c1, frames=fr)


def _same_points(kind, target_only=False):
    def write(d, a, b):
        if kind == "curve":
            pa, pb = np.full((20, 2), 1.5), curve(1, 20)
            np.savetxt(d / a, pb if target_only else pa, delimiter=","), np.savetxt(d / b, pa, delimiter=",")
        elif kind == "points":
            np.save(d / a, np.full((30, 3), -2.0)), np.save(d / b, np.full((30, 3), 4.0))
        elif kind == "mesh":
            (p1, f0) = bent(5)
            np.savez(d / a, points=np.full_like(p1, 3.0), faces=f0), np.savez(d / b, points=p1, faces=f0)
        else:  # a legacy VTK mesh whose vertices all coincide
            p1, f0 = bent(5)
            write_vtk_ascii(d / a, np.full_like(p1, 3.0), f0), write_vtk_ascii(d / b, p1, f0)
    return write


def _scaled(scale, where="all", fmt="npy"):
    """The curve pair with coordinates scaled (or one vertex set to ``scale``)."""
    def write(d, a, b):
        c0, c1 = curve(0), curve(1)
        if where == "all":
            c0, c1 = c0 * scale, c1 * scale
        else:
            c0 = c0.copy()
            c0[3, 1] = scale
        for name, c in ((a, c0), (b, c1)):
            if fmt == "npy":
                np.save(d / name, c)
            elif fmt == "csv":
                np.savetxt(d / name, c, delimiter=",", fmt="%.17g")
            else:
                write_vtk_ascii(d / name, np.c_[c, np.zeros(len(c))], None, lines=list(range(len(c))) + [0])
    return write


def _bent_scaled(scale, fmt):
    def write(d, a, b):
        (p0, f0), (p1, _) = bent(0), bent(5)
        p0 = p0.copy()
        p0[10, 0] = scale
        if fmt == "vtk":
            write_vtk_ascii(d / a, p0, f0), write_vtk_ascii(d / b, p1, f0)
        else:
            for name, p in ((a, p0), (b, p1)):
                rows = "\n".join(" ".join(repr(float(c)) for c in x) for x in p)
                tris = "\n".join("3 " + " ".join(map(str, x)) for x in f0)
                (d / name).write_text(f"ply\nformat ascii 1.0\nelement vertex {len(p)}\nproperty double x\nproperty double y\n"
                                      f"property double z\nelement face {len(f0)}\nproperty list uchar int vertex_indices\n"
                                      f"end_header\n{rows}\n{tris}\n")
    return write


def _frames_npz(scale=1.0, bad=None):
    def write(d, a, b):
        c0, c1 = curve(0), curve(1)
        fr = np.broadcast_to(np.eye(2), (len(c0), 2, 2)).copy() * scale
        if bad == "nan":
            fr[5, 0, 0] = np.nan
        if bad == "shape":
            fr = fr[:, :1, :]
        np.savez(d / a, points=c0, frames=fr), np.savez(d / b, points=c1, frames=fr)
    return write


def _array(arr_a, arr_b):
    def write(d, a, b):
        np.save(d / a, arr_a), np.save(d / b, arr_b)
    return write


VALUES = {  # name -> (suffix, writer(d, a, b), extra options, expectation: refused | clean)
    "faces-fraction-npz": (".npz", _frac_npz, (), "refused"),
    "faces-fraction-gii": (".gii", _frac_gii, (), "refused"),
    "faces-fraction-off": (".off", _frac_text("off"), (), "refused"),
    "faces-fraction-ply": (".ply", _frac_text("ply"), (), "refused"),
    "faces-fraction-obj": (".obj", _frac_text("obj"), (), "refused"),
    "faces-fraction-vtk": (".vtk", _frac_text("vtk"), (), "refused"),
    "faces-index-huge-npz": (".npz", lambda d, a, b: [np.savez(d / n, points=bent(0)[0], faces=np.r_[bent(0)[1], [[0, 1, 2**40]]])
                                                      for n in (a, b)], (), "refused"),
    "faces-index-negative-npz": (".npz", lambda d, a, b: [np.savez(d / n, points=bent(0)[0], faces=np.r_[bent(0)[1], [[0, 1, -1]]])
                                                          for n in (a, b)], (), "refused"),
    "faces-nan-npz": (".npz", lambda d, a, b: [np.savez(d / n, points=bent(0)[0], faces=np.r_[bent(0)[1].astype(float), [[0, 1, np.nan]]])
                                               for n in (a, b)], (), "refused"),
    "faces-uint64-wrap-npz": (".npz", lambda d, a, b: [np.savez(d / n, points=bent(0)[0], faces=np.r_[bent(0)[1].astype(np.uint64),
                                                                                                       [[0, 1, 2**64 - 1]]])
                                                       for n in (a, b)], (), "refused"),
    "faces-quads-npz": (".npz", lambda d, a, b: [np.savez(d / n, points=bent(0)[0], faces=np.c_[bent(0)[1], bent(0)[1][:, :1]])
                                                 for n in (a, b)], (), "refused"),
    "complex-npy": (".npy", _complex_npy(0.5), (), "refused"),
    "complex-npy-zero-imaginary": (".npy", _complex_npy(0.0), (), "clean"),
    "complex-npz-points": (".npz", _complex_npz_points, (), "refused"),
    "complex-npz-frames": (".npz", _complex_frames, ("--frames", "data"), "refused"),
    "bool-npy": (".npy", _array(np.eye(3, dtype=bool)[[0, 1, 2, 0]], np.eye(3, dtype=bool)[[1, 2, 0, 2]]), (), "clean"),
    "string-npy": (".npy", _array(np.array([["1", "2"], ["3", "4"]]), np.array([["1", "2"], ["3", "5"]])), (), "refused"),
    "object-npy": (".npy", lambda d, a, b: [np.save(d / n, np.array([[1, 2], [3, None]], dtype=object), allow_pickle=True) for n in (a, b)],
                   (), "refused"),
    "structured-npy": (".npy", lambda d, a, b: [np.save(d / n, np.zeros(4, dtype=[("x", "f8"), ("y", "f8")])) for n in (a, b)], (), "refused"),
    "timedelta-npy": (".npy", _array(np.arange(8).reshape(4, 2).astype("m8[s]"), (np.arange(8).reshape(4, 2) * 2).astype("m8[s]")),
                      (), "clean"),
    "float16-npy": (".npy", _array(curve(0).astype(np.float16), curve(1).astype(np.float16)), (), "clean"),
    "int-npy": (".npy", _array((curve(0) * 10).astype(int), (curve(1) * 10).astype(int)), (), "clean"),
    "points-3d-extra-axis-npy": (".npy", _array(curve(0)[:, :, None], curve(1)[:, :, None]), (), "refused"),
    "points-empty-npy": (".npy", _array(np.zeros((0, 2)), np.zeros((0, 2))), (), "refused"),
    "points-4-columns-npy": (".npy", _array(np.zeros((5, 4)), np.ones((5, 4))), (), "refused"),
    "same-points-curve": (".csv", _same_points("curve"), (), "refused"),
    "same-points-curve-target": (".csv", _same_points("curve", target_only=True), (), "refused"),
    "same-points-3d": (".npy", _same_points("points"), (), "refused"),
    "same-points-mesh-npz": (".npz", _same_points("mesh"), (), "refused"),
    "same-points-mesh-vtk": (".vtk", _same_points("vtk"), (), "refused"),
    "single-point": (".csv", lambda d, a, b: [np.savetxt(d / n, [[1.0, 2.0 + k]], delimiter=",") for k, n in enumerate((a, b))], (), "clean"),
    "two-points": (".csv", lambda d, a, b: [np.savetxt(d / n, [[0.0, 0.0], [1.0, k + 1.0]], delimiter=",") for k, n in enumerate((a, b))],
                   (), "clean"),
    "collinear-curve": (".csv", lambda d, a, b: [np.savetxt(d / n, np.c_[np.arange(10.0), (k + 1) * np.arange(10.0)], delimiter=",")
                                                 for k, n in enumerate((a, b))], (), "clean"),
    "coords-1e154-npy": (".npy", _scaled(1e154, "one"), (), "refused"),
    "coords-1e154-csv": (".csv", _scaled(1e154, "one", "csv"), (), "refused"),
    "coords-minus-1e154-csv": (".csv", _scaled(-1e154, "one", "csv"), (), "refused"),
    "coords-1e154-vtk": (".vtk", _bent_scaled(1e154, "vtk"), (), "refused"),
    "coords-1e200-ply": (".ply", _bent_scaled(1e200, "ply"), (), "refused"),
    "coords-1e13-npy": (".npy", _scaled(1e13, "one"), (), "refused"),
    "coords-1e300-all-npy": (".npy", _scaled(1e300), (), "refused"),
    "coords-5e11-all-npy": (".npy", _scaled(5e11 / 3.5), (), "clean"),
    "coords-1e-310-denormal-npy": (".npy", _scaled(1e-310), (), "clean"),
    "coords-1e-160-npy": (".npy", _scaled(1e-160), (), "clean"),
    "coords-nan-csv": (".csv", lambda d, a, b: [np.savetxt(d / n, np.r_[curve(k), [[np.nan, 0]]], delimiter=",") for k, n in
                                                enumerate((a, b))], (), "refused"),
    "coords-inf-npy": (".npy", _array(np.r_[curve(0), [[np.inf, 0]]], np.r_[curve(1), [[0, 0]]]), (), "refused"),
    "frames-nan": (".npz", _frames_npz(bad="nan"), ("--frames", "data"), "refused"),
    "frames-wrong-shape": (".npz", _frames_npz(bad="shape"), ("--frames", "data"), "refused"),
    "frames-not-orthonormal": (".npz", _frames_npz(scale=2.0), ("--frames", "data"), "refused"),
    "frames-1e300-projected": (".npz", _frames_npz(scale=1e300), ("--frames", "data", "--project-frames"), "clean"),
    "frames-1e-300-projected": (".npz", _frames_npz(scale=1e-300), ("--frames", "data", "--project-frames"), "clean"),
    "points-set-many-neighbours": (".txt", lambda d, a, b: (np.savetxt(d / a, bent(0)[0][:12]), np.savetxt(d / b, bent(5)[0][:12])),
                                   ("--neighbours", "1000"), "clean"),
}


def _value(ctx, suffix, write, extra, expect):
    a, b = f"a{suffix}", f"b{suffix}"
    write(ctx.tmp, a, b)
    tree = Tree(ctx.tmp)
    r = ctx.run("compare", a, b, "--json", *extra)
    if expect == "refused":
        assert_refused(r, tree=ctx.tmp, trees=[tree], mentions=(re.compile(r"\b[ab]" + re.escape(suffix)),),
                       absent=("internal error", "out of memory"))
    else:
        outcome = assert_clean(r, tree=ctx.tmp, trees=[tree], absent=("internal error",))
        if outcome == "accepted":
            strict_json(r.stdout, r)


family("value", {k: dict(suffix=s, write=w, extra=e, expect=x) for k, (s, w, e, x) in VALUES.items()}, _value)


# == 4/5. inputs that are not regular files (they would block or never end) ========================

INPUT_SAMPLE = {".csv": "csv", ".vtk": "vtk", ".vtp": "vtp", ".stl": "stl", ".ply": "ply", ".obj": "obj", ".off": "off",
                ".npy": "npy", ".npz": "npz", ".gii": "gii", ".gii.gz": "gii.gz"}


def _special_input(ctx, suffix, make, medial_other=None):
    name = f"x{suffix}"
    make(ctx.tmp / name)
    other = medial_other or ctx.samples[INPUT_SAMPLE[suffix]][1]
    r = ctx.run("compare", name, other, "--json")
    assert_refused(r, tree=ctx.tmp, mentions=(name,))


def _link_to(target):
    return lambda p: p.symlink_to(target)


SPECIAL_INPUTS = {
    "fifo-csv": (".csv", os.mkfifo), "fifo-vtk": (".vtk", os.mkfifo), "fifo-npy": (".npy", os.mkfifo),
    "fifo-stl": (".stl", os.mkfifo), "fifo-gii": (".gii", os.mkfifo),
    "dev-zero-csv": (".csv", _link_to("/dev/zero")), "dev-zero-vtk": (".vtk", _link_to("/dev/zero")),
    "dev-zero-vtp": (".vtp", _link_to("/dev/zero")), "dev-zero-stl": (".stl", _link_to("/dev/zero")),
    "dev-zero-ply": (".ply", _link_to("/dev/zero")), "dev-zero-obj": (".obj", _link_to("/dev/zero")),
    "dev-zero-off": (".off", _link_to("/dev/zero")), "dev-zero-npy": (".npy", _link_to("/dev/zero")),
    "dev-zero-npz": (".npz", _link_to("/dev/zero")), "dev-zero-gii": (".gii", _link_to("/dev/zero")),
    "dev-zero-gii-gz": (".gii.gz", _link_to("/dev/zero")), "dev-null-csv": (".csv", _link_to("/dev/null")),
}
family("special-input", {k: dict(suffix=s, make=m) for k, (s, m) in SPECIAL_INPUTS.items()}, _special_input)
family("special-input-medial", {
    "dev-zero-m3d": dict(suffix=".m3d", make=_link_to("/dev/zero"), medial_other=SREP / "ellipsoid-refined" / "ellipsoid.m3d"),
    "dev-zero-srep-json": dict(suffix=".srep.json", make=_link_to("/dev/zero"), medial_other=SREP / "reordered_srep.srep.json"),
    "fifo-srep-json": dict(suffix=".srep.json", make=os.mkfifo, medial_other=SREP / "reordered_srep.srep.json"),
    "fifo-header": dict(suffix=".xml", make=os.mkfifo, medial_other=HIP / "header.xml"),
    "srep-spoke-is-fifo": dict(suffix=".xml", make=lambda p: (_srep_files(p.parent / "h"), (p.parent / "h" / "up.vtp").unlink(),
                                                              os.mkfifo(p.parent / "h" / "up.vtp"),
                                                              p.write_text(srep_header(5, 5, "h/up.vtp", "h/down.vtp", "h/crest.vtp"))),
                               medial_other=HIP / "header.xml"),
}, _special_input)


@case("special-input-key-is-fifo")
def _key_fifo(ctx):
    os.mkfifo(ctx.tmp / "k.vtk")
    r = ctx.run("compare", A, B, "--key", "k.vtk@0.5")
    assert_refused(r, tree=ctx.tmp, mentions=("k.vtk",))


# == 7. viewer text ================================================================================

TITLE = re.compile(r'"title":\{"text":("(?:[^"\\]|\\.)*")')


def _titles(page: str) -> list[str]:
    return [json.loads(m) for m in TITLE.findall(page)]


def _viewer(ctx, name_a, name_b, medial=False):
    if medial:
        (ctx.tmp / name_a[0]).mkdir()
        a = ctx.tmp / name_a[0] / name_a[1]
        _srep_files(a.parent)
        a.write_text(srep_header(5, 5))
        b = HIP / "header.xml"
        shown = [f"{name_a[0]}/{name_a[1]}"]
    else:
        a, b = ctx.tmp / name_a, ctx.tmp / name_b
        shutil.copy(A, a), shutil.copy(B, b)
        shown = [name_a, name_b]
    r = ctx.run("view", a, b, "-o", "page.html", "--steps", 3)
    assert_ok(r, tree=ctx.tmp)
    page = (ctx.tmp / "page.html").read_text()
    titles = [t for t in _titles(page) if "-&gt;" in t or "->" in t]
    assert titles, "no title naming the files in the page"
    for t in titles:
        assert "<" not in t and ">" not in t, f"the title is markup, not text: {t!r}"
        for s in shown:
            assert s in html.unescape(t), f"the title does not show {s!r} as text: {t!r}"
    for s in shown:  # nowhere in the page as raw markup either (plotly writes '<' as \u003c in JSON)
        for form in (s, json.dumps(s)[1:-1], s.replace("<", "\\u003c").replace(">", "\\u003e").replace("/", "\\u002f")):
            if "<" in s:
                assert form not in page, f"the page holds the raw name {s!r} (as {form!r})"


family("viewer-escapes", {
    "bold": dict(name_a="<b>x<b>.vtk", name_b="y.vtk"),
    "img-onerror": dict(name_a="<img src=x onerror=alert(1)>.vtk", name_b="b.vtk"),
    "script": dict(name_a="a.vtk", name_b="<script>alert(1)<script>.vtk"),
    "ampersand-quotes": dict(name_a="a&amp;b \"q\" 'p'.vtk", name_b="c&lt;d.vtk"),
    "medial-folder-makes-a-tag": dict(name_a=("<b>x<", "b>.xml"), name_b=None, medial=True),
}, _viewer)


# == unicode and spaces ============================================================================

@case("unicode-and-spaces-in-paths")
def _unicode(ctx):
    d = ctx.tmp / "données é" / "sub dir"
    d.mkdir(parents=True)
    a, b = d / "ε 1.vtk", d / "ε 2.vtk"
    shutil.copy(A, a), shutil.copy(B, b)
    for out in ("résultat ☃.pvd", "dossier ☃", "r ☃.npz", "r ☃.html"):
        r = ctx.run("interpolate", a, b, "-o", out, "--steps", 3)
        assert_ok(r, tree=ctx.tmp)
    pvd = (ctx.tmp / "résultat ☃.pvd").read_text(encoding="utf-8")
    assert len(re.findall(r'file="résultat ☃/', pvd)) == 3
    assert all((ctx.tmp / f).exists() for f in re.findall(r'file="([^"]+)"', pvd))
    r = ctx.run("compare", a, b, "--json")
    assert_ok(r, json_out=True)
    assert strict_json(r.stdout)["source"] == str(a)
    r = ctx.run("compare", d / "ε 3.vtk", b)
    assert_refused(r, mentions=("ε 3.vtk",))


@case("unicode-srep-folder-with-spaces")
def _unicode_srep(ctx):
    h = ctx.tmp / "my s-rep ☃"
    h.mkdir()
    for n in SPOKES:
        shutil.copy(ELL / n, h / f"spoke {n}")
    (h / "head er.xml").write_text(srep_header(5, 5, *(f"spoke {n}" for n in SPOKES)))
    r = ctx.run("interpolate", h / "head er.xml", HIP / "header.xml", "-o", "out ☃", "--steps", 3)
    assert_ok(r, tree=ctx.tmp)
    assert len(list((ctx.tmp / "out ☃").glob("*.xml"))) == 3


@case("non-utf8-file-names", fresh=True)
def _bytes_names(ctx):
    """File names that are not UTF-8 (valid on Linux): read, written and printed without a crash."""
    a = os.fsdecode(b"a\xff.vtk")
    shutil.copy(A, ctx.tmp / a)
    r = ctx.fresh("interpolate", a, B, "-o", os.fsdecode(b"o\xfe.npz"), "--steps", 3)
    assert_ok(r, tree=ctx.tmp)
    r = ctx.fresh("compare", a, B, "--json")
    assert_ok(r, json_out=True)
    r = ctx.fresh("compare", os.fsdecode(b"n\xfd.vtk"), B)
    assert_refused(r, tree=ctx.tmp)


# == found by a later hostile pass (each fails until rotflow is fixed) ==============================

def _curves(folder: Path, n: int = 16):
    """A small corresponding pair of closed curves (c0.csv, c1.csv): a batch pair that runs in ~1 s."""
    np.savetxt(folder / "c0.csv", curve(0, n), delimiter=",")
    np.savetxt(folder / "c1.csv", curve(1, n), delimiter=",")


def _harness_reached(r) -> bool:
    """Whether a run with ``forbid=[...]`` got as far as the forbidden function (work started)."""
    return r.code == 99 and "[test harness]" in r.stderr


# A manifest (or summary) that is a FIFO: open() blocks forever waiting for a writer. "It never
# hangs": refused at once. (batch.read_manifest and batch.summary_is_ours open without a check.)
@case("later-batch-manifest-is-fifo")
def _later_manifest_fifo(ctx):
    os.mkfifo(ctx.tmp / "m.csv")
    tree = Tree(ctx.tmp)
    r = ctx.run("batch", "m.csv", cwd=ctx.tmp, forbid=["rotflow.cli.batch.run_batch"], timeout=6)
    assert_refused(r, tree=ctx.tmp, trees=[tree], mentions=("m.csv",), max_seconds=5)


def _later_summary_fifo(ctx, summary):
    shutil.copy(A, ctx.tmp / "a.vtk"), shutil.copy(B, ctx.tmp / "b.vtk")
    _manifest(ctx.tmp / "m.csv", [("a.vtk", "b.vtk", "out/x.npz", "--steps 3")])
    os.mkfifo(ctx.tmp / summary)
    tree = Tree(ctx.tmp)
    r = ctx.run("batch", "m.csv", *(["--summary", summary] if summary != "m-summary.csv" else []), cwd=ctx.tmp,
                forbid=["rotflow.cli.batch.run_batch"], timeout=6)
    assert_refused(r, tree=ctx.tmp, trees=[tree], mentions=(summary,), max_seconds=5)


family("later-batch-summary-is-fifo", {"given": dict(summary="s.csv"), "default-name": dict(summary="m-summary.csv")},
       _later_summary_fifo)


# A NUL byte in a manifest cell: os.path.realpath raises ValueError("embedded null byte"), which
# read_manifest / _confined / _refuse_overlaps do not turn into an InputError -> "internal error", exit 1.
family("later-batch-refused-nul", {
    "in-output": dict(rows=[], raw=b"source,target,output\na.vtk,b.vtk,out/x\x00.npz\n", mentions=("m.csv",)),
    "in-source": dict(rows=[], raw=b"source,target,output\na\x00.vtk,b.vtk,out/x.npz\n", mentions=("m.csv",)),
    "in-key": dict(rows=[], raw=b"source,target,output,options\na.vtk,b.vtk,out/x.npz,--key a\x00.vtk@0.5\n", mentions=("m.csv",)),
}, _batch_case)


def _later_truncated_manifest(d):
    """A manifest longer than read_manifest's 64 Mi-character read, so the read ends inside the last row's
    output cell: rotflow then runs 'a.vtk,b.vtk,out/tw' (writing a folder out/tw nobody named) and
    silently drops whatever follows. Whitespace-only lines are skipped as blank rows."""
    head, row1, row2 = "source,target,output\n", "a.vtk,b.vtk,out/one.npz\n", "a.vtk,b.vtk,out/two.npz\n"
    limit, cut = 64 << 20, len("a.vtk,b.vtk,out/tw")
    line = " " * 99999 + "\n"
    n, rest = divmod(limit - len(head) - len(row1) - cut, len(line))
    text = head + line * n + " " * (rest - 1) + "\n" + row1 + row2
    assert text[limit - 6:limit] == "out/tw"
    (d / "m.csv").write_text(text)


@case("later-batch-manifest-longer-than-read-limit")
def _later_long_manifest(ctx):
    """A manifest rotflow cannot read whole must be refused, not cut (work would start on a row that
    is not the user's). Fails with exit 99: run_batch was reached with the truncated rows."""
    root = ctx.tmp / "root"
    root.mkdir()
    shutil.copy(A, root / "a.vtk"), shutil.copy(B, root / "b.vtk")
    _later_truncated_manifest(root)
    tree = Tree(ctx.tmp)
    r = ctx.run("batch", "m.csv", cwd=root, forbid=["rotflow.cli.batch.run_batch"], timeout=30)
    assert_refused(r, tree=ctx.tmp, trees=[tree], mentions=("m.csv",))


@case("later-batch-quoted-newline-kept-in-output")
def _later_quoted_newline(ctx):
    """A quoted cell with a newline is one CSV value: 'out/x<newline>y.npz' and 'out/xy.npz' are two
    outputs. read_manifest splits the text into lines first and the csv module rejoins the quoted
    field without its newline, so rotflow writes 'out/xy.npz' for the first row (and here calls the two
    rows one output). Either refuse names with newlines, or keep them: never write another name."""
    root = ctx.tmp
    shutil.copy(A, root / "a.vtk"), shutil.copy(B, root / "b.vtk")
    _manifest(root / "m.csv", [("a.vtk", "b.vtk", "out/x\ny.npz", ""), ("a.vtk", "b.vtk", "out/xy.npz", "")])
    tree = Tree(root)
    r = ctx.run("batch", "m.csv", cwd=root, forbid=["rotflow.cli.batch.run_batch"])
    if not _harness_reached(r):
        assert_refused(r, tree=root, trees=[tree], absent=("also written by",))


@case("later-batch-manifest-with-bom")
def _later_bom(ctx):
    """Spreadsheets save "CSV UTF-8" with a byte-order mark; rotflow reads the first column as
    '\\ufeffsource' and says the manifest lacks 'source' although its header shows it. Accept it, or
    say what is wrong."""
    root = ctx.tmp
    shutil.copy(A, root / "a.vtk"), shutil.copy(B, root / "b.vtk")
    (root / "m.csv").write_bytes(b"\xef\xbb\xbfsource,target,output\r\na.vtk,b.vtk,out/x.npz\r\n")
    r = ctx.run("batch", "m.csv", cwd=root, forbid=["rotflow.cli.batch.run_batch"])
    if not _harness_reached(r):
        assert_refused(r, tree=root, absent=("missing: source",))


@case("later-batch-summary-is-key-input-force")
def _later_summary_key(ctx):
    """--summary naming a row's --key shape: the key is an input, never written, even with --force.
    cmd_batch's check covers the manifest, sources, targets and outputs, not keys, so the key file is
    replaced by the summary CSV (fails here with exit 99: the batch started)."""
    _batch_case(ctx, [("a.vtk", "b.vtk", "out/x.npz", "--steps 3 --key data/a.vtk@0.5")],
                args=("--summary", "data/a.vtk", "--force"), mentions=("data/a.vtk",))


@case("later-batch-summary-without-suffix", fresh=True)
def _later_summary_folder(ctx):
    """--summary results (no suffix): cmd_batch checks it as a folder output, the batch runs every pair,
    then write_summary fails ("cannot be written (Is a directory)"), exit 2 after the work, no summary.
    Either refuse before any work, or write the summary there."""
    root = ctx.tmp
    _curves(root)
    _manifest(root / "m.csv", [("c0.csv", "c1.csv", "out/x.npz", "--steps 2")])
    with ctx.gate:
        r = run_cli(["batch", "m.csv", "--workers", "1", "--summary", "results"], root, timeout=90)
    if r.code == 2:
        assert_refused(r, tree=root, mentions=("results",))
        assert not (root / "out").exists(), f"refused after the work was done (out/ written){r.describe()}"
    else:
        assert r.code == 0 and r.stderr == "", f"expected success or an up-front refusal{r.describe()}"
        assert (root / "results").is_file(), "no summary written"


@case("later-batch-summary-user-file-made-during-run", fresh=True)
def _later_summary_race(ctx):
    """The summary is checked once at the start and written with force=True at the end: a file of the
    user's that appears at the summary's name while the batch runs is replaced without --force."""
    root = ctx.tmp
    _curves(root)
    _manifest(root / "m.csv", [("c0.csv", "c1.csv", "out/x.npz", "--steps 2")])
    mine = "the user's own spreadsheet\n"
    with ctx.gate:
        run = spawn(["batch", "m.csv", "--workers", "1"], root, timeout=90)
        started = wait_for(lambda: run.poll() or any("multiprocessing" in c for _, c in session_processes(run.pid)), 60)
        (root / "m-summary.csv").write_text(mine)
        r = run.wait()
    assert started and r.code is not None, f"the batch never started its cluster (precondition){r.describe()}"
    assert (root / "m-summary.csv").read_text() == mine, f"the user's m-summary.csv was replaced without --force{r.describe()}"
    assert leftovers(root) == []


@case("later-batch-ctrl-c-whole-group", fresh=True)
def _later_batch_ctrl_c(ctx):
    """Ctrl-C at a terminal sends SIGINT to the whole foreground process group, dask's worker
    processes too: each prints a KeyboardInterrupt traceback on stderr (the workers inherit it).
    Promise: exit 130 with one line, nothing left."""
    root = ctx.tmp
    _curves(root)
    _manifest(root / "m.csv", [("c0.csv", "c1.csv", "out/x.npz", "--steps 40000")])
    with ctx.gate:
        run = spawn(["batch", "m.csv", "--workers", "1"], root, timeout=90)
        reached = wait_for(lambda: run.poll() or ((root / "out").is_dir() and _partial_seen(root / "out")), 60)
        mid = reached and not run.poll()
        if mid:
            time.sleep(0.5)
            os.killpg(run.pid, signal.SIGINT)
        r = run.wait()
    assert mid, f"the batch was not caught writing (precondition){r.describe()}"
    assert r.code == 130, f"expected exit 130{r.describe()}"
    assert "Traceback" not in r.stderr and len(r.stderr.splitlines()) <= 1 and r.stdout == "", f"not one line{r.describe()}"
    assert leftovers(root) == [], f"left {leftovers(root)}"


@case("later-own-long-name-folder-replaced-leaves-temporary")
def _later_long_name(ctx):
    """A 238-byte folder name: the temporary .NAME.partial-PID fits in 255 bytes, the '-old' name the old
    folder is moved to while it is replaced does not. atomic_paths renames outside its clean-up, so
    the complete temporary is left beside the output (exit 2 'File name too long')."""
    name = "n" * 238
    _made(ctx, name)
    tree = Tree(ctx.tmp / name)
    r = ctx.run(*interp("-o", name, "--steps", 4, "--force"))
    assert_clean(r, tree=ctx.tmp)
    if r.code != 0:
        tree.assert_unchanged()


# python -c: close a descriptor (or leave a removed working folder), then exec `python -m rotflow ARGS`,
# so the interpreter starts the way a daemon or cron job would start it.
_CLOSE_STDERR = ("-c", "import os, sys; os.close(2); os.execv(sys.executable, [sys.executable, '-m', 'rotflow'] + sys.argv[1:])")
_GONE_CWD = ("-c", "import os, sys; os.mkdir('gone'); os.chdir('gone'); os.rmdir('../gone'); "
                   "os.execv(sys.executable, [sys.executable, '-m', 'rotflow'] + sys.argv[1:])")


@case("later-stderr-closed-interpolate", fresh=True)
def _later_stderr_closed(ctx):
    """stderr closed (sys.stderr is None): cli._progress calls sys.stderr.isatty() -> 'internal error
    (AttributeError ...)', exit 1, printed on stdout, nothing written."""
    with ctx.gate:
        r = run_cli(interp("-o", "x.npz", "--steps", 3), ctx.tmp, program=_CLOSE_STDERR)  # no -q: the progress check runs
    assert r.code == 0 and "error" not in r.stdout, f"a plain run fails when stderr is closed{r.describe()}"
    assert (ctx.tmp / "x.npz").is_file()


@case("later-stderr-closed-json-stdout-clean", fresh=True)
def _later_stderr_closed_json(ctx):
    """stderr closed: the error line is printed with print(file=sys.stderr), i.e. to stdout, so a
    consumer of `compare --json` reads 'rotflow: error: ...' as its JSON."""
    with ctx.gate:
        r = run_cli(["compare", "nope.vtk", str(B), "--json"], ctx.tmp, program=_CLOSE_STDERR)
    assert r.code == 2 and r.stdout == "", f"stdout must hold JSON or nothing{r.describe()}"


@case("later-working-folder-removed", fresh=True)
def _later_gone_cwd(ctx):
    """The working folder was removed: check_output's Path.cwd() raises FileNotFoundError without a
    file name, and the one line is just 'rotflow: error: No such file or directory'."""
    out = ctx.tmp / "o.npz"
    with ctx.gate:
        r = run_cli(interp("-o", out, "--steps", 3), ctx.tmp, program=_GONE_CWD)
    assert_clean(r, mentions=(re.compile(r"o\.npz|working"),))


# == the reports (after every case is registered) ===================================================

@pytest.mark.parametrize("name", sorted(CASES))
def test_safety(name, outcomes):
    exc = outcomes[name]
    if exc is not None:
        raise exc


def test_sample_data_untouched(outcomes):
    """No case may have written into tests/data (every input there is read-only to rotflow)."""
    outcomes["_data"].assert_unchanged("tests/data")
