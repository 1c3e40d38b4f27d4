"""Train the shipped Reacher policy: SAC on both joints, keeping the checkpoint that reaches best.

Example:
    python -m ioda_reacher.train --steps 50000 --seed 0 --out src/ioda_reacher/policies/sac.zip
"""

from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import torch
from ioda.core.files import atomic_path, atomic_write
from stable_baselines3 import SAC
from stable_baselines3.common.callbacks import BaseCallback
from tqdm.auto import tqdm

from ioda_reacher import arm

DEFAULT_STEPS = 50_000
CONTROL_WEIGHT = 0.1
"""Weight of the action cost in the training reward. Reacher-v5's default, 1, teaches a
timid policy that stops a few cm short of the target, where pushing on costs more than
the distance it would save."""


def final_distances(policy, episodes: int, seed: int) -> np.ndarray:
    """The fingertip-to-target distance after each of ``episodes`` full episodes of ``policy``.

    ``policy`` maps an observation to the full action; episode ``i`` is reset with seed
    ``seed + i``.
    """
    env = gym.make(arm.ENV_ID)
    out = np.empty(episodes)
    for i in range(episodes):
        obs, _ = env.reset(seed=seed + i)
        done = False
        while not done:
            obs, _, terminated, truncated, _ = env.step(np.clip(policy(obs), -1.0, 1.0))
            done = terminated or truncated
        out[i] = arm.distance(obs)
    env.close()
    return out


class BestCheckpoint(BaseCallback):
    """Show a tqdm bar; save the model whenever its mean final distance beats the best so far."""

    def __init__(self, total: int, out: Path, eval_freq: int, eval_episodes: int, eval_seed: int):
        super().__init__()
        self.total, self.out = total, out
        self.eval_freq, self.eval_episodes, self.eval_seed = eval_freq, eval_episodes, eval_seed
        self.best, self.best_step = np.inf, -1
        self.bar: tqdm | None = None

    def _on_training_start(self) -> None:
        self.bar = tqdm(total=self.total, desc="SAC", unit="step")

    def _on_step(self) -> bool:
        self.bar.update(1)
        if self.num_timesteps % self.eval_freq == 0 or self.num_timesteps == self.total:
            self._evaluate()
        return True

    def _evaluate(self) -> None:
        policy = lambda obs: self.model.predict(obs, deterministic=True)[0]  # noqa: E731
        score = float(final_distances(policy, self.eval_episodes, self.eval_seed).mean())
        self.bar.set_postfix(final_distance=f"{score:.4f}", best=f"{min(self.best, score):.4f}")
        if score < self.best:
            self.best, self.best_step = score, self.num_timesteps
            with atomic_path(self.out) as tmp:  # a crash mid-save leaves the old zip whole
                self.model.save(tmp)

    def _on_training_end(self) -> None:
        self.bar.close()


def train(steps: int, seed: int, out: str | os.PathLike, *, eval_freq: int | None = None,
          eval_episodes: int = 50, net_arch: tuple[int, ...] = (64, 64),
          learning_starts: int = 1000, control_weight: float = CONTROL_WEIGHT,
          gamma: float = 0.95, learning_rate: float = 1e-3) -> dict[str, Any]:
    """Train SAC on ``Reacher-v5`` (both joints) and write the best checkpoint to ``out``.

    Args:
        steps: environment steps of training.
        seed: seeds the model, the training env and (offset by 10000) the evaluation episodes.
        out: the ``.zip`` to write; a ``.json`` with the run's summary is written beside it.
        eval_freq: evaluate every this many steps (default: ``steps // 20``, at least 500).
        eval_episodes: episodes per evaluation.
        net_arch: hidden widths of the actor and the critics.
        learning_starts: random steps before learning begins (capped at ``steps // 2``).
        control_weight: ``Reacher-v5``'s ``reward_control_weight`` while training; the
            evaluation measures distance only.
        gamma: the discount; 0.95 (a horizon of about 20 steps, 0.4 s, about one swing
            of the arm) learns much faster here than SB3's 0.99.
        learning_rate: Adam's step size for the actor, the critics and the entropy weight.

    Returns:
        The run's summary: ``best_final_distance`` (mean over the evaluation episodes),
        ``best_step``, ``wall_seconds`` and the arguments.
    """
    if steps < 1:
        raise ValueError(f"steps must be a positive integer, got {steps}")
    out = Path(out)
    if out.suffix != ".zip":
        raise ValueError(f"out must be a .zip path, got {str(out)!r}")
    torch.set_num_threads(1)
    env = gym.make(arm.ENV_ID, reward_control_weight=control_weight)
    env.reset(seed=seed)
    env.action_space.seed(seed)
    model = SAC("MlpPolicy", env, seed=seed, verbose=0, buffer_size=min(steps, 200_000),
                learning_starts=min(learning_starts, steps // 2), batch_size=256,
                gamma=gamma, learning_rate=learning_rate,
                policy_kwargs={"net_arch": list(net_arch)}, device="cpu")
    callback = BestCheckpoint(steps, out, eval_freq or max(500, steps // 20), eval_episodes,
                              eval_seed=10_000 + seed)
    t0 = time.perf_counter()
    model.learn(total_timesteps=steps, callback=callback)
    summary = {"out": str(out), "env": arm.ENV_ID, "steps": steps, "seed": seed,
               "best_final_distance": callback.best, "best_step": callback.best_step,
               "eval_episodes": eval_episodes, "net_arch": list(net_arch),
               "control_weight": control_weight, "gamma": gamma, "learning_rate": learning_rate,
               "wall_seconds": round(time.perf_counter() - t0, 1)}
    text = json.dumps(summary, indent=2) + "\n"
    atomic_write(out.with_suffix(".json"), lambda f: f.write(text.encode()))
    return summary


def main(argv: list[str] | None = None) -> None:
    """Command-line entry point."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=DEFAULT_STEPS)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", required=True, help="path of the .zip to write")
    parser.add_argument("--eval-freq", type=int, default=None)
    parser.add_argument("--eval-episodes", type=int, default=50)
    parser.add_argument("--control-weight", type=float, default=CONTROL_WEIGHT,
                        help="weight of the action cost in the training reward")
    args = parser.parse_args(argv)
    summary = train(args.steps, args.seed, args.out, eval_freq=args.eval_freq,
                    eval_episodes=args.eval_episodes, control_weight=args.control_weight)
    print(json.dumps(summary, indent=2))


if __name__ == "__main__":
    main()
