"""The simulated user of the reacher task: turns the shoulder until the fingertip points at the target.

The user drives only the shoulder torque (action axis 0). They read the target's bearing
and the fingertip's bearing from the shoulder off the observation and close the gap with
a saturated PD controller; how far out the fingertip reaches is the elbow's job, the
policy's.
"""

from __future__ import annotations

from collections import deque

import numpy as np
from ioda import User
from ioda.core.validation import check_float, check_int

from ioda_reacher import arm


class ShoulderUser(User):
    """Steer the fingertip's bearing to the target's with a PD controller on the shoulder.

    The command is ``gain * (target bearing - fingertip bearing) - damping * dq0``
    (bearings seen from the shoulder, the error wrapped into ``[-pi, pi)``), computed from
    the observation ``lag_steps`` steps old, plus Gaussian ``noise``, clipped to ``[-1, 1]``.

    Args:
        gain: action units per radian of bearing error.
        damping: action units per rad/s of shoulder velocity (without it the shoulder,
            torque 200 on inertia near 1, overshoots and swings).
        noise: std of the Gaussian noise on the command (action units).
        lag_steps: the user acts on the observation this many steps old.
        rng: random generator of the noise.

    Example:
        >>> obs = np.zeros(10); obs[[0, 1]] = 1.0  # arm straight along +x, at rest
        >>> obs[[4, 5]] = 0.0, 0.2                 # the target straight up (+y)
        >>> obs[[8, 9]] = 0.21, -0.2               # fingertip - target
        >>> ShoulderUser(gain=0.5).act(obs, {}).round(3).tolist()
        [0.785]
    """

    def __init__(self, gain: float = 1.0, damping: float = 0.1, noise: float = 0.0,
                 lag_steps: int = 0, rng: np.random.Generator | None = None):
        self.gain = check_float("gain", gain, low=0, low_open=True)
        self.damping = check_float("damping", damping, low=0)
        self.noise = check_float("noise", noise, low=0)
        self.lag_steps = check_int("lag_steps", lag_steps, low=0)
        self.rng = rng if rng is not None else np.random.default_rng()
        self.reset()

    def reset(self) -> None:
        """Forget the observations of the last episode."""
        self._seen: deque[np.ndarray] = deque(maxlen=self.lag_steps + 1)

    def act(self, obs, info) -> np.ndarray:
        """The shoulder command ``(1,)`` in ``[-1, 1]``."""
        self._seen.append(np.asarray(obs, dtype=np.float64).reshape(-1))
        seen = self._seen[0]  # the oldest kept: lag_steps old once the buffer is full
        command = self.gain * bearing_error(seen) - self.damping * seen[arm.SHOULDER_VEL]
        if self.noise:
            command += self.rng.normal(0.0, self.noise)
        return np.clip(np.array([command]), -1.0, 1.0)


def bearing_error(obs) -> float:
    """The target's bearing minus the fingertip's, seen from the shoulder (rad, in ``[-pi, pi)``)."""
    obs = np.asarray(obs, dtype=np.float64)
    target = obs[arm.TARGET]
    tip = obs[arm.TIP_TO_TARGET] + target
    return float(arm.wrap(np.arctan2(target[1], target[0]) - np.arctan2(tip[1], tip[0])))
