"""The file formats rotflow reads and writes: one :class:`Format` record each, registered by the module
that implements it (the first lookup imports every public module of ``rotflow.io``), so adding a format
is one file. A name's format is its longest registered suffix; where the suffix does not decide (none, or
``.vtk`` shared by meshes and shanapy s-reps) the format's ``sniff`` reads the file.
"""

from __future__ import annotations

import importlib
import pkgutil
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

from .._optional import EXTRA_OF, require

__all__ = ["Format", "register", "formats", "find", "suffixes"]

KINDS = ("shape", "medial", "image")
_REGISTRY: dict[str, Format] = {}
_loaded = False


@dataclass(frozen=True)
class Format:
    """One file format: what it is called, what it holds, and the functions that read and write it.

    Attributes
    ----------
    name : str
        A unique name (``"vtk"``, ``"srep.json"``); also its key in ``Shape.meta["encoding"]``.
    kind : {"shape", "medial", "image"}
        What the files hold.
    suffixes : tuple of str
        Lower-case suffixes with their dot; ``""`` for names without one.
    reader, writer : callable or None
        ``reader(path)`` and ``writer(path, obj)`` (plus ``binary=`` where there are two encodings).
    read_needs, write_needs : tuple of str
        The optional packages the reader and the writer import.
    encodings : tuple of str
        ``("binary", "ascii")`` when the writer can write either.
    guard : callable or None
        ``guard(path, size)``: the pre-read check of declared counts (:mod:`rotflow.io.limits`).
    sniff : callable or None
        ``sniff(path) -> bool``: whether a file is of this format, where the suffix does not decide.
    holds : tuple of str
        For shapes: the ``Shape.kind`` values it can hold.
    files : callable or None
        ``files(path) -> list of Path``: every file a written model consists of, if not ``[path]``.

    Examples
    --------
    >>> from rotflow.io import formats
    >>> ply = next(f for f in formats("shape") if f.name == "ply")
    >>> ply.suffixes, ply.encodings, ply.write_needs, ply.extra
    (('.ply',), ('binary', 'ascii'), ('meshio',), 'io')
    """

    name: str
    kind: str
    suffixes: tuple
    reader: Callable | None = None
    writer: Callable | None = None
    read_needs: tuple = ()
    write_needs: tuple = ()
    encodings: tuple = ()
    guard: Callable | None = None
    sniff: Callable | None = None
    holds: tuple = ()
    files: Callable | None = None

    @property
    def extra(self) -> str | None:
        """The pip extra (``rotflow[io]``) that provides its packages; None when it needs none."""
        extras = sorted({EXTRA_OF.get(p.split(".")[0], "all") for p in self.read_needs + self.write_needs})
        return ",".join(extras) or None


def register(fmt: Format) -> Format:
    """Add ``fmt`` to the registry (the last line of the module that implements it).

    Parameters
    ----------
    fmt : Format
        A name no other module registered, a kind of ``KINDS``, lower-case dotted suffixes.

    Examples
    --------
    >>> from rotflow.io.formats import Format, formats, register
    >>> "vtk" in [f.name for f in formats()]  # the first lookup loads the format modules
    True
    >>> register(Format("vtk", "shape", (".vtk",)))
    Traceback (most recent call last):
        ...
    ValueError: format 'vtk' is registered already
    """
    if fmt.kind not in KINDS:
        raise ValueError(f"format {fmt.name!r}: kind must be one of {', '.join(KINDS)}, got {fmt.kind!r}")
    if any(s != s.lower() or (s and not s.startswith(".")) for s in fmt.suffixes):
        raise ValueError(f"format {fmt.name!r}: suffixes are lower case and start with a dot, got {fmt.suffixes}")
    old = _REGISTRY.get(fmt.name)
    if old is not None and getattr(old.reader, "__module__", None) != getattr(fmt.reader, "__module__", None):
        raise ValueError(f"format {fmt.name!r} is registered already")
    _REGISTRY[fmt.name] = fmt
    return fmt


def _load() -> None:
    """Import every public module of this package once: each registers its formats on import."""
    global _loaded
    if _loaded:
        return
    _loaded = True
    for info in pkgutil.iter_modules([str(Path(__file__).parent)]):
        if not info.name.startswith("_") and info.name != "formats":
            importlib.import_module(f"{__package__}.{info.name}")


