"""Times and endpoints for every flow: the user's data bit for bit at exactly t = 0 and 1 (``Times.pin``), and
evenly spaced times carrying their step for the incremental kernels."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ._checks import as_times
from .tolerances import TOL

__all__ = ["Times", "times_of", "step_of", "pin_ends", "which_end", "check_chunk"]


def step_of(flat: np.ndarray) -> float | None:
    """The common step of times ``(T,)``, T >= 3, each within ``TOL.even_step * max(|t_0|, |t_-1|)`` of ``t_0 + k step``
    (the time error of the incremental evaluation); None if they are not evenly spaced."""
    if flat.ndim != 1 or len(flat) < 3:
        return None
    step = (flat[-1] - flat[0]) / (len(flat) - 1)
    if step == 0:
        return None
    scale = max(abs(flat[0]), abs(flat[-1]))
    ideal = flat[0] + step * np.arange(len(flat))
    return float(step) if np.all(np.abs(flat - ideal) <= TOL.even_step * scale) else None


def pin_ends(flat: np.ndarray, out: np.ndarray, at0, at1) -> np.ndarray:
    """Write ``at0`` where t == 0 and ``at1`` where t == 1 into ``out`` ``(T, ...)``; return it."""
    out[flat == 0.0] = at0
    out[flat == 1.0] = at1
    return out


def check_chunk(chunk) -> int:
    """``chunk`` (times evaluated together) as a positive int, or a ValueError naming it."""
    if isinstance(chunk, bool) or not isinstance(chunk, (int, np.integer)) or chunk < 1:
        raise ValueError(f"chunk: expected a positive number of times, got {chunk!r}")
    return int(chunk)


def which_end(t: float) -> int | None:
    """0 or 1 when the float ``t`` is exactly that end, else None (for flows of whole models)."""
    return 0 if t == 0.0 else 1 if t == 1.0 else None


class Times(NamedTuple):
    """Validated times: ``flat`` ``(T,)``, whether the input was a float, and the even step or None."""

    flat: np.ndarray
    scalar: bool
    step: float | None

    def shaped(self, out: np.ndarray) -> np.ndarray:
        """``out`` ``(T, ...)`` without its time axis when the input was a float."""
        return out[0] if self.scalar else out

    def pin(self, out: np.ndarray, at0, at1) -> np.ndarray:
        """:func:`pin_ends` at these times."""
        return pin_ends(self.flat, out, at0, at1)


def times_of(t) -> Times:
    """Validate ``t`` (a float or ``(T,)``, finite) into :class:`Times`."""
    arr, scalar = as_times(t)
    flat = np.atleast_1d(arr)
    return Times(flat, scalar, step_of(flat))
