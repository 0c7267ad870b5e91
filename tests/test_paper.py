"""The paper's claims: the numbers of rotflow reproduce checked by computations of their own."""

import numpy as np
import pytest

from rotflow import RotationalFlow, flow_between, shapes, so2
from rotflow.cli.main import main
from rotflow.cli.reproduce import measures, paper
from rotflow.cli.reproduce.claims import claims

# the module's fixture is costly: its tests stay on one xdist worker (--dist loadgroup), which runs it once
pytestmark = pytest.mark.xdist_group(__name__)


@pytest.fixture(scope="module")
def numbers():
    return {
        "fig1": paper.fig1()[0], "fig2": paper.fig2()[0], "fig4": paper.fig4()[0],
        "sweeps": paper.sweeps(strengths=[1.0, 3.0], bends=[0.5, 0.85])[0],
        "fig6": paper.fig6(angles_deg=[0, 90, 180], scales=[0.5, 1.5], turns_deg=[50, 80])[0],
        "fig7": paper.fig7()[0], "theory": paper.theory(phis=[-2.0, 1.0, np.pi], sigmas=[0.5, 2.0], psis=[0.5, 2.0]),
    }


def test_eq8_closed_form_by_hand():
    # two points of a similar pair, the squared distance ratio by direct evaluation of eq. 2
    phi, sigma = 1.1, 1.7
    x0 = np.array([[0.0, 0.0], [1.0, 0.3]])
    x1 = sigma * x0 @ so2.matrix_from_angle(phi).T + [2.0, -1.0]
    e0 = so2.matrix_from_angle([0.2, 0.2])
    f = RotationalFlow(x0, e0, x1, so2.matrix_from_angle(phi) @ e0)
    for t in (0.25, 0.5, 0.9):
        c = f.centers
        xt = c + np.einsum("ij,nj->ni", so2.matrix_from_angle(t * phi), x0 - c)  # eq. 2 written out
        ratio = np.sum((xt[0] - xt[1]) ** 2) / np.sum((x0[0] - x0[1]) ** 2)
        assert ratio == pytest.approx(float(measures.scale2_eq8(t, phi, sigma)), abs=1e-12)


def test_eq7_printed_constant_is_wrong_and_the_corrected_one_is_the_fixed_point():
    # sigma = 1: the centre of a rigid motion x -> R x + tau is its fixed point
    phi, tau = 0.8, np.array([1.5, -0.5])
    r = so2.matrix_from_angle(phi)
    fixed = np.linalg.solve(np.eye(2) - r, tau)
    assert np.allclose(measures.centres_eq7([[3.0, 4.0]], phi, 1.0, tau)[0], fixed)
    assert not np.allclose(measures.centres_eq7([[3.0, 4.0]], phi, 1.0, tau, printed=True)[0], fixed)


def test_fa_closed_form_against_singular_values():
    # the map S0 -> S[t] for a similar 3D pair: in-plane scale sqrt(eq. 8), axial 1 + t (sigma - 1)
    t, phi, sigma = 0.4, 2.5, 1.5
    lam = np.array([np.sqrt(measures.scale2_eq8(t, phi, sigma))] * 2 + [1 + t * (sigma - 1)])
    m = lam.mean()
    fa = np.sqrt(1.5 * np.sum((lam - m) ** 2) / np.sum(lam**2))
    assert float(measures.fa_similar_3d(t, phi, sigma)) == pytest.approx(fa, abs=1e-14)


def test_shape_measures_on_hand_made_curves():
    s = np.linspace(0, 2 * np.pi, 120, endpoint=False)
    assert measures.indentation(np.c_[2 * np.cos(s), np.sin(s)]) < 1e-12
    kidney = np.c_[np.cos(s), np.sin(s)] * (1 - 0.3 * np.exp(-8 * (s - np.pi) ** 2))[:, None]
    # the dented vertex lies 0.3 inside the unit circle and the hull lies within the circle: depth <= 0.3 / width 2
    assert 0.03 < measures.indentation(kidney) <= 0.15
    r = 1 - 0.3 * np.cos(4 * s)
    assert measures.end_protrusions(np.c_[2 * r * np.cos(s), r * np.sin(s)]) == (2, 2)
    assert measures.end_protrusions(np.c_[2 * np.cos(s), np.sin(s)]) == (1, 1)


