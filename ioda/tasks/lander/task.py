"""The lander task plugin: partitioned LunarLander with the shared-autonomy literature's pilots.

The user's pilot drives the side engines (action axis 1), choosing where to land; the SAC
policy drives the main engine (axis 0), landing softly. The policy was trained, and D
recorded, with a pilot steering to the pad ([ioda.tasks.lander.train][]); at a level's
targets off the pad ([ioda.tasks.lander.levels][]) the lander flies where the policy was
never shown what to do. STOP cuts the main engine while the lander is laterally outside
D's extent. Each episode reports success, the continuous score of
[ioda.tasks.lander.score][], crashes and fuel, and three per-step oracle labels:

- ``oracle_outside``: the state's L1 distance to the nearest state of D exceeds D's own
  spread (the 99th percentile of D's states' distances to the nearest state of another
  rollout of D);
- ``oracle_behaviour``: the main engine's throttle at the real state and at its nearest
  state of D (L1, exact) differ by more than ``task.behaviour_tolerance``;
- ``oracle_failure``: every step of an episode that crashes (none of one that does not),
  for lead-time measures.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
from scipy.spatial import cKDTree

from ioda.core.dynamics import PhaseExpectation
from ioda.core.episode import Episode, User
from ioda.core.errors import IODAError
from ioda.core.history import History
from ioda.core.inputs import load_history, require_file
from ioda.core.partition import Partition
from ioda.core.task import Task, TaskSetup, Trial
from ioda.core.validation import check_float, check_int
from ioda.tasks.lander import history_path, policy_path
from ioda.tasks.lander.env import LanderEnv
from ioda.tasks.lander.levels import get_level
from ioda.tasks.lander.policy import MainEngine, load_actor
from ioda.tasks.lander.score import score, touchdown_speed

PARTITION = Partition(user_axes=[1], action_dim=2)  # the user: side engines; the policy: main
OUTSIDE_QUANTILE = 0.99


@dataclass
class LanderSetup(TaskSetup):
    """A lander run: the shared parts, the level's targets, and what labels each step.

    Attributes:
        level: the level's name.
        target_range: range of the target's distance from the pad's centre.
        radius: how close to the target a landing succeeds.
        policy_seed: which shipped policy (its training seed); -1 for a given file.
        behaviour_tolerance: the throttle difference that makes ``oracle_behaviour``.
        nearest: exact index of D's states (L1 queries), for the oracle labels.
        outside_distance: the L1 distance to D over which ``oracle_outside`` holds.
        lateral_extent: D's largest ``|x|``; STOP cuts the main engine beyond it.
    """

    level: str = "pad"
    target_range: tuple[float, float] = (0.0, 0.1)
    radius: float = 0.15
    policy_seed: int = 0
    behaviour_tolerance: float = 0.25
    nearest: Any = None
    outside_distance: float = float("inf")
    lateral_extent: float = 1.0


def throttle(actions: np.ndarray) -> np.ndarray:
    """The main engine's power of each action: 0 at or below 0, else ``0.5 + 0.5 * a``."""
    a = np.clip(np.asarray(actions, dtype=np.float64), -1.0, 1.0)
    return np.where(a > 0, 0.5 + 0.5 * a, 0.0)


def phase(states: np.ndarray) -> np.ndarray:
    """The lander's phase of the task: its altitude and vertical speed (y, vy)."""
    return states[:, [1, 3]]


def user_effect(w: np.ndarray, s: np.ndarray, u: np.ndarray) -> np.ndarray:
    """W's user part: x moves by its current speed (the user steers it; one step is vx / 100)."""
    w[0] = s[0] + s[2] / 100.0
    return w


