"""The paper's experiments remade from shapes built in code: each ``fig*`` returns ``(numbers, figure)``
(a dict of figures for Fig. 5), :func:`theory` checks section 2's equations on parameter grids and
:func:`sweeps` runs the shape-dependent Fig. 4 cases over their parameter.
"""

from __future__ import annotations

import numpy as np

from ... import metrics, shapes, so2
from ...correspondence import best_cyclic_shift
from ...plot.drawing import closed_loop, pyplot, setup_2d
from ...fit import fit_similarity
from ...flow import RotationalFlow
from ...interpolate import flow_between
from ...neighbours import mesh_edges
from ...so3 import matrix_from_axis_angle
from . import measures

__all__ = ["fig1", "fig2", "fig4", "sweeps", "fig5", "fig6", "fig7", "theory", "TIMES", "BEND_K", "AFFINE"]

TIMES = np.linspace(0.0, 1.0, 41)
DRAW = np.linspace(0.0, 1.0, 6)
#: Fig. 4: the bend of the bottom row's curves, and the full affine map of center 4
BEND_K = 0.5
AFFINE = np.array([[1.4, 0.6], [-0.3, 0.9]])


def _angle_at(c, p, q) -> float:
    """Signed angle from p - c to q - c."""
    u, v = np.asarray(p) - c, np.asarray(q) - c
    return float(np.arctan2(u[0] * v[1] - u[1] * v[0], u @ v))


def fig1():
    """Fig. 1's three panes: an oriented point's arc, the geometry of eq. 1, and resumption."""
    x0, x1 = np.array([[0.0, 0.0]]), np.array([[3.0, 1.0]])
    e0, e1 = so2.matrix_from_angle([0.3]), so2.matrix_from_angle([0.3 + 2.0])
    f = RotationalFlow(x0, e0, x1, e1)
    t_res = 0.4
    g = RotationalFlow(f.positions(t_res), f.frames(t_res), x1, e1)
    s = np.linspace(0, 1, 41)
    resumed = g.positions(s)[:, 0]
    on_arc = f.positions(t_res + s * (1 - t_res))[:, 0]
    c = f.centers[0]
    theta = float(f.angles[0])
    path = f.positions(TIMES)[:, 0]
    point_turn = np.array([_angle_at(c, x0[0], p) for p in path])
    frame_turn = so2.wrap_angle(so2.angle_from_matrix(f.frames(TIMES)[:, 0]) - 0.3)
    xt = f.positions(t_res)[0]
    numbers = {
        "resumption_max_error": float(np.abs(resumed - on_arc).max()),
        "radius_spread": float(np.ptp(np.linalg.norm(path - c, axis=1))),
        "subtended_error": abs(_angle_at(c, x0[0], x1[0]) - theta),
        "concurrency_error": float(np.abs(so2.wrap_angle(point_turn - frame_turn)).max()),
        "resumed_angle_error": abs(_angle_at(c, xt, x1[0]) - (1 - t_res) * theta),
        "resumed_centre_error": float(np.abs(g.centers[0] - c).max()),
        "theta": theta,
    }
    plt = pyplot()
    fig, axes = plt.subplots(1, 3, figsize=(12.5, 4.3))
    blue, light, purple = "#1f3f8f", "#8fb3e0", "#8e44ad"

    def frame(ax, p, e, colour, size=0.45):
        ax.arrow(*p, *(size * e[:, 0]), head_width=0.07, color=colour, length_includes_head=True)
        ax.plot(*np.c_[p, p + size * e[:, 1]], color=colour, ls=":", lw=1.4)

    ax = axes[0]
    ax.plot(*path.T, color=light, lw=1.0)
    for t in np.linspace(0.2, 0.8, 4):
        frame(ax, f.positions(t)[0], f.frames(t)[0], light)
    for p, e, name in ((x0[0], e0[0], "x0, E0"), (x1[0], e1[0], "x1, E1")):
        frame(ax, p, e, blue)
        ax.plot(*p, "o", color=blue, ms=4)
        ax.annotate(name, p, textcoords="offset points", xytext=(6, -12), fontsize=8)
    ax.set_title("left: the point and its frame turn together", fontsize=9)
    ax = axes[1]
    xbar, dx = 0.5 * (x0[0] + x1[0]), x1[0] - x0[0]
    perp = so2.perp(dx / np.linalg.norm(dx))
    r = np.linalg.norm(x0[0] - c)
    u = np.linspace(0, 2 * np.pi, 200)
    ax.plot(c[0] + r * np.cos(u), c[1] + r * np.sin(u), color="0.85", lw=0.8)
    ax.plot(*path.T, color=blue, lw=1.6)
    ax.plot(*np.c_[x0[0], x1[0]], color="0.5", lw=0.8, ls="--")
    ax.plot(*np.c_[xbar - 1.2 * perp, xbar + 2.6 * perp], color="0.5", lw=0.8, ls="-.")
    ax.plot(*np.c_[x0[0], c, x1[0]], color=purple, lw=1.0)
    a0 = np.arctan2(*(x0[0] - c)[::-1])
    arc = a0 + np.linspace(0, theta, 30)
    ax.plot(c[0] + 0.4 * np.cos(arc), c[1] + 0.4 * np.sin(arc), color=purple, lw=1.0)
    ax.annotate("theta", c + 0.55 * np.array([np.cos(a0 + theta / 2), np.sin(a0 + theta / 2)]), fontsize=8, color=purple)
    for p, name in ((x0[0], "x0"), (x1[0], "x1"), (xbar, "x-bar"), (c, "c")):
        ax.plot(*p, "o", color=purple if name == "c" else blue, ms=4)
        ax.annotate(name, p, textcoords="offset points", xytext=(5, 4), fontsize=8)
    ax.annotate("x-bar + alpha x_perp", xbar + 2.0 * perp, fontsize=7, color="0.4")
    inset = ax.inset_axes([0.68, 0.02, 0.3, 0.3])
    frame(inset, np.zeros(2), e0[0], blue, 1.0)
    frame(inset, np.zeros(2), e1[0], light, 1.0)
    setup_2d(inset, (-1.1, -1.1), (1.1, 1.1))
    inset.set_title("E0 to E1: theta", fontsize=7)
    ax.set_title("centre: c on the bisector, angle x0-c-x1 = theta (eq. 1)", fontsize=9)
    ax = axes[2]
    ax.plot(*path.T, color=light, lw=1.0, label="f: x0 to x1")
    ax.plot(*resumed.T, color="#c0392b", lw=2.5, ls=(0, (3, 3)), label=f"g: from x_{t_res} to x1")
    frame(ax, xt, f.frames(t_res)[0], blue)
    ax.plot(*np.c_[xt, c, x1[0]], color=purple, lw=0.8)
    ax.plot(*c, "+", color=purple, ms=10)
    ax.annotate(f"x_{t_res}, E_{t_res}", xt, textcoords="offset points", xytext=(6, -12), fontsize=8)
    ax.legend(fontsize=7, frameon=False, loc="upper left")
    ax.set_title("right: resumed from x_t, the path stays on the arc", fontsize=9)
    lo, hi = np.minimum(path.min(0), c) - 0.6, np.maximum(path.max(0), c) + 0.6
    for ax in axes:
        setup_2d(ax, lo, hi)
    fig.suptitle("Fig. 1: rotational flow of one oriented point in the plane", fontsize=10)
    fig.tight_layout()
    return numbers, fig


