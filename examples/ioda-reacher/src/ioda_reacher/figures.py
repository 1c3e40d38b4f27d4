"""The reacher's report picture: final distances per combination, and distance over time."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
from ioda.core.files import save_figure
from ioda.core.results import IncompleteJob, read_job


def _label(row) -> str:
    if row["condition"] != "ioda":
        return str(row["condition"])
    return f"ioda/{row['detector']}/{row['metric']}/{row['search']}"


def _distances(job_dir: Path, episodes) -> list[np.ndarray]:
    """Each listed episode's fingertip-to-target distance per step, from the job's arrays."""
    try:
        arrays = read_job(job_dir).arrays()
    except (IncompleteJob, OSError, ValueError):
        return []
    return [arrays[f"distance_{int(e)}"] for e in episodes if f"distance_{int(e)}" in arrays]


def plot_distances(frame: pd.DataFrame, root: str | Path, path: str | Path) -> Path | None:
    """Final distance of every trial (left) and mean distance over time (right), per combination.

    Args:
        frame: the collected results (``ioda-report``'s table); only reacher rows are drawn.
        root: the run or sweep directory the ``job`` column is relative to.
        path: where to write the PNG.

    Returns:
        ``path``, or None when the frame holds no reacher trial.
    """
    rows = frame[frame["task"] == "reacher"] if "task" in frame else frame.iloc[:0]
    if "final_distance" in rows:
        rows = rows[rows["final_distance"].notna()]
    if rows.empty:
        return None
    from matplotlib.figure import Figure

    rows = rows.assign(label=rows.apply(_label, axis=1))
    names = sorted(rows["label"].unique())
    fig = Figure(figsize=(9, 1.8 + 0.3 * len(names)))
    left, right = fig.subplots(1, 2)
    for i, name in enumerate(names):
        group = rows[rows["label"] == name]
        jitter = np.random.default_rng(i).uniform(-0.15, 0.15, len(group))
        left.scatter(group["final_distance"], i + jitter, s=8, alpha=0.6)
        left.plot([group["final_distance"].median()] * 2, [i - 0.3, i + 0.3], color="k")
        curves = [c for job, g in group.groupby("job")
                  for c in _distances(Path(root) / str(job), g["episode"])]
        if curves:
            steps = min(len(c) for c in curves)
            right.plot(np.mean([c[:steps] for c in curves], axis=0), label=name)
    left.set_yticks(range(len(names)), names, fontsize=7)
    left.invert_yaxis()
    left.set_xlabel("final fingertip-to-target distance (m)")
    right.set_xlabel("step")
    right.set_ylabel("mean distance (m)")
    right.legend(fontsize=6)
    fig.suptitle("reacher", fontsize=9)
    fig.tight_layout()
    return save_figure(fig, path)
