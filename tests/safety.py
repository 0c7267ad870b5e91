"""A harness for hostile tests of the ``rotflow`` command line (used by test_safety.py, test_fuzz.py).

What it gives:

* :func:`spawn` / :func:`run_cli`: ``python -m rotflow ARGS`` in a fresh process, in its own session
  (so a hung run and everything it started can be ended together), under resource limits
  (address space, file size, no core files) and a wall-clock limit; the result holds the exit
  code, stdout, stderr, seconds and the peak resident memory of that run (``os.wait4``'s rusage of
  that child and its waited-for descendants, so runs in parallel threads do not mix up).
* :class:`Zygote` / :class:`ZygotePool`: a warm Python that has imported rotflow and its readers
  once and forks one child per case; the child applies the same limits and calls
  ``rotflow.cli.main.main(argv)`` as ``python -m rotflow`` would. A fresh interpreter costs ~2-3 s on
  this machine, a forked child ~0.05 s, so the hundreds of cheap cases use this and the cases
  that need a real process (signals, locks held by two processes, the batch's children) use
  :func:`spawn`. What the zygote cannot see: warnings printed while rotflow is imported, and
  output written at interpreter exit (the child leaves with ``os._exit``).
* :class:`Tree`: checksums of every entry under a folder (files, links, folders, FIFOs), taken
  before and compared after, to prove a run left the user's files alone.
* :func:`assert_refused`, :func:`assert_ok`, :func:`assert_clean`: the promises of one run.

The limits: a normal run (compare / interpolate of the 492-vertex sample meshes to every output
form, an s-rep folder) passes with RLIMIT_AS = 1 GB (measured: VmPeak of a warm process is ~0.9 GB,
most of it numba/LLVM and VTK reservations), so 2 GB leaves room for a normal run and still stops
the multi-gigabyte "bombs" (a file that makes a reader allocate 10 GB fails, not the machine).
"""

from __future__ import annotations

import hashlib
import html
import io
import json
import os
import queue
import re
import signal
import stat
import subprocess
import sys
import tempfile
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

HERE = Path(__file__).resolve().parent
DATA = HERE / "data"
BENT = DATA / "bent"
SREP = DATA / "srep"

#: RLIMIT_AS of every run (see the module notes for why 2 GB).
MEM_LIMIT = 2 << 30
#: Wall-clock limit of one run; a run still going then is killed and counts as a hang.
WALL_LIMIT = 20.0
#: A refusal must come well within the wall-clock limit ...
REFUSE_SECONDS = 15.0
#: ... and without touching much memory (a normal run peaks at ~250-400 MB).
RSS_LIMIT = 1 << 30

#: What rotflow's one error line starts with.
ERROR_PREFIX = "rotflow: error:"
#: Signs of an error path that is not rotflow's own one line.
NOISE = re.compile(r"Traceback|ERROR:root:|^\s*File \"|\b\w*Warning\b|vtk\w*\s*\(0x|Segmentation fault|core dumped",
                   re.MULTILINE)


# -- one run ---------------------------------------------------------------------------------------

@dataclass
class Result:
    """What one run did. ``code`` is the exit status (negative: ended by that signal)."""

    argv: list
    cwd: str
    code: int | None
    stdout: str
    stderr: str
    seconds: float
    peak_rss: int  # bytes
    timed_out: bool = False

    def describe(self) -> str:
        """The run in a form to paste into a report (and into assertion messages)."""
        err = self.stderr if len(self.stderr) < 3000 else self.stderr[:1500] + "\n...\n" + self.stderr[-1500:]
        out = self.stdout if len(self.stdout) < 600 else self.stdout[:600] + "..."
        return (f"\n  command: rotflow {' '.join(_quote(a) for a in self.argv)}\n  cwd: {self.cwd}\n"
                f"  exit: {self.code}{' (killed: over the wall-clock limit)' if self.timed_out else ''}  "
                f"seconds: {self.seconds:.2f}  peak RSS: {self.peak_rss / 2**20:.0f} MB\n"
                f"  stderr: {err!r}\n  stdout: {out!r}")


def _quote(a: str) -> str:
    return a if re.fullmatch(r"[\w@%+=:,./-]+", a) else repr(a)


