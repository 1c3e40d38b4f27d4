"""The paper's tests: Student's t-test between two groups, with its JZS Bayes factor."""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

import numpy as np
from scipy import integrate, stats

from ioda.core.errors import IODAError

CAUCHY_SCALE = 1 / math.sqrt(2)  # the paper's prior scale r


def jzs_bayes_factor(t: float, nx: int, ny: int | None = None, r: float = CAUCHY_SCALE) -> float:
    """BF10 of a t-test under the JZS prior: a Cauchy(0, r) prior on effect size.

    Rouder et al. (2009), eq. 1, integrated numerically over g. ``ny=None`` is the
    one-sample (or paired) test on ``nx`` observations; otherwise the independent
    two-sample test.

    Example:
        >>> round(jzs_bayes_factor(3.5, 20, 20, r=0.707), 3)  # pingouin's published value
        26.743
    """
    if ny is None:
        n, df = float(nx), nx - 1
    else:
        n, df = nx * ny / (nx + ny), nx + ny - 2
    if df < 1:
        raise IODAError(f"a t-test needs at least 1 degree of freedom, got nx={nx}, ny={ny}")

    def integrand(g: float) -> float:
        a = 1 + n * g * r**2
        return (a**-0.5 * (1 + t**2 / (a * df)) ** (-(df + 1) / 2)
                * (2 * math.pi) ** -0.5 * g**-1.5 * math.exp(-1 / (2 * g)))

    alternative, _ = integrate.quad(integrand, 0, np.inf, limit=200)
    null = (1 + t**2 / df) ** (-(df + 1) / 2)
    return float(alternative / null)


@dataclass(frozen=True)
class Comparison:
    """An independent-samples t-test between two groups, with its Bayes factor."""

    mean_a: float
    mean_b: float
    t: float
    p: float
    bf10: float
    n_a: int
    n_b: int


def compare(a, b) -> Comparison:
    """Student's independent-samples t-test of ``a`` against ``b`` and its JZS BF10.

    NaNs are dropped. When every trial of both groups is equal, ``t`` is NaN; when each
    group is constant but they differ, ``t`` is infinite, ``p = 0`` and ``BF10 = inf``.
    """
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    a, b = a[~np.isnan(a)], b[~np.isnan(b)]
    if len(a) < 2 or len(b) < 2:
        return Comparison(_mean(a), _mean(b), math.nan, math.nan, math.nan, len(a), len(b))
    if np.ptp(np.concatenate([a, b])) == 0:
        return Comparison(_mean(a), _mean(b), math.nan, math.nan, math.nan, len(a), len(b))
    if np.ptp(a) == 0 and np.ptp(b) == 0:
        # Two constant groups that differ: the t statistic is infinite, so is the evidence.
        t = math.copysign(math.inf, a[0] - b[0])
        return Comparison(float(a[0]), float(b[0]), t, 0.0, math.inf, len(a), len(b))
    with warnings.catch_warnings():  # near-constant groups: scipy warns, the numbers stand
        warnings.simplefilter("ignore", RuntimeWarning)
        res = stats.ttest_ind(a, b)
    t = float(res.statistic)
    bf = jzs_bayes_factor(t, len(a), len(b)) if math.isfinite(t) else math.nan
    return Comparison(float(a.mean()), float(b.mean()), t, float(res.pvalue), bf, len(a), len(b))


def _mean(x: np.ndarray) -> float:
    return float(x.mean()) if len(x) else math.nan
