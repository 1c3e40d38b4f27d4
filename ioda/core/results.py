"""Per-trial results and their summary, written whole or not at all, and read back.

A job folder holds ``results.csv`` (one row per trial), ``trajectories.npz`` (each trial's
arrays, named ``<key>_<trial>``) and, last, ``summary.json``; a failed job holds
``error.json`` instead. [read_job][ioda.core.results.read_job] is the one reader of a
job folder; [collect][ioda.core.results.collect] gathers a sweep's jobs into one table.
"""

from __future__ import annotations

import csv
import hashlib
import io
import json
import logging
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ioda.core.errors import IODAError
from ioda.core.files import atomic_path, atomic_write, check_npz, read_json, read_npz

if TYPE_CHECKING:  # pandas is imported when a job is read, not with the core
    import pandas as pd

RESULTS_CSV = "results.csv"
SUMMARY_JSON = "summary.json"
ARRAYS_NPZ = "trajectories.npz"
ERROR_JSON = "error.json"
STUDY_JSON = "study.json"  # marks a study folder (ioda-play +study=...): protocol and state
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
            summary[key] = _mean(finite) if len(finite) else None  # JSON has no NaN
        elif len({str(v) for v in values}) == 1:
            summary[key] = values[0]
    if "error" in rows[0]:
        summary["errors"] = sum(1 for r in rows if r.get("error"))
    return summary


def _mean(values: np.ndarray) -> float:
    """The mean; where the plain sum overflows finite values (two of 9e307), computed on
    the values scaled by a power of two, which changes no digit of the result."""
    mean = float(values.mean())
    if not np.isfinite(mean) and np.isfinite(values).all():
        exponent = int(np.frexp(np.abs(values).max())[1])
        mean = float(np.ldexp(np.ldexp(values, -exponent).mean(), exponent))
    return mean


def _table(scalars, columns: list[str]) -> bytes:
    """``results.csv``'s bytes; a row with a carriage return in a text value is quoted whole
    (the csv module quotes only the line terminator's characters, here ``\n``)."""
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=columns, lineterminator="\n")
    quoted = csv.DictWriter(buffer, fieldnames=columns, lineterminator="\n", quoting=csv.QUOTE_ALL)
    writer.writeheader()
    for row in scalars:
        carriage = any(isinstance(v, str) and "\r" in v for v in row.values())
        (quoted if carriage else writer).writerow(row)
    return buffer.getvalue().encode()


def write_results(out_dir: str | Path, rows: list[dict[str, Any]], config: dict) -> dict[str, Any]:
    """Write ``results.csv``, ``trajectories.npz`` and, last, ``summary.json`` into ``out_dir``.

    The job is replaced as a set: all three files are written in full beside the old
    ones first (a full disk fails here, and the old job stays whole), then moved into
    place, ``summary.json`` last, so its presence marks a run that finished. It records
    the size and SHA-256 of the bytes this call wrote, so that
    [read_complete][ioda.core.results.read_complete] can tell the files whole (another
    writer's files are not taken for them). An ``error.json`` left by an earlier failed
    attempt is removed.
    """
    out = Path(out_dir)
    scalars, arrays = zip(*(split_row(r) for r in rows), strict=True) if rows else ((), ())
    columns = list(dict.fromkeys(k for r in scalars for k in r))
    table = _table(scalars, columns)
    flat = {f"{key}_{i}": value for i, a in enumerate(arrays) for key, value in a.items()}
    packed = io.BytesIO()
    np.savez_compressed(packed, **flat)
    summary = summarize(list(scalars))
    files = {RESULTS_CSV: _digest(table), ARRAYS_NPZ: _digest(packed.getvalue())}
    document = {"summary": summary, "config": config, "files": files}
    text = json.dumps(document, indent=2, default=float, allow_nan=False).encode()
    # Entered summary first, so that leaving the block moves it into place last.
    with atomic_path(out / SUMMARY_JSON) as summary_tmp, atomic_path(out / ARRAYS_NPZ) as npz_tmp, \
            atomic_path(out / RESULTS_CSV) as csv_tmp:
        for tmp, data in ((csv_tmp, table), (npz_tmp, packed.getvalue()), (summary_tmp, text)):
            with open(tmp, "wb") as f:
                f.write(data)
    (out / ERROR_JSON).unlink(missing_ok=True)  # an earlier failure of this job is resolved
    return summary


def _digest(data: bytes) -> dict[str, Any]:
    return {"bytes": len(data), "sha256": hashlib.sha256(data).hexdigest()}


def _file_digest(path: Path) -> dict[str, Any]:
    digest, size = hashlib.sha256(), 0
    with open(path, "rb") as f:
        while chunk := f.read(2**20):
            digest.update(chunk)
            size += len(chunk)
    return {"bytes": size, "sha256": digest.hexdigest()}