# Sets the limits and becomes `python -m rotflow ...` (same pid, so signals and wait4 reach it).
# A stub process rather than preexec_fn: preexec_fn is unsafe when the test runs several spawns
# from threads (the forked child may deadlock on a lock another thread held), the stub is not.
_STUB = r"""
import os, resource, signal, sys
signal.signal(signal.SIGINT, signal.SIG_DFL)  # Python's Ctrl-C, as in a terminal, also under a parent that ignores it
os.chdir(sys.argv.pop(1))
mem, fsize = int(sys.argv[1]), int(sys.argv[2])
if mem > 0:
    resource.setrlimit(resource.RLIMIT_AS, (mem, mem))
if fsize >= 0:
    resource.setrlimit(resource.RLIMIT_FSIZE, (fsize, fsize))
resource.setrlimit(resource.RLIMIT_CORE, (0, 0))
os.execv(sys.argv[3], sys.argv[3:])
"""


def clean_env(extra: dict | None = None) -> dict:
    """The environment of a run: ours without rotflow's own settings (they would change limits)."""
    env = {k: v for k, v in os.environ.items() if not k.startswith("ROTFLOW_")}
    env.pop("PYTHONWARNINGS", None)
    env.update(extra or {})
    return env


class Running:
    """A CLI run in progress (see :func:`spawn`)."""

    def __init__(self, argv, cwd, *, mem, fsize, timeout, env, program):
        self.argv, self.cwd, self.timeout = list(argv), str(cwd), timeout
        self._out = tempfile.TemporaryFile()
        self._err = tempfile.TemporaryFile()
        cmd = [sys.executable, "-S", "-c", _STUB, self.cwd, str(mem), str(-1 if fsize is None else fsize),
               sys.executable, *program, *self.argv]
        self.start = time.monotonic()
        # posix_spawn: no copy of this (large) process's memory, and no preexec_fn in threads
        actions = [(os.POSIX_SPAWN_OPEN, 0, os.devnull, os.O_RDONLY, 0),
                   (os.POSIX_SPAWN_DUP2, self._out.fileno(), 1), (os.POSIX_SPAWN_DUP2, self._err.fileno(), 2)]
        self.pid = os.posix_spawn(sys.executable, cmd, clean_env(env), file_actions=actions, setsid=True)
        self.returncode = None
        self._result = None
        self._hwm = 0  # the kernel's high-water mark of the run's own memory, sampled while it lives
        threading.Thread(target=self._sampler, daemon=True).start()

    def _sampler(self) -> None:
        while self._result is None and os.path.exists(f"/proc/{self.pid}"):
            self._sample()
            time.sleep(0.01)

    def _sample(self) -> None:
        """Read VmHWM of the final program (not the stub: until its exec it shares this process's memory).

        Not ``wait4``'s ``ru_maxrss``: Linux carries the spawning process's high-water mark into the
        child across exec, so a child of this large test process would report the test's size.
        """
        try:
            with open(f"/proc/{self.pid}/cmdline", "rb") as fh:
                if b"\0-S\0-c\0" in fh.read():
                    return
            with open(f"/proc/{self.pid}/status") as fh:
                for line in fh:
                    if line.startswith("VmHWM:"):
                        self._hwm = max(self._hwm, int(line.split()[1]) * 1024)
                        return
        except (OSError, ValueError, IndexError):
            pass

    def poll(self) -> bool:
        """True once the run has ended (it is then reaped, its usage recorded)."""
        if self._result is not None:
            return True
        self._sample()
        pid, status, usage = os.wait4(self.pid, os.WNOHANG)
        if pid == 0:
            return False
        self._finish(status, usage, timed_out=False)
        return True

    def signal(self, sig) -> None:
        if self._result is None:
            os.kill(self.pid, sig)

    def kill_group(self) -> None:
        """SIGKILL every process of the run's session (the run and what it started), by group id."""
        try:
            os.killpg(self.pid, signal.SIGKILL)
        except (ProcessLookupError, PermissionError):
            pass

    def wait(self, timeout: float | None = None) -> Result:
        """Wait for the end (killing the whole group past ``timeout``) and return the result."""
        limit = self.start + (self.timeout if timeout is None else timeout)
        while not self.poll():
            if time.monotonic() > limit:
                self.kill_group()
                _, status, usage = os.wait4(self.pid, 0)
                self._finish(status, usage, timed_out=True)
                break
            time.sleep(0.02)
        return self._result

    def _finish(self, status, usage, timed_out):
        seconds = time.monotonic() - self.start
        self.returncode = os.waitstatus_to_exitcode(status)
        self.kill_group()  # strays (a batch's workers) must not outlive the run
        self._out.seek(0), self._err.seek(0)
        out = self._out.read().decode("utf-8", "backslashreplace")
        err = self._err.read().decode("utf-8", "backslashreplace")
        self._out.close(), self._err.close()
        peak = self._hwm or usage.ru_maxrss * 1024  # (ru_maxrss over-counts; only if never sampled)
        self._result = Result(self.argv, self.cwd, self.returncode, out, err, seconds, peak, timed_out)


