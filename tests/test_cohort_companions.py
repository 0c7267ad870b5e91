"""The pictures rotflow distances writes beside D.csv: replaced with --force only when rotflow wrote them."""

import numpy as np
import pytest

from rotflow import shapes
from rotflow.cli.main import main
from rotflow.io import Shape, write_shape
from rotflow.io.atomic import owned_file


@pytest.fixture()
def members(tmp_path):
    e = shapes.ellipse(20)
    return [write_shape(tmp_path / f"m{k}.csv", Shape(shapes.bend(e, 0.15 * k))) for k in range(3)]


def test_a_users_picture_with_a_companions_name_is_never_replaced(tmp_path, members, capsys):
    mine = tmp_path / "D.png"
    mine.write_bytes(b"\x89PNG\r\n\x1a\n the user's own heatmap")
    for force in ([], ["--force"]):
        code = main(["distances", *map(str, members), "-o", str(tmp_path / "D.csv"), *force])
        err = capsys.readouterr().err
        assert code == 2 and "D.png" in err, err
        if force:
            assert "is not a file that rotflow wrote" in err and "even with --force" in err
    assert mine.read_bytes() == b"\x89PNG\r\n\x1a\n the user's own heatmap"
    assert not (tmp_path / "D.csv").exists() and not (tmp_path / "D-embedding.png").exists()


def test_rotflows_own_pictures_are_marked_readable_and_replaced_with_force(tmp_path, members, capsys):
    PIL = pytest.importorskip("PIL.Image")
    out = tmp_path / "D.csv"
    assert main(["distances", *map(str, members), "-o", str(out), "-q"]) == 0
    for name in ("D.png", "D-embedding.png"):
        assert owned_file(tmp_path / name) is None
        with PIL.open(tmp_path / name) as im:  # the mark is the PNG's Software text: readers keep the image
            im.load()
            assert im.text["Software"].startswith("rotflow ") and min(im.size) > 100
            assert np.asarray(im).std() > 0
    code = main(["distances", *map(str, members), "-o", str(out), "-q"])
    assert code == 2 and "exists already; pass --force" in capsys.readouterr().err
    assert main(["distances", *map(str, members), "-o", str(out), "-q", "--force"]) == 0
    # the embedding replaced by a picture of the user's: refused, even with --force
    emb = tmp_path / "D-embedding.png"
    with PIL.open(tmp_path / "D.png") as im:
        im.save(emb)  # re-saved by another program: a PNG without rotflow's mark
    assert owned_file(emb) is not None
    assert main(["distances", *map(str, members), "-o", str(out), "-q", "--force"]) == 2
    assert "D-embedding.png: is not a file that rotflow wrote" in capsys.readouterr().err
