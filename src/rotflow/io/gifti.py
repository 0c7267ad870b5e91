"""GIfTI surfaces (.gii, .gii.gz) through nibabel. rotflow reads the bytes itself, bounded, checks each
``<DataArray>``'s declared dimensions, then lets nibabel parse them from memory, which also means no
``ExternalFileName`` is followed.
"""

from __future__ import annotations

import base64
import binascii
import gzip
import io
import math
import os
import zlib
from xml.etree import ElementTree

import numpy as np

from . import limits, provenance
from ..limits import GIFTI_GZIP_RATIO as _MAX_RATIO, VERTICES_ENV
from .._optional import require
from .formats import Format, register
from .shape import Shape, ShapeFileError, integer_faces

__all__: list[str] = []  # read and written through rotflow.io.read_shape, write_shape

_CHUNK = 1 << 20
_EXTERNAL = "rotflow reads only the files it is given"


def _read_bytes(path) -> bytes:
    """The file's XML, refusing more than :func:`~rotflow.io.limits.max_gifti_bytes` of it."""
    limit = limits.max_gifti_bytes()
    why = f"more than a surface within the limit of {limits.max_vertices()} vertices needs"
    why += f" (raise it with --max-vertices or {VERTICES_ENV})"
    if not str(path).lower().endswith(".gz"):
        size = os.path.getsize(path)
        if size > limit:
            raise ShapeFileError(path, f"holds {limits.human_bytes(size)}, {why}")
        with open(path, "rb") as fh:
            return fh.read()
    try:
        # first pass: count what it inflates to, 1 MB a read, so a bomb is never held in memory
        total = 0
        # surface XML compresses a few times at most: far past that ratio it is a bomb
        packed = os.path.getsize(path)
        ratio_limit = max(128 << 20, _MAX_RATIO * packed)
        with gzip.open(path, "rb") as fh:
            while chunk := fh.read(_CHUNK):
                total += len(chunk)
                if total > limit:
                    raise ShapeFileError(path, f"decompresses to more than {limits.human_bytes(limit)}, {why}")
                if total > ratio_limit:
                    raise ShapeFileError(path, f"decompresses to more than {_MAX_RATIO} times its {limits.human_bytes(packed)}; "
                                               "a surface does not compress that well (corrupt, or a decompression bomb)")
        with gzip.open(path, "rb") as fh:  # bounded now
            return fh.read()
    except (OSError, EOFError, zlib.error) as exc:
        raise ShapeFileError(path, f"not a readable gzip file ({type(exc).__name__}: {exc})") from exc


def _declared(path, index: int, attrs: dict):
    """``(shape, dtype, encoding, intent)`` a DataArray declares, with nibabel's defaults; None where nibabel
    would refuse the attributes before decoding."""
    from nibabel.gifti.gifti import gifti_encoding_codes
    from nibabel.nifti1 import data_type_codes, intent_codes

    external = attrs.get("ExternalFileName", "").strip()
    try:
        encoding = gifti_encoding_codes.label[attrs.get("Encoding", "GZipBase64Binary")]
    except KeyError:
        encoding = None
    if external or encoding == "External":
        ref = f"ExternalFileName={external}" if external else "Encoding=ExternalFileBinary"
        raise ShapeFileError(path, f"DataArray {index} uses an external data file ({ref}); {_EXTERNAL}")
    try:
        ndim = int(attrs.get("Dimensionality", 0))
        shape = tuple(int(attrs[f"Dim{i}"]) for i in range(ndim) if f"Dim{i}" in attrs)
        dtype = np.dtype(data_type_codes.dtype[attrs.get("DataType", 0)])
        intent = intent_codes.label[attrs.get("Intent", 0)]
    except (KeyError, ValueError, TypeError):
        return None
    if encoding is None:
        return None
    if any(d < 0 for d in shape):  # numpy would infer a -1 from the data, unbounded
        raise ShapeFileError(path, f"DataArray {index} declares a negative dimension {shape}")
    return shape, dtype, encoding, intent


def _check_data(path, index: int, declared, text: str) -> None:
    """Refuse ``<Data>`` that cannot hold the declared values, or that inflates beyond them."""
    shape, dtype, encoding, _ = declared
    values = math.prod(shape)
    raw = values * dtype.itemsize
    what = f"DataArray {index} declares {' x '.join(map(str, shape))} values of {dtype}"
    if encoding == "ASCII":
        if limits.ascii_bytes(values) > len(text):
            raise ShapeFileError(path, f"{what} but its data hold {limits.human_bytes(len(text))} of text; truncated or corrupt")
        return
    try:
        packed = base64.b64decode(text)  # as nibabel decodes it: at most 3/4 of the text
    except (binascii.Error, ValueError):
        return  # nibabel refuses it in its own words
    if encoding == "B64BIN":
        if raw > len(packed):
            held = limits.human_bytes(len(packed))
            raise ShapeFileError(path, f"{what} ({limits.human_bytes(raw)}) but its data hold {held}; truncated or corrupt")
        return
    # B64GZ: inflate 1 MB at a time, keeping nothing, and stop past the declared size
    inflater, produced = zlib.decompressobj(), 0
    try:
        while not inflater.eof:
            out = inflater.decompress(packed, _CHUNK)
            packed, produced = inflater.unconsumed_tail, produced + len(out)
            if produced > raw:
                why = "but its compressed data expand to more; corrupt, or a decompression bomb"
                raise ShapeFileError(path, f"{what} ({limits.human_bytes(raw)}) {why}")
            if not out and not packed:
                break  # the stream ends early: nibabel refuses it
    except zlib.error:
        return


