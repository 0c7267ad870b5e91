"""What rotflow's outputs say about themselves: the rotflow version and the command line (docs/cli.md,
"Provenance"). The command line records its arguments once (:func:`recorded`); every writer asks
:func:`info` or :func:`line`. The command is one line: :func:`shlex.join`, control characters and
non-UTF-8 bytes written ``\\xNN``.
"""

from __future__ import annotations

import re
import shlex
from contextlib import contextmanager

__all__ = ["command", "line", "recorded", "API"]

#: What :func:`command` says for a library call (no command line recorded).
API = "python API"
#: The names of the two values in formats that store named entries (``.npz``, VTK field data, GIfTI).
VERSION_KEY = "rotflow_version"
COMMAND_KEY = "rotflow_command"

_command: str | None = None
_CONTROL = re.compile(r"[\x00-\x1f\x7f]")


def version() -> str:
    """The version of the rotflow that is running (``rotflow.__version__``)."""
    from .. import __version__

    return str(__version__)


def _one_line(text: str) -> str:
    text = text.encode("utf-8", "surrogateescape").decode("utf-8", "backslashreplace")
    return _CONTROL.sub(lambda m: f"\\x{ord(m.group()):02x}", text)


def command() -> str:
    """The command line of the run, one line (``rotflow warp ...``), or :data:`API` outside the command line.

    Examples
    --------
    >>> with recorded(["interpolate", "a b.vtk", "c.vtk", "-o", "out.pvd"]):
    ...     print(command())
    rotflow interpolate 'a b.vtk' c.vtk -o out.pvd
    """
    return API if _command is None else _command


def info() -> dict:
    """``{"version": ..., "command": ...}``: what a JSON output records under its key ``"rotflow"``."""
    return {"version": version(), "command": command()}


def line(limit: int | None = None, *, ascii: bool = False) -> str:
    """``rotflow VERSION: COMMAND`` as one line, cut to ``limit`` bytes if given, ``SPACE=`` as ``SPACE\\x3d``.

    3D Slicer takes ``SPACE=`` anywhere in a header line as the file's coordinate tag, hence the escape.

    Parameters
    ----------
    limit : int, optional
        The most bytes (UTF-8) the line may take; a line cut short ends with ``...``.
    ascii : bool
        Write characters outside ASCII as ``\\xNN``, ``\\uNNNN``.

    Examples
    --------
    >>> with recorded(["mean", "a.vtk", "b.vtk", "-o", "mean.vtk"]):
    ...     print(line().replace(version(), "V"))
    ...     print(len(line(24).encode()), line(24).endswith("..."))
    rotflow V: rotflow mean a.vtk b.vtk -o mean.vtk
    24 True
    >>> with recorded(["mean", "SPACE=LPS.vtk"]):
    ...     print(line().split(": ")[1])
    rotflow mean SPACE\\x3dLPS.vtk
    """
    text = f"rotflow {version()}: {command()}".replace("SPACE=", "SPACE\\x3d")
    if ascii:
        text = text.encode("ascii", "backslashreplace").decode("ascii")
    if limit is None or len(text.encode()) <= limit:
        return text
    cut = text.encode()[: max(0, limit - 3)].decode("utf-8", "ignore")
    return cut + "..."


@contextmanager
def recorded(argv, program: str = "rotflow"):
    """Record ``program argv...`` as the command line of the outputs written inside the block; the previous value comes back on leaving.

    Parameters
    ----------
    argv : sequence of str
        The arguments after the program name.
    program : str
        The program's name, first in the recorded line.

    Examples
    --------
    >>> with recorded(["check", "a.csv", "b.csv"]):
    ...     print(command())
    rotflow check a.csv b.csv
    >>> command()
    'python API'
    """
    global _command
    previous = _command
    _command = _one_line(shlex.join([program, *(str(a) for a in argv)]))
    try:
        yield
    finally:
        _command = previous


def set_command(text: str | None) -> None:
    """Set the recorded command line as given (a batch child takes its parent's), made one line; None forgets it."""
    global _command
    _command = None if text is None else _one_line(str(text))


def arrays() -> dict:
    """The ``.npz`` entries ``rotflow_version`` and ``rotflow_command``, 0-d unicode arrays (no pickles)."""
    import numpy as np

    return {VERSION_KEY: np.asarray(version()), COMMAND_KEY: np.asarray(command())}


def xml_comment() -> str:
    """:func:`line` as an XML comment's text: a ``-`` that would make ``--`` or end it, and ``<``, ``>``, ``&``,
    written ``\\x2d``, ``\\x3c``, ``\\x3e``, ``\\x26``, so a file name is never markup."""
    text = line().replace("&", "\\x26").replace("<", "\\x3c").replace(">", "\\x3e")
    return " " + re.sub(r"-(?=-|$)", r"\\x2d", text) + " "
