"""Pictures and animations with matplotlib (headless, Agg), written with imageio.

* 2D: the paper's Fig. 4 style, one axes per method with S[t] drawn thicker as t grows, and Fig. 2
  style, the centres of rotation beside the shapes.
* 3D: shaded snapshots of S[t] at a few times, the same camera and scale for every panel; the
  animation uses the same renderer.

matplotlib's 3D axes draw with the painter's algorithm, which is enough for the closed, convex-ish
surfaces of this field at the sizes a picture can show (it needs no GPU and no display).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .drawing import METHOD_COLOURS, check_times, closed_loop, limits, pyplot, save_figure, setup_3d, shade
from .io._optional import require

__all__ = [
    "draw_curves",
    "figure_curves",
    "figure_centers",
    "figure_snapshots",
    "animation_frames",
    "write_animation",
    "save_figure",
]


def draw_curves(ax, pos, times, *, closed: bool = True, cmap="viridis", lo=None, hi=None) -> None:
    """Draw S[t] for each time on ``ax``, the line thickening and its colour advancing with t.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        2D axes to draw on.
    pos : array_like, shape (T, n, 2)
        S[t] for each of ``times``.
    times : array_like, shape (T,)
        The times; the earliest is drawn thinnest, the latest thickest.
    closed : bool
        Join each curve's last vertex to its first.
    cmap : str
        matplotlib colour map along t.
    lo, hi : array_like, shape (2,), optional
        Axis limits (both or neither); by default matplotlib's.

    Examples
    --------
    >>> from rotflow import shapes
    >>> from rotflow.drawing import pyplot
    >>> e = shapes.ellipse(16)
    >>> fig, ax = pyplot().subplots()
    >>> draw_curves(ax, np.stack([e, 1.5 * e]), [0.0, 1.0])
    >>> len(ax.lines)
    2
    >>> pyplot().close(fig)
    """
    plt = pyplot()
    cm = plt.get_cmap(cmap)
    times = np.asarray(times, dtype=float)
    span = max(times.max() - times.min(), 1e-12)
    for k, t in enumerate(times):
        u = (t - times.min()) / span
        ax.plot(*closed_loop(pos[k], closed).T, color=cm(0.1 + 0.75 * u), lw=0.6 + 2.6 * u, solid_capstyle="round")
    if lo is not None:
        ax.set_xlim(lo[0], hi[0])
        ax.set_ylim(lo[1], hi[1])
    ax.set_aspect("equal")
    ax.set_xticks([])
    ax.set_yticks([])


def figure_curves(paths: dict, times, *, closed: bool = True, title: str | None = None, centers=None):
    """Fig. 4 style: per method, S[t] for each time, the line thickening with t.

    Parameters
    ----------
    paths : dict of str -> ndarray (T, n, 2)
        Positions over ``times`` for each method label.
    times : array_like, shape (T,)
        The times of the shapes in ``paths``.
    closed : bool
        Closed curves (the last vertex joins the first).
    title : str, optional
        Figure title.
    centers : ndarray (n, 2), optional
        Centres of rotation to draw (purple) in the first panel (Fig. 2 style).

    Returns
    -------
    matplotlib.figure.Figure

    Examples
    --------
    >>> from rotflow import shapes
    >>> from rotflow.drawing import pyplot
    >>> e = shapes.ellipse(16)
    >>> fig = figure_curves({"rotational": np.stack([e, e + 1.0])}, [0.0, 1.0], title="a shift")
    >>> len(fig.axes)
    1
    >>> pyplot().close(fig)
    """
    plt = pyplot()
    times = np.asarray(times)
    check_times(paths, times)
    lo, hi = limits(list(paths.values()) + ([centers[np.isfinite(centers).all(1)]] if centers is not None else []))
    aspect = float(np.clip((hi[1] - lo[1]) / (hi[0] - lo[0]), 0.3, 2.0))
    fig, axes = plt.subplots(1, len(paths), figsize=(4.2 * len(paths), 4.2 * aspect + 0.6), squeeze=False)
    for ax, (label, pos) in zip(axes[0], paths.items()):
        draw_curves(ax, pos, times, closed=closed, cmap=METHOD_COLOURS.get(label, "viridis"))
        if centers is not None and ax is axes[0][0]:
            c = centers[np.isfinite(centers).all(1)]
            ax.plot(*closed_loop(c, closed).T, color="#8e44ad", lw=1.0, ls=":", marker=".", ms=3, label="centres of rotation")
            ax.legend(loc="best", fontsize=8, frameon=False)
        ax.set_xlim(lo[0], hi[0])
        ax.set_ylim(lo[1], hi[1])
        ax.set_aspect("equal")
        ax.set_title(f"{label} flow" if label != "straight" else "straight line", fontsize=10)
        ax.set_xticks([])
        ax.set_yticks([])
    if title:
        fig.suptitle(title, fontsize=11, parse_math=False)
    fig.tight_layout()
    return fig


def figure_centers(p0, p1, centers, mid, *, closed: bool = True, title: str | None = None):
    """Fig. 2 style: S[0] and S[1] (black), their centres of rotation (purple), S[0.5] dashed.

    Parameters
    ----------
    p0, p1 : array_like, shape (n, 2)
        S[0] and S[1].
    centers : ndarray, shape (n, 2)
        Centres of rotation (rows that are not finite, from vertices that do not turn, are left out).
    mid : array_like, shape (n, 2)
        S[0.5].
    closed : bool
        Closed curves.
    title : str, optional
        Axes title.

    Returns
    -------
    matplotlib.figure.Figure

    Examples
    --------
    >>> from rotflow import flow_between, shapes
    >>> from rotflow.drawing import pyplot
    >>> e = shapes.ellipse(16)
    >>> e1 = shapes.similarity_2d(e, angle=1.0, scale=1.5, translation=(3.0, 0.0))
    >>> f = flow_between(e, e1, align="none")
    >>> fig = figure_centers(e, e1, f.centers, f.positions(0.5))
    >>> pyplot().close(fig)
    """
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(4.5, 4.5))
    ax.plot(*closed_loop(p0, closed).T, color="k", lw=1.0, label="S[0]")
    ax.plot(*closed_loop(p1, closed).T, color="k", lw=2.0, label="S[1]")
    ok = np.isfinite(centers).all(1)
    ax.plot(*closed_loop(centers[ok], closed).T, color="#8e44ad", lw=1.2, label="centres C")
    ax.plot(*closed_loop(mid, closed).T, color="#2a7ab9", lw=1.5, ls="--", label="S[0.5]")
    ax.set_aspect("equal")
    ax.legend(fontsize=8, frameon=False)
    ax.set_xticks([])
    ax.set_yticks([])
    if title:
        ax.set_title(title, fontsize=10, parse_math=False)
    fig.tight_layout()
    return fig


def figure_snapshots(paths: dict, faces, times, *, title: str | None = None, elev=20.0, azim=-60.0):
    """3D snapshots: one row per method, one column per time, shaded, one camera for all.

    Parameters
    ----------
    paths : dict of str -> ndarray, shape (T, n, 3)
        Positions over ``times`` per method.
    faces : array_like of int, shape (m, 3)
        Shared triangles.
    times : array_like, shape (T,)
        The times of the shapes.
    title : str, optional
        Figure title.
    elev, azim : float
        Camera elevation and azimuth in degrees.

    Returns
    -------
    matplotlib.figure.Figure

    Examples
    --------
    >>> from rotflow import shapes
    >>> from rotflow.drawing import pyplot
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
            ax.set_title(f"{'straight' if label == 'straight' else label}  t = {t:.2f}", fontsize=8)
    if title:
        fig.suptitle(title, fontsize=11, parse_math=False)
    fig.subplots_adjust(left=0, right=1, bottom=0, top=0.9 if title else 0.95, wspace=0, hspace=0.1)
    return fig


