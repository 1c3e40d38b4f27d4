"""nav2d per level: the unaltered policy (rl) against IODA, with CIs across policy seeds.

Reads collected ``results.csv`` files (``ioda-report`` writes them) and, per variant and
level, gives success and the continuous score of ``rl``, ``stop`` and IODA with each
detector present (``ioda/<detector>``; ``ioda/<detector>/<metric>`` in a sweep over
metrics): the mean of the five per-seed means, with a Student-t 95% CI across policy
seeds, and the run-level detection numbers (AUROC, TPR, FPR against the ``outside``
label; the share of steps flagged), averaged over seeds. It marks where rl's CI lies
wholly below that of IODA with Deep SVDD (``separated``), and the largest score
difference between ``never`` and rl on the episodes both ran (the same seeds: it
should be 0). Last, H3: over the rl and IODA (Deep SVDD) episodes of each setting, the
Pearson correlation of the score with the independent expectation deviation and with
the nearest-neighbour one. When an arm appears in several files, the first file's rows
are used.

    python benchmarks/nav2d_levels.py outputs/paper_nav2d/report/results.csv \\
        outputs/leaderboard_nav2d/report/results.csv --out benchmarks/results
"""

from __future__ import annotations

import argparse
from pathlib import Path

import levels_table
import pandas as pd

from ioda.stats import correlation

COLUMNS = ("success", "score")
DETECTION = ("auroc_outside", "tpr_outside", "fpr_outside", "flagged_fraction",
             "expectation_deviation", "ioda_ms_per_step")  # means over seeds, no CI


def arms(paths: list[Path]) -> pd.DataFrame:
    """Episode rows of nav2d from ``paths``, with an ``arm`` column; the first file wins."""
    return levels_table.arms(paths, "nav2d", _ioda_arm)


def _ioda_arm(frame: pd.DataFrame) -> pd.Series:
    arm = levels_table.ioda_arm(frame)
    if frame["metric"].nunique() > 1:  # a metric sweep: the metric names the arm too
        arm = arm + "/" + frame["metric"].astype(str)
    return arm


def table(frame: pd.DataFrame) -> pd.DataFrame:
    """One row per variant, level and arm: per-seed means' mean and CI half width."""
    return levels_table.per_seed_table(frame, ["variant", "level"], COLUMNS, DETECTION)


def verdicts(frame: pd.DataFrame, result: pd.DataFrame) -> pd.DataFrame:
    """Per variant and level: is rl's success CI wholly below IODA (Deep SVDD)'s? never vs rl."""
    rows = []
    for (variant, level), group in result.groupby(["variant", "level"], sort=True):
        by = group.set_index("arm")
        row = {"variant": variant, "level": level}
        if {"rl", "ioda/deep_svdd"} <= set(by.index):
            rl, svdd = by.loc["rl"], by.loc["ioda/deep_svdd"]
            row["rl_high"] = rl["success"] + rl["success_ci"]
            row["ioda_low"] = svdd["success"] - svdd["success_ci"]
            row["separated"] = bool(row["rl_high"] < row["ioda_low"])
        if {"rl", "ioda/never"} <= set(by.index):  # on the episodes both ran (same seeds)
            cell = frame[(frame["variant"] == variant) & (frame["level"] == level)]
            pair = cell[cell["arm"].isin(["rl", "ioda/never"])].pivot_table(
                index=["policy_seed", "episode"], columns="arm", values="score").dropna()
            row["paired_episodes"] = len(pair)
            row["never_minus_rl"] = float((pair["ioda/never"] - pair["rl"]).abs().max())
        rows.append(row)
    return pd.DataFrame(rows)


def h3(frame: pd.DataFrame) -> pd.DataFrame:
    """Per variant and level, over the rl and IODA (Deep SVDD) episodes: Pearson r of each
    expectation deviation with the score (H3), independent and nearest-neighbour."""
    rows = []
    cells = frame[frame["arm"].isin(["rl", "ioda/deep_svdd"])]
    for (variant, level), group in cells.groupby(["variant", "level"], sort=True):
        row = {"variant": variant, "level": level, "episodes": len(group)}
        for column in ("expectation_deviation", "nn_expectation_deviation"):
            if column in group:
                row[f"r_{column}"] = correlation(group[column], group["score"])[0]
        rows.append(row)
    return pd.DataFrame(rows)


def markdown(result: pd.DataFrame, verdict: pd.DataFrame, h3_table: pd.DataFrame) -> str:
    """The two tables as Markdown."""
    detection = [c for c in DETECTION if c in result]
    lines = ["| variant | level | arm | seeds | episodes | success | score | "
             + " | ".join(detection) + " |", "| --- " * (7 + len(detection)) + "|"]
    for r in result.to_dict("records"):
        cells = [f"{r[c]:.3g}" for c in detection]
        lines.append(f"| {r['variant']} | {r['level']} | {r['arm']} | {r['seeds']} | "
                     f"{r['episodes']} | {r['success']:.2f} ± {r['success_ci']:.2f} | "
                     f"{r['score']:.2f} ± {r['score_ci']:.2f} | " + " | ".join(cells) + " |")
    if verdict.shape[1] <= 3:  # no rl or no IODA (Deep SVDD) in these results
        return "\n".join(lines) + "\n"
    lines += ["", "| variant | level | rl success CI high | IODA (deep_svdd) CI low | "
              "separated | episodes paired | max abs(never - rl) score |",
              "| --- | --- | --- | --- | --- | --- | --- |"]
    for r in verdict.to_dict("records"):
        lines.append(f"| {r['variant']} | {r['level']} | {r.get('rl_high', float('nan')):.2f} | "
                     f"{r.get('ioda_low', float('nan')):.2f} | {r.get('separated', 'n/a')} | "
                     f"{r.get('paired_episodes', 0)} | {r.get('never_minus_rl', float('nan')):.3g} |")
    lines += ["", "H3 over the rl and IODA (deep_svdd) episodes: Pearson r with score.", "",
              "| variant | level | episodes | r independent W | r nearest-neighbour W |",
              "| --- | --- | --- | --- | --- |"]
    for r in h3_table.to_dict("records"):
        lines.append(f"| {r['variant']} | {r['level']} | {r['episodes']} | "
                     f"{r.get('r_expectation_deviation', float('nan')):.3f} | "
                     f"{r.get('r_nn_expectation_deviation', float('nan')):.3f} |")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("csv", type=Path, nargs="+", help="collected results.csv files")
    parser.add_argument("--out", type=Path, default=Path("benchmarks/results"))
    parser.add_argument("--name", default="nav2d_levels",
                        help="file name stem: <name>.csv, <name>.md, <name>_verdict.csv, "
                             "<name>_h3.csv")
    args = parser.parse_args(argv)
    frame = arms(args.csv)
    result = table(frame)
    verdict, h3_table = verdicts(frame, result), h3(frame)
    args.out.mkdir(parents=True, exist_ok=True)
    result.to_csv(args.out / f"{args.name}.csv", index=False)
    for suffix, extra in (("verdict", verdict), ("h3", h3_table)):
        if len(extra) and extra.shape[1] > 3:  # only where rl and IODA both ran
            extra.to_csv(args.out / f"{args.name}_{suffix}.csv", index=False)
    text = markdown(result, verdict, h3_table)
    (args.out / f"{args.name}.md").write_text(text)
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
