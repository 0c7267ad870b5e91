"""Outputs that are complete or absent, and replaced only when rotflow wrote them.

Every output is written under a temporary name beside it (``.NAME.partial-PID...``) while the run
holds an exclusive lock on ``.NAME.rotflow-lock`` (``flock``: released by the kernel when the process
dies, so a killed run never blocks the next one), then renamed into place. The promises, each
tested in ``tests/test_safety.py`` and stated in ``docs/safety.md``:

* An input is never written to, nor a folder that holds one, nor ``.``, ``..``, the working folder
  or any folder that holds it, a symbolic link, a device or other special file: with or without
  ``force``.
* An existing output is replaced only with ``force``, and then only if it is a regular file of the
  output's kind (a file output) or a folder that rotflow marked as its own when it made it (a file
  ``.rotflow-output.json`` listing every file it wrote, with its size) and that holds nothing else.
* A COMPANION (a file the user did not name, written beside the output they named: ``OUT.html``,
  ``OUT-slices.png``) is replaced, even with ``force``, only when it is rotflow's
  own by the same rule: a folder with rotflow's marker, or a file that carries rotflow's mark
  (:func:`owned_file`). A user's ``notes.html`` survives ``-o notes.nii.gz --force``.
* Only the writer's own refusals and failures (an :class:`OutputError`, a file-system error, a
  format that cannot hold the data) are reported as errors of the output; any other exception
  raised inside the body is not the output's fault and propagates as it is (bad input in its own
  words, or an internal error that the command line asks to report).
* A folder replaced with ``force`` takes rotflow's own ParaView index of its old files with it
  (:func:`index_of`); an index beside it that rotflow did not write is never replaced nor removed.
* Two runs writing one output: the second fails at once, naming the output.
* If the body fails or the process is interrupted, the temporaries are removed; temporaries left by
  a killed process are recognised by their name and removed by the next run for the same output.
* Errors name the user's output, never the temporary, and a full disk is one line
  ("no space left on device").
"""

from __future__ import annotations

import errno
import fcntl
import hashlib
import json
import os
import shutil
from contextlib import ExitStack, contextmanager
from pathlib import Path

from .._process import raise_pending_signal, signals_held
from ..limits import INDEX_MAX_BYTES as _INDEX_MAX

__all__ = ["OutputError", "check_output", "atomic_paths", "clean_stale", "MARKER", "owned_folder", "owned_file",
           "index_of"]

MARKER = ".rotflow-output.json"
_LOCK = ".{}.rotflow-lock"
_PARTIAL = ".{}.partial-"
_SPACE = (errno.ENOSPC, errno.EFBIG, errno.EDQUOT)
#: ParaView's index files beside a folder ``OUT`` (suffix of ``OUTsuffix``, suffix of the files it lists).
_INDEXES = ((".pvd", ".vtp"), (".vtk.series", ".vtk"), (".vtp.series", ".vtp"))
_MARK_BYTES = 1 << 16  # where owned_file looks for rotflow's mark: the head (and, for a page, the tail) of a file
#: The text rotflow's slice viewer page ends its script with (:mod:`rotflow.plot.slices`): its mark.
PAGE_MARK = b"window.rotflowSlices"


class OutputError(ValueError):
    """An output that must not be written (it exists, is an input, is not rotflow's, is busy).

    A :class:`ValueError` whose message starts with the user's output path (never a temporary) and
    says, in one line, why it is refused or what failed while writing it. Raised by
    :func:`check_output` and :func:`atomic_paths`, and so by every rotflow writer.

    Examples
    --------
    >>> import tempfile
    >>> from pathlib import Path
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     out = Path(tmp, "curve.csv")
    ...     _ = out.write_text("x,y\\n0,0\\n")
    ...     try:
    ...         check_output(out)
    ...     except OutputError as exc:
    ...         print(str(exc).replace(str(out), "curve.csv"))
    curve.csv: exists already; pass --force to replace it
    """


