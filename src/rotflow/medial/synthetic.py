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

    Examples
    --------
    >>> m = ellipsoid_model(3, 5)
    >>> m.grid, len(m.crest_atoms)
    ((3, 5), 12)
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
    """Bend the model along x toward +z (the map of :func:`rotflow.shapes.bend`)."""
    from ..shapes import bend

    return _warp(model, lambda p: bend(p, curvature, axis=0, up=2))


def twist_model(model: MedialModel, turns_per_unit: float) -> MedialModel:
    """Twist the model about the x axis by ``turns_per_unit * x`` radians."""

    def fn(p):
        ang = turns_per_unit * p[:, 0]
        rot = matrix_from_axis_angle(np.array([1.0, 0.0, 0.0]), ang)
        return np.einsum("nij,nj->ni", rot, p)

    return _warp(model, fn)
