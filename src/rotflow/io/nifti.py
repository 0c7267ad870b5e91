"""NIfTI images in and out through nibabel: volumes, series streamed one frame at a time, displacement fields.

The field written is ITK's ``d(x) = phi_t^-1(x) - x`` in LPS millimetres, a 5D float32 with intent
``vector`` (not 1006, which ITK 5.4 alone reads with the first two components negated); see docs/images.md.
"""

from __future__ import annotations

import gzip
import json
import os
from contextlib import ExitStack, suppress
from pathlib import Path
from typing import NamedTuple

import numpy as np

from .._optional import require
from ..limits import DEFLATE_RATIO
from .formats import Format, register
from .shape import ShapeFileError

__all__ = ["Image", "ImageFileError", "read_image", "write_displacement", "LPS_FROM_RAS", "SPACES"]

#: RAS <-> LPS: the same point's coordinates in the other convention (its own inverse).
LPS_FROM_RAS = np.diag([-1.0, -1.0, 1.0, 1.0])
#: The coordinate conventions of the shapes (``space=``, CLI ``--space``).
SPACES = ("ras", "lps")
#: The gzip level of ``.nii.gz`` outputs (nibabel's own default).
COMPRESSLEVEL = 1


def _nib():
    return require("nibabel", "reading and writing NIfTI images")


def _hushed():
    """nibabel's own logger (which prints header fixes on stderr) silenced for the duration."""
    from nibabel.imageglobals import LoggingOutputSuppressor

    return LoggingOutputSuppressor()


def _physical_bytes() -> int | None:
    try:
        return int(os.sysconf("SC_PHYS_PAGES")) * int(os.sysconf("SC_PAGE_SIZE"))
    except (AttributeError, ValueError, OSError):
        return None


def _limit_bytes() -> int | None:
    """The least of this process's memory limits (address space, data segment, its cgroup's), if any."""
    limits = []
    with suppress(ImportError, AttributeError, ValueError, OSError):
        import resource

        for which in ("RLIMIT_AS", "RLIMIT_DATA"):
            soft = resource.getrlimit(getattr(resource, which))[0]
            if soft not in (resource.RLIM_INFINITY, -1) and soft > 0:
                limits.append(int(soft))
    with suppress(OSError):
        text = Path("/sys/fs/cgroup/memory.max").read_text().strip()  # cgroup v2, the process's own cgroup
        if text.isdigit():
            limits.append(int(text))
    return min(limits) if limits else None


def _memory_bytes() -> int | None:
    """The memory this process may use: the machine's, or less under a limit (None: unknown)."""
    known = [m for m in (_physical_bytes(), _limit_bytes()) if m is not None]
    return min(known) if known else None


def _memory_phrase(memory: int) -> str:
    from .limits import human_bytes

    physical = _physical_bytes()
    if physical is not None and memory < physical:
        return f"this process may use {human_bytes(memory)} (its memory limit; the machine has {human_bytes(physical)})"
    return f"this machine has {human_bytes(memory)}"


def _default_need(shape, dtype) -> tuple[int, str]:
    count = int(np.prod(shape, dtype=object))
    return 2 * 4 * count, "the image and one frame as float32"


def _check_declared(name: str, p: Path, img, shape, need_of=None) -> None:
    """Refuse a header whose voxels cannot be in the file, or cannot be held, before reading them."""
    from .limits import human_bytes

    count = int(np.prod(shape, dtype=object))
    dtype = img.get_data_dtype()
    need = count * dtype.itemsize
    size = p.stat().st_size
    offset = int(getattr(img.dataobj, "offset", 0) or 0)
    gz = p.name.lower().endswith(".gz")
    most = size * DEFLATE_RATIO if gz else size - offset
    declared = f"{'x'.join(map(str, shape))} voxels of {dtype.name} ({human_bytes(need)})"
    if need > most:
        held = (f"{human_bytes(size)} compressed, which expands to at most {human_bytes(most)}" if gz
                else human_bytes(size))
        raise ImageFileError(name, f"declares {declared} but the file holds {held}; truncated or corrupt")
    memory = _memory_bytes()
    working, what = (need_of or _default_need)(shape, dtype)
    if memory is not None and working > memory:
        raise ImageFileError(name, f"holds {declared}; warping it needs {human_bytes(working)} ({what}), "
                                   f"{_memory_phrase(memory)} (the file is valid; warp a cropped or downsampled image)")


