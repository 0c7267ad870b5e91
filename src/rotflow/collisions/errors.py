"""The error a repair raises, in a module of its own: :mod:`.repair` and :mod:`.construct` both raise it."""

from __future__ import annotations

__all__ = ["RepairError"]


class RepairError(RuntimeError):
    """No collision-free flow was found; ``report`` is the detector's verdict on the original.

    Parameters
    ----------
    message : str
        What was tried and why it failed.
    report : CollisionReport, optional
        The detector's verdict on the flow that was to be repaired.

    Examples
    --------
    >>> err = RepairError("repair: nothing worked")
    >>> isinstance(err, RuntimeError), str(err), err.report is None
    (True, 'repair: nothing worked', True)
    """

    def __init__(self, message: str, report=None):
        super().__init__(message)
        self.report = report
