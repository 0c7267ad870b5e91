"""Every claim of the paper beside the number that checks it: one row per claim (``section``, ``claim``,
``measured``, ``verdict``, ``holds`` True/False/None, ``reason``, ``where``), the verdict one of :data:`VERDICTS` ("holds",
"holds for ..." a stated parameter range, "partly holds", "does not hold on our shapes", "not
checkable here").
"""

from __future__ import annotations

import numpy as np

__all__ = ["claims", "VERDICTS", "TOL"]

#: the verdicts a row can carry
VERDICTS = ("holds", "holds for", "partly holds", "does not hold on our shapes", "not checkable here")
#: an identity holds "to rounding" below this
TOL = 1e-9


def _range(x, ok, unit=""):
    """The sampled values where ``ok`` holds, as 'a to b' runs."""
    x, ok = np.asarray(x, dtype=float), np.asarray(ok, dtype=bool)
    edges = np.flatnonzero(np.diff(np.r_[0, ok.astype(np.int8), 0]))  # where each run starts, and ends (exclusive)
    runs = [f"{x[a]:g}{unit}" if a == b - 1 else f"{x[a]:g} to {x[b - 1]:g}{unit}" for a, b in zip(edges[::2], edges[1::2])]
    return ", ".join(runs) or "none"


def claims(numbers: dict) -> list[dict]:
    """The paper's claims beside the measured numbers, each with a verdict."""
    n1, n2, n4, sw, n6, n7, th = (numbers[k] for k in ("fig1", "fig2", "fig4", "sweeps", "fig6", "fig7", "theory"))
    panes = {r["pane"].split(":")[0]: r for r in n4["panes"]}
    out = []

    def add(section, claim, measured, verdict, where, reason=""):
        holds = True if verdict == "holds" else (False if verdict.startswith(("does not", "partly")) else None)
        out.append({"section": section, "claim": claim, "measured": measured, "verdict": verdict, "holds": holds,
                    "reason": reason, "where": where})

    def exact(section, claim, value, what, where, tol=TOL):
        add(section, claim, f"{what} = {value:.2e}", "holds" if value < tol else "does not hold on our shapes", where,
            "" if value < tol else f"above the tolerance {tol:g}")

    exact("2.1", "The path is a circular arc between x0 and x1", n1["radius_spread"], "spread of |x_t - c|", "Fig. 1 center")
    exact("2.1", "The arc covers the angle theta between E0 and E1: angle x0-c-x1 = theta (eq. 1)", n1["subtended_error"],
          "|angle - theta| (rad)", "Fig. 1 center")
    exact("2.1", "The frame rotates concurrently with the point (eq. 2)", n1["concurrency_error"],
          "max |turn of x_t about c - turn of E_t| (rad)", "Fig. 1 left")
    exact("2.1", "theta = 0: the interpolation is the straight line (eq. 3)", th["eq3_equal_frames_error"],
          "max |x_t - (x0 + t dx)|", "section 2.1")
    add("2.1", "eq. 3 is the limit of eq. 2 as theta -> 0", f"max |x_t - straight line| at theta = 1e-7: {th['eq3_limit_error']:.1e}",
        "holds" if th["eq3_limit_error"] < 1e-6 else "does not hold on our shapes", "section 2.1")
    exact("2.1.1", "Invariance to similarity transformations (eq. 4)", th["eq4_error"],
          "max error over 20 random similarities (positions and frames)", "section 2.1.1")
    exact("2.1.2", "Resumption: the flow from f(t) to x1 is f(t + s(1 - t)), on the same arc", n1["resumption_max_error"],
          "max deviation", "Fig. 1 right")
    exact("2.1.2", "Angle x_t-c-x1 = (1 - t) theta, the turn left from E_t to E1", n1["resumed_angle_error"], "|angle - (1 - t) theta| (rad)",
          "Fig. 1 right")
    r2 = panes["top 2"]
    add("2.1.3", "No rotational component: every S[t] is S[0] scaled and translated, not rotated (Fig. 4 top 2: none rotated or translated)",
        f"fitted rotation {r2['max_rotation_of_fit']:.1e} rad, translation {r2['max_translation_of_fit']:.1e}, similarity residual "
        f"{r2['max_similarity_residual']:.1e}",
        "holds" if max(r2["max_rotation_of_fit"], r2["max_translation_of_fit"], r2["max_similarity_residual"]) < TOL else "does not hold on our shapes",
        "Fig. 4 top 2")
    exact("Thm 1", "The centres of rotation C of similar curves form a curve similar to S[0]", n2["centres_procrustes_residual"],
          "Procrustes residual of C", "Fig. 2 left")
    exact("Thm 1", "Scale of C: |sigma - 1| / (2 sin(phi/2)) (eq. 5)", abs(n2["centres_scale"] - n2["centres_scale_eq5"]),
          f"|{n2['centres_scale']:.6f} - eq. 5|", "Fig. 2 left")
    ang = abs(float(np.angle(np.exp(1j * (n2["centres_angle"] - n2["centres_angle_eq6"])))))
    add("Thm 1", "Rotation of C: (pi + phi)/2 (eq. 6)", f"Fig. 2 pair (sigma' > 0): |angle - eq. 6| = {ang:.2e} rad; over {th['cases']} "
        f"(phi, sigma) cases, C against eq. 7 with angle (pi + phi)/2 + pi when sigma' < 0: {th['eq7_grid_error']:.1e}",
        "partly holds" if ang < TOL else "does not hold on our shapes", "Fig. 2 left",
        "as printed it holds when sigma' = (sigma - 1)/(2 sin(phi/2)) > 0; when sigma' < 0 the angle is half a turn more "
        "(sigma < 1 with phi > 0, or sigma > 1 with phi < 0)")
    add("Thm 1", "Centres by eq. 7: sigma' R_phi' x + the printed constant", f"max |C - eq. 7 as printed| = {n2['eq7_printed_error']:.3f}; "
        f"with the constant (I + cot(phi/2) J) tau / 2 from eq. 1: {n2['eq7_corrected_error']:.1e}",
        "partly holds" if n2["eq7_corrected_error"] < TOL else "does not hold on our shapes", "Fig. 2",
        "the linear part holds; the printed constant does not (at sigma = 1 it would put a rigid motion's centre at tau)")
    exact("Thm 1", "C does not depend on which curve is called S[0] (1/sigma -> sigma, -phi -> phi)", th["reverse_centres_error"],
          f"max |C(S0->S1) - C(S1->S0)| / width over {th['cases']} (phi, sigma)", "section 2.1.3")
    exact("Thm 1", "sigma = 1: C collapses to a single point, the centre of the rigid rotation", th["rigid_centres_spread"],
          "spread of C / width", "section 2.1.3")
    exact("Thm 2", "Rotating a set about a similar set gives a similar set, squared scale eq. 9", max(th["theorem2_residual"], th["eq9_error"]),
          "max of Procrustes residual and |scale^2 - eq. 9| over the grid", "Fig. 2 center")
    add("Thm 2", "sigma = 0 in eq. 9: rotation about a single point is rigid", "eq. 9 at sigma = 0 is 1 identically (measures.scale2_eq9)",
        "holds", "section 2.1.3")
    exact("Thm 2", "Fig. 2 center: S[0] rotated about its similar centres stays similar", n2["rotations_about_centres_max_residual"],
          "max Procrustes residual over 4 angles", "Fig. 2 center")
    sim_res = max(max(panes[k]["max_similarity_residual"] for k in ("top 1", "top 2", "top 3")), n2["similar_max_residual"])
    exact("Thm 3", "Between similar curves every S[t] is similar to S[0] (abstract: planar flows are shape maintaining)", sim_res,
          "max Procrustes residual over t", "Fig. 2 right, Fig. 4 top 1-3")
    exact("Thm 3", "The squared scale S[0] -> S[t] is eq. 8", n2["eq8_max_error"], "max |scale^2 - eq. 8|", "Fig. 2")
    dist = panes["top 1"]["max_distance_change"]
    exact("Thm 3", "Congruent curves: size and shape are maintained (sigma = 1 in eq. 8; abstract)", dist,
          "max change of a vertex distance / width", "Fig. 4 top 1")
    add("Thm 3", "sigma > 1: d/dt eq. 8 > 0 on [0, 1]; 0 < sigma < 1: < 0", f"monotone in the right direction in {th['monotone_cases']} of "
        f"{th['cases']} (phi, sigma) cases, phi in [-pi, pi]; slope at t = 0 and 1 when |phi| = pi: {th['endpoint_slope_at_pi']:.1e}",
        "partly holds" if th["monotone_cases"] == th["cases"] else "does not hold on our shapes", "section 2.1.3",
        "strictly on the open interval; at |phi| = pi the slope vanishes at t = 0 and t = 1 (cos(phi/2 - t phi) = 0 there)")
    add("Thm 3", "The interpolation between similar non-trivial shapes never passes through the degenerate (point) configuration",
        f"min scale^2 over the grid = {th['min_scale2']:.4f} (the smallest sigma^2 sampled is {0.25 ** 2:.4f})",
        "holds" if th["min_scale2"] > 0 else "does not hold on our shapes", "section 2.1.3")
    exact("2.2", "3D: x_t lies on a helix about the rotation axis z: the planar flow normal to z, linear along z (eq. 10)", th["eq10_error"],
          "max |x_t - eq. 10| over 30 random oriented pairs", "Fig. 3")
    exact("2.2", "Similar surfaces: S[0] -> S[t] is linear in homogeneous coordinates", th["affine_3d_residual"],
          "max residual of the affine fit / width", "Fig. 5 top")
    cf = float(np.abs(n6["fa_similar_rotational"] - n6["fa_similar_closed_form"]).max())
    exact("2.2", "S[t] is not similar to S[0] because the in-plane scale (eq. 8) and the axial scale differ", cf,
          "max |FA(t) - FA of (sqrt(eq. 8), sqrt(eq. 8), 1 + t (sigma - 1))|", "Fig. 6 left")
    pr = np.asarray(n6["procrustes_similar_rotational"])[1:-1]
    add("3.2", "S[0] is not similar to S[t] for almost all 0 < t < 1", f"min Procrustes residual over interior t = {pr.min():.2e}",
        "holds" if pr.min() > 1e-6 else "does not hold on our shapes", "Fig. 5 top")
    prs = np.asarray(n6["procrustes_similar_straight"])[1:-1]
    add("3.2", "Rotational S[t] are more like S[0] than straight-line S[t]", f"Procrustes residual, max over t: rotational {pr.max():.4f}, "
        f"straight {prs.max():.4f}; rotational below at {np.mean(pr < prs):.0%} of interior t",
        "holds" if np.all(pr < prs) else "does not hold on our shapes", "Fig. 5 top")
    fr, fs = np.asarray(n6["fa_similar_rotational"])[1:-1], np.asarray(n6["fa_similar_straight"])[1:-1]
    add("3.2", "Fig. 6 left: the rotational flow between similar shapes is more shape preserving (lower FA) than straight lines",
        f"max FA {fr.max():.4f} vs {fs.max():.4f}; lower at {np.mean(fr < fs):.0%} of interior t",
        "holds" if np.all(fr < fs) else "does not hold on our shapes", "Fig. 6 left")
    rs, ss = np.asarray(n6["maxfa_scale_rotational"]), np.asarray(n6["maxfa_scale_straight"])
    sc = np.asarray(n6["scales"])
    add("3.2", "Fig. 6 inner left: over scale, max FA of the rotational flow below the straight line's",
        f"below at {np.sum(rs < ss)} of {len(sc)} scales {sc.min():g} to {sc.max():g}; min ratio straight / rotational "
        f"{np.min(ss / np.maximum(rs, 1e-300)):.1f}", "holds" if np.all(rs < ss) else "does not hold on our shapes", "Fig. 6 inner left")
    ra, sa, angs = (np.asarray(n6[k], dtype=float) for k in ("maxfa_angle_rotational", "maxfa_angle_straight", "angles_deg"))
    inner = angs > 0
    add("3.2", "Fig. 6 inner right: over the rotation angle, max FA of the rotational flow below the straight line's",
        f"below at {np.sum(ra[inner] < sa[inner])} of {inner.sum()} angles {angs[inner].min():g} to {angs.max():g} degrees "
        f"(both 0 at 0); min ratio {np.min(sa[inner] / np.maximum(ra[inner], 1e-300)):.1f}",
        "holds" if np.all(ra[inner] < sa[inner]) else "does not hold on our shapes", "Fig. 6 inner right")
    add("3.2", "FA quite low for all scales considered", f"rotational max FA at most {rs.max():.4f} over scales {sc.min():g} to {sc.max():g} "
        f"(straight line up to {ss.max():.3f})", "holds" if rs.max() < 0.1 else "does not hold on our shapes", "Fig. 6 inner left",
        "" if rs.max() < 0.1 else "FA above 0.1")
    low = ra < 0.1
    add("3.2", "FA quite low for the majority of rotation angles", f"rotational max FA below 0.1 at {low.sum()} of {len(angs)} angles "
        f"(largest {ra.max():.4f}); straight line below 0.1 at {np.sum(sa < 0.1)}", "holds" if low.mean() > 0.5 else "does not hold on our shapes",
        "Fig. 6 inner right")
    cfa = float(np.abs(ra - np.asarray(n6["maxfa_angle_closed_form"])).max())
    at90 = ra[np.argmin(np.abs(angs - 90))]
    rising = bool(np.all(np.diff(ra) >= -1e-12))
    nc, nk = np.asarray(n6["maxfa_angle_noisy_canonical"]), np.asarray(n6["maxfa_angle_noisy_consistent"])
    lost = nc > 0.5
    add("3.2", "As the angle approaches 180 degrees the method loses its ability to maintain shape",
        f"exact frames: max FA rises steadily ({'monotone' if rising else 'not monotone'}) from {at90:.4f} at 90 to {ra[-1]:.4f} at 180 degrees "
        f"({ra[-1] / max(at90, 1e-300):.1f} times), equal to its closed form to {cfa:.0e}; with {n6['frame_noise']:g} rad of frame noise "
        f"and each vertex turning the short way, max FA > 0.5 at {_range(angs, lost, ' degrees')} "
        f"({int(np.asarray(n6['flipped_axes_noisy_canonical'])[-1])} of {n6['vertices']} axes flipped at 180, FA {nc[-1]:.3f}); "
        f"with consistent turning {nk[-1]:.4f}",
        "partly holds", "Fig. 6 inner right",
        "the rise is real but smooth and small when every vertex turns the same way: FA stays below 0.03, the in-plane scale "
        "of eq. 8 parting from the axial one; the shape is lost only where noisy frames make vertices on either side of "
        "a half turn turn opposite ways, within the noise of 180 degrees; rotflow's consistent turning removes that")
    rn, sn = np.asarray(n6["fa_nonsimilar_rotational"]), np.asarray(n6["fa_nonsimilar_straight"])
    turns = np.asarray(n6["turns_deg"])
    mono = np.asarray(n6["turn_rot_monotone"]) > 0.5
    spurious = np.asarray(n6["turn_straight_excess"]) > 1e-3
    below = np.asarray(n6["turn_rot_below_fraction"]) == 1.0
    mono_here = bool(np.all(np.diff(rn) >= -1e-12)) and int(np.argmax(rn)) == len(rn) - 1
    add("3.2", "Non-similar pair: FA of the rotational flow is monotone in t with its maximum at t = 1",
        f"our pair (turn 51.6 degrees): monotone {mono_here}, argmax t = {n6['t'][np.argmax(rn)]:.3f}; over the swept turn: monotone at "
        f"{_range(turns, mono, ' degrees')}", "holds" if mono_here and mono.all() else (f"holds for turns {_range(turns, mono, ' degrees')}" if mono_here else "does not hold on our shapes"),
        "Fig. 6 right", "" if mono.all() else "past that turn the rotational FA peaks before t = 1 (by at most "
        f"{float(np.max(np.asarray(n6['turn_rot_argmax_t']))):.2f} in t)")
    interior = sn.max() > sn[-1] + 1e-3
    add("3.2", "Non-similar pair: the straight line shows a spurious interior maximum of FA",
        f"our pair: max FA {sn.max():.4f} at t = {n6['t'][np.argmax(sn)]:.2f} vs {sn[-1]:.4f} at t = 1; over the swept turn, an "
        f"interior maximum more than 0.001 above FA(1) at {_range(turns, spurious, ' degrees')}",
        "holds" if interior else (f"holds for turns {_range(turns, spurious, ' degrees')}" if spurious.any() else "does not hold on our shapes"),
        "Fig. 6 right", "" if interior else "our pair turns 51.6 degrees about z; the straight line's interior maximum "
        "needs a larger turn, where the chords shorten the shape midway")
    fav = np.mean(rn[1:-1] < sn[1:-1])
    both = mono & spurious & below
    add("3.2", "Non-similar pair: the rotational flow compares favourably with linear paths",
        f"our pair: rotational FA below the straight line's at {fav:.0%} of interior t (max excess {np.max(rn - sn):.4f}); "
        f"over the swept turn, below at every interior t at {_range(turns, below, ' degrees')}; the paper's whole picture "
        f"(rotational monotone, straight line with an interior maximum, rotational below) at {_range(turns, both, ' degrees')}",
        "holds" if fav == 1.0 else (f"holds for turns {_range(turns, both, ' degrees')}" if both.any() else "does not hold on our shapes"),
        "Fig. 6 right", "" if fav == 1.0 else "at small turns the straight line's FA is lower at every interior t: its chords "
        "barely shorten, while the helices' in-plane and axial scales part")
    exact("2.3", "The interpolation preserves the normality of U+1 - U-1 to the medial sheet (collinear with e1)", n7["spoke_normal_error"],
          "max angle between U+1 - U-1 and e1 over atoms and t (rad)", "Fig. 7")
    exact("2.3", "Radius interpolated geometrically, r_t = r0 (r1/r0)^t", n7["radius_geometric_error"], "max relative deviation", "Fig. 7")
    v = np.asarray(n7["volume_rotational"])
    add("3.3", "Lung m-reps: the interpolated lung decreases in volume (exhalation)",
        "our m-rep (an ellipsoid model shrunk to 0.85): boundary volume at t = 0, 0.2, ..., 1: " + ", ".join(f"{x:.2f}" for x in v),
        "holds" if np.all(np.diff(v) < 0) else "does not hold on our shapes", "Fig. 7")
    add("3.3", "Lung m-reps: the most visible motion is the inferior portion rising away from the diaphragm",
        "no lung models or segmentations are available", "not checkable here", "Fig. 7",
        "needs the paper's lung m-rep time series (Han et al. fits)")
    t4 = panes["top 4"]
    add("3.1", "Fig. 4 top 3: the centres of rotation are similar to the original and interpolated shapes",
        f"Procrustes residual of C against S[0] = {n4['top3_centres_residual']:.1e}; S[t] against S[0] = {panes['top 3']['max_similarity_residual']:.1e}",
        "holds" if max(n4["top3_centres_residual"], panes["top 3"]["max_similarity_residual"]) < TOL else "does not hold on our shapes", "Fig. 4 top 3")
    add("3.1", "Fig. 4 top 4: with corrupted correspondence the interpolated shapes are no longer ellipses",
        f"max distance to the best-fitting conic / width = {t4['max_conic_residual']:.3f} (an ellipse: 1e-15); indentation {t4['indentation_excess']:.3f}",
        "holds" if t4["max_conic_residual"] > 1e-2 else "does not hold on our shapes", "Fig. 4 top 4")
    c12 = max(panes[k]["max_conic_residual"] for k in ("center 1", "center 2", "center 3"))
    sat = all(panes[k]["folds"] == 0 and panes[k]["indentation_excess"] < 1e-3 for k in ("center 1", "center 2", "center 3"))
    add("3.1", "Fig. 4 center 1-3: between non-similar curves the interpolated curves are visually satisfying",
        f"no folds, no indentation (deepest {max(panes[k]['indentation_excess'] for k in ('center 1', 'center 2', 'center 3')):.1e} of the width "
        f"beyond the ends'); they do leave the ellipses (conic residual up to {c12:.3f})",
        "holds" if sat else "does not hold on our shapes", "Fig. 4 center 1-3",
        "" if sat else "a fold or an indentation")
    c4 = panes["center 4"]
    st, dent = np.asarray(sw["strength"]), np.asarray(sw["indentation"])
    vis = dent > 0.01
    add("3.1", "Fig. 4 center 4: an indentation forms during the interpolation between ellipses (full affine map)",
        f"our pane (strength 1): deepest indentation {c4['indentation_excess']:.1e} of the width; the map I + s (A - I) swept over "
        f"s = {st.min():g} to {st.max():g}: indentation above 1% of the width at s = {_range(st, vis)} (at s = {st.max():g}: {100 * dent[-1]:.1f}%); "
        f"any above 0.01%: s = {_range(st, dent > 1e-4)}",
        f"holds for strengths {_range(st, vis)}" if vis.any() else "does not hold on our shapes", "Fig. 4 center 4",
        "our affine map is mild: its frames turn at most "
        f"{c4['max_turn_deg']:.0f} degrees; the indentation needs about twice the map (the paper's matrix is not given)")
    add("3.1", "Fig. 4 center 4: the indentation appears related to poor correspondence", "the correspondence here is exact (vertex i to A x_i) "
        "and the indentation still forms for stronger maps", "does not hold on our shapes", "Fig. 4 center 4",
        "with exact correspondence the indentation comes from the strength of the map (the sweep above), so correspondence is not "
        "the only cause")
    b1 = panes["bottom 1"]
    ks = np.asarray(sw["bend"])
    pair_c = np.asarray(sw["tips_canonical"]) >= 2
    pair_k = np.asarray(sw["tips_consistent"]) >= 2
    turn = np.asarray(sw["max_turn_deg"])
    first = ks[pair_c][0] if pair_c.any() else None
    add("3.1", "Fig. 4 bottom 1: S[0.5] has two protrusions at each end, one from the downward and one from the upward bend",
        f"our pane (k = 0.5): {b1['tips_min_t0.5']} tip per end; k swept {ks.min():g} to {ks.max():g}: two tips at each end with each vertex "
        f"turning the short way (the paper's theta in (-pi, pi]) at k = {_range(ks, pair_c)}, with rotflow's consistent turning at k = {_range(ks, pair_k)}"
        + (f"; the largest frame turn reaches 180 degrees at k = {first:g} ({turn[pair_c][0]:.0f})" if first is not None else ""),
        f"holds for k = {_range(ks, pair_c)}" if pair_c.any() else "does not hold on our shapes", "Fig. 4 bottom 1",
        "at k = 0.5 the end vertices turn by at most "
        f"{b1['max_turn_deg']:.0f} degrees and all turn the same way, making one sharpened tip; once the turn passes half a turn, "
        "the end vertices past it turn the other way round (one group following the downward bend, one the upward), "
        "which splits each end in two (and folds the curve)")
    b2 = panes["bottom 2"]
    add("3.1", "Fig. 4 bottom 2: through the ellipse at t = 0.5, a single protrusion still exists at the ends of S[0.25] and S[0.75]",
        f"tips per end at S[0.25], S[0.75]: {b2['tips_min_t0.25_0.75']} to {b2['tips_max_t0.25_0.75']}",
        "holds" if b2["tips_min_t0.25_0.75"] == b2["tips_max_t0.25_0.75"] == 1 else "does not hold on our shapes", "Fig. 4 bottom 2")
    b3 = panes["bottom 3"]
    add("3.1", "Fig. 4 bottom 3: prealigned and through the ellipse, each S[t] appears to be a bent version of the ellipse",
        f"max rms distance to the nearest translated bent ellipse / width = {b3['max_bent_ellipse_residual']:.4f} "
        f"(bottom 2: {b2['max_bent_ellipse_residual']:.4f}, bottom 1: {b1['max_bent_ellipse_residual']:.4f})",
        "holds" if b3["max_bent_ellipse_residual"] < 0.01 else "does not hold on our shapes", "Fig. 4 bottom 3")
    add("3.1", "A translational prealignment leads to a more satisfying interpolation",
        f"bent-ellipse residual {b3['max_bent_ellipse_residual']:.4f} prealigned vs {b2['max_bent_ellipse_residual']:.4f} without "
        f"(both through the ellipse)", "holds" if b3["max_bent_ellipse_residual"] < b2["max_bent_ellipse_residual"] else "does not hold on our shapes",
        "Fig. 4 bottom 2-3")
    exact("3.1", "Fig. 4 bottom 4: with correspondences redefined, the interpolation is a shape-preserving rotation",
          panes["bottom 4"]["max_similarity_residual"], "max Procrustes residual", "Fig. 4 bottom 4")
    add("3.1", "The method is sensitive to the correspondences", f"same curves, corrupted vs exact correspondence: similarity residual "
        f"{t4['max_similarity_residual']:.3f} vs {panes['top 1']['max_similarity_residual']:.0e} (top 4 vs top 1); "
        f"bottom 1 vs bottom 4: {b1['max_similarity_residual']:.3f} vs {panes['bottom 4']['max_similarity_residual']:.0e}",
        "holds" if t4["max_similarity_residual"] > 1e-2 else "does not hold on our shapes", "Fig. 4 top 4, bottom 4")
    folds = np.asarray(sw["folds_canonical"])
    add("4", "The method cannot guarantee a diffeomorphism (two points can meet at an intermediate time)",
        f"bottom 1 swept: the curve folds (elements flip) at k = {_range(ks, folds > 0)} with each vertex turning the short way",
        "holds" if (folds > 0).any() else "not checkable here", "Fig. 4 bottom 1, swept",
        "" if (folds > 0).any() else "no fold in the sampled cases")
    add("4", "Future work: a metric on shapes, Frechet means, higher-order statistics", "not a claim about results",
        "not checkable here", "section 4", "future work")
    return out
