"""Coordinate spaces of the inputs: the one rule (docs/cli.md, "Coordinate spaces") for which space a set
of models is in. RAS and LPS differ by ``diag(-1, -1, 1)``, a rotation by 180 degrees about z, so a
converted model is the same model, its frames still right-handed. A model's tag is what its file states
(``SPACE=`` in VTK, a ``.srep.json``'s ``CoordinateSystem``); other formats are untagged.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ..errors import InputError

__all__ = ["SPACES", "DEFAULT_SPACE", "FLIP", "converted"]

#: The spaces a tag names (3D Slicer's words).
SPACES = ("RAS", "LPS")
#: The space of models without a tag when nothing else says (NIfTI's world).
DEFAULT_SPACE = "RAS"
#: RAS <-> LPS: x and y negated, a rotation by 180 degrees about z (its own inverse).
FLIP = np.diag([-1.0, -1.0, 1.0])

_VECTOR_DATA = ("normals", "Normals")  # point data that are vectors (turn with the model); frames too


def parse_space(space) -> str | None:
    """``--space`` as ``"RAS"``/``"LPS"`` (any case), None for none or ``"auto"``, else an InputError."""
    if space is None or str(space).strip().lower() in ("", "auto"):
        return None
    up = str(space).strip().upper()
    if up not in SPACES:
        raise InputError(f"--space: expected ras or lps, got {space!r}")
    return up


def space_tag(model) -> str | None:
    """The space ``model`` is held in, as its file stated it (a ``.srep.json``: ``"RAS"``), or None (untagged)."""
    meta = getattr(model, "meta", None) or {}
    tag = meta.get("space")
    if tag in SPACES:
        return tag
    if meta.get("format") == "srep.json":
        return "RAS"
    return None


def declared_space(model) -> str | None:
    """The space ``model``'s file was written in: :func:`space_tag`, but a ``.srep.json``'s own ``CoordinateSystem``."""
    meta = getattr(model, "meta", None) or {}
    if meta.get("format") == "srep.json" and meta.get("space") not in SPACES:
        system = meta.get("coordinate_system")
        return system if system in SPACES else "RAS"
    return space_tag(model)


def _flip(v: np.ndarray) -> np.ndarray:
    """Vectors (..., d) with their first two components negated (d = 2: the same rotation in the plane)."""
    out = np.array(v, dtype=np.float64, copy=True)
    out[..., :2] *= -1.0
    return out


def converted(model, to: str):
    """``model`` in the space ``to``: a copy turned by :data:`FLIP` if tagged in the other space, else itself.

    Positions, spoke directions, ``"frames"`` and ``"normals"`` turn (frames stay right-handed);
    other point data is kept; ``meta["space"]`` becomes ``to``.

    Parameters
    ----------
    model : Shape or MedialModel
        The model.
    to : {"RAS", "LPS"}
        The space wanted.

    Examples
    --------
    >>> import numpy as np
    >>> from rotflow.io import Shape
    >>> s = Shape(np.array([[1.0, 2.0, 3.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]]), meta={"space": "LPS"})
    >>> r = converted(s, "RAS")
    >>> r.points[0].tolist(), r.meta["space"], s.points[0].tolist()
    ([-1.0, -2.0, 3.0], 'RAS', [1.0, 2.0, 3.0])
    """
    tag = space_tag(model)
    if tag is None or tag == to:
        model.meta["space"] = to
        return model
    meta = dict(model.meta)
    meta["space"] = to
    if hasattr(model, "hubs"):  # a medial model: positions and unit directions (lengths are kept)
        return dataclasses.replace(model, hubs=_flip(model.hubs), up_dirs=_flip(model.up_dirs), down_dirs=_flip(model.down_dirs),
                                   crest_dirs=_flip(model.crest_dirs), crest_bases=_flip(model.crest_bases), meta=meta)
    data = dict(model.point_data)
    d = model.dim
    if "frames" in data:
        frames = model.frames()  # (n, d, d), columns: P F
        flipped = _flip(np.swapaxes(frames, -1, -2)).swapaxes(-1, -2)
        data["frames"] = flipped.reshape(np.shape(data["frames"]))
    for name in _VECTOR_DATA:
        arr = data.get(name)
        if arr is not None and np.ndim(arr) == 2 and np.shape(arr)[1] == d:
            data[name] = _flip(arr)
    return dataclasses.replace(model, points=_flip(model.points), point_data=data, meta=meta)


def _listed(names: list) -> str:
    return str(names[0]) if len(names) == 1 else f"{len(names)} members ({names[0]}, ...)"


def common_space(members, *, explicit=None, default: str | None = None):
    """The one rule for the space of models used together (``members``: (name, model) in command order, the source first):
    returns ``(space, models)``, the models in it. An ``explicit`` ``--space`` (any case; None or "auto": none) wins and a
    member tagged otherwise is an InputError; else the first tagged member's space, the others converted with a warning;
    else ``default`` (None: untagged)."""
    from ..notes import note

    members = [(str(n), m) for n, m in members]
    tags = [space_tag(m) for _, m in members]
    given = parse_space(explicit)
    if given is not None:
        for name, m in members:
            tag = declared_space(m)
            if tag is not None and tag != given:
                what = (f"is written in {tag} (its CoordinateSystem)" if getattr(m, "meta", {}).get("format") == "srep.json"
                        else f"is tagged SPACE={tag} (its file's coordinate tag)")
                raise InputError(f"{name}: {what} but --space {given.lower()} was given; give --space {tag.lower()}, "
                                 "or leave --space out")
        space = given
    else:
        first = next((i for i, t in enumerate(tags) if t is not None), None)
        if first is None:
            space = None if default is None else default.upper()
        else:
            space, leader = tags[first], members[first][0]
            said = ("read into RAS from its CoordinateSystem" if declared_space(members[first][1]) != space
                    else f"SPACE={space}")
            other = [n for (n, _), t in zip(members, tags) if t is not None and t != space]
            bare = [n for (n, _), t in zip(members, tags) if t is None]
            if other:
                tag = next(t for t in tags if t is not None and t != space)
                note(f"{_listed(other)}: tagged SPACE={tag}, {leader} {said}: converted to {space} (x and y negated)")
            if bare:
                note(f"{_listed(bare)}: no coordinate tag; taken to be in {space} like {leader} ({said})")
    if space is None:
        return None, [m for _, m in members]
    return space, [converted(m, space) for _, m in members]
