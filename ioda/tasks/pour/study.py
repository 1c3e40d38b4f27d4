"""The paper's comparisons on a pour sweep: which of the study's results hold, with the tests.

For every level and user of a sweep, over the trials of the three conditions:

* a table per condition: pour error (mean, 95% CI over trials, and 95% CI over the policy
  seeds' means, trials nested in seeds), time on task (mean, SD), flowers watered, the
  share of the two fullest bins, how far the cup went away from the user, and the
  deviation from the watched carry;
* the paper's claims, each as an independent-samples t-test with its JZS Bayes factor
  (Cauchy prior, r = 1/sqrt(2), as in the paper; [ioda.stats.ttest.compare][]): pour error
  IODA < RL, IODA < STOP, STOP < RL (H2); time on task IODA < STOP; STOP pours into one or two
  flowers (top-two share STOP > IODA); RL moves away from the user (``away_m`` RL > IODA);
  and H3, pour error correlating with the expectation deviation and with the deviation from
  the watched carry ([ioda.stats.pearson.correlation][]). A claim *holds* when the
  difference has the paper's sign and p < 0.05;
* where each condition's error comes from: the mean pour error by the tip the user chose
  and by carry policy seed, the beads lost to the floor, the trials that put beads into
  all five bins (and that gave each at least half its target), and how fast the trials
  ran (simulated over wall seconds).

Usage (``ioda-report`` also writes it, beside its report, for sweeps of the pour task):

    python -m ioda.tasks.pour.study outputs/paper_pour --out docs/img/pour
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import pandas as pd

from ioda.core.controller import CONDITIONS
from ioda.core.files import atomic_write
from ioda.core.results import collect
from ioda.stats import compare, correlation, format_mean_ci, mean_ci, nested_mean_ci

COLUMNS = [("time_on_task", "time on task (s)"), ("flowers_watered", "flowers watered"),
           ("top_two_share", "top-two share"), ("away_m", "away from user (m)"),
           ("phase_deviation_m", "deviation from watched carry (m)"),
           ("expectation_deviation", "expectation deviation")]
# (what the paper found, column, condition a, condition b): the claim is mean a < mean b.
CLAIMS = [
    ("H2: pour error IODA < RL", "pour_error", "ioda", "rl"),
    ("H2: pour error IODA < STOP", "pour_error", "ioda", "stop"),
    ("H2: pour error STOP < RL", "pour_error", "stop", "rl"),
    ("time on task IODA < STOP", "time_on_task", "ioda", "stop"),
    ("STOP: one or two flowers (top-two share IODA < STOP)", "top_two_share", "ioda", "stop"),
    ("RL moves away from the user (away IODA < RL)", "away_m", "ioda", "rl"),
]
CORRELATIONS = [("H3: pour error rises with the expectation deviation", "expectation_deviation"),
                ("H3: pour error rises with the deviation from the watched carry",
                 "phase_deviation_m")]


def seed_ci(frame: pd.DataFrame, column: str, confidence: float = 0.95) -> tuple[float, float]:
    """Mean over policy seeds of each seed's mean, with the t-interval's half-width
    (NaN with one seed)."""
    if "policy_seed" not in frame or frame["policy_seed"].nunique() < 2:
        return float(frame[column].mean()), math.nan
    mean, half, _ = nested_mean_ci(frame[column], frame["policy_seed"], confidence)
    return mean, half


def claim_rows(group: pd.DataFrame) -> list[dict]:
    """Each of the paper's claims tested on ``group`` (one level and user)."""
    rows = []
    by = {c: g for c, g in group.groupby("condition")}
    for claim, column, a, b in CLAIMS:
        if a not in by or b not in by or column not in group:
            continue
        c = compare(by[a][column], by[b][column])
        holds = bool(c.mean_a < c.mean_b and c.p < 0.05)
        verdict = "holds" if holds else ("reversed" if c.mean_a > c.mean_b and c.p < 0.05
                                         else "not shown")
        rows.append({"claim": claim, "mean_a": c.mean_a, "mean_b": c.mean_b, "t": c.t, "p": c.p,
                     "bf10": c.bf10, "n_a": c.n_a, "n_b": c.n_b, "verdict": verdict})
    for claim, column in CORRELATIONS:
        if column not in group:
            continue
        r, p, n = correlation(group[column], group["pour_error"])
        verdict = "holds" if r > 0 and p < 0.05 else ("reversed" if r < 0 and p < 0.05
                                                      else "not shown")
        rows.append({"claim": claim, "r": r, "p": p, "n": n, "verdict": verdict})
    return rows


def condition_table(group: pd.DataFrame) -> str:
    """Markdown: one row per condition of one level and user."""
    head = ["condition", "trials", "pour error (g), CI trials", "CI policy seeds",
            *[name for _, name in COLUMNS]]
    lines = ["| " + " | ".join(head) + " |", "|" + " --- |" * len(head)]
    for condition in CONDITIONS:
        g = group[group["condition"] == condition]
        if g.empty:
            continue
        cells = [condition, str(len(g)), format_mean_ci(*mean_ci(g["pour_error"])),
                 format_mean_ci(*seed_ci(g, "pour_error"))]
        for column, _ in COLUMNS:
            if column not in g:
                cells.append("n/a")
            elif column == "time_on_task":
                cells.append(f"{g[column].mean():.3g} (SD {g[column].std(ddof=1):.2g})")
            else:
                cells.append(format_mean_ci(*mean_ci(g[column])))
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def _by(g: pd.DataFrame, column: str) -> str:
    if column not in g or g[column].isna().all():
        return "n/a"
    means = g.groupby(column)["pour_error"].mean()
    return ", ".join(f"{_label(k)}: {v:.3g}" for k, v in means.items())


