"""``rotflow test``: do groups of shapes differ, where, and how does one group's mean become the other's.

The manifest (path, group) is read and checked; the members' flow distances (as ``rotflow distances``) give
the global tests, their pooled mean (as ``rotflow mean``) the test of the groups' means and the per-vertex
(per-spoke) maps (:func:`rotflow.stats.test_groups`). OUT holds result.json, distances.csv, the map (map.vtk
on the pooled mean for meshes, curves and point sets; map.csv per spoke and mean.<format> for medial
models), map.png, means.gif and means.html (the flow from one group's mean to the other's, coloured by q).
"""

from __future__ import annotations

import csv
import os
from pathlib import Path

import numpy as np

from ..errors import InputError
from ..notes import plural
from .cohort import (
    Cohort,
    _check_align,
    _check_workers,
    _cohort_kwargs,
    _cohort_matrix,
    _cohort_mean,
    _member_format,
    _members,
    _named,
    _write_member,
    _write_table,
)
from .pair import json_safe, print_json
from .stages import begin

__all__ = ["read_group_manifest", "group_test", "cmd_test"]

#: Frames of means.gif and samples of the means viewer along the flow from one group's mean to another's.
_MEANS_FRAMES = 25


def read_group_manifest(path) -> tuple[list[str], list[str]]:
    """``rotflow test``'s manifest: the members' paths (relative to the manifest's folder, or absolute) and their
    groups, each row checked; an InputError names the file and line (a missing file, a file named twice, a group of
    one member, a single group)."""
    from .batch import read_csv_records

    path = Path(path)
    fields, records = read_csv_records(path)
    missing = [c for c in ("path", "group") if c not in [(f or "").strip() for f in fields]]
    if missing:
        got = ", ".join(f or "''" for f in fields) or "nothing"
        raise InputError(f"{path}: the manifest needs a header with the columns path and group (missing: {', '.join(missing)}; "
                         f"its header is {got})")
    paths, groups, lines, seen = [], [], [], {}
    for line, r in records:
        r = {(k or "").strip() if isinstance(k, str) else k: v for k, v in r.items()}
        where = f"{path}: line {line}"
        if not any((v or "").strip() for v in r.values() if isinstance(v, str)):
            continue
        if None in r:
            raise InputError(f"{where}: more cells than columns")
        file, group = (r.get("path") or "").strip(), (r.get("group") or "").strip()
        for key, value in (("path", file), ("group", group)):
            if not value:
                raise InputError(f"{where}: empty {key}")
        member = Path(file) if Path(file).is_absolute() else path.parent / file
        if not member.is_file():
            raise InputError(f"{where}: no such file: {file}" + ("" if Path(file).is_absolute() else
                                                                   " (a relative path is read from the manifest's folder)"))
        key = os.path.normcase(os.path.realpath(member))
        if key in seen:
            raise InputError(f"{where}: {file} is also line {seen[key]}; each member once (a member counted twice "
                             "is not exchangeable with the others)")
        seen[key] = line
        paths.append(str(member))
        groups.append(group)
        lines.append(line)
    counts = {g: groups.count(g) for g in dict.fromkeys(groups)}
    if not counts:
        raise InputError(f"{path}: names no members; a test needs two or more groups of at least two members")
    if len(counts) < 2:
        raise InputError(f"{path}: every member is in group {groups[0]!r}; a test needs two or more groups")
    for g, n in counts.items():
        if n < 2:
            raise InputError(f"{path}: line {lines[groups.index(g)]}: group {g!r} has one member; each group needs at least two")
    return paths, groups


def _check_options(permutations, seed, fdr, out: Path) -> None:
    from ..stats.permutations import MAX_PERMUTATIONS

    if not 1 <= int(permutations) <= MAX_PERMUTATIONS:
        raise InputError(f"--permutations: expected 1 to {MAX_PERMUTATIONS}, got {permutations}")
    if seed is not None and int(seed) < 0:
        raise InputError(f"--seed: expected a non-negative integer, got {seed}")
    if not 0.0 < float(fdr) < 1.0:
        raise InputError(f"--fdr: expected a rate between 0 and 1, got {fdr}")
    if str(out) == "-" or out.suffix:
        raise InputError(f"{out}: rotflow test writes a folder (result.json, distances.csv, the map and its pictures); "
                         "give a name without a suffix")


