"""The paper's Figs. 4 and 5 for the pour study, from ioda-bench job directories.

* ``pour_trajectories.png`` (Fig. 5): the cup's path over the flower bed, seen from above,
  one panel per user and condition, every trial of the panel drawn; the redder a point,
  the longer the cup stood still there (capped at ``still_cap`` seconds).
* ``pour_performance.png`` (Fig. 4): pour error (mean and 95% CI) and time on task (mean
  and standard deviation, as in the paper) per condition, one group of bars per user.
* ``pour_bins.png``: the mean grams in each bin per user and condition, against the 68 g
  share (STOP's "one or two flowers" shows as one or two tall bars).

Usage:

    python -m ioda.tasks.pour.figures outputs/paper_pour --out docs/img/pour
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.cm import ScalarMappable
from matplotlib.collections import LineCollection
from matplotlib.colors import LinearSegmentedColormap, Normalize
from matplotlib.figure import Figure
from matplotlib.patches import Rectangle

from ioda.core.controller import CONDITIONS
from ioda.core.files import save_figure
from ioda.core.results import read_jobs
from ioda.stats import mean_ci
from ioda.tasks.pour.env import CONTROL_DT
from ioda.tasks.pour.model import BED_GOAL, BED_START, PourLayout
from ioda.tasks.pour.task import STILL_SPEED

COLOURS = {"rl": "#c44e52", "stop": "#dd8452", "ioda": "#4c72b0"}


def still_runs(speed: np.ndarray, threshold: float = STILL_SPEED) -> np.ndarray:
    """For each step, how long (s) the still spell it belongs to lasts (0 while moving)."""
    still = np.asarray(speed) < threshold
    out = np.zeros(len(still))
    start = None
    for k, s in enumerate([*still, False]):
        if s and start is None:
            start = k
        elif not s and start is not None:
            out[start:k] = (k - start) * CONTROL_DT
            start = None
    return out


def load_trials(root: str | Path) -> list[dict]:
    """Every pour trial under ``root``: its results row plus ``trajectory`` and ``speed``.

    Only complete jobs are read ([ioda.core.results.read_jobs][]); failed ones hold no trials.
    """
    root = Path(root)
    trials = []
    for job in read_jobs(root):
        if job.error is not None or "task" not in job.rows or not (job.rows["task"] == "pour").any():
            continue
        for row, arrays in zip(job.rows.to_dict("records"), job.trial_arrays(), strict=True):
            if row.get("task") == "pour" and "trajectory" in arrays:
                trials.append({**row, "job": str(job.folder), "trajectory": arrays["trajectory"],
                               "speed": arrays["speed"]})
    if not trials:
        raise FileNotFoundError(f"no pour trials (results.csv + trajectories.npz) under {str(root)!r}")
    return trials


def _ok(trial: dict) -> bool:
    err = trial.get("error")
    return err is None or (isinstance(err, float) and math.isnan(err)) or str(err) == ""


def _scalars(trials: list[dict]) -> tuple[pd.DataFrame, list[str], list[str]]:
    """The finished trials' scalar columns, their users, and their conditions in plot order."""
    frame = pd.DataFrame([{k: v for k, v in t.items() if not isinstance(v, np.ndarray)}
                          for t in trials if _ok(t)])
    users = sorted(frame["user"].unique())
    return frame, users, [c for c in CONDITIONS if c in set(frame["condition"])]


def _bed(ax, layout: PourLayout) -> None:
    hx, hy = layout.bin_half_size
    for x in layout.bin_x:
        ax.add_patch(Rectangle((x - hx, layout.bin_y - hy), 2 * hx, 2 * hy, facecolor="#d8ead2",
                               edgecolor="#4f7942", lw=0.8, zorder=0))
    ax.scatter(*BED_START[:2], marker="o", s=25, color="k", zorder=4)
    ax.scatter(*BED_GOAL[:2], marker="*", s=80, color="gold", edgecolor="k", zorder=4)


