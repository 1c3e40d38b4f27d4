"""ioda.stats: the paper's tests, the intervals, the aggregates of Agarwal et al. (2021) and the
formatter, against hand-computed values."""

import math

import numpy as np
import pytest
from scipy import integrate, stats

from ioda.core.errors import IODAError
from ioda.stats import (
    CAUCHY_SCALE,
    compare,
    correlation,
    format_mean_ci,
    format_value,
    iqm,
    jzs_bayes_factor,
    mean_ci,
    nested_mean_ci,
    normalise,
    performance_profile,
    probability_of_improvement,
    probability_of_improvement_ci,
    stratified_bootstrap_ci,
    task_mean,
    task_mean_ci,
    task_ranges,
)
from ioda.stats.improvement import mann_whitney_probability

# -- t-tests and Bayes factors -----------------------------------------------------------


@pytest.mark.parametrize(("t", "nx", "ny", "published"), [(3.5, 20, 20, 26.743), (3.5, 20, None, 17.185)])
def test_jzs_bayes_factor_matches_published_values(t, nx, ny, published):
    # Published in the documentation of pingouin.bayesfactor_ttest, whose default r is 0.707.
    assert jzs_bayes_factor(t, nx, ny, r=0.707) == pytest.approx(published, abs=5e-4)


def test_bayes_factor_favours_the_null_for_t_zero():
    assert jzs_bayes_factor(0.0, 30, 30) < 1 / 3


def test_t_test_matches_a_hand_computation():
    # means 2.5 and 4.5, pooled variance 5/3, se = sqrt(5/3 * (1/4 + 1/4)) = sqrt(5/6)
    c = compare([1, 2, 3, 4], [3, 4, 5, 6])
    assert c.t == pytest.approx(-2 / math.sqrt(5 / 6))
    assert c.p == pytest.approx(0.070988, abs=1e-5)  # two-sided, df = 6
    assert c.bf10 == pytest.approx(jzs_bayes_factor(c.t, 4, 4))


def test_groups_without_spread_give_no_test():
    c = compare([1, 1, 1], [1, 1, 1])
    assert math.isnan(c.t) and math.isnan(c.p)


def test_two_constant_groups_that_differ_are_infinitely_apart():
    c = compare([1, 1, 1], [0, 0, 0])
    assert c.t == math.inf and c.p == 0.0 and c.bf10 == math.inf


# -- intervals and correlation ------------------------------------------------------------


def test_mean_ci_matches_a_hand_computation():
    mean, half = mean_ci([1, 2, 3, 4, float("nan")])
    # sd = 1.290994, se = 0.645497, t(0.975, 3) = 3.182446
    assert mean == 2.5
    assert half == pytest.approx(3.182446 * 0.645497, rel=1e-5)


def test_nested_mean_ci_counts_each_seed_once():
    values = [1, 3, 5, 7, 9, 11, float("nan")]
    seeds = [0, 0, 1, 2, 2, 2, 1]
    mean, half, n = nested_mean_ci(values, seeds)
    # seed means 2, 5, 9: mean 16/3, sd 3.511885, se 2.027588, t(0.975, 2) = 4.302653
    assert n == 3 and mean == pytest.approx(16 / 3)
    assert half == pytest.approx(4.302653 * 2.027588, rel=1e-5)


def test_correlation_of_a_perfect_line_and_of_noise():
    r, p, n = correlation([1, 2, 3, 4], [2, 4, 6, 8])
    assert r == pytest.approx(1.0) and n == 4
    r, _, _ = correlation([1, 2, 3, 4], [1, -1, 1, -1])
    assert r == pytest.approx(-0.4472136, rel=1e-6)


# -- the one formatter ---------------------------------------------------------------------


