"""What the cohort commands do with many corresponding shapes: load, mean, distances, modes, write."""

from __future__ import annotations

import csv
import re
from pathlib import Path
from typing import NamedTuple

import numpy as np

from .pair import print_json
from .progress import say
from .stages import begin
from ..notes import plural
from ..errors import InputError
from ..stats.procrustes import ALIGN_MODES  # the alignments of the cohort commands (``--align``)

__all__ = ["Cohort", "load_cohort", "member_names", "member_groups", "parse_weights", "mean", "distances", "modes",
           "distance_row", "classical_mds", "triangle_failures", "shown_modes", "ALIGN_MODES", "MODE_SDS", "SHOWN_SHARE"]

#: The standard deviations at which ``rotflow modes`` writes each mode's shapes.
MODE_SDS = (-3, -2, -1, 1, 2, 3)
#: ``rotflow modes`` prints and draws the modes up to the first whose cumulative share of the variance
#: reaches this (at least the modes written); every mode is in modes.csv.
SHOWN_SHARE = 0.95
#: Groups taken from the members' folders are used when there are 2 to this many (and fewer than members).
FOLDER_GROUPS = 20
#: The animation of mode 1: from the mean to -2 SD, to +2 SD and back (steps of 0.25 SD).
_ANIMATION_SDS = np.concatenate([np.linspace(0, -2, 9), np.linspace(-2, 2, 17)[1:], np.linspace(2, 0, 9)[1:]])
#: The viewer page's samples along mode 1 (the slider runs over standard deviations).
_VIEWER_SDS = np.linspace(-3.0, 3.0, 25)


class Cohort(NamedTuple):
    """Corresponding members read from files (:func:`load_cohort`)."""

    paths: list  #: the files as the user named them
    names: list  #: unique member names for tables (:func:`member_names`)
    kind: str  #: "mesh", "curve", "points" or "medial"
    shapes: list | None  #: the members as read (rotflow.io.Shape), unless medial
    models: list | None  #: the medial models, in the first member's crest order
    inputs: list  #: every input file (a legacy s-rep header's spoke files too): never an output


def member_names(paths) -> list[str]:
    """Unique names of members for tables: file names, with folders prefixed where two share one."""
    parts = [Path(p).parts or (str(p),) for p in paths]
    depth = [1] * len(parts)
    while True:
        names = [Path(*p[-d:]).as_posix() for p, d in zip(parts, depth)]  # ("/", "a") is "/a", not "//a"
        groups = {}
        for i, name in enumerate(names):
            groups.setdefault(name, []).append(i)
        grew = False
        for same in groups.values():
            if len(same) > 1 and len({parts[i] for i in same}) > 1:  # the same path twice: "#2", not its folders
                for i in same:
                    if depth[i] < len(parts[i]):
                        depth[i] += 1
                        grew = True
        if not grew:
            break
    seen: dict = {}
    out = []
    for name in names:
        seen[name] = seen.get(name, 0) + 1
        out.append(name if seen[name] == 1 else f"{name}#{seen[name]}")
    return out


def member_groups(paths, groups_file=None, names=None) -> list[str] | None:
    """Each member's group for the cohort pictures: from a CSV file, or else from the members' folders."""
    paths = [Path(p) for p in paths]
    names = list(names) if names is not None else member_names(paths)
    if groups_file is None:
        folders = [(p.parent.parent if p.name.lower() == "header.xml" else p.parent).resolve() for p in paths]
        unique = list(dict.fromkeys(folders))
        if not 2 <= len(unique) <= min(FOLDER_GROUPS, len(paths) - 1):
            return None
        label = dict(zip(unique, member_names(unique)))
        return [label[f] for f in folders]
    gf = Path(groups_file)
    try:
        with open(gf, newline="", encoding="utf-8-sig") as f:
            rows = [r for r in csv.reader(f) if r and any(c.strip() for c in r)]
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"{gf}: cannot read the groups: {exc}") from exc
    if rows and [c.strip().lower() for c in rows[0][:2]] in (["file", "group"], ["member", "group"]):
        rows = rows[1:]
    by_path, by_name = {}, {}
    for line, r in enumerate(rows, start=1):
        if len(r) < 2 or not r[1].strip():
            raise InputError(f"{gf}: row {line}: expected a file and its group, got {','.join(r)!r}")
        file, group = r[0].strip(), r[1].strip()
        for cand in ({gf.parent / file, Path(file)} if not Path(file).is_absolute() else {Path(file)}):
            by_path[cand.resolve()] = group
        by_name.setdefault(file, []).append(group)
    base = {}
    for p in paths:
        base.setdefault(p.name, []).append(p)
    out, missing = [], []
    for p, name in zip(paths, names):
        group = by_path.get(p.resolve())
        if group is None and len(by_name.get(name, [])) == 1:
            group = by_name[name][0]
        if group is None and len(base[p.name]) == 1 and len(by_name.get(p.name, [])) == 1:
            group = by_name[p.name][0]
        if group is None:
            missing.append(str(p))
        out.append(group)
    if missing:
        more = f" and {len(missing) - 3} more" if len(missing) > 3 else ""
        raise InputError(f"{gf}: names no group for {', '.join(missing[:3])}{more} (a row 'file,group' per member)")
    return out


