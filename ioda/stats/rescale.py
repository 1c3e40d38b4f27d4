"""Scores rescaled within each task, so that every task (setting) weighs the same.

A task's scores are rescaled against the entries compared in it: the worst entry's mean
run becomes 0 and the best entry's 1 (min-max normalisation over the entries' means).
Within a task the rescaling is one linear map for every entry, so it changes no order
and no comparison there; it only sets how much the task counts in an average over tasks:
a task where the entries are 0.03 apart counts as much as one where they are 0.7 apart.
A task in which every entry has the same mean tells them nothing apart and is left out.
Scores must be better when higher: negate a metric that is better when lower first.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from ioda.core.errors import IODAError

Table = Mapping[str, Mapping[str, np.ndarray]]  # entry -> task -> runs


def task_ranges(table: Table) -> dict[str, tuple[float, float]]:
    """Each task's ``(worst, best)``: the lowest and highest mean run of any entry in it.

    Example:
        >>> task_ranges({"a": {"t": [0.0, 1.0]}, "b": {"t": [2.0]}})
        {'t': (0.5, 2.0)}
    """
    means: dict[str, list[float]] = {}
    for entry, tasks in table.items():
        for task, runs in tasks.items():
            runs = np.asarray(runs, dtype=np.float64).reshape(-1)
            if len(runs) == 0 or np.isnan(runs).any():
                raise IODAError(f"entry {entry!r} has no runs or a NaN run in task {task!r}: "
                                f"{runs.tolist()}")
            means.setdefault(task, []).append(float(runs.mean()))
    return {task: (min(m), max(m)) for task, m in sorted(means.items())}


def informative(bounds: tuple[float, float]) -> bool:
    """Whether a task's entries differ: its best mean is above its worst (beyond rounding)."""
    worst, best = bounds
    return best - worst > 1e-9 * max(1.0, abs(worst), abs(best))


def normalise(table: Table, ranges: Mapping[str, tuple[float, float]] | None = None
              ) -> dict[str, dict[str, np.ndarray]]:
    """Every run rescaled to ``(x - worst) / (best - worst)`` of its task.

    Args:
        table: ``{entry: {task: runs}}``, scores better when higher.
        ranges: the tasks' ``(worst, best)``; by default [task_ranges][ioda.stats.rescale.task_ranges]
            of ``table``.

    Returns:
        ``{entry: {task: rescaled runs}}`` without the tasks that are not
        [informative][ioda.stats.rescale.informative].

    Example:
        >>> out = normalise({"a": {"t": [1.0, 3.0]}, "b": {"t": [0.0, 0.0]}})
        >>> out["a"].get("t").tolist()
        [0.5, 1.5]
        >>> out["b"].get("t").tolist()
        [0.0, 0.0]
    """
    ranges = task_ranges(table) if ranges is None else ranges
    out: dict[str, dict[str, np.ndarray]] = {}
    for entry, tasks in table.items():
        out[entry] = {}
        for task, runs in tasks.items():
            if task not in ranges:
                raise IODAError(f"no range for task {task!r}; ranges cover {sorted(ranges)}")
            worst, best = ranges[task]
            if informative(ranges[task]):
                out[entry][task] = (np.asarray(runs, dtype=np.float64).reshape(-1) - worst) / (
                    best - worst)
    return out