def plot_trajectories(trials: list[dict], path: str | Path, still_cap: float = 2.0,
                      users: list[str] | None = None) -> Path:
    """Fig. 5: top view of every cup path, coloured by how long the cup stood still there."""
    users = users or sorted({t["user"] for t in trials})
    conditions = [c for c in CONDITIONS if any(t["condition"] == c for t in trials)]
    layout = PourLayout(n_beads=0)
    fig = Figure(figsize=(3.3 * len(conditions) + 0.9, 1.75 * len(users) + 0.5),
                 layout="constrained")
    axes = fig.subplots(len(users), len(conditions), squeeze=False)
    cmap = LinearSegmentedColormap.from_list("still", ["0.3", "#f4a582", "#b2182b", "#4a0010"])
    norm = Normalize(0.0, still_cap)
    for r, user in enumerate(users):
        for c, condition in enumerate(conditions):
            ax = axes[r][c]
            _bed(ax, layout)
            panel = [t for t in trials if t["user"] == user and t["condition"] == condition
                     and _ok(t)]
            for t in panel:
                xy = t["trajectory"][:, :2]
                if len(xy) < 2:
                    continue
                still = np.minimum(still_runs(t["speed"]), still_cap)
                segments = np.stack([xy[:-1], xy[1:]], axis=1)
                colours = cmap(norm(still))
                ax.add_collection(LineCollection(segments, colors=colours, lw=1.0, alpha=0.8,
                                                 zorder=2))
                stops = still > 0  # mark where it stood, so short stops show too
                if stops.any():
                    ax.scatter(xy[1:][stops, 0], xy[1:][stops, 1], c=still[stops], cmap=cmap,
                               norm=norm, s=6 + 30 * norm(still[stops]), lw=0, zorder=3)
            err = np.mean([t["pour_error"] for t in panel]) if panel else math.nan
            ax.set_title(f"{user}: {condition} (n={len(panel)}, pour error {err:.0f} g)", fontsize=8)
            ax.set_xlim(-0.7, 0.85)
            ax.set_ylim(-0.35, 0.35)
            ax.set_aspect("equal")
            ax.tick_params(labelsize=6)
            if r == len(users) - 1:
                ax.set_xlabel("x along the bed (m)", fontsize=7)
            if c == 0:
                ax.set_ylabel("y (m)", fontsize=7)
    sm = ScalarMappable(cmap=cmap, norm=norm)
    fig.colorbar(sm, ax=axes, shrink=0.8, pad=0.01).set_label(
        f"time the cup stood still there (s, capped at {still_cap:g})", fontsize=7)
    fig.suptitle("pour (paper Fig. 5): cup paths over the five bins, start (dot) to goal (star)",
                 fontsize=9)
    return save_figure(fig, path, dpi=100)


def plot_performance(trials: list[dict], path: str | Path) -> Path:
    """Fig. 4: pour error (mean, 95% CI) and time on task (mean, SD) per condition and user."""
    frame, users, conditions = _scalars(trials)
    fig = Figure(figsize=(1.6 + 1.4 * len(users) * len(conditions) / 2, 5.2))
    axes = fig.subplots(2, 1)
    width = 0.8 / max(len(conditions), 1)
    for k, condition in enumerate(conditions):
        for ax, column, spread in ((axes[0], "pour_error", "ci"), (axes[1], "time_on_task", "sd")):
            means, bars = [], []
            for user in users:
                values = frame.loc[(frame["user"] == user) & (frame["condition"] == condition), column]
                mean, half = mean_ci(values)
                means.append(mean)
                bars.append(half if spread == "ci" else float(np.std(values, ddof=1))
                            if len(values) > 1 else 0.0)
            xs = np.arange(len(users)) + (k - (len(conditions) - 1) / 2) * width
            ax.bar(xs, means, width, yerr=[0 if math.isnan(b) else b for b in bars], capsize=3,
                   color=COLOURS[condition], label=condition)
    axes[0].set_ylabel("pour error (g)")
    axes[0].set_title("pour error: mean and 95% CI (lower is better)", fontsize=9)
    axes[1].set_ylabel("time on task (s)")
    axes[1].set_title("time on task: mean and standard deviation", fontsize=9)
    for ax in axes:
        ax.set_xticks(range(len(users)), [f"user: {u}" for u in users], fontsize=8)
        ax.legend(fontsize=7)
    fig.tight_layout()
    return save_figure(fig, path, dpi=100)


