"""The paper's tests: Student's t-test between two groups, with its JZS Bayes factor."""

from __future__ import annotations

import math
import sys
import warnings
from dataclasses import dataclass

import numpy as np
from scipy import integrate, stats

from ioda.core.errors import IODAError

CAUCHY_SCALE = 1 / math.sqrt(2)  # the paper's prior scale r
_LOG_FLOAT_MAX = math.log(sys.float_info.max)
# Below this many units in either group a t-test (and its Bayes factor) says little: with two
# per group there are 2 degrees of freedom, the null's tails are heavy, one unit moves the
# result, and normality cannot be checked. A reporting convention, not a law.
SMALL_GROUP = 5
TOO_SMALL_NOTE = (f"fewer than {SMALL_GROUP} units in a group: too few for the t-test and "
                  "its Bayes factor to mean much")


def jzs_bayes_factor(t: float, nx: int, ny: int | None = None, r: float = CAUCHY_SCALE) -> float:
    """BF10 of a t-test under the JZS prior: a Cauchy(0, r) prior on effect size.

    Rouder et al. (2009), eq. 1, integrated over g. ``ny=None`` is the one-sample (or
    paired) test on ``nx`` observations; otherwise the independent two-sample test. The
    value is ``exp`` of [jzs_log_bayes_factor][ioda.stats.ttest.jzs_log_bayes_factor]:
    monotone in ``|t|`` and finite wherever the factor fits in a float (``inf`` beyond).

    Example:
        >>> round(jzs_bayes_factor(3.5, 20, 20, r=0.707), 3)  # pingouin's published value
        26.743
    """
    log_bf = jzs_log_bayes_factor(t, nx, ny, r)
    return math.inf if log_bf > _LOG_FLOAT_MAX else math.exp(log_bf)


def jzs_log_bayes_factor(t: float, nx: int, ny: int | None = None,
                         r: float = CAUCHY_SCALE) -> float:
    """The natural log of [jzs_bayes_factor][ioda.stats.ttest.jzs_bayes_factor].

    The integral over g is taken over ``u = log g``, with the null's density divided into
    the integrand and the integrand's peak factored out, so what is integrated is bounded
    by 1 and has a single bump of width O(1) in ``u``. Integrated over g directly, a large
    ``t`` with few degrees of freedom puts the mass far out in a slowly decaying tail
    (``t = 552`` with 2 per group lies near ``g = 3e5``), which adaptive quadrature misses:
    the factor then goes backwards as ``t`` grows (pingouin gives 0.46 there).
    """
    if ny is None:
        n, df = float(nx), nx - 1
    else:
        n, df = nx * ny / (nx + ny), nx + ny - 2
    if df < 1:
        raise IODAError(f"a t-test needs at least 1 degree of freedom, got nx={nx}, ny={ny}")
    if math.isnan(t):
        raise IODAError("a Bayes factor needs a t statistic, got t=nan")
    if math.isinf(t):
        return math.inf
    x = t * t / df  # finite for every finite t below 1e154
    if not math.isfinite(x):
        return math.inf
    half = (df + 1) / 2
    log_nr2, log_norm = math.log(n * r * r), -0.5 * math.log(2 * math.pi)

    def log_integrand(u: np.ndarray) -> np.ndarray:  # the integrand in g, times dg/du = g
        log_a = np.logaddexp(0.0, log_nr2 + u)  # a = 1 + n r^2 g
        log_ratio = np.log1p(x) - np.log1p(np.exp(-log_a) * x)  # (1 + x) / (1 + x/a)
        return -0.5 * log_a + half * log_ratio + log_norm - 0.5 * u - 0.5 * np.exp(-u)

    def scaled(u: float) -> float:  # the same, one point at a time, over the peak's value
        v = log_nr2 + u
        log_a = max(v, 0.0) + math.log1p(math.exp(-abs(v)))
        log_ratio = math.log1p(x) - math.log1p(math.exp(-log_a) * x)
        return math.exp(-0.5 * log_a + half * log_ratio + log_norm - 0.5 * u
                        - 0.5 * math.exp(-u) - top)

    # Left of u = -7 the factor exp(-1/(2g)) is below e^-548; on the right the log falls
    # with slope -1 past g ~ (1 + x) / (n r^2), so 80 more units leave less than e^-80 out.
    grid = np.linspace(-7.0, math.log1p(x) - log_nr2 + 80.0, 2001)
    values = log_integrand(grid)
    peak = int(np.argmax(values))
    top = float(values[peak])
    kept = np.nonzero(values > top - 60.0)[0]
    lo, hi = grid[max(kept[0] - 1, 0)], grid[min(kept[-1] + 1, len(grid) - 1)]
    area, _ = integrate.quad(scaled, lo, hi, points=[grid[peak]], limit=200, epsabs=0.0,
                             epsrel=1e-11)
    return top + math.log(area)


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

    @property
    def too_small(self) -> bool:
        """Whether either group has fewer than ``SMALL_GROUP`` units (see ``TOO_SMALL_NOTE``)."""
        return min(self.n_a, self.n_b) < SMALL_GROUP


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
