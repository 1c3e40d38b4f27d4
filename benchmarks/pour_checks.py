"""pour: the checks behind the pour leaderboard's claims, on the trials two sweeps share.

Reads collected ``results.csv`` files (``ioda-report`` writes them): the paper run
(``+experiment=paper_pour``) first, then the leaderboard's (``+experiment=leaderboard_pour``).
Trials are paired by user, carry policy and episode (the user's seed), and it reports the
largest difference, over the paired trials, of each measure:

- ``never`` (the detector that flags nothing) at ``study`` against the paper run's ``rl``:
  it should reproduce the unaltered policy exactly;
- ``deep_svdd`` at ``study`` against the paper run's ``ioda`` (the same configuration);
- each pair of levels of the leaderboard that gave every detector the same pour error in
  every paired trial (a roll cap the users reach only once the cup is empty changes the
  path, not the pour); levels where every trial has the same pour error (nothing poured)
  are left out.

    python benchmarks/pour_checks.py outputs/paper_pour/report/results.csv \\
        outputs/leaderboard_pour/report/results.csv --out benchmarks/results
"""

from __future__ import annotations

import argparse
from itertools import combinations
from pathlib import Path

import pandas as pd

from ioda.core.files import atomic_write

MEASURES = ("pour_error", "time_on_task", "beads_lost", "phase_deviation_m")
PAIR = ["user", "policy_seed", "episode"]


def _trials(frame: pd.DataFrame) -> pd.DataFrame:
    frame = frame[frame["task"] == "pour"]
    if "error" in frame:
        frame = frame[frame["error"].isna() | (frame["error"].astype(str) == "")]
    return frame


def largest_difference(a: pd.DataFrame, b: pd.DataFrame) -> dict:
    """Paired trials of ``a`` and ``b`` and the largest absolute difference per measure."""
    joined = a[PAIR + list(MEASURES)].merge(b[PAIR + list(MEASURES)], on=PAIR,
                                             suffixes=("", "_b"))
    row = {"paired trials": len(joined)}
    for m in MEASURES:
        row[m] = float((joined[m] - joined[f"{m}_b"]).abs().max()) if len(joined) else float("nan")
    return row


def checks(paper: pd.DataFrame, board: pd.DataFrame) -> pd.DataFrame:
    """One row per check: what was paired, how many trials, the largest differences."""
    paper, board = _trials(paper), _trials(board)
    study = board[board["level"] == "study"]
    rows = []
    for detector, condition in (("never", "rl"), ("deep_svdd", "ioda")):
        rows.append({"check": f"{detector} at study vs the paper run's {condition}",
                     **largest_difference(study[study["detector"] == detector],
                                          paper[paper["condition"] == condition])})
    varied = [lv for lv, g in board.groupby("level") if g["pour_error"].nunique() > 1]
    for a, b in combinations(sorted(varied), 2):  # a level where nothing pours ties trivially
        diffs = [largest_difference(board[(board["level"] == a) & (board["detector"] == d)],
                                    board[(board["level"] == b) & (board["detector"] == d)])
                 for d in sorted(board["detector"].unique())]
        if all(r["paired trials"] and r["pour_error"] == 0 for r in diffs):
            rows.append({"check": f"levels {a} and {b}, every detector: the same pour error",
                         "paired trials": sum(r["paired trials"] for r in diffs),
                         **{m: max(r[m] for r in diffs) for m in MEASURES}})
    return pd.DataFrame(rows)


def main(argv: list[str] | None = None) -> int:
    """Command-line entry point; writes ``pour_checks.{csv,md}`` into ``--out``."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("paper", type=Path, help="results.csv of the paper_pour sweep")
    parser.add_argument("board", type=Path, nargs="+", help="results.csv of leaderboard sweeps")
    parser.add_argument("--out", type=Path, default=Path("benchmarks/results"))
    args = parser.parse_args(argv)
    board = pd.concat([pd.read_csv(p) for p in args.board], ignore_index=True)
    table = checks(pd.read_csv(args.paper), board)
    args.out.mkdir(parents=True, exist_ok=True)
    csv = table.to_csv(index=False)
    atomic_write(args.out / "pour_checks.csv", lambda f: f.write(csv.encode()))
    head = ["check", "paired trials", *MEASURES]
    md = ["# pour: paired-trial checks", "",
          "Largest absolute difference over paired trials (same user, carry policy, episode).",
          "", "| " + " | ".join(head) + " |", "|" + " --- |" * len(head)]
    md += ["| " + " | ".join(f"{row[c]:.3g}" if isinstance(row[c], float) else str(row[c])
                             for c in head) + " |" for _, row in table.iterrows()] + [""]
    atomic_write(args.out / "pour_checks.md", lambda f: f.write("\n".join(md).encode()))
    print(table.to_string(index=False))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