def figure_collisions(shots: dict, *, faces=None, closed: bool = True, title: str | None = None, elev=20.0, azim=-60.0):
    """The shape at each method's first collision, the colliding elements in red and the points marked.

    ``shots`` maps a method to ``(t, positions (n, d), contacts)``, contacts as
    :meth:`rotflow.collisions.Contact.to_dict` gives them (``None`` for a collision-free path: the
    shape is drawn at t = 0.5 and the panel says so).
    """
    plt = pyplot()
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    fig = plt.figure(figsize=(4.6 * len(shots), 4.4))
    for k, (label, (t, pos, contacts)) in enumerate(shots.items()):
        pos = np.asarray(pos)
        d = pos.shape[-1]
        marked = set()
        for c in contacts or ():
            marked.update(c["elements"][0])
            marked.update(c["elements"][1])
        pts = np.array([c["point"] for c in contacts or ()]).reshape(-1, d)
        state = "collision-free" if not contacts else f"first collision t* = {t:.4f}"
        if d == 3:
            ax = fig.add_subplot(1, len(shots), k + 1, projection="3d")
            if faces is not None:
                f = np.asarray(faces)
                hit = np.array([bool(set(row) & marked) and len(set(row) & marked) >= 2 for row in f.tolist()])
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
        ax.set_title(f"{label}: {state}", fontsize=9)
    if title:
        fig.suptitle(title, fontsize=11, parse_math=False)
    return fig