class ImageFileError(ShapeFileError):
    """An image file that cannot be read or written (a :class:`ShapeFileError`); the message names the file.

    Parameters
    ----------
    path : str or Path
        The file, as the user named it.
    problem : str
        What is wrong with it (one line).

    Examples
    --------
    >>> str(ImageFileError("scan.nii.gz", "is not a NIfTI image"))
    'scan.nii.gz: is not a NIfTI image'
    """


class Image(NamedTuple):
    """A 3D image read by :func:`read_image`.

    Examples
    --------
    >>> import numpy as np
    >>> im = Image(np.zeros((2, 3, 4), np.float32), np.eye(4), None, "scan.nii")
    >>> im.shape
    (2, 3, 4)
    """

    data: np.ndarray  #: (X, Y, Z) voxels: float32 intensities, or the stored integers for labels
    affine: np.ndarray  #: (4, 4) voxel indices -> RAS+ millimetres (nibabel's ``best affine``)
    header: object  #: the nibabel header, for the outputs
    path: str  #: the file as the user named it

    @property
    def shape(self) -> tuple[int, int, int]:
        """The number of voxels along each axis."""
        return tuple(int(s) for s in self.data.shape[:3])


def image_suffix(path) -> str:
    """``".nii.gz"``, ``".nii"`` or ``""`` (not a NIfTI name) of a path, in lower case."""
    name = Path(path).name.lower()
    for s in (".nii.gz", ".nii"):
        if name.endswith(s) and len(name) > len(s):
            return s
    return ""


def read_image(path, *, labels: bool = False, need=None) -> Image:
    """Read a 3D NIfTI image (``.nii`` or ``.nii.gz``, NIfTI-1 or NIfTI-2) with nibabel.

    A 4D image with one volume counts as 3D; the affine is nibabel's (sform, else qform).

    Parameters
    ----------
    path : str or Path
        The image.
    labels : bool
        A label map: voxels as stored (integers, unscaled); otherwise scaled float32 intensities.
    need : callable, optional
        ``need(shape, dtype) -> (bytes, what)``, the memory the caller's work needs, checked from the
        header against the memory this process may use before a voxel is read (default: the image
        and one frame as float32).

    Raises
    ------
    ImageFileError
        Missing, not NIfTI, corrupt or truncated, not one 3D volume, too large for memory,
        non-finite values, a singular affine, or (``labels``) non-integer values.

    Examples
    --------
    >>> image_suffix("scan.nii.gz")  # a name read_image reads
    '.nii.gz'
    >>> im = read_image("scan.nii.gz")  # doctest: +SKIP
    """
    nib = _nib()
    name, p = str(path), Path(path)
    if not p.is_file():
        raise ImageFileError(name, "is not a regular file" if p.exists() else "no such file")
    try:
        with _hushed():
            img = nib.load(name)
    except Exception as exc:  # nibabel's ImageFileError, gzip/EOF errors, header errors
        raise ImageFileError(name, f"cannot be read as a NIfTI image ({type(exc).__name__}: {exc})") from exc
    if not isinstance(img, (nib.Nifti1Image, nib.Nifti2Image)):
        raise ImageFileError(name, f"is a {type(img).__name__}, not a NIfTI image; convert it to .nii.gz "
                                   "(e.g. with nibabel or 3D Slicer)")
    shape = tuple(int(s) for s in img.shape)
    while len(shape) > 3 and shape[-1] == 1:
        shape = shape[:-1]
    if len(shape) != 3 or min(shape) < 1:
        what = f"{len(shape)}D image of shape {tuple(img.shape)}"
        hint = "; warp one volume at a time (e.g. nibabel's image.slicer[..., k])" if len(shape) == 4 else ""
        raise ImageFileError(name, f"is a {what}, not one 3D volume{hint}")
    _check_declared(name, p, img, shape, need)
    try:
        if labels:
            data = np.asanyarray(img.dataobj.get_unscaled() if hasattr(img.dataobj, "get_unscaled") else img.dataobj)
        else:
            data = img.get_fdata(dtype=np.float32)
    except Exception as exc:  # truncated data, bad gzip stream
        raise ImageFileError(name, f"its voxels cannot be read (corrupt or truncated: {type(exc).__name__}: {exc})") from exc
    data = data.reshape(shape)
    if labels:
        native = np.dtype(data.dtype.type)  # the native byte order
        data = data.view(native) if data.dtype.isnative else data.astype(native)
        whole = data.dtype.kind == "f" and np.isfinite(data).all() and np.array_equal(data, np.round(data))
        if data.dtype.kind not in "iub" and not whole:
            raise ImageFileError(name, f"--labels: a label map holds integers; its voxels are {data.dtype} with "
                                       "non-integer values")
    elif not np.isfinite(data).all():
        raise ImageFileError(name, "holds NaN or infinite values")
    affine = np.asarray(img.affine, dtype=np.float64)
    if not np.isfinite(affine).all() or abs(np.linalg.det(affine[:3, :3])) < 1e-12:
        raise ImageFileError(name, "its affine (voxel to world) is singular or not finite")
    return Image(data, affine, img.header, name)


