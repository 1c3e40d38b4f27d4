"""Aggregates over runs and tasks, after Agarwal et al. (2021), "Deep RL at the edge of the
statistical precipice": interquartile mean, stratified-bootstrap CIs, performance profiles.

A *run* is one independently trained policy (nav2d's ``policy_seed``); a *task* is one
setting it is measured in (a level and variant). Scores come as a list with one 1-D
array per task, each holding that task's runs (their per-run means over episodes).
The archived ``rliable`` package is not needed: these are the few functions it offers,
in numpy and scipy.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np
from scipy import stats

from ioda.core.validation import IODAError
from ioda.report.stats import mean_ci

Statistic = Callable[[np.ndarray], float]


def _tasks(scores: Sequence) -> list[np.ndarray]:
    tasks = [np.asarray(t, dtype=np.float64).reshape(-1) for t in scores]
    if not tasks or any(len(t) == 0 for t in tasks):
        raise IODAError(f"scores must hold at least one task with at least one run, got "
                        f"{[len(t) for t in tasks]} runs per task")
    if any(np.isnan(t).any() for t in tasks):
        raise IODAError("scores must not hold NaN; drop or impute the missing runs first")
    return tasks


def iqm(values) -> float:
    """Interquartile mean: the mean of the middle 50% (a quarter cut from each end).

    As in rliable, ``scipy.stats.trim_mean(values, 0.25)`` over every value: with ``n``
    values, ``floor(n / 4)`` are cut from each end.

    Example:
        >>> iqm([0, 0, 1, 5, 9, 100, 100, 100])
        28.75
    """
    x = np.asarray(values, dtype=np.float64).reshape(-1)
    if len(x) == 0:
        return math.nan
    return float(stats.trim_mean(x, 0.25))


def pooled_mean(values) -> float:
    """The plain mean of every value, a statistic for
    [stratified_bootstrap_ci][ioda.report.aggregate.stratified_bootstrap_ci]."""
    x = np.asarray(values, dtype=np.float64).reshape(-1)
    return float(x.mean()) if len(x) else math.nan


def stratified_bootstrap_ci(scores: Sequence, statistic: Statistic = iqm, *, reps: int = 2000,
                            confidence: float = 0.95,
                            seed: int = 0) -> tuple[float, float, float]:
    """The statistic of every run of every task, with a stratified-bootstrap percentile CI.

    Each bootstrap sample redraws, with replacement, as many runs as each task has from
    that task's own runs (the strata), pools them and applies ``statistic``; the CI is
    the ``(1 - confidence) / 2`` and ``(1 + confidence) / 2`` percentiles of those.

    Args:
        scores: one 1-D array of run scores per task.
        statistic: maps the pooled scores to a number ([iqm][ioda.report.aggregate.iqm]
            by default).
        reps: bootstrap samples.
        confidence: the CI's coverage.
        seed: seeds the resampling: the same inputs give the same CI.

    Returns:
        ``(point, low, high)``; ``point`` is the statistic of the scores themselves.
    """
    tasks = _tasks(scores)
    if not 0 < confidence < 1:
        raise IODAError(f"confidence must be in (0, 1), got {confidence}")
    if isinstance(reps, bool) or not isinstance(reps, int) or reps < 1:
        raise IODAError(f"reps must be a positive integer, got {reps!r}")
    rng = np.random.default_rng(seed)
    point = statistic(np.concatenate(tasks))
    draws = np.empty(reps)
    for i in range(reps):
        draws[i] = statistic(np.concatenate([t[rng.integers(len(t), size=len(t))] for t in tasks]))
    alpha = (1 - confidence) / 2
    low, high = np.percentile(draws, [100 * alpha, 100 * (1 - alpha)])
    return float(point), float(low), float(high)


def performance_profile(scores: Sequence, taus) -> np.ndarray:
    """The share of runs scoring above each threshold ``tau``, each task weighted equally.

    ``profile[j] = mean over tasks of (share of that task's runs with score > taus[j])``:
    the run-score distribution of Agarwal et al., Fig. 5.

    Example:
        >>> performance_profile([[0.2, 0.6], [0.9, 0.9]], [0.0, 0.5, 0.95]).tolist()
        [1.0, 0.75, 0.0]
    """
    tasks = _tasks(scores)
    t = np.asarray(taus, dtype=np.float64).reshape(-1)
    return np.mean([(task[:, None] > t[None, :]).mean(0) for task in tasks], axis=0)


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
