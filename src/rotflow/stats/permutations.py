"""Random relabellings of a cohort's members, shared by every group test (:mod:`.groups`, :mod:`.maps`).

The labels become codes ``0..a-1`` (groups in order of first appearance); the relabellings are drawn
by ``numpy.random.default_rng(seed).permuted`` in blocks of :data:`BLOCK` rows, each a permutation of
the codes (the group sizes kept). Every test of one call sees the same relabellings, and the same seed
draws the same ones. A p-value is ``(1 + #{permuted >= observed}) / (1 + N)``: never 0.
"""

from __future__ import annotations

import numbers

import numpy as np

__all__ = ["relabellings"]  # the rest is the group tests' plumbing

#: Relabellings drawn and evaluated together.
BLOCK = 1024
#: The most permutations one test draws.
MAX_PERMUTATIONS = 10**7


def label_codes(groups, k: int) -> tuple[np.ndarray, list, np.ndarray]:
    """The labels of ``k`` members as codes ``(k,)``, the groups' labels in order of first appearance and their
    counts; ValueError unless there are two or more groups of at least two members.

    Examples
    --------
    >>> codes, names, counts = label_codes(["b", "a", "b", "a"], 4)
    >>> codes.tolist(), names, counts.tolist()
    ([0, 1, 0, 1], ['b', 'a'], [2, 2])
    """
    labels = list(groups)
    if len(labels) != k:
        raise ValueError(f"got {len(labels)} group labels for {k} members; give one per member")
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
    return codes, names, counts


def check_permutations(permutations) -> int:
    """``permutations`` as an int from 1 to :data:`MAX_PERMUTATIONS`; ValueError otherwise."""
    if isinstance(permutations, bool) or not isinstance(permutations, numbers.Integral) \
            or not 1 <= permutations <= MAX_PERMUTATIONS:
        raise ValueError(f"permutations: expected an integer from 1 to {MAX_PERMUTATIONS}, got {permutations!r}")
    return int(permutations)


def check_seed(seed) -> int:
    """``seed`` as a non-negative int, or a fresh one drawn from the operating system when it is None."""
    if seed is None:
        return int(np.random.SeedSequence().entropy)
    if isinstance(seed, bool) or not isinstance(seed, numbers.Integral) or seed < 0:
        raise ValueError(f"seed: expected a non-negative integer, got {seed!r}")
    return int(seed)


def relabellings(codes, permutations: int, seed: int):
    """Yield blocks ``(m, k)`` of random permutations of ``codes``, :data:`BLOCK` rows at a time, ``permutations`` in all.

    Parameters
    ----------
    codes : ndarray of int, shape (k,)
        The members' group codes.
    permutations : int
        How many relabellings in all.
    seed : int
        The seed of ``numpy.random.default_rng``: the same seed draws the same relabellings.

    Yields
    ------
    ndarray of int, shape (m, k)
        Each row a permutation of ``codes``.

    Examples
    --------
    >>> blocks = list(relabellings(np.array([0, 0, 1, 1]), 3, seed=0))
    >>> [b.shape for b in blocks], [sorted(row) for row in blocks[0].tolist()]
    ([(3, 4)], [[0, 0, 1, 1], [0, 0, 1, 1], [0, 0, 1, 1]])
    """
    rng = np.random.default_rng(seed)
    k = len(codes)
    done = 0
    while done < permutations:
        m = min(BLOCK, permutations - done)
        yield rng.permuted(np.broadcast_to(codes, (m, k)), axis=1)
        done += m


def p_values(reached, permutations: int):
    """``(1 + reached) / (1 + permutations)``, element-wise (``reached``: how many relabellings reached the observed)."""
    return (1.0 + np.asarray(reached, dtype=np.float64)) / (1.0 + permutations)
