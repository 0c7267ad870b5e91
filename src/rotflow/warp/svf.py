"""Batch operations on sampled maps: the exponential of a stationary velocity field, composition, evaluation.

The field of :class:`rotflow.warp.Warp` is a twist ``xi(y) = (omega, v)`` at every node of a regular
grid (velocity ``u(y) = omega x y + v``) and one far twist outside it. ``phi_t = exp(t u)`` is computed
by scaling and squaring: ``h = t / 2^N`` with the fewest halvings that move no node by more than
``max_step`` spacings; each node moved by its own screw ``exp(h xi(y)) y`` exactly (so a rigid field is
exact at every step); then ``N`` squarings ``phi_2h = phi_h o phi_h``, trilinear between nodes, the far
field's closed form outside. Points are inside when their grid coordinates lie in ``[0, n - 1]`` (to
:data:`rotflow._kernels.warp.INSIDE_TOL`). The kernels are :mod:`rotflow._kernels.warp`.
"""

from __future__ import annotations

import numpy as np

from .._kernels import warp as _k
from .. import se
from .grid import FieldGrid

__all__: list[str] = []  # the warp's machinery, not public API


def far_matrix(twist, t: float) -> np.ndarray:
    """The homogeneous 4x4 matrix ``[[R, x], [0, 1]]`` of ``exp(t xi)`` for one twist ``(omega, v)``."""
    xi = np.asarray(twist, dtype=np.float64).reshape(6) * float(t)
    r, x = se.exp(xi)
    m = np.eye(4)
    m[:3, :3], m[:3, 3] = r, x
    return m


def halvings(twists, origin, spacing, t: float, max_step: float = 0.25) -> int:
    """The number ``N`` of halvings of ``t`` after which the step moves no node by more than ``max_step``
    times the smallest spacing; refused when the field is not finite.
    """
    speed = _k.max_speed(np.asarray(origin, np.float64), np.asarray(spacing, np.float64), twists)
    step = max_step * float(np.min(spacing))
    motion = abs(float(t)) * speed
    if not np.isfinite(motion):
        raise ValueError("the velocity field is not finite")
    return 0 if motion <= step else int(np.ceil(np.log2(motion / step)))


def screw_step(origin, spacing, twists, far_twist, h: float) -> FieldGrid:
    """``phi_h(y) = exp(h xi(y)) y`` at every node (each node moved by its own screw), far ``exp(h xi_far)``."""
    origin = np.asarray(origin, dtype=np.float64)
    spacing = np.asarray(spacing, dtype=np.float64)
    tw = np.ascontiguousarray(twists, dtype=np.float64)
    out = np.empty(tw.shape[:3] + (3,))
    _k.screw_step(origin, spacing, tw, float(h), out)
    return FieldGrid(origin, spacing, out, far_matrix(far_twist, h))


def compose(outer: FieldGrid, inner: FieldGrid) -> FieldGrid:
    """``outer o inner`` (``inner`` first) on ``inner``'s nodes: displacement ``d_inner(y) + d_outer(y + d_inner(y))``,
    far ``outer.far @ inner.far``.
    """
    values = np.empty(inner.values.shape)
    _k.compose(np.asarray(outer.origin, np.float64), np.asarray(outer.spacing, np.float64),
               np.ascontiguousarray(outer.values, np.float64), np.asarray(outer.far, np.float64),
               np.asarray(inner.origin, np.float64), np.asarray(inner.spacing, np.float64),
               np.ascontiguousarray(inner.values, np.float64), values)
    return FieldGrid(inner.origin, inner.spacing, values, np.asarray(outer.far) @ np.asarray(inner.far))


def evaluate(field: FieldGrid, points) -> np.ndarray:
    """``phi(points)`` for points ``(..., 3)``: trilinear displacement inside the grid, ``field.far`` outside."""
    p = np.asarray(points, dtype=np.float64)
    flat = np.ascontiguousarray(p.reshape(-1, 3))
    out = np.empty_like(flat)
    _k.evaluate(np.asarray(field.origin, np.float64), np.asarray(field.spacing, np.float64),
                np.ascontiguousarray(field.values, np.float64), np.asarray(field.far, np.float64), flat, out)
    return out.reshape(p.shape)


def exponential(origin, spacing, twists, far_twist, t: float, *, max_step: float = 0.25) -> FieldGrid:
    """``phi_t = exp(t u)`` of the stationary field by scaling and squaring (see the module); negative
    ``t`` gives the inverse; the far part is the closed form, not the squarings' product.
    """
    n = halvings(twists, origin, spacing, t, max_step)
    g = screw_step(origin, spacing, twists, far_twist, float(t) / 2.0**n)
    for _ in range(n):
        g = compose(g, g)
    g = g._replace(far=far_matrix(far_twist, t))  # the closed form, not the product of the squarings
    return g