def parse_weights(text, k: int) -> np.ndarray:
    """``--weights W,W,...``: one non-negative number per member, not all zero."""
    try:
        w = np.array([float(v) for v in str(text).split(",") if v.strip()], dtype=np.float64)
    except ValueError as exc:
        raise InputError(f"--weights: expected comma-separated numbers, got {text!r}") from exc
    if len(w) != k:
        raise InputError(f"--weights: got {len(w)} weights for {k} members; give one per file")
    if not np.isfinite(w).all() or (w < 0).any() or w.sum() <= 0:
        raise InputError(f"--weights: expected finite non-negative weights, not all zero, got {text!r}")
    return w


def load_cohort(paths, *, open_curves: bool = False, max_vertices: int | None = None, at_least: int = 1) -> Cohort:
    """Read the members, check that they correspond (naming the file that does not) and bring them into one space."""
    from ..io.medial import is_medial_path, medial_files, medial_format, read_medial
    from ..io.space import common_space
    from .pair import _read, check_pair

    paths = list(paths)
    if len(paths) < at_least:
        raise InputError(f"needs at least {at_least} member files, got {len(paths)}")
    for p in paths:
        if str(p) == "":
            raise InputError("an input file name is empty")
    medial = [is_medial_path(p) for p in paths]
    names = member_names(paths)
    if any(medial):
        if not all(medial):
            for p, m in zip(paths, medial):
                if not m:  # a damaged s-rep is not recognised as one: what is wrong with it comes first
                    _read(p, closed=False if open_curves else None, max_vertices=max_vertices)
            odd = medial.index(not medial[0])
            what = lambda m: "a medial model" if m else "a shape (mesh, curve or point set)"  # noqa: E731
            raise InputError(f"{paths[odd]}: is {what(medial[odd])} but {paths[0]} is {what(medial[0])}; a cohort is of one kind")
        models = []
        inputs = []
        for p in paths:
            stage = begin(f"reading {p}", f"read {p}")
            m = read_medial(p)
            stage.end(f"{m.n_atoms} atoms")
            if models:
                diff = models[0].same_structure(m)
                if diff is not None:
                    raise InputError(f"{p}: does not correspond to {paths[0]}: {diff}")
                m = m.in_crest_order_of(models[0])
            models.append(m)
            inputs += [str(f) for f in medial_files(p, medial_format(p))]
        models = common_space(zip(paths, models))[1]
        return Cohort(paths, names, "medial", None, models, inputs)
    closed = False if open_curves else None
    shapes = []
    for p in paths:
        s = _read(p, closed=closed, max_vertices=max_vertices)
        if shapes:
            check_pair(paths[0], shapes[0], p, s)
            if s.kind == "curve" and s.closed != shapes[0].closed:
                raise InputError(f"{p}: is an {'open' if not s.closed else 'closed'} curve but {paths[0]} is "
                                 f"{'open' if not shapes[0].closed else 'closed'}")
        shapes.append(s)
    shapes = common_space(zip(paths, shapes))[1]
    return Cohort(paths, names, shapes[0].kind, shapes, None, [str(p) for p in paths])


def _named(cohort: Cohort, exc: Exception) -> InputError:
    """A library error about "member j" as an InputError naming the member's file."""
    text = re.sub(r"\bmember (\d+)\b", lambda m: f"{cohort.paths[int(m.group(1))]}" if int(m.group(1)) < len(cohort.paths)
                  else m.group(0), str(exc))
    return InputError(f"the cohort of {plural(len(cohort.paths), 'member')}: {text}")