def _lexists(p: Path) -> bool:
    return os.path.lexists(p)


def _holds(folder: Path, other: Path) -> bool:
    """Whether ``other`` is ``folder`` or inside it (both resolved, so links count)."""
    try:
        return Path(os.path.realpath(other)).is_relative_to(Path(os.path.realpath(folder)))
    except (OSError, ValueError):
        return False


def _listing(folder: Path) -> dict:
    """Every entry under ``folder`` (relative name -> size; -2 a folder, -1 a link or special), the marker excluded."""
    out = {}
    for root, dirs, files in os.walk(folder, followlinks=False):
        for name in files + dirs:  # folders too: an empty folder the user added is not ours
            full = os.path.join(root, name)
            rel = os.path.relpath(full, folder)
            if rel == MARKER:
                continue
            st = os.lstat(full)
            out[rel] = st.st_size if os.path.isfile(full) and not os.path.islink(full) else (-2 if os.path.isdir(full) else -1)
    return out


def owned_folder(folder: Path) -> str | None:
    """None if ``folder`` is a complete rotflow output holding only what rotflow wrote, else why not.

    A folder is rotflow's when it holds a marker file ``.rotflow-output.json`` (:data:`MARKER`) in the
    state "complete" that lists every file, with its size, and the folder holds exactly those: no file
    or folder added, none changed in size. Only such a folder may be replaced, even with ``force``.

    Parameters
    ----------
    folder : Path
        An existing folder.

    Returns
    -------
    str or None
        None if rotflow may replace the folder; otherwise the reason, a phrase to follow the
        folder's name in a message (as :func:`check_output` uses it).

    Examples
    --------
    >>> import tempfile
    >>> from pathlib import Path
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     out = Path(tmp, "frames")
    ...     with atomic_paths(out) as (work,):
    ...         _ = (work / "shape_000.csv").write_text("x,y\\n0,0\\n")
    ...     print(owned_folder(out))
    ...     _ = (out / "notes.txt").write_text("mine")
    ...     print(owned_folder(out))
    ...     print(owned_folder(Path(tmp)))
    None
    holds files that rotflow did not write (for example 'notes.txt')
    is a folder that rotflow did not write (no complete .rotflow-output.json in it)
    """
    marker = folder / MARKER
    try:
        info = json.loads(marker.read_text())
        files = info["files"] if info.get("state") == "complete" else None
    except (OSError, ValueError, KeyError, TypeError):
        files = None
    if not isinstance(files, dict):
        return "is a folder that rotflow did not write (no complete .rotflow-output.json in it)"
    try:
        now = _listing(folder)
    except OSError as exc:
        return f"cannot be listed ({exc.strerror})"
    extra = sorted(set(now) - set(files))
    if extra:
        return f"holds files that rotflow did not write (for example {extra[0]!r})"
    changed = sorted(k for k in now if now[k] != files[k])
    if changed:
        return f"holds a file that changed since rotflow wrote it ({changed[0]!r})"
    return None


