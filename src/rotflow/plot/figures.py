"""Pictures and animations with matplotlib (headless Agg), GIFs written with Pillow, videos with imageio-ffmpeg.

2D: Fig. 4 style curves per method and Fig. 2 style centres of rotation; cohorts: the distance
heatmap, the MDS embedding, the explained variance; 3D: shaded snapshots (one camera for all panels;
the painter's algorithm suffices for the closed surfaces drawn) and animations.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .drawing import METHOD_COLOURS, check_times, closed_loop, limits, literal, pyplot, save_figure, setup_2d, setup_3d, shade
from .._optional import require

#: Centres of rotation farther than this many shape widths outside the shapes' bounding box are left
#: out of the pictures (a vertex that barely turns has its centre ~1e17 away: the axes would scale to it).
CENTRE_REACH = 1.0
#: The most member names along each axis of the distance heatmap; more members: every m-th is named.
HEATMAP_NAMES = 40

__all__ = ["figure_curves", "figure_centers", "figure_snapshots", "figure_map"]


def draw_curves(ax, pos, times, *, closed: bool = True, cmap="viridis", lo=None, hi=None) -> None:
    """Draw S[t] per time on ``ax``, the line thickening and its colour advancing with t."""
    plt = pyplot()
    cm = plt.get_cmap(cmap)
    times = np.asarray(times, dtype=float)
    span = max(times.max() - times.min(), 1e-12)
    for k, t in enumerate(times):
        u = (t - times.min()) / span
        ax.plot(*closed_loop(pos[k], closed).T, color=cm(0.1 + 0.75 * u), lw=0.6 + 2.6 * u, solid_capstyle="round")
    setup_2d(ax, lo, hi)


def figure_curves(paths: dict, times, *, closed: bool = True, title: str | None = None, centers=None):
    """Fig. 4 style: one panel per method, S[t] per time, the line thickening with t.

    Parameters
    ----------
    paths : dict of str -> ndarray (T, n, 2)
        Positions over ``times`` per method label.
    times : array_like, shape (T,)
    closed : bool
    title : str, optional
    centers : ndarray (n, 2), optional
        Centres of rotation drawn in the first panel (far ones left out, :func:`near_centres`).

    Examples
    --------
    >>> from rotflow import shapes
    >>> from rotflow.plot.drawing import pyplot
    >>> e = shapes.ellipse(16)
    >>> fig = figure_curves({"rotational": np.stack([e, e + 1.0])}, [0.0, 1.0], title="a shift")
    >>> len(fig.axes)
    1
    >>> pyplot().close(fig)
    """
    plt = pyplot()
    times = np.asarray(times)
    check_times(paths, times)
    if centers is not None:
        kept = near_centres(centers, list(paths.values()))
        centers = np.where(kept[:, None], np.asarray(centers, dtype=float), np.nan)  # NaN: the line breaks there
    lo, hi = limits(list(paths.values()) + ([centers[kept]] if centers is not None and kept.any() else []))
    aspect = float(np.clip((hi[1] - lo[1]) / (hi[0] - lo[0]), 0.3, 2.0))
    fig, axes = plt.subplots(1, len(paths), figsize=(4.2 * len(paths), 4.2 * aspect + 0.6), squeeze=False)
    for ax, (label, pos) in zip(axes[0], paths.items()):
        draw_curves(ax, pos, times, closed=closed, cmap=METHOD_COLOURS.get(label, "viridis"), lo=lo, hi=hi)
        if centers is not None and ax is axes[0][0]:
            ax.plot(*closed_loop(centers, closed).T, color="#8e44ad", lw=1.0, ls=":", marker=".", ms=3,
                    label=_centres_label(kept))
            ax.legend(loc="best", fontsize=8, frameon=False)
        ax.set_title(literal(f"{label} flow" if label != "straight" else "straight line"), fontsize=10)
    if title:
        fig.suptitle(literal(title), fontsize=11)
    fig.tight_layout()
    return fig


def near_centres(centers, shapes, reach: float = CENTRE_REACH) -> np.ndarray:
    """Which centres of rotation (n, d; NaN or inf where a vertex does not turn) a picture can show: finite and within
    ``reach`` times the largest side of the shapes' bounding box, per side."""
    c = np.asarray(centers, dtype=float)
    lo, hi = limits(shapes, pad=0.0)
    grow = reach * float(np.max(hi - lo))
    with np.errstate(invalid="ignore"):
        return np.isfinite(c).all(axis=1) & (c >= lo - grow).all(axis=1) & (c <= hi + grow).all(axis=1)