def _check_arrays(path, data: bytes) -> None:
    """Check every DataArray's attributes and data before nibabel decodes any of them."""
    index, declared = -1, None
    try:
        for event, elem in ElementTree.iterparse(io.BytesIO(data), events=("start", "end")):
            if event == "start" and elem.tag == "DataArray":
                index += 1
                declared = _declared(path, index, elem.attrib)
            elif event == "end" and elem.tag == "Data" and declared is not None:
                _check_data(path, index, declared, elem.text or "")
            elif event == "end" and elem.tag == "DataArray" and declared is not None:
                shape, dtype, _, intent = declared
                rows = shape[0] if shape else 1
                if intent == "pointset":
                    if dtype.kind == "c":
                        raise ShapeFileError(path, f"DataArray {index} holds complex numbers; coordinates must be real")
                    limits.check_vertices(path, rows)
                else:
                    limits.check_faces(path, rows, "faces" if intent == "triangle" else f"rows in DataArray {index}")
                limits.check_values(path, math.prod(shape), f"values in DataArray {index}")
                declared = None
            if event == "end":
                elem.clear()  # drop each array's text once checked: memory stays at one array
    except ElementTree.ParseError:
        return  # malformed XML: nibabel refuses it in its own words


def read_gifti(path) -> Shape:
    """Read the POINTSET (and TRIANGLE) arrays of a ``.gii`` or ``.gii.gz`` as a mesh or points, in file
    order, ``meta["gifti"]`` from :func:`gifti_meta`; bytes bounded and arrays checked before nibabel parses."""
    nib = require("nibabel", f"reading {path}")
    data = _read_bytes(path)
    _check_arrays(path, data)
    try:
        img = nib.gifti.GiftiImage.from_bytes(data)
        points = img.agg_data("NIFTI_INTENT_POINTSET")
        faces = img.agg_data("NIFTI_INTENT_TRIANGLE")
    except Exception as exc:
        if "ExternalFileBinary" in str(exc):  # nibabel's own refusal when parsing from memory
            raise ShapeFileError(path, f"uses an external data file (Encoding=ExternalFileBinary); {_EXTERNAL}") from exc
        raise ShapeFileError(path, f"not a readable GIfTI surface ({type(exc).__name__}: {exc})") from exc
    if points is None or (isinstance(points, tuple) and not points):
        raise ShapeFileError(path, "has no NIFTI_INTENT_POINTSET array (not a surface)")
    points = np.asarray(points, dtype=np.float64)
    faces = None if faces is None or (isinstance(faces, tuple) and not faces) else integer_faces(faces, path)
    return Shape(points, faces, True, {}, str(path), {"gifti": gifti_meta(img)})


def _array_meta(img, intent: str) -> dict | None:
    arrays = img.get_arrays_from_intent(intent)
    if not arrays:
        return None
    c = arrays[0].coordsys
    coordsys = None if c is None else {"dataspace": int(c.dataspace), "xformspace": int(c.xformspace),
                                       "xform": np.array(c.xform, dtype=np.float64)}
    return {"meta": dict(arrays[0].meta), "coordsys": coordsys}


def gifti_meta(img) -> dict:
    """What a GIfTI image says about its surface as plain Python: ``"meta"``, and for the first POINTSET and
    TRIANGLE arrays their ``"meta"`` and ``"coordsys"`` (None without such an array)."""
    return {"meta": dict(img.meta),
            "pointset": _array_meta(img, "NIFTI_INTENT_POINTSET"),
            "triangle": _array_meta(img, "NIFTI_INTENT_TRIANGLE")}


def _nib_meta(nib, meta):
    return nib.gifti.GiftiMetaData({str(k): str(v) for k, v in (meta or {}).items()})


def write_gifti(path, shape: Shape) -> None:
    """Write a 3D triangle mesh as GIfTI (POINTSET float32, TRIANGLE int32, gzipped for ``.gz``), with the
    metadata and coordinate systems read and the provenance in the image metadata."""
    nib = require("nibabel", f"writing {path}")
    if shape.faces is None or shape.dim != 3:
        raise ShapeFileError(path, "GIfTI holds 3D triangle surfaces")
    kept = (shape.meta or {}).get("gifti") or {}
    arrays = []
    for data, intent, key in ((shape.points.astype(np.float32), "NIFTI_INTENT_POINTSET", "pointset"),
                              (np.asarray(shape.faces, dtype=np.int32), "NIFTI_INTENT_TRIANGLE", "triangle")):
        info = kept.get(key) or {}
        c = info.get("coordsys")  # as gifti_meta read it, or None
        xform = np.asarray(c["xform"], dtype=np.float64).reshape(4, 4) if c else None
        extra = {"coordsys": nib.gifti.GiftiCoordSystem(int(c["dataspace"]), int(c["xformspace"]), xform)} if c else {}
        arrays.append(nib.gifti.GiftiDataArray(data, intent=intent, meta=_nib_meta(nib, info.get("meta")), **extra))

    meta = dict(kept.get("meta") or {})
    meta.update({provenance.VERSION_KEY: provenance.version(), provenance.COMMAND_KEY: provenance.command()})
    img = nib.gifti.GiftiImage(meta=_nib_meta(nib, meta), darrays=arrays)
    if str(path).lower().endswith(".gz"):
        with gzip.open(path, "wb") as fh:
            fh.write(img.to_bytes())
    else:
        nib.save(img, str(path))


register(Format("gifti", "shape", (".gii", ".gii.gz"), read_gifti, write_gifti, ("nibabel",), ("nibabel",), holds=("mesh",)))
