"""Shared checks of medial-model files: merge-conflict markers, header paths."""

from __future__ import annotations

import os
from pathlib import Path

from .shape import ShapeFileError

__all__ = ["refuse_merge_markers", "resolve_path"]

_MARKERS = (b"<<<<<<<", b"=======", b">>>>>>>")


def refuse_merge_markers(path) -> bytes:
    """Return the file's bytes; raise if a line starts with a git merge-conflict marker.

    Medial-model files are often kept in git; one committed mid-merge may still parse (XML,
    ``.m3d``) while holding two versions of the model, so it is refused before any parsing.

    Parameters
    ----------
    path : str or Path
        The file.

    Returns
    -------
    bytes
        The whole file.

    Raises
    ------
    ShapeFileError
        When the file cannot be read, or a line starts with ``<<<<<<<``, ``=======`` or
        ``>>>>>>>``; the message gives the line number.

    Examples
    --------
    >>> import tempfile
    >>> from pathlib import Path
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     path = Path(tmp, "model.m3d")
    ...     _ = path.write_text("model {\\n<<<<<<< HEAD\\n}\\n")
    ...     try:
    ...         refuse_merge_markers(path)
    ...     except ShapeFileError as exc:
    ...         print(exc.problem)
    line 2: unresolved merge-conflict marker '<<<<<<<' (the file was committed mid-merge); resolve it first
    """
    p = Path(path)
    try:
        data = p.read_bytes()
    except OSError as exc:
        raise ShapeFileError(p, f"cannot be read ({exc.strerror})") from exc
    for number, line in enumerate(data.splitlines(), start=1):
        if line.startswith(_MARKERS):
            raise ShapeFileError(
                p, f"line {number}: unresolved merge-conflict marker '{line[:7].decode()}' (the file was committed mid-merge); resolve it first"
            )
    return data


def resolve_path(given: str, header: Path) -> Path:
    """A spoke file named in a header, looked up in the header's own folder only.

    A relative path is taken from the header's folder (never the working directory) and must stay
    inside it; a path that leaves it (absolute, or with ``..``) falls back to its base name in the
    header's folder. Anything else is refused: rotflow reads only the files the user named and the
    files beside them that they name. The check is on the path as written, so a spoke file that the
    user linked into the folder is read.

    Parameters
    ----------
    given : str
        The path as the header writes it (for example ``./subject-up.vtp``).
    header : Path
        The header file that names it.

    Returns
    -------
    Path
        The existing spoke file.

    Raises
    ------
    ShapeFileError
        When ``given`` is empty, or neither it (inside the header's folder) nor its base name
        there is a file; the message names the header.

    Examples
    --------
    Slicer's headers name their spoke files relative to the header; a header moved from another
    machine may name absolute paths, which are looked up beside it:

    >>> import tempfile
    >>> from pathlib import Path
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     header = Path(tmp, "header.xml")
    ...     spoke = Path(tmp, "up.vtp")
    ...     _ = spoke.write_bytes(b"")
    ...     print(resolve_path("./up.vtp", header) == spoke, resolve_path("/data/old/up.vtp", header) == spoke)
    ...     try:
    ...         resolve_path("../other/down.vtp", header)
    ...     except ShapeFileError as exc:
    ...         print(exc.problem)
    True True
    names '../other/down.vtp', which is neither in the header's folder nor there as 'down.vtp'
    """
    text = given.strip()
    if not text:
        raise ShapeFileError(header, "names an empty spoke file path")
    folder = os.path.normpath(os.path.abspath(header.parent))
    g = Path(text)
    inside = os.path.normpath(os.path.join(folder, text))
    candidates = []
    if not g.is_absolute() and (inside == folder or inside.startswith(folder + os.sep)):
        candidates.append(Path(inside))
    candidates.append(Path(folder) / g.name)
    for c in candidates:
        if c.is_file():
            return c
    raise ShapeFileError(header, f"names '{given}', which is neither in the header's folder nor there as '{g.name}'")
