"""The JZS Bayes factor against high-precision quadrature (mpmath), where the integral is hard.

The reference integrates Rouder et al.'s (2009) eq. 1 over g itself, in 30-digit arithmetic,
split at every power of ten so that no stretch of the tail is skipped: a method independent
of ioda's (which integrates over log g with the peak factored out). The grid covers t from 0
to 600 and n from 2 to 50, one- and two-sample; t = 170 and t = 552 with two per group are
the smoke sweep's cases, where scipy's quad over g (and pingouin) gave 68.3 and then 0.46.
"""

import math
import warnings

import mpmath
import numpy as np
import pytest

from ioda.core.errors import IODAError
from ioda.stats import compare, jzs_bayes_factor
from ioda.stats.ttest import SMALL_GROUP, TOO_SMALL_NOTE, jzs_log_bayes_factor

R = 1 / math.sqrt(2)


def _mpmath_bf10(t: float, nx: int, ny: int | None) -> float:
    with mpmath.workdps(30):
        if ny is None:
            n, df = mpmath.mpf(nx), nx - 1
        else:
            n, df = mpmath.mpf(nx) * ny / (nx + ny), nx + ny - 2
        t, r = mpmath.mpf(t), mpmath.mpf(R)
        power = -mpmath.mpf(df + 1) / 2

        def integrand(g):
            a = 1 + n * g * r**2
            return (a**-0.5 * (1 + t**2 / (a * df)) ** power
                    * (2 * mpmath.pi) ** -0.5 * g**-1.5 * mpmath.exp(-1 / (2 * g)))

        breaks = [0] + [mpmath.mpf(10) ** k for k in range(-2, 14)] + [mpmath.inf]
        return float(mpmath.quad(integrand, breaks) / (1 + t**2 / df) ** power)


T_GRID = (0.0, 0.5, 1.0, 2.0, 3.5, 5.0, 10.0, 30.0, 100.0, 170.0, 300.0, 552.0, 600.0)
N_GRID = (2, 3, 5, 10, 20, 50)
DESIGNS = ("one-sample", "two-sample")
# A spread of the grid checked on every run (each case takes about 0.3 s in mpmath); the slow
# test below covers all of it.
QUICK = [(552.0, 2, "two-sample"), (170.0, 2, "two-sample"), (600.0, 2, "one-sample"),
         (552.0, 3, "one-sample"), (3.5, 20, "two-sample"), (0.0, 50, "two-sample"),
         (100.0, 5, "two-sample"), (30.0, 10, "one-sample"), (600.0, 50, "two-sample"),
         (1.0, 2, "one-sample")]


def _groups(n: int, design: str) -> tuple[int, int | None]:
    return (n, None) if design == "one-sample" else (n, n)


def _check_against_mpmath(t, n, design):
    nx, ny = _groups(n, design)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no IntegrationWarning, no overflow
        ours = jzs_bayes_factor(t, nx, ny)
    assert math.isfinite(ours)
    assert ours == pytest.approx(_mpmath_bf10(t, nx, ny), rel=1e-8)


@pytest.mark.parametrize(("t", "n", "design"), QUICK)
def test_the_bayes_factor_matches_mpmath(t, n, design):
    _check_against_mpmath(t, n, design)


@pytest.mark.slow
@pytest.mark.parametrize("design", DESIGNS)
@pytest.mark.parametrize("n", N_GRID)
@pytest.mark.parametrize("t", T_GRID)
def test_the_bayes_factor_matches_mpmath_on_the_whole_grid(t, n, design):
    _check_against_mpmath(t, n, design)


def test_the_smoke_sweeps_case_does_not_go_backwards():
    """t = 552 against t = 170, two per group: 0.46 against 68.3 before the fix."""
    at_170, at_552 = jzs_bayes_factor(170.0, 2, 2), jzs_bayes_factor(552.0, 2, 2)
    assert at_170 == pytest.approx(68.3155, rel=1e-5)
    assert at_552 == pytest.approx(220.715, rel=1e-5)
    assert at_552 > at_170


@pytest.mark.parametrize("design", DESIGNS)
@pytest.mark.parametrize("n", (2, 3, 5, 10, 50))
def test_the_bayes_factor_grows_with_the_size_of_t(n, design):
    nx, ny = _groups(n, design)
    ts = np.unique(np.concatenate([np.arange(0.0, 10.0, 0.25), np.arange(10.0, 600.1, 5.0),
                                   [170.0, 552.0]]))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        bf = np.array([jzs_bayes_factor(t, nx, ny) for t in ts])
        mirrored = np.array([jzs_bayes_factor(-t, nx, ny) for t in ts])
    assert np.isfinite(bf).all()
    assert (np.diff(bf) > 0).all(), ts[1:][np.diff(bf) <= 0]
    np.testing.assert_array_equal(bf, mirrored)


def test_the_log_factor_stays_finite_where_the_factor_overflows():
    log_bf = jzs_log_bayes_factor(1e6, 50, 50)
    assert math.isfinite(log_bf) and log_bf > math.log(1e308)
    assert jzs_bayes_factor(1e6, 50, 50) == math.inf
    assert jzs_bayes_factor(math.inf, 2, 2) == math.inf


def test_a_t_that_is_not_a_number_is_refused():
    with pytest.raises(IODAError, match="t=nan"):
        jzs_bayes_factor(math.nan, 5, 5)


@pytest.mark.parametrize(("a", "b", "small"), [([1, 2], [3, 5], True), ([1, 2, 3, 4], list(range(9)), True),
                                               ([1, 2, 3, 4, 6], [2, 3, 5, 7, 8], False)])
def test_a_comparison_says_when_its_groups_are_too_small(a, b, small):
    c = compare(a, b)
    assert c.too_small is small
    assert f"fewer than {SMALL_GROUP} units" in TOO_SMALL_NOTE