def animation_frames(paths: dict, times, *, faces=None, closed: bool = True, title: str | None = None, size=(8.0, 4.0), dpi=80):
    """Yield RGB images ``(h, w, 3)``, one per time, the methods side by side (2D or 3D).

    One figure is drawn once and only the geometry is updated per frame.

    Parameters
    ----------
    paths : dict of str -> ndarray, shape (T, n, d)
        Positions over ``times`` per method (d = 2 or 3).
    times : array_like, shape (T,)
        The times, printed under each frame.
    faces : array_like of int, shape (m, 3), optional
        Shared triangles (3D).
    closed : bool
        Closed curves (2D).
    title : str, optional
        Figure title.
    size : tuple of float
        Figure size in inches.
    dpi : float
        Pixels per inch.

    Yields
    ------
    ndarray, shape (h, w, 3), uint8

    Examples
    --------
    >>> from rotflow import shapes
    >>> e = shapes.ellipse(16)
    >>> frames = list(animation_frames({"rotational": np.stack([e, e + 1.0])}, [0.0, 1.0], size=(2, 1), dpi=20))
    >>> len(frames), frames[0].shape
    (2, (20, 40, 3))
    """
    plt = pyplot()
    times = np.asarray(times)
    check_times(paths, times)
    labels = list(paths)
    lo, hi = limits(list(paths.values()))
    three_d = next(iter(paths.values())).shape[-1] == 3
    fig = plt.figure(figsize=size, dpi=dpi)
    artists = []
    for i, label in enumerate(labels):
        pos = paths[label]
        name = "straight line" if label == "straight" else f"{label} flow"
        if three_d:
            from mpl_toolkits.mplot3d.art3d import Poly3DCollection

            ax = fig.add_subplot(1, len(labels), i + 1, projection="3d")
            ghost = Poly3DCollection(pos[-1][faces], facecolors=(0.6, 0.6, 0.6, 0.08), edgecolor="none")
            ax.add_collection3d(ghost)
            coll = Poly3DCollection(pos[0][faces], edgecolor="none")
            ax.add_collection3d(coll)
            setup_3d(ax, lo, hi, 20.0, -60.0)
            artists.append(("3d", coll, pos, plt.get_cmap(METHOD_COLOURS.get(label, "viridis"))))
        else:
            ax = fig.add_subplot(1, len(labels), i + 1)
            ax.plot(*closed_loop(pos[0], closed).T, color="0.75", lw=1.0)
            ax.plot(*closed_loop(pos[-1], closed).T, color="0.55", lw=1.0)
            (line,) = ax.plot(*closed_loop(pos[0], closed).T, color="#1f6fb2", lw=2.2)
            ax.set_xlim(lo[0], hi[0])
            ax.set_ylim(lo[1], hi[1])
            ax.set_aspect("equal")
            ax.set_xticks([])
            ax.set_yticks([])
            artists.append(("2d", line, pos, None))
        ax.set_title(name, fontsize=10)
    label_text = fig.text(0.5, 0.02, "", ha="center", fontsize=10)
    if title:
        fig.suptitle(title, fontsize=11, parse_math=False)
    for k, t in enumerate(times):
        for kind, art, pos, cmap in artists:
            if kind == "3d":
                verts = pos[k][faces]
                art.set_verts(verts)
                art.set_facecolor(shade(verts, cmap(0.35)))
            else:
                art.set_data(*closed_loop(pos[k], closed).T)
        label_text.set_text(f"t = {t:.2f}")
        fig.canvas.draw()
        yield np.asarray(fig.canvas.buffer_rgba())[..., :3].copy()
    plt.close(fig)


def write_animation(path, frames, *, fps: float = 12.0) -> None:
    """Write images to ``.gif`` (looping) or ``.mp4`` (H.264 through imageio-ffmpeg).

    A GIF is encoded in memory and written through Python, so a full disk is an OSError; ffmpeg
    writes the MP4 itself and reports nothing when its disk fills up, so the written video is probed
    and a short one is an error.

    Parameters
    ----------
    path : str or os.PathLike
        Output file, ``.gif`` or ``.mp4``.
    frames : iterable of ndarray, shape (h, w, 3)
        RGB images (see :func:`animation_frames`).
    fps : float
        Frames per second.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> images = [np.full((8, 8, 3), v, dtype=np.uint8) for v in (0, 255)]
    >>> with tempfile.TemporaryDirectory() as d:
    ...     write_animation(pathlib.Path(d) / "a.gif", images, fps=2)
    ...     print(sorted(p.name for p in pathlib.Path(d).iterdir()))
    ['a.gif']
    """
    from .io.provenance import line

    iio = require("imageio.v3", f"writing {path}")
    path = Path(path)
    frames = list(frames)
    if path.suffix.lower() == ".gif":  # its comment extension records the version and command line
        data = iio.imwrite("<bytes>", np.stack(frames), extension=".gif", duration=1000.0 / fps, loop=0,
                           comment=line(ascii=True).encode("ascii"))
        with open(path, "wb") as fh:
            fh.write(data)
    elif path.suffix.lower() == ".mp4":
        ffmpeg = require("imageio_ffmpeg", f"writing {path}")
        # H.264 wants even sizes
        h, w = frames[0].shape[:2]
        frames = [np.ascontiguousarray(f[: h - h % 2, : w - w % 2, :3]) for f in frames]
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
            raise ValueError(f"{path}: ffmpeg wrote {count} of {len(frames)} frames (no space left on device, or a file-size limit?)")
    else:
        raise ValueError(f"{path}: animations are written as .gif or .mp4")
