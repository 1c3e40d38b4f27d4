"""The difference between two entries measured on the same runs, with a paired bootstrap CI.

Two detectors of a leaderboard run on the same policies, histories and layouts: run ``i``
of a task is the same policy seed for both. Their difference is then best read run by
run: the paired CI redraws the runs of each task *jointly* for both (the same run
numbers), so what the runs share (a policy that is easy or hard for every detector)
cancels, and only how the two differ on each run is left. The entries' own CIs redraw
each one's runs on its own and are wider than this by what the runs share.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ioda.core.errors import IODAError
from ioda.stats.aggregate import as_tasks, check_bootstrap, percentile_interval


def paired_difference_ci(x_scores: Sequence, y_scores: Sequence, *, reps: int = 2000,
                         confidence: float = 0.95,
                         seed: int = 0) -> tuple[float, float, float]:
    """The mean over tasks of X's mean run minus Y's, with a paired stratified-bootstrap CI.

    Args:
        x_scores: one 1-D array of X's run scores per task.
        y_scores: Y's, task for task and run for run in the same order (run ``i`` of a task
            is the same replicate for both).
        reps: bootstrap samples.
        confidence: the CI's coverage.
        seed: seeds the resampling.

    Returns:
        ``(point, low, high)``: the difference and its CI; a CI above 0 says X is better
        on these runs.

    Example:
        >>> point, low, high = paired_difference_ci([[0.9, 0.5, 0.7]], [[0.8, 0.4, 0.6]])
        >>> round(point, 6), round(low, 6), round(high, 6)
        (0.1, 0.1, 0.1)
    """
    x, y = as_tasks(x_scores), as_tasks(y_scores)
    if [len(t) for t in x] != [len(t) for t in y]:
        raise IODAError(f"X and Y must hold the same runs of the same tasks, got "
                        f"{[len(t) for t in x]} and {[len(t) for t in y]} runs per task")
    check_bootstrap(reps, confidence)
    rng = np.random.default_rng(seed)
    diffs = [a - b for a, b in zip(x, y, strict=True)]
    draws = np.zeros(reps)
    for d in diffs:
        draws += d[rng.integers(len(d), size=(reps, len(d)))].mean(axis=1)
    low, high = percentile_interval(draws / len(diffs), confidence)
    return float(np.mean([d.mean() for d in diffs])), low, high
