"""The paper's Fig. 2: trajectories of each condition over the workspace, subgoals and goal."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.figure import Figure
from matplotlib.patches import Rectangle

from ioda.core.files import save_figure
from ioda.core.results import ARRAYS_NPZ, read_job
from ioda.tasks.nav2d.env import Nav2DEnv

SUBGOAL_COLOURS = ("tab:blue", "tab:green", "tab:purple", "tab:orange")


def load_episodes(job_dir: str | Path, limit: int) -> list[dict]:
    """The first ``limit`` episodes of a job: trajectory, subgoals, goal, success."""
    job = read_job(job_dir)
    arrays = job.trial_arrays()
    return [{"trajectory": arrays[i]["trajectory"], "subgoals": arrays[i]["subgoals"],
             "goal": arrays[i]["goal"], "success": bool(job.rows["success"][i])}
            for i in range(min(limit, len(job.rows)))]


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


def plot_fig2(jobs: dict[tuple[str, str], Path], path: str | Path, episodes: int = 3,
              title: str = "", plane: float = 3.0) -> Path:
    """A grid of panels, variants in rows and conditions in columns, saved as PNG.

    Args:
        jobs: ``{(variant, column label): job_dir}``; a label is a condition (``rl``,
            ``stop``, ``ioda``) or ``ioda/<detector>``.
        path: where to write the picture.
        episodes: how many episodes to draw per panel.
        title: a line added to the figure's title (the level, say).
        plane: half-width of the plane drawn (the level's).
    """
    variants = sorted({v for v, _ in jobs})
    present = {k for _, k in jobs}
    labels = [k for k in ("ioda", "rl", "stop") if k in present] + sorted(
        present - {"ioda", "rl", "stop"})
    fig = Figure(figsize=(3.2 * len(labels), 3.8 * len(variants)))
    axes = fig.subplots(len(variants), len(labels), squeeze=False)
    for r, variant in enumerate(variants):
        env = Nav2DEnv(variant, plane=plane)
        for c, label in enumerate(labels):
            job = jobs.get((variant, label))
            ax = axes[r][c]
            if job is None:
                ax.axis("off")
                continue
            eps = load_episodes(job, episodes)
            rate = np.mean([e["success"] for e in load_episodes(job, 10**9)])
            draw_panel(ax, env, eps, f"{variant}: {label} (success {rate:.0%})")
    fig.suptitle("nav2d (paper Fig. 2): user steers x to the subgoals, policy drives y;\n"
                 f"grey = workspace, black = success, red = failure{title}", fontsize=9)
    fig.tight_layout()
    return save_figure(fig, path)


def _column(row) -> str:
    return f"ioda/{row.detector}" if row.condition == "ioda" else str(row.condition)


def plot_sweep(frame: pd.DataFrame, root: str | Path, path: str | Path,
               max_columns: int = 6) -> Path | None:
    """Fig. 2 from a collected sweep: one job per (variant, condition or detector).

    With several levels, the hardest in the sweep is drawn (the last of
    [LEVELS][ioda.tasks.nav2d.levels.LEVELS], ``far`` when present); with several
    policy seeds, the lowest.
    Returns None when no nav2d job of the sweep kept its trajectories.
    """
    from ioda.tasks.nav2d.levels import LEVELS

    rows = frame[frame["task"] == "nav2d"]
    if "error" in rows:
        rows = rows[rows["error"].isna() | (rows["error"].astype(str) == "")]
    title, plane = "", 3.0
    if "level" in rows and rows["level"].notna().any():
        present = [lvl for lvl in LEVELS if lvl in set(rows["level"])]
        if present:
            rows = rows[rows["level"] == present[-1]]
            title, plane = f"; level {present[-1]}", LEVELS[present[-1]].plane
    if "policy_seed" in rows and rows["policy_seed"].notna().any():
        rows = rows[rows["policy_seed"] == rows["policy_seed"].min()]
    jobs: dict[tuple[str, str], Path] = {}
    multiple = rows[rows["condition"] == "ioda"]["detector"].nunique() > 1 if "detector" in rows \
        else False
    for row in rows.sort_values("job").itertuples():
        job = Path(root) / row.job
        label = _column(row) if multiple else str(row.condition)
        if (job / ARRAYS_NPZ).exists() and len({k for _, k in jobs} | {label}) <= max_columns:
            jobs.setdefault((row.variant, label), job)
    return plot_fig2(jobs, path, title=title, plane=plane) if jobs else None


def report_figures(frame: pd.DataFrame, root: str | Path, out_dir: str | Path) -> Path | None:
    """The picture ``ioda-report`` adds to a sweep's report: ``nav2d_fig2.png``."""
    return plot_sweep(frame, root, Path(out_dir) / "nav2d_fig2.png")
