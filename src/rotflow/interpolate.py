"""One call from two shapes as the user has them (points, and faces for meshes) to a flow: frames from the data, prealignment, key frames."""

from __future__ import annotations

from functools import partial

import numpy as np

from ._checks import as_point_pair, as_faces, as_points, same_shape
from .align import ALIGN_MODES, AlignedFlow
from .flow import AXIS_SIGNS, RotationalFlow, StraightFlow
from .frames import _iterations, curve_frames, mesh_frames, neighbourhood_rotations, rotations_on_rings
from .keyframes import KeyframeFlow
from .neighbours import knn_edges, polyline_edges, rings_and_edges

__all__ = ["flow_between", "frames_for", "FRAME_METHODS", "FLOW_METHODS"]

FRAME_METHODS = ("auto", "neighbourhood", "normals")
FLOW_METHODS = {"rotational": RotationalFlow, "straight": StraightFlow}

#: Default frames for every kind of shape: neighbourhood rotations won on the bent ellipsoids (docs/frames.md).
DEFAULT_FRAMES = "neighbourhood"
#: Default prealignment of the rotational flow (``align="auto"``): see :func:`flow_between`.
DEFAULT_ALIGN = "rigid"


def shape_edges(points, *, faces=None, closed: bool | None = None, k: int = 8) -> np.ndarray:
    """Neighbour pairs of a shape: mesh edges with faces, polyline edges for a 2D curve, else the k nearest neighbours."""
    return _structure(as_points("points", points), faces, closed, k)[1]


def _structure(p: np.ndarray, faces, closed, k: int, checked: bool = False):
    """The one-rings ``(indptr, cols)`` and the edges of a shape (:func:`shape_edges`), built once (``checked`` faces)."""
    n = len(p)
    if faces is not None:
        f = faces if checked else as_faces("faces", faces, n)
        return rings_and_edges(f, n, cyclic=True)
    if p.shape[-1] == 2:
        edges = polyline_edges(n, closed=closed is not False)
    else:
        edges = knn_edges(p, k)
    return rings_and_edges(edges, n)


def frames_for(
    points0, points1, *, faces=None, closed: bool | None = None, frame_method: str = "auto", k: int = 8, edges=None, smooth: int = 0
):
    """Frames ``(frames0, frames1)``, each ``(n, d, d)``, derived from two corresponding shapes.

    Parameters
    ----------
    points0, points1 : array_like, shape (n, d)
    faces : array_like of int, shape (m, 3), optional
    closed : bool, optional
        2D curves: closed (default) or open.
    frame_method : {"auto", "neighbourhood", "normals"}
        ``E0 = I`` and the best-fit neighbourhood rotations, or each shape's geometric frames.
    k : int
        Neighbours per point of a 3D point set.
    edges : array_like of int, shape (m, 2), optional
    smooth : int
        "neighbourhood" only: iterations of :func:`~rotflow.frames.smooth_rotations`.

    Examples
    --------
    >>> import numpy as np
    >>> from rotflow import shapes, so2
    >>> p0 = shapes.ellipse(12)
    >>> e0, e1 = frames_for(p0, so2.rotate(0.5, p0))
    >>> float(so2.angle_from_matrix(e1).round(12).max()), bool((e0 == np.eye(2)).all())
    (0.5, True)
    """
    p0 = as_points("points0", points0)
    p1 = as_points("points1", points1, dim=p0.shape[-1])
    same_shape("points0", p0, "points1", p1)
    d = p0.shape[-1]
    method = DEFAULT_FRAMES if frame_method == "auto" else frame_method
    if method == "normals" and smooth != 0:
        raise ValueError("smooth: applies to frame_method='neighbourhood' only (normal frames are not smoothed)")
    if method == "neighbourhood":
        edges = shape_edges(p0, faces=faces, closed=closed, k=k) if edges is None else edges
        rot = neighbourhood_rotations(p0, p1, edges, smooth=smooth)
        return np.broadcast_to(np.eye(d), rot.shape).copy(), rot
    if method == "normals":
        if faces is not None:
            return mesh_frames(p0, faces), mesh_frames(p1, faces)
        if d == 2:
            c = closed is not False
            return curve_frames(p0, closed=c), curve_frames(p1, closed=c)
        raise ValueError("frame_method='normals' needs faces for 3D points (a point set has no normals); use 'neighbourhood'")
    raise ValueError(f"frame_method: expected one of {FRAME_METHODS}, got {method!r}")


