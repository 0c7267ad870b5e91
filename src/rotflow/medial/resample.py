"""A lattice medial model resampled onto the radial layout of Slicer's EllipticalSRep (``.srep.json``).

In the lattice's parameter plane (atom ``(i, j)`` at ``(x, y) = (j, i)``): the spine runs along the
axis on which the hubs reach further, ``y = (A - 1) / 2`` from ``x = a`` to ``B - 1 - a`` with
``a = min((A - 1) / 2, (B - 1) / 4)``; the crest points are the perimeter atoms with their own crest
spokes, the poles (lines 0 and ``L / 2``) where the spine's line meets the border (interpolated when
A is even); lines run counter-clockwise seen from the up side, spine point ``j`` at crest point ``j``'s
fraction of the border's arc length, each line ``steps`` equal steps. Inside a cell hubs are bilinear,
directions a tensor-product slerp and lengths geometric; at an atom every value is the atom's own,
bit for bit. :func:`boundary_distances` measures what the conversion changes in the implied boundary.
"""

from __future__ import annotations

import numpy as np

from .boundary import boundary_mesh
from .model import MedialModel

__all__: list[str] = []  # the radial resampling behind the command line and the io readers, not public API

#: Steps per line of :func:`lattice_to_radial` (the SlicerSALT 24 x 3 template has 2).
DEFAULT_STEPS = 2