def formats(kind: str | None = None) -> list[Format]:
    """The registered formats, in the order their modules register them (by module name).

    Parameters
    ----------
    kind : {"shape", "medial", "image"}, optional
        Only the formats of this kind.

    Examples
    --------
    >>> from rotflow.io import formats
    >>> [f.name for f in formats("medial")]
    ['m3d', 'srep.json', 'legacy', 'shanapy']
    >>> sorted({f.kind for f in formats()})
    ['image', 'medial', 'shape']
    """
    _load()
    order = {name: k for k, name in enumerate(_REGISTRY)}  # within a module: its registration order
    ranked = sorted(_REGISTRY.values(), key=lambda f: (getattr(f.reader, "__module__", ""), order[f.name]))
    return [f for f in ranked if kind is None or f.kind == kind]  # by module name, whatever imported first


def suffixes(kind: str | None = None, *, holds: str | None = None, encoded: bool = False) -> tuple[str, ...]:
    """The suffixes of the registered formats (``""`` left out), in registry order.

    Parameters
    ----------
    kind : {"shape", "medial", "image"}, optional
        Only the formats of this kind.
    holds : {"mesh", "curve", "points"}, optional
        Only the formats that can hold shapes of this kind.
    encoded : bool
        Only the formats written either as binary data or as text.

    Examples
    --------
    >>> suffixes("shape", encoded=True)
    ('.ply', '.stl', '.vtk', '.vtp')
    >>> ".npz" in suffixes(holds="mesh"), ".csv" in suffixes(holds="mesh")
    (True, False)
    """
    picked = [f for f in formats(kind) if (holds is None or holds in f.holds) and (f.encodings or not encoded)]
    return tuple(dict.fromkeys(s for f in picked for s in f.suffixes if s))


def _key(name: str, kind: str | None) -> str:
    """The longest registered suffix of ``kind`` that ``name`` (lower case) ends with; else its last suffix."""
    known = [s for f in formats(kind) for s in f.suffixes if s and name.endswith(s) and len(name) > len(s)]
    return max(known, key=len) if known else Path(name).suffix


def find(path, kind: str | None = None, *, sniff: bool = True) -> Format | None:
    """The format of ``path`` (None if unknown): by its suffix, and by its content where that does not decide.

    Parameters
    ----------
    path : str or Path
        A file name (it need not exist unless its content decides).
    kind : {"shape", "medial", "image"}, optional
        Look among the formats of this kind only.
    sniff : bool
        Let the content decide where the suffix does not; False gives the suffix's first format.

    Examples
    --------
    >>> find("lh.pial.GII.GZ").name, find("caudate/header.xml").name, find("mesh.vtk", "shape").name
    ('gifti', 'legacy', 'vtk')
    >>> print(find("missing.vtk", "medial"), find("notes.docx"))
    None None
    """
    name = Path(path).name.lower()
    key = _key(name, kind)
    found = [f for f in formats(kind) if key in f.suffixes]
    shared = key == "" or len({f.kind for f in formats() if key in f.suffixes}) > 1
    if not sniff or not shared:
        return found[0] if found else None
    return next((f for f in found if f.sniff is None or _sniffed(f, path)), None)


def _sniffed(fmt: Format, path) -> bool:
    """``fmt.sniff(path)``, False for a file that cannot be read."""
    try:
        return bool(fmt.sniff(path))
    except OSError:
        return False


def require_writer(out, *suffixes_or_names: str) -> None:
    """Import what writing ``out`` in these suffixes or file names needs, or raise ImportError naming the
    extra, before any work; a suffix no format has (``.png``, ``""``) needs nothing."""
    needs: list[str] = []
    for given in suffixes_or_names:
        if not given:
            continue
        key = given.lower() if given.startswith(".") else _key(Path(given).name.lower(), None)
        needs += [p for f in formats() if key in f.suffixes for p in f.write_needs]
    for module in dict.fromkeys(needs):
        require(module, f"writing {out}")


def binary_default(shape, fmt: str, default: bool) -> bool:
    """Whether a ``fmt`` file of ``shape`` is binary unless told: the encoding ``shape`` was read in
    (``meta["encoding"]`` by format name) when of ``fmt``'s format, else ``default``."""
    family = next((f.name for f in formats("shape") if f.encodings and str(fmt).lower() in f.suffixes), None)
    stored = ((getattr(shape, "meta", None) or {}).get("encoding") or {}).get(family)
    return default if stored not in ("ascii", "binary") else stored == "binary"
