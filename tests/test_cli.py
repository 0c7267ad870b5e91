import numpy as np

from rotflow.cli import main


def test_demo_prints_comparison_table(capsys):
    assert main(["demo"]) == 0
    out = capsys.readouterr().out
    rows = {tuple(line.split()[:2]): line.split()[2:] for line in out.splitlines() if line.startswith(("similar", "bent", "congruent"))}
    assert len(rows) == 8
    # the congruent pair turned by 160 degrees: rotational keeps shape (FA 0), straight line does not
    assert float(rows[("congruent-3d", "rotational")][0]) < 1e-4
    assert float(rows[("congruent-3d", "straight")][0]) > 0.5


def test_no_command_prints_help(capsys):
    assert main([]) == 0
    assert "demo" in capsys.readouterr().out


def test_quiet_demo_prints_nothing(capsys):
    assert main(["demo", "-q"]) == 0
    assert capsys.readouterr().out == ""
