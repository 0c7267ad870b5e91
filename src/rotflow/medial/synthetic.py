"""Medial models built in code: an ellipsoid's m-rep, and bent and twisted variants.

The ellipsoid ``x^2/a^2 + y^2/b^2 + z^2/c^2 = 1`` (a > b > c) has as medial sheet the ellipse in
z = 0 with semi-axes ``(a^2 - c^2)/a`` and ``(b^2 - c^2)/b``. For a hub p on it the spokes point to
``p + r U_{+-}``, which lie on the surface; the boundary point of the up spoke of the hub
``(a' cos s, b' sin s) rho`` is the surface point ``(a cos s, b sin s) rho + c sqrt(1 - rho^2) z``
(its normal passes through the hub), so the spokes are exact, with equal up and down lengths.
"""

from __future__ import annotations

import numpy as np

from ..so3 import matrix_from_axis_angle
from .model import MedialModel

__all__ = ["ellipsoid_model", "bend_model", "twist_model"]


def ellipsoid_model(rows: int = 3, cols: int = 7, radii=(3.0, 1.6, 0.8)) -> MedialModel:
    """A lattice m-rep of an ellipsoid, hubs on its medial ellipse, spokes ending on its surface.

    The lattice covers the medial ellipse by ``u`` (columns) along the long axis and ``v`` (rows)
    across it; edge atoms get a crest spoke in the sheet's plane, ending on the surface.

    Parameters
    ----------
    rows, cols : int
        Lattice size: ``rows`` across the long axis (v), ``cols`` along it (u).
    radii : array_like, shape (3,)
        Semi-axes ``a > b > c`` of the ellipsoid along x, y, z.

    Returns
    -------
    MedialModel
        A ``"lattice"`` model with ``rows * cols`` atoms in the plane z = 0, equal up and down
        lengths, and a crest spoke (based at the hub) on each of the
        :meth:`~MedialModel.edge_atoms`.

    Notes
    -----
    The square ``[-1, 1]^2`` of lattice parameters is mapped onto the unit disc (so the lattice's
    edge lies on its circle), then onto the medial ellipse; hubs are pulled in by a factor 0.999
    so that edge atoms keep distinct up and down spokes. Crest spokes end on the ellipse
    ``(a cos s, b sin s, 0)`` at the hub's polar angle ``s``.

    Examples
    --------
    >>> m = ellipsoid_model(3, 5)
    >>> m.grid, len(m.crest_atoms)
    ((3, 5), 12)
    >>> m.up_ends()[7].tolist(), float(m.up_lengths[7])  # the center atom, spokes along z
    ([0.0, 0.0, 0.8], 0.8)
    """
    a, b, c = (float(r) for r in radii)
    am, bm = (a * a - c * c) / a, (b * b - c * c) / b
    # lattice parameter: u in [-1, 1] along x, v in [-1, 1] across; map the square onto the ellipse
    u = np.linspace(-1.0, 1.0, cols)
    v = np.linspace(-1.0, 1.0, rows)
    uu, vv = np.meshgrid(u, v)  # (rows, cols)
    # square -> disc (Shirley-style squircle map keeps the edges on the ellipse)
    xd = uu * np.sqrt(np.maximum(1 - vv**2 / 2, 0))
    yd = vv * np.sqrt(np.maximum(1 - uu**2 / 2, 0))
    rho = np.clip(np.hypot(xd, yd), 0.0, 1.0)
    ang = np.arctan2(yd, xd)
    shrink = 0.999  # keep edge hubs just inside the medial ellipse so the spokes do not coincide
    rr = rho * shrink
    hubs = np.stack([am * rr * np.cos(ang), bm * rr * np.sin(ang), np.zeros_like(rr)], axis=-1).reshape(-1, 3)
    surf = np.stack([a * rr * np.cos(ang), b * rr * np.sin(ang), c * np.sqrt(1 - rr**2)], axis=-1).reshape(-1, 3)
    up = surf - hubs
    down = up * [1.0, 1.0, -1.0]
    length = np.linalg.norm(up, axis=1)
    model0 = dict(layout="lattice", grid=(rows, cols), hubs=hubs, up_dirs=up, up_lengths=length,
                  down_dirs=down, down_lengths=length)
    # crest spokes on the perimeter: in the plane, to the ellipse a cos, b sin of the same angle
    tmp = MedialModel(**model0, crest_atoms=[], crest_dirs=np.zeros((0, 3)), crest_lengths=[], crest_bases=np.zeros((0, 3)))
    edge = tmp.edge_atoms()
    ang_e = ang.reshape(-1)[edge]
    end = np.stack([a * np.cos(ang_e), b * np.sin(ang_e), np.zeros_like(ang_e)], axis=1)
    crest = end - hubs[edge]
    return MedialModel(**model0, crest_atoms=edge, crest_dirs=crest, crest_lengths=np.linalg.norm(crest, axis=1),
                       crest_bases=hubs[edge].copy(), meta={"source": "rotflow.medial.synthetic.ellipsoid_model"})


