"""The paper's experiments, remade from shapes built in code (Figs. 1, 2, 4, 5, 6, 7).

Each ``fig*`` function returns ``(numbers, figure)``: ``numbers`` is a dict of arrays and scalars
(written as CSV by :func:`rotflow.experiments.report.reproduce`), the figure a matplotlib figure
or None. :func:`claims` turns the numbers into the paper's claims with a verdict each.
"""

from __future__ import annotations

import numpy as np

from .. import metrics, shapes, so2
from ..correspondence import best_cyclic_shift
from ..fit import fit_similarity
from ..flow import RotationalFlow
from ..interpolate import flow_between
from ..so3 import matrix_from_axis_angle

__all__ = ["fig1", "fig2", "fig4", "fig5", "fig6", "fig7", "claims", "TIMES"]

TIMES = np.linspace(0.0, 1.0, 41)
DRAW = np.linspace(0.0, 1.0, 6)


def _plt():
    from ..drawing import pyplot as get

    return get()


def _scale_eq8(t, phi, sigma):
    s2 = np.sin(phi / 2)
    return 1 + (sigma - 1) ** 2 / (2 * s2**2) - (sigma - 1) / s2 * (np.sin(phi / 2 - t * phi) - s2 + (sigma - 1) / (2 * s2) * np.cos(t * phi))


# -- Fig. 1 ----------------------------------------------------------------------------------------

def fig1():
    """One oriented point's arc, and resumption from x_t continuing on the same arc."""
    x0, x1 = np.array([[0.0, 0.0]]), np.array([[3.0, 1.0]])
    e0, e1 = so2.matrix_from_angle([0.3]), so2.matrix_from_angle([0.3 + 2.0])
    f = RotationalFlow(x0, e0, x1, e1)
    t_res = 0.4
    g = RotationalFlow(f.positions(t_res), f.frames(t_res), x1, e1)
    s = np.linspace(0, 1, 41)
    resumed = g.positions(s)[:, 0]
    on_arc = f.positions(t_res + s * (1 - t_res))[:, 0]
    c = f.centers[0]
    numbers = {
        "resumption_max_error": float(np.abs(resumed - on_arc).max()),
        "radius_spread": float(np.ptp(np.linalg.norm(f.positions(TIMES)[:, 0] - c, axis=1))),
        "theta": float(f.angles[0]),
    }
    plt = _plt()
    fig, ax = plt.subplots(figsize=(4.6, 4.2))
    path = f.positions(TIMES)[:, 0]
    ax.plot(*path.T, color="0.6", lw=1.0, label="x_t, t in [0, 1]")
    ax.plot(*resumed.T, color="#c0392b", lw=2.5, ls=(0, (3, 3)), label=f"resumed from x_{t_res}")
    for t in DRAW:
        p, e = f.positions(t)[0], f.frames(t)[0]
        ax.arrow(*p, *(0.45 * e[:, 0]), head_width=0.06, color="#1f6fb2", length_includes_head=True)
        ax.arrow(*p, *(0.45 * e[:, 1]), head_width=0.06, color="#1f6fb2", ls=":", length_includes_head=True)
    ax.plot(*c, "+", color="#8e44ad", ms=10, label="centre c (eq. 1)")
    ax.set_aspect("equal")
    ax.legend(fontsize=7, frameon=False, loc="upper left")
    ax.set_title("Fig. 1: an oriented point's arc and its resumption", fontsize=9)
    return numbers, fig


# -- Fig. 2 ----------------------------------------------------------------------------------------

