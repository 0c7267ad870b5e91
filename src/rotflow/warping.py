"""What ``rotflow warp`` does: an image carried along the flow between two corresponding shapes.

``rotflow warp IMAGE A B -o OUT`` (:mod:`rotflow.cli`) calls :func:`warp_image`: it reads the image
(:func:`rotflow.io.nifti.read_image`) and the shapes (corresponding meshes or point sets in 3D, or
two medial models by their implied boundaries, in the image's world), builds the dense warp of the
flow from A to B (:meth:`rotflow.warp.Warp.between`), and writes, one time at a time in bounded
memory:

* ``OUT.nii.gz``: the image at each time on the input's grid with its affine, time on the 4th axis
  (3D for one time); or, for ``OUT`` without a suffix, a folder of 3D volumes and ``times.csv``.
  Intensities are float32 (linear or cubic interpolation, 0 outside the image); label maps keep
  their stored type and scaling, and only their own values (label-preserving resampling);
* ``OUT-slices.png``: the three orthogonal slices through the shape's centre at up to six times,
  with the contour where the shape at that time (the rotational flow, S[t]) cuts them;
* ``OUT.html``: the slice viewer (sliders over time and slice, a choice of axis, the contour);
* with ``fields``, the folder ``OUT-fields``: ``displacement_K.nii.gz`` per time (the ITK
  displacement field of the image at that time, ``d(x) = phi_t^-1(x) - x`` in LPS, see
  :mod:`rotflow.io.nifti`: ``antsApplyTransforms -t``, SimpleITK's ``DisplacementFieldTransform``,
  a 3D Slicer grid transform), ``jacobian.nii.gz`` (float32, the determinant of the Jacobian of
  that backward map ``x -> x + d(x)`` on the image grid, one volume per time: the map ANTs'
  ``CreateJacobianDeterminantImage`` measures on the same file), ``summary.json`` and
  ``summary.csv`` (per time: the minimum Jacobian, the folded voxels, det <= 0, and the residual
  ``|phi_t(A_i) - S[t]_i|`` at the shape's vertices).

The shapes' coordinates follow :mod:`rotflow.io.space`: a shape tagged by its file (3D Slicer's
``SPACE=LPS``/``RAS``, a ``.srep.json``'s ``CoordinateSystem``) is read in its own space, a target
tagged otherwise than the source is converted to the source's space, untagged shapes are taken in
the tagged one's space, or in ``space`` when given (a tag against it is refused), else in RAS.

Outputs are checked before any work (refused if they exist without ``force``, never an input) and
written atomically, all or none.
"""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np

from ._stages import begin
from .pipeline import InputError

__all__ = ["warp_image", "output_paths", "check_in_view", "FAR_MODES", "ORDERS", "PICTURE_TIMES"]

FAR_MODES = ("still", "rigid")
ORDERS = (1, 3)
#: The most times drawn in ``OUT-slices.png``.
PICTURE_TIMES = 6
#: Below this share of a shape's vertices inside the image's field of view, the run is refused.
IN_VIEW = 0.5
_SLAB = 1 << 21  # voxels per block when computing a displacement field (bounded memory)


def output_paths(output, fields: bool = False) -> dict:
    """The files ``rotflow warp -o OUT`` writes, by role.

    Parameters
    ----------
    output : str or Path
        ``OUT.nii.gz``, ``OUT.nii`` or a folder name ``OUT`` (no suffix).
    fields : bool
        Whether the fields folder is written.

    Returns
    -------
    dict
        ``volumes`` (the output itself), ``picture`` (``OUT-slices.png``), ``viewer``
        (``OUT.html``) and, with ``fields``, ``fields`` (the folder ``OUT-fields``), as Paths.

    Raises
    ------
    InputError
        Another suffix, or no name (``""``, ``"."``, ``"/"``).

    Examples
    --------
    >>> {k: str(v) for k, v in output_paths("runs/warped.nii.gz", fields=True).items()}
    {'volumes': 'runs/warped.nii.gz', 'picture': 'runs/warped-slices.png', 'viewer': 'runs/warped.html', 'fields': 'runs/warped-fields'}
    """
    from .io.nifti import image_suffix

    out = Path(output)
    suffix = image_suffix(out)
    if not suffix and out.suffix:
        raise InputError(f"{out}: rotflow warp writes OUT.nii.gz, OUT.nii or a folder OUT (no suffix), not '{out.suffix}'")
    if str(output) in ("", "-") or out.name in ("", ".", ".."):  # Path("") is ".", and "/" has no name
        raise InputError(f"-o {str(output)!r}: give the output's name (OUT.nii.gz, OUT.nii or a folder)")
    stem = out.name[: len(out.name) - len(suffix)] if suffix else out.name
    paths = {"volumes": out, "picture": out.with_name(f"{stem}-slices.png"), "viewer": out.with_name(f"{stem}.html")}
    if fields:
        paths["fields"] = out.with_name(f"{stem}-fields")
    return paths


