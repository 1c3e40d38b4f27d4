"""The familiarisation phase: the history D of carries, what the user watched and what the detector learns.

The study kept two things apart, and so does D here:

* **what the user watched**: before the trials, participants watched the robot carry a cup
  of beads to three locations. These are episodes 0-2 of D (``watched_episodes`` in the
  file): episode 0 is the study's own bed carry, `BED_START` to `BED_GOAL` (the user's
  timing of the carry, see [bed_carry][ioda.tasks.pour.history.bed_carry]); episodes 1
  and 2 carry from `BED_START` to two other locations (`FAMILIAR_GOALS`);
* **the optimal rollouts the OOD detector is trained on** ("An OOD detector was trained on
  optimal policy rollouts before the study"): all of D, the three watched carries and
  ``rollouts`` carries between random starts and goals around the bed
  (``PourEnv(task="carry")``, the cup level at the start, as a cup of beads is).
  IODA's projection searches the same states.

Every carry is a deterministic rollout of one carry policy with beads off: the observation
holds no bead state, and a level carry spills nothing. Rows are ``(state, episode id, next
state, action)``, stored as float32, plus ``episode_goals`` ``(episodes, 3)``,
``watched_episodes`` and the ``policy_seed`` of the policy that made it.

Example (the shipped histories, one per carry policy):

    python -m ioda.tasks.pour.history --policy-seed 0 --rollouts 100
"""

from __future__ import annotations

import argparse
import os
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from tqdm.auto import tqdm

from ioda.core.controller import sb3_policy
from ioda.core.errors import IODAError
from ioda.core.files import atomic_write, read_npz
from ioda.core.history import History
from ioda.core.training import rollout
from ioda.core.validation import check_int
from ioda.tasks.pour import history_path, policy_path
from ioda.tasks.pour.env import CONTROL_DT, PourEnv
from ioda.tasks.pour.model import BED_GOAL, BED_START, BIN_X

FAMILIAR_GOALS: tuple[tuple[float, float, float], ...] = ((0.1, 0.1, 0.35), (0.35, -0.1, 0.25))
"""Goals of episodes 1 and 2, both carried from `BED_START`."""

BED_EPISODE = 0
WATCHED_EPISODES: tuple[int, ...] = (0, 1, 2)
"""The carries the user watched: the bed carry and the two `FAMILIAR_GOALS`."""
MAX_STEPS = 500
"""Step budget of one carry (25 s)."""
HISTORY_COMMAND = "python -m ioda.tasks.pour.history --policy-seed {seed} --rollouts 100 --out {path}"


def record_carry(policy, env: PourEnv, seed: int, options: dict | None = None) -> tuple[np.ndarray, ...]:
    """One deterministic carry of ``policy`` (``obs -> action``, clipped to the action space):
    ``(states, next_states, actions)`` and the goal.

    Raises:
        IODAError: when the simulation diverged.
    """
    record = rollout(policy, env, seed, options, clip=True)
    if "error" in record.final_info:
        raise IODAError(f"carry rollout (seed {seed}) diverged: {record.final_info['error']}")
    obs = record.observations
    return np.array(obs[:-1]), np.array(obs[1:]), np.array(record.actions), env.goal.copy()


def collect_history(model, rollouts: int = 100, seed: int = 0, max_steps: int = MAX_STEPS,
                    start_roll_deg: float = 0.0, progress: bool = True) -> tuple[History, np.ndarray]:
    """Roll out ``model`` over the three watched carries and ``rollouts`` random carries.

    Args:
        model: anything with ``predict(obs, deterministic=True)`` (the SAC carry policy).
        rollouts: how many random carries follow the three watched carries.
        seed: random carry ``i`` is reset with seed ``seed + i``.
        max_steps: step budget of each carry.
        start_roll_deg: random carries start with a roll uniform in ``+-start_roll_deg``
            (0: level, as a cup of beads; training used 10).
        progress: show a progress bar.

    Returns:
        The history and the goal of each episode, ``(episodes, 3)``.

    Raises:
        IODAError: for a negative ``rollouts``, or a carry whose simulation diverged.
    """
    check_int("rollouts", rollouts, low=0)
    bed = PourEnv(n_beads=0, task="bed", max_steps=max_steps)
    carry = PourEnv(n_beads=0, task="carry", max_steps=max_steps, start_roll_deg=start_roll_deg)
    jobs = [(bed, seed, None)]
    jobs += [(bed, seed, {"start": BED_START, "goal": goal}) for goal in FAMILIAR_GOALS]
    jobs += [(carry, seed + i, None) for i in range(rollouts)]
    policy = sb3_policy(model)
    parts, goals = [], []
    for ep, (env, ep_seed, options) in enumerate(tqdm(jobs, desc="carries", disable=not progress)):
        s, n, a, goal = record_carry(policy, env, ep_seed, options)
        parts.append((s, np.full(len(s), ep, dtype=np.int64), n, a))
        goals.append(goal)
    states, ids, nexts, actions = (np.concatenate(c) for c in zip(*parts, strict=True))
    history = History(states.astype(np.float32), ids, nexts.astype(np.float32),
                      actions.astype(np.float32))
    return history, np.array(goals, dtype=np.float32)


