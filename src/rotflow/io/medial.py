"""Medial-model files, by format: the medial records of :func:`rotflow.io.formats`.

Legacy ``header.xml`` (+ three ``.vtp`` spoke files), ``.srep.json``, Pablo ``.m3d`` and shanapy
``.vtk``. A ``.vtk`` name is a mesh unless the file exists and holds a shanapy s-rep (the rule is
:func:`rotflow.io.srep_shanapy.is_shanapy_srep`): for ``.vtk`` the content decides. Writing a
medial model to a ``.vtk`` always writes the shanapy form.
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
    """The medial-model format of a path as its suffix in lower case (``".xml"``, ``".srep.json"``, ``".m3d"``,
    or ``".vtk"`` for an existing file that holds a shanapy s-rep), or None for any other name, a mesh
    ``.vtk`` or a missing one included."""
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
        A legacy s-rep ``header.xml`` (its spoke files beside it), ``.srep.json``, ``.m3d`` or
        shanapy ``.vtk``.

    Returns
    -------
    MedialModel
        Its ``meta`` keeps what the file held besides the geometry, for writing it back.

    Raises
    ------
    ShapeFileError
        An unknown suffix, a missing or special file, anything the format's reader refuses (a
        ``.vtk`` that is not an s-rep: it says why), or a model whose own checks fail; the message
        names the file.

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
    regular_file(p)  # a FIFO or device could block or never end
    try:
        return fmt.reader(p)
    except ShapeFileError:
        raise
    except (ValueError, IndexError, KeyError, TypeError, RecursionError, OverflowError) as exc:
        # the model's own checks (lengths, unit directions, finite values) name the array, not the file
        raise ShapeFileError(p, f"not a valid medial model ({exc})") from exc


def write_medial(path, model, fmt: str | None = None) -> None:
    """Write ``model`` in the format of ``path``'s suffix (or ``fmt``); not atomic (:func:`save_medial` is).

    Parameters
    ----------
    path : str or Path
        The file (for ``.xml``, the header; its spoke files go beside it).
    model : MedialModel
        ``.srep.json`` and shanapy's ``.vtk`` hold the radial layout (a lattice is resampled for
        ``.srep.json``), ``.m3d`` and ``.xml`` the lattice.
    fmt : str, optional
        The format's suffix, when ``path``'s does not say it.

    Raises
    ------
    ShapeFileError
        An unknown format, or a layout it cannot hold (the message names the format to use).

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
    """The files a medial model written to ``path`` consists of: ``[path]``, or the format's ``files`` (a legacy header's three spoke files, then the header).

    Parameters
    ----------
    path : str or Path
    fmt : str, optional
        The format's suffix, when ``path``'s does not say it.

    Returns
    -------
    list of Path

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
    """Write ``model`` to ``path`` atomically: every file in a private temporary folder under its final name (a legacy header names its spoke files as they will be called), then all moved into place together (:func:`rotflow.io.atomic.atomic_paths`).

    Parameters
    ----------
    path : str or Path
        The model file (for ``.xml``, the header; its spoke files go beside it).
    model : MedialModel
    fmt : str, optional
        The format's suffix, when ``path``'s does not say it.
    force : bool
        Replace existing outputs that rotflow wrote.
    inputs : iterable of str or Path
        Files that must not be overwritten.

    Returns
    -------
    list of Path
        The files written (:func:`medial_files`).

    Raises
    ------
    ShapeFileError
        As :func:`write_medial`, naming ``path``.
    OutputError
        An output that may not be written (it exists without ``force``, it is an input), or a
        failed write; nothing is left behind.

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
