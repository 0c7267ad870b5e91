"""rotflow.io.atomic on its own: the checks, the ownership marks and the atomic writer (the command
line's promises about outputs are in test_safety.py)."""

import os

import pytest

from rotflow.io.atomic import OutputError, atomic_paths, check_output, clean_stale, index_of, owned_file, owned_folder


def _refusal(out, **kwargs):
    with pytest.raises(OutputError) as err:
        check_output(out, **kwargs)
    return str(err.value).replace(str(out), out.name)


def test_check_output_refuses_an_existing_file_without_force_and_an_input_always(tmp_path):
    out = tmp_path / "mesh.vtk"
    assert check_output(out) == out  # free: may be written
    out.write_bytes(b"old")
    assert check_output(out, force=True) == out  # exists: only with force
    assert _refusal(out) == "mesh.vtk: exists already; pass --force to replace it"
    assert _refusal(out, force=True, inputs=[out]) == "mesh.vtk: refusing to write over an input file"
    assert (tmp_path / "mesh.vtk").read_bytes() == b"old"


def test_a_folder_is_rotflows_only_while_it_holds_what_rotflow_wrote(tmp_path):
    out = tmp_path / "frames"
    with atomic_paths(out) as (work,):
        (work / "shape_000.csv").write_text("x,y\n0,0\n")
    assert owned_folder(out) is None
    (out / "notes.txt").write_text("mine")
    assert owned_folder(out) == "holds files that rotflow did not write (for example 'notes.txt')"
    assert owned_folder(tmp_path) == "is a folder that rotflow did not write (no complete .rotflow-output.json in it)"


def test_a_page_is_rotflows_only_with_the_slice_viewers_mark(tmp_path):
    notes = tmp_path / "notes.html"
    notes.write_text("<html><body>my notes</body></html>")
    assert owned_file(notes) == "is not a file that rotflow wrote (no mark of rotflow's in it)"
    notes.write_text("<!DOCTYPE html><html><script>window.rotflowSlices = {};</script></html>")
    assert owned_file(notes) is None


def test_an_index_is_the_folders_only_when_it_lists_exactly_its_files(tmp_path):
    out = tmp_path / "frames"
    with atomic_paths(out) as (work,):
        (work / "a_000.vtk").write_text("# vtk DataFile Version 4.2")
    series = tmp_path / "frames.vtk.series"
    series.write_text('{"file-series-version": "1.0", "files": [{"name": "frames/a_000.vtk", "time": 0}]}')
    assert index_of(series, out)
    series.write_text("my notes")
    assert not index_of(series, out)


def test_the_writer_renames_into_place_and_leaves_nothing_of_a_failed_body(tmp_path):
    out = tmp_path / "times.csv"
    with atomic_paths(out) as (work,):
        assert work.parent == out.parent and work.name.startswith(".times.csv.partial-") and work.suffix == ".csv"
        work.write_text("t\n0.0\n1.0\n")
    assert sorted(os.listdir(tmp_path)) == ["times.csv"]  # renamed into place; lock and temporary gone
    with pytest.raises(RuntimeError):
        with atomic_paths(tmp_path / "broken.csv") as (work,):
            work.write_text("half")
            raise RuntimeError("the body failed")
    assert sorted(os.listdir(tmp_path)) == ["times.csv"]  # nothing left of the failed output


def test_a_second_writer_of_one_output_is_refused_at_once(tmp_path):
    out = tmp_path / "busy.npz"
    with atomic_paths(out) as (work,):
        with pytest.raises(OutputError, match="another rotflow run is writing it"):
            with atomic_paths(out):
                pass
        work.write_bytes(b"done")
    assert out.read_bytes() == b"done" and sorted(os.listdir(tmp_path)) == ["busy.npz"]


def test_clean_stale_removes_a_killed_runs_temporaries_only(tmp_path):
    (tmp_path / ".mesh.vtk.partial-4242.vtk").write_bytes(b"half a mesh")  # a killed run's
    (tmp_path / ".mesh.vtk.partial-4243").mkdir()  # named like a temporary, but not marked: the user's
    clean_stale(tmp_path / "mesh.vtk")
    assert sorted(os.listdir(tmp_path)) == [".mesh.vtk.partial-4243"]


def test_clean_stale_removes_a_marked_temporary_folder_and_only_the_link_to_a_folder(tmp_path):
    from rotflow.io.atomic import MARKER

    stale = tmp_path / ".frames.partial-4244"  # a killed run's folder, marked as rotflow's
    (stale / "sub").mkdir(parents=True)
    (stale / MARKER).write_text("{}")
    (stale / "sub" / "f_000.vtp").write_text("frame")
    users = tmp_path / "users"
    users.mkdir()
    (users / "keep.txt").write_text("mine")
    (tmp_path / ".frames.partial-4245").symlink_to(users, target_is_directory=True)  # a link: only it goes
    clean_stale(tmp_path / "frames")
    assert sorted(os.listdir(tmp_path)) == ["users"] and (users / "keep.txt").read_text() == "mine"


def test_an_output_under_a_file_is_refused_naming_its_folder(tmp_path):
    (tmp_path / "afile").write_text("mine")
    with pytest.raises(OutputError, match=r"m\.txt: its folder cannot be made \(Not a directory\)"):
        with atomic_paths(tmp_path / "afile" / "sub" / "m.txt") as (tmp,):
            tmp.write_text("never")
    assert sorted(os.listdir(tmp_path)) == ["afile"] and (tmp_path / "afile").read_text() == "mine"
