"""Built-in example pairs: the shapes ``rotflow demo`` runs on, generated in code (no files needed)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import shapes
from .so3 import matrix_from_axis_angle

__all__ = ["ExamplePair", "example_pairs", "articulated_pair", "bent_plate_pair"]


@dataclass(frozen=True)
class ExamplePair:
    """Two corresponding shapes for ``rotflow demo``.

    Attributes
    ----------
    name : str
        The demo's output folder.
    description : str
    points0, points1 : ndarray, shape (n, d)
        A closed curve (d = 2) or a mesh (d = 3).
    faces : ndarray of int, shape (m, 3), optional

    Examples
    --------
    >>> import numpy as np
    >>> pair = ExamplePair("tiny", "a segment moved by one", np.zeros((2, 2)), np.ones((2, 2)))
    >>> pair.name, pair.points1.shape, pair.faces is None
    ('tiny', (2, 2), True)
    """

    name: str
    description: str
    points0: np.ndarray
    points1: np.ndarray
    faces: np.ndarray | None = None


def example_pairs() -> list[ExamplePair]:
    """The demo's four pairs, built anew: a 2D similarity, bent ellipses, a congruent 3D pair turned 160 degrees, bent surfaces.

    Examples
    --------
    >>> pairs = example_pairs()
    >>> [p.name for p in pairs]
    ['similar-2d', 'bent-ellipse-2d', 'congruent-3d', 'bent-surface-3d']
    >>> pairs[2].points0.shape, pairs[2].faces.shape
    ((642, 3), (1280, 3))
    """
    blad = shapes.bladder(80)
    similar = shapes.similarity_2d(blad, angle=2.2, scale=1.6, translation=(3.0, 1.5))
    e = shapes.ellipse(80, 2.0, 0.8)
    bent0, bent1 = shapes.bend(e, 0.45), shapes.bend(e, -0.45) + [0.3, 0.2]
    surf, faces = shapes.ellipsoid((2.0, 1.0, 0.6), 3)
    r = matrix_from_axis_angle(np.array([1.0, 1.0, 0.5]) / 1.5, np.radians(160.0))
    congruent = surf @ r.T + [4.0, -1.0, 2.0]
    b0 = shapes.bend(surf, 0.4, axis=0, up=2)
    b1 = shapes.bend(surf * [1.1, 0.9, 1.0], -0.35, axis=0, up=2) @ matrix_from_axis_angle([0, 0, 1], 1.2).T
    return [
        ExamplePair("similar-2d", "a bladder-like contour and a similar copy (turned 126 deg, scaled 1.6)", blad, similar),
        ExamplePair("bent-ellipse-2d", "an ellipse bent one way, then the other (concave to convex)", bent0, bent1),
        ExamplePair("congruent-3d", "an ellipsoid and a congruent copy turned by 160 deg", surf, congruent, faces),
        ExamplePair("bent-surface-3d", "an ellipsoid bent one way and, stretched and turned, the other", b0, b1, faces),
    ]


def _revolution_faces(rings: int, around: int) -> np.ndarray:
    """Triangles of a surface of revolution: a pole, ``rings`` rings of ``around`` vertices, the other pole."""
    ring = lambda i: 1 + i * around  # noqa: E731
    last = 1 + rings * around
    j = np.arange(around)
    k = (j + 1) % around
    out = [np.c_[np.zeros(around, np.int64), ring(0) + k, ring(0) + j]]
    for i in range(rings - 1):
        a, b, c, d = ring(i) + j, ring(i) + k, ring(i + 1) + j, ring(i + 1) + k
        out += [np.c_[a, b, d], np.c_[a, d, c]]
    out.append(np.c_[np.full(around, last), ring(rings - 1) + j, ring(rings - 1) + k])
    return np.concatenate(out).astype(np.int64)


def _bend_arm(p: np.ndarray, start: float, length: float, angle: float, side: int) -> np.ndarray:
    """Barr's bend in the xy plane of the points beyond ``side * x > start``: an arc of ``length`` turning ``angle``, then straight."""
    q = p.copy()
    s = side * p[:, 0] - start
    m = s > 0
    if angle == 0:
        return q
    radius = length / angle
    y, sm = p[m, 1], s[m]
    turn = angle * np.clip(sm / length, 0, 1)
    beyond = np.maximum(sm - length, 0)
    q[m, 0] = side * (start + (radius - y) * np.sin(turn) + beyond * np.cos(angle))
    q[m, 1] = radius - (radius - y) * np.cos(turn) + beyond * np.sin(angle)
    return q