def test_figure_numbers_against_direct_computation(numbers):
    n1, n4, sw = numbers["fig1"], numbers["fig4"], numbers["sweeps"]
    assert n1["resumption_max_error"] < 1e-9 and n1["subtended_error"] < 1e-9 and n1["concurrency_error"] < 1e-9
    panes = {r["pane"].split(":")[0]: r for r in n4["panes"]}
    # center 4 at strength 1 and 3, recomputed here: the indentation of the curves of the flow
    e = shapes.ellipse(64, 2.0, 1.0)
    for s, value in zip((1.0, 3.0), sw["indentation"]):
        a = np.eye(2) + s * (paper.AFFINE - np.eye(2))
        x = flow_between(e, e @ a.T + [3.0, 1.0], align="none").positions(paper.TIMES[1:-1])
        assert value == pytest.approx(max(measures.indentation(p) for p in x), abs=1e-12)
    assert sw["indentation"][0] < 1e-9 < 1e-2 < sw["indentation"][1]  # none at our pane, visible at three times the map
    # bottom 1: one tip at k = 0.5, two at 0.85 with the paper's per-vertex turning; the turn passes pi there
    assert sw["tips_canonical"].tolist() == [1, 2] and sw["tips_consistent"].tolist() == [1, 1]
    b0, b1 = shapes.bend(e, 0.85), shapes.bend(e, -0.85) + [0.0, 0.6]
    tangent = lambda p: np.arctan2(*(np.roll(p, -1, 0) - np.roll(p, 1, 0)).T[::-1])  # noqa: E731
    turn = np.abs(np.angle(np.exp(1j * (tangent(b1) - tangent(b0)))))
    assert turn.max() > np.radians(170)  # near the half turn where the short way changes side
    assert panes["top 4"]["max_conic_residual"] > 1e-2 > panes["top 1"]["max_conic_residual"]


def test_fig6_numbers_against_closed_form_and_recount(numbers):
    n6 = numbers["fig6"]
    closed = [measures.fa_similar_3d(paper.TIMES, np.radians(a), paper.SIM["scale"]).max() if a else 0.0 for a in n6["angles_deg"]]
    assert np.allclose(n6["maxfa_angle_rotational"], closed, atol=1e-9)
    assert np.all(n6["maxfa_angle_rotational"][1:] < n6["maxfa_angle_straight"][1:])
    # the straight line through a half turn passes near the axis: its FA at 180 degrees is about 1
    assert n6["maxfa_angle_straight"][-1] > 0.9
    # noisy frames at 180 degrees: the short way differs between vertices, some axes flip, and the shape is lost
    assert n6["flipped_axes_noisy_canonical"][-1] > 0 and n6["maxfa_angle_noisy_canonical"][-1] > 0.5
    assert n6["maxfa_angle_noisy_consistent"][-1] < 0.05
    # the non-similar pair swept: at 80 degrees the straight line's FA has an interior maximum, at 50 it does not
    assert n6["turn_straight_excess"][0] < 1e-3 < n6["turn_straight_excess"][1]


def test_theory_numbers(numbers):
    th = numbers["theory"]
    assert th["monotone_cases"] == th["cases"] == 6
    for k in ("eq3_equal_frames_error", "eq4_error", "eq9_error", "theorem2_residual", "reverse_centres_error",
              "rigid_centres_spread", "eq10_error", "affine_3d_residual", "eq7_grid_error"):
        assert th[k] < 1e-9, k
    assert th["min_scale2"] == pytest.approx(0.25, abs=1e-9)  # sigma = 0.5 squared, reached at t = 1


def test_claim_rows_and_verdicts(numbers):
    rows = claims(numbers)
    assert len(rows) >= 50
    assert all(r["measured"] and r["claim"] for r in rows)
    by = {r["claim"][:40]: r for r in rows}
    bottom = next(r for r in rows if r["claim"].startswith("Fig. 4 bottom 1"))
    assert bottom["verdict"] == "holds for k = 0.85"
    center = next(r for r in rows if r["claim"].startswith("Fig. 4 center 4: an indentation"))
    assert center["verdict"] == "holds for strengths 3"
    assert all(r["reason"] for r in rows if r["verdict"] != "holds")
    assert len(by) == len(rows)  # no claim twice


def test_reproduce_writes_every_figure_and_report(tmp_path, capsys):
    out = tmp_path / "paper"
    assert main(["reproduce", "-o", str(out)]) == 0
    printed = capsys.readouterr().out.splitlines()
    names = {p.name for p in out.iterdir()} - {".rotflow-output.json"}
    for f in ("fig1.png", "fig2.png", "fig4.png", "fig4-sweeps.png", "fig5-similar.png", "fig5-non-similar.png", "fig6.png",
              "fig7.png", "report.md", "claims.csv", "fig6-angle.csv", "fig6-scale.csv", "fig6-turn.csv", "fig4.csv",
              "fig4-sweep-bend.csv", "theory.csv"):
        assert f in names
    report = (out / "report.md").read_text()
    rows = report.count("\n| ") - 2  # table rows, less the header and its rule
    assert f"{rows} claims" in report
    # one headline, counted once: the terminal prints the report's own line, "holds" apart from
    # "holds for a parameter range" (the paper's behaviour in part of a swept range only)
    line = next(x for x in report.splitlines() if x.startswith(f"{rows} claims: "))
    assert line in printed
    verdicts = [x.split(":  ", 1)[0] for x in printed if ":  " in x]
    assert len(verdicts) == rows
    plain, ranged = verdicts.count("holds"), sum(v.startswith("holds for") for v in verdicts)
    assert ranged > 0 and f"{plain} holds;" in line and f"{ranged} holds for a parameter range" in line
    bend = np.genfromtxt(out / "fig4-sweep-bend.csv", delimiter=",", names=True)
    assert bend["tips_canonical"][bend["bend"] == 0.5][0] == 1  # the pane itself: one tip
