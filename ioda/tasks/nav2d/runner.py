"""The nav2d task inside ``ioda-bench``: load everything once, then run episodes."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from omegaconf import DictConfig
from stable_baselines3 import SAC

from ioda.bench.configs import build_step
from ioda.bench.inputs import load_history, require_file
from ioda.core.controller import Controller, sb3_policy
from ioda.core.history import History
from ioda.core.partition import Partition
from ioda.core.step import IODA
from ioda.core.validation import IODAError
from ioda.tasks.nav2d import VARIANTS, history_path, policy_path
from ioda.tasks.nav2d.env import Nav2DEnv
from ioda.tasks.nav2d.episode import run_episode
from ioda.tasks.nav2d.expectation import UserExpectation
from ioda.tasks.nav2d.user import XPositionUser, sample_subgoals

USERS = ("auto", "x_position")
PARTITION = Partition(user_axes=[0], action_dim=2)  # the user drives vx, the policy vy


@dataclass
class Context:
    """What every episode of one run shares."""

    env: Nav2DEnv
    policy: Any
    history: History
    step: IODA | None
    expectation: UserExpectation


def load_task_history(cfg: DictConfig) -> History:
    """The variant's history D, limited to ``task.history_rollouts`` rollouts when set."""
    default = history_path(cfg.task.variant)
    command = f"python -m ioda.tasks.nav2d.collect --variant {cfg.task.variant} --out {default}"
    return load_history(cfg.task.history, default, command, cfg.task.history_rollouts)


def prepare(cfg: DictConfig) -> Context:
    """Check the config and load the policy, the history and the IODA step."""
    variant = cfg.task.variant
    if variant not in VARIANTS:
        raise IODAError(f"unknown nav2d variant {variant!r}; available: {', '.join(VARIANTS)}")
    if cfg.user.name not in USERS:
        raise IODAError(f"nav2d has no user {cfg.user.name!r}; available: {', '.join(USERS)}")
    env = Nav2DEnv(variant, max_steps=int(cfg.task.max_steps))
    history = load_task_history(cfg)
    if history.dim != env.observation_space.shape[0]:
        raise IODAError(
            f"history states have dimension {history.dim}, but nav2d observations have "
            f"{env.observation_space.shape[0]}"
        )
    policy_file = require_file(cfg.task.policy, policy_path(variant), "policy",
                        f"python -m ioda.tasks.nav2d.train --variant {variant} --out {policy_path(variant)}")
    policy = sb3_policy(SAC.load(policy_file, device="cpu"))
    step = build_step(cfg, history)
    return Context(env, policy, history, step, UserExpectation(history, env))


def run_trial(ctx: Context, cfg: DictConfig, episode: int) -> dict[str, Any]:
    """One seeded episode: a fresh layout of subgoals and goal, the user, the condition."""
    rng = np.random.default_rng([int(cfg.seed), episode])
    layout = sample_subgoals(rng, ctx.env, n=int(cfg.task.n_subgoals))
    user = XPositionUser(layout.subgoals, layout.goal, gain=float(cfg.user.get("gain", 20.0)),
                         noise=float(cfg.user.noise), lag_steps=int(cfg.user.lag_steps), rng=rng)
    controller = Controller(ctx.policy, PARTITION, cfg.condition.name, ioda=ctx.step,
                            failure=lambda obs: not ctx.env.in_workspace(obs))
    result = run_episode(ctx.env, controller, user, int(cfg.task.max_steps), start=layout.start,
                         seed=int(rng.integers(2**31)), expectation=ctx.expectation)
    result["subgoals"] = layout.subgoals
    result["goal"] = layout.goal
    return result