def _drawn_mesh(cohort: Cohort, shape):
    """What is drawn of a location-carrying shape: ``(points (L, d), faces or None, closed)``; a medial model's
    implied boundary mesh, whose vertices are its spokes' ends in the locations' order, its faces joined where two
    spokes end at the same point (a fold's twin atoms), so that the picture's outline has no seam. Only the faces
    change: every location keeps its point and value."""
    if cohort.kind == "medial":
        from ..medial.boundary import boundary_mesh

        points, faces = boundary_mesh(shape)
        scale = float(np.abs(points).max()) or 1.0
        _, first, same = np.unique(np.round(points / (1e-9 * scale)), axis=0, return_index=True, return_inverse=True)
        faces = first[same.reshape(-1)][faces]
        return points, faces[(faces[:, 0] != faces[:, 1]) & (faces[:, 1] != faces[:, 2]) & (faces[:, 0] != faces[:, 2])], True
    first = cohort.shapes[0]
    return np.asarray(shape), first.faces, first.closed


def _means_paths(cohort: Cohort, means, names) -> dict:
    """Per other group, the drawn positions ``(T, L, d)`` along the flow from the first group's mean to its mean."""
    times = np.linspace(0.0, 1.0, _MEANS_FRAMES)
    out = {}
    for g in range(1, len(means)):
        label = f"{names[0]} mean to {names[g]} mean"
        if cohort.kind == "medial":
            from ..medial import MedialFlow

            out[label] = MedialFlow(means[0], means[g]).boundary(times)
        else:
            from ..flow import RotationalFlow

            out[label] = RotationalFlow(*means[0], *means[g]).positions(times)
    return out


def _map_data(maps) -> dict:
    """The map's per-location arrays, as written into map.vtk and map.csv."""
    return {"p": maps.p, "q": maps.q, "p_fwe": maps.p_fwe, "effect": maps.effect, "statistic": maps.values,
            "significant": maps.significant.astype(np.uint8)}


def _write_map(tmp: Path, cohort: Cohort, mean, maps) -> list[str]:
    """map.vtk (the pooled mean with the map's point arrays) or, for medial models, map.csv and the mean's file."""
    data = _map_data(maps)
    if cohort.kind == "medial":
        fmt = _member_format(cohort)
        _write_member(tmp / f"mean{fmt}", cohort, mean.model, atomic=False)
        with open(tmp / "map.csv", "w", newline="", encoding="utf-8") as f:
            w = csv.writer(f)
            w.writerow(["spoke", "kind", "atom", *data])
            for i, (kind, atom) in enumerate(maps.locations):
                w.writerow([i, kind, atom, *(repr(float(v[i])) if v.dtype.kind == "f" else int(v[i]) for v in data.values())])
        return [f"mean{fmt}", "map.csv"]
    from ..io import Shape, write_shape

    first = cohort.shapes[0]
    meta = {"space": first.meta["space"]} if "space" in first.meta else {}
    write_shape(tmp / "map.vtk", Shape(np.asarray(mean.points), first.faces, first.closed, data, meta=meta))
    return ["map.vtk"]


def _q_colour(q, permutations: int):
    """-log10 q and its range (0 to the smallest q's), the colour of the means' pictures."""
    top = float(np.log10(1.0 + permutations))
    return np.clip(-np.log10(np.maximum(q, 1e-300)), 0.0, top), (0.0, top)


def _colorscale(name: str, steps: int = 9) -> list:
    """A matplotlib colour map as a plotly.js colour scale, so the viewer's colours are the animation's."""
    from matplotlib import colormaps
    from matplotlib.colors import to_hex

    cmap = colormaps[name]
    return [[i / (steps - 1), to_hex(cmap(i / (steps - 1)))] for i in range(steps)]


