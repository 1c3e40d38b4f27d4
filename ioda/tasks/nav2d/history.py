"""Collect the history D: rollouts of a trained policy from starts and goals in the workspace.

Example:
    python -m ioda.tasks.nav2d.history --variant leave_penalty --rollouts 1000 \
        --out ioda/tasks/nav2d/histories/leave_penalty.npz
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path
from typing import Any

import numpy as np
from tqdm.auto import tqdm

from ioda.core.history import History
from ioda.core.validation import IODAError
from ioda.tasks.nav2d import policy_path
from ioda.tasks.nav2d.env import VARIANTS, Nav2DEnv


def collect_history(model, env_kwargs: dict[str, Any] | None = None, n_rollouts: int = 1000,
                    seed: int = 0, progress: bool = True) -> History:
    """Roll out ``model`` deterministically and record what the user watched.

    Every rollout starts and ends inside the workspace (the env's ``start_outside_prob``
    is forced to 0), as in the paper. Rows are ``(state, episode id, next state, action)``;
    the action is the policy's, clipped to the action space.

    Args:
        model: a stable-baselines3 model (anything with ``predict(obs, deterministic=True)``).
        env_kwargs: `Nav2DEnv` arguments (at least the ``variant``).
        n_rollouts: how many episodes.
        seed: episode ``i`` is reset with seed ``seed + i``.
        progress: show a progress bar.
    """
    if n_rollouts < 1:
        raise IODAError(f"n_rollouts must be a positive integer, got {n_rollouts}")
    env = Nav2DEnv(**{**(env_kwargs or {}), "start_outside_prob": 0.0})
    states, ids, nexts, actions = [], [], [], []
    for ep in tqdm(range(n_rollouts), desc="rollouts", disable=not progress):
        obs, _ = env.reset(seed=seed + ep)
        done = False
        while not done:
            action, _ = model.predict(obs, deterministic=True)
            action = np.clip(action, -1.0, 1.0)
            next_obs, _, terminated, truncated, _ = env.step(action)
            states.append(obs)
            ids.append(ep)
            nexts.append(next_obs)
            actions.append(action)
            obs, done = next_obs, terminated or truncated
    return History(np.array(states), np.array(ids, dtype=np.int64), np.array(nexts),
                   np.array(actions))


def main(argv: list[str] | None = None) -> None:
    """Command-line entry point."""
    from stable_baselines3 import SAC

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--variant", required=True, choices=VARIANTS)
    parser.add_argument("--rollouts", type=int, default=1000)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--policy", default=None,
                        help="SAC zip to roll out (default: the shipped policy of the variant)")
    parser.add_argument("--out", required=True, help="path of the .npz to write")
    args = parser.parse_args(argv)
    model = SAC.load(args.policy or policy_path(args.variant), device="cpu")
    t0 = time.perf_counter()
    history = collect_history(model, {"variant": args.variant}, args.rollouts, args.seed)
    path = history.save(args.out)
    print(f"{len(history)} states from {history.n_episodes} rollouts -> {path} "
          f"({Path(path).stat().st_size / 1e6:.2f} MB) in {time.perf_counter() - t0:.1f} s")


if __name__ == "__main__":
    main()