def spawn(argv, cwd, *, mem=MEM_LIMIT, fsize=None, timeout=WALL_LIMIT, env=None, program=("-m", "rotflow")) -> Running:
    """Start ``python -m rotflow ARGV`` in ``cwd`` under the limits; returns at once."""
    return Running(argv, cwd, mem=mem, fsize=fsize, timeout=timeout, env=env, program=program)


def run_cli(argv, cwd, **kw) -> Result:
    """Run ``python -m rotflow ARGV`` in a fresh process under the limits and wait for it."""
    return spawn(argv, cwd, **kw).wait()


def session_processes(sid: int) -> list[tuple[int, str]]:
    """(pid, command line) of every process in session ``sid`` (a spawned run's pid)."""
    out = []
    for d in os.listdir("/proc"):
        if not d.isdigit():
            continue
        try:
            with open(f"/proc/{d}/stat") as fh:
                fields = fh.read().rsplit(")", 1)[1].split()
            if int(fields[3]) != sid:  # field 6 of stat: the session id
                continue
            with open(f"/proc/{d}/cmdline", "rb") as fh:
                cmd = fh.read().replace(b"\0", b" ").decode(errors="replace")
        except (OSError, IndexError, ValueError):
            continue
        out.append((int(d), cmd))
    return out


def open_paths(pid: int) -> list[str]:
    """Paths a process holds open (its /proc/PID/fd links)."""
    try:
        names = os.listdir(f"/proc/{pid}/fd")
    except OSError:
        return []
    paths = []
    for n in names:
        try:
            paths.append(os.readlink(f"/proc/{pid}/fd/{n}"))
        except OSError:
            pass
    return paths


# -- the zygote: a warm interpreter forking one child per case --------------------------------------

def _zygote_child(case: dict, out_fd: int, err_fd: int) -> None:  # pragma: no cover - runs in a fork
    import resource

    code = 1
    try:
        os.setpgid(0, 0)  # its own group: what it starts (ffmpeg) is ended with it
        os.dup2(os.open(os.devnull, os.O_RDONLY), 0)
        os.dup2(out_fd, 1)
        os.dup2(err_fd, 2)
        os.chdir(case["cwd"])
        os.environ.clear()
        os.environ.update(clean_env({"NUMBA_THREADING_LAYER": "workqueue", **(case.get("env") or {})}))
        if case.get("mem", MEM_LIMIT) > 0:
            resource.setrlimit(resource.RLIMIT_AS, (case.get("mem", MEM_LIMIT),) * 2)
        if case.get("fsize") is not None:
            resource.setrlimit(resource.RLIMIT_FSIZE, (case["fsize"],) * 2)
        resource.setrlimit(resource.RLIMIT_CORE, (0, 0))
        for dotted in case.get("forbid", ()):
            # a function that must not be reached (e.g. the batch's scheduler for a manifest that
            # must be refused before any work): reaching it is reported and the run ends
            mod, name = dotted.rsplit(".", 1)
            module = __import__(mod, fromlist=[name])

            def forbidden(*a, _what=dotted, **k):
                sys.stderr.write(f"[test harness] {_what} was called: work started\n")
                sys.stderr.flush()
                os._exit(99)

            setattr(module, name, forbidden)
        from rotflow.cli.main import main

        try:
            code = main(case["argv"])
        except SystemExit as exc:  # as `python -m rotflow` would end
            code = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)
            if not isinstance(exc.code, (int, type(None))):
                print(exc.code, file=sys.stderr)
        except BaseException:  # an exception out of main(): the interpreter would print it
            import traceback

            traceback.print_exc()
            code = 1
    finally:
        try:
            sys.stdout.flush()
            sys.stderr.flush()
        finally:
            os._exit(code if isinstance(code, int) else 1)