def _share_inside(points, affine, shape) -> float:
    inv = np.linalg.inv(affine)
    idx = points @ inv[:3, :3].T + inv[:3, 3]
    inside = np.all((idx >= -0.5) & (idx <= np.asarray(shape) - 0.5), axis=1)
    return float(inside.mean())


def check_in_view(image, shapes: dict, space: str, tagged: bool = False) -> None:
    """InputError unless most vertices of each shape lie inside the image's field of view.

    Parameters
    ----------
    image : rotflow.io.nifti.Image
    shapes : dict of str -> ndarray (n, 3)
        Per file name, its points.
    space : {"ras", "lps"}
        The shapes' coordinates.
    tagged : bool
        Whether ``space`` is what the shapes' files say (their coordinate tags): then the other
        space cannot be chosen by ``--space`` (a tag against it is refused), and the message says
        that the tag may be wrong.

    Raises
    ------
    InputError
        Naming the shape, the share of its vertices inside, and, when the other convention
        would put them inside, the option that says so (the usual RAS/LPS mistake).

    Examples
    --------
    >>> import numpy as np
    >>> from rotflow.io.nifti import Image
    >>> im = Image(np.zeros((10, 10, 10)), np.eye(4), None, "scan.nii")
    >>> check_in_view(im, {"a.vtk": np.full((4, 3), 5.0)}, "ras")  # inside: no error
    >>> try:
    ...     check_in_view(im, {"a.vtk": np.array([[-5.0, -5.0, 5.0]] * 4)}, "ras")  # LPS points read as RAS
    ... except InputError as exc:
    ...     print(str(exc).split("; ")[1])
    read as LPS, 100% do: pass --space lps if the shapes are in LPS (3D Slicer models, ITK, ANTs)
    """
    from .io.nifti import world_affine

    other = "lps" if space == "ras" else "ras"
    a_here, a_other = world_affine(image.affine, space), world_affine(image.affine, other)
    for name, pts in shapes.items():
        here = _share_inside(pts, a_here, image.shape)
        if here >= IN_VIEW:
            continue
        there = _share_inside(pts, a_other, image.shape)
        msg = (f"{name}: {100 * here:.0f}% of its vertices lie inside the field of view of {image.path} (the shapes "
               f"read as {space.upper()} coordinates)")
        if there >= IN_VIEW and tagged:
            raise InputError(f"{msg}; read as {other.upper()}, {100 * there:.0f}% do: the shapes' files are tagged "
                             f"SPACE={space.upper()}; if they hold {other.upper()} coordinates, their tag is wrong: "
                             f"correct it, or remove it and pass --space {other}")
        if there >= IN_VIEW:
            raise InputError(f"{msg}; read as {other.upper()}, {100 * there:.0f}% do: pass --space {other} if the "
                             f"shapes are in {other.upper()} ({'3D Slicer models, ITK, ANTs' if other == 'lps' else 'NIfTI, FreeSurfer, nibabel'})")
        raise InputError(f"{msg}, nor as {other.upper()} ({100 * there:.0f}%); the shapes must be in the image's world "
                         "coordinates (millimetres, as its affine places its voxels)")