def _space(space) -> str:
    s = str(space).lower()
    if s not in SPACES:
        raise ValueError(f"space: expected 'ras' or 'lps', got {space!r}")
    return s


def world_affine(affine, space: str = "ras") -> np.ndarray:
    """The voxel -> world affine in the shapes' coordinates: the NIfTI affine (voxel indices to RAS+) for ``space="ras"`` (NIfTI, FreeSurfer), ``diag(-1, -1, 1, 1) @ affine`` for ``"lps"`` (ITK, ANTs, 3D Slicer)."""
    s = _space(space)
    a = np.asarray(affine, dtype=np.float64)
    return a.copy() if s == "ras" else LPS_FROM_RAS @ a


def _output_header(header, shape, dtype, affine, *, times=None, slope_inter=(1.0, 0.0), intent=None):
    """A NIfTI-1 header for an output: the input's units and form codes, the output's geometry, provenance."""
    nib = _nib()
    if header is None:
        hdr = nib.Nifti1Header()
    else:
        with _hushed():  # a NIfTI-2 header's sizeof_hdr (540) is fixed with a log line
            hdr = nib.Nifti1Header.from_header(header)  # a copy, NIfTI-2 converted
        hdr.extensions.clear()
    hdr.set_data_shape(shape)
    hdr.set_data_dtype(dtype)
    hdr.set_qform(affine, code=int(hdr["qform_code"]) or 1)
    hdr.set_sform(affine, code=int(hdr["sform_code"]) or 1)
    hdr["scl_slope"], hdr["scl_inter"] = np.nan, np.nan
    hdr.set_slope_inter(*slope_inter)
    hdr["vox_offset"] = 0
    hdr["cal_min"] = hdr["cal_max"] = 0
    hdr["glmin"] = hdr["glmax"] = 0
    space_units = hdr.get_xyzt_units()[0]
    if len(shape) >= 4:
        step = 1.0
        if times is not None and len(times) > 1:
            d = np.diff(np.asarray(times, dtype=np.float64))
            step = float(d[0]) if np.allclose(d, d[0]) and d[0] > 0 else 1.0
        zooms = list(hdr.get_zooms()[:3]) + [step] + [1.0] * (len(shape) - 4)
        hdr.set_zooms(zooms)
        hdr.set_xyzt_units(space_units, "unknown")
    hdr.set_intent(intent or "none", ())
    from . import provenance

    hdr["descrip"] = provenance.line(79, ascii=True).encode("ascii")
    doc = provenance.info()
    if times is not None:
        doc["times"] = [float(t) for t in times]
    hdr.extensions.append(nib.nifti1.Nifti1Extension("comment", json.dumps({"rotflow": doc}).encode()))
    return hdr


