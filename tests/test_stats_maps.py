"""Per-location group maps and the test of the means (rotflow.stats.maps, test_groups(mean=...)): the statistics
against their textbook forms, the counts against a loop over the same relabellings, uniform p-values and a
family-wise error near 5% under exchangeable labels, planted differences found where they are, the seed, and
refusals."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import stats as sps
from scipy.spatial.transform import Rotation

from rotflow import shapes
from rotflow.medial import bend_model, ellipsoid_model
from rotflow.stats import mean_medial, mean_shape, test_groups
from rotflow.stats.maps import benjamini_hochberg, vertex_test
from rotflow.stats.permutations import relabellings


def _hotelling(x, labels):
    """Two-sample Hotelling T2 with the pooled covariance, per location: x (k, L, c)."""
    a, b = x[labels == 0], x[labels == 1]
    na, nb = len(a), len(b)
    out = []
    for i in range(x.shape[1]):
        s = ((na - 1) * np.cov(a[:, i].T) + (nb - 1) * np.cov(b[:, i].T)) / (na + nb - 2)
        diff = a[:, i].mean(0) - b[:, i].mean(0)
        out.append(na * nb / (na + nb) * diff @ np.linalg.solve(np.atleast_2d(s), diff))
    return np.array(out)


def _pillai(x, labels):
    """Pillai's trace tr(B T^-1) per location, from its definition."""
    out = []
    for i in range(x.shape[1]):
        xi = x[:, i]
        mu = xi.mean(0)
        t = (xi - mu).T @ (xi - mu)
        b = sum(np.sum(labels == g) * np.outer(xi[labels == g].mean(0) - mu, xi[labels == g].mean(0) - mu)
                for g in np.unique(labels))
        out.append(np.trace(b @ np.linalg.inv(t)))
    return np.array(out)


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 10**6), st.sampled_from([(5, 7), (6, 6), (4, 9)]), st.integers(1, 4))
def test_the_statistic_is_hotelling_t2(seed, sizes, c):
    rng = np.random.default_rng(seed)
    k = sum(sizes)
    x = rng.normal(size=(k, 6, c)) * rng.uniform(0.1, 10.0, size=c)  # units per component: T2 does not care
    labels = np.repeat([0, 1], sizes)
    m = vertex_test(x, labels, permutations=9, seed=0)
    assert m.statistic == "Hotelling T2"
    np.testing.assert_allclose(m.values, _hotelling(x, labels), rtol=1e-6)


def test_three_groups_give_pillais_trace_and_counts_equal_a_loop():
    rng = np.random.default_rng(4)
    x = rng.normal(size=(15, 8, 3))
    x[10:, 2] += 1.5
    labels = np.repeat([0, 1, 2], 5)
    m = vertex_test(x, labels, permutations=150, seed=11)
    assert m.statistic == "Pillai trace"
    observed = _pillai(x, labels)
    np.testing.assert_allclose(m.values, observed, rtol=1e-7)
    perms = np.concatenate(list(relabellings(labels, 150, 11)))
    stats = np.array([_pillai(x, p) for p in perms])  # (150, L)
    tol = 1e-9
    np.testing.assert_array_equal(m.p, (1 + (stats >= observed - tol).sum(0)) / 151)
    np.testing.assert_array_equal(m.p_fwe, (1 + (stats.max(1)[:, None] >= observed - tol).sum(0)) / 151)
    np.testing.assert_array_equal(m.q, benjamini_hochberg(m.p))
    np.testing.assert_array_equal(m.significant, m.q <= 0.05)


@settings(max_examples=50, deadline=None)
@given(st.lists(st.floats(0.0, 1.0), min_size=1, max_size=40), st.floats(0.001, 0.5))
def test_benjamini_hochberg_is_the_step_up_rule(p, level):
    p = np.array(p)
    q = benjamini_hochberg(p)
    assert (q >= p - 1e-15).all() and (q <= 1).all()
    order = np.argsort(p)
    ok = np.flatnonzero(p[order] <= level * np.arange(1, len(p) + 1) / len(p))
    found = set(order[: ok[-1] + 1].tolist()) if len(ok) else set()  # the step-up set
    assert set(np.flatnonzero(q <= level * (1 + 1e-12)).tolist()) == found


