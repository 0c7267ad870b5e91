"""The global group tests (rotflow.stats.test_groups): the statistics against their textbook forms, uniform p-values
under exchangeable labels, a planted difference found, the seed, invariances and refusals."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st
from scipy import stats as sps

from rotflow import shapes
from rotflow.cli.cohort import distance_row
from rotflow.stats import GroupTest, test_groups
from rotflow.stats.distance import size


def _points_matrix(k, seed, dim=3):
    x = np.random.default_rng(seed).normal(size=(k, dim))
    return np.linalg.norm(x[:, None] - x[None, :], axis=-1)


def _pseudo_f_gower(d, labels):
    """Anderson (2001) as written: the Gower-centred matrix G, the hat matrix H of the group indicators,
    F = tr(HGH) / (a - 1) / (tr((I - H) G (I - H)) / (k - a))."""
    k = len(d)
    names = sorted(set(labels))
    x = np.array([[lab == g for g in names] for lab in labels], dtype=float)
    j = np.eye(k) - 1.0 / k
    g = j @ (-0.5 * d * d) @ j
    h = x @ np.linalg.inv(x.T @ x) @ x.T
    r = np.eye(k) - h
    a = len(names)
    return np.trace(h @ g @ h) / (a - 1) / (np.trace(r @ g @ r) / (k - a))


def _energy_direct(d, labels):
    """Szekely and Rizzo's k-sample energy statistic by its definition, one pair of groups at a time."""
    labels = np.asarray(labels)
    names = list(dict.fromkeys(labels.tolist()))
    total = 0.0
    for i, g in enumerate(names):
        for h in names[i + 1:]:
            a, b = labels == g, labels == h
            n, m = a.sum(), b.sum()
            total += n * m / (n + m) * (2 * d[np.ix_(a, b)].mean() - d[np.ix_(a, a)].mean() - d[np.ix_(b, b)].mean())
    return total


@pytest.mark.parametrize("sizes", [(5, 7), (4, 6, 5), (3, 3, 3, 4)])
def test_the_statistics_are_the_textbook_ones(sizes):
    k = sum(sizes)
    d = _points_matrix(k, seed=k)
    labels = np.repeat([f"g{i}" for i in range(len(sizes))], sizes)
    labels = labels[np.random.default_rng(1).permutation(k)]
    r = test_groups(d, labels, permutations=9, seed=0)
    assert r.value == pytest.approx(_pseudo_f_gower(d, labels.tolist()), rel=1e-12)
    assert r.energy == pytest.approx(_energy_direct(d, labels), rel=1e-12)
    assert r.statistic == "pseudo-F" and r.permutations == 9
    assert r.groups == {g: int((labels == g).sum()) for g in dict.fromkeys(labels.tolist())}


def test_the_p_values_are_exactly_those_of_a_loop_over_the_same_relabellings():
    """The vectorised blocks count the same relabellings a loop would (the generator's draws, in order)."""
    d = _points_matrix(14, seed=3)
    labels = np.array([0] * 6 + [1] * 8)
    n = 1500  # more than one block of permutations
    r = test_groups(d, labels, permutations=n, seed=11)
    rng = np.random.default_rng(11)
    perms = np.concatenate([rng.permuted(np.broadcast_to(labels, (m, 14)), axis=1) for m in (1024, n - 1024)])
    f = np.array([_pseudo_f_gower(d, p.tolist()) for p in perms])
    e = np.array([_energy_direct(d, p) for p in perms])
    assert r.p == (1 + np.count_nonzero(f >= r.value * (1 - 1e-9))) / (1 + n)
    assert r.energy_p == (1 + np.count_nonzero(e >= r.energy * (1 - 1e-9))) / (1 + n)


def test_exchangeable_labels_give_uniform_p_values():
    """One random distance matrix; 300 random splits into two groups, each tested with 199 relabellings: the
    p-values are uniform (Kolmogorov-Smirnov) and rejections at 0.05 near 5%."""
    d = _points_matrix(30, seed=7)
    rng = np.random.default_rng(2024)
    base = np.array(["a"] * 14 + ["b"] * 16)
    ps, es = [], []
    for i in range(300):
        r = test_groups(d, rng.permutation(base), permutations=199, seed=i)
        ps.append(r.p)
        es.append(r.energy_p)
    for p in (np.array(ps), np.array(es)):
        assert sps.kstest(p, "uniform").pvalue > 0.01
        assert 0.02 <= np.mean(p <= 0.05) <= 0.09


@pytest.mark.fuzz
def test_exchangeable_labels_give_uniform_p_values_long():
    """The long version (-m fuzz): 2000 splits of three groups of 40 points, 999 relabellings each."""
    d = _points_matrix(40, seed=8)
    rng = np.random.default_rng(99)
    base = np.repeat(["a", "b", "c"], [12, 13, 15])
    p = np.array([test_groups(d, rng.permutation(base), permutations=999, seed=i).p for i in range(2000)])
    assert sps.kstest(p, "uniform").pvalue > 0.01
    assert 0.04 <= np.mean(p <= 0.05) <= 0.06