def _write_pictures(tmp: Path, cohort: Cohort, mean, result, names, fdr: float) -> tuple[list[str], list[str]]:
    """map.png, means.gif and means.html; the files written and notes on what was not drawn."""
    from ..plot import figures as plots
    from ..plot import viewer
    from ..plot.drawing import save_figure

    maps, files, notes = result.maps, [], []
    points, faces, closed = _drawn_mesh(cohort, mean.model if cohort.kind == "medial" else mean.points)
    found = int(maps.significant.sum())
    where = "spoke" if cohort.kind == "medial" else "vertex"
    title = (f"{maps.statistic}: {plural(found, where)} of {len(maps.p)} with q <= {fdr:g} (outlined); "
             f"colour: effect, the distance between the groups' means")
    save_figure(plots.figure_map(points, faces, maps.effect, significant=maps.significant, closed=closed, title=title,
                                 label="effect (length units)"), tmp / "map.png")
    files.append("map.png")
    paths = _means_paths(cohort, result.means.means, names)
    colour, (lo, hi) = _q_colour(maps.q, result.permutations)
    times = np.linspace(0.0, 1.0, _MEANS_FRAMES)
    drawable = cohort.kind in ("mesh", "curve", "medial")
    if drawable:
        frames = plots.animation_frames(paths, times, faces=faces, closed=closed, values={k: colour for k in paths},
                                        value_range=(lo, hi), value_cmap="magma",
                                        title=f"the flow between the groups' means; colour: -log10 q (q <= {fdr:g} "
                                              f"from {-np.log10(fdr):.2f})", caption="t = {:.2f}")
        plots.write_animation(tmp / "means.gif", frames)
        files.append("means.gif")
    else:
        notes.append("means.gif: pictures of 3D point sets are not drawn; see means.html")
    viewer.write_viewer(tmp / "means.html", paths, times, faces=faces, closed=closed,
                        colours={k: dict(values=colour, cmin=lo, cmax=hi, title="-log10 q", colorscale=_colorscale("magma")) for k in paths},
                        title=f"from the {names[0]} mean to the other group's: coloured by -log10 q "
                              f"(q <= {fdr:g} from {-np.log10(fdr):.2f})")
    files.append("means.html")
    return files, notes


def _power_notes(counts: dict, components: int, what: str) -> list[str]:
    """What the members cannot show, said before anyone reads a p: too few labellings, too few members per component."""
    from math import factorial, prod

    k, a = sum(counts.values()), len(counts)
    notes = []
    distinct = factorial(k) // prod(factorial(n) for n in counts.values())
    if distinct < 20:
        notes.append(f"{plural(k, 'member')} in groups of {', '.join(str(n) for n in counts.values())} have only {distinct} "
                     f"distinct labellings: no p can fall below about 1/{distinct} = {1 / distinct:.3g}, so no test here can "
                     "reach 0.05")
    if k - a < components:
        notes.append(f"the per-{what} test has no power: each {what} has {components} components and the members less the "
                     f"groups are {k - a}; it needs at least {components} (more members)")
    return notes


