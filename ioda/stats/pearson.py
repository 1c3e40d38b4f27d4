"""Pearson's correlation with its p-value (the paper's H3)."""

from __future__ import annotations

import math

import numpy as np
from scipy import stats


def correlation(x, y) -> tuple[float, float, int]:
    """Pearson's r between ``x`` and ``y``, its two-sided p-value, and n (NaN pairs dropped).

    r and p are NaN with fewer than three pairs or when either variable is constant.
    """
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    keep = ~(np.isnan(x) | np.isnan(y))
    x, y = x[keep], y[keep]
    if len(x) < 3 or np.ptp(x) == 0 or np.ptp(y) == 0:
        return math.nan, math.nan, int(len(x))
    res = stats.pearsonr(x, y)
    return float(res.statistic), float(res.pvalue), int(len(x))