def test_the_formatter_writes_significant_digits_or_fixed_decimals_and_n_a():
    assert format_mean_ci(2.5, 0.64549) == "2.5 ± 0.65"
    assert format_mean_ci(0.8, 0.05, ".2f", ".2f") == "0.80 ± 0.05"
    assert format_mean_ci(0.8, math.nan, ".2f", ".2f") == "0.80"
    assert format_mean_ci(math.nan, 0.1) == "n/a" and format_mean_ci(None) == "n/a"
    assert format_value(None) == "n/a" and format_value(np.float64("nan")) == "n/a"
    assert format_value(1234.5678) == "1.23e+03" and format_value(3, ".2f") == "3.00"
    assert format_value(-0.001, ".2f") == "0.00" and format_value(-0.01, ".2f") == "-0.01"


# -- aggregates over runs and tasks --------------------------------------------------------


def test_iqm_cuts_a_quarter_from_each_end():
    assert iqm([0, 0, 1, 5, 9, 100, 100, 100]) == pytest.approx(28.75)  # mean of 1, 5, 9, 100
    assert iqm([1, 2, 3, 4, 5, 6, 7]) == pytest.approx(4.0)  # floor(7 / 4) = 1 cut each end
    assert math.isnan(iqm([]))


def test_the_mean_over_tasks_weighs_every_task_the_same():
    # a pooled mean would weigh the task with four runs twice: (0 + 1 + 4) / 6 = 5/6
    assert task_mean([[0.0, 1.0], [1.0, 1.0, 1.0, 1.0]]) == 0.75


def test_stratified_bootstrap_matches_the_exact_distribution():
    # Two tasks with runs {0, 1}: a redrawn task mean is 0, 1/2, 1 w.p. 1/4, 1/2, 1/4, so
    # the mean of the task means is 0, 1/4, 1/2, 3/4, 1 w.p. 1/16, 4/16, 6/16, 4/16, 1/16:
    # its quartiles are 1/4 and 3/4.
    point, low, high = stratified_bootstrap_ci([[0, 1], [0, 1]], task_mean, reps=4000,
                                               confidence=0.5, seed=1, pooled=False)
    assert (point, low, high) == (0.5, 0.25, 0.75)


def test_stratified_bootstrap_redraws_runs_within_each_task_only():
    # Every redraw keeps three runs of each task, so the mean of the two task means is
    # always 1/2; an unstratified bootstrap would spread it.
    assert stratified_bootstrap_ci([[0, 0, 0], [1, 1, 1]], task_mean, reps=200,
                                   pooled=False) == (0.5, 0.5, 0.5)
    again = stratified_bootstrap_ci([[0, 1, 2], [3, 5]], reps=300, seed=4)
    assert again == stratified_bootstrap_ci([[0, 1, 2], [3, 5]], reps=300, seed=4)
    with pytest.raises(IODAError, match="NaN"):
        stratified_bootstrap_ci([[0, float("nan")]])
    with pytest.raises(IODAError, match="reps must be an integer >= 1, got 0"):
        stratified_bootstrap_ci([[0, 1]], reps=0)


def test_performance_profile_weights_each_task_equally():
    profile = performance_profile([[0.2, 0.6, 0.7, 0.9], [0.1, 0.3]], [0.0, 0.25, 0.65, 1.0])
    # task 1: 4/4, 3/4, 2/4, 0; task 2: 2/2, 1/2, 0, 0
    assert profile.tolist() == pytest.approx([1.0, 0.625, 0.25, 0.0])


# -- normalisation within tasks ------------------------------------------------------------


