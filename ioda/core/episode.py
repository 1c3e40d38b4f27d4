"""The one partitioned-control loop every task runs: user acts, controller acts, env steps, record.

```
obs = env.reset()
repeat:
    u = user.act(obs, info)                 # the user's axes
    obs', info = env.step(u)                # PartitionedControl: controller fills the robot's axes
    record ood, the detector's score, stop, imagined state, timing, d(W(s), s')
    until the task's success, the env's end, an env error or the step budget
```
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ioda.core.errors import IODAError
from ioda.core.expectation import UserExpectation
from ioda.core.validation import check_int
from ioda.core.wrapper import PartitionedControl


class User:
    """A simulated user: commands the user's axes from what it observes.

    Subclasses implement `act`; `reset` starts an episode and `observe`
    sees every new observation after the env stepped (both do nothing by default).
    """

    def reset(self) -> None:
        """Forget the last episode (called after the env's reset)."""

    def act(self, obs: np.ndarray, info: dict[str, Any]) -> np.ndarray:
        """The command ``(k,)`` on the user's ``k`` axes for the observation ``obs``."""
        raise NotImplementedError

    def observe(self, obs: np.ndarray, info: dict[str, Any]) -> None:
        """See the observation that followed the last command."""


@dataclass
class Episode:
    """What one episode recorded, step by step (``T`` steps).

    Attributes:
        observations: ``(T + 1, d)`` real observations, the reset's first.
        user_actions: ``(T, k)`` the user's commands.
        actions: ``(T, a)`` the full actions sent to the env (after clipping).
        rewards: ``(T,)``.
        ood: ``(T,)`` whether IODA flagged the state.
        detector_score: ``(T,)`` the detector's score of the real state (NaN without a
            detector).
        stopped: ``(T,)`` whether STOP held the robot's axes.
        index: ``(T,)`` row of D the policy saw instead (-1 when none).
        distance: ``(T,)`` distance to that row (0 when none).
        ioda_seconds: ``(T,)`` time the IODA step took.
        deviation: ``(T,)`` expectation deviation d(W(s), s') (NaN without an expectation).
        infos: ``T + 1`` info dicts, the reset's first.
        end: why it ended, one of ``success``, ``terminated``, ``truncated``,
            ``max_steps``, ``error``.
        error: the env's ``info["error"]`` when it reported one (that step is not recorded).
    """

    observations: np.ndarray
    user_actions: np.ndarray
    actions: np.ndarray
    rewards: np.ndarray
    ood: np.ndarray
    detector_score: np.ndarray
    stopped: np.ndarray
    index: np.ndarray
    distance: np.ndarray
    ioda_seconds: np.ndarray
    deviation: np.ndarray
    infos: list[dict[str, Any]] = field(repr=False)
    end: str
    error: str = ""

    @property
    def steps(self) -> int:
        """How many steps were recorded."""
        return len(self.ood)

    @property
    def success(self) -> bool:
        """Whether the task's success predicate ended the episode."""
        return self.end == "success"

    def summary(self) -> dict[str, Any]:
        """The per-episode columns every task reports, and the ``ood`` flags and ``detector_score``."""
        steps = self.steps
        return {
            "steps": steps,
            "ood_fraction": float(self.ood.mean()) if steps else float("nan"),
            "stopped_fraction": float(self.stopped.mean()) if steps else float("nan"),
            "ioda_ms_per_step": float(self.ioda_seconds.mean() * 1e3) if steps else 0.0,
            "expectation_deviation": (float(np.nanmean(self.deviation))
                                      if steps and not np.isnan(self.deviation).all()
                                      else float("nan")),
            "end": self.end,
            "ood": self.ood.copy(),
            "detector_score": self.detector_score.copy(),
        }


def check_observation(obs, shape: tuple[int, ...] | None, step: int) -> tuple[int, ...]:
    """Refuse an env observation that is not finite or changed shape; its shape.

    Under ``ioda`` the step refuses a NaN state; under ``rl`` and ``stop`` nothing did, and
    a NaN-tolerant policy recorded NaN trajectories. Checked here, for every condition.
    """
    arr = np.asarray(obs)
    when = "at reset" if step == 0 else f"after step {step}"
    if shape is not None and arr.shape != shape:
        raise IODAError(f"the env's observation {when} has shape {arr.shape}, the reset's had "
                        f"{shape}; an episode's observations must keep one shape")
    if arr.dtype.kind in "fc" and not np.isfinite(arr).all():
        bad = np.argwhere(~np.isfinite(arr))[0]
        raise IODAError(f"the env's observation {when} is not finite: entry {tuple(int(i) for i in bad)} "
                        f"is {arr[tuple(bad)]} (NaN and inf are refused under every condition)")
    return arr.shape


def run_episode(env: PartitionedControl, user: User, max_steps: int, *, seed: int | None = None,
                options: dict[str, Any] | None = None,
                expectation: UserExpectation | None = None,
                succeeded: Callable[[np.ndarray, dict[str, Any]], bool] | None = None) -> Episode:
    """Run ``user`` and the wrapped controller until success, the env's end or ``max_steps``.

    Args:
        env: the task's env wrapped in [ioda.PartitionedControl][]; reset here.
        user: the simulated (or live) user; reset here after the env.
        max_steps: the step budget of the episode.
        seed: seed of the env's reset.
        options: options of the env's reset.
        expectation: the user's expected next state W, for the expectation deviation.
        succeeded: ``(obs, info) -> bool`` on each new observation; True ends the episode
            as a success (after ``user.observe``).

    Returns:
        The recorded [ioda.core.episode.Episode][].
    """
    if not isinstance(env, PartitionedControl):
        raise IODAError(f"run_episode needs the env wrapped in ioda.PartitionedControl, got "
                        f"{type(env).__name__}")
    if not isinstance(user, User):
        raise IODAError(f"run_episode needs a user that subclasses ioda.User (it gives reset and "
                        f"observe; implement act(obs, info)), got {type(user).__name__}")
    check_int("max_steps", max_steps, low=1)
    obs, info = env.reset(seed=seed, options=options)
    shape = check_observation(obs, None, 0)
    user.reset()
    observations, infos = [np.asarray(obs).copy()], [info]
    users, actions, rewards, ood, score, stopped, index, distance, seconds, deviation = (
        [] for _ in range(10))
    end, error = "max_steps", ""
    for _ in range(max_steps):
        u = np.asarray(user.act(obs, info), dtype=np.float64).reshape(-1)
        next_obs, reward, terminated, truncated, info = env.step(u)
        if "error" in info:  # the simulation failed: this step's numbers mean nothing
            end, error = "error", str(info["error"])
            break
        check_observation(next_obs, shape, len(users) + 1)
        step = info["ioda"]
        users.append(u)
        actions.append(env.last_action)
        rewards.append(float(reward))
        ood.append(step["ood"])
        score.append(np.nan if step["score"] is None else step["score"])
        stopped.append(step["stopped"])
        index.append(step["index"])
        distance.append(step["distance"])
        seconds.append(env.last_ioda_seconds)
        deviation.append(np.nan if expectation is None else expectation.deviation(obs, u, next_obs))
        observations.append(np.asarray(next_obs).copy())
        infos.append(info)
        obs = next_obs
        user.observe(obs, info)
        if succeeded is not None and succeeded(obs, info):
            end = "success"
            break
        if terminated or truncated:
            end = "terminated" if terminated else "truncated"
            break
    n_user = len(env.controller.partition.user_axes)
    return Episode(
        observations=np.array(observations),
        user_actions=np.array(users, dtype=np.float64).reshape(-1, n_user),
        actions=np.array(actions, dtype=np.float64).reshape(-1, env.controller.partition.action_dim),
        rewards=np.array(rewards, dtype=np.float64),
        ood=np.array(ood, dtype=bool),
        detector_score=np.array(score, dtype=np.float64),
        stopped=np.array(stopped, dtype=bool),
        index=np.array(index, dtype=np.int64),
        distance=np.array(distance, dtype=np.float64),
        ioda_seconds=np.array(seconds, dtype=np.float64),
        deviation=np.array(deviation, dtype=np.float64),
        infos=infos,
        end=end,
        error=error,
    )