def _zygote_serve() -> None:  # pragma: no cover - runs in the zygote process
    import resource  # noqa: F401

    proto = os.fdopen(os.dup(1), "w")
    os.dup2(os.open(os.devnull, os.O_WRONLY), 1)  # library prints must not reach the protocol
    # Warm up: everything a case may need, imported once (a fork shares it).
    import numpy  # noqa: F401
    import rotflow.cli.main  # noqa: F401
    from rotflow import metrics  # noqa: F401
    from rotflow.cli import batch  # noqa: F401
    from rotflow.cli import pair as pipeline  # noqa: F401
    from rotflow.plot import figures as plots  # noqa: F401
    from rotflow.plot import viewer  # noqa: F401
    from rotflow.io import arrays, gifti, m3d, medial, meshfiles, series, srep_json, srep_legacy, vtk  # noqa: F401
    for mod in ("pyvista", "meshio", "nibabel", "trimesh", "scipy.optimize", "matplotlib.pyplot", "plotly.graph_objects",
                "rotflow.plot.medial", "rotflow.medial.boundary", "rotflow.interpolate"):
        try:
            __import__(mod)
        except ImportError:
            pass
    _warm_up()
    proto.write(json.dumps({"ready": os.getpid()}) + "\n")
    proto.flush()
    for line in sys.stdin:
        case = json.loads(line)
        out, err = tempfile.TemporaryFile(), tempfile.TemporaryFile()
        sys.stdout.flush(), sys.stderr.flush()
        start = time.monotonic()
        pid = os.fork()
        if pid == 0:
            _zygote_child(case, out.fileno(), err.fileno())
        timed_out = False
        limit = start + case.get("timeout", WALL_LIMIT)
        while True:
            got, status, usage = os.wait4(pid, os.WNOHANG)
            if got:
                break
            if time.monotonic() > limit:
                timed_out = True
                try:
                    os.killpg(pid, signal.SIGKILL)
                except ProcessLookupError:
                    os.kill(pid, signal.SIGKILL)
                _, status, usage = os.wait4(pid, 0)
                break
            time.sleep(0.005)
        seconds = time.monotonic() - start
        try:
            os.killpg(pid, signal.SIGKILL)  # anything the case started and left running
        except (ProcessLookupError, PermissionError):
            pass
        out.seek(0), err.seek(0)
        proto.write(json.dumps({"code": os.waitstatus_to_exitcode(status), "stdout": out.read().decode("utf-8", "backslashreplace"),
                                "stderr": err.read().decode("utf-8", "backslashreplace"), "seconds": seconds,
                                "peak_rss": usage.ru_maxrss * 1024, "timed_out": timed_out}) + "\n")
        proto.flush()
        out.close(), err.close()


def _warm_up() -> None:  # pragma: no cover - runs in the zygote process
    """Run each kind of work once so that lazy imports and JIT compilation are done before forking."""
    from contextlib import redirect_stderr, redirect_stdout

    from rotflow.cli.main import main

    a, b = BENT / "g01_bent00.vtk", BENT / "g01_bent05.vtk"
    with tempfile.TemporaryDirectory() as tmp, redirect_stdout(io.StringIO()), redirect_stderr(io.StringIO()):
        main(["compare", str(a), str(b), "--json"])
        main(["interpolate", str(a), str(b), "-o", os.path.join(tmp, "w.npz"), "--steps", "3", "-q"])
        main(["compare", str(SREP / "ellipsoid-5x5" / "header.xml"), str(SREP / "hippocampus-5x5" / "header.xml"), "--json"])