def test_normalisation_maps_the_worst_mean_to_0_and_the_best_to_1_in_each_task():
    table = {"a": {"far": [0.2, 0.4], "sparse": [0.9, 0.9]},
             "b": {"far": [0.8, 1.0], "sparse": [0.5, 0.7]},
             "c": {"far": [0.5, 0.5], "sparse": [0.6, 0.6]}}
    # far: means 0.3, 0.9, 0.5 -> worst 0.3, best 0.9; sparse: 0.9, 0.6, 0.6 -> 0.6, 0.9
    assert task_ranges(table) == {"far": (pytest.approx(0.3), 0.9), "sparse": (0.6, 0.9)}
    scaled = normalise(table)
    assert scaled["a"]["far"] == pytest.approx([-1 / 6, 1 / 6])  # (0.2 - 0.3) / 0.6, ...
    assert scaled["b"]["far"] == pytest.approx([5 / 6, 7 / 6])
    assert scaled["c"]["sparse"] == pytest.approx([0.0, 0.0])
    assert scaled["a"]["sparse"] == pytest.approx([1.0, 1.0])
    assert scaled["b"]["sparse"] == pytest.approx([-1 / 3, 1 / 3])
    assert task_mean(list(scaled["a"].values())) == pytest.approx(0.5)  # (0 + 1) / 2


def test_a_task_in_which_every_entry_has_the_same_mean_is_left_out():
    scaled = normalise({"a": {"tie": [340.0, 340.0], "t": [1.0]}, "b": {"tie": [340.0], "t": [0.0]}})
    assert scaled == {"a": {"t": pytest.approx([1.0])}, "b": {"t": pytest.approx([0.0])}}
    with pytest.raises(IODAError, match="NaN run in task 't'"):
        task_ranges({"a": {"t": [float("nan")]}})


# -- probability of improvement ------------------------------------------------------------


def test_the_mann_whitney_probability_counts_ties_half():
    assert mann_whitney_probability([1, 2], [0, 2]) == 0.625  # 1 > 0, 1 < 2, 2 > 0, 2 = 2
    assert mann_whitney_probability([3, 3], [1, 2]) == 1.0
    assert mann_whitney_probability([1], [1]) == 0.5


def test_probability_of_improvement_is_the_mean_over_tasks():
    # task 1: 3 of 4 pairs won, 1 tied -> (3 + 0.5) / 4 = 0.875; task 2: 1 won (1 > 0),
    # 1 tied (0 = 0) -> 1.5 / 4 = 0.375
    x, y = [[2, 3], [0, 1]], [[1, 2], [0, 2]]
    assert probability_of_improvement(x, y) == pytest.approx(0.625)
    assert probability_of_improvement(y, x) == pytest.approx(0.375)
    with pytest.raises(IODAError, match="same tasks, got 2 and 1"):
        probability_of_improvement(x, [[1, 2]])


def test_the_improvement_ci_covers_the_point_and_shrinks_to_it_when_runs_agree():
    point, low, high = probability_of_improvement_ci([[2, 3, 4], [0, 1, 5]], [[1, 2, 3], [1, 2, 2]],
                                                     reps=500, seed=3)
    assert low <= point <= high and 0 <= low < high <= 1
    assert probability_of_improvement_ci([[2, 2], [5]], [[1, 1], [0]], reps=100) == (1.0, 1.0, 1.0)
    again = probability_of_improvement_ci([[2, 3, 4]], [[1, 2, 3]], reps=300, seed=7)
    assert again == probability_of_improvement_ci([[2, 3, 4]], [[1, 2, 3]], reps=300, seed=7)


def test_the_fast_task_mean_ci_is_the_same_bootstrap():
    # the exact distribution of test_stratified_bootstrap_matches_the_exact_distribution
    point, low, high = task_mean_ci([[0, 1], [0, 1]], reps=4000, confidence=0.5, seed=1)
    assert (point, low, high) == (0.5, 0.25, 0.75)
    assert task_mean_ci([[0, 0, 0], [1, 1, 1]], reps=50) == (0.5, 0.5, 0.5)
    scores = [[0.1, 0.5, 0.9], [0.2, 0.4], [0.7, 0.8, 0.9, 1.0]]
    fast = task_mean_ci(scores, reps=4000, seed=2)
    slow = stratified_bootstrap_ci(scores, task_mean, reps=4000, seed=2, pooled=False)
    assert fast[0] == slow[0] and fast[1:] == pytest.approx(slow[1:], abs=0.02)


