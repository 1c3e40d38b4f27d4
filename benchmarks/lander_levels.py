"""lander per level: the unaltered policy (rl), STOP and IODA, with CIs across policy seeds.

Reads collected ``results.csv`` files (``ioda-report`` writes them) and, per level, gives
success, the continuous score and the crash rate of every arm (``rl``, ``stop``,
``ioda/<detector>``): the mean of the per-seed means, with a Student-t 95% CI across
policy seeds, and the run-level detection numbers averaged over seeds. The verdict
table compares rl with IODA (Deep SVDD) per level on the score and on success:
``better`` where rl's CI lies wholly below IODA's, ``costs`` where IODA's lies wholly
below rl's. When an arm appears in several files, the first file's rows are used.

    python benchmarks/lander_levels.py outputs/paper_lander/report/results.csv \\
        outputs/leaderboard_lander/report/results.csv --out benchmarks/results
"""

from __future__ import annotations

import argparse
from pathlib import Path

import levels_table
import pandas as pd

from ioda.core.files import atomic_write
from ioda.stats import mean_ci

COLUMNS = ("success", "score", "crashed")
DETECTION = ("auroc_outside", "auroc_behaviour", "auroc_failure", "flagged_fraction",
             "expectation_deviation", "fuel", "steps")  # means over seeds, no CI
LEVELS = ("pad", "near", "far", "sparse")


def arms(paths: list[Path]) -> pd.DataFrame:
    """Episode rows of lander from ``paths``, with an ``arm`` column; the first file wins."""
    return levels_table.arms(paths, "lander")


def table(frame: pd.DataFrame) -> pd.DataFrame:
    """One row per level and arm: the per-seed means' mean and CI half width."""
    result = levels_table.per_seed_table(frame, ["level"], COLUMNS, DETECTION)
    order = {name: i for i, name in enumerate(LEVELS)}
    return result.sort_values(["level", "arm"], key=lambda s: s.map(order) if s.name == "level"
                              else s).reset_index(drop=True)


def verdicts(result: pd.DataFrame, frame: pd.DataFrame, arm: str = "ioda/deep_svdd") -> pd.DataFrame:
    """Per level, rl against ``arm``: score and success CIs, better / costs / overlap.

    Beside the two arms' own CIs, the paired difference (``arm`` minus rl, per policy seed:
    both ran the same trials on the same policy) with its Student-t CI across seeds, for
    the score, success and the crash rate: ``better`` / ``costs`` where that CI excludes 0.
    """
    rows = []
    for level, group in result.groupby("level", sort=False):
        by = group.set_index("arm")
        if not {"rl", arm} <= set(by.index):
            continue
        row = {"level": level}
        seeds = frame[frame["level"] == level].groupby(["arm", "policy_seed"])[list(COLUMNS)].mean()
        for column in COLUMNS:
            diff = (seeds.loc[arm][column] - seeds.loc["rl"][column]).dropna()
            mean, half = mean_ci(diff.astype(float))
            sign = -1.0 if column == "crashed" else 1.0  # fewer crashes is better
            row[f"{column}_paired"], row[f"{column}_paired_ci"] = mean, half
            row[f"{column}_paired_verdict"] = ("better" if sign * mean - half > 0 else "costs"
                                               if sign * mean + half < 0 else "n.s.")
        for column in ("score", "success"):
            rl, io = by.loc["rl"], by.loc[arm]
            rl_lo, rl_hi = rl[column] - rl[f"{column}_ci"], rl[column] + rl[f"{column}_ci"]
            io_lo, io_hi = io[column] - io[f"{column}_ci"], io[column] + io[f"{column}_ci"]
            row[f"{column}_rl"], row[f"{column}_ioda"] = rl[column], io[column]
            row[f"{column}_verdict"] = ("better" if rl_hi < io_lo else "costs" if io_hi < rl_lo
                                        else "overlap")
        rows.append(row)
    return pd.DataFrame(rows)


def markdown(result: pd.DataFrame, verdict: pd.DataFrame) -> str:
    """The two tables as Markdown."""
    detection = [c for c in DETECTION if c in result]
    lines = ["| level | arm | seeds | episodes | success | score | crashed | "
             + " | ".join(detection) + " |", "| --- " * (7 + len(detection)) + "|"]
    for r in result.to_dict("records"):
        cells = [f"{r[c]:.3g}" for c in detection]
        lines.append(f"| {r['level']} | {r['arm']} | {r['seeds']} | {r['episodes']} | "
                     f"{r['success']:.2f} ± {r['success_ci']:.2f} | "
                     f"{r['score']:.3f} ± {r['score_ci']:.3f} | "
                     f"{r['crashed']:.2f} ± {r['crashed_ci']:.2f} | " + " | ".join(cells) + " |")
    if len(verdict):
        lines += ["", "rl against IODA (deep_svdd): means across policy seeds; better / costs: "
                  "the 95% CIs do not overlap.", "",
                  "| level | score rl | score IODA | score | success rl | success IODA | success |",
                  "| --- | --- | --- | --- | --- | --- | --- |"]
        for r in verdict.to_dict("records"):
            lines.append(f"| {r['level']} | {r['score_rl']:.3f} | {r['score_ioda']:.3f} | "
                         f"{r['score_verdict']} | {r['success_rl']:.2f} | {r['success_ioda']:.2f} | "
                         f"{r['success_verdict']} |")
        lines += ["", "Paired: IODA (deep_svdd) minus rl on the same policy and trials, mean and "
                  "95% CI across policy seeds; better / costs: the CI excludes 0 (for crashes, "
                  "fewer is better).", "",
                  "| level | " + " | ".join(COLUMNS) + " |", "| --- | --- | --- | --- |"]
        for r in verdict.to_dict("records"):
            cells = [f"{r[f'{c}_paired']:+.3f} ± {r[f'{c}_paired_ci']:.3f} "
                     f"({r[f'{c}_paired_verdict']})" for c in COLUMNS]
            lines.append(f"| {r['level']} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    """Command-line entry point; returns the exit code."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("csv", type=Path, nargs="+", help="collected results.csv files")
    parser.add_argument("--out", type=Path, default=Path("benchmarks/results"))
    parser.add_argument("--name", default="lander_levels",
                        help="file name stem: <name>.csv, <name>.md, <name>_verdict.csv")
    args = parser.parse_args(argv)
    frame = arms(args.csv)
    result = table(frame)
    verdict = verdicts(result, frame)
    args.out.mkdir(parents=True, exist_ok=True)
    atomic_write(args.out / f"{args.name}.csv", lambda f: result.to_csv(f, index=False))
    if len(verdict):
        atomic_write(args.out / f"{args.name}_verdict.csv", lambda f: verdict.to_csv(f, index=False))
    text = markdown(result, verdict)
    atomic_write(args.out / f"{args.name}.md", lambda f: f.write(text.encode()))
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