def fig2(phi=2.2, sigma=1.6, tau=(3.0, 1.5)):
    """A curve, a similar copy, their centres of rotation (a similar curve), rotations about them."""
    s0 = shapes.bladder(80)
    s1 = shapes.similarity_2d(s0, angle=phi, scale=sigma, translation=tau)
    flow = flow_between(s0, s1, align="none")
    c = flow.centers
    sim = fit_similarity(s0, c)
    # eq. (7)'s linear part: C = sigma' R_{phi'} S0 + const, sigma' = (sigma - 1) / (2 sin(phi/2))
    sp = (sigma - 1) / (2 * np.sin(phi / 2))
    expected_angle = so2.wrap_angle((np.pi + phi) / 2 + (0.0 if sp > 0 else np.pi))
    rotated = {psi: c + so2.rotate(psi, s0 - c) for psi in (0.5, 1.0, 1.5, 2.0)}  # Theorem 2: S0 rotated about C by psi
    x = flow.positions(TIMES)
    scale2 = fit_similarity(s0[None], x).scale ** 2
    numbers = {
        "centres_procrustes_residual": float(metrics.procrustes_residual(s0, c)),
        "centres_scale": float(sim.scale),
        "centres_scale_eq5": float(abs(sp)),
        "centres_angle": float(so2.angle_from_matrix(sim.rotation)),
        "centres_angle_eq6": float(expected_angle),
        "rotations_about_centres_max_residual": float(max(metrics.procrustes_residual(s0, r) for r in rotated.values())),
        "similar_max_residual": float(metrics.procrustes_over_time(flow, TIMES).max()),
        "eq8_max_error": float(np.abs(scale2 - measures.scale2_eq8(TIMES, phi, sigma)).max()),
        "eq7_corrected_error": float(np.abs(c - measures.centres_eq7(s0, phi, sigma, tau)).max()),
        "eq7_printed_error": float(np.abs(c - measures.centres_eq7(s0, phi, sigma, tau, printed=True)).max()),
        "t": TIMES,
        "scale2": scale2,
        "scale2_eq8": measures.scale2_eq8(TIMES, phi, sigma),
    }
    plt = pyplot()
    fig, axes = plt.subplots(1, 3, figsize=(11, 3.8))
    ax = axes[0]
    ax.plot(*closed_loop(s0, True).T, "k", lw=1)
    ax.plot(*closed_loop(s1, True).T, "k", lw=2)
    ax.plot(*closed_loop(c, True).T, color="#8e44ad", lw=1.5)
    ax.set_title("S[0], S[1] and their centres C", fontsize=9)
    ax = axes[1]
    ax.plot(*closed_loop(s0, True).T, "k", lw=1)
    ax.plot(*closed_loop(c, True).T, color="#8e44ad", lw=1.5)
    for r in rotated.values():
        ax.plot(*closed_loop(r, True).T, color="0.4", lw=0.8)
    ax.set_title("S[0] rotated about C (Theorem 2)", fontsize=9)
    ax = axes[2]
    ax.plot(*closed_loop(s0, True).T, "k", lw=1)
    ax.plot(*closed_loop(s1, True).T, "k", lw=2)
    ax.plot(*closed_loop(flow.positions(0.5), True).T, color="#1f6fb2", lw=1.5, ls="--")
    ax.set_title("S[0.5] (dashed)", fontsize=9)
    for ax in axes:
        setup_2d(ax)
    fig.suptitle("Fig. 2: the centres of rotation of similar curves form a similar curve", fontsize=10)
    fig.tight_layout()
    return numbers, fig


