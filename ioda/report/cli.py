"""``ioda-report DIR``: collect a run or sweep directory, or re-report a collected CSV."""

from __future__ import annotations

import argparse
import io
import sys
from pathlib import Path

import pandas as pd

from ioda.core.errors import IODAError
from ioda.core.files import atomic_write
from ioda.core.plugins import registry
from ioda.core.results import ERROR_JSON, STUDY_JSON, SUMMARY_JSON, collect
from ioda.report.report import write_report
from ioda.report.study import is_study, write_study_report

COLLECTED_CSV = "results.csv"
REQUIRED_COLUMNS = ("job", "task", "condition")
"""The columns a collected CSV must hold to be re-reported."""


def check_out(out: Path, source: Path, default: bool) -> None:
    """Refuse a report folder that would write outside ``source`` or over a job's own files.

    The default folder (``SOURCE/report``) of a received sweep folder may be a symlink
    leading elsewhere; a folder that holds a job (``--out JOB``) would have its
    ``results.csv`` replaced by the collected table.

    Raises:
        IODAError: naming the folder and why.
    """
    if default and out.is_symlink():
        raise IODAError(f"the report folder {str(out)!r} is a symlink to {str(out.resolve())!r}, "
                        f"outside {str(source)!r}; refused (remove it, or give --out)")
    for name in (SUMMARY_JSON, ERROR_JSON, STUDY_JSON):
        if (out / name).exists():
            raise IODAError(f"--out {str(out)!r} holds a job or study ({name}); the report's "
                            f"{COLLECTED_CSV} would replace its own. Give another folder "
                            "(the default is SOURCE/report)")


def read_collected(path: Path) -> pd.DataFrame:
    """A CSV written by an earlier ``ioda-report``; an error naming what a foreign one lacks."""
    try:
        frame = pd.read_csv(path)
    except (ValueError, UnicodeDecodeError, pd.errors.ParserError, pd.errors.EmptyDataError) as exc:
        raise IODAError(f"{str(path)!r} is not a readable CSV: {exc}") from exc
    missing = [c for c in REQUIRED_COLUMNS if c not in frame]
    if missing:
        raise IODAError(f"{str(path)!r} is not a table collected by ioda-report: it lacks the "
                        f"column(s) {', '.join(map(repr, missing))} (it has {list(frame.columns)[:8]}); "
                        "give the run or sweep directory instead")
    return frame


def task_figures(frame: pd.DataFrame, root: Path, out: Path) -> dict[str, list[Path]]:
    """Each registered task's pictures, drawn from the job folders (they need trajectories)."""
    tasks = registry("task")
    return {name: list(tasks[name]().report_figures(frame, root, out))
            for name in sorted(set(frame.get("task", []))) if name in tasks}


def main(argv: list[str] | None = None) -> int:
    """Entry point; returns the process exit code."""
    parser = argparse.ArgumentParser(
        prog="ioda-report",
        description="Collect every job's results under a run or sweep directory into one tidy "
                    "CSV and write a Markdown report with statistics and plots. Given a CSV "
                    "written by an earlier ioda-report, rebuild the report from it alone.")
    parser.add_argument("source", type=Path,
                        help="a run or sweep directory, a study folder, or a collected CSV")
    parser.add_argument("--out", type=Path, default=None,
                        help="where to write the report (default: SOURCE/report, or beside the CSV)")
    args = parser.parse_args(argv)
    try:
        return _report(args)
    except IODAError as exc:
        print(f"ioda-report: {exc}", file=sys.stderr)
        return 2


def _report(args: argparse.Namespace) -> int:
    if args.source.is_dir():
        check_out(args.out or args.source / "report", args.source, args.out is None)
    if args.source.is_dir() and is_study(args.source):  # ioda-play +study=...: Figs. 3, 4, 6
        print(f"study report in {write_study_report(args.source, args.out)}")
        return 0
    if args.source.is_file():
        frame = read_collected(args.source)
        out = args.out or args.source.parent
    elif args.source.is_dir():
        skipped: list[str] = []
        try:
            frame = collect(args.source, skipped)
        except FileNotFoundError as exc:
            print(f"ioda-report: {exc}", file=sys.stderr)
            return 2
        for line in skipped:
            print(f"ioda-report: skipped {line}", file=sys.stderr)
        out = args.out or args.source / "report"
        buffer = io.StringIO()
        frame.to_csv(buffer, index=False)
        atomic_write(out / COLLECTED_CSV, lambda f: f.write(buffer.getvalue().encode()))
    else:
        print(f"ioda-report: {str(args.source)!r} is neither a directory nor a CSV file",
              file=sys.stderr)
        return 2
    figures = task_figures(frame, args.source, out) if args.source.is_dir() else {}
    report = write_report(frame, out, figures, skipped if args.source.is_dir() else None)
    print(f"{len(frame)} rows; report in {report}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