def _slerp(a: np.ndarray, b: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Row-wise slerp of unit vectors, exactly ``a`` at t = 0 and ``b`` at t = 1."""
    t = np.asarray(t, dtype=np.float64)
    cos = np.clip(np.sum(a * b, axis=-1), -1.0, 1.0)
    phi = np.arccos(cos)
    s = np.sin(phi)
    small = s < 1e-9
    with np.errstate(invalid="ignore", divide="ignore"):
        wa = np.where(small, 1.0 - t, np.sin((1.0 - t) * phi) / np.where(small, 1.0, s))
        wb = np.where(small, t, np.sin(t * phi) / np.where(small, 1.0, s))
    out = wa[:, None] * a + wb[:, None] * b
    out /= np.linalg.norm(out, axis=1, keepdims=True)
    out = np.where((t == 0.0)[:, None], a, out)
    return np.where((t == 1.0)[:, None], b, out)


class _Sheet:
    """The lattice's fields on the parameter plane (x along the spine axis, y across)."""

    def __init__(self, model: MedialModel, transpose: bool):
        r, c = model.grid
        idx = np.arange(r * c).reshape(r, c)
        self.idx = idx.T if transpose else idx
        self.A, self.B = self.idx.shape
        self.m = model

    def cell(self, x, y):
        j = np.clip(np.floor(x), 0, self.B - 2).astype(int)
        i = np.clip(np.floor(y), 0, self.A - 2).astype(int)
        return i, j, x - j, y - i

    def at(self, x, y):
        """Hubs, up/down directions and lengths at parameter points (x, y)."""
        m = self.m
        x, y = np.asarray(x, dtype=np.float64), np.asarray(y, dtype=np.float64)
        i, j, fx, fy = self.cell(x, y)
        k00, k01, k10, k11 = self.idx[i, j], self.idx[i, j + 1], self.idx[i + 1, j], self.idx[i + 1, j + 1]
        w = ((1 - fx) * (1 - fy), fx * (1 - fy), (1 - fx) * fy, fx * fy)
        ks = (k00, k01, k10, k11)
        hubs = sum(wk[:, None] * m.hubs[kk] for wk, kk in zip(w, ks))
        out = {"hubs": hubs}
        for side in ("up", "down"):
            d, ln = getattr(m, f"{side}_dirs"), getattr(m, f"{side}_lengths")
            out[f"{side}_dirs"] = _slerp(_slerp(d[k00], d[k01], fx), _slerp(d[k10], d[k11], fx), fy)
            out[f"{side}_lengths"] = np.prod([ln[kk] ** wk for wk, kk in zip(w, ks)], axis=0)
        return out


def _border(A: int, B: int):
    """Crest points on the parameter rectangle's border, from the pole at x = 0 towards y = 0: the
    border's atoms, plus the poles where they fall between two atoms. Returns the (x, y) points and
    the index of the other pole."""
    ym = (A - 1) / 2.0
    loop = [(float(x), 0.0) for x in range(B)]
    loop += [(float(B - 1), float(y)) for y in range(1, A)]
    loop += [(float(x), float(A - 1)) for x in range(B - 2, -1, -1)]
    loop += [(0.0, float(y)) for y in range(A - 2, 0, -1)]
    if ym != int(ym):  # the poles between two atoms
        loop.insert(loop.index((float(B - 1), float(int(ym)))) + 1, (float(B - 1), ym))
        loop.insert(loop.index((0.0, float(int(ym) + 1))) + 1, (0.0, ym))
    pts = np.array(loop)
    pts = np.roll(pts, -loop.index((0.0, ym)), axis=0)
    return pts, int(np.flatnonzero((pts[:, 0] == B - 1) & (pts[:, 1] == ym))[0])


def lattice_to_radial(model: MedialModel, steps: int = DEFAULT_STEPS) -> MedialModel:
    """The lattice ``model`` resampled onto the radial layout with ``steps`` steps per line (see the module;
    a radial model is returned as it is).
    """
    if model.layout == "radial":
        return model
    steps = int(steps)
    if steps < 1:
        raise ValueError(f"steps: expected at least 1, got {steps}")
    rows, cols = model.grid
    if rows < 2 or cols < 2:
        raise ValueError(f"a {rows} x {cols} lattice has no cells to resample")
    crest_of = {int(a): k for k, a in enumerate(model.crest_atoms)}
    missing = [int(a) for a in model.edge_atoms() if int(a) not in crest_of]
    if missing:
        raise ValueError(f"edge atom {missing[0]} has no crest spoke")
    h = model.hubs.reshape(rows, cols, 3)
    along_rows = np.linalg.norm(np.diff(h, axis=1), axis=2).sum(axis=1).mean()
    along_cols = np.linalg.norm(np.diff(h, axis=0), axis=2).sum(axis=0).mean()
    transpose = bool(along_cols > along_rows) if not np.isclose(along_rows, along_cols) else rows > cols
    sheet = _Sheet(model, transpose)
    A, B = sheet.A, sheet.B
    ym = (A - 1) / 2.0
    crest, second = _border(A, B)
    L = len(crest)
    # spine: crest point j's arc-length fraction between the poles, mapped onto [a, B - 1 - a]
    arc = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(crest[: second + 1], axis=0), axis=1))]
    inset = min(ym, (B - 1) / 4.0)
    spine_x = inset + (B - 1 - 2 * inset) * arc / arc[-1]
    line_j = np.array([l if l <= second else L - l for l in range(L)])
    s = np.arange(steps + 1) / steps
    start = np.stack([spine_x[line_j], np.full(L, ym)], axis=1)
    pts = start[:, None, :] + s[None, :, None] * (crest - start)[:, None, :]
    pts[:, -1] = crest  # exactly on the border
    fields = sheet.at(pts[..., 0].ravel(), pts[..., 1].ravel())
    # crest spokes: the perimeter atoms' own; a pole between two atoms gets their interpolation
    cdirs, clens, coffs = [], [], []
    for x, y in crest:
        if y == int(y):
            a = int(sheet.idx[int(y), int(x)])
            k = crest_of[a]
            cdirs.append(model.crest_dirs[k]), clens.append(model.crest_lengths[k])
            coffs.append(model.crest_bases[k] - model.hubs[a])
        else:  # a pole between two atoms
            ka, kb = (crest_of[int(sheet.idx[int(yy), int(x)])] for yy in (np.floor(y), np.ceil(y)))
            cdirs.append(_slerp(model.crest_dirs[[ka]], model.crest_dirs[[kb]], np.array([0.5]))[0])
            clens.append(np.sqrt(model.crest_lengths[ka] * model.crest_lengths[kb]))
            off = [model.crest_bases[k] - model.hubs[model.crest_atoms[k]] for k in (ka, kb)]
            coffs.append(0.5 * (off[0] + off[1]))
    n1 = steps + 1
    crest_atoms = np.arange(L) * n1 + steps
    hubs = fields["hubs"]
    meta = {"format": "srep.json", "resampled_from": f"{rows} x {cols} lattice"}
    meta.update({key: model.meta[key] for key in ("coordinate_system", "Display") if key in model.meta})
    radial = MedialModel(
        "radial", (L, n1), hubs, fields["up_dirs"], fields["up_lengths"], fields["down_dirs"], fields["down_lengths"],
        crest_atoms, np.array(cdirs), np.array(clens), hubs[crest_atoms] + np.array(coffs), meta,
    )
    # lines counter-clockwise seen from the up side; else mirror across the spine (y -> A - 1 - y)
    ring = radial.crest_ends()
    centre = ring.mean(axis=0)
    normal = np.cross(ring - centre, np.roll(ring, -1, axis=0) - centre).sum(axis=0)
    if float(normal @ model.up_dirs.sum(axis=0)) < 0:
        order = (-np.arange(L)) % L  # line l <- line L - l: the same spine points, the other side first
        grid = lambda a: a.reshape(L, n1, *a.shape[1:])[order].reshape(a.shape)  # noqa: E731
        radial = radial.copy(hubs=grid(radial.hubs), up_dirs=grid(radial.up_dirs), down_dirs=grid(radial.down_dirs),
                             up_lengths=grid(radial.up_lengths), down_lengths=grid(radial.down_lengths),
                             crest_dirs=radial.crest_dirs[order], crest_lengths=radial.crest_lengths[order],
                             crest_bases=radial.crest_bases[order])
    return radial