class VolumeStream:
    """Write a 3D or 4D NIfTI file one 3D frame at a time (the header first, then each frame in Fortran
    order, gzipped for ``.gz``): nibabel's save of the whole array in the memory of one frame; not atomic."""

    def __init__(self, path, shape, count: int, dtype, affine, header=None, *, times=None, slope_inter=(1.0, 0.0),
                 compress: bool | None = None):
        self.path = Path(path)
        self.shape = tuple(int(s) for s in shape)
        if len(self.shape) != 3 or min(self.shape) < 1:
            raise ValueError(f"a frame is a 3D volume of positive size, got shape {shape}")
        self.count = int(count)
        if self.count < 1:
            raise ValueError(f"count: at least one frame, got {count}")
        self.dtype = np.dtype(dtype)
        if times is not None and len(times) != self.count:
            raise ValueError(f"times: {len(times)} times for {self.count} frames")
        full = self.shape if self.count == 1 else self.shape + (self.count,)
        self.header = _output_header(header, full, self.dtype, np.asarray(affine, dtype=np.float64), times=times,
                                     slope_inter=slope_inter)
        self.written = 0
        if compress is None:
            compress = self.path.name.lower().endswith(".gz")
        raw = open(self.path, "wb")
        try:
            self._file = gzip.GzipFile(fileobj=raw, mode="wb", compresslevel=COMPRESSLEVEL, mtime=0) if compress else raw
        except BaseException:
            raw.close()
            raise
        self._raw = raw
        self.header.write_to(self._file)
        pad = int(self.header.get_data_offset()) - (348 + 4 + self.header.extensions.get_sizeondisk())
        if pad > 0:
            self._file.write(b"\x00" * pad)

    def write(self, frame) -> None:
        """Append one frame; a ValueError for a wrong shape, an extra frame, or values the type cannot hold."""
        a = np.asarray(frame)
        if a.shape != self.shape:
            raise ValueError(f"a frame of shape {a.shape}; the stream's frames are {self.shape}")
        if self.written >= self.count:
            raise ValueError(f"more than the {self.count} frames announced")
        if a.dtype != self.dtype:
            if self.dtype.kind in "iub":
                info = np.iinfo(self.dtype)
                if a.dtype.kind == "f" and not (np.isfinite(a).all() and np.array_equal(a, np.round(a))):
                    raise ValueError(f"non-integer values for an integer ({self.dtype}) image")
                if a.size and (a.min() < info.min or a.max() > info.max):
                    raise ValueError(f"values beyond the range of {self.dtype}")
            a = a.astype(self.dtype)
        a = a.astype(a.dtype.newbyteorder(self.header.endianness), copy=False)  # the header's byte order
        self._file.write(np.asfortranarray(a).tobytes(order="F"))
        self.written += 1

    def close(self) -> None:
        """Finish the file (flush the gzip stream); a ValueError if fewer frames were written than announced."""
        if self._file is None:
            return
        try:
            if self._file is not self._raw:
                self._file.close()
        finally:
            self._raw.close()
            self._file = None
        if self.written != self.count:
            raise ValueError(f"{self.written} of the {self.count} frames announced were written")

    def __enter__(self):
        return self

    def __exit__(self, kind, exc, tb):
        try:
            self.close()
        except ValueError:
            if kind is None:
                raise  # else the body's error is the one reported (the caller removes the file)
        return False


def _frame_names(folder: Path, count: int, suffix: str = ".nii.gz") -> list[str]:
    width = max(3, len(str(count - 1)))
    return [f"{folder.name}_{k:0{width}d}{suffix}" for k in range(count)]


def write_volumes(path, frames, affine, header=None, *, count: int | None = None, dtype=None, times=None,
                  slope_inter=(1.0, 0.0), force: bool = False, inputs=(), progress=None) -> Path:
    """Write ``frames`` streamed and atomically: ``OUT.nii.gz``/``OUT.nii`` one 3D or 4D file, a name without
    a suffix a folder of ``OUT_000.nii.gz`` ... and ``times.csv``; errors are :class:`OutputError`."""
    from .atomic import OutputError, atomic_paths

    out = Path(path)
    suffix = image_suffix(out)
    folder = out.suffix == "" and suffix == ""
    if not folder and not suffix:
        raise OutputError(f"{out}: an image output is OUT.nii.gz, OUT.nii or a folder (no suffix)")
    count = len(frames) if count is None else int(count)
    it = iter(frames)
    with atomic_paths(out, force=force, inputs=inputs, folders=[folder]) as (tmp,), ExitStack() as streams:
        try:
            for k in range(count):
                try:
                    frame = np.asarray(next(it))
                except StopIteration:
                    raise OutputError(f"{out}: {k} frames for the {count} announced") from None
                if k == 0:
                    dt = np.dtype(dtype) if dtype is not None else frame.dtype
                    names = _frame_names(out, count)
                    if folder and times is not None:
                        (tmp / "times.csv").write_text("frame,file,t\n" + "".join(
                            f"{j},{n},{float(t)!r}\n" for j, (n, t) in enumerate(zip(names, times))))
                    if not folder:
                        stream = streams.enter_context(VolumeStream(tmp, frame.shape, count, dt, affine, header,
                                                                    times=times, slope_inter=slope_inter,
                                                                    compress=suffix == ".nii.gz"))
                if folder:
                    with VolumeStream(tmp / names[k], frame.shape, 1, dt, affine, header,
                                      times=None if times is None else [times[k]], slope_inter=slope_inter) as one:
                        one.write(frame)
                else:
                    stream.write(frame)
                if progress is not None:
                    progress(1)
            if count < 1:
                raise OutputError(f"{out}: no frames to write")
            streams.close()
        except ValueError as exc:
            if isinstance(exc, OutputError):
                raise
            raise OutputError(f"{out}: {exc}") from exc  # the stream's refusal of a frame
    return out


