"""Batch operations on sampled maps: the exponential of a stationary velocity field, composition, evaluation.

The stationary field of :class:`rotflow.warp.Warp` is held as a TWIST at every node of a regular grid:
``xi(y) = (omega(y), v(y))`` (scipy's exp-coordinate layout, rotation vector first), whose velocity at
the node is ``u(y) = omega(y) x y + v(y)`` (world coordinates, the shapes' units), and one far twist
used outside the grid. Its exponential ``phi_t = exp(t u)`` is computed by scaling and squaring:

1. ``h = t / 2^N`` with ``N`` the least number of halvings for which ``max |h u|`` over the nodes is
   at most ``max_step`` grid spacings (:func:`halvings`);
2. ``phi_h(y) = exp(h xi(y)) y`` at each node: the node's own screw, exactly (:func:`screw_step`), so
   that a field whose twist is the same everywhere (a rigid motion) is exact at every step;
3. ``N`` squarings ``phi_2h = phi_h o phi_h`` (:func:`compose`), the displacement between nodes
   trilinear (exact for affine maps), the far field's closed form ``exp(h xi_far)`` outside.

Compositions and evaluations keep to the :class:`~rotflow.warp.FieldGrid` conventions: node
``(i, j, k)`` at ``origin + (i, j, k) * spacing``; a point is inside when its grid coordinates lie in
``[0, n - 1]`` on every axis (to :data:`rotflow._kernels.warp.INSIDE_TOL` grid units), and maps
through ``far`` otherwise. The work is done by :mod:`rotflow._kernels.warp` (numba, or the numpy
reference under ``ROTFLOW_KERNELS=numpy``).
"""

from __future__ import annotations

import numpy as np

from .._kernels import warp as _k
from .. import se
from .grid import FieldGrid

__all__ = ["far_matrix", "halvings", "screw_step", "compose", "evaluate", "exponential"]


def far_matrix(twist, t: float) -> np.ndarray:
    """The homogeneous 4x4 matrix of ``exp(t xi)`` for one twist ``xi``.

    Parameters
    ----------
    twist : array_like, shape (6,)
        ``(omega, v)``, rotation vector first.
    t : float
        The time (scale of the twist).

    Returns
    -------
    ndarray, shape (4, 4)
        ``[[R, x], [0, 1]]`` acting on columns.

    Examples
    --------
    >>> import numpy as np
    >>> far_matrix([0.0, 0.0, 0.0, 1.0, 2.0, 3.0], 0.5)[:3, 3].tolist()
    [0.5, 1.0, 1.5]
    """
    xi = np.asarray(twist, dtype=np.float64).reshape(6) * float(t)
    r, x = se.exp(xi)
    m = np.eye(4)
    m[:3, :3], m[:3, 3] = r, x
    return m


def halvings(twists, origin, spacing, t: float, max_step: float = 0.25) -> int:
    """The number ``N`` of halvings of ``t`` after which the step moves no node by more than ``max_step`` spacings.

    Parameters
    ----------
    twists : ndarray, shape (nx, ny, nz, 6)
        The field's twists at the nodes.
    origin, spacing : array_like, shape (3,)
        The grid.
    t : float
        The time of the exponential.
    max_step : float
        The largest displacement of the first step, in units of the smallest spacing.

    Returns
    -------
    int

    Examples
    --------
    >>> import numpy as np
    >>> tw = np.zeros((2, 2, 2, 6)); tw[..., 3] = 1.0  # a unit translation along x
    >>> halvings(tw, np.zeros(3), np.full(3, 0.5), 1.0)  # 1 / 2^3 <= 0.25 * 0.5
    3
    """
    speed = _k.max_speed(np.asarray(origin, np.float64), np.asarray(spacing, np.float64), twists)
    step = max_step * float(np.min(spacing))
    motion = abs(float(t)) * speed
    if not np.isfinite(motion):
        raise ValueError("the velocity field is not finite")
    if motion <= step:
        return 0
    return int(np.ceil(np.log2(motion / step)))


def screw_step(origin, spacing, twists, far_twist, h: float) -> FieldGrid:
    """``phi_h(y) = exp(h xi(y)) y`` at every node: each node moved by its own screw over time ``h``.

    Parameters
    ----------
    origin, spacing : array_like, shape (3,)
        The grid.
    twists : ndarray, shape (nx, ny, nz, 6)
        The field's twists at the nodes.
    far_twist : array_like, shape (6,)
        The twist outside the grid.
    h : float
        The time step.

    Returns
    -------
    FieldGrid

    Examples
    --------
    >>> import numpy as np
    >>> tw = np.zeros((2, 2, 2, 6)); tw[..., 2] = np.pi  # a half turn about z through the origin
    >>> g = screw_step(np.zeros(3), np.ones(3), tw, tw[0, 0, 0], 1.0)
    >>> (g.node(1, 0, 0) + g.values[1, 0, 0]).round(12).tolist()
    [-1.0, 0.0, 0.0]
    """
    origin = np.asarray(origin, dtype=np.float64)
    spacing = np.asarray(spacing, dtype=np.float64)
    tw = np.ascontiguousarray(twists, dtype=np.float64)
    out = np.empty(tw.shape[:3] + (3,))
    _k.screw_step(origin, spacing, tw, float(h), out)
    return FieldGrid(origin, spacing, out, far_matrix(far_twist, h))