def save_history(history: History, goals: np.ndarray, path: str | os.PathLike,
                 policy_seed: int = -1) -> Path:
    """Write ``history``, ``episode_goals`` and ``watched_episodes`` as one ``.npz``.

    Args:
        history: the carries, as collected.
        goals: the goal of each episode, ``(episodes, 3)``.
        path: the file to write (whole or not at all).
        policy_seed: training seed of the policy that made it (-1: not a shipped one).
    """
    arrays = {"states": history.states.astype(np.float32),
              "episode_ids": history.episode_ids.astype(np.int32),
              "next_states": history.next_states.astype(np.float32),
              "actions": history.actions.astype(np.float32),
              "episode_goals": np.asarray(goals, dtype=np.float32),
              "watched_episodes": np.asarray(WATCHED_EPISODES, dtype=np.int32),
              "policy_seed": np.asarray(policy_seed, dtype=np.int32)}
    path = atomic_write(Path(path), lambda f: np.savez_compressed(f, **arrays))
    os.chmod(path, 0o644)  # atomic_write goes through a private temporary file
    return path


def watched_episodes(path: str | os.PathLike) -> tuple[int, ...]:
    """The episodes of the history file ``path`` that the user watched."""
    data = read_npz(path, "history")
    if "watched_episodes" not in data:
        raise IODAError(f"{Path(path).name} does not say which carries the user watched "
                        "(no watched_episodes); recreate it with: "
                        f"{HISTORY_COMMAND.format(seed=0, path=path)}")
    return tuple(int(e) for e in np.asarray(data["watched_episodes"]).ravel())


def watched_history(history: History, episodes) -> History:
    """The rows of ``history`` from the ``episodes`` the user watched."""
    keep = np.isin(history.episode_ids, np.asarray(list(episodes), dtype=np.int64))
    if not keep.any():
        raise IODAError(f"the history has none of the watched episodes {list(episodes)}")
    return History(*(None if a is None else a[keep] for a in
                     (history.states, history.episode_ids, history.next_states, history.actions)))


@dataclass(frozen=True)
class BedCarry:
    """The bed carry the user watched: cup positions over time."""

    times: np.ndarray
    """Seconds since the start of the carry, ``(steps + 1,)``."""
    cup: np.ndarray
    """Cup positions ``(steps + 1, 3)``: ``goal - (goal - cup)`` of each observation."""

    def crossing_times(self, xs) -> np.ndarray:
        """When the cup's x first reached each of ``xs`` (s); NaN for an x it never reached."""
        x = np.maximum.accumulate(self.cup[:, 0])  # x of a carry that only moves forward
        out = []
        for target in np.asarray(xs, dtype=float).ravel():
            if target <= x[0]:
                out.append(0.0)
            elif target > x[-1]:
                out.append(np.nan)
            else:
                k = int(np.searchsorted(x, target))
                frac = (target - x[k - 1]) / max(x[k] - x[k - 1], 1e-12)
                out.append(float(self.times[k - 1] + frac * (self.times[k] - self.times[k - 1])))
        return np.array(out)


def bed_carry(path: str | os.PathLike | None = None, history: History | None = None) -> BedCarry:
    """The bed carry (episode 0) of the history file ``path``, as cup positions over time.

    The goal of the bed carry is `BED_GOAL`, so the cup position of a state is
    ``BED_GOAL - state[:3]``.

    Args:
        path: the history file (read unless ``history`` is given; default: seed 0's).
        history: the history already loaded.
    """
    path = history_path(0) if path is None else path
    history = History.load(path) if history is None else history
    rows = history.episode_ids == BED_EPISODE
    if not rows.any():
        raise IODAError(f"the history has no bed carry (episode {BED_EPISODE}); recreate it "
                        f"with: {HISTORY_COMMAND.format(seed=0, path=path)}")
    states = history.states[rows]
    last = states[-1] if history.next_states is None else history.next_states[rows][-1]
    states = np.vstack([states, last])
    cup = np.asarray(BED_GOAL) - states[:, :3].astype(np.float64)
    return BedCarry(times=np.arange(len(states)) * CONTROL_DT, cup=cup)


def episode_goals(path: str | os.PathLike) -> np.ndarray:
    """The ``episode_goals`` array of a history file written by `save_history`."""
    data = read_npz(path, "history")
    if "episode_goals" not in data:
        raise IODAError(f"{Path(path).name} has no episode_goals; recreate it with: "
                        f"{HISTORY_COMMAND.format(seed=0, path=path)}")
    return data["episode_goals"]


def main(argv: list[str] | None = None) -> None:
    """Command-line entry point."""
    from ioda.tasks.pour.train import load_carry_policy

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--policy-seed", type=int, default=0,
                        help="the shipped carry policy to roll out (its training seed)")
    parser.add_argument("--rollouts", type=int, default=100,
                        help="random carries after the three watched carries")
    parser.add_argument("--seed", type=int, default=0, help="seed of the random carries")
    parser.add_argument("--start-roll-deg", type=float, default=0.0,
                        help="random carries start with a roll uniform in +-this (deg)")
    parser.add_argument("--policy", default=None, help="SAC zip (default: the policy of --policy-seed)")
    parser.add_argument("--out", default=None, help="the .npz to write (default: the shipped one)")
    args = parser.parse_args(argv)
    import torch

    torch.set_num_threads(1)
    policy = args.policy or policy_path(args.policy_seed)
    out = args.out or history_path(args.policy_seed)
    model = load_carry_policy(policy)
    t0 = time.perf_counter()
    history, goals = collect_history(model, args.rollouts, args.seed,
                                     start_roll_deg=args.start_roll_deg)
    path = save_history(history, goals, out, args.policy_seed if args.policy is None else -1)
    carry = bed_carry(history=history)
    times = carry.crossing_times(BIN_X)
    print(f"{len(history)} states from {history.n_episodes} carries -> {path} "
          f"({path.stat().st_size / 1e6:.2f} MB) in {time.perf_counter() - t0:.1f} s; "
          f"the bed carry takes {carry.times[-1]:.2f} s, over the bins at t = "
          f"{np.round(times, 2).tolist()} s")


if __name__ == "__main__":
    main()
