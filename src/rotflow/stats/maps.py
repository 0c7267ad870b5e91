"""Where two groups differ: per-location tests on the members' tangent vectors at the pooled mean, and the test
of the groups' means.

A cohort's pooled mean (:func:`rotflow.stats.mean_shape`, :func:`rotflow.stats.mean_medial`) holds each member's
tangent vector there: its twist ``log(g_k M^-1)``, the initial velocity of the flow from the mean to the
member, in lengths as the modes scale it (:mod:`rotflow.stats.modes`). A *location* is a vertex (its 6
components ``(rho omega, omega x m + v)`` in 3D, 3 in 2D) or a spoke of a medial model (its hub's 6, the
spoke's direction log and log length ratio, and a crest spoke's offset: up to 13).

Per location the statistic is Pillai's trace ``V = tr(B T^-1)`` of the between-group scatter ``B`` over the
total scatter ``T`` of its rows; for two groups ``T^2 = (k - 2) V / (1 - V)`` is Hotelling's two-sample
statistic, and the two order every relabelling alike. ``T`` does not change under a relabelling, so the
rows are whitened once (``z = T^-1/2 (x - mean)``) and a relabelling's ``V`` is ``sum_g |sum_{i in g} z_i|^2
/ n_g``: one matrix product per group for a whole block of relabellings and every location. ``T`` gets a
ridge of :data:`RIDGE` times its mean eigenvalue (a pseudo-inverse where the rows span fewer dimensions
than they have: a spoke direction's log is 2D in 3 coordinates). The statistic is invariant to each
location's units (``rho`` does not matter). Per location: the permutation p-value, Benjamini-Hochberg's
q-value, and the family-wise p-value of the largest ``V`` over all locations (the max-statistic method).

The groups' means: each group's Fréchet mean of the aligned members' poses (with the frames the pooled mean
used), their flow distances (:func:`rotflow.stats.flow_distance`, :func:`rotflow.stats.medial_distance`) and
the per-location effect, the distance in lengths between a location's point in two groups' means (a
vertex; a spoke's end). The permutation test of the means compares the groups' mean tangent vectors at the
pooled mean: ``sum_g n_g |u_g - u|^2`` (for two groups ``|u_a - u_b|``, the first-order flow distance between
their means), cheap to relabel; the exact distance between the Fréchet means is reported beside it.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ..tolerances import TOL
from .permutations import (
    check_permutations,
    check_seed,
    label_codes,
    p_values,
    relabellings,
)

__all__ = ["VertexMaps", "MeansTest", "vertex_test", "benjamini_hochberg"]

#: The ridge added to each location's total scatter, as a fraction of its mean eigenvalue.
RIDGE = 1e-12
#: Entries of one relabelling product (relabellings x locations x components), ~64 MB of floats.
_ENTRIES = 1 << 23


class VertexMaps(NamedTuple):
    """Per-location results (:func:`vertex_test`; ``GroupTest.maps``): arrays over the locations.

    Examples
    --------
    >>> import numpy as np
    >>> rng = np.random.default_rng(0)
    >>> rows = rng.normal(size=(12, 5, 3))
    >>> rows[6:, 0] += 3.0  # location 0 differs between the groups
    >>> m = vertex_test(rows, ["a"] * 6 + ["b"] * 6, permutations=199, seed=1)
    >>> m.statistic, bool(m.p[0] == 1 / 200), m.significant.tolist()
    ('Hotelling T2', True, [True, False, False, False, False])
    """

    statistic: str  #: "Hotelling T2" (two groups) or "Pillai trace"
    values: np.ndarray  #: (L,) the statistic at each location
    p: np.ndarray  #: (L,) permutation p-values, (1 + #{V_perm >= V}) / (1 + N)
    q: np.ndarray  #: (L,) Benjamini-Hochberg q-values of p
    p_fwe: np.ndarray  #: (L,) family-wise p-values: (1 + #{max over locations of V_perm >= V}) / (1 + N)
    effect: np.ndarray  #: (L,) the size of the difference in lengths (see :func:`vertex_test`)
    significant: np.ndarray  #: (L,) bool: q <= fdr
    fdr: float  #: the false discovery rate the map is thresholded at
    locations: list | None = None  #: medial models: (spoke kind, atom) per location; None for vertices


class MeansTest(NamedTuple):
    """The test of the groups' means (``GroupTest.means``).

    Examples
    --------
    >>> r = MeansTest(0.5, 0.01, np.array([[0.0, 0.52], [0.52, 0.0]]), [None, None])
    >>> r.value, r.p
    (0.5, 0.01)
    """

    value: float  #: two groups: |u_a - u_b|, their mean tangent vectors' distance; more: sqrt(sum_g n_g |u_g - u|^2 / k)
    p: float  #: its permutation p-value, over the same relabellings as the global test
    distances: np.ndarray  #: (a, a) the exact flow (medial) distances between the groups' Fréchet means
    means: list  #: each group's mean: (points, frames) for shapes, a MedialModel for medial models


def benjamini_hochberg(p) -> np.ndarray:
    """Benjamini-Hochberg q-values of p-values ``(L,)``: ``min_{j >= i} p_(j) L / j``, capped at 1.

    Parameters
    ----------
    p : array_like, shape (L,)
        p-values.

    Returns
    -------
    ndarray, shape (L,)
        The q-values: a location is a discovery at false discovery rate Q when its q <= Q.

    Examples
    --------
    >>> benjamini_hochberg([0.01, 0.03, 0.02, 0.5]).tolist()
    [0.04, 0.04, 0.04, 0.5]
    """
    p = np.asarray(p, dtype=np.float64).reshape(-1)
    order = np.argsort(p, kind="stable")
    ranked = p[order] * len(p) / np.arange(1, len(p) + 1)
    q = np.empty_like(p)
    q[order] = np.minimum(np.minimum.accumulate(ranked[::-1])[::-1], 1.0)
    return q


def _whitened(rows) -> np.ndarray:
    """Each location's rows ``(k, L, c)`` centred and whitened by their total scatter (plus the ridge)."""
    x = rows - rows.mean(axis=0)
    t = np.einsum("klc,kld->lcd", x, x)
    values, vectors = np.linalg.eigh(t)
    c = rows.shape[2]
    mean_eig = np.trace(t, axis1=1, axis2=2) / c
    floor = np.finfo(float).tiny + RIDGE * mean_eig  # a location with no spread: z = 0, V = 0 under every labelling
    scale = 1.0 / np.sqrt(np.maximum(values, 0.0) + floor[:, None])
    return np.einsum("lcd,klc->kld", vectors * scale[:, None, :], x)  # (U diag(s))^T x, per location