class Zygote:
    """One warm process (see the module notes); :meth:`run` is like :func:`run_cli`, ~50x cheaper."""

    def __init__(self):
        # numba's default threading layer here is GNU OpenMP, which aborts a forked child once its
        # pool has run ("fork() called from a process already using GNU OpenMP"); the zygote uses
        # numba's fork-safe "workqueue" layer (same kernels, same results; fresh runs keep the default).
        env = clean_env({"NUMBA_THREADING_LAYER": "workqueue"})
        self.proc = subprocess.Popen([sys.executable, str(Path(__file__).resolve()), "--zygote"], stdin=subprocess.PIPE,
                                     stdout=subprocess.PIPE, text=True, bufsize=1, env=env, start_new_session=True,
                                     errors="surrogateescape")
        self.lock = threading.Lock()
        ready = self.proc.stdout.readline()
        if not ready:
            raise RuntimeError("the test zygote did not start")

    def run(self, argv, cwd, *, mem=MEM_LIMIT, fsize=None, timeout=WALL_LIMIT, env=None, forbid=()) -> Result:
        case = {"argv": [str(a) for a in argv], "cwd": str(cwd), "mem": mem, "fsize": fsize, "timeout": timeout,
                "env": env or {}, "forbid": list(forbid)}
        with self.lock:
            self.proc.stdin.write(json.dumps(case) + "\n")
            self.proc.stdin.flush()
            reply = self.proc.stdout.readline()
        if not reply:
            raise RuntimeError("the test zygote died")
        r = json.loads(reply)
        return Result(case["argv"], case["cwd"], r["code"], r["stdout"], r["stderr"], r["seconds"], r["peak_rss"], r["timed_out"])

    def close(self):
        if self.proc.poll() is None:
            self.proc.stdin.close()
            try:
                self.proc.wait(10)
            except subprocess.TimeoutExpired:
                os.killpg(self.proc.pid, signal.SIGKILL)
                self.proc.wait()
        self.proc.stdout.close()


class ZygotePool:
    """A few zygotes shared by threads: :meth:`run` takes a free one (one case at a time each)."""

    def __init__(self, n: int = 2):
        with ThreadPoolExecutor(n) as ex:  # they start (import everything) in parallel
            self.all = list(ex.map(lambda _: Zygote(), range(n)))
        self.free = queue.Queue()
        for z in self.all:
            self.free.put(z)

    def run(self, argv, cwd, **kw) -> Result:
        z = self.free.get()
        try:
            return z.run(argv, cwd, **kw)
        finally:
            self.free.put(z)

    def close(self):
        for z in self.all:
            z.close()


# -- what a run left behind -------------------------------------------------------------------------

def _entry(p: Path):
    st = os.lstat(p)
    if stat.S_ISLNK(st.st_mode):
        return ("link", os.readlink(p))
    if stat.S_ISDIR(st.st_mode):
        return ("dir", stat.S_IMODE(st.st_mode))
    if stat.S_ISREG(st.st_mode):
        h = hashlib.sha256()
        with open(p, "rb") as fh:
            for chunk in iter(lambda: fh.read(1 << 20), b""):
                h.update(chunk)
        return ("file", st.st_size, h.hexdigest(), stat.S_IMODE(st.st_mode))
    return ("special", stat.S_IFMT(st.st_mode))  # FIFOs, sockets, devices: never opened


def snapshot(root) -> dict:
    """Every entry under ``root`` (root included, links not followed) -> its kind and checksum."""
    root = Path(root)
    out = {".": _entry(root)} if os.path.lexists(root) else {}
    if out and out["."][0] == "dir":
        for dirpath, dirs, files in os.walk(root, followlinks=False):
            for name in dirs + files:
                p = Path(dirpath) / name
                out[str(p.relative_to(root))] = _entry(p)
    return out


class Tree:
    """A folder's checksums before a run, to prove afterwards that it is unchanged."""

    def __init__(self, root):
        self.root = Path(root)
        self.before = snapshot(self.root)

    def changes(self) -> list[str]:
        after = snapshot(self.root)
        out = [f"removed {k}" for k in sorted(set(self.before) - set(after))]
        out += [f"added {k}" for k in sorted(set(after) - set(self.before))]
        out += [f"changed {k}" for k in sorted(k for k in set(after) & set(self.before) if after[k] != self.before[k])]
        return out

    def assert_unchanged(self, what: str = ""):
        changes = self.changes()
        assert not changes, f"{what or self.root} was modified: {changes[:10]}"


def make_decoy(folder, n: int = 3, seed: int = 0) -> Tree:
    """A folder of the user's own files (random bytes and a nested one), checksummed."""
    import random

    rnd = random.Random(seed)
    folder = Path(folder)
    (folder / "nested").mkdir(parents=True, exist_ok=True)
    for k in range(n):
        (folder / f"precious-{k}.dat").write_bytes(bytes(rnd.randrange(256) for _ in range(200 + 37 * k)))
    (folder / "nested" / "notes.txt").write_text("the user's notes\n")
    return Tree(folder)


