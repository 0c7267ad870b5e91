"""The half-turn symmetries of the radial layout: re-indexing a model whose labels are turned.

For the ellipsoidal s-reps of shanapy's ``Initializer`` (lines ``l = 0 .. L - 1``, spine ends at lines
0 and ``L / 2``) the layout's half turns permute its labels: ``"spine"`` ``(x, -y, -z)``: line
``l -> L - l``, up <-> down; ``"across"`` ``(-x, y, -z)``: ``l -> L/2 - l``, up <-> down; ``"normal"``
``(-x, -y, z)``: ``l -> l + L/2``. shanapy orients s-reps by eigenvectors of arbitrary sign, so a
cohort's files can hold one object with its layout turned, which no rigid alignment undoes:
:func:`half_turn` re-indexes such a model, :func:`best_half_turn` picks the one that fits a reference.
"""

from __future__ import annotations

import numpy as np

from .model import MedialModel

__all__: list[str] = []  # the re-indexing behind the cohort commands, not public API

#: the layout's half turns (see the module); "none" is the identity
HALF_TURNS = ("none", "spine", "across", "normal")


def half_turn_atoms(model: MedialModel, axis: str) -> tuple[np.ndarray, bool]:
    """The atom permutation ``source`` of a half turn about ``axis`` of a radial layout, and whether it
    swaps up and down spokes.
    """
    if model.layout != "radial":
        raise ValueError("half turns re-index the radial layout; this model is a lattice")
    if axis not in HALF_TURNS:
        raise ValueError(f"axis: expected one of {HALF_TURNS}, got {axis!r}")
    lines, steps = model.grid
    if axis in ("across", "normal") and lines % 2:
        raise ValueError(f"a half turn about the {axis} axis needs an even number of lines, got {lines}")
    l = np.arange(lines)
    new_line = {"none": l, "spine": (lines - l) % lines, "across": (lines // 2 - l) % lines,
                "normal": (l + lines // 2) % lines}[axis]
    source = (new_line[:, None] * steps + np.arange(steps)[None]).ravel()
    return source, axis in ("spine", "across")


def half_turn(model: MedialModel, axis: str = "spine") -> MedialModel:
    """The model re-indexed by a half turn of its layout: the same geometry, atom ``a`` being atom
    ``source[a]`` (:func:`half_turn_atoms`), up and down exchanged for ``"spine"`` and ``"across"``; crest
    atoms, grid, layout and meta kept; the same half turn twice gives ``model`` back exactly.
    """
    source, swap = half_turn_atoms(model, axis)
    pos = {int(a): k for k, a in enumerate(model.crest_atoms)}
    try:
        crest = np.array([pos[int(source[a])] for a in model.crest_atoms], dtype=np.int64)
    except KeyError as exc:
        raise ValueError(f"the half turn about the {axis} axis carries a crest atom to atom {exc.args[0]}, "
                         "which has no crest spoke") from None
    up, down = ("down", "up") if swap else ("up", "down")
    return model.copy(hubs=model.hubs[source],
                      up_dirs=getattr(model, f"{up}_dirs")[source], up_lengths=getattr(model, f"{up}_lengths")[source],
                      down_dirs=getattr(model, f"{down}_dirs")[source], down_lengths=getattr(model, f"{down}_lengths")[source],
                      crest_dirs=model.crest_dirs[crest], crest_lengths=model.crest_lengths[crest],
                      crest_bases=model.crest_bases[crest])


def _rigid_residual(p: np.ndarray, q: np.ndarray) -> float:
    """Root mean square distance of corresponding points after the best rigid motion of p onto q."""
    from ..fit import fit_similarity

    moved = fit_similarity(p, q, scale=False).apply(p)
    return float(np.sqrt(np.mean(np.sum((moved - q) ** 2, axis=1))))


def best_half_turn(model: MedialModel, reference: MedialModel, axes=("none", "spine")) -> tuple[MedialModel, str, dict]:
    """Of the re-indexings ``axes`` of ``model`` (:func:`half_turn`), the one closest to ``reference``
    after a rigid fit of hubs and spoke ends: ``(model, axis, residuals)``. The default ``("none", "spine")``
    tells a model stored with its layout turned about the long axis; ``"normal"`` and ``"across"`` cannot
    be told apart on objects nearly symmetric about their sheet normal.
    """
    from ..stats.medial import model_points

    diff = reference.same_structure(model)
    if diff is not None:
        raise ValueError(f"model does not correspond to reference: {diff}")
    target = model_points(reference)
    candidates = {axis: (model if axis == "none" else half_turn(model, axis)) for axis in axes}
    residuals = {axis: _rigid_residual(model_points(m.in_crest_order_of(reference)), target) for axis, m in candidates.items()}
    best = min(residuals, key=residuals.get)
    return candidates[best], best, residuals
