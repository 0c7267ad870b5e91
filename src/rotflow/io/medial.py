"""Medial-model files (legacy ``header.xml``, ``.srep.json``, ``.m3d``, shanapy ``.vtk``) through the
medial records of :func:`rotflow.io.formats`; a ``.vtk`` is read as an s-rep only if it holds one (docs/medial.md).
"""

from __future__ import annotations

import shutil
import tempfile
from pathlib import Path

from .atomic import atomic_paths
from .formats import Format, find, formats, suffixes
from .limits import regular_file
from .shape import ShapeFileError

__all__ = ["read_medial", "write_medial", "save_medial", "medial_files"]


def medial_format(path) -> str | None:
    """The medial-model suffix of a path (``".vtk"`` only for an existing shanapy s-rep), or None."""
    fmt = find(path, "medial")
    return None if fmt is None else fmt.suffixes[0]


def is_medial_path(path) -> bool:
    """Whether the path names a medial-model file (:func:`medial_format` is not None)."""
    return medial_format(path) is not None


def _format(path, fmt: str | None) -> Format:
    """The medial format ``fmt`` (a suffix) names, else the one of ``path``'s name (``.vtk``: shanapy, unsniffed)."""
    if fmt is not None:
        found = next((f for f in formats("medial") if fmt in f.suffixes), None)
        if found is None:
            raise ShapeFileError(path, f"unknown medial format {fmt!r} (expected one of {', '.join(suffixes('medial'))})")
        return found
    found = find(path, "medial", sniff=False)
    if found is None:
        raise ShapeFileError(path, f"the name does not say a medial-model format (expected one of {', '.join(suffixes('medial'))}; "
                                   "or pass fmt)")
    return found


def read_medial(path):
    """Read a medial model; the suffix chooses the format (for ``.vtk``, shanapy's s-rep).

    Parameters
    ----------
    path : str or Path
        A legacy ``header.xml`` (its spoke files beside it), ``.srep.json``, ``.m3d`` or shanapy ``.vtk``.

    Raises
    ------
    ShapeFileError
        An unknown suffix, a special file, anything the reader or the model's checks refuse.

    Examples
    --------
    >>> try:
    ...     read_medial("ellipsoid.ply")
    ... except ShapeFileError as exc:
    ...     print(exc.problem)
    not a medial-model file (expected one of .m3d, .srep.json, .xml, .vtk)
    """
    p = Path(path)
    fmt = find(p, "medial", sniff=False)
    if fmt is None:
        raise ShapeFileError(p, f"not a medial-model file (expected one of {', '.join(suffixes('medial'))})")
    regular_file(p)
    try:
        return fmt.reader(p)
    except ShapeFileError:
        raise
    except (ValueError, IndexError, KeyError, TypeError, RecursionError, OverflowError) as exc:
        raise ShapeFileError(p, f"not a valid medial model ({exc})") from exc


def write_medial(path, model, fmt: str | None = None) -> None:
    """Write ``model`` in the format of ``path``'s suffix (or ``fmt``); not atomic (:func:`save_medial` is).

    Parameters
    ----------
    path : str or Path
        The file (for ``.xml``, the header; its spoke files go beside it).
    model : MedialModel
        Radial for ``.srep.json`` (a lattice is resampled) and ``.vtk``, a lattice for ``.m3d`` and ``.xml``.
    fmt : str, optional
        The format's suffix, when ``path``'s does not say it.

    Examples
    --------
    >>> from rotflow.medial.synthetic import ellipsoid_model
    >>> try:
    ...     write_medial("model.obj", ellipsoid_model(3, 5))
    ... except ShapeFileError as exc:
    ...     print(exc.problem[:48])
    the name does not say a medial-model format (exp
    """
    _format(path, fmt).writer(path, model)


def medial_files(path, fmt: str | None = None) -> list:
    """The files a medial model written to ``path`` consists of (a legacy header's spoke files, then it).

    Parameters
    ----------
    path : str or Path
        The model file.
    fmt : str, optional
        The format's suffix, when ``path``'s does not say it.

    Examples
    --------
    >>> [p.name for p in medial_files("subject.xml")], [p.name for p in medial_files("subject.srep.json")]
    (['subject-up.vtp', 'subject-down.vtp', 'subject-crest.vtp', 'subject.xml'], ['subject.srep.json'])
    """
    try:
        found = _format(path, fmt)
    except ShapeFileError:
        return [Path(path)]
    return found.files(path) if found.files else [Path(path)]


def save_medial(path, model, fmt: str | None = None, *, force: bool = False, inputs=()) -> list:
    """Write ``model`` to ``path`` atomically (every file in a temporary folder, then all moved); returns the files.

    Parameters
    ----------
    path : str or Path
        The model file (for ``.xml``, the header).
    model : MedialModel
        The model.
    fmt : str, optional
        The format's suffix, when ``path``'s does not say it.
    force : bool
        Replace existing outputs that rotflow wrote.
    inputs : iterable of str or Path
        Files that must not be overwritten.

    Raises
    ------
    OutputError
        An output that may not be written, or a failed write; nothing is left behind.

    Examples
    --------
    >>> from rotflow.medial import ellipsoid_model
    >>> try:
    ...     save_medial("model.obj", ellipsoid_model(3, 5))
    ... except ShapeFileError as exc:
    ...     print(exc.path)
    model.obj
    """
    final = Path(path)
    fmt = _format(final, fmt).suffixes[0]
    finals = medial_files(final, fmt)
    with atomic_paths(*finals, force=force, inputs=inputs, folders=[False] * len(finals)) as temps:
        with tempfile.TemporaryDirectory(prefix="rotflow-medial-") as work:
            try:
                write_medial(Path(work) / final.name, model, fmt)
            except ShapeFileError as exc:
                here = str(final.parent) if str(final.parent) != "." else ""
                fix = lambda text: text.replace(work + "/", here + "/" if here else "").replace(work, here or ".")  # noqa: E731
                raise ShapeFileError(fix(exc.path), fix(exc.problem)) from None
            for f, t in zip(finals, temps):
                shutil.copyfile(Path(work) / f.name, t)
    return finals
