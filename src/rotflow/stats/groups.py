"""Global group tests on a matrix of flow distances: PERMANOVA's pseudo-F and the energy statistic.

Both statistics are sums of the distance matrix over blocks of members: with ``X`` the ``(k, a)``
indicator matrix of the labels, ``X^T D^2 X`` holds every group's within and between sums of squared
distances and ``X^T D X`` those of the distances. A permutation only changes ``X``, so every
permutation costs two matrix products and the permutations are evaluated together, in blocks of
:data:`_BLOCK` (no Python loop per permutation). The headline p-value is the pseudo-F's
(docs/statistics.md, *Group tests (global)*, says why); the energy statistic is reported beside it.
Given the pooled mean, the same relabellings also test the groups' means and every location
(:mod:`.maps`).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ..tolerances import TOL
from .maps import (
    MeansTest,
    VertexMaps,
    _MapTest,
    _MeansTest,
    _pairwise_largest,
    check_fdr,
    group_means,
    location_points,
    location_rows,
)
from .permutations import (
    MAX_PERMUTATIONS,
    check_permutations,
    check_seed,
    label_codes,
    p_values,
    relabellings,
)

__all__ = ["GroupTest", "test_groups", "MAX_PERMUTATIONS"]


class GroupTest(NamedTuple):
    """The result of :func:`test_groups`: the headline statistic, its p-value, and the energy statistic's.

    Examples
    --------
    >>> r = GroupTest("pseudo-F", 2.0, 0.5, 9, {"a": 2, "b": 2}, 1.0, 0.6, 0)
    >>> r.statistic, r.p
    ('pseudo-F', 0.5)
    """

    statistic: str  #: the headline statistic's name, "pseudo-F"
    value: float  #: PERMANOVA's pseudo-F of the labels as given (inf when every group's members are at distance 0;
    #: negative only for distances no Euclidean configuration has)
    p: float  #: its permutation p-value, (1 + #{F_perm >= F}) / (1 + permutations): the headline p
    permutations: int  #: the number of random relabellings drawn
    groups: dict  #: each group's label and member count, in order of first appearance
    energy: float  #: the energy statistic (Szekely and Rizzo's k-sample E, summed over pairs of groups)
    energy_p: float  #: its permutation p-value, from the same relabellings
    seed: int  #: the seed of numpy's default_rng that reproduces the relabellings (drawn when none was given)
    means: MeansTest | None = None  #: the test of the groups' means (with ``mean``)
    maps: VertexMaps | None = None  #: the per-vertex (per-spoke) maps (with ``mean``)


def _check(distance, groups):
    """The matrix as floats, the labels as codes 0..a-1 and the groups' labels and counts; ValueError naming the fault."""
    d = np.asarray(distance, dtype=np.float64)
    if d.ndim != 2 or d.shape[0] != d.shape[1]:
        raise ValueError(f"the distance matrix must be square (k x k), got shape {d.shape}")
    k = d.shape[0]
    codes, names, counts = label_codes(groups, k)
    if not np.isfinite(d).all():
        bad = np.argwhere(~np.isfinite(d))[0]
        raise ValueError(f"the distance matrix holds a non-finite entry at ({bad[0]}, {bad[1]})")
    if (d < 0).any():
        bad = np.argwhere(d < 0)[0]
        raise ValueError(f"the distance matrix holds a negative distance at ({bad[0]}, {bad[1]}): {d[bad[0], bad[1]]:.6g}")
    scale = float(d.max()) if k else 0.0
    if (np.abs(np.diag(d)) > TOL.symmetric_matrix * scale).any():
        i = int(np.argmax(np.abs(np.diag(d))))
        raise ValueError(f"member {i} is at distance {d[i, i]:.6g} from itself; the diagonal must be zero")
    asym = np.abs(d - d.T)
    if (asym > TOL.symmetric_matrix * scale).any():
        i, j = np.unravel_index(int(np.argmax(asym)), asym.shape)
        raise ValueError(f"the distance matrix is not symmetric: ({i}, {j}) is {d[i, j]:.17g}, ({j}, {i}) is {d[j, i]:.17g}")
    d = 0.5 * (d + d.T)
    np.fill_diagonal(d, 0.0)
    if not d.any():
        raise ValueError(f"all {k} members are at distance 0 from each other: there is no difference to test")
    return d, codes, names, counts


def _block_sums(matrix, codes, a):
    """``X^T M X`` for each row of ``codes`` (permutations x k), X the one-hot labels: (permutations, a, a)."""
    p, k = codes.shape
    x = np.zeros((p, k, a))
    np.put_along_axis(x, codes[:, :, None], 1.0, axis=2)
    return np.swapaxes(x, 1, 2) @ (matrix @ x)