def owned_file(path) -> str | None:
    """None if the regular file ``path`` carries rotflow's mark (rotflow wrote it), else why not.

    The mark depends on the format: a PNG whose ``Software`` text is rotflow's (the pictures rotflow
    draws, :func:`rotflow.plot.drawing.save_figure`); an HTML page that is rotflow's slice viewer (its
    script ends with :data:`PAGE_MARK`); any other file whose first 64 kB name rotflow as the
    writer (``rotflow`` in a VTK header, a PLY or OBJ comment, GIfTI or NIfTI metadata). A file
    without it may be the user's, so a companion output (:func:`check_output`'s ``companion``) of
    that name is refused even with ``force``.

    Parameters
    ----------
    path : str or Path
        An existing file.

    Returns
    -------
    str or None
        None if rotflow may replace the file; otherwise the reason, a phrase to follow its name.

    Examples
    --------
    >>> import tempfile
    >>> from pathlib import Path
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     notes = Path(tmp, "notes.html")
    ...     _ = notes.write_text("<html><body>my notes</body></html>")
    ...     print(owned_file(notes))
    ...     _ = notes.write_text("<!DOCTYPE html><html><script>window.rotflowSlices = {};</script></html>")
    ...     print(owned_file(notes))
    is not a file that rotflow wrote (no mark of rotflow's in it)
    None
    """
    p = Path(path)
    why = "is not a file that rotflow wrote (no mark of rotflow's in it)"
    try:
        if p.is_symlink() or not p.is_file():
            return "is not a regular file"
        size = p.stat().st_size
        with open(p, "rb") as f:
            head = f.read(_MARK_BYTES)
            if size > _MARK_BYTES:
                f.seek(max(_MARK_BYTES, size - _MARK_BYTES))
                tail = f.read(_MARK_BYTES)
            else:
                tail = head
    except OSError as exc:
        return f"cannot be read ({exc.strerror})"
    if head.startswith(b"\x89PNG\r\n\x1a\n"):
        try:
            from PIL import Image  # Pillow, matplotlib's own dependency: it reads the PNG's text chunks

            with Image.open(p) as im:
                software = str(getattr(im, "text", {}).get("Software", ""))
        except Exception:  # not readable as a PNG: not ours
            return why
        return None if software.startswith("rotflow") else why
    if p.suffix.lower() in (".html", ".htm"):
        return None if PAGE_MARK in tail else why
    return None if b"rotflow" in head else why


def check_output(path, *, force: bool = False, inputs=(), folder: bool | None = None,
                 companion: bool = False) -> Path:
    """Raise OutputError unless ``path`` may be written (see the module notes); return it as a Path.

    Checks only; nothing is written or locked (:func:`atomic_paths` checks again under its lock).

    Parameters
    ----------
    path : str or Path
        The output, a file or a folder.
    force : bool
        Allow replacing an existing output: a regular file (for a file output), or a folder that
        rotflow wrote and nobody changed since (:func:`owned_folder`). Inputs, the working folder
        and the folders that hold it, links and special files are refused even so.
    inputs : iterable of str or Path
        The run's input files: the output may be none of them, nor a folder that holds one.
    folder : bool, optional
        Whether the output is a folder. Default: a path without a suffix is one.
    companion : bool
        The output is a companion the user did not name (``OUT.html`` beside ``-o OUT.nii.gz``):
        an existing file is replaced, with ``force``, only if rotflow wrote it (:func:`owned_file`).

    Returns
    -------
    Path
        ``path``, as a Path.

    Raises
    ------
    OutputError
        When the name is empty; the output is the working folder (or ``.``, ``..``, a folder that
        holds the working folder), an input or a folder holding one, a symbolic link, a device or
        other special file; a folder where a file is wanted or the reverse; a folder rotflow does not
        own; or it exists and ``force`` is not given. The message names the output and, where there
        is one, the way out (``--force``, another name).

    Examples
    --------
    >>> import tempfile
    >>> from pathlib import Path
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     out = Path(tmp, "mesh.vtk")
    ...     print(check_output(out) == out)  # free: may be written
    ...     _ = out.write_bytes(b"old")
    ...     print(check_output(out, force=True) == out)  # exists: only with force
    ...     for kwargs in ({}, {"force": True, "inputs": [out]}):
    ...         try:
    ...             check_output(out, **kwargs)
    ...         except OutputError as exc:
    ...             print(str(exc).replace(str(out), "mesh.vtk"))
    True
    True
    mesh.vtk: exists already; pass --force to replace it
    mesh.vtk: refusing to write over an input file
    """
    if str(path) == "":
        raise OutputError("the output name is empty")
    p = Path(path)
    folder = (p.suffix == "") if folder is None else folder
    try:
        cwd = Path.cwd()
    except FileNotFoundError:
        raise OutputError(f"{p}: the working folder no longer exists; run rotflow from an existing folder") from None
    if p.name in ("", ".", "..") or _holds(p, cwd):
        raise OutputError(f"{p}: refusing to write over the working folder or a folder that holds it; name a new output")
    for src in inputs:
        s = Path(src)
        if str(src) and (_holds(p, s) or (_lexists(s) and _lexists(p) and os.path.samefile(p, s))):
            what = "an input file" if os.path.realpath(p) == os.path.realpath(s) else f"a folder that holds an input ({s})"
            raise OutputError(f"{p}: refusing to write over {what}")
    if os.path.islink(p):
        raise OutputError(f"{p}: is a symbolic link; rotflow does not replace links (name the output itself)")
    if not _lexists(p):
        return p
    if p.is_dir():
        if not folder:
            raise OutputError(f"{p}: is a folder; this output is a file")
        why = owned_folder(p)
        if why is not None:
            raise OutputError(f"{p}: {why}; rotflow replaces only its own outputs, even with --force")
    elif p.is_file():
        if folder:
            raise OutputError(f"{p}: is a file; this output is a folder")
        why = owned_file(p) if companion else None
        if why is not None:
            raise OutputError(f"{p}: {why}; rotflow replaces only its own outputs, even with --force (move it, "
                              "or name another output)")
    else:
        raise OutputError(f"{p}: is a device or other special file; rotflow writes only regular files and folders")
    if not force:
        raise OutputError(f"{p}: exists already; pass --force to replace it")
    return p


