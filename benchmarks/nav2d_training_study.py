"""What in the training setup makes a ``leave_penalty`` policy erratic outside the workspace?

Trains ``leave_penalty`` policies under a few setups, several seeds each (every seed
kept: none is selected by its outcome), and measures each policy two ways:

- **probe**: on states outside the workspace at each level's distance (the user's x
  out there, the robot's y, the goal in the workspace, drawn at random), the share
  where the policy's y command does not head for the goal at half speed or more; and
  the same inside the workspace as a control;
- **closed loop**: success and score of the unaltered policy (condition ``rl``) on
  each level, 30 episodes.

The setups differ in how much of the plane training visits (``terminate``: episodes end
when the robot leaves the workspace, the shipped setup; ``explore``: they go on
outside) and in how many gradient steps training takes (``fewer_updates``: a quarter,
with the same 30,000 environment steps). The ``terminate`` rows are the shipped
policies themselves.
Writes ``<out>/nav2d_training_study.csv`` and ``.md``:

    python benchmarks/nav2d_training_study.py --out benchmarks/results
"""

from __future__ import annotations

import argparse
import io
import time
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from tqdm.auto import tqdm

from ioda.bench.compose import compose
from ioda.bench.run import Run
from ioda.core.files import atomic_write
from ioda.core.policy_files import load_sac_actor
from ioda.stats import format_mean_ci, mean_ci
from ioda.tasks.nav2d import POLICY_SEEDS, policy_path
from ioda.tasks.nav2d.levels import LEVELS
from ioda.tasks.nav2d.train import SETUP

VARIANT = "leave_penalty"
SETUPS: dict[str, dict[str, Any]] = {
    "terminate": {},  # the shipped setup: read the shipped policies
    "explore": {"env_kwargs": {}},
    "fewer_updates": {"n_envs": 4},
}
DESCRIPTIONS = {
    "terminate": "leaving the workspace ends the episode; one gradient step per step (shipped)",
    "explore": "as terminate, but episodes go on outside the workspace",
    "fewer_updates": "as terminate, with 4 envs side by side: one gradient step per 4 steps",
}
BANDS = {"inside": (-0.45, -0.05), **{name: lvl.margin for name, lvl in LEVELS.items()
                                      if name in ("near", "mid", "far")}}


def probe(policy, margin: tuple[float, float], n: int = 1000, seed: int = 0) -> float:
    """Share of probe states where the y command is below half speed toward the goal.

    States: x at ``margin`` beyond the workspace's x-edge (either side; negative margins
    lie inside), y in the lane, the goal in the workspace at least 0.3 away along y.
    """
    rng = np.random.default_rng(seed)
    x = (0.5 + rng.uniform(*margin, n)) * rng.choice([-1.0, 1.0], n)
    y, gy = rng.uniform(-2.4, 2.4, n), rng.uniform(-2.45, 2.45, n)
    gx = rng.uniform(-0.45, 0.45, n)
    keep = np.abs(gy - y) > 0.3
    obs = np.stack([x, y, gx, gy], 1)[keep].astype(np.float32)
    toward = np.asarray(policy(obs))[:, 1] * np.sign(obs[:, 3] - obs[:, 1])
    return float((toward < 0.5).mean())


def closed_loop(policy_file: Path, level: str, episodes: int, out: Path) -> dict[str, float]:
    """Success and score of the unaltered policy (``rl``) on ``level``."""
    cfg = compose("config", [
        "condition=rl", f"task.variant={VARIANT}", f"task.level={level}",
        f"task.policy={policy_file}", f"episodes={episodes}", "progress=false", "cache_dir=null"])
    summary = Run(cfg).execute(out)
    return {"success": summary["success"], "score": summary["score"]}


def policy_file(setup: str, seed: int, work: Path) -> tuple[Path, float]:
    """The policy of ``setup`` and ``seed``, trained into ``work`` unless shipped; and its
    training time in seconds (0 when it was already there)."""
    if setup == "terminate":
        return policy_path(VARIANT, seed), 0.0
    from ioda.tasks.nav2d.train import train

    path = work / f"{setup}_seed{seed}.zip"
    if path.is_file() and path.with_suffix(".json").is_file():
        return path, 0.0
    t0 = time.perf_counter()
    train(VARIANT, seed, path, **SETUPS[setup])
    return path, time.perf_counter() - t0


def table(frame: pd.DataFrame) -> str:
    """Markdown: per setup, mean and 95% CI across seeds of every measure."""
    measures = [c for c in frame.columns if c.startswith(("wrong_", "rl_"))]
    lines = ["| setup | seeds | " + " | ".join(measures) + " |",
             "| --- | --- | " + " | ".join("---" for _ in measures) + " |"]
    for setup in SETUPS:
        group = frame[frame["setup"] == setup]
        if group.empty:
            continue
        cells = [format_mean_ci(*mean_ci(group[m]), ".2f", ".2f") for m in measures]
        lines.append(f"| {setup} | {len(group)} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> None:
    """Command-line entry point."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("benchmarks/results"))
    parser.add_argument("--work", type=Path, default=Path("outputs/study_training"),
                        help="where the policies of the setups not shipped are trained")
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2],
                        help="training seeds of the setups not shipped (the shipped "
                             f"setup uses all its seeds {list(POLICY_SEEDS)})")
    parser.add_argument("--episodes", type=int, default=30)
    parser.add_argument("--setups", nargs="+", default=list(SETUPS), choices=list(SETUPS))
    args = parser.parse_args(argv)
    args.work.mkdir(parents=True, exist_ok=True)
    jobs = [(s, seed) for s in args.setups
            for seed in (POLICY_SEEDS if s == "terminate" else args.seeds)]
    rows, t0 = [], time.perf_counter()
    for setup, seed in tqdm(jobs, desc="setups x seeds"):
        path, seconds = policy_file(setup, seed, args.work)
        policy = load_sac_actor(path)
        row: dict[str, Any] = {"setup": setup, "seed": seed, "train_seconds": round(seconds, 1)}
        for band, margin in BANDS.items():
            row[f"wrong_{band}"] = probe(policy, margin)
        for level in ("near", "mid", "far"):
            loop = closed_loop(path, level, args.episodes, args.work / "runs" / f"{setup}_{seed}_{level}")
            row[f"rl_success_{level}"], row[f"rl_score_{level}"] = loop["success"], loop["score"]
        rows.append(row)
    frame = pd.DataFrame(rows)
    buffer = io.StringIO()
    frame.to_csv(buffer, index=False)
    atomic_write(args.out / "nav2d_training_study.csv", lambda f: f.write(buffer.getvalue().encode()))
    described = "\n".join(f"- `{k}`: {v}" for k, v in DESCRIPTIONS.items() if k in args.setups)
    text = (f"# nav2d training study ({VARIANT})\n\n{described}\n\nEvery setup: SAC, "
            f"{'x'.join(map(str, SETUP['net_arch']))} networks, {SETUP['steps']} steps unless "
            "noted. `wrong_<band>`: share of probe states where the y command is below half "
            "speed toward the goal (inside: control; near/mid/far: the levels' subgoal "
            f"distances). `rl_*`: the unaltered policy, {args.episodes} episodes per level. "
            "Means and 95% CIs across training seeds.\n\n" + table(frame) +
            f"\n\n`python benchmarks/nav2d_training_study.py --out {args.out}`: "
            f"{time.perf_counter() - t0:.0f} s here.\n")
    atomic_write(args.out / "nav2d_training_study.md", lambda f: f.write(text.encode()))
    print(text)


if __name__ == "__main__":
    main()
