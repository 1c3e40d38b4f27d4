"""Collect the history D: rollouts of a trained policy from starts and goals in the workspace.

D is what the user watched, so it comes from the policy the run uses: each shipped
policy has its own history (``histories/<variant>_seed<k>.npz``): its first 500
rollouts that reach the goal, the robot's task done as the user has seen it done.

Example:
    python -m ioda.tasks.nav2d.history --variant leave_penalty --policy-seed 0
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from tqdm.auto import tqdm

from ioda.core.errors import IODAError
from ioda.core.history import History
from ioda.core.policy_files import load_sac_actor
from ioda.core.training import rollout
from ioda.core.validation import check_int
from ioda.tasks.nav2d import history_path, policy_path
from ioda.tasks.nav2d.env import VARIANTS, Nav2DEnv

ROLLOUTS = 500
"""Rollouts in each shipped history."""


def collect_history(policy: Callable[[np.ndarray], np.ndarray],
                    env_kwargs: dict[str, Any] | None = None, n_rollouts: int = ROLLOUTS,
                    seed: int = 0, successful_only: bool = True,
                    progress: bool = True) -> History:
    """Roll out ``policy`` (``obs -> action``, deterministic) and record what the user watched.

    Every rollout starts inside the workspace (the env's ``start_outside_prob`` is forced
    to 0), with a goal there, as in the paper. Rows are ``(state, episode id, next
    state, action)``; the action is the policy's, clipped to the action space; the
    episode id is the rollout's number ``i`` (reset with seed ``seed + i``).

    Args:
        policy: the policy, e.g. [load_sac_actor][ioda.core.policy_files.load_sac_actor]'s.
        env_kwargs: `Nav2DEnv` arguments (at least the ``variant``).
        n_rollouts: how many rollouts to keep.
        seed: rollout ``i`` is reset with seed ``seed + i``.
        successful_only: keep only rollouts that reach the goal (the user watched the
            task done), trying up to ``10 * n_rollouts``.
        progress: show a progress bar.

    Raises:
        IODAError: when fewer than ``n_rollouts`` rollouts succeed in that many tries.
    """
    check_int("n_rollouts", n_rollouts, low=1)
    env = Nav2DEnv(**{**(env_kwargs or {}), "start_outside_prob": 0.0})
    states, ids, nexts, actions = [], [], [], []
    kept, tries = 0, 10 * n_rollouts if successful_only else n_rollouts
    bar = tqdm(total=n_rollouts, desc="rollouts", disable=not progress)
    for ep in range(tries):
        if kept == n_rollouts:
            break
        record = rollout(policy, env, seed + ep, clip=True)
        if successful_only and not record.final_info["distance"] <= env.goal_radius:
            continue
        states += record.observations[:-1]
        ids += [ep] * record.steps
        nexts += record.observations[1:]
        actions += record.actions
        kept += 1
        bar.update(1)
    bar.close()
    if kept < n_rollouts:
        raise IODAError(f"only {kept} of {tries} rollouts reached the goal; wanted {n_rollouts}")
    return History(np.array(states), np.array(ids, dtype=np.int64), np.array(nexts),
                   np.array(actions))


def main(argv: list[str] | None = None) -> None:
    """Command-line entry point."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--variant", required=True, choices=VARIANTS)
    parser.add_argument("--policy-seed", type=int, default=0,
                        help="the shipped policy to roll out (its training seed)")
    parser.add_argument("--rollouts", type=int, default=ROLLOUTS)
    parser.add_argument("--seed", type=int, default=0, help="seed of the first rollout's reset")
    parser.add_argument("--policy", default=None, help="a SAC zip instead of the shipped policy")
    parser.add_argument("--out", default=None,
                        help="the .npz to write (default: the shipped history of the policy)")
    args = parser.parse_args(argv)
    policy = load_sac_actor(args.policy or policy_path(args.variant, args.policy_seed))
    t0 = time.perf_counter()
    history = collect_history(policy, {"variant": args.variant}, args.rollouts, args.seed)
    path = history.save(args.out or history_path(args.variant, args.policy_seed))
    tried = int(history.episode_ids.max()) + 1
    print(f"{len(history)} states from {history.n_episodes} successful rollouts of {tried} -> {path} "
          f"({Path(path).stat().st_size / 1e6:.2f} MB) in {time.perf_counter() - t0:.1f} s")


if __name__ == "__main__":
    main()
