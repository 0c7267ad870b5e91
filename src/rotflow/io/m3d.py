"""Pablo ``.m3d`` files (UNC's m-rep tool), both primitive kinds.

Nested ``key = value;`` lines and ``name { ... }`` blocks, split on ``{``, ``}`` and ``;`` only; atoms
``primitive[r][c]`` row-major in ``figure[0]``. s-rep atoms: ``x, y, z, r[k], ux[k], uy[k], uz[k]``
(k = 0 up, 1 down, 2 crest on ``EndPrimitive`` atoms). Classic atoms: ``x, y, z, r, qw, qx, qy, qz,
theta`` (degrees), ``elongation`` at the ends: ``U-+1 = q (cos theta, -+sin theta, 0)``, the end spoke
``q (1, 0, 0)`` of length ``r * elongation``. The order of a written figure: docs/medial.md.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..medial.model import MedialModel
from ..tolerances import TOL
from .formats import Format, register
from .shape import ShapeFileError
from .srep_common import refuse_merge_markers

__all__ = ["write_m3d"]  # read through rotflow.io.medial.read_medial


def parse_m3d(text: str, path="<m3d>") -> dict:
    """Parse m3d text into nested dicts in file order (values stripped str, a repeated key's last kept); a
    syntax error is a ShapeFileError naming ``path`` and the line."""
    root: dict = {}
    stack = [root]
    buf = []
    line = 1
    for ch in text:
        if ch == "\n":
            line += 1
        if ch in "{};":
            token = "".join(buf).strip()
            buf = []
            if ch == "{":
                if not token:
                    raise ShapeFileError(path, f"line {line}: a block without a name")
                block: dict = {}
                stack[-1][token] = block
                stack.append(block)
            elif ch == ";":
                if "=" not in token:
                    raise ShapeFileError(path, f"line {line}: expected 'key = value;', got {token!r}")
                key, value = token.split("=", 1)
                stack[-1][key.strip()] = value.strip()
            else:
                if token:
                    raise ShapeFileError(path, f"line {line}: {token!r} before '}}' (missing ';')")
                if len(stack) == 1:
                    raise ShapeFileError(path, f"line {line}: '}}' without a block")
                stack.pop()
        else:
            buf.append(ch)
    if len(stack) != 1:
        raise ShapeFileError(path, "ends inside a block (truncated file?)")
    if "".join(buf).strip():
        raise ShapeFileError(path, f"text after the last block: {''.join(buf).strip()[:40]!r}")
    return root


def format_m3d(tree: dict, indent: int = 0) -> str:
    """The m3d text of a tree as :func:`parse_m3d` returns it (one tab per level), which parses back to it."""
    out = []
    pad = "\t" * indent
    for key, val in tree.items():
        if isinstance(val, dict):
            out.append(f"{pad}{key} {{\n{format_m3d(val, indent + 1)}{pad}}}\n")
        else:
            out.append(f"{pad}{key} = {val};\n")
    return "".join(out)


def _num(block, key, path, where):
    try:
        return float(block[key])
    except KeyError as exc:
        raise ShapeFileError(path, f"{where}: missing '{key}'") from exc
    except ValueError as exc:
        raise ShapeFileError(path, f"{where}: '{key} = {block[key]}' is not a number") from exc


def _quat_matrix(w, x, y, z):
    from scipy.spatial.transform import Rotation

    return Rotation.from_quat([w, x, y, z], scalar_first=True).as_matrix()


def read_m3d(path) -> MedialModel:
    """Read the lattice of ``figure[0]`` of a Pablo ``.m3d`` (s-rep or classic atoms; radial when
    ``rotflowLayout = radial``); ``meta`` keeps the kind and the rest of the tree for :func:`write_m3d`."""
    p = Path(path)
    text = refuse_merge_markers(p).decode("utf-8", errors="replace")
    tree = parse_m3d(text, p)
    try:
        fig = tree["model"]["figure[0]"]
    except KeyError as exc:
        raise ShapeFileError(p, "has no model { figure[0] { ... } }") from exc
    rows, cols = _num(fig, "numRows", p, "figure[0]"), _num(fig, "numColumns", p, "figure[0]")
    blocks = sum(1 for k in fig if k.startswith("primitive["))
    if not (rows == int(rows) and cols == int(cols) and rows >= 1 and cols >= 1 and rows * cols <= blocks):
        raise ShapeFileError(p, f"figure[0] declares numRows = {fig['numRows']} and numColumns = {fig['numColumns']} "
                                f"but holds {blocks} primitives")
    rows, cols = int(rows), int(cols)
    n = rows * cols
    hubs = np.zeros((n, 3))
    dirs = np.zeros((3, n, 3))
    lengths = np.zeros((3, n))
    end = np.zeros(n, dtype=bool)
    kinds = set()
    for i, (r, c) in enumerate(np.ndindex(rows, cols)):  # row-major, as the atoms
        where = f"primitive[{r}][{c}]"
        if where not in fig:
            raise ShapeFileError(p, f"figure[0] has no {where} for its {rows} x {cols} lattice")
        a = fig[where]
        hubs[i] = [_num(a, k, p, where) for k in "xyz"]
        end[i] = a.get("type", "StandardPrimitive") == "EndPrimitive"
        if "r[0]" in a or "ux[0]" in a:
            kinds.add("srep")
            for k in range(2 + end[i]):
                dirs[k, i] = [_num(a, f"u{ax}[{k}]", p, where) for ax in "xyz"]
                lengths[k, i] = _num(a, f"r[{k}]", p, where)
        else:
            kinds.add("classic")
            rot = _quat_matrix(*(_num(a, k, p, where) for k in ("qw", "qx", "qy", "qz")))
            th = np.radians(_num(a, "theta", p, where))
            radius = _num(a, "r", p, where)
            dirs[0, i] = rot @ [np.cos(th), np.sin(th), 0.0]
            dirs[1, i] = rot @ [np.cos(th), -np.sin(th), 0.0]
            lengths[0, i] = lengths[1, i] = radius
            if end[i]:
                dirs[2, i] = rot[:, 0]
                lengths[2, i] = radius * _num(a, "elongation", p, where)
    if len(kinds) > 1:
        raise ShapeFileError(p, "mixes s-rep and classic primitives")
    rest = {k: v for k, v in fig.items() if not k.startswith("primitive[")}
    meta = {"format": "m3d", "m3d_kind": kinds.pop() if kinds else "srep", "m3d_tree": tree, "m3d_figure": rest}
    crest = np.flatnonzero(end)
    layout = "radial" if fig.get("rotflowLayout") == "radial" else "lattice"
    try:
        return MedialModel(layout, (rows, cols), hubs, dirs[0], lengths[0], dirs[1], lengths[1], crest,
                           dirs[2, crest], lengths[2, crest], hubs[crest].copy(), meta)
    except ValueError as exc:
        raise ShapeFileError(p, str(exc)) from exc


def _f(x) -> str:
    return repr(float(x))


def _classic(model: MedialModel, i: int, crest_k) -> dict:
    from scipy.spatial.transform import Rotation

    u1, u0 = model.up_dirs[i], model.down_dirs[i]
    if not np.isclose(model.up_lengths[i], model.down_lengths[i], rtol=TOL.stored_twice, atol=0):
        raise ValueError(f"atom {i}: a classic m3d atom has one radius, but its up and down lengths differ")
    b = u1 + u0
    b /= np.linalg.norm(b)
    nrm = u1 - u0
    nrm /= np.linalg.norm(nrm)
    rot = np.stack([b, nrm, np.cross(b, nrm)], axis=1)
    w, x, y, z = Rotation.from_matrix(rot).as_quat(scalar_first=True)
    theta = np.degrees(np.arctan2(np.linalg.norm(np.cross(b, u1)), b @ u1))
    out = {"type": "EndPrimitive" if crest_k is not None else "StandardPrimitive",
           "x": _f(model.hubs[i, 0]), "y": _f(model.hubs[i, 1]), "z": _f(model.hubs[i, 2]), "r": _f(model.up_lengths[i]),
           "qw": _f(w), "qx": _f(x), "qy": _f(y), "qz": _f(z), "theta": _f(theta)}
    if crest_k is not None:
        out["elongation"] = _f(model.crest_lengths[crest_k] / model.up_lengths[i])
    return out


#: Pablo's version line, as Pablo 9974 and shanapy write it.
PABLO_VERSION = "9974 2009/07/24 19:36:23"
_FIGURE_FIELDS = {"name": "rotflow", "numColumns": "1", "numLandmarks": "0", "numRows": "1", "positivePolarity": "1",
                  "positiveSpace": "1", "smoothness": "50", "type": "QuadFigure"}
_FIGURE_TREES = {"count": "1", "tree[0]": {"attachmentMode": "0", "blendAmount": "0", "blendExtent": "0", "childCount": "0",
                                         "figureId": "0", "linkCount": "0"}}
_COLOR = {"blue": "0", "green": "1", "red": "0"}


def _color(model: MedialModel) -> dict:
    kept = (model.meta.get("m3d_figure") or {}).get("color")
    if isinstance(kept, dict) and kept:
        return dict(kept)
    legacy = model.meta.get("color") if model.meta.get("format") == "legacy" else None
    if isinstance(legacy, dict) and all(k in legacy for k in ("red", "green", "blue")):
        return {k: str(legacy[k]) for k in ("blue", "green", "red")}
    return dict(_COLOR)


def _figure(model: MedialModel, primitives: dict, radial: bool) -> dict:
    rows, cols = model.grid
    kept = dict(model.meta.get("m3d_figure") or {})
    fields = dict(_FIGURE_FIELDS)
    fields.update({k: v for k, v in kept.items() if not isinstance(v, dict)})
    fields["numRows"], fields["numColumns"] = str(rows), str(cols)
    if radial:
        fields["rotflowLayout"] = "radial"
    else:
        fields.pop("rotflowLayout", None)
    fig = {**fields, "color": _color(model), **primitives}
    fig.update({k: v for k, v in kept.items() if isinstance(v, dict) and k != "color"})
    return fig


def write_m3d(path, model: MedialModel, *, kind: str | None = None, radial: bool = False) -> None:
    """Write a lattice model as ``.m3d`` (exact numbers, Pablo's full header; not atomic by itself).

    A model read from an ``.m3d`` keeps the rest of its file, one read from a legacy header its colour.

    Parameters
    ----------
    path : str or Path
        The file.
    model : MedialModel
        A lattice model (or a radial one, with ``radial``).
    kind : {"srep", "classic"}, optional
        s-rep atoms (the only kind shanapy reads) or classic m-rep atoms (one radius: ValueError
        where up and down lengths differ); default as read, else ``"srep"``.
    radial : bool
        Allow a radial model, written with ``rotflowLayout = radial`` (Pablo and shanapy read it as a
        lattice whose perimeter is not the crest, hence opt-in); otherwise a ShapeFileError.

    Examples
    --------
    >>> from rotflow.medial import ellipsoid_model
    >>> from rotflow.medial.resample import lattice_to_radial
    >>> try:
    ...     write_m3d("model.m3d", lattice_to_radial(ellipsoid_model(3, 5), 2))
    ... except ShapeFileError as exc:
    ...     print(exc.problem)
    an .m3d holds a lattice; this model has the radial layout (write .srep.json)
    """
    radial = radial or (model.meta.get("m3d_figure") or {}).get("rotflowLayout") == "radial"
    if model.layout != "lattice" and not radial:
        raise ShapeFileError(path, "an .m3d holds a lattice; this model has the radial layout (write .srep.json)")
    kind = kind or model.meta.get("m3d_kind", "srep")
    rows, cols = model.grid
    crest_of = {int(a): k for k, a in enumerate(model.crest_atoms)}
    prims = {}
    for i, (r, c) in enumerate(np.ndindex(rows, cols)):  # row-major, as the atoms
        k = crest_of.get(i)
        if kind == "classic":
            prims[f"primitive[{r}][{c}]"] = _classic(model, i, k)
            continue
        a = {"selected": "1", "type": "EndPrimitive" if k is not None else "StandardPrimitive",
             "x": _f(model.hubs[i, 0]), "y": _f(model.hubs[i, 1]), "z": _f(model.hubs[i, 2])}
        spokes = [(model.up_dirs[i], model.up_lengths[i]), (model.down_dirs[i], model.down_lengths[i])]
        if k is not None:
            spokes.append((model.crest_dirs[k], model.crest_lengths[k]))
        for j, (d, l) in enumerate(spokes):
            a[f"ux[{j}]"], a[f"uy[{j}]"], a[f"uz[{j}]"] = _f(d[0]), _f(d[1]), _f(d[2])
            a[f"r[{j}]"] = _f(l)
        prims[f"primitive[{r}][{c}]"] = a
    fig = _figure(model, prims, model.layout == "radial")
    kept = dict(model.meta.get("m3d_tree") or {})
    tree = {"pabloVersion": PABLO_VERSION, "coordSystem": {"yDirection": "1"}}
    tree.update(kept)
    mdl = {"figureCount": "1", "name": "rotflow", "figureTrees": _FIGURE_TREES}
    mdl.update(kept.get("model") or {})
    mdl["figure[0]"] = fig
    tree["model"] = mdl
    Path(path).write_text(format_m3d(tree))


register(Format("m3d", "medial", (".m3d",), read_m3d, write_m3d))