def _check_align(align: str) -> None:
    if align not in ALIGN_MODES:
        raise InputError(f"--align: expected one of {', '.join(ALIGN_MODES)}, got {align!r}")


def _cohort_mean(cohort: Cohort, align: str, weights=None):
    """The rotational-flow mean (ShapeMean or MedialMean) of the cohort."""
    import warnings

    from ..stats import UniquenessWarning, mean_medial, mean_shape

    stage = begin(f"computing the mean of {plural(len(cohort.paths), 'member')}", f"computed the mean of {plural(len(cohort.paths), 'member')}")
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", UniquenessWarning)
            if cohort.kind == "medial":
                result = mean_medial(cohort.models, weights, align=align)
            else:
                first = cohort.shapes[0]
                x = np.stack([s.points for s in cohort.shapes])
                result = mean_shape(x, faces=first.faces, closed=first.closed if first.kind == "curve" else None,
                                    align=align, weights=weights)
    except InputError:
        raise
    except ValueError as exc:
        raise _named(cohort, exc) from exc
    for w in caught:  # the mean's note, with the member's file named
        if issubclass(w.category, UniquenessWarning):
            text = re.sub(r"^member (\d+) ", lambda m: f"member {m[1]} ({cohort.names[int(m[1])]}) ", str(w.message))
            warnings.warn(UniquenessWarning(text), stacklevel=2)
        else:
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    stage.end(f"{result.iterations} alignment iterations")
    return result


def _medial_out_format(path) -> str | None:
    name = Path(path).name.lower()
    return next((fmt for fmt in (".srep.json", ".m3d", ".xml", ".vtk") if name.endswith(fmt)), None)


def _member_format(cohort: Cohort) -> str:
    """The members' own file format (the first member's), for the files ``rotflow modes`` writes."""
    from ..io import format_of
    from ..io.medial import medial_format

    return medial_format(cohort.paths[0]) if cohort.kind == "medial" else format_of(cohort.paths[0]) or ".vtp"


def _write_member(path: Path, cohort: Cohort, result, *, force=False, inputs=(), atomic: bool = True) -> None:
    """Write one result (points, or a MedialModel) like the members: a mesh keeps the first member's faces and metadata."""
    from ..io import write_shape

    if cohort.kind == "medial":
        from ..io.medial import save_medial, write_medial

        fmt = _medial_out_format(path)
        if atomic:
            save_medial(path, result, fmt, force=force, inputs=inputs)
        else:
            write_medial(path, result, fmt)
        return
    write_shape(path, cohort.shapes[0].with_points(result), force=force, inputs=inputs)


def _check_mean_output(cohort: Cohort, out: Path) -> None:
    from ..io import format_of, suffixes

    if str(out) == "-":
        raise InputError("-o -: rotflow writes the mean to a file; give its name")
    if cohort.kind == "medial":
        if _medial_out_format(out) is None:
            raise InputError(f"{out}: the mean of medial models is written as a medial-model file (.srep.json, .m3d, "
                             f"s-rep header .xml or shanapy .vtk)")
        return
    fmt = format_of(out)
    if not fmt:
        raise InputError(f"{out}: the mean is one file; give it a suffix (e.g. {Path(cohort.paths[0]).suffix or '.vtp'})")
    if fmt not in suffixes("shape"):
        raise InputError(f"{out}: unknown format '{fmt}' (known: {', '.join(suffixes('shape'))})")
    if cohort.kind == "mesh" and fmt in (".csv", ".txt", ".xy", ".xyz", ".npy"):
        raise InputError(f"{out}: a {fmt} file holds points only; the mean of meshes keeps their faces (use a mesh format)")


def mean(paths, output, *, align: str = "rigid", weights=None, force: bool = False, open_curves: bool = False,
         max_vertices: int | None = None) -> dict:
    """``rotflow mean``: the rotational-flow mean of the members, written in their format."""
    from ..io import check_output

    _check_align(align)
    out = Path(output)
    check_output(out, force=force, inputs=[str(p) for p in paths], folder=False)  # before any work
    cohort = load_cohort(paths, open_curves=open_curves, max_vertices=max_vertices)
    _check_mean_output(cohort, out)
    w = parse_weights(weights, len(cohort.paths)) if isinstance(weights, str) else weights
    if w is not None and len(np.atleast_1d(w)) != len(cohort.paths):
        raise InputError(f"--weights: got {len(np.atleast_1d(w))} weights for {len(cohort.paths)} members; give one per file")
    _require_writer(out, cohort)
    result = _cohort_mean(cohort, align, w)
    begin(f"writing {out}", f"wrote {out}")
    shape = result.model if cohort.kind == "medial" else result.points
    _write_member(out, cohort, shape, force=force, inputs=cohort.inputs)
    n = shape.n_atoms if cohort.kind == "medial" else len(shape)
    return {"output": str(out), "members": len(cohort.paths), "kind": cohort.kind, "vertices": n, "align": align,
            "iterations": int(result.iterations)}


