"""Train a SAC carry policy for [`PourEnv`][ioda.tasks.pour.env.PourEnv] (beads off).

Usage (the shipped policies are seeds 0, 1 and 2, one setup, none selected by outcome):

    python -m ioda.tasks.pour.train --steps 60000 --seed 0

writes ``ioda/tasks/pour/policies/carry_seed0.zip`` and, beside it, ``carry_seed0.json``
(the run's settings, its best evaluation and its wall time).

The start-goal distance grows linearly over the first ``curriculum_steps`` steps
(`PourEnv.set_curriculum`). Every ``eval_every`` steps the policy is evaluated
deterministically on random carries and on the study's bed carry; the best checkpoint by
score (random-carry success rate + 0.5 if the bed carry succeeds; ties: mean return) is
written atomically to ``out``, so ``out`` always holds a complete zip.
"""

from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

import numpy as np
import torch
from stable_baselines3 import SAC
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.monitor import Monitor
from tqdm import tqdm

from ioda.core.files import atomic_path, atomic_write
from ioda.tasks.pour import policy_path
from ioda.tasks.pour.env import MAX_SPEED, SPILL_SPEED, PourEnv

EVAL_SEED = 10_000  # evaluation episodes use seeds EVAL_SEED, EVAL_SEED + 1, ...


def load_carry_policy(path: str | os.PathLike | None = None) -> SAC:
    """Load a SAC carry policy (the shipped seed 0 by default) on the CPU, with SB3.

    Training and history collection only: `SAC.load` unpickles, so a run of the benchmark
    reads policies with [load_sac_actor][ioda.core.policy_files.load_sac_actor] instead.
    """
    return SAC.load(str(policy_path(0) if path is None else path), device="cpu")


def run_episode(policy, env: PourEnv, seed: int, options: dict | None = None) -> dict:
    """Roll out ``policy`` deterministically for one episode.

    Returns:
        ``success`` (goal reached), ``ret`` (return), ``steps``, ``spill_steps`` (steps where
        the spill rule fired), ``max_roll_deg`` (the largest tilt) and ``final_info``.
    """
    obs, info = env.reset(seed=seed, options=options)
    ret, spill_steps, done, steps, max_roll = 0.0, 0, False, 0, 0.0
    while not done:
        action, _ = policy.predict(obs, deterministic=True)
        obs, reward, terminated, truncated, info = env.step(action)
        ret += reward
        spill_steps += int(info["spill_rule"])
        max_roll = max(max_roll, abs(info["roll_deg"]))
        steps += 1
        done = terminated or truncated
    return {
        "success": bool(info["is_success"]),
        "ret": ret,
        "steps": steps,
        "spill_steps": spill_steps,
        "max_roll_deg": max_roll,
        "final_info": info,
    }


def evaluate(policy, n_episodes: int = 20, seed: int = EVAL_SEED) -> dict:
    """Success rates of ``policy`` on random carries and on the bed carry (beads off).

    Returns:
        ``success`` and ``mean_return`` over ``n_episodes`` random carries (full goal
        distance), ``spill_free`` (fraction of those without a spill-rule step), and
        ``bed_success`` / ``bed_steps`` / ``bed_spill_steps`` / ``bed_max_roll_deg`` for
        BED_START -> BED_GOAL.
    """
    env = PourEnv(n_beads=0, task="carry", curriculum=1.0)
    runs = [run_episode(policy, env, seed + i) for i in range(n_episodes)]
    bed = run_episode(policy, PourEnv(n_beads=0, task="bed"), seed)
    return {
        "success": float(np.mean([r["success"] for r in runs])),
        "mean_return": float(np.mean([r["ret"] for r in runs])),
        "spill_free": float(np.mean([r["spill_steps"] == 0 for r in runs])),
        "bed_success": bed["success"],
        "bed_steps": bed["steps"],
        "bed_spill_steps": bed["spill_steps"],
        "bed_max_roll_deg": bed["max_roll_deg"],
    }


def save_atomic(model: SAC, out: str | os.PathLike) -> Path:
    """Save ``model`` to ``out`` (a ``.zip``), whole or not at all."""
    out = Path(out)
    with atomic_path(out) as tmp:
        model.save(tmp)
    return out


