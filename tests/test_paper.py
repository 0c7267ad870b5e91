"""The paper's claims: theorems to 1e-9, and the measured comparisons that report.md states."""

import numpy as np
import pytest

from rotflow.cli import main
from rotflow.experiments import paper


@pytest.fixture(scope="module")
def numbers():
    n1, _ = paper.fig1()
    n2, _ = paper.fig2()
    n4, _ = paper.fig4()
    n6, _ = paper.fig6()
    n7, _ = paper.fig7()
    return n1, n2, n4, n6, n7


def test_theorems_hold_to_1e9(numbers):
    n1, n2, n4, n6, n7 = numbers
    assert n1["resumption_max_error"] < 1e-9 and n1["radius_spread"] < 1e-9
    assert n2["similar_max_residual"] < 1e-9  # Theorem 3
    assert n2["eq8_max_error"] < 1e-9  # eq. 8
    assert n2["centres_procrustes_residual"] < 1e-9  # Theorem 1
    assert abs(n2["centres_scale"] - n2["centres_scale_eq5"]) < 1e-9  # eq. 5
    assert abs(np.angle(np.exp(1j * (n2["centres_angle"] - n2["centres_angle_eq6"])))) < 1e-9  # eq. 6
    assert n2["rotations_about_centres_max_residual"] < 1e-9  # Theorem 2
    panes = {r["pane"].split(":")[0]: r for r in n4["panes"]}
    for k in ("top 1", "top 2", "top 3", "bottom 4"):
        assert panes[k]["max_similarity_residual"] < 1e-9, k
    assert panes["top 1"]["max_distance_change"] < 1e-9  # congruent: size kept


def test_measured_comparisons_as_reported(numbers):
    n1, n2, n4, n6, n7 = numbers
    assert np.all(n6["maxfa_scale_rotational"] < n6["maxfa_scale_straight"])
    inner = n6["angles_deg"] > 0
    assert np.all(n6["maxfa_angle_rotational"][inner] < n6["maxfa_angle_straight"][inner])
    assert n6["maxfa_angle_rotational"][-1] > 2 * n6["maxfa_angle_rotational"][(n6["angles_deg"] > 0) & (n6["angles_deg"] <= 90)].max()
    assert np.all(np.diff(n6["fa_nonsimilar_rotational"]) >= -1e-12)
    # on our non-similar pair the straight line has no interior FA maximum: the report says so
    assert np.argmax(n6["fa_nonsimilar_straight"]) == len(n6["t"]) - 1
    panes = {r["pane"].split(":")[0]: r for r in n4["panes"]}
    assert panes["top 4"]["max_similarity_residual"] > 1e-2  # corrupted correspondence
    assert np.all(np.diff(n7["volume_rotational"]) < 0)
    verdicts = {c["claim"]: c["holds"] for c in paper.claims(n1, n2, n4, n6, n7)}
    assert [k for k, v in verdicts.items() if not v] == ["3D non-similar pair: the straight line shows a spurious interior maximum of FA"]


def test_reproduce_writes_every_figure_and_report(tmp_path, capsys):
    out = tmp_path / "paper"
    assert main(["reproduce", "-o", str(out), "-q"]) == 0
    names = {p.name for p in out.iterdir()} - {".rotflow-output.json"}
    for f in ("fig1.png", "fig2.png", "fig4.png", "fig5-similar.png", "fig5-non-similar.png", "fig6.png", "fig7.png",
              "report.md", "claims.csv", "fig6-angle.csv", "fig6-scale.csv", "fig4.csv"):
        assert f in names
    report = (out / "report.md").read_text()
    assert report.count("| holds |") == 16 and report.count("**does not hold**") == 1
    rows = np.genfromtxt(out / "fig6-angle.csv", delimiter=",", names=True)
    assert rows["angles_deg"][-1] == 180.0