def _bent_pair(k):
    e = shapes.ellipse(64, 2.0, 1.0)
    return shapes.bend(e, k), shapes.bend(e, -k) + [0.0, 0.6]


def _affine_target(e, strength=1.0):
    a = np.eye(2) + strength * (AFFINE - np.eye(2))
    return e @ a.T + [3.0, 1.0]


def _fig4_cases():
    e = shapes.ellipse(64, 2.0, 1.0)
    rigid = shapes.similarity_2d(e, angle=2.0, translation=(5.0, 1.0))
    b0, b1 = _bent_pair(BEND_K)
    order, _ = best_cyclic_shift(b0, b1, allow_reverse=True)
    return [
        ("top 1: congruent (rigid)", e, rigid, {}),
        ("top 2: scaling only", e, 1.8 * e, {}),
        ("top 3: full similarity", e, shapes.similarity_2d(e, angle=1.2, scale=1.6, translation=(4.0, 2.0)), {}),
        ("top 4: rigid, corrupted correspondence", e, np.roll(rigid, 10, axis=0), {}),
        ("center 1: affine scaling + translation", e, e * [1.2, 2.0] + [4.0, 0.0], {}),
        ("center 2: affine scaling + rotation", e, (e * [1.3, 2.2]) @ so2.matrix_from_angle(1.0).T, {}),
        ("center 3: bending", e, shapes.bend(e, 0.5) + [3.0, 0.0], {}),
        ("center 4: full affine", e, _affine_target(e), {}),
        ("bottom 1: concave to convex", b0, b1, {}),
        ("bottom 2: through the ellipse at t = 0.5", b0, b1, {"keys": [(e, 0.5)]}),
        ("bottom 3: prealigned, through the ellipse", b0, b1, {"keys": [(e + 0.5 * (b0.mean(0) + b1.mean(0)), 0.5)], "align": "translate"}),
        ("bottom 4: correspondence repaired", b0, b1[order], {}),
    ]


def _at(times, t):
    return int(np.argmin(np.abs(times - t)))


def _pane_numbers(name, a, b, flow):
    e = shapes.ellipse(64, 2.0, 1.0)
    x = flow.positions(TIMES)
    area = metrics.polygon_area(x)
    i, j = np.triu_indices(len(a), 1)
    d0 = np.linalg.norm(a[i] - a[j], axis=1)
    dt = np.linalg.norm(x[:, i] - x[:, j], axis=-1)
    sim = fit_similarity(a[None], x)
    dent = np.array([measures.indentation(p) for p in x])
    h, q1, q3 = _at(TIMES, 0.5), _at(TIMES, 0.25), _at(TIMES, 0.75)
    tips = [measures.end_protrusions(x[k]) for k in (h, q1, q3)]
    inner = slice(1, -1)
    return {
        "pane": name,
        "max_similarity_residual": float(metrics.procrustes_over_time(flow, TIMES).max()),
        "max_distance_change": float(np.abs(dt - d0).max() / d0.max()),
        "max_rotation_of_fit": float(np.abs(so2.angle_from_matrix(sim.rotation)).max()),
        "max_translation_of_fit": float(np.linalg.norm(sim.translation, axis=-1).max()),
        "min_area_ratio": float(area.min() / min(area[0], area[-1])),
        "max_area_ratio": float(area.max() / max(area[0], area[-1])),
        "folds": int(metrics.summarize(flow, TIMES)["folds"]),
        "indentation_excess": float(dent[inner].max() - max(dent[0], dent[-1])),
        "max_conic_residual": float(max(measures.conic_residual(p) for p in x[inner])),
        "max_bent_ellipse_residual": float(max(measures.bent_ellipse_residual(p, e)[0] for p in x[::5])) if name.startswith("bottom") else float("nan"),
        "tips_min_t0.5": min(tips[0]), "tips_max_t0.5": max(tips[0]),
        "tips_min_t0.25_0.75": min(tips[1] + tips[2]), "tips_max_t0.25_0.75": max(tips[1] + tips[2]),
        "max_turn_deg": float(np.degrees(np.abs(flow.angles).max())) if hasattr(flow, "angles") else float("nan"),
    }


