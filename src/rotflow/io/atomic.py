"""Outputs that are complete or absent, and replaced only when rotflow wrote them.

Each output is written to ``.NAME.partial-PID...`` beside it under an exclusive ``flock`` on
``.NAME.rotflow-lock`` (released by the kernel when the process dies), then renamed into place;
the promises are in docs/safety.md, section 1.
"""

from __future__ import annotations

import errno
import fcntl
import hashlib
import json
import os
import shutil
from contextlib import ExitStack, contextmanager, suppress
from pathlib import Path

from .._process import raise_pending_signal, signals_held
from ..limits import INDEX_MAX_BYTES as _INDEX_MAX

__all__ = ["OutputError", "check_output", "atomic_paths"]

#: The marker file of a folder rotflow wrote: the state and every file with its size.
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
    """An output that must not be written (it exists, is an input, is not rotflow's, is busy), or
    failed: one line that starts with the user's output path, never a temporary.

    Examples
    --------
    >>> try:
    ...     check_output("")
    ... except OutputError as exc:
    ...     print(exc)
    the output name is empty
    """


def _holds(folder: Path, other: Path) -> bool:
    try:
        return Path(os.path.realpath(other)).is_relative_to(Path(os.path.realpath(folder)))
    except (OSError, ValueError):
        return False


def _listing(folder: Path) -> dict:
    """Every entry under ``folder`` but the marker: relative name -> size (-2 a folder, -1 a link or special file)."""
    out = {}
    for root, dirs, files in os.walk(folder, followlinks=False):
        for name in files + dirs:  # folders too: an empty folder the user added is not ours
            full = os.path.join(root, name)
            rel = os.path.relpath(full, folder)
            if rel != MARKER:
                st = os.lstat(full)
                out[rel] = st.st_size if os.path.isfile(full) and not os.path.islink(full) else (-2 if os.path.isdir(full) else -1)
    return out


def owned_folder(folder: Path) -> str | None:
    """None if ``folder``'s complete :data:`MARKER` lists exactly its files and sizes, else the reason."""
    try:
        info = json.loads((folder / MARKER).read_text())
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
    """None if the file ``path`` carries rotflow's mark (a PNG's ``Software`` text, :data:`PAGE_MARK` in a
    page's tail, "rotflow" in the first 64 kB of anything else), else the reason."""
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
            tail = f.read(_MARK_BYTES) if size > _MARK_BYTES else head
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
    """Raise OutputError unless ``path`` may be written; return it as a Path (nothing is locked).

    Parameters
    ----------
    path : str or Path
        The output, a file or a folder.
    force : bool
        Allow replacing a regular file, or a folder whose ``.rotflow-output.json`` lists exactly its
        files; never an input, the working folder or a folder holding it, a link or a special file.
    inputs : iterable of str or Path
        The run's inputs: the output may be none of them, nor a folder that holds one.
    folder : bool, optional
        Whether the output is a folder (default: a path without a suffix is one).
    companion : bool
        A file the user did not name: replaced, with ``force``, only if it carries rotflow's mark.

    Examples
    --------
    >>> check_output("never-written-yet.csv")
    PosixPath('never-written-yet.csv')
    >>> try:
    ...     check_output(".", force=True)
    ... except OutputError as exc:
    ...     print(exc)
    .: refusing to write over the working folder or a folder that holds it; name a new output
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
        if str(src) and (_holds(p, s) or (os.path.lexists(s) and os.path.lexists(p) and os.path.samefile(p, s))):
            what = "an input file" if os.path.realpath(p) == os.path.realpath(s) else f"a folder that holds an input ({s})"
            raise OutputError(f"{p}: refusing to write over {what}")
    if os.path.islink(p):
        raise OutputError(f"{p}: is a symbolic link; rotflow does not replace links (name the output itself)")
    if not os.path.lexists(p):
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
    """Whether ``index`` is rotflow's ParaView index of the rotflow folder ``folder`` (it lists exactly the
    folder's files of its kind, once each): such an index is removed with its folder under ``force``."""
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
    name = final.name.encode(errors="surrogateescape")
    return final.name if len(name) <= 200 else "long-" + hashlib.sha1(name).hexdigest()[:24]


@contextmanager
def _claim(final: Path):
    """Hold the exclusive lock of ``final`` (OutputError at once if another process holds it), then remove
    the temporaries a killed run left; the lock file is removed on release, so the loop retakes a lock on
    a file its holder just unlinked."""
    lock = final.parent / _LOCK.format(_tag(final))
    while True:
        try:
            fd = os.open(lock, os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW, 0o644)
        except OSError as exc:
            raise OutputError(f"{final}: cannot be claimed ({exc.strerror})") from exc
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            raise OutputError(f"{final}: another rotflow run is writing it; wait for it or choose another output") from None
        with suppress(FileNotFoundError):
            if os.fstat(fd).st_ino == os.stat(lock, follow_symlinks=False).st_ino:
                break
        os.close(fd)
    try:
        _remove_stale(final)
        yield
    finally:
        with suppress(OSError):
            os.unlink(lock)
        os.close(fd)


def _remove_stale(final: Path) -> None:
    prefix = _PARTIAL.format(_tag(final))
    try:
        names = [n for n in os.listdir(final.parent) if n.startswith(prefix)]
    except OSError:
        return
    for name in names:
        t = final.parent / name
        if not t.is_dir() or t.is_symlink() or (t / MARKER).is_file():  # an unmarked folder is the user's
            _remove(t)


