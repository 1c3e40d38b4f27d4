"""The nav2d task plugin: the paper's Simulation Example (Fig. 2) inside ``ioda-bench``.

The user drives vx (action axis 0) toward subgoals outside the workspace and then the
goal; the SAC policy drives vy. STOP holds vy at zero while the robot is outside the
workspace. An episode succeeds when the robot reaches the goal after every subgoal.

A run picks a severity level ([ioda.tasks.nav2d.levels][]) and one of the shipped
policies (``task.policy_seed``), with the history D of that policy's own rollouts. Each
episode reports binary success and the continuous score of [ioda.tasks.nav2d.score][],
which rankings use; each step gets two oracle labels, against which the detector's
score is measured ([ioda.core.detection][]):

- ``oracle_outside``: the robot is outside the workspace, where the policy was never
  shown what to do;
- ``oracle_behaviour``: the policy's y command at the real state differs by more than
  ``task.behaviour_tolerance`` from its command at the nearest state of D (L1, exact):
  projecting the state would change what the robot does;
- ``oracle_wrong``: the policy's y command at the real state is not what the user
  expects of it (see [wrong_commands][ioda.tasks.nav2d.task.wrong_commands]).

An episode's ``intervention_cost`` is the share of its steps that IODA projected while
the unaltered policy was right there (flagged and not ``oracle_wrong``): what
over-flagging costs.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
from scipy.spatial import cKDTree

from ioda.core.dynamics import PhaseExpectation
from ioda.core.episode import Episode
from ioda.core.errors import IODAError
from ioda.core.expectation import UserExpectation
from ioda.core.inputs import load_history, require_file
from ioda.core.lead_time import failure_step
from ioda.core.partition import Partition
from ioda.core.policy_files import load_sac_actor
from ioda.core.sac_critic import load_sac_critic
from ioda.core.task import Task, TaskSetup, Trial
from ioda.core.validation import check_int
from ioda.tasks.nav2d import VARIANTS, history_path, policy_path
from ioda.tasks.nav2d.env import Nav2DEnv
from ioda.tasks.nav2d.levels import Level, get_level, within_goal_band
from ioda.tasks.nav2d.score import optimal_steps, progress, score
from ioda.tasks.nav2d.users import Layout, XPositionUser, sample_subgoals

PARTITION = Partition(user_axes=[0], action_dim=2)  # the user drives vx, the policy vy


@dataclass
class Nav2DSetup(TaskSetup):
    """A nav2d run: the shared parts, the level's layout, and what labels each step.

    Attributes:
        n_subgoals: subgoals per episode.
        margin: range of a subgoal's distance beyond the workspace's x-edge.
        level: the level's name.
        policy_seed: which shipped policy (its training seed); -1 for a given file.
        behaviour_tolerance: the y-command difference that makes ``oracle_behaviour``.
        wrong_tolerance: the distance from the time-optimal y command that makes
            ``oracle_wrong``.
        nearest: exact L1 index of D's states, for ``oracle_behaviour``.
        nn_expectation: the nearest-neighbour W of [ioda.core.expectation][], reported
            beside the independent one for comparison.
    """

    n_subgoals: int = 2
    margin: tuple[float, float] = (0.2, 0.45)
    level: str = "near"
    policy_seed: int = 0
    behaviour_tolerance: float = 0.25
    wrong_tolerance: float = 0.5
    nearest: Any = None
    nn_expectation: UserExpectation | None = None


def user_effect(env: Nav2DEnv) -> Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray]:
    """W's user part: x moves by the user's command times ``max_speed``, inside the plane."""

    def effect(w: np.ndarray, s: np.ndarray, u: np.ndarray) -> np.ndarray:
        w[0] = s[0] + float(np.clip(u[0], -1.0, 1.0)) * env.max_speed
        w[:2] = np.clip(w[:2], -env.plane, env.plane)
        return w

    return effect


def phase(states: np.ndarray) -> np.ndarray:
    """nav2d's phase of the task: how far the goal still is along y, ``goal_y - y``."""
    return states[:, 3:4] - states[:, 1:2]


