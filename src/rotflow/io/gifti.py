"""GIfTI surfaces (.gii, .gii.gz) through nibabel: brain surfaces from FreeSurfer, Workbench, fMRIPrep."""

from __future__ import annotations

import gzip

import numpy as np

from ._optional import require
from .shape import Shape, ShapeFileError

__all__ = ["read_gifti", "write_gifti"]


def read_gifti(path) -> Shape:
    """Read the POINTSET and TRIANGLE arrays of a GIfTI surface."""
    nib = require("nibabel", f"reading {path}")
    try:
        img = nib.load(str(path))
        points = img.agg_data("NIFTI_INTENT_POINTSET")
        faces = img.agg_data("NIFTI_INTENT_TRIANGLE")
    except Exception as exc:
        raise ShapeFileError(path, f"not a readable GIfTI surface ({type(exc).__name__}: {exc})") from exc
    if points is None or (isinstance(points, tuple) and not points):
        raise ShapeFileError(path, "has no NIFTI_INTENT_POINTSET array (not a surface)")
    points = np.asarray(points, dtype=np.float64)
    faces = None if faces is None or (isinstance(faces, tuple) and not faces) else np.asarray(faces, dtype=np.int64)
    return Shape(points, faces, True, {}, str(path))


def write_gifti(path, shape: Shape) -> None:
    """Write a GIfTI surface; coordinates as float32, the type every GIfTI reader accepts."""
    nib = require("nibabel", f"writing {path}")
    if shape.faces is None or shape.dim != 3:
        raise ShapeFileError(path, "GIfTI holds 3D triangle surfaces")
    img = nib.gifti.GiftiImage(
        darrays=[
            nib.gifti.GiftiDataArray(shape.points.astype(np.float32), intent="NIFTI_INTENT_POINTSET"),
            nib.gifti.GiftiDataArray(np.asarray(shape.faces, dtype=np.int32), intent="NIFTI_INTENT_TRIANGLE"),
        ]
    )
    if str(path).lower().endswith(".gz"):
        with gzip.open(path, "wb") as fh:
            fh.write(img.to_bytes())
    else:
        nib.save(img, str(path))
