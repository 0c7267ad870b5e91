"""Notes to the user: what rotflow wants said about a result that is written but not all it could be.

A note is a warning of the category :class:`Note`: the library raises it with :func:`warnings.warn`
(so Python code can filter, record or escalate it), and the command line prints each one on stderr
as ``rotflow: note: ...`` while keeping every third-party warning off the terminal.
"""

from __future__ import annotations

import warnings

__all__ = ["Note", "note"]


class Note(UserWarning):
    """A note about an output (a format that cannot keep the vertex correspondence, arrays dropped).

    Examples
    --------
    >>> import warnings
    >>> with warnings.catch_warnings(record=True) as caught:
    ...     warnings.simplefilter("always")
    ...     note("out.stl: STL keeps no shared vertices")
    >>> caught[0].category is Note, str(caught[0].message)
    (True, 'out.stl: STL keeps no shared vertices')
    """


def note(message: str) -> None:
    """Raise a :class:`Note` with ``message`` (one line, naming the file it is about).

    Parameters
    ----------
    message : str
        The note.

    Examples
    --------
    >>> import warnings
    >>> with warnings.catch_warnings(record=True) as caught:
    ...     warnings.simplefilter("always")
    ...     note("frames/: the point data 'Colors' was not written")
    >>> len(caught)
    1
    """
    warnings.warn(Note(message), stacklevel=2)
