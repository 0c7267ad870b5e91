"""The units of ``rotflow reproduce``: closed forms, shape measures, figures, claims and the report."""

from __future__ import annotations

import numpy as np
import pytest

from rotflow import shapes
from rotflow.cli.reproduce import claims, frame_choice, measures, paper, report
from rotflow.io import Shape, write_shape


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    paper.pyplot().close("all")


def test_closed_forms():
    assert (float(measures.scale2_eq8(0.0, 1.0, 2.0)), round(float(measures.scale2_eq8(1.0, 1.0, 2.0)), 12)) == (1.0, 4.0)
    assert float(measures.scale2_eq9(0.7, 0.0, 1.3)) == 1.0  # sigma = 0: rotation about one point is rigid
    c = measures.centres_eq7([[0.0, 0.0]], np.pi / 2, 1.0, (2.0, 0.0))  # quarter turn, x -> R x + (2, 0)
    assert c.round(12).tolist() == [[1.0, 1.0]]
    fa = measures.fa_similar_3d(np.linspace(0, 1, 5), np.pi, 1.5)
    assert (float(fa[0]), float(fa[-1]), round(float(fa.max()), 4)) == (0.0, 0.0, 0.0255)
    fa_of = measures.fractional_anisotropy
    assert (float(fa_of([2.0, 2.0, 2.0])), float(fa_of([1.0, 0.0, 0.0]))) == (0.0, 1.0)


def test_shape_measures():
    assert measures.indentation([[0, 0], [2, 0], [2, 2], [1, 1.5], [0, 2]]) == 0.25  # a notch 0.5 deep
    assert measures.indentation([[0, 0], [1, 0], [1, 1], [0, 1]]) == 0.0
    assert measures.end_protrusions(shapes.ellipse(64, 2.0, 1.0)) == (1, 1)
    s = np.linspace(0, 2 * np.pi, 200, endpoint=False)
    r = 1 - 0.3 * np.cos(4 * s)  # tips at 45 degrees off each end, a dent between
    assert measures.end_protrusions(np.c_[2 * r * np.cos(s), r * np.sin(s)]) == (2, 2)
    assert measures.conic_residual(shapes.ellipse(40, 3.0, 1.0, angle=0.4)) < 1e-9
    s = np.linspace(0, 2 * np.pi, 40, endpoint=False)
    assert round(measures.conic_residual(np.c_[np.cos(s), np.sin(s) * (1 + 0.3 * np.cos(3 * s))]), 3) > 0.01
    e = shapes.ellipse(32)
    res, k = measures.bent_ellipse_residual(shapes.bend(e, 0.3) + 1.0, e)
    assert res < 1e-9 and round(k, 6) == 0.3


def test_figures():
    numbers, _ = paper.fig1()
    assert numbers["resumption_max_error"] < 1e-12 and round(numbers["theta"], 6) == 2.0
    numbers, _ = paper.fig2()
    assert numbers["centres_procrustes_residual"] < 1e-9
    numbers, _ = paper.fig4()
    assert [r["pane"] for r in numbers["panes"]][:2] == ["top 1: congruent (rigid)", "top 2: scaling only"]
    _, figs = paper.fig5()
    assert sorted(figs) == ["non-similar", "similar"]
    n, _ = paper.fig6(angles_deg=[0, 90, 180], scales=[1.5], turns_deg=[50])
    assert abs(n["maxfa_angle_rotational"][-1] - n["maxfa_angle_closed_form"][-1]) < 1e-9
    n, _ = paper.fig7()
    assert n["spoke_normal_error"] < 1e-9
    numbers, _ = paper.sweeps(strengths=[1.0, 3.0], bends=[0.5, 0.85])
    assert numbers["tips_canonical"].tolist() == [1, 2]
    n = paper.theory(phis=[-2.0, 1.0, np.pi], sigmas=[0.5, 2.0], psis=[1.0])
    assert n["monotone_cases"] == n["cases"] and n["eq9_error"] < 1e-9


def test_claims_and_report():
    nums = {"fig1": paper.fig1()[0], "fig2": paper.fig2()[0], "fig4": paper.fig4()[0],
            "sweeps": paper.sweeps(strengths=[1.0, 3.0], bends=[0.5, 0.85])[0],
            "fig6": paper.fig6(angles_deg=[0, 90, 170, 180], scales=[1.5], turns_deg=[50, 80])[0],
            "fig7": paper.fig7()[0], "theory": paper.theory(phis=[1.0], sigmas=[2.0], psis=[1.0])}
    rows = claims.claims(nums)
    assert rows[0]["verdict"] == "holds" and all(r["verdict"].startswith(claims.VERDICTS) for r in rows)
    two = [{"verdict": "holds"}, {"verdict": "holds for sigma < 2"}]
    assert report.headline(two) == "2 claims: 1 holds; 1 holds for a parameter range."
    assert report.verdict_counts(two + [{"verdict": "holds"}]) == {"holds": 2, "holds for a parameter range": 1}
    row = {"section": "2.1", "claim": "c", "measured": "m", "verdict": "holds", "reason": "", "where": "Fig. 1"}
    assert "| 2.1 | c | m | holds |  | Fig. 1 |" in report.markdown_report([row])


def test_frame_choice(tmp_path, capsys):
    p, f = shapes.icosphere(1)
    q = frame_choice.rigid_copy(np.eye(3), np.pi / 2, shift=(0.0, 0.0, 0.0))
    e = np.eye(3)
    assert np.allclose(np.linalg.norm(q - q.mean(0), axis=1), np.linalg.norm(e - e.mean(0), axis=1))
    s = frame_choice.score(p, frame_choice.rigid_copy(p, 1.0), f, times=np.linspace(0, 1, 5))
    assert s["rigid_res"] < 1e-9 and s["folds"] == 0
    rows = frame_choice.compare_on_pairs([p, 1.2 * p], f, angles=(0.0,))
    assert len(rows) == len(frame_choice.VARIANTS)
    assert frame_choice.markdown_table(rows).splitlines()[0][:20] == "| target turned by |"
    files = [tmp_path / f"s{k}.vtk" for k in range(2)]
    write_shape(files[0], Shape(p, f))
    write_shape(files[1], Shape(shapes.bend(p, 0.3), f))
    assert frame_choice.main([str(x) for x in files]) == 0
    assert capsys.readouterr().out.startswith("| target turned by | variant | ")
