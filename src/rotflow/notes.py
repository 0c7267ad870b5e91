"""Notes to the user about a result that is written but not all it could be.

A note is a :class:`Note` warning (Python code can filter or escalate it); the command line prints
it on stderr as ``rotflow: note: ...``. Counts are said through :func:`plural`.
"""

from __future__ import annotations

import warnings

__all__ = ["Note", "note", "plural"]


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
    """Warn with a :class:`Note` carrying ``message`` (one line, naming the file it is about).

    Parameters
    ----------
    message : str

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


_IRREGULAR = {"vertex": "vertices", "index": "indices", "matrix": "matrices", "axis": "axes"}


def plural(n, noun: str, many: str | None = None) -> str:
    """``n`` and ``noun`` in plain grammar: "1 time", "3 times", "2 vertices".

    Parameters
    ----------
    n : int
    noun : str
        The singular; of several words the last is made plural.
    many : str, optional
        The plural where the rule (-s, -es, -ies, vertex, index, matrix, axis) does not give it.

    Examples
    --------
    >>> plural(1, "time"), plural(3, "time"), plural(0, "mesh"), plural(2, "vertex"), plural(2, "point set")
    ('1 time', '3 times', '0 meshes', '2 vertices', '2 point sets')
    >>> plural(1, "iteration"), plural(5, "iteration"), plural(2, "datum", "data")
    ('1 iteration', '5 iterations', '2 data')
    """
    if n == 1:
        return f"{n} {noun}"
    if many is None:
        head, _, last = noun.rpartition(" ")
        if last in _IRREGULAR:
            last = _IRREGULAR[last]
        elif last.endswith(("s", "x", "ch", "sh")):
            last += "es"
        elif last.endswith("y") and last[-2:-1] not in ("a", "e", "i", "o", "u", ""):
            last = last[:-1] + "ies"
        else:
            last += "s"
        many = f"{head} {last}" if head else last
    return f"{n} {many}"
