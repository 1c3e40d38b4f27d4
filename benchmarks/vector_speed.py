"""Episodes per second of an ``ioda-bench`` job, serial against ``vector_envs`` = 2, 4, 8.

For each task, one [Run][ioda.bench.run.Run] of a fixed config and seed is built (the
setup loaded and the IODA step fitted before any clock starts), then its job is executed
with ``vector_envs=1`` (the serial loop) and with each vector size, best of ``--repeats``
wall times per size, and the CPU time the process took (on a busy machine the steadier
figure of the work done). Each vectorised job's ``results.csv`` and ``trajectories.npz`` are
compared with the serial job's, timing columns aside: ``identical`` says whether every
row and array is equal, per episode seed.

    python benchmarks/vector_speed.py --tasks nav2d,pour --sizes 2,4,8 \\
        --out benchmarks/results/vector_speed.json

The figures are wall-clock seconds on whatever machine runs it, with the load average
beside them: on a busy machine they are upper bounds.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd

TIMING = ("ioda_ms_per_step", "trial_cpu_s", "trial_wall_s")
CONFIGS = {
    # The default detector and search (deep_svdd, kdtree), the near level.
    "nav2d": ["task=nav2d", "condition=ioda", "task.max_steps=200"],
    # Fewer beads and a shorter trial than the study's, so that a job fits minutes.
    "pour": ["task=pour", "condition=ioda", "task.n_beads=60", "task.max_steps=150"],
}
EPISODES = {"nav2d": 64, "pour": 16}


def job_tables(out: Path) -> tuple[pd.DataFrame, dict[str, np.ndarray]]:
    """A job's rows without its timing columns, and its arrays."""
    frame = pd.read_csv(out / "results.csv")
    with np.load(out / "trajectories.npz", allow_pickle=False) as data:
        arrays = {key: data[key] for key in data.files}
    return frame.drop(columns=[c for c in TIMING if c in frame]), arrays


def identical(a: tuple, b: tuple) -> bool:
    """Whether two jobs hold the same rows and arrays."""
    (fa, xa), (fb, xb) = a, b
    return (fa.equals(fb) and xa.keys() == xb.keys()
            and all(np.array_equal(xa[k], xb[k], equal_nan=xa[k].dtype.kind == "f") for k in xa))


def measure(task: str, sizes: list[int], episodes: int, seed: int, repeats: int,
            work: Path) -> dict:
    """Time the task's job serially and at each vector size; compare their results."""
    from ioda.bench.compose import compose
    from ioda.bench.run import Run

    overrides = [*CONFIGS[task], f"episodes={episodes}", f"seed={seed}", "progress=false",
                 f"cache_dir={work / 'cache'}"]
    run = Run(compose("config", overrides))
    if run.condition == "ioda":
        run.step()  # fitted before the clocks start
    rows, serial = [], None
    for size in [1, *sizes]:
        run.cfg.vector_envs = size
        times, cpu = [], []
        for r in range(repeats):
            out = work / f"{task}_{size}_{r}"
            t0, c0 = time.perf_counter(), time.process_time()
            run.execute(out)
            times.append(time.perf_counter() - t0)
            cpu.append(time.process_time() - c0)
        tables = job_tables(work / f"{task}_{size}_0")
        serial = tables if size == 1 else serial
        best = min(times)
        row = {"vector_envs": size, "seconds": best, "seconds_all": times,
               "cpu_seconds": min(cpu), "episodes_per_s": episodes / best,
               "episodes_per_cpu_s": episodes / min(cpu), "identical": identical(serial, tables),
               "load_average": [round(x, 2) for x in os.getloadavg()]}
        row["speedup"] = rows[0]["seconds"] / best if rows else 1.0
        row["cpu_speedup"] = rows[0]["cpu_seconds"] / min(cpu) if rows else 1.0
        rows.append(row)
        print(f"{task}: vector_envs={size}: {best:.2f} s wall, {min(cpu):.2f} s CPU, "
              f"{row['episodes_per_s']:.2f} episodes/s (x{row['speedup']:.2f} wall, "
              f"x{row['cpu_speedup']:.2f} CPU), identical={row['identical']}, "
              f"load {row['load_average']}", flush=True)
    steps = int(pd.read_csv(work / f"{task}_1_0" / "results.csv")["steps"].sum())
    return {"config": overrides[:-1], "episodes": episodes, "seed": seed, "steps": steps,
            "detector": run.cfg.detector.name, "search": run.cfg.search.name, "rows": rows}


def markdown(result: dict) -> str:
    """The docs' table of a result: one row per task and vector size."""
    lines = ["| task | vector_envs | wall s | episodes/s | speed-up (wall) | CPU s | speed-up (CPU) "
             "| identical rows | load average (1 min) |",
             "| --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for task, entry in result["tasks"].items():
        for row in entry["rows"]:
            lines.append(f"| {task} | {row['vector_envs']} | {row['seconds']:.1f} | "
                         f"{row['episodes_per_s']:.2f} | x{row['speedup']:.2f} | "
                         f"{row['cpu_seconds']:.1f} | x{row['cpu_speedup']:.2f} | "
                         f"{'yes' if row['identical'] else 'NO'} | {row['load_average'][0]:.1f} |")
    return "\n".join(lines)


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--tasks", default="nav2d,pour")
    parser.add_argument("--sizes", default="2,4,8", help="vector sizes, comma-separated")
    parser.add_argument("--episodes", type=int, default=None,
                        help="episodes per job (default: nav2d 64, pour 16)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--repeats", type=int, default=1, help="runs per size; the best counts")
    parser.add_argument("--out", default="benchmarks/results/vector_speed.json")
    args = parser.parse_args(argv)
    from ioda.core.files import atomic_write

    sizes = [int(s) for s in args.sizes.split(",")]
    result = {"machine": {"cpus": os.cpu_count(), "platform": platform.platform(),
                          "python": platform.python_version()},
              "tasks": {}}
    with tempfile.TemporaryDirectory() as tmp:
        for task in args.tasks.split(","):
            episodes = args.episodes or EPISODES[task]
            print(f"{task}: {episodes} episodes, seed {args.seed}, sizes {sizes}", flush=True)
            result["tasks"][task] = measure(task, sizes, episodes, args.seed, args.repeats,
                                            Path(tmp))
    text = json.dumps(result, indent=2)
    atomic_write(args.out, lambda f: f.write(text.encode()))
    print(markdown(result))
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