# -- moved from the mutation tests: each docstring names the mutation it kills ------------

# -- statistics: the t-test and the Bayes factor -------------------------------------------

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


@pytest.mark.parametrize(("nx", "ny"), [(1, None), (1, 1)])
def test_a_bayes_factor_without_degrees_of_freedom_is_refused(nx, ny):
    """Mutations: `df < 1` as `df <= 1` or `df < 2` (the edge cases below must pass)."""
    with pytest.raises(IODAError, match="at least 1 degree of freedom, got nx=1"):
        jzs_bayes_factor(1.0, nx, ny)


@pytest.mark.parametrize(("nx", "ny"), [(2, None), (2, 1)])
def test_a_bayes_factor_with_one_degree_of_freedom_is_computed(nx, ny):
    bf = jzs_bayes_factor(2.0, nx, ny)
    assert math.isfinite(bf) and bf > 0


def test_the_one_sample_bayes_factor_uses_n_and_n_minus_1():
    """Mutations of `n, df = nx, nx - 1`: the two-sample formula with an equal n_eff differs."""
    one = jzs_bayes_factor(2.5, 12)
    assert one != pytest.approx(jzs_bayes_factor(2.5, 24, 24), rel=1e-3)  # n_eff 12, df 46
    assert one != pytest.approx(jzs_bayes_factor(2.5, 13), rel=1e-3)
    assert jzs_bayes_factor(2.5, 12) < jzs_bayes_factor(2.5, 30)  # more data, same t


def test_compare_drops_nans_and_reports_means_and_counts():
    """Mutations: keeping the NaNs instead of dropping them, swapped or miscounted fields."""
    c = compare([1.0, np.nan, 2.0, 4.0], [5.0, 6.0, np.nan, 9.0, 10.0])
    ref = stats.ttest_ind([1.0, 2.0, 4.0], [5.0, 6.0, 9.0, 10.0])
    assert (c.n_a, c.n_b) == (3, 4)
    assert c.mean_a == pytest.approx(7 / 3) and c.mean_b == pytest.approx(7.5)
    assert c.t == pytest.approx(ref.statistic) and c.t < 0 and c.p == pytest.approx(ref.pvalue)
    assert c.bf10 == pytest.approx(jzs_bayes_factor(ref.statistic, 3, 4))


@pytest.mark.parametrize(("a", "b"), [([1.0], [1.0, 2.0, 3.0]), ([1.0, 2.0, 3.0], [np.nan, 4.0])])
def test_compare_needs_two_trials_per_group(a, b):
    """Mutations: `or` as `and`, `< 2` as `< 1`."""
    c = compare(a, b)
    assert math.isnan(c.t) and math.isnan(c.p) and math.isnan(c.bf10)
    assert c.mean_a == pytest.approx(np.nanmean(a)) and (c.n_a, c.n_b) == (
        np.count_nonzero(~np.isnan(a)), np.count_nonzero(~np.isnan(b)))


def test_compare_with_two_trials_per_group_is_a_test():
    """Mutation: `< 2` as `<= 2` or `< 3`."""
    c = compare([1.0, 2.0], [3.0, 5.0])
    assert c.t == pytest.approx(stats.ttest_ind([1.0, 2.0], [3.0, 5.0]).statistic)


def test_one_constant_group_is_an_ordinary_test():
    """Mutation: `ptp(a) == 0 and ptp(b) == 0` as `or`."""
    c = compare([2.0, 2.0, 2.0], [1.0, 3.0, 4.0])
    assert math.isfinite(c.t) and c.t == pytest.approx(stats.ttest_ind([2, 2, 2], [1, 3, 4]).statistic)
    assert 0 < c.p < 1