def _centres_label(kept) -> str:
    """The legend entry of the centres drawn: how many, and that the far ones are left out."""
    kept = np.asarray(kept, dtype=bool)
    if kept.all():
        return "centres of rotation"
    return (f"centres of rotation ({int(kept.sum())} of {len(kept)}; {int((~kept).sum())}, of nearly straight\n"
            f"vertices, lie beyond {CENTRE_REACH:g} shape width and are left out)")


def figure_centers(p0, p1, centers, mid, *, closed: bool = True, title: str | None = None):
    """Fig. 2 style: S[0] and S[1] (black), their centres of rotation (purple, far ones left out), S[0.5] dashed.

    Parameters
    ----------
    p0, p1 : array_like, shape (n, 2)
    centers : ndarray, shape (n, 2)
    mid : array_like, shape (n, 2)
        S[0.5].
    closed : bool
    title : str, optional

    Examples
    --------
    >>> from rotflow import flow_between, shapes
    >>> from rotflow.plot.drawing import pyplot
    >>> e = shapes.ellipse(16)
    >>> e1 = shapes.similarity_2d(e, angle=1.0, scale=1.5, translation=(3.0, 0.0))
    >>> f = flow_between(e, e1, align="none")
    >>> fig = figure_centers(e, e1, f.centers, f.positions(0.5))
    >>> fig.axes[0].get_legend().get_texts()[2].get_text()
    'centres C'
    >>> pyplot().close(fig)
    """
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(4.5, 5.0))
    ax.plot(*closed_loop(p0, closed).T, color="k", lw=1.0, label="S[0]")
    ax.plot(*closed_loop(p1, closed).T, color="k", lw=2.0, label="S[1]")
    ok = near_centres(centers, [p0, p1, mid])
    shown = np.where(ok[:, None], np.asarray(centers, dtype=float), np.nan)
    ax.plot(*closed_loop(shown, closed).T, color="#8e44ad", lw=1.2, marker=".", ms=2,
            label=_centres_label(ok).replace("centres of rotation", "centres C", 1))
    ax.plot(*closed_loop(mid, closed).T, color="#2a7ab9", lw=1.5, ls="--", label="S[0.5]")
    setup_2d(ax, *limits([p0, p1, mid] + ([shown[ok]] if ok.any() else [])))
    ax.legend(fontsize=7, frameon=False, loc="upper left", bbox_to_anchor=(0.0, -0.01))
    if title:
        ax.set_title(literal(title), fontsize=10)
    fig.tight_layout()
    return fig


def figure_snapshots(paths: dict, faces, times, *, title: str | None = None, elev=20.0, azim=-60.0):
    """3D snapshots: one row per method, one column per time, shaded, one camera for all.

    Parameters
    ----------
    paths : dict of str -> ndarray, shape (T, n, 3)
        Positions over ``times`` per method.
    faces : array_like of int, shape (m, 3)
    times : array_like, shape (T,)
    title : str, optional
    elev, azim : float
        Camera, degrees.

    Examples
    --------
    >>> from rotflow import shapes
    >>> from rotflow.plot.drawing import pyplot
    >>> p, f = shapes.icosphere(1)
    >>> fig = figure_snapshots({"rotational": np.stack([p, 2 * p])}, f, [0.0, 1.0])
    >>> len(fig.axes)
    2
    >>> pyplot().close(fig)
    """
    plt = pyplot()
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    times = np.asarray(times)
    check_times(paths, times)
    rows, cols = len(paths), len(times)
    fig = plt.figure(figsize=(2.3 * cols, 2.4 * rows))
    lo, hi = limits(list(paths.values()))
    faces = np.asarray(faces)
    for r, (label, pos) in enumerate(paths.items()):
        cmap = plt.get_cmap(METHOD_COLOURS.get(label, "viridis"))
        for c, t in enumerate(times):
            ax = fig.add_subplot(rows, cols, r * cols + c + 1, projection="3d")
            verts = pos[c][faces]
            ax.add_collection3d(Poly3DCollection(verts, facecolors=shade(verts, cmap(0.3 + 0.5 * c / max(cols - 1, 1))), edgecolor="none"))
            setup_3d(ax, lo, hi, elev, azim)
            ax.set_title(literal(f"{'straight' if label == 'straight' else label}  t = {t:.2f}"), fontsize=8)
    if title:
        fig.suptitle(literal(title), fontsize=11)
    fig.subplots_adjust(left=0, right=1, bottom=0, top=0.9 if title else 0.95, wspace=0, hspace=0.1)
    return fig