def _statistics(d, d2, codes, counts):
    """Per row of ``codes``: the within-group sum of squares (PERMANOVA's SS_W) and the energy statistic."""
    a = len(counts)
    n = counts.astype(np.float64)
    s2 = _block_sums(d2, codes, a)
    ss_within = np.einsum("pgg->p", s2 / (2.0 * n)[None, :, None])  # sum_g (1/n_g) sum_{i<j in g} d_ij^2
    m = _block_sums(d, codes, a) / np.outer(n, n)  # the mean distance of each pair of blocks (V-statistics)
    within = np.einsum("pgg->pg", m)
    g, h = np.triu_indices(a, 1)
    energy = ((n[g] * n[h] / (n[g] + n[h]))[None, :] * (2.0 * m[:, g, h] - within[:, g] - within[:, h])).sum(axis=1)
    return ss_within, energy


def member_distances(mean) -> np.ndarray:
    """The ``(k, k)`` flow (medial) distances between the pooled mean's aligned members, at its length scale
    (one alignment for all: each member as the pooled mean placed it)."""
    from .distance import distance_from_lengths, path_lengths
    from .medial import MedialMean
    from .medial_twists import medial_distance
    from .modes import _default_rho

    rho = _default_rho(mean)
    k = len(mean.members)
    d = np.zeros((k, k))
    for i in range(k - 1):
        if isinstance(mean, MedialMean):
            d[i, i + 1:] = [medial_distance(mean.members[i], mean.members[j], rho) for j in range(i + 1, k)]
        else:
            lengths, angles = path_lengths(mean.members[i], mean.member_frames[i], mean.members[i + 1:], mean.member_frames[i + 1:])
            d[i, i + 1:] = [distance_from_lengths(ln, an, rho) for ln, an in zip(lengths, angles)]
    return d + d.T


def _mean_tests(mean, codes, counts):
    """The tests of the means and of the locations for a pooled ``mean``: their counters, rows and scale."""
    from .modes import _default_rho, _rows

    if len(mean.members) != len(codes):
        raise ValueError(f"mean: it is the mean of {len(mean.members)} members, the labels name {len(codes)}")
    w = np.asarray(mean.weights, dtype=np.float64)
    if np.ptp(w) > 1e-12 * w.max():
        raise ValueError("mean: a group test needs the unweighted mean of the members (weighted members are not exchangeable)")
    rho = _default_rho(mean)
    rows = _rows(mean, rho).rows
    where_rows, where = location_rows(mean, rows)
    return _MeansTest(rows, codes, counts), _MapTest(where_rows, codes, counts), where, rho


