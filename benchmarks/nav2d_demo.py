"""``make demo``: the paper's simulation, rl vs stop vs ioda on both nav2d variants.

Runs one ``ioda-bench`` job in-process (an ``ioda.bench.run.Run``) for each variant and
condition (Deep SVDD + L1, as in the paper) at one level (``far`` by default: one subgoal
2.2-3.0 beyond the workspace's edge, where the unaltered policies fail often) with the
shipped policy of seed 0, prints one comparison table and writes a Fig. 2 style picture:

    python benchmarks/nav2d_demo.py --episodes 50 --out outputs/demo
"""

from __future__ import annotations

import argparse
from pathlib import Path

from ioda.bench.compose import compose
from ioda.bench.run import Run
from ioda.core.controller import CONDITIONS
from ioda.core.files import atomic_write
from ioda.tasks.nav2d.env import VARIANTS
from ioda.tasks.nav2d.figures import plot_fig2
from ioda.tasks.nav2d.levels import get_level

COLUMNS = ("success", "score", "steps", "ood_fraction", "expectation_deviation",
           "ioda_ms_per_step")


def comparison_table(summaries: dict[tuple[str, str], dict]) -> str:
    """Markdown: one row per variant and condition, the episode means."""
    lines = ["| variant | condition | episodes | " + " | ".join(COLUMNS) + " |",
             "| --- | --- | --- | " + " | ".join("---" for _ in COLUMNS) + " |"]
    for (variant, condition), s in summaries.items():
        cells = [f"{s[c]:.3g}" for c in COLUMNS]
        lines.append(f"| {variant} | {condition} | {s['trials']} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> None:
    """Command-line entry point."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=50, help="episodes per variant and condition")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--level", default="far", help="near, mid, sparse or far")
    parser.add_argument("--policy-seed", type=int, default=0, help="which shipped policy")
    parser.add_argument("--out", type=Path, default=Path("outputs/demo"))
    parser.add_argument("overrides", nargs="*", help="extra ioda-bench overrides, e.g. detector=knn")
    args = parser.parse_args(argv)
    summaries, jobs = {}, {}
    for variant in VARIANTS:
        for condition in CONDITIONS:
            cfg = compose("config", [
                f"task.variant={variant}", f"condition={condition}", f"episodes={args.episodes}",
                f"task.level={args.level}", f"task.policy_seed={args.policy_seed}",
                f"seed={args.seed}", f"cache_dir={args.out / 'cache'}", *args.overrides])
            job = args.out / variant / condition
            summaries[(variant, condition)] = Run(cfg).execute(job)
            jobs[(variant, condition)] = job
    table = comparison_table(summaries)
    atomic_write(args.out / "comparison.md", lambda f: f.write((table + "\n").encode()))
    figure = plot_fig2(jobs, args.out / "fig2.png", title=f"; level {args.level}",
                       plane=get_level(args.level).plane)
    print(table)
    print(f"\nlevel {args.level}, policy seed {args.policy_seed}. success: the user reached "
          "every subgoal, then the goal; score: progress x optimal time / time (1 = as fast "
          "as a robot driven optimally on both axes); means over episodes")
    print(f"picture: {figure}\nper-episode results: {args.out}/<variant>/<condition>/results.csv")


if __name__ == "__main__":
    main()
