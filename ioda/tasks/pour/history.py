"""The familiarisation phase: the history D of carries the simulated user has watched.

In the study, users watched the robot carry a cup of beads to three locations before they
took over the wrist. Here D holds, in this order:

* episode 0: the study's own bed carry, `BED_START` to `BED_GOAL` (the user's
  timing of the carry, see `bed_carry`);
* episodes 1 and 2: carries from `BED_START` to two other locations
  (`FAMILIAR_GOALS`), which complete the paper's "three locations";
* episodes 3 onwards: ``rollouts`` carries from random starts to random goals around the bed
  (``PourEnv(task="carry")``), so that the OOD detector has more than three paths to learn.

Every carry is a deterministic rollout of the carry policy with beads off: the observation
holds no bead state, and a level carry spills nothing. Rows are ``(state, episode id, next
state, action)``, stored as float32, plus ``episode_goals`` ``(episodes, 3)``.

Example:

    python -m ioda.tasks.pour.history --rollouts 200 --out ioda/tasks/pour/histories/carry.npz
"""

from __future__ import annotations

import argparse
import os
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from tqdm.auto import tqdm

from ioda.core.files import atomic_write, read_npz
from ioda.core.history import History
from ioda.core.validation import IODAError
from ioda.tasks.pour.env import CONTROL_DT, PourEnv
from ioda.tasks.pour.model import BED_GOAL, BED_START

CARRY_HISTORY = Path(__file__).parent / "histories" / "carry.npz"
"""The shipped history: the bed carry, two familiar carries and 200 random carries."""

FAMILIAR_GOALS: tuple[tuple[float, float, float], ...] = ((0.1, 0.1, 0.35), (0.35, -0.1, 0.25))
"""Goals of episodes 1 and 2, both carried from `BED_START`."""

BED_EPISODE = 0
HISTORY_COMMAND = "python -m ioda.tasks.pour.history --rollouts 200 --out {path}"


def rollout(model, env: PourEnv, seed: int, options: dict | None = None) -> tuple[np.ndarray, ...]:
    """One deterministic carry: ``(states, next_states, actions)`` and the goal."""
    obs, _ = env.reset(seed=seed, options=options)
    states, nexts, actions = [], [], []
    done = False
    while not done:
        action, _ = model.predict(obs, deterministic=True)
        action = np.clip(action, -1.0, 1.0)
        next_obs, _, terminated, truncated, info = env.step(action)
        if "error" in info:
            raise IODAError(f"carry rollout (seed {seed}) diverged: {info['error']}")
        states.append(obs)
        nexts.append(next_obs)
        actions.append(action)
        obs, done = next_obs, terminated or truncated
    return np.array(states), np.array(nexts), np.array(actions), env.goal.copy()


def collect_history(model, rollouts: int = 200, seed: int = 0, max_steps: int = 200,
                    progress: bool = True) -> tuple[History, np.ndarray]:
    """Roll out ``model`` over the familiarisation carries and ``rollouts`` random carries.

    Args:
        model: anything with ``predict(obs, deterministic=True)`` (the SAC carry policy).
        rollouts: how many random carries follow the three familiarisation carries.
        seed: random carry ``i`` is reset with seed ``seed + i``.
        max_steps: step budget of each carry.
        progress: show a progress bar.

    Returns:
        The history and the goal of each episode, ``(episodes, 3)``.
    """
    if not isinstance(rollouts, int | np.integer) or rollouts < 0:
        raise IODAError(f"rollouts must be a non-negative integer, got {rollouts!r}")
    bed = PourEnv(n_beads=0, task="bed", max_steps=max_steps)
    carry = PourEnv(n_beads=0, task="carry", max_steps=max_steps)
    jobs = [(bed, seed, None)]
    jobs += [(bed, seed, {"start": BED_START, "goal": goal}) for goal in FAMILIAR_GOALS]
    jobs += [(carry, seed + i, None) for i in range(rollouts)]
    parts, goals = [], []
    for ep, (env, ep_seed, options) in enumerate(tqdm(jobs, desc="carries", disable=not progress)):
        s, n, a, goal = rollout(model, env, ep_seed, options)
        parts.append((s, np.full(len(s), ep, dtype=np.int64), n, a))
        goals.append(goal)
    states, ids, nexts, actions = (np.concatenate(c) for c in zip(*parts, strict=True))
    history = History(states.astype(np.float32), ids, nexts.astype(np.float32),
                      actions.astype(np.float32))
    return history, np.array(goals, dtype=np.float32)


def save_history(history: History, goals: np.ndarray, path: str | os.PathLike) -> Path:
    """Write ``history`` and ``episode_goals`` as one float32 ``.npz`` (whole or not at all)."""
    arrays = {"states": history.states.astype(np.float32),
              "episode_ids": history.episode_ids.astype(np.int32),
              "next_states": history.next_states.astype(np.float32),
              "actions": history.actions.astype(np.float32),
              "episode_goals": np.asarray(goals, dtype=np.float32)}
    path = atomic_write(Path(path), lambda f: np.savez_compressed(f, **arrays))
    os.chmod(path, 0o644)  # atomic_write goes through a private temporary file
    return path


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


def bed_carry(path: str | os.PathLike = CARRY_HISTORY,
              history: History | None = None) -> BedCarry:
    """The bed carry (episode 0) of the history file ``path``, as cup positions over time.

    The goal of the bed carry is `BED_GOAL`, so the cup position of a state is
    ``BED_GOAL - state[:3]``.

    Args:
        path: the history file (read unless ``history`` is given).
        history: the history already loaded.
    """
    history = History.load(path) if history is None else history
    rows = history.episode_ids == BED_EPISODE
    if not rows.any():
        raise IODAError(f"the history has no bed carry (episode {BED_EPISODE}); recreate it "
                        f"with: {HISTORY_COMMAND.format(path=path)}")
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
                        f"{HISTORY_COMMAND.format(path=path)}")
    return data["episode_goals"]


def main(argv: list[str] | None = None) -> None:
    """Command-line entry point."""
    from ioda.tasks.pour.train import load_carry_policy

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rollouts", type=int, default=200,
                        help="random carries after the three familiarisation carries")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--policy", default=None, help="SAC zip (default: the shipped carry policy)")
    parser.add_argument("--out", default=str(CARRY_HISTORY), help="the .npz to write")
    args = parser.parse_args(argv)
    import torch

    torch.set_num_threads(1)
    model = load_carry_policy() if args.policy is None else load_carry_policy(args.policy)
    t0 = time.perf_counter()
    history, goals = collect_history(model, args.rollouts, args.seed)
    path = save_history(history, goals, args.out)
    times = bed_carry(history=history).crossing_times([-0.4, -0.2, 0.0, 0.2, 0.4])
    print(f"{len(history)} states from {history.n_episodes} carries -> {path} "
          f"({path.stat().st_size / 1e6:.2f} MB) in {time.perf_counter() - t0:.1f} s; "
          f"bed carry over the bins at t = {np.round(times, 2).tolist()} s")


if __name__ == "__main__":
    main()