def _indexed_names(index: Path):
    """The names a ParaView index lists (a ``.pvd``'s DataSet files, a ``.series``'s names), or None."""
    import xml.etree.ElementTree as ET

    try:
        if index.is_symlink() or not index.is_file() or index.stat().st_size > _INDEX_MAX:
            return None
        data = index.read_bytes()
        if index.name.endswith(".pvd"):
            root = ET.fromstring(data)
            if root.tag != "VTKFile" or root.get("type") != "Collection":
                return None
            return [d.get("file") for d in root.iter("DataSet")]
        doc = json.loads(data)
        if not isinstance(doc, dict) or "file-series-version" not in doc or not isinstance(doc.get("files"), list):
            return None
        return [f.get("name") if isinstance(f, dict) else None for f in doc["files"]]
    except (OSError, ValueError, SyntaxError):  # ET.ParseError is a SyntaxError
        return None


def index_of(index, folder) -> bool:
    """Whether ``index`` is rotflow's ParaView index of the rotflow folder ``folder``.

    That is: ``folder`` is a complete rotflow output (:func:`owned_folder`), and ``index`` (a
    ``.pvd`` collection, a ``.vtk.series`` or ``.vtp.series`` file) lists, as ``FOLDER/NAME``,
    exactly the folder's files of its kind (``.vtp`` for ``.pvd`` and ``.vtp.series``, ``.vtk``
    for ``.vtk.series``), each once. Such an index is replaced with the folder under ``force``, or
    removed when the folder is replaced by an output that has another index (or none), so that no
    index is left listing files that are gone; any other file is the user's and is kept.

    Parameters
    ----------
    index : str or Path
        The index file, normally ``folder`` with ``.pvd``, ``.vtk.series`` or ``.vtp.series`` appended.
    folder : str or Path
        The folder it would index.

    Returns
    -------
    bool

    Examples
    --------
    >>> import tempfile
    >>> from pathlib import Path
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     out = Path(tmp, "frames")
    ...     with atomic_paths(out) as (work,):
    ...         _ = (work / "a_000.vtk").write_text("# vtk DataFile Version 4.2")
    ...     series = Path(tmp, "frames.vtk.series")
    ...     _ = series.write_text('{"file-series-version": "1.0", "files": [{"name": "frames/a_000.vtk", "time": 0}]}')
    ...     print(index_of(series, out))
    ...     _ = series.write_text("my notes")
    ...     print(index_of(series, out))
    True
    False
    """
    index, folder = Path(index), Path(folder)
    kind = next((data for suffix, data in _INDEXES if index.name.endswith(suffix)), None)
    if kind is None or folder.is_symlink() or not folder.is_dir() or owned_folder(folder) is not None:
        return False
    names = _indexed_names(index)
    if not names or not all(isinstance(n, str) for n in names):
        return False
    try:
        files = {f"{folder.name}/{n}" for n in os.listdir(folder) if n.endswith(kind)}
    except OSError:
        return False
    return len(names) == len(set(names)) and set(names) == files