def _require_writer(out: Path, cohort: Cohort) -> None:
    from ..io import format_of
    from .outputs import require_for_output

    if cohort.kind == "medial":
        require_for_output(out, "", ".vtp" if _medial_out_format(out) in (".xml", ".vtk") else None)
    else:
        require_for_output(out, "", format_of(out))


def _aligned_onto(a, b, align: str, medial: bool):
    """``b`` moved onto ``a`` by the prealignment (as flow_between moves TARGET onto SOURCE)."""
    if align == "none":
        return b
    from ..fit import fit_similarity

    kw = dict(scale=align == "similarity", rotation=align in ("rigid", "similarity"))
    if medial:
        from ..stats.medial import model_points

        sim = fit_similarity(model_points(b), model_points(a), **kw)
        return b.transformed(sim.rotation, sim.translation, float(sim.scale))
    return fit_similarity(b, a, **kw).apply(b)


def distance_row(members, i: int, *, kind: str, faces=None, closed=None, align: str = "rigid", rho: float,
                 progress=None) -> np.ndarray:
    """The flow distances from member ``i`` to each later member (one row of the upper triangle)."""
    from ..interpolate import frames_for, shape_edges
    from ..stats import flow_distance, medial_distance

    k = len(members)
    out = np.empty(k - i - 1)
    a = members[i]
    edges = None if kind == "medial" else shape_edges(a, faces=faces, closed=closed)
    for col, j in enumerate(range(i + 1, k)):
        b = _aligned_onto(a, members[j], align, kind == "medial")
        if kind == "medial":
            out[col] = medial_distance(a, b, rho=rho)
        else:
            e0, e1 = frames_for(a, b, faces=faces, closed=closed, edges=edges)
            out[col] = flow_distance(a, e0, b, e1, rho=rho)
        if progress is not None:
            progress(1)
    return out


def classical_mds(distance, dims: int = 2) -> tuple[np.ndarray, np.ndarray]:
    """Classical (Torgerson) MDS: the top eigenvectors of ``-J D^2 J / 2`` scaled by their eigenvalues' roots (negative as 0)."""
    d = np.asarray(distance, dtype=np.float64)
    k = len(d)
    j = np.eye(k) - 1.0 / k
    b = -0.5 * j @ (d * d) @ j
    values, vectors = np.linalg.eigh(0.5 * (b + b.T))
    order = np.argsort(values)[::-1]
    values, vectors = values[order], vectors[:, order]
    m = min(dims, k)
    coords = np.zeros((k, dims))
    coords[:, :m] = vectors[:, :m] * np.sqrt(np.clip(values[:m], 0.0, None))
    return coords, values


def _cohort_size(cohort: Cohort) -> float:
    from ..stats.distance import size
    from ..stats.medial import model_points

    members = [model_points(m) for m in cohort.models] if cohort.kind == "medial" else [s.points for s in cohort.shapes]
    return size(np.stack(members))


def _matrix(cohort: Cohort, align: str, rho: float, *, workers=None, scheduler=None, progress=None) -> np.ndarray:
    k = len(cohort.paths)
    if cohort.kind == "medial":
        members, kw = cohort.models, dict(kind="medial")
    else:
        first = cohort.shapes[0]
        members = np.stack([s.points for s in cohort.shapes])
        kw = dict(kind=cohort.kind, faces=first.faces, closed=first.closed if first.kind == "curve" else None)
    rows = [None] * (k - 1)
    pairs = k * (k - 1) // 2
    if workers is None and not scheduler:
        begin(f"computing {pairs} flow distances", f"computed {pairs} flow distances", status=progress is None)
        for i in range(k - 1):
            rows[i] = distance_row(members, i, align=align, rho=rho, progress=progress, **kw)
    else:
        from .batch import dask_client

        with dask_client(workers or 2, scheduler, "rotflow distances --workers/--scheduler") as (client, distributed):
            begin(f"computing {pairs} flow distances on dask", f"computed {pairs} flow distances on dask",
                  status=progress is None)
            shared = client.scatter([members])[0]  # sent once; each row's task refers to it
            futures = [client.submit(distance_row, shared, i, align=align, rho=rho, pure=False, key=f"rotflow-distances-{i}", **kw)
                       for i in range(k - 1)]
            index = {f.key: i for i, f in enumerate(futures)}
            for fut in distributed.as_completed(futures):
                i = index[fut.key]
                rows[i] = fut.result()
                if progress is not None:
                    progress(len(rows[i]))
    d = np.zeros((k, k))
    d[np.triu_indices(k, 1)] = np.concatenate(rows)  # row i holds the pairs (i, j > i) in order
    return d + d.T


