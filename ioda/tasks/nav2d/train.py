"""Train the Nav2D policy of one variant with SAC, keeping the checkpoint that succeeds most.

Example:
    python -m ioda.tasks.nav2d.train --variant leave_penalty --steps 40000 --seed 0 \
        --out ioda/tasks/nav2d/policies/leave_penalty.zip
"""

from __future__ import annotations

import argparse
import io
import json
import os
import time
from pathlib import Path
from typing import Any

import numpy as np
import torch
from stable_baselines3 import SAC
from stable_baselines3.common.callbacks import BaseCallback
from tqdm.auto import tqdm

from ioda.core.files import atomic_write
from ioda.core.validation import IODAError
from ioda.tasks.nav2d.env import VARIANTS, Nav2DEnv

# Steps the shipped policies were trained for (each reaches 100% success on its own task).
DEFAULT_STEPS = {"leave_penalty": 40_000, "return": 60_000}


def evaluate(model, env: Nav2DEnv, episodes: int, seed: int) -> tuple[float, float]:
    """Success rate and mean return of the deterministic policy over seeded episodes."""
    successes, returns = 0, []
    for i in range(episodes):
        obs, _ = env.reset(seed=seed + i)
        total, done = 0.0, False
        while not done:
            action, _ = model.predict(obs, deterministic=True)
            obs, reward, terminated, truncated, _ = env.step(action)
            total += reward
            done = terminated or truncated
        successes += int(terminated)
        returns.append(total)
    return successes / episodes, float(np.mean(returns))


class BestCheckpoint(BaseCallback):
    """Show a tqdm bar and save the model whenever periodic evaluation beats the best so far.

    Checkpoints are ranked by success rate, then by mean return.
    """

    def __init__(self, total: int, out: Path, eval_env: Nav2DEnv, eval_freq: int,
                 eval_episodes: int, eval_seed: int):
        super().__init__()
        self.total, self.out, self.eval_env = total, out, eval_env
        self.eval_freq, self.eval_episodes, self.eval_seed = eval_freq, eval_episodes, eval_seed
        self.best: tuple[float, float] = (-np.inf, -np.inf)
        self.best_step = -1
        self.bar: tqdm | None = None

    def _on_training_start(self) -> None:
        self.bar = tqdm(total=self.total, desc="SAC", unit="step")

    def _on_step(self) -> bool:
        self.bar.update(1)
        if self.num_timesteps % self.eval_freq == 0 or self.num_timesteps == self.total:
            self._evaluate()
        return True

    def _evaluate(self) -> None:
        score = evaluate(self.model, self.eval_env, self.eval_episodes, self.eval_seed)
        self.bar.set_postfix(success=f"{score[0]:.2f}", ret=f"{score[1]:.1f}",
                             best=f"{max(self.best[0], score[0]):.2f}")
        if score > self.best:
            self.best, self.best_step = score, self.num_timesteps
            buf = io.BytesIO()
            self.model.save(buf)
            atomic_write(self.out, lambda f: f.write(buf.getvalue()))

    def _on_training_end(self) -> None:
        self.bar.close()


def train(variant: str, steps: int, seed: int, out: str | os.PathLike, *,
          eval_freq: int | None = None, eval_episodes: int = 100,
          net_arch: tuple[int, ...] = (64, 64), env_kwargs: dict[str, Any] | None = None,
          learning_starts: int = 1000) -> dict[str, Any]:
    """Train SAC on ``variant`` for ``steps`` steps and write the best checkpoint to ``out``.

    Args:
        variant: ``leave_penalty`` or ``return``.
        steps: environment steps of training.
        seed: seeds the model, the training env and (offset) the evaluation episodes.
        out: the ``.zip`` to write; a ``.json`` with the run's summary is written beside it.
        eval_freq: evaluate every this many steps (default: ``steps // 20``, at least 100).
        eval_episodes: episodes per evaluation.
        net_arch: hidden widths of the actor and critics.
        env_kwargs: extra `Nav2DEnv` arguments.
        learning_starts: random steps before learning begins (capped at ``steps // 2``).

    Returns:
        ``{"out", "best_success", "best_return", "best_step", "steps", "seed", "variant",
        "wall_seconds"}``.
    """
    if variant not in VARIANTS:
        raise IODAError(f"unknown variant {variant!r}; expected one of {VARIANTS}")
    if steps < 1:
        raise IODAError(f"steps must be a positive integer, got {steps}")
    out = Path(out)
    if out.suffix != ".zip":
        raise IODAError(f"out must be a .zip path, got {str(out)!r}")
    torch.set_num_threads(1)
    kwargs = {"variant": variant, **(env_kwargs or {})}
    env, eval_env = Nav2DEnv(**kwargs), Nav2DEnv(**kwargs)
    env.reset(seed=seed)
    env.action_space.seed(seed)
    model = SAC("MlpPolicy", env, seed=seed, verbose=0, buffer_size=min(steps, 200_000),
                learning_starts=min(learning_starts, steps // 2), batch_size=256,
                policy_kwargs={"net_arch": list(net_arch)}, device="cpu")
    callback = BestCheckpoint(steps, out, eval_env, eval_freq or max(100, steps // 20),
                              eval_episodes, eval_seed=10_000 + seed)
    t0 = time.perf_counter()
    model.learn(total_timesteps=steps, callback=callback)
    summary = {"out": str(out), "variant": variant, "steps": steps, "seed": seed,
               "best_success": callback.best[0], "best_return": callback.best[1],
               "best_step": callback.best_step, "eval_episodes": eval_episodes,
               "net_arch": list(net_arch),
               "env_kwargs": kwargs, "wall_seconds": round(time.perf_counter() - t0, 1)}
    text = json.dumps(summary, indent=2) + "\n"
    atomic_write(out.with_suffix(".json"), lambda f: f.write(text.encode()))
    return summary


def main(argv: list[str] | None = None) -> None:
    """Command-line entry point."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--variant", required=True, choices=VARIANTS)
    parser.add_argument("--steps", type=int, default=None,
                        help=f"training steps (default per variant: {DEFAULT_STEPS})")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", required=True, help="path of the .zip to write")
    parser.add_argument("--eval-freq", type=int, default=None)
    parser.add_argument("--eval-episodes", type=int, default=100)
    args = parser.parse_args(argv)
    steps = args.steps or DEFAULT_STEPS[args.variant]
    summary = train(args.variant, steps, args.seed, args.out, eval_freq=args.eval_freq,
                    eval_episodes=args.eval_episodes)
    print(json.dumps(summary, indent=2))


if __name__ == "__main__":
    main()