def _stale_indexes(finals, kinds) -> list:
    """rotflow's indexes of folders about to be replaced that this write does not replace itself."""
    written = {os.path.abspath(f) for f in finals}
    stale = []
    for f, k in zip(finals, kinds):
        if k and f.is_dir() and not f.is_symlink():
            for suffix, _ in _INDEXES:
                index = f.with_name(f.name + suffix)
                if os.path.abspath(index) not in written and index_of(index, f):
                    stale.append(index)
    return stale


def _tag(final: Path) -> str:
    """The output's name in its lock and temporaries; a digest for names too long to extend."""
    name = final.name
    if len(name.encode(errors="surrogateescape")) <= 200:
        return name
    return "long-" + hashlib.sha1(name.encode(errors="surrogateescape")).hexdigest()[:24]


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


@contextmanager
def _claim(final: Path):
    """Hold the exclusive lock of ``final`` (fails at once if another process holds it)."""
    lock = final.parent / _LOCK.format(_tag(final))
    while True:
        try:
            fd = os.open(lock, os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW, 0o644)
        except OSError as exc:
            raise OutputError(f"{final}: cannot be claimed ({exc.strerror})") from exc
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            try:
                holder = os.pread(fd, 32, 0).decode(errors="replace").strip()
            except OSError:
                holder = ""
            os.close(fd)
            raise OutputError(f"{final}: another rotflow run is writing it{f' (pid {holder})' if holder else ''}; "
                              "wait for it or choose another output") from None
        # the file may have been unlinked by its previous holder between our open and our lock
        try:
            same = os.fstat(fd).st_ino == os.stat(lock, follow_symlinks=False).st_ino
        except FileNotFoundError:
            same = False
        if same:
            break
        os.close(fd)
    os.ftruncate(fd, 0)
    os.pwrite(fd, str(os.getpid()).encode(), 0)
    try:
        _remove_stale(final)
        yield
    finally:
        try:
            os.unlink(lock)
        except OSError:
            pass
        os.close(fd)


def _remove_stale(final: Path) -> None:
    """Remove temporaries of ``final`` left by a killed run (we hold the lock, so none is live)."""
    prefix = _PARTIAL.format(_tag(final))
    try:
        names = os.listdir(final.parent)
    except OSError:
        return
    for name in names:
        if not name.startswith(prefix):
            continue
        t = final.parent / name
        if t.is_dir() and not t.is_symlink():
            if (t / MARKER).is_file():  # ours: made by atomic_paths with its marker first
                shutil.rmtree(t, ignore_errors=True)
        else:
            try:
                t.unlink()
            except OSError:
                pass


def _temp_name(final: Path, folder: bool) -> Path:
    name = final.name
    suffix = "" if folder else (".gii.gz" if name.lower().endswith(".gii.gz") else final.suffix)
    return final.with_name(f"{_PARTIAL.format(_tag(final))}{os.getpid()}{suffix}")


def _remove(p: Path) -> None:
    if p.is_dir() and not p.is_symlink():
        shutil.rmtree(p, ignore_errors=True)
    elif _lexists(p):
        try:
            p.unlink()
        except OSError:
            pass


