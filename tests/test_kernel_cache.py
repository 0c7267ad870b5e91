"""numba's cache of rotflow's kernels: filled on a first run and reused after it, announced on stderr when
compiling takes more than a second, and working when the package folder cannot be written (a system-wide
install: numba then keeps the cache in the user's cache folder). Fresh interpreters, empty cache folders."""

from __future__ import annotations

import json
import os
import shutil
import stat
import subprocess
import sys
from pathlib import Path

import numpy as np

import rotflow
from rotflow import shapes
from rotflow.io import Shape, write_shape

NOTICE = "rotflow: compiling kernels, first run only"


def _env(**extra) -> dict:
    env = {k: v for k, v in os.environ.items() if k not in ("NUMBA_CACHE_DIR", "ROTFLOW_KERNELS", "PYTHONPATH")}
    env.update(ROTFLOW_KERNELS="numba", **extra)  # numba at every size: small inputs would run on numpy
    return env


def _cache_files(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.rglob("*") if p.suffix in (".nbi", ".nbc"))


def test_a_fresh_cache_folder_is_filled_announced_and_reused(tmp_path):
    e = shapes.ellipse(40)
    write_shape(tmp_path / "a.csv", Shape(e))
    write_shape(tmp_path / "b.csv", Shape(shapes.bend(e, 0.5)))
    cache = tmp_path / "cache"
    cmd = [sys.executable, "-m", "rotflow", "compare", str(tmp_path / "a.csv"), str(tmp_path / "b.csv"), "--json"]
    first = subprocess.run(cmd, env=_env(NUMBA_CACHE_DIR=str(cache)), capture_output=True, text=True, timeout=600)
    assert first.returncode == 0, first.stderr
    lines = first.stderr.splitlines()
    assert lines[0].startswith(NOTICE) and lines[-1].startswith("rotflow: kernels compiled in "), first.stderr
    filled = _cache_files(cache)
    assert any(name.endswith(".nbc") for name in filled) and any(name.endswith(".nbi") for name in filled)
    again = subprocess.run(cmd, env=_env(NUMBA_CACHE_DIR=str(cache)), capture_output=True, text=True, timeout=600)
    assert again.returncode == 0 and again.stderr == "", again.stderr  # loaded, not compiled: nothing to say
    assert json.loads(again.stdout) == json.loads(first.stdout) and _cache_files(cache) == filled
    quiet = subprocess.run(cmd + ["--quiet"], env=_env(NUMBA_CACHE_DIR=str(tmp_path / "other")), capture_output=True,
                           text=True, timeout=600)
    assert quiet.returncode == 0 and quiet.stderr == "" and _cache_files(tmp_path / "other")


CALL = """
import json, numpy as np, rotflow
from rotflow import TOL
from rotflow._kernels import backend, log3
log3(np.repeat(np.eye(3)[None], 4, axis=0), TOL)
print(json.dumps({"file": rotflow.__file__, "compiled": backend.compiled_seconds()}))
"""


def test_a_read_only_package_folder_keeps_its_cache_in_the_users_cache_folder(tmp_path):
    """The package copied to a folder that cannot be written: mode a-w, and a file named __pycache__ where
    numba would make its folder (so that root, who writes through the mode bits, cannot either)."""
    pkg = tmp_path / "site" / "rotflow"
    shutil.copytree(Path(rotflow.__file__).parent, pkg, ignore=shutil.ignore_patterns("__pycache__"))
    folders = [p for p in pkg.rglob("*") if p.is_dir()] + [pkg]
    for folder in folders:
        (folder / "__pycache__").write_text("")
    for p in [*pkg.rglob("*"), pkg]:
        p.chmod(p.stat().st_mode & ~(stat.S_IWUSR | stat.S_IWGRP | stat.S_IWOTH))
    xdg = tmp_path / "xdg"
    env = _env(PYTHONPATH=str(tmp_path / "site"), XDG_CACHE_HOME=str(xdg))
    try:
        runs = [subprocess.run([sys.executable, "-c", CALL], env=env, capture_output=True, text=True, timeout=600)
                for _ in range(2)]
    finally:
        for p in [*pkg.rglob("*"), pkg]:
            p.chmod(p.stat().st_mode | stat.S_IWUSR)
    assert all(r.returncode == 0 for r in runs), runs[0].stderr + runs[1].stderr
    first, second = (json.loads(r.stdout.strip().splitlines()[-1]) for r in runs)
    assert Path(first["file"]).parent == pkg
    assert first["compiled"] > 0 and second["compiled"] == 0  # compiled once, then loaded
    assert _cache_files(xdg / "numba") and not _cache_files(pkg)
    assert np.all([p.is_file() for p in pkg.rglob("__pycache__")])  # nothing was written in the package


def test_a_command_reports_its_own_compiling_not_the_process_s(tmp_path, capsys, monkeypatch):
    """main() inside a longer process (a notebook, this suite) that compiled for 5 s before: nothing to say."""
    from rotflow._kernels import backend
    from rotflow.cli.main import main

    e = shapes.ellipse(12)
    write_shape(tmp_path / "a.csv", Shape(e))
    write_shape(tmp_path / "b.csv", Shape(2.0 * e))
    monkeypatch.setitem(backend._compiles, "seconds", backend._compiles["seconds"] + 5.0)
    assert main(["compare", str(tmp_path / "a.csv"), str(tmp_path / "b.csv"), "--json"]) == 0
    assert "compiled" not in capsys.readouterr().err
    assert backend.compile_notice is None  # restored after the command


class Unwritable:
    """A stderr that refuses writes, as `2>&-` can leave one (EBADF)."""

    def write(self, text):
        raise OSError(9, "Bad file descriptor")

    def flush(self):
        raise OSError(9, "Bad file descriptor")

    def isatty(self):
        return False


def test_a_notice_to_an_unwritable_stderr_does_not_fail_the_command(monkeypatch):
    """`2>&-` can leave sys.stderr on a descriptor that refuses writes (EBADF): the compile notice at a command's
    end raised out of it (exit 1 after a complete JSON). What is said on stderr never fails a command."""
    from types import SimpleNamespace

    from rotflow._kernels import backend
    from rotflow.cli.progress import Display, compile_notices

    args = SimpleNamespace(quiet=False, display=Display(verbose=True))
    monkeypatch.setattr("sys.stderr", Unwritable())
    with compile_notices(args):
        monkeypatch.setitem(backend._compiles, "seconds", backend._compiles["seconds"] + 3.0)  # compiled 3 s
    args.display.close()  # -v's last line, said the same way


def test_an_error_to_an_unwritable_stderr_keeps_its_exit_code(tmp_path, monkeypatch):
    """Bad input with a stderr that refuses writes: exit 2 (the message cannot be said), not an OSError out of main."""
    from rotflow.cli.main import main

    monkeypatch.setattr("sys.stderr", Unwritable())
    assert main(["compare", str(tmp_path / "missing.vtk"), str(tmp_path / "other.vtk"), "--json"]) == 2
