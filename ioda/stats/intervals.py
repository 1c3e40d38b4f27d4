"""Confidence intervals of a mean: over values, and over groups of values (episodes in runs)."""

from __future__ import annotations

import math

import numpy as np
from scipy import stats

from ioda.core.errors import IODAError


def mean_ci(values, confidence: float = 0.95) -> tuple[float, float]:
    """Mean and half-width of its Student-t confidence interval (NaNs dropped).

    The half-width is NaN with one value; both are NaN with none.

    Example:
        >>> mean_ci([1.0, 2.0, 3.0])[0]
        2.0
    """
    x = np.asarray(values, dtype=float)
    x = x[~np.isnan(x)]
    if len(x) == 0:
        return math.nan, math.nan
    if len(x) == 1:
        return float(x[0]), math.nan
    half = stats.t.ppf((1 + confidence) / 2, len(x) - 1) * x.std(ddof=1) / math.sqrt(len(x))
    return float(x.mean()), float(half)


def nested_mean_ci(values, groups, confidence: float = 0.95) -> tuple[float, float, int]:
    """Mean of the per-group means, with a Student-t CI across groups (NaNs dropped).

    For episodes nested in runs: ``groups`` names the run (policy seed) of each value;
    each run counts once, whatever its number of episodes.

    Returns:
        ``(mean, half_width, n_groups)``; the half width is NaN with one group.
    """
    v = np.asarray(values, dtype=np.float64).reshape(-1)
    g = np.asarray(groups).reshape(-1)
    if v.shape != g.shape:
        raise IODAError(f"values {v.shape} and groups {g.shape} must have the same shape")
    keep = ~np.isnan(v)
    means = [v[keep & (g == k)].mean() for k in np.unique(g[keep])]
    mean, half = mean_ci(means, confidence)
    return mean, half, len(means)
