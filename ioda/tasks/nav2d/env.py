"""A point robot that navigates to a goal inside a lane-shaped workspace (paper, Fig. 2).

The robot moves in the plane ``[-plane, plane]^2``; the grey workspace is the rectangle
``|x| <= workspace[0], |y| <= workspace[1]``. Starts and goals are drawn inside the
workspace, so a policy trained here only ever sees the plane outside it by exploring, or,
in the ``return`` variant, from the starts drawn outside it (``start_outside_prob``).

Reward per step: progress toward the goal, ``(d_prev - d) / max_speed``, minus a
``step_cost``, plus ``goal_bonus`` on arrival, minus ``leave_penalty`` while outside the
workspace; the ``return`` variant also pays ``y_penalty * |a_y|`` for moving along y
while outside.
"""

from __future__ import annotations

from typing import Any, ClassVar

import gymnasium as gym
import numpy as np

from ioda.core.errors import IODAError

VARIANTS = ("leave_penalty", "return")
WORKSPACE = (0.5, 2.5)
"""The workspace's default half-extents ``(wx, wy)``: the grey lane of Fig. 2."""
# Where training starts are drawn outside the workspace: the return variant has to learn
# to come back, the leave_penalty variant is only ever started inside (paper, Fig. 2b/2c).
DEFAULT_START_OUTSIDE = {"leave_penalty": 0.0, "return": 0.5}


def outside_workspace(states, workspace: tuple[float, float] = WORKSPACE) -> np.ndarray:
    """Per state ``(n, >= 2)``: is the position (the first two entries) outside the workspace?

    The workspace is ``|x| <= wx, |y| <= wy``, its edge inside. This is the label
    ``oracle_outside`` of the nav2d task; a known-quality detector computes the same.

    Example:
        >>> outside_workspace([[0.5, 0.0, 0.0, 0.0], [0.6, 0.0, 0.0, 0.0]]).tolist()
        [False, True]
    """
    pos = np.atleast_2d(np.asarray(states, dtype=np.float64))[:, :2]
    high = np.asarray(workspace, dtype=np.float32)  # the env's own bounds, float32
    return ~np.all((pos >= -high) & (pos <= high), axis=1)