def triangle_failures(distance) -> tuple[int, int, float]:
    """How often the triangle inequality fails in a distance matrix."""
    d = np.asarray(distance, dtype=np.float64)
    k = len(d)
    if k < 3:
        return 0, 0, 0.0
    upper = np.triu(np.ones((k, k), dtype=bool), 1)  # i < m
    fails, worst = 0, 0.0
    for j in range(k):  # one middle member at a time: k^2 memory, not k^3
        via = d[:, j][:, None] + d[j, :][None, :]  # d(i, j) + d(j, m)
        keep = upper.copy()
        keep[j, :] = keep[:, j] = False
        with np.errstate(divide="ignore", invalid="ignore"):
            excess = np.where(keep & (via > 0), d / np.where(via > 0, via, 1.0) - 1.0, 0.0)
        bad = excess > 1e-12
        fails += int(bad.sum())
        if bad.any():
            worst = max(worst, float(excess[bad].max()))
    return fails, k * (k - 1) * (k - 2) // 2, worst


def _check_workers(workers, scheduler) -> None:
    """``--workers N`` (1 to 256) or ``--scheduler ADDR``, not both."""
    if workers is not None and scheduler:
        raise InputError("--workers and --scheduler: give one (a local cluster of N workers, or a running scheduler)")
    if workers is not None and not 1 <= int(workers) <= 256:
        raise InputError(f"--workers: expected 1 to 256, got {workers}")


def _cohort_matrix(paths, align, open_curves, max_vertices, workers, scheduler, progress):
    """The members (at least two), their size ``rho`` and their flow-distance matrix, as ``rotflow distances`` and
    ``rotflow test`` use them; a library error about "member j" named by its file."""
    cohort = load_cohort(paths, open_curves=open_curves, max_vertices=max_vertices, at_least=2)
    rho = _cohort_size(cohort)
    try:
        return cohort, rho, _matrix(cohort, align, rho, workers=workers, scheduler=scheduler, progress=progress)
    except InputError:
        raise
    except ValueError as exc:
        raise _named(cohort, exc) from exc


def distances(paths, output, *, align: str = "rigid", workers: int | None = None, scheduler=None, force: bool = False,
              open_curves: bool = False, max_vertices: int | None = None, progress=None, groups=None) -> dict:
    """``rotflow distances``: the matrix of flow distances of the members, a heatmap and an embedding."""
    from ..io import atomic_paths, check_output
    from .outputs import require_for_output

    _check_align(align)
    _check_workers(workers, scheduler)
    out = Path(output)
    if out.suffix.lower() != ".csv":
        raise InputError(f"{out}: the distance matrix is written as a .csv file (its pictures beside it)")
    outs = (out, out.with_suffix(".png"), out.with_name(out.stem + "-embedding.png"))
    inputs = [str(p) for p in paths] + ([str(groups)] if groups is not None else [])
    check_output(outs[0], force=force, inputs=inputs, folder=False)
    for o in outs[1:]:  # the pictures beside it: replaced only if rotflow wrote them (io.atomic.owned_file)
        check_output(o, force=force, inputs=inputs, folder=False, companion=True)
    require_for_output(outs[1], ".png")
    cohort, rho, d = _cohort_matrix(paths, align, open_curves, max_vertices, workers, scheduler, progress)
    member_group = member_groups(cohort.paths, groups, cohort.names)
    begin(f"writing {out} and its pictures", f"wrote {out} and its pictures")
    coords, values = classical_mds(d)
    with atomic_paths(*outs, force=force, inputs=cohort.inputs + inputs[len(cohort.paths):],
                      folders=[False] * 3, companions=[False, True, True]) as (t_csv, t_png, t_emb):
        from ..plot.drawing import save_figure
        from ..plot.figures import figure_distances, figure_embedding

        _write_table(t_csv, ["member"] + cohort.names, cohort.names, d)
        save_figure(figure_distances(d, cohort.names, rho=rho, align=align, groups=member_group), t_png)
        save_figure(figure_embedding(coords, values, cohort.names, groups=member_group), t_emb)
    return {"outputs": [str(o) for o in outs], "members": len(cohort.paths), "names": cohort.names, "rho": rho,
            "matrix": d, "triangle": triangle_failures(d), "kind": cohort.kind, "groups": member_group}


