"""``rotflow warp``: an image carried along the flow between two corresponding shapes, one time at a time in bounded
memory (docs/images.md lists each file); outputs are checked before any work, the memory need from the header."""

from __future__ import annotations

import csv
import json
from contextlib import ExitStack
from pathlib import Path

import numpy as np

from .pair import print_json, time_grid
from ..notes import plural
from .stages import begin
from ..errors import InputError

__all__ = ["warp_image", "output_paths", "carried_paths", "check_in_view", "memory_need", "FAR_MODES", "ORDERS",
           "PICTURE_TIMES", "MARGIN_MAX_RMS", "RESIDUAL_NOTE"]

FAR_MODES = ("still", "rigid")
ORDERS = (1, 3)
#: The most times drawn in ``OUT-slices.png``.
PICTURE_TIMES = 6
#: Below this share of a shape's vertices inside the image's field of view, the run is refused.
IN_VIEW = 0.5
_SLAB = 1 << 21  # voxels per block when computing a displacement field (bounded memory)
#: The widest ``margin`` accepted, in RMS radii of A (default 0.4): wider, the field grid cannot follow the shape.
MARGIN_MAX_RMS = 10.0
#: A note is printed when the largest vertex residual exceeds this share of the largest motion (good maps: about 10%).
RESIDUAL_NOTE = 0.25
#: Bytes of working memory per node of the field grid (the peak of building it, 422 measured by tracemalloc on 48^3).
FIELD_BYTES_PER_NODE = 430
_MAX_NODES = 128 ** 3  # Warp.between's default


def output_paths(output, fields: bool = False) -> dict:
    """The files ``rotflow warp -o OUT`` writes, by role."""
    from ..io.nifti import image_suffix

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


def _carried_name(path) -> tuple[str, str]:
    """A carried file's stem and format suffix (``"hippo"``, ``".vtk"``; ``".vtk.series"`` whole)."""
    from ..io import format_of

    fmt = format_of(path)
    name = Path(str(path)).name
    return (name[: len(name) - len(fmt)] if fmt and name.lower().endswith(fmt) else Path(name).stem), fmt


def carried_paths(output, carry, times: int) -> list:
    """Where ``rotflow warp -o OUT --carry F`` writes each carried file (see the module)."""
    base = output_paths(output)["viewer"]  # OUT.html: its stem is OUT's
    stem = base.name[: -len(".html")]
    out, seen = [], {}
    for f in carry:
        own, fmt = _carried_name(f)
        path = base.with_name(f"{stem}-{own}{fmt}" if times == 1 else f"{stem}-{own}")
        if str(path) in seen:
            raise InputError(f"--carry {f}: would be written to {path}, as --carry {seen[str(path)]} is; rename one")
        seen[str(path)] = str(f)
        out.append(path)
    return out


def memory_need(shape, dtype, *, labels: bool = False, fields: bool = False, order: int = 1, times: int = 1,
                max_nodes: int = _MAX_NODES) -> tuple[int, str]:
    """The peak working memory of ``rotflow warp`` on an image, bounded from its header before any work."""
    count = int(np.prod([int(s) for s in shape], dtype=object))
    stored = np.dtype(dtype).itemsize
    if labels:
        kept = 8 if np.dtype(dtype).kind == "f" else stored  # float labels are resampled as integers
        frame = stored
    else:
        kept, frame = 4, 4
    reading = stored + kept
    work = kept + frame * (2 + min(PICTURE_TIMES, max(1, int(times))))  # the frame, its written copy, the pictures
    if int(order) == 3 and not labels:
        work += 16
    if fields:
        work += 12 * 2 + 12  # a displacement field, its LPS float32 copy, the other field being computed
    per_voxel = max(reading, work)
    grid = FIELD_BYTES_PER_NODE * int(max_nodes)
    total = per_voxel * count + grid
    from ..io.limits import human_bytes

    return total, (f"{per_voxel} bytes per voxel: the image, a time's volume, the pictures' volumes"
                   + (", the displacement fields and Jacobian" if fields else "")
                   + f"; and up to {human_bytes(grid)} for the field grid")


def _share_inside(points, affine, shape) -> float:
    inv = np.linalg.inv(affine)
    idx = points @ inv[:3, :3].T + inv[:3, 3]
    inside = np.all((idx >= -0.5) & (idx <= np.asarray(shape) - 0.5), axis=1)
    return float(inside.mean())


