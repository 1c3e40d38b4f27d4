"""Per-trial results and their summary, written whole or not at all."""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path
from typing import Any

import numpy as np

from ioda.core.files import atomic_write

RESULTS_CSV = "results.csv"
SUMMARY_JSON = "summary.json"
ARRAYS_NPZ = "trajectories.npz"
ERROR_JSON = "error.json"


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

    ``summary.json`` is written last, so its presence marks a complete run; an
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
    document = {"summary": summary, "config": config}
    text = json.dumps(document, indent=2, default=float, allow_nan=False)
    atomic_write(out / SUMMARY_JSON, lambda f: f.write(text.encode()))
    (out / ERROR_JSON).unlink(missing_ok=True)  # an earlier failure of this job is resolved
    return summary


def read_complete(out_dir: str | Path, config: dict) -> dict[str, Any] | None:
    """The summary of a complete earlier run in ``out_dir`` with the same config, else None."""
    path = Path(out_dir) / SUMMARY_JSON
    if not (path.exists() and (Path(out_dir) / RESULTS_CSV).exists()):
        return None
    document = json.loads(path.read_text())
    return document["summary"] if document.get("config") == config else None


def write_error(out_dir: str | Path, columns: dict[str, Any], error: BaseException,
                trace: str) -> None:
    """Record a failed job (its config columns, the error and traceback) in ``error.json``."""
    record = {"columns": columns, "error": f"{type(error).__name__}: {error}", "traceback": trace}
    text = json.dumps(record, indent=2, default=str)
    atomic_write(Path(out_dir) / ERROR_JSON, lambda f: f.write(text.encode()))
