"""``python -m ioda.report.leaderboard``: a leaderboard page and its JSON from collected results."""

from __future__ import annotations

import argparse
import os
from pathlib import Path

import pandas as pd

from ioda.core.errors import IODAError
from ioda.core.files import atomic_write
from ioda.core.plugins import registry
from ioda.report.leaderboard.document import read_document, write_document
from ioda.report.leaderboard.entries import runs_of
from ioda.report.leaderboard.page import leaderboard, page


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="python -m ioda.report.leaderboard",
        description="Rank the detectors of collected ioda-report results (results.csv, or the "
                    "runs CSV this command writes) and write OUT/NAME.json and OUT/NAME.md, "
                    "the page rendered from the JSON, with its pictures in OUT/img. Given a "
                    "leaderboard JSON, render its page again.")
    parser.add_argument("source", type=Path, nargs="+",
                        help="results.csv files (several: one leaderboard of them all), or one "
                             "leaderboard .json")
    parser.add_argument("--out", type=Path, required=True, help="the folder to write into")
    parser.add_argument("--name", default="leaderboard",
                        help="file name of the page and its JSON, without suffix")
    parser.add_argument("--img", type=Path, default=None,
                        help="folder for the pictures (default: OUT/img)")
    parser.add_argument("--task", default=None,
                        help="the task to rank (default: the one task in the results)")
    parser.add_argument("--intro", type=Path, nargs="*", default=[],
                        help="Markdown files put above the tables (how the results were made)")
    parser.add_argument("--title", default="Leaderboard", help="the page's title")
    parser.add_argument("--columns", nargs="*", default=[],
                        help="result columns to tabulate per setting beside the score and "
                             "the share flagged (e.g. phase_deviation_m)")
    parser.add_argument("--runs", type=Path, default=None,
                        help="also write one row per run (job) here: a small CSV from which "
                             "the leaderboard can be rebuilt")
    parser.add_argument("--detectors", nargs="*", default=None,
                        help="rank only these detectors (default: every detector in the results)")
    parser.add_argument("--reps", type=int, default=2000, help="bootstrap samples")
    return parser


def _only(frame: pd.DataFrame, detectors: list[str] | None) -> pd.DataFrame:
    if detectors is None:
        return frame
    found = set(frame["detector"].dropna().astype(str)) if "detector" in frame else set()
    missing = sorted(set(detectors) - found)
    if missing:
        raise IODAError(f"--detectors names {missing}, which the results do not hold; they "
                        f"hold {sorted(found)}")
    return frame[frame["detector"].astype(str).isin(detectors)]


def _frame(paths: list[Path]) -> pd.DataFrame:
    frames = [pd.read_csv(path) for path in paths]
    if len(frames) > 1:  # job numbers restart in each sweep
        frames = [f.assign(job=f"{i}:" + f["job"].astype(str)) for i, f in enumerate(frames)]
    return pd.concat(frames, ignore_index=True)


def _task(frame: pd.DataFrame, task: str | None) -> str:
    found = sorted(frame["task"].dropna().unique()) if "task" in frame else []
    if task is None:
        if len(found) != 1:
            raise IODAError(f"the results hold tasks {found}; name one with --task")
        task = str(found[0])
    if task not in registry("task"):
        raise IODAError(f"task {task!r} is not registered; registered: "
                        f"{', '.join(sorted(registry('task')))}")
    return task


def main(argv: list[str] | None = None) -> int:
    """Entry point; returns the process exit code."""
    args = _parser().parse_args(argv)
    out, img = args.out, args.img if args.img is not None else args.out / "img"
    intro = "\n\n".join(path.read_text().strip() for path in args.intro)
    if len(args.source) == 1 and args.source[0].suffix == ".json":
        document = read_document(args.source[0])
    else:
        frame = _only(_frame(args.source), args.detectors)
        task = _task(frame, args.task)
        main_metric = registry("task")[task].main_metric
        if args.runs is not None:
            runs = runs_of(frame, main_metric)
            atomic_write(args.runs, lambda f: f.write(runs.to_csv(index=False).encode()))
        prefix = Path(os.path.relpath(img, out)).as_posix() + "/"
        document = leaderboard(frame, task, main_metric, img, image_prefix=prefix,
                               columns=tuple(args.columns), reps=args.reps)
        if document is None:
            raise IODAError(f"the results hold fewer than two detectors of task {task!r} under "
                            "condition=ioda: nothing to rank")
        write_document(document, out / f"{args.name}.json")
    text = page(document, args.title, intro)
    atomic_write(out / f"{args.name}.md", lambda f: f.write(text.encode()))
    print(f"leaderboard of {len(document['entries'])} detectors -> {out / args.name}.md, .json")
    return 0