def _int(cfg, key: str, minimum: int):
    value = cfg.get(key)
    return None if value is None else check_int(f"task.{key} (or null)", value, low=minimum)


def _positive(cfg, key: str) -> float:
    value = float(cfg.get(key))
    if not value > 0:
        raise IODAError(f"task.{key}={value!r} must be positive")
    return value


def _margin(value, level: Level) -> tuple[float, float]:
    if value is None:
        return level.margin
    margin = tuple(float(v) for v in value)
    if len(margin) != 2 or not 0 < margin[0] <= margin[1]:
        raise IODAError(f"task.subgoal_margin={list(value)!r} must be [low, high] with "
                        "0 < low <= high (plane units beyond the workspace's edge)")
    return margin


class Nav2D(Task):
    """2D navigation past subgoals outside the workspace (paper, Fig. 2).

    Config (``task.*``): ``variant`` (``leave_penalty`` or ``return``), ``level``
    (``near``, ``mid``, ``sparse``, ``far``, ``unseen_goals``), ``policy_seed``,
    ``max_steps``, and the level's axes, each null for the level's value:
    ``n_subgoals``, ``subgoal_margin``, ``history_rollouts``, ``history_goal_band``;
    ``policy`` and ``history`` (files; null = shipped); ``behaviour_tolerance`` and
    ``wrong_tolerance`` (of the oracle labels).
    """

    name: ClassVar[str] = "nav2d"
    main_metric: ClassVar[str] = "score"
    lower_is_better: ClassVar[bool] = False
    time_metric: ClassVar[str] = "steps"
    settings: ClassVar[tuple[str, ...]] = ("variant", "level")
    default_user: ClassVar[str] = "x_position"
    conf_dir: ClassVar[Path] = Path(__file__).parent / "conf"
    columns: ClassVar[dict[str, str]] = {
        "variant": "the task variant (leave_penalty: Fig. 2b, return: Fig. 2c)",
        "level": "the severity level (ioda.tasks.nav2d.levels)",
        "policy_seed": "the training seed of the policy (-1: a policy file given)",
        "score": "progress x optimal steps / max(steps, optimal steps), in [0, 1]",
        "success": "the user reached every subgoal, then the goal",
        "progress": "targets reached plus the part of the way to the next, over targets",
        "optimal_steps": "steps of the user-only optimum (both axes driven optimally)",
        "time_ratio": "optimal steps / steps when successful (NaN otherwise)",
        "subgoals_reached": "subgoals reached, in order",
        "n_subgoals": "subgoals in the episode",
        "steps_to_success": "steps taken when successful (NaN otherwise)",
        "nn_expectation_deviation": "d(W(s), s') with the nearest-neighbour W IODA projects "
                                    "with (circular; expectation_deviation is independent)",
        "intervention_cost": "share of steps projected where the unaltered policy was right "
                             "(flagged and not oracle_wrong)",
        "failure_step": "of an episode that did not succeed, its first step with oracle_wrong "
                        "(-1: it succeeded); the failure that lead time counts back from",
        "oracle_outside": "per step: the robot is outside the workspace",
        "oracle_behaviour": "per step: the policy's y command at s and at its nearest state "
                            "of D differ by more than behaviour_tolerance",
        "oracle_wrong": "per step: the policy's y command at s is more than wrong_tolerance "
                        "from the time-optimal one toward the goal (ioda.tasks.nav2d.task."
                        "wrong_commands)",
    }

    def setup(self, cfg) -> TaskSetup:
        variant = cfg.variant
        if variant not in VARIANTS:
            raise IODAError(f"unknown nav2d variant {variant!r}; available: {', '.join(VARIANTS)}")
        level = get_level(cfg.level)
        seed = check_int("task.policy_seed", cfg.get("policy_seed"), low=0)
        env = Nav2DEnv(variant, max_steps=int(cfg.max_steps), plane=level.plane)
        rollouts = _int(cfg, "history_rollouts", 1)
        default = history_path(variant, seed)
        history = load_history(cfg.history, default, f"python -m ioda.tasks.nav2d.history "
                               f"--variant {variant} --policy-seed {seed}",
                               rollouts if rollouts is not None else level.history_rollouts)
        band = cfg.get("history_goal_band")
        band = level.history_goal_band if band is None else band
        if band is not None:
            history = within_goal_band(history, band)
        if history.dim != env.observation_space.shape[0]:
            raise IODAError(f"history states have dimension {history.dim}, but nav2d "
                            f"observations have {env.observation_space.shape[0]}")
        policy_file = require_file(cfg.policy, policy_path(variant, seed), "policy",
                                   f"python -m ioda.tasks.nav2d.train --variant {variant} "
                                   f"--seed {seed}")
        policy = load_sac_actor(policy_file)  # never unpickles: the zip is untrusted
        n_subgoals = _int(cfg, "n_subgoals", 0)
        tolerance = _positive(cfg, "behaviour_tolerance")
        wrong_tolerance = _positive(cfg, "wrong_tolerance")
        effect = user_effect(env)
        return Nav2DSetup(
            env=env, policy=policy, history=history, partition=PARTITION,
            max_steps=int(cfg.max_steps),
            n_subgoals=level.n_subgoals if n_subgoals is None else n_subgoals,
            margin=_margin(cfg.get("subgoal_margin"), level), level=level.name,
            policy_seed=seed if cfg.policy is None else -1, behaviour_tolerance=tolerance,
            wrong_tolerance=wrong_tolerance,
            failure=lambda obs: not env.in_workspace(obs),
            expectation=PhaseExpectation(history, effect, features=phase),
            nearest=cKDTree(history.states), nn_expectation=UserExpectation(history, effect),
            load_critic=functools.partial(load_sac_critic, policy_file))

    def trial(self, setup: Nav2DSetup, make_user: Callable[..., XPositionUser],
              rng: np.random.Generator, *, seed: int, episode: int) -> Trial:
        env = setup.env
        layout = sample_subgoals(rng, env, n=setup.n_subgoals, margin=setup.margin)
        user = make_user(subgoals=layout.subgoals, goal=layout.goal, rng=rng)

        def succeeded(obs, info) -> bool:
            return user.done and bool(np.linalg.norm(obs[:2] - user.goal) <= env.goal_radius)

        return Trial(user=user, reset_seed=int(rng.integers(2**31)),
                     reset_options={"goal": layout.goal, "start": layout.start},
                     succeeded=succeeded, extras=layout_extras(layout, user.radius, env))

    def results(self, setup: Nav2DSetup, trial: Trial, episode: Episode) -> dict[str, Any]:
        layout, extras = trial.extras["layout"], trial.extras
        path = episode.observations[:, :2].astype(np.float64)
        reached = trial.user.subgoals_reached + int(episode.success)
        done = progress(path, extras["targets"], extras["radii"], reached)
        optimum = extras["optimal_steps"]
        states = episode.observations[:-1].astype(np.float64)
        commands = _commands(setup.policy, states)
        wrong = wrong_commands(setup.env, states, commands, setup.wrong_tolerance)
        row = {
            "policy_seed": setup.policy_seed,
            "score": score(done, episode.steps, optimum),
            "success": episode.success,
            "progress": done,
            "optimal_steps": optimum,
            "time_ratio": optimum / episode.steps if episode.success else float("nan"),
            "subgoals_reached": trial.user.subgoals_reached,
            "n_subgoals": len(layout.subgoals),
            "steps_to_success": float(episode.steps) if episode.success else float("nan"),
            "nn_expectation_deviation": _mean_deviation(setup.nn_expectation, episode),
            "intervention_cost": (float(np.mean(episode.ood & ~wrong)) if episode.steps
                                  else float("nan")),
            "failure_step": failure_step(not episode.success, wrong),
            "trajectory": path,
            "subgoals": layout.subgoals,
            "goal": layout.goal,
            "oracle_outside": setup.env.outside(states),
            "oracle_behaviour": self.behaviour_changes(setup, states, commands),
            "oracle_wrong": wrong,
        }
        return row

    @staticmethod
    def behaviour_changes(setup: Nav2DSetup, states: np.ndarray,
                          commands: np.ndarray | None = None) -> np.ndarray:
        """Per state: the policy's robot-axis command differs at the nearest state of D.

        The difference is the largest over the robot's axes, compared with
        ``setup.behaviour_tolerance``. ``commands``: the policy's actions at ``states``,
        when already computed.
        """
        if len(states) == 0:
            return np.zeros(0, dtype=bool)
        _, index = setup.nearest.query(states, k=1, p=1)
        nearest = setup.history.states[index]
        axes = list(setup.partition.robot_axes)
        real = _commands(setup.policy, states) if commands is None else commands
        familiar = _commands(setup.policy, nearest)
        return np.abs(real[:, axes] - familiar[:, axes]).max(axis=1) > setup.behaviour_tolerance

    def replay_options(self, cfg, history, episode: int) -> dict[str, Any]:
        """Start at episode ``episode``'s first position, toward its goal (both in its first state)."""
        first = history.states[history.episode_rows(episode)[0]]
        return {"start": first[:2].astype(np.float64), "goal": first[2:4].astype(np.float64)}

    def report_figures(self, frame, root: Path, out_dir: Path) -> list[Path]:
        from ioda.tasks.nav2d.figures import plot_sweep

        drawn = plot_sweep(frame, root, Path(out_dir) / "nav2d_fig2.png")
        return [drawn] if drawn is not None else []


