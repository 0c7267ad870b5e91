"""Built-in example pairs: the shapes ``rotflow demo`` runs on, generated in code (no files needed)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import shapes
from .so3 import matrix_from_axis_angle

__all__ = ["ExamplePair", "example_pairs"]


@dataclass(frozen=True)
class ExamplePair:
    """Two corresponding shapes for ``rotflow demo``.

    Attributes
    ----------
    name : str
        The demo's output folder.
    description : str
    points0, points1 : ndarray, shape (n, d)
        A closed curve (d = 2) or a mesh (d = 3).
    faces : ndarray of int, shape (m, 3), optional

    Examples
    --------
    >>> import numpy as np
    >>> pair = ExamplePair("tiny", "a segment moved by one", np.zeros((2, 2)), np.ones((2, 2)))
    >>> pair.name, pair.points1.shape, pair.faces is None
    ('tiny', (2, 2), True)
    """

    name: str
    description: str
    points0: np.ndarray
    points1: np.ndarray
    faces: np.ndarray | None = None


def example_pairs() -> list[ExamplePair]:
    """The demo's four pairs, built anew: a 2D similarity, bent ellipses, a congruent 3D pair turned 160 degrees, bent surfaces.

    Examples
    --------
    >>> pairs = example_pairs()
    >>> [p.name for p in pairs]
    ['similar-2d', 'bent-ellipse-2d', 'congruent-3d', 'bent-surface-3d']
    >>> pairs[2].points0.shape, pairs[2].faces.shape
    ((642, 3), (1280, 3))
    """
    blad = shapes.bladder(80)
    similar = shapes.similarity_2d(blad, angle=2.2, scale=1.6, translation=(3.0, 1.5))
    e = shapes.ellipse(80, 2.0, 0.8)
    bent0, bent1 = shapes.bend(e, 0.45), shapes.bend(e, -0.45) + [0.3, 0.2]
    surf, faces = shapes.ellipsoid((2.0, 1.0, 0.6), 3)
    r = matrix_from_axis_angle(np.array([1.0, 1.0, 0.5]) / 1.5, np.radians(160.0))
    congruent = surf @ r.T + [4.0, -1.0, 2.0]
    b0 = shapes.bend(surf, 0.4, axis=0, up=2)
    b1 = shapes.bend(surf * [1.1, 0.9, 1.0], -0.35, axis=0, up=2) @ matrix_from_axis_angle([0, 0, 1], 1.2).T
    return [
        ExamplePair("similar-2d", "a bladder-like contour and a similar copy (turned 126 deg, scaled 1.6)", blad, similar),
        ExamplePair("bent-ellipse-2d", "an ellipse bent one way, then the other (concave to convex)", bent0, bent1),
        ExamplePair("congruent-3d", "an ellipsoid and a congruent copy turned by 160 deg", surf, congruent, faces),
        ExamplePair("bent-surface-3d", "an ellipsoid bent one way and, stretched and turned, the other", b0, b1, faces),
    ]