def fig4():
    """All twelve panes: similar, non-similar and concave-to-convex interpolations of ellipses."""
    rows = []
    plt = pyplot()
    from ...plot.figures import draw_curves

    fig, axes = plt.subplots(3, 4, figsize=(13, 8.2))
    extra = {}
    for ax, (name, a, b, kw) in zip(axes.ravel(), _fig4_cases()):
        flow = flow_between(a, b, **{"align": "none", **kw})
        rows.append(_pane_numbers(name, a, b, flow))
        draw_curves(ax, flow.positions(DRAW), DRAW)
        if name.startswith("top 3"):
            c = flow.centers
            extra["top3_centres_residual"] = float(metrics.procrustes_residual(a, c))
            ax.plot(*closed_loop(c, True).T, color="#8e44ad", lw=1.2, ls=":", marker=".", ms=2, label="centres of rotation")
            ax.legend(fontsize=6, frameon=False, loc="lower right")
        ax.set_title(name, fontsize=8)
    fig.suptitle("Fig. 4: rotational flows between curves (line thickness grows with t)", fontsize=10)
    fig.tight_layout()
    return {"panes": rows, **extra}, fig


def sweeps(strengths=np.arange(0.0, 3.01, 0.25), bends=np.round(np.arange(0.2, 0.951, 0.05), 2)):
    """Fig. 4's shape-dependent statements over a range of their parameter."""
    e = shapes.ellipse(64, 2.0, 1.0)
    strengths, bends = np.asarray(strengths, dtype=float), np.asarray(bends, dtype=float)
    dent = []
    for s in strengths:
        x = flow_between(e, _affine_target(e, s), align="none").positions(TIMES[1:-1])
        dent.append(max(measures.indentation(p) for p in x))
    out = {"strength": strengths, "indentation": np.array(dent), "bend": bends}
    turn = []
    for rule in ("canonical", "consistent"):
        tips, folds = [], []
        for k in bends:
            b0, b1 = _bent_pair(k)
            flow = flow_between(b0, b1, align="none", axis_sign=rule)
            tips.append(min(measures.end_protrusions(flow.positions(0.5))))
            folds.append(int(metrics.summarize(flow, TIMES)["folds"]))
            if rule == "canonical":
                turn.append(float(np.degrees(np.abs(flow.angles).max())))
        out[f"tips_{rule}"] = np.array(tips)
        out[f"folds_{rule}"] = np.array(folds)
    out["max_turn_deg"] = np.array(turn)
    plt = pyplot()
    from ...plot.figures import draw_curves

    fig = plt.figure(figsize=(13, 6.4))
    ax = fig.add_subplot(2, 4, (1, 2))
    ax.plot(strengths, 100 * out["indentation"], marker=".", color="#1f6fb2")
    ax.axhline(1.0, color="0.6", lw=0.8, ls=":")
    ax.axvline(1.0, color="0.6", lw=0.8, ls="--")
    ax.set_xlabel("strength s of the affine map I + s (A - I)  (Fig. 4 center 4: s = 1)", fontsize=8)
    ax.set_ylabel("deepest indentation, % of width", fontsize=8)
    ax.set_title("center 4: an indentation forms as the map grows", fontsize=9)
    ax = fig.add_subplot(2, 4, (3, 4))
    for rule, style in (("canonical", dict(color="#c0392b", marker="o", label="each vertex the short way (paper)")),
                        ("consistent", dict(color="#1f6fb2", marker=".", ls="--", label="consistent turning (rotflow)"))):
        ax.plot(bends, out[f"tips_{rule}"], **style)
    ax.axvline(BEND_K, color="0.6", lw=0.8, ls="--")
    ax.set_yticks([1, 2])
    ax.set_xlabel("bend k  (Fig. 4 bottom: k = 0.5)", fontsize=8)
    ax.set_ylabel("tips at each end of S[0.5]", fontsize=8)
    ax.legend(fontsize=7, frameon=False)
    ax.set_title("bottom 1: a pair of protrusions at each end", fontsize=9)
    pick_s = strengths[np.argmax(out["indentation"])]
    k_show = next((k for k, n in zip(bends, out["tips_canonical"]) if n >= 2), bends[-1])
    shows = [(f"center 4 at s = {pick_s:g}", e, _affine_target(e, pick_s), {}),
             (f"bottom 1 at k = {k_show:g}, short way", *_bent_pair(k_show), {"axis_sign": "canonical"}),
             (f"bottom 1 at k = {k_show:g}, consistent", *_bent_pair(k_show), {"axis_sign": "consistent"})]
    for n, (title, a, b, kw) in enumerate(shows):
        ax = fig.add_subplot(2, 4, 5 + n)
        draw_curves(ax, flow_between(a, b, align="none", **kw).positions(DRAW), DRAW)
        ax.set_title(title, fontsize=8)
    fig.suptitle("Fig. 4, swept: where the paper's center 4 and bottom 1 behaviour appears", fontsize=10)
    fig.tight_layout()
    return out, fig


