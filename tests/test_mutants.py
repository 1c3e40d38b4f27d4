"""Tests that tell right from subtly wrong: each would pass against a plausible mutation
of the code (named in its docstring) if its inputs did not separate the two."""

import math

import numpy as np
import pytest
from scipy import integrate, stats

import ioda
from ioda.core.synthetic import far_states, trajectories
from ioda.report.stats import CAUCHY_SCALE, compare, jzs_bayes_factor


def test_only_the_ood_rows_are_projected():
    """Mutation: project every row. In-distribution rows that are not states of D expose it."""
    history = trajectories(1500, 3, seed=4)
    step = ioda.build(history, detector="knn", metric="l1", search="kdtree")
    rng = np.random.default_rng(0)
    near = history.states[rng.choice(len(history), 20)] + rng.normal(scale=1e-3, size=(20, 3))
    batch = np.concatenate([near, far_states(history, 5, seed=1)])
    imagined, ood, info = step.imagine(batch)
    assert ood[-5:].all() and not ood[:20].any()
    np.testing.assert_array_equal(imagined[:20], near)  # unchanged, though not states of D
    assert not np.isin(near, history.states).all(axis=1).any()
    np.testing.assert_array_equal(imagined[20:], history.states[info["index"][20:]])


def test_a_search_fitted_under_one_metric_is_not_served_for_another(tmp_path):
    """Mutation: a cache key for the search that ignores the metric."""
    history = trajectories(600, 3, seed=5)
    cache = ioda.core.cache.ArtefactCache(tmp_path)
    l1 = ioda.build(history, "deep_svdd", "l1", "faiss", cache=cache,
                    detector_params={"epochs": 1})
    l2 = ioda.build(history, "deep_svdd", "l2", "faiss", cache=cache,
                    detector_params={"epochs": 1})
    assert "search" not in l2.cache_hits
    q = far_states(history, 30, seed=2)
    fresh = ioda.build(history, "deep_svdd", "l2", "faiss", detector_params={"epochs": 1})
    np.testing.assert_allclose(l2.search.query(q)[0], fresh.search.query(q)[0], rtol=1e-6)
    assert not np.allclose(l1.search.query(q)[0], l2.search.query(q)[0])


def test_the_t_test_is_students_pooled_one():
    """Mutation: Welch's test. Unequal sizes and variances tell the two apart."""
    a = np.array([1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0])
    b = np.array([4.0, 9.0, 14.0])
    na, nb = len(a), len(b)
    pooled = ((na - 1) * a.var(ddof=1) + (nb - 1) * b.var(ddof=1)) / (na + nb - 2)
    t = (a.mean() - b.mean()) / math.sqrt(pooled * (1 / na + 1 / nb))
    p = 2 * stats.t.sf(abs(t), na + nb - 2)
    c = compare(a, b)
    assert c.t == pytest.approx(t, rel=1e-12) and c.p == pytest.approx(p, rel=1e-9)
    welch = stats.ttest_ind(a, b, equal_var=False)
    assert abs(c.p - welch.pvalue) > 0.01  # the inputs do separate the two tests


def _jzs_by_effect_size(t, nx, ny, r):
    """BF10 as the marginal likelihood of t over a Cauchy(0, r) prior on the effect size delta:
    noncentral-t likelihood with noncentrality delta * sqrt(n_eff), independent of the g-integral."""
    n_eff, df = nx * ny / (nx + ny), nx + ny - 2
    def integrand(delta):
        return stats.nct.pdf(t, df, delta * math.sqrt(n_eff)) * stats.cauchy.pdf(delta, 0, r)
    alt = integrate.quad(integrand, -np.inf, 0, limit=400)[0] + integrate.quad(integrand, 0, np.inf,
                                                                                limit=400)[0]
    return alt / stats.t.pdf(t, df)


@pytest.mark.parametrize(("t", "nx", "ny"), [(3.5, 20, 20), (2.1, 12, 30), (-1.0, 9, 9)])
def test_the_jzs_bayes_factor_uses_the_papers_prior_scale(t, nx, ny):
    """Mutation: r = 1 instead of 1/sqrt(2). Checked against an independent formula."""
    assert CAUCHY_SCALE == pytest.approx(1 / math.sqrt(2))
    ours = jzs_bayes_factor(t, nx, ny)
    assert ours == pytest.approx(_jzs_by_effect_size(t, nx, ny, 1 / math.sqrt(2)), rel=1e-4)
    assert abs(ours - _jzs_by_effect_size(t, nx, ny, 1.0)) > 1e-3 * ours


def test_the_expectation_finds_the_nearest_state_under_its_own_metric():
    """Mutation: W's nearest state under L2 when the metric is L1 (or the other way round)."""
    states = np.array([[1.0, 1.0], [1.9, 0.0]])  # from the origin: L1 1.9 < 2; L2 1.41 < 1.9
    nexts = states + np.array([[0.5, 0.0], [0.0, -0.7]])
    history = ioda.History(states, next_states=nexts)

    def keep(w, s, u):
        return w

    l1 = ioda.UserExpectation(history, keep, p=1).expected_next_state(np.zeros(2), [0.0])
    l2 = ioda.UserExpectation(history, keep, p=2).expected_next_state(np.zeros(2), [0.0])
    np.testing.assert_allclose(l1, [0.0, -0.7])
    np.testing.assert_allclose(l2, [0.5, 0.0])