def fig2(phi=2.2, sigma=1.6, tau=(3.0, 1.5)):
    """A curve, a similar copy, their centres of rotation (a similar curve), rotations about them."""
    s0 = shapes.bladder(80)
    s1 = shapes.similarity_2d(s0, angle=phi, scale=sigma, translation=tau)
    flow = flow_between(s0, s1, align="none")  # the paper's own flow
    c = flow.centers
    sim = fit_similarity(s0, c)
    # eq. (7)'s linear part: C = sigma' R_{phi'} S0 + const, sigma' = (sigma - 1) / (2 sin(phi/2))
    sp = (sigma - 1) / (2 * np.sin(phi / 2))
    expected_angle = so2.wrap_angle((np.pi + phi) / 2 + (0.0 if sp > 0 else np.pi))
    rotated = {}
    for psi in (0.5, 1.0, 1.5, 2.0):  # Theorem 2: rotate S0 about the similar set C by psi
        rotated[psi] = c + so2.rotate(psi, s0 - c)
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
        "eq8_max_error": float(np.abs(scale2 - _scale_eq8(TIMES, phi, sigma)).max()),
        "t": TIMES,
        "scale2": scale2,
        "scale2_eq8": _scale_eq8(TIMES, phi, sigma),
    }
    plt = _plt()
    from ..drawing import closed_loop as _closed

    fig, axes = plt.subplots(1, 3, figsize=(11, 3.8))
    ax = axes[0]
    ax.plot(*_closed(s0, True).T, "k", lw=1)
    ax.plot(*_closed(s1, True).T, "k", lw=2)
    ax.plot(*_closed(c, True).T, color="#8e44ad", lw=1.5)
    ax.set_title("S[0], S[1] and their centres C", fontsize=9)
    ax = axes[1]
    ax.plot(*_closed(s0, True).T, "k", lw=1)
    ax.plot(*_closed(c, True).T, color="#8e44ad", lw=1.5)
    for r in rotated.values():
        ax.plot(*_closed(r, True).T, color="0.4", lw=0.8)
    ax.set_title("S[0] rotated about C (Theorem 2)", fontsize=9)
    ax = axes[2]
    ax.plot(*_closed(s0, True).T, "k", lw=1)
    ax.plot(*_closed(s1, True).T, "k", lw=2)
    ax.plot(*_closed(flow.positions(0.5), True).T, color="#1f6fb2", lw=1.5, ls="--")
    ax.set_title("S[0.5] (dashed)", fontsize=9)
    for ax in axes:
        ax.set_aspect("equal")
        ax.set_xticks([])
        ax.set_yticks([])
    fig.suptitle("Fig. 2: the centres of rotation of similar curves form a similar curve", fontsize=10)
    fig.tight_layout()
    return numbers, fig


# -- Fig. 4 ----------------------------------------------------------------------------------------

def _fig4_cases():
    e = shapes.ellipse(64, 2.0, 1.0)
    rigid = shapes.similarity_2d(e, angle=2.0, translation=(5.0, 1.0))
    k = 0.5
    b0, b1 = shapes.bend(e, k), shapes.bend(e, -k) + [0.0, 0.6]
    order, _ = best_cyclic_shift(b0, b1, allow_reverse=True)
    return [
        ("top 1: congruent (rigid)", e, rigid, {}),
        ("top 2: scaling only", e, 1.8 * e, {}),
        ("top 3: full similarity", e, shapes.similarity_2d(e, angle=1.2, scale=1.6, translation=(4.0, 2.0)), {}),
        ("top 4: rigid, corrupted correspondence", e, np.roll(rigid, 10, axis=0), {}),
        ("center 1: affine scaling + translation", e, e * [1.2, 2.0] + [4.0, 0.0], {}),
        ("center 2: affine scaling + rotation", e, (e * [1.3, 2.2]) @ so2.matrix_from_angle(1.0).T, {}),
        ("center 3: bending", e, shapes.bend(e, 0.5) + [3.0, 0.0], {}),
        ("center 4: full affine", e, e @ np.array([[1.4, 0.6], [-0.3, 0.9]]).T + [3.0, 1.0], {}),
        ("bottom 1: concave to convex", b0, b1, {}),
        ("bottom 2: through the ellipse at t = 0.5", b0, b1, {"keys": [(e, 0.5)]}),
        ("bottom 3: prealigned, through the ellipse", b0, b1, {"keys": [(e + 0.5 * (b0.mean(0) + b1.mean(0)), 0.5)], "align": "translate"}),
        ("bottom 4: correspondence repaired", b0, b1[order], {}),
    ]


