"""One partitioned-control episode of the user's task, and its metrics."""

from __future__ import annotations

from typing import Any

import numpy as np

from ioda.core.controller import Controller
from ioda.tasks.nav2d.expectation import UserExpectation
from ioda.tasks.nav2d.user import XPositionUser


def run_episode(env, controller: Controller, user: XPositionUser, max_steps: int = 300, *,
                start=None, seed: int | None = None,
                expectation: UserExpectation | None = None) -> dict[str, Any]:
    """Run the user (axis 0, vx) and the controller (axis 1, vy) until success or time-out.

    The episode ends when the robot reaches the goal after every subgoal (success), when
    the env terminates (the goal was reached with subgoals left: failure) or truncates,
    or after ``max_steps`` steps. Give the env a ``max_steps`` of its own at least as large.

    Args:
        env: a Nav2D env (wrapped or not); reset here with the user's goal.
        controller: the partitioned controller of one condition.
        user: the simulated user; reset here.
        max_steps: the step budget of the episode.
        start: where the robot starts; drawn by the env when ``None``.
        seed: seed of the env's reset.
        expectation: the user's expectation W, for ``expectation_deviation`` (NaN without).

    Returns:
        ``subgoals_reached``, ``n_subgoals``, ``success``, ``steps`` (taken),
        ``steps_to_success`` (NaN unless success), ``ood_fraction``, ``stopped_fraction``,
        ``ioda_ms_per_step``, ``expectation_deviation`` (mean L1 d(W(s), s')),
        ``trajectory`` ``(steps + 1, 2)`` positions and ``ood`` ``(steps,)`` flags.
    """
    if not isinstance(max_steps, int | np.integer) or max_steps < 1:
        raise ValueError(f"max_steps must be a positive integer, got {max_steps!r}")
    base = env.unwrapped
    options = {"goal": user.goal} if start is None else {"goal": user.goal, "start": start}
    obs, _ = env.reset(seed=seed, options=options)
    user.reset()
    positions, ood, stopped, ioda_s, deviations = [obs[:2].copy()], [], [], [], []
    success = False
    for _ in range(max_steps):
        u = user.act(obs)
        action, info = controller.act(obs, u)
        action = np.clip(action, -1.0, 1.0).astype(np.float32)
        next_obs, _, terminated, truncated, _ = env.step(action)
        if expectation is not None:
            deviations.append(expectation.deviation(obs, u, next_obs))
        ood.append(info["ood"])
        stopped.append(info["stopped"])
        ioda_s.append(info["ioda_seconds"])
        positions.append(next_obs[:2].copy())
        obs = next_obs
        user.update(obs)
        at_goal = np.linalg.norm(obs[:2] - user.goal) <= base.goal_radius
        if user.done and at_goal:
            success = True
            break
        if terminated or truncated:
            break
    steps = len(ood)
    return {
        "subgoals_reached": user.subgoals_reached,
        "n_subgoals": len(user.subgoals),
        "success": success,
        "steps": steps,
        "steps_to_success": float(steps) if success else float("nan"),
        "ood_fraction": float(np.mean(ood)),
        "stopped_fraction": float(np.mean(stopped)),
        "ioda_ms_per_step": float(np.mean(ioda_s) * 1e3),
        "expectation_deviation": float(np.mean(deviations)) if deviations else float("nan"),
        "trajectory": np.array(positions),
        "ood": np.array(ood, dtype=bool),
    }