def articulated_pair(rings: int = 62, around: int = 32, bend_deg: float = 110.0):
    """A torso with two arms on one closed mesh, the arms bent forward in S[0] and backward in S[1].

    A surface of revolution about x (a torso, taller in z, between two thin arms; ``rings * around + 2``
    vertices, 1,986 by default), each arm bent at the shoulder by ``+bend_deg`` in S[0] and ``-bend_deg`` in S[1]
    in the xy plane. Every vertex of an arm turns by ``2 bend_deg`` about z, the short way (140 degrees by default)
    through the torso: the rotational flow and the straight line both pass the arms through it
    (docs/collisions.md, "Constructed keys").

    Parameters
    ----------
    rings, around : int
        Rings along x and vertices per ring.
    bend_deg : float
        The arms' bend at each end, degrees (the wider, the nearer their tips come to the torso).

    Returns
    -------
    points0, points1 : ndarray, shape (rings * around + 2, 3)
    faces : ndarray of int, shape (2 rings around, 3)

    Examples
    --------
    >>> p0, p1, f = articulated_pair(rings=20, around=12)
    >>> p0.shape, f.shape, bool(p0[:, 1].max() > 0.5 and p1[:, 1].min() < -0.5)  # arms in front, then behind
    ((242, 3), (480, 3), True)
    """
    half, arm = 1.3, 0.1

    def radius(x):
        torso = 0.3 * np.sqrt(np.clip(1 - (x / 0.42) ** 2, 0, None))
        xa = np.abs(x)
        limb = np.where(xa < half - arm, arm, np.sqrt(np.clip(arm**2 - (xa - (half - arm)) ** 2, 0, None)))
        k = 0.03
        return k * np.logaddexp(torso / k, limb / k)  # a smooth maximum

    xx = np.linspace(-half, half, 20001)
    rr = radius(xx)
    rr = np.clip(rr - 0.03 * np.log(2) * (np.abs(xx) > half - 1e-9), 0, None)
    rr[0] = rr[-1] = 0.0
    arc = np.r_[0.0, np.cumsum(np.hypot(np.diff(xx), np.diff(rr)))]
    su = np.linspace(0.0, arc[-1], rings + 2)[1:-1]  # rings evenly spaced along the profile
    xu, ru = np.interp(su, arc, xx), np.interp(su, arc, rr)
    height = 1 + 1.3 * np.exp(-((xu / 0.3) ** 2))
    v = np.linspace(0.0, 2 * np.pi, around, endpoint=False)[None, :] + 0.5 * np.pi / around * (np.arange(rings) % 2)[:, None]
    ring_pts = np.stack([np.broadcast_to(xu[:, None], v.shape), ru[:, None] * np.cos(v),
                         (height * ru)[:, None] * np.sin(v)], axis=-1).reshape(-1, 3)
    p = np.r_[[[-half, 0.0, 0.0]], ring_pts, [[half, 0.0, 0.0]]]
    phi = np.radians(bend_deg)
    p0 = _bend_arm(_bend_arm(p, 0.5, 0.35, phi, 1), 0.5, 0.35, phi, -1)
    p1 = _bend_arm(_bend_arm(p, 0.5, 0.35, -phi, 1), 0.5, 0.35, -phi, -1)
    return p0, p1, _revolution_faces(rings, around)


def bent_plate_pair(nx: int = 40, ny: int = 25, *, length: float = 2.0, width: float = 1.0, thickness: float = 0.04,
                    radius: float = 0.06):
    """A thin closed slab, flat in S[0] and bent back on itself into a U in S[1].

    Top and bottom grids of ``nx * ny`` vertices joined by a rim (``2 nx ny`` vertices, 2,000 by default). S[1] bends
    the slab's mid-surface about a half circle of ``radius`` at x = 0, so its two halves face each other
    ``2 radius - thickness`` apart.

    Parameters
    ----------
    nx, ny : int
        Grid vertices along the length and the width.
    length, width, thickness, radius : float
        The slab, and the U's inner bend radius of its mid-surface.

    Returns
    -------
    points0, points1 : ndarray, shape (2 nx ny, 3)
    faces : ndarray of int, shape (4 (nx - 1)(ny - 1) + 4 (nx + ny - 2), 3)

    Examples
    --------
    >>> p0, p1, f = bent_plate_pair(10, 5)
    >>> p0.shape, f.shape, float(p0[:, 2].max()), bool(p1[:, 2].max() > 0.1)
    ((100, 3), (196, 3), 0.02, True)
    """
    x = np.linspace(-length / 2, length / 2, nx)
    y = np.linspace(0.0, width, ny)
    gx, gy = (a.ravel() for a in np.meshgrid(x, y, indexing="ij"))
    top = np.c_[gx, gy, np.full(gx.size, thickness / 2)]
    p0 = np.r_[top, top * [1.0, 1.0, -1.0]]
    n = nx * ny
    i, j = (a.ravel() for a in np.meshgrid(np.arange(nx - 1), np.arange(ny - 1), indexing="ij"))
    a, b, c, d = i * ny + j, (i + 1) * ny + j, (i + 1) * ny + j + 1, i * ny + j + 1
    quads = [np.c_[a, b, c], np.c_[a, c, d], np.c_[n + a, n + c, n + b], np.c_[n + a, n + d, n + c]]
    loop = np.r_[np.arange(nx) * ny, (nx - 1) * ny + np.arange(1, ny), np.arange(nx - 2, -1, -1) * ny + ny - 1,
                 np.arange(ny - 2, 0, -1)]
    nxt = np.roll(loop, -1)
    faces = np.concatenate(quads + [np.c_[loop, n + loop, n + nxt], np.c_[loop, n + nxt, nxt]]).astype(np.int64)
    s, z = p0[:, 0], p0[:, 2]
    s0 = -np.pi * radius / 2  # the half circle spans s in [s0, -s0] about x = 0
    r = radius - z
    ang = (s - s0) / radius
    left, right = s < s0, s > -s0
    u = np.where(left, s - s0, np.where(right, -(s + s0), r * np.sin(ang)))
    w = np.where(left, z, np.where(right, 2 * radius - z, radius - r * np.cos(ang)))
    return p0, np.c_[u, p0[:, 1], w], faces
