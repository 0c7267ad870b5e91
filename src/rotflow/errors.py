"""The error of bad user input, shared by the readers' option checks (``io``) and the application (``cli``)."""

from __future__ import annotations

__all__ = ["InputError"]


class InputError(ValueError):
    """A problem with the user's input (an option or a file), reported as one line and exit code 2.

    A :class:`ValueError`, so that callers catching bad input in general catch it too; the message
    names the option or file at fault.

    Examples
    --------
    >>> try:
    ...     raise InputError("--steps: expected 2 to 100000, got 1")
    ... except ValueError as err:
    ...     print(err)
    --steps: expected 2 to 100000, got 1
    """