def displacement_image(displacement, affine, *, space: str = "ras", header=None, name: str = "rotflow phi^-1-x"):
    """The ITK displacement field of a backward map, as a nibabel image (float32, (X, Y, Z, 1, 3), LPS mm):
    ``displacement`` (X, Y, Z, 3) is ``d(x) = phi^-1(x) - x`` at the voxel centres in ``space`` coordinates (the forward
    field ``phi(x) - x`` uses the same writer under another intent ``name``, at most 16 characters); a ValueError for a
    wrong shape, a non-finite value, an unknown space or an affine with shear (ITK drops it)."""
    nib = _nib()
    d = np.asarray(displacement)
    d = d if d.dtype.kind == "f" else d.astype(np.float64)
    if d.ndim != 4 or d.shape[3] != 3:
        raise ValueError(f"a displacement field is (X, Y, Z, 3), got shape {d.shape}")
    if not np.isfinite(d).all():
        raise ValueError("the displacement field holds NaN or infinite values")
    s = _space(space)
    a = np.asarray(affine, dtype=np.float64)
    m = a[:3, :3]
    zooms = np.linalg.norm(m, axis=0)
    cos = m / zooms
    if not np.allclose(cos.T @ cos, np.eye(3), atol=1e-5):
        raise ValueError("the image's affine has shear; ITK keeps only rotation and spacing, so the field would be "
                         "misplaced (resample the image to a grid without shear first)")
    data = np.empty(d.shape[:3] + (1, 3), dtype=np.float32)  # one float32 copy, the LPS signs applied in place
    np.multiply(d, np.array([-1.0, -1.0, 1.0] if s == "ras" else [1.0, 1.0, 1.0], dtype=d.dtype),
                out=data[:, :, :, 0, :], casting="same_kind")
    hdr = _output_header(header, data.shape, np.float32, a, intent="vector")
    hdr.set_xyzt_units(hdr.get_xyzt_units()[0] if header is not None else "mm", "unknown")
    hdr.set_zooms(tuple(zooms) + (1.0, 1.0))
    img = nib.Nifti1Image(data, a, header=hdr)
    img.header.set_intent("vector", (), name=name)
    return img


def write_displacement(path, displacement, affine, *, space: str = "ras", header=None, force: bool = False,
                       inputs=()) -> Path:
    """Write the ITK displacement field of a backward map (:func:`displacement_image`) atomically.

    Parameters
    ----------
    path : str or Path
        ``.nii.gz`` or ``.nii``.
    displacement : array_like, shape (X, Y, Z, 3)
        ``phi^-1(x) - x`` at the voxel centres, in ``space`` coordinates.
    affine : array_like, shape (4, 4)
        The image's NIfTI affine.
    space : {"ras", "lps"}
        The coordinates of ``displacement``.
    header : nibabel header, optional
        The image's.
    force : bool
        Replace an existing output.
    inputs : sequence of paths
        Files that must not be written.

    Examples
    --------
    >>> import numpy as np
    >>> write_displacement("warp.nii.gz", np.zeros((3, 3, 3, 3)), np.eye(4))  # doctest: +SKIP
    """
    from .atomic import OutputError, atomic_paths

    out = Path(path)
    suffix = image_suffix(out)
    if not suffix:
        raise OutputError(f"{out}: a displacement field is written as .nii.gz or .nii")
    img = displacement_image(displacement, affine, space=space, header=header)
    with atomic_paths(out, force=force, inputs=inputs, folders=[False]) as (tmp,):
        _save(img, tmp, suffix)
    return out


def _save(img, path: Path, suffix: str) -> None:
    """nibabel's save to a name whose suffix may not be nibabel's (a temporary ``...partial-PID.gz``)."""
    nib = _nib()
    with open(path, "wb") as raw:
        with gzip.GzipFile(fileobj=raw, mode="wb", compresslevel=COMPRESSLEVEL, mtime=0) if suffix == ".nii.gz" else raw as f:
            img.to_file_map({"image": nib.FileHolder(fileobj=f), "header": nib.FileHolder(fileobj=f)})


def save_image(img, path) -> None:
    """Save a nibabel image to ``path`` (gzipped for ``.gz``); not atomic (inside a folder atomic_paths made)."""
    p = Path(path)
    _save(img, p, ".nii.gz" if p.name.lower().endswith(".gz") else ".nii")


register(Format("nifti", "image", (".nii", ".nii.gz"), read_image, save_image, ("nibabel",), ("nibabel",)))
