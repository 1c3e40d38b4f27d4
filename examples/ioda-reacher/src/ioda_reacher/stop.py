"""STOP's failure predicate on the reacher: the fingertip is far from the target and moving away."""

from __future__ import annotations

import numpy as np
from ioda import IODAError

from ioda_reacher import arm


class MovingAway:
    """True while the fingertip is over ``distance`` from the target and receding faster than ``speed``.

    Near the target the fingertip may wobble about it; that is not a failure. Far from
    it, a fingertip whose distance grows is going the wrong way, and STOP then holds the
    elbow's torque at zero (the elbow coasts, slowed by its joint damping).

    Args:
        distance: distance to the target (m) beyond which receding counts as failing.
        speed: rate (m/s) at which the distance must grow to count.

    Example:
        >>> obs = np.zeros(10); obs[[0, 1]] = 1.0; obs[6] = 1.0  # shoulder turning at 1 rad/s
        >>> obs[[8, 9]] = 0.0, 0.1                               # target 0.1 below the tip
        >>> bool(MovingAway(distance=0.05, speed=0.05)(obs))
        True
    """

    def __init__(self, distance: float = 0.05, speed: float = 0.05):
        if not distance >= 0:
            raise IODAError(f"task.stop_distance must be >= 0 (m), got {distance!r}")
        if not speed >= 0:
            raise IODAError(f"task.stop_speed must be >= 0 (m/s), got {speed!r}")
        self.distance, self.speed = float(distance), float(speed)

    def __call__(self, obs) -> bool:
        obs = np.asarray(obs, dtype=np.float64).reshape(-1)
        return bool(arm.distance(obs) > self.distance and arm.receding_speed(obs) > self.speed)
