"""The probability of improvement of Agarwal et al. (2021): how often X beats Y.

``P(X > Y)`` is the mean over tasks of the Mann-Whitney probability that a run of X
scores above a run of Y in that task (a tie counts half): 0.5 is no difference, 1 is X
better in every pair of runs. Its CI is a stratified bootstrap: X's and Y's runs are
redrawn, independently, within each task.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ioda.core.errors import IODAError
from ioda.stats.aggregate import as_tasks, check_bootstrap, percentile_interval


def mann_whitney_probability(x, y) -> float:
    """The share of pairs (a run of x, a run of y) in which x is higher, ties counting half.

    Example:
        >>> mann_whitney_probability([1, 2], [0, 2])  # 1 > 0, 1 < 2, 2 > 0, 2 = 2
        0.625
    """
    x = np.asarray(x, dtype=np.float64).reshape(-1)
    y = np.asarray(y, dtype=np.float64).reshape(-1)
    return float(_pairs(x[None, :], y[None, :])[0])


def _pairs(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Mann-Whitney probabilities row by row: ``x`` (k, m) against ``y`` (k, n)."""
    diff = x[:, :, None] - y[:, None, :]
    return ((diff > 0).mean(axis=(1, 2)) + 0.5 * (diff == 0).mean(axis=(1, 2)))


def _paired_tasks(x_scores: Sequence, y_scores: Sequence) -> tuple[list, list]:
    x, y = as_tasks(x_scores), as_tasks(y_scores)
    if len(x) != len(y):
        raise IODAError(f"X and Y must be measured on the same tasks, got {len(x)} and "
                        f"{len(y)} tasks")
    return x, y


def probability_of_improvement(x_scores: Sequence, y_scores: Sequence) -> float:
    """``P(X > Y)``: the mean over tasks of the Mann-Whitney probability of X's runs over Y's.

    Args:
        x_scores: one 1-D array of X's run scores per task (better when higher).
        y_scores: Y's, task for task in the same order.

    Example:
        >>> probability_of_improvement([[1, 2], [5]], [[0, 2], [5]])  # (0.625 + 0.5) / 2
        0.5625
    """
    x, y = _paired_tasks(x_scores, y_scores)
    return float(np.mean([mann_whitney_probability(a, b) for a, b in zip(x, y, strict=True)]))


def probability_of_improvement_ci(x_scores: Sequence, y_scores: Sequence, *, reps: int = 2000,
                                  confidence: float = 0.95,
                                  seed: int = 0) -> tuple[float, float, float]:
    """``P(X > Y)`` with a stratified-bootstrap percentile CI: ``(point, low, high)``.

    Each of the ``reps`` samples redraws X's runs and Y's runs with replacement within
    each task, X's and Y's independently (their runs are separate policies' runs).
    """
    x, y = _paired_tasks(x_scores, y_scores)
    check_bootstrap(reps, confidence)
    rng = np.random.default_rng(seed)
    draws = np.zeros(reps)
    for a, b in zip(x, y, strict=True):
        xs = a[rng.integers(len(a), size=(reps, len(a)))]
        ys = b[rng.integers(len(b), size=(reps, len(b)))]
        draws += _pairs(xs, ys)
    draws /= len(x)
    low, high = percentile_interval(draws, confidence)
    return probability_of_improvement(x, y), low, high
