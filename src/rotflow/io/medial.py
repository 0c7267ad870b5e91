"""Medial-model files by format: legacy ``header.xml`` (+ .vtp), ``.srep.json``, Pablo ``.m3d``, shanapy ``.vtk``.

A ``.vtk`` name is a mesh unless the file exists and holds a shanapy s-rep (spokes as 2-point line
cells; the rule is :func:`rotflow.io.srep_shanapy.is_shanapy_srep`): the suffix alone cannot tell
them apart, so for ``.vtk`` the content decides. Writing a medial model to a ``.vtk`` always writes
the shanapy form.
"""

from __future__ import annotations

from pathlib import Path

from .shape import ShapeFileError

__all__ = ["is_medial_path", "medial_format", "read_medial", "write_medial", "MEDIAL_FORMATS"]

MEDIAL_FORMATS = (".xml", ".srep.json", ".m3d", ".vtk")


def medial_format(path) -> str | None:
    """The medial-model format of a path by its suffix, in lower case, or None.

    Parameters
    ----------
    path : str or Path
        A file name; the file need not exist, except for ``.vtk``.

    Returns
    -------
    str or None
        One of :data:`MEDIAL_FORMATS`: ``".xml"`` (a legacy s-rep header), ``".srep.json"``
        (Slicer's EllipticalSRep), ``".m3d"`` (Pablo), or ``".vtk"`` for an existing file that
        holds a shanapy s-rep (:func:`rotflow.io.srep_shanapy.is_shanapy_srep`; a mesh ``.vtk`` or
        a missing one gives None); None for any other name.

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
    if name.endswith(".vtk"):
        from .srep_shanapy import is_shanapy_srep

        return ".vtk" if is_shanapy_srep(path) else None
    return None


def is_medial_path(path) -> bool:
    """Whether the path names a medial-model file (see :func:`medial_format`: by its suffix, for ``.vtk`` by content).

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
        A legacy s-rep ``header.xml`` (its spoke ``.vtp`` files beside it), a ``.srep.json``, a
        ``.m3d`` or a shanapy s-rep ``.vtk`` file.

    Returns
    -------
    MedialModel
        The model; its ``meta`` keeps what the file held besides the geometry, so that writing it
        back in the same format keeps it.

    Raises
    ------
    ShapeFileError
        An unknown suffix, a ``.vtk`` that is not a shanapy s-rep (the message says why: a mesh has
        cells other than lines), a missing file or one that is not a regular file, unresolved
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
    ...         read_medial(Path(tmp, "ellipsoid.ply"))
    ...     except ShapeFileError as exc:
    ...         problem = exc.problem
    >>> model.layout, model.grid, len(model.crest_atoms)
    ('lattice', (3, 5), 12)
    >>> problem
    'not a medial-model file (expected one of .xml, .srep.json, .m3d, .vtk)'
    """
    p = Path(path)
    fmt = ".vtk" if p.name.lower().endswith(".vtk") else medial_format(p)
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
        if fmt == ".vtk":
            from .srep_shanapy import read_shanapy

            return read_shanapy(p)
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
        is the legacy s-rep of a lattice; ``.vtk`` is shanapy's s-rep of a radial model.
    fmt : {".xml", ".srep.json", ".m3d", ".vtk"}, optional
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
    fmt = fmt or (".vtk" if Path(path).name.lower().endswith(".vtk") else medial_format(path))
    if fmt == ".xml":
        from .srep_legacy import write_legacy

        return write_legacy(path, model)
    if fmt == ".srep.json":
        from .srep_json import write_srep_json

        return write_srep_json(path, model)
    if fmt == ".m3d":
        from .m3d import write_m3d

        return write_m3d(path, model)
    if fmt == ".vtk":
        from .srep_shanapy import write_shanapy

        return write_shanapy(path, model)
    raise ShapeFileError(path, f"unknown medial format {fmt!r} (expected one of {', '.join(MEDIAL_FORMATS)})")
