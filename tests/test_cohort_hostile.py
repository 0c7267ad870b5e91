"""``rotflow mean``, ``distances``, ``modes`` used as a hostile user would: each test is a case that once broke.

Outputs are read back with the csv module; the members are the bent meshes of tests/data.
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest

from rotflow.cli.main import main
from rotflow.io import read_shape

BENT = sorted(str(p) for p in (Path(__file__).parent / "data" / "bent").glob("*.vtk"))


def run(argv, capsys):
    code = main([str(a) for a in argv] + ["-q"])
    out, err = capsys.readouterr()
    return code, out, err


def read_csv(path):
    with open(path, newline="", encoding="utf-8") as f:
        return list(csv.reader(f))


def test_the_same_file_twice_is_named_once_with_a_counter_not_by_its_absolute_path(tmp_path, capsys):
    """A member given twice by an absolute path was named "//abs/path/g01_bent00.vtk" (the
    folders were prefixed to tell the two apart, which cannot, and "/".join doubled the root)."""
    a, b = str(Path(BENT[0]).resolve()), str(Path(BENT[1]).resolve())
    code, _, err = run(["distances", a, a, b, "-o", tmp_path / "D.csv"], capsys)
    assert code == 0, err
    rows = read_csv(tmp_path / "D.csv")
    names = ["g01_bent00.vtk", "g01_bent00.vtk#2", "g01_bent01.vtk"]
    assert rows[0] == ["member", *names] and [r[0] for r in rows[1:]] == names
    d = np.array([[float(x) for x in r[1:]] for r in rows[1:]])
    assert d[0, 1] < 1e-9 and d[0, 2] > 1.0 and d[0, 2] == pytest.approx(d[1, 2], rel=1e-9)
    # two files of one name in different folders are still told apart by their folders
    other = tmp_path / "other"
    other.mkdir()
    (other / "g01_bent00.vtk").write_bytes(Path(BENT[1]).read_bytes())
    code, _, err = run(["distances", a, a, str(other / "g01_bent00.vtk"), "-o", tmp_path / "E.csv"], capsys)
    assert code == 0, err
    assert read_csv(tmp_path / "E.csv")[0] == ["member", "bent/g01_bent00.vtk", "bent/g01_bent00.vtk#2",
                                               "other/g01_bent00.vtk"]


@pytest.mark.parametrize("align", ["none", "rigid"])
def test_modes_of_identical_members_are_refused_not_rounding_noise_at_100_percent(tmp_path, capsys, align):
    """Three copies of one mesh gave "mode 1: sd 1e-31, explained 100%" (and two copies a mode of
    sd 0 explaining 0%), with six mode shapes equal to the mean."""
    out = tmp_path / "modes"
    code, _, err = run(["modes", BENT[0], BENT[0], BENT[0], "-o", out, "--align", align], capsys)
    assert code == 2 and "the 3 members are the same shape" in err and "no modes" in err
    assert len(err.strip().splitlines()) == 1 and not out.exists()
    # one member that differs: modes again
    code, _, err = run(["modes", BENT[0], BENT[0], BENT[1], "-o", out, "--align", align], capsys)
    assert code == 0, err
    rows = read_csv(out / "modes.csv")
    assert rows[0] == ["mode", "sd", "explained", "cumulative"] and float(rows[1][1]) > 1.0
    assert float(rows[1][2]) == pytest.approx(1.0)  # three members on one line through the mean: one mode


SREPS = sorted(str(p) for p in (Path(__file__).parent / "data" / "cohorts" / "srep-twist" / "bent").glob("*.vtk"))


@pytest.mark.parametrize("where", [0, 1])
def test_a_truncated_s_rep_among_good_ones_is_named_as_truncated_not_as_another_kind(tmp_path, capsys, where):
    """A shanapy s-rep cut short is no longer recognised as an s-rep; the cohort said "bad.vtk:
    is a shape (mesh, curve or point set) but good.vtk is a medial model" (or, first in the list,
    blamed the good member) instead of what is wrong with the file."""
    bad = tmp_path / "bad.vtk"
    bad.write_bytes(Path(SREPS[3]).read_bytes()[:2000])
    members = [SREPS[0], SREPS[1]]
    members.insert(where, str(bad))
    code, _, err = run(["mean", *members, "-o", tmp_path / "m.vtk"], capsys)
    assert code == 2 and err.startswith(f"rotflow: error: {bad}: ") and "truncated or corrupt" in err
    assert "a cohort is of one kind" not in err and not (tmp_path / "m.vtk").exists()
    # a readable mesh among s-reps is still told apart by its kind
    code, _, err = run(["mean", SREPS[0], BENT[0], "-o", tmp_path / "m.vtk"], capsys)
    assert code == 2 and f"{BENT[0]}: is a shape" in err


def test_huge_weights_weigh_as_their_ratios(tmp_path, capsys):
    """``--weights 1e308,1e308``: their sum overflowed to inf, every weight became 0, and the mean
    failed with "neighbourhood at index 0 is degenerate"."""
    out = {}
    for name, w in (("huge", "1e308,1e308,5e307"), ("small", "2,2,1")):
        code, _, err = run(["mean", *BENT[:3], "-o", tmp_path / f"{name}.vtk", "--weights", w], capsys)
        assert code == 0, err
        out[name] = read_shape(tmp_path / f"{name}.vtk")
    # the same mean, bit for bit (the files differ only in the command line they record)
    assert out["huge"].points.tobytes() == out["small"].points.tobytes()
    assert np.array_equal(out["huge"].faces, out["small"].faces)

    m = read_shape(tmp_path / "huge.vtk").points
    assert m.shape == read_shape(BENT[0]).points.shape and np.isfinite(m).all()
