"""Collect the history D: rollouts of a trained actor landing where training put them.

D is what the user watched: the policy on the main engine and the training pilot on the
side engines, from LunarLander's starts, to targets on the pad's middle (the training
distribution, [PilotedLander][ioda.tasks.lander.train.PilotedLander]). Each shipped
actor has its own history (``histories/main_engine_seed<k>.npz``): its first `ROLLOUTS`
rollouts that land on the pad. Rows hold the 8-d observation, the rollout's number, the
next observation and the full 2-d action sent.

Example:
    python -m ioda.tasks.lander.history --policy-seed 0
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from ioda.core.errors import IODAError
from ioda.core.history import History
from ioda.core.training import rollout
from ioda.core.validation import check_int
from ioda.tasks.lander import history_path, policy_path
from ioda.tasks.lander.policy import load_actor
from ioda.tasks.lander.train import PilotedLander, on_pad

ROLLOUTS = 100
"""Rollouts in each shipped history."""


def collect_history(actor, n_rollouts: int = ROLLOUTS, seed: int = 0) -> History:
    """Roll the 1-d ``actor`` out with the training pilot; keep ``n_rollouts`` that land on the pad.

    Rollout ``i`` is reset with seed ``seed + i``; up to ``5 * n_rollouts`` are tried.

    Raises:
        IODAError: when fewer land on the pad in that many tries.
    """
    check_int("n_rollouts", n_rollouts, low=1)
    env = PilotedLander()
    states, ids, nexts, actions = [], [], [], []
    kept = 0
    for ep in range(5 * n_rollouts):
        if kept == n_rollouts:
            break
        record = rollout(actor, env, seed + ep, clip=True)
        if not on_pad(record):
            continue
        obs = np.array(record.observations, dtype=np.float32)
        sides = np.array([info.get("side", 0.0) for info in record.infos[1:]])
        main = np.array(record.actions, dtype=np.float32).reshape(-1)
        states.append(obs[:-1])
        nexts.append(obs[1:])
        ids.append(np.full(record.steps, ep, dtype=np.int64))
        actions.append(np.stack([main, sides.astype(np.float32)], axis=1))
        kept += 1
    if kept < n_rollouts:
        raise IODAError(f"only {kept} of {5 * n_rollouts} rollouts landed on the pad; "
                        f"wanted {n_rollouts}")
    return History(np.concatenate(states), np.concatenate(ids), np.concatenate(nexts),
                   np.concatenate(actions))


def main(argv: list[str] | None = None) -> None:
    """Command-line entry point."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--policy-seed", type=int, default=0)
    parser.add_argument("--rollouts", type=int, default=ROLLOUTS)
    parser.add_argument("--seed", type=int, default=0, help="seed of the first rollout's reset")
    parser.add_argument("--policy", default=None, help="an actor .npz instead of the shipped one")
    parser.add_argument("--out", default=None, help="the .npz to write (default: the shipped one)")
    args = parser.parse_args(argv)
    actor = load_actor(args.policy or policy_path(args.policy_seed))
    t0 = time.perf_counter()
    history = collect_history(actor, args.rollouts, args.seed)
    path = history.save(args.out or history_path(args.policy_seed))
    tried = int(history.episode_ids.max()) + 1
    print(f"{len(history)} states from {history.n_episodes} pad landings of {tried} -> {path} "
          f"({Path(path).stat().st_size / 1e6:.2f} MB) in {time.perf_counter() - t0:.1f} s")


if __name__ == "__main__":
    main()