SIM_AXIS = np.array([1.0, 1.0, 1.0]) / np.sqrt(3.0)
SIM = dict(angle=np.radians(100.0), scale=1.5, translation=np.array([3.0, 1.0, 2.0]))


def _surface():
    return shapes.ellipsoid((2.0, 1.0, 0.6), 2)


def _similar(p, angle, scale, translation):
    return scale * p @ matrix_from_axis_angle(SIM_AXIS, angle).T + translation


def _non_similar(p, turn=0.9, bend=0.35):
    return shapes.bend(p * [1.2, 0.8, 1.1], bend, axis=0, up=2) @ matrix_from_axis_angle([0, 0, 1], turn).T + [2.0, 0.0, 1.0]


def _fa_pair(p0, p1, faces, times=TIMES, **kw):
    return {m: metrics.fa_over_time(flow_between(p0, p1, faces=faces, method=m, align="none", **kw), times) for m in ("rotational", "straight")}


def fig5():
    """3D flows between similar and between non-similar surfaces (snapshots, both methods)."""
    from ...plot.figures import figure_snapshots

    p, f = _surface()
    figs = {}
    for key, p1 in (("similar", _similar(p, **SIM)), ("non-similar", _non_similar(p))):
        paths = {m: flow_between(p, p1, faces=f, method=m, align="none").positions(np.linspace(0, 1, 5)) for m in ("rotational", "straight")}
        figs[key] = figure_snapshots(paths, f, np.linspace(0, 1, 5), title=f"Fig. 5 ({key} surfaces)")
    return {}, figs


NEAR_180 = np.r_[np.arange(0, 161, 10), np.arange(164, 181, 2)]
NON_SIMILAR_TURNS = np.arange(0, 181, 10)