def figure_collisions(shots: dict, *, faces=None, closed: bool = True, title: str | None = None, elev=20.0, azim=-60.0):
    """The shape at each method's first collision, colliding elements in red; ``shots`` maps a method to ``(t, positions (n, d), contacts)``, contacts as :meth:`rotflow.collisions.Contact.to_dict` gives them (``None``: collision-free, drawn at t = 0.5)."""
    plt = pyplot()
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    fig = plt.figure(figsize=(4.6 * len(shots), 4.4))
    for k, (label, (t, pos, contacts)) in enumerate(shots.items()):
        pos = np.asarray(pos)
        d = pos.shape[-1]
        marked = {v for c in contacts or () for e in c["elements"] for v in e}
        pts = np.array([c["point"] for c in contacts or ()]).reshape(-1, d)
        state = "collision-free" if not contacts else f"first collision t* = {t:.4f}"
        if d == 3:
            ax = fig.add_subplot(1, len(shots), k + 1, projection="3d")
            if faces is not None:
                f = np.asarray(faces)
                hit = np.array([len(set(row) & marked) >= 2 for row in f.tolist()])
                base = plt.get_cmap(METHOD_COLOURS.get(label, "viridis"))(0.5)
                colours = shade(pos[f], base)
                colours[hit] = (0.85, 0.1, 0.1, 1.0)
                ax.add_collection3d(Poly3DCollection(pos[f], facecolors=colours, edgecolor="none", alpha=0.55))
            else:
                ax.scatter(*pos.T, s=2, c="0.5")
            if len(pts):
                ax.scatter(*pts.T, s=40, c="red", marker="x", depthshade=False)
            lo, hi = limits([pos])
            setup_3d(ax, lo, hi, elev, azim)
        else:
            ax = fig.add_subplot(1, len(shots), k + 1)
            ax.plot(*closed_loop(pos, closed).T, color="0.3", lw=1)
            for c in contacts or ():
                for e in c["elements"]:
                    ax.plot(*pos[list(e)].T, color="red", lw=2.5, marker="o", ms=3)
            if len(pts):
                ax.scatter(*pts.T, s=60, c="red", marker="x", zorder=5)
            ax.set_aspect("equal")
            ax.axis("off")
        ax.set_title(literal(f"{label}: {state}"), fontsize=9)
    if title:
        fig.suptitle(literal(title), fontsize=11)
    return fig


def border_edges(faces, significant) -> tuple[np.ndarray, np.ndarray]:
    """The edges (k, 2) on the border of the significant region of a triangle mesh, and per edge one significant face
    beside it (k,): a face is significant when its three vertices are (``significant``, bool per vertex); a border edge
    has a significant face on one side and a non-significant face, or no face, on the other."""
    f = np.asarray(faces, dtype=np.int64).reshape(-1, 3)
    sig_face = np.asarray(significant, dtype=bool)[f].all(axis=1)
    if not sig_face.any():
        return np.empty((0, 2), dtype=np.int64), np.empty(0, dtype=np.int64)
    e = np.sort(f[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2), axis=1)  # face k's edges are rows 3k, 3k+1, 3k+2
    owner = np.repeat(np.arange(len(f)), 3)
    keys, first, inverse = np.unique(e, axis=0, return_index=True, return_inverse=True)
    inverse = inverse.reshape(-1)
    marked = np.repeat(sig_face, 3)
    on_sig = np.bincount(inverse, weights=marked, minlength=len(keys))
    total = np.bincount(inverse, minlength=len(keys))
    border = (on_sig > 0) & ((on_sig < total) | (total == 1))
    side = np.full(len(keys), -1, dtype=np.int64)
    side[inverse[marked]] = owner[marked]  # a significant face beside each edge that has one
    return keys[border], side[border]


