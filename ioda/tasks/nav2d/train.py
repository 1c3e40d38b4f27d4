"""Train a nav2d policy with SAC, in the one setup every shipped policy was trained with.

The setup (`SETUP`): SAC with 64x64 networks for 30,000 steps, one gradient step per
step, 1,000 random steps first, batches of 256, keeping the checkpoint that succeeds
most on 100 evaluation episodes of the training task (evaluated every 1,500 steps; the
rollout, evaluation and checkpoint are [ioda.core.training][]'s). The variants differ
only where the paper's do (Fig. 2b, 2c): ``leave_penalty`` starts inside and
its training episodes end when the robot leaves the workspace, so training never
visits the plane outside; ``return`` starts outside half the time and pays for y motion
there. The study behind that choice is ``benchmarks/nav2d_training_study.py``.

Example:
    python -m ioda.tasks.nav2d.train --variant leave_penalty --seed 0
"""

from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path
from typing import Any

from ioda.core import training
from ioda.core.errors import IODAError
from ioda.core.files import atomic_write
from ioda.core.validation import check_int
from ioda.tasks.nav2d import policy_path
from ioda.tasks.nav2d.env import VARIANTS, Nav2DEnv

SETUP: dict[str, Any] = {"steps": 30_000, "n_envs": 1, "net_arch": (64, 64),
                         "learning_starts": 1000, "eval_freq": 1500, "eval_episodes": 100}
"""The training setup of every shipped policy."""
ENV_KWARGS: dict[str, dict[str, Any]] = {"leave_penalty": {"leave_terminates": True},
                                         "return": {}}
"""Per variant, how its training env differs from the task's (the variant's definition)."""


def evaluate(policy: training.Policy, env: Nav2DEnv, episodes: int, seed: int) -> dict[str, float]:
    """``success`` (the fraction of episodes that reach the goal) and ``mean_return`` of
    ``policy(obs) -> action`` on ``env``, episode ``i`` reset with seed ``seed + i``."""
    runs = training.evaluate(policy, env, episodes, seed,
                             succeeded=lambda r: r.final_info["distance"] <= env.goal_radius)
    return {"success": runs.success, "mean_return": runs.mean_return}


def score(result: dict[str, float]) -> tuple[float, float]:
    """A checkpoint's rank: success rate, then mean return."""
    return result["success"], result["mean_return"]


def train(variant: str, seed: int, out: str | os.PathLike, *, steps: int = SETUP["steps"],
          n_envs: int = SETUP["n_envs"], net_arch: tuple[int, ...] = SETUP["net_arch"],
          env_kwargs: dict[str, Any] | None = None,
          learning_starts: int = SETUP["learning_starts"], eval_freq: int = SETUP["eval_freq"],
          eval_episodes: int = SETUP["eval_episodes"], progress: bool = True) -> dict[str, Any]:
    """Train SAC on ``variant`` and write the best checkpoint to ``out``.

    The defaults are the shipped policies' setup (`SETUP`, `ENV_KWARGS`).

    Args:
        variant: ``leave_penalty`` or ``return``.
        seed: seeds the model, the training env and (offset) the evaluation episodes.
        out: the ``.zip`` to write; a ``.json`` with the run's summary is written beside it.
        steps: environment steps of training (transitions, over all envs).
        n_envs: environments stepped side by side; one gradient step per step of all.
        net_arch: hidden widths of the actor and critics.
        env_kwargs: `Nav2DEnv` arguments of the training env (default: the variant's
            `ENV_KWARGS`); evaluation uses the same env.
        learning_starts: random steps before learning begins (capped at ``steps // 2``).
        eval_freq: evaluate every this many steps (and at the end).
        eval_episodes: episodes per evaluation.
        progress: show a progress bar.

    Returns:
        ``{"file", "variant", "seed", "steps", "best_success", "best_return",
        "best_step", "net_arch", "env_kwargs", "wall_seconds", ...}``.
    """
    if variant not in VARIANTS:
        raise IODAError(f"unknown variant {variant!r}; expected one of {VARIANTS}")
    check_int("steps", steps, low=1)
    out = Path(out)
    if out.suffix != ".zip":
        raise IODAError(f"out must be a .zip path, got {str(out)!r}")
    import torch
    from stable_baselines3 import SAC
    from stable_baselines3.common.env_util import make_vec_env

    torch.set_num_threads(1)
    kwargs = {"variant": variant, **(ENV_KWARGS[variant] if env_kwargs is None else env_kwargs)}
    env = make_vec_env(Nav2DEnv, n_envs=n_envs, seed=seed, env_kwargs=kwargs)
    eval_env = Nav2DEnv(**kwargs)
    model = SAC("MlpPolicy", env, seed=seed, verbose=0, buffer_size=min(steps, 200_000),
                learning_starts=min(learning_starts, steps // 2), batch_size=256,
                policy_kwargs={"net_arch": list(net_arch)}, device="cpu")
    checkpoint = training.BestCheckpoint(
        out, steps, max(1, min(eval_freq, steps)),
        lambda policy: evaluate(policy, eval_env, eval_episodes, 10_000 + seed), score,
        progress=progress)
    t0 = time.perf_counter()
    model.learn(total_timesteps=steps, callback=checkpoint.callback())
    summary = {"file": out.name, "variant": variant, "seed": seed, "steps": steps,
               "best_success": checkpoint.best[0], "best_return": checkpoint.best[1],
               "best_step": checkpoint.best_step, "eval_episodes": eval_episodes,
               "eval_freq": eval_freq, "learning_starts": learning_starts, "n_envs": n_envs,
               "net_arch": list(net_arch), "env_kwargs": kwargs,
               "wall_seconds": round(time.perf_counter() - t0, 1)}
    text = json.dumps(summary, indent=2) + "\n"
    atomic_write(out.with_suffix(".json"), lambda f: f.write(text.encode()))
    return summary


def main(argv: list[str] | None = None) -> None:
    """Command-line entry point."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--variant", required=True, choices=VARIANTS)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", default=None,
                        help="the .zip to write (default: the shipped policy of variant and seed)")
    parser.add_argument("--steps", type=int, default=SETUP["steps"],
                        help=f"training steps (default, as shipped: {SETUP['steps']})")
    args = parser.parse_args(argv)
    out = args.out or policy_path(args.variant, args.seed)
    print(json.dumps(train(args.variant, args.seed, out, steps=args.steps), indent=2))


if __name__ == "__main__":
    main()