def _write_table(path, header, names, rows) -> None:
    """A CSV of a header and one row per name, numbers as ``repr`` (every digit kept)."""
    with open(path, "w", newline="", encoding="utf-8") as f:
        w = csv.writer(f)
        w.writerow(header)
        for name, row in zip(names, rows):
            w.writerow([name] + [repr(float(v)) for v in row])


#: Loop subdivisions of a medial model's implied boundary where it is drawn (one: matplotlib's 3D
#: axes draw an animation frame of 4x the coarse triangles in about 0.05 s; two took 0.2 s).
_MEDIAL_SMOOTHING = 1


def _drawn(cohort: Cohort, result, part: int):
    """What is drawn of a result shape, ``part`` 0 its points and 1 its faces (a medial model's smooth boundary)."""
    if cohort.kind != "medial":
        return (result, cohort.shapes[0].faces)[part]
    from ..medial.boundary import boundary_mesh, smooth_boundary

    return smooth_boundary(result, _MEDIAL_SMOOTHING, faces=boundary_mesh(result)[1])[part]


def _fringe(cohort: Cohort, result, modes_, n_modes: int):
    """The fringe maps as point data: each point's path length to +1 SD of each mode, and from the mean to each member."""
    from ..io import Shape
    from ..stats import mode_shape, path_lengths

    medial = cohort.kind == "medial"
    base = result.model.hubs if medial else result.points
    data = {}
    for j in range(n_modes):
        shape, frames = mode_shape(result, modes_, j, 1.0)
        data[f"mode{j + 1}_path_length_at_1sd"] = path_lengths(base, result.frames, shape.hubs if medial else shape, frames)[0]
    for k, name in enumerate(cohort.names):
        member = result.members[k].hubs if medial else result.members[k]
        data[f"path_length_from_mean {name}"] = path_lengths(base, result.frames, member, result.member_frames[k])[0]
    if medial:  # on the hubs, tagged with the mean's coordinate system when it is known
        from ..io.space import space_tag

        space = space_tag(result.model)
        return Shape(base, point_data=data, meta={} if space is None else {"space": space})
    first = cohort.shapes[0]
    return Shape(base, first.faces, first.closed, data, meta={"space": first.meta["space"]} if "space" in first.meta else {})