def check_in_view(image, shapes: dict, space: str, tagged: bool = False) -> None:
    """InputError unless most vertices of each shape lie inside the image's field of view."""
    from ..io.nifti import world_affine

    other = "lps" if space == "ras" else "ras"
    a_here, a_other = world_affine(image.affine, space), world_affine(image.affine, other)
    for name, pts in shapes.items():
        here = _share_inside(pts, a_here, image.shape)
        if here >= IN_VIEW:
            continue
        there = _share_inside(pts, a_other, image.shape)
        msg = (f"{name}: {100 * here:.0f}% of its vertices lie inside the field of view of {image.path} (the shapes "
               f"read as {space.upper()} coordinates)")
        if there >= IN_VIEW:
            fix = (f"the shapes' files are tagged SPACE={space.upper()}; if they hold {other.upper()} coordinates, their "
                   f"tag is wrong: correct it, or remove it and pass --space {other}") if tagged else (
                f"pass --space {other} if the shapes are in {other.upper()} "
                f"({'3D Slicer models, ITK, ANTs' if other == 'lps' else 'NIfTI, FreeSurfer, nibabel'})")
            raise InputError(f"{msg}; read as {other.upper()}, {100 * there:.0f}% do: {fix}")
        raise InputError(f"{msg}, nor as {other.upper()} ({100 * there:.0f}%); the shapes must be in the image's world "
                         "coordinates (millimetres, as its affine places its voxels)")