class Nav2DEnv(gym.Env):
    """2D goal navigation with a workspace the policy is penalised for leaving.

    Observation: ``[x, y, goal_x, goal_y]`` (float32). Action: ``[vx, vy]`` in
    ``[-1, 1]^2``, scaled by ``max_speed`` (plane units per step).

    Args:
        variant: ``leave_penalty`` (Fig. 2b) or ``return`` (Fig. 2c).
        workspace: half-extents ``(wx, wy)`` of the workspace, centred at the origin.
        plane: half-width of the square plane the robot is confined to.
        max_speed: displacement per step along each axis at full command.
        goal_radius: the episode ends when the robot is this close to the goal.
        max_steps: the episode is truncated after this many steps.
        start_outside_prob: chance that a reset without a given start draws the start
            outside the workspace (default: 0 for ``leave_penalty``, 0.5 for ``return``).
        leave_penalty: reward lost per step outside the workspace.
        y_penalty: reward lost per unit of ``|a_y|`` outside the workspace (``return``).
        goal_bonus: reward for reaching the goal.
        step_cost: reward lost every step (keeps the policy from hovering near the goal).
        leave_terminates: leaving the workspace ends the episode (after its penalty), so
            training never visits the plane outside it.
        render_mode: ``None`` or ``rgb_array``.

    Example:
        >>> env = Nav2DEnv("return")
        >>> obs, _ = env.reset(seed=0, options={"start": (1.5, 0.0), "goal": (0.0, 1.0)})
        >>> env.in_workspace(obs)
        False
    """

    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["rgb_array"], "render_fps": 20}

    def __init__(self, variant: str = "leave_penalty", workspace: tuple[float, float] = WORKSPACE,
                 plane: float = 3.0, max_speed: float = 0.05, goal_radius: float = 0.1,
                 max_steps: int = 200, start_outside_prob: float | None = None,
                 leave_penalty: float = 1.0, y_penalty: float = 2.0, goal_bonus: float = 5.0,
                 step_cost: float = 0.25, leave_terminates: bool = False,
                 render_mode: str | None = None):
        if variant not in VARIANTS:
            raise IODAError(f"unknown variant {variant!r}; expected one of {VARIANTS}")
        wx, wy = (float(w) for w in workspace)
        if not (0 < wx < plane and 0 < wy < plane):
            raise IODAError(
                f"workspace half-extents {workspace} must be positive and inside the plane "
                f"half-width {plane}"
            )
        if render_mode not in (None, "rgb_array"):
            raise IODAError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        if start_outside_prob is None:
            start_outside_prob = DEFAULT_START_OUTSIDE[variant]
        if not 0.0 <= start_outside_prob <= 1.0:
            raise IODAError(f"start_outside_prob must be in [0, 1], got {start_outside_prob}")
        self.variant = variant
        self.workspace_low = np.array([-wx, -wy], dtype=np.float32)
        self.workspace_high = np.array([wx, wy], dtype=np.float32)
        self.plane = float(plane)
        self.max_speed = float(max_speed)
        self.goal_radius = float(goal_radius)
        self.max_steps = int(max_steps)
        self.start_outside_prob = float(start_outside_prob)
        self.leave_penalty = float(leave_penalty)
        self.y_penalty = float(y_penalty)
        self.goal_bonus = float(goal_bonus)
        self.step_cost = float(step_cost)
        self.leave_terminates = bool(leave_terminates)
        self.render_mode = render_mode
        self.observation_space = gym.spaces.Box(-self.plane, self.plane, shape=(4,),
                                                dtype=np.float32)
        self.action_space = gym.spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)
        self._pos = np.zeros(2)
        self._goal = np.zeros(2)
        self._steps = 0

    # -- geometry -------------------------------------------------------------------

    def in_workspace(self, obs_or_pos) -> bool:
        """Whether a position (or the position in an observation) lies in the workspace."""
        pos = np.asarray(obs_or_pos, dtype=np.float64).reshape(-1)[:2]
        return bool(np.all(pos >= self.workspace_low) and np.all(pos <= self.workspace_high))

    def outside(self, states) -> np.ndarray:
        """Per state ``(n, >= 2)``: outside this env's workspace.

        See [outside_workspace][ioda.tasks.nav2d.env.outside_workspace].
        """
        return outside_workspace(states, tuple(self.workspace_high))

    def sample_in_workspace(self, rng: np.random.Generator, margin: float = 0.05) -> np.ndarray:
        """A uniform point of the workspace, at least ``margin`` from its edge."""
        return rng.uniform(self.workspace_low + margin, self.workspace_high - margin)

    def _sample_outside(self) -> np.ndarray:
        while True:
            p = self.np_random.uniform(-self.plane, self.plane, size=2)
            if not self.in_workspace(p):
                return p

    def _point(self, value, label: str) -> np.ndarray:
        p = np.asarray(value, dtype=np.float64).reshape(-1)
        if p.shape != (2,) or not np.all(np.isfinite(p)) or np.any(np.abs(p) > self.plane):
            raise IODAError(
                f"options[{label!r}] must be a finite (x, y) inside the plane "
                f"[-{self.plane}, {self.plane}]^2, got {value!r}"
            )
        return p

    def _obs(self) -> np.ndarray:
        return np.concatenate([self._pos, self._goal]).astype(np.float32)

    # -- gymnasium API --------------------------------------------------------------

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """Start an episode; ``options`` may fix ``start`` and ``goal`` (anywhere in the plane)."""
        super().reset(seed=seed)
        options = options or {}
        unknown = sorted(set(options) - {"start", "goal"})
        if unknown:
            raise IODAError(f"unknown reset options {unknown}; accepted: 'start', 'goal'")
        if "goal" in options:
            self._goal = self._point(options["goal"], "goal")
        else:
            self._goal = self.sample_in_workspace(self.np_random)
        if "start" in options:
            self._pos = self._point(options["start"], "start")
        elif self.np_random.random() < self.start_outside_prob:
            self._pos = self._sample_outside()
        else:
            self._pos = self.sample_in_workspace(self.np_random)
        self._steps = 0
        return self._obs(), self._info()

    def step(self, action):
        a = np.clip(np.asarray(action, dtype=np.float64).reshape(2), -1.0, 1.0)
        d_prev = float(np.linalg.norm(self._pos - self._goal))
        self._pos = np.clip(self._pos + self.max_speed * a, -self.plane, self.plane)
        self._steps += 1
        d = float(np.linalg.norm(self._pos - self._goal))
        reward = (d_prev - d) / self.max_speed - self.step_cost
        outside = not self.in_workspace(self._pos)
        if outside:
            reward -= self.leave_penalty
            if self.variant == "return":
                reward -= self.y_penalty * abs(a[1])
        terminated = d <= self.goal_radius
        if terminated:
            reward += self.goal_bonus
        terminated = terminated or (outside and self.leave_terminates)
        truncated = not terminated and self._steps >= self.max_steps
        return self._obs(), float(reward), terminated, truncated, self._info()

    def _info(self) -> dict[str, Any]:
        return {"in_workspace": self.in_workspace(self._pos),
                "distance": float(np.linalg.norm(self._pos - self._goal))}

    # -- rendering ------------------------------------------------------------------

    def render(self, size: int = 240):
        """An ``(size, size, 3)`` uint8 image: plane white, workspace grey, goal red, robot blue."""
        if self.render_mode != "rgb_array":
            return None
        img = np.full((size, size, 3), 255, dtype=np.uint8)

        def px(p):  # plane coordinates -> (row, col); y grows upward
            col = (p[0] + self.plane) / (2 * self.plane) * (size - 1)
            row = (self.plane - p[1]) / (2 * self.plane) * (size - 1)
            return int(round(row)), int(round(col))

        (r0, c0), (r1, c1) = px(self.workspace_low), px(self.workspace_high)
        img[min(r0, r1):max(r0, r1) + 1, min(c0, c1):max(c0, c1) + 1] = 200
        rows, cols = np.mgrid[0:size, 0:size]
        for p, color, radius in ((self._goal, (220, 40, 40), 5), (self._pos, (40, 80, 220), 4)):
            r, c = px(p)
            img[(rows - r) ** 2 + (cols - c) ** 2 <= radius**2] = color
        return img