def modes(paths, output, *, n_modes: int | None = None, align: str = "rigid", force: bool = False,
          open_curves: bool = False, max_vertices: int | None = None, progress=None) -> dict:
    """``rotflow modes``: the principal modes of the members' flows from their mean, written into a folder."""
    from ..io import atomic_paths, check_output, write_shape
    from .outputs import require_for_output
    from ..stats import mode_shape, principal_modes

    _check_align(align)
    out = Path(output)
    if str(out) == "-" or out.suffix:
        raise InputError(f"{out}: rotflow modes writes a folder; give a name without a suffix")
    check_output(out, force=force, inputs=[str(p) for p in paths], folder=True)
    from .pair import is_medial

    for form in (".png", ".gif", ".html", ".vtp"):
        require_for_output(out, form, medial=bool(paths) and is_medial(paths[0]))
    cohort = load_cohort(paths, open_curves=open_curves, max_vertices=max_vertices, at_least=2)
    fmt = _member_format(cohort)
    result = _cohort_mean(cohort, align)
    stage = begin("computing the principal modes", "computed the principal modes")
    try:
        all_modes = principal_modes(result)
    except ValueError as exc:
        raise _named(cohort, exc) from exc
    if not all_modes.sd[0] > 1e-9 * all_modes.rho:  # identical members: the "modes" are rounding noise
        how = "" if align == "none" else f" (after {align} alignment)"
        raise InputError(f"the {len(cohort.paths)} members are the same shape{how}: their largest standard deviation "
                         f"is {float(all_modes.sd[0]):.3g} for a cohort of size {float(all_modes.rho):.3g}, so there are "
                         "no modes; give members that differ")
    available = len(all_modes.sd)
    if n_modes is None:
        n_modes = min(3, available)
    elif not 1 <= int(n_modes) <= available:
        raise InputError(f"--modes: expected 1 to {available} (the modes of {len(cohort.paths)} members with "
                         f"variance), got {n_modes}")
    n_modes = int(n_modes)
    stage.end(f"{available} modes, the first explains {100 * all_modes.explained[0]:.1f}%")
    notes = []
    files = []
    begin(f"writing {out}", f"wrote {out}", status=progress is None)
    with atomic_paths(out, force=force, inputs=cohort.inputs, folders=[True]) as (tmp,):
        def member_file(name, shape):
            _write_member(tmp / f"{name}{fmt}", cohort, shape, atomic=False)
            files.append(f"{name}{fmt}")
            if progress is not None:
                progress(1)

        member_file("mean", result.model if cohort.kind == "medial" else result.points)
        for j in range(n_modes):
            for c in MODE_SDS:
                member_file(f"mode{j + 1}_{int(c):+d}sd", mode_shape(result, all_modes, j, float(c))[0])
        table = np.c_[all_modes.sd[:available], all_modes.explained[:available], np.cumsum(all_modes.explained)[:available]]
        _write_table(tmp / "modes.csv", ["mode", "sd", "explained", "cumulative"], range(1, available + 1), table)
        _write_table(tmp / "scores.csv", ["member"] + [f"mode{j + 1}" for j in range(available)], cohort.names, all_modes.scores)
        files += ["modes.csv", "scores.csv"]
        write_shape(tmp / "fringe.vtp", _fringe(cohort, result, all_modes, n_modes))
        files.append("fringe.vtp")
        from ..plot.drawing import save_figure
        from ..plot.figures import figure_explained

        save_figure(figure_explained(all_modes.explained, len(cohort.paths), shown=shown_modes(all_modes.explained, n_modes),
                                     share=SHOWN_SHARE), tmp / "explained.png")
        files.append("explained.png")
        drawable = cohort.kind in ("mesh", "curve", "medial")
        faces = _drawn(cohort, result.model if cohort.kind == "medial" else None, 1)
        closed = cohort.shapes[0].closed if cohort.kind == "curve" else True
        along = lambda sds: np.stack([_drawn(cohort, mode_shape(result, all_modes, 0, float(c))[0], 0)  # noqa: E731
                                      for c in sds])
        if drawable:
            from ..plot import figures as plots

            frames = plots.animation_frames({"mode 1": along(_ANIMATION_SDS)}, _ANIMATION_SDS, faces=faces, closed=closed,
                                            title="mode 1: mean, -2 SD, +2 SD, mean", caption="mode 1 at {:+.2f} SD")
            plots.write_animation(tmp / "mode1.gif", frames)
            files.append("mode1.gif")
        else:
            notes.append("mode1.gif: pictures of 3D point sets are not drawn; see modes.html")
        from ..plot import viewer

        viewer.write_viewer(tmp / "modes.html", {"mode 1": along(_VIEWER_SDS)}, _VIEWER_SDS, faces=faces, closed=closed,
                            slider="sd",
                            title=f"mode 1 of {len(cohort.paths)} members ({100 * all_modes.explained[0]:.1f}% of the "
                                  f"variance): the slider runs from -3 to +3 standard deviations")
        files.append("modes.html")
    return {"output": str(out), "members": len(cohort.paths), "kind": cohort.kind, "modes": n_modes,
            "sd": all_modes.sd, "explained": all_modes.explained, "shown": shown_modes(all_modes.explained, n_modes),
            "files": files, "notes": notes, "format": fmt}


def shown_modes(explained, at_least: int = 1, share: float = SHOWN_SHARE) -> int:
    """How many modes ``rotflow modes`` shows: up to the first reaching ``share`` of the variance, at least ``at_least``."""
    cumulative = np.cumsum(np.asarray(explained, dtype=np.float64))
    first = int(np.searchsorted(cumulative, share - 1e-12)) + 1  # the 1e-12: a share summed to 0.9499999...
    return int(min(len(cumulative), max(first, int(at_least))))


def _cohort_kwargs(args) -> dict:
    return dict(align=args.align, force=args.force, open_curves=args.open, max_vertices=args.max_vertices)