def fig4():
    """All twelve panes: similar, non-similar and concave-to-convex interpolations of ellipses."""
    rows = []
    plt = _plt()
    from ..plots import draw_curves

    fig, axes = plt.subplots(3, 4, figsize=(13, 8.2))
    for ax, (name, a, b, kw) in zip(axes.ravel(), _fig4_cases()):
        flow = flow_between(a, b, **{"align": "none", **kw})
        x = flow.positions(TIMES)
        area = metrics.polygon_area(x)
        i, j = np.triu_indices(len(a), 1)
        d0 = np.linalg.norm(a[i] - a[j], axis=1)
        dt = np.linalg.norm(x[:, i] - x[:, j], axis=-1)
        rows.append({
            "pane": name,
            "max_similarity_residual": float(metrics.procrustes_over_time(flow, TIMES).max()),
            "max_distance_change": float(np.abs(dt - d0).max() / d0.max()),
            "min_area_ratio": float(area.min() / min(area[0], area[-1])),
            "max_area_ratio": float(area.max() / max(area[0], area[-1])),
            "folds": int(metrics.summarize(flow, TIMES)["folds"]),
        })
        draw_curves(ax, flow.positions(DRAW), DRAW)
        ax.set_title(name, fontsize=8)
    fig.suptitle("Fig. 4: rotational flows between curves (line thickness grows with t)", fontsize=10)
    fig.tight_layout()
    return {"panes": rows}, fig


# -- Figs. 5 and 6 ---------------------------------------------------------------------------------

SIM_AXIS = np.array([1.0, 1.0, 1.0]) / np.sqrt(3.0)
SIM = dict(angle=np.radians(100.0), scale=1.5, translation=np.array([3.0, 1.0, 2.0]))


def _surface():
    return shapes.ellipsoid((2.0, 1.0, 0.6), 2)


def _similar(p, angle, scale, translation):
    return scale * p @ matrix_from_axis_angle(SIM_AXIS, angle).T + translation


def _non_similar(p):
    return shapes.bend(p * [1.2, 0.8, 1.1], 0.35, axis=0, up=2) @ matrix_from_axis_angle([0, 0, 1], 0.9).T + [2.0, 0.0, 1.0]


def _fa_pair(p0, p1, faces, times=TIMES):
    return {m: metrics.fa_over_time(flow_between(p0, p1, faces=faces, method=m, align="none"), times) for m in ("rotational", "straight")}


def fig5():
    """3D flows between similar and between non-similar surfaces (snapshots, both methods)."""
    from ..plots import figure_snapshots

    p, f = _surface()
    figs = {}
    for key, p1 in (("similar", _similar(p, **SIM)), ("non-similar", _non_similar(p))):
        paths = {m: flow_between(p, p1, faces=f, method=m, align="none").positions(np.linspace(0, 1, 5)) for m in ("rotational", "straight")}
        figs[key] = figure_snapshots(paths, f, np.linspace(0, 1, 5), title=f"Fig. 5 ({key} surfaces)")
    return {}, figs


def fig6(angles_deg=np.arange(0, 181, 10), scales=np.geomspace(0.25, 4.0, 13)):
    """FA of S[0] -> S[t]: over t (similar pair); max over t vs scale; vs angle; over t (non-similar)."""
    p, f = _surface()
    over_t = _fa_pair(p, _similar(p, **SIM), f)
    by_scale = {m: [] for m in over_t}
    for s in scales:
        for m, fa in _fa_pair(p, _similar(p, SIM["angle"], s, SIM["translation"]), f).items():
            by_scale[m].append(fa.max())
    by_angle = {m: [] for m in over_t}
    for a in angles_deg:
        for m, fa in _fa_pair(p, _similar(p, np.radians(a), SIM["scale"], SIM["translation"]), f).items():
            by_angle[m].append(fa.max())
    non = _fa_pair(p, _non_similar(p), f)
    numbers = {
        "t": TIMES,
        "fa_similar_rotational": over_t["rotational"], "fa_similar_straight": over_t["straight"],
        "scales": np.asarray(scales), "maxfa_scale_rotational": np.array(by_scale["rotational"]),
        "maxfa_scale_straight": np.array(by_scale["straight"]),
        "angles_deg": np.asarray(angles_deg, dtype=float), "maxfa_angle_rotational": np.array(by_angle["rotational"]),
        "maxfa_angle_straight": np.array(by_angle["straight"]),
        "fa_nonsimilar_rotational": non["rotational"], "fa_nonsimilar_straight": non["straight"],
    }
    plt = _plt()
    fig, axes = plt.subplots(1, 4, figsize=(14, 3.4))
    style = {"rotational": dict(color="#1f6fb2", label="rotational flow"), "straight": dict(color="#c0392b", ls="--", label="straight line")}
    for m in style:
        axes[0].plot(TIMES, numbers[f"fa_similar_{m}"], **style[m])
        axes[1].plot(scales, numbers[f"maxfa_scale_{m}"], marker=".", **style[m])
        axes[2].plot(angles_deg, numbers[f"maxfa_angle_{m}"], marker=".", **style[m])
        axes[3].plot(TIMES, numbers[f"fa_nonsimilar_{m}"], **style[m])
    for ax, (title, xl) in zip(axes, (("similar pair: FA over t", "t"), ("max over t of FA vs scale", "scale"),
                                      ("max over t of FA vs angle", "rotation angle (degrees)"), ("non-similar pair: FA over t", "t"))):
        ax.set_title(title, fontsize=9)
        ax.set_xlabel(xl, fontsize=8)
        ax.set_ylabel("FA", fontsize=8)
        ax.tick_params(labelsize=7)
    axes[1].set_xscale("log", base=2)
    axes[0].legend(fontsize=7, frameon=False)
    fig.suptitle("Fig. 6: fractional anisotropy of S[0] -> S[t]", fontsize=10)
    fig.tight_layout()
    return numbers, fig