def _displacement(field, affine, shape):
    """``phi(x) - x`` at the voxel centres, (X, Y, Z, 3) float32, computed in slabs of x-planes."""
    from .warp import apply_grid, voxel_world

    out = np.empty(tuple(shape) + (3,), dtype=np.float32)
    per = max(1, _SLAB // max(1, shape[1] * shape[2]))
    for i0 in range(0, shape[0], per):
        i1 = min(shape[0], i0 + per)
        a = np.asarray(affine, dtype=np.float64).copy()
        a[:3, 3] = a[:3, :3] @ [i0, 0, 0] + a[:3, 3]  # the slab's own first voxel at index 0
        x = voxel_world(a, (i1 - i0, shape[1], shape[2])).reshape(-1, 3)
        out[i0:i1] = (apply_grid(field, x) - x).reshape(i1 - i0, shape[1], shape[2], 3)
    return out


def _warp_pair(source, target, *, space, max_vertices):
    """The shapes the warp is built from, in one coordinate space (:func:`rotflow.io.space.common_space`).

    Meshes or point sets as read; for two medial models, their implied boundaries (the spoke ends,
    :func:`rotflow.medial.boundary.boundary_mesh`, with the source's triangles for both), held in the
    space their files resolve to (a ``.srep.json`` in RAS, whatever system it was written in).
    """
    from .pipeline import is_medial, load_pair, medial_pair

    if not is_medial(source, target):
        return load_pair(source, target, max_vertices=max_vertices, space=space)
    from .io import Shape
    from .medial.boundary import boundary_mesh, boundary_points

    m_a, m_b = medial_pair(source, target, space=space)
    points, faces = boundary_mesh(m_a)
    meta = {"space": m_a.meta["space"]} if m_a.meta.get("space") else {}
    return Shape(points, faces, meta=dict(meta)), Shape(boundary_points(m_b), faces, meta=dict(meta))


def _picture_times(n: int, most: int) -> list[int]:
    if n <= most:
        return list(range(n))
    return sorted(set(np.round(np.linspace(0, n - 1, most)).astype(int).tolist()))


def warp_image(image, source, target, output, *, steps: int = 11, times=None, labels: bool = False,
               fields: bool = False, far: str = "still", space: str | None = None, order: int = 1, force: bool = False,
               max_vertices: int | None = None, margin: float | None = None, progress=None) -> dict:
    """``rotflow warp``: the image carried along the flow from shape ``source`` to ``target``.

    Parameters
    ----------
    image : str or Path
        A 3D NIfTI image (``.nii``, ``.nii.gz``) in which ``source`` lies.
    source, target : str or Path
        Corresponding 3D shapes (meshes or point sets: the same vertex count and faces), or two
        medial models of the same structure (warped by their implied boundaries), in the image's
        world coordinates (their own tags, else ``space``).
    output : str or Path
        ``OUT.nii.gz`` / ``OUT.nii`` (one file: 4D, or 3D for one time) or a folder ``OUT``; the
        companions are named after it (:func:`output_paths`).
    steps : int
        Evenly spaced times in [0, 1] (default 11), unless ``times``.
    times : str or sequence of float, optional
        Explicit times in [0, 1] (``"0,0.5,1"``); times outside are refused (extrapolation past the
        shapes is not supported by the data, and the field's grid folds far outside).
    labels : bool
        The image is a label map: label-preserving resampling, the stored type kept.
    fields : bool
        Also write the displacement fields, Jacobian maps and summary (``OUT-fields``).
    far : {"still", "rigid"}
        Far from the shape the warp is the identity, or the shapes' least-squares rigid motion.
    space : {"ras", "lps"}, optional
        The shapes' coordinates: RAS (NIfTI's) or LPS (3D Slicer models, ITK, ANTs). Default (None
        or ``"auto"``): the shapes' own tags, else RAS (:func:`rotflow.io.space.common_space`: a
        target tagged otherwise than the source is converted; a tag against ``space`` is refused).
    order : {1, 3}
        Intensity interpolation: linear or cubic (labels ignore it).
    force : bool
        Replace outputs that rotflow wrote.
    max_vertices : int, optional
        Refuse larger shapes.
    margin : float, optional
        The width (in the shapes' units) over which the field blends into the far field
        (:meth:`rotflow.warp.Warp.between`; default 0.4 times the shape's RMS radius, measured
        fold-free on the bent pairs). Points deeper inside the shape than the margin move partly
        with the far field: for a thick shape whose interior must follow it, give a larger margin
        and check the summary's folded voxels.
    progress : callable, optional
        Called with 1 after each time written.

    Returns
    -------
    dict
        ``outputs`` (the paths written, by role), ``times``, ``shape`` (the image's), ``rows``
        (per time: ``t``, ``residual_max``, ``residual_mean``, and with ``fields``
        ``min_jacobian`` and ``folded_voxels``), ``warp`` (margin, spacing, far) and ``space``.

    Raises
    ------
    InputError
        Bad options, shapes that are not 3D or do not correspond, shapes outside the image's
        field of view (naming ``--space`` when the other convention fits).
    rotflow.io.ShapeFileError
        An input that cannot be read (:class:`rotflow.io.nifti.ImageFileError` for the image).
    rotflow.io.OutputError
        An output that may not be written.
    ImportError
        Without nibabel (``io`` extra) or matplotlib (``plot`` extra).

    Examples
    --------
    >>> import os, tempfile
    >>> import nibabel as nib
    >>> import numpy as np
    >>> from rotflow import shapes
    >>> from rotflow.io import Shape, write_shape
    >>> p, f = shapes.icosphere(2)
    >>> tmp = tempfile.TemporaryDirectory()
    >>> a, b, img = (os.path.join(tmp.name, n) for n in ("a.vtk", "b.vtk", "scan.nii.gz"))
    >>> _ = write_shape(a, Shape(8 * p + 16, f))
    >>> _ = write_shape(b, Shape(8 * p + [18.0, 16.0, 16.0], f))
    >>> vol = np.zeros((32, 32, 32), np.float32)
    >>> vol[10:22, 10:22, 10:22] = 1.0
    >>> nib.save(nib.Nifti1Image(vol, np.eye(4)), img)
    >>> info = warp_image(img, a, b, os.path.join(tmp.name, "warped.nii.gz"), steps=3)
    >>> nib.load(info["outputs"]["volumes"]).shape, sorted(os.path.basename(v) for v in map(str, info["outputs"].values()))
    ((32, 32, 32, 3), ['warped-slices.png', 'warped.html', 'warped.nii.gz'])
    >>> tmp.cleanup()
    """
    from .io import atomic_paths, check_output
    from .io._optional import require
    from .io.nifti import (VolumeStream, displacement_image, read_image, save_image, world_affine)
    from .pipeline import time_grid

    from .io.space import DEFAULT_SPACE, parse_space, space_tag

    given = parse_space(space)  # None: from the shapes' tags, once they are read
    if far not in FAR_MODES:
        raise InputError(f"--far: expected still or rigid, got {far!r}")
    if int(order) not in ORDERS:
        raise InputError(f"--order: expected 1 (linear) or 3 (cubic), got {order!r}")
    if margin is not None and not (np.isfinite(margin) and margin > 0):
        raise InputError(f"--margin: expected a positive length, got {margin!r}")
    if isinstance(times, (list, tuple)) and times and all(isinstance(t, str) for t in times):
        times = ",".join(times)
    ts = time_grid(steps, times)
    outside = [float(t) for t in ts if not 0.0 <= float(t) <= 1.0]
    if outside:
        # the field is the flow between A and B: beyond them it is an extrapolation that no data
        # supports, and far beyond (t = 1e6) the exponential's grid is meaningless and folds
        raise InputError(f"--times: the warp runs from A (t = 0) to B (t = 1); {outside[0]:g} lies outside [0, 1]")
    paths = output_paths(output, fields)
    inputs = [str(image), str(source), str(target)]
    for p in paths.values():
        check_output(p, force=force, inputs=inputs, folder=p.suffix == "")
    require("nibabel", f"writing {paths['volumes']}")
    require("matplotlib", f"writing {paths['picture']}")

    stage = begin(f"reading {image}", f"read {image}")
    im = read_image(image, labels=labels)
    stage.end(f"{im.shape[0]}x{im.shape[1]}x{im.shape[2]} voxels, {im.data.dtype}")
    if fields:  # the field's own check (an affine with shear), on the image, before any work
        try:
            displacement_image(np.zeros((1, 1, 1, 3)), im.affine, space=(given or DEFAULT_SPACE).lower())
        except ValueError as exc:
            raise InputError(f"{image}: --fields: {exc}") from None
    vol = im.data
    if labels and vol.dtype.kind == "f":  # a label map stored as floats of integer values (read_image checks them)
        top = float(np.abs(vol).max()) if vol.size else 0.0
        if top >= 2.0 ** 53:
            raise InputError(f"{image}: --labels: label values up to {top:.6g} are too large to be told apart as integers")
        vol = vol.astype(np.int32 if top < 2 ** 31 else np.int64)  # resampled as integers, written back as stored
    a, b = _warp_pair(source, target, space=given, max_vertices=max_vertices)
    space = (space_tag(a) or DEFAULT_SPACE).lower()  # one space for both (io.space's rule)
    if a.points.shape[1] != 3:
        raise InputError(f"{source}: is a {a.points.shape[1]}D shape; an image is warped by 3D shapes (meshes or point sets)")
    check_in_view(im, {str(source): a.points, str(target): b.points}, space,
                  tagged=given is None and space_tag(a) is not None)

    from .warp import Warp, jacobian_determinant, resample

    stage = begin("building the warp", "built the warp")
    warp = Warp.between(a.points, b.points, faces=a.faces, far=far, margin=margin)
    stage.end(f"margin {warp.margin:.3g}, field spacing {np.round(np.asarray(warp.spacing), 3).tolist()}")
    affine_s = world_affine(im.affine, space)
    to_index = np.linalg.inv(affine_s)
    index_of = lambda pts: np.asarray(pts) @ to_index[:3, :3].T + to_index[:3, 3]  # noqa: E731
    shape = im.shape

    if labels:
        out_dtype = im.data.dtype
        slope, inter = im.header.get_slope_inter()
        slope_inter = (1.0 if slope is None else float(slope), 0.0 if inter is None else float(inter))
    else:
        out_dtype, slope_inter = np.dtype(np.float32), (1.0, 0.0)
    picture_k = _picture_times(len(ts), PICTURE_TIMES)
    from .slices import VIEWER_BUDGET, VIEWER_TIMES, figure_slices, to_bytes, write_slice_viewer

    viewer_k = _picture_times(len(ts), VIEWER_TIMES)
    step = 1
    while np.prod([-(-n // step) for n in shape]) * len(viewer_k) > VIEWER_BUDGET:
        step += 1
    window = to_bytes(vol[::step, ::step, ::step], labels=labels)[1]
    if labels:
        window = np.unique(vol)
    shown, shown_vol, viewer_vols, viewer_pts = [], [], [], []
    rows = []
    roles = list(paths)
    begin(f"writing {paths['volumes']}", f"wrote {paths['volumes']} ({len(ts)} times)", status=progress is None)
    with atomic_paths(*paths.values(), force=force, inputs=inputs, folders=[p.suffix == "" for p in paths.values()]) as tmps:
        tmp = dict(zip(roles, tmps))
        folder = paths["volumes"].suffix == ""
        streams = []
        try:
            if not folder:
                streams.append(VolumeStream(tmp["volumes"], shape, len(ts), out_dtype, im.affine, im.header, times=ts,
                                            slope_inter=slope_inter))
            if fields:
                streams.append(VolumeStream(tmp["fields"] / "jacobian.nii.gz", shape, len(ts), np.float32, im.affine,
                                            im.header, times=ts))
            width = max(3, len(str(len(ts) - 1)))
            stem = paths["volumes"].name
            for k, (t, grid) in enumerate(warp.inverse_grids(ts)):
                frame = resample(vol, affine_s, grid, order=int(order), labels=labels)
                if folder:
                    with VolumeStream(tmp["volumes"] / f"{stem}_{k:0{width}d}.nii.gz", shape, 1, out_dtype, im.affine,
                                      im.header, times=[t], slope_inter=slope_inter) as one:
                        one.write(frame)
                else:
                    streams[0].write(frame)
                res = np.asarray(warp.residual(float(t)))
                row = {"t": float(t), "residual_max": float(res.max()), "residual_mean": float(res.mean())}
                if fields:
                    d = _displacement(grid, affine_s, shape)
                    save_image(displacement_image(d, im.affine, space=space, header=im.header),
                               tmp["fields"] / f"displacement_{k:0{width}d}.nii.gz")
                    del d
                    jac = np.asarray(jacobian_determinant(grid, affine_s, shape), dtype=np.float32)
                    streams[-1].write(jac)
                    row["min_jacobian"] = float(jac.min())
                    row["folded_voxels"] = int(np.count_nonzero(jac <= 0))
                    del jac
                rows.append(row)
                st = np.asarray(warp.flow.positions(float(t)))
                if k in picture_k:
                    shown.append((index_of(st), a.faces))
                    shown_vol.append(frame)
                if k in viewer_k:
                    viewer_vols.append(to_bytes(frame[::step, ::step, ::step], labels=labels, window=window)[0])
                    viewer_pts.append((index_of(st) / step).astype(np.float32))
                del frame
                if progress is not None:
                    progress(1)
            for s in streams:
                s.close()
        except BaseException:
            for s in streams:
                s.__exit__(ValueError, None, None)
            raise
        if folder:
            (tmp["volumes"] / "times.csv").write_text("frame,file,t\n" + "".join(
                f"{k},{stem}_{k:0{width}d}.nii.gz,{float(t)!r}\n" for k, t in enumerate(ts)))
        title = f"{Path(str(image)).name} warped along the flow {Path(str(source)).name} -> {Path(str(target)).name}"
        begin(f"drawing {paths['picture']}", f"drew {paths['picture']}")
        from .drawing import save_figure

        fig = figure_slices(shown_vol, [ts[k] for k in picture_k], shown, labels=labels, title=title)
        save_figure(fig, tmp["picture"])
        shown_vol.clear()
        begin(f"writing {paths['viewer']}", f"wrote {paths['viewer']}")
        note = ("Slices of the warped image in voxel indices (first in-plane axis to the right, second up); red: where "
                "the shape at that time (the rotational flow) cuts the slice.")
        write_slice_viewer(tmp["viewer"], viewer_vols, [ts[k] for k in viewer_k], viewer_pts, a.faces, labels=labels,
                           step=step, title=title, note=note)
        if fields:
            _summary(tmp["fields"], rows, image=image, source=source, target=target, space=space, far=far,
                     order=order, labels=labels, warp=warp, width=width)
    return {"outputs": paths, "times": ts, "shape": shape, "rows": rows, "space": space,
            "warp": {"margin": float(warp.margin), "spacing": np.asarray(warp.spacing, dtype=float).tolist(), "far": far}}


def _summary(folder: Path, rows, *, image, source, target, space, far, order, labels, warp, width) -> None:
    doc = {
        "image": str(image), "source": str(source), "target": str(target), "space": space, "far": far,
        "order": int(order), "labels": bool(labels),
        "warp": {"margin": float(warp.margin), "spacing": np.asarray(warp.spacing, dtype=float).tolist()},
        "fields": {
            "files": [f"displacement_{k:0{width}d}.nii.gz" for k in range(len(rows))],
            "convention": "ITK displacement field of the image at t: d(x) = phi_t^-1(x) - x in LPS millimetres on the "
                          "image's grid; 5D (X, Y, Z, 1, 3) float32, intent vector (antsApplyTransforms -t, SimpleITK "
                          "DisplacementFieldTransform, 3D Slicer grid transform)",
            "jacobian": "jacobian.nii.gz: det of the Jacobian of x -> x + d(x) (the backward map) per time; "
                        "folded voxels: det <= 0",
        },
        "residual": "|phi_t(A_i) - S[t]_i| at the shape's vertices, S[t] the rotational flow (shape units)",
        "times": rows,
    }
    from .io.provenance import info

    doc["rotflow"] = info()  # the version and command line that wrote the folder
    (folder / "summary.json").write_text(json.dumps(doc, indent=1))
    with open(folder / "summary.csv", "w", newline="", encoding="utf-8") as f:
        w = csv.writer(f)
        keys = ["t", "min_jacobian", "folded_voxels", "residual_max", "residual_mean"]
        w.writerow(keys)
        for r in rows:
            w.writerow([repr(r[k]) if isinstance(r[k], float) else r[k] for k in keys])