def test_two_constant_groups_keep_the_sign_and_the_group_sizes():
    """Mutations: the sign of the infinite t, the means or counts of the constant case."""
    c = compare([1.0, 1.0], [3.0, 3.0, 3.0])
    assert c.t == -math.inf and c.p == 0.0 and c.bf10 == math.inf
    assert (c.mean_a, c.mean_b, c.n_a, c.n_b) == (1.0, 3.0, 2, 3)
    equal = compare([2.0, 2.0], [2.0, 2.0, 2.0])
    assert (equal.mean_a, equal.mean_b, equal.n_a, equal.n_b) == (2.0, 2.0, 2, 3)


def test_compare_of_empty_groups_warns_of_nothing():
    """Mutation: the mean of an empty group taken anyway (NaN too, but numpy warns)."""
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        c = compare([], [np.nan])
    assert math.isnan(c.mean_a) and math.isnan(c.mean_b) and (c.n_a, c.n_b) == (0, 0)


def test_equal_constant_groups_have_no_bayes_factor():
    c = compare([2.0, 2.0], [2.0, 2.0, 2.0])
    assert math.isnan(c.t) and math.isnan(c.p) and math.isnan(c.bf10)


def test_success_flags_and_missing_values_are_numbers_and_nans():
    """Mutations: `np.asarray(..., dtype=float)` without the dtype. A results column of
    booleans (success) is 0/1; None (a missing value) is NaN and dropped."""
    flags = compare([True, False, True, True], [False, False, True, False])
    numbers = compare([1, 0, 1, 1], [0, 0, 1, 0])
    assert (flags.t, flags.p, flags.mean_a) == (numbers.t, numbers.p, 0.75)
    missing = compare([1.0, None, 3.0], [2.0, 5.0, None, 7.0])
    assert (missing.n_a, missing.n_b) == (2, 3)
    assert missing.t == pytest.approx(stats.ttest_ind([1.0, 3.0], [2.0, 5.0, 7.0]).statistic)
    assert mean_ci([True, None, False, True])[0] == pytest.approx(2 / 3)
    r, _, n = correlation([True, False, True, None], [1.0, 0.0, 0.5, 2.0])
    assert n == 3 and r == pytest.approx(stats.pearsonr([1, 0, 1], [1.0, 0.0, 0.5]).statistic)
    r, _, n = correlation([1.0, 0.0, 0.5, 2.0], [True, False, True, None])
    assert n == 3 and r == pytest.approx(stats.pearsonr([1.0, 0.0, 0.5], [1, 0, 1]).statistic)


def test_groups_too_close_for_a_finite_t_have_no_bayes_factor():
    """Mutation: the Bayes factor computed for an infinite t (it divides 0 by 0)."""
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        c = compare([0.0, 1e-300], [1.0, 1.0])  # the variance underflows to 0
    assert c.t == -math.inf and math.isnan(c.bf10)


# -- statistics: means with CIs and correlations --------------------------------------------

@pytest.mark.parametrize("confidence", [0.9, 0.99])
def test_mean_ci_at_other_confidences(confidence):
    """Mutations of `(1 + confidence) / 2`, `ddof=1`, `len - 1` and `sqrt(len)`."""
    x = np.array([2.0, 3.0, 7.0, 1.0, 4.0, 9.0])
    mean, half = mean_ci(list(x) + [np.nan], confidence)
    expected = stats.t.ppf(0.5 + confidence / 2, 5) * x.std(ddof=1) / math.sqrt(6)
    assert mean == pytest.approx(x.mean()) and half == pytest.approx(expected, rel=1e-12)
    assert half > 0


def test_mean_ci_of_two_values():
    """Mutation: `len(x) == 1` as `== 2`."""
    mean, half = mean_ci([1.0, 3.0])
    assert mean == 2.0 and half == pytest.approx(stats.t.ppf(0.975, 1) * math.sqrt(2) / math.sqrt(2))


