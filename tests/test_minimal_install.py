"""A minimal install (numpy and scipy): every output that needs an extra says which, before any work.

A missing package is simulated by ``sys.modules[name] = None`` (its import then raises ImportError).
The inputs are CSV curves and medial model files, which need no extra to read, so the refusal can
only come from the output.
"""

from __future__ import annotations

import sys

import pytest

from rotflow import shapes
from rotflow.cli.main import main
from rotflow.io import Shape, write_shape
from rotflow.medial import bend_model, ellipsoid_model


def _hide(monkeypatch, *names):
    for name in names:
        for mod in [m for m in sys.modules if m == name or m.startswith(name + ".")]:
            monkeypatch.delitem(sys.modules, mod)
        monkeypatch.setitem(sys.modules, name, None)


@pytest.fixture()
def curves(tmp_path):
    e = shapes.ellipse(30)
    a, b = tmp_path / "a.csv", tmp_path / "b.csv"
    write_shape(a, Shape(e))
    write_shape(b, Shape(shapes.bend(e, 0.4) + [3.0, 0.0]))
    return a, b


@pytest.fixture()
def models(tmp_path):
    from rotflow.io.medial import write_medial

    m = ellipsoid_model(3, 5)
    a, b = tmp_path / "m0.m3d", tmp_path / "m1.m3d"
    write_medial(a, m)
    write_medial(b, bend_model(m, 0.3))
    return a, b


CASES = [
    ("curves", ["-o", "{tmp}/out.gif"], ("matplotlib",), "rotflow[plot]", "matplotlib"),
    ("curves", ["-o", "{tmp}/out.mp4"], ("imageio_ffmpeg",), "rotflow[plot]", "imageio_ffmpeg"),
    ("curves", ["-o", "{tmp}/out.png"], ("matplotlib",), "rotflow[plot]", "matplotlib"),
    ("curves", ["-o", "{tmp}/out.html"], ("plotly",), "rotflow[view]", "plotly"),
    ("curves", ["-o", "{tmp}/out", "--format", ".vtp"], ("pyvista",), "rotflow[io]", "pyvista"),
    ("curves", ["-o", "{tmp}/out.pvd"], ("pyvista",), "rotflow[io]", "pyvista"),
    ("models", ["-o", "{tmp}/series"], ("pyvista",), "rotflow[io]", "pyvista"),
    ("models", ["-o", "{tmp}/anim.gif"], ("trimesh",), "rotflow[io]", "trimesh"),
]


@pytest.mark.parametrize("inputs, args, hidden, extra, package", CASES, ids=[f"{c[0]}-{c[1][1].rsplit('/', 1)[-1]}-{c[2][0]}" for c in CASES])
def test_the_missing_extra_is_named_before_any_work(inputs, args, hidden, extra, package, request, tmp_path, capsys, monkeypatch):
    a, b = request.getfixturevalue(inputs)
    before = sorted(p.name for p in tmp_path.iterdir())
    _hide(monkeypatch, *hidden)
    # a broken flow constructor shows that no work is done before the refusal
    import rotflow.cli.pair as pipeline

    monkeypatch.setattr(pipeline, "pair_flow", lambda *a, **k: pytest.fail("the flow was built before the refusal"))
    monkeypatch.setattr("rotflow.cli.outputs.medial_flows", lambda *a, **k: pytest.fail("the flows were built before the refusal"))
    code = main(["interpolate", str(a), str(b)] + [x.format(tmp=tmp_path) for x in args] + ["-q"])
    err = capsys.readouterr().err
    assert code == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and f"'{package}'" in lines[0] and f"pip install '{extra}'" in lines[0], err
    assert sorted(p.name for p in tmp_path.iterdir()) == before  # nothing written


def test_outputs_needing_nothing_more_are_written_without_the_extras(curves, tmp_path, capsys, monkeypatch):
    a, b = curves
    _hide(monkeypatch, "pyvista", "meshio", "nibabel", "trimesh", "matplotlib", "imageio_ffmpeg", "plotly")
    assert main(["interpolate", str(a), str(b), "-o", str(tmp_path / "s.npz"), "-q"]) == 0, capsys.readouterr().err
    assert main(["interpolate", str(a), str(b), "-o", str(tmp_path / "frames"), "-q"]) == 0, capsys.readouterr().err
    assert sorted(p.name for p in (tmp_path / "frames").iterdir())[-1] == "times.csv"
