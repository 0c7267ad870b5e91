"""Helpers shared between rotflow's modules but not its API (outside ``__all__``, one-paragraph docstrings):
the values their former doctests pinned, grouped by module."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from rotflow import shapes
from rotflow.errors import InputError
from rotflow.frames import mesh_normals
from rotflow.interpolate import shape_edges
from rotflow.io import Shape, ShapeFileError
from rotflow.io.nifti import displacement_image, world_affine
from rotflow.io.shape import integer_faces
from rotflow.io.space import common_space, space_tag
from rotflow.metrics import element_orientations, shape_elements
from rotflow.neighbours import adjacency, knn_edges, polyline_edges
from rotflow.plot.drawing import check_times, closed_loop, limits, pyplot, setup_3d, shade
from rotflow.plot.figures import (animation_frames, draw_curves, figure_distances, figure_embedding, figure_explained,
                                  group_colours, near_centres)
from rotflow.plot.slices import plane_segments, scale_bar_length, slice_viewer_page, to_bytes
from rotflow.turning import consistent_turning


# rotflow.plot.drawing

def test_drawing_pyplot_and_closed_loop():
    plt = pyplot()
    fig, _ = plt.subplots()
    plt.close(fig)
    assert closed_loop([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]]).tolist() == [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [0.0, 0.0]]
    assert closed_loop([[0.0, 0.0], [1.0, 0.0]], closed=False).shape == (2, 2)


def test_drawing_limits_axes_shading_times():
    lo, hi = limits([[[0.0, 0.0], [1.0, 2.0]], [[3.0, 1.0]]], pad=0.0)
    assert (lo.tolist(), hi.tolist()) == ([0.0, 0.0], [3.0, 2.0])
    plt = pyplot()
    fig = plt.figure()
    ax = fig.add_subplot(projection="3d")
    setup_3d(ax, np.zeros(3), np.array([2.0, 1.0, 1.0]), 20.0, -60.0)
    assert tuple(float(v) for v in ax.get_xlim()) == (0.0, 2.0)
    plt.close(fig)
    tri = np.array([[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]])
    assert shade(tri, (1.0, 0.5, 0.0)).round(3).tolist() == [[0.844, 0.422, 0.0, 1.0]]
    assert check_times({"rotational": np.zeros((3, 4, 2))}, [0.0, 0.5, 1.0]) is None
    with pytest.raises(ValueError, match=r"^paths\['rotational'\] has 2 shapes for 3 times$"):
        check_times({"rotational": np.zeros((2, 4, 2))}, [0.0, 0.5, 1.0])


# rotflow.plot.figures

def test_figures_curves_centres_colours():
    e = shapes.ellipse(16)
    fig, ax = pyplot().subplots()
    draw_curves(ax, np.stack([e, 1.5 * e]), [0.0, 1.0])
    assert len(ax.lines) == 2
    pyplot().close(fig)
    c = np.array([[0.5, 0.5], [3.0, 0.0], [1e17, 0.0], [np.nan, 0.0]])
    box = [np.array([[0.0, 0.0], [1.0, 1.0]])]
    assert near_centres(c, box).tolist() == [True, False, False, False]
    assert near_centres(c, box, reach=2.0).tolist() == [True, True, False, False]
    assert group_colours(["control", "bent", "control"]) == {"control": "#1f77b4", "bent": "#ff7f0e"}


def test_figures_cohort_pictures():
    fig = figure_distances(np.array([[0.0, 1.0], [1.0, 0.0]]), ["a", "b"], rho=1.0, align="rigid")
    assert ([t.get_text() for t in fig.axes[0].get_xticklabels()], fig.axes[1].get_ylabel()) == (
        ["a", "b"], "flow distance (the members' length unit)")
    pyplot().close(fig)
    xy = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
    fig = figure_embedding(xy, np.array([2.0, 1.0, 0.0]), ["a", "b", "c"], groups=["x", "y", "x"])
    assert sorted(t.get_text() for t in fig.axes[0].texts if t.get_gid() == "member") == ["a", "b", "c"]
    assert [t.get_text() for t in fig.axes[0].get_legend().get_texts()] == ["x", "y"]
    pyplot().close(fig)
    fig = figure_explained(np.array([0.6, 0.3, 0.06, 0.04]), 5, shown=3, share=0.95)
    assert len(fig.axes[0].patches) == 3
    pyplot().close(fig)


def test_figures_animation_frames():
    e = shapes.ellipse(16)
    frames = list(animation_frames({"rotational": np.stack([e, e + 1.0])}, [0.0, 1.0], size=(2, 1), dpi=20))
    assert (len(frames), frames[0].shape) == (2, (20, 40, 3))


# rotflow.plot.slices

def test_slices_helpers():
    assert (scale_bar_length(36.0), scale_bar_length(250.0), scale_bar_length(3.0)) == (5.0, 50.0, 0.5)
    codes, w = to_bytes(np.array([0.0, 5.0, 10.0]), labels=False, window=(0, 10))
    assert (codes.tolist(), w) == ([0, 127, 255], (0, 10))
    assert to_bytes(np.array([0, 7, 3, 7]), labels=True)[0].tolist() == [0, 2, 1, 2]
    p = np.array([[0.0, 0, -1], [1, 0, 1], [0, 1, 1]])
    assert plane_segments(p, [[0, 1, 2]], 2, 0.0).round(3).tolist() == [[[0.5, 0.0], [0.0, 0.5]]]
    page = slice_viewer_page([np.zeros((2, 3, 4), np.uint8)], [0.0], [np.zeros((1, 3))])
    assert (page.startswith("<!DOCTYPE html>"), "http" in page) == (True, False)


# rotflow.io.nifti, rotflow.io.space, rotflow.io.shape

def test_nifti_world_affine_and_displacement_image():
    assert world_affine(np.eye(4), "lps")[:3, :3].diagonal().tolist() == [-1.0, -1.0, 1.0]
    d = np.zeros((2, 2, 2, 3))
    d[..., 0] = 1.0  # 1 mm towards R, in RAS
    img = displacement_image(d, np.eye(4))
    assert (img.shape, img.header.get_intent()[0], float(img.dataobj[0, 0, 0, 0, 0])) == ((2, 2, 2, 1, 3), "vector", -1.0)


def test_space_tag_and_common_space():
    assert (space_tag(Shape(np.zeros((3, 3)))), space_tag(Shape(np.zeros((3, 3)), meta={"space": "LPS"}))) == (None, "LPS")
    p = np.array([[1.0, 2.0, 3.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
    a, b = Shape(p, meta={"space": "LPS"}), Shape(p, meta={"space": "RAS"})
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        space, (a2, b2) = common_space([("a.vtk", a), ("b.vtk", b)])
    assert (space, b2.points[0].tolist(), b2.meta["space"]) == ("LPS", [-1.0, -2.0, 3.0], "LPS")
    assert str(caught[0].message) == "b.vtk: tagged SPACE=RAS, a.vtk SPACE=LPS: converted to LPS (x and y negated)"
    with pytest.raises(InputError) as err:
        common_space([("a.vtk", a)], explicit="ras")
    assert isinstance(err.value, ValueError)
    assert str(err.value) == ("a.vtk: is tagged SPACE=LPS (its file's coordinate tag) but --space ras was given; "
                              "give --space lps, or leave --space out")


def test_shape_integer_faces():
    faces = integer_faces(np.array([[0.0, 1.0, 2.0]]), "tri.npz")
    assert faces.dtype == np.int64 and faces.tolist() == [[0, 1, 2]]
    with pytest.raises(ShapeFileError, match="tri.npz"):
        integer_faces(np.array([[0.0, 1.5, 2.0]]), "tri.npz")


# the method's helpers: metrics, interpolate, neighbours, turning, frames

def test_metrics_elements():
    p = [[0.0, 0.0], [2.0, 0.0], [0.0, 1.0]]
    assert element_orientations(p, [[0, 1], [1, 2]]).tolist() == [[2.0, 0.0], [-2.0, 1.0]]
    assert element_orientations(p, [[0, 1, 2]]).tolist() == [2.0]  # twice the area, counter-clockwise
    assert shape_elements(4, 2).tolist() == [[0, 1], [1, 2], [2, 3], [3, 0]]
    assert shape_elements(4, 2, closed=False).tolist() == [[0, 1], [1, 2], [2, 3]]
    assert shape_elements(4, 3) is None


def test_edges_and_adjacency():
    assert shape_edges(shapes.ellipse(6)).tolist() == [[0, 1], [0, 5], [1, 2], [2, 3], [3, 4], [4, 5]]  # a closed curve
    assert polyline_edges(4, closed=True).tolist() == [[0, 1], [0, 3], [1, 2], [2, 3]]
    assert knn_edges([[0, 0], [1, 0], [5, 0]], k=1).tolist() == [[0, 1], [1, 2]]
    assert adjacency([[0, 1], [1, 2]], 3, self_loops=True).toarray().tolist() == [
        [1.0, 1.0, 0.0], [1.0, 1.0, 1.0], [0.0, 1.0, 1.0]]


def test_consistent_turning():
    a, _ = consistent_turning([3.1, -3.1, 3.0], [[0, 1], [1, 2]])
    assert np.round(a, 4).tolist() == [3.1, 3.1832, 3.0]  # all three now turn counter-clockwise


def test_mesh_normals():
    p = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
    n = mesh_normals(p, [[0, 1, 2], [0, 3, 1]])  # two faces folded at edge 0-1: normals +z and +y
    assert n.round(6).tolist() == [  # the vertices of the shared edge get the mean direction
        [0.0, 0.707107, 0.707107], [0.0, 0.707107, 0.707107], [0.0, 0.0, 1.0], [0.0, 1.0, 0.0]]
