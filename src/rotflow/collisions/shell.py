"""A discrete-shell energy whose targets move with time: the elastic part of :func:`~rotflow.collisions.construct_path`.

Each interior edge (a hinge: the edge and its two triangles) has a length and a signed dihedral angle; at time t
the targets are the ends' values interpolated linearly, and the energy of a shape X is

    E(X) = ks sum_e (|e| - L_e(t))^2 / l^2 + kb sum_e w_e wrap(theta_e - Theta_e(t))^2,

``l`` the mean edge length (the energy has no units), ``w_e = |e|^2 / (A_1 + A_2)`` (the two triangles' areas,
the ends' mean: the usual discrete-shell bending weight). The gradient is exact; the Hessian is Gauss-Newton
(``2 k J^T J`` of each residual, positive semi-definite). The dihedral angle's gradient is Bridson, Marino and
Fedkiw's (2003). docs/collisions.md gives the method around it.
"""

from __future__ import annotations

import numpy as np

__all__ = ["hinges", "dihedral_angles", "ShellEnergy"]


def hinges(faces) -> np.ndarray:
    """Interior edges ``(a, b, c, d)``: the edge a-b, c opposite it in the triangle holding a -> b, d in the one holding b -> a.

    Edges on a boundary, or shared by more than two triangles, have no hinge (they bend nothing).

    Parameters
    ----------
    faces : array_like of int, shape (m, 3)
        Consistently oriented triangles.

    Returns
    -------
    ndarray of int64, shape (h, 4)
        One row per hinge, ``a < b``, sorted.

    Examples
    --------
    >>> hinges([[0, 1, 2], [0, 2, 3]]).tolist()  # two triangles sharing the edge 0-2
    [[0, 2, 3, 1]]
    """
    f = np.asarray(faces, dtype=np.int64).reshape(-1, 3)
    heads = np.concatenate([f[:, 0], f[:, 1], f[:, 2]])
    tails = np.concatenate([f[:, 1], f[:, 2], f[:, 0]])
    opposite = np.concatenate([f[:, 2], f[:, 0], f[:, 1]])
    n = int(f.max()) + 1 if len(f) else 0
    code = heads * n + tails
    order = np.argsort(code, kind="stable")
    code, heads, tails, opposite = code[order], heads[order], tails[order], opposite[order]
    unique = np.r_[True, code[1:] != code[:-1]] & np.r_[code[1:] != code[:-1], True]  # half-edges seen once
    back = tails * n + heads
    pos = np.searchsorted(code, back)
    pos = np.minimum(pos, len(code) - 1)
    found = (code[pos] == back) & unique & unique[pos] & (heads < tails)
    rows = np.c_[heads[found], tails[found], opposite[found], opposite[pos[found]]]
    return rows[np.lexsort((rows[:, 1], rows[:, 0]))]


def dihedral_angles(x: np.ndarray, h: np.ndarray, gradient: bool = False):
    """Signed dihedral angle of each hinge, in (-pi, pi], 0 when flat, and optionally its gradient.

    Positive when the hinge folds toward the normals (a convex edge of an outward-oriented closed mesh is negative).

    Parameters
    ----------
    x : ndarray, shape (n, 3)
        Positions.
    h : ndarray of int, shape (k, 4)
        Hinges from :func:`hinges`.
    gradient : bool
        Also return the gradient with respect to the hinge's four vertices.

    Returns
    -------
    theta : ndarray, shape (k,)
    grad : tuple of four ndarrays, shape (k, 3), only with ``gradient=True``
        d theta / d x for the vertices a, b, c, d of each hinge.

    Examples
    --------
    >>> import numpy as np
    >>> x = np.array([[0, 0, 0], [0, 1, 0], [1, 0, 0], [-1, 0, 0.0]])
    >>> h = hinges([[0, 1, 3], [0, 2, 1]])
    >>> dihedral_angles(x, h).round(12).tolist()  # flat
    [0.0]
    >>> x[3, 2] = 1.0  # one wing lifted 45 degrees out of the plane
    >>> round(float(np.degrees(abs(dihedral_angles(x, h)[0]))), 9)
    45.0
    """
    xa, xb, xc, xd = x[h[:, 0]], x[h[:, 1]], x[h[:, 2]], x[h[:, 3]]
    e = xb - xa
    le = np.linalg.norm(e, axis=1)
    n1 = np.cross(xc - xa, xc - xb)
    n2 = np.cross(xd - xb, xd - xa)
    q1 = np.einsum("ij,ij->i", n1, n1)
    q2 = np.einsum("ij,ij->i", n2, n2)
    eh = e / le[:, None]
    u1 = n1 / np.sqrt(q1)[:, None]
    u2 = n2 / np.sqrt(q2)[:, None]
    theta = np.arctan2(np.einsum("ij,ij->i", np.cross(u1, u2), eh), np.einsum("ij,ij->i", u1, u2))
    if not gradient:
        return theta
    a1 = n1 / q1[:, None]
    a2 = n2 / q2[:, None]
    gc = -le[:, None] * a1
    gd = -le[:, None] * a2
    ga = -(np.einsum("ij,ij->i", xc - xb, eh)[:, None] * a1 + np.einsum("ij,ij->i", xd - xb, eh)[:, None] * a2)
    gb = np.einsum("ij,ij->i", xc - xa, eh)[:, None] * a1 + np.einsum("ij,ij->i", xd - xa, eh)[:, None] * a2
    return theta, (ga, gb, gc, gd)