def _remove(p: Path) -> None:
    if p.is_dir() and not p.is_symlink():
        shutil.rmtree(p, ignore_errors=True)
    elif os.path.lexists(p):
        with suppress(OSError):
            p.unlink()


def _mark(folder: Path, state: str) -> None:
    info = {"rotflow": "output", "state": state, "pid": os.getpid()}
    if state == "complete":
        info["files"] = _listing(folder)
    (folder / MARKER).write_text(json.dumps(info, indent=1, sort_keys=True))


def _user_error(exc: BaseException, temps, finals) -> ValueError:
    """A writer's failure as one line naming the user's output (never the temporary)."""
    from .shape import ShapeFileError

    final, text = finals[0], str(exc)
    for t, f in zip(temps, finals):
        if str(t) in text:
            final, text = f, text.replace(str(t), str(f))
    if isinstance(exc, OSError) and exc.errno in _SPACE:
        return OutputError(f"{final}: no space left on device (or over the file-size limit); nothing was written")
    if isinstance(exc, OSError):
        return OutputError(f"{final}: cannot be written ({exc.strerror or text})")
    if isinstance(exc, ShapeFileError):
        path = exc.path
        for t, f in zip(temps, finals):
            path = path.replace(str(t), str(f))
        return ShapeFileError(path, exc.problem)
    return OutputError(text if text.startswith(str(final)) else f"{final}: {text}")


@contextmanager
def atomic_paths(*paths, force: bool = False, inputs=(), folders=None, companions=None):
    """Yield temporary siblings of ``paths``; on success rename them into place, in order.

    Each output is checked (:func:`check_output`), locked and checked again; a folder is yielded
    empty and marked as rotflow's. The last is renamed last (a complete ``.pvd`` implies its folder).

    Parameters
    ----------
    force : bool
        Replace existing outputs that rotflow may replace (:func:`check_output`).
    inputs : sequence of paths
        Files that must never be written or be inside an output folder.
    folders : sequence of bool, optional
        For each of ``paths``, whether it is a folder (default: a path without a suffix is one).
    companions : sequence of bool, optional
        For each of ``paths``, whether it is a companion the user did not name.

    Raises
    ------
    OutputError
        An output that may not be written or is busy, or a failed write (naming the output);
        any other exception removes the temporaries and propagates.

    Examples
    --------
    >>> try:
    ...     with atomic_paths("..") as (tmp,):
    ...         pass
    ... except OutputError as exc:
    ...     print(exc)
    ..: refusing to write over the working folder or a folder that holds it; name a new output
    """
    paths = [Path(p) for p in paths]
    kinds = [(p.suffix == "") for p in paths] if folders is None else list(folders)
    extra = [False] * len(paths) if companions is None else [bool(c) for c in companions]

    def checked():
        return [check_output(p, force=force, inputs=inputs, folder=k, companion=c) for p, k, c in zip(paths, kinds, extra)]

    finals = checked()
    with ExitStack() as stack:
        for f in finals:
            try:
                f.parent.mkdir(parents=True, exist_ok=True)
            except OSError as exc:
                raise OutputError(f"{f}: its folder cannot be made ({exc.strerror})") from exc
            stack.enter_context(_claim(f))
        finals = checked()  # again under the locks: another run may have finished meanwhile
        stale = _stale_indexes(finals, kinds) if force else []
        temps = [f.with_name(f"{_PARTIAL.format(_tag(f))}{os.getpid()}{'' if k else _file_suffix(f)}") for f, k in zip(finals, kinds)]
        try:
            for t, k in zip(temps, kinds):
                if k:
                    t.mkdir()
                    _mark(t, "partial")
            yield temps
            raise_pending_signal()  # a Ctrl-C or SIGTERM whose exception a destructor swallowed
            for t, k, f in zip(temps, kinds, finals):
                if not os.path.lexists(t) or (k and not any(n != MARKER for n in os.listdir(t))):
                    raise OutputError(f"{f}: nothing was written")
                if k:
                    _mark(t, "complete")
        except BaseException as exc:
            for t in temps:
                _remove(t)
            from .shape import ShapeFileError

            if isinstance(exc, OutputError) and not any(str(t) in str(exc) for t in temps):
                raise
            if not isinstance(exc, (OSError, OutputError, ShapeFileError)):
                raise  # not the writer's: bad input in its own words, a bug (the internal-error path), a signal
            raise _user_error(exc, temps, finals) from exc
        with signals_held():  # a signal during the renames is handled after them
            try:
                for t, k, f in zip(temps, kinds, finals):
                    old = None
                    if k and os.path.lexists(f):  # a folder cannot be replaced by rename: moved aside first (marked:
                        old = f.with_name(f"{_PARTIAL.format(_tag(f))}{os.getpid()}-old")  # a killed run's is removed)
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


def _file_suffix(final: Path) -> str:
    return ".gii.gz" if final.name.lower().endswith(".gii.gz") else final.suffix


def clean_stale(final) -> None:
    """Remove the temporaries a killed run left for ``final`` (a no-op while another run holds it)."""
    with suppress(OutputError), _claim(Path(final)):
        pass