def fig6(angles_deg=NEAR_180, scales=np.geomspace(0.25, 4.0, 13), turns_deg=NON_SIMILAR_TURNS, frame_noise=0.02):
    """FA of S[0] -> S[t]: over t (similar pair); max over t vs scale; vs angle; over t (non-similar)."""
    p, f = _surface()
    angles_deg, scales, turns_deg = (np.asarray(v, dtype=float) for v in (angles_deg, scales, turns_deg))
    over_t = _fa_pair(p, _similar(p, **SIM), f)
    by_scale = {m: [] for m in over_t}
    for s in scales:
        for m, fa in _fa_pair(p, _similar(p, SIM["angle"], s, SIM["translation"]), f).items():
            by_scale[m].append(fa.max())
    by_angle = {m: [] for m in over_t}
    closed_form, noisy, proc_noisy, flipped = [], {"canonical": [], "consistent": []}, {"canonical": [], "consistent": []}, []
    rng = np.random.default_rng(0)
    v = rng.normal(size=(len(p), 3))
    noise = matrix_from_axis_angle(v / np.linalg.norm(v, axis=1, keepdims=True), np.full(len(p), frame_noise))
    e0 = np.broadcast_to(np.eye(3), (len(p), 3, 3))
    for a in angles_deg:
        q = _similar(p, np.radians(a), SIM["scale"], SIM["translation"])
        for m, fa in _fa_pair(p, q, f).items():
            by_angle[m].append(fa.max())
        closed_form.append(measures.fa_similar_3d(TIMES, np.radians(a), SIM["scale"]).max() if a > 0 else 0.0)
        e1 = matrix_from_axis_angle(SIM_AXIS, np.radians(a)) @ noise
        for rule in noisy:
            fl = RotationalFlow(p, e0, q, e1, axis_sign=rule, edges=mesh_edges(f, len(p)) if rule == "consistent" else None)
            noisy[rule].append(metrics.fa_over_time(fl, TIMES).max())
            proc_noisy[rule].append(metrics.procrustes_over_time(fl, TIMES).max())
            if rule == "canonical":
                flipped.append(int(np.sum(fl.axes @ SIM_AXIS < 0)))
    non = _fa_pair(p, _non_similar(p), f)
    sweep = {k: [] for k in ("rot_monotone", "rot_argmax_t", "straight_argmax_t", "straight_excess", "rot_below_fraction")}
    for turn in turns_deg:
        fa = _fa_pair(p, _non_similar(p, np.radians(turn)), f)
        r, s_ = fa["rotational"], fa["straight"]
        sweep["rot_monotone"].append(float(np.all(np.diff(r) >= -1e-12)))
        sweep["rot_argmax_t"].append(TIMES[np.argmax(r)])
        sweep["straight_argmax_t"].append(TIMES[np.argmax(s_)])
        sweep["straight_excess"].append(s_.max() - s_[-1])
        sweep["rot_below_fraction"].append(np.mean(r[1:-1] < s_[1:-1]))
    numbers = {
        "t": TIMES,
        "fa_similar_rotational": over_t["rotational"], "fa_similar_straight": over_t["straight"],
        "fa_similar_closed_form": measures.fa_similar_3d(TIMES, SIM["angle"], SIM["scale"]),
        "procrustes_similar_rotational": metrics.procrustes_over_time(flow_between(p, _similar(p, **SIM), faces=f, align="none"), TIMES),
        "procrustes_similar_straight": metrics.procrustes_over_time(flow_between(p, _similar(p, **SIM), faces=f, method="straight", align="none"), TIMES),
        "scales": scales, "maxfa_scale_rotational": np.array(by_scale["rotational"]),
        "maxfa_scale_straight": np.array(by_scale["straight"]),
        "maxfa_scale_closed_form": np.array([measures.fa_similar_3d(TIMES, SIM["angle"], s).max() for s in scales]),
        "angles_deg": angles_deg, "maxfa_angle_rotational": np.array(by_angle["rotational"]),
        "maxfa_angle_straight": np.array(by_angle["straight"]), "maxfa_angle_closed_form": np.array(closed_form),
        "maxfa_angle_noisy_canonical": np.array(noisy["canonical"]), "maxfa_angle_noisy_consistent": np.array(noisy["consistent"]),
        "procrustes_angle_noisy_canonical": np.array(proc_noisy["canonical"]),
        "procrustes_angle_noisy_consistent": np.array(proc_noisy["consistent"]),
        "flipped_axes_noisy_canonical": np.array(flipped), "frame_noise": frame_noise, "vertices": len(p),
        "fa_nonsimilar_rotational": non["rotational"], "fa_nonsimilar_straight": non["straight"],
        "turns_deg": turns_deg, **{f"turn_{k}": np.array(v_) for k, v_ in sweep.items()},
    }
    plt = pyplot()
    fig, axes = plt.subplots(2, 4, figsize=(14, 6.6))
    style = {"rotational": dict(color="#1f6fb2", label="rotational flow"), "straight": dict(color="#c0392b", ls="--", label="straight line")}
    top = axes[0]
    for m in style:
        top[0].plot(TIMES, numbers[f"fa_similar_{m}"], **style[m])
        top[1].plot(scales, numbers[f"maxfa_scale_{m}"], marker=".", **style[m])
        top[2].plot(angles_deg, numbers[f"maxfa_angle_{m}"], marker=".", **style[m])
        top[3].plot(TIMES, numbers[f"fa_nonsimilar_{m}"], **style[m])
    for ax, (title, xl) in zip(top, (("similar pair: FA over t", "t"), ("max over t of FA vs scale", "scale"),
                                     ("max over t of FA vs angle", "rotation angle (degrees)"), ("non-similar pair: FA over t", "t"))):
        ax.set_title(title, fontsize=9)
        ax.set_xlabel(xl, fontsize=8)
        ax.set_ylabel("FA", fontsize=8)
        ax.tick_params(labelsize=7)
    top[1].set_xscale("log", base=2)
    top[0].legend(fontsize=7, frameon=False)
    low = axes[1]
    low[0].plot(angles_deg, numbers["maxfa_angle_rotational"], color="#1f6fb2", marker=".", label="rotational flow")
    low[0].plot(angles_deg, numbers["maxfa_angle_closed_form"], color="k", lw=0.8, ls=":", label="closed form (eq. 8, axial)")
    low[0].set_title("rotational flow only, exact frames", fontsize=9)
    low[1].semilogy(angles_deg, numbers["maxfa_angle_noisy_canonical"], color="#c0392b", marker="o", ms=3, label="each vertex the short way")
    low[1].semilogy(angles_deg, numbers["maxfa_angle_noisy_consistent"], color="#1f6fb2", marker=".", ls="--", label="consistent turning")
    low[1].set_title(f"frames with {frame_noise:g} rad noise", fontsize=9)
    for ax in low[:2]:
        ax.set_xlabel("rotation angle (degrees)", fontsize=8)
        ax.set_ylabel("max over t of FA", fontsize=8)
        ax.legend(fontsize=7, frameon=False)
    low[2].plot(turns_deg, numbers["turn_straight_excess"], color="#c0392b", marker=".", label="straight: interior max - FA(1)")
    low[2].plot(turns_deg, numbers["turn_rot_below_fraction"], color="#1f6fb2", marker=".", label="fraction of t with rotational < straight")
    low[2].plot(turns_deg, numbers["turn_rot_monotone"], color="k", lw=0.8, ls=":", label="rotational monotone (1 = yes)")
    low[2].axvline(np.degrees(0.9), color="0.6", lw=0.8, ls="--")
    low[2].set_xlabel("turn of the non-similar target about z (degrees)", fontsize=8)
    low[2].set_title("non-similar pair, swept", fontsize=9)
    low[2].legend(fontsize=6, frameon=False)
    low[3].plot(TIMES, numbers["procrustes_similar_rotational"], **style["rotational"])
    low[3].plot(TIMES, numbers["procrustes_similar_straight"], **style["straight"])
    low[3].set_title("similar pair: Procrustes residual of S[t]", fontsize=9)
    low[3].set_xlabel("t", fontsize=8)
    for ax in low:
        ax.tick_params(labelsize=7)
    fig.suptitle("Fig. 6: fractional anisotropy of S[0] -> S[t] (top: the paper's panes; bottom: what lies behind them)", fontsize=10)
    fig.tight_layout()
    return numbers, fig