def leftovers(root) -> list[str]:
    """Temporaries and locks under ``root`` (links not followed): a run must leave none."""
    found = []
    for dirpath, dirs, files in os.walk(root, followlinks=False):
        for name in dirs + files:
            if ".partial-" in name or name.endswith(".rotflow-lock"):
                found.append(os.path.relpath(os.path.join(dirpath, name), root))
    return sorted(found)


def wait_for(predicate, timeout: float, step: float = 0.02) -> bool:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if predicate():
            return True
        time.sleep(step)
    return False


# -- the promises of one run ------------------------------------------------------------------------

def named(path) -> re.Pattern:
    """The user's output ``path`` as a whole token of an error line; for ``OUT.pvd`` its folder
    ``OUT`` also counts (the series is the pair OUT.pvd + OUT/), a temporary never does."""
    p = str(path)
    alts = [re.escape(p)] + ([re.escape(p[:-4])] if p.lower().endswith(".pvd") else [])
    return re.compile(r"(^|[\s'\"(/])(" + "|".join(alts) + r")($|[\s'\":),])")


def _common(r: Result, max_seconds: float, max_rss: int):
    assert not r.timed_out, f"hung (killed after {r.seconds:.0f} s){r.describe()}"
    assert r.code is not None and r.code >= 0, f"ended by signal {-r.code}{r.describe()}"
    assert "Traceback" not in r.stderr, f"traceback on stderr{r.describe()}"
    # rotflow's own error line may quote a library; any other line must not be a library's
    others = "\n".join(line for line in r.stderr.splitlines() if not line.startswith(ERROR_PREFIX))
    assert not NOISE.search(others), f"a warning or log line on stderr{r.describe()}"
    assert r.seconds <= max_seconds, f"took {r.seconds:.1f} s (bound {max_seconds} s){r.describe()}"
    assert r.peak_rss <= max_rss, f"peak RSS {r.peak_rss / 2**20:.0f} MB (bound {max_rss / 2**20:.0f} MB){r.describe()}"


def assert_refused(r: Result, *, tree=None, trees=(), mentions=(), absent=(), max_seconds=REFUSE_SECONDS, max_rss=RSS_LIMIT):
    """Promise 5 for a refused run: exit 2, one line ``rotflow: error: ...`` (naming what it should,
    never a temporary), nothing on stdout, no traceback; no temporaries or locks left under
    ``tree``; every Tree in ``trees`` unchanged; within the time and memory bounds."""
    _common(r, max_seconds, max_rss)
    assert r.code == 2, f"expected exit 2 (refused), got {r.code}{r.describe()}"
    lines = r.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith(ERROR_PREFIX), f"expected one line '{ERROR_PREFIX} ...'{r.describe()}"
    assert ".partial-" not in r.stderr, f"the error names a temporary, not the user's path{r.describe()}"
    assert r.stdout == "", f"stdout not empty on error{r.describe()}"
    for m in mentions:
        assert (m.lower() in lines[0].lower()) if isinstance(m, str) else m.search(lines[0]), \
            f"the error line does not mention {m!r}{r.describe()}"
    for m in absent:
        assert m.lower() not in lines[0].lower(), f"the error line mentions {m!r}{r.describe()}"
    if tree is not None:
        left = leftovers(tree)
        assert not left, f"left temporaries or locks: {left}{r.describe()}"
    for t in trees:
        t.assert_unchanged()


def assert_ok(r: Result, *, tree=None, trees=(), max_seconds=WALL_LIMIT, max_rss=RSS_LIMIT, json_out=False):
    """A run that must succeed: exit 0, nothing on stderr (no warnings, no log lines), no
    temporaries left; with ``json_out`` stdout must be strict JSON (no NaN/Infinity)."""
    _common(r, max_seconds, max_rss)
    assert r.code == 0 and r.stderr == "", f"expected success with a silent stderr{r.describe()}"
    if json_out:
        strict_json(r.stdout, r)
    if tree is not None:
        left = leftovers(tree)
        assert not left, f"left temporaries or locks: {left}{r.describe()}"
    for t in trees:
        t.assert_unchanged()


def assert_clean(r: Result, **kw) -> str:
    """Either outcome is allowed, if it is clean: returns "accepted" or "refused"."""
    if r.code == 0:
        assert_ok(r, **{k: v for k, v in kw.items() if k not in ("mentions", "absent")})
        return "accepted"
    assert_refused(r, **kw)
    return "refused"


def _no_constant(name):
    raise ValueError(f"non-standard JSON constant {name}")