def fig7():
    """An m-rep interpolation and its implied boundary (bent, twisted, shrinking: an exhalation-like change)."""
    from ..medial import bend_model, ellipsoid_model, twist_model
    from ..medial.boundary import boundary_mesh, smooth_boundary
    from ..medial.outputs import figure_medial, medial_flows

    a = ellipsoid_model(5, 9)
    b = twist_model(bend_model(a, 0.35), 0.25).transformed(matrix_from_axis_angle([0, 0, 1], 0.6), [0.5, 0.8, 0.3], 0.85)
    flows = medial_flows(a, b)
    _, coarse = boundary_mesh(a)
    vols = {m: np.array([metrics.mesh_volume(*smooth_boundary(fl.model(t), 2, faces=coarse)) for t in DRAW]) for m, fl in flows.items()}
    fig = figure_medial(flows["rotational"], np.linspace(0, 1, 5), title="Fig. 7: an m-rep interpolation and its boundary")
    return {"t": DRAW, "volume_rotational": vols["rotational"], "volume_straight": vols["straight"]}, fig


# -- claims ----------------------------------------------------------------------------------------

def claims(n1, n2, n4, n6, n7) -> list[dict]:
    """The paper's claims beside the measured numbers, each with ``holds`` True or False."""
    panes = {r["pane"].split(":")[0]: r for r in n4["panes"]}
    out = []

    def add(claim, measured, holds, where):
        out.append({"claim": claim, "measured": measured, "holds": bool(holds), "where": where})

    sim_res = max(panes[k]["max_similarity_residual"] for k in ("top 1", "top 2", "top 3"))
    sim_res = max(sim_res, n2["similar_max_residual"])
    add("2D: between similar curves every S[t] is similar to S[0] (Theorem 3)",
        f"max Procrustes residual over t = {sim_res:.2e}", sim_res < 1e-9, "Fig. 2, Fig. 4 top 1-3")
    dist = panes["top 1"]["max_distance_change"]
    add("2D: between congruent curves size and shape are kept", f"max change of a vertex distance / diameter = {dist:.2e}",
        dist < 1e-9, "Fig. 4 top 1")
    add("2D: the squared scale of S[t] follows eq. 8", f"max |scale^2 - eq. 8| = {n2['eq8_max_error']:.2e}",
        n2["eq8_max_error"] < 1e-9, "Fig. 2")
    mono = np.all(np.diff(n2["scale2"]) > 0)
    add("2D: for sigma > 1 the scale grows monotonically in t", f"scale^2 from {n2['scale2'][0]:.3f} to {n2['scale2'][-1]:.3f}, strictly increasing: {bool(mono)}",
        mono, "Fig. 2")
    add("2D: the centres of rotation form a curve similar to S[0] (Theorem 1)",
        f"Procrustes residual of C = {n2['centres_procrustes_residual']:.2e}", n2["centres_procrustes_residual"] < 1e-9, "Fig. 2")
    add("2D: its scale is |sigma - 1| / (2 sin(phi/2)) (eq. 5)",
        f"{n2['centres_scale']:.12f} vs {n2['centres_scale_eq5']:.12f}", abs(n2["centres_scale"] - n2["centres_scale_eq5"]) < 1e-9, "Fig. 2")
    ang_err = abs(float(so2.wrap_angle(n2["centres_angle"] - n2["centres_angle_eq6"])))
    add("2D: its rotation is (pi + phi)/2 (eq. 6; plus pi when sigma' < 0)", f"|angle - eq. 6| = {ang_err:.2e} rad", ang_err < 1e-9, "Fig. 2")
    add("2D: rotating a shape about a similar set gives a similar shape (Theorem 2, eq. 9)",
        f"max Procrustes residual = {n2['rotations_about_centres_max_residual']:.2e}", n2["rotations_about_centres_max_residual"] < 1e-9, "Fig. 2")
    add("2D: a corrupted correspondence breaks the shape", f"max similarity residual = {panes['top 4']['max_similarity_residual']:.3f}",
        panes["top 4"]["max_similarity_residual"] > 1e-2, "Fig. 4 top 4")
    add("2D: with the correspondence repaired, the concave-to-convex pair is a rigid rotation",
        f"max similarity residual = {panes['bottom 4']['max_similarity_residual']:.2e}", panes["bottom 4"]["max_similarity_residual"] < 1e-9, "Fig. 4 bottom 4")
    add("resumption: from (x_t, E_t) the flow continues on the same arc (2.1.2)", f"max deviation = {n1['resumption_max_error']:.2e}",
        n1["resumption_max_error"] < 1e-12, "Fig. 1")
    ratio_s = np.array(n6["maxfa_scale_straight"]) / np.maximum(n6["maxfa_scale_rotational"], 1e-300)
    ok_s = np.all(np.array(n6["maxfa_scale_rotational"]) < np.array(n6["maxfa_scale_straight"]))
    add("3D: rotational flow's max FA is below the straight line's for every sampled scale",
        f"min ratio straight / rotational = {ratio_s.min():.2f} (over {len(ratio_s)} scales 0.25 to 4)", ok_s, "Fig. 6 inner left")
    ra, sa, angs = (np.array(n6[k]) for k in ("maxfa_angle_rotational", "maxfa_angle_straight", "angles_deg"))
    inner = angs > 0
    ok_a = np.all(ra[inner] < sa[inner])
    add("3D: rotational flow's max FA is below the straight line's for every sampled angle",
        f"min ratio straight / rotational = {np.min(sa[inner] / np.maximum(ra[inner], 1e-300)):.2f} (angles 10 to 180 degrees; both 0 at 0)",
        ok_a, "Fig. 6 inner right")
    small = ra[(angs > 0) & (angs <= 90)].max()
    add("3D: near 180 degrees the rotational flow loses its ability to keep shape",
        f"max FA {ra[-1]:.3f} at 180 degrees vs at most {small:.3f} up to 90 degrees (straight line: {sa[-1]:.3f} at 180)",
        ra[-1] > 2 * small, "Fig. 6 inner right")
    rn, sn = np.array(n6["fa_nonsimilar_rotational"]), np.array(n6["fa_nonsimilar_straight"])
    mono_r = np.all(np.diff(rn) >= -1e-12)
    add("3D non-similar pair: FA of the rotational flow is monotone in t with its maximum at t = 1",
        f"monotone: {bool(mono_r)}; argmax at t = {n6['t'][np.argmax(rn)]:.2f}", mono_r and np.argmax(rn) == len(rn) - 1, "Fig. 6 right")
    interior = sn.max() > sn[-1] + 1e-9
    add("3D non-similar pair: the straight line shows a spurious interior maximum of FA",
        f"max FA {sn.max():.4f} at t = {n6['t'][np.argmax(sn)]:.2f} vs {sn[-1]:.4f} at t = 1", interior, "Fig. 6 right")
    v = n7["volume_rotational"]
    add("m-reps: a model interpolated toward a smaller one shrinks steadily, as a lung breathing out (boundary volume monotone in t)",
        "volumes at t = 0, 0.2, ..., 1: " + ", ".join(f"{x:.2f}" for x in v), np.all(np.diff(v) < 0), "Fig. 7")
    return out
