"""What the tasks' policy training shares: one rollout loop, its evaluation, the best checkpoint.

Each task's ``train.py`` still reads top to bottom (its env, its SAC settings, its score);
the pieces every task would otherwise repeat live here, once:

- [rollout][ioda.core.training.rollout]: one episode of a deterministic ``policy(obs) ->
  action``, recorded (training, evaluation and history collection all roll out this way);
- [evaluate][ioda.core.training.evaluate]: rollouts from consecutive seeds, their success
  rate and mean return;
- [BestCheckpoint][ioda.core.training.BestCheckpoint]: evaluate every ``eval_every`` steps
  of stable-baselines3 training and keep the best model, written whole.

This is not [ioda.run_episode][ioda.core.episode.run_episode], which runs a user and the
partitioned controller: here the policy drives every axis, as in training.
stable-baselines3 is imported only where a checkpoint is handed to it, so importing this
module (and ``import ioda``) loads neither it nor torch.
"""

from __future__ import annotations

import io
import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np

from ioda.core.controller import sb3_policy
from ioda.core.files import atomic_write
from ioda.core.validation import check_int

Policy = Callable[[np.ndarray], np.ndarray]


@dataclass
class Rollout:
    """One episode of a policy acting alone (``T`` steps).

    Attributes:
        observations: ``T + 1`` observations, the reset's first.
        actions: ``T`` actions, as sent to the env.
        rewards: ``T`` rewards.
        infos: ``T + 1`` info dicts, the reset's first.
        ret: the return, summed in step order.
        terminated: whether the env terminated the episode (else it was truncated).
    """

    observations: list[np.ndarray]
    actions: list[np.ndarray]
    rewards: list[float]
    infos: list[dict[str, Any]]
    ret: float
    terminated: bool

    @property
    def steps(self) -> int:
        """How many steps the episode took."""
        return len(self.actions)

    @property
    def final_info(self) -> dict[str, Any]:
        """The info of the last step (the reset's for an episode of no step)."""
        return self.infos[-1]


def rollout(policy: Policy, env, seed: int | None, options: dict[str, Any] | None = None, *,
            clip: bool = False) -> Rollout:
    """Reset ``env`` with ``seed`` and ``options`` and step ``policy`` until it terminates or truncates.

    Args:
        policy: ``obs -> action`` (deterministic; an SB3 model through
            [sb3_policy][ioda.core.controller.sb3_policy]).
        env: a gymnasium env (not wrapped in [ioda.PartitionedControl][]).
        seed: seed of the reset.
        options: options of the reset.
        clip: cast each action to the action space's dtype and clip it to its bounds before
            stepping (and record it so), as a history records what was sent.

    Returns:
        The recorded [Rollout][ioda.core.training.Rollout]. An env that reports
        ``info["error"]`` ends its episode itself; the caller decides what that means.
    """
    obs, info = env.reset(seed=seed, options=options)
    space = env.action_space
    observations, actions, rewards, infos = [obs], [], [], [info]
    ret, done, terminated = 0.0, False, False
    while not done:
        action = policy(obs)
        if clip:
            action = np.clip(np.asarray(action, dtype=space.dtype), space.low, space.high)
        obs, reward, terminated, truncated, info = env.step(action)
        ret += reward
        observations.append(obs)
        actions.append(action)
        rewards.append(reward)
        infos.append(info)
        done = terminated or truncated
    return Rollout(observations, actions, rewards, infos, ret, bool(terminated))


@dataclass(frozen=True)
class Evaluation:
    """Rollouts from consecutive seeds, and how well they did."""

    rollouts: list[Rollout]
    success: float
    """Fraction of the rollouts that succeeded."""
    mean_return: float
    """Mean of their returns."""


def evaluate(policy: Policy, env, episodes: int, seed: int,
             succeeded: Callable[[Rollout], bool]) -> Evaluation:
    """Roll ``policy`` out ``episodes`` times, episode ``i`` reset with seed ``seed + i``.

    Args:
        policy: ``obs -> action``, deterministic.
        env: the env to evaluate on (reset before each episode).
        episodes: how many episodes, >= 1.
        seed: seed of the first episode's reset.
        succeeded: whether a rollout did the task (e.g. its final info's ``is_success``).
    """
    episodes = check_int("episodes", episodes, low=1)
    runs = [rollout(policy, env, seed + i) for i in range(episodes)]
    return Evaluation(runs, float(np.mean([bool(succeeded(r)) for r in runs])),
                      float(np.mean([r.ret for r in runs])))


