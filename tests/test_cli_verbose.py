"""-v names each stage with its wall time; on a terminal the running stage is named while it runs."""

from __future__ import annotations

import re
import sys
import time

import pytest

from conftest import DATA
from rotflow.cli import stages as _stages
from rotflow.cli import pair as pipeline
from rotflow.cli.main import main

A = str(DATA / "bent" / "g01_bent00.vtk")
B = str(DATA / "bent" / "g01_bent05.vtk")
SECONDS = r"in \d+\.\d\d s"


def run(argv, capsys):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def test_verbose_says_each_stage_with_its_time_on_stderr(tmp_path, capsys):
    out = tmp_path / "page.html"
    code, stdout, err = run(["view", A, B, "-o", out, "--steps", "3", "-v"], capsys)
    assert code == 0, err
    assert stdout == f"wrote {out} (3 times, 492 vertices)\n"  # stdout holds the results only
    lines = err.splitlines()
    expected = [rf"rotflow: read {re.escape(A)} \(492 vertices\) {SECONDS}", rf"rotflow: read {re.escape(B)} \(492 vertices\) {SECONDS}",
                rf"rotflow: built the rotational flow {SECONDS}", rf"rotflow: built the straight flow {SECONDS}",
                rf"rotflow: checked the paths for collisions {SECONDS}", rf"rotflow: wrote {re.escape(str(out))} {SECONDS}",
                rf"rotflow: done {SECONDS}"]
    assert len(lines) == len(expected), err
    for line, pattern in zip(lines, expected):
        assert re.fullmatch(pattern, line), (line, pattern)
    times = [float(re.search(r"in (\d+\.\d\d) s", line).group(1)) for line in lines]
    assert times[-1] >= sum(times[:-1]) - 0.05  # the total holds the stages


def test_the_times_are_the_stages_own(tmp_path, capsys, monkeypatch):
    """A stage made slow shows its own time, and only it."""
    real = pipeline.build_flow

    def slow(*args, **kw):
        time.sleep(0.6)
        return real(*args, **kw)

    monkeypatch.setattr(pipeline, "build_flow", slow)
    code, _, err = run(["interpolate", A, B, "-o", tmp_path / "s.npz", "--steps", "3", "-v"], capsys)
    assert code == 0, err
    seconds = {m.group(1): float(m.group(2)) for m in re.finditer(r"rotflow: (.*?)(?: \(.*\))? in (\d+\.\d\d) s", err)}
    assert seconds["built the rotational flow"] >= 0.6
    assert seconds[f"wrote {tmp_path / 's.npz'}"] < 0.6 and seconds["done"] >= 0.6


def test_check_and_compare_verbose(tmp_path, capsys):
    code, stdout, err = run(["check", A, B, "-v", "--repair", "--picture", tmp_path / "c.png"], capsys)
    assert code == 0, err
    for said in ("built the rotational flow", "checked and repaired the path", "checked the rotational path for collisions",
                 "built the straight flow", "checked the straight path for collisions", f"drew {tmp_path / 'c.png'}", "done"):
        assert re.search(rf"^rotflow: {re.escape(said)} {SECONDS}$", err, re.MULTILINE), (said, err)
    assert "rotflow:" not in stdout
    code, stdout, err = run(["compare", A, B, "-v", "--json"], capsys)
    assert code == 0 and stdout.startswith("{") and re.search(rf"computed the shape metrics {SECONDS}", err)


def test_quiet_and_verbose_are_exclusive_and_a_failed_run_says_one_line(tmp_path, capsys):
    code, _, err = run(["interpolate", A, B, "-o", tmp_path / "s.npz", "-q", "-v"], capsys)
    assert code == 2 and "not allowed with argument" in err and len(err.splitlines()) == 1
    code, _, err = run(["interpolate", A, tmp_path / "missing.vtk", "-o", tmp_path / "s.npz", "-v"], capsys)
    assert code == 2
    assert err.splitlines()[-1].startswith("rotflow: error:") and "done in" not in err  # no total for a failed run
    assert not any("missing.vtk" in line for line in err.splitlines()[:-1])  # the failed stage is not said as done


def test_the_running_stage_is_named_on_a_terminal_only(tmp_path, capsys, monkeypatch):
    """No wait is silent on a terminal: the running stage is named on a line of its own (a slow one
    too), erased when it ends, and the results on stdout never share its row."""
    real = pipeline.build_flow

    def slow(*args, **kw):
        time.sleep(0.5)
        return real(*args, **kw)

    monkeypatch.setattr(pipeline, "build_flow", slow)
    code, _, err = run(["interpolate", A, B, "-o", tmp_path / "a.npz", "--steps", "3"], capsys)
    assert code == 0 and err == ""  # not a terminal: nothing
    monkeypatch.setattr(sys.stderr, "isatty", lambda: True, raising=False)
    code, out, err = run(["interpolate", A, B, "-o", tmp_path / "b.npz", "--steps", "3"], capsys)
    assert code == 0 and out.startswith("wrote ")
    shown = re.findall(r"\r(rotflow: [^\r]*?) *\r", err)
    assert "rotflow: building the rotational flow ..." in shown and f"rotflow: reading {A} ..." in shown, repr(err)
    assert err.endswith("\r")  # erased: the terminal is left clean
    code, _, err = run(["interpolate", A, B, "-o", tmp_path / "c.npz", "--steps", "3", "-q"], capsys)
    assert code == 0 and err == ""


def test_results_printed_while_a_stage_is_named_erase_it_first(monkeypatch):
    import io

    from rotflow.cli.progress import displayed

    class Args:
        quiet = verbose = json = False

    term = io.StringIO()
    term.isatty = lambda: True
    monkeypatch.setattr(sys, "stderr", term)
    with displayed(Args()):
        _stages.begin("computing the shape metrics")
        print("the table")  # stdout: the status line is erased before it
        said = term.getvalue()
    assert said == "\rrotflow: computing the shape metrics ..." + "\r" + " " * 40 + "\r", repr(said)


def test_stages_nest_and_a_leaf_ends_where_the_next_begins():
    said = []

    class Listener:
        def begin(self, s):
            said.append(("begin", s.doing, s.depth))

        def end(self, s):
            said.append(("end", s.done, s.detail, s.failed))

    with _stages.listening(Listener()):
        _stages.begin("reading a", "read a")
        with _stages.stage("building", "built"):
            _stages.begin("reading key", "read key").end("3 vertices")
            _stages.begin("fitting", "fitted")
        _stages.begin("writing", "wrote")
    assert said == [("begin", "reading a", 0), ("end", "read a", None, False), ("begin", "building", 0),
                    ("begin", "reading key", 1), ("end", "read key", "3 vertices", False), ("begin", "fitting", 1),
                    ("end", "fitted", None, False), ("end", "built", None, False), ("begin", "writing", 0),
                    ("end", "wrote", None, False)]
    said.clear()
    with pytest.raises(KeyError):
        with _stages.listening(Listener()):
            with _stages.stage("building", "built"):
                raise KeyError("x")
    assert said == [("begin", "building", 0), ("end", "built", None, True)]
    assert _stages.begin("unheard").end().seconds is None  # no listener: nothing kept
    s = _stages.Stage("reading a.vtk", "read a.vtk")
    assert s.end("12 vertices") is s and s.detail == "12 vertices" and s.seconds >= 0 and not s.failed
    assert s.end("again").detail == "12 vertices"  # ended once
