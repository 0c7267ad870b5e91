"""FreeSurfer surfaces (``lh.white``, ``rh.pial``, ...) through nibabel: a file of one of :data:`SUFFIXES`,
or without a suffix starting with FreeSurfer's magic number. The volume geometry and creation stamp are
kept in ``Shape.meta["freesurfer"]`` and written again, so Freeview places an output as its input.
"""

from __future__ import annotations

import os
import warnings

import numpy as np

from . import limits, provenance
from ..limits import HEADER_BYTES as _HEADER, VERTICES_ENV
from .._optional import require
from .formats import Format, register
from .shape import Shape, ShapeFileError, integer_faces

__all__: list[str] = []  # read and written through rotflow.io.read_shape, write_shape

#: The suffixes FreeSurfer gives its surfaces (``lh.white``); a name without one is sniffed.
SUFFIXES = (".white", ".pial", ".inflated", ".sphere", ".orig", ".smoothwm")

STAMP = "created by rotflow"


# FreeSurfer's surface magic numbers as nibabel tests them: triangles, int16 quads, float32 quads.
_TRIANGLE_MAGIC, _QUAD_MAGIC, _NEW_QUAD_MAGIC = 16777214, 16777215, 16777213
_MAGICS = (_TRIANGLE_MAGIC, _QUAD_MAGIC, _NEW_QUAD_MAGIC)


def is_freesurfer_file(path) -> bool:
    """Whether the file starts with one of FreeSurfer's surface magic numbers (triangle or quad)."""
    require("nibabel", f"reading {path}")
    return _magic(path) in _MAGICS


def _magic(path) -> int | None:
    with open(path, "rb") as fh:
        head = fh.read(3)
    return int.from_bytes(head, "big") if len(head) == 3 else None


def read_freesurfer(path) -> Shape:
    """Read a FreeSurfer surface (quads split by nibabel) as a mesh in file order, ``meta["freesurfer"]``
    holding ``volume_info`` and ``create_stamp``; an unparsable volume-geometry footer is dropped, as
    FreeSurfer does."""
    require("nibabel", f"reading {path}")
    from nibabel.freesurfer import read_geometry

    size = os.path.getsize(path)
    cap = limits.max_vertices()
    most = 12 * cap + 24 * limits.max_faces() + _HEADER  # float32 xyz per vertex, int32 (or 3-byte) corners per face
    if size > most:
        raise ShapeFileError(path, f"holds {limits.human_bytes(size)}, more than a surface within the limit of {cap} vertices needs "
                                   f"(raise it with --max-vertices or {VERTICES_ENV})")
    magic = _magic(path)
    if magic not in _MAGICS:
        raise ShapeFileError(path, "is not a FreeSurfer surface (it does not start with a FreeSurfer triangle or quad magic "
                                   "number); FreeSurfer curvature, label and annotation files are not surfaces")
    quad = magic != _TRIANGLE_MAGIC
    volume_info, stamp = {}, None
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # "No volume information contained in the file"
        try:
            if quad:
                points, faces = read_geometry(str(path))
            else:
                points, faces, volume_info, stamp = read_geometry(str(path), read_metadata=True, read_stamp=True)
        except (OSError, UnicodeDecodeError):  # an unparsable volume-geometry footer: keep the geometry
            points, faces, stamp = read_geometry(str(path), read_stamp=True)
            volume_info = {}
    points = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    limits.check_vertices(path, len(points))
    limits.check_faces(path, len(faces))
    faces = integer_faces(np.asarray(faces).reshape(-1, 3), path)
    info = {"volume_info": {k: (np.array(v) if isinstance(v, np.ndarray) else v) for k, v in dict(volume_info).items()},
            "create_stamp": stamp}
    return Shape(points, faces, True, {}, str(path), {"freesurfer": info})


def write_freesurfer(path, shape: Shape) -> None:
    """Write a 3D triangle mesh as FreeSurfer geometry (float32, big-endian) with the volume geometry read and
    the stamp ``created by rotflow VERSION: COMMAND``; point data is not written."""
    require("nibabel", f"writing {path}")
    from nibabel.freesurfer import write_geometry

    if shape.faces is None or shape.dim != 3:
        raise ShapeFileError(path, "FreeSurfer geometry holds 3D triangle surfaces")
    if max(len(shape.points), len(shape.faces)) >= 2**31:
        raise ShapeFileError(path, "has more vertices or faces than FreeSurfer's 32-bit counts hold")
    kept = (shape.meta or {}).get("freesurfer") or {}
    volume_info = kept.get("volume_info") or None
    write_geometry(str(path), np.asarray(shape.points, dtype=np.float64), np.asarray(shape.faces, dtype=np.int64),
                   create_stamp=f"{STAMP} {provenance.line()[len('rotflow '):]}", volume_info=volume_info)


register(Format("freesurfer", "shape", SUFFIXES + ("",), read_freesurfer, write_freesurfer, ("nibabel",), ("nibabel",),
                sniff=is_freesurfer_file, holds=("mesh",)))
