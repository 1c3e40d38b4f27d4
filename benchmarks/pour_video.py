"""A rendered trial of ``ioda/Pour-v0``: one condition, one user, the side camera, as a GIF.

The trial is the one ``ioda-bench`` runs for the same config and seed (the same task setup,
user, IODA step and episode loop); frames are taken from the participant's side of the bed.

Usage (the docs' videos, ``docs/img/pour/{rl,stop,ioda}.gif``):

    python benchmarks/pour_video.py condition=ioda user=expectation seed=0 --out docs/img/pour/ioda.gif

Positional arguments are ``ioda-bench`` overrides.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from ioda.bench.compose import compose
from ioda.bench.run import Run
from ioda.core.video import Frames, save_video


def record(overrides: list[str], every: int = 2, width: int = 320, height: int = 240):
    """Run one trial of the composed config and return ``(frames, row)``."""
    run = Run(compose("config", ["task=pour", *overrides]))
    setup = run.setup
    setup.env.unwrapped.width, setup.env.unwrapped.height = width, height
    trial = run.trial(0)
    controller = run.controller()
    frames = Frames(setup.env, every)
    setup.env = frames  # the settling steps after the trial are filmed too
    episode = run.episode(trial, run.env(controller, frames))
    return frames.frames, run.task.results(setup, trial, episode)


def main(argv: list[str] | None = None) -> int:
    """Command-line entry point; returns the exit code."""
    from ioda.tasks.pour.env import CONTROL_DT

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("overrides", nargs="*", help="ioda-bench overrides, e.g. condition=rl")
    parser.add_argument("--out", type=Path, required=True, help="the .gif to write")
    parser.add_argument("--every", type=int, default=3, help="film every N-th step (0.05 s each)")
    parser.add_argument("--width", type=int, default=320)
    parser.add_argument("--height", type=int, default=240)
    args = parser.parse_args(argv)
    t0 = time.perf_counter()
    frames, row = record(args.overrides, args.every, args.width, args.height)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    save_video(frames, args.out, fps=1 / (args.every * CONTROL_DT))
    print(f"{len(frames)} frames -> {args.out} ({args.out.stat().st_size / 1e6:.2f} MB) in "
          f"{time.perf_counter() - t0:.0f} s; pour error {row['pour_error']:.0f} g, time on task "
          f"{row['time_on_task']:.1f} s, bins {[round(row[f'bin_{i}_g']) for i in range(1, 6)]}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