def read_summary(out_dir: str | Path) -> dict[str, Any]:
    """``summary.json`` of a job folder, bounded and checked for the keys a reader uses.

    Raises:
        FileNotFoundError: there is none.
        ValueError: it is too large, too deep, holds a number out of range, or lacks
            ``summary.trials`` (a non-negative integer) or ``files``.
    """
    document = read_json(Path(out_dir) / SUMMARY_JSON)
    summary = document.get("summary") if isinstance(document, dict) else None
    trials = summary.get("trials") if isinstance(summary, dict) else None
    if not isinstance(trials, int) or isinstance(trials, bool) or trials < 0:
        raise ValueError(f"summary.trials must be a non-negative integer, got {str(trials)[:40]}")
    if not isinstance(document.get("files"), dict):
        raise ValueError("it lacks the files it recorded")
    return document


def job_problem(out_dir: str | Path) -> str | None:
    """Why the job in ``out_dir`` is not complete and whole, or None when it is.

    Complete means: ``summary.json`` parses (bounded: at most 64 MiB, finite numbers, a
    non-negative integer ``trials``), ``results.csv`` and ``trajectories.npz`` have the
    size and SHA-256 it recorded, the CSV holds one row per trial it counted, and the
    arrays' headers declare no more than their members hold (a received folder may carry
    digests that match a crafted file).
    """
    out = Path(out_dir)
    try:
        document = read_summary(out)
    except FileNotFoundError:
        return f"no {SUMMARY_JSON}"
    except (OSError, ValueError) as exc:
        return f"{SUMMARY_JSON} is unreadable ({type(exc).__name__}: {exc})"
    files, trials = document["files"], document["summary"]["trials"]
    for name in (RESULTS_CSV, ARRAYS_NPZ):
        try:
            found = _file_digest(out / name)
        except OSError as exc:
            return f"{name} is missing or unreadable ({exc})"
        if found != files.get(name):
            return f"{name} is not the file {SUMMARY_JSON} recorded (truncated or changed)"
    try:
        with open(out / RESULTS_CSV, newline="") as f:
            rows = sum(1 for _ in csv.reader(f)) - 1
    except (csv.Error, UnicodeDecodeError) as exc:
        return f"{RESULTS_CSV} is not a CSV ioda writes ({exc})"
    if rows != trials:
        return f"{RESULTS_CSV} holds {rows} rows, {SUMMARY_JSON} counted {trials}"
    try:
        check_npz(out / ARRAYS_NPZ)
    except (OSError, ValueError, EOFError, zipfile.BadZipFile) as exc:
        return f"{ARRAYS_NPZ} is not an archive ioda writes ({exc})"
    return None


class ConfigMismatch(IODAError):
    """A folder holds a complete job of another config, which resuming would replace."""


def read_complete(out_dir: str | Path, config: dict) -> dict[str, Any] | None:
    """The summary of a complete, whole earlier run in ``out_dir`` with the same config.

    None when there is none; a folder with results that are not whole (see
    [job_problem][ioda.core.results.job_problem]) or that ran too few episodes is
    logged as a warning and run again.

    Raises:
        ConfigMismatch: the folder holds a complete job of another config; its results
            are kept, and the message names the keys where the two configs differ.
    """
    out = Path(out_dir)
    if not (out / SUMMARY_JSON).exists():
        return None
    problem = job_problem(out)
    if problem is None:
        document = read_summary(out)
        if document.get("config") != config:
            raise ConfigMismatch(
                f"resume: {str(out)!r} holds a complete job of another config, which would be "
                f"replaced; it differs at {config_difference(document.get('config'), config)}. "
                "Resume into the sweep folder of that config, or give another folder")
        if document["summary"]["trials"] == config.get("episodes", document["summary"]["trials"]):
            return document["summary"]
        problem = f"it ran {document['summary']['trials']} episodes, not {config['episodes']}"
    log.warning("resume: %s holds results that are not complete (%s); running it again", out, problem)
    return None


def config_difference(kept: Any, new: Any, limit: int = 6) -> str:
    """``key: kept -> new`` for the first ``limit`` keys where two configs differ."""
    def flat(node: Any, prefix: str = "") -> dict[str, Any]:
        if not isinstance(node, dict):
            return {prefix or "(config)": node}
        out: dict[str, Any] = {}
        for key, value in node.items():
            out.update(flat(value, f"{prefix}{key}.") if isinstance(value, dict)
                       else {f"{prefix}{key}": value})
        return out

    a, b = flat(kept), flat(new)
    keys = [k for k in dict.fromkeys([*a, *b]) if a.get(k, "<absent>") != b.get(k, "<absent>")]
    shown = [f"{k.rstrip('.')}: {a.get(k, '<absent>')!r} (kept) -> {b.get(k, '<absent>')!r} (this run)"
             for k in keys[:limit]]
    return "; ".join(shown) + (f"; and {len(keys) - limit} more" if len(keys) > limit else "")


def write_error(out_dir: str | Path, columns: dict[str, Any], error: BaseException,
                trace: str) -> None:
    """Record a failed job (its config columns, the error and traceback) in ``error.json``."""
    record = {"columns": columns, "error": f"{type(error).__name__}: {error}", "traceback": trace}
    text = json.dumps(record, indent=2, default=str)
    atomic_write(Path(out_dir) / ERROR_JSON, lambda f: f.write(text.encode()))