class TrainCallback(BaseCallback):
    """Progress bar, goal-distance curriculum and best-checkpoint evaluation."""

    def __init__(
        self,
        total: int,
        out: Path,
        curriculum_steps: int,
        eval_every: int,
        eval_episodes: int,
        start_frac: float = 0.1,
    ):
        super().__init__()
        self.total, self.out = total, out
        self.curriculum_steps, self.start_frac = curriculum_steps, start_frac
        self.eval_every, self.eval_episodes = eval_every, eval_episodes
        self.best: tuple[float, float] | None = None
        self.history: list[dict] = []
        self.bar: tqdm | None = None

    def _on_training_start(self) -> None:
        self.bar = tqdm(total=self.total, desc="SAC pour carry", unit="step", mininterval=2.0)
        self._set_curriculum()

    def _set_curriculum(self) -> None:
        t = min(self.num_timesteps / max(self.curriculum_steps, 1), 1.0)
        self.training_env.env_method("set_curriculum", self.start_frac + (1 - self.start_frac) * t)

    def _on_step(self) -> bool:
        self.bar.update(1)
        if self.num_timesteps <= self.curriculum_steps:
            self._set_curriculum()
        if self.num_timesteps % self.eval_every == 0 or self.num_timesteps == self.total:
            self._evaluate()
        return True

    def _evaluate(self) -> None:
        res = evaluate(self.model, self.eval_episodes)
        res["step"] = self.num_timesteps
        self.history.append(res)
        key = (res["success"] + 0.5 * res["bed_success"], res["mean_return"])
        if self.best is None or key > self.best:
            self.best = key
            res["saved"] = True
            save_atomic(self.model, self.out)
        self.bar.set_postfix(succ=res["success"], bed=int(res["bed_success"]), best=self.best[0])
        tqdm.write(f"step {res['step']}: {res}")

    def _on_training_end(self) -> None:
        if self.bar is not None:
            self.bar.close()


def train(
    steps: int = 60_000,
    seed: int = 0,
    out: str | os.PathLike | None = None,
    curriculum_steps: int = 20_000,
    eval_every: int = 5_000,
    eval_episodes: int = 20,
    net_arch: tuple[int, ...] = (64, 64),
) -> dict:
    """Train SAC (``learning_starts=1000``) on the carry task.

    Args:
        steps: Environment steps.
        seed: Seed for SAC and the environment.
        out: Where the best checkpoint is written (``.zip``; default: the shipped seed's
            file); a ``.json`` summary of the run is written beside it.
        curriculum_steps: Steps over which the goal distance grows from 10 % to 100 %.
        eval_every: Steps between evaluations.
        eval_episodes: Random-carry episodes per evaluation.
        net_arch: Hidden layers of the actor and the critics.

    Returns:
        ``best`` (the saved checkpoint's evaluation), ``history`` and ``wall_s``.
    """
    torch.set_num_threads(1)
    out = Path(policy_path(seed) if out is None else out)
    t0 = time.perf_counter()
    env = Monitor(PourEnv(n_beads=0, task="carry"))
    env.reset(seed=seed)
    model = SAC(
        "MlpPolicy",
        env,
        policy_kwargs={"net_arch": list(net_arch)},
        learning_starts=1000,
        seed=seed,
        device="cpu",
        verbose=0,
    )
    cb = TrainCallback(steps, out, curriculum_steps, eval_every, eval_episodes)
    model.learn(total_timesteps=steps, callback=cb)
    best = next((h for h in reversed(cb.history) if h.get("saved")), None)
    wall = time.perf_counter() - t0
    summary = {"steps": steps, "seed": seed, "net_arch": list(net_arch),
               "curriculum_steps": curriculum_steps, "max_speed": MAX_SPEED,
               "spill_speed": SPILL_SPEED, "best": best, "wall_seconds": round(wall, 1)}
    text = json.dumps(summary, indent=2, default=float) + "\n"
    atomic_write(out.with_suffix(".json"), lambda f: f.write(text.encode()))
    return {"best": best, "history": cb.history, "wall_s": wall}


def main(argv: list[str] | None = None) -> None:
    """Command-line entry point."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--steps", type=int, default=60_000)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", default=None, help="the .zip to write (default: the shipped seed's)")
    p.add_argument("--curriculum-steps", type=int, default=20_000)
    p.add_argument("--eval-every", type=int, default=5_000)
    p.add_argument("--eval-episodes", type=int, default=20)
    p.add_argument("--net-arch", type=int, nargs="+", default=[64, 64])
    a = p.parse_args(argv)
    res = train(a.steps, a.seed, a.out, a.curriculum_steps, a.eval_every, a.eval_episodes,
                tuple(a.net_arch))
    print(f"best: {res['best']}\nwall time: {res['wall_s']:.0f} s\n"
          f"saved to {a.out or policy_path(a.seed)}")


if __name__ == "__main__":
    main()