def _segments(n: int, closed: bool) -> np.ndarray:
    """A curve's segments ``(i, i + 1)`` in order, with ``(n - 1, 0)`` when closed: the pieces a value colours."""
    i = np.arange(n)
    return np.c_[i, np.roll(i, -1)] if closed else np.c_[i[:-1], i[1:]]


def _map_norm(values):
    """The colour scale's limits: the finite values' range (widened when they are all equal)."""
    from matplotlib.colors import Normalize

    finite = values[np.isfinite(values)]
    lo, hi = (float(finite.min()), float(finite.max())) if len(finite) else (0.0, 1.0)
    if hi <= lo:
        pad = 0.05 * abs(lo) if lo != 0 else 0.5
        lo, hi = lo - pad, hi + pad
    return Normalize(vmin=lo, vmax=hi)


def figure_map(points, faces, values, *, significant=None, closed: bool = True, title: str | None = None,
               label: str = "effect (mm)", cmap="viridis", elev: float = 20.0, azim: float = -60.0):
    """A shape coloured by a value per vertex (a group test's effect, a p-value, ...) with a colour bar, the region where
    ``significant`` holds outlined.

    A 3D mesh is drawn from two sides (the camera ``elev``/``azim`` and the opposite ``azim + 180``), each triangle in
    the colour of its three vertices' mean value, shaded; the outline is the border of the significant triangles (a
    triangle is significant when its three vertices are), black, each view drawing the border edges beside a
    significant triangle that faces it. A 3D point set is drawn as coloured markers, significant ones edged in
    black (they are a second set of markers, ``gid`` "significant"); a 2D curve as segments coloured by their two vertices' mean, significant vertices as black dots. Values
    that are not finite are drawn grey.

    Parameters
    ----------
    points : array_like, shape (n, 2) or (n, 3)
    faces : array_like of int, shape (m, 3), or None
        Triangles of a 3D mesh; None for a curve or a point set.
    values : array_like, shape (n,)
        The value per vertex; the colour bar spans their finite range.
    significant : array_like of bool, shape (n,), optional
        Where the outline is drawn; None or no True: no outline.
    closed : bool
        A 2D curve's last vertex joins its first.
    title : str, optional
        Drawn literally (:func:`~rotflow.plot.drawing.literal`).
    label : str
        The colour bar's label.
    cmap : str or matplotlib colormap
    elev, azim : float
        Camera of the first 3D view, degrees.

    Returns
    -------
    matplotlib.figure.Figure

    Examples
    --------
    >>> from rotflow import shapes
    >>> from rotflow.plot.drawing import pyplot
    >>> p, f = shapes.icosphere(2)
    >>> fig = figure_map(p, f, p[:, 2], significant=p[:, 2] > 0.5, label="height")
    >>> [ax.get_title() for ax in fig.axes[:2]], fig.axes[2].get_ylabel()
    (['front', 'back'], 'height')
    >>> pyplot().close(fig)
    """
    plt = pyplot()
    from matplotlib.cm import ScalarMappable

    p = np.asarray(points, dtype=float)
    if p.ndim != 2 or p.shape[1] not in (2, 3):
        raise ValueError(f"points: expected (n, 2) or (n, 3), got shape {p.shape}")
    n, d = p.shape
    v = np.asarray(values, dtype=float).reshape(-1)
    if len(v) != n:
        raise ValueError(f"values: expected {n} values (one per vertex), got {len(v)}")
    sig = np.zeros(n, dtype=bool) if significant is None else np.asarray(significant, dtype=bool).reshape(-1)
    if len(sig) != n:
        raise ValueError(f"significant: expected {n} flags (one per vertex), got {len(sig)}")
    cm = plt.get_cmap(cmap).with_extremes(bad="0.7")
    norm = _map_norm(v)
    if d == 3:
        from mpl_toolkits.mplot3d.art3d import Line3DCollection, Poly3DCollection

        fig = plt.figure(figsize=(9.6, 4.8))
        axes = [fig.add_subplot(1, 2, k + 1, projection="3d") for k in range(2)]
        lo, hi = limits([p])
        if faces is not None:
            f = np.asarray(faces, dtype=np.int64).reshape(-1, 3)
            verts = p[f]
            colours = shade(verts, cm(norm(v[f].mean(axis=1))))
            edges, beside = border_edges(f, sig)
            normal = np.cross(verts[:, 1] - verts[:, 0], verts[:, 2] - verts[:, 0])
            if np.einsum("ij,ij->", verts[:, 0], normal) < 0:  # inward-facing triangles: turn the normals out
                normal = -normal
        for ax, az, name in ((axes[0], azim, "front"), (axes[1], azim + 180.0, "back")):
            if faces is not None:
                ax.computed_zorder = False  # the outline over the mesh (each sorts its own pieces), not sorted behind it
                ax.add_collection3d(Poly3DCollection(verts, facecolors=colours, edgecolor="none", gid="map", zorder=1))
                if len(edges):
                    e, a = np.radians(elev), np.radians(az)
                    eye = np.array([np.cos(e) * np.cos(a), np.cos(e) * np.sin(a), np.sin(e)])
                    seen = normal[beside] @ eye >= 0
                    if seen.any():
                        ax.add_collection3d(Line3DCollection(p[edges[seen]], colors="k", linewidths=1.4, gid="outline",
                                                             zorder=2))
            else:
                ax.scatter(*p[~sig].T, c=v[~sig], cmap=cm, norm=norm, s=12, edgecolors="none", gid="map")
                if sig.any():
                    ax.scatter(*p[sig].T, c=v[sig], cmap=cm, norm=norm, s=16, edgecolors="k", linewidths=0.8,
                               gid="significant")
            setup_3d(ax, lo, hi, elev, az)
            ax.set_title(name, fontsize=9)
    else:
        from matplotlib.collections import LineCollection

        fig, ax = plt.subplots(figsize=(5.8, 4.8))
        axes = [ax]
        pairs = _segments(n, closed)
        lines = LineCollection(p[pairs], cmap=cm, norm=norm, linewidths=3.0, capstyle="round", gid="map")
        lines.set_array(v[pairs].mean(axis=1))
        ax.add_collection(lines)
        if sig.any():
            ax.scatter(*p[sig].T, s=10, c="k", zorder=3, gid="significant")
        setup_2d(ax, *limits([p]))
    fig.colorbar(ScalarMappable(norm=norm, cmap=cm), ax=axes, shrink=0.75, label=literal(label))
    if title:
        fig.suptitle(literal(title), fontsize=11)
    return fig