def _displacement(field, affine, shape):
    """``phi(x) - x`` at the voxel centres, (X, Y, Z, 3) float32, computed in slabs of x-planes."""
    from ..warp import apply_grid, voxel_world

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
    """The shapes the warp is built from, in one coordinate space: meshes or point sets as read, or two medial models'
    implied boundaries (with the source's triangles for both)."""
    from .pair import is_medial, load_pair, medial_pair

    if not is_medial(source, target):
        return load_pair(source, target, max_vertices=max_vertices, space=space)
    from ..io import Shape
    from ..medial.boundary import boundary_mesh, boundary_points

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
               max_vertices: int | None = None, margin: float | None = None, carry=(), progress=None) -> dict:
    """``rotflow warp``: the image carried along the flow from shape ``source`` to ``target``."""
    from ..io import atomic_paths, check_output, read_shape, write_raw
    from .._optional import require
    from ..io.nifti import VolumeStream, displacement_image, read_image, save_image, world_affine
    from ..io.space import DEFAULT_SPACE, converted, parse_space, space_tag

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
    if outside:  # beyond A and B the field is an extrapolation no data supports (and folds far out)
        raise InputError(f"--times: the warp runs from A (t = 0) to B (t = 1); {outside[0]:g} lies outside [0, 1]")
    paths = output_paths(output, fields)
    carry = [str(c) for c in (carry or ())]
    inputs = [str(image), str(source), str(target)] + carry
    carried = carried_paths(output, carry, len(ts))
    taken = {str(p): role for role, p in paths.items()}
    for c, p in zip(carry, carried):
        if str(p) in taken:
            raise InputError(f"--carry {c}: would be written to {p}, which is the {taken[str(p)]} output; rename it")
    companion = {"picture", "viewer"}  # written beside OUT without being asked for: replaced only if rotflow's
    for role, p in paths.items():
        check_output(p, force=force, inputs=inputs, folder=p.suffix == "", companion=role in companion)
    for p in carried:
        check_output(p, force=force, inputs=inputs, folder=len(ts) > 1)
    require("nibabel", f"writing {paths['volumes']}")
    require("matplotlib", f"writing {paths['picture']}")

    stage = begin(f"reading {image}", f"read {image}")
    im = read_image(image, labels=labels, need=lambda shape, dtype: memory_need(
        shape, dtype, labels=labels, fields=fields, order=int(order), times=len(ts)))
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
    from ..stats.distance import size
    from ..warp.field import MARGIN_RMS

    rms = size(a.points)  # the RMS radius
    if margin is not None and float(margin) > MARGIN_MAX_RMS * rms:
        raise InputError(f"--margin {float(margin):g}: at most {MARGIN_MAX_RMS:g} times the RMS radius of {source} "
                         f"({MARGIN_MAX_RMS * rms:.4g}); wider, the field grid cannot follow the shape (the default is "
                         f"{MARGIN_RMS:g} times the RMS radius)")
    shapes_carried = []
    for c in carry:
        sh = read_shape(c)
        if sh.points.shape[1] != 3:
            raise InputError(f"--carry {c}: is a {sh.points.shape[1]}D shape; the map carries 3D meshes or point sets")
        own_space = space_tag(sh)  # io.space's rule: a tagged file is moved in the run's space, written in its own
        if own_space is not None and given is not None and own_space != given:
            raise InputError(f"--carry {c}: is tagged SPACE={own_space} (its file's coordinate tag) but --space "
                             f"{given.lower()} was given")
        shapes_carried.append((sh, *_carried_name(c)))

    from ..warp import Warp, displacement_jacobian, resample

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
    from ..plot.slices import VIEWER_BUDGET, VIEWER_TIMES, figure_slices, to_bytes, write_slice_viewer

    viewer_k = _picture_times(len(ts), VIEWER_TIMES)
    step = 1
    while np.prod([-(-n // step) for n in shape]) * len(viewer_k) > VIEWER_BUDGET:
        step += 1
    window = np.unique(vol) if labels else to_bytes(vol[::step, ::step, ::step], labels=False)[1]
    shown, shown_vol, viewer_vols, viewer_pts = [], [], [], []
    rows = []
    roles = list(paths)
    every = list(paths.values()) + carried
    kinds = [p.suffix == "" for p in paths.values()] + [len(ts) > 1] * len(carried)
    begin(f"writing {paths['volumes']}", f"wrote {paths['volumes']} ({len(ts)} times)", status=progress is None)
    with atomic_paths(*every, force=force, inputs=inputs, folders=kinds,
                      companions=[r in companion for r in roles] + [False] * len(carried)) as tmps:
        tmp = dict(zip(roles, tmps))
        tmp_carried = list(tmps[len(roles):])
        folder = paths["volumes"].suffix == ""
        width = max(3, len(str(len(ts) - 1)))
        stem = paths["volumes"].name
        with ExitStack() as streams:  # a failed run closes the streams without their count check
            if not folder:
                volumes = streams.enter_context(VolumeStream(tmp["volumes"], shape, len(ts), out_dtype, im.affine,
                                                             im.header, times=ts, slope_inter=slope_inter))
            if fields:
                jacobians = streams.enter_context(VolumeStream(tmp["fields"] / "jacobian.nii.gz", shape, len(ts),
                                                               np.float32, im.affine, im.header, times=ts))
            for k, (t, grid) in enumerate(warp.inverse_grids(ts)):
                frame = resample(vol, affine_s, grid, order=int(order), labels=labels)
                if folder:
                    with VolumeStream(tmp["volumes"] / f"{stem}_{k:0{width}d}.nii.gz", shape, 1, out_dtype, im.affine,
                                      im.header, times=[t], slope_inter=slope_inter) as one:
                        one.write(frame)
                else:
                    volumes.write(frame)
                res = np.asarray(warp.residual(float(t)))  # computes phi_t (kept: warp.grid(t))
                row = {"t": float(t), "residual_max": float(res.max()), "residual_mean": float(res.mean())}
                for (sh, own, fmt), dest in zip(shapes_carried, tmp_carried):
                    held = converted(sh, space.upper()) if space_tag(sh) else sh
                    moved = held.with_points(warp.map_points(held.points, float(t)))
                    moved = converted(moved, space_tag(sh)) if space_tag(sh) else moved
                    write_raw(dest / f"{own}_{k:0{width}d}{fmt}" if len(ts) > 1 else dest, moved)
                if fields:
                    for name, of, intent in (("displacement", grid, "rotflow phi^-1-x"),
                                             ("points_displacement", warp.grid(float(t)), "rotflow phi-x")):
                        d = _displacement(of, affine_s, shape)
                        save_image(displacement_image(d, im.affine, space=space, header=im.header, name=intent),
                                   tmp["fields"] / f"{name}_{k:0{width}d}.nii.gz")
                        if name == "displacement":
                            jac = np.asarray(displacement_jacobian(d, affine_s), dtype=np.float32)
                        del d
                    jacobians.write(jac)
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
        series = [(dest, own, fmt) for (_, own, fmt), dest in zip(shapes_carried, tmp_carried) if len(ts) > 1]
        for dest, own, fmt in series + ([(tmp["volumes"], stem, ".nii.gz")] if folder else []):
            (dest / "times.csv").write_text("frame,file,t\n" + "".join(
                f"{k},{own}_{k:0{width}d}{fmt},{float(t)!r}\n" for k, t in enumerate(ts)))
        title = f"{Path(str(image)).name} warped along the flow {Path(str(source)).name} -> {Path(str(target)).name}"
        begin(f"drawing {paths['picture']}", f"drew {paths['picture']}")
        from ..plot.drawing import save_figure

        fig = figure_slices(shown_vol, [ts[k] for k in picture_k], shown, labels=labels, title=title, affine=im.affine)
        save_figure(fig, tmp["picture"])
        shown_vol.clear()
        begin(f"writing {paths['viewer']}", f"wrote {paths['viewer']}")
        note = ("Slices of the warped image in voxel indices (first in-plane axis to the right, second up); red: where "
                "the shape at that time (the rotational flow) cuts the slice.")
        write_slice_viewer(tmp["viewer"], viewer_vols, [ts[k] for k in viewer_k], viewer_pts, a.faces, labels=labels,
                           step=step, title=title, note=note, affine=im.affine, window=None if labels else window)
        if fields:
            _summary(tmp["fields"], rows, image=image, source=source, target=target, space=space, far=far,
                     order=order, labels=labels, warp=warp, width=width)
    motion = float(np.linalg.norm(b.points - a.points, axis=1).max())
    worst = max(r["residual_max"] for r in rows)
    if motion > 0 and worst > RESIDUAL_NOTE * motion:
        from ..notes import note

        note(f"{paths['volumes']}: the map misses the shapes' vertices by up to {worst:.3g} (shape units), more than "
             f"{100 * RESIDUAL_NOTE:g}% of their largest motion ({motion:.3g}); check --margin (now {warp.margin:.3g})")
    return {"outputs": paths, "carried": carried, "times": ts, "shape": shape, "rows": rows, "space": space, "motion": motion,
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
            "points": [f"points_displacement_{k:0{width}d}.nii.gz" for k in range(len(rows))],
            "points_convention": "ITK displacement field of points at t: u(x) = phi_t(x) - x in LPS millimetres on the "
                                 "image's grid (antsApplyTransformsToPoints -t moves points of the input image to t; "
                                 "ANTs' InverseWarp of the pair whose Warp is the displacement above)",
            "jacobian": "jacobian.nii.gz: det of the Jacobian of x -> x + d(x) (the backward map) per time, computed "
                        "from d as ANTs' CreateJacobianDeterminantImage does (fourth-order central differences), "
                        "except on the two outermost voxel layers (second-order there, exact for affine fields, where "
                        "ITK clamps its indices); folded voxels: det <= 0",
        },
        "residual": "|phi_t(A_i) - S[t]_i| at the shape's vertices, S[t] the rotational flow (shape units)",
        "times": rows,
    }
    from ..io.provenance import info

    doc["rotflow"] = info()  # the version and command line that wrote the folder
    (folder / "summary.json").write_text(json.dumps(doc, indent=1))
    with open(folder / "summary.csv", "w", newline="", encoding="utf-8") as f:
        w = csv.writer(f)
        keys = ["t", "min_jacobian", "folded_voxels", "residual_max", "residual_mean"]
        w.writerow(keys)
        for r in rows:
            w.writerow([repr(r[k]) if isinstance(r[k], float) else r[k] for k in keys])


def cmd_warp(args) -> int:
    """``rotflow warp``: write the volumes, slices and viewer; print the residuals per time."""
    times = ",".join(args.times) if args.times else None
    count = len(time_grid(args.steps, times))
    bar = args.display.counter(count, "times", unit="time")
    info = warp_image(args.image, args.source, args.target, args.output, steps=args.steps, times=times,
                      labels=args.labels, fields=args.fields, far=args.far, space=args.space, order=args.order,
                      force=args.force, max_vertices=args.max_vertices, margin=args.margin,
                      carry=args.carry or (), progress=bar)
    if args.json:
        print_json(info)
    elif not args.quiet:
        out = info["outputs"]
        x, y, z = info["shape"]
        what = "label map" if args.labels else "image"
        print(f"wrote {out['volumes']} ({x}x{y}x{z} {what} at {plural(len(info['times']), 'time')}), {out['picture']} (slices) and "
              f"{out['viewer']} (slice viewer)" + (f"; fields, Jacobians and summary in {out['fields']}/" if args.fields else ""))
        for src, dest in zip(args.carry or (), info["carried"]):
            print(f"carried {src} by the map: {dest}" + ("/ (one file per time, times.csv)" if len(info["times"]) > 1 else ""))
        cols = ["t", "residual_max", "residual_mean"] + (["min_jacobian", "folded_voxels"] if args.fields else [])
        print(" ".join(f"{c:>13s}" for c in cols))
        for r in info["rows"]:
            print(" ".join(f"{r[c]:13d}" if isinstance(r[c], int) else f"{r[c]:13.6g}" for c in cols))
        print("residual: |phi_t(A_i) - S[t]_i| at the vertices (shape units)"
              + ("; min_jacobian, folded_voxels (det <= 0) of the backward map written as the field" if args.fields else "")
              + f"; the vertices move by up to {info['motion']:.6g}")
    return 0
