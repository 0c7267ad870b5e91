"""Medial-model files by format: legacy ``header.xml`` (+ .vtp), ``.srep.json``, Pablo ``.m3d``."""

from __future__ import annotations

from pathlib import Path

from .shape import ShapeFileError

__all__ = ["is_medial_path", "medial_format", "read_medial", "write_medial", "MEDIAL_FORMATS"]

MEDIAL_FORMATS = (".xml", ".srep.json", ".m3d")


def medial_format(path) -> str | None:
    name = Path(path).name.lower()
    if name.endswith(".srep.json"):
        return ".srep.json"
    if name.endswith(".m3d"):
        return ".m3d"
    if name.endswith(".xml"):
        return ".xml"
    return None


def is_medial_path(path) -> bool:
    return medial_format(path) is not None


def read_medial(path):
    """Read a medial model; the reader is chosen by suffix. Raises ShapeFileError naming the file."""
    p = Path(path)
    fmt = medial_format(p)
    if fmt is None:
        raise ShapeFileError(p, f"not a medial-model file (expected one of {', '.join(MEDIAL_FORMATS)})")
    from .limits import regular_file

    regular_file(p)  # a FIFO or device could block or never end
    try:
        if fmt == ".xml":
            from .srep_legacy import read_legacy

            return read_legacy(p)
        if fmt == ".srep.json":
            from .srep_json import read_srep_json

            return read_srep_json(p)
        from .m3d import read_m3d

        return read_m3d(p)
    except ShapeFileError:
        raise
    except (ValueError, IndexError, KeyError, TypeError, RecursionError, OverflowError) as exc:
        # the model's own checks (lengths, unit directions, finite values) name the array, not the file
        raise ShapeFileError(p, f"not a valid medial model ({exc})") from exc


def write_medial(path, model, fmt: str | None = None) -> None:
    """Write ``model`` in the format of ``path``'s suffix (or ``fmt``); not atomic by itself."""
    fmt = fmt or medial_format(path)
    if fmt == ".xml":
        from .srep_legacy import write_legacy

        return write_legacy(path, model)
    if fmt == ".srep.json":
        from .srep_json import write_srep_json

        return write_srep_json(path, model)
    if fmt == ".m3d":
        from .m3d import write_m3d

        return write_m3d(path, model)
    raise ShapeFileError(path, f"unknown medial format {fmt!r} (expected one of {', '.join(MEDIAL_FORMATS)})")
