"""Tables a person reads, CSV beside them, the preamble, and the docs' Performance page."""

from __future__ import annotations

import csv
import io
import math
import os
import platform
import sys
import tempfile
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import faiss
import numpy as np
import torch

# The docs' Performance page holds the targets table between these lines.
DOCS_BEGIN = "<!-- latency-targets:begin -->"
DOCS_END = "<!-- latency-targets:end -->"


def fmt(x: float, digits: int = 1) -> str:
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "-"
    if isinstance(x, float) and abs(x) >= 1e4:
        return f"{x:.3g}"
    return f"{x:.{digits}f}"


def human(n: int) -> str:
    for unit, div in (("M", 1_000_000), ("k", 1_000)):
        if n >= div and n % div == 0:
            return f"{n // div}{unit}"
    return str(n)



def grid_markdown(rows: list[dict[str, Any]]) -> str:
    names = ["\\|D\\|", "d", "detector", "search", "id p50", "id p99", "ood p50", "ood p99",
             "proj p50", "proj(id) p50", "batch id /s", "batch ood /s", "recall@1", "ood gap",
             "speedup", "notes"]
    lines = ["| " + " | ".join(names) + " |", "|" + "---|" * len(names)]
    for r in rows:
        lines.append("| " + " | ".join([
            human(r["n"]), str(r["d"]), r["detector"], r["search"],
            fmt(r["id_p50_us"]), fmt(r["id_p99_us"]), fmt(r["ood_p50_us"]),
            fmt(r["ood_p99_us"]), fmt(r["proj_p50_us"]), fmt(r["proj_id_p50_us"]),
            fmt(r["batch_id_per_s"], 0),
            fmt(r["batch_ood_per_s"], 0), fmt(r["recall_at_1"], 3), fmt(r["ood_gap"], 1),
            fmt(r["speedup_ood_p50"], 0) + "x", r["notes"] or "",
        ]) + " |")
    return "\n".join(lines) + "\n"



def write_atomic(path: Path, text: str) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w", newline="") as f:
            f.write(text)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes 0600; give the usual permissions
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise




def to_csv(rows: list[dict[str, Any]], columns: Sequence[str] | None = None) -> str:
    """Rows as CSV, floats to 6 significant digits; columns in the order given (or the first row's)."""
    buf = io.StringIO()
    names = list(columns) if columns is not None else (list(rows[0]) if rows else [])
    w = csv.DictWriter(buf, fieldnames=names, lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({k: (f"{v:.6g}" if isinstance(v, float) else v) for k, v in r.items()})
    return buf.getvalue()


def machine(args) -> str:
    """One line: when, where, which versions, how pinned, and the load average now."""
    try:
        affinity = sorted(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        affinity = []
    import numba

    return (f"{time.strftime('%Y-%m-%d %H:%M:%S')}; {platform.processor() or platform.machine()}, "
            f"{os.cpu_count()} CPUs, pinned to {affinity}; Python {platform.python_version()}, "
            f"numpy {np.__version__}, numba {numba.__version__}, torch {torch.__version__}, "
            f"faiss {faiss.__version__}; metric {args.metric}; seed {args.seed}; load average "
            f"(1/5/15 min) {load()}")


def command() -> str:
    return " ".join(["python", *sys.argv])


def preamble(args, wall_s: float) -> str:
    """The head of the grid's latency.md: command, machine, and what the columns mean."""
    return "\n".join([
        "# IODA step latency",
        "",
        f"Command: `{command()}`  ",
        f"Wall time: {wall_s:.0f} s; {machine(args)}.",
        "",
        "Times in microseconds, one thread, p50/p99 over single calls of `IODA.imagine` on "
        "a `(d,)` state: `id` = an in-distribution state (detect only), `ood` = a state just "
        "past the row's detector's boundary (detect + project, the whole step), `proj` = "
        "the search alone on those states (`proj(id)`: on the in-distribution ones). "
        "`batch` = states/s of `imagine` on 1024 states. "
        "`ood gap` = median distance of the OOD states to D over D's median nearest-"
        "neighbour spacing. `speedup` = reference ood p50 / row ood p50 (the reference: "
        "torch Deep SVDD forward on a (1, d) tensor + `np.abs(D - s).sum(1).argmin()`, "
        "timed in the same run). Detectors other than knn are fitted once per (|D|, d), on "
        f"at most {human(args.fit_max)} states ({human(args.pyod_fit_max)} for pyod: some PyOD "
        "models, ECOD for one, rescan their training set on every call).",
        "",
        "",
    ])


def load() -> str:
    try:
        return "/".join(f"{x:.1f}" for x in os.getloadavg())
    except OSError:  # not available here
        return "unknown"



def write_docs(path: Path, table: str) -> None:
    """Put ``table`` between the markers of the docs page ``path`` (appended if it has none)."""
    text = path.read_text() if path.exists() else "# Performance\n"
    block = f"{DOCS_BEGIN}\n{table.rstrip()}\n{DOCS_END}"
    if DOCS_BEGIN in text and DOCS_END in text:
        head, rest = text.split(DOCS_BEGIN, 1)
        text = head + block + rest.split(DOCS_END, 1)[1]
    else:
        text = text.rstrip() + "\n\n" + block + "\n"
    write_atomic(path, text)



