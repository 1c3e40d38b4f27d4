"""The simulated user of the paper's Simulation Example: an optimal x-position controller.

The user drives only x. Each episode has subgoals outside the workspace (the blue and
green dots of Fig. 2): the user steers x to each in turn, relying on the robot's y to
keep moving toward the primary goal as it did in every rollout the user watched, then
steers x to the primary goal.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ioda.core.episode import User
from ioda.core.errors import IODAError
from ioda.core.validation import check_int
from ioda.tasks.nav2d.env import Nav2DEnv


@dataclass(frozen=True)
class Layout:
    """One episode of the user's task: where the robot starts, the subgoals, the goal."""

    start: np.ndarray
    goal: np.ndarray
    subgoals: np.ndarray


def sample_subgoals(rng: np.random.Generator, env: Nav2DEnv, n: int = 2,
                    margin: tuple[float, float] = (0.2, 0.45),
                    slack: tuple[float, float] = (0.15, 0.35)) -> Layout:
    """Draw a start, ``n`` subgoals outside the workspace and a goal, for one episode.

    The robot starts near one end of the lane and the goal lies near the other. Subgoals
    alternate sides (the first side at random), each ``margin`` beyond the workspace's
    x-edge. Each subgoal's y is where the robot would be, if y kept moving toward the goal
    at full speed, a little after (``slack``, in plane units) a full-speed user could have
    brought x there: the layout is reachable exactly when the robot behaves as the user
    expects.

    Args:
        rng: the random generator.
        env: the (unwrapped) environment, for its workspace and speed.
        n: number of subgoals.
        margin: range of the distance of a subgoal beyond the workspace edge.
        slack: range of the extra y travel before each subgoal.

    Raises:
        IODAError: if ``n`` subgoals do not fit along the workspace's height.
    """
    n = check_int("n", n, low=0)
    wx, wy = (float(v) for v in env.workspace_high)
    direction = rng.choice([-1.0, 1.0])
    start = np.array([rng.uniform(-0.5, 0.5) * wx, -direction * (wy - rng.uniform(0.1, 0.3))])
    side = rng.choice([-1.0, 1.0])
    x, y, subgoals = start[0], start[1], []
    for _ in range(n):
        sx = side * (wx + rng.uniform(*margin))
        y += direction * (abs(sx - x) + rng.uniform(*slack))
        subgoals.append((sx, y))
        x, side = sx, -side
    far_end = direction * (wy - 0.1)
    nearest_goal = y + direction * 0.3
    if direction * (far_end - nearest_goal) < 0:
        raise IODAError(
            f"{n} subgoals do not fit along a workspace of half-height {wy}; use fewer "
            "subgoals or a taller workspace"
        )
    goal = np.array([rng.uniform(-0.5, 0.5) * wx, rng.uniform(*sorted((nearest_goal, far_end)))])
    subgoals = np.array(subgoals, dtype=np.float64).reshape(n, 2)
    return Layout(start=start, goal=goal, subgoals=subgoals)


class XPositionUser(User):
    """Steer x to each subgoal in turn, then to the goal, with a saturated P-controller.

    A subgoal counts as reached when the robot's true position is within ``radius`` of
    it; the user then moves on to the next target. The command is computed from the
    observation ``lag_steps`` steps old, plus Gaussian ``noise`` (std, in action units).

    Args:
        subgoals: ``(n, 2)`` subgoal positions, in order.
        goal: the primary goal ``(x, y)``.
        gain: action units per unit of x error; ``1 / max_speed`` (20 for the default
            env) is the time-optimal deadbeat controller.
        noise: std of the Gaussian noise added to the command.
        lag_steps: the user acts on the observation from this many steps ago.
        rng: random generator for the noise.
        radius: distance at which a subgoal counts as reached.

    Example:
        >>> user = XPositionUser([(1.0, 0.0)], goal=(0.0, 1.0), gain=20.0)
        >>> user.act(np.array([0.0, 0.0, 0.0, 1.0])).tolist()
        [1.0]
    """

    def __init__(self, subgoals: Sequence[Sequence[float]] | np.ndarray, goal, gain: float = 20.0,
                 noise: float = 0.0, lag_steps: int = 0, rng: np.random.Generator | None = None,
                 radius: float = 0.15):
        self.subgoals = np.asarray(subgoals, dtype=np.float64).reshape(-1, 2)
        self.goal = np.asarray(goal, dtype=np.float64).reshape(2)
        if gain <= 0:
            raise IODAError(f"gain must be positive, got {gain}")
        if noise < 0:
            raise IODAError(f"noise must be a non-negative std, got {noise}")
        lag_steps = check_int("lag_steps", lag_steps, low=0)
        if radius <= 0:
            raise IODAError(f"radius must be positive, got {radius}")
        self.gain, self.noise, self.radius = float(gain), float(noise), float(radius)
        self.lag_steps = int(lag_steps)
        self.rng = rng if rng is not None else np.random.default_rng()
        self.reset()

    def reset(self) -> None:
        """Forget progress and past observations (call at the start of an episode)."""
        self.subgoals_reached = 0
        self._seen: deque[np.ndarray] = deque(maxlen=self.lag_steps + 1)

    @property
    def done(self) -> bool:
        """Whether every subgoal has been reached."""
        return self.subgoals_reached >= len(self.subgoals)

    @property
    def current_target(self) -> np.ndarray:
        """The subgoal the user is steering to, or the goal once all are reached."""
        return self.goal if self.done else self.subgoals[self.subgoals_reached]

    def update(self, obs) -> int:
        """Mark the current subgoal reached if the robot is within ``radius``; returns the count."""
        pos = np.asarray(obs, dtype=np.float64).reshape(-1)[:2]
        if not self.done and np.linalg.norm(pos - self.current_target) <= self.radius:
            self.subgoals_reached += 1
        return self.subgoals_reached

    def observe(self, obs, info=None) -> None:
        """Mark the current subgoal reached once the robot is within ``radius`` of it."""
        self.update(obs)

    def act(self, obs, info=None) -> np.ndarray:
        """The x command, shape ``(1,)`` in ``[-1, 1]``, for the current observation."""
        self.update(obs)
        self._seen.append(np.asarray(obs, dtype=np.float64).reshape(-1))
        seen_x = self._seen[0][0]  # the oldest kept: lag_steps ago once the buffer is full
        command = self.gain * (self.current_target[0] - seen_x)
        if self.noise:
            command += self.rng.normal(0.0, self.noise)
        return np.clip(np.array([command]), -1.0, 1.0)
