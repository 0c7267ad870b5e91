"""Medial-model files by format: legacy ``header.xml`` (+ .vtp), ``.srep.json``, Pablo ``.m3d``."""

from __future__ import annotations

from pathlib import Path

from .shape import ShapeFileError

__all__ = ["is_medial_path", "medial_format", "read_medial", "write_medial", "MEDIAL_FORMATS"]

MEDIAL_FORMATS = (".xml", ".srep.json", ".m3d")


def medial_format(path) -> str | None:
    """The medial-model format of a path by its suffix, in lower case, or None.

    Parameters
    ----------
    path : str or Path
        A file name; the file need not exist.

    Returns
    -------
    str or None
        One of :data:`MEDIAL_FORMATS`: ``".xml"`` (a legacy s-rep header), ``".srep.json"``
        (Slicer's EllipticalSRep) or ``".m3d"`` (Pablo); None for any other name.

    Examples
    --------
    >>> medial_format("caudate/Header.XML"), medial_format("model.SRep.json"), medial_format("old.m3d")
    ('.xml', '.srep.json', '.m3d')
    >>> print(medial_format("mesh.vtk"))
    None
    """
    name = Path(path).name.lower()
    if name.endswith(".srep.json"):
        return ".srep.json"
    if name.endswith(".m3d"):
        return ".m3d"
    if name.endswith(".xml"):
        return ".xml"
    return None


def is_medial_path(path) -> bool:
    """Whether the path names a medial-model file by its suffix (see :func:`medial_format`).

    Parameters
    ----------
    path : str or Path
        A file name; the file need not exist.

    Returns
    -------
    bool

    Examples
    --------
    >>> is_medial_path("subject.srep.json"), is_medial_path("subject.vtk")
    (True, False)
    """
    return medial_format(path) is not None


def read_medial(path):
    """Read a medial model; the reader is chosen by suffix. Raises ShapeFileError naming the file.

    Parameters
    ----------
    path : str or Path
        A legacy s-rep ``header.xml`` (its spoke ``.vtp`` files beside it), a ``.srep.json`` or a
        ``.m3d`` file.

    Returns
    -------
    MedialModel
        The model; its ``meta`` keeps what the file held besides the geometry, so that writing it
        back in the same format keeps it.

    Raises
    ------
    ShapeFileError
        An unknown suffix, a missing file or one that is not a regular file, unresolved
        merge-conflict markers, anything the format's reader refuses, or a model whose own checks
        fail (lengths, unit directions, finite values); the message names the file.

    Examples
    --------
    >>> import tempfile
    >>> from pathlib import Path
    >>> from rotflow.medial.synthetic import ellipsoid_model
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     write_medial(Path(tmp, "ellipsoid.m3d"), ellipsoid_model(3, 5))
    ...     model = read_medial(Path(tmp, "ellipsoid.m3d"))
    ...     try:
    ...         read_medial(Path(tmp, "ellipsoid.vtk"))
    ...     except ShapeFileError as exc:
    ...         problem = exc.problem
    >>> model.layout, model.grid, len(model.crest_atoms)
    ('lattice', (3, 5), 12)
    >>> problem
    'not a medial-model file (expected one of .xml, .srep.json, .m3d)'
    """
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
    """Write ``model`` in the format of ``path``'s suffix (or ``fmt``); not atomic by itself.

    Wrap it in :func:`rotflow.io.atomic.atomic_paths` for an atomic output (a legacy header also
    writes its three spoke files beside it).

    Parameters
    ----------
    path : str or Path
        The file to write.
    model : MedialModel
        The model. ``.srep.json`` holds only the radial layout, ``.m3d`` only the lattice; ``.xml``
        is the legacy s-rep of a lattice.
    fmt : {".xml", ".srep.json", ".m3d"}, optional
        The format, when ``path``'s suffix does not say it.

    Raises
    ------
    ShapeFileError
        An unknown format, or a layout the format cannot hold (the message names the format to
        use instead).

    Examples
    --------
    >>> import os
    >>> import tempfile
    >>> from pathlib import Path
    >>> from rotflow.medial.synthetic import ellipsoid_model
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     write_medial(Path(tmp, "ellipsoid.xml"), ellipsoid_model(3, 5))
    ...     print(sorted(os.listdir(tmp)))
    ['ellipsoid-crest.vtp', 'ellipsoid-down.vtp', 'ellipsoid-up.vtp', 'ellipsoid.xml']
    """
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
