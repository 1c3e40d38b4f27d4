"""The reacher task plugin: the user turns the shoulder, the policy works the elbow.

Every episode runs Reacher's whole 50-step horizon from a seeded reset (a random target
within 0.2 of the shoulder); the arm must reach the target and stay there. Conditions:
``rl`` (the policy sees the real state), ``stop`` (the elbow's torque is held at zero while
[MovingAway][ioda_reacher.stop.MovingAway] holds) and ``ioda``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
from ioda import Episode, IODAError, Partition, Task, TaskSetup, Trial, User, UserExpectation
from ioda.core.inputs import load_history, require_file
from ioda.core.policy_files import load_sac_actor
from ioda.core.validation import check_float, check_int

from ioda_reacher import HISTORY, POLICY, arm
from ioda_reacher.expectation import shoulder_response, user_effect
from ioda_reacher.stop import MovingAway

PARTITION = Partition(user_axes=[0], action_dim=arm.ACTION_DIM)  # user: shoulder; policy: elbow
TRAIN_COMMAND = "python -m ioda_reacher.train --steps 50000 --seed 0 --out {path}"
HISTORY_COMMAND = "python -m ioda_reacher.history --rollouts 100 --seed 0 --out {path}"


@dataclass
class ReacherSetup(TaskSetup):
    """A reacher run: the shared parts, and how close to the target counts as reached (m)."""

    success_radius: float = 0.02


class Reacher(Task):
    """Reach a random target with gymnasium's two-link ``Reacher-v5`` arm, the user on the shoulder.

    Config (``task.*``): ``max_steps``, ``success_radius``, ``stop_distance``, ``stop_speed``,
    ``policy`` and ``history`` (files; null = shipped), ``history_rollouts``.
    """

    name: ClassVar[str] = "reacher"
    main_metric: ClassVar[str] = "final_distance"
    lower_is_better: ClassVar[bool] = True
    time_metric: ClassVar[str] = "steps_to_reach"
    default_user: ClassVar[str] = "reacher_shoulder"
    conf_dir: ClassVar[Path] = Path(__file__).parent / "conf"
    columns: ClassVar[dict[str, str]] = {
        "final_distance": "fingertip-to-target distance after the last step (m)",
        "success": "the final distance is within task.success_radius",
        "min_distance": "the closest the fingertip came to the target (m)",
        "mean_distance": "fingertip-to-target distance averaged over the episode's steps (m)",
        "steps_to_reach": "first step within task.success_radius (max_steps when never)",
    }

    def setup(self, cfg) -> ReacherSetup:
        import gymnasium as gym

        # ioda-bench types task.yaml by its defaults (task.max_steps=abc does not compose);
        # what is left to check is the range.
        max_steps = check_int("task.max_steps", cfg.max_steps, low=1)
        success_radius = check_float("task.success_radius", cfg.success_radius, low=0)
        failure = MovingAway(check_float("task.stop_distance", cfg.stop_distance, low=0),
                             check_float("task.stop_speed", cfg.stop_speed, low=0))
        history = load_history(cfg.history, HISTORY,
                               HISTORY_COMMAND.format(path=cfg.history or HISTORY),
                               cfg.history_rollouts)
        response = shoulder_response(history)  # also checks that D holds reacher states
        policy_file = require_file(cfg.policy, POLICY, "policy",
                                   TRAIN_COMMAND.format(path=cfg.policy or POLICY))
        policy = load_sac_actor(policy_file)  # never unpickles: the zip is untrusted
        if (policy.obs_dim, policy.action_dim) != (arm.OBS_DIM, arm.ACTION_DIM):
            raise IODAError(f"{policy_file.name} is not a Reacher-v5 policy: it maps {policy.obs_dim} "
                            f"observations to {policy.action_dim} actions, Reacher-v5 has "
                            f"{arm.OBS_DIM} and {arm.ACTION_DIM}")
        env = gym.make(arm.ENV_ID, max_episode_steps=max_steps)
        return ReacherSetup(env=env, policy=policy, history=history, partition=PARTITION,
                            max_steps=max_steps, failure=failure,
                            expectation=UserExpectation(history, user_effect(response)),
                            success_radius=success_radius)

    def trial(self, setup: ReacherSetup, make_user: Callable[..., User], rng: np.random.Generator,
              *, seed: int, episode: int) -> Trial:
        return Trial(user=make_user(rng=rng), reset_seed=int(rng.integers(2**31)))

    def results(self, setup: ReacherSetup, trial: Trial, episode: Episode) -> dict[str, Any]:
        distances = arm.distance(episode.observations)
        reached = np.flatnonzero(distances[1:] <= setup.success_radius)
        return {
            "final_distance": float(distances[-1]),
            "success": bool(distances[-1] <= setup.success_radius),
            "min_distance": float(distances.min()),
            "mean_distance": float(distances[1:].mean()) if episode.steps else float("nan"),
            "steps_to_reach": float(reached[0] + 1 if len(reached) else setup.max_steps),
            "distance": distances.astype(np.float32),
            "fingertip": arm.fingertip(arm.angles(episode.observations)).astype(np.float32),
            "target": episode.observations[0, arm.TARGET].astype(np.float32),
        }

    def report_figures(self, frame, root: Path, out_dir: Path) -> list[Path]:
        from ioda_reacher.figures import plot_distances

        drawn = plot_distances(frame, root, Path(out_dir) / "reacher_distances.png")
        return [drawn] if drawn is not None else []
