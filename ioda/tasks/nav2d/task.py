"""The nav2d task plugin: the paper's Simulation Example (Fig. 2) inside ``ioda-bench``.

The user drives vx (action axis 0) toward subgoals outside the workspace and then the
goal; the SAC policy drives vy. STOP holds vy at zero while the robot is outside the
workspace. An episode succeeds when the robot reaches the goal after every subgoal.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from ioda.core.episode import Episode
from ioda.core.expectation import UserExpectation
from ioda.core.inputs import load_history, require_file
from ioda.core.partition import Partition
from ioda.core.policy_files import load_sac_actor
from ioda.core.task import Task, TaskSetup, Trial
from ioda.core.validation import IODAError
from ioda.tasks.nav2d import VARIANTS, history_path, policy_path
from ioda.tasks.nav2d.env import Nav2DEnv
from ioda.tasks.nav2d.users import XPositionUser, sample_subgoals

PARTITION = Partition(user_axes=[0], action_dim=2)  # the user drives vx, the policy vy


@dataclass
class Nav2DSetup(TaskSetup):
    """A nav2d run: the shared parts, and how many subgoals each episode has."""

    n_subgoals: int = 2


def user_effect(env: Nav2DEnv) -> Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray]:
    """W's user part: x moves by the user's command times ``max_speed``, inside the plane."""

    def effect(w: np.ndarray, s: np.ndarray, u: np.ndarray) -> np.ndarray:
        w[0] = s[0] + float(np.clip(u[0], -1.0, 1.0)) * env.max_speed
        w[:2] = np.clip(w[:2], -env.plane, env.plane)
        return w

    return effect


class Nav2D(Task):
    """2D navigation past subgoals outside the workspace (paper, Fig. 2).

    Config (``task.*``): ``variant`` (``leave_penalty`` or ``return``), ``max_steps``,
    ``n_subgoals``, ``policy`` and ``history`` (files; null = shipped), ``history_rollouts``.
    """

    name: ClassVar[str] = "nav2d"
    main_metric: ClassVar[str] = "success"
    lower_is_better: ClassVar[bool] = False
    time_metric: ClassVar[str] = "steps"
    settings: ClassVar[tuple[str, ...]] = ("variant",)
    default_user: ClassVar[str] = "x_position"
    conf_dir: ClassVar[Path] = Path(__file__).parent / "conf"
    columns: ClassVar[dict[str, str]] = {
        "variant": "the task variant (leave_penalty: Fig. 2b, return: Fig. 2c)",
        "success": "the user reached every subgoal, then the goal",
        "subgoals_reached": "subgoals reached, in order",
        "n_subgoals": "subgoals in the episode",
        "steps_to_success": "steps taken when successful (NaN otherwise)",
    }

    def setup(self, cfg) -> TaskSetup:
        variant = cfg.variant
        if variant not in VARIANTS:
            raise IODAError(f"unknown nav2d variant {variant!r}; available: {', '.join(VARIANTS)}")
        env = Nav2DEnv(variant, max_steps=int(cfg.max_steps))
        default = history_path(variant)
        history = load_history(cfg.history, default, f"python -m ioda.tasks.nav2d.history "
                               f"--variant {variant} --out {default}", cfg.history_rollouts)
        if history.dim != env.observation_space.shape[0]:
            raise IODAError(f"history states have dimension {history.dim}, but nav2d "
                            f"observations have {env.observation_space.shape[0]}")
        policy_file = require_file(cfg.policy, policy_path(variant), "policy",
                                   f"python -m ioda.tasks.nav2d.train --variant {variant} "
                                   f"--out {policy_path(variant)}")
        policy = load_sac_actor(policy_file)  # never unpickles: the zip is untrusted
        n_subgoals = cfg.n_subgoals
        if isinstance(n_subgoals, bool) or not isinstance(n_subgoals, int) or n_subgoals < 0:
            raise IODAError(f"task.n_subgoals={n_subgoals!r} must be an integer >= 0")
        return Nav2DSetup(env=env, policy=policy, history=history, partition=PARTITION,
                          max_steps=int(cfg.max_steps), n_subgoals=n_subgoals,
                          failure=lambda obs: not env.in_workspace(obs),
                          expectation=UserExpectation(history, user_effect(env)))

    def trial(self, setup: Nav2DSetup, make_user: Callable[..., XPositionUser],
              rng: np.random.Generator, *, seed: int, episode: int) -> Trial:
        env = setup.env
        layout = sample_subgoals(rng, env, n=setup.n_subgoals)
        user = make_user(subgoals=layout.subgoals, goal=layout.goal, rng=rng)

        def succeeded(obs, info) -> bool:
            return user.done and bool(np.linalg.norm(obs[:2] - user.goal) <= env.goal_radius)

        return Trial(user=user, reset_seed=int(rng.integers(2**31)),
                     reset_options={"goal": layout.goal, "start": layout.start},
                     succeeded=succeeded, extras={"layout": layout})

    def results(self, setup: TaskSetup, trial: Trial, episode: Episode) -> dict[str, Any]:
        layout = trial.extras["layout"]
        return {
            "subgoals_reached": trial.user.subgoals_reached,
            "n_subgoals": len(layout.subgoals),
            "success": episode.success,
            "steps_to_success": float(episode.steps) if episode.success else float("nan"),
            "trajectory": episode.observations[:, :2].astype(np.float64),
            "subgoals": layout.subgoals,
            "goal": layout.goal,
        }

    def report_figures(self, frame, root: Path, out_dir: Path) -> list[Path]:
        from ioda.tasks.nav2d.figures import plot_sweep

        drawn = plot_sweep(frame, root, Path(out_dir) / "nav2d_fig2.png")
        return [drawn] if drawn is not None else []