def _mark(folder: Path, state: str) -> None:
    info = {"rotflow": "output", "state": state, "pid": os.getpid()}
    if state == "complete":
        info["files"] = _listing(folder)
    (folder / MARKER).write_text(json.dumps(info, indent=1, sort_keys=True))


def _output_fault(exc: BaseException) -> bool:
    """Whether an exception from a writer's body is the output's failure (else it propagates as it is)."""
    from .shape import ShapeFileError

    return isinstance(exc, (OSError, OutputError, ShapeFileError))


def _user_error(exc: BaseException, temps, finals) -> ValueError:
    """The failure as one line naming the user's output (never the temporary)."""
    final = finals[0]
    text = str(exc)
    for t, f in zip(temps, finals):
        if str(t) in text:
            final = f
            text = text.replace(str(t), str(f))
    if isinstance(exc, OSError) and exc.errno in _SPACE:
        return OutputError(f"{final}: no space left on device (or over the file-size limit); nothing was written")
    if isinstance(exc, OSError):
        return OutputError(f"{final}: cannot be written ({exc.strerror or text})")
    from .shape import ShapeFileError

    if isinstance(exc, ShapeFileError):
        path = exc.path
        for t, f in zip(temps, finals):
            path = path.replace(str(t), str(f))
        return ShapeFileError(path, exc.problem)
    return OutputError(text if text.startswith(str(final)) else f"{final}: {text}")