def _label(value) -> str:
    return f"{value:g}" if isinstance(value, float) else str(value)


def _speed(g: pd.DataFrame) -> str:
    if "trial_wall_s" not in g or "time_on_task" not in g:
        return "n/a"
    factor = g["time_on_task"] / g["trial_wall_s"]
    return f"{g['time_on_task'].sum() / g['trial_wall_s'].sum():.2f}x (slowest {factor.min():.2f}x)"


def breakdown_table(group: pd.DataFrame) -> str:
    """Markdown: where each condition's pour error comes from, one row per condition."""
    head = ["condition", "pour error (g) by tip", "by policy seed", "beads lost",
            "trials with beads in all five bins", "all five watered (half a target each)",
            "simulated / wall time"]
    lines = ["| " + " | ".join(head) + " |", "|" + " --- |" * len(head)]
    for condition in CONDITIONS:
        g = group[group["condition"] == condition]
        if g.empty:
            continue
        lost = f"{g['beads_lost'].mean():.3g}" if "beads_lost" in g else "n/a"
        bins = [f"bin_{i}_g" for i in range(1, 6)]
        five = (f"{int((g[bins] > 0).all(axis=1).sum())} of {len(g)}"
                if all(b in g for b in bins) else "n/a")
        watered = (f"{int((g['flowers_watered'] >= 5).sum())} of {len(g)}"
                   if "flowers_watered" in g else "n/a")
        cells = [condition, _by(g, "tip"), _by(g, "policy_seed"), lost, five, watered, _speed(g)]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def claims_table(rows: list[dict]) -> str:
    """Markdown: the paper's claims with their tests."""
    lines = ["| the paper's result | here: A / B (or r) | t | p | BF10 | verdict |",
             "| --- | --- | --- | --- | --- | --- |"]
    for row in rows:
        if "r" in row:
            lines.append(f"| {row['claim']} | r = {row['r']:.2f} (n = {row['n']}) | | "
                         f"{row['p']:.2g} | | {row['verdict']} |")
        else:
            lines.append(f"| {row['claim']} | {row['mean_a']:.3g} / {row['mean_b']:.3g} | "
                         f"{row['t']:.2f} | {row['p']:.2g} | {row['bf10']:.3g} | {row['verdict']} |")
    return "\n".join(lines)


def _groups(frame: pd.DataFrame):
    keys = [k for k in ("level", "user") if k in frame]
    yield from frame.groupby(keys, sort=True) if keys else [((), frame)]


def write_study(frame: pd.DataFrame, out_dir: str | Path) -> list[Path]:
    """Write ``pour_study.md`` and ``pour_study.csv`` (the tests) into ``out_dir``."""
    frame = frame[frame["task"] == "pour"] if "task" in frame else frame
    if "error" in frame:
        frame = frame[frame["error"].isna() | (frame["error"].astype(str) == "")]
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    parts = ["# The pour study: the paper's comparisons", "",
             "Independent-samples t-tests with JZS Bayes factors (Cauchy prior r = 1/sqrt(2)), "
             "as in the paper; a result holds when its difference has the paper's sign and "
             "p < 0.05. CIs are 95%: over trials, and over the policy seeds' means.", ""]
    tests = []
    for key, group in _groups(frame):
        key = key if isinstance(key, tuple) else (key,)
        title = ", ".join(str(k) for k in key) or "all"
        rows = claim_rows(group)
        tests += [{"group": title, **row} for row in rows]
        parts += [f"## {title}", "", condition_table(group), "", claims_table(rows), "",
                  breakdown_table(group), ""]
    md = out / "pour_study.md"
    text = "\n".join(parts)
    atomic_write(md, lambda f: f.write(text.encode()))
    csv = out / "pour_study.csv"
    table = pd.DataFrame(tests).to_csv(index=False)
    atomic_write(csv, lambda f: f.write(table.encode()))
    return [md, csv]


def main(argv: list[str] | None = None) -> int:
    """Command-line entry point; returns the exit code."""
    parser = argparse.ArgumentParser(description="The paper's comparisons on a pour sweep")
    parser.add_argument("source", type=Path, help="a sweep directory, or a collected results.csv")
    parser.add_argument("--out", type=Path, default=None, help="where to write (default: SOURCE)")
    args = parser.parse_args(argv)
    try:
        frame = (pd.read_csv(args.source) if args.source.is_file() else collect(args.source))
    except FileNotFoundError as exc:
        parser.exit(2, f"{exc}\n")
    out = args.out or (args.source.parent if args.source.is_file() else args.source)
    paths = write_study(frame, out)
    print(f"{len(frame)} rows -> " + ", ".join(str(p) for p in paths))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
