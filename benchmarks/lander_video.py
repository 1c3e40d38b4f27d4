"""Rendered lander trials, one per condition, and how fast a trial runs on one core.

Each condition's trial is the one ``ioda-bench`` runs for the same config and seed (the
same task setup, user, IODA step and episode loop). It writes, per condition, a GIF
(``<out>/<condition>.gif``) and one PNG strip of every condition's frames
(``<out>/strip.png``: a row per condition, frames every ``--every`` steps). Before any
rendering it times ``--timing`` unrendered trials per condition: wall seconds per trial
against the simulated seconds (50 steps a second), on this one process.

Usage (the docs' pictures, ``docs/img/lander/``):

    python benchmarks/lander_video.py task.level=far detector=deep_svdd --out docs/img/lander

Positional arguments are ``ioda-bench`` overrides (``condition`` is set here).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from ioda.bench.compose import compose
from ioda.bench.run import Run
from ioda.core.controller import CONDITIONS
from ioda.core.files import save_figure
from ioda.core.video import Frames, save_video

FPS = 50  # LunarLander's control rate


def timing(overrides: list[str], condition: str, trials: int) -> tuple[float, float, float]:
    """Mean wall and CPU seconds per trial and mean simulated seconds, over ``trials`` unrendered trials.

    CPU seconds are this process's (``time.process_time``): on a shared machine they say
    what one core needs, where wall seconds also count the waits for a core.
    """
    run = Run(compose("config", ["task=lander", f"condition={condition}", *overrides]))
    env = run.env(run.controller())
    walls, cpus, sims = [], [], []
    for episode in range(trials):
        trial = run.trial(episode)
        t0, c0 = time.perf_counter(), time.process_time()
        record = run.episode(trial, env)
        walls.append(time.perf_counter() - t0)
        cpus.append(time.process_time() - c0)
        sims.append(record.steps / FPS)
    return float(np.mean(walls)), float(np.mean(cpus)), float(np.mean(sims))


def record(overrides: list[str], condition: str, every: int, episode: int):
    """Run trial ``episode`` of ``condition``; return ``(frames, row)``."""
    run = Run(compose("config", ["task=lander", f"condition={condition}", *overrides]))
    setup = run.setup
    trial = run.trial(episode)
    frames = Frames(setup.env, every)
    result = run.episode(trial, run.env(run.controller(), frames))
    return frames.frames, run.task.results(setup, trial, result)


def strip(rows: dict[str, list[np.ndarray]], path: Path, columns: int = 6) -> Path:
    """One row per condition of ``columns`` frames spread over its trial."""
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(len(rows), columns, figsize=(2.2 * columns, 1.6 * len(rows)),
                             squeeze=False)
    for r, (label, frames) in enumerate(rows.items()):
        picks = np.linspace(0, len(frames) - 1, columns).round().astype(int)
        for c, k in enumerate(picks):
            ax = axes[r, c]
            ax.imshow(frames[k][:320])
            ax.set_xticks([])
            ax.set_yticks([])
            if c == 0:
                ax.set_ylabel(label, fontsize=8)
    fig.tight_layout()
    return save_figure(fig, path)


def main(argv: list[str] | None = None) -> int:
    """Command-line entry point; returns the exit code."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("overrides", nargs="*", help="ioda-bench overrides, e.g. task.level=far")
    parser.add_argument("--out", type=Path, required=True, help="the folder to write into")
    parser.add_argument("--every", type=int, default=4, help="film every N-th step (0.02 s each)")
    parser.add_argument("--episode", type=int, default=0, help="which trial to film")
    parser.add_argument("--timing", type=int, default=10, help="unrendered trials timed per condition")
    args = parser.parse_args(argv)
    if args.timing:
        for condition in CONDITIONS:
            wall, cpu, sim = timing(args.overrides, condition, args.timing)
            print(f"{condition}: {cpu:.3f} s CPU ({wall:.3f} s wall) per trial for {sim:.2f} s "
                  f"simulated: {sim / cpu:.1f}x real time on one core ({sim / wall:.1f}x in wall "
                  "time, one process)")
    rows = {}
    for condition in CONDITIONS:
        frames, row = record(args.overrides, condition, args.every, args.episode)
        save_video(frames, args.out / f"{condition}.gif", fps=FPS / args.every)
        rows[f"{condition}: score {row['score']:.2f}\n" + ("crash" if row["crashed"] else
              "success" if row["success"] else "landed" if row["landed"] else "in flight")] = frames
        print(f"{condition}: {len(frames)} frames, score {row['score']:.3f}, success {row['success']}, "
              f"crashed {row['crashed']}, miss {row['miss_distance']:.3f}")
    strip(rows, args.out / "strip.png")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
