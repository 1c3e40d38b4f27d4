"""Gather every job's results under a run or sweep directory into one tidy table."""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd

from ioda.core.results import ERROR_JSON, RESULTS_CSV, SUMMARY_JSON, job_problem


def job_dirs(root: str | Path) -> list[Path]:
    """Every directory under ``root`` (itself included) that holds a finished or failed job."""
    root = Path(root)
    found = {p.parent for name in (SUMMARY_JSON, ERROR_JSON) for p in root.rglob(name)}
    return sorted(found)


def collect(root: str | Path, skipped: list[str] | None = None) -> pd.DataFrame:
    """One row per trial of every complete job, plus one row per failed job.

    A job is complete when its files are whole ([job_problem][ioda.core.results.job_problem]).
    A failed job's row carries the config choices it had and its ``error``. A job whose
    files are unreadable or not whole is left out and listed in ``skipped`` (folder and
    reason), so one broken job does not hide the others.
    """
    frames = []
    root = Path(root)
    for job in job_dirs(root):
        name = str(job.relative_to(root)) if job != root else "."
        try:
            if (job / SUMMARY_JSON).exists():
                problem = job_problem(job)
                if problem is not None:
                    raise ValueError(problem)
                frame = pd.read_csv(job / RESULTS_CSV)
            else:
                record = json.loads((job / ERROR_JSON).read_text())
                frame = pd.DataFrame([{**record["columns"], "error": record["error"]}])
        except (OSError, ValueError, KeyError, TypeError, pd.errors.ParserError) as exc:
            if skipped is not None:
                skipped.append(f"{name}: {exc}")
            continue
        frame.insert(0, "job", name)
        frames.append(frame)
    if not frames:
        raise FileNotFoundError(f"no readable job results (summary.json or error.json) under "
                                f"{str(root)!r}")
    return pd.concat(frames, ignore_index=True)