@contextmanager
def atomic_paths(*paths, force: bool = False, inputs=(), folders=None, companions=None):
    """Yield temporary siblings of ``paths``; on success rename them into place, in order.

    The positional arguments ``*paths`` (str or Path) are the final outputs, one or more. A folder
    output is yielded as an existing empty temporary folder, marked as rotflow's; a file output as a
    free temporary name with the final's suffix (writers choose the format by it). The context
    manager yields the list of temporaries, in the order of ``paths``.

    Parameters
    ----------
    folders : sequence of bool, optional
        For each of ``paths``, whether it is a folder output. Default: a path without a suffix is one.
    force : bool
        Replace existing outputs that rotflow may replace (see the module notes).
    inputs : sequence of paths
        Files that must never be written or be inside an output folder.
    companions : sequence of bool, optional
        For each of ``paths``, whether it is a companion the user did not name (replaced only if
        rotflow wrote it, see :func:`check_output`). Default: none is.

    Raises
    ------
    OutputError
        Before anything is written, if an output may not be written or another run holds it; after,
        for a failure of the writing itself: an OutputError, a file-system error (a full disk), a
        format that cannot hold the data (:class:`rotflow.io.ShapeFileError`, naming the output).
        The temporaries are removed first. Any other exception from the body (an ``InputError``,
        a bug's ``ValueError``), KeyboardInterrupt and other BaseExceptions remove the temporaries
        and propagate as they are: they are not the output's fault.

    Notes
    -----
    With ``force``, a folder replaced takes rotflow's own ParaView index of its old files with it
    (``OUT.pvd``, ``OUT.vtk.series``, ``OUT.vtp.series`` listing exactly them, :func:`index_of`)
    when the write does not replace that index itself, so none is left listing files that are gone.

    With several paths the last is renamed last, so a complete last file (a ``.pvd`` index, as
    ParaView opens it) implies complete data before it. An output the body left unwritten (a file
    never created, a folder left empty) is an error: "nothing was written".

    Examples
    --------
    >>> import os
    >>> import tempfile
    >>> from pathlib import Path
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     out = Path(tmp, "times.csv")
    ...     with atomic_paths(out) as (work,):
    ...         print(work.parent == out.parent, work.name.startswith(".times.csv.partial-"), work.suffix)
    ...         _ = work.write_text("t\\n0.0\\n1.0\\n")
    ...     print(sorted(os.listdir(tmp)))  # renamed into place; lock and temporary gone
    ...     try:
    ...         with atomic_paths(Path(tmp, "broken.csv")) as (work,):
    ...             raise RuntimeError("the body failed")
    ...     except RuntimeError:
    ...         pass
    ...     print(sorted(os.listdir(tmp)))  # nothing left of the failed output
    True True .csv
    ['times.csv']
    ['times.csv']
    """
    paths = [Path(p) for p in paths]
    kinds = [(p.suffix == "") for p in paths] if folders is None else list(folders)
    extra = [False] * len(paths) if companions is None else [bool(c) for c in companions]
    finals = [check_output(p, force=force, inputs=inputs, folder=k, companion=c) for p, k, c in zip(paths, kinds, extra)]
    with ExitStack() as stack:
        for f in finals:
            try:
                f.parent.mkdir(parents=True, exist_ok=True)
            except OSError as exc:
                raise OutputError(f"{f}: its folder cannot be made ({exc.strerror})") from exc
            stack.enter_context(_claim(f))
        # checked again under the locks: another run may have finished meanwhile
        finals = [check_output(p, force=force, inputs=inputs, folder=k, companion=c) for p, k, c in zip(paths, kinds, extra)]
        # a replaced folder takes its files away: rotflow's own .pvd / .series listing them must go too
        stale = _stale_indexes(finals, kinds) if force else []
        temps = [_temp_name(f, k) for f, k in zip(finals, kinds)]
        try:
            for t, k in zip(temps, kinds):
                if k:
                    t.mkdir()
                    _mark(t, "partial")
            yield temps
            # a Ctrl-C or SIGTERM whose exception a destructor swallowed: not complete after all
            raise_pending_signal()
            for t, k, f in zip(temps, kinds, finals):
                if not _lexists(t) or (k and not any(n != MARKER for n in os.listdir(t))):
                    raise OutputError(f"{f}: nothing was written")
                if k:
                    _mark(t, "complete")
        except (OSError, ValueError) as exc:
            for t in temps:
                _remove(t)
            if isinstance(exc, OutputError) and not any(str(t) in str(exc) for t in temps):
                raise
            if not _output_fault(exc):
                raise  # not the writer's: bad input in its own words, or a bug (the internal-error path)
            raise _user_error(exc, temps, finals) from exc
        except BaseException:
            for t in temps:
                _remove(t)
            raise
        with signals_held():  # a signal held back during the renames is handled after them
            try:
                for t, k, f in zip(temps, kinds, finals):
                    old = None
                    if _lexists(f):
                        # a folder cannot be replaced by rename: move the old one aside first (it keeps
                        # its marker, so a run killed before the rmtree leaves a temporary the next removes)
                        if k:
                            old = f.with_name(f"{_PARTIAL.format(_tag(f))}{os.getpid()}-old")
                            os.rename(f, old)
                    os.replace(t, f)
                    if old is not None:
                        shutil.rmtree(old, ignore_errors=True)
            except OSError as exc:
                for t in temps:
                    _remove(t)
                raise _user_error(exc, temps, finals) from exc
            for index in stale:
                _remove(index)


def clean_stale(final) -> None:
    """Remove the temporaries a killed run left for ``final`` (a no-op while another run holds it).

    :func:`atomic_paths` does this itself when it claims an output; call this to tidy up without
    writing. The output itself is never touched.

    Parameters
    ----------
    final : str or Path
        The output whose leftover temporaries (``.NAME.partial-PID...`` beside it) are removed.

    Examples
    --------
    >>> import os
    >>> import tempfile
    >>> from pathlib import Path
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     _ = Path(tmp, ".mesh.vtk.partial-4242.vtk").write_bytes(b"half a mesh")  # a killed run's
    ...     clean_stale(Path(tmp, "mesh.vtk"))
    ...     print(os.listdir(tmp))
    []
    """
    try:
        with _claim(Path(final)):
            pass
    except OutputError:
        pass