def strict_json(text: str, r: Result | None = None):
    """``text`` parsed as standard JSON (NaN and Infinity are not JSON)."""
    try:
        return json.loads(text, parse_constant=_no_constant)
    except ValueError as exc:
        raise AssertionError(f"stdout is not valid JSON ({exc}){r.describe() if r else ''}") from None


# -- sample files in every format, made from the bent meshes ---------------------------------------

def bent(k: int):
    """Points (492, 3) and triangles (980, 3) of tests/data/bent/g01_bent0K.vtk (read by pyvista)."""
    import numpy as np
    import pyvista as pv

    m = pv.read(BENT / f"g01_bent0{k}.vtk")
    return np.asarray(m.points, dtype=np.float64), m.faces.reshape(-1, 4)[:, 1:].astype(np.int64)


def curve(k: int, n: int = 64):
    """A closed 2D curve: an ellipse bent by k (k = 0, 1 give a corresponding pair)."""
    import numpy as np

    t = np.linspace(0, 2 * np.pi, n, endpoint=False)
    x, y = 3 * np.cos(t), 1.2 * np.sin(t)
    return np.c_[x, y + 0.15 * k * x**2]


def write_stl_binary(path, pts, faces):
    import numpy as np

    tri = pts[faces].astype("<f4")
    rec = np.zeros(len(faces), dtype=[("n", "<f4", 3), ("v", "<f4", (3, 3)), ("a", "<u2")])
    rec["v"] = tri
    with open(path, "wb") as fh:
        fh.write(b"rotflow test".ljust(80, b" "))
        fh.write(np.uint32(len(faces)).tobytes())
        fh.write(rec.tobytes())


def write_vtk_ascii(path, pts, faces=None, *, dtype="double", lines=None):
    """A legacy VTK POLYDATA written by hand (so coordinates and counts are exactly as given)."""
    with open(path, "w") as fh:
        fh.write(f"# vtk DataFile Version 3.0\nrotflow test\nASCII\nDATASET POLYDATA\nPOINTS {len(pts)} {dtype}\n")
        for p in pts:
            fh.write(" ".join(repr(float(c)) for c in p) + "\n")
        if faces is not None:
            fh.write(f"POLYGONS {len(faces)} {4 * len(faces)}\n")
            for f in faces:
                fh.write("3 " + " ".join(str(x) for x in f) + "\n")
        if lines is not None:
            fh.write(f"LINES 1 {len(lines) + 1}\n{len(lines)} " + " ".join(str(x) for x in lines) + "\n")


def write_gifti(path, pts, faces, *, points_dtype="float32", faces_dtype="int32"):
    import gzip

    import nibabel as nib
    import numpy as np

    img = nib.gifti.GiftiImage(darrays=[
        nib.gifti.GiftiDataArray(np.asarray(pts, dtype=points_dtype), intent="NIFTI_INTENT_POINTSET"),
        nib.gifti.GiftiDataArray(np.asarray(faces, dtype=faces_dtype), intent="NIFTI_INTENT_TRIANGLE")])
    data = img.to_xml()
    if str(path).endswith(".gz"):
        with gzip.open(path, "wb") as fh:
            fh.write(data)
    else:
        Path(path).write_bytes(data)


