"""Per-trial results and their summary, written whole or not at all."""

from __future__ import annotations

import csv
import hashlib
import io
import json
import logging
from pathlib import Path
from typing import Any

import numpy as np

from ioda.core.files import atomic_write

RESULTS_CSV = "results.csv"
SUMMARY_JSON = "summary.json"
ARRAYS_NPZ = "trajectories.npz"
ERROR_JSON = "error.json"
log = logging.getLogger("ioda.bench")


def split_row(row: dict[str, Any]) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    """Separate a trial's scalar columns from its arrays (trajectories, flags)."""
    scalars = {k: v for k, v in row.items() if not isinstance(v, np.ndarray)}
    arrays = {k: v for k, v in row.items() if isinstance(v, np.ndarray)}
    return scalars, arrays


def summarize(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """Mean of every numeric column over trials (booleans become rates), NaN-aware.

    A column with no finite value at all is ``None`` (``null`` in JSON).

    Text columns that hold one value across trials (the config choices) are kept as is.
    """
    summary: dict[str, Any] = {"trials": len(rows)}
    if not rows:
        return summary
    for key in rows[0]:
        if key == "episode":
            continue
        values = [r.get(key) for r in rows]
        if all(isinstance(v, bool | int | float | np.number) and not isinstance(v, str)
               for v in values if v is not None):
            numbers = np.array([np.nan if v is None else float(v) for v in values])
            finite = numbers[~np.isnan(numbers)]
            summary[key] = float(finite.mean()) if len(finite) else None  # JSON has no NaN
        elif len({str(v) for v in values}) == 1:
            summary[key] = values[0]
    if "error" in rows[0]:
        summary["errors"] = sum(1 for r in rows if r.get("error"))
    return summary


def write_results(out_dir: str | Path, rows: list[dict[str, Any]], config: dict) -> dict[str, Any]:
    """Write ``results.csv``, ``trajectories.npz`` and, last, ``summary.json`` into ``out_dir``.

    ``summary.json`` is written last, so its presence marks a run that finished; it
    records the size and SHA-256 of the other two files, so that
    [read_complete][ioda.core.results.read_complete] can tell them whole. An
    ``error.json`` left by an earlier failed attempt is removed.
    """
    out = Path(out_dir)
    scalars, arrays = zip(*(split_row(r) for r in rows), strict=True) if rows else ((), ())
    columns = list(dict.fromkeys(k for r in scalars for k in r))
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=columns, lineterminator="\n")
    writer.writeheader()
    writer.writerows(scalars)
    atomic_write(out / RESULTS_CSV, lambda f: f.write(buffer.getvalue().encode()))
    flat = {f"{key}_{i}": value for i, a in enumerate(arrays) for key, value in a.items()}
    atomic_write(out / ARRAYS_NPZ, lambda f: np.savez_compressed(f, **flat))
    summary = summarize(list(scalars))
    files = {name: _digest(out / name) for name in (RESULTS_CSV, ARRAYS_NPZ)}
    document = {"summary": summary, "config": config, "files": files}
    text = json.dumps(document, indent=2, default=float, allow_nan=False)
    atomic_write(out / SUMMARY_JSON, lambda f: f.write(text.encode()))
    (out / ERROR_JSON).unlink(missing_ok=True)  # an earlier failure of this job is resolved
    return summary


def _digest(path: Path) -> dict[str, Any]:
    data = path.read_bytes()
    return {"bytes": len(data), "sha256": hashlib.sha256(data).hexdigest()}


def job_problem(out_dir: str | Path) -> str | None:
    """Why the job in ``out_dir`` is not complete and whole, or None when it is.

    Complete means: ``summary.json`` parses, and ``results.csv`` and ``trajectories.npz``
    have the size and SHA-256 it recorded, with one row per trial it counted.
    """
    out = Path(out_dir)
    try:
        document = json.loads((out / SUMMARY_JSON).read_text())
        files, trials = document["files"], int(document["summary"]["trials"])
    except FileNotFoundError:
        return f"no {SUMMARY_JSON}"
    except (OSError, ValueError, KeyError, TypeError) as exc:
        return f"{SUMMARY_JSON} is unreadable ({type(exc).__name__}: {exc})"
    for name in (RESULTS_CSV, ARRAYS_NPZ):
        try:
            found = _digest(out / name)
        except OSError as exc:
            return f"{name} is missing or unreadable ({exc})"
        if found != files.get(name):
            return f"{name} is not the file {SUMMARY_JSON} recorded (truncated or changed)"
    with open(out / RESULTS_CSV, newline="") as f:
        rows = sum(1 for _ in csv.reader(f)) - 1
    if rows != trials:
        return f"{RESULTS_CSV} holds {rows} rows, {SUMMARY_JSON} counted {trials}"
    return None


def read_complete(out_dir: str | Path, config: dict) -> dict[str, Any] | None:
    """The summary of a complete, whole earlier run in ``out_dir`` with the same config.

    None when there is none; a folder with results that are not whole (see
    [job_problem][ioda.core.results.job_problem]) or that ran too few episodes is
    logged as a warning and run again.
    """
    out = Path(out_dir)
    if not (out / SUMMARY_JSON).exists():
        return None
    problem = job_problem(out)
    if problem is None:
        document = json.loads((out / SUMMARY_JSON).read_text())
        if document.get("config") != config:
            return None
        if document["summary"]["trials"] == config.get("episodes", document["summary"]["trials"]):
            return document["summary"]
        problem = f"it ran {document['summary']['trials']} episodes, not {config['episodes']}"
    log.warning("resume: %s holds results that are not complete (%s); running it again", out, problem)
    return None


def write_error(out_dir: str | Path, columns: dict[str, Any], error: BaseException,
                trace: str) -> None:
    """Record a failed job (its config columns, the error and traceback) in ``error.json``."""
    record = {"columns": columns, "error": f"{type(error).__name__}: {error}", "traceback": trace}
    text = json.dumps(record, indent=2, default=str)
    atomic_write(Path(out_dir) / ERROR_JSON, lambda f: f.write(text.encode()))
