"""Collect the history D: rollouts of the shipped policy driving both joints, as the user watched them.

Example:
    python -m ioda_reacher.history --rollouts 100 --seed 0 --out src/ioda_reacher/histories/watched.npz
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable
from pathlib import Path

import gymnasium as gym
import numpy as np
from ioda import History
from ioda.core.policy_files import load_sac_actor
from tqdm.auto import tqdm

from ioda_reacher import POLICY, arm

DEFAULT_ROLLOUTS = 100


def collect_history(policy: Callable[[np.ndarray], np.ndarray], n_rollouts: int = DEFAULT_ROLLOUTS,
                    seed: int = 0, max_steps: int = 50, progress: bool = True) -> History:
    """Roll out ``policy`` on both joints and record ``(state, episode, next state, action)`` rows.

    States are stored at float32 precision (what the policy computes with), which keeps
    the shipped file small.

    Args:
        policy: ``obs -> full action``; its action is clipped to ``[-1, 1]``.
        n_rollouts: how many episodes.
        seed: episode ``i`` is reset with seed ``seed + i``.
        max_steps: steps of each episode (Reacher's horizon is 50).
        progress: show a progress bar.
    """
    if n_rollouts < 1:
        raise ValueError(f"n_rollouts must be a positive integer, got {n_rollouts}")
    env = gym.make(arm.ENV_ID, max_episode_steps=max_steps)
    states, ids, nexts, actions = [], [], [], []
    for episode in tqdm(range(n_rollouts), desc="rollouts", disable=not progress):
        obs, _ = env.reset(seed=seed + episode)
        done = False
        while not done:
            action = np.clip(policy(obs), -1.0, 1.0)
            next_obs, _, terminated, truncated, _ = env.step(action)
            states.append(obs)
            ids.append(episode)
            nexts.append(next_obs)
            actions.append(action)
            obs, done = next_obs, terminated or truncated
    env.close()

    def f32(rows) -> np.ndarray:
        return np.array(rows, dtype=np.float32).astype(np.float64)

    return History(f32(states), np.array(ids, dtype=np.int64), f32(nexts), f32(actions))


def main(argv: list[str] | None = None) -> None:
    """Command-line entry point."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rollouts", type=int, default=DEFAULT_ROLLOUTS)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--policy", default=None, help="SAC zip to roll out (default: the shipped one)")
    parser.add_argument("--out", required=True, help="path of the .npz to write")
    args = parser.parse_args(argv)
    policy = load_sac_actor(args.policy or POLICY)  # never unpickles
    t0 = time.perf_counter()
    history = collect_history(policy, args.rollouts, args.seed)
    path = history.save(args.out)
    print(f"{len(history)} states from {history.n_episodes} rollouts -> {path} "
          f"({Path(path).stat().st_size / 1e3:.0f} kB) in {time.perf_counter() - t0:.1f} s")


if __name__ == "__main__":
    main()