def make_samples(folder) -> dict:
    """A corresponding pair (A, B) in every input format rotflow reads, written by third-party
    writers (pyvista, meshio, nibabel, numpy) or by hand, never by rotflow itself.

    Returns ``{name: (A, B)}``; names: vtk, vtk-binary, vtp, vtp-ascii, ply, ply-binary, obj, off,
    stl, stl-ascii, gii, gii.gz, csv, txt, npy, npz, srep-xml, srep-json, m3d.
    """
    import shutil

    import meshio
    import numpy as np
    import pyvista as pv

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    (p0, f0), (p1, _) = bent(0), bent(5)
    f32 = f0.astype(np.int32)  # meshio's writers store 32-bit indices (and say so on stderr for int64)
    out = {}

    def pair(name, write, ext):
        a, b = folder / f"{name}-a{ext}", folder / f"{name}-b{ext}"
        write(a, p0), write(b, p1)
        out[name] = (a, b)

    pair("vtk", lambda p, x: shutil.copy(BENT / ("g01_bent00.vtk" if x is p0 else "g01_bent05.vtk"), p), ".vtk")

    def pv_save(p, x, binary=True):
        pv.PolyData(x, np.c_[np.full(len(f0), 3), f0].ravel()).save(p, binary=binary)

    pair("vtk-binary", pv_save, ".vtk")
    pair("vtp", pv_save, ".vtp")
    pair("vtp-ascii", lambda p, x: pv_save(p, x, binary=False), ".vtp")
    pair("ply", lambda p, x: meshio.write(p, meshio.Mesh(x, [("triangle", f32)]), binary=False), ".ply")
    pair("ply-binary", lambda p, x: meshio.write(p, meshio.Mesh(x, [("triangle", f32)]), binary=True), ".ply")
    pair("obj", lambda p, x: meshio.write(p, meshio.Mesh(x, [("triangle", f32)])), ".obj")
    pair("off", lambda p, x: meshio.write(p, meshio.Mesh(x, [("triangle", f32)])), ".off")
    pair("stl", lambda p, x: write_stl_binary(p, x, f0), ".stl")
    pair("stl-ascii", lambda p, x: meshio.write(p, meshio.Mesh(x, [("triangle", f32)]), binary=False), ".stl")
    pair("gii", lambda p, x: write_gifti(p, x, f0), ".gii")
    pair("gii.gz", lambda p, x: write_gifti(p, x, f0), ".gii.gz")
    c0, c1 = curve(0), curve(1)
    for name, ext in (("csv", ".csv"), ("npy", ".npy")):
        a, b = folder / f"{name}-a{ext}", folder / f"{name}-b{ext}"
        for path, c in ((a, c0), (b, c1)):
            np.savetxt(path, c, delimiter=",", header="x,y", comments="") if ext == ".csv" else np.save(path, c)
        out[name] = (a, b)
    a, b = folder / "txt-a.txt", folder / "txt-b.txt"
    np.savetxt(a, p0[::4]), np.savetxt(b, p1[::4])  # a 3D point set, whitespace separated
    out["txt"] = (a, b)
    a, b = folder / "npz-a.npz", folder / "npz-b.npz"
    np.savez(a, points=p0, faces=f0), np.savez(b, points=p1, faces=f0)
    out["npz"] = (a, b)
    for name, src in (("srep-a", "ellipsoid-5x5"), ("srep-b", "hippocampus-5x5")):
        d = folder / name
        d.mkdir(exist_ok=True)
        for f in ("up.vtp", "down.vtp", "crest.vtp"):
            shutil.copy(SREP / src / f, d / f)
        (d / "header.xml").write_text(srep_header(5, 5))
    out["srep-xml"] = (folder / "srep-a" / "header.xml", folder / "srep-b" / "header.xml")
    a, b = folder / "json-a.srep.json", folder / "json-b.srep.json"
    shutil.copy(SREP / "reordered_srep.srep.json", a), shutil.copy(SREP / "reordered_srep.srep.json", b)
    out["srep-json"] = (a, b)
    a, b = folder / "m3d-a.m3d", folder / "m3d-b.m3d"
    shutil.copy(SREP / "ellipsoid-refined" / "ellipsoid.m3d", a), shutil.copy(SREP / "ellipsoid-refined" / "ellipsoid.m3d", b)
    out["m3d"] = (a, b)
    return out


def srep_header(rows, cols, up="up.vtp", down="down.vtp", crest="crest.vtp", shift=None) -> str:
    """A legacy s-rep header.xml naming the given spoke files (written as given, XML-escaped)."""
    e = lambda s: html.escape(str(s), quote=False)  # noqa: E731
    extra = f"  <crestShift>{e(shift)}</crestShift>\n" if shift is not None else ""
    return (f"<?xml version=\"1.0\" ?>\n<s-rep>\n  <nRows>{e(rows)}</nRows>\n  <nCols>{e(cols)}</nCols>\n  <meshType>Quad</meshType>\n"
            f"  <color>\n    <red>0</red>\n    <green>0.5</green>\n    <blue>0</blue>\n  </color>\n  <isMean>False</isMean>\n"
            f"  <meanStatPath/>\n  <upSpoke>{e(up)}</upSpoke>\n  <downSpoke>{e(down)}</downSpoke>\n  <crestSpoke>{e(crest)}</crestSpoke>\n"
            f"{extra}</s-rep>\n")


def sha256(path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


if __name__ == "__main__" and sys.argv[1:] == ["--zygote"]:
    _zygote_serve()
