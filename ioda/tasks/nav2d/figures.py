"""The paper's Fig. 2: trajectories of each condition over the workspace, subgoals and goal."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
from matplotlib.patches import Rectangle  # noqa: E402

from ioda.core.files import atomic_path  # noqa: E402
from ioda.core.results import ARRAYS_NPZ, RESULTS_CSV  # noqa: E402
from ioda.tasks.nav2d.env import Nav2DEnv  # noqa: E402

SUBGOAL_COLOURS = ("tab:blue", "tab:green", "tab:purple", "tab:orange")


def load_episodes(job_dir: str | Path, limit: int) -> list[dict]:
    """The first ``limit`` episodes of a job: trajectory, subgoals, goal, success."""
    job_dir = Path(job_dir)
    results = pd.read_csv(job_dir / RESULTS_CSV)
    with np.load(job_dir / ARRAYS_NPZ, allow_pickle=False) as arrays:
        return [{"trajectory": arrays[f"trajectory_{i}"], "subgoals": arrays[f"subgoals_{i}"],
                 "goal": arrays[f"goal_{i}"], "success": bool(results["success"][i])}
                for i in range(min(limit, len(results)))]


def draw_panel(ax, env: Nav2DEnv, episodes: list[dict], title: str) -> None:
    """One panel: the workspace shaded grey, each episode's path, subgoals and goal."""
    low, high = env.workspace_low, env.workspace_high
    ax.add_patch(Rectangle(low, *(high - low), color="0.85", zorder=0))
    for ep in episodes:
        path = ep["trajectory"]
        ax.plot(path[:, 0], path[:, 1], lw=1.0, alpha=0.8,
                color="tab:red" if not ep["success"] else "black", zorder=2)
        for j, sub in enumerate(ep["subgoals"]):
            ax.scatter(*sub, s=30, color=SUBGOAL_COLOURS[j % len(SUBGOAL_COLOURS)], zorder=3)
        ax.scatter(*ep["goal"], marker="*", s=90, color="gold", edgecolor="k", zorder=4)
    ax.set_xlim(-env.plane, env.plane)
    ax.set_ylim(-env.plane, env.plane)
    ax.set_aspect("equal")
    ax.set_title(title, fontsize=9)
    ax.tick_params(labelsize=7)


def plot_fig2(jobs: dict[tuple[str, str], Path], path: str | Path, episodes: int = 3) -> Path:
    """A grid of panels, variants in rows and conditions in columns, saved as PNG.

    Args:
        jobs: ``{(variant, condition): job_dir}``.
        path: where to write the picture.
        episodes: how many episodes to draw per panel.
    """
    variants = sorted({v for v, _ in jobs})
    conditions = [c for c in ("ioda", "rl", "stop") if any(c == k for _, k in jobs)]
    fig, axes = plt.subplots(len(variants), len(conditions), squeeze=False,
                             figsize=(3.2 * len(conditions), 3.8 * len(variants)))
    for r, variant in enumerate(variants):
        env = Nav2DEnv(variant)
        for c, condition in enumerate(conditions):
            job = jobs.get((variant, condition))
            ax = axes[r][c]
            if job is None:
                ax.axis("off")
                continue
            eps = load_episodes(job, episodes)
            rate = np.mean([e["success"] for e in load_episodes(job, 10**9)])
            draw_panel(ax, env, eps, f"{variant}: {condition} (success {rate:.0%})")
    fig.suptitle("nav2d (paper Fig. 2): user steers x to the subgoals, policy drives y;\n"
                 "grey = workspace, black = success, red = failure", fontsize=9)
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110, format="png")
    plt.close(fig)
    return Path(path)


def plot_sweep(frame: pd.DataFrame, root: str | Path, path: str | Path) -> Path | None:
    """Fig. 2 from a collected sweep: the first job of each (variant, condition) under ``root``.

    Returns None when no nav2d job of the sweep kept its trajectories.
    """
    jobs: dict[tuple[str, str], Path] = {}
    rows = frame[frame["task"] == "nav2d"].sort_values("job")
    for row in rows.itertuples():
        job = Path(root) / row.job
        if (job / ARRAYS_NPZ).exists():
            jobs.setdefault((row.variant, row.condition), job)
    return plot_fig2(jobs, path) if jobs else None


def report_figures(frame: pd.DataFrame, root: str | Path, out_dir: str | Path) -> Path | None:
    """The picture ``ioda-report`` adds to a sweep's report: ``nav2d_fig2.png``."""
    return plot_sweep(frame, root, Path(out_dir) / "nav2d_fig2.png")