def plot_bins(trials: list[dict], path: str | Path) -> Path:
    """Mean grams per bin (with 95% CI) per user and condition, against the 68 g share."""
    frame, users, conditions = _scalars(trials)
    bins = sorted((c for c in frame.columns if c.startswith("bin_") and c.endswith("_g")),
                  key=lambda c: int(c.split("_")[1]))
    fig = Figure(figsize=(1.2 + 3.2 * len(users), 2.8))
    axes = fig.subplots(1, len(users), squeeze=False, sharey=True)
    width = 0.8 / max(len(conditions), 1)
    for ax, user in zip(axes[0], users, strict=True):
        for k, condition in enumerate(conditions):
            g = frame[(frame["user"] == user) & (frame["condition"] == condition)]
            stats_ = [mean_ci(g[b]) for b in bins]
            xs = np.arange(len(bins)) + (k - (len(conditions) - 1) / 2) * width
            ax.bar(xs, [m for m, _ in stats_], width, color=COLOURS[condition], label=condition,
                   yerr=[0 if math.isnan(h) else h for _, h in stats_], capsize=2)
        ax.axhline(68.0, color="k", lw=0.8, ls="--")
        ax.set_xticks(range(len(bins)), [f"bin {i + 1}" for i in range(len(bins))], fontsize=7)
        ax.set_title(f"user: {user}", fontsize=9)
        ax.legend(fontsize=7)
    axes[0][0].set_ylabel("beads in the bin (g); dashed: the 68 g share")
    fig.tight_layout()
    return save_figure(fig, path, dpi=100)


def report_figures(frame: pd.DataFrame, root: str | Path, out_dir: str | Path) -> list[Path]:
    """The pictures ``ioda-report`` adds to a sweep's report: Figs. 5 and 4, and the bins.

    It also writes the paper's comparisons, ``pour_study.md`` and ``pour_study.csv``
    ([ioda.tasks.pour.study][]), beside them.
    """
    from ioda.tasks.pour.study import write_study

    try:
        trials = load_trials(root)
    except FileNotFoundError:
        return []
    out_dir = Path(out_dir)
    write_study(frame, out_dir)
    return [plot_trajectories(trials, out_dir / "pour_trajectories.png"),
            plot_performance(trials, out_dir / "pour_performance.png"),
            plot_bins(trials, out_dir / "pour_bins.png")]


def main(argv: list[str] | None = None) -> int:
    """Command-line entry point; returns the exit code."""
    parser = argparse.ArgumentParser(description="Figs. 4 and 5 of the pour study from a sweep")
    parser.add_argument("source", type=Path, help="a run or sweep directory of task=pour jobs")
    parser.add_argument("--out", type=Path, default=None, help="where to write (default: SOURCE)")
    parser.add_argument("--still-cap", type=float, default=2.0,
                        help="standing-still time (s) drawn reddest (the paper: 7.5)")
    args = parser.parse_args(argv)
    out = args.out or args.source
    try:
        trials = load_trials(args.source)
    except FileNotFoundError as exc:
        parser.exit(2, f"{exc}\n")
    paths = [plot_trajectories(trials, out / "pour_trajectories.png", args.still_cap),
             plot_performance(trials, out / "pour_performance.png"),
             plot_bins(trials, out / "pour_bins.png")]
    print(f"{len(trials)} trials -> " + ", ".join(str(p) for p in paths))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