def group_colours(groups) -> dict:
    """A hex colour per group, in order of first appearance (tab10, then tab20)."""
    plt = pyplot()
    from matplotlib.colors import to_hex

    names = list(dict.fromkeys(str(g) for g in groups))
    cmap = plt.get_cmap("tab10" if len(names) <= 10 else "tab20")
    return {g: to_hex(cmap(k % cmap.N)) for k, g in enumerate(names)}


def _group_legend(where, colours: dict, **kw) -> None:
    """A legend of the groups' colours on ``where`` (an axes or a figure)."""
    from matplotlib.patches import Patch

    where.legend(handles=[Patch(color=c, label=literal(g)) for g, c in colours.items()], title="group", fontsize=7,
              title_fontsize=8, frameon=False, **kw)


def figure_distances(distance, names, *, rho: float, align: str, groups=None, unit: str = ""):
    """A cohort's distance heatmap (k, k): names on both axes (every m-th beyond ``HEATMAP_NAMES``), the cohort's size ``rho`` and the prealignment ``align`` in the title, the unit on the colour bar, ``groups`` as a coloured strip, coloured names and a legend."""
    plt = pyplot()
    d = np.asarray(distance, dtype=float)
    k = len(names)
    step = int(np.ceil(k / HEATMAP_NAMES))
    shown = list(range(0, k, step))
    side = min(12.0, 3.0 + 0.3 * len(shown))
    fig, ax = plt.subplots(figsize=(side + 2.2, side + 1.0), layout="constrained")
    im = ax.imshow(d, cmap="viridis", interpolation="nearest")
    unit = unit or "the members' length unit"
    fig.colorbar(im, ax=ax, shrink=0.8, label=f"flow distance ({unit})")
    labels = [literal(names[i]) for i in shown]
    ax.set_xticks(shown, labels, rotation=90, fontsize=7)
    ax.set_yticks(shown, labels, fontsize=7)
    if groups is not None:
        from matplotlib.colors import ListedColormap
        from mpl_toolkits.axes_grid1 import make_axes_locatable

        colours = group_colours(groups)
        index = {g: i for i, g in enumerate(colours)}
        for ticks in (ax.get_xticklabels(), ax.get_yticklabels()):
            for i, tick in zip(shown, ticks):
                tick.set_color(colours[str(groups[i])])
        strip = make_axes_locatable(ax).append_axes("top", size="3%", pad=0.04)
        strip.imshow([[index[str(g)] for g in groups]], cmap=ListedColormap(list(colours.values())), aspect="auto",
                     vmin=-0.5, vmax=len(colours) - 0.5, interpolation="nearest")
        strip.set_axis_off()
        strip.set_gid("groups")
        _group_legend(fig, colours, loc="outside lower center", ncols=min(len(colours), 6))
    named = "" if step == 1 else f"\none name in {step} on the axes (all in the CSV)"
    fig.suptitle(f"flow distances of {k} members (rho = {rho:.4g}, align {align}){named}", fontsize=10)
    return fig