class BestCheckpoint:
    """Evaluate the model during SB3 training and keep the best one at ``out``.

    Every ``eval_every`` steps (and at the last step) ``evaluate`` judges the deterministic
    policy; when ``score`` of the result beats the best so far (the first always does), the
    model is written to ``out`` whole, so ``out`` always holds a complete zip. Hand it to SB3
    with [callback][ioda.core.training.BestCheckpoint.callback].

    Args:
        out: the ``.zip`` to keep the best model in.
        total: the training's steps (the progress bar's length; the last step is evaluated).
        eval_every: steps between evaluations, >= 1.
        evaluate: ``policy -> result`` (a dict) for the policy ``obs -> action``.
        score: ``result -> key``; keys compare as tuples (e.g. success, then return).
        schedule: ``(steps so far, training VecEnv) -> None``, called at the start and at
            every step before any evaluation (e.g. a curriculum); None: nothing.
        progress: show a progress bar and one line per evaluation.
        desc: the progress bar's label.

    Attributes:
        history: each evaluation's result, with ``step`` added, and ``saved: True`` on
            those that were written.
        best: the best key so far (None before the first evaluation).
        best_step: the step of the best evaluation (-1 before the first).
    """

    def __init__(self, out: str | os.PathLike, total: int, eval_every: int,
                 evaluate: Callable[[Policy], dict[str, Any]],
                 score: Callable[[dict[str, Any]], Sequence[float]],
                 schedule: Callable[[int, Any], None] | None = None, progress: bool = True,
                 desc: str = "SAC"):
        self.out, self.total = Path(out), check_int("total", total, low=1)
        self.eval_every = check_int("eval_every", eval_every, low=1)
        self.evaluate, self.score, self.schedule = evaluate, score, schedule
        self.progress, self.desc = progress, desc
        self.history: list[dict[str, Any]] = []
        self.best: tuple[float, ...] | None = None
        self.best_step = -1
        self._next_eval = self.eval_every
        self._bar = None

    @property
    def best_result(self) -> dict[str, Any] | None:
        """The result of the evaluation whose model ``out`` holds (None before the first)."""
        return next((h for h in reversed(self.history) if h.get("saved")), None)

    def callback(self):
        """This checkpoint as a stable-baselines3 callback, for ``model.learn(callback=...)``."""
        return _sb3_callback_type()(self)

    def start(self, steps: int, env) -> None:
        """Training starts (``steps`` done before, the training ``env``)."""
        from tqdm.auto import tqdm

        self._bar = tqdm(total=self.total, desc=self.desc, unit="step", mininterval=2.0,
                         disable=not self.progress)
        if self.schedule is not None:
            self.schedule(steps, env)

    def step(self, model, steps: int, env) -> None:
        """One step of all of ``env``'s environments is done; ``steps`` so far."""
        self._bar.update(env.num_envs)
        if self.schedule is not None:
            self.schedule(steps, env)
        if steps >= self._next_eval or steps >= self.total:
            self._next_eval += self.eval_every
            self._check(model, steps)

    def end(self) -> None:
        """Training ended."""
        if self._bar is not None:
            self._bar.close()

    def _check(self, model, steps: int) -> None:
        result = self.evaluate(sb3_policy(model))
        result["step"] = steps
        self.history.append(result)
        key = tuple(self.score(result))
        if self.best is None or key > self.best:
            self.best, self.best_step = key, steps
            result["saved"] = True
            buffer = io.BytesIO()
            model.save(buffer)
            atomic_write(self.out, lambda f: f.write(buffer.getvalue()))
        if self.progress:
            self._bar.set_postfix(score=key[0], best=self.best[0])
            self._bar.write(f"step {steps}: {result}")


@cache
def _sb3_callback_type():
    """The SB3 callback class that drives a [BestCheckpoint][ioda.core.training.BestCheckpoint]."""
    from stable_baselines3.common.callbacks import BaseCallback

    class CheckpointCallback(BaseCallback):
        def __init__(self, checkpoint: BestCheckpoint):
            super().__init__()
            self.checkpoint = checkpoint

        def _on_training_start(self) -> None:
            self.checkpoint.start(self.num_timesteps, self.training_env)

        def _on_step(self) -> bool:
            self.checkpoint.step(self.model, self.num_timesteps, self.training_env)
            return True

        def _on_training_end(self) -> None:
            self.checkpoint.end()

    return CheckpointCallback