def compose(outer: FieldGrid, inner: FieldGrid) -> FieldGrid:
    """``outer o inner`` (``inner`` applied first) on ``inner``'s nodes.

    Parameters
    ----------
    outer, inner : FieldGrid
        Two maps; ``inner``'s nodes are where the result is sampled (usually both share them).

    Returns
    -------
    FieldGrid
        Displacement ``d_inner(y) + d_outer(y + d_inner(y))``, far ``outer.far @ inner.far``.

    Examples
    --------
    >>> import numpy as np
    >>> shift = np.zeros((2, 2, 2, 3)); shift[..., 0] = 0.25
    >>> far = np.eye(4); far[0, 3] = 0.25
    >>> g = FieldGrid(np.zeros(3), np.ones(3), shift, far)
    >>> gg = compose(g, g)
    >>> float(gg.values[..., 0].min()), float(gg.far[0, 3])
    (0.5, 0.5)
    """
    values = np.empty(inner.values.shape)
    _k.compose(np.asarray(outer.origin, np.float64), np.asarray(outer.spacing, np.float64),
               np.ascontiguousarray(outer.values, np.float64), np.asarray(outer.far, np.float64),
               np.asarray(inner.origin, np.float64), np.asarray(inner.spacing, np.float64),
               np.ascontiguousarray(inner.values, np.float64), values)
    return FieldGrid(inner.origin, inner.spacing, values, np.asarray(outer.far) @ np.asarray(inner.far))


def evaluate(field: FieldGrid, points) -> np.ndarray:
    """``phi(points)``: trilinear displacement inside the grid, ``field.far`` outside.

    Parameters
    ----------
    field : FieldGrid
        The map.
    points : array_like, shape (..., 3)
        World points.

    Returns
    -------
    ndarray, shape (..., 3)

    Examples
    --------
    >>> import numpy as np
    >>> d = np.zeros((2, 2, 2, 3)); d[1, :, :, 0] = 1.0  # x displaced by x (inside), identity outside
    >>> evaluate(FieldGrid(np.zeros(3), np.ones(3), d, np.eye(4)), [[0.5, 0.5, 0.5], [3.0, 0.0, 0.0]]).tolist()
    [[1.0, 0.5, 0.5], [3.0, 0.0, 0.0]]
    """
    p = np.asarray(points, dtype=np.float64)
    flat = np.ascontiguousarray(p.reshape(-1, 3))
    out = np.empty_like(flat)
    _k.evaluate(np.asarray(field.origin, np.float64), np.asarray(field.spacing, np.float64),
                np.ascontiguousarray(field.values, np.float64), np.asarray(field.far, np.float64), flat, out)
    return out.reshape(p.shape)


def exponential(origin, spacing, twists, far_twist, t: float, *, max_step: float = 0.25) -> FieldGrid:
    """``phi_t = exp(t u)`` of the stationary field by scaling and squaring (see the module).

    Parameters
    ----------
    origin, spacing : array_like, shape (3,)
        The grid.
    twists : ndarray, shape (nx, ny, nz, 6)
        The field's twists at the nodes.
    far_twist : array_like, shape (6,)
        The twist outside the grid.
    t : float
        The time; negative times give the inverse map ``phi_{-t} = phi_t^-1``.
    max_step : float
        The first step's largest displacement, in spacings (:func:`halvings`).

    Returns
    -------
    FieldGrid

    Examples
    --------
    >>> import numpy as np
    >>> tw = np.zeros((3, 3, 3, 6)); tw[..., 2] = 1.0  # unit angular speed about z
    >>> g = exponential(np.full(3, -1.0), np.ones(3), tw, tw[0, 0, 0], np.pi / 2)
    >>> (g.node(2, 1, 1) + g.values[2, 1, 1]).round(9).tolist()  # (1, 0, 0) turned a quarter
    [0.0, 1.0, 0.0]
    """
    n = halvings(twists, origin, spacing, t, max_step)
    g = screw_step(origin, spacing, twists, far_twist, float(t) / 2.0**n)
    for _ in range(n):
        g = compose(g, g)
    g = g._replace(far=far_matrix(far_twist, t))  # the closed form, not the product of the squarings
    return g