def _place_labels(fig, ax, xy, names, *, fontsize: float = 7.0, marker_points: float = 6.0) -> int:
    """Name each point where the name overlaps no other name or point and stays inside the axes (greedy, farthest from the middle first, eight places each); returns how many are named."""
    fig.canvas.draw()  # fixes layout and limits, so pixel positions hold
    renderer = fig.canvas.get_renderer()
    xy = np.asarray(xy, dtype=float)
    pix = ax.transData.transform(xy)
    frame = ax.get_window_extent(renderer)
    r = 0.5 * marker_points * fig.dpi / 72.0
    dots = np.c_[pix - r, pix + r]
    taken = np.empty((0, 4))
    order = np.argsort(-np.linalg.norm(pix - np.median(pix, axis=0), axis=1), kind="stable")
    places = ((3, 3, "left", "bottom"), (-3, 3, "right", "bottom"), (3, -3, "left", "top"), (-3, -3, "right", "top"),
              (5, 0, "left", "center"), (-5, 0, "right", "center"), (0, 5, "center", "bottom"), (0, -5, "center", "top"))

    def hits(boxes, e):
        return bool(np.any((boxes[:, 0] < e[2]) & (boxes[:, 2] > e[0]) & (boxes[:, 1] < e[3]) & (boxes[:, 3] > e[1])))

    placed = 0
    for i in order:
        others = np.delete(dots, i, axis=0)
        for dx, dy, ha, va in places:
            t = ax.annotate(literal(names[i]), xy[i], xytext=(dx, dy), textcoords="offset points", ha=ha, va=va,
                            fontsize=fontsize, gid="member")
            b = t.get_window_extent(renderer)
            e = (b.x0, b.y0, b.x1, b.y1)
            inside = e[0] >= frame.x0 and e[1] >= frame.y0 and e[2] <= frame.x1 and e[3] <= frame.y1
            if inside and not hits(taken, e) and not hits(others, e):
                taken = np.vstack([taken, e])
                placed += 1
                break
            t.remove()
    return placed


