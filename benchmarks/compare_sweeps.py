"""Do two sweeps give the same numbers? Job by job, on the columns and arrays both hold.

Jobs are matched by their config columns (task, settings, condition, detector, metric,
search, user, seed, policy seed), not by job number, so two sweeps of the same grid in
another order still pair up. Timing columns (``--timing``, by default the IODA step's
``ioda_ms_per_step`` and the pour trial's CPU and wall seconds) are left out: they
differ between any two runs, even of the same code.

    python benchmarks/compare_sweeps.py outputs/before outputs/after

Prints how many jobs pair up, and each job whose shared columns or arrays differ;
exits 1 when any does, or when a job of one sweep has no partner in the other.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from ioda.core.results import read_jobs

KEY = ("task", "variant", "level", "condition", "detector", "metric", "search", "user", "seed",
       "policy_seed")
TIMING = ("ioda_ms_per_step", "trial_cpu_s", "trial_wall_s")


def _jobs(root: Path) -> dict[tuple, object]:
    jobs = {}
    for job in read_jobs(root):
        if job.error is not None:
            continue
        first = job.rows.iloc[0]
        jobs[tuple(str(first[c]) if c in job.rows else "" for c in KEY)] = job
    return jobs


def compare(before: Path, after: Path, timing=TIMING) -> tuple[int, list[str]]:
    """The number of paired jobs and one line per difference (a column, an array, a lone job)."""
    a, b = _jobs(before), _jobs(after)
    problems = [f"only in {root}: {key}" for root, only in ((before, set(a) - set(b)),
                                                           (after, set(b) - set(a)))
                for key in sorted(only)]
    for key in sorted(set(a) & set(b)):
        x, y = a[key], b[key]
        shared = [c for c in x.rows.columns if c in y.rows.columns and c not in timing]
        for column in shared:
            if not x.rows[column].equals(y.rows[column]):
                problems.append(f"{key}: column {column} differs")
        ax, ay = x.arrays(), y.arrays()
        for name in sorted(set(ax) & set(ay)):
            if not np.array_equal(ax[name], ay[name], equal_nan=True):
                problems.append(f"{key}: array {name} differs")
    return len(set(a) & set(b)), problems


def main(argv: list[str] | None = None) -> int:
    """Command-line entry point; exit code 1 when the sweeps differ."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("before", type=Path)
    parser.add_argument("after", type=Path)
    parser.add_argument("--timing", nargs="*", default=list(TIMING),
                        help="columns left out of the comparison")
    args = parser.parse_args(argv)
    paired, problems = compare(args.before, args.after, tuple(args.timing))
    print(f"{paired} jobs paired; {len(problems)} difference(s)")
    for line in problems:
        print(f"  {line}")
    return 1 if problems else 0


if __name__ == "__main__":
    raise SystemExit(main())
