"""Closed-form bounds ``(V, M)`` on each vertex's speed and acceleration, for every flow class.

A chord on ``[a, b]`` strays from the path by at most ``M (b - a)^2 / 8``; straight line ``M = 0``, rotational
flow ``M = r theta^2``, aligned, key-frame and medial flows product-rule bounds (docs/collisions.md).
"""

from __future__ import annotations

import numpy as np

__all__ = ["motion_bounds", "breakpoints"]


def _helix(flow) -> tuple[np.ndarray, np.ndarray]:
    helix = flow._helix  # the flow's own coefficients (rotflow._kernels.helix.Helix)
    w = np.linalg.norm(helix.w, axis=-1)
    q = np.abs(helix.q)
    inv = np.abs(helix.inv_sin_q)
    rtheta = w * q * inv  # r * theta = |w| q / sin q
    h = np.linalg.norm(helix.u, axis=-1) if len(helix.u) else np.zeros_like(w)
    return np.hypot(rtheta, h), 2.0 * rtheta * q  # V, M = r theta^2 = (r theta) * 2q


def _aligned(flow) -> tuple[np.ndarray, np.ndarray]:
    v, m = motion_bounds(flow.inner)
    lam = abs(flow._log_scale)
    k = lam + abs(flow._angle)
    s_max = max(1.0, float(np.exp(flow._log_scale)))
    q = np.linalg.norm(flow._p0 - flow._c0, axis=-1) + v
    drift = float(np.linalg.norm(flow._c1 - flow._c0))
    return s_max * (k * q + v) + drift, s_max * (k * k * q + 2.0 * k * v + m)


def _keyframe(flow) -> tuple[np.ndarray, np.ndarray]:
    vs, ms = [], []
    for piece, a, b in zip(flow.pieces, flow.times, flow.times[1:]):  # one piece fewer than times
        v, m = motion_bounds(piece)
        vs.append(v / (b - a))
        ms.append(m / (b - a) ** 2)
    return np.max(vs, axis=0), np.max(ms, axis=0)


def motion_bounds(flow) -> tuple[np.ndarray, np.ndarray]:
    """Bounds ``(V, M)`` on each vertex's speed ``|x'(t)|`` and acceleration ``|x''(t)|``, t in [0, 1].

    Parameters
    ----------
    flow : RotationalFlow, StraightFlow, AlignedFlow, KeyframeFlow, or any object with a ``motion_bounds()`` method
        The flow whose vertex paths are bounded (an object's own ``motion_bounds()`` comes first).

    Returns
    -------
    V, M : ndarray, shape (n,)
        Per vertex bounds valid at every t (exact and constant for rotational and straight flows).

    Raises
    ------
    TypeError
        For a flow with no known bound (the detector cannot then be exact).

    Examples
    --------
    >>> import numpy as np
    >>> from rotflow import RotationalFlow, so2
    >>> flow = RotationalFlow([[1.0, 0.0]], np.eye(2), [[0.0, 1.0]], so2.matrix_from_angle(np.pi / 2))
    >>> v, m = motion_bounds(flow)
    >>> bool(np.isclose(v[0], np.pi / 2) and np.isclose(m[0], np.pi ** 2 / 4))
    True
    """
    from ..align import AlignedFlow
    from ..flow import RotationalFlow, StraightFlow
    from ..keyframes import KeyframeFlow

    own = getattr(flow, "motion_bounds", None)
    if callable(own):
        v, m = own()
        return np.asarray(v, dtype=np.float64), np.asarray(m, dtype=np.float64)
    if isinstance(flow, RotationalFlow):
        return _helix(flow)
    if isinstance(flow, StraightFlow):
        return np.linalg.norm(flow._p1 - flow._p0, axis=-1), np.zeros(flow.n_vertices)
    if isinstance(flow, AlignedFlow):
        return _aligned(flow)
    if isinstance(flow, KeyframeFlow):
        return _keyframe(flow)
    raise TypeError(
        f"{type(flow).__name__}: no bound on its paths' curvature is known, so a collision check could miss "
        "contacts between samples; give the class a motion_bounds() method returning (speed, acceleration) bounds"
    )


def breakpoints(flow) -> np.ndarray:
    """Times in (0, 1) where a flow's paths may bend abruptly (key times); no chord spans one.

    Parameters
    ----------
    flow : flow
        A flow with ``times`` (key-frame flows) or a ``breakpoints()`` method; any other flow has none.

    Examples
    --------
    >>> import numpy as np
    >>> from rotflow import RotationalFlow
    >>> breakpoints(RotationalFlow([[0.0, 0.0]], np.eye(2), [[1.0, 0.0]], np.eye(2))).tolist()
    []
    """
    times = getattr(flow, "times", None)
    if times is None:
        inner = getattr(flow, "breakpoints", None)
        return np.asarray(inner() if callable(inner) else [], dtype=np.float64)
    t = np.asarray(times, dtype=np.float64)
    return t[(t > 0) & (t < 1)]
