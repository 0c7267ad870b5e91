"""Named numerical tolerances, in one place.

Every threshold the library uses is a field of :class:`Tolerances` with the reason beside it, so that
a reader can see at once which numbers decide a branch and why.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["Tolerances", "TOL"]


@dataclass(frozen=True)
class Tolerances:
    """Named tolerances used across rotflow (all dimensionless unless stated).

    Attributes
    ----------
    frame_orthonormal : float
        Largest entry of ``|E^T E - I|`` accepted for a given frame. Frames read from float32 files
        (VTK point data, GIfTI) are orthonormal only to about 1e-7, so 1e-6 accepts them while still
        rejecting frames that are wrong rather than rounded.
    symmetric_log_cos : float
        Below this value of ``cos(phi)`` (angles past 90 degrees) the rotation axis is read from the
        symmetric part ``(R + R^T)/2 - cos(phi) I = (1 - cos phi) z z^T`` instead of the skew part,
        whose magnitude ``sin(phi)`` vanishes at pi and leaves the axis undetermined there.
    near_pi : float
        In the ``axis_sign="consistent"`` mode, vertices whose angle is within this many radians of pi
        are treated as having an ambiguous turning direction and are made to agree with their
        connected neighbours. pi/4 covers the scatter of per-vertex rotations seen on meshes turned by
        about 180 degrees while leaving clearly-determined rotations (below 135 degrees) alone.
    half_turn_skew : float
        A rotation whose skew part ``sin(phi)`` is below this is a half turn up to rounding: the sign
        of that skew part is noise (1e-16 for a rotation built from float64 frames), so the axis gets
        the canonical sign instead. 1e-12 is far above float64 rounding of products of unit frames and
        far below any rotation a user could mean to be short of pi.
    canonical_component : float
        Axis components below this magnitude are ignored when choosing the canonical sign of an axis
        at a half turn (so rounding of a zero component cannot flip the choice).
    tiny_half_angle : float
        Half angles are clamped from below to this value before ``sin(t q) / sin(q)`` is evaluated.
        The ratio is exact (to rounding) for every q != 0 because sin keeps full relative accuracy at
        small arguments; clamping q = 0 to 1e-150 turns the 0/0 at angle 0 into ``t`` with an error
        of order 1e-150 relative, far below double precision, so no branch is needed.
    collapse : float
        An element (segment, triangle) whose length or area shrinks below this fraction of its size
        at t = 0 counts as folded (collapsed): 1e-9 is far below any visible shrinking and far above
        the rounding left when a straight-line path passes every point through the same spot.
    degenerate_singular : float
        A neighbourhood whose second singular value (of its cross-covariance) is below this fraction
        of the first spans a line, and its best-fit 3D rotation is not unique.
    degenerate_length : float
        Vectors shorter than this fraction of the shape's size (tangents, normals, spoke differences)
        are treated as zero.
    contact : float
        Two elements closer than this fraction of the shapes' size touch (the collision detector's
        default ``tol``): far above the rounding of positions on arcs and helices (1e-15 relative),
        far below any gap a user could see or a mesh could mean.
    contact_time : float
        How exactly the detector pins the first contact time t* (it reports a lower bound within this).
    even_step : float
        Times count as evenly spaced (and are evaluated incrementally, see
        :mod:`rotflow._kernels.helix`) when each lies within this fraction of the times' magnitude
        from ``t_0 + k step``: far above the rounding of ``np.linspace`` of any length (a few eps),
        and an error in the time that small moves a point by as little as the incremental evaluation
        itself does.
    near_parallel : float
        Two unit vectors whose cross product is shorter than this are parallel (or opposite) for the
        spoke geodesics of the medial flows: the rotation axis is then chosen perpendicular instead of
        read from the cross product, which is rounding noise there (about 1e-16).
    chord_slack : float
        The detector cuts the path into chords short enough that a point strays at most this fraction
        of the median edge from its chord: small against the gaps between non-adjacent elements (few
        pairs to refine), large enough that a big turn needs few chords.

    parallel_segments : float
        Two segments whose ``|d1|^2 |d2|^2 - (d1 . d2)^2`` is below this fraction of ``|d1|^2 |d2|^2``
        are parallel for the segment-segment distance (the closest point on the first is then taken
        at its start): the relative rounding of that difference is a few eps, 1e-14 is above it.
    time_snap : float
        A chord end within this fraction of its piece from the piece's end is moved onto it (the
        detector never leaves a sliver of a piece unchecked because of rounding in ``t + step``).
    unit_length : float
        Spoke directions whose length is within this of 1 are kept as given (bit for bit) rather
        than divided by their length, so files written by rotflow read back unchanged.

    horn_gap : float
        Horn's quaternion fit of a neighbourhood rotation is taken where the gap figure of its 4 x 4
        eigenproblem (a lower bound of the gap between its two largest eigenvalues relative to
        ``|M|_F``, see :mod:`rotflow._kernels.fit`) is at least this: there it equals the
        det-corrected SVD to about ``1e-16 / gap`` (measured: at most 1.1e-12 over random, planar,
        anisotropic, near-half-turn and reflected neighbourhoods); below it the SVD decides.
    stored_twice : float
        A value a medial file stores twice (an atom's hub as the base of both its up and down spokes;
        a classic m-rep's one radius as both spoke lengths) must agree with itself to this fraction
        of its magnitude (plus this much absolutely): files written in text keep 15-17 digits, and
        programs that wrote them in float32 keep 7, so 1e-9 accepts honest rounding of float64 and
        refuses a file whose two copies really differ.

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


TOL = Tolerances()