def flow_between(
    points0,
    points1,
    *,
    frames0=None,
    frames1=None,
    faces=None,
    closed: bool | None = None,
    frame_method: str = "auto",
    method: str = "rotational",
    align: str = "auto",
    keys=(),
    axis_sign: str = "auto",
    k: int = 8,
    project: bool = False,
    smooth: int = 0,
):
    """Build the flow between two corresponding shapes.

    Parameters
    ----------
    points0, points1 : array_like, shape (n, d)
    frames0, frames1 : array_like, shape (n, d, d), optional
        Given frames (both or neither); otherwise :func:`frames_for`.
    faces : array_like of int, shape (m, 3), optional
    closed : bool, optional
    frame_method : {"auto", "neighbourhood", "normals"}
    method : {"rotational", "straight"}
    align : {"auto", "none", "translate", "rigid", "similarity"}
        Prealignment (:class:`~rotflow.AlignedFlow`); "auto": rigid for the rotational flow, else none.
    keys : sequence of (points, time)
        Key shapes passed through; their frames are derived against S[0].
    axis_sign : {"auto", "consistent", "canonical"}
    k : int
        Neighbours per point of a 3D point set.
    project : bool
        Project given frames onto SO(d).
    smooth : int
        Neighbour averaging of derived neighbourhood rotations.

    Examples
    --------
    >>> import numpy as np
    >>> from rotflow import shapes
    >>> from rotflow.metrics import procrustes_over_time
    >>> p0 = shapes.ellipse(32)
    >>> p1 = shapes.similarity_2d(p0, angle=1.0, scale=1.5, translation=(3.0, 1.0))
    >>> bool(procrustes_over_time(flow_between(p0, p1), np.linspace(0, 1, 5)).max() < 1e-9)  # similar at every t
    True
    """
    if method not in FLOW_METHODS:
        raise ValueError(f"method: expected one of {tuple(FLOW_METHODS)}, got {method!r}")
    if frame_method not in FRAME_METHODS:
        raise ValueError(f"frame_method: expected one of {FRAME_METHODS}, got {frame_method!r}")
    if align == "auto":
        align = DEFAULT_ALIGN if method == "rotational" else "none"
    if align not in ALIGN_MODES:
        raise ValueError(f"align: expected one of {ALIGN_MODES}, got {align!r}")
    p0, p1 = as_point_pair(points0, points1)
    if faces is not None:
        faces = as_faces("faces", faces, len(p0))
    if (frames0 is None) != (frames1 is None):
        raise ValueError("frames0 and frames1: give both or neither")
    if frames0 is not None and smooth != 0:
        raise ValueError("smooth: smooths derived frames only; smooth given frames with rotflow.frames.smooth_rotations")
    cls = FLOW_METHODS[method]
    resolved = DEFAULT_FRAMES if frame_method == "auto" else frame_method
    if axis_sign not in AXIS_SIGNS:
        raise ValueError(f"axis_sign: expected one of {AXIS_SIGNS}, got {axis_sign!r}")
    rule = "canonical" if axis_sign == "canonical" else "consistent"  # the edges are known here
    needs_edges = rule == "consistent" or (frames0 is None and resolved == "neighbourhood")
    rings, edges = _structure(p0, faces, closed, k, checked=True) if needs_edges else (None, None)  # once
    kwargs = dict(axis_sign=rule, edges=edges if rule == "consistent" else None, project=project)
    if align != "none":
        cls = partial(AlignedFlow, align=align, flow=cls)

    shapes_ = [p0] + [as_points(f"keys[{i}]", kp, dim=p0.shape[-1]) for i, (kp, _) in enumerate(keys)] + [p1]
    for i, s in enumerate(shapes_[1:-1]):
        same_shape("points0", p0, f"keys[{i}]", s)
    times = [0.0] + [float(kt) for _, kt in keys] + [1.0]
    if frames0 is not None:
        if keys:
            raise ValueError("keys: key shapes with user-given frames are not supported; derive frames instead")
        fr = [frames0, frames1]
    elif resolved == "neighbourhood":
        # Rotations are relative, so chain them through the keys: E_k = R(S0 -> S_k).
        fr = [None] + [rotations_on_rings(p0, s, rings, smooth=_iterations(smooth, "smooth")) for s in shapes_[1:]]
        fr[0] = np.eye(p0.shape[-1])  # one frame for every vertex (the flows broadcast it)
    else:
        fr = [frames_for(p0, s, faces=faces, closed=closed, frame_method=resolved, k=k, smooth=smooth)[1] for s in shapes_]
    if len(shapes_) == 2:
        if frames0 is None:  # the derived frames are ours: only the points need copies (no second copy inside)
            return cls(np.array(p0), fr[0], np.array(p1), fr[1], copy=False, **kwargs)
        return cls(p0, fr[0], p1, fr[1], **kwargs)
    return KeyframeFlow(shapes_, fr, times, flow=cls, **kwargs)