def wrong_commands(env: Nav2DEnv, states: np.ndarray, commands: np.ndarray,
                   tolerance: float = 0.5) -> np.ndarray:
    """Per state: the policy's y command is not what the user expects of the robot.

    The user expects y to keep moving toward the goal as in every rollout they watched
    (the subgoals are laid out for exactly that), so a command is right when it is
    within ``tolerance`` of the time-optimal y command, ``clip((goal_y - y) /
    max_speed, -1, 1)``, or when y is within ``goal_radius`` of the goal's and the
    command keeps it there. Nearly every state of the shipped histories is right by
    this rule (97-99.8% per policy); the user's own axis, x, plays no part.

    Args:
        env: the task's env (its ``max_speed`` and ``goal_radius``).
        states: ``(n, 4)`` real states ``[x, y, goal_x, goal_y]``.
        commands: ``(n, 2)`` the policy's actions at ``states`` (clipped to [-1, 1] here).
        tolerance: how far from the optimal y command a right one may be (action units).
    """
    gap = states[:, 3] - states[:, 1]
    vy = np.clip(commands[:, 1], -1.0, 1.0)
    optimal = np.clip(gap / env.max_speed, -1.0, 1.0)
    level = (np.abs(gap) <= env.goal_radius) & (np.abs(gap - env.max_speed * vy) <= env.goal_radius)
    return ~((np.abs(vy - optimal) <= tolerance) | level)


def _commands(policy: Callable[[np.ndarray], np.ndarray], states: np.ndarray) -> np.ndarray:
    """The policy's actions at ``states``, ``(n, a)`` float64 (``(0, 2)`` for no state)."""
    if len(states) == 0:
        return np.zeros((0, PARTITION.action_dim))
    return np.asarray(policy(states), dtype=np.float64).reshape(len(states), -1)


def layout_extras(layout: Layout, subgoal_radius: float, env: Nav2DEnv) -> dict[str, Any]:
    """What ``results`` needs of an episode's layout: its targets, their radii, the optimum."""
    targets = np.vstack([layout.subgoals, layout.goal[None]])
    radii = [subgoal_radius] * len(layout.subgoals) + [env.goal_radius]
    return {"layout": layout, "targets": targets, "radii": radii,
            "optimal_steps": optimal_steps(layout.start, targets, radii, env.max_speed)}


def _mean_deviation(expectation: UserExpectation | None, episode: Episode) -> float:
    if expectation is None or episode.steps == 0:
        return float("nan")
    obs, users = episode.observations, episode.user_actions
    return float(np.mean([expectation.deviation(obs[t], users[t], obs[t + 1])
                          for t in range(episode.steps)]))