def outside_distance(history: History, nearest: cKDTree, quantile: float = OUTSIDE_QUANTILE,
                     sample: int = 2000, seed: int = 0) -> float:
    """D's spread: a quantile of its states' L1 distances to the nearest state of another rollout.

    A seeded sample of ``sample`` states of D is queried; a state whose 64 nearest all lie
    in its own rollout counts at the 64th's distance.
    """
    rng = np.random.default_rng(seed)
    rows = rng.choice(len(history), size=min(sample, len(history)), replace=False)
    k = min(64, len(history))
    dist, index = nearest.query(history.states[rows], k=k, p=1)
    dist, index = dist.reshape(len(rows), k), index.reshape(len(rows), k)
    other = history.episode_ids[index] != history.episode_ids[rows][:, None]
    first = np.where(other.any(axis=1), other.argmax(axis=1), k - 1)
    return float(np.quantile(dist[np.arange(len(rows)), first], quantile))


class Lander(Task):
    """Partitioned LunarLander: the user picks where to land, the policy lands softly.

    Config (``task.*``): ``level`` (``pad``, ``near``, ``far``, ``sparse``),
    ``policy_seed``, ``max_steps``, the level's axes (null for the level's value):
    ``target_range``, ``history_rollouts``; ``radius`` (of success), ``policy`` and
    ``history`` (files; null = shipped), ``behaviour_tolerance`` (of ``oracle_behaviour``).
    """

    name: ClassVar[str] = "lander"
    main_metric: ClassVar[str] = "score"
    lower_is_better: ClassVar[bool] = False
    time_metric: ClassVar[str] = "steps"
    settings: ClassVar[tuple[str, ...]] = ("level",)
    default_user: ClassVar[str] = "lander_ideal"
    conf_dir: ClassVar[Path] = Path(__file__).parent / "conf"
    columns: ClassVar[dict[str, str]] = {
        "level": "the severity level (ioda.tasks.lander.levels)",
        "policy_seed": "the training seed of the policy (-1: a policy file given)",
        "score": "(1 - crashed) x proximity x softness x economy, in [0, 1] "
                 "(ioda.tasks.lander.score)",
        "success": "at rest on both legs within radius of the target, not crashed",
        "crashed": "the body touched the ground or the lander left the world",
        "landed": "at rest on both legs, not crashed (anywhere)",
        "target": "the user's landing target (observation x; the pad spans [-0.2, 0.2])",
        "miss_distance": "|final x - target|",
        "touchdown_speed": "speed the step before a leg first touched (NaN: never touched)",
        "fuel": "main-engine throttle summed over the episode, over max_steps",
        "crash_step": "the step the episode crashed at (NaN: no crash)",
        "failure_step": "the index of the step that crashed (-1: no crash), for the detection "
                        "lead time",
        "oracle_outside": "per step: L1 distance to D's nearest state over D's own spread",
        "oracle_behaviour": "per step: the main engine's throttle at s and at its nearest "
                            "state of D differ by more than behaviour_tolerance",
        "oracle_failure": "per step: the episode crashes (every step of a crashing episode)",
    }

    def setup(self, cfg) -> TaskSetup:
        level = get_level(cfg.level)
        seed = check_int("task.policy_seed", cfg.get("policy_seed"), low=0)
        rollouts = cfg.get("history_rollouts")
        rollouts = level.history_rollouts if rollouts is None else rollouts
        history = load_history(cfg.history, history_path(seed),
                               f"python -m ioda.tasks.lander.history --policy-seed {seed}", rollouts)
        env = LanderEnv()
        if history.dim != env.observation_space.shape[0]:
            raise IODAError(f"history states have dimension {history.dim}, but lander "
                            f"observations have {env.observation_space.shape[0]}")
        policy_file = require_file(cfg.policy, policy_path(seed), "policy",
                                   f"python -m ioda.tasks.lander.train --seed {seed}")
        policy = MainEngine(load_actor(policy_file))
        target = _target_range(cfg.get("target_range"), level.target)
        nearest = cKDTree(history.states)
        extent = float(np.abs(history.states[:, 0]).max())
        return LanderSetup(
            env=env, policy=policy, history=history, partition=PARTITION,
            max_steps=check_int("task.max_steps", cfg.max_steps, low=1),
            failure=lambda obs: abs(float(obs[0])) > extent,
            expectation=PhaseExpectation(history, user_effect, features=phase),
            level=level.name, target_range=target,
            radius=check_float("task.radius", cfg.radius, low=0, low_open=True),
            policy_seed=seed if cfg.policy is None else -1,
            behaviour_tolerance=check_float("task.behaviour_tolerance", cfg.behaviour_tolerance,
                                            low=0, low_open=True),
            nearest=nearest, outside_distance=outside_distance(history, nearest),
            lateral_extent=extent, load_critic=_critic_loader(policy_file))

    def trial(self, setup: LanderSetup, make_user: Callable[..., User], rng: np.random.Generator,
              *, seed: int, episode: int) -> Trial:
        low, high = setup.target_range
        target = float(rng.choice([-1.0, 1.0]) * rng.uniform(low, high))
        user = make_user(target=target, rng=rng)
        radius = setup.radius

        def succeeded(obs, info) -> bool:
            return bool(info.get("landed")) and abs(float(obs[0]) - target) <= radius

        return Trial(user=user, reset_seed=int(rng.integers(2**31)),
                     reset_options={"target": target}, succeeded=succeeded,
                     extras={"target": target})

    def results(self, setup: LanderSetup, trial: Trial, episode: Episode) -> dict[str, Any]:
        target = trial.extras["target"]
        obs = episode.observations.astype(np.float64)
        states = obs[:-1]
        last = episode.infos[-1]
        crashed, landed = bool(last.get("crashed")), bool(last.get("landed"))
        power = np.array([info.get("main_power", 0.0) for info in episode.infos[1:]])
        fuel = float(power.sum() / setup.max_steps)
        touch = touchdown_speed(obs)
        miss = abs(float(obs[-1, 0]) - target)
        return {
            "policy_seed": setup.policy_seed,
            "score": score(obs[-1, 0], target, crashed, landed, touch, fuel,
                           episode.steps / setup.max_steps),
            "success": episode.success,
            "crashed": crashed,
            "landed": landed,
            "target": target,
            "miss_distance": miss,
            "touchdown_speed": touch,
            "fuel": fuel,
            "crash_step": float(episode.steps) if crashed else float("nan"),
            "failure_step": episode.steps - 1 if crashed else -1,
            "trajectory": obs[:, :2],
            "oracle_outside": self.outside(setup, states),
            "oracle_behaviour": self.behaviour_changes(setup, states),
            "oracle_failure": np.full(len(states), crashed, dtype=bool),
        }

    @staticmethod
    def outside(setup: LanderSetup, states: np.ndarray) -> np.ndarray:
        """Per state: its L1 distance to D's nearest state exceeds ``setup.outside_distance``."""
        if len(states) == 0:
            return np.zeros(0, dtype=bool)
        dist, _ = setup.nearest.query(states, k=1, p=1)
        return np.asarray(dist) > setup.outside_distance

    @staticmethod
    def behaviour_changes(setup: LanderSetup, states: np.ndarray) -> np.ndarray:
        """Per state: the main engine's throttle differs at the nearest state of D (L1)."""
        if len(states) == 0:
            return np.zeros(0, dtype=bool)
        _, index = setup.nearest.query(states, k=1, p=1)
        real = throttle(setup.policy(states)[:, 0])
        familiar = throttle(setup.policy(setup.history.states[index])[:, 0])
        return np.abs(real - familiar) > setup.behaviour_tolerance

    def replay_options(self, cfg, history, episode: int) -> dict[str, Any]:
        """D's rollouts aimed at the pad's middle: replay them with the target there."""
        return {"target": 0.0}


def _target_range(value, default: tuple[float, float]) -> tuple[float, float]:
    if value is None:
        return default
    pair = tuple(float(v) for v in value)
    if len(pair) != 2 or not 0 <= pair[0] <= pair[1] <= 0.95:
        raise IODAError(f"task.target_range={list(value)!r} must be [low, high] with "
                        "0 <= low <= high <= 0.95 (distance of the target from the pad's centre)")
    return pair


def _critic_loader(policy_file):
    """Loads the critic shipped beside the actor (``*_critic.npz``); None if there is none."""
    from ioda.tasks.lander.policy import MainEngineCritic, critic_path_of, load_critic

    path = critic_path_of(policy_file)
    if not path.is_file():
        return None
    return lambda: MainEngineCritic(load_critic(path))
