"""The continuous nav2d score: progress toward the targets, weighted by time against an optimum.

Binary success hides slowdowns and partial progress. An episode's targets are its
subgoals in order, then the goal. Three numbers describe it:

- ``progress`` in [0, 1]: ``(targets reached + the fraction of the distance to the
  next target closed at best) / targets``; 1 exactly when the episode succeeded.
- ``optimal_steps``: the steps of the user-only optimum, a robot whose both axes a
  time-optimal controller drives to each target in turn (reached within the same
  radii). No partition of control can beat it.
- ``score = progress * optimal_steps / max(steps, optimal_steps)``: 1 for an episode as
  fast as the optimum, half for a success that took twice as long, and for a failure
  its progress scaled by the time it used.
"""

from __future__ import annotations

import numpy as np


def optimal_steps(start, targets, radii, max_speed: float, limit: int = 10_000) -> int:
    """Steps a robot driving both axes at up to ``max_speed`` needs to reach each target.

    Each axis moves straight at the target, by at most ``max_speed`` a step; target
    ``k`` counts as reached within ``radii[k]``, as the task's user and goal do.

    Example:
        >>> optimal_steps((0.0, 0.0), [(1.0, 0.0)], [0.1], 0.05)
        18
    """
    pos = np.asarray(start, dtype=np.float64).reshape(2).copy()
    steps = 0
    for target, radius in zip(np.asarray(targets, dtype=np.float64).reshape(-1, 2), radii,
                              strict=True):
        while np.linalg.norm(pos - target) > radius and steps < limit:
            pos += np.clip(target - pos, -max_speed, max_speed)
            steps += 1
    return steps


def progress(trajectory, targets, radii, reached: int) -> float:
    """Share of the task done: targets reached, plus the part of the way to the next one.

    Args:
        trajectory: ``(T + 1, 2)`` positions, the start first.
        targets: ``(n, 2)`` the subgoals then the goal.
        radii: the distance at which each target counts as reached.
        reached: how many targets were reached, in order.

    Example:
        >>> progress([(0.0, 0.0), (0.5, 0.0)], [(1.1, 0.0)], [0.1], reached=0)
        0.5
    """
    path = np.asarray(trajectory, dtype=np.float64).reshape(-1, 2)
    targets = np.asarray(targets, dtype=np.float64).reshape(-1, 2)
    n = len(targets)
    if reached >= n:
        return 1.0
    dist = np.linalg.norm(path[:, None, :] - targets[None, :, :], axis=2)
    t0 = 0  # the step at which the current target became the one to steer to
    for k in range(reached):
        t0 += int(np.argmax(dist[t0:, k] <= radii[k]))
    target, radius = reached, radii[reached]
    d_start = dist[t0, target] - radius
    d_best = dist[t0:, target].min() - radius
    partial = 0.0 if d_start <= 0 else float(np.clip(1 - d_best / d_start, 0.0, 1.0))
    return (reached + partial) / n


def score(progress_: float, steps: int, optimum: int) -> float:
    """``progress * optimum / max(steps, optimum)``, in [0, 1].

    Example:
        >>> score(1.0, 200, 100)
        0.5
    """
    return float(progress_ * optimum / max(steps, optimum, 1))
