"""Closed-form bounds on how far each vertex's path bends, for every flow class.

The exact detector (:mod:`rotflow.collisions.detect`) replaces each vertex's path over a short time
interval ``[a, b]`` by its chord, the straight segment from ``x(a)`` to ``x(b)`` run at constant
speed, and inflates the contact test by how far the path can stray from that chord. For a path with
``|x''(t)| <= M`` the interpolation error bound gives, at every ``t`` in ``[a, b]``::

    |x(t) - ((b - t) x(a) + (t - a) x(b)) / (b - a)| <= M (b - a)^2 / 8

so no contact between the sampled times can be missed, and halving an interval quarters the slack.
This module gives ``M`` (and a speed bound ``V``, ``|x'(t)| <= V``) per vertex, over t in [0, 1]:

* straight line: ``M = 0``, ``V = |x1 - x0|``;
* rotational flow (arc or helix of radius ``r`` turned by ``theta``, axial travel ``h``): the
  acceleration is centripetal, ``M = r theta^2``, and ``V = sqrt((r theta)^2 + h^2)``, both constant;
  with ``r = |w| / (2 |sin(theta / 2)|)`` (``w`` the chord's part normal to the axis), so
  ``M = |w| theta^2 / (2 |sin(theta/2)|)`` tends to 0 with theta and needs no centre;
* aligned flow ``s(t) R(t) (y(t) - c0) + c(t)``, ``s = e^{t lambda}``, ``R`` turning at rate
  ``alpha``, ``c`` linear: by the product rule, with ``k = |lambda| + alpha`` and
  ``|y - c0| <= Q = |x0 - c0| + V_y``: ``M <= s_max (k^2 Q + 2 k V_y + M_y)``;
* key-frame flow: each piece's bounds divided by its duration (squared for ``M``); the pieces' key
  times are break points the detector never bridges with one chord;
* medial flows (:mod:`rotflow.medial`): a spoke end ``x + l(t) E(t) u(t)`` with the hub ``x`` on its
  helix, ``l`` geometric (``l' = lambda l``), the frame turning at ``theta`` and ``u`` on its great
  circle at ``phi``: ``M <= M_hub + l_max (|lambda| + theta + phi)^2``.

A flow class of the user's own can provide ``motion_bounds()`` returning ``(V, M)``, each ``(n,)``.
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
    for piece, a, b in zip(flow.pieces, flow.times[:-1], flow.times[1:]):
        v, m = motion_bounds(piece)
        vs.append(v / (b - a))
        ms.append(m / (b - a) ** 2)
    return np.max(vs, axis=0), np.max(ms, axis=0)


def motion_bounds(flow) -> tuple[np.ndarray, np.ndarray]:
    """Bounds ``(V, M)`` on each vertex's speed ``|x'(t)|`` and acceleration ``|x''(t)|``, t in [0, 1].

    Parameters
    ----------
    flow : RotationalFlow, StraightFlow, AlignedFlow, KeyframeFlow, or any object with a ``motion_bounds()`` method
        The flow whose vertex paths are bounded. An object's own ``motion_bounds()`` is used
        first, whatever its class (the medial flows have one).

    Returns
    -------
    V, M : ndarray, shape (n,)
        Per vertex, bounds valid at every t in [0, 1] (formulas in the module docstring); for a
        rotational or straight flow they are the exact, constant speed and acceleration.

    Raises
    ------
    TypeError
        For a flow with no known bound (the detector cannot then be exact).

    Examples
    --------
    A quarter turn on the unit circle: speed pi/2, centripetal acceleration (pi/2)^2.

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
        A flow with a ``times`` attribute (key-frame flows: their key times), or with a
        ``breakpoints()`` method; any other flow has none.

    Returns
    -------
    ndarray, shape (k,)
        The key times strictly inside (0, 1), in the flow's order; empty for a smooth flow.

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