def fig7():
    """An m-rep interpolation and its implied boundary (bent, twisted, shrinking: an exhalation-like change)."""
    from ...medial import bend_model, ellipsoid_model, twist_model
    from ...medial.boundary import boundary_mesh, smooth_boundary
    from ...medial.flow import medial_flows
    from ...plot.medial import figure_medial

    a = ellipsoid_model(5, 9)
    b = twist_model(bend_model(a, 0.35), 0.25).transformed(matrix_from_axis_angle([0, 0, 1], 0.6), [0.5, 0.8, 0.3], 0.85)
    flows = medial_flows(a, b)
    _, coarse = boundary_mesh(a)
    vols = {m: np.array([metrics.mesh_volume(*smooth_boundary(fl.model(t), 2, faces=coarse)) for t in DRAW]) for m, fl in flows.items()}
    rot = flows["rotational"]
    normal_err, radius_err = 0.0, 0.0
    m0, m1 = rot.model(0.0), rot.model(1.0)
    for t in DRAW:
        m = rot.model(t)
        d = m.up_dirs - m.down_dirs
        d = d / np.linalg.norm(d, axis=1, keepdims=True)
        e1 = rot.frames(t)[:, :, 0]
        normal_err = max(normal_err, float(np.arcsin(np.clip(np.linalg.norm(np.cross(d, e1), axis=1), 0, 1)).max()))
        for key in ("up_lengths", "down_lengths"):
            r0, r1, rt = getattr(m0, key), getattr(m1, key), getattr(m, key)
            radius_err = max(radius_err, float(np.abs(rt / (r0 * (r1 / r0) ** t) - 1).max()))
    fig = figure_medial(rot, np.linspace(0, 1, 5), title="Fig. 7: an m-rep interpolation and its boundary")
    return {"t": DRAW, "volume_rotational": vols["rotational"], "volume_straight": vols["straight"],
            "spoke_normal_error": normal_err, "radius_geometric_error": radius_err}, fig


