"""Checks shared by the medial-model readers: merge-conflict markers, spoke-file paths in a header."""

from __future__ import annotations

import os
from pathlib import Path

from .shape import ShapeFileError

__all__: list[str] = []  # used by the medial-model readers only

_MARKERS = (b"<<<<<<<", b"=======", b">>>>>>>")


def refuse_merge_markers(path) -> bytes:
    """The file's bytes, refused if a line starts with a git merge-conflict marker (such a file may still
    parse while holding two versions of the model)."""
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
    """A spoke file named in a header, looked up in the header's folder only: a path that leaves it (absolute,
    ``..``) falls back to its base name there; checked as written, so a link in the folder is followed."""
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
