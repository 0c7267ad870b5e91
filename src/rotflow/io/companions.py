"""Companion files: the pictures rotflow writes beside an output the user named, and how it knows them.

A command that writes ``D.csv`` also writes ``D.png`` and ``D-embedding.png`` beside it. The user
named only ``D.csv``: ``--force`` is consent to replace that file and rotflow's own companions, not
a picture of the user's that happens to have a companion's name. So a companion that exists is
replaced only with ``--force`` and only if rotflow wrote it; a file of the user's there is refused
even with ``--force``, naming it. rotflow marks the PNGs it writes with a ``tEXt`` chunk
(keyword :data:`PNG_KEY`, the version as its text), which viewers ignore and any PNG reader keeps.
"""

from __future__ import annotations

import os
import stat
import struct
import zlib
from pathlib import Path

from .atomic import OutputError, check_output

__all__ = ["PNG_KEY", "mark_png", "png_is_ours", "check_companion"]

#: The keyword of the tEXt chunk that marks a PNG rotflow wrote.
PNG_KEY = "rotflow-output"
_SIGNATURE = b"\x89PNG\r\n\x1a\n"
_MAX_CHUNKS = 4096  # a marked PNG has it right after IHDR; never walk a huge file


def _chunk(kind: bytes, data: bytes) -> bytes:
    return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF)


def mark_png(path) -> None:
    """Mark the PNG at ``path`` (a temporary being written) as rotflow's: a tEXt chunk after IHDR.

    Parameters
    ----------
    path : str or path-like
        A PNG file; rewritten in place with the mark.

    Raises
    ------
    ValueError
        If the file is not a PNG.

    Examples
    --------
    >>> import tempfile
    >>> from rotflow.drawing import pyplot, save_figure
    >>> with tempfile.TemporaryDirectory() as d:
    ...     p = Path(d) / "x.png"
    ...     save_figure(pyplot().figure(figsize=(1, 1)), p, dpi=10)
    ...     before = png_is_ours(p)
    ...     mark_png(p)
    ...     print(before, png_is_ours(p))
    False True
    """
    from .. import __version__

    p = Path(path)
    data = p.read_bytes()
    if data[:8] != _SIGNATURE or data[12:16] != b"IHDR":
        raise ValueError(f"{p}: not a PNG")
    end = 8 + 12 + struct.unpack(">I", data[8:12])[0]
    text = PNG_KEY.encode("latin-1") + b"\0" + f"rotflow {__version__}".encode("latin-1")
    p.write_bytes(data[:end] + _chunk(b"tEXt", text) + data[end:])


def png_is_ours(path) -> bool:
    """Whether ``path`` is a regular PNG file carrying rotflow's mark (see :func:`mark_png`).

    Parameters
    ----------
    path : str or path-like
        The file (a missing file, a folder or a special file is not ours).

    Returns
    -------
    bool

    Examples
    --------
    >>> import tempfile
    >>> with tempfile.TemporaryDirectory() as d:
    ...     p = Path(d) / "x.png"
    ...     _ = p.write_bytes(b"not a picture")
    ...     print(png_is_ours(p), png_is_ours(Path(d) / "missing.png"))
    False False
    """
    try:
        if not stat.S_ISREG(os.stat(path).st_mode):
            return False
        with open(path, "rb") as fh:
            if fh.read(8) != _SIGNATURE:
                return False
            for _ in range(_MAX_CHUNKS):
                head = fh.read(8)
                if len(head) < 8:
                    return False
                size, kind = struct.unpack(">I", head[:4])[0], head[4:]
                if kind == b"tEXt" and size < 4096 and fh.read(size).split(b"\0", 1)[0] == PNG_KEY.encode():
                    return True
                if kind in (b"IDAT", b"IEND"):  # the mark comes before the image data
                    return False
                if kind != b"tEXt" or size >= 4096:
                    fh.seek(size, os.SEEK_CUR)
                fh.seek(4, os.SEEK_CUR)  # the CRC
    except OSError:
        return False
    return False


def check_companion(path, *, of, force: bool, inputs=()) -> Path:
    """Raise OutputError unless the companion ``path`` of the output ``of`` may be written.

    As :func:`rotflow.io.check_output`, and a companion that exists must also be rotflow's own
    (a marked PNG): a file of the user's is refused even with ``force``, naming it.

    Parameters
    ----------
    path : str or path-like
        The companion (a picture beside the output).
    of : str or path-like
        The output the user named, for the message.
    force : bool
        Whether the run may replace existing outputs (``--force``).
    inputs : iterable of str or path-like
        The run's inputs, never written.

    Returns
    -------
    Path
        ``path``, as a Path.

    Raises
    ------
    rotflow.io.OutputError
        As :func:`rotflow.io.check_output`, or when the companion exists and rotflow did not write it.

    Examples
    --------
    >>> import tempfile
    >>> with tempfile.TemporaryDirectory() as d:
    ...     mine = Path(d) / "D.png"
    ...     _ = mine.write_bytes(b"my own picture")
    ...     try:
    ...         check_companion(mine, of=Path(d) / "D.csv", force=True)
    ...     except OutputError as exc:
    ...         print(str(exc).split(": ", 1)[1])
    exists and rotflow did not write it (it is the name of D.csv's picture); rotflow does not replace it, even with --force: move it away or choose another output name
    """
    p = check_output(path, force=force, inputs=inputs, folder=False)
    if os.path.lexists(p) and not png_is_ours(p):
        raise OutputError(f"{p}: exists and rotflow did not write it (it is the name of {Path(of).name}'s picture); "
                          "rotflow does not replace it, even with --force: move it away or choose another output name")
    return p