def _warp(model: MedialModel, fn) -> MedialModel:
    """Apply a smooth map to hubs and spoke ends (spokes re-derived from the mapped ends)."""
    hubs = fn(model.hubs)
    up = fn(model.up_ends()) - hubs
    down = fn(model.down_ends()) - hubs
    cb = fn(model.crest_bases)
    crest = fn(model.crest_ends()) - cb
    return model.copy(hubs=hubs, up_dirs=up, up_lengths=np.linalg.norm(up, axis=1), down_dirs=down,
                      down_lengths=np.linalg.norm(down, axis=1), crest_bases=cb, crest_dirs=crest,
                      crest_lengths=np.linalg.norm(crest, axis=1))


def bend_model(model: MedialModel, curvature: float) -> MedialModel:
    """Bend the model along x toward +z (the map of :func:`rotflow.shapes.bend`).

    Hubs, spoke ends and crest bases are mapped by ``bend(p, curvature, axis=0, up=2)``; spoke
    directions and lengths are re-derived from the mapped ends, so spokes stay straight.

    Parameters
    ----------
    model : MedialModel
        The model to bend; not changed.
    curvature : float
        Curvature of the arc the plane z = 0 is wrapped onto (0: no change; negative: toward -z).

    Returns
    -------
    MedialModel
        A copy with the same structure.

    Examples
    --------
    >>> from rotflow.medial import ellipsoid_model
    >>> m = ellipsoid_model(3, 5)
    >>> b = bend_model(m, 0.3)
    >>> b.same_structure(m) is None, bool(b.hubs[0, 2] > 0)  # the ends rise toward +z
    (True, True)
    """
    from ..shapes import bend

    return _warp(model, lambda p: bend(p, curvature, axis=0, up=2))


def twist_model(model: MedialModel, turns_per_unit: float) -> MedialModel:
    """Twist the model about the x axis by ``turns_per_unit * x`` radians.

    Every point ``p`` of hubs, spoke ends and crest bases is turned about the x axis by the angle
    ``turns_per_unit * p[0]``; spoke directions and lengths are re-derived from the mapped ends.

    Parameters
    ----------
    model : MedialModel
        The model to twist; not changed.
    turns_per_unit : float
        Twist rate in radians per unit of x (despite the name, not in full turns).

    Returns
    -------
    MedialModel
        A copy with the same structure.

    Examples
    --------
    >>> import numpy as np
    >>> from rotflow.medial import ellipsoid_model
    >>> m = ellipsoid_model(3, 5)
    >>> tw = twist_model(m, np.pi / 2 / 3.0)  # a quarter turn at x = 3
    >>> np.allclose(tw.hubs[:, 0], m.hubs[:, 0]), np.allclose(tw.up_ends()[7], m.up_ends()[7])
    (True, True)
    """

    def fn(p):
        ang = turns_per_unit * p[:, 0]
        rot = matrix_from_axis_angle(np.array([1.0, 0.0, 0.0]), ang)
        return np.einsum("nij,nj->ni", rot, p)

    return _warp(model, fn)
