"""Detection lead time per detector: the jobs that watched the unaltered policy.

A job run with ``condition=rl monitor=true`` lets the detector watch the policy without
acting ([ioda.core.lead_time][]), so every detector sees the same episodes and the same
failures: the comparison is paired by construction. Per detector, over its watching jobs:
how many episodes failed, the share of them flagged at or before the failure step, and the
mean lead (steps from the first flag to the failure) over those flagged in time, each with
a 95% CI across policy seeds (the jobs of one seed averaged first).
"""

from __future__ import annotations

from typing import Any

import pandas as pd

from ioda.report.leaderboard.entries import REPLICATE
from ioda.stats import mean_ci

COLUMNS = ("lead_time_steps", "lead_time_detected", "lead_time_failures")


def lead_times(frame: pd.DataFrame, task: str) -> list[dict[str, Any]]:
    """One entry per detector that watched ``task``'s unaltered policy, most failures flagged first.

    Each: ``detector``, ``jobs``, ``failures`` (failing episodes in all), ``detected`` and
    ``steps`` (``{"mean", "half"}`` across policy seeds; a seed whose failures were never
    flagged in time has no ``steps``). Empty when the results hold no such job.
    """
    if not set(COLUMNS) <= set(frame.columns) or "condition" not in frame:
        return []
    rows = frame[(frame["task"] == task) & (frame["condition"] == "rl")
                 & frame["lead_time_failures"].notna()]
    if rows.empty:
        return []
    # the lead-time columns are per job: one value per job
    jobs = rows.groupby("job", sort=True).agg({"detector": "first", **{c: "first" for c in COLUMNS},
                                               **({REPLICATE: "first"} if REPLICATE in rows else {})})
    replicate = REPLICATE if REPLICATE in jobs and jobs[REPLICATE].notna().any() else None
    entries = []
    for detector, group in jobs.groupby("detector", sort=True):
        by = group.groupby(replicate) if replicate else group.groupby(level=0)
        detected, steps = mean_ci(by["lead_time_detected"].mean()), mean_ci(by["lead_time_steps"].mean())
        entries.append({"detector": str(detector), "jobs": int(len(group)),
                        "failures": int(group["lead_time_failures"].sum()),
                        "detected": {"mean": detected[0], "half": detected[1]},
                        "steps": {"mean": steps[0], "half": steps[1]}})
    entries.sort(key=lambda e: (-_or_minus(e["detected"]["mean"]), -_or_minus(e["steps"]["mean"]),
                                e["detector"]))
    return entries


def _or_minus(value: float | None) -> float:
    return -1.0 if value is None or value != value else float(value)
