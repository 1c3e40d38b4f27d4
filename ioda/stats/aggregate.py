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
from collections.abc import Callable, Iterator, Sequence

import numpy as np

from ioda.core.errors import IODAError
from ioda.core.validation import check_int

Statistic = Callable[[np.ndarray], float]


def as_tasks(scores: Sequence) -> list[np.ndarray]:
    """``scores`` as one flat float array per task; no task may be empty or hold NaN."""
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
    values, ``floor(n / 4)`` are cut from each end. Computed as scipy does (the same
    partition, the same mean, so the same bits) without its per-call overhead, which
    dominates a bootstrap.

    Example:
        >>> iqm([0, 0, 1, 5, 9, 100, 100, 100])
        28.75
    """
    x = np.asarray(values, dtype=np.float64).reshape(-1)
    if len(x) == 0:
        return math.nan
    low = int(0.25 * len(x))
    high = len(x) - low
    return float(np.mean(np.partition(x, (low, high - 1))[low:high]))


def task_mean(tasks: Sequence[np.ndarray]) -> float:
    """The mean over tasks of each task's mean run: every task weighs the same.

    Example:
        >>> task_mean([[0.0, 1.0], [1.0, 1.0, 1.0, 1.0]])
        0.75
    """
    return float(np.mean([np.mean(t) for t in tasks]))


def check_bootstrap(reps: int, confidence: float) -> None:
    """Refuse a bootstrap size that is not a positive integer or a coverage outside (0, 1)."""
    if not 0 < confidence < 1:
        raise IODAError(f"confidence must be in (0, 1), got {confidence}")
    check_int("reps", reps, low=1)


def stratified_redraws(tasks: Sequence[np.ndarray], reps: int,
                       rng: np.random.Generator) -> Iterator[list[np.ndarray]]:
    """``reps`` stratified-bootstrap samples: each task's runs redrawn with replacement, as
    many as it has, from that task's own runs (the strata)."""
    for _ in range(reps):
        yield [t[rng.integers(len(t), size=len(t))] for t in tasks]


def percentile_interval(draws, confidence: float) -> tuple[float, float]:
    """The ``(1 - confidence) / 2`` and ``(1 + confidence) / 2`` percentiles of ``draws``."""
    alpha = (1 - confidence) / 2
    low, high = np.percentile(draws, [100 * alpha, 100 * (1 - alpha)])
    return float(low), float(high)


def stratified_bootstrap_ci(scores: Sequence, statistic: Callable = iqm, *, reps: int = 2000,
                            confidence: float = 0.95, seed: int = 0,
                            pooled: bool = True) -> tuple[float, float, float]:
    """The statistic of every run of every task, with a stratified-bootstrap percentile CI.

    Each bootstrap sample redraws, with replacement, as many runs as each task has from
    that task's own runs (the strata) and applies ``statistic``; the CI is the
    ``(1 - confidence) / 2`` and ``(1 + confidence) / 2`` percentiles of those.

    Args:
        scores: one 1-D array of run scores per task.
        statistic: maps the scores to a number ([iqm][ioda.stats.aggregate.iqm] by default).
        reps: bootstrap samples.
        confidence: the CI's coverage.
        seed: seeds the resampling: the same inputs give the same CI.
        pooled: ``statistic`` gets every run pooled into one array (the IQM over runs);
            False: the list of the tasks' arrays ([task_mean][ioda.stats.aggregate.task_mean]).

    Returns:
        ``(point, low, high)``; ``point`` is the statistic of the scores themselves.
    """
    tasks = as_tasks(scores)
    check_bootstrap(reps, confidence)

    def apply(sample: list[np.ndarray]) -> float:
        return statistic(np.concatenate(sample)) if pooled else statistic(sample)

    rng = np.random.default_rng(seed)
    point = apply(tasks)
    if statistic is iqm and pooled:  # every sample at once: the same draws, many times faster
        draws = iqm_rows(np.concatenate(list(stratified_redraw_arrays(tasks, reps, rng)), axis=1))
    else:
        draws = np.empty(reps)
        for i, sample in enumerate(stratified_redraws(tasks, reps, rng)):
            draws[i] = apply(sample)
    low, high = percentile_interval(draws, confidence)
    return float(point), low, high


def stratified_redraw_arrays(tasks: Sequence[np.ndarray], reps: int,
                             rng: np.random.Generator) -> Iterator[np.ndarray]:
    """Per task, its ``reps`` stratified-bootstrap redraws at once, ``(reps, runs)``: the
    samples of [stratified_redraws][ioda.stats.aggregate.stratified_redraws], task by task."""
    for t in tasks:
        yield t[rng.integers(len(t), size=(reps, len(t)))]


def iqm_rows(values: np.ndarray) -> np.ndarray:
    """[iqm][ioda.stats.aggregate.iqm] of each row of ``values`` ``(k, n)``."""
    n = values.shape[1]
    low = int(0.25 * n)
    high = n - low
    return np.partition(values, (low, high - 1), axis=1)[:, low:high].mean(axis=1)


def task_mean_ci(scores: Sequence, *, reps: int = 2000, confidence: float = 0.95,
                 seed: int = 0) -> tuple[float, float, float]:
    """[task_mean][ioda.stats.aggregate.task_mean] with a stratified-bootstrap percentile CI.

    The same bootstrap as [stratified_bootstrap_ci][ioda.stats.aggregate.stratified_bootstrap_ci]
    with ``statistic=task_mean, pooled=False``, each task's ``reps`` redraws taken at once
    (so other random numbers, and many times faster).

    Returns:
        ``(point, low, high)``.
    """
    tasks = as_tasks(scores)
    check_bootstrap(reps, confidence)
    rng = np.random.default_rng(seed)
    draws = np.zeros(reps)
    for t in tasks:
        draws += t[rng.integers(len(t), size=(reps, len(t)))].mean(axis=1)
    low, high = percentile_interval(draws / len(tasks), confidence)
    return task_mean(tasks), low, high


def performance_profile(scores: Sequence, taus) -> np.ndarray:
    """The share of runs scoring above each threshold ``tau``, each task weighted equally.

    ``profile[j] = mean over tasks of (share of that task's runs with score > taus[j])``:
    the run-score distribution of Agarwal et al., Fig. 5.

    Example:
        >>> performance_profile([[0.2, 0.6], [0.9, 0.9]], [0.0, 0.5, 0.95]).tolist()
        [1.0, 0.75, 0.0]
    """
    tasks = as_tasks(scores)
    t = np.asarray(taus, dtype=np.float64).reshape(-1)
    return np.mean([(task[:, None] > t[None, :]).mean(0) for task in tasks], axis=0)
