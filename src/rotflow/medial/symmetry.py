"""The half-turn symmetries of the radial layout: re-indexing a model whose labels are turned.

A radial model (``grid = (L, S)``, :mod:`.model`) has lines ``l = 0 .. L - 1`` radiating from a spine
whose ends are lines ``0`` and ``L / 2``; lines ``l`` and ``L - l`` share their spine point. For the
ellipsoidal s-reps of shanapy's ``Initializer`` (line ``l`` at the angle ``pi - 2 pi l / L`` around the
skeletal ellipse, up spokes to ``+z`` of the ellipse's frame, down spokes to ``-z``) the three half
turns of the layout's own axes permute its labels:

* ``"spine"`` (about the spine, the long axis): ``(x, y, z) -> (x, -y, -z)``, so line ``l -> L - l``
  (mod L), the step unchanged, up spokes <-> down spokes, crest spoke ``l -> L - l``;
* ``"across"`` (about the sheet's short axis): ``(x, y, z) -> (-x, y, -z)``, line ``l -> L/2 - l``,
  up <-> down;
* ``"normal"`` (about the sheet's normal): ``(x, y, z) -> (-x, -y, z)``, line ``l -> l + L/2``, up and
  down kept.

shanapy orients its s-rep by eigenvectors of the object's points, whose signs are arbitrary, so a
cohort's files can hold the same object with the layout turned by one of these: its atom ``i`` then
sits where another atom sits, which no rigid alignment undoes (unless the object itself is symmetric
under that half turn: then turning it back is as good). :func:`half_turn` re-indexes such a
model (its geometry is unchanged, its labels permuted); :func:`best_half_turn` picks the re-indexing
that fits a reference best after a rigid alignment.
"""

from __future__ import annotations

import numpy as np

from .model import MedialModel

__all__ = ["HALF_TURNS", "half_turn", "half_turn_atoms", "best_half_turn"]

#: the layout's half turns (see the module); "none" is the identity
HALF_TURNS = ("none", "spine", "across", "normal")


def half_turn_atoms(model: MedialModel, axis: str) -> tuple[np.ndarray, bool]:
    """The atom permutation of a half turn of a radial layout, and whether it swaps up and down.

    Parameters
    ----------
    model : MedialModel
        A radial model.
    axis : {"none", "spine", "across", "normal"}
        The layout's axis turned about (see the module).

    Returns
    -------
    source : ndarray of int, shape (n,)
        The re-indexed model's atom ``a`` is the given model's atom ``source[a]``; an involution.
    swap : bool
        Whether up and down spokes exchange.

    Raises
    ------
    ValueError
        A lattice model, an unknown axis, or ``"across"`` / ``"normal"`` with an odd number of lines.

    Examples
    --------
    >>> from rotflow.medial import ellipsoid_model
    >>> from rotflow.medial.resample import lattice_to_radial
    >>> m = lattice_to_radial(ellipsoid_model(3, 7))  # 16 lines of 3 atoms
    >>> source, swap = half_turn_atoms(m, "spine")
    >>> source[:9].tolist(), swap  # line 0 stays, line 1 <- line 15, line 2 <- line 14
    ([0, 1, 2, 45, 46, 47, 42, 43, 44], True)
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
    """The model re-indexed by a half turn of its layout: the same geometry, its labels permuted.

    Atom ``a`` of the result is atom ``source[a]`` of ``model`` (:func:`half_turn_atoms`), with its
    up and down spokes exchanged for ``"spine"`` and ``"across"``; the crest spoke at atom ``c`` is
    the one at ``source[c]``. The crest atoms (and their order), ``grid``, ``layout`` and ``meta``
    are kept. Applying the same half turn twice gives ``model`` back exactly.

    Parameters
    ----------
    model : MedialModel
        A radial model whose crest atoms are the lines' last points (as every radial model rotflow
        reads has).
    axis : {"spine", "across", "normal", "none"}
        The layout's axis (see the module); ``"spine"``, the long axis, by default.

    Returns
    -------
    MedialModel
        A new model.

    Raises
    ------
    ValueError
        As :func:`half_turn_atoms`, or when a crest atom's image carries no crest spoke.

    Examples
    --------
    A model turned by half a turn about its long (x) axis is, re-indexed, the model itself:

    >>> import numpy as np
    >>> from rotflow.medial import ellipsoid_model
    >>> from rotflow.medial.resample import lattice_to_radial
    >>> m = lattice_to_radial(ellipsoid_model(3, 7))
    >>> turned = m.transformed(np.diag([1.0, -1.0, -1.0]))
    >>> back = half_turn(turned, "spine")
    >>> bool(np.allclose(back.hubs, m.hubs, atol=1e-12)), bool(np.allclose(back.up_ends(), m.up_ends(), atol=1e-12))
    (True, True)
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
    """Of the given re-indexings of ``model``, the one closest to ``reference`` after a rigid fit.

    Each candidate (:func:`half_turn`) is fitted to ``reference`` by the rotation and translation
    that minimise the root mean square distance of hubs and up, down and crest spoke ends
    (:func:`rotflow.stats.medial.model_points`; :func:`rotflow.fit.fit_similarity` without scale), and the one with the smallest residual
    is returned (the first of equal ones, in the order given). The default candidates, ``"none"`` and ``"spine"``, tell a model stored with its
    layout turned about the long axis from one stored as the reference is; ``"normal"`` and
    ``"across"`` are the other two, but an object nearly symmetric under the half turn about its
    sheet normal (an ellipsoid, a twisted one) fits about equally well either way, so the residual
    does not decide between them.

    Parameters
    ----------
    model, reference : MedialModel
        Radial models of one structure.
    axes : sequence of str
        The candidates, from :data:`HALF_TURNS`.

    Returns
    -------
    model : MedialModel
        The best re-indexing (``model`` itself for ``"none"``).
    axis : str
        Its axis.
    residuals : dict
        Each candidate's residual (a length).

    Raises
    ------
    ValueError
        As :func:`half_turn`, or when the models do not correspond.

    Examples
    --------
    >>> import numpy as np
    >>> from rotflow.medial import bend_model, ellipsoid_model
    >>> from rotflow.medial.resample import lattice_to_radial
    >>> m = lattice_to_radial(bend_model(ellipsoid_model(3, 7), 0.2))  # bent: not symmetric about its spine
    >>> stored = half_turn(m, "spine").transformed(np.eye(3), (5.0, 0.0, 0.0))  # labels turned, then moved
    >>> found, axis, residuals = best_half_turn(stored, m)
    >>> axis, round(residuals["spine"], 9), residuals["none"] > 0.1
    ('spine', 0.0, True)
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