def _surface_samples(points, faces, level: int):
    """Points on the triangles: each split ``level`` times into 4 (linear, so on the surface)."""
    p, f = np.asarray(points, dtype=np.float64), np.asarray(faces)
    n = 2 ** level
    a, b, c = p[f[:, 0]], p[f[:, 1]], p[f[:, 2]]
    i, j = np.meshgrid(np.arange(n + 1), np.arange(n + 1), indexing="ij")
    keep = i + j <= n
    u, v = (i[keep] / n)[None, :, None], (j[keep] / n)[None, :, None]
    return (a[:, None] + u * (b - a)[:, None] + v * (c - a)[:, None]).reshape(-1, 3)


def _to_surface(samples, points, faces):
    """Distance from each sample to the nearest point of the triangle mesh (VTK's cell locator)."""
    from .._optional import require

    pv = require("pyvista", "measuring boundary distances")
    f = np.asarray(faces)
    mesh = pv.PolyData(np.asarray(points, dtype=np.float64), np.c_[np.full(len(f), 3), f].ravel())
    _, closest = mesh.find_closest_cell(samples, return_closest_point=True)
    return np.linalg.norm(samples - closest, axis=1)


def boundary_distances(a: MedialModel, b: MedialModel, *, level: int = 3) -> dict:
    """How far apart the implied boundaries (:func:`~rotflow.medial.boundary.boundary_mesh`) of two models
    are, both ways, in the models' units and relative to ``a``'s size: each boundary's triangles sampled
    (split ``level`` times into 4) and each sample's distance to the other boundary (VTK's cell locator).
    """
    pa, fa = boundary_mesh(a)
    pb, fb = boundary_mesh(b)
    dab = _to_surface(_surface_samples(pa, fa, level), pb, fb)
    dba = _to_surface(_surface_samples(pb, fb, level), pa, fa)
    size = float(np.linalg.norm(np.ptp(pa, axis=0)))
    h = float(max(dab.max(), dba.max()))
    return {"mean_ab": float(dab.mean()), "max_ab": float(dab.max()), "mean_ba": float(dba.mean()),
            "max_ba": float(dba.max()), "hausdorff": h, "size": size, "hausdorff_rel": h / size}


def triangulation_ambiguity(model: MedialModel) -> float:
    """How much a lattice's coarse boundary depends on the choice of its triangles: the largest
    ``|p00 + p11 - p01 - p10| / 4`` over the quads of up and down ends, by which a resampling that
    triangulates the sheet differently (as the radial layout must) can differ from it.
    """
    if model.layout != "lattice" or min(model.grid) < 2:
        return 0.0
    r, c = model.grid
    worst = 0.0
    for ends in (model.up_ends(), model.down_ends()):
        q = ends.reshape(r, c, 3)
        worst = max(worst, float(np.linalg.norm(q[:-1, :-1] + q[1:, 1:] - q[:-1, 1:] - q[1:, :-1], axis=2).max() / 4))
    return worst
