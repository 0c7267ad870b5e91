"""Global group tests on a matrix of flow distances: PERMANOVA's pseudo-F and the energy statistic.

Both statistics are sums of the distance matrix over blocks of members: with ``X`` the ``(k, a)``
indicator matrix of the labels, ``X^T D^2 X`` holds every group's within and between sums of squared
distances and ``X^T D X`` those of the distances. A permutation only changes ``X``, so every
permutation costs two matrix products and the permutations are evaluated together, in blocks of
:data:`_BLOCK` (no Python loop per permutation). The headline p-value is the pseudo-F's
(docs/statistics.md, *Group tests (global)*, says why); the energy statistic is reported beside it.
"""

from __future__ import annotations

import numbers
from typing import NamedTuple

import numpy as np

from ..tolerances import TOL

__all__ = ["GroupTest", "test_groups"]

#: Permutations evaluated together (memory: two arrays of block x k x groups floats).
_BLOCK = 1024
#: The most permutations one test draws.
MAX_PERMUTATIONS = 10**7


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


def _check(distance, groups):
    """The matrix as floats, the labels as codes 0..a-1 and the groups' labels and counts; ValueError naming the fault."""
    d = np.asarray(distance, dtype=np.float64)
    if d.ndim != 2 or d.shape[0] != d.shape[1]:
        raise ValueError(f"the distance matrix must be square (k x k), got shape {d.shape}")
    k = d.shape[0]
    labels = list(groups)
    if len(labels) != k:
        raise ValueError(f"got {len(labels)} group labels for a {k} x {k} distance matrix; give one per member")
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
    names = list(dict.fromkeys(labels))
    code = {g: c for c, g in enumerate(names)}
    codes = np.array([code[g] for g in labels], dtype=np.intp)
    counts = np.bincount(codes, minlength=len(names))
    if len(names) < 2:
        raise ValueError(f"every member is in group {names[0]!r}; a test needs two or more groups" if names
                         else "no members; a test needs two or more groups of at least two members")
    small = [g for g, n in zip(names, counts) if n < 2]
    if small:
        raise ValueError(f"group {small[0]!r} has one member; each group needs at least two")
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


def test_groups(distance, groups, *, permutations: int = 999, seed: int | None = None) -> GroupTest:
    """Do the groups differ? PERMANOVA's pseudo-F and the energy statistic, with permutation p-values.

    PERMANOVA (Anderson 2001): with ``SS_T = (1/k) sum_{i<j} d_ij^2`` (the trace of the Gower-centred
    matrix ``-J D^2 J / 2``) and ``SS_W = sum_g (1/n_g) sum_{i<j in g} d_ij^2``, the pseudo-F is
    ``(SS_A / (a - 1)) / (SS_W / (k - a))`` with ``SS_A = SS_T - SS_W`` and ``a`` groups. The energy
    statistic (Szekely and Rizzo 2004) is ``sum_{g<h} n_g n_h / (n_g + n_h) (2 M_gh - M_gg - M_hh)``,
    ``M_gh`` the mean distance between the members of ``g`` and ``h`` (zero diagonal included). Both are
    compared with the same ``permutations`` random relabellings (the group sizes kept); a p-value is
    ``(1 + #{permuted >= observed}) / (1 + permutations)``, so never 0 and at least ``1 / (1 + permutations)``.

    Parameters
    ----------
    distance : array_like, shape (k, k)
        Symmetric, non-negative distances with a zero diagonal (e.g. flow distances: ``rotflow distances``).
    groups : sequence, length k
        Each member's group label (any hashable); two or more groups, each of at least two members.
    permutations : int
        The number of random relabellings (default 999; 1 to 10^7).
    seed : int, optional
        The seed of ``numpy.random.default_rng``; the same seed, matrix and labels give the same result.
        Without one a seed is drawn and returned in the result, so any run can be repeated.

    Returns
    -------
    GroupTest
        ``statistic`` ("pseudo-F"), ``value``, ``p`` (the headline p), ``permutations``, ``groups`` (label:
        count), ``energy``, ``energy_p`` and ``seed``.

    Raises
    ------
    ValueError
        A matrix that is not square, symmetric, finite and non-negative with a zero diagonal, labels of the
        wrong length, a single group, a group of one member, or all members at distance 0.

    Examples
    --------
    >>> import numpy as np
    >>> x = np.r_[np.zeros(10), np.full(10, 5.0)] + np.arange(20) * 0.1  # two clusters on a line
    >>> d = np.abs(x[:, None] - x[None, :])
    >>> r = test_groups(d, ["a"] * 10 + ["b"] * 10, permutations=99, seed=1)
    >>> r.statistic, r.p, r.groups  # no relabelling of the 99 separates them as well: p = 1 / (1 + 99)
    ('pseudo-F', 0.01, {'a': 10, 'b': 10})
    """
    d, codes, names, counts = _check(distance, groups)
    if isinstance(permutations, bool) or not isinstance(permutations, numbers.Integral) \
            or not 1 <= permutations <= MAX_PERMUTATIONS:
        raise ValueError(f"permutations: expected an integer from 1 to {MAX_PERMUTATIONS}, got {permutations!r}")
    permutations = int(permutations)
    if seed is None:
        seed = int(np.random.SeedSequence().entropy)
    elif isinstance(seed, bool) or not isinstance(seed, numbers.Integral) or seed < 0:
        raise ValueError(f"seed: expected a non-negative integer, got {seed!r}")
    seed = int(seed)
    k, a = len(codes), len(names)
    d2 = d * d
    ss_total = d2.sum() / (2.0 * k)
    ss_w, energy = (float(v[0]) for v in _statistics(d, d2, codes[None, :], counts))
    rng = np.random.default_rng(seed)
    reach_f = reach_e = 0
    tie_f = TOL.permutation_tie * ss_total
    tie_e = TOL.permutation_tie * k * float(d.mean())
    done = 0
    while done < permutations:
        m = min(_BLOCK, permutations - done)
        perm = rng.permuted(np.broadcast_to(codes, (m, k)), axis=1)
        w, e = _statistics(d, d2, perm, counts)
        reach_f += int(np.count_nonzero(w <= ss_w + tie_f))  # F falls as SS_W grows (SS_T is fixed): compare SS_W
        reach_e += int(np.count_nonzero(e >= energy - tie_e))
        done += m
    ss_a = ss_total - ss_w
    f = np.inf if ss_w <= tie_f else (ss_a / (a - 1)) / (ss_w / (k - a))
    return GroupTest("pseudo-F", float(f), (1 + reach_f) / (1 + permutations), permutations,
                     {g: int(n) for g, n in zip(names, counts)}, float(energy), (1 + reach_e) / (1 + permutations), seed)


test_groups.__test__ = False  # its name starts with "test": pytest must not collect it where a test module imports it
