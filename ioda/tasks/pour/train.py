"""Train a SAC carry policy for [`PourEnv`][ioda.tasks.pour.env.PourEnv] (beads off).

Usage (the shipped policies are seeds 0, 1 and 2, one setup, none selected by outcome):

    python -m ioda.tasks.pour.train --steps 60000 --seed 0

writes ``ioda/tasks/pour/policies/carry_seed0.zip`` and, beside it, ``carry_seed0.json``
(the run's settings, its best evaluation and its wall time).

The start-goal distance grows linearly over the first ``curriculum_steps`` steps
(`PourEnv.set_curriculum`). Every ``eval_every`` steps the policy is evaluated
deterministically on random carries and on the study's bed carry; the best checkpoint by
score (random-carry success rate + 0.5 if the bed carry succeeds; ties: mean return) is
written atomically to ``out``, so ``out`` always holds a complete zip (the rollout,
evaluation and checkpoint are [ioda.core.training][]'s).
"""

from __future__ import annotations

import argparse
import json
import os
import time
from pathlib import Path

import numpy as np

from ioda.core import training
from ioda.core.files import atomic_write
from ioda.tasks.pour import policy_path
from ioda.tasks.pour.env import MAX_SPEED, SPILL_SPEED, PourEnv

EVAL_SEED = 10_000  # evaluation episodes use seeds EVAL_SEED, EVAL_SEED + 1, ...


def load_carry_policy(path: str | os.PathLike | None = None):
    """Load a SAC carry policy (the shipped seed 0 by default) on the CPU, with SB3.

    Training and history collection only: `SAC.load` unpickles, so a run of the benchmark
    reads policies with [load_sac_actor][ioda.core.policy_files.load_sac_actor] instead.
    """
    from stable_baselines3 import SAC

    return SAC.load(str(policy_path(0) if path is None else path), device="cpu")


def carry(policy: training.Policy, env: PourEnv, seed: int, options: dict | None = None) -> dict:
    """One deterministic carry of ``policy`` (``obs -> action``), measured.

    Returns:
        ``success`` (goal reached), ``ret`` (return), ``steps``, ``spill_steps`` (steps where
        the spill rule fired), ``max_roll_deg`` (the largest tilt) and ``final_info``.
    """
    record = training.rollout(policy, env, seed, options)
    steps = record.infos[1:]
    return {
        "success": bool(record.final_info["is_success"]),
        "ret": record.ret,
        "steps": record.steps,
        "spill_steps": sum(int(info["spill_rule"]) for info in steps),
        "max_roll_deg": max([0.0, *(abs(info["roll_deg"]) for info in steps)]),
        "final_info": record.final_info,
    }


def evaluate(policy: training.Policy, n_episodes: int = 20, seed: int = EVAL_SEED) -> dict:
    """Success rates of ``policy`` (``obs -> action``) on random carries and on the bed carry.

    Beads are off. Returns ``success`` and ``mean_return`` over ``n_episodes`` random
    carries (full goal distance), ``spill_free`` (fraction of those without a spill-rule
    step), and ``bed_success`` / ``bed_steps`` / ``bed_spill_steps`` / ``bed_max_roll_deg``
    for BED_START -> BED_GOAL.
    """
    env = PourEnv(n_beads=0, task="carry", curriculum=1.0)
    runs = training.evaluate(policy, env, n_episodes, seed,
                             succeeded=lambda r: r.final_info["is_success"])
    spill_free = [not any(info["spill_rule"] for info in r.infos[1:]) for r in runs.rollouts]
    bed = carry(policy, PourEnv(n_beads=0, task="bed"), seed)
    return {
        "success": runs.success,
        "mean_return": runs.mean_return,
        "spill_free": float(np.mean(spill_free)),
        "bed_success": bed["success"],
        "bed_steps": bed["steps"],
        "bed_spill_steps": bed["spill_steps"],
        "bed_max_roll_deg": bed["max_roll_deg"],
    }


def score(result: dict) -> tuple[float, float]:
    """A checkpoint's rank: random-carry success + 0.5 if the bed carry succeeds; then return."""
    return result["success"] + 0.5 * result["bed_success"], result["mean_return"]


def curriculum(curriculum_steps: int, start_frac: float = 0.1):
    """The goal-distance schedule: ``start_frac`` at step 0, growing linearly to 1 at
    ``curriculum_steps`` (set on the training envs until then)."""

    def schedule(steps: int, env) -> None:
        if steps <= curriculum_steps:
            t = min(steps / max(curriculum_steps, 1), 1.0)
            env.env_method("set_curriculum", start_frac + (1 - start_frac) * t)

    return schedule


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
    import torch
    from stable_baselines3 import SAC
    from stable_baselines3.common.monitor import Monitor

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
    checkpoint = training.BestCheckpoint(
        out, steps, eval_every, lambda policy: evaluate(policy, eval_episodes), score,
        schedule=curriculum(curriculum_steps), desc="SAC pour carry")
    model.learn(total_timesteps=steps, callback=checkpoint.callback())
    best = checkpoint.best_result
    wall = time.perf_counter() - t0
    summary = {"steps": steps, "seed": seed, "net_arch": list(net_arch),
               "curriculum_steps": curriculum_steps, "max_speed": MAX_SPEED,
               "spill_speed": SPILL_SPEED, "best": best, "wall_seconds": round(wall, 1)}
    text = json.dumps(summary, indent=2, default=float) + "\n"
    atomic_write(out.with_suffix(".json"), lambda f: f.write(text.encode()))
    return {"best": best, "history": checkpoint.history, "wall_s": wall}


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