class _Counter:
    """Counts, over blocks of relabellings, how often a between-group sum of squares reaches the observed one.

    ``z`` is ``(k, L, c)``: per relabelling the sum is ``sum_g |sum_{i in g} z_i|^2 / n_g`` at each of the ``L``
    locations (the rows centred, so the last group's sum is minus the others'). With ``family`` the largest
    sum over the locations of each relabelling is kept too.
    """

    def __init__(self, z, codes, counts, family: bool = False):
        self.k, self.locations, self.c = z.shape
        self.z = z.reshape(self.k, -1)
        self.counts = counts.astype(np.float64)
        self.observed = self.sums(codes[None, :])[0]
        self.tie = TOL.permutation_tie * max(float(self.observed.max()), float(np.square(z).sum() / self.k), np.finfo(float).tiny)
        self.reached = np.zeros(self.locations, dtype=np.int64)
        self.maxima = [] if family else None

    def sums(self, perm) -> np.ndarray:
        """The sums ``(m, L)`` of relabellings ``perm (m, k)``."""
        a = len(self.counts)
        out = np.zeros((len(perm), self.locations))
        for g in range(a if a > 2 else 1):
            s = (perm == g).astype(np.float64) @ self.z
            out += np.square(s).reshape(len(perm), self.locations, self.c).sum(axis=2) / self.counts[g]
        if a == 2:  # the second group's sum is minus the first's
            out *= 1.0 + self.counts[0] / self.counts[1]
        return out

    def update(self, perm) -> None:
        step = max(1, _ENTRIES // max(1, self.locations * self.c))
        for i in range(0, len(perm), step):
            v = self.sums(perm[i:i + step])
            self.reached += np.count_nonzero(v >= self.observed - self.tie, axis=0)
            if self.maxima is not None:
                self.maxima.append(v.max(axis=1))

    def family_reached(self) -> np.ndarray:
        """Per location, how many relabellings' largest sum reached its observed sum."""
        top = np.sort(np.concatenate(self.maxima))
        return len(top) - np.searchsorted(top, self.observed - self.tie, side="left")


def _rows(rows) -> np.ndarray:
    r = np.asarray(rows, dtype=np.float64)
    if r.ndim == 2:
        r = r[:, :, None]
    if r.ndim != 3 or r.shape[1] < 1 or r.shape[2] < 1:
        raise ValueError(f"rows: expected (k, locations, components), got shape {np.shape(rows)}")
    if not np.isfinite(r).all():
        raise ValueError("rows: expected finite values")
    return r


def _group_means(rows, codes, a) -> np.ndarray:
    return np.stack([rows[codes == g].mean(axis=0) for g in range(a)])


def _pairwise_largest(points) -> np.ndarray:
    """``(a, L, d)`` -> ``(L,)``: the largest distance between two groups' points at each location."""
    a = len(points)
    out = np.zeros(points.shape[1])
    for g in range(a):
        for h in range(g + 1, a):
            out = np.maximum(out, np.linalg.norm(points[g] - points[h], axis=-1))
    return out


class _MapTest:
    """A per-location test in progress: :func:`vertex_test`'s counter and what it reports."""

    def __init__(self, rows, codes, counts):
        self.codes, self.counts = codes, counts
        self.counter = _Counter(_whitened(rows), codes, counts, family=True)

    def result(self, permutations: int, fdr: float, effect, locations=None) -> VertexMaps:
        v = np.clip(self.counter.observed, 0.0, None)
        a, k = len(self.counts), len(self.codes)
        if a == 2:
            with np.errstate(divide="ignore"):
                values, name = np.where(v < 1.0, (k - 2) * v / np.maximum(1.0 - v, 0.0), np.inf), "Hotelling T2"
        else:
            values, name = v, "Pillai trace"
        p = p_values(self.counter.reached, permutations)
        q = benjamini_hochberg(p)
        return VertexMaps(name, values, p, q, p_values(self.counter.family_reached(), permutations), np.asarray(effect, dtype=np.float64),
                          q <= fdr, float(fdr), locations)


def check_fdr(fdr) -> float:
    """``fdr`` as a float in (0, 1); ValueError otherwise."""
    try:
        value = float(fdr)
    except (TypeError, ValueError):
        value = np.nan
    if isinstance(fdr, bool) or not 0.0 < value < 1.0:
        raise ValueError(f"fdr: expected a rate between 0 and 1, got {fdr!r}")
    return value


def vertex_test(rows, groups, *, permutations: int = 999, seed: int | None = None, fdr: float = 0.05,
                effect=None) -> VertexMaps:
    """Per-location two-sample (k-sample) tests of vectors, with permutation, FDR and family-wise p-values.

    Parameters
    ----------
    rows : array_like, shape (k, L, c) or (k, L)
        Each member's vector at each of ``L`` locations (``c`` components). rotflow's maps give the
        members' tangent vectors at the pooled mean (:func:`rotflow.stats.test_groups` with ``mean``);
        aligned coordinates give the Euclidean per-point Hotelling T² (ShapeWorks' group differences).
    groups : sequence, length k
        Each member's group label; two or more groups of at least two members.
    permutations : int
        Random relabellings (default 999).
    seed : int, optional
        Seed of ``numpy.random.default_rng`` (as :func:`rotflow.stats.test_groups`'s).
    fdr : float
        The false discovery rate of ``significant`` (default 0.05).
    effect : array_like, shape (L,), optional
        The size of the difference per location; by default the largest distance between two groups'
        mean vectors there (for coordinates: how far a point's group means are apart).

    Returns
    -------
    VertexMaps

    Notes
    -----
    The test has power where ``k - a`` (members less groups) is at least ``c``: with fewer members than
    components, the whitened rows span every direction and ``V`` is the same for every labelling.

    Examples
    --------
    >>> import numpy as np
    >>> rng = np.random.default_rng(3)
    >>> x = rng.normal(size=(40, 50, 3))
    >>> x[20:, :5, 2] += 2.0  # a bump at locations 0-4 in the second group
    >>> maps = vertex_test(x, [0] * 20 + [1] * 20, permutations=999, seed=0)
    >>> np.flatnonzero(maps.significant).tolist(), np.flatnonzero(maps.p_fwe <= 0.05).tolist()
    ([0, 1, 2, 3, 4], [0, 1, 2, 3, 4])
    """
    r = _rows(rows)
    codes, _, counts = label_codes(groups, r.shape[0])
    permutations, seed, fdr = check_permutations(permutations), check_seed(seed), check_fdr(fdr)
    test = _MapTest(r, codes, counts)
    for block in relabellings(codes, permutations, seed):
        test.counter.update(block)
    if effect is None:
        effect = _pairwise_largest(_group_means(r, codes, len(counts)))
    return test.result(permutations, fdr, effect)



def _medial_locations(model):
    """The columns of each spoke's components in a medial twist row: ``(L, 13)`` indices (-1 pads) and the
    (kind, atom) of each spoke: up and down spokes at every atom, then the crest spokes."""
    from .medial_twists import medial_parts

    n, ca = model.n_atoms, np.asarray(model.crest_atoms)
    parts = medial_parts(n, len(ca))
    col = lambda name, i, w: parts[name][0].start + w * i + np.arange(w)
    index, where = [], []
    for kind in ("up", "down"):
        for i in range(n):
            index.append(np.r_[col("omega", i, 3), col("velocity", i, 3), col(kind, i, 3), col(f"{kind}_log", i, 1), [-1] * 3])
            where.append((kind, i))
    for j, i in enumerate(ca):
        index.append(np.r_[col("omega", i, 3), col("velocity", i, 3), col("crest", j, 3), col("crest_log", j, 1),
                           col("offsets", j, 3)])
        where.append(("crest", int(i)))
    return np.array(index, dtype=np.intp), where


def location_rows(mean, rows) -> tuple[np.ndarray, list | None]:
    """The members' tangent rows ``(k, p)`` at ``mean`` (:func:`rotflow.stats.modes` scaling) per location:
    ``(k, L, c)`` and, for medial models, each spoke's (kind, atom)."""
    from .medial import MedialMean

    k = rows.shape[0]
    if isinstance(mean, MedialMean):
        index, where = _medial_locations(mean.model)
        return np.where(index >= 0, rows[:, np.maximum(index, 0)], 0.0), where
    n = len(mean.points)
    return rows.reshape(k, n, -1), None


def location_points(shape) -> np.ndarray:
    """The points ``(L, d)`` of a shape's locations: its vertices, or a medial model's spoke ends (up, down, crest)."""
    if isinstance(shape, tuple):
        return np.asarray(shape[0])
    from ..medial.boundary import boundary_points

    return boundary_points(shape)  # the spokes' ends in the locations' order


def group_means(mean, codes, a: int, *, tol: float = 1e-10, max_iter: int = 100) -> list:
    """Each group's Fréchet mean of the pooled mean's aligned members: ``(points, frames)`` of the members' poses
    with the frames the pooled mean used, or the mean MedialModel (not re-aligned: the members stay where the
    pooled alignment put them)."""
    from .medial import MedialMean, mean_medial
    from .poses import frechet_mean

    out = []
    for g in range(a):
        at = np.flatnonzero(codes == g)
        if isinstance(mean, MedialMean):
            out.append(mean_medial([mean.members[i] for i in at], tol=max(tol, 1e-12), max_iter=max_iter).model)
        else:
            out.append(frechet_mean(mean.members[at], mean.member_frames[at], tol=tol, max_iter=max_iter,
                                    start=(mean.points, mean.frames)))
    return out


def means_distances(means, rho: float) -> np.ndarray:
    """The ``(a, a)`` flow (medial) distances between the groups' means, at the length scale ``rho``."""
    from .distance import flow_distance
    from .medial_twists import medial_distance

    a = len(means)
    d = np.zeros((a, a))
    for g in range(a):
        for h in range(g + 1, a):
            if isinstance(means[g], tuple):
                d[g, h] = flow_distance(*means[g], *means[h], rho=rho)
            else:
                d[g, h] = medial_distance(means[g], means[h], rho)
    return d + d.T


class _MeansTest:
    """The test of the means in progress: the between-group sum of squares of the mean's tangent rows."""

    def __init__(self, rows, codes, counts):
        self.counts, self.k = counts, len(codes)
        x = rows - rows.mean(axis=0)
        self.counter = _Counter(x[:, None, :], codes, counts)

    def result(self, permutations: int, means, rho: float) -> MeansTest:
        b = float(self.counter.observed[0])
        n = self.counts.astype(np.float64)
        value = np.sqrt(b * self.k / (n[0] * n[1])) if len(n) == 2 else np.sqrt(b / self.k)
        return MeansTest(float(value), float(p_values(self.counter.reached[0], permutations)), means_distances(means, rho), means)