def theory(phis=np.linspace(-np.pi, np.pi, 17), sigmas=(0.25, 0.5, 0.8, 1.25, 2.0, 4.0), psis=np.linspace(-3.0, 3.0, 13)):
    """The equations of section 2 checked on grids of the similarity's angle and scale."""
    rng = np.random.default_rng(11)
    s0 = shapes.bladder(40)
    out = {}
    # eq. 3: equal frames -> straight line; and the limit theta -> 0
    x0, x1 = rng.normal(size=(20, 2)), rng.normal(size=(20, 2))
    e = so2.matrix_from_angle(rng.uniform(-3, 3, 20))
    straight = x0 + TIMES[:, None, None] * (x1 - x0)
    out["eq3_equal_frames_error"] = float(np.abs(RotationalFlow(x0, e, x1, e).positions(TIMES) - straight).max())
    tiny = RotationalFlow(x0, e, x1, so2.matrix_from_angle(so2.angle_from_matrix(e) + 1e-7))
    out["eq3_limit_error"] = float(np.abs(tiny.positions(TIMES) - straight).max())
    # eq. 4: similarity invariance of f, for random oriented points and similarities
    worst = 0.0
    for _ in range(20):
        ang, sc, tau = rng.uniform(-3, 3), rng.uniform(0.3, 3), rng.normal(size=2)
        r = so2.matrix_from_angle(ang)
        e0, e1 = so2.matrix_from_angle(rng.uniform(-3, 3, 20)), so2.matrix_from_angle(rng.uniform(-3, 3, 20))
        f = RotationalFlow(x0, e0, x1, e1)
        g = RotationalFlow(sc * x0 @ r.T + tau, r @ e0, sc * x1 @ r.T + tau, r @ e1)
        worst = max(worst, float(np.abs(g.positions(TIMES) - (sc * f.positions(TIMES) @ r.T + tau)).max()),
                    float(np.abs(g.frames(TIMES) - r @ f.frames(TIMES)).max()))
    out["eq4_error"] = worst
    # Theorems 1-3 over the grid
    mono, cases, min_s2, rev, t2, e9, e7 = 0, 0, np.inf, 0.0, 0.0, 0.0, 0.0
    f0 = flow_between(s0, s0 + 1.0, align="none").frames(0.0)  # S[0]'s curve frames; S[1]'s are R_phi times them
    for phi in np.asarray(phis, dtype=float):
        if abs(phi) < 1e-9:
            continue
        for sig in sigmas:
            s1 = shapes.similarity_2d(s0, angle=phi, scale=sig, translation=(2.0, -1.0))
            f1 = so2.matrix_from_angle(phi) @ f0
            fwd, back = RotationalFlow(s0, f0, s1, f1), RotationalFlow(s1, f1, s0, f0)
            rev = max(rev, float(np.abs(fwd.centers - back.centers).max() / np.ptp(s0, axis=0).max()))
            e7 = max(e7, float(np.abs(fwd.centers - measures.centres_eq7(s0, phi, sig, (2.0, -1.0))).max()))
            s2 = fit_similarity(s0[None], fwd.positions(TIMES)).scale ** 2
            slope = np.diff(s2)
            cases += 1
            mono += bool(np.all(np.sign(slope) == np.sign(sig - 1)))
            min_s2 = min(min_s2, float(s2.min()))
            psi = np.asarray(psis, dtype=float)  # Theorem 2: rotate S0 by psi about nu = S1
            mu = s1 + np.einsum("kij,nj->kni", so2.matrix_from_angle(psi), s0 - s1)
            t2 = max(t2, float(np.max(metrics.procrustes_residual(s0[None], mu))))
            e9 = max(e9, float(np.abs(fit_similarity(s0[None], mu).scale ** 2 - measures.scale2_eq9(phi, sig, psi)).max()))
    out.update(monotone_cases=mono, cases=cases, min_scale2=min_s2, reverse_centres_error=rev, theorem2_residual=t2, eq9_error=e9,
               eq7_grid_error=e7)
    # the slope of eq. 8 at the ends when |phi| = pi (the closed form's derivative)
    h = 1e-6
    out["endpoint_slope_at_pi"] = float(max(abs(measures.scale2_eq8(h, np.pi, 2.0) - 1) / h,
                                            abs(measures.scale2_eq8(1.0, np.pi, 2.0) - measures.scale2_eq8(1 - h, np.pi, 2.0)) / h))
    # sigma = 1: the centres collapse to the one centre of the rigid motion
    rigid = flow_between(s0, shapes.similarity_2d(s0, angle=1.3, translation=(2.0, 1.0)), align="none")
    out["rigid_centres_spread"] = float(np.ptp(rigid.centers, axis=0).max() / np.ptp(s0, axis=0).max())
    # eq. 10: in 3D the point turns by t phi about z in the plane normal to z and moves linearly along z
    p0, p1 = rng.normal(size=(30, 3)), rng.normal(size=(30, 3))
    axes_ = rng.normal(size=(30, 3))
    axes_ /= np.linalg.norm(axes_, axis=1, keepdims=True)
    ang = rng.uniform(0.1, 3.0, 30)
    w = rng.normal(size=(30, 3))
    ea = matrix_from_axis_angle(w / np.linalg.norm(w, axis=1, keepdims=True), rng.uniform(0, 3, 30))
    eb = matrix_from_axis_angle(axes_, ang) @ ea
    f3 = RotationalFlow(p0, ea, p1, eb)
    err = 0.0
    for i in range(30):
        z = axes_[i]
        u = np.cross(z, [1.0, 0.0, 0.0] if abs(z[0]) < 0.9 else [0.0, 1.0, 0.0])
        u /= np.linalg.norm(u)
        basis = np.c_[u, np.cross(z, u)]
        f2 = RotationalFlow((p0[i] @ basis)[None], np.eye(2)[None], (p1[i] @ basis)[None], so2.matrix_from_angle([ang[i]]))
        expect = f2.positions(TIMES)[:, 0] @ basis.T + ((1 - TIMES) * (p0[i] @ z) + TIMES * (p1[i] @ z))[:, None] * z
        err = max(err, float(np.abs(f3.positions(TIMES)[:, i] - expect).max()))
    out["eq10_error"] = err
    # section 2.2: between similar surfaces S[0] -> S[t] is affine (linear in homogeneous coordinates)
    p, faces = _surface()
    x = flow_between(p, _similar(p, **SIM), faces=faces, align="none").positions(TIMES)
    h0 = np.c_[p, np.ones(len(p))]
    res = [np.abs(h0 @ np.linalg.lstsq(h0, xt, rcond=None)[0] - xt).max() for xt in x]
    out["affine_3d_residual"] = float(max(res) / np.ptp(p, axis=0).max())
    return out