def test_mean_ci_of_no_and_one_value():
    assert all(math.isnan(v) for v in mean_ci([np.nan]))
    mean, half = mean_ci([np.nan, 4.0])
    assert mean == 4.0 and math.isnan(half)


def stats_half(values):
    return mean_ci(values)[1]


def test_nested_means_flatten_values_and_groups_of_any_shape():
    """Mutation: `np.asarray(groups).reshape(-1)` as `.reshape(None)` (a column of groups
    then no longer matches the flat values)."""
    mean, half, n = nested_mean_ci([1.0, 2.0, 3.0, 5.0], [[0], [0], [1], [1]])
    assert (mean, n) == (pytest.approx(2.75), 2) and half == pytest.approx(
        stats_half([1.5, 4.0]))


def test_correlation_drops_a_pair_with_a_nan_on_either_side():
    """Mutations: `|` as `&` in the NaN mask, `< 3` as `<= 3`."""
    x = [1.0, 2.0, np.nan, 4.0, 5.0]
    y = [2.0, 1.0, 3.0, np.nan, 7.0]
    r, p, n = correlation(x, y)
    ref = stats.pearsonr([1.0, 2.0, 5.0], [2.0, 1.0, 7.0])
    assert n == 3 and r == pytest.approx(ref.statistic) and p == pytest.approx(ref.pvalue)


def test_correlation_needs_three_pairs_and_spread_on_both_sides():
    """Mutations: `ptp(x) == 0 or ptp(y) == 0` as `and`, `== 0` as `== 1`, `< 3` as `< 2`.
    scipy would return NaN for a constant side too, but with a warning: none is raised."""
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for x, y in (([1.0, 2.0, 3.0], [5.0, 5.0, 5.0]), ([5.0, 5.0, 5.0], [1.0, 2.0, 3.0])):
            r, p, n = correlation(x, y)
            assert math.isnan(r) and math.isnan(p) and n == 3
        r, p, n = correlation([1.0, 2.0], [3.0, 1.0])
        assert math.isnan(r) and n == 2
        r, _, _ = correlation([0.0, 0.5, 1.0], [0.0, 2.0, 1.0])  # a spread of exactly 1
        assert r == pytest.approx(0.5)


def test_the_iqm_bootstrap_drawn_at_once_is_the_iqm_of_each_sample():
    from ioda.stats.aggregate import iqm_rows

    rng = np.random.default_rng(3)
    rows = rng.normal(size=(40, 13))
    assert iqm_rows(rows) == pytest.approx([iqm(r) for r in rows])
    tasks = [rng.normal(size=6), rng.normal(1.0, size=4)]
    fast = stratified_bootstrap_ci(tasks, iqm, reps=4000, seed=0)
    slow = stratified_bootstrap_ci(tasks, lambda v: iqm(v), reps=4000, seed=0)
    assert fast[0] == slow[0]
    assert fast[1:] == pytest.approx(slow[1:], abs=0.05)


def test_the_paired_difference_cancels_what_the_runs_share():
    from ioda.stats import paired_difference_ci

    rng = np.random.default_rng(0)
    policy = rng.normal(0, 1.0, size=(3, 8))           # what each run does to both
    x, y = policy + 0.1 + rng.normal(0, 0.01, (3, 8)), policy + rng.normal(0, 0.01, (3, 8))
    point, low, high = paired_difference_ci(x, y, reps=2000, seed=1)
    assert point == pytest.approx(0.1, abs=0.01) and 0.08 < low < point < high < 0.12
    unpaired_x, unpaired_y = stratified_bootstrap_ci(x, task_mean, pooled=False), \
        stratified_bootstrap_ci(y, task_mean, pooled=False)
    assert unpaired_x[1] < unpaired_y[2]                 # each on its own: they overlap
    with pytest.raises(IODAError, match=r"same runs of the same tasks, got \[8, 8, 8\] and \[8, 8\]"):
        paired_difference_ci(x, y[:2])