def _bend_weights(x: np.ndarray, h: np.ndarray) -> np.ndarray:
    """``|e|^2 / (A_1 + A_2)`` of each hinge (no units: the same for a shape at any scale)."""
    e = x[h[:, 1]] - x[h[:, 0]]
    a1 = np.linalg.norm(np.cross(e, x[h[:, 2]] - x[h[:, 0]]), axis=1)
    a2 = np.linalg.norm(np.cross(e, x[h[:, 3]] - x[h[:, 0]]), axis=1)
    return 2.0 * np.einsum("ij,ij->i", e, e) / (a1 + a2)


class ShellEnergy:
    """Edge-length and dihedral-angle energy against targets interpolated between two shapes.

    Parameters
    ----------
    x0, x1 : ndarray, shape (n, 3)
        The two ends, same triangles.
    faces : array_like of int, shape (m, 3)
    stretch, bend : float
        Weights ``ks`` and ``kb`` of the two terms.

    Notes
    -----
    The angle targets move from ``theta_0`` to ``theta_1`` by their plain difference, never wrapped: a hinge whose
    angle crosses +-pi between the ends (a fold turned inside out) is asked to turn the long way round.

    Examples
    --------
    >>> import numpy as np
    >>> from rotflow import shapes
    >>> x, f = shapes.ellipsoid((1.0, 1.0, 1.0), 1)
    >>> shell = ShellEnergy(x, 1.5 * x, f)
    >>> shell.set_time(0.0)
    >>> float(shell.energy(x)), bool(shell.energy(1.5 * x) > 0)
    (0.0, True)
    >>> shell.set_time(1.0)
    >>> round(float(shell.energy(1.5 * x)), 12)
    0.0
    """

    def __init__(self, x0, x1, faces, *, stretch: float = 1.0, bend: float = 1.0):
        x0 = np.asarray(x0, dtype=np.float64)
        x1 = np.asarray(x1, dtype=np.float64)
        self.h = h = hinges(faces)
        self.n = len(x0)
        self.len0 = np.linalg.norm(x0[h[:, 1]] - x0[h[:, 0]], axis=1)
        self.len1 = np.linalg.norm(x1[h[:, 1]] - x1[h[:, 0]], axis=1)
        self.theta0 = dihedral_angles(x0, h)
        self.theta1 = dihedral_angles(x1, h)
        self.weights = 0.5 * (_bend_weights(x0, h) + _bend_weights(x1, h))
        self.unit2 = float(np.mean(0.5 * (self.len0 + self.len1)) ** 2)
        self.stretch, self.bend = float(stretch), float(bend)
        order = h[:, [0, 1, 2, 3]]  # the gradient's vertex order: a, b, c, d
        dof = (3 * order[:, :, None] + np.arange(3)).reshape(len(h), 12)
        self._rows = np.repeat(dof, 12, axis=1).ravel()
        self._cols = np.tile(dof, (1, 12)).ravel()
        self.set_time(0.0)

    def set_time(self, t: float) -> None:
        """Targets at time ``t``: lengths and angles interpolated linearly between the ends.

        Parameters
        ----------
        t : float

        Examples
        --------
        >>> import numpy as np
        >>> from rotflow import shapes
        >>> x, f = shapes.ellipsoid((1.0, 1.0, 1.0), 1)
        >>> shell = ShellEnergy(x, 3 * x, f)
        >>> shell.set_time(0.5)
        >>> bool(np.allclose(shell.lengths, 2 * shell.len0))
        True
        """
        self.t = float(t)
        self.lengths = (1.0 - t) * self.len0 + t * self.len1
        self.angles = self.theta0 + t * (self.theta1 - self.theta0)

    def _residuals(self, x: np.ndarray, gradient: bool):
        h = self.h
        e = x[h[:, 1]] - x[h[:, 0]]
        le = np.linalg.norm(e, axis=1)
        out = dihedral_angles(x, h, gradient)
        theta, grads = (out, None) if not gradient else out
        dtheta = np.mod(theta - self.angles + np.pi, 2 * np.pi) - np.pi
        return le - self.lengths, dtheta, e / le[:, None], grads

    def energy(self, x) -> float:
        """E(X) at the current targets.

        Parameters
        ----------
        x : ndarray, shape (n, 3)

        Examples
        --------
        >>> import numpy as np
        >>> from rotflow import shapes
        >>> x, f = shapes.ellipsoid((1.0, 1.0, 1.0), 1)
        >>> bool(ShellEnergy(x, x, f).energy(x + 5.0) < 1e-24)  # a rigid motion costs nothing
        True
        """
        r, dtheta, _, _ = self._residuals(np.asarray(x, dtype=np.float64), False)
        return float(self.stretch * (r @ r) / self.unit2 + self.bend * (self.weights * dtheta) @ dtheta)

    def derivatives(self, x, hessian: bool = True):
        """``(E, gradient (n, 3), Gauss-Newton Hessian (3n, 3n) csc or None)`` at the current targets.

        Parameters
        ----------
        x : ndarray, shape (n, 3)
        hessian : bool
            Also assemble the Hessian.

        Examples
        --------
        >>> import numpy as np
        >>> from rotflow import shapes
        >>> x, f = shapes.ellipsoid((1.0, 1.0, 1.0), 1)
        >>> shell = ShellEnergy(x, 1.2 * x, f)
        >>> shell.set_time(1.0)
        >>> e, g, hess = shell.derivatives(x)
        >>> step = 1e-6 * np.random.default_rng(0).normal(size=x.shape)
        >>> slope = (shell.energy(x + step) - shell.energy(x - step)) / 2  # central difference
        >>> bool(abs(slope - (g * step).sum()) < 1e-6 * abs(slope)), hess.shape
        (True, (126, 126))
        """
        from scipy import sparse

        x = np.asarray(x, dtype=np.float64)
        h = self.h
        r, dtheta, eh, (ga, gb, gc, gd) = self._residuals(x, True)
        cs = self.stretch / self.unit2
        cb = self.bend * self.weights
        energy = float(cs * (r @ r) + (cb * dtheta) @ dtheta)
        g = np.zeros_like(x)
        ls = (2 * cs * r)[:, None] * eh
        lb = (2 * cb * dtheta)[:, None]
        for col, part in ((0, -ls + lb * ga), (1, ls + lb * gb), (2, lb * gc), (3, lb * gd)):
            for k in range(3):
                g[:, k] += np.bincount(h[:, col], part[:, k], minlength=self.n)
        if not hessian:
            return energy, g, None
        js = np.zeros((len(h), 12))
        js[:, 0:3], js[:, 3:6] = -eh, eh
        jb = np.concatenate([ga, gb, gc, gd], axis=1)
        blocks = (2 * cs) * js[:, :, None] * js[:, None, :] + (2 * cb)[:, None, None] * jb[:, :, None] * jb[:, None, :]
        m = 3 * self.n
        hess = sparse.coo_matrix((blocks.ravel(), (self._rows, self._cols)), shape=(m, m)).tocsc()
        return energy, g, hess
