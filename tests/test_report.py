"""The report's statistics equal hand-computed values; the report rebuilds from its CSV."""

import math

import pandas as pd
import pytest

from ioda.report.cli import main as report_main
from ioda.report.stats import compare, correlation, jzs_bayes_factor, mean_ci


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


def test_mean_ci_matches_a_hand_computation():
    mean, half = mean_ci([1, 2, 3, 4, float("nan")])
    # sd = 1.290994, se = 0.645497, t(0.975, 3) = 3.182446
    assert mean == 2.5
    assert half == pytest.approx(3.182446 * 0.645497, rel=1e-5)


def test_correlation_of_a_perfect_line_and_of_noise():
    r, p, n = correlation([1, 2, 3, 4], [2, 4, 6, 8])
    assert r == pytest.approx(1.0) and n == 4
    r, _, _ = correlation([1, 2, 3, 4], [1, -1, 1, -1])
    assert r == pytest.approx(-0.4472136, rel=1e-6)


@pytest.fixture
def small_csv(tmp_path):
    rows = []
    for condition, successes in (("rl", [1, 0, 0, 1]), ("ioda", [1, 1, 1, 0])):
        for i, s in enumerate(successes):
            rows.append({"job": condition, "task": "nav2d", "variant": "leave_penalty", "user": "auto",
                         "condition": condition, "detector": "deep_svdd", "metric": "l1",
                         "search": "kdtree", "seed": 0, "episode": i, "success": bool(s),
                         "steps": 100 + 10 * i, "ioda_ms_per_step": 0.05,
                         "expectation_deviation": 0.1 * (2 - s)})
    path = tmp_path / "results.csv"
    pd.DataFrame(rows).to_csv(path, index=False)
    return path


def test_report_rebuilds_from_the_csv_alone(small_csv, capsys):
    assert report_main([str(small_csv)]) == 0
    text = (small_csv.parent / "report.md").read_text()
    assert "| ioda/deep_svdd/l1/kdtree | 4 |" in text and "| rl | 4 |" in text
    c = compare([1, 1, 1, 0], [1, 0, 0, 1])
    assert f"| {c.t:.3g} | {c.p:.3g} | {c.bf10:.3g} |" in text
    assert "Pearson r = -1" in text  # deviation is exactly 0.1 * (2 - success)
    assert (small_csv.parent / "nav2d_variant_leave_penalty__user_auto_success.png").stat().st_size > 0


def test_report_of_an_empty_directory_fails_clearly(tmp_path, capsys):
    assert report_main([str(tmp_path)]) == 2
    assert "no readable job results" in capsys.readouterr().err


def test_two_constant_groups_that_differ_are_infinitely_apart():
    c = compare([1, 1, 1], [0, 0, 0])
    assert c.t == math.inf and c.p == 0.0 and c.bf10 == math.inf
