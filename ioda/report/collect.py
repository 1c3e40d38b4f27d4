"""Gather every job's results under a run or sweep directory into one tidy table."""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd

from ioda.core.results import ERROR_JSON, RESULTS_CSV, SUMMARY_JSON


def job_dirs(root: str | Path) -> list[Path]:
    """Every directory under ``root`` (itself included) that holds a finished or failed job."""
    root = Path(root)
    found = {p.parent for name in (SUMMARY_JSON, ERROR_JSON) for p in root.rglob(name)}
    return sorted(found)


def collect(root: str | Path) -> pd.DataFrame:
    """One row per trial of every complete job, plus one row per failed job.

    A job is complete when its ``summary.json`` exists (written last). A failed job's
    row carries the config choices it had and its ``error``.
    """
    frames = []
    for job in job_dirs(root):
        if (job / SUMMARY_JSON).exists() and (job / RESULTS_CSV).exists():
            frame = pd.read_csv(job / RESULTS_CSV)
        elif (job / ERROR_JSON).exists():
            record = json.loads((job / ERROR_JSON).read_text())
            frame = pd.DataFrame([{**record["columns"], "error": record["error"]}])
        else:
            continue
        frame.insert(0, "job", str(job.relative_to(root)) if job != Path(root) else ".")
        frames.append(frame)
    if not frames:
        raise FileNotFoundError(f"no job results (summary.json or error.json) under {str(root)!r}")
    return pd.concat(frames, ignore_index=True)