def figure_embedding(coords, values, names, *, groups=None):
    """A cohort's classical MDS embedding (k, 2): a point per member, named where the name overlaps nothing, coloured by group; the title gives the two axes' share of the eigenvalues ``values``."""
    plt = pyplot()
    coords = np.asarray(coords, dtype=float)
    values = np.asarray(values, dtype=float)
    k = len(names)
    fig, ax = plt.subplots(figsize=(7.5 if groups is not None else 6.5, 5.8))
    if groups is None:
        ax.scatter(coords[:, 0], coords[:, 1], s=20, color="#1f6fb2", zorder=2)
    else:
        colours = group_colours(groups)
        g = np.array([str(x) for x in groups])
        for name, colour in colours.items():
            ax.scatter(coords[g == name, 0], coords[g == name, 1], s=20, color=colour, zorder=2, label=literal(name))
        ax.legend(title="group", fontsize=7, title_fontsize=8, frameon=False, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    pos = values[values > 0].sum()
    share = values[:2].clip(0).sum() / pos if pos > 0 else 0.0
    ax.set_aspect("equal", adjustable="datalim")
    ax.margins(0.12)
    ax.set(xlabel="MDS 1 (the members' length unit)", ylabel="MDS 2 (the members' length unit)")
    title = ax.set_title(f"classical MDS of the flow distances ({100 * share:.0f}% of the positive eigenvalues)",
                         fontsize=10)
    fig.tight_layout()
    placed = _place_labels(fig, ax, coords, names)
    if placed < k:
        title.set_text(title.get_text() + f"\n{placed} of {k} named (names that would overlap are left out; all in the CSV)")
    return fig


def figure_explained(explained, members: int, *, shown: int, share: float):
    """The variance the first ``shown`` principal modes explain (``explained``: each mode's share, summing to 1): bars per mode and the cumulative share, ``share`` being the one that chose ``shown``."""
    plt = pyplot()
    from matplotlib.ticker import MaxNLocator

    explained = np.asarray(explained, dtype=float)
    m = len(explained)
    shown = int(np.clip(shown, 1, m))
    idx = np.arange(1, shown + 1)
    cumulative = 100 * np.cumsum(explained)[:shown]
    fig, ax = plt.subplots(figsize=(6.4, 4.2))
    ax.bar(idx, 100 * explained[:shown], color="#1f6fb2", label="explained")
    ax.plot(idx, cumulative, "o-" if shown <= 30 else "-", color="#d62728", ms=4, label="cumulative")
    ax.axhline(100 * share, color="0.6", lw=0.8, ls=":")
    if shown <= 12:
        ax.set_xticks(idx)
    else:
        ax.xaxis.set_major_locator(MaxNLocator(nbins=12, integer=True, min_n_ticks=2))
    ax.set(xlim=(0.4, shown + 0.6), ylim=(0, 105), xlabel="mode", ylabel="% of the variance")
    ax.legend(loc="center right")
    rest = "" if shown == m else f"\nthe other {m - shown} (together {100 - cumulative[-1]:.1f}%) are in modes.csv"
    ax.set_title(f"principal modes of {members} members' flows from their mean\nmodes 1 to {shown} of {m}: "
                 f"{cumulative[-1]:.1f}% of the variance (up to {100 * share:g}%, or the modes written){rest}", fontsize=9)
    fig.tight_layout()
    return fig


def animation_frames(paths: dict, times, *, faces=None, closed: bool = True, title: str | None = None, size=(8.0, 4.0), dpi=80,
                     caption: str = "t = {:.2f}", values=None, value_range=None, value_cmap="viridis"):
    """Yield one RGB image ``(h, w, 3)`` per time, the methods (label -> (T, n, d)) side by side (the figure drawn once, the
    geometry updated); ``size`` in inches, ``caption`` formatted with each time.

    ``values`` (label -> (n,) per-vertex values, or None) colours a method's moving shape by them through
    ``value_cmap`` over ``value_range`` ((lo, hi); default: the given values' finite range): a mesh's triangles by their
    vertices' mean (shaded), a 2D curve's segments by their ends' mean; methods without values, and every method when
    ``values`` is None, are drawn as before."""
    plt = pyplot()
    times = np.asarray(times)
    check_times(paths, times)
    labels = list(paths)
    values = {k: np.asarray(v, dtype=float).reshape(-1) for k, v in (values or {}).items() if v is not None}
    for k, v in values.items():
        if k not in paths or len(v) != paths[k].shape[1]:
            raise ValueError(f"values[{k!r}]: expected one value per vertex of paths[{k!r}]")
    if values:
        from matplotlib.colors import Normalize

        vnorm = (_map_norm(np.concatenate(list(values.values()))) if value_range is None else
                 Normalize(vmin=float(value_range[0]), vmax=float(value_range[1])))
        vcmap = plt.get_cmap(value_cmap).with_extremes(bad="0.7")
    lo, hi = limits(list(paths.values()))
    three_d = next(iter(paths.values())).shape[-1] == 3
    fig = plt.figure(figsize=size, dpi=dpi)
    artists = []
    for i, label in enumerate(labels):
        pos = paths[label]
        name = "straight line" if label == "straight" else f"{label} flow" if label == "rotational" else label
        if three_d:
            from mpl_toolkits.mplot3d.art3d import Poly3DCollection

            ax = fig.add_subplot(1, len(labels), i + 1, projection="3d")
            ghost = Poly3DCollection(pos[-1][faces], facecolors=(0.6, 0.6, 0.6, 0.08), edgecolor="none")
            ax.add_collection3d(ghost)
            coll = Poly3DCollection(pos[0][faces], edgecolor="none")
            ax.add_collection3d(coll)
            setup_3d(ax, lo, hi, 20.0, -60.0)
            if label in values:  # a colour per triangle, shaded as it moves
                colour = vcmap(vnorm(values[label][np.asarray(faces)].mean(axis=1)))
                artists.append(("3d", coll, pos, lambda _, colour=colour: colour))
            else:
                artists.append(("3d", coll, pos, plt.get_cmap(METHOD_COLOURS.get(label, "viridis"))))
        else:
            ax = fig.add_subplot(1, len(labels), i + 1)
            ax.plot(*closed_loop(pos[0], closed).T, color="0.75", lw=1.0)
            ax.plot(*closed_loop(pos[-1], closed).T, color="0.55", lw=1.0)
            if label in values:  # segments coloured by their ends' mean value
                from matplotlib.collections import LineCollection

                pairs = _segments(pos.shape[1], closed)
                line = LineCollection(pos[0][pairs], cmap=vcmap, norm=vnorm, linewidths=2.2, capstyle="round")
                line.set_array(values[label][pairs].mean(axis=1))
                ax.add_collection(line)
                artists.append(("segments", line, pos, pairs))
            else:
                (line,) = ax.plot(*closed_loop(pos[0], closed).T, color="#1f6fb2", lw=2.2)
                artists.append(("2d", line, pos, None))
            setup_2d(ax, lo, hi)
        ax.set_title(literal(name), fontsize=10)
    label_text = fig.text(0.5, 0.02, "", ha="center", fontsize=10)
    if title:
        fig.suptitle(literal(title), fontsize=11)
    for k, t in enumerate(times):
        for kind, art, pos, cmap in artists:
            if kind == "3d":
                verts = pos[k][faces]
                art.set_verts(verts)
                art.set_facecolor(shade(verts, cmap(0.35)))
            elif kind == "segments":
                art.set_segments(pos[k][cmap])
            else:
                art.set_data(*closed_loop(pos[k], closed).T)
        label_text.set_text(literal(caption.format(t)))
        fig.canvas.draw()
        yield np.asarray(fig.canvas.buffer_rgba())[..., :3].copy()
    plt.close(fig)


def write_animation(path, frames, *, fps: float = 12.0) -> None:
    """Write RGB images (h, w, 3) as a looping ``.gif`` or an H.264 ``.mp4`` (imageio-ffmpeg); ffmpeg says nothing when the
    disk fills up, so the video is probed and a short one is an OutputError."""
    from ..io.provenance import line

    path = Path(path)
    frames = list(frames)
    if path.suffix.lower() == ".gif":
        from PIL import Image  # matplotlib's own dependency

        # each frame's palette by Pillow's fast octree: Pillow's default for RGB frames (median cut) takes 6x as long
        images = [Image.fromarray(np.ascontiguousarray(f[..., :3])).quantize(256, Image.Quantize.FASTOCTREE,
                                                                               dither=Image.Dither.NONE) for f in frames]
        with open(path, "wb") as fh:
            images[0].save(fh, format="GIF", save_all=True, append_images=images[1:], duration=1000.0 / fps, loop=0,
                           comment=line(ascii=True).encode("ascii"))
    elif path.suffix.lower() == ".mp4":
        ffmpeg = require("imageio_ffmpeg", f"writing {path}")
        h, w = frames[0].shape[:2]
        frames = [np.ascontiguousarray(f[: h - h % 2, : w - w % 2, :3]) for f in frames]  # H.264: even sizes
        writer = ffmpeg.write_frames(str(path), (w - w % 2, h - h % 2), fps=fps, codec="libx264", macro_block_size=2,
                                     ffmpeg_log_level="error", output_params=["-metadata", f"comment={line()}"])
        writer.send(None)
        try:
            for f in frames:
                writer.send(f)
        finally:
            writer.close()
        try:
            count, _ = ffmpeg.count_frames_and_secs(str(path))
        except (RuntimeError, OSError):
            count = 0
        if count != len(frames):
            from ..io.atomic import OutputError

            raise OutputError(f"{path}: ffmpeg wrote {count} of {len(frames)} frames (no space left on device, or a "
                              "file-size limit?)")
    else:
        raise ValueError(f"{path}: animations are written as .gif or .mp4")