def group_test(manifest, output, *, permutations: int = 999, align: str = "rigid", seed: int | None = None,
               fdr: float = 0.05, workers: int | None = None, scheduler=None, force: bool = False,
               open_curves: bool = False, max_vertices: int | None = None, progress=None) -> dict:
    """``rotflow test``: the global tests (PERMANOVA's pseudo-F, the energy statistic) on the matrix of flow distances
    that ``rotflow distances`` computes, the test of the groups' means and the per-vertex (per-spoke) maps at the pooled
    mean, all on the same relabellings; OUT holds the numbers, the map and its pictures. ``progress``, if given, is
    called as ``progress(total, description, unit=...)`` for the member pairs once the manifest is read and for the
    relabellings, and returns the counter each updates (a progress bar's ``update(n)``)."""
    import json

    from ..io import atomic_paths, check_output, provenance
    from ..stats import test_groups
    from .outputs import require_for_output
    from .pair import is_medial

    _check_align(align)
    _check_workers(workers, scheduler)
    out = Path(output)
    _check_options(permutations, seed, fdr, out)
    paths, groups = read_group_manifest(manifest)
    inputs = [str(manifest)] + paths
    check_output(out, force=force, inputs=inputs, folder=True)  # before any work
    for form in (".png", ".gif", ".html"):
        require_for_output(out, form, medial=is_medial(paths[0]))
    bar = None if progress is None else progress(len(paths) * (len(paths) - 1) // 2, "pairs", unit="pair")
    cohort, rho, d = _cohort_matrix(paths, align, open_curves, max_vertices, workers, scheduler, bar)
    mean = _cohort_mean(cohort, align)
    what = "spokes" if cohort.kind == "medial" else "vertices"
    stage = begin(f"drawing {permutations} relabellings (global, means and {what})",
                  f"drew {permutations} relabellings", status=progress is None)
    try:
        r = test_groups(d, groups, mean=mean, fdr=float(fdr), permutations=int(permutations), seed=seed,
                        progress=None if progress is None else progress(int(permutations), "relabellings", unit="relabelling"))
    except ValueError as exc:  # all members at distance 0
        raise _named(cohort, exc) from exc
    maps = r.maps
    stage.end(f"p = {r.p:.4g}; {int(maps.significant.sum())} of {len(maps.p)} {what} with q <= {float(fdr):g}")
    names = list(r.groups)
    info = {"groups": r.groups, "statistic": r.statistic, "value": r.value, "p": r.p, "permutations": r.permutations,
            "energy": {"statistic": "energy", "value": r.energy, "p": r.energy_p},
            "means": {"statistic": "distance of the mean tangent vectors at the pooled mean", "value": r.means.value,
                      "p": r.means.p, "distances": {f"{names[g]} - {names[h]}": float(r.means.distances[g, h])
                                                    for g in range(len(names)) for h in range(g + 1, len(names))}},
            "per_vertex": {"fdr": float(fdr), "significant": int(maps.significant.sum()), "of": len(maps.p),
                           "family_wise": int(np.count_nonzero(maps.p_fwe <= fdr)), "statistic": maps.statistic,
                           "locations": what},
            "seed": r.seed, "align": align, "members": len(paths), "kind": cohort.kind, "rho": rho, "manifest": str(manifest)}
    # a spoke has 10 components (13 at the crest), a 3D vertex 6, a 2D one 3
    notes = _power_notes(r.groups, {"medial": 10, "curve": 3}.get(cohort.kind, 6), "spoke" if cohort.kind == "medial" else "vertex")
    begin(f"writing {out}", f"wrote {out}")
    with atomic_paths(out, force=force, inputs=cohort.inputs + [str(manifest)], folders=[True]) as (tmp,):
        _write_table(tmp / "distances.csv", ["member"] + cohort.names, cohort.names, d)
        files = ["result.json", "distances.csv"] + _write_map(tmp, cohort, mean, maps)
        pictures, drawn = _write_pictures(tmp, cohort, mean, r, names, float(fdr))
        files += pictures
        notes += drawn
        with open(tmp / "result.json", "w", encoding="utf-8") as f:
            json.dump(json_safe({**info, "member_groups": dict(zip(cohort.names, groups)), "files": files, "notes": notes,
                                 "rotflow": provenance.info()}), f, indent=2, allow_nan=False)
            f.write("\n")
    return {**info, "output": str(out), "files": files, "notes": notes}


def cmd_test(args) -> int:
    """``rotflow test``: write OUT and print the tests' verdicts in numbers."""
    info = group_test(args.manifest, args.output, permutations=args.permutations, seed=args.seed, fdr=args.fdr,
                      workers=args.workers, scheduler=args.scheduler, progress=args.display.counter, **_cohort_kwargs(args))
    if args.json:
        print_json({k: v for k, v in info.items() if k not in ("files", "notes")})
    elif not args.quiet:
        counts = ", ".join(f"{g} ({n})" for g, n in info["groups"].items())
        e, m, v = info["energy"], info["means"], info["per_vertex"]
        print(f"wrote {info['output']}/: {', '.join(info['files'])} ({_members(info['members'], info['kind'])}, aligned "
              f"{info['align']}; groups {counts})")
        print(f"PERMANOVA pseudo-F = {info['value']:.6g}, p = {info['p']:.4g} ({info['permutations']} permutations, "
              f"seed {info['seed']}); energy = {e['value']:.6g}, p = {e['p']:.4g}")
        print(f"the groups' means: {m['value']:.6g} apart (tangent), p = {m['p']:.4g}; flow distance "
              + ", ".join(f"{k}: {d:.6g}" for k, d in m["distances"].items()))
        print(f"{v['statistic']} per {'spoke' if v['locations'] == 'spokes' else 'vertex'}: {v['significant']} of {v['of']} "
              f"{v['locations']} with q <= {v['fdr']:g} (Benjamini-Hochberg), {v['family_wise']} with family-wise p <= {v['fdr']:g}")
        for note in info["notes"]:
            print(f"note: {note}")
    return 0