def cmd_mean(args) -> int:
    """``rotflow mean``: write the mean and say what it is the mean of."""
    info = mean(args.files, args.output, weights=args.weights, **_cohort_kwargs(args))
    if args.json:
        print_json(info)
    elif not args.quiet:
        what = plural(info["vertices"], "atom" if info["kind"] == "medial" else "vertex")
        how = "not aligned" if info["align"] == "none" else f"aligned {info['align']}, {plural(info['iterations'], 'iteration')}"
        print(f"wrote {info['output']}: the rotational-flow mean of {_members(info['members'], info['kind'])} ({what}; {how})")
    return 0


def _members(n: int, kind: str) -> str:
    """``n`` members of a cohort's kind, in plain grammar ("1 mesh", "3 point sets")."""
    return plural(n, {"mesh": "mesh", "curve": "curve", "points": "point set", "medial": "medial model"}[kind])


def cmd_distances(args) -> int:
    """``rotflow distances``: write the matrix and its pictures; print rho, the range and the triangle check."""
    k = len(args.files)
    bar = args.display.counter(k * (k - 1) // 2, "pairs", unit="pair") if k >= 2 else None
    info = distances(args.files, args.output, workers=args.workers, scheduler=args.scheduler, progress=bar,
                     groups=args.groups, **_cohort_kwargs(args))
    if args.json:
        fails, triples, worst = info["triangle"]
        print_json({**info, "triangle": {"fails": fails, "triples": triples, "worst": worst}})
    elif not args.quiet:
        d = info["matrix"]
        off = d[np.triu_indices(len(d), 1)]
        csv_path, png, emb = info["outputs"]
        print(f"wrote {csv_path} ({info['members']} x {info['members']} flow distances of {_members(info['members'], info['kind'])}, "
              f"aligned {args.align}), {png} (heatmap) and {emb} (2D classical MDS)")
        if info["groups"] is not None:
            counts = {g: info["groups"].count(g) for g in dict.fromkeys(info["groups"])}
            source = args.groups if args.groups else "the members' folders"
            print(f"groups (from {source}, coloured in the pictures): "
                  + ", ".join(f"{g} ({n} member{'s' if n != 1 else ''})" for g, n in counts.items()))
        points = "hubs and spoke ends" if info["kind"] == "medial" else "points"
        print(f"rho = {info['rho']:.6g} (the cohort's size: root mean square distance of the members' {points} from their "
              f"centroids); distances {off.min():.6g} to {off.max():.6g}, median {np.median(off):.6g}")
        fails, triples, worst = info["triangle"]
        if triples:
            tail = f", by at most {100 * worst:.3g}%" if fails else ""
            print(f"triangle inequality: fails in {fails} of {triples} cases{tail} (the flow distance is not a metric)")
    return 0


def cmd_modes(args) -> int:
    """``rotflow modes``: write the modes' folder and print the explained variance."""
    k = args.modes or min(3, max(1, len(args.files) - 1))
    bar = args.display.counter(1 + 6 * k, Path(args.output).name, unit="file")
    info = modes(args.files, args.output, n_modes=args.modes, progress=bar, **_cohort_kwargs(args))
    for text in info["notes"]:
        say(f"rotflow: note: {' '.join(text.split())}")
    if args.json:
        print_json({k: v for k, v in info.items() if k != "notes"})
    elif not args.quiet:
        print(f"wrote {info['output']}/: the mean and {plural(info['modes'], 'mode')} at -3..+3 SD ({info['format']} files), "
              "modes.csv, scores.csv, fringe.vtp, explained.png, " + ("mode1.gif, " if "mode1.gif" in info["files"] else "")
              + "modes.html")
        cumulative = np.cumsum(info["explained"])
        shown, every = info["shown"], len(info["explained"])
        print(f"{'mode':>4s} {'sd':>12s} {'explained':>10s} {'cumulative':>10s}")
        for j, (sd, ex) in enumerate(zip(info["sd"][:shown], info["explained"][:shown])):
            print(f"{j + 1:4d} {sd:12.6g} {100 * ex:9.2f}% {100 * cumulative[j]:9.2f}%")
        if shown < every:
            print(f"modes 1 to {shown} of {every} shown (the first reaching {100 * SHOWN_SHARE:g}% of the variance, "
                  f"or the {info['modes']} written); all {every} in {info['output']}/modes.csv")
    return 0
