"""The medial figures: a model's interpolation (hubs, spokes and boundary over time) and its frames."""

from __future__ import annotations

import numpy as np

from ..medial.boundary import boundary_mesh, smooth_boundary

__all__ = ["figure_medial"]


def figure_medial(flow, times, *, title=None, iterations: int = 2):
    """Fig. 7 style: top row the model (hubs, up/down/crest spokes), bottom row its boundary.

    Parameters
    ----------
    flow : MedialFlow or MedialStraightFlow
    times : array_like
        One column per time.
    title : str, optional
    iterations : int
        Subdivision steps of the drawn boundary.

    Examples
    --------
    >>> from rotflow.plot.drawing import pyplot
    >>> from rotflow.medial import bend_model, ellipsoid_model
    >>> from rotflow.medial.flow import medial_flows
    >>> a = ellipsoid_model(3, 5)
    >>> fig = figure_medial(medial_flows(a, bend_model(a, 0.3))["rotational"], [0.0, 1.0], iterations=1)
    >>> len(fig.axes)
    4
    >>> pyplot().close(fig)
    """
    from .drawing import limits, literal, pyplot, setup_3d, shade
    from mpl_toolkits.mplot3d.art3d import Line3DCollection, Poly3DCollection

    plt = pyplot()
    times = np.atleast_1d(np.asarray(times, dtype=float))
    models = [flow.model(t) for t in times]
    _, coarse = boundary_mesh(flow.model0)
    surfaces = [smooth_boundary(m, iterations, faces=coarse) for m in models]
    lo, hi = limits([s[0] for s in surfaces])
    fig = plt.figure(figsize=(2.4 * len(times), 4.8))
    for k, (t, m, (v, f)) in enumerate(zip(times, models, surfaces)):
        ax = fig.add_subplot(2, len(times), k + 1, projection="3d")
        ax.scatter(*m.hubs.T, s=4, color="k", depthshade=False)
        for ends, base, colour in ((m.up_ends(), m.hubs, "#1f6fb2"), (m.down_ends(), m.hubs, "#c0392b"),
                                   (m.crest_ends(), m.crest_bases, "#27ae60")):
            ax.add_collection3d(Line3DCollection(np.stack([base, ends], axis=1), colors=colour, linewidths=0.8))
        setup_3d(ax, lo, hi, 25.0, -60.0)
        ax.set_title(f"t = {t:.2f}", fontsize=9)
        ax = fig.add_subplot(2, len(times), len(times) + k + 1, projection="3d")
        verts = v[f]
        ax.add_collection3d(Poly3DCollection(verts, facecolors=shade(verts, (0.85, 0.55, 0.45)), edgecolor="none"))
        setup_3d(ax, lo, hi, 25.0, -60.0)
    if title:
        fig.suptitle(literal(title), fontsize=11)
    fig.subplots_adjust(left=0, right=1, bottom=0, top=0.9, wspace=0, hspace=0.05)
    return fig