class IncompleteJob(IODAError):
    """A job folder whose files are not whole, or that holds no job; ``reason`` says why."""

    def __init__(self, folder: Path, reason: str):
        super().__init__(f"{str(folder)!r}: {reason}")
        self.reason = reason


@dataclass(frozen=True)
class Job:
    """One job folder, read back whole.

    Attributes:
        folder: the job's folder.
        rows: one row per trial (``results.csv``); a failed job: one row of the config
            columns it had and its ``error``.
        summary: ``summary.json``'s summary (None for a failed job).
        config: the config the job ran with (None for a failed job).
        error: the failed job's error (``"Type: message"``), None for a finished job.
    """

    folder: Path
    rows: pd.DataFrame
    summary: dict[str, Any] | None
    config: dict[str, Any] | None
    error: str | None = None

    def arrays(self) -> dict[str, np.ndarray]:
        """Every array of ``trajectories.npz`` by its stored name (``<key>_<trial>``);
        none for a failed job. Read without unpickling."""
        if self.error is not None:
            return {}
        return read_npz(self.folder / ARRAYS_NPZ, "trajectories")

    def trial_arrays(self) -> list[dict[str, np.ndarray]]:
        """Each trial's arrays by key (``trajectory``, ``flags``, ...), trial by trial."""
        trials: list[dict[str, np.ndarray]] = [{} for _ in range(len(self.rows))]
        for name, value in self.arrays().items():
            key, _, index = name.rpartition("_")
            if key and index.isdigit() and int(index) < len(trials):
                trials[int(index)][key] = value
        return trials


def read_job(folder: str | Path) -> Job:
    """The job in ``folder``: a finished one (its files whole) or a failed one.

    Raises:
        IncompleteJob: the folder holds neither ``summary.json`` nor ``error.json``, or a
            finished job's files are not whole ([job_problem][ioda.core.results.job_problem]).
        OSError, ValueError: a file cannot be read or parsed.
    """
    import pandas as pd

    folder = Path(folder)
    if (folder / SUMMARY_JSON).exists():
        problem = job_problem(folder)
        if problem is not None:
            raise IncompleteJob(folder, problem)
        document = read_summary(folder)
        rows = pd.read_csv(folder / RESULTS_CSV) if document["summary"]["trials"] else pd.DataFrame()
        return Job(folder, rows, document["summary"], document.get("config"))
    if (folder / ERROR_JSON).exists():
        record = read_json(folder / ERROR_JSON)
        if not isinstance(record, dict) or not isinstance(record.get("columns"), dict):
            raise ValueError(f"{ERROR_JSON} is not a record ioda writes")
        rows = pd.DataFrame([{**record["columns"], "error": str(record.get("error"))}])
        return Job(folder, rows, None, None, str(record.get("error")))
    raise IncompleteJob(folder, f"holds no job: neither {SUMMARY_JSON} nor {ERROR_JSON}")


def job_dirs(root: str | Path) -> list[Path]:
    """Every directory under ``root`` (itself included) that holds a finished or failed job."""
    root = Path(root)
    found = {p.parent for name in (SUMMARY_JSON, ERROR_JSON) for p in root.rglob(name)}
    return sorted(found)


def read_jobs(root: str | Path, skipped: list[str] | None = None) -> list[Job]:
    """Every readable job under ``root``, in folder order.

    A job whose files are unreadable or not whole is left out and listed in ``skipped``
    (its folder relative to ``root``, and the reason), so one broken job does not hide
    the others.
    """
    import pandas as pd

    root = Path(root)
    jobs = []
    for folder in job_dirs(root):
        try:
            jobs.append(read_job(folder))
        except (OSError, ValueError, KeyError, TypeError, pd.errors.ParserError) as exc:
            if skipped is not None:
                skipped.append(f"{job_name(folder, root)}: {getattr(exc, 'reason', exc)}")
    return jobs


def job_name(folder: Path, root: Path) -> str:
    """A job's name in a collected table: its folder relative to ``root`` (``.`` for root)."""
    return str(folder.relative_to(root)) if folder != root else "."


def collect(root: str | Path, skipped: list[str] | None = None) -> pd.DataFrame:
    """One row per trial of every complete job under ``root``, plus one row per failed job.

    The first column, ``job``, names each row's job folder relative to ``root``. A
    failed job's row carries the config choices it had and its ``error``; unreadable jobs
    are left out and listed in ``skipped`` ([read_jobs][ioda.core.results.read_jobs]).

    Raises:
        FileNotFoundError: no job under ``root`` could be read.
    """
    import pandas as pd

    root = Path(root)
    frames = []
    for job in read_jobs(root, skipped):
        frame = job.rows.copy()
        frame.insert(0, "job", job_name(job.folder, root))
        frames.append(frame)
    if not frames:
        raise FileNotFoundError(f"no readable job results (summary.json or error.json) under "
                                f"{str(root)!r}")
    return pd.concat(frames, ignore_index=True)