def _curves(kind, count, seed):
    """Noisy ellipses, straight or bent (a bend is one rotational flow), turned and moved at random."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(count):
        c = shapes.ellipse(48, 2.0, 0.6) + rng.normal(scale=0.01, size=(48, 2))
        if kind == "bent":
            c = shapes.bend(c, 0.5)
        out.append(shapes.similarity_2d(c, angle=rng.uniform(-np.pi, np.pi), translation=rng.normal(size=2)))
    return np.stack(out)


def _flow_matrix(members):
    rho = size(members)
    k = len(members)
    d = np.zeros((k, k))
    for i in range(k - 1):
        d[i, i + 1:] = distance_row(members, i, kind="curve", closed=True, align="rigid", rho=rho)
    return d + d.T


def test_a_planted_difference_is_found_at_the_smallest_p():
    members = np.concatenate([_curves("straight", 8, 1), _curves("bent", 8, 2)])
    d = _flow_matrix(members)
    labels = ["straight"] * 8 + ["bent"] * 8
    r = test_groups(d, labels, permutations=499, seed=5)
    assert r.p == r.energy_p == 1 / 500
    assert r.value > 10
    # the same members split within their kinds: nothing to find
    mixed = ["x", "y"] * 4 + ["x", "y"] * 4
    assert test_groups(d, mixed, permutations=499, seed=5).p > 0.05


def test_the_seed_reproduces_the_result():
    d = _points_matrix(20, seed=4)
    labels = [0] * 9 + [1] * 11
    a = test_groups(d, labels, permutations=999, seed=123)
    assert test_groups(d, labels, permutations=999, seed=123) == a
    drawn = test_groups(d, labels, permutations=999)  # no seed: one is drawn and returned
    assert isinstance(drawn.seed, int) and test_groups(d, labels, permutations=999, seed=drawn.seed) == drawn
    assert isinstance(a, GroupTest) and a.seed == 123


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2**32 - 1), st.lists(st.integers(2, 6), min_size=2, max_size=4), st.integers(1, 60))
def test_relabelling_and_reordering_change_nothing_and_p_is_in_its_range(seed, sizes, permutations):
    k = sum(sizes)
    d = _points_matrix(k, seed=seed % 1000, dim=2)
    labels = np.repeat(np.arange(len(sizes)), sizes)
    r = test_groups(d, labels, permutations=permutations, seed=seed)
    renamed = test_groups(d, [f"group {len(sizes) - c}" for c in labels], permutations=permutations, seed=seed)
    order = np.random.default_rng(seed).permutation(k)
    moved = test_groups(d[np.ix_(order, order)], labels[order], permutations=permutations, seed=seed)
    for other in (renamed, moved):
        assert other.value == pytest.approx(r.value, rel=1e-9)
        assert other.energy == pytest.approx(r.energy, rel=1e-9, abs=1e-12)
    assert renamed.p == r.p and renamed.energy_p == r.energy_p  # the same codes, the same draws
    for p in (r.p, r.energy_p, moved.p, moved.energy_p):
        assert 1 / (1 + permutations) <= p <= 1
        assert (p * (1 + permutations)) == pytest.approx(round(p * (1 + permutations)))
    scaled = test_groups(3.5 * d, labels, permutations=permutations, seed=seed)  # a change of unit
    assert scaled.p == r.p and scaled.value == pytest.approx(r.value, rel=1e-9)


@pytest.mark.parametrize("labels, message", [
    (["a"] * 6, "every member is in group 'a'"),
    (["a"] * 5 + ["b"], "group 'b' has one member"),
    (["a"] * 5, "got 5 group labels for 6 members"),
])
def test_bad_groups_are_refused(labels, message):
    with pytest.raises(ValueError, match=message):
        test_groups(_points_matrix(6, 0), labels)


def test_bad_matrices_and_options_are_refused():
    d = _points_matrix(6, 0)
    g = [0, 0, 0, 1, 1, 1]
    bad = d.copy()
    bad[0, 1] += 1.0
    with pytest.raises(ValueError, match=r"not symmetric: \(0, 1\)"):
        test_groups(bad, g)
    with pytest.raises(ValueError, match="square"):
        test_groups(d[:5], g)
    diag = d + np.eye(6)
    with pytest.raises(ValueError, match="member 0 is at distance 1 from itself"):
        test_groups(diag, g)
    nan = d.copy()
    nan[2, 3] = nan[3, 2] = np.nan
    with pytest.raises(ValueError, match="non-finite entry at"):
        test_groups(nan, g)
    with pytest.raises(ValueError, match="negative distance"):
        test_groups(-d, g)
    with pytest.raises(ValueError, match="distance 0 from each other"):
        test_groups(np.zeros((6, 6)), g)
    for n in (0, 1.5, True):
        with pytest.raises(ValueError, match="permutations: expected an integer"):
            test_groups(d, g, permutations=n)
    with pytest.raises(ValueError, match="seed: expected a non-negative integer"):
        test_groups(d, g, seed=-1)


def test_groups_of_identical_members_give_an_infinite_f_at_the_floor():
    x = np.r_[np.zeros(6), np.ones(6)]
    d = np.abs(x[:, None] - x[None, :])
    r = test_groups(d, [0] * 6 + [1] * 6, permutations=99, seed=0)
    assert r.value == np.inf and r.p == 0.01