def _null_p(datasets, permutations, k=20, locations=10, seed=0):
    """Per exchangeable dataset (one Gaussian cohort, split at random): location 0's p and whether any p_fwe <= 0.05."""
    rng = np.random.default_rng(seed)
    p0, fwe = [], []
    for i in range(datasets):
        x = rng.normal(size=(k, locations, 3))
        m = vertex_test(x, rng.permutation(np.repeat([0, 1], [k // 2, k - k // 2])), permutations=permutations, seed=i)
        p0.append(m.p[0])
        fwe.append(bool((m.p_fwe <= 0.05).any()))
    return np.array(p0), np.array(fwe)


def test_exchangeable_data_give_uniform_p_values_and_a_five_percent_family_wise_error():
    p0, fwe = _null_p(300, 199)
    assert sps.kstest(p0, "uniform").pvalue > 0.01
    assert 0.02 <= np.mean(p0 <= 0.05) <= 0.09
    assert 4 <= fwe.sum() <= 28  # 300 x 0.05 = 15, +- 3.4 binomial sd


@pytest.mark.fuzz
def test_exchangeable_data_give_uniform_p_values_long():
    """The long version (-m fuzz): 2,000 cohorts, 999 relabellings each."""
    p0, fwe = _null_p(2000, 999, seed=1)
    assert sps.kstest(p0, "uniform").pvalue > 0.01
    assert 0.04 <= np.mean(p0 <= 0.05) <= 0.06
    assert 0.04 <= fwe.mean() <= 0.06


def _bumped_spheres(seed, k=16, bump=0.25):
    """k noisy, moved icospheres; the second half with three vertices pushed out along their normals."""
    rng = np.random.default_rng(seed)
    p, f = shapes.icosphere(2)
    out = []
    for j in range(k):
        x = p * (1.0 + 0.02 * rng.normal(size=(len(p), 1)))
        if j >= k // 2:
            x[:3] *= 1.0 + bump
        rot = Rotation.from_rotvec(rng.normal(size=3) * 0.3).as_matrix()
        out.append(x @ rot.T + rng.normal(size=3))
    return np.stack(out), f


def test_a_planted_bump_is_found_where_it_is_and_the_means_differ():
    x, f = _bumped_spheres(3)
    labels = ["a"] * 8 + ["b"] * 8
    mean = mean_shape(x, faces=f, align="rigid")
    r = test_groups(None, labels, mean=mean, permutations=499, seed=2)
    flagged = set(np.flatnonzero(r.maps.significant).tolist())
    assert {0, 1, 2} <= flagged
    # the bumped vertices' neighbours turn (their neighbourhoods' rotations change): far is beyond them
    near = set(np.unique(f[np.isin(f, [0, 1, 2]).any(axis=1)]).tolist())
    far = set(range(len(x[0]))) - near
    assert len(flagged & far) <= 0.05 * len(far)
    assert r.means.p == 1 / 500 and r.p == 1 / 500
    effect = r.maps.effect
    assert effect[:3].min() > 0.15 and np.median(effect[3:]) < 0.05  # lengths: the bump is 0.25 of a unit sphere
    d = r.means.distances
    assert d[0, 1] == d[1, 0] > 0 and d[0, 0] == 0
    # the test of the means is PERMANOVA on the Euclidean distances of the tangent rows: the same counts
    from rotflow.stats.modes import _default_rho, _rows

    rows = _rows(mean, _default_rho(mean)).rows
    tangent = np.linalg.norm(rows[:, None] - rows[None, :], axis=-1)
    mixed = ["a", "b"] * 8
    assert test_groups(tangent, mixed, permutations=299, seed=4).p == \
        test_groups(None, mixed, mean=mean, permutations=299, seed=4).means.p


def test_the_seed_reproduces_every_map():
    x, f = _bumped_spheres(5, k=10)
    mean = mean_shape(x, faces=f, align="rigid")
    labels = [0] * 5 + [1] * 5
    r1 = test_groups(None, labels, mean=mean, permutations=99, seed=8)
    r2 = test_groups(None, labels, mean=mean, permutations=99, seed=8)
    r3 = test_groups(None, labels, mean=mean, permutations=99, seed=9)
    for a, b in ((r1.maps, r2.maps), (r1.means, r2.means)):
        for u, v in zip(a, b):
            if isinstance(u, np.ndarray):
                np.testing.assert_array_equal(u, v)
    assert not np.array_equal(r1.maps.p, r3.maps.p)
    assert r1.seed == 8 and test_groups(None, labels, mean=mean, permutations=9).seed >= 0


def test_medial_maps_are_per_spoke_with_the_spoke_ends_as_effect():
    base = ellipsoid_model(3, 5)
    rng = np.random.default_rng(1)
    models = [bend_model(base, 0.05 * rng.normal() + (0.4 if j >= 6 else 0.0)) for j in range(12)]
    mean = mean_medial(models, align="rigid")
    r = test_groups(None, [0] * 6 + [1] * 6, mean=mean, permutations=199, seed=0)
    n, m = base.n_atoms, len(base.crest_atoms)
    assert len(r.maps.p) == 2 * n + m == len(r.maps.locations)
    assert r.maps.locations[0] == ("up", 0) and r.maps.locations[n] == ("down", 0) and r.maps.locations[-1][0] == "crest"
    a, b = r.means.means
    from rotflow.medial.boundary import boundary_points

    np.testing.assert_allclose(r.maps.effect, np.linalg.norm(boundary_points(a) - boundary_points(b), axis=1))
    assert r.p == 1 / 200 and r.maps.significant.any()


def test_refusals_name_the_fault():
    x, f = _bumped_spheres(1, k=6)
    mean = mean_shape(x, faces=f)
    with pytest.raises(ValueError, match="mean of 6 members, the labels name 4"):
        test_groups(np.ones((4, 4)) - np.eye(4), [0, 0, 1, 1], mean=mean)
    with pytest.raises(ValueError, match="unweighted"):
        test_groups(None, [0, 0, 0, 1, 1, 1], mean=mean_shape(x, faces=f, weights=[1, 2, 1, 1, 1, 1]))
    with pytest.raises(ValueError, match="the pooled mean"):
        test_groups(None, [0, 0, 1, 1])
    with pytest.raises(ValueError, match="fdr"):
        test_groups(None, [0, 0, 0, 1, 1, 1], mean=mean, fdr=1.5)
    with pytest.raises(ValueError, match="one member"):
        vertex_test(np.zeros((3, 2, 3)), [0, 0, 1])
    with pytest.raises(ValueError, match="finite"):
        vertex_test(np.full((4, 2, 3), np.nan), [0, 0, 1, 1])
    m = vertex_test(np.zeros((4, 2, 3)), [0, 0, 1, 1], permutations=19, seed=0)  # no spread anywhere: nothing found
    assert (m.p == 1).all() and not m.significant.any()
