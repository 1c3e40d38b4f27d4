"""The simulated pilots of the lander task: they drive the side engines (action axis 1).

The ideal pilot is the lateral half of gymnasium's LunarLander heuristic, aimed at the
user's target instead of the pad: it tilts the lander toward the target (at most 0.4 rad)
and damps the sideways speed, so the main engine's thrust carries it there. Reddy, Dragan
and Levine (2018) degrade such a pilot three ways, and each is a user config here:

- **noisy** (``epsilon``): with probability epsilon a step's command is uniform in [-1, 1];
- **laggy** (``lag``): with probability lambda the previous command is repeated;
- **no-op** ([NoopPilot][ioda.tasks.lander.users.NoopPilot]): the side engines stay off.

Each trial hands the pilot its own generator, so a trial's pilot is seeded by the run's
``(seed, episode)``.
"""

from __future__ import annotations

import numpy as np

from ioda.core.episode import User
from ioda.core.validation import check_float

GAIN, DAMPING = 1.5, 1.5
"""The pilot's tilt per unit of x error and of sideways speed. Gymnasium's heuristic uses
0.5 and 1.0, aimed at the pad from above it; aimed at a target off the pad, it turns too
slowly to get there before the main engine sets the lander down."""


def lateral_command(obs, target: float, gain: float = GAIN, damping: float = DAMPING) -> float:
    """The heuristic's side-engine command, steering toward ``target`` (observation x).

    ``angle_target = clip(gain * (x - target) + damping * vx, -0.4, 0.4)``; the command
    turns the lander to that angle, damped by its angular speed, and is zero once a leg
    touches the ground (then the pilot holds still), as in gymnasium's heuristic (whose
    gains are 0.5 and 1.0: see `GAIN`).

    Example:
        >>> lateral_command([0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0], target=0.5)
        1.0
    """
    s = np.asarray(obs, dtype=np.float64).reshape(-1)
    if s[6] or s[7]:
        return 0.0
    angle_target = float(np.clip(gain * (s[0] - target) + damping * s[2], -0.4, 0.4))
    angle_todo = (angle_target - s[4]) * 0.5 - s[5]
    return float(np.clip(-angle_todo * 20.0, -1.0, 1.0))


class LateralPilot(User):
    """Steer the side engines to the target; optionally noisy or laggy (Reddy et al. 2018).

    Args:
        target: where the user wants to land (observation x).
        epsilon: probability that a step's command is uniform in [-1, 1] (noisy pilot).
        lag: probability that a step repeats the previous command (laggy pilot).
        gain: tilt per unit of x error (`GAIN`).
        damping: tilt per unit of sideways speed (`DAMPING`).
        rng: the trial's generator (for epsilon and lag).

    Example:
        >>> pilot = LateralPilot(target=-0.5)
        >>> pilot.act(np.zeros(8)).tolist()
        [-1.0]
    """

    def __init__(self, target: float = 0.0, epsilon: float = 0.0, lag: float = 0.0,
                 gain: float = GAIN, damping: float = DAMPING, rng: np.random.Generator | None = None):
        self.target = float(target)
        self.epsilon = check_float("epsilon (a probability)", epsilon, low=0, high=1)
        self.lag = check_float("lag (a probability)", lag, low=0, high=1)
        self.gain = check_float("gain", gain, low=0, low_open=True)
        self.damping = check_float("damping", damping, low=0)
        self.rng = rng if rng is not None else np.random.default_rng()
        self.reset()

    def reset(self) -> None:
        """Forget the previous command (call at the start of an episode)."""
        self._previous: float | None = None

    def act(self, obs, info=None) -> np.ndarray:
        """The side-engine command, shape ``(1,)`` in [-1, 1]."""
        if self._previous is not None and self.lag and self.rng.random() < self.lag:
            command = self._previous
        elif self.epsilon and self.rng.random() < self.epsilon:
            command = float(self.rng.uniform(-1.0, 1.0))
        else:
            command = lateral_command(obs, self.target, self.gain, self.damping)
        self._previous = command
        return np.array([command])


class NoopPilot(User):
    """Reddy et al.'s no-op pilot: the side engines stay off; the target is ignored.

    Args:
        target: where the user would land (kept for the results; the pilot ignores it).
        rng: unused (every pilot takes the trial's generator).
    """

    def __init__(self, target: float = 0.0, rng: np.random.Generator | None = None):
        self.target = float(target)

    def act(self, obs, info=None) -> np.ndarray:
        """Always ``[0.0]``."""
        return np.zeros(1)