def test_groups(distance, groups, *, mean=None, fdr: float = 0.05, permutations: int = 999,
                seed: int | None = None, progress=None) -> GroupTest:
    """Do the groups differ, and where? PERMANOVA's pseudo-F and the energy statistic, with permutation p-values;
    with the pooled mean, the test of the groups' means and per-vertex (per-spoke) maps.

    PERMANOVA (Anderson 2001): with ``SS_T = (1/k) sum_{i<j} d_ij^2`` (the trace of the Gower-centred
    matrix ``-J D^2 J / 2``) and ``SS_W = sum_g (1/n_g) sum_{i<j in g} d_ij^2``, the pseudo-F is
    ``(SS_A / (a - 1)) / (SS_W / (k - a))`` with ``SS_A = SS_T - SS_W`` and ``a`` groups. The energy
    statistic (Szekely and Rizzo 2004) is ``sum_{g<h} n_g n_h / (n_g + n_h) (2 M_gh - M_gg - M_hh)``,
    ``M_gh`` the mean distance between the members of ``g`` and ``h`` (zero diagonal included). Both are
    compared with the same ``permutations`` random relabellings (the group sizes kept); a p-value is
    ``(1 + #{permuted >= observed}) / (1 + permutations)``, so never 0 and at least ``1 / (1 + permutations)``.
    With ``mean``, the same relabellings test the groups' mean tangent vectors and every location
    (:mod:`rotflow.stats.maps`).

    Parameters
    ----------
    distance : array_like, shape (k, k), or None
        Symmetric, non-negative distances with a zero diagonal (e.g. flow distances: ``rotflow distances``).
        None with ``mean``: the flow (medial) distances of the members as the pooled mean aligned them.
    groups : sequence, length k
        Each member's group label (any hashable); two or more groups, each of at least two members.
    mean : ShapeMean or MedialMean, optional
        The unweighted mean of all k members (:func:`rotflow.stats.mean_shape`, :func:`rotflow.stats.mean_medial`),
        in the order of ``groups``: adds ``means`` and ``maps`` to the result.
    fdr : float
        The false discovery rate at which the maps' ``significant`` is thresholded (default 0.05).
    permutations : int
        The number of random relabellings (default 999; 1 to 10^7).
    seed : int, optional
        The seed of ``numpy.random.default_rng``; the same seed, matrix and labels give the same result.
        Without one a seed is drawn and returned in the result, so any run can be repeated.
    progress : callable, optional
        Called with the number of relabellings of each block once it is evaluated (a progress bar's update).

    Returns
    -------
    GroupTest
        ``statistic`` ("pseudo-F"), ``value``, ``p`` (the headline p), ``permutations``, ``groups`` (label:
        count), ``energy``, ``energy_p``, ``seed``, and with ``mean``, ``means`` and ``maps``.

    Raises
    ------
    ValueError
        A matrix that is not square, symmetric, finite and non-negative with a zero diagonal, labels of the
        wrong length, a single group, a group of one member, all members at distance 0, or a mean of
        other or weighted members.

    Examples
    --------
    >>> import numpy as np
    >>> x = np.r_[np.zeros(10), np.full(10, 5.0)] + np.arange(20) * 0.1  # two clusters on a line
    >>> d = np.abs(x[:, None] - x[None, :])
    >>> r = test_groups(d, ["a"] * 10 + ["b"] * 10, permutations=99, seed=1)
    >>> r.statistic, r.p, r.groups  # no relabelling of the 99 separates them as well: p = 1 / (1 + 99)
    ('pseudo-F', 0.01, {'a': 10, 'b': 10})

    Meshes, without files: the pooled mean gives the distances, the means and the maps.

    >>> from rotflow import shapes
    >>> from rotflow.stats import mean_shape
    >>> p, f = shapes.icosphere(1)
    >>> rng = np.random.default_rng(0)
    >>> members = np.stack([p * (1.0 + 0.05 * rng.normal()) + 0.01 * rng.normal(size=p.shape) for _ in range(12)])
    >>> members[6:, :3] *= 1.3  # three vertices pushed out in the second group
    >>> r = test_groups(None, [0] * 6 + [1] * 6, mean=mean_shape(members, faces=f, align="rigid"), permutations=199, seed=0)
    >>> r.maps.statistic, sorted(np.flatnonzero(r.maps.significant).tolist())[:3]
    ('Hotelling T2', [0, 1, 2])
    """
    fdr = check_fdr(fdr)
    if distance is None:
        if mean is None:
            raise ValueError("distance: give the distance matrix, or None with the pooled mean (mean=)")
        distance = member_distances(mean)
    d, codes, names, counts = _check(distance, groups)
    permutations, seed = check_permutations(permutations), check_seed(seed)
    extra = _mean_tests(mean, codes, counts) if mean is not None else None
    k, a = len(codes), len(names)
    d2 = d * d
    ss_total = d2.sum() / (2.0 * k)
    ss_w, energy = (float(v[0]) for v in _statistics(d, d2, codes[None, :], counts))
    reach_f = reach_e = 0
    tie_f = TOL.permutation_tie * ss_total
    tie_e = TOL.permutation_tie * k * float(d.mean())
    for perm in relabellings(codes, permutations, seed):
        w, e = _statistics(d, d2, perm, counts)
        reach_f += int(np.count_nonzero(w <= ss_w + tie_f))  # F falls as SS_W grows (SS_T is fixed): compare SS_W
        reach_e += int(np.count_nonzero(e >= energy - tie_e))
        if extra is not None:
            extra[0].counter.update(perm)
            extra[1].counter.update(perm)
        if progress is not None:
            progress(len(perm))
    ss_a = ss_total - ss_w
    f = np.inf if ss_w <= tie_f else (ss_a / (a - 1)) / (ss_w / (k - a))
    means = maps = None
    if extra is not None:
        means_test, map_test, where, rho = extra
        group = group_means(mean, codes, a)
        means = means_test.result(permutations, group, rho)
        maps = map_test.result(permutations, fdr, _pairwise_largest(np.stack([location_points(g) for g in group])), where)
    return GroupTest("pseudo-F", float(f), float(p_values(reach_f, permutations)), permutations,
                     {g: int(n) for g, n in zip(names, counts)}, float(energy), float(p_values(reach_e, permutations)), seed,
                     means, maps)


test_groups.__test__ = False  # its name starts with "test": pytest must not collect it where a test module imports it
