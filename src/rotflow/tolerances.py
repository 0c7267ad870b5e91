"""Named numerical tolerances, each with its reason beside it."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["Tolerances", "TOL"]


@dataclass(frozen=True)
class Tolerances:
    """Named tolerances used across rotflow (dimensionless unless stated).

    Attributes
    ----------
    frame_orthonormal : float
        Largest ``|E^T E - I|`` of a given frame: accepts float32 rounding (~1e-7), refuses wrong frames.
    symmetric_log_cos : float
        Below this ``cos(phi)`` the axis is read from the symmetric part (the skew part vanishes at pi).
    near_pi : float
        ``axis_sign="consistent"``: angles this near pi follow their neighbours (the scatter of ~180 degree turns).
    half_turn_skew : float
        A skew part below this is a half turn up to rounding; the axis gets the canonical sign.
    canonical_component : float
        Axis components below this are ignored when choosing the canonical sign at a half turn.
    tiny_half_angle : float
        Lower clamp of ``q`` in ``sin(t q) / sin(q)``: the 0/0 at angle 0 becomes ``t`` without a branch.
    collapse : float
        Below this fraction of its initial size an element is folded (above the rounding of a line through one spot).
    degenerate_singular : float
        Second over first singular value below this: the neighbourhood spans a line (3D rotation not unique).
    degenerate_length : float
        Vectors shorter than this fraction of the shape's size are zero.
    contact : float
        Elements closer than this fraction of the shapes' size touch (the detector's default ``tol``).
    contact_time : float
        Accuracy of the detector's lower bound of the first contact time.
    chord_slack : float
        The detector's chords keep a point within this fraction of the median edge of its path.
    even_step : float
        Times this near (relative) ``t_0 + k step`` are evenly spaced and evaluated incrementally.
    near_parallel : float
        Unit vectors with a shorter cross product are parallel for the spoke geodesics (axis chosen perpendicular).
    parallel_segments : float
        Relative ``|d1|^2 |d2|^2 - (d1 . d2)^2`` below this makes two segments parallel for their distance.
    time_snap : float
        A chord end this close (relative) to its piece's end is moved onto it, so no sliver is unchecked.
    unit_length : float
        Spoke directions this close to unit length are kept bit for bit (files read back unchanged).
    stored_twice : float
        Relative agreement of a value a medial file stores twice: accepts float32 and text rounding.
    horn_gap : float
        Horn's quaternion fit is used from this eigen-gap figure (error ~1e-16 / gap, at most 1.1e-12); below it the SVD.
    permutation_tie : float
        A permuted group statistic within this fraction of its scale of the observed one counts as reaching it
        (a relabelling that swaps two groups of equal size sums the same distances in another order).
    symmetric_matrix : float
        Largest ``|D - D^T|`` of a distance matrix, as a fraction of its largest entry (a matrix written as text and
        read back keeps 17 digits; a matrix of the wrong layout is far from symmetric).

    Examples
    --------
    >>> from rotflow import TOL, Tolerances
    >>> TOL.frame_orthonormal
    1e-06
    >>> Tolerances(frame_orthonormal=1e-4).frame_orthonormal  # a looser copy for float16 data
    0.0001
    """

    frame_orthonormal: float = 1e-6
    symmetric_log_cos: float = 0.0
    near_pi: float = np.pi / 4
    half_turn_skew: float = 1e-12
    canonical_component: float = 1e-9
    tiny_half_angle: float = 1e-150
    collapse: float = 1e-9
    degenerate_singular: float = 1e-10
    degenerate_length: float = 1e-12
    contact: float = 1e-9
    contact_time: float = 1e-9
    chord_slack: float = 1.0 / 16.0
    even_step: float = 1e-12
    near_parallel: float = 1e-15
    parallel_segments: float = 1e-14
    time_snap: float = 1e-12
    unit_length: float = 1e-12
    stored_twice: float = 1e-9
    horn_gap: float = 1e-4
    permutation_tie: float = 1e-10
    symmetric_matrix: float = 1e-9


TOL = Tolerances()
