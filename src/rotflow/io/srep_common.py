"""Shared checks of medial-model files: merge-conflict markers, header paths."""

from __future__ import annotations

from pathlib import Path

from .shape import ShapeFileError

__all__ = ["refuse_merge_markers", "resolve_path"]

_MARKERS = (b"<<<<<<<", b"=======", b">>>>>>>")


def refuse_merge_markers(path) -> bytes:
    """Return the file's bytes; raise if a line starts with a git merge-conflict marker."""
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
    """A path named in a header: as given, then relative to the header's folder, then its basename there."""
    g = Path(given.strip())
    candidates = [g, header.parent / g, header.parent / g.name]
    for c in candidates:
        if c.is_file():
            return c
    raise ShapeFileError(header, f"names '{given}', found neither as given, nor beside the header, nor as '{g.name}' beside it")
